/* fmu_model.h -- interface between the generic FMI 2.0 layer (fmi2_layer.c)
 * and one model file. Written by the hsvcs native FMU generator
 * (hsvcs.native.generator); the project's own code.
 *
 * The model keeps all of its run-time data in one plain struct (no pointers),
 * so the layer copies it for fmi2GetFMUstate and serializes it byte-wise. A
 * separate, non-state work area (model_work_size() bytes) holds scratch
 * memory the model may overwrite at any call, and a cache area
 * (model_cache_size() bytes, zeroed at instantiation) holds values of pure
 * functions of their keys (matrices of a flight condition), which is why it is
 * not part of the FMU state. */
#ifndef HSVN_FMU_MODEL_H
#define HSVN_FMU_MODEL_H

#include <stddef.h>
#include <stdint.h>
#include "fmi2Functions.h"
#include "model_config.h"   /* generated: MODEL_GUID, MODEL_NX, ... */

typedef enum {
    PHASE_INSTANTIATED, PHASE_INIT, PHASE_STEP, PHASE_EVENT, PHASE_CONT,
    PHASE_TERMINATED, PHASE_ERROR
} Phase;

/* Instance.magic while the instance lives (cleared by fmi2FreeInstance) */
#define INSTANCE_MAGIC 0x48535643u   /* "HSVC" */

typedef struct Instance {
    uint32_t magic;
    struct Instance *next_live;   /* the list of live instances (fmi2_layer.c) */
    char name[256];
    fmi2Type type;
    fmi2CallbackFunctions cb;
    fmi2Boolean logging_on;
    Phase phase;
    double time;
    void *model;       /* model_size() bytes: the whole FMU state besides time */
    void *work;        /* model_work_size() bytes of scratch */
    void *cache;       /* model_cache_size() bytes: keyed values, not state */
} Instance;

/* The FMU state (fmi2GetFMUstate) and its serialized form: this header, then
 * model_size() bytes of the model struct. checksum is the 64-bit FNV-1a hash
 * of every byte of header and body except the checksum field itself. No
 * padding: 8 + 64 + 8 + 4 + 4 + 8 + 8 = 104 bytes. */
typedef struct {
    char magic[8];           /* STATE_MAGIC, not terminated */
    char guid[64];           /* MODEL_GUID, zero-padded */
    double time;
    int32_t phase;           /* a Phase */
    int32_t type;            /* the fmi2Type of the instance that wrote it */
    uint64_t size;           /* model_size() */
    uint64_t checksum;
} StateHeader;

/* the checksum of size bytes of a state (header + body), and its sealing
 * (the checksum written into the header); size >= sizeof(StateHeader) */
uint64_t fmu_state_checksum(const void *state, size_t size);
void fmu_state_seal(void *state, size_t size);

/* logging (fmi2_layer.c): printf-style; '%' in the result is escaped for the
 * host's logger, which treats the message as a format string */
void fmu_log(const Instance *I, fmi2Status status, const char *category, const char *fmt, ...);
/* Python repr() of a double (shortest round-trip), into buf (>= 32 bytes) */
const char *fmu_repr(double v, char *buf);
/* Python repr() of a str (quoted, escaped) into buf of len bytes (truncated) */
const char *fmu_str_repr(const char *s, char *buf, size_t len);

/* model file */
size_t model_size(void);
size_t model_work_size(void);
size_t model_cache_size(void);
void model_reset(Instance *I);                      /* start values */
/* 0 if the model struct at state (model_size() bytes, from outside: a
 * deserialized or host-held FMU state) is one this model can have written;
 * else nonzero and why (a sentence naming the field and its allowed values) */
int model_check_state(const void *state, char *why, size_t len);
fmi2Status model_exit_init(Instance *I);
fmi2Status model_get_real(Instance *I, fmi2ValueReference vr, fmi2Real *v);
fmi2Status model_set_real(Instance *I, fmi2ValueReference vr, fmi2Real v);
fmi2Status model_get_integer(Instance *I, fmi2ValueReference vr, fmi2Integer *v);
fmi2Status model_set_integer(Instance *I, fmi2ValueReference vr, fmi2Integer v);
fmi2Status model_get_boolean(Instance *I, fmi2ValueReference vr, fmi2Boolean *v);
fmi2Status model_set_boolean(Instance *I, fmi2ValueReference vr, fmi2Boolean v);
fmi2Status model_get_string(Instance *I, fmi2ValueReference vr, fmi2String *v);
fmi2Status model_set_string(Instance *I, fmi2ValueReference vr, fmi2String v);
fmi2Status model_do_step(Instance *I, double t, double h);
fmi2Status model_get_states(Instance *I, double *x, size_t nx);
fmi2Status model_set_states(Instance *I, const double *x, size_t nx);
fmi2Status model_derivatives(Instance *I, double *dx, size_t nx);
fmi2Status model_nominals(Instance *I, double *x, size_t nx);
fmi2Status model_directional(Instance *I, const fmi2ValueReference unknown[], size_t nu,
                             const fmi2ValueReference known[], size_t nk,
                             const double dv_known[], double dv_unknown[]);

#endif
