/* hsvcs-cdriver: a plain C FMI 2.0 co-simulation host for the cross-check (hsvcs.validation.hostrun).
 *
 *   cdriver [--cycles N] JOB_FILE OUT_FILE
 *
 * JOB_FILE (written by hsvcs.validation.hostrun, whitespace separated):
 *   line 1: unzipped-FMU-folder modelIdentifier guid start step n_steps
 *   "P" lines: parameter start values, "P r VR VALUE" / "P i VR VALUE" / "P s VR TEXT"
 *   "I" line:  "I n VR_1 .. VR_n"   (the inputs)
 *   "O" line:  "O m VR_1 .. VR_m"   (the recorded outputs)
 *   then n_steps + 1 rows of the n input values at t_k = start + k step
 * OUT_FILE: n_steps + 1 rows "t y_1 .. y_m" (%.17g).
 *
 * Sampling as every host of the cross-check does it: set u(t_0) in initialization mode,
 * read the outputs after initialization (row 0); then for each k set u(t_k),
 * doStep(t_k, step) and read the outputs (row k + 1, at t_{k+1}). Messages of the FMU
 * go to stderr. Exit code 0 on success. Needs only libc and libdl: it checks that the
 * native FMU runs without Python.
 *
 * Platforms (docs/native_fmu.md, "Platforms"): the library loaded is
 * binaries/CDRIVER_PLATFORM/<modelIdentifier>CDRIVER_LIB_SUFFIX, both defined by the
 * compile command (hsvcs.validation.hostrun.build_cdriver takes them from
 * hsvcs.native.platforms.PLATFORMS). Compiled with MinGW-w64 (_WIN32) it loads the DLL with
 * LoadLibraryA / GetProcAddress / FreeLibrary and is run under Wine; a job written for
 * it names the folder as a Windows path (Z:/...).
 *
 * --cycles N (1..1000): the whole run N times in this process, each one loading the
 * FMU's library (dlopen), instantiating, running, terminating, freeing the instance and
 * unloading the library (dlclose), as a host does that runs a batch; each cycle's
 * OUT_FILE must equal the first one's byte for byte (else exit code 5). The process
 * then returns from main (exit handlers and library finalizers run). */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#if defined(_WIN32)
#include <windows.h>
typedef HMODULE lib_handle;
static lib_handle lib_open(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(lib_handle lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static int lib_close(lib_handle lib) { return FreeLibrary(lib) ? 0 : 1; }
static const char *lib_error(void)
{
    static char msg[64];
    snprintf(msg, sizeof msg, "Windows error %lu", (unsigned long)GetLastError());
    return msg;
}
#else
#include <dlfcn.h>
typedef void *lib_handle;
static lib_handle lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_handle lib, const char *name) { return dlsym(lib, name); }
static int lib_close(lib_handle lib) { return dlclose(lib); }
static const char *lib_error(void) { return dlerror(); }
#endif
#if !defined(CDRIVER_PLATFORM) || !defined(CDRIVER_LIB_SUFFIX)
#error "compile with -DCDRIVER_PLATFORM=\"<binaries folder>\" -DCDRIVER_LIB_SUFFIX=\".so|.dll\""
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env; (void)category;
    va_start(ap, message);
    fprintf(stderr, "[%d] %s: ", (int)status, name ? name : "");
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void *sym(lib_handle lib, const char *name)
{
    void *f = lib_sym(lib, name);
    if (!f) { fprintf(stderr, "cdriver: the FMU has no %s\n", name); exit(3); }
    return f;
}

static int fail(const char *what, fmi2Status st)
{
    fprintf(stderr, "cdriver: %s returned status %d\n", what, (int)st);
    return 4;
}

#define MAX_VARS 100000L   /* inputs or outputs of a job */
#define MAX_STEPS 100000000L

/* One run of the job (see the header comment): 0 on success, else the exit code. */
static int run_once(const char *job_path, const char *out_path)
{
    char dir[4096], mid[512], guid[512], path[4700], uri[4200], tag[4];
    double start, step;
    long nsteps;
    FILE *job, *out;
    job = fopen(job_path, "r");
    if (!job || fscanf(job, "%4095s %511s %511s %lf %lf %ld", dir, mid, guid, &start, &step,
                       &nsteps) != 6 || nsteps < 0 || nsteps > MAX_STEPS) {
        fprintf(stderr, "cdriver: cannot read the job file %s (or n_steps outside [0, %ld])\n",
                job_path, MAX_STEPS);
        return 2;
    }
    snprintf(path, sizeof path, "%s/binaries/" CDRIVER_PLATFORM "/%s" CDRIVER_LIB_SUFFIX, dir, mid);
    lib_handle lib = lib_open(path);
    if (!lib) { fprintf(stderr, "cdriver: loading %s failed: %s\n", path, lib_error()); return 3; }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)sym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)sym(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)sym(lib, "fmi2SetReal");
    fmi2SetIntegerTYPE *set_int = (fmi2SetIntegerTYPE *)sym(lib, "fmi2SetInteger");
    fmi2SetStringTYPE *set_str = (fmi2SetStringTYPE *)sym(lib, "fmi2SetString");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)sym(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)sym(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)sym(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)sym(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    /* file:///C:/x/resources for a Windows path, file:///x/resources for a POSIX one */
    snprintf(uri, sizeof uri, "file://%s%s/resources", dir[0] == '/' ? "" : "/", dir);
    fmi2Component c = instantiate("cdriver", fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "cdriver: fmi2Instantiate returned NULL\n"); return 4; }
    fmi2Status st = setup(c, fmi2False, 0.0, start, fmi2False, 0.0);
    if (st > fmi2Warning) return fail("fmi2SetupExperiment", st);
    st = enter(c);
    if (st > fmi2Warning) return fail("fmi2EnterInitializationMode", st);

    unsigned nin = 0, nout = 0, *in_vr = NULL, *out_vr = NULL;
    while (fscanf(job, "%3s", tag) == 1) {
        if (strcmp(tag, "P") == 0) {
            char kind[4], text[4096];
            unsigned vr;
            if (fscanf(job, "%3s %u %4095s", kind, &vr, text) != 3) return 2;
            if (kind[0] == 'r') { double v = strtod(text, NULL); st = set_real(c, &vr, 1, &v); }
            else if (kind[0] == 'i') { int v = atoi(text); st = set_int(c, &vr, 1, &v); }
            else { const char *v = strcmp(text, "\"\"") == 0 ? "" : text; st = set_str(c, &vr, 1, &v); }
            if (st > fmi2Warning) return fail("setting a parameter", st);
        } else if (strcmp(tag, "I") == 0 || strcmp(tag, "O") == 0) {
            unsigned n, k, *v;
            if (fscanf(job, "%u", &n) != 1 || n > MAX_VARS) return 2;
            v = (unsigned *)malloc(sizeof(unsigned) * (n ? n : 1));
            if (!v) return 2;
            for (k = 0; k < n; k++) if (fscanf(job, "%u", &v[k]) != 1) return 2;
            if (tag[0] == 'I') { free(in_vr); nin = n; in_vr = v; }  /* a repeated I line: the last */ else { nout = n; out_vr = v; break; }
        } else {
            fprintf(stderr, "cdriver: unknown job line '%s'\n", tag);
            return 2;
        }
    }
    if (!in_vr || !out_vr) { fprintf(stderr, "cdriver: the job has no I or O line\n"); return 2; }
    double *u = (double *)malloc(sizeof(double) * (nin ? nin : 1));
    double *y = (double *)malloc(sizeof(double) * (nout ? nout : 1));
    if (!u || !y) { fprintf(stderr, "cdriver: out of memory\n"); return 2; }
    out = fopen(out_path, "w");
    if (!out) { fprintf(stderr, "cdriver: cannot write %s\n", out_path); return 2; }
    for (long k = 0; k <= nsteps; k++) {
        const double t = start + (double)k * step;
        for (unsigned j = 0; j < nin; j++)
            if (fscanf(job, "%lf", &u[j]) != 1) { fprintf(stderr, "cdriver: short input table\n"); return 2; }
        if (k == 0) {
            st = set_real(c, in_vr, nin, u);
            if (st > fmi2Warning) return fail("fmi2SetReal", st);
            st = exit_init(c);
            if (st > fmi2Warning) return fail("fmi2ExitInitializationMode", st);
            st = get_real(c, out_vr, nout, y);
            if (st > fmi2Warning) return fail("fmi2GetReal", st);
            fprintf(out, "%.17g", t);
            for (unsigned j = 0; j < nout; j++) fprintf(out, " %.17g", y[j]);
            fprintf(out, "\n");
        }
        if (k == nsteps) break;
        st = set_real(c, in_vr, nin, u);
        if (st > fmi2Warning) return fail("fmi2SetReal", st);
        st = do_step(c, t, step, fmi2True);
        if (st > fmi2Warning) return fail("fmi2DoStep", st);
        st = get_real(c, out_vr, nout, y);
        if (st > fmi2Warning) return fail("fmi2GetReal", st);
        fprintf(out, "%.17g", start + (double)(k + 1) * step);
        for (unsigned j = 0; j < nout; j++) fprintf(out, " %.17g", y[j]);
        fprintf(out, "\n");
    }
    fclose(out);
    st = terminate(c);
    if (st > fmi2Warning) return fail("fmi2Terminate", st);
    free_instance(c);
    free(u); free(y); free(in_vr); free(out_vr);
    fclose(job);
    if (lib_close(lib) != 0) { fprintf(stderr, "cdriver: unloading failed: %s\n", lib_error()); return 3; }
    return 0;
}

/* 1 if the files a and b have the same bytes (and can be read). */
static int same_file(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    int ca = 0, cb = 0, same = fa && fb;
    while (same) {
        ca = fgetc(fa);
        cb = fgetc(fb);
        if (ca != cb) same = 0;
        else if (ca == EOF) break;
    }
    if (fa) fclose(fa);
    if (fb) fclose(fb);
    return same;
}

int main(int argc, char **argv)
{
    long cycles = 1, k;
    int a = 1, rc;
    char again[4200];
    if (argc == 5 && strcmp(argv[1], "--cycles") == 0) {
        char *end = NULL;
        cycles = strtol(argv[2], &end, 10);
        if (end == argv[2] || *end != '\0' || cycles < 1 || cycles > 1000) {
            fprintf(stderr, "cdriver: --cycles %s: expected an integer in [1, 1000]\n", argv[2]);
            return 2;
        }
        a = 3;
    } else if (argc != 3) {
        fprintf(stderr, "usage: cdriver [--cycles N] JOB_FILE OUT_FILE\n");
        return 2;
    }
    if (snprintf(again, sizeof again, "%s.again", argv[a + 1]) >= (int)sizeof again) {
        fprintf(stderr, "cdriver: OUT_FILE path too long\n");
        return 2;
    }
    for (k = 0; k < cycles; k++) {
        rc = run_once(argv[a], k == 0 || cycles == 1 ? argv[a + 1] : again);
        if (rc != 0) {
            fprintf(stderr, "cdriver: cycle %ld of %ld failed\n", k + 1, cycles);
            return rc;
        }
        if (k > 0 && !same_file(argv[a + 1], again)) {
            fprintf(stderr, "cdriver: cycle %ld wrote other results than cycle 1\n", k + 1);
            return 5;
        }
    }
    if (cycles > 1) remove(again);
    return 0;
}
