"""The campaign file of `gustrom campaign CAMPAIGN.toml`: flight points × mass cases, one build and sweep each.

Schema (unknown keys are errors; paths relative to the campaign file)::

    aircraft = "default"          # optional: "default" (built in) or an aircraft TOML file
    preset = "default"            # optional: the aircraft's preset of every point

    [build]                       # optional: options of every point's build (BuildOptions): variant,
                                  # pod_kind, n_snapshots, k_max, dt, t_gust, t_initial, station_spacing,
                                  # nonlinear, fmus, report_figures (here both default false: no
                                  # FMUs, the build report without figures; the sweep draws its own)
    [sweep]                       # optional: h_count (default 25), fg (default the build's F_g)

    [flight]                      # the flight points as a grid: every combination of the lists ...
    mach = [0.80, 0.85]
    altitude = [8000.0, 10000.0]  # m
    speed = [240.0]               # optional, m/s TAS (as the aircraft's [flight] speed)

    [[flight_point]]              # ... or as a list (exactly one of [flight] and [[flight_point]])
    name = "cruise"               # optional (default from the values, e.g. "M0.85_h10000")
    mach = 0.85
    altitude = 10000.0
    speed = 250.0                 # optional

    [[mass_case]]                 # optional, any number; none: the aircraft's own mass ("nominal")
    name = "no_cargo"             # required
    remove_point_masses = ["cargo"]   # optional: point masses of the aircraft taken away
    [[mass_case.point_mass]]      # optional: point masses added, as the aircraft's [[point_mass]]
    [mass_case.mass]              # optional: replaces the aircraft's [mass], same fields

Every point is a flight point with a mass case, named ``<flight point>/<mass case>``. A flight
point replaces the aircraft's ``[flight]``. The mass rule: a mass case's point masses are
removed from and added to the aircraft's mass distribution; its ``[mass]``, if given, replaces
the aircraft's. When a case changes the distribution and gives no ``[mass]``, the aircraft's
``[mass]`` (which described the old distribution) is dropped, so the mass, CG and inertia come
from the new distribution; a ``[mass]`` given beside a distribution must agree with it within the
aircraft's tolerances (:data:`~gustrom.builder.aircraft.definition.MASS_TOLERANCES`). Changing the
distribution needs an aircraft that has one.

A file that breaks the schema is refused whole (InputError naming the key). A point the aircraft
definition refuses (a Mach number out of range, a mass case that disagrees with its distribution)
is kept, with the reason, and fails alone. Each point carries a content key: the SHA-256 of
gustrom's version, its resolved aircraft, preset, build and sweep options (:func:`point_key`).
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from gustrom.builder.aircraft.definition import aircraft_from_dict, read_source
from gustrom.builder.aircraft.toml_writer import to_toml
from gustrom.core.errors import InputError
from gustrom.core.version import VERSION

from .build import BuildOptions
from .sweep import DEFAULT_H_COUNT

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")   #: flight-point and mass-case names: folder names anywhere
NOMINAL = "nominal"                          #: the mass case of a campaign without [[mass_case]]
TOP_KEYS = {"aircraft", "preset", "build", "sweep", "flight", "flight_point", "mass_case"}
FLIGHT_KEYS = ("mach", "altitude", "speed")
MASS_CASE_KEYS = {"name", "remove_point_masses", "point_mass", "mass"}
SWEEP_KEYS = {"h_count", "fg"}
#: BuildOptions a campaign may set (aircraft and preset are the campaign's own keys)
BUILD_KEYS = tuple(f.name for f in fields(BuildOptions) if f.name not in ("aircraft", "preset"))


@dataclass(frozen=True)
class PointSpec:
    """One point of a campaign, everything its task needs (plain data: it travels to a dask worker)."""

    name: str
    flight_point: str
    mass_case: str
    flight: dict[str, float]          # the [flight] table of the point
    aircraft_toml: str                # the point's resolved aircraft (to_toml); "" if it was refused
    preset: str
    options: dict[str, Any]           # BuildOptions fields
    h_count: int
    fg: float | None
    key: str                          # point_key
    refused: str | None = None        # why the aircraft definition refused the point


@dataclass(frozen=True)
class Campaign:
    """A campaign file read and checked: its points in grid order (flight points, then mass cases)."""

    source: Path
    aircraft: str
    preset: str
    points: tuple[PointSpec, ...]


def fail(where: str, reason: str) -> InputError:
    return InputError(f"campaign file: {where}: {reason}")


def _keys(table: Any, allowed: set[str] | tuple[str, ...], where: str) -> dict:
    if not isinstance(table, dict):
        raise fail(where, f"must be a table, got {table!r}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise fail(where, f"unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")
    return table


def _name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not NAME.match(value):
        raise fail(where, f"a name of letters, digits, '_', '.' and '-' (first a letter or digit) is required, "
                          f"got {value!r}")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(where, f"must be a number, got {value!r}")
    return float(value)


def _unique(names: list[str], where: str) -> None:
    seen = [n for i, n in enumerate(names) if n in names[:i]]
    if seen:
        raise fail(where, f"names must be unique, {seen[0]!r} is given twice")


def flight_name(flight: dict[str, float]) -> str:
    """The default name of a flight point, e.g. ``M0.85_h10000`` or ``M0.3_h1000_V120``."""
    name = f"M{flight['mach']:g}_h{flight['altitude']:g}"
    return name + (f"_V{flight['speed']:g}" if "speed" in flight else "")


def flight_points(data: dict) -> list[tuple[str, dict[str, float]]]:
    """(name, [flight] table) of every flight point: the grid of ``[flight]`` or the list ``[[flight_point]]``."""
    if ("flight" in data) == ("flight_point" in data):
        raise fail("flight", "give the flight points either as a grid [flight] or as a list [[flight_point]]")
    if "flight" in data:
        grid = _keys(data["flight"], FLIGHT_KEYS, "flight")
        axes = []
        for k in FLIGHT_KEYS:
            if k not in grid:
                if k == "speed":
                    continue
                raise fail(f"flight.{k}", "a list of values is required")
            values = grid[k]
            if not isinstance(values, list) or not values:
                raise fail(f"flight.{k}", f"must be a non-empty list of numbers, got {values!r}")
            axes.append([(k, _number(v, f"flight.{k}[{i}]")) for i, v in enumerate(values)])
        points = [dict(combo) for combo in itertools.product(*axes)]
        named = [(flight_name(p), p) for p in points]
    else:
        rows = data["flight_point"]
        if not isinstance(rows, list) or not rows:
            raise fail("flight_point", "must be a non-empty list of tables")
        named = []
        for i, row in enumerate(rows):
            where = f"flight_point[{i}]"
            row = _keys(row, ("name", *FLIGHT_KEYS), where)
            for k in ("mach", "altitude"):
                if k not in row:
                    raise fail(f"{where}.{k}", "required")
            p = {k: _number(row[k], f"{where}.{k}") for k in FLIGHT_KEYS if k in row}
            named.append((_name(row["name"], f"{where}.name") if "name" in row else flight_name(p), p))
    names = [n for n, _ in named]
    _unique(names, "flight points")
    for n in names:
        _name(n, f"flight point {n!r}")
    return named


def mass_cases(data: dict) -> list[tuple[str, dict]]:
    """(name, table) of every mass case; ``[(NOMINAL, {})]`` without ``[[mass_case]]``."""
    rows = data.get("mass_case", [])
    if not isinstance(rows, list):
        raise fail("mass_case", "must be a list of tables [[mass_case]]")
    if not rows:
        return [(NOMINAL, {})]
    cases = []
    for i, row in enumerate(rows):
        where = f"mass_case[{i}]"
        row = _keys(row, MASS_CASE_KEYS, where)
        if "name" not in row:
            raise fail(f"{where}.name", "required")
        removed = row.get("remove_point_masses", [])
        if not isinstance(removed, list) or not all(isinstance(r, str) for r in removed):
            raise fail(f"{where}.remove_point_masses", f"must be a list of point-mass names, got {removed!r}")
        if not isinstance(row.get("point_mass", []), list):
            raise fail(f"{where}.point_mass", "must be a list of tables [[mass_case.point_mass]]")
        if "mass" in row and not isinstance(row["mass"], dict):
            raise fail(f"{where}.mass", "must be a table [mass_case.mass]")
        cases.append((_name(row["name"], f"{where}.name"), row))
    _unique([n for n, _ in cases], "mass cases")
    return cases


def apply_mass_case(aircraft: dict, case: dict) -> dict:
    """The aircraft's TOML data with the mass case applied (module docstring: the mass rule)."""
    data = copy.deepcopy(aircraft)
    removed, added = case.get("remove_point_masses", []), case.get("point_mass", [])
    if removed or added:
        has_distribution = bool(data.get("point_mass")) or any(
            "mass_per_span" in sec for s in data.get("surface", []) for sec in s.get("section", []))
        if not has_distribution:
            raise InputError("the aircraft has no mass distribution to remove point masses from or add them to; "
                             "give the mass case a [mass_case.mass] table instead")
        present = [p.get("name") for p in data.get("point_mass", [])]
        missing = [r for r in removed if r not in present]
        if missing:
            raise InputError(f"remove_point_masses: the aircraft has no point mass {', '.join(map(repr, missing))} "
                             f"(it has {', '.join(map(repr, present)) or 'none'})")
        data["point_mass"] = [p for p in data.get("point_mass", []) if p.get("name") not in removed] + list(added)
        data.pop("mass", None)
    if "mass" in case:
        data["mass"] = case["mass"]
    return data


def point_key(aircraft_toml: str, preset: str, options: dict[str, Any], h_count: int, fg: float | None) -> str:
    """SHA-256 of everything a point's result depends on: gustrom's version and the point's inputs."""
    payload = {"gustrom": VERSION, "aircraft": aircraft_toml, "preset": preset, "options": options,
               "sweep": {"h_count": h_count, "fg": fg}}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def build_options(data: dict, aircraft: str, preset: str) -> dict[str, Any]:
    """The BuildOptions fields of every point ([build] over the defaults; fmus and report_figures false unless
    asked)."""
    table = _keys(data.get("build", {}), BUILD_KEYS, "build")
    options = asdict(BuildOptions(aircraft=aircraft, preset=preset, fmus=False, report_figures=False))
    options.update(table)
    try:
        BuildOptions(**options).check_settings()
    except InputError as exc:
        raise fail("build", str(exc)) from None
    except TypeError as exc:
        raise fail("build", str(exc)) from None
    return options


def sweep_options(data: dict) -> tuple[int, float | None]:
    table = _keys(data.get("sweep", {}), SWEEP_KEYS, "sweep")
    count = table.get("h_count", DEFAULT_H_COUNT)
    if isinstance(count, bool) or not isinstance(count, int):
        raise fail("sweep.h_count", f"must be a whole number, got {count!r}")
    fg = _number(table["fg"], "sweep.fg") if "fg" in table else None
    return count, fg


def resolve_point(base: dict, flight: tuple[str, dict], case: tuple[str, dict], preset: str,
                  options: dict[str, Any], h_count: int, fg: float | None) -> PointSpec:
    """One point: the aircraft with its [flight] and mass case, resolved (or refused, with the reason)."""
    (f_name, f_table), (m_name, m_table) = flight, case
    name = f"{f_name}/{m_name}"
    try:
        data = apply_mass_case(base, m_table)
        data["flight"] = dict(f_table)
        text = to_toml(aircraft_from_dict(data, preset))
        refused = None
    except InputError as exc:
        text, refused = "", str(exc)
    return PointSpec(name=name, flight_point=f_name, mass_case=m_name, flight=dict(f_table), aircraft_toml=text,
                     preset=preset, options=options, h_count=h_count, fg=fg,
                     key=point_key(text or json.dumps({"flight": f_table, "mass_case": m_table}, sort_keys=True),
                                   preset, options, h_count, fg), refused=refused)


def read_campaign(path: str | Path) -> Campaign:
    """The campaign file ``path`` read and checked (module docstring); InputError naming the first bad key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: campaign file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the campaign file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: invalid TOML: {exc}") from None
    _keys(data, TOP_KEYS, "top level")
    aircraft = data.get("aircraft", "default")
    if not isinstance(aircraft, str):
        raise fail("aircraft", f"must be 'default' or a file name, got {aircraft!r}")
    if aircraft != "default":
        aircraft = str((path.parent / aircraft).resolve())
    preset = data.get("preset", "default")
    if not isinstance(preset, str):
        raise fail("preset", f"must be a preset name, got {preset!r}")
    base = read_source(aircraft)
    aircraft_from_dict(base, preset)                  # the aircraft itself must be valid
    options = build_options(data, aircraft, preset)
    h_count, fg = sweep_options(data)
    points = tuple(resolve_point(base, f, m, preset, options, h_count, fg)
                   for f, m in itertools.product(flight_points(data), mass_cases(data)))
    return Campaign(source=path, aircraft=aircraft, preset=preset, points=points)
