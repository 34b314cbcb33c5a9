/* edgeflow.c -- the edge flow of hsvcs.model.edgeflow in C (see edgeflow.h):
 * the same formulas in the same order of operations, so the results equal
 * the Python ones to rounding of the math library. Every iteration is
 * bounded: Newton's method (EDGE_NEWTON_MAX steps, bracketed), then
 * bisection (EDGE_BISECT_MAX halvings), then EDGE_NO_CONVERGENCE. */
#include <math.h>
#include "edgeflow.h"
#include "edgeflow_data.h"

#define PI_ 3.141592653589793

double hsv_gas_density(const HsvGas *g) { return g->pressure / (EDGE_R * g->temperature); }
double hsv_gas_sound(const HsvGas *g) { return sqrt(EDGE_GAMMA * EDGE_R * g->temperature); }
double hsv_gas_velocity(const HsvGas *g) { return g->mach * hsv_gas_sound(g); }

int hsv_free_stream(double mach, double q_inf, double a_inf, HsvGas *out) {
    if (!(mach > 1.0 && a_inf > 0.0 && q_inf >= 0.0)) return EDGE_BAD_FREE_STREAM;
    out->mach = mach;
    out->pressure = 2.0 * q_inf / (EDGE_GAMMA * mach * mach);
    out->temperature = a_inf * a_inf / (EDGE_GAMMA * EDGE_R);
    return EDGE_OK;
}

/* theta(beta) of the theta-beta-M relation [rad] */
static double deflection_of(double mach, double beta) {
    const double ms = mach * sin(beta), m2 = ms * ms, g = EDGE_GAMMA;
    return atan2(2.0 * (m2 - 1.0), tan(beta) * (mach * mach * (g + cos(2 * beta)) + 2.0));
}

static double deflection_slope(double mach, double beta, double *slope) {
    const double g = EDGE_GAMMA, m2 = mach * mach, s = sin(beta), c = cos(beta);
    const double t = s / c, c2 = c * c - s * s;
    const double num = 2.0 * (m2 * s * s - 1.0), gg = m2 * (g + c2) + 2.0, den = t * gg;
    const double dnum = 4.0 * m2 * s * c, dden = gg / (c * c) - 4.0 * m2 * t * s * c;
    *slope = (dnum * den - num * dden) / (num * num + den * den);
    return atan2(num, den);
}

static double beta_max(double mach) {
    const double g = EDGE_GAMMA, m2 = mach * mach;
    const double s2 = ((g + 1) * m2 - 4 + sqrt((g + 1) * ((g + 1) * m2 * m2 + 8 * (g - 1) * m2 + 16)))
                      / (4 * g * m2);
    return asin(sqrt(s2 < 1.0 ? s2 : 1.0));
}

double hsv_max_deflection(double mach) { return deflection_of(mach, beta_max(mach)); }

/* the shock angle of sonic flow behind the weak shock (hsvcs.model.edgeflow._beta_sonic:
 * NACA 1135's closed form, no iteration) */
static double beta_sonic(double mach) {
    const double g = EDGE_GAMMA, m2 = mach * mach;
    const double s2 = ((g + 1) * m2 - (3 - g)
                       + sqrt((g + 1) * ((g + 1) * m2 * m2 - 2 * (3 - g) * m2 + g + 9))) / (4 * g * m2);
    return asin(sqrt(s2 < 1.0 ? s2 : 1.0));
}

double hsv_sonic_deflection(double mach) { return deflection_of(mach, beta_sonic(mach)); }

/* the weak root in [lo, hi] (hsvcs.model.edgeflow._weak_shock_angle) */
static int weak_shock_angle(double mach, double defl, double lo, double hi, double *out) {
    const double g = EDGE_GAMMA, m2 = mach * mach, t = tan(defl);
    const double a = 1.0 + 0.5 * (g - 1.0) * m2;
    const double lam2 = pow(m2 - 1.0, 2) - 3.0 * a * (1.0 + 0.5 * (g + 1.0) * m2) * t * t;
    double beta = 0.5 * (lo + hi);
    int k;
    if (lam2 > 0.0) {
        const double lam = sqrt(lam2);
        double chi = (pow(m2 - 1.0, 3) - 9.0 * a * (a + 0.25 * (g + 1.0) * m2 * m2) * t * t) / pow(lam, 3);
        double tb;
        chi = chi > 1.0 ? 1.0 : (chi < -1.0 ? -1.0 : chi);
        tb = (m2 - 1.0 + 2.0 * lam * cos((4.0 * PI_ + acos(chi)) / 3.0)) / (3.0 * a * t);
        if (tb > 0.0) {
            const double b = atan(tb);
            beta = hi < (lo > b ? lo : b) ? hi : (lo > b ? lo : b);
        }
    }
    for (k = 0; k < EDGE_NEWTON_MAX; k++) {
        double slope, theta = deflection_slope(mach, beta, &slope), step, nw;
        if (theta < defl) lo = beta; else hi = beta;
        step = slope > 0.0 ? (theta - defl) / slope : HUGE_VAL;
        nw = beta - step;
        if (!(lo <= nw && nw <= hi)) nw = 0.5 * (lo + hi);
        else if (fabs(step) <= 1e-12 * beta) { *out = nw; return EDGE_OK; }
        beta = nw;
    }
    for (k = 0; k < EDGE_BISECT_MAX; k++) {         /* bisection of the bracket */
        const double mid = 0.5 * (lo + hi);
        if (!(hi - lo > 1e-15 * hi) || mid <= lo || mid >= hi) { *out = mid; return EDGE_OK; }
        if (deflection_of(mach, mid) < defl) lo = mid; else hi = mid;
    }
    return EDGE_NO_CONVERGENCE;
}

int hsv_oblique_shock(double mach, double defl, double *beta, double *p, double *t, double *m2) {
    const double g = EDGE_GAMMA, mu = asin(1.0 / mach);
    double bmax, dmax, b, mn, mn2, rho, m2n2;
    int rc;
    if (defl == 0.0) { *beta = mu; *p = 1.0; *t = 1.0; *m2 = mach; return EDGE_OK; }
    bmax = beta_max(mach);
    dmax = deflection_of(mach, bmax);
    if (defl > dmax || !(defl > 0.0)) return EDGE_DETACHED;
    if ((rc = weak_shock_angle(mach, defl, mu, bmax, &b)) != EDGE_OK) return rc;
    mn = mach * sin(b);
    mn2 = mn * mn;
    *p = 1.0 + 2.0 * g / (g + 1.0) * (mn2 - 1.0);
    rho = (g + 1.0) * mn2 / ((g - 1.0) * mn2 + 2.0);
    m2n2 = (1.0 + 0.5 * (g - 1.0) * mn2) / (g * mn2 - 0.5 * (g - 1.0));
    *m2 = sqrt(m2n2) / sin(b - defl);
    *beta = b;
    *t = *p / rho;
    return EDGE_OK;
}

double hsv_prandtl_meyer(double mach) {
    const double g = sqrt((EDGE_GAMMA + 1.0) / (EDGE_GAMMA - 1.0)), b = sqrt(mach * mach - 1.0);
    return g * atan(b / g) - atan(b);
}

double hsv_nu_max(void) {
    const double g = EDGE_GAMMA;
    return 0.5 * PI_ * (sqrt((g + 1.0) / (g - 1.0)) - 1.0);
}

int hsv_inverse_prandtl_meyer(double nu, double *out) {
    const double g = EDGE_GAMMA, nu_max = hsv_nu_max();
    double y, lo = 1.0, hi = HUGE_VAL, mach;
    int k;
    if (!(0.0 <= nu && nu < nu_max)) return EDGE_VACUUM;
    if (nu == 0.0) { *out = 1.0; return EDGE_OK; }
    y = pow(nu / nu_max, 2.0 / 3.0);
    mach = (1.0 + y * (1.3604 + y * (0.0962 - 0.5127 * y))) / (1.0 - y * (0.6722 + 0.3278 * y));
    if (!(mach > 1.0)) mach = 2.0;
    for (k = 0; k < EDGE_NEWTON_MAX; k++) {
        const double b = sqrt(mach * mach - 1.0), f = hsv_prandtl_meyer(mach) - nu;
        double step, nw;
        if (f < 0.0) lo = mach; else hi = mach;
        step = f * mach * (1.0 + 0.5 * (g - 1.0) * mach * mach) / b;
        nw = mach - step;
        if (!(lo < nw && nw < hi)) nw = hi == HUGE_VAL ? 2.0 * lo : 0.5 * (lo + hi);
        else if (fabs(step) <= 1e-12 * mach) { *out = nw; return EDGE_OK; }
        mach = nw;
    }
    if (hi == HUGE_VAL) {                          /* an upper bracket: at most 1024 doublings */
        hi = 2.0 * lo;
        for (k = 0; k < 1024 && hsv_prandtl_meyer(hi) < nu; k++) hi *= 2.0;
        if (!(hsv_prandtl_meyer(hi) >= nu)) return EDGE_NO_CONVERGENCE;
    }
    for (k = 0; k < EDGE_BISECT_MAX; k++) {
        const double mid = 0.5 * (lo + hi);
        if (!(hi - lo > 1e-15 * hi) || mid <= lo || mid >= hi) { *out = mid; return EDGE_OK; }
        if (hsv_prandtl_meyer(mid) < nu) lo = mid; else hi = mid;
    }
    return EDGE_NO_CONVERGENCE;
}

int hsv_turn(const HsvGas *in, double defl, HsvGas *out, double *nu_bad) {
    const double g = EDGE_GAMMA, M = in->mach;
    double beta, p, t, m2, tr;
    int rc;
    if (defl >= 0.0) {
        if ((rc = hsv_oblique_shock(M, defl, &beta, &p, &t, &m2)) != EDGE_OK) return rc;
        out->mach = m2;
        out->pressure = in->pressure * p;
        out->temperature = in->temperature * t;
        return EDGE_OK;
    }
    if ((rc = hsv_inverse_prandtl_meyer(hsv_prandtl_meyer(M) - defl, &m2)) != EDGE_OK) {
        if (nu_bad) *nu_bad = hsv_prandtl_meyer(M) - defl;
        return rc;
    }
    tr = (1.0 + 0.5 * (g - 1.0) * M * M) / (1.0 + 0.5 * (g - 1.0) * m2 * m2);
    out->mach = m2;
    out->pressure = in->pressure * pow(tr, g / (g - 1.0));
    out->temperature = in->temperature * tr;
    return EDGE_OK;
}

int hsv_detachment(double mach, double alpha, double thickness_ratio, double *turn, double *dmax) {
    *turn = atan(thickness_ratio) + fabs(alpha);
    *dmax = hsv_max_deflection(mach);
    return !(*turn <= *dmax);
}

int hsv_face_states(double mach, double q_inf, double a_inf, double alpha, double thickness_ratio,
                    HsvGas faces[HSV_NFACES], double *nu_bad) {
    HsvGas inf;
    double turn, dmax, theta;
    int rc;
    if ((rc = hsv_free_stream(mach, q_inf, a_inf, &inf)) != EDGE_OK) return rc;
    if (hsv_detachment(mach, alpha, thickness_ratio, &turn, &dmax)) return EDGE_DETACHED;
    theta = atan(thickness_ratio);
    if ((rc = hsv_turn(&inf, theta - alpha, &faces[HSV_UPPER_FRONT], nu_bad)) != EDGE_OK) return rc;
    if ((rc = hsv_turn(&inf, theta + alpha, &faces[HSV_LOWER_FRONT], nu_bad)) != EDGE_OK) return rc;
    /* hsvcs.model.edgeflow.SubsonicEdgeError: no Prandtl-Meyer fan from subsonic flow */
    if (faces[HSV_UPPER_FRONT].mach < 1.0 || faces[HSV_LOWER_FRONT].mach < 1.0) return EDGE_SUBSONIC;
    if ((rc = hsv_turn(&faces[HSV_UPPER_FRONT], -2.0 * theta, &faces[HSV_UPPER_REAR], nu_bad)) != EDGE_OK)
        return rc;
    return hsv_turn(&faces[HSV_LOWER_FRONT], -2.0 * theta, &faces[HSV_LOWER_REAR], nu_bad);
}
