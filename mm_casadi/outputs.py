"""Output functions y(q) = (y1(q_m, q_r), y2(q_r)), ẏ = Φ(q) z (16), Φ̇ z and the regularity conditions."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Callable

import casadi as ca
import numpy as np

from .bodies import rotation_matrix
from .model import MobileManipulator
from .validation import as_batch

__all__ = ["OutputMap", "MarginsEvaluator", "output_map", "mazur_outputs", "yamamoto_yun_outputs",
           "solve_block"]


def _adjugate(A: ca.SX):
    """``(adj A, det A)`` of a small square SX matrix by cofactors (``adj`` None above 3×3)."""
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
    return None, ca.det(A)


def solve_block(A: ca.SX, b: ca.SX):
    """Solve ``A x = b`` for a small square SX matrix by cofactors; returns ``(x, det A)``.

    Cheaper than a symbolic QR for the 2×2 and 3×3 blocks of Φ, and the determinant it needs
    is the regularity margin we report anyway.
    """
    adj, det = _adjugate(A)
    return (ca.solve(A, b) if adj is None else ca.mtimes(adj, b) / det), det


@dataclass(frozen=True)
class OutputMap:
    """Outputs of a mobile manipulator and everything the decoupling law needs from them.

    Attributes
    ----------
    name : str
        Label of the output choice (``"mazur"``, ``"yamamoto_yun"``, ...).
    robot : MobileManipulator
        The model the outputs are expressions of.
    labels : tuple of str
        One label per output.
    n_platform_outputs : int
        Size of ``y1`` (= number of platform inputs m), so ``Φ = [[Φ_m, Φ_mr], [0, Φ_r]]``.
    y, Phi, Phi_dot_z, det_Phi_m, det_Phi_r : casadi.SX
        ``y(q)``; ``Φ(q)`` with ``ẏ = Φ z``; ``Φ̇ z`` as an expression of ``(q, z)``; the
        determinants of the diagonal blocks (``det Φ = det Φ_m · det Φ_r``).
    functions : dict of casadi.Function
        ``y(q)``, ``Phi(q)``, ``Phi_dot_z(q, z)``, ``margins(q) -> (det_Phi_m, det_Phi_r, Phi)``,
        ``dets(q) -> (det_Phi_m, det_Phi_r)`` (the cheapest graph of the two margins).
    rebuild : callable
        ``robot -> OutputMap``: the same output choice on another robot (e.g. a plant whose
        parameters differ from the controller's model).
    """

    name: str
    robot: MobileManipulator
    labels: tuple
    n_platform_outputs: int
    y: ca.SX
    Phi: ca.SX
    Phi_dot_z: ca.SX
    det_Phi_m: ca.SX
    det_Phi_r: ca.SX
    functions: dict
    rebuild: Callable = field(repr=False, compare=False)

    @property
    def ny(self) -> int:
        return self.y.numel()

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
        return MarginsEvaluator(self.functions["margins"])

    def margins(self, q) -> dict:
        """Regularity margins at configurations ``q`` (shape (nq,) or (N, nq)).

        Returns
        -------
        dict
            ``det_Phi_m``, ``det_Phi_r``, ``sigma_min`` (smallest singular value of Φ) and
            ``cond`` (its condition number), each of shape () or (N,).
        """
        out = self.margins_evaluator(np.atleast_2d(q))
        return {k: v[0] for k, v in out.items()} if np.ndim(q) == 1 else out


@dataclass(frozen=True)
class MarginsEvaluator:
    """``Q (N, nq) -> {det_Phi_m, det_Phi_r, sigma_min, cond}`` from the margins Function alone.

    It holds only a CasADi Function (a few kB when pickled), so it travels cheaply to process
    pools and cluster workers.
    """

    function: ca.Function

    def __call__(self, Q) -> dict:
        nq, ny = self.function.size1_in(0), self.function.size1_out(2)
        Q = as_batch("q", Q, nq)
        if Q.shape[0] == 0:
            return {k: np.empty(0) for k in ("det_Phi_m", "det_Phi_r", "sigma_min", "cond")}
        det_m, det_r, Phi = (np.asarray(x) for x in self.function.map(Q.shape[0])(Q.T))
        Phis = Phi.reshape(ny, Q.shape[0], ny).transpose(1, 0, 2)  # [Φ_0 Φ_1 ...]
        s = np.linalg.svd(Phis, compute_uv=False)
        with np.errstate(divide="ignore"):  # σ_min = 0 exactly: cond = inf
            cond = s[:, 0] / s[:, -1]
        return {"det_Phi_m": det_m.ravel(), "det_Phi_r": det_r.ravel(), "sigma_min": s[:, -1],
                "cond": cond}


def output_map(robot: MobileManipulator, y1: ca.SX, y2: ca.SX, name: str, labels,
               rebuild: Callable, pose_invariant: bool = False) -> OutputMap:
    """Build an :class:`OutputMap` from ``y1(q)`` (m outputs) and ``y2(q_r)`` (p outputs).

    With ``pose_invariant`` (true when ``y1`` is the world position of a point fixed to the
    platform frame or carried by the arm: then ``Φ = diag(R(θ), I) Φ|_{pose=0}``), the
    function ``dets`` evaluates ``det Φ_m``, ``det Φ_r`` with the platform's invariant
    coordinates set to 0, which drops their sin/cos from the graph.

    Raises
    ------
    ValueError
        If the sizes do not match the inputs (m + p) or ``y2`` depends on the platform
        coordinates (then Φ is not block-triangular).

    ``rebuild(robot)`` must make the same output choice on another robot.
    """
    m, p = robot.nz - len(robot.arm.joint_names), len(robot.arm.joint_names)
    if y1.numel() != m or y2.numel() != p:
        raise ValueError(f"outputs {name!r}: y1 needs {m} and y2 {p} entries, "
                         f"got {y1.numel()} and {y2.numel()}")
    if ca.depends_on(y2, robot.q_m):
        raise ValueError(f"outputs {name!r}: y2 must depend on the arm joints q_r only")
    if len(labels) != m + p:
        raise ValueError(f"outputs {name!r}: need {m + p} labels, got {len(labels)}")
    q, z = robot.q, robot.z
    y = ca.vertcat(y1, y2)
    Phi = ca.densify(ca.mtimes(ca.jacobian(y, q), robot.G_f))  # dense: C callers pass plain arrays
    Phi_dot_z = ca.jtimes(ca.mtimes(Phi, z), q, ca.mtimes(robot.G_f, z))
    det_m, det_r = _adjugate(Phi[:m, :m])[1], _adjugate(Phi[m:, m:])[1]
    prefix, cse = robot.name, {"cse": True}  # names as generated C expects: <model>_<key>
    invariant = [q[i] for i in robot.platform.invariant_coordinates] if pose_invariant else []
    dets = ca.substitute([det_m, det_r], invariant, [ca.SX(0)] * len(invariant)) if invariant \
        else [det_m, det_r]
    functions = {
        "y": ca.Function(f"{prefix}_y", [q], [y], ["q"], ["y"], cse),
        "Phi": ca.Function(f"{prefix}_Phi", [q], [Phi], ["q"], ["Phi"], cse),
        "Phi_dot_z": ca.Function(f"{prefix}_Phi_dot_z", [q, z], [Phi_dot_z], ["q", "z"],
                                 ["Phi_dot_z"], cse),
        "margins": ca.Function(f"{prefix}_margins", [q], [det_m, det_r, Phi], ["q"],
                               ["det_Phi_m", "det_Phi_r", "Phi"], cse),
        "dets": ca.Function(f"{prefix}_dets", [q], dets, ["q"], ["det_Phi_m", "det_Phi_r"], cse),
    }
    return OutputMap(name=name, robot=robot, labels=tuple(labels), n_platform_outputs=m, y=y,
                     Phi=Phi, Phi_dot_z=Phi_dot_z, det_Phi_m=det_m, det_Phi_r=det_r,
                     functions=functions, rebuild=rebuild)


def mazur_outputs(robot: MobileManipulator) -> OutputMap:
    """The paper's outputs: world end-effector ``(X, Y)`` and platform-frame ``(x_p, y_p, z_p)``.

    For the RTR unicycle ``det Φ_m = −(2/b)[(l2 + l3 cos θ3) cos θ1 + a]`` and
    ``det Φ_r = −l3 sin θ3 (l2 + l3 cos θ3)`` (Section 5).
    """
    world = robot.end_effector_world()
    return output_map(robot, world[:2], robot.end_effector_local(), "mazur",
                      ("X", "Y", "x_p", "y_p", "z_p"), mazur_outputs, pose_invariant=True)


def yamamoto_yun_outputs(robot: MobileManipulator, q_r_ref=None) -> OutputMap:
    """Yamamoto–Yun's outputs: where the end-effector would be with the arm frozen, plus the joints.

    ``y1`` is the world position of the platform point ``(x_p*, y_p*)`` that the end-effector
    occupies at the constant arm configuration ``q_r_ref``; ``y2 = q_r``. Then
    ``det Φ_m = −2 x_p*/b`` (a constant: only a reference point on the wheel axle, e.g. the
    mass centre, is forbidden) and ``Φ_r = I``.

    Parameters
    ----------
    q_r_ref : array_like, optional
        Reference arm configuration; defaults to the paper's initial one ``(π/2, l3, −π/2)``
        when the robot has parameters, else zeros.
    """
    p = len(robot.arm.joint_names)
    if q_r_ref is None:
        q_r_ref = [np.pi / 2, robot.params.l3, -np.pi / 2] if robot.params else np.zeros(p)
    q_r_ref = np.asarray(q_r_ref, dtype=float).ravel()
    if q_r_ref.shape != (p,) or not np.all(np.isfinite(q_r_ref)):
        raise ValueError(f"q_r_ref must be {p} finite joint values, got {q_r_ref!r}")
    local = robot.arm.end_effector_local(ca.DM(q_r_ref))
    origin, chain = robot.platform.frame(robot.q_m)
    y1 = (origin + ca.mtimes(rotation_matrix(chain), local))[:2]
    return output_map(robot, y1, robot.q_r, "yamamoto_yun",
                      ("X_ref", "Y_ref", *robot.arm.joint_names),
                      partial(yamamoto_yun_outputs, q_r_ref=q_r_ref), pose_invariant=True)
