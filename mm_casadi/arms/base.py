"""The arm interface: joint coordinates q_r, bodies and named frames on the platform, limits."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..bodies import rotation_matrix
from ..parameters import Parametrised

__all__ = ["Arm"]


class Arm(Parametrised):
    """Interface of an onboard arm; a new arm is a sibling subclass.

    A subclass sets ``joint_names``, ``joint_types`` (``"revolute"`` or ``"prismatic"`` per
    joint) and ``input_names``, and implements :meth:`frames` and :meth:`bodies` as SX
    expressions of the joint coordinates ``q_r``. Everything else (end-effector, limits,
    regularity wording) has a default here. It declares its link masses in ``parameter_names``
    (:class:`~mm_casadi.parameters.Parametrised`): those become runtime parameters of generated code.
    """

    joint_names: tuple = ()
    joint_types: tuple = ()
    input_names: tuple = ()

    @property
    def joint_limits(self) -> np.ndarray:
        """``(p, 2)`` array of ``[lower, upper]`` per joint [rad or m]; ±inf where unlimited."""
        return np.tile([-np.inf, np.inf], (len(self.joint_names), 1))

    @property
    def effort_limits(self) -> np.ndarray:
        """``(p,)`` actuator limits ``|u_i| ≤ effort_i`` [N m or N]; inf where unlimited."""
        return np.full(len(self.joint_names), np.inf)

    @property
    def velocity_limits(self) -> np.ndarray:
        """``(p,)`` speed limits ``|q̇_i| ≤ velocity_i`` [rad/s or m/s]; inf where unlimited."""
        return np.full(len(self.joint_names), np.inf)

    def frames(self, q_r: ca.SX) -> dict:
        """Named frames in the platform frame: ``{name: (origin 3-vector [m], rotation chain)}``.

        Must contain ``"tool"``, the end-effector point; the others are link frames that
        outputs and figures may refer to (in base-to-tool order).
        """
        raise NotImplementedError

    def bodies(self, q_r: ca.SX, origin: ca.SX, chain: tuple) -> list:
        """The arm's rigid bodies, given the platform frame's world pose (origin, rotation chain)."""
        raise NotImplementedError

    def end_effector_local(self, q_r: ca.SX) -> ca.SX:
        """End-effector (``"tool"`` frame origin) ``(x_p, y_p, z_p)`` in the platform frame [m]."""
        return self.frames(q_r)["tool"][0]

    def end_effector_world(self, q_r, origin, chain) -> ca.SX:
        """End-effector position in the world frame [m]: ``origin + R p_local``."""
        return origin + ca.mtimes(rotation_matrix(chain), self.end_effector_local(q_r))

    @property
    def revolute_count(self) -> int:
        return sum(t == "revolute" for t in self.joint_types)

    def regularity_margin(self, Phi_r: ca.SX, det_Phi_r: ca.SX, positions_only: bool):
        """The arm's regularity condition ``det Φ_r ≠ 0`` as a margin in physical units.

        With position outputs only (rows in m) each revolute column of ``Φ_r`` is in m/rad and
        each prismatic one dimensionless, so ``|det Φ_r|^(1/k)`` (k revolute joints) is a
        length: the geometric mean of the joints' lever arms. Returned signed, as
        ``(expr, unit, meaning, default threshold)``.
        """
        k = self.revolute_count
        if positions_only and k:
            margin = ca.sign(det_Phi_r) * ca.fabs(det_Phi_r) ** (1.0 / k)
            return margin, "m", (f"geometric-mean lever arm |det Φ_r|^(1/{k}) of the arm "
                                 "(zero at a singular arm configuration)"), 0.01
        return det_Phi_r, "", "det Φ_r (the arm's Jacobian of y2 is singular)", 1e-3

    def describe_singularity(self) -> str:
        """Words for an arm singularity in error messages (subclasses name their own)."""
        return "the arm's Jacobian of y2 is singular"
