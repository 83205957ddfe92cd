"""Output functions y(q) = (y1(q_m, q_r), y2(q_r)) from a specification: Φ (16), Φ̇ z, structure, margins."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

from .bodies import rotation_matrix
from .errors import OutputSpecificationError
from .linalg import _adjugate, solve_block
from .margins import Condition
from .model import MobileManipulator, random_states
from .recursive import ArmKinematics, PartKinematics, _clean
from .so3 import hat, so3_exp, so3_log, so3_log_margin, vee
from .validation import as_batch

__all__ = ["OutputMap", "OutputSpec", "PhiStructure", "MarginsEvaluator", "WorldPoint",
           "PlatformPoint", "Heading", "ToolAngle", "ToolOrientation", "JointCoordinates", "Expression",
           "output_map", "mazur_outputs", "yamamoto_yun_outputs", "solve_block", "MAZUR"]


# --- output parts: robot-independent descriptions, resolved on a robot ---------------------

def _frame(robot: MobileManipulator, name: str):
    """``(origin, rotation chain)`` of a named arm frame (or ``"platform"``) in the platform frame."""
    if name == "platform":
        return ca.SX.zeros(3), ()
    frames = robot.arm.frames(robot.q_r)
    if name not in frames:
        raise OutputSpecificationError(f"unknown frame {name!r}; frames of this arm: "
                                       f"{', '.join(['platform', *frames])}")
    return frames[name]


def _point_local(robot, frame, offset):
    origin, chain = _frame(robot, frame)
    return origin + ca.mtimes(rotation_matrix(chain), ca.DM(np.asarray(offset, float).reshape(3, 1)))


def _suffix(frame, offset, name) -> str:
    if name:
        return f"_{name}"
    return "" if frame == "tool" and not np.any(offset) else f"[{frame}]"


@dataclass(frozen=True)
class WorldPoint:
    """A point of the platform or of an arm frame, in the world frame (a ``y1`` part) [m].

    Parameters
    ----------
    frame : str
        An arm frame (``"tool"`` is the end-effector, or a link name) or ``"platform"``.
    offset : tuple of 3 float
        The point in that frame [m] (default its origin).
    axes : str
        Which world components, distinct letters of ``"XYZ"`` (default ``"XY"``).
    name : str
        Suffix of the labels (``X[<name>]``); by default the frame, for points other than the
        tool's origin.
    """

    frame: str = "tool"
    offset: tuple = (0.0, 0.0, 0.0)
    axes: str = "XY"
    name: str = ""
    kind = "position"

    def units_of(self, robot):
        return ("m",) * len(self.axes)

    def resolve(self, robot):
        origin, chain = robot.platform.frame(robot.q_m)
        world = origin + ca.mtimes(rotation_matrix(chain), _point_local(robot, self.frame, self.offset))
        idx = _axes(self.axes, "XYZ")
        return ca.vertcat(*[world[i] for i in idx]), tuple("XYZ"[i] + _suffix(self.frame, self.offset, self.name) for i in idx)


@dataclass(frozen=True)
class PlatformPoint:
    """A point of an arm frame in the platform frame X_p Y_p (a ``y2`` part) [m]; as :class:`WorldPoint`.

    Parameters
    ----------
    frame : str
        An arm frame (``"tool"`` is the end-effector, or a link name).
    offset : tuple of 3 float
        The point in that frame [m] (default its origin).
    axes : str
        Which platform-frame components, distinct letters of ``"xyz"`` (default all three).
    name : str
        Suffix of the labels (``x_p[<name>]``); by default the frame, for points other than the
        tool's origin.
    """

    frame: str = "tool"
    offset: tuple = (0.0, 0.0, 0.0)
    axes: str = "xyz"
    name: str = ""
    kind = "position"

    def units_of(self, robot):
        return ("m",) * len(self.axes)

    def resolve(self, robot):
        local = _point_local(robot, self.frame, self.offset)
        idx = _axes(self.axes, "xyz")
        return ca.vertcat(*[local[i] for i in idx]), tuple("xyz"[i] + "_p" + _suffix(self.frame, self.offset, self.name) for i in idx)


@dataclass(frozen=True)
class Heading:
    """The platform's heading θ in the world [rad] (a ``y1`` part, e.g. for a (3, 0) platform)."""

    kind = "angle"

    def units_of(self, robot):
        return ("rad",)

    def resolve(self, robot):
        i = robot.platform.heading_index
        if i is None:
            raise OutputSpecificationError(f"{type(robot.platform).__name__} has no heading coordinate")
        return robot.q[i], (robot.platform.coordinate_names[i],)


def _tool_rotation(robot, frame: str, relative_to: str) -> ca.SX:
    """Rotation matrix of an arm frame relative to the platform or the world."""
    if relative_to not in ("platform", "world"):
        raise OutputSpecificationError(f"relative_to must be 'platform' or 'world', got {relative_to!r}")
    _, chain = _frame(robot, frame)
    if relative_to == "world":
        chain = robot.platform.frame(robot.q_m)[1] + chain
    return rotation_matrix(chain)


def _rpy_margin(R) -> ca.SX:
    """Angle [rad] between a frame's x axis and the vertical, ``atan2(√(R00² + R10²), |R20|)``:
    where it vanishes, yaw and roll are undefined (and pitch is ±π/2)."""
    return ca.atan2(ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2), ca.fabs(R[2, 0]))


@dataclass(frozen=True)
class ToolAngle:
    """Yaw, pitch or roll of an arm frame [rad], relative to the platform (``y2``) or the world.

    ``yaw = atan2(R10, R00)`` and ``pitch = atan2(R20, √(R00² + R10²))`` are the heading and
    the elevation of the frame's x axis; ``roll = atan2(R21, R22)`` is the rotation about it
    (so ``R = Rz(yaw) Ry(−pitch) Rx(roll)``: ``pitch`` here is the x axis' elevation, the
    negative of the Z-Y-X convention's pitch of :class:`ToolOrientation`). All three are
    undefined when the x axis is vertical: a singularity of the angle representation, reported
    as the condition ``"representation"`` with margin the angle between the x axis and the
    vertical, ``π/2 − |pitch|`` [rad].

    Parameters
    ----------
    angle : {"yaw", "pitch", "roll"}
        Which angle of the frame.
    frame : str
        The arm frame (``"tool"``, a link name).
    relative_to : {"platform", "world"}
        The frame the angle is measured in: ``"platform"`` for a ``y2`` part, ``"world"`` for
        a ``y1`` part.
    """

    angle: str = "yaw"
    frame: str = "tool"
    relative_to: str = "platform"
    kind = "angle"

    def units_of(self, robot):
        return ("rad",)

    def resolve(self, robot):
        if self.angle not in ("yaw", "pitch", "roll") or self.relative_to not in ("platform", "world"):
            raise OutputSpecificationError(f"ToolAngle: angle must be 'yaw', 'pitch' or 'roll' and relative_to "
                                           f"'platform' or 'world', got {self.angle!r}, {self.relative_to!r}")
        return self.angle_and_margin(robot)[0], (f"{self.angle}[{self.frame}]",)

    def angle_and_margin(self, robot):
        R = _tool_rotation(robot, self.frame, self.relative_to)
        horizontal = ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2)
        angle = {"yaw": lambda: ca.atan2(R[1, 0], R[0, 0]), "pitch": lambda: ca.atan2(R[2, 0], horizontal),
                 "roll": lambda: ca.atan2(R[2, 1], R[2, 2])}[self.angle]()
        return angle, _rpy_margin(R)


@dataclass(frozen=True)
class ToolOrientation:
    """The orientation of an arm frame, three outputs [rad], relative to the platform or the world.

    ``representation="rpy"``: roll, pitch, yaw in the Z-Y-X convention, ``R = Rz(yaw) Ry(pitch)
    Rx(roll)``, ``roll = atan2(R21, R22)``, ``pitch = atan2(−R20, √(R00² + R10²))``, ``yaw =
    atan2(R10, R00)``. Undefined at ``pitch = ±π/2``: the condition ``"representation"``, margin
    ``π/2 − |pitch|`` [rad]; the desired values are ordinary output values (``y_d``, ``ẏ_d``,
    ``ÿ_d`` of the angles).

    ``representation="error"``: the output is the orientation error itself,
    ``e = Log(R_d(t)ᵀ R(q))`` [rad] (a rotation vector in the frame's own axes), free of
    representation singularities near the desired orientation. Its desired value is 0; the
    desired orientation is an input of its own, carried by the trajectory's three rows of this
    part: ``r_d`` with ``R_d = Exp(r_d)`` [rad], the desired angular velocity ``ω_d`` [rad/s]
    and acceleration ``ω̇_d`` [rad/s²], both in the desired frame's axes (``Ṙ_d = R_d [ω_d]×``).
    Build such a trajectory with :meth:`DesiredTrajectory.from_function`'s ``orientation=``.
    Then ``ė = J_r(e)⁻¹ (ω − R_eᵀ ω_d)`` with ``ω`` the frame's angular velocity in its own
    axes (the rows of Φ for this part: ``ω = Φ z``), the relative degree is 2, and the law makes
    ``ë + K_d ė + K_p e = 0`` exactly. ``Log`` is defined while ``|e| < π``: the condition
    ``"orientation"``, margin ``π − |e|`` [rad], checked by the pre-flight along the closed-form
    transient (a sweep over configurations cannot know ``R_d``).

    Parameters
    ----------
    frame : str
        The arm frame (``"tool"``, a link name).
    relative_to : {"platform", "world"}
        The frame its orientation is measured in.
    representation : {"rpy", "error"}
        Roll–pitch–yaw angles, or the orientation error ``Log(R_dᵀ R)``.
    """

    frame: str = "tool"
    relative_to: str = "platform"
    representation: str = "rpy"
    kind = "angle"

    def units_of(self, robot):
        return ("rad",) * 3

    def _check(self):
        if self.representation not in ("rpy", "error"):
            raise OutputSpecificationError(f"ToolOrientation: representation must be 'rpy' or 'error', "
                                           f"got {self.representation!r}")

    def resolve(self, robot):
        self._check()
        R = _tool_rotation(robot, self.frame, self.relative_to)
        if self.representation == "error":  # y(q) = e at R_d = I; the law uses error_terms
            return so3_log(R), tuple(f"e_{a}[{self.frame}]" for a in "xyz")
        horizontal = ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2)
        angles = ca.vertcat(ca.atan2(R[2, 1], R[2, 2]), ca.atan2(-R[2, 0], horizontal), ca.atan2(R[1, 0], R[0, 0]))
        return angles, tuple(f"{a}[{self.frame}]" for a in ("roll", "pitch", "yaw"))

    def angle_and_margin(self, robot):
        R = _tool_rotation(robot, self.frame, self.relative_to)
        return None, _rpy_margin(R)

    def rotation(self, robot) -> ca.SX:
        """``R(q)`` of the frame (relative to :attr:`relative_to`)."""
        return _tool_rotation(robot, self.frame, self.relative_to)


@dataclass(frozen=True)
class JointCoordinates:
    """Arm joint coordinates (a ``y2`` part; Yamamoto–Yun's ``y2 = q_r``) [rad or m].

    Parameters
    ----------
    names : tuple of str or None
        The arm joints, by name (``robot.arm.joint_names``); ``None``: all of them, in order.
    """

    names: tuple | None = None
    kind = "joint"

    def units_of(self, robot):
        names = tuple(self.names or robot.arm.joint_names)
        types = dict(zip(robot.arm.joint_names, robot.arm.joint_types))
        return tuple("m" if types.get(n) == "prismatic" else "rad" for n in names)

    def resolve(self, robot):
        names = tuple(self.names or robot.arm.joint_names)
        unknown = [n for n in names if n not in robot.arm.joint_names]
        if unknown:
            raise OutputSpecificationError(f"unknown joint(s) {unknown}; joints: {robot.arm.joint_names}")
        return ca.vertcat(*[robot.q_r[robot.arm.joint_names.index(n)] for n in names]), names


@dataclass(frozen=True)
class Expression:
    """A user output: ``function(robot) -> SX`` of ``robot.q``, with one label per entry and,
    optionally, one unit per entry (``"m"``, ``"rad"``, …; ``""`` when not given).

    Parameters
    ----------
    function : callable
        ``function(robot) -> casadi.SX``, a column of expressions in ``robot.q`` only (output
        units).
    labels : tuple of str
        One label per entry of the column.
    units : tuple of str
        One unit per entry (default: ``""`` for each).
    """

    function: Callable
    labels: tuple
    units: tuple = ()
    kind = "expression"

    def units_of(self, robot):
        units = tuple(self.units) or ("",) * len(self.labels)
        if len(units) != len(self.labels):
            raise OutputSpecificationError(f"Expression {self.labels}: {len(units)} units for "
                                           f"{len(self.labels)} labels")
        return units

    def resolve(self, robot):
        expr = ca.SX(self.function(robot))
        if expr.size2() != 1 or expr.numel() != len(self.labels):
            raise OutputSpecificationError(f"Expression {self.labels}: need a column of "
                                           f"{len(self.labels)} entries, got shape {expr.shape}")
        free = [s for s in ca.symvar(expr) if not ca.depends_on(robot.q, s)]
        if free:
            raise OutputSpecificationError(f"Expression {self.labels} depends on symbols other than "
                                           f"robot.q: {[str(s) for s in free]}")
        return expr, tuple(self.labels)


def _axes(axes: str, letters: str) -> list:
    idx = [letters.find(a) for a in axes]
    if not axes or min(idx) < 0 or len(set(idx)) != len(idx):
        raise OutputSpecificationError(f"axes must be distinct letters of {letters!r}, got {axes!r}")
    return idx


@dataclass(frozen=True)
class OutputSpec:
    """An output choice that can be built on any robot: ``y1`` and ``y2`` as tuples of parts.

    ``length`` [m] turns angle rows into lengths in the arm's margin: with angles among ``y2``
    the arm's condition is ``|det(S Φ_r)|^(1/k)`` (k revolute joints) with ``S`` scaling each
    angle row (and each revolute joint row) by ``length`` — a rotation by 1 rad moves a point
    ``length`` from its axis by ``length`` — so the margin is a length again, whatever the mix.

    Parameters
    ----------
    name : str
        Name of the choice (labels of the output map, error messages).
    y1 : tuple
        Parts of the platform outputs (e.g. :class:`WorldPoint`, :class:`Heading`), as many
        entries in all as the platform has auxiliary velocities.
    y2 : tuple
        Parts of the arm outputs (e.g. :class:`PlatformPoint`, :class:`ToolAngle`,
        :class:`JointCoordinates`), as many entries as the arm has joints, functions of the
        arm joints only.
    length : float
        The length [m] that scales angle rows in the arm's margin (default 1 m).
    """

    name: str
    y1: tuple
    y2: tuple
    length: float = 1.0


#: The paper's outputs (Section 5): world end-effector (X, Y), platform-frame (x_p, y_p, z_p).
MAZUR = OutputSpec("mazur", (WorldPoint("tool", axes="XY"),), (PlatformPoint("tool"),))


# --- Φ and its structure ------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class PhiStructure:
    """Generic structure of Φ over random states (the outputs' first-order view of ``z``).

    Attributes
    ----------
    rank, size : int
        Generic (largest sampled) rank of Φ, and ``ny``.
    sees : numpy.ndarray of bool, (ny, nz)
        Whether output i depends on auxiliary velocity j at some sampled state.
    unseen_inputs : tuple of str
        Auxiliary velocities that no output sees (a zero column of Φ at every sample).
    """

    rank: int
    size: int
    sees: np.ndarray
    unseen_inputs: tuple

    @property
    def singular(self) -> bool:
        return self.rank < self.size


def _structure(robot, Phi_fn, count: int = 8) -> PhiStructure:
    mats = [np.asarray(Phi_fn(q)) for q, _, _ in random_states(robot.arm, robot.n_platform, robot.nz, count, seed=7)]
    scale = max(1.0, max(np.abs(P).max() for P in mats))
    sees = np.any([np.abs(P) > 1e-10 * scale for P in mats], axis=0)
    rank = max(np.linalg.matrix_rank(P, tol=1e-9 * scale) for P in mats)
    unseen = tuple(robot.z_names[j] for j in range(robot.nz) if not sees[:, j].any())
    return PhiStructure(int(rank), mats[0].shape[0], sees, unseen)


@dataclass(frozen=True, eq=False)
class OutputMap:
    """Outputs of a mobile manipulator and everything the decoupling law needs from them.

    Attributes
    ----------
    name : str
        Label of the output choice (``"mazur"``, ``"yamamoto_yun"``, ...).
    robot : MobileManipulator
        The model the outputs are expressions of.
    spec : OutputSpec
        The specification it was built from (:meth:`rebuild` makes it on another robot).
    labels : tuple of str
        One label per output.
    n_platform_outputs : int
        Size of ``y1`` (= number of platform inputs m), so ``Φ = [[Φ_m, Φ_mr], [0, Φ_r]]``.
    y, Phi, Phi_dot_z, det_Phi_m, det_Phi_r : casadi.SX
        ``y(q)``; ``Φ(q)`` with ``ẏ = Φ z``; ``Φ̇ z`` as an expression of ``(q, z)``; the
        determinants of the diagonal blocks (``det Φ = det Φ_m · det Φ_r``).
    conditions : tuple of Condition
        The regularity conditions in physical units (``"platform"``, ``"arm"``, and
        ``"representation"`` for angle outputs), supplied by the platform and the arm.
    condition_margins : casadi.SX
        Their margins, one column (signed; the law exists where every ``|margin|`` is large).
    structure : PhiStructure
        Generic rank of Φ and which output sees which auxiliary velocity.
    units : tuple of str
        One unit per output (``"m"``, ``"rad"``, a joint's unit, ``""`` for an expression
        without one).
    references : tuple of (int, casadi.SX)
        ``(first row, R(q))`` of each orientation-error part (:class:`ToolOrientation` with
        ``representation="error"``): its three rows of the trajectory carry ``r_d``, ``ω_d``,
        ``ω̇_d`` instead of ``y_d``, ``ẏ_d``, ``ÿ_d``, and its rows of Φ give the frame's angular
        velocity. Empty for outputs that are functions of ``q`` alone.
    reference_conditions : tuple of Condition
        ``"orientation"`` (``π − |e|`` [rad]) when there are references: a condition of the
        error, so of ``(q, t)``, checked along the closed-form transient by the pre-flight.
    functions : dict of casadi.Function
        ``y(q)``, ``Phi(q)``, ``Phi_dot_z(q, z)``, ``margins(q) -> (det_Phi_m, det_Phi_r, Phi)``,
        ``dets(q) -> (det_Phi_m, det_Phi_r)`` (the cheapest graph of the two determinants),
        ``conditions(q, z) -> margins``, ``error(q, z, yd, yd_dot) -> (e, e_dot,
        orientation)`` (the tracking errors ``y − y_d``, ``ẏ − ẏ_d`` or, for orientation-error
        rows, ``e`` and ``ė``; the margins of :attr:`reference_conditions`).
    """

    name: str
    robot: MobileManipulator
    spec: OutputSpec
    labels: tuple
    n_platform_outputs: int
    y: ca.SX
    Phi: ca.SX
    Phi_dot_z: ca.SX
    det_Phi_m: ca.SX
    det_Phi_r: ca.SX
    conditions: tuple
    condition_margins: ca.SX
    structure: PhiStructure
    functions: dict = field(repr=False)
    units: tuple = ()
    references: tuple = ()
    reference_conditions: tuple = ()

    @property
    def ny(self) -> int:
        return self.y.numel()

    @property
    def condition_names(self) -> tuple:
        return tuple(c.name for c in self.conditions)

    def rebuild(self, robot: MobileManipulator) -> "OutputMap":
        """The same output choice on another robot (e.g. a plant with other parameters)."""
        return output_map(robot, self.spec)

    def solve_Phi(self, rhs: ca.SX, Phi: ca.SX | None = None) -> ca.SX:
        """``Φ⁻¹ rhs`` by back-substitution through the block-triangular Φ (SX); ``Phi``: another
        matrix of the same block structure (the error dynamics' ``A`` of :meth:`error_terms`)."""
        k = self.n_platform_outputs
        Phi = self.Phi if Phi is None else Phi
        v_r, _ = solve_block(Phi[k:, k:], rhs[k:])
        v_m, _ = solve_block(Phi[:k, :k], rhs[:k] - ca.mtimes(Phi[:k, k:], v_r))
        return ca.vertcat(v_m, v_r)

    def error_terms(self, yd, yd_dot, yd_ddot) -> tuple:
        """Tracking errors and their dynamics as SX of ``(robot.q, robot.z, yd, yd_dot, yd_ddot)``.

        Returns ``(e, ė, A, b, margins)`` with ``ë = A ż + b``: for ordinary rows ``e = y − y_d``,
        ``ė = Φ z − ẏ_d``, ``A = Φ``, ``b = Φ̇ z − ÿ_d``; for an orientation-error part
        ``e = Log(R_dᵀ R)`` with ``R_d = Exp(r_d)``, ``ė = J_r(e)⁻¹(ω − R_eᵀ ω_d)``, ``A = ∂ė/∂z``
        and ``b`` the rest of ``ė``'s time derivative, all by automatic differentiation.
        ``margins``: ``π − |e|`` [rad] per part (:attr:`reference_conditions`).
        """
        robot = self.robot
        q, z = robot.q, robot.z
        e = self.y - yd
        e_dot = ca.mtimes(self.Phi, z) - yd_dot
        A, b = self.Phi, self.Phi_dot_z - yd_ddot
        if not self.references:
            return e, e_dot, A, b, ca.SX(0, 1)
        e, e_dot, A, b = (ca.SX(x) for x in (e, e_dot, A, b))
        q_dot = ca.mtimes(robot.G_f, z)
        margins = []
        for row, R in self.references:
            rows = slice(row, row + 3)
            Rd, wd, wd_dot = ca.SX.sym("Rd", 3, 3), ca.SX.sym("wd", 3), ca.SX.sym("wd_dot", 3)
            Re = ca.mtimes(Rd.T, R)
            e_i = so3_log(Re)
            x, x_dot = ca.vertcat(q, ca.vec(Rd)), ca.vertcat(q_dot, ca.vec(ca.mtimes(Rd, hat(wd))))
            e_dot_i = ca.jtimes(e_i, x, x_dot)
            A_i = ca.jacobian(e_dot_i, z)
            b_i = ca.jtimes(e_dot_i, ca.vertcat(x, wd), ca.vertcat(x_dot, wd_dot))
            reference = [ca.vec(so3_exp(yd[rows])), yd_dot[rows], yd_ddot[rows]]
            e_i, e_dot_i, A_i, b_i, m_i = ca.substitute([e_i, e_dot_i, A_i, b_i, so3_log_margin(Re)],
                                                        [ca.vec(Rd), wd, wd_dot], reference)
            e[rows], e_dot[rows], A[rows, :], b[rows] = e_i, e_dot_i, A_i, b_i
            margins.append(m_i)
        return e, e_dot, A, b, ca.vertcat(*margins)

    @property
    def margins_evaluator(self) -> "MarginsEvaluator":
        """A small picklable batch evaluator of the margins (for executors that pickle tasks)."""
        return MarginsEvaluator(self.functions["margins"], self.functions["conditions"], self.condition_names)

    def margins(self, q) -> dict:
        """Regularity margins at configurations ``q`` (shape (nq,) or (N, nq)), at rest (z = 0).

        Returns
        -------
        dict
            ``det_Phi_m``, ``det_Phi_r``, ``sigma_min`` (smallest singular value of Φ),
            ``cond`` (its condition number) and one entry per condition name, each of shape
            () or (N,).
        """
        out = self.margins_evaluator(np.atleast_2d(q))
        return {k: v[0] for k, v in out.items()} if np.ndim(q) == 1 else out


@dataclass(frozen=True, eq=False)
class MarginsEvaluator:
    """``Q (N, nq) -> {det_Phi_m, det_Phi_r, sigma_min, cond, <conditions>}`` from two Functions.

    It holds only CasADi Functions (a few kB when pickled), so it travels cheaply to process
    pools and cluster workers. Velocity-dependent conditions are evaluated at rest (z = 0).
    """

    function: ca.Function
    conditions: ca.Function
    condition_names: tuple

    def __call__(self, Q) -> dict:
        nq, ny = self.function.size1_in(0), self.function.size1_out(2)
        Q = as_batch("q", Q, nq)
        keys = ("det_Phi_m", "det_Phi_r", "sigma_min", "cond", *self.condition_names)
        if Q.shape[0] == 0:
            return {k: np.empty(0) for k in keys}
        n = Q.shape[0]
        det_m, det_r, Phi = (np.asarray(x) for x in self.function.map(n)(Q.T))
        margins = np.asarray(self.conditions.map(n)(Q.T, np.zeros((self.conditions.size1_in(1), n))))
        Phis = Phi.reshape(ny, n, ny).transpose(1, 0, 2)  # [Φ_0 Φ_1 ...]
        s = np.linalg.svd(Phis, compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):  # σ_min = 0 exactly: cond = inf
            cond = s[:, 0] / s[:, -1]
        return {"det_Phi_m": det_m.ravel(), "det_Phi_r": det_r.ravel(), "sigma_min": s[:, -1],
                "cond": cond, **{name: margins[i] for i, name in enumerate(self.condition_names)}}


def _verified_pose_invariant(robot, q, exprs) -> bool:
    """True when ``exprs`` do not change with the platform's invariant coordinates (checked
    at random states: true for world points of the platform or arm, Φ = diag(R(θ), I) Φ|θ=0)."""
    invariant = list(robot.platform.invariant_coordinates)
    if not invariant:
        return False
    f = ca.Function("probe", [q], exprs)
    rng = np.random.default_rng(3)
    for q0, _, _ in random_states(robot.arm, robot.n_platform, robot.nz, 3, seed=5):
        q1 = q0.copy()
        q1[invariant] = rng.uniform(-10, 10, len(invariant))
        a, b = (np.concatenate([np.asarray(v, float).ravel() for v in f(x)]) for x in (q0, q1))
        if not np.allclose(a, b, rtol=1e-10, atol=1e-12):
            return False
    return True


def _resolve(robot, parts):
    parts = tuple(parts) if isinstance(parts, (tuple, list)) else (parts,)
    exprs, labels, units = [], [], []
    for part in parts:
        if not hasattr(part, "resolve"):
            raise OutputSpecificationError(f"output part must be WorldPoint, PlatformPoint, Heading, ToolAngle, "
                                           f"ToolOrientation, JointCoordinates or Expression, got {part!r}")
        e, names = part.resolve(robot)
        exprs.append(e)
        labels += list(names)
        units += list(part.units_of(robot) if hasattr(part, "units_of") else ("",) * len(names))
    return (ca.vertcat(*exprs) if exprs else ca.SX(0, 1)), tuple(labels), parts, tuple(units)


def _arm_condition(robot, Phi_r, det_r, parts, units, length):
    """The arm's condition: the arm's own margin for position rows; with angle (or revolute
    joint) rows among them, the same geometric-mean lever arm of ``S Φ_r``, each such row scaled
    by ``length`` [m] (``det(S Φ_r) = length^(n_angle) det Φ_r``)."""
    positions_only = all(u == "m" for u in units) and "rad" not in units
    n_angle = sum(u == "rad" for u in units)
    joints_only = all(isinstance(x, JointCoordinates) for x in parts)  # Φ_r = I: nothing to scale
    if positions_only or joints_only or not all(u in ("m", "rad") for u in units):
        return robot.arm.regularity_margin(Phi_r, det_r, positions_only)
    if not (np.isfinite(length) and length > 0):
        raise OutputSpecificationError(f"OutputSpec.length must be a positive length [m], got {length!r}")
    expr, unit, meaning, threshold = robot.arm.regularity_margin(Phi_r, det_r * length ** n_angle, True)
    return expr, unit, f"{meaning}; its {n_angle} angle rows scaled by {length:g} m", threshold


def output_map(robot: MobileManipulator, spec: OutputSpec | None = None, *, y1=None, y2=None,
               name: str = "custom") -> OutputMap:
    """Build an :class:`OutputMap` from an :class:`OutputSpec` (or ``y1=``, ``y2=`` parts).

    ``y1`` needs as many entries as the platform has auxiliary velocities (m) and ``y2`` as
    many as the arm has joints (p); ``y2`` may depend on the arm joints only, so that Φ is
    block-triangular. A choice whose Φ is singular at every state is built all the same: its
    :attr:`OutputMap.structure` records why, and the static controller refuses it.

    Parameters
    ----------
    robot : MobileManipulator
        The robot whose coordinates the outputs are functions of.
    spec : OutputSpec, optional
        The output choice; if not given, it is made of ``y1``, ``y2`` and ``name``.
    y1, y2 : part or sequence of parts, optional
        The platform and arm output parts (as :class:`OutputSpec`'s), when ``spec`` is not given.
    name : str
        Name of the choice made of ``y1``, ``y2`` (default ``"custom"``).

    Returns
    -------
    OutputMap

    Raises
    ------
    OutputSpecificationError
        Wrong counts, unknown frames or joints, ``y2`` depending on the platform coordinates.
    """
    as_parts = lambda x: tuple(x) if isinstance(x, (tuple, list)) else ((x,) if x is not None else ())  # noqa: E731
    spec = spec or OutputSpec(name, as_parts(y1), as_parts(y2))
    y1_expr, y1_labels, y1_parts, y1_units = _resolve(robot, spec.y1)
    y2_expr, y2_labels, y2_parts, y2_units = _resolve(robot, spec.y2)
    p = len(robot.arm.joint_names)
    m = robot.nz - p
    if y1_expr.numel() != m or y2_expr.numel() != p:
        raise OutputSpecificationError(
            f"outputs {spec.name!r}: y1 needs {m} entries (one per platform input of "
            f"{type(robot.platform).__name__}) and y2 {p} (one per arm joint), got "
            f"{y1_expr.numel()} {y1_labels} and {y2_expr.numel()} {y2_labels}")
    if ca.depends_on(y2_expr, robot.q_m):
        raise OutputSpecificationError(f"outputs {spec.name!r}: y2 must depend on the arm joints q_r only")
    q, z = robot.q, robot.z
    if getattr(robot, "route", "lagrangian") == "recursive":  # geometric Jacobians, one acceleration pass
        y, Phi, Phi_dot_z, part_margins = output_kinematics(robot, y1_parts + y2_parts, z)
    else:
        part_margins = [None] * (len(y1_parts) + len(y2_parts))
        y = ca.vertcat(y1_expr, y2_expr)
        Phi = ca.densify(ca.mtimes(ca.jacobian(y, q), robot.G_f))  # dense: C callers pass plain arrays
        Phi_dot_z = None
    references, row = [], 0
    for part in (*y1_parts, *y2_parts):
        n_rows = len(part.units_of(robot)) if hasattr(part, "units_of") else part.resolve(robot)[0].numel()
        if isinstance(part, ToolOrientation) and part.representation == "error":
            R = part.rotation(robot)  # rows of Φ: the frame's angular velocity in its own axes
            omega = vee(ca.mtimes(R.T, ca.jtimes(R, q, ca.mtimes(robot.G_f, z))))
            Phi[row:row + 3, :] = ca.densify(ca.jacobian(omega, z))
            references.append((row, R))
        row += n_rows
    if references or Phi_dot_z is None:  # orientation-error rows: the drift of their Φ by AD
        Phi_dot_z = ca.jtimes(ca.mtimes(Phi, z), q, ca.mtimes(robot.G_f, z))
    det_m, det_r = _adjugate(Phi[:m, :m])[1], _adjugate(Phi[m:, m:])[1]

    world_point = all(isinstance(x, WorldPoint) and len(x.axes) == 2 and "Z" not in x.axes for x in y1_parts)
    conditions, margins = [], []
    for cname, (expr, unit, meaning, threshold) in (
            ("platform", robot.platform.regularity_margin(det_m, world_point)),
            ("arm", _arm_condition(robot, Phi[m:, m:], det_r, y2_parts, y2_units, spec.length))):
        conditions.append(Condition(cname, unit, meaning, threshold))
        margins.append(expr)
    for cname, expr, unit, meaning, threshold in robot.platform.input_regularity_margins(robot.q_m):
        conditions.append(Condition(cname, unit, meaning, threshold))  # B* invertible (e.g. a castor)
        margins.append(expr)
    angles = [x.angle_and_margin(robot)[1] if margin is None else margin  # the recursion's frames where it has them
              for x, margin in zip((*y1_parts, *y2_parts), part_margins)
              if isinstance(x, ToolAngle) or isinstance(x, ToolOrientation) and x.representation == "rpy"]
    if angles:
        conditions.append(Condition("representation", "rad", "angle between the x axis of a frame whose "
                                    "yaw, pitch or roll is an output and the vertical (the angles are "
                                    "undefined when it is vertical: pitch ±π/2)", 0.05))
        margins.append(ca.mmin(ca.vertcat(*angles)))
    margins = ca.vertcat(*margins)

    prefix, cse = robot.name, {"cse": True}  # names as generated C expects: <model>_<key>
    invariant = [q[i] for i in robot.platform.invariant_coordinates]
    if _verified_pose_invariant(robot, q, [det_m, det_r, margins]):
        dets = ca.substitute([det_m, det_r], invariant, [ca.SX(0)] * len(invariant))
        margins_fast = ca.substitute(margins, ca.vertcat(*invariant), ca.SX.zeros(len(invariant)))
    else:
        dets, margins_fast = [det_m, det_r], margins
    functions = {
        "y": ca.Function(f"{prefix}_y", [q], [y], ["q"], ["y"], cse),
        "Phi": ca.Function(f"{prefix}_Phi", [q], [Phi], ["q"], ["Phi"], cse),
        "Phi_dot_z": ca.Function(f"{prefix}_Phi_dot_z", [q, z], [Phi_dot_z], ["q", "z"],
                                 ["Phi_dot_z"], cse),
        "margins": ca.Function(f"{prefix}_margins", [q], [det_m, det_r, Phi], ["q"],
                               ["det_Phi_m", "det_Phi_r", "Phi"], cse),
        "dets": ca.Function(f"{prefix}_dets", [q], dets, ["q"], ["det_Phi_m", "det_Phi_r"], cse),
        "conditions": ca.Function(f"{prefix}_conditions", [q, z], [ca.densify(margins_fast)],
                                  ["q", "z"], ["margins"], cse),
    }
    structure = _structure(robot, functions["Phi"])
    out = OutputMap(name=spec.name, robot=robot, spec=spec, labels=y1_labels + y2_labels,
                    n_platform_outputs=m, y=y, Phi=Phi, Phi_dot_z=Phi_dot_z, det_Phi_m=det_m,
                    det_Phi_r=det_r, conditions=tuple(conditions), condition_margins=margins,
                    structure=structure, functions=functions, units=y1_units + y2_units,
                    references=tuple(references),
                    reference_conditions=(Condition("orientation", "rad", "π − |e| of an orientation error "
                                                    "e = Log(R_dᵀ R) (undefined at a half turn from "
                                                    "the desired orientation)", 0.05),) if references else ())
    yd, yd_dot, yd_ddot = (ca.SX.sym(k, out.ny) for k in ("yd", "yd_dot", "yd_ddot"))
    e, e_dot, _, _, orientation = out.error_terms(yd, yd_dot, yd_ddot)
    functions["error"] = ca.Function(f"{prefix}_error", [q, z, yd, yd_dot], [e, e_dot, orientation],
                                     ["q", "z", "yd", "yd_dot"], ["e", "e_dot", "orientation"], cse)
    return out


def mazur_outputs(robot: MobileManipulator) -> OutputMap:
    """The paper's outputs: world end-effector ``(X, Y)`` and platform-frame ``(x_p, y_p, z_p)``.

    For any robot whose platform has two inputs and whose arm has three joints. For the RTR
    unicycle ``det Φ_m = −(2/b)[(l2 + l3 cos θ3) cos θ1 + a]`` and
    ``det Φ_r = −l3 sin θ3 (l2 + l3 cos θ3)`` (Section 5).

    Parameters
    ----------
    robot : MobileManipulator
        A robot with a two-input platform and a three-joint arm.

    Returns
    -------
    OutputMap
    """
    return output_map(robot, MAZUR)


def yamamoto_yun_outputs(robot: MobileManipulator, q_r_ref) -> OutputMap:
    """Yamamoto–Yun's outputs: where the end-effector would be with the arm frozen, plus the joints.

    ``y1`` is the world position of the platform point ``(x_p*, y_p*)`` that the tool occupies at
    the constant arm configuration ``q_r_ref``; ``y2 = q_r``. Then ``det Φ_m = −2 x_p*/b`` on a
    unicycle (a constant: only a reference point on the wheel axle is forbidden) and ``Φ_r = I``.

    Parameters
    ----------
    robot : MobileManipulator
        A robot with a two-input platform.
    q_r_ref : array_like
        Reference arm configuration [rad, m] (the paper's initial one is ``(π/2, l3, −π/2)``).

    Returns
    -------
    OutputMap
    """
    p = len(robot.arm.joint_names)
    q_r_ref = np.asarray(q_r_ref, dtype=float).ravel()
    if q_r_ref.shape != (p,) or not np.all(np.isfinite(q_r_ref)):
        raise OutputSpecificationError(f"q_r_ref must be {p} finite joint values, got {q_r_ref!r}")
    local = np.asarray(ca.Function("tool", [robot.q_r], [robot.end_effector_local()])(q_r_ref), float).ravel()
    spec = OutputSpec("yamamoto_yun", (WorldPoint("platform", tuple(local), "XY", "ref"),), (JointCoordinates(),))
    return output_map(robot, spec)


# --- Φ and its drift by the recursion (the recursive route) ------------------------------------

def _angle_of(angle: str, u: ca.SX):
    """``(yaw or pitch of the axis u, the representation margin π/2 − |pitch|)``: the margin is
    :func:`_rpy_margin`'s angle to the vertical, written through the pitch so that the two share
    their operations."""
    pitch = ca.atan2(u[2], ca.sqrt(u[0] ** 2 + u[1] ** 2))
    return (ca.atan2(u[1], u[0]) if angle == "yaw" else pitch), np.pi / 2 - ca.fabs(pitch)


def part_kinematics(robot, kin: ArmKinematics, part):
    """:class:`PartKinematics` of a point, tool-angle or joint part; ``None`` for other parts."""
    q_m = robot.q_m
    if isinstance(part, (WorldPoint, PlatformPoint)):
        if part.frame != "platform" and part.frame not in kin.names and part.frame != "tool":
            return None
        w_sym = ca.SX.sym("w", 3)
        offset = _clean(np.asarray(part.offset, float).reshape(3, 1))
        if part.frame == "platform":
            w, J, a = ca.SX(offset), ca.SX.zeros(3, len(kin.links)), ca.SX.zeros(3)
        else:
            link, o, R = kin.frame(part.frame)
            w = o + ca.mtimes(R, offset)
            J, a = kin.point(link, w)
        if isinstance(part, WorldPoint):
            origin, chain = robot.platform.frame(q_m)
            F = origin + ca.mtimes(rotation_matrix(chain), w_sym)
            idx = _axes(part.axes, "XYZ")
        else:
            F, idx = w_sym, _axes(part.axes, "xyz")
        return PartKinematics(ca.vertcat(*[F[i] for i in idx]), w_sym, w, J, a)
    if isinstance(part, ToolAngle):
        if part.angle not in ("yaw", "pitch") or (part.frame not in kin.names and part.frame != "tool"):
            return None  # roll needs the whole frame, not its x axis: by AD
        w_sym = ca.SX.sym("u", 3)
        link, _, R = kin.frame(part.frame)
        u = R[:, 0]
        J, a = kin.direction(link, u)
        if part.relative_to == "world":
            chain = robot.platform.frame(q_m)[1]
            F, margin = _angle_of(part.angle, ca.mtimes(rotation_matrix(chain), w_sym))
        else:
            F, margin = _angle_of(part.angle, w_sym)
        return PartKinematics(F, w_sym, u, J, a, margin)
    if isinstance(part, JointCoordinates):
        names = tuple(part.names or robot.arm.joint_names)
        idx = [robot.arm.joint_names.index(n) for n in names]
        p = len(kin.links)
        w_sym = ca.SX.sym("j", len(idx))
        J = ca.SX.zeros(len(idx), p)
        for row, k in enumerate(idx):
            J[row, k] = 1
        return PartKinematics(w_sym, w_sym, ca.vertcat(*[kin.q_r[k] for k in idx]), J, ca.SX.zeros(len(idx)))
    return None


def output_kinematics(robot, parts, z: ca.SX):
    """``(y, Φ, Φ̇ z, margins)`` of output ``parts`` by the recursion (parts it does not know: by
    AD); ``margins``: per part, its representation margin from the recursion's frames, or None.

    Each part is ``y = F(q_m, w)``: ``Φ = [F_qm G, F_w J_w]`` and the drift
    ``ÿ|_{ż=0} = F_qm Ġ η + F_w ẅ + Ẋᵀ ∇²F Ẋ`` with ``Ẋ = (G η, J_w q̇_r)``, by AD of the small
    map ``F`` alone (its second-order term carries the representation's own terms of angles).
    """
    n, p = robot.n_platform, len(robot.arm.joint_names)
    m = robot.nz - p
    q_m = robot.q_m
    G = robot.G_f[:n, :m]
    eta, qd_r = z[:m], z[m:]
    kin = ArmKinematics(robot.arm, robot.q_r, qd_r)
    qd_m = ca.mtimes(G, eta)
    qdd_m = ca.jtimes(qd_m, q_m, qd_m)  # Ġ η: the platform's acceleration at ż = 0
    ys, Phis, drifts, margins = [], [], [], []
    for part in parts:
        k = part_kinematics(robot, kin, part)
        margins.append(None if k is None or k.margin is None else ca.substitute(k.margin, k.w_sym, k.w))
        if k is None:  # any other part (heading, expressions): AD of its expression
            e = part.resolve(robot)[0]
            Phi_e = ca.mtimes(ca.jacobian(e, robot.q), robot.G_f)
            ys.append(e)
            Phis.append(Phi_e)
            drifts.append(ca.jtimes(ca.mtimes(Phi_e, z), robot.q, ca.mtimes(robot.G_f, z)))
            continue
        X = ca.vertcat(q_m, k.w_sym)
        Xd = ca.SX.sym("Xd", X.numel())
        Xdd = ca.SX.sym("Xdd", X.numel())
        F_X = ca.jacobian(k.F, X)
        F_dot = ca.mtimes(F_X, Xd)
        F_ddot = ca.jtimes(F_dot, X, Xd) + ca.mtimes(F_X, Xdd)
        w_dot = ca.mtimes(k.J_w, qd_r)
        Phi_part = ca.horzcat(ca.mtimes(F_X[:, :n], G), ca.mtimes(F_X[:, n:], k.J_w))
        y_part, Phi_part, drift = ca.substitute(
            [k.F, Phi_part, F_ddot], [k.w_sym, Xd, Xdd],
            [k.w, ca.vertcat(qd_m, w_dot), ca.vertcat(qdd_m, k.a_w)])
        ys.append(y_part)
        Phis.append(Phi_part)
        drifts.append(drift)
    return ca.vertcat(*ys), ca.densify(ca.vertcat(*Phis)), ca.vertcat(*drifts), margins
