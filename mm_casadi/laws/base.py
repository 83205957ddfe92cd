"""What a control law is to the rest of the package: the :class:`ControlLaw` interface.

Simulation (continuous and sampled), the stop rules, code generation, scenario files, results
and the command line talk to a law through this interface only. A law is

- a model and an output choice (``robot``, ``outputs``) with its regularity conditions and
  policy (``conditions``, ``policy``, ``thresholds``: one threshold per condition, by name);
- a state of its own ``ξ`` (``n_state``, ``state_names``, ``initial_state``; none for a static law);
- runtime parameters by name (``parameter_names``, ``parameters``: the gains);
- the trajectory terms it needs (``trajectory_terms``, ``reference(trajectory)``: a
  ``t -> terms`` Function; the desired outputs and their derivatives, or anything else, e.g.
  a desired orientation with its angular velocity and acceleration);
- the symbolic law ``(q, z, ξ, *terms, *parameters) -> (u, ξ̇, margins)`` as a CasADi Function
  (``symbolic_law``), optionally followed by a stage that is not an SX expression
  (``final_stage``, e.g. a QP on the torque limits: a CasADi solver Function);
- optionally hybrid: ``modes`` and ``transitions`` (a guard and a reset of ``ξ``);
- its error dynamics (``error_order``, ``poles()``, ``closed_form(result, trajectory)``) and its
  pre-flight (``preflight(...)``, typed errors before a run).

A new law expressible in SX is one subclass that builds ``symbolic_law`` and says its error
dynamics; ``tests/law_integral.py`` is one, written in the tests.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SingularConfigurationError, TorqueLimitError
from ..margins import first_singular
from ..regularity.preflight import preflight
from ..validation import as_vector

__all__ = ["ControlLaw", "TrajectoryTerm", "Transition", "OUTPUT_TERMS", "RK4_STABILITY"]

#: |λ| dt beyond which classical RK4 is unstable on the error poles (real axis −2.785, imaginary ±2.83).
RK4_STABILITY = 2.78

#: The names of the desired outputs and their derivatives, in order (``yd``, ``yd_dot``, …).
OUTPUT_TERMS = ("yd", "yd_dot", "yd_ddot", "yd_dddot")


@dataclass(frozen=True)
class TrajectoryTerm:
    """One input of a law taken from the desired trajectory: ``name``, ``size`` and ``unit``."""

    name: str
    size: int
    unit: str = ""


@dataclass(frozen=True)
class Transition:
    """A switch of a hybrid law from mode ``source`` to ``target``.

    ``guard`` is a Function ``(q, z, xi, t) -> g`` (scalar); the switch happens at the first
    output sample where ``g ≤ 0`` (resolution ``dt``, as the stop rules). ``reset``
    ``(q, z, xi, u) -> xi`` sets the law's state at the switch from the switching state and the
    input ``u`` the source mode applied there (None: ``ξ`` is kept).
    """

    source: str
    target: str
    guard: ca.Function
    reset: ca.Function | None = None


class ControlLaw(abc.ABC):
    """The interface of a control law (abstract base; see the module docstring).

    Subclasses set the attributes ``robot``, ``outputs``, ``policy``, ``thresholds`` (one per
    condition of ``outputs.conditions``) and :attr:`symbolic_law`, the class attributes
    ``parameter_names`` (with an attribute of each name holding its value) and ``error_order``,
    and implement :meth:`poles` and :meth:`closed_form`.
    """

    #: Names of the runtime parameters (gains), each an attribute holding a read-only array.
    parameter_names: tuple = ()
    #: Labels of the entries of the law's own state ξ.
    state_names: tuple = ()
    #: Order of the error dynamics each output obeys with an exact model.
    error_order: int = 2
    #: Optional arguments a scenario file's ``[controller]`` may give: ``(key, keyword)`` pairs
    #: (positive numbers, one or one per output).
    scenario_options: tuple = ()
    #: Modes of a hybrid law (one mode: not hybrid) and its switches.
    modes: tuple = ("tracking",)
    transitions: tuple = ()
    #: The law, set by each law when it is built: a Function
    #: ``(q, z, xi, *terms, *parameters) -> (u, xi_dot, margins)``; ``xi`` and ``xi_dot`` have
    #: ``n_state`` rows (0 for a static law), ``margins`` one per condition.
    symbolic_law: ca.Function = None
    #: A stage after :attr:`symbolic_law` that is not an SX expression, or None: a Function
    #: ``(u, q, z, xi, *terms, *parameters) -> u`` (e.g. ``ca.qpsol`` on the torque limits).
    final_stage = None

    # ------------------------------------------------------------------ state

    @property
    def n_state(self) -> int:
        """Size of the law's own state ξ (0: a static law)."""
        return 0


    def initial_state(self, state0=None) -> np.ndarray:
        """ξ(0) (``n_state``,): ``state0`` checked, or zeros.

        Raises
        ------
        ValueError
            A wrong size or a non-finite entry (named ``state0``).
        """
        if state0 is None:
            return np.zeros(self.n_state)
        return as_vector("state0", state0, self.n_state)

    # ------------------------------------------------------------------ parameters

    @property
    def parameters(self) -> dict:
        """The runtime parameters by name (read-only arrays, one value per output)."""
        return {name: getattr(self, name) for name in self.parameter_names}

    def parameter_values(self) -> list:
        """The parameters as ``ca.DM``, in the order :attr:`symbolic_law` takes them."""
        return [ca.DM(np.asarray(getattr(self, name), float)) for name in self.parameter_names]

    # ------------------------------------------------------------------ conditions and policy

    @property
    def conditions(self) -> tuple:
        """The law's regularity conditions (:class:`~mm_casadi.margins.Condition`), in margin order."""
        return self.outputs.conditions

    def threshold(self, condition: str) -> float:
        """The threshold of the condition named ``condition``.

        Raises
        ------
        KeyError
            No condition of that name (the law's conditions are listed).
        """
        names = [c.name for c in self.conditions]
        if condition not in names:
            raise KeyError(f"{self.robot.name}: no condition {condition!r} (conditions: {', '.join(names)})")
        return float(self.thresholds[names.index(condition)])

    def singular_error(self, index: int, value: float, time=None) -> SingularConfigurationError:
        """The error for condition ``index`` at margin ``value``."""
        c = self.conditions[index]
        meaning = c.meaning
        if c.name == "arm":
            meaning += f"; {self.robot.arm.describe_singularity()}"
        return SingularConfigurationError(c.name, float(value), float(self.thresholds[index]), time,
                                          self.robot.name, meaning, c.unit)

    def check_regular(self, margins, time=None) -> None:
        """Raise :class:`SingularConfigurationError` when a margin is below its threshold (or NaN)."""
        margins = np.asarray(margins, dtype=float).ravel()
        hit = first_singular(margins, self.thresholds)
        if hit is not None:
            raise self.singular_error(hit[1], margins[hit[1]], time)

    def apply_limits(self, u: np.ndarray, time=None) -> np.ndarray:
        """``u`` within the policy's torque limits: clipped, or :class:`TorqueLimitError` (with
        ``"qp"`` the law's torque is within them already)."""
        limits = self.policy.limits(self.robot.nz)
        if limits is None or self.policy.on_torque_limit == "qp":
            return u
        over = np.abs(u) > limits
        if over.any() and self.policy.on_torque_limit == "refuse":
            i = int(np.argmax(over))
            raise TorqueLimitError(self.robot.u_names[i], float(u[i]), float(limits[i]), time, self.robot.name,
                                   self.robot.u_units[i])
        return np.clip(u, -limits, limits)

    def determinants(self, q, z) -> tuple:
        """``(det Φ_m, det Φ_r)`` of the law's decoupling matrix at the rows of ``q`` (N, nq), ``z`` (N, nz)."""
        n = np.shape(q)[0]
        det_m, det_r = self.outputs.functions["dets"].map(n)(np.asarray(q).T)
        return np.asarray(det_m).ravel(), np.asarray(det_r).ravel()

    # ------------------------------------------------------------------ trajectory terms and the law

    @property
    def trajectory_terms(self) -> tuple:
        """The :class:`TrajectoryTerm` inputs of :attr:`symbolic_law`, after ``(q, z, xi)``:
        by default the desired outputs and their first ``error_order`` derivatives."""
        return tuple(TrajectoryTerm(name, self.outputs.ny) for name in OUTPUT_TERMS[:self.error_order + 1])

    def reference(self, trajectory) -> ca.Function:
        """``t -> trajectory terms`` (:attr:`trajectory_terms`) of ``trajectory``.

        The default takes the desired outputs and their derivatives from a
        :class:`~mm_casadi.trajectories.DesiredTrajectory` (the higher ones by automatic
        differentiation); a law with other terms (an orientation, say) overrides it.

        Raises
        ------
        ValueError
            A trajectory with another number of outputs than the law's.
        """
        if trajectory.ny != self.outputs.ny:
            raise ValueError(f"trajectory has {trajectory.ny} outputs, controller expects {self.outputs.ny}")
        t = trajectory.t
        terms = list(trajectory.function(t))
        while len(terms) < len(self.trajectory_terms):
            terms.append(ca.densify(ca.jacobian(terms[-1], t)))
        names = [term.name for term in self.trajectory_terms]
        return ca.Function(f"{trajectory.name}_terms", [t], terms[:len(names)], ["t"], names)

    @property
    def is_sx(self) -> bool:
        """Whether the whole law is one SX graph (it can be expanded and compiled to C)."""
        return self.final_stage is None or self.final_stage.is_a("SXFunction")

    @property
    def hybrid(self) -> bool:
        """Whether the law switches between modes (:attr:`transitions`)."""
        return bool(self.transitions)

    def mode_law(self, mode: str, trajectory, q0) -> tuple:
        """``(law, trajectory)``: the (not hybrid) law active in ``mode`` and the trajectory it
        tracks, for a run of ``trajectory`` from ``q0``; the engine runs the modes in turn.

        A mode's law has the hybrid law's ``n_state`` or none (then ``ξ`` is held in that mode).
        A law that is not hybrid is its only mode: ``(self, trajectory)``.

        Raises
        ------
        KeyError
            No mode of that name.
        """
        if mode not in self.modes:
            raise KeyError(f"{type(self).__name__}: no mode {mode!r} (modes: {', '.join(self.modes)})")
        return self, trajectory

    def check_switch(self, transition, t: float, q, z, xi, trajectory, t_final: float) -> None:
        """The pre-flight of the target mode from the switching state (at time ``t`` [s]): typed
        errors before the run continues. By default nothing is checked."""

    def feedback(self, q, z, xi, t, trajectory) -> tuple:
        """``(u, ξ̇, margins)`` at time ``t`` along ``trajectory`` with the law's parameters
        (symbols or numbers: the closed loops call it on MX, a test on numbers)."""
        terms = self.reference(trajectory)(t)
        terms = list(terms) if isinstance(terms, (tuple, list)) else [terms]
        params = self.parameter_values()
        u, xi_dot, margins = self.symbolic_law(q, z, xi, *terms, *params)
        if self.final_stage is not None:
            u = self.final_stage(u, q, z, xi, *terms, *params)
        return u, xi_dot, margins

    # ------------------------------------------------------------------ error dynamics

    @abc.abstractmethod
    def poles(self) -> np.ndarray:
        """Poles of the error dynamics per output, shape (ny, error_order) complex [1/s]."""

    @abc.abstractmethod
    def closed_form(self, result, trajectory) -> np.ndarray:
        """The errors (N, ny) an exact model must show along ``result`` (a
        :class:`~mm_casadi.results.SimulationResult` of this law tracking ``trajectory``)."""

    def result_gains(self):
        """``(Kp, Kd)`` when the errors obey ``ë + K_d ė + K_p e = 0`` (what a
        :class:`~mm_casadi.results.SimulationResult` keeps for its own closed form), else None."""
        return None

    # ------------------------------------------------------------------ pre-flight

    def check_steps(self, method: str, dt: float) -> None:
        """Refuse gains whose error poles overflow, and an RK4 step they make unstable.

        Raises
        ------
        ValueError
            Naming the fastest pole and the largest stable step.
        """
        poles = self.poles()
        fastest = float(np.abs(poles).max())
        if not np.isfinite(fastest):
            shown = ", ".join(f"{n} = {np.max(v):.3g}" for n, v in self.parameters.items())
            raise ValueError(f"{self.robot.name}: gains {shown} are so large that the error poles overflow")
        if method == "rk4" and fastest * dt > RK4_STABILITY:
            raise ValueError(f"dt = {dt:g} s is too long for RK4 on these gains: the fastest error pole "
                             f"|λ| = {fastest:.4g} 1/s needs |λ| dt ≤ {RK4_STABILITY} (dt ≤ {RK4_STABILITY / fastest:.3g} s)")

    def preflight(self, trajectory, t_final: float, q0, z0=None, method: str = "cvodes", dt: float = 1e-3) -> None:
        """What :func:`~mm_casadi.simulate` checks before a run (typed errors, nothing returned):
        by default :meth:`check_steps` and :func:`~mm_casadi.regularity.preflight` of the task
        from the arm joints of ``q0``.

        Raises
        ------
        ValueError, SingularConfigurationError, UnreachableTargetError
        """
        self.check_steps(method, dt)
        q0 = as_vector("q0", q0, self.robot.nq)
        preflight(self.outputs, trajectory, t_final, q_r0=q0[self.robot.n_platform:], policy=self.policy,
                  raise_on_singular=True)
