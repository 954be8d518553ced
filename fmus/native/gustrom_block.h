/* gustrom native FMUs: the interface between a block's model core and the FMI layers.
 *
 * Layers (each file is C99, no global mutable state: everything lives in an instance):
 *
 *   gustrom_fmi2.c, gustrom_fmi3.c   thin FMI 2.0 / FMI 3.0 co-simulation API layers: argument
 *                                    and type conversion only
 *   gustrom_runtime.c                what both FMI versions share: resource file, instantiation
 *                                    token, state machine, value access checks, FMU state
 *   gustrom_blocks.c                 the block registry: block id of the resource -> GrBlock
 *   gustrom_<block>.c                one model core per block: gustrom_linear_rom.c (the
 *                                    CoupledGustROM and GustROM blocks), gustrom_gust_generator.c,
 *                                    gustrom_flight_dynamics.c
 *   gustrom_values.c                 what the blocks made of plain parameter and input values share
 *                                    (GustGenerator, FlightDynamics6DOF): variable table, payload of
 *                                    start values, FMU state
 *   gustrom_linalg.c, gustrom_sha256.c   dense linear algebra and the matrix exponential; SHA-256
 *
 * A block is a `GrBlock`: a constant table of the functions below. To add a block:
 *
 *   1. write gustrom_<block>.c defining `const GrBlock gr_<block>_block` (GR_INTERNAL);
 *   2. give it a new block id (GR_BLOCK_*) below and a case in gr_find_block (gustrom_blocks.c);
 *   3. write its resource payload in the exporter (builder/export/native_fmu.py): the generic
 *      resource container (gustrom_runtime.h) carries the block id and any block-specific
 *      payload (parameters, dimensions, matrices), checked by `create`.
 *
 * Contract of a core (the runtime does the FMI bookkeeping, the core only the model):
 *
 *   create(payload, size, msg)   parse and check the payload (sizes, finiteness), allocate the
 *                                model with every variable at its start value; NULL with the
 *                                reason in msg on failure. Called once per instance.
 *   destroy(model)               free everything create allocated.
 *   variables(model, n)          the table of the variables (name, type, causality, variability)
 *                                and their number in *n: value reference k is entry k - 1; the
 *                                table lives as long as the model. Value reference 0 is reserved
 *                                (FMI 3: the independent variable time, handled by the runtime).
 *   reset(model)                 back to the state create left (fmi2Reset / fmi3Reset).
 *   set(model, vr, n, value)     store the n values value[i] of vr[i]; the runtime has checked each vr,
 *                                the type, that the variable may be set now and that the value is
 *                                finite (Integer and Boolean values travel as doubles holding integers).
 *   get(model, t, vr, n, value, msg)  read the n values of vr[i] (none 0) into value[i] at the FMU's time t
 *                                (the start time during initialisation; outputs computed lazily from the
 *                                current state, parameters and inputs); every value written, GR_ERROR with
 *                                msg for the first that is not finite or if the parameters do not allow
 *                                outputs.
 *   start(model, t, msg)         leave initialisation at the start time t: check the parameters,
 *                                compute the initial state from them and the inputs; GR_ERROR with
 *                                msg if they are refused or a value is not finite.
 *   step(model, t, h, msg)       advance from t to t + h with the current inputs; on failure
 *                                (non-finite state or outputs) leave the model unchanged and
 *                                return GR_ERROR with msg.
 *   state_size(model)            bytes of the mutable state (values, states, flags): the FMU
 *   save(model, dst)             state that get/set/serialise FMU state copies. Derived data
 *   load(model, src)             (caches, factorisations) is not part of it.
 */
#ifndef GUSTROM_BLOCK_H
#define GUSTROM_BLOCK_H

#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define GR_INTERNAL __attribute__((visibility("hidden")))
#else
#define GR_INTERNAL
#endif

/* Status codes; equal to fmi2Status and fmi3Status. */
typedef enum { GR_OK = 0, GR_WARNING = 1, GR_DISCARD = 2, GR_ERROR = 3, GR_FATAL = 4 } GrStatus;

typedef enum { GR_REAL, GR_INTEGER, GR_BOOLEAN } GrType;
typedef enum { GR_PARAMETER, GR_CALCULATED_PARAMETER, GR_INPUT, GR_OUTPUT, GR_INDEPENDENT } GrCausality;
typedef enum { GR_FIXED, GR_TUNABLE, GR_DISCRETE, GR_CONTINUOUS } GrVariability;

#define GR_NAME_MAX 48
#define GR_MSG_MAX 512

typedef struct {
    char name[GR_NAME_MAX];
    GrType type;
    GrCausality causality;
    GrVariability variability;
} GrVariable;

/* A message from a core to the runtime, which logs it. */
typedef struct {
    char text[GR_MSG_MAX];
} GrMsg;

GR_INTERNAL void gr_msg(GrMsg *msg, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Little-endian fields of a payload. */
GR_INTERNAL uint32_t gr_le_u32(const unsigned char *p);
GR_INTERNAL double gr_le_f64(const unsigned char *p);

/* Read rows x cols float64 at *p into dst and advance *p; 0 with msg naming `what` and the entry if
 * one is not finite. */
GR_INTERNAL int gr_read_f64s(const unsigned char **p, size_t rows, size_t cols, double *dst, const char *what,
                             GrMsg *msg);

/* Define *var: its name from format, its type, causality and variability; returns var + 1. */
GR_INTERNAL GrVariable *gr_define(GrVariable *var, GrType type, GrCausality causality, GrVariability variability,
                                  const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

/* Block ids of the resource container. */
enum { GR_BLOCK_COUPLED_ROM = 1, GR_BLOCK_GUST_ROM = 2, GR_BLOCK_GUST_GENERATOR = 3, GR_BLOCK_FLIGHT_DYNAMICS = 4 };

typedef struct GrBlock {
    uint32_t id;
    const char *name; /* the FMU's model name, e.g. "CoupledGustROM" */
    void *(*create)(const unsigned char *payload, size_t size, GrMsg *msg);
    void (*destroy)(void *model);
    const GrVariable *(*variables)(const void *model, uint32_t *n);
    void (*reset)(void *model);
    void (*set)(void *model, const uint32_t vr[], size_t n, const double value[]);
    GrStatus (*get)(void *model, double t, const uint32_t vr[], size_t n, double value[], GrMsg *msg);
    GrStatus (*start)(void *model, double t, GrMsg *msg);
    GrStatus (*step)(void *model, double t, double h, GrMsg *msg);
    size_t (*state_size)(const void *model);
    void (*save)(const void *model, unsigned char *dst);
    void (*load)(void *model, const unsigned char *src);
} GrBlock;

/* The blocks, one per core file. */
GR_INTERNAL extern const GrBlock gr_coupled_rom_block; /* gustrom_linear_rom.c */
GR_INTERNAL extern const GrBlock gr_gust_rom_block;    /* gustrom_linear_rom.c */
GR_INTERNAL extern const GrBlock gr_gust_generator_block;   /* gustrom_gust_generator.c */
GR_INTERNAL extern const GrBlock gr_flight_dynamics_block;  /* gustrom_flight_dynamics.c */

/* The block of a resource's block id, NULL if unknown (gustrom_blocks.c). */
GR_INTERNAL const GrBlock *gr_find_block(uint32_t id);

#endif
