"""The omnidirectional platform of class (3, 0): three driven Swedish (omni) wheels."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rot_z
from ..validation import as_limits
from .base import Platform

__all__ = ["OmniPlatform"]


@dataclass(frozen=True, eq=False)
class OmniPlatform(Platform):
    """Three driven 90° Swedish wheels at 120°, class (3, 0): the platform moves in any direction.

    ``q_m = (x, y, θ, φ_1, φ_2, φ_3)``, ``(x, y)`` the mass centre; wheel i sits at radius
    ``R_w`` and angle ``α_i = π/2 + 2π(i−1)/3`` in the platform frame, its axle radial. Its
    free rollers let it slide along the axle, so each wheel gives one rolling constraint,
    ``−sin α_i v_x + cos α_i v_y + R_w ω = r φ̇_i`` (l = 3, n = 6, m = 3): ``φ_i`` turns
    positively about the wheel's *inward* radial axis, so a positive ``φ̇_i`` (and a positive
    wheel torque) drives the wheel centre counter-clockwise about the platform centre. The auxiliary
    velocities are the platform twist ``η = (v_x, v_y, ω)`` in the platform frame [m/s, m/s,
    rad/s]; the inputs are the three wheel torques, ``B* = Gᵀ B`` is invertible. With
    ``y1 = (X, Y, θ)`` of a world point and the heading, ``det Φ_m ≡ 1``: no platform singularity
    and no zero dynamics.

    Parameters
    ----------
    R_w, r : float
        Wheel distance from the centre and wheel radius [m].
    m_p, I_p : float
        Chassis mass [kg] and yaw inertia [kg m^2].
    m_w, I_w, I_wd : float
        Wheel mass [kg], spin and diametral inertia [kg m^2] (rollers lumped into the wheel).
    effort_limits, velocity_limits : tuple of float
        Per wheel: ``|τ_i| ≤ effort`` [N m], ``|φ̇_i| ≤ velocity`` [rad/s] (inf: unlimited).
    """

    R_w: float = 0.2
    r: float = 0.05
    m_p: float = 15.0
    I_p: float = 0.4
    m_w: float = 0.6
    I_w: float = 0.00075
    I_wd: float = 0.0004
    effort_limits: tuple = (np.inf, np.inf, np.inf)
    velocity_limits: tuple = (np.inf, np.inf, np.inf)

    coordinate_names = ("x", "y", "theta", "phi_1", "phi_2", "phi_3")
    auxiliary_names = ("v_x", "v_y", "omega")
    input_names = ("tau_1", "tau_2", "tau_3")
    parameter_names = ("m_p", "m_w")
    invariant_coordinates = (0, 1, 2, 3, 4, 5)  # level ground, vertical gravity, round wheels
    mobility_class = (3, 0)  # (degree of mobility, degree of steerability)

    def __post_init__(self):
        for name in ("R_w", "r", "m_p", "I_p", "m_w", "I_w", "I_wd"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"OmniPlatform.{name} must be finite and > 0, got {value!r}")
        for key in ("effort_limits", "velocity_limits"):
            object.__setattr__(self, key, as_limits(f"OmniPlatform.{key}", getattr(self, key), 3))

    @property
    def wheel_angles(self) -> np.ndarray:
        return np.pi / 2 + 2 * np.pi * np.arange(3) / 3

    def _rolling_rows(self) -> np.ndarray:
        """Row i maps the twist (v_x, v_y, ω) to the rim speed r φ̇_i of wheel i."""
        a = self.wheel_angles
        return np.column_stack([-np.sin(a), np.cos(a), np.full(3, self.R_w)])

    def constraint_matrix(self, q_m):
        R = rot_z(q_m[2])[:2, :2]
        W = ca.DM(self._rolling_rows())
        planar = ca.horzcat(ca.mtimes(W[:, :2], R.T), W[:, 2])  # world (ẋ, ẏ) back to the twist
        return ca.horzcat(planar, -self.r * ca.DM.eye(3))

    def kinematics_matrix(self, q_m):
        R = rot_z(q_m[2])[:2, :2]
        pose = ca.vertcat(ca.horzcat(R, ca.DM.zeros(2, 1)), ca.DM([[0, 0, 1]]))
        return ca.vertcat(pose, ca.DM(self._rolling_rows()) / self.r)

    def input_matrix(self, q_m):
        return ca.vertcat(ca.DM.zeros(3, 3), ca.DM.eye(3))

    def bodies(self, q_m):
        origin, chain = self.frame(q_m)
        R = rot_z(q_m[2])
        chassis = RigidBody("chassis", self.m_p, np.diag([self.I_p] * 3), origin, chain)
        wheel_inertia = np.diag([self.I_w, self.I_wd, self.I_wd])  # spins about its x axis, radially inward
        wheels = [
            RigidBody(f"wheel_{i + 1}", self.m_w, wheel_inertia,
                      origin + ca.mtimes(R, ca.DM([self.R_w * np.cos(a), self.R_w * np.sin(a), 0])),
                      chain + (("z", float(a + np.pi)), ("x", q_m[3 + i])))
            for i, a in enumerate(self.wheel_angles)
        ]
        return [chassis, *wheels]

    def footprint(self):
        """The triangle through the three wheels."""
        a = np.r_[self.wheel_angles, self.wheel_angles[0]]
        return np.c_[self.R_w * np.cos(a), self.R_w * np.sin(a)]

    def regularity_margin(self, det_Phi_m, y1_is_world_point):
        return det_Phi_m, "", "det Φ_m (constant 1 for y1 = (X, Y, θ))", 1e-3
