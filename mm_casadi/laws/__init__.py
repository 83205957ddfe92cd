"""Control laws: the :class:`ControlLaw` interface (:mod:`.base`), the static decoupling law
(:mod:`.static`) and the extended law by dynamic extension (:mod:`.extended`)."""
from .base import OUTPUT_TERMS, RK4_STABILITY, ControlLaw, TrajectoryTerm, Transition
from .extended import ExtendedController, desired_derivatives, extended_system
from .static import DecouplingController

__all__ = ["ControlLaw", "TrajectoryTerm", "Transition", "OUTPUT_TERMS", "RK4_STABILITY",
           "DecouplingController", "ExtendedController", "extended_system", "desired_derivatives"]
