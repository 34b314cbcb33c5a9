/* trivial_model.c -- the benchmark's reference model on the generic FMI layer:
 * one input u (vr 0), one output y = u (vr 1), no states. Written by the
 * hsvcs native FMU generator (hsvcs.native.generator). */
#include <string.h>
#include "fmu_model.h"

typedef struct { double u; } Model;

size_t model_size(void) { return sizeof(Model); }
size_t model_work_size(void) { return 0; }
size_t model_cache_size(void) { return 0; }
void model_reset(Instance *I) { memset(I->model, 0, sizeof(Model)); }
fmi2Status model_exit_init(Instance *I) { (void)I; return fmi2OK; }
fmi2Status model_get_real(Instance *I, fmi2ValueReference vr, fmi2Real *v) {
    if (vr > 1) return fmi2Error;
    *v = ((Model *)I->model)->u;
    return fmi2OK;
}
fmi2Status model_set_real(Instance *I, fmi2ValueReference vr, fmi2Real v) {
    if (vr != 0) return fmi2Error;
    ((Model *)I->model)->u = v;
    return fmi2OK;
}
fmi2Status model_get_integer(Instance *I, fmi2ValueReference vr, fmi2Integer *v) { (void)I; (void)vr; (void)v; return fmi2Error; }
fmi2Status model_set_integer(Instance *I, fmi2ValueReference vr, fmi2Integer v) { (void)I; (void)vr; (void)v; return fmi2Error; }
fmi2Status model_get_boolean(Instance *I, fmi2ValueReference vr, fmi2Boolean *v) { (void)I; (void)vr; (void)v; return fmi2Error; }
fmi2Status model_set_boolean(Instance *I, fmi2ValueReference vr, fmi2Boolean v) { (void)I; (void)vr; (void)v; return fmi2Error; }
fmi2Status model_get_string(Instance *I, fmi2ValueReference vr, fmi2String *v) { (void)I; (void)vr; (void)v; return fmi2Error; }
fmi2Status model_set_string(Instance *I, fmi2ValueReference vr, fmi2String v) { (void)I; (void)vr; (void)v; return fmi2Error; }
fmi2Status model_do_step(Instance *I, double t, double h) { I->time = t + h; return fmi2OK; }
fmi2Status model_get_states(Instance *I, double *x, size_t nx) { (void)I; (void)x; (void)nx; return fmi2OK; }
fmi2Status model_set_states(Instance *I, const double *x, size_t nx) { (void)I; (void)x; (void)nx; return fmi2OK; }
fmi2Status model_derivatives(Instance *I, double *dx, size_t nx) { (void)I; (void)dx; (void)nx; return fmi2OK; }
fmi2Status model_nominals(Instance *I, double *x, size_t nx) { (void)I; (void)x; (void)nx; return fmi2OK; }
fmi2Status model_directional(Instance *I, const fmi2ValueReference unknown[], size_t nu,
                             const fmi2ValueReference known[], size_t nk,
                             const double dv_known[], double dv_unknown[]) {
    size_t a, b;
    (void)I;
    for (a = 0; a < nu; a++) {
        dv_unknown[a] = 0.0;
        if (unknown[a] == 1) for (b = 0; b < nk; b++) if (known[b] == 0) dv_unknown[a] += dv_known[b];
    }
    return fmi2OK;
}
int model_check_state(const void *state, char *why, size_t len) {
    (void)state; (void)why; (void)len;   /* one double u: the input as set, any value */
    return 0;
}
