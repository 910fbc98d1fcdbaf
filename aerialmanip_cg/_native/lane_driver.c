/* The lane driver (lanes.h), included by lanes_<isa>.c after AMCG_LANES and AMCG_LANE_ISA.
 *
 * The guards and the metrics are those of amcg_sim_guard and amcg_sim_settle (simulate.c),
 * written over the lanes so that they vectorize as the step does; tests/test_lanes.py holds the
 * two to the same statuses and metrics. */
#include <math.h>
#include <string.h>

#include "lanes.h"

#ifndef M_PI_2
#define M_PI_2 1.57079632679489661923
#endif

/* The lane steps are the paper's plant's (cl_rk4*): the state, then the controller's. */
enum { L = AMCG_LANES, MAX_X = AMCG_N_STATE + AMCG_MAX_CONTROLLER_STATE, MAX_PARAMS = AMCG_MAX_CLOSED_LOOP_PARAMS };
#define LIMIT(a, name) ((a)->params[AMCG_CLOSED_LOOP_LIMITS_OFFSET + AMCG_LIMITS_##name])
#define LANES(l) for (l = 0; l < L; ++l)

typedef struct {
  int n_x, n_params; /* the step function's state and parameter counts */
  double t[1][L], h[1][L], x[MAX_X][L], params[MAX_PARAMS][L];
  double x_next[MAX_X][L], u[AMCG_N_INPUT][L], w[AMCG_N_DISTURBANCE][L], r[AMCG_N_REFERENCE][L];
  double diag[AMCG_N_DIAGNOSTICS][L];
  /* Per lane: steps taken, the counts and the metrics' accumulators (amcg_sim_metrics). */
  double step[L], thrust_saturated[L], count[L];
  double ee_max[L], ee_sumsq[L], uav_max[L], uav_sumsq[L], thrust_max[L], cond_J_max[L], v_c_min[L];
  double guard_margins[AMCG_N_GUARDS][L];
} lanes;

/* Run k's state and parameters into lane l, its counts and metrics empty (amcg_sim_start). */
static void load(lanes *a, int l, long k, const amcg_sim_config *cfg, const double *params, const double *x0) {
  int i, g;
  for (i = 0; i < a->n_x; ++i) a->x[i][l] = x0[k * a->n_x + i];
  for (i = 0; i < a->n_params; ++i) a->params[i][l] = params[k * a->n_params + i];
  a->h[0][l] = cfg->h;
  a->step[l] = a->thrust_saturated[l] = a->count[l] = 0.0;
  a->ee_sumsq[l] = a->uav_sumsq[l] = 0.0;
  a->ee_max[l] = a->uav_max[l] = a->thrust_max[l] = a->cond_J_max[l] = -INFINITY;
  a->v_c_min[l] = INFINITY;
  for (g = 0; g < AMCG_N_GUARDS; ++g) a->guard_margins[g][l] = INFINITY;
}

/* Lane l's run as the scalar driver leaves it. */
static void finish(const lanes *a, int l, int code, amcg_sim_state *st) {
  int i, g;
  memset(st, 0, sizeof *st);
  st->code = code;
  st->step = (long)a->step[l];
  st->t = a->t[0][l];
  st->h = a->h[0][l];
  for (i = 0; i < a->n_x; ++i) st->x[i] = a->x[i][l];
  st->thrust_saturated = (long)a->thrust_saturated[l];
  st->metrics.count = (long)a->count[l];
  st->metrics.ee_error_max = a->ee_max[l];
  st->metrics.ee_error_sumsq = a->ee_sumsq[l];
  st->metrics.uav_error_max = a->uav_max[l];
  st->metrics.uav_error_sumsq = a->uav_sumsq[l];
  st->metrics.thrust_max = a->thrust_max[l];
  st->metrics.cond_J_max = a->cond_J_max[l];
  st->metrics.v_c_min = a->v_c_min[l];
  for (g = 0; g < AMCG_N_GUARDS; ++g) st->metrics.guard_margins[g] = a->guard_margins[g][l];
}

/* The guard verdicts of every lane (amcg_sim_guard). x - x is 0 for a finite x and NaN
 * otherwise, so a sum of them tells a non-finite entry without a branch. */
static void guard(const lanes *a, const amcg_sim_config *cfg, int *verdict) {
  double bad[L];
  int i, l;
  LANES(l) bad[l] = 0.0;
  for (i = 0; i < AMCG_N_STATE; ++i) LANES(l) bad[l] += a->x[i][l] - a->x[i][l];
  for (i = 0; i < AMCG_N_INPUT; ++i) LANES(l) bad[l] += a->u[i][l] - a->u[i][l];
  for (i = 0; i < AMCG_N_DIAGNOSTICS; ++i) LANES(l) bad[l] += a->diag[i][l] - a->diag[i][l];
  LANES(l) {
    if (!(bad[l] == 0.0)) verdict[l] = AMCG_NOT_FINITE;
    else if (fabs(a->x[4][l]) > cfg->max_pitch) verdict[l] = AMCG_PITCH;
    else if (a->diag[AMCG_DIAGNOSTICS_cond_J][l] > LIMIT(a, K_Q)[l]) verdict[l] = AMCG_LEFT_Q;
    else if (a->diag[AMCG_DIAGNOSTICS_v_c_norm][l] < LIMIT(a, v_c_min)[l]) verdict[l] = AMCG_VC_LOW;
    else if (!(fabs(a->diag[AMCG_DIAGNOSTICS_theta_c][l]) < M_PI_2)) verdict[l] = AMCG_VC_DOWN;
    else verdict[l] = AMCG_RUNNING;
  }
}

/* The counts and metrics of every busy lane's point (amcg_sim_settle, accumulate). Metrics take
 * finite points only, where the comparisons below are fmax and fmin. */
static void settle(lanes *a, const amcg_sim_config *cfg, const int *verdict, const int *busy) {
  int l;
  LANES(l) {
    double on = busy[l] && verdict[l] != AMCG_NOT_FINITE && a->t[0][l] >= cfg->transient;
    double ex = a->diag[AMCG_DIAGNOSTICS_p_e_x][l] - a->r[AMCG_REFERENCE_p_e_ref_x][l];
    double ey = a->diag[AMCG_DIAGNOSTICS_p_e_y][l] - a->r[AMCG_REFERENCE_p_e_ref_y][l];
    double ez = a->diag[AMCG_DIAGNOSTICS_p_e_z][l] - a->r[AMCG_REFERENCE_p_e_ref_z][l];
    double ux = a->x[0][l] - a->r[AMCG_REFERENCE_p_ref_x][l];
    double uy = a->x[1][l] - a->r[AMCG_REFERENCE_p_ref_y][l];
    double uz = a->x[2][l] - a->r[AMCG_REFERENCE_p_ref_z][l];
    double ee = sqrt(ex * ex + ey * ey + ez * ez), uav = sqrt(ux * ux + uy * uy + uz * uz);
    double T = a->u[AMCG_INPUT_T][l], cond = a->diag[AMCG_DIAGNOSTICS_cond_J][l];
    double v_c = a->diag[AMCG_DIAGNOSTICS_v_c_norm][l];
    a->thrust_saturated[l] += busy[l] && v_c > LIMIT(a, T_max)[l];
    if (busy[l]) {
      double m[AMCG_N_GUARDS];
      int g;
      amcg_guard_margins(LIMIT(a, K_Q)[l], LIMIT(a, v_c_min)[l], cfg->max_pitch, a->x[4][l], cond, v_c,
                         a->diag[AMCG_DIAGNOSTICS_theta_c][l], verdict[l], m);
      for (g = 0; g < AMCG_N_GUARDS; ++g)
        a->guard_margins[g][l] = m[g] < a->guard_margins[g][l] ? m[g] : a->guard_margins[g][l];
    }
    if (!on) continue;
    a->count[l] += 1.0;
    a->ee_max[l] = a->ee_max[l] < ee ? ee : a->ee_max[l];
    a->ee_sumsq[l] += ee * ee;
    a->uav_max[l] = a->uav_max[l] < uav ? uav : a->uav_max[l];
    a->uav_sumsq[l] += uav * uav;
    a->thrust_max[l] = a->thrust_max[l] < T ? T : a->thrust_max[l];
    a->cond_J_max[l] = a->cond_J_max[l] < cond ? cond : a->cond_J_max[l];
    a->v_c_min[l] = v_c < a->v_c_min[l] ? v_c : a->v_c_min[l];
  }
}

void AMCG_LANE_ISA(amcg_simulate_lanes)(amcg_entry step, int n_x, int n_params, const amcg_sim_config *cfg, long n_runs,
                                        const double *params, const double *x0, const double *air,
                                        amcg_sim_state *out, const volatile double *stop) {
  lanes a;
  long run_of[L], next = 0, calls = 0, k;
  int verdict[L], busy[L], l, i, active = 0;
  const double *in[4];
  double *res[5];
  in[0] = &a.t[0][0]; in[1] = &a.h[0][0]; in[2] = &a.x[0][0]; in[3] = &a.params[0][0];
  res[0] = &a.x_next[0][0]; res[1] = &a.u[0][0]; res[2] = &a.w[0][0]; res[3] = &a.r[0][0]; res[4] = &a.diag[0][0];
  if (n_runs <= 0 || n_x > MAX_X || n_params > MAX_PARAMS) return;
  a.n_x = n_x;
  a.n_params = n_params;
  /* Idle lanes hold run 0's data, so they compute finite numbers nobody reads. */
  LANES(l) {
    run_of[l] = next < n_runs ? next++ : -1;
    load(&a, l, run_of[l] >= 0 ? run_of[l] : 0, cfg, params, x0);
    active += run_of[l] >= 0;
  }
  while (active > 0) {
    if (stop && ++calls % AMCG_LANE_STOP_EVERY == 0 && *stop != 0.0) {
      /* Stopped: the running runs and those not started end as paused, with no result. */
      LANES(l) if (run_of[l] >= 0) finish(&a, l, AMCG_PAUSED, &out[run_of[l]]);
      for (k = next; k < n_runs; ++k) {
        memset(&out[k], 0, sizeof out[k]);
        out[k].code = AMCG_PAUSED;
      }
      return;
    }
    LANES(l) a.t[0][l] = cfg->t_origin + a.step[l] * cfg->h;
    /* Each lane's run's air of this step (an idle lane's, run 0's). */
    if (air)
      LANES(l) {
        long run = run_of[l] >= 0 ? run_of[l] : 0;
        amcg_hold_air(&a.params[0][l], L, air + 3 * (run * (cfg->n_steps + 1) + (long)a.step[l]));
      }
    step(in, res);
    LANES(l) busy[l] = run_of[l] >= 0;
    guard(&a, cfg, verdict);
    settle(&a, cfg, verdict, busy);
    LANES(l) {
      if (!busy[l] || (verdict[l] == AMCG_RUNNING && a.step[l] < (double)cfg->n_steps)) continue;
      finish(&a, l, verdict[l] == AMCG_RUNNING ? AMCG_COMPLETED : verdict[l], &out[run_of[l]]);
      busy[l] = 0;
      run_of[l] = next < n_runs ? next++ : -1;
      active -= run_of[l] < 0;
    }
    for (i = 0; i < n_x; ++i) LANES(l) a.x[i][l] = a.x_next[i][l];
    LANES(l) a.step[l] += 1.0;
    LANES(l) if (run_of[l] >= 0 && !busy[l]) load(&a, l, run_of[l], cfg, params, x0);
  }
}
