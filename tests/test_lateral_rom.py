"""Lateral gusts through the reduction (issue 13): the ROM taking the vertical and the lateral gust at once,
against the single-direction projection and the FOM (coarse aircraft), and the FOM run with both components."""
from __future__ import annotations

import numpy as np
import pytest

from gustrom.builder.fom.time_domain import simulate_fom
from gustrom.builder.pipeline.cases import fom_gust, fom_gusts, gust_case, gust_components
from gustrom.builder.reduction.gust_stations import gust_stations
from gustrom.builder.reduction.identification import identify
from gustrom.builder.reduction.pod import pod
from gustrom.builder.reduction.rom import build_rom
from gustrom.core.signals import direction_label, gust_directions, gust_inputs

BOTH = ("vertical", "lateral")


def test_gust_directions_are_canonical_and_checked() -> None:
    assert gust_directions("lateral+vertical") == BOTH and gust_directions(["lateral"]) == ("lateral",)
    assert direction_label(("lateral", "vertical")) == "vertical+lateral"
    values, rates = gust_inputs("vertical+lateral", 2)
    assert [s.name for s in values] == ["gust.w[1]", "gust.w[2]", "gust.v[1]", "gust.v[2]"]
    assert [s.name for s in rates] == ["gust.w_dot[1]", "gust.w_dot[2]", "gust.v_dot[1]", "gust.v_dot[2]"]
    for bad in ("", "vertical+vertical", "vertical+sideways", "vertical,lateral"):
        with pytest.raises(ValueError, match="gust direction"):
            gust_directions(bad)


def test_the_oblique_gust_splits_the_velocity_at_45_degrees() -> None:
    parts = gust_components("oblique", 2.0)
    assert parts == pytest.approx({"vertical": np.sqrt(2.0), "lateral": np.sqrt(2.0)}, rel=1e-15)
    assert gust_components("lateral", 2.0) == {"lateral": 2.0} and gust_components("vertical", 2.0) == {"vertical": 2.0}
    with pytest.raises(ValueError, match="gust direction"):
        gust_components("up", 1.0)


@pytest.fixture(scope="module")
def parts(coarse_fom):
    idn = identify(coarse_fom, check=False)
    basis = pod(coarse_fom, direction=BOTH)
    st, N = gust_stations(coarse_fom)
    return idn, basis, st, N, build_rom(coarse_fom, "combined", idn, basis, N, st, BOTH)


@pytest.mark.slow
def test_two_direction_rom_is_the_single_direction_projections_side_by_side(coarse_fom, parts) -> None:
    """Same basis, one direction each: the input and feedthrough columns of each direction are the same."""
    idn, basis, st, N, both = parts
    m = both.model
    assert m.info["direction"] == "vertical+lateral" and basis.direction == "vertical+lateral"
    assert m.input_names[0] == "gust.w[1]" and m.input_names[st.size] == "gust.v[1]"
    assert basis.lfd_solves == 2 * (39 * 7 + 1)
    for k, d in enumerate(BOTH):
        one = build_rom(coarse_fom, "combined", idn, basis, N, st, d).model
        cols = slice(k * st.size, (k + 1) * st.size)
        for a, b in ((m.B, one.B), (m.B_rate, one.B_rate), (m.D, one.D), (m.D_rate, one.D_rate)):
            np.testing.assert_allclose(a[:, cols], b, rtol=0, atol=1e-12 * np.max(np.abs(b)))
        np.testing.assert_array_equal(m.A, one.A)


@pytest.mark.slow
def test_combined_rom_matches_the_fom_in_a_lateral_gust(coarse_fom, parts) -> None:
    case = gust_case(coarse_fom, {"combined": parts[4]}, 30.0, 3.0, 0.002, direction="lateral")
    assert case.name == "lateral_gust_H30" and case.direction == "lateral"
    quantities = {r["quantity"] for r in case.rows}
    assert {"phi_dot", "psi_dot", "Fy", "Mx", "Mz"} <= quantities and "vtail_root.shear" in quantities
    failed = [r for r in case.rows if not r["passed"]]
    assert failed == [] and all(r["nrmse"] > 0 for r in case.rows)


@pytest.mark.slow
def test_the_45_degree_gust_is_one_fom_run_with_both_components(coarse_fom, parts) -> None:
    """The FOM run with both components at once equals the sum of the two single-direction runs (linearity, a
    second path through simulate_fom); the ROM fed both components matches it."""
    H, amp, t_end, dt = 58.0, 1e-4 * coarse_fom.speed, 2.0, 0.002
    both = simulate_fom(coarse_fom, t_end, dt, gusts=fom_gusts(coarse_fom, H, "oblique", amp))
    c = amp / np.sqrt(2.0)
    up = simulate_fom(coarse_fom, t_end, dt, gust=fom_gust(coarse_fom, H, c))
    side = simulate_fom(coarse_fom, t_end, dt, gust=fom_gust(coarse_fom, H, c, upward=False), direction="lateral")
    for q in ("Fz", "My", "Fy", "Mx", "Mz", "theta_dot", "phi_dot", "wing_root.bending"):
        total = up.columns[q] + side.columns[q]
        np.testing.assert_allclose(both.columns[q], total, rtol=0, atol=1e-10 * np.max(np.abs(total)), err_msg=q)
    case = gust_case(coarse_fom, {"combined": parts[4]}, H, t_end, dt, direction="oblique")
    assert {"Fz", "My", "load_factor", "phi_dot", "psi_dot", "Fy", "Mx", "Mz"} <= {r["quantity"] for r in case.rows}
    assert [r for r in case.rows if not r["passed"]] == []


@pytest.mark.slow
def test_a_vertical_only_rom_refuses_a_lateral_gust(coarse_fom, parts) -> None:
    idn, basis, st, N, _ = parts
    vertical = build_rom(coarse_fom, "combined", idn, basis, N, st, "vertical")
    with pytest.raises(ValueError, match="takes vertical gusts, not lateral"):
        gust_case(coarse_fom, {"combined": vertical}, 30.0, 0.1, 0.002, direction="lateral")
