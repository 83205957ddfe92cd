"""Cost of the torque QP (policy on_torque_limit="qp") in the compiled law, against the plain law.

    .venv/bin/python benchmarks/limits.py --out benchmarks/limits.json

The paper's robot with limits (60, 60, 20, 20, 3): the same states through the plain library and
the QP library, inactive (states whose decoupled torque is within the limits) and active (beyond
them). Per row of ``torque_batch`` (N rows in one C call) and per ``cc.torque`` call, best and
median of repeats in CPU time of the calling thread (``time.thread_time``: other processes on a
shared machine do not count), and the SX operations of each law (a machine-independent count). The QP is one
SX graph: the generated C computes its iterations whether or not a limit is active (no branch).
Targets are printed, never asserted.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import mm_casadi as mm

LIMITS = (60.0, 60.0, 20.0, 20.0, 3.0)


def states(controller, n, seed, active):
    """``n`` regular states and desired samples, with the plain law within (``active=False``) or
    beyond the limits."""
    rng = np.random.default_rng(seed)
    out, plain, rows = controller.outputs, controller, []
    while sum(len(r[0]) for r in rows) < n:
        Q = rng.uniform(-np.pi, np.pi, (4 * n, 8))
        Q[:, 6] = rng.uniform(-0.3, 0.3, 4 * n)
        m = out.margins(Q)
        keep = np.all([np.abs(m[c]) > 2 * t for c, t in zip(out.condition_names, plain.thresholds)], axis=0)
        Q = Q[keep]
        k = Q.shape[0]
        s = 10 ** rng.uniform(-2.5, -0.5, (k, 1))
        Y = np.asarray(out.functions["y"].map(k)(Q.T)).T
        Z = s * rng.normal(size=(k, 5))
        D = [Y + s * rng.normal(size=(k, 5)), s * rng.normal(size=(k, 5)), 10 * s * rng.normal(size=(k, 5))]
        U = np.asarray(plain.law.map(k)(Q.T, Z.T, *(d.T for d in D))).T
        sel = np.any(np.abs(U) > LIMITS, axis=1) == active
        rows.append((Q[sel], Z[sel], *(d[sel] for d in D)))
    return [np.ascontiguousarray(np.vstack([r[i] for r in rows])[:n]) for i in range(5)]


def best(fn, number, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.thread_time()  # CPU time of this thread: robust on a shared machine
        for _ in range(number):
            fn()
        times.append((time.thread_time() - t0) / number)
    return min(times), float(np.median(times))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("benchmarks/limits.json"))
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    s = mm.paper_scenario(actuator_limits=None)  # "plain": the law without limits (the fast path)
    plain = s.controller
    qp = mm.DecouplingController(s.robot, s.controller.outputs, 100.0, 100.0,
                                 mm.RegularityPolicy(torque_limits=LIMITS, on_torque_limit="qp", qp_priority="arm"))
    libs = {"plain": mm.compile_controller(plain, s.trajectory), "qp": mm.compile_controller(qp, s.trajectory)}
    result = {"sx_operations": {"plain": plain.law.n_instructions(), "qp": qp.law.n_instructions()},
              "rows": args.rows}
    for case in ("inactive", "active"):
        X = states(plain, args.rows, 1 if case == "active" else 2, case == "active")
        for name, cc in libs.items():
            b, med = best(lambda: cc.torque_batch(*X), 1, args.repeat)
            one = [x[0] for x in X]
            b1, med1 = best(lambda: cc.torque(*one), 2000, args.repeat)
            result[f"{name}_{case}"] = {"ns_per_row": 1e9 * b / args.rows, "ns_per_row_median": 1e9 * med / args.rows,
                                        "ns_per_torque_call": 1e9 * b1, "ns_per_torque_call_median": 1e9 * med1}
    for case in ("inactive", "active"):
        ratio = result[f"qp_{case}"]["ns_per_row"] / result[f"plain_{case}"]["ns_per_row"]
        result[f"ratio_{case}"] = ratio
    result["target_active_ratio"] = 3.0
    args.out.write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    print(f"QP active / plain per row: {result['ratio_active']:.2f}x (target <= 3x: "
          f"{'PASS' if result['ratio_active'] <= 3 else 'FAIL'}); inactive {result['ratio_inactive']:.2f}x")


if __name__ == "__main__":
    main()
