"""Speed benchmarks of mm_casadi, each figure a ratio to a baseline measured in the same run.

    .venv/bin/python benchmarks/run.py --out benchmarks/results.json [--quick]

A. One evaluation of the decoupling law u(q, z, yd, yd_dot, yd_ddot):
   A1 the CasADi Function called from Python with numpy arguments (BASELINE), A2
   ``CompiledController.torque``, A3 ``torque_batch`` per row (N = 100 000), A4 the plain-C
   loop (``example --bench N``), A5 instructions per evaluation (callgrind, startup removed by
   differencing two N), plus context rows that split the Python-side costs.
B. The paper's 10 s continuous closed loop, the same work for every method (x0 -> the states on
   the 10 ms grid; setup and post-processing outside the timing), each at the loosest setting
   whose final-state error (per state, relative to max(1, its largest value)) meets 1e-6 and 1e-8
   against CVODES at 1e-13 (itself checked against CVODES 1e-12 and DOP853 1e-13): SciPy LSODA
   with the VM right-hand side (BASELINE) and with the compiled one (ctypes), SciPy DOP853 on the
   compiled one, one CasADi CVODES call (BDF, Adams) with the VM and the JIT-compiled right-hand
   side, RK4 and DOP853 in C; right-hand-side and Jacobian counts per row. Context: the Python
   entry points with their post-processing, and the sampled-data loop in C.
C. Workspace regularity sweep throughput, Q (N, 8) with θ1, θ3 uniform in [−π, π]: C1 NumPy
   closed forms of det Φ_m, det Φ_r (BASELINE), C2 ``margins_batch(Q, sigma_min=False)`` on one
   core (and the raw ``dets_batch`` call), C3 σ_min by NumPy's batched SVD (BASELINE) vs the C
   Jacobi of ``margins_batch(Q)``, C4 linearity in N (1e5 … 1e7), C5 one vs two threads
   (chunks on a ThreadPoolExecutor; ``sweep_joint_space`` with the default and the compiled
   evaluator), C6 the C loops in a standalone harness: ns and callgrind instructions per
   configuration, libm calls, and the effect of CasADi's guarded input reads on sin/cos pairing.
   The machine may be shared: C measures its variants in turns (A B A B …), records the CPU time
   other processes used during each block (/proc/stat) and measures a block again when they
   used more than ``c_max_other_cores`` of a core.

S. The scale table of ``benchmarks/scale.py`` (issue 20): the DH family n = 2 … 9 and the gallery's
   6- and 7-joint robots, both routes: SX operations by part, callgrind instructions and ns per law,
   generate + compile, model .c size, build_model, peak memory, the growth fit and the targets.

Times are ``time.perf_counter`` over ``number`` calls, repeated; ratios use the best repeat
and the median is reported beside it. Targets are printed PASS/FAIL, never asserted. Writes
the JSON to ``--out`` and a Markdown table beside it (same stem, ``.md``) and prints the table.
Builds go to a temporary directory that is removed at the end.
"""
from __future__ import annotations

import argparse
import contextlib
import ctypes
import datetime as _dt
import gc
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path
from string import Template

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))  # pinocchio_peer beside this file

TARGETS = {
    "torque_call_ns": 300.0,         # one CompiledController.torque call from Python, ns
    "batch_evals_per_s": 20e6,       # torque_batch, one core
    "batch_threads_speedup": 1.8,    # torque_batch on two threads over one, ×
    "instructions_per_law": 1000.0,  # callgrind, generated law + libm, plain-C loop
    "compiled_realtime_factor": 1000.0,
    "adaptive_vs_cvodes_vm": 10.0,   # compiled DOP853 vs one CasADi CVODES call (VM), error 1e-8, ×
    "adaptive_vs_lsoda_c": 8.0,      # ... vs LSODA with the compiled right-hand side, ×
    "dets_configs_per_s": 20e6,            # cc.margins_batch(Q, sigma_min=False), one core
    "dets_vs_numpy_closed_form": 2.0,      # ... and twice as fast as NumPy's closed form, ×
    "sigma_min_speedup_vs_numpy_svd": 5.0,  # cc.margins_batch(Q) vs np.linalg.svd on the same Φ, ×
    "linearity_max_ratio": 1.3,            # per-configuration time at N = 1e7 over N = 1e5
    "threads_speedup": 1.8,                # two threads over one, chunks on a ThreadPoolExecutor, ×
    "dets_agreement": 1e-12,               # |compiled − closed form|, both determinants
}


# --------------------------------------------------------------------------- helpers

def measure(fn, number: int, repeat: int, warmup: int = 1) -> dict:
    """Seconds per call of ``fn()``: best and median of ``repeat`` runs of ``number`` calls."""
    for _ in range(warmup):
        fn()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        per_call = []
        for _ in range(repeat):
            start = time.perf_counter()
            for _ in range(number):
                fn()
            per_call.append((time.perf_counter() - start) / number)
    finally:
        if was_enabled:
            gc.enable()
    return {"best_s": min(per_call), "median_s": statistics.median(per_call),
            "repeats": repeat, "number": number, "all_s": per_call}


def run_cmd(args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, **kw)


def first_line(args) -> str | None:
    try:
        out = run_cmd(args)
        text = (out.stdout or out.stderr).strip()
        return text.splitlines()[0] if text else None
    except OSError:
        return None


def machine_info() -> dict:
    cpu = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import casadi
    info = {
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "cpu_model": cpu or platform.processor() or None,
        "cores_online": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "loadavg_at_start": Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else None,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "numpy": np.__version__,
        "compiler": first_line(["cc", "--version"]),
        "valgrind": first_line(["valgrind", "--version"]) if shutil.which("valgrind") else None,
    }
    try:
        import scipy
        info["scipy"] = scipy.__version__
    except ImportError:
        info["scipy"] = None
    try:
        import mm_casadi
        info["mm_casadi"] = mm_casadi.__version__
    except Exception:  # noqa: BLE001
        info["mm_casadi"] = None
    head = run_cmd(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"])
    dirty = run_cmd(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"])
    info["git_commit"] = head.stdout.strip() or None
    info["git_dirty_files"] = [line[3:] for line in dirty.stdout.splitlines()] if dirty.returncode == 0 else None
    return info


def law_op_census(law) -> dict:
    """SX operations of the law's Function by kind (inputs, outputs, constants left out)."""
    import casadi as ca
    f = law if law.is_a("SXFunction") else law.expand()
    names = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    counts: dict = {}
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op not in skip:
            counts[names.get(op, str(op))] = counts.get(names.get(op, str(op)), 0) + 1
    return {"total": sum(counts.values()), "by_op": dict(sorted(counts.items(), key=lambda kv: -kv[1]))}


# --------------------------------------------------------------------------- plain C

def prepare_c_sources(scenario, gen_dir: Path, source: str) -> dict:
    """Sources for ``make -C c_build``: freshly generated from the package, or the committed ones."""
    import mm_casadi as mm
    committed = ROOT / "codegen"
    generated = mm.codegen.generate(scenario.controller, scenario.trajectory, gen_dir)
    differs = [f for f in generated.files
               if not (committed / f).is_file() or (committed / f).read_bytes() != (gen_dir / f).read_bytes()]
    shutil.copy2(committed / "example_main.c", gen_dir / "example_main.c")
    return {"source": source, "src_dir": str(gen_dir if source == "fresh" else committed),
            "committed_codegen_current": not differs, "committed_files_differing": differs}


#: c_build's flags without link-time optimisation: the generated law stays a function of its own,
#: so callgrind can tell it from the API wrapper (the shipped build inlines one into the other).
SEPARATE_CFLAGS = "-O3 -Wall -Werror -fno-math-errno"


def build_example(src_dir: str, out_dir: Path, cflags: str | None = None) -> Path:
    t0 = time.perf_counter()
    extra = [f"CFLAGS={cflags}"] if cflags else []
    res = run_cmd(["make", "-s", "-C", ROOT / "c_build", f"OUT={out_dir}", f"SRC={src_dir}", *extra, "all"])
    if res.returncode != 0:
        raise RuntimeError(f"make -C c_build failed:\n{res.stdout[-2000:]}\n{res.stderr[-4000:]}")
    build_example.seconds = time.perf_counter() - t0
    return out_dir / "example"


def example_sources(example: Path) -> str:
    """The source directory an example binary was built from."""
    return example_sources.dirs[example]


example_sources.dirs = {}


def plain_c_bench(example: Path, n: int, repeat: int) -> dict:
    ns = []
    for _ in range(repeat):
        res = run_cmd([example, "--bench", n])
        m = re.search(r"ns_per_law\s+([0-9.eE+-]+)", res.stdout)
        if res.returncode != 0 or not m:
            raise RuntimeError(f"{example} --bench {n} failed: {res.stdout}{res.stderr}")
        ns.append(float(m.group(1)))
    return {"best_s": min(ns) * 1e-9, "median_s": statistics.median(ns) * 1e-9, "repeats": repeat,
            "number": n, "all_s": [x * 1e-9 for x in ns]}


_ANNOTATE_LINE = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.+?)\s*$")


def _annotate(out_file: Path, key) -> tuple:
    """(PROGRAM TOTALS, {key(function): Ir}) from ``callgrind_annotate`` of ``out_file``;
    object paths are dropped from the function names before ``key``."""
    ann = run_cmd(["callgrind_annotate", "--threshold=100", out_file])
    total, functions = None, {}
    for line in ann.stdout.splitlines() if ann.returncode == 0 else []:
        hit = _ANNOTATE_LINE.match(line)
        if not hit:
            continue
        count, what = int(hit.group(1).replace(",", "")), hit.group(2)
        if "PROGRAM TOTALS" in what:
            total = count
            continue
        name = key(re.sub(r"\s+\[[^\]]*\]$", "", what))
        functions[name] = functions.get(name, 0) + count
    return total, functions


def _callgrind_run(example: Path, n: int, work: Path) -> tuple[int, dict]:
    out_file = work / f"callgrind.out.{n}"
    res = run_cmd(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out_file}", example, "--bench", n],
                  cwd=work)
    if res.returncode != 0:
        raise RuntimeError(f"valgrind failed: {res.stderr[-2000:]}")
    m = re.search(r"Collected\s*:\s*(\d+)", res.stderr)
    functions, total = {}, None
    if shutil.which("callgrind_annotate"):
        total, functions = _annotate(out_file, lambda what: what)
    if m:
        total = int(m.group(1))
    if total is None:
        raise RuntimeError("no instruction total in callgrind output")
    return total, functions


def _group(function: str) -> str:
    name = function.split(":", 1)[-1]
    if "casadi_f" in name or re.search(r"rtr_\w+_law\b", name) or "_f0" in name:
        return "generated law (casadi_f*)"
    if name.endswith("_control") or "_control." in name:
        return "C API wrapper (`<name>_control`: NULL/finite checks, margins, memcpy)"
    if "sysdeps" in function or re.match(r"__(sin|cos|sincos)", name) or "libm" in function:
        return "libm sin/cos"
    if name == "main" or name.startswith("bench"):
        return "bench loop (example_main.c)"
    return "other"


def callgrind_per_law(example: Path, n1: int, n2: int, work: Path) -> dict:
    total1, f1 = _callgrind_run(example, n1, work)
    total2, f2 = _callgrind_run(example, n2, work)
    dn = n2 - n1
    per_fn = {k: (f2.get(k, 0) - f1.get(k, 0)) / dn for k in set(f1) | set(f2)}
    per_fn = {k: v for k, v in sorted(per_fn.items(), key=lambda kv: -kv[1]) if abs(v) >= 0.5}
    groups: dict = {}
    for k, v in per_fn.items():
        groups[_group(k)] = groups.get(_group(k), 0.0) + v
    law_only = sum(v for g, v in groups.items() if g.startswith(("generated law", "libm")))
    return {"n": [n1, n2], "total_instructions": [total1, total2],
            "instructions_per_law": (total2 - total1) / dn,
            "instructions_law_function_plus_libm": law_only,
            "startup_instructions": total1 - n1 * (total2 - total1) / dn,
            "per_function": per_fn, "per_group": dict(sorted(groups.items(), key=lambda kv: -kv[1]))}


# --------------------------------------------------------------------------- section A

_LAW_BATCH_HARNESS = Template(r"""/* law_batch_bench.c: n rows through ${name}_law_batch (LAW) or ${name}_dets_batch (DETS).
 * usage: law_batch_bench law|dets N REPEAT; prints "ns_per_row <best>". */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "${name}_api.h"

int main(int argc, char** argv) {
  long n = atol(argv[2]);
  int repeat = atoi(argv[3]), law = !strcmp(argv[1], "law");
  double *Q = calloc(n * ${NAME}_NQ, 8), *Z = calloc(n * ${NAME}_NZ, 8), *Y = calloc(n * ${NAME}_NY, 8);
  double *U = malloc(n * ${NAME}_NZ * 8), *dm = malloc(n * 8), *dr = malloc(n * 8), p[${NAME}_NP], best = 1e30;
  int* status = malloc(n * sizeof(int));
  ${name}_default_parameters(p);
  for (long i = 0; i < n; ++i) { /* regular states of the paper's arm, varied so nothing is hoisted */
    Q[i * ${NAME}_NQ + ${i1}] = 1.0 + 1e-6 * i; Q[i * ${NAME}_NQ + ${i1} + 1] = 0.2;
    Q[i * ${NAME}_NQ + ${i1} + 2] = -1.2; Z[i * ${NAME}_NZ] = 0.3; Y[i * ${NAME}_NY] = 0.1;
  }
  for (int r = 0; r < repeat; ++r) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    if (law ? ${name}_law_batch(n, Q, Z, Y, Y, Y, p, 0, U, NULL, status) != 0 : ${name}_dets_batch(n, Q, dm, dr) != 0)
      return 3;
    clock_gettime(CLOCK_MONOTONIC, &b);
    if ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec) < best) best = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
  }
  printf("ns_per_row %.3f\nchecksum %.17g\n", 1e9 * best / n, law ? U[0] + U[n * ${NAME}_NZ - 1] : dm[0] + dr[n - 1]);
  return 0;
}
""")


def batch_harness(name: str, src_dir: str, robot, cfg, work: Path) -> dict:
    """``<name>_law_batch`` and ``<name>_dets_batch`` in plain C with c_build's shipped flags, four
    states per call (AVX2) and with ``-DMM_NO_SIMD``: ns per row (pinned) and callgrind
    instructions per row (difference of two N)."""
    d = work / "batch_bench"
    d.mkdir(parents=True, exist_ok=True)
    (d / "law_batch_bench.c").write_text(_LAW_BATCH_HARNESS.substitute(name=name, NAME=name.upper(),
                                                                       i1=robot.n_platform))
    flags = "-O3 -Wall -Werror -fno-math-errno -flto -fno-semantic-interposition".split()
    src = Path(src_dir)
    out = {"flags": " ".join(flags), "runs": {}}
    for variant, extra in (("four per call", []), ("scalar (-DMM_NO_SIMD)", ["-DMM_NO_SIMD"])):
        exe = d / ("bench_simd" if not extra else "bench_scalar")
        res = run_cmd(["cc", *flags, *extra, f"-I{src}", "-o", exe, d / "law_batch_bench.c", src / f"{name}.c",
                       src / f"{name}_api.c", src / "mm_runtime.c", "-lm"])
        if res.returncode != 0:
            raise RuntimeError(f"building {exe.name} failed:\n{res.stderr[-3000:]}")
        for mode in ("law", "dets"):
            n = cfg["batch_harness_n"]
            with one_cpu():
                ns = []
                for _ in range(cfg["repeat_c"]):
                    r = run_cmd([exe, mode, n, 3])
                    m = re.search(r"ns_per_row\s+(\S+)", r.stdout)
                    if r.returncode != 0 or not m:
                        raise RuntimeError(f"{exe.name} {mode}: {r.stdout}{r.stderr}")
                    ns.append(float(m.group(1)))
            run = {"n": n, "best_s": min(ns) * 1e-9, "median_s": statistics.median(ns) * 1e-9}
            if shutil.which("valgrind"):
                counts = []
                for nn in cfg["callgrind_n"]:
                    r = run_cmd(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", exe, mode, nn, 1])
                    m = re.search(r"Collected\s*:\s*(\d+)", r.stderr)
                    if r.returncode != 0 or not m:
                        raise RuntimeError(f"valgrind {exe.name}: {r.stderr[-2000:]}")
                    counts.append(int(m.group(1)))
                run["instructions_per_row"] = (counts[1] - counts[0]) / (cfg["callgrind_n"][1] - cfg["callgrind_n"][0])
            out["runs"][f"{mode}, {variant}"] = run
    return out


def section_a(s, cc, example, cfg, work: Path) -> dict:
    import mm_casadi.compiled as mmc
    out: dict = {"rows": {}, "context": {}}
    rows, ctx = out["rows"], out["context"]

    # Realistic inputs: states of the paper's run (from the compiled closed loop), desired values there.
    traj = cc.simulate(s.q0, s.z0)
    t = traj.t
    yd, yd_dot, yd_ddot = s.trajectory(t)
    K = 64
    pick = np.linspace(0, len(t) - 1, K).astype(int)
    samples = [tuple(np.ascontiguousarray(a[i]) for a in (traj.q, traj.z, yd, yd_dot, yd_ddot)) for i in pick]
    law = s.controller.law

    def cycler(fn):
        it = [0]
        def call():
            it[0] = (it[0] + 1) % K
            return fn(*samples[it[0]])
        return call

    # Parity: the three paths must give the same u.
    U_law = np.array([np.asarray(law(*a)).ravel() for a in samples])
    U_cc = np.array([cc.torque(*a) for a in samples])
    out["parity_max_abs_diff_torque_vs_law"] = float(np.abs(U_cc - U_law).max())

    n_py = cfg["n_py"]
    rows["A1"] = {"label": "CasADi Function from Python (`controller.law`, numpy args) [baseline]",
                  **measure(cycler(law), n_py, cfg["repeat"])}
    via = "METH_FASTCALL extension" if cc.uses_extension else "ctypes: no extension here"
    rows["A2"] = {"label": f"`CompiledController.torque` ({via})",
                  **measure(cycler(cc.torque), cfg["n_ctypes"], cfg["repeat"])}
    u_out = np.empty(cc.nz)
    ctx["torque_out"] = {"label": "`cc.torque(..., out=u)` (no new array)",
                         **measure(cycler(lambda *a: cc.torque(*a, out=u_out)), cfg["n_ctypes"], cfg["repeat"])}
    slow = mmc.CompiledController(None, None, cc.library, cc.p, extension=False)
    ctx["torque_ctypes"] = {"label": "`cc.torque` through ctypes (`extension=False`, the fallback)",
                            **measure(cycler(slow.torque), cfg["n_ctypes"], cfg["repeat"])}
    out["parity_max_abs_diff_ctypes_vs_law"] = float(np.abs(np.array([slow.torque(*a) for a in samples])
                                                            - U_law).max())

    # A3: torque_batch, N rows, one C call; per row. Pinned to one CPU (the C loop is single-threaded).
    N = cfg["batch_rows"]
    reps = -(-N // len(t))
    Q, Z, YD, YD_DOT, YD_DDOT = (np.ascontiguousarray(np.tile(a, (reps, 1))[:N])
                                 for a in (traj.q, traj.z, yd, yd_dot, yd_ddot))
    U = cc.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT)
    idx = pick[:8]
    out["parity_max_abs_diff_batch_vs_law"] = float(np.abs(U[idx] - U_law[:8]).max())
    pinned = None
    old_affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    try:
        if old_affinity:
            pinned = max(old_affinity)
            os.sched_setaffinity(0, {pinned})
        m = measure(lambda: cc.torque_batch(Q, Z, YD, YD_DOT, YD_DDOT), 1, cfg["repeat_batch"])
        f = cc.library.functions["law_batch"]
        Ub, Mb, Sb = np.empty((N, cc.nz)), np.empty((N, cc.ncond)), np.empty(N, dtype=np.intc)
        ptrs = [mmc._ptr(a) for a in (Q, Z, YD, YD_DOT, YD_DDOT, cc.p)]
        sp = Sb.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
        raw = measure(lambda: f(N, *ptrs, 0, mmc._ptr(Ub), mmc._ptr(Mb), sp), 1, cfg["repeat_batch"])
        mapped = law.map(N)
        args_T = [np.ascontiguousarray(a.T) for a in (Q, Z, YD, YD_DOT, YD_DDOT)]
        out["parity_max_abs_diff_map_vs_batch"] = float(np.abs(np.asarray(mapped(*args_T)).T - U).max())
        m_map = measure(lambda: np.asarray(mapped(*args_T)), 1, cfg["repeat_map"])
    finally:
        if old_affinity:
            os.sched_setaffinity(0, old_affinity)
    from concurrent.futures import ThreadPoolExecutor
    mapped2 = law.map(N, "thread", 2)
    m_map2 = measure(lambda: np.asarray(mapped2(*args_T)), 1, cfg["repeat_map"])
    halves = [tuple(a[k * (N // 2):(k + 1) * (N // 2)] for a in (Q, Z, YD, YD_DOT, YD_DDOT))
              for k in range(2)]
    with ThreadPoolExecutor(2) as pool:
        m2 = measure(lambda: list(pool.map(lambda h: cc.torque_batch(*h), halves)), 1, cfg["repeat_batch"])
    per_row = lambda d: {**d, "best_s": d["best_s"] / N, "median_s": d["median_s"] / N,  # noqa: E731
                         "all_s": [x / N for x in d["all_s"]], "rows": N}
    rows["A3a"] = {"label": f"CasADi `law.map(N)` (VM), per row (N = {N:,}, one core) [batch baseline]",
                   **per_row(m_map), "pinned_cpu": pinned}
    rows["A3b"] = {"label": "CasADi `law.map(N, 'thread', 2)`, per row", **per_row(m_map2), "threads": 2}
    rows["A3"] = {"label": f"`torque_batch`, per row (N = {N:,}, one core)", **per_row(m), "pinned_cpu": pinned}
    rows["A3d"] = {"label": "`torque_batch`, two halves on two threads (ctypes drops the GIL), per row",
                   **per_row(m2), "threads": 2}
    ctx["A3_raw"] = {"label": "`law_batch` raw ctypes call (no validation), per row", **per_row(raw)}
    for key in ("A3a", "A3b", "A3", "A3d"):
        rows[key]["speedup_vs_map"] = rows["A3a"]["best_s"] / rows[key]["best_s"]
    out["batch_threads_speedup"] = rows["A3"]["best_s"] / rows["A3d"]["best_s"]

    # A4: plain C.
    if example is not None:
        rows["A4"] = {"label": f"plain-C loop (`example --bench {cfg['c_bench_n']:,}`)",
                      **plain_c_bench(example, cfg["c_bench_n"], cfg["repeat_c"])}

    # Context: where A2's time goes.
    q, z, a, b, c = samples[0]
    f = cc.library.functions["control"]
    u_buf, m_buf = np.empty(cc.nz), np.empty(cc.ncond)
    cached = [mmc._ptr(x) for x in (q, z, a, b, c, cc.p, u_buf, m_buf)]
    ctx["raw_control_call"] = {"label": "`<name>_control` ctypes call, pointers prebuilt (floor of A2)",
                               **measure(lambda: f(*cached), cfg["n_ctypes"], cfg["repeat"])}
    from mm_casadi.validation import as_vector
    ctx["as_vector"] = {"label": "one `as_vector` argument check (A2 does 5)",
                        **measure(lambda: as_vector("q", q, cc.nq), cfg["n_ctypes"], cfg["repeat"])}
    ctx["ptr"] = {"label": "one `_ptr(array)` (`ndarray.ctypes.data_as`; A2 does 9)",
                  **measure(lambda: mmc._ptr(q), cfg["n_ctypes"], cfg["repeat"])}
    ctx["controller_torque"] = {"label": "`DecouplingController.torque` (law_with_gains + checks)",
                                **measure(cycler(s.controller.torque), cfg["n_py"] // 2, cfg["repeat"])}

    # The field's fastest rigid-body library as a peer, on the same states (optional `pin`).
    import pinocchio_peer
    pin, why = pinocchio_peer.load()
    out["pinocchio"] = {"available": pin is not None, "note": why}
    if pin is not None:
        model = pinocchio_peer.paper_tree(pin, s.robot.params)
        data = model.createData()
        G = s.robot.dynamics.G
        states = [(np.ascontiguousarray(a[0]), np.ascontiguousarray(np.asarray(G(a[0]) @ a[1]).ravel()))
                  for a in samples]  # (q, q_dot = G(q) z) of the paper's run
        accel = np.zeros(model.nv)
        M_pin = pin.crba(model, data, states[0][0])
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        out["pinocchio"].update(version=pin.__version__, nv=model.nv, mass_matrix_vs_model_max_abs_diff=float(
            np.abs(M_pin - np.asarray(s.robot.dynamics.M(states[0][0]))).max()))

        def pin_cycler(fn):
            it = [0]
            def call():
                it[0] = (it[0] + 1) % K
                q_k, v_k = states[it[0]]
                return fn(q_k, v_k)
            return call
        ctx["pin_rnea"] = {"label": f"Pinocchio {pin.__version__} `pin.rnea` from Python, the same 8-DoF tree "
                           "(unconstrained inverse dynamics only)",
                           **measure(pin_cycler(lambda q_k, v_k: pin.rnea(model, data, q_k, v_k, accel)),
                                     cfg["n_ctypes"], cfg["repeat"])}
        ctx["pin_crba"] = {"label": "Pinocchio `pin.crba` from Python (mass matrix)",
                           **measure(pin_cycler(lambda q_k, v_k: pin.crba(model, data, q_k)), cfg["n_ctypes"],
                                     cfg["repeat"])}

    base = rows["A1"]["best_s"]
    for d in list(rows.values()) + list(ctx.values()):
        d["evals_per_s"] = 1.0 / d["best_s"]
        d["speedup_vs_baseline"] = base / d["best_s"]

    # A5: instructions per evaluation: the shipped (LTO) build for the whole API call, a build
    # without LTO for the split into generated law, libm and wrapper.
    if example is not None and shutil.which("valgrind"):
        out["callgrind_shipped"] = callgrind_per_law(example, *cfg["callgrind_n"], work)
        # the parametric build (payload and link masses in p), with the same example and flags
        import mm_casadi as mm
        parametric_src = work / "gen_parametric"
        mm.codegen.generate(s.controller, s.trajectory, parametric_src, parametric=True)
        shutil.copy2(ROOT / "codegen" / "example_main.c", parametric_src / "example_main.c")
        out["callgrind_parametric"] = callgrind_per_law(build_example(str(parametric_src), work / "c_out_parametric"),
                                                        *cfg["callgrind_n"], work)
        separate = build_example(str(example_sources(example)), work / "c_out_separate", SEPARATE_CFLAGS)
        out["callgrind"] = callgrind_per_law(separate, *cfg["callgrind_n"], work)
        # the same without CasADi's guarded reads `arg[i]? arg[i][k] : 0` in the generated code (the API
        # never passes NULL): what the law costs on its own once every sin/cos pair merges into sincos
        unguarded = work / "gen_unguarded"
        shutil.copytree(example_sources(example), unguarded, dirs_exist_ok=True)
        model_c = unguarded / f"{cc.name}.c"
        model_c.write_text(_GUARDED_READ.sub(r"arg[\1][\2]", model_c.read_text()))
        out["callgrind_unguarded"] = callgrind_per_law(
            build_example(str(unguarded), work / "c_out_unguarded", SEPARATE_CFLAGS), *cfg["callgrind_n"], work)
        # and for AVX2/FMA CPUs (three-operand code, no register copies; valgrind runs no AVX-512)
        native = build_example(str(example_sources(example)), work / "c_out_native", SEPARATE_CFLAGS + " -mavx2 -mfma")
        out["callgrind_native"] = callgrind_per_law(native, *cfg["callgrind_n"], work)
    else:
        out["callgrind"] = out["callgrind_shipped"] = None
    out["law_ops"] = law_op_census(s.controller.law)
    if example is not None:
        out["batch_harness"] = batch_harness(cc.name, example_sources(example), s.robot, cfg, work)
    return out


# --------------------------------------------------------------------------- section B

#: Tolerances tried (rtol = atol = tol) to find, for each adaptive method, the loosest that meets
#: a final-state error target; RK4 steps tried, each dividing the 10 ms output grid.
B_TOLERANCES = tuple(float(f"{10 ** (-k / 4):.3g}") for k in range(16, 49))  # 1e-4 ... 1e-12, 4 per decade
B_RK4_STEPS = tuple(1e-2 / k for k in (1, 2, 4, 5, 8, 10, 16, 20, 25, 40, 50, 80, 100))


def _jit_options() -> dict:
    """CasADi ``jit`` through the system compiler with the package's flags (no -ffast-math)."""
    return {"jit": True, "compiler": "shell",
            "jit_options": {"flags": ["-O3", "-fno-math-errno"], "verbose": False}}


def section_b(s, cc, cfg) -> dict:
    """The paper's 10 s continuous closed loop: every method does the same work (x0 -> the states on
    the 10 ms output grid, setup and post-processing excluded), at settings of equal accuracy."""
    import casadi as ca
    import mm_casadi.compiled as mmc
    from mm_casadi.simulate import closed_loop
    from scipy.integrate import solve_ivp
    out: dict = {"rows": {}, "context": {}, "settings": {}}
    rows, ctx = out["rows"], out["context"]
    T, dt_out = s.t_final, 1e-2
    n_out = round(T / dt_out)
    grid = dt_out * np.arange(n_out + 1)
    nx = cc.nq + cc.nz
    x0 = np.ascontiguousarray(np.r_[s.q0, s.z0])

    # The reference, and two checks of it: CVODES at 1e-12 and another method (DOP853 in C) at 1e-13.
    t0 = time.perf_counter()
    ref = s.run(method="cvodes", dt=dt_out, rtol=1e-13, atol=1e-13)
    seconds = time.perf_counter() - t0
    if not ref.completed:
        raise RuntimeError(f"reference run did not reach t = {T}: {ref.event}")
    X_ref = np.c_[ref.q, ref.z]
    scale = np.maximum(1.0, np.abs(X_ref).max(axis=0))
    err = lambda x: float((np.abs(np.asarray(x, float) - X_ref[-1]) / scale).max())  # noqa: E731
    whole = lambda X: float((np.abs(np.asarray(X, float) - X_ref) / scale).max())  # noqa: E731
    looser = s.run(method="cvodes", dt=dt_out, rtol=1e-12, atol=1e-12)
    other = cc.simulate(s.q0, s.z0, dt=dt_out, method="dop853", rtol=1e-13, atol=1e-13)
    out["reference"] = {
        "method": "CasADi CVODES (BDF) rtol = atol = 1e-13 through `s.run`", "seconds": seconds,
        "dt_output": dt_out, "scale": scale.tolist(),
        "check_cvodes_1e-12": {"final": err(np.r_[looser.q[-1], looser.z[-1]]), "whole_run": whole(np.c_[looser.q, looser.z])},
        "check_dop853_1e-13": {"final": err(np.r_[other.q[-1], other.z[-1]]), "whole_run": whole(np.c_[other.q, other.z])}}
    if max(out["reference"]["check_dop853_1e-13"].values()) > 1e-9:
        raise RuntimeError(f"the reference is not verified: {out['reference']}")

    # Right-hand sides: the expanded SX closed loop called from Python (CasADi's VM), and the
    # generated C through ctypes (`<name>_rhs`, addresses prebuilt).
    full = closed_loop(s.robot, s.controller, s.trajectory).expand()
    t_s, x_s = ca.SX.sym("t"), ca.SX.sym("x", nx)
    ode = full.call([t_s, x_s, ca.SX.zeros(nx)])[0]
    vm = ca.Function("rhs", [t_s, x_s], [ode])
    c_rhs, p_address = cc.library.functions["rhs"], cc.p.ctypes.data
    count = {"f": 0}

    def rhs_vm(t, x):
        count["f"] += 1
        return np.asarray(vm(t, x)).ravel()

    def rhs_c(t, x):
        count["f"] += 1
        x, xdot = np.ascontiguousarray(x), np.empty(nx)
        c_rhs(t, x.ctypes.data, p_address, xdot.ctypes.data)
        return xdot
    ctx["rhs_vm_call"] = {"label": "one VM right-hand side from Python (`Function` call)",
                          **measure(lambda: rhs_vm(0.3, x0), cfg["n_py"], cfg["repeat"])}
    ctx["rhs_c_call"] = {"label": "one compiled right-hand side from Python (ctypes `<name>_rhs`)",
                         **measure(lambda: rhs_c(0.3, x0), cfg["n_ctypes"], cfg["repeat"])}

    # Every method as run(setting) -> (final state, states on the grid, counts), its setup outside.
    def ivp(method, rhs):
        def run(tol):
            count["f"] = 0
            sol = solve_ivp(rhs, (0.0, T), x0, method=method, rtol=tol, atol=tol, t_eval=grid)
            if sol.status != 0:
                raise RuntimeError(f"solve_ivp {method}: {sol.message}")
            return sol.y.T, {"rhs": count["f"], "jacobians": int(sol.njev), "steps": None}
        return run

    cvodes_cache = {}

    def cvodes(multistep, jit):
        def build(tol):
            key = (multistep, jit, tol)
            if key not in cvodes_cache:
                opts = {"abstol": tol, "reltol": tol, "max_num_steps": 200000, "disable_internal_warnings": True}
                if multistep == "adams":
                    opts.update(linear_multistep_method="adams", nonlinear_solver_iteration="functional")
                if jit:
                    opts.update(_jit_options())
                t_build = time.perf_counter()
                cvodes_cache[key] = ca.integrator("closed_loop", "cvodes", {"t": t_s, "x": x_s, "ode": ode}, 0.0,
                                                  grid[1:], opts)
                out["settings"].setdefault("cvodes_build_seconds", {})[f"{multistep}{' jit' * jit} {tol:g}"] = \
                    time.perf_counter() - t_build
            return cvodes_cache[key]

        def run(tol):
            F = build(tol)
            X = np.asarray(F(x0=x0)["xf"]).T
            st = F.stats()
            return np.vstack([x0, X]), {"rhs": int(st["n_call_daeF"]), "jacobians": int(st["n_call_jacF"]),
                                        "steps": int(st["nsteps"])}
        run.build = build
        return run

    XT = np.empty((n_out + 1, nx + 1))
    n_rows, t_stop, counts = ctypes.c_long(0), ctypes.c_double(0.0), (ctypes.c_long * 3)()
    f_rk4, f_dop = cc.library.functions["simulate"], cc.library.functions["simulate_adaptive"]

    def rk4(h):
        steps = round(T / h)
        status = f_rk4(mmc._ptr(x0), 0.0, h, steps, 0, 0, 0.0, round(dt_out / h), mmc._ptr(cc.p), n_out + 1,
                       mmc._ptr(XT), None, None, ctypes.byref(n_rows), ctypes.byref(t_stop), None)
        if status != 0 or n_rows.value != n_out + 1:
            raise RuntimeError(f"compiled RK4: status {status}, {n_rows.value} rows")
        return XT[:n_out + 1, :nx], {"rhs": 4 * steps, "jacobians": 0, "steps": steps}

    def dop853(tol):
        status = f_dop(mmc._ptr(x0), 0.0, dt_out, n_out, tol, tol, 1_000_000, mmc._ptr(cc.p), n_out + 1,
                       mmc._ptr(XT), None, None, ctypes.byref(n_rows), ctypes.byref(t_stop), None, counts)
        if status != 0 or n_rows.value != n_out + 1:
            raise RuntimeError(f"compiled DOP853: status {status}, {n_rows.value} rows")
        return XT[:n_out + 1, :nx], {"rhs": counts[0], "jacobians": 0, "steps": counts[1]}

    methods = {  # key: (label, run, settings tried, calibrate on: another key taking the same steps)
        "lsoda_vm": ("SciPy `solve_ivp` LSODA, VM right-hand side [baseline]", ivp("LSODA", rhs_vm), B_TOLERANCES, "lsoda_c"),
        "lsoda_c": ("SciPy `solve_ivp` LSODA, compiled right-hand side (ctypes)", ivp("LSODA", rhs_c), B_TOLERANCES, None),
        "dop853_scipy_c": ("SciPy `solve_ivp` DOP853, compiled right-hand side (ctypes)", ivp("DOP853", rhs_c),
                           B_TOLERANCES, "dop853_c"),
        "cvodes_bdf_vm": ("CasADi CVODES BDF, one call, VM right-hand side and Jacobian", cvodes("bdf", False),
                          B_TOLERANCES, None),
        "cvodes_adams_vm": ("CasADi CVODES Adams (functional iteration), one call, VM right-hand side",
                            cvodes("adams", False), B_TOLERANCES, None),
        "cvodes_bdf_jit": ("CasADi CVODES BDF, one call, compiled right-hand side and Jacobian (`jit`)",
                           cvodes("bdf", True), B_TOLERANCES, "cvodes_bdf_vm"),
        "cvodes_adams_jit": ("CasADi CVODES Adams, one call, compiled right-hand side (`jit`)", cvodes("adams", True),
                             B_TOLERANCES, "cvodes_adams_vm"),
        "rk4_c": ("compiled RK4, raw C call (`<name>_simulate`)", rk4, B_RK4_STEPS, None),
        "dop853_c": ("compiled DOP853, raw C call (`<name>_simulate_adaptive`)", dop853, B_TOLERANCES, None),
    }
    # Calibration: for every method the loosest setting whose final-state error meets each target.
    calibration: dict = {}
    for key, (label, run, tried, same_as) in methods.items():
        if same_as is not None:
            continue
        calibration[key] = []
        for setting in tried:
            X, n = run(setting)
            calibration[key].append({"setting": setting, "final_state_error": err(X[-1]), **n})
    for key, (label, run, tried, same_as) in methods.items():
        if same_as is not None:
            calibration[key] = calibration[same_as]
    out["calibration"] = calibration
    chosen = {}
    for target in cfg["b_targets"]:
        for key in methods:
            meets = [c for c in calibration[key] if c["final_state_error"] <= target]
            if meets:
                chosen[(key, target)] = meets[0]["setting"]
    # Timing: every chosen setting, all in turns (A B C A B C ...), best of rounds.
    fns = {}
    for (key, target), setting in chosen.items():
        run = methods[key][1]
        if hasattr(run, "build"):
            run.build(setting)  # construction (and JIT compiling) outside the timing
        fns[f"{key}@{target:g}"] = (lambda run=run, setting=setting: run(setting))
    slow = {k for k in fns if k.startswith(("lsoda_vm", "cvodes_adams_vm"))}
    reps = {k: cfg["repeat_ivp"] if k in slow else cfg["repeat_fast_b"] for k in fns}
    timed = measure_interleaved(fns, reps)
    for (key, target), setting in chosen.items():
        name = f"{key}@{target:g}"
        X, n = fns[name]()
        row = {"label": methods[key][0], "method": key, "target_error": target, "setting": setting,
               "setting_kind": "dt [s]" if key == "rk4_c" else "rtol = atol", **timed[name],
               "final_state_error": err(X[-1]), "whole_run_error": whole(X),
               "rhs_evaluations": n["rhs"], "jacobian_evaluations": n["jacobians"], "steps": n["steps"],
               "time_kind": "continuous"}
        rows[name] = row
    for target in cfg["b_targets"]:
        base = rows.get(f"lsoda_vm@{target:g}")
        vs_cvodes = rows.get(f"cvodes_bdf_vm@{target:g}")
        vs_lsoda_c = rows.get(f"lsoda_c@{target:g}")
        for name, row in rows.items():
            if row["target_error"] == target:
                row["speedup_vs_baseline"] = base["best_s"] / row["best_s"] if base else None
                row["speedup_vs_cvodes_vm"] = vs_cvodes["best_s"] / row["best_s"] if vs_cvodes else None
                row["speedup_vs_lsoda_c"] = vs_lsoda_c["best_s"] / row["best_s"] if vs_lsoda_c else None
                row["realtime_factor"] = T / row["best_s"]
                row["ns_per_rhs"] = row["best_s"] / row["rhs_evaluations"] * 1e9

    # Context: the whole Python entry points with their post-processing (SimulationResult), and
    # the sampled-data loop in C (the law once per 1 ms period, held: a sampled figure).
    def entry(label, fn, kind):
        def go():
            go.r = fn()
        m = measure(go, 1, cfg["repeat_full_sim"])
        r = go.r
        return {"label": label, **m, "final_state_error": err(np.r_[r.q[-1], r.z[-1]]), "time_kind": kind,
                "realtime_factor": T / m["best_s"]}
    ctx["s_run_cvodes"] = entry("`s.run()` CVODES rtol = atol = 1e-12 (40 chunks of 250 samples, checks, "
                                "post-processing; 1 ms grid)", lambda: s.run(method="cvodes"), "continuous")
    ctx["cc_simulate_rk4"] = entry("`cc.simulate` RK4 dt = 1 ms with post-processing (1 ms grid)",
                                   lambda: cc.simulate(s.q0, s.z0), "continuous")
    ctx["cc_simulate_dop853"] = entry("`cc.simulate(method='dop853', rtol=atol=1e-8)` with post-processing "
                                      "(10 ms grid)", lambda: cc.simulate(s.q0, s.z0, dt=dt_out, method="dop853"),
                                      "continuous")
    ctx["cc_simulate_sampled"] = entry("`cc.simulate(control_period=1e-3)`: law once per 1 ms, held (sampled; "
                                       "its error includes the hold's)",
                                       lambda: cc.simulate(s.q0, s.z0, control_period=1e-3), "sampled")
    return out


# --------------------------------------------------------------------------- section C

@contextlib.contextmanager
def one_cpu():
    """Pin this process (and the processes it starts) to one CPU; yields its index or None."""
    old = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    if not old:
        yield None
        return
    cpu = max(old)
    os.sched_setaffinity(0, {cpu})
    try:
        yield cpu
    finally:
        os.sched_setaffinity(0, old)


def joint_configs(robot, n: int, rng) -> np.ndarray:
    """Q (n, nq): θ1, θ3 uniform in [−π, π], θ2 uniform in [0, 0.5] m, platform pose and wheels 0."""
    i1 = robot.n_platform
    Q = np.zeros((n, robot.nq))
    Q[:, i1] = rng.uniform(-np.pi, np.pi, n)
    Q[:, i1 + 1] = rng.uniform(0.0, 0.5, n)
    Q[:, i1 + 2] = rng.uniform(-np.pi, np.pi, n)
    return Q


def closed_form_dets(Q: np.ndarray, p, i1: int) -> tuple:
    """The paper's det Φ_m = −(2/b)[(l2 + l3 cos θ3) cos θ1 + a], det Φ_r = −l3 sin θ3 (l2 + l3 cos θ3)."""
    t1, t3 = Q[:, i1], Q[:, i1 + 2]
    reach = p.l2 + p.l3 * np.cos(t3)
    return -(2.0 / p.b) * (reach * np.cos(t1) + p.a), -p.l3 * np.sin(t3) * reach


def per_config(m: dict, n: int, label: str, baseline: str | None, **extra) -> dict:
    """A ``measure`` result of one call over ``n`` configurations, with per-configuration figures."""
    return {"label": label, **m, "n": n, "per_config_best_s": m["best_s"] / n,
            "per_config_median_s": m["median_s"] / n, "configs_per_s": n / m["best_s"],
            "baseline": baseline, **extra}


_DETS_HARNESS = Template(r"""/* dets_bench.c — n margin evaluations through the C API, or the closed form by hand.
 * usage: dets_bench MODE N REPEAT, MODE in dets | margins | sigma | closed
 * prints "ns_per_config <best of REPEAT>" and "checksum <sum of det_m + det_r>". */
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "${name}_api.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* The paper's closed forms, 3 libm calls: gcc pairs sin/cos of theta3 into sincos. */
__attribute__((noinline)) void closed_form_batch(long n, const double* Q, double* dm, double* dr) {
  for (long i = 0; i < n; ++i) {
    double c1 = cos(Q[i * ${NAME}_NQ + ${i1}]), s3, c3;
    sincos(Q[i * ${NAME}_NQ + ${i3}], &s3, &c3);
    double reach = ${l2} + ${l3} * c3;
    dm[i] = -(2.0 / ${b}) * (reach * c1 + ${a});
    dr[i] = -${l3} * s3 * reach;
  }
}

int main(int argc, char** argv) {
  if (argc != 4) return 2;
  const char* mode = argv[1];
  long n = atol(argv[2]);
  int repeat = atoi(argv[3]);
  double* Q = calloc((size_t)n * ${NAME}_NQ, sizeof(double));
  double *dm = malloc(n * sizeof(double)), *dr = malloc(n * sizeof(double));
  double* sigma = malloc(n * sizeof(double));
  unsigned long long s = 88172645463325252ULL;
  double best = INFINITY, checksum = 0;
  if (!Q || !dm || !dr || !sigma) return 2;
  for (long i = 0; i < n; ++i) { /* xorshift64: theta1, theta3 uniform in [-pi, pi] */
    for (int k = ${i1}; k <= ${i3}; k += 2) {
      s ^= s << 13; s ^= s >> 7; s ^= s << 17;
      Q[i * ${NAME}_NQ + k] = M_PI * (2.0 * (double)(s >> 11) / 9007199254740992.0 - 1.0);
    }
    Q[i * ${NAME}_NQ + ${i1} + 1] = 0.2;
  }
  for (int r = 0; r < repeat; ++r) {
    double t0 = now(), t;
    if (!strcmp(mode, "dets")) {
      if (${name}_dets_batch(n, Q, dm, dr)) return 3;
    } else if (!strcmp(mode, "margins")) {
      if (${name}_margins_batch(n, Q, dm, dr, NULL, NULL)) return 3;
    } else if (!strcmp(mode, "sigma")) {
      if (${name}_margins_batch(n, Q, dm, dr, sigma, NULL)) return 3;
    } else if (!strcmp(mode, "closed")) {
      closed_form_batch(n, Q, dm, dr);
    } else {
      return 2;
    }
    t = (now() - t0) / n;
    if (t < best) best = t;
  }
  for (long i = 0; i < n; ++i) checksum += dm[i] + dr[i];
  printf("ns_per_config %.4f\nchecksum %.17g\n", best * 1e9, checksum);
  return 0;
}
""")

#: CasADi's guarded input reads, ``arg[0]? arg[0][7] : 0``.
_GUARDED_READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_HARNESS_ENTRY = {"dets": "{name}_dets_batch", "margins": "{name}_margins_batch",
                  "sigma": "{name}_margins_batch", "closed": "closed_form_batch"}


def _callgrind_counts(out_file: Path) -> tuple[int, dict, dict]:
    """(total Ir, Ir by function name, calls by callee name) of one callgrind output file."""
    total, functions = _annotate(out_file, lambda what: what.split(":")[-1])  # file dropped too
    names, calls, callee = {}, {}, None
    for line in out_file.read_text(errors="replace").splitlines():
        m = re.match(r"^(c?)fn=\((\d+)\)(?: (.+))?$", line)
        if m:
            if m.group(3):
                names[m.group(2)] = m.group(3)
            callee = names.get(m.group(2)) if m.group(1) else None
        elif line.startswith("calls=") and callee:
            calls[callee] = calls.get(callee, 0) + int(line[6:].split()[0])
            callee = None
    if total is None:
        raise RuntimeError(f"no instruction total in {out_file}")
    return total, functions, calls


def dets_harness(name: str, src_dir: str, robot, cfg, work: Path) -> dict:
    """The C margin loops outside Python: ns per configuration (pinned) and callgrind counts.

    Builds ``dets_bench`` twice with the flags of ``c_build``: from the generated sources, and with
    CasADi's guarded reads ``arg[0]? arg[0][k] : 0`` replaced by ``arg[0][k]`` (what the batch
    loops pass is never NULL), which lets gcc pair the remaining sin/cos into sincos.
    """
    p, i1 = robot.params, robot.n_platform
    d = work / "dets_bench"
    d.mkdir(parents=True, exist_ok=True)
    src = Path(src_dir)
    (d / "dets_bench.c").write_text(_DETS_HARNESS.substitute(
        name=name, NAME=name.upper(), i1=i1, i3=i1 + 2, l2=repr(p.l2), l3=repr(p.l3), a=repr(p.a), b=repr(p.b)))
    generated = (src / f"{name}.c").read_text()
    (d / f"{name}_unguarded.c").write_text(_GUARDED_READ.sub(r"arg[\1][\2]", generated))
    flags = ["-O3", "-Wall", "-Werror", "-fno-math-errno"]
    builds = {"generated": src / f"{name}.c", "unguarded_reads": d / f"{name}_unguarded.c"}
    exes = {}
    for variant, model_c in builds.items():
        exe = d / f"dets_bench_{variant}"
        res = run_cmd(["cc", *flags, f"-I{src}", "-o", exe, d / "dets_bench.c", model_c, src / f"{name}_api.c",
                       src / "mm_runtime.c", "-lm"])
        if res.returncode != 0:
            raise RuntimeError(f"building {exe.name} failed:\n{res.stderr[-3000:]}")
        exes[variant] = exe
    out = {"flags": " ".join(flags), "guarded_reads_in_generated": len(_GUARDED_READ.findall(generated)),
           "runs": {}}
    plan = [("generated", "dets"), ("unguarded_reads", "dets"), ("generated", "closed"),
            ("generated", "margins"), ("generated", "sigma")]
    have_valgrind = shutil.which("valgrind") and shutil.which("callgrind_annotate")
    ns: dict = {key: [] for key in plan}
    checksums = {}
    with one_cpu():  # wall times: every variant once per round, rounds repeated
        for _ in range(cfg["c_repeat_harness"]):
            for variant, mode in plan:
                n = cfg["c_harness_n"] // (10 if mode == "sigma" else 1)
                res = run_cmd([exes[variant], mode, n, 3])
                m = re.search(r"ns_per_config\s+(\S+)", res.stdout)
                c = re.search(r"checksum\s+(\S+)", res.stdout)
                if res.returncode != 0 or not m or not c:
                    raise RuntimeError(f"{exes[variant].name} {mode} failed: {res.stdout}{res.stderr}")
                ns[(variant, mode)].append(float(m.group(1)))
                checksums[(variant, mode)] = float(c.group(1))
    for variant, mode in plan:
        v = ns[(variant, mode)]
        run = {"variant": variant, "mode": mode, "n": cfg["c_harness_n"] // (10 if mode == "sigma" else 1),
               "best_s": min(v) * 1e-9, "median_s": statistics.median(v) * 1e-9, "all_s": [x * 1e-9 for x in v],
               "checksum": checksums[(variant, mode)]}
        if have_valgrind:
            n1, n2 = cfg["c_callgrind_n"]
            if mode == "sigma":
                n1, n2 = n1 // 4, n2 // 4
            counts = []
            for nn in (n1, n2):
                f = d / f"callgrind.{variant}.{mode}.{nn}"
                res = run_cmd(["valgrind", "--tool=callgrind", f"--callgrind-out-file={f}",
                               f"--toggle-collect={_HARNESS_ENTRY[mode].format(name=name)}",
                               exes[variant], mode, nn, 1], cwd=d)
                if res.returncode != 0:
                    raise RuntimeError(f"valgrind failed: {res.stderr[-2000:]}")
                counts.append(_callgrind_counts(f))
            dn = n2 - n1
            (t1, f1, c1), (t2, f2, c2) = counts
            per_fn = {k: (f2.get(k, 0) - f1.get(k, 0)) / dn for k in set(f1) | set(f2)}
            per_fn = {k: round(v, 2) for k, v in sorted(per_fn.items(), key=lambda kv: -kv[1]) if abs(v) >= 0.5}
            calls = {k: (c2.get(k, 0) - c1.get(k, 0)) / dn for k in set(c1) | set(c2)}
            libm_calls = {k: v for k, v in sorted(calls.items()) if re.search(r"sin|cos", k) and v >= 0.5}
            libm = sum(v for k, v in per_fn.items() if re.search(r"sin|cos", k) and not k.startswith(name))
            run.update({"callgrind_n": [n1, n2], "instructions_per_config": (t2 - t1) / dn,
                        "libm_instructions_per_config": libm, "libm_calls_per_config": libm_calls,
                        "per_function": per_fn})
        out["runs"][f"{variant}/{mode}"] = run
    runs = out["runs"]
    out["closed_vs_generated_checksum_rel_diff"] = (
        abs(runs["generated/closed"]["checksum"] - runs["generated/dets"]["checksum"])
        / max(1.0, abs(runs["generated/dets"]["checksum"])))
    return out


def measure_interleaved(fns: dict, repeat, warmup: int = 1) -> dict:
    """``measure`` (one call per repeat) of several functions in turns, A B C A B C …, so that a load
    that comes and goes on this shared machine hits them alike. ``repeat``: int or per-key dict."""
    reps = repeat if isinstance(repeat, dict) else dict.fromkeys(fns, repeat)
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict = {k: [] for k in fns}
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(max(reps.values())):
            for k, fn in fns.items():
                if r < reps[k]:
                    start = time.perf_counter()
                    fn()
                    times[k].append(time.perf_counter() - start)
    finally:
        if was_enabled:
            gc.enable()
    return {k: {"best_s": min(v), "median_s": statistics.median(v), "repeats": reps[k], "number": 1, "all_s": v}
            for k, v in times.items()}


def _busy_cpu_s() -> float | None:
    """CPU seconds spent by all processes of the machine so far (/proc/stat, all CPUs)."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
    except OSError:
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = (int(x) for x in fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def _own_cpu_s() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


@contextlib.contextmanager
def others_cpu(record: dict, key: str):
    """Record in ``record[key]`` the wall time of the block and the CPU seconds that *other*
    processes used meanwhile (machine busy time minus this process and its waited children)."""
    busy, own, wall = _busy_cpu_s(), _own_cpu_s(), time.perf_counter()
    try:
        yield
    finally:
        now_busy = _busy_cpu_s()
        other = None if busy is None or now_busy is None else max(0.0, (now_busy - busy) - (_own_cpu_s() - own))
        record[key] = {"wall_s": time.perf_counter() - wall, "other_processes_cpu_s": other}


def quiet(busy: dict, block: str, fn, attempts: int, max_other_cores: float):
    """``fn()`` (a measurement), repeated while other processes used more than ``max_other_cores``
    of a core meanwhile, at most ``attempts`` times; returns the quietest attempt's result and
    records its contention (and every attempt's) in ``busy[block]``."""
    tries = []
    for attempt in range(attempts):
        if attempt:
            time.sleep(1.0)
        rec: dict = {}
        with others_cpu(rec, block):
            result = fn()
        tries.append((rec[block], result))
        other = rec[block]["other_processes_cpu_s"]
        if other is None or other <= max_other_cores * rec[block]["wall_s"]:
            break
    info, result = min(tries, key=lambda tr: (tr[0]["other_processes_cpu_s"] or 0.0) / tr[0]["wall_s"])
    busy[block] = {**info, "attempts": len(tries), "all_attempts": [tr[0] for tr in tries]}
    return result


def _minflt() -> int:
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def section_c(s, cc, cfg, src_dir: str | None, work: Path) -> dict:
    import mm_casadi.compiled as mmc
    from concurrent.futures import ThreadPoolExecutor
    from mm_casadi.regularity import DEFAULT_CHUNK_SIZE, sweep_joint_space
    out: dict = {"rows": {}, "context": {}, "checks": {}, "contention": {}}
    rows, ctx, chk, busy = out["rows"], out["context"], out["checks"], out["contention"]
    robot, p = s.robot, s.robot.params
    i1 = robot.n_platform
    out["loadavg_at_start"] = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else None
    rng = np.random.default_rng(2024)
    # This machine is shared: a block measured while others used > c_max_other_cores is measured again.
    retry = lambda block, fn: quiet(busy, block, fn, cfg["c_attempts"], cfg["c_max_other_cores"])  # noqa: E731

    # One block of configurations; every N below is a prefix of it (C-contiguous, no copy).
    t0 = time.perf_counter()
    n_max = max(*cfg["c_linear_n"], cfg["c_n"], cfg["c_thread_n"])
    Q_all = joint_configs(robot, n_max, rng)
    out["setup_seconds"] = time.perf_counter() - t0
    N, Ns = cfg["c_n"], cfg["c_sigma_n"]
    Q, Qs = Q_all[:N], Q_all[:Ns]

    # Checks, once: compiled determinants against the closed forms, from both C graphs.
    dm, dr = closed_form_dets(Q, p, i1)
    d = cc.margins_batch(Q, sigma_min=False)
    full = cc.margins_batch(Qs)
    chk["dets_graph_max_abs_diff"] = {"det_Phi_m": float(np.abs(d["det_Phi_m"] - dm).max()),
                                      "det_Phi_r": float(np.abs(d["det_Phi_r"] - dr).max()), "n": N}
    chk["margins_graph_max_abs_diff"] = {"det_Phi_m": float(np.abs(full["det_Phi_m"] - dm[:Ns]).max()),
                                         "det_Phi_r": float(np.abs(full["det_Phi_r"] - dr[:Ns]).max()), "n": Ns}
    del d, full, dm, dr

    f_dets = cc.library.functions["dets_batch"]
    rep = cfg["c_repeat"]
    with one_cpu() as cpu:
        out["pinned_cpu"] = cpu
        # C1 / C2: determinants on N configurations, one core, measured in turns.
        dm_buf, dr_buf = np.empty(N), np.empty(N)
        raw_args = (N, mmc._ptr(Q), mmc._ptr(dm_buf), mmc._ptr(dr_buf))
        m = retry("C1-C2", lambda: measure_interleaved({"C1": lambda: closed_form_dets(Q, p, i1),
                                                         "C2": lambda: cc.margins_batch(Q, sigma_min=False),
                                                         "C2_raw": lambda: f_dets(*raw_args),
                                                         "C2_isfinite": lambda: np.all(np.isfinite(Q))}, rep))
        rows["C1"] = per_config(m["C1"], N, "NumPy closed form of both determinants [baseline C1–C2, C4]", None)
        rows["C2"] = per_config(m["C2"], N, "`cc.margins_batch(Q, sigma_min=False)` (`<name>_dets` graph)", "C1")
        ctx["C2_raw"] = per_config(m["C2_raw"], N, "`dets_batch` raw ctypes call (no validation, outputs preallocated)",
                                   "C1")
        ctx["C2_isfinite"] = per_config(m["C2_isfinite"], N,
                                        "`np.all(np.isfinite(Q))` (the finiteness part of `as_batch`)", "C1")
        del dm_buf, dr_buf

        # C3: σ_min(Φ) on Ns configurations.
        Phi = cc.margins_batch(Qs, sigma_min=False, with_Phi=True)["Phi"]
        svd = lambda: np.linalg.svd(Phi, compute_uv=False)[:, -1]  # noqa: E731
        evaluator = s.controller.outputs.margins_evaluator
        m = retry("C3", lambda: measure_interleaved(
            {"C3a": svd, "C3b": lambda: cc.margins_batch(Qs),
             "C3_phi": lambda: cc.margins_batch(Qs, sigma_min=False, with_Phi=True),
             "C3_casadi": lambda: evaluator(Qs)},
            {"C3a": rep, "C3b": rep, "C3_phi": rep, "C3_casadi": cfg["c_repeat_casadi"]}))
        rows["C3a"] = per_config(m["C3a"], Ns, "NumPy batched `np.linalg.svd(Phi, compute_uv=False)[:, -1]` "
                                 "[baseline C3]", None)
        rows["C3b"] = per_config(m["C3b"], Ns, "`cc.margins_batch(Q)`: dets, Φ and σ_min by one-sided Jacobi in C",
                                 "C3a")
        ctx["C3_phi"] = per_config(m["C3_phi"], Ns, "`cc.margins_batch(Q, sigma_min=False, with_Phi=True)` "
                                   "(the Φ graph, no SVD)", "C3a")
        ctx["C3_casadi"] = per_config(m["C3_casadi"], Ns, "default `OutputMap.margins_evaluator` "
                                      "(CasADi map + NumPy SVD)", "C3a")
        s_np, s_c = svd(), cc.margins_batch(Qs)["sigma_min"]
        chk["sigma_min_c_vs_numpy"] = {"max_abs_diff": float(np.abs(s_c - s_np).max()),
                                       "max_rel_diff": float((np.abs(s_c - s_np) / s_np).max()),
                                       "min_sigma": float(s_np.min()), "n": Ns}
        del Phi, s_np, s_c

        # C4: linearity in N: the whole margins_batch call (it allocates its outputs) and the raw
        # call into preallocated outputs, all sizes in turns; minor page faults per call beside.
        fns, reps, sizes, faults = {}, {}, {}, {}
        for key, n, r in zip("abcdef", cfg["c_linear_n"], cfg["c_repeat_linear"]):
            Qn = Q_all[:n]
            dmn, drn = np.empty(n), np.empty(n)
            dmn.fill(0.0), drn.fill(0.0)
            args = (n, mmc._ptr(Qn), mmc._ptr(dmn), mmc._ptr(drn), dmn, drn)  # arrays kept alive by the tuple
            fns[f"C4{key}"] = (lambda Qn=Qn: cc.margins_batch(Qn, sigma_min=False))
            fns[f"C4{key}_raw"] = (lambda a=args: f_dets(*a[:4]))
            fns[f"C4{key}_isfinite"] = (lambda Qn=Qn: np.all(np.isfinite(Qn)))
            reps[f"C4{key}"] = reps[f"C4{key}_raw"] = reps[f"C4{key}_isfinite"] = r
            sizes[key] = n
        m = retry("C4", lambda: measure_interleaved(fns, reps))
        for key, fn in fns.items():
            before = _minflt()
            fn()
            faults[key] = _minflt() - before
        for key, n in sizes.items():
            k = f"C4{key}"
            rows[k] = per_config(m[k], n, f"`cc.margins_batch(Q, sigma_min=False)`, N = {n:.0e}", "C1",
                                 raw_per_config_best_s=m[k + "_raw"]["best_s"] / n,
                                 raw_per_config_median_s=m[k + "_raw"]["median_s"] / n,
                                 isfinite_per_config_best_s=m[k + "_isfinite"]["best_s"] / n,
                                 minor_page_faults_per_call=faults[k], raw_minor_page_faults_per_call=faults[k + "_raw"])
        del fns
    lin = [rows[f"C4{k}"] for k in sizes]
    out["linearity"] = {"n_small": lin[0]["n"], "n_large": lin[-1]["n"],
                        "per_config_ratio": lin[-1]["per_config_best_s"] / lin[0]["per_config_best_s"],
                        "per_config_ratio_median": lin[-1]["per_config_median_s"] / lin[0]["per_config_median_s"],
                        "raw_per_config_ratio": lin[-1]["raw_per_config_best_s"] / lin[0]["raw_per_config_best_s"]}

    # C5: threads (not pinned). Chunks of one block on a ThreadPoolExecutor; ctypes drops the GIL.
    Qt = Q_all[:cfg["c_thread_n"]]
    chunks = np.array_split(Qt, cfg["c_thread_chunks"])
    fn = lambda c: cc.margins_batch(c, sigma_min=False)  # noqa: E731
    with ThreadPoolExecutor(1) as ex1, ThreadPoolExecutor(2) as ex2:
        m = retry("C5 threads", lambda: measure_interleaved({"C5a": lambda: list(ex1.map(fn, chunks)),
                                                              "C5b": lambda: list(ex2.map(fn, chunks))},
                                                             cfg["c_repeat_threads"]))
    for key, k in (("C5a", 1), ("C5b", 2)):
        rows[key] = per_config(m[key], len(Qt), f"dets, {len(chunks)} chunks of {len(chunks[0]):,} on "
                               f"`ThreadPoolExecutor({k})`" + (" [baseline C5a–b]" if k == 1 else ""),
                               None if k == 1 else "C5a", threads=k)
    out["threads_speedup"] = rows["C5a"]["best_s"] / rows["C5b"]["best_s"]

    # C5 sweep: sweep_joint_space on a G×G grid, default (CasADi + NumPy) vs compiled evaluator.
    G = cfg["c_sweep_grid"]
    axis = np.linspace(-np.pi, np.pi, G)
    outputs = s.controller.outputs
    compiled = lambda Qc: cc.margins_batch(Qc)  # noqa: E731
    results = {}
    plan = {"C5c": ("default", None, 1), "C5d": ("default", None, 2),
            "C5e": ("compiled", compiled, 1), "C5f": ("compiled", compiled, 2)}
    with ThreadPoolExecutor(1) as ex1, ThreadPoolExecutor(2) as ex2:
        def sweep(name, evaluator, k):
            def go():
                results[name] = sweep_joint_space(outputs, {"theta1": axis, "theta3": axis}, executor=ex1 if k == 1 else ex2,
                                                  margins=evaluator)
            return go
        m = retry("C5 sweep", lambda: measure_interleaved(
            {key: sweep(*v) for key, v in plan.items()},
            {"C5c": cfg["c_repeat_sweep_default"], "C5d": cfg["c_repeat_sweep_default"],
             "C5e": cfg["c_repeat_sweep_compiled"], "C5f": cfg["c_repeat_sweep_compiled"]}, warmup=0))
    for key, (name, evaluator, k) in plan.items():
        what = ("default evaluator (`OutputMap.margins_evaluator`)" if evaluator is None
                else "compiled `margins=lambda Q: cc.margins_batch(Q)`")
        rows[key] = per_config(m[key], G * G, f"`sweep_joint_space` {G}×{G}, {what}, {k} thread{'s' * (k > 1)}, "
                               f"chunk_size {DEFAULT_CHUNK_SIZE}" + (" [baseline C5c–f]" if key == "C5c" else ""),
                               None if key == "C5c" else "C5c", threads=k)
    out["sweep_threads_speedup"] = {"default": rows["C5c"]["best_s"] / rows["C5d"]["best_s"],
                                    "compiled": rows["C5e"]["best_s"] / rows["C5f"]["best_s"]}
    a, b = results["default"], results["compiled"]
    chk["sweep_compiled_vs_default"] = {
        "det_Phi_m_max_abs_diff": float(np.nanmax(np.abs(a.det_Phi_m - b.det_Phi_m))),
        "det_Phi_r_max_abs_diff": float(np.nanmax(np.abs(a.det_Phi_r - b.det_Phi_r))),
        "sigma_min_max_abs_diff": float(np.nanmax(np.abs(a.sigma_min - b.sigma_min))),
        "fraction_regular": [a.fraction_regular, b.fraction_regular]}
    del results, a, b, Q_all, Q, Qs, Qt, chunks

    all_rows = {**rows, **ctx}
    for dct in all_rows.values():  # per configuration, so rows of different N compare (C4 vs C1)
        base = all_rows[dct["baseline"]] if dct["baseline"] else dct
        dct["speedup_vs_baseline"] = base["per_config_best_s"] / dct["per_config_best_s"]

    # C6: the C loops without Python (standalone harness, callgrind).
    if src_dir is not None:
        with others_cpu(busy, "C6"):
            out["harness"] = dets_harness(cc.name, src_dir, robot, cfg, work)
    else:
        out["harness"] = None
    return out


# --------------------------------------------------------------------------- targets, report

def targets(res: dict) -> list:
    out = []
    A, B = res.get("A") or {}, res.get("B") or {}
    rows = A.get("rows", {})

    def add(name, measured, threshold, ok, note=""):
        out.append({"target": name, "measured": measured, "threshold": threshold,
                    "pass": None if ok is None else bool(ok), "note": note})

    if "A2" in rows:
        v = rows["A2"]["best_s"] * 1e9
        pin = (A.get("context") or {}).get("pin_rnea")
        note = (f"{rows['A2']['speedup_vs_baseline']:.3g}× the CasADi Function; ctypes path "
                f"{fmt_time(A['context']['torque_ctypes']['best_s'])}")
        note += f"; plain-C law {fmt_time(rows['A4']['best_s'])}" if "A4" in rows else ""
        note += f"; `pin.rnea` from Python {fmt_time(pin['best_s'])}" if pin else "; Pinocchio not installed"
        add("one `cc.torque` call ≤ 300 ns (a whole law from Python cheaper than one `pin.rnea`)", v,
            TARGETS["torque_call_ns"], v <= TARGETS["torque_call_ns"], note)
    if "A3" in rows:
        v = rows["A3"]["evals_per_s"]
        add("torque_batch ≥ 20 M rows/s on one core", v, TARGETS["batch_evals_per_s"], v >= TARGETS["batch_evals_per_s"],
            f"{rows['A3']['speedup_vs_map']:.3g}× CasADi's `law.map(N)`" + (
                f"; the plain-C law alone {fmt_time(rows['A4']['best_s'])} per row = "
                f"{1 / rows['A4']['best_s'] / 1e6:.3g} M/s: the floor of one law per row" if "A4" in rows else ""))
        v = A["batch_threads_speedup"]
        add("torque_batch on two threads ≥ 1.8× one", v, TARGETS["batch_threads_speedup"],
            v >= TARGETS["batch_threads_speedup"], f"load average at the start {' '.join(res['machine']['loadavg_at_start'] or [])}")
    cg, shipped = A.get("callgrind"), A.get("callgrind_shipped")
    if A:
        v = None if cg is None else cg["instructions_law_function_plus_libm"]
        add("≤ 1,000 instructions per law evaluation (callgrind)", v, TARGETS["instructions_per_law"],
            None if v is None else v <= TARGETS["instructions_per_law"],
            "valgrind not installed or C example not built" if v is None else
            f"generated `<name>_law` + libm, one state per call; the whole checked API call `<name>_control` "
            f"(shipped LTO build, incl. the bench loop): {shipped['instructions_per_law']:,.0f}" + (
                f"; `law_batch`, four states per call, whole loop with its checks: "
                f"{A['batch_harness']['runs']['law, four per call']['instructions_per_row']:,.0f} per state"
                if (A.get("batch_harness") or {}).get("runs", {}).get("law, four per call", {}).get("instructions_per_row")
                else ""))
    C = res.get("C") or {}
    crows = C.get("rows", {})

    def busy(block):  # how much else ran on the machine meanwhile
        v = (C.get("contention") or {}).get(block)
        return f"; other processes {_cpu_text(v)}" if v else ""

    if "C2" in crows:
        r = crows["C2"]
        add("compiled determinant margins ≥ 20 M configurations/s on one core", r["configs_per_s"],
            TARGETS["dets_configs_per_s"], r["configs_per_s"] >= TARGETS["dets_configs_per_s"],
            f"raw `dets_batch` call {C['context']['C2_raw']['configs_per_s'] / 1e6:.3g} M/s" + busy("C1-C2"))
        add("compiled determinant margins ≥ 2× the NumPy closed form", r["speedup_vs_baseline"],
            TARGETS["dets_vs_numpy_closed_form"], r["speedup_vs_baseline"] >= TARGETS["dets_vs_numpy_closed_form"],
            f"raw call {C['context']['C2_raw']['speedup_vs_baseline']:.3g}×" + busy("C1-C2"))
    if "C3b" in crows:
        v = crows["C3b"]["speedup_vs_baseline"]
        add("σ_min margins ≥ 5× faster than NumPy's batched SVD", v, TARGETS["sigma_min_speedup_vs_numpy_svd"],
            v >= TARGETS["sigma_min_speedup_vs_numpy_svd"],
            f"C includes evaluating dets and Φ; max |Δσ_min| {C['checks']['sigma_min_c_vs_numpy']['max_abs_diff']:.1e}"
            + busy("C3"))
    if C.get("linearity"):
        lin = C["linearity"]
        add(f"cost linear in N: per-config time at N = {lin['n_large']:.0e} ≤ 1.3× that at {lin['n_small']:.0e}",
            lin["per_config_ratio"], TARGETS["linearity_max_ratio"], lin["per_config_ratio"] <= TARGETS["linearity_max_ratio"],
            f"median {lin['per_config_ratio_median']:.3g}, raw call {lin['raw_per_config_ratio']:.3g}" + busy("C4"))
    if "threads_speedup" in C:
        v = C["threads_speedup"]
        sw = C.get("sweep_threads_speedup") or {}
        add("two threads ≥ 1.8× one (dets chunks on a ThreadPoolExecutor)", v, TARGETS["threads_speedup"],
            v >= TARGETS["threads_speedup"],
            "sweep_joint_space: " + ", ".join(f"{k} {x:.3g}×" for k, x in sw.items()) + busy("C5 threads")
            + busy("C5 sweep").replace("other processes", "during the sweeps, other processes"))
    if C.get("checks"):
        g = C["checks"]["dets_graph_max_abs_diff"]
        v = max(g["det_Phi_m"], g["det_Phi_r"])
        add("compiled determinants agree with the closed forms to 1e-12", v, TARGETS["dets_agreement"],
            v <= TARGETS["dets_agreement"], f"N = {g['n']:,}; Φ graph of margins_batch: "
            f"{max(C['checks']['margins_graph_max_abs_diff'][k] for k in ('det_Phi_m', 'det_Phi_r')):.1e}")
    brows = B.get("rows", {})
    dop, cv, lc = (brows.get(f"{k}@1e-08") for k in ("dop853_c", "cvodes_bdf_vm", "lsoda_c"))
    if dop and cv and lc:
        rk4 = brows.get("rk4_c@1e-08") or dop  # RK4 in C: nothing but right-hand sides, 4 per step
        floor = dop["rhs_evaluations"] * rk4["ns_per_rhs"] * 1e-9
        note = (f"DOP853 needs {dop['rhs_evaluations']:,} right-hand sides here, at {rk4['ns_per_rhs']:.0f} ns each "
                f"(law + forward dynamics + trajectory, as RK4 in C costs them): floor {fmt_time(floor)}")
        v = dop["speedup_vs_cvodes_vm"]
        add("compiled adaptive ≥ 10× one CVODES call (VM) at error 1e-8", v, TARGETS["adaptive_vs_cvodes_vm"],
            v >= TARGETS["adaptive_vs_cvodes_vm"], f"{fmt_time(dop['best_s'])} vs {fmt_time(cv['best_s'])}; " + note)
        v = dop["speedup_vs_lsoda_c"]
        add("compiled adaptive ≥ 8× LSODA with the compiled right-hand side at error 1e-8", v,
            TARGETS["adaptive_vs_lsoda_c"], v >= TARGETS["adaptive_vs_lsoda_c"],
            f"{fmt_time(dop['best_s'])} vs {fmt_time(lc['best_s'])}")
        add("compiled adaptive ≥ 1000× real time", dop["realtime_factor"], TARGETS["compiled_realtime_factor"],
            dop["realtime_factor"] >= TARGETS["compiled_realtime_factor"])
    return out


def fmt_time(s: float) -> str:
    if s is None:
        return "–"
    for unit, k in (("s", 1), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= k:
            return f"{s / k:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def fmt_num(v: float) -> str:
    if v is None:
        return "–"
    if v >= 1e6:
        return f"{v / 1e6:.3g} M"
    if v >= 1e3:
        return f"{v / 1e3:.3g} k"
    return f"{v:.3g}"


def _cpu_text(v: dict) -> str:
    other = v.get("other_processes_cpu_s")
    tries = v.get("attempts", 1)
    return (f"{'?' if other is None else f'{other:.2f}'} s in {v['wall_s']:.2f} s"
            + (f" (quietest of {tries} attempts)" if tries > 1 else ""))


def markdown(res: dict) -> str:
    mi = res["machine"]
    L = [f"# mm_casadi benchmarks ({'quick' if res['config']['quick'] else 'full'} run)", "",
         f"- date (UTC): {mi['date_utc']}; run time {res['run_seconds']:.1f} s ("
         + ", ".join(f"{k[8]} {v:.1f} s" for k, v in res.get("setup", {}).items() if k.startswith("section_")) + ")",
         f"- CPU: {mi['cpu_model']}; cores online {mi['cores_online']}, usable {mi['cores_usable']}; "
         f"load average at start {' '.join(mi['loadavg_at_start'] or [])}",
         f"- Python {mi['python']}, CasADi {mi['casadi']}, NumPy {mi['numpy']}, SciPy {mi['scipy']}; "
         f"compiler: {mi['compiler']}; {mi['valgrind'] or 'valgrind not installed'}",
         f"- git {mi['git_commit']}" + (f" with uncommitted changes in {', '.join(mi['git_dirty_files'])}"
                                        if mi.get("git_dirty_files") else ""), ""]
    c = res.get("c_sources")
    if c:
        L.append(f"- plain-C example built from **{c['source']}** sources ({c['src_dir']}); committed "
                 f"`codegen/` {'matches' if c['committed_codegen_current'] else 'DIFFERS from'} freshly "
                 f"generated code" + ("" if c["committed_codegen_current"] else
                                      f" ({', '.join(c['committed_files_differing'])})"))
        L.append("")
    A = res.get("A")
    L += ["## A. One evaluation of the law", ""]
    if A:
        L += ["Single calls against A1 (one call of the CasADi Function from Python); batches (A3*) per row "
              "against CasADi's own batch, `law.map(N)` (A3a).", "",
              "| | measurement | best | median | evals/s | × baseline |", "|---|---|---:|---:|---:|---:|"]
        for key, d in list(A["rows"].items()) + [(k, v) for k, v in A["context"].items()]:
            tag = key if key in A["rows"] else "ctx"
            ratio = (f"{d['speedup_vs_map']:.3g}× map" if "speedup_vs_map" in d
                     else f"{d['speedup_vs_baseline']:.3g}×")
            L.append(f"| {tag} | {d['label']} | {fmt_time(d['best_s'])} | {fmt_time(d['median_s'])} | "
                     f"{fmt_num(d['evals_per_s'])} | {ratio} |")
        cg, shipped = A.get("callgrind"), A.get("callgrind_shipped")
        L.append("")
        if cg:
            L.append(f"A5 — instructions per law evaluation (callgrind, `example --bench N` for N = "
                     f"{cg['n'][0]:,} and {cg['n'][1]:,}, difference / ΔN): generated law + libm "
                     f"**{cg['instructions_law_function_plus_libm']:,.0f}**; the whole loop iteration "
                     f"{cg['instructions_per_law']:,.0f} built without LTO (split below), "
                     f"{shipped['instructions_per_law']:,.0f} as shipped (`-flto`: law inlined into the "
                     f"checked API call, every sin/cos pair merged into sincos); startup removed")
            free = A.get("callgrind_unguarded")
            if free:
                split = ", ".join(f"{g.split(' (')[0]} {v:,.0f}" for g, v in free["per_group"].items())
                L[-1] += (f"; without CasADi's guarded reads (`arg[i]? arg[i][k] : 0` → `arg[i][k]`, no LTO): "
                          f"law + libm **{free['instructions_law_function_plus_libm']:,.0f}** ({split})")
            native = A.get("callgrind_native")
            if native:
                L[-1] += (f"; with `-mavx2 -mfma` (not the shipped flags: a library must run on "
                          f"other CPUs) law + libm **{native['instructions_law_function_plus_libm']:,.0f}**")
            parametric = A.get("callgrind_parametric")
            if parametric:
                L[-1] += (f"; the parametric build (payload and link masses in `p`): "
                          f"{parametric['instructions_per_law']:,.0f} as shipped")
            L += ["", "| group | instructions / eval |", "|---|---:|"]
            L += [f"| {g} | {v:,.0f} |" for g, v in cg["per_group"].items()]
            L += ["", "| function (callgrind_annotate) | instructions / eval |", "|---|---:|"]
            L += [f"| `{fn}` | {v:,.0f} |" for fn, v in list(cg["per_function"].items())[:10]]
        else:
            L.append("A5 — instructions per law evaluation: not measured (valgrind missing or example not built)")
        bh = A.get("batch_harness")
        if bh:
            L += ["", f"A6 — the batch loops in plain C (`{bh['flags']}`, pinned; callgrind, difference of two N): "
                  "four states per call (AVX2, the law bitwise as one call computes it, the determinants with "
                  "libmvec's sin/cos) and scalar.", "",
                  "| loop | ns/row best | median | rows/s | instructions/row |", "|---|---:|---:|---:|---:|"]
            for key, r in bh["runs"].items():
                ipr = r.get("instructions_per_row")
                L.append(f"| {key} | {r['best_s'] * 1e9:.3g} | {r['median_s'] * 1e9:.3g} | {fmt_num(1 / r['best_s'])} | "
                         f"{'–' if ipr is None else f'{ipr:,.0f}'} |")
        pin = A.get("pinocchio") or {}
        L += ["", (f"Pinocchio {pin['version']} peer: the paper's robot as an {pin['nv']}-DoF tree (`benchmarks/"
                   f"pinocchio_peer.py`), its CRBA mass matrix equal to the package's M(q) to "
                   f"{pin['mass_matrix_vs_model_max_abs_diff']:.1e}; `rnea`/`crba` compute unconstrained inverse "
                   "dynamics / the mass matrix only, the law does kinematics, Φ, Φ̇z, the reduced dynamics and "
                   "the inverse of B* besides." if pin.get("available") else
                   f"Pinocchio peer skipped: {pin.get('note')}")]
        ops = A["law_ops"]
        L += ["", f"Law SX operations after cse: {ops['total']} ("
              + ", ".join(f"{k} {v}" for k, v in ops["by_op"].items()) + ")",
              f"Parity: |torque − law| ≤ {A['parity_max_abs_diff_torque_vs_law']:.1e}, "
              f"|torque_batch − law| ≤ {A['parity_max_abs_diff_batch_vs_law']:.1e}", ""]
    else:
        L += [f"failed: {res['errors']['A']}" if 'A' in res["errors"] else "not run (`--sections`)", ""]
    B = res.get("B")
    L += ["## B. The paper's 10 s closed loop at equal accuracy", ""]
    if B:
        ref = B["reference"]
        c12, d13 = ref["check_cvodes_1e-12"], ref["check_dop853_1e-13"]
        L += ["Same work on every side: from x0, the states on the 10 ms grid (1,001 samples); setup (graph "
              "construction, JIT compiling, library build) and post-processing outside the timing. All rows "
              "are **continuous time** (the law at every right-hand side); the sampled-data loop is a "
              "context row. Error = max over the 13 states of |x_i(10 s) − x_ref,i| / max(1, max_t |x_ref,i|) "
              "(the wheel angles reach ~250 rad); the reference is " + ref["method"] + f" ({ref['seconds']:.2f} s), "
              f"verified: CVODES at 1e-12 differs by {c12['final']:.1e} (final) / {c12['whole_run']:.1e} (whole run), "
              f"DOP853 in C at 1e-13 by {d13['final']:.1e} / {d13['whole_run']:.1e}. Each method runs at the "
              "loosest setting (of a fixed list, `B_TOLERANCES`, `B_RK4_STEPS`) whose error meets the target; "
              "rows are timed in turns, best of rounds. RHS = right-hand-side evaluations (for LSODA they "
              "include its finite-difference Jacobians), Jac = Jacobian evaluations.", "",
              "| target | method | setting | best | median | error | whole run | RHS | Jac | steps | ns/RHS | "
              "× LSODA VM | × CVODES VM |", "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for d in sorted(B["rows"].values(), key=lambda d: (d["target_error"], -d["best_s"])):
            x = lambda v: "–" if v is None else f"{v:.3g}×"  # noqa: E731
            L.append(f"| {d['target_error']:g} | {d['label']} | {d['setting_kind']} {d['setting']:.3g} | "
                     f"{fmt_time(d['best_s'])} | {fmt_time(d['median_s'])} | {d['final_state_error']:.1e} | "
                     f"{d['whole_run_error']:.1e} | {d['rhs_evaluations']:,} | {d['jacobian_evaluations']:,} | "
                     f"{'–' if d['steps'] is None else format(d['steps'], ',')} | {d['ns_per_rhs']:,.0f} | "
                     f"{x(d['speedup_vs_baseline'])} | {x(d['speedup_vs_cvodes_vm'])} |")
        L += ["", "| context | best | median | error | × real time |", "|---|---:|---:|---:|---:|"]
        for d in B["context"].values():
            if "final_state_error" in d:
                L.append(f"| {d['label']} ({d['time_kind']}) | {fmt_time(d['best_s'])} | {fmt_time(d['median_s'])} | "
                         f"{d['final_state_error']:.1e} | {d['realtime_factor']:,.0f}× |")
            else:
                L.append(f"| {d['label']} | {fmt_time(d['best_s'])} | {fmt_time(d['median_s'])} | | |")
        L.append("")
    else:
        L += [f"failed: {res['errors']['B']}" if 'B' in res["errors"] else "not run (`--sections`)", ""]
    C = res.get("C")
    L += ["## C. Workspace regularity sweep throughput", ""]
    if C:
        L += [f"Q (N, 8): θ1, θ3 uniform in [−π, π], θ2 in [0, 0.5] m, platform pose zero. C1–C4 pinned to "
              f"CPU {C['pinned_cpu']}; C5 unpinned. Load average at the start of C: "
              f"{' '.join(C['loadavg_at_start'] or [])}. Best and median of whole calls; ns/config and "
              f"configs/s from the best; × baseline per configuration against the row named.", "",
              "| | measurement | N | best | median | ns/config | configs/s | × baseline |",
              "|---|---|---:|---:|---:|---:|---:|---:|"]
        for key, d in list(C["rows"].items()) + list(C["context"].items()):
            tag = key if key in C["rows"] else "ctx"
            vs = "baseline" if not d["baseline"] else f"{d['speedup_vs_baseline']:.3g}× {d['baseline']}"
            L.append(f"| {tag} | {d['label']} | {d['n']:,} | {fmt_time(d['best_s'])} | {fmt_time(d['median_s'])} | "
                     f"{d['per_config_best_s'] * 1e9:.3g} | {fmt_num(d['configs_per_s'])} | {vs} |")
        lin, chk = C["linearity"], C["checks"]
        c4 = [d for k, d in C["rows"].items() if k.startswith("C4")]
        L += ["", f"C4 — per-configuration time, N = {lin['n_large']:.0e} over N = {lin['n_small']:.0e}: "
              f"**{lin['per_config_ratio']:.3g}** (median {lin['per_config_ratio_median']:.3g}); raw call with "
              f"outputs preallocated {lin['raw_per_config_ratio']:.3g} ("
              + ", ".join(f"{d['n']:.0e}: {d['raw_per_config_best_s'] * 1e9:.3g} ns" for d in c4) + "); its "
              "validation `np.all(np.isfinite(Q))` " + ", ".join(
                  f"{d['n']:.0e}: {d['isfinite_per_config_best_s'] * 1e9:.3g} ns" for d in c4) + "; minor page "
              "faults per `margins_batch` call (fresh outputs) " + ", ".join(
                  f"{d['n']:.0e}: {d['minor_page_faults_per_call']:,}" for d in c4)
              + f" (raw call: {', '.join(str(d['raw_minor_page_faults_per_call']) for d in c4)})",
              f"C5 — two threads over one: **{C['threads_speedup']:.3g}×** (dets chunks); `sweep_joint_space`: "
              + ", ".join(f"{k} {v:.3g}×" for k, v in C["sweep_threads_speedup"].items())
              + f"; compiled sweep over default: {C['rows']['C5e']['speedup_vs_baseline']:.3g}× (1 thread), "
              f"{C['rows']['C5c']['best_s'] / C['rows']['C5f']['best_s']:.3g}× (2 threads)",
              f"Checks — |dets − closed form|: `<name>_dets` graph {chk['dets_graph_max_abs_diff']['det_Phi_m']:.1e} / "
              f"{chk['dets_graph_max_abs_diff']['det_Phi_r']:.1e} (N = {chk['dets_graph_max_abs_diff']['n']:,}), "
              f"Φ graph {chk['margins_graph_max_abs_diff']['det_Phi_m']:.1e} / {chk['margins_graph_max_abs_diff']['det_Phi_r']:.1e}; "
              f"σ_min C Jacobi vs NumPy SVD max abs {chk['sigma_min_c_vs_numpy']['max_abs_diff']:.1e}, max rel "
              f"{chk['sigma_min_c_vs_numpy']['max_rel_diff']:.1e} (smallest σ_min {chk['sigma_min_c_vs_numpy']['min_sigma']:.1e}); "
              f"sweep compiled vs default max abs: det_Phi_m {chk['sweep_compiled_vs_default']['det_Phi_m_max_abs_diff']:.1e}, "
              f"det_Phi_r {chk['sweep_compiled_vs_default']['det_Phi_r_max_abs_diff']:.1e}, "
              f"sigma_min {chk['sweep_compiled_vs_default']['sigma_min_max_abs_diff']:.1e}",
              "Contention — CPU seconds used by *other* processes while each block ran (of 2 × wall on "
              f"2 cores; a block is measured again, up to {res['config']['c_attempts']} times, when others "
              f"used more than {res['config']['c_max_other_cores']:g} of a core): " + ", ".join(f"{k} {_cpu_text(v)}" for k, v in C["contention"].items()), ""]
        h = C.get("harness")
        if h:
            L += [f"C6 — the C loops without Python (`dets_bench`, `cc {h['flags']}`, pinned; callgrind "
                  f"`--toggle-collect` on the batch function, difference of two N). `unguarded_reads`: the "
                  f"generated `<name>.c` with its {h['guarded_reads_in_generated']} reads "
                  f"`arg[i]? arg[i][k] : 0` replaced by `arg[i][k]`. `closed`: the closed forms by hand "
                  f"(cos θ1, sincos θ3). Checksum closed vs generated: rel. diff "
                  f"{h['closed_vs_generated_checksum_rel_diff']:.1e}.", "",
                  "| variant / mode | N | ns/config best | median | instructions/config | of which libm | libm calls/config |",
                  "|---|---:|---:|---:|---:|---:|---|"]
            for key, r in h["runs"].items():
                calls = ", ".join(f"{k} {v:.3g}" for k, v in r.get("libm_calls_per_config", {}).items()) or "–"
                ipc = r.get("instructions_per_config")
                ins = "–" if ipc is None else f"{ipc:,.0f}"
                libm = "–" if ipc is None else f"{r['libm_instructions_per_config']:,.0f}"
                L.append(f"| {key} | {r['n']:,} | {r['best_s'] * 1e9:.3g} | {r['median_s'] * 1e9:.3g} | "
                         f"{ins} | {libm} | {calls} |")
            for key in ("generated/dets", "unguarded_reads/dets"):
                fns = h["runs"][key].get("per_function")
                if fns:
                    L += ["", f"{key}: " + ", ".join(f"`{k}` {v:,.0f}" for k, v in list(fns.items())[:8])
                          + " instructions/config"]
            L.append("")
    else:
        L += [f"failed: {res['errors']['C']}" if 'C' in res["errors"] else "not run (`--sections`)", ""]
    L += ["## Targets", "", "| target | measured | threshold | result |", "|---|---:|---:|---|"]
    for t in res["targets"]:
        verdict = "n/a" if t["pass"] is None else ("PASS" if t["pass"] else "FAIL")
        note = f" ({t['note']})" if t["note"] else ""
        L.append(f"| {t['target']} | {fmt_num(t['measured'])} | {fmt_num(t['threshold'])} | {verdict}{note} |")
    if res["errors"]:
        L += ["", "## Errors", ""] + [f"- {k}: {v.splitlines()[-1] if v else v}" for k, v in res["errors"].items()]
    return "\n".join(L) + "\n"


# --------------------------------------------------------------------------- README table

README_START, README_END = "<!-- benchmark table: start (benchmarks/run.py --readme) -->", "<!-- benchmark table: end -->"


def readme_table(res: dict) -> str:
    """The README's benchmark table, from a results dict (``results.json``)."""
    mi, A, B, C = res["machine"], res.get("A") or {}, res.get("B") or {}, res.get("C") or {}
    load = " ".join(mi["loadavg_at_start"] or [])
    L = [f"Measured by `make bench` on {mi['cpu_model']} ({mi['cores_usable']} cores, shared: load average "
         f"{load} at the start), {mi['date_utc'][:10]}, Python {mi['python']}, CasADi {mi['casadi']}, NumPy "
         f"{mi['numpy']}, {(mi['compiler'] or 'cc').split(' (')[0]} {(mi['compiler'] or '').split()[-1]}; best of "
         "rounds, ratios within the same run; `benchmarks/results.md` has medians and every row.", "",
         "| measurement | time | × baseline |", "|---|---:|---:|"]
    rows, ctx = A.get("rows", {}), A.get("context", {})
    row = lambda label, t, ratio="": L.append(f"| {label} | {t} | {ratio} |")  # noqa: E731
    if rows:
        row("law, one call: CasADi `Function` from Python (baseline)", fmt_time(rows["A1"]["best_s"]), "1×")
        row(f"law, one call: `cc.torque` ({'METH_FASTCALL extension' if 'extension' in rows['A2']['label'] else 'ctypes'})",
            fmt_time(rows["A2"]["best_s"]), f"{rows['A2']['speedup_vs_baseline']:,.0f}×")
        row("law, one call: `cc.torque` through ctypes (the fallback)", fmt_time(ctx["torque_ctypes"]["best_s"]),
            f"{ctx['torque_ctypes']['speedup_vs_baseline']:.3g}×")
        if "pin_rnea" in ctx:
            row("peer: Pinocchio `pin.rnea` from Python (inverse dynamics alone, same 8-DoF tree)",
                fmt_time(ctx["pin_rnea"]["best_s"]), "")
        row("law, batch per row: CasADi `law.map(N)` (batch baseline)", fmt_time(rows["A3a"]["best_s"]), "1×")
        for key, what in (("A3", "`torque_batch`, one core"), ("A3d", "`torque_batch`, two threads")):
            row(f"law, batch per row: {what}", f"{fmt_time(rows[key]['best_s'])} ({fmt_num(1 / rows[key]['best_s'])}/s)",
                f"{rows[key]['speedup_vs_map']:.3g}×")
        bh = (A.get("batch_harness") or {}).get("runs", {})
        for key, what in (("law, four per call", "four states per call (AVX2)"), ("law, scalar (-DMM_NO_SIMD)", "one per call")):
            if key in bh:
                row(f"law in a plain-C batch loop, {what}", f"{fmt_time(bh[key]['best_s'])} "
                    f"({fmt_num(1 / bh[key]['best_s'])}/s), {bh[key].get('instructions_per_row', 0):,.0f} instructions", "")
        cg, shipped = A.get("callgrind"), A.get("callgrind_shipped")
        if cg:
            row("instructions per single law evaluation: generated law + libm (callgrind, no LTO)",
                f"{cg['instructions_law_function_plus_libm']:,.0f}", "")
            row("instructions per checked call `rtr_unicycle_control` (shipped flags, LTO); parametric build",
                f"{shipped['instructions_per_law']:,.0f}; {A['callgrind_parametric']['instructions_per_law']:,.0f}", "")
    for target in (1e-8, 1e-6):
        base = (B.get("rows") or {}).get(f"lsoda_vm@{target:g}")
        keys = (("lsoda_vm", "SciPy LSODA, VM right-hand side (baseline)"), ("lsoda_c", "SciPy LSODA, compiled right-hand side"),
                ("cvodes_bdf_vm", "one CasADi CVODES call (BDF), VM"), ("cvodes_bdf_jit", "one CVODES call (BDF), `jit`"),
                ("rk4_c", "RK4 in C"), ("dop853_c", "DOP853 in C (`cc.simulate(method='dop853')`)"))
        if target == 1e-6:
            keys = keys[:1] + keys[2:3] + keys[-1:]
        for key, what in keys:
            d = (B.get("rows") or {}).get(f"{key}@{target:g}")
            if d and base:
                L.append(f"| 10 s closed loop at error ≤ {target:g}: {what}; {d['setting_kind']} {d['setting']:.3g}, "
                         f"error {d['final_state_error']:.1e}, {d['rhs_evaluations']:,} RHS"
                         + (f" + {d['jacobian_evaluations']} Jacobians" if d["jacobian_evaluations"] else "")
                         + f" | {fmt_time(d['best_s'])} | {d['speedup_vs_baseline']:.3g}× |")
    crows = C.get("rows", {})
    if crows:
        row("determinant margins per configuration: NumPy closed form (baseline), N = 1e6",
            f"{crows['C1']['per_config_best_s'] * 1e9:.3g} ns", "1×")
        row("determinant margins: `cc.margins_batch(Q, sigma_min=False)`, one core",
            f"{crows['C2']['per_config_best_s'] * 1e9:.3g} ns ({fmt_num(crows['C2']['configs_per_s'])}/s)",
            f"{crows['C2']['speedup_vs_baseline']:.3g}×")
        row("σ_min(Φ): NumPy batched SVD (baseline) vs `cc.margins_batch(Q)` (C Jacobi)",
            f"{crows['C3a']['per_config_best_s'] * 1e6:.3g} µs vs {crows['C3b']['per_config_best_s'] * 1e6:.3g} µs",
            f"{crows['C3b']['speedup_vs_baseline']:.3g}×")
        row("margins, two threads over one", "", f"{C['threads_speedup']:.3g}×")
    L += ["", "Targets (`benchmarks/results.md` § Targets has the notes):", ""]
    for t in res.get("targets", []):
        verdict = "n/a" if t["pass"] is None else ("met" if t["pass"] else "**missed**")
        L.append(f"- {t['target']}: {fmt_num(t['measured'])} — {verdict}")
    return "\n".join(L) + "\n"


def update_readme(results: Path, readme: Path) -> None:
    """Replace the README's table between its markers by :func:`readme_table` of ``results``."""
    text = readme.read_text()
    start, end = text.index(README_START) + len(README_START), text.index(README_END)
    table = readme_table(json.loads(results.read_text()))
    readme.write_text(text[:start] + "\n" + table + text[end:])


# --------------------------------------------------------------------------- main

def config(quick: bool) -> dict:
    if quick:
        return dict(quick=True, repeat=3, n_py=500, n_ctypes=2000, batch_rows=100_000, repeat_batch=3, repeat_map=2,
                    c_bench_n=200_000, repeat_c=2, batch_harness_n=100_000, callgrind_n=(5_000, 10_000), repeat_ivp=1,
                    b_targets=(1e-6, 1e-8), repeat_fast_b=3,
                    repeat_full_sim=1,
                    c_n=1_000_000, c_sigma_n=20_000, c_linear_n=(100_000, 1_000_000, 10_000_000),
                    c_repeat=3, c_repeat_casadi=1, c_repeat_linear=(5, 3, 2), c_thread_n=2_000_000,
                    c_thread_chunks=16, c_repeat_threads=3, c_sweep_grid=300, c_repeat_sweep_default=1,
                    c_repeat_sweep_compiled=2, c_harness_n=200_000, c_repeat_harness=1,
                    c_callgrind_n=(5_000, 10_000), c_attempts=2, c_max_other_cores=0.15)
    return dict(quick=False, repeat=7, n_py=3000, n_ctypes=20000, batch_rows=100_000, repeat_batch=9, repeat_map=3,
                c_bench_n=2_000_000, repeat_c=5, batch_harness_n=1_000_000, callgrind_n=(20_000, 40_000), repeat_ivp=3,
                b_targets=(1e-6, 1e-8), repeat_fast_b=9, repeat_full_sim=5,
                c_n=1_000_000, c_sigma_n=100_000, c_linear_n=(100_000, 1_000_000, 10_000_000),
                c_repeat=7, c_repeat_casadi=2, c_repeat_linear=(15, 7, 5), c_thread_n=2_000_000,
                c_thread_chunks=16, c_repeat_threads=7, c_sweep_grid=1000, c_repeat_sweep_default=2,
                c_repeat_sweep_compiled=3, c_harness_n=1_000_000, c_repeat_harness=3,
                c_callgrind_n=(10_000, 20_000), c_attempts=3, c_max_other_cores=0.15)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results.json")
    p.add_argument("--quick", action="store_true", help="much shorter run (fewer repeats and calls)")
    p.add_argument("--c-source", choices=("fresh", "committed"), default="fresh",
                   help="build the plain-C example from code generated now from the package (default) "
                        "or from the committed codegen/")
    p.add_argument("--sections", default="ABCS", help="which sections to run (default ABCS; S is the scale "
                   "table of benchmarks/scale.py)")
    p.add_argument("--readme", type=Path, nargs="?", const=ROOT / "README.md",
                   help="run nothing: rewrite the table in README (between its markers) from --out")
    args = p.parse_args(argv)
    if args.readme:
        update_readme(args.out, args.readme)
        print(f"updated {args.readme} from {args.out}")
        return 0
    start = time.perf_counter()
    cfg = config(args.quick)
    res: dict = {"config": {k: v for k, v in cfg.items()}, "machine": machine_info(), "errors": {},
                 "target_thresholds": TARGETS}
    import mm_casadi as mm

    with tempfile.TemporaryDirectory(prefix="mm_casadi_bench_") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        s = mm.paper_scenario(actuator_limits=None)  # the law without refused limits: the C fast paths
        res["setup"] = {"paper_scenario_s": time.perf_counter() - t0}
        t0 = time.perf_counter()
        cc = mm.compile_controller(s.controller, s.trajectory, build_dir=tmp / "build")
        res["setup"]["compile_controller_s"] = time.perf_counter() - t0
        example = None
        try:
            gen = tmp / "gen"
            res["c_sources"] = prepare_c_sources(s, gen, args.c_source)
            example = build_example(res["c_sources"]["src_dir"], tmp / "c_out")
            example_sources.dirs[example] = res["c_sources"]["src_dir"]
            res["setup"]["build_example_s"] = build_example.seconds
        except Exception:  # noqa: BLE001
            res["errors"]["C example"] = traceback.format_exc()
        src_dir = (res.get("c_sources") or {}).get("src_dir")
        for key, fn in (("A", lambda: section_a(s, cc, example, cfg, tmp)), ("B", lambda: section_b(s, cc, cfg)),
                        ("C", lambda: section_c(s, cc, cfg, src_dir, tmp))):
            if key not in args.sections.upper():
                continue
            t0 = time.perf_counter()
            try:
                res[key] = fn()
            except Exception:  # noqa: BLE001
                res[key] = None
                res["errors"][key] = traceback.format_exc()
                print(res["errors"][key], file=sys.stderr)
            res["setup"][f"section_{key}_s"] = time.perf_counter() - t0
    if "S" in args.sections.upper():  # the scale table (issue 20), each robot in its own process
        import scale
        t0 = time.perf_counter()
        try:
            res["S"] = scale.run(scale.config(args.quick), args.out.with_name("scale.json"))
        except Exception:  # noqa: BLE001
            res["S"] = None
            res["errors"]["S"] = traceback.format_exc()
        res["setup"]["section_S_s"] = time.perf_counter() - t0
    res["targets"] = targets(res)
    res["run_seconds"] = time.perf_counter() - start
    md = markdown(res) + ("\n" + scale.markdown(res["S"]) if res.get("S") else "")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2, default=float) + "\n")
    args.out.with_suffix(".md").write_text(md)
    print(md)
    print(f"wrote {args.out} and {args.out.with_suffix('.md')}")
    return 1 if res["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
