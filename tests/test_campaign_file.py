"""The campaign file (builder/pipeline/campaign_file.py): points, the mass rule, content keys, refusals."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from gustrom.builder.aircraft.definition import aircraft_from_dict, load_aircraft, read_source
from gustrom.builder.pipeline.campaign_file import NOMINAL, read_campaign
from gustrom.core.errors import InputError

BASE = """
preset = "coarse"
[build]
nonlinear = false
"""
GRID = BASE + """
[flight]
mach = [0.80, 0.85]
altitude = [9000.0, 10000.0, 11000.0]
"""
MASS_FIELDS = """
mass = 220000.0
cg = [36.08, 0.0, 4.52]
Ixx = 1.2e7
Iyy = 2.0e7
Izz = 3.0e7
Ixz = 0.0
source = "test"
"""


def write(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def aircraft_of(point):
    return aircraft_from_dict(tomllib.loads(point.aircraft_toml), point.preset)


def distribution_only():
    """The default aircraft with its mass, CG and inertia from its mass distribution (no [mass])."""
    data = read_source("default")
    data.pop("mass")
    return aircraft_from_dict(data, "coarse")


def test_a_grid_is_every_combination_of_mach_and_altitude_each_replacing_the_aircraft_flight(tmp_path):
    c = read_campaign(write(tmp_path, GRID))
    assert [p.name for p in c.points] == [f"M{m}_h{h}/{NOMINAL}" for m in ("0.8", "0.85")
                                          for h in ("9000", "10000", "11000")]
    for p in c.points:
        ac = aircraft_of(p)
        assert (ac.flight.mach, ac.flight.altitude) == (p.flight["mach"], p.flight["altitude"])
        assert p.options["fmus"] is False and p.options["report_figures"] is False and p.options["preset"] == "coarse"
        assert p.options["nonlinear"] is False
        assert p.refused is None and len(p.key) == 64
    assert len({p.key for p in c.points}) == 6


def test_a_list_names_its_points_and_a_mass_case_removing_cargo_takes_the_mass_from_the_distribution(tmp_path):
    c = read_campaign(write(tmp_path, BASE + """
[[flight_point]]
name = "cruise"
mach = 0.85
altitude = 10000.0
[[mass_case]]
name = "as_defined"
[[mass_case]]
name = "no_cargo"
remove_point_masses = ["cargo"]
"""))
    assert [p.name for p in c.points] == ["cruise/as_defined", "cruise/no_cargo"]
    base, full = load_aircraft("default", "coarse"), distribution_only().mass
    nominal, light = (aircraft_of(p) for p in c.points)
    assert nominal.mass == base.mass                                # the aircraft's own [mass] stays
    assert light.mass.mass == pytest.approx(full.mass - 10000.0, rel=1e-12)
    assert "cargo" not in [pm.name for pm in light.point_masses]
    # lever rule, geometry axes: the cargo sits at x = 39.93 m, z = 2.72 m
    for k, r in ((0, 39.93), (2, 2.72)):
        assert light.mass.cg[k] == pytest.approx((full.mass * full.cg[k] - 10000.0 * r) / (full.mass - 10000.0),
                                                 rel=1e-12)


def test_an_added_point_mass_moves_mass_and_cg_as_a_lever_rule(tmp_path):
    c = read_campaign(write(tmp_path, BASE + """
[[flight_point]]
mach = 0.85
altitude = 10000.0
[[mass_case]]
name = "fwd_ballast"
[[mass_case.point_mass]]
name = "ballast"
mass = 5000.0
position = [20.0, 0.0, 4.5]
source = "test"
"""))
    (p,) = c.points
    assert p.name == "M0.85_h10000/fwd_ballast"
    full, ac = distribution_only().mass, aircraft_of(p)
    assert ac.mass.mass == pytest.approx(full.mass + 5000.0, rel=1e-12)
    for k, r in ((0, 20.0), (2, 4.5)):
        assert ac.mass.cg[k] == pytest.approx((full.mass * full.cg[k] + 5000.0 * r) / (full.mass + 5000.0), rel=1e-12)


def test_a_mass_case_the_distribution_contradicts_is_refused_alone_with_its_reason(tmp_path):
    c = read_campaign(write(tmp_path, BASE + """
[flight]
mach = [0.85]
altitude = [10000.0, 11000.0]
[[mass_case]]
name = "fine"
[[mass_case]]
name = "wrong"
remove_point_masses = ["cargo"]
[mass_case.mass]
""" + MASS_FIELDS + """
[[mass_case]]
name = "unknown_mass"
remove_point_masses = ["piano"]
"""))
    refused = {p.name: p.refused for p in c.points if p.refused}
    assert set(refused) == {f"M0.85_h{h}/{m}" for h in (10000, 11000) for m in ("wrong", "unknown_mass")}
    assert "tolerance 0.5 %" in refused["M0.85_h10000/wrong"]
    assert "no point mass 'piano'" in refused["M0.85_h10000/unknown_mass"]
    assert all(p.refused is None for p in c.points if p.mass_case == "fine")
    assert len({p.key for p in c.points}) == len(c.points)


def test_a_point_out_of_the_definitions_range_is_refused_alone(tmp_path):
    c = read_campaign(write(tmp_path, BASE + "[flight]\nmach = [0.85, 1.2]\naltitude = [10000.0]\n"))
    assert [p.refused is None for p in c.points] == [True, False]
    assert "flight.mach: must satisfy 0 <= mach < 1" in c.points[1].refused


def test_keys_follow_the_inputs_and_nothing_else(tmp_path):
    a = read_campaign(write(tmp_path, GRID, "a.toml"))
    b = read_campaign(write(tmp_path, GRID, "b.toml"))
    assert [p.key for p in a.points] == [p.key for p in b.points]
    moved = read_campaign(write(tmp_path, GRID.replace("11000.0", "11500.0"), "m.toml"))
    same = [pa.key == pm.key for pa, pm in zip(a.points, moved.points)]
    assert same == [True, True, False, True, True, False]
    swept = read_campaign(write(tmp_path, GRID + "[sweep]\nh_count = 30\n", "s.toml"))
    assert not {p.key for p in a.points} & {p.key for p in swept.points}
    built = read_campaign(write(tmp_path, GRID.replace("nonlinear = false", "nonlinear = false\ndt = 0.001"), "d.toml"))
    assert not {p.key for p in a.points} & {p.key for p in built.points}


def test_the_aircraft_path_is_relative_to_the_campaign_file(tmp_path):
    import importlib.resources
    text = importlib.resources.files("gustrom.builder.aircraft").joinpath("data/default_aircraft.toml").read_text()
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "plane.toml").write_text(text.replace('mach = 0.85', 'mach = 0.80', 1))
    c = read_campaign(write(tmp_path, 'aircraft = "sub/plane.toml"\n' + GRID))
    assert c.aircraft == str((tmp_path / "sub" / "plane.toml").resolve())
    assert read_source(c.aircraft)["flight"]["mach"] == 0.80
    assert c.points[0].options["aircraft"] == c.aircraft


@pytest.mark.parametrize("text, message", [
    (BASE, "give the flight points either as a grid"),
    (GRID + "[[flight_point]]\nmach = 0.8\naltitude = 1.0\n", "give the flight points either as a grid"),
    ("colour = 1\n" + GRID, r"top level: unknown key\(s\) colour"),
    (BASE.replace("nonlinear = false", "nonlinear = false\nsnapshots = 3") + "[flight]\nmach=[0.8]\naltitude=[1.0]\n",
     r"build: unknown key\(s\) snapshots"),
    (BASE.replace("nonlinear = false", "dt = -1.0") + "[flight]\nmach=[0.8]\naltitude=[1.0]\n", "build: dt must be"),
    (BASE + "[flight]\nmach = 0.8\naltitude = [1.0]\n", "flight.mach: must be a non-empty list"),
    (BASE + "[flight]\nmach = [0.8, 'fast']\naltitude = [1.0]\n", r"flight.mach\[1\]: must be a number"),
    (BASE + "[flight]\naltitude = [1.0]\n", "flight.mach: a list of values is required"),
    (BASE + "[[flight_point]]\nmach = 0.8\n", r"flight_point\[0\].altitude: required"),
    (BASE + "[[flight_point]]\nname='a'\nmach=0.8\naltitude=1.0\n[[flight_point]]\nname='a'\nmach=0.7\naltitude=1.0\n",
     "'a' is given twice"),
    (BASE + "[[flight_point]]\nname='a/b'\nmach=0.8\naltitude=1.0\n", "a name of letters"),
    (GRID + "[[mass_case]]\nremove_point_masses = ['cargo']\n", r"mass_case\[0\].name: required"),
    (GRID + "[[mass_case]]\nname = 'x'\nremove_point_masses = 'cargo'\n", "must be a list of point-mass names"),
    (GRID + "[sweep]\nh_count = 2.5\n", "sweep.h_count: must be a whole number"),
])
def test_a_file_that_breaks_the_schema_is_refused_whole_naming_the_key(tmp_path, text, message):
    with pytest.raises(InputError, match=message):
        read_campaign(write(tmp_path, text))


def test_a_missing_or_broken_file_is_named(tmp_path):
    with pytest.raises(InputError, match="campaign file not found"):
        read_campaign(tmp_path / "none.toml")
    with pytest.raises(InputError, match="invalid TOML"):
        read_campaign(write(tmp_path, "[flight\n"))


def test_the_readme_campaign_file_reads_as_it_says(tmp_path):
    text = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Loads campaign"):]
    block = section[section.index("```toml\n") + 8:section.index("```\n", section.index("```toml\n") + 8)]
    c = read_campaign(write(tmp_path, block))
    assert len(c.points) == 18 and c.points[0].name == "M0.8_h9000/as_defined"
    assert all(p.refused is None for p in c.points)
    masses = {p.mass_case: aircraft_of(p).mass.mass for p in c.points if p.flight_point == "M0.85_h10000"}
    assert masses["no_cargo"] < masses["fwd_ballast"] and masses["as_defined"] == 220000.0
