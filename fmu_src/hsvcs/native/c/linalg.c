/* linalg.c -- small dense linear algebra for the native FMU: the held-input
 * (zero-order hold) discretization by the matrix exponential and the largest
 * real part of the eigenvalues. Written by the hsvcs native FMU generator
 * (hsvcs.native.generator); the project's own code, plain C99, no BLAS.
 *
 * All matrices are row-major. The Pade coefficients and thresholds are
 * generated (linalg_pade.h).  Methods:
 *  - zoh_discretize: [[Phi, Gamma], [0, I]] = expm([[A, B], [0, 0]] h) by
 *    scaling and squaring with a diagonal Pade approximant of degree 3..13,
 *    chosen from the 1-norm (Higham 2005, SIAM J. Matrix Anal. Appl. 26),
 *    after a power-of-two diagonal balancing of the state block and a
 *    power-of-two scaling of the input columns (exact in floating point). The block structure (zero bottom rows) is used
 *    throughout: only the top n rows of every product are formed.
 *  - max_real_eig: power-of-two balancing, Householder reduction to upper
 *    Hessenberg form and the implicit double-shift (Francis) QR iteration
 *    with deflation (Golub and Van Loan, Matrix Computations, 7.5). */
#include <math.h>
#include <string.h>
#include "linalg.h"
#include "linalg_pade.h"

/* out (n x N) = X[:, :n] (n x n part of an n x N top block) * Y (n x N) */
static void mul_top(int n, int N, const double *X, const double *Y, double *out) {
    int i, j, k;
    for (i = 0; i < n; i++) {
        double *o = out + (size_t)i * N;
        for (j = 0; j < N; j++) o[j] = 0.0;
        for (k = 0; k < n; k++) {
            const double x = X[(size_t)i * N + k];
            const double *y = Y + (size_t)k * N;
            if (x == 0.0) continue;
            for (j = 0; j < N; j++) o[j] += x * y[j];
        }
    }
}

/* 1 if all len entries are finite */
static int finite_all(const double *v, size_t len) {
    size_t i;
    for (i = 0; i < len; i++) if (!(fabs(v[i]) <= 1.7976931348623157e308)) return 0;
    return 1;
}

/* power-of-two balancing of the leading ns indices of the N x N matrix M
 * (only rows/columns < ns are scaled): M <- D^-1 M D, d returns diag(D).
 * M must be finite (LINALG_NOT_FINITE otherwise, M untouched): the norms are
 * then finite and every loop is bounded (100 sweeps; a factor 4 per pass of
 * the inner loops, at most BAL_MAX_PASSES passes: 4^1100 spans any double). */
#define BAL_MAX_PASSES 1100
static int balance(int N, int ns, double *M, double *d) {
    int i, j, k, done = 0, sweeps = 0;
    for (i = 0; i < N; i++) d[i] = 1.0;
    if (!finite_all(M, (size_t)N * N)) return LINALG_NOT_FINITE;
    while (!done && sweeps++ < 100) {
        done = 1;
        for (i = 0; i < ns; i++) {
            double c = 0.0, r = 0.0, f = 1.0, g, s;
            for (j = 0; j < N; j++) {
                if (j == i) continue;
                c += fabs(M[(size_t)j * N + i]);
                r += fabs(M[(size_t)i * N + j]);
            }
            if (c == 0.0 || r == 0.0 || !(c + r <= 1.7976931348623157e308)) continue;
            g = r / 2.0;
            s = c + r;
            for (k = 0; c < g && k < BAL_MAX_PASSES; k++) { f *= 2.0; c *= 4.0; }
            g = r * 2.0;
            for (k = 0; c >= g && k < BAL_MAX_PASSES; k++) { f /= 2.0; c /= 4.0; }
            if (!(f > 0.0 && f <= 1.7976931348623157e308)) continue;
            if ((c + r) / f < 0.95 * s) {
                done = 0;
                d[i] *= f;
                for (j = 0; j < N; j++) M[(size_t)i * N + j] /= f;   /* row i / f */
                for (j = 0; j < N; j++) M[(size_t)j * N + i] *= f;   /* column i * f */
            }
        }
    }
    return 0;
}

/* LU with partial pivoting of the n x n matrix Q (leading block of a row of
 * stride ld), solving Q X = R in place for the n x N right-hand side R
 * (stride N). Returns 0 on success, -1 if singular. */
static int lu_solve(int n, int ld, double *Q, int N, double *R) {
    int i, j, k, p;
    for (k = 0; k < n; k++) {
        double best = fabs(Q[(size_t)k * ld + k]);
        p = k;
        for (i = k + 1; i < n; i++)
            if (fabs(Q[(size_t)i * ld + k]) > best) { best = fabs(Q[(size_t)i * ld + k]); p = i; }
        if (best == 0.0) return -1;
        if (p != k) {
            for (j = 0; j < n; j++) {
                double t = Q[(size_t)k * ld + j]; Q[(size_t)k * ld + j] = Q[(size_t)p * ld + j]; Q[(size_t)p * ld + j] = t;
            }
            for (j = 0; j < N; j++) {
                double t = R[(size_t)k * N + j]; R[(size_t)k * N + j] = R[(size_t)p * N + j]; R[(size_t)p * N + j] = t;
            }
        }
        for (i = k + 1; i < n; i++) {
            const double l = Q[(size_t)i * ld + k] / Q[(size_t)k * ld + k];
            if (l == 0.0) continue;
            Q[(size_t)i * ld + k] = 0.0;
            for (j = k + 1; j < n; j++) Q[(size_t)i * ld + j] -= l * Q[(size_t)k * ld + j];
            for (j = 0; j < N; j++) R[(size_t)i * N + j] -= l * R[(size_t)k * N + j];
        }
    }
    for (k = n - 1; k >= 0; k--) {          /* back substitution, row by row */
        double *r = R + (size_t)k * N;
        const double piv = Q[(size_t)k * ld + k];
        for (i = k + 1; i < n; i++) {
            const double q = Q[(size_t)k * ld + i];
            const double *ri = R + (size_t)i * N;
            if (q == 0.0) continue;
            for (j = 0; j < N; j++) r[j] -= q * ri[j];
        }
        for (j = 0; j < N; j++) r[j] /= piv;
    }
    return 0;
}

size_t zoh_work_size(int n, int m) {
    const size_t N = (size_t)(n + m);
    return (N * N + 10 * (size_t)n * N + N) * sizeof(double);
}

int zoh_discretize(int n, int m, const double *A, const double *B, double h,
                   double *Phi, double *Gam, double *work) {
    const int N = n + m;
    double *M = work;                         /* N x N augmented, balanced */
    double *T = M + (size_t)N * N;            /* n x N blocks from here on */
    double *A2 = T + (size_t)n * N, *A4 = A2 + (size_t)n * N, *A6 = A4 + (size_t)n * N;
    double *A8 = A6 + (size_t)n * N, *U = A8 + (size_t)n * N, *V = U + (size_t)n * N;
    double *W = V + (size_t)n * N, *X = W + (size_t)n * N, *Y = X + (size_t)n * N;
    double *d = Y + (size_t)n * N;
    const double *b;
    double norm = 0.0, scale = 1.0;
    int i, j, s = 0, deg, q;
    const size_t nN = (size_t)n * N;

    memset(M, 0, sizeof(double) * (size_t)N * N);
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) M[(size_t)i * N + j] = A[(size_t)i * n + j] * h;
        for (j = 0; j < m; j++) M[(size_t)i * N + n + j] = B[(size_t)i * m + j] * h;
    }
    if (balance(N, n, M, d) != 0) return LINALG_NOT_FINITE;
    /* scale the input columns by powers of two down to the state block's norm
     * (the input rows are zero, so any diagonal scaling is a similarity) */
    for (j = 0; j < n; j++) {
        double c = 0.0;
        for (i = 0; i < n; i++) c += fabs(M[(size_t)i * N + j]);
        if (c > norm) norm = c;
    }
    for (j = n; j < N; j++) {
        double c = 0.0, f = 1.0;
        for (i = 0; i < n; i++) c += fabs(M[(size_t)i * N + j]);
        for (q = 0; norm > 0.0 && c * f > norm && f > 1e-300 && q < BAL_MAX_PASSES; q++) f *= 0.5;
        d[j] = f;
        for (i = 0; i < n; i++) M[(size_t)i * N + j] *= f;
    }
    norm = 0.0;
    for (j = 0; j < N; j++) {
        double c = 0.0;
        for (i = 0; i < n; i++) c += fabs(M[(size_t)i * N + j]);
        if (c > norm) norm = c;
    }
    if (!(norm < HUGE_VAL)) return LINALG_NOT_FINITE;
    for (q = 0; q < PADE_NDEG - 1; q++) if (norm <= PADE_THETA[q]) break;
    deg = PADE_DEGREE[q];
    b = PADE_COEF[q];
    if (q == PADE_NDEG - 1 && norm > PADE_THETA[q]) {
        while (norm * scale > PADE_THETA[q]) {
            if (s >= ZOH_MAX_SQUARINGS) return ZOH_TOO_LARGE;
            scale *= 0.5; s++;
        }
    }
    for (i = 0; i < (int)nN; i++) T[i] = M[i] * scale;     /* top n rows of M / 2^s */

    mul_top(n, N, T, T, A2);
    if (deg >= 5) mul_top(n, N, A2, A2, A4);
    if (deg >= 7) mul_top(n, N, A4, A2, A6);
    if (deg == 9) mul_top(n, N, A4, A4, A8);
    if (deg == 13) {
        for (i = 0; i < (int)nN; i++) W[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
        mul_top(n, N, A6, W, X);
        for (i = 0; i < (int)nN; i++) X[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i];
        mul_top(n, N, T, X, U);
        for (i = 0; i < (int)nN; i++) W[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
        mul_top(n, N, A6, W, V);
        for (i = 0; i < (int)nN; i++) V[i] += b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i];
    } else {
        const double *P[5];
        int k;
        P[1] = A2; P[2] = A4; P[3] = A6; P[4] = A8;
        for (i = 0; i < (int)nN; i++) { X[i] = 0.0; V[i] = 0.0; }
        for (k = 1; 2 * k <= deg; k++) {
            for (i = 0; i < (int)nN; i++) {
                X[i] += b[2 * k + 1] * P[k][i];   /* odd part / A */
                V[i] += b[2 * k] * P[k][i];       /* even part    */
            }
        }
        mul_top(n, N, T, X, U);
    }
    /* U += b1 T; V += b0 [I 0] (tops); P = V + U, Q = V - U */
    for (i = 0; i < (int)nN; i++) U[i] += b[1] * T[i];
    for (i = 0; i < n; i++) V[(size_t)i * N + i] += b[0];
    for (i = 0; i < (int)nN; i++) { W[i] = V[i] - U[i]; Y[i] = V[i] + U[i]; }
    /* R11 = Q11^-1 P11, R12 = Q11^-1 (P12 - Q12): right-hand side in Y */
    for (i = 0; i < n; i++)
        for (j = n; j < N; j++) Y[(size_t)i * N + j] -= W[(size_t)i * N + j];
    if (lu_solve(n, N, W, N, Y) != 0) return -2;
    /* squaring of [[R11, R12], [0, I]]: top = R11 [R11, R12] + [0, R12] */
    for (q = 0; q < s; q++) {
        mul_top(n, N, Y, Y, X);
        for (i = 0; i < n; i++)
            for (j = n; j < N; j++) X[(size_t)i * N + j] += Y[(size_t)i * N + j];
        memcpy(Y, X, sizeof(double) * nN);
    }
    /* undo the balancing: expm(M) = D expm(D^-1 M D) D^-1 (inputs unscaled) */
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) Phi[(size_t)i * n + j] = d[i] * Y[(size_t)i * N + j] / d[j];
        for (j = 0; j < m; j++) Gam[(size_t)i * m + j] = d[i] * Y[(size_t)i * N + n + j] / d[n + j];
    }
    for (i = 0; i < (int)nN; i++) if (!(fabs(Y[i]) < HUGE_VAL)) return -3;
    return 0;
}

/* ----------------------------------------------------------- eigenvalues */

size_t eig_work_size(int n) { return ((size_t)n * n + 2 * (size_t)n + 8) * sizeof(double); }

static void house(const double *w, int len, double *v, double *beta) {
    double nrm = 0.0, alpha, vv = 0.0;
    int i;
    for (i = 0; i < len; i++) nrm += w[i] * w[i];
    nrm = sqrt(nrm);
    for (i = 0; i < len; i++) v[i] = w[i];
    if (nrm == 0.0) { *beta = 0.0; return; }
    alpha = w[0] > 0 ? -nrm : nrm;
    v[0] -= alpha;
    for (i = 0; i < len; i++) vv += v[i] * v[i];
    *beta = vv > 0.0 ? 2.0 / vv : 0.0;
}

int max_real_eig(int n, const double *A, double *result, double *work) {
    double *H = work, *v = H + (size_t)n * n, *dd = v + n;
    double best = -HUGE_VAL, hnorm = 0.0;
    int i, j, k, l, u, iter = 0, total = 0;
    memcpy(H, A, sizeof(double) * (size_t)n * n);
    if (balance(n, n, H, dd) != 0) return EIG_NOT_FINITE;
    /* Householder reduction to upper Hessenberg form */
    for (k = 0; k < n - 2; k++) {
        double beta;
        int len = n - k - 1;
        double nrm = 0.0, alpha, vv = 0.0;
        for (i = 0; i < len; i++) { v[i] = H[(size_t)(k + 1 + i) * n + k]; nrm += v[i] * v[i]; }
        nrm = sqrt(nrm);
        if (nrm == 0.0) continue;
        alpha = v[0] > 0 ? -nrm : nrm;
        v[0] -= alpha;
        for (i = 0; i < len; i++) vv += v[i] * v[i];
        if (vv == 0.0) continue;
        beta = 2.0 / vv;
        for (j = k; j < n; j++) {           /* left: rows k+1.. */
            double s = 0.0;
            for (i = 0; i < len; i++) s += v[i] * H[(size_t)(k + 1 + i) * n + j];
            s *= beta;
            for (i = 0; i < len; i++) H[(size_t)(k + 1 + i) * n + j] -= s * v[i];
        }
        for (i = 0; i < n; i++) {           /* right: columns k+1.. */
            double s = 0.0;
            for (j = 0; j < len; j++) s += H[(size_t)i * n + k + 1 + j] * v[j];
            s *= beta;
            for (j = 0; j < len; j++) H[(size_t)i * n + k + 1 + j] -= s * v[j];
        }
        for (i = k + 2; i < n; i++) H[(size_t)i * n + k] = 0.0;
    }
    for (i = 0; i < n * n; i++) if (fabs(H[i]) > hnorm) hnorm = fabs(H[i]);
    if (!(hnorm < HUGE_VAL)) return EIG_NOT_FINITE;
    if (hnorm == 0.0) { *result = 0.0; return 0; }
#define HH(r, c) H[(size_t)(r) * n + (c)]
    u = n - 1;
    while (u >= 0) {
        for (l = u; l > 0; l--) {
            double s = fabs(HH(l - 1, l - 1)) + fabs(HH(l, l));
            if (s == 0.0) s = hnorm;
            if (fabs(HH(l, l - 1)) <= 2.220446049250313e-16 * s) { HH(l, l - 1) = 0.0; break; }
        }
        if (l == u) {                                   /* 1 x 1 block */
            if (HH(u, u) > best) best = HH(u, u);
            u -= 1; iter = 0; continue;
        }
        if (l == u - 1) {                               /* 2 x 2 block */
            double a = HH(u - 1, u - 1), b = HH(u - 1, u), c = HH(u, u - 1), e = HH(u, u);
            double p = 0.5 * (a - e), disc = p * p + b * c, re = 0.5 * (a + e);
            if (disc >= 0.0) re += sqrt(disc);   /* the larger real eigenvalue */
            if (re > best) best = re;
            u -= 2; iter = 0; continue;
        }
        if (++iter > 60 || ++total > 60 * n) return -2;
        {
            double s, t, x, y, z, beta, w3[3];
            if (iter % 11 == 10) {                       /* exceptional shift */
                double ex = fabs(HH(u, u - 1)) + fabs(HH(u - 1, u - 2));
                s = 1.5 * ex; t = ex * ex;
            } else {
                s = HH(u - 1, u - 1) + HH(u, u);
                t = HH(u - 1, u - 1) * HH(u, u) - HH(u - 1, u) * HH(u, u - 1);
            }
            x = HH(l, l) * HH(l, l) + HH(l, l + 1) * HH(l + 1, l) - s * HH(l, l) + t;
            y = HH(l + 1, l) * (HH(l, l) + HH(l + 1, l + 1) - s);
            z = HH(l + 1, l) * HH(l + 2, l + 1);
            for (k = l; k <= u - 2; k++) {
                int r = k - 1 > l ? k - 1 : l, rr = k + 3 < u ? k + 3 : u;
                w3[0] = x; w3[1] = y; w3[2] = z;
                house(w3, 3, v, &beta);
                if (beta != 0.0) {
                    for (j = r; j <= u; j++) {
                        double sm = beta * (v[0] * HH(k, j) + v[1] * HH(k + 1, j) + v[2] * HH(k + 2, j));
                        HH(k, j) -= sm * v[0]; HH(k + 1, j) -= sm * v[1]; HH(k + 2, j) -= sm * v[2];
                    }
                    for (i = l; i <= rr; i++) {
                        double sm = beta * (HH(i, k) * v[0] + HH(i, k + 1) * v[1] + HH(i, k + 2) * v[2]);
                        HH(i, k) -= sm * v[0]; HH(i, k + 1) -= sm * v[1]; HH(i, k + 2) -= sm * v[2];
                    }
                }
                x = HH(k + 1, k);
                y = HH(k + 2, k);
                if (k < u - 2) z = HH(k + 3, k);
            }
            w3[0] = x; w3[1] = y;
            house(w3, 2, v, &beta);
            k = u - 1;
            if (beta != 0.0) {
                int r = u - 2 > l ? u - 2 : l;
                for (j = r; j <= u; j++) {
                    double sm = beta * (v[0] * HH(k, j) + v[1] * HH(k + 1, j));
                    HH(k, j) -= sm * v[0]; HH(k + 1, j) -= sm * v[1];
                }
                for (i = l; i <= u; i++) {
                    double sm = beta * (HH(i, k) * v[0] + HH(i, k + 1) * v[1]);
                    HH(i, k) -= sm * v[0]; HH(i, k + 1) -= sm * v[1];
                }
            }
        }
    }
#undef HH
    *result = best;
    return 0;
}
