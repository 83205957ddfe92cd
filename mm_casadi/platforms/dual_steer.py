"""The platform of class (1, 2): two centred steerable wheels, front and rear, in the reduced bicycle form."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from ..bodies import RigidBody, rot_z
from .base import Platform

__all__ = ["DualSteerPlatform"]


def _checked_fields(obj, signed=()):
    """Every dataclass field of ``obj`` a finite float, and > 0 unless its name is in ``signed``."""
    name = type(obj).__name__
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not math.isfinite(float(value)):
            raise ValueError(f"{name}.{f.name} must be a finite number, got {value!r}")
        if f.name not in signed and float(value) <= 0:
            raise ValueError(f"{name}.{f.name} must be > 0, got {value!r}")
        object.__setattr__(obj, f.name, float(value))


@dataclass(frozen=True, eq=False)
class DualSteerPlatform(Platform):
    """Platform of class (1, 2): degree of mobility 1, degree of steerability 2.

    Two centred steerable wheels on the platform's axis, the front one at ``x_p = L/2`` and the
    rear one at ``x_p = −L/2`` (the reduced bicycle form of a four-wheel, both-axles-steered
    base; static support by castors, whose inertia is neglected). The reference point and the
    platform frame's origin is the **wheelbase midpoint**: the rear-axle midpoint would slide
    sideways as soon as the rear wheel steers. ``q_m = (x, y, θ, β_f, β_r, φ_f, φ_r)``; the
    auxiliary velocities are ``η = (v, β̇_f, β̇_r)`` with ``v`` the midpoint's longitudinal speed
    [m/s], so that (no lateral slip of either wheel)

    ``ω = θ̇ = v (tan β_f − tan β_r) / L``, lateral speed ``v (tan β_f + tan β_r) / 2``,
    ``φ̇_i = v / (r cos β_i)``.

    Inputs ``(τ_drive, τ_steer_f, τ_steer_r)``: **both wheels are driven** through a centre
    differential that splits ``τ_drive`` equally (``τ_drive/2`` on each spin), and each wheel has
    its own steering torque. Then ``B* = Gᵀ B = diag((sec β_f + sec β_r) / (2 r), 1, 1)`` — square
    and invertible on the whole domain ``|β_f|, |β_r| < π/2`` (its drive entry is ≥ 1/r).

    Constraints (l = 4 of n = 7): each wheel rolls and does not slip sideways. Mobility
    singularity: at ``|β_i| = π/2`` a wheel's axle line is the platform axis; with both there the
    two axle lines coincide and the instantaneous centre is anywhere on that line (``G`` holds
    ``tan β_i``). It is the regularity condition ``"steering"`` (margin ``π/2 − max |β_i|``
    [rad]); the steering stop ``beta_max`` is what the pre-flight checks against.

    With ``y1 = (X, Y, θ)`` (a world point and the heading) no output depends on the steering
    angles: ``Φ`` has zero columns for ``β̇_f, β̇_r`` and no static law exists. After the dynamic
    extension (integrators on ``v̇`` and the arm accelerations) the platform block of the extended
    decoupling matrix, in the platform frame, is (columns: jerk of ``v``, ``β̈_f``, ``β̈_r``)

    ``[[1 − ω' y_p, −v σ_f y_p/L, v σ_r y_p/L], [s + ω' x_p, v σ_f (1/2 + x_p/L), v σ_r (1/2 − x_p/L)],
    [ω', v σ_f/L, −v σ_r/L]]``

    with ``s = (tan β_f + tan β_r)/2``, ``ω' = (tan β_f − tan β_r)/L``, ``σ_i = sec² β_i`` and
    ``(x_p, y_p)`` the output point in the platform frame. Divide the last two columns by
    ``v σ_f`` and ``v σ_r`` and replace the third by their sum, ``(0, 1, 0)``; expanding along it
    leaves ``−[(1 − ω' y_p)/L + (y_p/L) ω'] = −1/L``, so
    ``det Φ_m,ext = −v² sec² β_f sec² β_r / L``: singular at rest only, wherever the point is
    (the rotation ``R(θ)`` to the world does not change it; a world yaw of the tool in place of
    θ neither, since it differs from θ by arm joints only).

    Defaults describe a small indoor base (our choice, 0.6 m wheelbase, 22.6 kg);
    ``DualSteerPlatform()`` builds it.

    Parameters
    ----------
    L : float
        Wheelbase: rear wheel centre to front wheel centre [m].
    r : float
        Wheel radius [m].
    m_c, I_c, d_c : float
        Chassis mass [kg], yaw inertia about its mass centre [kg m^2], and the distance of that
        mass centre ahead of the wheelbase midpoint [m] (any sign).
    m_w, I_w, I_wd : float
        Each wheel: mass [kg], spin and diametral inertia [kg m^2].
    m_k, I_k : float
        Each steering knuckle (yawing with its wheel about a vertical axis through the wheel
        centre): mass [kg], yaw inertia [kg m^2].
    beta_max : float
        Steering stop of both wheels [rad], ``0 < beta_max < π/2``.
    b : float
        Half width of the chassis outline [m] (figures only).
    """

    L: float = 0.6
    r: float = 0.08
    m_c: float = 20.0
    I_c: float = 0.8
    d_c: float = 0.0
    m_w: float = 1.0
    I_w: float = 0.0032
    I_wd: float = 0.0016
    m_k: float = 0.3
    I_k: float = 0.0015
    beta_max: float = 0.6
    b: float = 0.2

    coordinate_names = ("x", "y", "theta", "beta_f", "beta_r", "phi_f", "phi_r")
    auxiliary_names = ("v", "dbeta_f", "dbeta_r")
    input_names = ("tau_drive", "tau_steer_f", "tau_steer_r")
    invariant_coordinates = (0, 1, 2, 5, 6)  # level ground, round wheels; the steering angles are not
    #: Indices of the steering angles in q_m (what the pre-flight reads).
    steering_indices = (3, 4)
    mobility_class = (1, 2)  # (degree of mobility, degree of steerability)

    def __post_init__(self):
        _checked_fields(self, signed=("d_c",))
        if not self.beta_max < math.pi / 2:
            raise ValueError(f"DualSteerPlatform.beta_max = {self.beta_max} rad: need beta_max < π/2 "
                             "(G holds tan β; at π/2 the wheel's axle line is the platform axis)")

    def _wheels(self):
        """``(name, x_p, steering index, spin index)`` of the front and rear wheel."""
        return (("f", self.L / 2, 3, 5), ("r", -self.L / 2, 4, 6))

    def constraint_matrix(self, q_m):
        theta = q_m[2]
        rows = []
        for _, x_i, steer, spin in self._wheels():
            psi, beta = theta + q_m[steer], q_m[steer]
            lateral = ca.SX.zeros(1, 7)  # wheel centre at (x_i, 0): no velocity across the wheel
            lateral[0], lateral[1], lateral[2] = -ca.sin(psi), ca.cos(psi), x_i * ca.cos(beta)
            rolling = ca.SX.zeros(1, 7)  # ... and its velocity along the wheel is r φ̇_i
            rolling[0], rolling[1], rolling[2] = ca.cos(psi), ca.sin(psi), x_i * ca.sin(beta)
            rolling[spin] = -self.r
            rows += [lateral, rolling]
        return ca.vertcat(*rows)

    def kinematics_matrix(self, q_m):
        theta, tf, tr = q_m[2], ca.tan(q_m[3]), ca.tan(q_m[4])
        lateral = (tf + tr) / 2  # lateral speed of the midpoint per unit v
        G = ca.SX.zeros(7, 3)
        G[0, 0] = ca.cos(theta) - lateral * ca.sin(theta)
        G[1, 0] = ca.sin(theta) + lateral * ca.cos(theta)
        G[2, 0] = (tf - tr) / self.L
        G[3, 1] = G[4, 2] = 1
        G[5, 0], G[6, 0] = 1 / (self.r * ca.cos(q_m[3])), 1 / (self.r * ca.cos(q_m[4]))
        return G

    def input_matrix(self, q_m):
        B = ca.SX.zeros(7, 3)
        B[5, 0] = B[6, 0] = 0.5  # centre differential: half the drive torque on each wheel
        B[3, 1] = B[4, 2] = 1
        return B

    def bodies(self, q_m):
        origin, chain = self.frame(q_m)
        R = rot_z(q_m[2])
        at = lambda x_p: origin + ca.mtimes(R, ca.vertcat(x_p, 0, 0))  # noqa: E731
        bodies = [RigidBody("chassis", self.m_c, np.diag([self.I_c] * 3), at(self.d_c), chain)]
        wheel = np.diag([self.I_wd, self.I_w, self.I_wd])  # spins about its y axis
        for name, x_i, steer, spin in self._wheels():
            steered = chain + (("z", q_m[steer]),)
            bodies.append(RigidBody(f"knuckle_{name}", self.m_k, np.diag([self.I_k] * 3), at(x_i), steered))
            bodies.append(RigidBody(f"wheel_{name}", self.m_w, wheel, at(x_i), steered + (("y", q_m[spin]),)))
        return bodies

    def regularity_margin(self, det_Phi_m, y1_is_world_point):
        return (det_Phi_m, "", "det Φ_m, identically zero for y1 = (X, Y, θ): the steering rates "
                "β̇_f, β̇_r do not enter ẏ1, no static law exists (decouple with mm.ExtendedController)", 1e-3)

    def extended_regularity_margins(self, point, eta, q_m=None):
        """The extended law's condition ``det Φ_m,ext = −v² sec² β_f sec² β_r / L ≠ 0`` (for
        ``y1`` = a world point and the heading or a world yaw) as margins in physical units:
        ``(name, margin, unit, meaning, default threshold)`` each."""
        margins = [("speed", eta[0], "m/s", "longitudinal speed v of the wheelbase midpoint: the "
                    "extended law is singular at rest", 0.05)]
        if q_m is not None:
            margins.append(("steering", math.pi / 2 - ca.fmax(ca.fabs(q_m[3]), ca.fabs(q_m[4])), "rad",
                            "steering angle of the front or rear wheel from ±π/2, where its axle line "
                            "becomes the platform axis (mobility singularity)", 0.05))
        return margins

    def steering_for_twist(self, u, w, omega):
        """``(v, β_f, β_r)`` that give the platform-frame twist ``(u, w, ω)`` of the midpoint
        (SX or numbers): ``v = u``, ``tan β_f = (w + ω L/2)/u``, ``tan β_r = (w − ω L/2)/u``."""
        return u, ca.atan((w + omega * self.L / 2) / u), ca.atan((w - omega * self.L / 2) / u)

    def footprint(self):
        """Chassis outline (0.1 m beyond each wheel), then the platform axis through both wheels."""
        h, b = self.L / 2 + 0.1, self.b
        box = [[-h, -b], [h, -b], [h, b], [-h, b], [-h, -b]]
        return np.array(box + [[-self.L / 2, 0], [self.L / 2, 0]])

    @staticmethod
    def default_parameters() -> dict:
        return {f.name: f.default for f in fields(DualSteerPlatform)}
