"""Results of a closed-loop simulation: sampled signals, the event that stopped it, CSV."""
from __future__ import annotations

import csv
from dataclasses import dataclass

import numpy as np

from .control import closed_form_error
from .errors import SingularConfigurationError

__all__ = ["SimulationResult", "SingularityEvent"]


@dataclass(frozen=True, eq=False)
class SingularityEvent:
    """Why a simulation stopped early.

    Attributes
    ----------
    condition : str
        A regularity condition (``"platform"``, ``"arm"``, ...), ``"torque_limit"`` or
        ``"integrator_failure"``.
    time : float
        First output time at which it was detected [s].
    margin : float
        The determinant there (NaN for an integrator failure).
    message : str
        Human-readable explanation.
    """

    condition: str
    time: float
    margin: float
    message: str

    @classmethod
    def from_error(cls, error) -> "SingularityEvent":
        """The event of a :class:`SingularConfigurationError` (condition, time, margin, message)."""
        return cls(error.condition, float(error.time), float(error.value), str(error))

    @classmethod
    def singular(cls, condition: str, time: float, value: float, threshold: float,
                 model: str) -> "SingularityEvent":
        """The event of a determinant ``condition`` below ``threshold`` at ``time``."""
        error = SingularConfigurationError(condition, float(value), threshold, float(time), model)
        return cls(condition, float(time), float(value), str(error))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A closed-loop response sampled on ``t`` (N samples), python-control style.

    Attributes
    ----------
    t : (N,) times [s]; q : (N, nq); z : (N, nz); y, yd, e = y − yd, y_dot, yd_dot,
    e_dot : (N, ny); u : (N, nz) inputs the controller applied; det_Phi_m, det_Phi_r : (N,)
    margins of the controller's model. ``event`` is ``None`` when the run reached
    ``t_final``, else the :class:`SingularityEvent` that stopped it (the arrays then end at
    the last regular sample). ``controller_state`` : (N, n_state) for a controller with a state
    of its own (e.g. the integrators of an ``ExtendedController``), else ``None``.
    """

    t: np.ndarray
    q: np.ndarray
    z: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    e: np.ndarray
    y_dot: np.ndarray
    yd_dot: np.ndarray
    e_dot: np.ndarray
    u: np.ndarray
    det_Phi_m: np.ndarray
    det_Phi_r: np.ndarray
    q_names: tuple
    z_names: tuple
    method: str
    event: SingularityEvent | None = None
    controller_state: np.ndarray | None = None

    @classmethod
    def assemble(cls, plant, t, X, y, y_dot, yd, yd_dot, u, det_Phi_m, det_Phi_r, method,
                 event=None, controller_state=None) -> "SimulationResult":
        """A result from sampled arrays (errors are formed here)."""
        return cls(t=t, q=X[:, :plant.nq], z=X[:, plant.nq:], y=y, yd=yd, e=y - yd, y_dot=y_dot,
                   yd_dot=yd_dot, e_dot=y_dot - yd_dot, u=u, det_Phi_m=np.asarray(det_Phi_m).ravel(),
                   det_Phi_r=np.asarray(det_Phi_r).ravel(), q_names=plant.q_names,
                   z_names=plant.z_names, method=method, event=event, controller_state=controller_state)

    @property
    def completed(self) -> bool:
        return self.event is None

    def closed_form(self, Kp, Kd) -> np.ndarray:
        """The errors an exact model must show: ``ë + K_d ė + K_p e = 0`` from ``e(0)``, ``ė(0)``."""
        return closed_form_error(self.e[0], self.e_dot[0], Kp, Kd, self.t - self.t[0])

    def summary(self, Kp, Kd) -> dict:
        """Plain-number digest: final and peak errors, deviation from the closed form, margins."""
        theta = self.q[:, self.q_names.index("theta")] if "theta" in self.q_names else None
        return {
            "method": self.method,
            "t_final": float(self.t[-1]),
            "completed": self.completed,
            "event": None if self.event is None else self.event.__dict__,
            "final_abs_error": np.abs(self.e[-1]).tolist(),
            "max_abs_error": np.abs(self.e).max(axis=0).tolist(),
            "max_deviation_from_closed_form": float(np.abs(self.e - self.closed_form(Kp, Kd)).max()),
            "min_abs_det_Phi_m": float(np.abs(self.det_Phi_m).min()),
            "min_abs_det_Phi_r": float(np.abs(self.det_Phi_r).min()),
            "heading_range": None if theta is None else [float(theta.min()), float(theta.max())],
            "max_abs_u": np.abs(self.u).max(axis=0).tolist(),
        }

    def csv_header(self) -> list:
        ny = self.y.shape[1]
        return (["t", *self.q_names, *self.z_names] + [f"y{i + 1}" for i in range(ny)]
                + [f"yd{i + 1}" for i in range(ny)] + [f"e{i + 1}" for i in range(ny)]
                + [f"u{i + 1}" for i in range(self.u.shape[1])] + ["det_Phi_m", "det_Phi_r"])

    def to_csv(self, path) -> None:
        """Write one row per sample, columns as :meth:`csv_header` (SI units)."""
        table = np.column_stack([self.t, self.q, self.z, self.y, self.yd, self.e, self.u,
                                 self.det_Phi_m, self.det_Phi_r])
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self.csv_header())
            writer.writerows(table.tolist())
