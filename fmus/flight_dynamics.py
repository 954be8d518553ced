"""FlightDynamics6DOF FMU: nonlinear rigid-body equations of a free-flying aircraft.

Model
-----
Flat, non-rotating Earth; Earth axes x north, y east, z down; body axes x forward, y right,
z down, origin at the centre of gravity. State: Earth position r_E, attitude quaternion
q = (q0, q1, q2, q3) (body -> Earth, scalar first; normalised after every internal step),
body velocity nu_t = (u, v, w) and body rates omega = (p, q, r).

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

Initial state: level trimmed flight at ``altitude0`` with pitch theta0 = ``alpha0``, zero
roll and heading, nu_t0 = U0 (cos alpha0, 0, sin alpha0), omega = 0. The default ``trim.F``
makes that state an exact equilibrium with the default mass, g, alpha0 and thrust.

Outputs
-------
States (``position``, ``quaternion``, ``euler`` = (phi, theta, psi), ``velocity``, ``rates``),
``load_factor`` n_z = -(F_aero,z + T_b,z) / (m g) with F_aero = trim.F + aero.F - (M_add nu_dot)
the complete aerodynamic force including its apparent-mass part (= cos(theta) in level trim),
and the motion signals for an aerodynamic ROM: ``motion.dV`` = V_rel,b - V_rel,b0 with the
relative wind V_rel,b = -R_be v_E = -nu_t (air at rest) and V_rel,b0 = -nu_t0,
``motion.omega`` = (p, q, r), and ``motion.dV_dot`` = -d(nu_t)/dt, ``motion.omega_dot`` =
d(omega)/dt evaluated from the equations of motion at the end of the step.

Integration
-----------
Classical 4th-order Runge-Kutta. Each communication step dt is split into
N = ceil(dt / max_step) equal internal steps (so the internal step is min(dt, max_step) up to
rounding the division to a whole number). The inputs are held constant over the
communication step (zero-order hold at the value set before ``fmi2DoStep``), so outputs at
the end of a step depend on the inputs only through the step just taken: no output has
direct feedthrough from an input (``dependencies=""``).
"""
from __future__ import annotations

import math

import numpy as np

if __package__:
    from . import _fmu_runtime as rt
else:  # inside an FMU: the helper is a top-level module whose name is unique to this FMU
    import importlib

    rt = importlib.import_module(__name__ + "__fmu_runtime")

from pythonfmu.enums import Fmi2Causality

# pythonfmu's C++ loader finds the slave class with the regex ``^class (\w+)\(\s*Fmi2Slave\s*\):``
# so the base class must be spelled ``Fmi2Slave`` here; it is gustrom's error-handling base.
Fmi2Slave = rt.GustromSlave

Vector = list[float]


# ---------------------------------------------------------------------------------------------
# Rigid-body kinematics
# ---------------------------------------------------------------------------------------------
def quaternion_from_euler(phi: float, theta: float, psi: float) -> Vector:
    """Body->Earth quaternion (scalar first) of the 3-2-1 Euler angles (rad)."""
    cf, sf = math.cos(phi / 2), math.sin(phi / 2)
    ct, st = math.cos(theta / 2), math.sin(theta / 2)
    cp, sp = math.cos(psi / 2), math.sin(psi / 2)
    return [cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp]


def rotation_body_to_earth(q: Vector) -> tuple[tuple[float, float, float], ...]:
    """Direction-cosine matrix R_eb (rows) of the unit quaternion q: v_E = R_eb v_b."""
    q0, q1, q2, q3 = q
    return ((q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)),
            (2 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 - q0 * q1)),
            (2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3))


def euler_from_quaternion(q: Vector) -> Vector:
    """3-2-1 Euler angles (phi, theta, psi) in rad of the body->Earth quaternion q."""
    q0, q1, q2, q3 = q
    phi = math.atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    s = 2 * (q0 * q2 - q1 * q3)
    theta = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)  # guard rounding only
    psi = math.atan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))
    return [phi, theta, psi]


def gravity_and_thrust_body(q: Vector, mass: float, g: float, thrust: float) -> Vector:
    """Body-axis force of gravity m g e_z(Earth) and horizontal thrust along the heading."""
    r = rotation_body_to_earth(q)
    q0, q1, q2, q3 = q
    psi = math.atan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))
    fe = (thrust * math.cos(psi), thrust * math.sin(psi), mass * g)
    return [r[0][j] * fe[0] + r[1][j] * fe[1] + r[2][j] * fe[2] for j in range(3)]  # R_be fe


def thrust_body(q: Vector, thrust: float) -> Vector:
    """Body-axis components of the horizontal thrust along the heading."""
    return gravity_and_thrust_body(q, 0.0, 0.0, thrust)


def trim_force(mass: float, g: float, alpha0: float, thrust: float) -> Vector:
    """Body-fixed trim aerodynamic force that balances gravity and thrust in level flight at alpha0."""
    return [-f for f in gravity_and_thrust_body(quaternion_from_euler(0.0, alpha0, 0.0), mass, g, thrust)]


DEFAULTS = dict(mass=220000.0, Ixx=1.88e7, Iyy=3.42e7, Izz=5.13e7, Ixz=9.9e5, g=9.80665,
                U0=0.85 * 299.5, alpha0=0.03, altitude0=10000.0, thrust=1.2e5, max_step=0.005)
"""Default aircraft: 220 t twin-aisle transport; inertias scaled from Heffley & Jewell's 747
data (NASA CR-2144) by mass (220/289); thrust about m g / 18."""


class FlightDynamics6DOF(Fmi2Slave):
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
        self.add_real("max_step", d["max_step"], causality=par, unit="s", description="largest internal RK4 step")
        self.aero_f = rt.names("aero.F", 3)
        self.aero_m = rt.names("aero.M", 3)
        for i, name in enumerate(self.aero_f):
            self.add_real(name, 0.0, causality=inp, unit="N", description=f"perturbation aerodynamic force, body axis {i + 1} (without apparent mass)")
        for i, name in enumerate(self.aero_m):
            self.add_real(name, 0.0, causality=inp, unit="N.m", description=f"perturbation aerodynamic moment about the CG, body axis {i + 1} (without apparent mass)")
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
        self.add_real("load_factor", 0.0, causality=out, unit="1", depends_on=(),
                      description="normal load factor n_z = -(aero z force incl. trim and apparent mass + thrust z)/(m g)")
        motion = [("motion.dV", "m/s", "perturbation of the body-axis relative air velocity, V_rel - V_rel0"),
                  ("motion.omega", "rad/s", "body rates (p, q, r) for the aerodynamic ROM"),
                  ("motion.dV_dot", "m/s2", "time derivative of motion.dV (end of step)"),
                  ("motion.omega_dot", "rad/s2", "body angular acceleration (end of step)")]
        for base, unit, text in motion:
            self.out[base] = rt.names(base, 3)
            for i, name in enumerate(self.out[base]):
                self.add_real(name, 0.0, causality=out, unit=unit, depends_on=(), description=f"{text}, component {i + 1}")
        self.finish_registration()
        self.state: Vector = []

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
                   "max_step", *self.trim_f, *self.trim_m, *(n for row in self.added for n in row)]
        for name in scalars:
            rt.check_finite(name, v[name])
        if v["mass"] <= 0.0:
            raise rt.ParameterError(f"'mass' must be > 0, got {v['mass']!r} kg")
        for name in ("Ixx", "Iyy", "Izz"):
            if v[name] <= 0.0:
                raise rt.ParameterError(f"'{name}' must be > 0, got {v[name]!r} kg m^2 (inertia not positive definite)")
        if v["Ixx"] * v["Izz"] - v["Ixz"] ** 2 <= 0.0:
            raise rt.ParameterError(f"inertia not positive definite: Ixx*Izz - Ixz^2 <= 0 (Ixz = {v['Ixz']!r})")
        if v["g"] <= 0.0:
            raise rt.ParameterError(f"'g' must be > 0, got {v['g']!r} m/s^2")
        if v["U0"] < 0.0:
            raise rt.ParameterError(f"'U0' must be >= 0, got {v['U0']!r} m/s")
        if not abs(v["alpha0"]) < 0.5 * math.pi:
            raise rt.ParameterError(f"'alpha0' must satisfy |alpha0| < pi/2, got {v['alpha0']!r} rad")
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

    def start(self) -> None:
        v = self.values
        a0 = v["alpha0"]
        q = quaternion_from_euler(0.0, a0, 0.0)
        self.nu0 = [v["U0"] * math.cos(a0), 0.0, v["U0"] * math.sin(a0)]
        self.state = [0.0, 0.0, -v["altitude0"], *q, *self.nu0, 0.0, 0.0, 0.0]
        self.publish(self.state)

    # ----------------------------------------------------------------------------------------
    def derivatives(self, x: Vector, fa: Vector, ma: Vector) -> tuple[Vector, Vector]:
        """State derivative dx/dt and the acceleration d/dt(u,v,w,p,q,r) at state x."""
        v = self.values
        m, ixx, iyy, izz, ixz = v["mass"], v["Ixx"], v["Iyy"], v["Izz"], v["Ixz"]
        q = x[3:7]
        u, vv, w, p, qq, r = x[7:13]
        r_eb = rotation_body_to_earth(q)
        fgt = gravity_and_thrust_body(q, m, v["g"], v["thrust"])
        fx = fa[0] + fgt[0] - m * (qq * w - r * vv)
        fy = fa[1] + fgt[1] - m * (r * u - p * w)
        fz = fa[2] + fgt[2] - m * (p * vv - qq * u)
        hx, hy, hz = ixx * p - ixz * r, iyy * qq, izz * r - ixz * p  # J omega
        mx = ma[0] - (qq * hz - r * hy)
        my = ma[1] - (r * hx - p * hz)
        mz = ma[2] - (p * hy - qq * hx)
        rhs = (fx, fy, fz, mx, my, mz)
        acc = [sum(a * b for a, b in zip(row, rhs)) for row in self.m_inv]
        q0, q1, q2, q3 = q
        dx = [r_eb[0][0] * u + r_eb[0][1] * vv + r_eb[0][2] * w,
              r_eb[1][0] * u + r_eb[1][1] * vv + r_eb[1][2] * w,
              r_eb[2][0] * u + r_eb[2][1] * vv + r_eb[2][2] * w,
              0.5 * (-q1 * p - q2 * qq - q3 * r),
              0.5 * (q0 * p + q2 * r - q3 * qq),
              0.5 * (q0 * qq + q3 * p - q1 * r),
              0.5 * (q0 * r + q1 * qq - q2 * p),
              *acc]
        return dx, acc

    def loads(self) -> tuple[Vector, Vector]:
        """Trim + perturbation aerodynamic force and moment (without apparent mass)."""
        v = self.values
        fa = [v[t] + v[a] for t, a in zip(self.trim_f, self.aero_f)]
        ma = [v[t] + v[a] for t, a in zip(self.trim_m, self.aero_m)]
        return fa, ma

    def advance(self, t: float, dt: float) -> None:
        n = max(1, math.ceil(dt / self.values["max_step"] - 1e-9))
        h = dt / n
        fa, ma = self.loads()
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

    def publish(self, x: Vector) -> None:
        """Write all outputs for state x (accelerations with the currently held inputs)."""
        v = self.values
        fa, ma = self.loads()
        _, acc = self.derivatives(x, fa, ma)
        q = x[3:7]
        groups = {"position": x[0:3], "quaternion": q, "euler": euler_from_quaternion(q),
                  "velocity": x[7:10], "rates": x[10:13],
                  "motion.dV": [-(a - b) for a, b in zip(x[7:10], self.nu0)],
                  "motion.omega": x[10:13],
                  "motion.dV_dot": [-a for a in acc[0:3]],
                  "motion.omega_dot": acc[3:6]}
        for base, values in groups.items():
            for name, value in zip(self.out[base], values):
                v[name] = float(value)
        apparent_z = sum(self.m_add[2][j] * acc[j] for j in range(6))
        f_aero_z = fa[2] - apparent_z
        v["load_factor"] = -(f_aero_z + thrust_body(q, v["thrust"])[2]) / (v["mass"] * v["g"])
