"""Control laws: the :class:`ControlLaw` interface (:mod:`.base`), the static decoupling law
(:mod:`.static`, with the torque QP of :mod:`mm_casadi.limited`), the extended law by dynamic
extension (:mod:`.extended`), the static law with integral action (:mod:`.integral`) and the
start from rest of a car-like platform (:mod:`.startup`)."""
from .base import OUTPUT_TERMS, RK4_STABILITY, ControlLaw, TrajectoryTerm, Transition
from .static import DecouplingController  # registered first: the scenario files' default law
from .extended import ExtendedController, desired_derivatives, extended_system  # noqa: I001
from .integral import IntegralController, integral_error
from .startup import StartupLaw, reference_pose, start_from_rest, startup_outputs, startup_reference

__all__ = ["ControlLaw", "TrajectoryTerm", "Transition", "OUTPUT_TERMS", "RK4_STABILITY",
           "DecouplingController", "ExtendedController", "extended_system", "desired_derivatives",
           "IntegralController", "integral_error",
           "StartupLaw", "start_from_rest", "reference_pose", "startup_outputs", "startup_reference"]
