"""Rigid bodies as CasADi SX poses, and the kinetic and potential energy they carry."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["RigidBody", "rot_z", "rot_y", "kinetic_energy", "potential_energy"]


def rot_z(angle) -> ca.SX:
    """Rotation matrix about the vertical axis by ``angle`` [rad]."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rot_y(angle) -> ca.SX:
    """Rotation matrix about the (body) y axis by ``angle`` [rad]."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


@dataclass(frozen=True)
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
    rotation : casadi.SX
        3×3 world-from-body rotation, an expression of ``q``.
    """

    name: str
    mass: float
    inertia: np.ndarray
    position: ca.SX
    rotation: ca.SX


def kinetic_energy(bodies, q: ca.SX, qdot: ca.SX) -> ca.SX:
    """Total kinetic energy ``Σ ½ m |ṗ|² + ½ ω_bᵀ I ω_b`` [J] of ``bodies`` at velocity ``qdot``.

    The body angular velocity comes from ``[ω_b]× = Rᵀ Ṙ``, with ``Ṙ`` the directional
    derivative of the rotation along ``qdot``.
    """
    energy = 0
    for body in bodies:
        p_dot = ca.jtimes(body.position, q, qdot)
        R = body.rotation
        R_dot = ca.reshape(ca.jtimes(ca.vec(R), q, qdot), 3, 3)
        W = ca.mtimes(R.T, R_dot)
        omega = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
        energy += 0.5 * body.mass * ca.dot(p_dot, p_dot)
        energy += 0.5 * ca.mtimes([omega.T, ca.DM(body.inertia), omega])
    return energy


def potential_energy(bodies, gravity: float) -> ca.SX:
    """Gravitational potential energy ``Σ m g p_z`` [J] (z axis up)."""
    return sum(body.mass * gravity * body.position[2] for body in bodies)
