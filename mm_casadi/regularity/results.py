"""Results of a regularity sweep: margins on a grid, with .npz save and load."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..margins import singular

__all__ = ["SweepResult", "MARGINS"]

#: The analysis margins every sweep records beside the policy's conditions (``thresholds``'s keys).
MARGINS = ("det_Phi_m", "det_Phi_r", "sigma_min")


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Regularity margins on a grid (from :func:`sweep_joint_space` or :func:`sweep_platform_frame`).

    Attributes
    ----------
    axes : dict of str to numpy.ndarray
        The grid's 1-D axes in array-axis order: ``theta1``, ``theta3`` [rad] for a joint
        sweep; ``branch`` (−1, +1: sign of θ3), ``x_p``, ``y_p``, ``z_p`` [m] for a
        platform-frame sweep.
    joints : numpy.ndarray, shape grid + (p,)
        Arm joints at every grid point [rad or m] (NaN where unreachable).
    reachable : numpy.ndarray of bool, shape grid
        Points with a joint solution; only these are evaluated.
    det_Phi_m, det_Phi_r : numpy.ndarray, shape grid
        Determinants of Φ's diagonal blocks (NaN where unreachable); for the paper's outputs
        ``det Φ_m = −(2/b)·x_p`` is dimensionless and ``det Φ_r`` in m².
    sigma_min : numpy.ndarray, shape grid
        Smallest singular value of Φ (mixed units: Φ maps ``z`` [m/s, m/s, rad/s, m/s,
        rad/s] to output rates [m/s]).
    margins : dict of str to numpy.ndarray, shape grid
        The regularity policy's margins by condition (``"platform"``, ``"arm"``, ...), in
        their units (NaN where unreachable).
    thresholds : dict of str to float
        The policy's threshold of each condition.
    outputs, model : str
        Names of the output choice and of the robot model.
    """

    axes: dict
    joints: np.ndarray
    reachable: np.ndarray
    det_Phi_m: np.ndarray
    det_Phi_r: np.ndarray
    sigma_min: np.ndarray
    margins: dict
    thresholds: dict
    outputs: str = ""
    model: str = ""

    @property
    def shape(self) -> tuple:
        return self.reachable.shape

    @property
    def regular(self) -> np.ndarray:
        """Boolean grid: reachable, and every margin at least its threshold (NaN is singular)."""
        names = list(self.thresholds)
        values = np.stack([self.margins[n] for n in names], axis=-1)
        return self.reachable & ~singular(values, [self.thresholds[n] for n in names]).any(axis=-1)

    @property
    def fraction_regular(self) -> float:
        """Fraction of the evaluated (reachable) points that are regular (NaN if none is)."""
        n = np.count_nonzero(self.reachable)
        return np.count_nonzero(self.regular) / n if n else float("nan")

    def to_arrays(self, prefix: str = "") -> dict:
        """Plain named arrays: every axis by its name, ``joints``, ``reachable``, the margins
        (conditions as ``margin_<name>``, thresholds as ``threshold_<name>``), ``axes`` (the axis
        names), ``conditions``, ``outputs`` and ``model``, each key prefixed.

        Several sweeps share one file with distinct prefixes:
        ``np.savez(path, **joint.to_arrays(), **platform.to_arrays("platform_"))``.
        """
        arrays = dict(self.axes, axes=np.array(list(self.axes)), joints=self.joints,
                      reachable=self.reachable, conditions=np.array(list(self.thresholds)),
                      outputs=np.array(self.outputs), model=np.array(self.model),
                      **{k: getattr(self, k) for k in MARGINS},
                      **{f"margin_{k}": v for k, v in self.margins.items()},
                      **{f"threshold_{k}": np.array(v) for k, v in self.thresholds.items()})
        return {prefix + k: np.asarray(v) for k, v in arrays.items()}

    @classmethod
    def from_arrays(cls, arrays, prefix: str = "") -> "SweepResult":
        """Inverse of :meth:`to_arrays` (``arrays``: a mapping such as an opened ``.npz``)."""
        get = lambda key: np.asarray(arrays[prefix + key])  # noqa: E731
        names = [str(n) for n in get("conditions")]
        return cls(axes={str(n): get(str(n)) for n in get("axes")}, joints=get("joints"),
                   reachable=get("reachable").astype(bool),
                   margins={n: get(f"margin_{n}") for n in names},
                   thresholds={n: float(get(f"threshold_{n}")) for n in names},
                   outputs=str(get("outputs")), model=str(get("model")),
                   **{k: get(k) for k in MARGINS})

    def save(self, path, prefix: str = "") -> None:
        """Write :meth:`to_arrays` to the ``.npz`` file ``path`` (compressed, no pickles)."""
        np.savez_compressed(path, **self.to_arrays(prefix))

    @classmethod
    def load(cls, path, prefix: str = "") -> "SweepResult":
        """Read a sweep written by :meth:`save` (or one of several in a file, by ``prefix``)."""
        with np.load(path, allow_pickle=False) as data:
            return cls.from_arrays(data, prefix)
