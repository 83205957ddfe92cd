"""Typed errors of the package: every failure names the model and the condition."""

__all__ = ["MMCasadiError", "SingularConfigurationError", "LibraryError"]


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
        meaning = {"det_Phi_m": "end-effector on the wheel axis (x_p = 0)",
                   "det_Phi_r": "arm singular (sin θ3 = 0 or l2 + l3 cos θ3 = 0)"}.get(condition, "")
        super().__init__(f"{who}singular configuration{where}: |{condition}| = {abs(value):.3e} "
                         f"< {threshold:.3e}" + (f" ({meaning})" if meaning else ""))


class LibraryError(MMCasadiError, RuntimeError):
    """A compiled library is missing, stale, foreign or corrupt, or a C call failed."""
