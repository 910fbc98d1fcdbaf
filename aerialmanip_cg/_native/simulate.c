/* Closed-loop integration: fixed-step RK4 or Bogacki-Shampine 3(2), with the run guards and
 * the run's metrics. */
#include <math.h>
#include <string.h>

#include "simulate.h"

#ifndef M_PI_2
#define M_PI_2 1.57079632679489661923
#endif

const char *const amcg_status_names[AMCG_N_STATUSES] = {
    "completed", "left_q", "vc_low", "pitch", "not_finite", "step_underflow", "vc_down", "buffer_full", "paused"};
const char *const amcg_method_names[AMCG_N_METHODS] = {"rk4", "bs23"};
const int amcg_guard_status[AMCG_N_GUARDS] = {AMCG_LEFT_Q, AMCG_VC_LOW, AMCG_PITCH, AMCG_VC_DOWN};

#define LIMIT(params, name) ((params)[AMCG_CLOSED_LOOP_LIMITS_OFFSET + AMCG_LIMITS_##name])

typedef amcg_sim_signals signals;

/* The shape of an RK4 step function (simulate.h). */
typedef struct {
  int n_state, measured, truth, n_c; /* n_c controller states, after the plant's (and rotors') */
} stepper;

static stepper stepper_of(const amcg_function *f) {
  stepper k;
  k.measured = f->n_in == 5;
  k.truth = f->n_out == 7;
  k.n_state = f->in_sizes[2];
  k.n_c = k.n_state - (k.truth ? AMCG_N_TRUTH_STATE : AMCG_N_STATE);
  return k;
}

static int all_finite(const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

static double distance3(const double *a, const double *b) {
  double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

void amcg_sim_start(amcg_sim_state *st, double t0, const double *x0, double h0) {
  int g;
  memset(st, 0, sizeof *st);
  st->t = t0;
  st->h = h0;
  st->pending = 1;
  memcpy(st->x, x0, sizeof st->x);
  st->metrics.ee_error_max = st->metrics.uav_error_max = -INFINITY;
  st->metrics.thrust_max = st->metrics.cond_J_max = -INFINITY;
  st->metrics.v_c_min = INFINITY;
  for (g = 0; g < AMCG_N_GUARDS; ++g) st->metrics.guard_margins[g] = INFINITY;
}

int amcg_sim_guard(const double *params, const amcg_sim_config *cfg, const double *x, const signals *s) {
  if (!all_finite(x, AMCG_N_STATE) || !all_finite(s->u, AMCG_N_INPUT) || !all_finite(s->diag, AMCG_N_DIAGNOSTICS))
    return AMCG_NOT_FINITE;
  if (fabs(x[4]) > cfg->max_pitch) return AMCG_PITCH;
  if (s->diag[AMCG_DIAGNOSTICS_cond_J] > LIMIT(params, K_Q)) return AMCG_LEFT_Q;
  if (s->diag[AMCG_DIAGNOSTICS_v_c_norm] < LIMIT(params, v_c_min)) return AMCG_VC_LOW;
  if (!(fabs(s->diag[AMCG_DIAGNOSTICS_theta_c]) < M_PI_2)) return AMCG_VC_DOWN;
  return AMCG_RUNNING;
}

static void accumulate(amcg_sim_metrics *m, const double *x, const signals *s) {
  double ee = distance3(s->diag + AMCG_DIAGNOSTICS_p_e_x, s->r + AMCG_REFERENCE_p_e_ref_x);
  double uav = distance3(x, s->r + AMCG_REFERENCE_p_ref_x);
  m->count++;
  m->ee_error_max = fmax(m->ee_error_max, ee);
  m->ee_error_sumsq += ee * ee;
  m->uav_error_max = fmax(m->uav_error_max, uav);
  m->uav_error_sumsq += uav * uav;
  m->thrust_max = fmax(m->thrust_max, s->u[AMCG_INPUT_T]);
  m->cond_J_max = fmax(m->cond_J_max, s->diag[AMCG_DIAGNOSTICS_cond_J]);
  m->v_c_min = fmin(m->v_c_min, s->diag[AMCG_DIAGNOSTICS_v_c_norm]);
}

static void record(amcg_sim_output *out, long row, double t, const double *x, const signals *s, int truth, int n_c) {
  out->t[row] = t;
  if (out->c && n_c > 0) memcpy(out->c + row * n_c, x + (truth ? AMCG_N_TRUTH_STATE : AMCG_N_STATE), sizeof(double) * n_c);
  if (out->x) memcpy(out->x + row * AMCG_N_STATE, x, sizeof(double) * AMCG_N_STATE);
  if (truth && out->rotors) memcpy(out->rotors + row * AMCG_N_ROTOR_STATE, x + AMCG_N_STATE, sizeof s->rotor_command);
  if (truth && out->rotor_command)
    memcpy(out->rotor_command + row * AMCG_N_ROTOR_STATE, s->rotor_command, sizeof s->rotor_command);
  if (out->y) memcpy(out->y + row * AMCG_N_STATE, s->y, sizeof s->y);
  if (out->u) memcpy(out->u + row * AMCG_N_INPUT, s->u, sizeof s->u);
  if (out->w) memcpy(out->w + row * AMCG_N_DISTURBANCE, s->w, sizeof s->w);
  if (out->r) memcpy(out->r + row * AMCG_N_REFERENCE, s->r, sizeof s->r);
  if (out->diag) memcpy(out->diag + row * AMCG_N_DIAGNOSTICS, s->diag, sizeof s->diag);
}

/* Guards, counts, metrics and output at an accepted point; returns nonzero to stop. A full
 * buffer or a spent budget stops before anything is counted: the same point is visited again
 * on resume. */
static int visit(const amcg_sim_config *cfg, const double *params, amcg_sim_state *st, amcg_sim_output *out,
                 const signals *s, int last, int truth, int n_c) {
  int verdict = amcg_sim_guard(params, cfg, st->x, s);
  int stop = verdict != AMCG_RUNNING || last;
  int keep = out->t != NULL && (stop || st->step % cfg->output_every == 0);
  if (keep && st->rows == out->capacity) {
    st->code = AMCG_BUFFER_FULL;
    return 1;
  }
  if (cfg->visit_budget > 0 && st->visits == cfg->visit_budget) {
    st->code = AMCG_PAUSED;
    return 1;
  }
  st->visits++;
  if (keep) record(out, st->rows++, st->t, st->x, s, truth, n_c);
  amcg_sim_settle(cfg, params, st, s, verdict, stop, truth);
  return stop;
}

void amcg_sim_settle(const amcg_sim_config *cfg, const double *params, amcg_sim_state *st, const signals *s,
                     int verdict, int stop, int truth) {
  double m[AMCG_N_GUARDS];
  int g;
  if (s->diag[AMCG_DIAGNOSTICS_v_c_norm] > LIMIT(params, T_max)) st->thrust_saturated++;
  if (truth && s->saturated > 0.5) st->rotor_saturated++;
  if (verdict != AMCG_NOT_FINITE && st->t >= cfg->transient) accumulate(&st->metrics, st->x, s);
  amcg_guard_margins(LIMIT(params, K_Q), LIMIT(params, v_c_min), cfg->max_pitch, st->x[4],
                     s->diag[AMCG_DIAGNOSTICS_cond_J], s->diag[AMCG_DIAGNOSTICS_v_c_norm],
                     s->diag[AMCG_DIAGNOSTICS_theta_c], verdict, m);
  for (g = 0; g < AMCG_N_GUARDS; ++g) st->metrics.guard_margins[g] = fmin(st->metrics.guard_margins[g], m[g]);
  st->pending = 0;
  if (stop) st->code = verdict == AMCG_RUNNING ? AMCG_COMPLETED : verdict;
}

/* y of the current step (simulate.h); 0 when its noise row is not in the buffer. */
static int measure(const amcg_sim_sensing *m, const amcg_sim_state *st, double *y) {
  long row = st->step - m->first, slot = st->step % (m->delay + 1);
  long source = st->step >= m->delay ? (st->step - m->delay) % (m->delay + 1) : 0;
  double *h = m->history + slot * AMCG_N_STATE;
  int i;
  if (row < 0 || row >= m->rows) return 0;
  for (i = 0; i < AMCG_N_STATE; ++i) h[i] = st->x[i] + m->noise[row * AMCG_N_STATE + i];
  memcpy(y, m->history + source * AMCG_N_STATE, sizeof(double) * AMCG_N_STATE);
  return 1;
}

static void run_rk4(const amcg_function *rk4, const amcg_sim_config *cfg, const double *params,
                    const amcg_sim_sensing *sensing, const double *air, amcg_sim_state *st,
                    amcg_sim_output *out) {
  double x_next[AMCG_MAX_STATE], held[AMCG_MAX_CLOSED_LOOP_PARAMS];
  signals s;
  double *res[7];
  const double *arg[5];
  stepper k = stepper_of(rk4);
  int n = 0;
  arg[n++] = &st->t; arg[n++] = &cfg->h; arg[n++] = st->x;
  if (k.measured) arg[n++] = s.y;
  /* With air the step reads a copy of params whose held-air entries change every step. */
  if (air) memcpy(held, params, sizeof(double) * (size_t)rk4->in_sizes[rk4->n_in - 1]);
  arg[n] = air ? held : params;
  res[0] = x_next; res[1] = s.u; res[2] = s.w; res[3] = s.r; res[4] = s.diag;
  res[5] = s.rotor_command; res[6] = &s.saturated;
  /* Without sensing the controller sees the state: y is the state itself. */
  for (;;) {
    st->t = cfg->t_origin + (double)st->step * cfg->h;
    if (k.measured && sensing) {
      if (!measure(sensing, st, s.y)) { st->code = AMCG_PAUSED; return; }
    } else {
      memcpy(s.y, st->x, sizeof s.y);
    }
    if (air) amcg_hold_air(held, 1, air + 3 * st->step);
    rk4->entry(arg, res);
    if (visit(cfg, params, st, out, &s, st->step >= cfg->n_steps, k.truth, k.n_c)) return;
    memcpy(st->x, x_next, sizeof(double) * k.n_state);
    st->step++;
  }
}

/* Bogacki-Shampine 3(2) with FSAL, the pair of Matlab's ode23. */
static void run_bs23(const amcg_function *rhs, const amcg_sim_config *cfg, const double *params, amcg_sim_state *st,
                     amcg_sim_output *out) {
  const int N = rhs->in_sizes[1], n_c = N - AMCG_N_STATE;
  double k1[AMCG_MAX_STATE], k2[AMCG_MAX_STATE], k3[AMCG_MAX_STATE], k4[AMCG_MAX_STATE];
  double y[AMCG_MAX_STATE], y_new[AMCG_MAX_STATE], t_stage;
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
  if (st->pending && visit(cfg, params, st, out, &s, st->t >= cfg->t_end, 0, n_c)) return;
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
      memcpy(st->x, y_new, sizeof(double) * N);
      memcpy(k1, k4, sizeof(double) * N);
      s = s_new;
      st->step++;
      st->pending = 1;
      st->h = h * fmin(5.0, fmax(0.2, 0.9 * pow(fmax(err, 1e-12), -1.0 / 3.0)));
      if (visit(cfg, params, st, out, &s, last, 0, n_c)) return;
    } else {
      st->rejected++;
      st->h = h * fmax(0.2, 0.9 * pow(err, -1.0 / 3.0));
      if (st->h < cfg->h_min) {
        if (!all_finite(y_new, N) || !all_finite(s_new.u, AMCG_N_INPUT)) {
          st->code = AMCG_NOT_FINITE;
        } else {
          st->code = AMCG_STEP_UNDERFLOW;
        }
        if (out->t && st->rows < out->capacity) record(out, st->rows++, st->t, st->x, &s, 0, n_c);
        return;
      }
    }
  }
#undef EVAL
}

void amcg_simulate(const amcg_function *rk4, const amcg_function *rhs, const amcg_sim_config *cfg,
                   const double *params, const amcg_sim_sensing *sensing, const double *air,
                   amcg_sim_state *state, amcg_sim_output *out) {
  state->rows = 0;
  state->visits = 0;
  state->code = AMCG_RUNNING;
  if (cfg->method == AMCG_RK4)
    run_rk4(rk4, cfg, params, sensing, air, state, out);
  else
    run_bs23(rhs, cfg, params, state, out);
}
