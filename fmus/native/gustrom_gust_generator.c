/* The GustGenerator core: the CS-25.341(a) '1-cos' discrete gust at n gust stations, the model
 * of fmus/gust_generator.py and gustrom/core/gust.py (docs/design.md §8.3) with the same
 * operations in the same order.
 *
 *   U(s) = (U_ds / 2) (1 - cos(pi s / H))  for 0 <= s <= 2 H, else 0
 *   dU/dt = (U_ds / 2) (pi / H) sin(pi s / H) U_inf
 *   s_i(t) = U_inf (t - t_start) - (x_1 - x_i)   (the front reaches station i at t_i = t_start + (x_1 - x_i) / U_inf)
 *   H = H, or L / 2 when L > 0;   U_ds = amplitude if it is not 0, else
 *   U_ds = U_ref(altitude) F_g (H / 107 m)^(1/6) sqrt(rho_0 / rho_ISA(altitude))   (EAS -> TAS),
 *   F_g = Fg if Fg > 0, else (F_gz + F_gm) / 2,  F_gz = 1 - Z_mo / 76200 m,  F_gm = sqrt(R2 tan(pi R1 / 4)),
 *   R1 = MLW / MTOW,  R2 = MZFW / MTOW.
 *
 * Outputs: gust.U_ds, gust.H, and per station gust.w = -U, gust.w_dot (direction 1, vertical) or
 * gust.v = +U, gust.v_dot (direction 2, lateral), the other pair 0, or both pairs, from 45 deg:
 * gust.w = -U / sqrt(2), gust.v = +U / sqrt(2) and their rates (direction 3, oblique;
 * gustrom.core.gust.DIRECTION_COMPONENTS); gust.sigma = 0. They are a function of the
 * parameters and the time only, evaluated at the start time and at the end of every step.
 *
 * shape = 2: von Karman turbulence instead (gustrom_turbulence.c): station i sees
 * r(tau_i) u(tau_i), tau_i = t - t_start - (x_1 - x_i) / U_inf, in gust.w (direction 1) or gust.v
 * (direction 2; the oblique direction 3 is refused);
 * gust.U_ds = gust.H = 0 and gust.sigma = sigma, or U_sigma = U_sigma_ref(altitude) F_g for sigma = 0.
 *
 * Besides the checks of the Python slave, every gust arrival time t_i must lie within
 * |t_i| <= GR_T_MAX: beyond it a double resolves time more coarsely than 1e-10 s and the gust's
 * position is no longer physical (e.g. t_start = -1e308 would never arrive).
 *
 * Payload: gustrom_values.h (n_stations >= 1, the start values of the 21 + n parameters).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gustrom_turbulence.h"
#include "gustrom_values.h"

#define GR_PI 3.14159265358979323846
#define GR_T_MAX 1e6             /* s: largest |gust arrival time| (ulp(1e6 s) = 1.2e-10 s) */
#define MAX_STATIONS 250u
#define H_MIN 9.0                /* m, CS-25 gust gradient range */
#define H_MAX 107.0
#define H_L_RTOL 1e-12           /* an explicit H equal to L / 2 within this counts as equal */
#define UP_GUST_SIGN (-1.0)      /* w = -U: an up-gust in z-down axes */
#define SQRT_HALF 0.70710678118654752440   /* cos 45 deg = sin 45 deg: the oblique gust's split */
#define Z_MO_LIMIT 76200.0       /* m: Z_mo at which F_gz reaches 0 */
#define SHAPE_ONE_MINUS_COSINE 1.0
#define SHAPE_TURBULENCE 2.0

/* ISA (gustrom/core/atmosphere.py, ISO 2533) */
#define T_SEA_LEVEL 288.15
#define P_SEA_LEVEL 101325.0
#define RHO_SEA_LEVEL 1.225
#define GAS_CONSTANT 287.05287
#define G0 9.80665
#define LAPSE_RATE 0.0065
#define TROPOPAUSE 11000.0

/* Parameters (value reference - 1), then station.x[1..n]; outputs gust.U_ds, gust.H, then
 * gust.w, gust.w_dot, gust.v, gust.v_dot (n each). */
enum { H, L, FG, MLW, MTOW, MZFW, ZMO, ALTITUDE, AIRSPEED, AMPLITUDE, DIRECTION, T_START, ANY_LENGTH,
       SHAPE, SEED, SIGMA, TURBULENCE_SCALE, OMEGA_MIN, OMEGA_MAX, COMPONENTS, FADE, STATION };

static const GrGroup GROUPS[] = {
    {"H", 1, GR_REAL, GR_PARAMETER}, {"L", 1, GR_REAL, GR_PARAMETER}, {"Fg", 1, GR_REAL, GR_PARAMETER},
    {"MLW", 1, GR_REAL, GR_PARAMETER}, {"MTOW", 1, GR_REAL, GR_PARAMETER}, {"MZFW", 1, GR_REAL, GR_PARAMETER},
    {"Zmo", 1, GR_REAL, GR_PARAMETER}, {"altitude", 1, GR_REAL, GR_PARAMETER},
    {"airspeed", 1, GR_REAL, GR_PARAMETER}, {"amplitude", 1, GR_REAL, GR_PARAMETER},
    {"direction", 1, GR_INTEGER, GR_PARAMETER}, {"t_start", 1, GR_REAL, GR_PARAMETER},
    {"allow_any_length", 1, GR_BOOLEAN, GR_PARAMETER}, {"shape", 1, GR_INTEGER, GR_PARAMETER},
    {"seed", 1, GR_INTEGER, GR_PARAMETER}, {"sigma", 1, GR_REAL, GR_PARAMETER},
    {"turbulence_scale", 1, GR_REAL, GR_PARAMETER}, {"omega_min", 1, GR_REAL, GR_PARAMETER},
    {"omega_max", 1, GR_REAL, GR_PARAMETER}, {"components", 1, GR_INTEGER, GR_PARAMETER},
    {"fade", 1, GR_REAL, GR_PARAMETER}, {"station.x", GR_STATIONS, GR_REAL, GR_PARAMETER},
    {"gust.U_ds", 1, GR_REAL, GR_OUTPUT}, {"gust.H", 1, GR_REAL, GR_OUTPUT},
    {"gust.w", GR_STATIONS, GR_REAL, GR_OUTPUT}, {"gust.w_dot", GR_STATIONS, GR_REAL, GR_OUTPUT},
    {"gust.v", GR_STATIONS, GR_REAL, GR_OUTPUT}, {"gust.v_dot", GR_STATIONS, GR_REAL, GR_OUTPUT},
    {"gust.sigma", 1, GR_REAL, GR_OUTPUT}};
static const GrLayout LAYOUT = {GROUPS, sizeof GROUPS / sizeof GROUPS[0], 0, MAX_STATIONS, 0};

typedef struct {
    GrValues v;                  /* first: the GrBlock value functions take the model as its GrValues */
    double h_start;              /* H's start value: an H equal to it counts as not set */
    double h, u_ds;              /* gust gradient and design velocity of the parameters (prepare) */
    double t_out;                /* time of the outputs in v */
    double sigma;                /* RMS turbulence velocity of the parameters (prepare, turbulence) */
    GrTurbulence turbulence;     /* its cosines (prepare, turbulence) */
    double delay[MAX_STATIONS];  /* d_i = (x_1 - x_i) / U_inf (prepare, turbulence) */
    double *table;               /* gr_turbulence_delays's table (owned), table_size doubles */
    size_t table_size;
} Gust;

/* ------------------------------------------------------------------------------------------ */
/* CS-25.341(a) and the ISA (gustrom/core/gust.py, atmosphere.py)                              */
/* ------------------------------------------------------------------------------------------ */
/* ISA density at the geopotential altitude h (0..20 km):
 *   h <= 11 km: T = T0 - L h,  p = p0 (T / T0)^(g0 / (L R))
 *   above:      T = T11,       p = p11 exp(-g0 (h - 11 km) / (R T11)),   rho = p / (R T) */
static double isa_density(double h)
{
    const double t11 = T_SEA_LEVEL - LAPSE_RATE * TROPOPAUSE;
    const double exponent = G0 / (LAPSE_RATE * GAS_CONSTANT);
    double t, p;
    if (h <= TROPOPAUSE) {
        t = T_SEA_LEVEL - LAPSE_RATE * h;
        p = P_SEA_LEVEL * pow(t / T_SEA_LEVEL, exponent);
    } else {
        t = t11;
        p = P_SEA_LEVEL * pow(t11 / T_SEA_LEVEL, exponent) * exp(-G0 * (h - TROPOPAUSE) / (GAS_CONSTANT * t11));
    }
    return p / (GAS_CONSTANT * t);
}

/* CS-25.341(a)(5)(i) U_ref (m/s EAS): 17.07 at 0 m, 13.41 at 4572 m, 6.36 at 18288 m, linear between;
 * 0 with msg outside 0..18288 m. */
static int reference_velocity(double altitude, double *u_ref, GrMsg *msg)
{
    if (!(altitude >= 0.0 && altitude <= 18288.0)) {
        gr_msg(msg, "'altitude' = %.17g m is outside the CS-25 range [0, 18288] m (give an explicit 'amplitude' "
               "instead)", altitude);
        return 0;
    }
    if (altitude <= 4572.0)
        *u_ref = 17.07 + (13.41 - 17.07) * (altitude - 0.0) / (4572.0 - 0.0);
    else
        *u_ref = 13.41 + (6.36 - 13.41) * (altitude - 4572.0) / (18288.0 - 4572.0);
    return 1;
}

/* CS-25.341(a)(6) F_g = (F_gz + F_gm) / 2 of the masses and Z_mo; 0 with msg if they are refused. */
static int alleviation_factor(const double *p, double *fg, GrMsg *msg)
{
    static const char names[3][5] = {"MLW", "MTOW", "MZFW"};
    const double mtow = p[MTOW];
    int k;
    for (k = 0; k < 3; k++)
        if (!(p[MLW + k] > 0.0)) {
            gr_msg(msg, "'%s' must be finite and > 0, got %.17g", names[k], p[MLW + k]);
            return 0;
        }
    if (p[MLW] > mtow || p[MZFW] > mtow) {
        gr_msg(msg, "'MLW' (%.17g) and 'MZFW' (%.17g) must not exceed 'MTOW' (%.17g)", p[MLW], p[MZFW], mtow);
        return 0;
    }
    if (!(p[ZMO] >= 0.0 && p[ZMO] < Z_MO_LIMIT)) {
        gr_msg(msg, "'Zmo' must be in [0, 76200) m, got %.17g", p[ZMO]);
        return 0;
    }
    *fg = 0.5 * ((1.0 - p[ZMO] / Z_MO_LIMIT) + sqrt(p[MZFW] / mtow * tan(GR_PI * (p[MLW] / mtow) / 4.0)));
    return 1;
}

/* CS-25.341(b)(3)(i) U_sigma_ref (m/s TAS): 27.43 at 0 m, linear to 24.08 at 7315 m, constant to 18288 m;
 * 0 with msg outside 0..18288 m (gustrom/core/turbulence.py). */
static int reference_turbulence_intensity(double altitude, double *u_ref, GrMsg *msg)
{
    if (!(altitude >= 0.0 && altitude <= 18288.0)) {
        gr_msg(msg, "altitude %.17g m is outside the CS-25 turbulence range [0, 18288] m (give an explicit 'sigma' "
               "instead)", altitude);
        return 0;
    }
    *u_ref = altitude <= 7315.0 ? 27.43 + (24.08 - 27.43) * (altitude - 0.0) / (7315.0 - 0.0) : 24.08;
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* parameters                                                                                  */
/* ------------------------------------------------------------------------------------------ */
/* H from H and L (L = 2 H, 0: use H; an H set to anything but L / 2 conflicts), checked; 0 with msg. */
static int gust_gradient(const Gust *g, double *h, GrMsg *msg)
{
    const double *p = g->v.value;
    const int from_l = p[L] != 0.0;
    if (p[L] < 0.0) {
        gr_msg(msg, "'L' must be finite and >= 0 (0 = use 'H'), got %.17g m", p[L]);
        return 0;
    }
    *h = from_l ? 0.5 * p[L] : p[H];
    if (from_l && p[H] != g->h_start && !(fabs(p[H] - *h) <= H_L_RTOL * fmax(fabs(p[H]), fabs(*h)))) {
        gr_msg(msg, "'L' = %.17g m conflicts with 'H' = %.17g m: the gust length L must be 2 H (L / 2 = %.17g m); "
               "set only one of them", p[L], p[H], *h);
        return 0;
    }
    if (!(*h > 0.0) || (p[ANY_LENGTH] == 0.0 && !(*h >= H_MIN && *h <= H_MAX))) {
        gr_msg(msg, "%s = %.17g m%s must be %s", from_l ? "'H' = L/2" : "'H'", *h, from_l ? " (from 'L')" : "",
               *h > 0.0 ? "in the CS-25 range [9, 107] m (set allow_any_length to accept it)" : "> 0");
        return 0;
    }
    return 1;
}

/* The station delays and the table of the frozen field (allocated when it grows); 0 with msg. */
static int frozen_field(Gust *g, GrMsg *msg)
{
    const double *x = g->v.value + STATION;
    const uint32_t n = g->v.n_stations;
    const size_t size = gr_turbulence_table_size(&g->turbulence, n);
    uint32_t i;
    for (i = 0; i < n; i++)
        g->delay[i] = (x[0] - x[i]) / g->v.value[AIRSPEED];
    if (size > g->table_size) {
        free(g->table);
        g->table_size = 0;
        g->table = (double *)malloc(size * sizeof(double));
        if (g->table == NULL) {
            gr_msg(msg, "out of memory for the turbulence table of %lu doubles", (unsigned long)size);
            return 0;
        }
        g->table_size = size;
    }
    gr_turbulence_delays(&g->turbulence, g->delay, n, g->table);
    return 1;
}

/* Check the turbulence parameters and derive sigma, the cosines and the frozen field; 0 with msg. */
static int prepare_turbulence(Gust *g, GrMsg *msg)
{
    const double *p = g->v.value;
    double fg, u_ref;
    if (p[DIRECTION] == 3.0) {
        gr_msg(msg, "'direction' = 3 (oblique) is a '1-cos' gust direction: turbulence takes 1 (vertical) or 2 "
               "(lateral)");
        return 0;
    }
    if (p[SIGMA] < 0.0) {
        gr_msg(msg, "'sigma' must be >= 0 (0 = CS-25 U_sigma), got %.17g m/s", p[SIGMA]);
        return 0;
    }
    if (p[SIGMA] > 0.0) {
        g->sigma = p[SIGMA];
    } else {                     /* U_sigma = U_sigma_ref F_g */
        fg = p[FG];
        if ((fg <= 0.0 && !alleviation_factor(p, &fg, msg))
            || !reference_turbulence_intensity(p[ALTITUDE], &u_ref, msg))
            return 0;
        g->sigma = u_ref * fg;
    }
    if (!(p[TURBULENCE_SCALE] > 0.0)) {
        gr_msg(msg, "'turbulence_scale' must be > 0, got %.17g m", p[TURBULENCE_SCALE]);
        return 0;
    }
    if (!(p[COMPONENTS] >= 2.0 && p[COMPONENTS] <= GR_TURBULENCE_MAX)) {
        gr_msg(msg, "'components' must be in 2..%u, got %.17g", GR_TURBULENCE_MAX, p[COMPONENTS]);
        return 0;
    }
    if (!(p[OMEGA_MIN] > 0.0 && p[OMEGA_MIN] < p[OMEGA_MAX])) {
        gr_msg(msg, "'omega_min' = %.17g rad/s and 'omega_max' = %.17g rad/s must satisfy 0 < omega_min < omega_max",
               p[OMEGA_MIN], p[OMEGA_MAX]);
        return 0;
    }
    if (!(p[FADE] >= 0.0)) {
        gr_msg(msg, "'fade' must be >= 0, got %.17g s", p[FADE]);
        return 0;
    }
    gr_turbulence_components(&g->turbulence, (int32_t)p[SEED], g->sigma, p[AIRSPEED], p[OMEGA_MIN], p[OMEGA_MAX],
                             (uint32_t)p[COMPONENTS], p[TURBULENCE_SCALE]);
    return frozen_field(g, msg);
}

/* Check the parameters (in the order of the Python slave) and derive H and U_ds, or sigma and the
 * cosines of the turbulence; 0 with msg. */
static int prepare(Gust *g, GrMsg *msg)
{
    const double *p = g->v.value, *x = p + STATION;
    const uint32_t n = g->v.n_stations;
    const int discrete = p[SHAPE] == SHAPE_ONE_MINUS_COSINE;
    double fg, u_ref;
    uint32_t i;
    if (g->v.prepared)
        return 1;
    if (!discrete && p[SHAPE] != SHAPE_TURBULENCE) {
        gr_msg(msg, "'shape' must be 1 ('1-cos' gust) or 2 (von Karman turbulence), got %.17g", p[SHAPE]);
        return 0;
    }
    if (discrete && !gust_gradient(g, &g->h, msg))
        return 0;
    if (!(p[AIRSPEED] > 0.0)) {
        gr_msg(msg, "'airspeed' must be > 0, got %.17g m/s", p[AIRSPEED]);
        return 0;
    }
    if (p[DIRECTION] != 1.0 && p[DIRECTION] != 2.0 && p[DIRECTION] != 3.0) {
        gr_msg(msg, "'direction' must be 1 (vertical), 2 (lateral) or 3 (oblique, 45 deg), got %.17g", p[DIRECTION]);
        return 0;
    }
    if (p[FG] > 1.0) {
        gr_msg(msg, "'Fg' must be <= 1, got %.17g", p[FG]);
        return 0;
    }
    for (i = 1; i < n; i++)
        if (x[i] > x[0]) {
            gr_msg(msg, "'station.x[%lu]' = %.17g m lies ahead of station.x[1] = %.17g m (station 1 must be the most "
                   "forward)", (unsigned long)i + 1, x[i], x[0]);
            return 0;
        }
    for (i = 0; i < n; i++) {    /* t_i = t_start + (x_1 - x_i) / U_inf representable */
        const double t_i = p[T_START] + (x[0] - x[i]) / p[AIRSPEED];
        if (!(fabs(t_i) <= GR_T_MAX)) {
            gr_msg(msg, "'t_start' = %.17g s, 'station.x[%lu]' = %.17g m and 'airspeed' = %.17g m/s give the gust "
                   "arrival time %.17g s at station %lu: it must lie within +-1e6 s", p[T_START], (unsigned long)i + 1,
                   x[i], p[AIRSPEED], t_i, (unsigned long)i + 1);
            return 0;
        }
    }
    if (!discrete) {
        if (!prepare_turbulence(g, msg))
            return 0;
    } else if (p[AMPLITUDE] != 0.0) {
        g->u_ds = p[AMPLITUDE];
    } else {                     /* U_ds = U_ref F_g (H / 107 m)^(1/6), EAS -> TAS */
        fg = p[FG];
        if ((fg <= 0.0 && !alleviation_factor(p, &fg, msg)) || !reference_velocity(p[ALTITUDE], &u_ref, msg))
            return 0;
        g->u_ds = u_ref * fg * pow(g->h / H_MAX, 1.0 / 6.0) * sqrt(RHO_SEA_LEVEL / isa_density(p[ALTITUDE]));
    }
    g->v.prepared = 1;
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* outputs                                                                                     */
/* ------------------------------------------------------------------------------------------ */
/* The turbulence's outputs at time t (gust.U_ds = gust.H = 0, gust.sigma = sigma): station i at
 * tau_i = t - t_start - d_i, d_i = (x_1 - x_i) / U_inf. */
static void evaluate_turbulence(const Gust *g, double t, double *out)
{
    const double *p = g->v.value;
    const uint32_t n = g->v.n_stations;
    const int vertical = p[DIRECTION] == 1.0;
    double *w = out + 2, *w_dot = w + n, *v = w_dot + n, *v_dot = v + n;
    out[0] = out[1] = 0.0;
    out[2 + 4 * n] = g->sigma;
    if (vertical) {
        gr_turbulence_field(&g->turbulence, g->table, g->delay, n, t - p[T_START], p[FADE], w, w_dot);
        memset(v, 0, 2 * n * sizeof(double));
    } else {
        gr_turbulence_field(&g->turbulence, g->table, g->delay, n, t - p[T_START], p[FADE], v, v_dot);
        memset(w, 0, 2 * n * sizeof(double));
    }
}

/* The outputs at time t into out (gust.U_ds, gust.H, w, w_dot, v, v_dot, gust.sigma). */
static void evaluate(const Gust *g, double t, double *out)
{
    const double *p = g->v.value, *x = p + STATION;
    const double h = g->h, u_ds = g->u_ds, speed = p[AIRSPEED];
    const uint32_t n = g->v.n_stations;
    /* (w, v) per unit U of directions 1, 2, 3 */
    static const double W_OF[3] = {UP_GUST_SIGN, 0.0, UP_GUST_SIGN * SQRT_HALF}, V_OF[3] = {0.0, 1.0, SQRT_HALF};
    const double cw = W_OF[(int)p[DIRECTION] - 1], cv = V_OF[(int)p[DIRECTION] - 1];
    double *w = out + 2, *w_dot = w + n, *v = w_dot + n, *v_dot = v + n;
    uint32_t i;
    if (p[SHAPE] == SHAPE_TURBULENCE) {
        evaluate_turbulence(g, t, out);
        return;
    }
    out[0] = u_ds;
    out[1] = h;
    out[2 + 4 * n] = 0.0;
    for (i = 0; i < n; i++) {
        const double s = speed * (t - p[T_START]) - (x[0] - x[i]);
        double u = 0.0, du = 0.0;
        if (!(s < 0.0 || s > 2.0 * h)) {
            const double arg = GR_PI * s / h;
            u = 0.5 * u_ds * (1.0 - cos(arg));
            du = 0.5 * u_ds * (GR_PI / h) * sin(arg) * speed;
        }
        w[i] = 0.0 + cw * u;     /* 0.0 + keeps +0.0 outside the gust */
        w_dot[i] = 0.0 + cw * du;
        v[i] = 0.0 + cv * u;
        v_dot[i] = 0.0 + cv * du;
    }
}

/* The outputs at t into v.next, checked; 0 with msg. */
static int next_outputs(Gust *g, double t, GrMsg *msg)
{
    if (!prepare(g, msg))
        return 0;
    evaluate(g, t, g->v.next);
    return gr_values_finite_outputs(&g->v, g->v.next, msg);
}

static void commit(Gust *g, double t)
{
    memcpy(g->v.value + g->v.n_starts, g->v.next, (g->v.n_vars - g->v.n_starts) * sizeof(double));
    g->t_out = t;
    g->v.dirty = 0;
}

/* ------------------------------------------------------------------------------------------ */
/* the block                                                                                   */
/* ------------------------------------------------------------------------------------------ */
static void *create(const unsigned char *payload, size_t size, GrMsg *msg)
{
    Gust *g = (Gust *)gr_values_create(sizeof(Gust), &LAYOUT, payload, size, msg);
    if (g != NULL)
        g->h_start = g->v.value[H];
    return g;
}

/* The outputs evaluated at t first if one is asked for and they are not those of t. */
static GrStatus get(void *model, double t, const uint32_t vr[], size_t n, double value[], GrMsg *msg)
{
    Gust *g = (Gust *)model;
    if ((g->v.dirty || t != g->t_out) && gr_values_asks_output(&g->v, vr, n)) {
        if (!prepare(g, msg))
            return gr_values_read(&g->v, vr, n, value, 1, msg);
        evaluate(g, t, g->v.next);
        commit(g, t);
    }
    return gr_values_read(&g->v, vr, n, value, 0, msg);
}

static GrStatus start(void *model, double t, GrMsg *msg)
{
    Gust *g = (Gust *)model;
    if (!next_outputs(g, t, msg))
        return GR_ERROR;
    commit(g, t);
    return GR_OK;
}

static GrStatus step(void *model, double t, double h, GrMsg *msg)
{
    Gust *g = (Gust *)model;
    if (!next_outputs(g, t + h, msg))
        return GR_ERROR;
    commit(g, t + h);
    return GR_OK;
}

static void destroy(void *model)
{
    if (model != NULL)
        free(((Gust *)model)->table);
    gr_values_destroy(model);
}

const GrBlock gr_gust_generator_block = {GR_BLOCK_GUST_GENERATOR, "GustGenerator", create, destroy,
                                         gr_values_variables, gr_values_reset, gr_values_set, get, start, step,
                                         gr_values_state_size, gr_values_save, gr_values_load};
