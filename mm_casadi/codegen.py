"""C code generation as three steps: generate the C, build a shared library, load it (by content hash)."""
from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import os
import secrets
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from . import c_api
from .errors import LibraryError
from .simulate import closed_loop, rk4_step
from .validation import as_steps

__all__ = ["GeneratedCode", "Library", "generate", "build", "verify", "load", "build_key",
           "DEFAULT_FLAGS", "default_build_dir"]

#: Compiler flags of :func:`build`. None changes a result: -fno-math-errno lets gcc pair sin
#: and cos into sincos; -flto inlines the generated functions into the API's loops, where their
#: inputs are known non-NULL (so every pair merges); no -ffast-math (it would fold the API's
#: NaN checks away, and the API refuses to compile under it).
DEFAULT_FLAGS = ("-O3", "-fPIC", "-shared", "-Wall", "-Werror", "-fno-math-errno", "-flto",
                 "-fno-semantic-interposition")
_CODEGEN_OPTIONS = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}


@dataclass(frozen=True, eq=False)
class GeneratedCode:
    """C sources of one controller, as written by :func:`generate`.

    Attributes
    ----------
    name : str
        Model name: every symbol is ``<name>_*``.
    directory : pathlib.Path
        Where the files are.
    files : tuple of str
        ``<name>.c``, ``<name>.h`` (CasADi), ``<name>_api.c``, ``<name>_api.h`` (C API).
    functions : dict of casadi.Function
        The generated Functions by suffix: ``law``, ``margins``, ``dets``, ``conditions``, ``y``,
        ``forward``, ``desired``, ``traj``.
    traj_steps : int
        RK4 steps of ``<name>_traj``; ``dt`` their length [s].
    """

    name: str
    directory: Path
    files: tuple
    functions: dict
    traj_steps: int
    dt: float

    @property
    def sources(self) -> list:
        return [self.directory / f for f in self.files if f.endswith(".c")]

    def digest(self) -> str:
        """SHA-256 of the generated text, file by file."""
        h = hashlib.sha256()
        for f in self.files:
            h.update(f.encode() + b"\0" + (self.directory / f).read_bytes() + b"\0")
        return h.hexdigest()


def _functions(controller, trajectory, dt: float, steps: int) -> dict:
    robot, out = controller.robot, controller.outputs
    name = robot.name
    # One SX graph of the right-hand side (cse shares the sin/cos and Lagrangian terms of law and
    # plant), called four times per RK4 step: compact C, no duplicated work.
    ode = closed_loop(robot, controller, trajectory).expand()
    ode = ca.Function(f"{name}_closed_loop", ode.sx_in(), ode.call(ode.sx_in()), ode.name_in(), ode.name_out(),
                      {"cse": True})
    step = rk4_step(ode, dt, f"{name}_rk4_step", symbolic=ca.MX)
    margins = out.functions["margins"]
    nx = robot.nq + robot.nz
    x, t = ca.MX.sym("x", nx), ca.MX.sym("t")
    x_next = step(x, t, ca.DM.zeros(nx))  # no measurement noise in C
    conditions = out.functions["conditions"]
    # the step's start time comes from a row of times (t0 + k·dt), not from accumulating dt
    traj_step = ca.Function(f"{name}_traj_step", [x, t], [x_next, conditions(x_next[:robot.nq], x_next[robot.nq:])],
                            ["x", "t"], ["x_next", "margins"])
    functions = {"law": controller.law_with_gains, "margins": margins, "dets": out.functions["dets"],
                 "conditions": conditions, "y": out.functions["y"],
                 "forward": robot.dynamics.forward, "desired": trajectory.function,
                 "traj": traj_step.mapaccum(f"{name}_traj_steps", steps)}
    return {key: _named(f, f"{name}_{key}") for key, f in functions.items()}


def _named(f: ca.Function, name: str) -> ca.Function:
    """``f`` as C expects it: under the exact ``name`` (mapaccum and map append suffixes) and
    with dense inputs and outputs (C callers pass plain arrays, not compressed columns)."""
    dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and \
        all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
    if f.name() == name and dense:
        return f
    args = [ca.MX.sym(f.name_in(i), *f.sparsity_in(i).shape) for i in range(f.n_in())]
    outs = [ca.densify(o) for o in f.call(args)]
    return ca.Function(name, args, outs, f.name_in(), f.name_out())


def generate(controller, trajectory, out_dir, t_final: float = 10.0, dt: float = 1e-3) -> GeneratedCode:
    """Write the C code of ``controller`` (and of a closed-loop run along ``trajectory``).

    Parameters
    ----------
    controller : DecouplingController
    trajectory : DesiredTrajectory
        Compiled into ``<name>_desired`` and ``<name>_traj``.
    out_dir : path
        Created if missing; files are overwritten.
    t_final, dt : float
        Horizon and RK4 step of ``<name>_traj`` [s].
    """
    name = controller.robot.name
    t_final, dt, steps = as_steps(t_final, dt)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    functions = _functions(controller, trajectory, dt, steps)
    cg = ca.CodeGenerator(f"{name}.c", _CODEGEN_OPTIONS)
    for f in functions.values():
        cg.add(f)
    cg.generate(str(out) + os.sep)
    sizes = dict(nq=controller.robot.nq, nz=controller.robot.nz, ny=controller.outputs.ny,
                 nx=controller.robot.nq + controller.robot.nz, steps=steps, dt=repr(float(dt)),
                 nc=len(controller.outputs.conditions), conditions=", ".join(
                     f"{c.name} [{c.unit or '-'}]" for c in controller.outputs.conditions))
    (out / f"{name}_api.h").write_text(c_api.api_header(name, sizes))
    (out / f"{name}_api.c").write_text(c_api.api_source(name, sizes))
    files = (f"{name}.c", f"{name}.h", f"{name}_api.c", f"{name}_api.h")
    return GeneratedCode(name, out, files, functions, steps, float(dt))


@functools.lru_cache(maxsize=8)
def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError) as exc:
        raise LibraryError(f"C compiler {cc!r} not usable: {exc}") from None


def build_key(generated: GeneratedCode, cc: str = "cc", flags=DEFAULT_FLAGS) -> str:
    """Content hash of a build: generated C + CasADi version + compiler version + flags."""
    h = hashlib.sha256()
    for part in (generated.digest(), ca.__version__, _compiler_version(cc), " ".join(flags)):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def default_build_dir() -> Path:
    """``$MM_CASADI_BUILD_DIR``, else ``$XDG_CACHE_HOME/mm_casadi``, else ``~/.cache/mm_casadi``."""
    if os.environ.get("MM_CASADI_BUILD_DIR"):
        return Path(os.environ["MM_CASADI_BUILD_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "mm_casadi"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build(generated: GeneratedCode, build_dir=None, cc: str = "cc", flags=DEFAULT_FLAGS) -> Path:
    """Compile ``generated`` into ``<build_dir>/<name>-<key>/`` with a manifest beside the library.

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
        command = [cc, *flags, "-o", str(library), *[str(staging / f) for f in generated.files if f.endswith(".c")], "-lm"]
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise LibraryError(f"{generated.name}: compiling failed ({' '.join(command)}):\n{run.stderr[-4000:]}")
        manifest = {"model": generated.name, "key": key, "casadi_version": ca.__version__,
                    "compiler": _compiler_version(cc), "flags": list(flags),
                    "sources": {f: _sha256(staging / f) for f in generated.files},
                    "library": library.name, "library_sha256": _sha256(library),
                    "traj_steps": generated.traj_steps, "dt": generated.dt}
        (staging / "manifest.json").write_text(json.dumps(manifest, indent=2))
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


@dataclass(eq=False)
class Library:
    """A loaded, verified shared library of one controller."""

    name: str
    path: Path
    manifest: dict
    cdll: ctypes.CDLL
    functions: dict

    def close(self) -> None:
        """Forget the handle (the OS keeps the file mapped while ctypes objects live)."""
        self.functions, self.cdll = {}, None


def verify(build_path, expected_key: str | None = None, expected_name: str | None = None) -> dict:
    """Check a build directory without loading it; return its manifest.

    Raises
    ------
    LibraryError
        Missing or unreadable manifest; another model or parameter set than expected (key
        mismatch); built with another CasADi version; sources or library missing, truncated
        or modified (SHA-256 against the manifest).
    """
    directory = Path(build_path)
    try:
        manifest = json.loads((directory / "manifest.json").read_text())
    except (OSError, ValueError) as exc:
        raise LibraryError(f"{directory}: no readable manifest.json ({exc})") from None
    name = manifest.get("model", "?")
    if expected_name is not None and name != expected_name:
        raise LibraryError(f"{directory}: library of model {name!r}, expected {expected_name!r}")
    if expected_key is not None and manifest.get("key") != expected_key:
        raise LibraryError(f"{name}: stale library in {directory}: built from other code or "
                           "parameters (content hash differs)")
    if manifest.get("casadi_version") != ca.__version__:
        raise LibraryError(f"{name}: library built with CasADi {manifest.get('casadi_version')}, "
                           f"this is {ca.__version__}")
    files = dict(manifest.get("sources", {}), **{manifest.get("library", ""): manifest.get("library_sha256")})
    for file, digest in files.items():
        path = directory / file
        if not file or not path.is_file() or _sha256(path) != digest:
            raise LibraryError(f"{name}: {path} is missing, truncated or modified (SHA-256 mismatch)")
    return manifest


def load(build_path, expected_key: str | None = None, expected_name: str | None = None) -> Library:
    """Verify (:func:`verify`) and load a build directory made by :func:`build`.

    Raises
    ------
    LibraryError
        As :func:`verify`; or a binary that cannot be loaded, or whose integer/real sizes
        differ from ctypes' declarations.
    """
    manifest = verify(build_path, expected_key, expected_name)
    directory, name = Path(build_path), manifest["model"]
    library = directory / manifest["library"]
    try:
        cdll = ctypes.CDLL(str(library))
        functions = c_api.bind(cdll, name)
    except (OSError, AttributeError) as exc:
        raise LibraryError(f"{name}: cannot load {library}: {exc}") from None
    if functions["casadi_int_size"]() != 8 or functions["casadi_real_size"]() != 8:
        raise LibraryError(f"{name}: {library} was built with other casadi_int/casadi_real sizes")
    return Library(name, directory, manifest, cdll, functions)
