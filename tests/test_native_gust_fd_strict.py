"""Strict behaviour of the native GustGenerator and FlightDynamics6DOF FMUs (FMI 2.0 and 3.0).

The probe of the pythonfmu FMUs found: a tiny FlightDynamics6DOF ``max_step`` that made one step take minutes or
never return, a ``mass`` of 1e-300 accepted (outputs 1e290), a GustGenerator ``t_start`` of -1e308 accepted, a
station count in the resource differing from the model description shifting value references, ±1e308 values giving
non-finite outputs. The native FMUs refuse each with fmi2Error/fmi3Error and the reason logged (the rules:
gustrom_flight_dynamics.c, gustrom_gust_generator.c, gustrom_values.h). The runtime's call-sequence and type rules
hold for these blocks too; reset and FMU state return to an earlier point bit-identically."""
from __future__ import annotations

import struct
import time

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import NativeDriver
from native_support import (NativeValueBlock, Raw, enter, fails, get_real, refused_resource, rewrite_payload,
                            set_real)

from gustrom.builder.export import native_fmu

VERSIONS = [2, 3]
H = 0.01
STATIONS = {"station.x[1]": 10.0, "station.x[2]": 0.0, "station.x[3]": -5.0, "station.x[4]": -20.0}


@pytest.fixture(scope="module")
def gust(tmp_path_factory):
    g = NativeValueBlock("gust_generator", tmp_path_factory.mktemp("strict_gust"), STATIONS, 4, python=False)
    yield g
    g.close_all()


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    f = NativeValueBlock("flight_dynamics", tmp_path_factory.mktemp("strict_flight"), python=False)
    yield f
    f.close_all()


@pytest.fixture(scope="module", params=["gust", "flight"])
def block(request, gust, flight):
    return gust if request.param == "gust" else flight


def loads(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, 6)) * [1e4, 1e4, 1e5, 1e5, 1e6, 1e5]


def inputs_for(block: NativeValueBlock, n: int, seed: int) -> np.ndarray:
    return loads(n, seed) if block.inputs else np.zeros((n, 0))


def refused_at_initialisation(block: NativeValueBlock, version: int, start: dict, text: str) -> NativeDriver:
    """ExitInitializationMode with ``start`` set fails with one logged error containing ``text``."""
    drv = block.driver(version)
    enter(drv)
    drv.set(list(start), list(start.values()))
    fails(drv, text, drv.fmu.exitInitializationMode)
    return drv


def accepted(block: NativeValueBlock, version: int, start: dict) -> NativeDriver:
    drv = block.driver(version)
    drv.init(start)
    assert drv.errors() == []
    return drv


# ---------------------------------------------------------------------------------------------
# (a) max_step
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_max_step_is_bounded_below_and_the_internal_steps_per_step_are_bounded(flight, version) -> None:
    for tiny in (1e-300, 9.9e-7, 0.0, -1.0):
        refused_at_initialisation(flight, version, {"max_step": tiny}, "'max_step' must be >= 1e-06 s")
    drv = accepted(flight, version, {"max_step": 1e-6})
    state = drv.get_state()
    began = time.perf_counter()
    fails(drv, "'max_step' = 9.9999999999999995e-07 s splits the communication step of 1 s into 1000000 internal",
          drv.fmu.doStep, 0.0, 1.0)
    assert time.perf_counter() - began < 0.5                        # refused at once, nothing integrated
    drv.set_state(state)
    fails(drv, "into 1.0000000000000002e+306 internal steps", drv.fmu.doStep, 0.0, 1e300)
    drv.set_state(state)
    drv.step(0.1)                                                    # 1e5 internal steps: the largest allowed
    assert len(drv.errors()) == 2 and np.all(np.isfinite(drv.get(flight.outputs)))
    drv.free_state(state)


# ---------------------------------------------------------------------------------------------
# (b) mass and inertia
# ---------------------------------------------------------------------------------------------
MASS_CASES = [
    ({"mass": 1e-300}, "'mass' = 1e-300 kg is outside the physical range [1e-03, 1e+09] kg"),
    ({"mass": 2e9}, "'mass' = 2000000000 kg is outside the physical range"),
    ({"Ixx": 1e-300}, "'Ixx' = 1e-300 kg m^2 is outside the physical range [1e-6, 1e6] m^2 x mass"),
    ({"Izz": 1e20}, "'Izz' = 1e+20 kg m^2 is outside the physical range"),
    ({"Ixz": 3.2e7}, "inertia not positive definite: Ixx*Izz - Ixz^2 <= 0"),
    ({"added_mass[1,1]": -5e5}, "the symmetric part of M_rb + M_add is not positive definite"),
    ({"added_mass[3,3]": -219999.99}, "'added_mass[3,3]' = -219999.98999999999 leaves"),
    ({"added_mass[1,3]": 220000.0 * (1 - 1e-12), "added_mass[3,1]": 220000.0 * (1 - 1e-12)},
     "M_rb + M_add is ill-conditioned"),
    ({"g": 0.0}, "'g' must be > 0"),
    ({"U0": -1.0}, "'U0' must be >= 0"),
    ({"alpha0": 1.6}, "'alpha0' must satisfy |alpha0| < pi/2"),
    ({"delta_euler0[2]": 1.55}, "'delta_euler0[2]' = 1.55 rad gives the initial pitch angle"),
]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("start, text", MASS_CASES, ids=[next(iter(s)) + str(k) for k, (s, _) in enumerate(MASS_CASES)])
def test_physically_meaningless_mass_models_are_refused(flight, version, start, text) -> None:
    refused_at_initialisation(flight, version, start, text)


@pytest.mark.parametrize("version", VERSIONS)
def test_the_bounds_of_the_mass_model_are_accepted(flight, version) -> None:
    for start in ({"mass": 1e-3, "Ixx": 2e-9, "Iyy": 2e-9, "Izz": 2e-9, "Ixz": 0.0, "thrust": 0.0,
                   "trim.F[1]": 0.0, "trim.F[3]": -1e-3 * 9.80665},
                  {"added_mass[1,2]": 1e13, "added_mass[2,1]": -1e13, "added_mass[3,3]": -0.998 * 220000.0}):
        drv = accepted(flight, version, start)
        drv.step(H)
        assert np.all(np.isfinite(drv.get(flight.outputs)))


# ---------------------------------------------------------------------------------------------
# (c) gust arrival times
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_gust_arrival_times_beyond_1e6_s_are_refused(gust, version) -> None:
    for start, text in (({"t_start": -1e308}, "'t_start' = -1e+308 s, 'station.x[1]' = 10 m"),
                        ({"t_start": 2e6}, "gust arrival time 2000000 s at station 1"),
                        ({"t_start": 1e6 - 0.01}, "'station.x[2]' = 0 m and 'airspeed' = 254.57499999999999 m/s give"),
                        ({"airspeed": 1e-300}, "at station 2: it must lie within +-1e6 s"),
                        ({"station.x[4]": -1e308}, "'station.x[4]' = -1e+308 m")):
        refused_at_initialisation(gust, version, start, text)
    accepted(gust, version, {"t_start": -9e5})
    accepted(gust, version, {"t_start": 1e6 - 0.2})


@pytest.mark.parametrize("version", VERSIONS)
def test_gust_parameters_are_checked_as_the_pythonfmu_fmu_checks_them(gust, version) -> None:
    for start, text in (({"H": 120.0}, "'H' = 120 m must be in the CS-25 range [9, 107] m"),
                        ({"L": 60.0, "H": 20.0}, "'L' = 60 m conflicts with 'H' = 20 m"),
                        ({"L": -1.0}, "'L' must be finite and >= 0"),
                        ({"direction": 4}, "'direction' must be 1 (vertical), 2 (lateral) or 3 (oblique, 45 deg), got 4"),
                        ({"Fg": 1.5}, "'Fg' must be <= 1"),
                        ({"airspeed": 0.0}, "'airspeed' must be > 0"),
                        ({"station.x[3]": 11.0}, "'station.x[3]' = 11 m lies ahead of station.x[1]"),
                        ({"altitude": 19000.0}, "'altitude' = 19000 m is outside the CS-25 range"),
                        ({"MLW": 3e5}, "'MLW' (300000) and 'MZFW' (180000) must not exceed 'MTOW' (260000)"),
                        ({"Zmo": 80000.0}, "'Zmo' must be in [0, 76200) m"),
                        ({"MZFW": 0.0}, "'MZFW' must be finite and > 0")):
        refused_at_initialisation(gust, version, start, text)
    accepted(gust, version, {"H": 120.0, "allow_any_length": True})
    accepted(gust, version, {"L": 60.0, "H": 30.0})                   # H = L/2 agrees
    accepted(gust, version, {"altitude": 19000.0, "amplitude": 10.0})


@pytest.mark.parametrize("version", VERSIONS)
def test_turbulence_parameters_are_checked_as_the_pythonfmu_fmu_checks_them(gust, version) -> None:
    for start, text in (({"shape": 0}, "'shape' must be 1 ('1-cos' gust) or 2 (von Karman turbulence), got 0"),
                        ({"shape": 2, "sigma": -1.0}, "'sigma' must be >= 0 (0 = CS-25 U_sigma), got -1 m/s"),
                        ({"shape": 2, "altitude": 19000.0}, "altitude 19000 m is outside the CS-25 turbulence range "
                                                            "[0, 18288] m (give an explicit 'sigma' instead)"),
                        ({"shape": 2, "MZFW": 0.0}, "'MZFW' must be finite and > 0"),
                        ({"shape": 2, "turbulence_scale": -762.0}, "'turbulence_scale' must be > 0"),
                        ({"shape": 2, "direction": 3}, "'direction' = 3 (oblique) is a '1-cos' gust direction"),
                        ({"shape": 2, "components": 1}, "'components' must be in 2..4096, got 1"),
                        ({"shape": 2, "components": 5000}, "'components' must be in 2..4096, got 5000"),
                        ({"shape": 2, "omega_min": 2.0, "omega_max": 1.0}, "'omega_min' = 2 rad/s and 'omega_max' = "
                                                                           "1 rad/s must satisfy 0 < omega_min"),
                        ({"shape": 2, "fade": -1.0}, "'fade' must be >= 0, got -1 s")):
        refused_at_initialisation(gust, version, start, text)
    accepted(gust, version, {"shape": 2, "altitude": 19000.0, "sigma": 2.0, "H": 500.0})   # H unused by turbulence


@pytest.mark.parametrize("version", VERSIONS)
def test_turbulence_resets_and_rolls_back_bit_identically(gust, version) -> None:
    start = {"shape": 2, "seed": 99, "t_start": 0.0, "fade": 0.05}
    drv = accepted(gust, version, start)
    v = inputs_for(gust, 40, 4)
    first = drv.run(gust.inputs, gust.outputs, v, H)
    assert np.std(first[:, gust.outputs.index("gust.w[1]")]) > 0.01
    drv.fmu.reset()
    drv.init(start)
    drv.run(gust.inputs, gust.outputs, v[:10], H)
    t10, state = drv.t, drv.get_state()
    np.testing.assert_array_equal(drv.run(gust.inputs, gust.outputs, v[10:], H), first[10:])
    drv.set_state(state)
    drv.t = t10
    np.testing.assert_array_equal(drv.run(gust.inputs, gust.outputs, v[10:], H), first[10:])
    drv.free_state(state)


@pytest.mark.parametrize("version", VERSIONS)
def test_outputs_read_during_initialisation_report_refused_parameters(gust, version) -> None:
    drv = gust.driver(version)
    enter(drv)
    drv.set(["H"], [200.0])
    fails(drv, "'H' = 200 m must be in the CS-25 range", drv.get, ["gust.w[1]"])
    drv.set(["H"], [20.0])
    assert drv.get(["gust.H"])[0] == 20.0
    drv.fmu.exitInitializationMode()


# ---------------------------------------------------------------------------------------------
# (d) resources: station count, start values
# ---------------------------------------------------------------------------------------------
def _field(k: int, value: int):
    def change(payload: bytearray) -> bytearray:
        payload[4 * k:4 * k + 4] = struct.pack("<I", value)
        return payload
    return change


def _start(k: int, value: float):
    def change(payload: bytearray) -> bytearray:
        payload[16 + 8 * k:24 + 8 * k] = struct.pack("<d", value)
        return payload
    return change


def _one_more_station(payload: bytearray) -> bytearray:
    """n + 1 stations with consistent counts (a 5-station resource) but the starts of 4: one start value short."""
    n, n_vars, n_starts = struct.unpack("<3I", payload[:12])
    payload[:12] = struct.pack("<3I", n + 1, n_vars + 5, n_starts + 1)
    return payload


@pytest.mark.parametrize("version", VERSIONS)
def test_a_resource_of_another_station_count_or_bad_start_values_is_refused(gust, flight, version, tmp_path) -> None:
    cases = [  # (block, payload change, consistent token?, text)
        (gust, _field(0, 5), False, "belongs to the instantiation token"),
        (gust, _field(0, 5), True, "a resource of another station count than modelDescription.xml"),
        (gust, _field(0, 3), True, "with 3 gust stations the block has 39 variables"),
        (gust, _field(0, 0), True, "0 gust stations: expected 1..250"),
        (gust, _one_more_station, True, "payload of 216 bytes, 26 start values and 0 monitoring stations need 224"),
        (gust, _field(3, 1), True, "1 monitoring stations: the block takes at most 0"),
        (gust, _start(10, 1.5), True, "the start value 1.5 of 'direction' is not an Int32"),
        (gust, _start(12, 2.0), True, "the start value 2 of 'allow_any_length' is not a Boolean"),
        (gust, _start(0, float("nan")), True, "the start value nan of 'H' is not finite"),
        (flight, _field(0, 1), True, "1 gust stations: the block has none"),
        (flight, _start(61, float("inf")), True, "the start value inf of 'aero.M[3]' is not finite"),
        (flight, lambda p: p[:-8], True, "payload of 504 bytes, 62 start values and 0 monitoring stations need 512"),
        (flight, _field(3, 101), True, "101 monitoring stations: the block takes at most 100"),
    ]
    for k, (block, change, consistent, text) in enumerate(cases):
        resource = (block.fmi[version].unz / "resources" / native_fmu.RESOURCE_FILE).read_bytes()
        refused_resource(block, version, tmp_path / f"case{k}", rewrite_payload(resource, change), consistent, text)


# ---------------------------------------------------------------------------------------------
# (e) huge values
# ---------------------------------------------------------------------------------------------
def finite_or_refused(drv: NativeDriver, call, *args):
    """``call(*args)``: its values all finite, or the error status with a logged reason (then None)."""
    before = len(drv.errors())
    try:
        values = call(*args)
    except FMICallException as exc:
        assert exc.status == 3 and len(drv.errors()) == before + 1
        return None
    assert values is None or np.all(np.isfinite(values)), values
    return True if values is None else values


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_huge_loads_give_finite_outputs_or_an_error_and_roll_back(flight, version, sign) -> None:
    v = loads(10, 3)
    drv = accepted(flight, version, {})
    first = drv.run(flight.inputs, flight.outputs, v[:5], H)
    state = drv.get_state()
    for k in range(6):                                               # one huge load at a time, then all
        for huge in ([sign * 1e308 if j == k else 0.0 for j in range(6)], [sign * 1e308] * 6):
            drv.set_state(state)
            drv.set(flight.inputs, huge)
            finite_or_refused(drv, drv.get, flight.outputs)
            if finite_or_refused(drv, drv.fmu.doStep, drv.t, H) is not None:
                finite_or_refused(drv, drv.get, flight.outputs)
    assert any("would become non-finite" in m or "is not finite" in m for m in drv.errors())
    drv.set_state(state)
    drv.free_state(state)
    again = accepted(flight, version, {})
    np.testing.assert_array_equal(np.vstack([first, drv.run(flight.inputs, flight.outputs, v[5:], H)]),
                                  again.run(flight.inputs, flight.outputs, v, H))


HUGE_GUST = ["H", "L", "Fg", "MLW", "MTOW", "MZFW", "Zmo", "altitude", "airspeed", "amplitude", "t_start",
             "station.x[1]", "station.x[4]"]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_huge_gust_parameters_give_finite_outputs_or_an_error(gust, version, sign) -> None:
    for name in HUGE_GUST:
        for extra in ({}, {"allow_any_length": True}, {"amplitude": 10.0}):
            drv = gust.driver(version)
            enter(drv)
            values = {**extra, name: sign * 1e308}
            drv.set(list(values), list(values.values()))
            if finite_or_refused(drv, drv.fmu.exitInitializationMode) is not None:
                for _ in range(150):                              # through the time of a gust
                    if finite_or_refused(drv, drv.get, gust.outputs) is None or \
                            finite_or_refused(drv, drv.fmu.doStep, drv.t, H) is None:
                        break
                    drv.t += H
            drv.fmu.freeInstance()
            gust.open.remove(drv)


HUGE_TURBULENCE = ["sigma", "turbulence_scale", "omega_min", "omega_max", "fade", "airspeed", "t_start", "Fg",
                   "station.x[4]"]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_huge_turbulence_parameters_give_finite_outputs_or_an_error(gust, version, sign) -> None:
    refused = 0
    for name in HUGE_TURBULENCE:
        drv = gust.driver(version)
        enter(drv)
        values = {"shape": 2, "t_start": 0.0, name: sign * 1e308}
        drv.set(list(values), list(values.values()))
        if finite_or_refused(drv, drv.fmu.exitInitializationMode) is None:
            refused += 1
        else:
            for _ in range(20):
                if finite_or_refused(drv, drv.get, gust.outputs) is None or \
                        finite_or_refused(drv, drv.fmu.doStep, drv.t, H) is None:
                    refused += 1
                    break
                drv.t += H
        drv.fmu.freeInstance()
        gust.open.remove(drv)
    assert refused >= 5                                                # most of them cannot give finite outputs


# ---------------------------------------------------------------------------------------------
# (f) the runtime's rules hold for these blocks
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_calls_out_of_sequence_and_wrong_accesses_are_errors_without_effect(block, version) -> None:
    drv = block.driver(version)
    fmu, out = drv.fmu, drv.vr[block.outputs[0]]
    fixed = "H" if block.kind == "gust_generator" else "mass"
    fails(drv, "out of sequence", fmu.doStep, 0.0, H)                    # before initialisation
    fails(drv, "out of sequence", get_real, drv, [out])
    fails(drv, "out of sequence", fmu.exitInitializationMode)
    enter(drv)
    fails(drv, f"'{block.outputs[0]}' is an output", set_real, drv, [out], [1.0])
    fails(drv, f"'{fixed}' must be finite, got nan", set_real, drv, [drv.vr[fixed]], [float("nan")])
    fmu.exitInitializationMode()
    fails(drv, f"'{fixed}' is a fixed parameter", set_real, drv, [drv.vr[fixed]], [1.0])
    fails(drv, "unknown value reference 9999", set_real, drv, [9999], [1.0])
    fails(drv, "unknown value reference 9999", get_real, drv, [9999])
    fails(drv, "is not the FMU's time", fmu.doStep, 0.5, H)
    if block.inputs:
        fails(drv, f"'{block.inputs[0]}' must be finite", set_real, drv, [drv.vr[block.inputs[0]]], [float("inf")])
    else:
        text = f"value reference {drv.vr['direction']} ('direction') is a Integer (Int32) variable, not Real"
        fails(drv, text, set_real, drv, [drv.vr["direction"]], [2.0])
        fails(drv, "'allow_any_length' is a fixed parameter", fmu.setBoolean, [drv.vr["allow_any_length"]], [True])
        get_int = fmu.getInteger if version == 2 else fmu.getInt32
        assert get_int([drv.vr["direction"]]) == [1] and fmu.getBoolean([drv.vr["allow_any_length"]]) == [False]
    v = inputs_for(block, 20, 1)
    fresh = block.driver(version)
    fresh.init()
    np.testing.assert_array_equal(drv.run(block.inputs, block.outputs, v, H),
                                  fresh.run(block.inputs, block.outputs, v, H))
    fmu.terminate()
    fails(drv, "out of sequence", fmu.doStep, drv.t, H)


@pytest.mark.parametrize("version", VERSIONS)
def test_the_integer_and_boolean_parameters_are_set_through_their_types(gust, version) -> None:
    drv = gust.driver(version)
    enter(drv)
    drv.set(["direction", "allow_any_length", "H"], [2, True, 150.0])
    drv.fmu.exitInitializationMode()
    drv.t = 0.0
    y = drv.run([], gust.outputs, np.zeros((150, 0)), H)
    w, v = (y[:, gust.outputs.index(f"gust.{c}[1]")] for c in "wv")
    assert np.all(w == 0.0) and np.max(v) > 1.0                       # lateral
    assert y[0, gust.outputs.index("gust.H")] == 150.0


@pytest.mark.parametrize("version", VERSIONS)
def test_instantiation_with_bad_arguments_gives_null_and_a_reason(block, version) -> None:
    raw = Raw(block, version)
    resources = block.fmi[version].unz / "resources"
    good = resources.as_uri().encode() if version == 2 else (str(resources) + "/").encode()
    raw.free(raw.instantiate(good))
    raw.refused("NULL or empty", None)
    raw.refused("no such file or directory", b"file:///nonexistent/resources" if version == 2 else b"/nonexistent")
    raw.refused("co-simulation only", good, kind=0)
    raw.refused("belongs to the instantiation token", good, guid=b"{00000000-0000-5000-8000-000000000000}")
    raw.refused("belongs to the instantiation token", good, guid=block.fmi[5 - version].md.guid.encode())
    raw.refused("instance name is NULL or empty", good, name=b"")


@pytest.mark.parametrize("version", VERSIONS)
def test_reset_returns_to_the_start_bit_identically(block, version) -> None:
    start = {"H": 25.0, "t_start": 0.2} if block.kind == "gust_generator" else {"delta_euler0[1]": 0.1}
    drv = accepted(block, version, start)
    v = inputs_for(block, 40, 4)
    first = drv.run(block.inputs, block.outputs, v, H)
    drv.fmu.reset()
    drv.init(start)
    np.testing.assert_array_equal(drv.run(block.inputs, block.outputs, v, H), first)
    drv.fmu.reset()                                                  # the start values again, not `start`
    drv.init()
    fresh = accepted(block, version, {})
    np.testing.assert_array_equal(drv.run(block.inputs, block.outputs, v, H),
                                  fresh.run(block.inputs, block.outputs, v, H))


@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_state_rolls_back_a_step_bit_identically_also_serialised(block, gust, flight, version) -> None:
    drv = accepted(block, version, {"t_start": 0.05} if block.kind == "gust_generator" else {})
    v = inputs_for(block, 30, 6)
    drv.run(block.inputs, block.outputs, v[:10], H)
    t10, state = drv.t, drv.get_state()
    ahead = drv.run(block.inputs, block.outputs, v[10:], H)
    drv.set_state(state)
    drv.t = t10
    np.testing.assert_array_equal(drv.run(block.inputs, block.outputs, v[10:], H), ahead)
    data = drv.serialize(state)
    elsewhere = block.driver(version)                                # a new instance, not initialised
    restored = elsewhere.deserialize(data)
    elsewhere.set_state(restored)
    elsewhere.t = t10
    np.testing.assert_array_equal(elsewhere.run(block.inputs, block.outputs, v[10:], H), ahead)
    other = (flight if block is gust else gust).driver(version)      # another block's FMU
    fails(other, "the FMU state belongs to the FMU", other.deserialize, data)
    for s in (state, restored):
        drv.free_state(s)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_state_taken_in_initialisation_mode_restores_its_parameters(block, version) -> None:
    name, value = ("H", 12.0) if block.kind == "gust_generator" else ("delta_euler0[3]", 0.2)
    drv = block.driver(version)
    enter(drv)
    drv.set([name], [value])
    state = drv.get_state()
    drv.fmu.exitInitializationMode()
    v = inputs_for(block, 15, 2)
    first = drv.run(block.inputs, block.outputs, v, H)
    drv.set_state(state)                                             # back to initialisation mode, name = value
    drv.free_state(state)
    drv.fmu.exitInitializationMode()
    drv.t = 0.0
    np.testing.assert_array_equal(drv.run(block.inputs, block.outputs, v, H), first)
