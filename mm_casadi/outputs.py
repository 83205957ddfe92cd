"""Output functions y(q) = (y1(q_m, q_r), y2(q_r)) from a specification: Φ (16), Φ̇ z, structure, margins."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

from .bodies import rotation_matrix
from .errors import OutputSpecificationError
from .margins import Condition
from .model import MobileManipulator, random_states
from .validation import as_batch

__all__ = ["OutputMap", "OutputSpec", "PhiStructure", "MarginsEvaluator", "WorldPoint",
           "PlatformPoint", "Heading", "ToolAngle", "JointCoordinates", "Expression",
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

    ``frame`` names an arm frame (``"tool"`` is the end-effector) or ``"platform"``;
    ``offset`` is the point in that frame [m]; ``axes`` picks components of ``XYZ``; ``name``
    suffixes the labels (``X_<name>``), by default the frame for points other than the tool.
    """

    frame: str = "tool"
    offset: tuple = (0.0, 0.0, 0.0)
    axes: str = "XY"
    name: str = ""
    kind = "position"

    def resolve(self, robot):
        origin, chain = robot.platform.frame(robot.q_m)
        world = origin + ca.mtimes(rotation_matrix(chain), _point_local(robot, self.frame, self.offset))
        idx = _axes(self.axes, "XYZ")
        return ca.vertcat(*[world[i] for i in idx]), tuple("XYZ"[i] + _suffix(self.frame, self.offset, self.name) for i in idx)


@dataclass(frozen=True)
class PlatformPoint:
    """A point of an arm frame in the platform frame X_p Y_p (a ``y2`` part) [m]; as :class:`WorldPoint`."""

    frame: str = "tool"
    offset: tuple = (0.0, 0.0, 0.0)
    axes: str = "xyz"
    name: str = ""
    kind = "position"

    def resolve(self, robot):
        local = _point_local(robot, self.frame, self.offset)
        idx = _axes(self.axes, "xyz")
        return ca.vertcat(*[local[i] for i in idx]), tuple("xyz"[i] + "_p" + _suffix(self.frame, self.offset, self.name) for i in idx)


@dataclass(frozen=True)
class Heading:
    """The platform's heading θ in the world [rad] (a ``y1`` part, e.g. for a (3, 0) platform)."""

    kind = "angle"

    def resolve(self, robot):
        i = robot.platform.heading_index
        if i is None:
            raise OutputSpecificationError(f"{type(robot.platform).__name__} has no heading coordinate")
        return robot.q[i], (robot.platform.coordinate_names[i],)


@dataclass(frozen=True)
class ToolAngle:
    """Yaw or pitch of an arm frame's x axis [rad], relative to the platform (``y2``) or the world.

    ``yaw = atan2(R10, R00)``, ``pitch = atan2(R20, √(R00² + R10²))``. Both are undefined when
    the x axis is vertical: that is a singularity of the angle representation, reported as
    the condition ``"representation"`` with margin ``√(R00² + R10²)`` (cosine of the pitch).
    """

    angle: str = "yaw"
    frame: str = "tool"
    relative_to: str = "platform"
    kind = "angle"

    def resolve(self, robot):
        if self.angle not in ("yaw", "pitch") or self.relative_to not in ("platform", "world"):
            raise OutputSpecificationError(f"ToolAngle: angle must be 'yaw' or 'pitch' and relative_to "
                                           f"'platform' or 'world', got {self.angle!r}, {self.relative_to!r}")
        return self.angle_and_margin(robot)[0], (f"{self.angle}[{self.frame}]",)

    def angle_and_margin(self, robot):
        _, chain = _frame(robot, self.frame)
        if self.relative_to == "world":
            chain = robot.platform.frame(robot.q_m)[1] + chain
        R = rotation_matrix(chain)
        horizontal = ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2)
        angle = ca.atan2(R[1, 0], R[0, 0]) if self.angle == "yaw" else ca.atan2(R[2, 0], horizontal)
        return angle, horizontal


@dataclass(frozen=True)
class JointCoordinates:
    """Arm joint coordinates (a ``y2`` part; Yamamoto–Yun's ``y2 = q_r``); ``names=None``: all."""

    names: tuple | None = None
    kind = "joint"

    def resolve(self, robot):
        names = tuple(self.names or robot.arm.joint_names)
        unknown = [n for n in names if n not in robot.arm.joint_names]
        if unknown:
            raise OutputSpecificationError(f"unknown joint(s) {unknown}; joints: {robot.arm.joint_names}")
        return ca.vertcat(*[robot.q_r[robot.arm.joint_names.index(n)] for n in names]), names


@dataclass(frozen=True)
class Expression:
    """A user output: ``function(robot) -> SX`` of ``robot.q``, with one label per entry."""

    function: Callable
    labels: tuple
    kind = "expression"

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
    """An output choice that can be built on any robot: ``y1`` and ``y2`` as tuples of parts."""

    name: str
    y1: tuple
    y2: tuple


#: The paper's outputs (Section 5): world end-effector (X, Y), platform-frame (x_p, y_p, z_p).
MAZUR = OutputSpec("mazur", (WorldPoint("tool", axes="XY"),), (PlatformPoint("tool"),))


# --- Φ and its structure ------------------------------------------------------------------

def _adjugate(A: ca.SX):
    """``(adj A, det A)`` of a small square SX matrix by cofactors; above 3×3 ``adj`` is None and
    ``det A`` the product of the pivots of :func:`mm_casadi.recursive.lu_solve`."""
    n = A.shape[0]
    if n == 1:
        return ca.SX.ones(1, 1), A[0, 0]
    if n == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        return ca.vertcat(ca.horzcat(A[1, 1], -A[0, 1]), ca.horzcat(-A[1, 0], A[0, 0])), det
    if n == 3:
        c0, c1, c2 = A[:, 0], A[:, 1], A[:, 2]
        adj = ca.horzcat(ca.cross(c1, c2), ca.cross(c2, c0), ca.cross(c0, c1)).T
        return adj, ca.dot(c0, ca.cross(c1, c2))
    from .recursive import lu_solve
    return None, lu_solve(A, ca.SX.zeros(n))[1]


def solve_block(A: ca.SX, b: ca.SX):
    """Solve ``A x = b`` for a square SX block of Φ; returns ``(x, det A)``.

    Up to 3×3 by cofactors (cheaper than any symbolic factorisation, and the determinant is the
    regularity margin we report anyway); larger blocks by one LU with partial pivoting whose
    pivots give the determinant (:func:`mm_casadi.recursive.lu_solve`: a symbolic QR grows
    faster, and cofactor determinants about 2.4× per size).
    """
    if A.shape[0] > 3:
        from .recursive import lu_solve
        return lu_solve(A, b)
    adj, det = _adjugate(A)
    return ca.mtimes(adj, b) / det, det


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
    functions : dict of casadi.Function
        ``y(q)``, ``Phi(q)``, ``Phi_dot_z(q, z)``, ``margins(q) -> (det_Phi_m, det_Phi_r, Phi)``,
        ``dets(q) -> (det_Phi_m, det_Phi_r)`` (the cheapest graph of the two determinants),
        ``conditions(q, z) -> margins``.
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

    @property
    def ny(self) -> int:
        return self.y.numel()

    @property
    def condition_names(self) -> tuple:
        return tuple(c.name for c in self.conditions)

    def rebuild(self, robot: MobileManipulator) -> "OutputMap":
        """The same output choice on another robot (e.g. a plant with other parameters)."""
        return output_map(robot, self.spec)

    def solve_Phi(self, rhs: ca.SX) -> ca.SX:
        """``Φ⁻¹ rhs`` by back-substitution through the block-triangular Φ (SX)."""
        k = self.n_platform_outputs
        Phi = self.Phi
        v_r, _ = solve_block(Phi[k:, k:], rhs[k:])
        v_m, _ = solve_block(Phi[:k, :k], rhs[:k] - ca.mtimes(Phi[:k, k:], v_r))
        return ca.vertcat(v_m, v_r)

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
    exprs, labels = [], []
    for part in parts:
        if not hasattr(part, "resolve"):
            raise OutputSpecificationError(f"output part must be WorldPoint, PlatformPoint, Heading, "
                                           f"ToolAngle, JointCoordinates or Expression, got {part!r}")
        e, names = part.resolve(robot)
        exprs.append(e)
        labels += list(names)
    return (ca.vertcat(*exprs) if exprs else ca.SX(0, 1)), tuple(labels), parts


def output_map(robot: MobileManipulator, spec: OutputSpec | None = None, *, y1=None, y2=None,
               name: str = "custom") -> OutputMap:
    """Build an :class:`OutputMap` from an :class:`OutputSpec` (or ``y1=``, ``y2=`` parts).

    ``y1`` needs as many entries as the platform has auxiliary velocities (m) and ``y2`` as
    many as the arm has joints (p); ``y2`` may depend on the arm joints only, so that Φ is
    block-triangular. A choice whose Φ is singular at every state is built all the same: its
    :attr:`OutputMap.structure` records why, and the static controller refuses it.

    Raises
    ------
    OutputSpecificationError
        Wrong counts, unknown frames or joints, ``y2`` depending on the platform coordinates.
    """
    as_parts = lambda x: tuple(x) if isinstance(x, (tuple, list)) else ((x,) if x is not None else ())  # noqa: E731
    spec = spec or OutputSpec(name, as_parts(y1), as_parts(y2))
    y1_expr, y1_labels, y1_parts = _resolve(robot, spec.y1)
    y2_expr, y2_labels, y2_parts = _resolve(robot, spec.y2)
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
        from .recursive import output_kinematics
        y, Phi, Phi_dot_z = output_kinematics(robot, y1_parts + y2_parts, z)
    else:
        y = ca.vertcat(y1_expr, y2_expr)
        Phi = ca.densify(ca.mtimes(ca.jacobian(y, q), robot.G_f))  # dense: C callers pass plain arrays
        Phi_dot_z = ca.jtimes(ca.mtimes(Phi, z), q, ca.mtimes(robot.G_f, z))
    det_m, det_r = _adjugate(Phi[:m, :m])[1], _adjugate(Phi[m:, m:])[1]

    world_point = all(isinstance(x, WorldPoint) and len(x.axes) == 2 and "Z" not in x.axes for x in y1_parts)
    positions_only = all(isinstance(x, PlatformPoint) for x in y2_parts)
    conditions, margins = [], []
    for cname, (expr, unit, meaning, threshold) in (
            ("platform", robot.platform.regularity_margin(det_m, world_point)),
            ("arm", robot.arm.regularity_margin(Phi[m:, m:], det_r, positions_only))):
        conditions.append(Condition(cname, unit, meaning, threshold))
        margins.append(expr)
    for cname, expr, unit, meaning, threshold in robot.platform.input_regularity_margins(robot.q_m):
        conditions.append(Condition(cname, unit, meaning, threshold))  # B* invertible (e.g. a castor)
        margins.append(expr)
    angles = [x.angle_and_margin(robot)[1] for x in (*y1_parts, *y2_parts) if isinstance(x, ToolAngle)]
    if angles:
        conditions.append(Condition("representation", "", "cosine of the pitch of a frame whose yaw or "
                                    "pitch is an output (the angles are undefined when it is vertical)", 0.05))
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
    return OutputMap(name=spec.name, robot=robot, spec=spec, labels=y1_labels + y2_labels,
                     n_platform_outputs=m, y=y, Phi=Phi, Phi_dot_z=Phi_dot_z, det_Phi_m=det_m,
                     det_Phi_r=det_r, conditions=tuple(conditions), condition_margins=margins,
                     structure=structure, functions=functions)


def mazur_outputs(robot: MobileManipulator) -> OutputMap:
    """The paper's outputs: world end-effector ``(X, Y)`` and platform-frame ``(x_p, y_p, z_p)``.

    For any robot whose platform has two inputs and whose arm has three joints. For the RTR
    unicycle ``det Φ_m = −(2/b)[(l2 + l3 cos θ3) cos θ1 + a]`` and
    ``det Φ_r = −l3 sin θ3 (l2 + l3 cos θ3)`` (Section 5).
    """
    return output_map(robot, MAZUR)


def yamamoto_yun_outputs(robot: MobileManipulator, q_r_ref) -> OutputMap:
    """Yamamoto–Yun's outputs: where the end-effector would be with the arm frozen, plus the joints.

    ``y1`` is the world position of the platform point ``(x_p*, y_p*)`` that the tool occupies at
    the constant arm configuration ``q_r_ref``; ``y2 = q_r``. Then ``det Φ_m = −2 x_p*/b`` on a
    unicycle (a constant: only a reference point on the wheel axle is forbidden) and ``Φ_r = I``.

    Parameters
    ----------
    q_r_ref : array_like
        Reference arm configuration (the paper's initial one is ``(π/2, l3, −π/2)``).
    """
    p = len(robot.arm.joint_names)
    q_r_ref = np.asarray(q_r_ref, dtype=float).ravel()
    if q_r_ref.shape != (p,) or not np.all(np.isfinite(q_r_ref)):
        raise OutputSpecificationError(f"q_r_ref must be {p} finite joint values, got {q_r_ref!r}")
    local = np.asarray(ca.Function("tool", [robot.q_r], [robot.end_effector_local()])(q_r_ref), float).ravel()
    spec = OutputSpec("yamamoto_yun", (WorldPoint("platform", tuple(local), "XY", "ref"),), (JointCoordinates(),))
    return output_map(robot, spec)
