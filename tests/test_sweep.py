"""`gustrom sweep`: the CS-25.341(a) discrete-gust sweep of a build through its ROM (builder/pipeline/sweep.py)."""
from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

from gustrom.builder.fom.gust_field import TravellingGust, one_minus_cosine
from gustrom.builder.pipeline.cases import GUST_H, LINEAR_AMPLITUDE
from gustrom.builder.pipeline.output import foreign_files, read_manifest
from gustrom.builder.pipeline.sweep import SweepDocument, design_velocities, envelope, extremes, gradients, \
    rom_increments, run_values, spot_gradients
from gustrom.builder.pipeline.sweep_folder import run_sweep
from gustrom.cli import main
from gustrom.harness.benchmark_sweep import measure
from gustrom.core.errors import InputError
from gustrom.core.linear_model import LinearModel
from gustrom.core.signals import Signal, gust_inputs
from gustrom.core.trace import read_csv

SPEED = 230.0      # m/s


# ----------------------------------------------------------------------------- gradients and design velocities
def test_gradients_span_9_to_107_m_equally_with_both_ends_and_refuse_fewer_than_20():
    h = gradients(20)
    assert h.size == 20 and h[0] == 9.0 and h[-1] == 107.0
    assert np.diff(h) == pytest.approx(np.full(19, 98.0 / 19), rel=1e-12)
    for bad in (19, 0, 101, 25.0, True):
        with pytest.raises(InputError, match=r"--H-count must be a whole number from 20 to 100"):
            gradients(bad)


def test_design_velocity_is_u_ref_fg_at_107_m_and_goes_with_h_to_the_sixth():
    # sea level: TAS = EAS (to the 1e-8 of the ISA constants); CS-25.341(a)(5): U_ref = 17.07 m/s, U_ds = U_ref F_g (H/107)^(1/6)
    u = design_velocities(np.array([9.0, 58.0, 107.0]), 0.8, 0.0)
    assert u == pytest.approx(17.07 * 0.8 * (np.array([9.0, 58.0, 107.0]) / 107.0) ** (1 / 6), rel=1e-7)
    # 4572 m: U_ref = 13.41 m/s EAS, TAS = EAS / sqrt(sigma), ISA troposphere sigma = (T/T0)^(g0/(R L) - 1)
    sigma = ((288.15 - 0.0065 * 4572.0) / 288.15) ** (9.80665 / (287.05287 * 0.0065) - 1.0)
    assert design_velocities(np.array([107.0]), 1.0, 4572.0)[0] == pytest.approx(13.41 / np.sqrt(sigma), rel=1e-6)
    with pytest.raises(InputError, match="outside the CS-25 range"):
        design_velocities(np.array([9.0]), 1.0, 20000.0)


def test_spot_checks_take_three_grid_gradients_near_the_quartiles_that_are_not_build_cases():
    for count in (20, 25, 99):
        grid = gradients(count)
        spots = spot_gradients(grid)
        assert len(set(spots)) == 3 and all(np.any(grid == h) for h in spots)
        assert not any(np.isclose(h, GUST_H, atol=1e-9).any() for h in spots)
    assert spot_gradients(gradients(25)) == pytest.approx([33.5, 58.0 + 98.0 / 24, 82.5])   # 58 m is a build case


# ----------------------------------------------------------------------------- the ROM runs
def _model(directions: tuple[str, ...], x: np.ndarray, seed: int = 3) -> LinearModel:
    """A random stable ROM taking the gust at stations ``x``: 5 states, outputs Fz and one station load."""
    rng = np.random.default_rng(seed)
    inputs, rates = [], []
    for d in directions:
        v, r = gust_inputs(d, x.size)
        inputs += v
        rates += r
    r, m = 5, len(inputs)
    A = -np.diag([0.5, 2.0, 4.0, 9.0, 20.0]) + 0.3 * rng.standard_normal((r, r))
    outputs = (Signal("Fz", "N", "test"), Signal("gaf1", "N/kg^0.5", "not a sweep load"),
               Signal("wing.shear", "N", "test station"))
    return LinearModel(A, rng.standard_normal((r, m)), 0.01 * rng.standard_normal((r, m)),
                       rng.standard_normal((3, r)), rng.standard_normal((3, m)), 0.01 * rng.standard_normal((3, m)),
                       inputs, rates, outputs, extras={"station_x": x})


def test_rom_runs_of_all_gradients_at_once_equal_the_models_own_rate_hold_run_of_each():
    x = np.array([12.0, 3.0, -1.5, -20.0])
    model = _model(("vertical", "lateral"), x)
    time_s = 0.004 * np.arange(700)
    grads, U, t_start = np.array([9.0, 40.0, 107.0]), np.array([10.0, 12.0, 14.0]), 0.05
    for direction, sign, first in (("vertical", -1.0, 0), ("lateral", 1.0, 4)):
        y = rom_increments(model, direction, ["Fz", "wing.shear"], grads, U, SPEED, t_start, time_s)
        for j, h in enumerate(grads):       # the other way: the builder's travelling gust, one run at a time
            gust = TravellingGust(one_minus_cosine(h, U[j], upward=False), x, SPEED, t_start)
            u, u_dot = np.zeros((2, time_s.size, len(model.inputs)))
            for n, t in enumerate(time_s):
                u[n, first:first + 4], u_dot[n, first:first + 4] = (sign * a for a in gust(t))
            ref = model.simulate(u, u_dot, 0.004, hold="rate")
            for k, q in enumerate(("Fz", "wing.shear")):
                peak = np.abs(ref.columns[q]).max()
                assert peak > 0 and np.abs(y[:, k, j] - ref.columns[q]).max() <= 1e-12 * peak


def test_a_direction_the_rom_does_not_take_is_refused_by_name():
    model = _model(("vertical",), np.array([1.0, -1.0]))
    with pytest.raises(InputError, match=r"no lateral gust inputs"):
        rom_increments(model, "lateral", ["Fz"], np.array([9.0]), np.array([1.0]), SPEED, 0.0, np.arange(3.0))


def test_the_envelope_takes_both_senses_and_names_the_critical_gust():
    time_s = np.array([0.0, 0.1, 0.2])
    inc = np.zeros((3, 2, 2))                       # (t, load, H); load 1 is a symmetry zero of load 0's unit
    inc[:, 0, 0], inc[:, 0, 1] = [0.0, 2.0, -1.0], [0.0, 1.0, -3.0]
    inc[:, 1, :] = 1e-12
    ext = {"vertical": extremes(inc)}
    one_g = np.array([10.0, 0.0])
    high, low = run_values(one_g, ext["vertical"], -1.0)
    assert high[0].tolist() == [11.0, 13.0] and low[0].tolist() == [8.0, 9.0]
    rows = envelope(["Fz", "Fy"], ["N", "N"], one_g, ext, np.array([9.0, 50.0]), time_s)
    r = rows[0]
    assert (r.maximum, r.max_direction, r.max_sense, r.max_H_m, r.max_time_s) == (13.0, "vertical", "down", 50.0, 0.2)
    assert (r.minimum, r.min_sense, r.min_H_m, r.min_time_s) == (7.0, "up", 50.0, 0.2)
    assert r.excited and not rows[1].excited


# ----------------------------------------------------------------------------- the command line
def _error_line(capsys) -> str:
    return capsys.readouterr().err.strip().splitlines()[-1]


def test_sweep_refuses_a_folder_that_is_no_build_and_a_bad_count_before_any_work(tmp_path, capsys):
    assert main(["sweep", str(tmp_path)]) == 2
    assert "is not a gustrom build folder" in _error_line(capsys)
    assert main(["sweep", str(tmp_path / "missing")]) == 2
    assert "is not a folder" in _error_line(capsys)
    assert main(["sweep", str(tmp_path), "--H-count", "12"]) == 2
    assert "--H-count must be a whole number from 20 to 100, got 12" in _error_line(capsys)
    assert main(["sweep", str(tmp_path), "--fg", "-1"]) == 2
    assert "--fg must be a finite number > 0" in _error_line(capsys)
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- the coarse build
@pytest.fixture
def build_copy(coarse_build, tmp_path):
    """A copy of the session's coarse build (the sweep writes OUT/sweep/ into it)."""
    out = tmp_path / "out"
    shutil.copytree(coarse_build[0], out)
    return out, coarse_build[1]


@pytest.mark.slow
def test_sweep_of_the_coarse_build_matches_the_fom_and_the_builds_own_runs(build_copy, capsys):
    out, summary = build_copy
    assert main(["sweep", str(out), "--json"]) == 0
    doc = SweepDocument.from_json(capsys.readouterr().out, "stdout")
    assert doc == SweepDocument.read(out / "sweep" / "sweep.json")
    assert doc.directions == ["vertical", "lateral"] and len(doc.gradients_m) == 25 and doc.t_end_s == pytest.approx(3.0)
    # FOM spot checks: every excited load at three H, within the build's 1 % on the increment peak and the envelope
    assert doc.spot_H_m == pytest.approx([33.5, 62.083333, 82.5])
    assert len(doc.spot_checks) >= 3 * 30 and doc.passed
    assert max(max(c.peak_rel_error, c.envelope_error) for c in doc.spot_checks) <= 0.01
    env = {r.quantity: r for r in doc.envelope}
    # 1 g + increment: n_z = 1 in trim, the stations' trim loads of summary.json
    assert env["load_factor"].one_g == 1.0
    st = summary.fom.stations[0]
    assert env[f"{st.name}.bending"].one_g == st.trim[st.components.index("bending")]
    assert env["load_factor"].max_sense == "up" and env["load_factor"].min_sense == "down"
    assert 1.0 - env["load_factor"].minimum == pytest.approx(env["load_factor"].maximum - 1.0, rel=1e-12)
    assert env["My"].excited and env["My"].max_direction == "vertical"       # each direction loads its own set
    assert env["Fy"].excited and env["Fy"].max_direction == env["Mx"].max_direction == "lateral"
    # the build's own H = 58 m traces (linear amplitude), scaled to U_ds(58 m): its ROM run (linear hold, against
    # the sweep's rate hold: 7.6e-5 measured on the 8 s coarse build) and its FOM run (the build's 1 %)
    j = doc.gradients_m.index(58.0)
    scale = doc.design_velocities_m_s[j] / (LINEAR_AMPLITUDE * summary.fom.speed_m_s)
    with (out / "sweep" / "runs.csv").open() as fh:
        row = next(r for r in csv.DictReader(fh) if r["sense"] == "up" and float(r["H [m]"]) == 58.0)
    for trace, tol in (("rom/traces/gust_H58_combined.csv", 5e-4), ("reference/gust_H58.csv", 1e-2)):
        ref = read_csv(out / trace).columns
        for q in ("load_factor", f"{st.name}.bending"):
            peak = scale * ref[q].max()
            assert float(row[f"{q}.max [{env[q].unit}]"]) - env[q].one_g == pytest.approx(peak, rel=tol)
    # the folder: every file listed in the build's manifest, none foreign
    files = read_manifest(out).files
    assert all(f in files for f in doc.files) and not foreign_files(out, read_manifest(out))
    assert "sweep/loads_vertical_aircraft.png" in doc.files
    assert "sweep/correlated_vertical_wing_root_bending_torque.png" in doc.files
    assert all((out / f).is_file() for f in doc.files)
    text = (out / "sweep" / "index.md").read_text()
    assert "## Envelope" in text and "![loads_vertical_aircraft.png](loads_vertical_aircraft.png)" in text
    assert json.loads((out / "sweep" / "sweep.json").read_text())["schema_version"] == 1
    # a second sweep over the first; the benchmark (its numbers are measured, not asserted)
    assert run_sweep(out, 20, figures=False).gradients_m[1] == pytest.approx(9.0 + 98.0 / 19)
    bench = measure(out, 20, repeat=1)
    assert bench["rom_runs"] == 80 and bench["rom_sweep_s"] > 0 and bench["fom_gust_run_s"] > 0
