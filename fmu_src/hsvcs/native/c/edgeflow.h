/* edgeflow.h -- inviscid edge flow on the four faces of the symmetric double
 * wedge (hsvcs.model.edgeflow, docs/model.md §13), in C: shock-expansion
 * theory for calorically perfect air. Used by the aerodynamic heating mode
 * (aeroheat.c) and, per face, by local piston theory (rho_e a_e, rho_e a_e u_e
 * and the steady pressure of each face follow from HsvGas). The constants
 * (gamma, R) come from the generated edgeflow_data.h. */
#ifndef HSVN_EDGEFLOW_H
#define HSVN_EDGEFLOW_H

/* a uniform flow state: mach [-], pressure [Pa], temperature [K] */
typedef struct { double mach, pressure, temperature; } HsvGas;

/* faces in the order of hsvcs.model.edgeflow.FACES */
enum { HSV_UPPER_FRONT = 0, HSV_UPPER_REAR, HSV_LOWER_FRONT, HSV_LOWER_REAR, HSV_NFACES };

/* return codes */
#define EDGE_OK 0
#define EDGE_BAD_FREE_STREAM 1   /* mach <= 1, a_inf <= 0 or q_inf < 0 (or NaN) */
#define EDGE_DETACHED 2          /* a front-face deflection beyond the attached maximum */
#define EDGE_VACUUM 3            /* a Prandtl-Meyer angle outside [0, nu_max) */
#define EDGE_NO_CONVERGENCE 4    /* a bounded iteration did not converge */
#define EDGE_SUBSONIC 5          /* attached, but subsonic behind a front-face shock (no ridge fan) */

/* the largest number of iterations of each solve (Newton, then bisection) */
#define EDGE_NEWTON_MAX 30
#define EDGE_BISECT_MAX 200

double hsv_gas_density(const HsvGas *g);         /* p / (R T) [kg/m^3] */
double hsv_gas_sound(const HsvGas *g);           /* sqrt(gamma R T) [m/s] */
double hsv_gas_velocity(const HsvGas *g);        /* M a [m/s] */
int hsv_free_stream(double mach, double q_inf, double a_inf, HsvGas *out);
double hsv_max_deflection(double mach);          /* [rad] */
double hsv_sonic_deflection(double mach);        /* [rad]: M2 = 1 behind the weak shock */
/* weak oblique shock by deflection [rad] >= 0: beta [rad], p2/p1, T2/T1, M2 */
int hsv_oblique_shock(double mach, double deflection, double *beta, double *p, double *t, double *m2);
double hsv_prandtl_meyer(double mach);            /* nu(M) [rad] */
int hsv_inverse_prandtl_meyer(double nu, double *mach);
/* nu_bad (may be NULL): the Prandtl-Meyer angle [rad] of an EDGE_VACUUM */
int hsv_turn(const HsvGas *in, double deflection, HsvGas *out, double *nu_bad);
double hsv_nu_max(void);                          /* the vacuum's Prandtl-Meyer angle [rad] */
/* 1 if the shock on a front face detaches at (mach, alpha [rad]): then *turn
 * [rad] is atan(tau_w) + |alpha| and *dmax the attached maximum [rad] */
int hsv_detachment(double mach, double alpha, double thickness_ratio, double *turn, double *dmax);
/* the face states (upper front, upper rear, lower front, lower rear) */
int hsv_face_states(double mach, double q_inf, double a_inf, double alpha, double thickness_ratio,
                    HsvGas faces[HSV_NFACES], double *nu_bad);

#endif
