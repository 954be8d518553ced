"""The variables of the GustGenerator and FlightDynamics6DOF FMUs, in value-reference order.

Name, SI unit, description, type, causality, start value and, for an output, the inputs it depends
on directly — exactly as the pythonfmu slaves ``gustrom.fmus.gust_generator`` and
``gustrom.fmus.flight_dynamics`` register them (docs/design.md §8.3, §8.4), so that the native FMUs
(docs/design.md §8.10) have the same variables; ``tests/test_native_gust_fd.py`` compares the model
descriptions. :func:`with_start_values` applies a build's start values as the slaves' build option
``start_values`` does (cast to the variable's type).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping, Optional

from . import kinematics as kin
from .atmosphere import G0
from .signals import AERO_STATION_PREFIX, STATION_LOAD_NAMES, Signal, added_mass_unit, station_signals

__all__ = ["BlockVariable", "GUST_GENERATOR_STATIONS", "FLIGHT_DYNAMICS_DEFAULTS", "default_station_positions",
           "trim_force", "gust_generator_variables", "turbulence_parameters", "flight_dynamics_variables",
           "station_load_variables", "STATION_PARAMETERS", "with_start_values"]

#: The GustGenerator's default number of gust stations.
GUST_GENERATOR_STATIONS = 8

#: FlightDynamics6DOF's default parameters: a 220 t twin-aisle transport.
FLIGHT_DYNAMICS_DEFAULTS: dict[str, float] = dict(
    mass=220000.0, Ixx=1.88e7, Iyy=3.42e7, Izz=5.13e7, Ixz=9.9e5, g=G0, U0=0.85 * 299.5, alpha0=0.03,
    altitude0=10000.0, thrust=1.2e5, max_step=0.005)


@dataclass(frozen=True)
class BlockVariable:
    """One scalar FMU variable of a block; Integer and Boolean variables have the unit ""."""

    signal: Signal
    type: str                           # "Real", "Integer" or "Boolean"
    causality: str                      # "parameter", "input" or "output"
    start: Optional[float] = None       # parameters and inputs
    depends_on: tuple[str, ...] = ()    # outputs: the inputs with direct feedthrough


def _real(name: str, unit: str, description: str, causality: str, start: Optional[float] = None,
          depends_on: tuple[str, ...] = ()) -> BlockVariable:
    return BlockVariable(Signal(name, unit, description), "Real", causality, start, depends_on)


def _vector(base: str, n: int, unit: str, text: str, causality: str, start=None,
            depends_on: tuple[str, ...] = ()) -> list[BlockVariable]:
    """base[1..n]; ``text`` and ``start`` are strings / values or functions of the 0-based index."""
    def pick(x, i):
        return x(i) if callable(x) else x
    return [_real(f"{base}[{i + 1}]", unit, pick(text, i), causality, pick(start, i), depends_on) for i in range(n)]


# ---------------------------------------------------------------------------------------------
# GustGenerator
# ---------------------------------------------------------------------------------------------
def default_station_positions(n: int) -> list[float]:
    """Placeholder station positions (m, body x): evenly from +20 m (nose) to -30 m (tail)."""
    if n == 1:
        return [0.0]
    return [20.0 - 50.0 * i / (n - 1) for i in range(n)]


def gust_generator_variables(n_stations: int = GUST_GENERATOR_STATIONS) -> tuple[BlockVariable, ...]:
    """The GustGenerator's variables with ``n_stations`` gust stations (default start values)."""
    if n_stations < 1:
        raise ValueError(f"n_stations must be >= 1, got {n_stations}")
    par, out = "parameter", "output"
    rows = [
        _real("H", "m", "gust gradient H (half the gust length), 9..107 m unless allow_any_length; replaced by L/2 "
              "when L > 0", par, 58.0),
        _real("L", "m", "gust length L = 2 H; 0 = use H, > 0 = use H = L/2 (H must then be left unset or equal L/2)",
              par, 0.0),
        _real("Fg", "1", "flight-profile alleviation factor F_g; if <= 0 it is computed from MLW, MTOW, MZFW, Zmo",
              par, 0.0),
        _real("MLW", "kg", "maximum landing weight (mass)", par, 190000.0),
        _real("MTOW", "kg", "maximum take-off weight (mass)", par, 260000.0),
        _real("MZFW", "kg", "maximum zero-fuel weight (mass)", par, 180000.0),
        _real("Zmo", "m", "maximum operating altitude Z_mo", par, 13100.0),
        _real("altitude", "m", "flight altitude (ISA geopotential), 0..18288 m for the CS-25 amplitude", par, 10000.0),
        _real("airspeed", "m/s", "true airspeed U_inf: gust travel speed relative to the aircraft and EAS->TAS", par,
              0.85 * 299.5),
        _real("amplitude", "m/s", "explicit design gust velocity (TAS); nonzero overrides the CS-25 value", par, 0.0),
        BlockVariable(Signal("direction", "", "gust direction: 1 = vertical (up-gust for U_ds > 0), 2 = lateral (+y), "
                             "3 = oblique, from 45° between them (w = -U/sqrt(2), v = +U/sqrt(2))"),
                      "Integer", par, 1),
        _real("t_start", "s", "time when the gust front reaches station 1", par, 1.0),
        BlockVariable(Signal("allow_any_length", "", "accept any H > 0 instead of the CS-25 range 9..107 m"),
                      "Boolean", par, False),
        *turbulence_parameters(),
    ]
    x = default_station_positions(n_stations)
    rows += _vector("station.x", n_stations, "m", lambda i: f"body x of gust station {i + 1} relative to the CG "
                    "(forward positive; station 1 most forward)", par, lambda i: x[i])
    rows += [_real("gust.U_ds", "m/s", "design gust velocity used (TAS)", out),
             _real("gust.H", "m", "gust gradient used (H, or L/2 when L > 0)", out)]
    rows += _vector("gust.w", n_stations, "m/s",
                    lambda i: f"vertical gust velocity at station {i + 1} (body z down: up-gust < 0)", out)
    rows += _vector("gust.w_dot", n_stations, "m/s2", lambda i: f"time rate of gust.w at station {i + 1}", out)
    rows += _vector("gust.v", n_stations, "m/s", lambda i: f"lateral gust velocity at station {i + 1} (along body +y)",
                    out)
    rows += _vector("gust.v_dot", n_stations, "m/s2", lambda i: f"time rate of gust.v at station {i + 1}", out)
    rows.append(_real("gust.sigma", "m/s", "RMS gust velocity of the turbulence used (TAS; 0 for the '1-cos' gust)",
                      out))
    return tuple(rows)


def turbulence_parameters() -> list[BlockVariable]:
    """The GustGenerator's parameters of its continuous-turbulence mode (gustrom.core.turbulence_signal)."""
    par = "parameter"
    return [
        BlockVariable(Signal("shape", "", "gust shape: 1 = CS-25.341(a) '1-cos' discrete gust, 2 = CS-25.341(b) "
                             "von Karman continuous turbulence"), "Integer", par, 1),
        BlockVariable(Signal("seed", "", "seed of the turbulence realisation (any Int32; splitmix64)"),
                      "Integer", par, 1),
        _real("sigma", "m/s", "RMS turbulence velocity (TAS); 0 = CS-25 U_sigma = U_sigma_ref(altitude) F_g", par, 0.0),
        _real("turbulence_scale", "m", "von Karman scale length of the turbulence (CS-25: 762 m)", par, 762.0),
        _real("omega_min", "rad/s", "lowest log-spaced frequency bin edge of the turbulence (a bin 0..omega_min "
              "below it)", par, 0.01),
        _real("omega_max", "rad/s", "top of the turbulence band (no content above it)", par, 100.0),
        BlockVariable(Signal("components", "", "number of cosines of the turbulence, 2..4096"), "Integer", par, 256),
        _real("fade", "s", "raised-cosine fade-in of the turbulence after its front reaches a station", par, 2.0),
    ]


# ---------------------------------------------------------------------------------------------
# FlightDynamics6DOF
# ---------------------------------------------------------------------------------------------
def trim_force(mass: float, g: float, alpha0: float, thrust: float) -> list[float]:
    """Body-fixed trim aerodynamic force balancing gravity and the horizontal thrust in level flight at alpha0."""
    q = kin.quaternion_from_euler((0.0, alpha0, 0.0))
    psi = kin.heading(q)
    return [-f for f in kin.body_from_earth(q, (thrust * math.cos(psi), thrust * math.sin(psi), mass * g))]


#: FlightDynamics6DOF's parameters of each monitoring station, in value-reference order: (suffix, shape,
#: unit, description); shape () scalar, (k,) name[1..k], (k, k) name[i,j] row by row.
STATION_PARAMETERS: tuple[tuple[str, tuple[int, ...], str, str], ...] = (
    ("mass", (), "kg", "mass outboard of the cut"),
    ("first_moment", (3,), "kg.m", "first moment h of the outboard masses about the CG (body axes), component"),
    ("inertia", (3, 3), "kg.m2", "inertia J_O of the outboard masses about the CG (body axes), entry"),
    ("point", (3,), "m", "station reference point from the CG (body axes), component"),
    ("axes", (3, 3), "1", "rotation body -> station axes (row i: station axis i in body components), entry"),
    ("added_mass", (6, 6), "", "apparent-mass entry of the station's aerodynamic loads: they contain "
                               "-M_s d/dt(u,v,w,p,q,r); entry"),
)


def _station_parameters(name: str) -> list[BlockVariable]:
    """The parameters ``<station>.<suffix>`` of one station (:data:`STATION_PARAMETERS`): start values 0, the
    axes the identity (a massless station in body axes)."""
    rows = []
    for suffix, shape, unit, text in STATION_PARAMETERS:
        base = f"{name}.{suffix}"
        if not shape:
            rows.append(_real(base, unit, f"{text} of station {name}", "parameter", 0.0))
            continue
        n = shape[0]
        for k in range(n ** len(shape)):
            index = f"{k + 1}" if len(shape) == 1 else f"{k // n + 1},{k % n + 1}"
            u = added_mass_unit(k // n, k % n) if suffix == "added_mass" else unit
            start = 1.0 if suffix == "axes" and k // n == k % n else 0.0      # axes: the identity (body axes)
            rows.append(_real(f"{base}[{index}]", u, f"{text} ({index}) of station {name}", "parameter", start))
    return rows


def station_load_variables(stations: tuple[tuple[str, str], ...], feedthrough: tuple[str, ...] = ()
                           ) -> tuple[list[BlockVariable], list[BlockVariable]]:
    """FlightDynamics6DOF's variables of monitoring ``stations`` (name, axes kind): per station its
    parameters and the aerodynamic-load inputs ``aero.<station>.<component>`` (GustROM's outputs),
    and the outputs ``<station>.<component>``, which depend on the station's inputs and ``feedthrough``."""
    starts: list[BlockVariable] = []
    outputs: list[BlockVariable] = []
    for name, axes in stations:
        own = station_signals([(name, axes)], aerodynamic_only=True)
        starts += _station_parameters(name)
        starts += [BlockVariable(Signal(AERO_STATION_PREFIX + s.name, s.unit, s.description + " (GustROM output)"),
                                 "Real", "input", 0.0) for s in own]
        inputs = tuple(AERO_STATION_PREFIX + s.name for s in own)
        outputs += [BlockVariable(s, "Real", "output", None, (*feedthrough, *inputs))
                    for s in station_signals([(name, axes)])]
    return starts, outputs


def flight_dynamics_variables(stations: tuple[tuple[str, str], ...] = ()) -> tuple[BlockVariable, ...]:
    """FlightDynamics6DOF's variables (default start values), with those of monitoring ``stations``
    (name, axes kind; :func:`station_load_variables`) after the inputs and after the outputs."""
    d, par, inp, out = FLIGHT_DYNAMICS_DEFAULTS, "parameter", "input", "output"
    rows = [_real("mass", "kg", "aircraft mass m", par, d["mass"])]
    rows += [_real(name, "kg.m2", f"{what} moment of inertia about the CG (body axes)", par, d[name])
             for name, what in (("Ixx", "roll"), ("Iyy", "pitch"), ("Izz", "yaw"))]
    rows += [
        _real("Ixz", "kg.m2", "product of inertia (J = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]])", par, d["Ixz"]),
        _real("g", "m/s2", "gravitational acceleration (along Earth z, down)", par, d["g"]),
        _real("U0", "m/s", "initial trimmed true airspeed", par, d["U0"]),
        _real("alpha0", "rad", "initial trim angle of attack (= pitch angle, level flight)", par, d["alpha0"]),
        _real("altitude0", "m", "initial altitude (position z = -altitude0)", par, d["altitude0"]),
        _real("thrust", "N", "thrust magnitude, horizontal along the heading, through the CG", par, d["thrust"]),
    ]
    f_trim = trim_force(d["mass"], d["g"], d["alpha0"], d["thrust"])
    rows += _vector("trim.F", 3, "N", lambda i: f"body-fixed trim aerodynamic force, body axis {i + 1}", par,
                    lambda i: f_trim[i])
    rows += _vector("trim.M", 3, "N.m", lambda i: f"body-fixed trim aerodynamic moment about the CG, body axis {i + 1}",
                    par, 0.0)
    rows += [_real(f"added_mass[{i + 1},{j + 1}]", added_mass_unit(i, j), f"apparent-mass matrix entry ({i + 1},"
                   f"{j + 1}): aero loads contain -M_add d/dt(u,v,w,p,q,r)", par, 0.0)
             for i in range(6) for j in range(6)]
    angles = ("roll phi", "pitch theta", "heading psi")
    rows += _vector("delta_euler0", 3, "rad", lambda i: f"initial {angles[i]} perturbation relative to the trimmed "
                    "attitude (0, alpha0, 0), Earth-axis velocity of the trimmed flight kept", par, 0.0)
    rows.append(_real("max_step", "s", "largest internal RK4 step", par, d["max_step"]))
    rows += _vector("aero.F", 3, "N", lambda i: f"perturbation aerodynamic force, body axis {i + 1} (without apparent "
                    "mass)", inp, 0.0)
    rows += _vector("aero.M", 3, "N.m", lambda i: f"perturbation aerodynamic moment about the CG, body axis {i + 1} "
                    "(without apparent mass)", inp, 0.0)
    loads = tuple(v.signal.name for v in rows if v.causality == inp)
    for base, n, unit, text in (("position", 3, "m", "Earth-axis position (x north, y east, z down)"),
                                ("quaternion", 4, "1", "attitude quaternion body->Earth (scalar first)"),
                                ("euler", 3, "rad", "Euler angles (phi, theta, psi)"),
                                ("velocity", 3, "m/s", "body-axis velocity (u, v, w)"),
                                ("rates", 3, "rad/s", "body rates (p, q, r)")):
        rows += _vector(base, n, unit, lambda i, text=text: f"{text}, component {i + 1}", out)
    rows.append(_real("load_factor", "1", "normal load factor n_z = -(aero z force incl. trim and apparent mass + "
                      "thrust z)/(m g)", out, depends_on=loads))
    for base, unit, text, direct in (
            ("motion.dV", "m/s", "perturbation of the body-axis relative air velocity, V_rel - V_rel0", False),
            ("motion.omega", "rad/s", "body rates (p, q, r) for the aerodynamic ROM", False),
            ("motion.dV_dot", "m/s2", "time derivative of motion.dV (end of step)", True),
            ("motion.omega_dot", "rad/s2", "body angular acceleration (end of step)", True),
            ("loads.F", "N", "complete perturbation aerodynamic force in body axes incl. apparent mass, aero.F - "
                             "(M_add nu_dot)[1..3]", True),
            ("loads.M", "N.m", "complete perturbation aerodynamic moment about the CG in body axes incl. apparent "
                               "mass, aero.M - (M_add nu_dot)[4..6]", True)):
        rows += _vector(base, 3, unit, lambda i, text=text: f"{text}, component {i + 1}", out,
                        depends_on=loads if direct else ())
    starts, outputs = station_load_variables(tuple(stations), loads)
    first_output = next(k for k, v in enumerate(rows) if v.causality == out)
    return tuple(rows[:first_output] + starts + rows[first_output:] + outputs)


# ---------------------------------------------------------------------------------------------
def with_start_values(variables: tuple[BlockVariable, ...],
                      start_values: Optional[Mapping[str, Any]]) -> tuple[BlockVariable, ...]:
    """``variables`` with the start values of ``start_values`` (name -> value), cast to the variable's type.

    Raises ``ValueError`` for an unknown name, an output, a non-finite Real or an Integer outside int32.
    """
    given = dict(start_values or {})
    index = {v.signal.name: k for k, v in enumerate(variables)}
    unknown = sorted(set(given) - set(index))
    if unknown:
        raise ValueError(f"start values for unknown variables {unknown}")
    out = list(variables)
    for name, value in given.items():
        var = out[index[name]]
        if var.causality == "output":
            raise ValueError(f"'{name}' is an output: it has no start value")
        cast = {"Real": float, "Integer": int, "Boolean": bool}[var.type](value)
        if var.type == "Real" and not math.isfinite(cast):
            raise ValueError(f"the start value of '{name}' must be finite, got {value!r}")
        if var.type == "Integer" and not -2**31 <= cast < 2**31:
            raise ValueError(f"the start value of '{name}' must be an Int32, got {value!r}")
        out[index[name]] = replace(var, start=cast)
    return tuple(out)
