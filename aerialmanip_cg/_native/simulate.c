/* Closed-loop integration: fixed-step RK4 or Bogacki-Shampine 3(2), with the run guards. */
#include <math.h>
#include <string.h>

#include "simulate.h"

#define LIMITS_OFFSET (AMCG_N_PLANT + AMCG_N_GAINS)

typedef struct {
  double u[AMCG_N_INPUT], w[AMCG_N_DISTURBANCE], r[AMCG_N_REFERENCE], diag[AMCG_N_DIAGNOSTICS];
} signals;

static int all_finite(const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* The guard verdict at one state, with its signals. */
static int guard(const double *params, const amcg_sim_config *cfg, const double *x, const signals *s) {
  const double *limits = params + LIMITS_OFFSET;
  if (!all_finite(x, AMCG_N_STATE) || !all_finite(s->u, AMCG_N_INPUT) || !all_finite(s->diag, AMCG_N_DIAGNOSTICS))
    return AMCG_NOT_FINITE;
  if (fabs(x[4]) > cfg->max_pitch) return AMCG_PITCH;
  if (s->diag[AMCG_DIAGNOSTICS_COND_J] > limits[AMCG_LIMITS_K_Q]) return AMCG_LEFT_Q;
  if (s->diag[AMCG_DIAGNOSTICS_V_C_NORM] < limits[AMCG_LIMITS_V_C_MIN]) return AMCG_VC_LOW;
  return AMCG_RUNNING;
}

static void record(amcg_sim_output *out, long row, double t, const double *x, const signals *s) {
  out->t[row] = t;
  if (out->x) memcpy(out->x + row * AMCG_N_STATE, x, sizeof(double) * AMCG_N_STATE);
  if (out->u) memcpy(out->u + row * AMCG_N_INPUT, s->u, sizeof s->u);
  if (out->w) memcpy(out->w + row * AMCG_N_DISTURBANCE, s->w, sizeof s->w);
  if (out->r) memcpy(out->r + row * AMCG_N_REFERENCE, s->r, sizeof s->r);
  if (out->diag) memcpy(out->diag + row * AMCG_N_DIAGNOSTICS, s->diag, sizeof s->diag);
}

/* Guards, saturation count and output at an accepted point; returns nonzero to stop. */
static int visit(const amcg_sim_config *cfg, const double *params, amcg_sim_state *st, amcg_sim_output *out,
                 const signals *s, int last) {
  int verdict = guard(params, cfg, st->x, s);
  int stop = verdict != AMCG_RUNNING || last;
  int keep = stop || st->step % cfg->output_every == 0;
  if (keep && st->rows == out->capacity) {
    st->code = AMCG_BUFFER_FULL; /* nothing counted: the same point is visited again on resume */
    return 1;
  }
  if (keep) record(out, st->rows++, st->t, st->x, s);
  if (s->diag[AMCG_DIAGNOSTICS_V_C_NORM] > params[LIMITS_OFFSET + AMCG_LIMITS_T_MAX]) st->thrust_saturated++;
  st->pending = 0;
  if (stop) st->code = verdict == AMCG_RUNNING ? AMCG_COMPLETED : verdict;
  return stop;
}

static void run_rk4(const amcg_function *rk4, const amcg_sim_config *cfg, const double *params, amcg_sim_state *st,
                    amcg_sim_output *out) {
  double x_next[AMCG_N_STATE];
  signals s;
  double *res[5];
  const double *arg[4];
  res[0] = x_next; res[1] = s.u; res[2] = s.w; res[3] = s.r; res[4] = s.diag;
  arg[0] = &st->t; arg[1] = &cfg->h; arg[2] = st->x; arg[3] = params;
  for (;;) {
    st->t = cfg->t_origin + (double)st->step * cfg->h;
    rk4->entry(arg, res);
    if (visit(cfg, params, st, out, &s, st->step >= cfg->n_steps)) return;
    memcpy(st->x, x_next, sizeof x_next);
    st->step++;
  }
}

/* Bogacki-Shampine 3(2) with FSAL, the pair of Matlab's ode23. */
static void run_bs23(const amcg_function *rhs, const amcg_sim_config *cfg, const double *params, amcg_sim_state *st,
                     amcg_sim_output *out) {
  enum { N = AMCG_N_STATE };
  double k1[N], k2[N], k3[N], k4[N], y[N], y_new[N], t_stage;
  signals s, s_new, scratch;
  const double *arg[3];
  double *res[5];
  int i;
  arg[0] = &t_stage; arg[2] = params;
  res[1] = s.u; res[2] = s.w; res[3] = s.r; res[4] = s.diag;
#define EVAL(T, X, K, SIG)                                                                    \
  do {                                                                                       \
    t_stage = (T); arg[1] = (X); res[0] = (K);                                                \
    res[1] = (SIG).u; res[2] = (SIG).w; res[3] = (SIG).r; res[4] = (SIG).diag;                 \
    rhs->entry(arg, res);                                                                    \
  } while (0)
  EVAL(st->t, st->x, k1, s);
  if (st->pending && visit(cfg, params, st, out, &s, st->t >= cfg->t_end)) return;
  for (;;) {
    double h = fmin(st->h, cfg->h_max), err = 0.0;
    int last = 0;
    if (st->t + h >= cfg->t_end) { h = cfg->t_end - st->t; last = 1; }
    for (i = 0; i < N; ++i) y[i] = st->x[i] + 0.5 * h * k1[i];
    EVAL(st->t + 0.5 * h, y, k2, scratch);
    for (i = 0; i < N; ++i) y[i] = st->x[i] + 0.75 * h * k2[i];
    EVAL(st->t + 0.75 * h, y, k3, scratch);
    for (i = 0; i < N; ++i) y_new[i] = st->x[i] + h * (2.0 / 9.0 * k1[i] + 1.0 / 3.0 * k2[i] + 4.0 / 9.0 * k3[i]);
    EVAL(st->t + h, y_new, k4, s_new);
    for (i = 0; i < N; ++i) {
      double e = h * (-5.0 / 72.0 * k1[i] + 1.0 / 12.0 * k2[i] + 1.0 / 9.0 * k3[i] - 1.0 / 8.0 * k4[i]);
      double scale = cfg->atol + cfg->rtol * fmax(fabs(st->x[i]), fabs(y_new[i]));
      err = fmax(err, fabs(e) / scale);
    }
    if (!isfinite(err)) err = INFINITY;
    if (err <= 1.0) {
      st->t = last ? cfg->t_end : st->t + h;
      memcpy(st->x, y_new, sizeof y_new);
      memcpy(k1, k4, sizeof k4);
      s = s_new;
      st->step++;
      st->pending = 1;
      st->h = h * fmin(5.0, fmax(0.2, 0.9 * pow(fmax(err, 1e-12), -1.0 / 3.0)));
      if (visit(cfg, params, st, out, &s, last)) return;
    } else {
      st->rejected++;
      st->h = h * fmax(0.2, 0.9 * pow(err, -1.0 / 3.0));
      if (st->h < cfg->h_min) {
        if (!all_finite(y_new, N) || !all_finite(s_new.u, AMCG_N_INPUT)) {
          st->code = AMCG_NOT_FINITE;
        } else {
          st->code = AMCG_STEP_UNDERFLOW;
        }
        if (st->rows < out->capacity) record(out, st->rows++, st->t, st->x, &s);
        return;
      }
    }
  }
#undef EVAL
}

void amcg_simulate(const amcg_function *rk4, const amcg_function *rhs, const amcg_sim_config *cfg,
                   const double *params, amcg_sim_state *state, amcg_sim_output *out) {
  state->rows = 0;
  state->code = AMCG_RUNNING;
  if (cfg->method == AMCG_RK4)
    run_rk4(rk4, cfg, params, state, out);
  else
    run_bs23(rhs, cfg, params, state, out);
}
