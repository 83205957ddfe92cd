/* mm_runtime.c — the model-independent C of mm_casadi's generated controllers (see mm_runtime.h).
 * Copied verbatim from mm_casadi/templates/runtime/ by mm_casadi.codegen; do not edit. */
#include <math.h>
#include <string.h>

#include "mm_runtime.h"

int mm_rt_all_finite(const double* x, long n) {
  double acc = 0.0;
  for (long i = 0; i < n; ++i) acc += x[i] * 0.0; /* NaN iff some x[i] is NaN or +-Inf */
  return acc == 0.0;
}

/* One-sided Jacobi (Hestenes) rotations orthogonalise the columns; their norms are the singular values. */
double mm_rt_sigma_min(double* A, int n) {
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

/* The same arithmetic as mm_casadi.rk4_step. */
int mm_rt_rk4(mm_rt_rhs f, const void* context, double t, double h, double* x, int n, double* work) {
  double *k0 = work, *k1 = work + n, *k2 = work + 2 * n, *k3 = work + 3 * n, *tmp = work + 4 * n;
  int status, i;
  if ((status = f(context, t, x, k0))) return status;
  for (i = 0; i < n; ++i) tmp[i] = x[i] + h / 2 * k0[i];
  if ((status = f(context, t + h / 2, tmp, k1))) return status;
  for (i = 0; i < n; ++i) tmp[i] = x[i] + h / 2 * k1[i];
  if ((status = f(context, t + h / 2, tmp, k2))) return status;
  for (i = 0; i < n; ++i) tmp[i] = x[i] + h * k2[i];
  if ((status = f(context, t + h, tmp, k3))) return status;
  for (i = 0; i < n; ++i) x[i] = x[i] + h / 6 * (k0[i] + 2 * k1[i] + 2 * k2[i] + k3[i]);
  return 0;
}

/* Dormand–Prince 8(5,3), DOP853 (Hairer, Nørsett & Wanner, Solving ODEs I, II.5 and their
 * dop853.f): 12 stages and the first same as last, the 5th- and 3rd-order error estimators and
 * a 7th-order dense output from 3 more stages; coefficients as in scipy.integrate.DOP853. */
static const double DOP_C[16] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778};
static const double DOP_A[16][16] = {
  {0.0},
  {0.05260015195876773},
  {0.0197250569845379, 0.0591751709536137},
  {0.02958758547680685, 0.0, 0.08876275643042054},
  {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792},
  {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242},
  {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125},
  {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023},
  {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996},
  {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627},
  {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196},
  {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636},
  {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259},
  {0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298},
  {0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325},
  {-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987},
};
static const double DOP_B[12] = {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259};
static const double DOP_E3[13] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0};
static const double DOP_E5[13] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0};
static const double DOP_D[4][16] = {
  {-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894},
  {10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408},
  {19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279},
  {-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564},
};

/* The RMS norm of v / scale, the norm of the step control. */
static double rms(const double* v, const double* scale, int n) {
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += (v[i] / scale[i]) * (v[i] / scale[i]);
  return sqrt(sum / n);
}

int mm_rt_dop853_first_step(mm_rt_rhs f, const void* context, double t, const double* y, const double* f0,
                            double span, double rtol, double atol, int n, double* h, long* nfev, double* work) {
  double *scale = work, *y1 = work + n, *f1 = work + 2 * n, *df = work + 3 * n, d0, d1, d2, h0, h1;
  int status, i;
  for (i = 0; i < n; ++i) scale[i] = atol + fabs(y[i]) * rtol;
  d0 = rms(y, scale, n);
  d1 = rms(f0, scale, n);
  h0 = d0 < 1e-5 || d1 < 1e-5 ? 1e-6 : 0.01 * d0 / d1;
  if (h0 > span) h0 = span;
  for (i = 0; i < n; ++i) y1[i] = y[i] + h0 * f0[i];
  if ((status = f(context, t + h0, y1, f1))) return status;
  ++*nfev;
  for (i = 0; i < n; ++i) df[i] = f1[i] - f0[i];
  d2 = rms(df, scale, n) / h0;
  h1 = d1 <= 1e-15 && d2 <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 1.0 / 8);
  *h = fmin(fmin(100 * h0, h1), span);
  return 0;
}

/* Stage s: K[s] = f(t + c_s h, y + h sum_j a_sj K[j]). */
static int stage(mm_rt_rhs f, const void* context, double t, const double* y, double h, int n, double* K,
                 int s, double* tmp) {
  for (int i = 0; i < n; ++i) {
    double dy = 0;
    for (int j = 0; j < s; ++j) dy += DOP_A[s][j] * K[j * n + i];
    tmp[i] = y[i] + h * dy;
  }
  return f(context, t + DOP_C[s] * h, tmp, K + s * n);
}

int mm_rt_dop853_step(mm_rt_rhs f, const void* context, double t, const double* y, double h, double rtol,
                      double atol, int n, double* K, double* y_new, double* error_norm, double* work) {
  double e3 = 0, e5 = 0;
  int status, s, j, i;
  for (s = 1; s < 12; ++s)
    if ((status = stage(f, context, t, y, h, n, K, s, work))) return status;
  for (i = 0; i < n; ++i) {
    double dy = 0;
    for (j = 0; j < 12; ++j) dy += DOP_B[j] * K[j * n + i];
    y_new[i] = y[i] + h * dy;
  }
  if ((status = f(context, t + h, y_new, K + 12 * n))) return status;
  for (i = 0; i < n; ++i) {
    const double scale = atol + fmax(fabs(y[i]), fabs(y_new[i])) * rtol;
    double a = 0, b = 0;
    for (j = 0; j < 13; ++j) {
      a += DOP_E5[j] * K[j * n + i];
      b += DOP_E3[j] * K[j * n + i];
    }
    e5 += (a / scale) * (a / scale);
    e3 += (b / scale) * (b / scale);
  }
  *error_norm = e5 == 0 && e3 == 0 ? 0.0 : fabs(h) * e5 / sqrt((e5 + 0.01 * e3) * n);
  return 0;
}

int mm_rt_dop853_dense(mm_rt_rhs f, const void* context, double t, const double* y, const double* y_new,
                       double h, int n, double* K, double* F, double* work) {
  int status, s, j, i;
  for (s = 13; s < 16; ++s)
    if ((status = stage(f, context, t, y, h, n, K, s, work))) return status;
  for (i = 0; i < n; ++i) {
    const double delta = y_new[i] - y[i];
    F[i] = delta;
    F[n + i] = h * K[i] - delta;
    F[2 * n + i] = 2 * delta - h * (K[12 * n + i] + K[i]);
    for (s = 0; s < 4; ++s) {
      double d = 0;
      for (j = 0; j < 16; ++j) d += DOP_D[s][j] * K[j * n + i];
      F[(3 + s) * n + i] = h * d;
    }
  }
  return 0;
}

void mm_rt_dop853_eval(const double* F, const double* y, double s, int n, double* out) {
  for (int i = 0; i < n; ++i) { /* Horner in s and 1 - s, as scipy */
    double v = 0;
    for (int k = 6; k >= 0; --k) v = (v + F[k * n + i]) * ((6 - k) % 2 == 0 ? s : 1 - s);
    out[i] = y[i] + v;
  }
}

/* ----------------------------------------------------------------- the torque box QP */

/* d minimising |M_F d_F - b| over the nf free entries F = idx[0 .. nf) (increasing; d = 0
 * elsewhere): modified Gram-Schmidt on the free columns of the m x n column-major M with b
 * orthogonalised alongside, as mm_casadi.limited._free_least_squares (the same operations in the
 * same order). b is overwritten; work: A (m nf), R (nf nf), c (nf). */
static void free_least_squares(int m, int n, const double* M, const int* idx, int nf, double* b, double* d,
                               double* A, double* R, double* c) {
  for (int j = 0; j < nf; ++j) memcpy(A + j * m, M + idx[j] * m, (size_t)m * sizeof(double));
  for (int j = 0; j < nf; ++j) {
    double* a = A + j * m;
    double norm = 0.0, cj = 0.0;
    for (int i = 0; i < m; ++i) norm += a[i] * a[i];
    norm = sqrt(norm);
    R[j + j * nf] = norm;
    for (int i = 0; i < m; ++i) a[i] /= norm; /* q_j */
    for (int k = j + 1; k < nf; ++k) {
      double* ak = A + k * m;
      double r = 0.0;
      for (int i = 0; i < m; ++i) r += a[i] * ak[i];
      R[j + k * nf] = r;
      for (int i = 0; i < m; ++i) ak[i] -= r * a[i];
    }
    for (int i = 0; i < m; ++i) cj += a[i] * b[i];
    c[j] = cj;
    for (int i = 0; i < m; ++i) b[i] -= cj * a[i];
  }
  for (int i = 0; i < n; ++i) d[i] = 0.0;
  for (int j = nf - 1; j >= 0; --j) {
    double s = 0.0;
    for (int k = j + 1; k < nf; ++k) s += R[j + k * nf] * d[idx[k]];
    d[idx[j]] = (c[j] - s) / R[j + j * nf];
  }
}

int mm_rt_box_qp(int m, int n, const double* M, const double* u_des, const double* lower, const double* upper,
                 int max_iter, double* u, int* n_active, double* work) {
  /* work: state (-1 lower, 1 upper, 0 free) and the free indices as doubles' room, then vectors */
  double *d = work, *target = d + n, *p = target + n, *b = p + n, *r = b + m, *c = r + m, *A = c + n,
         *R = A + m * n;
  int state[64], idx[64];
  double scale = 0.0;
  int done = 0, count = 0;
  if (n > 64) return 0;
  for (int i = 0; i < n; ++i) {
    double norm = 0.0;
    u[i] = u_des[i] < lower[i] ? lower[i] : (u_des[i] > upper[i] ? upper[i] : u_des[i]);
    state[i] = u_des[i] < lower[i] ? -1 : (u_des[i] > upper[i] ? 1 : 0);
    for (int k = 0; k < m; ++k) norm += M[k + i * m] * M[k + i * m];
    if (norm > scale) scale = norm;
  }
  for (int it = 0; it < max_iter && !done; ++it) {
    double alpha = INFINITY, worst = -INFINITY, step = 0.0;
    int hit = -1, release = -1, nf = 0;
    for (int k = 0; k < m; ++k) b[k] = 0.0;
    for (int j = 0; j < n; ++j) {
      if (!state[j]) { idx[nf++] = j; continue; }
      for (int k = 0; k < m; ++k) b[k] += M[k + j * m] * (u[j] - u_des[j]); /* M_A (u_A - u_des_A) */
    }
    for (int k = 0; k < m; ++k) b[k] = -b[k];
    free_least_squares(m, n, M, idx, nf, b, d, A, R, c);
    for (int i = 0; i < n; ++i) {
      target[i] = state[i] ? u[i] : u_des[i] + d[i];
      p[i] = target[i] - u[i];
      if (state[i]) continue;
      const double ratio = p[i] > 0 ? (upper[i] - u[i]) / p[i] : (p[i] < 0 ? (lower[i] - u[i]) / p[i] : INFINITY);
      if (ratio < alpha) { alpha = ratio; hit = i; }
    }
    if (alpha < 1) { /* step to the first limit, which becomes active exactly at its bound */
      for (int i = 0; i < n; ++i) u[i] += alpha * p[i];
      if (p[hit] > 0) { u[hit] = upper[hit]; state[hit] = 1; } else { u[hit] = lower[hit]; state[hit] = -1; }
      continue;
    }
    /* at the free optimum: release the active limit whose multiplier has the wrong sign (the worst) */
    for (int k = 0; k < m; ++k) r[k] = 0.0;
    for (int j = 0; j < n; ++j) { /* r = M (target - u_des) */
      const double e = target[j] - u_des[j];
      if (fabs(e) > step) step = fabs(e);
      for (int k = 0; k < m; ++k) r[k] += M[k + j * m] * e;
    }
    for (int i = 0; i < n; ++i) {
      double g = 0.0;
      if (!state[i]) continue;
      for (int k = 0; k < m; ++k) g += M[k + i * m] * r[k];
      const double wrong = state[i] > 0 ? g : -g;
      if (wrong > worst) { worst = wrong; release = i; }
    }
    for (int i = 0; i < n; ++i) u[i] = target[i];
    if (worst <= 1e-12 * scale * (1 + step)) done = 1;
    else state[release] = 0;
  }
  for (int i = 0; i < n; ++i) {
    u[i] = u[i] < lower[i] ? lower[i] : (u[i] > upper[i] ? upper[i] : u[i]);
    count += state[i] != 0;
  }
  if (n_active) *n_active = count;
  return done;
}
