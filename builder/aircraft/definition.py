"""Aircraft definition: lifting-surface geometry, mass properties, flight condition.

The definition is a TOML file laid out like an AVL input file. All lengths are in
metres in the GEOMETRY axes (as in AVL and the NASA CRM tables: x aft, y right, z up),
except the inertia tensor, which is given in FLIGHT-DYNAMICS body axes (x forward,
y right, z down) about the centre of gravity. Angles are degrees in the file
(``incidence_deg``) and radians everywhere in Python.

Schema (every key is required unless marked optional; unknown keys are errors)::

    name  = "..."                 # string
    notes = "..."                 # optional string, free-text provenance
    CD0   = 0.020                 # >= 0, parasite drag coefficient on S_ref (the loads carry CDi)

    [reference]
    S_ref = 383.7                 # m^2, > 0
    c_ref = 7.005                 # m, > 0
    b_ref = 58.76                 # m, > 0
    moment_point = [x, y, z]      # m, geometry axes

    [mass]                        # optional if a mass distribution is given (below)
    mass = 220000.0               # kg, > 0
    cg = [x, y, z]                # m, geometry axes
    Ixx = ...; Iyy = ...; Izz = ...; Ixz = ...   # kg m^2, body axes about the CG
    Ixy = 0.0; Iyz = 0.0          # optional products of inertia (default 0)
    source = "..."                # where the numbers come from
    # Products of inertia are integrals (Ixz = ∫ x z dm), so the tensor is
    # [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]]; it must be
    # positive definite.

    [flight]
    mach = 0.85                   # 0 <= M < 1 (Prandtl-Glauert)
    altitude = 10000.0            # m, pressure altitude (ISA geopotential), [0, 20000]
    speed = 250.0                 # optional true airspeed m/s (> 0); required if mach = 0

    [wake]
    length = 1175.0               # m, wake length behind the trailing edges, > 0

    [presets.NAME]                # one table per preset, at least one
    panel_factor = 1.0            # > 0; multiplies every n_chord and n_span
    wake_panels = 130             # wake panels per strip, >= 2
    wake_uniform = 30             # leading wake panels of TE-panel length, 1..wake_panels

    [[surface]]                   # at least one
    name = "wing"                 # unique
    mirror = true                 # duplicate about y = 0 (AVL YDUPLICATE 0.0); then all y >= 0
    n_chord = 8                   # chordwise panels, >= 1
    chord_spacing = "uniform"     # "uniform" | "cosine"
    trim_incidence = false        # optional (default false); at most one surface true
    mass_axis = 0.40              # optional chord fraction [0, 1] of the line the surface
                                  # mass lies on (default 0.40; only with mass_per_span)
    source = "..."

      [[surface.section]]         # at least two, ordered along the span
      le = [x, y, z]              # leading-edge point, m, geometry axes
      chord = 13.62               # m, > 0
      incidence_deg = 3.0         # deg, streamwise: the chord turns in the x-z plane about y
                                  # through the LE, nose up positive (as AVL; fins: about z)
      n_span = 8                  # panels to the next section, >= 1
                                  # (last section: optional, must be 0 if given)
      span_spacing = "uniform"    # "uniform" | "cosine" | "sine" | "-sine"
                                  # (last section: optional)
      mass_per_span = 1500.0      # optional kg/m, >= 0, per metre of span measured in the
                                  # y-z plane, linear between sections; given on one section
                                  # of a surface, required on all its sections

    [[point_mass]]                # optional, any number
    name = "engine"               # unique
    mass = 8000.0                 # kg, > 0
    position = [x, y, z]          # m, geometry axes (the point mass's own CG)
    Ixx = ...; Iyy = ...; Izz = ...; Ixz = ...; Ixy = ...; Iyz = ...
                                  # optional own inertia about its own CG (default 0), body
                                  # axes, signs as [mass]; PSD with each principal moment at
                                  # most the sum of the other two (a physical body)
    surface = "wing"              # optional: the surface it is attached to; only then it
                                  # counts for that surface's monitoring stations
    mirror = true                 # optional (default false): a copy at -y (own Ixy, Iyz
                                  # negated); needs y > 0 and, if attached, a mirrored surface
    source = "..."

    [[monitoring_station]]        # optional, any number
    name = "wing_50"              # unique
    surface = "wing"              # an existing surface
    span_fraction = 0.5           # [0, 1): 0 = first section, 1 = last section, by length
                                  # along the leading-edge polyline projected on the y-z plane
    side = "right"                # optional "right" (default) | "left" (mirrored surfaces only)
    axes = "local"                # "body" | "local" (defined in builder/aircraft/stations.py)
    axis_chord_fraction = 0.40    # optional [0, 1]: reference point of the moments on the
                                  # cut (default the surface's mass_axis, else 0.25)
    source = "..."

    # A section may give ``incidence_rad`` instead of ``incidence_deg`` (exactly one
    # of the two). Hand-written files use degrees; ``to_toml`` writes radians only
    # when no decimal-degree float reproduces the radian value bit for bit.

Spacing names follow AVL's Sspace: "cosine" clusters panels at both ends of a segment,
"sine" at the far end (next section), "-sine" at this end.

Presets change only the discretisation: every ``n_chord`` and ``n_span`` is multiplied
by ``panel_factor`` and rounded half up (minimum 1; a last-section 0 stays 0), and the
wake panel counts come from the preset.

Mass distribution: surface masses (``mass_per_span``, lying on the line at ``mass_axis``
of the local chord, itself a straight line between sections) and point masses. If any is
given, its totals (mass, CG, inertia tensor about the CG in body axes, including the line
masses' distributed inertia and the point masses' own inertias) are computed. With ``[mass]``
present they must match it within: mass 0.5 %, each CG component 0.5 % of c_ref, each
inertia component (Ixx, Iyy, Izz, Ixz, Ixy, Iyz) 2 % of the largest principal inertia of
``[mass]``; a mismatch is an error naming both numbers, and ``[mass]`` is what the model
uses. Without ``[mass]`` the mass properties come from the distribution (``source`` =
"from the mass distribution"). A surface without ``mass_per_span`` is massless.

Monitoring stations (the cut geometry: :mod:`gustrom.builder.aircraft.stations`): the
reference point lies at ``axis_chord_fraction`` of the local chord at the station's span
position; the cut plane passes through it, normal to the local spanwise direction projected
perpendicular to x (a wing's cut tilts with the dihedral, a fin's is horizontal). Everything
of the station's surface on the station's side in front of the plane is outboard. Without a
mass distribution, or for masses not attached to the surface, the station's inertial loads
are zero (aerodynamic loads only).

Geometric validity of a surface: consecutive spanwise steps (LE to LE, projected on the
y-z plane) must be non-zero and must not reverse direction (dot product > 0); on a
mirrored surface no section may have y < 0 and the surface may not lie wholly in y = 0.
"""

from __future__ import annotations

import importlib.resources
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gustrom.core.atmosphere import ALTITUDE_MAX, ALTITUDE_MIN, Atmosphere, isa
from gustrom.core.errors import InputError
from gustrom.core.frames import geometry_to_body

from .mass_distribution import ZERO_MOMENTS, MassMoments, line_moments, mirror_tensor, point_moments

__all__ = [
    "AircraftError",
    "field_error",
    "Section",
    "Surface",
    "Reference",
    "MassProperties",
    "PointMass",
    "MonitoringStation",
    "FlightCondition",
    "WakeSettings",
    "Aircraft",
    "SPAN_SPACINGS",
    "CHORD_SPACINGS",
    "STATION_SIDES",
    "STATION_AXES",
    "MASS_TOLERANCES",
    "DEFAULT_MASS_AXIS",
    "distribution_moments",
    "available_presets",
    "load_aircraft",
    "read_source",
    "aircraft_from_dict",
]

SPAN_SPACINGS = ("uniform", "cosine", "sine", "-sine")
CHORD_SPACINGS = ("uniform", "cosine")
STATION_SIDES = ("right", "left")
#: A station names trace columns and FMU variables '<station>.<component>'; 24 characters at most keep every
#: FMU variable of a station within the native FMUs' 47-character names ('aero.<station>.M_normal',
#: '<station>.added_mass[6,6]').
STATION_NAME_MAX = 24
STATION_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,%d}" % (STATION_NAME_MAX - 1))
STATION_AXES = ("body", "local")
DEFAULT_MASS_AXIS = 0.40     # chord fraction of a surface's mass line when mass_axis is not given
DEFAULT_STATION_AXIS = 0.25  # chord fraction of a station's reference point on a massless surface
#: Tolerances of a mass distribution against [mass]: relative mass, CG per component as a
#: fraction of c_ref, inertia per component as a fraction of the largest principal inertia.
MASS_TOLERANCES = {"mass": 0.005, "cg": 0.005, "inertia": 0.02}

_MIN_SPAN_STEP = 1e-9  # m; a shorter spanwise step (in the y-z plane) is "zero length"

Vec3 = tuple[float, float, float]


class AircraftError(InputError):
    """Invalid aircraft definition; the message starts with the field path."""


# ---------------------------------------------------------------------------
# Data classes
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Section:
    """One spanwise section of a lifting surface (geometry axes, SI, radians)."""

    le: Vec3
    chord: float
    incidence: float
    n_span: int
    span_spacing: str
    mass_per_span: float | None = None   # kg per m of y-z span; None on a massless surface


@dataclass(frozen=True)
class Surface:
    """A lifting surface: sections ordered along the span plus panelling."""

    name: str
    sections: tuple[Section, ...]
    n_chord: int
    chord_spacing: str
    mirror: bool
    trim_incidence: bool
    source: str
    mass_axis: float | None = None   # chord fraction of the mass line; None on a massless surface

    @property
    def n_strips(self) -> int:
        """Spanwise strips (panel columns) of the surface, including its mirror image."""
        n = sum(s.n_span for s in self.sections)
        return 2 * n if self.mirror else n

    @property
    def sides(self) -> tuple[str, ...]:
        """("right", "left") for a mirrored surface (left = the mirror image), else ("right",)."""
        return STATION_SIDES if self.mirror else STATION_SIDES[:1]

    def mass_line(self, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
        """Mass-line nodes (n, 3), geometry axes, and mass per span (n,) of a massive surface."""
        nodes = np.array([[s.le[0] + self.mass_axis * s.chord, s.le[1], s.le[2]] for s in self.sections])
        if side == "left":
            nodes[:, 1] *= -1.0
        return nodes, np.array([s.mass_per_span for s in self.sections])


@dataclass(frozen=True)
class Reference:
    """Reference area, chord, span and moment point (geometry axes)."""

    S_ref: float
    c_ref: float
    b_ref: float
    moment_point: Vec3


@dataclass(frozen=True)
class MassProperties:
    """Mass, CG (geometry axes) and inertia tensor (body axes x fwd, z down, about the CG)."""

    mass: float
    cg: Vec3
    inertia: tuple[Vec3, Vec3, Vec3]
    source: str = ""


@dataclass(frozen=True)
class PointMass:
    """A lumped mass: position (geometry axes), own inertia about itself (body axes), attachment."""

    name: str
    mass: float
    position: Vec3
    inertia: tuple[Vec3, Vec3, Vec3]
    surface: str | None
    mirror: bool
    source: str

    def copies(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """(position, own inertia) of the mass and, if mirrored, of its image at −y."""
        r, j = np.array(self.position), np.array(self.inertia)
        if not self.mirror:
            return ((r, j),)
        return (r, j), (r * np.array([1.0, -1.0, 1.0]), mirror_tensor(j))


@dataclass(frozen=True)
class MonitoringStation:
    """A load monitoring station: a cut of one side of a surface (resolved defaults)."""

    name: str
    surface: str
    span_fraction: float
    side: str
    axes: str
    axis_chord_fraction: float
    source: str


@dataclass(frozen=True)
class FlightCondition:
    """Mach number, pressure altitude (ISA geopotential, m) and optional explicit true airspeed."""

    mach: float
    altitude: float
    speed: float | None

    @property
    def atmosphere(self) -> Atmosphere:
        """ISA state at the flight altitude."""
        return isa(self.altitude)

    @property
    def true_airspeed(self) -> float:
        """True airspeed in m/s: ``speed`` if given, else Mach times the ISA speed of sound."""
        if self.speed is not None:
            return self.speed
        return self.mach * self.atmosphere.speed_of_sound


@dataclass(frozen=True)
class WakeSettings:
    """Wake discretisation: panels per strip, uniform leading panels, total length (m)."""

    n_panels: int
    n_uniform: int
    length: float


@dataclass(frozen=True)
class Aircraft:
    """A complete, validated and resolved (preset applied) aircraft definition."""

    name: str
    reference: Reference
    mass: MassProperties
    flight: FlightCondition
    CD0: float
    surfaces: tuple[Surface, ...]
    wake: WakeSettings
    preset: str
    notes: str
    point_masses: tuple[PointMass, ...] = ()
    stations: tuple[MonitoringStation, ...] = ()

    @property
    def has_mass_distribution(self) -> bool:
        """True if the definition has point masses or a surface with mass_per_span."""
        return _has_distribution(self.surfaces, self.point_masses)

    @property
    def n_strips(self) -> int:
        """Total spanwise strips over all surfaces (each sheds one wake strip)."""
        return sum(s.n_strips for s in self.surfaces)

    def surface(self, name: str) -> Surface:
        """The surface called ``name`` (KeyError if there is none)."""
        for s in self.surfaces:
            if s.name == name:
                return s
        raise KeyError(name)


# ---------------------------------------------------------------------------
# Field readers (each raises AircraftError naming the path)
# ---------------------------------------------------------------------------


def field_error(path: str, reason: str) -> AircraftError:
    """The error of the field ``path`` (message starting with the field path)."""
    return AircraftError(f"{path}: {reason}")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def _table(value: Any, path: str) -> dict:
    if not isinstance(value, dict):
        raise field_error(path, f"must be a table (got {_describe(value)})")
    return value


def _check_keys(table: dict, allowed: set[str] | tuple[str, ...], path: str) -> None:
    unknown = [k for k in table if k not in allowed]
    if unknown:
        k = unknown[0]
        raise field_error(
            _join(path, str(k)),
            f"unknown key (allowed here: {', '.join(sorted(allowed))})",
        )


def _required(table: dict, key: str, path: str) -> Any:
    if key not in table:
        raise field_error(_join(path, key), "required field is missing")
    return table[key]


def _number(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise field_error(path, f"must be a number (got {_describe(value)})")
    x = float(value)
    if not math.isfinite(x):
        raise field_error(path, f"must be finite (got {value!r})")
    return x


def _positive(value: Any, path: str) -> float:
    x = _number(value, path)
    if not x > 0.0:
        raise field_error(path, f"must be > 0 (got {x!r})")
    return x


def _integer(value: Any, path: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise field_error(path, f"must be an integer (got {_describe(value)})")
    if value < minimum:
        raise field_error(path, f"must be >= {minimum} (got {value!r})")
    return int(value)


def _boolean(value: Any, path: str) -> bool:
    if not isinstance(value, bool):
        raise field_error(path, f"must be true or false (got {_describe(value)})")
    return value


def _string(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise field_error(path, f"must be a string (got {_describe(value)})")
    return value


def _choice(value: Any, path: str, choices: tuple[str, ...], kind: str = "spacing") -> str:
    s = _string(value, path)
    if s not in choices:
        raise field_error(path, f"unknown {kind} {s!r} (choose from {', '.join(choices)})")
    return s


def _fraction(value: Any, path: str, upper_open: bool = False) -> float:
    x = _number(value, path)
    if not (0.0 <= x < 1.0 if upper_open else 0.0 <= x <= 1.0):
        raise field_error(path, f"must lie in [0, 1{')' if upper_open else ']'} (got {x!r})")
    return x


def _vec3(value: Any, path: str) -> Vec3:
    if not isinstance(value, (list, tuple)):
        raise field_error(path, f"must be a list of 3 numbers (got {_describe(value)})")
    if len(value) != 3:
        raise field_error(path, f"must be a list of 3 numbers (got {len(value)} items)")
    x, y, z = (_number(v, f"{path}[{i}]") for i, v in enumerate(value))
    return (x, y, z)


def _array_of_tables(value: Any, path: str) -> list:
    if not isinstance(value, list):
        raise field_error(path, f"must be an array of tables (got {_describe(value)})")
    return value


def _scale_count(n: int, factor: float) -> int:
    """Panel count ``n`` scaled by ``factor``, rounded half up, at least 1 (0 stays 0)."""
    if n == 0:
        return 0
    return max(1, math.floor(n * factor + 0.5))


# ---------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------

_TOP_KEYS = (
    "name", "notes", "CD0", "reference", "mass", "flight", "wake", "presets", "surface",
    "point_mass", "monitoring_station",
)
_REFERENCE_KEYS = ("S_ref", "c_ref", "b_ref", "moment_point")
_MASS_KEYS = ("mass", "cg", "Ixx", "Iyy", "Izz", "Ixz", "Ixy", "Iyz", "source")
_FLIGHT_KEYS = ("mach", "altitude", "speed")
_WAKE_KEYS = ("length",)
_PRESET_KEYS = ("panel_factor", "wake_panels", "wake_uniform")
_SURFACE_KEYS = (
    "name", "mirror", "n_chord", "chord_spacing", "trim_incidence", "mass_axis", "source", "section",
)
_SECTION_KEYS = (
    "le", "chord", "incidence_deg", "incidence_rad", "n_span", "span_spacing", "mass_per_span",
)
_INERTIA_KEYS = ("Ixx", "Iyy", "Izz", "Ixz", "Ixy", "Iyz")
_POINT_MASS_KEYS = ("name", "mass", "position", *_INERTIA_KEYS, "surface", "mirror", "source")
_STATION_KEYS = (
    "name", "surface", "span_fraction", "side", "axes", "axis_chord_fraction", "source",
)


def _parse_reference(data: dict) -> Reference:
    path = "reference"
    t = _table(_required(data, "reference", ""), path)
    _check_keys(t, _REFERENCE_KEYS, path)
    return Reference(
        S_ref=_positive(_required(t, "S_ref", path), f"{path}.S_ref"),
        c_ref=_positive(_required(t, "c_ref", path), f"{path}.c_ref"),
        b_ref=_positive(_required(t, "b_ref", path), f"{path}.b_ref"),
        moment_point=_vec3(_required(t, "moment_point", path), f"{path}.moment_point"),
    )


def _inertia_tensor(t: dict, path: str, required: tuple[str, ...]) -> tuple[Vec3, Vec3, Vec3]:
    """[[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]] from a table (absent optional = 0)."""
    ixx, iyy, izz, ixz, ixy, iyz = (
        _number(_required(t, k, path) if k in required else t.get(k, 0.0), f"{path}.{k}")
        for k in _INERTIA_KEYS
    )
    return ((ixx, -ixy, -ixz), (-ixy, iyy, -iyz), (-ixz, -iyz, izz))


def _eigenvalues(tensor: Any) -> str:
    return ", ".join(f"{e:.6g}" for e in np.linalg.eigvalsh(np.array(tensor)))


def _check_positive_definite(tensor: tuple[Vec3, Vec3, Vec3], path: str, what: str = "") -> None:
    if not np.all(np.linalg.eigvalsh(np.array(tensor)) > 0.0):
        raise field_error(
            path,
            f"{what}tensor [[Ixx,-Ixy,-Ixz],[-Ixy,Iyy,-Iyz],[-Ixz,-Iyz,Izz]] is not positive "
            f"definite (eigenvalues {_eigenvalues(tensor)} kg m^2)",
        )


def _parse_mass(data: dict) -> MassProperties | None:
    """The ``[mass]`` table, or None if it is absent."""
    path = "mass"
    if "mass" not in data:
        return None
    t = _table(data["mass"], path)
    _check_keys(t, _MASS_KEYS, path)
    mass = _positive(_required(t, "mass", path), f"{path}.mass")
    cg = _vec3(_required(t, "cg", path), f"{path}.cg")
    tensor = _inertia_tensor(t, path, ("Ixx", "Iyy", "Izz", "Ixz"))
    source = _string(_required(t, "source", path), f"{path}.source")
    _check_positive_definite(tensor, f"{path}.inertia")
    return MassProperties(mass=mass, cg=cg, inertia=tensor, source=source)


def _parse_flight(data: dict) -> FlightCondition:
    path = "flight"
    t = _table(_required(data, "flight", ""), path)
    _check_keys(t, _FLIGHT_KEYS, path)
    mach = _number(_required(t, "mach", path), f"{path}.mach")
    if not 0.0 <= mach < 1.0:
        raise field_error(f"{path}.mach", f"must satisfy 0 <= mach < 1 (subsonic; got {mach!r})")
    altitude = _number(_required(t, "altitude", path), f"{path}.altitude")
    if not ALTITUDE_MIN <= altitude <= ALTITUDE_MAX:
        raise field_error(
            f"{path}.altitude",
            f"must lie in the ISA range [{ALTITUDE_MIN:g}, {ALTITUDE_MAX:g}] m (got {altitude!r})",
        )
    speed = None
    if "speed" in t:
        speed = _positive(t["speed"], f"{path}.speed")
    elif mach == 0.0:
        raise field_error(f"{path}.speed", "required when mach = 0 (no airspeed otherwise)")
    return FlightCondition(mach=mach, altitude=altitude, speed=speed)


def _parse_presets(data: dict) -> dict[str, tuple[float, int, int]]:
    path = "presets"
    t = _table(_required(data, "presets", ""), path)
    if not t:
        raise field_error(path, "at least one preset is required")
    out: dict[str, tuple[float, int, int]] = {}
    for name, p in t.items():
        pp = f"{path}.{name}"
        p = _table(p, pp)
        _check_keys(p, _PRESET_KEYS, pp)
        factor = _positive(_required(p, "panel_factor", pp), f"{pp}.panel_factor")
        n_panels = _integer(_required(p, "wake_panels", pp), f"{pp}.wake_panels", 2)
        n_uniform = _integer(_required(p, "wake_uniform", pp), f"{pp}.wake_uniform", 1)
        if n_uniform > n_panels:
            raise field_error(
                f"{pp}.wake_uniform",
                f"must be <= wake_panels = {n_panels} (got {n_uniform})",
            )
        out[name] = (factor, n_panels, n_uniform)
    return out


def _parse_section(t: Any, path: str, last: bool, factor: float) -> Section:
    t = _table(t, path)
    _check_keys(t, _SECTION_KEYS, path)
    le = _vec3(_required(t, "le", path), f"{path}.le")
    chord = _positive(_required(t, "chord", path), f"{path}.chord")
    has_deg, has_rad = "incidence_deg" in t, "incidence_rad" in t
    if has_deg and has_rad:
        raise field_error(f"{path}.incidence_rad", "give either incidence_deg or incidence_rad, not both")
    if has_rad:
        incidence = _number(t["incidence_rad"], f"{path}.incidence_rad")
    else:
        incidence = math.radians(
            _number(_required(t, "incidence_deg", path), f"{path}.incidence_deg")
        )
    if last:
        n_span = 0
        if "n_span" in t:
            n_span = _integer(t["n_span"], f"{path}.n_span", 0)
            if n_span != 0:
                raise field_error(
                    f"{path}.n_span",
                    f"the last section has no panels after it; must be 0 or absent (got {n_span})",
                )
        spacing = "uniform"
        if "span_spacing" in t:
            spacing = _choice(t["span_spacing"], f"{path}.span_spacing", SPAN_SPACINGS)
    else:
        n_span = _integer(_required(t, "n_span", path), f"{path}.n_span", 1)
        spacing = _choice(_required(t, "span_spacing", path), f"{path}.span_spacing", SPAN_SPACINGS)
    mass_per_span = None
    if "mass_per_span" in t:
        mass_per_span = _number(t["mass_per_span"], f"{path}.mass_per_span")
        if mass_per_span < 0.0:
            raise field_error(f"{path}.mass_per_span", f"must be >= 0 (got {mass_per_span!r})")
    return Section(
        le=le,
        chord=chord,
        incidence=incidence,
        n_span=_scale_count(n_span, factor),
        span_spacing=spacing,
        mass_per_span=mass_per_span,
    )


def _check_surface_geometry(sections: tuple[Section, ...], mirror: bool, path: str) -> None:
    steps = []
    for j in range(1, len(sections)):
        a, b = sections[j - 1].le, sections[j].le
        dy, dz = b[1] - a[1], b[2] - a[2]
        if math.hypot(dy, dz) <= _MIN_SPAN_STEP:
            raise field_error(
                f"{path}.section[{j}].le",
                f"zero-length spanwise step from section[{j - 1}] "
                f"(y-z distance {math.hypot(dy, dz):.3g} m)",
            )
        steps.append((dy, dz))
    for j in range(1, len(steps)):
        (y0, z0), (y1, z1) = steps[j - 1], steps[j]
        if y0 * y1 + z0 * z1 <= 0.0:
            raise field_error(
                f"{path}.section[{j + 1}].le",
                f"surface crosses itself: the step section[{j}] -> section[{j + 1}] "
                f"reverses the spanwise direction of section[{j - 1}] -> section[{j}] "
                "(dot product of y-z steps <= 0)",
            )
    if mirror:
        for j, s in enumerate(sections):
            if s.le[1] < 0.0:
                raise field_error(
                    f"{path}.section[{j}].le",
                    f"y = {s.le[1]!r} < 0 on a mirrored surface (mirror about y = 0 needs y >= 0)",
                )
        if all(s.le[1] == 0.0 for s in sections):
            raise field_error(
                f"{path}.mirror",
                "the surface lies in the plane y = 0, so its mirror image would coincide with it",
            )


def _parse_mass_axis(t: dict, sections: tuple[Section, ...], path: str) -> float | None:
    """The surface's mass_axis (default 0.40) if its sections carry mass_per_span, else None."""
    given = [j for j, s in enumerate(sections) if s.mass_per_span is not None]
    if given and len(given) < len(sections):
        j = next(j for j, s in enumerate(sections) if s.mass_per_span is None)
        raise field_error(
            f"{path}.section[{j}].mass_per_span",
            f"required on every section once one gives it (section[{given[0]}] does)",
        )
    if not given:
        if "mass_axis" in t:
            raise field_error(f"{path}.mass_axis", "given, but no section has mass_per_span")
        return None
    return _fraction(t["mass_axis"], f"{path}.mass_axis") if "mass_axis" in t else DEFAULT_MASS_AXIS


def _parse_surface(t: Any, path: str, factor: float) -> Surface:
    t = _table(t, path)
    _check_keys(t, _SURFACE_KEYS, path)
    name = _string(_required(t, "name", path), f"{path}.name")
    mirror = _boolean(_required(t, "mirror", path), f"{path}.mirror")
    n_chord = _integer(_required(t, "n_chord", path), f"{path}.n_chord", 1)
    chord_spacing = _choice(
        _required(t, "chord_spacing", path), f"{path}.chord_spacing", CHORD_SPACINGS
    )
    trim = _boolean(t["trim_incidence"], f"{path}.trim_incidence") if "trim_incidence" in t else False
    source = _string(_required(t, "source", path), f"{path}.source")
    raw = _array_of_tables(_required(t, "section", path), f"{path}.section")
    if len(raw) < 2:
        raise field_error(f"{path}.section", f"a surface needs at least 2 sections (got {len(raw)})")
    sections = tuple(
        _parse_section(s, f"{path}.section[{j}]", j == len(raw) - 1, factor)
        for j, s in enumerate(raw)
    )
    _check_surface_geometry(sections, mirror, path)
    return Surface(
        name=name,
        sections=sections,
        n_chord=_scale_count(n_chord, factor),
        chord_spacing=chord_spacing,
        mirror=mirror,
        trim_incidence=trim,
        source=source,
        mass_axis=_parse_mass_axis(t, sections, path),
    )


def _check_unique(names: list[str], path: str, what: str) -> None:
    seen: dict[str, int] = {}
    for i, n in enumerate(names):
        if n in seen:
            raise field_error(f"{path}[{i}].name", f"duplicate {what} name {n!r} (also {path}[{seen[n]}])")
        seen[n] = i


def _surface_ref(value: Any, path: str, surfaces: dict[str, Surface]) -> Surface:
    name = _string(value, path)
    if name not in surfaces:
        raise field_error(path, f"unknown surface {name!r} (surfaces: {', '.join(surfaces)})")
    return surfaces[name]


def _check_physical_inertia(tensor: tuple[Vec3, Vec3, Vec3], path: str) -> None:
    """Own inertia of a body: eigenvalues >= 0, each at most the sum of the other two."""
    eig = np.linalg.eigvalsh(np.array(tensor))
    tol = 1e-12 * max(float(np.abs(eig).max()), 1.0)
    if eig[0] < -tol or eig[2] > eig[0] + eig[1] + tol:
        raise field_error(
            path,
            "own inertia tensor [[Ixx,-Ixy,-Ixz],[-Ixy,Iyy,-Iyz],[-Ixz,-Iyz,Izz]] is not that of a "
            "body (principal moments must be >= 0, each at most the sum of the other two; got "
            f"{_eigenvalues(tensor)} kg m^2)",
        )


def _parse_point_mass(t: Any, path: str, surfaces: dict[str, Surface]) -> PointMass:
    t = _table(t, path)
    _check_keys(t, _POINT_MASS_KEYS, path)
    name = _string(_required(t, "name", path), f"{path}.name")
    mass = _positive(_required(t, "mass", path), f"{path}.mass")
    position = _vec3(_required(t, "position", path), f"{path}.position")
    inertia = _inertia_tensor(t, path, ())
    _check_physical_inertia(inertia, f"{path}.inertia")
    surface = _surface_ref(t["surface"], f"{path}.surface", surfaces) if "surface" in t else None
    mirror = _boolean(t["mirror"], f"{path}.mirror") if "mirror" in t else False
    if mirror and not position[1] > 0.0:
        raise field_error(f"{path}.mirror", f"a mirrored point mass needs y > 0 (got y = {position[1]!r})")
    if mirror and surface is not None and not surface.mirror:
        raise field_error(
            f"{path}.mirror",
            f"a mirrored point mass must be attached to a mirrored surface ({surface.name!r} is not)",
        )
    return PointMass(
        name=name, mass=mass, position=position, inertia=inertia,
        surface=surface.name if surface else None, mirror=mirror,
        source=_string(_required(t, "source", path), f"{path}.source"),
    )


def _parse_station(t: Any, path: str, surfaces: dict[str, Surface]) -> MonitoringStation:
    t = _table(t, path)
    _check_keys(t, _STATION_KEYS, path)
    name = _string(_required(t, "name", path), f"{path}.name")
    if not STATION_NAME.fullmatch(name):
        raise field_error(f"{path}.name", f"{name!r} is not a name of letters, digits and underscores (not starting "
                          f"with a digit) of at most {STATION_NAME_MAX} characters: it names the trace columns and FMU "
                          "variables '<station>.<component>'")
    surface = _surface_ref(_required(t, "surface", path), f"{path}.surface", surfaces)
    fraction = _fraction(_required(t, "span_fraction", path), f"{path}.span_fraction", upper_open=True)
    side = _choice(t["side"], f"{path}.side", STATION_SIDES, "side") if "side" in t else "right"
    if side == "left" and not surface.mirror:
        raise field_error(f"{path}.side", f"'left' needs a mirrored surface ({surface.name!r} is not)")
    axes = _choice(_required(t, "axes", path), f"{path}.axes", STATION_AXES, "axes")
    default_axis = surface.mass_axis if surface.mass_axis is not None else DEFAULT_STATION_AXIS
    axis = (_fraction(t["axis_chord_fraction"], f"{path}.axis_chord_fraction")
            if "axis_chord_fraction" in t else default_axis)
    return MonitoringStation(
        name=name, surface=surface.name, span_fraction=fraction, side=side, axes=axes,
        axis_chord_fraction=axis, source=_string(_required(t, "source", path), f"{path}.source"),
    )


def _optional_tables(data: dict, key: str) -> list:
    return _array_of_tables(data[key], key) if key in data else []


def distribution_moments(surfaces: tuple[Surface, ...], point_masses: tuple[PointMass, ...]) -> MassMoments:
    """Moments of the whole mass distribution in body-axes orientation about the geometry origin."""
    origin = np.zeros(3)
    total = ZERO_MOMENTS
    for surface in surfaces:
        if surface.mass_axis is not None:
            for side in surface.sides:
                nodes, mu = surface.mass_line(side)
                total = total + line_moments(geometry_to_body(nodes, origin), mu)
    for pm in point_masses:
        for r, j in pm.copies():
            total = total + point_moments(pm.mass, geometry_to_body(r, origin), j)
    return total


def _has_distribution(surfaces: tuple[Surface, ...], point_masses: tuple[PointMass, ...]) -> bool:
    return bool(point_masses) or any(s.mass_axis is not None for s in surfaces)


def _mass_properties(moments: MassMoments, source: str) -> MassProperties:
    """Mass, CG (geometry axes) and inertia about the CG (body axes) of distribution moments."""
    c = moments.cg
    j = moments.about(c).inertia()
    ixx, iyy, izz, ixz, ixy, iyz = j[0, 0], j[1, 1], j[2, 2], -j[0, 2], -j[0, 1], -j[1, 2]
    tensor = ((ixx, -ixy, -ixz), (-ixy, iyy, -iyz), (-ixz, -iyz, izz))
    cg = geometry_to_body(c, np.zeros(3))          # the flip is its own inverse
    return MassProperties(
        mass=moments.mass, cg=tuple(float(x) for x in cg),
        inertia=tuple(tuple(float(x) for x in row) for row in tensor), source=source,
    )


def _check_mass(given: MassProperties, derived: MassProperties, c_ref: float) -> None:
    """[mass] against the distribution's totals within MASS_TOLERANCES (error names both)."""
    tol = MASS_TOLERANCES
    if abs(derived.mass - given.mass) > tol["mass"] * given.mass:
        raise field_error(
            "mass.mass",
            f"the mass distribution gives {derived.mass:.6g} kg, [mass] says {given.mass:.6g} kg "
            f"(differ by {100 * abs(derived.mass / given.mass - 1):.3g} %, tolerance "
            f"{100 * tol['mass']:g} %)",
        )
    for i in range(3):
        d, g = derived.cg[i], given.cg[i]
        if abs(d - g) > tol["cg"] * c_ref:
            raise field_error(
                f"mass.cg[{i}]",
                f"the mass distribution gives {d:.6g} m, [mass] says {g:.6g} m (differ by "
                f"{abs(d - g):.3g} m, tolerance {100 * tol['cg']:g} % of c_ref = {tol['cg'] * c_ref:.3g} m)",
            )
    limit = tol["inertia"] * float(np.linalg.eigvalsh(np.array(given.inertia))[-1])
    for key, (i, k, sign) in _INERTIA_INDEX.items():
        d, g = sign * derived.inertia[i][k] + 0.0, sign * given.inertia[i][k] + 0.0  # no "-0"
        if abs(d - g) > limit:
            raise field_error(
                f"mass.{key}",
                f"the mass distribution gives {d:.6g} kg m^2, [mass] says {g:.6g} kg m^2 (differ by "
                f"{abs(d - g):.3g}, tolerance {100 * tol['inertia']:g} % of the largest principal "
                f"inertia = {limit:.3g} kg m^2)",
            )


_INERTIA_INDEX = {
    "Ixx": (0, 0, 1.0), "Iyy": (1, 1, 1.0), "Izz": (2, 2, 1.0),
    "Ixz": (0, 2, -1.0), "Ixy": (0, 1, -1.0), "Iyz": (1, 2, -1.0),
}


def _resolve_mass(given: MassProperties | None, surfaces: tuple[Surface, ...],
                  point_masses: tuple[PointMass, ...], c_ref: float) -> MassProperties:
    """[mass] checked against the distribution, or the distribution's totals if [mass] is absent."""
    if not _has_distribution(surfaces, point_masses):
        if given is None:
            raise field_error("mass", "required field is missing (or give a mass distribution)")
        return given
    moments = distribution_moments(surfaces, point_masses)
    if not moments.mass > 0.0:
        raise field_error("mass", "the mass distribution has no mass (every mass_per_span is 0)")
    derived = _mass_properties(moments, "from the mass distribution")
    if given is None:
        _check_positive_definite(derived.inertia, "mass.inertia", "derived from the mass distribution: ")
        return derived
    _check_mass(given, derived, c_ref)
    return given


def aircraft_from_dict(data: dict, preset: str = "default") -> Aircraft:
    """Validate a definition (the parsed TOML as a dict) and resolve ``preset``.

    Raises :class:`AircraftError` naming the first bad field and the reason.
    """
    data = _table(data, "<aircraft>")
    _check_keys(data, _TOP_KEYS, "")
    name = _string(_required(data, "name", ""), "name")
    notes = _string(data["notes"], "notes") if "notes" in data else ""
    cd0 = _number(_required(data, "CD0", ""), "CD0")
    if cd0 < 0.0:
        raise field_error("CD0", f"must be >= 0 (got {cd0!r})")
    reference = _parse_reference(data)
    given_mass = _parse_mass(data)
    flight = _parse_flight(data)

    wt = _table(_required(data, "wake", ""), "wake")
    _check_keys(wt, _WAKE_KEYS, "wake")
    wake_length = _positive(_required(wt, "length", "wake"), "wake.length")

    presets = _parse_presets(data)
    if preset not in presets:
        raise field_error(
            "preset",
            f"unknown preset {preset!r} (available: {', '.join(presets)})",
        )
    factor, n_panels, n_uniform = presets[preset]

    raw = _array_of_tables(_required(data, "surface", ""), "surface")
    if not raw:
        raise field_error("surface", "at least one surface is required")
    surfaces = tuple(_parse_surface(s, f"surface[{i}]", factor) for i, s in enumerate(raw))
    _check_unique([s.name for s in surfaces], "surface", "surface")
    trims = [i for i, s in enumerate(surfaces) if s.trim_incidence]
    if len(trims) > 1:
        raise field_error(
            f"surface[{trims[1]}].trim_incidence",
            f"at most one surface may have trim_incidence = true "
            f"(surfaces {', '.join(str(i) for i in trims)} do)",
        )
    by_name = {s.name: s for s in surfaces}
    point_masses = tuple(
        _parse_point_mass(t, f"point_mass[{i}]", by_name)
        for i, t in enumerate(_optional_tables(data, "point_mass"))
    )
    _check_unique([p.name for p in point_masses], "point_mass", "point-mass")
    stations = tuple(
        _parse_station(t, f"monitoring_station[{i}]", by_name)
        for i, t in enumerate(_optional_tables(data, "monitoring_station"))
    )
    _check_unique([s.name for s in stations], "monitoring_station", "station")
    return Aircraft(
        name=name,
        reference=reference,
        mass=_resolve_mass(given_mass, surfaces, point_masses, reference.c_ref),
        flight=flight,
        CD0=cd0,
        surfaces=surfaces,
        wake=WakeSettings(n_panels=n_panels, n_uniform=n_uniform, length=wake_length),
        preset=preset,
        notes=notes,
        point_masses=point_masses,
        stations=stations,
    )


def read_source(source: str | Path) -> dict:
    """The parsed TOML of an aircraft source: "default" (the packaged aircraft) or a path."""
    if isinstance(source, str) and source == "default":
        res = importlib.resources.files("gustrom.builder.aircraft").joinpath("data/default_aircraft.toml")
        text, label = res.read_text(encoding="utf-8"), "default_aircraft.toml"
    else:
        p = Path(source)
        try:
            text, label = p.read_text(encoding="utf-8"), str(p)
        except OSError as exc:
            raise AircraftError(f"{p}: cannot read the aircraft file: {exc.strerror or exc}") from exc
        except UnicodeDecodeError as exc:
            raise AircraftError(f"{p}: not a UTF-8 text file ({exc})") from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AircraftError(f"{label}: invalid TOML: {exc}") from exc


def available_presets(source: str | Path = "default") -> list[str]:
    """Names of the presets defined in ``source`` ("default" = the packaged aircraft)."""
    data = read_source(source)
    return list(_parse_presets(_table(data, "<aircraft>")))


def load_aircraft(source: str | Path = "default", preset: str = "default") -> Aircraft:
    """Load and validate an aircraft TOML file and apply ``preset``.

    ``source`` is a path, or "default" for the packaged ``builder/aircraft/data/default_aircraft.toml``.
    """
    return aircraft_from_dict(read_source(source), preset=preset)
