/* linalg.h -- see linalg.c. Written by the hsvcs native FMU generator. */
#ifndef HSVN_LINALG_H
#define HSVN_LINALG_H
#include <stddef.h>
size_t zoh_work_size(int n, int m);
/* return codes: the input matrix h [A, B] (or A) is not finite; |A h| needs
 * more than ZOH_MAX_SQUARINGS squarings (|A h|_1 > 2^64 theta_13, about 1e20) */
#define LINALG_NOT_FINITE (-1)
#define EIG_NOT_FINITE LINALG_NOT_FINITE
#define ZOH_TOO_LARGE (-4)
#define ZOH_MAX_SQUARINGS 64
/* Phi (n x n), Gam (n x m) of x+ = Phi x + Gam u for x' = A x + B u, u held over h;
 * 0 on success, < 0 on a non-finite input (LINALG_NOT_FINITE), an overflow (-3),
 * a singular Pade denominator (-2) or too many squarings (ZOH_TOO_LARGE) */
int zoh_discretize(int n, int m, const double *A, const double *B, double h,
                   double *Phi, double *Gam, double *work);
size_t eig_work_size(int n);
/* *result = max real part of the eigenvalues of the n x n matrix A; 0 on success,
 * EIG_NOT_FINITE if A is not finite, -2 if the QR iteration does not converge */
int max_real_eig(int n, const double *A, double *result, double *work);
#endif
