/* What the blocks whose parameters and inputs are plain values share (GustGenerator,
 * FlightDynamics6DOF): the variable table, the payload of start values and the FMU state.
 *
 * Variables come in groups (GrGroup): a scalar, a vector name[1..k], the 6 x 6 matrix name[i,j]
 * (row by row), one per gust station name[1..n], or the variables of the monitoring stations
 * (gustrom_stations.h: each station's parameters and inputs, GR_LOAD_STATION_STARTS, or its outputs,
 * GR_LOAD_STATION_OUTPUTS). The parameters and inputs come first (value references 1..n_starts),
 * then the outputs; parameters are fixed, inputs and outputs continuous.
 *
 * Payload of the resource container (little-endian):
 *
 *   uint32 n_stations (0 for a block without stations), n_variables, n_starts, n_load_stations
 *   float64 starts[n_starts]   the start values of value references 1..n_starts (Integer and
 *                              Boolean variables as integral doubles)
 *   the station table of the n_load_stations monitoring stations (gustrom_stations.h)
 *
 * checked by gr_values_create: the size, the station table, n_variables and n_starts against the
 * block's layout for n_stations (so a resource whose station count is not the one of its
 * modelDescription.xml is refused instead of shifting value references), every start value finite,
 * an Integer integral within int32, a Boolean 0 or 1.
 *
 * FMU state (save/load): the value of every variable (index vr - 1), then the block's own doubles
 * (its states and flags); derived data of the parameters is recomputed after a load or reset.
 */
#ifndef GUSTROM_VALUES_H
#define GUSTROM_VALUES_H

#include "gustrom_block.h"
#include "gustrom_stations.h"

#define GR_STATIONS 0u        /* GrGroup.count: one variable per gust station */
#define GR_MATRIX6 0xffffu    /* GrGroup.count: name[i,j], i, j = 1..6, row by row (36 variables) */
#define GR_LOAD_STATION_STARTS 0xfffeu   /* GrGroup.count: each station's parameters and inputs (name unused) */
#define GR_LOAD_STATION_OUTPUTS 0xfffdu  /* GrGroup.count: each station's outputs, named name<station>.<c> */

typedef struct {
    const char *name;
    unsigned count;        /* 1: the scalar `name`; k: name[1..k]; GR_STATIONS; GR_MATRIX6; GR_LOAD_STATION_* */
    GrType type;
    GrCausality causality; /* GR_PARAMETER, GR_INPUT or GR_OUTPUT */
} GrGroup;

typedef struct {
    const GrGroup *groups;
    size_t n_groups;
    size_t n_own;          /* the block's own doubles at the end of the FMU state */
    uint32_t max_stations; /* 0: a block without stations */
    uint32_t max_load_stations; /* 0: a block without monitoring stations */
} GrLayout;

typedef struct {
    uint32_t n_vars, n_starts, n_stations, n_load_stations;
    GrStation *load_stations;
    GrVariable *vars;
    size_t n_state;
    double *value;         /* the FMU state: value[vr - 1], then the block's own doubles at own */
    double *own;
    double *initial;       /* the FMU state after create (reset) */
    double *next;          /* outputs of a step before they are committed (n_vars - n_starts) */
    int prepared;          /* derived data of the parameters up to date */
    int dirty;             /* outputs out of date */
} GrValues;

/* A zeroed model of model_size bytes whose first member is its GrValues, with the payload parsed and
 * checked, the variables named and set to their start values; NULL with the reason in msg. */
GR_INTERNAL void *gr_values_create(size_t model_size, const GrLayout *layout, const unsigned char *payload,
                                   size_t size, GrMsg *msg);

/* 1 if the outputs out[0 .. n_vars - n_starts) are finite, else 0 with msg naming the first other. */
GR_INTERNAL int gr_values_finite_outputs(const GrValues *v, const double *out, GrMsg *msg);

/* 1 if one of vr[0 .. n) is an output. */
GR_INTERNAL int gr_values_asks_output(const GrValues *v, const uint32_t vr[], size_t n);

/* The values of vr[0 .. n) (outputs up to date) into value; GR_ERROR with msg naming the first non-finite one. With
 * `failed` (the outputs cannot be computed) the outputs read as NaN and GR_ERROR returns (msg set by the caller). */
GR_INTERNAL GrStatus gr_values_read(const GrValues *v, const uint32_t vr[], size_t n, double value[], int failed,
                                    GrMsg *msg);

/* GrBlock functions of a model whose first member is its GrValues. */
GR_INTERNAL void gr_values_destroy(void *model);
GR_INTERNAL const GrVariable *gr_values_variables(const void *model, uint32_t *n);
GR_INTERNAL void gr_values_reset(void *model);
GR_INTERNAL void gr_values_set(void *model, const uint32_t vr[], size_t n, const double value[]);
GR_INTERNAL size_t gr_values_state_size(const void *model);
GR_INTERNAL void gr_values_save(const void *model, unsigned char *dst);
GR_INTERNAL void gr_values_load(void *model, const unsigned char *src);

#endif
