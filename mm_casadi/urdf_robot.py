"""A whole mobile manipulator from one URDF: platform (wheels, merged body), arm chain, locked joints, limits.

A URDF cannot say which rolling constraints hold, so the platform class is declared
(``platform="unicycle"``) with the names of its wheel joints. The rest comes from the file:

- **wheels**: radius from the wheel link's collision (else visual) cylinder, half track ``b`` and
  the axle from the wheel joints' origins, mass and full inertia from the wheel links. ``φ_R,
  φ_L`` and the torques are the joints' *as the file declares them*: a mirrored axis (the left
  wheel's pointing along ``−y``) gives that wheel a sign of ``−1``, so the same joint value rolls
  it backwards and ``u`` stays the torque on the file's joint.
- **platform body**: every link rigidly attached to ``base_link`` — chassis, covers, sensors,
  the casters (locked, see below), locked torso and head, the arm's mount — merged by the
  parallel-axis theorem; its mass centre gives ``d`` (ahead of the axle) and its vertical
  inertia ``I_p``. A mass centre off the centre line by more than :data:`LATERAL_TOLERANCE` is
  refused: the differential-drive model has no lateral offset.
- **casters** (``casters=``, default: every moving joint with "caster" in its name) are locked
  at 0 and merged as rigid masses: the kinetic energy of their swivel and spin is neglected;
  :attr:`UrdfPlatform.neglected` states those inertias about the casters' axes.
- **arm**: the chain from ``base_link`` to ``tip_link``; its locked joints (a torso lift) are
  fixed ones, the rigid part before its first moving joint belongs to the platform body.
- **frames**: the platform frame has the base link's axes, its origin at the platform's mass
  centre on the centre line at the wheel-axle height; the arm's outputs in the platform frame
  (``PlatformPoint``, joint outputs) are measured there.
- **limits**: the wheel and arm joints' ``effort`` and ``velocity`` become the robot's
  :attr:`~mm_casadi.MobileManipulator.actuator_limits` and ``velocity_limits``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arms.inertial import Inertial
from .arms.serial import SerialArm
from .arms.urdf import UrdfTree
from .errors import ModelError
from .model import MobileManipulator, build_model
from .platforms import UnicyclePlatform

__all__ = ["robot_from_urdf", "platform_from_urdf", "UrdfPlatform", "LATERAL_TOLERANCE"]

#: Largest lateral offset of the platform's mass centre from the centre line the import accepts [m].
LATERAL_TOLERANCE = 1e-3
#: Tolerance of the wheel geometry checks (common axis, symmetric inertia) [m, kg m^2].
_GEOMETRY_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class UrdfPlatform:
    """A platform read from a URDF, and where its arm's chain starts.

    Attributes
    ----------
    platform : Platform
        The declared platform class with the file's parameters.
    tree : UrdfTree
        The parsed file with its locked joints (the casters' added).
    base_link, arm_base : str
        The platform's link, and the link the arm's first moving joint hangs from.
    mount_xyz, mount_R : numpy.ndarray
        Pose of ``arm_base`` in the platform frame [m], rotation matrix.
    body : Inertial
        The merged platform body in the platform frame (wheels excluded).
    wheel_joints, caster_joints : tuple of str
    neglected : dict
        ``{caster joint: inertia about its axis}`` [kg m^2] of what each caster joint moves:
        the kinetic energy the rigid-caster model leaves out.
    """

    platform: object
    tree: UrdfTree
    base_link: str
    arm_base: str
    mount_xyz: np.ndarray
    mount_R: np.ndarray
    body: Inertial
    wheel_joints: tuple
    caster_joints: tuple
    neglected: dict


def _cylinder_radius(link):
    for group in (link.collisions, link.visuals):
        for element in group or ():
            cylinder = getattr(element.geometry, "cylinder", None) if element.geometry is not None else None
            if cylinder is not None and cylinder.radius:
                return float(cylinder.radius)
    return None


def _first_moving(tree: UrdfTree, base: str, tip: str):
    path = tree.path(base, tip)
    for joint in path:
        if not tree.is_rigid(joint):
            return joint
    raise ModelError(f"URDF {tree.name!r}: no moving joint between {base!r} and {tip!r}")


def platform_from_urdf(source, platform: str = "unicycle", wheels=None, tip_link: str | None = None,
                       base_link: str | None = None, locked=None, casters=None,
                       **platform_overrides) -> UrdfPlatform:
    """The platform of a whole mobile manipulator's URDF (see the module's notes).

    Parameters
    ----------
    source : str or path
        URDF file path or XML text.
    platform : {"unicycle"}
        The platform class (a differential drive of class (2, 0)).
    wheels : (str, str)
        The right and the left wheel joints (``continuous``).
    tip_link : str
        The arm's tool link (the platform body stops at the arm's first moving joint).
    base_link : str, optional
        The platform's link (default: the root link).
    locked : dict, optional
        ``{joint: value}`` [rad or m] held fixed (torso, head, gripper; mimic joints follow).
    casters : sequence of str, optional
        Passive caster joints, locked at 0 and merged (default: moving joints named "caster").
    **platform_overrides
        Platform parameters that replace the file's (e.g. ``r=`` when the wheel link has no
        cylinder).

    Raises
    ------
    ModelError
        Naming the joint: an unknown platform class, a wheel that is not a continuous joint
        on the base, wheels not on one axis, a wheel whose mass centre is off its axis, a
        radius the file does not give, a mass centre off the centre line, or an unlocked branch.
    """
    if platform != "unicycle":
        raise ModelError(f"robot_from_urdf: platform {platform!r} is not supported from a URDF yet "
                         "(supported: 'unicycle'); build it in Python and use SerialArm.from_urdf for the arm")
    if wheels is None or len(wheels) != 2:
        raise ModelError(f"robot_from_urdf: platform 'unicycle' needs wheels=(right joint, left joint), got {wheels!r}")
    if tip_link is None:
        raise ModelError("robot_from_urdf: pass tip_link= (the arm's tool link)")
    probe = UrdfTree(source)
    if casters is None:
        casters = tuple(name for name in probe.moving_joint_names if "caster" in name.lower())
    caster_lock = {name: 0.0 for name in casters if name not in (locked or {})}
    for name in caster_lock:
        if name not in probe.joints:
            raise ModelError(f"URDF {probe.name!r}: caster joint {name!r} not found")
    tree = UrdfTree(source, {**caster_lock, **dict(locked or {})})
    base = base_link or tree.root
    if base not in tree.links:
        raise ModelError(f"URDF {tree.name!r}: base_link {base!r} not found (links: {sorted(tree.links)})")

    wheel_frames = []
    for name in wheels:
        joint = tree.joints.get(name)
        if joint is None:
            raise ModelError(f"URDF {tree.name!r}: wheel joint {name!r} not found (joints: {sorted(tree.joints)})")
        if joint.type != "continuous":
            raise ModelError(f"URDF {tree.name!r}: wheel joint {name!r} is {joint.type}, not a continuous joint")
        if name in tree.locked:
            raise ModelError(f"URDF {tree.name!r}: wheel joint {name!r} cannot be locked")
        xyz, R = tree.placement(base, joint.child, through={name})  # the wheel frame at zero angle
        wheel_frames.append((joint, xyz, R, R @ tree.axis_of(joint)))
    (right, p_R, R_R, a_R), (left, p_L, R_L, a_L) = wheel_frames
    for joint, _, _, axis in wheel_frames:
        if abs(abs(axis[1]) - 1.0) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: wheel joint {joint.name!r} turns about {np.round(axis, 6)} "
                             f"in {base!r}'s frame, not about its y axis: wheels of a unicycle share one axis")
    if abs(p_R[0] - p_L[0]) > _GEOMETRY_TOLERANCE or abs(p_R[2] - p_L[2]) > _GEOMETRY_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: wheels {right.name!r} at {np.round(p_R, 6)} and {left.name!r} at "
                         f"{np.round(p_L, 6)} are not on one axis (x and z differ): not a unicycle")
    if not p_R[1] < p_L[1]:
        raise ModelError(f"URDF {tree.name!r}: wheels=({right.name!r}, {left.name!r}) must be (right, left): "
                         f"{right.name!r} is at y = {p_R[1]:g} m, {left.name!r} at y = {p_L[1]:g} m")
    signs = tuple(float(np.sign(axis[1])) for _, _, _, axis in wheel_frames)

    wheel_inertials, radii = [], []
    for joint, _, R, _ in wheel_frames:
        inertial = tree.lumped(joint.child, context=f" (the wheel of {joint.name!r})")
        spin = tree.axis_of(joint)
        offset = inertial.com - spin * np.dot(inertial.com, spin)
        if np.linalg.norm(offset) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: the mass centre of wheel {joint.name!r} is "
                             f"{np.linalg.norm(offset):.3g} m off its axis")
        wheel_inertials.append((inertial.mass, R @ inertial.inertia @ R.T))  # platform-aligned axes
        radii.append(_cylinder_radius(tree.links[joint.child]))
    if "r" not in platform_overrides:
        if any(r is None for r in radii) or abs(radii[0] - radii[1]) > _GEOMETRY_TOLERANCE:
            named = ", ".join(f"{j.name!r}: {r}" for (j, *_), r in zip(wheel_frames, radii))
            raise ModelError(f"URDF {tree.name!r}: wheel radii from the wheel links' cylinders are {named}: "
                             "pass r= (one radius for both wheels)")
    if abs(wheel_inertials[0][0] - wheel_inertials[1][0]) > _GEOMETRY_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: wheels {right.name!r} and {left.name!r} have different masses "
                         f"({wheel_inertials[0][0]:g}, {wheel_inertials[1][0]:g} kg): the unicycle takes one")

    first = _first_moving(tree, base, tip_link)
    arm_base = first.parent
    skip = frozenset({right.name, left.name, first.name})
    body = tree.lumped(base, skip, context=f" (on the platform {base!r})")
    axle = 0.5 * (p_R + p_L)
    if abs(body.com[1] - axle[1]) > LATERAL_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: the platform's mass centre is {body.com[1] - axle[1]:.4g} m off "
                         f"the centre line between the wheels (tolerance {LATERAL_TOLERANCE:g} m): the "
                         "differential-drive model has no lateral offset; move the mass or lock the branch that "
                         "carries it differently")
    origin = np.array([body.com[0], axle[1], axle[2]])  # platform frame in the base link's frame
    in_platform = body.moved(-origin, np.eye(3))
    arm_xyz, arm_R = tree.placement(base, arm_base)
    neglected = {}
    for name in casters:
        joint = tree.joints[name]
        part = tree.lumped(joint.child, context=f" (the caster {name!r})")
        axis = tree.axis_of(joint)
        c = part.com  # the joint's frame is the child link's: the axis passes through its origin
        about_origin = part.inertia + part.mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        neglected[name] = float(axis @ about_origin @ axis)
    parameters = dict(b=float(0.5 * (p_L[1] - p_R[1])), r=radii[0], m_p=in_platform.mass,
                      I_p=float(in_platform.inertia[2, 2]), m_w=wheel_inertials[0][0],
                      I_w=float(wheel_inertials[0][1][1, 1]), I_wd=float(wheel_inertials[0][1][0, 0]),
                      d=float(body.com[0] - axle[0]), wheel_signs=signs,
                      wheel_inertia=(wheel_inertials[0][1], wheel_inertials[1][1]),
                      effort_limits=tuple(tree.limit_of(j, "effort") for j in (right, left)),
                      velocity_limits=tuple(tree.limit_of(j, "velocity") for j in (right, left)))
    parameters.update(platform_overrides)
    try:
        built = UnicyclePlatform(**parameters)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"URDF {tree.name!r}: platform 'unicycle': {exc}") from None
    return UrdfPlatform(built, tree, base, arm_base, arm_xyz - origin, arm_R, in_platform,
                        (right.name, left.name), tuple(casters), neglected)


def robot_from_urdf(source, platform: str = "unicycle", wheels=None, tip_link: str | None = None,
                    base_link: str | None = None, locked=None, name: str | None = None, casters=None,
                    gravity: float = 9.81, **platform_overrides) -> MobileManipulator:
    """A whole mobile manipulator from one URDF: the declared platform class, its wheels, the arm.

    See :func:`platform_from_urdf` for the platform (and the module's notes for what is merged
    and neglected); the arm is :meth:`SerialArm.from_urdf` on the chain from the platform's
    rigid part to ``tip_link``, with the same ``locked`` joints.

    Parameters
    ----------
    source : str or path
        URDF file path or XML text.
    platform : {"unicycle"}
        The platform class (a URDF cannot say which rolling constraints hold).
    wheels : (str, str)
        The right and the left wheel joints (``continuous``).
    tip_link : str
        The arm's tool link.
    base_link : str, optional
        The platform's link (default: the root link).
    locked : dict, optional
        ``{joint: value}`` [rad or m] held fixed (torso, head, gripper; mimic joints follow).
    name : str, optional
        The model's name, a C identifier (default: the URDF's robot name).
    casters : sequence of str, optional
        Passive caster joints, locked at 0 and merged (default: moving joints named "caster").
    gravity : float
        [m/s^2].
    **platform_overrides
        Platform parameters that replace the file's (e.g. ``r=``).

    Returns
    -------
    MobileManipulator
        Inputs ``u = (τ_R, τ_L, arm joints)`` on the wheel and arm joints as the file declares
        them; ``actuator_limits`` from their ``effort``.

    Raises
    ------
    ModelError
        As :func:`platform_from_urdf`; a wheel whose inertia is not symmetric about its spin axis
        (the model's invariant-coordinate check), named by its joint.
    """
    part = platform_from_urdf(source, platform, wheels, tip_link, base_link, locked, casters,
                              **platform_overrides)
    joints, tool_xyz, tool_R, _ = SerialArm._chain(part.tree, part.arm_base, tip_link)
    arm = SerialArm(tuple(joints), tool_xyz=tool_xyz, tool_R=tool_R, mount_xyz=part.mount_xyz,
                    mount_R=part.mount_R)  # the arm base's rigid mass is in the platform body
    model_name = name or "".join(c if c.isalnum() else "_" for c in part.tree.name)
    try:
        return build_model(model_name, part.platform, arm, gravity)
    except ModelError as exc:
        if "invariant" in str(exc):
            for k, coordinate in enumerate(("phi_R", "phi_L")):
                if repr(coordinate) in str(exc):
                    raise ModelError(f"URDF {part.tree.name!r}: the inertia of wheel {part.wheel_joints[k]!r} is "
                                     "not symmetric about its spin axis: the dynamics depend on the wheel angle "
                                     f"({exc})") from None
        raise

