"""The hand-written C API over the CasADi-generated code: its templates, status codes and ctypes signatures
(parsed from the header templates' prototypes: one description of the interface)."""
from __future__ import annotations

import ctypes
import re
from importlib import resources

from .errors import LibraryError

__all__ = ["API_VERSION", "SUCCESS", "STATUS", "STATUS_CODES", "STATUS_ALIASES", "STATUS_NAMES", "status_name", "status_strings", "render", "template", "status_defines", "bind", "bind_sizes", "prototypes"]

#: Version of the C interface (``<MODEL>_API_VERSION``): 2 has one SINGULAR status (the failing
#: condition by index and name through ``<model>_singular_condition``/``<model>_condition_name``),
#: ``<model>_status_string`` and the extended (stateful) law's entry points.
API_VERSION = 2

#: Status codes returned by every ``<model>_*`` API call (``<MODEL>_<KEY>`` in C), with their meaning.
STATUS_CODES = {
    "OK": (0, "success"),
    "SINGULAR": (1, "a regularity margin below its threshold, or changed in sign"),
    "NONFINITE_INPUT": (3, "NaN or Inf in an input"),
    "NONFINITE_OUTPUT": (4, "the law or the integration gave NaN or Inf"),
    "BAD_ARGUMENT": (5, "NULL pointer, negative count, step, size or option out of range"),
    "EVAL_FAILED": (6, "a generated function failed"),
    "BAD_PARAMETER": (7, "an entry of p is not finite or out of its bounds"),
    "INTEGRATION_FAILED": (9, "the adaptive step became too small or max_steps was reached"),
    "LIMITED": (10, "success with torque limits active: u is the torque QP's solution, on a limit"),
}
#: Statuses after which every output is written (LIMITED: success, with the torque QP's limits active).
SUCCESS = (0, 10)
#: Names of interface version 1, kept as aliases (2 and 8 are no longer returned).
STATUS_ALIASES = {"SINGULAR_PHI_M": "SINGULAR", "SINGULAR_PHI_R": "SINGULAR", "SINGULAR_OTHER": "SINGULAR"}
#: Every status name (aliases included) -> its code.
STATUS = {**{k: code for k, (code, _) in STATUS_CODES.items()},
          **{old: STATUS_CODES[new][0] for old, new in STATUS_ALIASES.items()}}
#: Code -> name (the current names only).
STATUS_NAMES = {code: k for k, (code, _) in STATUS_CODES.items()}


def status_name(code: int) -> str:
    """The name of a status code (``"unknown"`` for a code the API never returns)."""
    return STATUS_NAMES.get(int(code), "unknown")


_PLACEHOLDER = re.compile(r"@(\w+)@")


def template(name: str) -> str:
    """Text of ``mm_casadi/templates/<name>`` (package data)."""
    return resources.files("mm_casadi").joinpath("templates", name).read_text()


def render(text: str, values: dict) -> str:
    """``text`` with every ``@key@`` replaced by ``values[key]``; unknown keys raise ``KeyError``."""
    return _PLACEHOLDER.sub(lambda m: str(values[m.group(1)]), text)


def status_defines(name: str) -> str:
    """The ``#define <MODEL>_<KEY> <code>`` lines with their meanings, then the aliases."""
    N = name.upper()
    lines = [f"#define {N}_{key} {code}  /* {meaning} */" for key, (code, meaning) in STATUS_CODES.items()]
    lines += [f"#define {N}_{old} {N}_{new}  /* interface version 1's name */" for old, new in STATUS_ALIASES.items()]
    return "\n".join(lines)


def status_strings() -> str:
    """C ``case`` lines of ``<model>_status_string``."""
    return "\n".join(f'    case {code}: return "{key}: {meaning}";' for key, (code, meaning) in STATUS_CODES.items())


_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int)
_lp = ctypes.POINTER(ctypes.c_long)

#: The ctypes type of each C type the header's prototypes use.
_CTYPES = {"void": None, "int": ctypes.c_int, "long": ctypes.c_long, "double": ctypes.c_double,
           "const char*": ctypes.c_char_p, "double*": _dp, "const double*": _dp, "int*": _ip, "long*": _lp}
#: The header templates that declare the API (the one description of its prototypes).
HEADER_TEMPLATES = ("api.h.in", "api_static.h.in", "api_state.h.in", "api_trajectory.h.in")
#: Entry points whose pointers ctypes passes as plain addresses (``c_void_p``): the fast paths.
_ADDRESSES = ("control_packed", "rhs")
_PROTOTYPE = re.compile(r"^((?:const )?\w+\*?) @name@_(\w+)\(([^)]*)\);", re.M)


def prototypes() -> dict:
    """``{key: (C return type, [C argument types])}`` of every ``<model>_<key>`` the header
    templates declare (:data:`HEADER_TEMPLATES`), parsed from their text."""
    found = {}
    for name in HEADER_TEMPLATES:
        for ret, key, args in _PROTOTYPE.findall(template(name)):
            kinds = [] if args.strip() in ("", "void") else \
                [re.sub(r"\s+(?=\*)|\s*\w+$", "", " ".join(a.split())) for a in args.split(",")]
            found[key] = (ret, kinds)
    return found


def _signatures() -> dict:
    """``{key: (restype, argtypes)}`` for ctypes, from :func:`prototypes` (the header is the one
    description; :data:`_ADDRESSES` take addresses), and CasADi's two size queries."""
    signatures = {}
    for key, (ret, args) in prototypes().items():
        argtypes = [ctypes.c_void_p if key in _ADDRESSES and t.endswith("*") else _CTYPES[t] for t in args]
        signatures[key] = (_CTYPES[ret], argtypes)
    return signatures | {"casadi_int_size": (ctypes.c_int, []), "casadi_real_size": (ctypes.c_int, [])}


_SIGNATURES = _signatures()


#: Entry points that follow the compiled trajectory (absent from code generated without one).
TRAJECTORY_FUNCTIONS = ("desired_batch", "desired_terms", "rhs", "simulate", "simulate_adaptive")
#: Entry points of a static law only (a law with a state of its own has ``control_state``).
STATIC_FUNCTIONS = ("control", "control_packed", "law_batch")


class Functions(dict):
    """The bound entry points by key; asking for one the library lacks says why."""

    def __init__(self, name: str, trajectory: bool, static: bool = True):
        super().__init__()
        self.name, self.trajectory, self.static = name, trajectory, static

    def __missing__(self, key):
        if key in TRAJECTORY_FUNCTIONS and not self.trajectory:
            raise LibraryError(f"{self.name}: {self.name}_{key} follows a compiled trajectory, and this library "
                               "was generated without one: compile_controller(controller, trajectory)")
        if key in STATIC_FUNCTIONS and not self.static:
            raise LibraryError(f"{self.name}: {self.name}_{key} is the static law's; this law has a state of "
                               f"its own: {self.name}_control_state")
        raise LibraryError(f"{self.name}: the library has no entry point {self.name}_{key}")


def bind(library: ctypes.CDLL, name: str, trajectory: bool = True, static: bool = True) -> Functions:
    """Declare ``argtypes``/``restype`` of every ``<name>_*`` entry point once; return them by key
    (without ``trajectory``, the library lacks :data:`TRAJECTORY_FUNCTIONS`; without ``static``,
    :data:`STATIC_FUNCTIONS`)."""
    functions = Functions(name, trajectory, static)
    for key, (restype, argtypes) in _SIGNATURES.items():
        if (key in TRAJECTORY_FUNCTIONS and not trajectory) or (key in STATIC_FUNCTIONS and not static):
            continue
        function = getattr(library, f"{name}_{key}")
        function.restype, function.argtypes = restype, argtypes
        functions[key] = function
    return functions


def bind_sizes(library: ctypes.CDLL, name: str, function: str) -> dict:
    """Shapes of the inputs and outputs of the generated ``<name>_<function>``, from the
    library's own ``_n_in``/``_n_out``/``_sparsity_in``/``_sparsity_out`` exports."""
    ll, llp = ctypes.c_longlong, ctypes.POINTER(ctypes.c_longlong)
    shapes = {}
    for side in ("in", "out"):
        count = getattr(library, f"{name}_{function}_n_{side}")
        count.restype, count.argtypes = ll, []
        sparsity = getattr(library, f"{name}_{function}_sparsity_{side}")
        sparsity.restype, sparsity.argtypes = llp, [ll]
        shapes[side] = [[int(sparsity(i)[0]), int(sparsity(i)[1])] for i in range(count())]
    return shapes
