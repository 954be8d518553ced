"""Proper orthogonal decomposition of the gust response (paper Section 2.3, snapshot method).

Snapshots are harmonic responses to sinusoidal vertical gusts travelling at U∞,
û_j,i = exp(iω_j (x_i − x_front)/U∞) (x_i the stability-axis x of collocation point i, so the
gust reaches the tail after the wing), in one of two forms:

- ``fixed`` (the paper's): Eq. (9) for the fixed aircraft, (A_ff − iω_j I) ŵ_f = −B_g û_j —
  one LFD solve per snapshot;
- ``coupled`` (default): Eq. (9) with the coupled Jacobian of the free aircraft,
  (A − iω_j I) ŵ = −(B + iω_j B′) û_j, keeping the fluid part — the gust response *including*
  the air's response to the motion the gust causes. It costs seven LFD solves per snapshot
  (one for the gust, six for the Schur complement's coupling, Eq. 17) and is what keeps the
  long gusts' pitching moment accurate (README). At k = 0 the coupled system is singular (the
  neutral translations), so that snapshot is the fixed aircraft's.
The snapshot matrix holds the m solutions and their complex conjugates; since the conjugate
pairs span the same space as the real and imaginary parts, POD is the SVD of the real matrix
[Re ŵ_1 … Re ŵ_m, Im ŵ_1 … Im ŵ_m] (the Im of a k = 0 snapshot is zero and adds nothing). The
left singular vectors are the POD modes Φ_POD (orthonormal), the squared singular values their
energies.

Reduced frequencies k = ωc/(2U) follow the power law k_j = k_max (j/(m−1))^p on [0, k_max]
(p = 2: long gusts live at small k); k_max = 2 follows the paper and covers the shortest gust,
H = 9 m. The paper used m = 20; this FOM's wake carries the shed vorticity undamped for 20 spans,
so its state between the snapshot frequencies needs denser sampling: m = 40 is the default
(docs/design.md §6.1; README for the errors with 20 and 40).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from gustrom.builder.fom.coupled import FullOrderModel
from gustrom.core.frequency import angular_frequency
from gustrom.core.signals import direction_label, gust_directions

N_SNAPSHOTS = 40
K_MAX = 2.0
SPACING_EXPONENT = 2.0
SNAPSHOT_KINDS = ("coupled", "fixed")


@dataclass(frozen=True)
class PODBasis:
    """POD modes of the fluid gust response."""

    modes: np.ndarray          # (n_f, r) orthonormal
    singular_values: np.ndarray
    k: np.ndarray              # snapshot reduced frequencies
    lfd_solves: int
    kind: str = "coupled"
    direction: str = "vertical"   # the gust directions of the snapshots (:func:`direction_label`)

    @property
    def energy_fraction(self) -> np.ndarray:
        """Cumulative energy fraction captured by the first 1 … r modes."""
        e = self.singular_values**2
        return np.cumsum(e) / e.sum()

    @property
    def n_modes(self) -> int:
        return self.modes.shape[1]


def gust_phase(fom: FullOrderModel, omega: float) -> np.ndarray:
    """û at the collocation points for a unit sinusoidal gust travelling at U∞ (front at the nose)."""
    x = fom.gust_points_stability()[:, 0]
    return np.exp(1j * omega * (x - x.max()) / fom.speed)


def snapshot_frequencies(n: int = N_SNAPSHOTS, k_max: float = K_MAX, exponent: float = SPACING_EXPONENT) -> np.ndarray:
    """k_j = k_max (j/(n−1))^exponent, j = 0 … n−1."""
    return k_max * np.linspace(0.0, 1.0, n) ** exponent


def gust_snapshots(fom: FullOrderModel, k: np.ndarray, kind: str = "coupled",
                   direction: str = "vertical") -> np.ndarray:
    """Fluid parts ŵ_f(k_j) of the harmonic gust responses (module docstring): (n_f, m)."""
    if kind not in SNAPSHOT_KINDS:
        raise ValueError(f"POD snapshots must be one of {SNAPSHOT_KINDS} (got '{kind}')")
    omegas = angular_frequency(np.asarray(k), fom.speed, fom.aircraft.reference.c_ref)
    cols = []
    for w in omegas:
        u = gust_phase(fom, w)
        if kind == "fixed" or w == 0.0:
            cols.append(-fom.shifted_fluid(1j * w).solve(fom.aero.gust_input(direction, u)))
        else:
            full = -fom.shifted(1j * w).solve(fom.gust_input(direction, u, 1j * w * u))
            cols.append(full[:fom.n_fluid])
    return np.column_stack(cols)


def pod(fom: FullOrderModel, n_snapshots: int = N_SNAPSHOTS, k_max: float = K_MAX, n_modes: int | None = None,
        kind: str = "coupled", exponent: float = SPACING_EXPONENT,
        direction: str | Sequence[str] = "vertical") -> PODBasis:
    """POD basis from ``n_snapshots`` gust LFD responses on [0, k_max] in each gust direction of ``direction``
    (:func:`gust_directions`; the snapshots of all directions in one SVD); (2·n_snapshots − 1) modes per
    direction at most."""
    if n_snapshots < 2 or not np.isfinite(k_max) or k_max <= 0:
        raise ValueError(f"POD needs n_snapshots >= 2 and k_max > 0 (got {n_snapshots}, {k_max})")
    k = snapshot_frequencies(n_snapshots, k_max, exponent)
    count = fom.aero.solve_count
    before = count["solves"] + count["adjoint_solves"]
    snaps = np.hstack([gust_snapshots(fom, k, kind, d) for d in gust_directions(direction)])
    real = np.hstack([snaps.real, snaps.imag])
    u, s, _ = la.svd(real, full_matrices=False)
    keep = s > s[0] * 1e-13                                # the zero Im of the k = 0 snapshot
    r = int(np.sum(keep)) if n_modes is None else min(n_modes, int(np.sum(keep)))
    return PODBasis(u[:, :r], s[keep], k, count["solves"] + count["adjoint_solves"] - before, kind,
                    direction_label(direction))
