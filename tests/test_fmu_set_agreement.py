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
#: A component of a vector — a monitoring station's force or moment, an indexed output such as rates[1..3],
#: loads.F[1..3] or gaf[1..6] — is held to RTOL of the largest peak of that vector's components (of the same FMU):
#: round-off in a rotated vector scales with the vector, and a small component (a root's spanwise force beside kN
#: of shear, the pitch rate in a gust from 45°) carries it.
#: RTOL is issue 11's 1e-9. It was 2e-9 while the pythonfmu ROMs' hold lost accuracy to squarings forced by a large B
#: (split pitch rate 1.16e-9, CoupledGustROM motion.x 1.46e-9); with B h / 2^k in the Van Loan matrix
#: (gustrom.core.discretisation) the coarse build measures 2.29e-10 (split) and 5.12e-10 (coupled).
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
    """The vector whose components share a scale: a station's force or moment (FMU, station, unit), an indexed
    output's base[1..k] (FMU, base, unit: rates, loads.F, gaf …); else the output itself."""
    fmu, name = key
    station, _, comp = name.rpartition(".")
    if comp in STATION_COMPONENTS:
        return (fmu, station, unit)
    base, bracket, _ = name.partition("[")
    return (fmu, base, unit) if bracket else key


#: A dimensionless output and the load it scales (FMU output names): when that load is quiet, so is the output,
#: and it is held to its own peak times the load's quiet ratio — what it would be were the load as large as the
#: largest of its unit (in a lateral gust ΔC_L, ΔC_m and Δn_z sit at round-off together, so the largest of their
#: unit is no reference).
SCALED = {"CL": ("loads.F[3]", "aero.F[3]"), "Cm": ("loads.M[2]", "aero.M[2]"), "load_factor": ("loads.F[3]",)}


def _scale(key: tuple[str, str], peak: dict, units: dict, unit_peak: dict, vector_peak: dict) -> tuple[float, bool]:
    """The scale of ``key``'s difference (module docstring) and whether the output moved (not quiet)."""
    fmu, name = key
    base = next(((fmu, b) for b in SCALED.get(name, ()) if (fmu, b) in peak), None)
    if base is not None and peak[base] < QUIET * unit_peak[units[base]]:
        return peak[key] * unit_peak[units[base]] / max(peak[base], 1e-300), False
    if peak[key] < QUIET * unit_peak[units[key]]:
        return unit_peak[units[key]], False
    return max(peak[key], vector_peak[_vector(key, units[key])]), True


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
            scale, moving = _scale(k, peak, units, unit_peak, vector_peak)
            assert err <= RTOL * scale, (case.name, k, err, peak[k], scale)
            if moving and peak[k] > 0:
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
