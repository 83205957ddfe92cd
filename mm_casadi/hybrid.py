"""Hybrid laws in the engine: the modes run in turn in one :func:`~mm_casadi.simulate` call.

A hybrid :class:`~mm_casadi.laws.ControlLaw` declares ``modes`` (the first is the initial one) and
``transitions`` (source, target, guard ``(q, z, ξ, t) -> g``, reset ``(q, z, ξ, u) -> ξ``). The
engine runs the law of the current mode (:meth:`~mm_casadi.laws.ControlLaw.mode_law`) on the
registered backend with a guard: the mode ends at the first output sample where a guard of one
of its transitions is ``≤ 0`` (the sample grid's resolution ``dt``, like the stop rules). At that
sample the target mode's pre-flight runs (:meth:`~mm_casadi.laws.ControlLaw.check_switch`), ξ
is reset from the switching state and the source's input there, and the target mode continues
from the same state and time. The result is one :class:`~mm_casadi.results.SimulationResult`
with the hybrid law's outputs against the task on every sample, the margins of the mode active
at each sample, ``mode`` per sample and ``switches``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .backends import backend
from .errors import HybridLawError
from .results import SingularityEvent, Switch, result_from_states

__all__ = ["simulate_hybrid"]


def _guard(transitions, nq: int, nx: int, n_state: int, held):
    """``(X, times) -> (index, event)`` past the first column of ``X`` where a guard of
    ``transitions`` is ≤ 0 (the switching column is kept), or None; the event's ``condition`` is
    ``"switch"`` and its ``message`` the target mode."""
    def guard(X, times):
        n = X.shape[1]
        xi = X[nx:] if n_state else np.repeat(held[:, None], n, axis=1)
        G = np.array([np.asarray(tr.guard.map(n)(X[:nq], X[nq:nx], xi, np.asarray(times)[None, :])).ravel()
                      for tr in transitions])
        with np.errstate(invalid="ignore"):
            met = G <= 0
        if not met.any():
            return None
        i = int(np.argmax(met.any(axis=0)))
        j = int(np.argmax(met[:, i]))
        return i + 1, SingularityEvent("switch", float(times[i]), float(G[j, i]), transitions[j].target)
    return guard


def simulate_hybrid(run):
    """The checked run (:class:`~mm_casadi.backends.Run`) of a hybrid law, mode after mode.

    Raises
    ------
    HybridLawError
        A mode's law whose state is neither the hybrid law's nor empty, or that is another
        hybrid law (a mode's law may be the hybrid law itself: its own symbolic law runs).
    SingularConfigurationError, UnreachableTargetError, ...
        The hybrid law's pre-flight (with ``run.preflight``), or a target mode's at a switch.
    """
    law, plant, trajectory = run.law, run.plant, run.trajectory
    nq, nx, n_state = plant.nq, run.nx, law.n_state
    if run.preflight:
        law.preflight(trajectory, run.t_final, run.x0[:nq], run.x0[nq:nx], run.method, run.dt)
    mode, x, done, pieces, switches = law.modes[0], run.x0, 0, [], []
    while True:
        active, tracked = law.mode_law(mode, trajectory, run.x0[:nq])
        if active.n_state not in (0, n_state) or (active.hybrid and active is not law):
            raise HybridLawError(f"{type(law).__name__}: mode {mode!r}'s law {type(active).__name__} has "
                                 f"{active.n_state} states (the hybrid law {n_state}) or switches itself")
        leaving = tuple(tr for tr in law.transitions if tr.source == mode)
        held = x[nx:]
        piece = dataclasses.replace(
            run, law=active, trajectory=tracked, n_steps=run.n_steps - done, t0=run.t0 + run.dt * done,
            x0=x if active.n_state else x[:nx], preflight=False,
            guard=_guard(leaving, nq, nx, active.n_state, held) if leaving else None)
        result = backend(run.method).simulate(piece)
        switching = result.event is not None and result.event.condition == "switch"
        xi = result.controller_state if active.n_state else np.repeat(held[None, :], result.t.size, axis=0)
        k = result.t.size - 1 if switching else result.t.size  # the switching sample is the target's
        pieces.append((law.modes.index(mode), result, xi, k))
        steps = round((result.t[-1] - piece.t0) / run.dt)  # the steps this mode took
        if not switching:
            break
        target = result.event.message
        transition = next(tr for tr in leaving if tr.target == target)
        q_s, z_s, xi_s, u_s = result.q[-1], result.z[-1], xi[-1], result.u[-1]
        xi_new = xi_s if transition.reset is None else \
            np.asarray(transition.reset(q_s, z_s, xi_s, u_s), float).ravel()
        law.check_switch(transition, float(result.t[-1]), q_s, z_s, xi_new, trajectory, run.t_final)
        switches.append((float(result.t[-1]), mode, target, tuple(float(v) for v in u_s)))
        done += steps
        x, mode = np.concatenate([q_s, z_s, xi_new]), target
        if done >= run.n_steps:  # switched on the last sample: the target mode holds it alone
            pieces.append((law.modes.index(mode), None, xi_new[None, :], 1))
            break
    return _assemble(run, pieces, switches)


def _assemble(run, pieces, switches):
    """One result of the pieces ``(mode index, result, ξ rows, samples kept)``: the hybrid law's
    outputs against the task on every sample, each mode's own margins and inputs."""
    law, plant = run.law, run.plant
    last = pieces[-1]
    if last[1] is None:  # a switch on the last sample: that sample is the target mode's, with its law's input
        active, tracked = law.mode_law(law.modes[last[0]], run.trajectory, run.x0[:plant.nq])
        previous = pieces[-2][1]
        X = np.r_[previous.q[-1], previous.z[-1], last[2][0] if active.n_state else []][None, :]
        pieces[-1] = (last[0], result_from_states(plant, active, tracked, previous.t[-1:], X, run.method), last[2], 1)
    keep = [(m, r, xi[:k], slice(0, k)) for m, r, xi, k in pieces]
    t = np.concatenate([r.t[s] for _, r, _, s in keep])
    X = np.hstack([np.vstack([np.hstack([r.q[s], r.z[s]]) for _, r, _, s in keep]),
                   np.vstack([xi for _, _, xi, _ in keep])])
    u = np.vstack([r.u[s] for _, r, _, s in keep])
    result = result_from_states(plant, law, run.trajectory, t, X, run.method, pieces[-1][1].event, u)
    starts = np.cumsum([s.stop for _, _, _, s in keep])[:-1]  # each switching sample: the target's first
    switches = tuple(Switch(time, source, target, u_before, tuple(float(v) for v in u[k]))
                     for (time, source, target, u_before), k in zip(switches, starts))
    return dataclasses.replace(
        result, det_Phi_m=np.concatenate([r.det_Phi_m[s] for _, r, _, s in keep]),
        det_Phi_r=np.concatenate([r.det_Phi_r[s] for _, r, _, s in keep]), modes=tuple(law.modes),
        mode=np.concatenate([np.full(s.stop, m) for m, _, _, s in keep]), switches=tuple(switches))
