/* Both controller units of one arm on states from stdin: "N" then N rows of x (18) and r (13).
 * Prints, per row: the double unit's code and u, then the float unit's code and u.
 * Arguments NAME=VALUE change a gain of the default parameters (eps, eps_bar, lambda2_star).
 * The units are the paper arm's (amcg, amcg32) unless UNIT_D and UNIT_F name another arm's
 * prefixes, with UNIT_HEADER_D and UNIT_HEADER_F their headers. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef UNIT_D
#define UNIT_D amcg
#define UNIT_F amcg32
#define UNIT_HEADER_D "amcg_controller.h"
#define UNIT_HEADER_F "amcg32_controller.h"
#endif
#include UNIT_HEADER_D
#include UNIT_HEADER_F

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define D(name) CAT(UNIT_D, name)
#define F(name) CAT(UNIT_F, name)

#define GAIN(name) {#name, offsetof(D(_params), name), offsetof(F(_params), name)}
static const struct {
  const char *name;
  size_t in_double, in_float;
} GAINS[] = {GAIN(eps), GAIN(eps_bar), GAIN(lambda2_star)};

static int set_gain(const char *arg, D(_params) *pd, F(_params) *pf) {
  size_t k;
  const char *eq = strchr(arg, '=');
  for (k = 0; eq && k < sizeof GAINS / sizeof GAINS[0]; ++k)
    if (strlen(GAINS[k].name) == (size_t)(eq - arg) && strncmp(arg, GAINS[k].name, (size_t)(eq - arg)) == 0) {
      double v = atof(eq + 1);
      *(double *)((char *)pd + GAINS[k].in_double) = v;
      *(float *)((char *)pf + GAINS[k].in_float) = (float)v;
      return 1;
    }
  return 0;
}

int main(int argc, char **argv) {
  D(_params) pd;
  F(_params) pf;
  int n, k, i;
  D(_params_default)(&pd);
  F(_params_default)(&pf);
  for (i = 1; i < argc; ++i)
    if (!set_gain(argv[i], &pd, &pf)) return 2;
  if (scanf("%d", &n) != 1) return 2;
  for (k = 0; k < n; ++k) {
    double x[18], r[13], u[7];
    float xf[18], rf[13], uf[7];
    int cd, cf;
    for (i = 0; i < 18; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
    for (i = 0; i < 13; ++i) if (scanf("%lf", &r[i]) != 1) return 2;
    for (i = 0; i < 18; ++i) xf[i] = (float)x[i];
    for (i = 0; i < 13; ++i) rf[i] = (float)r[i];
    cd = D(_controller_step)(&pd, x, r, u);
    cf = F(_controller_step)(&pf, xf, rf, uf);
    printf("%d", cd);
    for (i = 0; i < 7; ++i) printf(" %.17g", u[i]);
    printf(" %d", cf);
    for (i = 0; i < 7; ++i) printf(" %.9g", (double)uf[i]);
    printf("\n");
  }
  return 0;
}
