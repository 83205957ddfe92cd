"""The platform of class (2, 1): one centred driven and steered wheel, and a driven castor."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rot_z
from .base import Platform
from .dual_steer import _checked_fields

__all__ = ["SteeredWheelPlatform"]


@dataclass(frozen=True, eq=False)
class SteeredWheelPlatform(Platform):
    """Platform of class (2, 1): degree of mobility 2, degree of steerability 1.

    One centred orientable wheel, driven and steered, whose vertical steering axis through the
    wheel centre is the reference point and the platform frame's origin ``W``; X_p points
    forward. A **driven castor** swivels about a vertical axis at ``C = (c_x, c_y)`` in the
    platform frame (by default the right rear corner, 0.5 m behind ``W``) and its wheel trails
    that axis by ``d``: the wheel centre is
    ``C − d (cos γ, sin γ)`` with ``γ`` the swivel angle relative to the platform.
    ``q_m = (x, y, θ, β, γ, φ, φ_c)`` (``β`` the main wheel's steering angle, ``φ``, ``φ_c`` the
    wheel spins); ``η = (v, ω, β̇)``: the speed of ``W`` along the main wheel [m/s], the yaw rate
    [rad/s] and the steering rate — mobility 2 (translation along the wheel, rotation about its
    contact point), steerability 1.

    Constraints (l = 4 of n = 7): the main wheel rolls and does not slip sideways (that is all
    the platform's motion obeys); the castor wheel rolls (``ṗ_C · h_c = r_c φ̇_c``) and does not
    slip sideways, which gives its swivel rate ``γ̇ = ṗ_C · h_c⊥ / d − ω`` (``h_c`` the castor
    wheel's heading, ``ṗ_C`` the swivel point's velocity). So ``γ`` is a coordinate that no input
    controls: it aligns behind ``ṗ_C`` when moving forward (and turns away when reversing).

    Inputs ``(τ_drive, τ_steer, τ_castor)``: drive and steering torques of the main wheel and the
    castor's drive torque. With the first two only, ``B* = Gᵀ B`` has rank 2 (no force gives a
    yaw moment about ``W``); the driven castor's force acts along ``h_c`` with the lever arm
    ``b(γ) = c_x sin γ − c_y cos γ`` about ``W`` [m], and

    ``B* = [[1/r, 0, cos(β − γ)/r_c], [0, 0, b(γ)/r_c], [0, 1, 0]]``, ``det B* = −b(γ)/(r r_c)``:

    singular where the castor's heading lies along the line from ``C`` to the main wheel's
    steering axis ``W`` (``γ = atan2(−c_y, −c_x)`` mod π). That is the regularity condition
    ``"castor"`` (margin ``b(γ)`` [m], :meth:`input_regularity_margins`) of every law on this
    platform, and a pre-flight item (``γ`` follows the motion, see :meth:`swivel_rate`).

    With ``y1 = (X, Y, θ)`` no output depends on ``β``: the steering rate gives a zero column of
    ``Φ`` and no static law exists. After the dynamic extension (integrators on ``v̇``, ``ω̇`` and
    the arm accelerations) the platform block of the extended decoupling matrix, in the platform
    frame (columns: jerks of ``v`` and ``ω``, ``β̈``; output point ``(x_p, y_p)``), is

    ``[[cos β, −y_p, −v sin β], [sin β, x_p, v cos β], [0, 1, 0]]``, ``det Φ_m,ext = −v``

    (expand along the last row): singular at rest only, wherever the point is.

    Unactuated castors are neglected: a real base adds a free castor at the other rear corner.
    Its mass (about ``m_s + m_cw``, 0.6 kg by default, 2.7 % of the modelled 21.9 kg) and its
    swivel's yaw inertia would add to ``Q*`` a term that depends on its own swivel angle; the
    model leaves it out (the error in ``Q*`` is of that relative size), and the closed-form error
    match holds for the model as written.

    Defaults describe a small indoor base (our choice); ``SteeredWheelPlatform()`` builds it.

    Parameters
    ----------
    r, r_c : float
        Main and castor wheel radii [m].
    c_x, c_y : float
        Castor swivel axis in the platform frame [m] (any sign, not both zero).
    d : float
        Castor trail: swivel axis to the castor wheel centre [m].
    m_c, I_c, d_c : float
        Chassis mass [kg], yaw inertia about its mass centre [kg m^2], and the distance of that
        mass centre ahead of ``W`` [m] (any sign; behind by default).
    m_w, I_w, I_wd : float
        Main wheel: mass [kg], spin and diametral inertia [kg m^2].
    m_k, I_k : float
        Main wheel's steering knuckle: mass [kg], yaw inertia [kg m^2].
    m_s, I_s : float
        Castor fork (yawing with ``θ + γ`` about the swivel axis): mass [kg], yaw inertia [kg m^2].
    m_cw, I_cw, I_cwd : float
        Castor wheel: mass [kg], spin and diametral inertia [kg m^2].
    beta_max : float
        Steering stop of the main wheel [rad], ``0 < beta_max < π/2``.
    """

    r: float = 0.08
    r_c: float = 0.05
    c_x: float = -0.5
    c_y: float = -0.2
    d: float = 0.05
    m_c: float = 20.0
    I_c: float = 0.8
    d_c: float = -0.25
    m_w: float = 1.0
    I_w: float = 0.0032
    I_wd: float = 0.0016
    m_k: float = 0.3
    I_k: float = 0.0015
    m_s: float = 0.2
    I_s: float = 0.0004
    m_cw: float = 0.4
    I_cw: float = 0.0005
    I_cwd: float = 0.00025
    beta_max: float = 1.2

    coordinate_names = ("x", "y", "theta", "beta", "gamma", "phi", "phi_c")
    auxiliary_names = ("v", "omega", "dbeta")
    input_names = ("tau_drive", "tau_steer", "tau_castor")
    invariant_coordinates = (0, 1, 2, 5, 6)  # level ground, round wheels; β and γ are not
    #: Index of the main wheel's steering angle in q_m, and of the castor's swivel angle.
    steering_indices = (3,)
    swivel_index = 4
    mobility_class = (2, 1)  # (degree of mobility, degree of steerability)

    def __post_init__(self):
        _checked_fields(self, signed=("c_x", "c_y", "d_c"))
        if math.hypot(self.c_x, self.c_y) < 1e-3:
            raise ValueError("SteeredWheelPlatform: the castor swivel (c_x, c_y) must be away from "
                             f"the main wheel's steering axis, got ({self.c_x}, {self.c_y}) m")
        if not self.beta_max < math.pi / 2:
            raise ValueError(f"SteeredWheelPlatform.beta_max = {self.beta_max} rad: need beta_max < π/2")

    def lever_arm(self, gamma):
        """``b(γ) = c_x sin γ − c_y cos γ`` [m]: the moment arm of the castor's drive force about
        the main wheel's steering axis (``det B* = −b/(r r_c)``)."""
        return self.c_x * ca.sin(gamma) - self.c_y * ca.cos(gamma)

    @property
    def singular_swivel(self) -> float:
        """Swivel angle [rad] in ``(−π/2, π/2]`` at which ``b(γ) = 0`` (also ``+ π``): the castor
        heading along the line from its swivel axis to ``W``."""
        angle = math.atan2(-self.c_y, -self.c_x)
        return angle - math.pi if angle > math.pi / 2 else (angle + math.pi if angle <= -math.pi / 2 else angle)

    def swivel_rate(self, gamma, v, omega, beta):
        """``γ̇`` from the castor's lateral no-slip: ``[v sin(β − γ) + ω (c_x cos γ + c_y sin γ)]/d − ω``."""
        return (v * ca.sin(beta - gamma) + omega * (self.c_x * ca.cos(gamma) + self.c_y * ca.sin(gamma))) / self.d \
            - omega

    def constraint_matrix(self, q_m):
        theta, beta, gamma = q_m[2], q_m[3], q_m[4]
        psi, chi = theta + beta, theta + gamma  # headings of the main and the castor wheel
        A = ca.SX.zeros(4, 7)
        A[0, 0], A[0, 1] = -ca.sin(psi), ca.cos(psi)                 # main wheel: no lateral slip
        A[1, 0], A[1, 1], A[1, 5] = ca.cos(psi), ca.sin(psi), -self.r  # main wheel rolls
        # castor wheel centre C − d h_c: it rolls along h_c and does not slip across it
        A[2, 0], A[2, 1], A[2, 2], A[2, 6] = ca.cos(chi), ca.sin(chi), self.lever_arm(gamma), -self.r_c
        A[3, 0], A[3, 1] = -ca.sin(chi), ca.cos(chi)
        A[3, 2] = self.c_x * ca.cos(gamma) + self.c_y * ca.sin(gamma) - self.d
        A[3, 4] = -self.d
        return A

    def kinematics_matrix(self, q_m):
        theta, beta, gamma = q_m[2], q_m[3], q_m[4]
        G = ca.SX.zeros(7, 3)
        G[0, 0], G[1, 0] = ca.cos(theta + beta), ca.sin(theta + beta)
        G[2, 1] = G[3, 2] = 1
        G[4, 0], G[4, 1] = self.swivel_rate(gamma, 1, 0, beta), self.swivel_rate(gamma, 0, 1, beta)
        G[5, 0] = 1 / self.r
        G[6, 0], G[6, 1] = ca.cos(beta - gamma) / self.r_c, self.lever_arm(gamma) / self.r_c
        return G

    def input_matrix(self, q_m):
        B = ca.SX.zeros(7, 3)
        B[5, 0] = B[3, 1] = B[6, 2] = 1
        return B

    def bodies(self, q_m):
        origin, chain = self.frame(q_m)
        R = rot_z(q_m[2])
        at = lambda x_p, y_p: origin + ca.mtimes(R, ca.vertcat(x_p, y_p, 0))  # noqa: E731
        gamma = q_m[4]
        steered, swivel = chain + (("z", q_m[3]),), chain + (("z", gamma),)
        wheel = lambda m, I, Id: (m, np.diag([Id, I, Id]))  # noqa: E731 (spins about its y axis)
        return [
            RigidBody("chassis", self.m_c, np.diag([self.I_c] * 3), at(self.d_c, 0), chain),
            RigidBody("knuckle", self.m_k, np.diag([self.I_k] * 3), at(0, 0), steered),
            RigidBody("wheel", *wheel(self.m_w, self.I_w, self.I_wd), at(0, 0), steered + (("y", q_m[5]),)),
            RigidBody("castor_fork", self.m_s, np.diag([self.I_s] * 3), at(self.c_x, self.c_y), swivel),
            RigidBody("castor_wheel", *wheel(self.m_cw, self.I_cw, self.I_cwd),
                      at(self.c_x - self.d * ca.cos(gamma), self.c_y - self.d * ca.sin(gamma)),
                      swivel + (("y", q_m[6]),)),
        ]

    def regularity_margin(self, det_Phi_m, y1_is_world_point):
        return (det_Phi_m, "", "det Φ_m, identically zero for y1 = (X, Y, θ): the steering rate β̇ "
                "does not enter ẏ1, no static law exists (decouple with mm.ExtendedController)", 1e-3)

    def input_regularity_margins(self, q_m):
        """``det B* ≠ 0`` as a margin in physical units: ``[(name, margin, unit, meaning, threshold)]``."""
        return [("castor", self.lever_arm(q_m[4]), "m", "lever arm b(γ) of the driven castor's force about "
                 "the main wheel's steering axis: B* is singular when the castor's heading lies along the "
                 "line to that axis", 0.02)]

    def extended_regularity_margins(self, point, eta, q_m=None):
        """The extended law's condition ``det Φ_m,ext = −v ≠ 0`` (``y1`` = a world point and the
        heading or a world yaw) as a margin: ``[(name, margin, unit, meaning, threshold)]``."""
        return [("speed", eta[0], "m/s", "speed v of the main wheel's steering axis along the wheel: "
                 "the extended law is singular at rest", 0.05)]

    def steering_for_twist(self, u, w, omega):
        """``(v, β)`` that give the platform-frame velocity ``(u, w)`` of ``W`` (SX or numbers):
        ``β = atan(w/u)``, ``v = u / cos β`` (so ``|β| < π/2`` and ``v`` has the sign of ``u``)."""
        beta = ca.atan(w / u)
        return u / ca.cos(beta), beta

    def footprint(self):
        """Chassis outline around the main wheel and the castors, then the line from the castor's
        swivel to ``W`` (the castor heading must stay off it)."""
        x0, b = min(self.c_x, 0.0) - 0.1, max(abs(self.c_y), 0.1) + 0.05
        box = [[x0, -b], [0.12, -b], [0.12, b], [x0, b], [x0, -b]]
        return np.array(box + [[self.c_x, self.c_y], [0.0, 0.0]])

    @staticmethod
    def default_parameters() -> dict:
        return {f.name: f.default for f in fields(SteeredWheelPlatform)}
