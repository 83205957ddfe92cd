// The complete decoupling law written with Pinocchio's C++ API: the peer of the generated law (issue 20).
//
//   pinocchio_law <description.txt> <inputs.txt> <n> [rounds]   -> prints "ns_per_law u_0 ... u_{nz-1}"
//
// The robot (written by benchmarks/pinocchio_law.py from the package's description): a unicycle
// platform as the unconstrained tree x (PX), y (PY), θ (RZ, chassis), wheel spins (RY), and a serial
// arm on the chassis; the same arm alone on a fixed base for the quantities relative to the platform.
// Outputs as the scale table's: y1 = tool (X, Y) in the world; y2 = tool point in the platform frame,
// yaw and pitch of the tool's x axis relative to the platform, then joint coordinates. Per call:
// forward kinematics with the arm's velocity and q̈_r = 0 (frame Jacobian, frame classical
// acceleration), the platform's composition by hand, Φ and Φ̇ z, Eigen's partial-pivot LU, the
// inverse dynamics by RNEA at q̈ = G_f v + Ġ_f z, u = B*⁻¹ G_fᵀ τ, and the margins (det Φ_m, det Φ_r).
// Data are preallocated; nothing is allocated in the timed loop (fixed-size Eigen matrices).
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <Eigen/LU>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

using namespace pinocchio;
constexpr int MAXN = 16;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MAXN, MAXN>;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MAXN, 1>;

static std::ifstream in;
static double num() { double v; in >> v; return v; }
static Eigen::Matrix3d mat3() { Eigen::Matrix3d R; for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) R(i, j) = num(); return R; }
static Eigen::Vector3d vec3() { Eigen::Vector3d v; for (int i = 0; i < 3; ++i) v(i) = num(); return v; }
static Inertia inertia() {  // mass, com (3), inertia about the com (ixx ixy ixz iyy iyz izz)
  double m = num(); Eigen::Vector3d c = vec3(); double a = num(), b = num(), cc = num(), d = num(), e = num(), f = num();
  Eigen::Matrix3d I; I << a, b, cc, b, d, e, cc, e, f;
  return Inertia(m, c, I);
}

struct Robot {
  Model full, arm;
  int p = 0, nz = 0, ny = 0;
  double b = 0, r = 0, d = 0;
  FrameIndex tool_full = 0, tool_arm = 0;
  std::vector<int> joint_outputs;
};

static void add_arm(Model &model, JointIndex parent, const SE3 &mount, const Inertia &base, int p,
                    const std::vector<int> &types, const std::vector<Eigen::Vector3d> &axes,
                    const std::vector<SE3> &placements, const std::vector<Inertia> &bodies, const SE3 &tool,
                    FrameIndex &tool_id) {
  model.appendBodyToJoint(parent, base, mount);
  JointIndex j = parent;
  for (int k = 0; k < p; ++k) {
    SE3 place = k == 0 ? mount * placements[k] : placements[k];
    if (types[k] == 0) j = model.addJoint(j, JointModelRevoluteUnaligned(axes[k]), place, "j" + std::to_string(k));
    else j = model.addJoint(j, JointModelPrismaticUnaligned(axes[k]), place, "j" + std::to_string(k));
    model.appendBodyToJoint(j, bodies[k], SE3::Identity());
  }
  tool_id = model.addFrame(Frame("tool", j, tool, OP_FRAME));
}

static Robot load(const char *path) {
  in.open(path);
  Robot R;
  R.p = (int)num(); R.b = num(); R.r = num(); R.d = num(); double g = num();
  Inertia chassis = inertia();
  Inertia wheel[2] = {inertia(), inertia()};
  Eigen::Vector3d wheel_at[2] = {vec3(), vec3()};
  Inertia base = inertia();
  Eigen::Matrix3d mR = mat3(); Eigen::Vector3d mp = vec3();
  std::vector<int> types; std::vector<Eigen::Vector3d> axes; std::vector<SE3> placements; std::vector<Inertia> bodies;
  for (int k = 0; k < R.p; ++k) {
    types.push_back((int)num()); axes.push_back(vec3());
    Eigen::Matrix3d Rk = mat3(); Eigen::Vector3d pk = vec3();
    placements.emplace_back(Rk, pk); bodies.push_back(inertia());
  }
  Eigen::Matrix3d tR = mat3(); Eigen::Vector3d tp = vec3();
  int nj = (int)num();
  for (int k = 0; k < nj; ++k) R.joint_outputs.push_back((int)num());
  SE3 eye = SE3::Identity();
  JointIndex j = R.full.addJoint(0, JointModelPX(), eye, "x");
  j = R.full.addJoint(j, JointModelPY(), eye, "y");
  JointIndex th = R.full.addJoint(j, JointModelRZ(), eye, "theta");
  R.full.appendBodyToJoint(th, chassis, eye);
  for (int s = 0; s < 2; ++s) {
    JointIndex w = R.full.addJoint(th, JointModelRY(), SE3(Eigen::Matrix3d::Identity(), wheel_at[s]), s ? "phi_L" : "phi_R");
    R.full.appendBodyToJoint(w, wheel[s], eye);
  }
  add_arm(R.full, th, SE3(mR, mp), base, R.p, types, axes, placements, bodies, SE3(tR, tp), R.tool_full);
  R.full.gravity = Motion(Eigen::Vector3d(0, 0, -g), Eigen::Vector3d::Zero());
  // the arm alone, its universe the platform frame
  JointIndex root = 0;
  add_arm(R.arm, root, SE3(mR, mp), base, R.p, types, axes, placements, bodies, SE3(tR, tp), R.tool_arm);
  R.nz = 2 + R.p; R.ny = R.nz;
  return R;
}

struct Law {
  const Robot &R;
  Data full, arm;
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, MAXN> J;
  VecN qf, vf, af, qr, vr, zr;
  MatN Phi;
  VecN y, drift, rhs, v;
  Eigen::PartialPivLU<MatN> lu;
  explicit Law(const Robot &robot)
      : R(robot), full(robot.full), arm(robot.arm), J(6, robot.p), qf(robot.full.nq), vf(robot.full.nv),
        af(robot.full.nv), qr(robot.p), vr(robot.p), zr(robot.p), Phi(robot.ny, robot.nz), y(robot.ny),
        drift(robot.ny), rhs(robot.ny), v(robot.nz), lu(robot.ny) { zr.setZero(); }

  // u (nz), margins (2: det Φ_m, det Φ_r)
  void operator()(const double *q, const double *z, const double *yd, const double *yd1, const double *yd2,
                  const double *Kp, const double *Kd, double *u, double *margins) {
    const int p = R.p, ny = R.ny;
    const double th = q[2], c = std::cos(th), s = std::sin(th), k = R.d / R.b;
    const double e1 = z[0], e2 = z[1];
    // q̇ = G_f z and Ġ_f z (the platform rows; the arm's are z and 0)
    double G[3][2] = {{c - k * s, c + k * s}, {s + k * c, s - k * c}, {1 / R.b, -1 / R.b}};
    const double thd = G[2][0] * e1 + G[2][1] * e2;
    const double xdd = ((-s - k * c) * e1 + (-s + k * c) * e2) * thd, ydd = ((c - k * s) * e1 + (c + k * s) * e2) * thd;
    for (int i = 0; i < p; ++i) { qr[i] = q[5 + i]; vr[i] = z[2 + i]; }
    // the arm relative to the platform: pose, frame Jacobian, classical acceleration at q̈_r = 0
    forwardKinematics(R.arm, arm, qr, vr, zr);
    computeJointJacobians(R.arm, arm);  // on the placements forwardKinematics just computed
    updateFramePlacement(R.arm, arm, R.tool_arm);
    J.setZero();
    getFrameJacobian(R.arm, arm, R.tool_arm, LOCAL_WORLD_ALIGNED, J);
    const Motion acc = getFrameClassicalAcceleration(R.arm, arm, R.tool_arm, LOCAL_WORLD_ALIGNED);
    const SE3 &M = arm.oMf[R.tool_arm];
    const Eigen::Vector3d pt = M.translation(), u0 = M.rotation().col(0);
    const Eigen::Vector3d pd = J.topRows<3>() * vr, w = J.bottomRows<3>() * vr;
    const Eigen::Vector3d ud = w.cross(u0), udd = acc.angular().cross(u0) + w.cross(ud);
    Phi.setZero();
    // y1 = (x, y) + R(θ) (p_x, p_y)
    y[0] = q[0] + c * pt[0] - s * pt[1];
    y[1] = q[1] + s * pt[0] + c * pt[1];
    for (int a = 0; a < 2; ++a) {
      Phi(0, a) = G[0][a] + G[2][a] * (-s * pt[0] - c * pt[1]);
      Phi(1, a) = G[1][a] + G[2][a] * (c * pt[0] - s * pt[1]);
    }
    for (int j = 0; j < p; ++j) {
      Phi(0, 2 + j) = c * J(0, j) - s * J(1, j);
      Phi(1, 2 + j) = s * J(0, j) + c * J(1, j);
    }
    const Eigen::Vector3d &ap = acc.linear();
    drift[0] = xdd + thd * thd * (-c * pt[0] + s * pt[1]) + 2 * thd * (-s * pd[0] - c * pd[1]) + c * ap[0] - s * ap[1];
    drift[1] = ydd + thd * thd * (-s * pt[0] - c * pt[1]) + 2 * thd * (c * pd[0] - s * pd[1]) + s * ap[0] + c * ap[1];
    // y2: the point, yaw, pitch, joints
    for (int i = 0; i < 3; ++i) {
      y[2 + i] = pt[i]; drift[2 + i] = ap[i];
      for (int j = 0; j < p; ++j) Phi(2 + i, 2 + j) = J(i, j);
    }
    int row = 5;
    if (ny - 2 - 3 - (int)R.joint_outputs.size() >= 1) {  // yaw
      const double h2 = u0[0] * u0[0] + u0[1] * u0[1];
      const double num1 = u0[0] * ud[1] - u0[1] * ud[0];
      y[row] = std::atan2(u0[1], u0[0]);
      for (int j = 0; j < p; ++j) {
        const Eigen::Vector3d Ju = J.block<3, 1>(3, j).cross(u0);
        Phi(row, 2 + j) = (u0[0] * Ju[1] - u0[1] * Ju[0]) / h2;
      }
      drift[row] = (u0[0] * udd[1] - u0[1] * udd[0]) / h2 - 2 * num1 * (u0[0] * ud[0] + u0[1] * ud[1]) / (h2 * h2);
      ++row;
    }
    if (ny - 2 - 3 - (int)R.joint_outputs.size() >= 2) {  // pitch
      const double h = std::sqrt(u0[0] * u0[0] + u0[1] * u0[1]);
      const double hd = (u0[0] * ud[0] + u0[1] * ud[1]) / h;
      const double hdd = (ud[0] * ud[0] + ud[1] * ud[1] + u0[0] * udd[0] + u0[1] * udd[1]) / h - hd * hd / h;
      y[row] = std::atan2(u0[2], h);
      for (int j = 0; j < p; ++j) {
        const Eigen::Vector3d Ju = J.block<3, 1>(3, j).cross(u0);
        Phi(row, 2 + j) = h * Ju[2] - u0[2] * (u0[0] * Ju[0] + u0[1] * Ju[1]) / h;
      }
      drift[row] = h * udd[2] - u0[2] * hdd;
      ++row;
    }
    for (int jo : R.joint_outputs) { y[row] = q[5 + jo]; Phi(row, 2 + jo) = 1; drift[row] = 0; ++row; }
    // (19), (18): ζ − Φ̇ z, solved with Eigen's partial-pivot LU
    for (int i = 0; i < ny; ++i) {
      double ydot = 0;
      for (int j = 0; j < R.nz; ++j) ydot += Phi(i, j) * z[j];
      rhs[i] = yd2[i] - Kd[i] * (ydot - yd1[i]) - Kp[i] * (y[i] - yd[i]) - drift[i];
    }
    lu.compute(Phi);
    v = lu.solve(rhs);
    margins[0] = Phi(0, 0) * Phi(1, 1) - Phi(0, 1) * Phi(1, 0);
    margins[1] = lu.determinant() / margins[0];
    // (14): RNEA of the whole tree at q̇ = G_f z, q̈ = G_f v + Ġ_f z
    for (int i = 0; i < 5 + p; ++i) qf[i] = q[i];
    for (int i = 0; i < 3; ++i) { vf[i] = G[i][0] * e1 + G[i][1] * e2; af[i] = G[i][0] * v[0] + G[i][1] * v[1]; }
    af[0] += xdd; af[1] += ydd;
    vf[3] = 2 * e1 / R.r; vf[4] = 2 * e2 / R.r; af[3] = 2 * v[0] / R.r; af[4] = 2 * v[1] / R.r;
    for (int i = 0; i < p; ++i) { vf[5 + i] = z[2 + i]; af[5 + i] = v[2 + i]; }
    const auto &tau = rnea(R.full, full, qf, vf, af);
    // u = B*⁻¹ G_fᵀ τ, B* = diag(2/r, 2/r, I)
    for (int a = 0; a < 2; ++a)
      u[a] = 0.5 * R.r * (G[0][a] * tau[0] + G[1][a] * tau[1] + G[2][a] * tau[2] + (2 / R.r) * tau[3 + a]);
    for (int i = 0; i < p; ++i) u[2 + i] = tau[5 + i];
  }
};

int main(int argc, char **argv) {
  if (argc < 4) { std::fprintf(stderr, "usage: %s description inputs n [rounds]\n", argv[0]); return 2; }
  Robot robot = load(argv[1]);
  std::ifstream data(argv[2]);
  const int nq = 5 + robot.p, nz = robot.nz, ny = robot.ny;
  std::vector<double> q(nq), z(nz), yd(ny), yd1(ny), yd2(ny), Kp(ny), Kd(ny), u(nz), margins(2);
  for (auto *vec : {&q, &z, &yd, &yd1, &yd2, &Kp, &Kd}) for (double &x : *vec) data >> x;
  Law law(robot);
  const long n = std::atol(argv[3]);
  const int rounds = argc > 4 ? std::atoi(argv[4]) : 1;
  double best = 1e300, acc = 0;
  for (int r = 0; r < rounds; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < n; ++k) {
      q[0] += 1e-12;
      law(q.data(), z.data(), yd.data(), yd1.data(), yd2.data(), Kp.data(), Kd.data(), u.data(), margins.data());
      acc += u[0];
    }
    double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / n;
    if (ns < best) best = ns;
  }
  q[0] -= 1e-12 * n * rounds;
  law(q.data(), z.data(), yd.data(), yd1.data(), yd2.data(), Kp.data(), Kd.data(), u.data(), margins.data());
  std::printf("%.6g", best);
  for (double x : u) std::printf(" %.17g", x);
  std::printf(" %.17g %.17g %.3g\n", margins[0], margins[1], acc * 0);
  return 0;
}
