"""The hand-written C API over the CasADi-generated code: its templates, status codes and ctypes signatures."""
from __future__ import annotations

import ctypes
import re
from importlib import resources

__all__ = ["STATUS", "render", "template", "status_defines", "bind", "bind_sizes"]

#: Status codes returned by every ``<model>_*`` API call (``<MODEL>_<KEY>`` in C).
STATUS = {
    "OK": 0,
    "SINGULAR_PHI_M": 1,     # the first regularity margin (the platform's) below its threshold
    "SINGULAR_PHI_R": 2,     # the second (the arm's) below its threshold
    "NONFINITE_INPUT": 3,    # NaN or Inf in an input
    "NONFINITE_OUTPUT": 4,   # the law or the integration produced NaN or Inf
    "BAD_ARGUMENT": 5,       # NULL pointer, n < 0, a step, size or count out of range
    "EVAL_FAILED": 6,        # a generated function returned non-zero
    "BAD_PARAMETER": 7,      # an entry of p non-finite or out of bounds (e.g. a gain <= 0)
    "SINGULAR_OTHER": 8,     # a further regularity margin below its threshold
    "INTEGRATION_FAILED": 9,  # the adaptive step fell below its minimum, or max_steps was reached
}

_MEANING = {
    "OK": "success",
    "SINGULAR_PHI_M": "margin 0 below its threshold",
    "SINGULAR_PHI_R": "margin 1 below its threshold",
    "NONFINITE_INPUT": "NaN or Inf in an input",
    "NONFINITE_OUTPUT": "the law or the integration gave NaN or Inf",
    "BAD_ARGUMENT": "NULL pointer, negative count, step, size or option out of range",
    "EVAL_FAILED": "a generated function failed",
    "BAD_PARAMETER": "an entry of p is not finite or out of its bounds",
    "SINGULAR_OTHER": "a margin after the second below its threshold",
    "INTEGRATION_FAILED": "the adaptive step became too small or max_steps was reached",
}

_PLACEHOLDER = re.compile(r"@(\w+)@")


def template(name: str) -> str:
    """Text of ``mm_casadi/templates/<name>`` (package data)."""
    return resources.files("mm_casadi").joinpath("templates", name).read_text()


def render(text: str, values: dict) -> str:
    """``text`` with every ``@key@`` replaced by ``values[key]``; unknown keys raise ``KeyError``."""
    return _PLACEHOLDER.sub(lambda m: str(values[m.group(1)]), text)


def status_defines(name: str) -> str:
    """The ``#define <MODEL>_<KEY> <code>`` lines, each with its meaning."""
    return "\n".join(f"#define {name.upper()}_{key} {code}  /* {_MEANING[key]} */" for key, code in STATUS.items())


_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int)
_lp = ctypes.POINTER(ctypes.c_long)

_SIGNATURES = {
    "default_parameters": (None, [_dp]),
    "parameter_name": (ctypes.c_char_p, [ctypes.c_int]),
    "check_parameters": (ctypes.c_int, [_dp, _ip]),
    "dimensions": (ctypes.c_int, [_lp, ctypes.c_int]),
    "control": (ctypes.c_int, [_dp] * 8),
    # addresses as plain integers: the fast path of CompiledController.torque
    "control_packed": (ctypes.c_int, [ctypes.c_void_p] * 3),
    "law_batch": (ctypes.c_long, [ctypes.c_long] + [_dp] * 6 + [ctypes.c_long, _dp, _dp, _ip]),
    "conditions_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp]),
    "conditions_at_rest_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp]),
    "dets_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp]),
    "margins_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp, _dp, _dp]),
    "outputs": (ctypes.c_int, [_dp, _dp]),
    "outputs_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp]),
    "desired_batch": (ctypes.c_int, [ctypes.c_long, _dp, _dp, _dp, _dp]),
    "plant_step": (ctypes.c_int, [_dp, _dp, _dp, ctypes.c_double, _dp]),
    "simulate": (ctypes.c_int, [_dp, ctypes.c_double, ctypes.c_double, ctypes.c_long, ctypes.c_long,
                                ctypes.c_int, ctypes.c_double, ctypes.c_long, _dp, ctypes.c_long, _dp, _dp,
                                _dp, _lp, _dp, _dp]),
    "rhs": (ctypes.c_int, [ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]),
    "simulate_adaptive": (ctypes.c_int, [_dp, ctypes.c_double, ctypes.c_double, ctypes.c_long, ctypes.c_double,
                                         ctypes.c_double, ctypes.c_long, _dp, ctypes.c_long, _dp, _dp, _dp, _lp,
                                         _dp, _dp, _lp]),
    "casadi_int_size": (ctypes.c_int, []),
    "casadi_real_size": (ctypes.c_int, []),
}


def bind(library: ctypes.CDLL, name: str) -> dict:
    """Declare ``argtypes``/``restype`` of every ``<name>_*`` entry point once; return them by key."""
    functions = {}
    for key, (restype, argtypes) in _SIGNATURES.items():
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
