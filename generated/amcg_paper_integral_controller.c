/*
 * aerialmanip-cg firmware controller unit, arm 'paper', controller 'integral'.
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
 *   derive/controllers/integral.py
 *   scenarios/default.toml and the declared gains (params_default)
 * Tools: CasADi 3.8.2, SymPy 1.14.0. Precision: double.
 * Operations per call (arithmetic and math, after common-subexpression elimination):
 *   control_quadratic: 387
 *   euler_rates: 19
 */

#include <math.h>

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the input and output checks rely on IEEE NaN and infinity: compile without -ffast-math"
#endif

#include "amcg_paper_integral_controller.h"

static void amcg_paper_integral_control_eval(const double x[restrict 18], const double c[restrict 3], const double r[restrict 13], const amcg_paper_integral_params *restrict p, double u[restrict 7], double diagnostics[restrict 11], double c_dot[restrict 3]) {
  double a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15;
  double a16, a17, a18, a19, a20, a21, a22, a23, a24, a25, a26, a27, a28, a29, a30, a31;
  double a32, a33, a34, a35, a36, a37, a38, a39, a40, a41, a42, a43, a44, a45, a46, a47;
  double a48, a49, a50, a51;
  a0 = x[8];
  a1 = sin(a0);
  a2 = x[7];
  a3 = cos(a2);
  a4 = p->l3;
  a5 = a4 * a3;
  a6 = a5 * a1;
  a2 = sin(a2);
  a0 = cos(a0);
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
  a13 = sin(a12);
  a14 = x[5];
  a15 = cos(a14);
  a16 = a15 * a13;
  a17 = sin(a14);
  a18 = cos(a12);
  a19 = a18 * a17;
  a20 = x[4];
  a21 = sin(a20);
  a22 = a19 * a21;
  a22 = a22 - a16;
  a23 = a22 * a11;
  a24 = a4 * a2;
  a24 = a24 * a1;
  a9 = a9 * a3;
  a25 = a9 - a24;
  a26 = x[6];
  a27 = sin(a26);
  a28 = a25 * a27;
  a29 = p->p_b_y;
  a29 = a29 + a28;
  a30 = a13 * a17;
  a31 = a30 * a21;
  a32 = a18 * a15;
  a31 = a32 + a31;
  a33 = a31 * a29;
  a26 = cos(a26);
  a25 = a25 * a26;
  a34 = p->p_b_x;
  a34 = a34 + a25;
  a35 = cos(a20);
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
  a23 = (a23 < ((double)-1.0) ? ((double)-1.0) : a23);
  a23 = (1.0 < a23 ? 1.0 : a23);
  a40 = fabs(a23);
  a40 = 2.0 - a40;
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
  a23 = (a23 < ((double)-1.0) ? ((double)-1.0) : a23);
  a23 = (1.0 < a23 ? 1.0 : a23);
  a45 = fabs(a23);
  a45 = 2.0 - a45;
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
  a19 = (a19 < ((double)-1.0) ? ((double)-1.0) : a19);
  a19 = (1.0 < a19 ? 1.0 : a19);
  a35 = fabs(a19);
  a35 = 2.0 - a35;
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
  a19 = (a19 < ((double)-1.0) ? ((double)-1.0) : a19);
  a19 = (1.0 < a19 ? 1.0 : a19);
  a35 = fabs(a19);
  a35 = 2.0 - a35;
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
  a26 = (a26 < ((double)-1.0) ? ((double)-1.0) : a26);
  a26 = (1.0 < a26 ? 1.0 : a26);
  a38 = fabs(a26);
  a38 = 2.0 - a38;
  a26 = a26 * a38;
  a26 = a39 * a26;
  a17 = a17 + a26;
  a17 = a37 * a17;
  a17 = (a17 < ((double)-1.0) ? ((double)-1.0) : a17);
  a17 = (1.0 < a17 ? 1.0 : a17);
  a26 = fabs(a17);
  a26 = 2.0 - a26;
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
  a5 = p->xi_max;
  a6 = -a5;
  a7 = c[1];
  a7 = (a7 < a6 ? a6 : a7);
  a7 = (a5 < a7 ? a5 : a7);
  a9 = p->k_I;
  a7 = a9 * a7;
  a10 = r[10];
  a10 = a33 - a10;
  c_dot[1] = a10;
  a7 = a10 + a7;
  a10 = p->eps;
  a21 = a10 * a36;
  a21 = a21 / a39;
  a7 = a21 * a7;
  a7 = (a7 < ((double)-1.0) ? ((double)-1.0) : a7);
  a7 = (1.0 < a7 ? 1.0 : a7);
  a22 = fabs(a7);
  a22 = 2.0 - a22;
  a7 = a7 * a22;
  a7 = a39 * a7;
  a7 = a27 + a7;
  a22 = a10 * a24;
  a10 = a10 * a43;
  a10 = a10 / a22;
  a7 = a10 * a7;
  a7 = (a7 < ((double)-1.0) ? ((double)-1.0) : a7);
  a7 = (1.0 < a7 ? 1.0 : a7);
  a24 = fabs(a7);
  a24 = 2.0 - a24;
  a7 = a7 * a24;
  a7 = a22 * a7;
  a7 = a23 - a7;
  a23 = a7 * a7;
  a24 = c[0];
  a24 = (a24 < a6 ? a6 : a24);
  a24 = (a5 < a24 ? a5 : a24);
  a24 = a9 * a24;
  a25 = r[9];
  a25 = a32 - a25;
  c_dot[0] = a25;
  a24 = a25 + a24;
  a24 = a21 * a24;
  a24 = (a24 < ((double)-1.0) ? ((double)-1.0) : a24);
  a24 = (1.0 < a24 ? 1.0 : a24);
  a25 = fabs(a24);
  a25 = 2.0 - a25;
  a24 = a24 * a25;
  a24 = a39 * a24;
  a24 = a45 + a24;
  a24 = a10 * a24;
  a24 = (a24 < ((double)-1.0) ? ((double)-1.0) : a24);
  a24 = (1.0 < a24 ? 1.0 : a24);
  a25 = fabs(a24);
  a25 = 2.0 - a25;
  a24 = a24 * a25;
  a24 = a22 * a24;
  a19 = a19 - a24;
  a24 = a19 * a19;
  a23 = a24 + a23;
  a24 = p->M;
  a24 = a24 * a26;
  a17 = a24 + a17;
  a24 = c[2];
  a6 = (a24 < a6 ? a6 : a24);
  a5 = (a5 < a6 ? a5 : a6);
  a5 = a9 * a5;
  a6 = r[11];
  a6 = a35 - a6;
  c_dot[2] = a6;
  a5 = a6 + a5;
  a5 = a21 * a5;
  a5 = (a5 < ((double)-1.0) ? ((double)-1.0) : a5);
  a5 = (1.0 < a5 ? 1.0 : a5);
  a6 = fabs(a5);
  a6 = 2.0 - a6;
  a5 = a5 * a6;
  a5 = a39 * a5;
  a5 = a18 + a5;
  a5 = a10 * a5;
  a5 = (a5 < ((double)-1.0) ? ((double)-1.0) : a5);
  a5 = (1.0 < a5 ? 1.0 : a5);
  a6 = fabs(a5);
  a6 = 2.0 - a6;
  a5 = a5 * a6;
  a5 = a22 * a5;
  a5 = a17 - a5;
  a6 = a5 * a5;
  a9 = a23 + a6;
  a9 = sqrt(a9);
  diagnostics[7] = a9;
  a9 = (a9 < 0.0 ? 0.0 : a9);
  a10 = p->T_max;
  a9 = (a10 < a9 ? a10 : a9);
  u[3] = a9;
  a9 = r[12];
  diagnostics[10] = a9;
  a10 = sin(a9);
  a17 = a10 * a7;
  a18 = cos(a9);
  a21 = a18 * a19;
  a17 = a21 + a17;
  a21 = a17 * a17;
  a6 = a21 + a6;
  a6 = sqrt(a6);
  a10 = a10 * a19;
  a7 = a18 * a7;
  a7 = a7 - a10;
  a7 = -a7;
  a6 = atan2(a7, a6);
  diagnostics[8] = a6;
  a6 = a12 - a6;
  a7 = p->k_D;
  a10 = a7 * a46;
  a6 = a6 + a10;
  a10 = p->k_P;
  a6 = a10 * a6;
  a12 = a11 * a13;
  a18 = a29 * a16;
  a12 = a18 - a12;
  a6 = a12 - a6;
  u[4] = a6;
  a6 = a34 * a16;
  a11 = a11 * a15;
  a6 = a11 - a6;
  a5 = atan2(a17, a5);
  diagnostics[9] = a5;
  a5 = a20 - a5;
  a11 = a7 * a50;
  a5 = a5 + a11;
  a5 = a10 * a5;
  a5 = a6 - a5;
  u[5] = a5;
  a5 = a29 * a15;
  a6 = a34 * a13;
  a5 = a6 - a5;
  a6 = a14 - a9;
  a9 = a6 - 3.141592653589793;
  a9 = a9 / 6.283185307179586;
  a9 = ceil(a9);
  a9 = 6.283185307179586 * a9;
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
  a9 = sqrt(a9);
  a7 = a2 + a7;
  a7 = a7 + a6;
  a7 = a7 * a7;
  a10 = a3 - a6;
  a10 = a10 * a10;
  a7 = a10 + a7;
  a7 = sqrt(a7);
  a7 = 0.5 * a7;
  a7 = a7 * a9;
  a2 = a2 + a6;
  a2 = a2 * a2;
  a2 = 0.5 * a2;
  a6 = a3 * a3;
  a6 = 0.5 * a6;
  a2 = a6 + a2;
  a0 = a0 * a0;
  a6 = a4 * a4;
  a6 = 0.5 * a6;
  a0 = a6 * a0;
  a0 = a2 + a0;
  a2 = a5 * a5;
  a2 = a6 * a2;
  a0 = a0 + a2;
  a0 = a0 + a7;
  a0 = sqrt(a0);
  a2 = a8 * a4;
  a1 = a2 * a1;
  a1 = fabs(a1);
  a1 = a1 / a0;
  a2 = fabs(a3);
  a1 = (a1 < a2 ? a1 : a2);
  a0 = (a2 < a0 ? a0 : a2);
  a0 = a0 / a1;
  diagnostics[6] = a0;
}

static void amcg_paper_integral_rates_eval(const double theta[3], const double omega[3], double theta_dot[3], double cos_pitch[1]) {
  double a0, a1, a2, a3, a4, a5, a6, a7, a8, a9;
  a0 = theta[1];
  a1 = cos(a0);
  a2 = theta[0];
  a3 = cos(a2);
  a4 = a3 / a1;
  a0 = sin(a0);
  a5 = a4 * a0;
  a6 = omega[2];
  a5 = a5 * a6;
  a2 = sin(a2);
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
  a0 = fabs(a1);
  cos_pitch[0] = a0;
}

void amcg_paper_integral_params_default(amcg_paper_integral_params *p) {
  p->M = 1.05;
  p->J_xx = 0.0082;
  p->J_xy = 0.0;
  p->J_xz = 0.0;
  p->J_yy = 0.0082;
  p->J_yz = 0.0;
  p->J_zz = 0.0164;
  p->m = 0.1;
  p->p_b_x = 0.1;
  p->p_b_y = 0.1;
  p->p_b_z = 0.0;
  p->l1 = 0.1;
  p->l2 = 0.2;
  p->l3 = 0.2;
  p->g = 9.81;
  p->k1_star = 2.0;
  p->k2_star = 40.0;
  p->lambda1_star = 0.5;
  p->lambda2_star = 2.0;
  p->eps_bar = 0.15;
  p->eps = 0.25;
  p->k_P = 5.0;
  p->k_D = 0.1;
  p->k_I = 0.03;
  p->xi_max = 2.0;
  p->T_max = 30.0;
  p->K_Q = 2.5;
  p->v_c_min = 2.0;
}

/* NaN fails every comparison, so a NaN parameter is caught here too. */
static int params_positive(const amcg_paper_integral_params *p) {
  return p->M > 0.0 && p->J_xx > 0.0 && p->J_yy > 0.0 && p->J_zz > 0.0 && p->m > 0.0 && p->l1 > 0.0
      && p->l2 > 0.0 && p->l3 > 0.0 && p->g > 0.0 && p->k1_star > 0.0 && p->k2_star > 0.0 && p->lambda1_star > 0.0
      && p->lambda2_star > 0.0 && p->eps_bar > 0.0 && p->eps_bar <= 1.0 && p->eps > 0.0 && p->eps <= 1.0 && p->k_P > 0.0
      && p->k_D > 0.0 && p->k_I >= 0.0 && p->xi_max > 0.0 && p->T_max > 0.0 && p->K_Q > 0.0 && p->v_c_min >= 0.0;
}

/* What only amcg_params_check looks at, once: J_uav positive definite (Sylvester's criterion) and
 * K_Q >= 1, as load_scenario asks. The step needs neither to stay safe (the controller does not
 * use J_uav, and K_Q < 1 fails every step with the safe output), so it does not pay for them. */
static int params_consistent(const amcg_paper_integral_params *p) {
  const amcg_paper_integral_real minor2 = p->J_xx * p->J_yy - p->J_xy * p->J_xy;
  const amcg_paper_integral_real det = p->J_xx * (p->J_yy * p->J_zz - p->J_yz * p->J_yz)
                     - p->J_xy * (p->J_xy * p->J_zz - p->J_yz * p->J_xz)
                     + p->J_xz * (p->J_xy * p->J_yz - p->J_yy * p->J_xz);
  return minor2 > 0.0 && det > 0.0 && p->K_Q >= 1.0;
}

int amcg_paper_integral_params_check(const amcg_paper_integral_params *p) {
  const amcg_paper_integral_real finite[] = {p->M, p->J_xx, p->J_xy, p->J_xz, p->J_yy, p->J_yz, p->J_zz, p->m, p->p_b_x, p->p_b_y, p->p_b_z, p->l1, p->l2, p->l3, p->g, p->k1_star, p->k2_star, p->lambda1_star, p->lambda2_star, p->eps_bar, p->eps, p->k_P, p->k_D, p->k_I, p->xi_max, p->T_max, p->K_Q, p->v_c_min};
  unsigned i;
  for (i = 0; i < sizeof finite / sizeof finite[0]; ++i)
    if (!isfinite(finite[i])) return AMCG_PAPER_INTEGRAL_ERR_BAD_PARAMS;
  return params_positive(p) && params_consistent(p) ? AMCG_PAPER_INTEGRAL_OK : AMCG_PAPER_INTEGRAL_ERR_BAD_PARAMS;
}

static int all_finite(const amcg_paper_integral_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* The exact check, on the rare path where the sum of every input is not finite. */
static int check_inputs(const amcg_paper_integral_params *p, const amcg_paper_integral_state *s, const amcg_paper_integral_real x[18], const amcg_paper_integral_real r[13], amcg_paper_integral_real dt) {
  if (!all_finite(x, 18) || !all_finite(r, 13) || !all_finite(s->c, 3)) return AMCG_PAPER_INTEGRAL_ERR_INPUT_NOT_FINITE;
  if (!(dt >= 0.0)) return AMCG_PAPER_INTEGRAL_ERR_BAD_STEP;
  return amcg_paper_integral_params_check(p);
}

static void safe_output(const amcg_paper_integral_params *p, amcg_paper_integral_real u[7]) {
  amcg_paper_integral_real hover = (p->M + p->m) * p->g;
  /* Element by element: a loop here becomes a call to memset, which is not libm. */
  u[0] = u[1] = u[2] = u[4] = u[5] = u[6] = 0.0;
  if (!isfinite(hover) || hover < 0.0) hover = 0.0;
  u[3] = hover < p->T_max ? hover : (isfinite(p->T_max) && p->T_max > 0.0 ? p->T_max : 0.0);
}

int amcg_paper_integral_controller_step_diagnostics(const amcg_paper_integral_params *p, amcg_paper_integral_state *s, const amcg_paper_integral_real x[18], const amcg_paper_integral_real r[13],
                                   amcg_paper_integral_real dt, amcg_paper_integral_real u[7], amcg_paper_integral_real diagnostics[11]) {
  /* A sum of all the inputs is finite unless one of them is NaN or infinite (or the sum
   * overflowed, which check_inputs clears): one test on the common path instead of 63. */
  const amcg_paper_integral_real sum = x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + x[6] + x[7] + x[8] + x[9]
      + x[10] + x[11] + x[12] + x[13] + x[14] + x[15] + x[16] + x[17] + r[0] + r[1]
      + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8] + r[9] + r[10] + r[11]
      + r[12] + s->c[0] + s->c[1] + s->c[2] + dt + p->M + p->J_xx + p->J_xy + p->J_xz + p->J_yy
      + p->J_yz + p->J_zz + p->m + p->p_b_x + p->p_b_y + p->p_b_z + p->l1 + p->l2 + p->l3 + p->g
      + p->k1_star + p->k2_star + p->lambda1_star + p->lambda2_star + p->eps_bar + p->eps + p->k_P + p->k_D + p->k_I + p->xi_max
      + p->T_max + p->K_Q + p->v_c_min;
  amcg_paper_integral_real u_sum;
  amcg_paper_integral_real c_dot[3], v;
  int code;
  if (!(sum - sum == 0.0) || !params_positive(p) || !(dt >= 0.0)) {
    code = check_inputs(p, s, x, r, dt);
    if (code != AMCG_PAPER_INTEGRAL_OK) { safe_output(p, u); return code; }
  }
  amcg_paper_integral_control_eval(x, s->c, r, p, u, diagnostics, c_dot);
  /* NaN fails both comparisons: a singular J (cond J = inf or NaN) is outside Q. */
  if (!(diagnostics[6] <= p->K_Q)) { safe_output(p, u); return AMCG_PAPER_INTEGRAL_ERR_OUTSIDE_Q; }
  if (!(diagnostics[7] >= p->v_c_min)) { safe_output(p, u); return AMCG_PAPER_INTEGRAL_ERR_VC_LOW; }
  /* theta_c = atan2(horizontal, vertical part of v_c): |theta_c| < pi/2 exactly when v_c points up. */
  if (!(diagnostics[9] < 1.5707963267948966 && diagnostics[9] > -1.5707963267948966)) {
    safe_output(p, u);
    return AMCG_PAPER_INTEGRAL_ERR_VC_DOWN;
  }
  u_sum = u[0] + u[1] + u[2] + u[3] + u[4] + u[5] + u[6];
  if (!(u_sum - u_sum == 0.0) && !all_finite(u, 7)) { safe_output(p, u); return AMCG_PAPER_INTEGRAL_ERR_OUTPUT_NOT_FINITE; }
  v = s->c[0] + dt * c_dot[0];
  s->c[0] = v > p->xi_max ? p->xi_max : (v < -p->xi_max ? -p->xi_max : v);
  v = s->c[1] + dt * c_dot[1];
  s->c[1] = v > p->xi_max ? p->xi_max : (v < -p->xi_max ? -p->xi_max : v);
  v = s->c[2] + dt * c_dot[2];
  s->c[2] = v > p->xi_max ? p->xi_max : (v < -p->xi_max ? -p->xi_max : v);
  return AMCG_PAPER_INTEGRAL_OK;
}

int amcg_paper_integral_controller_step(const amcg_paper_integral_params *p, amcg_paper_integral_state *s, const amcg_paper_integral_real x[18], const amcg_paper_integral_real r[13], amcg_paper_integral_real dt, amcg_paper_integral_real u[7]) {
  amcg_paper_integral_real diagnostics[11];
  return amcg_paper_integral_controller_step_diagnostics(p, s, x, r, dt, u, diagnostics);
}

void amcg_paper_integral_state_reset(amcg_paper_integral_state *s) {
  int i;
  for (i = 0; i < 3; ++i) s->c[i] = 0.0;
}


int amcg_paper_integral_theta_dot_from_body_rates(const amcg_paper_integral_real theta[3], const amcg_paper_integral_real omega[3], amcg_paper_integral_real theta_dot[3]) {
  amcg_paper_integral_real cos_pitch;
  theta_dot[0] = theta_dot[1] = theta_dot[2] = 0.0;
  if (!all_finite(theta, 3) || !all_finite(omega, 3)) return AMCG_PAPER_INTEGRAL_ERR_INPUT_NOT_FINITE;
  cos_pitch = cos(theta[1]);
  if (!(cos_pitch >= AMCG_PAPER_INTEGRAL_MIN_COS_PITCH || cos_pitch <= -AMCG_PAPER_INTEGRAL_MIN_COS_PITCH)) return AMCG_PAPER_INTEGRAL_ERR_EULER_SINGULAR;
  amcg_paper_integral_rates_eval(theta, omega, theta_dot, &cos_pitch);
  return AMCG_PAPER_INTEGRAL_OK;
}

const char *amcg_paper_integral_error_name(int code) {
  switch (code) {
    case AMCG_PAPER_INTEGRAL_OK: return "ok";
    case AMCG_PAPER_INTEGRAL_ERR_INPUT_NOT_FINITE: return "input not finite";
    case AMCG_PAPER_INTEGRAL_ERR_BAD_PARAMS: return "bad parameters";
    case AMCG_PAPER_INTEGRAL_ERR_OUTSIDE_Q: return "arm outside Q";
    case AMCG_PAPER_INTEGRAL_ERR_VC_LOW: return "|v_c| below its bound";
    case AMCG_PAPER_INTEGRAL_ERR_OUTPUT_NOT_FINITE: return "output not finite";
    case AMCG_PAPER_INTEGRAL_ERR_VC_DOWN: return "v_c points down";
    case AMCG_PAPER_INTEGRAL_ERR_EULER_SINGULAR: return "Euler rates singular (pitch near +-pi/2)";
    case AMCG_PAPER_INTEGRAL_ERR_BAD_STEP: return "bad time step";
    default: return "unknown error";
  }
}
