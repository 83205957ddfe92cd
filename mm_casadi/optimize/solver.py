"""IPOPT through ``casadi.Opti``, quiet, with failures raised as :class:`OptimizationError`."""
from __future__ import annotations

import weakref

import casadi as ca
from tqdm import tqdm

from ..errors import OptimizationError

__all__ = ["IPOPT_OPTIONS", "solve"]

#: Options every formulation of :mod:`mm_casadi.optimize` passes to IPOPT (quiet, exact Hessian).
IPOPT_OPTIONS = {"print_level": 0, "sb": "yes", "max_iter": 1000, "tol": 1e-8}
#: The IPOPT options each problem was set up with: a re-solve (another branch, a refinement)
#: reuses its solver (the expanded Hessian took seconds to build each time).
_CONFIGURED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def solve(opti: ca.Opti, problem: str, model: str = "", ipopt: dict | None = None,
          progress: str | None = None):
    """Solve ``opti`` with IPOPT; return the solution, or raise with IPOPT's return status.

    Parameters
    ----------
    opti : casadi.Opti
        The formulated problem.
    problem : str
        Its name in errors (``"plan"``, ``"gains"``, ...).
    model : str
        The robot's name in errors.
    ipopt : dict, optional
        IPOPT options over :data:`IPOPT_OPTIONS`.
    progress : str, optional
        Count IPOPT's iterations on a progress bar on stderr with this label (default: silent).

    Raises
    ------
    OptimizationError
        IPOPT did not report success (infeasible, diverging, iteration limit, evaluation
        errors); ``status`` is its return status.
    """
    options = IPOPT_OPTIONS | (ipopt or {})
    if _CONFIGURED.get(opti) != options:  # configuring again rebuilds the expanded derivatives
        opti.solver("ipopt", {"print_time": False, "expand": True}, options)
        _CONFIGURED[opti] = options
    bar = tqdm(desc=progress, unit=" IPOPT iterations", leave=False) if progress else None
    if bar is not None:
        opti.callback(lambda i: bar.update(1))
    try:
        solution = opti.solve()
    except RuntimeError as exc:  # Opti raises on any unsuccessful return
        stats = opti.stats()
        raise OptimizationError(problem, stats.get("return_status", "unknown"),
                                f"after {stats.get('iter_count', '?')} iterations; "
                                + str(exc).strip().splitlines()[-1][:200], model) from None
    finally:
        if bar is not None:
            opti.callback()
            bar.close()
    return solution
