"""Both ROM FMUs (CoupledGustROM, GustROM) on small random models: model description, exact rate-hold
stepping against an independent SciPy reference, feedthrough, reproducible bytes, checked resources,
non-finite inputs and reset. The FMU-specific behaviour is in test_fmu_coupled_rom / test_fmu_gust_rom."""
from __future__ import annotations

import hashlib
import zipfile
from dataclasses import replace
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_driver import (Pool, expect_init_input_error, expect_step_error, max_rel_error, random_model,
                        rate_hold_reference, run_held, van_loan)

from gustrom.builder.export.fmu_export import FmuExportError, build_coupled_rom, build_gust_rom
from gustrom.core.signals import (AERO_ROM_SIGNALS, GAF_UNIT, MOTION_INPUTS, MOTION_RATES, TRACE_SIGNALS,
                                  aero_rom_variables, coupled_rom_variables, gust_inputs, station_signals)

NG = 3
STATIONS = np.array([8.0, -1.5, -12.0])
W, WD = gust_inputs("vertical", NG)
#: The monitoring stations whose loads the models output (one of each kind of axes).
LOADS = (("wing_root", "local"), ("fin", "body"))
KINDS = {
    # kind: (builder, resource, variables, model inputs, rates, outputs, extras, quiet output, B' scale)
    "coupled": (build_coupled_rom, "coupled_rom.npz", coupled_rom_variables(LOADS), W, WD,
                TRACE_SIGNALS + station_signals(LOADS), {"station_x": STATIONS, "initial_map": np.zeros((6, 6))},
                None, 0.1),
    "aero": (build_gust_rom, "gust_rom.npz", aero_rom_variables(LOADS), MOTION_INPUTS + W, MOTION_RATES + WD,
             AERO_ROM_SIGNALS + station_signals(LOADS, aerodynamic_only=True),
             {"station_x": STATIONS, "added_mass": np.eye(6)}, "Mz", 0.0),
}
POOL = Pool()


@pytest.fixture(autouse=True)
def _free_instances():
    yield
    POOL.free_all()


class Rom:
    """A small ROM FMU of one kind, extracted, with its model and variable names."""

    def __init__(self, kind: str, root: Path) -> None:
        self.kind = kind
        build, self.resource, self.variables, inputs, rates, outputs, extras, quiet, scale = KINDS[kind]
        quiet_rows = [k for k, s in enumerate(outputs) if s.name == quiet]
        self.model = random_model(inputs, rates, outputs, 6, 3, extras, {"direction": "vertical"}, quiet_rows, scale)
        self.build = build
        self.file = self.model.save(root / "model.npz")
        self.fmu = build(root / "out", self.file)
        self.unz = root / "unzipped"
        fmpy.extract(str(self.fmu), str(self.unz))
        self.md = fmpy.read_model_description(str(self.fmu))
        self.inputs = [s.name for s in (*self.model.inputs, *self.model.rates)]
        self.outputs = [self.variables[n] for n in self.model.output_names]

    def run(self, v: np.ndarray, h: float, drv=None) -> np.ndarray:
        drv = drv or self.started()
        y = run_held(drv, self.inputs, self.outputs, v, h)
        POOL.close(drv)
        return y

    def started(self, start: dict | None = None):
        drv = POOL.open_fmu(self.unz, self.md)
        drv.init(start)
        return drv

    def reference(self, v: np.ndarray, h: float) -> np.ndarray:
        m = len(self.model.inputs)
        return rate_hold_reference(self.model, v[:, :m], v[:, m:], h)

    def tampered(self, tmp_path: Path, data: bytes | None = None, sha: str | None = None):
        return POOL.tampered(self.unz, self.md, tmp_path, self.resource, data, sha)


@pytest.fixture(scope="module", params=sorted(KINDS))
def rom(request, tmp_path_factory) -> Rom:
    return Rom(request.param, tmp_path_factory.mktemp(f"rom_{request.param}"))


def test_model_description_units_and_dependencies(rom) -> None:
    assert validate_fmu(str(rom.fmu)) == []
    var = {v.name: v for v in rom.md.modelVariables}
    assert [v.name for v in rom.md.modelVariables if v.causality == "input"] == rom.inputs
    assert [v.name for v in rom.md.modelVariables if v.causality == "output"] == rom.outputs
    for s in (*rom.model.inputs, *rom.model.rates):
        assert var[s.name].unit == s.unit and var[s.name].description
    for s in rom.model.outputs:
        assert var[rom.variables[s.name]].unit == s.unit and var[rom.variables[s.name]].description
    for i in range(1, NG + 1):
        assert var[f"station.x[{i}]"].causality == "calculatedParameter" and var[f"station.x[{i}]"].variability == "fixed"
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in rom.md.outputs}
    d = np.hstack([rom.model.D + rom.model.C @ rom.model.B_rate, rom.model.D_rate])
    for k, name in enumerate(rom.outputs):
        assert sorted(deps[name]) == sorted(rom.inputs[j] for j in np.flatnonzero(d[k]))
    if rom.kind == "aero":                        # D = D' = 0 and B' = 0: no feedthrough at all
        assert deps["aero.M[3]"] == []
    with zipfile.ZipFile(rom.fmu) as zf:
        xml = zf.read("modelDescription.xml").decode()
    assert f'<Unit name="{GAF_UNIT}" />' in xml or f'<Unit name="{GAF_UNIT}"/>' in xml   # sqrt(kg): no BaseUnit


def test_start_outputs_and_stations(rom) -> None:
    drv = rom.started()
    np.testing.assert_array_equal(drv.get([f"station.x[{i}]" for i in range(1, NG + 1)]), STATIONS)
    v = np.zeros(len(rom.inputs))
    v[[1, -2]] = -1.5, 0.25
    for name, value in zip(rom.inputs, v):
        drv.set(name, value)
    m = len(rom.model.inputs)
    # the state started from zero inputs at initialisation; z = xi + B' u follows the new inputs
    expected = (rom.model.D + rom.model.C @ rom.model.B_rate) @ v[:m] + rom.model.D_rate @ v[m:]
    np.testing.assert_allclose(drv.get(rom.outputs), expected, rtol=1e-13, atol=1e-13)
    POOL.close(drv)


def test_steps_match_an_independent_reference_to_1e9(rom) -> None:
    h, n = 0.02, 250
    v = np.random.default_rng(7).standard_normal((n, len(rom.inputs)))
    assert max_rel_error(rom.run(v, h), rom.reference(v, h)) < 1e-9


def test_variable_step_sizes_are_exact(rom) -> None:
    drv = rom.started()
    steps = [0.01, 0.03, 0.01, 0.2, 0.03] * 6
    rng = np.random.default_rng(11)
    vs = rng.standard_normal((len(steps), len(rom.inputs)))
    t, ys = 0.0, []
    for h, v in zip(steps, vs):
        drv.fmu.setReal([drv.vr[n] for n in rom.inputs], list(v))
        drv.fmu.doStep(t, h)
        t += h
        ys.append(drv.get(rom.outputs))
    POOL.close(drv)
    m = len(rom.model.inputs)
    xi = np.zeros(rom.model.order)                # the independent reference, one step at a time
    for h, v, y in zip(steps, vs, ys):
        phi, gam0, gam1 = van_loan(rom.model, h)
        xi = phi @ xi + gam0 @ v[:m] + gam1 @ (h * v[m:])
        expected = rom.model.C @ xi + (rom.model.D + rom.model.C @ rom.model.B_rate) @ v[:m] + rom.model.D_rate @ v[m:]
        np.testing.assert_allclose(y, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_outputs_follow_the_inputs_without_a_step(rom) -> None:
    drv = rom.started()
    drv.set(rom.inputs[0], 2.0)
    drv.fmu.doStep(0.0, 0.1)
    y1 = drv.get(rom.outputs)
    drv.set(rom.inputs[0], 0.0)     # a jump of u without a step: D u and the jump B' du of z = xi + B' u
    y2 = drv.get(rom.outputs)
    np.testing.assert_allclose(y1 - y2, 2.0 * (rom.model.D[:, 0] + rom.model.C @ rom.model.B_rate[:, 0]),
                               rtol=1e-12, atol=1e-12)
    m = len(rom.model.inputs)
    drv.set(rom.inputs[m + 1], 3.0)  # a rate enters the outputs through D' only
    np.testing.assert_allclose(drv.get(rom.outputs) - y2, 3.0 * rom.model.D_rate[:, 1], rtol=1e-12, atol=1e-12)
    POOL.close(drv)


def test_reproducible_bytes_and_canonical_resource(rom, tmp_path) -> None:
    again = rom.build(tmp_path / "a", rom.file)
    resaved = rom.build(tmp_path / "b", rom.model.save(tmp_path / "other_name.npz"))
    assert again.read_bytes() == rom.fmu.read_bytes() == resaved.read_bytes()
    changed = rom.build(tmp_path / "c", replace(rom.model, A=rom.model.A * (1 + 1e-15)).save(tmp_path / "c.npz"))
    assert changed.read_bytes() != rom.fmu.read_bytes()


def test_flipped_bytes_in_the_resource_give_fmi2error_host_survives(rom, tmp_path) -> None:
    data = bytearray((rom.unz / "resources" / rom.resource).read_bytes())
    for k in range(200, 210):
        data[k] ^= 0xFF
    POOL.expect_init_error(rom.tampered(tmp_path, bytes(data)), "SHA-256")
    POOL.expect_init_error(rom.tampered(tmp_path / "sha", sha="0" * 64), "SHA-256")
    good = rom.started()               # the host carries on
    good.fmu.doStep(0.0, 0.01)
    POOL.close(good)


def _other_models(model):
    """(model changed so that it no longer fits the FMU, text the error must contain)."""
    return [
        (replace(model, outputs=model.outputs[::-1], C=model.C[::-1], D=model.D[::-1], D_rate=model.D_rate[::-1]),
         "outputs"),
        (replace(model, inputs=model.inputs[:-1], rates=model.rates[:-1], B=model.B[:, :-1],
                 B_rate=model.B_rate[:, :-1], D=model.D[:, :-1], D_rate=model.D_rate[:, :-1]), "inputs"),
        (replace(model, extras={**model.extras, "station_x": STATIONS + [0.0, 0.0, 0.5]}), "station_x"),
        (replace(model, info={"direction": "lateral"}), "lateral"),
        (replace(model, A=model.A[:5, :5], B=model.B[:5], B_rate=model.B_rate[:5], C=model.C[:, :5],
                 states=model.states[:5], extras={**model.extras, **({"initial_map": np.zeros((5, 6))}
                                                                     if "initial_map" in model.extras else {})}),
         "order"),
    ]


@pytest.mark.parametrize("case", range(5))
def test_a_model_that_does_not_fit_gives_fmi2error(rom, tmp_path, case) -> None:
    other, text = _other_models(rom.model)[case]
    data = other.to_bytes()
    POOL.expect_init_error(rom.tampered(tmp_path, data, hashlib.sha256(data).hexdigest()), text)


def test_a_file_that_is_no_model_gives_fmi2error(rom, tmp_path) -> None:
    import io
    buf = io.BytesIO()
    np.savez(buf, A=np.eye(2), labels=np.array([{"a": 1}], dtype=object))   # pickled objects are refused
    data = buf.getvalue()
    POOL.expect_init_error(rom.tampered(tmp_path, data, hashlib.sha256(data).hexdigest()), "not a valid gustrom model")


def test_the_builder_rejects_a_bad_file(rom, tmp_path) -> None:
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(FmuExportError, match="junk.npz: not a valid gustrom model"):
        rom.build(tmp_path, tmp_path / "junk.npz")
    no_stations = replace(rom.model, extras={}, info={})
    with pytest.raises(FmuExportError, match="no gust stations"):
        rom.build(tmp_path, no_stations.save(tmp_path / "bare.npz"))


def test_nan_input_gives_fmi2error_and_reset_recovers(rom) -> None:
    drv = rom.started()
    drv.set(rom.inputs[0], 1.0)
    for k in range(5):
        drv.fmu.doStep(0.01 * k, 0.01)
    assert np.any(drv.get(rom.outputs) != 0.0)
    expect_step_error(drv, rom.inputs[-1], 0.05, 0.01)
    with pytest.raises(FMICallException):  # stays in the error state until reset
        drv.fmu.doStep(0.05, 0.01)
    drv.fmu.reset()
    drv.init()
    np.testing.assert_array_equal(drv.get(rom.outputs), np.zeros(len(rom.outputs)))
    v = np.random.default_rng(4).standard_normal((30, len(rom.inputs)))
    assert max_rel_error(rom.run(v, 0.01, drv), rom.reference(v, 0.01)) < 1e-9     # a fresh run


def test_nan_input_at_initialisation_gives_fmi2error(rom) -> None:
    drv = POOL.open_fmu(rom.unz, rom.md)
    expect_init_input_error(drv, rom.inputs[len(rom.model.inputs) + 1])
    POOL.release(drv)
