/* example_main.c — the paper's scenario closed-loop in plain C, no Python.
 *
 * RK4 at 1 kHz for 10 s of the RTR mobile manipulator under the decoupling law, through the
 * C API (rtr_unicycle_api.h) and two generated functions called directly (the plant's forward
 * dynamics and the desired trajectory). Prints the final tracking errors, one per line:
 *     final_error <i> <e_i>
 * With "--bench N" it instead times N evaluations of the law and prints ns per evaluation.
 * Build: make -C c_build (see c_build/Makefile). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rtr_unicycle.h"
#include "rtr_unicycle_api.h"

#define NQ RTR_UNICYCLE_NQ
#define NZ RTR_UNICYCLE_NZ
#define NY RTR_UNICYCLE_NY
#define NX RTR_UNICYCLE_NX

static const double KP[NY] = {100, 100, 100, 100, 100}, KD[NY] = {100, 100, 100, 100, 100};
/* the package's default policy: 2 cm from the wheel axle, 1 cm arm lever arm */
static const double THRESHOLDS[RTR_UNICYCLE_NC] = {0.02, 0.01};

/* yd, yd_dot, yd_ddot at time t from the generated rtr_unicycle_desired. */
static void desired(double t, double* yd, double* yd_dot, double* yd_ddot) {
  const casadi_real* arg[rtr_unicycle_desired_SZ_ARG] = {&t};
  casadi_real* res[rtr_unicycle_desired_SZ_RES] = {yd, yd_dot, yd_ddot};
  casadi_int iw[rtr_unicycle_desired_SZ_IW + 1];
  casadi_real w[rtr_unicycle_desired_SZ_W + 1];
  rtr_unicycle_desired(arg, res, iw, w, 0);
}

/* Closed-loop right-hand side: x = (q, z). Returns the API status of the law. */
static int closed_loop(double t, const double* x, double* xdot) {
  double yd[NY], yd_dot[NY], yd_ddot[NY], u[NZ];
  int status;
  desired(t, yd, yd_dot, yd_ddot);
  status = rtr_unicycle_control(x, x + NQ, yd, yd_dot, yd_ddot, KP, KD, THRESHOLDS, u, NULL);
  if (status != RTR_UNICYCLE_OK) return status;
  {
    const casadi_real* arg[rtr_unicycle_forward_SZ_ARG] = {x, x + NQ, u};
    casadi_real* res[rtr_unicycle_forward_SZ_RES] = {xdot, xdot + NQ};
    casadi_int iw[rtr_unicycle_forward_SZ_IW + 1];
    casadi_real w[rtr_unicycle_forward_SZ_W + 1];
    return rtr_unicycle_forward(arg, res, iw, w, 0) ? RTR_UNICYCLE_EVAL_FAILED : RTR_UNICYCLE_OK;
  }
}

static int rk4(double t, double h, double* x) {
  double k[4][NX], tmp[NX];
  int status;
  if ((status = closed_loop(t, x, k[0]))) return status;
  for (int i = 0; i < NX; ++i) tmp[i] = x[i] + h / 2 * k[0][i];
  if ((status = closed_loop(t + h / 2, tmp, k[1]))) return status;
  for (int i = 0; i < NX; ++i) tmp[i] = x[i] + h / 2 * k[1][i];
  if ((status = closed_loop(t + h / 2, tmp, k[2]))) return status;
  for (int i = 0; i < NX; ++i) tmp[i] = x[i] + h * k[2][i];
  if ((status = closed_loop(t + h, tmp, k[3]))) return status;
  for (int i = 0; i < NX; ++i) x[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
  return RTR_UNICYCLE_OK;
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int bench(long n) {
  double x[NX] = {0, 0, 0, 0, 0, M_PI / 2, 0.2, -M_PI / 2, 0, 0, 0, 0, 0};
  double yd[NY], yd_dot[NY], yd_ddot[NY], u[NZ], checksum = 0, start;
  desired(0.3, yd, yd_dot, yd_ddot);
  start = now();
  for (long i = 0; i < n; ++i) {
    x[8] = 1e-9 * (double)(i & 1023); /* vary the input so nothing is hoisted */
    if (rtr_unicycle_control(x, x + NQ, yd, yd_dot, yd_ddot, KP, KD, THRESHOLDS, u, NULL)) return 3;
    checksum += u[0];
  }
  printf("ns_per_law %.3f\nchecksum %.17g\n", 1e9 * (now() - start) / (double)n, checksum);
  return 0;
}

int main(int argc, char** argv) {
  /* The paper's q(0): platform (0, 0, 0), arm (pi/2, l3, -pi/2) with l3 = 0.2 m; z(0) = 0. */
  double x[NX] = {0, 0, 0, 0, 0, M_PI / 2, 0.2, -M_PI / 2, 0, 0, 0, 0, 0};
  double y[NY], yd[NY], yd_dot[NY], yd_ddot[NY];
  const double h = 1e-3, t_final = 10.0;
  const long steps = (long)(t_final / h + 0.5);
  if (argc == 3 && strcmp(argv[1], "--bench") == 0) return bench(atol(argv[2]));
  for (long k = 0; k < steps; ++k) {
    int status = rk4(k * h, h, x);
    if (status != RTR_UNICYCLE_OK) {
      fprintf(stderr, "stopped at t = %.3f s: status %d (1: platform margin below %g m, "
              "2: arm margin below %g m)\n", k * h, status, THRESHOLDS[0], THRESHOLDS[1]);
      return 3;
    }
  }
  rtr_unicycle_outputs(x, y);
  desired(t_final, yd, yd_dot, yd_ddot);
  for (int i = 0; i < NY; ++i) printf("final_error %d %.12e\n", i + 1, y[i] - yd[i]);
  return 0;
}
