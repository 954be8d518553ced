"""Balanced truncation of a ROM for the gusts it is driven by (docs/design.md §7.1a).

A second reduction after the projection. The ROM's rate-hold form ξ̇ = A ξ + B_ξ u,
y = C ξ + D_ξ u + D′ u̇ (:class:`gustrom.core.linear_model.RateHold`) in its modal coordinates
z = T⁻¹ξ (:func:`~gustrom.builder.reduction.modal_blocks.block_diagonal`) splits into the modes kept
as they are — those decaying no faster than ``keep_decay`` (the flight-dynamics modes and the
rigid-body integrators of a free-flying ROM) — and the fast rest (Λ_f, B_f, C_f). The fast rest is
the sum of its responses to four input groups: ``gust.w``, ``gust.v``, the symmetric motion inputs
(ΔV₁, ΔV₃, ω₂) and the antisymmetric ones (ΔV₂, ω₁, ω₃); each group's system (Λ_f, B_g, C_f) is
truncated on its own and the truncated model is their parallel connection beside the kept modes, so a
vertical gust never drives the states of a lateral one. The initial displacements of a free-flying
ROM (``extras['initial_map']``) go with the gust group of their symmetry (x, z, θ with ``gust.w``).

Each group is balanced by the square-root method (Laub et al. 1987) with Gramians weighted for how
the ROM is driven:

    P = (1/π) ∫₀^ω_max Re[X(ω) X(ω)ᴴ] dω,   X(ω) = (iω − Λ_f)⁻¹ (B_g E(ω), s x₀),
    Q solves Λ_fᵀ Q + Q Λ_f + C_fᵀ Wᵀ W C_f = 0,

where E(ω) is a frozen gust at the stations — station i sees it τᵢ = (x_max − xᵢ)/U later,
E = e^{−iωτ} — or, for a motion group, its unit columns scaled by ``motion_scale``; x₀ the group's
initial displacements scaled by ``initial_scale``; ω_max the band of the gusts (``motion_omega_max``
of the motion; Gauss–Legendre quadrature). W scales every output to unit norm under the group's P (outputs below 10⁻⁶ of their largest
norm over the groups, or of the largest of their unit in the group, are round-off and weigh 0), so
that every load counts alike — a fin load in a vertical gust as much as in a lateral one.
With Rᵀ L = U Σ Vᵀ (P = L Lᵀ, Q = R Rᵀ) the group's balanced states are ẑ_g = W_gᵀ z_f with
V_g = L V Σ^{−½}, W_g = R U Σ^{−½} (σ above 10⁻¹⁰ σ₁; the rest are round-off and dropped). It keeps
the k leading ones, the fewest for which 2 Σ_{j>k} σ_j ≤ ``tolerance`` σ₁, and residualises the
others (singular perturbation, Liu & Anderson 1989: ẑ₂ at its quasi-steady value), so that its
steady response is exact — the slow motion after a disturbance lives on it. With
(a, b, c) = (W_gᵀ Λ_f V_g, W_gᵀ B_f,g, C_f V_g):

    â = a₁₁ − a₁₂ a₂₂⁻¹ a₂₁,  b̂ = b₁ − a₁₂ a₂₂⁻¹ b₂,  ĉ = c₁ − c₂ a₂₂⁻¹ a₂₁,  d̂ = −c₂ a₂₂⁻¹ b₂,

its initial state the first k rows of W_gᵀ (x₀ − B′u₀)_f. The truncated LinearModel is written with
B̂′ (those rows of W_gᵀ T⁻¹B′ for each group) so that its rate hold is the parallel connection's:
B̂ = B̂_ξ − Â B̂′ and D̂ = D_ξ + Σ d̂ − Ĉ B̂′. The weighting makes it accurate for frozen gusts (what
the GustGenerator makes: '1-cos' gusts and turbulence at the airspeed) and motion within the band,
not for arbitrary station inputs.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sl

from gustrom.core.errors import InputError
from gustrom.core.linear_model import LinearModel, RateHold

from .modal_blocks import block_diagonal

#: Symmetric motion inputs (ΔV₁, ΔV₃, ω₂) and rigid-body displacements (x, z, θ), by index.
SYMMETRIC_MOTION = (0, 2, 4)
ANTISYMMETRIC_MOTION = (1, 3, 5)
#: Outputs below this fraction of the largest of their unit are round-off and weigh 0.
OUTPUT_ROUND_OFF = 1e-6
#: Balanced states with σ below this fraction of σ₁ are dropped, not residualised (their response is round-off).
BALANCED_FLOOR = 1e-10
#: Gauss–Legendre nodes of the frequency integral of P.
QUADRATURE_NODES = 800


class BalancingError(InputError):
    """A balanced truncation that cannot be made as asked (the message says why)."""


@dataclass(frozen=True)
class Group:
    """One input group: its name, input indices, and the initial displacements χ that go with it."""

    name: str
    inputs: list[int]
    displacements: tuple[int, ...]


@dataclass(frozen=True)
class Balancing:
    """The truncated model, the modes it kept as they are, the states of each group and its σ."""

    model: LinearModel
    kept: int
    orders: dict[str, int]
    singular_values: dict[str, np.ndarray]

    @property
    def order(self) -> int:
        return self.model.order


def input_groups(model: LinearModel) -> list[Group]:
    """The input groups of the model that it has (module docstring)."""
    names = model.input_names
    unknown = [n for n in names if not n.startswith(("gust.w[", "gust.v[", "motion."))]
    if unknown:
        raise BalancingError(f"input '{unknown[0]}' belongs to no input group: expected gust.w, gust.v or motion")
    motion = [i for i, n in enumerate(names) if n.startswith("motion.")]
    groups = [Group("gust.w", [i for i, n in enumerate(names) if n.startswith("gust.w[")], SYMMETRIC_MOTION),
              Group("gust.v", [i for i, n in enumerate(names) if n.startswith("gust.v[")], ANTISYMMETRIC_MOTION),
              Group("symmetric motion", [motion[j] for j in SYMMETRIC_MOTION if j < len(motion)], ()),
              Group("antisymmetric motion", [motion[j] for j in ANTISYMMETRIC_MOTION if j < len(motion)], ())]
    return [g for g in groups if g.inputs]


def excitation(model: LinearModel, group: Group, omega: np.ndarray, speed: float, motion_scale: np.ndarray,
               motion_omega_max: float) -> np.ndarray:
    """E(ω) of a group, (n_ω, n_g, n_e): the frozen gust at its stations, or its scaled motion columns up to
    motion_omega_max (0 above)."""
    if group.name.startswith("gust"):
        x = model.extras["station_x"]
        return np.exp(-1j * np.outer(omega, (np.max(x) - x) / speed))[:, :, None]
    scale = np.diag(np.array([motion_scale[i % 6] for i in group.inputs], complex))
    return (omega <= motion_omega_max)[:, None, None] * scale[None]


def frequency_gramian(modes: tuple[np.ndarray, np.ndarray], b: np.ndarray, e: np.ndarray, x0: np.ndarray,
                      omega: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """P = (1/π) ∫ Re[X Xᴴ] dω, X = (iω − Λ)⁻¹ (B E(ω), x₀), by the quadrature (omega, weights); ``modes`` is
    ``np.linalg.eig(Λ)``, computed once for every group."""
    ev, vec = modes
    vb, vx = np.linalg.solve(vec, b), np.linalg.solve(vec, x0)
    parts = [np.hstack([vb @ ew, vx]) * np.sqrt(wt / np.pi) / (1j * w - ev)[:, None]
             for w, wt, ew in zip(omega, weights, e)]
    x = vec @ np.hstack(parts)
    p = (x @ x.conj().T).real
    return (p + p.T) / 2


def output_norms(c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The norm of each output under P: sqrt(c_i P c_iᵀ)."""
    return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", c, p, c), 0.0))


def output_weights(norm: np.ndarray, largest: np.ndarray, units: list[str]) -> np.ndarray:
    """1 / norm for the outputs a group drives; 0 for round-off ones: below OUTPUT_ROUND_OFF of the output's
    largest norm over the groups or of the largest norm of its unit in this group (module docstring)."""
    w = np.zeros_like(norm)
    for unit in set(units):
        idx = np.array([i for i, u in enumerate(units) if u == unit])
        big = (norm[idx] > OUTPUT_ROUND_OFF * np.max(norm[idx])) & (norm[idx] > OUTPUT_ROUND_OFF * largest[idx])
        w[idx[big]] = 1.0 / norm[idx[big]]
    return w


def psd_root(a: np.ndarray) -> np.ndarray:
    """L with L Lᵀ = a for a symmetric positive semidefinite a (negative round-off eigenvalues dropped)."""
    val, vec = np.linalg.eigh((a + a.T) / 2)
    return vec * np.sqrt(np.clip(val, 0.0, None))


def square_root_pair(p: np.ndarray, q: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(V, W, σ, k): the balanced states of (P, Q) with σ above BALANCED_FLOOR σ₁, and how many of them the tail
    rule keeps (module docstring)."""
    lp, lq = psd_root(p), psd_root(q)
    u, s, vt = np.linalg.svd(lq.T @ lp)
    if s.size == 0 or s[0] <= 0.0:
        return np.zeros((p.shape[0], 0)), np.zeros((p.shape[0], 0)), s, 0
    n = int(np.sum(s > BALANCED_FLOOR * s[0]))
    tail = 2.0 * np.cumsum(s[::-1])[::-1]
    scale = s[:n] ** -0.5
    return lp @ vt[:n].T * scale, lq @ u[:, :n] * scale, s, int(np.sum(tail > tolerance * s[0]))


def kept_modes(lam: np.ndarray, sizes: tuple[int, ...], keep_decay: float) -> np.ndarray:
    """Mask of the modal states whose block decays no faster than keep_decay (−max Re λ ≤ keep_decay)."""
    ends = np.cumsum(sizes)
    decay = [-np.max(np.linalg.eigvals(lam[e - k:e, e - k:e]).real) for k, e in zip(sizes, ends)]
    return np.repeat(np.array(decay) <= keep_decay, sizes)


def balanced_truncation(model: LinearModel, speed: float, omega_max: float, tolerance: float,
                        keep_decay: float = 0.0, motion_scale: np.ndarray | None = None,
                        initial_scale: float = 0.0, motion_omega_max: float | None = None) -> Balancing:
    """The ROM truncated for frozen gusts at ``speed`` (m/s) up to ``omega_max`` (rad/s) (module docstring).

    ``keep_decay`` (1/s): modes with −Re λ at most this are kept as they are; ``motion_scale``: weights of the
    six motion inputs (ΔV in m/s, ω in rad/s: a length turns a rate into a speed) and ``motion_omega_max`` their
    band (default ``omega_max``); ``initial_scale``: weight of the rigid-body displacements of
    ``extras['initial_map']`` (0: not weighted).
    """
    if not (tolerance > 0.0 and np.isfinite(tolerance)):
        raise BalancingError(f"the balanced-truncation tolerance must be a positive number, got {tolerance!r}")
    if not (speed > 0.0 and omega_max > 0.0 and keep_decay >= 0.0):
        raise BalancingError(f"balanced truncation needs speed > 0, omega_max > 0 and keep_decay >= 0, got "
                             f"{speed!r}, {omega_max!r}, {keep_decay!r}")
    hold = RateHold(model)
    t, lam, sizes = block_diagonal(model.A)
    t_inv = np.linalg.inv(t)
    bz, sz, cz = t_inv @ hold.B_xi, t_inv @ model.B_rate, model.C @ t
    initial = model.extras.get("initial_map")
    xz = t_inv @ initial if initial is not None else np.zeros((model.order, 6))
    kept = kept_modes(lam, sizes, keep_decay)
    fast = ~kept
    if not fast.any():
        raise BalancingError(f"every mode of the ROM decays no faster than keep_decay = {keep_decay:g} 1/s: "
                             "nothing to truncate")
    lam_f, b_f, c_f = lam[np.ix_(fast, fast)], bz[fast], cz[:, fast]
    nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    omega, weights = (nodes + 1.0) * omega_max / 2.0, weights * omega_max / 2.0
    ms = np.ones(6) if motion_scale is None else np.asarray(motion_scale, float)
    groups = input_groups(model)
    band = omega_max if motion_omega_max is None else motion_omega_max
    modes = np.linalg.eig(lam_f)
    gramians = [frequency_gramian(modes, b_f[:, g.inputs], excitation(model, g, omega, speed, ms, band),
                                  initial_scale * xz[np.ix_(fast, list(g.displacements))], omega, weights)
                for g in groups]
    norms = [output_norms(c_f, p) for p in gramians]
    largest = np.max(norms, axis=0)
    parts = [Part(lam[np.ix_(kept, kept)], bz[kept], sz[kept], cz[:, kept], xz[kept], np.zeros_like(hold.D_xi))]
    orders, sigmas = {}, {}
    for g, p, norm in zip(groups, gramians, norms):
        cw = c_f * output_weights(norm, largest, [s.unit for s in model.outputs])[:, None]
        q = sl.solve_continuous_lyapunov(lam_f.T, -cw.T @ cw)
        vg, wg, sigmas[g.name], k = square_root_pair(p, q, tolerance)
        orders[g.name] = k
        parts.append(group_part(g, lam_f, bz[fast], sz[fast], c_f, xz[fast], vg, wg, k, tolerance))
    return Balancing(assemble(model, hold, parts, int(kept.sum()), orders), int(kept.sum()), orders, sigmas)


@dataclass(frozen=True)
class Part:
    """A block of the parallel connection: ż = a z + b_xi u, S = its B′ rows, y part c z + d u, initial map x0."""

    a: np.ndarray
    b_xi: np.ndarray
    s: np.ndarray
    c: np.ndarray
    x0: np.ndarray
    d: np.ndarray


def group_part(g: Group, lam_f: np.ndarray, b_f: np.ndarray, s_f: np.ndarray, c_f: np.ndarray, x_f: np.ndarray,
               vg: np.ndarray, wg: np.ndarray, k: int, tolerance: float) -> Part:
    """The group's block: its k leading balanced states, the others residualised; only its inputs and its
    displacements drive it (module docstring)."""
    a = wg.T @ lam_f @ vg
    b, c = wg.T @ b_f[:, g.inputs], c_f @ vg
    a12_a22 = np.linalg.solve(a[k:, k:].T, a[:k, k:].T).T          # A₁₂ A₂₂⁻¹
    c2_a22 = np.linalg.solve(a[k:, k:].T, c[:, k:].T).T            # C₂ A₂₂⁻¹
    a_r = a[:k, :k] - a12_a22 @ a[k:, :k]
    decay = np.max(np.linalg.eigvals(a_r).real, initial=-np.inf)
    if decay >= 0.0:
        raise BalancingError(f"the balanced truncation of the {g.name} group at tolerance {tolerance:g} has a mode "
                             f"with Re λ = {decay:.3g} >= 0: choose a smaller tolerance")
    b_xi, s, x0, d = np.zeros((k, b_f.shape[1])), np.zeros((k, s_f.shape[1])), np.zeros((k, 6)), \
        np.zeros((c.shape[0], b_f.shape[1]))
    b_xi[:, g.inputs] = b[:k] - a12_a22 @ b[k:]
    d[:, g.inputs] = -c2_a22 @ b[k:]
    s[:, g.inputs] = wg[:, :k].T @ s_f[:, g.inputs]
    x0[:, list(g.displacements)] = wg[:, :k].T @ x_f[:, list(g.displacements)]
    return Part(a_r, b_xi, s, c[:, :k] - c2_a22 @ a[k:, :k], x0, d)


def assemble(model: LinearModel, hold: RateHold, parts: list[Part], kept: int, orders: dict[str, int]) -> LinearModel:
    """The parallel connection of the parts as a LinearModel with the model's signals (module docstring)."""
    a = sl.block_diag(*(p.a for p in parts))
    b_rate = np.vstack([p.s for p in parts])
    c = np.hstack([p.c for p in parts])
    extras = dict(model.extras)
    if "initial_map" in extras:
        extras["initial_map"] = np.vstack([p.x0 for p in parts])
    states = [f"kept {j + 1}" for j in range(kept)]
    for name, k in orders.items():
        states += [f"balanced {name} {j + 1}" for j in range(k)]
    info = {**model.info, "balanced_from_order": str(model.order)}
    d_xi = hold.D_xi + sum(p.d for p in parts)
    return replace(model, A=a, B=np.vstack([p.b_xi for p in parts]) - a @ b_rate, B_rate=b_rate, C=c,
                   D=d_xi - c @ b_rate, states=tuple(states), extras=extras, info=info)
