"""`gustrom validate` on a coarse build: every tolerance, the JSON document, figures, report, exit codes."""
from __future__ import annotations

import json

import pytest

from gustrom.builder.pipeline.documents import ValidationDocument
from gustrom.builder.pipeline.output import read_manifest
from gustrom.cli import main
from gustrom.harness import validate as hv
from gustrom.core.errors import InputError
from gustrom.harness.system import GustSystem

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def validated(coarse_build):
    out = coarse_build[0]
    return out, hv.run_validation(out)


def test_all_tolerances_hold_on_the_coarse_build(validated) -> None:
    _, doc = validated
    failed = [(r.case, r.comparison, r.quantity) for r in doc.cases if r.gated and not r.passed]
    assert not failed and doc.passed
    comparisons = {r.comparison for r in doc.cases}
    assert comparisons == set(hv.TOLERANCES) == {
        "split vs FOM", "coupled vs FOM", "split vs coupled", "SSP (fmpy) vs harness", "SSP (libcosim) vs harness",
        *(f"{s}: {m} vs fmpy" for s in ("split", "coupled") for m in ("compiled", "libcosim")),
        *(f"{s} vs FOM ({m})" for s in ("split", "coupled") for m in ("compiled", "libcosim"))}
    assert doc.fmus == "native" and doc.masters == ["fmpy", "compiled", "libcosim"]
    cases = {r.case for r in doc.cases}
    assert {"initial_pitch", "gust_H9", "gust_H30", "gust_H58", "gust_H80", "gust_H107"} <= cases
    for r in doc.cases:
        assert r.tolerance == hv.TOLERANCES[r.comparison]
        assert r.passed == (r.nrmse <= r.tolerance and r.peak_rel_error <= r.tolerance)


def test_the_von_karman_co_simulations_are_part_of_the_validation(validated) -> None:
    """Both turbulence directions of the build, co-simulated (seed 7, 600 s): every excited load's RMS within its
    statistical tolerance of Ā·σ, the station loads among them, and the verdict in the document's."""
    out, doc = validated
    runs = {t.direction: t for t in doc.turbulence}
    assert set(runs) == {"vertical", "lateral"} and all(t.passed for t in doc.turbulence)
    assert {"Fz", "My", "wing_root.bending"} <= {r.quantity for r in runs["vertical"].rows}
    assert {"Fy", "Mz", "vtail_root.bending"} <= {r.quantity for r in runs["lateral"].rows}
    assert all(t.seed == hv.TURBULENCE_SEED and t.t_end == hv.TURBULENCE_T_END for t in doc.turbulence)
    again = ValidationDocument.read(out / ValidationDocument.FILE_NAME)
    assert again.turbulence == doc.turbulence
    assert "time domain: lateral von Karman turbulence" in hv.format_table(doc)


def test_both_systems_are_gated_on_the_monitoring_station_loads(validated) -> None:
    _, doc = validated
    wing = {f"wing_{s}.{c}" for s in ("root", "25", "50", "75") for c in ("shear", "bending", "torque")}
    for system, tolerance in (("split", 0.02), ("coupled", 0.01)):
        for case in ("initial_pitch", "gust_H9", "gust_H58", "gust_H107"):
            rows = [r for r in doc.cases if r.case == case and r.comparison == f"{system} vs FOM" and "." in r.quantity]
            assert wing <= {r.quantity for r in rows} and "vtail_root.shear" not in {r.quantity for r in rows}
            assert all(r.gated and r.passed and r.tolerance == tolerance for r in rows), (system, case)
        worst = max((r for r in doc.cases if r.comparison == f"{system} vs FOM" and "." in r.quantity and r.gated),
                    key=lambda r: max(r.peak_rel_error, r.nrmse))
        print(f"\n{system} vs FOM, station loads: worst {worst.case}/{worst.quantity} peak "
              f"{100 * worst.peak_rel_error:.3f} %, NRMSE {100 * worst.nrmse:.3f} %")


def test_json_document_has_the_documented_fields(validated) -> None:
    out, doc = validated
    on_disk = json.loads((out / "validation.json").read_text())
    assert ValidationDocument.read(out / "validation.json") == doc and on_disk["schema_version"] == 1
    for r in on_disk["cases"]:
        assert set(r) == {"case", "comparison", "quantity", "nrmse", "peak_rel_error", "peak_time_shift_s",
                          "tolerance", "gated", "passed"}
    assert len(on_disk["convergence"]) >= 4 and all(set(c) == {"step_s", "error", "order"} for c in on_disk["convergence"])
    assert on_disk["realtime_factor"] > 0 and {"timing", "tolerances", "passed"} <= set(on_disk)
    listed = set(read_manifest(out).files)
    assert {"validation.json", "report/fmu_convergence.png", "report/fmu_gust_H9.png", "system.ssp"} <= listed


def test_convergence_is_first_order(validated) -> None:
    _, doc = validated
    conv = doc.convergence
    errors = [c.error for c in conv]
    assert errors == sorted(errors, reverse=True)
    assert all(0.8 <= c.order <= 1.6 for c in conv[1:]), conv


def test_figures_report_and_ssp(validated) -> None:
    out, doc = validated
    report = (out / "report" / "index.md").read_text()
    assert "## FMUs co-simulated against the FOM" in report and "**Verdict: PASS**" in report
    for direction in ("vertical", "lateral"):
        assert f"### Continuous turbulence in the time domain ({direction};" in report
    for case in {r.case for r in doc.cases}:
        assert (out / "report" / f"fmu_{case}.png").is_file()
    assert (out / "report" / "fmu_convergence.png").is_file()
    from gustrom.builder.export.ssp import read_ssp
    info = read_ssp(out / "system.ssp")
    assert set(info.components) == {"GustGenerator", "GustROM", "FlightDynamics6DOF"}


def test_cli_exit_codes(coarse_build, monkeypatch, capsys) -> None:
    """Exit 1 for a missed tolerance (a failing document, no co-simulation), 2 for a folder that is no build."""
    out = coarse_build[0]
    failing = ValidationDocument.from_json(json.dumps(FAILING), "test")
    monkeypatch.setattr(hv, "run_validation", lambda *_a, **_k: failing)
    assert main(["validate", str(out), "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["passed"] is False
    assert main(["validate", str(out)]) == 1
    table = capsys.readouterr().out
    assert "FAIL" in table and "(not gated)" in table and "TOLERANCES MISSED" in table
    monkeypatch.undo()
    assert main(["validate", str(out / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gustrom validate: error: ") and "summary.json not found" in err and err.count("\n") == 1


def test_validate_refuses_a_folder_without_the_marker(tmp_path) -> None:
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(InputError, match="is not a gustrom build folder"):
        GustSystem(tmp_path)


ROW = {"case": "gust_H9", "comparison": "split vs FOM", "quantity": "Fz", "nrmse": 0.5, "peak_rel_error": 0.5,
       "peak_time_shift_s": 0.0, "tolerance": 0.02, "gated": True, "passed": False}
FAILING = {"schema_version": 1, "cases": [ROW, {**ROW, "gated": False, "comparison": "split vs coupled"}],
           "convergence": [], "realtime_factor": 1.0,
           "timing": {"case": "gust_H9", "simulated_s": 3.0, "step_s": 0.002, "repeat": 1, "split_cosim_s": 3.0,
                      "coupled_cosim_s": 1.0, "in_process_rom_s": 0.1, "realtime_factor": 1.0,
                      "coupled_realtime_factor": 3.0, "cosim_over_in_process": 30.0},
           "tolerances": {"split vs FOM": 0.02}, "passed": False}


def test_the_pythonfmu_set_validates_under_fmpy_alone(coarse_build, tmp_path) -> None:
    import shutil
    out = tmp_path / "out"
    shutil.copytree(coarse_build[0], out)
    doc = hv.run_validation(out, convergence=False, plots=False, fmus="python")
    assert doc.passed and doc.fmus == "python" and doc.masters == ["fmpy"]
    assert [t.direction for t in doc.turbulence] == ["vertical", "lateral"] and all(t.passed for t in doc.turbulence)
    assert {r.comparison for r in doc.cases} == {"split vs FOM", "coupled vs FOM", "split vs coupled",
                                                 "SSP (fmpy) vs harness", "SSP (libcosim) vs harness"}
    with pytest.raises(InputError, match="masters beside fmpy must be among"):
        hv.run_validation(out, convergence=False, plots=False, masters=["dymola"])
