/* hsvcs_model.h -- data of the HSVControlSurface native model (see
 * hsvcs_model.c); the tables are generated into model_data.c by the hsvcs
 * native FMU generator (hsvcs.native.generator) from the Python model. */
#ifndef HSVN_HSVCS_MODEL_H
#define HSVN_HSVCS_MODEL_H
#include "model_config.h"
#include "aeroheat.h"

/* one configuration baked at build time: the modal operators of
 * hsvcs.model.system.ReducedModel (n mass-normalized cold modes, M = I) */
typedef struct {
    const char *name;
    int n;                      /* modes */
    double thickness_ratio;     /* airfoil tau_w */
    double gamma;               /* ratio of specific heats of piston theory */
    int piston_order;           /* the configuration's order (used unless the parameter is set) */
    int has_buckling;           /* 0: never buckles */
    double buckling_t_ref;    /* K */
    /* values of the parameters fixed at build time */
    double taper, sweep, plate_thickness, pivot;
    int n_modes, n_modes_config;
    const char *temperature_profile;
    /* wall temperatures of heating = 'prescribed' (hsvcs.fmu.heating.ProfileTemperatures):
     * T_0 [K] and tau's largest, smallest, mean and leading-edge values */
    double t0, tau_max, tau_min, tau_mean, tau_leading_edge;
    /* structural damping ([damping] zeta): damping_uniform 1 if every retained mode has
     * the ratio damping_ratio (the value the parameter damping_ratio may be set to),
     * 0 for a per-mode list; damping_text names it in messages */
    int damping_uniform;
    double damping_ratio;
    const char *damping_text;
    const double *K, *KT1;      /* n x n [1/s^2], [1/(s^2 K)] */
    const double *damping;      /* 3 x (n+2) x n: powers p = 0, 1, 2 of the thickness slope */
    const double *stiffness;    /* 3 x (n+2) x n */
    const double *forcing;      /* 3 x (n+2) x 2 */
    const double *inertial;     /* n x 2 */
    const double *tip;          /* n */
    const double *cs;           /* n: 2 zeta_k |omega_k| [1/s], the diagonal of the modal damping */
    const HsvThermal *thermal;  /* heating = 'aerodynamic': the chordwise thermal model (aeroheat.h) */
    int local_theory;           /* [aerodynamics] theory: 0 classical, 1 local (unless aero_theory is set) */
} HsvConfig;

extern const HsvConfig HSV_CONFIGS[NCFG];
extern const char *const HSV_CONFIG_LIST;       /* "a, b, c" */

/* inputs, in value-reference order 0 .. NIN-1 */
extern const char *const IN_NAME[NIN];
extern const double IN_START[NIN];
extern const int IN_HAS_LO[NIN], IN_HAS_HI[NIN], IN_LO_OPEN[NIN], IN_HI_OPEN[NIN];
extern const double IN_LO[NIN], IN_HI[NIN];
extern const char *const IN_MSG_OUTSIDE[NIN];     /* NULL: unbounded */
extern const char *const IN_MSG_NOT_FINITE[NIN];

/* Real parameters taper, sweep, plate_thickness, pivot (index 0..3, baked),
 * thermal_step (RPAR_TSTEP: range-checked, no effect with heating = 'prescribed'),
 * damping_ratio (RPAR_ZETA: range-checked, baked) */
#define RPAR_TSTEP 4
#define RPAR_ZETA 5
extern const char *const RPAR_NAME[NRPAR];
extern const double RPAR_START[NRPAR];
extern const int RPAR_HAS_LO[NRPAR], RPAR_HAS_HI[NRPAR], RPAR_LO_OPEN[NRPAR], RPAR_HI_OPEN[NRPAR];
extern const double RPAR_LO[NRPAR], RPAR_HI[NRPAR];
extern const char *const RPAR_MSG_OUTSIDE[NRPAR];     /* NULL: unbounded */
extern const char *const RPAR_MSG_NOT_FINITE[NRPAR];
/* Integer parameters n_modes, piston_order (index 0, 1) */
extern const char *const IPAR_NAME[2];
extern const int IPAR_START[2], IPAR_LO[2], IPAR_HI[2];
extern const char *const IPAR_MSG_OUTSIDE[2];
extern const char *const CONFIG_START, *const PROFILE_START;
extern const char *const PROFILE_ALLOWED[NPROFILES];
/* heating: HEATING_ALLOWED[0] ('prescribed') is the one the native FMU implements */
extern const char *const HEATING_START;
extern const char *const HEATING_ALLOWED[NHEATING];
/* aero_theory: AERO_ALLOWED[0] 'classical', [1] 'local' (both implemented) */
extern const char *const AERO_START;
extern const char *const AERO_ALLOWED[NAERO];

#endif
