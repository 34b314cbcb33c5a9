/* aeroheat.c -- the aerodynamic heating of hsvcs.model.heating and the coupling
 * numbers of hsvcs.model.coupling in C (see aeroheat.h). The formulas and the
 * order of their operations are those of the Python model (the flux terms of
 * _FluxTerms summed per cell in (face, regime) order, LAPACK dpttrf/dptts2
 * for the tridiagonal stages; the powers of T* by span_powers), so the results
 * equal the Python ones to the rounding of the math library. Loops are bounded
 * by n_cells (<= HEAT_NCELLS_MAX) and the step count by HEAT_MAX_STEPS. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "aeroheat.h"

/* The flux loops and the ROS2 step (hsv_heat_flux, hsv_heat_step, hsv_heat_advance) are
 * compiled twice on x86_64 with GCC or clang: for the baseline ISA and for AVX2 (no FMA: the same operations in the same order on more lanes,
 * so both give the same bits), chosen at run time by the CPU; -DHSVN_NO_AVX keeps the
 * baseline only (as hsvcs_model.c's Taylor series). */
#if defined(__GNUC__) && defined(__x86_64__) && !defined(HSVN_NO_AVX)
#define HEAT_AVX 1
#define HEAT_INLINE static inline __attribute__((always_inline))
#else
#define HEAT_INLINE static
#endif

static int is_front(int face) { return face == HSV_UPPER_FRONT || face == HSV_LOWER_FRONT; }

/* transition_length: running length [m] where rho_e u_e x / mu_e reaches Re_tr */
static double transition_length(const HsvGas *e, double re) {
    const double t = e->temperature, mu = 1.458e-6 * pow(t, 1.5) / (t + 110.4);
    const double mass_flux = hsv_gas_density(e) * hsv_gas_velocity(e);
    return mass_flux <= 0.0 ? HUGE_VAL : re * mu / mass_flux;
}

int hsv_heat_condition(const HsvThermal *th, double mach, double q_inf, double a_inf, double alpha,
                       HsvHeatCond *cond, double *nu_bad) {
    const int n = th->n_cells, half = n / 2 + 1;
    const double hc = 0.5 * th->chord;
    int f, r, j, rc;
    if (n < 2 || n > HEAT_NCELLS_MAX) return HEAT_NOT_FINITE;
    rc = hsv_face_states(mach, q_inf, a_inf, alpha, th->thickness_ratio, cond->faces, nu_bad);
    if (rc != EDGE_OK) return rc;
    cond->t_inf = a_inf * a_inf / (EDGE_GAMMA * EDGE_R);
    for (f = 0; f < HSV_NFACES; f++) {
        const HsvGas *e = &cond->faces[f];
        const double lo = is_front(f) ? 0.0 : hc, hi = is_front(f) ? hc : th->chord;
        const double tl = transition_length(e, th->transition_reynolds);
        const double xt = (tl > lo ? tl : lo) < hi ? (tl > lo ? tl : lo) : hi;
        const double te = e->temperature, m2 = e->mach * e->mach;
        const double mass_flux = e->pressure * hsv_gas_velocity(e) / EDGE_R;
        const int start = is_front(f) ? 0 : n - half;
        for (r = 0; r < 2; r++) {
            const int s = 2 * f + r;
            const double nn = HEAT_SPAN_N(r), p1 = 2.5 * nn - 1.0, k = HEAT_SPAN_K(r) * pow(mass_flux, 1.0 - nn);
            const double a = r == 0 ? pow(lo, th->m[0]) : pow(xt, th->m[1]);
            const double b = r == 0 ? pow(xt, th->m[0]) : pow(hi, th->m[1]);
            const double *pw = th->powers + (size_t)r * (n + 1) + start;
            cond->offset[s] = te * (1.0 + 0.032 * m2 - 0.58);
            cond->p1[s] = p1;
            cond->p2[s] = -nn;
            cond->recovery[s] = te * (1.0 + HEAT_SPAN_R(r) * m2);
            cond->s1[s] = 0.58 * p1;
            cond->s2[s] = -0.58 * nn;
            cond->lo[s] = n;
            cond->hi[s] = 0;
            for (j = 0; j < half; j++) {    /* the face's cells (the flux reads no others) */
                /* the cell's edges' powers clipped to [a, b] */
                const double u0 = pw[j] > a ? pw[j] : a, u1 = pw[j + 1] > a ? pw[j + 1] : a;
                const double c0 = u0 < b ? u0 : b, c1 = u1 < b ? u1 : b;
                const double w = (c1 - c0) * th->weight_factor[r];
                cond->scale[s][start + j] = w == 0.0 ? 0.0 : k * w;
                if (w == 0.0) continue;
                if (start + j < cond->lo[s]) cond->lo[s] = start + j;
                cond->hi[s] = start + j + 1;
            }
        }
    }
    return HEAT_OK;
}

/* x^(-1/5) for x = T* + 110.4 (> 110 K, finite: a non-finite or negative T* makes the
 * flux not finite through sqrt(T*) whatever this returns): x = m 2^e, m in [1, 2),
 * e = 5 q + r with q = round(e / 5), r in {-2, ..., 2}, so x^(-1/5) = 2^-q 2^(-r/5)
 * m^(-1/5); 2^(-r/5) by its interpolating quartic in r, m^(-1/5) by a degree-5 Chebyshev
 * fit (6.4e-6), then two Newton steps on x y^5 = 1 (relative error 3 eps^2 each: below
 * 1 ulp). No branch, no table, no call: the flux loops vectorize. */
HEAT_INLINE double inv_fifth_root(double x) {
    const double big = 4503599627370496.0;          /* 2^52 */
    uint64_t b, u;
    double m, e, q, r, y, s, t, y5;
    memcpy(&b, &x, sizeof b);
    u = (b & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;
    memcpy(&m, &u, sizeof m);
    u = ((b >> 52) & 0x7ffULL) | 0x4330000000000000ULL;    /* 2^52 + the biased exponent */
    memcpy(&e, &u, sizeof e);
    e = (e - big) - 1023.0;
    q = (e * 0.2 + 1.5 * big) - 1.5 * big;           /* round(e / 5): e / 5 is never near a half */
    r = e - 5.0 * q;
    t = (1023.0 - q) + big;                          /* 2^52 + the biased exponent of 2^-q */
    memcpy(&u, &t, sizeof u);
    u <<= 52;
    memcpy(&s, &u, sizeof s);
    t = 2.0 * m - 3.0;
    y = ((((-0.0002591229536356035 * t + 0.0008992439832120939) * t - 0.0029889877596115146) * t
          + 0.012261049744096296) * t - 0.061475719536364576) * t + 0.9221095455932297;
    y *= (((1.5438368977239144e-05 * r - 0.00044617034298939504) * r + 0.009609020777602555) * r
          - 0.13862772550746655) * r + 0.9999999999999998;
    y *= s;
    y5 = y * y;
    y5 = y5 * y5 * y;
    y = y + y * ((1.0 - x * y5) * 0.2);
    y5 = y * y;
    y5 = y5 * y5 * y;
    return y + y * ((1.0 - x * y5) * 0.2);
}

/* 1 / sqrt(x) for a positive normal x: the bit-level first guess (3.4e-2), then four
 * Newton steps y (3 - x y^2) / 2 (relative error 1.5 eps^2 each: 1.4e-21, below 1 ulp); NaN
 * for x <= 0 and for a subnormal x (as 1 / sqrt(x) for x < 0; T* = 0 cannot occur: T* > 0.42 T_e for T_w > 0).
 * No call (sqrt sets errno) and no floating-point branch: the flux loops vectorize. */
HEAT_INLINE double inv_sqrt(double x) {
    uint64_t b, u, bad;
    double y;
    memcpy(&b, &x, sizeof b);
    u = 0x5fe6eb50c7b537a9ULL - (b >> 1);
    memcpy(&y, &u, sizeof y);
    y = y * (1.5 - (0.5 * x) * (y * y));
    y = y * (1.5 - (0.5 * x) * (y * y));
    y = y * (1.5 - (0.5 * x) * (y * y));
    y = y * (1.5 - (0.5 * x) * (y * y));
    bad = 0 - ((b >> 63) | (uint64_t)((b >> 52) == 0)); /* all ones: x <= 0, subnormal */
    memcpy(&u, &y, sizeof u);
    u |= bad & 0x7ff8000000000000ULL;               /* a quiet NaN */
    memcpy(&y, &u, sizeof y);
    return y;
}

/* a, or +0 if w is zero (w = +-0: a cell outside the span's part of the face), by
 * integer operations (no floating-point branch: vectorizable) */
HEAT_INLINE double where_weight(double w, double a) {
    uint64_t bw, ba;
    memcpy(&bw, &w, sizeof bw);
    memcpy(&ba, &a, sizeof ba);
    ba &= 0 - (uint64_t)((bw & 0x7fffffffffffffffULL) != 0);
    memcpy(&a, &ba, sizeof a);
    return a;
}

/* T*^p1 (T* + 110.4)^p2 [K^(p1 + p2)] of a span that is not turbulent (span_flux): by
 * square roots for the laminar exponents (1/4, -1/2), the general form
 * exp(p1 log T* + p2 log(T* + 110.4)) of _FluxTerms._powers otherwise (equal to it to
 * rounding) */
static double span_powers(double ts, double p1, double p2) {
    const double e = ts + 110.4;
    if (p1 == 0.25 && p2 == -0.5) return sqrt(sqrt(ts)) / sqrt(e);
    if (p1 == -0.5) return pow(e, p2) / sqrt(ts);
    return exp(log(ts) * p1 + log(e) * p2);
}

/* the terms of one span s of hsv_heat_flux; the turbulent exponents (-1/2, -1/5) by
 * inv_sqrt and inv_fifth_root in branch-free loops (the bulk of the cells: the thermal
 * step's cost), equal to T*^-1/2 (T* + 110.4)^-1/5 to rounding */
HEAT_INLINE void span_flux(const HsvHeatCond *cond, int s, const double *field, double *q, double *dq) {
    const double off = cond->offset[s], rec = cond->recovery[s], s1 = cond->s1[s], s2 = cond->s2[s];
    const double p1 = cond->p1[s], p2 = cond->p2[s], *sc = cond->scale[s];
    const int lo = cond->lo[s], hi = cond->hi[s];
    int i;
    if (p1 == -0.5 && p2 == -0.2) {     /* turbulent: branch-free loops (a cell of w = 0 adds 0) */
        if (dq) {
            for (i = lo; i < hi; i++) {
                const double w = sc[i], tw = field[i], ts = tw * 0.58 + off, e = ts + 110.4;
                const double b = inv_fifth_root(e) * inv_sqrt(ts) * w, a = (rec - tw) * b;
                const double da = ((s1 * e + s2 * ts) / (ts * e)) * a - b;
                q[i] += where_weight(w, a);
                dq[i] += where_weight(w, da);
            }
        } else {
            for (i = lo; i < hi; i++) {
                const double w = sc[i], tw = field[i], ts = tw * 0.58 + off, e = ts + 110.4;
                const double b = inv_fifth_root(e) * inv_sqrt(ts) * w, a = (rec - tw) * b;
                q[i] += where_weight(w, a);
            }
        }
        return;
    }
    for (i = lo; i < hi; i++) {
        const double w = sc[i];
        double tw, ts, e, b, a;
        if (w == 0.0) continue;
        tw = field[i];
        ts = tw * 0.58 + off;
        e = ts + 110.4;
        b = span_powers(ts, p1, p2) * w;
        a = (rec - tw) * b;
        q[i] += a;
        if (dq) dq[i] += ((s1 * e + s2 * ts) / (ts * e)) * a - b;   /* s1 / T* + s2 / (T* + 110.4) */
    }
}

HEAT_INLINE void flux_body(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double *q,
                           double *dq) {
    const int n = th->n_cells;
    int s, i;
    for (i = 0; i < n; i++) q[i] = 0.0;
    if (dq) for (i = 0; i < n; i++) dq[i] = 0.0;
    /* per cell the terms in (face, regime) order, as np.bincount adds them */
    for (s = 0; s < 2 * HSV_NFACES; s++) span_flux(cond, s, field, q, dq);
}

static void flux_base(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double *q, double *dq) {
    flux_body(th, cond, field, q, dq);
}

#ifdef HEAT_AVX
__attribute__((target("avx2")))
static void flux_avx(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double *q, double *dq) {
    flux_body(th, cond, field, q, dq);
}
#endif

void hsv_heat_flux(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double *q, double *dq) {
#ifdef HEAT_AVX
    if (__builtin_cpu_supports("avx2")) { flux_avx(th, cond, field, q, dq); return; }
#endif
    flux_base(th, cond, field, q, dq);
}

/* rho c h_p dT/dt [W/m^2] from the field and its convective flux (PlateThermal._heating); t2 = T^2:
 * radiation and convection per cell, then the conduction (dr - dl) k h_p / dx^2 added last
 * (dl = 0 at the first cell, dr = 0 at the last), in loops without branches */
HEAT_INLINE void heating(const HsvThermal *th, const double *field, const double *conv, double t_inf4,
                         double *out, double *t2) {
    const int n = th->n_cells;
    const double rad = -th->radiation, kh = th->kh_dx2;
    int i;
    for (i = 0; i < n; i++) {
        const double f2 = field[i] * field[i];
        double o = f2 * f2;
        o -= t_inf4;
        o *= rad;
        o += conv[i];
        out[i] = o;
        if (t2) t2[i] = f2;
    }
    out[0] += ((field[1] - field[0]) - 0.0) * kh;
    for (i = 1; i < n - 1; i++) out[i] += ((field[i + 1] - field[i]) - (field[i] - field[i - 1])) * kh;
    out[n - 1] += (0.0 - (field[n - 1] - field[n - 2])) * kh;
}

/* LAPACK dpttrf: L D L^T of the symmetric tridiagonal (d, e); 1 if not positive definite */
static int pttrf(int n, double *d, double *e) {
    int i;
    for (i = 0; i < n - 1; i++) {
        double ei;
        if (!(d[i] > 0.0)) return 1;
        ei = e[i];
        e[i] = ei / d[i];
        d[i + 1] = d[i + 1] - e[i] * ei;
    }
    return !(d[n - 1] > 0.0);
}

/* LAPACK dptts2: solve with the factor of pttrf, b overwritten */
static void ptts2(int n, const double *d, const double *e, double *b) {
    int i;
    for (i = 1; i < n; i++) b[i] = b[i] - b[i - 1] * e[i - 1];
    b[n - 1] = b[n - 1] / d[n - 1];
    for (i = n - 2; i >= 0; i--) b[i] = b[i] / d[i] - b[i + 1] * e[i];
}

/* a general tridiagonal solve with partial pivoting (LAPACK dgtsv's elimination):
 * sub-, main and super-diagonal dl, dd, du (overwritten), b the right-hand side */
static int gtsv(int n, double *dl, double *dd, double *du, double *b, double *du2) {
    int i;
    for (i = 0; i < n; i++) du2[i] = 0.0;
    for (i = 0; i < n - 1; i++) {
        if (fabs(dd[i]) >= fabs(dl[i])) {
            double f;
            if (dd[i] == 0.0) return 1;
            f = dl[i] / dd[i];
            dd[i + 1] -= f * du[i];
            b[i + 1] -= f * b[i];
            dl[i] = 0.0;
        } else {        /* interchange rows i and i + 1 */
            const double f = dd[i] / dl[i], t = dd[i + 1], bt = b[i];
            dd[i] = dl[i];
            dd[i + 1] = du[i] - f * t;
            if (i < n - 2) { dl[i] = du[i + 1]; du[i + 1] = -f * dl[i]; }
            du[i] = t;
            b[i] = b[i + 1];
            b[i + 1] = bt - f * b[i + 1];
        }
    }
    if (dd[n - 1] == 0.0) return 1;
    b[n - 1] /= dd[n - 1];
    if (n > 1) b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / dd[n - 2];
    for (i = n - 3; i >= 0; i--) b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / dd[i];
    return 0;
}

/* PlateThermal._step_banded: the stages by general tridiagonal solves (the matrix
 * is not positive definite) */
static int step_banded(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double h, double *out,
                       HsvHeatWork *w) {
    const int n = th->n_cells;
    const double gh = HEAT_ROS2_GAMMA * h, hc = th->heat_capacity, t_inf4 = pow(cond->t_inf, 4);
    const double off = -gh * th->kh_dx2 / hc;
    double *q = w->v[0], *dq = w->v[1], *k1 = w->v[2], *k2 = w->v[3], *dl = w->v[4], *dd = w->v[5];
    double *du = w->v[6], *du2 = w->v[7], *x = w->v[8];
    int i, pass;
    hsv_heat_flux(th, cond, field, q, dq);
    heating(th, field, q, t_inf4, k1, NULL);
    for (i = 0; i < n; i++) k1[i] /= hc;
    for (pass = 0; pass < 2; pass++) {
        double *rhs = pass == 0 ? k1 : k2;
        for (i = 0; i < n; i++) {
            const double cd = (i == 0 || i == n - 1) ? th->kh_dx2 : 2.0 * th->kh_dx2;
            dd[i] = 1.0 + gh * (cd - dq[i] + 4.0 * th->radiation * pow(field[i], 3)) / hc;
            dl[i] = du[i] = off;
        }
        if (pass == 1) {
            for (i = 0; i < n; i++) x[i] = field[i] + h * k1[i];
            hsv_heat_flux(th, cond, x, q, NULL);
            heating(th, x, q, t_inf4, k2, NULL);
            for (i = 0; i < n; i++) k2[i] = k2[i] / hc - 2.0 * k1[i];
        }
        if (gtsv(n, dl, dd, du, rhs, du2)) return HEAT_SINGULAR;
    }
    for (i = 0; i < n; i++) {
        out[i] = field[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
        if (!(fabs(out[i]) <= 1.7976931348623157e308)) return HEAT_NOT_FINITE;
    }
    return HEAT_OK;
}

HEAT_INLINE int step_body(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double h,
                          double *out, HsvHeatWork *w) {
    const int n = th->n_cells;
    const double gh = HEAT_ROS2_GAMMA * h, t_inf4 = pow(cond->t_inf, 4), r4 = 4.0 * th->radiation;
    const double offv = 1.0 * (-gh * th->kh_dx2), c2 = 2.0 * th->heat_capacity, a1 = 1.5 * h, a2 = 0.5 * h;
    double *q = w->v[0], *dq = w->v[1], *k1 = w->v[2], *t2 = w->v[3], *d = w->v[4], *e = w->v[5];
    double *k2 = w->v[6], *x = w->v[7];
    int i;
    if (n < 2 || n > HEAT_NCELLS_MAX) return HEAT_NOT_FINITE;
    flux_body(th, cond, field, q, dq);
    heating(th, field, q, t_inf4, k1, t2);
    for (i = 0; i < n; i++) {
        const double cd = (i == 0 || i == n - 1) ? th->kh_dx2 : 2.0 * th->kh_dx2;
        double v = t2[i] * field[i];
        v *= r4;
        v -= dq[i];
        v += cd;
        v *= gh;
        v += th->heat_capacity;
        d[i] = v;
        if (i < n - 1) e[i] = offv;
    }
    if (pttrf(n, d, e)) return step_banded(th, cond, field, h, out, w);
    ptts2(n, d, e, k1);
    for (i = 0; i < n; i++) { k2[i] = k1[i] * h; k2[i] += field[i]; }
    flux_body(th, cond, k2, q, NULL);
    heating(th, k2, q, t_inf4, x, NULL);
    for (i = 0; i < n; i++) k2[i] = x[i] - c2 * k1[i];
    ptts2(n, d, e, k2);
    for (i = 0; i < n; i++) {
        double v = k2[i] * a2;
        v += k1[i] * a1;
        v += field[i];
        if (!(fabs(v) <= 1.7976931348623157e308)) return HEAT_NOT_FINITE;
        out[i] = v;
    }
    return HEAT_OK;
}

HEAT_INLINE int advance_body(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double dt,
                             double *out, HsvHeatWork *w) {
    const double ns = ceil(dt / HEAT_MAX_SUBSTEP - 1e-12);
    double *tmp = w->v[9];
    int k, steps, rc;
    if (!(dt > 0.0)) { memmove(out, field, sizeof(double) * (size_t)th->n_cells); return HEAT_OK; }
    if (!(ns <= HEAT_MAX_STEPS)) return HEAT_TOO_MANY_STEPS;
    steps = ns < 1.0 ? 1 : (int)ns;
    memmove(out, field, sizeof(double) * (size_t)th->n_cells);
    for (k = 0; k < steps; k++) {
        if ((rc = step_body(th, cond, out, dt / steps, tmp, w)) != HEAT_OK) return rc;
        memcpy(out, tmp, sizeof(double) * (size_t)th->n_cells);
    }
    return HEAT_OK;
}

static int step_base(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double h, double *out,
                     HsvHeatWork *w) {
    return step_body(th, cond, field, h, out, w);
}

static int advance_base(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double dt, double *out,
                        HsvHeatWork *w) {
    return advance_body(th, cond, field, dt, out, w);
}

#ifdef HEAT_AVX
__attribute__((target("avx2")))
static int step_avx(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double h, double *out,
                    HsvHeatWork *w) {
    return step_body(th, cond, field, h, out, w);
}

__attribute__((target("avx2")))
static int advance_avx(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double dt, double *out,
                       HsvHeatWork *w) {
    return advance_body(th, cond, field, dt, out, w);
}
#endif

int hsv_heat_step(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double h, double *out,
                  HsvHeatWork *w) {
#ifdef HEAT_AVX
    if (__builtin_cpu_supports("avx2")) return step_avx(th, cond, field, h, out, w);
#endif
    return step_base(th, cond, field, h, out, w);
}

int hsv_heat_advance(const HsvThermal *th, const HsvHeatCond *cond, const double *field, double dt, double *out,
                     HsvHeatWork *w) {
#ifdef HEAT_AVX
    if (__builtin_cpu_supports("avx2")) return advance_avx(th, cond, field, dt, out, w);
#endif
    return advance_base(th, cond, field, dt, out, w);
}

void hsv_heat_coefficients(const HsvThermal *th, const double *field, double *c) {
    const int n = th->n_cells;
    double d[HEAT_NCELLS_MAX];
    int j = 0, i;
    if (n < 1 || n > HEAT_NCELLS_MAX) return;
    for (i = 0; i < n; i++) d[i] = field[i] - th->t0;
    /* each c_j summed over the cells in order; four of them at a time (independent chains) */
    for (; j + 4 <= th->nkt; j += 4) {
        const double *p0 = th->projection + (size_t)j * n, *p1 = p0 + n, *p2 = p1 + n, *p3 = p2 + n;
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (i = 0; i < n; i++) {
            s0 += p0[i] * d[i];
            s1 += p1[i] * d[i];
            s2 += p2[i] * d[i];
            s3 += p3[i] * d[i];
        }
        c[j] = s0; c[j + 1] = s1; c[j + 2] = s2; c[j + 3] = s3;
    }
    for (; j < th->nkt; j++) {
        const double *p = th->projection + (size_t)j * n;
        double s = 0.0;
        for (i = 0; i < n; i++) s += p[i] * d[i];
        c[j] = s;
    }
}

/* numpy's pairwise summation (the sum behind ndarray.mean) */
static double pairwise(const double *a, int n) {
    if (n < 8) {
        double s = 0.0;
        int i;
        for (i = 0; i < n; i++) s += a[i];
        return s;
    }
    if (n <= 128) {
        double r[8], s;
        int i, k;
        for (k = 0; k < 8; k++) r[k] = a[k];
        for (i = 8; i < n - n % 8; i += 8)
            for (k = 0; k < 8; k++) r[k] += a[i + k];
        s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) s += a[i];
        return s;
    } else {
        int n2 = n / 2;
        n2 -= n2 % 8;
        return pairwise(a, n2) + pairwise(a + n2, n - n2);
    }
}

void hsv_heat_outputs(const HsvThermal *th, const double *field, double out[4]) {
    const int n = th->n_cells;
    double mx = field[0], s = 0.0;
    int i;
    for (i = 1; i < n; i++) if (field[i] > mx) mx = field[i];
    for (i = 0; i < n; i++) s += th->profile_weights[i] * (field[i] - th->t0);
    out[0] = mx;
    out[1] = pairwise(field, n) / n;
    out[2] = field[0];                      /* at_eta(0): the first cell (adiabatic edge) */
    out[3] = s / th->profile_norm;
}

void hsv_heat_stiffness(const HsvThermal *th, int n, const double *c, double *kt) {
    const size_t nn = (size_t)n * n;
    size_t i;
    int j;
    for (i = 0; i < nn; i++) kt[i] = 0.0;
    for (j = 0; j < th->nkt; j++)
        for (i = 0; i < nn; i++) kt[i] += c[j] * th->modal_kt[(size_t)j * nn + i];
}

int hsv_heat_buckled(int n, const double *K, const double *KT, double *L) {
    int i, j, k;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            L[i * n + j] = 0.5 * ((K[i * n + j] + KT[i * n + j]) + (K[j * n + i] + KT[j * n + i]));
    for (j = 0; j < n; j++) {           /* Cholesky, column by column (lower) */
        double d = L[j * n + j];
        for (k = 0; k < j; k++) d -= L[j * n + k] * L[j * n + k];
        if (!(d > 0.0)) return 1;
        d = sqrt(d);
        L[j * n + j] = d;
        for (i = j + 1; i < n; i++) {
            double v = L[i * n + j];
            for (k = 0; k < j; k++) v -= L[i * n + k] * L[j * n + k];
            L[i * n + j] = v / d;
        }
    }
    return 0;
}
