/* rtr_unicycle_api.c — C API of the decoupling controller "rtr_unicycle" (mm_casadi). See rtr_unicycle_api.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rtr_unicycle.h"
#include "rtr_unicycle_api.h"

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "the NaN/Inf checks of this API need IEEE arithmetic: do not build it with -ffast-math"
#endif

static int all_finite(const double* x, long n) {
  double acc = 0.0;
  for (long i = 0; i < n; ++i) acc += x[i] * 0.0; /* NaN iff some x[i] is NaN or +-Inf */
  return acc == 0.0;
}

/* The one regularity test: |margin| >= threshold, NaN is singular. */
static int regular(const double* margins, const double* thresholds) {
  for (int i = 0; i < RTR_UNICYCLE_NC; ++i)
    if (!(fabs(margins[i]) >= thresholds[i]))
      return i == 0 ? RTR_UNICYCLE_SINGULAR_PHI_M : i == 1 ? RTR_UNICYCLE_SINGULAR_PHI_R : RTR_UNICYCLE_SINGULAR_OTHER;
  return RTR_UNICYCLE_OK;
}

static int thresholds_ok(const double* thresholds) {
  if (!thresholds) return 0;
  for (int i = 0; i < RTR_UNICYCLE_NC; ++i)
    if (!(thresholds[i] > 0) || !isfinite(thresholds[i])) return 0;
  return 1;
}

int rtr_unicycle_control(const double* q, const double* z, const double* yd, const double* yd_dot,
                    const double* yd_ddot, const double* Kp, const double* Kd,
                    const double* thresholds, double* u, double* margins) {
  const casadi_real* arg[rtr_unicycle_law_SZ_ARG];
  casadi_real* res[rtr_unicycle_law_SZ_RES];
  casadi_int iw[rtr_unicycle_law_SZ_IW + 1];
  casadi_real w[rtr_unicycle_law_SZ_W + 1];
  double u_local[RTR_UNICYCLE_NZ], m_local[RTR_UNICYCLE_NC];
  int status;
  if (!q || !z || !yd || !yd_dot || !yd_ddot || !Kp || !Kd || !u || !thresholds_ok(thresholds))
    return RTR_UNICYCLE_BAD_ARGUMENT;
  if (!all_finite(q, RTR_UNICYCLE_NQ) || !all_finite(z, RTR_UNICYCLE_NZ) || !all_finite(yd, RTR_UNICYCLE_NY)
      || !all_finite(yd_dot, RTR_UNICYCLE_NY) || !all_finite(yd_ddot, RTR_UNICYCLE_NY)
      || !all_finite(Kp, RTR_UNICYCLE_NY) || !all_finite(Kd, RTR_UNICYCLE_NY))
    return RTR_UNICYCLE_NONFINITE_INPUT;
  arg[0] = q; arg[1] = z; arg[2] = yd; arg[3] = yd_dot; arg[4] = yd_ddot; arg[5] = Kp; arg[6] = Kd;
  res[0] = u_local; res[1] = m_local;
  if (rtr_unicycle_law(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  if (margins) memcpy(margins, m_local, sizeof m_local);
  status = regular(m_local, thresholds);
  if (status != RTR_UNICYCLE_OK) return status;
  if (!all_finite(u_local, RTR_UNICYCLE_NZ)) return RTR_UNICYCLE_NONFINITE_OUTPUT;
  memcpy(u, u_local, sizeof u_local);
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_control_packed(const double* in, const double* gains, const double* thresholds, double* out) {
  const double* yd;
  if (!in || !gains || !out) return RTR_UNICYCLE_BAD_ARGUMENT;
  yd = in + RTR_UNICYCLE_NQ + RTR_UNICYCLE_NZ;
  return rtr_unicycle_control(in, in + RTR_UNICYCLE_NQ, yd, yd + RTR_UNICYCLE_NY, yd + 2 * RTR_UNICYCLE_NY, gains,
                         gains + RTR_UNICYCLE_NY, thresholds, out, out + RTR_UNICYCLE_NZ);
}

long rtr_unicycle_law_batch(long n, const double* Q, const double* Z, const double* YD,
                       const double* YD_DOT, const double* YD_DDOT, const double* Kp,
                       const double* Kd, const double* thresholds, double* U, double* margins,
                       int* status) {
  long failed = 0;
  if (n < 0 || (n > 0 && (!Q || !Z || !YD || !YD_DOT || !YD_DDOT || !U || !status)))
    return -RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    const long y = i * RTR_UNICYCLE_NY;
    status[i] = rtr_unicycle_control(Q + i * RTR_UNICYCLE_NQ, Z + i * RTR_UNICYCLE_NZ, YD + y, YD_DOT + y,
                                YD_DDOT + y, Kp, Kd, thresholds, U + i * RTR_UNICYCLE_NZ,
                                margins ? margins + RTR_UNICYCLE_NC * i : NULL);
    if (status[i] != RTR_UNICYCLE_OK) {
      for (int k = 0; k < RTR_UNICYCLE_NZ; ++k) U[i * RTR_UNICYCLE_NZ + k] = NAN;
      ++failed;
    }
  }
  return failed;
}

int rtr_unicycle_conditions_batch(long n, const double* Q, const double* Z, double* M) {
  const casadi_real* arg[rtr_unicycle_conditions_SZ_ARG];
  casadi_real* res[rtr_unicycle_conditions_SZ_RES];
  casadi_int iw[rtr_unicycle_conditions_SZ_IW + 1];
  casadi_real w[rtr_unicycle_conditions_SZ_W + 1];
  if (n < 0 || (n > 0 && (!Q || !Z || !M))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = Q + i * RTR_UNICYCLE_NQ; arg[1] = Z + i * RTR_UNICYCLE_NZ;
    if (!all_finite(arg[0], RTR_UNICYCLE_NQ) || !all_finite(arg[1], RTR_UNICYCLE_NZ)) return RTR_UNICYCLE_NONFINITE_INPUT;
    res[0] = M + i * RTR_UNICYCLE_NC;
    if (rtr_unicycle_conditions(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_dets_batch(long n, const double* Q, double* det_m, double* det_r) {
  const casadi_real* arg[rtr_unicycle_dets_SZ_ARG];
  casadi_real* res[rtr_unicycle_dets_SZ_RES];
  casadi_int iw[rtr_unicycle_dets_SZ_IW + 1];
  casadi_real w[rtr_unicycle_dets_SZ_W + 1];
  if (n < 0 || (n > 0 && (!Q || !det_m || !det_r))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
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
        double alpha = 0, beta = 0, gamma = 0;
        for (int i = 0; i < n; ++i) {
          alpha += A[p * n + i] * A[p * n + i];
          beta += A[q * n + i] * A[q * n + i];
          gamma += A[p * n + i] * A[q * n + i];
        }
        if (!(fabs(gamma) > 1e-15 * sqrt(alpha * beta))) continue;
        double zeta = (beta - alpha) / (2 * gamma);
        double t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1 + zeta * zeta));
        double c = 1 / sqrt(1 + t * t), s = c * t;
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

int rtr_unicycle_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT) {
  const casadi_real* arg[rtr_unicycle_desired_SZ_ARG];
  casadi_real* res[rtr_unicycle_desired_SZ_RES];
  casadi_int iw[rtr_unicycle_desired_SZ_IW + 1];
  casadi_real w[rtr_unicycle_desired_SZ_W + 1];
  if (n < 0 || (n > 0 && (!t || !YD || !YD_DOT || !YD_DDOT))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = t + i;
    res[0] = YD + i * RTR_UNICYCLE_NY; res[1] = YD_DOT + i * RTR_UNICYCLE_NY; res[2] = YD_DDOT + i * RTR_UNICYCLE_NY;
    if (!isfinite(t[i])) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (rtr_unicycle_desired(arg, res, iw, w, 0)) return RTR_UNICYCLE_EVAL_FAILED;
  }
  return RTR_UNICYCLE_OK;
}

int rtr_unicycle_simulate(const double* x0, double t0, const double* thresholds, double* XT, double* M,
                     long* n_valid) {
  const casadi_real* arg[rtr_unicycle_traj_SZ_ARG];
  casadi_real* res[rtr_unicycle_traj_SZ_RES];
  casadi_int* iw;
  casadi_real* w;
  double *T, *X;
  int status = RTR_UNICYCLE_OK, failed;
  if (!x0 || !XT || !M || !n_valid || !thresholds_ok(thresholds)) return RTR_UNICYCLE_BAD_ARGUMENT;
  *n_valid = 0;
  if (!all_finite(x0, RTR_UNICYCLE_NX) || !isfinite(t0)) return RTR_UNICYCLE_NONFINITE_INPUT;
  status = rtr_unicycle_conditions_batch(1, x0, x0 + RTR_UNICYCLE_NQ, M);
  if (status != RTR_UNICYCLE_OK) return status;
  status = regular(M, thresholds); /* a singular start: no step is taken */
  if (status != RTR_UNICYCLE_OK) return status;
  /* One trajectory is not the control hot path: its work memory may come from the heap. */
  iw = malloc((rtr_unicycle_traj_SZ_IW + 1) * sizeof(casadi_int));
  w = malloc((rtr_unicycle_traj_SZ_W + 1) * sizeof(casadi_real));
  T = malloc(RTR_UNICYCLE_TRAJ_STEPS * sizeof(double));
  X = malloc(RTR_UNICYCLE_TRAJ_STEPS * RTR_UNICYCLE_NX * sizeof(double));
  failed = !iw || !w || !T || !X;
  if (!failed) {
    for (long k = 0; k < RTR_UNICYCLE_TRAJ_STEPS; ++k) T[k] = t0 + k * RTR_UNICYCLE_TRAJ_DT; /* exact grid */
    arg[0] = x0; arg[1] = T; res[0] = X; res[1] = M;
    failed = rtr_unicycle_traj(arg, res, iw, w, 0);
    for (long k = 0; k < RTR_UNICYCLE_TRAJ_STEPS && !failed; ++k) {
      memcpy(XT + k * (RTR_UNICYCLE_NX + 1), X + k * RTR_UNICYCLE_NX, RTR_UNICYCLE_NX * sizeof(double));
      XT[k * (RTR_UNICYCLE_NX + 1) + RTR_UNICYCLE_NX] = t0 + (k + 1) * RTR_UNICYCLE_TRAJ_DT;
    }
  }
  free(iw);
  free(w);
  free(T);
  free(X);
  if (failed) return RTR_UNICYCLE_EVAL_FAILED;
  for (long k = 0; k < RTR_UNICYCLE_TRAJ_STEPS; ++k) {
    if (!all_finite(XT + k * (RTR_UNICYCLE_NX + 1), RTR_UNICYCLE_NX + 1)) { status = RTR_UNICYCLE_NONFINITE_OUTPUT; break; }
    status = regular(M + k * RTR_UNICYCLE_NC, thresholds);
    if (status != RTR_UNICYCLE_OK) break;
    *n_valid = k + 1;
  }
  return status;
}
