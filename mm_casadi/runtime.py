"""Runtime parameters of generated code: payload and link masses, gains and thresholds as one vector p."""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arms import Arm
from .bodies import RigidBody, rotation_matrix
from .model import build_model
from .platforms import Platform

__all__ = ["PayloadArm", "ParameterCoordinates", "RuntimeParameters", "with_payload",
           "runtime_functions"]


class _Delegating:
    """Everything not defined here is the wrapped object's (``_wrapped`` names the field)."""

    _wrapped = ""

    def __getattr__(self, name):
        if name.startswith("__") or name == self._wrapped:
            raise AttributeError(name)
        return getattr(getattr(self, self._wrapped), name)


@dataclass(frozen=True, eq=False)
class PayloadArm(_Delegating):
    """``arm`` carrying a point mass at a fixed position in its tool frame.

    Everything but :meth:`bodies` is ``arm``'s (joints, frames, limits, inverse kinematics).

    Parameters
    ----------
    arm : Arm
    mass : float or casadi.SX
        Payload mass [kg] (0: no payload, and no term in any graph).
    position : sequence of 3 floats or casadi.SX
        Its mass centre in the ``"tool"`` frame of ``arm`` [m].
    """

    arm: Arm
    mass: object
    position: tuple
    _wrapped = "arm"

    def bodies(self, q_r, origin, chain):
        local, tool_chain = self.arm.frames(q_r)["tool"]
        tool = tuple(chain) + tuple(tool_chain)  # world-from-tool rotation chain
        at = (origin + ca.mtimes(rotation_matrix(chain), local)
              + ca.mtimes(rotation_matrix(tool), ca.vertcat(*self.position)))
        return self.arm.bodies(q_r, origin, chain) + [RigidBody("payload", self.mass, np.zeros((3, 3)), at, tool)]


@dataclass(frozen=True, eq=False)
class ParameterCoordinates(_Delegating):
    """``platform`` with runtime parameters appended to its coordinates as constants.

    ``q_m = (platform coordinates, parameters)``; the parameters never move (``q̇ = 0``
    there: zero rows of ``G`` and ``B``, an identity block of ``A``), so the dynamics built
    on it are Functions of the parameters through ``q``.
    """

    platform: Platform
    names: tuple
    _wrapped = "platform"

    @property
    def coordinate_names(self):
        return tuple(self.platform.coordinate_names) + tuple(self.names)

    def _own(self, q_m):
        return q_m[:len(self.platform.coordinate_names)]

    def constraint_matrix(self, q_m):
        return ca.diagcat(self.platform.constraint_matrix(self._own(q_m)), ca.SX.eye(len(self.names)))

    def kinematics_matrix(self, q_m):
        G = self.platform.kinematics_matrix(self._own(q_m))
        return ca.vertcat(G, ca.SX.zeros(len(self.names), G.shape[1]))

    def input_matrix(self, q_m):
        B = self.platform.input_matrix(self._own(q_m))
        return ca.vertcat(B, ca.SX.zeros(len(self.names), B.shape[1]))

    def bodies(self, q_m):
        return self.platform.bodies(self._own(q_m))

    def frame(self, q_m):
        return self.platform.frame(self._own(q_m))


def _gravity(robot) -> float:
    if robot.params is None:
        raise ValueError(f"{robot.name}: a robot without parameters cannot be rebuilt with a payload")
    return robot.params.g


def with_payload(robot, mass: float, position=(0.0, 0.0, 0.0)):
    """``robot`` rebuilt with a point mass ``mass`` [kg] at ``position`` [m] in its tool frame."""
    return build_model(robot.name, robot.platform, PayloadArm(robot.arm, mass, tuple(position)),
                       _gravity(robot), robot.params)


def _link_masses(arm) -> tuple:
    """Names of the arm's link-mass fields (``m1``, ``m2``, ...), if it is a dataclass."""
    if not dataclasses.is_dataclass(arm):
        return ()
    return tuple(f.name for f in dataclasses.fields(arm) if re.fullmatch(r"m\d+", f.name))


@dataclass(frozen=True, eq=False)
class RuntimeParameters:
    """Layout of the parameter vector ``p`` every generated function takes.

    ``p = (model parameters, K_p, K_d, thresholds)``: the model part is empty in the fixed
    build; in the parametric one it is the payload mass and position in the tool frame and
    the link masses (inertias about the mass centres unchanged).

    Attributes
    ----------
    names, units : tuple of str
        One per entry.
    defaults : numpy.ndarray
        The values of the controller the code was generated from.
    lower : numpy.ndarray
        Bounds: each entry must be ``>= lower`` (``> lower`` where ``strict``), and finite.
    strict : numpy.ndarray of bool
    n_model, ny, n_conditions : int
        Sizes of the three blocks (gains are two blocks of ``ny``).
    """

    names: tuple
    units: tuple
    defaults: np.ndarray
    lower: np.ndarray
    strict: np.ndarray
    n_model: int
    ny: int
    n_conditions: int

    @property
    def size(self) -> int:
        return len(self.names)

    @property
    def kp(self) -> slice:
        return slice(self.n_model, self.n_model + self.ny)

    @property
    def kd(self) -> slice:
        return slice(self.n_model + self.ny, self.n_model + 2 * self.ny)

    @property
    def thresholds(self) -> slice:
        return slice(self.n_model + 2 * self.ny, self.size)

    def check(self, p, name: str = "p") -> np.ndarray:
        """``p`` as a float vector within bounds; ``ValueError`` naming the first bad entry."""
        p = np.asarray(p, dtype=float)
        if p.shape != (self.size,):
            raise ValueError(f"{name} must have {self.size} entries ({', '.join(self.names)}), got shape {p.shape}")
        for i, value in enumerate(p):
            bound = self.lower[i]
            if not np.isfinite(value) or not (value > bound if self.strict[i] else value >= bound):
                rule = f"{'>' if self.strict[i] else '>='} {bound:g}" if np.isfinite(bound) else "finite"
                raise ValueError(f"{name}: {self.names[i]} must be {rule}, got {value!r}")
        return p

    def vector(self, base=None, **changes) -> np.ndarray:
        """A checked ``p``: ``base`` (default: :attr:`defaults`) with entries changed by name.

        Besides single names, ``Kp``/``Kd`` take a scalar or one value per output,
        ``thresholds`` one per condition and ``payload_position`` three values.
        """
        p = np.array(self.defaults if base is None else base, dtype=float)
        groups = {"Kp": self.kp, "Kd": self.kd, "thresholds": self.thresholds}
        if "payload_x" in self.names:
            i = self.names.index("payload_x")
            groups["payload_position"] = slice(i, i + 3)
        for key, value in changes.items():
            where = groups.get(key, self.names.index(key) if key in self.names else None)
            if where is None:
                raise ValueError(f"unknown runtime parameter {key!r}; known: {', '.join(self.names)}, "
                                 f"{', '.join(groups)}")
            value = np.asarray(value, dtype=float)
            try:
                p[where] = value
            except ValueError:
                raise ValueError(f"{key} must be a scalar or have {len(p[where])} entries, "
                                 f"got shape {value.shape}") from None
        return self.check(p)

    def as_dict(self) -> dict:
        """Plain-JSON description (for the manifest)."""
        return {"names": list(self.names), "units": list(self.units),
                "defaults": [float(v) for v in self.defaults],
                "lower": [None if not np.isfinite(v) else float(v) for v in self.lower],
                "strict": [bool(s) for s in self.strict], "n_model": self.n_model, "ny": self.ny,
                "n_conditions": self.n_conditions}

    @classmethod
    def from_dict(cls, d: dict) -> "RuntimeParameters":
        lower = np.array([-np.inf if v is None else v for v in d["lower"]], dtype=float)
        return cls(tuple(d["names"]), tuple(d["units"]), np.array(d["defaults"], dtype=float), lower,
                   np.array(d["strict"], dtype=bool), int(d["n_model"]), int(d["ny"]), int(d["n_conditions"]))


def _parametric_robot(robot):
    """The robot with symbolic payload and link masses, as constant coordinates of ``q``.

    Returns ``(robot_p, names, units, defaults, lower, strict)`` of the model parameters.
    """
    masses = _link_masses(robot.arm)
    names = ("payload_mass", "payload_x", "payload_y", "payload_z") + masses
    defaults = [0.0, 0.0, 0.0, 0.0] + [float(getattr(robot.arm, m)) for m in masses]
    P = {n: ca.SX.sym(n) for n in names}
    arm = dataclasses.replace(robot.arm, **{m: P[m] for m in masses}) if masses else robot.arm
    arm = PayloadArm(arm, P["payload_mass"], (P["payload_x"], P["payload_y"], P["payload_z"]))
    free = build_model(robot.name, ParameterCoordinates(robot.platform, names), arm, _gravity(robot),
                       robot.params, parameters=tuple(zip(P.values(), defaults)))
    # the symbols the bodies hold become the coordinates build_model made for them
    n0 = robot.n_platform
    symbols = ca.vertcat(*P.values())

    def bind(f: ca.Function) -> ca.Function:
        ins = f.sx_in()
        outs = ca.substitute(f.call(ins), [symbols], [ins[0][n0:n0 + len(names)]])
        return ca.Function(f.name(), ins, outs, f.name_in(), f.name_out(), {"cse": True})

    coordinates = free.q[n0:n0 + len(names)]
    expr = free.expr.mapped(lambda v: ca.substitute(v, symbols, coordinates))
    robot_p = dataclasses.replace(free, expr=expr, dynamics=free.dynamics.mapped(bind))
    lower = [0.0, -np.inf, -np.inf, -np.inf] + [0.0] * len(masses)
    strict = [False] * 4 + [True] * len(masses)
    units = ("kg", "m", "m", "m") + ("kg",) * len(masses)
    return robot_p, names, units, defaults, lower, strict


def runtime_functions(controller, parametric: bool = False):
    """The parameter layout and the two Functions of generated code that depend on ``p``.

    Returns
    -------
    parameters : RuntimeParameters
    law : casadi.Function
        ``(q, z, yd, yd_dot, yd_ddot, p) -> (u, margins)``; ``margins`` one per condition.
    forward : casadi.Function
        ``(q, z, u, p) -> (qdot, zdot)``: the model's forward dynamics.
    """
    robot, outputs = controller.robot, controller.outputs
    conditions, thresholds = outputs.conditions, controller.thresholds
    ny, nq, nz = outputs.ny, robot.nq, robot.nz
    gain_names = tuple(f"{k}_{label}" for k in ("Kp", "Kd") for label in outputs.labels)
    if parametric:
        model, names, units, defaults, lower, strict = _parametric_robot(robot)
        law_controller = dataclasses.replace(controller, robot=model, outputs=outputs.rebuild(model))
    else:
        model, names, units, defaults, lower, strict = robot, (), (), [], [], []
        law_controller = controller
    n_model = len(names)
    parameters = RuntimeParameters(
        names=names + gain_names + tuple(f"threshold_{c.name}" for c in conditions),
        units=units + ("1/s^2",) * ny + ("1/s",) * ny + tuple(c.unit for c in conditions),
        defaults=np.r_[defaults, controller.Kp, controller.Kd, thresholds],
        lower=np.r_[lower, np.zeros(2 * ny + len(conditions))],
        strict=np.r_[np.array(strict, dtype=bool), np.ones(2 * ny + len(conditions), dtype=bool)],
        n_model=n_model, ny=ny, n_conditions=len(conditions))
    q, z, u = ca.SX.sym("q", nq), ca.SX.sym("z", nz), ca.SX.sym("u", nz)
    yd, yd_dot, yd_ddot = (ca.SX.sym(n, ny) for n in ("yd", "yd_dot", "yd_ddot"))
    p = ca.SX.sym("p", parameters.size)
    n0 = robot.n_platform
    q_model = ca.vertcat(q[:n0], p[:n_model], q[n0:]) if parametric else q
    out = law_controller.law_with_gains(q_model, z, yd, yd_dot, yd_ddot, p[parameters.kp], p[parameters.kd])
    law = ca.Function(f"{robot.name}_law", [q, z, yd, yd_dot, yd_ddot, p], list(out),
                      ["q", "z", "yd", "yd_dot", "yd_ddot", "p"], ["u", "margins"], {"cse": True})
    qdot, zdot = model.dynamics.forward(q_model, z, u)
    if parametric:
        qdot = ca.vertcat(qdot[:n0], qdot[n0 + n_model:])
    forward = ca.Function(f"{robot.name}_forward", [q, z, u, p], [qdot, zdot], ["q", "z", "u", "p"],
                          ["qdot", "zdot"], {"cse": True})
    return parameters, law, forward
