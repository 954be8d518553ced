/* The instance shared by the FMI 2.0 and FMI 3.0 layers (formats and rules: gustrom_runtime.h). */
#include "gustrom_runtime.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gustrom_sha256.h"

#if GR_WINDOWS
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#endif

#define HEADER_SIZE 24u
#define MAX_RESOURCE_SIZE ((size_t)1 << 28)
#define STATE_HEADER_SIZE 88u
#define STATE_TAG 0x47525354u /* marks a state handle made here */
#define KIND(type, causality) ((unsigned char)((unsigned)(type) << 4 | (unsigned)(causality)))

static const unsigned char RESOURCE_MAGIC[8] = {'G', 'U', 'S', 'T', 'R', 'O', 'M', 0x1a};
static const unsigned char STATE_MAGIC[8] = {'G', 'R', 'S', 'T', 'A', 'T', 'E', 0};
static const GrVariable TIME_VARIABLE = {"time", GR_REAL, GR_INDEPENDENT, GR_CONTINUOUS};

typedef struct {
    uint32_t tag;
    size_t size;
    unsigned char bytes[];
} GrState;

/* ------------------------------------------------------------------------------------------ */
/* messages                                                                                    */
/* ------------------------------------------------------------------------------------------ */
void gr_msg(GrMsg *msg, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(msg->text, sizeof msg->text, format, args);
    va_end(args);
}

static void vlog(const GrHost *host, const char *name, const char *format, va_list args)
{
    GrInstance probe;
    char text[GR_MSG_MAX + 256];
    if (host->log == NULL)
        return;
    vsnprintf(text, sizeof text, format, args);
    memset(&probe, 0, sizeof probe);
    probe.host = *host;
    probe.name = name != NULL ? name : "";
    host->log(&probe, GR_ERROR, text);
}

GrStatus gr_host_error(const GrHost *host, const char *name, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(host, name, format, args);
    va_end(args);
    return GR_ERROR;
}

GrStatus gr_error(const GrInstance *inst, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(&inst->host, inst->name, format, args);
    va_end(args);
    return GR_ERROR;
}

static const char *phase_name(GrPhase phase)
{
    switch (phase) {
    case GR_INSTANTIATED: return "Instantiated";
    case GR_INITIALIZATION: return "InitializationMode";
    case GR_STEP: return "StepMode";
    case GR_TERMINATED: return "Terminated";
    default: return "Error (after a failed call: only get, set FMU state, terminate, reset, free)";
    }
}

/* GR_OK if the instance is in one of `phases`, else the logged call-sequence error. */
static GrStatus require_phase(const GrInstance *inst, const char *fn, unsigned phases)
{
    if (inst->phase & phases)
        return GR_OK;
    return gr_error(inst, "%s: call out of sequence: the instance is in state %s", fn, phase_name(inst->phase));
}

/* ------------------------------------------------------------------------------------------ */
/* little-endian fields, value arrays                                                          */
/* ------------------------------------------------------------------------------------------ */
uint32_t gr_le_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t le_u64(const unsigned char *p) { return (uint64_t)gr_le_u32(p) | (uint64_t)gr_le_u32(p + 4) << 32; }

double gr_le_f64(const unsigned char *p)
{
    uint64_t bits = le_u64(p);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void put_u32(unsigned char *p, uint32_t x)
{
    int i;
    for (i = 0; i < 4; i++)
        p[i] = (unsigned char)(x >> (8 * i));
}

static void put_u64(unsigned char *p, uint64_t x)
{
    put_u32(p, (uint32_t)x);
    put_u32(p + 4, (uint32_t)(x >> 32));
}

static void put_f64(unsigned char *p, double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    put_u64(p, bits);
}

int gr_read_f64s(const unsigned char **p, size_t rows, size_t cols, double *dst, const char *what, GrMsg *msg)
{
    size_t i;
    for (i = 0; i < rows * cols; i++, *p += 8) {
        dst[i] = gr_le_f64(*p);
        if (!isfinite(dst[i])) {
            gr_msg(msg, "'%s' has a non-finite entry at (%lu, %lu)", what, (unsigned long)(i / cols),
                   (unsigned long)(i % cols));
            return 0;
        }
    }
    return 1;
}

GrVariable *gr_define(GrVariable *var, GrType type, GrCausality causality, GrVariability variability,
                      const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(var->name, sizeof var->name, format, args);
    va_end(args);
    var->type = type;
    var->causality = causality;
    var->variability = variability;
    return var + 1;
}

double gr_read_double(const void *values, size_t i) { return ((const double *)values)[i]; }
void gr_write_double(void *values, size_t i, double value) { ((double *)values)[i] = value; }
double gr_read_int(const void *values, size_t i) { return (double)((const int *)values)[i]; }
void gr_write_int(void *values, size_t i, double value) { ((int *)values)[i] = (int)value; }

/* ------------------------------------------------------------------------------------------ */
/* resource file and instantiation token                                                       */
/* ------------------------------------------------------------------------------------------ */
static void hex(const unsigned char *bytes, size_t n, char *out)
{
    static const char digits[] = "0123456789abcdef";
    size_t i;
    for (i = 0; i < n; i++) {
        out[2 * i] = digits[bytes[i] >> 4];
        out[2 * i + 1] = digits[bytes[i] & 15];
    }
    out[2 * n] = '\0';
}

/* The token of gustrom_runtime.h for a resource digest. */
static void make_token(int fmi_version, const unsigned char digest[GR_SHA256_SIZE], char token[GR_TOKEN_SIZE])
{
    char text[128], h[2 * GR_SHA256_SIZE + 1];
    unsigned char d[GR_SHA256_SIZE];
    int len;
    hex(digest, GR_SHA256_SIZE, h);
    len = snprintf(text, sizeof text, "gustrom-native-fmu-%u fmi%d %s", GR_CONTAINER_VERSION, fmi_version, h);
    gr_sha256(text, (size_t)len, d);
    d[6] = (unsigned char)((d[6] & 0x0f) | 0x50); /* version 5 */
    d[8] = (unsigned char)((d[8] & 0x3f) | 0x80); /* RFC 4122 variant */
    hex(d, 16, h);
    memset(token, 0, GR_TOKEN_SIZE);
    snprintf(token, GR_TOKEN_SIZE, "{%.8s-%.4s-%.4s-%.4s-%.12s}", h, h + 8, h + 12, h + 16, h + 20);
}

/* fopen(path, "rb") of a UTF-8 path (FMI strings are UTF-8; Windows' fopen reads the ANSI code page). */
static FILE *open_binary(const char *path)
{
#if GR_WINDOWS
    wchar_t *wide;
    FILE *f;
    int e;
    const int n = MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, NULL, 0);
    if (n <= 0) {
        errno = EINVAL;
        return NULL;
    }
    wide = (wchar_t *)malloc((size_t)n * sizeof *wide);
    if (wide == NULL) {
        errno = ENOMEM;
        return NULL;
    }
    MultiByteToWideChar(CP_UTF8, 0, path, -1, wide, n);
    f = _wfopen(wide, L"rb");
    e = errno;
    free(wide);
    errno = e;
    return f;
#else
    return fopen(path, "rb");
#endif
}

/* The whole file at path (at most MAX_RESOURCE_SIZE bytes), or NULL with the reason in msg. */
static unsigned char *read_file(const char *path, size_t *size, GrMsg *msg)
{
    FILE *f = open_binary(path);
    unsigned char *data = NULL;
    size_t cap = 0, n = 0;
    if (f == NULL) {
        const int e = errno;
        gr_msg(msg, "cannot open the resource file '%s' (%s, errno %d)", path,
               e == ENOENT ? "no such file or directory" : e == EACCES ? "permission denied" : "system error", e);
        return NULL;
    }
    for (;;) {
        size_t got;
        if (n == cap) {
            unsigned char *bigger;
            if (cap >= MAX_RESOURCE_SIZE) {
                gr_msg(msg, "the resource file '%s' is larger than %lu bytes", path, (unsigned long)MAX_RESOURCE_SIZE);
                break;
            }
            cap = cap ? 2 * cap : 65536;
            bigger = (unsigned char *)realloc(data, cap);
            if (bigger == NULL) {
                gr_msg(msg, "out of memory reading '%s'", path);
                break;
            }
            data = bigger;
        }
        got = fread(data + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            if (ferror(f)) {
                gr_msg(msg, "cannot read the resource file '%s' (is it a directory?)", path);
                break;
            }
            fclose(f);
            *size = n;
            return data;
        }
    }
    fclose(f);
    free(data);
    return NULL;
}

/* Check the container; on success the block and its payload (inside data). */
static int check_container(const unsigned char *data, size_t size, int fmi_version, const char *expected_token,
                           const GrBlock **block, size_t *payload_size, GrMsg *msg)
{
    unsigned char digest[GR_SHA256_SIZE];
    char token[GR_TOKEN_SIZE], h[2 * GR_SHA256_SIZE + 1];
    uint64_t length;
    uint32_t version, id;
    if (size < HEADER_SIZE + GR_SHA256_SIZE || memcmp(data, RESOURCE_MAGIC, sizeof RESOURCE_MAGIC) != 0) {
        gr_msg(msg, "%s is not a gustrom native resource (%lu bytes, no magic number)", GR_RESOURCE_FILE,
               (unsigned long)size);
        return 0;
    }
    version = gr_le_u32(data + 8);
    id = gr_le_u32(data + 12);
    length = le_u64(data + 16);
    if (version != GR_CONTAINER_VERSION) {
        gr_msg(msg, "%s has container version %lu, this FMU reads version %u", GR_RESOURCE_FILE,
               (unsigned long)version, GR_CONTAINER_VERSION);
        return 0;
    }
    if (length != (uint64_t)(size - HEADER_SIZE - GR_SHA256_SIZE)) {
        gr_msg(msg, "%s is %lu bytes, its header announces a payload of %llu bytes (truncated or padded file)",
               GR_RESOURCE_FILE, (unsigned long)size, (unsigned long long)length);
        return 0;
    }
    gr_sha256(data, size - GR_SHA256_SIZE, digest);
    if (memcmp(digest, data + size - GR_SHA256_SIZE, GR_SHA256_SIZE) != 0) {
        gr_msg(msg, "%s is damaged: its SHA-256 does not match the checksum it carries", GR_RESOURCE_FILE);
        return 0;
    }
    make_token(fmi_version, digest, token);
    if (strcmp(token, expected_token) != 0) {
        hex(digest, GR_SHA256_SIZE, h);
        gr_msg(msg, "%s (SHA-256 %s) belongs to the instantiation token %s, not to %s given by the host: "
               "a replaced resource or another FMU's modelDescription.xml", GR_RESOURCE_FILE, h, token, expected_token);
        return 0;
    }
    *block = gr_find_block(id);
    if (*block == NULL) {
        gr_msg(msg, "%s holds an unknown block id %lu", GR_RESOURCE_FILE, (unsigned long)id);
        return 0;
    }
    *payload_size = (size_t)length;
    return 1;
}

/* inst->vars, n_vars and kind from the model's table; 0 when out of memory. */
static int index_variables(GrInstance *inst, const GrBlock *block, const void *model)
{
    uint32_t k;
    inst->vars = block->variables(model, &inst->n_vars);
    inst->kind = (unsigned char *)malloc(inst->n_vars + 1u);
    if (inst->kind == NULL)
        return 0;
    for (k = 0; k < inst->n_vars; k++)
        inst->kind[k] = KIND(inst->vars[k].type, inst->vars[k].causality);
    return 1;
}

GrInstance *gr_instantiate(const GrHost *host, const char *name, const char *token, const char *resource_dir)
{
    GrInstance *inst;
    GrMsg msg;
    unsigned char *data;
    const GrBlock *block = NULL;
    char *path, *name_copy;
    size_t size = 0, payload_size = 0, dir_len;
    void *model;

    if (name == NULL || name[0] == '\0') {
        gr_host_error(host, name, "instantiate: the instance name is NULL or empty");
        return NULL;
    }
    if (token == NULL) {
        gr_host_error(host, name, "instantiate: the %s is NULL", host->fmi_version == 2 ? "GUID" : "instantiationToken");
        return NULL;
    }
    dir_len = strlen(resource_dir);
    path = (char *)malloc(dir_len + sizeof GR_RESOURCE_FILE + 1);
    if (path == NULL) {
        gr_host_error(host, name, "instantiate: out of memory");
        return NULL;
    }
    memcpy(path, resource_dir, dir_len);
    path[dir_len] = '/';
    memcpy(path + dir_len + 1, GR_RESOURCE_FILE, sizeof GR_RESOURCE_FILE);
    data = read_file(path, &size, &msg);
    free(path);
    if (data == NULL || !check_container(data, size, host->fmi_version, token, &block, &payload_size, &msg)) {
        free(data);
        gr_host_error(host, name, "instantiate: resource rejected: %s", msg.text);
        return NULL;
    }
    model = block->create(data + HEADER_SIZE, payload_size, &msg);
    free(data);
    if (model == NULL) {
        gr_host_error(host, name, "instantiate: %s resource rejected: %s", block->name, msg.text);
        return NULL;
    }
    inst = (GrInstance *)calloc(1, sizeof *inst);
    name_copy = (char *)malloc(strlen(name) + 1);
    if (inst == NULL || name_copy == NULL || !index_variables(inst, block, model)) {
        if (inst != NULL)
            free(inst->kind);
        free(inst);
        free(name_copy);
        block->destroy(model);
        gr_host_error(host, name, "instantiate: out of memory");
        return NULL;
    }
    strcpy(name_copy, name);
    inst->host = *host;
    inst->name = name_copy;
    snprintf(inst->token, sizeof inst->token, "%s", token);
    inst->block = block;
    inst->model = model;
    inst->phase = GR_INSTANTIATED;
    return inst;
}

void gr_free_instance(GrInstance *inst)
{
    inst->block->destroy(inst->model);
    free((char *)inst->name);
    free(inst->kind);
    free(inst);
}

/* ------------------------------------------------------------------------------------------ */
/* state machine                                                                               */
/* ------------------------------------------------------------------------------------------ */
GrStatus gr_setup(GrInstance *inst, const char *fn, int tolerance_defined, double tolerance, double start_time,
                  int stop_defined, double stop_time)
{
    if (require_phase(inst, fn, GR_INSTANTIATED) != GR_OK)
        return GR_ERROR;
    if (inst->experiment)
        return gr_error(inst, "%s: the experiment is already set up (fmi2SetupExperiment called twice)", fn);
    if (tolerance_defined && !(isfinite(tolerance) && tolerance > 0.0))
        return gr_error(inst, "%s: tolerance must be finite and > 0, got %.17g", fn, tolerance);
    if (!isfinite(start_time))
        return gr_error(inst, "%s: startTime must be finite, got %.17g", fn, start_time);
    if (stop_defined && !(isfinite(stop_time) && stop_time >= start_time))
        return gr_error(inst, "%s: stopTime must be finite and >= startTime %.17g, got %.17g", fn, start_time,
                        stop_time);
    inst->experiment = 1;
    inst->start_time = inst->time = start_time;
    return GR_OK;
}

GrStatus gr_enter_initialization(GrInstance *inst, const char *fn)
{
    if (require_phase(inst, fn, GR_INSTANTIATED) != GR_OK)
        return GR_ERROR;
    if (!inst->experiment)
        return gr_error(inst, "%s: call out of sequence: fmi2SetupExperiment was not called", fn);
    inst->phase = GR_INITIALIZATION;
    return GR_OK;
}

/* Log a model failure and enter the FAILED state. */
static GrStatus fail(GrInstance *inst, const char *fn, double t, const GrMsg *msg)
{
    inst->phase = GR_FAILED;
    return gr_error(inst, "%s at t = %.17g: %s", fn, t, msg->text);
}

GrStatus gr_exit_initialization(GrInstance *inst, const char *fn)
{
    GrMsg msg;
    if (require_phase(inst, fn, GR_INITIALIZATION) != GR_OK)
        return GR_ERROR;
    if (inst->block->start(inst->model, inst->time, &msg) != GR_OK)
        return fail(inst, fn, inst->time, &msg);
    inst->phase = GR_STEP;
    return GR_OK;
}

GrStatus gr_do_step(GrInstance *inst, const char *fn, double t, double h)
{
    GrMsg msg;
    const double scale = fabs(inst->time) > 1.0 ? fabs(inst->time) : 1.0;
    if (require_phase(inst, fn, GR_STEP) != GR_OK)
        return GR_ERROR;
    if (!(isfinite(h) && h > 0.0))
        return gr_error(inst, "%s: communicationStepSize must be finite and > 0, got %.17g", fn, h);
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * scale)
        return gr_error(inst, "%s: currentCommunicationPoint %.17g is not the FMU's time %.17g "
                        "(roll back with set FMU state)", fn, t, inst->time);
    if (inst->block->step(inst->model, t, h, &msg) != GR_OK)
        return fail(inst, fn, t, &msg);
    inst->time = t + h;
    return GR_OK;
}

GrStatus gr_terminate(GrInstance *inst, const char *fn)
{
    if (require_phase(inst, fn, GR_STEP | GR_FAILED) != GR_OK)
        return GR_ERROR;
    inst->phase = GR_TERMINATED;
    return GR_OK;
}

GrStatus gr_reset(GrInstance *inst)
{
    inst->block->reset(inst->model);
    inst->phase = GR_INSTANTIATED;
    inst->experiment = 0;
    inst->start_time = inst->time = 0.0;
    return GR_OK;
}

GrStatus gr_set_debug_logging(GrInstance *inst, const char *fn, size_t n, const char *const categories[])
{
    size_t i;
    if (n > 0 && categories == NULL)
        return gr_error(inst, "%s: categories is NULL for nCategories = %lu", fn, (unsigned long)n);
    for (i = 0; i < n; i++)
        if (categories[i] == NULL || strcmp(categories[i], GR_LOG_CATEGORY) != 0)
            return gr_error(inst, "%s: unknown log category '%s' (this FMU has only " GR_LOG_CATEGORY
                            ", whose messages it always reports)", fn, categories[i] ? categories[i] : "(NULL)");
    return GR_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* values                                                                                      */
/* ------------------------------------------------------------------------------------------ */
static const char *type_name(GrType type)
{
    switch (type) {
    case GR_REAL: return "Real (Float64)";
    case GR_INTEGER: return "Integer (Int32)";
    default: return "Boolean";
    }
}

static const GrVariable *lookup(const GrInstance *inst, uint32_t vr)
{
    if (vr == 0)
        return inst->host.fmi_version == 3 ? &TIME_VARIABLE : NULL;
    return vr <= inst->n_vars ? &inst->vars[vr - 1] : NULL;
}

/* The variable vr of `type`, or NULL with the logged error. */
static const GrVariable *typed(const GrInstance *inst, const char *fn, GrType type, uint32_t vr)
{
    const GrVariable *var = lookup(inst, vr);
    if (var == NULL)
        gr_error(inst, "%s: unknown value reference %lu", fn, (unsigned long)vr);
    else if (var->type != type)
        gr_error(inst, "%s: value reference %lu ('%s') is a %s variable, not %s", fn, (unsigned long)vr, var->name,
                 type_name(var->type), type_name(type));
    else
        return var;
    return NULL;
}

/* GR_OK if var may be set with `value` in the current state, else the logged error. */
static GrStatus settable(const GrInstance *inst, const char *fn, const GrVariable *var, double value)
{
    switch (var->causality) {
    case GR_INPUT:
        if (require_phase(inst, fn, GR_INSTANTIATED | GR_INITIALIZATION | GR_STEP) != GR_OK)
            return GR_ERROR;
        break;
    case GR_PARAMETER:
        if (var->variability == GR_FIXED && inst->phase == GR_STEP)
            return gr_error(inst, "%s: '%s' is a fixed parameter: it can be set only before ExitInitializationMode",
                            fn, var->name);
        if (require_phase(inst, fn, GR_INSTANTIATED | GR_INITIALIZATION | GR_STEP) != GR_OK)
            return GR_ERROR;
        break;
    case GR_CALCULATED_PARAMETER:
        return gr_error(inst, "%s: '%s' is a calculated parameter: it cannot be set", fn, var->name);
    case GR_OUTPUT:
        return gr_error(inst, "%s: '%s' is an output: it cannot be set", fn, var->name);
    default:
        return gr_error(inst, "%s: '%s' is the independent variable: it cannot be set", fn, var->name);
    }
    if (!isfinite(value))
        return gr_error(inst, "%s: '%s' must be finite, got %.17g", fn, var->name, value);
    return GR_OK;
}

/* Element i of a value array; float64 arrays read directly (the common case). */
static double value_at(GrRead *read, const void *values, size_t i)
{
    return read == gr_read_double ? ((const double *)values)[i] : read(values, i);
}

static void put_value(GrWrite *write, void *values, size_t i, double value)
{
    if (write == gr_write_double)
        ((double *)values)[i] = value;
    else
        write(values, i, value);
}

/* 1 if vr is an input of `type` that may be set now to `value`: the common case of gr_set, checked inline. */
static int plain_input(const GrInstance *inst, GrType type, uint32_t vr, double value)
{
    return vr - 1u < inst->n_vars && inst->kind[vr - 1u] == KIND(type, GR_INPUT) &&
           (inst->phase & (GR_INSTANTIATED | GR_INITIALIZATION | GR_STEP)) && isfinite(value);
}

/* 1 if every vr[i] is a float64 input that may be set now to the finite x[i]: the common case of gr_set, checked
 * without a branch per value (an out-of-range vr reads kind[0] and is refused by the range test). */
static int plain_float64_inputs(const GrInstance *inst, const uint32_t vr[], size_t n, const double *x)
{
    const unsigned char want = KIND(GR_REAL, GR_INPUT);
    unsigned bad = (inst->phase & (GR_INSTANTIATED | GR_INITIALIZATION | GR_STEP)) == 0;
    size_t i;
    for (i = 0; i < n; i++) {
        const uint32_t k = vr[i] - 1u;
        const int inside = k < inst->n_vars;
        bad |= (unsigned)!inside | (unsigned)(inst->kind[inside ? k : 0] != want) | (unsigned)!(fabs(x[i]) <= DBL_MAX);
    }
    return !bad;
}

GrStatus gr_set(GrInstance *inst, const char *fn, GrType type, const uint32_t vr[], size_t n, const void *values,
                GrRead *read)
{
    size_t i;
    if (n > 0 && (vr == NULL || values == NULL))
        return gr_error(inst, "%s: NULL value reference or value array for %lu values", fn, (unsigned long)n);
    if (read == gr_read_double && type == GR_REAL && plain_float64_inputs(inst, vr, n, (const double *)values)) {
        inst->block->set(inst->model, vr, n, (const double *)values);
        return GR_OK;
    }
    for (i = 0; i < n; i++) {  /* all checked first: a rejected call has no effect */
        const double value = value_at(read, values, i);
        if (!plain_input(inst, type, vr[i], value)) {   /* the full checks, with the reason */
            const GrVariable *var = typed(inst, fn, type, vr[i]);
            if (var == NULL || settable(inst, fn, var, value) != GR_OK)
                return GR_ERROR;
        }
    }
    if (read == gr_read_double) {            /* float64 values in one call */
        inst->block->set(inst->model, vr, n, (const double *)values);
        return GR_OK;
    }
    for (i = 0; i < n; i++) {
        const double value = read(values, i);
        inst->block->set(inst->model, &vr[i], 1, &value);
    }
    return GR_OK;
}

GrStatus gr_get(GrInstance *inst, const char *fn, GrType type, const uint32_t vr[], size_t n, void *values,
                GrWrite *write)
{
    size_t i, j;
    GrStatus status = GR_OK;
    if (require_phase(inst, fn, GR_INITIALIZATION | GR_STEP | GR_TERMINATED | GR_FAILED) != GR_OK)
        return GR_ERROR;
    if (n > 0 && (vr == NULL || values == NULL))
        return gr_error(inst, "%s: NULL value reference or value array for %lu values", fn, (unsigned long)n);
    for (i = 0; i < n; i++)    /* a variable of the table of that type, else the full check */
        if (!(vr[i] - 1u < inst->n_vars && inst->kind[vr[i] - 1u] >> 4 == type) && typed(inst, fn, type, vr[i]) == NULL)
            return GR_ERROR;
    for (i = 0; i < n; i = j) {   /* all values written; the first non-finite one is reported */
        double value;
        GrMsg msg;
        for (j = i; write == gr_write_double && j < n && vr[j] != 0; j++)
            ;                    /* a run of float64 values of the core, read in one call */
        if (j > i) {
            if (inst->block->get(inst->model, inst->time, &vr[i], j - i, (double *)values + i, &msg) != GR_OK &&
                status == GR_OK)
                status = gr_error(inst, "%s: %s", fn, msg.text);
            continue;
        }
        j = i + 1;
        if (vr[i] == 0)          /* FMI 3's time, the only variable at 0 */
            value = inst->time;
        else if (inst->block->get(inst->model, inst->time, &vr[i], 1, &value, &msg) != GR_OK && status == GR_OK)
            status = gr_error(inst, "%s: %s", fn, msg.text);
        put_value(write, values, i, value);
    }
    return status;
}

GrStatus gr_no_variables(GrInstance *inst, const char *fn, const char *type_name_, const uint32_t vr[], size_t n)
{
    const GrVariable *var;
    if (n == 0)
        return GR_OK;
    if (vr == NULL)
        return gr_error(inst, "%s: NULL value reference array for %lu values", fn, (unsigned long)n);
    var = lookup(inst, vr[0]);
    if (var == NULL)
        return gr_error(inst, "%s: unknown value reference %lu", fn, (unsigned long)vr[0]);
    return gr_error(inst, "%s: value reference %lu ('%s') is a %s variable, not %s", fn, (unsigned long)vr[0],
                    var->name, type_name(var->type), type_name_);
}

GrStatus gr_unsupported(GrInstance *inst, const char *fn, const char *why)
{
    return gr_error(inst, "%s: not supported by this FMU (%s)", fn, why);
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                   */
/* ------------------------------------------------------------------------------------------ */
static size_t state_bytes(const GrInstance *inst)
{
    return STATE_HEADER_SIZE + inst->block->state_size(inst->model) + GR_SHA256_SIZE;
}

/* The state handle or NULL with the logged error. */
static const GrState *handle(const GrInstance *inst, const char *fn, const void *state)
{
    const GrState *s = (const GrState *)state;
    if (s == NULL || s->tag != STATE_TAG) {
        gr_error(inst, "%s: the FMU state is NULL or was not made by this FMU", fn);
        return NULL;
    }
    return s;
}

/* GR_OK if bytes are a state of this instance (gustrom_runtime.h), else the logged error. */
static GrStatus check_state(const GrInstance *inst, const char *fn, const unsigned char *bytes, size_t size)
{
    unsigned char digest[GR_SHA256_SIZE];
    uint32_t phase;
    if (size < STATE_HEADER_SIZE + GR_SHA256_SIZE || memcmp(bytes, STATE_MAGIC, sizeof STATE_MAGIC) != 0)
        return gr_error(inst, "%s: not a serialised gustrom FMU state (%lu bytes)", fn, (unsigned long)size);
    if (gr_le_u32(bytes + 8) != GR_STATE_VERSION)
        return gr_error(inst, "%s: FMU state format version %lu, this FMU reads version %u", fn,
                        (unsigned long)gr_le_u32(bytes + 8), GR_STATE_VERSION);
    if (memcmp(bytes + 16, inst->token, GR_TOKEN_SIZE) != 0)
        return gr_error(inst, "%s: the FMU state belongs to the FMU %.38s, this one is %s", fn,
                        (const char *)bytes + 16, inst->token);
    if (size != state_bytes(inst) || le_u64(bytes + 80) != (uint64_t)inst->block->state_size(inst->model))
        return gr_error(inst, "%s: the FMU state has %lu bytes, this FMU's have %lu", fn, (unsigned long)size,
                        (unsigned long)state_bytes(inst));
    gr_sha256(bytes, size - GR_SHA256_SIZE, digest);
    if (memcmp(digest, bytes + size - GR_SHA256_SIZE, GR_SHA256_SIZE) != 0)
        return gr_error(inst, "%s: the FMU state is damaged (SHA-256 mismatch)", fn);
    phase = gr_le_u32(bytes + 12);
    if (phase != GR_INSTANTIATED && phase != GR_INITIALIZATION && phase != GR_STEP && phase != GR_TERMINATED)
        return gr_error(inst, "%s: the FMU state has an invalid phase %lu", fn, (unsigned long)phase);
    return GR_OK;
}

/* *state reused (a handle of this FMU, of this size) or a new handle; NULL with the logged error. */
static GrState *state_buffer(const GrInstance *inst, const char *fn, void **state, size_t size)
{
    GrState *s;
    if (state == NULL) {
        gr_error(inst, "%s: FMUstate pointer is NULL", fn);
        return NULL;
    }
    s = (GrState *)*state;
    if (s != NULL) {
        if (handle(inst, fn, s) == NULL)
            return NULL;
        if (s->size == size)
            return s;
        gr_error(inst, "%s: the FMU state to overwrite has %lu bytes, not %lu", fn, (unsigned long)s->size,
                 (unsigned long)size);
        return NULL;
    }
    s = (GrState *)malloc(sizeof *s + size);
    if (s == NULL) {
        gr_error(inst, "%s: out of memory", fn);
        return NULL;
    }
    s->tag = STATE_TAG;
    s->size = size;
    return s;
}

GrStatus gr_get_state(GrInstance *inst, const char *fn, void **state)
{
    const size_t size = state_bytes(inst);
    GrState *s;
    unsigned char *b;
    if (require_phase(inst, fn, GR_INSTANTIATED | GR_INITIALIZATION | GR_STEP | GR_TERMINATED) != GR_OK)
        return GR_ERROR;
    s = state_buffer(inst, fn, state, size);
    if (s == NULL)
        return GR_ERROR;
    b = s->bytes;
    memset(b, 0, STATE_HEADER_SIZE);
    memcpy(b, STATE_MAGIC, sizeof STATE_MAGIC);
    put_u32(b + 8, GR_STATE_VERSION);
    put_u32(b + 12, (uint32_t)inst->phase);
    memcpy(b + 16, inst->token, GR_TOKEN_SIZE);
    put_f64(b + 56, inst->time);
    put_f64(b + 64, inst->start_time);
    put_u32(b + 72, (uint32_t)inst->experiment);
    put_u64(b + 80, (uint64_t)inst->block->state_size(inst->model));
    inst->block->save(inst->model, b + STATE_HEADER_SIZE);
    gr_sha256(b, size - GR_SHA256_SIZE, b + size - GR_SHA256_SIZE);
    *state = s;
    return GR_OK;
}

GrStatus gr_set_state(GrInstance *inst, const char *fn, const void *state)
{
    const GrState *s = handle(inst, fn, state);
    if (s == NULL || check_state(inst, fn, s->bytes, s->size) != GR_OK)
        return GR_ERROR;
    inst->phase = (GrPhase)gr_le_u32(s->bytes + 12);
    inst->time = gr_le_f64(s->bytes + 56);
    inst->start_time = gr_le_f64(s->bytes + 64);
    inst->experiment = gr_le_u32(s->bytes + 72) != 0;
    inst->block->load(inst->model, s->bytes + STATE_HEADER_SIZE);
    return GR_OK;
}

GrStatus gr_free_state(GrInstance *inst, const char *fn, void **state)
{
    if (state == NULL)
        return gr_error(inst, "%s: FMUstate pointer is NULL", fn);
    if (*state == NULL)
        return GR_OK;
    if (handle(inst, fn, *state) == NULL)
        return GR_ERROR;
    ((GrState *)*state)->tag = 0;
    free(*state);
    *state = NULL;
    return GR_OK;
}

GrStatus gr_state_size(GrInstance *inst, const char *fn, const void *state, size_t *size)
{
    const GrState *s = handle(inst, fn, state);
    if (s == NULL)
        return GR_ERROR;
    if (size == NULL)
        return gr_error(inst, "%s: size pointer is NULL", fn);
    *size = s->size;
    return GR_OK;
}

GrStatus gr_serialize(GrInstance *inst, const char *fn, const void *state, unsigned char *bytes, size_t size)
{
    const GrState *s = handle(inst, fn, state);
    if (s == NULL)
        return GR_ERROR;
    if (bytes == NULL || size < s->size)
        return gr_error(inst, "%s: the buffer (%lu bytes) cannot hold the FMU state (%lu bytes)", fn,
                        (unsigned long)size, (unsigned long)s->size);
    memcpy(bytes, s->bytes, s->size);
    return GR_OK;
}

GrStatus gr_deserialize(GrInstance *inst, const char *fn, const unsigned char *bytes, size_t size, void **state)
{
    GrState *s;
    if (bytes == NULL)
        return gr_error(inst, "%s: the serialised state is NULL", fn);
    if (check_state(inst, fn, bytes, size) != GR_OK)
        return GR_ERROR;
    s = state_buffer(inst, fn, state, size);
    if (s == NULL)
        return GR_ERROR;
    memcpy(s->bytes, bytes, size);
    *state = s;
    return GR_OK;
}
