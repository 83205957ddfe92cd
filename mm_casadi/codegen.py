"""C code generation as three steps: generate the C and its description, build a shared library, load it (by content hash)."""
from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from . import c_api, simd
from .errors import LibraryError
from .runtime import RuntimeParameters, runtime_functions

__all__ = ["GeneratedCode", "Library", "generate", "build", "verify", "load", "build_key",
           "DEFAULT_FLAGS", "STRICT_FLAGS", "MAX_DELAY", "ANNOUNCE_C_BYTES", "default_build_dir"]

#: Compiler flags of :func:`build`. None changes a result: -fno-math-errno lets gcc pair sin
#: and cos into sincos; -flto inlines the generated functions into the API's loops, where their
#: inputs are known non-NULL (so every pair merges); no -ffast-math (it would fold the API's
#: NaN checks away, and the API refuses to compile under it). No -Werror: another compiler may
#: warn where ours does not (the test suite adds it: :data:`STRICT_FLAGS`).
DEFAULT_FLAGS = ("-O3", "-fPIC", "-shared", "-Wall", "-fno-math-errno", "-flto", "-fno-semantic-interposition")
#: :data:`DEFAULT_FLAGS` with warnings as errors, as the test suite builds.
STRICT_FLAGS = DEFAULT_FLAGS + ("-Werror",)
#: A build whose C sources exceed this many bytes is announced on stderr before it compiles and
#: timed after (the paper's law, ~0.13 MB, compiles in a few seconds; a 7-joint arm's, ~0.4 MB,
#: takes tens of seconds at -O3 -flto).
ANNOUNCE_C_BYTES = 250_000
#: Largest computation delay [samples] of ``<model>_simulate`` (its input buffer is on the stack).
MAX_DELAY = 32
#: The model-independent C (integrators, Jacobi SVD, finiteness checks) written beside every
#: model and compiled into its library: the per-model ``<name>_api.c`` is glue around it.
RUNTIME_FILES = ("mm_runtime.c", "mm_runtime.h")
_CODEGEN_OPTIONS = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}


def _version() -> str:
    """The package's version, from its one place (``mm_casadi/_version.py``), not from the
    installed metadata, which an editable install may hold stale."""
    from ._version import __version__

    return __version__


@dataclass(frozen=True, eq=False)
class GeneratedCode:
    """C sources of one controller and their description, as written by :func:`generate`.

    Attributes
    ----------
    name : str
        Model name: every symbol is ``<name>_*``.
    directory : pathlib.Path
        Where the files are.
    files : tuple of str
        ``<name>.c``, ``<name>.h`` (CasADi), ``<name>_api.c``, ``<name>_api.h`` (C API),
        ``<name>_interface.json`` (what :attr:`interface` holds), ``CMakeLists.txt`` and the
        model-independent runtime ``mm_runtime.c``, ``mm_runtime.h`` (:data:`RUNTIME_FILES`).
    functions : dict of casadi.Function
        The generated Functions by suffix: ``law``, ``forward``, ``closed_loop``,
        ``conditions``, ``margins``, ``dets``, ``y``, ``desired``.
    interface : dict
        Dimensions, signal names, order and units, the parameter vector (names, units,
        defaults, bounds), the regularity policy, the generated functions' shapes and a probe
        evaluation of the law; plain JSON.
    """

    name: str
    directory: Path
    files: tuple
    functions: dict
    interface: dict

    @property
    def sources(self) -> list:
        return [self.directory / f for f in self.files if f.endswith(".c")]

    def digest(self) -> str:
        """SHA-256 of the generated text, file by file."""
        return _digest({f: (self.directory / f).read_bytes() for f in self.files})


def _digest(contents: dict) -> str:
    h = hashlib.sha256()
    for f, data in contents.items():
        h.update(f.encode() + b"\0" + data + b"\0")
    return h.hexdigest()


def _functions(controller, trajectory, parametric: bool):
    robot, out = controller.robot, controller.outputs
    name = robot.name
    parameters, law, forward, qp_matrix = runtime_functions(controller, parametric, split_qp=True)
    q, z, xi = ca.SX.sym("q", robot.nq), ca.SX.sym("z", robot.nz), ca.SX.sym("xi", controller.n_state)
    terms = [ca.SX.sym(term.name, term.size) for term in controller.trajectory_terms]
    p = ca.SX.sym("p", parameters.size)
    closed_loop = desired = None
    if trajectory is not None:
        if controller.n_state:
            u, xi_dot, _ = law(q, z, xi, *terms, p)
        else:
            (u, _), xi_dot = law(q, z, *terms, p), ca.SX(0, 1)
        # law and plant in one graph (cse shares their sin/cos): the right-hand side of a
        # continuous closed loop x = (q, z, ξ), evaluated at every RK4 stage; with the split QP
        # also the decoupled torque, which the C redoes through the QP where it is beyond a limit
        extra = ([u], ["u_des"]) if qp_matrix is not None else ([], [])
        closed_loop = ca.Function(f"{name}_closed_loop", [q, z, xi, *terms, p],
                                  [*forward(q, z, u, p), xi_dot, *extra[0]],
                                  ["q", "z", "xi", *(t.name for t in controller.trajectory_terms), "p"],
                                  ["qdot", "zdot", "xi_dot", *extra[1]], {"cse": True})
        desired = controller.reference(trajectory)
    functions = {"law": law, "forward": forward, "closed_loop": closed_loop, "conditions": out.functions["conditions"],
                 "margins": out.functions["margins"], "dets": out.functions["dets"], "y": out.functions["y"],
                 "desired": desired, "qp_matrix": qp_matrix}
    functions = {key: f for key, f in functions.items() if f is not None}
    return parameters, {key: _named(f, f"{name}_{key}") for key, f in functions.items()}


def _named(f: ca.Function, name: str) -> ca.Function:
    """``f`` as C expects it: under the exact ``name`` and with dense inputs and outputs (C
    callers pass plain arrays, not compressed columns)."""
    dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and \
        all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
    if f.name() == name and dense:
        return f
    args = [ca.MX.sym(f.name_in(i), *f.sparsity_in(i).shape) for i in range(f.n_in())]
    outs = [ca.densify(o) for o in f.call(args)]
    return ca.Function(name, args, outs, f.name_in(), f.name_out())


def _signals(controller) -> dict:
    """Names and SI units of q, z, u, y and the margins, and the meaning of the auxiliary
    velocities; units inferred from the model (positions of the platform frame and prismatic
    joints in m, other coordinates in rad)."""
    robot, outputs = controller.robot, controller.outputs
    n, nq = robot.n_platform, robot.nq
    q_units = list(robot.q_units)
    rng = np.random.default_rng(1)
    Gs = [np.array(robot.dynamics.G(rng.uniform(-1, 1, nq))) for _ in range(2)]
    m = len(robot.platform.auxiliary_names)
    conventions = []
    for i in range(m):
        for j in range(n):  # a coordinate driven by this velocity alone, at a constant rate
            row = Gs[0][j, :m]
            if row[i] != 0 and np.count_nonzero(row) == 1 and np.array_equal(row, Gs[1][j, :m]):
                conventions.append(f"{robot.z_names[i]} = {1 / row[i]:.12g} d({robot.q_names[j]})/dt")
                break
    z_units = list(robot.z_units)
    u_units = list(robot.u_units)
    y_units = [u or "-" for u in outputs.units]  # each output part declares its unit
    conditions = outputs.conditions
    return {"q": {"names": list(robot.q_names), "units": q_units},
            "z": {"names": list(robot.z_names), "units": z_units, "conventions": conventions},
            "u": {"names": list(robot.u_names), "units": u_units},
            "y": {"names": list(outputs.labels), "units": y_units,
                  "orientation_rows": [int(row) for row, _ in getattr(outputs, "references", ())]},
            "margins": {"names": [c.name for c in conditions], "units": [c.unit for c in conditions],
                        "meanings": [controller.singular_error(i, 0.0).meaning for i in range(len(conditions))]}}


def _probe(controller, law, parameters: RuntimeParameters, thresholds) -> dict:
    """A regular, generic state and the law there with the default p: a fingerprint of the model."""
    robot, n_state = controller.robot, controller.n_state
    rng = np.random.default_rng(20261212)
    for _ in range(100):
        q, z = rng.uniform(-1.5, 1.5, robot.nq), rng.normal(size=robot.nz)
        xi = rng.normal(size=n_state)
        terms = {term.name: rng.normal(size=term.size) for term in controller.trajectory_terms}
        outs = law(q, z, *([xi] if n_state else []), *terms.values(), parameters.defaults)
        u, margins = (np.asarray(v, dtype=float).ravel() for v in (outs[0], outs[-1]))
        if getattr(controller, "decoupled_law", None) is not None:  # the split QP: the C applies it
            u = np.asarray(controller.torque_qp(q, u)[0], dtype=float).ravel()
        if np.all(np.abs(margins) >= 10 * thresholds) and np.all(np.isfinite(u)):
            return {"q": q.tolist(), "z": z.tolist(), "xi": xi.tolist(), **{k: v.tolist() for k, v in terms.items()},
                    "u": u.tolist(), "margins": margins.tolist()}
    raise LibraryError(f"{robot.name}: found no regular state to probe the law with")


def _shapes(f: ca.Function) -> dict:
    return {"inputs": {f.name_in(i): list(f.sparsity_in(i).shape) for i in range(f.n_in())},
            "outputs": {f.name_out(i): list(f.sparsity_out(i).shape) for i in range(f.n_out())}}


def _interface(controller, trajectory, parametric, parameters, functions) -> dict:
    robot, outputs = controller.robot, controller.outputs
    conditions, thresholds = outputs.condition_names, controller.thresholds
    dims = {"nq": robot.nq, "nz": robot.nz, "ny": outputs.ny, "nx": robot.nq + robot.nz + controller.n_state,
            "np": parameters.size, "n_conditions": len(conditions), "n_model_parameters": parameters.n_model,
            "max_delay": MAX_DELAY, "n_state": controller.n_state, "n_terms": len(controller.trajectory_terms)}
    return {"model": robot.name, "api_version": c_api.API_VERSION, "variant": "parametric" if parametric else "fixed",
            "mm_casadi_version": _version(), "casadi_version": ca.__version__, "dimensions": dims,
            "signals": _signals(controller), "parameters": parameters.as_dict(),
            "law": {"type": type(controller).__name__, "state": list(controller.state_names),
                    "terms": [t.name for t in controller.trajectory_terms]},
            "regularity_policy": {"conditions": list(conditions), "thresholds": thresholds.tolist(),
                                  "threshold_parameters": list(parameters.names[parameters.thresholds]),
                                  "torque_limits": controller.policy.torque_limits and list(controller.policy.torque_limits),
                                  "on_torque_limit": controller.policy.on_torque_limit,
                                  "qp_priority": controller.policy.qp_priority,
                                  "qp_weights": controller.policy.qp_weights and list(controller.policy.qp_weights)},
            "trajectory": None if trajectory is None else trajectory.name,
            "route": {"model": getattr(robot, "route", "lagrangian"), **getattr(robot, "route_sizes", {})},
            "functions": {key: _shapes(f) for key, f in functions.items()},
            "probe": _probe(controller, functions["law"], parameters, thresholds)}


def _comment_lines(lines, width: int = 100) -> str:
    """``lines`` as C comment lines; a line is a string, or ``(head, items[, separator])``
    whose items are joined (by commas unless told) and wrapped between items only."""
    out = []
    for line in lines:
        head, items, separator = (line, [], "") if isinstance(line, str) else (tuple(line) + (",",))[:3]
        current = f" *   {head}"
        for k, item in enumerate(items):
            piece = item + (separator if k < len(items) - 1 else "")
            if len(current) + 1 + len(piece) > width:
                out.append(current)
                current = " *       " + piece
            else:
                current += " " + piece
        out.append(current)
    return "\n".join(out)


def _limits_section(interface: dict) -> tuple:
    """The C of the torque limits (``@limits@``) and its line in the header (``@limits_doc@``):
    ``LIMITS``, ``exceeds`` and ``at_limit``, and with the split QP of a static law
    (``qp_matrix``) the branch ``torque_qp``; constants 0 without ``"qp"``."""
    name, nz = interface["model"], interface["dimensions"]["nz"]
    policy, N = interface["regularity_policy"], name.upper()
    split = "qp_matrix" in interface["functions"]
    if policy["on_torque_limit"] != "qp":
        return ("#define MM_QP 0\n#define MM_QP_SPLIT 0\n#define QP_BRANCH(u) 0\n"
                "static int at_limit(const double* u) { (void)u; return 0; }\n",
                "none in the C (the status is never LIMITED).")
    limits = ", ".join(repr(float(v)) for v in policy["torque_limits"])
    c = f"""#define MM_QP 1
#define MM_QP_SPLIT {int(split)}  /* the QP a branch of this file (else inside the generated law) */
#define QP_BRANCH(u) {"exceeds(u)" if split else "0"}  /* the law's torque u goes through torque_qp */
static const double LIMITS[{N}_NZ] = {{{limits}}};

/* 1 when an actuator is beyond its limit (NaN is not). */
static int exceeds(const double* u) {{
  int over = 0;
  for (int i = 0; i < {N}_NZ; ++i) over |= fabs(u[i]) > LIMITS[i];
  return over;
}}

/* 1 when an actuator is on its limit: the QP puts every active limit exactly there. */
static int at_limit(const double* u) {{
  int on = 0;
  for (int i = 0; i < {N}_NZ; ++i) on |= fabs(u[i]) >= LIMITS[i];
  return on;
}}
"""
    if split:
        c += f"""
/* The torque QP in place of the decoupled torque u (beyond a limit): M = W K at q (NY x NZ),
 * then the active set of mm_runtime.c ({nz + 3} iterations at most; at the cap the last feasible
 * iterate). */
static int torque_qp(const double* q, const double* p, double* u) {{
  const casadi_real* arg[{name}_qp_matrix_SZ_ARG];
  casadi_real* res[{name}_qp_matrix_SZ_RES];
  casadi_int iw[{name}_qp_matrix_SZ_IW + 1];
  casadi_real w[{name}_qp_matrix_SZ_W + 1];
  double M[{N}_NY * {N}_NZ], u_des[{N}_NZ], lower[{N}_NZ];
  double work[{N}_NY * {N}_NZ + {N}_NZ * {N}_NZ + 6 * {N}_NZ + 2 * {N}_NY];
  arg[0] = q; arg[1] = p; res[0] = M;
  if ({name}_qp_matrix(arg, res, iw, w, 0)) return {N}_EVAL_FAILED;
  for (int i = 0; i < {N}_NZ; ++i) {{ u_des[i] = u[i]; lower[i] = -LIMITS[i]; }}
  mm_rt_box_qp({N}_NY, {N}_NZ, M, u_des, lower, LIMITS, {nz + 3}, u, NULL, work);
  return {N}_OK;
}}
"""
    doc = (f"|u_i| <= ({limits}) by the torque QP (on_torque_limit = \"qp\", priority "
           f"{policy['qp_priority']}); a call whose u is on a limit returns LIMITED (a success: every "
           "output written)" + (", and the QP is evaluated only where the decoupled torque exceeds a limit."
                                if split else "."))
    return c, doc


def _template_values(interface: dict) -> dict:
    name, dims, signals = interface["model"], interface["dimensions"], interface["signals"]
    P = RuntimeParameters.from_dict(interface["parameters"])
    listing = lambda key: [f"{n} [{u}]" for n, u in zip(signals[key]["names"], signals[key]["units"])]  # noqa: E731
    conventions = signals["z"]["conventions"]
    lines = [(f"q (NQ = {dims['nq']}):", listing("q")),
             (f"z (NZ = {dims['nz']}):", listing("z")),
             ("    q_dot = G(q) z" + (", where" if conventions else ""), conventions),
             (f"u (NZ = {dims['nz']}):", listing("u")),
             (f"y (NY = {dims['ny']}):", listing("y")),
             *[(f"    y[{r}..{r + 2}]:", ("is an orientation error e = Log(R_d^T R) [rad]: there yd carries "
                "r_d (R_d = Exp(r_d)) [rad], yd_dot the desired angular velocity w_d [rad/s] and yd_ddot "
                "its rate [rad/s^2], in the desired frame's axes; e's desired value is 0").split(), "")
               for r in signals["y"].get("orientation_rows", [])],
             f"x (NX = {dims['nx']}): (q, z" + (", xi)" if dims["n_state"] else ")"),
             *([(f"xi (NXI = {dims['n_state']}), the law's own state:", interface["law"]["state"])]
               if dims["n_state"] else []),
             (f"trajectory terms (NT = {dims['n_terms']}, NY each):", interface["law"]["terms"])]
    bound = lambda i: ("> " if P.strict[i] else ">= ") + f"{P.lower[i]:g}" if np.isfinite(P.lower[i]) else "any"  # noqa: E731
    parameters = [f"p[{i}] {n} = {P.defaults[i]:.17g} [{P.units[i]}], {bound(i)}" for i, n in enumerate(P.names)]
    margins = signals["margins"]
    conditions = [(f"{i} {n} [{u}]:", meaning.split(), "")
                  for i, (n, u, meaning) in enumerate(zip(margins["names"], margins["units"], margins["meanings"]))]
    c_list = lambda values: ", ".join(values)  # noqa: E731
    limits_c, limits_doc = _limits_section(interface)
    return {"name": name, "NAME": name.upper(), "version": interface["mm_casadi_version"],
            "casadi_version": interface["casadi_version"], "variant": interface["variant"],
            "trajectory": interface["trajectory"], "nq": dims["nq"], "nz": dims["nz"], "ny": dims["ny"],
            "nx": dims["nx"], "np": dims["np"], "ncond": dims["n_conditions"], "np_model": P.n_model,
            "nxi": dims["n_state"], "nt": dims["n_terms"], "p_thresholds": P.thresholds.start,
            "gain_defines": "\n".join(f"#define {name.upper()}_P_{g.upper()} {P.gain(g).start}  /* p[P_{g.upper()} ..]: "
                                      f"{g}, NY entries [{P.units[P.gain(g).start]}] */" for g in P.gains),
            "max_delay": dims["max_delay"], "status": c_api.status_defines(name),
            "status_strings": c_api.status_strings(), "api_version": c_api.API_VERSION,
            "condition_names": c_list(f'"{n}"' for n in margins["names"]),
            "signals": _comment_lines(lines), "parameters": _comment_lines(parameters),
            "conditions": _comment_lines(conditions),
            "defaults": c_list(repr(float(v)) for v in P.defaults),
            "lower": c_list("-INFINITY" if not np.isfinite(v) else repr(float(v)) for v in P.lower),
            "strict": c_list(str(int(s)) for s in P.strict),
            "parameter_names": c_list(f'"{n}"' for n in P.names),
            **dict(zip(("limits", "limits_doc"), (limits_c, _comment_lines([("Torque limits:", limits_doc.split(), "")])))),
            }


def generate(controller, trajectory, out_dir, parametric: bool = False) -> GeneratedCode:
    """Write the C code of ``controller``, its C API, its description and a CMake project.

    Parameters
    ----------
    controller : DecouplingController
    trajectory : DesiredTrajectory or None
        Compiled into ``<name>_desired`` (the closed loops of ``<name>_simulate`` follow it).
        Without one, the law and the model functions only: ``desired_batch``, ``rhs``,
        ``simulate`` and ``simulate_adaptive`` are absent from the C API.
    out_dir : path
        Created if missing; files are overwritten.
    parametric : bool
        Also make the payload (mass, position in the tool frame) and the link masses runtime
        parameters (more operations per call); by default only the gains and thresholds are.
    """
    name = controller.robot.name
    if not controller.is_sx or controller.hybrid:
        raise ValueError(f"{name}: the C API of a law that is not one SX graph, or switches modes "
                         f"({type(controller).__name__}), is not generated")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parameters, functions = _functions(controller, trajectory, parametric)
    cg = ca.CodeGenerator(f"{name}.c", _CODEGEN_OPTIONS)
    for f in functions.values():
        cg.add(f)
    cg.generate(str(out) + os.sep)
    interface = _interface(controller, trajectory, parametric, parameters, functions)
    values = _template_values(interface)
    # four states per call in the batches: the law bitwise as one call computes it; the margins of
    # sweeps (conditions, determinants) with glibc's vector sin/cos (within a few ulp)
    vectorised = {"law": (f"{name}_law", False)} if not controller.n_state else {}
    values["simd"] = simd.simd_section((out / f"{name}.c").read_text(),
                                       {**vectorised, "conditions": (f"{name}_conditions", True),
                                        "dets": (f"{name}_dets", True)})
    kind = "state" if controller.n_state else "static"  # the law's own part of the API
    absent = ("/* Generated without a trajectory: no desired_batch, desired_terms, rhs, simulate or "
              "simulate_adaptive. */\n")
    for ext in ("h", "c"):  # the trajectory's part of the API, or a line saying it is absent
        values["trajectory_api"] = absent if trajectory is None else \
            c_api.render(c_api.template(f"api_trajectory.{ext}.in"), values)
        values["law_api"] = c_api.render(c_api.template(f"api_{kind}.{ext}.in"), values)
        (out / f"{name}_api.{ext}").write_text(c_api.render(c_api.template(f"api.{ext}.in"), values))
    (out / "CMakeLists.txt").write_text(c_api.render(c_api.template("CMakeLists.txt.in"), values))
    (out / f"{name}_interface.json").write_text(json.dumps(interface, indent=1) + "\n")
    for runtime in RUNTIME_FILES:  # the model-independent C, verbatim
        (out / runtime).write_text(c_api.template(f"runtime/{runtime}"))
    files = (f"{name}.c", f"{name}.h", f"{name}_api.c", f"{name}_api.h", f"{name}_interface.json",
             "CMakeLists.txt", *RUNTIME_FILES)
    return GeneratedCode(name, out, files, functions, interface)


@functools.lru_cache(maxsize=8)
def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError) as exc:
        raise LibraryError(f"C compiler {cc!r} not usable: {exc}") from None


def _key(digest: str, casadi_version: str, compiler: str, flags) -> str:
    h = hashlib.sha256()
    for part in (digest, casadi_version, compiler, " ".join(flags)):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def build_key(generated: GeneratedCode, cc: str = "cc", flags=DEFAULT_FLAGS) -> str:
    """Content hash of a build: generated files (C and description) + CasADi + compiler + flags."""
    return _key(generated.digest(), ca.__version__, _compiler_version(cc), flags)


def default_build_dir() -> Path:
    """``$MM_CASADI_BUILD_DIR``, else ``$XDG_CACHE_HOME/mm_casadi``, else ``~/.cache/mm_casadi``."""
    if os.environ.get("MM_CASADI_BUILD_DIR"):
        return Path(os.environ["MM_CASADI_BUILD_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "mm_casadi"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build(generated: GeneratedCode, build_dir=None, cc: str = "cc", flags=DEFAULT_FLAGS) -> Path:
    """Compile ``generated`` into ``<build_dir>/<name>-<key>/`` with a manifest beside the library.

    The manifest holds the generated description (``interface``), the toolchain, the
    SHA-256 of every source and of the library, and the content hash ``key`` over all of it.
    An existing build with the same key is reused when it verifies (see :func:`verify`);
    otherwise it is compiled in a private staging directory and moved into place atomically.
    Safe when several processes build the same key at once: the first complete build wins, a
    broken one is moved aside, never deleted under a reader. Each library file has a unique
    name, so a process never gets an older copy back from the dynamic loader's cache.
    Returns the build's directory.
    """
    key = build_key(generated, cc, flags)
    target = Path(build_dir or default_build_dir()) / f"{generated.name}-{key[:20]}"
    try:
        verify(target, expected_key=key)
        return target
    except LibraryError:
        pass
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{generated.name}-", dir=target.parent))
    try:
        for f in generated.files:
            shutil.copy2(generated.directory / f, staging / f)
        library = staging / f"lib{generated.name}-{secrets.token_hex(6)}.so"
        sources = [staging / f for f in generated.files if f.endswith(".c")]
        command = [cc, *flags, "-o", str(library), *map(str, sources), "-lm"]
        size = sum(f.stat().st_size for f in sources)
        if size > ANNOUNCE_C_BYTES:  # a long silent compile otherwise
            print(f"mm_casadi: compiling {generated.name} ({size / 1e6:.2f} MB of C, {cc} {' '.join(flags)}): "
                  "large laws take tens of seconds ...", file=sys.stderr, flush=True)
        started = time.monotonic()
        run = subprocess.run(command, capture_output=True, text=True)
        if size > ANNOUNCE_C_BYTES and run.returncode == 0:
            print(f"mm_casadi: compiled {generated.name} in {time.monotonic() - started:.1f} s", file=sys.stderr,
                  flush=True)
        if run.returncode != 0:
            raise LibraryError(f"{generated.name}: compiling failed ({' '.join(command)}):\n{run.stderr[-4000:]}")
        manifest = {"interface": generated.interface, "key": key, "casadi_version": ca.__version__,
                    "compiler": _compiler_version(cc), "flags": list(flags),
                    "sources": {f: _sha256(staging / f) for f in generated.files},
                    "library": library.name, "library_sha256": _sha256(library)}
        (staging / "manifest.json").write_text(json.dumps(manifest, indent=1))
        _install(staging, target, key)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _install(staging: Path, target: Path, key: str) -> None:
    """Move a finished build into place, or keep the one another process put there first."""
    for _ in range(5):
        try:
            os.rename(staging, target)  # atomic; fails when target exists
            return
        except OSError:
            pass
        try:
            verify(target, expected_key=key)
            return  # another process won the race with a good build
        except LibraryError:
            aside = target.with_name(f".{target.name}.broken-{secrets.token_hex(4)}")
            try:
                os.rename(target, aside)  # out of the way atomically, then delete
            except OSError:
                continue
            shutil.rmtree(aside, ignore_errors=True)
    raise LibraryError(f"{target}: could not install the build (concurrent builders kept failing)")


def verify(build_path, expected_key: str | None = None, expected_name: str | None = None) -> dict:
    """Check a build directory without loading it; return its manifest.

    Raises
    ------
    LibraryError
        Missing or unreadable manifest; sources or library missing, truncated or modified
        (SHA-256 against the manifest); a manifest edited after the build (its content hash
        no longer matches, or its interface differs from the hashed description file);
        another model or parameter set than expected (key or name mismatch); built with
        another CasADi version.
    """
    directory = Path(build_path)
    try:
        manifest = json.loads((directory / "manifest.json").read_text())
        interface, sources = manifest["interface"], dict(manifest["sources"])
        name = interface["model"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise LibraryError(f"{directory}: no readable manifest.json ({exc!r})") from None
    files = dict(sources, **{str(manifest.get("library", "")): manifest.get("library_sha256")})
    for file, digest in files.items():
        path = directory / file
        if not file or not path.is_file() or _sha256(path) != digest:
            raise LibraryError(f"{name}: {path} is missing, truncated or modified (SHA-256 differs from the manifest)")
    key = _key(_digest({f: (directory / f).read_bytes() for f in sources}), str(manifest.get("casadi_version")),
               str(manifest.get("compiler")), manifest.get("flags", ()))
    if manifest.get("key") != key:
        raise LibraryError(f"{name}: {directory / 'manifest.json'} was edited: its content hash differs "
                           "(toolchain, flags or key changed after the build)")
    description = f"{name}_interface.json"
    if description not in sources or json.loads((directory / description).read_text()) != interface:
        raise LibraryError(f"{name}: {directory / 'manifest.json'} was edited: its interface differs "
                           f"from the hashed {description}")
    if expected_name is not None and name != expected_name:
        raise LibraryError(f"{directory}: library of model {name!r}, expected {expected_name!r}")
    if expected_key is not None and key != expected_key:
        raise LibraryError(f"{name}: stale library in {directory}: built from other code or "
                           "parameters (content hash differs)")
    if manifest["casadi_version"] != ca.__version__:
        raise LibraryError(f"{name}: library built with CasADi {manifest['casadi_version']}, "
                           f"this is {ca.__version__}")
    return manifest


@dataclass(eq=False)
class Library:
    """A loaded, verified shared library of one controller.

    Attributes
    ----------
    name : str
    path : pathlib.Path
        The build directory.
    manifest : dict
        As written by :func:`build`; ``manifest["interface"]`` describes the code.
    cdll : ctypes.CDLL or None
        ``None`` once :meth:`close` ran.
    functions : dict
        The C API's entry points with their ctypes signatures.
    """

    name: str
    path: Path
    manifest: dict
    cdll: ctypes.CDLL | None
    functions: dict
    _dependents: list = field(default_factory=list, repr=False)

    def on_close(self, dependent) -> None:
        """Call ``dependent.close()`` (held weakly) before the library is unloaded: for objects
        that hold addresses of its functions (e.g. :func:`mm_casadi.fastcall.fast_law`)."""
        self._dependents = [r for r in self._dependents if r() is not None] + [weakref.ref(dependent)]

    @property
    def interface(self) -> dict:
        return self.manifest["interface"]

    @property
    def closed(self) -> bool:
        return self.cdll is None

    def close(self) -> None:
        """Unload the library (``dlclose``); every later call through it raises :class:`LibraryError`.

        Only call it when no other thread is inside one of its functions.
        """
        if self.cdll is None:
            return
        import _ctypes

        for ref in self._dependents:
            dependent = ref()
            if dependent is not None:
                dependent.close()
        handle, self.cdll, self.functions = self.cdll._handle, None, {}
        _ctypes.dlclose(handle)


def _check_exports(cdll, interface: dict, name: str) -> None:
    """The library's own sizes against its description: dimensions and every function's shapes."""
    dims = interface["dimensions"]
    keys = ("nq", "nz", "ny", "nx", "np", "n_conditions", "n_model_parameters", "max_delay", "n_state", "n_terms")
    exported = (ctypes.c_long * len(keys))()
    function = cdll[f"{name}_dimensions"]
    function.restype, function.argtypes = ctypes.c_int, [ctypes.POINTER(ctypes.c_long), ctypes.c_int]
    function(exported, len(keys))
    for key, value in zip(keys, exported):
        if dims.get(key) != value:
            raise LibraryError(f"{name}: the library exports {key} = {value}, its manifest says {dims.get(key)}")
    for fname, shapes in interface["functions"].items():
        got = c_api.bind_sizes(cdll, name, fname)
        for side, want in (("in", list(shapes["inputs"].values())), ("out", list(shapes["outputs"].values()))):
            if got[side] != want:
                raise LibraryError(f"{name}: {name}_{fname} has {side}put shapes {got[side]} in the library, "
                                   f"{want} in its manifest")


def load(build_path, expected_key: str | None = None, expected_name: str | None = None) -> Library:
    """Verify (:func:`verify`) and load a build directory made by :func:`build`.

    Raises
    ------
    LibraryError
        As :func:`verify`; or a binary that cannot be loaded, whose integer/real sizes differ
        from ctypes' declarations, whose exported dimensions or function shapes differ from
        its manifest, or whose law does not reproduce the manifest's probe value.
    """
    manifest = verify(build_path, expected_key, expected_name)
    directory, interface = Path(build_path), manifest["interface"]
    name = interface["model"]
    library = directory / manifest["library"]
    try:
        cdll = ctypes.CDLL(str(library))
        functions = c_api.bind(cdll, name, trajectory=interface["trajectory"] is not None,
                               static=not interface["dimensions"]["n_state"])
    except (OSError, AttributeError) as exc:
        raise LibraryError(f"{name}: cannot load {library}: {exc}") from None
    loaded = Library(name, directory, manifest, cdll, functions)
    try:
        if functions["api_version"]() != c_api.API_VERSION:
            raise LibraryError(f"{name}: {library} has C interface version {functions['api_version']()}, "
                               f"this mm_casadi needs {c_api.API_VERSION}")
        if functions["casadi_int_size"]() != 8 or functions["casadi_real_size"]() != 8:
            raise LibraryError(f"{name}: {library} was built with other casadi_int/casadi_real sizes")
        try:
            _check_exports(cdll, interface, name)
        except AttributeError as exc:
            raise LibraryError(f"{name}: {library} lacks an export its manifest describes: {exc}") from None
        probe = interface["probe"]
        u, margins = probe_law(loaded, probe, np.array(interface["parameters"]["defaults"]))
        if not np.allclose(u, probe["u"], rtol=1e-9, atol=1e-12 * np.abs(probe["u"]).max()):
            raise LibraryError(f"{name}: the library's law at the manifest's probe state gives {u.tolist()}, "
                               f"the manifest says {probe['u']} (another model in this build?)")
    except LibraryError:
        loaded.close()
        raise
    return loaded


def probe_law(library: Library, probe: dict, p) -> tuple:
    """``(u, margins)`` of the library's law at the probe state of a manifest, with parameters ``p``."""
    dp = ctypes.POINTER(ctypes.c_double)
    terms = np.concatenate([probe[k] for k in library.interface["law"]["terms"]])
    args = [np.ascontiguousarray(a, dtype=float) for a in (probe["q"], probe["z"], np.r_[probe["xi"], 0.0], terms)]
    p = np.ascontiguousarray(p, dtype=float)
    dims = library.interface["dimensions"]
    u, margins = np.full(dims["nz"], np.nan), np.full(dims["n_conditions"], np.nan)
    xi_dot = np.full(dims["n_state"] + 1, np.nan)
    status = library.functions["control_state"](*(a.ctypes.data_as(dp) for a in args), p.ctypes.data_as(dp),
                                                u.ctypes.data_as(dp), xi_dot.ctypes.data_as(dp),
                                                margins.ctypes.data_as(dp))
    if status not in c_api.SUCCESS:
        raise LibraryError(f"{library.name}: the law refused the manifest's probe state (status {status})")
    return u, margins
