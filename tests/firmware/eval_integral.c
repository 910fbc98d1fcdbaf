/* Both units of a controller with states on a run from stdin: "N dt" then N rows of x (18) and
 * r (13). Each unit keeps its own state struct (the caller owns it), reset once, and steps by dt
 * at each row: the sampled control of a flight computer. Prints, per row: the double unit's code,
 * u (7) and states after the step, then the float unit's. UNIT_D and UNIT_F name the units'
 * prefixes, UNIT_HEADER_D and UNIT_HEADER_F their headers. */
#include <stdio.h>

#include UNIT_HEADER_D
#include UNIT_HEADER_F

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define D(name) CAT(UNIT_D, name)
#define F(name) CAT(UNIT_F, name)
#define N_C ((int)(sizeof(((D(_state) *)0)->c) / sizeof(double)))

int main(void) {
  D(_params) pd;
  F(_params) pf;
  D(_state) sd;
  F(_state) sf;
  int n, k, i;
  double dt;
  D(_params_default)(&pd);
  F(_params_default)(&pf);
  D(_state_reset)(&sd);
  F(_state_reset)(&sf);
  if (scanf("%d %lf", &n, &dt) != 2) return 2;
  for (k = 0; k < n; ++k) {
    double x[18], r[13], u[7];
    float xf[18], rf[13], uf[7];
    int cd, cf;
    for (i = 0; i < 18; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
    for (i = 0; i < 13; ++i) if (scanf("%lf", &r[i]) != 1) return 2;
    for (i = 0; i < 18; ++i) xf[i] = (float)x[i];
    for (i = 0; i < 13; ++i) rf[i] = (float)r[i];
    cd = D(_controller_step)(&pd, &sd, x, r, dt, u);
    cf = F(_controller_step)(&pf, &sf, xf, rf, (float)dt, uf);
    printf("%d", cd);
    for (i = 0; i < 7; ++i) printf(" %.17g", u[i]);
    for (i = 0; i < N_C; ++i) printf(" %.17g", sd.c[i]);
    printf(" %d", cf);
    for (i = 0; i < 7; ++i) printf(" %.9g", (double)uf[i]);
    for (i = 0; i < N_C; ++i) printf(" %.9g", (double)sf.c[i]);
    printf("\n");
  }
  return 0;
}
