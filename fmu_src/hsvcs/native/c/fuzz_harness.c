/* fuzz_harness.c -- the fuzz harness of the native HSVControlSurface FMU (issue 17).
 * The project's own code, C99 + POSIX threads. It is compiled together with
 * the FMU's generated sources/ (not through dlopen), normally with
 * -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all,
 * by hsvcs.native.fuzz, which also runs it:
 *
 *   fuzz_harness SEED SECONDS [THREADS]
 *
 * (HSVCS_FUZZ_CASES=012 selects the case kinds below: 0 state, 1 values,
 * 2 calls; HSVCS_FUZZ_VERBOSE=1 prints the FMU's log messages.)
 * Each of THREADS threads (default 4) has its own random stream (seeded from
 * SEED and the thread index) and runs random cases until SECONDS have passed:
 *  - state: a valid serialized state, mutated (bit flips, byte overwrites,
 *    special doubles and integers written over aligned fields, truncation,
 *    extension); in most cases only the body is mutated and the header
 *    checksum recomputed, so that the field-by-field checks are reached. A
 *    state that is refused must leave the instance as it was (every Real
 *    variable bit for bit), a state that is accepted must then run;
 *  - values: every input and parameter set to normal, huge and non-finite
 *    values (+-1e308, 1e154, 1e100, NaN, +-Inf, ...), step sizes from 1e-9 s
 *    to 1e303 s, every Real read, directional derivatives; a step that
 *    returns OK must leave a finite state and advance the time by h;
 *  - calls: random FMI calls in random phases (forbidden ones included), on
 *    Co-Simulation and Model Exchange instances, NULL arguments, double
 *    fmi2FreeInstance.
 * A watchdog thread ends the process (exit code 3, "HANG" on stderr) if any
 * single FMI call takes longer than 2 s. A failed check prints "FAIL" and
 * calls abort(). The sanitizers abort on their first report. Exit code 0 and
 * the line "fuzz: seed S ... ok" on stdout mean no finding. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "fmi2Functions.h"
#include "fmu_model.h"
#include "hsvcs_model.h"

#define MAX_THREADS 16
#define CALL_LIMIT_MS 2000
#define NREAL (VR_DX1 + MODEL_NX)   /* value references 0 .. NREAL-1 */
#define INST_PHASE(c) (((const Instance *)(c))->phase)

static unsigned long long g_seed;
static double g_deadline;
static int g_threads = 4;

/* ---------------------------------------------------------------- timing */

static double now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

typedef struct {
    double start;              /* ms of the running call, 0: idle (atomic access) */
    const char *call;
    unsigned long long iteration, calls, refused_states, accepted_states, errors;
    int kind;
    char detail[512];          /* the arguments of the last step, for the reports */
} Slot;

static Slot g_slot[MAX_THREADS];


static void call_begin(Slot *s, const char *name) {
    double t = now_ms();
    s->call = name;
    __atomic_store(&s->start, &t, __ATOMIC_SEQ_CST);
    s->calls++;
}

static void call_end(Slot *s) {
    double z = 0.0;
    __atomic_store(&s->start, &z, __ATOMIC_SEQ_CST);
}

/* every FMI call of the harness goes through CALL: timed by the watchdog */
#define CALL(S, EXPR) (call_begin((S), #EXPR), __extension__({ __typeof__(EXPR) r_ = (EXPR); call_end(S); r_; }))
#define CALLV(S, EXPR) do { call_begin((S), #EXPR); EXPR; call_end(S); } while (0)

static void *watchdog(void *arg) {
    int i;
    (void)arg;
    for (;;) {
        struct timespec ts = {0, 100 * 1000 * 1000};
        double t = now_ms();
        for (i = 0; i < g_threads; i++) {
            double st;
            __atomic_load(&g_slot[i].start, &st, __ATOMIC_SEQ_CST);
            if (st > 0.0 && t - st > CALL_LIMIT_MS) {
                fprintf(stderr, "HANG: thread %d, case kind %d, iteration %llu: '%s' has run for %.0f ms "
                        "(limit %d ms; %s); replay with seed %llu\n", i, g_slot[i].kind, g_slot[i].iteration,
                        g_slot[i].call, t - st, CALL_LIMIT_MS, g_slot[i].detail, g_seed);
                fflush(stderr);
                _exit(3);
            }
        }
        nanosleep(&ts, NULL);
    }
    return NULL;
}

/* ---------------------------------------------------------------- random */

typedef struct { unsigned long long s; } Rng;

static unsigned long long rnd(Rng *r) {          /* xorshift64* */
    r->s ^= r->s >> 12; r->s ^= r->s << 25; r->s ^= r->s >> 27;
    return r->s * 2685821657736338717ULL;
}
static int rint_(Rng *r, int n) { return n <= 0 ? 0 : (int)(rnd(r) % (unsigned long long)n); }
static double runif(Rng *r) { return (double)(rnd(r) >> 11) / 9007199254740992.0; }

static const double SPECIAL[] = {
    1e308, -1e308, 1e154, -1e154, 1e100, -1e100, 1e303, 1e30, -1e30, 4e6, 1e7,
    1.7976931348623157e308, -1.7976931348623157e308, 5e-324, -5e-324, 1e-300, 1e-9, 0.0, -0.0,
    1.0, -1.0, 2.0, 0.5
};
#define NSPECIAL (sizeof SPECIAL / sizeof SPECIAL[0])

static double special(Rng *r) {
    const int k = rint_(r, (int)NSPECIAL + 3);
    if (k == (int)NSPECIAL) return NAN;
    if (k == (int)NSPECIAL + 1) return INFINITY;
    if (k == (int)NSPECIAL + 2) return -INFINITY;
    return SPECIAL[k];
}

static double step_size(Rng *r) {
    static const double H[] = {1e-9, 1e-6, 1e-3, 1e-3, 1e-2, 0.1, 1.0, 10.0, 1e3, 4e6, 1e7, 1e10,
                               1e30, 1e100, 1e154, 1e200, 1e303, 1e308, 0.0, -1e-3};
    const int k = rint_(r, (int)(sizeof H / sizeof H[0]) + 2);
    if (k == (int)(sizeof H / sizeof H[0])) return NAN;
    if (k == (int)(sizeof H / sizeof H[0]) + 1) return INFINITY;
    return H[k];
}

/* a valid value of input i (near the start values) */
static double normal_input(Rng *r, int i) {
    const double u = runif(r) - 0.5;
    switch (i) {
    case IN_MACH: return IN_START[IN_MACH] * (1.0 + 0.2 * u);
    case IN_Q: return IN_START[IN_Q] * (1.0 + 0.2 * u);
    case IN_A: return IN_START[IN_A] * (1.0 + 0.1 * u);
    case IN_T: return 100.0 * u;
    default: return 0.02 * u;
    }
}

static void fail(Slot *s, const char *what) {
    fprintf(stderr, "FAIL: %s (case kind %d, iteration %llu, last call '%s'); replay with seed %llu\n",
            what, s->kind, s->iteration, s->call ? s->call : "", g_seed);
    fflush(stderr);
    abort();
}

/* ---------------------------------------------------------------- host */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char buf[64];
    /* the message is a format string for the host (FMI 2.0): expand it once */
    (void)env; (void)name; (void)status; (void)category;
    snprintf(buf, sizeof buf, "%s", message ? message : "");
    if (getenv("HSVCS_FUZZ_VERBOSE")) fprintf(stderr, "[%s] %d %s\n", name ? name : "", (int)status, message);
}

static const fmi2CallbackFunctions CB = {logger, calloc, free, NULL, NULL};

static fmi2Component instantiate(Slot *s, Rng *r, fmi2Type type, char *name) {
    snprintf(name, 32, "fz%llu", (unsigned long long)rint_(r, 1000000));
    return CALL(s, fmi2Instantiate(name, type, MODEL_GUID, "file:///tmp", &CB, fmi2False,
                                   rint_(r, 4) == 0 ? fmi2True : fmi2False));
}

static const char *config_name(Rng *r) { return HSV_CONFIGS[rint_(r, NCFG)].name; }

static fmi2Status set_str(Slot *s, fmi2Component c, fmi2ValueReference vr, const char *v) {
    return CALL(s, fmi2SetString(c, &vr, 1, &v));
}

/* a CS or ME instance of a random configuration, initialized with normal inputs */
static fmi2Component ready(Slot *s, Rng *r, fmi2Type type, char *name) {
    fmi2Component c = instantiate(s, r, type, name);
    fmi2ValueReference vr[NIN];
    double u[NIN];
    int i;
    if (!c) fail(s, "fmi2Instantiate of a valid instance returned NULL");
    for (i = 0; i < NIN; i++) { vr[i] = (fmi2ValueReference)i; u[i] = normal_input(r, i); }
    if (CALL(s, fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) != fmi2OK) fail(s, "setup");
    if (CALL(s, fmi2EnterInitializationMode(c)) != fmi2OK) fail(s, "enter");
    if (set_str(s, c, VR_CONFIG, config_name(r)) != fmi2OK) fail(s, "config");
    if (rint_(r, 2)) {      /* the aerodynamic mode: the temperature field is part of the state */
        fmi2ValueReference tv = VR_TSTEP;
        const double ts = rint_(r, 2) ? 1e-3 : 2.5e-3;     /* updates within a few steps */
        if (set_str(s, c, VR_HEATING, "aerodynamic") != fmi2OK) fail(s, "heating");
        if (CALL(s, fmi2SetReal(c, &tv, 1, &ts)) != fmi2OK) fail(s, "thermal_step");
    }
    /* local piston theory (issue 19): Model.order 0, the edge flow at the input alpha */
    if (rint_(r, 2) && set_str(s, c, VR_AERO, "local") != fmi2OK) fail(s, "aero_theory");
    if (CALL(s, fmi2SetReal(c, vr, NIN, u)) != fmi2OK) fail(s, "inputs");
    if (CALL(s, fmi2ExitInitializationMode(c)) > fmi2Warning) fail(s, "exit initialization");
    return c;
}

/* every Real variable (errors for the others are expected and ignored) */
static void read_all(Slot *s, fmi2Component c, double *y) {
    fmi2ValueReference vr;
    for (vr = 0; vr < NREAL; vr++) {
        y[vr] = 0.0;
        (void)CALL(s, fmi2GetReal(c, &vr, 1, &y[vr]));
    }
}

static void steps(Slot *s, Rng *r, fmi2Component c, int k, double *t) {
    fmi2ValueReference vr[NIN];
    double u[NIN];
    int i, j;
    const int moving = rint_(r, 2);
    for (i = 0; i < NIN; i++) { vr[i] = (fmi2ValueReference)i; u[i] = normal_input(r, i); }
    for (j = 0; j < k; j++) {
        if (moving) u[IN_MACH] *= 1.0 + 1e-3 * (runif(r) - 0.5);
        if (moving) u[IN_ALPHA] += 1e-3 * (runif(r) - 0.5);    /* local: a new edge flow */
        u[IN_T] += 1.0;
        (void)CALL(s, fmi2SetReal(c, vr, NIN, u));
        if (CALL(s, fmi2DoStep(c, *t, 1e-3, fmi2True)) <= fmi2Warning) *t += 1e-3;
    }
}

/* ------------------------------------------------------- case: states */

/* recompute the checksum of a mutated state (the layer's own function), so
 * that the field checks behind it are reached */
static void reseal(unsigned char *b, size_t size) { fmu_state_seal(b, size); }

#define LEAD_BYTES 2048   /* the state's leading bytes: the header and Model up to init_error */

static void mutate(Rng *r, unsigned char *b, size_t *size, size_t cap, size_t header) {
    const int body_only = rint_(r, 10) < 7;
    const size_t lo = body_only && *size > header ? header : 0;
    int k, n = 1 + rint_(r, 8);
    for (k = 0; k < n && *size > lo; k++) {
        const size_t span = *size - lo;
        size_t at = lo + (size_t)rint_(r, (int)span);
        switch (rint_(r, body_only ? 4 : 6)) {
        case 0: b[at] ^= (unsigned char)(1u << rint_(r, 8)); break;
        case 1: {
            static const unsigned char V[] = {0x00, 0xff, 0x7f, 0x80, 0x01, 0xfe};
            b[at] = rint_(r, 2) ? V[rint_(r, 6)] : (unsigned char)rnd(r);
            break;
        }
        case 2: {                                      /* an aligned double */
            double v = special(r);
            at = lo + ((at - lo) & ~(size_t)7);
            if (at + 8 <= *size) memcpy(b + at, &v, 8);
            break;
        }
        case 3: {                                      /* an aligned int */
            static const int V[] = {-1, 0, 1, 2, 3, 4, 5, 15, 16, 31, 1000, 2147483647, -2147483647 - 1};
            int v = V[rint_(r, (int)(sizeof V / sizeof V[0]))];
            /* half of them among the leading bytes, where the integer fields that index
             * arrays (cfg, n, order, set_mask) are: found whatever the size of the rest */
            if (rint_(r, 2) && span > LEAD_BYTES) at = lo + (size_t)rint_(r, LEAD_BYTES);
            at = lo + ((at - lo) & ~(size_t)3);
            if (at + 4 <= *size) memcpy(b + at, &v, 4);
            break;
        }
        case 4: *size = (size_t)rint_(r, (int)*size); break;   /* truncation */
        default: {                                     /* extension */
            size_t add = 1 + (size_t)rint_(r, 64), i;
            if (*size + add > cap) add = cap - *size;
            for (i = 0; i < add; i++) b[*size + i] = (unsigned char)rnd(r);
            *size += add;
        }
        }
    }
    if (body_only && rint_(r, 10) < 8) reseal(b, *size);
}

static void case_state(Slot *s, Rng *r) {
    char name[32];
    const fmi2Type type = rint_(r, 4) == 0 ? fmi2ModelExchange : fmi2CoSimulation;
    fmi2Component c = ready(s, r, type, name);
    fmi2FMUstate st = NULL, st2 = NULL;
    size_t size = 0, cap, header = 0, msize;
    unsigned char *blob, *orig;
    double t = 0.0, y0[NREAL], y1[NREAL];
    fmi2Status rc;
    int rounds, j;
    if (type == fmi2CoSimulation) steps(s, r, c, rint_(r, 6), &t);
    if (CALL(s, fmi2GetFMUstate(c, &st)) != fmi2OK) fail(s, "fmi2GetFMUstate");
    if (CALL(s, fmi2SerializedFMUstateSize(c, st, &size)) != fmi2OK) fail(s, "size");
    cap = size + 128;
    blob = (unsigned char *)malloc(cap);
    orig = (unsigned char *)malloc(cap);
    if (!blob || !orig) fail(s, "malloc");
    if (CALL(s, fmi2SerializeFMUstate(c, st, (fmi2Byte *)orig, size)) != fmi2OK) fail(s, "serialize");
    msize = model_size();
    header = size - msize;
    /* the unmodified state must come back */
    if (CALL(s, fmi2DeSerializeFMUstate(c, (const fmi2Byte *)orig, size, &st2)) != fmi2OK)
        fail(s, "a valid serialized state was refused");
    if (CALL(s, fmi2SetFMUstate(c, st2)) != fmi2OK) fail(s, "a valid FMU state was refused");
    rounds = 1 + rint_(r, 6);
    for (j = 0; j < rounds; j++) {
        size_t n = size;
        memcpy(blob, orig, size);
        mutate(r, blob, &n, cap, header);
        if (type == fmi2CoSimulation) steps(s, r, c, rint_(r, 2), &t);
        read_all(s, c, y0);
        rc = CALL(s, fmi2DeSerializeFMUstate(c, (const fmi2Byte *)blob, n, &st2));
        if (rc == fmi2OK) rc = CALL(s, fmi2SetFMUstate(c, st2));
        if (rc == fmi2OK) {
            s->accepted_states++;
            read_all(s, c, y1);
            if (type == fmi2CoSimulation) {
                CALL(s, fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t));
                steps(s, r, c, 1 + rint_(r, 3), &t);
            }
        } else {
            s->refused_states++;
            read_all(s, c, y1);
            if (memcmp(y0, y1, sizeof y0) != 0) fail(s, "a refused state changed the instance");
        }
        /* the in-memory state, corrupted in place (same size) */
        if (rint_(r, 4) == 0 && st2) {
            size_t m = size;
            mutate(r, (unsigned char *)st2, &m, size, header);
            read_all(s, c, y0);
            if (CALL(s, fmi2SetFMUstate(c, st2)) != fmi2OK) {
                read_all(s, c, y1);
                if (memcmp(y0, y1, sizeof y0) != 0) fail(s, "a refused in-memory state changed the instance");
            }
        }
    }
    (void)CALL(s, fmi2FreeFMUstate(c, &st));
    (void)CALL(s, fmi2FreeFMUstate(c, &st2));
    free(blob);
    free(orig);
    CALLV(s, fmi2FreeInstance(c));
}

/* ------------------------------------------------------- case: values */

static void case_values(Slot *s, Rng *r) {
    char name[32], longs[300];
    const fmi2Type type = rint_(r, 3) == 0 ? fmi2ModelExchange : fmi2CoSimulation;
    fmi2Component c = instantiate(s, r, type, name);
    fmi2ValueReference vr;
    double u[NIN], y[NREAL], t = 0.0, t_after;
    int i, k;
    if (!c) fail(s, "fmi2Instantiate of a valid instance returned NULL");
    (void)CALL(s, fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    (void)CALL(s, fmi2EnterInitializationMode(c));
    (void)set_str(s, c, VR_CONFIG, rint_(r, 8) ? config_name(r) : "no such config");
    if (rint_(r, 3) == 0) {                               /* parameters, also non-finite ones */
        for (vr = VR_TAPER; vr <= VR_PIVOT; vr++) {
            double v = special(r);
            (void)CALL(s, fmi2SetReal(c, &vr, 1, &v));
        }
        vr = VR_TSTEP; {
            double v = special(r);
            (void)CALL(s, fmi2SetReal(c, &vr, 1, &v));
        }
        vr = VR_ZETA; {                                   /* baked: only its value passes */
            double v = rint_(r, 2) ? special(r) : 0.0;
            (void)CALL(s, fmi2SetReal(c, &vr, 1, &v));
        }
        for (vr = VR_NMODES; vr <= VR_ORDER; vr++) {
            static const int V[] = {-2147483647 - 1, -1, 0, 1, 2, 3, 4, 15, 196, 197, 2147483647};
            fmi2Integer v = V[rint_(r, (int)(sizeof V / sizeof V[0]))];
            (void)CALL(s, fmi2SetInteger(c, &vr, 1, &v));
        }
        memset(longs, 'x', sizeof longs - 1);
        longs[sizeof longs - 1] = '\0';
        (void)set_str(s, c, VR_PROFILE, rint_(r, 2) ? "edge" : longs);
        (void)set_str(s, c, VR_HEATING, rint_(r, 2) ? "prescribed" : "aerodynamic");
        (void)set_str(s, c, VR_AERO, rint_(r, 2) ? "classical" : "local");
    }
    for (i = 0; i < NIN; i++) {
        vr = (fmi2ValueReference)i;
        u[i] = rint_(r, 4) == 0 ? special(r) : normal_input(r, i);
        (void)CALL(s, fmi2SetReal(c, &vr, 1, &u[i]));
    }
    (void)CALL(s, fmi2ExitInitializationMode(c));
    if (type == fmi2ModelExchange) {
        fmi2EventInfo ev;
        double x[MODEL_NX], dx[MODEL_NX];
        (void)CALL(s, fmi2NewDiscreteStates(c, &ev));
        (void)CALL(s, fmi2EnterContinuousTimeMode(c));
        for (k = 0; k < 4; k++) {
            for (i = 0; i < MODEL_NX; i++) x[i] = rint_(r, 6) == 0 ? special(r) : 0.01 * (runif(r) - 0.5);
            (void)CALL(s, fmi2SetTime(c, k * 1e-3));
            (void)CALL(s, fmi2SetContinuousStates(c, x, MODEL_NX));
            (void)CALL(s, fmi2GetDerivatives(c, dx, MODEL_NX));
        }
    }
    for (k = 0; k < 6; k++) {
        const double h = step_size(r);
        fmi2Status rc;
        i = rint_(r, NIN);
        u[i] = rint_(r, 2) ? special(r) : normal_input(r, i);
        vr = (fmi2ValueReference)i;
        (void)CALL(s, fmi2SetReal(c, &vr, 1, &u[i]));
        if (type == fmi2CoSimulation) {
            snprintf(s->detail, sizeof s->detail, "h = %g, u = %g %g %g %g %g mach %g q %g dT %g a %g", h, u[0],
                     u[1], u[2], u[3], u[4], u[5], u[6], u[7], u[8]);
            rc = CALL(s, fmi2DoStep(c, t, h, fmi2True));
            if (rc <= fmi2Warning) {
                double x[MODEL_NX];
                int j;
                for (j = 0; j < MODEL_NX; j++) {
                    fmi2ValueReference xv = (fmi2ValueReference)(VR_X1 + j);
                    (void)CALL(s, fmi2GetReal(c, &xv, 1, &x[j]));
                    if (!(fabs(x[j]) <= 1.7976931348623157e308)) fail(s, "doStep returned OK with a non-finite state");
                }
                (void)CALL(s, fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t_after));
                if (t_after != t + h) fail(s, "doStep returned OK without advancing the time by h");
                t = t_after;
            } else s->errors++;
        }
        read_all(s, c, y);
        {
            fmi2ValueReference unk[4] = {VR_TIP, VR_LIFT, VR_DX1, VR_TWALL}, kn[3] = {IN_MACH, IN_T, VR_X1};
            double dv[3] = {special(r), 1.0, 1.0}, du[4];
            (void)CALL(s, fmi2GetDirectionalDerivative(c, unk, 4, kn, 3, dv, du));
        }
    }
    (void)CALL(s, fmi2Terminate(c));
    CALLV(s, fmi2FreeInstance(c));
}

/* ------------------------------------------------------- case: calls */

static void case_calls(Slot *s, Rng *r) {
    char name[32];
    const fmi2Type type = rint_(r, 2) ? fmi2ModelExchange : fmi2CoSimulation;
    fmi2Component c;
    fmi2FMUstate st = NULL;
    fmi2ValueReference vr;
    double v, x[MODEL_NX], t = 0.0;
    fmi2EventInfo ev;
    fmi2Boolean b1, b2;
    fmi2Status stat;
    int k, n = 5 + rint_(r, 30);
    memset(x, 0, sizeof x);
    /* bad arguments to fmi2Instantiate */
    if (CALL(s, fmi2Instantiate(NULL, fmi2CoSimulation, MODEL_GUID, "", &CB, 0, 0)) != NULL
        || CALL(s, fmi2Instantiate("", fmi2CoSimulation, MODEL_GUID, "", &CB, 0, 0)) != NULL
        || CALL(s, fmi2Instantiate("x", (fmi2Type)(2 + rint_(r, 100)), MODEL_GUID, "", &CB, 0, 0)) != NULL
        || CALL(s, fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &CB, 0, 0)) != NULL
        || CALL(s, fmi2Instantiate("x", fmi2CoSimulation, NULL, "", &CB, 0, 0)) != NULL
        || CALL(s, fmi2Instantiate("x", fmi2CoSimulation, MODEL_GUID, "", NULL, 0, 0)) != NULL)
        fail(s, "fmi2Instantiate with a bad argument did not return NULL");
    c = instantiate(s, r, type, name);
    if (!c) fail(s, "fmi2Instantiate of a valid instance returned NULL");
    /* calls the FMI 2.0 state machine forbids here */
    vr = IN_ALPHA; v = 0.0;
    if (CALL(s, fmi2ExitInitializationMode(c)) != fmi2Error) fail(s, "exit without enter was not fmi2Error");
    if (CALL(s, fmi2Terminate(c)) != fmi2Error) fail(s, "terminate before initialization was not fmi2Error");
    if (type == fmi2CoSimulation ? CALL(s, fmi2EnterContinuousTimeMode(c)) != fmi2Error
                                 : CALL(s, fmi2DoStep(c, 0.0, 1e-3, fmi2True)) != fmi2Error)
        fail(s, "a call of the other interface type was not fmi2Error");
    for (k = 0; k < n; k++) {
        fmi2Component cc = rint_(r, 20) == 0 ? NULL : c;
        switch (rint_(r, 24)) {
        case 0: (void)CALL(s, fmi2SetupExperiment(cc, fmi2False, 0.0, special(r), fmi2False, 0.0)); break;
        case 1: (void)CALL(s, fmi2EnterInitializationMode(cc)); break;
        case 2: (void)CALL(s, fmi2ExitInitializationMode(cc)); break;
        case 3: (void)CALL(s, fmi2Terminate(cc)); break;
        case 4: if (rint_(r, 3) == 0) (void)CALL(s, fmi2Reset(cc)); break;
        case 5: vr = (fmi2ValueReference)rint_(r, NREAL + 10); v = special(r);
                (void)CALL(s, fmi2SetReal(cc, &vr, 1, &v)); break;
        case 6: vr = (fmi2ValueReference)rint_(r, NREAL + 10); (void)CALL(s, fmi2GetReal(cc, &vr, 1, &v)); break;
        case 7: stat = CALL(s, fmi2DoStep(cc, t, step_size(r), fmi2True)); if (stat <= fmi2Warning) t += 1e-3; break;
        case 8: (void)CALL(s, fmi2EnterEventMode(cc)); break;
        case 9: (void)CALL(s, fmi2NewDiscreteStates(cc, rint_(r, 5) ? &ev : NULL)); break;
        case 10: (void)CALL(s, fmi2EnterContinuousTimeMode(cc)); break;
        case 11: (void)CALL(s, fmi2CompletedIntegratorStep(cc, fmi2True, &b1, &b2)); break;
        case 12: (void)CALL(s, fmi2SetTime(cc, special(r))); break;
        case 13: (void)CALL(s, fmi2SetContinuousStates(cc, x, rint_(r, 5) ? MODEL_NX : (size_t)rint_(r, 100))); break;
        case 14: (void)CALL(s, fmi2GetDerivatives(cc, x, rint_(r, 5) ? MODEL_NX : (size_t)rint_(r, 100))); break;
        case 15: (void)CALL(s, fmi2GetContinuousStates(cc, x, MODEL_NX)); break;
        case 16: (void)CALL(s, fmi2GetNominalsOfContinuousStates(cc, x, MODEL_NX)); break;
        case 17: (void)CALL(s, fmi2GetEventIndicators(cc, x, (size_t)rint_(r, 2))); break;
        case 18: if (!st) (void)CALL(s, fmi2GetFMUstate(cc, &st)); else (void)CALL(s, fmi2SetFMUstate(cc, st)); break;
        case 19: (void)CALL(s, fmi2FreeFMUstate(cc, &st)); break;
        case 20: (void)set_str(s, cc, VR_CONFIG, config_name(r)); break;
        case 21: (void)CALL(s, fmi2GetRealStatus(cc, fmi2LastSuccessfulTime, &v)); break;
        case 22: (void)CALL(s, fmi2GetStatus(cc, fmi2DoStepStatus, &stat)); break;
        default: (void)CALL(s, fmi2CancelStep(cc)); break;
        }
    }
    if (CALL(s, fmi2Terminate(c)) == fmi2OK || INST_PHASE(c) == PHASE_TERMINATED) {
        if (CALL(s, fmi2SetReal(c, &vr, 1, &v)) != fmi2Error) fail(s, "fmi2SetReal after terminate was not fmi2Error");
        if (CALL(s, fmi2DoStep(c, t, 1e-3, fmi2True)) != fmi2Error) fail(s, "fmi2DoStep after terminate was not fmi2Error");
    }
    if (st) (void)CALL(s, fmi2FreeFMUstate(c, &st));
    CALLV(s, fmi2FreeInstance(c));
    if (rint_(r, 4) == 0) CALLV(s, fmi2FreeInstance(c));      /* detected: nothing happens */
    CALLV(s, fmi2FreeInstance(NULL));
}

/* ---------------------------------------------------------------- main */

static void *worker(void *arg) {
    Slot *s = (Slot *)arg;
    const int idx = (int)(s - g_slot);
    Rng r;
    r.s = (g_seed + 0x9E3779B97F4A7C15ULL * (unsigned long long)(idx + 1)) | 1ULL;
    const char *only = getenv("HSVCS_FUZZ_CASES");    /* e.g. "01": the state and values cases only */
    while (now_ms() < g_deadline) {
        s->iteration++;
        s->kind = rint_(&r, 3);
        if (only && *only && !strchr(only, '0' + s->kind)) continue;
        if (s->kind == 0) case_state(s, &r);
        else if (s->kind == 1) case_values(s, &r);
        else case_calls(s, &r);
    }
    return NULL;
}

int main(int argc, char **argv) {
    pthread_t th[MAX_THREADS], wd;
    unsigned long long it = 0, calls = 0, refused = 0, accepted = 0, errors = 0;
    double seconds;
    int i;
    if (argc < 3) {
        fprintf(stderr, "usage: %s SEED SECONDS [THREADS]\n", argv[0]);
        return 2;
    }
    g_seed = strtoull(argv[1], NULL, 10);
    seconds = atof(argv[2]);
    if (argc > 3) g_threads = atoi(argv[3]);
    if (g_threads < 1 || g_threads > MAX_THREADS || !(seconds > 0.0 && seconds < 3600.0)) {
        fprintf(stderr, "THREADS must be 1..%d and SECONDS in (0, 3600)\n", MAX_THREADS);
        return 2;
    }
    g_deadline = now_ms() + 1e3 * seconds;
    if (pthread_create(&wd, NULL, watchdog, NULL) != 0) return 2;
    pthread_detach(wd);
    for (i = 0; i < g_threads; i++)
        if (pthread_create(&th[i], NULL, worker, &g_slot[i]) != 0) return 2;
    for (i = 0; i < g_threads; i++) {
        pthread_join(th[i], NULL);
        it += g_slot[i].iteration; calls += g_slot[i].calls; refused += g_slot[i].refused_states;
        accepted += g_slot[i].accepted_states; errors += g_slot[i].errors;
    }
    printf("fuzz: seed %llu, %d threads, %.1f s: %llu cases, %llu calls, %llu mutated states refused, "
           "%llu accepted, %llu steps refused: ok\n", g_seed, g_threads, seconds, it, calls, refused, accepted,
           errors);
    return 0;
}
