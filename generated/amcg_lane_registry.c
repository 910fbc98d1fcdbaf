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

#ifndef AMCG_LANES
#error "included by aerialmanip_cg/_native/lanes_<isa>.c, which sets AMCG_LANES"
#endif
#include "amcg_registry.h"
#include "amcg_lanes.c"
#include "amcg_paper_integral_lanes.c"
#include "amcg_hanging_lanes.c"
#include "amcg_hanging_integral_lanes.c"

const amcg_lane_pair AMCG_LANE_ISA(amcg_lane_pairs)[] = {
  {"paper", "paper", AMCG_LANE_ISA(amcg_lane_functions), &AMCG_LANE_ISA(amcg_n_lane_functions)},
  {"paper", "integral", AMCG_LANE_ISA(amcg_paper_integral_lane_functions), &AMCG_LANE_ISA(amcg_paper_integral_n_lane_functions)},
  {"hanging", "paper", AMCG_LANE_ISA(amcg_hanging_lane_functions), &AMCG_LANE_ISA(amcg_hanging_n_lane_functions)},
  {"hanging", "integral", AMCG_LANE_ISA(amcg_hanging_integral_lane_functions), &AMCG_LANE_ISA(amcg_hanging_integral_n_lane_functions)}
};
const int AMCG_LANE_ISA(amcg_n_lane_pairs) = 4;
