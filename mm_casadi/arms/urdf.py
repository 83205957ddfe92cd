"""A URDF as a tree of links and joints: locked and mimic joints, rigid branches lumped into one inertial.

What :meth:`SerialArm.from_urdf <mm_casadi.arms.SerialArm.from_urdf>` and
:func:`~mm_casadi.robot_from_urdf` read from a file. A joint named in ``locked`` is held at its
value; a ``<mimic>`` joint follows its master (``multiplier · master + offset``) and is locked
with it; a branch whose joints are all fixed or locked is one rigid mass on the link it hangs
from (parallel-axis theorem). A branch with a joint that moves is refused, its joints named.
"""
from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from ..errors import ModelError, install_hint
from .inertial import Inertial

__all__ = ["UrdfTree", "axis_rotation"]

#: URDF joint types that move, and the package's joint type of each.
MOVING = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}


def axis_rotation(axis, angle: float) -> np.ndarray:
    """Rotation matrix by ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def _pose(matrix):
    T = np.eye(4) if matrix is None else np.asarray(matrix, dtype=float)
    return T[:3, 3].copy(), T[:3, :3].copy()


class UrdfTree:
    """The links and joints of a URDF with a set of locked joints resolved.

    Parameters
    ----------
    source : str or path
        A URDF file path or its XML text (parsed with ``yourdfpy``; meshes are never loaded).
    locked : dict, optional
        ``{joint name: value}`` [rad or m]: joints held fixed at that value (within the joint's
        limits). Mimic joints whose master is locked are added, at ``multiplier · value + offset``.

    Raises
    ------
    ModelError
        Unreadable file, an unknown or fixed joint in ``locked``, a value outside the joint's
        limits, or a mimic joint given a value other than its master's.
    """

    def __init__(self, source, locked=None):
        try:
            import yourdfpy
        except ImportError:
            raise ModelError(f"reading a URDF needs yourdfpy: {install_hint('urdf')}") from None
        text = str(source)
        if text.lstrip().startswith("<"):  # XML text: without its declaration (an encoding in a str is refused)
            handle = io.StringIO(re.sub(r"^\s*<\?xml[^>]*\?>", "", text))
        else:
            handle = Path(text)
        try:
            urdf = yourdfpy.URDF.load(handle, build_scene_graph=False, load_meshes=False,
                                      build_collision_scene_graph=False, load_collision_meshes=False)
        except Exception as exc:  # the parser raises many types for a bad file
            raise ModelError(f"cannot read URDF {text[:60]!r}: {exc}") from None
        self.robot = urdf.robot
        self.name = self.robot.name
        self.links = {link.name: link for link in self.robot.links}
        self.joints = {joint.name: joint for joint in self.robot.joints}
        self.children: dict = {}
        for joint in self.robot.joints:
            self.children.setdefault(joint.parent, []).append(joint)
        self.parent_joint = {j.child: j for j in self.robot.joints}
        roots = [name for name in self.links if name not in self.parent_joint]
        self.root = roots[0] if len(roots) == 1 else None
        self.locked = self._resolve_locked(dict(locked or {}))

    # --- locked and mimic joints --------------------------------------------------------

    def _resolve_locked(self, locked: dict) -> dict:
        for name, value in locked.items():
            if name not in self.joints:
                raise ModelError(f"URDF {self.name!r}: locked joint {name!r} not found "
                                 f"(moving joints: {sorted(self.moving_joint_names)})")
            joint = self.joints[name]
            if joint.type not in MOVING:
                raise ModelError(f"URDF {self.name!r}: locked joint {name!r} is {joint.type}, not a moving joint")
            if not np.isfinite(float(value)):
                raise ModelError(f"URDF {self.name!r}: locked joint {name!r} needs a finite value, got {value!r}")
            lower, upper = self.position_limits(joint)
            if not lower - 1e-12 <= float(value) <= upper + 1e-12:
                raise ModelError(f"URDF {self.name!r}: locked joint {name!r} = {float(value):g} is outside "
                                 f"its limits [{lower:g}, {upper:g}]")
        resolved = {name: float(value) for name, value in locked.items()}
        changed = True
        while changed:  # mimic chains: a mimic of a mimic follows too
            changed = False
            for joint in self.robot.joints:
                mimic = joint.mimic
                if mimic is None or mimic.joint not in resolved:
                    continue
                value = (1.0 if mimic.multiplier is None else float(mimic.multiplier)) * resolved[mimic.joint] \
                    + (0.0 if mimic.offset is None else float(mimic.offset))
                if joint.name in resolved:
                    if not np.isclose(resolved[joint.name], value, rtol=0, atol=1e-12):
                        raise ModelError(f"URDF {self.name!r}: joint {joint.name!r} mimics {mimic.joint!r} and "
                                         f"must be {value:g}, not {resolved[joint.name]:g}: lock only its master")
                    continue
                resolved[joint.name] = value
                changed = True
        return resolved

    @property
    def moving_joint_names(self) -> tuple:
        return tuple(j.name for j in self.robot.joints if j.type in MOVING)

    def position_limits(self, joint) -> tuple:
        """``(lower, upper)`` [rad or m]; ±inf for continuous or unlimited joints."""
        limit = joint.limit
        if joint.type == "continuous" or limit is None:
            return -np.inf, np.inf
        return (-np.inf if limit.lower is None else float(limit.lower),
                np.inf if limit.upper is None else float(limit.upper))

    @staticmethod
    def limit_of(joint, key: str) -> float:
        """The joint's ``effort`` [N m or N] or ``velocity`` [rad/s or m/s] limit; inf when absent or 0."""
        value = None if joint.limit is None else getattr(joint.limit, key, None)
        return float(value) if value else np.inf

    @staticmethod
    def axis_of(joint) -> np.ndarray:
        axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
        return axis / np.linalg.norm(axis)

    def is_rigid(self, joint) -> bool:
        """Fixed, or a moving joint that is locked."""
        return joint.type == "fixed" or joint.name in self.locked

    def transform(self, joint):
        """``(xyz, R)`` of the child link's frame in the parent's: the origin, then a locked
        joint's motion at its value (a moving joint that is not locked: the origin only)."""
        xyz, R = _pose(joint.origin)
        value = self.locked.get(joint.name)
        if value is None or joint.type not in MOVING:
            return xyz, R
        axis = self.axis_of(joint)
        if MOVING[joint.type] == "revolute":
            return xyz, R @ axis_rotation(axis, value)
        return xyz + R @ axis * value, R

    # --- inertials ----------------------------------------------------------------------

    def inertial(self, link_name: str) -> Inertial:
        """The link's own inertial in its frame (zero when it has none)."""
        inertial = self.links[link_name].inertial
        if inertial is None:
            return Inertial()
        xyz, R = _pose(inertial.origin)
        return Inertial(inertial.mass or 0.0, np.zeros(3),
                        np.zeros((3, 3)) if inertial.inertia is None else inertial.inertia).moved(xyz, R)

    def unlocked_below(self, joint, skip=frozenset()) -> list:
        """Names of the moving joints that are not locked: ``joint`` and those in the subtree it
        carries (joints in ``skip`` and their subtrees left out)."""
        if joint.name in skip:
            return []
        found = [joint.name] if not self.is_rigid(joint) else []
        for child in self.children.get(joint.child, []):
            found += self.unlocked_below(child, skip)
        return found

    def lumped(self, link_name: str, skip=frozenset(), context: str = "") -> Inertial:
        """``link_name``'s inertial with every link rigidly attached to it merged in, in its frame.

        Joints in ``skip`` (by name) and what hangs from them are left out (the chain's next
        joint, a platform's wheels).

        Raises
        ------
        ModelError
            A branch with a moving joint that is not locked (``context`` says what the branch is
            off), naming every unlocked joint in it and how to lock them.
        """
        total = self.inertial(link_name)
        branches = [j for j in self.children.get(link_name, []) if j.name not in skip]
        moving = [name for j in branches for name in self.unlocked_below(j, skip)]
        if moving:
            self.refuse_branch(moving, link_name, context)
        for joint in branches:
            xyz, R = self.transform(joint)
            total = total + self.lumped(joint.child, skip, context).moved(xyz, R)
        return total

    def refuse_branch(self, names: list, link_name: str, context: str):
        """Raise the :class:`ModelError` of a branch at ``link_name`` whose joints ``names`` move."""
        described = []
        for name in names:
            j = self.joints[name]
            mimic = f", mimic of {j.mimic.joint!r}" if j.mimic is not None else ""
            described.append(f"{name!r} ({j.type}{mimic})")
        masters = [n for n in names if self.joints[n].mimic is None]
        example = ", ".join(f"{n!r}: {self._lockable_value(self.joints[n]):g}" for n in masters)
        raise ModelError(f"URDF {self.name!r}: the branch at link {link_name!r}{context} has moving joints "
                         f"that are not locked: {', '.join(described)}. Lock them with "
                         f"locked={{{example}}} (a mimic joint follows its master), or make the branch "
                         "the chain with tip_link=.")

    def _lockable_value(self, joint) -> float:
        lower, upper = self.position_limits(joint)
        return float(np.clip(0.0, lower, upper))

    # --- chains -------------------------------------------------------------------------

    def path(self, base: str, tip: str) -> list:
        """The joints from link ``base`` down to link ``tip``, in order."""
        for name in (base, tip):
            if name not in self.links:
                raise ModelError(f"URDF {self.name!r}: link {name!r} not found (links: {sorted(self.links)})")
        path, name = [], tip
        while name != base:
            if name not in self.parent_joint:
                raise ModelError(f"URDF {self.name!r}: {tip!r} does not hang from {base!r}")
            path.append(self.parent_joint[name])
            name = self.parent_joint[name].parent
        return path[::-1]

    def placement(self, base: str, link: str, through=frozenset()):
        """``(xyz, R)`` of ``link``'s frame in ``base``'s, through rigid joints only (and the
        origins of the joints named in ``through``, at their zero)."""
        xyz, R = np.zeros(3), np.eye(3)
        for joint in self.path(base, link):
            if not self.is_rigid(joint) and joint.name not in through:
                raise ModelError(f"URDF {self.name!r}: {link!r} moves relative to {base!r} "
                                 f"(joint {joint.name!r} is not locked)")
            step_xyz, step_R = self.transform(joint)
            xyz, R = xyz + R @ step_xyz, R @ step_R
        return xyz, R

    def leaves(self, name: str) -> list:
        """Leaf links below ``name`` reached through joints that are not rigid-locked branches."""
        kids = self.children.get(name, [])
        return [name] if not kids else [leaf for j in kids for leaf in self.leaves(j.child)]
