/* The von Karman random gust (gustrom_turbulence.h; gustrom/core/turbulence_signal.py). */
#include "gustrom_turbulence.h"

#include <math.h>

#define GR_PI 3.14159265358979323846
#define VON_KARMAN_A 1.3389852790652796  /* 5 Gamma(1/3) / (6 sqrt(pi) Gamma(11/6)): the integral is sigma^2 */

double gr_von_karman_psd(double omega, double speed, double sigma, double scale)
{
    const double x = VON_KARMAN_A * scale * omega / speed, z = x * x;
    return sigma * sigma * scale / (GR_PI * speed) * (1.0 + 8.0 / 3.0 * z) / pow(1.0 + z, 11.0 / 6.0);
}

/* splitmix64 (Steele, Lea & Flood 2014): the next double (z >> 11) 2^-53 in [0, 1). */
static double next_double(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

/* Edge j (0..n) of the bins: 0, omega_min, then log-spaced to omega_max. */
static double bin_edge(uint32_t j, uint32_t n, double omega_min, double omega_max)
{
    if (j == 0)
        return 0.0;
    if (j == n)
        return omega_max;
    return omega_min * pow(omega_max / omega_min, (double)(j - 1) / (double)(n - 1));
}

void gr_turbulence_components(GrTurbulence *c, int32_t seed, double sigma, double speed, double omega_min,
                              double omega_max, uint32_t n, double scale)
{
    uint64_t state = (uint64_t)(uint32_t)seed;
    double lo = 0.0;
    uint32_t k;
    c->n = n;
    for (k = 0; k < n; k++) {
        const double hi = bin_edge(k + 1, n, omega_min, omega_max);
        const double u_omega = next_double(&state), u_phase = next_double(&state);
        c->omega[k] = lo + u_omega * (hi - lo);
        c->phase[k] = 2.0 * GR_PI * u_phase;
        c->amplitude[k] = sqrt(2.0 * gr_von_karman_psd(c->omega[k], speed, sigma, scale) * (hi - lo));
        lo = hi;
    }
}

/* r and dr/dtau of the raised-cosine fade-in over `fade` seconds (a step for fade = 0). */
static void fade_in(double tau, double fade, double *r, double *dr)
{
    *dr = 0.0;
    if (fade == 0.0) {
        *r = tau >= 0.0 ? 1.0 : 0.0;
    } else if (tau >= fade) {
        *r = 1.0;
    } else if (tau >= 0.0) {
        const double arg = GR_PI * tau / fade;
        *r = 0.5 * (1.0 - cos(arg));
        *dr = 0.5 * GR_PI / fade * sin(arg);
    } else {
        *r = 0.0;
    }
}

size_t gr_turbulence_table_size(const GrTurbulence *c, uint32_t n_delay)
{
    return 2u * (size_t)c->n * ((size_t)n_delay + 1u);
}

void gr_turbulence_delays(const GrTurbulence *c, const double *delay, uint32_t n_delay, double *table)
{
    uint32_t i, k;
    for (i = 0; i < n_delay; i++) {
        double *cos_d = table + 2u * (size_t)c->n * i, *sin_d = cos_d + c->n;
        for (k = 0; k < c->n; k++) {
            const double arg = c->omega[k] * delay[i];
            cos_d[k] = cos(arg);
            sin_d[k] = sin(arg);
        }
    }
}

void gr_turbulence_field(const GrTurbulence *c, double *table, const double *delay, uint32_t n_delay, double tau,
                         double fade, double *w, double *w_dot)
{
    double *ct = table + 2u * (size_t)c->n * n_delay, *st = ct + c->n;
    uint32_t i, k;
    for (k = 0; k < c->n; k++) {
        const double theta = c->omega[k] * tau + c->phase[k];
        ct[k] = cos(theta);
        st[k] = sin(theta);
    }
    for (i = 0; i < n_delay; i++) {
        const double *cos_d = table + 2u * (size_t)c->n * i, *sin_d = cos_d + c->n;
        double u = 0.0, du = 0.0, r, dr;
        for (k = 0; k < c->n; k++) {
            u += c->amplitude[k] * (cos_d[k] * ct[k] + sin_d[k] * st[k]);
            du -= c->amplitude[k] * c->omega[k] * (st[k] * cos_d[k] - ct[k] * sin_d[k]);
        }
        fade_in(tau - delay[i], fade, &r, &dr);
        w[i] = r * u;
        w_dot[i] = r * du + dr * u;
    }
}
