"""Aerodynamic ROM for the split system GustROM ⇄ FlightDynamics6DOF (docs/design.md §7).

The fluid equations of the FOM (:mod:`gustrom.builder.fom.aerodynamics`) projected, Galerkin
(W_f = V_f), on V_f = an orthonormal basis of

* the fluid parts of the combined basis: the EMD right eigenvectors and the gust POD modes;
* the POD modes of the fluid's response to harmonic *motion*: the snapshots
  (iω I − A_ff)⁻¹ B_a e_j for the six motion inputs at :data:`MOTION_SNAPSHOTS` frequencies
  k ∈ [0, 2] (the gust POD's spacing and count), kept above :data:`MOTION_POD_TOLERANCE` of the
  largest singular value. Here the motion is an *input* of the ROM, not the coupled response
  the combined basis holds (README: what these modes buy on the coarse and default aircraft).

The fluid parts of the left eigenvectors are no test basis for the fluid equations alone (that
Petrov–Galerkin model is unstable), hence Galerkin.

    ż = A z + B_a a + B g,      y = P (C_f z + D_a a + D_g g + D_ġ ġ) = C z + D_a a + D g + D′ ġ,

with a = (ΔV, ω) the motion inputs (relative-wind perturbation at the CG and body rates, body
axes — the 6-DOF block's ``motion.dV`` and ``motion.omega``), g the gust at the stations, f the
body-axis aerodynamic force and moment perturbations about the CG, and y = P f the outputs
:data:`gustrom.core.signals.AERO_ROM_SIGNALS`: f itself, ΔC_L and ΔC_m
(:meth:`FullOrderModel.coefficient_rows`) and the generalised forces Tᵀ R₆ f of the
mass-normalised rigid-body modes (without the turning of the trim loads, which depends on the
attitude and belongs to the 6-DOF block), then the aerodynamic part of the monitoring-station
loads (the stations' rows of f, :data:`~gustrom.builder.fom.aerodynamics.STATION_ROWS`). Those
lack the stations' apparent-mass term and the inertial loads of the outboard masses, which
depend on the 6-DOF block's accelerations and attitude: GustROM publishes them as
``aero.<station>.<component>`` and FlightDynamics6DOF adds those parts (docs/design.md §7.2).

Split convention (docs/design.md §7): this ROM carries every aerodynamic load perturbation
*except* the apparent-mass term D_ȧ ȧ; the 6-DOF block carries that term as its added mass
M_add = −D_ȧ S (ȧ = S ν̇), the body-fixed trimmed loads, gravity and the thrust.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as la

from gustrom.builder.fom.coupled import FullOrderModel
from gustrom.core.frames import added_mass
from gustrom.core.frequency import angular_frequency
from gustrom.core.linear_model import LinearModel
from gustrom.core.signals import AERO_ROM_SIGNALS, MOTION_INPUTS, MOTION_RATES, direction_label, gust_directions, \
    gust_inputs, station_signals

from .balanced import Balancing, balanced_truncation
from .identification import Identification
from .pod import N_SNAPSHOTS, PODBasis, snapshot_frequencies
from .rom import emd_real_basis

MOTION_SNAPSHOTS = N_SNAPSHOTS   #: frequencies of the motion-response snapshots (40)
MOTION_POD_TOLERANCE = 1e-4      #: relative singular-value cut of the motion POD
#: The balanced truncation's band over the ROM's (2 U k_max / c): the '1-cos' gusts down to H = 9 m reach past it.
BALANCING_BAND = 3.0


def build_aero_rom(fom: FullOrderModel, idn: Identification, pod_basis: PODBasis, N: np.ndarray,
                   station_x: np.ndarray, direction: str | Sequence[str] = "vertical") -> LinearModel:
    """The fluid model projected on the fluid parts of the combined basis (module docstring).

    Inputs: the motion a (``motion.dV``, ``motion.omega``) and the gust g at the stations in each
    direction of ``direction`` (all ``gust.w[i]``, then all ``gust.v[i]``), with their rates; extras ``station_x`` and ``added_mass`` (M_add for the 6-DOF block).
    """
    v_emd, _, _ = emd_real_basis(idn)
    nf = fom.n_fluid
    V, _ = la.qr(np.hstack([v_emd[:nf], pod_basis.modes, motion_modes(fom)]), mode="economic")
    aero = fom.aero
    rows = aero.load_rows
    P = la.block_diag(output_map(fom), np.eye(rows.C_w.shape[0] - 6))    # the stations' rows as they are
    directions = gust_directions(direction)
    B = np.hstack([V.T @ aero.B_a, *(V.T @ aero.gust_input(d, N) for d in directions)])
    D = np.hstack([P @ rows.D_a, *(P @ (rows.D_g[d] @ N) for d in directions)])
    D_rate = np.hstack([np.zeros((P.shape[0], 6)), *(P @ (rows.D_gdot[d] @ N) for d in directions)])
    values, rates = gust_inputs(directions, N.shape[1])
    outputs = AERO_ROM_SIGNALS + station_signals([(st.name, st.axes) for st in fom.stations], aerodynamic_only=True)
    return LinearModel(V.T @ aero.apply_ff(V), B, np.zeros_like(B), P @ (rows.C_w @ V), D, D_rate,
                       MOTION_INPUTS + values, MOTION_RATES + rates, outputs,
                       extras={"station_x": station_x, "added_mass": added_mass(aero.D_adot)},
                       info={"direction": direction_label(directions)})


def motion_modes(fom: FullOrderModel, n_snapshots: int = MOTION_SNAPSHOTS,
                 tolerance: float = MOTION_POD_TOLERANCE) -> np.ndarray:
    """POD modes (n_f, m) of the fluid response to harmonic motion inputs (module docstring)."""
    k = snapshot_frequencies(n_snapshots)
    omegas = angular_frequency(k, fom.speed, fom.aircraft.reference.c_ref)
    cols = []
    for w in omegas:
        solver = fom.shifted_fluid(1j * w)
        cols += [solver.solve(fom.aero.B_a[:, j]) for j in range(fom.aero.B_a.shape[1])]
    snaps = np.column_stack(cols)
    u, s, _ = la.svd(np.hstack([snaps.real, snaps.imag]), full_matrices=False)
    return u[:, s > s[0] * tolerance]


def output_map(fom: FullOrderModel) -> np.ndarray:
    """(14, 6) map P of the body loads f to the outputs :data:`gustrom.core.signals.AERO_ROM_SIGNALS` (module docstring)."""
    return np.vstack([np.eye(6), fom.coefficient_rows(), fom.rigid.T.T @ fom.R6])


def balance_aero_rom(model: LinearModel, speed: float, c_ref: float, b_ref: float, k_max: float,
                     tolerance: float) -> Balancing:
    """GustROM's balanced truncation (:mod:`.balanced`): frozen gusts at ``speed`` up to :data:`BALANCING_BAND`
    times the ROM's band 2 U k_max / c, motion up to the band with the body rates weighted by the half span (the
    speed they give the wing tips)."""
    band = float(angular_frequency(k_max, speed, c_ref))
    return balanced_truncation(model, speed, BALANCING_BAND * band, tolerance,
                               motion_scale=np.r_[np.ones(3), np.full(3, b_ref / 2)],
                               motion_omega_max=band)
