/*
 * aerialmanip-cg runtime core: plant, controller, closed loop (double).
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
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   plant_rhs: 470
 *   euler_rates: 19
 *   drawing: 116
 *   arm: 88
 *   reference_derivatives: 105
 *   link_plant_rhs: 1686
 *   rotor_mixer: 181
 *   truth_plant_rhs: 1931
 *   saturation_quadratic: 19
 *   saturation_quintic: 28
 *   signals: 103
 *   control_quadratic: 374
 *   cl_rhs_quadratic: 991
 *   cl_rk4_quadratic: 3704
 *   cl_rk4_sampled_quadratic: 2725
 *   truth_paper_rk4_quadratic: 4649
 *   truth_paper_rk4_sampled_quadratic: 3204
 *   truth_links_rk4_quadratic: 10576
 *   truth_links_rk4_sampled_quadratic: 9131
 *   closed_loop_quadratic: 708
 *   cl_jacobian_quadratic: 5985
 *   control_quintic: 422
 *   cl_rhs_quintic: 1039
 *   cl_rk4_quintic: 3896
 *   cl_rk4_sampled_quintic: 2773
 *   truth_paper_rk4_quintic: 4841
 *   truth_paper_rk4_sampled_quintic: 3252
 *   truth_links_rk4_quintic: 10768
 *   truth_links_rk4_sampled_quintic: 9179
 *   closed_loop_quintic: 756
 *   cl_jacobian_quintic: 6381
 */

#ifndef AMCG_MODEL_H
#define AMCG_MODEL_H

#ifdef __cplusplus
extern "C" {
#endif

/* Vector layouts (derive/layout.py), by name. */
#define AMCG_N_STATE 18
#define AMCG_STATE_p_x 0
#define AMCG_STATE_p_y 1
#define AMCG_STATE_p_z 2
#define AMCG_STATE_phi 3
#define AMCG_STATE_theta 4
#define AMCG_STATE_psi 5
#define AMCG_STATE_q1 6
#define AMCG_STATE_q2 7
#define AMCG_STATE_q3 8
#define AMCG_STATE_p_x_dot 9
#define AMCG_STATE_p_y_dot 10
#define AMCG_STATE_p_z_dot 11
#define AMCG_STATE_phi_dot 12
#define AMCG_STATE_theta_dot 13
#define AMCG_STATE_psi_dot 14
#define AMCG_STATE_q1_dot 15
#define AMCG_STATE_q2_dot 16
#define AMCG_STATE_q3_dot 17
#define AMCG_N_INPUT 7
#define AMCG_INPUT_tau_q1 0
#define AMCG_INPUT_tau_q2 1
#define AMCG_INPUT_tau_q3 2
#define AMCG_INPUT_T 3
#define AMCG_INPUT_tau_x 4
#define AMCG_INPUT_tau_y 5
#define AMCG_INPUT_tau_z 6
#define AMCG_N_DISTURBANCE 9
#define AMCG_DISTURBANCE_d_x 0
#define AMCG_DISTURBANCE_d_y 1
#define AMCG_DISTURBANCE_d_z 2
#define AMCG_DISTURBANCE_d_e_x 3
#define AMCG_DISTURBANCE_d_e_y 4
#define AMCG_DISTURBANCE_d_e_z 5
#define AMCG_DISTURBANCE_d_omega_x 6
#define AMCG_DISTURBANCE_d_omega_y 7
#define AMCG_DISTURBANCE_d_omega_z 8
#define AMCG_N_REFERENCE 13
#define AMCG_REFERENCE_p_e_ref_x 0
#define AMCG_REFERENCE_p_e_ref_y 1
#define AMCG_REFERENCE_p_e_ref_z 2
#define AMCG_REFERENCE_p_e_ref_dot_x 3
#define AMCG_REFERENCE_p_e_ref_dot_y 4
#define AMCG_REFERENCE_p_e_ref_dot_z 5
#define AMCG_REFERENCE_p_e_ref_ddot_x 6
#define AMCG_REFERENCE_p_e_ref_ddot_y 7
#define AMCG_REFERENCE_p_e_ref_ddot_z 8
#define AMCG_REFERENCE_p_ref_x 9
#define AMCG_REFERENCE_p_ref_y 10
#define AMCG_REFERENCE_p_ref_z 11
#define AMCG_REFERENCE_psi_ref 12
#define AMCG_N_PLANT 15
#define AMCG_PLANT_M 0
#define AMCG_PLANT_J_xx 1
#define AMCG_PLANT_J_xy 2
#define AMCG_PLANT_J_xz 3
#define AMCG_PLANT_J_yy 4
#define AMCG_PLANT_J_yz 5
#define AMCG_PLANT_J_zz 6
#define AMCG_PLANT_m 7
#define AMCG_PLANT_p_b_x 8
#define AMCG_PLANT_p_b_y 9
#define AMCG_PLANT_p_b_z 10
#define AMCG_PLANT_l1 11
#define AMCG_PLANT_l2 12
#define AMCG_PLANT_l3 13
#define AMCG_PLANT_g 14
#define AMCG_N_LIMITS 3
#define AMCG_LIMITS_T_max 0
#define AMCG_LIMITS_K_Q 1
#define AMCG_LIMITS_v_c_min 2
#define AMCG_N_REFERENCE_PARAMS 25
#define AMCG_REFERENCE_PARAMS_p_e0_x 0
#define AMCG_REFERENCE_PARAMS_p_e0_y 1
#define AMCG_REFERENCE_PARAMS_p_e0_z 2
#define AMCG_REFERENCE_PARAMS_amp_x0 3
#define AMCG_REFERENCE_PARAMS_freq_x0 4
#define AMCG_REFERENCE_PARAMS_phase_x0 5
#define AMCG_REFERENCE_PARAMS_amp_x1 6
#define AMCG_REFERENCE_PARAMS_freq_x1 7
#define AMCG_REFERENCE_PARAMS_phase_x1 8
#define AMCG_REFERENCE_PARAMS_amp_y0 9
#define AMCG_REFERENCE_PARAMS_freq_y0 10
#define AMCG_REFERENCE_PARAMS_phase_y0 11
#define AMCG_REFERENCE_PARAMS_amp_y1 12
#define AMCG_REFERENCE_PARAMS_freq_y1 13
#define AMCG_REFERENCE_PARAMS_phase_y1 14
#define AMCG_REFERENCE_PARAMS_amp_z0 15
#define AMCG_REFERENCE_PARAMS_freq_z0 16
#define AMCG_REFERENCE_PARAMS_phase_z0 17
#define AMCG_REFERENCE_PARAMS_amp_z1 18
#define AMCG_REFERENCE_PARAMS_freq_z1 19
#define AMCG_REFERENCE_PARAMS_phase_z1 20
#define AMCG_REFERENCE_PARAMS_p_ref_x 21
#define AMCG_REFERENCE_PARAMS_p_ref_y 22
#define AMCG_REFERENCE_PARAMS_p_ref_z 23
#define AMCG_REFERENCE_PARAMS_psi_ref 24
#define AMCG_N_WIND 13
#define AMCG_WIND_s0 0
#define AMCG_WIND_s1 1
#define AMCG_WIND_f_s 2
#define AMCG_WIND_chi0 3
#define AMCG_WIND_chi1 4
#define AMCG_WIND_f_chi 5
#define AMCG_WIND_force_uav 6
#define AMCG_WIND_force_ee 7
#define AMCG_WIND_torque 8
#define AMCG_WIND_air 9
#define AMCG_WIND_air_x 10
#define AMCG_WIND_air_y 11
#define AMCG_WIND_air_z 12
#define AMCG_N_LINKS 30
#define AMCG_LINKS_m_1 0
#define AMCG_LINKS_m_2 1
#define AMCG_LINKS_m_3 2
#define AMCG_LINKS_c_1_x 3
#define AMCG_LINKS_c_1_y 4
#define AMCG_LINKS_c_1_z 5
#define AMCG_LINKS_c_2_x 6
#define AMCG_LINKS_c_2_y 7
#define AMCG_LINKS_c_2_z 8
#define AMCG_LINKS_c_3_x 9
#define AMCG_LINKS_c_3_y 10
#define AMCG_LINKS_c_3_z 11
#define AMCG_LINKS_I_1_xx 12
#define AMCG_LINKS_I_1_yy 13
#define AMCG_LINKS_I_1_zz 14
#define AMCG_LINKS_I_1_xy 15
#define AMCG_LINKS_I_1_xz 16
#define AMCG_LINKS_I_1_yz 17
#define AMCG_LINKS_I_2_xx 18
#define AMCG_LINKS_I_2_yy 19
#define AMCG_LINKS_I_2_zz 20
#define AMCG_LINKS_I_2_xy 21
#define AMCG_LINKS_I_2_xz 22
#define AMCG_LINKS_I_2_yz 23
#define AMCG_LINKS_I_3_xx 24
#define AMCG_LINKS_I_3_yy 25
#define AMCG_LINKS_I_3_zz 26
#define AMCG_LINKS_I_3_xy 27
#define AMCG_LINKS_I_3_xz 28
#define AMCG_LINKS_I_3_yz 29
#define AMCG_N_ROTORS 7
#define AMCG_ROTORS_enabled 0
#define AMCG_ROTORS_azimuth 1
#define AMCG_ROTORS_arm_length 2
#define AMCG_ROTORS_torque_per_thrust 3
#define AMCG_ROTORS_f_min 4
#define AMCG_ROTORS_f_max 5
#define AMCG_ROTORS_time_constant 6
#define AMCG_N_DRAG 10
#define AMCG_DRAG_rotor_x 0
#define AMCG_DRAG_rotor_y 1
#define AMCG_DRAG_rotor_z 2
#define AMCG_DRAG_body_x 3
#define AMCG_DRAG_body_y 4
#define AMCG_DRAG_body_z 5
#define AMCG_DRAG_ee 6
#define AMCG_DRAG_link_1 7
#define AMCG_DRAG_link_2 8
#define AMCG_DRAG_link_3 9
#define AMCG_N_ROTOR_STATE 4
#define AMCG_ROTOR_STATE_f_1 0
#define AMCG_ROTOR_STATE_f_2 1
#define AMCG_ROTOR_STATE_f_3 2
#define AMCG_ROTOR_STATE_f_4 3
#define AMCG_N_TRUTH_STATE 22
#define AMCG_TRUTH_STATE_p_x 0
#define AMCG_TRUTH_STATE_p_y 1
#define AMCG_TRUTH_STATE_p_z 2
#define AMCG_TRUTH_STATE_phi 3
#define AMCG_TRUTH_STATE_theta 4
#define AMCG_TRUTH_STATE_psi 5
#define AMCG_TRUTH_STATE_q1 6
#define AMCG_TRUTH_STATE_q2 7
#define AMCG_TRUTH_STATE_q3 8
#define AMCG_TRUTH_STATE_p_x_dot 9
#define AMCG_TRUTH_STATE_p_y_dot 10
#define AMCG_TRUTH_STATE_p_z_dot 11
#define AMCG_TRUTH_STATE_phi_dot 12
#define AMCG_TRUTH_STATE_theta_dot 13
#define AMCG_TRUTH_STATE_psi_dot 14
#define AMCG_TRUTH_STATE_q1_dot 15
#define AMCG_TRUTH_STATE_q2_dot 16
#define AMCG_TRUTH_STATE_q3_dot 17
#define AMCG_TRUTH_STATE_f_1 18
#define AMCG_TRUTH_STATE_f_2 19
#define AMCG_TRUTH_STATE_f_3 20
#define AMCG_TRUTH_STATE_f_4 21
#define AMCG_N_DIAGNOSTICS 11
#define AMCG_DIAGNOSTICS_p_e_x 0
#define AMCG_DIAGNOSTICS_p_e_y 1
#define AMCG_DIAGNOSTICS_p_e_z 2
#define AMCG_DIAGNOSTICS_p_e_dot_x 3
#define AMCG_DIAGNOSTICS_p_e_dot_y 4
#define AMCG_DIAGNOSTICS_p_e_dot_z 5
#define AMCG_DIAGNOSTICS_cond_J 6
#define AMCG_DIAGNOSTICS_v_c_norm 7
#define AMCG_DIAGNOSTICS_phi_c 8
#define AMCG_DIAGNOSTICS_theta_c 9
#define AMCG_DIAGNOSTICS_psi_c 10
#define AMCG_CLOSED_LOOP_PLANT_OFFSET 0
#define AMCG_CLOSED_LOOP_MODEL_OFFSET 15
#define AMCG_CLOSED_LOOP_LIMITS_OFFSET 30
#define AMCG_CLOSED_LOOP_REFERENCE_PARAMS_OFFSET 33
#define AMCG_CLOSED_LOOP_WIND_OFFSET 58
#define AMCG_CLOSED_LOOP_LINKS_OFFSET 71
#define AMCG_CLOSED_LOOP_ROTORS_OFFSET 101
#define AMCG_CLOSED_LOOP_DRAG_OFFSET 108
/* The gains, each controller's, follow the blocks above. */
#define AMCG_CLOSED_LOOP_GAINS_OFFSET 118

/* Controller 'paper' (derive/controllers/paper.py): its gains and states, by name. */
#define AMCG_N_GAINS 8
#define AMCG_GAINS_k1_star 0
#define AMCG_GAINS_k2_star 1
#define AMCG_GAINS_lambda1_star 2
#define AMCG_GAINS_lambda2_star 3
#define AMCG_GAINS_eps_bar 4
#define AMCG_GAINS_eps 5
#define AMCG_GAINS_k_P 6
#define AMCG_GAINS_k_D 7
#define AMCG_N_CLOSED_LOOP_PARAMS 126
#define AMCG_N_CONTROLLER_STATE 0

/* Model (4) as derived: x_dot = f(x, u, w); health = (cond J, |cos pitch|). */
void amcg_plant_rhs(const double x[18], const double u[7], const double w[9], const double plant[15], double x_dot[18], double health[2]);
/* theta_dot = Omega(theta)^-1 omega, omega in the body frame (4c). */
void amcg_euler_rates(const double theta[3], const double omega[3], double theta_dot[3], double cos_pitch[1]);
/* For figures: the arm's base, shoulder, elbow and end-effector (inertial), R(theta). */
void amcg_drawing(const double x[18], const double plant[15], double points[12], double R[9]);
/* Arm kinematics: f_kin(q), J(q) (column-major), cond J = sigma_max / sigma_min. */
void amcg_arm(const double q[3], const double plant[15], double f_kin[3], double J[9], double cond_J[1]);
/* The end-effector reference p_e*(t) and its derivatives up to the third (Assumption 3.1). */
void amcg_reference_derivatives(const double t[1], const double reference[25], double p[3], double v[3], double a[3], double jerk[3]);
/* The simulated plant with massive links (derive/links.py) in still air: x_dot = f(x, u, w, plant, links). */
void amcg_link_plant_rhs(const double x[18], const double u[7], const double w[9], const double plant[15], const double links[30], double x_dot[18]);
/* The mixer: rotor thrust commands for (T, tau) = u[3:7], and 1 where it saturated. */
void amcg_rotor_mixer(const double u[7], const double rotors[7], double command[4], double saturated[1]);
/* The whole simulated plant, links and rotors, on (state, rotor thrusts) for the command u. */
void amcg_truth_plant_rhs(const double x[22], const double u[7], const double w[9], const double plant[15], const double links[30], const double rotors[7], double x_dot[22], double command[4], double saturated[1]);
/* The quadratic saturation function and its derivative. */
void amcg_saturation_quadratic(const double s[1], double sigma[1], double slope[1]);
/* The quintic saturation function and its derivative. */
void amcg_saturation_quintic(const double s[1], double sigma[1], double slope[1]);
/* Reference r(t) and the paper's wind w(t) from the closed-loop parameter vector (for external loops). */
void amcg_signals(const double t[1], const double params[126], double r[13], double w[9]);
/* Controller 'paper' with the quadratic saturation. */
void amcg_control_quadratic(const double x[18], const double r[13], const double gains[8], const double plant[15], const double limits[3], double u[7], double diagnostics[11]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_cl_rhs_quadratic(const double t[1], const double x[18], const double params[126], double x_dot[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_cl_rk4_quadratic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_cl_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop on the truth plant (paper arm, rotors): signals at the start. */
void amcg_truth_paper_rk4_quadratic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (paper arm, rotors), the control from the measurement y, held. */
void amcg_truth_paper_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step of the closed loop on the truth plant (links arm, rotors): signals at the start. */
void amcg_truth_links_rk4_quadratic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (links arm, rotors), the control from the measurement y, held. */
void amcg_truth_links_rk4_sampled_quadratic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* Closed-loop x_dot = f(x, k(x, r), w): controller and plant fused, r and w given. */
void amcg_closed_loop_quadratic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double x_dot[18], double u[7], double diagnostics[11]);
/* Exact d x_dot / d x of the closed loop with r and w frozen (column-major 18x18). */
void amcg_cl_jacobian_quadratic(const double x[18], const double r[13], const double w[9], const double plant[15], const double gains[8], const double limits[3], double A[324]);
/* Controller 'paper' with the quintic saturation. */
void amcg_control_quintic(const double x[18], const double r[13], const double gains[8], const double plant[15], const double limits[3], double u[7], double diagnostics[11]);
/* Closed loop at (t, x) with reference and wind evaluated inside. */
void amcg_cl_rhs_quintic(const double t[1], const double x[18], const double params[126], double x_dot[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop; u, w, r, diagnostics at the start of the step. */
void amcg_cl_rk4_quintic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step with the control sampled at t and held (zero-order hold, rate 1/h). */
void amcg_cl_rk4_sampled_quintic(const double t[1], const double h[1], const double x[18], const double params[126], double x_next[18], double u[7], double w[9], double r[13], double diagnostics[11]);
/* One RK4 step of the closed loop on the truth plant (paper arm, rotors): signals at the start. */
void amcg_truth_paper_rk4_quintic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (paper arm, rotors), the control from the measurement y, held. */
void amcg_truth_paper_rk4_sampled_quintic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step of the closed loop on the truth plant (links arm, rotors): signals at the start. */
void amcg_truth_links_rk4_quintic(const double t[1], const double h[1], const double x[22], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
/* One RK4 step on the truth plant (links arm, rotors), the control from the measurement y, held. */
void amcg_truth_links_rk4_sampled_quintic(const double t[1], const double h[1], const double x[22], const double y[18], const double params[126], double x_next[22], double u[7], double w[9], double r[13], double diagnostics[11], double rotor_command[4], double saturated[1]);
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

/* The lane variants of LANE_STEPS (amcg_lanes.c, compiled once per instruction set with
 * AMCG_LANES lanes): the same entry shape, every array [element][AMCG_LANES]. */
typedef struct {
  const char *name;
  amcg_entry entry;
} amcg_lane_function;
extern const amcg_layout amcg_layouts[];
extern const int amcg_n_layouts;

#ifdef __cplusplus
}
#endif

#endif
