/* Closed-loop RHS in a C loop: nanoseconds per evaluation, best of five: the fused controller
 * and plant (reference given), then the full closed loop with reference and wind.
 * Built twice by benchmarks/bench_core.py: on generated/ (this project's emitter) and, with
 * -DCASADI_BASELINE, on CasADi's own code generation of the same functions. The parameter
 * vectors and the state come on stdin. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#ifdef CASADI_BASELINE
#include "baseline.h"
#define casadi_real double
static casadi_int iw[SZ_IW];
static double w[SZ_W];
#else
#include "amcg_model.h"
#endif

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
  double plant[15], gains[8], limits[3], params[200], x[18], r[13], xd[18], u[7], dist[9], diag[16];
  double t = 0.0, sink = 0.0, best_pair = 1e30, best_full = 1e30;
  int n_params, i, rep;
  long n = argc > 1 ? atol(argv[1]) : 200000, k;
  if (scanf("%d", &n_params) != 1) return 2;
  for (i = 0; i < 15; ++i) if (scanf("%lf", &plant[i]) != 1) return 2;
  for (i = 0; i < 8; ++i) if (scanf("%lf", &gains[i]) != 1) return 2;
  for (i = 0; i < 3; ++i) if (scanf("%lf", &limits[i]) != 1) return 2;
  for (i = 0; i < n_params; ++i) if (scanf("%lf", &params[i]) != 1) return 2;
  for (i = 0; i < 18; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
  for (i = 0; i < 13; ++i) if (scanf("%lf", &r[i]) != 1) return 2;
  for (i = 0; i < 9; ++i) dist[i] = 0.0;
  for (rep = 0; rep < 5; ++rep) {
    double start = now(), elapsed;
    for (k = 0; k < n; ++k) {
#ifdef CASADI_BASELINE
      const double *a1[6] = {x, r, dist, plant, gains, limits};
      double *r1[3] = {xd, u, diag};
      closed_loop_quadratic(a1, r1, iw, w, 0);
#else
      amcg_closed_loop_quadratic(x, r, dist, plant, gains, limits, xd, u, diag);
#endif
      sink += xd[17];
      x[0] += 1e-15 * xd[0]; /* a data dependence, so nothing is hoisted out of the loop */
    }
    elapsed = (now() - start) / (double)n;
    if (elapsed < best_pair) best_pair = elapsed;
    start = now();
    for (k = 0; k < n; ++k) {
      t = 1e-6 * (double)k;
#ifdef CASADI_BASELINE
      {
        const double *a[3] = {&t, x, params};
        double *res[5] = {xd, u, dist, r, diag};
        cl_rhs_quadratic(a, res, iw, w, 0);
      }
#else
      amcg_cl_rhs_quadratic(&t, x, params, xd, u, dist, r, diag);
#endif
      sink += xd[17];
      x[0] += 1e-15 * xd[0];
    }
    elapsed = (now() - start) / (double)n;
    if (elapsed < best_full) best_full = elapsed;
  }
  printf("%.1f %.1f %g\n", best_pair * 1e9, best_full * 1e9, sink);
  return 0;
}
