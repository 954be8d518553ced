"""`gustrom build` end to end on the coarse aircraft (short runs), and its failure behaviour."""
import json

import pytest

from gustrom.builder.export.fmu_sets import BLOCK_NAMES, FOLDERS
from gustrom.builder.pipeline.build import BuildError, BuildOptions, build
from gustrom.builder.pipeline.documents import BuildSummary
from gustrom.builder.pipeline.output import MARKER
from gustrom.core.errors import InputError

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def built(coarse_build):
    return coarse_build


def test_layout_and_summary(built):
    out, s = built
    for rel in ("aircraft.toml", "summary.json", "rom/rom_combined.npz", "rom/rom_emd.npz", "rom/rom_pod.npz",
                "rom/modes.json", "reference/gust_H9.csv", "reference/gust_H107.csv", "reference/initial_pitch.csv",
                "reference/fixed_gust_H58.csv", "reference/design_gust_H58.csv", "report/index.md",
                *(f"{folder}/{name}.fmu" for folder in FOLDERS.values() for name in BLOCK_NAMES),
                "rom/rom_aero.npz"):
        assert (out / rel).exists(), rel
    assert not (out.parent / "out.partial").exists()
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["schema_version"] == 1 and BuildSummary.read(out / "summary.json") == s
    assert on_disk["fom"]["n_fluid"] == s.fom.n_fluid > 1000
    assert on_disk["rom"]["n_states"] == 12 + on_disk["pod"]["n_modes"]
    assert len(on_disk["identification"]["modes"]) == 12
    for key in ("lfd_solves", "build_seconds", "fom_gust_seconds", "rom_gust_seconds"):
        assert on_disk["cost"][key] > 0
    rows = on_disk["validation"]["cases"]
    assert {"case", "quantity", "peak_rel_error", "nrmse", "tolerance", "passed"} <= set(rows[0])
    header = (out / "reference/gust_H58.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],") and "Fz [N]" in header


def test_fmus_of_every_set_validate_and_carry_the_roms_stations(built):
    import fmpy
    from fmpy.validation import validate_fmu
    out, s = built
    for folder in FOLDERS.values():
        for name in BLOCK_NAMES:
            assert validate_fmu(str(out / folder / f"{name}.fmu")) == [], (folder, name)
        md = fmpy.read_model_description(str(out / folder / "GustGenerator.fmu"))
        n_out = sum(1 for v in md.modelVariables if v.name.startswith("gust.w["))
        assert n_out == s.rom.gust_stations, folder
    assert s.fmus == sorted(f"{folder}/{name}.fmu" for folder in FOLDERS.values() for name in BLOCK_NAMES)
    assert s.fmu_sets.native_skipped is None
    assert s.fmu_sets.platforms["native"][0] == "linux64" and s.fmu_sets.platforms["fmi3"][0] == "x86_64-linux"
    md = fmpy.read_model_description(str(out / "fmus" / "fmi3" / "GustROM.fmu"))
    assert md.fmiVersion == "3.0"


def test_tolerances_met_and_deficiency_shown(built):
    _, s = built
    assert s.validation.passed
    emd = [r for r in s.validation.cases if r.rom == "emd" and r.case.startswith("gust")]
    assert max(r.peak_rel_error for r in emd) > 0.05 and not any(r.gated for r in emd)
    assert s.fourier_vs_time_domain.max_rel_difference < 1e-3


def test_lateral_and_45_degree_gusts_are_gated_cases_and_the_roms_take_both_directions(built):
    from gustrom.core.linear_model import LinearModel
    out, s = built
    cases = {c.name: c for c in s.cases}
    lateral = [f"lateral_gust_H{H}" for H in (9, 30, 58, 107)]
    assert all(cases[n].direction == "lateral" and cases[n].kind == "gust" for n in lateral)
    assert cases["oblique_gust_H58"].direction == "oblique" and cases["gust_H58"].direction == "vertical"
    for name in (*lateral, "oblique_gust_H58"):
        rows = [r for r in s.validation.cases if r.case == name and r.rom == "combined"]
        assert {"phi_dot", "psi_dot", "Fy", "Mx", "Mz", "vtail_root.shear"} <= {r.quantity for r in rows}, name
        assert all(r.gated and r.passed and r.tolerance == 0.01 for r in rows), name
    assert {"Fz", "My", "load_factor"} <= {r.quantity for r in s.validation.cases if r.case == "oblique_gust_H58"}
    for variant in ("combined", "emd", "pod", "aero"):
        model = LinearModel.load(out / "rom" / f"rom_{variant}.npz")
        assert model.info["direction"] == "vertical+lateral", variant
        assert sum(n.startswith("gust.v[") for n in model.input_names) == s.rom.gust_stations, variant
    assert s.pod.n_modes > 79                        # both directions' modes (at most 79 each)
    assert {a.direction for a in s.turbulence} == {"vertical", "lateral"}
    assert all(r.passed for a in s.turbulence for r in a.rows if r.gated)


def test_failed_stage_leaves_no_complete_output(tmp_path, heavy_aircraft):
    assert "mass = 9000000" in heavy_aircraft.read_text()
    out = tmp_path / "out"
    with pytest.raises(BuildError, match="stage 'assemble' failed"):
        build(BuildOptions(aircraft=str(heavy_aircraft), preset="coarse"), out)
    assert not out.exists()
    assert "stage 'assemble'" in (tmp_path / "out.partial" / "BUILD_FAILED.txt").read_text()
    assert (tmp_path / "out.partial" / MARKER).is_file()        # marked: the next build may remove it


def test_the_manifest_lists_every_file(built):
    from gustrom.builder.pipeline.output import files_in, read_manifest
    out, _ = built
    listed = read_manifest(out).files
    assert set(files_in(out)) <= set(listed) and "summary.json" in listed and "fmus/GustROM.fmu" in listed


@pytest.mark.parametrize("flavour", sorted(FOLDERS))
def test_each_fmu_runs_alone_through_simulate_fmu(built, flavour):
    import fmpy
    import numpy as np
    out, _ = built
    for name in BLOCK_NAMES:
        res = fmpy.simulate_fmu(str(out / FOLDERS[flavour] / f"{name}.fmu"), stop_time=0.1, step_size=0.002,
                                output_interval=0.01)
        cols = [c for c in res.dtype.names if c != "time"]
        assert res.size >= 10 and all(np.all(np.isfinite(res[c])) for c in cols), name
        if name in ("CoupledGustROM", "GustROM"):             # no gust, no motion: nothing happens
            assert all(np.max(np.abs(res[c])) == 0.0 for c in cols), name


# ----- what `--out` may be: nothing is built here, every refusal comes before the first stage
def _refused(out, match):
    with pytest.raises(InputError, match=match):
        build(BuildOptions(preset="coarse"), out)


def _tree(root):
    return sorted((p.relative_to(root).as_posix(), p.read_bytes() if p.is_file() else None) for p in root.rglob("*"))


def test_a_folder_of_the_users_is_refused_untouched(tmp_path):
    out = tmp_path / "mine"
    (out / "sub").mkdir(parents=True)
    (out / "notes.txt").write_text("my notes")
    (out / "sub" / "data.csv").write_text("1,2\n")
    before = _tree(out)
    _refused(out, r"mine exists and is not a gustrom build folder \(no \.gustrom-build\.json\)")
    assert _tree(out) == before and not (tmp_path / "mine.partial").exists()


def test_a_file_a_corrupt_marker_and_foreign_files_are_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    _refused(tmp_path / "f", "is a file")
    _refused(tmp_path / "none" / "out", "does not exist")
    old = tmp_path / "old"
    old.mkdir()
    (old / MARKER).write_text("{not json")
    _refused(old, r"\.gustrom-build\.json: not valid JSON \(line 1 column 2")
    (old / MARKER).write_text('{"schema_version": 1, "tool": "gustrom", "version": "0.1", "files": ["a.csv"]}')
    (old / "a.csv").write_text("gustrom's")
    (old / "notes.txt").write_text("the user's")
    (old / "sub").mkdir()
    (old / "sub" / "data.csv").write_text("the user's")
    before = _tree(old)
    _refused(old, r"holds files gustrom did not write \(notes\.txt, sub/data\.csv\)")
    assert _tree(old) == before


def test_a_stale_partial_without_the_marker_is_refused(tmp_path):
    (tmp_path / "out.partial").mkdir()
    (tmp_path / "out.partial" / "keep.txt").write_text("x")
    _refused(tmp_path / "out", r"out\.partial exists and is not a gustrom build folder")
    assert (tmp_path / "out.partial" / "keep.txt").is_file()


@pytest.mark.parametrize("change, match", [
    (dict(preset="nosuch"), r"unknown preset 'nosuch' \(available: coarse, default, fine\)"),
    (dict(aircraft="/nonexistent/a.toml"), "cannot read the aircraft file"),
    (dict(dt=-0.002), "dt must be a finite number > 0"),
    (dict(dt=float("nan")), "dt must be a finite number > 0"),
    (dict(t_gust=0.0), "t_gust must be a finite number > 0"),
    (dict(t_initial=0.5), "t_initial must exceed 1 s"),
    (dict(t_gust=0.01), "t_gust = 0.01 s holds fewer than 10 steps"),
    (dict(variant="nosuch"), "variant must be one of interpolated, pk, exact"),
    (dict(pod_kind="nosuch"), "pod_kind must be one of coupled, fixed"),
])
def test_bad_options_are_refused_before_anything_is_written(tmp_path, change, match):
    with pytest.raises(InputError, match=match):
        build(BuildOptions(**{"preset": "coarse", **change}), tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_a_negative_chord_is_refused_before_anything_is_written(tmp_path):
    from gustrom.builder.aircraft.definition import load_aircraft
    from gustrom.builder.aircraft.toml_writer import to_toml
    text = to_toml(load_aircraft("default", "coarse"))
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("chord = ", "chord = -", 1))
    with pytest.raises(InputError, match="chord"):
        build(BuildOptions(aircraft=str(bad), preset="coarse"), tmp_path / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_ctrl_c_in_a_stage_removes_the_partial_folder(tmp_path, monkeypatch):
    from gustrom.builder.pipeline import build as build_module

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(build_module, "identify", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build(BuildOptions(preset="coarse"), tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_rebuild_replaces_a_previous_build(tmp_path, monkeypatch):
    """A previous build (marker, every file in its manifest) is replaced whole; a stale marked OUT.partial goes."""
    from gustrom.builder.pipeline.build import Builder
    from gustrom.builder.pipeline.output import read_manifest, write_manifest
    out = tmp_path / "out"
    (out / "report").mkdir(parents=True)
    (out / "old.csv").write_text("old")
    (out / "report" / "fmu_gust_H9.png").write_text("old")     # added by `gustrom validate`
    write_manifest(out, ["old.csv", "report/fmu_gust_H9.png"])
    stale = tmp_path / "out.partial"
    stale.mkdir()
    write_manifest(stale, [])
    (stale / "BUILD_FAILED.txt").write_text("x")

    def stage(self, name, fn):                     # the stages' work, cut to one file
        if name == "write":
            (self.tmp / "summary.json").write_text("{}")
            return "summary"
    monkeypatch.setattr(Builder, "stage", stage)
    assert build(BuildOptions(preset="coarse"), out) == "summary"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert not (out / "old.csv").exists() and (out / "summary.json").is_file()
    assert read_manifest(out).files == ["summary.json"]
    assert build(BuildOptions(preset="coarse"), out) == "summary"      # and again over the new one
