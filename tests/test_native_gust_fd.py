"""Native GustGenerator and FlightDynamics6DOF FMUs (FMI 2.0 and 3.0, fmus/native): model descriptions like the
pythonfmu FMUs' of the same start values, every output equal to the pythonfmu FMU's to 1e-9 (whole gusts of several
gradients, lengths, directions, F_g from the masses and explicit amplitudes; 60 s of trimmed flight, an attitude
disturbance, random loads at 10 ms and 2 ms with an apparent mass), FMI 3.0 equal to FMI 2.0 bit for bit,
reproducible and checked exports. The strict behaviour and the probe cases are in test_native_gust_fd_strict."""
from __future__ import annotations

import subprocess

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_driver import Pool
from native_support import NativeValueBlock, per_output_errors

from gustrom.builder.export import native_fmu
from gustrom.builder.export.fmi_common import FmuExportError
from gustrom.core.gust import flight_profile_alleviation
from gustrom.core.turbulence import turbulence_intensity

POOL = Pool()
GUST_STATIONS = {"station.x[1]": 12.0, "station.x[2]": 3.5, "station.x[3]": -8.0, "station.x[4]": -26.0}
ADDED = {"added_mass[1,1]": 3.0e4, "added_mass[2,2]": 4.0e4, "added_mass[3,3]": 6.0e4,
         "added_mass[4,4]": 1.0e6, "added_mass[5,5]": 4.0e6, "added_mass[6,6]": 2.0e6,
         "added_mass[1,3]": 2.0e3, "added_mass[3,1]": 2.5e3, "added_mass[3,5]": -1.5e5,
         "added_mass[5,3]": -1.2e5, "added_mass[2,4]": 1.0e4, "added_mass[4,2]": 1.0e4}
"""An apparent-mass matrix coupling surge, heave, pitch, sway and roll, slightly non-symmetric."""
FLIGHT_START = {**ADDED, "mass": 180000.0, "Ixz": 1.2e6, "max_step": 0.004}


@pytest.fixture(autouse=True)
def _free_python_instances():
    yield
    POOL.free_all()


@pytest.fixture(scope="module")
def gust(tmp_path_factory):
    g = NativeValueBlock("gust_generator", tmp_path_factory.mktemp("native_gust"), {**GUST_STATIONS, "H": 30.0}, 4)
    yield g
    g.close_all()


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    f = NativeValueBlock("flight_dynamics", tmp_path_factory.mktemp("native_flight"), FLIGHT_START)
    yield f
    f.close_all()


def python_run(block: NativeValueBlock, v: np.ndarray, h: float, start: dict | None = None) -> np.ndarray:
    """The pythonfmu FMU: set v[n] at t_n, read the outputs, step by h (t_n summed as NativeDriver.run does)."""
    drv = POOL.open_fmu(block.python.unz, block.python.md)
    drv.init(start)
    vr_in, vr_out = [drv.vr[n] for n in block.inputs], [drv.vr[n] for n in block.outputs]
    y, t = np.empty((len(v), len(block.outputs))), 0.0
    for n in range(len(v)):
        if vr_in:
            drv.fmu.setReal(vr_in, list(v[n]))
        y[n] = drv.fmu.getReal(vr_out)
        drv.fmu.doStep(t, h)
        t += h
    POOL.close(drv)
    return y


def native_run(block: NativeValueBlock, version: int, v: np.ndarray, h: float, start: dict | None = None) -> np.ndarray:
    drv = block.driver(version)
    drv.init(start)
    y = drv.run(block.inputs, block.outputs, v, h)
    assert drv.errors() == []
    drv.close()
    block.open.remove(drv)
    return y


def compare(block: NativeValueBlock, v: np.ndarray, h: float, start: dict | None = None) -> tuple[np.ndarray, float]:
    """(native outputs, largest per-output relative difference from the pythonfmu FMU); FMI 3 = FMI 2 bit for bit."""
    y2 = native_run(block, 2, v, h, start)
    np.testing.assert_array_equal(native_run(block, 3, v, h, start), y2)
    errors = per_output_errors(y2, python_run(block, v, h, start), block.units)
    assert np.all(errors < 1e-9), {n: e for n, e in zip(block.outputs, errors) if not e < 1e-9}
    return y2, float(np.max(errors))


# ---------------------------------------------------------------------------------------------
# model description
# ---------------------------------------------------------------------------------------------
def _start(v) -> object:
    if v.start is None:
        return None
    return {"Boolean": lambda s: s in ("true", "1"), "Integer": int}.get(v.type, float)(v.start)


def _variables(md) -> list[tuple]:
    """(name, vr, type, causality, variability, unit, description, start) with the FMI 3 type names mapped."""
    kind = {"Float64": "Real", "Int32": "Integer"}
    return [(v.name, v.valueReference, kind.get(v.type, v.type), v.causality, v.variability, v.unit, v.description,
             _start(v)) for v in md.modelVariables if v.causality != "independent"]


def _structure(md) -> tuple:
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    units = {u.name: tuple(getattr(u.baseUnit, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor"))
             for u in md.unitDefinitions}
    return deps, sorted(u.variable.name for u in md.initialUnknowns), units


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["gust", "flight"])
def test_model_descriptions_validate_and_match_the_pythonfmu_fmus(gust, flight, kind, version) -> None:
    block = gust if kind == "gust" else flight
    fmu = block.fmi[version]
    assert validate_fmu(str(fmu.fmu)) == []
    native, python = _variables(fmu.md), _variables(block.python.md)
    assert [row[:-1] for row in native] == [row[:-1] for row in python]
    for a, b in zip(native, python):   # pythonfmu writes 16 digits: its start value may be 1 ulp off the slave's
        assert a[-1] == b[-1] or a[-1] == pytest.approx(b[-1], rel=3e-16, abs=0.0), (a, b)
    deps, initial, units = _structure(fmu.md)
    py_deps, py_initial, py_units = _structure(block.python.md)
    assert deps == py_deps and initial == py_initial
    assert units == py_units
    resource = (fmu.unz / "resources" / native_fmu.RESOURCE_FILE).read_bytes()
    assert fmu.md.guid == native_fmu.instantiation_token(resource, version)
    cs = fmu.md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.needsExecutionTool
    if kind == "flight":
        assert deps["loads.F[3]"] == [f"aero.{a}[{i}]" for a in "FM" for i in (1, 2, 3)] and deps["euler[2]"] == []


def test_the_start_values_of_the_build_are_those_of_the_resource(gust, flight) -> None:
    """The model description's start values are the payload's (value references 1..n_starts)."""
    for block in (gust, flight):
        md = block.fmi[2].md
        data = (block.fmi[2].unz / "resources" / native_fmu.RESOURCE_FILE).read_bytes()
        n_vars, n_starts = np.frombuffer(data[24:40], "<u4")[1:3]
        assert n_vars == len(md.modelVariables)
        starts = np.frombuffer(data[40:40 + 8 * int(n_starts)], "<f8")
        np.testing.assert_array_equal(starts, [float(_start(v)) for v in md.modelVariables[:n_starts]])
        drv = block.driver(2)
        drv.init()
        reals = [v.name for v in md.modelVariables[:n_starts] if v.type == "Real"]
        np.testing.assert_array_equal(drv.get(reals), [float(_start(v)) for v in md.modelVariables if v.name in reals])
    assert {v.name: _start(v) for v in gust.fmi[2].md.modelVariables}["H"] == 30.0


# ---------------------------------------------------------------------------------------------
# GustGenerator
# ---------------------------------------------------------------------------------------------
GUST_CASES = {
    "built H, F_g from the masses": {},
    "short gust, Fg": {"H": 9.0, "Fg": 0.9, "t_start": 0.3},
    "L = 2 H, lateral": {"L": 214.0, "direction": 2, "altitude": 3000.0},
    "oblique (45°)": {"H": 30.0, "direction": 3},
    "explicit amplitude, any length": {"amplitude": 12.5, "allow_any_length": True, "H": 150.0, "t_start": 0.0},
    "stratosphere, other masses": {"altitude": 15000.0, "MLW": 60000.0, "MTOW": 78000.0, "MZFW": 58000.0,
                                   "Zmo": 12500.0, "airspeed": 230.0, "H": 45.0},
}


@pytest.mark.parametrize("case", list(GUST_CASES))
def test_gust_generator_matches_the_pythonfmu_fmu_over_a_whole_gust(gust, case) -> None:
    start = GUST_CASES[case]
    h, speed = 0.002, start.get("airspeed", 0.85 * 299.5)
    gradient = start.get("L", 0.0) / 2 or start.get("H", 30.0)
    t_end = start.get("t_start", 1.0) + (12.0 + 26.0 + 2 * gradient) / speed + 0.1
    n = int(t_end / h)
    y, _ = compare(gust, np.zeros((n, 0)), h, start)
    values = y[:, gust.outputs.index("gust.v[4]" if start.get("direction") == 2 else "gust.w[4]")]
    assert abs(values[0]) == 0.0 and abs(values[-1]) == 0.0 and np.max(np.abs(values)) > 5.0   # in and out


def test_gust_generator_outputs_in_initialisation_mode_are_those_at_the_start_time(gust) -> None:
    """The native FMU evaluates its outputs during initialisation (the pythonfmu FMU reports its start values 0)."""
    drv = gust.driver(3)
    drv.fmu.enterInitializationMode(startTime=1.05)
    drv.set(["H"], [20.0])
    before = drv.get(gust.outputs)
    drv.fmu.exitInitializationMode()
    np.testing.assert_array_equal(drv.get(gust.outputs), before)
    assert before[gust.outputs.index("gust.H")] == 20.0 and before[gust.outputs.index("gust.w[1]")] < -1.0


TURBULENCE_CASES = {
    "vertical, U_sigma from the masses": {"shape": 2, "seed": 7, "t_start": 0.5},
    "lateral, explicit sigma, negative seed, no fade": {"shape": 2, "direction": 2, "seed": -123456, "sigma": 3.0,
                                                        "fade": 0.0, "components": 64, "omega_max": 40.0},
    "two cosines, long scale, stratosphere, Fg": {"shape": 2, "components": 2, "turbulence_scale": 2500.0,
                                                  "altitude": 15000.0, "Fg": 0.8, "omega_min": 0.5},
}


@pytest.mark.parametrize("case", list(TURBULENCE_CASES))
def test_gust_generator_turbulence_matches_the_pythonfmu_fmu(gust, case) -> None:
    """Von Karman turbulence (gustrom_turbulence.c against gustrom/core/turbulence_signal.py): every output to
    1e-9 over 8 s at 4 ms, still air before the front, sigma as CS-25.341(b)(3) gives it."""
    start = TURBULENCE_CASES[case]
    y, _ = compare(gust, np.zeros((2000, 0)), 0.004, start)
    name = "gust.v[4]" if start.get("direction") == 2 else "gust.w[4]"
    values = y[:, gust.outputs.index(name)]
    t4 = start.get("t_start", 1.0) + (12.0 + 26.0) / (0.85 * 299.5)        # the front at station 4
    t = 0.004 * np.arange(2000)
    assert np.all(values[t < t4] == 0.0) and np.std(values[t > t4 + 2.5]) > 0.1
    fg = start.get("Fg") or flight_profile_alleviation(190000.0, 260000.0, 180000.0, 13100.0)
    sigma = start.get("sigma") or turbulence_intensity(start.get("altitude", 10000.0), fg)
    assert y[0, gust.outputs.index("gust.sigma")] == pytest.approx(sigma, rel=1e-15)
    assert np.all(y[:, gust.outputs.index("gust.U_ds")] == 0.0)


def test_gust_generator_turbulence_is_frozen_station_i_sees_station_1_delayed(gust) -> None:
    """w_i(t) = w_1(t - (x_1 - x_i) / U): at 250 m/s the delays of the stations at 3.5, -8, -26 m are 17, 40 and 76
    steps of 2 ms; equal to 1e-10 of the largest value (the time sums round), rates too."""
    start = {"shape": 2, "seed": 5, "airspeed": 250.0, "t_start": 0.0, "fade": 0.3}
    y = native_run(gust, 2, np.zeros((1500, 0)), 0.002, start)
    for name in ("gust.w", "gust.w_dot"):
        first = y[:, gust.outputs.index(f"{name}[1]")]
        scale = np.max(np.abs(first))
        for i, delay in ((2, 17), (3, 40), (4, 76)):
            late = y[:, gust.outputs.index(f"{name}[{i}]")]
            assert np.max(np.abs(late[delay:] - first[:-delay])) < 1e-10 * scale, (name, i)
            assert np.all(late[:delay] == 0.0)


def test_gust_generator_turbulence_seeds_give_other_realisations(gust) -> None:
    one, other = (native_run(gust, 2, np.zeros((500, 0)), 0.01, {"shape": 2, "seed": s, "t_start": 0.0})
                  for s in (1, 2))
    k = gust.outputs.index("gust.w[1]")
    assert np.corrcoef(one[200:, k], other[200:, k])[0, 1] < 0.5 and np.std(one[200:, k]) > 0.1


# ---------------------------------------------------------------------------------------------
# FlightDynamics6DOF
# ---------------------------------------------------------------------------------------------
def test_flight_dynamics_matches_the_pythonfmu_fmu_in_60_s_of_trimmed_flight(tmp_path) -> None:
    block = NativeValueBlock("flight_dynamics", tmp_path)    # the default aircraft: trim.F balances it exactly
    y, _ = compare(block, np.zeros((6001, 6)), 0.01)
    position = y[:, block.outputs.index("position[1]")]
    assert position[-1] == pytest.approx(60.0 * 0.85 * 299.5, rel=1e-9)     # the outputs at t = 60 s
    assert np.max(np.abs(y[:, block.outputs.index("load_factor")] - np.cos(0.03))) < 1e-9
    block.close_all()


def test_flight_dynamics_matches_the_pythonfmu_fmu_after_an_attitude_disturbance(flight) -> None:
    start = {"delta_euler0[1]": 0.05, "delta_euler0[2]": 0.03, "delta_euler0[3]": -0.02, "aero.M[2]": 2.0e5}
    y, _ = compare(flight, np.tile([0.0, 0.0, 0.0, 0.0, 2.0e5, 0.0], (2000, 1)), 0.01, start)
    assert np.max(np.abs(y[:, flight.outputs.index("rates[2]")])) > 1e-3


@pytest.mark.parametrize("h, n", [(0.01, 1500), (0.002, 3000)])
def test_flight_dynamics_matches_the_pythonfmu_fmu_under_random_loads(flight, h, n) -> None:
    rng = np.random.default_rng(int(h * 1e3))
    scale = np.array([5e4, 5e4, 2e5, 1e6, 3e6, 1e6])
    loads = scale * np.cumsum(rng.standard_normal((n, 6)), axis=0) / np.sqrt(n)  # a random walk: smooth enough
    y, _ = compare(flight, loads, h)
    assert np.max(np.abs(y[:, flight.outputs.index("loads.F[3]")])) > 1e4


# ---------------------------------------------------------------------------------------------
# export
# ---------------------------------------------------------------------------------------------
def test_exports_are_reproducible_and_the_token_follows_the_start_values(gust, flight, tmp_path) -> None:
    native_fmu._compile.cache_clear()
    again = native_fmu.build_native_flight_dynamics(tmp_path / "a", FLIGHT_START, 2)
    assert again.read_bytes() == flight.fmi[2].fmu.read_bytes()
    other = native_fmu.build_native_flight_dynamics(tmp_path / "b", {**FLIGHT_START, "mass": 180000.0000001}, 2)
    assert fmpy.read_model_description(str(other)).guid != flight.fmi[2].md.guid
    assert flight.fmi[2].md.guid != flight.fmi[3].md.guid
    g = native_fmu.build_native_gust_generator(tmp_path / "c", 5, None, 3)
    assert len([v for v in fmpy.read_model_description(str(g)).modelVariables if v.name.startswith("gust.w[")]) == 5
    lib = {b.kind: next((b.fmi[2].unz / "binaries").glob("*/*.so")).read_bytes() for b in (gust, flight)}
    assert lib["gust_generator"] == lib["flight_dynamics"]            # one binary of the sources for every block


def test_the_exporter_rejects_bad_start_values_station_counts_and_versions(tmp_path, monkeypatch) -> None:
    cases = [(lambda: native_fmu.build_native_flight_dynamics(tmp_path, {"mas": 1.0}), "unknown variables \\['mas'\\]"),
             (lambda: native_fmu.build_native_flight_dynamics(tmp_path, {"euler[1]": 1.0}), "is an output"),
             (lambda: native_fmu.build_native_flight_dynamics(tmp_path, {"mass": float("nan")}), "must be finite"),
             (lambda: native_fmu.build_native_gust_generator(tmp_path, 3, {"direction": 2**31}), "Int32"),
             (lambda: native_fmu.build_native_gust_generator(tmp_path, 0), "n_stations must be an integer in 1..250"),
             (lambda: native_fmu.build_native_gust_generator(tmp_path, 251), "1..250"),
             (lambda: native_fmu.build_native_flight_dynamics(tmp_path, None, 4), "fmi_version must be 2 or 3")]
    for build, text in cases:
        with pytest.raises(FmuExportError, match=text):
            build()
    edge = NativeValueBlock("gust_generator", tmp_path / "edge", {"direction": -2**31}, 2, python=False)
    drv = edge.driver(2)                                              # the payload holds any Int32
    with pytest.raises(FMICallException):
        drv.init()
    assert "'direction' must be 1 (vertical), 2 (lateral) or 3 (oblique, 45 deg), got -2147483648" in drv.errors()[0]
    edge.close_all()
    monkeypatch.setattr(native_fmu, "c_compiler", lambda: None)
    with pytest.raises(native_fmu.NoCompilerError, match="no C compiler"):
        native_fmu.build_native_gust_generator(tmp_path)


def test_the_sources_in_the_fmu_are_warning_free_c99(gust) -> None:
    sources = gust.fmi[3].unz / "sources"
    assert {"gustrom_gust_generator.c", "gustrom_flight_dynamics.c", "gustrom_values.c"} <= {p.name for p in
                                                                                             sources.glob("*.c")}
    for c in sorted(sources.glob("*.c")):
        subprocess.run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", c.name],
                       cwd=sources, check=True, capture_output=True, text=True)
