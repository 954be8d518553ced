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

void gr_turbulence_station(const GrTurbulence *c, double tau, double fade, double *w, double *w_dot)
{
    double u = 0.0, du = 0.0, r, dr = 0.0;
    uint32_t k;
    for (k = 0; k < c->n; k++) {
        const double arg = c->omega[k] * tau + c->phase[k];
        u += c->amplitude[k] * cos(arg);
        du -= c->amplitude[k] * c->omega[k] * sin(arg);
    }
    if (fade == 0.0) {
        r = tau >= 0.0 ? 1.0 : 0.0;
    } else if (tau >= fade) {
        r = 1.0;
    } else if (tau >= 0.0) {
        const double arg = GR_PI * tau / fade;
        r = 0.5 * (1.0 - cos(arg));
        dr = 0.5 * GR_PI / fade * sin(arg);
    } else {
        r = 0.0;
    }
    *w = r * u;
    *w_dot = r * du + dr * u;
}
