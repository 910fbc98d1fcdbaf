/* Both controller units on states from stdin: "N" then N rows of x (18) and r (13).
 * Prints, per row: the double unit's code and u, then the float unit's code and u. */
#include <stdio.h>

#include "amcg32_controller.h"
#include "amcg_controller.h"

int main(void) {
  amcg_params pd;
  amcg32_params pf;
  int n, k, i;
  amcg_params_default(&pd);
  amcg32_params_default(&pf);
  if (scanf("%d", &n) != 1) return 2;
  for (k = 0; k < n; ++k) {
    double x[18], r[13], u[7];
    float xf[18], rf[13], uf[7];
    int cd, cf;
    for (i = 0; i < 18; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
    for (i = 0; i < 13; ++i) if (scanf("%lf", &r[i]) != 1) return 2;
    for (i = 0; i < 18; ++i) xf[i] = (float)x[i];
    for (i = 0; i < 13; ++i) rf[i] = (float)r[i];
    cd = amcg_controller_step(&pd, x, r, u);
    cf = amcg32_controller_step(&pf, xf, rf, uf);
    printf("%d", cd);
    for (i = 0; i < 7; ++i) printf(" %.17g", u[i]);
    printf(" %d", cf);
    for (i = 0; i < 7; ++i) printf(" %.9g", (double)uf[i]);
    printf("\n");
  }
  return 0;
}
