/* The lane core: many runs of one closed-loop RK4 step, AMCG_LANES at a time, for their metrics.
 *
 * generated/amcg_lanes.c (and amcg_<pair>_lanes.c, per (arm, controller) pair, gathered by
 * amcg_lane_registry.c) holds the step functions in lane form; lane_driver.c advances them.
 * Both are compiled once per instruction set by lanes_avx512.c (8 lanes) and lanes_avx2.c
 * (4 lanes), each with its target attribute, so one build serves every x86-64 CPU: the binding
 * (core.c) picks the widest set the CPU has at run time and falls back to the scalar core. */
#ifndef AMCG_LANES_H
#define AMCG_LANES_H

#include "amcg_registry.h"
#include "simulate.h"

/* Runs n_runs runs from t_origin for cfg->n_steps RK4 steps of cfg->h (RK4 only) of the step
 * function with n_x states and n_params parameters (its pair's), run k with params + k * n_params
 * and x0 + k * n_x, and air NULL or run k's air (amcg_hold_air) at air + k * 3 * (n_steps + 1);
 * final states (code, step, t, counts, metrics, x) in out[k]. A lane whose run ends takes the next
 * run, in order. Each run's result is the one it would have in any lane, next to any other runs.
 * stop (NULL: never) is read every AMCG_LANE_STOP_EVERY steps; once it is nonzero, every run not
 * finished ends with code AMCG_PAUSED: another thread can end a long batch promptly. */
#define AMCG_LANE_STOP_EVERY 256
typedef void (*amcg_lane_runner)(amcg_entry step, int n_x, int n_params, const amcg_sim_config *cfg, long n_runs,
                                 const double *params, const double *x0, const double *air, amcg_sim_state *out,
                                 const volatile double *stop);

typedef struct {
  const char *isa;   /* "avx512", "avx2" */
  int lanes;
  amcg_lane_runner run;
  const amcg_lane_pair *pairs; /* each pair's lane functions */
  const int *n_pairs;
} amcg_lane_core;

#ifdef AMCG_LANE_BUILD
#define AMCG_LANE_DECLARE(sfx)                                                                          \
  void amcg_simulate_lanes_##sfx(amcg_entry, int, int, const amcg_sim_config *, long, const double *,       \
                                 const double *, const double *, amcg_sim_state *, const volatile double *); \
  extern const amcg_lane_pair amcg_lane_pairs_##sfx[];                                                  \
  extern const int amcg_n_lane_pairs_##sfx;
AMCG_LANE_DECLARE(avx512)
AMCG_LANE_DECLARE(avx2)
#endif

#endif
