"""The differential-drive platform of class (2, 0): the paper's unicycle, mass centre on or ahead of the axle."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rot_z
from ..validation import as_limits
from .base import Platform

__all__ = ["UnicyclePlatform"]


@dataclass(frozen=True, eq=False)
class UnicyclePlatform(Platform):
    """Differential-drive platform of class (2, 0), its mass centre a distance ``d`` ahead of the axle.

    ``q_m = (x, y, θ, φ_R, φ_L)`` with ``(x, y)`` the mass centre (the platform frame's origin);
    auxiliary velocities are the half rim speeds ``η_i = r φ̇_i / 2``, so the axle midpoint's
    forward speed is ``v = η1 + η2`` [m/s] and the yaw rate ``ω = (η1 − η2)/b`` [rad/s]. The
    wheels sit at ``x_p = −d``, the right one at ``y_p = −b``, the left at ``+b``. ``d = 0`` is
    the paper's platform. For a world point ``y1`` with platform coordinates ``(x_p, y_p)``,
    ``det Φ_m = −(2/b)(x_p + d)``: the point must stay off the wheel axle.

    Parameters
    ----------
    b, r : float
        Half track and wheel radius [m].
    m_p, I_p : float
        Chassis mass [kg] and yaw inertia [kg m^2].
    m_w, I_w, I_wd : float
        Wheel mass [kg], spin inertia and diametral inertia [kg m^2].
    d : float
        Distance of the mass centre ahead of the wheel axle [m] (any sign; 0 by default).
    wheel_signs : tuple of float
        ``+1`` or ``−1`` per wheel (right, left): the direction of the wheel joint's declared
        axis along the platform's ``+y`` (vendor files often mirror one wheel, so the same joint
        value rolls it backwards). ``φ_R, φ_L`` and the torques ``τ_R, τ_L`` are the joints'
        as declared.
    wheel_inertia : tuple of array_like, optional
        Full 3×3 inertia of each wheel about its centre [kg m^2] in axes aligned with the
        platform frame at zero joint angle (replaces ``diag(I_wd, I_w, I_wd)``); a tensor
        that is not symmetric about the spin axis makes the dynamics depend on the wheel angle,
        which :func:`~mm_casadi.build_model` refuses.
    effort_limits, velocity_limits : tuple of float
        Per wheel joint: ``|τ| ≤ effort`` [N m], ``|φ̇| ≤ velocity`` [rad/s] (inf: unlimited).
    """

    b: float
    r: float
    m_p: float
    I_p: float
    m_w: float
    I_w: float
    I_wd: float
    d: float = 0.0
    wheel_signs: tuple = (1.0, 1.0)
    wheel_inertia: tuple | None = None
    effort_limits: tuple = (np.inf, np.inf)
    velocity_limits: tuple = (np.inf, np.inf)

    coordinate_names = ("x", "y", "theta", "phi_R", "phi_L")
    auxiliary_names = ("eta1", "eta2")
    input_names = ("tau_R", "tau_L")
    parameter_names = ("m_p", "m_w")
    invariant_coordinates = (0, 1, 2, 3, 4)  # level ground, vertical gravity, round wheels
    mobility_class = (2, 0)  # (degree of mobility, degree of steerability)

    def __post_init__(self):
        for name in ("b", "r", "m_p", "I_p", "m_w", "I_w", "I_wd"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"UnicyclePlatform.{name} must be finite and > 0, got {value!r}")
        if not np.isfinite(self.d):
            raise ValueError(f"UnicyclePlatform.d must be finite, got {self.d!r}")
        if len(self.wheel_signs) != 2 or any(s not in (1, -1) for s in self.wheel_signs):
            raise ValueError(f"UnicyclePlatform.wheel_signs must be two of +1/-1, got {self.wheel_signs!r}")
        object.__setattr__(self, "wheel_signs", tuple(float(s) for s in self.wheel_signs))
        for key in ("effort_limits", "velocity_limits"):
            object.__setattr__(self, key, as_limits(f"UnicyclePlatform.{key}", getattr(self, key), 2))
        if self.wheel_inertia is not None:
            tensors = tuple(np.asarray(I, dtype=float) for I in self.wheel_inertia)
            if len(tensors) != 2 or any(I.shape != (3, 3) or not np.allclose(I, I.T) for I in tensors):
                raise ValueError("UnicyclePlatform.wheel_inertia must be two symmetric 3×3 tensors")
            object.__setattr__(self, "wheel_inertia", tensors)

    def regularity_margin(self, det_Phi_m, y1_is_world_point):
        if not y1_is_world_point:
            return super().regularity_margin(det_Phi_m, y1_is_world_point)
        return (-0.5 * self.b * det_Phi_m, "m",
                "distance x_p + d of the output point from the wheel axle (it must stay on one "
                "side of the axle)", 0.02)

    def footprint(self):
        """Chassis outline, then the wheel axle drawn across it (x_p = −d)."""
        b, d = self.b, self.d
        box = [[-d - 0.15, -b], [0.3, -b], [0.3, b], [-d - 0.15, b], [-d - 0.15, -b]]
        return np.array(box + [[-d, -b], [-d, b]])

    @staticmethod
    def default_parameters() -> dict:
        return dict(b=0.2, r=0.08, m_p=20.0, I_p=0.6, m_w=1.0, I_w=0.0032, I_wd=0.0016)

    def constraint_matrix(self, q_m):
        theta = q_m[2]
        c, s, b, r = ca.cos(theta), ca.sin(theta), self.b, self.r
        return ca.vertcat(
            ca.horzcat(-s, c, -self.d, 0, 0),  # no lateral slip of the axle midpoint
            ca.horzcat(c, s, b, -self.wheel_signs[0] * r, 0),   # right wheel rolls
            ca.horzcat(c, s, -b, 0, -self.wheel_signs[1] * r),  # left wheel rolls
        )

    def kinematics_matrix(self, q_m):
        theta = q_m[2]
        c, s, b, r = ca.cos(theta), ca.sin(theta), self.b, self.r
        k = self.d / b  # the mass centre also moves sideways when the platform turns
        return ca.vertcat(
            ca.horzcat(c - k * s, c + k * s),
            ca.horzcat(s + k * c, s - k * c),
            ca.horzcat(1 / b, -1 / b),
            ca.horzcat(2 * self.wheel_signs[0] / r, 0),
            ca.horzcat(0, 2 * self.wheel_signs[1] / r),
        )

    def input_matrix(self, q_m):
        B = ca.SX.zeros(5, 2)
        B[3, 0] = 1
        B[4, 1] = 1
        return B

    def bodies(self, q_m):
        origin, chain = self.frame(q_m)
        R = rot_z(q_m[2])
        chassis = RigidBody("chassis", self.m_p, np.diag([self.I_p, self.I_p, self.I_p]), origin, chain)
        inertia = self.wheel_inertia or (np.diag([self.I_wd, self.I_w, self.I_wd]),) * 2  # spin about y
        wheels = [
            RigidBody(f"wheel_{side}", self.m_w, inertia[k], origin + ca.mtimes(R, ca.vertcat(-self.d, lateral, 0)),
                      chain + (("y", q_m[3 + k] if self.wheel_signs[k] > 0 else -q_m[3 + k]),))
            for k, (side, lateral) in enumerate((("R", -self.b), ("L", self.b)))
        ]
        return [chassis, *wheels]
