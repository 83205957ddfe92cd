"""The paper's RTR arm (Section 5) with its closed-form inverse kinematics."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rotation_matrix
from ..validation import as_limits
from .base import Arm

__all__ = ["RTRArm"]


@dataclass(frozen=True, eq=False)
class RTRArm(Arm):
    """The paper's RTR arm (Section 5), its base at ``(a, 0)`` in the platform frame.

    θ1 revolves link 1 about the vertical; θ2 [m] slides link 2 (horizontal, length l2)
    vertically; θ3 revolves link 3 (length l3) about a horizontal axis at the tip of link 2,
    so that ``x_p = a + (l2 + l3 cos θ3) cos θ1``, ``y_p = (l2 + l3 cos θ3) sin θ1``,
    ``z_p = θ2 + l3 sin θ3``. Heights are measured from the arm's zero height, which is a
    constant offset and does not enter the dynamics.

    Parameters
    ----------
    a, l2, l3 : float
        Base offset and link lengths [m].
    m1, I1, m2, I2, m3, I3 : float
        Link masses [kg] and inertias [kg m^2] (see :class:`RobotParameters`).
    effort_limits : tuple of 3 float
        ``|τ_1|, |f_2|, |τ_3|`` limits [N m, N, N m] (inf: unlimited, the default).
    """

    a: float
    l2: float
    l3: float
    m1: float
    I1: float
    m2: float
    I2: float
    m3: float
    I3: float
    effort_limits: tuple = (np.inf, np.inf, np.inf)

    joint_names = ("theta1", "theta2", "theta3")
    joint_types = ("revolute", "prismatic", "revolute")
    input_names = ("tau_1", "f_2", "tau_3")
    parameter_names = ("m1", "m2", "m3")

    def __post_init__(self):
        object.__setattr__(self, "effort_limits", as_limits("RTRArm.effort_limits", self.effort_limits, 3))

    def frames(self, q_r):
        theta1, theta2, theta3 = q_r[0], q_r[1], q_r[2]
        yaw = (("z", theta1),)
        pitch = yaw + (("y", -theta3),)
        reach = self.l2 + self.l3 * ca.cos(theta3)
        c1, s1 = ca.cos(theta1), ca.sin(theta1)
        return {
            "base": (ca.vertcat(self.a, 0, 0), yaw),
            "link2": (ca.vertcat(self.a, 0, theta2), yaw),
            "link3": (ca.vertcat(self.a + self.l2 * c1, self.l2 * s1, theta2), pitch),
            "tool": (ca.vertcat(self.a + reach * c1, reach * s1, theta2 + self.l3 * ca.sin(theta3)), pitch),
        }

    def describe_singularity(self) -> str:
        return "for the RTR arm sin θ3 = 0 or l2 + l3 cos θ3 = 0"

    def bodies(self, q_r, origin, chain):
        theta1, theta2, theta3 = q_r[0], q_r[1], q_r[2]
        base = origin + ca.mtimes(rotation_matrix(chain), ca.vertcat(self.a, 0, 0))
        yaw = chain + (("z", theta1),)    # links 1 and 2 yaw with θ1
        pitch = yaw + (("y", -theta3),)   # link 3 pitches up by θ3
        R1 = rotation_matrix(yaw)
        rod = lambda inertia: np.diag([0.0, inertia, inertia])  # noqa: E731 (slender rod along body x)
        return [
            RigidBody("link1", self.m1, np.diag([self.I1, self.I1, self.I1]), base, yaw),
            RigidBody("link2", self.m2, rod(self.I2),
                      base + ca.mtimes(R1, ca.vertcat(self.l2 / 2, 0, theta2)), yaw),
            RigidBody("link3", self.m3, rod(self.I3),
                      base + ca.mtimes(R1, ca.vertcat(self.l2 + self.l3 / 2 * ca.cos(theta3), 0,
                                                      theta2 + self.l3 / 2 * ca.sin(theta3))), pitch),
        ]

    def inverse_kinematics(self, points, branch: int = -1):
        """Joint values reaching platform-frame points ``(x_p, y_p, z_p)`` (reach ``ρ ≥ 0``).

        Parameters
        ----------
        points : array_like, shape (3,) or (N, 3)
            Targets in the platform frame [m].
        branch : {-1, +1}
            Sign of θ3 (the paper starts on ``θ3 = −π/2``, the −1 branch).

        Returns
        -------
        joints : numpy.ndarray, shape (3,) or (N, 3)
            ``(θ1, θ2, θ3)``; NaN where the point is out of reach.
        reachable : numpy.ndarray of bool, shape () or (N,)
        """
        if branch not in (-1, 1):
            raise ValueError(f"branch must be -1 or +1, got {branch!r}")
        P = np.asarray(points, dtype=float)
        if P.shape[-1] != 3 or P.ndim > 2:
            raise ValueError(f"points must have shape (3,) or (N, 3), got {P.shape}")
        dx, dy, zp = P[..., 0] - self.a, P[..., 1], P[..., 2]
        reach = np.hypot(dx, dy)
        cos3 = (reach - self.l2) / self.l3
        reachable = np.abs(cos3) <= 1.0 + 1e-12  # points on the boundary stay reachable
        cos3 = np.where(reachable, np.clip(cos3, -1.0, 1.0), np.nan)
        # sin θ3 from cos θ3 directly: arccos then sin loses digits near the reach boundary
        sin3 = branch * np.sqrt((1.0 - cos3) * (1.0 + cos3))
        theta3 = np.arctan2(sin3, cos3)
        theta1 = np.where(reachable, np.arctan2(dy, dx), np.nan)
        joints = np.stack([theta1, zp - self.l3 * sin3, theta3], axis=-1)
        return joints, reachable
