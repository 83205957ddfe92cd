/* rtr_unicycle_api.h — C API of the decoupling controller "rtr_unicycle" (mm_casadi).
 * Hand-written template filled in by mm_casadi.codegen; sizes are those of the generated code.
 * Arrays are double, states row-major (one state per row); every call is reentrant: work
 * memory lives on the caller's stack, nothing is allocated on the heap in the control path. */
#ifndef RTR_UNICYCLE_API_H
#define RTR_UNICYCLE_API_H
#ifdef __cplusplus
extern "C" {
#endif

#define RTR_UNICYCLE_NQ 8          /* generalised coordinates q */
#define RTR_UNICYCLE_NZ 5          /* auxiliary velocities z = inputs u */
#define RTR_UNICYCLE_NY 5          /* outputs y */
#define RTR_UNICYCLE_NX 13          /* closed-loop state x = (q, z) */
#define RTR_UNICYCLE_NC 2          /* regularity conditions (platform [m], arm [m]) */
#define RTR_UNICYCLE_TRAJ_STEPS 10000 /* RK4 steps of rtr_unicycle_simulate */
#define RTR_UNICYCLE_TRAJ_DT 0.001     /* its step [s] */

#define RTR_UNICYCLE_OK 0
#define RTR_UNICYCLE_SINGULAR_PHI_M 1
#define RTR_UNICYCLE_SINGULAR_PHI_R 2
#define RTR_UNICYCLE_NONFINITE_INPUT 3
#define RTR_UNICYCLE_NONFINITE_OUTPUT 4
#define RTR_UNICYCLE_BAD_ARGUMENT 5
#define RTR_UNICYCLE_EVAL_FAILED 6
#define RTR_UNICYCLE_SINGULAR_OTHER 7

/* u = law (14)+(18)+(19) at (q, z) for desired (yd, yd_dot, yd_ddot) and gains Kp, Kd (NY each).
 * The law is refused (status SINGULAR_*) when a regularity margin is below its threshold
 * (thresholds: NC values > 0, in the conditions' units, see the manifest's policy).
 * Writes u (NZ) only when the status is OK; margins (NC) when not NULL. */
int rtr_unicycle_control(const double* q, const double* z, const double* yd, const double* yd_dot,
                    const double* yd_ddot, const double* Kp, const double* Kd,
                    const double* thresholds, double* u, double* margins);

/* The same with the inputs packed: in = (q, z, yd, yd_dot, yd_ddot) (NQ + NZ + 3 NY),
 * gains = (Kp, Kd) (2 NY), out = (u, margins) (NZ + NC; u written only when OK). */
int rtr_unicycle_control_packed(const double* in, const double* gains, const double* thresholds, double* out);

/* The same for n rows; status[i] per row, U rows that are not OK are set to NaN.
 * Returns the number of rows whose status is not OK, or -BAD_ARGUMENT. */
long rtr_unicycle_law_batch(long n, const double* Q, const double* Z, const double* YD,
                       const double* YD_DOT, const double* YD_DDOT, const double* Kp,
                       const double* Kd, const double* thresholds, double* U, double* margins,
                       int* status);

/* The regularity margins (n × NC) of n states (q, z): Q is n × NQ, Z n × NZ. */
int rtr_unicycle_conditions_batch(long n, const double* Q, const double* Z, double* M);

/* det_Phi_m, det_Phi_r (n each) of n configurations, from the cheapest graph (rtr_unicycle_dets).
 * NONFINITE_INPUT at the first row with a NaN or Inf. */
int rtr_unicycle_dets_batch(long n, const double* Q, double* det_m, double* det_r);

/* det_Phi_m, det_Phi_r, and when not NULL sigma_min(Phi) (one-sided Jacobi SVD, accurate near
 * singularities) and Phi itself (n × NY·NY, column-major per row), of n configurations. */
int rtr_unicycle_margins_batch(long n, const double* Q, double* det_m, double* det_r,
                          double* sigma_min, double* Phi);

/* The outputs y(q) (NY) of one configuration. */
int rtr_unicycle_outputs(const double* q, double* y);

/* The outputs of n configurations: Y is n × NY. */
int rtr_unicycle_outputs_batch(long n, const double* Q, double* Y);

/* The compiled desired trajectory at n times: YD, YD_DOT, YD_DDOT are n × NY. */
int rtr_unicycle_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT);

/* Closed loop of the generated trajectory from x0 = (q, z) at t0: TRAJ_STEPS RK4 steps of
 * TRAJ_DT. XT is TRAJ_STEPS × (NX + 1) (state then time, per row), M TRAJ_STEPS × NC margins.
 * *n_valid is the number of leading rows that are regular and finite; the status says why it
 * stopped (OK when all are). A singular x0 returns its status at once with *n_valid = 0 and
 * its margins in M's first row. Build without -ffast-math (checked at compile time). */
int rtr_unicycle_simulate(const double* x0, double t0, const double* thresholds, double* XT, double* M,
                     long* n_valid);

#ifdef __cplusplus
}
#endif
#endif
