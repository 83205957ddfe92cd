"""The platform interface: Pfaff constraints A(q_m), kinematics G(q_m), inputs B(q_m), bodies (eqs. 1–3)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..parameters import Parametrised

__all__ = ["Platform"]


class Platform(Parametrised):
    """Interface of a nonholonomic platform; a new platform class is a sibling subclass.

    A subclass sets ``coordinate_names`` (q_m, length n), ``auxiliary_names`` (η, length m),
    ``input_names`` (length m) and implements the methods below as SX expressions of q_m.
    It declares its masses in ``parameter_names`` (:class:`~mm_casadi.parameters.Parametrised`):
    those become runtime parameters of generated code.
    """

    coordinate_names: tuple = ()
    auxiliary_names: tuple = ()
    input_names: tuple = ()
    #: Indices of q_m that the reduced dynamics (7) cannot depend on (symmetries of the
    #: Lagrangian, e.g. position and heading on level ground, the spin of axisymmetric wheels).
    invariant_coordinates: tuple = ()
    #: Campion's class ``(degree of mobility, degree of steerability)``, e.g. ``(2, 0)``.
    mobility_class: tuple | None = None

    def constraint_matrix(self, q_m: ca.SX) -> ca.SX:
        """Pfaff matrix ``A(q_m)`` (l × n) of ``A q̇_m = 0`` (eq. 1)."""
        raise NotImplementedError

    def kinematics_matrix(self, q_m: ca.SX) -> ca.SX:
        """``G(q_m)`` (n × m) of ``q̇_m = G η`` with ``A G = 0`` (eqs. 2–3)."""
        raise NotImplementedError

    def input_matrix(self, q_m: ca.SX) -> ca.SX:
        """``B(q_m)`` (n × m): generalised forces of the platform actuators."""
        raise NotImplementedError

    def bodies(self, q_m: ca.SX) -> list:
        """The platform's rigid bodies (:class:`RigidBody`) posed by ``q_m``."""
        raise NotImplementedError

    @property
    def effort_limits(self) -> tuple:
        """Per platform actuator: ``|u_i| ≤ effort_i`` [N m or N]; inf where unlimited."""
        return (np.inf,) * len(self.input_names)

    @property
    def velocity_limits(self) -> tuple:
        """Per platform actuator's joint: speed limit [rad/s or m/s]; inf where unlimited."""
        return (np.inf,) * len(self.input_names)

    def frame(self, q_m: ca.SX):
        """World pose ``(origin 3-vector, rotation chain)`` of the platform frame X_p Y_p
        (chain as in :class:`RigidBody`); by default the planar pose ``(x, y, θ)`` of the first
        coordinates, θ at :attr:`heading_index`."""
        return ca.vertcat(q_m[0], q_m[1], 0), (("z", q_m[self.heading_index]),)

    #: Index of the heading θ in q_m (platform frame yaw), or None.
    heading_index: int | None = 2

    def regularity_margin(self, det_Phi_m: ca.SX, y1_is_world_point: bool):
        """The platform's regularity condition ``det Φ_m ≠ 0`` as a margin in physical units.

        Returns ``(expr, unit, meaning, default threshold)``; the default is ``det Φ_m``
        itself. A subclass that knows its singular set returns a distance to it.
        """
        return det_Phi_m, "", "det Φ_m (the platform block of Φ is singular)", 1e-3

    def input_regularity_margins(self, q_m: ca.SX) -> list:
        """Conditions for ``B* = Gᵀ B`` to be invertible, as margins in physical units:
        ``[(name, margin SX, unit, meaning, default threshold)]``; none by default (a platform whose
        ``B*`` is constant or never singular). Every law on the platform checks them."""
        return []

    def footprint(self) -> np.ndarray:
        """Closed outline ``(F, 2)`` of the platform in its frame [m], for figures."""
        return np.array([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2], [-0.2, -0.2]])

    @staticmethod
    def default_parameters() -> dict:
        """Keyword arguments that build a sample platform of this class (documented defaults)."""
        return {}
