"""Control laws: the :class:`ControlLaw` interface (:mod:`.base`), the static decoupling law
(:mod:`.static`, with the torque QP of :mod:`mm_casadi.limited`), the extended law by dynamic
extension (:mod:`.extended`), the static law with integral action (:mod:`.integral`) and the
start from rest of a car-like platform (:mod:`.startup`)."""
from .base import OUTPUT_TERMS, RK4_STABILITY, ControlLaw, TrajectoryTerm, Transition
from .extended import ExtendedController, desired_derivatives, extended_system
from .integral import IntegralController, integral_error
from .startup import StartFromRest, start_from_rest, startup_outputs, startup_reference
from .static import DecouplingController

__all__ = ["ControlLaw", "TrajectoryTerm", "Transition", "OUTPUT_TERMS", "RK4_STABILITY",
           "DecouplingController", "ExtendedController", "extended_system", "desired_derivatives",
           "IntegralController", "integral_error",
           "StartFromRest", "start_from_rest", "startup_outputs", "startup_reference"]
