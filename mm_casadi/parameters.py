"""Physical parameters of the paper's RTR mobile manipulator, in one validated object."""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

__all__ = ["RobotParameters", "PAPER_VALUES", "Parameter", "Parametrised", "is_symbolic"]

#: Parameters printed in the paper (Section 5); every other value is ours.
PAPER_VALUES = ("l2", "l3")


@dataclass(frozen=True)
class RobotParameters:
    """Geometry and inertia of an RTR arm on a unicycle (SI units).

    ``l2`` and ``l3`` are the paper's (Section 5). ``a`` is our choice (the paper leaves it
    open; with 0.2 m its trajectory stays regular); all masses, inertias, ``b`` and ``r`` are
    our realistic choices for a small indoor platform. Links are uniform, with their mass
    centre at mid-length.

    Attributes
    ----------
    l2, l3 : float
        Lengths of the horizontal link 2 and of the last link 3 [m] (paper).
    a : float
        Arm base offset along the platform's forward axis X_p [m].
    b : float
        Distance from the platform mass centre to each wheel (half track) [m].
    r : float
        Wheel radius [m].
    m_p, I_p : float
        Chassis mass [kg] and yaw inertia about its mass centre [kg m^2].
    m_w, I_w, I_wd : float
        Mass [kg] of one wheel, its spin inertia about the axle and its inertia about a
        diameter [kg m^2].
    m1, I1 : float
        Mass [kg] and yaw inertia [kg m^2] of link 1 (the vertical column, joint θ1).
    m2, I2 : float
        Mass [kg] and inertia about a vertical axis through its mass centre [kg m^2] of
        link 2 (carried by the prismatic joint θ2).
    m3, I3 : float
        Mass [kg] and inertia about a transverse axis through its mass centre [kg m^2] of
        link 3 (joint θ3); its inertia about its own long axis is neglected.
    g : float
        Gravitational acceleration [m/s^2]; 0 switches gravity off.
    """

    l2: float = 0.3
    l3: float = 0.2
    a: float = 0.2
    b: float = 0.2
    r: float = 0.08
    m_p: float = 20.0
    I_p: float = 0.6
    m_w: float = 1.0
    I_w: float = 0.0032
    I_wd: float = 0.0016
    m1: float = 2.0
    I1: float = 0.0025
    m2: float = 1.0
    I2: float = 0.0075
    m3: float = 0.5
    I3: float = 0.0017
    g: float = 9.81

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise TypeError(f"RobotParameters.{f.name} must be a real number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"RobotParameters.{f.name} must be finite, got {value!r}")
            if f.name == "g" and value < 0:
                raise ValueError(f"RobotParameters.g must be >= 0 [m/s^2], got {value!r}")
            # the arm base may sit anywhere along X_p (a, behind the axle too); g may be 0
            if f.name not in ("a", "g") and value <= 0:
                raise ValueError(f"RobotParameters.{f.name} must be > 0, got {value!r}")
            object.__setattr__(self, f.name, value)

    def replace(self, **overrides) -> "RobotParameters":
        """Return a copy with the named fields changed (validated again).

        Raises
        ------
        TypeError
            If a name is not a parameter.
        """
        unknown = set(overrides) - {f.name for f in fields(self)}
        if unknown:
            raise TypeError(f"unknown robot parameter(s): {', '.join(sorted(unknown))}")
        return replace(self, **overrides)

    def as_dict(self) -> dict:
        """The parameters as a plain ``{name: value}`` dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def is_symbolic(value) -> bool:
    """Whether ``value`` is a CasADi symbol or expression (a runtime parameter) rather than a number."""
    import casadi as ca

    return isinstance(value, (ca.SX, ca.MX))


@dataclass(frozen=True)
class Parameter:
    """A physical value of a platform or an arm that may become a runtime parameter.

    Attributes
    ----------
    name : str
        Unique within a robot (the name of the entry of the parameter vector ``p``).
    value : float
        The value the part was built with.
    unit : str
    lower : float
        Bound: the value must be ``> lower`` (``>= lower`` unless ``strict``).
    strict : bool
    """

    name: str
    value: float
    unit: str = "kg"
    lower: float = 0.0
    strict: bool = True


class Parametrised:
    """A part (platform or arm) that declares its physical parameters and can be rebuilt with
    other values, numbers or CasADi symbols (as Pinocchio casts a numeric model to CasADi
    scalars): the model built on a part with symbols is a function of them.

    A dataclass part lists the fields in :attr:`parameter_names` (masses by default in kg);
    a part whose parameters are not fields overrides :meth:`parameters` and :meth:`with_parameters`.
    """

    #: Fields that may become runtime parameters (the part's masses [kg]).
    parameter_names: tuple = ()

    def parameters(self) -> tuple:
        """The declared :class:`Parameter` s with the values this part holds."""
        return tuple(Parameter(n, getattr(self, n)) for n in self.parameter_names)

    def with_parameters(self, **values):
        """A copy with the named parameters set to ``values`` (numbers are validated as the
        constructor does; symbols are taken as they are).

        Raises
        ------
        ValueError
            A name the part does not declare.
        """
        import copy
        import dataclasses

        unknown = set(values) - {p.name for p in self.parameters()}
        if unknown:
            raise ValueError(f"{type(self).__name__}: no parameter(s) {', '.join(sorted(unknown))}; "
                             f"declared: {', '.join(p.name for p in self.parameters())}")
        if dataclasses.is_dataclass(self) and not any(is_symbolic(v) for v in values.values()):
            return dataclasses.replace(self, **values)
        part = copy.copy(self)
        for name, value in values.items():
            object.__setattr__(part, name, value)
        return part
