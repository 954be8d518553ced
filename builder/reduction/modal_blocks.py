"""The real block-diagonal (modal) form of a state matrix: A = T Λ T⁻¹ (docs/design.md §8.11).

:func:`block_diagonal` builds T and Λ from the real Schur form A = U S Uᵀ (Bavely & Stewart 1979):
the Schur blocks are sorted by eigenvalue so that close eigenvalues are neighbours, then each
leading cluster is split off the rest by the Sylvester equation S₁₁ Y − Y S₂₂ = −S₁₂ (LAPACK
``dtrsyl``); a cluster whose Y exceeds ``bound`` in magnitude (near-equal or defective
eigenvalues, e.g. the rigid-body integrators) takes in the next Schur block and tries again.
So cond(T) stays moderate (≈ 10⁴ for the default ROMs) and a defective cluster stays one dense block.
Used by the native FMUs' modal stepping, the sweep's modal runs and the balanced truncation.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sl
from scipy.linalg import lapack

#: Largest |Y| entry accepted when splitting a cluster off (larger: the cluster grows).
SPLIT_BOUND = 1e3


def _schur_blocks(s: np.ndarray) -> list[tuple[int, int]]:
    """(start, size) of the 1 × 1 and 2 × 2 diagonal blocks of the quasi-triangular ``s``."""
    out, i, n = [], 0, s.shape[0]
    while i < n:
        k = 2 if i + 1 < n and s[i + 1, i] != 0.0 else 1
        out.append((i, k))
        i += k
    return out


def _eigenvalue(s: np.ndarray, start: int, size: int) -> complex:
    """The eigenvalue of a Schur block (the one with positive imaginary part for a 2 × 2 block)."""
    if size == 1:
        return complex(s[start, start])
    a, b, c, d = s[start, start], s[start, start + 1], s[start + 1, start], s[start + 1, start + 1]
    return complex((a + d) / 2, np.sqrt(max(-(a - d) ** 2 / 4 - b * c, 0.0)))


def sorted_schur(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real Schur form A = U S Uᵀ with the diagonal blocks sorted by (Re λ, |Im λ|) (LAPACK ``dtrexc``)."""
    s, u = sl.schur(np.asarray(a, float), output="real")
    blocks = _schur_blocks(s)
    keys = [(lam.real, abs(lam.imag)) for lam in (_eigenvalue(s, i, k) for i, k in blocks)]
    order = sorted(range(len(blocks)), key=keys.__getitem__)
    sizes = [blocks[j][1] for j in order]
    position = [blocks[j][0] for j in range(len(blocks))]        # current start of each original block
    target = 0
    for j, k in zip(order, sizes):
        start = position[j]
        if start != target:
            s, u, info = lapack.dtrexc(s, u, start + 1, target + 1)
            if info != 0:
                raise np.linalg.LinAlgError(f"reordering the Schur form failed (dtrexc info {info})")
            for other in range(len(blocks)):                     # blocks between target and start move down
                if target <= position[other] < start:
                    position[other] += k
            position[j] = target
        target += k
    return s, u


def block_diagonal(a: np.ndarray, bound: float = SPLIT_BOUND) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """(T, Λ, block sizes) with A = T Λ T⁻¹, Λ real block diagonal (module docstring)."""
    s, t = sorted_schur(a)
    n = s.shape[0]
    schur = _schur_blocks(s)
    sizes: list[int] = []
    start, b = 0, 0
    while start < n:
        end = start + schur[b][1]
        b += 1
        while end < n:
            y, scale, info = lapack.dtrsyl(s[start:end, start:end], s[end:, end:], -s[start:end, end:], isgn=-1)
            if info == 0 and scale > 0 and np.max(np.abs(y)) <= bound * scale:
                t[:, end:] += t[:, start:end] @ (y / scale)
                s[start:end, end:] = 0.0
                break
            end += schur[b][1]
            b += 1
        sizes.append(end - start)
        start = end
    lam = np.zeros_like(s)
    for e, k in zip(np.cumsum(sizes), sizes):
        lam[e - k:e, e - k:e] = s[e - k:e, e - k:e]
    return t, lam, tuple(sizes)
