"""Exact discretisation of ż = A z + B v for inputs linear over a step (docs/design.md §6).

For v(t_n + s) = v_n + δ_n s/h on [0, h]:

    z_{n+1} = Φ z_n + Γ₀ v_n + Γ₁ δ_n,
    Φ = e^{Ah},  Γ₀ = ∫₀ʰ e^{A(h−s)} ds B,  Γ₁ = ∫₀ʰ e^{A(h−s)} s/h ds B,

blocks of exp([[A h, B h, 0], [0, 0, I], [0, 0, 0]]) (Van Loan 1978). The increment δ_n is
v_{n+1} − v_n for a first-order hold through the samples, h v̇_n for the rate hold (v extrapolated
with its known rate) and 0 for a zero-order hold. :func:`expm` is Higham's (2005) scaling and
squaring with the [13/13] Padé approximant, in numpy only (the FMUs carry this module).
"""
from __future__ import annotations

import math

import numpy as np

_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152

Hold = tuple[np.ndarray, np.ndarray, np.ndarray]


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with the [13/13] Padé approximant (Higham 2005)."""
    m = np.asarray(m, dtype=np.float64)
    n = m.shape[0]
    norm = float(np.max(np.sum(np.abs(m), axis=0))) if n else 0.0
    if not math.isfinite(norm):
        raise ValueError("expm of a matrix with non-finite entries")
    s = max(0, int(math.ceil(math.log2(norm / _THETA13)))) if norm > _THETA13 else 0
    a = m / (2.0 ** s)
    b = _PADE13
    eye = np.eye(n)
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    e = np.linalg.solve(v - u, v + u)
    for _ in range(s):
        e = e @ e
    return e


def input_scale(ah: np.ndarray, bh: np.ndarray) -> float:
    """β = 2^k with ‖Bh‖₁/β ≤ max(‖Ah‖₁, 1): Γ₀, Γ₁ are linear in B, so the Van Loan matrix may carry Bh/β and
    the blocks times β (exactly: β is a power of two). Without it a large B alone would add squarings, which
    cost Φ its accuracy (an integrator's drift over a run)."""
    nb = float(np.max(np.sum(np.abs(bh), axis=0))) if bh.size else 0.0
    na = max(float(np.max(np.sum(np.abs(ah), axis=0))) if ah.size else 0.0, 1.0)
    if not (math.isfinite(nb) and nb > na):
        return 1.0
    return 2.0 ** math.ceil(math.log2(nb / na))


def linear_hold(a: np.ndarray, b: np.ndarray, h: float) -> Hold:
    """(Φ, Γ₀, Γ₁) of the module docstring for step ``h``; OverflowError if they are not finite."""
    r, m = a.shape[0], b.shape[1]
    beta = input_scale(a * h, b * h)
    big = np.zeros((r + 2 * m, r + 2 * m))
    big[:r, :r] = a * h
    big[:r, r:r + m] = b * (h / beta)
    big[r:r + m, r + m:] = np.eye(m)
    e = expm(big)
    mats = (np.ascontiguousarray(e[:r, :r]), np.ascontiguousarray(e[:r, r:r + m] * beta),
            np.ascontiguousarray(e[:r, r + m:] * beta))
    if not all(np.all(np.isfinite(x)) for x in mats):
        raise OverflowError(f"the discretisation for the step {h!r} s overflows")
    return mats


class HoldCache:
    """:func:`linear_hold` of one (A, B), kept for the last ``size`` distinct step sizes."""

    def __init__(self, a: np.ndarray, b: np.ndarray, size: int = 16) -> None:
        self.a, self.b, self.size = a, b, size
        self.steps: dict[float, Hold] = {}

    def get(self, h: float) -> Hold:
        """(Φ, Γ₀, Γ₁) for step h."""
        mats = self.steps.get(h)
        if mats is None:
            mats = linear_hold(self.a, self.b, h)
            if len(self.steps) >= self.size:
                self.steps.clear()
            self.steps[h] = mats
        return mats


def step_states(a: np.ndarray, b: np.ndarray, v: np.ndarray, increments: np.ndarray, h: float,
                z0: np.ndarray) -> np.ndarray:
    """States (n_t, r) of z_{n+1} = Φ z_n + Γ₀ v_n + Γ₁ δ_n from z0, for samples v and increments δ (n_t, m)."""
    phi, gam0, gam1 = linear_hold(a, b, h)
    zs = np.empty((v.shape[0], a.shape[0]))
    z = np.asarray(z0, float)
    zs[0] = z
    for n in range(v.shape[0] - 1):
        z = phi @ z + gam0 @ v[n] + gam1 @ increments[n]
        zs[n + 1] = z
    return zs
