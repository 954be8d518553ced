"""The build report (builder/pipeline/report.py) on a small synthetic build output folder."""
from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest

from gustrom.builder.pipeline.report import fmt, fmt_complex, read_trace, write_report
from gustrom.core.errors import InputError

CHI = ("x", "y", "z", "phi", "theta", "psi")
HEADER = (["time [s]"] + [f"{n} [{u}]" for n, u in zip(CHI, ("m", "m", "m", "rad", "rad", "rad"))]
          + [f"{n}_dot [{u}]" for n, u in zip(CHI, ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"))]
          + ["Fx [N]", "Fy [N]", "Fz [N]", "Mx [N m]", "My [N m]", "Mz [N m]", "CL [1]", "Cm [1]",
             "load_factor [1]"] + [f"gaf{i} [N/kg^0.5]" for i in range(1, 7)])


def write_trace(path: Path, scale: float = 1.0, phase: float = 0.0, n: int = 50,
                extra: tuple[str, ...] = ()) -> None:
    """A synthetic damped-oscillation trace with every column of a build trace (and ``extra`` columns)."""
    header = HEADER + list(extra)
    t = np.linspace(0.0, 5.0, n)
    base = np.exp(-0.5 * t) * np.sin(2.0 * t + phase)
    data = np.column_stack([t] + [scale * base * (1 + 0.1 * j) for j in range(len(header) - 1)])
    data[:, header.index("Fz [N]")] *= 1e5
    data[:, header.index("My [N m]")] *= 1e6
    for j, name in enumerate(header):
        if name.startswith("vtail_root."):
            data[:, j] *= 1e-14                       # a symmetry zero: round-off only
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as fh:
        fh.write(",".join(header) + "\n")
        for row in data:
            fh.write(",".join(f"{v:.12e}" for v in row) + "\n")


def eig(*pairs: tuple[float, float]) -> list[dict]:
    return [{"re": r, "im": i} for r, i in pairs]


def rows(case: str, rom: str, err: float, passed: bool) -> list[dict]:
    return [{"case": case, "quantity": q, "rom": rom, "peak_rel_error": err, "nrmse": err / 2,
             "peak_time_shift_s": 0.0, "tolerance": 0.01, "passed": passed, "gated": True} for q in ("Fz", "My")]


SUMMARY = {
    "schema_version": 1,
    "aircraft": {"name": "CRM-twin", "preset": "coarse"},
    "fom": {"n_fluid": 1234, "n_rigid": 12, "n_panels": 320, "n_strips": 40,
            "trim": {"alpha_deg": 2.345, "tail_incidence_deg": -1.5, "CL": 0.512, "thrust_N": 1.8e5},
            "speed_m_s": 254.6, "density_kg_m3": 0.4135},
    "identification": {
        "variant": "interpolated",
        "modes": [
            {"name": "short period", "eigenvalue_re": -1.1, "eigenvalue_im": 1.6, "arnoldi_eigenvalue_re": -1.1,
             "arnoldi_eigenvalue_im": 1.6, "rel_error": 3e-9, "omega_n": 1.94, "zeta": 0.567, "period_s": 3.93,
             "time_to_half_s": 0.63, "time_to_double_s": None, "dominant": "w, theta"},
            {"name": "short period", "eigenvalue_re": -1.1, "eigenvalue_im": -1.6, "arnoldi_eigenvalue_re": -1.1,
             "arnoldi_eigenvalue_im": -1.6, "rel_error": 3e-9, "omega_n": 1.94, "zeta": 0.567, "period_s": 3.93,
             "time_to_half_s": 0.63, "time_to_double_s": None, "dominant": "w, theta"},
            {"name": "spiral", "eigenvalue_re": 0.01, "eigenvalue_im": 0.0, "arnoldi_eigenvalue_re": 0.01,
             "arnoldi_eigenvalue_im": 0.0, "rel_error": 1e-8, "omega_n": 0.01, "zeta": -1.0, "period_s": None,
             "time_to_half_s": None, "time_to_double_s": 69.3, "dominant": "phi, psi"},
            {"name": "heading", "eigenvalue_re": 0.0, "eigenvalue_im": 0.0, "arnoldi_eigenvalue_re": None,
             "arnoldi_eigenvalue_im": None, "rel_error": None, "omega_n": 0.0, "zeta": None, "period_s": None,
             "time_to_half_s": None, "time_to_double_s": None, "dominant": "psi"},
        ],
        "bi_orthonormality_error": 2.2e-15,
        "lfd_solves": {"gaf": 42, "tracing": 18, "eigenvectors": 12, "total": 72},
        "seconds": 12.5,
    },
    "pod": {"n_modes": 8, "kind": "coupled", "k": list(np.linspace(0, 2, 10)),
            "singular_values": list(10.0 ** -np.arange(0, 10, 0.5)), "energy_fraction": [], "lfd_solves": 20},
    "rom": {"n_states": 28, "gust_stations": 20,
            "variants": {"combined": {"order": 20, "eigenvalues": eig((-1.0, 1.5), (-1.0, -1.5), (-30, 80), (-0.01, 0.05))},
                         "emd": {"order": 12, "eigenvalues": eig((-1.1, 1.6), (-1.1, -1.6), (0.01, 0))},
                         "pod": {"order": 8, "eigenvalues": eig((-40, 100), (-5, 0))}},
            "pod_Aff_eigenvalues": eig((-42, 90), (-6, 0.5)),
            "traced_eigenvalues": eig((-1.1, 1.6), (-1.1, -1.6), (0.01, 0)),
            "aero_states": {"projected": 60, "gust.w": 6, "gust.v": 7, "symmetric motion": 9,
                            "antisymmetric motion": 8, "order": 30}},
    "cost": {"lfd_solves": 92, "lfd_solves_detail": {"gaf": 42, "pod": 20}, "build_seconds": 40.0,
             "fom_assembly_seconds": 3.0, "fom_gust_seconds": 30.0, "rom_gust_seconds": 0.05,
             "speedup": 600.0, "lfd_solve_seconds": 0.43, "build_to_fom_ratio": 1.33, "fom_run_lfd_equivalent": 69,
             "build_to_fom_seconds_ratio": 1.33, "gust_run": {"H_m": 58.0, "t_end_s": 8.0, "dt_s": 0.002},
             "paper": {"build_lfd": 80, "fom_lfd": 48}},
    "fourier_vs_time_domain": {"case": "gust_H58", "rom": "combined", "max_rel_difference": 2e-5},
    "fmus": ["fmus-python/CoupledGustROM.fmu", "fmus/CoupledGustROM.fmu"],
    "fmu_sets": {"native_skipped": None, "platforms": {"native": ["linux64"]}, "skipped_platforms": {"native": []}},
    "validation": {"cases": rows("gust_H58", "combined", 0.004, True) + rows("gust_H58", "emd", 0.12, False)
                   + rows("fixed_gust_H58", "pod", 0.002, True),
                   "passed": False, "gated": "every row"},
    "cases": [
        {"name": "gust_H58", "title": "'1-cos' gust, H = 58 m", "kind": "gust", "H_m": 58.0, "amplitude_m_s": 0.0255,
         "reference": "reference/gust_H58.csv",
         "roms": {"combined": "rom/traces/gust_H58_combined.csv", "emd": "rom/traces/gust_H58_emd.csv"}},
        {"name": "initial_pitch", "title": "initial pitch disturbance 0.01 deg", "kind": "initial",
         "reference": "reference/initial_pitch.csv",
         "roms": {"combined": "rom/traces/initial_pitch_combined.csv", "emd": "rom/traces/initial_pitch_emd.csv"}},
        {"name": "fixed_gust_H58", "title": "fixed aircraft, H = 58 m", "kind": "fixed", "H_m": 58.0,
         "amplitude_m_s": 0.0255, "reference": "reference/fixed_gust_H58.csv",
         "roms": {"pod": "rom/traces/fixed_gust_H58_pod.csv"}},
        {"name": "nonlinear_H58", "title": "regulation gust, nonlinear FOM", "kind": "nonlinear", "H_m": 58.0,
         "amplitude_m_s": 15.6, "reference": "reference/nonlinear_H58.csv",
         "roms": {"combined": "rom/traces/nonlinear_H58_combined.csv"},
         "extra": {"linear": "reference/nonlinear_H58_linear.csv"}},
    ],
    "options": {"preset": "coarse"},
    "timings": {"assemble": 1.0},
}


VALIDATION = {
    "schema_version": 1,
    "fmus": "native",
    "masters": ["fmpy", "compiled", "libcosim"],
    "cases": [{"case": "gust_H58", "comparison": "split vs FOM", "quantity": "load_factor", "nrmse": 0.0025,
               "peak_rel_error": 0.005, "peak_time_shift_s": 0.0015, "tolerance": 0.02, "gated": True, "passed": True},
              {"case": "gust_H58", "comparison": "split vs coupled", "quantity": "My", "nrmse": 0.015,
               "peak_rel_error": 0.03, "peak_time_shift_s": 0.0, "tolerance": 0.01, "gated": False, "passed": False}],
    "convergence": [{"step_s": 0.004, "error": 1e-3, "order": None}, {"step_s": 0.002, "error": 5e-4, "order": 1.0}],
    "convergence_case": "gust_H30", "convergence_passed": True, "realtime_factor": 12.5,
    "timing": {"case": "gust_H58", "simulated_s": 8.0, "step_s": 0.002, "repeat": 1, "split_cosim_s": 0.64,
               "coupled_cosim_s": 0.3, "in_process_rom_s": 0.02, "realtime_factor": 12.5,
               "coupled_realtime_factor": 26.7, "cosim_over_in_process": 32.0},
    "tolerances": {"split vs FOM": 0.02, "split vs coupled": 0.01},
    "passed": True,
}


def make_build(root: Path, summary: dict, extra: tuple[str, ...] = ()) -> Path:
    """A synthetic build folder: summary.json and every trace it names (with ``extra`` columns)."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "summary.json").write_text(json.dumps(summary, indent=1))
    for i, case in enumerate(summary.get("cases", [])):
        write_trace(root / case["reference"], extra=extra)
        for j, rel in enumerate(case.get("roms", {}).values()):
            write_trace(root / rel, scale=1.0 + 0.02 * (j + 1), phase=0.05 * (j + 1), extra=extra)
        for rel in (case.get("extra") or {}).values():
            write_trace(root / rel, scale=0.9, extra=extra)
    return root


def png_links(text: str) -> list[str]:
    return re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)


def assert_pngs(report_dir: Path, links: list[str]) -> None:
    for link in links:
        path = report_dir / link
        assert path.is_file(), link
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", link


@pytest.fixture(scope="module")
def full_report(tmp_path_factory) -> tuple[Path, str]:
    out = make_build(tmp_path_factory.mktemp("build"), SUMMARY)
    index = write_report(out)
    return index, index.read_text(encoding="utf-8")


def test_index_written_in_report_folder(full_report):
    index, _ = full_report
    assert index.name == "index.md" and index.parent.name == "report" and index.is_file()


def test_build_section(full_report):
    _, text = full_report
    assert "CRM-twin" in text and "coarse" in text
    assert "1234 fluid states" in text and "320 panels" in text
    assert "α = 2.345 deg" in text and "C_L = 0.512" in text and "180 kN" in text


def test_mode_table_collapses_pairs(full_report):
    _, text = full_report
    sp = [ln for ln in text.splitlines() if ln.startswith("| short period")]
    assert len(sp) == 1 and "-1.1 ± 1.6i" in sp[0] and "3.00e-09" in sp[0] and "w, theta" in sp[0]
    spiral = next(ln for ln in text.splitlines() if ln.startswith("| spiral"))
    assert "69.3 (double)" in spiral
    assert "total **72**" in text


def test_validation_table_and_verdict(full_report):
    _, text = full_report
    assert "| gust_H58 | ΔF_z | ROM (combined) | 0.4 | 0.2 | 1 | pass |" in text
    assert "| gust_H58 | ΔM_y | ROM (eigenmodes only) | 12 | 6 | 1 | **FAIL** |" in text
    assert "| fixed_gust_H58 | ΔF_z | ROM (POD only) | 0.2 | 0.1 | 1 | pass |" in text
    assert "**Verdict: FAIL** — 2 of 6 gated comparisons out of tolerance: gust_H58/Fz/emd, gust_H58/My/emd." in text


def test_reported_rows_do_not_gate(tmp_path):
    summary = copy.deepcopy(SUMMARY)
    for r in summary["validation"]["cases"]:
        r["gated"] = r["rom"] != "emd"
    summary["validation"]["passed"] = True
    summary["validation"]["gated"] = "combined and POD-only rows"
    summary["cases"] = summary["cases"][:1]
    text = write_report(make_build(tmp_path / "b", summary)).read_text(encoding="utf-8")
    assert "| gust_H58 | ΔF_z | ROM (eigenmodes only) | 12 | 6 | 1 | fail (reported, not gated) |" in text
    assert "**Verdict: PASS** — all 4 gated comparisons within tolerance. 2 reported (not gated)" in text
    assert "Gated rows: combined and POD-only rows." in text


def test_without_figures_the_report_keeps_its_tables_and_draws_nothing(tmp_path, full_report):
    summary = copy.deepcopy(SUMMARY)
    summary.setdefault("options", {})["report_figures"] = False
    text = write_report(make_build(tmp_path / "b", summary)).read_text(encoding="utf-8")
    assert png_links(text) == [] and list((tmp_path / "b" / "report").glob("*.png")) == []
    assert "Figures not drawn (build option report_figures = false)" in text
    _, full = full_report
    strip = lambda t: [ln for ln in t.splitlines() if ln.startswith("|")]    # noqa: E731 - every table row
    assert strip(text) == strip(full) and len(strip(full)) > 20


def test_pod_rom_and_cost_sections(full_report):
    _, text = full_report
    assert "**Modes kept:** 8 (coupled snapshots, 10 reduced frequencies" in text
    assert "| ROM (combined) | 20 |" in text and "| ROM (POD only) | 8 |" in text
    assert ("GustROM (the split system's aerodynamic ROM): 60 states projected, 30 after its balanced truncation "
            "(gust.w 6, gust.v 7, symmetric motion 9, antisymmetric motion 8).") in text
    assert "| ROM build, LFD solves | 92 | 80 |" in text
    assert "| build / one FOM run | 1.33 | 1.67 |" in text
    assert "| speed-up of a gust run (FOM / ROM) | 600 | – |" in text


def test_every_figure_exists_and_is_png(full_report):
    index, text = full_report
    links = png_links(text)
    assert {"pod_energy.png", "eigenvalues.png"} <= set(links)
    for case in SUMMARY["cases"]:
        assert f"case_{case['name']}.png" in links
    assert_pngs(index.parent, links)


def test_a_missing_section_or_trace_is_a_clear_error(tmp_path):
    summary = copy.deepcopy(SUMMARY)
    del summary["cost"]
    out = make_build(tmp_path / "a", summary)
    with pytest.raises(InputError, match=r"a/summary.json: missing field cost$"):
        write_report(out)
    summary = copy.deepcopy(SUMMARY)
    summary["cases"] = summary["cases"][:1]
    summary["cases"][0]["roms"]["pod"] = "rom/traces/absent.csv"     # named but not written
    out = make_build(tmp_path / "b", summary)
    (out / "rom/traces/absent.csv").unlink()
    with pytest.raises(InputError, match=r"summary.json: trace 'rom/traces/absent.csv' not found"):
        write_report(out)
    with pytest.raises(InputError, match=r"c/summary.json not found"):
        write_report(tmp_path / "c")


def test_fmu_section_until_and_after_validate(full_report, tmp_path):
    _, text = full_report
    assert "_FMU validation: not available (run `gustrom validate OUT` (or `gustrom demo`))._" in text
    out = make_build(tmp_path / "b", dict(SUMMARY, cases=SUMMARY["cases"][:1]))
    (out / "validation.json").write_text(json.dumps(VALIDATION))
    text = write_report(out).read_text(encoding="utf-8")
    assert "| gust_H58 | split vs FOM | Δn_z | 0.5 | 0.25 | 1.50 | 2 | pass |" in text
    assert "| gust_H58 | split vs coupled | ΔM_y | 3 | 1.5 | 0.00 | 1 | fail (reported, not gated) |" in text
    assert "**Verdict: PASS** (0 gated comparison(s) out of tolerance)." in text
    assert "| 4 | 1.000e-03 | – |" in text and "| 2 | 5.000e-04 | 1.00 |" in text


def test_paths_outside_the_build_are_not_read(tmp_path):
    write_trace(tmp_path / "outside.csv")
    summary = copy.deepcopy(SUMMARY)
    summary["cases"] = [{"name": "c", "title": "c", "kind": "gust", "reference": "../outside.csv"}]
    out = make_build(tmp_path / "b", {})
    (out / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(InputError, match=r"trace '../outside.csv' lies outside the build folder"):
        write_report(out)
    assert not (out / "report" / "case_c.png").exists()


def test_read_trace_and_formatting(tmp_path):
    write_trace(tmp_path / "t.csv")
    cols, units = read_trace(tmp_path / "t.csv")
    assert cols["time"].shape == (50,) and units["My"] == "N m" and units["gaf1"] == "N/kg^0.5"
    assert fmt(12345) == "12345" and fmt(0.0123456) == "0.0123" and fmt(None) == "–"
    assert fmt(float("inf")) == "∞" and fmt_complex(-1.0, 2.0) == "-1 + 2i" and fmt_complex(0.5, 0.0) == "0.5"


def test_station_load_rows_are_one_row_per_case_and_rom(tmp_path):
    summary = copy.deepcopy(SUMMARY)
    station = [dict(r, quantity=q, peak_rel_error=e, nrmse=e / 2) for r, q, e in
               zip(rows("gust_H58", "combined", 0.0, True), ("wing_root.shear", "wing_root.bending"), (0.003, 0.005))]
    summary["validation"]["cases"] = rows("gust_H58", "combined", 0.004, True) + station
    summary["validation"]["passed"] = True
    summary["cases"] = summary["cases"][:1]
    text = write_report(make_build(tmp_path / "b", summary)).read_text(encoding="utf-8")
    assert "| gust_H58 | 2 station loads (worst wing_root.bending) | ROM (combined) | 0.5 | 0.25 | 1 | pass |" in text
    assert "wing_root.shear" not in text
    assert "**Verdict: PASS** — all 4 gated comparisons within tolerance." in text


def test_monitoring_stations_table_and_figures(tmp_path):
    summary = copy.deepcopy(SUMMARY)
    comps = ["F_chord", "F_span", "shear", "bending", "torque", "M_normal"]
    summary["fom"]["stations"] = [
        {"name": n, "surface": sf, "axes": "local", "components": comps, "mass_outboard_kg": m,
         "trim": [0.0, 0.0, 4.78e5, 5.69e6, -2.66e6, 0.0]} for n, sf, m in
        (("wing_root", "wing", 52500.0), ("vtail_root", "vtail", 2600.0))]
    summary["cases"] = summary["cases"][:2]
    extra = tuple(f"{n}.{c} [{'N' if k < 3 else 'N.m'}]" for n in ("wing_root", "vtail_root")
                  for k, c in enumerate(comps))
    index = write_report(make_build(tmp_path / "b", summary, extra))
    text = index.read_text(encoding="utf-8")
    assert "## Monitoring stations" in text
    assert "| wing_root | wing | local | 52.5 | 478 | 5690 | -2660 |" in text
    links = [link for link in png_links(text) if link.startswith("stations_")]
    assert links == [f"stations_{c['name']}.png" for c in summary["cases"]]
    assert_pngs(index.parent, links)


def test_no_station_section_without_stations(full_report):
    _, text = full_report
    assert "## Monitoring stations" not in text and "stations_" not in text
