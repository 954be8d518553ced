"""The native FMUs of a build against its pythonfmu FMUs (the oracle) on every harness case, every output, and the
compiled master's process without libpython (coarse build)."""
from __future__ import annotations

import numpy as np
import pytest

from gustrom.core.signals import STATION_LOAD_NAMES
from gustrom.harness.cosim import Interface
from gustrom.harness.system import SYSTEMS, GustSystem

pytestmark = pytest.mark.slow
#: A difference may be RTOL of the output's peak or, for an output whose peak stays below QUIET of the largest
#: peak of the outputs of its unit (lateral motion and loads in a vertical gust, driven by round-off), of that.
#: A component of a monitoring station's force or moment is held to RTOL of the largest peak of that vector's
#: components (the station's force or moment of the same FMU): round-off in a rotated vector scales with the
#: vector, and a small in-plane component (a root's spanwise force, a few N beside kN of shear) carries it.
RTOL = 1e-9
QUIET = 1e-4
STATION_COMPONENTS = {c for comps in STATION_LOAD_NAMES.values() for c in comps}


@pytest.fixture(scope="module")
def sets(coarse_build):
    out = coarse_build[0]
    return GustSystem(out, "native"), GustSystem(out, "python")


def _every_output(gs: GustSystem, system: str, case) -> list[tuple[str, str]]:
    return [(n, o) for n in gs.members(system, case) for o in Interface(n, gs.fmus[n]).outputs]


def _run(gs: GustSystem, system: str, case, record):
    with gs.open(system, case) as master:
        return master.run(gs.start_values(system, case), case.t_end, case.dt, record)


def _units(gs: GustSystem, record) -> dict[tuple[str, str], str]:
    interfaces = {n: Interface(n, gs.fmus[n]) for n, _ in record}
    return {(n, o): str(interfaces[n].variables[o].unit or interfaces[n].variables[o].declaredType or "")
            for n, o in record}


def _vector(key: tuple[str, str], unit: str) -> tuple[str, ...]:
    """A station output's (FMU, station, unit): the vector whose components share a scale; else the output."""
    fmu, name = key
    station, _, comp = name.rpartition(".")
    return (fmu, station, unit) if comp in STATION_COMPONENTS else key


@pytest.mark.parametrize("system", SYSTEMS)
def test_native_fmus_reproduce_the_pythonfmu_fmus_on_every_case_and_output(sets, system) -> None:
    native, python = sets
    worst = 0.0
    for case in native.cases:
        record = _every_output(native, system, case)
        a, b = _run(native, system, case, record), _run(python, system, case, record)
        units = _units(native, record)
        peak = {k: float(np.max(np.abs(b[k]))) for k in record}
        unit_peak = {u: max(peak[k] for k in record if units[k] == u) for u in set(units.values())}
        vector_peak = {_vector(k, units[k]): 0.0 for k in record}
        for k in record:
            vector_peak[_vector(k, units[k])] = max(vector_peak[_vector(k, units[k])], peak[k])
        moved = 0
        for k in record:
            err = float(np.max(np.abs(a[k] - b[k])))
            quiet = peak[k] < QUIET * unit_peak[units[k]]
            scale = unit_peak[units[k]] if quiet else max(peak[k], vector_peak[_vector(k, units[k])])
            assert err <= RTOL * scale, (case.name, k, err, peak[k], scale)
            if not quiet and peak[k] > 0:
                moved += 1
                worst = max(worst, err / peak[k])
        assert moved >= 10, (case.name, system)         # the case moves the outputs compared
    print(f"{system}: largest native-vs-pythonfmu difference {worst:.2e} of the output's peak")


def test_the_compiled_master_runs_the_split_system_without_libpython(sets) -> None:
    native, _ = sets
    case = native.case("gust_H30")
    with native.open("split", case, master="compiled") as master:
        result = master.run(native.start_values("split", case), 0.2, case.dt,
                            [("FlightDynamics6DOF", "loads.F[3]")])
        assert master.libpython_mapped is False
    assert set(result.step_s) == {"GustGenerator", "GustROM", "FlightDynamics6DOF"}
    assert all(v > 0 for v in result.step_s.values())
