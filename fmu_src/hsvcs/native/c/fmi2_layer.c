/* fmi2_layer.c -- generic FMI 2.0 layer (Model Exchange and Co-Simulation)
 * over one model file (fmu_model.h). Written by the hsvcs native FMU
 * generator (hsvcs.native.generator); the project's own code, plain C99.
 *
 * Logging: messages with status fmi2Warning, fmi2Error and fmi2Fatal are
 * always passed to the logger (FMI 2.0 section 2.1.3: with these statuses
 * "function logger was called" and the message is expected to be shown);
 * fmi2OK (information) messages only when logging is on.
 *
 * Robustness (docs/native_fmu.md, "Robustness"):
 *  - every call checks the FMI 2.0 state machine (the phase and the fmuType
 *    of the instance): a call it forbids is fmi2Error with a message;
 *  - an FMU state coming back from the host (fmi2SetFMUstate,
 *    fmi2DeSerializeFMUstate) is checked: size, magic, GUID, the checksum of
 *    all its bytes (64-bit FNV-1a), the phase and type, then field by field
 *    by the model (model_check_state); a state that fails is fmi2Error and the
 *    instance keeps its state;
 *  - the live instances are kept in a list (under a lock), so a second
 *    fmi2FreeInstance of the same pointer is detected without reading it and
 *    does nothing. Any other call on a freed instance is a use after free
 *    that no library can make safe; the magic word cleared on free catches
 *    such a call only while the memory has not been reused. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmu_model.h"

#if defined(_WIN32)
#include <windows.h>
static SRWLOCK live_lock = SRWLOCK_INIT;
#define LIVE_LOCK() AcquireSRWLockExclusive(&live_lock)
#define LIVE_UNLOCK() ReleaseSRWLockExclusive(&live_lock)
#else
#include <pthread.h>
static pthread_mutex_t live_lock = PTHREAD_MUTEX_INITIALIZER;
#define LIVE_LOCK() pthread_mutex_lock(&live_lock)
#define LIVE_UNLOCK() pthread_mutex_unlock(&live_lock)
#endif
static Instance *live_head = NULL;

#define STATE_MAGIC "hsvnst04"  /* 04: the held condition's alpha (Model.held[3]) */

/* ------------------------------------------------------------------ logging */

void fmu_log(const Instance *I, fmi2Status status, const char *category, const char *fmt, ...) {
    char msg[4096], esc[8192];
    va_list ap;
    size_t i, j = 0;
    if (!I || !I->cb.logger) return;
    if (status == fmi2OK && !I->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (i = 0; msg[i] && j + 2 < sizeof esc; i++) {
        if (msg[i] == '%') esc[j++] = '%';
        esc[j++] = msg[i];
    }
    esc[j] = '\0';
    I->cb.logger(I->cb.componentEnvironment, I->name, status, category, esc);
}

/* Python's repr(float): the shortest of %.1e .. %.17e that reads back
 * exactly, written in fixed notation for 1e-4 <= |v| < 1e16 and as
 * d.ddde+XX otherwise, with ".0" on integral fixed values. */
const char *fmu_repr(double v, char *buf) {
    char sci[40], digits[24];
    int p, exp10, nd, k, pos = 0;
    if (v != v) { strcpy(buf, "nan"); return buf; }
    if (v > 1.7976931348623157e308) { strcpy(buf, "inf"); return buf; }
    if (v < -1.7976931348623157e308) { strcpy(buf, "-inf"); return buf; }
    if (v == 0.0) { strcpy(buf, (1.0 / v < 0) ? "-0.0" : "0.0"); return buf; }
    for (p = 0; p < 17; p++) {
        snprintf(sci, sizeof sci, "%.*e", p, v);
        if (strtod(sci, NULL) == v) break;
    }
    /* sci = [-]d[.ddd]e[+-]XX */
    nd = 0;
    for (k = 0; sci[k] && sci[k] != 'e'; k++)
        if (sci[k] >= '0' && sci[k] <= '9') digits[nd++] = sci[k];
    digits[nd] = '\0';
    exp10 = atoi(sci + k + 1);
    while (nd > 1 && digits[nd - 1] == '0') digits[--nd] = '\0';
    if (v < 0) buf[pos++] = '-';
    if (exp10 >= -5 + 1 && exp10 < 16) {
        if (exp10 < 0) {
            buf[pos++] = '0'; buf[pos++] = '.';
            for (k = 0; k < -exp10 - 1; k++) buf[pos++] = '0';
            for (k = 0; k < nd; k++) buf[pos++] = digits[k];
        } else {
            for (k = 0; k <= exp10; k++) buf[pos++] = k < nd ? digits[k] : '0';
            buf[pos++] = '.';
            if (nd > exp10 + 1) for (k = exp10 + 1; k < nd; k++) buf[pos++] = digits[k];
            else buf[pos++] = '0';
        }
        buf[pos] = '\0';
    } else {
        buf[pos++] = digits[0];
        if (nd > 1) { buf[pos++] = '.'; for (k = 1; k < nd; k++) buf[pos++] = digits[k]; }
        snprintf(buf + pos, 16, "e%c%02d", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
    }
    return buf;
}

/* Python's repr(str): single quotes unless the text has a ' and no ", then
 * double quotes; backslash, the quote, \t \n \r escaped, other control
 * characters as \xNN; other bytes (UTF-8) as they are. */
const char *fmu_str_repr(const char *s, char *buf, size_t len) {
    const char q = (strchr(s, '\'') && !strchr(s, '"')) ? '"' : '\'';
    size_t j = 0;
    if (len < 8) { if (len) buf[0] = '\0'; return buf; }
    buf[j++] = q;
    for (; *s && j + 6 < len; s++) {
        const unsigned char ch = (unsigned char)*s;
        if (ch == '\\' || ch == (unsigned char)q) { buf[j++] = '\\'; buf[j++] = (char)ch; }
        else if (ch == '\n') { buf[j++] = '\\'; buf[j++] = 'n'; }
        else if (ch == '\r') { buf[j++] = '\\'; buf[j++] = 'r'; }
        else if (ch == '\t') { buf[j++] = '\\'; buf[j++] = 't'; }
        else if (ch < 0x20 || ch == 0x7f) j += (size_t)snprintf(buf + j, len - j, "\\x%02x", ch);
        else buf[j++] = (char)ch;
    }
    buf[j++] = q;
    buf[j] = '\0';
    return buf;
}

/* ------------------------------------------------------------- the layer */

#define INST(c) ((Instance *)(c))
/* a NULL or not-live (magic cleared) instance: fmi2Error, nothing can be logged */
#define CHECK_INST(c, fn) do { if (!(c) || INST(c)->magic != INSTANCE_MAGIC) return fmi2Error; } while (0)

#define PH(p) (1u << (p))
#define PH_ANY 0xffffffffu
#define PH_SETTABLE (PH(PHASE_INSTANTIATED) | PH(PHASE_INIT) | PH(PHASE_STEP) | PH(PHASE_EVENT) | PH(PHASE_CONT))
#define PH_RUNNING (PH(PHASE_INIT) | PH(PHASE_STEP) | PH(PHASE_EVENT) | PH(PHASE_CONT) | PH(PHASE_TERMINATED))

static const char *phase_name(int p) {
    static const char *const NAMES[] = {"instantiated", "initialization mode", "step mode (slaveInitialized)",
                                        "event mode", "continuous-time mode", "terminated", "error"};
    return p >= 0 && p <= PHASE_ERROR ? NAMES[p] : "unknown";
}

/* 1 if fn may be called: the instance is of type (ME 0, CS 1, either -1) and
 * in one of the phases of the mask; else logs why and returns 0 */
static int allowed(Instance *I, const char *fn, int type, unsigned mask) {
    if (type >= 0 && (int)I->type != type) {
        fmu_log(I, fmi2Error, "logStatusError", "%s is a %s function; this instance was instantiated for %s",
                fn, type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation",
                I->type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
        return 0;
    }
    if (!(mask & PH(I->phase))) {
        fmu_log(I, fmi2Error, "logStatusError", "%s is not allowed in %s (FMI 2.0 state machine)", fn,
                phase_name((int)I->phase));
        return 0;
    }
    return 1;
}

#define ALLOW(c, fn, type, mask) do { CHECK_INST(c, fn); if (!allowed(INST(c), fn, type, mask)) return fmi2Error; } while (0)

static int finite_(double v) { return fabs(v) <= 1.7976931348623157e308; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories; (void)categories;
    CHECK_INST(c, "fmi2SetDebugLogging");
    INST(c)->logging_on = loggingOn;
    return fmi2OK;
}

static void instantiate_error(const fmi2CallbackFunctions *f, fmi2String name, const char *msg) {
    f->logger(f->componentEnvironment, name ? name : "", fmi2Error, "logStatusError", msg);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *I;
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (!instanceName || !instanceName[0]) {
        instantiate_error(functions, instanceName, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        instantiate_error(functions, instanceName,
                          "fmi2Instantiate: fmuType must be fmi2ModelExchange (0) or fmi2CoSimulation (1)");
        return NULL;
    }
    I = (Instance *)calloc(1, sizeof(Instance));
    if (!I) return NULL;
    I->cb = *functions;
    I->logging_on = loggingOn;
    I->type = fmuType;
    snprintf(I->name, sizeof I->name, "%s", instanceName);
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        fmu_log(I, fmi2Error, "logStatusError",
                "fmi2Instantiate: GUID '%s' does not match this FMU's '%s' (wrong modelDescription.xml?)",
                fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        free(I);
        return NULL;
    }
    I->model = calloc(1, model_size());
    I->work = calloc(1, model_work_size() ? model_work_size() : 1);
    I->cache = calloc(1, model_cache_size() ? model_cache_size() : 1);
    if (!I->model || !I->work || !I->cache) {
        free(I->model); free(I->work); free(I->cache); free(I);
        return NULL;
    }
    I->phase = PHASE_INSTANTIATED;
    model_reset(I);
    I->magic = INSTANCE_MAGIC;
    LIVE_LOCK();
    I->next_live = live_head;
    live_head = I;
    LIVE_UNLOCK();
    return (fmi2Component)I;
}

/* A pointer that is not a live instance (freed before, or never one) is not
 * read at all: a second fmi2FreeInstance does nothing. */
void fmi2FreeInstance(fmi2Component c) {
    Instance **p, *I = NULL;
    if (!c) return;
    LIVE_LOCK();
    for (p = &live_head; *p; p = &(*p)->next_live)
        if (*p == (Instance *)c) { I = *p; *p = I->next_live; break; }
    LIVE_UNLOCK();
    if (!I) return;
    I->magic = 0;
    free(I->model);
    free(I->work);
    free(I->cache);
    free(I);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    char r[40];
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ALLOW(c, "fmi2SetupExperiment", -1, PH(PHASE_INSTANTIATED));
    if (!finite_(startTime)) {
        fmu_log(INST(c), fmi2Error, "logStatusError", "fmi2SetupExperiment: startTime = %s s is not finite",
                fmu_repr(startTime, r));
        return fmi2Error;
    }
    INST(c)->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ALLOW(c, "fmi2EnterInitializationMode", -1, PH(PHASE_INSTANTIATED));
    INST(c)->phase = PHASE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fmi2Status s;
    ALLOW(c, "fmi2ExitInitializationMode", -1, PH(PHASE_INIT));
    s = model_exit_init(INST(c));
    INST(c)->phase = INST(c)->type == fmi2ModelExchange ? PHASE_EVENT : PHASE_STEP;
    return s;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ALLOW(c, "fmi2Terminate", -1, PH(PHASE_STEP) | PH(PHASE_EVENT) | PH(PHASE_CONT));
    INST(c)->phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    CHECK_INST(c, "fmi2Reset");
    INST(c)->phase = PHASE_INSTANTIATED;
    INST(c)->time = 0.0;
    model_reset(INST(c));
    return fmi2OK;
}

/* ------------------------------------------------------ variable access */

#define GETSET(T, NAME, FN)                                                              \
    fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                             T value[]) {                                                \
        size_t i; fmi2Status s = fmi2OK, r;                                              \
        CHECK_INST(c, "fmi2Get" #NAME);                                                  \
        if (nvr && (!vr || !value)) return fmi2Error;                                    \
        for (i = 0; i < nvr; i++) { r = model_get_##FN(INST(c), vr[i], &value[i]); if (r > s) s = r; } \
        return s;                                                                        \
    }                                                                                    \
    fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                             const T value[]) {                                          \
        size_t i; fmi2Status s = fmi2OK, r;                                              \
        ALLOW(c, "fmi2Set" #NAME, -1, PH_SETTABLE);                                      \
        if (nvr && (!vr || !value)) return fmi2Error;                                    \
        for (i = 0; i < nvr; i++) { r = model_set_##FN(INST(c), vr[i], value[i]); if (r > s) s = r; } \
        return s;                                                                        \
    }

GETSET(fmi2Real, Real, real)
GETSET(fmi2Integer, Integer, integer)
GETSET(fmi2Boolean, Boolean, boolean)
GETSET(fmi2String, String, string)

/* ------------------------------------------------------------- FMU state */

#define STATE_SIZE (sizeof(StateHeader) + model_size())

uint64_t fmu_state_checksum(const void *state, size_t size) {
    const unsigned char *b = (const unsigned char *)state;
    const size_t skip = offsetof(StateHeader, checksum);
    uint64_t h = 14695981039346656037ULL;           /* FNV-1a, 64 bit */
    size_t i;
    for (i = 0; i < size; i++) {
        if (i >= skip && i < skip + sizeof(uint64_t)) continue;
        h ^= b[i];
        h *= 1099511628211ULL;
    }
    return h;
}

void fmu_state_seal(void *state, size_t size) {
    StateHeader h;
    if (size < sizeof h) return;
    memcpy(&h, state, sizeof h);
    h.checksum = fmu_state_checksum(state, size);
    memcpy(state, &h, sizeof h);
}

/* 1 and the format (8 characters and NUL in fmt) if the bytes at state begin with the
 * magic of another version of this state format (hsvnst and two digits); else 0 */
static int other_format(const void *state, size_t size, char fmt[9]) {
    const unsigned char *p = (const unsigned char *)state;
    if (!state || size < 8 || memcmp(p, STATE_MAGIC, 6) != 0 || memcmp(p, STATE_MAGIC, 8) == 0) return 0;
    if (p[6] < '0' || p[6] > '9' || p[7] < '0' || p[7] > '9') return 0;
    memcpy(fmt, p, 8);
    fmt[8] = '\0';
    return 1;
}

/* 0 if the size bytes at state are a state of this FMU for instance I; else
 * logs why (prefixed by fn) and returns nonzero. Reads at most size bytes. */
static int state_error(Instance *I, const char *fn, const void *state, size_t size) {
    StateHeader h;
    char guid[sizeof h.guid], why[512], fmt[9];
    if (other_format(state, size, fmt)) {
        fmu_log(I, fmi2Error, "logStatusError",
                "%s: the state is of format %s, this FMU reads format %s only (another layout, written "
                "by another version of the FMU); the previous state is kept", fn, fmt, STATE_MAGIC);
        return 1;
    }
    if (!state || size != STATE_SIZE) {
        fmu_log(I, fmi2Error, "logStatusError",
                "%s: %lu bytes are not a state of this FMU (%lu expected); the previous state is kept", fn,
                (unsigned long)size, (unsigned long)STATE_SIZE);
        return 1;
    }
    memcpy(&h, state, sizeof h);
    memset(guid, 0, sizeof guid);
    snprintf(guid, sizeof guid, "%s", MODEL_GUID);
    if (memcmp(h.magic, STATE_MAGIC, 8) != 0 || memcmp(h.guid, guid, sizeof guid) != 0
        || h.size != model_size()) {
        fmu_log(I, fmi2Error, "logStatusError",
                "%s: not a state of this FMU (format %s, GUID %s); the previous state is kept", fn, STATE_MAGIC,
                MODEL_GUID);
        return 1;
    }
    if (h.checksum != fmu_state_checksum(state, size)) {
        fmu_log(I, fmi2Error, "logStatusError",
                "%s: the state's checksum does not match its bytes (corrupted in storage or transfer); "
                "the previous state is kept", fn);
        return 1;
    }
    if (h.type != (int32_t)I->type) {
        fmu_log(I, fmi2Error, "logStatusError",
                "%s: the state was written by a %s instance, this one is %s; the previous state is kept", fn,
                h.type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation",
                I->type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
        return 1;
    }
    if (h.phase < PHASE_INSTANTIATED || h.phase > PHASE_TERMINATED
        || (I->type == fmi2CoSimulation && (h.phase == PHASE_EVENT || h.phase == PHASE_CONT))
        || (I->type == fmi2ModelExchange && h.phase == PHASE_STEP)) {
        fmu_log(I, fmi2Error, "logStatusError", "%s: phase %d is not a phase of a %s instance; the previous "
                "state is kept", fn, (int)h.phase, I->type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
        return 1;
    }
    if (!finite_(h.time)) {
        char r[40];
        fmu_log(I, fmi2Error, "logStatusError", "%s: time = %s s is not finite; the previous state is kept", fn,
                fmu_repr(h.time, r));
        return 1;
    }
    why[0] = '\0';
    if (model_check_state((const char *)state + sizeof h, why, sizeof why) != 0) {
        fmu_log(I, fmi2Error, "logStatusError", "%s: %s; the previous state is kept", fn, why);
        return 1;
    }
    return 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    StateHeader h;
    unsigned char *p;
    CHECK_INST(c, "fmi2GetFMUstate");
    if (!FMUstate) return fmi2Error;
    p = (unsigned char *)(*FMUstate ? *FMUstate : malloc(STATE_SIZE));
    if (!p) return fmi2Error;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, STATE_MAGIC, 8);
    snprintf(h.guid, sizeof h.guid, "%s", MODEL_GUID);
    h.time = INST(c)->time;
    h.phase = (int32_t)INST(c)->phase;
    h.type = (int32_t)INST(c)->type;
    h.size = model_size();
    memcpy(p, &h, sizeof h);
    memcpy(p + sizeof h, INST(c)->model, model_size());
    fmu_state_seal(p, STATE_SIZE);
    *FMUstate = p;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    StateHeader h;
    CHECK_INST(c, "fmi2SetFMUstate");
    if (state_error(INST(c), "fmi2SetFMUstate", FMUstate, FMUstate ? STATE_SIZE : 0)) return fmi2Error;
    memcpy(&h, FMUstate, sizeof h);
    INST(c)->time = h.time;
    INST(c)->phase = (Phase)h.phase;
    memcpy(INST(c)->model, (const unsigned char *)FMUstate + sizeof h, model_size());
    return fmi2OK;
}

/* the state's memory is the host's to release whatever the instance: c is not read */
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    if (FMUstate && *FMUstate) { free(*FMUstate); *FMUstate = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    CHECK_INST(c, "fmi2SerializedFMUstateSize");
    if (!size) return fmi2Error;
    *size = STATE_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    CHECK_INST(c, "fmi2SerializeFMUstate");
    if (!serializedState || size < STATE_SIZE) {
        fmu_log(INST(c), fmi2Error, "logStatusError",
                "fmi2SerializeFMUstate: the buffer has %lu bytes, the state needs %lu", (unsigned long)size,
                (unsigned long)STATE_SIZE);
        return fmi2Error;
    }
    if (state_error(INST(c), "fmi2SerializeFMUstate", FMUstate, FMUstate ? STATE_SIZE : 0)) return fmi2Error;
    memcpy(serializedState, FMUstate, STATE_SIZE);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    CHECK_INST(c, "fmi2DeSerializeFMUstate");
    if (!FMUstate) return fmi2Error;
    if (state_error(INST(c), "fmi2DeSerializeFMUstate", serializedState, serializedState ? size : 0))
        return fmi2Error;
    if (!*FMUstate) *FMUstate = malloc(STATE_SIZE);
    if (!*FMUstate) return fmi2Error;
    memcpy(*FMUstate, serializedState, STATE_SIZE);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ALLOW(c, "fmi2GetDirectionalDerivative", -1, PH_RUNNING);
    if ((nUnknown && (!vUnknown_ref || !dvUnknown)) || (nKnown && (!vKnown_ref || !dvKnown))) return fmi2Error;
    return model_directional(INST(c), vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
}

/* ------------------------------------------------------- Model Exchange */

#define ME fmi2ModelExchange
#define ME_READ (PH(PHASE_INIT) | PH(PHASE_EVENT) | PH(PHASE_CONT) | PH(PHASE_TERMINATED))

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ALLOW(c, "fmi2EnterEventMode", ME, PH(PHASE_EVENT) | PH(PHASE_CONT));
    INST(c)->phase = PHASE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    ALLOW(c, "fmi2NewDiscreteStates", ME, PH(PHASE_EVENT));
    if (!info) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ALLOW(c, "fmi2EnterContinuousTimeMode", ME, PH(PHASE_EVENT));
    INST(c)->phase = PHASE_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ALLOW(c, "fmi2CompletedIntegratorStep", ME, PH(PHASE_CONT));
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    char r[40];
    ALLOW(c, "fmi2SetTime", ME, PH(PHASE_EVENT) | PH(PHASE_CONT));
    if (!finite_(time)) {
        fmu_log(INST(c), fmi2Error, "logStatusError", "fmi2SetTime: time = %s s is not finite", fmu_repr(time, r));
        return fmi2Error;
    }
    INST(c)->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ALLOW(c, "fmi2SetContinuousStates", ME, PH(PHASE_CONT));
    if (nx != MODEL_NX || (nx && !x)) return fmi2Error;
    return model_set_states(INST(c), x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ALLOW(c, "fmi2GetDerivatives", ME, ME_READ);
    if (nx != MODEL_NX || (nx && !derivatives)) return fmi2Error;
    return model_derivatives(INST(c), derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    ALLOW(c, "fmi2GetEventIndicators", ME, ME_READ);
    return ni == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ALLOW(c, "fmi2GetContinuousStates", ME, ME_READ);
    if (nx != MODEL_NX || (nx && !x)) return fmi2Error;
    return model_get_states(INST(c), x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ALLOW(c, "fmi2GetNominalsOfContinuousStates", ME, ME_READ | PH(PHASE_INSTANTIATED));
    if (nx != MODEL_NX || (nx && !x_nominal)) return fmi2Error;
    return model_nominals(INST(c), x_nominal, nx);
}

/* ---------------------------------------------------------- Co-Simulation */

#define CS fmi2CoSimulation

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    ALLOW(c, "fmi2SetRealInputDerivatives", CS, PH(PHASE_INIT) | PH(PHASE_STEP));
    if (nvr == 0) return fmi2OK;
    fmu_log(INST(c), fmi2Error, "logStatusError",
            "fmi2SetRealInputDerivatives: inputs are held over a step (canInterpolateInputs = false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    ALLOW(c, "fmi2GetRealOutputDerivatives", CS, PH(PHASE_STEP) | PH(PHASE_TERMINATED));
    if (nvr == 0) return fmi2OK;
    fmu_log(INST(c), fmi2Error, "logStatusError",
            "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ALLOW(c, "fmi2DoStep", CS, PH(PHASE_STEP));
    return model_do_step(INST(c), currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ALLOW(c, "fmi2CancelStep", CS, PH(PHASE_STEP));
    fmu_log(INST(c), fmi2Error, "logStatusError",
            "fmi2CancelStep: there is no step to cancel (fmi2DoStep completes synchronously)");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    ALLOW(c, "fmi2GetStatus", CS, PH_ANY);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ALLOW(c, "fmi2GetRealStatus", CS, PH_ANY);
    if (s == fmi2LastSuccessfulTime && value) { *value = INST(c)->time; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    ALLOW(c, "fmi2GetIntegerStatus", CS, PH_ANY);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ALLOW(c, "fmi2GetBooleanStatus", CS, PH_ANY);
    if (s == fmi2Terminated && value) { *value = fmi2False; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    ALLOW(c, "fmi2GetStringStatus", CS, PH_ANY);
    return fmi2Discard;
}
