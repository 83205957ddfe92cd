/* rtr_unicycle_api.c — C API of the decoupling controller "rtr_unicycle" (mm_casadi). See rtr_unicycle_api.h.
 * Filled in from mm_casadi/templates/api.c.in by mm_casadi.codegen; do not edit (regenerate). */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "rtr_unicycle.h"
#include "rtr_unicycle_api.h"

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the NaN/Inf checks of this API need IEEE arithmetic: do not build it with -ffast-math"
#endif

static const double DEFAULTS[RTR_UNICYCLE_NP] = {100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 0.02, 0.01};
static const double LOWER[RTR_UNICYCLE_NP] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
static const int STRICT[RTR_UNICYCLE_NP] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
static const char* const NAMES[RTR_UNICYCLE_NP] = {"Kp_X", "Kp_Y", "Kp_x_p", "Kp_y_p", "Kp_z_p", "Kd_X", "Kd_Y", "Kd_x_p", "Kd_y_p", "Kd_z_p", "threshold_platform", "threshold_arm"};
static const char* const CONDITIONS[RTR_UNICYCLE_NCOND] = {"platform", "arm"};

static int all_finite(const double* x, long n) {
  double acc = 0.0;
  for (long i = 0; i < n; ++i) acc += x[i] * 0.0; /* NaN iff some x[i] is NaN or +-Inf */
  return acc == 0.0;
}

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
  const long all[8] = {RTR_UNICYCLE_NQ, RTR_UNICYCLE_NZ, RTR_UNICYCLE_NY, RTR_UNICYCLE_NX, RTR_UNICYCLE_NP, RTR_UNICYCLE_NCOND,
                       RTR_UNICYCLE_NP_MODEL, RTR_UNICYCLE_MAX_DELAY};
  for (int i = 0; dims && i < n && i < 8; ++i) dims[i] = all[i];
  return 8;
}

/* The generated law without any check: u (NZ) and margins (NCOND). */
static int law(const double* q, const double* z, const double* yd, const double* yd_dot,
               const double* yd_ddot, const double* p, double* u, double* m) {
  const casadi_real* arg[rtr_unicycle_law_SZ_ARG];
  casadi_real* res[rtr_unicycle_law_SZ_RES];
  casadi_int iw[rtr_unicycle_law_SZ_IW + 1];
  casadi_real w[rtr_unicycle_law_SZ_W + 1];
  arg[0] = q; arg[1] = z; arg[2] = yd; arg[3] = yd_dot; arg[4] = yd_ddot; arg[5] = p;
  res[0] = u; res[1] = m;
  return rtr_unicycle_law(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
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
  if (!all_finite(q, RTR_UNICYCLE_NQ) || !all_finite(z, RTR_UNICYCLE_NZ) || !all_finite(yd, RTR_UNICYCLE_NY)
      || !all_finite(yd_dot, RTR_UNICYCLE_NY) || !all_finite(yd_ddot, RTR_UNICYCLE_NY))
    return RTR_UNICYCLE_NONFINITE_INPUT;
  if ((status = law(q, z, yd, yd_dot, yd_ddot, p, u_local, m)) != RTR_UNICYCLE_OK) return status;
  if (margins) memcpy(margins, m, sizeof m);
  if ((status = regular(m, p)) != RTR_UNICYCLE_OK) return status;
  if (!all_finite(u_local, RTR_UNICYCLE_NZ)) return RTR_UNICYCLE_NONFINITE_OUTPUT;
  memcpy(u, u_local, sizeof u_local);
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_control_packed(const double* in, const double* p, double* out) {
  const double* yd;
  if (!in || !out) return RTR_UNICYCLE_BAD_ARGUMENT;
  yd = in + RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ;
  return rtr_unicycle_control(in, in + RTR_UNICYCLE_NQ, yd, yd + RTR_UNICYCLE_NY, yd + 2 * RTR_UNICYCLE_NY, p, out,
                        out + RTR_UNICYCLE_NZ);
}

/* Row i of a law batch through the checked scalar call; U's row is NaN when not OK. */
static int law_row(long i, const double* Q, const double* Z, const double* YD, const double* YD_DOT,
                   const double* YD_DDOT, const double* P, long p_stride, double* U, double* margins) {
  const long y = i * RTR_UNICYCLE_NY;
  int status = rtr_unicycle_control(Q + i * RTR_UNICYCLE_NQ, Z + i * RTR_UNICYCLE_NZ, YD + y, YD_DOT + y, YD_DDOT + y,
                              P + i * p_stride, U + i * RTR_UNICYCLE_NZ, margins ? margins + i * RTR_UNICYCLE_NCOND : NULL);
  if (status != RTR_UNICYCLE_OK)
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
      const int finite = all_finite(arg[0], 4 * RTR_UNICYCLE_NQ) && all_finite(arg[1], 4 * RTR_UNICYCLE_NZ)
                         && all_finite(arg[2], 4 * RTR_UNICYCLE_NY) && all_finite(arg[3], 4 * RTR_UNICYCLE_NY)
                         && all_finite(arg[4], 4 * RTR_UNICYCLE_NY);
      simd_law(arg, stride, res, res_stride);
      for (int r = 0; r < 4; ++r) {
        const long k = i + r;
        const double* p = P + k * p_stride;
        if (finite && p_ok && (p_stride == 0 || parameters_ok(p)) && regular(m4 + r * RTR_UNICYCLE_NCOND, p) == RTR_UNICYCLE_OK
            && all_finite(u4 + r * RTR_UNICYCLE_NZ, RTR_UNICYCLE_NZ)) {
          memcpy(U + k * RTR_UNICYCLE_NZ, u4 + r * RTR_UNICYCLE_NZ, RTR_UNICYCLE_NZ * sizeof(double));
          if (margins) memcpy(margins + k * RTR_UNICYCLE_NCOND, m4 + r * RTR_UNICYCLE_NCOND, RTR_UNICYCLE_NCOND * sizeof(double));
          status[k] = RTR_UNICYCLE_OK;
        } else if ((status[k] = law_row(k, Q, Z, YD, YD_DOT, YD_DDOT, P, p_stride, U, margins)) != RTR_UNICYCLE_OK) {
          ++failed;
        }
      }
    }
#endif
  for (; i < n; ++i)
    if ((status[i] = law_row(i, Q, Z, YD, YD_DOT, YD_DDOT, P, p_stride, U, margins)) != RTR_UNICYCLE_OK) ++failed;
  return failed;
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
    for (; i + 4 <= n && all_finite(X + i * RTR_UNICYCLE_NX, 4 * RTR_UNICYCLE_NX); i += 4) {
      const double* arg4[2] = {X + i * RTR_UNICYCLE_NX, X + i * RTR_UNICYCLE_NX + RTR_UNICYCLE_NQ};
      const long stride[2] = {RTR_UNICYCLE_NX, RTR_UNICYCLE_NX}, res_stride[1] = {RTR_UNICYCLE_NCOND};
      double* res4[1] = {margins + i * RTR_UNICYCLE_NCOND};
      simd_conditions(arg4, stride, res4, res_stride);
    }
#endif
  for (; i < n; ++i) { /* the rest, and from the first four rows with a NaN or Inf */
    if (!all_finite(X + i * RTR_UNICYCLE_NX, RTR_UNICYCLE_NX)) return RTR_UNICYCLE_NONFINITE_INPUT;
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
    for (; i + 4 <= n && all_finite(Q + i * RTR_UNICYCLE_NQ, 4 * RTR_UNICYCLE_NQ); i += 4) {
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
    if (!all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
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
    for (; i + 4 <= n && all_finite(Q + i * RTR_UNICYCLE_NQ, 4 * RTR_UNICYCLE_NQ); i += 4) {
      const double* arg4[1] = {Q + i * RTR_UNICYCLE_NQ};
      const long stride[1] = {RTR_UNICYCLE_NQ}, res_stride[2] = {1, 1};
      double* res4[2] = {det_m + i, det_r + i};
      simd_dets(arg4, stride, res4, res_stride);
    }
#endif
  for (; i < n; ++i) { /* the rest, and from the first four rows with a NaN or Inf */
    arg[0] = Q + i * RTR_UNICYCLE_NQ;
    if (!all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    res[0] = det_m + i; res[1] = det_r + i;
    if (rtr_unicycle_dets(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

/* Smallest singular value of the NY × NY column-major A (overwritten): one-sided Jacobi
 * (Hestenes) rotations orthogonalise the columns; their norms are the singular values. */
static double sigma_min_jacobi(double* A) {
  const int n = RTR_UNICYCLE_NY;
  double smallest = INFINITY;
  for (int sweep = 0; sweep < 60; ++sweep) {
    int rotated = 0;
    for (int p = 0; p < n - 1; ++p)
      for (int q = p + 1; q < n; ++q) {
        double alpha = 0, beta = 0, gamma = 0, zeta, t, c, s;
        for (int i = 0; i < n; ++i) {
          alpha += A[p * n + i] * A[p * n + i];
          beta += A[q * n + i] * A[q * n + i];
          gamma += A[p * n + i] * A[q * n + i];
        }
        if (!(fabs(gamma) > 1e-15 * sqrt(alpha * beta))) continue;
        zeta = (beta - alpha) / (2 * gamma);
        t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1 + zeta * zeta));
        c = 1 / sqrt(1 + t * t);
        s = c * t;
        for (int i = 0; i < n; ++i) {
          double ap = A[p * n + i], aq = A[q * n + i];
          A[p * n + i] = c * ap - s * aq;
          A[q * n + i] = s * ap + c * aq;
        }
        rotated = 1;
      }
    if (!rotated) break;
  }
  for (int p = 0; p < n; ++p) {
    double norm2 = 0;
    for (int i = 0; i < n; ++i) norm2 += A[p * n + i] * A[p * n + i];
    if (norm2 < smallest) smallest = norm2;
  }
  return sqrt(smallest);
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
    if (!all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    res[0] = det_m + i; res[1] = det_r + i; res[2] = phi;
    if (rtr_unicycle_margins(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
    if (sigma_min) {
      if (phi != local) memcpy(local, phi, sizeof local);
      sigma_min[i] = sigma_min_jacobi(local);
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
    if (!all_finite(arg[0], RTR_UNICYCLE_NQ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (rtr_unicycle_y(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

static int desired(double t, double* yd, double* yd_dot, double* yd_ddot) {
  const casadi_real* arg[rtr_unicycle_desired_SZ_ARG];
  casadi_real* res[rtr_unicycle_desired_SZ_RES];
  casadi_int iw[rtr_unicycle_desired_SZ_IW + 1];
  casadi_real w[rtr_unicycle_desired_SZ_W + 1];
  arg[0] = &t;
  res[0] = yd; res[1] = yd_dot; res[2] = yd_ddot;
  return rtr_unicycle_desired(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
}

int rtr_unicycle_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT) {
  if (n < 0 || (n > 0 && (!t || !YD || !YD_DOT || !YD_DDOT))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    const long y = i * RTR_UNICYCLE_NY;
    if (!isfinite(t[i])) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (desired(t[i], YD + y, YD_DOT + y, YD_DDOT + y)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

/* ----------------------------------------------------------------- integration */

/* A right-hand side xdot = f(t, x) with its context. */
typedef int (*rhs_fn)(const void* context, double t, const double* x, double* xdot);

/* One classical RK4 step of f from (t, x), in place; the same arithmetic as mm_casadi.rk4_step. */
static int rk4(rhs_fn f, const void* context, double t, double h, double* x) {
  double k[4][RTR_UNICYCLE_NX], tmp[RTR_UNICYCLE_NX];
  int status, i;
  if ((status = f(context, t, x, k[0]))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) tmp[i] = x[i] + h / 2 * k[0][i];
  if ((status = f(context, t + h / 2, tmp, k[1]))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) tmp[i] = x[i] + h / 2 * k[1][i];
  if ((status = f(context, t + h / 2, tmp, k[2]))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) tmp[i] = x[i] + h * k[2][i];
  if ((status = f(context, t + h, tmp, k[3]))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) x[i] = x[i] + h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
  return RTR_UNICYCLE_OK;
}

struct held { const double* u; const double* p; };

/* The model with the input held. */
static int held_rhs(const void* context, double t, const double* x, double* xdot) {
  const struct held* c = (const struct held*)context;
  const casadi_real* arg[rtr_unicycle_forward_SZ_ARG];
  casadi_real* res[rtr_unicycle_forward_SZ_RES];
  casadi_int iw[rtr_unicycle_forward_SZ_IW + 1];
  casadi_real w[rtr_unicycle_forward_SZ_W + 1];
  (void)t;
  arg[0] = x; arg[1] = x + RTR_UNICYCLE_NQ; arg[2] = c->u; arg[3] = c->p;
  res[0] = xdot; res[1] = xdot + RTR_UNICYCLE_NQ;
  return rtr_unicycle_forward(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
}

/* The model under the law at every stage (law and plant in one generated graph). */
static int closed_loop_rhs(const void* context, double t, const double* x, double* xdot) {
  const casadi_real* arg[rtr_unicycle_closed_loop_SZ_ARG];
  casadi_real* res[rtr_unicycle_closed_loop_SZ_RES];
  casadi_int iw[rtr_unicycle_closed_loop_SZ_IW + 1];
  casadi_real w[rtr_unicycle_closed_loop_SZ_W + 1];
  double yd[3][RTR_UNICYCLE_NY];
  int status;
  if ((status = desired(t, yd[0], yd[1], yd[2]))) return status;
  arg[0] = x; arg[1] = x + RTR_UNICYCLE_NQ; arg[2] = yd[0]; arg[3] = yd[1]; arg[4] = yd[2];
  arg[5] = (const double*)context;
  res[0] = xdot; res[1] = xdot + RTR_UNICYCLE_NQ;
  return rtr_unicycle_closed_loop(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
}

int rtr_unicycle_rhs(double t, const double* x, const double* p, double* xdot) {
  if (!x || !p || !xdot) return RTR_UNICYCLE_BAD_ARGUMENT;
  return closed_loop_rhs(p, t, x, xdot);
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
  if (!all_finite(x, RTR_UNICYCLE_NX) || !all_finite(u, RTR_UNICYCLE_NZ)) return RTR_UNICYCLE_NONFINITE_INPUT;
  memcpy(x_local, x, sizeof x_local);
  if ((status = held_step(x_local, u, p, h)) != RTR_UNICYCLE_OK) return status;
  if (!all_finite(x_local, RTR_UNICYCLE_NX)) return RTR_UNICYCLE_NONFINITE_OUTPUT;
  memcpy(x_next, x_local, sizeof x_local);
  return RTR_UNICYCLE_OK;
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
                  long substeps, double dt, const double* p, double* u, double* m) {
  double x_eval[RTR_UNICYCLE_NX], yd[3][RTR_UNICYCLE_NY], t_eval = t;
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
  if ((status = desired(t_eval, yd[0], yd[1], yd[2]))) return status;
  status = rtr_unicycle_control(x_eval, x_eval + RTR_UNICYCLE_NQ, yd[0], yd[1], yd[2], p, u, m);
  return status == RTR_UNICYCLE_NONFINITE_INPUT ? RTR_UNICYCLE_NONFINITE_OUTPUT : status;
}

int rtr_unicycle_simulate(const double* x0, double t0, double dt, long n_steps, long substeps, int delay,
                    double predictor, long decimation, const double* p, long capacity, double* XT,
                    double* U, double* margins, long* n_rows, double* t_stop, double* stop_margins) {
  double x[RTR_UNICYCLE_NX], u[RTR_UNICYCLE_NZ], m[RTR_UNICYCLE_NCOND], m_previous[RTR_UNICYCLE_NCOND];
  double B[(RTR_UNICYCLE_MAX_DELAY + 1) * RTR_UNICYCLE_NZ];
  int status = RTR_UNICYCLE_OK;
  long rows = 0, k;
  if (!x0 || !p || !XT || !n_rows || !t_stop || !(dt > 0) || !isfinite(dt) || n_steps < 0
      || substeps < 0 || decimation < 1 || delay < 0 || delay > RTR_UNICYCLE_MAX_DELAY
      || !(predictor >= 0 && predictor <= 1) || (substeps == 0 && (delay > 0 || predictor > 0))
      || capacity < n_steps / decimation + 1)
    return RTR_UNICYCLE_BAD_ARGUMENT;
  *n_rows = 0;
  *t_stop = t0;
  if ((status = rtr_unicycle_check_parameters(p, NULL)) != RTR_UNICYCLE_OK) return status;
  if (!all_finite(x0, RTR_UNICYCLE_NX) || !isfinite(t0)) return RTR_UNICYCLE_NONFINITE_INPUT;
  memcpy(x, x0, sizeof x);
  for (k = 0;; ++k) {
    const double t = t0 + k * dt;
    if (!all_finite(x, RTR_UNICYCLE_NX)) { status = RTR_UNICYCLE_NONFINITE_OUTPUT; break; }
    if (substeps > 0 && k % substeps == 0) {
      double u_new[RTR_UNICYCLE_NZ];
      if (k == 0) { /* until the first computed input acts: the law at x0 */
        status = sample(x, t, B, 0, 0.0, substeps, dt, p, u_new, m);
        if (status != RTR_UNICYCLE_OK) break;
        for (int j = 0; j <= RTR_UNICYCLE_MAX_DELAY; ++j) memcpy(B + j * RTR_UNICYCLE_NZ, u_new, sizeof u_new);
      }
      status = sample(x, t, B, delay, predictor, substeps, dt, p, u_new, m);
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
        double yd[3][RTR_UNICYCLE_NY], m_law[RTR_UNICYCLE_NCOND];
        if ((status = desired(t, yd[0], yd[1], yd[2]))) break;
        if ((status = law(x, x + RTR_UNICYCLE_NQ, yd[0], yd[1], yd[2], p, u, m_law))) break;
      }
      memcpy(XT + rows * (RTR_UNICYCLE_NX + 1), x, sizeof x);
      XT[rows * (RTR_UNICYCLE_NX + 1) + RTR_UNICYCLE_NX] = t;
      if (U) memcpy(U + rows * RTR_UNICYCLE_NZ, u, sizeof u);
      if (margins) memcpy(margins + rows * RTR_UNICYCLE_NCOND, m, sizeof m);
      *n_rows = ++rows;
    }
    if (k == n_steps) break;
    status = substeps > 0 ? held_step(x, u, p, dt) : rk4(closed_loop_rhs, p, t, dt, x);
    if (status != RTR_UNICYCLE_OK) { ++k; break; } /* the failed step would have ended at t + dt */
  }
  *t_stop = t0 + k * dt;
  if (stop_margins && status != RTR_UNICYCLE_OK) memcpy(stop_margins, m, sizeof m);
  return status;
}

/* ----------------------------------------------------------------- adaptive integration */

/* Dormand–Prince 8(5,3), DOP853 (Hairer, Nørsett & Wanner, Solving ODEs I, II.5 and their
 * dop853.f): 12 stages and the first same as last, the 5th- and 3rd-order error estimators and
 * a 7th-order dense output from 3 more stages; coefficients as in scipy.integrate.DOP853. */
static const double DOP_C[16] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778};
static const double DOP_A[16][16] = {
  {0.0},
  {0.05260015195876773},
  {0.0197250569845379, 0.0591751709536137},
  {0.02958758547680685, 0.0, 0.08876275643042054},
  {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792},
  {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242},
  {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125},
  {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023},
  {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996},
  {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627},
  {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196},
  {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636},
  {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259},
  {0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298},
  {0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325},
  {-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987},
};
static const double DOP_B[12] = {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259};
static const double DOP_E3[13] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0};
static const double DOP_E5[13] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0};
static const double DOP_D[4][16] = {
  {-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894},
  {10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408},
  {19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279},
  {-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564},
};

/* The RMS norm of v / scale, the norm of the step control. */
static double rms(const double* v, const double* scale) {
  double sum = 0;
  for (int i = 0; i < RTR_UNICYCLE_NX; ++i) sum += (v[i] / scale[i]) * (v[i] / scale[i]);
  return sqrt(sum / RTR_UNICYCLE_NX);
}

/* The first step (Hairer, Nørsett & Wanner II.4; scipy's select_initial_step): one evaluation. */
static int first_step(const double* p, double t, const double* y, const double* f, double span,
                      double rtol, double atol, double* h, long* nfev) {
  double scale[RTR_UNICYCLE_NX], y1[RTR_UNICYCLE_NX], f1[RTR_UNICYCLE_NX], df[RTR_UNICYCLE_NX], d0, d1, d2, h0, h1;
  int status, i;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) scale[i] = atol + fabs(y[i]) * rtol;
  d0 = rms(y, scale);
  d1 = rms(f, scale);
  h0 = d0 < 1e-5 || d1 < 1e-5 ? 1e-6 : 0.01 * d0 / d1;
  if (h0 > span) h0 = span;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) y1[i] = y[i] + h0 * f[i];
  if ((status = closed_loop_rhs(p, t + h0, y1, f1))) return status;
  ++*nfev;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) df[i] = f1[i] - f[i];
  d2 = rms(df, scale) / h0;
  h1 = d1 <= 1e-15 && d2 <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 1.0 / 8);
  *h = fmin(fmin(100 * h0, h1), span);
  return RTR_UNICYCLE_OK;
}

/* One DOP853 step of h from (t, y) with K[0] = f(t, y): y_new, K[1..12] (K[12] = f(t + h, y_new))
 * and the error norm, scaled by atol + max(|y|, |y_new|) rtol. */
/* Stage s: K[s] = f(t + c_s h, y + h sum_j a_sj K[j]). */
static int dop853_stage(const double* p, double t, const double* y, double h, double K[16][RTR_UNICYCLE_NX], int s) {
  double tmp[RTR_UNICYCLE_NX];
  for (int i = 0; i < RTR_UNICYCLE_NX; ++i) {
    double dy = 0;
    for (int j = 0; j < s; ++j) dy += DOP_A[s][j] * K[j][i];
    tmp[i] = y[i] + h * dy;
  }
  return closed_loop_rhs(p, t + DOP_C[s] * h, tmp, K[s]);
}

static int dop853_step(const double* p, double t, const double* y, double h, double rtol, double atol,
                       double K[16][RTR_UNICYCLE_NX], double* y_new, double* error_norm) {
  double e3 = 0, e5 = 0;
  int status, s, j, i;
  for (s = 1; s < 12; ++s)
    if ((status = dop853_stage(p, t, y, h, K, s))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) {
    double dy = 0;
    for (j = 0; j < 12; ++j) dy += DOP_B[j] * K[j][i];
    y_new[i] = y[i] + h * dy;
  }
  if ((status = closed_loop_rhs(p, t + h, y_new, K[12]))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) {
    const double scale = atol + fmax(fabs(y[i]), fabs(y_new[i])) * rtol;
    double a = 0, b = 0;
    for (j = 0; j < 13; ++j) {
      a += DOP_E5[j] * K[j][i];
      b += DOP_E3[j] * K[j][i];
    }
    e5 += (a / scale) * (a / scale);
    e3 += (b / scale) * (b / scale);
  }
  *error_norm = e5 == 0 && e3 == 0 ? 0.0 : fabs(h) * e5 / sqrt((e5 + 0.01 * e3) * RTR_UNICYCLE_NX);
  return RTR_UNICYCLE_OK;
}

/* The dense output of the step (t, y) -> (t + h, y_new): K[13..15] (3 evaluations) and the
 * interpolant's coefficients F (7 × NX). */
static int dop853_dense(const double* p, double t, const double* y, const double* y_new, double h,
                        double K[16][RTR_UNICYCLE_NX], double F[7][RTR_UNICYCLE_NX]) {
  int status, s, j, i;
  for (s = 13; s < 16; ++s)
    if ((status = dop853_stage(p, t, y, h, K, s))) return status;
  for (i = 0; i < RTR_UNICYCLE_NX; ++i) {
    const double delta = y_new[i] - y[i];
    F[0][i] = delta;
    F[1][i] = h * K[0][i] - delta;
    F[2][i] = 2 * delta - h * (K[12][i] + K[0][i]);
    for (s = 0; s < 4; ++s) {
      double d = 0;
      for (j = 0; j < 16; ++j) d += DOP_D[s][j] * K[j][i];
      F[3 + s][i] = h * d;
    }
  }
  return RTR_UNICYCLE_OK;
}

/* A row of the output: state x at t, the law's input there (when U) and the margins m. */
static int write_row(long row, double t, const double* x, const double* p, const double* m, double* XT,
                     double* U, double* margins) {
  int status;
  if (U) {
    double yd[3][RTR_UNICYCLE_NY], m_law[RTR_UNICYCLE_NCOND];
    if ((status = desired(t, yd[0], yd[1], yd[2]))) return status;
    if ((status = law(x, x + RTR_UNICYCLE_NQ, yd[0], yd[1], yd[2], p, U + row * RTR_UNICYCLE_NZ, m_law))) return status;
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
  double K[16][RTR_UNICYCLE_NX], F[7][RTR_UNICYCLE_NX], y[RTR_UNICYCLE_NX], y_new[RTR_UNICYCLE_NX], x_out[RTR_UNICYCLE_NX];
  double m[RTR_UNICYCLE_NCOND], m_previous[RTR_UNICYCLE_NCOND], t = t0, h_abs = 0;
  const double t_end = t0 + n_out * dt;
  long rows = 0, nfev = 0, steps = 0, rejected = 0;
  int status;
  if (!x0 || !p || !XT || !n_rows || !t_stop || !(dt > 0) || !isfinite(dt) || n_out < 0
      || !(rtol > 0) || !isfinite(rtol) || !(atol > 0) || !isfinite(atol) || max_steps < 1
      || capacity < n_out + 1)
    return RTR_UNICYCLE_BAD_ARGUMENT;
  *n_rows = 0;
  *t_stop = t0;
  if ((status = rtr_unicycle_check_parameters(p, NULL)) != RTR_UNICYCLE_OK) return status;
  if (!all_finite(x0, RTR_UNICYCLE_NX) || !isfinite(t0)) return RTR_UNICYCLE_NONFINITE_INPUT;
  memcpy(y, x0, sizeof y);
  if ((status = conditions(y, m)) || (status = regular(m, p)) || (status = write_row(0, t0, y, p, m, XT, U, margins)))
    goto done;
  *n_rows = rows = 1;
  memcpy(m_previous, m, sizeof m);
  if (n_out > 0) {
    if ((status = closed_loop_rhs(p, t, y, K[0]))) goto done;
    ++nfev;
    if ((status = first_step(p, t, y, K[0], t_end - t0, rtol, atol, &h_abs, &nfev))) goto done;
  }
  while (rows <= n_out) {
    double t_new, h, error_norm;
    int rejected_here = 0;
    for (;;) { /* try steps until one is accepted (scipy's control: safety 0.9, factors 0.2 .. 10) */
      const double min_step = 10 * (nextafter(t, INFINITY) - t);
      if (!(h_abs >= min_step)) { status = RTR_UNICYCLE_INTEGRATION_FAILED; goto done; }
      t_new = t + h_abs > t_end ? t_end : t + h_abs;
      h = t_new - t;
      if ((status = dop853_step(p, t, y, h, rtol, atol, K, y_new, &error_norm))) goto done;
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
    if (!all_finite(y_new, RTR_UNICYCLE_NX)) { status = RTR_UNICYCLE_NONFINITE_OUTPUT; t = t_new; goto done; }
    if ((status = conditions(y_new, m)) || (status = regular(m, p)) || (status = crossed(m_previous, m))) {
      t = t_new;
      goto done;
    }
    memcpy(m_previous, m, sizeof m);
    if ((rows == n_out ? t_end : t0 + rows * dt) <= t_new) { /* output rows inside this step */
      if ((status = dop853_dense(p, t, y, y_new, h, K, F))) goto done;
      nfev += 3;
      for (; rows <= n_out; ++rows) {
        const double t_row = rows == n_out ? t_end : t0 + rows * dt, x = (t_row - t) / h;
        double m_row[RTR_UNICYCLE_NCOND];
        if (t_row > t_new) break;
        for (int i = 0; i < RTR_UNICYCLE_NX; ++i) { /* Horner in x and 1 - x, as scipy */
          double v = 0;
          for (int s = 6; s >= 0; --s) v = (v + F[s][i]) * ((6 - s) % 2 == 0 ? x : 1 - x);
          x_out[i] = y[i] + v;
        }
        if (t_row == t_new) memcpy(x_out, y_new, sizeof x_out);
        if ((status = conditions(x_out, m_row)) || (status = regular(m_row, p))) {
          memcpy(m, m_row, sizeof m);
          t = t_row;
          goto done;
        }
        if ((status = write_row(rows, t_row, x_out, p, m_row, XT, U, margins))) { t = t_row; goto done; }
        *n_rows = rows + 1;
      }
    }
    t = t_new;
    memcpy(y, y_new, sizeof y);
    memcpy(K[0], K[12], sizeof K[0]);
  }
done:
  *t_stop = t;
  if (stats) {
    stats[0] = nfev;
    stats[1] = steps;
    stats[2] = rejected;
  }
  if (stop_margins && status != RTR_UNICYCLE_OK) memcpy(stop_margins, m, sizeof m);
  return status;
}
