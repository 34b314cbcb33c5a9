/* native_driver.c -- a minimal FMI 2.0 Co-Simulation host (dlopen) for the
 * tests and the benchmark of the native HSVControlSurface FMU. No Python.
 *
 *   native_driver LIB GUID NSTEPS MODE VR_TIP VR_LIFT VR_MOMENT VR_QMODAL1 VR_CONFIG [CONFIG]
 *                 [VR_HEATING HEATING [VR_TSTEP THERMAL_STEP]]
 *
 * MODE "print": steps the scenario below at h = 1e-3 s and prints
 * "t tip lift pivot_moment q_modal[1]" per step (%.17g); "moving" / "constant" / "ramp":
 * times NSTEPS steps (set inputs, doStep, get outputs) and prints
 * "us_per_step X". Scenario (moving): alpha = 0.02 sin(2 pi 0.5 t) with its
 * derivatives, mach = 8 + 0.2 t, q_inf = 5e4 (1 - 0.01 t), a_inf = 295 - 0.1 t,
 * delta_T = 5 t; constant: the same with the flight condition frozen at t = 0;
 * ramp: the flight condition frozen, delta_T = 5 t (a heating ramp); "aero" / "aeroprint":
 * as "moving" / "print" with delta_T = 0 (for heating = 'aerodynamic', set by the optional
 * VR_HEATING HEATING, and its thermal_step [s] by VR_TSTEP THERMAL_STEP; CONFIG "" keeps
 * the default configuration). */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s] %d %s: %s\n", name, (int)status, category, message);
}

#define LOAD(T, f) T *f = (T *)dlsym(lib, #f); if (!f) { fprintf(stderr, "missing %s\n", #f); return 2; }

static void inputs(double t, int moving, double u[9]) {
    const double w = 2.0 * 3.141592653589793 * 0.5, tc = moving == 1 || moving == 3 ? t : 0.0;
    u[0] = 0.02 * sin(w * t);
    u[1] = 0.02 * w * cos(w * t);
    u[2] = -0.02 * w * w * sin(w * t);
    u[3] = 0.0;
    u[4] = 0.0;
    u[5] = 8.0 + 0.2 * tc;
    u[6] = 5e4 * (1.0 - 0.01 * tc);
    u[7] = moving == 3 ? 0.0 : 5.0 * (moving ? t : 0.0);
    u[8] = 295.0 - 0.1 * tc;
}

int main(int argc, char **argv) {
    void *lib;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    const fmi2ValueReference vin[9] = {0, 1, 2, 3, 4, 5, 6, 7, 8};
    fmi2ValueReference vout[4];
    double u[9], y[4], h = 1e-3;
    int k, nsteps, print, moving, aero;
    struct timespec t0, t1;
    if (argc < 10) {
        fprintf(stderr, "usage: %s LIB GUID NSTEPS print|moving|constant|ramp|aero|aeroprint VR_TIP VR_LIFT "
                "VR_MOMENT VR_QMODAL1 VR_CONFIG [CONFIG [VR_HEATING HEATING [VR_TSTEP THERMAL_STEP]]]\n", argv[0]);
        return 2;
    }
    nsteps = atoi(argv[3]);
    aero = strcmp(argv[4], "aero") == 0 || strcmp(argv[4], "aeroprint") == 0;
    print = strcmp(argv[4], "print") == 0 || strcmp(argv[4], "aeroprint") == 0;
    moving = aero ? 3 : strcmp(argv[4], "constant") == 0 ? 0 : (strcmp(argv[4], "ramp") == 0 ? 2 : 1);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    {
        LOAD(fmi2InstantiateTYPE, fmi2Instantiate)
        LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment)
        LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)
        LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)
        LOAD(fmi2SetRealTYPE, fmi2SetReal)
        LOAD(fmi2GetRealTYPE, fmi2GetReal)
        LOAD(fmi2SetStringTYPE, fmi2SetString)
        LOAD(fmi2DoStepTYPE, fmi2DoStep)
        LOAD(fmi2TerminateTYPE, fmi2Terminate)
        LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance)
        for (k = 0; k < 4; k++) vout[k] = (fmi2ValueReference)atoi(argv[5 + k]);
        c = fmi2Instantiate("driver", fmi2CoSimulation, argv[2], "file:///tmp", &cb, fmi2False, fmi2False);
        if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
        if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 4;
        if (fmi2EnterInitializationMode(c) != fmi2OK) return 4;
        if (argc > 10 && argv[10][0]) {
            const fmi2ValueReference vcfg = (fmi2ValueReference)atoi(argv[9]);
            fmi2String s = argv[10];
            if (fmi2SetString(c, &vcfg, 1, &s) != fmi2OK) return 4;
        }
        if (argc > 12) {
            const fmi2ValueReference vh = (fmi2ValueReference)atoi(argv[11]);
            fmi2String s = argv[12];
            if (fmi2SetString(c, &vh, 1, &s) != fmi2OK) return 4;
        }
        if (argc > 14) {
            const fmi2ValueReference vt = (fmi2ValueReference)atoi(argv[13]);
            const double ts = atof(argv[14]);
            if (fmi2SetReal(c, &vt, 1, &ts) != fmi2OK) return 4;
        }
        inputs(0.0, moving, u);
        if (fmi2SetReal(c, vin, 9, u) != fmi2OK) return 4;
        if (fmi2ExitInitializationMode(c) != fmi2OK) return 4;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < nsteps; k++) {
            const double t = k * h;
            inputs(t, moving, u);
            if (fmi2SetReal(c, vin, 9, u) != fmi2OK) return 5;
            if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) return 5;
            if (fmi2GetReal(c, vout, 4, y) != fmi2OK) return 5;
            if (print) printf("%.17g %.17g %.17g %.17g %.17g\n", (k + 1) * h, y[0], y[1], y[2], y[3]);
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        if (!print)
            printf("us_per_step %.4f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / 1e3 / nsteps);
        fmi2Terminate(c);
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    return 0;
}
