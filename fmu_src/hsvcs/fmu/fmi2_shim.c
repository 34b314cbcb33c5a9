/*
 * fmi2_shim.c -- FMI 2.0 Co-Simulation forwarding shim for pythonfmu FMUs.
 *
 * Installed as binaries/linux64/<modelIdentifier>.so; the original pythonfmu
 * export library sits next to it as <modelIdentifier>_pythonfmu.so and is
 * dlopen()ed per instance.  Every FMI call is forwarded.  The shim
 *
 *  - always instantiates the inner library with loggingOn = fmi2True and its
 *    own logger, and forwards Warning/Error/Fatal messages to the host even
 *    when the host's loggingOn is fmi2False (OK/Discard messages only when the
 *    host enabled logging, honouring fmi2SetDebugLogging and its categories);
 *  - takes the inner message as text ("%%" unescaped to "%", never formatted) and
 *    hands it to the host as a format without conversions ('%' written as "%%",
 *    no varargs), as FMI 2.0's printf-style logger expects;
 *  - raises the returned status to fmi2Error when an error message was logged
 *    during a call that returned fmi2OK/fmi2Warning/fmi2Discard, and to
 *    fmi2Warning when a warning was logged during a call that returned fmi2OK.
 *
 * Unloading.  pythonfmu 0.7's library keeps its interpreter state in a static
 * std::shared_ptr<PyState> and also resets it from an ELF destructor
 * (onLibraryUnload -> finalizePythonInterpreter).  At process exit the C++ static
 * destructors (exit handlers) run first and free the PyState; the ELF destructor
 * then resets the destroyed shared_ptr and decrements the freed control block: a
 * use-after-free write into the heap (valgrind: "Invalid read of size 4" in
 * finalizePythonInterpreter from _dl_fini, the block freed in __run_exit_handlers),
 * seen later as "free(): corrupted unsorted chunks" (rc 134) in another library's
 * finalizer.  The shim therefore
 *  - opens the inner library with RTLD_NODELETE and makes itself resident (a host's
 *    dlclose unloads nothing: the interpreter is never finalized, nor re-initialized,
 *    while the process runs, so the FMU can be loaded and unloaded any number of times);
 *  - registers, once, an exit handler that calls the inner library's exported
 *    finalizePythonInterpreter before the static destructors run (exit handlers run
 *    in reverse order of registration, and the inner library registered its
 *    destructors when it was loaded, before): the PyState is released while the
 *    shared_ptr is alive, and the later static destructor and ELF destructor find it
 *    empty.  pythonfmu finalizes the interpreter on its own thread, as designed.
 *
 * The fast path (docs/fmu.md, "Fast path").  Once the Python slave steps on the compiled
 * runtime, it fills the instance's HsvFast block (hsvcs.fmu.fastpath mirrors its layout)
 * and arms it: fmi2SetReal of input value references, fmi2DoStep and fmi2GetReal of
 * output value references are then served here -- the block's inputs, one call of the
 * runtime's hsvrt_step on the slave's own [x; u] and output buffers; stability_margin and
 * the computed field's wall temperatures by the runtime's hsvrt_margin and hsvrt_walls --
 * without entering Python, doing what the slave's compiled path does, bit for bit.  Anything else (any
 * other call or value reference, a step the runtime refuses, warnings that change, an
 * output read before a step) disarms the block: the shim first lets the slave take over
 * the state the C path changed (the block's sync callback) and forwards the call; the
 * slave re-arms after its next compiled step.  A step whose warnings changed is kept and
 * forwarded with ``pending`` set: the slave logs the warnings without stepping again.
 * The slave finds its block during the forwarded fmi2Instantiate or fmi2Reset (which
 * makes a new Python slave) through hsvcs_shim_attach, which answers only on the thread
 * of that call (thread-local).
 *
 * After the exit handler has run (shim_finalized, set before the interpreter is
 * finalized: a host's exit handler registered before the first fmi2Instantiate, or a static
 * destructor, runs later) no call is served or forwarded: each returns fmi2Error with a
 * message (fmi2Instantiate NULL; fmi2FreeInstance frees the shim's own instance only).  A
 * sync that fails (the slave could not take its state back) leaves the instance broken:
 * every call returns fmi2Error with a message until fmi2Reset makes a new Python slave.
 *
 * Global state: only that once-only exit hook (a mutex-guarded flag, the inner library's
 * finalizer and shim_finalized) and the thread-local instance being instantiated;
 * everything else lives in the per-instance Shim struct.
 * C99 + POSIX (dlopen/dladdr, pthread).  Build:
 *   gcc -std=c99 -O2 -fPIC -shared -fvisibility=hidden -I<fmi2 headers> \
 *       fmi2_shim.c -o <id>.so -ldl -lpthread
 */
#define _GNU_SOURCE 1
#include <dlfcn.h>
#include <float.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define SHIM_SUFFIX "_pythonfmu.so"

/* --------------------------------------------------------------------------
 * the fast path's block (layout: hsvcs.fmu.fastpath.FastBlock, HSV_FAST_ABI there)
 * ------------------------------------------------------------------------ */

#define HSV_FAST_ABI 4  /* 2: held[4], i_alpha; 3: margin, walls; 4: ycap, sync returns int */
#define HSV_FAST_NIN 16     /* inputs at most */
#define HSV_FAST_NVR 1024   /* value references 0 .. HSV_FAST_NVR - 1 are mapped */

/* hsvrt_step of the runtime (runtime_api.c): 0 = stepped, z, y and *warn written */
typedef int HsvFastStep(void *rt, double *z, const double *inp, int held, double h, double *y,
                        int *warn);
/* the slave takes over the block's state: 0, or nonzero if it could not (then the
 * instance is broken: every later call returns fmi2Error until fmi2Reset) */
typedef int HsvFastSync(void);
/* hsvrt_margin and hsvrt_walls of the runtime (runtime_api.c): 0 = written */
typedef int HsvFastMargin(void *rt, const double *inp, double *margin, char *msg, size_t len);
typedef int HsvFastWalls(void *rt, double *out4);
/* out_slot codes besides the slots of y: stability_margin, and the four wall temperatures
 * (T_wall_max, T_wall_mean, T_leading_edge, delta_T_equivalent: k = 0 .. 3) */
#define HSV_FAST_MARGIN (-2)
#define HSV_FAST_WALL (-3)  /* wall temperature k: HSV_FAST_WALL - k */

typedef struct {
    int size;           /* sizeof, as the slave declares it (checked on attach) */
    int armed;          /* slave: 1 = the calls below may be served here; shim: 0 on forwarding */
    int served;         /* shim: the C path changed the state since the slave armed */
    int pending;        /* shim: a forwarded fmi2DoStep already stepped; report its warnings */
    int warn;           /* the warnings of the last C step (hsvrt_step's bits) */
    int known;          /* slave: the warning bits it holds; another value is forwarded */
    int checked;        /* the inputs are those of the last successful step */
    int y_valid;        /* y holds the outputs at the state and inputs */
    int has_held;       /* held[] is the flight condition of the last step */
    int nin, nout;      /* sizes of inp and y */
    int i_mach, i_q, i_a, i_T; /* slots of mach, q_inf, a_inf, delta_T in inp */
    int i_alpha;        /* slot of alpha (local piston theory: in the condition), or -1 */
    double time;        /* the FMU's time after the last step [s] */
    double held_t;      /* delta_T of the last step [K] */
    double held[4];     /* (mach, q_inf, a_inf, alpha; 0 if i_alpha < 0) of the last step */
    double inp[HSV_FAST_NIN]; /* the inputs, value-reference order of the runtime */
    void *rt;           /* the runtime instance (hsvrt_new) */
    double *z;          /* the slave's [x; u] */
    double *y;          /* the slave's output buffer (nout) */
    HsvFastStep *step;  /* hsvrt_step */
    HsvFastSync *sync;  /* the slave takes over the block's state (NULL: none) */
    short in_slot[HSV_FAST_NVR];  /* value reference -> slot of inp, or -1 */
    short out_slot[HSV_FAST_NVR]; /* value reference -> slot of y, HSV_FAST_MARGIN,
                                     HSV_FAST_WALL - k, or -1 */
    HsvFastMargin *margin; /* hsvrt_margin (NULL: stability_margin is the slave's) */
    HsvFastWalls *walls;   /* hsvrt_walls (NULL: the wall temperatures are the slave's) */
    int ycap;           /* doubles at y (nout <= ycap) */
} HsvFast;

/* Read-only anchor whose address identifies this shared object (dladdr). */
static const char shim_anchor = 0;

/* Every forwarded function (except the two instance-less inquiries). */
#define SHIM_API(X)                                                            \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance)              \
    X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)                      \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset)                \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString)        \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString)        \
    X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate)                  \
    X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)                     \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative)                 \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives)             \
    X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus)      \
    X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

typedef struct {
#define SHIM_DECLARE(name) name##TYPE *name;
    SHIM_API(SHIM_DECLARE)
#undef SHIM_DECLARE
} InnerApi;

typedef struct {
    fmi2CallbackFunctions host;     /* copy of the host's callbacks */
    fmi2CallbackFunctions innerCb;  /* what the inner library gets */
    fmi2Boolean loggingOn;          /* host's debug-logging flag */
    size_t nCategories;             /* host's categories (0 = all) */
    char **categories;
    unsigned logged;                /* bit k set: status k logged in this call */
    void *lib;                      /* dlopen handle of the inner library */
    fmi2Component inner;
    InnerApi api;
    char instanceName[256];         /* for messages the shim itself emits */
    int broken;                     /* a sync failed: fmi2Error until fmi2Reset */
    HsvFast fast;                   /* the fast path (armed by the slave) */
} Shim;

/* Set first by the exit handler (shim_at_exit), before the interpreter is finalized: no
 * call is forwarded into Python (nor served on the runtime, which Python frees) after. */
static volatile int shim_finalized;

static void shim_log(const fmi2CallbackFunctions *cb, fmi2String instanceName,
                     fmi2Status status, const char *fmt, ...);

/* the instance whose inner fmi2Instantiate / fmi2Reset runs on this thread */
static __thread Shim *shim_attaching;

/* The block of the instance being instantiated (or reset) on this thread, cleared and
 * not armed, for a slave that declares the layout (size, abi); NULL otherwise. */
__attribute__((visibility("default"))) void *hsvcs_shim_attach(size_t size, int abi)
{
    Shim *s = shim_attaching;
    if (s == NULL || size != sizeof(HsvFast) || abi != HSV_FAST_ABI) return NULL;
    memset(&s->fast, 0, sizeof s->fast);
    s->fast.size = (int)sizeof(HsvFast);
    return &s->fast;
}

/* Before a call is forwarded: disarm, and let the slave take over what the C path changed. */
static void shim_unfast(Shim *s)
{
    HsvFast *f = &s->fast;
    if (!f->armed) return;
    f->armed = 0;
    if (f->served) {
        f->served = 0;
        /* after the interpreter was finalized: no callback (the call is refused anyway) */
        if (f->sync != NULL && !shim_finalized && f->sync() != 0) {
            s->broken = 1;
            f->sync = NULL;
            f->pending = 0;
        }
    }
}

/* Why a call cannot be forwarded (the interpreter finalized at exit, or a failed sync;
 * logged through the host's logger): fmi2Error; 0 if it can. */
static int shim_refused(Shim *s, const char *name)
{
    if (shim_finalized) {
        shim_log(&s->host, s->instanceName, fmi2Error,
                 "%s: the FMU's Python interpreter was finalized at process exit; the call "
                 "returns fmi2Error", name);
        return 1;
    }
    if (s->broken) {
        shim_log(&s->host, s->instanceName, fmi2Error,
                 "%s: the fast path could not hand its state back to the Python slave (its "
                 "sync failed), so the state is undefined; every call returns fmi2Error until "
                 "fmi2Reset", name);
        return 1;
    }
    return 0;
}

/* Before the Python slave is replaced or freed: the block is no longer its, and the state
 * the C path changed is discarded with it (no callback into Python: a host may free its
 * instances after the interpreter was finalized at exit). */
static void shim_detach(Shim *s)
{
    s->fast.armed = 0;
    s->fast.served = 0;
    s->fast.pending = 0;
    s->fast.sync = NULL;
}

/* the armed block, if the block's sizes are in range */
static HsvFast *shim_fast(Shim *s)
{
    HsvFast *f = &s->fast;
    if (shim_finalized || s->broken) return NULL;
    if (!f->armed || f->step == NULL || f->rt == NULL || f->z == NULL || f->y == NULL) return NULL;
    if (f->nin < 1 || f->nin > HSV_FAST_NIN) return NULL;
    if (f->nout < 1 || f->nout > f->ycap || f->nout > HSV_FAST_NVR) return NULL;
    if (f->i_mach < 0 || f->i_mach >= f->nin || f->i_q < 0 || f->i_q >= f->nin) return NULL;
    if (f->i_a < 0 || f->i_a >= f->nin || f->i_T < 0 || f->i_T >= f->nin) return NULL;
    if (f->i_alpha < -1 || f->i_alpha >= f->nin) return NULL;
    return f;
}

/* fmi2SetReal of inputs only: 1 if served (the inputs stored, to be checked at the step) */
static int fast_set(HsvFast *f, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    if (nvr == 0 || vr == NULL || value == NULL) return 0;
    for (i = 0; i < nvr; i++)
        if (vr[i] >= HSV_FAST_NVR || f->in_slot[vr[i]] < 0 || f->in_slot[vr[i]] >= f->nin) return 0;
    for (i = 0; i < nvr; i++) f->inp[f->in_slot[vr[i]]] = value[i];
    f->checked = 0;
    f->y_valid = 0;
    f->served = 1;
    return 1;
}

/* fmi2GetReal of outputs after a step, of inputs, of stability_margin at the inputs of
 * the last step (the slave's SlaveCore.stability_margin on the compiled path: the same C
 * function) and of the wall temperatures of the aerodynamic mode's field: 1 if served. A
 * margin whose warning is still to be given is the slave's (hsvrt_margin with no buffer
 * consumes nothing). */
static int fast_get(const HsvFast *f, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    int need_margin = 0, need_walls = 0;
    double margin = 0.0, walls[4] = {0.0, 0.0, 0.0, 0.0};
    if (nvr == 0 || vr == NULL || value == NULL) return 0;
    for (i = 0; i < nvr; i++) {
        const int o = vr[i] < HSV_FAST_NVR ? f->out_slot[vr[i]] : -1;
        const int k = vr[i] < HSV_FAST_NVR ? f->in_slot[vr[i]] : -1;
        if (o >= 0) {
            if (!f->y_valid || o >= f->nout) return 0;
        } else if (o == HSV_FAST_MARGIN) {
            if (f->margin == NULL || !f->checked) return 0;
            need_margin = 1;
        } else if (o <= HSV_FAST_WALL && o > HSV_FAST_WALL - 4) {
            if (f->walls == NULL) return 0;
            need_walls = 1;
        } else if (o != -1 || k < 0 || k >= f->nin) {
            return 0;
        }
    }
    if (need_margin && f->margin(f->rt, f->inp, &margin, NULL, 0) != 0) return 0;
    if (need_walls && f->walls(f->rt, walls) != 0) return 0;
    for (i = 0; i < nvr; i++) {
        const int o = f->out_slot[vr[i]];
        value[i] = o >= 0                ? f->y[o]
                   : o == HSV_FAST_MARGIN ? margin
                   : o <= HSV_FAST_WALL   ? walls[HSV_FAST_WALL - o]
                                          : f->inp[f->in_slot[vr[i]]];
    }
    return 1;
}

/* fmi2DoStep as SlaveCore.step's compiled path: 0 = not served (nothing changed), 1 =
 * stepped, 2 = stepped with other warnings than the slave's (pending: forward) */
static int fast_step(HsvFast *f, double t, double h)
{
    const double *u = f->inp;
    /* local piston theory: alpha enters A (the edge flow), so it is part of the condition */
    const double alpha = f->i_alpha >= 0 ? u[f->i_alpha] : 0.0;
    int held, warn = 0, rc;
    if (!(h > 0.0 && h <= DBL_MAX)) return 0;          /* the slave's message */
    held = f->has_held && u[f->i_mach] == f->held[0] && u[f->i_q] == f->held[1] &&
           u[f->i_a] == f->held[2] && alpha == f->held[3];
    rc = f->step(f->rt, f->z, u, held, h, f->y, &warn);
    if (rc != 0) return 0;    /* refused, nothing written: the slave's path and message */
    f->time = t + h;
    f->has_held = 1;
    f->held[0] = u[f->i_mach];
    f->held[1] = u[f->i_q];
    f->held[2] = u[f->i_a];
    f->held[3] = alpha;
    f->held_t = u[f->i_T];
    f->checked = 1;
    f->y_valid = 1;
    f->served = 1;
    f->warn = warn;
    if (warn == f->known) return 1;
    f->pending = 1;
    return 2;
}

/* --------------------------------------------------------------------------
 * logging
 * ------------------------------------------------------------------------ */

static int shim_category_enabled(const Shim *s, fmi2String category)
{
    size_t i;
    if (s->nCategories == 0) return 1;
    if (category == NULL) return 0;
    for (i = 0; i < s->nCategories; ++i)
        if (strcmp(s->categories[i], category) == 0 ||
            strcmp(s->categories[i], "logAll") == 0)
            return 1;
    return 0;
}

static int shim_should_forward(const Shim *s, fmi2Status status, fmi2String category)
{
    if (s->host.logger == NULL) return 0;
    if (status == fmi2Warning || status == fmi2Error || status == fmi2Fatal) return 1;
    return s->loggingOn && shim_category_enabled(s, category);
}

/* Hand ``text`` to the host's logger as a format without conversions. */
static void shim_forward(const fmi2CallbackFunctions *cb, fmi2String instanceName,
                         fmi2Status status, fmi2String category, const char *text)
{
    char stackbuf[2048];
    char *out = stackbuf;
    size_t len = strlen(text), extra = 0, i, j;
    for (i = 0; i < len; ++i) extra += (text[i] == '%');
    if (len + extra + 1 > sizeof stackbuf) {
        out = (char *)malloc(len + extra + 1);
        if (out == NULL) return;
    }
    for (i = 0, j = 0; i < len; ++i) {
        out[j++] = text[i];
        if (text[i] == '%') out[j++] = '%';
    }
    out[j] = '\0';
    cb->logger(cb->componentEnvironment, instanceName ? instanceName : "", status,
               category ? category : "", out);
    if (out != stackbuf) free(out);
}

/* A message emitted by the shim itself (always Warning or worse; it is not
 * recorded in s->logged, the caller returns its own status). */
static void shim_log(const fmi2CallbackFunctions *cb, fmi2String instanceName,
                     fmi2Status status, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (cb == NULL || cb->logger == NULL) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    shim_forward(cb, instanceName, status, status >= fmi2Error ? "logStatusError" : "logAll",
                 buf);
}

/* The logger handed to the inner library. */
static void shim_logger(fmi2ComponentEnvironment env, fmi2String instanceName,
                        fmi2Status status, fmi2String category,
                        fmi2String message, ...)
{
    /* pythonfmu passes the text as a format without arguments (the slave writes '%' as
     * "%%"; its own messages may carry user text with a stray '%'). Formatting it would be
     * undefined for such text, so it is only unescaped: "%%" -> "%", nothing else. */
    Shim *s = (Shim *)env;
    char stackbuf[1024];
    char *text = stackbuf;
    size_t len, i, j;

    if (s == NULL) return;
    if ((unsigned)status < 8u) s->logged |= 1u << (unsigned)status;
    if (!shim_should_forward(s, status, category)) return;

    if (message == NULL) message = "";
    len = strlen(message);
    if (len + 1 > sizeof stackbuf) {
        text = (char *)malloc(len + 1);
        if (text == NULL) return;
    }
    for (i = 0, j = 0; i < len; ++i) {
        text[j++] = message[i];
        if (message[i] == '%' && message[i + 1] == '%') ++i;
    }
    text[j] = '\0';
    shim_forward(&s->host, instanceName, status, category, text);
    if (text != stackbuf) free(text);
}

static fmi2Status shim_map(const Shim *s, fmi2Status st)
{
    const unsigned errors = (1u << fmi2Error) | (1u << fmi2Fatal);
    if ((st == fmi2OK || st == fmi2Warning || st == fmi2Discard) && (s->logged & errors))
        return fmi2Error;
    if (st == fmi2OK && (s->logged & (1u << fmi2Warning)))
        return fmi2Warning;
    return st;
}

static fmi2Status shim_missing(Shim *s, const char *name)
{
    shim_log(&s->host, s->instanceName, fmi2Error,
             "%s is not provided by the wrapped pythonfmu library", name);
    return fmi2Error;
}

/* --------------------------------------------------------------------------
 * loading the inner library
 * ------------------------------------------------------------------------ */

/* Path of the inner library: this shim's own path with ".so" replaced by
 * "_pythonfmu.so".  The address of a file-local object is used so that the
 * lookup cannot be interposed by another FMU's exported symbols. */
static char *shim_inner_path(void)
{
    Dl_info info;
    const char *self;
    size_t len, stem;
    char *path;

    if (dladdr((const void *)&shim_anchor, &info) == 0 || info.dli_fname == NULL)
        return NULL;
    self = info.dli_fname;
    len = strlen(self);
    stem = (len > 3 && strcmp(self + len - 3, ".so") == 0) ? len - 3 : len;
    path = (char *)malloc(stem + sizeof SHIM_SUFFIX);
    if (path == NULL) return NULL;
    memcpy(path, self, stem);
    memcpy(path + stem, SHIM_SUFFIX, sizeof SHIM_SUFFIX);
    return path;
}

/* --------------------------------------------------------------------------
 * process exit (see the header comment)
 * ------------------------------------------------------------------------ */

typedef void ShimFinalizer(void);
static pthread_mutex_t shim_exit_lock = PTHREAD_MUTEX_INITIALIZER;
static int shim_exit_armed;              /* guarded by shim_exit_lock */
static ShimFinalizer *shim_inner_finalize; /* set once, before the handler is registered */

static void shim_at_exit(void)
{
    shim_finalized = 1;  /* first: nothing enters Python or the runtime from here on */
    if (shim_inner_finalize != NULL) shim_inner_finalize();
}

/* Once per process (per copy of this shim): keep this object resident, so that the
 * exit handler stays mapped and runs at exit only, and register it.  ``lib`` is the
 * loaded inner library; without its finalizer (another pythonfmu version) nothing
 * is registered.  Returns 0, or -1 (with a message) if this shim cannot stay loaded. */
static int shim_arm_exit(void *lib, const fmi2CallbackFunctions *cb, fmi2String instanceName)
{
    Dl_info info;
    int rc = 0;
    pthread_mutex_lock(&shim_exit_lock);
    if (!shim_exit_armed) {
        if (dladdr((const void *)&shim_anchor, &info) == 0 || info.dli_fname == NULL ||
            dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) == NULL) {
            shim_log(cb, instanceName, fmi2Error,
                     "cannot keep the FMU's library loaded (dlopen RTLD_NODELETE failed)");
            rc = -1;
        } else {
            *(void **)(&shim_inner_finalize) = dlsym(lib, "finalizePythonInterpreter");
            if (shim_inner_finalize != NULL && atexit(shim_at_exit) != 0) {
                shim_log(cb, instanceName, fmi2Error, "cannot register the exit handler");
                rc = -1;
            } else {
                shim_exit_armed = 1;
            }
        }
    }
    pthread_mutex_unlock(&shim_exit_lock);
    return rc;
}

static void shim_free(Shim *s)
{
    size_t i;
    if (s == NULL) return;
    for (i = 0; i < s->nCategories; ++i) free(s->categories[i]);
    free(s->categories);
    if (s->lib != NULL) dlclose(s->lib);
    free(s);
}

/* --------------------------------------------------------------------------
 * FMI 2.0 API
 * ------------------------------------------------------------------------ */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Shim *s;
    char *path;
    const char *err;

    if (functions == NULL) return NULL;
    if (shim_finalized) {
        shim_log(functions, instanceName, fmi2Error,
                 "fmi2Instantiate: the FMU's Python interpreter was finalized at process exit");
        return NULL;
    }
    s = (Shim *)calloc(1, sizeof *s);
    if (s == NULL) {
        shim_log(functions, instanceName, fmi2Fatal, "out of memory");
        return NULL;
    }
    s->host = *functions;
    s->loggingOn = loggingOn ? fmi2True : fmi2False;
    snprintf(s->instanceName, sizeof s->instanceName, "%s", instanceName ? instanceName : "");

    path = shim_inner_path();
    if (path == NULL) {
        shim_log(functions, instanceName, fmi2Error,
                 "cannot determine the location of the FMU's shared library (dladdr failed)");
        shim_free(s);
        return NULL;
    }
    dlerror();
    s->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (s->lib == NULL) {
        err = dlerror();
        shim_log(functions, instanceName, fmi2Error, "cannot load %s: %s", path,
                 err ? err : "unknown error");
        free(path);
        shim_free(s);
        return NULL;
    }

#define SHIM_RESOLVE(name) *(void **)(&s->api.name) = dlsym(s->lib, #name);
    SHIM_API(SHIM_RESOLVE)
#undef SHIM_RESOLVE

    if (s->api.fmi2Instantiate == NULL || s->api.fmi2FreeInstance == NULL) {
        shim_log(functions, instanceName, fmi2Error,
                 "%s does not export fmi2Instantiate/fmi2FreeInstance", path);
        free(path);
        shim_free(s);
        return NULL;
    }
    free(path);
    if (shim_arm_exit(s->lib, functions, instanceName) != 0) {
        shim_free(s);
        return NULL;
    }

    s->innerCb.logger = shim_logger;
    s->innerCb.allocateMemory = functions->allocateMemory;
    s->innerCb.freeMemory = functions->freeMemory;
    s->innerCb.stepFinished = NULL;          /* asynchronous doStep not supported */
    s->innerCb.componentEnvironment = s;

    s->logged = 0;
    shim_attaching = s;
    s->inner = s->api.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                      &s->innerCb, visible, fmi2True);
    shim_attaching = NULL;
    if (s->inner == NULL) {
        shim_free(s);
        return NULL;
    }
    return (fmi2Component)s;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Shim *s = (Shim *)c;
    if (s == NULL) return;
    s->logged = 0;
    shim_detach(s);
    if (shim_finalized) {  /* the Python slave is gone with the interpreter: ours only */
        shim_log(&s->host, s->instanceName, fmi2Error,
                 "fmi2FreeInstance: the FMU's Python interpreter was finalized at process exit; "
                 "only the shim's instance is freed");
        shim_free(s);
        return;
    }
    if (s->inner != NULL) s->api.fmi2FreeInstance(s->inner);
    shim_free(s);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[])
{
    Shim *s = (Shim *)c;
    size_t i, n = 0;
    char **copy = NULL;
    fmi2Status st = fmi2OK;

    if (s == NULL) return fmi2Error;
    shim_unfast(s);
    if (shim_refused(s, "fmi2SetDebugLogging")) return fmi2Error;
    if (loggingOn && nCategories > 0 && categories != NULL) {
        copy = (char **)calloc(nCategories, sizeof *copy);
        if (copy == NULL) return fmi2Error;
        for (i = 0; i < nCategories; ++i) {
            const char *cat = categories[i] ? categories[i] : "";
            copy[n] = (char *)malloc(strlen(cat) + 1);
            if (copy[n] == NULL) break;
            strcpy(copy[n], cat);
            ++n;
        }
    }
    for (i = 0; i < s->nCategories; ++i) free(s->categories[i]);
    free(s->categories);
    s->categories = copy;
    s->nCategories = n;
    s->loggingOn = loggingOn ? fmi2True : fmi2False;

    /* the inner library keeps logging everything; filtering happens here */
    if (s->api.fmi2SetDebugLogging != NULL) {
        s->logged = 0;
        st = shim_map(s, s->api.fmi2SetDebugLogging(s->inner, fmi2True, 0, NULL));
    }
    return st;
}

#define SHIM_BODY(name, ...)                                                   \
    Shim *s = (Shim *)c;                                                       \
    if (s == NULL) return fmi2Error;                                           \
    if (s->api.name == NULL) return shim_missing(s, #name);                    \
    shim_unfast(s);                                                            \
    if (shim_refused(s, #name)) return fmi2Error;                              \
    s->logged = 0;                                                             \
    return shim_map(s, s->api.name(s->inner, __VA_ARGS__));

#define SHIM_BODY0(name)                                                       \
    Shim *s = (Shim *)c;                                                       \
    if (s == NULL) return fmi2Error;                                           \
    if (s->api.name == NULL) return shim_missing(s, #name);                    \
    shim_unfast(s);                                                            \
    if (shim_refused(s, #name)) return fmi2Error;                              \
    s->logged = 0;                                                             \
    return shim_map(s, s->api.name(s->inner));

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{ SHIM_BODY(fmi2SetupExperiment, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime) }

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{ SHIM_BODY0(fmi2EnterInitializationMode) }

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{ SHIM_BODY0(fmi2ExitInitializationMode) }

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { SHIM_BODY0(fmi2Terminate) }
/* pythonfmu makes a new Python slave: it may attach to the block again */
FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    Shim *s = (Shim *)c;
    fmi2Status st;
    if (s == NULL) return fmi2Error;
    if (s->api.fmi2Reset == NULL) return shim_missing(s, "fmi2Reset");
    shim_detach(s);
    if (shim_finalized) {
        shim_refused(s, "fmi2Reset");
        return fmi2Error;
    }
    s->broken = 0;  /* a new Python slave: a failed sync's state is discarded */
    s->logged = 0;
    shim_attaching = s;
    st = s->api.fmi2Reset(s->inner);
    shim_attaching = NULL;
    return shim_map(s, st);
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    if (c != NULL && shim_fast((Shim *)c) != NULL && fast_get(&((Shim *)c)->fast, vr, nvr, value))
        return fmi2OK;
    { SHIM_BODY(fmi2GetReal, vr, nvr, value) }
}
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[])
{ SHIM_BODY(fmi2GetInteger, vr, nvr, value) }
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[])
{ SHIM_BODY(fmi2GetBoolean, vr, nvr, value) }
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{ SHIM_BODY(fmi2GetString, vr, nvr, value) }

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    if (c != NULL && shim_fast((Shim *)c) != NULL && fast_set(&((Shim *)c)->fast, vr, nvr, value))
        return fmi2OK;
    { SHIM_BODY(fmi2SetReal, vr, nvr, value) }
}
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[])
{ SHIM_BODY(fmi2SetInteger, vr, nvr, value) }
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[])
{ SHIM_BODY(fmi2SetBoolean, vr, nvr, value) }
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[])
{ SHIM_BODY(fmi2SetString, vr, nvr, value) }

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{ SHIM_BODY(fmi2GetFMUstate, FMUstate) }
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{ SHIM_BODY(fmi2SetFMUstate, FMUstate) }
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{ SHIM_BODY(fmi2FreeFMUstate, FMUstate) }
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size)
{ SHIM_BODY(fmi2SerializedFMUstateSize, FMUstate, size) }
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size)
{ SHIM_BODY(fmi2SerializeFMUstate, FMUstate, serializedState, size) }
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate *FMUstate)
{ SHIM_BODY(fmi2DeSerializeFMUstate, serializedState, size, FMUstate) }

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[])
{ SHIM_BODY(fmi2GetDirectionalDerivative, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown) }

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[])
{ SHIM_BODY(fmi2SetRealInputDerivatives, vr, nvr, order, value) }
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[])
{ SHIM_BODY(fmi2GetRealOutputDerivatives, vr, nvr, order, value) }

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    /* served: fmi2OK; pending (other warnings): forwarded, the slave reports them */
    if (c != NULL && shim_fast((Shim *)c) != NULL &&
        fast_step(&((Shim *)c)->fast, currentCommunicationPoint, communicationStepSize) == 1)
        return fmi2OK;
    { SHIM_BODY(fmi2DoStep, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint) }
}
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { SHIM_BODY0(fmi2CancelStep) }

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *value)
{ SHIM_BODY(fmi2GetStatus, k, value) }
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *value)
{ SHIM_BODY(fmi2GetRealStatus, k, value) }
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Integer *value)
{ SHIM_BODY(fmi2GetIntegerStatus, k, value) }
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Boolean *value)
{ SHIM_BODY(fmi2GetBooleanStatus, k, value) }
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k,
                                           fmi2String *value)
{ SHIM_BODY(fmi2GetStringStatus, k, value) }
