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

#ifndef AMCG_ARMS_H
#define AMCG_ARMS_H

#include "amcg_model.h"
#include "amcg_hanging_model.h"

/* An arm (derive/arms.py): joint i turns about axes[i] (in frame i-1, the body frame for i = 0),
 * link i points along directions[i] (in frame i) with the plant length lengths[i] ("l1".."l3");
 * seed is the joint pose inverse kinematics starts from. */
typedef struct {
  const char *name, *description;
  double axes[3][3], directions[3][3], seed[3];
  const char *lengths[3];
  const amcg_function *functions;
  const int *n_functions;
} amcg_arm_info;
extern const amcg_arm_info amcg_arms[];
extern const int amcg_n_arms;

/* One arm's lane table, for one instruction set (amcg_lane_arms.c). */
typedef struct {
  const char *arm;
  const amcg_lane_function *functions;
  const int *n_functions;
} amcg_lane_arm;

#endif
