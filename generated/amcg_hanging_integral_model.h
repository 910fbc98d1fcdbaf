/*
 * aerialmanip-cg runtime core: plant, controller, closed loop (double), arm 'hanging', controller 'integral'.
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
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   signals: 103
 *   control_quadratic: 389
 *   cl_rhs_quadratic: 1033
 *   cl_rk4_quadratic: 3920
 *   cl_rk4_sampled_quadratic: 2761
 *   truth_paper_rk4_quadratic: 4865
 *   truth_paper_rk4_sampled_quadratic: 3240
 *   truth_links_rk4_quadratic: 10814
 *   truth_links_rk4_sampled_quadratic: 9189
 *   closed_loop_quadratic: 750
 *   cl_jacobian_quadratic: 8440
 *   control_quintic: 437
 *   cl_rhs_quintic: 1081
 *   cl_rk4_quintic: 4112
 *   cl_rk4_sampled_quintic: 2809
 *   truth_paper_rk4_quintic: 5057
 *   truth_paper_rk4_sampled_quintic: 3288
 *   truth_links_rk4_quintic: 11006
 *   truth_links_rk4_sampled_quintic: 9237
 *   closed_loop_quintic: 798
 *   cl_jacobian_quintic: 9112
 */

#ifndef AMCG_HANGING_INTEGRAL_MODEL_H
#define AMCG_HANGING_INTEGRAL_MODEL_H

#ifdef __cplusplus
extern "C" {
#endif

#include "amcg_model.h"

/* Controller 'integral' (derive/controllers/integral.py): its gains and states, by name. */
#define AMCG_HANGING_INTEGRAL_N_GAINS 10
#define AMCG_HANGING_INTEGRAL_GAINS_k1_star 0
#define AMCG_HANGING_INTEGRAL_GAINS_k2_star 1
#define AMCG_HANGING_INTEGRAL_GAINS_lambda1_star 2
#define AMCG_HANGING_INTEGRAL_GAINS_lambda2_star 3
#define AMCG_HANGING_INTEGRAL_GAINS_eps_bar 4
#define AMCG_HANGING_INTEGRAL_GAINS_eps 5
#define AMCG_HANGING_INTEGRAL_GAINS_k_P 6
#define AMCG_HANGING_INTEGRAL_GAINS_k_D 7
#define AMCG_HANGING_INTEGRAL_GAINS_k_I 8
#define AMCG_HANGING_INTEGRAL_GAINS_xi_max 9
#define AMCG_HANGING_INTEGRAL_N_CLOSED_LOOP_PARAMS 128
#define AMCG_HANGING_INTEGRAL_N_CONTROLLER_STATE 3
#define AMCG_HANGING_INTEGRAL_CONTROLLER_STATE_xi_x 0
#define AMCG_HANGING_INTEGRAL_CONTROLLER_STATE_xi_y 1
#define AMCG_HANGING_INTEGRAL_CONTROLLER_STATE_xi_z 2

/* Reference r(t) and the paper's wind w(t) from the closed-loop parameter vector (for external loops). */
void amcg_hanging_integral_signals(const double t[1], const double params[128], double r[13], double w[9]);
/* Controller 'integral' with the quadratic saturation: u, the diagnostics and the rate of its states c. */
void amcg_hanging_integral_control_quadratic(const double x[18], const double c[3], const double r[13], const double gains[10], const double plant[15], const double limits[3], double u[7], double diagnostics[11], double c_dot[3]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_hanging_integral_cl_rhs_quadratic(const double t[1], const double x[21], const double params[128], double x_dot[21], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_hanging_integral_cl_rk4_quadratic(const double t[1], const double h[1], const double x[21], const double params[128], double x_next[21], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_hanging_integral_cl_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[21], const double params[128], double x_next[21], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop on the truth plant (paper arm, rotors): signals at the start. */
void amcg_hanging_integral_truth_paper_rk4_quadratic(const double t[1], const double h[1], const double x[25], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (paper arm, rotors), the control from the measurement y, held. */
void amcg_hanging_integral_truth_paper_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[25], const double y[18], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step of the closed loop on the truth plant (links arm, rotors): signals at the start. */
void amcg_hanging_integral_truth_links_rk4_quadratic(const double t[1], const double h[1], const double x[25], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (links arm, rotors), the control from the measurement y, held. */
void amcg_hanging_integral_truth_links_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[25], const double y[18], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_hanging_integral_closed_loop_quadratic(const double x[21], const double r[13], const double w[9], const double plant[15], const double gains[10], const double limits[3], double x_dot[21], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 21x21). */
void amcg_hanging_integral_cl_jacobian_quadratic(const double x[21], const double r[13], const double w[9], const double plant[15], const double gains[10], const double limits[3], double A[441]);
/* Controller 'integral' with the quintic saturation: u, the diagnostics and the rate of its states c. */
void amcg_hanging_integral_control_quintic(const double x[18], const double c[3], const double r[13], const double gains[10], const double plant[15], const double limits[3], double u[7], double diagnostics[11], double c_dot[3]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_hanging_integral_cl_rhs_quintic(const double t[1], const double x[21], const double params[128], double x_dot[21], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_hanging_integral_cl_rk4_quintic(const double t[1], const double h[1], const double x[21], const double params[128], double x_next[21], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_hanging_integral_cl_rk4_sampled_quintic(const double t[1], const double h[1], const double x[21], const double params[128], double x_next[21], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop on the truth plant (paper arm, rotors): signals at the start. */
void amcg_hanging_integral_truth_paper_rk4_quintic(const double t[1], const double h[1], const double x[25], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (paper arm, rotors), the control from the measurement y, held. */
void amcg_hanging_integral_truth_paper_rk4_sampled_quintic(const double t[1], const double h[1], const double x[25], const double y[18], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step of the closed loop on the truth plant (links arm, rotors): signals at the start. */
void amcg_hanging_integral_truth_links_rk4_quintic(const double t[1], const double h[1], const double x[25], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (links arm, rotors), the control from the measurement y, held. */
void amcg_hanging_integral_truth_links_rk4_sampled_quintic(const double t[1], const double h[1], const double x[25], const double y[18], const double params[128], double x_next[25], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_hanging_integral_closed_loop_quintic(const double x[21], const double r[13], const double w[9], const double plant[15], const double gains[10], const double limits[3], double x_dot[21], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 21x21). */
void amcg_hanging_integral_cl_jacobian_quintic(const double x[21], const double r[13], const double w[9], const double plant[15], const double gains[10], const double limits[3], double A[441]);

extern const amcg_function amcg_hanging_integral_functions[];
extern const int amcg_hanging_integral_n_functions;

#ifdef __cplusplus
}
#endif

#endif
