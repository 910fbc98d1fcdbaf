/*
 * aerialmanip-cg firmware controller unit, arm 'hanging', controller 'integral'.
 *
 * GENERATED FILE: DO NOT EDIT. Regenerate with `make codegen` (python -m derive.codegen).
 * Generated from:
 *   derive/__init__.py
 *   derive/arms.py
 *   derive/c_emitter.py
 *   derive/closed_loop.py
 *   derive/codegen.py
 *   derive/controllers/__init__.py
 *   derive/controllers/paper.py
 *   derive/drag.py
 *   derive/dynamics.py
 *   derive/firmware.py
 *   derive/kinematics.py
 *   derive/layout.py
 *   derive/links.py
 *   derive/plant.py
 *   derive/rotors.py
 *   derive/saturation.py
 *   derive/sympy_to_casadi.py
 *   arms/hanging.toml
 *   derive/controllers/integral.py
 *   scenarios/hanging.toml and the declared gains (params_default)
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: float.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   control_quadratic: 389
 *   euler_rates: 19
 */

#ifndef AMCG32_HANGING_INTEGRAL_CONTROLLER_H
#define AMCG32_HANGING_INTEGRAL_CONTROLLER_H

#ifdef __cplusplus
extern "C" {
#endif

/* Firmware controller "integral": the paper's law with integral action on the UAV position, inside the saturations; saturation "quadratic".
 *
 * C99, libm only: no heap, no static mutable state, reentrant. SI units; inertial frame z up,
 * gravity -g e3; body thrust along +e3; theta = (roll, pitch, yaw) ZYX, R = Rz Ry Rx.
 *
 * x[18] = p (3), theta (3), q (3), p_dot (3), theta_dot (3), q_dot (3)   [m, rad, m/s, rad/s]
 * r[13] = p_e* (3), p_e*' (3), p_e*'' (3), p* (3), psi*                   [m, m/s, m/s^2, m, rad]
 * u[7]  = tau_q (3) joint torques [N m], T thrust [N], tau (3) body torques [N m]
 *
 * amcg32_hanging_integral_controller_step returns AMCG32_HANGING_INTEGRAL_OK (0), or an error code; on error u holds the safe output:
 * tau_q = 0, tau = 0, T = min((M + m) g, T_max) (level hover thrust), never NaN or inf.
 * x, r, u, diagnostics and the parameters must not overlap one another (restrict pointers inside).
 * Compile without -ffast-math: the checks need IEEE NaN and infinity (an #error says so).
 */

typedef float amcg32_hanging_integral_real;

#define AMCG32_HANGING_INTEGRAL_N_STATE 18
#define AMCG32_HANGING_INTEGRAL_N_REFERENCE 13
#define AMCG32_HANGING_INTEGRAL_N_INPUT 7
#define AMCG32_HANGING_INTEGRAL_N_DIAGNOSTICS 11
/* Scalar temporaries of the controller evaluation (all on the stack, no work array). */
#define AMCG32_HANGING_INTEGRAL_CONTROLLER_N_TEMPORARIES 53
#define AMCG32_HANGING_INTEGRAL_CONTROLLER_OPERATIONS 389

enum {
  AMCG32_HANGING_INTEGRAL_OK = 0,
  AMCG32_HANGING_INTEGRAL_ERR_INPUT_NOT_FINITE = 1,  /* a NaN or infinity in x or r, or in the states */
  AMCG32_HANGING_INTEGRAL_ERR_BAD_PARAMS = 2,        /* a parameter not finite, or not positive where it must be (not v_c_min) */
  AMCG32_HANGING_INTEGRAL_ERR_OUTSIDE_Q = 3,         /* cond J(q) > K_Q, set Q (5), or J singular */
  AMCG32_HANGING_INTEGRAL_ERR_VC_LOW = 4,            /* |v_c| < v_c_min, bound (17): thrust direction undefined */
  AMCG32_HANGING_INTEGRAL_ERR_OUTPUT_NOT_FINITE = 5, /* the control itself overflowed */
  AMCG32_HANGING_INTEGRAL_ERR_VC_DOWN = 6,           /* v_c points down (|theta_c| >= pi/2): (18) would flip the attitude */
  AMCG32_HANGING_INTEGRAL_ERR_EULER_SINGULAR = 7,     /* |cos pitch| < AMCG32_HANGING_INTEGRAL_MIN_COS_PITCH: ZYX Euler rates undefined */
  AMCG32_HANGING_INTEGRAL_ERR_BAD_STEP = 8            /* dt negative or not finite */
};

/* Plant parameters (Table 2), the controller's gains and the limits. */
typedef struct {
  amcg32_hanging_integral_real M;
  amcg32_hanging_integral_real J_xx;
  amcg32_hanging_integral_real J_xy;
  amcg32_hanging_integral_real J_xz;
  amcg32_hanging_integral_real J_yy;
  amcg32_hanging_integral_real J_yz;
  amcg32_hanging_integral_real J_zz;
  amcg32_hanging_integral_real m;
  amcg32_hanging_integral_real p_b_x;
  amcg32_hanging_integral_real p_b_y;
  amcg32_hanging_integral_real p_b_z;
  amcg32_hanging_integral_real l1;
  amcg32_hanging_integral_real l2;
  amcg32_hanging_integral_real l3;
  amcg32_hanging_integral_real g;
  amcg32_hanging_integral_real k1_star;
  amcg32_hanging_integral_real k2_star;
  amcg32_hanging_integral_real lambda1_star;
  amcg32_hanging_integral_real lambda2_star;
  amcg32_hanging_integral_real eps_bar;
  amcg32_hanging_integral_real eps;
  amcg32_hanging_integral_real k_P;
  amcg32_hanging_integral_real k_D;
  amcg32_hanging_integral_real k_I;
  amcg32_hanging_integral_real xi_max;
  amcg32_hanging_integral_real T_max;
  amcg32_hanging_integral_real K_Q;
  amcg32_hanging_integral_real v_c_min;
} amcg32_hanging_integral_params;

/* X-macro over the fields of amcg32_hanging_integral_params, in order: X(M) X(J_xx) ... (to fill them from a table). */
#define AMCG32_HANGING_INTEGRAL_PARAMS_FIELDS(X) X(M) X(J_xx) X(J_xy) X(J_xz) X(J_yy) X(J_yz) X(J_zz) X(m) X(p_b_x) X(p_b_y) X(p_b_z) X(l1) X(l2) X(l3) X(g) X(k1_star) X(k2_star) X(lambda1_star) X(lambda2_star) X(eps_bar) X(eps) X(k_P) X(k_D) X(k_I) X(xi_max) X(T_max) X(K_Q) X(v_c_min)

/* The values of scenarios/hanging.toml and the declared gains. */
void amcg32_hanging_integral_params_default(amcg32_hanging_integral_params *p);
/* The SHA-256 of the scenario file those values come from: a unit written from another version
 * of the file is stale. */
#define AMCG32_HANGING_INTEGRAL_SCENARIO_SHA256 "e60aa5c320a112b7c265d0140c1fd5288de4fc422ee577b0653fdf0df1c7eec5"

/* AMCG32_HANGING_INTEGRAL_OK, or AMCG32_HANGING_INTEGRAL_ERR_BAD_PARAMS when a parameter is unusable. */
int amcg32_hanging_integral_params_check(const amcg32_hanging_integral_params *p);

/* The controller's states: xi_x [m s], xi_y [m s], xi_z [m s], each kept in [-limit, limit] (xi_max) by anti-windup.
 * The caller owns them: amcg32_hanging_integral_state_reset before the first step (and after any safe output it
 * does not want integrated on). Each successful step advances them by dt, the time to the next
 * step (the control period): c <- clip(c + dt c_dot). A step that fails leaves them as they were. */
#define AMCG32_HANGING_INTEGRAL_N_CONTROLLER_STATE 3
typedef struct {
  amcg32_hanging_integral_real c[3];
} amcg32_hanging_integral_state;

/* Every state to zero. */
void amcg32_hanging_integral_state_reset(amcg32_hanging_integral_state *s);

/* One controller evaluation; returns AMCG32_HANGING_INTEGRAL_OK or an error code (u then holds the safe output, the states are kept). */
int amcg32_hanging_integral_controller_step(const amcg32_hanging_integral_params *p, amcg32_hanging_integral_state *s, const amcg32_hanging_integral_real x[18], const amcg32_hanging_integral_real r[13], amcg32_hanging_integral_real dt, amcg32_hanging_integral_real u[7]);

/* The same, also writing the diagnostics: p_e (3), p_e_dot (3), cond J, |v_c|, theta_c (3). */
int amcg32_hanging_integral_controller_step_diagnostics(const amcg32_hanging_integral_params *p, amcg32_hanging_integral_state *s, const amcg32_hanging_integral_real x[18], const amcg32_hanging_integral_real r[13],
                                   amcg32_hanging_integral_real dt, amcg32_hanging_integral_real u[7], amcg32_hanging_integral_real diagnostics[11]);

/* Euler rates for the state from the gyros' body rates: theta_dot = Omega(theta)^-1 omega, the
 * inverse of omega = Omega(theta) theta_dot of (4c) (S(omega) = R^T R_dot), generated from the
 * model's own Omega. Returns AMCG32_HANGING_INTEGRAL_OK, AMCG32_HANGING_INTEGRAL_ERR_INPUT_NOT_FINITE, or AMCG32_HANGING_INTEGRAL_ERR_EULER_SINGULAR
 * when |cos pitch| < AMCG32_HANGING_INTEGRAL_MIN_COS_PITCH (theta_dot is then zero). */
#define AMCG32_HANGING_INTEGRAL_MIN_COS_PITCH 0.001f
int amcg32_hanging_integral_theta_dot_from_body_rates(const amcg32_hanging_integral_real theta[3], const amcg32_hanging_integral_real omega[3], amcg32_hanging_integral_real theta_dot[3]);

/* A short name for an error code. */
const char *amcg32_hanging_integral_error_name(int code);

#ifdef __cplusplus
}
#endif

#endif
