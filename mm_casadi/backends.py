"""Integrators of the closed loop as backends, registered by name; the checked request they get (:class:`Run`).

The engine (:func:`mm_casadi.simulate`) checks the arguments once into a :class:`Run` and hands it
to the backend registered under ``method``; it imports no backend. CasADi's CVODES and RK4 are
registered by :mod:`mm_casadi.continuous`, the compiled RK4 and DOP853 by :mod:`mm_casadi.compiled`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["Run", "Backend", "register_backend", "backend", "backend_names", "available_memory"]


def available_memory() -> int:
    """Bytes of physical memory available now (1 GiB when unknown)."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 1 << 30


@dataclass(frozen=True, eq=False)
class Run:
    """One checked simulation request (built by :func:`mm_casadi.simulate`, read by the backends).

    ``x0`` is ``(q0, z0, ξ0)``; ``noise_std`` the standard deviations on ``(q, z)`` or None;
    ``n_steps`` steps of ``h`` [s] (the RK4 or hold step), every ``decimation``-th an output
    sample (every ``dt``, or ``output_dt`` when given). One mode of a hybrid law's run (:mod:`mm_casadi.hybrid`) starts at
    ``t0`` [s] and ends at the first sample where ``guard`` is met: ``guard(X, times)`` gives,
    for states ``X`` (nx + n_state, N), the index of the first such column or None.
    """

    plant: object
    law: object
    trajectory: object
    loop: object
    method: str
    t_final: float
    dt: float
    h: float
    n_steps: int
    decimation: int
    x0: np.ndarray
    rtol: float
    atol: float
    chunk: int
    u_max: np.ndarray | None
    noise_std: np.ndarray | None
    seed: int
    preflight: bool
    t0: float = 0.0
    guard: object = None
    output_dt: float | None = None

    @property
    def nx(self) -> int:
        """Size of the plant's state ``(q, z)``."""
        return self.plant.nq + self.plant.nz

    def noise(self, rows: int) -> np.ndarray:
        """Measurement noise (rows, nx + n_state) drawn once per sample (zeros without noise;
        the law's own state is not measured)."""
        n = self.nx + self.law.n_state
        if self.noise_std is None:  # a read-only view: no memory however long the run
            return np.broadcast_to(np.zeros(n), (rows, n))
        noise = np.random.default_rng(self.seed).normal(size=(rows, n))
        noise *= np.r_[self.noise_std, np.zeros(self.law.n_state)]
        return noise


class Backend(Protocol):
    """An integrator of the closed loop: ``simulate(run) -> SimulationResult``.

    It refuses (``ValueError`` naming what) the parts of a :class:`Run` it does not support;
    ``hybrid`` says whether it runs the modes of a hybrid law (a run's ``t0`` and ``guard``).
    """

    hybrid: bool

    def simulate(self, run: Run):
        ...


_BACKENDS: dict = {}


def register_backend(name: str, backend: Backend) -> None:
    """Make ``backend`` the integrator of ``simulate(..., method=name)``."""
    _BACKENDS[name] = backend


def backend_names() -> tuple:
    """The registered methods."""
    return tuple(_BACKENDS)


def backend(name: str) -> Backend:
    """The backend registered as ``name``.

    Raises
    ------
    ValueError
        An unknown method (the registered ones are listed).
    """
    if name not in _BACKENDS:
        raise ValueError(f"method must be one of {', '.join(repr(n) for n in _BACKENDS)}, got {name!r}")
    return _BACKENDS[name]
