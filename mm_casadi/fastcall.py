"""A small CPython extension that calls a loaded library's law through METH_FASTCALL (ctypes is the fallback)."""
from __future__ import annotations

import ctypes
import hashlib
import importlib.machinery
import importlib.util
import os
import secrets
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
from pathlib import Path

import numpy as np

from . import c_api

__all__ = ["fastcall_module", "fast_law", "fastcall_unavailable"]

_MODULE = "_mm_fastcall"
_FLAGS = ("-O2", "-fPIC", "-shared", "-Wall", "-fno-strict-aliasing")  # no -Werror: users' headers may warn
_lock = threading.Lock()
_loaded: dict = {}  # build key -> module, or the reason it is unavailable (str)


def _key(source: bytes, cc: str, include: Path) -> str:
    h = hashlib.sha256(source)
    for part in (sys.version, sysconfig.get_config_var("EXT_SUFFIX") or "", include, np.__version__, cc,
                 " ".join(_FLAGS)):
        h.update(b"\0" + str(part).encode())
    return h.hexdigest()[:20]


def _build(root: Path, cc: str):
    """The extension module, compiled into ``root/_mm_fastcall-<key>/`` if not there yet; or the
    reason (str) it cannot be: no Python or NumPy headers, or the compiler failed."""
    source = c_api.template("fastcall.c.in").encode()
    include = Path(sysconfig.get_paths()["include"])
    key = _key(source, cc, include)
    if key in _loaded:
        return _loaded[key]
    if not (include / "Python.h").is_file():
        return _loaded.setdefault(key, f"no Python headers in {include}")
    directory = Path(root) / f"{_MODULE}-{key}"
    target = directory / f"{_MODULE}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"
    if not target.is_file():
        reason = _compile(directory, target, source, cc, include)
        if reason is not None:
            return _loaded.setdefault(key, reason)
    spec = importlib.util.spec_from_file_location(_MODULE, target,
                                                  loader=importlib.machinery.ExtensionFileLoader(_MODULE, str(target)))
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except ImportError as exc:  # a broken file (e.g. left by an older, non-atomic build): set aside
        try:
            os.replace(target, target.with_name(f".{target.name}.broken-{secrets.token_hex(4)}"))
        except OSError:
            pass  # another process set it aside first
        return _loaded.setdefault(key, f"the extension {target} could not be imported ({exc}); "
                                       "set aside, the next process rebuilds it")
    return _loaded.setdefault(key, module)


def _compile(directory: Path, target: Path, source: bytes, cc: str, include: Path):
    """Compile ``source`` into ``target`` as the library's build does: everything in a private
    staging directory (the source too: a shared ``fastcall.c`` rewritten by a concurrent builder
    could be read half-written and compile, empty, into a module without ``PyInit``), then one
    atomic rename. Returns ``None``, or the reason the compiler failed."""
    directory.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{_MODULE}-", dir=directory))
    try:
        (staging / "fastcall.c").write_bytes(source)
        library = staging / target.name
        command = [cc, *_FLAGS, f"-I{include}", f"-I{np.get_include()}", "-o", str(library),
                   str(staging / "fastcall.c")]
        try:
            run = subprocess.run(command, capture_output=True, text=True)
        except OSError as exc:
            return f"C compiler {cc!r} not usable: {exc}"
        if run.returncode != 0:
            return f"compiling the extension failed: {run.stderr.strip()[-500:]}"
        os.replace(library, target)  # atomic: a reader sees the old complete file or the new one
        return None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def fastcall_module(root, cc: str = "cc"):
    """The ``_mm_fastcall`` module (built under ``root``, e.g. a library's build directory, once per
    interpreter, NumPy and source; loaded once per process), or
    ``None`` where it cannot be built (see :func:`fastcall_unavailable`)."""
    with _lock:
        built = _build(Path(root), cc)
    return None if isinstance(built, str) else built


def fastcall_unavailable(root, cc: str = "cc") -> str | None:
    """Why :func:`fastcall_module` gives ``None`` (e.g. no Python headers), or ``None`` when it is available."""
    with _lock:
        built = _build(Path(root), cc)
    return built if isinstance(built, str) else None


def fast_law(library, p: np.ndarray, fallback):
    """A ``Law`` calling ``<model>_control`` of the loaded ``library`` with ``p``, or ``None``.

    ``fallback(q, z, yd, yd_dot, yd_ddot, out=None)`` gets every call the extension does not
    take itself. The Law holds the function's address, not the library: ``library.close()``
    closes it first (later calls go to the fallback), so the library can still be unloaded.
    """
    module = fastcall_module(library.path)
    if module is None or library.closed:
        return None
    dims = library.interface["dimensions"]
    address = ctypes.cast(library.cdll[f"{library.name}_control"], ctypes.c_void_p).value
    law = module.Law(address, dims["nq"], dims["nz"], dims["ny"], dims["n_conditions"], p, fallback)
    library.on_close(law)
    return law
