/* example_main.c — the paper's scenario as a sampled-data control loop in plain C, no Python.
 *
 * Once per control period the controller samples the state, evaluates the decoupling law
 * through the C API (rtr_unicycle_control) and holds u, which acts from then on or a number
 * of periods later; between samples the plant is integrated on its own
 * (rtr_unicycle_plant_step: classical RK4 in steps of min(period, 1 ms)). At the end it prints
 * the final tracking errors, one per line:
 *     final_error <i> <e_i>
 * Options:
 *     --period S    control period [s] (default 0.001); when longer than 1 ms, a multiple of it
 *     --delay N     the input computed at a sample acts N periods later (default 0)
 *     --t-final S   duration [s] (default 10), a multiple of the period
 *     --bench N     instead, time N evaluations of the law and print ns per evaluation
 *     --help        print this usage and exit
 * A refusal prints the status by name (rtr_unicycle_status_string) and, for SINGULAR, the
 * condition (rtr_unicycle_singular_condition, rtr_unicycle_condition_name).
 * Build: make -C c_build (see c_build/Makefile); plain C99 (POSIX clock_gettime for --bench). */
#define _POSIX_C_SOURCE 199309L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rtr_unicycle_api.h"

#define NQ RTR_UNICYCLE_NQ
#define NZ RTR_UNICYCLE_NZ
#define NY RTR_UNICYCLE_NY
#define NX RTR_UNICYCLE_NX
#define NP RTR_UNICYCLE_NP

static const double PI = 3.14159265358979323846;

#define USAGE "usage: example [--period S] [--delay N] [--t-final S] | --bench N | --help\n"

static int usage(const char* problem) {
  fprintf(stderr, "example: %s\n" USAGE, problem);
  return 2;
}

/* Why the law refused at t: the status by name, and for SINGULAR the condition and its margin. */
static int refused(double t, const char* what, int status, const double* margins, const double* p) {
  fprintf(stderr, "stopped at t = %.4f s: %s refused: %s\n", t, what, rtr_unicycle_status_string(status));
  if (status == RTR_UNICYCLE_SINGULAR && margins) {
    const int i = rtr_unicycle_singular_condition(margins, p);
    if (i >= 0)
      fprintf(stderr, "condition %d (%s): margin %.6g below its threshold %.6g\n", i,
              rtr_unicycle_condition_name(i), margins[i], p[RTR_UNICYCLE_P_THRESHOLDS + i]);
  }
  return 3;
}

/* Whole-string, finite conversions; 0 on any junk. */
static int parse_double(const char* text, double* value) {
  char* end;
  errno = 0;
  *value = strtod(text, &end);
  return errno == 0 && end != text && *end == '\0' && isfinite(*value);
}

static int parse_long(const char* text, long* value) {
  char* end;
  errno = 0;
  *value = strtol(text, &end, 10);
  return errno == 0 && end != text && *end == '\0';
}

static int desired(double t, double* yd, double* yd_dot, double* yd_ddot) {
  return rtr_unicycle_desired_batch(1, &t, yd, yd_dot, yd_ddot);
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int bench(long n, const double* p) {
  double x[NX] = {0, 0, 0, 0, 0, PI / 2, 0.2, -PI / 2, 0, 0, 0, 0, 0};
  double yd[NY], yd_dot[NY], yd_ddot[NY], u[NZ], checksum = 0, start;
  desired(0.3, yd, yd_dot, yd_ddot);
  start = now();
  for (long i = 0; i < n; ++i) {
    x[8] = 1e-9 * (double)(i & 1023); /* vary the input so nothing is hoisted */
    if (rtr_unicycle_control(x, x + NQ, yd, yd_dot, yd_ddot, p, u, NULL)) return 3;
    checksum += u[0];
  }
  printf("ns_per_law %.3f\nchecksum %.17g\n", 1e9 * (now() - start) / (double)n, checksum);
  return 0;
}

int main(int argc, char** argv) {
  /* The paper's q(0): platform (0, 0, 0), arm (pi/2, l3, -pi/2) with l3 = 0.2 m; z(0) = 0. */
  double x[NX] = {0, 0, 0, 0, 0, PI / 2, 0.2, -PI / 2, 0, 0, 0, 0, 0};
  double p[NP], y[NY], yd[NY], yd_dot[NY], yd_ddot[NY], u[NZ], u_new[NZ], margins[RTR_UNICYCLE_NCOND];
  double pending[RTR_UNICYCLE_MAX_DELAY * NZ], period = 1e-3, t_final = 10.0, h;
  long delay = 0, n_bench = 0, substeps, periods;
  for (int i = 1; i < argc; ++i) {
    const char* option = argv[i];
    const char* value = i + 1 < argc ? argv[i + 1] : NULL;
    int ok;
    if (strcmp(option, "--help") == 0 || strcmp(option, "-h") == 0) {
      printf("example: the paper's scenario as a sampled control loop in plain C\n" USAGE
             "  --period S    control period [s] (default 0.001); above 1 ms a multiple of it\n"
             "  --delay N     the input acts N periods after its sample (0 .. %d, default 0)\n"
             "  --t-final S   duration [s] (default 10), a multiple of the period\n"
             "  --bench N     time N evaluations of the law instead (ns per evaluation)\n",
             RTR_UNICYCLE_MAX_DELAY);
      return 0;
    }
    if (strcmp(option, "--period") == 0) ok = value && parse_double(value, &period) && period > 0;
    else if (strcmp(option, "--t-final") == 0) ok = value && parse_double(value, &t_final) && t_final > 0;
    else if (strcmp(option, "--delay") == 0)
      ok = value && parse_long(value, &delay) && delay >= 0 && delay <= RTR_UNICYCLE_MAX_DELAY;
    else if (strcmp(option, "--bench") == 0) ok = value && parse_long(value, &n_bench) && n_bench > 0;
    else return usage("unknown argument");
    if (!ok) return usage("an option needs a value in range: --period, --t-final > 0; "
                          "0 <= --delay <= RTR_UNICYCLE_MAX_DELAY; --bench >= 1");
    ++i;
  }
  rtr_unicycle_default_parameters(p); /* the gains and thresholds the code was generated with */
  if (n_bench > 0) return bench(n_bench, p);
  h = period < 1e-3 ? period : 1e-3;
  substeps = lround(period / h);
  periods = lround(t_final / period);
  if (fabs(substeps * h - period) > 1e-9 * period)
    return usage("--period longer than 1 ms must be a multiple of 1 ms");
  if (periods < 1 || fabs(periods * period - t_final) > 1e-9 * t_final)
    return usage("--t-final must be a multiple of --period");
  for (long k = 0; k < periods; ++k) {
    const double t = k * period;
    int status = desired(t, yd, yd_dot, yd_ddot);
    if (status == RTR_UNICYCLE_OK) status = rtr_unicycle_control(x, x + NQ, yd, yd_dot, yd_ddot, p, u_new, margins);
    if (status != RTR_UNICYCLE_OK) return refused(t, "the law", status, margins, p);
    if (k == 0) /* until the first computed input acts, the first one is held */
      for (long j = 0; j < delay; ++j) memcpy(pending + j * NZ, u_new, sizeof u_new);
    if (delay > 0) { /* u is the input computed delay periods ago */
      memcpy(u, pending, sizeof u);
      memmove(pending, pending + NZ, (size_t)(delay - 1) * sizeof u);
      memcpy(pending + (delay - 1) * NZ, u_new, sizeof u);
    } else {
      memcpy(u, u_new, sizeof u);
    }
    for (long i = 0; i < substeps; ++i) {
      if ((status = rtr_unicycle_plant_step(x, u, p, h, x)) != RTR_UNICYCLE_OK)
        return refused(t + i * h, "the plant step", status, NULL, p);
    }
  }
  rtr_unicycle_outputs(x, y);
  desired(periods * period, yd, yd_dot, yd_ddot);
  for (int i = 0; i < NY; ++i) printf("final_error %d %.12e\n", i + 1, y[i] - yd[i]);
  return 0;
}
