/* hsvcs_model.c -- the HSVControlSurface model behind the generic FMI layer.
 * Written by the hsvcs native FMU generator (hsvcs.native.generator); the
 * project's own code, plain C99 with the math library.
 *
 * State x = [q; q_dot] (2n) of ReducedModel.state_space, inputs u = [alpha,
 * alpha_dot, alpha_ddot, h_dot, h_ddot]. A, B, C, D are formed at a flight
 * condition (mach, q_inf, a_inf, delta_T) exactly as ReducedModel.state_space
 * does, from the operators stacked over the powers p = 0, 1, 2 of the
 * thickness slope with the piston-order coefficients k_p:
 *   e_p = 4 q_inf k_p M^p / (M^2 a_inf),  U = M a_inf,
 *   G_damp = sum e_p damping[p], G_stiff = U sum e_p stiffness[p],
 *   G_force = sum e_p forcing[p].
 * Local piston theory (aero_theory = 'local', Model.order ORDER_LOCAL): the weights of
 * the powers p = 0, 1 come from the edge flow (edgeflow.c) at the input alpha instead
 * (local_weights: D = sum rho_e a_e for G_damp and G_force, S = sum rho_e a_e u_e for
 * G_stiff, the steady secant for the alpha column), and alpha joins the condition keys.
 *
 * Co-Simulation: the held-input stepper of the pythonfmu FMU
 * (hsvcs.fmu.stepper.HeldInputStepper), x+ = [Phi | Gamma] [x; u] with
 * [Phi | Gamma] the top rows of expm(h [[A, B], [0, 0]]), in one of these
 * ways, chosen by the FMU state (the condition held over the previous step)
 * and the inputs alone:
 *  - held condition (mach, q_inf, a_inf and, local theory, alpha equal to the
 *    previous step's: Model.held) and a
 *    T grid for h: quintic Lagrange interpolation in delta_T of exact step
 *    matrices on the grid T_k = k dT (six nodes k-2 .. k+3), dT per h the
 *    largest GRID_DT0 / 2^i (i <= GRID_MAX_HALVINGS) whose mid-cell error at
 *    delta_T = 0 and GRID_T_CHECK_FRACTION * T_buckling, at the start
 *    condition, is <= GRID_TOL of each row's largest entry;
 *  - held condition without a grid: the exact step matrix (expm);
 *  - moving condition: the Taylor series of the action of the balanced
 *    augmented matrix on [x; u] (q scaled by the cold frequencies), truncated
 *    with a rigorous tail bound, in at most TAYLOR_MAX_SUBSTEPS equal
 *    substeps; if that needs more substeps, the exact step matrix.
 * Every cached value (systems, T grid spacing, grid nodes, step matrices,
 * stability margin) lives in the instance's cache area under the full key it
 * is a function of, so results depend only on (FMU state, inputs, h).
 * Outputs y = C x + D u with the current inputs.
 *
 * Heating: only heating = 'prescribed' (the baked profile scaled by the input
 * delta_T); the wall temperatures are T_0 + delta_T times the profile numbers
 * baked per configuration (hsvcs.fmu.heating.ProfileTemperatures). heating =
 * 'aerodynamic' is an initialization error; thermal_step has no effect. */
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>
#include "fmu_model.h"
#include "hsvcs_model.h"
#include "linalg.h"

#define NY (NMAX + 3)          /* tip, Q[1..n], lift, pivot moment */
#define NX MODEL_NX
#define NCMAX (NX + NU)        /* columns of [Phi | Gamma] */
#define NNODE 8                /* cached T grid nodes (a stencil needs 6) */
#define NGRID 4                /* cached grid spacings (per h) */
#define TAYLOR_THETA 6.0       /* max 1-norm of the balanced h A per substep */
#ifndef TAYLOR_MAX_SUBSTEPS    /* (0: exact step matrices only, for measurements) */
#define TAYLOR_MAX_SUBSTEPS 4
#endif
#define TAYLOR_MAX_TERMS 80
#define HEAT_EXACT_STEPS 32.0  /* held steps per field update that pay for an exact step matrix */
#define TAYLOR_TOL 5.551115123125783e-17   /* 2^-54: tail bound / |sum| */
#define TAYLOR_LD(n) (((n) + 3) / 4 * 4)   /* rows of the Taylor action's Lt (whole vectors) */
#define DBL_BIG 1.7976931348623157e308
#define ORDER_LOCAL 0          /* Model.order of aero_theory = 'local' (piston_order has no effect) */
#if defined(_MSC_VER)
#define HSV_RESTRICT __restrict
#else
#define HSV_RESTRICT restrict  /* C99 */
#endif
/* The work of every step of a moving condition, the Taylor series (taylor_series) and the
 * assembly of the system (assemble), is compiled twice on x86 with GCC or clang: for the
 * baseline ISA and for AVX (no FMA: the same operations in the same order on twice the
 * lanes, so both give the same bits), chosen at run time by the CPU; -DHSVN_NO_AVX keeps
 * the baseline only. */
#if defined(__GNUC__) && defined(__x86_64__) && !defined(HSVN_NO_AVX)
#define HSV_AVX 1
#define HSV_INLINE static inline __attribute__((always_inline))
#else
#define HSV_INLINE static
#endif

enum { P_CONFIG = 0, P_TAPER, P_SWEEP, P_THICK, P_PIVOT, P_NMODES, P_ORDER, P_PROFILE, P_HEATING,
       P_TSTEP, P_ZETA, P_AERO };

/* the FMU state besides the time: plain data, copied byte-wise */
typedef struct {
    double inp[NIN];
    char config[256];
    double rpar[NRPAR];         /* taper, sweep, plate_thickness, pivot, thermal_step, damping_ratio */
    int ipar[2];
    char profile[64];
    char heating[64];
    char aero[64];              /* aero_theory */
    unsigned set_mask;          /* bit P_*: parameter set by the host */
    int cfg;                    /* selected configuration, -1 before initialization */
    int n, order;
    char init_error[1536];
    double x[NX];
    int has_held;               /* 0 after initialization and reset */
    double held[4];             /* (mach, q_inf, a_inf, alpha (local; else 0)) held over the last step */
    int warned[NWARN];          /* active warning episodes (W_*) */
    /* held outputs: tip, Q[1..N_EXPOSED], lift, moment, q_modal[1..N_EXPOSED] (sized by the
     * exposed count, which may exceed every baked configuration's n: those stay 0) */
    int y_ok; double y[3 + 2 * N_EXPOSED];
    double yt[NTWALL];          /* held T_wall_max, T_wall_mean, T_leading_edge, delta_T_equivalent */
    int out_error_logged;
    /* heating = 'aerodynamic' (hsvcs.fmu.heating.AerodynamicHeating; heat_on 0: prescribed,
     * the rest 0): the field [K] of the last update on the configuration's n_cells cells
     * (the rest 0), the time elapsed since [s], its Legendre coefficients c_j [K] (nkt of
     * them, the rest 0: KT = sum c_j KT_j) and the episodes of the two heating warnings */
    int heat_on;
    int heat_warned[2];
    double elapsed;
    double field[HEAT_NCELLS_MAX];
    double kc[HEAT_NKT_MAX];
} Model;

/* the cache area: each entry is a value of a pure function of its key */
typedef struct {
    int ok, cfg, order; double key[4];             /* mach, q_inf, a_inf, alpha (local; else 0) */
    double T;                                      /* delta_T of A */
    double A[NX * NX], B[NX * NU], C[NY * NX], D[NY * NU];
    double Gs[NMAX * NMAX];                        /* the aerodynamic stiffness of the modes */
    int finite_rest, finite_stiff;                 /* A and B finite: besides, in the stiffness block */
    double kt1_max, k_gs_max;                      /* max |KT1|, max |K| + max |G_stiff| */
    int kt_on, kt_cfg;                             /* aerodynamic: the field's KT and its key */
    double kc[HEAT_NKT_MAX], KTf[NMAX * NMAX];
} SysCache;
typedef struct { int ok, cfg, order; double h, dT; } GridCache;        /* dT = 0: no grid */
typedef struct {
    int ok, cfg, order; double h, dT, cond[4], k; unsigned long used;
    double E[NX * NCMAX];                          /* exact [Phi | Gamma] at T = k dT */
} NodeCache;
typedef struct {
    int ok, cfg, order, kind; double h, cond[4], T; /* kind 1: interpolated, 2: exact */
    double E[NX * NCMAX];
    int heat; double kc[HEAT_NKT_MAX];             /* the field's coefficients (aerodynamic) */
} MatCache;
typedef struct { int ok, cfg, order, heat; double key[5], kc[HEAT_NKT_MAX], margin; } MarginCache;
/* local piston theory at q_inf = 1 Pa (hsvcs.model.aero._unit_local_flow), a function of
 * (thickness ratio, mach, a_inf, alpha): the edge flow's code (EDGE_*) and, if EDGE_OK, the
 * faces and per half (0 front, 1 rear) D = sum rho_e a_e, S = sum rho_e a_e u_e and the
 * steady secant (p_lower - p_upper) / alpha */
typedef struct {
    int ok, rc; double key[4], nu_bad;
    double alpha_bad;                              /* the incidence where rc != EDGE_OK [rad] */
    HsvGas faces[HSV_NFACES]; double unit[3][2];
} LocalCache;
/* the thermal condition of a field update, a function of (mach, q_inf, a_inf, alpha) */
typedef struct { int ok, cfg; double key[4]; HsvHeatCond c; } HeatCondCache;
/* the wall temperatures and buckling of a field (functions of it and the configuration) */
typedef struct { int ok, cfg, buckled; double field[HEAT_NCELLS_MAX], out[4]; } HeatOutCache;
/* max |KT1| and max |K| (kt_maxima) of a configuration and, aerodynamic, the field's KT */
typedef struct { int ok, cfg, heat; double kc[HEAT_NKT_MAX], max[2]; } KtMaxCache;
typedef struct {
    SysCache sys;
    KtMaxCache kt_max;
    GridCache grid[NGRID]; int grid_next;
    NodeCache node[NNODE]; unsigned long clock;
    MatCache mat;
    MarginCache margin;
    HeatCondCache heat;
    HeatOutCache heat_out;
    LocalCache local;
} Cache;

/* scratch */
typedef struct {
    double A[NX * NX], B[NX * NU], C[NY * NX], D[NY * NU];
    double Phi[NX * NX], Gam[NX * NU];
    double E1[NX * NCMAX], E2[NX * NCMAX], E3[NX * NCMAX];
    double At[NX * NX + 8 * NMAX];                 /* Lt: 2n x TAYLOR_LD(n) <= 2 NMAX (NMAX + 3) */
    double v[8][NCMAX];
    HsvHeatWork heat;
    double field[HEAT_NCELLS_MAX];                 /* the field of a step, before it is kept */
    double kc[HEAT_NKT_MAX];
    double chol[NMAX * NMAX];
    double rd[NMAX];                               /* 1 / omega_i of the Taylor action */
} Work;
/* linalg work after it, 64-byte aligned relative to the (malloc-aligned) area */
#define LIN_OFFSET (((sizeof(Work) + 63) / 64) * 64)

#define M_(I) ((Model *)(I)->model)
#define C_(I) ((Cache *)(I)->cache)
#define W_(I) ((Work *)(I)->work)
#define LIN_(I) ((double *)((char *)(I)->work + LIN_OFFSET))

/* the configuration an initialized instance runs: the baked HSV_CONFIGS[cfg], or, in
 * the pythonfmu FMU's runtime library (runtime_api.c defines HSVN_RUNTIME), the one
 * its caller handed in at run time */
#ifdef HSVN_RUNTIME
static const HsvConfig *runtime_config(const Instance *I);
#define config_of(I) runtime_config(I)
#else
#define config_of(I) (&HSV_CONFIGS[M_(I)->cfg])
#endif

static int outside(double v, int has_lo, int has_hi, int lo_open, int hi_open, double lo, double hi);
static int real_equal(double a, double b);
static int aero_local(const Model *m, int cfg);

/* ------------------------------------------------ aerodynamic heating */

static const char *strip(const char *s, char *buf, size_t len);

/* The aerodynamic mode (heating = 'aerodynamic', hsvcs.fmu.heating.AerodynamicHeating):
 * the field of the last update is part of the state (Model.field, .elapsed, .kc), the
 * structure sees KT = sum_j c_j KT_j of it. The system is assembled as in the prescribed
 * mode with KT1 replaced by that KT and delta_T by 1 (sys_config, sys_T); the field's KT
 * lives in the system cache under its coefficients, and the step matrix and margin
 * caches are keyed on them too (kc_equal), so results depend on the state alone. */

static int kc_equal(const Model *m, int heat, const double *kc) {
    return heat == m->heat_on && memcmp(kc, m->kc, sizeof m->kc) == 0;
}

/* the system cache's KT of the field: recomputed (and the system with it) when the
 * mode or the field's coefficients changed */
static void refresh_kt(Instance *I) {
    const Model *m = M_(I);
    SysCache *s = &C_(I)->sys;
    if (s->kt_on == m->heat_on && (!m->heat_on || (s->kt_cfg == m->cfg && kc_equal(m, 1, s->kc)))) return;
    if (m->heat_on) {
        const HsvConfig *c = config_of(I);
        hsv_heat_stiffness(c->thermal, c->n, m->kc, s->KTf);
    }
    s->kt_on = m->heat_on;
    s->kt_cfg = m->cfg;
    memcpy(s->kc, m->kc, sizeof s->kc);
    s->ok = 0;
}

/* the configuration the system is assembled from (tmp: its copy with the field's KT) */
static const HsvConfig *sys_config(Instance *I, HsvConfig *tmp) {
    const HsvConfig *c = config_of(I);
    if (!M_(I)->heat_on) return c;
    refresh_kt(I);
    *tmp = *c;
    tmp->KT1 = C_(I)->sys.KTf;
    return tmp;
}

/* the temperature factor of KT1 in A: delta_T, or 1 (the field's KT) */
static double sys_T(const Model *m) { return m->heat_on ? 1.0 : m->inp[IN_T]; }

static double degrees(double rad) { return rad / (3.141592653589793 / 180.0); }

/* the message fmt (MSG_LOCAL_SUBSONIC, MSG_HEAT_SUBSONIC: hsvcs.model.edgeflow.SUBSONIC_MESSAGE)
 * of an EDGE_SUBSONIC edge flow at (mach, a_inf, alpha) on thickness ratio tau: the first
 * front face (upper, lower) that is subsonic, as edgeflow.face_states raises it */
static void subsonic_message(char *why, size_t len, const char *fmt, double mach, double a_inf, double alpha,
                             double tau) {
    HsvGas f[HSV_NFACES];
    const double th = atan(tau);
    double nu = 0.0;
    int up;
    memset(f, 0, sizeof f);
    (void)hsv_face_states(mach, 1.0, a_inf, alpha, tau, f, &nu);
    up = f[HSV_UPPER_FRONT].mach < 1.0;
    /* (hsvcs.native.spec.SUBSONIC_TAGS: face, mach_e, turn_deg, sign, tau, alpha, mach, sonic_deg) */
    snprintf(why, len, fmt, up ? "upper" : "lower", f[up ? HSV_UPPER_FRONT : HSV_LOWER_FRONT].mach,
             degrees(up ? th - alpha : th + alpha), up ? "-" : "+", tau, alpha, mach,
             degrees(hsv_sonic_deflection(mach)));
}

/* AerodynamicHeating.check: 1 and the message if a front-face shock detaches */
static int heat_detached(const Model *m, const HsvConfig *c, char *why, size_t len) {
    const double mach = m->inp[IN_MACH], alpha = m->inp[IN_ALPHA];
    double turn, dmax;
    char r1[40], r2[40];
    if (!hsv_detachment(mach, alpha, c->thickness_ratio, &turn, &dmax)) return 0;
    snprintf(why, len, MSG_HEAT_DETACHED, fmu_repr(mach, r1), fmu_repr(alpha, r2), alpha >= 0 ? "lower" : "upper",
             degrees(turn), mach, degrees(dmax));
    return 1;
}

/* no field (prescribed mode, or before initialization) */
static void heat_clear(Model *m) {
    m->heat_on = 0;
    m->heat_warned[0] = m->heat_warned[1] = 0;
    m->elapsed = 0.0;
    memset(m->field, 0, sizeof m->field);
    memset(m->kc, 0, sizeof m->kc);
}

/* AerodynamicHeating.reset: the uniform field at T_0, nothing elapsed */
static void heat_start(Instance *I) {
    Model *m = M_(I);
    char hv[64];
    const HsvThermal *th;
    int i;
    heat_clear(m);
    strip(m->heating, hv, sizeof hv);
    if (strcmp(hv, HEATING_ALLOWED[1]) != 0) return;
    th = config_of(I)->thermal;
    m->heat_on = 1;
    for (i = 0; i < th->n_cells; i++) m->field[i] = th->t0;
    hsv_heat_coefficients(th, m->field, m->kc);
}

/* AerodynamicHeating.check and .advance at the current inputs over a step h: *due 1 and
 * the new field in W_(I)->field if an update is due; *elapsed the time since the last
 * update after the step. 1 and why if the step must be refused. The state is kept. */
static int heat_advance(Instance *I, double h, int *due, double *elapsed, char *why, size_t len) {
    const Model *m = M_(I);
    const HsvConfig *c = config_of(I);
    HeatCondCache *hc = &C_(I)->heat;
    Work *w = W_(I);
    const double key[4] = {m->inp[IN_MACH], m->inp[IN_Q], m->inp[IN_A], m->inp[IN_ALPHA]};
    int rc;
    *due = 0;
    if (heat_detached(m, c, why, len)) return 1;
    *elapsed = m->elapsed + h;
    if (*elapsed < m->rpar[RPAR_TSTEP] * (1.0 - 1e-12)) return 0;
    if (!(hc->ok && hc->cfg == m->cfg && memcmp(hc->key, key, sizeof key) == 0)) {
        double nu = 0.0;
        hc->ok = 0;
        rc = hsv_heat_condition(c->thermal, key[0], key[1], key[2], key[3], &hc->c, &nu);
        if (rc == EDGE_VACUUM) {
            snprintf(why, len, MSG_HEAT_VACUUM, degrees(nu), degrees(hsv_nu_max()));
            return 1;
        }
        if (rc == EDGE_SUBSONIC) {
            subsonic_message(why, len, MSG_HEAT_SUBSONIC, key[0], key[2], key[3], c->thermal->thickness_ratio);
            return 1;
        }
        if (rc != HEAT_OK) {
            snprintf(why, len, "the temperature field cannot be advanced: the edge flow at mach = %g, alpha = "
                     "%g rad cannot be computed (error %d)", key[0], key[3], rc);
            return 1;
        }
        memcpy(hc->key, key, sizeof key);
        hc->cfg = m->cfg;
        hc->ok = 1;
    }
    rc = hsv_heat_advance(c->thermal, &hc->c, m->field, *elapsed, w->field, &w->heat);
    if (rc != HEAT_OK) {
        char r1[40];
        snprintf(why, len, "the temperature field cannot be advanced over %s s: %s", fmu_repr(*elapsed, r1),
                 rc == HEAT_TOO_MANY_STEPS ? "more thermal steps than the bound" :
                 rc == HEAT_SINGULAR ? "a stage matrix of the thermal step is singular" :
                 "the thermal step met a field or flight condition that is not finite");
        return 1;
    }
    *due = 1;
    *elapsed = 0.0;
    return 0;
}

/* the outputs (ThermalCoupling.outputs) and buckling (ThermalCoupling.buckled: K + KT
 * not positive definite) of the field, cached under it */
static const HeatOutCache *heat_of_field(Instance *I) {
    const Model *m = M_(I);
    const HsvConfig *c = config_of(I);
    HeatOutCache *o = &C_(I)->heat_out;
    const size_t sz = sizeof(double) * (size_t)c->thermal->n_cells;
    if (o->ok && o->cfg == m->cfg && memcmp(o->field, m->field, sz) == 0) return o;
    refresh_kt(I);
    o->buckled = hsv_heat_buckled(c->n, c->K, C_(I)->sys.KTf, W_(I)->chol);
    hsv_heat_outputs(c->thermal, m->field, o->out);
    memcpy(o->field, m->field, sz);
    o->cfg = m->cfg;
    o->ok = 1;
    return o;
}

static int heat_buckled(Instance *I) { return heat_of_field(I)->buckled; }

/* AerodynamicHeating.update_warnings: 1 if one was logged */
static int heat_warnings(Instance *I) {
    Model *m = M_(I);
    int now[2], k, logged = 0;
    const double *o;
    char r[40];
    if (!m->heat_on) return 0;
    now[0] = m->inp[IN_T] != 0.0;
    {
        const HeatOutCache *ho = heat_of_field(I);     /* one look-up of the field's cache */
        now[1] = ho->buckled;
        o = ho->out;
    }
    for (k = 0; k < 2; k++) {
        if (now[k] && !m->heat_warned[k]) {
            logged = 1;
            if (k == 0) fmu_log(I, fmi2Warning, "logStatusWarning", MSG_HEAT_WARN_DELTA_T, fmu_repr(m->inp[IN_T], r));
            else fmu_log(I, fmi2Warning, "logStatusWarning", MSG_HEAT_WARN_BUCKLED, o[0], o[3], fmu_repr(I->time, r));
        }
        m->heat_warned[k] = now[k];
    }
    return logged;
}

size_t model_size(void) { return sizeof(Model); }
size_t model_cache_size(void) { return sizeof(Cache); }

size_t model_work_size(void) {
    size_t a = zoh_work_size(NX, NU), b = eig_work_size(NX);
    return LIN_OFFSET + (a > b ? a : b);
}

void model_reset(Instance *I) {
    Model *m = M_(I);
    int i;
    memset(m, 0, sizeof *m);
    for (i = 0; i < NIN; i++) m->inp[i] = IN_START[i];
    snprintf(m->config, sizeof m->config, "%s", CONFIG_START);
    for (i = 0; i < NRPAR; i++) m->rpar[i] = RPAR_START[i];
    for (i = 0; i < 2; i++) m->ipar[i] = IPAR_START[i];
    snprintf(m->profile, sizeof m->profile, "%s", PROFILE_START);
    snprintf(m->heating, sizeof m->heating, "%s", HEATING_START);
    snprintf(m->aero, sizeof m->aero, "%s", AERO_START);
    m->cfg = -1;
}

static const char *strip(const char *s, char *buf, size_t len);

/* 1 if the char array s[len] holds a terminated string */
static int terminated(const char *s, size_t len) { return memchr(s, '\0', len) != NULL; }

static int is_finite(double v) { return fabs(v) <= DBL_BIG; }

static int is_flag(int v) { return v == 0 || v == 1; }

/* The checks of a state that comes back from the host, field by field, in
 * the order of Model. Accepted exactly what model_reset, model_exit_init,
 * model_do_step and the setters can produce: the inputs and (before a
 * successful initialization) the parameters as the host set them -- they are
 * checked at every use, as after fmi2SetReal --, everything else finite,
 * within its range and consistent with the configuration it names. */
int model_check_state(const void *state, char *why, size_t len) {
    Model mm;
    const Model *m = &mm;
    char r[40];
    int i, n_cfg;
    memcpy(&mm, state, sizeof mm);      /* aligned copy: state is a byte buffer */
    if (!terminated(m->config, sizeof m->config)) { snprintf(why, len, "field 'config' is not a terminated string"); return 1; }
    if (!terminated(m->profile, sizeof m->profile)) { snprintf(why, len, "field 'profile' is not a terminated string"); return 1; }
    if (!terminated(m->heating, sizeof m->heating)) { snprintf(why, len, "field 'heating' is not a terminated string"); return 1; }
    if (!terminated(m->aero, sizeof m->aero)) { snprintf(why, len, "field 'aero' is not a terminated string"); return 1; }
    if (!terminated(m->init_error, sizeof m->init_error)) {
        snprintf(why, len, "field 'init_error' is not a terminated string");
        return 1;
    }
    if (m->set_mask >> (P_AERO + 1)) {
        snprintf(why, len, "field 'set_mask' = %u has bits above %d set", m->set_mask, P_AERO);
        return 1;
    }
    if (m->cfg < -1 || m->cfg >= NCFG) {
        snprintf(why, len, "field 'cfg' = %d is not -1 or a configuration index 0..%d", m->cfg, NCFG - 1);
        return 1;
    }
    n_cfg = m->cfg >= 0 ? HSV_CONFIGS[m->cfg].n : 0;
    if (m->cfg >= 0 ? m->n != n_cfg : (m->n < 0 || m->n > NMAX)) {
        snprintf(why, len, "field 'n' = %d modes is not the %d of configuration %d", m->n, n_cfg, m->cfg);
        return 1;
    }
    if (m->cfg >= 0 && aero_local(m, m->cfg) != (m->order == ORDER_LOCAL)) {
        snprintf(why, len, "field 'order' = %d is %s%d, the theory of aero_theory and configuration %d",
                 m->order, aero_local(m, m->cfg) ? "not " : "", ORDER_LOCAL, m->cfg);
        return 1;
    }
    if (m->cfg >= 0 && m->order != ORDER_LOCAL && (m->order < IPAR_LO[1] || m->order > IPAR_HI[1])) {
        snprintf(why, len, "field 'order' = %d is outside %d..%d", m->order, IPAR_LO[1], IPAR_HI[1]);
        return 1;
    }
    if (m->cfg >= 0)
        for (i = 0; i < NRPAR; i++)
            if (!is_finite(m->rpar[i])) {
                snprintf(why, len, "parameter '%s' = %s of an initialized model is not finite", RPAR_NAME[i],
                         fmu_repr(m->rpar[i], r));
                return 1;
            } else if (RPAR_MSG_OUTSIDE[i] && outside(m->rpar[i], RPAR_HAS_LO[i], RPAR_HAS_HI[i], RPAR_LO_OPEN[i],
                                                      RPAR_HI_OPEN[i], RPAR_LO[i], RPAR_HI[i])) {
                snprintf(why, len, "parameter '%s' = %s of an initialized model is outside its range",
                         RPAR_NAME[i], fmu_repr(m->rpar[i], r));
                return 1;
            }
    /* an initialized model accepted damping_ratio only at its configuration's baked value */
    if (m->cfg >= 0 && (m->set_mask & (1u << P_ZETA))
        && !(HSV_CONFIGS[m->cfg].damping_uniform
              && real_equal(m->rpar[RPAR_ZETA], HSV_CONFIGS[m->cfg].damping_ratio))) {
        snprintf(why, len, "parameter 'damping_ratio' = %s of an initialized model is not the %s baked for "
                 "configuration %d", fmu_repr(m->rpar[RPAR_ZETA], r), HSV_CONFIGS[m->cfg].damping_text, m->cfg);
        return 1;
    }
    /* an initialized model accepted aero_theory only as one of its allowed values */
    if (m->cfg >= 0 && (m->set_mask & (1u << P_AERO))) {
        char av[64];
        strip(m->aero, av, sizeof av);
        if (strcmp(av, AERO_ALLOWED[0]) != 0 && strcmp(av, AERO_ALLOWED[1]) != 0) {
            snprintf(why, len, "parameter 'aero_theory' of an initialized model is not '%s' or '%s'",
                     AERO_ALLOWED[0], AERO_ALLOWED[1]);
            return 1;
        }
    }
    for (i = 0; i < NX; i++)
        if (!is_finite(m->x[i])) {
            snprintf(why, len, "state x[%d] = %s is not finite", i + 1, fmu_repr(m->x[i], r));
            return 1;
        }
    if (!is_flag(m->has_held) || !is_flag(m->y_ok) || !is_flag(m->out_error_logged)) {
        snprintf(why, len, "flags has_held = %d, y_ok = %d, out_error_logged = %d must be 0 or 1", m->has_held,
                 m->y_ok, m->out_error_logged);
        return 1;
    }
    for (i = 0; i < NWARN; i++)
        if (!is_flag(m->warned[i])) {
            snprintf(why, len, "flag warned[%d] = %d must be 0 or 1", i, m->warned[i]);
            return 1;
        }
    if (m->cfg < 0 && (m->has_held || m->y_ok)) {
        snprintf(why, len, "a model that is not initialized (cfg = -1) has no held condition or outputs");
        return 1;
    }
    if (m->has_held) {
        static const int IDX[4] = {IN_MACH, IN_Q, IN_A, IN_ALPHA};
        for (i = 0; i < 4; i++) {
            const int k = IDX[i];
            const double v = m->held[i];
            if (!is_finite(v) || outside(v, IN_HAS_LO[k], IN_HAS_HI[k], IN_LO_OPEN[k], IN_HI_OPEN[k], IN_LO[k], IN_HI[k])) {
                snprintf(why, len, "the held condition %s = %s is not finite or outside the range of input '%s'",
                         IN_NAME[k], fmu_repr(v, r), IN_NAME[k]);
                return 1;
            }
        }
    }
    {   /* the aerodynamic mode's field (AerodynamicHeating's state): on exactly when an
         * initialized model has heating = 'aerodynamic'; the field finite on the
         * configuration's cells and 0 beyond, elapsed in [0, thermal_step) as the step
         * leaves it, c_j the coefficients of the field (recomputed, bit for bit) */
        char hv[64], r2[40];
        const HsvThermal *th = m->cfg >= 0 ? HSV_CONFIGS[m->cfg].thermal : NULL;
        const int cells = th ? th->n_cells : 0, nkt = th ? th->nkt : 0;
        double kc[HEAT_NKT_MAX];
        strip(m->heating, hv, sizeof hv);
        if (!is_flag(m->heat_on) || !is_flag(m->heat_warned[0]) || !is_flag(m->heat_warned[1])) {
            snprintf(why, len, "flags heat_on = %d, heat_warned = %d, %d must be 0 or 1", m->heat_on,
                     m->heat_warned[0], m->heat_warned[1]);
            return 1;
        }
        if (m->heat_on != (m->cfg >= 0 && strcmp(hv, HEATING_ALLOWED[1]) == 0)) {
            snprintf(why, len, "field 'heat_on' = %d does not match heating = '%s' of a model with cfg = %d",
                     m->heat_on, hv, m->cfg);
            return 1;
        }
        if (th && (cells < 2 || cells > HEAT_NCELLS_MAX || nkt < 1 || nkt > HEAT_NKT_MAX)) {
            snprintf(why, len, "configuration %d has no valid thermal model", m->cfg);
            return 1;
        }
        if (!m->heat_on && (m->elapsed != 0.0 || m->heat_warned[0] || m->heat_warned[1])) {
            snprintf(why, len, "a model without a computed field has elapsed = %s s or heating warnings",
                     fmu_repr(m->elapsed, r));
            return 1;
        }
        if (m->heat_on && !(m->elapsed >= 0.0 && m->elapsed < m->rpar[RPAR_TSTEP] * (1.0 - 1e-12))) {
            snprintf(why, len, "field 'elapsed' = %s s is not in [0, thermal_step = %s s)", fmu_repr(m->elapsed, r),
                     fmu_repr(m->rpar[RPAR_TSTEP], r2));
            return 1;
        }
        for (i = 0; i < HEAT_NCELLS_MAX; i++)
            if (m->heat_on && i < cells ? !is_finite(m->field[i]) : m->field[i] != 0.0) {
                snprintf(why, len, "temperature field cell %d = %s K is not %s", i, fmu_repr(m->field[i], r),
                         m->heat_on && i < cells ? "finite" : "0 (no such cell)");
                return 1;
            }
        memset(kc, 0, sizeof kc);
        if (m->heat_on) hsv_heat_coefficients(th, m->field, kc);
        for (i = 0; i < HEAT_NKT_MAX; i++)
            if (memcmp(&kc[i], &m->kc[i], sizeof kc[i]) != 0) {
                snprintf(why, len, "field 'kc' [%d] = %s K is not the Legendre coefficient of the temperature field "
                         "(%s K)", i, fmu_repr(m->kc[i], r), fmu_repr(kc[i], r2));
                return 1;
            }
        (void)nkt;
    }
    return 0;
}

/* ---------------------------------------------------------- the system */

static void order_coefficients(int order, double gamma, double k[3]) {
    k[0] = 1.0;
    k[1] = order >= 2 ? 0.5 * (gamma + 1.0) : 0.0;
    k[2] = order == 3 ? 0.25 * (gamma + 1.0) : 0.0;
}

/* ---------------------------------------------- local piston theory */

/* aero_theory = 'local': the configuration's theory unless the parameter is set */
static int aero_local(const Model *m, int cfg) {
    char av[64];
    if (!(m->set_mask & (1u << P_AERO))) return HSV_CONFIGS[cfg].local_theory == 1;
    strip(m->aero, av, sizeof av);
    return strcmp(av, AERO_ALLOWED[1]) == 0;
}

/* the alpha of the condition keys: the input alpha for local piston theory (its edge
 * flow follows the mean incidence), 0 for the classical theory (no dependence) */
static double key_alpha(const Model *m) { return m->order == ORDER_LOCAL ? m->inp[IN_ALPHA] : 0.0; }

/* hsvcs.model.aero._halves: (D, S, p_lower - p_upper) of the front and rear halves */
static void local_halves(const HsvGas f[HSV_NFACES], double d[2], double s[2], double p[2]) {
    int h;
    for (h = 0; h < 2; h++) {
        const HsvGas *up = &f[HSV_UPPER_FRONT + h], *lo = &f[HSV_LOWER_FRONT + h];
        const double ra_u = hsv_gas_density(up) * hsv_gas_sound(up);
        const double ra_l = hsv_gas_density(lo) * hsv_gas_sound(lo);
        d[h] = ra_u + ra_l;
        s[h] = ra_u * hsv_gas_velocity(up) + ra_l * hsv_gas_velocity(lo);
        p[h] = lo->pressure - up->pressure;
    }
}

/* hsvcs.model.aero._unit_local_flow at (mach, a_inf, alpha) on thickness ratio tau, cached */
static const LocalCache *local_at(Instance *I, double tau, double mach, double a, double alpha) {
    LocalCache *lc = &C_(I)->local;
    const double key[4] = {tau, mach, a, alpha};
    double d[2], s[2], p[2];
    int h;
    if (lc->ok && memcmp(lc->key, key, sizeof key) == 0) return lc;
    lc->ok = 0;
    lc->nu_bad = 0.0;
    lc->alpha_bad = alpha;
    lc->rc = hsv_face_states(mach, 1.0, a, alpha, tau, lc->faces, &lc->nu_bad);
    if (lc->rc == EDGE_OK) {
        local_halves(lc->faces, d, s, p);
        for (h = 0; h < 2; h++) { lc->unit[0][h] = d[h]; lc->unit[1][h] = s[h]; }
        if (fabs(alpha) >= LOCAL_ALPHA_SECANT_MIN) {
            for (h = 0; h < 2; h++) lc->unit[2][h] = p[h] / alpha;
        } else {   /* dp is odd in alpha: the secant at the incidence of aero._secant_faces,
                    * LOCAL_ALPHA_SECANT_MIN / 2^k where the flow exists (at least |alpha|) */
            HsvGas small[HSV_NFACES];
            double as = LOCAL_ALPHA_SECANT_MIN;
            int k;
            for (k = 0; k <= LOCAL_SECANT_HALVINGS; k++) {
                if (as <= fabs(alpha)) as = fabs(alpha);
                lc->rc = hsv_face_states(mach, 1.0, a, as, tau, small, &lc->nu_bad);
                if ((lc->rc != EDGE_DETACHED && lc->rc != EDGE_SUBSONIC) || as == fabs(alpha)) break;
                if (k < LOCAL_SECANT_HALVINGS) as *= 0.5;
            }
            lc->alpha_bad = as;
            if (lc->rc == EDGE_OK) {
                local_halves(small, d, s, p);
                for (h = 0; h < 2; h++) lc->unit[2][h] = p[h] / as;
            }
        }
    }
    memcpy(lc->key, key, sizeof key);
    lc->ok = 1;
    return lc;
}

/* hsvcs.model.aero.local_weights: rows D, S, secant over the powers p = 0, 1, 2 of the
 * thickness slope at dynamic pressure q (halves_to_powers); NaN if the edge flow fails */
static void local_weights(const LocalCache *lc, double q, double tau, double lw[9]) {
    int r;
    for (r = 0; r < 3; r++) {
        const double f = q * lc->unit[r][0], b = q * lc->unit[r][1];
        lw[3 * r] = 0.5 * (f + b);
        lw[3 * r + 1] = tau > 0.0 ? 0.5 * (f - b) / tau : 0.0;
        lw[3 * r + 2] = 0.0;
        if (lc->rc != EDGE_OK) lw[3 * r] = lw[3 * r + 1] = NAN;
    }
    if (q == 0.0 && lc->rc == EDGE_OK) for (r = 0; r < 9; r++) lw[r] = 0.0;
}

/* ---------------------------------------------------------- the system */

/* which: 0 value; 1, 2, 3: partial derivative with respect to mach, q_inf,
 * a_inf; 4: with respect to delta_T. A (2n x 2n), B (2n x 5), C (n+3 x 2n),
 * D (n+3 x 5), row-major with the sizes of configuration c. lw: NULL (classical
 * piston theory of order), or local piston theory's weights (local_weights; which 0) */
HSV_INLINE void assemble_body(const HsvConfig *c, int order, double mach, double q, double a, double T,
                              int which, double *A, double *B, double *C, double *D, double *gs_out,
                              const double *lw) {
    const int n = c->n, n2 = 2 * n, nt = n + 2;
    double k[3], e[3], g[3], gmul, U = mach * a;
    double Gd[(NMAX + 2) * NMAX], Gs[(NMAX + 2) * NMAX], Gf[(NMAX + 2) * 2], Gf0u[NMAX + 2];
    int i, j, p;
    if (n <= 0 || n > NMAX) return;
    order_coefficients(order, c->gamma, k);
    for (p = 0; p < 3 && lw; p++) { e[p] = lw[p]; g[p] = lw[3 + p]; }
    for (p = 0; p < 3 && !lw; p++) {
        double Mp = p == 0 ? 1.0 : (p == 1 ? mach : mach * mach);
        double coef = 4.0 * q / (mach * mach * a);
        double ekp = coef * (k[p] * Mp);
        switch (which) {
        case 0: e[p] = ekp; g[p] = ekp; break;
        case 1: e[p] = (p - 2) * ekp / mach; g[p] = (p - 1) * (4.0 * q * k[p] * Mp / mach) / mach; break;
        case 2: e[p] = 4.0 * (k[p] * Mp) / (mach * mach * a); g[p] = 4.0 * k[p] * Mp / mach; break;
        case 3: e[p] = -ekp / a; g[p] = 0.0; break;
        default: e[p] = 0.0; g[p] = 0.0; break;
        }
    }
    gmul = which == 0 && !lw ? U : 1.0;
    for (i = 0; i < nt * n; i++) {
        double sd = 0.0, ss = 0.0;
        for (p = 0; p < 3; p++) {
            sd += e[p] * c->damping[(size_t)p * nt * n + i];
            ss += g[p] * c->stiffness[(size_t)p * nt * n + i];
        }
        Gd[i] = sd;
        Gs[i] = gmul * ss;
    }
    if (gs_out) memcpy(gs_out, Gs, sizeof(double) * (size_t)n * n);   /* rows < n: the modes */
    for (i = 0; i < nt; i++) {
        double f0 = 0.0, f1 = 0.0, f0g = 0.0;
        for (p = 0; p < 3; p++) {
            f0 += e[p] * c->forcing[(size_t)p * nt * 2 + 2 * i];
            f1 += e[p] * c->forcing[(size_t)p * nt * 2 + 2 * i + 1];
            f0g += g[p] * c->forcing[(size_t)p * nt * 2 + 2 * i];
        }
        Gf[2 * i] = f0; Gf[2 * i + 1] = f1;
        Gf0u[i] = which == 0 ? U * f0 : f0g;       /* column alpha: U G_force[:, 0] */
        if (lw) {   /* local: the exact steady loads per unit alpha, secant G_force[:, 0] */
            double fs = 0.0;
            for (p = 0; p < 3; p++) fs += lw[6 + p] * c->forcing[(size_t)p * nt * 2 + 2 * i];
            Gf0u[i] = fs;
        }
    }
    if (which == 0) {   /* the value (every step of a moving condition): only the zero blocks
                         * are cleared, the rest is written below, by the formulas of the loop
                         * after it (the same operations) */
        memset(A, 0, sizeof(double) * (size_t)n * n2);          /* top rows [0 I] */
        memset(B, 0, sizeof(double) * (size_t)n * NU);
        memset(C, 0, sizeof(double) * (size_t)(n + 1) * n2);    /* tip and Q rows */
        memset(D, 0, sizeof(double) * NU);                      /* tip row */
        for (i = 0; i < n; i++) {
            const double *kr = c->K + (size_t)i * n, *tr = c->KT1 + (size_t)i * n;
            const double *gs = Gs + (size_t)i * n, *gd = Gd + (size_t)i * n;
            double *as = A + (size_t)(n + i) * n2, *ad = as + n;
            A[(size_t)i * n2 + n + i] = 1.0;
            for (j = 0; j < n; j++) as[j] = -((kr[j] + T * tr[j]) + gs[j]);
            for (j = 0; j < n; j++) ad[j] = 0.0 - gd[j];
            ad[i] = -c->cs[i] - gd[i];
        }
    } else {
        memset(A, 0, sizeof(double) * (size_t)n2 * n2);
        memset(B, 0, sizeof(double) * (size_t)n2 * NU);
        memset(C, 0, sizeof(double) * (size_t)(n + 3) * n2);
        memset(D, 0, sizeof(double) * (size_t)(n + 3) * NU);
    }
    for (i = 0; i < n && which != 0; i++) {     /* the partial derivatives */
        for (j = 0; j < n; j++) {
            A[(size_t)(n + i) * n2 + j] = -(which == 4 ? c->KT1[i * n + j] : Gs[i * n + j]);
            /* the velocity block: the aerodynamic damping's */
            A[(size_t)(n + i) * n2 + n + j] = which == 4 ? 0.0 : 0.0 - Gd[i * n + j];
        }
    }
    if (which == 4) return;
    for (i = 0; i < nt; i++) {
        double bt[NU];
        bt[0] = Gf0u[i];
        bt[1] = Gf[2 * i + 1];
        bt[3] = Gf[2 * i];
        bt[2] = (i < n && which == 0) ? c->inertial[2 * i + 1] : 0.0;
        bt[4] = (i < n && which == 0) ? c->inertial[2 * i] : 0.0;
        if (i < n) {
            for (j = 0; j < NU; j++) { B[(size_t)(n + i) * NU + j] = bt[j]; D[(size_t)(1 + i) * NU + j] = bt[j]; }
        } else {
            for (j = 0; j < NU; j++) D[(size_t)(i + 1) * NU + j] = bt[j];
        }
    }
    for (j = 0; j < n; j++) if (which == 0) C[j] = c->tip[j];
    for (i = n; i < nt; i++)
        for (j = 0; j < n; j++) {
            C[(size_t)(i + 1) * n2 + j] = -Gs[i * n + j];
            C[(size_t)(i + 1) * n2 + n + j] = -Gd[i * n + j];
        }
}

static void assemble_base(const HsvConfig *c, int order, double mach, double q, double a, double T, int which,
                          double *A, double *B, double *C, double *D, double *gs_out, const double *lw) {
    assemble_body(c, order, mach, q, a, T, which, A, B, C, D, gs_out, lw);
}

#ifdef HSV_AVX
__attribute__((target("avx")))
static void assemble_avx(const HsvConfig *c, int order, double mach, double q, double a, double T, int which,
                         double *A, double *B, double *C, double *D, double *gs_out, const double *lw) {
    assemble_body(c, order, mach, q, a, T, which, A, B, C, D, gs_out, lw);
}
#endif

/* assemble_body, for AVX where the CPU has it (every step of a moving condition) */
static void assemble(const HsvConfig *c, int order, double mach, double q, double a, double T, int which,
                     double *A, double *B, double *C, double *D, double *gs_out, const double *lw) {
#ifdef HSV_AVX
    if (__builtin_cpu_supports("avx")) {
        assemble_avx(c, order, mach, q, a, T, which, A, B, C, D, gs_out, lw);
        return;
    }
#endif
    assemble_base(c, order, mach, q, a, T, which, A, B, C, D, gs_out, lw);
}

/* sum a[j] b[j] in four interleaved partial sums (independent chains), then
 * (s0 + s1) + (s2 + s3): a fixed order, so results are reproducible */
static double dot(const double *a, const double *b, int n) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int j = 0;
    for (; j + 4 <= n; j += 4) {
        s0 += a[j] * b[j];
        s1 += a[j + 1] * b[j + 1];
        s2 += a[j + 2] * b[j + 2];
        s3 += a[j + 3] * b[j + 3];
    }
    for (; j < n; j++) s0 += a[j] * b[j];
    return (s0 + s1) + (s2 + s3);
}

/* dx = A x + B u of the system s at the instance's inputs (2n rows) */
static void state_rate(const SysCache *s, const Model *m, const double *x, double *dx) {
    const int n2 = 2 * m->n;
    int i, j;
    for (i = 0; i < n2; i++) {
        double acc = 0.0;
        for (j = 0; j < n2; j++) acc += s->A[(size_t)i * n2 + j] * x[j];
        for (j = 0; j < NU; j++) acc += s->B[(size_t)i * NU + j] * m->inp[j];
        dx[i] = acc;
    }
}

/* local piston theory's weights at cond = (mach, q_inf, a_inf, alpha) in lw, or NULL
 * (classical piston theory) */
static const double *cond_weights(Instance *I, const double cond[4], double lw[9]) {
    const HsvConfig *c;
    if (M_(I)->order != ORDER_LOCAL) return NULL;
    c = config_of(I);
    local_weights(local_at(I, c->thickness_ratio, cond[0], cond[2], cond[3]), cond[1], c->thickness_ratio, lw);
    return lw;
}

/* 1 if the len values are finite (|v| <= DBL_BIG): an exponent field of all ones sets
 * bit 63 of (bits & exponent mask) + 2^52; integer operations, vectorizable */
static int all_finite(const double *v, int len) {
    uint64_t acc = 0;
    int i;
    for (i = 0; i < len; i++) {
        uint64_t b;
        memcpy(&b, v + i, sizeof b);
        acc |= (b & 0x7ff0000000000000ULL) + 0x0010000000000000ULL;
    }
    return !(acc >> 63);
}

/* max |v_i| over the values that are not NaN (0 if none), in four independent maxima */
static double max_abs(const double *v, int len) {
    double m[4] = {0.0, 0.0, 0.0, 0.0};
    int i, k;
    for (i = 0; i + 4 <= len; i += 4)
        for (k = 0; k < 4; k++) { const double a = fabs(v[i + k]); m[k] = a > m[k] ? a : m[k]; }
    for (; i < len; i++) { const double a = fabs(v[i]); m[0] = a > m[0] ? a : m[0]; }
    m[0] = m[1] > m[0] ? m[1] : m[0];
    m[2] = m[3] > m[2] ? m[3] : m[2];
    return m[2] > m[0] ? m[2] : m[0];
}

/* max |KT1| and max |K| of the system's configuration c (sys_config: KT1 is the field's KT
 * in the aerodynamic mode), cached under (configuration, mode, field coefficients) */
static const double *kt_maxima(Instance *I, const HsvConfig *c) {
    const Model *m = M_(I);
    KtMaxCache *k = &C_(I)->kt_max;
    if (!(k->ok && k->cfg == m->cfg && kc_equal(m, k->heat, k->kc))) {
        k->max[0] = max_abs(c->KT1, c->n * c->n);
        k->max[1] = max_abs(c->K, c->n * c->n);
        k->cfg = m->cfg;
        k->heat = m->heat_on;
        memcpy(k->kc, m->kc, sizeof k->kc);
        k->ok = 1;
    }
    return k->max;
}

/* B, C, D at the current flight condition (they do not depend on delta_T), and
 * A at the delta_T of the cache entry (cached) */
static SysCache *ensure_condition(Instance *I) {
    const Model *m = M_(I);
    SysCache *s = &C_(I)->sys;
    const double *in = m->inp;
    const double cond[4] = {in[IN_MACH], in[IN_Q], in[IN_A], key_alpha(m)};
    double lw[9];
    HsvConfig tmp;
    refresh_kt(I);
    if (s->ok && s->cfg == m->cfg && s->order == m->order && s->key[0] == cond[0]
        && s->key[1] == cond[1] && s->key[2] == cond[2] && s->key[3] == cond[3]) return s;
    assemble(sys_config(I, &tmp), m->order, in[IN_MACH], in[IN_Q], in[IN_A], sys_T(m), 0,
             s->A, s->B, s->C, s->D, s->Gs, cond_weights(I, cond, lw));
    {   /* which parts are finite (a huge q_inf or delta_T overflows them): the
         * top rows of A are [0 I], the bottom rows [-stiffness, -damping] */
        const HsvConfig *c = sys_config(I, &tmp);
        const int n = c->n, n2 = 2 * n;
        int i, rest = 1, stiff = 1;
        double gs;
        for (i = n; i < n2; i++) {
            const double *row = s->A + (size_t)i * n2;
            stiff &= all_finite(row, n);
            rest &= all_finite(row + n, n) & all_finite(s->B + (size_t)i * NU, NU);
        }
        gs = max_abs(s->Gs, n * n);
        s->finite_rest = rest;
        s->finite_stiff = stiff;
        s->kt1_max = kt_maxima(I, c)[0];
        /* a non-finite G_stiff: the entries decide */
        s->k_gs_max = all_finite(s->Gs, n * n) ? kt_maxima(I, c)[1] + gs : HUGE_VAL;
    }
    memcpy(s->key, cond, sizeof cond); s->T = sys_T(m);
    s->cfg = m->cfg;
    s->order = m->order;
    s->ok = 1;
    return s;
}

/* A, B, C, D at the current inputs: a new delta_T at the same condition
 * recomputes only the stiffness block, by assemble()'s own formula
 * -((K + T KT1) + G_stiff), so the values do not depend on the cache's history */
static const SysCache *ensure_system(Instance *I) {
    const Model *m = M_(I);
    SysCache *s = ensure_condition(I);
    const double T = sys_T(m);
    if (s->T != T) {
        HsvConfig tmp;
        const HsvConfig *c = sys_config(I, &tmp);
        const int n = c->n, n2 = 2 * n;
        int i, j, stiff = 1;
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) {
                const double v = -((c->K[i * n + j] + T * c->KT1[i * n + j]) + s->Gs[i * n + j]);
                s->A[(size_t)(n + i) * n2 + j] = v;
                stiff &= fabs(v) <= DBL_BIG;
            }
        s->finite_stiff = stiff;
        s->T = T;
    }
    return s;
}

/* ------------------------------------------------------- input checks */

static int outside(double v, int has_lo, int has_hi, int lo_open, int hi_open, double lo, double hi) {
    return (has_lo && (v < lo || (lo_open && v <= lo))) || (has_hi && (v > hi || (hi_open && v >= hi)));
}

static int input_bad(const Model *m, int i) {
    const double v = m->inp[i];
    return !is_finite(v) || outside(v, IN_HAS_LO[i], IN_HAS_HI[i], IN_LO_OPEN[i], IN_HI_OPEN[i], IN_LO[i], IN_HI[i]);
}

static int inputs_ok(const Model *m) {
    int i;
    for (i = 0; i < NIN; i++) if (input_bad(m, i)) return 0;
    return 1;
}

/* aero_theory = 'local' (ValidityMonitor._local_flow's error): 1 and why (if not NULL)
 * where the edge flow at the inputs cannot be formed -- a detached shock (the message of
 * hsvcs.model.edgeflow.detachment) or an expansion to vacuum; 0 for the classical theory */
static int local_error(Instance *I, char *why, size_t len) {
    const Model *m = M_(I);
    const double mach = m->inp[IN_MACH], alpha = m->inp[IN_ALPHA], tau = config_of(I)->thickness_ratio;
    const LocalCache *lc;
    double turn, dmax;
    if (m->order != ORDER_LOCAL) return 0;
    if (mach > 1.0 && hsv_detachment(mach, alpha, tau, &turn, &dmax)) {
        if (why) snprintf(why, len, MSG_LOCAL_DETACHED, alpha >= 0 ? "lower" : "upper", degrees(turn), mach,
                          degrees(dmax));
        return 1;
    }
    lc = local_at(I, tau, mach, m->inp[IN_A], alpha);
    if (lc->rc == EDGE_OK) return 0;
    if (!why) return 1;
    if (lc->rc == EDGE_VACUUM) snprintf(why, len, MSG_LOCAL_VACUUM, degrees(lc->nu_bad), degrees(hsv_nu_max()));
    else if (lc->rc == EDGE_SUBSONIC)   /* at alpha, or at the secant's incidence (alpha_bad) */
        subsonic_message(why, len, MSG_LOCAL_SUBSONIC, mach, m->inp[IN_A], lc->alpha_bad, tau);
    else if (lc->rc == EDGE_DETACHED) {   /* the secant's incidence (alpha itself: above) */
        (void)hsv_detachment(mach, lc->alpha_bad, tau, &turn, &dmax);
        snprintf(why, len, MSG_LOCAL_DETACHED, lc->alpha_bad >= 0 ? "lower" : "upper", degrees(turn), mach,
                 degrees(dmax));
    } else {
        char r1[40], r2[40];
        snprintf(why, len, "the edge flow of local piston theory at mach = %s, alpha = %s rad cannot be computed "
                 "(error %d)", fmu_repr(mach, r1), fmu_repr(alpha, r2), lc->rc);
    }
    return 1;
}

/* ValidityMonitor.valid: the inputs finite, in their ranges and (local) the edge flow formed */
static int inputs_valid(Instance *I) { return inputs_ok(M_(I)) && !local_error(I, NULL, 0); }

/* the messages of ValidityMonitor.errors, joined as SlaveCore joins them */
static void input_errors(const Model *m, char *out, size_t len) {
    int i;
    size_t pos = 0;
    char r[40];
    out[0] = '\0';
    for (i = 0; i < NIN && pos < len; i++) {
        const double v = m->inp[i];
        int w;
        if (!input_bad(m, i)) continue;
        if (pos) {
            w = snprintf(out + pos, len - pos, MSG_JOIN);
            if (w > 0) pos += (size_t)w;
            if (pos >= len) break;
        }
        w = snprintf(out + pos, len - pos, is_finite(v) ? IN_MSG_OUTSIDE[i] : IN_MSG_NOT_FINITE[i], fmu_repr(v, r));
        if (w > 0) pos += (size_t)w;
    }
}

/* ... and (local) the edge flow's error when every input is in its range */
static void all_errors(Instance *I, char *out, size_t len) {
    input_errors(M_(I), out, len);
    if (!out[0]) local_error(I, out, len);
}

static int is_buckled(const Instance *I) {
    const Model *m = M_(I);
    const HsvConfig *c = config_of(I);
    if (m->heat_on) return heat_buckled((Instance *)I);
    return c->has_buckling && m->inp[IN_T] >= c->buckling_t_ref;
}

/* ValidityMonitor.update: each warning is logged when its condition starts to
 * hold and again only after it has cleared; returns 1 if one was logged */
static int warnings(Instance *I) {
    Model *m = M_(I);
    const HsvConfig *c = config_of(I);
    const double mach = m->inp[IN_MACH], alpha = m->inp[IN_ALPHA], delta_T = m->inp[IN_T];
    const double tau_w = c->thickness_ratio, t_buckling = c->buckling_t_ref;
    char R[4][40];
    int now[NWARN], k, logged = 0, low = 0;           /* local: the face of the lowest edge Mach */
    if (m->order == ORDER_LOCAL) {   /* local piston theory's own limits (a near-sonic face) */
        const HsvGas *f = local_at(I, tau_w, mach, m->inp[IN_A], alpha)->faces;
        for (k = 1; k < HSV_NFACES; k++) if (f[k].mach < f[low].mach) low = k;
        now[W_MACH_LOW] = f[low].mach < LOCAL_MACH_MIN;
        now[W_MACH_THICKNESS] = now[W_MACH_ALPHA] = 0;
    } else {
        now[W_MACH_LOW] = mach < MACH_MIN_VALUE;
        now[W_MACH_THICKNESS] = mach * tau_w > MACH_THICKNESS_MAX_VALUE;
        now[W_MACH_ALPHA] = fabs(mach * alpha) > MACH_ALPHA_MAX_VALUE;
    }
    now[W_BUCKLED] = !m->heat_on && is_buckled(I);     /* aerodynamic: heat_warnings */
    (void)delta_T; (void)t_buckling; (void)alpha; (void)tau_w;
    for (k = 0; k < NWARN; k++) {
        if (now[k] && !m->warned[k]) {
            logged = 1;
            if (k == W_MACH_LOW && m->order == ORDER_LOCAL)
                fmu_log(I, fmi2Warning, "logStatusWarning", MSG_LOCAL_WARN_MACH_LOW, fmu_repr(mach, R[0]),
                        fmu_repr(alpha, R[1]), local_at(I, tau_w, mach, m->inp[IN_A], alpha)->faces[low].mach,
                        EDGE_FACE_NAME(low), mach, alpha);
            else if (k == W_MACH_LOW)
                fmu_log(I, fmi2Warning, "logStatusWarning", MSG_WARN_MACH_LOW, MSG_WARN_MACH_LOW_ARGS(R));
            else if (k == W_MACH_THICKNESS)
                fmu_log(I, fmi2Warning, "logStatusWarning", MSG_WARN_MACH_THICKNESS,
                        MSG_WARN_MACH_THICKNESS_ARGS(R));
            else if (k == W_MACH_ALPHA)
                fmu_log(I, fmi2Warning, "logStatusWarning", MSG_WARN_MACH_ALPHA, MSG_WARN_MACH_ALPHA_ARGS(R));
            else
                fmu_log(I, fmi2Warning, "logStatusWarning", MSG_WARN_BUCKLED, MSG_WARN_BUCKLED_ARGS(R));
        }
        m->warned[k] = now[k];
    }
    return logged;
}

/* ------------------------------------------------------- initialization */

static int real_equal(double a, double b) {
    return a == b || fabs(a - b) <= 1e-12 * (fabs(a) > fabs(b) ? fabs(a) : fabs(b));
}

static const char *strip(const char *s, char *buf, size_t len) {
    size_t a = 0, b = strlen(s);
    while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\n' || s[a] == '\r' || s[a] == '\f' || s[a] == '\v')) a++;
    while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\n' || s[b - 1] == '\r'
                     || s[b - 1] == '\f' || s[b - 1] == '\v')) b--;
    if (b - a >= len) b = a + len - 1;
    memcpy(buf, s + a, b - a);
    buf[b - a] = '\0';
    return buf;
}

/* the checks of hsvcs.fmu.slave.check_parameters (ranges, in PARAMETER_NAMES order),
 * then the configuration, then the values fixed at build time; "" if fine */
/* the range check of Real parameter i (set bit: bit); 1 and the message if it fails */
static int real_param_error(const Model *m, int i, unsigned bit, char *err, size_t len) {
    const double v = m->rpar[i];
    char r1[40];
    if (!(m->set_mask & (1u << bit))) return 0;
    if (!is_finite(v)) { snprintf(err, len, RPAR_MSG_NOT_FINITE[i], fmu_repr(v, r1)); return 1; }
    if (RPAR_MSG_OUTSIDE[i] && outside(v, RPAR_HAS_LO[i], RPAR_HAS_HI[i], RPAR_LO_OPEN[i], RPAR_HI_OPEN[i],
                                       RPAR_LO[i], RPAR_HI[i])) {
        snprintf(err, len, RPAR_MSG_OUTSIDE[i], fmu_repr(v, r1));
        return 1;
    }
    return 0;
}

static void check_parameters(const Model *m, int *cfg_out, char *err, size_t len) {
    char name[256], r1[40], r2[40], q1[300], q2[300], pv[64], hv[64], av[64];
    int i, cfg = -1;
    const HsvConfig *c;
    err[0] = '\0';
    *cfg_out = -1;
    for (i = 0; i < 4; i++) if (real_param_error(m, i, P_TAPER + i, err, len)) return;
    for (i = 0; i < 2; i++) {
        const int v = m->ipar[i];
        if (!(m->set_mask & (1u << (P_NMODES + i)))) continue;
        if (v < IPAR_LO[i] || v > IPAR_HI[i]) { snprintf(err, len, IPAR_MSG_OUTSIDE[i], v); return; }
    }
    strip(m->profile, pv, sizeof pv);
    if (m->set_mask & (1u << P_PROFILE)) {
        int ok = 0;
        for (i = 0; i < NPROFILES; i++) ok |= strcmp(pv, PROFILE_ALLOWED[i]) == 0;
        if (!ok) { snprintf(err, len, MSG_PROFILE, fmu_str_repr(m->profile, q1, sizeof q1)); return; }
    }
    strip(m->heating, hv, sizeof hv);
    if (m->set_mask & (1u << P_HEATING)) {
        int ok = 0;
        for (i = 0; i < NHEATING; i++) ok |= strcmp(hv, HEATING_ALLOWED[i]) == 0;
        if (!ok) { snprintf(err, len, MSG_HEATING, fmu_str_repr(m->heating, q1, sizeof q1)); return; }
    }
    if (real_param_error(m, RPAR_TSTEP, P_TSTEP, err, len)) return;
    if (real_param_error(m, RPAR_ZETA, P_ZETA, err, len)) return;
    strip(m->aero, av, sizeof av);
    if (m->set_mask & (1u << P_AERO)) {
        int ok = 0;
        for (i = 0; i < NAERO; i++) ok |= strcmp(av, AERO_ALLOWED[i]) == 0;
        if (!ok) { snprintf(err, len, MSG_AERO, fmu_str_repr(m->aero, q1, sizeof q1)); return; }
    }
    strip(m->config, name, sizeof name);
    if (name[0] == '\0') cfg = CFG_DEFAULT;
    for (i = 0; i < NCFG && cfg < 0; i++) if (strcmp(name, HSV_CONFIGS[i].name) == 0) cfg = i;
    if (cfg < 0) {
        snprintf(err, len, MSG_BAD_CONFIG, fmu_str_repr(m->config, q1, sizeof q1), HSV_CONFIG_LIST);
        return;
    }
    c = &HSV_CONFIGS[cfg];
    fmu_str_repr(c->name, q2, sizeof q2);
    for (i = 0; i < 4; i++) {
        const double v = m->rpar[i], baked[4] = {c->taper, c->sweep, c->plate_thickness, c->pivot};
        if ((m->set_mask & (1u << (P_TAPER + i))) && !real_equal(v, baked[i])) {
            snprintf(err, len, MSG_FIXED, RPAR_NAME[i], fmu_repr(v, r1), fmu_repr(baked[i], r2), q2);
            return;
        }
    }
    if ((m->set_mask & (1u << P_ZETA)) && !(c->damping_uniform && real_equal(m->rpar[RPAR_ZETA], c->damping_ratio))) {
        snprintf(err, len, MSG_FIXED, RPAR_NAME[RPAR_ZETA], fmu_repr(m->rpar[RPAR_ZETA], r1), c->damping_text, q2);
        return;
    }
    if ((m->set_mask & (1u << P_NMODES)) && m->ipar[0] != c->n_modes && m->ipar[0] != c->n_modes_config) {
        snprintf(r1, sizeof r1, "%d", m->ipar[0]);
        snprintf(r2, sizeof r2, "%d", c->n_modes);
        snprintf(err, len, MSG_FIXED, IPAR_NAME[0], r1, r2, q2);
        return;
    }
    if ((m->set_mask & (1u << P_PROFILE)) && strcmp(pv, c->temperature_profile) != 0) {
        char b1[300];
        snprintf(err, len, MSG_FIXED, "temperature_profile", fmu_str_repr(m->profile, q1, sizeof q1),
                 fmu_str_repr(c->temperature_profile, b1, sizeof b1), q2);
        return;
    }
    *cfg_out = cfg;
}

/* SlaveCore.initialize: parameters, the model, the start values and their warnings */
fmi2Status model_exit_init(Instance *I) {
    Model *m = M_(I);
    char err[1400], why[4096];
    int cfg, k;
    fmi2Status status = fmi2OK;
    const HsvConfig *c;
    m->cfg = -1;
    m->y_ok = 0;
    m->has_held = 0;
    for (k = 0; k < NWARN; k++) m->warned[k] = 0;
    heat_clear(m);
    check_parameters(m, &cfg, err, sizeof err);
    if (err[0]) {
        snprintf(m->init_error, sizeof m->init_error, "%s", err);
        fmu_log(I, fmi2Error, "logStatusError", MSG_INIT_FAILED, err);
        return fmi2Error;
    }
    c = &HSV_CONFIGS[cfg];
    m->cfg = cfg;
    m->n = c->n;
    m->order = (m->set_mask & (1u << P_ORDER)) ? m->ipar[1] : c->piston_order;
    if (aero_local(m, cfg)) m->order = ORDER_LOCAL;    /* piston_order has no effect */
    m->init_error[0] = '\0';
    heat_start(I);
    if (c->n > N_EXPOSED) {
        fmu_log(I, fmi2Warning, "logStatusWarning", MSG_MODES, c->n, N_EXPOSED, N_EXPOSED);
        status = fmi2Warning;
    }
    if (!inputs_valid(I)) {
        all_errors(I, why, sizeof why);
        fmu_log(I, fmi2Error, "logStatusError", MSG_START_VALUES, why);
        return fmi2Error;
    }
    if (m->heat_on && heat_detached(m, c, why, sizeof why)) {
        fmu_log(I, fmi2Error, "logStatusError", MSG_START_VALUES, why);
        return fmi2Error;
    }
    k = warnings(I);
    k = heat_warnings(I) || k;
    return k ? fmi2Warning : status;
}

/* --------------------------------------------------------- outputs */

static void evaluate_outputs(Instance *I) {
    Model *m = M_(I);
    const int n = m->n, n2 = 2 * n, k = n < N_EXPOSED ? n : N_EXPOSED;
    const SysCache *s;
    double y[NY] = {0.0};
    int i, j;
    if (m->y_ok) return;
    if (m->cfg < 0 || !inputs_valid(I)) return;     /* keep the last valid outputs */
    s = ensure_condition(I);
    for (i = 0; i < n + 3; i++) {
        /* the rows of Q[1..n] have C = 0 (assemble: the generalized forces depend on the
         * inputs only), where the dot product of the finite x would be +0 too */
        double acc = i >= 1 && i <= n ? 0.0 : dot(s->C + (size_t)i * n2, m->x, n2);
        for (j = 0; j < NU; j++) acc += s->D[(size_t)i * NU + j] * m->inp[j];
        y[i] = acc;
    }
    memset(m->y, 0, sizeof m->y);
    m->y[0] = y[0];
    for (i = 0; i < k; i++) m->y[1 + i] = y[1 + i];
    m->y[1 + N_EXPOSED] = y[n + 1];
    m->y[2 + N_EXPOSED] = y[n + 2];
    for (i = 0; i < k; i++) m->y[3 + N_EXPOSED + i] = m->x[i];
    if (m->heat_on) memcpy(m->yt, heat_of_field(I)->out, sizeof m->yt);   /* ThermalCoupling.outputs */
    else {   /* ProfileTemperatures.outputs */
        const HsvConfig *c = config_of(I);
        const double T = m->inp[IN_T];
        m->yt[0] = c->t0 + T * (T >= 0.0 ? c->tau_max : c->tau_min);
        m->yt[1] = c->t0 + T * c->tau_mean;
        m->yt[2] = c->t0 + T * c->tau_leading_edge;
        m->yt[3] = T;
    }
    m->y_ok = 1;
}

static double stability_margin(Instance *I) {
    Model *m = M_(I);
    MarginCache *mc = &C_(I)->margin;
    const double *in = m->inp;
    double r;
    int rc;
    if (m->cfg < 0 || !inputs_valid(I)) return NAN;
    if (mc->ok && mc->cfg == m->cfg && mc->order == m->order && mc->key[0] == in[IN_MACH]
        && mc->key[1] == in[IN_Q] && mc->key[2] == in[IN_A] && mc->key[3] == in[IN_T]
        && mc->key[4] == key_alpha(m) && kc_equal(m, mc->heat, mc->kc))
        return mc->margin;
    rc = max_real_eig(2 * m->n, ensure_system(I)->A, &r, LIN_(I));
    if (rc == 0) mc->margin = -r;
    else {
        mc->margin = NAN;
        if (!m->out_error_logged) {
            char r4[4][40];
            m->out_error_logged = 1;
            if (rc == EIG_NOT_FINITE)
                fmu_log(I, fmi2Warning, "logStatusWarning",
                        "stability_margin: the system matrix A at mach = %s, q_inf = %s Pa, a_inf = %s m/s, "
                        "delta_T = %s K is not finite (overflow); the output is NaN", fmu_repr(in[IN_MACH], r4[0]),
                        fmu_repr(in[IN_Q], r4[1]), fmu_repr(in[IN_A], r4[2]), fmu_repr(in[IN_T], r4[3]));
            else
                fmu_log(I, fmi2Warning, "logStatusWarning",
                        "stability_margin: the QR iteration did not converge; the output is NaN");
        }
    }
    mc->key[0] = in[IN_MACH]; mc->key[1] = in[IN_Q]; mc->key[2] = in[IN_A]; mc->key[3] = in[IN_T];
    mc->key[4] = key_alpha(m);
    mc->heat = m->heat_on; memcpy(mc->kc, m->kc, sizeof mc->kc);
    mc->cfg = m->cfg;
    mc->order = m->order;
    mc->ok = 1;
    return mc->margin;
}

/* ---------------------------------------------------- variable access */

static fmi2Status bad_vr(Instance *I, const char *fn, fmi2ValueReference vr) {
    fmu_log(I, fmi2Error, "logStatusError", "%s: value reference %u is not a variable of this type", fn,
            (unsigned)vr);
    return fmi2Error;
}

static fmi2Status param_locked(Instance *I, const char *name) {
    if (I->phase == PHASE_INSTANTIATED || I->phase == PHASE_INIT) return fmi2OK;
    fmu_log(I, fmi2Error, "logStatusError",
            "parameter '%s' is fixed (variability fixed): it can only be set before "
            "fmi2ExitInitializationMode (call fmi2Reset first)", name);
    return fmi2Error;
}

fmi2Status model_get_real(Instance *I, fmi2ValueReference vr, fmi2Real *v) {
    Model *m = M_(I);
    if (vr < NIN) { *v = m->inp[vr]; return fmi2OK; }
    if (vr >= VR_TIP && vr < VR_MARGIN) {
        evaluate_outputs(I);
        *v = m->y[vr - VR_TIP];
        return fmi2OK;
    }
    if (vr == VR_MARGIN) { *v = stability_margin(I); return fmi2OK; }
    if (vr >= VR_TWALL && vr < VR_TWALL + NTWALL) {
        evaluate_outputs(I);
        *v = m->yt[vr - VR_TWALL];
        return fmi2OK;
    }
    if (vr >= VR_TAPER && vr <= VR_PIVOT) { *v = m->rpar[vr - VR_TAPER]; return fmi2OK; }
    if (vr == VR_TSTEP) { *v = m->rpar[RPAR_TSTEP]; return fmi2OK; }
    if (vr == VR_ZETA) { *v = m->rpar[RPAR_ZETA]; return fmi2OK; }
    if (vr >= VR_X1 && vr < VR_X1 + NX) { *v = m->x[vr - VR_X1]; return fmi2OK; }
    if (vr >= VR_DX1 && vr < VR_DX1 + NX) {      /* quiet: 0 before initialization or on bad inputs */
        const int i = (int)(vr - VR_DX1), n2 = 2 * m->n;
        double dx[NX];
        *v = 0.0;
        if (m->cfg >= 0 && inputs_ok(m) && i < n2) {
            state_rate(ensure_system(I), m, m->x, dx);
            *v = dx[i];
        }
        return fmi2OK;
    }
    return bad_vr(I, "fmi2GetReal", vr);
}

fmi2Status model_set_real(Instance *I, fmi2ValueReference vr, fmi2Real v) {
    Model *m = M_(I);
    if (vr < NIN) { m->inp[vr] = v; m->y_ok = 0; return fmi2OK; }
    if (vr >= VR_TAPER && vr <= VR_PIVOT) {
        fmi2Status s = param_locked(I, RPAR_NAME[vr - VR_TAPER]);
        if (s != fmi2OK) return s;
        m->rpar[vr - VR_TAPER] = v;
        m->set_mask |= 1u << (P_TAPER + (vr - VR_TAPER));
        return fmi2OK;
    }
    if (vr == VR_TSTEP) {
        fmi2Status s = param_locked(I, RPAR_NAME[RPAR_TSTEP]);
        if (s != fmi2OK) return s;
        m->rpar[RPAR_TSTEP] = v;
        m->set_mask |= 1u << P_TSTEP;
        return fmi2OK;
    }
    if (vr == VR_ZETA) {
        fmi2Status s = param_locked(I, RPAR_NAME[RPAR_ZETA]);
        if (s != fmi2OK) return s;
        m->rpar[RPAR_ZETA] = v;
        m->set_mask |= 1u << P_ZETA;
        return fmi2OK;
    }
    if (vr >= VR_X1 && vr < VR_X1 + NX) {
        if (!is_finite(v)) {
            char r[40];
            fmu_log(I, fmi2Error, "logStatusError", "fmi2SetReal: x[%u] = %s is not finite; the state is kept",
                    (unsigned)(vr - VR_X1 + 1), fmu_repr(v, r));
            return fmi2Error;
        }
        m->x[vr - VR_X1] = v; m->y_ok = 0; return fmi2OK;
    }
    return bad_vr(I, "fmi2SetReal", vr);
}

fmi2Status model_get_integer(Instance *I, fmi2ValueReference vr, fmi2Integer *v) {
    Model *m = M_(I);
    if (vr == VR_NMODES || vr == VR_ORDER) { *v = m->ipar[vr - VR_NMODES]; return fmi2OK; }
    return bad_vr(I, "fmi2GetInteger", vr);
}

fmi2Status model_set_integer(Instance *I, fmi2ValueReference vr, fmi2Integer v) {
    Model *m = M_(I);
    if (vr == VR_NMODES || vr == VR_ORDER) {
        fmi2Status s = param_locked(I, IPAR_NAME[vr - VR_NMODES]);
        if (s != fmi2OK) return s;
        m->ipar[vr - VR_NMODES] = v;
        m->set_mask |= 1u << (P_NMODES + (vr - VR_NMODES));
        return fmi2OK;
    }
    return bad_vr(I, "fmi2SetInteger", vr);
}

fmi2Status model_get_boolean(Instance *I, fmi2ValueReference vr, fmi2Boolean *v) {
    Model *m = M_(I);
    if (vr == VR_BUCKLED) { *v = (m->cfg >= 0 && is_buckled(I)) ? fmi2True : fmi2False; return fmi2OK; }
    return bad_vr(I, "fmi2GetBoolean", vr);
}

fmi2Status model_set_boolean(Instance *I, fmi2ValueReference vr, fmi2Boolean v) {
    (void)v;
    return bad_vr(I, "fmi2SetBoolean", vr);
}

fmi2Status model_get_string(Instance *I, fmi2ValueReference vr, fmi2String *v) {
    Model *m = M_(I);
    if (vr == VR_CONFIG) { *v = m->config; return fmi2OK; }
    if (vr == VR_PROFILE) { *v = m->profile; return fmi2OK; }
    if (vr == VR_HEATING) { *v = m->heating; return fmi2OK; }
    if (vr == VR_AERO) { *v = m->aero; return fmi2OK; }
    return bad_vr(I, "fmi2GetString", vr);
}

fmi2Status model_set_string(Instance *I, fmi2ValueReference vr, fmi2String v) {
    Model *m = M_(I);
    char *dst;
    const char *name;
    size_t len;
    unsigned bit;
    fmi2Status s;
    if (vr == VR_CONFIG) { dst = m->config; len = sizeof m->config; name = "config"; bit = P_CONFIG; }
    else if (vr == VR_PROFILE) {
        dst = m->profile; len = sizeof m->profile; name = "temperature_profile"; bit = P_PROFILE;
    } else if (vr == VR_HEATING) {
        dst = m->heating; len = sizeof m->heating; name = "heating"; bit = P_HEATING;
    } else if (vr == VR_AERO) {
        dst = m->aero; len = sizeof m->aero; name = "aero_theory"; bit = P_AERO;
    } else return bad_vr(I, "fmi2SetString", vr);
    s = param_locked(I, name);
    if (s != fmi2OK) return s;
    if (!v) v = "";
    if (strlen(v) >= len) {
        fmu_log(I, fmi2Error, "logStatusError", "parameter '%s': the value is longer than %u characters",
                name, (unsigned)(len - 1));
        return fmi2Error;
    }
    strcpy(dst, v);
    m->set_mask |= 1u << bit;
    return fmi2OK;
}

/* -------------------------------------------------------- stepping */

/* Lagrange weights of the nodes k-2 .. k+3 at T = (k + f) dT (hsvcs.fmu.stepper.quintic_weights) */
/* hsvcs.fmu.stepper.step_key: h rounded to STEP_KEY_BITS significant bits (half to
 * even, as Python's round), the step a held condition's matrix is formed and cached for:
 * hosts' h = t_next - t varies in its last bits, which would miss every cache */
static double step_key(double h) {
    int e;
    const double m = frexp(h, &e), k = ldexp(nearbyint(ldexp(m, STEP_KEY_BITS)), e - STEP_KEY_BITS);
    return is_finite(k) ? k : h;      /* h within 2^-33 of DBL_MAX rounds up: keep h */
}

static void quintic_weights(double f, double w[6]) {
    const double a = f + 2.0, b = f + 1.0, c = f, d = f - 1.0, e = f - 2.0, g = f - 3.0;
    const double ab = a * b, eg = e * g, abc = ab * c, deg = d * eg;
    w[0] = -b * c * deg / 120.0;
    w[1] = a * c * deg / 24.0;
    w[2] = -ab * d * eg / 12.0;
    w[3] = ab * c * eg / 12.0;
    w[4] = -abc * d * g / 24.0;
    w[5] = abc * d * e / 120.0;
}

/* the exact step matrix [Phi | Gamma] (n2 x nc, row-major) of x' = A x + B u over h */
static int exact_from(Instance *I, double h, const double *A, const double *B, double *E) {
    Work *w = W_(I);
    const int n2 = 2 * M_(I)->n, nc = n2 + NU;
    int i, j, rc = zoh_discretize(n2, NU, A, B, h, w->Phi, w->Gam, LIN_(I));
    if (rc != 0) return rc;
    for (i = 0; i < n2; i++) {
        for (j = 0; j < n2; j++) E[(size_t)i * nc + j] = w->Phi[(size_t)i * n2 + j];
        for (j = 0; j < NU; j++) E[(size_t)i * nc + n2 + j] = w->Gam[(size_t)i * NU + j];
    }
    return 0;
}

/* ... at the flight condition cond = (mach, q_inf, a_inf, alpha key) and delta_T = T */
static int exact_at(Instance *I, double h, const double cond[4], double T, double *E) {
    const Model *m = M_(I);
    Work *w = W_(I);
    double lw[9];
    assemble(config_of(I), m->order, cond[0], cond[1], cond[2], T, 0, w->A, w->B, w->C, w->D, NULL,
             cond_weights(I, cond, lw));
    return exact_from(I, h, w->A, w->B, E);
}

/* max over rows of |approx - exact| / max |exact row| */
static double row_error(int rows, int cols, const double *approx, const double *exact) {
    double worst = 0.0;
    int i, j;
    for (i = 0; i < rows; i++) {
        double scale = 0.0, e = 0.0;
        for (j = 0; j < cols; j++) {
            const double a = fabs(exact[(size_t)i * cols + j]), d = fabs(approx[(size_t)i * cols + j] - exact[(size_t)i * cols + j]);
            if (a > scale) scale = a;
            if (d > e) e = d;
        }
        if (scale == 0.0) scale = 1.0;
        if (e / scale > worst) worst = e / scale;
    }
    return worst;
}

/* HeldInputStepper.grid_spacing: dT [K] of the T grid for h (0: none), a
 * function of the configuration, the piston order and h only */
static int grid_spacing(Instance *I, double h, double *dT) {
    const Model *m = M_(I);
    Cache *ca = C_(I);
    const HsvConfig *c = config_of(I);
    Work *w = W_(I);
    const int n2 = 2 * m->n, nc = n2 + NU;
    const size_t sz = (size_t)n2 * nc;
    const double ref[4] = {IN_START[IN_MACH], IN_START[IN_Q], IN_START[IN_A], 0.0};
    const double checks[2] = {0.0, GRID_T_CHECK_FRACTION * c->buckling_t_ref};
    const int nchecks = c->has_buckling ? 2 : 1;
    double cand = GRID_DT0, wt[6];
    GridCache *g;
    int i, q, o, rc;
    size_t e;
    for (i = 0; i < NGRID; i++) {
        g = &ca->grid[i];
        if (g->ok && g->cfg == m->cfg && g->order == m->order && g->h == h) { *dT = g->dT; return 0; }
    }
    *dT = 0.0;
    quintic_weights(0.5, wt);
    for (i = 0; i <= GRID_MAX_HALVINGS; i++) {
        double err = 0.0;
        /* a node that overflows (h long at a check temperature near buckling)
         * fails the candidate, as its non-finite error does in the Python stepper */
        for (q = 0; q < nchecks && err <= GRID_TOL; q++) {
            const double k = floor(checks[q] / cand);
            memset(w->E1, 0, sizeof(double) * sz);
            for (o = 0, rc = 0; o < 6 && rc == 0; o++) {
                rc = exact_at(I, h, ref, (k + (o - 2)) * cand, w->E2);
                for (e = 0; e < sz && rc == 0; e++) w->E1[e] += wt[o] * w->E2[e];
            }
            if (rc == 0) rc = exact_at(I, h, ref, (k + 0.5) * cand, w->E2);
            err = rc != 0 ? HUGE_VAL : fmax(err, row_error(n2, nc, w->E1, w->E2));
        }
        if (err <= GRID_TOL) { *dT = cand; break; }
        cand *= 0.5;
    }
    g = &ca->grid[ca->grid_next];
    ca->grid_next = (ca->grid_next + 1) % NGRID;
    g->cfg = m->cfg; g->order = m->order; g->h = h; g->dT = *dT; g->ok = 1;
    return 0;
}

/* the exact step matrix at grid node k (T = k dT) of the condition cond */
static int grid_node(Instance *I, double h, double dT, const double cond[4], double k, const double **E) {
    const Model *m = M_(I);
    Cache *ca = C_(I);
    NodeCache *nd, *victim = NULL;
    int i, rc;
    for (i = 0; i < NNODE; i++) {
        nd = &ca->node[i];
        if (nd->ok && nd->cfg == m->cfg && nd->order == m->order && nd->h == h && nd->dT == dT && nd->k == k
            && nd->cond[0] == cond[0] && nd->cond[1] == cond[1] && nd->cond[2] == cond[2]
            && nd->cond[3] == cond[3]) {
            nd->used = ca->clock;
            *E = nd->E;
            return 0;
        }
    }
    for (i = 0; i < NNODE; i++) {          /* least recently used, not of this stencil */
        nd = &ca->node[i];
        if (nd->ok && nd->used == ca->clock) continue;
        if (!victim || !nd->ok || (victim->ok && nd->used < victim->used)) victim = nd;
        if (!nd->ok) break;
    }
    victim->ok = 0;
    if ((rc = exact_at(I, h, cond, k * dT, victim->E)) != 0) return rc;
    victim->cfg = m->cfg; victim->order = m->order; victim->h = h; victim->dT = dT; victim->k = k;
    memcpy(victim->cond, cond, sizeof victim->cond);
    victim->used = ca->clock;
    victim->ok = 1;
    *E = victim->E;
    return 0;
}

/* the step matrix of a held condition (kind 1: interpolated on the T grid of
 * spacing dT > 0) or the exact one (kind 2), cached under its key */
static int step_matrix(Instance *I, double h, int kind, double dT, const double **E) {
    const Model *m = M_(I);
    MatCache *mc = &C_(I)->mat;
    const double cond[4] = {m->inp[IN_MACH], m->inp[IN_Q], m->inp[IN_A], key_alpha(m)}, T = m->inp[IN_T];
    const int n2 = 2 * m->n;
    const size_t sz = (size_t)n2 * (n2 + NU);
    int rc;
    if (mc->ok && mc->cfg == m->cfg && mc->order == m->order && mc->kind == kind && mc->h == h
        && mc->T == T && mc->cond[0] == cond[0] && mc->cond[1] == cond[1] && mc->cond[2] == cond[2]
        && mc->cond[3] == cond[3] && kc_equal(m, mc->heat, mc->kc)) {
        *E = mc->E;
        return 0;
    }
    mc->ok = 0;
    if (kind == 2) {
        const SysCache *s = ensure_system(I);
        if ((rc = exact_from(I, h, s->A, s->B, mc->E)) != 0) return rc;
    } else {
        const double t = T / dT, k = floor(t);
        const double *N[6];
        double wt[6];
        size_t e;
        int o;
        C_(I)->clock++;
        for (o = 0; o < 6; o++)
            if ((rc = grid_node(I, h, dT, cond, k + (o - 2), &N[o])) != 0) return rc;
        quintic_weights(t - k, wt);
        for (e = 0; e < sz; e++)
            mc->E[e] = wt[0] * N[0][e] + wt[1] * N[1][e] + wt[2] * N[2][e] + wt[3] * N[3][e]
                       + wt[4] * N[4][e] + wt[5] * N[5][e];
    }
    mc->cfg = m->cfg; mc->order = m->order; mc->kind = kind; mc->h = h; mc->T = T;
    mc->heat = m->heat_on; memcpy(mc->kc, m->kc, sizeof mc->kc);
    memcpy(mc->cond, cond, sizeof mc->cond);
    mc->ok = 1;
    *E = mc->E;
    return 0;
}

/* sum |v_i| in four interleaved partial sums (independent chains: the stopping test of
 * the Taylor series runs it on every term), then (s0 + s1) + (s2 + s3) */
HSV_INLINE double norm1(const double *v, int len) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int i = 0;
    for (; i + 4 <= len; i += 4) {
        s0 += fabs(v[i]);
        s1 += fabs(v[i + 1]);
        s2 += fabs(v[i + 2]);
        s3 += fabs(v[i + 3]);
    }
    for (; i < len; i++) s0 += fabs(v[i]);
    return (s0 + s1) + (s2 + s3);
}

/* Moving condition: x+ = x + sum_{k>=1} (h A)^(k-1) h (A x + B u) / k!, the
 * action of expm(h [[A, B], [0, 0]]) on [x; u], summed in the coordinates
 * q_i omega_i (omega_i = sqrt(K_ii), the cold frequencies) where |h A|_1 is
 * about omega_max h, in s = ceil(|h A|_1 / TAYLOR_THETA) equal substeps.
 * Stops at the first k with (k + 1) >= 2 |h A / s|_1 and |term_k|_1 <=
 * TAYLOR_TOL |sum|_1: the rest of the series is then below |term_k|_1.
 * Returns 1 (use the exact matrix) if more than TAYLOR_MAX_SUBSTEPS are needed. */
/* y (ld) = y0 + L v (y0 NULL: 0; y0 has n rows, the rest of y starts at 0), L (n x 2n)
 * stored by columns with ld >= n rows, zero below row n (Lt[j ld + i] = L[i][j]; ld a
 * multiple of 4: whole vectors, no remainder loop): four columns at a time, independent
 * sums over the rows (vectorizable; the pointers do not alias, so no run-time overlap
 * checks). Rows n..ld-1 of y are 0 (v finite): written, never read. */
HSV_INLINE void lower_product(int n, int ld, const double *HSV_RESTRICT Lt, const double *HSV_RESTRICT v,
                              const double *HSV_RESTRICT y0, double *HSV_RESTRICT y) {
    const int n2 = 2 * n;
    int i, j = 0;
    for (i = 0; i < ld; i++) y[i] = y0 && i < n ? y0[i] : 0.0;
    for (; j + 4 <= n2; j += 4) {
        const double v0 = v[j], v1 = v[j + 1], v2 = v[j + 2], v3 = v[j + 3];
        const double *c0 = Lt + (size_t)j * ld, *c1 = c0 + ld, *c2 = c1 + ld, *c3 = c2 + ld;
        for (i = 0; i < ld; i++) y[i] += (c0[i] * v0 + c1[i] * v1) + (c2[i] * v2 + c3[i] * v3);
    }
    for (; j < n2; j++) {
        const double vj = v[j], *c = Lt + (size_t)j * ld;
        for (i = 0; i < ld; i++) y[i] += c[i] * vj;
    }
}

/* the terms of one substep of the Taylor action: om (n) = hs omega_i, Lt the bottom
 * rows of hs A_t (lower_product's layout), bu (2n) = hs D B u, xt (2n) advanced in place;
 * term, next, sum: 2n + 3 each. 0, or 1 if the series did not converge in
 * TAYLOR_MAX_TERMS terms */
HSV_INLINE int series_body(int n, const double *Lt, const double *om, const double *bu, double norm, double *xt,
                           double *term, double *next, double *sum) {
    const int n2 = 2 * n, ld = TAYLOR_LD(n);
    int i, k;
    for (i = 0; i < n; i++) term[i] = bu[i] + om[i] * xt[n + i];
    lower_product(n, ld, Lt, xt, bu + n, term + n);
    for (i = 0; i < n2; i++) sum[i] = term[i];
    for (k = 2; k <= TAYLOR_MAX_TERMS; k++) {
        const double rk = 1.0 / k;
        double *t;
        for (i = 0; i < n; i++) { next[i] = (om[i] * term[n + i]) * rk; sum[i] += next[i]; }
        lower_product(n, ld, Lt, term, NULL, next + n);
        for (i = n; i < n2; i++) { next[i] *= rk; sum[i] += next[i]; }
        t = term; term = next; next = t;
        if (k + 1 >= 2.0 * norm && norm1(term, n2) <= TAYLOR_TOL * norm1(sum, n2)) break;
    }
    if (k > TAYLOR_MAX_TERMS) return 1;
    for (i = 0; i < n2; i++) xt[i] += sum[i];
    return 0;
}

static int series_base(int n, const double *Lt, const double *om, const double *bu, double norm, double *xt,
                       double *term, double *next, double *sum) {
    return series_body(n, Lt, om, bu, norm, xt, term, next, sum);
}

#ifdef HSV_AVX
__attribute__((target("avx")))
static int series_avx(int n, const double *Lt, const double *om, const double *bu, double norm, double *xt,
                      double *term, double *next, double *sum) {
    return series_body(n, Lt, om, bu, norm, xt, term, next, sum);
}
#endif

static int taylor_series(int n, const double *Lt, const double *om, const double *bu, double norm, double *xt,
                         double *term, double *next, double *sum) {
#ifdef HSV_AVX
    if (__builtin_cpu_supports("avx")) return series_avx(n, Lt, om, bu, norm, xt, term, next, sum);
#endif
    return series_base(n, Lt, om, bu, norm, xt, term, next, sum);
}

static int taylor_step(Instance *I, double h, double *xn) {
    const Model *m = M_(I);
    const HsvConfig *c = config_of(I);
    const SysCache *s = ensure_system(I);
    Work *w = W_(I);
    const int n = m->n, n2 = 2 * n;
    double *d = w->v[0], *xt = w->v[1], *bu = w->v[2], *term = w->v[3], *next = w->v[4], *sum = w->v[5];
    double *om = w->v[6], *Lt = w->At;     /* hs omega_i; bottom rows of hs A_t, transposed (n2 x ld) */
    double *rd = w->rd, norm = 0.0, hs;
    int i, j, sub, nsub;
    for (i = 0; i < n; i++) {
        const double kii = c->K[(size_t)i * n + i];
        d[i] = sqrt(kii > 1e-300 ? kii : 1e-300);
        d[n + i] = 1.0;
        rd[i] = 1.0 / d[i];
    }
    /* A_t = D A D^-1: the top rows of A are [0 I] (dq/dt = q_dot), so row i < n
     * of A_t is omega_i in column n + i, and only the bottom rows are full: their
     * column j is A's divided by d_j (d_j = 1 for j >= n) */
    for (j = 0; j < n2; j++) sum[j] = 0.0;     /* the column sums of |A|'s bottom rows, row by row */
    for (i = n; i < n2; i++) {
        const double *a = s->A + (size_t)i * n2;
        for (j = 0; j < n2; j++) sum[j] += fabs(a[j]);
    }
    for (j = 0; j < n2; j++) {
        const double col = j < n ? sum[j] * rd[j] : d[j - n] + sum[j];
        if (col > norm) norm = col;
    }
    norm *= h;
    /* the number of substeps in double: compared before it becomes an int */
    if (!(norm <= TAYLOR_THETA * TAYLOR_MAX_SUBSTEPS)) return 1;
    nsub = norm <= TAYLOR_THETA ? 1 : (int)ceil(norm / TAYLOR_THETA);
    if (nsub < 1 || nsub > TAYLOR_MAX_SUBSTEPS) return 1;
    hs = h / nsub;
    norm /= nsub;
    for (i = 0; i < n; i++) om[i] = hs * d[i];
    for (j = 0; j < n2; j++) {      /* the bottom rows of hs A_t, transposed, ld rows */
        const double *a = s->A + (size_t)n * n2 + j, f = j < n ? hs * rd[j] : hs;
        double *lt = Lt + (size_t)j * TAYLOR_LD(n);
        for (i = 0; i < n; i++) lt[i] = a[(size_t)i * n2] * f;
        for (; i < TAYLOR_LD(n); i++) lt[i] = 0.0;
    }
    for (i = 0; i < n2; i++) {
        double acc = 0.0;
        for (j = 0; j < NU; j++) acc += s->B[(size_t)i * NU + j] * m->inp[j];
        bu[i] = hs * (d[i] * acc);
        xt[i] = d[i] * m->x[i];
    }
    for (sub = 0; sub < nsub; sub++)
        if (taylor_series(n, Lt, om, bu, norm, xt, term, next, sum)) return 1;
    for (i = 0; i < n2; i++) xn[i] = xt[i] / d[i];
    return 0;
}

/* xn = [Phi | Gamma] [x; u] */
static void apply_matrix(const Model *m, const double *E, double *xn) {
    const int n2 = 2 * m->n, nc = n2 + NU;
    double z[NCMAX];
    int i;
    memcpy(z, m->x, sizeof(double) * (size_t)n2);
    memcpy(z + n2, m->inp, sizeof(double) * NU);
    for (i = 0; i < n2; i++) xn[i] = dot(E + (size_t)i * nc, z, nc);
}

static fmi2Status step_error(Instance *I, double t, double h, const char *why) {
    char r1[40], r2[40], r3[40];
    fmu_log(I, fmi2Error, "logStatusError", MSG_REJECT, why, fmu_repr(t, r1), fmu_repr(h, r2),
            fmu_repr(I->time, r3));
    return fmi2Error;
}

/* "h = .. s at mach = .., q_inf = .. Pa, a_inf = .. m/s, delta_T = .. K": what
 * the host asked for, for the messages of a step that cannot be taken */
static const char *step_request(const Model *m, double h, char *buf, size_t len) {
    char r[5][40];
    snprintf(buf, len, "h = %s s at mach = %s, q_inf = %s Pa, a_inf = %s m/s, delta_T = %s K", fmu_repr(h, r[0]),
             fmu_repr(m->inp[IN_MACH], r[1]), fmu_repr(m->inp[IN_Q], r[2]), fmu_repr(m->inp[IN_A], r[3]),
             fmu_repr(m->inp[IN_T], r[4]));
    return buf;
}

/* 1 if A and B of the current inputs are finite (a huge q_inf or delta_T can
 * overflow them; kept with the cached system) */
static int system_finite(Instance *I) {
    const SysCache *s = ensure_condition(I);
    const double T = sys_T(M_(I));
    if (!s->finite_rest) return 0;
    /* every stiffness entry -((K + T KT1) + G_stiff) is then below DBL_BIG / 2 (a
     * bound: the held steps need not form A); else the entries decide */
    if (fabs(T) * s->kt1_max + s->k_gs_max < 0.5 * DBL_BIG) return 1;
    return ensure_system(I)->finite_stiff;
}

/* xn = the state after a step h from the instance's x and inputs (the held condition
 * or not, by the FMU state: the module comment): 0, or the linalg code of the step
 * matrix that cannot be formed (xn is then not written). Shared with runtime_api.c. */
static int advance(Instance *I, double h, double *xn) {
    const Model *m = M_(I);
    const double *E;
    int rc = 0;
    /* the aerodynamic mode: the field's KT changes every thermal_step, so a held condition
     * takes the exact step (no T grid, as in Python) only when one matrix serves at least
     * HEAT_EXACT_STEPS steps; else the Taylor action of the moving condition */
    if (m->has_held && m->held[0] == m->inp[IN_MACH] && m->held[1] == m->inp[IN_Q]
        && m->held[2] == m->inp[IN_A] && m->held[3] == key_alpha(m)
        && (!m->heat_on || m->rpar[RPAR_TSTEP] >= HEAT_EXACT_STEPS * h)) {
        /* prescribed heating: the matrices of step_key(h), then the first-order step over
         * the remaining d = h - step_key(h) (|d| <= 2^-STEP_KEY_BITS h: its error
         * (d |A|)^2 / 2 is far below the T grid's tolerance), as HeldInputStepper.step */
        const double hk = m->heat_on ? h : step_key(h);
        double dT = 0.0;
        if (!m->heat_on) rc = grid_spacing(I, hk, &dT);
        if (rc == 0) rc = step_matrix(I, hk, dT > 0.0 ? 1 : 2, dT, &E);
        if (rc == 0) {
            apply_matrix(m, E, xn);
            if (hk != h) {
                const int n2 = 2 * m->n;
                double dx[NX];
                int i;
                state_rate(ensure_system(I), m, xn, dx);
                for (i = 0; i < n2; i++) xn[i] += (h - hk) * dx[i];
            }
            return 0;
        }
        return rc;
    } else {
        if (taylor_step(I, h, xn) == 0) return 0;
        rc = step_matrix(I, h, 2, 0.0, &E);
    }
    if (rc == 0) apply_matrix(m, E, xn);
    return rc;
}

/* SlaveCore.step: one communication step [t, t + h] with the inputs held */
fmi2Status model_do_step(Instance *I, double t, double h) {
    Model *m = M_(I);
    char why[4096], r1[40], req[400];
    double *xn = W_(I)->v[7], s2 = 0.0;
    const double cond[3] = {m->inp[IN_MACH], m->inp[IN_Q], m->inp[IN_A]};
    const int n2 = 2 * m->n;
    int i, rc = 0, warned, due = 0, warned_before[NWARN];
    double elapsed = 0.0;
    if (!(h > 0.0 && h <= DBL_BIG)) {
        snprintf(why, sizeof why, MSG_BAD_H, fmu_repr(h, r1));
        return step_error(I, t, h, why);
    }
    if (!is_finite(t) || !is_finite(t + h)) {
        snprintf(why, sizeof why, "the communication point t = %s s and t + h must be finite", fmu_repr(t, r1));
        return step_error(I, t, h, why);
    }
    if (m->cfg < 0) {
        snprintf(why, sizeof why, MSG_NOT_INIT,
                 m->init_error[0] ? m->init_error : "fmi2ExitInitializationMode was not called");
        return step_error(I, t, h, why);
    }
    if (!inputs_valid(I)) {
        all_errors(I, why, sizeof why);
        return step_error(I, t, h, why);
    }
    /* the field of the last update and, if due, the next one at these inputs */
    if (m->heat_on && heat_advance(I, h, &due, &elapsed, why, sizeof why)) return step_error(I, t, h, why);
    if (!system_finite(I)) {
        snprintf(why, sizeof why, "%s: the system matrices A, B overflow (are not finite)",
                 step_request(m, h, req, sizeof req));
        return step_error(I, t, h, why);
    }
    /* the episodes before warnings() updates them: a rejected step keeps the state
     * (SlaveCore restores its monitor likewise) */
    memcpy(warned_before, m->warned, sizeof warned_before);
    warned = warnings(I);
    rc = advance(I, h, xn);
    if (rc != 0) {
        memcpy(m->warned, warned_before, sizeof m->warned);
        step_request(m, h, req, sizeof req);
        if (rc == ZOH_TOO_LARGE)
            snprintf(why, sizeof why, "%s: |A h| is too large for the step matrix exp([[A, B], [0, 0]] h) "
                     "(more than %d squarings)", req, ZOH_MAX_SQUARINGS);
        else if (rc == LINALG_NOT_FINITE)
            snprintf(why, sizeof why, "%s: [A, B] h overflows (is not finite), so the step matrix "
                     "exp([[A, B], [0, 0]] h) cannot be formed", req);
        else if (rc == -2)
            snprintf(why, sizeof why, "%s: the Pade denominator of the step matrix exp([[A, B], [0, 0]] h) "
                     "is singular", req);
        else
            snprintf(why, sizeof why, "%s: the step matrix exp([[A, B], [0, 0]] h) overflows (is not "
                     "finite)", req);
        return step_error(I, t, h, why);
    }
    for (i = 0; i < n2; i++) s2 += xn[i] * xn[i];
    if (!(s2 < HUGE_VAL)) {
        memcpy(m->warned, warned_before, sizeof m->warned);
        return step_error(I, t, h, MSG_OVERFLOW);
    }
    memcpy(m->x, xn, sizeof(double) * (size_t)n2);
    m->held[0] = cond[0]; m->held[1] = cond[1]; m->held[2] = cond[2];
    m->held[3] = key_alpha(m);  /* local piston theory: alpha enters A (the edge flow) */
    m->has_held = 1;
    I->time = t + h;
    m->y_ok = 0;
    if (m->heat_on) {
        const HsvThermal *th = config_of(I)->thermal;
        m->elapsed = elapsed;
        if (due) {
            memcpy(m->field, W_(I)->field, sizeof(double) * (size_t)th->n_cells);
            hsv_heat_coefficients(th, m->field, m->kc);
        }
        warned = heat_warnings(I) || warned;
    }
    return warned ? fmi2Warning : fmi2OK;
}

/* ------------------------------------------------------ Model Exchange */

fmi2Status model_get_states(Instance *I, double *x, size_t nx) {
    memcpy(x, M_(I)->x, sizeof(double) * nx);
    return fmi2OK;
}

fmi2Status model_set_states(Instance *I, const double *x, size_t nx) {
    size_t i;
    char r[40];
    for (i = 0; i < nx; i++)
        if (!is_finite(x[i])) {
            fmu_log(I, fmi2Error, "logStatusError", "fmi2SetContinuousStates: x[%u] = %s is not finite; the "
                    "states are kept", (unsigned)(i + 1), fmu_repr(x[i], r));
            return fmi2Error;
        }
    memcpy(M_(I)->x, x, sizeof(double) * nx);
    M_(I)->y_ok = 0;
    return fmi2OK;
}

/* fmi2Error if not initialized or an input is invalid; fmi2Warning if a
 * warning was logged */
static fmi2Status me_ready(Instance *I, const char *fn) {
    Model *m = M_(I);
    char why[4096];
    if (m->cfg < 0) {
        fmu_log(I, fmi2Error, "logStatusError", "%s: " MSG_NOT_INIT, fn,
                m->init_error[0] ? m->init_error : "fmi2ExitInitializationMode was not called");
        return fmi2Error;
    }
    if (!inputs_valid(I)) {
        all_errors(I, why, sizeof why);
        fmu_log(I, fmi2Error, "logStatusError", "%s: %s", fn, why);
        return fmi2Error;
    }
    return warnings(I) ? fmi2Warning : fmi2OK;
}

fmi2Status model_derivatives(Instance *I, double *dx, size_t nx) {
    Model *m = M_(I);
    fmi2Status s;
    memset(dx, 0, sizeof(double) * nx);
    if ((s = me_ready(I, "fmi2GetDerivatives")) > fmi2Warning) return s;
    state_rate(ensure_system(I), m, m->x, dx);
    return s;
}

fmi2Status model_nominals(Instance *I, double *x, size_t nx) {
    size_t i;
    (void)I;
    for (i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}

/* Directional derivatives of der(x) = A x + B u and of the Real outputs
 * y = C x + D u (q_modal[k] = x[k]) with respect to the states and the
 * inputs: exact A, B, C, D columns for the states and the rigid inputs, and
 * the analytic partials dA/dp x + dB/dp u, dC/dp x + dD/dp u for p = mach,
 * q_inf, a_inf, delta_T (the piston-theory coefficients differentiated).
 * The wall temperatures are T_0 + delta_T tau_*: their derivative is the
 * profile number times the delta_T seed (T_wall_max: tau_max for delta_T >= 0,
 * tau_min below, the side its value uses; delta_T_equivalent: 1).
 * stability_margin and buckled are not differentiable unknowns here. */
fmi2Status model_directional(Instance *I, const fmi2ValueReference unknown[], size_t nu,
                             const fmi2ValueReference known[], size_t nk, const double dv_known[],
                             double dv_unknown[]) {
    Model *m = M_(I);
    const HsvConfig *c;
    const int n = m->n, n2 = 2 * n;
    Work *w = W_(I);
    double *dA = w->A, *dB = w->B, *dC = w->C, *dD = w->D;
    double *ddx = w->v[0], *dy = w->v[1], *vx = w->v[2], *vu = w->v[3];
    const SysCache *sys;
    double vp[4] = {0, 0, 0, 0};
    size_t a;
    int i, j, p;
    fmi2Status s;
    if ((s = me_ready(I, "fmi2GetDirectionalDerivative")) > fmi2Warning) return s;
    sys = ensure_system(I);
    c = config_of(I);
    memset(vx, 0, sizeof(double) * NX);
    memset(vu, 0, sizeof(double) * NU);
    for (a = 0; a < nk; a++) {
        const fmi2ValueReference k = known[a];
        if (k < NU) vu[k] += dv_known[a];
        else if (k == IN_MACH) vp[0] += dv_known[a];
        else if (k == IN_Q) vp[1] += dv_known[a];
        else if (k == IN_A) vp[2] += dv_known[a];
        else if (k == IN_T) vp[3] += dv_known[a];
        else if (k >= VR_X1 && k < VR_X1 + NX) vx[k - VR_X1] += dv_known[a];
        else {
            fmu_log(I, fmi2Error, "logStatusError",
                    "fmi2GetDirectionalDerivative: value reference %u is not a known (a state x[k] or an input)",
                    (unsigned)k);
            return fmi2Error;
        }
    }
    if (m->heat_on) vp[3] = 0.0;        /* the computed field: delta_T has no effect */
    if (m->order == ORDER_LOCAL && (vp[0] != 0.0 || vp[1] != 0.0 || vp[2] != 0.0 || vu[0] != 0.0)) {
        fmu_log(I, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: with aero_theory = 'local' the "
                "derivatives with respect to mach, q_inf, a_inf and alpha (the edge flow) are not provided");
        return fmi2Error;
    }
    for (i = 0; i < n2; i++) {
        double acc = 0.0;
        for (j = 0; j < n2; j++) acc += sys->A[(size_t)i * n2 + j] * vx[j];
        for (j = 0; j < NU; j++) acc += sys->B[(size_t)i * NU + j] * vu[j];
        ddx[i] = acc;
    }
    for (i = 0; i < n + 3; i++) {
        double acc = 0.0;
        for (j = 0; j < n2; j++) acc += sys->C[(size_t)i * n2 + j] * vx[j];
        for (j = 0; j < NU; j++) acc += sys->D[(size_t)i * NU + j] * vu[j];
        dy[i] = acc;
    }
    for (p = 0; p < 4; p++) {
        if (vp[p] == 0.0) continue;
        assemble(c, m->order, m->inp[IN_MACH], m->inp[IN_Q], m->inp[IN_A], m->inp[IN_T], p + 1, dA, dB, dC, dD, NULL,
                 NULL);
        for (i = 0; i < n2; i++) {
            double acc = 0.0;
            for (j = 0; j < n2; j++) acc += dA[(size_t)i * n2 + j] * m->x[j];
            for (j = 0; j < NU; j++) acc += dB[(size_t)i * NU + j] * m->inp[j];
            ddx[i] += vp[p] * acc;
        }
        if (p == 3) continue;           /* C and D do not depend on delta_T */
        for (i = 0; i < n + 3; i++) {
            double acc = 0.0;
            for (j = 0; j < n2; j++) acc += dC[(size_t)i * n2 + j] * m->x[j];
            for (j = 0; j < NU; j++) acc += dD[(size_t)i * NU + j] * m->inp[j];
            dy[i] += vp[p] * acc;
        }
    }
    for (a = 0; a < nu; a++) {
        const fmi2ValueReference u = unknown[a];
        const int k = n < N_EXPOSED ? n : N_EXPOSED;
        if (u >= VR_DX1 && u < VR_DX1 + NX) dv_unknown[a] = (int)(u - VR_DX1) < n2 ? ddx[u - VR_DX1] : 0.0;
        else if (u == VR_TIP) dv_unknown[a] = dy[0];
        else if (u >= VR_Q1 && u < VR_Q1 + N_EXPOSED) dv_unknown[a] = (int)(u - VR_Q1) < k ? dy[1 + (u - VR_Q1)] : 0.0;
        else if (u == VR_LIFT) dv_unknown[a] = dy[n + 1];
        else if (u == VR_MOMENT) dv_unknown[a] = dy[n + 2];
        else if (u >= VR_QM1 && u < VR_QM1 + N_EXPOSED) dv_unknown[a] = (int)(u - VR_QM1) < k ? vx[u - VR_QM1] : 0.0;
        else if (u >= VR_TWALL && u < VR_TWALL + NTWALL) {
            const double T = m->inp[IN_T];
            const double f[NTWALL] = {T >= 0.0 ? c->tau_max : c->tau_min, c->tau_mean, c->tau_leading_edge, 1.0};
            dv_unknown[a] = f[u - VR_TWALL] * vp[3];
        } else {
            fmu_log(I, fmi2Error, "logStatusError",
                    "fmi2GetDirectionalDerivative: value reference %u is not a differentiable unknown "
                    "(der(x[k]), tip_displacement, Q[k], lift, pivot_moment, q_modal[k], T_wall_max, "
                    "T_wall_mean, T_leading_edge, delta_T_equivalent; stability_margin is not provided)",
                    (unsigned)u);
            return fmi2Error;
        }
    }
    return s;
}
