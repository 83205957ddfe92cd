/* rtr_unicycle_api.c — C API of the decoupling controller "rtr_unicycle" (mm_casadi). See rtr_unicycle_api.h.
 * Filled in from mm_casadi/templates/api.c.in by mm_casadi.codegen; do not edit (regenerate). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "rtr_unicycle.h"
#include "rtr_unicycle_api.h"
#include "mm_runtime.h"

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the NaN/Inf checks of this API need IEEE arithmetic: do not build it with -ffast-math"
#endif

static const double DEFAULTS[RTR_UNICYCLE_NP] = {100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 0.02, 0.01};
static const double LOWER[RTR_UNICYCLE_NP] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
static const int STRICT[RTR_UNICYCLE_NP] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
static const char* const NAMES[RTR_UNICYCLE_NP] = {"Kp_X", "Kp_Y", "Kp_x_p", "Kp_y_p", "Kp_z_p", "Kd_X", "Kd_Y", "Kd_x_p", "Kd_y_p", "Kd_z_p", "threshold_platform", "threshold_arm"};
static const char* const CONDITIONS[RTR_UNICYCLE_NCOND] = {"platform", "arm"};

#define MM_QP 0
#define MM_QP_SPLIT 0
#define QP_BRANCH(u) 0
static int at_limit(const double* u) { (void)u; return 0; }


/* The status of margins m against the thresholds in p: the first condition below its own. */
static int regular(const double* m, const double* p) {
  for (int i = 0; i < RTR_UNICYCLE_NCOND; ++i)
    if (!(fabs(m[i]) >= p[RTR_UNICYCLE_P_THRESHOLDS + i]))
      return RTR_UNICYCLE_SINGULAR;
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_api_version(void) { return RTR_UNICYCLE_API_VERSION; }

const char* rtr_unicycle_status_string(int status) {
  switch (status) {
    case 0: return "OK: success";
    case 1: return "SINGULAR: a regularity margin below its threshold, or changed in sign";
    case 3: return "NONFINITE_INPUT: NaN or Inf in an input";
    case 4: return "NONFINITE_OUTPUT: the law or the integration gave NaN or Inf";
    case 5: return "BAD_ARGUMENT: NULL pointer, negative count, step, size or option out of range";
    case 6: return "EVAL_FAILED: a generated function failed";
    case 7: return "BAD_PARAMETER: an entry of p is not finite or out of its bounds";
    case 9: return "INTEGRATION_FAILED: the adaptive step became too small or max_steps was reached";
    case 10: return "LIMITED: success with torque limits active: u is the torque QP's solution, on a limit";
    default: return "unknown status";
  }
}

const char* rtr_unicycle_condition_name(int i) {
  return i >= 0 && i < RTR_UNICYCLE_NCOND ? CONDITIONS[i] : NULL;
}

int rtr_unicycle_singular_condition(const double* margins, const double* p) {
  if (!margins || !p) return -1;
  for (int i = 0; i < RTR_UNICYCLE_NCOND; ++i)
    if (!(fabs(margins[i]) >= p[RTR_UNICYCLE_P_THRESHOLDS + i])) return i;
  return -1;
}

void rtr_unicycle_default_parameters(double* p) {
  if (p) memcpy(p, DEFAULTS, sizeof DEFAULTS);
}

const char* rtr_unicycle_parameter_name(int i) {
  return i >= 0 && i < RTR_UNICYCLE_NP ? NAMES[i] : NULL;
}

/* Every entry of p finite and within its bound, without a branch per entry (the hot path). */
static int parameters_ok(const double* p) {
  double acc = 0.0;
  int ok = 1;
  for (int i = 0; i < RTR_UNICYCLE_NP; ++i) {
    acc += p[i] * 0.0; /* NaN iff some p[i] is NaN or +-Inf */
    ok &= STRICT[i] ? p[i] > LOWER[i] : p[i] >= LOWER[i];
  }
  return ok && acc == 0.0;
}

int rtr_unicycle_check_parameters(const double* p, int* bad) {
  if (!p) return RTR_UNICYCLE_BAD_ARGUMENT;
  if (parameters_ok(p)) return RTR_UNICYCLE_OK;
  for (int i = 0; i < RTR_UNICYCLE_NP; ++i)
    if (!isfinite(p[i]) || !(STRICT[i] ? p[i] > LOWER[i] : p[i] >= LOWER[i])) {
      if (bad) *bad = i;
      break;
    }
  return RTR_UNICYCLE_BAD_PARAMETER;
}

int rtr_unicycle_dimensions(long* dims, int n) {
  const long all[10] = {RTR_UNICYCLE_NQ, RTR_UNICYCLE_NZ, RTR_UNICYCLE_NY, RTR_UNICYCLE_NX, RTR_UNICYCLE_NP, RTR_UNICYCLE_NCOND,
                        RTR_UNICYCLE_NP_MODEL, RTR_UNICYCLE_MAX_DELAY, RTR_UNICYCLE_NXI, RTR_UNICYCLE_NT};
  for (int i = 0; dims && i < n && i < 10; ++i) dims[i] = all[i];
  return 10;
}

/* The static law's part of rtr_unicycle_api.c (a law without a state of its own, terms yd, yd_dot, yd_ddot). */

/* The generated law without any check: u (NZ) and margins (NCOND). */
static int law(const double* q, const double* z, const double* yd, const double* yd_dot,
               const double* yd_ddot, const double* p, double* u, double* m) {
  const casadi_real* arg[rtr_unicycle_law_SZ_ARG];
  casadi_real* res[rtr_unicycle_law_SZ_RES];
  casadi_int iw[rtr_unicycle_law_SZ_IW + 1];
  casadi_real w[rtr_unicycle_law_SZ_W + 1];
  arg[0] = q; arg[1] = z; arg[2] = yd; arg[3] = yd_dot; arg[4] = yd_ddot; arg[5] = p;
  res[0] = u; res[1] = m;
  if (rtr_unicycle_law(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
#if MM_QP_SPLIT
  if (exceeds(u)) return torque_qp(q, p, u); /* the decoupled torque is beyond a limit */
#endif
  return RTR_UNICYCLE_OK;
}

#if defined(__GNUC__) && defined(__x86_64__) && defined(__GLIBC__) && !defined(MM_NO_SIMD)
#define MM_SIMD 1
/* Four states per call (AVX2, chosen at run time). Only AVX2, no FMA: the arithmetic rounds as the
 * scalar code does. sin and cos: libm's lane by lane (mm_v4_sin: bitwise the scalar results), or
 * glibc's vector ones (mm_v4_vsin: libmvec, in libm's link script; within 4 ulp, ~5x cheaper). */
#define MM_SIMD_TARGET __attribute__((target("avx2")))
typedef double mm_v4 __attribute__((vector_size(32)));
typedef long long mm_m4 __attribute__((vector_size(32)));
extern mm_v4 _ZGVdN4v_sin(mm_v4);
extern mm_v4 _ZGVdN4v_cos(mm_v4);
MM_SIMD_TARGET static inline mm_v4 mm_v4_vsin(mm_v4 x) { return _ZGVdN4v_sin(x); }
MM_SIMD_TARGET static inline mm_v4 mm_v4_vcos(mm_v4 x) { return _ZGVdN4v_cos(x); }
#define MM_V4(c) ((mm_v4){(c), (c), (c), (c)})
#define MM_LOAD(i, k) \
  ((mm_v4){arg[i][k], arg[i][(k) + stride[i]], arg[i][(k) + 2 * stride[i]], arg[i][(k) + 3 * stride[i]]})
#define MM_STORE(j, k, v) \
  do { if (res[j]) { double* r_ = res[j] + (k); const long s_ = res_stride[j]; \
       r_[0] = (v)[0]; r_[s_] = (v)[1]; r_[2 * s_] = (v)[2]; r_[3 * s_] = (v)[3]; } } while (0)
MM_SIMD_TARGET static inline mm_v4 mm_v4_sin(mm_v4 x) { return (mm_v4){sin(x[0]), sin(x[1]), sin(x[2]), sin(x[3])}; }
MM_SIMD_TARGET static inline mm_v4 mm_v4_cos(mm_v4 x) { return (mm_v4){cos(x[0]), cos(x[1]), cos(x[2]), cos(x[3])}; }
MM_SIMD_TARGET static inline mm_v4 mm_v4_sq(mm_v4 x) { return x * x; }
MM_SIMD_TARGET static inline mm_v4 mm_v4_sqrt(mm_v4 x) {
  return (mm_v4){sqrt(x[0]), sqrt(x[1]), sqrt(x[2]), sqrt(x[3])};
}
MM_SIMD_TARGET static inline mm_v4 mm_v4_fabs(mm_v4 x) {
  return (mm_v4)((mm_m4)x & ~(mm_m4)MM_V4(-0.0));
}
MM_SIMD_TARGET static inline mm_v4 mm_v4_sign(mm_v4 x) { /* as casadi_sign: -1, 0, 1, NaN */
  return (mm_v4){x[0] < 0 ? -1 : x[0] > 0 ? 1 : x[0], x[1] < 0 ? -1 : x[1] > 0 ? 1 : x[1],
                 x[2] < 0 ? -1 : x[2] > 0 ? 1 : x[2], x[3] < 0 ? -1 : x[3] > 0 ? 1 : x[3]};
}
static inline int mm_simd_available(void) { /* the CPU has AVX2 (a benign race: every thread finds the same) */
  static int available = -1;
  if (available < 0) available = __builtin_cpu_supports("avx2") ? 1 : 0;
  return available;
}
#define SIMD_LAW 1
#define SIMD_CONDITIONS 1
#define SIMD_DETS 1
MM_SIMD_TARGET static void simd_law(const double* const* arg, const long* stride, double* const* res, const long* res_stride) {
  mm_v4 a00, a01, a02, a03, a04, a05, a06, a07, a08, a09, a10, a11;
  mm_v4 a12, a13, a14, a15, a16, a17, a18, a19, a20, a21, a22, a23;
  mm_v4 a24, a25, a26, a27, a28, a29, a30, a31, a32, a33, a34, a35;
  mm_v4 a36, a37, a38, a39, a40, a41, a42, a43, a44, a45, a46, a47;
  mm_v4 a48, a49, a50, a51, a52, a53, a54, a55, a56, a57, a58, a59;
  mm_v4 a60, a61, a62, a63, a64, a65, a66, a67, a68, a69, a70, a71;
  a00=MM_V4(2.0000000000000001e-01);
  a01=MM_V4(5.);
  a02=MM_LOAD(1, 0);
  a03=(a01*a02);
  a04=MM_V4(-5.);
  a05=MM_LOAD(1, 1);
  a06=(a04*a05);
  a03=(a03+a06);
  a06=mm_v4_sq(a03);
  a07=(a00*a06);
  a08=(-a07);
  a08=(2.*a08);
  a09=MM_V4(5.0000000000000000e-01);
  a10=MM_V4(2.9999999999999999e-01);
  a11=MM_V4(1.0000000000000001e-01);
  a12=MM_LOAD(0, 7);
  a13=mm_v4_cos(a12);
  a14=(a11*a13);
  a14=(a10+a14);
  a15=MM_LOAD(0, 5);
  a16=mm_v4_cos(a15);
  a17=(a16*a06);
  a18=MM_LOAD(1, 2);
  a19=(a16*a18);
  a20=(a18*a19);
  a17=(a17+a20);
  a20=(a03*a19);
  a20=(2.*a20);
  a17=(a17+a20);
  a20=(a14*a17);
  a15=mm_v4_sin(a15);
  a21=(a15*a18);
  a22=(a15*a03);
  a22=(a21+a22);
  a12=mm_v4_sin(a12);
  a23=MM_LOAD(1, 4);
  a24=(a12*a23);
  a25=(a11*a24);
  a26=(a22*a25);
  a20=(a20-a26);
  a26=(a13*a23);
  a27=(a23*a26);
  a27=(a11*a27);
  a28=(a16*a27);
  a29=(a25*a22);
  a28=(a28-a29);
  a20=(a20+a28);
  a20=(a07+a20);
  a20=(a09*a20);
  a28=MM_V4(1.4999999999999999e-01);
  a17=(a28*a17);
  a07=(a07+a17);
  a17=(a20+a07);
  a08=(a08-a17);
  a17=MM_LOAD(0, 2);
  a29=mm_v4_sin(a17);
  a30=(a00*a13);
  a31=(a10+a30);
  a32=(a31*a16);
  a33=(a00+a32);
  a17=mm_v4_cos(a17);
  a34=(a33*a17);
  a35=(a31*a15);
  a36=(a35*a29);
  a34=(a34-a36);
  a36=(a04*a34);
  a36=(a29+a36);
  a37=MM_LOAD(4, 0);
  a38=MM_LOAD(5, 5);
  a39=(a33*a29);
  a40=(a35*a17);
  a39=(a39+a40);
  a40=(a01*a39);
  a40=(a17-a40);
  a41=(a40*a02);
  a39=(a04*a39);
  a39=(a17-a39);
  a42=(a39*a05);
  a41=(a41+a42);
  a42=(a17*a35);
  a43=(a29*a32);
  a43=(a42+a43);
  a44=(a43*a18);
  a41=(a41-a44);
  a44=(a00*a12);
  a45=(a15*a44);
  a46=(a29*a45);
  a47=(a16*a44);
  a48=(a17*a47);
  a46=(a46-a48);
  a48=(a46*a23);
  a41=(a41+a48);
  a48=MM_LOAD(3, 0);
  a41=(a41-a48);
  a38=(a38*a41);
  a37=(a37-a38);
  a38=MM_LOAD(5, 0);
  a41=MM_LOAD(0, 0);
  a48=(a17*a33);
  a49=(a29*a35);
  a48=(a48-a49);
  a41=(a41+a48);
  a48=MM_LOAD(2, 0);
  a41=(a41-a48);
  a38=(a38*a41);
  a37=(a37-a38);
  a38=(a17*a03);
  a41=(a45*a38);
  a48=(a44*a19);
  a50=(a00*a26);
  a51=(a15*a50);
  a48=(a48+a51);
  a51=(a29*a48);
  a41=(a41+a51);
  a50=(a16*a50);
  a51=(a44*a21);
  a50=(a50-a51);
  a51=(a17*a50);
  a52=(a29*a03);
  a53=(a47*a52);
  a51=(a51-a53);
  a41=(a41-a51);
  a41=(a23*a41);
  a51=(a33*a38);
  a53=(a00*a24);
  a54=(a16*a53);
  a55=(a31*a21);
  a54=(a54+a55);
  a55=(a29*a54);
  a51=(a51-a55);
  a31=(a31*a19);
  a56=(a15*a53);
  a31=(a31-a56);
  a56=(a17*a31);
  a57=(a35*a52);
  a56=(a56-a57);
  a51=(a51+a56);
  a57=(a01*a51);
  a57=(a52+a57);
  a57=(a02*a57);
  a51=(a04*a51);
  a51=(a52+a51);
  a51=(a05*a51);
  a57=(a57+a51);
  a51=(a32*a38);
  a51=(a51-a55);
  a56=(a56+a51);
  a56=(a18*a56);
  a57=(a57+a56);
  a41=(a41-a57);
  a37=(a37-a41);
  a41=MM_LOAD(4, 2);
  a57=MM_LOAD(5, 7);
  a56=(a35*a18);
  a51=(a47*a23);
  a56=(a56+a51);
  a51=MM_LOAD(3, 2);
  a56=(a56+a51);
  a57=(a57*a56);
  a41=(a41+a57);
  a57=MM_LOAD(5, 2);
  a56=MM_LOAD(2, 2);
  a56=(a33-a56);
  a57=(a57*a56);
  a41=(a41-a57);
  a57=(a18*a31);
  a56=(a23*a50);
  a57=(a57+a56);
  a41=(a41+a57);
  a57=(a45*a41);
  a56=MM_LOAD(4, 3);
  a51=MM_LOAD(5, 8);
  a55=(a32*a18);
  a58=(a45*a23);
  a55=(a55-a58);
  a58=MM_LOAD(3, 3);
  a55=(a55-a58);
  a51=(a51*a55);
  a56=(a56-a51);
  a51=MM_LOAD(5, 3);
  a55=MM_LOAD(2, 3);
  a55=(a35-a55);
  a51=(a51*a55);
  a56=(a56-a51);
  a51=(a18*a54);
  a55=(a23*a48);
  a51=(a51+a55);
  a56=(a56+a51);
  a51=(a47*a56);
  a57=(a57-a51);
  a51=(a35*a45);
  a55=(a32*a47);
  a51=(a51+a55);
  a57=(a57/a51);
  a43=(a43*a57);
  a55=(a32*a41);
  a58=(a35*a56);
  a55=(a55+a58);
  a55=(a55/a51);
  a46=(a46*a55);
  a43=(a43-a46);
  a37=(a37-a43);
  a43=(a36*a37);
  a46=MM_LOAD(4, 1);
  a58=MM_LOAD(5, 6);
  a34=(a01*a34);
  a34=(a29+a34);
  a59=(a34*a02);
  a60=(a36*a05);
  a59=(a59+a60);
  a60=(a17*a32);
  a60=(a60-a49);
  a49=(a60*a18);
  a59=(a59+a49);
  a49=(a29*a47);
  a61=(a17*a45);
  a49=(a49+a61);
  a61=(a49*a23);
  a59=(a59-a61);
  a61=MM_LOAD(3, 1);
  a59=(a59-a61);
  a58=(a58*a59);
  a46=(a46-a58);
  a58=MM_LOAD(5, 1);
  a59=MM_LOAD(0, 1);
  a61=(a29*a33);
  a61=(a61+a42);
  a59=(a59+a61);
  a61=MM_LOAD(2, 1);
  a59=(a59-a61);
  a58=(a58*a59);
  a46=(a46-a58);
  a54=(a17*a54);
  a33=(a33*a52);
  a33=(a54+a33);
  a31=(a29*a31);
  a58=(a35*a38);
  a59=(a31+a58);
  a33=(a33+a59);
  a59=(a01*a33);
  a59=(a38-a59);
  a59=(a02*a59);
  a33=(a04*a33);
  a33=(a38-a33);
  a33=(a05*a33);
  a59=(a59+a33);
  a33=(a32*a52);
  a33=(a33+a54);
  a58=(a58+a31);
  a33=(a33+a58);
  a33=(a18*a33);
  a59=(a59-a33);
  a38=(a47*a38);
  a29=(a29*a50);
  a38=(a38+a29);
  a17=(a17*a48);
  a52=(a45*a52);
  a17=(a17-a52);
  a38=(a38+a17);
  a38=(a23*a38);
  a59=(a59-a38);
  a46=(a46-a59);
  a49=(a49*a55);
  a60=(a60*a57);
  a49=(a49-a60);
  a46=(a46-a49);
  a49=(a39*a46);
  a43=(a43-a49);
  a36=(a40*a36);
  a39=(a39*a34);
  a36=(a36-a39);
  a43=(a43/a36);
  a40=(a40*a46);
  a34=(a34*a37);
  a40=(a40-a34);
  a40=(a40/a36);
  a34=(a43+a40);
  a37=(a01*a43);
  a46=(a04*a40);
  a37=(a37+a46);
  a46=(a15*a37);
  a39=(a15*a57);
  a46=(a46-a39);
  a39=(a14*a46);
  a49=(a12*a55);
  a49=(a11*a49);
  a60=(a16*a49);
  a39=(a39-a60);
  a39=(a34-a39);
  a39=(a09*a39);
  a46=(a28*a46);
  a46=(a34-a46);
  a60=(a39+a46);
  a59=(2.*a34);
  a60=(a60+a59);
  a59=(a00*a37);
  a38=(a34-a59);
  a60=(a60+a38);
  a17=MM_V4(-2.0000000000000001e-01);
  a52=(a17*a37);
  a52=(a34-a52);
  a60=(a60+a52);
  a48=MM_V4(20.);
  a48=(a48*a34);
  a60=(a60+a48);
  a08=(a08+a60);
  a60=MM_V4(1.6999999999999999e-03);
  a48=(a37-a57);
  a34=(a13*a48);
  a34=(a60*a34);
  a34=(a13*a34);
  a29=(a03*a02);
  a50=(a03*a05);
  a29=(a29+a50);
  a29=(a29+a59);
  a59=(a16*a37);
  a57=(a16*a57);
  a59=(a59-a57);
  a57=(a14*a59);
  a49=(a15*a49);
  a57=(a57+a49);
  a57=(a29+a57);
  a49=(a11*a57);
  a49=(a34+a49);
  a57=(a09*a57);
  a50=(a14*a57);
  a50=(a16*a50);
  a33=(a14*a39);
  a33=(a15*a33);
  a58=(a50-a33);
  a49=(a49+a58);
  a58=MM_V4(7.4999999999999997e-03);
  a58=(a58*a48);
  a49=(a49+a58);
  a59=(a28*a59);
  a59=(a29+a59);
  a31=(a00*a59);
  a49=(a49+a31);
  a59=(a28*a59);
  a59=(a16*a59);
  a46=(a28*a46);
  a46=(a15*a46);
  a31=(a59-a46);
  a49=(a49+a31);
  a31=MM_V4(2.5000000000000001e-03);
  a31=(a31*a48);
  a49=(a49+a31);
  a48=MM_V4(4.0000000000000002e-01);
  a29=(a48*a29);
  a49=(a49+a29);
  a29=MM_V4(8.0000000000000004e-04);
  a29=(a29*a37);
  a49=(a49+a29);
  a49=(a49+a29);
  a38=(a00*a38);
  a49=(a49-a38);
  a49=(a49+a29);
  a49=(a49+a29);
  a17=(a17*a52);
  a49=(a49-a17);
  a10=(a10*a37);
  a49=(a49+a10);
  a49=(a49+a10);
  a10=(a03+a18);
  a37=(a13*a10);
  a37=(a60*a37);
  a17=(a37*a24);
  a52=(a10*a24);
  a52=(a60*a52);
  a52=(a13*a52);
  a17=(a17+a52);
  a52=(a16*a03);
  a52=(a52+a19);
  a29=(a52*a25);
  a38=(a03*a21);
  a38=(2.*a38);
  a54=(a18*a21);
  a06=(a15*a06);
  a54=(a54+a06);
  a38=(a38+a54);
  a54=(a14*a38);
  a29=(a29+a54);
  a54=(a25*a52);
  a27=(a15*a27);
  a54=(a54+a27);
  a29=(a29+a54);
  a54=(a11*a29);
  a54=(a17+a54);
  a27=(a00*a03);
  a06=(a14*a52);
  a61=(a15*a25);
  a06=(a06-a61);
  a06=(a27+a06);
  a06=(a09*a06);
  a61=(a14*a06);
  a42=(a61*a21);
  a62=(a06*a25);
  a29=(a09*a29);
  a63=(a14*a29);
  a62=(a62+a63);
  a63=(a16*a62);
  a63=(a42+a63);
  a02=(a02+a05);
  a05=(a14*a22);
  a64=(a16*a25);
  a05=(a05+a64);
  a05=(a02-a05);
  a64=(a09*a05);
  a65=(a14*a64);
  a66=(a65*a19);
  a67=(a64*a25);
  a14=(a14*a20);
  a67=(a67+a14);
  a14=(a15*a67);
  a14=(a66-a14);
  a63=(a63+a14);
  a54=(a54+a63);
  a63=(a15*a61);
  a14=(a16*a65);
  a63=(a63+a14);
  a14=(a63*a03);
  a54=(a54+a14);
  a05=(a11*a05);
  a14=(a05*a03);
  a54=(a54+a14);
  a14=MM_V4(2.9999999999999999e-02);
  a14=(a14*a38);
  a54=(a54+a14);
  a14=(a28*a52);
  a27=(a27+a14);
  a27=(a28*a27);
  a14=(a27*a21);
  a68=MM_V4(2.2499999999999999e-02);
  a68=(a68*a38);
  a38=(a16*a68);
  a38=(a14+a38);
  a69=(a28*a22);
  a69=(a02-a69);
  a70=(a28*a69);
  a71=(a70*a19);
  a28=(a28*a07);
  a07=(a15*a28);
  a07=(a71-a07);
  a38=(a38+a07);
  a54=(a54+a38);
  a38=(a15*a27);
  a07=(a16*a70);
  a38=(a38+a07);
  a07=(a38*a03);
  a54=(a54+a07);
  a00=(a00*a69);
  a69=(a00*a03);
  a54=(a54+a69);
  a48=(a48*a02);
  a02=(a48*a03);
  a54=(a54+a02);
  a49=(a49-a54);
  a54=(a25*a64);
  a02=(a15*a54);
  a25=(a25*a06);
  a69=(a16*a25);
  a07=(a21*a61);
  a69=(a69+a07);
  a02=(a02-a69);
  a69=(a19*a65);
  a02=(a02-a69);
  a21=(a21*a27);
  a02=(a02-a21);
  a19=(a19*a70);
  a02=(a02-a19);
  a63=(a03*a63);
  a05=(a03*a05);
  a63=(a63+a05);
  a02=(a02-a63);
  a38=(a03*a38);
  a02=(a02-a38);
  a00=(a03*a00);
  a02=(a02-a00);
  a48=(a03*a48);
  a02=(a02-a48);
  a49=(a49-a02);
  a01=(a01*a49);
  a01=(a08+a01);
  a43=(2.*a43);
  a01=(a01+a43);
  a43=MM_V4(25.);
  a01=(a01/a43);
  MM_STORE(0, 0, a01);
  a04=(a04*a49);
  a08=(a08+a04);
  a40=(2.*a40);
  a08=(a08+a40);
  a08=(a08/a43);
  MM_STORE(0, 1, a08);
  a34=(a34+a50);
  a34=(a34-a33);
  a34=(a34+a58);
  a34=(a34+a59);
  a34=(a34-a46);
  a34=(a34+a31);
  a31=(a65*a03);
  a62=(a62+a31);
  a62=(a16*a62);
  a42=(a42+a62);
  a17=(a17+a42);
  a42=(a61*a03);
  a42=(a42-a67);
  a42=(a15*a42);
  a66=(a66+a42);
  a17=(a17+a66);
  a66=(a70*a03);
  a68=(a68+a66);
  a68=(a16*a68);
  a14=(a14+a68);
  a17=(a17+a14);
  a14=(a27*a03);
  a14=(a14-a28);
  a14=(a15*a14);
  a71=(a71+a14);
  a17=(a17+a71);
  a34=(a34-a17);
  a17=(a03*a65);
  a25=(a25+a17);
  a17=(a03*a70);
  a25=(a25+a17);
  a25=(a16*a25);
  a17=(a18*a61);
  a17=(a15*a17);
  a65=(a18*a65);
  a65=(a16*a65);
  a17=(a17+a65);
  a65=(a18*a27);
  a65=(a15*a65);
  a17=(a17+a65);
  a25=(a25+a17);
  a18=(a18*a70);
  a18=(a16*a18);
  a25=(a25+a18);
  a61=(a03*a61);
  a61=(a61-a54);
  a03=(a03*a27);
  a61=(a61+a03);
  a61=(a15*a61);
  a25=(a25+a61);
  a34=(a34+a25);
  MM_STORE(0, 2, a34);
  a34=(a30*a32);
  a34=(a34*a41);
  a41=(a30*a35);
  a41=(a41*a56);
  a34=(a34+a41);
  a47=(a47*a32);
  a45=(a45*a35);
  a47=(a47+a45);
  a45=MM_LOAD(4, 4);
  a35=MM_LOAD(5, 9);
  a32=MM_LOAD(1, 3);
  a30=(a30*a23);
  a30=(a32+a30);
  a41=MM_LOAD(3, 4);
  a30=(a30-a41);
  a35=(a35*a30);
  a45=(a45-a35);
  a35=MM_LOAD(5, 4);
  a30=MM_LOAD(0, 6);
  a30=(a30+a44);
  a44=MM_LOAD(2, 4);
  a30=(a30-a44);
  a35=(a35*a30);
  a45=(a45-a35);
  a53=(a23*a53);
  a45=(a45+a53);
  a47=(a47*a45);
  a34=(a34+a47);
  a34=(a34/a51);
  a47=(a13*a55);
  a47=(a11*a47);
  a47=(a34-a47);
  a09=(a09*a47);
  a09=(a09+a34);
  a34=MM_V4(5.0000000000000003e-02);
  a45=(a23*a24);
  a53=(a34*a45);
  a09=(a09-a53);
  a53=MM_V4(1.4715000000000000e+01);
  a09=(a09+a53);
  MM_STORE(0, 3, a09);
  a47=(a34*a47);
  a47=(a13*a47);
  a60=(a60*a55);
  a47=(a47-a60);
  a57=(a15*a57);
  a39=(a16*a39);
  a57=(a57+a39);
  a57=(a11*a57);
  a57=(a12*a57);
  a47=(a47-a57);
  a57=(a11*a26);
  a32=(a32+a57);
  a34=(a34*a32);
  a24=(a34*a24);
  a32=MM_V4(5.0000000000000010e-03);
  a32=(a32*a45);
  a32=(a13*a32);
  a24=(a24+a32);
  a32=(a15*a06);
  a45=(a16*a64);
  a32=(a32+a45);
  a32=(a11*a32);
  a26=(a32*a26);
  a45=(a06*a52);
  a15=(a15*a29);
  a45=(a45-a15);
  a15=(a64*a22);
  a16=(a16*a20);
  a15=(a15+a16);
  a45=(a45-a15);
  a45=(a11*a45);
  a45=(a12*a45);
  a26=(a26+a45);
  a24=(a24+a26);
  a47=(a47-a24);
  a10=(a10*a37);
  a10=(a12*a10);
  a34=(a23*a34);
  a34=(a12*a34);
  a10=(a10+a34);
  a23=(a23*a32);
  a23=(a13*a23);
  a10=(a10+a23);
  a52=(a52*a06);
  a22=(a22*a64);
  a52=(a52-a22);
  a11=(a11*a52);
  a12=(a12*a11);
  a10=(a10+a12);
  a47=(a47+a10);
  a10=MM_V4(4.9050000000000005e-01);
  a10=(a10*a13);
  a47=(a47+a10);
  MM_STORE(0, 4, a47);
  a47=MM_V4(-1.0000000000000001e-01);
  a47=(a47*a36);
  MM_STORE(1, 0, a47);
  a47=(-a51);
  a47=mm_v4_sign(a47);
  a51=mm_v4_fabs(a51);
  a51=mm_v4_sqrt(a51);
  a47=(a47*a51);
  MM_STORE(1, 1, a47);
}

MM_SIMD_TARGET static void simd_conditions(const double* const* arg, const long* stride, double* const* res, const long* res_stride) {
  mm_v4 a00, a01, a02, a03, a04, a05, a06, a07, a08, a09, a10, a11;
  mm_v4 a12;
  a00=MM_V4(-1.0000000000000001e-01);
  a01=MM_V4(1.);
  a02=MM_V4(5.);
  a03=MM_V4(2.9999999999999999e-01);
  a04=MM_V4(2.0000000000000001e-01);
  a05=MM_LOAD(0, 7);
  a06=mm_v4_vcos(a05);
  a06=(a04*a06);
  a03=(a03+a06);
  a06=MM_LOAD(0, 5);
  a07=mm_v4_vsin(a06);
  a08=(a03*a07);
  a09=(a02*a08);
  a09=(a01-a09);
  a10=MM_V4(-5.);
  a06=mm_v4_vcos(a06);
  a03=(a03*a06);
  a11=(a04+a03);
  a12=(a10*a11);
  a09=(a09*a12);
  a10=(a10*a08);
  a01=(a01-a10);
  a02=(a02*a11);
  a01=(a01*a02);
  a09=(a09-a01);
  a00=(a00*a09);
  MM_STORE(0, 0, a00);
  a05=mm_v4_vsin(a05);
  a04=(a04*a05);
  a07=(a07*a04);
  a08=(a08*a07);
  a06=(a06*a04);
  a03=(a03*a06);
  a08=(a08+a03);
  a03=(-a08);
  a03=mm_v4_sign(a03);
  a08=mm_v4_fabs(a08);
  a08=mm_v4_sqrt(a08);
  a03=(a03*a08);
  MM_STORE(0, 1, a03);
}

MM_SIMD_TARGET static void simd_dets(const double* const* arg, const long* stride, double* const* res, const long* res_stride) {
  mm_v4 a00, a01, a02, a03, a04, a05, a06, a07, a08, a09, a10, a11;
  a00=MM_V4(1.);
  a01=MM_V4(5.);
  a02=MM_V4(2.9999999999999999e-01);
  a03=MM_V4(2.0000000000000001e-01);
  a04=MM_LOAD(0, 7);
  a05=mm_v4_vcos(a04);
  a05=(a03*a05);
  a02=(a02+a05);
  a05=MM_LOAD(0, 5);
  a06=mm_v4_vsin(a05);
  a07=(a02*a06);
  a08=(a01*a07);
  a08=(a00-a08);
  a09=MM_V4(-5.);
  a05=mm_v4_vcos(a05);
  a02=(a02*a05);
  a10=(a03+a02);
  a11=(a09*a10);
  a08=(a08*a11);
  a09=(a09*a07);
  a00=(a00-a09);
  a01=(a01*a10);
  a00=(a00*a01);
  a08=(a08-a00);
  MM_STORE(0, 0, a08);
  a04=mm_v4_vsin(a04);
  a03=(a03*a04);
  a06=(a06*a03);
  a07=(a07*a06);
  a05=(a05*a03);
  a02=(a02*a05);
  a07=(a07+a02);
  a07=(-a07);
  MM_STORE(1, 0, a07);
}
#else
#define MM_SIMD 0
#define SIMD_LAW 0
#define SIMD_CONDITIONS 0
#define SIMD_DETS 0
#endif

int rtr_unicycle_control(const double* q, const double* z, const double* yd, const double* yd_dot,
                   const double* yd_ddot, const double* p, double* u, double* margins) {
  double u_local[RTR_UNICYCLE_NZ], m[RTR_UNICYCLE_NCOND];
  int status;
  if (!q || !z || !yd || !yd_dot || !yd_ddot || !p || !u) return RTR_UNICYCLE_BAD_ARGUMENT;
  if (!parameters_ok(p)) return RTR_UNICYCLE_BAD_PARAMETER;
  if (!mm_rt_all_finite(q, RTR_UNICYCLE_NQ) || !mm_rt_all_finite(z, RTR_UNICYCLE_NZ) || !mm_rt_all_finite(yd, RTR_UNICYCLE_NY)
      || !mm_rt_all_finite(yd_dot, RTR_UNICYCLE_NY) || !mm_rt_all_finite(yd_ddot, RTR_UNICYCLE_NY))
    return RTR_UNICYCLE_NONFINITE_INPUT;
  if ((status = law(q, z, yd, yd_dot, yd_ddot, p, u_local, m)) != RTR_UNICYCLE_OK) return status;
  if (margins) memcpy(margins, m, sizeof m);
  if ((status = regular(m, p)) != RTR_UNICYCLE_OK) return status;
  if (!mm_rt_all_finite(u_local, RTR_UNICYCLE_NZ)) return RTR_UNICYCLE_NONFINITE_OUTPUT;
  memcpy(u, u_local, sizeof u_local);
  return at_limit(u_local) ? RTR_UNICYCLE_LIMITED : RTR_UNICYCLE_OK;
}

int rtr_unicycle_control_packed(const double* in, const double* p, double* out) {
  const double* yd;
  if (!in || !out) return RTR_UNICYCLE_BAD_ARGUMENT;
  yd = in + RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ;
  return rtr_unicycle_control(in, in + RTR_UNICYCLE_NQ, yd, yd + RTR_UNICYCLE_NY, yd + 2 * RTR_UNICYCLE_NY, p, out,
                        out + RTR_UNICYCLE_NZ);
}

/* Row i of a law batch through the checked scalar call; U's row is NaN when not OK (or LIMITED). */
static int law_row(long i, const double* Q, const double* Z, const double* YD, const double* YD_DOT,
                   const double* YD_DDOT, const double* P, long p_stride, double* U, double* margins) {
  const long y = i * RTR_UNICYCLE_NY;
  int status = rtr_unicycle_control(Q + i * RTR_UNICYCLE_NQ, Z + i * RTR_UNICYCLE_NZ, YD + y, YD_DOT + y, YD_DDOT + y,
                              P + i * p_stride, U + i * RTR_UNICYCLE_NZ, margins ? margins + i * RTR_UNICYCLE_NCOND : NULL);
  if (status != RTR_UNICYCLE_OK && status != RTR_UNICYCLE_LIMITED)
    for (int k = 0; k < RTR_UNICYCLE_NZ; ++k) U[i * RTR_UNICYCLE_NZ + k] = NAN;
  return status;
}

long rtr_unicycle_law_batch(long n, const double* Q, const double* Z, const double* YD,
                      const double* YD_DOT, const double* YD_DDOT, const double* P,
                      long p_stride, double* U, double* margins, int* status) {
  long failed = 0, i = 0;
  if (n < 0 || p_stride < 0 || (n > 0 && (!Q || !Z || !YD || !YD_DOT || !YD_DDOT || !P || !U || !status)))
    return -RTR_UNICYCLE_BAD_ARGUMENT;
#if MM_SIMD && SIMD_LAW
  const int p_ok = p_stride > 0 || parameters_ok(P); /* one vector for all rows: checked once */
  if (mm_simd_available())
    for (; i + 4 <= n; i += 4) { /* four rows per call; a row that is not plainly OK is redone alone */
      double u4[4 * RTR_UNICYCLE_NZ], m4[4 * RTR_UNICYCLE_NCOND];
      const double* arg[6] = {Q + i * RTR_UNICYCLE_NQ, Z + i * RTR_UNICYCLE_NZ, YD + i * RTR_UNICYCLE_NY, YD_DOT + i * RTR_UNICYCLE_NY,
                              YD_DDOT + i * RTR_UNICYCLE_NY, P + i * p_stride};
      const long stride[6] = {RTR_UNICYCLE_NQ, RTR_UNICYCLE_NZ, RTR_UNICYCLE_NY, RTR_UNICYCLE_NY, RTR_UNICYCLE_NY, p_stride};
      double* res[2] = {u4, m4};
      const long res_stride[2] = {RTR_UNICYCLE_NZ, RTR_UNICYCLE_NCOND};
      const int finite = mm_rt_all_finite(arg[0], 4 * RTR_UNICYCLE_NQ) && mm_rt_all_finite(arg[1], 4 * RTR_UNICYCLE_NZ)
                         && mm_rt_all_finite(arg[2], 4 * RTR_UNICYCLE_NY) && mm_rt_all_finite(arg[3], 4 * RTR_UNICYCLE_NY)
                         && mm_rt_all_finite(arg[4], 4 * RTR_UNICYCLE_NY);
      simd_law(arg, stride, res, res_stride);
      for (int r = 0; r < 4; ++r) {
        const long k = i + r;
        const double* p = P + k * p_stride;
        if (finite && p_ok && (p_stride == 0 || parameters_ok(p)) && regular(m4 + r * RTR_UNICYCLE_NCOND, p) == RTR_UNICYCLE_OK
            && mm_rt_all_finite(u4 + r * RTR_UNICYCLE_NZ, RTR_UNICYCLE_NZ) && !QP_BRANCH(u4 + r * RTR_UNICYCLE_NZ)) {
          memcpy(U + k * RTR_UNICYCLE_NZ, u4 + r * RTR_UNICYCLE_NZ, RTR_UNICYCLE_NZ * sizeof(double));
          if (margins) memcpy(margins + k * RTR_UNICYCLE_NCOND, m4 + r * RTR_UNICYCLE_NCOND, RTR_UNICYCLE_NCOND * sizeof(double));
          status[k] = RTR_UNICYCLE_OK;
        } else if ((status[k] = law_row(k, Q, Z, YD, YD_DOT, YD_DDOT, P, p_stride, U, margins)) != RTR_UNICYCLE_OK
                   && status[k] != RTR_UNICYCLE_LIMITED) {
          ++failed;
        }
      }
    }
#endif
  for (; i < n; ++i)
    if ((status[i] = law_row(i, Q, Z, YD, YD_DOT, YD_DDOT, P, p_stride, U, margins)) != RTR_UNICYCLE_OK
        && status[i] != RTR_UNICYCLE_LIMITED) ++failed;
  return failed;
}

/* The law in the form every law has: x = (q, z) (no ξ), terms = (yd, yd_dot, yd_ddot). */
static int law_x(const double* x, const double* terms, const double* p, double* u, double* xi_dot, double* m) {
  (void)xi_dot;
  return law(x, x + RTR_UNICYCLE_NQ, terms, terms + RTR_UNICYCLE_NY, terms + 2 * RTR_UNICYCLE_NY, p, u, m);
}

int rtr_unicycle_control_state(const double* q, const double* z, const double* xi, const double* terms,
                         const double* p, double* u, double* xi_dot, double* margins) {
  (void)xi; (void)xi_dot;
  if (!terms) return RTR_UNICYCLE_BAD_ARGUMENT;
  return rtr_unicycle_control(q, z, terms, terms + RTR_UNICYCLE_NY, terms + 2 * RTR_UNICYCLE_NY, p, u, margins);
}

static int conditions(const double* x, double* m) {
  const casadi_real* arg[rtr_unicycle_conditions_SZ_ARG];
  casadi_real* res[rtr_unicycle_conditions_SZ_RES];
  casadi_int iw[rtr_unicycle_conditions_SZ_IW + 1];
  casadi_real w[rtr_unicycle_conditions_SZ_W + 1];
  arg[0] = x; arg[1] = x + RTR_UNICYCLE_NQ; res[0] = m;
  return rtr_unicycle_conditions(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
}

int rtr_unicycle_conditions_batch(long n, const double* X, double* margins) {
  long i = 0;
  if (n < 0 || (n > 0 && (!X || !margins))) return RTR_UNICYCLE_BAD_ARGUMENT;
#if MM_SIMD && SIMD_CONDITIONS
  if (mm_simd_available())
    for (; i + 4 <= n && mm_rt_all_finite(X + i * RTR_UNICYCLE_NX, 4 * RTR_UNICYCLE_NX); i += 4) {
      const double* arg4[2] = {X + i * RTR_UNICYCLE_NX, X + i * RTR_UNICYCLE_NX + RTR_UNICYCLE_NQ};
      const long stride[2] = {RTR_UNICYCLE_NX, RTR_UNICYCLE_NX}, res_stride[1] = {RTR_UNICYCLE_NCOND};
      double* res4[1] = {margins + i * RTR_UNICYCLE_NCOND};
      simd_conditions(arg4, stride, res4, res_stride);
    }
#endif
  for (; i < n; ++i) { /* the rest, and from the first four rows with a NaN or Inf */
    if (!mm_rt_all_finite(X + i * RTR_UNICYCLE_NX, RTR_UNICYCLE_NX)) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (conditions(X + i * RTR_UNICYCLE_NX, margins + i * RTR_UNICYCLE_NCOND)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_conditions_at_rest_batch(long n, const double* Q, double* margins) {
  const casadi_real* arg[rtr_unicycle_conditions_SZ_ARG];
  casadi_real* res[rtr_unicycle_conditions_SZ_RES];
  casadi_int iw[rtr_unicycle_conditions_SZ_IW + 1];
  casadi_real w[rtr_unicycle_conditions_SZ_W + 1];
  const double rest[RTR_UNICYCLE_NZ] = {0};
  long i = 0;
  if (n < 0 || (n > 0 && (!Q || !margins))) return RTR_UNICYCLE_BAD_ARGUMENT;
#if MM_SIMD && SIMD_CONDITIONS
  if (mm_simd_available())
    for (; i + 4 <= n && mm_rt_all_finite(Q + i * RTR_UNICYCLE_NQ, 4 * RTR_UNICYCLE_NQ); i += 4) {
      const double* arg4[2] = {Q + i * RTR_UNICYCLE_NQ, rest};
      const long stride[2] = {RTR_UNICYCLE_NQ, 0}, res_stride[1] = {RTR_UNICYCLE_NCOND};
      double* res4[1] = {margins + i * RTR_UNICYCLE_NCOND};
      simd_conditions(arg4, stride, res4, res_stride);
    }
#endif
  arg[1] = rest;
  for (; i < n; ++i) { /* the rest, and from the first four rows with a NaN or Inf */
    arg[0] = Q + i * RTR_UNICYCLE_NQ;
    res[0] = margins + i * RTR_UNICYCLE_NCOND;
    if (!mm_rt_all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (rtr_unicycle_conditions(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_dets_batch(long n, const double* Q, double* det_m, double* det_r) {
  const casadi_real* arg[rtr_unicycle_dets_SZ_ARG];
  casadi_real* res[rtr_unicycle_dets_SZ_RES];
  casadi_int iw[rtr_unicycle_dets_SZ_IW + 1];
  casadi_real w[rtr_unicycle_dets_SZ_W + 1];
  long i = 0;
  if (n < 0 || (n > 0 && (!Q || !det_m || !det_r))) return RTR_UNICYCLE_BAD_ARGUMENT;
#if MM_SIMD && SIMD_DETS
  if (mm_simd_available())
    for (; i + 4 <= n && mm_rt_all_finite(Q + i * RTR_UNICYCLE_NQ, 4 * RTR_UNICYCLE_NQ); i += 4) {
      const double* arg4[1] = {Q + i * RTR_UNICYCLE_NQ};
      const long stride[1] = {RTR_UNICYCLE_NQ}, res_stride[2] = {1, 1};
      double* res4[2] = {det_m + i, det_r + i};
      simd_dets(arg4, stride, res4, res_stride);
    }
#endif
  for (; i < n; ++i) { /* the rest, and from the first four rows with a NaN or Inf */
    arg[0] = Q + i * RTR_UNICYCLE_NQ;
    if (!mm_rt_all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    res[0] = det_m + i; res[1] = det_r + i;
    if (rtr_unicycle_dets(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_margins_batch(long n, const double* Q, double* det_m, double* det_r,
                         double* sigma_min, double* Phi) {
  const casadi_real* arg[rtr_unicycle_margins_SZ_ARG];
  casadi_real* res[rtr_unicycle_margins_SZ_RES];
  casadi_int iw[rtr_unicycle_margins_SZ_IW + 1];
  casadi_real w[rtr_unicycle_margins_SZ_W + 1];
  double local[RTR_UNICYCLE_NY * RTR_UNICYCLE_NY];
  if (n < 0 || (n > 0 && (!Q || !det_m || !det_r))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    double* phi = Phi ? Phi + i * RTR_UNICYCLE_NY * RTR_UNICYCLE_NY : local;
    arg[0] = Q + i * RTR_UNICYCLE_NQ;
    if (!mm_rt_all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    res[0] = det_m + i; res[1] = det_r + i; res[2] = phi;
    if (rtr_unicycle_margins(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
    if (sigma_min) {
      if (phi != local) memcpy(local, phi, sizeof local);
      sigma_min[i] = mm_rt_sigma_min(local, RTR_UNICYCLE_NY); /* one-sided Jacobi */
    }
  }
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_outputs(const double* q, double* y) {
  return rtr_unicycle_outputs_batch(1, q, y);
}

int rtr_unicycle_outputs_batch(long n, const double* Q, double* Y) {
  const casadi_real* arg[rtr_unicycle_y_SZ_ARG];
  casadi_real* res[rtr_unicycle_y_SZ_RES];
  casadi_int iw[rtr_unicycle_y_SZ_IW + 1];
  casadi_real w[rtr_unicycle_y_SZ_W + 1];
  if (n < 0 || (n > 0 && (!Q || !Y))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = Q + i * RTR_UNICYCLE_NQ;
    res[0] = Y + i * RTR_UNICYCLE_NY;
    if (!mm_rt_all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (rtr_unicycle_y(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

/* ----------------------------------------------------------------- integration */

/* One classical RK4 step of f (mm_runtime.c) over the whole state x (NX). */
static int rk4(mm_rt_rhs f, const void* context, double t, double h, double* x) {
  double work[5 * RTR_UNICYCLE_NX];
  return mm_rt_rk4(f, context, t, h, x, RTR_UNICYCLE_NX, work);
}

struct held { const double* u; const double* p; };

/* The model with the input held (and the law's state, if any, constant). */
static int held_rhs(const void* context, double t, const double* x, double* xdot) {
  const struct held* c = (const struct held*)context;
  const casadi_real* arg[rtr_unicycle_forward_SZ_ARG];
  casadi_real* res[rtr_unicycle_forward_SZ_RES];
  casadi_int iw[rtr_unicycle_forward_SZ_IW + 1];
  casadi_real w[rtr_unicycle_forward_SZ_W + 1];
  (void)t;
  arg[0] = x; arg[1] = x + RTR_UNICYCLE_NQ; arg[2] = c->u; arg[3] = c->p;
  res[0] = xdot; res[1] = xdot + RTR_UNICYCLE_NQ;
  for (int i = RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ; i < RTR_UNICYCLE_NX; ++i) xdot[i] = 0.0; /* the law's state ξ is held */
  return rtr_unicycle_forward(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
}

static int held_step(double* x, const double* u, const double* p, double h) {
  struct held c;
  c.u = u; c.p = p;
  return rk4(held_rhs, &c, 0.0, h, x);
}

int rtr_unicycle_plant_step(const double* x, const double* u, const double* p, double h, double* x_next) {
  double x_local[RTR_UNICYCLE_NX];
  int status;
  if (!x || !u || !p || !x_next || !(h > 0) || !isfinite(h)) return RTR_UNICYCLE_BAD_ARGUMENT;
  if ((status = rtr_unicycle_check_parameters(p, NULL)) != RTR_UNICYCLE_OK) return status;
  if (!mm_rt_all_finite(x, RTR_UNICYCLE_NX) || !mm_rt_all_finite(u, RTR_UNICYCLE_NZ)) return RTR_UNICYCLE_NONFINITE_INPUT;
  memcpy(x_local, x, sizeof x_local);
  if ((status = held_step(x_local, u, p, h)) != RTR_UNICYCLE_OK) return status;
  if (!mm_rt_all_finite(x_local, RTR_UNICYCLE_NX)) return RTR_UNICYCLE_NONFINITE_OUTPUT;
  memcpy(x_next, x_local, sizeof x_local);
  return RTR_UNICYCLE_OK;
}

/* The part of rtr_unicycle_api.c that follows the compiled trajectory "paper_desired" (mm_casadi.codegen
 * appends it when the code is generated with a trajectory). */

/* The law's trajectory terms at t (NT × NY: yd, yd_dot, ...); a NULL term is skipped. */
static int desired_terms(double t, double* const* terms) {
  const casadi_real* arg[rtr_unicycle_desired_SZ_ARG];
  casadi_real* res[rtr_unicycle_desired_SZ_RES];
  casadi_int iw[rtr_unicycle_desired_SZ_IW + 1];
  casadi_real w[rtr_unicycle_desired_SZ_W + 1];
  arg[0] = &t;
  for (int k = 0; k < RTR_UNICYCLE_NT; ++k) res[k] = terms[k];
  return rtr_unicycle_desired(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
}

static int desired(double t, double* terms) {
  double* each[RTR_UNICYCLE_NT];
  for (int k = 0; k < RTR_UNICYCLE_NT; ++k) each[k] = terms + k * RTR_UNICYCLE_NY;
  return desired_terms(t, each);
}

int rtr_unicycle_desired_terms(double t, double* terms) {
  if (!terms) return RTR_UNICYCLE_BAD_ARGUMENT;
  if (!isfinite(t)) return RTR_UNICYCLE_NONFINITE_INPUT;
  return desired(t, terms);
}

int rtr_unicycle_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT) {
  if (n < 0 || (n > 0 && (!t || !YD || !YD_DOT || !YD_DDOT))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    const long y = i * RTR_UNICYCLE_NY;
    if (!isfinite(t[i])) return RTR_UNICYCLE_NONFINITE_INPUT;
    double* first[RTR_UNICYCLE_NT] = {YD + y, YD_DOT + y, YD_DDOT + y}; /* higher terms skipped */
    if (desired_terms(t[i], first)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

/* The model under the law at every stage (law and plant in one generated graph). */
static int closed_loop_rhs(const void* context, double t, const double* x, double* xdot) {
  const casadi_real* arg[rtr_unicycle_closed_loop_SZ_ARG];
  casadi_real* res[rtr_unicycle_closed_loop_SZ_RES];
  casadi_int iw[rtr_unicycle_closed_loop_SZ_IW + 1];
  casadi_real w[rtr_unicycle_closed_loop_SZ_W + 1];
  double terms[RTR_UNICYCLE_NT * RTR_UNICYCLE_NY];
  int status;
  if ((status = desired(t, terms))) return status;
  arg[0] = x; arg[1] = x + RTR_UNICYCLE_NQ; arg[2] = x + RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ;
  for (int k = 0; k < RTR_UNICYCLE_NT; ++k) arg[3 + k] = terms + k * RTR_UNICYCLE_NY;
  arg[3 + RTR_UNICYCLE_NT] = (const double*)context;
  res[0] = xdot; res[1] = xdot + RTR_UNICYCLE_NQ; res[2] = xdot + RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ;
#if MM_QP_SPLIT
  double u[RTR_UNICYCLE_NZ];
  res[3] = u; /* the decoupled torque; beyond a limit, the plant again under the QP's */
  if (rtr_unicycle_closed_loop(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  if (exceeds(u)) {
    struct held c;
    if ((status = torque_qp(x, (const double*)context, u)) != RTR_UNICYCLE_OK) return status;
    c.u = u; c.p = (const double*)context;
    return held_rhs(&c, t, x, xdot);
  }
  return RTR_UNICYCLE_OK;
#else
  return rtr_unicycle_closed_loop(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
#endif
}

int rtr_unicycle_rhs(double t, const double* x, const double* p, double* xdot) {
  if (!x || !p || !xdot) return RTR_UNICYCLE_BAD_ARGUMENT;
  return closed_loop_rhs(p, t, x, xdot);
}
/* A margin that changed sign since the previous step: the motion crossed a singular set between
 * two steps, however fast. Its entry of m is set to 0, where it crossed. */
static int crossed(const double* m_previous, double* m) {
  for (int i = 0; i < RTR_UNICYCLE_NCOND; ++i)
    if (m_previous[i] * m[i] < 0) {
      m[i] = 0.0;
      return RTR_UNICYCLE_SINGULAR;
    }
  return RTR_UNICYCLE_OK;
}

/* The law at a sample (t, x): at x itself, or at the model's prediction of the state a
 * fraction alpha into the hold interval the new input acts on (B holds the inputs already
 * computed: those of the next delay periods, or the previous one). */
static int sample(const double* x, double t, const double* B, int delay, double alpha,
                  long substeps, double dt, const double* p, double* u, double* xi_dot, double* m) {
  double x_eval[RTR_UNICYCLE_NX], terms[RTR_UNICYCLE_NT * RTR_UNICYCLE_NY], t_eval = t;
  int status;
  memcpy(x_eval, x, sizeof x_eval);
  if (alpha > 0) {
    const double period = substeps * dt;
    const int last = delay > 0 ? delay - 1 : 0;
    const long n = (long)ceil(alpha * substeps - 1e-9);
    for (int j = 0; j < delay; ++j)
      for (long i = 0; i < substeps; ++i)
        if ((status = held_step(x_eval, B + j * RTR_UNICYCLE_NZ, p, dt))) return status;
    for (long i = 0; i < n; ++i)
      if ((status = held_step(x_eval, B + last * RTR_UNICYCLE_NZ, p, alpha * period / n))) return status;
    t_eval = t + (delay + alpha) * period;
  }
  if ((status = desired(t_eval, terms))) return status;
  status = rtr_unicycle_control_state(x_eval, x_eval + RTR_UNICYCLE_NQ, x_eval + RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ, terms, p, u, xi_dot, m);
  return status == RTR_UNICYCLE_NONFINITE_INPUT ? RTR_UNICYCLE_NONFINITE_OUTPUT : status == RTR_UNICYCLE_LIMITED ? RTR_UNICYCLE_OK : status;
}

int rtr_unicycle_simulate(const double* x0, double t0, double dt, long n_steps, long substeps, int delay,
                    double predictor, long decimation, const double* p, long capacity, double* XT,
                    double* U, double* margins, long* n_rows, double* t_stop, double* stop_margins) {
  double x[RTR_UNICYCLE_NX], u[RTR_UNICYCLE_NZ], m[RTR_UNICYCLE_NCOND], m_previous[RTR_UNICYCLE_NCOND];
  double B[(RTR_UNICYCLE_MAX_DELAY + 1) * RTR_UNICYCLE_NZ], xi_dot[RTR_UNICYCLE_NXI + 1] = {0};
  int status = RTR_UNICYCLE_OK, limited = 0;
  long rows = 0, k;
  if (!x0 || !p || !XT || !n_rows || !t_stop || !(dt > 0) || !isfinite(dt) || n_steps < 0
      || substeps < 0 || decimation < 1 || delay < 0 || delay > RTR_UNICYCLE_MAX_DELAY
      || !(predictor >= 0 && predictor <= 1) || (substeps == 0 && (delay > 0 || predictor > 0))
      || capacity < n_steps / decimation + 1)
    return RTR_UNICYCLE_BAD_ARGUMENT;
  *n_rows = 0;
  *t_stop = t0;
  if ((status = rtr_unicycle_check_parameters(p, NULL)) != RTR_UNICYCLE_OK) return status;
  if (!mm_rt_all_finite(x0, RTR_UNICYCLE_NX) || !isfinite(t0)) return RTR_UNICYCLE_NONFINITE_INPUT;
  memcpy(x, x0, sizeof x);
  for (k = 0;; ++k) {
    const double t = t0 + k * dt;
    if (!mm_rt_all_finite(x, RTR_UNICYCLE_NX)) { status = RTR_UNICYCLE_NONFINITE_OUTPUT; break; }
    if (substeps > 0 && k % substeps == 0) {
      double u_new[RTR_UNICYCLE_NZ];
      if (k > 0) /* the law's state, held over the period, takes its step: xi += period xi_dot */
        for (int i = 0; i < RTR_UNICYCLE_NXI; ++i) x[RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ + i] += substeps * dt * xi_dot[i];
      if (k == 0) { /* until the first computed input acts: the law at x0 */
        status = sample(x, t, B, 0, 0.0, substeps, dt, p, u_new, xi_dot, m);
        if (status != RTR_UNICYCLE_OK) break;
        for (int j = 0; j <= RTR_UNICYCLE_MAX_DELAY; ++j) memcpy(B + j * RTR_UNICYCLE_NZ, u_new, sizeof u_new);
      }
      status = sample(x, t, B, delay, predictor, substeps, dt, p, u_new, xi_dot, m);
      if (status != RTR_UNICYCLE_OK) break;
      if (delay > 0) {
        memcpy(u, B, sizeof u);
        memmove(B, B + RTR_UNICYCLE_NZ, (size_t)(delay - 1) * sizeof u);
        memcpy(B + (delay - 1) * RTR_UNICYCLE_NZ, u_new, sizeof u);
      } else {
        memcpy(u, u_new, sizeof u);
        memcpy(B, u_new, sizeof u);
      }
    }
    if ((status = conditions(x, m)) != RTR_UNICYCLE_OK) break;
    if ((status = regular(m, p)) != RTR_UNICYCLE_OK) break;
    if (k == 0) memcpy(m_previous, m, sizeof m);
    if ((status = crossed(m_previous, m)) != RTR_UNICYCLE_OK) break;
    memcpy(m_previous, m, sizeof m);
    if (k % decimation == 0) {
      if (substeps == 0) { /* continuous: the law at this state */
        double terms[RTR_UNICYCLE_NT * RTR_UNICYCLE_NY], m_law[RTR_UNICYCLE_NCOND];
        if ((status = desired(t, terms))) break;
        if ((status = law_x(x, terms, p, u, xi_dot, m_law))) break;
      }
      memcpy(XT + rows * (RTR_UNICYCLE_NX + 1), x, sizeof x);
      XT[rows * (RTR_UNICYCLE_NX + 1) + RTR_UNICYCLE_NX] = t;
      if (U) memcpy(U + rows * RTR_UNICYCLE_NZ, u, sizeof u);
      limited |= at_limit(u);
      if (margins) memcpy(margins + rows * RTR_UNICYCLE_NCOND, m, sizeof m);
      *n_rows = ++rows;
    }
    if (k == n_steps) break;
    status = substeps > 0 ? held_step(x, u, p, dt) : rk4(closed_loop_rhs, p, t, dt, x);
    if (status != RTR_UNICYCLE_OK) { ++k; break; } /* the failed step would have ended at t + dt */
  }
  *t_stop = t0 + k * dt;
  if (stop_margins && status != RTR_UNICYCLE_OK) memcpy(stop_margins, m, sizeof m);
  return status == RTR_UNICYCLE_OK && limited ? RTR_UNICYCLE_LIMITED : status;
}

/* ----------------------------------------------------------------- adaptive integration */

/* A row of the output: state x at t, the law's input there (when U, or with torque limits:
 * *limited is set when it is on one) and the margins m. */
static int write_row(long row, double t, const double* x, const double* p, const double* m, double* XT,
                     double* U, double* margins, int* limited) {
  int status;
  if (U || MM_QP) {
    double terms[RTR_UNICYCLE_NT * RTR_UNICYCLE_NY], m_law[RTR_UNICYCLE_NCOND], xi_dot[RTR_UNICYCLE_NXI + 1], u[RTR_UNICYCLE_NZ];
    double* u_row = U ? U + row * RTR_UNICYCLE_NZ : u;
    if ((status = desired(t, terms))) return status;
    if ((status = law_x(x, terms, p, u_row, xi_dot, m_law))) return status;
    *limited |= at_limit(u_row);
  }
  memcpy(XT + row * (RTR_UNICYCLE_NX + 1), x, RTR_UNICYCLE_NX * sizeof(double));
  XT[row * (RTR_UNICYCLE_NX + 1) + RTR_UNICYCLE_NX] = t;
  if (margins) memcpy(margins + row * RTR_UNICYCLE_NCOND, m, RTR_UNICYCLE_NCOND * sizeof(double));
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_simulate_adaptive(const double* x0, double t0, double dt, long n_out, double rtol, double atol,
                             long max_steps, const double* p, long capacity, double* XT, double* U,
                             double* margins, long* n_rows, double* t_stop, double* stop_margins,
                             long* stats) {
  /* DOP853 (mm_runtime.c): stages K, the dense output's coefficients F */
  double K[16 * RTR_UNICYCLE_NX], F[7 * RTR_UNICYCLE_NX], work[4 * RTR_UNICYCLE_NX], y[RTR_UNICYCLE_NX], y_new[RTR_UNICYCLE_NX], x_out[RTR_UNICYCLE_NX];
  double m[RTR_UNICYCLE_NCOND], m_previous[RTR_UNICYCLE_NCOND], t = t0, h_abs = 0;
  const double t_end = t0 + n_out * dt;
  long rows = 0, nfev = 0, steps = 0, rejected = 0;
  int status, limited = 0;
  if (!x0 || !p || !XT || !n_rows || !t_stop || !(dt > 0) || !isfinite(dt) || n_out < 0
      || !(rtol > 0) || !isfinite(rtol) || !(atol > 0) || !isfinite(atol) || max_steps < 1
      || capacity < n_out + 1)
    return RTR_UNICYCLE_BAD_ARGUMENT;
  *n_rows = 0;
  *t_stop = t0;
  if ((status = rtr_unicycle_check_parameters(p, NULL)) != RTR_UNICYCLE_OK) return status;
  if (!mm_rt_all_finite(x0, RTR_UNICYCLE_NX) || !isfinite(t0)) return RTR_UNICYCLE_NONFINITE_INPUT;
  memcpy(y, x0, sizeof y);
  if ((status = conditions(y, m)) || (status = regular(m, p)) || (status = write_row(0, t0, y, p, m, XT, U, margins, &limited)))
    goto done;
  *n_rows = rows = 1;
  memcpy(m_previous, m, sizeof m);
  if (n_out > 0) {
    if ((status = closed_loop_rhs(p, t, y, K))) goto done;
    ++nfev;
    if ((status = mm_rt_dop853_first_step(closed_loop_rhs, p, t, y, K, t_end - t0, rtol, atol, RTR_UNICYCLE_NX, &h_abs,
                                             &nfev, work)))
      goto done;
  }
  while (rows <= n_out) {
    double t_new, h, error_norm;
    int rejected_here = 0;
    for (;;) { /* try steps until one is accepted (scipy's control: safety 0.9, factors 0.2 .. 10) */
      const double min_step = 10 * (nextafter(t, INFINITY) - t);
      if (!(h_abs >= min_step)) { status = RTR_UNICYCLE_INTEGRATION_FAILED; goto done; }
      t_new = t + h_abs > t_end ? t_end : t + h_abs;
      h = t_new - t;
      if ((status = mm_rt_dop853_step(closed_loop_rhs, p, t, y, h, rtol, atol, RTR_UNICYCLE_NX, K, y_new, &error_norm,
                                   work)))
        goto done;
      nfev += 12;
      if (error_norm < 1) {
        double factor = error_norm == 0 ? 10.0 : fmin(10.0, 0.9 * pow(error_norm, -1.0 / 8));
        h_abs = h * (rejected_here ? fmin(1.0, factor) : factor);
        break;
      }
      h_abs = h * fmax(0.2, 0.9 * pow(error_norm, -1.0 / 8)); /* NaN error: the smallest factor */
      ++rejected;
      rejected_here = 1;
    }
    if (++steps > max_steps) { status = RTR_UNICYCLE_INTEGRATION_FAILED; goto done; }
    if (!mm_rt_all_finite(y_new, RTR_UNICYCLE_NX)) { status = RTR_UNICYCLE_NONFINITE_OUTPUT; t = t_new; goto done; }
    if ((status = conditions(y_new, m)) || (status = regular(m, p)) || (status = crossed(m_previous, m))) {
      t = t_new;
      goto done;
    }
    memcpy(m_previous, m, sizeof m);
    if ((rows == n_out ? t_end : t0 + rows * dt) <= t_new) { /* output rows inside this step */
      if ((status = mm_rt_dop853_dense(closed_loop_rhs, p, t, y, y_new, h, RTR_UNICYCLE_NX, K, F, work))) goto done;
      nfev += 3;
      for (; rows <= n_out; ++rows) {
        const double t_row = rows == n_out ? t_end : t0 + rows * dt, x = (t_row - t) / h;
        double m_row[RTR_UNICYCLE_NCOND];
        if (t_row > t_new) break;
        mm_rt_dop853_eval(F, y, x, RTR_UNICYCLE_NX, x_out);
        if (t_row == t_new) memcpy(x_out, y_new, sizeof x_out);
        if ((status = conditions(x_out, m_row)) || (status = regular(m_row, p))) {
          memcpy(m, m_row, sizeof m);
          t = t_row;
          goto done;
        }
        if ((status = write_row(rows, t_row, x_out, p, m_row, XT, U, margins, &limited))) { t = t_row; goto done; }
        *n_rows = rows + 1;
      }
    }
    t = t_new;
    memcpy(y, y_new, sizeof y);
    memcpy(K, K + 12 * RTR_UNICYCLE_NX, RTR_UNICYCLE_NX * sizeof(double));
  }
done:
  *t_stop = t;
  if (stats) {
    stats[0] = nfev;
    stats[1] = steps;
    stats[2] = rejected;
  }
  if (stop_margins && status != RTR_UNICYCLE_OK) memcpy(stop_margins, m, sizeof m);
  return status == RTR_UNICYCLE_OK && limited ? RTR_UNICYCLE_LIMITED : status;
}

