/* mm_runtime.h — the model-independent C of mm_casadi's generated controllers: finiteness checks,
 * a one-sided Jacobi SVD, classical RK4, DOP853 (Dormand–Prince 8(5,3) with dense output) and
 * the torque box QP's active set.
 * Copied verbatim beside every generated model and compiled into its library (its symbols are
 * hidden there, so two model libraries in one process do not interpose each other's); a C
 * consumer builds it with the model's sources (CMakeLists.txt and c_build/Makefile do).
 * Nothing here allocates: callers pass the work arrays, sized in the comments. Plain C99. */
#ifndef MM_RUNTIME_H
#define MM_RUNTIME_H
#ifdef __cplusplus
extern "C" {
#endif

#define MM_RUNTIME_VERSION 1

#if defined(__GNUC__) && !defined(_WIN32)
#define MM_RT_API __attribute__((visibility("hidden")))
#else
#define MM_RT_API
#endif

/* A right-hand side xdot = f(t, x) with its context; non-zero is a failure, passed through. */
typedef int (*mm_rt_rhs)(const void* context, double t, const double* x, double* xdot);

/* 1 when every x[i] (n entries) is finite, without a branch per entry. */
MM_RT_API int mm_rt_all_finite(const double* x, long n);

/* Smallest singular value of the n × n column-major A (overwritten). */
MM_RT_API double mm_rt_sigma_min(double* A, int n);

/* One classical RK4 step of f from (t, x) (n entries), in place. work: 5 n doubles. */
MM_RT_API int mm_rt_rk4(mm_rt_rhs f, const void* context, double t, double h, double* x, int n, double* work);

/* DOP853 (as scipy.integrate.DOP853). K is 16 × n (K[0] = f(t, y) on entry). */
/* The first step (Hairer, Nørsett & Wanner II.4): one evaluation; work: 4 n doubles. */
MM_RT_API int mm_rt_dop853_first_step(mm_rt_rhs f, const void* context, double t, const double* y,
                                      const double* f0, double span, double rtol, double atol, int n,
                                      double* h, long* nfev, double* work);
/* One step of h: y_new, K[1..12] (K[12] = f(t + h, y_new)) and the error norm. work: n doubles. */
MM_RT_API int mm_rt_dop853_step(mm_rt_rhs f, const void* context, double t, const double* y, double h,
                                double rtol, double atol, int n, double* K, double* y_new,
                                double* error_norm, double* work);
/* The dense output of the step: K[13..15] (3 evaluations) and F (7 × n). work: n doubles. */
MM_RT_API int mm_rt_dop853_dense(mm_rt_rhs f, const void* context, double t, const double* y,
                                 const double* y_new, double h, int n, double* K, double* F, double* work);
/* The interpolant at the fraction s of the step: out = y + sum_k F_k (Horner in s and 1 - s). */
MM_RT_API void mm_rt_dop853_eval(const double* F, const double* y, double s, int n, double* out);

/* The torque QP of mm_casadi.limited.box_qp: argmin 1/2 |M (u - u_des)|^2 subject to
 * lower <= u <= upper (M m x n column-major, full column rank), by the same primal active set
 * from clip(u_des) with least-squares steps on the free columns (modified Gram-Schmidt) and real
 * branches. Returns 1 when the KKT conditions hold at u, 0 at the cap max_iter (u still within
 * the limits); *n_active (when not NULL) the number of limits active at u. n <= 64.
 * work: m n + n n + 4 n + 2 m doubles. */
MM_RT_API int mm_rt_box_qp(int m, int n, const double* M, const double* u_des, const double* lower,
                           const double* upper, int max_iter, double* u, int* n_active, double* work);

#ifdef __cplusplus
}
#endif
#endif
