"""The signals of gustrom: names, SI units and descriptions, in one table.

Every trace (FOM and ROM runs, FMU co-simulations recorded by the harness), every ROM output and
every ROM FMU variable takes its name, unit and description from here (docs/design.md §4 for the
frames and signs). Units are spelt as FMI unit names ("N.m", "m/s2").

* :data:`TRACE_SIGNALS` — the columns of a trace, in order: the rigid-body displacement χ and its
  rate in the trimmed stability frame, the body-axis aerodynamic load perturbations about the CG,
  ΔC_L, ΔC_m, the load-factor increment and the six generalised forces.
* :func:`station_signals` — the aircraft-dependent columns that follow them: the load increments
  ``<station>.<component>`` at each monitoring station (:data:`STATION_LOAD_NAMES`; N, N.m).
* :data:`COUPLED_ROM_VARIABLES` / :data:`AERO_ROM_VARIABLES` — the FMU output name of each
  trace signal that CoupledGustROM / GustROM publishes; :func:`coupled_rom_variables` /
  :func:`aero_rom_variables` add the station loads of a build (``<station>.<component>``,
  GustROM ``aero.<station>.<component>``), :func:`stations_of` finds the stations in a model's outputs.
* :func:`gust_inputs`, :data:`MOTION_INPUTS` — the ROM inputs and the inputs carrying their rates
  (:func:`gust_directions`: a ROM may take the vertical and the lateral gust at once).
* :data:`INITIAL_PARAMETERS`, :func:`station_parameter`, :func:`added_mass_parameter` — the
  parameters of the ROM FMUs (pythonfmu and native).
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

GAF_UNIT = "N/kg^0.5"
AXES = ("x", "y", "z")
ANGLES = ("phi", "theta", "psi")
_ANGLE_TEXT = {"phi": "roll", "theta": "pitch", "psi": "heading"}
_AXIS_TEXT = {"x": "x (along the trimmed flight path)", "y": "y (right)", "z": "z (down)"}


@dataclass(frozen=True)
class Signal:
    """One named quantity: its name, SI unit (FMI spelling) and a description."""

    name: str
    unit: str
    description: str


def _trace_signals() -> tuple[Signal, ...]:
    s = [Signal(a, "m", f"CG displacement from the trimmed path along stability {_AXIS_TEXT[a]}") for a in AXES]
    s += [Signal(a, "rad", f"{_ANGLE_TEXT[a]} angle perturbation (trimmed stability axes)") for a in ANGLES]
    s += [Signal(f"{a}_dot", "m/s", f"rate of {a}") for a in AXES]
    s += [Signal(f"{a}_dot", "rad/s", f"rate of {a}") for a in ANGLES]
    s += [Signal(f"F{a}", "N", f"aerodynamic force perturbation along body {a}, about the CG") for a in AXES]
    s += [Signal(f"M{a}", "N.m", f"aerodynamic moment perturbation about body {a} through the CG") for a in AXES]
    s += [Signal("CL", "1", "lift coefficient increment"),
          Signal("Cm", "1", "pitching-moment coefficient increment about the moment reference point"),
          Signal("load_factor", "1", "aerodynamic load-factor increment -dF_z/(m g)")]
    s += [Signal(f"gaf{i}", GAF_UNIT, f"generalised force of mass-normalised rigid-body mode {i}") for i in range(1, 7)]
    return tuple(s)


TRACE_SIGNALS: tuple[Signal, ...] = _trace_signals()
SIGNALS: dict[str, Signal] = {s.name: s for s in TRACE_SIGNALS}
TRACE_NAMES: tuple[str, ...] = tuple(s.name for s in TRACE_SIGNALS)


def unit(name: str) -> str:
    """SI unit of the signal ``name`` (KeyError for an unknown signal)."""
    return SIGNALS[name].unit


#: Component names of the station loads (F, M) in each kind of station axes (docs/design.md §2.5).
STATION_LOAD_NAMES: dict[str, tuple[str, ...]] = {
    "body": ("F_x", "F_y", "F_z", "M_x", "M_y", "M_z"),
    "local": ("F_chord", "F_span", "shear", "bending", "torque", "M_normal"),
}
_STATION_LOAD_TEXT = {
    "F_x": "force along body x", "F_y": "force along body y", "F_z": "force along body z",
    "M_x": "moment about body x", "M_y": "moment about body y", "M_z": "moment about body z",
    "F_chord": "force along the chord axis e_c", "F_span": "force along the spanwise axis e_s",
    "shear": "shear force (along the normal axis e_n)", "bending": "bending moment (about e_c)",
    "torque": "torque (about e_s)", "M_normal": "moment about the normal axis e_n (in-plane bending)",
}


def station_signals(stations: Iterable[tuple[str, str]], aerodynamic_only: bool = False) -> tuple[Signal, ...]:
    """Signals ``<station>.<component>`` of monitoring stations given as (name, axes kind).

    The load increment from the 1 g trim of everything acting on the part outboard of the cut
    (aerodynamic and inertial), about the station point, in the station's axes; with
    ``aerodynamic_only`` the aerodynamic part without its apparent-mass term (the split system's
    aerodynamic ROM).
    """
    part = ("aerodynamic part only, without the apparent-mass term and the inertial loads" if aerodynamic_only
            else "aerodynamic + inertial")
    out = []
    for name, axes in stations:
        for k, c in enumerate(STATION_LOAD_NAMES[axes]):
            out.append(Signal(f"{name}.{c}", "N" if k < 3 else "N.m",
                              f"{_STATION_LOAD_TEXT[c]} at monitoring station {name} ({axes} axes): increment from "
                              f"the 1 g trim of the load of the outboard part on the cut ({part})"))
    return tuple(out)


def _fmu_load_names(prefix: str) -> dict[str, str]:
    return {**{f"F{a}": f"{prefix}.F[{i}]" for i, a in enumerate(AXES, 1)},
            **{f"M{a}": f"{prefix}.M[{i}]" for i, a in enumerate(AXES, 1)}}


#: CoupledGustROM: trace signal -> FMU output (loads include the apparent-mass term).
COUPLED_ROM_VARIABLES: dict[str, str] = {
    **{n: f"motion.{n}" for n in (*AXES, *ANGLES, *(f"{a}_dot" for a in (*AXES, *ANGLES)))},
    **_fmu_load_names("loads"), "CL": "CL", "Cm": "Cm", "load_factor": "load_factor",
    **{f"gaf{i}": f"gaf[{i}]" for i in range(1, 7)},
}
#: GustROM: trace signal -> FMU output (no apparent-mass term; GAFs without the turning of the trim loads).
AERO_ROM_VARIABLES: dict[str, str] = {**_fmu_load_names("aero"), "CL": "CL", "Cm": "Cm",
                                      **{f"gaf{i}": f"gaf[{i}]" for i in range(1, 7)}}
#: The aerodynamic ROM's output signals (the loads without the apparent-mass term).
AERO_ROM_SIGNALS: tuple[Signal, ...] = tuple(
    Signal(n, SIGNALS[n].unit, SIGNALS[n].description + "; without the apparent-mass term (FlightDynamics6DOF's "
           "added mass)" + (" and the turning of the trim loads" if n.startswith("gaf") else ""))
    for n in AERO_ROM_VARIABLES)

#: GustROM's prefix of the aerodynamic station loads (FlightDynamics6DOF's inputs of the same names).
AERO_STATION_PREFIX = "aero."


def stations_of(names: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """The monitoring stations (name, axes kind) whose six loads ``<station>.<component>`` are among
    ``names``, in order of appearance; ValueError for an incomplete or misordered station."""
    names = list(names)
    found: list[tuple[str, str]] = []
    for k, n in enumerate(names):
        station, _, comp = n.rpartition(".")
        axes = next((a for a, comps in STATION_LOAD_NAMES.items() if comp == comps[0]), None)
        if not station or axes is None:
            continue
        want = [f"{station}.{c}" for c in STATION_LOAD_NAMES[axes]]
        if names[k:k + 6] != want:
            raise ValueError(f"station {station!r}: outputs {names[k:k + 6]} are not its six loads {want}")
        found.append((station, axes))
    return tuple(found)


def _station_names(stations: Iterable[tuple[str, str]], prefix: str) -> dict[str, str]:
    return {s.name: prefix + s.name for s in station_signals(stations)}


def coupled_rom_variables(stations: Iterable[tuple[str, str]] = ()) -> dict[str, str]:
    """CoupledGustROM's trace signal -> FMU output, with the loads of ``stations`` (name, axes kind)."""
    return {**COUPLED_ROM_VARIABLES, **_station_names(stations, "")}


def aero_rom_variables(stations: Iterable[tuple[str, str]] = ()) -> dict[str, str]:
    """GustROM's model output -> FMU output, with the aerodynamic loads of ``stations`` (``aero.<station>.<c>``)."""
    return {**AERO_ROM_VARIABLES, **_station_names(stations, AERO_STATION_PREFIX)}


#: gust direction -> (velocity base name, rate base name, description of the component)
GUST_BASES = {"vertical": ("gust.w", "gust.w_dot", "vertical gust velocity (body z, down: an up-gust is negative)"),
              "lateral": ("gust.v", "gust.v_dot", "lateral gust velocity (body y, right)")}


#: joins the directions of a ROM that takes more than one (model info "direction", e.g. "vertical+lateral")
DIRECTION_SEPARATOR = "+"


def gust_directions(direction: str | Sequence[str]) -> tuple[str, ...]:
    """The gust directions named by ``direction`` ("vertical", "lateral", "vertical+lateral" or a sequence of
    names), each once, in the order of :data:`GUST_BASES` (vertical first); ValueError naming a bad one."""
    names = direction.split(DIRECTION_SEPARATOR) if isinstance(direction, str) else list(direction)
    bad = [d for d in names if d not in GUST_BASES]
    if bad or not names or len(set(names)) != len(names):
        raise ValueError(f"gust direction must be one or more of {sorted(GUST_BASES)}, each once, joined by "
                         f"'{DIRECTION_SEPARATOR}' (got {direction!r})")
    return tuple(d for d in GUST_BASES if d in names)


def direction_label(direction: str | Sequence[str]) -> str:
    """The canonical text of the directions (model info "direction"): e.g. "vertical+lateral"."""
    return DIRECTION_SEPARATOR.join(gust_directions(direction))


def gust_inputs(direction: str | Sequence[str], n_stations: int) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
    """The gust velocity inputs at stations 1..n and the inputs carrying their rates, for each direction
    (:func:`gust_directions`): all ``gust.w[i]``, then all ``gust.v[i]``; the rates likewise."""
    values: list[Signal] = []
    rates: list[Signal] = []
    for d in gust_directions(direction):
        base, rate, text = GUST_BASES[d]
        values += [Signal(f"{base}[{i}]", "m/s", f"{text} at gust station {i}") for i in range(1, n_stations + 1)]
        rates += [Signal(f"{rate}[{i}]", "m/s2", f"time rate of {base}[{i}]") for i in range(1, n_stations + 1)]
    return tuple(values), tuple(rates)


#: The motion inputs of the aerodynamic ROM (FlightDynamics6DOF outputs of the same names).
MOTION_INPUTS: tuple[Signal, ...] = (
    *(Signal(f"motion.dV[{i}]", "m/s", f"relative-wind perturbation at the CG along body axis {i}") for i in (1, 2, 3)),
    *(Signal(f"motion.omega[{i}]", "rad/s", f"body rate {c}") for i, c in ((1, "p"), (2, "q"), (3, "r"))),
)
#: The inputs carrying the motion inputs' rates.
MOTION_RATES: tuple[Signal, ...] = (
    *(Signal(f"motion.dV_dot[{i}]", "m/s2", f"time rate of motion.dV[{i}]") for i in (1, 2, 3)),
    *(Signal(f"motion.omega_dot[{i}]", "rad/s2", f"time rate of motion.omega[{i}]") for i in (1, 2, 3)),
)


def added_mass_unit(i: int, j: int) -> str:
    """SI unit of entry (i, j) (0-based) of the 6 × 6 apparent-mass matrix on (u, v, w, p, q, r)."""
    return ("kg" if j < 3 else "kg.m") if i < 3 else ("kg.m" if j < 3 else "kg.m2")


def added_mass_parameter(i: int, j: int) -> Signal:
    """GustROM's calculated parameter ``added_mass[i,j]`` (0-based i, j): entry (i+1, j+1) of M_add."""
    return Signal(f"added_mass[{i + 1},{j + 1}]", added_mass_unit(i, j),
                  f"apparent-mass matrix entry ({i + 1},{j + 1}) of the ROM (informational: the FlightDynamics6DOF "
                  "parameter of the same name)")


def station_parameter(i: int, x: float) -> Signal:
    """A ROM FMU's calculated parameter ``station.x[i+1]`` (0-based i) for a gust station at body x (m)."""
    return Signal(f"station.x[{i + 1}]", "m",
                  f"body x of gust station {i + 1} relative to the CG (forward positive), fixed by the ROM: {x:.9g} m")


#: CoupledGustROM's initial-disturbance parameters χ0, in the order of χ (x, y, z, φ, θ, ψ).
INITIAL_PARAMETERS: tuple[Signal, ...] = (
    Signal("initial.x", "m", "initial displacement x (trimmed stability axes, along the flight path)"),
    Signal("initial.y", "m", "initial displacement y (trimmed stability axes, right)"),
    Signal("initial.z", "m", "initial displacement z (trimmed stability axes, down)"),
    Signal("initial.phi", "rad", "initial roll-angle perturbation"),
    Signal("initial.theta", "rad", "initial pitch-angle perturbation (flight path unchanged: an angle-of-attack change)"),
    Signal("initial.psi", "rad", "initial heading perturbation"),
)
