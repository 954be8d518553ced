/* A von Karman random gust in the time domain: the seeded spectral representation of
 * gustrom/core/turbulence_signal.py (docs/design.md §8.3a), operation for operation.
 *
 *   u(tau) = sum_k a_k cos(omega_k tau + phi_k),   a_k = sqrt(2 Phi(omega_k) d_omega_k)
 *
 * bins e_0 = 0, e_1 = omega_min, log-spaced to e_n = omega_max; omega_k uniform in its bin and
 * phi_k uniform in [0, 2 pi), from splitmix64 seeded with the Int32 seed as a uint32. The station
 * signal is r(tau_i) u(tau_i) with the raised-cosine fade-in r over `fade` seconds, tau_i = tau - d_i. */
#ifndef GUSTROM_TURBULENCE_H
#define GUSTROM_TURBULENCE_H

#include "gustrom_block.h"

#define GR_TURBULENCE_MAX 4096u  /* the largest number of cosines */

typedef struct {
    uint32_t n;
    double omega[GR_TURBULENCE_MAX];      /* rad/s */
    double amplitude[GR_TURBULENCE_MAX];  /* m/s */
    double phase[GR_TURBULENCE_MAX];      /* rad */
} GrTurbulence;

/* One-sided von Karman PSD Phi(omega), (m/s)^2/(rad/s), of RMS sigma and scale L at airspeed U. */
GR_INTERNAL double gr_von_karman_psd(double omega, double speed, double sigma, double scale);

/* The n (2..GR_TURBULENCE_MAX) cosines of realisation `seed`; requires 0 < omega_min < omega_max. */
GR_INTERNAL void gr_turbulence_components(GrTurbulence *c, int32_t seed, double sigma, double speed,
                                          double omega_min, double omega_max, uint32_t n, double scale);

/* Doubles of the table of gr_turbulence_delays for n_delay stations. */
GR_INTERNAL size_t gr_turbulence_table_size(const GrTurbulence *c, uint32_t n_delay);

/* The table of the frozen field at n_delay stations that see station 1's signal delay[i] seconds later:
 * per station cos(omega_k d_i), sin(omega_k d_i) (N each), then room for cos, sin of the phases. */
GR_INTERNAL void gr_turbulence_delays(const GrTurbulence *c, const double *delay, uint32_t n_delay, double *table);

/* w[i] = r u, w_dot[i] = r u_dot + r' u at station i, tau seconds after the front reached station 1
 * (tau_i = tau - d_i), with one cos and sin per component and the table's angle-difference factors. */
GR_INTERNAL void gr_turbulence_field(const GrTurbulence *c, double *table, const double *delay, uint32_t n_delay,
                                     double tau, double fade, double *w, double *w_dot);

#endif
