"""Scale table (issue 20): what the law and the model cost as the arm grows, by route and by part.

    .venv/bin/python benchmarks/scale.py [--quick] [--out benchmarks/scale.json] [--into benchmarks/results.json]

Robots: the DH family of :func:`mm_casadi.arms.family.dh_family_arm` (n = 2 … 9 joints) on the
paper's unicycle, and the gallery's vendor-style robots where the package has them; the same
output kind everywhere: ``y1`` = tool (X, Y) in the world, ``y2`` = the tool point in the platform
frame, then tool yaw and pitch, then the last joints to make up the count (n < 3: the first
entries of the point). Each (robot, route) is measured in its own process (peak memory):

- SX operations (CasADi ``n_instructions`` after CSE) by part: ``y``, ``Φ``, the drift ``Φ̇ z``,
  the solve through Φ (on symbols with Φ's structural zeros), the inverse dynamics, the margins;
  and of the whole law ``(u, margins)``;
- instructions per law evaluation: the law generated alone, compiled with the package's flags,
  called in a C loop, ``valgrind --tool=callgrind`` at two loop lengths, differenced
  (deterministic); ns per call of the same loop (best of rounds);
- ``build_model`` time, generate + compile time of the whole controller, the generated model
  ``.c`` size, ns per ``cc.torque`` from Python and per ``cc.torque_batch`` row;
- peak resident memory of the process.

Then a fit of each part's growth over the DH family (least-squares power ``ops ∝ n^k``, and the
cubic coefficient of the solve), and the targets of issue 20 with the floor by part when missed.
Nothing is asserted; ``benchmarks/run.py`` calls :func:`main` for ``make bench``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: The shipped flags without -flto: law.c and the loop are separate units, as a call into the library
#: is (with LTO the loop would hoist whatever does not depend on the input it perturbs).
CFLAGS = ["-O3", "-fno-math-errno", "-fno-semantic-interposition"]
PARTS = ("y", "Phi", "drift", "solve", "inverse_dynamics", "margins")
TARGETS = {  # issue 20, on the unicycle
    "arm7": {"instructions": 7500, "generate_compile_s": 10.0, "build_model_s": 1.0, "model_c_kb": 400.0},
    "arm6": {"instructions": 6000},
}

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "law.h"
int main(int argc, char **argv) {
  long n = atol(argv[1]); int rounds = argc > 2 ? atoi(argv[2]) : 1;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  law_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  static casadi_real in[7][64], out[2][64], w[100000]; static casadi_int iw[1000];
  const casadi_real *arg[16]; casadi_real *res[16];
  FILE *f = fopen(argv[3], "r");
  for (int i = 0; i < 7; ++i) for (int k = 0; k < law_sparsity_in(i)[0]; ++k)
    if (fscanf(f, "%lf", &in[i][k]) != 1) return 2;
  fclose(f);
  for (int i = 0; i < 7; ++i) arg[i] = in[i];
  res[0] = out[0]; res[1] = out[1];
  double best = 1e300, acc = 0;
  for (int r = 0; r < rounds; ++r) {
    struct timespec t0, t1; clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < n; ++k) { in[0][0] += 1e-12; law(arg, res, iw, w, 0); acc += out[0][0]; }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n;
    if (ns < best) best = ns;
  }
  printf("%.6g %.17g\n", best, acc);
  return 0;
}
"""


# --------------------------------------------------------------------------- robots

def family_spec(arm):
    """The issue's output kind for an arm of n joints (see the module docstring)."""
    from mm_casadi.outputs import JointCoordinates, OutputSpec, PlatformPoint, ToolAngle, WorldPoint
    n = len(arm.joint_names)
    if n < 3:
        return OutputSpec("scale", (WorldPoint("tool", axes="XY"),), (PlatformPoint("tool", axes="xyz"[:n]),))
    y2 = [PlatformPoint("tool"), ToolAngle("yaw"), ToolAngle("pitch")][: 1 + min(2, n - 3)]
    if n > 5:
        y2.append(JointCoordinates(arm.joint_names[-(n - 5):]))
    return OutputSpec("scale", (WorldPoint("tool", axes="XY"),), tuple(y2))


def gallery_robots() -> dict:
    """``{label: scenario factory}`` of the gallery's vendor-style robots (issue 19), where the
    package has them: the 6- and 7-joint arms on the unicycle and the whole mobile manipulator."""
    try:
        from mm_casadi import gallery
    except ImportError:
        return {}
    found = {}
    for label, attr in (("arm6", "six_axis_scenario"), ("arm7", "seven_axis_scenario"),
                        ("mm7", "mobile_manipulator_scenario")):
        factory = getattr(gallery, attr, None)
        if callable(factory) and label in GALLERY_JOINTS:
            found[label] = factory
    return found


#: The joint coordinates that complete the gallery robots' y2 (after tool point, yaw and pitch):
#: the issue's output kind, declared here so that the gallery's own task outputs may change.
GALLERY_JOINTS = {"arm6": ("wrist_3_joint",), "arm7": ("arm_3_joint", "arm_7_joint"),
                  "mm7": ("arm_3_joint", "arm_7_joint")}


def gallery_spec(label: str):
    """The scale table's outputs for a gallery robot (tool (X, Y); tool point, yaw, pitch, joints)."""
    from mm_casadi.outputs import JointCoordinates, OutputSpec, PlatformPoint, ToolAngle, WorldPoint
    return OutputSpec("scale", (WorldPoint("tool", axes="XY"),),
                      (PlatformPoint("tool"), ToolAngle("yaw"), ToolAngle("pitch"),
                       JointCoordinates(GALLERY_JOINTS[label])))


def make_robot(label: str):
    """``(name, platform, arm, gravity, output spec)`` of a DH-family or gallery robot."""
    from mm_casadi.arms.family import dh_family_arm
    from mm_casadi.platforms import UnicyclePlatform
    if label.startswith("dh"):
        arm = dh_family_arm(int(label[2:]))
        return f"s_{label}", UnicyclePlatform(**UnicyclePlatform.default_parameters()), arm, 9.81, family_spec(arm)
    robot = gallery_robots()[label]().robot
    return robot.name, robot.platform, robot.arm, robot.gravity, gallery_spec(label)


# --------------------------------------------------------------------------- one measurement

def _ops(inputs, outputs) -> int:
    import casadi as ca
    return int(ca.Function("part", inputs, outputs, {"cse": True}).n_instructions())


def _solve_ops(out) -> int:
    """Operations of the solve through Φ alone, on symbols that keep Φ's structural zeros and constants."""
    import casadi as ca
    from mm_casadi.outputs import solve_block
    ny, k = out.ny, out.n_platform_outputs
    P = ca.SX.zeros(ny, ny)
    syms = []
    for i in range(ny):
        for j in range(ny):
            e = out.Phi[i, j]
            if e.is_zero():
                continue
            if e.is_constant():
                P[i, j] = e
            else:
                s = ca.SX.sym(f"P{i}_{j}")
                syms.append(s)
                P[i, j] = s
    rhs = ca.SX.sym("w", ny)
    v_r, _ = solve_block(P[k:, k:], rhs[k:])
    v_m, _ = solve_block(P[:k, :k], rhs[:k] - ca.mtimes(P[:k, k:], v_r))
    return _ops([ca.vertcat(*syms), rhs], [ca.vertcat(v_m, v_r)])


def _state(robot, out, seed=4):
    """The most regular of 50 random states (largest smallest |margin|): one state, fixed by the seed."""
    from mm_casadi.model import random_states
    best, score = None, -1.0
    for q, z, _ in random_states(robot.arm, robot.n_platform, robot.nz, 50, seed=seed):
        m = np.abs(np.asarray(out.functions["conditions"](q, z)).ravel())
        if np.all(np.isfinite(m)) and m.min() > score:
            best, score = (q, z), m.min()
    return best


def _c_law(controller, q, z, work: Path, cfg) -> dict:
    """Instructions (callgrind, differenced) and ns per evaluation of the law generated alone."""
    import casadi as ca
    ny = controller.outputs.ny
    law = ca.Function("law", controller.law_with_gains.sx_in(), controller.law_with_gains.call(
        controller.law_with_gains.sx_in()), {"cse": True})
    work.mkdir(parents=True, exist_ok=True)
    law.generate("law.c", {"with_header": True})
    shutil.move("law.c", work / "law.c")
    shutil.move("law.h", work / "law.h")
    (work / "main.c").write_text(HARNESS)
    y0 = np.asarray(controller.outputs.functions["y"](q)).ravel()
    values = [q, z, y0 + 0.01, 0.1 * np.ones(ny), 0.1 * np.ones(ny), 100 * np.ones(ny), 100 * np.ones(ny)]
    (work / "in.txt").write_text("\n".join(" ".join(repr(float(v)) for v in np.ravel(a)) for a in values))
    exe = work / "law_bench"
    t0 = time.perf_counter()
    for unit in ("law", "main"):
        subprocess.run(["gcc", *CFLAGS, "-c", "-o", f"{unit}.o", f"{unit}.c"], check=True, cwd=work)
    subprocess.run(["gcc", "-o", str(exe), "main.o", "law.o", "-lm"], check=True, cwd=work)
    out = {"law_c_bytes": (work / "law.c").stat().st_size, "law_compile_s": time.perf_counter() - t0}
    ns = subprocess.run([str(exe), str(cfg["ns_n"]), str(cfg["rounds"]), str(work / "in.txt")],
                        check=True, capture_output=True, text=True).stdout.split()
    out["ns_per_law"] = float(ns[0])
    if shutil.which("valgrind"):
        counts = []
        for n in cfg["callgrind_n"]:
            f = work / f"cg.{n}"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={f}", str(exe), str(n), "1",
                            str(work / "in.txt")], check=True, capture_output=True)
            total = next(line for line in f.read_text().splitlines() if line.startswith("summary:") or
                         line.startswith("totals:"))
            counts.append(int(total.split()[1]))
        out["instructions_per_law"] = (counts[1] - counts[0]) / (cfg["callgrind_n"][1] - cfg["callgrind_n"][0])
    else:
        out["instructions_per_law"] = None
        out["note"] = "valgrind not installed: no instruction counts"
    return out


def measure_one(label: str, route: str, cfg: dict) -> dict:
    import casadi as ca
    import mm_casadi as mm
    from mm_casadi import codegen
    from mm_casadi.compiled import CompiledController
    from mm_casadi.margins import RegularityPolicy
    from mm_casadi.model import build_model
    from mm_casadi.outputs import output_map
    from mm_casadi.trajectories import DesiredTrajectory

    name, platform, arm, gravity, spec = make_robot(label)
    res = {"robot": label, "route": route, "joints": len(arm.joint_names)}
    t0, c0 = time.perf_counter(), time.process_time()
    robot = build_model(name, platform, arm, gravity, route=route)
    res["build_model_s"], res["build_model_cpu_s"] = time.perf_counter() - t0, time.process_time() - c0
    res["route_record"] = robot.route_sizes
    t0 = time.perf_counter()
    out = output_map(robot, spec)
    # no actuator limits: the plain law is measured, and the timing calls never stop at a URDF's effort
    controller = mm.DecouplingController(robot, out, 25.0, 10.0, policy=RegularityPolicy())
    res["outputs_and_law_s"] = time.perf_counter() - t0
    q, z = robot.q, robot.z
    res["ops"] = {"y": _ops([q], [out.y]), "Phi": _ops([q], [out.Phi]), "drift": _ops([q, z], [out.Phi_dot_z]),
                  "solve": _solve_ops(out), "inverse_dynamics": int(robot.dynamics.inverse.n_instructions()),
                  "margins": int(out.functions["conditions"].n_instructions()),
                  "law": int(controller.law_with_gains.n_instructions())}
    q0, z0 = _state(robot, out)
    with tempfile.TemporaryDirectory(prefix="mm_scale_") as tmp:
        tmp = Path(tmp)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            res.update(_c_law(controller, q0, z0, tmp / "law", cfg))
        finally:
            os.chdir(cwd)
        if route == "recursive" and label in cfg.get("peer_robots", ()) and cfg.get("peer_exe"):
            sys.path.insert(0, str(Path(__file__).resolve().parent))
            import pinocchio_law
            ny = out.ny
            y0 = np.asarray(out.functions["y"](q0)).ravel()
            values = [q0, z0, y0 + 0.01, 0.1 * np.ones(ny), 0.1 * np.ones(ny), 100 * np.ones(ny), 100 * np.ones(ny)]
            res["pinocchio"] = pinocchio_law.run_peer(controller, values, tmp / "peer", cfg["ns_n"] // 10,
                                                      cfg["rounds"], cfg["callgrind_n"], exe=cfg["peer_exe"])
        if cfg["compile_controller"]:
            t = ca.SX.sym("t")
            y0 = np.asarray(out.functions["y"](q0)).ravel()
            traj = DesiredTrajectory(t, ca.vertcat(*[y0[i] + 0.01 * ca.sin(t + i) for i in range(out.ny)]),
                                     f"{name}_desired")
            t0, c0 = time.perf_counter(), time.process_time()
            generated = codegen.generate(controller, traj, tmp / "gen")
            res["generate_s"], generate_cpu = time.perf_counter() - t0, time.process_time() - c0
            res["model_c_kb"] = (tmp / "gen" / f"{name}.c").stat().st_size / 1024
            res["generated_ops"] = {key: int((f if f.is_a("SXFunction") else f.expand()).n_instructions())
                                    for key, f in generated.functions.items()}  # SX operations per C function
            t0, c0 = time.perf_counter(), _children_cpu()
            directory = codegen.build(generated, tmp / "build")
            res["compile_s"], compile_cpu = time.perf_counter() - t0, _children_cpu() - c0
            res["generate_compile_s"] = res["generate_s"] + res["compile_s"]
            res["generate_compile_cpu_s"] = generate_cpu + compile_cpu  # what a quiet machine's wall clock shows
            cc = CompiledController(controller, traj, codegen.load(directory))
            yd = np.asarray(out.functions["y"](q0)).ravel()
            args = (q0, z0, yd + 0.01, 0.1 * np.ones(out.ny), 0.1 * np.ones(out.ny))
            best = min(_timed(lambda: cc.torque(*args), 2000) for _ in range(cfg["rounds"]))
            res["torque_ns"] = best * 1e9
            N = 20_000
            batch = [np.tile(a, (N, 1)) for a in args]
            res["batch_row_ns"] = min(_timed(lambda: cc.torque_batch(*batch), 1) for _ in range(cfg["rounds"])) / N * 1e9
    res["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    res["load_average"] = os.getloadavg()[0]
    return res


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes (the compiler)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed(fn, number) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


# --------------------------------------------------------------------------- table

def fit_growth(rows: list, n_min: int = 5) -> dict:
    """Per part and route over the DH family from ``n_min`` joints on (where the output kind is the
    same: point, yaw, pitch, then joints; below it the outputs are fewer kinds): the power ``k`` of
    ``ops ≈ c n^k`` (log-log least squares), the slope in operations per joint, and for the solve
    the coefficients of ``a + b n + c n² + d n³``."""
    out = {}
    for route in ("recursive", "lagrangian"):
        fam = sorted((r for r in rows if r["robot"].startswith("dh") and r["route"] == route and "ops" in r
                      and r["joints"] >= n_min), key=lambda r: r["joints"])
        if len(fam) < 3:
            continue
        n = np.array([r["joints"] for r in fam], float)
        out[route] = {}
        for part in (*PARTS, "law"):
            ops = np.array([max(r["ops"][part], 1) for r in fam], float)
            k, logc = np.polyfit(np.log(n), np.log(ops), 1)
            slope = np.polyfit(n, ops, 1)[0]
            entry = {"power": float(k), "ops_per_joint": float(slope)}
            if part == "solve" and len(fam) >= 4:
                entry["cubic"] = [float(c) for c in np.polyfit(n, ops, 3)[::-1]]
            out[route][part] = entry
    return out


def check_targets(rows: list) -> list:
    lines = []
    for label, goals in TARGETS.items():
        rec = next((r for r in rows if r["robot"] == label and r["route"] == "recursive" and "ops" in r), None)
        if rec is None:
            lines.append(f"- {label}: not measured (no such gallery robot in this package)")
            continue
        for key, goal in goals.items():
            value = rec.get("instructions_per_law" if key == "instructions" else key)
            verdict = "n/a" if value is None else ("met" if value <= goal else "**missed**")
            cpu = rec.get(key.replace("_s", "_cpu_s")) if key.endswith("_s") else None
            note = "" if cpu is None else (f"; CPU {_fmt(cpu)} s (load average {rec.get('load_average', 0):.1f}"
                                           f" on {os.cpu_count()} cores: CPU ≤ target "
                                           f"{'holds' if cpu <= goal else 'fails too'})")
            lines.append(f"- {label} {key}: {_fmt(value)} (target ≤ {goal:g}) — {verdict}{note}")
            if verdict == "**missed**" and key == "generate_compile_s" and rec.get("generated_ops"):
                lines.append("  floor by part (SX operations of each generated C function; the closed loop "
                             "is law + plant in one graph): " + ", ".join(
                                 f"{k} {v:,}" for k, v in rec["generated_ops"].items()))
            if key == "instructions" and rec.get("pinocchio", {}).get("ns_per_law"):
                peer = rec["pinocchio"]
                lines.append(f"  Pinocchio C++ law: {_fmt(peer.get('instructions_per_law'))} instructions, "
                             f"{_fmt(peer['ns_per_law'])} ns; generated law {_fmt(rec['ns_per_law'])} ns: "
                             f"{peer['ns_per_law'] / rec['ns_per_law']:.2f}× (target ≥ 2×), "
                             f"torques agree to {peer['u_rel_error']:.1e}")
            if verdict == "**missed**" and key == "instructions":
                share = {p: rec["ops"][p] for p in PARTS}
                lines.append("  floor by part (SX operations; parts overlap through CSE): "
                             + ", ".join(f"{p} {v}" for p, v in share.items()))
    return lines


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:,.3g}" if abs(v) < 1000 else f"{v:,.0f}"
    return f"{v:,}" if isinstance(v, int) else str(v)


SECTION = "## S. Scale table (issue 20)"


def markdown(res: dict) -> str:
    rows = res["rows"]
    cols = ["robot", "route", "joints", *[f"ops.{p}" for p in PARTS], "ops.law", "instructions_per_law",
            "ns_per_law", "torque_ns", "batch_row_ns", "model_c_kb", "generate_compile_s", "generate_compile_cpu_s",
            "build_model_s", "build_model_cpu_s", "peak_rss_mb"]
    loads = [r["load_average"] for r in rows if r.get("load_average") is not None]
    L = [SECTION, "",
         "`nice -n 10 .venv/bin/python benchmarks/scale.py --into benchmarks/results.json` (each robot and route in its "
         "own process). SX operations and callgrind instructions are deterministic; ns and wall-clock seconds "
         + (f"were taken with the load average at {min(loads):.1f}–{max(loads):.1f} on {os.cpu_count()} cores "
            "(other processes' work: compare ratios within one run, and the CPU seconds beside the wall clock)"
            if loads else "depend on the machine's load") + ".", "", "| " + " | ".join(c.replace("ops.", "") for c in cols) + " |",
         "|" + "---|" * len(cols)]
    for r in rows:
        if "error" in r:
            L.append(f"| {r['robot']} | {r['route']} | error: {r['error'][:80]} |")
            continue
        cells = [r.get(c) if not c.startswith("ops.") else r["ops"][c[4:]] for c in cols]
        L.append("| " + " | ".join(_fmt(c) for c in cells) + " |")
    peers = [r for r in rows if r.get("pinocchio")]
    if peers:
        L += ["", "The complete law with Pinocchio's C++ API (`benchmarks/pinocchio_law.cpp`), same state and flags:", "",
              "| robot | instructions, generated | instructions, Pinocchio | ns, generated | ns, Pinocchio | "
              "ratio (ns) | max rel. torque difference |", "|---|---:|---:|---:|---:|---:|---:|"]
        for r in peers:
            p = r["pinocchio"]
            if "skipped" in p:
                L.append(f"| {r['robot']} | skipped: {p['skipped']} |")
                continue
            L.append(f"| {r['robot']} | {_fmt(r['instructions_per_law'])} | {_fmt(p.get('instructions_per_law'))} | "
                     f"{_fmt(r['ns_per_law'])} | {_fmt(p['ns_per_law'])} | {p['ns_per_law'] / r['ns_per_law']:.2f}× | "
                     f"{p['u_rel_error']:.1e} |")
    if res.get("peer", {}).get("skipped"):
        L += ["", f"Pinocchio C++ peer skipped: {res['peer']['skipped']}"]
    L += ["", "Growth over the DH family, n ≥ 5 (ops ≈ c·n^k; and the slope per joint):", ""]
    for route, parts in res["growth"].items():
        L.append(f"- {route}: " + ", ".join(f"{p} k = {v['power']:.2f} ({v['ops_per_joint']:.0f}/joint)"
                                            for p, v in parts.items()))
        if "cubic" in parts.get("solve", {}):
            L.append(f"  solve cubic fit a + b n + c n² + d n³: {', '.join(f'{c:.3g}' for c in parts['solve']['cubic'])}")
    L += ["", "Targets:", "", *res["targets"], ""]
    return "\n".join(L)


def config(quick: bool) -> dict:
    if quick:
        return dict(family=(2, 3, 5, 6, 7, 9), lagrangian_max=7, ns_n=20_000, rounds=3, callgrind_n=(200, 400),
                    compile_controller=True, peer_robots=("dh7", "arm6", "arm7"), timeout_s=900.0)
    return dict(family=tuple(range(2, 10)), lagrangian_max=9, ns_n=200_000, rounds=5, callgrind_n=(1000, 2000),
                compile_controller=True, peer_robots=("dh6", "dh7", "arm6", "arm7"), timeout_s=1200.0)


def _peer(cfg: dict, work: Path) -> dict:
    """Build the Pinocchio C++ law once (it reads each robot at run time); a note where it cannot be."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import pinocchio_law
    t0 = time.perf_counter()
    try:
        exe = pinocchio_law.build(work)
    except (FileNotFoundError, subprocess.CalledProcessError) as exc:
        return {"skipped": str(getattr(exc, "stderr", None) or exc).strip().splitlines()[-1][:300]}
    return {"exe": str(exe), "compile_s": time.perf_counter() - t0}


def run(cfg: dict, out_path: Path | None = None) -> dict:
    labels = [f"dh{n}" for n in cfg["family"]] + list(gallery_robots())
    joints = lambda label: int(label[2:]) if label.startswith("dh") else 7  # noqa: E731 (gallery: 6–7 joints)
    # the recursive route first, then the Lagrangian one from the smallest graph up (its largest
    # builds take longest: a run cut short still has the table's other rows, written as it goes)
    jobs = [(label, "recursive") for label in labels] + \
        [(label, "lagrangian") for label in sorted(labels, key=joints)
         if not (label.startswith("dh") and joints(label) > cfg["lagrangian_max"])]
    rows = []
    peer_dir = Path(tempfile.mkdtemp(prefix="mm_scale_peer_"))
    peer = _peer(cfg, peer_dir)
    cfg = dict(cfg, peer_exe=peer.get("exe"))
    res = {}
    for label, route in jobs:
        cmd = [sys.executable, __file__, "--one", label, route, "--cfg", json.dumps(cfg)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=cfg.get("timeout_s"))
            row = json.loads(proc.stdout.strip().splitlines()[-1])
        except subprocess.TimeoutExpired:
            row = {"robot": label, "route": route, "joints": joints(label),
                   "error": f"not finished in {cfg['timeout_s']:g} s"}
        except (IndexError, json.JSONDecodeError):
            row = {"robot": label, "route": route, "error": (proc.stderr or "no output").strip().splitlines()[-1]}
        rows.append(row)
        rows.sort(key=lambda r: (labels.index(r["robot"]), r["route"] != "recursive"))
        print(json.dumps({k: row.get(k) for k in ("robot", "route", "instructions_per_law", "build_model_s",
                                                  "generate_compile_s", "error")}), flush=True)
        res = {"config": cfg, "rows": rows, "growth": fit_growth(rows), "targets": check_targets(rows), "peer": peer}
        if out_path:
            out_path.write_text(json.dumps(res, indent=1, default=float) + "\n")
            out_path.with_suffix(".md").write_text(markdown(res))
    shutil.rmtree(peer_dir, ignore_errors=True)
    return res


def merge_into(res: dict, results: Path) -> None:
    """Put the table into the benchmark record as section S (``results.json["S"]`` and the
    section of ``results.md``), leaving the other sections as they were measured."""
    record = json.loads(results.read_text())
    record["S"] = res
    results.write_text(json.dumps(record, indent=2, default=float) + "\n")
    md_path = results.with_suffix(".md")
    md, section = md_path.read_text(), markdown(res)
    begin = md.find(SECTION)
    if begin < 0:
        md = md.rstrip("\n") + "\n\n" + section
    else:
        after = md.find("\n## ", begin + len(SECTION))
        md = md[:begin] + section + ("" if after < 0 else md[after:])
    md_path.write_text(md)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "scale.json")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--one", nargs=2, metavar=("ROBOT", "ROUTE"), help=argparse.SUPPRESS)
    p.add_argument("--cfg", help=argparse.SUPPRESS)
    p.add_argument("--into", type=Path, metavar="RESULTS_JSON",
                   help="also write the table as section S of this record (and of its .md)")
    args = p.parse_args(argv)
    if args.one:
        print(json.dumps(measure_one(*args.one, json.loads(args.cfg)), default=float))
        return 0
    res = run(config(args.quick), args.out)
    if args.into:
        merge_into(res, args.into)
    print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
