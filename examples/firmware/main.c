/* A fixed-rate control loop with the firmware controller unit against the compiled plant.
 *
 *   build/firmware-example STEPS [SCENARIO_FILE]
 *
 * Every step of h seconds: read the sensors (here the simulated state), evaluate
 * amcg_controller_step, hold u for the step while the plant (generated/amcg_model.c) is
 * integrated with RK4 under the scenario's wind. Built with -DAMCG_F32, the loop runs the single
 * precision unit amcg32_ instead. SCENARIO_FILE (default build/firmware_scenario.txt) holds the
 * closed-loop parameter vector, the initial state, the step and the summary's transient, written
 * by examples/firmware/write_scenario.py. The controller takes its parameters from that vector:
 * the controller's model of the plant (the "model" block: [controller_model] where the scenario
 * has one), the gains and the limits; the plant is simulated with the "plant" block. The summary
 * matches
 * `aerialmanip-cg simulate` with control = "sampled". */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "amcg_model.h"
#ifdef AMCG_F32
#include "amcg32_controller.h"
#define CTRL(name) amcg32_##name
typedef amcg32_params params_t;
typedef amcg32_real real_t;
#else
#include "amcg_controller.h"
#define CTRL(name) amcg_##name
typedef amcg_params params_t;
typedef amcg_real real_t;
#endif

typedef struct {
  double params[AMCG_N_CLOSED_LOOP_PARAMS], x0[AMCG_N_STATE], h, transient;
} scenario;

static int read_scenario(const char *path, scenario *s) {
  FILE *f = fopen(path, "r");
  int i, ok = f != NULL;
  for (i = 0; ok && i < AMCG_N_CLOSED_LOOP_PARAMS; ++i) ok = fscanf(f, "%lf", &s->params[i]) == 1;
  for (i = 0; ok && i < AMCG_N_STATE; ++i) ok = fscanf(f, "%lf", &s->x0[i]) == 1;
  ok = ok && fscanf(f, "%lf %lf", &s->h, &s->transient) == 2;
  if (f) fclose(f);
  return ok;
}

/* The controller's parameters, field by field from the blocks of the closed-loop vector. */
static void controller_params(const double *cl, params_t *p) {
  const double *model = cl + AMCG_CLOSED_LOOP_MODEL_OFFSET, *gains = cl + AMCG_CLOSED_LOOP_GAINS_OFFSET;
  const double *limits = cl + AMCG_CLOSED_LOOP_LIMITS_OFFSET;
#define FROM(block, BLOCK, name) p->name = (real_t)block[AMCG_##BLOCK##_##name]
  FROM(model, PLANT, M); FROM(model, PLANT, J_xx); FROM(model, PLANT, J_xy); FROM(model, PLANT, J_xz);
  FROM(model, PLANT, J_yy); FROM(model, PLANT, J_yz); FROM(model, PLANT, J_zz); FROM(model, PLANT, m);
  FROM(model, PLANT, p_b_x); FROM(model, PLANT, p_b_y); FROM(model, PLANT, p_b_z); FROM(model, PLANT, l1);
  FROM(model, PLANT, l2); FROM(model, PLANT, l3); FROM(model, PLANT, g);
  FROM(gains, GAINS, k1_star); FROM(gains, GAINS, k2_star); FROM(gains, GAINS, lambda1_star);
  FROM(gains, GAINS, lambda2_star); FROM(gains, GAINS, eps_bar); FROM(gains, GAINS, eps); FROM(gains, GAINS, k_P);
  FROM(gains, GAINS, k_D);
  FROM(limits, LIMITS, T_max); FROM(limits, LIMITS, K_Q); FROM(limits, LIMITS, v_c_min);
#undef FROM
}

/* The true end-effector position p + R(theta) f_kin(q), with the simulated plant's arm. */
static void true_end_effector(const double *plant, const double x[AMCG_N_STATE], double p_e[3]) {
  double f[3], J[9], cond, c[3], s[3], R[3][3];
  int i;
  amcg_arm(x + 6, plant, f, J, &cond);
  for (i = 0; i < 3; ++i) { c[i] = cos(x[3 + i]); s[i] = sin(x[3 + i]); }
  /* R = Rz(psi) Ry(pitch) Rx(roll) */
  R[0][0] = c[2] * c[1]; R[0][1] = c[2] * s[1] * s[0] - s[2] * c[0]; R[0][2] = c[2] * s[1] * c[0] + s[2] * s[0];
  R[1][0] = s[2] * c[1]; R[1][1] = s[2] * s[1] * s[0] + c[2] * c[0]; R[1][2] = s[2] * s[1] * c[0] - c[2] * s[0];
  R[2][0] = -s[1];       R[2][1] = c[1] * s[0];                      R[2][2] = c[1] * c[0];
  for (i = 0; i < 3; ++i) p_e[i] = x[i] + R[i][0] * f[0] + R[i][1] * f[1] + R[i][2] * f[2];
}

/* One sample: controller at (t, x), then RK4 with u held; returns the controller's code. */
static int control_step(const params_t *p, const scenario *s, double t, double x[AMCG_N_STATE],
                        double diag[AMCG_N_DIAGNOSTICS], double r[AMCG_N_REFERENCE]) {
  double u[AMCG_N_INPUT], w[AMCG_N_DISTURBANCE], k[4][AMCG_N_STATE], stage[AMCG_N_STATE], health[2], ts;
  real_t xs[AMCG_N_STATE], rs[AMCG_N_REFERENCE], us[AMCG_N_INPUT], ds[AMCG_N_DIAGNOSTICS];
  const double *plant = s->params + AMCG_CLOSED_LOOP_PLANT_OFFSET;
  int i, j, code;
  amcg_signals(&t, s->params, r, w);
  for (i = 0; i < AMCG_N_STATE; ++i) xs[i] = (real_t)x[i];
  for (i = 0; i < AMCG_N_REFERENCE; ++i) rs[i] = (real_t)r[i];
  code = CTRL(controller_step_diagnostics)(p, xs, rs, us, ds);
  for (i = 0; i < AMCG_N_INPUT; ++i) u[i] = (double)us[i];
  for (i = 0; i < AMCG_N_DIAGNOSTICS; ++i) diag[i] = (double)ds[i];
  for (j = 0; j < 4; ++j) {
    double frac = j == 0 ? 0.0 : (j == 3 ? 1.0 : 0.5);
    for (i = 0; i < AMCG_N_STATE; ++i) stage[i] = j == 0 ? x[i] : x[i] + frac * s->h * k[j - 1][i];
    ts = t + frac * s->h;
    if (j > 0) {
      double r_unused[AMCG_N_REFERENCE];
      amcg_signals(&ts, s->params, r_unused, w);
    }
    amcg_plant_rhs(stage, u, w, plant, k[j], health);
  }
  for (i = 0; i < AMCG_N_STATE; ++i) x[i] += s->h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
  return code;
}

static double distance(const double *a, const double *b) {
  double d = 0.0;
  int i;
  for (i = 0; i < 3; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return sqrt(d);
}

int main(int argc, char **argv) {
  params_t p;
  scenario s;
  double x[AMCG_N_STATE], before[AMCG_N_STATE], scratch[AMCG_N_STATE], diag[AMCG_N_DIAGNOSTICS], r[AMCG_N_REFERENCE];
  double p_e[3] = {0.0, 0.0, 0.0};
  double ee_max = 0.0, ee_sq = 0.0, uav_max = 0.0, uav_sq = 0.0, t = 0.0;
  long steps, k, n_after = 0;
  int i;
  if (argc < 2 || (steps = atol(argv[1])) < 1) {
    fprintf(stderr, "usage: %s STEPS [SCENARIO_FILE]\n", argv[0]);
    return 2;
  }
  if (!read_scenario(argc > 2 ? argv[2] : "build/firmware_scenario.txt", &s)) {
    fprintf(stderr, "%s: cannot read the scenario file\n", argv[0]);
    return 2;
  }
  controller_params(s.params, &p);
  if (CTRL(params_check)(&p) != 0) {
    fprintf(stderr, "%s: the scenario's controller parameters are unusable\n", argv[0]);
    return 2;
  }
  for (i = 0; i < AMCG_N_STATE; ++i) x[i] = s.x0[i];
  /* Sample k measures the errors at t_k = k h, then (for k < steps) advances to t_k+1. */
  for (k = 0; k <= steps; ++k) {
    double ee, uav;
    int code;
    t = (double)k * s.h;
    for (i = 0; i < AMCG_N_STATE; ++i) before[i] = scratch[i] = x[i];
    code = control_step(&p, &s, t, k < steps ? x : scratch, diag, r); /* the last sample only measures */
    if (code != 0) {
      printf("stopped at t = %.6f s: %s\n", t, CTRL(error_name)(code));
      return 1;
    }
    true_end_effector(s.params + AMCG_CLOSED_LOOP_PLANT_OFFSET, before, p_e);
    ee = distance(p_e, r);           /* p_e - p_e*, the true end-effector at t_k */
    uav = distance(before, r + 9);   /* p - p* */
    if (t >= s.transient - 1e-9) {
      ee_max = ee > ee_max ? ee : ee_max;
      uav_max = uav > uav_max ? uav : uav_max;
      ee_sq += ee * ee;
      uav_sq += uav * uav;
      n_after++;
    }
  }
  printf("steps %ld\nt_end %.17g\n", steps, t);
  printf("p_final %.17g %.17g %.17g\n", before[0], before[1], before[2]);
  printf("p_e_final %.17g %.17g %.17g\n", p_e[0], p_e[1], p_e[2]);
  printf("ee_error_max %.17g\nee_error_rms %.17g\n", ee_max, n_after ? sqrt(ee_sq / (double)n_after) : 0.0);
  printf("uav_error_max %.17g\nuav_error_rms %.17g\n", uav_max, n_after ? sqrt(uav_sq / (double)n_after) : 0.0);
  return 0;
}
