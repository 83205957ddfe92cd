"""Typed errors of the package: every failure names the model and the condition."""

__all__ = ["MMCasadiError", "SingularConfigurationError", "UnreachableTargetError",
           "NonFiniteResultError", "LibraryError", "StructurallySingularError", "ModelError",
           "OutputSpecificationError", "SteeringLimitError"]


class MMCasadiError(Exception):
    """Base class of the package's own errors."""


class SingularConfigurationError(MMCasadiError, ValueError):
    """The decoupling law does not exist here: a regularity margin fell below its threshold.

    Attributes
    ----------
    condition : str
        ``"det_Phi_m"`` or ``"det_Phi_r"``.
    value, threshold : float
        The determinant and the threshold its magnitude fell below.
    time : float or None
        Simulation time [s] when it happened, if known.
    """

    def __init__(self, condition: str, value: float, threshold: float, time=None, model: str = ""):
        self.condition, self.value, self.threshold, self.time = condition, value, threshold, time
        where = f" at t = {time:.6g} s" if time is not None else ""
        who = f"{model}: " if model else ""
        meaning = {"det_Phi_m": "platform block Φ_m singular; for the paper's outputs the "
                                "end-effector is on the wheel axis, x_p = 0",
                   "det_Phi_r": "arm block Φ_r singular; for the RTR arm sin θ3 = 0 or "
                                "l2 + l3 cos θ3 = 0",
                   "det_Phi_m_ext": "extended platform block singular; for a car-like platform "
                                    "det = v x_p / (L cos² β): at rest (v = 0) or the end-effector "
                                    "on the rear-axle line (x_p = 0)",
                   "v": "the platform comes to rest; the extended law is singular at v = 0"}.get(condition, "")
        super().__init__(f"{who}singular configuration{where}: |{condition}| = {abs(value):.3e} "
                         f"< {threshold:.3e}" + (f" ({meaning})" if meaning else ""))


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

    def __init__(self, time: float, point, model: str = ""):
        import numpy as np

        self.condition, self.time, self.point = "unreachable", float(time), np.asarray(point, float)
        who = f"{model}: " if model else ""
        super().__init__(f"{who}desired end-effector {np.round(self.point, 6).tolist()} m is out "
                         f"of the arm's reach at t = {time:.6g} s")


class NonFiniteResultError(MMCasadiError, ValueError):
    """Finite inputs gave a NaN or Inf result (e.g. values so large that the law overflows)."""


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
