"""Monitoring-station loads of the FOM and the ROM (docs/design.md §2.5): aerodynamic rows of the load sets
outboard of each cut plus the inertial loads of the outboard masses, coarse default aircraft."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from gustrom.builder.aircraft.mass_distribution import MassMoments
from gustrom.builder.aircraft.stations import Station, build_stations
from gustrom.builder.fom.aerodynamics import ALL_ROWS, STATION_ROWS, SteadySolver, linearise
from gustrom.builder.fom.influence import compute_influence
from gustrom.builder.fom.loads import LoadSet, bound_segments, station_sets
from gustrom.builder.fom.station_loads import external_loads, gravity_body, inertial_operator
from gustrom.builder.fom.time_domain import simulate_fom, stack_outputs
from gustrom.builder.pipeline.cases import fom_gust
from gustrom.core.atmosphere import G0
from gustrom.core.signals import TRACE_NAMES, coupled_rom_variables, stations_of
from gustrom.core.trace import read_csv

WING_STATIONS = ("wing_root", "wing_25", "wing_50", "wing_75")
SYMMETRIC = [0, 2, 4]        # F_x, F_z, M_y: the body-axis components a mirror image keeps


def to_body(station: Station, loads: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Station loads (6, ...) as body-axis loads about ``point``: F_b = Rᵀ F, M = Rᵀ M_p + (p − q) × F_b."""
    f = station.rotation.T @ loads[:3]
    m = station.rotation.T @ loads[3:] + np.cross(station.point - point, f, axis=0)
    return np.concatenate([f, m])


@pytest.fixture(scope="module")
def cuts(coarse_fom):
    """The default aircraft with a left wing and tail root cut beside the right ones, linearised about its
    trim with the load sets: right and left root cuts of wing and tail, the fin root, and the whole aircraft
    without parasite drag about the wing root point (body axes)."""
    ac = coarse_fom.aircraft
    by = {s.name: s for s in ac.stations}
    left = tuple(replace(by[n], name=f"{n}_left", side="left") for n in ("wing_root", "htail_root"))
    ac = replace(ac, stations=ac.stations + left)
    stations = {s.name: s for s in build_stations(ac)}
    solver = SteadySolver.for_aircraft(ac)
    steady = coarse_fom.trim.steady
    g = solver.geometry(steady.tail_incidence)
    roots = [stations[n] for n in ("wing_root", "wing_root_left", "htail_root", "htail_root_left", "vtail_root")]
    segs = bound_segments(g.lattice)
    p = stations["wing_root"].point
    whole = LoadSet("aircraft_no_drag", np.ones(segs.ring.size), np.ones(g.lattice.n_panels), p, np.eye(3), False)
    sets = station_sets(ac, g.lattice, roots) + [whole]
    mach = ac.flight.mach
    aero = linearise(g.lattice, g.wake, compute_influence(g.lattice, g.wake, mach), steady, solver.drag,
                     solver.speed, mach, sets)
    return ac, solver, roots, sets, aero, p


def root_identity_errors(roots, loads: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """(right wing root − ½ whole on the symmetric components, Σ root cuts − whole) / |whole|, for the
    loads (6 (n_roots + 1), ...) of the root cuts and the whole aircraft (last)."""
    parts = [to_body(st, loads[6 * k:6 * k + 6], p) for k, st in enumerate(roots)]
    whole = loads[-6:]
    scale = np.max(np.abs(whole))
    half = np.max(np.abs(parts[0][SYMMETRIC] - 0.5 * (parts[0] + parts[1])[SYMMETRIC]))
    return half / scale, np.max(np.abs(sum(parts) - whole)) / scale


def test_root_cuts_are_the_half_aircraft_in_steady_symmetric_flight(cuts):
    """Trim: the right wing-root cut is half the wing (symmetric components, body axes), and the root cuts
    of wing, tail (both sides) and fin add up to the whole aircraft's Kutta–Joukowski loads (no C_D0)."""
    _, solver, roots, sets, aero, p = cuts
    steady = aero.steady
    loads = solver.set_loads(steady, sets)
    np.testing.assert_allclose(loads, aero.loads_ops.steady[6:], rtol=0, atol=1e-9 * np.max(np.abs(loads)))
    half, total = root_identity_errors(roots, loads, p)
    print(f"\nroot cut, trim: half-wing {half:.1e}, sum of root cuts {total:.1e}")
    assert half < 1e-9 and total < 1e-9
    # the whole aircraft without parasite drag: the trim loads less the C_D0 drag
    drag = solver.drag.force(steady.v0)
    f_cg = np.concatenate([loads[-6:-3], loads[-3:] + np.cross(p, loads[-6:-3])])
    np.testing.assert_allclose(f_cg + np.concatenate([drag, np.zeros(3)]), steady.loads, rtol=0,
                               atol=1e-10 * np.max(np.abs(steady.loads)))


def test_steady_station_loads_are_the_outboard_segment_forces(cuts):
    """The load-set route equals :func:`external_loads` of the segment forces ρ Γ (V × l) outboard."""
    ac, solver, roots, sets, aero, _ = cuts
    steady = aero.steady
    g = solver.geometry(steady.tail_incidence)
    segs = g.segments
    forces = solver.rho * steady.gamma[segs.ring][:, None] * np.cross(steady.velocity[segs.point], segs.vector)
    surfaces = [s.name for s in ac.surfaces]
    loads = solver.set_loads(steady, sets)
    for k, st in enumerate(roots):
        on = g.lattice.surface[segs.ring] == surfaces.index(st.surface)
        ref, _ = external_loads(st, segs.midpoint, forces, on)
        np.testing.assert_allclose(loads[6 * k:6 * k + 6], ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


def test_root_cuts_are_the_half_aircraft_in_symmetric_perturbations(cuts, coarse_fom):
    """The same identities for an angle-of-attack perturbation (harmonic, with the wake) and a travelling
    vertical-gust frequency response: the linearised load rows inherit them."""
    _, _, roots, _, aero, p = cuts
    u = coarse_fom.speed
    c = coarse_fom.aircraft.reference.c_ref
    alpha = aero.steady.alpha
    a_hat = np.zeros(6, complex)
    a_hat[:3] = u * 1e-3 * np.array([np.sin(alpha), 0.0, -np.cos(alpha)])      # ∂V/∂α δα
    x = aero.lattice.colloc @ np.array([np.cos(alpha), 0.0, np.sin(alpha)])    # stability x of the points
    for omega in (0.0, 0.5 * u / c):
        responses = {"alpha": aero.motion_frequency_response(omega, a_hat, ALL_ROWS),
                     "gust": aero.gust_frequency_response(omega, "vertical", np.exp(-1j * omega * x / u), ALL_ROWS)}
        for name, loads in responses.items():
            for part in (loads[6:].real, loads[6:].imag):           # after the aircraft set (with C_D0)
                if np.max(np.abs(part)) == 0.0:
                    continue
                half, total = root_identity_errors(roots, part, p)
                print(f"\nroot cut, {name} at omega {omega:.2f}: half-wing {half:.1e}, sum of root cuts {total:.1e}")
                assert half < 1e-9 and total < 1e-9, (name, omega)


def test_linearised_station_loads_match_finite_differences_of_steady_solves(coarse_fom):
    """ω = 0 response of every station row to the six motion inputs against central differences of
    nonlinear steady solves (with the induced velocity) at trim: 1e-6 of the station's largest force
    (moment) entry (the fin's chordwise force is zero to first order)."""
    fom = coarse_fom
    solver = SteadySolver.for_aircraft(fom.aircraft)
    st = fom.trim.steady
    sets = station_sets(fom.aircraft, solver.geometry(st.tail_incidence).lattice, fom.stations)
    u, c = fom.speed, fom.aircraft.reference.c_ref
    steps = np.array([u, u, u, u / c, u / c, u / c]) * 1e-5
    a_cols = np.diag(steps)
    w = -fom.aero.shifted(0.0).solve(fom.aero.B_a @ a_cols)
    lin = fom.aero.loads(w, a_cols, np.zeros_like(a_cols), rows=STATION_ROWS)

    def loads(a: np.ndarray) -> np.ndarray:
        return solver.set_loads(solver.solve_motion(st.v0 + a[:3], a[3:], st.tail_incidence), sets)

    fd = np.column_stack([0.5 * (loads(a_cols[:, j]) - loads(-a_cols[:, j])) for j in range(6)])
    scale = np.repeat(np.max(np.abs(fd.reshape(-1, 2, 3 * 6)), axis=2), 3, axis=1).reshape(-1, 1)
    err = np.max(np.abs(lin - fd) / scale)
    print(f"\nstation loads, linearised against finite differences: {err:.1e}")
    assert err < 1e-6


def rigid_state(fom, chi: np.ndarray, chi_ddot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """FOM state (still air, zero rates) and state rate of a displacement χ and acceleration χ̈ (stability axes)."""
    w = fom.rigid_displacement_state(chi)
    w_dot = np.zeros(fom.n)
    w_dot[fom.n_fluid + 6:] = np.linalg.solve(fom.rigid.T, chi_ddot)
    return w, w_dot


def test_pure_vertical_acceleration_loads_the_outboard_mass(coarse_fom):
    """a_cg = a e_z (body): inertial station loads F = −m_out a e_z, M_p = −(h − m_out p) × a e_z exactly,
    and the outputs' station rows are the aerodynamic rows plus these."""
    fom = coarse_fom
    a = 1.5
    chi_ddot = np.concatenate([fom.R_bs.T @ np.array([0.0, 0.0, a]), np.zeros(3)])
    w, w_dot = rigid_state(fom, np.zeros(6), chi_ddot)
    x = fom.inertial_inputs(w[fom.n_fluid:], w_dot[fom.n_fluid:])
    np.testing.assert_allclose(x, [0, 0, a, 0, 0, 0, 0, 0, 0], rtol=0, atol=1e-14 * a)
    out = fom.outputs(w, w_dot)
    n_f = fom.n_fluid
    aero = fom.aero.loads(w[:n_f], *fom.motion_inputs(w[n_f:], w_dot[n_f:]), rows=STATION_ROWS).reshape(-1, 6)
    for k, st in enumerate(fom.stations):
        m = st.mass
        ref = np.concatenate([st.rotation @ np.array([0.0, 0.0, -m.mass * a]),
                              st.rotation @ np.cross(m.first - m.mass * st.point, np.array([0.0, 0.0, -a]))])
        np.testing.assert_allclose(out["stations"][k] - aero[k], ref, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(ref))))
        if st.axes == "local" and st.surface == "wing":        # shear −m a (e_n · e_z): up is −z
            assert out["stations"][k][2] - aero[k][2] == pytest.approx(m.mass * a * -st.rotation[2, 2], rel=1e-12)


def test_the_whole_aircraft_as_a_station_balances_aero_gravity_thrust_and_inertia(coarse_fom):
    """A station holding every mass, about the CG in body axes, on a free-flight state of the FOM:
    m (Δg_b − a) + ΔF_aero + ΔT_b = 0 and −J ω̇ + ΔM_aero = 0 (the EOM in body axes: the signs of a_cg,
    ω̇ and the gravity turning with the attitude)."""
    fom = coarse_fom
    ac = fom.aircraft
    j = np.asarray(ac.mass.inertia, float)
    everything = Station("all", "", "", "body", np.zeros(3), np.zeros(3), np.eye(3), None,
                         MassMoments(ac.mass.mass, np.zeros(3), 0.5 * np.trace(j) * np.eye(3) - j))
    rng = np.random.default_rng(3)
    w = np.zeros(fom.n)
    w[fom.n_fluid:] = rng.standard_normal(12) * np.array([1, 1, 1, 1e-2, 1e-2, 1e-2] * 2)
    w[:fom.n_fluid] = 1e-2 * rng.standard_normal(fom.n_fluid)
    w_dot = fom.apply(w)
    n_f = fom.n_fluid
    out = fom.outputs(w, w_dot)
    inertial = inertial_operator(everything) @ fom.inertial_inputs(w[n_f:], w_dot[n_f:])
    chi = out["chi"]
    thrust = fom.trim.thrust
    heading = chi[5] + chi[3] * np.tan(fom.trim.steady.alpha)
    d_thrust = fom.R_bs @ (thrust * heading * np.array([0.0, 1.0, 0.0]) + np.cross([thrust, 0.0, 0.0], chi[3:]))
    residual = inertial + np.concatenate([out["force_body"] + d_thrust, out["moment_body"]])
    scale = np.max(np.abs(inertial))
    assert np.max(np.abs(residual)) < 1e-9 * scale


def test_trim_station_loads(coarse_fom):
    """1 g trim: aerodynamic steady rows + inertial loads at the trimmed gravity; the wing's bending
    moment and shear fall outboard; the fin carries only its weight (no side force in symmetric flight)."""
    fom = coarse_fom
    trim = fom.station_trim_loads
    names = [st.name for st in fom.stations]
    g_b = gravity_body(fom.trim.steady.alpha)
    for k, st in enumerate(fom.stations):
        inertial = inertial_operator(st) @ np.concatenate([np.zeros(6), g_b])
        np.testing.assert_allclose(trim[k] - inertial, fom.aero.loads_ops.steady[6 + 6 * k:12 + 6 * k], rtol=0,
                                   atol=1e-12 * np.max(np.abs(trim[k])))
    wing = np.array([trim[names.index(n)] for n in WING_STATIONS])
    print("\n1 g trim station loads (shear kN, bending kN m, torque kN m):")
    for n, row in zip(names, trim):
        print(f"  {n:11s} {row[2] / 1e3:9.2f} {row[3] / 1e3:10.2f} {row[4] / 1e3:10.2f}")
    assert np.all(np.diff(np.abs(wing[:, 3])) < 0) and np.all(np.diff(np.abs(wing[:, 2])) < 0)
    assert np.all(wing[:, 3] > 0) and np.all(wing[:, 2] > 0)    # lift exceeds the wing's weight: up-bending
    fin = trim[names.index("vtail_root")]
    scale = np.max(np.abs(fin))
    assert np.max(np.abs(fin[2:5])) < 1e-9 * scale
    fin_mass = fom.stations[names.index("vtail_root")].mass.mass
    assert fin[1] == pytest.approx(-fin_mass * G0 * np.cos(fom.trim.steady.alpha), rel=1e-2)   # its weight along e_s


def test_outputs_traces_and_rom_rows_carry_the_stations(coarse_fom, tmp_path):
    """The station columns follow today's 27 unchanged ones, N and N.m; a FOM trace writes them to CSV."""
    fom = coarse_fom
    names = [s.name for s in fom.signals]
    assert tuple(names[:len(TRACE_NAMES)]) == TRACE_NAMES
    assert names[len(TRACE_NAMES):len(TRACE_NAMES) + 6] == [
        "wing_root.F_chord", "wing_root.F_span", "wing_root.shear", "wing_root.bending", "wing_root.torque",
        "wing_root.M_normal"]
    assert len(names) == len(TRACE_NAMES) + 6 * len(fom.stations)
    w = np.random.default_rng(0).standard_normal((fom.n, 2))
    assert stack_outputs(fom.outputs(w, w)).shape == (len(names), 2)
    trace = simulate_fom(fom, 0.1, 0.01, gust=fom_gust(fom, 30.0, 0.1))
    trace.write_csv(tmp_path / "t.csv")
    header = (tmp_path / "t.csv").read_text().splitlines()[0].split(",")
    assert "wing_root.shear [N]" in header and "wing_root.bending [N.m]" in header
    assert read_csv(tmp_path / "t.csv").names == trace.names


@pytest.mark.slow
def test_coarse_build_gates_every_station_load_and_the_fmus_keep_their_outputs(coarse_build):
    """ROM against FOM on every station load component of every gated case within the 1 % of the integrated
    loads; the saved ROM carries the station outputs, the CoupledGustROM FMU still exactly today's outputs."""
    import fmpy
    from gustrom.core.linear_model import LinearModel
    out, summary = coarse_build
    rows = [r for r in summary.validation.cases if "." in r.quantity]
    gated = [r for r in rows if r.gated]
    cases = {r.case for r in gated}
    assert {"initial_pitch", "gust_H9", "gust_H30", "gust_H58", "gust_H80", "gust_H107", "fixed_gust_H58"} <= cases
    for case in cases:
        compared = {r.quantity for r in gated if r.case == case}
        assert {f"{n}.{c}" for n in WING_STATIONS for c in ("shear", "bending", "torque")} <= compared, case
        if not case.startswith(("lateral", "oblique")):
            assert "vtail_root.shear" not in compared              # a symmetry zero in a vertical gust
        else:
            assert "vtail_root.shear" in compared                  # the fin's shear is what a lateral gust loads
    worst = max(gated, key=lambda r: max(r.peak_rel_error, r.nrmse))
    print(f"\n{len(gated)} gated station-load rows, worst {worst.case}/{worst.quantity}/{worst.rom}: "
          f"peak {100 * worst.peak_rel_error:.3f} %, NRMSE {100 * worst.nrmse:.3f} %")
    assert all(r.passed for r in gated)
    model = LinearModel.load(out / "rom" / "rom_combined.npz")
    assert "wing_root.bending" in model.output_names and model.output_names[:len(TRACE_NAMES)] == TRACE_NAMES
    fmus = sorted(out.glob("fmus*/CoupledGustROM.fmu")) + sorted(out.glob("fmus*/*/CoupledGustROM.fmu"))
    assert fmus
    for fmu in fmus:
        md = fmpy.read_model_description(str(fmu))
        outputs = [v.name for v in md.modelVariables if v.causality == "output" and not v.name.startswith("_")]
        assert outputs == list(coupled_rom_variables(stations_of(model.output_names)).values()), fmu
    reference = json.loads((out / "summary.json").read_text())["cases"][0]["reference"]
    assert "wing_root.shear" in read_csv(out / reference).names
