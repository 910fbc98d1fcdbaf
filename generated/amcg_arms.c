/*
 * aerialmanip-cg arms: the registry of every arm's generated functions.
 *
 * GENERATED FILE: DO NOT EDIT. Regenerate with `make codegen` (python -m derive.codegen).
 * Generated from:
 *   derive/__init__.py
 *   derive/arms.py
 *   derive/c_emitter.py
 *   derive/closed_loop.py
 *   derive/codegen.py
 *   derive/controller.py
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
 *   arms/hanging.toml
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 */

#include "amcg_arms.h"

const amcg_arm_info amcg_arms[] = {
  {"paper", "Anthropomorphic arm of the paper: yaw, pitch, pitch",
   {{0.0, 0.0, 1.0}, {0.0, 1.0, 0.0}, {0.0, 1.0, 0.0}},
   {{0.0, 0.0, 1.0}, {1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}},
   {0.0, -0.5, 2.0},
   {"l1", "l2", "l3"},
   amcg_functions, &amcg_n_functions},
  {"hanging", "Arm hung under the UAV: roll, pitch, pitch",
   {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 1.0, 0.0}},
   {{0.0, 0.0, -1.0}, {1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}},
   {0.0, -0.4, 2.2},
   {"l1", "l2", "l3"},
   amcg_hanging_functions, &amcg_hanging_n_functions}
};
const int amcg_n_arms = 2;
