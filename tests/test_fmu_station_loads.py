"""Monitoring-station loads in the FlightDynamics6DOF FMUs (pythonfmu and native FMI 2.0 / 3.0): the inertial
loads of gustrom.core.station_inertia against a cloud of point masses summed directly, every station output of a
disturbed flight against that direct sum at the FMU's own state and accelerations plus aero − M_s ν̇ (1e-9), native
against pythonfmu (1e-9) and FMI 3.0 = FMI 2.0 bit for bit, and refused station parameters. The station rows of the
ROM FMUs are in test_fmu_rom_common / test_native_rom_fmu (their models output station loads); the co-simulated
systems against the FOM in test_validate."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import Pool, fails
from native_support import NativeValueBlock, per_output_errors

from gustrom.core import kinematics as kin
from gustrom.core.block_variables import FLIGHT_DYNAMICS_DEFAULTS as FD, trim_force
from gustrom.core.station_inertia import StationInertia, inertial_loads

POOL = Pool()
STATIONS = (("wing_root", "local"), ("fin", "body"))
RNG = np.random.default_rng(7)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def point_cloud(rng: np.random.Generator, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Masses (kg) and positions (m, body axes about the CG) of outboard point masses."""
    return rng.uniform(200.0, 2000.0, n), rng.normal(0.0, 8.0, (n, 3))


def cloud_inertia(m: np.ndarray, r: np.ndarray, point: np.ndarray, rotation: np.ndarray) -> StationInertia:
    j = sum(mk * (rk @ rk * np.eye(3) - np.outer(rk, rk)) for mk, rk in zip(m, r))
    return StationInertia(float(m.sum()), (m[:, None] * r).sum(axis=0), j, point, rotation)


def cloud_loads(m, r, point, rotation, a_cg, omega_dot, gravity, omega) -> np.ndarray:
    """Gravity and d'Alembert forces of each point mass, summed directly (moments about ``point``)."""
    acc = a_cg + np.cross(omega_dot, r) + np.cross(omega, np.cross(omega, r))
    f = m[:, None] * (gravity - acc)
    return np.concatenate([rotation @ f.sum(axis=0), rotation @ np.cross(r - point, f).sum(axis=0)])


def test_inertial_loads_equal_the_sum_over_a_cloud_of_point_masses() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        m, r = point_cloud(rng)
        point, rotation = rng.normal(0.0, 5.0, 3), random_rotation(rng)
        a, wd, g, w = (rng.normal(0.0, s, 3) for s in (3.0, 0.5, 9.81, 0.4))
        want = cloud_loads(m, r, point, rotation, a, wd, g, w)
        got = inertial_loads(cloud_inertia(m, r, point, rotation), a, wd, g, w)
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def station_parameters(name: str, st: StationInertia, m_s: np.ndarray) -> dict[str, float]:
    values = {f"{name}.mass": st.mass}
    for suffix, a in (("first_moment", st.first), ("inertia", st.inertia), ("point", st.point),
                      ("axes", st.rotation), ("added_mass", m_s)):
        a = np.asarray(a)
        for k, x in enumerate(a.ravel()):
            index = f"{k + 1}" if a.ndim == 1 else f"{k // a.shape[0] + 1},{k % a.shape[0] + 1}"
            values[f"{name}.{suffix}[{index}]"] = float(x)
    return values


CLOUDS = {name: (*point_cloud(RNG), RNG.normal(0.0, 5.0, 3), random_rotation(RNG)) for name, _ in STATIONS}
ADDED = {name: RNG.normal(0.0, 300.0, (6, 6)) for name, _ in STATIONS}
START = {"mass": 180000.0, "Ixz": 1.2e6, "max_step": 0.004, "added_mass[3,3]": 6.0e4, "added_mass[5,5]": 4.0e6,
         **{f"trim.F[{i + 1}]": f for i, f in enumerate(trim_force(180000.0, FD["g"], FD["alpha0"], FD["thrust"]))},
         **{k: v for name, _ in STATIONS for k, v in station_parameters(
             name, cloud_inertia(*CLOUDS[name]), ADDED[name]).items()}}


@pytest.fixture(autouse=True)
def _free_python_instances():
    yield
    POOL.free_all()


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    f = NativeValueBlock("flight_dynamics", tmp_path_factory.mktemp("station_flight"), START,
                         load_stations=STATIONS)
    yield f
    f.close_all()


def inputs(block: NativeValueBlock, n: int) -> np.ndarray:
    """Smooth random inputs: integrated loads and the stations' aerodynamic loads."""
    rng = np.random.default_rng(11)
    scale = np.array([5e4 if name.startswith("aero.F") else 3e5 if name.startswith("aero.M") else
                      (3e3 if name.split(".")[-1] in ("F_chord", "F_span", "shear", "F_x", "F_y", "F_z") else 2e4)
                      for name in block.inputs])
    return scale * np.cumsum(rng.standard_normal((n, len(block.inputs))), axis=0) / np.sqrt(n)


def run(block: NativeValueBlock, version: int | None, v: np.ndarray, h: float, start: dict) -> np.ndarray:
    """Outputs of the native FMU (``version``) or the pythonfmu one (None): set v[n], read, step."""
    if version is not None:
        drv = block.driver(version)
        drv.init(start)
        y = drv.run(block.inputs, block.outputs, v, h)
        assert drv.errors() == []
        return y
    drv = POOL.open_fmu(block.python.unz, block.python.md)
    drv.init(start)
    y = np.empty((len(v), len(block.outputs)))
    vr_in, vr_out = [drv.vr[n] for n in block.inputs], [drv.vr[n] for n in block.outputs]
    for n in range(len(v)):
        drv.fmu.setReal(vr_in, list(v[n]))
        y[n] = drv.fmu.getReal(vr_out)
        drv.fmu.doStep(n * h, h)
    POOL.close(drv)
    return y


def expected_station_loads(block: NativeValueBlock, v: np.ndarray, y: np.ndarray, start: dict) -> np.ndarray:
    """Each station output from the FMU's own state and accelerations, by the point-mass sum (independent of
    gustrom.core.station_inertia) plus the aerodynamic input less M_s ν̇."""
    col = {n: k for k, n in enumerate(block.outputs)}
    inp = {n: k for k, n in enumerate(block.inputs)}
    g = FD["g"]
    trim_gravity = kin.body_from_earth(kin.quaternion_from_euler((0.0, FD["alpha0"], 0.0)), (0.0, 0.0, g))
    out = np.empty((len(y), 6 * len(STATIONS)))
    for n in range(len(y)):
        get = lambda base, k: y[n, [col[f"{base}[{i}]"] for i in range(1, k + 1)]]  # noqa: E731
        nu, w, q = get("velocity", 3), get("rates", 3), get("quaternion", 4)
        nu_dot = np.concatenate([-get("motion.dV_dot", 3), get("motion.omega_dot", 3)])
        gravity = np.asarray(kin.body_from_earth(q, (0.0, 0.0, g))) - trim_gravity
        for s, (name, axes) in enumerate(STATIONS):
            m, r, point, rotation = CLOUDS[name]
            aero = v[n, [inp[i] for i in block.inputs if i.startswith(f"aero.{name}.")]]
            out[n, 6 * s:6 * s + 6] = (cloud_loads(m, r, point, rotation, nu_dot[:3] + np.cross(w, nu), nu_dot[3:],
                                                   gravity, w) + aero - ADDED[name] @ nu_dot)
    return out


def test_the_station_variables_follow_the_integrated_loads(flight) -> None:
    names = flight.outputs
    assert names[names.index("loads.M[3]") + 1:] == [f"{n}.{c}" for n, comps in (
        ("wing_root", ("F_chord", "F_span", "shear", "bending", "torque", "M_normal")),
        ("fin", ("F_x", "F_y", "F_z", "M_x", "M_y", "M_z"))) for c in comps]
    assert flight.inputs[6:] == [f"aero.{n}" for n in names[names.index("loads.M[3]") + 1:]]


def test_station_outputs_are_the_point_mass_sum_in_both_flavours(flight) -> None:
    start = {"delta_euler0[1]": 0.08, "delta_euler0[2]": 0.02}
    v = inputs(flight, 1500)
    first = flight.outputs.index("wing_root.F_chord")
    y2 = run(flight, 2, v, 0.01, start)
    np.testing.assert_array_equal(run(flight, 3, v, 0.01, start), y2)
    errors = per_output_errors(y2, run(flight, None, v, 0.01, start), flight.units)
    assert np.all(errors < 1e-9), {n: e for n, e in zip(flight.outputs, errors) if not e < 1e-9}
    want = expected_station_loads(flight, v, y2, start)
    scale = np.max(np.abs(want), axis=0)
    assert np.all(np.max(np.abs(y2[:, first:] - want), axis=0) <= 1e-9 * scale)
    inertial = want - v[:, 6:]                       # the part the FMU adds is not negligible
    assert np.all(np.max(np.abs(inertial), axis=0) > 1e-2 * scale)


def test_trimmed_flight_gives_zero_station_increments(flight) -> None:
    y = run(flight, 2, np.zeros((200, len(flight.inputs))), 0.01, {})
    first = flight.outputs.index("wing_root.F_chord")
    assert np.max(np.abs(y[:, first:])) < 1e-6         # N, N m: round-off of the trim balance only


BAD = [({"wing_root.mass": -1.0}, "'wing_root.mass' must be >= 0"),
       ({"fin.axes[1,1]": 2.0}, "'fin.axes' is not a rotation"),
       ({"fin.axes[1,1]": -1.0, "fin.axes[1,2]": 0.0, "fin.axes[1,3]": 0.0, "fin.axes[2,1]": 0.0,
         "fin.axes[2,2]": 1.0, "fin.axes[2,3]": 0.0, "fin.axes[3,1]": 0.0, "fin.axes[3,2]": 0.0,
         "fin.axes[3,3]": 1.0}, "'fin.axes' is not a rotation")]


@pytest.mark.parametrize("start, text", BAD, ids=["mass", "scaled", "reflection"])
def test_unphysical_station_parameters_are_refused_with_the_reason(flight, start, text) -> None:
    for version in (2, 3):
        drv = flight.driver(version)
        if version == 2:
            drv.fmu.setupExperiment(startTime=0.0)
            drv.fmu.enterInitializationMode()
        else:
            drv.fmu.enterInitializationMode(startTime=0.0)
        drv.set(list(start), list(start.values()))
        fails(drv, text, drv.fmu.exitInitializationMode)
    drv = POOL.open_fmu(flight.python.unz, flight.python.md)
    exc = drv.rejected_start_values(start)
    assert isinstance(exc, FMICallException) and exc.status == 3
    assert any(text in m for s, m in drv.messages if s == 3), drv.messages
