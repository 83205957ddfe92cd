"""The arm interface: joint coordinates q_r, bodies on the platform, end-effector kinematics."""
from __future__ import annotations

import casadi as ca

from ..bodies import rotation_matrix

__all__ = ["Arm"]


class Arm:
    """Interface of an onboard arm; a new arm is a sibling subclass.

    A subclass sets ``joint_names`` and ``input_names`` and implements the methods below as
    SX expressions of the joint coordinates ``q_r``.
    """

    joint_names: tuple = ()
    input_names: tuple = ()

    def end_effector_local(self, q_r: ca.SX) -> ca.SX:
        """End-effector position ``(x_p, y_p, z_p)`` in the platform frame [m]."""
        raise NotImplementedError

    def bodies(self, q_r: ca.SX, origin: ca.SX, chain: tuple) -> list:
        """The arm's rigid bodies, given the platform frame's world pose (origin, rotation chain)."""
        raise NotImplementedError

    def end_effector_world(self, q_r, origin, chain) -> ca.SX:
        """End-effector position in the world frame [m]: ``origin + R p_local``."""
        return origin + ca.mtimes(rotation_matrix(chain), self.end_effector_local(q_r))
