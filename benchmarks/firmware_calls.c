/* Calls a controller K times on one state, for callgrind's instruction count per call.
 * Default: the firmware unit (amcg_, or amcg32_ with -DAMCG_F32); with -DCASADI_BASELINE, CasADi's
 * own code generation of the same SX controller, called through its standard interface. */
#include <stdio.h>
#include <stdlib.h>

#if defined(CASADI_BASELINE)
#include "baseline.h"
static casadi_int iw[SZ_IW + 1];
static double w[SZ_W + 1];
typedef double real_t;
#elif defined(AMCG_F32)
#include "amcg32_controller.h"
typedef float real_t;
#else
#include "amcg_controller.h"
typedef double real_t;
#endif

int main(int argc, char **argv) {
  long k, n = argc > 1 ? atol(argv[1]) : 1000;
  real_t x[18], r[13], u[7], sink = 0;
  int i;
  double v;
  for (i = 0; i < 18; ++i) { if (scanf("%lf", &v) != 1) return 2; x[i] = (real_t)v; }
  for (i = 0; i < 13; ++i) { if (scanf("%lf", &v) != 1) return 2; r[i] = (real_t)v; }
#if defined(CASADI_BASELINE)
  {
    double gains[8], plant[15], limits[3], diag[16];
    for (i = 0; i < 8; ++i) if (scanf("%lf", &gains[i]) != 1) return 2;
    for (i = 0; i < 15; ++i) if (scanf("%lf", &plant[i]) != 1) return 2;
    for (i = 0; i < 3; ++i) if (scanf("%lf", &limits[i]) != 1) return 2;
    for (k = 0; k < n; ++k) {
      const double *arg[5] = {x, r, gains, plant, limits};
      double *res[2] = {u, diag};
      control_quadratic(arg, res, iw, w, 0);
      sink += u[3];
    }
  }
#elif defined(AMCG_F32)
  {
    amcg32_params p;
    amcg32_params_default(&p);
    for (k = 0; k < n; ++k) { amcg32_controller_step(&p, x, r, u); sink += u[3]; }
  }
#else
  {
    amcg_params p;
    amcg_params_default(&p);
    for (k = 0; k < n; ++k) { amcg_controller_step(&p, x, r, u); sink += u[3]; }
  }
#endif
  printf("%g\n", (double)sink);
  return 0;
}
