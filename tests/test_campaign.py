"""`gustrom campaign` (builder/pipeline/campaign.py): the merged envelope, the folder rules, failing points, re-runs
and (slow) a two-point coarse campaign on a LocalCluster of two workers."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from gustrom.builder.pipeline.campaign import check_campaign_out, run_campaign
from gustrom.builder.pipeline.campaign_document import DONE, FAILED, REFUSED, CampaignDocument, PointOutcome
from gustrom.builder.pipeline.campaign_envelope import FIELDS, envelope_csv, merge_envelopes
from gustrom.builder.pipeline.output import MARKER, read_manifest, write_manifest
from gustrom.builder.pipeline.sweep import EnvelopeRow, SweepDocument
from gustrom.cli import EXIT_INPUT, main
from gustrom.core.atmosphere import isa
from gustrom.core.errors import InputError

pytest.importorskip("distributed")


def row(q: str, one_g: float, hi: float, lo: float, h_hi: float = 58.0, h_lo: float = 9.0) -> EnvelopeRow:
    return EnvelopeRow(quantity=q, unit="N.m", one_g=one_g, excited=True, maximum=hi, max_direction="vertical",
                       max_sense="up", max_H_m=h_hi, max_time_s=1.0, minimum=lo, min_direction="lateral",
                       min_sense="-y", min_H_m=h_lo, min_time_s=2.0)


def outcome(name: str, rows: list[EnvelopeRow], status: str = DONE) -> PointOutcome:
    flight, mass = name.split("/")
    return PointOutcome(name=name, flight_point=flight, mass_case=mass, key="k" + name, status=status, envelope=rows)


# ----------------------------------------------------------------------------- the merged envelope
def test_the_merge_takes_the_largest_maximum_and_smallest_minimum_and_names_their_points():
    points = [outcome("a/heavy", [row("M", 10.0, 15.0, 5.0, h_hi=30.0), row("T", 1.0, 2.0, 0.5)]),
              outcome("b/heavy", [row("M", 12.0, 14.0, 4.0, h_lo=107.0), row("T", 1.0, 3.0, 0.7)]),
              outcome("c/light", [row("M", 99.0, 999.0, -999.0)], status=FAILED)]
    merged = {r.quantity: r for r in merge_envelopes(points)}
    m, t = merged["M"], merged["T"]
    assert (m.maximum, m.max_point, m.max_H_m, m.max_flight_point, m.max_mass_case) == (15.0, "a/heavy", 30.0, "a", "heavy")
    assert (m.minimum, m.min_point, m.min_H_m, m.min_direction, m.min_sense) == (4.0, "b/heavy", 107.0, "lateral", "-y")
    assert (t.maximum, t.max_point, t.minimum, t.min_point) == (3.0, "b/heavy", 0.5, "a/heavy")
    table = list(csv.DictReader(io.StringIO(envelope_csv(list(merged.values())))))
    assert list(table[0]) == list(FIELDS) and float(table[0]["maximum"]) == 15.0 and table[0]["max_point"] == "a/heavy"


def test_the_merge_refuses_a_load_whose_unit_differs_between_points():
    other = row("M", 1.0, 2.0, 0.0)
    other.unit = "N"
    with pytest.raises(ValueError, match="M: unit N at b/x"):
        merge_envelopes([outcome("a/x", [row("M", 1.0, 2.0, 0.0)]), outcome("b/x", [other])])


# ----------------------------------------------------------------------------- the folder
def test_out_must_be_new_or_a_campaign_folder_holding_only_gustroms_files(tmp_path):
    check_campaign_out(tmp_path / "new")
    with pytest.raises(InputError, match="does not exist"):
        check_campaign_out(tmp_path / "no" / "new")
    user = tmp_path / "user"
    user.mkdir()
    (user / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not a gustrom build folder"):
        check_campaign_out(user)
    build = tmp_path / "build"
    build.mkdir()
    write_manifest(build, [])
    with pytest.raises(InputError, match="a gustrom build folder, not a campaign folder"):
        check_campaign_out(build)
    camp = tmp_path / "camp"
    (camp / "points" / "f" / "m").mkdir(parents=True)
    write_manifest(camp, [CampaignDocument.FILE_NAME])
    write_manifest(camp / "points" / "f" / "m", ["x"])
    (camp / "points" / "f" / "m" / "x").write_text("a build's file")
    check_campaign_out(camp)                         # a point's build folder is its own
    (camp / "points" / "f" / "stray.txt").write_text("mine")
    with pytest.raises(InputError, match=r"holds files gustrom did not write \(points/f/stray.txt\)"):
        check_campaign_out(camp)
    assert (camp / "points" / "f" / "stray.txt").read_text() == "mine"


IMPOSSIBLE = """
preset = "coarse"
[build]
nonlinear = false
[[flight_point]]
name = "slow_high"
mach = 0.3
altitude = 12000.0
[[flight_point]]
name = "supersonic"
mach = 1.2
altitude = 12000.0
"""


def test_impossible_points_fail_alone_with_their_reason_and_a_rerun_computes_nothing(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(IMPOSSIBLE)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers", "1"]) == EXIT_INPUT
    doc = CampaignDocument.read(out / "campaign.json")
    slow, fast = doc.points
    assert (slow.status, fast.status) == (FAILED, REFUSED) and slow.input_error and not slow.cached
    assert "no trim in range" in slow.reason and "flight.mach: must satisfy 0 <= mach < 1" in fast.reason
    assert doc.envelope == [] and doc.timing.computed == 1 and not doc.passed
    text = capsys.readouterr().out
    assert "no point finished: no envelope" in text and "1 failed, 1 refused" in text
    manifest = read_manifest(out)
    assert {"campaign.json", "envelope.csv", "points.csv", "index.md"} <= set(manifest.files)
    before = (out / "campaign.json").stat().st_mtime_ns
    again = run_campaign(path, out, workers=1)
    assert again.timing.computed == 0 and again.timing.cached == 1 and again.scheduler.startswith("none")
    assert again.points[0].cached and again.points[0].reason == slow.reason
    assert (out / "campaign.json").stat().st_mtime_ns > before           # the documents are rewritten...
    assert not (out / "points" / "slow_high" / "nominal").exists()      # ...no point was built


# ----------------------------------------------------------------------------- two coarse points (slow)
TWO_POINTS = """
preset = "coarse"
[build]
nonlinear = false
[sweep]
h_count = 20
[[flight_point]]
name = "cruise"
mach = 0.85
altitude = 10000.0
[[flight_point]]
name = "lower"
mach = 0.80
altitude = 9000.0
[[flight_point]]
name = "no_trim"
mach = 0.3
altitude = 12000.0
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """The two-point coarse campaign (and one impossible point) on a LocalCluster of two workers, run twice."""
    tmp = tmp_path_factory.mktemp("campaign")
    path = tmp / "two.toml"
    path.write_text(TWO_POINTS)
    out = tmp / "out"
    first = run_campaign(path, out, workers=2)
    stamps = {p: p.stat().st_mtime_ns for p in (out / "points").rglob("*") if p.is_file()}
    second = run_campaign(path, out, workers=2)
    return out, first, second, stamps


@pytest.mark.slow
def test_both_points_finish_on_two_workers_and_the_impossible_one_fails_alone(campaign):
    out, first, _, _ = campaign
    cruise, lower, no_trim = first.points
    assert (cruise.status, lower.status, no_trim.status) == (DONE, DONE, FAILED)
    assert "no trim in range" in no_trim.reason and no_trim.input_error
    assert first.scheduler == "LocalCluster of 2 worker processes" and first.timing.computed == 3
    assert {cruise.worker, lower.worker} == {"0", "1"}              # the two builds ran side by side
    assert cruise.checks_passed and lower.checks_passed
    assert not first.passed                                  # a point failed


@pytest.mark.slow
def test_each_point_flies_its_own_flight_condition(campaign):
    """Trim lift balances the weight at each point's dynamic pressure: C_L q S = m g within the thrust and tail
    share (2 %), and C_L goes as 1/q from point to point (same mass) within 0.5 %."""
    out, first, _, _ = campaign
    cl, q_of = {}, {}
    for p in first.points[:2]:
        summary = json.loads((out / p.folder / "summary.json").read_text())
        rho = isa(p.altitude_m).density
        q = 0.5 * rho * summary["fom"]["speed_m_s"] ** 2
        assert summary["fom"]["speed_m_s"] == pytest.approx(p.mach * isa(p.altitude_m).speed_of_sound, rel=1e-9)
        cl[p.flight_point], q_of[p.flight_point] = summary["fom"]["trim"]["CL"], q
        s_ref = 383.7
        assert cl[p.flight_point] * q * s_ref == pytest.approx(p.mass_kg * 9.80665, rel=0.02)
    assert cl["lower"] / cl["cruise"] == pytest.approx(q_of["cruise"] / q_of["lower"], rel=0.005)


@pytest.mark.slow
def test_the_merged_envelope_is_the_extreme_of_the_points_sweeps(campaign):
    out, first, _, _ = campaign
    sweeps = {p.name: SweepDocument.read(out / p.folder / "sweep" / "sweep.json") for p in first.points[:2]}
    assert all(s.passed for s in sweeps.values())            # ROM against FOM spot checks within 1 % at each point
    loads = [r.quantity for r in first.envelope]
    assert "wing_root.bending" in loads and "load_factor" in loads and len(loads) == len(sweeps["cruise/nominal"].envelope)
    for r in first.envelope:
        rows = {n: next(e for e in s.envelope if e.quantity == r.quantity) for n, s in sweeps.items()}
        best = max(rows, key=lambda n: rows[n].maximum)
        assert (r.maximum, r.max_point, r.max_H_m) == (rows[best].maximum, best, rows[best].max_H_m)
        worst = min(rows, key=lambda n: rows[n].minimum)
        assert (r.minimum, r.min_point, r.min_direction) == (rows[worst].minimum, worst, rows[worst].min_direction)
    table = list(csv.DictReader((out / "envelope.csv").open()))
    assert [t["quantity"] for t in table] == loads
    assert np.allclose([float(t["maximum"]) for t in table], [r.maximum for r in first.envelope], rtol=1e-11)
    for name in ("criticality.png", "envelope_points.png", "index.md", "points.csv"):
        assert (out / name).is_file()
    assert "cruise/nominal" in (out / "index.md").read_text()


@pytest.mark.slow
def test_the_rerun_recomputes_nothing(campaign):
    out, first, second, stamps = campaign
    assert second.timing.computed == 0 and second.timing.cached == 3
    assert [p.cached for p in second.points] == [True, True, True]
    assert [r.maximum for r in second.envelope] == [r.maximum for r in first.envelope]
    after = {p: p.stat().st_mtime_ns for p in (out / "points").rglob("*") if p.is_file()}
    assert after == stamps                                   # no file of any point was touched
    assert MARKER in {p.name for p in (out / "points" / "cruise" / "nominal").iterdir()}


def test_bad_options_are_refused_before_anything_is_written(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(IMPOSSIBLE)
    for argv, message in ((["--workers", "0"], "--workers must be a whole number >= 1, got 0"),
                          ([], "campaign file not found")):
        target = str(path) if argv else str(tmp_path / "missing.toml")
        assert main(["campaign", target, "--out", str(tmp_path / "out"), *argv]) == EXIT_INPUT
        assert message in capsys.readouterr().err
        assert not (tmp_path / "out").exists()


def test_a_running_scheduler_takes_the_tasks_and_an_unreachable_one_is_named(tmp_path, capsys):
    from distributed import LocalCluster
    path = tmp_path / "c.toml"
    path.write_text(IMPOSSIBLE)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        doc = run_campaign(path, tmp_path / "out", scheduler=cluster.scheduler_address)
        assert cluster.scheduler_address.startswith("tcp://")
    assert doc.scheduler == cluster.scheduler_address and doc.timing.computed == 1
    assert "no trim in range" in doc.points[0].reason
    assert main(["campaign", str(path), "--out", str(tmp_path / "other"), "--scheduler", "tcp://127.0.0.1:9"]) \
        == EXIT_INPUT
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err
    assert not (tmp_path / "other").exists()
