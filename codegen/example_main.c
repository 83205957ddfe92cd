/* example_main.c — a generated law as a sampled-data control loop in plain C, no Python: by
 * default the paper's scenario (rtr_unicycle); any other build with -DMM_MODEL=<model>
 * -DMM_UPPER=<MODEL> -DMM_HEADER='"<model>_api.h"' (c_build/Makefile MODEL=<model> SRC=<dir>),
 * e.g. the car-like example's extended law, a law with a state of its own (NXI > 0).
 *
 * Once per control period the controller samples the state, evaluates the law through the C API
 * (<model>_control_state, every law's entry point, at the trajectory terms of <model>_desired_terms)
 * and holds u, which acts from then on or a number of periods later; the law's own state xi steps
 * once per period, xi += period * xi_dot (as a digital controller does, and mm_casadi.simulate
 * with control_period). Between samples the plant is integrated on its own (<model>_plant_step:
 * classical RK4 in steps of min(period, 1 ms)). At the end it prints the final tracking errors,
 * one per line:
 *     final_error <i> <e_i>
 * Options:
 *     --period S    control period [s] (default 0.001); when longer than 1 ms, a multiple of it
 *     --delay N     the input computed at a sample acts N periods later (default 0)
 *     --t-final S   duration [s] (default 10), a multiple of the period
 *     --x0 V,V,...  the initial state x = (q, z, xi), NX values (default: the paper's, for its build)
 *     --bench N     instead, time N evaluations of the law and print ns per evaluation
 *     --help        print this usage and exit
 * A refusal prints the status by name (<model>_status_string) and, for SINGULAR, the condition
 * (<model>_singular_condition, <model>_condition_name).
 * Build: make -C c_build (see c_build/Makefile); plain C99 (POSIX clock_gettime for --bench). */
#define _POSIX_C_SOURCE 199309L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef MM_MODEL /* the committed build: the paper's robot */
#define MM_MODEL rtr_unicycle
#define MM_UPPER RTR_UNICYCLE
#define MM_HEADER "rtr_unicycle_api.h"
#define MM_PAPER_X0 1
#endif
#include MM_HEADER

#define MM_CAT_(a, b) a##b
#define MM_CAT(a, b) MM_CAT_(a, b)
#define F(name) MM_CAT(MM_MODEL, name)   /* F(_control_state): <model>_control_state */
#define K(name) MM_CAT(MM_UPPER, name)   /* K(_NQ): <MODEL>_NQ */

#define NQ K(_NQ)
#define NZ K(_NZ)
#define NY K(_NY)
#define NX K(_NX)
#define NP K(_NP)
#define NT K(_NT)
#define NXI K(_NXI)
#define NCOND K(_NCOND)
#define MAX_DELAY K(_MAX_DELAY)

#define USAGE "usage: example [--period S] [--delay N] [--t-final S] [--x0 V,...] | --bench N | --help\n"

static int usage(const char* problem) {
  fprintf(stderr, "example: %s\n" USAGE, problem);
  return 2;
}

/* Why the law refused at t: the status by name, and for SINGULAR the condition and its margin. */
static int refused(double t, const char* what, int status, const double* margins, const double* p) {
  fprintf(stderr, "stopped at t = %.4f s: %s refused: %s\n", t, what, F(_status_string)(status));
  if (status == K(_SINGULAR) && margins) {
    const int i = F(_singular_condition)(margins, p);
    if (i >= 0)
      fprintf(stderr, "condition %d (%s): margin %.6g below its threshold %.6g\n", i,
              F(_condition_name)(i), margins[i], p[K(_P_THRESHOLDS) + i]);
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

/* Exactly NX comma-separated finite numbers; 0 otherwise. */
static int parse_state(const char* text, double* x) {
  char buffer[64];
  int n = 0;
  while (*text) {
    const char* comma = strchr(text, ',');
    const size_t length = comma ? (size_t)(comma - text) : strlen(text);
    if (n == NX || length == 0 || length >= sizeof buffer) return 0;
    memcpy(buffer, text, length);
    buffer[length] = '\0';
    if (!parse_double(buffer, x + n++)) return 0;
    text += length + (comma != NULL);
    if (comma && !*text) return 0;
  }
  return n == NX;
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int bench(long n, double* x, const double* p) {
  double terms[NT * NY], u[NZ], xi_dot[NXI > 0 ? NXI : 1], checksum = 0, start;
  if (F(_desired_terms)(0.3, terms)) return 3;
  start = now();
  for (long i = 0; i < n; ++i) {
    x[NQ] = 1e-9 * (double)(i & 1023); /* vary the input so nothing is hoisted */
    if (F(_control_state)(x, x + NQ, x + NQ + NZ, terms, p, u, xi_dot, NULL)) return 3;
    checksum += u[0];
  }
  printf("ns_per_law %.3f\nchecksum %.17g\n", 1e9 * (now() - start) / (double)n, checksum);
  return 0;
}

int main(int argc, char** argv) {
  double x[NX] = {0};
  double p[NP], y[NY], terms[NT * NY], u[NZ], u_new[NZ], xi_dot[NXI > 0 ? NXI : 1], margins[NCOND];
  double pending[MAX_DELAY * NZ], period = 1e-3, t_final = 10.0, h;
  long delay = 0, n_bench = 0, substeps, periods;
  int have_x0 = 0;
#ifdef MM_PAPER_X0
  /* The paper's q(0): platform (0, 0, 0), arm (pi/2, l3, -pi/2) with l3 = 0.2 m; z(0) = 0. */
  const double pi = 3.14159265358979323846, paper[8] = {0, 0, 0, 0, 0, pi / 2, 0.2, -pi / 2};
  memcpy(x, paper, sizeof paper);
  have_x0 = 1;
#endif
  for (int i = 1; i < argc; ++i) {
    const char* option = argv[i];
    const char* value = i + 1 < argc ? argv[i + 1] : NULL;
    int ok;
    if (strcmp(option, "--help") == 0 || strcmp(option, "-h") == 0) {
      printf("example: a generated law as a sampled control loop in plain C\n" USAGE
             "  --period S    control period [s] (default 0.001); above 1 ms a multiple of it\n"
             "  --delay N     the input acts N periods after its sample (0 .. %d, default 0)\n"
             "  --t-final S   duration [s] (default 10), a multiple of the period\n"
             "  --x0 V,...    initial state (q, z, xi): %d values (default: the paper's, for its build)\n"
             "  --bench N     time N evaluations of the law instead (ns per evaluation)\n",
             MAX_DELAY, NX);
      return 0;
    }
    if (strcmp(option, "--period") == 0) ok = value && parse_double(value, &period) && period > 0;
    else if (strcmp(option, "--t-final") == 0) ok = value && parse_double(value, &t_final) && t_final > 0;
    else if (strcmp(option, "--delay") == 0)
      ok = value && parse_long(value, &delay) && delay >= 0 && delay <= MAX_DELAY;
    else if (strcmp(option, "--bench") == 0) ok = value && parse_long(value, &n_bench) && n_bench > 0;
    else if (strcmp(option, "--x0") == 0) ok = have_x0 = value && parse_state(value, x);
    else return usage("unknown argument");
    if (!ok) return usage("an option needs a value in range: --period, --t-final > 0; "
                          "0 <= --delay <= MAX_DELAY; --bench >= 1; --x0 with NX finite values");
    ++i;
  }
  if (!have_x0) return usage("this build needs --x0 (the initial state q, z, xi)");
  F(_default_parameters)(p); /* the gains and thresholds the code was generated with */
  if (n_bench > 0) return bench(n_bench, x, p);
  h = period < 1e-3 ? period : 1e-3;
  substeps = lround(period / h);
  periods = lround(t_final / period);
  if (fabs(substeps * h - period) > 1e-9 * period)
    return usage("--period longer than 1 ms must be a multiple of 1 ms");
  if (periods < 1 || fabs(periods * period - t_final) > 1e-9 * t_final)
    return usage("--t-final must be a multiple of --period");
  for (long k = 0; k < periods; ++k) {
    const double t = k * period;
    int status = F(_desired_terms)(t, terms);
    if (status == K(_OK)) status = F(_control_state)(x, x + NQ, x + NQ + NZ, terms, p, u_new, xi_dot, margins);
    if (status != K(_OK) && status != K(_LIMITED)) return refused(t, "the law", status, margins, p);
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
      if ((status = F(_plant_step)(x, u, p, h, x)) != K(_OK))
        return refused(t + i * h, "the plant step", status, NULL, p);
    }
    for (int j = 0; j < NXI; ++j) x[NQ + NZ + j] += period * xi_dot[j]; /* the law's state, once per period */
  }
  F(_outputs)(x, y);
  F(_desired_terms)(periods * period, terms);
  for (int i = 0; i < NY; ++i) printf("final_error %d %.12e\n", i + 1, y[i] - terms[i]);
  return 0;
}
