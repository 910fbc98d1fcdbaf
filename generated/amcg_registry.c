/*
 * aerialmanip-cg registry: every arm, controller and (arm, controller) pair.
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
 *   derive/controllers/integral.py
 *   arms/hanging.toml
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 */

#include <math.h>
#include <stddef.h>
#include "amcg_registry.h"

const amcg_arm_info amcg_arms[] = {
  {"paper", "Anthropomorphic arm of the paper: yaw, pitch, pitch",
   {{0.0, 0.0, 1.0}, {0.0, 1.0, 0.0}, {0.0, 1.0, 0.0}},
   {{0.0, 0.0, 1.0}, {1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}},
   {0.0, -0.5, 2.0},
   {"l1", "l2", "l3"}},
  {"hanging", "Arm hung under the UAV: roll, pitch, pitch",
   {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 1.0, 0.0}},
   {{0.0, 0.0, -1.0}, {1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}},
   {0.0, -0.4, 2.2},
   {"l1", "l2", "l3"}}
};
const int amcg_n_arms = 2;

static const amcg_gain_info gains_paper[] = {
  {"k1_star", "1/s", "inner gain of the nested saturations (7), (19)", 2.0, 0.0, INFINITY, 0},
  {"k2_star", "kg/s", "outer gain of the nested saturations (7), (19)", 40.0, 0.0, INFINITY, 0},
  {"lambda1_star", "m/s", "inner saturation level", 0.5, 0.0, INFINITY, 0},
  {"lambda2_star", "N", "outer saturation level", 2.0, 0.0, INFINITY, 0},
  {"eps_bar", "1", "the arm's scaling (8)", 0.15, 0.0, 1.0, 0},
  {"eps", "1", "the UAV position loop's scaling (20)", 0.25, 0.0, 1.0, 0},
  {"k_P", "N m/rad", "attitude gain (25)", 5.0, 0.0, INFINITY, 0},
  {"k_D", "s", "attitude rate time constant (25)", 0.1, 0.0, INFINITY, 0}
};
static const amcg_gain_info gains_integral[] = {
  {"k1_star", "1/s", "inner gain of the nested saturations (7), (19)", 2.0, 0.0, INFINITY, 0},
  {"k2_star", "kg/s", "outer gain of the nested saturations (7), (19)", 40.0, 0.0, INFINITY, 0},
  {"lambda1_star", "m/s", "inner saturation level", 0.5, 0.0, INFINITY, 0},
  {"lambda2_star", "N", "outer saturation level", 2.0, 0.0, INFINITY, 0},
  {"eps_bar", "1", "the arm's scaling (8)", 0.15, 0.0, 1.0, 0},
  {"eps", "1", "the UAV position loop's scaling (20)", 0.25, 0.0, 1.0, 0},
  {"k_P", "N m/rad", "attitude gain (25)", 5.0, 0.0, INFINITY, 0},
  {"k_D", "s", "attitude rate time constant (25)", 0.1, 0.0, INFINITY, 0},
  {"k_I", "1/s", "integral gain: k_I xi joins the UAV position error", 0.03, 0.0, INFINITY, 1},
  {"xi_max", "m s", "anti-windup bound of each integrator, |xi| <= xi_max", 2.0, 0.0, INFINITY, 0}
};
static const amcg_state_info states_integral[] = {
  {"xi_x", "m s", "xi_max", "integral of p_x - p\052_x"},
  {"xi_y", "m s", "xi_max", "integral of p_y - p\052_y"},
  {"xi_z", "m s", "xi_max", "integral of p_z - p\052_z"}
};
const amcg_controller_info amcg_controllers[] = {
  {"paper", "Mimmo et al. (2020), (6)-(25): nested saturations, no integral action", 8, gains_paper, 0, NULL},
  {"integral", "the paper's law with integral action on the UAV position, inside the saturations", 10, gains_integral, 3, states_integral}
};
const int amcg_n_controllers = 2;

const amcg_pair_info amcg_pairs[] = {
  {&amcg_arms[0], &amcg_controllers[0], amcg_functions, &amcg_n_functions},
  {&amcg_arms[0], &amcg_controllers[1], amcg_paper_integral_functions, &amcg_paper_integral_n_functions},
  {&amcg_arms[1], &amcg_controllers[0], amcg_hanging_functions, &amcg_hanging_n_functions},
  {&amcg_arms[1], &amcg_controllers[1], amcg_hanging_integral_functions, &amcg_hanging_integral_n_functions}
};
const int amcg_n_pairs = 4;
