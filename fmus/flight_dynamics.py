"""FlightDynamics6DOF FMU: nonlinear rigid-body equations of a free-flying aircraft.

Model
-----
Flat, non-rotating Earth; Earth axes x north, y east, z down; body axes x forward, y right,
z down, origin at the centre of gravity. State: Earth position r_E, attitude quaternion
q = (q0, q1, q2, q3) (body -> Earth, scalar first, Hamilton product: the conventions of
``gustrom.core.kinematics``; normalised after every internal step), body velocity
nu_t = (u, v, w) and body rates omega = (p, q, r).

    dr_E/dt   = R_eb(q) nu_t
    dq/dt     = 1/2 q (x) (0, omega)
    (M_rb + M_add) d/dt (nu_t, omega) = ( F_b - omega x (m nu_t),  M_b - omega x (J omega) )

with M_rb = blockdiag(m I_3, J), J = [[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]] and the
body-axis loads

    F_b = trim.F + aero.F + R_be (0, 0, m g) + R_be T (cos psi, sin psi, 0),
    M_b = trim.M + aero.M.

``trim.F``/``trim.M`` are body-fixed trim aerodynamic loads (they rotate with the aircraft),
``aero.F``/``aero.M`` the perturbation aerodynamic loads (inputs), the thrust of constant
magnitude T acts horizontally along the current heading psi through the CG. The apparent
(added) mass M_add (6x6 parameter ``added_mass[i,j]``) stands for the aerodynamic load term
-M_add d/dt(u, v, w, p, q, r) that the aerodynamic inputs must therefore NOT contain; moving
it to the left-hand side breaks the algebraic loop between acceleration and aerodynamic load.
The symmetric part of M_rb + M_add must be positive definite.

Initial state
-------------
The trimmed state is level flight at ``altitude0`` with attitude (phi, theta, psi) =
(0, ``alpha0``, 0), body velocity nu_t0 = U0 (cos alpha0, 0, sin alpha0) and omega = 0; the
default ``trim.F`` makes it an exact equilibrium with the default mass, g, alpha0 and thrust.
The parameters ``delta_euler0[1..3]`` = (dphi, dtheta, dpsi) perturb the initial attitude to
(dphi, alpha0 + dtheta, dpsi) while the Earth-axis velocity of the trimmed flight,
v_E0 = R_eb(trim) nu_t0 = (U0, 0, 0), is kept: the initial body velocity is
nu_t(0) = R_be(q(0)) v_E0, so a pitch perturbation changes the angle of attack and a roll or
yaw perturbation adds sideslip. They must be finite with |alpha0 + dtheta| < pi/2 (``euler``
reports angles in (-pi, pi]). The initial position and omega(0) = 0 are not perturbed.

Outputs
-------
States (``position``, ``quaternion``, ``euler`` = (phi, theta, psi), ``velocity``, ``rates``);
the complete perturbation aerodynamic loads in body axes about the CG, including the
apparent-mass part,

    ``loads.F`` = aero.F - (M_add nu_dot)[1..3],   ``loads.M`` = aero.M - (M_add nu_dot)[4..6],

with nu_dot = d/dt(u, v, w, p, q, r) (what a full-order model reports as its aerodynamic load
perturbation: the trim loads are body fixed, so they are not part of it);
``load_factor`` n_z = -(trim.F[3] + loads.F[3] + T_b,z) / (m g), i.e. with the complete
aerodynamic force (= cos(theta) in level trim); and the motion signals for an aerodynamic ROM:
``motion.dV`` = V_rel,b - V_rel,b0 = -(nu_t - nu_t0) with the relative wind
V_rel,b = -R_be v_E = -nu_t (air at rest) and V_rel,b0 = -nu_t0 (the trimmed value, also when
``delta_euler0`` is nonzero: then motion.dV(0) = nu_t0 - nu_t(0) != 0), ``motion.omega`` =
(p, q, r), and ``motion.dV_dot`` = -d(nu_t)/dt, ``motion.omega_dot`` = d(omega)/dt. The
accelerations nu_dot in ``loads``, ``load_factor`` and ``motion.*_dot`` are evaluated from the
equations of motion at the current state with the current inputs: these outputs have direct
feedthrough from ``aero.F``/``aero.M`` (declared in ModelStructure) and are re-evaluated when
an input is set. The state outputs (position, attitude, velocities, rates, ``motion.dV``,
``motion.omega``) do not depend on the inputs directly.

Monitoring stations (build option ``stations``: (name, axes kind) pairs; docs/design.md §7.2): per
station ``s`` the parameters ``s.mass``, ``s.first_moment[1..3]``, ``s.inertia[i,j]`` (outboard
masses about the CG, body axes), ``s.point[1..3]``, ``s.axes[i,j]`` (rotation body -> station
axes) and ``s.added_mass[i,j]`` (M_s), the inputs ``aero.s.<component>`` (GustROM's aerodynamic
station loads without apparent mass) and the outputs ``s.<component>`` = aero.s - M_s nu_dot +
the inertial loads of :func:`gustrom.core.station_inertia.inertial_loads` at
a_cg = nu_dot[1..3] + omega x nu_t, omega_dot, omega and the gravity change R_be (0, 0, g) minus
its trimmed value: increments from the 1 g trim, with the feedthrough of ``loads``.

Integration
-----------
Classical 4th-order Runge-Kutta. Each communication step dt is split into
N = ceil(dt / max_step) equal internal steps (so the internal step is min(dt, max_step) up to
rounding the division to a whole number); a step that needs more than
:data:`MAX_INTERNAL_STEPS` is an error (a smaller ``max_step`` would hang the host). The inputs are held constant over the
communication step (zero-order hold at the value set before ``fmi2DoStep``), so the state at
the end of a step depends on the inputs only through the step just taken.
"""
from __future__ import annotations

import math

import numpy as np

from ..core import atmosphere, kinematics as kin
from ..core.block_variables import station_load_variables
from ..core.signals import AERO_STATION_PREFIX, STATION_LOAD_NAMES
from ..core.station_inertia import StationInertia, inertial_loads
from . import _fmu_runtime as rt

from pythonfmu.enums import Fmi2Causality

Vector = list[float]


# ---------------------------------------------------------------------------------------------
# Loads and initial state (kinematics: gustrom.core.kinematics)
# ---------------------------------------------------------------------------------------------
def gravity_and_thrust_body(q: Vector, mass: float, g: float, thrust: float) -> Vector:
    """Body-axis force of gravity m g e_z(Earth) and horizontal thrust along the heading."""
    psi = kin.heading(q)
    return kin.body_from_earth(q, (thrust * math.cos(psi), thrust * math.sin(psi), mass * g))


def thrust_body(q: Vector, thrust: float) -> Vector:
    """Body-axis components of the horizontal thrust along the heading."""
    return gravity_and_thrust_body(q, 0.0, 0.0, thrust)


def trimmed_velocity(alpha0: float, u0: float) -> Vector:
    """Body velocity nu_t0 = u0 (cos alpha0, 0, sin alpha0) of level trimmed flight."""
    return [u0 * math.cos(alpha0), 0.0, u0 * math.sin(alpha0)]


def initial_attitude_and_velocity(alpha0: float, u0: float, delta_euler: Vector) -> tuple[Vector, Vector]:
    """Initial quaternion and body velocity of the trimmed flight with perturbed attitude.

    The attitude is (0, alpha0, 0) + ``delta_euler`` (3-2-1 Euler angles, rad); the Earth-axis
    velocity is the trimmed one, v_E0 = R_eb(trim) nu_t0 with nu_t0 = u0 (cos alpha0, 0, sin alpha0),
    so the body velocity is R_be(q) v_E0.
    """
    dphi, dtheta, dpsi = delta_euler
    v_earth = kin.earth_from_body(kin.quaternion_from_euler((0.0, alpha0, 0.0)), trimmed_velocity(alpha0, u0))
    q = kin.quaternion_from_euler((dphi, alpha0 + dtheta, dpsi))
    return list(q), list(kin.body_from_earth(q, v_earth))


def trim_force(mass: float, g: float, alpha0: float, thrust: float) -> Vector:
    """Body-fixed trim aerodynamic force that balances gravity and thrust in level flight at alpha0."""
    return [-f for f in gravity_and_thrust_body(kin.quaternion_from_euler((0.0, alpha0, 0.0)), mass, g, thrust)]


#: Largest number of internal RK4 steps of one communication step.
MAX_INTERNAL_STEPS = 10_000
#: Accepted ranges of the mass (kg), the principal moments of inertia (kg m^2) and g (m/s^2):
#: from a gram-scale model to far beyond any aircraft, so that the equations stay well scaled.
MASS_RANGE, INERTIA_RANGE, G_RANGE = (1e-3, 1e8), (1e-6, 1e12), (1e-3, 1e3)

#: Largest |R Rᵀ − I| entry of a station's ``axes`` (a rotation written with 16 digits is far closer).
AXES_TOLERANCE = 1e-9

#: Output groups that depend on the accelerations, hence directly on the aerodynamic inputs.
ACCELERATION_OUTPUTS = ("motion.dV_dot", "motion.omega_dot", "loads.F", "loads.M")

DEFAULTS = dict(mass=220000.0, Ixx=1.88e7, Iyy=3.42e7, Izz=5.13e7, Ixz=9.9e5, g=atmosphere.G0,
                U0=0.85 * 299.5, alpha0=0.03, altitude0=10000.0, thrust=1.2e5, max_step=0.005)
"""Default aircraft: 220 t twin-aisle transport; inertias scaled from Heffley & Jewell's 747
data (NASA CR-2144) by mass (220/289); thrust about m g / 18."""


class FlightDynamics6DOF(rt.GustromSlave):
    """FMI 2.0 co-simulation slave: 6-DOF nonlinear rigid body with apparent mass (see module doc)."""

    author = "gustrom"
    description = "Nonlinear 6-DOF rigid-body flight dynamics with thrust, gravity, trim loads and apparent mass"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        par, inp, out = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        d = DEFAULTS
        self.add_real("mass", d["mass"], causality=par, unit="kg", description="aircraft mass m")
        for name, what in (("Ixx", "roll"), ("Iyy", "pitch"), ("Izz", "yaw")):
            self.add_real(name, d[name], causality=par, unit="kg.m2", description=f"{what} moment of inertia about the CG (body axes)")
        self.add_real("Ixz", d["Ixz"], causality=par, unit="kg.m2",
                      description="product of inertia (J = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]])")
        self.add_real("g", d["g"], causality=par, unit="m/s2", description="gravitational acceleration (along Earth z, down)")
        self.add_real("U0", d["U0"], causality=par, unit="m/s", description="initial trimmed true airspeed")
        self.add_real("alpha0", d["alpha0"], causality=par, unit="rad", description="initial trim angle of attack (= pitch angle, level flight)")
        self.add_real("altitude0", d["altitude0"], causality=par, unit="m", description="initial altitude (position z = -altitude0)")
        self.add_real("thrust", d["thrust"], causality=par, unit="N", description="thrust magnitude, horizontal along the heading, through the CG")
        f_trim = trim_force(d["mass"], d["g"], d["alpha0"], d["thrust"])
        self.trim_f = rt.names("trim.F", 3)
        self.trim_m = rt.names("trim.M", 3)
        for i, name in enumerate(self.trim_f):
            self.add_real(name, f_trim[i], causality=par, unit="N", description=f"body-fixed trim aerodynamic force, body axis {i + 1}")
        for i, name in enumerate(self.trim_m):
            self.add_real(name, 0.0, causality=par, unit="N.m", description=f"body-fixed trim aerodynamic moment about the CG, body axis {i + 1}")
        self.added = [[rt.structured("added_mass", i, j) for j in range(1, 7)] for i in range(1, 7)]
        for i in range(6):
            for j in range(6):
                unit = ("kg" if j < 3 else "kg.m") if i < 3 else ("kg.m" if j < 3 else "kg.m2")
                self.add_real(self.added[i][j], 0.0, causality=par, unit=unit,
                              description=f"apparent-mass matrix entry ({i + 1},{j + 1}): aero loads contain -M_add d/dt(u,v,w,p,q,r)")
        self.delta_euler0 = rt.names("delta_euler0", 3)
        for name, angle in zip(self.delta_euler0, ("roll phi", "pitch theta", "heading psi")):
            self.add_real(name, 0.0, causality=par, unit="rad",
                          description=f"initial {angle} perturbation relative to the trimmed attitude (0, alpha0, 0), "
                                      "Earth-axis velocity of the trimmed flight kept")
        self.add_real("max_step", d["max_step"], causality=par, unit="s", description="largest internal RK4 step")
        self.aero_f = rt.names("aero.F", 3)
        self.aero_m = rt.names("aero.M", 3)
        for i, name in enumerate(self.aero_f):
            self.add_real(name, 0.0, causality=inp, unit="N", description=f"perturbation aerodynamic force, body axis {i + 1} (without apparent mass)")
        for i, name in enumerate(self.aero_m):
            self.add_real(name, 0.0, causality=inp, unit="N.m", description=f"perturbation aerodynamic moment about the CG, body axis {i + 1} (without apparent mass)")
        self.stations = tuple((str(n), str(a)) for n, a in self.options.get("stations", []))
        station_starts, station_outputs = station_load_variables(self.stations, (*self.aero_f, *self.aero_m))
        for var in station_starts:
            self.add_real(var.signal.name, var.start, causality=par if var.causality == "parameter" else inp,
                          unit=var.signal.unit, description=var.signal.description)
        self.station_inputs = [[f"{AERO_STATION_PREFIX}{n}.{c}" for c in STATION_LOAD_NAMES[a]] for n, a in self.stations]
        self.station_parameters = [[v.signal.name for v in station_starts
                                    if v.causality == "parameter" and v.signal.name.startswith(f"{n}.")]
                                   for n, _ in self.stations]
        self.input_names = frozenset((*self.aero_f, *self.aero_m, *(n for row in self.station_inputs for n in row)))
        outputs = [("position", 3, "m", "Earth-axis position (x north, y east, z down)"),
                   ("quaternion", 4, "1", "attitude quaternion body->Earth (scalar first)"),
                   ("euler", 3, "rad", "Euler angles (phi, theta, psi)"),
                   ("velocity", 3, "m/s", "body-axis velocity (u, v, w)"),
                   ("rates", 3, "rad/s", "body rates (p, q, r)")]
        self.out = {}
        for base, n, unit, text in outputs:
            self.out[base] = rt.names(base, n)
            for i, name in enumerate(self.out[base]):
                self.add_real(name, 0.0, causality=out, unit=unit, depends_on=(), description=f"{text}, component {i + 1}")
        feedthrough = {"depends_on": (*self.aero_f, *self.aero_m)}
        self.add_real("load_factor", 0.0, causality=out, unit="1", **feedthrough,
                      getter=lambda: self.acceleration_output("load_factor"),
                      description="normal load factor n_z = -(aero z force incl. trim and apparent mass + thrust z)/(m g)")
        motion = [("motion.dV", "m/s", "perturbation of the body-axis relative air velocity, V_rel - V_rel0"),
                  ("motion.omega", "rad/s", "body rates (p, q, r) for the aerodynamic ROM"),
                  ("motion.dV_dot", "m/s2", "time derivative of motion.dV (end of step)"),
                  ("motion.omega_dot", "rad/s2", "body angular acceleration (end of step)")]
        loads = [("loads.F", "N", "complete perturbation aerodynamic force in body axes incl. apparent mass, "
                                  "aero.F - (M_add nu_dot)[1..3]"),
                 ("loads.M", "N.m", "complete perturbation aerodynamic moment about the CG in body axes incl. "
                                    "apparent mass, aero.M - (M_add nu_dot)[4..6]")]
        for base, unit, text in motion + loads:
            self.out[base] = rt.names(base, 3)
            direct = base in ACCELERATION_OUTPUTS
            for i, name in enumerate(self.out[base]):
                self.add_real(name, 0.0, causality=out, unit=unit, **(feedthrough if direct else {"depends_on": ()}),
                              getter=(lambda n=name: self.acceleration_output(n)) if direct else None,
                              description=f"{text}, component {i + 1}")
        self.station_outputs = [var.signal.name for var in station_outputs]
        for var in station_outputs:
            self.add_real(var.signal.name, 0.0, causality=out, unit=var.signal.unit, depends_on=var.depends_on,
                          getter=lambda n=var.signal.name: self.acceleration_output(n),
                          description=var.signal.description)
        self.finish_registration()
        self.state: Vector = []
        self.accelerations_stale = False

    # ----------------------------------------------------------------------------------------
    def total_mass_matrix(self) -> np.ndarray:
        """M_rb + M_add (6x6)."""
        v = self.values
        m = np.zeros((6, 6))
        m[0, 0] = m[1, 1] = m[2, 2] = v["mass"]
        m[3:, 3:] = [[v["Ixx"], 0.0, -v["Ixz"]], [0.0, v["Iyy"], 0.0], [-v["Ixz"], 0.0, v["Izz"]]]
        m += np.array([[v[self.added[i][j]] for j in range(6)] for i in range(6)])
        return m

    def check_parameters(self) -> None:
        v = self.values
        scalars = ["mass", "Ixx", "Iyy", "Izz", "Ixz", "g", "U0", "alpha0", "altitude0", "thrust",
                   "max_step", *self.trim_f, *self.trim_m, *(n for row in self.added for n in row),
                   *self.delta_euler0]
        for name in scalars:
            rt.check_finite(name, v[name])
        for name, (low, high), unit in (("mass", MASS_RANGE, "kg"), ("Ixx", INERTIA_RANGE, "kg m^2"),
                                        ("Iyy", INERTIA_RANGE, "kg m^2"), ("Izz", INERTIA_RANGE, "kg m^2"),
                                        ("g", G_RANGE, "m/s^2")):
            if not low <= v[name] <= high:
                raise rt.ParameterError(f"'{name}' must lie in [{low:g}, {high:g}] {unit}, got {v[name]!r}")
        if v["Ixx"] * v["Izz"] - v["Ixz"] ** 2 <= 0.0:
            raise rt.ParameterError(f"inertia not positive definite: Ixx*Izz - Ixz^2 <= 0 (Ixz = {v['Ixz']!r})")
        if v["U0"] < 0.0:
            raise rt.ParameterError(f"'U0' must be >= 0, got {v['U0']!r} m/s")
        if not abs(v["alpha0"]) < 0.5 * math.pi:
            raise rt.ParameterError(f"'alpha0' must satisfy |alpha0| < pi/2, got {v['alpha0']!r} rad")
        dtheta = self.delta_euler0[1]
        if not abs(v["alpha0"] + v[dtheta]) < 0.5 * math.pi:
            raise rt.ParameterError(f"'{dtheta}' = {v[dtheta]!r} rad gives the initial pitch angle alpha0 + {dtheta} = "
                                    f"{v['alpha0'] + v[dtheta]!r} rad; it must satisfy |alpha0 + {dtheta}| < pi/2")
        if v["max_step"] <= 0.0:
            raise rt.ParameterError(f"'max_step' must be > 0, got {v['max_step']!r} s")
        key = tuple(v[n] for n in ("mass", "Ixx", "Iyy", "Izz", "Ixz", *(n for row in self.added for n in row)))
        if key != getattr(self, "_matrix_key", None):  # re-check whenever an entry changed
            mt = self.total_mass_matrix()
            if np.min(np.linalg.eigvalsh(0.5 * (mt + mt.T))) <= 0.0:
                raise rt.ParameterError("'added_mass': the symmetric part of M_rb + M_add is not positive definite")
            inv = np.linalg.inv(mt)
            if not np.all(np.isfinite(inv)):
                raise rt.ParameterError("'added_mass': M_rb + M_add is singular")
            self.m_inv = [[float(x) for x in row] for row in inv]
            self.m_add = [[float(v[self.added[i][j]]) for j in range(6)] for i in range(6)]
            self._matrix_key = key
        self.check_stations()

    def check_stations(self) -> None:
        """The stations' parameters: finite, mass >= 0, axes a rotation (:data:`AXES_TOLERANCE`)."""
        v = self.values
        key = tuple(v[n] for names in self.station_parameters for n in names)
        if key == getattr(self, "_station_key", None):
            return
        self.station_inertia, self.station_added_mass = [], []
        for (station, _), names in zip(self.stations, self.station_parameters):
            x = np.array([rt.check_finite(n, v[n]) for n in names])
            if x[0] < 0.0:
                raise rt.ParameterError(f"'{station}.mass' must be >= 0, got {x[0]!r} kg")
            axes = x[16:25].reshape(3, 3)
            if np.max(np.abs(axes @ axes.T - np.eye(3))) > AXES_TOLERANCE or np.linalg.det(axes) < 0.0:
                raise rt.ParameterError(f"'{station}.axes' is not a rotation (orthonormal rows, determinant +1 "
                                        f"within {AXES_TOLERANCE:g})")
            self.station_inertia.append(StationInertia(float(x[0]), x[1:4], x[4:13].reshape(3, 3), x[13:16], axes))
            self.station_added_mass.append(x[25:61].reshape(6, 6))
        self._station_key = key

    def start(self) -> None:
        v = self.values
        self.nu0 = trimmed_velocity(v["alpha0"], v["U0"])
        q, nu = initial_attitude_and_velocity(v["alpha0"], v["U0"], [v[n] for n in self.delta_euler0])
        self.state = [0.0, 0.0, -v["altitude0"], *q, *nu, 0.0, 0.0, 0.0]
        self.publish(self.state)

    # ----------------------------------------------------------------------------------------
    def derivatives(self, x: Vector, fa: Vector, ma: Vector) -> tuple[Vector, Vector]:
        """State derivative dx/dt and the acceleration d/dt(u,v,w,p,q,r) at state x."""
        v = self.values
        m, ixx, iyy, izz, ixz = v["mass"], v["Ixx"], v["Iyy"], v["Izz"], v["Ixz"]
        q = x[3:7]
        u, vv, w, p, qq, r = x[7:13]
        fgt = gravity_and_thrust_body(q, m, v["g"], v["thrust"])
        fx = fa[0] + fgt[0] - m * (qq * w - r * vv)
        fy = fa[1] + fgt[1] - m * (r * u - p * w)
        fz = fa[2] + fgt[2] - m * (p * vv - qq * u)
        hx, hy, hz = ixx * p - ixz * r, iyy * qq, izz * r - ixz * p  # J omega
        mx = ma[0] - (qq * hz - r * hy)
        my = ma[1] - (r * hx - p * hz)
        mz = ma[2] - (p * hy - qq * hx)
        acc = [m0 * fx + m1 * fy + m2 * fz + m3 * mx + m4 * my + m5 * mz  # (M_rb + M_add)^-1 rhs
               for m0, m1, m2, m3, m4, m5 in self.m_inv]
        dx = [*kin.earth_from_body(q, (u, vv, w)), *kin.quaternion_rate(q, (p, qq, r)), *acc]
        return dx, acc

    def input_loads(self) -> tuple[Vector, Vector]:
        """Trim + input perturbation aerodynamic force and moment (without apparent mass)."""
        v = self.values
        fa = [v[t] + v[a] for t, a in zip(self.trim_f, self.aero_f)]
        ma = [v[t] + v[a] for t, a in zip(self.trim_m, self.aero_m)]
        return fa, ma

    def advance(self, t: float, dt: float) -> None:
        ratio = dt / self.values["max_step"]
        if ratio > MAX_INTERNAL_STEPS:
            raise rt.ParameterError(f"the communication step {dt!r} s needs {ratio:.6g} internal steps of at most "
                                    f"'max_step' = {self.values['max_step']!r} s; at most {MAX_INTERNAL_STEPS} are "
                                    "allowed (increase max_step or shorten the communication step)")
        n = max(1, math.ceil(ratio - 1e-9))
        h = dt / n
        fa, ma = self.input_loads()
        x = self.state
        f = self.derivatives
        for _ in range(n):
            k1, _a = f(x, fa, ma)
            k2, _a = f([xi + 0.5 * h * ki for xi, ki in zip(x, k1)], fa, ma)
            k3, _a = f([xi + 0.5 * h * ki for xi, ki in zip(x, k2)], fa, ma)
            k4, _a = f([xi + h * ki for xi, ki in zip(x, k3)], fa, ma)
            x = [xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
            norm = math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)
            x[3:7] = [qi / norm for qi in x[3:7]]
        for i, xi in enumerate(x):
            if not math.isfinite(xi):
                raise rt.ParameterError(f"state became non-finite (component {i}) at t={t + dt!r}")
        self.state = x
        self.publish(x)

    def perturbation_loads(self, acc: Vector) -> Vector:
        """Complete perturbation aerodynamic loads (F, M) = (aero.F, aero.M) - M_add acc (6 values)."""
        v = self.values
        aero = [v[n] for n in (*self.aero_f, *self.aero_m)]
        return [a - sum(m * b for m, b in zip(row, acc)) for a, row in zip(aero, self.m_add)]

    def publish(self, x: Vector) -> None:
        """Write the state outputs for state x; the acceleration outputs follow on demand."""
        q = x[3:7]
        groups = {"position": x[0:3], "quaternion": q, "euler": kin.euler_from_quaternion(q),
                  "velocity": x[7:10], "rates": x[10:13],
                  "motion.dV": [-(a - b) for a, b in zip(x[7:10], self.nu0)],
                  "motion.omega": x[10:13]}
        self.write_groups(groups)
        self.accelerations_stale = True

    def write_groups(self, groups: dict[str, Vector]) -> None:
        for base, values in groups.items():
            for name, value in zip(self.out[base], values):
                self.values[name] = float(value)

    def acceleration_output(self, name: str) -> float:
        """An output that depends on the accelerations (state and current inputs), refreshed if stale."""
        if self.accelerations_stale and self.state:
            self.publish_accelerations(self.state)
        return self.values[name]

    def publish_accelerations(self, x: Vector) -> None:
        """Write loads, load_factor and motion.*_dot for state x and the current inputs."""
        v = self.values
        fa, ma = self.input_loads()
        _, acc = self.derivatives(x, fa, ma)
        loads = self.perturbation_loads(acc)
        self.write_groups({"motion.dV_dot": [-a for a in acc[0:3]], "motion.omega_dot": acc[3:6],
                           "loads.F": loads[0:3], "loads.M": loads[3:6]})
        f_aero_z = v[self.trim_f[2]] + loads[2]
        v["load_factor"] = -(f_aero_z + thrust_body(x[3:7], v["thrust"])[2]) / (v["mass"] * v["g"])
        if self.stations:
            self.publish_station_loads(x, acc)
        self.accelerations_stale = False

    def publish_station_loads(self, x: Vector, acc: Vector) -> None:
        """The station outputs: aerodynamic input − M_s ν̇ + the inertial increment
        (:func:`gustrom.core.station_inertia.inertial_loads` at a_cg = ν̇ + ω × ν, gravity from the trim's)."""
        v = self.values
        nu, omega, nu_dot = np.array(x[7:10]), np.array(x[10:13]), np.array(acc)
        a_cg = nu_dot[:3] + np.cross(omega, nu)
        g = (0.0, 0.0, v["g"])
        trim = kin.quaternion_from_euler((0.0, v["alpha0"], 0.0))
        d_gravity = np.subtract(kin.body_from_earth(x[3:7], g), kin.body_from_earth(trim, g))
        k = 0
        for inputs, st, m_s in zip(self.station_inputs, self.station_inertia, self.station_added_mass):
            total = np.array([v[n] for n in inputs]) - m_s @ nu_dot
            total += inertial_loads(st, a_cg, nu_dot[3:], d_gravity, omega)
            for value in total:
                v[self.station_outputs[k]] = float(value)
                k += 1

    def _store(self, name: str, value: float, cast) -> None:
        super()._store(name, value, cast)
        if name in self.input_names:
            self.accelerations_stale = True
