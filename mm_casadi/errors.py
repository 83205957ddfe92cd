"""Typed errors of the package: every failure names the model and the condition."""
import sys
from pathlib import Path

__all__ = ["MMCasadiError", "SingularConfigurationError", "UnreachableTargetError",
           "NonFiniteResultError", "LibraryError", "TorqueLimitError", "StructurallySingularError", "ModelError",
           "OutputSpecificationError", "SteeringLimitError", "ScenarioFileError", "OptimizationError",
           "UnreachableStartError", "InverseKinematicsError", "JointLimitError", "HybridLawError", "install_hint"]


class MMCasadiError(Exception):
    """Base class of the package's own errors."""


class SingularConfigurationError(MMCasadiError, ValueError):
    """The decoupling law does not exist here: a regularity margin fell below its threshold.

    Attributes
    ----------
    condition : str
        The regularity condition (``"platform"``, ``"arm"``, ``"representation"``, or a
        determinant ``"det_Phi_m"`` / ``"det_Phi_r"``).
    value, threshold : float
        The margin and the threshold its magnitude fell below (in ``unit``).
    time : float or None
        Simulation time [s] when it happened, if known.
    """

    def __init__(self, condition: str, value: float, threshold: float, time=None, model: str = "",
                 meaning: str = "", unit: str = ""):
        self.condition, self.value, self.threshold, self.time = condition, value, threshold, time
        self.meaning, self.unit = meaning, unit
        where = f" at t = {time:.6g} s" if time is not None else ""
        who = f"{model}: " if model else ""
        u = f" {unit}" if unit else ""
        super().__init__(f"{who}singular configuration{where}: {condition} margin |{value:.3e}|{u} "
                         f"< {threshold:.3e}{u}" + (f" ({meaning})" if meaning else ""))


class UnreachableTargetError(MMCasadiError, ValueError):
    """A desired end-effector position is out of the arm's reach: no joint solution exists.

    Attributes
    ----------
    condition : str
        Always ``"unreachable"`` (as :class:`SingularConfigurationError`'s ``condition``).
    time : float
        First sampled time [s] at which the target is out of reach.
    point : numpy.ndarray
        The target ``(x_p, y_p, z_p)`` in the platform frame [m].
    """

    def __init__(self, time: float, point, model: str = "", *, labels=(), units=(), miss=None, closest=None):
        import numpy as np

        self.condition, self.time, self.point = "unreachable", float(time), np.asarray(point, float)
        self.miss, self.closest = miss, None if closest is None else np.asarray(closest, float)
        who = f"{model}: " if model else ""
        if labels:
            target = ", ".join(f"{n} = {v:.6g}" + (f" {u}" if u else "") for n, v, u in
                               zip(labels, self.point, tuple(units) + ("",) * len(labels)))
            what = f"desired arm outputs ({target})"
        else:
            what = f"desired end-effector {np.round(self.point, 6).tolist()} m"
        detail = "" if miss is None else (f" (out of reach: the closest the arm gets within its joint limits "
                                          f"misses by {miss:.3g}, at joints {np.round(self.closest, 4).tolist()})")
        super().__init__(f"{who}{what} is out of the arm's reach at t = {time:.6g} s{detail}")


class InverseKinematicsError(MMCasadiError, ValueError):
    """Inverse kinematics did not converge from any of its seeds (the target may be reachable).

    Attributes
    ----------
    time : float
        Time of the target [s].
    point : numpy.ndarray
        The target ``y2_d``.
    seeds : int
        How many starting joints were tried.
    residual : float
        The smallest remaining ``|y2 − y2_d|∞`` [m or rad].
    closest : numpy.ndarray
        The joints where it remained.
    """

    def __init__(self, time, point, model, labels, units, seeds, residual, closest):
        import numpy as np

        self.condition, self.time, self.point = "inverse_kinematics", float(time), np.asarray(point, float)
        self.seeds, self.residual, self.closest = int(seeds), float(residual), np.asarray(closest, float)
        target = ", ".join(f"{n} = {v:.6g}" + (f" {u}" if u else "") for n, v, u in zip(labels, self.point, units))
        super().__init__(f"{model}: inverse kinematics did not converge from these {seeds} seeds for ({target}) at "
                         f"t = {time:.6g} s: the best residual {residual:.3g} at joints "
                         f"{np.round(self.closest, 4).tolist()}; give the arm joints nearer a solution")


class NonFiniteResultError(MMCasadiError, ValueError):
    """Finite inputs gave a NaN or Inf result (e.g. values so large that the law overflows)."""


class HybridLawError(MMCasadiError, ValueError):
    """A hybrid law (modes and switches) in a run that cannot switch modes: a compiled backend
    or a sampled loop, or a mode's law whose state does not fit the hybrid law's."""


class LibraryError(MMCasadiError, RuntimeError):
    """A compiled library is missing, stale, foreign or corrupt, or a C call failed."""


class ModelError(MMCasadiError, ValueError):
    """A robot description that cannot give valid dynamics: a wrong invariant-coordinate
    declaration, a singular inertia matrix, an unknown joint type, a broken URDF chain."""


class OutputSpecificationError(MMCasadiError, ValueError):
    """An output choice that does not fit the robot: wrong counts, unknown frames or joints,
    ``y2`` depending on the platform coordinates."""


class StructurallySingularError(MMCasadiError, ValueError):
    """Φ is rank-deficient at every state: no static decoupling law exists for this output choice.

    Attributes
    ----------
    rank, size : int
        Generic rank of Φ and its size.
    unseen : tuple of str
        Inputs (auxiliary velocities) that no output sees at first order, e.g. a steering rate.
    """

    def __init__(self, message: str, rank: int, size: int, unseen=()):
        self.rank, self.size, self.unseen = rank, size, tuple(unseen)
        super().__init__(message)


class TorqueLimitError(MMCasadiError, ValueError):
    """The law asks an actuator for more than its limit (policy ``on_torque_limit="refuse"``).

    Attributes
    ----------
    actuator : str
        Its name (``robot.u_names``); ``value``, ``limit`` in N m or N; ``time`` [s] or None.
    """

    def __init__(self, actuator: str, value: float, limit: float, time=None, model: str = "", unit: str = ""):
        self.condition, self.actuator, self.value, self.limit, self.time = "torque_limit", actuator, value, limit, time
        self.unit = unit
        where = f" at t = {time:.6g} s" if time is not None else ""
        who = f"{model}: " if model else ""
        u = f" {unit}" if unit else ""
        super().__init__(f"{who}torque limit{where}: |{actuator}| = {abs(value):.4g}{u} > {limit:.4g}{u}")


class JointLimitError(MMCasadiError, ValueError):
    """A joint beyond its speed or position limit (a URDF's ``velocity`` or ``lower``/``upper``).

    Attributes
    ----------
    condition : {"velocity_limit", "position_limit"}
    joint : str
        The joint's coordinate name; ``value``, ``limit`` in its unit (``unit``); ``time`` [s] or None.
    """

    def __init__(self, condition: str, joint: str, value: float, limit: float, unit: str, time=None,
                 model: str = ""):
        self.condition, self.joint, self.value, self.limit, self.unit, self.time = \
            condition, joint, value, limit, unit, time
        where = f" at t = {time:.6g} s" if time is not None else ""
        who = f"{model}: " if model else ""
        if condition == "velocity_limit":
            detail = f"|d{joint}/dt| = {abs(value):.4g} {unit} > {limit:.4g} {unit}"
        else:
            detail = f"{joint} = {value:.4g} {unit} outside [{limit[0]:.4g}, {limit[1]:.4g}] {unit}"
        super().__init__(f"{who}{condition.replace('_', ' ')}{where}: {detail}")


class SteeringLimitError(MMCasadiError, ValueError):
    """A reference needs a steering angle beyond the platform's stop, ``|β| > β_max``.

    Attributes
    ----------
    condition : str
        Always ``"beta_max"``.
    value, limit : float
        The steering angle needed and the stop [rad].
    time : float
        First time it is needed [s].
    """

    def __init__(self, value: float, limit: float, time: float, model: str = ""):
        self.condition, self.value, self.limit, self.time = "beta_max", float(value), float(limit), float(time)
        who = f"{model}: " if model else ""
        super().__init__(f"{who}the reference needs a steering angle |β| = {abs(value):.4g} rad beyond "
                         f"the stop beta_max = {limit:.4g} rad at t = {time:.6g} s")


class ScenarioFileError(MMCasadiError, ValueError):
    """A scenario file that cannot describe a run: bad syntax, an unknown key, a wrong type, an
    impossible value, an unsafe expression, or a robot, task or start the package refuses.

    Attributes
    ----------
    key : str
        Key path of the offending entry (``"arm.mount[2]"``; ``""`` for the whole file).
    path : str
        The file (``""`` for a document given as data).
    line : int or None
        Line in the file, where the parser or the key's position gives it.
    """

    def __init__(self, key: str, message: str, path: str = "", line: int | None = None):
        self.key, self.path, self.line, self.reason = key, str(path), line, message
        where = f"{path}:{line}: " if path and line else (f"{path}: " if path else "")
        super().__init__(f"{where}{key}: {message}" if key else f"{where}{message}")


class OptimizationError(MMCasadiError, RuntimeError):
    """IPOPT did not return a usable solution: the plan, start, gains or design is not made.

    Attributes
    ----------
    problem : str
        Which optimisation failed (``"plan"``, ``"start"``, ``"gains"``, ``"design"``, ...).
    status : str
        IPOPT's return status, e.g. ``"Infeasible_Problem_Detected"``,
        ``"Maximum_Iterations_Exceeded"``.
    """

    def __init__(self, problem: str, status: str, detail: str = "", model: str = ""):
        self.problem, self.status = problem, str(status)
        who = f"{model}: " if model else ""
        super().__init__(f"{who}{problem} optimisation failed: IPOPT returned {self.status}"
                         + (f" ({detail})" if detail else ""))


class UnreachableStartError(UnreachableTargetError):
    """No arm configuration reaches the desired arm outputs at the start, ``y2_d(0)``.

    Attributes
    ----------
    labels : tuple of str
        Names of the arm outputs (e.g. ``("x_p", "y_p", "z_p")``).
    point, closest : numpy.ndarray
        The target ``y2_d(0)`` and the nearest reachable value of the arm outputs.
    distance : float
        ``|point − closest|``, how far the target lies outside the reach (output units).
    """

    def __init__(self, labels, point, closest, model: str = ""):
        import numpy as np

        super().__init__(0.0, point, model)
        self.labels, self.closest = tuple(labels), np.asarray(closest, float)
        self.distance = float(np.linalg.norm(self.point - self.closest))
        who = f"{model}: " if model else ""
        names = ", ".join(self.labels)
        self.args = (f"{who}start target ({names}) = {np.round(self.point, 6).tolist()} is out of "
                     f"the arm's reach: the nearest reachable ({names}) is "
                     f"{np.round(self.closest, 6).tolist()}, {self.distance:.4g} away",)


def install_hint(extra: str) -> str:
    """The command that installs the optional dependencies ``mm_casadi[extra]`` into the running
    interpreter: from a source checkout (an editable install), ``pip install -e`` of that checkout,
    which ``pip install 'mm_casadi[extra]'`` cannot do from there."""
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file():
        return f"{sys.executable} -m pip install -e '{root}[{extra}]' (or `make install` in {root})"
    return f"{sys.executable} -m pip install 'mm_casadi[{extra}]'"
