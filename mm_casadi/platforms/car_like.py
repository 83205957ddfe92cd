"""The car-like platform of class (1, 1): rear axle driven through a differential, Ackermann front steering."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rot_z
from ..validation import as_limits
from .base import Platform

__all__ = ["CarLikePlatform"]


@dataclass(frozen=True, eq=False)
class CarLikePlatform(Platform):
    """Car-like platform of class (1, 1): degree of mobility 1, degree of steerability 1.

    Two rear wheels on a common axle, driven through an open differential; two front wheels
    steered by an Ackermann linkage through the virtual (bicycle) angle β, so that all wheel
    axes meet at one instantaneous centre on the rear-axle line: the left front wheel turns
    by ``β_L = atan2(L sin β, L cos β − b_f sin β)``, the right one by
    ``β_R = atan2(L sin β, L cos β + b_f sin β)``. (Both front wheels at the *same* angle β
    would lock the platform: with the rear axle their three no-slip rows reach rank 3 on
    ``(ẋ, ẏ, θ̇)`` for β ≠ 0.)

    The reference point and the platform frame's origin is the rear-axle midpoint; X_p points
    forward, the right wheels sit at ``y_p < 0``. ``q_m = (x, y, θ, β, φ_RR, φ_RL, φ_FR, φ_FL)``
    (rear right, rear left, front right, front left wheel spins); the auxiliary velocities are
    ``η = (v, β̇)`` with ``v`` the forward speed of the rear-axle midpoint [m/s], so
    ``θ̇ = v tan β / L``; inputs ``(τ_drive, τ_steer)``: the drive torque on the rear axle [N m]
    (split equally between the two rear wheels by the differential, so ``B*`` has
    ``1/r`` for it) and the steering torque on β [N m].

    Constraints (l = 6 of n = 8): the rear axle does not slip sideways, the four wheels roll,
    and the virtual front wheel does not slip sideways — the two real front wheels' lateral
    no-slip rows are combinations of it and the rear axle's (that is what the Ackermann
    geometry is for), so only the virtual row is kept and ``A`` has full rank.

    Defaults describe a small indoor car-like base (our choice, 0.5 m wheelbase, 24 kg);
    ``CarLikePlatform()`` builds it. Valid for ``|β| < π/2`` (``G`` holds ``tan β``); the
    steering stop ``beta_max`` is what pre-flight checks against.

    Parameters
    ----------
    L : float
        Wheelbase: rear-axle midpoint to the front axle [m].
    b, b_f : float
        Rear and front half tracks [m].
    r, r_f : float
        Rear and front wheel radii [m].
    m_c, I_c, d_c : float
        Chassis mass [kg], its yaw inertia about its mass centre [kg m^2], and the distance of
        that mass centre ahead of the rear axle [m] (any sign).
    m_w, I_w, I_wd : float
        Rear wheel: mass [kg], spin and diametral inertia [kg m^2].
    m_f, I_f, I_fd : float
        Front wheel: mass [kg], spin and diametral inertia [kg m^2].
    m_k, I_k : float
        Steering knuckle of each front wheel (its share of the steering assembly, yawing with
        the wheel about a kingpin through the wheel centre): mass [kg], yaw inertia [kg m^2].
    beta_max : float
        Steering stop [rad], ``0 < beta_max < π/2`` with ``tan beta_max < L / b_f``.
    effort_limits, velocity_limits : tuple of 2 float
        ``|τ_drive|, |τ_steer|`` limits [N m] and ``|v / r|`` [rad/s], ``|β̇|`` [rad/s] limits of the
        drive's and the steering's speeds (inf: unlimited, the default).
    """

    L: float = 0.5
    b: float = 0.2
    b_f: float = 0.2
    r: float = 0.08
    r_f: float = 0.08
    m_c: float = 20.0
    I_c: float = 0.8
    d_c: float = 0.25
    m_w: float = 1.0
    I_w: float = 0.0032
    I_wd: float = 0.0016
    m_f: float = 0.8
    I_f: float = 0.0026
    I_fd: float = 0.0013
    m_k: float = 0.3
    I_k: float = 0.0015
    beta_max: float = 0.6
    effort_limits: tuple = (np.inf, np.inf)
    velocity_limits: tuple = (np.inf, np.inf)

    coordinate_names = ("x", "y", "theta", "beta", "phi_RR", "phi_RL", "phi_FR", "phi_FL")
    auxiliary_names = ("v", "dbeta")
    input_names = ("tau_drive", "tau_steer")
    parameter_names = ("m_c", "m_w", "m_f", "m_k")
    invariant_coordinates = (0, 1, 2, 4, 5, 6, 7)  # level ground, round wheels; β is not
    mobility_class = (1, 1)  # (degree of mobility, degree of steerability)

    def __post_init__(self):
        for key in ("effort_limits", "velocity_limits"):
            object.__setattr__(self, key, as_limits(f"CarLikePlatform.{key}", getattr(self, key), 2))
        for f in fields(self):
            if f.name in ("effort_limits", "velocity_limits"):
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(float(value)):
                raise ValueError(f"CarLikePlatform.{f.name} must be a finite number, got {value!r}")
            if f.name != "d_c" and float(value) <= 0:
                raise ValueError(f"CarLikePlatform.{f.name} must be > 0, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        if not (self.beta_max < math.pi / 2 and math.tan(self.beta_max) < self.L / self.b_f):
            raise ValueError(f"CarLikePlatform.beta_max = {self.beta_max} rad: need beta_max < π/2 "
                             f"and tan(beta_max) < L / b_f = {self.L / self.b_f:.4g} (the inner "
                             "front wheel would turn past 90°)")

    def regularity_margin(self, det_Phi_m, y1_is_world_point):
        if not y1_is_world_point:
            return super().regularity_margin(det_Phi_m, y1_is_world_point)
        return (det_Phi_m, "", "det Φ_m, identically zero for a world point y1: the steering rate "
                "β̇ does not enter ẏ1, no static law exists (decouple with mm.ExtendedController)", 1e-3)

    def extended_regularity_margins(self, point, eta, q_m=None):
        """The extended law's condition ``det Φ_m,ext = v x_p / (L cos² β) ≠ 0`` for a world
        point ``y1`` at platform coordinates ``point = (x_p, y_p)``, as two margins in physical
        units: ``(name, margin, unit, meaning, default threshold)`` each (``cos β ≠ 0`` holds on
        the platform's domain ``|β| < π/2``)."""
        return [("speed", eta[0], "m/s", "speed v of the rear-axle midpoint: the extended law is "
                 "singular at rest", 0.05),
                ("platform", point[0], "m", "distance x_p of the output point ahead of the rear-axle "
                 "line: it must stay on one side of it", 0.02)]

    def footprint(self):
        """Chassis outline (0.1 m overhangs), then the rear axle drawn across it (x_p = 0)."""
        L, b = self.L, max(self.b, self.b_f)
        box = [[-0.1, -b], [L + 0.1, -b], [L + 0.1, b], [-0.1, b], [-0.1, -b]]
        return np.array(box + [[0, -b], [0, b]])

    @staticmethod
    def default_parameters() -> dict:
        return {f.name: f.default for f in fields(CarLikePlatform)}

    def wheel_steering_angles(self, beta):
        """Ackermann angles ``(β_R, β_L)`` [rad] of the right and left front wheels."""
        s, c = ca.sin(beta), ca.cos(beta)
        return (ca.atan2(self.L * s, self.L * c + self.b_f * s),
                ca.atan2(self.L * s, self.L * c - self.b_f * s))

    def _front_wheels(self):
        """``(lateral position y_p, spin index)`` of the right and left front wheels."""
        return ((-self.b_f, 6), (self.b_f, 7))

    def constraint_matrix(self, q_m):
        theta, beta = q_m[2], q_m[3]
        c, s, b, r, L = ca.cos(theta), ca.sin(theta), self.b, self.r, self.L
        rows = [
            ca.horzcat(-s, c, 0, 0, 0, 0, 0, 0),                  # rear axle: no lateral slip
            ca.horzcat(c, s, b, 0, -r, 0, 0, 0),                  # rear right wheel rolls
            ca.horzcat(c, s, -b, 0, 0, -r, 0, 0),                 # rear left wheel rolls
            ca.horzcat(-ca.sin(theta + beta), ca.cos(theta + beta), L * ca.cos(beta),
                       0, 0, 0, 0, 0),                            # virtual front wheel: no lateral slip
        ]
        for (lateral, index), beta_i in zip(self._front_wheels(), self.wheel_steering_angles(beta)):
            row = ca.SX.zeros(1, 8)  # front wheel at (L, lateral) rolls along its heading θ + β_i
            row[0], row[1] = ca.cos(theta + beta_i), ca.sin(theta + beta_i)
            row[2] = -lateral * ca.cos(beta_i) + L * ca.sin(beta_i)
            row[index] = -self.r_f
            rows.append(row)
        return ca.vertcat(*rows)

    def kinematics_matrix(self, q_m):
        theta, beta = q_m[2], q_m[3]
        L, t = self.L, ca.tan(beta)
        G = ca.SX.zeros(8, 2)
        G[0, 0], G[1, 0], G[2, 0] = ca.cos(theta), ca.sin(theta), t / L
        G[4, 0], G[5, 0] = (1 + self.b * t / L) / self.r, (1 - self.b * t / L) / self.r
        for (lateral, index), beta_i in zip(self._front_wheels(), self.wheel_steering_angles(beta)):
            # rim speed = velocity of (L, lateral) along the wheel heading, per unit v
            G[index, 0] = (ca.cos(beta_i) * (1 - lateral * t / L) + ca.sin(beta_i) * t) / self.r_f
        G[3, 1] = 1
        return G

    def input_matrix(self, q_m):
        B = ca.SX.zeros(8, 2)
        B[4, 0] = B[5, 0] = 0.5  # open differential: half the drive torque on each rear wheel
        B[3, 1] = 1
        return B

    def bodies(self, q_m):
        origin, chain = self.frame(q_m)
        R = rot_z(q_m[2])
        at = lambda x_p, y_p: origin + ca.mtimes(R, ca.vertcat(x_p, y_p, 0))  # noqa: E731
        bodies = [RigidBody("chassis", self.m_c, np.diag([self.I_c] * 3), at(self.d_c, 0), chain)]
        rear = np.diag([self.I_wd, self.I_w, self.I_wd])  # wheels spin about their y axis
        for side, lateral, index in (("RR", -self.b, 4), ("RL", self.b, 5)):
            bodies.append(RigidBody(f"wheel_{side}", self.m_w, rear, at(0, lateral),
                                    chain + (("y", q_m[index]),)))
        front = np.diag([self.I_fd, self.I_f, self.I_fd])
        for side, (lateral, index), beta_i in zip(("FR", "FL"), self._front_wheels(),
                                                  self.wheel_steering_angles(q_m[3])):
            steered = chain + (("z", beta_i),)
            bodies.append(RigidBody(f"knuckle_{side}", self.m_k, np.diag([self.I_k] * 3),
                                    at(self.L, lateral), steered))
            bodies.append(RigidBody(f"wheel_{side}", self.m_f, front, at(self.L, lateral),
                                    steered + (("y", q_m[index]),)))
        return bodies
