/*
 * aerialmanip-cg runtime core: plant, controller, closed loop (double).
 *
 * GENERATED FILE: DO NOT EDIT. Regenerate with `make codegen` (python -m derive.codegen).
 * Generated from:
 *   derive/__init__.py
 *   derive/c_emitter.py
 *   derive/closed_loop.py
 *   derive/codegen.py
 *   derive/controller.py
 *   derive/dynamics.py
 *   derive/firmware.py
 *   derive/kinematics.py
 *   derive/layout.py
 *   derive/plant.py
 *   derive/saturation.py
 *   derive/sympy_to_casadi.py
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   plant_rhs: 470
 *   arm: 88
 *   signals: 103
 *   reference_derivatives: 105
 *   saturation_quadratic: 19
 *   control_quadratic: 374
 *   cl_rhs_quadratic: 805
 *   cl_rk4_quadratic: 3033
 *   cl_rk4_sampled_quadratic: 2204
 *   closed_loop_quadratic: 708
 *   cl_jacobian_quadratic: 5985
 *   saturation_quintic: 28
 *   control_quintic: 422
 *   cl_rhs_quintic: 853
 *   cl_rk4_quintic: 3225
 *   cl_rk4_sampled_quintic: 2252
 *   closed_loop_quintic: 756
 *   cl_jacobian_quintic: 6381
 */

#ifndef AMCG_MODEL_H
#define AMCG_MODEL_H

/* Vector layouts (CONTRACT.md and derive/layout.py), by name. */
#define AMCG_N_STATE 18
#define AMCG_N_INPUT 7
#define AMCG_N_DISTURBANCE 9
#define AMCG_N_REFERENCE 13
#define AMCG_N_PLANT 15
#define AMCG_N_GAINS 8
#define AMCG_GAINS_K1_STAR 0
#define AMCG_GAINS_K2_STAR 1
#define AMCG_GAINS_LAMBDA1_STAR 2
#define AMCG_GAINS_LAMBDA2_STAR 3
#define AMCG_GAINS_EPS_BAR 4
#define AMCG_GAINS_EPS 5
#define AMCG_GAINS_K_P 6
#define AMCG_GAINS_K_D 7
#define AMCG_N_LIMITS 3
#define AMCG_LIMITS_T_MAX 0
#define AMCG_LIMITS_K_Q 1
#define AMCG_LIMITS_V_C_MIN 2
#define AMCG_N_REFERENCE_PARAMS 25
#define AMCG_N_WIND 9
#define AMCG_N_DIAGNOSTICS 11
#define AMCG_DIAGNOSTICS_P_E_X 0
#define AMCG_DIAGNOSTICS_P_E_Y 1
#define AMCG_DIAGNOSTICS_P_E_Z 2
#define AMCG_DIAGNOSTICS_P_E_DOT_X 3
#define AMCG_DIAGNOSTICS_P_E_DOT_Y 4
#define AMCG_DIAGNOSTICS_P_E_DOT_Z 5
#define AMCG_DIAGNOSTICS_COND_J 6
#define AMCG_DIAGNOSTICS_V_C_NORM 7
#define AMCG_DIAGNOSTICS_PHI_C 8
#define AMCG_DIAGNOSTICS_THETA_C 9
#define AMCG_DIAGNOSTICS_PSI_C 10
#define AMCG_N_CLOSED_LOOP_PARAMS 60

/* Model (4) as derived: x_dot = f(x, u, w); health = (cond J, |cos pitch|). */
void amcg_plant_rhs(const double x[18], const double u[7], const double w[9], const double plant[15], double x_dot[18], double health[2]);
/* Arm kinematics: f_kin(q), J(q) (column-major), cond J = sigma_max / sigma_min. */
void amcg_arm(const double q[3], const double plant[15], double f_kin[3], double J[9], double cond_J[1]);
/* Reference r(t) and wind w(t) from the closed-loop parameter vector (for external loops). */
void amcg_signals(const double t[1], const double params[60], double r[13], double w[9]);
/* The end-effector reference p_e*(t) and its derivatives up to the third (Assumption 3.1). */
void amcg_reference_derivatives(const double t[1], const double reference[25], double p[3], double v[3], double a[3], double jerk[3]);
/* The quadratic saturation function and its derivative. */
void amcg_saturation_quadratic(const double s[1], double sigma[1], double slope[1]);
/* Controller (6)-(25) with the quadratic saturation. */
void amcg_control_quadratic(const double x[18], const double r[13], const double gains[8], const double plant[15], const double limits[3], double u[7], double diagnostics[11]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_cl_rhs_quadratic(const double t[1], const double x[18], const double params[60], double x_dot[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_cl_rk4_quadratic(const double t[1], const double h[1], const double x[18], const double params[60], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_cl_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[18], const double params[60], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_closed_loop_quadratic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double x_dot[18], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 18x18). */
void amcg_cl_jacobian_quadratic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double A[324]);
/* The quintic saturation function and its derivative. */
void amcg_saturation_quintic(const double s[1], double sigma[1], double slope[1]);
/* Controller (6)-(25) with the quintic saturation. */
void amcg_control_quintic(const double x[18], const double r[13], const double gains[8], const double plant[15], const double limits[3], double u[7], double diagnostics[11]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_cl_rhs_quintic(const double t[1], const double x[18], const double params[60], double x_dot[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_cl_rk4_quintic(const double t[1], const double h[1], const double x[18], const double params[60], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_cl_rk4_sampled_quintic(const double t[1], const double h[1], const double x[18], const double params[60], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_closed_loop_quintic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double x_dot[18], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 18x18). */
void amcg_cl_jacobian_quintic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double A[324]);

/* Uniform entry points, for bindings: in[i] and out[i] point to dense arrays. */
typedef void (*amcg_entry)(const double *const *in, double *const *out);
typedef struct {
  const char *name;
  int n_in, n_out;
  const int *in_sizes, *out_sizes;
  amcg_entry entry;
} amcg_function;
extern const amcg_function amcg_functions[];
extern const int amcg_n_functions;

typedef struct {
  const char *block;
  int size;
  const char *const *names;
} amcg_layout;
extern const amcg_layout amcg_layouts[];
extern const int amcg_n_layouts;

#endif
