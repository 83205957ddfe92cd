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

static int all_finite(const double* x, long n) {
  double acc = 0.0;
  for (long i = 0; i < n; ++i) acc += x[i] * 0.0; /* NaN iff some x[i] is NaN or +-Inf */
  return acc == 0.0;
}

/* The status of margins m against the thresholds in p: the first condition below its own. */
static int regular(const double* m, const double* p) {
  for (int i = 0; i < RTR_UNICYCLE_NCOND; ++i)
    if (!(fabs(m[i]) >= p[RTR_UNICYCLE_P_THRESHOLDS + i]))
      return i == 0 ? RTR_UNICYCLE_SINGULAR_PHI_M : i == 1 ? RTR_UNICYCLE_SINGULAR_PHI_R : RTR_UNICYCLE_SINGULAR_OTHER;
  return RTR_UNICYCLE_OK;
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

long rtr_unicycle_law_batch(long n, const double* Q, const double* Z, const double* YD,
                      const double* YD_DOT, const double* YD_DDOT, const double* P,
                      long p_stride, double* U, double* margins, int* status) {
  long failed = 0;
  if (n < 0 || p_stride < 0 || (n > 0 && (!Q || !Z || !YD || !YD_DOT || !YD_DDOT || !P || !U || !status)))
    return -RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    const long y = i * RTR_UNICYCLE_NY;
    status[i] = rtr_unicycle_control(Q + i * RTR_UNICYCLE_NQ, Z + i * RTR_UNICYCLE_NZ, YD + y, YD_DOT + y, YD_DDOT + y,
                               P + i * p_stride, U + i * RTR_UNICYCLE_NZ,
                               margins ? margins + i * RTR_UNICYCLE_NCOND : NULL);
    if (status[i] != RTR_UNICYCLE_OK) {
      for (int k = 0; k < RTR_UNICYCLE_NZ; ++k) U[i * RTR_UNICYCLE_NZ + k] = NAN;
      ++failed;
    }
  }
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
  if (n < 0 || (n > 0 && (!X || !margins))) return RTR_UNICYCLE_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    if (!all_finite(X + i * RTR_UNICYCLE_NX, RTR_UNICYCLE_NX)) return RTR_UNICYCLE_NONFINITE_INPUT;
    if (conditions(X + i * RTR_UNICYCLE_NX, margins + i * RTR_UNICYCLE_NCOND)) return RTR_UNICYCLE_EVAL_FAILED;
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
      return i == 0 ? RTR_UNICYCLE_SINGULAR_PHI_M : i == 1 ? RTR_UNICYCLE_SINGULAR_PHI_R : RTR_UNICYCLE_SINGULAR_OTHER;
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
