"""The von Kármán random gust in the time domain (gustrom/core/turbulence_signal.py): the PRNG against the
splitmix64 reference outputs, the ensemble spectrum exact per bin, a long record's Welch PSD against the target
over octave bands and its variance against σ², the analytic rate, the fade-in and the frozen-turbulence delay."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, signal

from gustrom.core import turbulence_signal as ts
from gustrom.core.turbulence import von_karman_psd

SPEED = 0.85 * 299.5


def band_variance(lo: float, hi: float, speed: float = SPEED, sigma: float = 1.0) -> float:
    """∫_lo^hi Φ dω by adaptive quadrature: the target."""
    return integrate.quad(lambda w: von_karman_psd(w, speed, sigma), lo, hi, limit=200)[0]


def test_splitmix64_gives_the_reference_outputs() -> None:
    """Vigna's splitmix64.c from state 0: 0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4, 0x06c45d188009454f; seeds are
    taken as uint32 (-1 is 2^32 - 1)."""
    reference = [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    assert ts.splitmix64_doubles(0, 3) == [(z >> 11) * 2.0**-53 for z in reference]
    assert ts.splitmix64_doubles(-1, 4) == ts.splitmix64_doubles(2**32 - 1, 4)
    assert ts.splitmix64_doubles(1, 4) != ts.splitmix64_doubles(2, 4)


def test_bins_cover_the_band_and_the_components_are_reproducible() -> None:
    edges = ts.bin_edges(0.01, 80.0, 100)
    assert edges[0] == 0.0 and edges[1] == 0.01 and edges[-1] == 80.0 and len(edges) == 101
    assert np.allclose(np.diff(np.log(edges[1:])), math.log(8000.0) / 99, rtol=1e-12)
    a, b = ts.components(5, 2.0, SPEED, 0.01, 80.0, 100), ts.components(5, 2.0, SPEED, 0.01, 80.0, 100)
    np.testing.assert_array_equal(a.omega, b.omega)
    np.testing.assert_array_equal(a.phase, b.phase)
    assert np.all((a.omega >= edges[:-1]) & (a.omega < edges[1:]))
    assert np.all((a.phase >= 0.0) & (a.phase < 2.0 * math.pi))
    assert not np.array_equal(a.phase, ts.components(6, 2.0, SPEED, 0.01, 80.0, 100).phase)
    for bad, text in (((5, 1.0, SPEED, 0.01, 80.0, 1), "2..4096"), ((5, 1.0, SPEED, 0.0, 80.0, 10), "omega_min"),
                      ((5, 1.0, SPEED, 1.0, 0.5, 10), "omega_min < omega_max")):
        with pytest.raises(ValueError, match=text):
            ts.components(*bad)


def test_the_ensemble_spectrum_is_the_exact_von_karman_psd_in_every_bin() -> None:
    """E[a_k²/2] = ∫_bin Φ dω (ω_k uniform in the bin): the mean over 400 seeds within 4 standard errors, for the
    first bin [0, ω_min], a bin at the corner and one in the ω^-5/3 range."""
    n, edges = 64, ts.bin_edges(0.01, 100.0, 64)
    power = np.array([ts.components(s, 1.0, SPEED, 0.01, 100.0, n).amplitude ** 2 / 2.0 for s in range(400)])
    for k in (0, 30, 60):
        exact = band_variance(edges[k], edges[k + 1])
        se = power[:, k].std() / math.sqrt(power.shape[0])
        assert abs(power[:, k].mean() - exact) < 4.0 * se + 1e-12 * exact, (k, power[:, k].mean(), exact, se)
        assert se < 0.02 * exact                                       # the check has teeth


def test_a_long_record_has_the_von_karman_psd_and_variance() -> None:
    """8192 s at 20 Hz, 256 cosines to ω_max = 50 rad/s, σ = 1.7 m/s. Welch (Hann, 409.6 s segments, K = 39 with
    half overlap) integrated over bands of 21 bins (~one octave each, aligned with the bins so that no line is
    split) from 0.33 rad/s to ω_max: within 3 SE + 1.5 % of ∫Φ, SE = 1/√(M K) the relative standard error of a
    Gaussian band estimate of M Welch bins (the representation's amplitudes are fixed, so its scatter is smaller:
    0.3–1.6 % over 8 seeds), 1.5 % for the Hann leakage across a band's edges. The record's variance is the
    realisation's Σa²/2 within 1 % and that σ² (1 − tail) within 1 % (stratified bins: 0.05–0.1 % measured)."""
    sigma, n, top, fs = 1.7, 256, 50.0, 20.0
    c = ts.components(2026, sigma, SPEED, 0.01, top, n)
    t = np.arange(int(8192 * fs)) / fs
    w = np.concatenate([ts.station_signal(c, t[i:i + 32768], 0.0)[0] for i in range(0, t.size, 32768)])
    nper = 8192
    f, p = signal.welch(w, fs=fs, nperseg=nper)
    omega, psd = 2.0 * math.pi * f, p / (2.0 * math.pi)               # one-sided per rad/s
    segments = (t.size - nper) // (nper // 2) + 1
    edges = ts.bin_edges(0.01, top, n)
    marks = [edges[j] for j in range(1, n + 1, 21)]
    bands = [(lo, hi) for lo, hi in zip(marks[:-1], marks[1:]) if lo >= 0.3]
    assert len(bands) == 7
    for lo, hi in bands:
        m = (omega >= lo) & (omega < hi)
        ratio = psd[m].sum() * omega[1] / band_variance(lo, hi, sigma=sigma)
        tol = 3.0 / math.sqrt(m.sum() * segments) + 0.015
        assert abs(ratio - 1.0) < tol, (lo, hi, ratio, tol)
    tail = ts.tail_fraction(SPEED, top)
    assert 0.02 < tail < 0.04                                         # the ω^-5/3 range beyond 50 rad/s
    assert w.var() == pytest.approx(c.variance, rel=0.01)
    assert c.variance == pytest.approx(sigma**2 * (1.0 - tail), rel=0.01)


def test_the_rate_is_the_derivative_and_the_fade_in_is_smooth() -> None:
    c = ts.components(3, 2.0, SPEED, 0.01, 30.0, 128)
    fade, h = 1.5, 1e-5
    tau = np.linspace(-0.5, 4.0, 901)
    w, w_dot = ts.station_signal(c, tau, fade)
    central = (ts.station_signal(c, tau + h, fade)[0] - ts.station_signal(c, tau - h, fade)[0]) / (2.0 * h)
    away = (np.abs(tau) > 2 * h) & (np.abs(tau - fade) > 2 * h)
    np.testing.assert_allclose(w_dot[away], central[away], atol=1e-6 * np.max(np.abs(w_dot)))
    assert np.all(w[tau < 0.0] == 0.0) and np.all(w_dot[tau < 0.0] == 0.0)
    full = ts.station_signal(c, tau, 0.0)[0]
    np.testing.assert_array_equal(w[tau >= fade], full[tau >= fade])
    r, _ = ts.fade_in(np.array([0.0, 0.75, 1.5]), fade)
    np.testing.assert_allclose(r, [0.0, 0.5, 1.0], atol=1e-15)


def test_the_frozen_field_is_the_direct_sum_at_the_delayed_times() -> None:
    """field_signals (one cosine and sine per component, angle-difference factors per station) against
    station_signal at τ_i = τ − d_i: equal to 1e-12 of the signal's scale, at every station, through the fade-in."""
    c = ts.components(11, 3.0, SPEED, 0.01, 145.0, 256)
    delay = np.array([0.0, 0.02, 0.11, 0.197])
    field = ts.frozen_field(c, delay)
    scale = math.sqrt(2.0 * c.variance) * c.omega.max()
    for tau in (0.05, 0.3, 1.9, 47.123, 3600.0):
        w, w_dot = ts.field_signals(field, tau, 2.0)
        direct = [ts.station_signal(c, np.array([tau - d]), 2.0) for d in delay]
        np.testing.assert_allclose(w, [d[0][0] for d in direct], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(w_dot, [d[1][0] for d in direct], rtol=0, atol=1e-12 * scale)
    assert ts.field_signals(field, 0.05, 2.0)[0][2] == 0.0                        # station 3 not reached yet
