"""Aerodynamic ROM for the split system (GustROM ⇄ FlightDynamics6DOF, DESIGN §5).

The fluid equations of the FOM (:mod:`builder.aerodynamics`) projected on the fluid parts of
the combined basis: V_f = orthonormal basis of (fluid parts of the EMD right eigenvectors, POD
modes), Galerkin (W_f = V_f). (The fluid parts of the left eigenvectors are no test basis for
the fluid equations alone: that Petrov–Galerkin model was measured unstable.)

    ż = A z + B_a a + B g,      f = C z + D_a a + D g + D′ ġ,

with a = (ΔV, ω) the motion inputs (relative-wind perturbation at the CG and body rates, body
axes — the 6-DOF block's ``motion.dV`` and ``motion.omega``), g the gust at the stations, and
f the body-axis aerodynamic force and moment perturbations about the CG.

Split convention (what each block counts, so nothing is counted twice or missed):
- this ROM: every aerodynamic load perturbation *except* the apparent-mass term D_ȧ ȧ;
- the 6-DOF block: that term as an added mass, M_add = −D_ȧ S with S = diag(−1, −1, −1, 1, 1, 1)
  (ȧ = S ν̇), the body-fixed trimmed aerodynamic loads (so they turn with the body), gravity,
  and the thrust (horizontal, along the azimuth of the body x axis).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from .fom import FullOrderModel
from .identification import Identification
from .pod import PODBasis
from .rom import emd_real_basis

APPARENT_MASS_SIGN = np.diag([-1.0, -1.0, -1.0, 1.0, 1.0, 1.0])


@dataclass(frozen=True)
class AeroReducedModel:
    """ż = A z + B_a a + B g, f = C z + D_a a + D g + D′ ġ (loads without the apparent mass)."""

    A: np.ndarray
    B_motion: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D_motion: np.ndarray
    D: np.ndarray
    D_rate: np.ndarray
    added_mass: np.ndarray      # M_add for the 6-DOF block
    station_x: np.ndarray

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def simulate(self, a: np.ndarray, g: np.ndarray, g_dot: np.ndarray, dt: float) -> np.ndarray:
        """Loads (n_t, 6) for inputs sampled every dt, exact for inputs linear between samples."""
        r = self.order
        b = np.hstack([self.B_motion, self.B, np.zeros_like(self.B)])
        m = b.shape[1]
        big = np.zeros((r + 2 * m, r + 2 * m))
        big[:r, :r] = self.A * dt
        big[:r, r:r + m] = b * dt
        big[r:r + m, r + m:] = np.eye(m)
        e = la.expm(big)
        phi, gam0, gam1 = e[:r, :r], e[:r, r:r + m], e[:r, r + m:]
        v = np.hstack([a, g, g_dot])
        z = np.zeros(r)
        zs = np.empty((v.shape[0], r))
        zs[0] = z
        for n in range(v.shape[0] - 1):
            z = phi @ z + gam0 @ v[n] + gam1 @ (v[n + 1] - v[n])
            zs[n + 1] = z
        return zs @ self.C.T + a @ self.D_motion.T + g @ self.D.T + g_dot @ self.D_rate.T


def build_aero_rom(fom: FullOrderModel, idn: Identification, pod_basis: PODBasis, N: np.ndarray,
                   station_x: np.ndarray, direction: str = "vertical") -> AeroReducedModel:
    """Project the fluid model on the fluid parts of the combined basis (module docstring)."""
    v_emd, _, _ = emd_real_basis(idn, fom.n_fluid)
    nf = fom.n_fluid
    V, _ = la.qr(np.hstack([v_emd[:nf], pod_basis.modes]), mode="economic")
    aero = fom.aero
    A = V.T @ aero.apply_ff(V)
    B_motion = V.T @ aero.B_a
    B = V.T @ aero.gust_input(direction, N)
    g = aero.gusts[direction]
    C = aero.C_w @ V
    return AeroReducedModel(A, B_motion, B, C, aero.D_a, g.load @ N, g.load_rate @ N,
                            -aero.D_adot @ APPARENT_MASS_SIGN, station_x)
