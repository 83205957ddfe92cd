/* Counts heap allocations made by the control-law hot path (linked with -Wl,--wrap=malloc ...).
 * Prints "allocations <n>" after 1000 calls of <model>_control and one law_batch of 100 rows,
 * then "simulate_allocations <n>" for one <model>_simulate (which may allocate: a control that
 * shows the wrapping works). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "rtr_unicycle.h"
#include "rtr_unicycle_api.h"

static long allocations = 0;
void* __real_malloc(size_t n);
void* __real_calloc(size_t n, size_t m);
void* __real_realloc(void* p, size_t n);
void* __wrap_malloc(size_t n) { ++allocations; return __real_malloc(n); }
void* __wrap_calloc(size_t n, size_t m) { ++allocations; return __real_calloc(n, m); }
void* __wrap_realloc(void* p, size_t n) { ++allocations; return __real_realloc(p, n); }

int main(void) {
  double q[RTR_UNICYCLE_NQ] = {0, 0, 0, 0, 0, M_PI / 2, 0.2, -M_PI / 2}, z[RTR_UNICYCLE_NZ] = {0};
  double yd[RTR_UNICYCLE_NY] = {0.6, 0, 0.5, -0.25, 0}, d1[RTR_UNICYCLE_NY] = {2, 0, 0, 0.3, 0};
  double d2[RTR_UNICYCLE_NY] = {0, 0, 0, 1, 0}, K[RTR_UNICYCLE_NY] = {100, 100, 100, 100, 100};
  const double thresholds[RTR_UNICYCLE_NC] = {0.02, 0.01};
  static double Q[100 * RTR_UNICYCLE_NQ], Z[100 * RTR_UNICYCLE_NZ], Y[3][100 * RTR_UNICYCLE_NY];
  static double U[100 * RTR_UNICYCLE_NZ], margins[100 * RTR_UNICYCLE_NC];
  static int status[100];
  double u[RTR_UNICYCLE_NZ];
  long before;
  for (int i = 0; i < 100; ++i)
    for (int k = 0; k < RTR_UNICYCLE_NQ; ++k) Q[i * RTR_UNICYCLE_NQ + k] = q[k];
  before = allocations;
  for (int i = 0; i < 1000; ++i) {
    q[6] = 1e-4 * i;
    if (rtr_unicycle_control(q, z, yd, d1, d2, K, K, thresholds, u, NULL)) return 2;
  }
  if (rtr_unicycle_law_batch(100, Q, Z, Y[0], Y[1], Y[2], K, K, thresholds, U, margins, status) < 0) return 2;
  printf("allocations %ld\n", allocations - before);
  {
    static double XT[RTR_UNICYCLE_TRAJ_STEPS * (RTR_UNICYCLE_NX + 1)],
        M[RTR_UNICYCLE_TRAJ_STEPS * RTR_UNICYCLE_NC];
    double x0[RTR_UNICYCLE_NX] = {0, 0, 0, 0, 0, M_PI / 2, 0.2, -M_PI / 2, 0, 0, 0, 0, 0};
    long n_valid;
    before = allocations;
    rtr_unicycle_simulate(x0, 0.0, thresholds, XT, M, &n_valid);
    printf("simulate_allocations %ld\n", allocations - before);
  }
  return 0;
}
