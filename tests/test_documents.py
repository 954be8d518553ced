"""Typed build documents (builder/pipeline/documents.py) and the output-folder helpers (output.py)."""
from __future__ import annotations

import copy
import json
import os
import signal

import pytest

from gustrom.builder.pipeline.documents import BuildManifest, BuildSummary, ComparisonRow, ValidationDocument
from gustrom.builder.pipeline.output import deferred_interrupt, read_manifest, write_atomic, write_manifest
from gustrom.core.errors import InputError

from test_report import SUMMARY, VALIDATION


def test_summary_round_trip_keeps_the_documented_fields():
    s = BuildSummary.from_json(json.dumps(SUMMARY), "summary.json")
    assert s.fom.n_fluid == 1234 and s.pod.n_modes == 8 and s.rom.n_states == 28
    assert s.identification.modes[0].name == "short period" and s.cost.lfd_solves == 92
    assert s.rom.variants["combined"].eigenvalues[0] == complex(-1.0, 1.5)
    assert s.cases[1].H_m is None and s.cases[0].extra == {}
    assert isinstance(s.validation.cases[0], ComparisonRow) and s.validation.cases[0].rom == "combined"
    again = json.loads(s.to_json())
    expected = copy.deepcopy(SUMMARY)
    for c in expected["cases"]:                        # defaults are written out
        c.setdefault("extra", {})
        for key in ("H_m", "amplitude_m_s", "gust_front_s"):
            c.setdefault(key, None)
        c.setdefault("initial", {})
        c.setdefault("direction", "vertical")
    for m in expected["identification"]["modes"]:
        m.setdefault("residual", None)
    expected["identification"].update(bi_orthonormality_error_raw=None, origin_block_invariance=None)
    expected["fom"].setdefault("stations", [])
    if "fmu_sets" in expected:
        expected["fmu_sets"].setdefault("written", True)
    assert again == expected
    assert BuildSummary.from_json(s.to_json(), "again") == s


def test_summary_keeps_the_monitoring_stations_and_their_trim_loads():
    data = copy.deepcopy(SUMMARY)
    data["fom"]["stations"] = [{"name": "wing_root", "surface": "wing", "axes": "local",
                                "components": ["F_chord", "F_span", "shear", "bending", "torque", "M_normal"],
                                "mass_outboard_kg": 52500.0, "trim": [1.0, 2.0, 4.78e5, 5.69e6, -2.66e6, 3.0]}]
    s = BuildSummary.from_json(json.dumps(data), "summary.json")
    assert s.fom.stations[0].trim[3] == 5.69e6 and s.fom.stations[0].components[2] == "shear"
    assert json.loads(s.to_json())["fom"]["stations"] == data["fom"]["stations"]


def test_validation_round_trip_and_row_keys():
    doc = ValidationDocument.from_json(json.dumps(VALIDATION), "validation.json")
    assert doc.cases[1].verdict == "(not gated)" and doc.cases[0].verdict == "ok"
    assert doc.convergence[0].order is None and doc.timing.realtime_factor == 12.5
    on_disk = json.loads(doc.to_json())
    assert on_disk == {**VALIDATION, "turbulence": []}  # no rom/from_s keys in validation.json rows; no turbulence run
    assert ValidationDocument.from_json(doc.to_json(), "x") == doc


@pytest.mark.parametrize("text, message", [
    ('{"schema_version": 1,\n "fom": }', r"s\.json: not valid JSON \(line 2 column 9: Expecting value\)"),
    ("[1, 2]", r"s\.json: not a JSON object"),
    ("{}", r"s\.json: no schema_version \(written by an older gustrom\); this gustrom reads schema_version 1"),
    ('{"schema_version": 7}', r"s\.json: schema_version 7; this gustrom reads schema_version 1: rebuild"),
])
def test_unreadable_documents_name_the_file(text, message):
    with pytest.raises(InputError, match=message):
        BuildSummary.from_json(text, "s.json")


def test_a_wrong_field_is_named_with_its_path():
    bad = copy.deepcopy(SUMMARY)
    bad["fom"]["n_fluid"] = "many"
    with pytest.raises(InputError, match=r'^s\.json: fom\.n_fluid: expected an integer, got "many"$'):
        BuildSummary.from_json(json.dumps(bad), "s.json")
    bad = copy.deepcopy(SUMMARY)
    del bad["validation"]["cases"][2]["passed"]
    with pytest.raises(InputError, match=r"^s\.json: missing field validation\.cases\[2\]\.passed$"):
        BuildSummary.from_json(json.dumps(bad), "s.json")
    bad = copy.deepcopy(SUMMARY)
    bad["rom"]["variants"]["emd"]["eigenvalues"][0] = [1, 2]
    with pytest.raises(InputError, match=r"rom\.variants\.emd\.eigenvalues\[0\]: expected a complex number"):
        BuildSummary.from_json(json.dumps(bad), "s.json")


def test_read_names_a_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"validation\.json not found"):
        ValidationDocument.read(tmp_path / "validation.json")


def test_manifest_marks_a_folder(tmp_path):
    with pytest.raises(InputError, match="not a gustrom build folder"):
        read_manifest(tmp_path)
    write_manifest(tmp_path, ["b.csv", "a.csv", "a.csv"])
    m = read_manifest(tmp_path)
    assert m.files == ["a.csv", "b.csv"] and m.tool == "gustrom" and isinstance(m, BuildManifest)
    (tmp_path / ".gustrom-build.json").write_text('{"schema_version": 1, "tool": "other", "version": "1"}')
    with pytest.raises(InputError, match="written by 'other'"):
        read_manifest(tmp_path)


def test_write_atomic_leaves_the_old_file_on_failure(tmp_path):
    path = tmp_path / "v.json"
    path.write_text("old")

    def half(tmp):
        tmp.write_text("half")
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, half)
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["v.json"]
    write_atomic(path, lambda tmp: tmp.write_text("new"))
    assert path.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["v.json"]


def test_ctrl_c_is_held_back_until_the_block_ends():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            os.kill(os.getpid(), signal.SIGINT)
            done.append("swap finished")
    assert done == ["swap finished"]
