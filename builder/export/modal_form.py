"""The modal form of a ROM for fast stepping in the native FMUs (docs/design.md §8.11).

The rate-hold state ξ = x − B′u of a :class:`LinearModel` obeys ξ̇ = A ξ + B_ξ u, y = C ξ + D_ξ u + D′ u̇
(:class:`gustrom.core.linear_model.RateHold`). With ξ = T z and A = T Λ T⁻¹, Λ real block diagonal,

    ż = Λ z + Q (R u),   y = (C T) z + D_ξ u + D′ u̇,   T⁻¹ B_ξ = Q R  (Q: r × q, R: q × m),

where Q R is the SVD of T⁻¹ B_ξ truncated at singular values below ``rank_tol`` times the largest.
A step then costs the diagonal blocks, 2 q m for R u and R u̇ and 2 r q for the discretised Q
instead of r² + 2 r m: for the default aircraft's GustROM (r = 375, m = 77, q ≈ 37) a fifth.

T and Λ come from :func:`gustrom.builder.reduction.modal_blocks.block_diagonal`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gustrom.builder.reduction.modal_blocks import SPLIT_BOUND, block_diagonal
from gustrom.core.linear_model import LinearModel, RateHold

#: Singular values of T⁻¹ B_ξ below this fraction of the largest are dropped from the input map.
RANK_TOL = 1e-14


@dataclass(frozen=True)
class ModalForm:
    """ż = Λ z + Q R u, y = C_z z + D_ξ u + D′ u̇, ξ = T z (module docstring)."""

    block_sizes: tuple[int, ...]   # sizes of the diagonal blocks of Λ, in order
    lam: np.ndarray                # Λ (r × r), block diagonal
    q: np.ndarray                  # Q (r × q)
    r: np.ndarray                  # R (q × m)
    c: np.ndarray                  # C T (p × r)
    d_xi: np.ndarray               # D + C B′ (p × m)
    d_rate: np.ndarray             # D′ (p × m)
    b_rate: np.ndarray             # T⁻¹ B′ (r × m): z(0) = T⁻¹ x(0) − T⁻¹ B′ u(0)
    t: np.ndarray                  # T (r × r)
    t_inv: np.ndarray              # T⁻¹ (r × r)

    @property
    def rank(self) -> int:
        return self.q.shape[1]

    def blocks(self) -> list[np.ndarray]:
        """The diagonal blocks of Λ."""
        ends = np.cumsum(self.block_sizes)
        return [self.lam[e - k:e, e - k:e] for k, e in zip(self.block_sizes, ends)]


def modal_form(model: LinearModel, bound: float = SPLIT_BOUND, rank_tol: float = RANK_TOL) -> ModalForm:
    """The modal form of ``model``'s rate-hold stepping (module docstring)."""
    hold = RateHold(model)
    t, lam, sizes = block_diagonal(model.A, bound)
    t_inv = np.linalg.inv(t)
    u, sv, vt = np.linalg.svd(t_inv @ hold.B_xi, full_matrices=False)
    q = max(1, int(np.sum(sv > rank_tol * sv[0]))) if sv.size and sv[0] > 0 else 1
    return ModalForm(sizes, lam, u[:, :q] * sv[:q], vt[:q], model.C @ t, hold.D_xi, model.D_rate,
                     t_inv @ model.B_rate, t, t_inv)
