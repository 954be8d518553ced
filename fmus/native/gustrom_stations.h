/* Monitoring stations of the native FMUs (docs/design.md §2.5, §8.10): the station table of a resource
 * payload, the station variables' names, and the inertial loads of the outboard masses.
 *
 * Station table: n entries of GR_STATION_ENTRY bytes, each uint32 axes (0 body, 1 local) followed by
 * the name, NUL-padded to GR_STATION_NAME bytes (letters, digits and '_', not starting with a digit,
 * 1 .. GR_STATION_NAME - 4 characters: the aircraft definition's limit of 24).
 *
 * FlightDynamics6DOF's variables of one station (gustrom.core.block_variables.station_load_variables):
 * GR_STATION_PARAMETERS parameters <s>.mass, <s>.first_moment[1..3], <s>.inertia[i,j] (3 x 3),
 * <s>.point[1..3], <s>.axes[i,j] (3 x 3), <s>.added_mass[i,j] (6 x 6), then the GR_STATION_LOADS inputs
 * aero.<s>.<component>; the outputs <prefix><s>.<component> of either FMU.
 */
#ifndef GUSTROM_STATIONS_H
#define GUSTROM_STATIONS_H

#include "gustrom_block.h"

#define GR_STATION_ENTRY 32u
#define GR_STATION_NAME 28u
#define GR_STATION_LOADS 6
#define GR_STATION_PARAMETERS 61     /* 1 + 3 + 9 + 3 + 9 + 36 */
#define GR_STATION_STARTS (GR_STATION_PARAMETERS + GR_STATION_LOADS)
#define GR_MAX_LOAD_STATIONS 100u

typedef struct {
    char name[GR_STATION_NAME];
    unsigned axes;                   /* 0 body, 1 local */
} GrStation;

/* The n stations of the table at p into out; 0 with msg naming the entry if one is malformed. */
GR_INTERNAL int gr_stations_read(const unsigned char *p, uint32_t n, GrStation *out, GrMsg *msg);

/* Define the GR_STATION_STARTS parameters and inputs of station s from var on; returns the next. */
GR_INTERNAL GrVariable *gr_station_define_starts(GrVariable *var, const GrStation *s);

/* Define the GR_STATION_LOADS outputs <prefix><s>.<component> from var on; returns the next. */
GR_INTERNAL GrVariable *gr_station_define_outputs(GrVariable *var, const GrStation *s, const char *prefix);

/* The station's load increments out[6] in its axes (gustrom.core.station_inertia and the FMU's
 * apparent mass): aero - M_s nu_dot + the inertial loads of the outboard masses, from its parameters
 * par[GR_STATION_PARAMETERS], the aerodynamic inputs aero[6], nu_dot = d/dt(u, v, w, p, q, r), the CG
 * acceleration a_cg, the body rates omega and the gravity perturbation d_gravity (body axes). */
GR_INTERNAL void gr_station_loads(const double *par, const double *aero, const double *nu_dot, const double *a_cg,
                                  const double *omega, const double *d_gravity, double *out);

/* 0 with msg unless the parameters of station s are usable: mass >= 0, axes a rotation within tolerance. */
GR_INTERNAL int gr_station_check(const GrStation *s, const double *par, GrMsg *msg);

#endif
