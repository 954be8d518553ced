/* The FlightDynamics6DOF core: the nonlinear rigid body of fmus/flight_dynamics.py and
 * gustrom/core/kinematics.py (docs/design.md §8.4) with the same operations in the same order.
 *
 * State x = (r_E, q, nu_t, omega): Earth position, attitude quaternion body -> Earth (scalar first,
 * Hamilton product), body velocity (u, v, w) and body rates (p, q, r):
 *
 *   dr_E/dt = R_eb(q) nu_t,   dq/dt = 1/2 q (x) (0, omega),
 *   (M_rb + M_add) d/dt (nu_t, omega) = (F_b - omega x (m nu_t),  M_b - omega x (J omega)),
 *   F_b = trim.F + aero.F + R_be (0, 0, m g) + R_be T (cos psi, sin psi, 0),   M_b = trim.M + aero.M,
 *
 * M_rb = blockdiag(m I_3, J), J = [[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]]; the accelerations
 * are (M_rb + M_add)^-1 times the right-hand side, the inverse computed once from the parameters.
 * Classical RK4 with N = ceil(h / max_step - 1e-9) equal internal steps, the inputs held over the
 * communication step, q normalised after every internal step.
 *
 * Initial state: r_E = (0, 0, -altitude0), q = q(dphi, alpha0 + dtheta, dpsi), omega = 0 and
 * nu_t = R_be(q) R_eb(q(0, alpha0, 0)) nu_t0 with nu_t0 = U0 (cos alpha0, 0, sin alpha0).
 *
 * Outputs: position, quaternion, euler (3-2-1), velocity, rates, motion.dV = -(nu_t - nu_t0),
 * motion.omega; from the accelerations nu_dot at the current state and inputs (direct
 * feedthrough): motion.dV_dot = -d(nu_t)/dt, motion.omega_dot, (loads.F, loads.M) =
 * (aero.F, aero.M) - M_add nu_dot and load_factor = -(trim.F[3] + loads.F[3] + T_b,z) / (m g).
 *
 * Besides the checks of the Python slave (finite, J and the symmetric part of M_rb + M_add positive
 * definite, g > 0, U0 >= 0, |alpha0|, |alpha0 + dtheta| < pi/2, max_step > 0) the mass model must
 * be physical and well conditioned and the integration bounded:
 *   MASS_MIN <= mass <= MASS_MAX;  GYRATION_MIN <= I / mass <= GYRATION_MAX for Ixx, Iyy, Izz;
 *   D = diag(M_rb + M_add) >= DIAGONAL_MIN diag(M_rb) (the apparent mass removes at most that much);
 *   cond_1(D^-1/2 (M_rb + M_add) D^-1/2) <= CONDITION_MAX (unit-free);
 *   max_step >= MAX_STEP_MIN and at most MAX_SUBSTEPS internal steps per communication step.
 *
 * Monitoring stations (gustrom_stations.h, the payload's station table): each station's parameters and
 * inputs follow aero.M, its outputs <station>.<component> follow loads.M; each output is
 * aero.<station> - M_s nu_dot + the inertial loads of its outboard masses (gr_station_loads), the
 * increment from the 1 g trim (direct feedthrough like loads.F).
 *
 * Payload: gustrom_values.h (no gust stations; the start values of the 56 parameters and 6 inputs and of
 * the stations' parameters and inputs; the station table).
 */
#include <math.h>
#include <string.h>

#include "gustrom_linalg.h"
#include "gustrom_values.h"

#define GR_HALF_PI 1.57079632679489661923
#define MASS_MIN 1e-3            /* kg */
#define MASS_MAX 1e9             /* kg */
#define GYRATION_MIN 1e-6        /* m^2: I / mass, radius of gyration 1 mm .. 1 km */
#define GYRATION_MAX 1e6
#define DIAGONAL_MIN 1e-3
#define CONDITION_MAX 1e10
#define MAX_STEP_MIN 1e-6        /* s */
#define MAX_SUBSTEPS 100000.0    /* internal RK4 steps per communication step */
#define N_X 13                   /* r_E (3), q (4), nu_t (3), omega (3) */

/* Parameters and inputs (value reference - 1). */
enum { MASS, IXX, IYY, IZZ, IXZ, G, U0, ALPHA0, ALTITUDE0, THRUST, TRIM_F, TRIM_M = TRIM_F + 3, ADDED = TRIM_M + 3,
       DELTA_EULER0 = ADDED + 36, MAX_STEP = DELTA_EULER0 + 3, AERO_F, AERO_M = AERO_F + 3, STATIONS = AERO_M + 3 };
/* Outputs (index from the first output); the stations' GR_STATION_LOADS each from STATION_LOADS on. */
enum { POSITION, QUATERNION = 3, EULER = 7, VELOCITY = 10, RATES = 13, LOAD_FACTOR = 16, DV = 17, OMEGA = 20,
       DV_DOT = 23, OMEGA_DOT = 26, LOADS_F = 29, LOADS_M = 32, STATION_LOADS = 35 };

static const GrGroup GROUPS[] = {
    {"mass", 1, GR_REAL, GR_PARAMETER}, {"Ixx", 1, GR_REAL, GR_PARAMETER}, {"Iyy", 1, GR_REAL, GR_PARAMETER},
    {"Izz", 1, GR_REAL, GR_PARAMETER}, {"Ixz", 1, GR_REAL, GR_PARAMETER}, {"g", 1, GR_REAL, GR_PARAMETER},
    {"U0", 1, GR_REAL, GR_PARAMETER}, {"alpha0", 1, GR_REAL, GR_PARAMETER},
    {"altitude0", 1, GR_REAL, GR_PARAMETER}, {"thrust", 1, GR_REAL, GR_PARAMETER},
    {"trim.F", 3, GR_REAL, GR_PARAMETER}, {"trim.M", 3, GR_REAL, GR_PARAMETER},
    {"added_mass", GR_MATRIX6, GR_REAL, GR_PARAMETER}, {"delta_euler0", 3, GR_REAL, GR_PARAMETER},
    {"max_step", 1, GR_REAL, GR_PARAMETER}, {"aero.F", 3, GR_REAL, GR_INPUT}, {"aero.M", 3, GR_REAL, GR_INPUT},
    {"", GR_LOAD_STATION_STARTS, GR_REAL, GR_PARAMETER},
    {"position", 3, GR_REAL, GR_OUTPUT}, {"quaternion", 4, GR_REAL, GR_OUTPUT}, {"euler", 3, GR_REAL, GR_OUTPUT},
    {"velocity", 3, GR_REAL, GR_OUTPUT}, {"rates", 3, GR_REAL, GR_OUTPUT}, {"load_factor", 1, GR_REAL, GR_OUTPUT},
    {"motion.dV", 3, GR_REAL, GR_OUTPUT}, {"motion.omega", 3, GR_REAL, GR_OUTPUT},
    {"motion.dV_dot", 3, GR_REAL, GR_OUTPUT}, {"motion.omega_dot", 3, GR_REAL, GR_OUTPUT},
    {"loads.F", 3, GR_REAL, GR_OUTPUT}, {"loads.M", 3, GR_REAL, GR_OUTPUT},
    {"", GR_LOAD_STATION_OUTPUTS, GR_REAL, GR_OUTPUT}};
/* own state: the started flag, then x */
static const GrLayout LAYOUT = {GROUPS, sizeof GROUPS / sizeof GROUPS[0], 1 + N_X, 0, GR_MAX_LOAD_STATIONS};

typedef struct {
    GrValues v;                  /* first: the GrBlock value functions take the model as its GrValues */
    /* derived from the parameters (prepare) */
    double m_inv[36];            /* (M_rb + M_add)^-1, row-major */
    double nu0[3];               /* trimmed body velocity nu_t0 */
    double gravity0[3];          /* gravity (acceleration) in body axes at the trimmed attitude */
    double x0[N_X];              /* initial state */
} Flight;

/* ------------------------------------------------------------------------------------------ */
/* kinematics (gustrom/core/kinematics.py)                                                     */
/* ------------------------------------------------------------------------------------------ */
/* c = a (x) b, the Hamilton product */
static void quaternion_multiply(const double *a, const double *b, double *c)
{
    c[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    c[1] = a[0] * b[1] + b[0] * a[1] + a[2] * b[3] - a[3] * b[2];
    c[2] = a[0] * b[2] + b[0] * a[2] + a[3] * b[1] - a[1] * b[3];
    c[3] = a[0] * b[3] + b[0] * a[3] + a[1] * b[2] - a[2] * b[1];
}

/* The quaternion of the 3-2-1 Euler angles (phi, theta, psi). */
static void quaternion_from_euler(double phi, double theta, double psi, double *q)
{
    const double cf = cos(0.5 * phi), sf = sin(0.5 * phi), ct = cos(0.5 * theta), st = sin(0.5 * theta);
    const double cp = cos(0.5 * psi), sp = sin(0.5 * psi);
    q[0] = cf * ct * cp + sf * st * sp;
    q[1] = sf * ct * cp - cf * st * sp;
    q[2] = cf * st * cp + sf * ct * sp;
    q[3] = cf * ct * sp - sf * st * cp;
}

/* Heading psi = atan2(2 (q0 q3 + q1 q2), 1 - 2 (q2^2 + q3^2)). */
static double heading(const double *q)
{
    return atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
}

/* R_eb(q) v (transpose = 0) or R_eb(q)^T v, with R in the homogeneous form (a rotation times |q|^2). */
static void rotate(const double *q, const double *v, int transpose, double *out)
{
    const double s0 = q[0] * q[0], s1 = q[1] * q[1], s2 = q[2] * q[2], s3 = q[3] * q[3];
    const double q12 = q[1] * q[2], q03 = q[0] * q[3], q13 = q[1] * q[3], q02 = q[0] * q[2];
    const double q23 = q[2] * q[3], q01 = q[0] * q[1];
    double r[3][3];
    int i;
    r[0][0] = s0 + s1 - s2 - s3;
    r[1][1] = s0 - s1 + s2 - s3;
    r[2][2] = s0 - s1 - s2 + s3;
    r[0][1] = 2.0 * (q12 - q03);
    r[0][2] = 2.0 * (q13 + q02);
    r[1][0] = 2.0 * (q12 + q03);
    r[1][2] = 2.0 * (q23 - q01);
    r[2][0] = 2.0 * (q13 - q02);
    r[2][1] = 2.0 * (q23 + q01);
    for (i = 0; i < 3; i++)
        out[i] = transpose ? r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2]
                           : r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
}

/* Body-axis force of gravity m g e_z (Earth) and the horizontal thrust along the heading. */
static void gravity_and_thrust_body(const double *q, double mass, double g, double thrust, double *f)
{
    const double psi = heading(q);
    const double earth[3] = {thrust * cos(psi), thrust * sin(psi), mass * g};
    rotate(q, earth, 1, f);
}

/* ------------------------------------------------------------------------------------------ */
/* parameters                                                                                  */
/* ------------------------------------------------------------------------------------------ */
/* 1 if the symmetric n x n matrix s is positive definite (its Cholesky factorisation exists). */
static int positive_definite(const double *s)
{
    double l[36];
    int i, j, k;
    for (j = 0; j < 6; j++) {
        double d = s[j * 6 + j];
        for (k = 0; k < j; k++)
            d -= l[j * 6 + k] * l[j * 6 + k];
        if (!(d > 0.0))
            return 0;
        l[j * 6 + j] = sqrt(d);
        for (i = j + 1; i < 6; i++) {
            double e = s[i * 6 + j];
            for (k = 0; k < j; k++)
                e -= l[i * 6 + k] * l[j * 6 + k];
            l[i * 6 + j] = e / l[j * 6 + j];
        }
    }
    return 1;
}

/* 1-norm of diag(w) a diag(w) (6 x 6). */
static double scaled_norm1(const double *a, const double *w)
{
    double norm = 0.0;
    int i, j;
    for (j = 0; j < 6; j++) {
        double col = 0.0;
        for (i = 0; i < 6; i++)
            col += fabs(a[i * 6 + j] * w[i] * w[j]);
        if (col > norm)
            norm = col;
    }
    return norm;
}

/* m_inv = (M_rb + M_add)^-1 after the checks of the mass model; 0 with msg. */
static int mass_matrix(Flight *f, GrMsg *msg)
{
    const double *p = f->v.value;
    const double rigid[6] = {p[MASS], p[MASS], p[MASS], p[IXX], p[IYY], p[IZZ]};
    double mt[36], sym[36], w[6], w_inv[6], condition;
    int i, j;
    for (i = 0; i < 36; i++)
        mt[i] = p[ADDED + i];
    for (i = 0; i < 6; i++)
        mt[i * 6 + i] += rigid[i];
    mt[3 * 6 + 5] += -p[IXZ];
    mt[5 * 6 + 3] += -p[IXZ];
    for (i = 0; i < 6; i++)
        for (j = 0; j < 6; j++)
            sym[i * 6 + j] = 0.5 * (mt[i * 6 + j] + mt[j * 6 + i]);
    if (!positive_definite(sym)) {
        gr_msg(msg, "'added_mass': the symmetric part of M_rb + M_add is not positive definite");
        return 0;
    }
    for (i = 0; i < 6; i++)
        if (!(mt[i * 6 + i] >= DIAGONAL_MIN * rigid[i])) {
            gr_msg(msg, "'added_mass[%d,%d]' = %.17g leaves %.17g of the rigid-body entry %.17g on the diagonal of "
                   "M_rb + M_add, less than 1e-3 of it", i + 1, i + 1, p[ADDED + 7 * i], mt[i * 6 + i], rigid[i]);
            return 0;
        }
    memcpy(sym, mt, sizeof mt);
    memset(f->m_inv, 0, sizeof f->m_inv);
    for (i = 0; i < 6; i++)
        f->m_inv[i * 6 + i] = 1.0;
    for (i = 0; i < 6; i++) {    /* Jacobi scaling D^-1/2, D = diag(M_rb + M_add) > 0 */
        w[i] = 1.0 / sqrt(mt[i * 6 + i]);
        w_inv[i] = sqrt(mt[i * 6 + i]);
    }
    if (!gr_lu_solve(6, sym, f->m_inv) || !gr_all_finite(36, f->m_inv)) {
        gr_msg(msg, "'added_mass': M_rb + M_add is singular");
        return 0;
    }
    condition = scaled_norm1(mt, w) * scaled_norm1(f->m_inv, w_inv);
    if (!(condition <= CONDITION_MAX)) {
        gr_msg(msg, "'added_mass': M_rb + M_add is ill-conditioned: the 1-norm condition number of D^-1/2 "
               "(M_rb + M_add) D^-1/2 (D its diagonal) is %.3g, more than %.0e", condition, CONDITION_MAX);
        return 0;
    }
    return 1;
}

/* 0 with msg unless lo <= value <= hi. */
static int within(double value, double lo, double hi, const char *name, const char *unit, GrMsg *msg)
{
    if (value >= lo && value <= hi)
        return 1;
    gr_msg(msg, "'%s' = %.17g %s is outside the physical range [%.0e, %.0e] %s", name, value, unit, lo, hi, unit);
    return 0;
}

/* Check the parameters (the Python slave's checks, then the rules of the header) and derive the
 * inverse mass matrix, nu_t0 and the initial state; 0 with msg. */
static int prepare(Flight *f, GrMsg *msg)
{
    static const char inertia[3][4] = {"Ixx", "Iyy", "Izz"};
    const double *p = f->v.value;
    const double m = p[MASS], alpha0 = p[ALPHA0], theta0 = p[ALPHA0] + p[DELTA_EULER0 + 1];
    const double g_earth[3] = {0.0, 0.0, p[G]};
    double q_trim[4], v_earth[3];
    int k;
    if (f->v.prepared)
        return 1;
    if (!within(m, MASS_MIN, MASS_MAX, "mass", "kg", msg))
        return 0;
    for (k = 0; k < 3; k++)
        if (!(p[IXX + k] >= GYRATION_MIN * m && p[IXX + k] <= GYRATION_MAX * m)) {
            gr_msg(msg, "'%s' = %.17g kg m^2 is outside the physical range [1e-6, 1e6] m^2 x mass (radius of "
                   "gyration 1 mm to 1 km)", inertia[k], p[IXX + k]);
            return 0;
        }
    if (!(p[IXX] * p[IZZ] - p[IXZ] * p[IXZ] > 0.0)) {
        gr_msg(msg, "inertia not positive definite: Ixx*Izz - Ixz^2 <= 0 (Ixz = %.17g)", p[IXZ]);
        return 0;
    }
    if (!(p[G] > 0.0)) {
        gr_msg(msg, "'g' must be > 0, got %.17g m/s^2", p[G]);
        return 0;
    }
    if (!(p[U0] >= 0.0)) {
        gr_msg(msg, "'U0' must be >= 0, got %.17g m/s", p[U0]);
        return 0;
    }
    if (!(fabs(alpha0) < GR_HALF_PI)) {
        gr_msg(msg, "'alpha0' must satisfy |alpha0| < pi/2, got %.17g rad", alpha0);
        return 0;
    }
    if (!(fabs(theta0) < GR_HALF_PI)) {
        gr_msg(msg, "'delta_euler0[2]' = %.17g rad gives the initial pitch angle alpha0 + delta_euler0[2] = %.17g rad; "
               "it must satisfy |alpha0 + delta_euler0[2]| < pi/2", p[DELTA_EULER0 + 1], theta0);
        return 0;
    }
    if (!(p[MAX_STEP] >= MAX_STEP_MIN)) {
        gr_msg(msg, "'max_step' must be >= 1e-06 s (at most 1e5 internal steps per communication step), got "
               "%.17g s", p[MAX_STEP]);
        return 0;
    }
    if (!mass_matrix(f, msg))
        return 0;
    for (k = 0; k < (int)f->v.n_load_stations; k++)
        if (!gr_station_check(&f->v.load_stations[k], p + STATIONS + GR_STATION_STARTS * k, msg))
            return 0;
    f->nu0[0] = p[U0] * cos(alpha0);   /* nu_t0 = U0 (cos alpha0, 0, sin alpha0) */
    f->nu0[1] = 0.0;
    f->nu0[2] = p[U0] * sin(alpha0);
    quaternion_from_euler(0.0, alpha0, 0.0, q_trim);
    rotate(q_trim, f->nu0, 0, v_earth);    /* v_E0 = R_eb(trim) nu_t0, kept */
    rotate(q_trim, g_earth, 1, f->gravity0);
    memset(f->x0, 0, sizeof f->x0);
    f->x0[2] = -p[ALTITUDE0];
    quaternion_from_euler(p[DELTA_EULER0], theta0, p[DELTA_EULER0 + 2], f->x0 + 3);
    rotate(f->x0 + 3, v_earth, 1, f->x0 + 7);
    f->v.prepared = 1;
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* equations of motion                                                                         */
/* ------------------------------------------------------------------------------------------ */
/* dx/dt at x for the loads (trim + input) fa, ma; dx + 7 holds the accelerations d/dt (nu_t, omega). */
static void derivatives(const Flight *f, const double *x, const double *fa, const double *ma, double *dx)
{
    const double *p = f->v.value;
    const double m = p[MASS], ixx = p[IXX], iyy = p[IYY], izz = p[IZZ], ixz = p[IXZ];
    const double *q = x + 3, u = x[7], vv = x[8], w = x[9], pp = x[10], qq = x[11], r = x[12];
    const double omega[4] = {0.0, pp, qq, r};
    double fgt[3], rhs[6], hx, hy, hz, qdot[4];
    int i, j;
    gravity_and_thrust_body(q, m, p[G], p[THRUST], fgt);
    rhs[0] = fa[0] + fgt[0] - m * (qq * w - r * vv);
    rhs[1] = fa[1] + fgt[1] - m * (r * u - pp * w);
    rhs[2] = fa[2] + fgt[2] - m * (pp * vv - qq * u);
    hx = ixx * pp - ixz * r;     /* J omega */
    hy = iyy * qq;
    hz = izz * r - ixz * pp;
    rhs[3] = ma[0] - (qq * hz - r * hy);
    rhs[4] = ma[1] - (r * hx - pp * hz);
    rhs[5] = ma[2] - (pp * hy - qq * hx);
    rotate(q, x + 7, 0, dx);     /* dr_E/dt = R_eb nu_t */
    quaternion_multiply(q, omega, qdot);
    for (i = 0; i < 4; i++)      /* dq/dt = 1/2 q (x) (0, omega) */
        dx[3 + i] = 0.5 * qdot[i];
    for (i = 0; i < 6; i++) {    /* (M_rb + M_add)^-1 rhs */
        double a = f->m_inv[i * 6] * rhs[0];
        for (j = 1; j < 6; j++)
            a += f->m_inv[i * 6 + j] * rhs[j];
        dx[7 + i] = a;
    }
}

/* Trim + input aerodynamic force fa and moment ma (without apparent mass). */
static void input_loads(const Flight *f, double *fa, double *ma)
{
    const double *p = f->v.value;
    int i;
    for (i = 0; i < 3; i++) {
        fa[i] = p[TRIM_F + i] + p[AERO_F + i];
        ma[i] = p[TRIM_M + i] + p[AERO_M + i];
    }
}

/* The monitoring stations' load increments into out (GR_STATION_LOADS each) at state x with the accelerations
 * acc = d/dt(nu_t, omega): gr_station_loads at a_cg = nu_dot + omega x nu_t and the gravity perturbation
 * R_be(q) (0, 0, g) - gravity0. */
static void station_loads(const Flight *f, const double *x, const double *acc, double *out)
{
    const double *p = f->v.value, *nu = x + 7, *w = x + 10;
    const double g_earth[3] = {0.0, 0.0, p[G]};
    double a_cg[3], d_gravity[3];
    uint32_t k;
    int i;
    a_cg[0] = acc[0] + (w[1] * nu[2] - w[2] * nu[1]);
    a_cg[1] = acc[1] + (w[2] * nu[0] - w[0] * nu[2]);
    a_cg[2] = acc[2] + (w[0] * nu[1] - w[1] * nu[0]);
    rotate(x + 3, g_earth, 1, d_gravity);
    for (i = 0; i < 3; i++)
        d_gravity[i] -= f->gravity0[i];
    for (k = 0; k < f->v.n_load_stations; k++) {
        const double *par = p + STATIONS + GR_STATION_STARTS * k;
        gr_station_loads(par, par + GR_STATION_PARAMETERS, acc, a_cg, w, d_gravity, out + GR_STATION_LOADS * k);
    }
}

/* Every output at state x with the current inputs into out. */
static void outputs(const Flight *f, const double *x, double *out)
{
    const double *p = f->v.value, *q = x + 3, *acc;
    double fa[3], ma[3], dx[N_X], tb[3];
    int i, j;
    memcpy(out + POSITION, x, 3 * sizeof(double));
    memcpy(out + QUATERNION, q, 4 * sizeof(double));
    out[EULER] = atan2(2.0 * (q[0] * q[1] + q[2] * q[3]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]));
    out[EULER + 1] = 2.0 * (q[0] * q[2] - q[1] * q[3]);        /* the clip guards rounding only */
    out[EULER + 1] = asin(out[EULER + 1] < -1.0 ? -1.0 : out[EULER + 1] > 1.0 ? 1.0 : out[EULER + 1]);
    out[EULER + 2] = heading(q);
    memcpy(out + VELOCITY, x + 7, 3 * sizeof(double));
    memcpy(out + RATES, x + 10, 3 * sizeof(double));
    memcpy(out + OMEGA, x + 10, 3 * sizeof(double));
    input_loads(f, fa, ma);
    derivatives(f, x, fa, ma, dx);
    acc = dx + 7;
    for (i = 0; i < 3; i++) {
        out[DV + i] = -(x[7 + i] - f->nu0[i]);               /* V_rel,b - V_rel,b0 = -(nu_t - nu_t0) */
        out[DV_DOT + i] = -acc[i];
        out[OMEGA_DOT + i] = acc[3 + i];
    }
    for (i = 0; i < 6; i++) {    /* (aero.F, aero.M) - M_add nu_dot */
        double s = 0.0;
        for (j = 0; j < 6; j++)
            s += p[ADDED + 6 * i + j] * acc[j];
        out[LOADS_F + i] = p[AERO_F + i] - s;
    }
    gravity_and_thrust_body(q, 0.0, 0.0, p[THRUST], tb);
    out[LOAD_FACTOR] = -(p[TRIM_F + 2] + out[LOADS_F + 2] + tb[2]) / (p[MASS] * p[G]);
    if (f->v.n_load_stations > 0)
        station_loads(f, x, acc, out + STATION_LOADS);
}

/* x advanced by n RK4 steps of h with the loads fa, ma, q normalised after each; 0 if it leaves the
 * finite numbers. */
static int integrate(const Flight *f, double *x, long n, double h, const double *fa, const double *ma)
{
    double k1[N_X], k2[N_X], k3[N_X], k4[N_X], y[N_X], norm;
    long s;
    int i;
    for (s = 0; s < n; s++) {
        derivatives(f, x, fa, ma, k1);
        for (i = 0; i < N_X; i++)
            y[i] = x[i] + 0.5 * h * k1[i];
        derivatives(f, y, fa, ma, k2);
        for (i = 0; i < N_X; i++)
            y[i] = x[i] + 0.5 * h * k2[i];
        derivatives(f, y, fa, ma, k3);
        for (i = 0; i < N_X; i++)
            y[i] = x[i] + h * k3[i];
        derivatives(f, y, fa, ma, k4);
        for (i = 0; i < N_X; i++)
            x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        norm = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
        for (i = 3; i < 7; i++)
            x[i] = x[i] / norm;
        if (!(norm > 0.0 && isfinite(norm)) || !gr_all_finite(N_X, x))
            return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* the block                                                                                   */
/* ------------------------------------------------------------------------------------------ */
static void *create(const unsigned char *payload, size_t size, GrMsg *msg)
{
    return gr_values_create(sizeof(Flight), &LAYOUT, payload, size, msg);
}

/* The state: x once started, else the initial state of the parameters. */
static const double *state(const Flight *f) { return f->v.own[0] != 0.0 ? f->v.own + 1 : f->x0; }

/* The outputs computed from the state first if one is asked for and they are out of date (time invariant). */
static GrStatus get(void *model, double t, const uint32_t vr[], size_t n, double value[], GrMsg *msg)
{
    Flight *f = (Flight *)model;
    (void)t;
    if (f->v.dirty && gr_values_asks_output(&f->v, vr, n)) {
        if (!prepare(f, msg))
            return gr_values_read(&f->v, vr, n, value, 1, msg);
        outputs(f, state(f), f->v.value + f->v.n_starts);
        f->v.dirty = 0;
    }
    return gr_values_read(&f->v, vr, n, value, 0, msg);
}

/* Commit state x and the outputs in v.next. */
static void commit(Flight *f, const double *x)
{
    f->v.own[0] = 1.0;
    memcpy(f->v.own + 1, x, N_X * sizeof(double));
    memcpy(f->v.value + f->v.n_starts, f->v.next, (f->v.n_vars - f->v.n_starts) * sizeof(double));
    f->v.dirty = 0;
}

static GrStatus start(void *model, double t, GrMsg *msg)
{
    Flight *f = (Flight *)model;
    (void)t;
    if (!prepare(f, msg))
        return GR_ERROR;
    outputs(f, f->x0, f->v.next);
    if (!gr_values_finite_outputs(&f->v, f->v.next, msg))
        return GR_ERROR;
    commit(f, f->x0);
    return GR_OK;
}

static GrStatus step(void *model, double t, double h, GrMsg *msg)
{
    Flight *f = (Flight *)model;
    const double max_step = f->v.value[MAX_STEP];
    double x[N_X], fa[3], ma[3], n;
    (void)t;
    if (!prepare(f, msg))
        return GR_ERROR;
    n = ceil(h / max_step - 1e-9);   /* N = ceil(h / max_step) internal steps, at least 1 */
    if (!(n <= MAX_SUBSTEPS)) {
        gr_msg(msg, "'max_step' = %.17g s splits the communication step of %.17g s into %.17g internal steps, more "
               "than 1e5: take a larger max_step or smaller communication steps", max_step, h, n);
        return GR_ERROR;
    }
    if (n < 1.0)
        n = 1.0;
    memcpy(x, f->v.own + 1, sizeof x);
    input_loads(f, fa, ma);
    if (!integrate(f, x, (long)n, h / n, fa, ma)) {
        gr_msg(msg, "the state would become non-finite in the step of %.17g s: the inputs are too large", h);
        return GR_ERROR;
    }
    outputs(f, x, f->v.next);
    if (!gr_values_finite_outputs(&f->v, f->v.next, msg))
        return GR_ERROR;
    commit(f, x);
    return GR_OK;
}

const GrBlock gr_flight_dynamics_block = {GR_BLOCK_FLIGHT_DYNAMICS, "FlightDynamics6DOF", create,
                                          gr_values_destroy, gr_values_variables, gr_values_reset, gr_values_set, get,
                                          start, step, gr_values_state_size, gr_values_save, gr_values_load};
