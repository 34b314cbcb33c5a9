/* runtime_api.c -- the compiled runtime of the pythonfmu FMU (libhsvcs_runtime):
 * the native FMU's held-input stepper (hsvcs_model.c) over a configuration
 * handed in at run time, for hsvcs.fmu.compiled (ctypes). Written by the hsvcs
 * native FMU generator (hsvcs.native.generator); the project's own code, C99.
 *
 * One translation unit with hsvcs_model.c (included below with HSVN_RUNTIME
 * defined), so it reaches the stepper's static functions without widening the
 * model file's interface; config_of() of an instance is then the configuration
 * of its Runtime. The caller (the pythonfmu FMU's SlaveCore) keeps the FMU
 * state (x, the inputs, the held condition), checks the inputs and logs; a
 * call here is a pure function of (x, inputs, held, h), like the native FMU's
 * step: the caches hold values under their full keys.
 *
 * Exported (everything else is local: a linker version script): hsvrt_*. */
#define HSVN_RUNTIME 1
#include <stdlib.h>
#include "hsvcs_model.c"

#if defined(_WIN32)
#define RT_EXPORT __declspec(dllexport)
#else
#define RT_EXPORT __attribute__((visibility("default")))
#endif

/* bump when a signature or the array layout below changes (hsvcs.fmu.compiled.ABI) */
#define HSVRT_ABI 3
/* hsvrt_step's results besides 0 (the linalg codes of the step matrix are negative
 * or ZOH_TOO_LARGE / LINALG_NOT_FINITE: hsvcs.fmu.compiled reads them as "not formed") */
#define HSVRT_OVERFLOW 1000       /* max |x+| >= x_max or NaN: the state is kept */
#define HSVRT_BAD_CALL 1001       /* h, an input or the state not finite / out of range */
#define HSVRT_HEAT 1002           /* aerodynamic mode: the field cannot be advanced (hsvrt_why) */
#define HSVRT_EDGE 1003           /* local piston theory: no edge flow at the inputs (hsvrt_why) */
#define HSVRT_THERMAL_SCALARS 12  /* hsvrt_set_thermal's scalars (hsvcs.fmu.compiled.thermal_tables) */

typedef struct {
    Instance I;                 /* first: runtime_config() casts back */
    HsvConfig cfg;
    double *arrays;             /* the configuration's tables, owned */
    double x_max;
    HsvThermal th;              /* aerodynamic mode (hsvrt_set_thermal): cfg.thermal */
    double *th_arrays;          /* its tables, owned */
    char why[2048];             /* the message of the last HSVRT_HEAT or HSVRT_EDGE */
} Runtime;

static const HsvConfig *runtime_config(const Instance *I) { return &((const Runtime *)I)->cfg; }

/* the doubles of the tables of an n-mode configuration, in hsvcs.fmu.compiled.config_arrays'
 * order: K, KT1 (n x n), damping, stiffness (3 x (n+2) x n), forcing (3 x (n+2) x 2),
 * inertial (n x 2), tip, cs (n) */
static size_t tables_len(int n) {
    const size_t N = (size_t)n;
    return 2 * N * N + 2 * 3 * (N + 2) * N + 3 * (N + 2) * 2 + 2 * N + 2 * N;
}

RT_EXPORT int hsvrt_abi(void) { return HSVRT_ABI; }
RT_EXPORT int hsvrt_nmax(void) { return NMAX; }
RT_EXPORT int hsvrt_nin(void) { return NIN; }
RT_EXPORT int hsvrt_nout(void) { return 3 + 2 * N_EXPOSED; }
RT_EXPORT size_t hsvrt_tables_len(int n) { return n >= 1 && n <= NMAX ? tables_len(n) : 0; }

RT_EXPORT void hsvrt_free(void *p) {
    Runtime *rt = (Runtime *)p;
    if (!rt) return;
    free(rt->I.model);
    free(rt->I.work);
    free(rt->I.cache);
    free(rt->arrays);
    free(rt->th_arrays);
    free(rt);
}

/* A runtime instance of an n-mode configuration (piston order, gamma of piston
 * theory, buckling temperature t_buckling [K] if has_buckling, thickness ratio tau_w
 * of the validity warnings), its tables (len doubles, copied: nothing the caller
 * owns is read after this call) and the state bound x_max of a step; NULL if a value
 * is out of range or not finite, or memory is short. */
RT_EXPORT void *hsvrt_new(int n, int order, double gamma, int has_buckling, double t_buckling,
                          double tau_w, const double *tables, size_t len, double x_max) {
    Runtime *rt;
    Model *m;
    size_t i;
    if (n < 1 || n > NMAX || order < IPAR_LO[1] || order > IPAR_HI[1] || !tables) return NULL;
    if (len != tables_len(n) || !is_finite(gamma) || !is_flag(has_buckling) || !is_finite(t_buckling))
        return NULL;
    if (!(tau_w > 0.0 && tau_w <= DBL_BIG)) return NULL;
    if (!(x_max > 0.0 && x_max <= DBL_BIG)) return NULL;
    for (i = 0; i < len; i++) if (!is_finite(tables[i])) return NULL;
    rt = (Runtime *)calloc(1, sizeof *rt);
    if (!rt) return NULL;
    rt->I.model = calloc(1, model_size());
    rt->I.work = calloc(1, model_work_size());
    rt->I.cache = calloc(1, model_cache_size());
    rt->arrays = (double *)malloc(sizeof(double) * len);
    if (!rt->I.model || !rt->I.work || !rt->I.cache || !rt->arrays) { hsvrt_free(rt); return NULL; }
    memcpy(rt->arrays, tables, sizeof(double) * len);
    {
        const size_t N = (size_t)n, nt = N + 2;
        double *a = rt->arrays;
        HsvConfig *c = &rt->cfg;
        c->name = "runtime";
        c->n = n;
        c->gamma = gamma;
        c->thickness_ratio = tau_w;
        c->piston_order = order;
        c->has_buckling = has_buckling;
        c->buckling_t_ref = t_buckling;
        c->temperature_profile = "";
        c->damping_text = "";
        c->K = a; a += N * N;
        c->KT1 = a; a += N * N;
        c->damping = a; a += 3 * nt * N;
        c->stiffness = a; a += 3 * nt * N;
        c->forcing = a; a += 3 * nt * 2;
        c->inertial = a; a += 2 * N;
        c->tip = a; a += N;
        c->cs = a;
    }
    rt->I.phase = PHASE_STEP;
    rt->x_max = x_max;
    model_reset(&rt->I);            /* start inputs; no logger: fmu_log is silent */
    m = M_(&rt->I);
    m->cfg = 0;                     /* initialized: config_of() is rt->cfg */
    m->n = n;
    m->order = order;
    return rt;
}

/* the instance's model at the caller's state z = [x; u] (2n + NU) and inputs inp
 * (NIN, value-reference order); 0 if they are finite and within the inputs' ranges */
static int load(Runtime *rt, const double *z, const double *inp) {
    Model *m = M_(&rt->I);
    const int n2 = 2 * m->n;
    int i;
    for (i = 0; i < n2; i++) if (!is_finite(z[i])) return 1;
    memcpy(m->x, z, sizeof(double) * (size_t)n2);
    memcpy(m->inp, inp, sizeof m->inp);
    m->y_ok = 0;
    return inputs_ok(m) ? 0 : 1;
}

/* y (hsvrt_nout()): tip, Q[1..N_EXPOSED], lift, pivot_moment, q_modal[1..N_EXPOSED] */
static void outputs(Runtime *rt, double *y) {
    Model *m = M_(&rt->I);
    evaluate_outputs(&rt->I);
    memcpy(y, m->y, sizeof m->y);
}

/* One step h [s] from z with the inputs inp held; held: the flight condition of inp
 * (mach, q_inf, a_inf; local piston theory: alpha too) was also held over the previous
 * step (the FMU state's). 0: z[0 .. 2n) is the new x,
 * y the outputs there and *warn the validity warnings that hold for inp (bit k: the
 * native FMU's W_* = hsvcs.fmu.monitor.WARNING_KINDS[k], by the native FMU's own
 * checks; the caller logs the episodes that start, with its messages); else z, y and
 * *warn are not written: HSVRT_OVERFLOW, HSVRT_BAD_CALL, HSVRT_HEAT, HSVRT_EDGE (local
 * piston theory, hsvrt_set_local: a detached shock or an expansion to vacuum at the
 * inputs, hsvrt_why the native FMU's message = hsvcs.fmu.monitor's) or the linalg code
 * of the step matrix that cannot be formed. */
RT_EXPORT int hsvrt_step(void *p, double *z, const double *inp, int held, double h, double *y, int *warn) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    double *xn;
    int i, k, rc, n2, bits = 0, due = 0;
    double elapsed = 0.0;
    if (!rt || !z || !inp || !y || !warn || !is_flag(held) || !(h > 0.0 && h <= DBL_BIG)) return HSVRT_BAD_CALL;
    if (load(rt, z, inp) != 0) return HSVRT_BAD_CALL;
    m = M_(&rt->I);
    n2 = 2 * m->n;
    m->has_held = held;
    m->held[0] = inp[IN_MACH]; m->held[1] = inp[IN_Q]; m->held[2] = inp[IN_A];
    m->held[3] = key_alpha(m);   /* the caller's held covers alpha too (local theory) */
    /* local piston theory: the edge flow at the input alpha (the native FMU's check) */
    if (local_error(&rt->I, rt->why, sizeof rt->why)) return HSVRT_EDGE;
    /* the aerodynamic mode: the field of the last update steps x; the next one, if due,
     * at these inputs (kept only if the step succeeds) */
    if (m->heat_on && heat_advance(&rt->I, h, &due, &elapsed, rt->why, sizeof rt->why)) return HSVRT_HEAT;
    xn = W_(&rt->I)->v[7];
    if ((rc = advance(&rt->I, h, xn)) != 0) return rc;
    for (i = 0; i < n2; i++) {
        const double a = fabs(xn[i]);
        if (!(a < rt->x_max)) return HSVRT_OVERFLOW;     /* NaN too */
    }
    memcpy(m->x, xn, sizeof(double) * (size_t)n2);
    memcpy(z, xn, sizeof(double) * (size_t)n2);
    m->y_ok = 0;
    outputs(rt, y);
    if (m->heat_on) {
        m->elapsed = elapsed;
        if (due) {
            memcpy(m->field, W_(&rt->I)->field, sizeof(double) * (size_t)rt->th.n_cells);
            hsv_heat_coefficients(&rt->th, m->field, m->kc);
        }
        /* AerodynamicHeating.update_warnings' conditions: bits NWARN (delta_T set) and
         * NWARN + 1 (the field buckles the model) */
        bits |= (inp[IN_T] != 0.0 ? 1 : 0) << NWARN;
        bits |= (heat_buckled(&rt->I) ? 1 : 0) << (NWARN + 1);
    }
    /* warnings() with every episode taken as open: it logs nothing (and formats nothing),
     * and leaves in m->warned the conditions that hold */
    for (k = 0; k < NWARN; k++) m->warned[k] = 1;
    (void)warnings(&rt->I);
    for (k = 0; k < NWARN; k++) bits |= (m->warned[k] ? 1 : 0) << k;
    *warn = bits;
    return 0;
}

/* The outputs at z and inp (after the inputs changed behind a step): 0, or
 * HSVRT_BAD_CALL / HSVRT_EDGE (y not written). */
RT_EXPORT int hsvrt_outputs(void *p, const double *z, const double *inp, double *y) {
    Runtime *rt = (Runtime *)p;
    if (!rt || !z || !inp || !y || load(rt, z, inp) != 0) return HSVRT_BAD_CALL;
    if (local_error(&rt->I, rt->why, sizeof rt->why)) return HSVRT_EDGE;
    outputs(rt, y);
    return 0;
}

/* th's scalars from hsvcs.fmu.compiled.thermal_tables' HSVRT_THERMAL_SCALARS values (checked
 * by the caller): chord, thickness ratio, transition Reynolds number, T0, k h / dx^2, heat
 * capacity, radiation, the two exponents m, the two weight factors, the profile norm */
static void thermal_scalars(HsvThermal *th, int n_cells, const double *scalars) {
    th->n_cells = n_cells;
    th->chord = scalars[0];
    th->thickness_ratio = scalars[1];
    th->transition_reynolds = scalars[2];
    th->t0 = scalars[3];
    th->kh_dx2 = scalars[4];
    th->heat_capacity = scalars[5];
    th->radiation = scalars[6];
    th->m[0] = scalars[7]; th->m[1] = scalars[8];
    th->weight_factor[0] = scalars[9]; th->weight_factor[1] = scalars[10];
    th->profile_norm = scalars[11];
}

/* The aerodynamic mode (hsvcs.fmu.heating.AerodynamicHeating) for this instance: the
 * thermal model of hsvcs.fmu.compiled.thermal_tables -- n_cells, nkt, the
 * HSVRT_THERMAL_SCALARS scalars (chord [m], tau_w, Re_tr, T_0 [K], k h / dx^2 [W/(m^2
 * K)], rho c h [J/(m^2 K)], 2 eps sigma [W/(m^2 K^4)], m of the two regimes, their weight
 * factors [1/m], the profile norm) and the tables powers (2 x (n_cells + 1)), projection
 * (nkt x n_cells), modal_kt (nkt x n x n), profile_weights (n_cells), len doubles,
 * copied -- updated every thermal_step [s]; the field starts uniform at T_0. 0, or
 * HSVRT_BAD_CALL (nothing changed) if a size or value is out of range or not finite. */
RT_EXPORT int hsvrt_set_thermal(void *p, int n_cells, int nkt, const double *scalars, const double *tables,
                                size_t len, double thermal_step) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    HsvThermal *th;
    double *a;
    size_t i, N, NC;
    if (!rt || !scalars || !tables || n_cells < 2 || n_cells > HEAT_NCELLS_MAX || nkt < 1 || nkt > HEAT_NKT_MAX)
        return HSVRT_BAD_CALL;
    m = M_(&rt->I);
    N = (size_t)m->n;
    NC = (size_t)n_cells;
    if (len != 2 * (NC + 1) + (size_t)nkt * NC + (size_t)nkt * N * N + NC) return HSVRT_BAD_CALL;
    if (!(thermal_step > 0.0 && thermal_step <= DBL_BIG)) return HSVRT_BAD_CALL;
    for (i = 0; i < HSVRT_THERMAL_SCALARS; i++) if (!is_finite(scalars[i])) return HSVRT_BAD_CALL;
    for (i = 0; i < len; i++) if (!is_finite(tables[i])) return HSVRT_BAD_CALL;
    if (!(scalars[0] > 0.0) || !(scalars[11] > 0.0)) return HSVRT_BAD_CALL;  /* chord, profile norm */
    a = (double *)malloc(sizeof(double) * len);
    if (!a) return HSVRT_BAD_CALL;
    memcpy(a, tables, sizeof(double) * len);
    free(rt->th_arrays);
    rt->th_arrays = a;
    th = &rt->th;
    thermal_scalars(th, n_cells, scalars);
    th->nkt = nkt;
    th->powers = a; a += 2 * (NC + 1);
    th->projection = a; a += (size_t)nkt * NC;
    th->modal_kt = a; a += (size_t)nkt * N * N;
    th->profile_weights = a;
    rt->cfg.thermal = th;
    memset(C_(&rt->I), 0, model_cache_size());     /* nothing cached under another field */
    heat_clear(m);
    m->heat_on = 1;
    m->rpar[RPAR_TSTEP] = thermal_step;
    for (i = 0; i < NC; i++) m->field[i] = th->t0;
    hsv_heat_coefficients(th, m->field, m->kc);
    return 0;
}

/* the message of the last hsvrt_step that returned HSVRT_HEAT */
RT_EXPORT const char *hsvrt_why(void *p) { return p ? ((Runtime *)p)->why : ""; }

/* The field [K] (n = n_cells values), the time elapsed since its update [s] and the
 * wall temperatures of hsvcs.fmu.heating.AerodynamicHeating.outputs (out4: T_wall_max,
 * T_wall_mean, T_leading_edge, delta_T_equivalent [K]; may be NULL); 0, or
 * HSVRT_BAD_CALL if the instance has no field of n cells. */
RT_EXPORT int hsvrt_get_field(void *p, double *field, int n, double *elapsed, double *out4) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    if (!rt || !field || !elapsed) return HSVRT_BAD_CALL;
    m = M_(&rt->I);
    if (!m->heat_on || n != rt->th.n_cells) return HSVRT_BAD_CALL;
    memcpy(field, m->field, sizeof(double) * (size_t)n);
    *elapsed = m->elapsed;
    if (out4) memcpy(out4, heat_of_field(&rt->I)->out, sizeof(double) * 4);
    return 0;
}

/* Make field (n = n_cells values [K], finite) and elapsed [s] (finite, >= 0) the
 * instance's (a restored FMU state); 0, or HSVRT_BAD_CALL (nothing changed). */
RT_EXPORT int hsvrt_set_field(void *p, const double *field, int n, double elapsed) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    int i;
    if (!rt || !field) return HSVRT_BAD_CALL;
    m = M_(&rt->I);
    if (!m->heat_on || n != rt->th.n_cells || !(elapsed >= 0.0 && elapsed <= DBL_BIG)) return HSVRT_BAD_CALL;
    for (i = 0; i < n; i++) if (!is_finite(field[i])) return HSVRT_BAD_CALL;
    memcpy(m->field, field, sizeof(double) * (size_t)n);
    m->elapsed = elapsed;
    hsv_heat_coefficients(&rt->th, m->field, m->kc);
    return 0;
}

/* Local piston theory (aero_theory = 'local', hsvcs.model.aero.local_weights) for this
 * instance, on = 1, or the classical piston theory of hsvrt_new's order, on = 0: the edge
 * flow of native/c/edgeflow.c on the double wedge of hsvrt_new's tau_w at the input
 * alpha weights the same tables (hsvcs_model.c, local_weights), alpha joins the condition
 * keys and the validity warnings are local piston theory's own (a near-sonic face). The
 * gas is the edge flow's (edgeflow_data.h: EDGE_GAMMA, EDGE_R), as in hsvcs.model.edgeflow.
 * 0, or HSVRT_BAD_CALL (nothing changed) if on is not 0 or 1 or the thickness ratio is not
 * a double wedge's (0 <= tau_w < 1). */
RT_EXPORT int hsvrt_set_local(void *p, int on) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    int k;
    if (!rt || !is_flag(on)) return HSVRT_BAD_CALL;
    if (on && !(rt->cfg.thickness_ratio >= 0.0 && rt->cfg.thickness_ratio < 1.0)) return HSVRT_BAD_CALL;
    m = M_(&rt->I);
    rt->cfg.local_theory = on;
    m->order = on ? ORDER_LOCAL : rt->cfg.piston_order;
    for (k = 0; k < NWARN; k++) m->warned[k] = 0;
    memset(C_(&rt->I), 0, model_cache_size());     /* nothing cached under the other theory */
    return 0;
}

/* ---- the field alone: hsvcs heating and the heating study (hsvcs.fmu.compiled.
 * CompiledThermal; issue 21). A thermal-only instance steps the chordwise field of
 * aeroheat.c at a flight condition per step, as hsvcs.analysis.heating_history does in
 * Python (PlateThermal.condition, then one PlateThermal.step), without a structural model. */

#define HSVRT_STEP_COLUMNS 5    /* a step's row: h [s], mach, q_inf [Pa], a_inf [m/s], alpha [rad] */

typedef struct {
    HsvThermal th;
    double *powers;             /* th.powers, owned */
    HsvHeatCond cond;           /* the condition of key (ok) */
    double key[4];
    int ok;
    HsvHeatWork work;
    double buf[2][HEAT_NCELLS_MAX];
    char why[512];              /* the message of the last failed hsvrt_thermal_steps */
} ThermalRun;

/* the largest n_cells of hsvrt_thermal_new (the library's HEAT_NCELLS_MAX) */
RT_EXPORT int hsvrt_thermal_cells_max(void) { return HEAT_NCELLS_MAX; }

RT_EXPORT void hsvrt_thermal_free(void *p) {
    ThermalRun *t = (ThermalRun *)p;
    if (!t) return;
    free(t->powers);
    free(t);
}

/* A thermal-only instance of n_cells (2 .. HEAT_NCELLS_MAX) cells: hsvrt_set_thermal's
 * n_scalars = HSVRT_THERMAL_SCALARS scalars (hsvcs.fmu.compiled.thermal_tables) and its
 * first table, the cell edges' powers (2 x (n_cells + 1) = len doubles, copied); NULL if a
 * size or count is out of range, a value not finite, the chord, rho c h or the profile norm not > 0, k h / dx^2
 * or 2 eps sigma < 0, or memory is short. */
RT_EXPORT void *hsvrt_thermal_new(int n_cells, const double *scalars, size_t n_scalars,
                                  const double *powers, size_t len) {
    ThermalRun *t;
    HsvThermal *th;
    size_t i;
    if (!scalars || !powers || n_cells < 2 || n_cells > HEAT_NCELLS_MAX) return NULL;
    if (n_scalars != HSVRT_THERMAL_SCALARS) return NULL;
    if (len != 2 * ((size_t)n_cells + 1)) return NULL;
    for (i = 0; i < HSVRT_THERMAL_SCALARS; i++) if (!is_finite(scalars[i])) return NULL;
    for (i = 0; i < len; i++) if (!is_finite(powers[i])) return NULL;
    if (!(scalars[0] > 0.0) || !(scalars[5] > 0.0) || !(scalars[11] > 0.0)) return NULL;
    if (!(scalars[4] >= 0.0) || !(scalars[6] >= 0.0)) return NULL;
    t = (ThermalRun *)calloc(1, sizeof *t);
    if (!t) return NULL;
    t->powers = (double *)malloc(sizeof(double) * len);
    if (!t->powers) { hsvrt_thermal_free(t); return NULL; }
    memcpy(t->powers, powers, sizeof(double) * len);
    th = &t->th;
    thermal_scalars(th, n_cells, scalars);
    th->powers = t->powers;
    th->nkt = 0;                /* no KT: the projection, modal KT and profile are not read */
    return t;
}

/* Advance field (n = n_cells values [K], finite) in place by count (1 .. HEAT_MAX_STEPS)
 * ROS2 steps, step k at the row steps[HSVRT_STEP_COLUMNS k ..] = h [s] (> 0), mach,
 * q_inf [Pa], a_inf [m/s], alpha [rad] nose up, the condition held over the step. 0: field
 * is the new one; else field is unchanged, *done is the index of the step that failed (0
 * for a bad call) and hsvrt_thermal_why says why: HSVRT_BAD_CALL (a size, h or the field
 * out of range or not finite) or HSVRT_HEAT (the edge flow at the step's condition, or the
 * step itself, failed). */
RT_EXPORT int hsvrt_thermal_steps(void *p, double *field, int n, int count, const double *steps, int *done) {
    ThermalRun *t = (ThermalRun *)p;
    const double *cur;
    int i, k, rc;
    if (!t) return HSVRT_BAD_CALL;
    if (!done) { snprintf(t->why, sizeof t->why, "no step index pointer"); return HSVRT_BAD_CALL; }
    *done = 0;
    if (!field || !steps || n != t->th.n_cells || count < 1 || count > HEAT_MAX_STEPS) {
        snprintf(t->why, sizeof t->why, "%d cells and %d steps: the instance takes %d cells and 1 to %d steps",
                 n, count, t->th.n_cells, HEAT_MAX_STEPS);
        return HSVRT_BAD_CALL;
    }
    for (i = 0; i < n; i++)
        if (!is_finite(field[i])) {
            snprintf(t->why, sizeof t->why, "the field is not finite in cell %d", i);
            return HSVRT_BAD_CALL;
        }
    cur = field;
    for (k = 0; k < count; k++) {
        const double *s = steps + (size_t)HSVRT_STEP_COLUMNS * (size_t)k;
        double *nxt = t->buf[k % 2];
        *done = k;
        for (i = 0; i < HSVRT_STEP_COLUMNS; i++)
            if (!is_finite(s[i])) {
                snprintf(t->why, sizeof t->why, "step %d: a value is not finite", k);
                return HSVRT_BAD_CALL;
            }
        if (!(s[0] > 0.0)) {
            snprintf(t->why, sizeof t->why, "step %d: h = %g s must be > 0", k, s[0]);
            return HSVRT_BAD_CALL;
        }
        if (!(t->ok && memcmp(t->key, s + 1, sizeof t->key) == 0)) {
            double nu = 0.0;
            t->ok = 0;
            rc = hsv_heat_condition(&t->th, s[1], s[2], s[3], s[4], &t->cond, &nu);
            if (rc != HEAT_OK) {
                snprintf(t->why, sizeof t->why, "step %d: the edge flow at mach = %g, q_inf = %g Pa, a_inf = %g "
                         "m/s, alpha = %g rad cannot be computed (%s)", k, s[1], s[2], s[3], s[4],
                         rc == EDGE_DETACHED ? "a front-face shock detaches" :
                         rc == EDGE_VACUUM ? "an expansion to vacuum" :
                         rc == EDGE_SUBSONIC ? "subsonic flow behind a front-face shock" :
                         rc == EDGE_BAD_FREE_STREAM ? "mach <= 1, a_inf <= 0 or q_inf < 0" : "no convergence");
                return HSVRT_HEAT;
            }
            memcpy(t->key, s + 1, sizeof t->key);
            t->ok = 1;
        }
        if ((rc = hsv_heat_step(&t->th, &t->cond, cur, s[0], nxt, &t->work)) != HEAT_OK) {
            snprintf(t->why, sizeof t->why, "step %d of %g s: %s", k, s[0],
                     rc == HEAT_SINGULAR ? "a stage matrix of the thermal step is singular" :
                     "the thermal step met a field or flight condition that is not finite");
            return HSVRT_HEAT;
        }
        cur = nxt;
    }
    memcpy(field, cur, sizeof(double) * (size_t)n);
    *done = count;
    t->why[0] = '\0';
    return 0;
}

/* the message of the last hsvrt_thermal_steps that failed */
RT_EXPORT const char *hsvrt_thermal_why(void *p) { return p ? ((ThermalRun *)p)->why : ""; }

/* Whether local piston theory's edge flow forms at the inputs inp (NIN, value-reference
 * order; hsvcs.fmu.monitor.ValidityMonitor.valid's edge-flow check, done here so the step
 * that follows finds it in the instance's cache): 0 if it does (or the theory is the
 * classical one), HSVRT_EDGE (hsvrt_why: the native FMU's message) at a detached shock or
 * an expansion to vacuum, HSVRT_BAD_CALL if an input is not finite or out of its range. */
RT_EXPORT int hsvrt_edge_ok(void *p, const double *inp) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    if (!rt || !inp) return HSVRT_BAD_CALL;
    m = M_(&rt->I);
    memcpy(m->inp, inp, sizeof m->inp);     /* every call loads its own inputs */
    m->y_ok = 0;
    if (!inputs_ok(m)) return HSVRT_BAD_CALL;
    return local_error(&rt->I, rt->why, sizeof rt->why) ? HSVRT_EDGE : 0;
}

/* ---- the stability margin and the wall temperatures of an instance (issue 21: the
 * pythonfmu FMU's slave and its shim's fast path serve them in C, as the native FMU) */

#define HSVRT_MARGIN_MSG 1004   /* hsvrt_margin: NaN, and a message not yet given (below) */

/* what stability_margin logs (once per instance, at its first failure), caught */
typedef struct { char text[1024]; int got; } MarginNote;

static void margin_catch(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                         fmi2String category, fmi2String message, ...) {
    MarginNote *note = (MarginNote *)env;
    size_t i, j = 0;
    (void)name; (void)status; (void)category;
    if (!note || !message) return;
    /* fmu_log hands a format without conversions ('%' written "%%"): unescape it */
    for (i = 0; message[i] && j + 1 < sizeof note->text; i++) {
        if (message[i] == '%' && message[i + 1] == '%') i++;
        note->text[j++] = message[i];
    }
    note->text[j] = '\0';
    note->got = 1;
}

/* The stability margin -max Re eig(A) [1/s] of the instance at the inputs inp (NIN,
 * value-reference order) and, in the aerodynamic mode, its field: the native FMU's
 * stability_margin (hsvcs_model.c: cached under its full key, the QR iteration, NaN when
 * A is not finite or the iteration does not converge). *margin is written on every
 * return but a NULL pointer (NaN unless 0 or HSVRT_MARGIN_MSG's NaN). 0: computed
 * (possibly a NaN whose message was given before); HSVRT_MARGIN_MSG: NaN at the
 * instance's first failure, its message (the native FMU's warning) copied to msg (len
 * bytes, NUL-terminated) -- with msg = NULL nothing is consumed (the failure is not
 * cached, the message not marked given): a later call with a buffer gets it;
 * HSVRT_BAD_CALL: a pointer is NULL, len is 0 with msg, or an input is not finite or out
 * of its range; HSVRT_EDGE: local piston theory has no edge flow at inp (hsvrt_why). */
RT_EXPORT int hsvrt_margin(void *p, const double *inp, double *margin, char *msg, size_t len) {
    Runtime *rt = (Runtime *)p;
    Model *m;
    MarginNote note;
    fmi2CallbackFunctions saved;
    int logged;
    double v;
    if (!margin) return HSVRT_BAD_CALL;
    *margin = NAN;
    if (!rt || !inp || (msg && len == 0)) return HSVRT_BAD_CALL;
    if (msg) msg[0] = '\0';
    m = M_(&rt->I);
    memcpy(m->inp, inp, sizeof m->inp);     /* every call loads its own inputs */
    m->y_ok = 0;
    if (!inputs_ok(m)) return HSVRT_BAD_CALL;
    if (local_error(&rt->I, rt->why, sizeof rt->why)) return HSVRT_EDGE;
    note.got = 0;
    note.text[0] = '\0';
    saved = rt->I.cb;
    logged = m->out_error_logged;
    rt->I.cb.logger = margin_catch;
    rt->I.cb.componentEnvironment = &note;
    v = stability_margin(&rt->I);
    rt->I.cb = saved;
    if (!note.got) { *margin = v; return 0; }
    if (!msg) {                             /* not consumed: computed again with a buffer */
        m->out_error_logged = logged;
        C_(&rt->I)->margin.ok = 0;
        return HSVRT_MARGIN_MSG;
    }
    snprintf(msg, len, "%s", note.text);
    return HSVRT_MARGIN_MSG;
}

/* The wall temperatures of the aerodynamic mode's field (out4: T_wall_max, T_wall_mean,
 * T_leading_edge, delta_T_equivalent [K], hsvrt_get_field's); 0, or HSVRT_BAD_CALL (out4
 * not written) for a NULL pointer or an instance without a field (prescribed mode). */
RT_EXPORT int hsvrt_walls(void *p, double *out4) {
    Runtime *rt = (Runtime *)p;
    if (!rt || !out4 || !M_(&rt->I)->heat_on) return HSVRT_BAD_CALL;
    memcpy(out4, heat_of_field(&rt->I)->out, sizeof(double) * 4);
    return 0;
}
