"""The modal form of the native ROM FMUs (builder/export/modal_form.py) against the model it transforms: the
similarity reproduces A, the blocks carry A's eigenvalues, a defective eigenvalue stays in one block, the input
map has the numerical rank of B_xi, and stepping the modal form equals the dense rate hold."""
from __future__ import annotations

import numpy as np
import pytest
from fmu_driver import random_model

from gustrom.builder.export.modal_form import modal_form
from gustrom.builder.reduction.modal_blocks import block_diagonal, sorted_schur
from gustrom.core.discretisation import linear_hold
from gustrom.core.linear_model import LinearModel, RateHold
from gustrom.core.signals import AERO_ROM_SIGNALS, MOTION_INPUTS, MOTION_RATES, gust_inputs


def _jordan_system(seed: int = 0) -> np.ndarray:
    """A 12 × 12 matrix similar to: a double eigenvalue 0 in one Jordan block, a triple −1, pairs and reals."""
    rng = np.random.default_rng(seed)
    j = np.zeros((12, 12))
    j[0, 1] = 1.0                                          # Jordan block of 0 (rigid-body integrator)
    j[2:5, 2:5] = -np.eye(3) + np.diag([1.0, 1.0], 1)      # Jordan block of -1, size 3
    for k, (a, b) in zip((5, 7), ((-0.3, 4.0), (-2.0, 0.5))):
        j[k:k + 2, k:k + 2] = [[a, b], [-b, a]]
    j[9, 9], j[10, 10], j[11, 11] = -5.0, -0.2, -40.0
    v = rng.standard_normal((12, 12))
    return v @ j @ np.linalg.inv(v)


def test_block_diagonal_reproduces_a_with_its_eigenvalues_and_keeps_defective_clusters_together() -> None:
    a = _jordan_system()
    t, lam, sizes = block_diagonal(a)
    assert np.linalg.norm(t @ lam @ np.linalg.inv(t) - a) <= 1e-11 * np.linalg.norm(a)
    mask = np.zeros_like(lam, bool)
    for e, k in zip(np.cumsum(sizes), sizes):
        mask[e - k:e, e - k:e] = True
    assert np.all(lam[~mask] == 0.0) and sum(sizes) == 12
    blocks = [lam[e - k:e, e - k:e] for e, k in zip(np.cumsum(sizes), sizes)]
    eig = np.concatenate([np.linalg.eigvals(b) for b in blocks])
    # defective eigenvalues are ill-conditioned: 0 (double) to ~1e-8, -1 (triple) to ~1e-5
    for target, multiplicity, tol in ((0.0, 2, 1e-6), (-1.0, 3, 1e-3)):
        near = [k for k, b in enumerate(blocks) if np.any(np.abs(np.linalg.eigvals(b) - target) < tol)]
        assert len(near) == 1 and sizes[near[0]] >= multiplicity, (target, sizes)
    simple = [-0.3 + 4j, -0.3 - 4j, -2 + 0.5j, -2 - 0.5j, -5.0, -0.2, -40.0]
    for lam_k in simple:
        assert np.min(np.abs(eig - lam_k)) < 1e-9 * max(1.0, abs(lam_k))
    assert np.linalg.cond(t) < 1e6


def test_sorted_schur_is_a_schur_form_with_increasing_real_parts() -> None:
    rng = np.random.default_rng(4)
    a = rng.standard_normal((30, 30))
    s, u = sorted_schur(a)
    np.testing.assert_allclose(u @ s @ u.T, a, atol=1e-12 * np.abs(a).max() * 30)
    np.testing.assert_allclose(u.T @ u, np.eye(30), atol=1e-13)
    re = [s[i, i] for i in range(30)]
    assert np.all(np.diff(re) >= -1e-12)              # a 2 x 2 block has equal diagonal entries after dtrexc


def _model(seed: int = 2, rank: int | None = None) -> LinearModel:
    w, wd = gust_inputs("vertical", 9)
    model = random_model(MOTION_INPUTS + w, MOTION_RATES + wd, AERO_ROM_SIGNALS, 14, seed,
                         {"station_x": np.linspace(8, -12, 9), "added_mass": np.eye(6)}, {"direction": "vertical"})
    if rank is None:
        return model
    rng = np.random.default_rng(seed)
    b = rng.standard_normal((14, rank)) @ rng.standard_normal((rank, model.B.shape[1]))
    return LinearModel(model.A, b, np.zeros_like(b), model.C, model.D, model.D_rate, model.inputs, model.rates,
                       model.outputs, extras=model.extras, info=model.info)


def test_input_map_has_the_numerical_rank_of_b_xi() -> None:
    full, low = modal_form(_model()), modal_form(_model(rank=4))
    assert full.rank == 14 and low.rank == 4          # 15 inputs, 14 states: rank 14; a rank-4 B keeps 4
    model = _model()
    b_xi = RateHold(model).B_xi
    np.testing.assert_allclose(full.t @ full.q @ full.r, b_xi, atol=1e-11 * np.abs(b_xi).max())


@pytest.mark.parametrize("h", [0.001, 0.05])
def test_modal_stepping_equals_the_dense_rate_hold(h: float) -> None:
    model = _model(rank=5)
    mf = modal_form(model)
    hold = RateHold(model)
    rng = np.random.default_rng(1)
    n, m = 300, model.B.shape[1]
    u, u_dot = np.cumsum(rng.standard_normal((n, m)), 0) * 0.01, rng.standard_normal((n, m))
    x0 = rng.standard_normal(14)
    phi, g0, g1 = linear_hold(mf.lam, mf.q, h)
    xi, z = hold.start(x0, u[0]), mf.t_inv @ x0 - mf.b_rate @ u[0]
    y_dense, y_modal = [], []
    for k in range(n):
        y_dense.append(hold.outputs(xi, u[k], u_dot[k]))
        y_modal.append(mf.c @ z + mf.d_xi @ u[k] + mf.d_rate @ u_dot[k])
        xi = hold.step(xi, u[k], u_dot[k], h)
        z = phi @ z + g0 @ (mf.r @ u[k]) + g1 @ (mf.r @ (h * u_dot[k]))
    y_dense, y_modal = np.array(y_dense), np.array(y_modal)
    scale = np.abs(y_dense).max(axis=0)
    assert np.max(np.abs(y_modal - y_dense).max(axis=0) / scale) < 1e-10
