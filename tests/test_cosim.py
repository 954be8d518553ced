"""The fmpy master (harness/cosim.py) and the systems of a build (harness/system.py)."""
from __future__ import annotations

import numpy as np
import pytest

from gustrom.builder.export.system_structure import Connection, Ports, connect_by_name
from gustrom.harness.cosim import refresh_levels
from gustrom.core.kinematics import euler_rates
from gustrom.harness.system import GustSystem


class FakeSlave:
    """Ports plus declared output dependencies (what refresh_levels reads)."""

    def __init__(self, inputs, outputs, deps):
        self.inputs, self.outputs, self.output_dependencies = inputs, outputs, deps


def test_connect_by_name_joins_equal_names_and_refuses_two_sources() -> None:
    a = Ports(inputs=("u",), outputs=("y", "z"))
    b = Ports(inputs=("y", "z"), outputs=("u",))
    conns = connect_by_name({"A": a, "B": b})
    assert conns == [Connection("A", "y", "B", "y"), Connection("A", "z", "B", "z"), Connection("B", "u", "A", "u")]
    with pytest.raises(ValueError, match="fed by"):
        connect_by_name({"A": a, "B": b, "C": Ports(inputs=(), outputs=("y",))})


def test_refresh_levels_follow_feedthrough_and_detect_algebraic_loops() -> None:
    # gust -> rom (feedthrough y <- g, m), fd (state output m, feedthrough acc <- y) -> rom rate input
    slaves = {"gen": FakeSlave((), ("g",), {"g": ()}),
              "rom": FakeSlave(("g", "m", "m_dot"), ("y",), {"y": ("g", "m")}),
              "fd": FakeSlave(("y",), ("m", "m_dot"), {"m": (), "m_dot": ("y",)})}
    conns = connect_by_name(slaves)
    levels = refresh_levels(slaves, conns)
    names = [[f"{c.source}.{c.output}" for c in lvl] for lvl in levels]
    assert names == [["gen.g", "fd.m"], ["rom.y"], ["fd.m_dot"]]
    slaves["fd"] = FakeSlave(("y",), ("m", "m_dot"), {"m": ("y",), "m_dot": ("y",)})  # m now feeds through
    with pytest.raises(ValueError, match="algebraic loop"):
        refresh_levels(slaves, connect_by_name(slaves))


def test_euler_rates_invert_the_body_rates() -> None:
    rng = np.random.default_rng(1)
    eul = rng.uniform(-0.4, 0.4, (20, 3))
    rates = rng.standard_normal((20, 3))
    phi, theta = eul[:, 0], eul[:, 1]
    # body rates from Euler rates (3-2-1): p = phi' - psi' sin(theta), q = theta' cos(phi) + psi' sin(phi) cos(theta),
    # r = -theta' sin(phi) + psi' cos(phi) cos(theta)
    p = rates[:, 0] - rates[:, 2] * np.sin(theta)
    q = rates[:, 1] * np.cos(phi) + rates[:, 2] * np.sin(phi) * np.cos(theta)
    r = -rates[:, 1] * np.sin(phi) + rates[:, 2] * np.cos(phi) * np.cos(theta)
    np.testing.assert_allclose(euler_rates(eul, np.column_stack([p, q, r])), rates, rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def system(coarse_build):
    return GustSystem(coarse_build[0])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gust_H30", "lateral_gust_H30", "oblique_gust_H58"])
def test_coupled_system_under_the_master_equals_the_in_process_rom(system, name) -> None:
    """GustGenerator -> CoupledGustROM through harness/cosim.py (Jacobi) against the build's ROM in
    process with the same gust at the stations (gustrom.builder.fom.gust_field) and the FMU's scheme: 1e-9;
    vertical, lateral (GustGenerator direction 2: gust.v) and from 45° (direction 3: both)."""
    from gustrom.core.linear_model import LinearModel
    from gustrom.core.signals import gust_directions
    from gustrom.harness.cosim import start_values
    from gustrom.harness.system import QUANTITIES, station_gust

    case = system.case(name)
    trace, result = system.run("coupled", case, t_end=1.0)
    model = LinearModel.load(system.out / "rom" / "rom_combined.npz")
    sx = model.extras["station_x"]
    gen_sx = [start_values(system.fmus["GustGenerator"])[f"station.x[{i + 1}]"] for i in range(len(sx))]
    np.testing.assert_allclose(gen_sx, sx, rtol=1e-15, atol=1e-14)  # the generator sits at the ROM's stations
    g, gd = station_gust(system, case, sx, result.time, gust_directions(model.info["direction"]))
    ref = model.simulate(g, gd, case.dt, hold="rate")
    for q in QUANTITIES[case.direction]:
        assert np.max(np.abs(trace.columns[q] - ref.columns[q])) <= 1e-9 * np.max(np.abs(ref.columns[q])), q


@pytest.mark.slow
def test_split_system_connections_and_trim(system) -> None:
    case = system.case("gust_H30")
    conns = system.connections("split", case)
    n_g = system.summary.rom.gust_stations
    pairs = {(c.source, c.target) for c in conns}
    assert pairs == {("GustGenerator", "GustROM"), ("FlightDynamics6DOF", "GustROM"), ("GustROM", "FlightDynamics6DOF")}
    n_loads = 6 * len(system.stations)            # GustROM's aero.<station>.<component>
    assert n_loads == 36
    assert len(conns) == 4 * n_g + 12 + 6 + n_loads  # vertical and lateral gust + rates, motion + its rates, loads
    trace, _ = system.run("split", case, t_end=0.1)
    assert abs(trace.columns["Fz"][0]) < 1e-6 * np.max(np.abs(trace.columns["Fz"]))  # trimmed at t = 0: no perturbation
    assert abs(trace.columns["theta"][0]) < 1e-12 and abs(trace.columns["x"][0]) < 1e-9


@pytest.mark.slow
def test_bad_build_folder_and_unknown_case_are_named(system, tmp_path) -> None:
    from gustrom.harness.system import BuildOutputError

    with pytest.raises(BuildOutputError, match="summary.json not found"):
        GustSystem(tmp_path)
    with pytest.raises(KeyError, match="no case 'gust_H1'"):
        system.case("gust_H1")
    with pytest.raises(ValueError, match="whole number of steps"):
        system.run("coupled", system.case("gust_H30"), h=0.0007, t_end=0.01)


@pytest.mark.slow
def test_a_refused_parameter_is_a_named_error_and_frees_the_instances(system) -> None:
    from gustrom.harness.cosim import CoSimulationError

    case = system.case("gust_H30")
    master = system.open("coupled", case)
    with pytest.raises(CoSimulationError, match="GustGenerator: exitInitializationMode failed.*'H'"):
        with master:
            master.run({"GustGenerator": {"H": -5.0}}, 0.01, 0.002, [("CoupledGustROM", "load_factor")])
    assert not any(s.open for s in master.slaves.values())
    trace, _ = system.run("coupled", case, t_end=0.01)   # the process carries on
    assert np.all(np.isfinite(trace.columns["Fz"]))


def test_the_split_attitude_is_the_rotation_from_trim_in_earth_axes() -> None:
    """attitude_perturbation inverts composing Earth-axes rotation vectors β onto the trim attitude (pitch α₀):
    the FOM's (φ, θ, ψ) are small rotations about the trimmed stability axes, not Euler-angle differences."""
    from gustrom.core.kinematics import euler_from_quaternion, quaternion_exp, quaternion_from_euler, \
        quaternion_multiply
    from gustrom.harness.system import attitude_perturbation

    alpha0 = 0.05
    beta = np.array([[1e-3, -2e-3, 3e-4], [0.0, 0.0, 0.0], [0.2, 0.1, -0.3], [0.0, 0.0, 2e-3]])
    q = quaternion_multiply(quaternion_exp(beta), np.tile(quaternion_from_euler((0.0, alpha0, 0.0)), (4, 1)))
    np.testing.assert_allclose(attitude_perturbation(q, alpha0), beta, rtol=0, atol=1e-15)
    # a pure yaw about Earth z is a heading change; a roll about Earth x is not an Euler roll when pitched
    assert euler_from_quaternion(q[3])[2] == pytest.approx(2e-3, rel=1e-12)
    rolled = quaternion_multiply(quaternion_exp(np.array([1e-3, 0.0, 0.0])), quaternion_from_euler((0.0, alpha0, 0.0)))
    phi, _, psi = euler_from_quaternion(rolled)
    assert phi == pytest.approx(1e-3 / np.cos(alpha0), rel=1e-6) and psi == pytest.approx(1e-3 * np.tan(alpha0), rel=1e-6)

