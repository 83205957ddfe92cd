"""The extended law (old module path): :mod:`mm_casadi.laws.extended` and :mod:`mm_casadi.error_dynamics`."""
from .error_dynamics import hurwitz_gains, third_order_error
from .laws.extended import ExtendedController, desired_derivatives, extended_system

__all__ = ["ExtendedController", "extended_system", "hurwitz_gains", "third_order_error",
           "desired_derivatives"]
