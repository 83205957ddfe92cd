"""Rigid-body inertials of links: mass, mass centre and tensor in a frame, moved and lumped."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError

__all__ = ["Inertial"]


def _vector(name, value, size=3) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ModelError(f"{name} must be {size} finite numbers, got {value!r}")
    return array


def _inertia_matrix(name, value) -> np.ndarray:
    """A 3×3 inertia from a 3×3 array, 3 principal values or URDF's 6 (ixx, ixy, ixz, iyy, iyz, izz)."""
    array = np.asarray(value, dtype=float)
    if array.shape == (3,):
        array = np.diag(array)
    elif array.shape == (6,):
        ixx, ixy, ixz, iyy, iyz, izz = array
        array = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if array.shape != (3, 3) or not np.all(np.isfinite(array)) or not np.allclose(array, array.T):
        raise ModelError(f"{name}: inertia must be a symmetric 3×3 tensor, got {value!r}")
    if np.linalg.eigvalsh(array).min() < -1e-12 * max(1.0, np.abs(array).max()):
        raise ModelError(f"{name}: inertia tensor is not positive semi-definite")
    return array


@dataclass(frozen=True, eq=False)
class Inertial:
    """Mass [kg], mass centre ``com`` [m] and inertia about it [kg m^2], in a link's frame.

    Parameters
    ----------
    mass : float
        Mass [kg], ``>= 0``.
    com : array_like (3,)
        Mass centre in the link frame [m].
    inertia : array_like
        About the mass centre, in the link frame [kg m^2]: a symmetric positive semi-definite
        3×3 tensor, its 3 principal values, or URDF's 6 ``(ixx, ixy, ixz, iyy, iyz, izz)``.
    """

    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        if not (np.isfinite(self.mass) and self.mass >= 0):
            raise ModelError(f"mass must be finite and >= 0 [kg], got {self.mass!r}")
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", _vector("com", self.com))
        object.__setattr__(self, "inertia", _inertia_matrix("inertial", self.inertia))

    def __repr__(self):
        principal = np.linalg.eigvalsh(self.inertia)
        return (f"Inertial({self.mass:.4g} kg, com {np.round(self.com, 4).tolist()} m, "
                f"principal {np.round(principal, 6).tolist()} kg m^2)")

    def moved(self, xyz, R) -> "Inertial":
        """The same inertial expressed in a parent frame where this frame sits at ``(xyz, R)``."""
        return Inertial(self.mass, xyz + R @ self.com, R @ self.inertia @ R.T)

    def __add__(self, other: "Inertial") -> "Inertial":
        """Two inertials in the same frame lumped into one (parallel-axis theorem)."""
        mass = self.mass + other.mass
        if mass == 0:
            return Inertial(0.0, np.zeros(3), self.inertia + other.inertia)
        com = (self.mass * self.com + other.mass * other.com) / mass
        shift = lambda part: part.inertia + part.mass * (  # noqa: E731
            np.dot(part.com - com, part.com - com) * np.eye(3) - np.outer(part.com - com, part.com - com))
        return Inertial(mass, com, shift(self) + shift(other))
