"""Runtime parameters of generated code: payload and link masses, gains and thresholds as one vector p."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arms import Arm
from .bodies import RigidBody, rotation_matrix
from .model import build_model
from .parameters import Parameter
from .platforms import Platform

__all__ = ["PayloadArm", "ParameterCoordinates", "RuntimeParameters", "with_payload", "model_parameters",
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

    def parameters(self) -> tuple:
        return self.arm.parameters()

    def with_parameters(self, **values) -> "PayloadArm":
        return PayloadArm(self.arm.with_parameters(**values), self.mass, self.position)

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


def with_payload(robot, mass: float, position=(0.0, 0.0, 0.0)):
    """``robot`` rebuilt with a point mass ``mass`` [kg] at ``position`` [m] in its tool frame."""
    return build_model(robot.name, robot.platform, PayloadArm(robot.arm, mass, tuple(position)),
                       robot.gravity, robot.params)


_PAYLOAD = (Parameter("payload_mass", 0.0, "kg", 0.0, False), Parameter("payload_x", 0.0, "m", -np.inf, False),
            Parameter("payload_y", 0.0, "m", -np.inf, False), Parameter("payload_z", 0.0, "m", -np.inf, False))


def model_parameters(robot) -> tuple:
    """The model part of a parametric ``p``: the payload (mass and position in the tool frame,
    those of a :class:`PayloadArm`, else 0), then the parameters the arm and the platform
    declare (:class:`~mm_casadi.parameters.Parameter`, with the robot's values).

    Raises
    ------
    ValueError
        Two parts declare the same name.
    """
    arm = robot.arm
    payload = _PAYLOAD
    if isinstance(arm, PayloadArm):
        values = (arm.mass, *arm.position)
        payload = tuple(dataclasses.replace(p, value=float(v)) for p, v in zip(_PAYLOAD, values))
    declared = payload + tuple(arm.parameters()) + tuple(robot.platform.parameters())
    names = [p.name for p in declared]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{robot.name}: parameter name(s) {', '.join(twice)} declared by both the arm and the platform")
    return tuple(dataclasses.replace(p, value=float(p.value)) for p in declared)


@dataclass(frozen=True, eq=False)
class RuntimeParameters:
    """Layout of the parameter vector ``p`` every generated function takes.

    ``p = (model parameters, gains, thresholds)``: the gains are the law's runtime parameters
    (``K_p``, ``K_d`` of the static law, ``K0``, ``K1``, ``K2`` of the extended one), one block
    of ``ny`` each, in the law's :attr:`~mm_casadi.laws.ControlLaw.parameter_names` order; the model part is empty in the fixed
    build; in the parametric one it is the payload mass and position in the tool frame and
    the masses the arm and the platform declare (:func:`model_parameters`; inertias about the
    mass centres unchanged).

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
        Sizes of the blocks (each gain is a block of ``ny``).
    gains : tuple of str
        Names of the gain blocks, in order.
    """

    names: tuple
    units: tuple
    defaults: np.ndarray
    lower: np.ndarray
    strict: np.ndarray
    n_model: int
    ny: int
    n_conditions: int
    gains: tuple = ("Kp", "Kd")

    @property
    def size(self) -> int:
        return len(self.names)

    def gain(self, name: str) -> slice:
        """Where the gain block ``name`` sits in ``p`` (``KeyError`` naming the gains there are)."""
        if name not in self.gains:
            raise KeyError(f"no gain {name!r} in p (gains: {', '.join(self.gains)})")
        start = self.n_model + self.gains.index(name) * self.ny
        return slice(start, start + self.ny)

    @property
    def kp(self) -> slice:
        return self.gain("Kp")

    @property
    def kd(self) -> slice:
        return self.gain("Kd")

    @property
    def thresholds(self) -> slice:
        return slice(self.n_model + len(self.gains) * self.ny, self.size)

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

        Besides single names, each gain (``Kp``, ``Kd``, ...) takes a scalar or one value per output,
        ``thresholds`` one per condition and ``payload_position`` three values.
        """
        p = np.array(self.defaults if base is None else base, dtype=float)
        groups = {**{g: self.gain(g) for g in self.gains}, "thresholds": self.thresholds}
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
                "n_conditions": self.n_conditions, "gains": list(self.gains)}

    @classmethod
    def from_dict(cls, d: dict) -> "RuntimeParameters":
        lower = np.array([-np.inf if v is None else v for v in d["lower"]], dtype=float)
        return cls(tuple(d["names"]), tuple(d["units"]), np.array(d["defaults"], dtype=float), lower,
                   np.array(d["strict"], dtype=bool), int(d["n_model"]), int(d["ny"]), int(d["n_conditions"]),
                   tuple(d.get("gains", ("Kp", "Kd"))))


def _parametric_robot(robot):
    """The robot cast to symbolic model parameters (:func:`model_parameters`), held as constant
    coordinates of ``q``. Returns ``(robot_p, parameters)``."""
    declared = model_parameters(robot)
    P = {p.name: ca.SX.sym(p.name) for p in declared}
    arm = robot.arm.arm if isinstance(robot.arm, PayloadArm) else robot.arm
    own = lambda part: {p.name: P[p.name] for p in part.parameters()}  # noqa: E731
    arm = PayloadArm(arm.with_parameters(**own(arm)), P["payload_mass"],
                     (P["payload_x"], P["payload_y"], P["payload_z"]))
    platform = robot.platform.with_parameters(**own(robot.platform))
    names = tuple(P)
    free = build_model(robot.name, ParameterCoordinates(platform, names), arm, robot.gravity,
                       robot.params, parameters=tuple((P[p.name], p.value) for p in declared))
    # the symbols the bodies hold become the coordinates build_model made for them
    n0 = robot.n_platform
    symbols = ca.vertcat(*P.values())

    def bind(f: ca.Function) -> ca.Function:
        ins = f.sx_in()
        outs = ca.substitute(f.call(ins), [symbols], [ins[0][n0:n0 + len(names)]])
        return ca.Function(f.name(), ins, outs, f.name_in(), f.name_out(), {"cse": True})

    coordinates = free.q[n0:n0 + len(names)]
    expr = free.expr.mapped(lambda v: ca.substitute(v, symbols, coordinates))
    return dataclasses.replace(free, expr=expr, dynamics=free.dynamics.mapped(bind)), declared


def runtime_functions(controller, parametric: bool = False, split_qp: bool = False):
    """The parameter layout and the two Functions of generated code that depend on ``p``.

    Parameters
    ----------
    controller : ControlLaw
        Its :attr:`~mm_casadi.laws.ControlLaw.symbolic_law` is compiled, its gains and
        thresholds become entries of ``p``.
    split_qp : bool
        For a static law with the torque QP (``torque_qp``): compile its ``decoupled_law`` (the
        torque before the QP) and return a fourth Function, the QP's matrix, for the C branch.

    Returns
    -------
    parameters : RuntimeParameters
    law : casadi.Function
        ``(q, z, yd, yd_dot, yd_ddot, p) -> (u, margins)`` for a law without a state of its own;
        ``(q, z, xi, *terms, p) -> (u, xi_dot, margins)`` for one with (the trajectory terms it
        declares, e.g. ``yd … yd_dddot``); ``margins`` one per condition.
    forward : casadi.Function
        ``(q, z, u, p) -> (qdot, zdot)``: the model's forward dynamics.
    qp_matrix : casadi.Function or None
        Only with ``split_qp``: ``(q, p) -> M`` (NY × NZ, the QP's Hessian is ``MᵀM``) of
        :func:`mm_casadi.limited.limit_torque`, None for a law without the split QP.
    """
    robot, outputs = controller.robot, controller.outputs
    conditions, thresholds = controller.conditions, controller.thresholds
    ny, nq, nz, n_state = outputs.ny, robot.nq, robot.nz, controller.n_state
    gains, order = tuple(controller.parameter_names), controller.error_order
    gain_names = tuple(f"{k}_{label}" for k in gains for label in outputs.labels)
    gain_units = tuple("1/s" if order - i == 1 else f"1/s^{order - i}" for i in range(len(gains)) for _ in range(ny))
    if parametric:
        model, declared = _parametric_robot(robot)
        law_controller = dataclasses.replace(controller, robot=model, outputs=outputs.rebuild(model))
    else:
        model, declared, law_controller = robot, (), controller
    names, units = tuple(p.name for p in declared), tuple(p.unit for p in declared)
    defaults, lower = [p.value for p in declared], [p.lower for p in declared]
    strict, n_model = [p.strict for p in declared], len(declared)
    n_gains = len(gains) * ny
    parameters = RuntimeParameters(
        names=names + gain_names + tuple(f"threshold_{c.name}" for c in conditions),
        units=units + gain_units + tuple(c.unit for c in conditions),
        defaults=np.r_[defaults, np.concatenate([np.asarray(getattr(controller, g), float) for g in gains]), thresholds],
        lower=np.r_[lower, np.zeros(n_gains + len(conditions))],
        strict=np.r_[np.array(strict, dtype=bool), np.ones(n_gains + len(conditions), dtype=bool)],
        n_model=n_model, ny=ny, n_conditions=len(conditions), gains=gains)
    q, z, u, xi = ca.SX.sym("q", nq), ca.SX.sym("z", nz), ca.SX.sym("u", nz), ca.SX.sym("xi", n_state)
    terms = [ca.SX.sym(term.name, term.size) for term in controller.trajectory_terms]
    p = ca.SX.sym("p", parameters.size)
    n0 = robot.n_platform
    q_model = ca.vertcat(q[:n0], p[:n_model], q[n0:]) if parametric else q
    split = split_qp and getattr(law_controller, "decoupled_law", None) is not None
    symbolic = law_controller.decoupled_law if split else law_controller.symbolic_law
    u_law, xi_dot, margins = symbolic(q_model, z, xi, *terms, *(p[parameters.gain(g)] for g in gains))
    term_names = [term.name for term in controller.trajectory_terms]
    if n_state:
        ins, in_names, outs, out_names = [q, z, xi], ["q", "z", "xi"], [u_law, xi_dot, margins], ["u", "xi_dot", "margins"]
    else:
        ins, in_names, outs, out_names = [q, z], ["q", "z"], [u_law, margins], ["u", "margins"]
    law = ca.Function(f"{robot.name}_law", ins + terms + [p], outs, in_names + term_names + ["p"], out_names,
                      {"cse": True})
    qdot, zdot = model.dynamics.forward(q_model, z, u)
    if parametric:
        qdot = ca.vertcat(qdot[:n0], qdot[n0 + n_model:])
    forward = ca.Function(f"{robot.name}_forward", [q, z, u, p], [qdot, zdot], ["q", "z", "u", "p"],
                          ["qdot", "zdot"], {"cse": True})
    if not split_qp:
        return parameters, law, forward
    qp_matrix = None
    if split:
        M = law_controller.torque_qp(q_model, ca.SX.zeros(nz))[3]
        qp_matrix = ca.Function(f"{robot.name}_qp_matrix", [q, p], [ca.densify(M)], ["q", "p"], ["M"], {"cse": True})
    return parameters, law, forward, qp_matrix
