"""The differential-drive platform of class (2, 0) (the paper's unicycle)."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rot_z
from .base import Platform

__all__ = ["UnicyclePlatform"]


@dataclass(frozen=True)
class UnicyclePlatform(Platform):
    """Differential-drive platform of class (2, 0) with its mass centre on the wheel axle.

    ``q_m = (x, y, θ, φ_R, φ_L)``; auxiliary velocities are the half rim speeds
    ``η_i = r φ̇_i / 2``, so forward speed ``v = η1 + η2`` [m/s] and yaw rate
    ``ω = (η1 − η2)/b`` [rad/s]. The right wheel sits at ``y_p = −b``, the left at ``+b``.

    Parameters
    ----------
    b, r : float
        Half track and wheel radius [m].
    m_p, I_p : float
        Chassis mass [kg] and yaw inertia [kg m^2].
    m_w, I_w, I_wd : float
        Wheel mass [kg], spin inertia and diametral inertia [kg m^2].
    """

    b: float
    r: float
    m_p: float
    I_p: float
    m_w: float
    I_w: float
    I_wd: float

    coordinate_names = ("x", "y", "theta", "phi_R", "phi_L")
    auxiliary_names = ("eta1", "eta2")
    input_names = ("tau_R", "tau_L")
    invariant_coordinates = (0, 1, 2, 3, 4)  # level ground, vertical gravity, round wheels

    def constraint_matrix(self, q_m):
        theta = q_m[2]
        c, s, b, r = ca.cos(theta), ca.sin(theta), self.b, self.r
        return ca.vertcat(
            ca.horzcat(-s, c, 0, 0, 0),   # no lateral slip
            ca.horzcat(c, s, b, -r, 0),   # right wheel rolls
            ca.horzcat(c, s, -b, 0, -r),  # left wheel rolls
        )

    def kinematics_matrix(self, q_m):
        theta = q_m[2]
        c, s, b, r = ca.cos(theta), ca.sin(theta), self.b, self.r
        return ca.vertcat(
            ca.horzcat(c, c),
            ca.horzcat(s, s),
            ca.horzcat(1 / b, -1 / b),
            ca.horzcat(2 / r, 0),
            ca.horzcat(0, 2 / r),
        )

    def input_matrix(self, q_m):
        B = ca.SX.zeros(5, 2)
        B[3, 0] = 1
        B[4, 1] = 1
        return B

    def frame(self, q_m):
        return ca.vertcat(q_m[0], q_m[1], 0), (("z", q_m[2]),)

    def bodies(self, q_m):
        origin, chain = self.frame(q_m)
        R = rot_z(q_m[2])
        chassis = RigidBody("chassis", self.m_p, np.diag([self.I_p, self.I_p, self.I_p]), origin, chain)
        wheel_inertia = np.diag([self.I_wd, self.I_w, self.I_wd])  # spins about its y axis
        wheels = [
            RigidBody(f"wheel_{side}", self.m_w, wheel_inertia,
                      origin + ca.mtimes(R, ca.vertcat(0, lateral, 0)), chain + (("y", q_m[index]),))
            for side, lateral, index in (("R", -self.b, 3), ("L", self.b, 4))
        ]
        return [chassis, *wheels]
