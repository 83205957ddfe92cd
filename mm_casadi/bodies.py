"""Rigid bodies as CasADi SX poses, and the kinetic and potential energy they carry."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["RigidBody", "rot_x", "rot_y", "rot_z", "rot_axis", "rotation_matrix", "kinetic_energy",
           "potential_energy"]


def rot_x(angle) -> ca.SX:
    """Rotation matrix about the (body) x axis by ``angle`` [rad]."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_z(angle) -> ca.SX:
    """Rotation matrix about the vertical axis by ``angle`` [rad]."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rot_y(angle) -> ca.SX:
    """Rotation matrix about the (body) y axis by ``angle`` [rad]."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rot_axis(axis, angle) -> ca.SX:
    """Rotation matrix about the unit vector ``axis`` by ``angle`` [rad] (Rodrigues)."""
    k = ca.DM(np.asarray(axis, dtype=float).reshape(3, 1))
    K = ca.skew(k)
    return ca.DM.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * ca.mtimes(K, K)


_ELEMENTARY = {"x": rot_x, "y": rot_y, "z": rot_z}
_AXIS = {"x": 0, "y": 1, "z": 2}


def _element(axis, angle):
    """``(R, e)`` of one chain element: its rotation and its axis in the rotated frame
    (``e`` is ``None`` for a fixed rotation, whose "angle" slot holds the 3×3 matrix)."""
    if isinstance(axis, str) and axis in _ELEMENTARY:
        e = ca.SX.zeros(3)
        e[_AXIS[axis]] = 1
        return _ELEMENTARY[axis](angle), e
    if isinstance(axis, str) and axis == "fixed":
        return ca.DM(np.asarray(angle, dtype=float)), None
    return rot_axis(axis, angle), ca.DM(np.asarray(axis, dtype=float).reshape(3, 1))


def rotation_matrix(chain) -> ca.SX:
    """World-from-body rotation of a chain of rotations, ``R = R_1 R_2 ...`` (each about the
    current body axes). An element is ``(axis, angle)`` with axis ``"x"``, ``"y"``, ``"z"`` or
    a unit 3-vector, or ``("fixed", R)`` with a constant 3×3 rotation matrix ``R``."""
    R = ca.SX.eye(3)
    for axis, angle in chain:
        R = ca.mtimes(R, _element(axis, angle)[0])
    return R


def _body_angular_velocity(chain, inertia, q, qdot) -> ca.SX:
    """Body-frame angular velocity of ``chain`` along ``qdot``, by the recursion
    ``ω_k = R_kᵀ ω_{k−1} + e_k α̇_k``.

    When the inertia is symmetric about the last (elementary) axis, the last ``R_nᵀ`` is
    skipped: it leaves ``ωᵀ I ω`` unchanged and keeps e.g. a wheel's spin angle out of the
    dynamics' graph. ``inertia=None``: never skipped (the true body-frame ω).
    """
    omega = ca.SX.zeros(3)
    for k, (axis, angle) in enumerate(chain):
        R, e = _element(axis, angle)
        symmetric = False
        if inertia is not None and isinstance(axis, str) and axis in _AXIS:
            others = [j for j in range(3) if j != _AXIS[axis]]
            symmetric = (inertia[others[0], others[0]] == inertia[others[1], others[1]]
                         and not np.any(inertia - np.diag(np.diag(inertia))))
        if not (k == len(chain) - 1 and symmetric):
            omega = ca.mtimes(R.T, omega)
        if e is not None:
            omega = omega + e * ca.jtimes(angle, q, qdot)
    return omega


@dataclass(frozen=True, eq=False)
class RigidBody:
    """One rigid body of a mechanism, posed by generalised coordinates.

    Attributes
    ----------
    name : str
        Label used in docs and errors.
    mass : float
        Mass [kg].
    inertia : numpy.ndarray
        3×3 inertia tensor about the mass centre, in body axes [kg m^2].
    position : casadi.SX
        3-vector: world position of the mass centre [m], an expression of ``q``.
    rotations : tuple
        World-from-body orientation as a chain ``((axis, angle), ...)`` of rotations (see
        :func:`rotation_matrix`; angles are expressions of ``q``).
    """

    name: str
    mass: float
    inertia: np.ndarray
    position: ca.SX
    rotations: tuple

    @property
    def rotation(self) -> ca.SX:
        """3×3 world-from-body rotation matrix."""
        return rotation_matrix(self.rotations)


def kinetic_energy(bodies, q: ca.SX, qdot: ca.SX) -> ca.SX:
    """Total kinetic energy ``Σ ½ m |ṗ|² + ½ ω_bᵀ I ω_b`` [J] of ``bodies`` at velocity ``qdot``.

    The body angular velocity comes from the rotation chain (see :class:`RigidBody`), which
    gives compact graphs: no ``Rᵀ Ṙ`` products whose ``cos² + sin²`` never simplify.
    """
    energy = 0
    for body in bodies:
        p_dot = ca.jtimes(body.position, q, qdot)
        omega = _body_angular_velocity(body.rotations, np.asarray(body.inertia), q, qdot)
        energy += 0.5 * body.mass * ca.dot(p_dot, p_dot)
        energy += 0.5 * ca.mtimes([omega.T, ca.DM(body.inertia), omega])
    return energy


def potential_energy(bodies, gravity: float) -> ca.SX:
    """Gravitational potential energy ``Σ m g p_z`` [J] (z axis up)."""
    return sum(body.mass * gravity * body.position[2] for body in bodies)
