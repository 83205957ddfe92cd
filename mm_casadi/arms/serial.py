"""Any serial arm of revolute and prismatic joints, from standard DH rows or from a URDF."""
from __future__ import annotations

import dataclasses
import io
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..bodies import RigidBody, _element, rotation_matrix
from ..errors import ModelError, install_hint
from ..parameters import Parameter, is_symbolic
from .base import Arm

__all__ = ["SerialArm", "Joint", "Inertial", "rpy_matrix"]

_JOINT_TYPES = ("revolute", "prismatic")


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` [rad]."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _vector(name, value, size=3) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ModelError(f"{name} must be {size} finite numbers, got {value!r}")
    return array


def _inertia_matrix(name, value) -> np.ndarray:
    """A 3×3 inertia from a 3×3 array, 3 principal values or URDF's 6 (ixx, ixy, ixz, iyy, iyz, izz)."""
    array = np.asarray(value, dtype=float)
    if array.shape == (3,):
        array = np.diag(array)
    elif array.shape == (6,):
        ixx, ixy, ixz, iyy, iyz, izz = array
        array = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if array.shape != (3, 3) or not np.all(np.isfinite(array)) or not np.allclose(array, array.T):
        raise ModelError(f"{name}: inertia must be a symmetric 3×3 tensor, got {value!r}")
    if np.linalg.eigvalsh(array).min() < -1e-12 * max(1.0, np.abs(array).max()):
        raise ModelError(f"{name}: inertia tensor is not positive semi-definite")
    return array


@dataclass(frozen=True, eq=False)
class Inertial:
    """Mass [kg], mass centre ``com`` [m] and inertia about it [kg m^2], in a link's frame.

    Parameters
    ----------
    mass : float
        Mass [kg], ``>= 0``.
    com : array_like (3,)
        Mass centre in the link frame [m].
    inertia : array_like
        About the mass centre, in the link frame [kg m^2]: a symmetric positive semi-definite
        3×3 tensor, its 3 principal values, or URDF's 6 ``(ixx, ixy, ixz, iyy, iyz, izz)``.
    """

    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        if not (np.isfinite(self.mass) and self.mass >= 0):
            raise ModelError(f"mass must be finite and >= 0 [kg], got {self.mass!r}")
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", _vector("com", self.com))
        object.__setattr__(self, "inertia", _inertia_matrix("inertial", self.inertia))

    def __repr__(self):
        principal = np.linalg.eigvalsh(self.inertia)
        return (f"Inertial({self.mass:.4g} kg, com {np.round(self.com, 4).tolist()} m, "
                f"principal {np.round(principal, 6).tolist()} kg m^2)")

    def moved(self, xyz, R) -> "Inertial":
        """The same inertial expressed in a parent frame where this frame sits at ``(xyz, R)``."""
        return Inertial(self.mass, xyz + R @ self.com, R @ self.inertia @ R.T)

    def __add__(self, other: "Inertial") -> "Inertial":
        """Two inertials in the same frame lumped into one (parallel-axis theorem)."""
        mass = self.mass + other.mass
        if mass == 0:
            return Inertial(0.0, np.zeros(3), self.inertia + other.inertia)
        com = (self.mass * self.com + other.mass * other.com) / mass
        shift = lambda part: part.inertia + part.mass * (  # noqa: E731
            np.dot(part.com - com, part.com - com) * np.eye(3) - np.outer(part.com - com, part.com - com))
        return Inertial(mass, com, shift(self) + shift(other))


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
                  mount=(0.0, 0.0, 0.0), mount_rpy=(0.0, 0.0, 0.0)) -> "SerialArm":
        """An arm from a URDF file path or XML string (parsed with ``yourdfpy``).

        The chain runs from ``base_link`` (default: the root) to ``tip_link`` (default: the
        only leaf), whose frame is the tool point. Joint names, types, origins, axes, limits
        and the links' inertials (mass, origin, full tensor) come from the file; fixed joints
        are merged into the link they hang from; ``continuous`` joints are revolute without
        limits. ``mount``/``mount_rpy`` place ``base_link``'s frame in the platform frame.

        Raises
        ------
        ModelError
            Unparsable file, unknown links, a joint type other than revolute, continuous,
            prismatic or fixed on the chain, or a tree that is not one chain from base to tip.
        """
        try:
            import yourdfpy
        except ImportError:
            raise ModelError(f"SerialArm.from_urdf needs yourdfpy: {install_hint('urdf')}") from None

        text = str(source)
        handle = io.StringIO(text) if text.lstrip().startswith("<") else Path(text)
        try:
            urdf = yourdfpy.URDF.load(handle, build_scene_graph=False, load_meshes=False,
                                      build_collision_scene_graph=False, load_collision_meshes=False)
        except Exception as exc:  # the parser raises many types for a bad file
            raise ModelError(f"cannot read URDF {text[:60]!r}: {exc}") from None
        robot = urdf.robot
        links = {link.name: link for link in robot.links}
        children = {}
        for joint in robot.joints:
            children.setdefault(joint.parent, []).append(joint)
        child_links = {j.child for j in robot.joints}
        roots = [name for name in links if name not in child_links]
        base = base_link or (roots[0] if len(roots) == 1 else None)
        if base not in links:
            raise ModelError(f"URDF: base_link {base_link!r} not found (links: {sorted(links)})")

        def leaves(name):
            kids = children.get(name, [])
            return [name] if not kids else [leaf for j in kids for leaf in leaves(j.child)]

        if tip_link is None:
            moving_leaves = leaves(base)
            if len(moving_leaves) != 1:
                raise ModelError(f"URDF: several leaves {moving_leaves}: pass tip_link=")
            tip_link = moving_leaves[0]
        if tip_link not in links:
            raise ModelError(f"URDF: tip_link {tip_link!r} not found (links: {sorted(links)})")
        parent_joint = {j.child: j for j in robot.joints}
        path, name = [], tip_link
        while name != base:
            if name not in parent_joint:
                raise ModelError(f"URDF: {tip_link!r} does not hang from {base!r}")
            path.append(parent_joint[name])
            name = parent_joint[name].parent
        path.reverse()

        def pose(matrix):
            T = np.eye(4) if matrix is None else np.asarray(matrix, dtype=float)
            return T[:3, 3].copy(), T[:3, :3].copy()

        def inertial_of(link_name):
            inertial = links[link_name].inertial
            if inertial is None:
                return Inertial()
            xyz, R = pose(inertial.origin)
            return Inertial(inertial.mass or 0.0, np.zeros(3),
                            np.zeros((3, 3)) if inertial.inertia is None else inertial.inertia).moved(xyz, R)

        on_path = {j.child for j in path} | {base}

        def lumped(link_name):
            """The link's inertial with every link fixed to it (off the chain) merged in."""
            total = inertial_of(link_name)
            for j in children.get(link_name, []):
                if j.child in on_path:
                    continue
                if j.type != "fixed":
                    raise ModelError(f"URDF: joint {j.name!r} ({j.type}) branches off the chain "
                                     f"{base!r} → {tip_link!r}: not a serial arm")
                xyz, R = pose(j.origin)
                total = total + lumped(j.child).moved(xyz, R)
            return total

        kinds = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
        joints, fixed = [], [(base, lumped(base))]
        pending_xyz, pending_R = np.zeros(3), np.eye(3)
        for j in path:
            xyz, R = pose(j.origin)
            if j.type == "fixed":
                placed = lumped(j.child).moved(xyz, R).moved(pending_xyz, pending_R)
                if joints:  # merge into the moving link it hangs from
                    last = joints[-1]
                    joints[-1] = Joint(last.name, last.type, last.origin_xyz, last.origin_R, last.axis,
                                       last.link, last.inertial + placed, last.lower, last.upper)
                else:
                    fixed.append((j.child, placed))
                pending_xyz, pending_R = pending_xyz + pending_R @ xyz, pending_R @ R
                continue
            if j.type not in kinds:
                raise ModelError(f"URDF: joint {j.name!r} has type {j.type!r}; a serial arm "
                                 "takes revolute, continuous, prismatic and fixed joints")
            axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
            axis = axis / np.linalg.norm(axis)
            limit = j.limit
            lower = -np.inf if j.type == "continuous" or limit is None or limit.lower is None else limit.lower
            upper = np.inf if j.type == "continuous" or limit is None or limit.upper is None else limit.upper
            joints.append(Joint(j.name, kinds[j.type], pending_xyz + pending_R @ xyz, pending_R @ R,
                                axis, j.child, lumped(j.child), float(lower), float(upper)))
            pending_xyz, pending_R = np.zeros(3), np.eye(3)
        if not joints:
            raise ModelError(f"URDF: no moving joint between {base!r} and {tip_link!r}")
        return cls(tuple(joints), tool_xyz=pending_xyz, tool_R=pending_R,
                   mount_xyz=_vector("mount", mount), mount_R=rpy_matrix(mount_rpy), fixed=tuple(fixed))
