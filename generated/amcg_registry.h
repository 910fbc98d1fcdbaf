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

#ifndef AMCG_REGISTRY_H
#define AMCG_REGISTRY_H

#include "amcg_model.h"
#include "amcg_paper_integral_model.h"
#include "amcg_hanging_model.h"
#include "amcg_hanging_integral_model.h"

/* The most controller states and closed-loop parameters of any pair the core serves, a loaded
 * one's included (for drivers' buffers). */
#define AMCG_MAX_CONTROLLER_STATE 12
#define AMCG_MAX_CLOSED_LOOP_PARAMS 182

/* An arm (derive/arms.py): joint i turns about axes[i] (in frame i-1, the body frame for i = 0),
 * link i points along directions[i] (in frame i) with the plant length lengths[i] ("l1".."l3");
 * seed is the joint pose inverse kinematics starts from. */
typedef struct {
  const char *name, *description;
  double axes[3][3], directions[3][3], seed[3];
  const char *lengths[3];
} amcg_arm_info;

/* A controller's gain (derive/controllers/): admissible in (low, high], or [low, high] when
 * low_closed; value is its default. */
typedef struct {
  const char *name, *unit, *doc;
  double value, low, high;
  int low_closed;
} amcg_gain_info;

/* A controller state, kept in [-limit, limit] by anti-windup, limit the name of one of its gains. */
typedef struct {
  const char *name, *unit, *limit, *doc;
} amcg_state_info;

typedef struct {
  const char *name, *description;
  int n_gains;
  const amcg_gain_info *gains;
  int n_states;
  const amcg_state_info *states;
} amcg_controller_info;

/* An (arm, controller) pair and its functions. The arm's own functions (no controller in them:
 * plant_rhs, arm, drawing, ...) are in the table of its pair with the first controller. */
typedef struct {
  const amcg_arm_info *arm;
  const amcg_controller_info *controller;
  const amcg_function *functions;
  const int *n_functions;
} amcg_pair_info;

extern const amcg_arm_info amcg_arms[];
extern const int amcg_n_arms;
extern const amcg_controller_info amcg_controllers[];
extern const int amcg_n_controllers;
extern const amcg_pair_info amcg_pairs[];
extern const int amcg_n_pairs;

/* One pair's lane table, for one instruction set (amcg_lane_registry.c). */
typedef struct {
  const char *arm, *controller;
  const amcg_lane_function *functions;
  const int *n_functions;
} amcg_lane_pair;

/* A pair built alone into a shared library (the build cache, aerialmanip_cg/pairs.py), as the
 * core's loader reads it from the symbol AMCG_PAIR_EXPORT_SYMBOL: abi is AMCG_PAIR_ABI, the hash
 * of every type the library and the core share; the lane tables are NULL in a library built
 * without the lane core. */
typedef struct {
  const char *abi;
  amcg_pair_info pair;
  const amcg_lane_function *lanes_avx512;
  const int *n_lanes_avx512;
  const amcg_lane_function *lanes_avx2;
  const int *n_lanes_avx2;
} amcg_pair_export;
#define AMCG_PAIR_EXPORT_SYMBOL "amcg_pair_export_table"

#define AMCG_PAIR_ABI "6c29f943ff708315"

#endif
