"""The balanced truncation (gustrom.builder.reduction.balanced) against closed forms, the untruncated model and,
on the coarse aircraft's GustROM, the projected ROM it replaces."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as la

from gustrom.builder.pipeline.build import BuildOptions
from gustrom.builder.pipeline.cases import station_gust
from gustrom.builder.reduction.aero_rom import balance_aero_rom, build_aero_rom
from gustrom.builder.reduction.balanced import BalancingError, balanced_truncation, frequency_gramian
from gustrom.builder.reduction.gust_stations import gust_stations
from gustrom.builder.reduction.identification import identify
from gustrom.builder.reduction.pod import pod
from gustrom.core.linear_model import LinearModel
from gustrom.core.signals import Signal


def synthetic(seed: int = 1, n_st: int = 3, neutral: bool = True) -> LinearModel:
    """A free-flying-like model: a neutral pair (or two fast modes) and a slow mode (kept), fast modes; gust inputs
    both ways, rate inputs, an initial map."""
    rng = np.random.default_rng(seed)
    fast = np.diag(-rng.uniform(2.0, 40.0, 10)) + 0.5 * np.triu(rng.standard_normal((10, 10)), 1)
    pair = np.array([[0.0, 1.0], [0.0, 0.0]]) if neutral else np.diag([-3.0, -7.0])
    a = la.block_diag(pair, np.array([[-0.05]]), fast)
    t = np.eye(13) + 0.1 * rng.standard_normal((13, 13))
    a = t @ a @ np.linalg.inv(t)
    names = [f"gust.{d}[{i + 1}]" for d in "wv" for i in range(n_st)]
    m = len(names)
    inputs = tuple(Signal(n, "m/s", "") for n in names)
    rates = tuple(Signal(n.replace("[", "_dot["), "m/s2", "") for n in names)
    outputs = tuple(Signal(f"y{i}", "N", "") for i in range(4)) + (Signal("angle", "rad", ""),)
    return LinearModel(a, rng.standard_normal((13, m)), 0.1 * rng.standard_normal((13, m)),
                       rng.standard_normal((5, 13)), rng.standard_normal((5, m)), 0.01 * rng.standard_normal((5, m)),
                       inputs, rates, outputs,
                       extras={"station_x": np.linspace(10.0, 0.0, n_st), "initial_map": rng.standard_normal((13, 6))})


def test_frequency_gramian_is_the_closed_form_of_a_first_order_lag() -> None:
    """P(Ω) = (1/π) ∫₀^Ω dω / (ω² + a²) = atan(Ω/a) / (π a) for ż = −a z + u."""
    nodes, w = np.polynomial.legendre.leggauss(800)
    for a, big in ((0.5, 300.0), (40.0, 100.0)):
        omega, weights = (nodes + 1) * big / 2, w * big / 2
        p = frequency_gramian(np.linalg.eig(np.array([[-a]])), np.array([[1.0]]), np.ones((omega.size, 1, 1)), np.zeros((1, 0)),
                              omega, weights)
        assert p[0, 0] == pytest.approx(np.arctan(big / a) / (np.pi * a), rel=1e-10)


def test_nothing_dropped_reproduces_the_model_with_its_rate_inputs_and_initial_state() -> None:
    """With a tolerance that keeps every state of every group, the parallel connection is the model itself: the
    same response to gusts with their rates (B′ ≠ 0) and to an initial displacement (1e-8), in both holds."""
    model = synthetic()
    bal = balanced_truncation(model, 200.0, 500.0, 1e-14, keep_decay=0.1, initial_scale=1.0)
    assert bal.kept == 3 and bal.order == 3 + sum(bal.orders.values()) and set(bal.orders) == {"gust.w", "gust.v"}
    rng = np.random.default_rng(2)
    t = np.arange(400) * 1e-3
    u = np.cumsum(rng.standard_normal((t.size, 6)), axis=0) * 1e-2
    u -= u[0]
    u_dot = np.gradient(u, t, axis=0)
    chi = np.array([0.0, 0.0, 0.0, 0.0, 0.02, 0.0])
    for hold in ("rate", "linear"):
        ref = model.simulate(u, u_dot, 1e-3, model.extras["initial_map"] @ chi, hold).array(model.output_names)
        out = bal.model.simulate(u, u_dot, 1e-3, bal.model.extras["initial_map"] @ chi, hold).array(model.output_names)
        assert np.max(np.abs(out - ref)) <= 1e-8 * np.max(np.abs(ref))
    kept = np.sort_complex(bal.model.eigenvalues())[-3:]
    np.testing.assert_allclose(np.sort(kept.real), [-0.05, 0.0, 0.0], atol=1e-6)


def test_the_residualised_states_keep_the_steady_response_exact() -> None:
    """A truncation that drops states (tolerance 0.1) still gives the model's steady gain D − C A⁻¹ B to 1e-9:
    the dropped balanced states are residualised, not cut (a cut would miss it by their DC share)."""
    model = synthetic(neutral=False)
    bal = balanced_truncation(model, 200.0, 500.0, 0.1)
    assert bal.order < model.order - 4

    def gain(m: LinearModel) -> np.ndarray:
        return m.D - m.C @ np.linalg.solve(m.A, m.B)

    np.testing.assert_allclose(gain(bal.model), gain(model), rtol=0, atol=1e-9 * np.max(np.abs(gain(model))))


@pytest.mark.parametrize("change, text", [
    ({"tolerance": 0.0}, "positive number"), ({"tolerance": float("nan")}, "positive number"),
    ({"speed": -1.0}, "speed > 0"), ({"keep_decay": 1e3}, "nothing to truncate")])
def test_bad_settings_are_refused_naming_them(change, text) -> None:
    args = {"speed": 200.0, "omega_max": 500.0, "tolerance": 1e-3, "keep_decay": 0.1} | change
    with pytest.raises(BalancingError, match=text):
        balanced_truncation(synthetic(), **args)


def test_an_input_of_no_group_is_refused() -> None:
    model = synthetic()
    odd = LinearModel(model.A, model.B, model.B_rate, model.C, model.D, model.D_rate,
                      (Signal("thrust", "N", ""),) + model.inputs[1:], model.rates, model.outputs, extras=model.extras)
    with pytest.raises(BalancingError, match="'thrust' belongs to no input group"):
        balanced_truncation(odd, 200.0, 500.0, 1e-3)


@pytest.fixture(scope="module")
def coarse_aero(coarse_fom):
    idn, (st, n) = identify(coarse_fom, check=False), gust_stations(coarse_fom)
    model = build_aero_rom(coarse_fom, idn, pod(coarse_fom, 20, 2.0, direction=("vertical", "lateral")), n, st,
                           ("vertical", "lateral"))
    ref = coarse_fom.aircraft.reference
    tolerance = BuildOptions().aero_balanced_tolerance
    return coarse_fom, model, balance_aero_rom(model, coarse_fom.speed, ref.c_ref, ref.b_ref, 2.0, tolerance)


def test_coarse_gustrom_is_smaller_and_follows_frozen_gusts_and_motion(coarse_aero) -> None:
    """The coarse aircraft's GustROM at the default tolerance: fewer states, and every output within 0.1 % of its
    peak for '1-cos' gusts H = 9 / 30 / 107 m both ways (measured ≤ 2.9e-4), within 0.3 % for a motion with every
    component (8.3e-4). An output is
    compared where validate compares a station load: its peak in the run above 1e-6 of the largest of its unit in the
    run (and of its own largest over the runs: not a symmetry zero)."""
    fom, model, bal = coarse_aero
    assert bal.order < 0.75 * model.order and bal.kept == 0
    names, units, dt = model.output_names, [s.unit for s in model.outputs], 2e-3
    t = np.arange(0.0, 4.0, dt)
    x = model.extras["station_x"]
    n_st, runs = x.size, []
    for H in (9.0, 30.0, 107.0):
        g, gd = station_gust(fom, x, H, 10.0, t)
        for side in (0, 1):
            u, ud = np.zeros((t.size, 6 + 2 * n_st)), np.zeros((t.size, 6 + 2 * n_st))
            u[:, 6 + side * n_st:6 + (side + 1) * n_st], ud[:, 6 + side * n_st:6 + (side + 1) * n_st] = g, gd
            runs.append((f"H = {H:g} m, {'vertical lateral'.split()[side]}", u, ud, 1e-3))
    a = np.column_stack([np.sin((1.0 + 0.4 * k) * t + k) * (1 - np.exp(-2 * t)) for k in range(6)])
    a[:, 3:] *= 0.02
    u = np.hstack([a, np.zeros((t.size, 2 * n_st))])
    runs.append(("motion", u, np.gradient(u, t, axis=0), 3e-3))
    refs = [model.simulate(u, ud, dt).array(names) for _, u, ud, _ in runs]
    largest = np.max([np.max(np.abs(r), axis=0) for r in refs], axis=0)
    for (name, u, ud, tol), ref in zip(runs, refs):
        err = np.max(np.abs(bal.model.simulate(u, ud, dt).array(names) - ref), axis=0)
        peak = np.max(np.abs(ref), axis=0)
        of_unit = np.array([np.max(peak[[j for j, v in enumerate(units) if v == u]]) for u in units])
        compared = (peak > 1e-6 * largest) & (peak > 1e-6 * of_unit)
        worst = np.argmax(np.where(compared, err / np.where(compared, peak, 1.0), 0.0))
        assert np.all(err[compared] <= tol * peak[compared]), (name, names[worst], err[worst] / peak[worst])
