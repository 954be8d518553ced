"""GustGenerator FMU: CS-25 '1-cos' gust vs the closed form, robustness, reset, instances."""
from __future__ import annotations

import math
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import Driver

from gustrom.builder.export.fmu_export import build_gust_generator
from gustrom.core import gust as cs25
from gustrom.fmus import gust_generator as gg

N = 8
U_INF = 0.85 * 299.5


@pytest.fixture(scope="module")
def gust_fmu(tmp_path_factory) -> Path:
    return build_gust_generator(tmp_path_factory.mktemp("gust"), n_stations=N)


@pytest.fixture(scope="module")
def unzipped(gust_fmu, tmp_path_factory) -> tuple[Path, object]:
    d = tmp_path_factory.mktemp("gust_unzipped")
    fmpy.extract(str(gust_fmu), str(d))
    return d, fmpy.read_model_description(str(gust_fmu))


def closed_form(t: np.ndarray, x: list[float], h: float, u_ds: float, t_start: float, v: float):
    """Reference '1-cos' gust velocity and rate at every station (rows: time, cols: station)."""
    s = v * (t[:, None] - t_start) - (x[0] - np.asarray(x))[None, :]
    inside = (s >= 0.0) & (s <= 2.0 * h)
    u = np.where(inside, 0.5 * u_ds * (1.0 - np.cos(np.pi * s / h)), 0.0)
    du = np.where(inside, 0.5 * u_ds * (np.pi / h) * np.sin(np.pi * s / h) * v, 0.0)
    return u, du


def isa_density(h: float) -> float:
    """Independent ISA troposphere/stratosphere density for the reference numbers."""
    t = 288.15 - 0.0065 * min(h, 11000.0)
    p = 101325.0 * (t / 288.15) ** 5.255877
    if h > 11000.0:
        p *= math.exp(-9.80665 * (h - 11000.0) / (287.05287 * t))
    return p / (287.05287 * t)


# ---------------------------------------------------------------------------------------------
def test_cs25_example_design_velocity_pure_function() -> None:
    u_ds = cs25.design_gust_velocity_tas(58.0, 0.95, 10000.0)
    u_ref = 13.41 + (6.36 - 13.41) * (10000.0 - 4572.0) / (18288.0 - 4572.0)
    expected = u_ref * 0.95 * (58.0 / 107.0) ** (1 / 6) * math.sqrt(1.225 / isa_density(10000.0))
    assert u_ds == pytest.approx(expected, rel=1e-6)
    assert 15.6 <= u_ds <= 15.7
    assert u_ds / U_INF == pytest.approx(0.061, abs=0.001)


def test_cs25_example_through_fmu(gust_fmu) -> None:
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=0.1, output_interval=0.05,
                            start_values={"H": 58.0, "Fg": 0.95, "altitude": 10000.0, "airspeed": U_INF},
                            output=["gust.U_ds"])
    assert np.all((res["gust.U_ds"] >= 15.6) & (res["gust.U_ds"] <= 15.7))
    assert res["gust.U_ds"][0] == pytest.approx(cs25.design_gust_velocity_tas(58.0, 0.95, 10000.0), rel=1e-14)


def test_reference_velocity_and_alleviation_factor() -> None:
    assert cs25.reference_gust_velocity_eas(0.0) == pytest.approx(17.07)
    assert cs25.reference_gust_velocity_eas(4572.0) == pytest.approx(13.41)
    assert cs25.reference_gust_velocity_eas(18288.0) == pytest.approx(6.36)
    assert cs25.reference_gust_velocity_eas(2286.0) == pytest.approx(0.5 * (17.07 + 13.41))
    with pytest.raises(ValueError):
        cs25.reference_gust_velocity_eas(18289.0)
    with pytest.raises(ValueError):
        cs25.reference_gust_velocity_eas(-1.0)
    fg = cs25.flight_profile_alleviation(190000.0, 260000.0, 180000.0, 13100.0)
    r1, r2 = 190000 / 260000, 180000 / 260000
    assert fg == pytest.approx(0.5 * ((1 - 13100 / 76200) + math.sqrt(r2 * math.tan(math.pi * r1 / 4))))


def test_computed_fg_used_when_fg_not_given(gust_fmu) -> None:
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=0.01, output_interval=0.01, output=["gust.U_ds"])
    fg = cs25.flight_profile_alleviation(190000.0, 260000.0, 180000.0, 13100.0)
    assert res["gust.U_ds"][0] == pytest.approx(cs25.design_gust_velocity_tas(58.0, fg, 10000.0), rel=1e-14)


@pytest.mark.parametrize("direction", [1, 2, 3])
def test_outputs_match_closed_form_at_every_station(gust_fmu, direction) -> None:
    x = [18.0, 12.0, 5.0, 0.0, -4.0, -11.0, -25.0, -32.5]
    h, amp, t_start = 40.0, 12.5, 0.3
    start = {"H": h, "amplitude": amp, "t_start": t_start, "direction": direction, "airspeed": U_INF}
    start.update({f"station.x[{i + 1}]": xi for i, xi in enumerate(x)})
    out = [f"gust.{c}[{i}]" for c in ("w", "w_dot", "v", "v_dot") for i in range(1, N + 1)] + ["gust.U_ds"]
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=1.0, step_size=1e-3, output_interval=1e-3,
                            start_values=start, output=out)
    t = res["time"]
    u, du = closed_form(t, x, h, amp, t_start, U_INF)
    assert np.all(res["gust.U_ds"] == amp)
    assert u.max() == pytest.approx(amp, rel=1e-4)  # the run covers the whole gust at station 1
    w = np.column_stack([res[f"gust.w[{i}]"] for i in range(1, N + 1)])
    wd = np.column_stack([res[f"gust.w_dot[{i}]"] for i in range(1, N + 1)])
    v = np.column_stack([res[f"gust.v[{i}]"] for i in range(1, N + 1)])
    vd = np.column_stack([res[f"gust.v_dot[{i}]"] for i in range(1, N + 1)])
    if direction == 1:  # up-gust: w = -U in body axes (z down)
        np.testing.assert_allclose(w, -u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wd, -du, rtol=0, atol=1e-12)
        assert np.all(v == 0.0) and np.all(vd == 0.0)
        assert w.min() < -0.99 * amp
    elif direction == 2:
        np.testing.assert_allclose(v, u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(vd, du, rtol=0, atol=1e-12)
        assert np.all(w == 0.0) and np.all(wd == 0.0)
        assert v.max() > 0.99 * amp
    else:  # from 45°: an up-gust and a gust toward +y of U/sqrt(2) each, the velocity vector of magnitude U
        c = 1.0 / np.sqrt(2.0)
        np.testing.assert_allclose(w, -c * u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wd, -c * du, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v, c * u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(vd, c * du, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.hypot(w, v), u, rtol=0, atol=1e-12)
        assert v.max() > 0.99 * c * amp


def test_rate_is_time_derivative_of_velocity(gust_fmu) -> None:
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=1.6, step_size=1e-4, output_interval=1e-4,
                            start_values={"amplitude": 10.0, "H": 30.0}, output=["gust.w[3]", "gust.w_dot[3]"])
    numeric = np.gradient(res["gust.w[3]"], res["time"])
    assert np.max(np.abs(numeric[1:-1] - res["gust.w_dot[3]"][1:-1])) < 1e-3 * np.max(np.abs(numeric))
    assert np.max(np.abs(res["gust.w_dot[3]"])) > 1.0


def test_gust_reaches_aft_stations_later(gust_fmu) -> None:
    x = [20.0 - 50.0 * i / (N - 1) for i in range(N)]  # the default station positions
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=1.8, step_size=1e-4, output_interval=1e-4,
                            start_values={"amplitude": 10.0, "H": 30.0, "t_start": 1.0},
                            output=[f"gust.w[{i}]" for i in range(1, N + 1)])
    for i in range(N):
        t_peak = res["time"][np.argmin(res[f"gust.w[{i + 1}]"])]
        assert t_peak == pytest.approx(1.0 + (x[0] - x[i]) / U_INF + 30.0 / U_INF, abs=2e-4)


# ---------------------------------------------------------------------------------------------
BAD = [
    ({"H": 0.0, "allow_any_length": True}, "'H'"),
    ({"H": -5.0}, "'H'"),
    ({"H": 8.0}, "'H'"),
    ({"H": 120.0}, "'H'"),
    ({"airspeed": 0.0}, "'airspeed'"),
    ({"airspeed": -10.0, "amplitude": 5.0}, "'airspeed'"),
    ({"altitude": 19000.0}, "'altitude'"),
    ({"altitude": -10.0}, "'altitude'"),
    ({"direction": 4}, "'direction'"),
    ({"H": float("nan")}, "'H'"),
    ({"station.x[4]": 50.0}, "'station.x[4]'"),
    ({"Fg": 0.0, "MLW": 300000.0}, "'MLW'"),
    ({"L": -1.0}, "'L'"),
    ({"L": float("nan")}, "'L'"),
    ({"L": 230.0}, "'L'"),  # H = L/2 = 115 m is outside 9..107 m
    ({"shape": 3}, "'shape'"),
    ({"shape": 2, "sigma": -1.0}, "'sigma'"),
    ({"shape": 2, "altitude": 19000.0}, "'sigma'"),   # no CS-25 U_sigma there: give sigma
    ({"shape": 2, "components": 1}, "'components'"),
    ({"shape": 2, "components": 4097}, "'components'"),
    ({"shape": 2, "omega_min": 0.0}, "'omega_min'"),
    ({"shape": 2, "omega_max": 0.005}, "'omega_max'"),
    ({"shape": 2, "fade": -0.1}, "'fade'"),
    ({"shape": 2, "turbulence_scale": 0.0}, "'turbulence_scale'"),
    ({"shape": 2, "direction": 3}, "'direction' = 3 (oblique) is a '1-cos' gust direction"),
    ({"shape": 2, "sigma": float("inf")}, "'sigma'"),
]


@pytest.mark.parametrize("start, name", BAD)
def test_bad_parameters_give_fmi2error_naming_the_variable(unzipped, start, name) -> None:
    d, md = unzipped
    drv = Driver(d, md)
    assert drv.rejected_start_values(start).status == 3  # fmi2Error, not fmi2Fatal
    errors = [m for s, m in drv.messages if s == 3]
    assert errors and name in errors[0]
    # the host survives and the instance recovers after fmi2Reset
    drv.fmu.reset()
    drv.init({"amplitude": 5.0})
    drv.fmu.doStep(0.0, 0.01)
    assert drv.get(["gust.U_ds"])[0] == 5.0
    drv.fmu.terminate()
    drv.fmu.freeInstance()


STATION_OUTPUTS = [f"gust.{c}[{i}]" for c in ("w", "w_dot", "v", "v_dot") for i in range(1, N + 1)]


@pytest.mark.parametrize("length, h", [(116.0, 58.0), (80.0, 40.0)])
def test_gust_length_gives_the_same_gust_as_half_its_gradient(gust_fmu, length, h) -> None:
    """L > 0 with H left at its start value, and L = 2 H with both given, both mean H = L/2."""
    out = STATION_OUTPUTS + ["gust.U_ds", "gust.H"]
    run = dict(stop_time=1.6, step_size=1e-3, output_interval=1e-3, output=out)
    by_h = fmpy.simulate_fmu(str(gust_fmu), start_values={"H": h}, **run)
    by_l = fmpy.simulate_fmu(str(gust_fmu), start_values={"L": length}, **run)
    both = fmpy.simulate_fmu(str(gust_fmu), start_values={"L": length, "H": h}, **run)
    assert np.all(by_h["gust.H"] == h) and np.all(by_l["gust.H"] == h)
    assert np.max(np.abs(by_h["gust.w[1]"])) > 1.0  # the gust passed station 1
    for name in out:
        scale = np.max(np.abs(by_h[name])) or 1.0
        np.testing.assert_allclose(by_l[name], by_h[name], rtol=0, atol=1e-15 * scale)
        np.testing.assert_array_equal(both[name], by_l[name])


def test_gust_length_conflicting_with_gradient_is_fmi2error_naming_both(unzipped) -> None:
    d, md = unzipped
    drv = Driver(d, md)
    assert drv.rejected_start_values({"L": 100.0, "H": 40.0}).status == 3
    errors = [m for s, m in drv.messages if s == 3]
    assert errors and all(text in errors[0] for text in ("'L' = 100.0", "'H' = 40.0"))
    drv.fmu.freeInstance()


def test_gust_length_outside_range_accepted_with_override(gust_fmu) -> None:
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=0.02, output_interval=0.01,
                            start_values={"L": 230.0, "allow_any_length": True}, output=["gust.H"])
    assert np.all(res["gust.H"] == 115.0)


def test_gust_gradient_pure_function() -> None:
    assert gg.gust_gradient(30.0, 0.0, 58.0) == 30.0
    assert gg.gust_gradient(58.0, 70.0, 58.0) == 35.0  # H at its start value: L decides
    assert gg.gust_gradient(0.1 * 3, 0.6, 58.0) == 0.3  # equal up to rounding
    with pytest.raises(gg.rt.ParameterError, match="'L' = 70.0 m conflicts with 'H' = 30.0 m"):
        gg.gust_gradient(30.0, 70.0, 58.0)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(gg.rt.ParameterError, match="'L' must be finite and >= 0"):
            gg.gust_gradient(58.0, bad, 58.0)


def test_any_length_and_explicit_amplitude_accepted(gust_fmu) -> None:
    res = fmpy.simulate_fmu(str(gust_fmu), stop_time=0.02, output_interval=0.01,
                            start_values={"H": 3.0, "allow_any_length": True, "altitude": 25000.0,
                                          "amplitude": -4.0}, output=["gust.U_ds"])
    assert np.all(res["gust.U_ds"] == -4.0)


def test_simulate_fmu_raises_on_bad_parameter(gust_fmu) -> None:
    with pytest.raises(FMICallException) as info:
        fmpy.simulate_fmu(str(gust_fmu), stop_time=0.1, start_values={"direction": 0})
    assert info.value.status == 3


def test_reset_returns_to_start_state(unzipped) -> None:
    d, md = unzipped
    drv = Driver(d, md)
    names = ["gust.w[1]", "gust.w_dot[1]", "gust.U_ds", "gust.H"]
    drv.init({"t_start": 0.0, "amplitude": 7.0})
    for k in range(10):
        drv.fmu.doStep(0.01 * k, 0.01)
    assert drv.get(["gust.w[1]"])[0] < 0.0
    drv.fmu.reset()
    assert drv.get(["gust.U_ds"])[0] == 0.0  # outputs are back to their start values
    drv.init()
    fg = cs25.flight_profile_alleviation(190000.0, 260000.0, 180000.0, 13100.0)
    np.testing.assert_array_equal(drv.get(names), [0.0, 0.0, cs25.design_gust_velocity_tas(58.0, fg, 10000.0), 58.0])
    drv.fmu.terminate()
    drv.fmu.freeInstance()


def test_two_instances_are_independent(unzipped) -> None:
    d, md = unzipped
    a, b = Driver(d, md), Driver(d, md)
    a.init({"amplitude": 3.0, "t_start": 0.0, "H": 20.0})
    b.init({"amplitude": 9.0, "t_start": 0.05, "H": 50.0, "direction": 2})
    dt = 0.01
    for k in range(40):
        a.fmu.doStep(k * dt, dt)
        b.fmu.doStep(k * dt, dt)
        t = np.array([(k + 1) * dt])
        ua, _ = closed_form(t, [20.0], 20.0, 3.0, 0.0, U_INF)
        ub, _ = closed_form(t, [20.0], 50.0, 9.0, 0.05, U_INF)
        assert a.get(["gust.w[1]"])[0] == pytest.approx(-ua[0, 0], abs=1e-12)
        assert b.get(["gust.v[1]"])[0] == pytest.approx(ub[0, 0], abs=1e-12)
        assert b.get(["gust.w[1]"])[0] == 0.0
    for drv in (a, b):
        drv.fmu.terminate()
        drv.fmu.freeInstance()
