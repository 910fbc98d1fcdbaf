/*
 * aerialmanip-cg runtime core: plant, controller, closed loop (double), arm 'hanging'.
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
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   plant_rhs: 472
 *   euler_rates: 19
 *   drawing: 126
 *   arm: 89
 *   reference_derivatives: 105
 *   link_plant_rhs: 1690
 *   rotor_mixer: 181
 *   truth_plant_rhs: 1935
 *   saturation_quadratic: 19
 *   saturation_quintic: 28
 *   signals: 103
 *   control_quadratic: 376
 *   cl_rhs_quadratic: 993
 *   cl_rk4_quadratic: 3718
 *   cl_rk4_sampled_quadratic: 2736
 *   truth_paper_rk4_quadratic: 4663
 *   truth_paper_rk4_sampled_quadratic: 3215
 *   truth_links_rk4_quadratic: 10612
 *   truth_links_rk4_sampled_quadratic: 9164
 *   closed_loop_quadratic: 710
 *   cl_jacobian_quadratic: 5983
 *   control_quintic: 424
 *   cl_rhs_quintic: 1041
 *   cl_rk4_quintic: 3910
 *   cl_rk4_sampled_quintic: 2784
 *   truth_paper_rk4_quintic: 4855
 *   truth_paper_rk4_sampled_quintic: 3263
 *   truth_links_rk4_quintic: 10804
 *   truth_links_rk4_sampled_quintic: 9212
 *   closed_loop_quintic: 758
 *   cl_jacobian_quintic: 6379
 */

#ifndef AMCG_HANGING_MODEL_H
#define AMCG_HANGING_MODEL_H

#ifdef __cplusplus
extern "C" {
#endif

#include "amcg_model.h"

/* Controller 'paper' (derive/controllers/paper.py): its gains and states, by name. */
#define AMCG_HANGING_N_GAINS 8
#define AMCG_HANGING_GAINS_k1_star 0
#define AMCG_HANGING_GAINS_k2_star 1
#define AMCG_HANGING_GAINS_lambda1_star 2
#define AMCG_HANGING_GAINS_lambda2_star 3
#define AMCG_HANGING_GAINS_eps_bar 4
#define AMCG_HANGING_GAINS_eps 5
#define AMCG_HANGING_GAINS_k_P 6
#define AMCG_HANGING_GAINS_k_D 7
#define AMCG_HANGING_N_CLOSED_LOOP_PARAMS 126
#define AMCG_HANGING_N_CONTROLLER_STATE 0

/* Model (4) as derived: x_dot = f(x, u, w); health = (cond J, |cos pitch|). */
void amcg_hanging_plant_rhs(const double x[18], const double u[7], const double w[9], const double plant[15], double x_dot[18], double health[2]);
/* theta_dot = Omega(theta)^-1 omega, omega in the body frame (4c). */
void amcg_hanging_euler_rates(const double theta[3], const double omega[3], double theta_dot[3], double cos_pitch[1]);
/* For figures: the arm's base, shoulder, elbow and end-effector (inertial), R(theta). */
void amcg_hanging_drawing(const double x[18], const double plant[15], double points[12], double R[9]);
/* Arm kinematics: f_kin(q), J(q) (column-major), cond J = sigma_max / sigma_min. */
void amcg_hanging_arm(const double q[3], const double plant[15], double f_kin[3], double J[9], double cond_J[1]);
/* The end-effector reference p_e*(t) and its derivatives up to the third (Assumption 3.1). */
void amcg_hanging_reference_derivatives(const double t[1], const double reference[25], double p[3], double v[3], double a[3], double jerk[3]);
/* The simulated plant with massive links (derive/links.py) in still air: x_dot = f(x, u, w, plant, links). */
void amcg_hanging_link_plant_rhs(const double x[18], const double u[7], const double w[9], const double plant[15], const double links[30], double x_dot[18]);
/* The mixer: rotor thrust commands for (T, tau) = u[3:7], and 1 where it saturated. */
void amcg_hanging_rotor_mixer(const double u[7], const double rotors[7], double command[4], double saturated[1]);
/* The whole simulated plant, links and rotors, on (state, rotor thrusts) for the command u. */
void amcg_hanging_truth_plant_rhs(const double x[22], const double u[7], const double w[9], const double plant[15], const double links[30], const double rotors[7], double x_dot[22], double command[4], double saturated[1]);
/* The quadratic saturation function and its derivative. */
void amcg_hanging_saturation_quadratic(const double s[1], double sigma[1], double slope[1]);
/* The quintic saturation function and its derivative. */
void amcg_hanging_saturation_quintic(const double s[1], double sigma[1], double slope[1]);
/* Reference r(t) and the paper's wind w(t) from the closed-loop parameter vector (for external loops). */
void amcg_hanging_signals(const double t[1], const double params[126], double r[13], double w[9]);
/* Controller 'paper' with the quadratic saturation. */
void amcg_hanging_control_quadratic(const double x[18], const double r[13], const double gains[8], const double plant[15], const double limits[3], double u[7], double diagnostics[11]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_hanging_cl_rhs_quadratic(const double t[1], const double x[18], const double params[126], double x_dot[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_hanging_cl_rk4_quadratic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_hanging_cl_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop on the truth plant (paper arm, rotors): signals at the start. */
void amcg_hanging_truth_paper_rk4_quadratic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (paper arm, rotors), the control from the measurement y, held. */
void amcg_hanging_truth_paper_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step of the closed loop on the truth plant (links arm, rotors): signals at the start. */
void amcg_hanging_truth_links_rk4_quadratic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (links arm, rotors), the control from the measurement y, held. */
void amcg_hanging_truth_links_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_hanging_closed_loop_quadratic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double x_dot[18], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 18x18). */
void amcg_hanging_cl_jacobian_quadratic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double A[324]);
/* Controller 'paper' with the quintic saturation. */
void amcg_hanging_control_quintic(const double x[18], const double r[13], const double gains[8], const double plant[15], const double limits[3], double u[7], double diagnostics[11]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_hanging_cl_rhs_quintic(const double t[1], const double x[18], const double params[126], double x_dot[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_hanging_cl_rk4_quintic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_hanging_cl_rk4_sampled_quintic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop on the truth plant (paper arm, rotors): signals at the start. */
void amcg_hanging_truth_paper_rk4_quintic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (paper arm, rotors), the control from the measurement y, held. */
void amcg_hanging_truth_paper_rk4_sampled_quintic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step of the closed loop on the truth plant (links arm, rotors): signals at the start. */
void amcg_hanging_truth_links_rk4_quintic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (links arm, rotors), the control from the measurement y, held. */
void amcg_hanging_truth_links_rk4_sampled_quintic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_hanging_closed_loop_quintic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double x_dot[18], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 18x18). */
void amcg_hanging_cl_jacobian_quintic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double A[324]);

extern const amcg_function amcg_hanging_functions[];
extern const int amcg_hanging_n_functions;

#ifdef __cplusplus
}
#endif

#endif
