"""Strict FMI behaviour of the native ROM FMUs (FMI 2.0 and 3.0, both blocks): calls out of sequence, unknown value
references, wrong types, variables that may not be set, NULL instances and arguments, non-finite and huge values,
damaged or replaced resources, wrong GUIDs and resource locations — fmi2Error/fmi3Error with the reason logged,
never a crash, and no effect on the instance (a run afterwards equals a fresh instance's bit for bit); reset and
get/set/serialise FMU state return to an earlier point bit-identically."""
from __future__ import annotations

import hashlib
import shutil
import struct
from ctypes import c_double, c_uint
from dataclasses import replace

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import NativeDriver
from native_support import (NativeRom, Raw, enter, fails, get_real, refused_resource, rewrite_payload, set_real,
                            small_model)

from gustrom.builder.export import native_fmu

VERSIONS = [2, 3]
H = 0.01


@pytest.fixture(scope="module", params=["coupled", "aero"])
def rom(request, tmp_path_factory):
    r = NativeRom(request.param, tmp_path_factory.mktemp(f"strict_{request.param}"), python=False)
    yield r
    r.close_all()


def continues_like_a_fresh_instance(rom: NativeRom, drv: NativeDriver, seed: int = 1, n: int = 20) -> None:
    """From where ``drv`` is (step mode, inputs unchanged since initialisation), a run equals a fresh one's."""
    v = rom.random_inputs(n, seed)
    fresh = rom.started(drv.version)
    fresh.t = drv.t
    np.testing.assert_array_equal(drv.run(rom.inputs, rom.outputs, v, H), fresh.run(rom.inputs, rom.outputs, v, H))


# ---------------------------------------------------------------------------------------------
# call sequences, value references, types
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_calls_out_of_sequence_are_errors_without_effect(rom, version) -> None:
    drv = rom.driver(version)
    fmu = drv.fmu
    out = drv.vr[rom.outputs[0]]
    fails(drv, "out of sequence", fmu.doStep, 0.0, H)                    # before initialisation
    fails(drv, "out of sequence", get_real, drv, [out])
    fails(drv, "out of sequence", fmu.exitInitializationMode)            # without enter
    fails(drv, "out of sequence", fmu.terminate)
    if version == 2:
        fails(drv, "fmi2SetupExperiment was not called", fmu.enterInitializationMode)
        fmu.setupExperiment(startTime=0.0)
        fails(drv, "called twice", fmu.setupExperiment, None, 0.0)
        fmu.enterInitializationMode()
        fails(drv, "out of sequence", fmu.setupExperiment, None, 0.0)
    else:
        fmu.enterInitializationMode(startTime=0.0)
        fails(drv, "out of sequence", fmu.enterInitializationMode, None, 0.0)
    fails(drv, "out of sequence", fmu.doStep, 0.0, H)                    # in initialisation mode
    fmu.exitInitializationMode()
    fails(drv, "out of sequence", fmu.exitInitializationMode)            # a second exit while stepping
    fails(drv, "communicationStepSize must be finite and > 0", fmu.doStep, 0.0, 0.0)
    fails(drv, "communicationStepSize must be finite and > 0", fmu.doStep, 0.0, float("nan"))
    fails(drv, "is not the FMU's time", fmu.doStep, 0.5, H)
    if rom.kind == "coupled":
        fails(drv, "'initial.x' is a fixed parameter", set_real, drv, [drv.vr["initial.x"]], [1.0])
    fails(drv, "'station.x[1]' is a calculated parameter", set_real, drv, [drv.vr["station.x[1]"]], [1.0])
    fails(drv, f"'{rom.outputs[0]}' is an output", set_real, drv, [out], [1.0])
    if version == 3:
        fails(drv, "'time' is the independent variable", set_real, drv, [0], [1.0])
        assert get_real(drv, [0]) == [0.0]
    fails(drv, "unknown value reference 9999", set_real, drv, [drv.vr[rom.inputs[0]], 9999], [1.0, 1.0])
    fails(drv, "unknown value reference 9999", get_real, drv, [9999])
    continues_like_a_fresh_instance(rom, drv)   # the rejected set of inputs[0] had no effect
    drv.fmu.terminate()
    fails(drv, "out of sequence", fmu.terminate)                         # twice
    fails(drv, "out of sequence", fmu.doStep, drv.t, H)                  # after terminate
    fails(drv, "out of sequence", set_real, drv, [drv.vr[rom.inputs[0]]], [1.0])
    assert len(get_real(drv, [out])) == 1                                # reading stays allowed


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_types_and_unsupported_functions_are_errors(rom, version) -> None:
    drv = rom.started(version)
    fmu, vr = drv.fmu, drv.vr[rom.inputs[0]]
    text = f"value reference {vr} ('{rom.inputs[0]}') is a Real (Float64) variable, not"
    if version == 2:
        fails(drv, text + " Integer", fmu.getInteger, [vr])
        fails(drv, text + " Boolean", fmu.setBoolean, [vr], [True])
        fails(drv, text + " String", fmu.getString, [vr])
        fails(drv, "canInterpolateInputs=false", fmu.setRealInputDerivatives, [vr], [1], [0.5])
        fails(drv, "providesDirectionalDerivative=false", fmu.getDirectionalDerivative, [vr], [vr], [1.0])
    else:
        fails(drv, text + " Integer", fmu.getInt32, [vr])
        fails(drv, text + " Boolean", fmu.setBoolean, [vr], [True])
        fails(drv, text + " UInt64", fmu.getUInt64, [vr])
        fails(drv, text + " Float32", fmu.setFloat32, [vr], [1.0])
        fails(drv, text + " String", fmu.getString, [vr])
        fails(drv, "hasEventMode=false", fmu.enterEventMode)
        fails(drv, "nValues = 2 for 1 scalar", fmu.getFloat64, [vr], 2)
        fails(drv, "co-simulation only", fmu.fmi3SetTime, fmu.component, 1.0)
    continues_like_a_fresh_instance(rom, drv)


@pytest.mark.parametrize("version", VERSIONS)
def test_null_instance_and_null_arrays_are_errors_not_crashes(rom, version) -> None:
    drv = rom.started(version)
    fmu = drv.fmu
    vr = (c_uint * 1)(drv.vr[rom.outputs[0]])
    value = (c_double * 1)()
    with pytest.raises(FMICallException) as info:
        fmu.fmi2DoStep(None, 0.0, H, 1) if version == 2 else fmu.fmi3DoStep(None, 0.0, H, True, None, None, None, None)
    assert info.value.status == 3
    with pytest.raises(FMICallException):
        fmu.fmi2GetReal(None, vr, 1, value) if version == 2 else fmu.fmi3GetFloat64(None, vr, 1, value, 1)
    with pytest.raises(FMICallException):
        fmu.fmi2Reset(None) if version == 2 else fmu.fmi3Reset(None)
    (fmu.fmi2FreeInstance if version == 2 else fmu.fmi3FreeInstance)(None)
    get = (lambda: fmu.fmi2GetReal(fmu.component, None, 1, value)) if version == 2 else \
        (lambda: fmu.fmi3GetFloat64(fmu.component, None, 1, value, 1))
    fails(drv, "NULL value reference or value array", get)
    continues_like_a_fresh_instance(rom, drv)


# ---------------------------------------------------------------------------------------------
# values
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_non_finite_inputs_and_parameters_are_rejected_by_name(rom, version) -> None:
    drv = rom.driver(version)
    enter(drv)
    if rom.kind == "coupled":
        fails(drv, "'initial.theta' must be finite, got nan", set_real, drv, [drv.vr["initial.theta"]], [float("nan")])
    drv.fmu.exitInitializationMode()
    for k, value in ((0, float("nan")), (len(rom.inputs) - 1, float("inf")), (1, float("-inf"))):
        name = rom.inputs[k]
        fails(drv, f"'{name}' must be finite", set_real, drv, [drv.vr[name]], [value])
        assert get_real(drv, [drv.vr[name]]) == [0.0]                    # not stored
    continues_like_a_fresh_instance(rom, drv)


def _huge_inputs(rom: NativeRom, sign: float) -> tuple[np.ndarray, int]:
    """Inputs of magnitude 1e308 whose signs drive one output beyond the largest double."""
    model = rom.model
    d = np.hstack([model.D + model.C @ model.B_rate, model.D_rate])
    k = int(np.argmax(np.abs(d).sum(axis=1)))
    assert np.abs(d[k]).sum() > 2.0
    return sign * 1e308 * np.sign(d[k]), k


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_huge_inputs_fail_the_step_and_the_state_rolls_back(rom, version, sign) -> None:
    drv = rom.started(version)
    v = rom.random_inputs(10, 8)
    y = drv.run(rom.inputs, rom.outputs, v[:5], H)
    state = drv.get_state()
    huge, k = _huge_inputs(rom, sign)
    drv.set(rom.inputs, huge)                                            # finite values: accepted
    fails(drv, "is not finite", drv.get, rom.outputs)
    fails(drv, "would become non-finite in the step", drv.fmu.doStep, drv.t, H)
    fails(drv, "out of sequence: the instance is in state Error", drv.fmu.doStep, drv.t, H)
    drv.set_state(state)                                                 # rollback out of the error state
    drv.free_state(state)
    after = drv.run(rom.inputs, rom.outputs, v[5:], H)
    again = rom.started(version)
    np.testing.assert_array_equal(np.vstack([y, after]), again.run(rom.inputs, rom.outputs, v, H))


def test_an_overflowing_state_or_discretisation_fails_the_step(tmp_path) -> None:
    """x' = 700 x + ...: one step of 1 s grows the state to ~1e301, the next would overflow; exp(1400) does."""
    model = small_model("coupled")
    rom = NativeRom("coupled", tmp_path, replace(model, A=700.0 * np.eye(model.order)), python=False)
    for version in VERSIONS:
        drv = rom.started(version)
        drv.set(rom.inputs, np.ones(len(rom.inputs)))
        drv.step(1.0)
        assert np.all(np.isfinite(drv.get(rom.outputs)))
        fails(drv, "the state would become non-finite in the step of 1 s", drv.fmu.doStep, drv.t, 1.0)
        drv.fmu.reset()
        drv.init()
        fails(drv, "the discretisation for the step 2 s overflows", drv.fmu.doStep, 0.0, 2.0)
    rom.close_all()


# ---------------------------------------------------------------------------------------------
# instantiation
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_instantiation_with_bad_arguments_gives_null_and_a_reason(rom, version, tmp_path) -> None:
    raw = Raw(rom, version)
    resources = rom.fmi[version].unz / "resources"
    good = resources.as_uri().encode() if version == 2 else (str(resources) + "/").encode()
    raw.free(raw.instantiate(good))
    raw.refused("NULL or empty", None)
    raw.refused("NULL or empty", b"")
    (tmp_path / "empty").mkdir()
    if version == 2:
        raw.refused("is not a file: URI", b"http://example.com/resources")
        raw.refused("is not a local absolute file URI", b"file://otherhost/resources")
        raw.refused("no such file or directory", b"file:///nonexistent/resources")
        raw.refused("no such file or directory", (tmp_path / "empty").as_uri().encode())
        raw.refused("invalid %-escape", good + b"%zz")
        spaced = tmp_path / "with space" / "resources"
        shutil.copytree(resources, spaced)
        raw.free(raw.instantiate(spaced.as_uri().encode()))              # %20 decoded
    else:
        raw.refused("is a URI, FMI 3 passes a file system path", resources.as_uri().encode())
        raw.refused("no such file or directory", b"/nonexistent/resources/")
        raw.refused("no such file or directory", str(tmp_path / "empty").encode())
    raw.refused("co-simulation only", good, kind=0)
    raw.refused("belongs to the instantiation token", good, guid=b"{00000000-0000-5000-8000-000000000000}")
    raw.refused("GUID" if version == 2 else "instantiationToken", good, guid=None)
    raw.refused("instance name is NULL or empty", good, name=b"")


def _nan_in_lambda(payload: bytearray) -> bytearray:
    nb = struct.unpack("<I", payload[20:24])[0]
    first = 32 + 4 * (nb + nb % 2)                 # after the header and the block sizes
    payload[first:first + 8] = struct.pack("<d", float("nan"))
    return payload


def _first_block_one_larger(payload: bytearray) -> bytearray:
    payload[32:36] = struct.pack("<I", struct.unpack("<I", payload[32:36])[0] + 1)
    return payload


def _rank_zero(payload: bytearray) -> bytearray:
    payload[24:28] = struct.pack("<I", 0)
    return payload


def _one_more_input(payload: bytearray) -> bytearray:
    payload[4:8] = struct.pack("<I", struct.unpack("<I", payload[4:8])[0] + 1)
    return payload


def _station_name_with_a_dash(payload: bytearray) -> bytearray:
    payload[-2 * native_fmu.STATION_ENTRY + 6] = ord("-")     # the third character of the first station's name
    return payload


def _station_axes_kind_2(payload: bytearray) -> bytearray:
    k = len(payload) - native_fmu.STATION_ENTRY               # the last station
    payload[k:k + 4] = struct.pack("<I", 2)
    return payload


def _one_station_fewer(payload: bytearray) -> bytearray:
    payload[28:32] = struct.pack("<I", struct.unpack("<I", payload[28:32])[0] - 1)
    return payload[:-native_fmu.STATION_ENTRY]


@pytest.mark.parametrize("version", VERSIONS)
def test_damaged_replaced_or_inconsistent_resources_are_refused(rom, version, tmp_path) -> None:
    resource = (rom.fmi[version].unz / "resources" / native_fmu.RESOURCE_FILE).read_bytes()
    flipped = bytearray(resource)
    flipped[100] ^= 0xFF
    other_kind = "aero" if rom.kind == "coupled" else "coupled"
    foreign = native_fmu.resource_bytes(other_kind, small_model(other_kind))
    header_v2 = bytearray(resource[:-32])
    header_v2[8] = 2
    cases = [  # (bytes or None to delete, consistent token?, text)
        (bytes(flipped), False, "is damaged: its SHA-256 does not match"),
        (resource[:-1], False, "header announces a payload"),
        (resource + b"\0", False, "header announces a payload"),
        (b"junk", False, "not a gustrom native resource"),
        (foreign, False, "belongs to the instantiation token"),
        (None, False, "no such file or directory"),
        (rewrite_payload(resource, _nan_in_lambda), True, "'Lambda' has a non-finite entry at (0, 0)"),
        (rewrite_payload(resource, _first_block_one_larger), True, "the diagonal blocks add up to"),
        (rewrite_payload(resource, _rank_zero), True, "input rank 0"),
        (rewrite_payload(resource, _one_more_input), True, "inputs"),
        (rewrite_payload(resource, _station_name_with_a_dash), True, "monitoring station 1: the name holds a character"),
        (rewrite_payload(resource, _station_axes_kind_2), True, "monitoring station 2: axes kind 2 is neither"),
        (rewrite_payload(resource, _one_station_fewer), True, "gust stations and 1 monitoring stations has"),
        (bytes(header_v2) + hashlib.sha256(header_v2).digest(), True, "container version 2"),
    ]
    for k, (data, consistent, text) in enumerate(cases):
        refused_resource(rom, version, tmp_path / f"case{k}", data, consistent, text)


# ---------------------------------------------------------------------------------------------
# reset and FMU state
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_reset_returns_to_the_start_bit_identically(rom, version) -> None:
    drv = rom.started(version, {"initial.z": 0.3} if rom.kind == "coupled" else None)
    v = rom.random_inputs(30, 4)
    first = drv.run(rom.inputs, rom.outputs, v, H)
    drv.fmu.reset()
    drv.init({"initial.z": 0.3} if rom.kind == "coupled" else None)
    np.testing.assert_array_equal(drv.run(rom.inputs, rom.outputs, v, H), first)


@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_state_rolls_back_a_step_bit_identically_also_serialised(rom, version) -> None:
    drv = rom.started(version)
    v = rom.random_inputs(20, 6)
    drv.run(rom.inputs, rom.outputs, v[:8], H)
    t8, state = drv.t, drv.get_state()
    ahead = drv.run(rom.inputs, rom.outputs, v[8:], H)
    drv.set_state(state)                                                 # master rolls back
    drv.t = t8
    np.testing.assert_array_equal(drv.run(rom.inputs, rom.outputs, v[8:], H), ahead)
    data = drv.serialize(state)
    assert data[:8] == b"GRSTATE\0" and data[16:54].decode() == rom.fmi[version].md.guid
    elsewhere = rom.driver(version)                                      # a new instance, not initialised
    restored = elsewhere.deserialize(data)
    elsewhere.set_state(restored)
    elsewhere.t = t8
    np.testing.assert_array_equal(elsewhere.run(rom.inputs, rom.outputs, v[8:], H), ahead)
    damaged = bytearray(data)
    damaged[100] ^= 1
    fails(drv, "damaged (SHA-256 mismatch)", drv.deserialize, bytes(damaged))
    fails(drv, "bytes, this FMU's have", drv.deserialize, data[:-1])
    newer = bytearray(data)
    newer[8] = 2
    fails(drv, "format version 2", drv.deserialize, bytes(newer))
    other = rom.driver(5 - version)                                      # the other FMI version's FMU
    fails(other, "the FMU state belongs to the FMU", other.deserialize, data)
    for s in (state, restored):
        drv.free_state(s)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_state_taken_in_initialisation_mode_restores_it(rom, version) -> None:
    drv = rom.driver(version)
    enter(drv)
    state = drv.get_state()
    drv.fmu.exitInitializationMode()
    drv.run(rom.inputs, rom.outputs, rom.random_inputs(5, 1), H)
    drv.set_state(state)                                                 # back to initialisation mode
    drv.free_state(state)
    drv.fmu.exitInitializationMode()
    drv.t = 0.0
    continues_like_a_fresh_instance(rom, drv, seed=2)
