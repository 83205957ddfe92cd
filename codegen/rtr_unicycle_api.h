/* rtr_unicycle_api.h — C API of the decoupling controller "rtr_unicycle" (mm_casadi 0.2.0, CasADi 3.8.2).
 * Filled in from mm_casadi/templates/api.h.in by mm_casadi.codegen; do not edit (regenerate).
 * Build variant: fixed. Every call is reentrant: work memory lives on the caller's stack and
 * nothing is allocated on the heap. Arrays are double; batches are row-major (one state per row).
 *
 * Signals, in order, SI units:
 *   q (NQ = 8): x [m], y [m], theta [rad], phi_R [rad], phi_L [rad], theta1 [rad], theta2 [m],
 *       theta3 [rad]
 *   z (NZ = 5): eta1 [m/s], eta2 [m/s], dtheta1 [rad/s], dtheta2 [m/s], dtheta3 [rad/s]
 *       q_dot = G(q) z, where eta1 = 0.04 d(phi_R)/dt, eta2 = 0.04 d(phi_L)/dt
 *   u (NZ = 5): tau_R [N m], tau_L [N m], tau_1 [N m], f_2 [N], tau_3 [N m]
 *   y (NY = 5): X [m], Y [m], x_p [m], y_p [m], z_p [m]
 *   x (NX = 13): (q, z)
 *   trajectory terms (NT = 3, NY each): yd, yd_dot, yd_ddot
 *
 * Runtime parameters p (NP entries; rtr_unicycle_default_parameters writes the defaults below). The
 * law refuses p with BAD_PARAMETER unless every entry is finite and within its bound:
 *   p[0] Kp_X = 100 [1/s^2], > 0
 *   p[1] Kp_Y = 100 [1/s^2], > 0
 *   p[2] Kp_x_p = 100 [1/s^2], > 0
 *   p[3] Kp_y_p = 100 [1/s^2], > 0
 *   p[4] Kp_z_p = 100 [1/s^2], > 0
 *   p[5] Kd_X = 100 [1/s], > 0
 *   p[6] Kd_Y = 100 [1/s], > 0
 *   p[7] Kd_x_p = 100 [1/s], > 0
 *   p[8] Kd_y_p = 100 [1/s], > 0
 *   p[9] Kd_z_p = 100 [1/s], > 0
 *   p[10] threshold_platform = 0.02 [m], > 0
 *   p[11] threshold_arm = 0.01 [m], > 0
 *
 *   Torque limits: none in the C (the status is never LIMITED).
 *
 * The regularity policy: the law is refused with SINGULAR where a margin's magnitude is below its
 * threshold (the p entries threshold_*); rtr_unicycle_singular_condition says which. Margins, in order:
 *   0 platform [m]: distance x_p + d of the output point from the wheel axle (it must stay on one
 *       side of the axle)
 *   1 arm [m]: geometric-mean lever arm |det Φ_r|^(1/2) of the arm (zero at a singular arm
 *       configuration); for the RTR arm sin θ3 = 0 or l2 + l3 cos θ3 = 0
 */
#ifndef RTR_UNICYCLE_API_H
#define RTR_UNICYCLE_API_H
#ifdef __cplusplus
extern "C" {
#endif

#define RTR_UNICYCLE_API_VERSION 2    /* version of this interface (2: one SINGULAR status) */
#define RTR_UNICYCLE_NQ 8           /* generalised coordinates q */
#define RTR_UNICYCLE_NZ 5           /* auxiliary velocities z; as many inputs u */
#define RTR_UNICYCLE_NY 5           /* outputs y */
#define RTR_UNICYCLE_NXI 0          /* the law's own state xi (0: a static law) */
#define RTR_UNICYCLE_NT 3           /* trajectory terms the law takes, NY each (yd, yd_dot, ...) */
#define RTR_UNICYCLE_NX 13          /* state x = (q, z, xi) */
#define RTR_UNICYCLE_NP 12          /* runtime parameters p */
#define RTR_UNICYCLE_NCOND 2         /* regularity margins */
#define RTR_UNICYCLE_NP_MODEL 0      /* p[0 .. NP_MODEL): model parameters */
#define RTR_UNICYCLE_P_KP 0  /* p[P_KP ..]: Kp, NY entries [1/s^2] */
#define RTR_UNICYCLE_P_KD 5  /* p[P_KD ..]: Kd, NY entries [1/s] */
#define RTR_UNICYCLE_P_THRESHOLDS 10  /* p[P_THRESHOLDS ..]: NCOND thresholds */
#define RTR_UNICYCLE_MAX_DELAY 32     /* largest delay [samples] of rtr_unicycle_simulate */

#define RTR_UNICYCLE_OK 0  /* success */
#define RTR_UNICYCLE_SINGULAR 1  /* a regularity margin below its threshold, or changed in sign */
#define RTR_UNICYCLE_NONFINITE_INPUT 3  /* NaN or Inf in an input */
#define RTR_UNICYCLE_NONFINITE_OUTPUT 4  /* the law or the integration gave NaN or Inf */
#define RTR_UNICYCLE_BAD_ARGUMENT 5  /* NULL pointer, negative count, step, size or option out of range */
#define RTR_UNICYCLE_EVAL_FAILED 6  /* a generated function failed */
#define RTR_UNICYCLE_BAD_PARAMETER 7  /* an entry of p is not finite or out of its bounds */
#define RTR_UNICYCLE_INTEGRATION_FAILED 9  /* the adaptive step became too small or max_steps was reached */
#define RTR_UNICYCLE_LIMITED 10  /* success with torque limits active: u is the torque QP's solution, on a limit */
#define RTR_UNICYCLE_SINGULAR_PHI_M RTR_UNICYCLE_SINGULAR  /* interface version 1's name */
#define RTR_UNICYCLE_SINGULAR_PHI_R RTR_UNICYCLE_SINGULAR  /* interface version 1's name */
#define RTR_UNICYCLE_SINGULAR_OTHER RTR_UNICYCLE_SINGULAR  /* interface version 1's name */

/* RTR_UNICYCLE_API_VERSION of the compiled library (check it against the header's). */
int rtr_unicycle_api_version(void);

/* "NAME: meaning" of a status code (a static string; "unknown status" for another code). */
const char* rtr_unicycle_status_string(int status);

/* The name of regularity condition i ("platform", "arm", ...; NULL out of range). */
const char* rtr_unicycle_condition_name(int i);

/* After a SINGULAR status: the index of the first margin (NCOND) whose magnitude is below its
 * threshold in p (a margin that changed sign is reported as 0), or -1 when none is. */
int rtr_unicycle_singular_condition(const double* margins, const double* p);

/* The default parameter vector (NP entries) and the name of entry i (NULL out of range). */
void rtr_unicycle_default_parameters(double* p);
const char* rtr_unicycle_parameter_name(int i);

/* OK, or BAD_PARAMETER with *bad (when not NULL) the index of the first entry out of bounds. */
int rtr_unicycle_check_parameters(const double* p, int* bad);

/* Writes min(n, 10) of (NQ, NZ, NY, NX, NP, NCOND, NP_MODEL, MAX_DELAY, NXI, NT) to dims; returns 10. */
int rtr_unicycle_dimensions(long* dims, int n);

/* The law at x = (q, z, xi) for the trajectory terms (NT × NY: the desired outputs and their
 * derivatives, yd first) and p: u (NZ) and xi_dot (NXI, the rate of the law's own state; not
 * written when NXI = 0, and xi may be anything then) only when the status is OK or LIMITED;
 * margins (NCOND) when not NULL and p is valid. Every law has it. */
int rtr_unicycle_control_state(const double* q, const double* z, const double* xi, const double* terms,
                         const double* p, double* u, double* xi_dot, double* margins);

/* ---- the static law (NXI = 0, terms yd, yd_dot, yd_ddot) */

/* u = law (14)+(18)+(19) at (q, z) for the desired yd, yd_dot, yd_ddot (NY each) and p.
 * Writes u (NZ) only when the status is OK or LIMITED (the torque QP's limits active at u);
 * margins (NCOND) when not NULL and p is valid. */
int rtr_unicycle_control(const double* q, const double* z, const double* yd, const double* yd_dot,
                   const double* yd_ddot, const double* p, double* u, double* margins);

/* The same with the inputs packed: in = (q, z, yd, yd_dot, yd_ddot) (NQ + NZ + 3 NY),
 * out = (u, margins) (NZ + NCOND; u written only when OK). */
int rtr_unicycle_control_packed(const double* in, const double* p, double* out);

/* The same for n rows; row i uses the parameters P + i * p_stride (p_stride = 0: one vector
 * for all, NP: one row each). status[i] per row; U rows that are not OK or LIMITED are set to NaN.
 * Returns the number of rows whose status is neither OK nor LIMITED, or -BAD_ARGUMENT. */
long rtr_unicycle_law_batch(long n, const double* Q, const double* Z, const double* YD,
                      const double* YD_DOT, const double* YD_DDOT, const double* P,
                      long p_stride, double* U, double* margins, int* status);

/* The regularity margins (NCOND) of n states X (n × NX), the law's first check. */
int rtr_unicycle_conditions_batch(long n, const double* X, double* margins);

/* The same margins of n configurations Q (n × NQ) at rest (z = 0): those of a workspace sweep. */
int rtr_unicycle_conditions_at_rest_batch(long n, const double* Q, double* margins);

/* det_Phi_m, det_Phi_r (n each) of n configurations, from the cheapest graph (rtr_unicycle_dets).
 * NONFINITE_INPUT at the first row with a NaN or Inf. */
int rtr_unicycle_dets_batch(long n, const double* Q, double* det_m, double* det_r);

/* det_Phi_m, det_Phi_r, and when not NULL sigma_min(Phi) (one-sided Jacobi SVD, accurate near
 * singularities) and Phi itself (n × NY·NY, column-major per row), of n configurations. */
int rtr_unicycle_margins_batch(long n, const double* Q, double* det_m, double* det_r,
                         double* sigma_min, double* Phi);

/* The outputs y(q) (NY) of one configuration; of n configurations (Y is n × NY). */
int rtr_unicycle_outputs(const double* q, double* y);
int rtr_unicycle_outputs_batch(long n, const double* Q, double* Y);

/* One classical RK4 step of length h [s] of the model (the plant) with the input u held:
 * x_next = x(t + h) from x = (q, z, xi) (xi, the law's state, unchanged). NONFINITE_OUTPUT if the
 * result is not finite. */
int rtr_unicycle_plant_step(const double* x, const double* u, const double* p, double h, double* x_next);

/* ---- along the compiled trajectory "paper_desired" (declared when the code is generated with one) */

/* The compiled desired trajectory "paper_desired" at n times: YD, YD_DOT, YD_DDOT are n × NY. */
int rtr_unicycle_desired_batch(long n, const double* t, double* YD, double* YD_DOT, double* YD_DDOT);

/* The law's trajectory terms at t (NT × NY: yd, yd_dot, ..., as rtr_unicycle_control_state takes them;
 * the jerk too for a law with a state). NONFINITE_INPUT for a non-finite t. */
int rtr_unicycle_desired_terms(double t, double* terms);

/* Closed loop along the compiled trajectory from x0 at t0: n_steps RK4 steps of dt [s] on the
 * exact grid t0 + k dt. substeps = 0: the law is evaluated at every RK4 stage (continuous).
 * substeps > 0: sampled-data control, the law once per period of substeps steps from the state
 * at the sample, held (zero-order hold) and applied delay periods later (0 <= delay <= MAX_DELAY;
 * until then the law at x0 is held); predictor = 0, or the fraction (0, 1] of the hold interval
 * at whose predicted state (the model integrated with the inputs already computed) and desired
 * output the law is evaluated. Every decimation-th state is a row: XT (capacity × (NX + 1):
 * state, time), U (capacity × NZ: the input applied from that time on) and margins
 * (capacity × NCOND) when not NULL; capacity must hold n_steps / decimation + 1 rows.
 * Stops at the first non-finite state, the first state whose margins are below the thresholds
 * or changed sign since the previous step (that entry set to 0), or the first sample whose law
 * is refused: *n_rows rows are then written (all regular),
 * *t_stop is that time and stop_margins (NCOND, when not NULL) the failing margins; the status
 * says why (OK and *t_stop = t0 + n_steps dt when it ran through; LIMITED instead of OK when
 * the torque QP's limits were active at a row). Nothing is allocated. */
int rtr_unicycle_simulate(const double* x0, double t0, double dt, long n_steps, long substeps, int delay,
                    double predictor, long decimation, const double* p, long capacity, double* XT,
                    double* U, double* margins, long* n_rows, double* t_stop, double* stop_margins);

/* The continuous closed loop's right-hand side xdot (NX) at (t, x): the law at x, the compiled
 * trajectory at t, the model's forward dynamics. No checks beyond NULL pointers (BAD_ARGUMENT). */
int rtr_unicycle_rhs(double t, const double* x, const double* p, double* xdot);

/* The continuous closed loop integrated with an error-controlled method: DOP853 (Dormand–Prince
 * 8(5,3), step control as scipy.integrate.DOP853: per-state scale atol + rtol |x|, RMS norm),
 * its 7th-order dense output giving rows at t0 + j dt, j = 0 .. n_out (XT, U, margins as for
 * rtr_unicycle_simulate; capacity >= n_out + 1). Regularity is checked at every step's end (margins
 * below the thresholds or changed in sign) and at every row; stops as rtr_unicycle_simulate does, or
 * with INTEGRATION_FAILED when the step falls below 10 ulp of t or after max_steps steps.
 * The law switches where a torque limit becomes active: the error control shortens the steps
 * there (the right-hand side is continuous, its derivative is not).
 * stats (3, when not NULL): right-hand-side evaluations, accepted and rejected steps. */
int rtr_unicycle_simulate_adaptive(const double* x0, double t0, double dt, long n_out, double rtol, double atol,
                             long max_steps, const double* p, long capacity, double* XT, double* U,
                             double* margins, long* n_rows, double* t_stop, double* stop_margins,
                             long* stats);


#ifdef __cplusplus
}
#endif
#endif
