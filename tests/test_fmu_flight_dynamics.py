"""FlightDynamics6DOF FMU: trim, exact analytic responses, quaternion norm, robustness."""
from __future__ import annotations

import math
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import Driver

from builder.fmu_export import build_flight_dynamics
from fmus import flight_dynamics as fd

M, G, A0, T, U0 = 220000.0, 9.80665, 0.03, 1.2e5, 0.85 * 299.5
IYY = 3.42e7


@pytest.fixture(scope="module")
def fd_fmu(tmp_path_factory) -> Path:
    return build_flight_dynamics(tmp_path_factory.mktemp("fd"))


@pytest.fixture(scope="module")
def unzipped(fd_fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("fd_unzipped")
    fmpy.extract(str(fd_fmu), str(d))
    return d, fmpy.read_model_description(str(fd_fmu))


def vec(base: str, n: int = 3) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, n + 1)]


HOVER = {"U0": 0.0, "thrust": 0.0, "alpha0": 0.0, "trim.F[1]": 0.0, "trim.F[2]": 0.0, "trim.F[3]": -M * G}
"""Gravity balanced by a body-fixed trim force, no airspeed, no thrust: level attitude at rest."""


# ---------------------------------------------------------------------------------------------
def test_default_trim_force_balances_gravity_and_thrust() -> None:
    f = fd.trim_force(M, G, A0, T)
    assert f == pytest.approx([-T * math.cos(A0) + M * G * math.sin(A0), 0.0,
                               -T * math.sin(A0) - M * G * math.cos(A0)], rel=1e-14)


def test_trimmed_flight_stays_trimmed_60s(fd_fmu) -> None:
    out = vec("position") + vec("euler") + vec("velocity") + vec("rates") + ["load_factor"] + vec("motion.dV")
    res = fmpy.simulate_fmu(str(fd_fmu), stop_time=60.0, step_size=0.05, output_interval=0.05, output=out)
    t = res["time"]
    assert t[-1] == pytest.approx(60.0)
    u0 = np.array([U0 * math.cos(A0), 0.0, U0 * math.sin(A0)])
    vel = np.column_stack([res[n] for n in vec("velocity")])
    assert np.max(np.abs(vel - u0)) / U0 < 1e-9
    assert np.max(np.abs(res["euler[2]"] - A0)) < 1e-9 * A0
    assert np.max(np.abs(res["euler[1]"])) < 1e-12 and np.max(np.abs(res["euler[3]"])) < 1e-12
    for n in vec("rates"):
        assert np.max(np.abs(res[n])) < 1e-12
    assert np.max(np.abs(res["position[1]"] - U0 * t)) < 1e-9 * U0 * 60.0
    assert np.max(np.abs(res["position[3]"] + 10000.0)) < 1e-9 * U0 * 60.0
    assert np.max(np.abs(res["load_factor"] - math.cos(A0))) < 1e-12
    for n in vec("motion.dV"):
        assert np.max(np.abs(res[n])) < 1e-9 * U0


def test_constant_pitching_moment_gives_analytic_pitch_rate(unzipped) -> None:
    """J-coupled, with apparent mass: q(t) = M t / (Iyy + A55) exactly while p = r = 0."""
    d, md = unzipped
    drv = Driver(d, md)
    a55, moment = 4.0e6, 2.0e6
    start = dict(HOVER, **{"added_mass[5,5]": a55, "added_mass[1,1]": 3.0e4, "added_mass[3,3]": 5.0e4,
                           "added_mass[1,3]": 1.0e3, "added_mass[3,1]": 1.0e3})
    drv.init(start)
    drv.set("aero.M[2]", moment)
    qdot = moment / (IYY + a55)
    dt = 0.02
    for k in range(100):  # 2 s
        drv.fmu.doStep(k * dt, dt)
        t = (k + 1) * dt
        p, q, r = drv.get(vec("rates"))
        assert q == pytest.approx(qdot * t, rel=1e-12)
        assert p == 0.0 and r == 0.0
        assert drv.get(["motion.omega_dot[2]"])[0] == pytest.approx(qdot, rel=1e-12)
    theta = drv.get(["euler[2]"])[0]
    assert theta == pytest.approx(0.5 * qdot * 2.0 ** 2, rel=1e-9)
    drv.close()


def test_constant_vertical_force_with_added_mass(unzipped) -> None:
    """No rotation: w_dot = dF / (m + A33) exactly; n_z is the accelerometer reading 1 - w_dot/g."""
    d, md = unzipped
    drv = Driver(d, md)
    a33, force = 2.0e4, -5.0e5  # upward perturbation lift
    drv.init(dict(HOVER, **{"added_mass[3,3]": a33}))
    drv.set("aero.F[3]", force)
    wdot = force / (M + a33)
    dt = 0.05
    for k in range(20):
        drv.fmu.doStep(k * dt, dt)
    t = 1.0
    assert drv.get(["velocity[3]"])[0] == pytest.approx(wdot * t, rel=1e-12)
    assert drv.get(["position[3]"])[0] == pytest.approx(-10000.0 + 0.5 * wdot * t * t, rel=1e-14)
    assert drv.get(["motion.dV[3]"])[0] == pytest.approx(-wdot * t, rel=1e-12)
    assert drv.get(["motion.dV_dot[3]"])[0] == pytest.approx(-wdot, rel=1e-12)
    assert drv.get(["load_factor"])[0] == pytest.approx(1.0 - wdot / G, rel=1e-12)
    np.testing.assert_array_equal(drv.get(vec("rates")), 0.0)
    drv.close()


def test_quaternion_norm_held_over_long_run(fd_fmu) -> None:
    n = 3000
    t = np.linspace(0.0, 300.0, n)
    inputs = np.zeros(n, dtype=[("time", float), ("aero.M[1]", float), ("aero.M[2]", float), ("aero.M[3]", float)])
    inputs["time"] = t
    inputs["aero.M[1]"] = 2.0e5 * np.sin(0.3 * t)
    inputs["aero.M[2]"] = 1.0e6 * np.cos(0.2 * t)
    inputs["aero.M[3]"] = -3.0e5
    res = fmpy.simulate_fmu(str(fd_fmu), stop_time=300.0, step_size=0.1, output_interval=0.1, input=inputs,
                            start_values={"max_step": 0.025}, output=vec("quaternion", 4) + vec("rates"))
    q = np.column_stack([res[n] for n in vec("quaternion", 4)])
    assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) < 1e-12
    assert np.max(np.abs(res["rates[1]"])) > 1e-3  # the attitude really moved in all axes
    assert np.ptp(q[:, 3]) > 0.1


# ---------------------------------------------------------------------------------------------
BAD = [
    ({"mass": 0.0}, "'mass'"),
    ({"mass": -1.0}, "'mass'"),
    ({"Iyy": -1.0}, "'Iyy'"),
    ({"Ixz": 5.0e7}, "Ixz"),
    ({"max_step": 0.0}, "'max_step'"),
    ({"g": float("inf")}, "'g'"),
    ({"U0": -3.0}, "'U0'"),
    ({"alpha0": 2.0}, "'alpha0'"),
    ({"added_mass[2,2]": -3.0e5}, "'added_mass'"),
    ({"trim.M[2]": float("nan")}, "'trim.M[2]'"),
]


@pytest.mark.parametrize("start, name", BAD)
def test_bad_parameters_give_fmi2error(unzipped, start, name) -> None:
    d, md = unzipped
    drv = Driver(d, md)
    assert drv.rejected_start_values(start).status == 3  # fmi2Error, not fmi2Fatal
    assert any(s == 3 and name in m for s, m in drv.messages)
    drv.fmu.freeInstance()


def test_nan_input_gives_fmi2error_host_survives_and_reset_recovers(unzipped) -> None:
    d, md = unzipped
    drv = Driver(d, md)
    drv.init()
    start = drv.get(vec("velocity") + vec("position"))
    drv.fmu.doStep(0.0, 0.1)
    drv.set("aero.F[3]", float("nan"))
    with pytest.raises(FMICallException) as info:
        drv.fmu.doStep(0.1, 0.1)
    assert info.value.status == 3
    assert any(s == 3 and "'aero.F[3]'" in m for s, m in drv.messages)
    with pytest.raises(FMICallException):  # stays in the error state until reset
        drv.fmu.doStep(0.1, 0.1)
    drv.fmu.reset()
    drv.init()
    np.testing.assert_array_equal(drv.get(vec("velocity") + vec("position")), start)
    drv.fmu.doStep(0.0, 0.1)
    assert drv.get(["position[1]"])[0] == pytest.approx(U0 * 0.1, rel=1e-12)
    drv.close()


def test_simulate_fmu_raises_on_nan_input(fd_fmu) -> None:
    inputs = np.array([(0.0, 0.0), (0.5, np.nan)], dtype=[("time", float), ("aero.M[2]", float)])
    with pytest.raises(FMICallException) as info:
        fmpy.simulate_fmu(str(fd_fmu), stop_time=1.0, step_size=0.1, input=inputs)
    assert info.value.status == 3


def test_two_instances_are_independent(unzipped) -> None:
    d, md = unzipped
    a, b = Driver(d, md), Driver(d, md)
    a.init(HOVER)
    b.init(dict(HOVER, **{"added_mass[5,5]": 1.0e7}))
    a.set("aero.M[2]", 1.0e6)
    b.set("aero.M[2]", -2.0e6)
    dt = 0.05
    for k in range(10):
        a.fmu.doStep(k * dt, dt)
        b.fmu.doStep(k * dt, dt)
    assert a.get(["rates[2]"])[0] == pytest.approx(1.0e6 * 0.5 / IYY, rel=1e-12)
    assert b.get(["rates[2]"])[0] == pytest.approx(-2.0e6 * 0.5 / (IYY + 1.0e7), rel=1e-12)
    a.close()
    b.close()
