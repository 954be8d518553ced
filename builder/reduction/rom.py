"""The reduced-order model: projection on the combined basis (paper Eq. 10–14, 23).

Bases (Eq. 23): Φ = (Φ_EMD, Φ_POD), Ψ = (Ψ_EMD, Φ_POD), the POD modes padded with zeros in the
rigid-body rows. The complex conjugate pairs of Φ_EMD are replaced by their real and imaginary
parts (and likewise in Ψ), which spans the same space over ℂ, so the real Petrov–Galerkin
model below is Eq. (13) in real coordinates (docs/design.md §6.3):

    Ê ż = Â z + B̂ g + B̂′ ġ,   Ê = WᵀV, Â = WᵀAV, B̂ = WᵀB N, B̂′ = WᵀB′N,   w ≈ V z,

with g the gust velocities at the gust stations (:mod:`gustrom.builder.reduction.gust_stations`, N interpolates
them to the collocation points). Outputs are the FOM's (:meth:`FullOrderModel.outputs`, the
signals :attr:`FullOrderModel.signals`, monitoring-station loads included), which are linear in
(w, ẇ, u, u̇), evaluated once on the basis: y = C z + C′ ż + D g + D′ ġ.

Variants: ``combined`` (Eq. 23), ``emd`` (flight-dynamics eigenmodes only, the paper's first
ROM) and ``pod`` (POD modes only: the rigid-body rows are absent from the basis, so the
aircraft is fixed, the paper's Fig. 8).

The model is a :class:`gustrom.core.linear_model.LinearModel` (its time stepping and Eq. 14);
:func:`fourier_superposition` is the paper's route to non-harmonic inputs through Eq. 14.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from gustrom.builder.fom.coupled import FullOrderModel
from gustrom.builder.fom.time_domain import stack_outputs
from gustrom.core.linear_model import LinearModel
from gustrom.core.signals import direction_label, gust_directions, gust_inputs
from gustrom.core.trace import Trace

from .gust_stations import DEFAULT_SPACING, gust_stations
from .identification import Identification
from .pod import PODBasis

VARIANTS = ("combined", "emd", "pod")


def emd_real_basis(idn: Identification) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Real right/left EMD bases (n × 12): conjugate pairs → (Re, Im); real modes and the origin block as is."""
    v, w, labels = [], [], []
    for m in idn.modes:
        lam = m.eigenvalue
        if lam.imag < 0:
            continue
        if lam.imag > 0:
            v += [m.phi.real, m.phi.imag]
            w += [m.psi.real, m.psi.imag]
            labels += [f"{m.mode.name} (Re)", f"{m.mode.name} (Im)"]
        else:
            v.append(m.phi.real)
            w.append(m.psi.real)
            labels.append(m.mode.name)
    return np.column_stack(v), np.column_stack(w), labels


@dataclass(frozen=True)
class ReducedModel:
    """The projected ROM: its bases V, W (n × r) and its real state-space model (Eq. 13).

    ``model`` takes the gust velocities at the gust stations and their rates, and outputs the
    FOM's signals (the trace signals and the monitoring-station loads); its extras hold ``station_x`` (stability-axis x of the stations, forward
    positive) and ``initial_map`` (the r × 6 ROM states of unit rigid-body displacements χ).
    """

    variant: str
    V: np.ndarray
    W: np.ndarray
    model: LinearModel

    @property
    def order(self) -> int:
        return self.model.order

    @property
    def station_x(self) -> np.ndarray:
        return self.model.extras["station_x"]

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the reduced matrix (the paper's Fig. 9)."""
        return self.model.eigenvalues()

    def simulate(self, g: np.ndarray, g_dot: np.ndarray, dt: float, z0: np.ndarray | None = None,
                 hold: str = "linear") -> Trace:
        """Output trace for station inputs sampled every ``dt`` (:meth:`LinearModel.simulate`)."""
        return self.model.simulate(g, g_dot, dt, z0, hold)

    def frequency_response(self, s: complex, g_hat: np.ndarray) -> np.ndarray:
        """Eq. (14): outputs for g = ĝ e^{st} (ġ = s ĝ); s = iω for harmonic input."""
        return self.model.frequency_response(s, g_hat)

    def initial_state(self, w0: np.ndarray) -> np.ndarray:
        """ROM state(s) for full-order initial state(s) w₀ (n,) or (n, k) (:func:`oblique_initial_state`)."""
        return oblique_initial_state(self.V, self.W, self.model.states, w0)


def oblique_initial_state(V: np.ndarray, W: np.ndarray, labels: tuple[str, ...], w0: np.ndarray) -> np.ndarray:
    """z₀ = (WᵀV)⁻¹Wᵀw₀ on the eigenmode block (modal coordinates of the bi-orthonormal EMD basis).

    The POD coordinates start at zero, since the POD modes describe the air's response to the gust
    and w₀ is a disturbance of the aircraft in still air.
    """
    emd = np.array([not label.startswith("POD") for label in labels])
    z = np.zeros((V.shape[1],) + np.shape(w0)[1:])
    if emd.any():
        v, w = V[:, emd], W[:, emd]
        z[emd] = np.linalg.solve(w.T @ v, w.T @ w0)
    return z


def project(fom: FullOrderModel, V: np.ndarray, W: np.ndarray, N: np.ndarray, station_x: np.ndarray,
            variant: str, labels: list[str], direction: str | Sequence[str] = "vertical") -> ReducedModel:
    """Petrov–Galerkin projection of the FOM on (V, W) with the gust stations' interpolation N.

    ``direction`` names the gust directions the ROM takes (:func:`gust_directions`): the inputs are
    the stations' velocities of each direction in turn (all ``gust.w[i]``, then all ``gust.v[i]``).
    """
    directions = gust_directions(direction)
    E = W.T @ V
    A_hat = np.linalg.solve(E, W.T @ fom.apply(V))
    zeros = np.zeros_like(N)
    B = np.linalg.solve(E, W.T @ np.hstack([fom.gust_input(d, N, zeros) for d in directions]))
    B_rate = np.linalg.solve(E, W.T @ np.hstack([fom.gust_input(d, zeros, N) for d in directions]))
    n = fom.n
    z0 = np.zeros((n, V.shape[1]))
    zn = np.zeros((n, N.shape[1]))
    # y = Cz z + Cd ż + Du g + Dd ġ, with ż = A z + B g + B′ ġ
    cz = stack_outputs(fom.outputs(V, z0))
    cd = stack_outputs(fom.outputs(z0, V))
    du = np.hstack([stack_outputs(fom.outputs(zn, zn, d, N, zeros)) for d in directions])
    dd = np.hstack([stack_outputs(fom.outputs(zn, zn, d, zeros, N)) for d in directions])
    values, rates = gust_inputs(directions, N.shape[1])
    initial_map = oblique_initial_state(V, W, tuple(labels), fom.rigid_displacement_state(np.eye(6)))
    model = LinearModel(A_hat, B, B_rate, cz + cd @ A_hat, du + cd @ B, dd + cd @ B_rate, values, rates,
                        fom.signals, tuple(labels), extras={"station_x": station_x, "initial_map": initial_map},
                        info={"direction": direction_label(directions), "variant": variant})
    return ReducedModel(variant, V, W, model)


def build_rom(fom: FullOrderModel, variant: str, idn: Identification | None, pod_basis: PODBasis | None,
              N: np.ndarray, station_x: np.ndarray, direction: str | Sequence[str] = "vertical") -> ReducedModel:
    """ROM of the given variant (module docstring)."""
    if variant not in VARIANTS:
        raise ValueError(f"ROM variant must be one of {VARIANTS} (got '{variant}')")
    parts_v, parts_w, labels = [], [], []
    if variant in ("combined", "emd"):
        if idn is None:
            raise ValueError(f"ROM variant '{variant}' needs the identified eigenmodes")
        v, w, lab = emd_real_basis(idn)
        parts_v.append(v); parts_w.append(w); labels += lab
    if variant in ("combined", "pod"):
        if pod_basis is None:
            raise ValueError(f"ROM variant '{variant}' needs the POD basis")
        padded = np.vstack([pod_basis.modes, np.zeros((fom.n - fom.n_fluid, pod_basis.n_modes))])
        parts_v.append(padded); parts_w.append(padded)
        labels += [f"POD {i + 1}" for i in range(pod_basis.n_modes)]
    return project(fom, np.hstack(parts_v), np.hstack(parts_w), N, station_x, variant, labels, direction)


def reduce(fom: FullOrderModel, identification: Identification | None, pod_basis: PODBasis | None,
           variant: str = "combined", station_spacing: float = DEFAULT_SPACING,
           direction: str | Sequence[str] = "vertical") -> ReducedModel:
    """The ROM of ``variant`` with gust stations at most ``station_spacing`` (m) apart (docs/design.md §6)."""
    station_x, N = gust_stations(fom, station_spacing)
    return build_rom(fom, variant, identification, pod_basis, N, station_x, direction)


def fourier_superposition(model: LinearModel, g: np.ndarray, dt: float, pad: int = 8,
                          decay: float = 8.0) -> np.ndarray:
    """Outputs (n_t, n_y) from Eq. (14) by Fourier superposition of the sampled station inputs.

    The paper: "solutions for non-harmonic excitations are obtained by expanding the input in
    Fourier series and applying superposition". The ROM keeps the neutral rigid-body roots
    (λ = 0), whose response to a gust does not decay, so the series is taken with an exponential
    window: the input is multiplied by e^{−σt}, transformed (period T = pad · n_t · dt,
    σ = decay/T), the response evaluated at s = σ + iω_k, and e^{σt} restores it — a numerical
    Laplace inversion whose wrap-around error is of order e^{−decay}. The input must start at
    zero (a gust arriving), so that ġ ↔ s ĝ.
    """
    n_t = g.shape[0]
    m = int(2 ** np.ceil(np.log2(pad * n_t)))
    t = dt * np.arange(m)
    sigma = decay / (m * dt)
    gw = np.zeros((m, g.shape[1]))
    gw[:n_t] = g * np.exp(-sigma * t[:n_t])[:, None]
    G = np.fft.rfft(gw, axis=0) * dt
    s = sigma + 2j * np.pi * np.fft.rfftfreq(m, dt)
    lam, X = la.eig(model.A)
    xinv = np.linalg.inv(X)
    bs = xinv @ model.B                      # modal input matrices
    br = xinv @ model.B_rate
    cx = model.C @ X
    # y(s) = C X diag(1/(s−λ)) X⁻¹ (B + s B′) g(s) + (D + s D′) g(s)
    gb = G @ bs.T + s[:, None] * (G @ br.T)          # (n_s, r)
    modal = gb / (s[:, None] - lam[None, :])
    Y = modal @ cx.T + G @ model.D.T + s[:, None] * (G @ model.D_rate.T)
    y = np.fft.irfft(Y / dt, n=m, axis=0)[:n_t]
    return y * np.exp(sigma * t[:n_t])[:, None]
