"""Continuous turbulence in the time domain (harness/turbulence_cosim.py, `gustrom turbulence --time-domain`): the
native GustGenerator's von Kármán gust through the CoupledGustROM of a coarse build, each load's co-simulated RMS
against Ā σ of the build's frequency-domain analysis."""
from __future__ import annotations

import numpy as np
import pytest

from gustrom.cli import main
from gustrom.core.errors import InputError
from gustrom.harness import turbulence_cosim as tc


def test_the_statistical_bandwidth_and_tolerance_of_a_one_pole_spectrum() -> None:
    """G = Φ₀ / (1 + (ω/ω_c)²) (Φ flat far below the corner): ∫G dω = Φ₀ ω_c π/2, ∫G² dω = Φ₀² ω_c π/4, so
    B = (∫G)² / (2π ∫G²) = ω_c / 2 — the noise bandwidth π f_c of a one-pole low-pass."""
    omega_c, speed = 1e-4, 254.5           # far below the von Kármán corner 0.25 rad/s: Φ flat to 1e-7
    omega = np.geomspace(1e-9, 1e-1, 20001)
    h = 1.0 / np.sqrt(1.0 + (omega / omega_c) ** 2)
    assert tc.statistical_bandwidth(omega, h, speed) == pytest.approx(omega_c / 2.0, rel=2e-3)
    assert tc.rms_tolerance(1.0, 900.0) == pytest.approx(3.0 / 60.0 + tc.REPRESENTATION_TOL)


@pytest.mark.slow
def test_co_simulated_load_rms_in_turbulence_matches_a_bar_sigma(coarse_build) -> None:
    """600 s at h = 5 ms (RMS over 60..600 s, seed 7): every excited load of CoupledGustROM, the monitoring-station
    components included, within 3 ε + 1 % of Ā σ,
    ε = 1/(2√(B T)) (B ≈ 0.7 Hz for F_z: ε ≈ 2.6 %; measured errors at most a few %). The realisation's
    stationary RMS √(Σ|H(ω_k)|² a_k²/2) equals Ā σ within 0.3 % (stratified lines against the quadrature; measured
    ≤ 0.05 %), and the record of M_y follows the realisation's stationary response Re Σ H(ω_k) a_k e^{i(ω_k τ + φ_k)}
    pointwise within 3 % of its RMS (measured 1.5 %: the rate hold at ω h ≤ 0.73; the phases and the station delays
    of generator and ROM agree). Slow-pole loads (Δn_z, F_z) carry the phugoid's transient of the still-air start
    (time constant 370 s), so only their RMS is gated."""
    out, summary = coarse_build
    run = tc.run_time_domain(out, "vertical", seed=7, t_end=600.0, h=0.005, settle=60.0)
    rows = {r.quantity: r for r in run.rows}
    assert {"Fz", "My", "load_factor", "wing_root.bending", "htail_root.shear"} <= set(rows)
    bad = [(r.quantity, r.rel_error, r.tolerance) for r in run.rows if not r.passed]
    assert not bad
    for r in run.rows:
        assert r.realisation == pytest.approx(r.a_bar_sigma, rel=3e-3), r.quantity
        # the check has teeth: 3 ε + 1 % below 10 % for the integrated loads, below 20 % for a station's
        # narrow-band components (the wing root's spanwise force: B = 0.32 Hz, 12.4 %)
        assert r.tolerance < (0.1 if "." not in r.quantity else 0.2), r.quantity
    assert rows["My"].deviation < 0.03
    analysis = next(a for a in summary.turbulence if a.direction == "vertical")
    assert run.sigma == analysis.u_sigma_m_s and run.omega_max == analysis.omega_max_rad_s


@pytest.mark.slow
def test_bad_time_domain_requests_name_the_problem(coarse_build) -> None:
    out, _ = coarse_build
    with pytest.raises(InputError, match="settling time"):
        tc.run_time_domain(out, settle=100.0, t_end=50.0)
    with pytest.raises(InputError, match="gust direction must be one of vertical, lateral; got 'sideways'"):
        tc.run_time_domain(out, "sideways", t_end=1.0, settle=0.0)


@pytest.mark.slow
def test_co_simulated_lateral_load_rms_matches_a_bar_sigma(coarse_build) -> None:
    """The lateral gust (GustGenerator direction 2, gust.v) through CoupledGustROM, 600 s at 5 ms, seed 7: every
    excited load within 3 ε + 1 % of Ā σ and the realisation within 1 %. The lateral loads are carried by the
    slow lateral-directional motion (B ≈ 0.08 Hz: ε ≈ 8 %, tolerances near 25 %; measured errors near 2 %), so
    this run checks the wiring and the level, not the spectrum's fine shape."""
    out, _ = coarse_build
    run = tc.run_time_domain(out, "lateral", seed=7, t_end=600.0, h=0.005, settle=60.0)
    rows = {r.quantity: r for r in run.rows}
    assert {"Fy", "Mx", "Mz", "vtail_root.bending", "wing_root.bending"} <= set(rows) and "Fz" not in rows
    assert [(r.quantity, r.rel_error, r.tolerance) for r in run.rows if not r.passed] == []
    for r in run.rows:
        assert r.realisation == pytest.approx(r.a_bar_sigma, rel=1e-2), r.quantity
        assert r.rel_error < 0.05, r.quantity


def test_bad_time_domain_options_exit_2_before_any_work(tmp_path, capsys) -> None:
    for args, text in ((["--seed", str(2**31)], "--seed must be an Int32"), (["--duration", "-5"], "--duration"),
                       (["--step", "0"], "--step"), (["--components", "1"], "--components: must be in 2..4096")):
        assert main(["turbulence", str(tmp_path), "--time-domain", *args]) == 2
        assert text in capsys.readouterr().err
