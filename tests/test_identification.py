"""Operator-based identification (paper Section 2.2) against the exact eigen solve of the FOM."""
import numpy as np
import pytest
import scipy.linalg as la

from gustrom.builder.reduction import gaf as gaf_mod
from gustrom.builder.reduction.identification import identify
from gustrom.builder.reduction.tracing import N_BETA, TracingError, beta_steps, trace, interpolated_q
from gustrom.builder.reduction.identification import initial_guesses


@pytest.fixture(scope="module")
def interp(coarse_fom):
    return identify(coarse_fom, "interpolated")


@pytest.fixture(scope="module")
def exact_identification(coarse_fom):
    return identify(coarse_fom, "exact")


def _traced(idn):
    return [m for m in idn.modes if m.eigenvalue != 0]


@pytest.mark.slow
def test_exact_variant_finds_true_eigenpairs(exact_identification):
    for m in _traced(exact_identification):
        assert m.rel_error <= 1e-8, (m.mode.name, m.rel_error)
        assert m.residual <= 1e-8, (m.mode.name, m.residual)


def test_interpolated_variant_error_per_mode(interp):
    errors = {m.mode.name: m.rel_error for m in _traced(interp)}
    assert errors["short period"] <= 0.01 and errors["dutch roll"] <= 0.01
    assert max(errors.values()) < 1e-3                         # measured ~6e-5 (short period)
    assert max(errors.values()) > 0.0


def test_pk_variant_shows_the_damping_neglect(coarse_fom):
    pk = identify(coarse_fom, "pk", check=True)
    errors = {m.mode.name: m.rel_error for m in _traced(pk)}
    assert errors["dutch roll"] <= 0.01
    assert errors["short period"] > 0.01      # ζ ≈ 0.6: p-k misses the damped wake lag (≈ 7 %)


@pytest.mark.slow
def test_identified_set_is_exactly_the_rigid_body_spectrum(coarse_fom, exact_identification):
    dense = la.eigvals(coarse_fom.apply(np.eye(coarse_fom.n)))
    slow = np.sort_complex(dense[np.abs(dense) < 1.9])
    found = np.sort_complex(np.array([m.eigenvalue for m in exact_identification.modes]))
    assert found.size == 12 and slow.size == 12
    assert np.allclose(found, slow, atol=5e-6)                  # origin roots: dense solver scatter √ε
    names = sorted(m.mode.name for m in exact_identification.modes)
    assert names.count("translation/heading") == 4 and names.count("short period") == 2
    assert len({round(abs(m.eigenvalue), 9) for m in exact_identification.modes if m.eigenvalue != 0}) == 5


@pytest.mark.slow
def test_bases_are_bi_orthonormal_and_reduce_to_the_spectrum(coarse_fom, exact_identification):
    assert exact_identification.bi_orthonormality_error <= 1e-10
    assert exact_identification.bi_orthonormality_error_raw <= 1e-5          # as computed (spiral near the origin)
    assert exact_identification.origin_invariance <= 1e-9
    reduced = exact_identification.Psi.conj().T @ coarse_fom.apply(exact_identification.Phi)
    ev = la.eigvals(reduced)
    for m in exact_identification.modes:
        assert np.min(np.abs(ev - m.eigenvalue)) < 1e-6 * max(1.0, abs(m.eigenvalue)), m.mode.name
    block = exact_identification.origin_block
    assert np.allclose(np.linalg.matrix_power(block, 2), 0.0, atol=1e-8)   # nilpotent: Jordan chain
    assert not np.allclose(block, 0.0, atol=1e-6)


def test_cost_and_paths(interp):
    assert interp.lfd_solves["gaf"] == 42
    assert interp.lfd_solves["eigenvectors"] == 24
    nominal = beta_steps()
    for tm in interp.paths:
        # the nominal β grid, plus the halved steps a Newton failure inserted (they stay in the path)
        assert np.all(np.isin(nominal, tm.betas)) and len(tm.betas) <= N_BETA + 4 and tm.betas[-1] == 1.0
        assert abs(tm.path[-1] - tm.eigenvalue) == 0


def test_frequency_outside_the_gaf_range_is_reported(coarse_fom):
    sampled = gaf_mod.sample_gaf(coarse_fom, k=gaf_mod.sample_reduced_frequencies(k_max=0.002))
    direct, _, _ = initial_guesses(coarse_fom.A_rr_kinematic, sampled.Q[0])
    with pytest.raises(TracingError, match=r"mode \d+ at beta = .*outside the sampled GAF range"):
        trace(interpolated_q(sampled), coarse_fom.A_rr_kinematic, direct)


def test_bad_variant(coarse_fom):
    with pytest.raises(ValueError, match="variant"):
        identify(coarse_fom, "guess")


def lag_gaf() -> gaf_mod.SampledGAF:
    """A 2 × 2 GAF of first-order lags Q(iω) = a / (iω + b), sampled as the builder does (a real system)."""
    a, b = np.array([[1.0, -0.5], [0.3, 2.0]]), np.array([[0.4, 0.9], [1.3, 0.2]])
    omega = 3.0 * gaf_mod.sample_reduced_frequencies() / gaf_mod.K_MAX
    q = np.array([a / (1j * w + b) for w in omega])
    return gaf_mod.SampledGAF(omega, omega / 60.0, q, 0)


def test_a_real_mode_straying_below_the_real_axis_gets_the_first_piece_continued():
    """Newton on a real mode can stray to Im λ < 0 by round-off (−3.2e-6 rad/s at Mach 0.70, 6 km, coarse): the first
    spline piece continues there, smooth through ω = 0, down to minus the first interval; below that, an error."""
    s = lag_gaf()
    eps = 1e-7
    for re_lam in (-0.3, -1.2):
        below, _ = s.continued(complex(re_lam, -eps))
        above, d_above = s.continued(complex(re_lam, eps))
        assert np.max(np.abs(below - above)) <= 2.1 * eps * np.max(np.abs(d_above))     # one polynomial through 0
        h = 1e-6
        fd = (s.continued(complex(re_lam, -1e-3) + h)[0] - s.continued(complex(re_lam, -1e-3) - h)[0]) / (2 * h)
        assert np.max(np.abs(fd - s.continued(complex(re_lam, -1e-3))[1])) <= 1e-7 * np.max(np.abs(fd))
    s.continued(complex(-0.3, -0.99 * s.omega[1]))
    with pytest.raises(ValueError, match=r"outside the sampled GAF range \[0, 3\] rad/s"):
        s.continued(complex(-0.3, -1.01 * s.omega[1]))
