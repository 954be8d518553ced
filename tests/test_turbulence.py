"""Continuous turbulence, CS-25.341(b): spectrum, U_σ, Ā and N₀, ROM against FOM, `gustrom turbulence`."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from gustrom.builder.pipeline.documents import BuildSummary, TurbulenceDocument
from gustrom.builder.pipeline.output import foreign_files, read_manifest
from gustrom.builder.pipeline.report import psd_figure_wanted
from gustrom.builder.pipeline.turbulence import Spectra, excited, read_spectra, write_spectra
from gustrom.cli import main
from gustrom.core.errors import InputError
from gustrom.core.gust_transfer import direction_inputs, rom_gust_transfer
from gustrom.core.linear_model import LinearModel
from gustrom.core.load_spectra import adapted_grid, frequency_band, load_statistics
from gustrom.core.signals import Signal, gust_inputs
from gustrom.core.turbulence import (TURBULENCE_SCALE, VON_KARMAN_A, reference_turbulence_intensity,
                                     turbulence_intensity, von_karman_psd)

U = 254.5          # m/s, the default aircraft's true airspeed


# ----------------------------------------------------------------------------- spectrum and intensity
def test_von_karman_psd_integrates_to_sigma_squared():
    sigma = 3.0
    corner = U / (VON_KARMAN_A * TURBULENCE_SCALE)
    head = quad(lambda w: von_karman_psd(w, U, sigma), 0.0, corner, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    tail = quad(lambda w: von_karman_psd(w, U, sigma), corner, np.inf, epsabs=0.0, epsrel=1e-12, limit=400)[0]
    assert head + tail == pytest.approx(sigma**2, rel=1e-6)
    assert VON_KARMAN_A == pytest.approx(1.339, abs=5e-5)           # the regulation's rounded constant


def test_von_karman_psd_is_flat_below_its_corner_and_falls_as_omega_to_the_minus_five_thirds():
    def slope(w: float) -> float:
        return (math.log(von_karman_psd(1.001 * w, U)) - math.log(von_karman_psd(w, U))) / math.log(1.001)
    corner = U / (VON_KARMAN_A * TURBULENCE_SCALE)
    assert slope(1e4 * corner) == pytest.approx(-5.0 / 3.0, abs=1e-3)
    assert abs(slope(1e-4 * corner)) < 1e-6
    assert von_karman_psd(0.0, U) == pytest.approx(TURBULENCE_SCALE / (math.pi * U))
    assert von_karman_psd(np.array([0.1, 1.0]), U, 2.0) == pytest.approx(4 * von_karman_psd(np.array([0.1, 1.0]), U))


def test_u_sigma_follows_cs25_341_b_with_altitude():
    assert reference_turbulence_intensity(0.0) == pytest.approx(27.43)
    assert reference_turbulence_intensity(7315.0) == pytest.approx(24.08)
    assert reference_turbulence_intensity(10000.0) == pytest.approx(24.08)
    assert reference_turbulence_intensity(3657.5) == pytest.approx(0.5 * (27.43 + 24.08))
    assert turbulence_intensity(10000.0, 0.95) == pytest.approx(0.95 * 24.08)
    for bad in (-1.0, 20000.0, math.nan):
        with pytest.raises(ValueError, match="outside the CS-25 turbulence range"):
            reference_turbulence_intensity(bad)
    with pytest.raises(ValueError, match="F_g must be in"):
        turbulence_intensity(1000.0, 1.2)


# ----------------------------------------------------------------------------- Ā, N₀ and the quadrature
def test_single_pole_a_bar_and_n0_match_an_accurate_quadrature():
    """H = 1/(1 + iωT): Ā² = ∫Φ/(1 + ω²T²) dω and N₀ against scipy's adaptive quadrature over the band."""
    T = 0.4
    low, high = frequency_band(U, 7.0, 2.0)
    phi = lambda w: von_karman_psd(w, U) / (1.0 + (w * T) ** 2)        # noqa: E731
    opts = dict(epsabs=0.0, epsrel=1e-12, limit=500, points=[1.0 / T, U / (VON_KARMAN_A * TURBULENCE_SCALE)])
    m0 = quad(phi, 0.0, high, **opts)[0]
    m2 = quad(lambda w: w**2 * phi(w), 0.0, high, **opts)[0]
    grid = adapted_grid(lambda w: (1.0 / (1.0 + 1j * w * T))[:, None], low, high, U)
    a_bar, n0 = load_statistics(grid.omega, grid.h, U)
    assert grid.quadrature_error <= 1e-4
    assert a_bar[0] == pytest.approx(math.sqrt(m0), rel=2e-4)
    assert n0[0] == pytest.approx(math.sqrt(m2 / m0) / (2 * math.pi), rel=2e-4)
    assert grid.omega[0] == low and grid.omega[-1] == pytest.approx(high) and np.all(np.diff(grid.omega) > 0)


def test_a_flat_unit_response_gives_the_band_limited_sigma():
    """H = 1: Ā² is the share of σ² = 1 (m/s)² inside the band."""
    low, high = frequency_band(U, 7.0, 2.0)
    grid = adapted_grid(lambda w: np.ones((w.size, 1), complex), low, high, U)
    inside = quad(lambda w: von_karman_psd(w, U), 0.0, high, epsabs=0.0, epsrel=1e-12, limit=400)[0]
    assert load_statistics(grid.omega, grid.h, U)[0][0] ** 2 == pytest.approx(inside, rel=2e-4)
    assert 0.97 < inside < 1.0


def test_excited_loads_are_judged_against_the_largest_of_their_unit():
    mask = excited(np.array([1e5, 1e-3, 2.0, 1e-9, 5.0]), ["N", "N", "1", "1", "N.m"])
    assert mask.tolist() == [True, False, True, False, True]


def test_dimensionless_loads_are_excited_with_the_load_they_scale():
    """In a lateral gust ΔC_L, ΔC_m and Δn_z all sit at round-off: judged by F_z and M_y, not by each other."""
    loads = ["Fy", "Fz", "My", "Mx", "CL", "Cm", "load_factor"]
    a_bar = np.array([1.6e4, 3e-8, 2e-7, 3.5e5, 7.6e-13, 3.1e-12, 1.8e-12])
    mask = excited(a_bar, ["N", "N", "N.m", "N.m", "1", "1", "1"], loads)
    assert mask.tolist() == [True, False, False, True, False, False, False]
    vertical = excited(np.array([0.02, 1e5, 2e5, 1e-8, 0.0188, 0.0088, 0.0446]), ["1", "N", "N.m", "N.m", "1", "1", "1"],
                       ["x", "Fz", "My", "Mx", "CL", "Cm", "load_factor"])
    assert vertical.tolist() == [True, True, True, False, True, True, True]


# ----------------------------------------------------------------------------- the ROM's transfer functions
def _station_model(direction_sets: tuple[str, ...], x: np.ndarray) -> LinearModel:
    """y = Σ gust inputs of the first direction (feedthrough) + the rate of the first station's, one idle state."""
    inputs, rates = [], []
    for d in direction_sets:
        v, r = gust_inputs(d, x.size)
        inputs += v
        rates += r
    m = len(inputs)
    D = np.zeros((1, m))
    D[0, :x.size] = 1.0
    D_rate = np.zeros((1, m))
    D_rate[0, 0] = 0.5
    return LinearModel(-np.eye(1), np.zeros((1, m)), np.zeros((1, m)), np.zeros((1, 1)), D, D_rate, inputs, rates,
                       (Signal("Fz", "N", "test load"),), extras={"station_x": x})


def test_rom_transfer_delays_each_station_by_x_over_u_and_takes_the_rates():
    x = np.array([10.0, 2.0, -20.0])
    omega = np.array([0.3, 4.0])
    h = rom_gust_transfer(_station_model(("vertical",), x), "vertical", omega, U)
    expected = np.exp(1j * np.outer(omega, x) / U).sum(axis=1) + 0.5 * 1j * omega * np.exp(1j * omega * x[0] / U)
    assert h[:, 0] == pytest.approx(expected, rel=1e-12)


def test_a_rom_without_lateral_inputs_says_so_and_one_with_both_takes_the_direction_asked():
    x = np.array([1.0, -1.0])
    with pytest.raises(InputError, match=r"no lateral gust inputs \(gust\.v\[i\]\); its inputs are gust\.w\[i\]$"):
        direction_inputs(_station_model(("vertical",), x), "lateral")
    both = _station_model(("lateral", "vertical"), x)           # the output sums the lateral inputs only
    assert direction_inputs(both, "vertical")[0].tolist() == [2, 3]
    assert np.all(rom_gust_transfer(both, "vertical", np.array([1.0]), U) == 0.0)
    assert abs(rom_gust_transfer(both, "lateral", np.array([1e-9]), U)[0, 0]) == pytest.approx(2.0)


def test_spectra_csv_round_trip(tmp_path):
    omega = np.geomspace(1e-3, 100.0, 7)
    s = Spectra("vertical", U, omega, {"Fz": omega**0.5, "gaf1": 2 * omega}, {"Fz": omega, "gaf1": 3 * omega},
                {"Fz": "N", "gaf1": "N/kg^0.5"})
    back = read_spectra(write_spectra(tmp_path / "t" / "psd.csv", s), "vertical", U)
    assert back.units == s.units and back.omega == pytest.approx(omega, rel=1e-11)
    assert back.rom["gaf1"] == pytest.approx(2 * omega) and back.fom["Fz"] == pytest.approx(omega)
    (tmp_path / "bad.csv").write_text("time [s],Fz [N]\n1,2\n")
    with pytest.raises(InputError, match="bad.csv: the header"):
        read_spectra(tmp_path / "bad.csv", "vertical", U)


# ----------------------------------------------------------------------------- the command line, fast
def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gustrom turbulence: error: ")
    return err[0]


def test_turbulence_on_a_folder_that_is_not_a_build_exits_2(tmp_path, capsys):
    assert main(["turbulence", str(tmp_path)]) == 2
    assert "is not a gustrom build folder" in _error_line(capsys)
    assert main(["turbulence", str(tmp_path / "missing")]) == 2
    assert "is not a folder" in _error_line(capsys)
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- the coarse build
@pytest.mark.slow
def test_build_gates_rom_against_fom_a_bar_and_n0_within_one_percent(coarse_build):
    out, summary = coarse_build
    assert [a.direction for a in summary.turbulence] == ["vertical", "lateral"]
    assert all(a.passed for a in summary.turbulence)
    t = summary.turbulence[0]
    assert t.direction == "vertical" and t.passed and t.rom == "combined"
    assert t.quadrature_error <= 1e-4 and t.u_sigma_m_s == pytest.approx(0.95 * 24.08)
    gated = {r.quantity: r for r in t.rows if r.gated}
    integrated = {q for q in gated if "." not in q}
    assert integrated == {"Fx", "Fz", "My", "CL", "Cm", "load_factor", *(f"gaf{i}" for i in range(1, 7))}
    # the monitoring-station loads are loads too: every one a vertical gust excites is gated
    assert {"wing_root.shear", "wing_root.bending", "wing_root.torque", "htail_root.bending"} <= set(gated)
    for r in gated.values():
        assert r.A_bar_rel_error <= 0.01 and r.N0_rel_error <= 0.01, r
        assert r.design_increment == pytest.approx(r.A_bar_rom * t.u_sigma_m_s)
    not_excited = {r.quantity for r in t.rows if not r.excited}
    assert {q for q in not_excited if "." not in q} == {"Fy", "Mx", "Mz"}
    assert {"vtail_root.shear", "vtail_root.bending", "vtail_root.torque"} <= not_excited
    g = gated["load_factor"]
    assert g.A_bar_rom == pytest.approx(gated["Fz"].A_bar_rom / (read_mass(out) * 9.80665), rel=1e-6)
    assert all(a.lfd_solves == 7 * a.n_frequencies for a in summary.turbulence)
    assert sum(a.lfd_solves for a in summary.turbulence) == summary.cost.lfd_solves_detail["turbulence_fom"]
    assert t.psd_file in read_manifest(out).files
    spectra = read_spectra(out / t.psd_file, "vertical", t.speed_m_s)
    assert spectra.omega.size == t.n_frequencies and set(spectra.fom) == set(spectra.rom)
    report = (out / "report" / "index.md").read_text()
    assert "## Continuous turbulence (CS-25.341(b), frequency domain)" in report
    for q in filter(psd_figure_wanted, gated):
        assert (out / "report" / f"turbulence_vertical_{q}.png").read_bytes()[:4] == b"\x89PNG"
    again = BuildSummary.read(out / "summary.json")
    assert again.turbulence == summary.turbulence


def read_mass(out) -> float:
    import tomllib
    return tomllib.loads((out / "aircraft.toml").read_text())["mass"]["mass"]


@pytest.mark.slow
def test_turbulence_cli_prints_the_build_numbers_text_and_json(coarse_build, capsys, tmp_path):
    out, summary = coarse_build
    t = summary.turbulence[0]
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert main(["turbulence", str(out)]) == 0
    text = capsys.readouterr().out
    assert "vertical continuous turbulence (CS-25.341(b))" in text and "U_sigma = U_sigma_ref F_g = 24.08 x 0.95" in text
    fz = next(line for line in text.splitlines() if line.startswith("Fz "))
    r = next(r for r in t.rows if r.quantity == "Fz")
    assert f"{r.A_bar_rom:.5g}" in fz and fz.endswith("ok")
    n_gated = sum(r.gated for r in t.rows)
    assert n_gated > 12 and f"all {n_gated} excited loads within 1% of the FOM" in text
    assert main(["turbulence", str(out), "--json", "--fg", "0.9", "--plots", str(tmp_path / "plots")]) == 0
    doc = TurbulenceDocument.from_json(capsys.readouterr().out, "stdout")
    assert doc.fom_stored and doc.analysis.fg == 0.9 and doc.analysis.u_sigma_m_s == pytest.approx(0.9 * 24.08)
    assert json.loads(doc.to_json())["schema_version"] == 1
    row = next(r for r in doc.analysis.rows if r.quantity == "Fz")
    assert row.A_bar_fom == r.A_bar_fom and row.design_increment == pytest.approx(r.A_bar_rom * 0.9 * 24.08)
    wanted = [r.quantity for r in t.rows if r.excited and psd_figure_wanted(r.quantity)]
    assert len(list((tmp_path / "plots").glob("turbulence_vertical_*.png"))) == len(wanted) > 12
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before
    assert foreign_files(out, read_manifest(out)) == []


@pytest.mark.slow
def test_turbulence_cli_prints_lateral_and_refuses_plots_inside_the_build(coarse_build, capsys):
    out, summary = coarse_build
    assert main(["turbulence", str(out), "--direction", "lateral"]) == 0
    lateral = summary.turbulence[1]
    text = capsys.readouterr().out
    assert "lateral continuous turbulence (CS-25.341(b))" in text
    fy = next(line for line in text.splitlines() if line.startswith("Fy "))
    assert f"{next(r for r in lateral.rows if r.quantity == 'Fy').A_bar_rom:.5g}" in fy and fy.endswith("ok")
    assert main(["turbulence", str(out), "--plots", str(out / "report" / "x")]) == 2
    assert "lies inside the build folder" in _error_line(capsys)
    assert main(["turbulence", str(out), "--fg", "1.5"]) == 2
    assert "F_g must be in (0, 1]" in _error_line(capsys)
    assert not (out / "report" / "x").exists()


@pytest.mark.slow
def test_turbulence_cli_on_a_build_without_stored_numbers_computes_the_rom_alone(coarse_build, capsys, tmp_path):
    """A build of an older gustrom (no turbulence in summary.json): the ROM's numbers, equal to the build's."""
    import shutil
    out, summary = coarse_build
    old = tmp_path / "old"
    shutil.copytree(out, old)
    data = json.loads((old / "summary.json").read_text())
    del data["turbulence"]
    (old / "summary.json").write_text(json.dumps(data))
    assert main(["turbulence", str(old), "--json"]) == 0
    doc = TurbulenceDocument.from_json(capsys.readouterr().out, "stdout")
    assert not doc.fom_stored and all(not r.gated and r.A_bar_fom is None for r in doc.analysis.rows)
    stored = {r.quantity: r for r in summary.turbulence[0].rows}
    for r in doc.analysis.rows:
        assert r.A_bar_rom == pytest.approx(stored[r.quantity].A_bar_rom, rel=1e-12, abs=1e-30)
    assert doc.analysis.n_frequencies == summary.turbulence[0].n_frequencies
