/* Fuzz both controller units with random and extreme inputs (NaN, inf, huge, tiny, subnormal),
 * under AddressSanitizer and UndefinedBehaviorSanitizer. Fails (exit 1) if a step returns an
 * unknown code, an output is not finite, or an error leaves anything but the safe output.
 *   fuzz ITERATIONS */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "amcg32_controller.h"
#include "amcg_controller.h"

static uint64_t state = 0x9E3779B97F4A7C15ull;

static uint64_t next(void) { /* xorshift64* */
  state ^= state >> 12;
  state ^= state << 25;
  state ^= state >> 27;
  return state * 0x2545F4914F6CDD1Dull;
}

static double uniform(double lo, double hi) { return lo + (hi - lo) * (double)(next() >> 11) * 0x1.0p-53; }

static double special_double(void) {
  static const double table[] = {NAN, INFINITY, -INFINITY, 0.0, -0.0, DBL_MIN / 4, -DBL_MIN / 4, DBL_MAX,
                                 -DBL_MAX, 1e300, -1e300, 1e-300, 1e-310, 1e30, -1e30};
  return table[next() % (sizeof table / sizeof table[0])];
}

static float special_float(void) {
  static const float table[] = {NAN, INFINITY, -INFINITY, 0.0f, -0.0f, FLT_MIN / 4, -FLT_MIN / 4, FLT_MAX,
                                -FLT_MAX, 1e30f, -1e30f, 1e-30f, 1e-40f, 1e20f, -1e20f};
  return table[next() % (sizeof table / sizeof table[0])];
}

/* A plausible state and reference near hover, then some entries replaced by extremes. */
static void draw(double x[18], double r[13], float xf[18], float rf[13]) {
  int mode = (int)(next() % 4), i;
  const double q0[3] = {0.0, -0.5, 2.0}, pe0[3] = {0.29, 0.1, -0.01};
  for (i = 0; i < 18; ++i) x[i] = uniform(-0.3, 0.3);
  for (i = 0; i < 3; ++i) x[6 + i] = q0[i] + uniform(-0.4, 0.4);
  for (i = 0; i < 13; ++i) r[i] = uniform(-0.5, 0.5);
  for (i = 0; i < 3; ++i) r[i] = pe0[i] + uniform(-0.05, 0.05);
  if (mode == 1) /* wide random */
    for (i = 0; i < 18; ++i) x[i] = uniform(-1e3, 1e3);
  for (i = 0; i < 18; ++i) xf[i] = (float)x[i];
  for (i = 0; i < 13; ++i) rf[i] = (float)r[i];
  if (mode >= 2) { /* a few extreme entries */
    int hits = 1 + (int)(next() % 4), h;
    for (h = 0; h < hits; ++h) {
      int j = (int)(next() % 31);
      double v = special_double();
      float vf = special_float();
      if (j < 18) { x[j] = v; xf[j] = vf; } else { r[j - 18] = v; rf[j - 18] = vf; }
    }
  }
}

/* The documented safe output: zero torques, T = min((M + m) g, T_max), 0 where that is unusable. */
/* The codes of the units: AMCG_OK and the errors up to AMCG_ERR_VC_DOWN. */
#define N_CODES (AMCG_ERR_VC_DOWN + 1)

static double safe_thrust(double hover, double t_max) {
  if (!isfinite(hover) || hover < 0.0) hover = 0.0;
  return hover < t_max ? hover : (isfinite(t_max) && t_max > 0.0 ? t_max : 0.0);
}

static int check(int code, const double *u, double thrust) {
  int i;
  if (code < 0 || code >= N_CODES) return 0;
  for (i = 0; i < 7; ++i)
    if (!isfinite(u[i])) return 0;
  if (code != 0)
    for (i = 0; i < 7; ++i)
      if (u[i] != (i == 3 ? thrust : 0.0)) return 0;
  return 1;
}

int main(int argc, char **argv) {
  long n = argc > 1 ? atol(argv[1]) : 1000000, k, codes[2][N_CODES] = {{0}};
  amcg_params pd, pd_bad;
  amcg32_params pf, pf_bad;
  amcg_params_default(&pd);
  amcg32_params_default(&pf);
  for (k = 0; k < n; ++k) {
    double x[18], r[13], u[7], uf_d[7];
    float xf[18], rf[13], uf[7];
    const amcg_params *p = &pd;
    const amcg32_params *q = &pf;
    int cd, cf, i;
    draw(x, r, xf, rf);
    if (next() % 64 == 0) { /* now and then an unusable parameter */
      pd_bad = pd;
      pf_bad = pf;
      pd_bad.m = special_double();
      pf_bad.k_P = special_float();
      p = &pd_bad;
      q = &pf_bad;
    }
    cd = amcg_controller_step(p, x, r, u);
    cf = amcg32_controller_step(q, xf, rf, uf);
    for (i = 0; i < 7; ++i) uf_d[i] = (double)uf[i];
    if (!check(cd, u, safe_thrust((p->M + p->m) * p->g, p->T_max))) {
      fprintf(stderr, "double unit: bad output at iteration %ld (code %d)\n", k, cd);
      return 1;
    }
    if (!check(cf, uf_d, (double)(float)safe_thrust((double)((q->M + q->m) * q->g), (double)q->T_max))) {
      fprintf(stderr, "float unit: bad output at iteration %ld (code %d)\n", k, cf);
      return 1;
    }
    if (cd < 0 || cd >= N_CODES || cf < 0 || cf >= N_CODES) {
      fprintf(stderr, "unknown code %d / %d at iteration %ld\n", cd, cf, k);
      return 1;
    }
    codes[0][cd]++;
    codes[1][cf]++;
  }
  printf("iterations %ld\n", n);
  for (k = 0; k < N_CODES; ++k) printf("code %ld: double %ld float %ld\n", k, codes[0][k], codes[1][k]);
  return 0;
}
