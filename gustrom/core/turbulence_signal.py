"""A von Kármán random gust in the time domain: a seeded spectral representation, evaluable at any time.

The gust at the reference point (gust station 1) is a sum of N cosines (Shinozuka's spectral
representation with stratified random frequencies)::

    u(τ) = Σ_k a_k cos(ω_k τ + φ_k),   a_k = sqrt(2 Φ(ω_k) Δω_k),   u̇(τ) = −Σ_k a_k ω_k sin(ω_k τ + φ_k)

with Φ the exact one-sided von Kármán PSD (:func:`~gustrom.core.turbulence.von_karman_psd`) and
the band 0 … ω_max cut into N bins [e_{k−1}, e_k] of width Δω_k: e_0 = 0, e_1 = ω_min, then N − 1
bins log-spaced up to e_N = ω_max. ω_k is uniform in its bin, φ_k uniform in [0, 2π). For ω_k
uniform in the bin, E[a_k²/2 δ(ω − ω_k)] = Φ(ω) on the bin, so the ensemble-mean PSD of u is the
exact Φ on 0 … ω_max and 0 above: the only spectral error of the representation is the variance
above ω_max (:func:`tail_fraction`); a single record's variance Σ a_k²/2 scatters about
σ² (1 − tail) by the stratified-sampling error (0.1–0.3 % for 256 components).

Random numbers: splitmix64 (Steele, Lea & Flood 2014) from the 32-bit ``seed`` as an unsigned
integer, doubles (z >> 11) 2⁻⁵³ in [0, 1); per component first the frequency's, then the phase's.
The C core (fmus/native/gustrom_turbulence.c) repeats this operation for operation.

Frozen turbulence with an onset: the field's front reaches station i at t_i = t_start + (x_1 − x_i)/U
and the station sees w_i(t) = r(τ_i) u(τ_i), τ_i = t − t_i, with the raised-cosine fade-in
r(τ) = ½ (1 − cos(π τ / T_f)) for 0 ≤ τ < T_f, 1 after and 0 before (T_f = ``fade``): every
station sees station 1's signal delayed by d_i = (x_1 − x_i)/U. The FMUs evaluate all stations with
one cosine and sine per component and step and the tabulated cos ω_k d_i, sin ω_k d_i
(:func:`field_signals`; :func:`station_signal` is the direct sum).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .turbulence import TURBULENCE_SCALE, von_karman_psd

__all__ = ["MAX_COMPONENTS", "splitmix64_doubles", "bin_edges", "TurbulenceComponents", "components",
           "fade_in", "station_signal", "FrozenField", "frozen_field", "field_signals", "tail_fraction"]

MAX_COMPONENTS = 4096          #: the largest number of cosines (gustrom_turbulence.c has room for these)
_MASK = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15


def splitmix64_doubles(seed: int, n: int) -> list[float]:
    """The first ``n`` doubles in [0, 1) of splitmix64 seeded with ``seed`` taken as a uint32 (module docstring)."""
    state, out = seed & 0xFFFFFFFF, []
    for _ in range(n):
        state = (state + _GOLDEN) & _MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        z ^= z >> 31
        out.append((z >> 11) * 2.0**-53)
    return out


def bin_edges(omega_min: float, omega_max: float, n: int) -> list[float]:
    """e_0 = 0, e_1 = ω_min, then log-spaced to e_n = ω_max (rad/s): the n frequency bins."""
    ratio = omega_max / omega_min
    inner = [omega_min * math.pow(ratio, (j - 1) / (n - 1)) for j in range(1, n)]
    return [0.0, *inner, omega_max]


@dataclass(frozen=True)
class TurbulenceComponents:
    """The cosines of one realisation: u(τ) = Σ a cos(ω τ + φ)."""

    omega: np.ndarray          # (N,) rad/s
    amplitude: np.ndarray      # (N,) m/s
    phase: np.ndarray          # (N,) rad

    @property
    def variance(self) -> float:
        """The realisation's variance Σ a_k² / 2, (m/s)² (its time average over a long record)."""
        return float(np.sum(self.amplitude**2) / 2.0)


def components(seed: int, sigma: float, speed: float, omega_min: float, omega_max: float, n: int,
               scale: float = TURBULENCE_SCALE) -> TurbulenceComponents:
    """The n cosines of the realisation ``seed`` of von Kármán turbulence of RMS ``sigma`` (module docstring).

    ``speed`` the true airspeed (m/s), ``scale`` L (m), the band 0 … ``omega_max`` rad/s with the
    log bins from ``omega_min``. ValueError for n outside 2 … :data:`MAX_COMPONENTS` or a band that
    is not 0 < ω_min < ω_max.
    """
    if not 2 <= n <= MAX_COMPONENTS:
        raise ValueError(f"the number of components must be in 2..{MAX_COMPONENTS}, got {n}")
    if not (0.0 < omega_min < omega_max and math.isfinite(omega_max)):
        raise ValueError(f"the band needs 0 < omega_min < omega_max, got {omega_min!r}, {omega_max!r} rad/s")
    edges = bin_edges(omega_min, omega_max, n)
    u = splitmix64_doubles(seed, 2 * n)
    omega = np.array([edges[k] + u[2 * k] * (edges[k + 1] - edges[k]) for k in range(n)])
    width = np.diff(np.array(edges))
    phase = 2.0 * math.pi * np.array(u[1::2])
    amplitude = np.sqrt(2.0 * von_karman_psd(omega, speed, sigma, scale) * width)
    return TurbulenceComponents(omega, amplitude, phase)


def fade_in(tau: np.ndarray, fade: float) -> tuple[np.ndarray, np.ndarray]:
    """(r, dr/dτ) of the raised-cosine onset over ``fade`` seconds (module docstring); a step for fade = 0."""
    tau = np.asarray(tau, float)
    if fade == 0.0:
        return (tau >= 0.0).astype(float), np.zeros_like(tau)
    ramp = (tau >= 0.0) & (tau < fade)
    arg = math.pi * tau / fade
    r = np.where(tau >= fade, 1.0, np.where(ramp, 0.5 * (1.0 - np.cos(arg)), 0.0))
    dr = np.where(ramp, 0.5 * math.pi / fade * np.sin(arg), 0.0)
    return r, dr


def station_signal(c: TurbulenceComponents, tau: np.ndarray, fade: float) -> tuple[np.ndarray, np.ndarray]:
    """(w, ẇ) at the times ``tau`` (s) since the front reached the station: r u and r u̇ + ṙ u."""
    tau = np.asarray(tau, float)
    arg = np.multiply.outer(tau, c.omega) + c.phase
    u = np.cos(arg) @ c.amplitude
    du = -(np.sin(arg) @ (c.amplitude * c.omega))
    r, dr = fade_in(tau, fade)
    return r * u, r * du + dr * u


@dataclass(frozen=True)
class FrozenField:
    """The cosines at n stations that see station 1's signal ``delay`` (n,) seconds later, with the
    factors cos ω_k d_i, sin ω_k d_i of the angle-difference formulas tabulated (n, N)."""

    c: TurbulenceComponents
    delay: np.ndarray
    cos_delay: np.ndarray
    sin_delay: np.ndarray


def frozen_field(c: TurbulenceComponents, delay: np.ndarray) -> FrozenField:
    """The :class:`FrozenField` of ``c`` at stations delayed by ``delay`` (s, station 1 first with 0)."""
    delay = np.asarray(delay, float)
    arg = np.multiply.outer(delay, c.omega)
    return FrozenField(c, delay, np.cos(arg), np.sin(arg))


def field_signals(f: FrozenField, tau: float, fade: float) -> tuple[np.ndarray, np.ndarray]:
    """(w, ẇ) (n,) at every station, ``tau`` seconds after the front reached station 1: :func:`station_signal`
    at τ_i = τ − d_i, with one cosine and sine per component, cos(θ − ω d) = cos θ cos ω d + sin θ sin ω d
    and sin(θ − ω d) = sin θ cos ω d − cos θ sin ω d (θ = ω τ + φ)."""
    c = f.c
    theta = c.omega * tau + c.phase
    ct, st = np.cos(theta), np.sin(theta)
    u = (f.cos_delay * ct + f.sin_delay * st) @ c.amplitude
    du = -((st * f.cos_delay - ct * f.sin_delay) @ (c.amplitude * c.omega))
    r, dr = fade_in(tau - f.delay, fade)
    return r * u, r * du + dr * u


def tail_fraction(speed: float, omega_max: float, scale: float = TURBULENCE_SCALE) -> float:
    """∫_{ω_max}^∞ Φ dω / σ²: the share of the variance the band 0 … ω_max leaves out."""
    from scipy import integrate      # not at import: the FMUs carry gustrom.core and need numpy only
    inside, _ = integrate.quad(lambda w: von_karman_psd(w, speed, 1.0, scale), 0.0, omega_max, limit=400)
    return 1.0 - inside
