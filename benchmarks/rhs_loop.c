#define _POSIX_C_SOURCE 199309L
/* Closed-loop RHS (controller plus plant) in a C loop: nanoseconds per evaluation.
 * Built and run by benchmarks/bench_core.py, which passes the parameter vector on stdin. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "amcg_model.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
  double params[AMCG_N_CLOSED_LOOP_PARAMS], x[AMCG_N_STATE], xd[AMCG_N_STATE], u[7], w[9], r[13], d[AMCG_N_DIAGNOSTICS];
  double t = 0.0, sink = 0.0, best = 1e30;
  long n = argc > 1 ? atol(argv[1]) : 200000, k;
  int i, rep;
  for (i = 0; i < AMCG_N_CLOSED_LOOP_PARAMS; ++i)
    if (scanf("%lf", &params[i]) != 1) return 2;
  for (i = 0; i < AMCG_N_STATE; ++i)
    if (scanf("%lf", &x[i]) != 1) return 2;
  for (rep = 0; rep < 5; ++rep) {
    double start = now(), elapsed;
    for (k = 0; k < n; ++k) {
      t = 1e-6 * (double)k;
      amcg_cl_rhs_quadratic(&t, x, params, xd, u, w, r, d);
      sink += xd[17];
      x[0] += 1e-15 * xd[0]; /* a data dependence, so the loop cannot be hoisted */
    }
    elapsed = (now() - start) / (double)n;
    if (elapsed < best) best = elapsed;
  }
  printf("%.1f %g\n", best * 1e9, sink);
  return 0;
}
