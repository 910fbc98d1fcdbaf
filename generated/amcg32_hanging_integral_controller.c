/*
 * aerialmanip-cg firmware controller unit, arm 'hanging', controller 'integral'.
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
 *   arms/hanging.toml
 *   derive/controllers/integral.py
 *   scenarios/hanging.toml and the declared gains (params_default)
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: float.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   control_quadratic: 389
 *   euler_rates: 19
 */

#include <math.h>

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the input and output checks rely on IEEE NaN and infinity: compile without -ffast-math"
#endif

#include "amcg32_hanging_integral_controller.h"

static void amcg32_hanging_integral_control_eval(const float x[restrict 18], const float c[restrict 3], const float r[restrict 13], const amcg32_hanging_integral_params *restrict p, float u[restrict 7], float diagnostics[restrict 11], float c_dot[restrict 3]) {
  float a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15;
  float a16, a17, a18, a19, a20, a21, a22, a23, a24, a25, a26, a27, a28, a29, a30, a31;
  float a32, a33, a34, a35, a36, a37, a38, a39, a40, a41, a42, a43, a44, a45, a46, a47;
  float a48, a49, a50, a51, a52;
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
  a11 = p->l1;
  a12 = a11 + a10;
  a12 = a12 + a6;
  a13 = x[6];
  a14 = cosf(a13);
  a15 = a12 * a14;
  a16 = p->p_b_z;
  a16 = a16 - a15;
  a17 = x[3];
  a18 = sinf(a17);
  a19 = x[5];
  a20 = cosf(a19);
  a21 = a20 * a18;
  a22 = sinf(a19);
  a23 = cosf(a17);
  a24 = a23 * a22;
  a25 = x[4];
  a26 = sinf(a25);
  a27 = a24 * a26;
  a27 = a27 - a21;
  a28 = a27 * a16;
  a13 = sinf(a13);
  a12 = a12 * a13;
  a29 = p->p_b_y;
  a29 = a29 + a12;
  a30 = a18 * a22;
  a31 = a30 * a26;
  a32 = a23 * a20;
  a31 = a32 + a31;
  a33 = a31 * a29;
  a34 = a4 * a2;
  a34 = a34 * a1;
  a9 = a9 * a3;
  a35 = p->p_b_x;
  a35 = a35 + a9;
  a35 = a35 - a34;
  a36 = cosf(a25);
  a22 = a36 * a22;
  a37 = a22 * a35;
  a33 = a37 + a33;
  a28 = a33 + a28;
  a33 = x[1];
  a28 = a33 + a28;
  diagnostics[1] = a28;
  a37 = r[1];
  a28 = a28 - a37;
  a37 = p->k1_star;
  a38 = p->eps_bar;
  a39 = a38 * a37;
  a40 = p->lambda1_star;
  a39 = a39 / a40;
  a28 = a39 * a28;
  a28 = (a28 < ((float)-1.0f) ? ((float)-1.0f) : a28);
  a28 = (1.0f < a28 ? 1.0f : a28);
  a41 = fabsf(a28);
  a41 = 2.0f - a41;
  a28 = a28 * a41;
  a28 = a40 * a28;
  a9 = a34 - a9;
  a41 = a9 * a13;
  a42 = x[16];
  a43 = a41 * a42;
  a44 = x[15];
  a45 = a15 * a44;
  a43 = a45 - a43;
  a5 = a5 * a0;
  a5 = a34 - a5;
  a13 = a5 * a13;
  a34 = x[17];
  a45 = a13 * a34;
  a43 = a43 - a45;
  a45 = x[14];
  a46 = a26 * a45;
  a47 = x[12];
  a46 = a47 - a46;
  a48 = a46 * a16;
  a49 = a23 * a36;
  a50 = a49 * a45;
  a51 = x[13];
  a52 = a18 * a51;
  a50 = a50 - a52;
  a52 = a50 * a35;
  a48 = a52 - a48;
  a43 = a48 + a43;
  a48 = a31 * a43;
  a7 = a7 * a2;
  a7 = a6 + a7;
  a52 = a7 * a34;
  a6 = a10 + a6;
  a10 = a6 * a42;
  a10 = a10 + a52;
  a50 = a50 * a29;
  a18 = a36 * a18;
  a52 = a18 * a45;
  a23 = a23 * a51;
  a23 = a23 + a52;
  a52 = a23 * a16;
  a50 = a52 - a50;
  a10 = a50 - a10;
  a50 = a22 * a10;
  a48 = a50 + a48;
  a9 = a9 * a14;
  a42 = a9 * a42;
  a44 = a12 * a44;
  a42 = a44 + a42;
  a5 = a5 * a14;
  a14 = a5 * a34;
  a14 = a42 + a14;
  a23 = a23 * a35;
  a34 = a46 * a29;
  a23 = a34 - a23;
  a14 = a23 + a14;
  a23 = a27 * a14;
  a23 = a48 + a23;
  a34 = x[10];
  a23 = a34 + a23;
  diagnostics[4] = a23;
  a42 = r[4];
  a23 = a23 - a42;
  a23 = a23 + a28;
  a28 = p->lambda2_star;
  a42 = a38 * a28;
  a44 = p->k2_star;
  a38 = a38 * a44;
  a38 = a38 / a42;
  a23 = a38 * a23;
  a23 = (a23 < ((float)-1.0f) ? ((float)-1.0f) : a23);
  a23 = (1.0f < a23 ? 1.0f : a23);
  a46 = fabsf(a23);
  a46 = 2.0f - a46;
  a23 = a23 * a46;
  a23 = a42 * a23;
  a46 = r[7];
  a48 = p->m;
  a46 = a48 * a46;
  a23 = a46 - a23;
  a27 = a27 * a23;
  a32 = a32 * a26;
  a30 = a30 + a32;
  a32 = a30 * a16;
  a21 = a21 * a26;
  a21 = a21 - a24;
  a24 = a21 * a29;
  a20 = a20 * a36;
  a36 = a20 * a35;
  a24 = a36 + a24;
  a24 = a24 + a32;
  a32 = x[0];
  a24 = a32 + a24;
  diagnostics[0] = a24;
  a36 = r[0];
  a24 = a24 - a36;
  a24 = a39 * a24;
  a24 = (a24 < ((float)-1.0f) ? ((float)-1.0f) : a24);
  a24 = (1.0f < a24 ? 1.0f : a24);
  a36 = fabsf(a24);
  a36 = 2.0f - a36;
  a24 = a24 * a36;
  a24 = a40 * a24;
  a36 = a21 * a43;
  a46 = a20 * a10;
  a36 = a46 + a36;
  a46 = a30 * a14;
  a36 = a36 + a46;
  a46 = x[9];
  a36 = a46 + a36;
  diagnostics[3] = a36;
  a50 = r[3];
  a36 = a36 - a50;
  a24 = a36 + a24;
  a24 = a38 * a24;
  a24 = (a24 < ((float)-1.0f) ? ((float)-1.0f) : a24);
  a24 = (1.0f < a24 ? 1.0f : a24);
  a36 = fabsf(a24);
  a36 = 2.0f - a36;
  a24 = a24 * a36;
  a24 = a42 * a24;
  a36 = r[6];
  a36 = a48 * a36;
  a24 = a36 - a24;
  a30 = a30 * a24;
  a27 = a30 + a27;
  a10 = a26 * a10;
  a30 = a18 * a43;
  a10 = a30 - a10;
  a14 = a49 * a14;
  a10 = a10 + a14;
  a14 = x[11];
  a10 = a14 + a10;
  diagnostics[5] = a10;
  a30 = r[5];
  a10 = a10 - a30;
  a30 = a26 * a35;
  a36 = a18 * a29;
  a30 = a36 - a30;
  a36 = a49 * a16;
  a30 = a30 + a36;
  a36 = x[2];
  a30 = a36 + a30;
  diagnostics[2] = a30;
  a43 = r[2];
  a30 = a30 - a43;
  a30 = a39 * a30;
  a30 = (a30 < ((float)-1.0f) ? ((float)-1.0f) : a30);
  a30 = (1.0f < a30 ? 1.0f : a30);
  a39 = fabsf(a30);
  a39 = 2.0f - a39;
  a30 = a30 * a39;
  a30 = a40 * a30;
  a10 = a10 + a30;
  a10 = a38 * a10;
  a10 = (a10 < ((float)-1.0f) ? ((float)-1.0f) : a10);
  a10 = (1.0f < a10 ? 1.0f : a10);
  a30 = fabsf(a10);
  a30 = 2.0f - a30;
  a10 = a10 * a30;
  a10 = a42 * a10;
  a30 = p->g;
  a38 = r[8];
  a38 = a38 + a30;
  a38 = a48 * a38;
  a10 = a38 - a10;
  a38 = a49 * a10;
  a27 = a27 + a38;
  a12 = a12 * a27;
  a31 = a31 * a23;
  a21 = a21 * a24;
  a21 = a21 + a31;
  a18 = a18 * a10;
  a18 = a21 + a18;
  a15 = a15 * a18;
  a12 = a15 + a12;
  u[0] = a12;
  a12 = a41 * a18;
  a15 = a22 * a23;
  a20 = a20 * a24;
  a15 = a20 + a15;
  a20 = a26 * a10;
  a15 = a15 - a20;
  a6 = a6 * a15;
  a6 = a6 + a12;
  a9 = a9 * a27;
  a6 = a9 - a6;
  u[1] = a6;
  a6 = a13 * a18;
  a7 = a7 * a15;
  a6 = a7 + a6;
  a5 = a5 * a27;
  a5 = a5 - a6;
  u[2] = a5;
  a5 = p->xi_max;
  a6 = -a5;
  a7 = c[1];
  a7 = (a7 < a6 ? a6 : a7);
  a7 = (a5 < a7 ? a5 : a7);
  a9 = p->k_I;
  a7 = a9 * a7;
  a12 = r[10];
  a12 = a33 - a12;
  c_dot[1] = a12;
  a7 = a12 + a7;
  a12 = p->eps;
  a13 = a12 * a37;
  a13 = a13 / a40;
  a7 = a13 * a7;
  a7 = (a7 < ((float)-1.0f) ? ((float)-1.0f) : a7);
  a7 = (1.0f < a7 ? 1.0f : a7);
  a20 = fabsf(a7);
  a20 = 2.0f - a20;
  a7 = a7 * a20;
  a7 = a40 * a7;
  a7 = a34 + a7;
  a20 = a12 * a28;
  a12 = a12 * a44;
  a12 = a12 / a20;
  a7 = a12 * a7;
  a7 = (a7 < ((float)-1.0f) ? ((float)-1.0f) : a7);
  a7 = (1.0f < a7 ? 1.0f : a7);
  a21 = fabsf(a7);
  a21 = 2.0f - a21;
  a7 = a7 * a21;
  a7 = a20 * a7;
  a7 = a23 - a7;
  a21 = a7 * a7;
  a22 = c[0];
  a22 = (a22 < a6 ? a6 : a22);
  a22 = (a5 < a22 ? a5 : a22);
  a22 = a9 * a22;
  a23 = r[9];
  a23 = a32 - a23;
  c_dot[0] = a23;
  a22 = a23 + a22;
  a22 = a13 * a22;
  a22 = (a22 < ((float)-1.0f) ? ((float)-1.0f) : a22);
  a22 = (1.0f < a22 ? 1.0f : a22);
  a23 = fabsf(a22);
  a23 = 2.0f - a23;
  a22 = a22 * a23;
  a22 = a40 * a22;
  a22 = a46 + a22;
  a22 = a12 * a22;
  a22 = (a22 < ((float)-1.0f) ? ((float)-1.0f) : a22);
  a22 = (1.0f < a22 ? 1.0f : a22);
  a23 = fabsf(a22);
  a23 = 2.0f - a23;
  a22 = a22 * a23;
  a22 = a20 * a22;
  a22 = a24 - a22;
  a23 = a22 * a22;
  a21 = a23 + a21;
  a23 = p->M;
  a23 = a23 * a30;
  a10 = a23 + a10;
  a23 = c[2];
  a6 = (a23 < a6 ? a6 : a23);
  a5 = (a5 < a6 ? a5 : a6);
  a5 = a9 * a5;
  a6 = r[11];
  a6 = a36 - a6;
  c_dot[2] = a6;
  a5 = a6 + a5;
  a5 = a13 * a5;
  a5 = (a5 < ((float)-1.0f) ? ((float)-1.0f) : a5);
  a5 = (1.0f < a5 ? 1.0f : a5);
  a6 = fabsf(a5);
  a6 = 2.0f - a6;
  a5 = a5 * a6;
  a5 = a40 * a5;
  a5 = a14 + a5;
  a5 = a12 * a5;
  a5 = (a5 < ((float)-1.0f) ? ((float)-1.0f) : a5);
  a5 = (1.0f < a5 ? 1.0f : a5);
  a6 = fabsf(a5);
  a6 = 2.0f - a6;
  a5 = a5 * a6;
  a5 = a20 * a5;
  a5 = a10 - a5;
  a6 = a5 * a5;
  a9 = a21 + a6;
  a9 = sqrtf(a9);
  diagnostics[7] = a9;
  a9 = (a9 < 0.0f ? 0.0f : a9);
  a10 = p->T_max;
  a9 = (a10 < a9 ? a10 : a9);
  u[3] = a9;
  a9 = r[12];
  diagnostics[10] = a9;
  a10 = sinf(a9);
  a12 = a10 * a7;
  a13 = cosf(a9);
  a14 = a13 * a22;
  a12 = a14 + a12;
  a14 = a12 * a12;
  a6 = a14 + a6;
  a6 = sqrtf(a6);
  a10 = a10 * a22;
  a7 = a13 * a7;
  a7 = a7 - a10;
  a7 = -a7;
  a6 = atan2f(a7, a6);
  diagnostics[8] = a6;
  a6 = a17 - a6;
  a7 = p->k_D;
  a10 = a7 * a47;
  a6 = a6 + a10;
  a10 = p->k_P;
  a6 = a10 * a6;
  a13 = a16 * a18;
  a14 = a29 * a27;
  a13 = a14 - a13;
  a6 = a13 - a6;
  u[4] = a6;
  a6 = a35 * a27;
  a13 = a16 * a15;
  a6 = a13 - a6;
  a5 = atan2f(a12, a5);
  diagnostics[9] = a5;
  a5 = a25 - a5;
  a12 = a7 * a51;
  a5 = a5 + a12;
  a5 = a10 * a5;
  a5 = a6 - a5;
  u[5] = a5;
  a5 = a29 * a15;
  a6 = a35 * a18;
  a5 = a6 - a5;
  a6 = a19 - a9;
  a9 = a6 - 3.1415927f;
  a9 = a9 / 6.2831855f;
  a9 = ceilf(a9);
  a9 = 6.2831855f * a9;
  a6 = a6 - a9;
  a7 = a7 * a45;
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
  a9 = a2 + a6;
  a9 = a9 * a9;
  a9 = 0.5f * a9;
  a3 = a3 * a3;
  a3 = 0.5f * a3;
  a3 = a3 + a9;
  a0 = a0 * a0;
  a9 = a4 * a4;
  a9 = 0.5f * a9;
  a0 = a9 * a0;
  a0 = a3 + a0;
  a3 = a5 * a5;
  a3 = a9 * a3;
  a0 = a0 + a3;
  a0 = a0 + a7;
  a0 = sqrtf(a0);
  a3 = a8 * a4;
  a1 = a3 * a1;
  a1 = fabsf(a1);
  a1 = a1 / a0;
  a2 = a11 + a2;
  a2 = a2 + a6;
  a2 = fabsf(a2);
  a1 = (a1 < a2 ? a1 : a2);
  a0 = (a2 < a0 ? a0 : a2);
  a0 = a0 / a1;
  diagnostics[6] = a0;
}

static void amcg32_hanging_integral_rates_eval(const float theta[3], const float omega[3], float theta_dot[3], float cos_pitch[1]) {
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

void amcg32_hanging_integral_params_default(amcg32_hanging_integral_params *p) {
  p->M = 1.05f;
  p->J_xx = 0.0082f;
  p->J_xy = 0.0f;
  p->J_xz = 0.0f;
  p->J_yy = 0.0082f;
  p->J_yz = 0.0f;
  p->J_zz = 0.0164f;
  p->m = 0.1f;
  p->p_b_x = 0.0f;
  p->p_b_y = 0.0f;
  p->p_b_z = ((float)-0.05f);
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
  p->k_I = 0.03f;
  p->xi_max = 2.0f;
  p->T_max = 30.0f;
  p->K_Q = 2.5f;
  p->v_c_min = 2.0f;
}

/* NaN fails every comparison, so a NaN parameter is caught here too. */
static int params_positive(const amcg32_hanging_integral_params *p) {
  return p->M > 0.0f && p->J_xx > 0.0f && p->J_yy > 0.0f && p->J_zz > 0.0f && p->m > 0.0f && p->l1 > 0.0f
      && p->l2 > 0.0f && p->l3 > 0.0f && p->g > 0.0f && p->k1_star > 0.0f && p->k2_star > 0.0f && p->lambda1_star > 0.0f
      && p->lambda2_star > 0.0f && p->eps_bar > 0.0f && p->eps_bar <= 1.0f && p->eps > 0.0f && p->eps <= 1.0f && p->k_P > 0.0f
      && p->k_D > 0.0f && p->k_I >= 0.0f && p->xi_max > 0.0f && p->T_max > 0.0f && p->K_Q > 0.0f && p->v_c_min >= 0.0f;
}

/* What only amcg_params_check looks at, once: J_uav positive definite (Sylvester's criterion) and
 * K_Q >= 1, as load_scenario asks. The step needs neither to stay safe (the controller does not
 * use J_uav, and K_Q < 1 fails every step with the safe output), so it does not pay for them. */
static int params_consistent(const amcg32_hanging_integral_params *p) {
  const amcg32_hanging_integral_real minor2 = p->J_xx * p->J_yy - p->J_xy * p->J_xy;
  const amcg32_hanging_integral_real det = p->J_xx * (p->J_yy * p->J_zz - p->J_yz * p->J_yz)
                     - p->J_xy * (p->J_xy * p->J_zz - p->J_yz * p->J_xz)
                     + p->J_xz * (p->J_xy * p->J_yz - p->J_yy * p->J_xz);
  return minor2 > 0.0f && det > 0.0f && p->K_Q >= 1.0f;
}

int amcg32_hanging_integral_params_check(const amcg32_hanging_integral_params *p) {
  const amcg32_hanging_integral_real finite[] = {p->M, p->J_xx, p->J_xy, p->J_xz, p->J_yy, p->J_yz, p->J_zz, p->m, p->p_b_x, p->p_b_y, p->p_b_z, p->l1, p->l2, p->l3, p->g, p->k1_star, p->k2_star, p->lambda1_star, p->lambda2_star, p->eps_bar, p->eps, p->k_P, p->k_D, p->k_I, p->xi_max, p->T_max, p->K_Q, p->v_c_min};
  unsigned i;
  for (i = 0; i < sizeof finite / sizeof finite[0]; ++i)
    if (!isfinite(finite[i])) return AMCG32_HANGING_INTEGRAL_ERR_BAD_PARAMS;
  return params_positive(p) && params_consistent(p) ? AMCG32_HANGING_INTEGRAL_OK : AMCG32_HANGING_INTEGRAL_ERR_BAD_PARAMS;
}

static int all_finite(const amcg32_hanging_integral_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* The exact check, on the rare path where the sum of every input is not finite. */
static int check_inputs(const amcg32_hanging_integral_params *p, const amcg32_hanging_integral_state *s, const amcg32_hanging_integral_real x[18], const amcg32_hanging_integral_real r[13], amcg32_hanging_integral_real dt) {
  if (!all_finite(x, 18) || !all_finite(r, 13) || !all_finite(s->c, 3)) return AMCG32_HANGING_INTEGRAL_ERR_INPUT_NOT_FINITE;
  if (!(dt >= 0.0f)) return AMCG32_HANGING_INTEGRAL_ERR_BAD_STEP;
  return amcg32_hanging_integral_params_check(p);
}

static void safe_output(const amcg32_hanging_integral_params *p, amcg32_hanging_integral_real u[7]) {
  amcg32_hanging_integral_real hover = (p->M + p->m) * p->g;
  /* Element by element: a loop here becomes a call to memset, which is not libm. */
  u[0] = u[1] = u[2] = u[4] = u[5] = u[6] = 0.0f;
  if (!isfinite(hover) || hover < 0.0f) hover = 0.0f;
  u[3] = hover < p->T_max ? hover : (isfinite(p->T_max) && p->T_max > 0.0f ? p->T_max : 0.0f);
}

int amcg32_hanging_integral_controller_step_diagnostics(const amcg32_hanging_integral_params *p, amcg32_hanging_integral_state *s, const amcg32_hanging_integral_real x[18], const amcg32_hanging_integral_real r[13],
                                   amcg32_hanging_integral_real dt, amcg32_hanging_integral_real u[7], amcg32_hanging_integral_real diagnostics[11]) {
  /* A sum of all the inputs is finite unless one of them is NaN or infinite (or the sum
   * overflowed, which check_inputs clears): one test on the common path instead of 63. */
  const amcg32_hanging_integral_real sum = x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + x[6] + x[7] + x[8] + x[9]
      + x[10] + x[11] + x[12] + x[13] + x[14] + x[15] + x[16] + x[17] + r[0] + r[1]
      + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8] + r[9] + r[10] + r[11]
      + r[12] + s->c[0] + s->c[1] + s->c[2] + dt + p->M + p->J_xx + p->J_xy + p->J_xz + p->J_yy
      + p->J_yz + p->J_zz + p->m + p->p_b_x + p->p_b_y + p->p_b_z + p->l1 + p->l2 + p->l3 + p->g
      + p->k1_star + p->k2_star + p->lambda1_star + p->lambda2_star + p->eps_bar + p->eps + p->k_P + p->k_D + p->k_I + p->xi_max
      + p->T_max + p->K_Q + p->v_c_min;
  amcg32_hanging_integral_real u_sum;
  amcg32_hanging_integral_real c_dot[3], v;
  int code;
  if (!(sum - sum == 0.0f) || !params_positive(p) || !(dt >= 0.0f)) {
    code = check_inputs(p, s, x, r, dt);
    if (code != AMCG32_HANGING_INTEGRAL_OK) { safe_output(p, u); return code; }
  }
  amcg32_hanging_integral_control_eval(x, s->c, r, p, u, diagnostics, c_dot);
  /* NaN fails both comparisons: a singular J (cond J = inf or NaN) is outside Q. */
  if (!(diagnostics[6] <= p->K_Q)) { safe_output(p, u); return AMCG32_HANGING_INTEGRAL_ERR_OUTSIDE_Q; }
  if (!(diagnostics[7] >= p->v_c_min)) { safe_output(p, u); return AMCG32_HANGING_INTEGRAL_ERR_VC_LOW; }
  /* theta_c = atan2(horizontal, vertical part of v_c): |theta_c| < pi/2 exactly when v_c points up. */
  if (!(diagnostics[9] < 1.5707964f && diagnostics[9] > -1.5707964f)) {
    safe_output(p, u);
    return AMCG32_HANGING_INTEGRAL_ERR_VC_DOWN;
  }
  u_sum = u[0] + u[1] + u[2] + u[3] + u[4] + u[5] + u[6];
  if (!(u_sum - u_sum == 0.0f) && !all_finite(u, 7)) { safe_output(p, u); return AMCG32_HANGING_INTEGRAL_ERR_OUTPUT_NOT_FINITE; }
  v = s->c[0] + dt * c_dot[0];
  s->c[0] = v > p->xi_max ? p->xi_max : (v < -p->xi_max ? -p->xi_max : v);
  v = s->c[1] + dt * c_dot[1];
  s->c[1] = v > p->xi_max ? p->xi_max : (v < -p->xi_max ? -p->xi_max : v);
  v = s->c[2] + dt * c_dot[2];
  s->c[2] = v > p->xi_max ? p->xi_max : (v < -p->xi_max ? -p->xi_max : v);
  return AMCG32_HANGING_INTEGRAL_OK;
}

int amcg32_hanging_integral_controller_step(const amcg32_hanging_integral_params *p, amcg32_hanging_integral_state *s, const amcg32_hanging_integral_real x[18], const amcg32_hanging_integral_real r[13], amcg32_hanging_integral_real dt, amcg32_hanging_integral_real u[7]) {
  amcg32_hanging_integral_real diagnostics[11];
  return amcg32_hanging_integral_controller_step_diagnostics(p, s, x, r, dt, u, diagnostics);
}

void amcg32_hanging_integral_state_reset(amcg32_hanging_integral_state *s) {
  int i;
  for (i = 0; i < 3; ++i) s->c[i] = 0.0f;
}


int amcg32_hanging_integral_theta_dot_from_body_rates(const amcg32_hanging_integral_real theta[3], const amcg32_hanging_integral_real omega[3], amcg32_hanging_integral_real theta_dot[3]) {
  amcg32_hanging_integral_real cos_pitch;
  theta_dot[0] = theta_dot[1] = theta_dot[2] = 0.0f;
  if (!all_finite(theta, 3) || !all_finite(omega, 3)) return AMCG32_HANGING_INTEGRAL_ERR_INPUT_NOT_FINITE;
  cos_pitch = cosf(theta[1]);
  if (!(cos_pitch >= AMCG32_HANGING_INTEGRAL_MIN_COS_PITCH || cos_pitch <= -AMCG32_HANGING_INTEGRAL_MIN_COS_PITCH)) return AMCG32_HANGING_INTEGRAL_ERR_EULER_SINGULAR;
  amcg32_hanging_integral_rates_eval(theta, omega, theta_dot, &cos_pitch);
  return AMCG32_HANGING_INTEGRAL_OK;
}

const char *amcg32_hanging_integral_error_name(int code) {
  switch (code) {
    case AMCG32_HANGING_INTEGRAL_OK: return "ok";
    case AMCG32_HANGING_INTEGRAL_ERR_INPUT_NOT_FINITE: return "input not finite";
    case AMCG32_HANGING_INTEGRAL_ERR_BAD_PARAMS: return "bad parameters";
    case AMCG32_HANGING_INTEGRAL_ERR_OUTSIDE_Q: return "arm outside Q";
    case AMCG32_HANGING_INTEGRAL_ERR_VC_LOW: return "|v_c| below its bound";
    case AMCG32_HANGING_INTEGRAL_ERR_OUTPUT_NOT_FINITE: return "output not finite";
    case AMCG32_HANGING_INTEGRAL_ERR_VC_DOWN: return "v_c points down";
    case AMCG32_HANGING_INTEGRAL_ERR_EULER_SINGULAR: return "Euler rates singular (pitch near +-pi/2)";
    case AMCG32_HANGING_INTEGRAL_ERR_BAD_STEP: return "bad time step";
    default: return "unknown error";
  }
}
