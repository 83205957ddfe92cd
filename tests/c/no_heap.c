/* Counts heap allocations made by the C API (linked with -Wl,--wrap=malloc ...).
 * Prints "allocations <n>" after 1000 calls of <model>_control, one law_batch of 100 rows and
 * one sampled 1 s <model>_simulate, then "control_allocations <n>" for one malloc/free made
 * here (which shows that the wrapping counts). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "rtr_unicycle_api.h"

static long allocations = 0;
void* __real_malloc(size_t n);
void* __real_calloc(size_t n, size_t m);
void* __real_realloc(void* p, size_t n);
void* __wrap_malloc(size_t n) { ++allocations; return __real_malloc(n); }
void* __wrap_calloc(size_t n, size_t m) { ++allocations; return __real_calloc(n, m); }
void* __wrap_realloc(void* p, size_t n) { ++allocations; return __real_realloc(p, n); }

int main(void) {
  const double pi = 3.14159265358979323846;
  double q[RTR_UNICYCLE_NQ] = {0, 0, 0, 0, 0, pi / 2, 0.2, -pi / 2}, z[RTR_UNICYCLE_NZ] = {0};
  double yd[RTR_UNICYCLE_NY] = {0.6, 0, 0.5, -0.25, 0}, d1[RTR_UNICYCLE_NY] = {2, 0, 0, 0.3, 0};
  double d2[RTR_UNICYCLE_NY] = {0, 0, 0, 1, 0}, p[RTR_UNICYCLE_NP];
  static double Q[100 * RTR_UNICYCLE_NQ], Z[100 * RTR_UNICYCLE_NZ], Y[3][100 * RTR_UNICYCLE_NY];
  static double U[100 * RTR_UNICYCLE_NZ], margins[100 * RTR_UNICYCLE_NCOND];
  static double XT[101 * (RTR_UNICYCLE_NX + 1)], US[101 * RTR_UNICYCLE_NZ], MS[101 * RTR_UNICYCLE_NCOND];
  static int status[100];
  double u[RTR_UNICYCLE_NZ], x0[RTR_UNICYCLE_NX] = {0}, t_stop;
  long before, rows;
  rtr_unicycle_default_parameters(p);
  for (int i = 0; i < 100; ++i)
    for (int k = 0; k < RTR_UNICYCLE_NQ; ++k) Q[i * RTR_UNICYCLE_NQ + k] = q[k];
  for (int k = 0; k < RTR_UNICYCLE_NQ; ++k) x0[k] = q[k];
  before = allocations;
  for (int i = 0; i < 1000; ++i) {
    q[6] = 1e-4 * i;
    if (rtr_unicycle_control(q, z, yd, d1, d2, p, u, NULL)) return 2;
  }
  if (rtr_unicycle_law_batch(100, Q, Z, Y[0], Y[1], Y[2], p, 0, U, margins, status) < 0) return 2;
  if (rtr_unicycle_simulate(x0, 0.0, 1e-3, 1000, 1, 1, 0.5, 10, p, 101, XT, US, MS, &rows, &t_stop, NULL))
    return 2;
  printf("allocations %ld\n", allocations - before);
  before = allocations;
  {
    void* (*volatile allocate)(size_t) = malloc; /* a call the compiler cannot elide */
    free(allocate(16));
  }
  printf("control_allocations %ld\n", allocations - before);
  return 0;
}
