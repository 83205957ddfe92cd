"""Any serial arm of revolute and prismatic joints, from standard DH rows or from a URDF."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..bodies import RigidBody, _element, rotation_matrix
from ..errors import ModelError
from ..parameters import Parameter, is_symbolic
from .base import Arm
from .inertial import Inertial, _vector
from .urdf import MOVING, UrdfTree

__all__ = ["SerialArm", "Joint", "Inertial", "rpy_matrix"]

_JOINT_TYPES = ("revolute", "prismatic")


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` [rad]."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True, eq=False)
class Joint:
    """One moving joint and the link it carries (URDF convention).

    Attributes
    ----------
    name : str
    type : {"revolute", "prismatic"}
    origin_xyz, origin_R : numpy.ndarray
        Pose of the joint frame in the previous link's frame (the arm base frame for the first
        joint) [m], rotation matrix.
    axis : numpy.ndarray
        Unit axis in the joint frame.
    link : str
        Name of the link moved by the joint; its frame is the joint frame after the motion.
    inertial : Inertial
        The link's inertial, in the link frame.
    lower, upper : float
        Joint limits [rad or m] (±inf when unlimited).
    effort : float
        Actuator limit ``|u| ≤ effort`` [N m or N] (URDF ``effort``; inf when unlimited).
    velocity : float
        Speed limit ``|q̇| ≤ velocity`` [rad/s or m/s] (URDF ``velocity``; inf when unlimited).
    """

    name: str
    type: str
    origin_xyz: np.ndarray
    origin_R: np.ndarray
    axis: np.ndarray
    link: str
    inertial: Inertial
    lower: float = -np.inf
    upper: float = np.inf
    effort: float = np.inf
    velocity: float = np.inf

    def __post_init__(self):
        if self.type not in _JOINT_TYPES:
            raise ModelError(f"joint {self.name!r}: type {self.type!r} is not one of {_JOINT_TYPES}")
        axis = _vector(f"joint {self.name!r} axis", self.axis)
        if not np.isclose(np.linalg.norm(axis), 1.0, atol=1e-9):
            raise ModelError(f"joint {self.name!r}: axis must be a unit vector, got {axis}")
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "origin_xyz", _vector(f"joint {self.name!r} origin", self.origin_xyz))
        object.__setattr__(self, "origin_R", np.asarray(self.origin_R, dtype=float).reshape(3, 3))
        if not self.lower <= self.upper:
            raise ModelError(f"joint {self.name!r}: lower limit {self.lower} > upper {self.upper}")
        for key in ("effort", "velocity"):
            if not float(getattr(self, key)) > 0:
                raise ModelError(f"joint {self.name!r}: {key} limit must be > 0 (inf when unlimited), "
                                 f"got {getattr(self, key)!r}")
            object.__setattr__(self, key, float(getattr(self, key)))

    def __repr__(self):
        unit = "rad" if self.type == "revolute" else "m"
        return (f"Joint({self.name!r}, {self.type}, axis {np.round(self.axis, 4).tolist()}, link {self.link!r}, "
                f"{self.inertial.mass:.4g} kg, limits [{self.lower:.4g}, {self.upper:.4g}] {unit})")


def _rotation_element(axis: np.ndarray, angle):
    """A chain element for a rotation by ``angle`` about ``axis``: elementary when it can be."""
    for i, name in enumerate("xyz"):
        if abs(abs(axis[i]) - 1.0) < 1e-12:
            return (name, angle if axis[i] > 0 else -angle)
    return (tuple(axis), angle)


@dataclass(frozen=True, eq=False)
class SerialArm(Arm):
    """A serial chain of revolute and prismatic joints on the platform.

    Build it with :meth:`from_dh` or :meth:`from_urdf`, or from :class:`Joint` rows.

    Parameters
    ----------
    joints : tuple of Joint
        Base to tip.
    tool_xyz, tool_R : array_like
        Tool point (the ``"tool"`` frame) in the last link's frame [m], and its rotation.
    mount_xyz, mount_R : array_like
        Pose of the arm's base frame in the platform frame [m], rotation matrix.
    fixed : tuple of (str, Inertial)
        Bodies rigidly attached to the arm base (in the base frame), e.g. a URDF base link.
    masses : tuple of (str, float or casadi.SX)
        Link masses [kg] that replace their inertials' (link name, value), mass centres and
        inertias kept: what :meth:`with_parameters` sets.
    """

    joints: tuple
    tool_xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tool_R: np.ndarray = field(default_factory=lambda: np.eye(3))
    mount_xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mount_R: np.ndarray = field(default_factory=lambda: np.eye(3))
    fixed: tuple = ()
    masses: tuple = ()

    def __post_init__(self):
        if not self.joints:
            raise ModelError("a SerialArm needs at least one moving joint")
        names = [j.name for j in self.joints]
        if len(set(names)) != len(names):
            raise ModelError(f"joint names must be unique, got {names}")
        for key in ("tool_xyz", "mount_xyz"):
            object.__setattr__(self, key, _vector(key, getattr(self, key)))
        for key in ("tool_R", "mount_R"):
            R = np.asarray(getattr(self, key), dtype=float).reshape(3, 3)
            if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
                raise ModelError(f"{key} must be a rotation matrix")
            object.__setattr__(self, key, R)

    def __repr__(self):
        joints = ", ".join(f"{j.name} ({j.type})" for j in self.joints)
        mass = sum(j.inertial.mass for j in self.joints) + sum(i.mass for _, i in self.fixed)
        return (f"SerialArm({len(self.joints)} joints: {joints}; {mass:.4g} kg; "
                f"mount {np.round(self.mount_xyz, 4).tolist()} m, tool {np.round(self.tool_xyz, 4).tolist()} m)")

    @property
    def joint_names(self) -> tuple:
        return tuple(j.name for j in self.joints)

    @property
    def joint_types(self) -> tuple:
        return tuple(j.type for j in self.joints)

    @property
    def input_names(self) -> tuple:
        return tuple(("tau_" if j.type == "revolute" else "f_") + j.name for j in self.joints)

    @property
    def joint_limits(self) -> np.ndarray:
        return np.array([[j.lower, j.upper] for j in self.joints], dtype=float)

    @property
    def effort_limits(self) -> np.ndarray:
        return np.array([j.effort for j in self.joints], dtype=float)

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.array([j.velocity for j in self.joints], dtype=float)

    # --- kinematics ---------------------------------------------------------------------

    def _walk(self, q_r):
        """Yield ``(name, origin, R, chain, inertial)`` of the base, each link and the tool,
        in the platform frame (``R`` is the rotation matrix of ``chain``)."""
        def fixed(chain, R, rotation):
            if np.allclose(rotation, np.eye(3), atol=1e-15):
                return chain, R
            return chain + (("fixed", rotation),), ca.mtimes(R, ca.DM(rotation))

        origin = ca.SX(ca.DM(self.mount_xyz))
        chain, R = fixed((), ca.SX.eye(3), self.mount_R)
        yield "base", origin, R, chain, sum((i for _, i in self.fixed), Inertial())
        for k, joint in enumerate(self.joints):
            origin = origin + ca.mtimes(R, ca.DM(joint.origin_xyz))
            chain, R = fixed(chain, R, joint.origin_R)
            if joint.type == "revolute":
                element = _rotation_element(joint.axis, q_r[k])
                chain = chain + (element,)
                R = ca.mtimes(R, _element(*element)[0])
            else:
                origin = origin + ca.mtimes(R, ca.DM(joint.axis)) * q_r[k]
            yield joint.link, origin, R, chain, joint.inertial
        tool_origin = origin + ca.mtimes(R, ca.DM(self.tool_xyz))
        tool_chain, tool_R = fixed(chain, R, self.tool_R)
        yield "tool", tool_origin, tool_R, tool_chain, None

    def parameters(self) -> tuple:
        """The mass of each link that has one, ``mass_<link>`` [kg] (> 0)."""
        own = dict(self.masses)
        return tuple(Parameter(f"mass_{j.link}", own.get(j.link, j.inertial.mass)) for j in self.joints
                     if j.link in own or j.inertial.mass > 0)

    def with_parameters(self, **values) -> "SerialArm":
        """The same arm with the named link masses (``mass_<link>``: numbers > 0 or symbols)."""
        declared = {p.name for p in self.parameters()}
        unknown = set(values) - declared
        if unknown:
            raise ValueError(f"SerialArm: no parameter(s) {', '.join(sorted(unknown))}; declared: "
                             f"{', '.join(sorted(declared))}")
        for name, value in values.items():
            if not is_symbolic(value) and not (np.isfinite(value) and value > 0):
                raise ModelError(f"SerialArm: {name} must be finite and > 0 [kg], got {value!r}")
        masses = dict(self.masses, **{name[len("mass_"):]: value for name, value in values.items()})
        return dataclasses.replace(self, masses=tuple(masses.items()))

    def frames(self, q_r):
        return {name: (origin, chain) for name, origin, _, chain, _ in self._walk(q_r)}

    def bodies(self, q_r, origin, chain):
        R_p = rotation_matrix(chain)
        bodies, masses = [], dict(self.masses)
        for name, p, R, local_chain, inertial in self._walk(q_r):
            if inertial is None or (name not in masses and inertial.mass == 0 and not np.any(inertial.inertia)):
                continue  # massless links (tool frames, markers) carry no energy
            position = origin + ca.mtimes(R_p, p + ca.mtimes(R, ca.DM(inertial.com)))
            bodies.append(RigidBody(name, masses.get(name, inertial.mass), inertial.inertia, position,
                                    chain + local_chain))
        return bodies

    def describe_singularity(self) -> str:
        return f"the arm's Jacobian of y2 is singular (joints {', '.join(self.joint_names)})"

    # --- constructors -------------------------------------------------------------------

    @classmethod
    def from_dh(cls, rows, mount=(0.0, 0.0, 0.0), mount_rpy=(0.0, 0.0, 0.0),
                tool=(0.0, 0.0, 0.0)) -> "SerialArm":
        """An arm from standard Denavit–Hartenberg rows, ``T_i = Rz(θ) Tz(d) Tx(a) Rx(α)``.

        Parameters
        ----------
        rows : sequence of dict
            One per joint, keys ``type`` (``"revolute"``: θ = q + ``theta``; ``"prismatic"``:
            d = q + ``d``), ``d`` [m], ``theta`` [rad], ``a`` [m], ``alpha`` [rad], and the
            link's ``mass`` [kg], ``com`` [m] and ``inertia`` [kg m^2] (about the mass centre,
            3×3, 3 principal or 6 URDF values) in DH frame i; optional ``name``, ``limits``.
        mount, mount_rpy : array_like
            Position [m] and roll-pitch-yaw [rad] of DH frame 0 in the platform frame.
        tool : array_like
            Tool point in DH frame n [m].
        """
        joints, pending_xyz, pending_R = [], np.zeros(3), np.eye(3)
        allowed = {"type", "d", "theta", "a", "alpha", "mass", "com", "inertia", "name", "limits"}
        for i, row in enumerate(rows):
            unknown = set(row) - allowed
            if unknown:
                raise ModelError(f"DH row {i}: unknown key(s) {sorted(unknown)}")
            kind = row.get("type", "revolute")
            d, theta = float(row.get("d", 0.0)), float(row.get("theta", 0.0))
            a, alpha = float(row.get("a", 0.0)), float(row.get("alpha", 0.0))
            Rz = rpy_matrix((0.0, 0.0, theta))
            if kind == "revolute":   # pending · Rz(θ0) · [Rz(q)] · T(a, 0, d) Rx(α)
                origin_xyz, origin_R, after_xyz = pending_xyz, pending_R @ Rz, np.array([a, 0.0, d])
            elif kind == "prismatic":  # pending · Rz(θ) Tz(d0) · [Tz(q)] · T(a, 0, 0) Rx(α)
                origin_xyz, origin_R = pending_xyz + pending_R @ np.array([0.0, 0.0, d]), pending_R @ Rz
                after_xyz = np.array([a, 0.0, 0.0])
            else:
                raise ModelError(f"DH row {i}: unknown joint type {kind!r} (revolute or prismatic)")
            after_R = rpy_matrix((alpha, 0.0, 0.0))
            link_inertial = Inertial(row.get("mass", 0.0), row.get("com", np.zeros(3)),
                                     row.get("inertia", np.zeros(3))).moved(after_xyz, after_R)
            lower, upper = row.get("limits", (-np.inf, np.inf))
            name = row.get("name", f"q{i + 1}")
            joints.append(Joint(name, kind, origin_xyz, origin_R, np.array([0.0, 0.0, 1.0]),
                                f"link{i + 1}", link_inertial, float(lower), float(upper)))
            pending_xyz, pending_R = after_xyz, after_R
        return cls(tuple(joints), tool_xyz=pending_xyz + pending_R @ _vector("tool", tool),
                   tool_R=pending_R, mount_xyz=_vector("mount", mount), mount_R=rpy_matrix(mount_rpy))

    @classmethod
    def from_urdf(cls, source, base_link: str | None = None, tip_link: str | None = None,
                  mount=(0.0, 0.0, 0.0), mount_rpy=(0.0, 0.0, 0.0), locked=None) -> "SerialArm":
        """An arm from a URDF file path or XML string (parsed with ``yourdfpy``).

        The chain runs from ``base_link`` (default: the root) to ``tip_link`` (default: the
        only leaf), whose frame is the tool frame. Joint names, types, origins, axes, position,
        ``effort`` and ``velocity`` limits and the links' inertials (mass, origin, full tensor)
        come from the file; fixed joints are merged into the link they hang from;
        ``continuous`` joints are revolute without limits. ``mount``/``mount_rpy`` place
        ``base_link``'s frame in the platform frame.

        Parameters
        ----------
        locked : dict, optional
            ``{joint name: value}`` [rad or m]: joints held at a value. A locked joint on the
            chain becomes a fixed one (a torso lift, one joint of a redundant arm); a branch off
            the chain (a gripper, a head) whose joints are all fixed or locked becomes a rigid
            mass on the link it hangs from; a ``<mimic>`` joint follows its master
            (``multiplier · master + offset``) and is locked with it.

        Raises
        ------
        ModelError
            Unparsable file, unknown links or joints, a joint type other than revolute,
            continuous, prismatic or fixed on the chain, a branch with a joint that is not
            locked (its joints named), or a locked value outside its joint's limits.
        """
        tree = source if isinstance(source, UrdfTree) else UrdfTree(source, locked)
        base = base_link or tree.root
        if base not in tree.links:
            raise ModelError(f"URDF: base_link {base_link!r} not found (links: {sorted(tree.links)})")
        if tip_link is None:
            leaves = tree.leaves(base)
            if len(leaves) != 1:
                raise ModelError(f"URDF: several leaves {leaves}: pass tip_link=")
            tip_link = leaves[0]
        if tip_link not in tree.links:
            raise ModelError(f"URDF: tip_link {tip_link!r} not found (links: {sorted(tree.links)})")
        joints, tool_xyz, tool_R, fixed = cls._chain(tree, base, tip_link)
        return cls(tuple(joints), tool_xyz=tool_xyz, tool_R=tool_R, mount_xyz=_vector("mount", mount),
                   mount_R=rpy_matrix(mount_rpy), fixed=tuple(fixed))

    @staticmethod
    def _chain(tree: UrdfTree, base: str, tip: str, skip_base=frozenset()):
        """``(joints, tool_xyz, tool_R, fixed)`` of the chain ``base`` → ``tip`` of ``tree``.

        Links before the first moving joint are ``fixed`` bodies in ``base``'s frame; each
        moving link carries what is rigidly attached to it. Joints in ``skip_base`` (hanging
        from ``base``) are left out of the base's lumped inertial.
        """
        path = tree.path(base, tip)
        on_path = {j.name for j in path}
        context = f" (off the chain {base!r} → {tip!r})"
        lumped = lambda link, also=frozenset(): tree.lumped(link, on_path | also, context)  # noqa: E731
        joints, fixed = [], [(base, lumped(base, frozenset(skip_base)))]
        pending_xyz, pending_R = np.zeros(3), np.eye(3)
        for j in path:
            xyz, R = tree.transform(j)
            if tree.is_rigid(j):
                placed = lumped(j.child).moved(xyz, R).moved(pending_xyz, pending_R)
                if joints:  # merge into the moving link it hangs from
                    last = joints[-1]
                    joints[-1] = Joint(last.name, last.type, last.origin_xyz, last.origin_R, last.axis,
                                       last.link, last.inertial + placed, last.lower, last.upper,
                                       last.effort, last.velocity)
                else:
                    fixed.append((j.child, placed))
                pending_xyz, pending_R = pending_xyz + pending_R @ xyz, pending_R @ R
                continue
            if j.type not in MOVING:
                raise ModelError(f"URDF: joint {j.name!r} has type {j.type!r}; a serial arm "
                                 "takes revolute, continuous, prismatic and fixed joints")
            if j.mimic is not None:
                raise ModelError(f"URDF: joint {j.name!r} on the chain mimics {j.mimic.joint!r}: coupled "
                                 f"joints are not a serial arm; lock its master with locked={{{j.mimic.joint!r}: …}}")
            lower, upper = tree.position_limits(j)
            joints.append(Joint(j.name, MOVING[j.type], pending_xyz + pending_R @ xyz, pending_R @ R,
                                tree.axis_of(j), j.child, lumped(j.child), lower, upper,
                                tree.limit_of(j, "effort"), tree.limit_of(j, "velocity")))
            pending_xyz, pending_R = np.zeros(3), np.eye(3)
        if not joints:
            raise ModelError(f"URDF: no moving joint between {base!r} and {tip!r}")
        return joints, pending_xyz, pending_R, fixed
