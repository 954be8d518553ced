"""Aircraft definition: loading, presets, TOML round trip, default numbers, validation."""

from __future__ import annotations

import importlib.resources
import math
import tomllib

import numpy as np
import pytest

from gustrom.builder.aircraft.definition import (
    Aircraft,
    AircraftError,
    Surface,
    aircraft_from_dict,
    available_presets,
    load_aircraft,
)
from gustrom.builder.aircraft.test_wings import elliptic_wing, rectangular_wing
from gustrom.builder.aircraft.toml_writer import to_toml


def default_dict() -> dict:
    text = importlib.resources.files("gustrom.builder.aircraft").joinpath("data/default_aircraft.toml").read_text()
    return tomllib.loads(text)


def roundtrip(ac: Aircraft, tmp_path) -> Aircraft:
    p = tmp_path / "ac.toml"
    p.write_text(to_toml(ac), encoding="utf-8")
    return load_aircraft(p, preset=ac.preset)


def strips_from_sections(surface: Surface) -> int:
    n = sum(s.n_span for s in surface.sections)
    return 2 * n if surface.mirror else n


# --- round trip --------------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["coarse", "default", "fine"])
def test_round_trip_default(preset, tmp_path):
    ac = load_aircraft("default", preset=preset)
    back = roundtrip(ac, tmp_path)
    assert back == ac
    assert back.preset == preset


def test_round_trip_programmatic_wings(tmp_path):
    rng = np.random.default_rng(1)
    for inc in [0.0, 0.05, *rng.uniform(-0.2, 0.2, 20)]:
        ac = rectangular_wing(10.0, 1.0, 4, 6, incidence=float(inc), mach=0.3, speed=None)
        assert roundtrip(ac, tmp_path) == ac
    ell = elliptic_wing(8.0, 2.0, 4, 12, n_segments=6, speed=30.0)
    assert roundtrip(ell, tmp_path) == ell


def test_round_trip_escapes_strings(tmp_path):
    d = default_dict()
    d["notes"] = 'quote " backslash \\ newline\n tab\t del\x7f unicode µ'
    d["presets"] = {"my preset": d["presets"]["default"]}
    ac = aircraft_from_dict(d, preset="my preset")
    assert roundtrip(ac, tmp_path) == ac


def test_round_trip_derived_mass_and_every_station_option(tmp_path):
    d = default_dict()
    del d["mass"]
    del d["surface"][1]["mass_axis"]                              # resolved to the default 0.40
    d["point_mass"][1]["surface"] = "wing"
    d["point_mass"][1].update(Ixy=1.0, Iyz=-2.0, Ixz=3.0)
    d["monitoring_station"] += [
        {"name": "left_body", "surface": "wing", "span_fraction": 0.3, "side": "left", "axes": "body",
         "axis_chord_fraction": 0.1, "source": "x"},
        {"name": "fin_default_axis", "surface": "vtail", "span_fraction": 0.5, "axes": "local", "source": "y"},
    ]
    ac = aircraft_from_dict(d, preset="coarse")
    assert ac.mass.source == "from the mass distribution"
    assert ac.surface("htail").mass_axis == 0.40
    assert ac.stations[-1].axis_chord_fraction == 0.40 and ac.stations[-1].side == "right"
    back = roundtrip(ac, tmp_path)
    assert back == ac


def test_round_trip_default_writes_the_distribution():
    text = to_toml(load_aircraft())
    assert text.count("[[point_mass]]") == 7 and text.count("[[monitoring_station]]") == 6
    assert "  mass_per_span = 3144.4\n" in text and "mass_axis = 0.4\n" in text


def test_to_toml_writes_readable_degrees():
    text = to_toml(load_aircraft())
    assert "incidence_deg = 3.0\n" in text
    assert "incidence_deg = -1.0\n" in text
    assert "incidence_rad" not in text


# --- presets -----------------------------------------------------------------------------


def test_available_presets():
    assert available_presets() == ["coarse", "default", "fine"]


def test_preset_scaling_changes_only_discretisation():
    base, coarse, fine = (load_aircraft(preset=p) for p in ("default", "coarse", "fine"))
    assert [s.n_chord for s in base.surfaces] == [8, 6, 6]
    assert [s.n_chord for s in coarse.surfaces] == [4, 3, 3]
    assert [s.n_chord for s in fine.surfaces] == [16, 12, 12]
    assert [x.n_span for x in base.surface("wing").sections] == [8, 16, 0]
    assert [x.n_span for x in coarse.surface("wing").sections] == [4, 8, 0]
    assert [x.n_span for x in fine.surface("wing").sections] == [16, 32, 0]
    assert [x.n_span for x in coarse.surface("htail").sections] == [5, 0]
    assert (coarse.wake.n_panels, coarse.wake.n_uniform) == (40, 12)
    assert (base.wake.n_panels, base.wake.n_uniform) == (130, 30)
    assert (fine.wake.n_panels, fine.wake.n_uniform) == (650, 60)
    for other in (coarse, fine):
        assert other.reference == base.reference
        assert other.mass == base.mass
        assert other.flight == base.flight
        assert other.CD0 == base.CD0
        assert other.wake.length == base.wake.length
        for s0, s1 in zip(base.surfaces, other.surfaces):
            assert s0.name == s1.name and s0.mirror == s1.mirror
            for a, b in zip(s0.sections, s1.sections):
                assert (a.le, a.chord, a.incidence, a.span_spacing) == (
                    b.le, b.chord, b.incidence, b.span_spacing)


def test_preset_rounding_half_up_minimum_one():
    d = default_dict()
    d["presets"]["tiny"] = {"panel_factor": 0.1, "wake_panels": 2, "wake_uniform": 1}
    d["presets"]["odd"] = {"panel_factor": 0.75, "wake_panels": 2, "wake_uniform": 1}
    tiny = aircraft_from_dict(d, preset="tiny")
    assert [s.n_chord for s in tiny.surfaces] == [1, 1, 1]
    assert [x.n_span for x in tiny.surface("wing").sections] == [1, 2, 0]  # 0.8 -> 1, 1.6 -> 2
    odd = aircraft_from_dict(d, preset="odd")
    assert [s.n_chord for s in odd.surfaces] == [6, 5, 5]  # 6.0, 4.5 -> 5
    assert [x.n_span for x in odd.surface("wing").sections] == [6, 12, 0]


def test_unknown_preset_lists_available():
    with pytest.raises(AircraftError, match=r"preset.*'medium'.*coarse, default, fine"):
        load_aircraft(preset="medium")


# --- default aircraft numbers ---------------------------------------------------------------


def _mac_quarter_chord_x(sections, axis: int) -> tuple[float, float]:
    """Planform area (one side) and x of the MAC quarter chord, integrating along ``axis``."""
    area = moment = 0.0
    for a, b in zip(sections, sections[1:]):
        t = np.linspace(0.0, 1.0, 2001)
        span = b.le[axis] - a.le[axis]
        c = a.chord + (b.chord - a.chord) * t
        x_le = a.le[0] + (b.le[0] - a.le[0]) * t
        area += np.trapezoid(c, t) * span
        moment += np.trapezoid(c * x_le, t) * span
        # MAC LE x and MAC itself: x_qc = (int c x_le + 0.25 int c^2) / int c
        moment += 0.25 * np.trapezoid(c * c, t) * span
    return area, moment / area


def test_default_reference_and_flight():
    ac = load_aircraft()
    assert ac.reference.S_ref == 383.7
    assert ac.reference.c_ref == 7.005
    assert ac.reference.b_ref == 58.76
    assert ac.reference.moment_point == (33.68, 0.0, 4.52)
    assert ac.flight.mach == 0.85 and ac.flight.altitude == 10000.0 and ac.flight.speed is None
    # 10 km pressure altitude (ISA geopotential): speed of sound 299.463 m/s (US Standard Atmosphere 1976)
    assert ac.flight.true_airspeed == pytest.approx(0.85 * 299.463, rel=1e-5)
    assert ac.CD0 == 0.020      # parasite drag: the lattice loads carry the induced drag
    assert ac.mass.mass == 220000.0
    assert ac.wake.length == pytest.approx(20 * 58.76, rel=1e-3)
    wing = ac.surface("wing")
    assert [s.le for s in wing.sections] == [(22.97, 0.0, 4.42), (30.69, 10.28, 4.58),
                                             (45.23, 29.38, 6.70)]
    assert [s.chord for s in wing.sections] == [13.62, 7.60, 2.73]
    assert [s.incidence for s in wing.sections] == pytest.approx(np.radians([3.0, 1.0, -1.0]))
    assert all(s.chord_spacing == "uniform" for s in ac.surfaces)
    assert [s.name for s in ac.surfaces if s.trim_incidence] == ["htail"]


def test_default_strip_and_state_counts():
    counts = {}
    for p in ("coarse", "default", "fine"):
        ac = load_aircraft(preset=p)
        strips = sum(strips_from_sections(s) for s in ac.surfaces)
        assert ac.n_strips == strips
        counts[p] = (strips, strips * ac.wake.n_panels)
    assert counts["default"] == (78, 10140)
    assert counts["fine"] == (156, 101400)
    assert counts["default"][1] >= 1e4 and counts["fine"][1] >= 1e5


def test_default_tail_volumes_from_geometry():
    ac = load_aircraft()
    S, c, b = ac.reference.S_ref, ac.reference.c_ref, ac.reference.b_ref
    x_wing = ac.reference.moment_point[0]
    ht, vt = ac.surface("htail"), ac.surface("vtail")
    assert ht.mirror and not vt.mirror
    half_area, x_ht = _mac_quarter_chord_x(ht.sections, axis=1)  # along y
    S_h = 2 * half_area
    V_h = S_h * (x_ht - x_wing) / (S * c)
    area_v, x_vt = _mac_quarter_chord_x(vt.sections, axis=2)  # along z
    V_v = area_v * (x_vt - x_wing) / (S * b)
    assert V_h == pytest.approx(0.9, rel=0.02)
    assert V_v == pytest.approx(0.08, rel=0.02)
    assert S_h == pytest.approx(83.4, rel=0.01)
    assert area_v == pytest.approx(64.4, rel=0.01)
    # aspect ratio and taper as specified
    b_h = 2 * ht.sections[1].le[1]
    assert b_h**2 / S_h == pytest.approx(4.5, rel=0.01)
    assert ht.sections[1].chord / ht.sections[0].chord == pytest.approx(0.35, rel=0.01)
    h_v = vt.sections[1].le[2] - vt.sections[0].le[2]
    assert h_v**2 / area_v == pytest.approx(1.6, rel=0.01)
    assert vt.sections[1].chord / vt.sections[0].chord == pytest.approx(0.3, rel=0.01)
    # the tail plane sits above the wing root plane, the fin above the tail plane, at y = 0
    assert ht.sections[0].le[2] - ac.surface("wing").sections[0].le[2] == pytest.approx(1.78)
    assert all(s.le[1] == 0.0 for s in vt.sections)
    assert vt.sections[0].le[2] > ht.sections[0].le[2]


def test_default_inertia():
    ac = load_aircraft()
    J = np.array(ac.mass.inertia)
    assert J.shape == (3, 3)
    assert np.array_equal(J, J.T)
    assert np.all(np.linalg.eigvalsh(J) > 0)
    f = (220.0 / 289.0) * (58.76 / 59.64) ** 2
    assert J[0, 0] == pytest.approx(2.47e7 * f, rel=1e-3)
    assert J[1, 1] == pytest.approx(4.49e7 * f, rel=1e-3)
    assert J[2, 2] == pytest.approx(6.74e7 * f, rel=1e-3)
    assert -J[0, 2] == pytest.approx(1.3e6 * f, rel=1e-3)
    assert ac.mass.cg == (36.08, 0.0, 4.52)


def test_inertia_sign_convention():
    d = default_dict()
    d["mass"].update(Ixy=1.0e5, Iyz=2.0e5)
    J = aircraft_from_dict(d).mass.inertia
    assert J[0][1] == J[1][0] == -1.0e5
    assert J[1][2] == J[2][1] == -2.0e5
    assert J[0][2] == J[2][0] == -9.606e5


# --- programmatic wings ------------------------------------------------------------------


def test_rectangular_wing():
    ac = rectangular_wing(20.0, 2.0, 8, 10, incidence=0.1, speed=50.0)
    (w,) = ac.surfaces
    assert w.mirror and w.n_chord == 8 and w.chord_spacing == "uniform"
    assert [s.le for s in w.sections] == [(0.0, 0.0, 0.0), (0.0, 10.0, 0.0)]
    assert [s.n_span for s in w.sections] == [10, 0]
    assert w.sections[0].span_spacing == "cosine"
    assert all(s.incidence == 0.1 for s in w.sections)
    assert (ac.reference.S_ref, ac.reference.c_ref, ac.reference.b_ref) == (40.0, 2.0, 20.0)
    assert ac.reference.moment_point == ac.mass.cg == (0.5, 0.0, 0.0)
    assert ac.mass.mass == 1.0
    assert ac.mass.inertia == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    assert ac.flight.true_airspeed == 50.0
    assert ac.wake.length > ac.wake.n_uniform * 2.0 / 8


def test_elliptic_wing():
    A, cr = 8.0, 2.0
    ac = elliptic_wing(A, cr, 4, 24, n_segments=8)
    (w,) = ac.surfaces
    b = math.pi * A * cr / 4
    assert ac.reference.b_ref == pytest.approx(b)
    assert ac.reference.S_ref == pytest.approx(math.pi * b * cr / 4)
    assert ac.reference.b_ref**2 / ac.reference.S_ref == pytest.approx(A)
    assert ac.reference.c_ref == pytest.approx(8 * cr / (3 * math.pi))
    assert len(w.sections) == 9
    assert sum(s.n_span for s in w.sections) == 24
    assert all(s.span_spacing == "uniform" for s in w.sections)
    ys = np.array([s.le[1] for s in w.sections])
    chords = np.array([s.chord for s in w.sections])
    assert np.all(np.diff(ys) > 0) and ys[0] == 0.0
    np.testing.assert_allclose(chords, cr * np.sqrt(1 - (2 * ys / b) ** 2), rtol=1e-9)
    assert 0 < chords[-1] < 0.02 * cr
    # straight quarter-chord line at x = c_root / 4, z = 0
    np.testing.assert_allclose([s.le[0] + 0.25 * s.chord for s in w.sections], 0.25 * cr)
    assert all(s.le[2] == 0.0 for s in w.sections)
    # cosine spacing: the outboard steps are shorter than the inboard ones
    assert np.diff(ys)[-1] < np.diff(ys)[0]
    assert ac.reference.moment_point == (0.5, 0.0, 0.0)


# --- validation --------------------------------------------------------------------------


def _set(path):
    """Mutator that sets the nested item at ``path`` (keys and list indices)."""

    def setter(value):
        def mutate(d):
            obj = d
            for k in path[:-1]:
                obj = obj[k]
            obj[path[-1]] = value

        return mutate

    return setter


def _del(*path):
    def mutate(d):
        obj = d
        for k in path[:-1]:
            obj = obj[k]
        del obj[path[-1]]

    return mutate


def _sec(i, j, key):
    return _set(("surface", i, "section", j, key))


CASES = {
    "missing required field": (_del("reference", "S_ref"), r"^reference\.S_ref: required"),
    "missing section field": (_del("surface", 0, "section", 1, "chord"),
                              r"^surface\[0\]\.section\[1\]\.chord: required"),
    "bool is not a number": (_set(("mass", "mass"))(True), r"^mass\.mass: must be a number"),
    "string for number": (_sec(0, 1, "chord")("7.6"),
                          r"^surface\[0\]\.section\[1\]\.chord: must be a number"),
    "list of wrong length": (_set(("reference", "moment_point"))([1.0, 2.0]),
                             r"^reference\.moment_point: must be a list of 3 numbers \(got 2"),
    "list element wrong type": (_sec(1, 0, "le")([1.0, "y", 2.0]),
                                r"^surface\[1\]\.section\[0\]\.le\[1\]: must be a number"),
    "nan": (_set(("CD0",))(math.nan), r"^CD0: must be finite"),
    "inf": (_set(("mass", "Ixx"))(math.inf), r"^mass\.Ixx: must be finite"),
    "negative chord": (_sec(1, 1, "chord")(-1.0),
                       r"^surface\[1\]\.section\[1\]\.chord: must be > 0 \(got -1\.0\)"),
    "zero mass": (_set(("mass", "mass"))(0.0), r"^mass\.mass: must be > 0"),
    "zero S_ref": (_set(("reference", "S_ref"))(0), r"^reference\.S_ref: must be > 0"),
    "negative c_ref": (_set(("reference", "c_ref"))(-7.0), r"^reference\.c_ref: must be > 0"),
    "zero b_ref": (_set(("reference", "b_ref"))(0.0), r"^reference\.b_ref: must be > 0"),
    "altitude below ISA": (_set(("flight", "altitude"))(-10.0), r"^flight\.altitude: .*ISA"),
    "altitude above ISA": (_set(("flight", "altitude"))(25000.0), r"^flight\.altitude: .*ISA"),
    "negative mach": (_set(("flight", "mach"))(-0.1), r"^flight\.mach: must satisfy 0 <= mach < 1"),
    "supersonic mach": (_set(("flight", "mach"))(1.0), r"^flight\.mach: must satisfy"),
    "mach zero without speed": (_set(("flight", "mach"))(0.0), r"^flight\.speed: required"),
    "negative speed": (_set(("flight", "speed"))(-5.0), r"^flight\.speed: must be > 0"),
    "negative CD0": (_set(("CD0",))(-0.01), r"^CD0: must be >= 0"),
    "n_chord zero": (_set(("surface", 2, "n_chord"))(0), r"^surface\[2\]\.n_chord: must be >= 1"),
    "n_chord float": (_set(("surface", 0, "n_chord"))(8.0),
                      r"^surface\[0\]\.n_chord: must be an integer"),
    "n_span zero": (_sec(0, 1, "n_span")(0), r"^surface\[0\]\.section\[1\]\.n_span: must be >= 1"),
    "n_span on last section": (_sec(0, 2, "n_span")(4),
                               r"^surface\[0\]\.section\[2\]\.n_span: the last section"),
    "wake_panels < 2": (_set(("presets", "coarse", "wake_panels"))(1),
                        r"^presets\.coarse\.wake_panels: must be >= 2"),
    "wake_uniform > wake_panels": (_set(("presets", "fine", "wake_uniform"))(700),
                                   r"^presets\.fine\.wake_uniform: must be <= wake_panels"),
    "panel_factor zero": (_set(("presets", "default", "panel_factor"))(0.0),
                          r"^presets\.default\.panel_factor: must be > 0"),
    "wake length zero": (_set(("wake", "length"))(0.0), r"^wake\.length: must be > 0"),
    "inertia not PD": (_set(("mass", "Ixz"))(5.0e7),
                       r"^mass\.inertia: .*not positive definite \(eigenvalues -"),
    "unknown span spacing": (_sec(0, 0, "span_spacing")("cos"),
                             r"^surface\[0\]\.section\[0\]\.span_spacing: unknown spacing 'cos'"),
    "unknown chord spacing": (_set(("surface", 1, "chord_spacing"))("sine"),
                              r"^surface\[1\]\.chord_spacing: unknown spacing 'sine'"),
    "unknown top-level key": (_set(("CDO",))(0.02), r"^CDO: unknown key"),
    "unknown surface key": (_set(("surface", 0, "nchord"))(8), r"^surface\[0\]\.nchord: unknown key"),
    "unknown section key": (_sec(2, 1, "inc_deg")(1.0),
                            r"^surface\[2\]\.section\[1\]\.inc_deg: unknown key"),
    "unknown preset key": (_set(("presets", "fine", "wake_panel"))(3),
                           r"^presets\.fine\.wake_panel: unknown key"),
    "both incidence keys": (_sec(0, 0, "incidence_rad")(0.05),
                            r"^surface\[0\]\.section\[0\]\.incidence_rad: give either"),
    "wrong bool type": (_set(("surface", 0, "mirror"))(1), r"^surface\[0\]\.mirror: must be true or false"),
}


def _one_section(d):
    d["surface"][1]["section"] = d["surface"][1]["section"][:1]


def _reverse(d):
    d["surface"][0]["section"][2]["le"] = [45.23, 5.0, 4.6]  # steps back inboard


def _zero_step(d):
    d["surface"][0]["section"][1]["le"] = [30.69, 0.0, 4.42]  # same y, z as the root


def _negative_y(d):
    d["surface"][1]["section"][0]["le"] = [58.46, -0.5, 6.2]


def _mirror_in_plane(d):
    d["surface"][2]["mirror"] = True


def _two_trims(d):
    d["surface"][0]["trim_incidence"] = True


def _duplicate_names(d):
    d["surface"][2]["name"] = "htail"


CASES.update({
    "fewer than 2 sections": (_one_section, r"^surface\[1\]\.section: .*at least 2 sections"),
    "reversing spanwise step": (_reverse, r"^surface\[0\]\.section\[2\]\.le: surface crosses itself"),
    "zero-length spanwise step": (_zero_step, r"^surface\[0\]\.section\[1\]\.le: zero-length"),
    "mirrored surface with y < 0": (_negative_y, r"^surface\[1\]\.section\[0\]\.le: y = -0\.5 < 0"),
    "mirrored surface in y = 0": (_mirror_in_plane, r"^surface\[2\]\.mirror: .*plane y = 0"),
    "two trim surfaces": (_two_trims, r"^surface\[1\]\.trim_incidence: at most one"),
    "duplicate surface names": (_duplicate_names, r"^surface\[2\]\.name: duplicate surface name 'htail'"),
})


def _pm(i, key):
    return _set(("point_mass", i, key))


def _st(i, key):
    return _set(("monitoring_station", i, key))


def _massless_vtail_keeping_axis(d):
    for sec in d["surface"][2]["section"]:
        del sec["mass_per_span"]


def _no_distribution_no_mass(d):
    del d["mass"], d["point_mass"]
    for surf in d["surface"]:
        del surf["mass_axis"]
        for sec in surf["section"]:
            del sec["mass_per_span"]


def _zero_distribution(d):
    _no_distribution_no_mass(d)
    for sec in d["surface"][0]["section"]:
        sec["mass_per_span"] = 0.0


CASES.update({
    # mass distribution
    "negative mass_per_span": (_sec(0, 1, "mass_per_span")(-1.0),
                               r"^surface\[0\]\.section\[1\]\.mass_per_span: must be >= 0"),
    "mass_per_span on some sections only": (_del("surface", 1, "section", 1, "mass_per_span"),
                                            r"^surface\[1\]\.section\[1\]\.mass_per_span: required on every "
                                            r"section once one gives it \(section\[0\] does\)"),
    "mass_per_span not a number": (_sec(0, 0, "mass_per_span")("heavy"),
                                   r"^surface\[0\]\.section\[0\]\.mass_per_span: must be a number"),
    "mass_axis beyond the chord": (_set(("surface", 0, "mass_axis"))(1.2),
                                   r"^surface\[0\]\.mass_axis: must lie in \[0, 1\] \(got 1\.2\)"),
    "mass_axis without mass": (_massless_vtail_keeping_axis,
                               r"^surface\[2\]\.mass_axis: given, but no section has mass_per_span"),
    "no [mass] and no distribution": (_no_distribution_no_mass,
                                      r"^mass: required field is missing \(or give a mass distribution\)"),
    "distribution without mass": (_zero_distribution, r"^mass: the mass distribution has no mass"),
    "point_mass not an array": (_set(("point_mass",))({"name": "x"}), r"^point_mass: must be an array of tables"),
    "point mass unknown key": (_pm(0, "Jxx")(1.0), r"^point_mass\[0\]\.Jxx: unknown key"),
    "point mass missing source": (_del("point_mass", 2, "source"), r"^point_mass\[2\]\.source: required"),
    "point mass zero mass": (_pm(1, "mass")(0.0), r"^point_mass\[1\]\.mass: must be > 0"),
    "point mass bad position": (_pm(1, "position")([1.0, 2.0]),
                                r"^point_mass\[1\]\.position: must be a list of 3 numbers"),
    "point mass unphysical inertia": (_pm(1, "Ixx")(2.0e7),
                                      r"^point_mass\[1\]\.inertia: own inertia tensor .* is not that of a body"),
    "point mass negative inertia": (_pm(6, "Izz")(-1.0), r"^point_mass\[6\]\.inertia: own inertia tensor"),
    "point mass unknown surface": (_pm(0, "surface")("pylon"),
                                   r"^point_mass\[0\]\.surface: unknown surface 'pylon' "
                                   r"\(surfaces: wing, htail, vtail\)"),
    "mirrored point mass at y = 0": (_pm(1, "mirror")(True),
                                     r"^point_mass\[1\]\.mirror: a mirrored point mass needs y > 0 \(got y = 0\.0\)"),
    "mirrored point mass on an unmirrored surface": (_pm(0, "surface")("vtail"),
                                                     r"^point_mass\[0\]\.mirror: .*attached to a mirrored "
                                                     r"surface \('vtail' is not\)"),
    "duplicate point-mass names": (_pm(3, "name")("passengers"),
                                   r"^point_mass\[3\]\.name: duplicate point-mass name 'passengers' "
                                   r"\(also point_mass\[2\]\)"),
    # monitoring stations
    "station unknown key": (_st(0, "span")(0.1), r"^monitoring_station\[0\]\.span: unknown key"),
    "station missing axes": (_del("monitoring_station", 1, "axes"), r"^monitoring_station\[1\]\.axes: required"),
    "station unknown surface": (_st(1, "surface")("canard"),
                                r"^monitoring_station\[1\]\.surface: unknown surface 'canard'"),
    "station at the tip": (_st(2, "span_fraction")(1.0),
                           r"^monitoring_station\[2\]\.span_fraction: must lie in \[0, 1\) \(got 1\.0\)"),
    "station negative span fraction": (_st(2, "span_fraction")(-0.1),
                                       r"^monitoring_station\[2\]\.span_fraction: must lie in \[0, 1\)"),
    "station bad side": (_st(3, "side")("port"),
                         r"^monitoring_station\[3\]\.side: unknown side 'port' \(choose from right, left\)"),
    "station left on an unmirrored surface": (_st(5, "side")("left"),
                                              r"^monitoring_station\[5\]\.side: 'left' needs a mirrored surface"),
    "station bad axes": (_st(4, "axes")("wind"),
                         r"^monitoring_station\[4\]\.axes: unknown axes 'wind' \(choose from body, local\)"),
    "station axis beyond the chord": (_st(0, "axis_chord_fraction")(-0.5),
                                      r"^monitoring_station\[0\]\.axis_chord_fraction: must lie in \[0, 1\]"),
    "station name not a column name": (_st(1, "name")("wing 25"),
                                       r"^monitoring_station\[1\]\.name: 'wing 25' is not a name of letters, digits "
                                       r"and underscores"),
    "station name longer than 24 characters": (_st(1, "name")("w" * 25),
                                               r"^monitoring_station\[1\]\.name: 'w{25}' is not a name of letters, "
                                               r"digits and underscores \(not starting with a digit\) of at most 24 "
                                               r"characters"),
    "duplicate station names": (_st(5, "name")("wing_50"),
                                r"^monitoring_station\[5\]\.name: duplicate station name 'wing_50' "
                                r"\(also monitoring_station\[2\]\)"),
})


@pytest.mark.parametrize("case", list(CASES))
def test_validation_rule(case):
    mutate, pattern = CASES[case]
    d = default_dict()
    mutate(d)
    with pytest.raises(AircraftError, match=pattern):
        aircraft_from_dict(d)


def test_valid_base_dict_loads():
    """The unmodified dict passes: every validation failure above comes from its mutation."""
    assert aircraft_from_dict(default_dict()) == load_aircraft()


def test_mirrored_surface_may_start_off_centre():
    d = default_dict()
    d["surface"][1]["section"][0]["le"] = [58.46, 0.8, 6.2]
    del d["mass"]  # the shorter tail moves the distribution's CG beyond the [mass] tolerance
    ac = aircraft_from_dict(d)
    assert ac.surface("htail").sections[0].le[1] == 0.8


def test_speed_with_mach_zero_is_valid():
    d = default_dict()
    d["flight"].update(mach=0.0, speed=100.0)
    f = aircraft_from_dict(d).flight
    assert (f.mach, f.speed, f.true_airspeed) == (0.0, 100.0, 100.0)


def test_aircraft_error_is_value_error():
    assert issubclass(AircraftError, ValueError)


def test_bad_toml_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("name = \n", encoding="utf-8")
    with pytest.raises(AircraftError, match="invalid TOML"):
        load_aircraft(p)
