"""The static decoupling law (old module path): :mod:`mm_casadi.laws.static` and :mod:`mm_casadi.error_dynamics`."""
from .error_dynamics import OvershootWarning, closed_form_error, error_poles
from .laws.static import DecouplingController

__all__ = ["DecouplingController", "closed_form_error", "error_poles", "OvershootWarning"]
