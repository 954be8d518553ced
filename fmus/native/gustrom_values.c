/* The variable table, start-value payload and FMU state of the value blocks (gustrom_values.h). */
#include "gustrom_values.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PAYLOAD_HEADER 16u
#define INT32_MIN_VALUE (-2147483648.0)
#define INT32_MAX_VALUE 2147483647.0

/* Variables of group g for n gust stations and n_load monitoring stations. */
static uint32_t group_size(const GrGroup *g, uint32_t n_stations, uint32_t n_load)
{
    switch (g->count) {
    case GR_STATIONS: return n_stations;
    case GR_MATRIX6: return 36;
    case GR_LOAD_STATION_STARTS: return GR_STATION_STARTS * n_load;
    case GR_LOAD_STATION_OUTPUTS: return GR_STATION_LOADS * n_load;
    default: return g->count;
    }
}

/* n_vars and n_starts of a layout for n gust stations and n_load monitoring stations. */
static void count(const GrLayout *layout, uint32_t n_stations, uint32_t n_load, uint32_t *n_vars, uint32_t *n_starts)
{
    size_t k;
    *n_vars = *n_starts = 0;
    for (k = 0; k < layout->n_groups; k++) {
        const uint32_t n = group_size(&layout->groups[k], n_stations, n_load);
        *n_vars += n;
        if (layout->groups[k].causality != GR_OUTPUT)
            *n_starts += n;
    }
}

static void name_variables(GrValues *v, const GrLayout *layout)
{
    GrVariable *var = v->vars;
    size_t k;
    for (k = 0; k < layout->n_groups; k++) {
        const GrGroup *g = &layout->groups[k];
        const GrVariability variability = g->causality == GR_PARAMETER ? GR_FIXED : GR_CONTINUOUS;
        const uint32_t n = group_size(g, v->n_stations, v->n_load_stations);
        uint32_t i;
        if (g->count == GR_LOAD_STATION_STARTS || g->count == GR_LOAD_STATION_OUTPUTS) {
            for (i = 0; i < v->n_load_stations; i++)
                var = g->count == GR_LOAD_STATION_STARTS ? gr_station_define_starts(var, &v->load_stations[i])
                                                          : gr_station_define_outputs(var, &v->load_stations[i], g->name);
            continue;
        }
        for (i = 0; i < n; i++) {
            if (g->count == 1)
                var = gr_define(var, g->type, g->causality, variability, "%s", g->name);
            else if (g->count == GR_MATRIX6)
                var = gr_define(var, g->type, g->causality, variability, "%s[%u,%u]", g->name, (unsigned)(i / 6 + 1),
                                (unsigned)(i % 6 + 1));
            else
                var = gr_define(var, g->type, g->causality, variability, "%s[%u]", g->name, (unsigned)(i + 1));
        }
    }
}

/* The payload's header against the layout; 0 with msg. */
static int check_header(GrValues *v, const GrLayout *layout, const unsigned char *payload, size_t size, GrMsg *msg)
{
    uint32_t n_vars, n_starts;
    if (size < PAYLOAD_HEADER) {
        gr_msg(msg, "payload of %lu bytes is shorter than its header", (unsigned long)size);
        return 0;
    }
    v->n_stations = gr_le_u32(payload);
    if (layout->max_stations == 0 && v->n_stations != 0) {
        gr_msg(msg, "%lu gust stations: the block has none", (unsigned long)v->n_stations);
        return 0;
    }
    if (layout->max_stations > 0 && (v->n_stations < 1 || v->n_stations > layout->max_stations)) {
        gr_msg(msg, "%lu gust stations: expected 1..%lu", (unsigned long)v->n_stations,
               (unsigned long)layout->max_stations);
        return 0;
    }
    v->n_load_stations = gr_le_u32(payload + 12);
    if (v->n_load_stations > layout->max_load_stations) {
        gr_msg(msg, "%lu monitoring stations: the block takes at most %lu", (unsigned long)v->n_load_stations,
               (unsigned long)layout->max_load_stations);
        return 0;
    }
    count(layout, v->n_stations, v->n_load_stations, &n_vars, &n_starts);
    if (gr_le_u32(payload + 4) != n_vars || gr_le_u32(payload + 8) != n_starts) {
        gr_msg(msg, "%lu variables with %lu start values: with %lu gust stations the block has %lu variables, %lu "
               "of them with start values (a resource of another station count than modelDescription.xml)",
               (unsigned long)gr_le_u32(payload + 4), (unsigned long)gr_le_u32(payload + 8),
               (unsigned long)v->n_stations, (unsigned long)n_vars, (unsigned long)n_starts);
        return 0;
    }
    if (size != PAYLOAD_HEADER + 8 * (size_t)n_starts + GR_STATION_ENTRY * (size_t)v->n_load_stations) {
        gr_msg(msg, "payload of %lu bytes, %lu start values and %lu monitoring stations need %lu", (unsigned long)size,
               (unsigned long)n_starts, (unsigned long)v->n_load_stations,
               (unsigned long)(PAYLOAD_HEADER + 8 * (size_t)n_starts + GR_STATION_ENTRY * (size_t)v->n_load_stations));
        return 0;
    }
    v->n_vars = n_vars;
    v->n_starts = n_starts;
    return 1;
}

/* The start values into v->value; 0 with msg naming a value of the wrong kind. */
static int read_starts(GrValues *v, const unsigned char *p, GrMsg *msg)
{
    uint32_t k;
    for (k = 0; k < v->n_starts; k++, p += 8) {
        const GrVariable *var = &v->vars[k];
        const double x = gr_le_f64(p);
        const char *problem = !isfinite(x) ? "is not finite"
            : var->type == GR_INTEGER && !(x == floor(x) && x >= INT32_MIN_VALUE && x <= INT32_MAX_VALUE)
                ? "is not an Int32"
            : var->type == GR_BOOLEAN && x != 0.0 && x != 1.0 ? "is not a Boolean (0 or 1)" : NULL;
        if (problem != NULL) {
            gr_msg(msg, "the start value %.17g of '%s' %s", x, var->name, problem);
            return 0;
        }
        v->value[k] = x;
    }
    return 1;
}

void *gr_values_create(size_t model_size, const GrLayout *layout, const unsigned char *payload, size_t size,
                       GrMsg *msg)
{
    GrValues *v = (GrValues *)calloc(1, model_size);
    if (v == NULL) {
        gr_msg(msg, "out of memory");
        return NULL;
    }
    if (!check_header(v, layout, payload, size, msg)) {
        free(v);
        return NULL;
    }
    v->n_state = v->n_vars + layout->n_own;
    v->vars = (GrVariable *)calloc(v->n_vars, sizeof(GrVariable));
    v->value = (double *)calloc(2 * v->n_state + (v->n_vars - v->n_starts), sizeof(double));
    v->load_stations = (GrStation *)calloc(v->n_load_stations + 1, sizeof(GrStation));
    if (v->vars == NULL || v->value == NULL || v->load_stations == NULL) {
        gr_values_destroy(v);
        gr_msg(msg, "out of memory");
        return NULL;
    }
    if (!gr_stations_read(payload + PAYLOAD_HEADER + 8 * (size_t)v->n_starts, v->n_load_stations, v->load_stations,
                          msg)) {
        gr_values_destroy(v);
        return NULL;
    }
    v->own = v->value + v->n_vars;
    v->initial = v->value + v->n_state;
    v->next = v->initial + v->n_state;
    name_variables(v, layout);
    if (!read_starts(v, payload + PAYLOAD_HEADER, msg)) {
        gr_values_destroy(v);
        return NULL;
    }
    memcpy(v->initial, v->value, v->n_state * sizeof(double));
    v->dirty = 1;
    return v;
}

void gr_values_destroy(void *model)
{
    GrValues *v = (GrValues *)model;
    if (v == NULL)
        return;
    free(v->vars);
    free(v->value);
    free(v->load_stations);
    free(v);
}

int gr_values_finite_outputs(const GrValues *v, const double *out, GrMsg *msg)
{
    uint32_t k;
    for (k = 0; k < v->n_vars - v->n_starts; k++)
        if (!isfinite(out[k])) {
            gr_msg(msg, "output '%s' is not finite (%.17g)", v->vars[v->n_starts + k].name, out[k]);
            return 0;
        }
    return 1;
}

int gr_values_asks_output(const GrValues *v, const uint32_t vr[], size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] > v->n_starts)
            return 1;
    return 0;
}

GrStatus gr_values_read(const GrValues *v, const uint32_t vr[], size_t n, double value[], int failed, GrMsg *msg)
{
    unsigned bad = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        value[i] = failed && vr[i] > v->n_starts ? NAN : v->value[vr[i] - 1];
        bad |= (unsigned)!(fabs(value[i]) <= DBL_MAX);
    }
    if (failed)
        return GR_ERROR;
    for (i = 0; bad && i < n; i++)
        if (!isfinite(value[i])) {
            gr_msg(msg, "output '%s' is not finite (%.17g): the inputs or the state are too large",
                   v->vars[vr[i] - 1].name, value[i]);
            return GR_ERROR;
        }
    return GR_OK;
}

const GrVariable *gr_values_variables(const void *model, uint32_t *n)
{
    const GrValues *v = (const GrValues *)model;
    *n = v->n_vars;
    return v->vars;
}

void gr_values_reset(void *model)
{
    GrValues *v = (GrValues *)model;
    memcpy(v->value, v->initial, v->n_state * sizeof(double));
    v->prepared = 0;
    v->dirty = 1;
}

void gr_values_set(void *model, const uint32_t vr[], size_t n, const double value[])
{
    GrValues *v = (GrValues *)model;
    size_t i;
    for (i = 0; i < n; i++) {
        v->value[vr[i] - 1] = value[i];
        if (v->vars[vr[i] - 1].causality == GR_PARAMETER)
            v->prepared = 0;
    }
    v->dirty = 1;
}

size_t gr_values_state_size(const void *model) { return ((const GrValues *)model)->n_state * sizeof(double); }

void gr_values_save(const void *model, unsigned char *dst)
{
    const GrValues *v = (const GrValues *)model;
    memcpy(dst, v->value, v->n_state * sizeof(double));
}

void gr_values_load(void *model, const unsigned char *src)
{
    GrValues *v = (GrValues *)model;
    memcpy(v->value, src, v->n_state * sizeof(double));
    v->prepared = 0;
    v->dirty = 1;
}
