/*
 * aerialmanip-cg firmware controller unit.
 *
 * GENERATED FILE: DO NOT EDIT. Regenerate with `make codegen` (python -m derive.codegen).
 * Generated from:
 *   derive/__init__.py
 *   derive/arms.py
 *   derive/c_emitter.py
 *   derive/closed_loop.py
 *   derive/codegen.py
 *   derive/controllers/__init__.py
 *   derive/controllers/paper.py
 *   derive/drag.py
 *   derive/dynamics.py
 *   derive/firmware.py
 *   derive/kinematics.py
 *   derive/layout.py
 *   derive/links.py
 *   derive/plant.py
 *   derive/rotors.py
 *   derive/saturation.py
 *   derive/sympy_to_casadi.py
 *   arms/paper.toml
 *   scenarios/default.toml (params_default)
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: float.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   control_quadratic: 374
 *   euler_rates: 19
 */

#include <math.h>

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the input and output checks rely on IEEE NaN and infinity: compile without -ffast-math"
#endif

#include "amcg32_controller.h"

static void amcg32_control_eval(const float x[restrict 18], const float r[restrict 13], const amcg32_params *restrict p, float u[restrict 7], float diagnostics[restrict 11]) {
  float a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15;
  float a16, a17, a18, a19, a20, a21, a22, a23, a24, a25, a26, a27, a28, a29, a30, a31;
  float a32, a33, a34, a35, a36, a37, a38, a39, a40, a41, a42, a43, a44, a45, a46, a47;
  float a48, a49, a50, a51;
  a0 = x[8];
  a1 = sinf(a0);
  a2 = x[7];
  a3 = cosf(a2);
  a4 = p->l3;
  a5 = a4 * a3;
  a6 = a5 * a1;
  a2 = sinf(a2);
  a0 = cosf(a0);
  a7 = a4 * a0;
  a8 = p->l2;
  a9 = a8 + a7;
  a10 = a9 * a2;
  a11 = p->p_b_z;
  a12 = p->l1;
  a11 = a12 + a11;
  a11 = a11 - a10;
  a11 = a11 - a6;
  a12 = x[3];
  a13 = sinf(a12);
  a14 = x[5];
  a15 = cosf(a14);
  a16 = a15 * a13;
  a17 = sinf(a14);
  a18 = cosf(a12);
  a19 = a18 * a17;
  a20 = x[4];
  a21 = sinf(a20);
  a22 = a19 * a21;
  a22 = a22 - a16;
  a23 = a22 * a11;
  a24 = a4 * a2;
  a24 = a24 * a1;
  a9 = a9 * a3;
  a25 = a9 - a24;
  a26 = x[6];
  a27 = sinf(a26);
  a28 = a25 * a27;
  a29 = p->p_b_y;
  a29 = a29 + a28;
  a30 = a13 * a17;
  a31 = a30 * a21;
  a32 = a18 * a15;
  a31 = a32 + a31;
  a33 = a31 * a29;
  a26 = cosf(a26);
  a25 = a25 * a26;
  a34 = p->p_b_x;
  a34 = a34 + a25;
  a35 = cosf(a20);
  a17 = a35 * a17;
  a36 = a17 * a34;
  a33 = a36 + a33;
  a23 = a33 + a23;
  a33 = x[1];
  a23 = a33 + a23;
  diagnostics[1] = a23;
  a36 = r[1];
  a23 = a23 - a36;
  a36 = p->k1_star;
  a37 = p->eps_bar;
  a38 = a37 * a36;
  a39 = p->lambda1_star;
  a38 = a38 / a39;
  a23 = a38 * a23;
  a23 = (a23 < ((float)-1.0f) ? ((float)-1.0f) : a23);
  a23 = (1.0f < a23 ? 1.0f : a23);
  a40 = fabsf(a23);
  a40 = 2.0f - a40;
  a23 = a23 * a40;
  a23 = a39 * a23;
  a10 = a10 + a6;
  a40 = a10 * a27;
  a41 = x[16];
  a42 = a40 * a41;
  a43 = x[15];
  a44 = a25 * a43;
  a42 = a44 - a42;
  a7 = a7 * a2;
  a6 = a6 + a7;
  a7 = a6 * a27;
  a27 = x[17];
  a44 = a7 * a27;
  a42 = a42 - a44;
  a44 = x[14];
  a45 = a21 * a44;
  a46 = x[12];
  a45 = a46 - a45;
  a47 = a45 * a11;
  a48 = a18 * a35;
  a49 = a48 * a44;
  a50 = x[13];
  a51 = a13 * a50;
  a49 = a49 - a51;
  a51 = a49 * a34;
  a47 = a51 - a47;
  a42 = a47 + a42;
  a47 = a31 * a42;
  a10 = a10 * a26;
  a51 = a10 * a41;
  a43 = a28 * a43;
  a43 = a43 + a51;
  a6 = a6 * a26;
  a26 = a6 * a27;
  a26 = a43 + a26;
  a43 = a49 * a29;
  a13 = a35 * a13;
  a49 = a13 * a44;
  a18 = a18 * a50;
  a18 = a18 + a49;
  a49 = a18 * a11;
  a43 = a49 - a43;
  a26 = a43 - a26;
  a43 = a17 * a26;
  a43 = a43 + a47;
  a5 = a5 * a0;
  a5 = a24 - a5;
  a27 = a5 * a27;
  a9 = a24 - a9;
  a24 = a9 * a41;
  a24 = a24 + a27;
  a18 = a18 * a34;
  a27 = a45 * a29;
  a18 = a27 - a18;
  a18 = a18 + a24;
  a24 = a22 * a18;
  a24 = a43 + a24;
  a27 = x[10];
  a24 = a27 + a24;
  diagnostics[4] = a24;
  a41 = r[4];
  a24 = a24 - a41;
  a23 = a24 + a23;
  a24 = p->lambda2_star;
  a41 = a37 * a24;
  a43 = p->k2_star;
  a37 = a37 * a43;
  a37 = a37 / a41;
  a23 = a37 * a23;
  a23 = (a23 < ((float)-1.0f) ? ((float)-1.0f) : a23);
  a23 = (1.0f < a23 ? 1.0f : a23);
  a45 = fabsf(a23);
  a45 = 2.0f - a45;
  a23 = a23 * a45;
  a23 = a41 * a23;
  a45 = r[7];
  a47 = p->m;
  a45 = a47 * a45;
  a23 = a45 - a23;
  a17 = a17 * a23;
  a32 = a32 * a21;
  a30 = a30 + a32;
  a32 = a30 * a11;
  a16 = a16 * a21;
  a16 = a16 - a19;
  a19 = a16 * a29;
  a15 = a15 * a35;
  a35 = a15 * a34;
  a19 = a35 + a19;
  a19 = a19 + a32;
  a32 = x[0];
  a19 = a32 + a19;
  diagnostics[0] = a19;
  a35 = r[0];
  a19 = a19 - a35;
  a19 = a38 * a19;
  a19 = (a19 < ((float)-1.0f) ? ((float)-1.0f) : a19);
  a19 = (1.0f < a19 ? 1.0f : a19);
  a35 = fabsf(a19);
  a35 = 2.0f - a35;
  a19 = a19 * a35;
  a19 = a39 * a19;
  a35 = a16 * a42;
  a45 = a15 * a26;
  a35 = a45 + a35;
  a45 = a30 * a18;
  a35 = a35 + a45;
  a45 = x[9];
  a35 = a45 + a35;
  diagnostics[3] = a35;
  a49 = r[3];
  a35 = a35 - a49;
  a19 = a35 + a19;
  a19 = a37 * a19;
  a19 = (a19 < ((float)-1.0f) ? ((float)-1.0f) : a19);
  a19 = (1.0f < a19 ? 1.0f : a19);
  a35 = fabsf(a19);
  a35 = 2.0f - a35;
  a19 = a19 * a35;
  a19 = a41 * a19;
  a35 = r[6];
  a35 = a47 * a35;
  a19 = a35 - a19;
  a15 = a15 * a19;
  a15 = a15 + a17;
  a17 = a21 * a26;
  a26 = a13 * a42;
  a17 = a26 - a17;
  a18 = a48 * a18;
  a17 = a17 + a18;
  a18 = x[11];
  a17 = a18 + a17;
  diagnostics[5] = a17;
  a26 = r[5];
  a17 = a17 - a26;
  a26 = a21 * a34;
  a35 = a13 * a29;
  a26 = a35 - a26;
  a35 = a48 * a11;
  a26 = a26 + a35;
  a35 = x[2];
  a26 = a35 + a26;
  diagnostics[2] = a26;
  a42 = r[2];
  a26 = a26 - a42;
  a26 = a38 * a26;
  a26 = (a26 < ((float)-1.0f) ? ((float)-1.0f) : a26);
  a26 = (1.0f < a26 ? 1.0f : a26);
  a38 = fabsf(a26);
  a38 = 2.0f - a38;
  a26 = a26 * a38;
  a26 = a39 * a26;
  a17 = a17 + a26;
  a17 = a37 * a17;
  a17 = (a17 < ((float)-1.0f) ? ((float)-1.0f) : a17);
  a17 = (1.0f < a17 ? 1.0f : a17);
  a26 = fabsf(a17);
  a26 = 2.0f - a26;
  a17 = a17 * a26;
  a17 = a41 * a17;
  a26 = p->g;
  a37 = r[8];
  a37 = a37 + a26;
  a37 = a47 * a37;
  a17 = a37 - a17;
  a21 = a21 * a17;
  a15 = a15 - a21;
  a21 = a28 * a15;
  a28 = a31 * a23;
  a16 = a16 * a19;
  a16 = a16 + a28;
  a13 = a13 * a17;
  a13 = a16 + a13;
  a16 = a25 * a13;
  a16 = a16 - a21;
  u[0] = a16;
  a16 = a40 * a13;
  a10 = a10 * a15;
  a10 = a10 + a16;
  a16 = a22 * a23;
  a21 = a30 * a19;
  a16 = a21 + a16;
  a21 = a48 * a17;
  a16 = a16 + a21;
  a9 = a9 * a16;
  a9 = a9 - a10;
  u[1] = a9;
  a7 = a7 * a13;
  a6 = a6 * a15;
  a6 = a6 + a7;
  a5 = a5 * a16;
  a5 = a5 - a6;
  u[2] = a5;
  a5 = r[10];
  a5 = a33 - a5;
  a6 = p->eps;
  a7 = a6 * a36;
  a7 = a7 / a39;
  a5 = a7 * a5;
  a5 = (a5 < ((float)-1.0f) ? ((float)-1.0f) : a5);
  a5 = (1.0f < a5 ? 1.0f : a5);
  a9 = fabsf(a5);
  a9 = 2.0f - a9;
  a5 = a5 * a9;
  a5 = a39 * a5;
  a5 = a27 + a5;
  a9 = a6 * a24;
  a6 = a6 * a43;
  a6 = a6 / a9;
  a5 = a6 * a5;
  a5 = (a5 < ((float)-1.0f) ? ((float)-1.0f) : a5);
  a5 = (1.0f < a5 ? 1.0f : a5);
  a10 = fabsf(a5);
  a10 = 2.0f - a10;
  a5 = a5 * a10;
  a5 = a9 * a5;
  a5 = a23 - a5;
  a10 = a5 * a5;
  a21 = r[9];
  a21 = a32 - a21;
  a21 = a7 * a21;
  a21 = (a21 < ((float)-1.0f) ? ((float)-1.0f) : a21);
  a21 = (1.0f < a21 ? 1.0f : a21);
  a22 = fabsf(a21);
  a22 = 2.0f - a22;
  a21 = a21 * a22;
  a21 = a39 * a21;
  a21 = a45 + a21;
  a21 = a6 * a21;
  a21 = (a21 < ((float)-1.0f) ? ((float)-1.0f) : a21);
  a21 = (1.0f < a21 ? 1.0f : a21);
  a22 = fabsf(a21);
  a22 = 2.0f - a22;
  a21 = a21 * a22;
  a21 = a9 * a21;
  a19 = a19 - a21;
  a21 = a19 * a19;
  a10 = a21 + a10;
  a21 = p->M;
  a21 = a21 * a26;
  a17 = a21 + a17;
  a21 = r[11];
  a21 = a35 - a21;
  a7 = a7 * a21;
  a7 = (a7 < ((float)-1.0f) ? ((float)-1.0f) : a7);
  a7 = (1.0f < a7 ? 1.0f : a7);
  a21 = fabsf(a7);
  a21 = 2.0f - a21;
  a7 = a7 * a21;
  a7 = a39 * a7;
  a7 = a18 + a7;
  a6 = a6 * a7;
  a6 = (a6 < ((float)-1.0f) ? ((float)-1.0f) : a6);
  a6 = (1.0f < a6 ? 1.0f : a6);
  a7 = fabsf(a6);
  a7 = 2.0f - a7;
  a6 = a6 * a7;
  a6 = a9 * a6;
  a6 = a17 - a6;
  a7 = a6 * a6;
  a9 = a10 + a7;
  a9 = sqrtf(a9);
  diagnostics[7] = a9;
  a9 = (a9 < 0.0f ? 0.0f : a9);
  a10 = p->T_max;
  a9 = (a10 < a9 ? a10 : a9);
  u[3] = a9;
  a9 = r[12];
  diagnostics[10] = a9;
  a10 = sinf(a9);
  a17 = a10 * a5;
  a18 = cosf(a9);
  a21 = a18 * a19;
  a17 = a21 + a17;
  a21 = a17 * a17;
  a7 = a21 + a7;
  a7 = sqrtf(a7);
  a10 = a10 * a19;
  a5 = a18 * a5;
  a5 = a5 - a10;
  a5 = -a5;
  a5 = atan2f(a5, a7);
  diagnostics[8] = a5;
  a5 = a12 - a5;
  a7 = p->k_D;
  a10 = a7 * a46;
  a5 = a5 + a10;
  a10 = p->k_P;
  a5 = a10 * a5;
  a12 = a11 * a13;
  a18 = a29 * a16;
  a12 = a18 - a12;
  a5 = a12 - a5;
  u[4] = a5;
  a5 = a34 * a16;
  a11 = a11 * a15;
  a5 = a11 - a5;
  a6 = atan2f(a17, a6);
  diagnostics[9] = a6;
  a6 = a20 - a6;
  a11 = a7 * a50;
  a6 = a6 + a11;
  a6 = a10 * a6;
  a5 = a5 - a6;
  u[5] = a5;
  a5 = a29 * a15;
  a6 = a34 * a13;
  a5 = a6 - a5;
  a6 = a14 - a9;
  a9 = a6 - 3.1415927f;
  a9 = a9 / 6.2831855f;
  a9 = ceilf(a9);
  a9 = 6.2831855f * a9;
  a6 = a6 - a9;
  a7 = a7 * a44;
  a6 = a6 + a7;
  a6 = a10 * a6;
  a5 = a5 - a6;
  u[6] = a5;
  a5 = a0 * a2;
  a6 = a3 * a1;
  a5 = a6 + a5;
  a6 = a4 * a5;
  a7 = a2 * a1;
  a0 = a3 * a0;
  a0 = a0 - a7;
  a7 = a4 * a0;
  a3 = a8 * a3;
  a3 = a3 + a7;
  a9 = a3 + a6;
  a9 = a9 * a9;
  a2 = a8 * a2;
  a10 = a7 - a2;
  a10 = a10 - a6;
  a10 = a10 * a10;
  a9 = a10 + a9;
  a9 = sqrtf(a9);
  a7 = a2 + a7;
  a7 = a7 + a6;
  a7 = a7 * a7;
  a10 = a3 - a6;
  a10 = a10 * a10;
  a7 = a10 + a7;
  a7 = sqrtf(a7);
  a7 = 0.5f * a7;
  a7 = a7 * a9;
  a2 = a2 + a6;
  a2 = a2 * a2;
  a2 = 0.5f * a2;
  a6 = a3 * a3;
  a6 = 0.5f * a6;
  a2 = a6 + a2;
  a0 = a0 * a0;
  a6 = a4 * a4;
  a6 = 0.5f * a6;
  a0 = a6 * a0;
  a0 = a2 + a0;
  a2 = a5 * a5;
  a2 = a6 * a2;
  a0 = a0 + a2;
  a0 = a0 + a7;
  a0 = sqrtf(a0);
  a2 = a8 * a4;
  a1 = a2 * a1;
  a1 = fabsf(a1);
  a1 = a1 / a0;
  a2 = fabsf(a3);
  a1 = (a1 < a2 ? a1 : a2);
  a0 = (a2 < a0 ? a0 : a2);
  a0 = a0 / a1;
  diagnostics[6] = a0;
}

static void amcg32_rates_eval(const float theta[3], const float omega[3], float theta_dot[3], float cos_pitch[1]) {
  float a0, a1, a2, a3, a4, a5, a6, a7, a8, a9;
  a0 = theta[1];
  a1 = cosf(a0);
  a2 = theta[0];
  a3 = cosf(a2);
  a4 = a3 / a1;
  a0 = sinf(a0);
  a5 = a4 * a0;
  a6 = omega[2];
  a5 = a5 * a6;
  a2 = sinf(a2);
  a7 = a2 / a1;
  a0 = a7 * a0;
  a8 = omega[1];
  a0 = a0 * a8;
  a9 = omega[0];
  a0 = a9 + a0;
  a0 = a0 + a5;
  theta_dot[0] = a0;
  a0 = a2 * a6;
  a2 = a3 * a8;
  a0 = a2 - a0;
  theta_dot[1] = a0;
  a0 = a4 * a6;
  a2 = a7 * a8;
  a0 = a2 + a0;
  theta_dot[2] = a0;
  a0 = fabsf(a1);
  cos_pitch[0] = a0;
}

void amcg32_params_default(amcg32_params *p) {
  p->M = 1.05f;
  p->J_xx = 0.0082f;
  p->J_xy = 0.0f;
  p->J_xz = 0.0f;
  p->J_yy = 0.0082f;
  p->J_yz = 0.0f;
  p->J_zz = 0.0164f;
  p->m = 0.1f;
  p->p_b_x = 0.1f;
  p->p_b_y = 0.1f;
  p->p_b_z = 0.0f;
  p->l1 = 0.1f;
  p->l2 = 0.2f;
  p->l3 = 0.2f;
  p->g = 9.81f;
  p->k1_star = 2.0f;
  p->k2_star = 40.0f;
  p->lambda1_star = 0.5f;
  p->lambda2_star = 2.0f;
  p->eps_bar = 0.15f;
  p->eps = 0.25f;
  p->k_P = 5.0f;
  p->k_D = 0.1f;
  p->T_max = 30.0f;
  p->K_Q = 2.5f;
  p->v_c_min = 2.0f;
}

/* NaN fails every comparison, so a NaN parameter is caught here too. */
static int params_positive(const amcg32_params *p) {
  return p->M > 0.0f && p->J_xx > 0.0f && p->J_yy > 0.0f && p->J_zz > 0.0f && p->m > 0.0f && p->l1 > 0.0f
      && p->l2 > 0.0f && p->l3 > 0.0f && p->g > 0.0f && p->k1_star > 0.0f && p->k2_star > 0.0f && p->lambda1_star > 0.0f
      && p->lambda2_star > 0.0f && p->eps_bar > 0.0f && p->eps_bar <= 1.0f && p->eps > 0.0f && p->eps <= 1.0f && p->k_P > 0.0f
      && p->k_D > 0.0f && p->T_max > 0.0f && p->K_Q > 0.0f && p->v_c_min >= 0.0f;
}

/* What only amcg_params_check looks at, once: J_uav positive definite (Sylvester's criterion) and
 * K_Q >= 1, as load_scenario asks. The step needs neither to stay safe (the controller does not
 * use J_uav, and K_Q < 1 fails every step with the safe output), so it does not pay for them. */
static int params_consistent(const amcg32_params *p) {
  const amcg32_real minor2 = p->J_xx * p->J_yy - p->J_xy * p->J_xy;
  const amcg32_real det = p->J_xx * (p->J_yy * p->J_zz - p->J_yz * p->J_yz)
                     - p->J_xy * (p->J_xy * p->J_zz - p->J_yz * p->J_xz)
                     + p->J_xz * (p->J_xy * p->J_yz - p->J_yy * p->J_xz);
  return minor2 > 0.0f && det > 0.0f && p->K_Q >= 1.0f;
}

int amcg32_params_check(const amcg32_params *p) {
  const amcg32_real finite[] = {p->M, p->J_xx, p->J_xy, p->J_xz, p->J_yy, p->J_yz, p->J_zz, p->m, p->p_b_x, p->p_b_y, p->p_b_z, p->l1, p->l2, p->l3, p->g, p->k1_star, p->k2_star, p->lambda1_star, p->lambda2_star, p->eps_bar, p->eps, p->k_P, p->k_D, p->T_max, p->K_Q, p->v_c_min};
  unsigned i;
  for (i = 0; i < sizeof finite / sizeof finite[0]; ++i)
    if (!isfinite(finite[i])) return AMCG32_ERR_BAD_PARAMS;
  return params_positive(p) && params_consistent(p) ? AMCG32_OK : AMCG32_ERR_BAD_PARAMS;
}

static int all_finite(const amcg32_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* The exact check, on the rare path where the sum of every input is not finite. */
static int check_inputs(const amcg32_params *p, const amcg32_real x[18], const amcg32_real r[13]) {
  if (!all_finite(x, 18) || !all_finite(r, 13)) return AMCG32_ERR_INPUT_NOT_FINITE;
  return amcg32_params_check(p);
}

static void safe_output(const amcg32_params *p, amcg32_real u[7]) {
  amcg32_real hover = (p->M + p->m) * p->g;
  /* Element by element: a loop here becomes a call to memset, which is not libm. */
  u[0] = u[1] = u[2] = u[4] = u[5] = u[6] = 0.0f;
  if (!isfinite(hover) || hover < 0.0f) hover = 0.0f;
  u[3] = hover < p->T_max ? hover : (isfinite(p->T_max) && p->T_max > 0.0f ? p->T_max : 0.0f);
}

int amcg32_controller_step_diagnostics(const amcg32_params *p, const amcg32_real x[18], const amcg32_real r[13],
                                   amcg32_real u[7], amcg32_real diagnostics[11]) {
  /* A sum of all the inputs is finite unless one of them is NaN or infinite (or the sum
   * overflowed, which check_inputs clears): one test on the common path instead of 57. */
  const amcg32_real sum = x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + x[6] + x[7] + x[8] + x[9]
      + x[10] + x[11] + x[12] + x[13] + x[14] + x[15] + x[16] + x[17] + r[0] + r[1]
      + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8] + r[9] + r[10] + r[11]
      + r[12] + p->M + p->J_xx + p->J_xy + p->J_xz + p->J_yy + p->J_yz + p->J_zz + p->m + p->p_b_x
      + p->p_b_y + p->p_b_z + p->l1 + p->l2 + p->l3 + p->g + p->k1_star + p->k2_star + p->lambda1_star + p->lambda2_star
      + p->eps_bar + p->eps + p->k_P + p->k_D + p->T_max + p->K_Q + p->v_c_min;
  amcg32_real u_sum;
  int code;
  if (!(sum - sum == 0.0f) || !params_positive(p)) {
    code = check_inputs(p, x, r);
    if (code != AMCG32_OK) { safe_output(p, u); return code; }
  }
  amcg32_control_eval(x, r, p, u, diagnostics);
  /* NaN fails both comparisons: a singular J (cond J = inf or NaN) is outside Q. */
  if (!(diagnostics[6] <= p->K_Q)) { safe_output(p, u); return AMCG32_ERR_OUTSIDE_Q; }
  if (!(diagnostics[7] >= p->v_c_min)) { safe_output(p, u); return AMCG32_ERR_VC_LOW; }
  /* theta_c = atan2(horizontal, vertical part of v_c): |theta_c| < pi/2 exactly when v_c points up. */
  if (!(diagnostics[9] < 1.5707964f && diagnostics[9] > -1.5707964f)) {
    safe_output(p, u);
    return AMCG32_ERR_VC_DOWN;
  }
  u_sum = u[0] + u[1] + u[2] + u[3] + u[4] + u[5] + u[6];
  if (!(u_sum - u_sum == 0.0f) && !all_finite(u, 7)) { safe_output(p, u); return AMCG32_ERR_OUTPUT_NOT_FINITE; }
  return AMCG32_OK;
}

int amcg32_controller_step(const amcg32_params *p, const amcg32_real x[18], const amcg32_real r[13], amcg32_real u[7]) {
  amcg32_real diagnostics[11];
  return amcg32_controller_step_diagnostics(p, x, r, u, diagnostics);
}


int amcg32_theta_dot_from_body_rates(const amcg32_real theta[3], const amcg32_real omega[3], amcg32_real theta_dot[3]) {
  amcg32_real cos_pitch;
  theta_dot[0] = theta_dot[1] = theta_dot[2] = 0.0f;
  if (!all_finite(theta, 3) || !all_finite(omega, 3)) return AMCG32_ERR_INPUT_NOT_FINITE;
  cos_pitch = cosf(theta[1]);
  if (!(cos_pitch >= AMCG32_MIN_COS_PITCH || cos_pitch <= -AMCG32_MIN_COS_PITCH)) return AMCG32_ERR_EULER_SINGULAR;
  amcg32_rates_eval(theta, omega, theta_dot, &cos_pitch);
  return AMCG32_OK;
}

const char *amcg32_error_name(int code) {
  switch (code) {
    case AMCG32_OK: return "ok";
    case AMCG32_ERR_INPUT_NOT_FINITE: return "input not finite";
    case AMCG32_ERR_BAD_PARAMS: return "bad parameters";
    case AMCG32_ERR_OUTSIDE_Q: return "arm outside Q";
    case AMCG32_ERR_VC_LOW: return "|v_c| below its bound";
    case AMCG32_ERR_OUTPUT_NOT_FINITE: return "output not finite";
    case AMCG32_ERR_VC_DOWN: return "v_c points down";
    case AMCG32_ERR_EULER_SINGULAR: return "Euler rates singular (pitch near +-pi/2)";
    default: return "unknown error";
  }
}
