/* Closed-loop integration driver over the generated core: reentrant, no heap, no globals.
 *
 * Two kinds of RK4 step functions drive it, told apart by their arguments:
 *   the paper's plant, (t, h, x[18 + n_c], params) -> (x_next, u, w, r, diagnostics), and
 *   the truth plant, (t, h, x[22 + n_c], [y[18],] params) -> (x_next, u, w, r, diagnostics,
 *   rotor_command, saturated), whose state appends the rotor thrusts; with the y argument the
 *   controller sees the measurement y (amcg_sim_sensing) instead of the state.
 * n_c is the number of the controller's own states (0 for the paper's), last in x. */
#ifndef AMCG_SIMULATE_H
#define AMCG_SIMULATE_H

#include <float.h>
#include <math.h>

#include "amcg_registry.h"

/* The largest state of any step function: the truth state and the most controller states. */
#define AMCG_MAX_STATE (AMCG_N_TRUTH_STATE + AMCG_MAX_CONTROLLER_STATE)

/* How a call of amcg_simulate ended. amcg_status_names (simulate.c) names each code; the Python
 * layer reads the names from there. */
enum amcg_status {
  AMCG_RUNNING = -1,
  AMCG_COMPLETED = 0,
  AMCG_LEFT_Q = 1,        /* cond J > K_Q, set Q (5) */
  AMCG_VC_LOW = 2,        /* |v_c| below its bound (17) */
  AMCG_PITCH = 3,         /* |pitch| beyond max_pitch: ZYX singularity ahead */
  AMCG_NOT_FINITE = 4,    /* state, input or signals not finite */
  AMCG_STEP_UNDERFLOW = 5,/* adaptive step below h_min */
  AMCG_VC_DOWN = 6,       /* v_c points down (|theta_c| >= pi/2): the attitude reference (18) flips */
  AMCG_BUFFER_FULL = 7,   /* output rows used up: call again to continue */
  AMCG_PAUSED = 8,        /* visit_budget points visited: call again to continue */
  AMCG_N_STATUSES = 9
};
extern const char *const amcg_status_names[AMCG_N_STATUSES];

enum amcg_method { AMCG_RK4 = 0, AMCG_BS23 = 1, AMCG_N_METHODS = 2 };
extern const char *const amcg_method_names[AMCG_N_METHODS];

typedef struct {
  int method;
  double t_origin;      /* RK4: t_k = t_origin + k h, exactly */
  long n_steps;         /* RK4: steps from t_origin to the end */
  double t_end;         /* BS23 */
  double h;             /* RK4 step; BS23 initial step */
  double h_max, h_min, rtol, atol; /* BS23 */
  long output_every;    /* record every N-th step (and the last one) */
  long visit_budget;    /* points visited per call before AMCG_PAUSED (0: no limit) */
  double max_pitch;
  double transient;     /* the metrics count the points at t >= transient */
} amcg_sim_config;

/* The run guards, in the order of their margins (amcg_sim_metrics.guard_margins): each stops a
 * run with its status (amcg_guard_status, simulate.c). */
enum amcg_guard { AMCG_GUARD_Q = 0, AMCG_GUARD_VC_LOW = 1, AMCG_GUARD_PITCH = 2, AMCG_GUARD_VC_DOWN = 3, AMCG_N_GUARDS = 4 };
extern const int amcg_guard_status[AMCG_N_GUARDS];

/* Figures of merit over the visited points at t >= transient whose signals are finite.
 * Errors are Euclidean norms: |p_e - p_e*| (the true end-effector) and |p - p*|.
 * guard_margins[g] is the smallest margin of guard g over every visited point, transient
 * included (amcg_guard_margins): negative iff guard g stopped the run. The run's guard margin is
 * the smallest of them (the Python layer's guard_margin). */
typedef struct {
  long count;
  double ee_error_max, ee_error_sumsq, uav_error_max, uav_error_sumsq;
  double thrust_max, cond_J_max, v_c_min;
  double guard_margins[AMCG_N_GUARDS];
} amcg_sim_metrics;

/* Where a run stands; in and out, so a full buffer or a pause can be continued. */
typedef struct {
  int code;
  long step;            /* steps taken so far (accepted, for BS23) */
  double t, h;          /* current time and (BS23) proposed step */
  double x[AMCG_MAX_STATE]; /* the step function's state: plant, [rotors,] controller states */
  long rows;            /* rows written by this call */
  long visits;          /* points visited by this call */
  long thrust_saturated;/* steps at which T_c > T_max */
  long rotor_saturated; /* steps at which the mixer limited a rotor */
  long rejected;        /* BS23 rejected steps */
  int pending;          /* the current point is not yet checked and recorded (1 at the start) */
  amcg_sim_metrics metrics;
} amcg_sim_state;

/* Output rows: t (1), x (18), u (7), w (9), r (13), diagnostics, and with the truth plant the
 * rotor thrusts (4), the rotor commands (4) and the measurement y (18); c, the controller's
 * states (n_c). With t NULL nothing is recorded (a run for its metrics only); otherwise each of
 * the others may be NULL. */
typedef struct {
  long capacity;
  double *t, *x, *u, *w, *r, *diag, *rotors, *rotor_command, *y, *c;
} amcg_sim_output;

/* What the controller measures at step k: y_k = x_k + noise row k, delayed by `delay` steps
 * (y_0 until k reaches the delay). noise holds rows first .. first + rows - 1 (18 values
 * each); a step beyond them pauses the run (AMCG_PAUSED) for the caller to supply more. history
 * holds delay + 1 rows of 18, kept by the caller between calls. */
typedef struct {
  const double *noise;
  long first, rows, delay;
  double *history;
} amcg_sim_sensing;

/* A run's air ([wind] model = "dryden"): its velocity at the vehicle (m/s, inertial), a row of 3
 * per step, every step of the run. Row k is held over step k: written into the parameter vector's
 * wind entries air_x, air_y, air_z (derive/layout.py HELD_AIR) before the step, here with the
 * entries stride apart (1 for the scalar driver's vector, the lane count for the lane driver's). */
static inline void amcg_hold_air(double *params, long stride, const double *row) {
  params[(AMCG_CLOSED_LOOP_WIND_OFFSET + AMCG_WIND_air_x) * stride] = row[0];
  params[(AMCG_CLOSED_LOOP_WIND_OFFSET + AMCG_WIND_air_y) * stride] = row[1];
  params[(AMCG_CLOSED_LOOP_WIND_OFFSET + AMCG_WIND_air_z) * stride] = row[2];
}

/* The signals of one step function evaluation, at the start of the step. */
typedef struct {
  double u[AMCG_N_INPUT], w[AMCG_N_DISTURBANCE], r[AMCG_N_REFERENCE], diag[AMCG_N_DIAGNOSTICS];
  double rotor_command[AMCG_N_ROTOR_STATE], saturated, y[AMCG_N_STATE];
} amcg_sim_signals;

/* The guard verdict at a state with its signals: AMCG_RUNNING, or the status that stops the run. */
int amcg_sim_guard(const double *params, const amcg_sim_config *cfg, const double *x, const amcg_sim_signals *s);

/* How far a point is from each guard, each distance normalized by the guard's own threshold so
 * that no other limit can scale it (T_max, which never stops a run, is in none of them):
 *   m[Q]       = (K_Q - cond J) / K_Q,
 *   m[VC_LOW]  = (|v_c| - v_c_min) / v_c_min,
 *   m[PITCH]   = (max_pitch - |pitch|) / max_pitch,
 *   m[VC_DOWN] = (pi/2 - |theta_c|) / (pi/2);
 * +inf for a guard that cannot fire (K_Q = inf, v_c_min = 0), -inf for every guard at a
 * non-finite point, and the guard that `verdict` names below zero (the equality |theta_c| = pi/2
 * included), so that each is negative iff its guard fires. Inline and branch-free: the lane
 * driver evaluates it in its vectorized loop. */
static inline void amcg_guard_margins(double K_Q, double v_c_min, double max_pitch, double pitch, double cond_J,
                                      double v_c_norm, double theta_c, int verdict, double *m) {
  const double half_pi = 1.57079632679489661923;
  int g;
  m[AMCG_GUARD_Q] = K_Q < INFINITY ? (K_Q - cond_J) / K_Q : INFINITY;
  m[AMCG_GUARD_VC_LOW] = v_c_min > 0.0 ? (v_c_norm - v_c_min) / v_c_min : INFINITY;
  m[AMCG_GUARD_PITCH] = (max_pitch - fabs(pitch)) / max_pitch;
  m[AMCG_GUARD_VC_DOWN] = (half_pi - fabs(theta_c)) / half_pi;
  for (g = 0; g < AMCG_N_GUARDS; ++g) {
    double fired = verdict == amcg_guard_status[g] && !(m[g] < 0.0) ? -DBL_MIN : m[g];
    m[g] = verdict == AMCG_NOT_FINITE ? -INFINITY : fired;
  }
}

/* What a visited point adds to the run: the saturation counts, the metrics after the transient,
 * and with stop the final status (verdict's, or completed). The lane driver shares it. */
void amcg_sim_settle(const amcg_sim_config *cfg, const double *params, amcg_sim_state *st, const amcg_sim_signals *s,
                     int verdict, int stop, int truth);

/* A fresh state at (t0, x0): metrics empty, the first point pending. */
void amcg_sim_start(amcg_sim_state *state, double t0, const double *x0, double h0);

/* sensing: NULL (the controller sees the state), or the measurement of a step function that takes y.
 * air: NULL (params as given), or the run's air (amcg_hold_air), a row per step (RK4 only). */
void amcg_simulate(const amcg_function *rk4, const amcg_function *rhs, const amcg_sim_config *cfg,
                   const double *params, const amcg_sim_sensing *sensing, const double *air,
                   amcg_sim_state *state, amcg_sim_output *out);

#endif
