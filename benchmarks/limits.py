"""Cost of the torque QP (policy on_torque_limit="qp") in the generated C, against the plain law.

    .venv/bin/python benchmarks/limits.py --out benchmarks/limits.json

For the paper's robot with limits (60, 60, 20, 20, 3) and the gallery's 7-joint arm on the
unicycle (``seven_axis_scenario``) with the whole mobile manipulator's limits (12 N m per wheel,
``mobile_manipulator.urdf``; the arm's URDF efforts 87, 12 N m): the same states through
``<model>_control`` of the plain library and of the QP library (arm priority), inactive (the
decoupled torque within the limits: the QP library compares and returns) and active (beyond them:
the QP's matrix ``M = W K`` and ``mm_rt_box_qp``). Each library's C sources are built with a C
loop over the states (``HARNESS``); per call:

- ``instructions``: ``valgrind --tool=callgrind`` of the loop at two lengths, differenced
  (deterministic, machine-independent);
- ``ns``: CPU time of the loop (best of rounds);
- ``ns_per_row_batch``: ``torque_batch`` through Python (one C call, N rows; active rows take the
  scalar path, the others four at a time) — paper robot only.

Also the SX operations of the plain law, of the QP's matrix, and of the whole SX graph with the
QP unrolled (Python's). Targets are printed, never asserted: active ≤ 3× the plain law (paper
robot), inactive about the plain law.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

import mm_casadi as mm
from mm_casadi import codegen
from mm_casadi.gallery import mobile_manipulator_scenario, seven_axis_scenario
from mm_casadi.model import random_states

PAPER_LIMITS = (60.0, 60.0, 20.0, 20.0, 3.0)
CFLAGS = [f for f in codegen.DEFAULT_FLAGS if f not in ("-fPIC", "-shared")]  # as compile_controller builds

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "@name@_api.h"
#define N_IN (@NAME@_NQ + @NAME@_NZ + 3 * @NAME@_NY)
/* argv: rows file, passes, rounds. Prints the best CPU ns per call and the statuses seen. */
int main(int argc, char** argv) {
  FILE* f = fopen(argv[1], "r");
  long n = 0, passes = atol(argv[2]), rounds = atol(argv[3]);
  static double in[4096 * N_IN];
  double p[@NAME@_NP], u[@NAME@_NZ], m[@NAME@_NCOND], best = 1e300, sink = 0;
  int limited = 0, failed = 0;
  while (n < 4096 && fscanf(f, "%lf", &in[n * N_IN]) == 1) {
    for (int k = 1; k < N_IN; ++k) if (fscanf(f, "%lf", &in[n * N_IN + k]) != 1) return 2;
    ++n;
  }
  fclose(f);
  @name@_default_parameters(p);
  for (long r = 0; r < rounds; ++r) {
    struct timespec t0, t1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
    for (long k = 0; k < passes; ++k)
      for (long i = 0; i < n; ++i) {
        const double* x = in + i * N_IN;
        const double* yd = x + @NAME@_NQ + @NAME@_NZ;
        int s = @name@_control(x, x + @NAME@_NQ, yd, yd + @NAME@_NY, yd + 2 * @NAME@_NY, p, u, m);
        limited += s == @NAME@_LIMITED;
        failed += s != @NAME@_OK && s != @NAME@_LIMITED;
        sink += u[0];
      }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
    double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)(passes * n);
    if (ns < best) best = ns;
  }
  printf("%.3f %d %d %g\n", best, limited, failed, sink);
  return 0;
}
"""


def robots() -> dict:
    """``{label: (scenario, limits)}``: the paper's robot and the 7-joint gallery robot."""
    seven = seven_axis_scenario()
    whole = mobile_manipulator_scenario().robot.actuator_limits  # 12 N m wheels, the arm's URDF efforts
    return {"paper": (mm.paper_scenario(actuator_limits=None), PAPER_LIMITS), "seven_axis": (seven, tuple(float(v) for v in whole))}


def states(controller, limits, n, seed, active):
    """``n`` regular states and desired samples whose decoupled torque is within (``active=False``)
    or beyond ``limits``: errors, velocities and accelerations on scales 10^-2.5 … 10^-0.5."""
    robot, out = controller.robot, controller.outputs
    ny, nz = out.ny, robot.nz
    rng = np.random.default_rng(seed)
    rows, count = [], 0
    for attempt in range(200):
        Q, Z = (np.array(v) for v in zip(*((q, z) for q, z, _ in random_states(
            robot.arm, robot.n_platform, nz, 4 * n, seed=seed + 1000 * attempt))))
        m = out.margins(Q)
        keep = np.all([np.abs(m[c]) > 2 * t for c, t in zip(out.condition_names, controller.thresholds)], axis=0)
        Q, Z = Q[keep], Z[keep]
        k = Q.shape[0]
        s = 10 ** rng.uniform(-2.5, -0.5, (k, 1))
        Y = np.asarray(out.functions["y"].map(k)(Q.T)).T
        Z = s * Z
        D = [Y + s * rng.normal(size=(k, ny)), s * rng.normal(size=(k, ny)), 10 * s * rng.normal(size=(k, ny))]
        U = np.asarray(controller.law.map(k)(Q.T, Z.T, *(d.T for d in D))).T
        sel = np.all(np.isfinite(U), axis=1) & (np.any(np.abs(U) > limits, axis=1) == active)
        rows.append((Q[sel], Z[sel], *(d[sel] for d in D)))
        count += int(sel.sum())
        if count >= n:
            break
    return [np.ascontiguousarray(np.vstack([r[i] for r in rows])[:n]) for i in range(5)]


def c_cost(controller, trajectory, X, work: Path, callgrind_passes=(1, 3), passes=20, rounds=5) -> dict:
    """Instructions (callgrind, differenced) and CPU ns per ``<model>_control`` call over the rows ``X``."""
    name = controller.robot.name
    g = codegen.generate(controller, trajectory, work)
    (work / "main.c").write_text(mm.c_api.render(HARNESS, {"name": name, "NAME": name.upper()}))
    (work / "rows.txt").write_text("\n".join(" ".join(repr(float(v)) for v in np.concatenate(row))
                                             for row in zip(*X)))
    exe = work / "bench"
    subprocess.run(["cc", *CFLAGS, f"-I{work}", "-o", str(exe), str(work / "main.c"),
                    *(str(work / f) for f in (f"{name}.c", f"{name}_api.c", "mm_runtime.c")), "-lm"],
                   check=True, cwd=work)
    ns, limited, failed, _ = subprocess.run([str(exe), str(work / "rows.txt"), str(passes), str(rounds)],
                                            check=True, capture_output=True, text=True).stdout.split()
    n = X[0].shape[0]
    out = {"ns": float(ns), "limited_fraction": int(limited) / (passes * rounds * n), "failed": int(failed)}
    if shutil.which("valgrind"):
        counts = []
        for k in callgrind_passes:
            f = work / f"cg.{k}"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={f}", str(exe),
                            str(work / "rows.txt"), str(k), "1"], check=True, capture_output=True)
            total = next(line for line in f.read_text().splitlines() if line.startswith(("summary:", "totals:")))
            counts.append(int(total.split()[1]))
        out["instructions"] = (counts[1] - counts[0]) / ((callgrind_passes[1] - callgrind_passes[0]) * n)
    else:
        out["instructions"] = None
    out["qp_matrix_sx_operations"] = g.functions["qp_matrix"].n_instructions() if "qp_matrix" in g.functions else None
    return out


def best(fn, number, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.thread_time()  # CPU time of this thread: robust on a shared machine
        for _ in range(number):
            fn()
        times.append((time.thread_time() - t0) / number)
    return min(times)


def measure(label, scenario, limits, rows, batch_rows, work: Path) -> dict:
    plain = scenario.controller
    policy = mm.RegularityPolicy(torque_limits=limits, on_torque_limit="qp", qp_priority="arm")
    qp = mm.DecouplingController(scenario.robot, plain.outputs, plain.Kp, plain.Kd, policy)
    res = {"limits": list(limits), "rows": rows,
           "sx_operations": {"plain": plain.law.n_instructions(), "qp_unrolled_python": qp.law.n_instructions()}}
    for case in ("inactive", "active"):
        X = states(plain, np.asarray(limits), rows, 1 if case == "active" else 2, case == "active")
        for kind, controller in (("plain", plain), ("qp", qp)):
            res[f"{kind}_{case}"] = c_cost(controller, scenario.trajectory, X, work / f"{kind}_{case}")
        for key in ("instructions", "ns"):
            if res[f"plain_{case}"][key]:
                res[f"ratio_{case}_{key}"] = res[f"qp_{case}"][key] / res[f"plain_{case}"][key]
        if batch_rows:
            Xb = states(plain, np.asarray(limits), batch_rows, 3 if case == "active" else 4, case == "active")
            for kind, controller in (("plain", plain), ("qp", qp)):
                cc = mm.compile_controller(controller, scenario.trajectory)
                res[f"{kind}_{case}"]["ns_per_row_batch"] = 1e9 * best(lambda: cc.torque_batch(*Xb), 1, 5) / batch_rows
    res["qp_matrix_sx_operations"] = res["qp_active"].pop("qp_matrix_sx_operations")
    for case in ("inactive", "active"):
        for kind in ("plain", "qp"):
            res[f"{kind}_{case}"].pop("qp_matrix_sx_operations", None)
    print(f"{label}: active QP/plain {res.get('ratio_active_instructions', float('nan')):.2f}x instructions, "
          f"{res['ratio_active_ns']:.2f}x ns (target <= 3x); inactive "
          f"{res.get('ratio_inactive_instructions', float('nan')):.3f}x instructions, {res['ratio_inactive_ns']:.3f}x ns")
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("benchmarks/limits.json"))
    ap.add_argument("--rows", type=int, default=200)
    ap.add_argument("--batch-rows", type=int, default=20000)
    args = ap.parse_args()
    result = {"target_active_ratio": 3.0, "casadi": ca.__version__}
    with tempfile.TemporaryDirectory() as tmp:
        for label, (scenario, limits) in robots().items():
            result[label] = measure(label, scenario, limits, args.rows,
                                    args.batch_rows if label == "paper" else 0, Path(tmp) / label)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
