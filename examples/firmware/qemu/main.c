/* On an emulated Cortex-M4F: the single-precision controller on states recorded from the default
 * scenario (build/qemu_states.h). Each line: the row, the return code and the seven outputs as
 * raw IEEE-754 bits, so nothing is promoted to double for printing. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "amcg32_controller.h"
#include "qemu_states.h"

int main(void) {
  amcg32_params p;
  int k, i;
  amcg32_params_default(&p);
  for (k = 0; k < N_RECORDED; ++k) {
    float u[AMCG32_N_INPUT];
    int code = amcg32_controller_step(&p, recorded_x[k], recorded_r[k], u);
    printf("row %d code %d", k, code);
    for (i = 0; i < AMCG32_N_INPUT; ++i) {
      uint32_t bits;
      memcpy(&bits, &u[i], sizeof bits);
      printf(" %08lx", (unsigned long)bits);
    }
    printf("\n");
  }
  printf("done\n");
  return 0;
}
