"""GustGenerator FMU: the CS-25.341(a) '1-cos' discrete gust or CS-25.341(b) turbulence at the aircraft's gust stations.

Gust shape, travel and design velocity are those of :mod:`gustrom.core.gust`
(CS-25.341(a)(2), (5), (6))::

    U(s) = (U_ds / 2) (1 - cos(pi s / H))   for 0 <= s <= 2 H,   0 otherwise,

with s the distance the gust front has travelled past a station and H the gust gradient
("gust gradient H ... i.e. half the gust length"). H is given either directly (``H``) or
through the gust length ``L`` = 2 H: ``L`` = 0 (its start value) means "use ``H``", ``L`` > 0
means H = L / 2; giving ``L`` > 0 together with an ``H`` changed from its start value to
anything but L / 2 is an error naming both, and so is a negative or non-finite ``L``. The
resulting H must lie in 9..107 m unless ``allow_any_length`` is set (then any H > 0). An ``H``
set to exactly its start value cannot be told from an unset one, so it never conflicts.

The gust is frozen in the air and the aircraft flies through it at the true airspeed U_inf
(``airspeed``), so the front reaches station i (body x_i, forward positive, x_1 the most
forward) at

    t_i = t_start + (x_1 - x_i) / U_inf,    s_i(t) = U_inf (t - t_i).

``t_start`` may not lie before the start time of the experiment: the other blocks start in
still air, so the gust may not have reached the aircraft when the run begins.

Design velocity (CS-25.341(a)(5)): U_ds = U_ref F_g (H / 107 m)^(1/6) in EAS at the pressure
(ISA geopotential) ``altitude``, converted to TAS with the ISA density; outside 0..18288 m the
FMU refuses to run unless an explicit ``amplitude`` is given. F_g is the parameter ``Fg`` or,
if that is <= 0, the flight-profile alleviation factor of ``MLW``, ``MTOW``, ``MZFW`` and
``Zmo``. A nonzero ``amplitude`` (TAS, m/s) replaces the CS-25 value.

Outputs at each station i (flight-dynamics body axes, z down): ``gust.w[i]`` = -U (a positive
design velocity is an up-gust) and ``gust.w_dot[i]`` for ``direction`` = 1 (vertical), or
``gust.v[i]`` = +U (air moving toward +y) and ``gust.v_dot[i]`` for ``direction`` = 2
(lateral), the other direction's outputs 0; or both, from 45°: ``gust.w[i]`` = −U/√2 and
``gust.v[i]`` = +U/√2 with their rates for ``direction`` = 3 (oblique;
:data:`gustrom.core.gust.DIRECTION_COMPONENTS`). The rates are analytic:
dU/dt = (U_ds / 2) (pi / H) sin(pi s / H) U_inf. Outputs are evaluated exactly at each
communication point (no integration). ``gust.U_ds`` is the design velocity used (TAS, m/s)
and ``gust.H`` the gust gradient used (m).

Continuous turbulence (``shape`` = 2; ``shape`` = 1, the default, is the '1-cos' gust above):
the CS-25.341(b) von Kármán gust of :mod:`gustrom.core.turbulence_signal`, the realisation
``seed`` of ``components`` cosines over 0 … ``omega_max`` (log bins from ``omega_min``), scale
``turbulence_scale``, RMS σ = ``sigma`` or, for ``sigma`` = 0, U_σ = U_σref(altitude) F_g
(CS-25.341(b)(3), F_g as above). Frozen: its front reaches station i at
t_start + (x_1 − x_i)/U_inf, with a raised-cosine fade-in over ``fade`` seconds, so station i
sees station 1's signal delayed by (x_1 − x_i)/U_inf. ``gust.w[i]`` (direction 1, body z down)
or ``gust.v[i]`` (direction 2; the oblique direction 3 is refused) is the gust velocity, the rate analytic; ``gust.U_ds`` and
``gust.H`` are 0, ``gust.sigma`` the σ used (0 for the '1-cos' gust). H and L are not checked
in this mode.

The number of stations n is fixed when the FMU is built (build option ``n_stations``,
default 8).
"""
from __future__ import annotations

import math

from ..core import gust, turbulence, turbulence_signal
from ..core.block_variables import turbulence_parameters
from . import _fmu_runtime as rt

from pythonfmu.enums import Fmi2Causality

DEFAULT_STATIONS = 8
H_MIN, H_MAX = gust.GRADIENT_MIN, gust.GRADIENT_MAX  #: CS-25 gust gradient range, m
#: the ``direction`` parameter -> (w, v) per unit U (gustrom.core.gust.DIRECTION_COMPONENTS)
COMPONENTS = {code: gust.DIRECTION_COMPONENTS[name] for name, code in gust.DIRECTION_CODES.items()}
DIRECTION_TEXT = ("gust direction: 1 = vertical (up-gust for U_ds > 0), 2 = lateral (+y), 3 = oblique, from 45° "
                  "between them (w = -U/sqrt(2), v = +U/sqrt(2))")
H_L_RTOL = 1e-12  #: relative tolerance within which an explicit H counts as equal to L / 2
SHAPE_ONE_MINUS_COSINE, SHAPE_TURBULENCE = 1, 2   #: the values of the parameter ``shape``
TURBULENCE_REALS = ("sigma", "turbulence_scale", "omega_min", "omega_max", "fade")


def gust_gradient(h: float, length: float, h_start: float) -> float:
    """Gust gradient H (m) to use from the parameters ``H`` = h and ``L`` = length (L = 2 H).

    ``length`` = 0 selects ``h``; ``length`` > 0 selects length / 2, and then ``h`` must be
    its start value ``h_start`` (not set) or equal length / 2 within :data:`H_L_RTOL`.
    Raises :class:`ParameterError` for a negative or non-finite ``length`` or a conflict.
    """
    if not math.isfinite(length) or length < 0.0:
        raise rt.ParameterError(f"'L' must be finite and >= 0 (0 = use 'H'), got {length!r} m")
    if length == 0.0:
        return h
    half = 0.5 * length
    if h != h_start and not math.isclose(h, half, rel_tol=H_L_RTOL):
        raise rt.ParameterError(f"'L' = {length!r} m conflicts with 'H' = {h!r} m: the gust length L "
                                f"must be 2 H (L / 2 = {half!r} m); set only one of them")
    return half


def default_station_positions(n: int) -> list[float]:
    """Placeholder station positions (m, body x): evenly from +20 m (nose) to -30 m (tail)."""
    if n == 1:
        return [0.0]
    return [20.0 - 50.0 * i / (n - 1) for i in range(n)]


class GustGenerator(rt.GustromSlave):
    """FMI 2.0 co-simulation slave producing the '1-cos' gust or von Kármán turbulence at n gust stations."""

    author = "gustrom"
    description = ("CS-25.341(a) '1-cos' discrete gust or CS-25.341(b) von Karman turbulence at the ROM gust stations "
                   "(body axes, SI)")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        n = int(self.options.get("n_stations", DEFAULT_STATIONS))
        if n < 1:
            raise ValueError(f"build option 'n_stations' must be >= 1, got {n}")
        self.n = n
        par = Fmi2Causality.parameter
        out = Fmi2Causality.output
        self.add_real("H", 58.0, causality=par, unit="m",
                      description="gust gradient H (half the gust length), 9..107 m unless allow_any_length; "
                                  "replaced by L/2 when L > 0")
        self.add_real("L", 0.0, causality=par, unit="m",
                      description="gust length L = 2 H; 0 = use H, > 0 = use H = L/2 (H must then be left "
                                  "unset or equal L/2)")
        self.add_real("Fg", 0.0, causality=par, unit="1",
                      description="flight-profile alleviation factor F_g; if <= 0 it is computed from MLW, MTOW, MZFW, Zmo")
        self.add_real("MLW", 190000.0, causality=par, unit="kg", description="maximum landing weight (mass)")
        self.add_real("MTOW", 260000.0, causality=par, unit="kg", description="maximum take-off weight (mass)")
        self.add_real("MZFW", 180000.0, causality=par, unit="kg", description="maximum zero-fuel weight (mass)")
        self.add_real("Zmo", 13100.0, causality=par, unit="m", description="maximum operating altitude Z_mo")
        self.add_real("altitude", 10000.0, causality=par, unit="m",
                      description="flight altitude (ISA geopotential), 0..18288 m for the CS-25 amplitude")
        self.add_real("airspeed", 0.85 * 299.5, causality=par, unit="m/s",
                      description="true airspeed U_inf: gust travel speed relative to the aircraft and EAS->TAS")
        self.add_real("amplitude", 0.0, causality=par, unit="m/s",
                      description="explicit design gust velocity (TAS); nonzero overrides the CS-25 value")
        self.add_integer("direction", 1, description=DIRECTION_TEXT)
        self.add_real("t_start", 1.0, causality=par, unit="s", description="time when the gust front reaches station 1")
        self.add_boolean("allow_any_length", False, description="accept any H > 0 instead of the CS-25 range 9..107 m")
        for var in turbulence_parameters():
            if var.type == "Integer":
                self.add_integer(var.signal.name, var.start, description=var.signal.description)
            else:
                self.add_real(var.signal.name, var.start, causality=par, unit=var.signal.unit,
                              description=var.signal.description)
        self.station_names = rt.names("station.x", n)
        for i, (name, x) in enumerate(zip(self.station_names, default_station_positions(n)), start=1):
            self.add_real(name, x, causality=par, unit="m",
                          description=f"body x of gust station {i} relative to the CG (forward positive; station 1 most forward)")
        self.add_real("gust.U_ds", 0.0, causality=out, unit="m/s", depends_on=(),
                      description="design gust velocity used (TAS)")
        self.add_real("gust.H", 0.0, causality=out, unit="m", depends_on=(),
                      description="gust gradient used (H, or L/2 when L > 0)")
        self.w_names = rt.names("gust.w", n)
        self.w_dot_names = rt.names("gust.w_dot", n)
        self.v_names = rt.names("gust.v", n)
        self.v_dot_names = rt.names("gust.v_dot", n)
        for i in range(n):
            self.add_real(self.w_names[i], 0.0, causality=out, unit="m/s", depends_on=(),
                          description=f"vertical gust velocity at station {i + 1} (body z down: up-gust < 0)")
        for i in range(n):
            self.add_real(self.w_dot_names[i], 0.0, causality=out, unit="m/s2", depends_on=(),
                          description=f"time rate of gust.w at station {i + 1}")
        for i in range(n):
            self.add_real(self.v_names[i], 0.0, causality=out, unit="m/s", depends_on=(),
                          description=f"lateral gust velocity at station {i + 1} (along body +y)")
        for i in range(n):
            self.add_real(self.v_dot_names[i], 0.0, causality=out, unit="m/s2", depends_on=(),
                          description=f"time rate of gust.v at station {i + 1}")
        self.add_real("gust.sigma", 0.0, causality=out, unit="m/s", depends_on=(),
                      description="RMS gust velocity of the turbulence used (TAS; 0 for the '1-cos' gust)")
        self.finish_registration()
        self.h_start = self.values["H"]  # after build-time start values: "H not set" reference
        self.field: tuple[tuple, turbulence_signal.FrozenField] | None = None

    # ----------------------------------------------------------------------------------------
    def design_velocity(self, gradient: float) -> float:
        """Design gust velocity (TAS, m/s) for gust gradient ``gradient`` (m) from the parameters."""
        v = self.values
        if v["amplitude"] != 0.0:
            return v["amplitude"]
        fg = v["Fg"] if v["Fg"] > 0.0 else gust.flight_profile_alleviation(v["MLW"], v["MTOW"], v["MZFW"], v["Zmo"])
        return gust.design_gust_velocity_tas(gradient, fg, v["altitude"])

    def checked_gradient(self) -> float:
        """Gust gradient from ``H`` and ``L`` (:func:`gust_gradient`), checked against its range."""
        v = self.values
        h = gust_gradient(v["H"], v["L"], self.h_start)
        what = f"'H' = {h!r} m" if v["L"] == 0.0 else f"'H' = L/2 = {h!r} m (from 'L' = {v['L']!r} m)"
        if h <= 0.0:
            raise rt.ParameterError(f"{what} must be > 0")
        if not v["allow_any_length"] and not (H_MIN <= h <= H_MAX):
            raise rt.ParameterError(f"{what} outside the CS-25 range [{H_MIN}, {H_MAX}] m "
                                    "(set allow_any_length to accept it)")
        return h

    def check_parameters(self) -> None:
        v = self.values
        for name in ("H", "Fg", "MLW", "MTOW", "MZFW", "Zmo", "altitude", "airspeed", "amplitude",
                     "t_start", *TURBULENCE_REALS, *self.station_names):
            rt.check_finite(name, v[name])
        if v["shape"] not in (SHAPE_ONE_MINUS_COSINE, SHAPE_TURBULENCE):
            raise rt.ParameterError(f"'shape' must be 1 ('1-cos' gust) or 2 (von Karman turbulence), "
                                    f"got {v['shape']!r}")
        discrete = v["shape"] == SHAPE_ONE_MINUS_COSINE
        if discrete:
            self.h = self.checked_gradient()
        if v["airspeed"] <= 0.0:
            raise rt.ParameterError(f"'airspeed' must be > 0, got {v['airspeed']!r} m/s")
        if v["t_start"] < self.start_time:
            raise rt.ParameterError(f"'t_start' = {v['t_start']!r} s lies before the start time {self.start_time!r} s: "
                                    "the gust front may not reach station 1 before the run starts")
        if v["direction"] not in COMPONENTS:
            raise rt.ParameterError(f"'direction' must be 1 (vertical), 2 (lateral) or 3 (oblique, 45°), "
                                    f"got {v['direction']!r}")
        if v["Fg"] > 1.0:
            raise rt.ParameterError(f"'Fg' must be <= 1, got {v['Fg']!r}")
        x1 = v[self.station_names[0]]
        for name in self.station_names[1:]:
            if v[name] > x1:
                raise rt.ParameterError(f"'{name}' = {v[name]!r} m lies ahead of station.x[1] = {x1!r} m "
                                        "(station 1 must be the most forward)")
        if not discrete:
            self.check_turbulence()
        elif v["amplitude"] == 0.0:
            try:
                self.u_ds = self.design_velocity(self.h)
            except ValueError as exc:
                raise rt.ParameterError(str(exc)) from None
        else:
            self.u_ds = v["amplitude"]

    def turbulence_intensity(self) -> float:
        """σ (TAS, m/s): ``sigma``, or for ``sigma`` = 0 U_σ = U_σref(altitude) F_g, CS-25.341(b)(3)."""
        v = self.values
        if v["sigma"] < 0.0:
            raise rt.ParameterError(f"'sigma' must be >= 0 (0 = CS-25 U_sigma), got {v['sigma']!r} m/s")
        if v["sigma"] > 0.0:
            return v["sigma"]
        try:
            fg = v["Fg"] if v["Fg"] > 0.0 else gust.flight_profile_alleviation(v["MLW"], v["MTOW"], v["MZFW"], v["Zmo"])
        except ValueError as exc:
            raise rt.ParameterError(str(exc)) from None
        try:
            return turbulence.turbulence_intensity(v["altitude"], fg)
        except ValueError as exc:
            raise rt.ParameterError(f"{exc} (give an explicit 'sigma' instead)") from None

    def check_turbulence(self) -> None:
        """Check the turbulence parameters and set σ and the frozen field (kept while the parameters stay)."""
        v = self.values
        if v["direction"] not in (1, 2):
            raise rt.ParameterError("'direction' = 3 (oblique) is a '1-cos' gust direction: turbulence takes 1 "
                                    "(vertical) or 2 (lateral)")
        self.sigma = self.turbulence_intensity()
        if v["turbulence_scale"] <= 0.0:
            raise rt.ParameterError(f"'turbulence_scale' must be > 0, got {v['turbulence_scale']!r} m")
        if not 2 <= v["components"] <= turbulence_signal.MAX_COMPONENTS:
            raise rt.ParameterError(f"'components' must be in 2..{turbulence_signal.MAX_COMPONENTS}, "
                                    f"got {v['components']!r}")
        if not 0.0 < v["omega_min"] < v["omega_max"]:
            raise rt.ParameterError(f"'omega_min' = {v['omega_min']!r} rad/s and 'omega_max' = {v['omega_max']!r} "
                                    "rad/s must satisfy 0 < omega_min < omega_max")
        if v["fade"] < 0.0:
            raise rt.ParameterError(f"'fade' must be >= 0, got {v['fade']!r} s")
        key = (v["seed"], self.sigma, v["airspeed"], v["omega_min"], v["omega_max"], v["components"],
               v["turbulence_scale"])
        x = [v[name] for name in self.station_names]
        delay = [(x[0] - xi) / v["airspeed"] for xi in x]
        if self.field is None or self.field[0] != (key, delay):
            self.field = (key, delay), turbulence_signal.frozen_field(turbulence_signal.components(*key), delay)

    def start(self) -> None:
        self.evaluate(self.time)

    def advance(self, t: float, dt: float) -> None:
        self.evaluate(t + dt)

    def evaluate(self, t: float) -> None:
        """Set every output to its value at time ``t``."""
        v = self.values
        if v["shape"] == SHAPE_TURBULENCE:
            self.evaluate_turbulence(t)
            return
        h, speed, u_ds = self.h, v["airspeed"], self.u_ds
        cw, cv = COMPONENTS[v["direction"]]
        x1, t_start = v[self.station_names[0]], v["t_start"]
        v["gust.U_ds"] = u_ds
        v["gust.H"] = h
        v["gust.sigma"] = 0.0
        for i in range(self.n):
            s = gust.penetration(t, v[self.station_names[i]], x1, speed, t_start)
            u, du_ds = gust.one_minus_cosine(s, h, u_ds)
            du = du_ds * speed
            # 0.0 + keeps +0.0 outside the gust
            v[self.w_names[i]], v[self.w_dot_names[i]] = 0.0 + cw * u, 0.0 + cw * du
            v[self.v_names[i]], v[self.v_dot_names[i]] = 0.0 + cv * u, 0.0 + cv * du

    def evaluate_turbulence(self, t: float) -> None:
        """The frozen turbulence at time ``t``: station i at τ_i = t - t_start - d_i, d_i = (x_1 - x_i) / U_inf."""
        v = self.values
        w, w_dot = turbulence_signal.field_signals(self.field[1], t - v["t_start"], v["fade"])
        v["gust.U_ds"], v["gust.H"], v["gust.sigma"] = 0.0, 0.0, self.sigma
        vertical = v["direction"] == 1
        for i in range(self.n):
            u, du = float(w[i]), float(w_dot[i])
            v[self.w_names[i]], v[self.w_dot_names[i]] = (u, du) if vertical else (0.0, 0.0)
            v[self.v_names[i]], v[self.v_dot_names[i]] = (0.0, 0.0) if vertical else (u, du)
