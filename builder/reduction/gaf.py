"""Generalised aerodynamic force (GAF) matrices Q (paper Eq. 20–22, Fig. 4).

Splitting the rigid-body block of the coupled Jacobian into the in-vacuo kinematics
A_rr⁰ = [[0, I], [0, 0]] and the rest, the spectral Schur complement of Eq. (17) reads

    S_β(λ) = A_rr⁰ − λI + β Q(λ),   Q(λ) = (A_rr − A_rr⁰) − A_rf (A_ff − λI)⁻¹ A_fr,

so that Eq. (22), [(A_rr⁰ − λI) + βQ] φ_r = 0, follows with +βQ (docs/design.md §5.1: Eq. 21 as printed
drops the minus sign of Eq. 8), and β = 0 leaves the twelve in-vacuo roots at the origin. Q
holds everything the air and the external forces add: quasi-steady and apparent-mass terms of
the bound circulation, the wake lag, gravity/thrust turning (∂f_a/∂o), in rows scaled by the
apparent-mass-corrected modal mass.

Since A_fr = F K with F = B_a (n_f × 6) (:meth:`FullOrderModel.motion_excitation`), every
evaluation of Q costs six LFD solves of Eq. (8) — as the paper's six harmonic rigid-body
motions per frequency. The samples are taken at 7 reduced frequencies k_j = 0.05 (j/6)³,
k = ωc/(2U), and interpolated between by a cubic spline per entry (a cubic Hermite spline whose
node slopes make it C²). Between the samples Q is a piecewise cubic in ω; for damped motion
(Re λ ≠ 0) it is either evaluated on the imaginary axis, Q(λ) ≈ Q(i Im λ) (damping neglected,
the paper's p-k simplification), or continued analytically to ω = −iλ
(:meth:`SampledGAF.continued`), which costs nothing more and removes the p-k error for
well-damped modes (README: identification).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from gustrom.builder.fom.coupled import FullOrderModel
from gustrom.core.frequency import angular_frequency

N_SAMPLES = 7
K_MAX = 0.05
EXPONENT = 3.0


def sample_reduced_frequencies(n: int = N_SAMPLES, k_max: float = K_MAX, exponent: float = EXPONENT) -> np.ndarray:
    """Power-law spacing k_j = k_max (j/(n−1))^exponent, j = 0 … n−1 (paper Section 4)."""
    return k_max * (np.arange(n) / (n - 1)) ** exponent


def gaf(fom: FullOrderModel, lam: complex, *, with_derivative: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """Q(λ) (12 × 12) from six LFD solves at the complex λ; with dQ/dλ (six more solves) if asked.

    dQ/dλ = −A_rf (A_ff − λI)⁻² A_fr.
    """
    F, K = fom.motion_excitation()
    solver = fom.shifted_fluid(lam)
    X = solver.solve(F)                                   # (A_ff − λI)⁻¹ F
    q = (fom.A_rr - fom.A_rr_kinematic) - (fom.A_rf @ X) @ K
    dq = None
    if with_derivative:
        dq = -(fom.A_rf @ solver.solve(X)) @ K
    return q, dq


@dataclass(frozen=True)
class SampledGAF:
    """Q at the sample frequencies and its cubic interpolant in ω (p-k: Q(λ) ≈ Q(i Im λ))."""

    omega: np.ndarray          # (7,) rad/s
    k: np.ndarray              # (7,) reduced frequencies
    Q: np.ndarray              # (7, 12, 12) complex
    lfd_solves: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "_re", CubicSpline(self.omega, self.Q.real, axis=0))
        object.__setattr__(self, "_im", CubicSpline(self.omega, self.Q.imag, axis=0))

    @property
    def omega_max(self) -> float:
        return float(self.omega[-1])

    def __call__(self, omega: float) -> np.ndarray:
        """Q(iω) for 0 ≤ ω ≤ ω_max (and slightly below 0: :meth:`_check`)."""
        self._check(omega)
        return self._re(omega) + 1j * self._im(omega)

    def d_domega(self, omega: float) -> np.ndarray:
        """∂Q/∂ω of the interpolant."""
        self._check(omega)
        return self._re(omega, 1) + 1j * self._im(omega, 1)

    def continued(self, lam: complex) -> tuple[np.ndarray, np.ndarray]:
        """Q(λ) and dQ/dλ by analytic continuation of the spline off the imaginary axis.

        Each spline piece is a cubic polynomial in ω, hence analytic: evaluated at the complex
        ω = −iλ (the piece chosen by Im λ) it gives Q for damped motion from the harmonic
        samples alone, with dQ/dλ = −i dQ/dω exact for the interpolant.
        """
        w = -1j * complex(lam)
        self._check(w.real)
        k = int(np.clip(np.searchsorted(self.omega, w.real, side="right") - 1, 0, self.omega.size - 2))
        x = w - self.omega[k]
        c = self._re.c[:, k] + 1j * self._im.c[:, k]            # (4, 12, 12), highest power first
        value = ((c[0] * x + c[1]) * x + c[2]) * x + c[3]
        slope = (3 * c[0] * x + 2 * c[1]) * x + c[2]
        return value, -1j * slope

    def _check(self, omega: float) -> None:
        """ω within the samples, or below 0 by at most the first interval: the first piece continued, as it is
        off the axis (a real mode's Newton iterate strays to Im λ < 0 by round-off: −3.2e-6 rad/s at Mach 0.70,
        6 km on the coarse aircraft)."""
        if not -self.omega[1] <= omega <= self.omega_max * (1 + 1e-12):
            raise ValueError(f"frequency {omega:.5g} rad/s is outside the sampled GAF range "
                             f"[0, {self.omega_max:.5g}] rad/s (k_max = {self.k[-1]:.3g})")


def sample_gaf(fom: FullOrderModel, k: np.ndarray | None = None) -> SampledGAF:
    """Q(iω_j) at the sample reduced frequencies (6 LFD solves each: 42 for the default 7)."""
    k = sample_reduced_frequencies() if k is None else np.asarray(k, float)
    omega = angular_frequency(k, fom.speed, fom.aircraft.reference.c_ref)
    before = fom.aero.solve_count["solves"]
    q = np.array([gaf(fom, 1j * w)[0] for w in omega])
    return SampledGAF(omega, k, q, fom.aero.solve_count["solves"] - before)


def physical_gaf(fom: FullOrderModel, q: np.ndarray, omega: float) -> np.ndarray:
    """Q for harmonic motion in physical axes (Eq. 26): force/moment (stability axes) per unit χ̂.

    For χ = χ̂ e^{iωt}: η = T⁻¹χ̂, η̇ = iωη, modal acceleration rows of Q, mapped back to
    physical loads by M_χ T (mass-normalised modes: M_χ T Tᵀ = I on the loads).
    """
    T = fom.rigid.T
    t_inv = np.linalg.inv(T)
    modal = q[6:, :6] @ t_inv + 1j * omega * (q[6:, 6:] @ t_inv)
    return fom.rigid.mass_matrix @ T @ modal
