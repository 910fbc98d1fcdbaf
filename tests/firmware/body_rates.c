/* The units' gyro helper on rows from stdin: "N" then N rows of theta (3) and omega (3).
 * Prints, per row: the double unit's code and theta_dot, then the float unit's. */
#include <stdio.h>

#include "amcg32_controller.h"
#include "amcg_controller.h"

int main(void) {
  int n, k, i;
  if (scanf("%d", &n) != 1) return 2;
  for (k = 0; k < n; ++k) {
    double theta[3], omega[3], rates[3];
    float theta_f[3], omega_f[3], rates_f[3];
    int cd, cf;
    for (i = 0; i < 3; ++i) if (scanf("%lf", &theta[i]) != 1) return 2;
    for (i = 0; i < 3; ++i) if (scanf("%lf", &omega[i]) != 1) return 2;
    for (i = 0; i < 3; ++i) { theta_f[i] = (float)theta[i]; omega_f[i] = (float)omega[i]; }
    cd = amcg_theta_dot_from_body_rates(theta, omega, rates);
    cf = amcg32_theta_dot_from_body_rates(theta_f, omega_f, rates_f);
    printf("%d %.17g %.17g %.17g %d %.9g %.9g %.9g\n", cd, rates[0], rates[1], rates[2], cf, (double)rates_f[0],
           (double)rates_f[1], (double)rates_f[2]);
  }
  return 0;
}
