"""The hand-written C API over the CasADi-generated code: its C text and its ctypes signatures."""
from __future__ import annotations

import ctypes
from string import Template

__all__ = ["STATUS", "api_header", "api_source", "bind"]

#: Status codes returned by every ``<model>_*`` API call (``<MODEL>_<KEY>`` in C).
STATUS = {
    "OK": 0,
    "SINGULAR_PHI_M": 1,     # platform margin (condition 0) below its threshold
    "SINGULAR_PHI_R": 2,     # arm margin (condition 1) below its threshold
    "NONFINITE_INPUT": 3,    # NaN or Inf in an input
    "NONFINITE_OUTPUT": 4,   # the law produced NaN or Inf
    "BAD_ARGUMENT": 5,       # NULL pointer, n < 0, threshold not > 0
    "EVAL_FAILED": 6,        # a generated function returned non-zero
    "SINGULAR_OTHER": 7,     # a further condition (e.g. an angle representation) below its threshold
}

_HEADER = Template(r"""/* ${name}_api.h — C API of the decoupling controller "${name}" (mm_casadi).
 * Hand-written template filled in by mm_casadi.codegen; sizes are those of the generated code.
 * Arrays are double, states row-major (one state per row); every call is reentrant: work
 * memory lives on the caller's stack, nothing is allocated on the heap in the control path. */
#ifndef ${NAME}_API_H
#define ${NAME}_API_H
#ifdef __cplusplus
extern "C" {
#endif

#define ${NAME}_NQ ${nq}          /* generalised coordinates q */
#define ${NAME}_NZ ${nz}          /* auxiliary velocities z = inputs u */
#define ${NAME}_NY ${ny}          /* outputs y */
#define ${NAME}_NX ${nx}          /* closed-loop state x = (q, z) */
#define ${NAME}_NC ${nc}          /* regularity conditions (${conditions}) */
#define ${NAME}_TRAJ_STEPS ${steps} /* RK4 steps of ${name}_simulate */
#define ${NAME}_TRAJ_DT ${dt}     /* its step [s] */

${status}

/* u = law (14)+(18)+(19) at (q, z) for desired (yd, yd_dot, yd_ddot) and gains Kp, Kd (NY each).
 * The law is refused (status SINGULAR_*) when a regularity margin is below its threshold
 * (thresholds: NC values > 0, in the conditions' units, see the manifest's policy).
 * Writes u (NZ) only when the status is OK; margins (NC) when not NULL. */
int ${name}_control(const double* q, const double* z, const double* yd, const double* yd_dot,
                    const double* yd_ddot, const double* Kp, const double* Kd,
                    const double* thresholds, double* u, double* margins);

/* The same with the inputs packed: in = (q, z, yd, yd_dot, yd_ddot) (NQ + NZ + 3 NY),
 * gains = (Kp, Kd) (2 NY), out = (u, margins) (NZ + NC; u written only when OK). */
int ${name}_control_packed(const double* in, const double* gains, const double* thresholds, double* out);

/* The same for n rows; status[i] per row, U rows that are not OK are set to NaN.
 * Returns the number of rows whose status is not OK, or -BAD_ARGUMENT. */
long ${name}_law_batch(long n, const double* Q, const double* Z, const double* YD,
                       const double* YD_DOT, const double* YD_DDOT, const double* Kp,
                       const double* Kd, const double* thresholds, double* U, double* margins,
                       int* status);

/* The regularity margins (n × NC) of n states (q, z): Q is n × NQ, Z n × NZ. */
int ${name}_conditions_batch(long n, const double* Q, const double* Z, double* M);

/* det_Phi_m, det_Phi_r (n each) of n configurations, from the cheapest graph (${name}_dets).
 * NONFINITE_INPUT at the first row with a NaN or Inf. */
int ${name}_dets_batch(long n, const double* Q, double* det_m, double* det_r);

/* det_Phi_m, det_Phi_r, and when not NULL sigma_min(Phi) (one-sided Jacobi SVD, accurate near
 * singularities) and Phi itself (n × NY·NY, column-major per row), of n configurations. */
int ${name}_margins_batch(long n, const double* Q, double* det_m, double* det_r,
                          double* sigma_min, double* Phi);

/* The outputs y(q) (NY) of one configuration. */
int ${name}_outputs(const double* q, double* y);

/* The outputs of n configurations: Y is n × NY. */
int ${name}_outputs_batch(long n, const double* Q, double* Y);

/* The compiled desired trajectory at n times: YD, YD_DOT, YD_DDOT are n × NY. */
int ${name}_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT);

/* Closed loop of the generated trajectory from x0 = (q, z) at t0: TRAJ_STEPS RK4 steps of
 * TRAJ_DT. XT is TRAJ_STEPS × (NX + 1) (state then time, per row), M TRAJ_STEPS × NC margins.
 * *n_valid is the number of leading rows that are regular and finite; the status says why it
 * stopped (OK when all are). A singular x0 returns its status at once with *n_valid = 0 and
 * its margins in M's first row. Build without -ffast-math (checked at compile time). */
int ${name}_simulate(const double* x0, double t0, const double* thresholds, double* XT, double* M,
                     long* n_valid);

#ifdef __cplusplus
}
#endif
#endif
""")

_SOURCE = Template(r"""/* ${name}_api.c — C API of the decoupling controller "${name}" (mm_casadi). See ${name}_api.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "${name}.h"
#include "${name}_api.h"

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
  for (int i = 0; i < ${NAME}_NC; ++i)
    if (!(fabs(margins[i]) >= thresholds[i]))
      return i == 0 ? ${NAME}_SINGULAR_PHI_M : i == 1 ? ${NAME}_SINGULAR_PHI_R : ${NAME}_SINGULAR_OTHER;
  return ${NAME}_OK;
}

static int thresholds_ok(const double* thresholds) {
  if (!thresholds) return 0;
  for (int i = 0; i < ${NAME}_NC; ++i)
    if (!(thresholds[i] > 0) || !isfinite(thresholds[i])) return 0;
  return 1;
}

int ${name}_control(const double* q, const double* z, const double* yd, const double* yd_dot,
                    const double* yd_ddot, const double* Kp, const double* Kd,
                    const double* thresholds, double* u, double* margins) {
  const casadi_real* arg[${name}_law_SZ_ARG];
  casadi_real* res[${name}_law_SZ_RES];
  casadi_int iw[${name}_law_SZ_IW + 1];
  casadi_real w[${name}_law_SZ_W + 1];
  double u_local[${NAME}_NZ], m_local[${NAME}_NC];
  int status;
  if (!q || !z || !yd || !yd_dot || !yd_ddot || !Kp || !Kd || !u || !thresholds_ok(thresholds))
    return ${NAME}_BAD_ARGUMENT;
  if (!all_finite(q, ${NAME}_NQ) || !all_finite(z, ${NAME}_NZ) || !all_finite(yd, ${NAME}_NY)
      || !all_finite(yd_dot, ${NAME}_NY) || !all_finite(yd_ddot, ${NAME}_NY)
      || !all_finite(Kp, ${NAME}_NY) || !all_finite(Kd, ${NAME}_NY))
    return ${NAME}_NONFINITE_INPUT;
  arg[0] = q; arg[1] = z; arg[2] = yd; arg[3] = yd_dot; arg[4] = yd_ddot; arg[5] = Kp; arg[6] = Kd;
  res[0] = u_local; res[1] = m_local;
  if (${name}_law(arg, res, iw, w, 0)) return ${NAME}_EVAL_FAILED;
  if (margins) memcpy(margins, m_local, sizeof m_local);
  status = regular(m_local, thresholds);
  if (status != ${NAME}_OK) return status;
  if (!all_finite(u_local, ${NAME}_NZ)) return ${NAME}_NONFINITE_OUTPUT;
  memcpy(u, u_local, sizeof u_local);
  return ${NAME}_OK;
}

int ${name}_control_packed(const double* in, const double* gains, const double* thresholds, double* out) {
  const double* yd;
  if (!in || !gains || !out) return ${NAME}_BAD_ARGUMENT;
  yd = in + ${NAME}_NQ + ${NAME}_NZ;
  return ${name}_control(in, in + ${NAME}_NQ, yd, yd + ${NAME}_NY, yd + 2 * ${NAME}_NY, gains,
                         gains + ${NAME}_NY, thresholds, out, out + ${NAME}_NZ);
}

long ${name}_law_batch(long n, const double* Q, const double* Z, const double* YD,
                       const double* YD_DOT, const double* YD_DDOT, const double* Kp,
                       const double* Kd, const double* thresholds, double* U, double* margins,
                       int* status) {
  long failed = 0;
  if (n < 0 || (n > 0 && (!Q || !Z || !YD || !YD_DOT || !YD_DDOT || !U || !status)))
    return -${NAME}_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    const long y = i * ${NAME}_NY;
    status[i] = ${name}_control(Q + i * ${NAME}_NQ, Z + i * ${NAME}_NZ, YD + y, YD_DOT + y,
                                YD_DDOT + y, Kp, Kd, thresholds, U + i * ${NAME}_NZ,
                                margins ? margins + ${NAME}_NC * i : NULL);
    if (status[i] != ${NAME}_OK) {
      for (int k = 0; k < ${NAME}_NZ; ++k) U[i * ${NAME}_NZ + k] = NAN;
      ++failed;
    }
  }
  return failed;
}

int ${name}_conditions_batch(long n, const double* Q, const double* Z, double* M) {
  const casadi_real* arg[${name}_conditions_SZ_ARG];
  casadi_real* res[${name}_conditions_SZ_RES];
  casadi_int iw[${name}_conditions_SZ_IW + 1];
  casadi_real w[${name}_conditions_SZ_W + 1];
  if (n < 0 || (n > 0 && (!Q || !Z || !M))) return ${NAME}_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = Q + i * ${NAME}_NQ; arg[1] = Z + i * ${NAME}_NZ;
    if (!all_finite(arg[0], ${NAME}_NQ) || !all_finite(arg[1], ${NAME}_NZ)) return ${NAME}_NONFINITE_INPUT;
    res[0] = M + i * ${NAME}_NC;
    if (${name}_conditions(arg, res, iw, w, 0)) return ${NAME}_EVAL_FAILED;
  }
  return ${NAME}_OK;
}

int ${name}_dets_batch(long n, const double* Q, double* det_m, double* det_r) {
  const casadi_real* arg[${name}_dets_SZ_ARG];
  casadi_real* res[${name}_dets_SZ_RES];
  casadi_int iw[${name}_dets_SZ_IW + 1];
  casadi_real w[${name}_dets_SZ_W + 1];
  if (n < 0 || (n > 0 && (!Q || !det_m || !det_r))) return ${NAME}_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = Q + i * ${NAME}_NQ;
    if (!all_finite(arg[0], ${NAME}_NQ)) return ${NAME}_NONFINITE_INPUT;
    res[0] = det_m + i; res[1] = det_r + i;
    if (${name}_dets(arg, res, iw, w, 0)) return ${NAME}_EVAL_FAILED;
  }
  return ${NAME}_OK;
}

/* Smallest singular value of the NY × NY column-major A (overwritten): one-sided Jacobi
 * (Hestenes) rotations orthogonalise the columns; their norms are the singular values. */
static double sigma_min_jacobi(double* A) {
  const int n = ${NAME}_NY;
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

int ${name}_margins_batch(long n, const double* Q, double* det_m, double* det_r,
                          double* sigma_min, double* Phi) {
  const casadi_real* arg[${name}_margins_SZ_ARG];
  casadi_real* res[${name}_margins_SZ_RES];
  casadi_int iw[${name}_margins_SZ_IW + 1];
  casadi_real w[${name}_margins_SZ_W + 1];
  double local[${NAME}_NY * ${NAME}_NY];
  if (n < 0 || (n > 0 && (!Q || !det_m || !det_r))) return ${NAME}_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    double* phi = Phi ? Phi + i * ${NAME}_NY * ${NAME}_NY : local;
    arg[0] = Q + i * ${NAME}_NQ;
    if (!all_finite(arg[0], ${NAME}_NQ)) return ${NAME}_NONFINITE_INPUT;
    res[0] = det_m + i; res[1] = det_r + i; res[2] = phi;
    if (${name}_margins(arg, res, iw, w, 0)) return ${NAME}_EVAL_FAILED;
    if (sigma_min) {
      if (phi != local) memcpy(local, phi, sizeof local);
      sigma_min[i] = sigma_min_jacobi(local);
    }
  }
  return ${NAME}_OK;
}

int ${name}_outputs(const double* q, double* y) {
  return ${name}_outputs_batch(1, q, y);
}

int ${name}_outputs_batch(long n, const double* Q, double* Y) {
  const casadi_real* arg[${name}_y_SZ_ARG];
  casadi_real* res[${name}_y_SZ_RES];
  casadi_int iw[${name}_y_SZ_IW + 1];
  casadi_real w[${name}_y_SZ_W + 1];
  if (n < 0 || (n > 0 && (!Q || !Y))) return ${NAME}_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = Q + i * ${NAME}_NQ;
    res[0] = Y + i * ${NAME}_NY;
    if (!all_finite(arg[0], ${NAME}_NQ)) return ${NAME}_NONFINITE_INPUT;
    if (${name}_y(arg, res, iw, w, 0)) return ${NAME}_EVAL_FAILED;
  }
  return ${NAME}_OK;
}

int ${name}_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT) {
  const casadi_real* arg[${name}_desired_SZ_ARG];
  casadi_real* res[${name}_desired_SZ_RES];
  casadi_int iw[${name}_desired_SZ_IW + 1];
  casadi_real w[${name}_desired_SZ_W + 1];
  if (n < 0 || (n > 0 && (!t || !YD || !YD_DOT || !YD_DDOT))) return ${NAME}_BAD_ARGUMENT;
  for (long i = 0; i < n; ++i) {
    arg[0] = t + i;
    res[0] = YD + i * ${NAME}_NY; res[1] = YD_DOT + i * ${NAME}_NY; res[2] = YD_DDOT + i * ${NAME}_NY;
    if (!isfinite(t[i])) return ${NAME}_NONFINITE_INPUT;
    if (${name}_desired(arg, res, iw, w, 0)) return ${NAME}_EVAL_FAILED;
  }
  return ${NAME}_OK;
}

int ${name}_simulate(const double* x0, double t0, const double* thresholds, double* XT, double* M,
                     long* n_valid) {
  const casadi_real* arg[${name}_traj_SZ_ARG];
  casadi_real* res[${name}_traj_SZ_RES];
  casadi_int* iw;
  casadi_real* w;
  double *T, *X;
  int status = ${NAME}_OK, failed;
  if (!x0 || !XT || !M || !n_valid || !thresholds_ok(thresholds)) return ${NAME}_BAD_ARGUMENT;
  *n_valid = 0;
  if (!all_finite(x0, ${NAME}_NX) || !isfinite(t0)) return ${NAME}_NONFINITE_INPUT;
  status = ${name}_conditions_batch(1, x0, x0 + ${NAME}_NQ, M);
  if (status != ${NAME}_OK) return status;
  status = regular(M, thresholds); /* a singular start: no step is taken */
  if (status != ${NAME}_OK) return status;
  /* One trajectory is not the control hot path: its work memory may come from the heap. */
  iw = malloc((${name}_traj_SZ_IW + 1) * sizeof(casadi_int));
  w = malloc((${name}_traj_SZ_W + 1) * sizeof(casadi_real));
  T = malloc(${NAME}_TRAJ_STEPS * sizeof(double));
  X = malloc(${NAME}_TRAJ_STEPS * ${NAME}_NX * sizeof(double));
  failed = !iw || !w || !T || !X;
  if (!failed) {
    for (long k = 0; k < ${NAME}_TRAJ_STEPS; ++k) T[k] = t0 + k * ${NAME}_TRAJ_DT; /* exact grid */
    arg[0] = x0; arg[1] = T; res[0] = X; res[1] = M;
    failed = ${name}_traj(arg, res, iw, w, 0);
    for (long k = 0; k < ${NAME}_TRAJ_STEPS && !failed; ++k) {
      memcpy(XT + k * (${NAME}_NX + 1), X + k * ${NAME}_NX, ${NAME}_NX * sizeof(double));
      XT[k * (${NAME}_NX + 1) + ${NAME}_NX] = t0 + (k + 1) * ${NAME}_TRAJ_DT;
    }
  }
  free(iw);
  free(w);
  free(T);
  free(X);
  if (failed) return ${NAME}_EVAL_FAILED;
  for (long k = 0; k < ${NAME}_TRAJ_STEPS; ++k) {
    if (!all_finite(XT + k * (${NAME}_NX + 1), ${NAME}_NX + 1)) { status = ${NAME}_NONFINITE_OUTPUT; break; }
    status = regular(M + k * ${NAME}_NC, thresholds);
    if (status != ${NAME}_OK) break;
    *n_valid = k + 1;
  }
  return status;
}
""")


def _fill(template: Template, name: str, sizes: dict) -> str:
    status = "\n".join(f"#define {name.upper()}_{key} {value}" for key, value in STATUS.items())
    return template.substitute(name=name, NAME=name.upper(), status=status, **sizes)


def api_header(name: str, sizes: dict) -> str:
    """Text of ``<name>_api.h``; ``sizes`` has nq, nz, ny, nx, nc, conditions, steps, dt."""
    return _fill(_HEADER, name, sizes)


def api_source(name: str, sizes: dict) -> str:
    """Text of ``<name>_api.c``."""
    return _fill(_SOURCE, name, sizes)


_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int)
_lp = ctypes.POINTER(ctypes.c_long)
_llp = ctypes.POINTER(ctypes.c_longlong)

_SIGNATURES = {
    "control": (ctypes.c_int, [_dp] * 10),
    # addresses as plain integers: the fast path of CompiledController.torque
    "control_packed": (ctypes.c_int, [ctypes.c_void_p] * 4),
    "law_batch": (ctypes.c_long, [ctypes.c_long] + [_dp] * 10 + [_ip]),
    "conditions_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp]),
    "dets_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp]),
    "margins_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp, _dp, _dp]),
    "outputs": (ctypes.c_int, [_dp, _dp]),
    "outputs_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp]),
    "desired_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp, _dp]),
    "simulate": (ctypes.c_int, [_dp, ctypes.c_double, _dp, _dp, _dp, _lp]),
    "law_work": (ctypes.c_int, [_llp] * 4),
    "traj_work": (ctypes.c_int, [_llp] * 4),
    "casadi_int_size": (ctypes.c_int, []),
    "casadi_real_size": (ctypes.c_int, []),
    "casadi_version": (None, [_ip] * 3),
}


def bind(library: ctypes.CDLL, name: str) -> dict:
    """Declare ``argtypes``/``restype`` of every ``<name>_*`` entry point once; return them by key."""
    functions = {}
    for key, (restype, argtypes) in _SIGNATURES.items():
        function = getattr(library, f"{name}_{key}")
        function.restype, function.argtypes = restype, argtypes
        functions[key] = function
    return functions
