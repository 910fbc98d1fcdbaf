/* amcg_params_check on the default parameters with some fields changed: NAME=VALUE arguments.
 * Prints the double unit's code, then the float unit's. Built as C by gcc and, to prove the
 * headers' extern "C" guards, as C++ by g++ against the same gcc-built units. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "amcg32_controller.h"
#include "amcg_controller.h"

#define ENTRY(name) {#name, offsetof(amcg_params, name), offsetof(amcg32_params, name)},
static const struct {
  const char *name;
  size_t in_double, in_float;
} FIELDS[] = {AMCG_PARAMS_FIELDS(ENTRY)};

int main(int argc, char **argv) {
  amcg_params pd;
  amcg32_params pf;
  int i;
  size_t k;
  amcg_params_default(&pd);
  amcg32_params_default(&pf);
  for (i = 1; i < argc; ++i) {
    const char *eq = strchr(argv[i], '=');
    int found = 0;
    size_t len = eq ? (size_t)(eq - argv[i]) : 0;
    for (k = 0; eq && k < sizeof FIELDS / sizeof FIELDS[0]; ++k)
      if (strlen(FIELDS[k].name) == len && strncmp(argv[i], FIELDS[k].name, len) == 0) {
        double v = strtod(eq + 1, NULL);
        *(double *)((char *)&pd + FIELDS[k].in_double) = v;
        *(float *)((char *)&pf + FIELDS[k].in_float) = (float)v;
        found = 1;
      }
    if (!found) return 2;
  }
  printf("%d %d\n", amcg_params_check(&pd), amcg32_params_check(&pf));
  return 0;
}
