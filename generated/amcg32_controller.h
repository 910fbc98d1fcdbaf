/*
 * aerialmanip-cg firmware controller unit.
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
 *   arms/paper.toml
 *   scenarios/default.toml (params_default)
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: float.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   control_quadratic: 374
 *   euler_rates: 19
 */

#ifndef AMCG32_CONTROLLER_H
#define AMCG32_CONTROLLER_H

#ifdef __cplusplus
extern "C" {
#endif

/* Firmware controller "paper": Mimmo et al. (2020), (6)-(25): nested saturations, no integral action; saturation "quadratic".
 *
 * C99, libm only: no heap, no static mutable state, reentrant. SI units; inertial frame z up,
 * gravity -g e3; body thrust along +e3; theta = (roll, pitch, yaw) ZYX, R = Rz Ry Rx.
 *
 * x[18] = p (3), theta (3), q (3), p_dot (3), theta_dot (3), q_dot (3)   [m, rad, m/s, rad/s]
 * r[13] = p_e* (3), p_e*' (3), p_e*'' (3), p* (3), psi*                   [m, m/s, m/s^2, m, rad]
 * u[7]  = tau_q (3) joint torques [N m], T thrust [N], tau (3) body torques [N m]
 *
 * amcg32_controller_step returns AMCG32_OK (0), or an error code; on error u holds the safe output:
 * tau_q = 0, tau = 0, T = min((M + m) g, T_max) (level hover thrust), never NaN or inf.
 * x, r, u, diagnostics and the parameters must not overlap one another (restrict pointers inside).
 * Compile without -ffast-math: the checks need IEEE NaN and infinity (an #error says so).
 */

typedef float amcg32_real;

#define AMCG32_N_STATE 18
#define AMCG32_N_REFERENCE 13
#define AMCG32_N_INPUT 7
#define AMCG32_N_DIAGNOSTICS 11
/* Scalar temporaries of the controller evaluation (all on the stack, no work array). */
#define AMCG32_CONTROLLER_N_TEMPORARIES 52
#define AMCG32_CONTROLLER_OPERATIONS 374

enum {
  AMCG32_OK = 0,
  AMCG32_ERR_INPUT_NOT_FINITE = 1,  /* a NaN or infinity in x or r */
  AMCG32_ERR_BAD_PARAMS = 2,        /* a parameter not finite, or not positive where it must be (not v_c_min) */
  AMCG32_ERR_OUTSIDE_Q = 3,         /* cond J(q) > K_Q, set Q (5), or J singular */
  AMCG32_ERR_VC_LOW = 4,            /* |v_c| < v_c_min, bound (17): thrust direction undefined */
  AMCG32_ERR_OUTPUT_NOT_FINITE = 5, /* the control itself overflowed */
  AMCG32_ERR_VC_DOWN = 6,           /* v_c points down (|theta_c| >= pi/2): (18) would flip the attitude */
  AMCG32_ERR_EULER_SINGULAR = 7     /* |cos pitch| < AMCG32_MIN_COS_PITCH: ZYX Euler rates undefined */
};

/* Plant parameters (Table 2), the controller's gains and the limits. */
typedef struct {
  amcg32_real M;
  amcg32_real J_xx;
  amcg32_real J_xy;
  amcg32_real J_xz;
  amcg32_real J_yy;
  amcg32_real J_yz;
  amcg32_real J_zz;
  amcg32_real m;
  amcg32_real p_b_x;
  amcg32_real p_b_y;
  amcg32_real p_b_z;
  amcg32_real l1;
  amcg32_real l2;
  amcg32_real l3;
  amcg32_real g;
  amcg32_real k1_star;
  amcg32_real k2_star;
  amcg32_real lambda1_star;
  amcg32_real lambda2_star;
  amcg32_real eps_bar;
  amcg32_real eps;
  amcg32_real k_P;
  amcg32_real k_D;
  amcg32_real T_max;
  amcg32_real K_Q;
  amcg32_real v_c_min;
} amcg32_params;

/* X-macro over the fields of amcg32_params, in order: X(M) X(J_xx) ... (to fill them from a table). */
#define AMCG32_PARAMS_FIELDS(X) X(M) X(J_xx) X(J_xy) X(J_xz) X(J_yy) X(J_yz) X(J_zz) X(m) X(p_b_x) X(p_b_y) X(p_b_z) X(l1) X(l2) X(l3) X(g) X(k1_star) X(k2_star) X(lambda1_star) X(lambda2_star) X(eps_bar) X(eps) X(k_P) X(k_D) X(T_max) X(K_Q) X(v_c_min)

/* The values of scenarios/default.toml. */
void amcg32_params_default(amcg32_params *p);
/* The SHA-256 of the scenario file those values come from: a unit written from another version
 * of the file is stale. */
#define AMCG32_SCENARIO_SHA256 "c0fed10b984b37b72c77ffc5da0644ca0ea622041cd82c0a686da0c038b2d88e"

/* AMCG32_OK, or AMCG32_ERR_BAD_PARAMS when a parameter is unusable. */
int amcg32_params_check(const amcg32_params *p);

/* One controller evaluation; returns AMCG32_OK or an error code (u then holds the safe output). */
int amcg32_controller_step(const amcg32_params *p, const amcg32_real x[18], const amcg32_real r[13], amcg32_real u[7]);

/* The same, also writing the diagnostics: p_e (3), p_e_dot (3), cond J, |v_c|, theta_c (3). */
int amcg32_controller_step_diagnostics(const amcg32_params *p, const amcg32_real x[18], const amcg32_real r[13],
                                   amcg32_real u[7], amcg32_real diagnostics[11]);

/* Euler rates for the state from the gyros' body rates: theta_dot = Omega(theta)^-1 omega, the
 * inverse of omega = Omega(theta) theta_dot of (4c) (S(omega) = R^T R_dot), generated from the
 * model's own Omega. Returns AMCG32_OK, AMCG32_ERR_INPUT_NOT_FINITE, or AMCG32_ERR_EULER_SINGULAR
 * when |cos pitch| < AMCG32_MIN_COS_PITCH (theta_dot is then zero). */
#define AMCG32_MIN_COS_PITCH 0.001f
int amcg32_theta_dot_from_body_rates(const amcg32_real theta[3], const amcg32_real omega[3], amcg32_real theta_dot[3]);

/* A short name for an error code. */
const char *amcg32_error_name(int code);

#ifdef __cplusplus
}
#endif

#endif
