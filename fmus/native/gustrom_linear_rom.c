/* The linear-ROM core of CoupledGustROM and GustROM: a LinearModel stepped by the rate hold
 * (gustrom.core.linear_model.RateHold, docs/design.md §6.4 and §8.7) in its modal form
 * (gustrom.builder.export.modal_form, docs/design.md §8.11).
 *
 *   x' = A x + B u + B' u',   y = C x + D u + D' u'      (the model)
 *   xi = x - B' u = T z:   z' = Lambda z + Q (R u),   y = C_z z + D_xi u + D' u'
 *
 * with Lambda real block diagonal (blocks of sizes k_1 ... k_nb), T^-1 (B + A B') = Q R of rank q,
 * C_z = C T and D_xi = D + C B'. doStep(t, h) extrapolates u with its rate input over the step,
 * u(t + s) = u + s u', and steps z exactly for that input, block by block:
 *
 *   z_b(t + h) = Phi_b z_b + G0_b u + G1_b (h u'),   G0_b = Psi0_b W_b,  G1_b = Psi1_b W_b,  W = Q R,
 *   [Phi_b Psi0_b Psi1_b] = first k_b rows of exp([[Lambda_b h, I h, 0], [0, 0, I], [0, 0, 0]])
 *
 * (Van Loan 1978; exp by gr_expm_van_loan), kept for the last GR_HOLDS distinct h with h G1 in place of G1 (an h
 * within the round-off of a master's time difference of a kept one uses that one, same_step). The low rank q
 * of the payload makes the discretisation cheap (W formed once); the step multiplies the full r x 2 m map
 * [G0 h G1] with (u, u'), skipping the columns of the exact zeros of (u, u') (gr_panel_matvec: the same numbers,
 * zeros perhaps of the other sign): a vertical gust leaves every gust.v[i] at 0, a discrete gust is at no
 * station for most of a run, and a step then costs far less than the 2 q (m + r) of (R u, R u') first
 * (docs/design.md §8.11). Per panel of GR_PANEL states (gustrom_linalg.h) the step holds the Phi_b of its
 * blocks (dense columns, or diagonals of a band of small blocks) and the 2 m columns of [G0 h G1]. The
 * outputs are kept in two parts, C_z z (recomputed when z changes) and D_xi u + D' u' (when an input
 * changes), so each is computed once per step, skipping exact zeros alike. The initial state is
 * z0 = initial_map_z chi0 - S u0 with
 * chi0 = initial.x ... initial.psi (CoupledGustROM; initial_map_z = T^-1 initial_map) or 0 (GustROM),
 * S = T^-1 B'.
 *
 * Payload of the resource container (little-endian):
 *   uint32 r, m, p, n_stations, directions (bits: 1 vertical gust.w, 2 lateral gust.v; 3 both, gust.w first),
 *   nb, q, n_load_stations,
 *   uint32 k_1 ... k_nb (and a 0 if nb is odd),
 *   float64 the blocks of Lambda (k_b x k_b each), Q (r x q), R (q x m), C_z (p x r), D_xi (p x m),
 *   D' (p x m), S (r x m), row-major, station_x (n_stations), then initial_map_z (r x 6,
 *   CoupledGustROM) or added_mass (6 x 6, GustROM), then the station table of the n_load_stations
 *   monitoring stations (gustrom_stations.h)
 * with m = d n_stations (CoupledGustROM) or 6 + d n_stations (GustROM), d the number of directions (1 or 2),
 * p = 27 or 14 plus six per monitoring station: the station loads <station>.<component> (CoupledGustROM) or
 * aero.<station>.<component> (GustROM).
 *
 * Value references: station.x[1..n] from 1, then initial.x ... initial.psi (parameters) or
 * added_mass[i,j] (calculated parameters, row by row), then the inputs u (motion, then all gust.w[i], then all
 * gust.v[i]) and their rates u' in the same order,
 * then the outputs, in the order of gustrom.core.signals.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gustrom_block.h"
#include "gustrom_linalg.h"
#include "gustrom_stations.h"

#define GR_HOLDS 16
#define MAX_ORDER 1000u
#define MAX_STATIONS 250u
#define MAX_AUGMENTED 1600u
#define PAYLOAD_HEADER 32u
#define MAX_BLOCK (MAX_AUGMENTED / 3u)
#define BAND_BLOCK 4u                    /* a step panel whose blocks are all this small is a band panel */

static const char COUPLED_OUTPUTS[27][GR_NAME_MAX] = {
    "motion.x", "motion.y", "motion.z", "motion.phi", "motion.theta", "motion.psi",
    "motion.x_dot", "motion.y_dot", "motion.z_dot", "motion.phi_dot", "motion.theta_dot", "motion.psi_dot",
    "loads.F[1]", "loads.F[2]", "loads.F[3]", "loads.M[1]", "loads.M[2]", "loads.M[3]",
    "CL", "Cm", "load_factor", "gaf[1]", "gaf[2]", "gaf[3]", "gaf[4]", "gaf[5]", "gaf[6]"};
static const char AERO_OUTPUTS[14][GR_NAME_MAX] = {
    "aero.F[1]", "aero.F[2]", "aero.F[3]", "aero.M[1]", "aero.M[2]", "aero.M[3]",
    "CL", "Cm", "gaf[1]", "gaf[2]", "gaf[3]", "gaf[4]", "gaf[5]", "gaf[6]"};
static const char INITIAL_PARAMETERS[6][GR_NAME_MAX] = {
    "initial.x", "initial.y", "initial.z", "initial.phi", "initial.theta", "initial.psi"};
static const char MOTION_INPUTS[6][GR_NAME_MAX] = {
    "motion.dV[1]", "motion.dV[2]", "motion.dV[3]", "motion.omega[1]", "motion.omega[2]", "motion.omega[3]"};
static const char MOTION_RATES[6][GR_NAME_MAX] = {
    "motion.dV_dot[1]", "motion.dV_dot[2]", "motion.dV_dot[3]",
    "motion.omega_dot[1]", "motion.omega_dot[2]", "motion.omega_dot[3]"};

/* What distinguishes the two blocks. */
typedef struct {
    const char *name;
    size_t n_motion;                     /* motion inputs before the gust inputs */
    size_t p;                            /* outputs */
    const char (*outputs)[GR_NAME_MAX];
    size_t n_extra;                      /* parameters after station.x */
    GrCausality extra_causality;         /* initial.* parameters / added_mass calculated */
    const char *station_prefix;          /* of the monitoring-station outputs <prefix><station>.<component> */
} Variant;

static const Variant COUPLED = {"CoupledGustROM", 0, 27, COUPLED_OUTPUTS, 6, GR_PARAMETER, ""};
static const Variant AERO = {"GustROM", 6, 14, AERO_OUTPUTS, 36, GR_CALCULATED_PARAMETER, "aero."};

#define STALE_Z 1u                       /* y_z = C_z z is out of date */
#define STALE_U 2u                       /* y_u = D_xi u + D' u' is out of date */

typedef struct {
    double h;                            /* 0: unused */
    double *panels;                      /* the step panels (StatePanel) */
} Hold;

/* Panel b of the step: states b GR_PANEL ..., the Phi_b columns c0 .. c0 + cols - 1 of their blocks (band 0)
 * or, when no block is larger than band <= BAND_BLOCK, the 2 band - 1 diagonals of blockdiag(Phi_b) at its
 * rows (gr_band_add), then the 2 m columns of [G0 h G1]; at offset in a hold's panels. */
typedef struct {
    size_t c0, cols, band, offset;
} StatePanel;

typedef struct {
    const Variant *variant;
    size_t r, m, p, ns, nb, q, n_lam;     /* n_lam: sum of k_b^2 */
    uint32_t vr_extra, vr_input, vr_output, n_vars;
    uint32_t *block;                     /* k_1 ... k_nb */
    double *lam, *Q, *R, *C, *D_xi, *D_rate, *S, *station, *extra;  /* extra: initial_map_z or added_mass */
    double *W;                           /* W = Q R (r x m) */
    double *C_p, *D_p;                   /* C_z and [D_xi D'] in panels; one allocation at C_p */
    StatePanel *sp;
    size_t n_sp, hold_size;              /* step panels, doubles per hold */
    GrPanelAdd *add;                     /* gr_panel_kernel() */
    GrVariable *vars;
    GrStation *load_stations;            /* the monitoring stations whose loads follow the variant's outputs */
    size_t nl;
    Hold holds[GR_HOLDS];
    size_t next_hold;                    /* replaced next when all are used */
    /* the FMU state: started flag, inputs u and rates u', chi0 (CoupledGustROM), z */
    double *state, *v, *chi0, *z;
    size_t n_state;
    double *y, *y_z, *y_u, *work;        /* outputs y = y_z + y_u; scratch of r + 2 p */
    double *z_band;                      /* z between BAND_BLOCK - 1 zeros before and after the panel rows */
    size_t *nz, *nz_v;                   /* positions of nonzero entries (gr_nonzero), max(2 m, r) each: */
    size_t n_v;                          /* nz_v, n_v: those of (u, u') when nz_v_known */
    int nz_v_known;
    unsigned stale;                      /* STALE_Z | STALE_U */
} Rom;

/* ------------------------------------------------------------------------------------------ */
/* create / destroy                                                                            */
/* ------------------------------------------------------------------------------------------ */
static void destroy(void *model)
{
    Rom *rom = (Rom *)model;
    size_t k;
    if (rom == NULL)
        return;
    for (k = 0; k < GR_HOLDS; k++)
        free(rom->holds[k].panels);
    free(rom->block);
    free(rom->lam);
    free(rom->W);
    free(rom->C_p);
    free(rom->sp);
    free(rom->vars);
    free(rom->load_stations);
    free(rom->state);
    free(rom->y);
    free(rom->nz);
    free(rom);
}

/* The gust base names of the directions (bits of the payload's direction field) and their number. */
static const char *const GUST_BASES[2] = {"gust.w", "gust.v"};
static size_t direction_count(size_t directions) { return (directions & 1u) + ((directions >> 1) & 1u); }

static void name_variables(Rom *rom, size_t directions)
{
    const Variant *w = rom->variant;
    GrVariable *var = rom->vars;
    size_t i, j, d;
    for (i = 0; i < rom->ns; i++)
        var = gr_define(var, GR_REAL, GR_CALCULATED_PARAMETER, GR_FIXED, "station.x[%d]", (int)i + 1);
    for (i = 0; i < w->n_extra; i++) {
        if (w == &COUPLED)
            var = gr_define(var, GR_REAL, w->extra_causality, GR_FIXED, "%s", INITIAL_PARAMETERS[i]);
        else
            var = gr_define(var, GR_REAL, w->extra_causality, GR_FIXED, "added_mass[%d,%d]", (int)(i / 6) + 1,
                            (int)(i % 6) + 1);
    }
    for (j = 0; j < 2; j++) {             /* u, then u' */
        for (i = 0; i < w->n_motion; i++)
            var = gr_define(var, GR_REAL, GR_INPUT, GR_CONTINUOUS, "%s", j ? MOTION_RATES[i] : MOTION_INPUTS[i]);
        for (d = 0; d < 2; d++)
            for (i = 0; (directions >> d & 1u) && i < rom->ns; i++)
                var = gr_define(var, GR_REAL, GR_INPUT, GR_CONTINUOUS, j ? "%s_dot[%d]" : "%s[%d]", GUST_BASES[d],
                                (int)i + 1);
    }
    for (i = 0; i < w->p; i++)
        var = gr_define(var, GR_REAL, GR_OUTPUT, GR_CONTINUOUS, "%s", w->outputs[i]);
    for (i = 0; i < rom->nl; i++)
        var = gr_station_define_outputs(var, &rom->load_stations[i], w->station_prefix);
}

static size_t header_bytes(size_t nb) { return PAYLOAD_HEADER + 4 * (nb + nb % 2); }

static size_t float_count(const Variant *w, size_t r, size_t m, size_t p, size_t ns, size_t q, size_t n_lam)
{
    return n_lam + r * q + q * m + p * r + 2 * p * m + r * m + ns + (w == &COUPLED ? 6 * r : 36);
}

static int check_header(const Variant *w, const unsigned char *payload, size_t size, GrMsg *msg)
{
    const size_t r = gr_le_u32(payload), m = gr_le_u32(payload + 4), p = gr_le_u32(payload + 8);
    const size_t ns = gr_le_u32(payload + 12), direction = gr_le_u32(payload + 16);
    const size_t nb = gr_le_u32(payload + 20), q = gr_le_u32(payload + 24), nl = gr_le_u32(payload + 28);
    if (r < 1 || r > MAX_ORDER || ns < 1 || ns > MAX_STATIONS) {
        gr_msg(msg, "order %lu and %lu gust stations: expected 1..%u states and 1..%u stations", (unsigned long)r,
               (unsigned long)ns, MAX_ORDER, MAX_STATIONS);
        return 0;
    }
    if (nl > GR_MAX_LOAD_STATIONS) {
        gr_msg(msg, "%lu monitoring stations: at most %u", (unsigned long)nl, GR_MAX_LOAD_STATIONS);
        return 0;
    }
    if (direction < 1 || direction > 3) {
        gr_msg(msg, "directions %lu: expected 1 (vertical), 2 (lateral) or 3 (both)", (unsigned long)direction);
        return 0;
    }
    if (m != w->n_motion + direction_count(direction) * ns || p != w->p + GR_STATION_LOADS * nl) {
        gr_msg(msg, "%lu inputs, %lu outputs: a %s taking directions %lu with %lu gust stations and %lu monitoring "
               "stations has %lu inputs, %lu outputs", (unsigned long)m, (unsigned long)p, w->name,
               (unsigned long)direction, (unsigned long)ns, (unsigned long)nl,
               (unsigned long)(w->n_motion + direction_count(direction) * ns),
               (unsigned long)(w->p + GR_STATION_LOADS * nl));
        return 0;
    }
    if (nb < 1 || nb > r || q < 1 || q > m) {
        gr_msg(msg, "%lu diagonal blocks and input rank %lu: expected 1..%lu blocks and a rank of 1..%lu",
               (unsigned long)nb, (unsigned long)q, (unsigned long)r, (unsigned long)m);
        return 0;
    }
    if (size < header_bytes(nb)) {
        gr_msg(msg, "payload of %lu bytes is shorter than its %lu block sizes", (unsigned long)size, (unsigned long)nb);
        return 0;
    }
    return 1;
}

/* The block sizes: each 1..MAX_BLOCK, summing to r; their sum of squares into n_lam. */
static int check_blocks(const unsigned char *payload, size_t r, size_t nb, size_t *n_lam, GrMsg *msg)
{
    size_t b, total = 0;
    *n_lam = 0;
    for (b = 0; b < nb; b++) {
        const size_t k = gr_le_u32(payload + PAYLOAD_HEADER + 4 * b);
        if (k < 1 || k > MAX_BLOCK) {
            gr_msg(msg, "diagonal block %lu has size %lu: expected 1..%u", (unsigned long)b + 1, (unsigned long)k,
                   MAX_BLOCK);
            return 0;
        }
        total += k;
        *n_lam += k * k;
    }
    if (total != r || (nb % 2 && gr_le_u32(payload + PAYLOAD_HEADER + 4 * nb) != 0)) {
        gr_msg(msg, total != r ? "the diagonal blocks add up to %lu states, the model has %lu"
                               : "the padding after the block sizes is not 0 (%lu blocks, %lu states)",
               (unsigned long)total, (unsigned long)r);
        return 0;
    }
    return 1;
}

static int read_matrices(Rom *rom, const unsigned char *q, GrMsg *msg)
{
    const Variant *w = rom->variant;
    const size_t r = rom->r, m = rom->m, p = rom->p, rank = rom->q;
    return gr_read_f64s(&q, rom->n_lam, 1, rom->lam, "Lambda", msg) && gr_read_f64s(&q, r, rank, rom->Q, "Q", msg) &&
           gr_read_f64s(&q, rank, m, rom->R, "R", msg) && gr_read_f64s(&q, p, r, rom->C, "C_z", msg) &&
           gr_read_f64s(&q, p, m, rom->D_xi, "D_xi", msg) && gr_read_f64s(&q, p, m, rom->D_rate, "D_rate", msg) &&
           gr_read_f64s(&q, r, m, rom->S, "S", msg) && gr_read_f64s(&q, rom->ns, 1, rom->station, "station_x", msg) &&
           gr_read_f64s(&q, w == &COUPLED ? r : 6, 6, rom->extra, w == &COUPLED ? "initial_map" : "added_mass", msg);
}

/* The layout of the step panels: each covers the blocks of its states, as a band if they are small. */
static void state_panels(Rom *rom)
{
    size_t b, blk = 0, o = 0, offset = 0;
    for (b = 0; b < rom->n_sp; b++) {
        StatePanel *sp = &rom->sp[b];
        const size_t first = b * GR_PANEL, last = (first + GR_PANEL < rom->r ? first + GR_PANEL : rom->r) - 1;
        size_t end, k, kmax = 0;
        while (o + rom->block[blk] <= first)          /* the block of the first state */
            o += rom->block[blk++];
        for (end = o, k = blk;; k++) {                /* ... to that of the last */
            kmax = rom->block[k] > kmax ? rom->block[k] : kmax;
            if (end + rom->block[k] > last)
                break;
            end += rom->block[k];
        }
        sp->c0 = o;
        sp->cols = end + rom->block[k] - o;
        sp->band = kmax <= BAND_BLOCK ? kmax : 0;
        sp->offset = offset;
        offset += GR_PANEL * ((sp->band ? 2 * sp->band - 1 : sp->cols) + 2 * rom->m);
    }
    rom->hold_size = offset;
}

/* W = Q R, row by row, each entry summed in the order of the rank index */
static void input_map(Rom *rom)
{
    size_t i, j, l;
    for (i = 0; i < rom->r; i++)
        for (j = 0; j < rom->m; j++) {
            double s = 0.0;
            for (l = 0; l < rom->q; l++)
                s += rom->Q[i * rom->q + l] * rom->R[l * rom->m + j];
            rom->W[i * rom->m + j] = s;
        }
}

/* W, C_z and [D_xi D'] in panels, the step panels' layout; 0 when out of memory. */
static int pack(Rom *rom)
{
    const size_t r = rom->r, m = rom->m, p = rom->p, n_c = gr_panel_rows(p) * r;
    rom->n_sp = gr_panel_rows(r) / GR_PANEL;
    rom->W = (double *)malloc(r * m * sizeof(double));
    rom->C_p = (double *)calloc(n_c + gr_panel_rows(p) * 2 * m, sizeof(double));
    rom->sp = (StatePanel *)malloc(rom->n_sp * sizeof *rom->sp);
    if (rom->W == NULL || rom->C_p == NULL || rom->sp == NULL)
        return 0;
    rom->D_p = rom->C_p + n_c;
    input_map(rom);
    gr_pack_panels(p, r, rom->C, r, 0, rom->C_p);
    gr_pack_panels(p, m, rom->D_xi, 2 * m, 0, rom->D_p);
    gr_pack_panels(p, m, rom->D_rate, 2 * m, m, rom->D_p);
    state_panels(rom);
    rom->add = gr_panel_kernel();
    return 1;
}

static void *create(const Variant *w, const unsigned char *payload, size_t size, GrMsg *msg)
{
    Rom *rom;
    size_t r, m, p, nb, n_lam, n_mat, n_vars, b;
    if (size < PAYLOAD_HEADER) {
        gr_msg(msg, "payload of %lu bytes is shorter than its header", (unsigned long)size);
        return NULL;
    }
    if (!check_header(w, payload, size, msg))
        return NULL;
    r = gr_le_u32(payload);
    m = gr_le_u32(payload + 4);
    p = gr_le_u32(payload + 8);
    nb = gr_le_u32(payload + 20);
    if (!check_blocks(payload, r, nb, &n_lam, msg))
        return NULL;
    n_mat = float_count(w, r, m, p, gr_le_u32(payload + 12), gr_le_u32(payload + 24), n_lam);
    if (size != header_bytes(nb) + 8 * n_mat + GR_STATION_ENTRY * (size_t)gr_le_u32(payload + 28)) {
        gr_msg(msg, "payload of %lu bytes, the dimensions need %lu", (unsigned long)size,
               (unsigned long)(header_bytes(nb) + 8 * n_mat + GR_STATION_ENTRY * (size_t)gr_le_u32(payload + 28)));
        return NULL;
    }
    rom = (Rom *)calloc(1, sizeof *rom);
    if (rom == NULL) {
        gr_msg(msg, "out of memory");
        return NULL;
    }
    rom->variant = w;
    rom->r = r;
    rom->m = m;
    rom->p = p;
    rom->ns = gr_le_u32(payload + 12);
    rom->nb = nb;
    rom->q = gr_le_u32(payload + 24);
    rom->n_lam = n_lam;
    rom->nl = gr_le_u32(payload + 28);
    n_vars = rom->ns + w->n_extra + 2 * m + p;
    rom->vr_extra = (uint32_t)rom->ns + 1;
    rom->vr_input = rom->vr_extra + (uint32_t)w->n_extra;
    rom->vr_output = rom->vr_input + (uint32_t)(2 * m);
    rom->n_vars = (uint32_t)n_vars;
    rom->n_state = 1 + 2 * m + (w == &COUPLED ? 6 : 0) + r;
    rom->block = (uint32_t *)malloc(nb * sizeof *rom->block);
    rom->lam = (double *)malloc(n_mat * sizeof(double));
    rom->vars = (GrVariable *)calloc(n_vars, sizeof(GrVariable));
    rom->state = (double *)calloc(rom->n_state, sizeof(double));
    rom->y = (double *)calloc(3 * p + r + 2 * p + gr_panel_rows(r) + 2 * (BAND_BLOCK - 1), sizeof(double));
    rom->load_stations = (GrStation *)calloc(rom->nl + 1, sizeof(GrStation));
    rom->nz = (size_t *)malloc(2 * (2 * m > r ? 2 * m : r) * sizeof(size_t));
    if (rom->block == NULL || rom->lam == NULL || rom->vars == NULL || rom->state == NULL || rom->y == NULL ||
        rom->load_stations == NULL || rom->nz == NULL) {
        destroy(rom);
        gr_msg(msg, "out of memory");
        return NULL;
    }
    for (b = 0; b < nb; b++)
        rom->block[b] = gr_le_u32(payload + PAYLOAD_HEADER + 4 * b);
    rom->Q = rom->lam + n_lam;
    rom->R = rom->Q + r * rom->q;
    rom->C = rom->R + rom->q * m;
    rom->D_xi = rom->C + p * r;
    rom->D_rate = rom->D_xi + p * m;
    rom->S = rom->D_rate + p * m;
    rom->station = rom->S + r * m;
    rom->extra = rom->station + rom->ns;
    if (!read_matrices(rom, payload + header_bytes(nb), msg) ||
        !gr_stations_read(payload + header_bytes(nb) + 8 * n_mat, (uint32_t)rom->nl, rom->load_stations, msg)) {
        destroy(rom);
        return NULL;
    }
    if (!pack(rom)) {
        destroy(rom);
        gr_msg(msg, "out of memory");
        return NULL;
    }
    rom->v = rom->state + 1;
    rom->chi0 = rom->v + 2 * m;
    rom->z = rom->chi0 + (w == &COUPLED ? 6 : 0);
    rom->y_z = rom->y + p;
    rom->y_u = rom->y_z + p;
    rom->work = rom->y_u + p;
    rom->nz_v = rom->nz + (2 * m > r ? 2 * m : r);
    rom->z_band = rom->work + r + 2 * p + (BAND_BLOCK - 1);
    rom->stale = STALE_Z | STALE_U;
    name_variables(rom, gr_le_u32(payload + 16));
    return rom;
}

static void *create_coupled(const unsigned char *payload, size_t size, GrMsg *msg)
{
    return create(&COUPLED, payload, size, msg);
}

static void *create_aero(const unsigned char *payload, size_t size, GrMsg *msg)
{
    return create(&AERO, payload, size, msg);
}

/* ------------------------------------------------------------------------------------------ */
/* values                                                                                      */
/* ------------------------------------------------------------------------------------------ */
static const GrVariable *variables(const void *model, uint32_t *n)
{
    const Rom *rom = (const Rom *)model;
    *n = rom->n_vars;
    return rom->vars;
}

static void reset(void *model)
{
    Rom *rom = (Rom *)model;
    memset(rom->state, 0, rom->n_state * sizeof *rom->state);
    rom->stale = STALE_Z | STALE_U;
    rom->nz_v_known = 0;
}

/* Store value into *dst; nonzero if its bits differ from the value there before. */
static uint64_t store(double *dst, double value)
{
    uint64_t before, after;
    memcpy(&before, dst, sizeof before);
    memcpy(&after, &value, sizeof after);
    *dst = value;
    return before ^ after;
}

/* The values stored; the outputs and the nonzero inputs are recomputed only if a value changed (a master sets
 * every input at every step, and most of them keep their value: the gust is at few stations). */
static void set(void *model, const uint32_t vr[], size_t n, const double value[])
{
    Rom *rom = (Rom *)model;
    uint64_t changed = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= rom->vr_input)
            changed |= store(&rom->v[vr[i] - rom->vr_input], value[i]);
        else
            changed |= store(&rom->chi0[vr[i] - rom->vr_extra], value[i]);   /* initial.*: the only settable parameters */
    }
    if (changed == 0)
        return;
    rom->stale |= rom->state[0] == 0.0 ? STALE_Z | STALE_U : STALE_U;   /* z0 follows u and chi0 */
    rom->nz_v_known = 0;
}

/* z0 = initial_map_z chi0 - S u (CoupledGustROM) or -S u (GustROM) */
static void initial_state(Rom *rom)
{
    const size_t r = rom->r, m = rom->m;
    size_t i, j;
    for (i = 0; i < r; i++) {
        double x0 = 0.0, bu = 0.0;
        if (rom->variant == &COUPLED)
            for (j = 0; j < 6; j++)
                x0 += rom->extra[i * 6 + j] * rom->chi0[j];
        for (j = 0; j < m; j++)
            bu += rom->S[i * m + j] * rom->v[j];
        rom->z[i] = x0 - bu;
    }
}

/* y = y_z + y_u; the index of the first non-finite output, or p */
static size_t sum_outputs(const Rom *rom, const double *y_z, double *y)
{
    size_t k;
    for (k = 0; k < rom->p; k++)
        y[k] = y_z[k] + rom->y_u[k];
    for (k = 0; k < rom->p && isfinite(y[k]); k++)
        ;
    return k;
}

/* y (n) = a x for the n x m matrix a in the panels p, the exact zeros of x skipped (gr_panel_matvec) */
static void product(const Rom *rom, size_t n, size_t m, const double *p, const double *x, double *y)
{
    gr_panel_matvec(rom->add, n, m, p, x, rom->nz, gr_nonzero(m, x, rom->nz), y);
}

/* The number of nonzero entries of (u, u'), their positions in nz_v (computed once per change of the inputs) */
static size_t nonzero_inputs(Rom *rom)
{
    if (!rom->nz_v_known) {
        rom->n_v = gr_nonzero(2 * rom->m, rom->v, rom->nz_v);
        rom->nz_v_known = 1;
    }
    return rom->n_v;
}

static void input_part(Rom *rom)
{
    const size_t n_v = nonzero_inputs(rom);
    gr_panel_matvec(rom->add, rom->p, 2 * rom->m, rom->D_p, rom->v, rom->nz_v, n_v, rom->y_u);
    rom->stale &= ~STALE_U;
}

/* y from the stale parts recomputed (before the start z first follows the inputs); as sum_outputs */
static size_t update_outputs(Rom *rom)
{
    if (rom->stale & STALE_Z) {
        if (rom->state[0] == 0.0)
            initial_state(rom);
        product(rom, rom->p, rom->r, rom->C_p, rom->z, rom->y_z);
    }
    if (rom->stale & STALE_U)
        input_part(rom);
    rom->stale = 0;
    return sum_outputs(rom, rom->y_z, rom->y);
}

static const char *output_name(const Rom *rom, size_t k) { return rom->vars[rom->vr_output - 1 + k].name; }

/* The value of vr; the outputs are up to date (get). */
static double value_of(const Rom *rom, uint32_t vr)
{
    if (vr >= rom->vr_output)
        return rom->y[vr - rom->vr_output];
    if (vr >= rom->vr_input)
        return rom->v[vr - rom->vr_input];
    if (vr >= rom->vr_extra)
        return rom->variant == &COUPLED ? rom->chi0[vr - rom->vr_extra] : rom->extra[vr - rom->vr_extra];
    return rom->station[vr - 1];
}

/* The outputs brought up to date once (if one is asked for), then every value read; the first non-finite output
 * reported (the time does not matter: the model is time invariant). */
static GrStatus get(void *model, double t, const uint32_t vr[], size_t n, double value[], GrMsg *msg)
{
    Rom *rom = (Rom *)model;
    uint32_t last = 0;
    unsigned bad = 0;
    size_t i;
    (void)t;
    for (i = 0; rom->stale && i < n; i++)
        if (vr[i] >= rom->vr_output) {
            update_outputs(rom);
            break;
        }
    for (i = 0; i < n; i++) {
        value[i] = value_of(rom, vr[i]);
        bad |= (unsigned)!(fabs(value[i]) <= DBL_MAX);
    }
    for (i = 0; bad && i < n && last == 0; i++)
        if (!isfinite(value[i]))
            last = vr[i];
    if (last == 0)
        return GR_OK;
    gr_msg(msg, "output '%s' is not finite (%.17g): the inputs or the state are too large", rom->vars[last - 1].name,
           value_of(rom, last));
    return GR_ERROR;
}

static GrStatus start(void *model, double t, GrMsg *msg)
{
    Rom *rom = (Rom *)model;
    size_t k;
    (void)t;
    initial_state(rom);
    if (!gr_all_finite(rom->r, rom->z)) {
        gr_msg(msg, "the initial state x0 - B' u0 is not finite: the initial.* parameters or the inputs are too large");
        return GR_ERROR;
    }
    rom->state[0] = 1.0;                        /* started: z no longer follows the inputs */
    rom->stale = STALE_Z | STALE_U;
    k = update_outputs(rom);
    if (k < rom->p) {
        rom->state[0] = 0.0;
        gr_msg(msg, "output '%s' is not finite at the start: the inputs are too large", output_name(rom, k));
        return GR_ERROR;
    }
    return GR_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* stepping                                                                                    */
/* ------------------------------------------------------------------------------------------ */
/* Block b (size k, first state o) of the hold of step h: Phi_b from exp of its Van Loan matrix (the first
 * k rows of big, in the form of gr_expm_van_loan), and the rows o..o+k-1 of [G0 h G1] = [Psi0_b W_b,
 * h Psi1_b W_b]; a GrExpmResult. */
static GrExpmResult discretise_block(const Rom *rom, size_t o, size_t k, const double *lam, double h, double *big,
                                     double *phi, double *g)
{
    const size_t n = 3 * k, m = rom->m, size = gr_van_loan_size(k);
    double *e = big + size;
    size_t i, j, l;
    GrExpmResult result;
    memset(big, 0, size * sizeof *big);
    for (i = 0; i < k; i++) {                   /* [[Lambda_b h, I h, 0], [0, 0, I], [0, 0, 0]] */
        for (j = 0; j < k; j++)
            big[i * n + j] = lam[i * k + j] * h;
        big[i * n + k + i] = h;
    }
    big[k * n + 1] = 1.0;                       /* beta */
    result = gr_expm_van_loan(k, big, e);
    if (result != GR_EXPM_OK)
        return result;
    for (i = 0; i < k; i++) {
        memcpy(phi + i * k, e + i * n, k * sizeof *phi);
        for (j = 0; j < m; j++) {
            double s0 = 0.0, s1 = 0.0;
            for (l = 0; l < k; l++) {
                s0 += e[i * n + k + l] * rom->W[(o + l) * m + j];
                s1 += e[i * n + 2 * k + l] * rom->W[(o + l) * m + j];
            }
            g[(o + i) * 2 * m + j] = s0;
            g[(o + i) * 2 * m + m + j] = h * s1;
        }
    }
    return GR_EXPM_OK;
}

/* The step panels of a hold from the blocks Phi_b (packed) and the rows of [G0 h G1] (r x 2m): row o + i,
 * column o + l of Phi in column o + l - c0 of a dense panel, on diagonal l - i of a band panel. */
static void pack_step(const Rom *rom, const double *phi, const double *g, double *panels)
{
    const size_t m2 = 2 * rom->m;
    size_t b, i, l, o = 0;
    memset(panels, 0, rom->hold_size * sizeof *panels);
    for (b = 0; b < rom->nb; b++) {
        const size_t k = rom->block[b];
        for (i = 0; i < k; i++) {
            const StatePanel *sp = &rom->sp[(o + i) / GR_PANEL];
            const size_t width = sp->band ? 2 * sp->band - 1 : sp->cols;
            double *row = panels + sp->offset + (o + i) % GR_PANEL;
            for (l = 0; l < k; l++)
                row[(sp->band ? l + sp->band - 1 - i : o + l - sp->c0) * GR_PANEL] = phi[i * k + l];
            for (l = 0; l < m2; l++)
                row[(width + l) * GR_PANEL] = g[(o + i) * m2 + l];
        }
        phi += k * k;
        o += k;
    }
}

/* The hold of step h (every block) into hold; 0 with msg on failure. */
static int discretise(const Rom *rom, double h, Hold *hold, GrMsg *msg)
{
    size_t b, kmax = 0, o = 0;
    const double *lam = rom->lam;
    double *big, *blocks, *phi, *g;
    GrExpmResult result = GR_EXPM_OK;
    for (b = 0; b < rom->nb; b++)
        kmax = rom->block[b] > kmax ? rom->block[b] : kmax;
    big = (double *)malloc((2 * gr_van_loan_size(kmax) + rom->n_lam + 2 * rom->r * rom->m) * sizeof(double));
    if (big == NULL) {
        gr_msg(msg, "out of memory for the discretisation of the step %.17g s", h);
        return 0;
    }
    blocks = phi = big + 2 * gr_van_loan_size(kmax);   /* the blocks Phi_b, then [G0 h G1] */
    g = blocks + rom->n_lam;
    for (b = 0; b < rom->nb && result == GR_EXPM_OK; b++) {
        const size_t k = rom->block[b];
        result = discretise_block(rom, o, k, lam, h, big, phi, g);
        lam += k * k;
        phi += k * k;
        o += k;
    }
    if (result == GR_EXPM_OK)
        pack_step(rom, blocks, g, hold->panels);
    free(big);
    if (result == GR_EXPM_OK)
        return 1;
    gr_msg(msg, result == GR_EXPM_NOT_FINITE ? "the discretisation for the step %.17g s overflows"
                : result == GR_EXPM_SINGULAR ? "the Pade denominator of the step %.17g s is singular"
                                             : "out of memory for the discretisation of the step %.17g s", h);
    return 0;
}

/* 1 if the kept step size is h to the round-off of a master's t_{n+1} - t_n at time t, 4 eps (|t| + h):
 * libcosim passes that difference of its double time points, which varies in its last bits along a run. */
static int same_step(double kept, double t, double h)
{
    return fabs(kept - h) <= 4.0 * DBL_EPSILON * (fabs(t) + h);
}

/* The hold of step h at time t, from the cache (same_step) or computed into the oldest entry; NULL with msg
 * on failure. */
static const Hold *hold_for(Rom *rom, double t, double h, GrMsg *msg)
{
    Hold *hold;
    size_t k;
    for (k = 0; k < GR_HOLDS; k++)
        if (rom->holds[k].h != 0.0 && same_step(rom->holds[k].h, t, h))
            return &rom->holds[k];
    hold = &rom->holds[rom->next_hold];
    rom->next_hold = (rom->next_hold + 1) % GR_HOLDS;
    hold->h = 0.0;
    if (hold->panels == NULL) {
        hold->panels = (double *)malloc(rom->hold_size * sizeof(double));
        if (hold->panels == NULL) {
            gr_msg(msg, "out of memory for the discretisation of the step %.17g s", h);
            return NULL;
        }
    }
    if (!discretise(rom, h, hold, msg))
        return NULL;
    hold->h = h;
    return hold;
}

/* zn = blockdiag(Phi_b) z + [G0 h G1] (u, u'), panel by panel (dense: the exact zeros of z skipped) and the
 * exact zeros of (u, u') skipped; for every row the terms in column order */
static void advance(Rom *rom, const Hold *hold, double *zn)
{
    const size_t n_v = nonzero_inputs(rom);
    size_t b;
    memcpy(rom->z_band, rom->z, rom->r * sizeof *rom->z);
    for (b = 0; b < rom->n_sp; b++) {
        const StatePanel *sp = &rom->sp[b];
        const double *panel = hold->panels + sp->offset;
        const size_t i = b * GR_PANEL, n = rom->r - i < GR_PANEL ? rom->r - i : GR_PANEL;
        double s[GR_PANEL] = {0.0};
        if (sp->band)
            gr_band_add(sp->band, panel, rom->z_band + i, s);
        else
            rom->add(gr_nonzero(sp->cols, rom->z + sp->c0, rom->nz), rom->nz, panel, rom->z + sp->c0, s);
        rom->add(n_v, rom->nz_v, panel + GR_PANEL * (sp->band ? 2 * sp->band - 1 : sp->cols), rom->v, s);
        memcpy(zn + i, s, n * sizeof *s);
    }
}

static GrStatus step(void *model, double t, double h, GrMsg *msg)
{
    Rom *rom = (Rom *)model;
    const size_t r = rom->r, p = rom->p;
    double *zn = rom->work, *y_zn = zn + r, *yn = y_zn + p;
    const Hold *hold = hold_for(rom, t, h, msg);
    size_t k;
    if (hold == NULL)
        return GR_ERROR;
    advance(rom, hold, zn);
    if (!gr_all_finite(r, zn)) {
        gr_msg(msg, "the state would become non-finite in the step of %.17g s: the inputs are too large", h);
        return GR_ERROR;
    }
    if (rom->stale & STALE_U)
        input_part(rom);
    product(rom, p, r, rom->C_p, zn, y_zn);
    k = sum_outputs(rom, y_zn, yn);
    if (k < p) {
        gr_msg(msg, "output '%s' would become non-finite in the step of %.17g s", output_name(rom, k), h);
        return GR_ERROR;
    }
    memcpy(rom->z, zn, r * sizeof *zn);
    memcpy(rom->y_z, y_zn, p * sizeof *y_zn);
    memcpy(rom->y, yn, p * sizeof *yn);
    rom->stale = 0;
    return GR_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state: the started flag, u, u', chi0 and z as native doubles                            */
/* ------------------------------------------------------------------------------------------ */
static size_t state_size(const void *model) { return ((const Rom *)model)->n_state * sizeof(double); }

static void save(const void *model, unsigned char *dst)
{
    const Rom *rom = (const Rom *)model;
    memcpy(dst, rom->state, rom->n_state * sizeof(double));
}

static void load(void *model, const unsigned char *src)
{
    Rom *rom = (Rom *)model;
    memcpy(rom->state, src, rom->n_state * sizeof(double));
    rom->stale = STALE_Z | STALE_U;
    rom->nz_v_known = 0;
}

const GrBlock gr_coupled_rom_block = {GR_BLOCK_COUPLED_ROM, "CoupledGustROM", create_coupled, destroy, variables,
                                      reset, set, get, start, step, state_size, save, load};
const GrBlock gr_gust_rom_block = {GR_BLOCK_GUST_ROM, "GustROM", create_aero, destroy, variables,
                                   reset, set, get, start, step, state_size, save, load};
