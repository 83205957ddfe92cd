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
from .platforms import CarLikePlatform, OmniPlatform, UnicyclePlatform

__all__ = ["robot_from_urdf", "platform_from_urdf", "UrdfPlatform", "LATERAL_TOLERANCE", "URDF_PLATFORMS"]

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


class _Wheel:
    """A declared wheel joint: its joint, the wheel frame in the base link's frame at zero angle
    (``xyz``, ``R``), its spin axis there, its lumped inertial and its link's cylinder radius."""

    def __init__(self, tree: UrdfTree, base: str, name: str, role: str = "wheel", through=()):
        joint = tree.joints.get(name)
        if joint is None:
            raise ModelError(f"URDF {tree.name!r}: {role} joint {name!r} not found (joints: {sorted(tree.joints)})")
        if joint.type != "continuous":
            raise ModelError(f"URDF {tree.name!r}: {role} joint {name!r} is {joint.type}, not a continuous joint")
        if name in tree.locked:
            raise ModelError(f"URDF {tree.name!r}: {role} joint {name!r} cannot be locked")
        self.joint, self.name = joint, name
        self.xyz, self.R = tree.placement(base, joint.child, through={name, *through})
        self.axis = self.R @ tree.axis_of(joint)
        self.inertial = tree.lumped(joint.child, context=f" (the {role} of {name!r})")
        spin = tree.axis_of(joint)
        offset = self.inertial.com - spin * np.dot(self.inertial.com, spin)
        if np.linalg.norm(offset) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: the mass centre of {role} {name!r} is "
                             f"{np.linalg.norm(offset):.3g} m off its axis")
        self.radius = _cylinder_radius(tree.links[joint.child])
        self.effort, self.velocity = tree.limit_of(joint, "effort"), tree.limit_of(joint, "velocity")

    def inertia_in(self, R_frame: np.ndarray) -> np.ndarray:
        """The wheel's inertia about its centre in the axes ``R_frame`` (given in the base link's frame)."""
        return R_frame.T @ self.R @ self.inertial.inertia @ self.R.T @ R_frame


def _one_radius(tree, wheels, overrides, key="r"):
    """The common radius of ``wheels`` from their cylinders (or ``overrides[key]``)."""
    if key in overrides:
        return overrides[key]
    radii = [w.radius for w in wheels]
    if any(r is None for r in radii) or max(radii) - min(radii) > _GEOMETRY_TOLERANCE:
        named = ", ".join(f"{w.name!r}: {r}" for w, r in zip(wheels, radii))
        raise ModelError(f"URDF {tree.name!r}: wheel radii from the wheel links' cylinders are {named}: "
                         f"pass {key}= (one radius for these wheels)")
    return radii[0]


def _one_mass(tree, wheels, what="the platform takes one"):
    masses = [w.inertial.mass for w in wheels]
    if max(masses) - min(masses) > _GEOMETRY_TOLERANCE:
        named = ", ".join(f"{w.name!r} {m:g} kg" for w, m in zip(wheels, masses))
        raise ModelError(f"URDF {tree.name!r}: wheels of different masses ({named}): {what}")
    return masses[0]


def _one_inertia(tree, wheels, tensors, spin: int, kind: str, axes: str) -> np.ndarray:
    """The common inertia of ``wheels`` (``tensors`` about their centres in axes where the spin axis
    is axis ``spin``): refused unless diagonal there, symmetric about the spin axis and equal."""
    other = [k for k in range(3) if k != spin]
    for w, I in zip(wheels, tensors):
        if abs(I[other[0], other[0]] - I[other[1], other[1]]) > _GEOMETRY_TOLERANCE \
                or np.abs(I - np.diag(np.diag(I))).max() > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: the inertia of {kind} wheel {w.name!r} is not symmetric about its "
                             f"spin axis (in {axes}: {np.round(I, 9).tolist()} kg m^2)")
        if np.abs(I - tensors[0]).max() > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: {kind} wheels {wheels[0].name!r} and {w.name!r} have different "
                             f"inertias: the {kind} class takes one{' per axle' if kind == 'car' else ''}")
    return tensors[0]


def _centred(tree, body_com, origin, R_frame, model):
    """Refuse a merged mass centre off the platform frame's origin in the plane (above
    :data:`LATERAL_TOLERANCE`): ``model`` has its mass centre there."""
    offset = (R_frame.T @ (body_com - origin))[:2]
    if np.linalg.norm(offset) > LATERAL_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: the platform's mass centre is {np.round(offset, 4)} m off "
                         f"{model} (tolerance {LATERAL_TOLERANCE:g} m): the model has no such offset; move the "
                         "mass or lock the branch that carries it differently")


def _unicycle(tree, base, wheels, steering, body, overrides):
    """Differential drive (2, 0): wheels (right, left) on one axis along the base's y."""
    right, left = wheels
    for w in wheels:
        if abs(abs(w.axis[1]) - 1.0) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: wheel joint {w.name!r} turns about {np.round(w.axis, 6)} "
                             f"in {base!r}'s frame, not about its y axis: wheels of a unicycle share one axis")
    p_R, p_L = right.xyz, left.xyz
    if abs(p_R[0] - p_L[0]) > _GEOMETRY_TOLERANCE or abs(p_R[2] - p_L[2]) > _GEOMETRY_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: wheels {right.name!r} at {np.round(p_R, 6)} and {left.name!r} at "
                         f"{np.round(p_L, 6)} are not on one axis (x and z differ): not a unicycle")
    if not p_R[1] < p_L[1]:
        raise ModelError(f"URDF {tree.name!r}: wheels=({right.name!r}, {left.name!r}) must be (right, left): "
                         f"{right.name!r} is at y = {p_R[1]:g} m, {left.name!r} at y = {p_L[1]:g} m")
    r = _one_radius(tree, wheels, overrides)
    m_w = _one_mass(tree, wheels, "the unicycle takes one")
    axle = 0.5 * (p_R + p_L)
    if abs(body.com[1] - axle[1]) > LATERAL_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: the platform's mass centre is {body.com[1] - axle[1]:.4g} m off "
                         f"the centre line between the wheels (tolerance {LATERAL_TOLERANCE:g} m): the "
                         "differential-drive model has no lateral offset; move the mass or lock the branch that "
                         "carries it differently")
    origin, R_frame = np.array([body.com[0], axle[1], axle[2]]), np.eye(3)
    inertias = [w.inertia_in(R_frame) for w in wheels]  # platform-aligned axes
    in_platform = body.moved(-origin, R_frame)
    parameters = dict(b=float(0.5 * (p_L[1] - p_R[1])), r=r, m_p=in_platform.mass,
                      I_p=float(in_platform.inertia[2, 2]), m_w=m_w, I_w=float(inertias[0][1, 1]),
                      I_wd=float(inertias[0][0, 0]), d=float(body.com[0] - axle[0]),
                      wheel_signs=tuple(float(np.sign(w.axis[1])) for w in wheels), wheel_inertia=tuple(inertias),
                      effort_limits=tuple(w.effort for w in wheels), velocity_limits=tuple(w.velocity for w in wheels))
    return UnicyclePlatform, parameters, origin, R_frame


def _omni(tree, base, wheels, steering, body, overrides):
    """Three Swedish wheels (3, 0), in the order given counter-clockwise at 120° about their centre,
    each turning about its inward radial axis: :class:`OmniPlatform`. The platform frame's x axis
    is at −90° from the first wheel (the class puts wheel 1 on its +y axis)."""
    P = np.array([w.xyz for w in wheels])
    if np.ptp(P[:, 2]) > _GEOMETRY_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: omni wheels {', '.join(repr(w.name) for w in wheels)} are at heights "
                         f"{np.round(P[:, 2], 6)} m: the omni class has them in one plane")
    centre = P.mean(axis=0)
    radial = P[:, :2] - centre[:2]
    R_w = np.linalg.norm(radial, axis=1)
    angles = np.arctan2(radial[:, 1], radial[:, 0])
    psi = angles[0] - np.pi / 2
    for k, w in enumerate(wheels):
        expected = psi + np.pi / 2 + 2 * np.pi * k / 3
        off = (angles[k] - expected + np.pi) % (2 * np.pi) - np.pi
        if abs(R_w[k] - R_w[0]) > _GEOMETRY_TOLERANCE or abs(off) * R_w[0] > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: omni wheel {w.name!r} is at {R_w[k]:.6g} m, "
                             f"{np.degrees(angles[k]):.4g}° about the wheels' centre; the omni class needs the wheels "
                             f"in the order given counter-clockwise at 120° on one circle ({R_w[0]:.6g} m, "
                             f"{np.degrees(expected):.4g}° here)")
    for k, w in enumerate(wheels):
        inward = -np.r_[radial[k] / R_w[k], 0.0]
        if np.linalg.norm(w.axis - inward) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: omni wheel joint {w.name!r} turns about {np.round(w.axis, 6)} in "
                             f"{base!r}'s frame, not about its inward radial axis {np.round(inward, 6)} (the omni "
                             "class's φ_i and τ_i; a mirrored axis is not supported for this class)")
    origin = np.array([centre[0], centre[1], centre[2]])
    R_frame = _rot_z(psi)
    _centred(tree, body.com, origin, R_frame, "the centre of the omni wheels")
    m_w = _one_mass(tree, wheels, "the omni class takes one")
    r = _one_radius(tree, wheels, overrides)
    I0 = _one_inertia(tree, wheels, [w.inertia_in(R_frame @ _rot_z(np.pi / 2 + 2 * np.pi * k / 3 + np.pi))
                                     for k, w in enumerate(wheels)], 0, "omni", "its axes")  # spin about x (inward)
    in_platform = body.moved(-R_frame.T @ origin, R_frame.T)
    parameters = dict(R_w=float(R_w[0]), r=r, m_p=in_platform.mass, I_p=float(in_platform.inertia[2, 2]), m_w=m_w,
                      I_w=float(I0[0, 0]), I_wd=float(I0[1, 1]),
                      effort_limits=tuple(w.effort for w in wheels), velocity_limits=tuple(w.velocity for w in wheels))
    return OmniPlatform, parameters, origin, R_frame


def _car_like(tree, base, wheels, steering, body, overrides):
    """Car (1, 1): rear wheels (right, left) on one axle, front wheels (right, left) on knuckles
    whose steering joints turn about the vertical through the wheel centres; every wheel turning
    about the base's +y at zero steering: :class:`CarLikePlatform`. The platform frame is at the
    rear-axle midpoint with the base link's axes."""
    rear_right, rear_left, front_right, front_left = wheels
    for joint, wheel in zip(steering, (front_right, front_left)):
        xyz, _ = tree.placement(base, joint.child, through={joint.name})
        if np.linalg.norm((wheel.xyz - xyz)[:2]) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: steering joint {joint.name!r} turns about a vertical "
                             f"{np.linalg.norm((wheel.xyz - xyz)[:2]):.3g} m from the centre of wheel {wheel.name!r}: "
                             "the car-like class steers each front wheel about its centre")
    for w in wheels:
        if np.linalg.norm(w.axis - np.array([0.0, 1.0, 0.0])) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: car wheel joint {w.name!r} turns about {np.round(w.axis, 6)} in "
                             f"{base!r}'s frame at zero steering, not about its +y axis (the car-like class's φ; "
                             "a mirrored axis is not supported for this class)")
    for (right, left), what in (((rear_right, rear_left), "rear"), ((front_right, front_left), "front")):
        if abs(right.xyz[0] - left.xyz[0]) > _GEOMETRY_TOLERANCE or abs(right.xyz[2] - left.xyz[2]) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: {what} wheels {right.name!r} at {np.round(right.xyz, 6)} and "
                             f"{left.name!r} at {np.round(left.xyz, 6)} are not on one axle (x and z differ)")
        if not right.xyz[1] < left.xyz[1]:
            raise ModelError(f"URDF {tree.name!r}: {what} wheels ({right.name!r}, {left.name!r}) must be (right, left): "
                             f"{right.name!r} is at y = {right.xyz[1]:g} m, {left.name!r} at y = {left.xyz[1]:g} m")
    rear = 0.5 * (rear_right.xyz + rear_left.xyz)
    front = 0.5 * (front_right.xyz + front_left.xyz)
    if abs(front[1] - rear[1]) > _GEOMETRY_TOLERANCE or not front[0] > rear[0]:
        raise ModelError(f"URDF {tree.name!r}: the front axle's midpoint {np.round(front, 6)} is not ahead of the rear "
                         f"axle's {np.round(rear, 6)} on its centre line")
    L = float(front[0] - rear[0])
    knuckles, stops = [], []
    for joint, wheel in zip(steering, (front_right, front_left)):
        xyz, R = tree.placement(base, joint.child, through={joint.name})
        axis = R @ tree.axis_of(joint)
        if np.linalg.norm(axis - np.array([0.0, 0.0, 1.0])) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: steering joint {joint.name!r} turns about {np.round(axis, 6)} in "
                             f"{base!r}'s frame, not about its +z axis")
        knuckle = tree.lumped(joint.child, frozenset({wheel.name}), context=f" (the knuckle of {joint.name!r})")
        com = xyz + R @ knuckle.com
        if np.linalg.norm((com - xyz)[:2]) > _GEOMETRY_TOLERANCE:
            raise ModelError(f"URDF {tree.name!r}: the knuckle of steering joint {joint.name!r} has its mass centre "
                             f"{np.linalg.norm((com - xyz)[:2]):.3g} m off the steering axis")
        knuckles.append((knuckle.mass, float((R @ knuckle.inertia @ R.T)[2, 2])))
        lower, upper = tree.position_limits(joint)
        stops.append((joint, lower, upper, tree.limit_of(joint, "effort"), tree.limit_of(joint, "velocity")))
    if abs(knuckles[0][0] - knuckles[1][0]) > _GEOMETRY_TOLERANCE or abs(knuckles[0][1] - knuckles[1][1]) > _GEOMETRY_TOLERANCE:
        raise ModelError(f"URDF {tree.name!r}: knuckles of {steering[0].name!r} and {steering[1].name!r} differ "
                         f"(mass, yaw inertia {knuckles[0]} and {knuckles[1]}): the car-like class takes one")
    b_f = float(0.5 * (front_left.xyz[1] - front_right.xyz[1]))
    # the virtual β that takes each front wheel to its stop: tan β = L tan β_i / (L ± b_f tan β_i)
    # (the inner wheel turns further); the smaller over both directions and both joints
    betas = []
    for (joint, lower, upper, _, _), sign in zip(stops, (-1.0, 1.0)):  # right, left
        for limit, inner in ((upper, sign > 0), (-lower, sign < 0)):
            if np.isfinite(limit) and limit > 0:
                t = np.tan(min(limit, np.pi / 2 - 1e-9))
                betas.append(float(np.arctan(L * t / (L + b_f * t)) if inner else np.arctan(L * t / (L - b_f * t))
                                   if L > b_f * t else np.pi / 2))
    origin, R_frame = rear, np.eye(3)
    _centred(tree, np.array([rear[0], body.com[1], rear[2]]), origin, R_frame, "the centre line")
    in_platform = body.moved(-origin, R_frame)
    inertias = [_one_inertia(tree, group, [w.inertia_in(np.eye(3)) for w in group], 1, "car", f"{base!r}'s axes")
                for group in ((rear_right, rear_left), (front_right, front_left))]  # spin about y
    efforts = [w.effort for w in (rear_right, rear_left)]
    parameters = dict(L=L, b=float(0.5 * (rear_left.xyz[1] - rear_right.xyz[1])), b_f=b_f,
                      r=_one_radius(tree, (rear_right, rear_left), overrides, "r"),
                      r_f=_one_radius(tree, (front_right, front_left), overrides, "r_f"),
                      m_c=in_platform.mass, I_c=float(in_platform.inertia[2, 2]), d_c=float(in_platform.com[0]),
                      m_w=_one_mass(tree, (rear_right, rear_left), "the car-like class takes one per axle"),
                      I_w=float(inertias[0][1, 1]), I_wd=float(inertias[0][0, 0]),
                      m_f=_one_mass(tree, (front_right, front_left), "the car-like class takes one per axle"),
                      I_f=float(inertias[1][1, 1]), I_fd=float(inertias[1][0, 0]),
                      m_k=float(knuckles[0][0]), I_k=float(knuckles[0][1]),
                      effort_limits=(2.0 * min(efforts), stops[0][3] + stops[1][3]),
                      velocity_limits=(min(w.velocity for w in (rear_right, rear_left)), min(stops[0][4], stops[1][4])))
    if betas:
        parameters["beta_max"] = min(betas)
    return CarLikePlatform, parameters, origin, R_frame


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: The platform classes a URDF can be read as: ``(reader, wheel roles, steering roles)``.
_CLASSES = {
    "unicycle": (_unicycle, ("right", "left"), ()),
    "omni": (_omni, ("wheel 1", "wheel 2", "wheel 3"), ()),
    "car_like": (_car_like, ("rear right", "rear left", "front right", "front left"), ("front right", "front left")),
}
#: ``{platform: (wheel roles, steering roles)}``: what ``robot_from_urdf(platform=...)`` takes.
URDF_PLATFORMS = {name: (roles, steering) for name, (_, roles, steering) in _CLASSES.items()}


def platform_from_urdf(source, platform: str = "unicycle", wheels=None, tip_link: str | None = None,
                       base_link: str | None = None, locked=None, casters=None, steering=None,
                       **platform_overrides) -> UrdfPlatform:
    """The platform of a whole mobile manipulator's URDF (see the module's notes).

    Parameters
    ----------
    source : str or path
        URDF file path or XML text.
    platform : {"unicycle", "omni", "car_like"}
        The platform class: a differential drive (2, 0), three Swedish wheels (3, 0), or a
        car (1, 1) with Ackermann front steering.
    wheels : sequence of str
        The wheel joints (``continuous``): ``(right, left)`` for ``"unicycle"``; the three wheels
        counter-clockwise for ``"omni"``; ``(rear right, rear left, front right, front left)``
        for ``"car_like"``.
    tip_link : str
        The arm's tool link (the platform body stops at the arm's first moving joint).
    base_link : str, optional
        The platform's link (default: the root link).
    locked : dict, optional
        ``{joint: value}`` [rad or m] held fixed (torso, head, gripper; mimic joints follow).
    casters : sequence of str, optional
        Passive caster joints, locked at 0 and merged (default: moving joints named "caster").
    steering : (str, str), optional
        ``"car_like"``: the front right and front left steering joints (revolute, vertical).
    **platform_overrides
        Platform parameters that replace the file's (e.g. ``r=`` when the wheel link has no
        cylinder).

    Raises
    ------
    ModelError
        Naming the joint: an unknown platform class, a wheel that is not a continuous joint
        on the base, wheels not where the class has them (one axis; 120° on a circle), a wheel
        axis other than the class's, a wheel whose mass centre is off its axis, a radius the
        file does not give, a mass centre off the platform's reference, or an unlocked branch.
    """
    if platform not in _CLASSES:
        raise ModelError(f"robot_from_urdf: platform {platform!r} is not supported from a URDF "
                         f"(supported: {', '.join(map(repr, _CLASSES))}); build it in Python and use "
                         "SerialArm.from_urdf for the arm")
    reader, roles, steering_roles = _CLASSES[platform]
    if wheels is None or len(wheels) != len(roles):
        raise ModelError(f"robot_from_urdf: platform {platform!r} needs wheels=({', '.join(roles)}) joints, got {wheels!r}")
    if steering_roles and (steering is None or len(steering) != len(steering_roles)):
        raise ModelError(f"robot_from_urdf: platform {platform!r} needs steering=({', '.join(steering_roles)}) "
                         f"joints, got {steering!r}")
    if not steering_roles and steering:
        raise ModelError(f"robot_from_urdf: platform {platform!r} has no steering joints, got steering={steering!r}")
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
    steers = tuple(_steering_joint(tree, base, name, f"{role} steering") for name, role in zip(steering or (), steering_roles))
    parts = tuple(_Wheel(tree, base, name, through=tuple(j.name for j in steers)) for name in wheels)

    first = _first_moving(tree, base, tip_link)
    arm_base = first.parent
    skip = frozenset({*wheels, *(j.name for j in steers), first.name})
    body = tree.lumped(base, skip, context=f" (on the platform {base!r})")
    cls, parameters, origin, R_frame = reader(tree, base, parts, steers, body, platform_overrides)
    in_platform = body.moved(-R_frame.T @ origin, R_frame.T)
    arm_xyz, arm_R = tree.placement(base, arm_base)
    neglected = {}
    for name in casters:
        joint = tree.joints[name]
        part = tree.lumped(joint.child, context=f" (the caster {name!r})")
        axis = tree.axis_of(joint)
        c = part.com  # the joint's frame is the child link's: the axis passes through its origin
        about_origin = part.inertia + part.mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        neglected[name] = float(axis @ about_origin @ axis)
    parameters.update(platform_overrides)
    try:
        built = cls(**parameters)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"URDF {tree.name!r}: platform {platform!r}: {exc}") from None
    return UrdfPlatform(built, tree, base, arm_base, R_frame.T @ (arm_xyz - origin), R_frame.T @ arm_R, in_platform,
                        tuple(wheels), tuple(casters), neglected)


def _steering_joint(tree, base, name, role):
    joint = tree.joints.get(name)
    if joint is None:
        raise ModelError(f"URDF {tree.name!r}: {role} joint {name!r} not found (joints: {sorted(tree.joints)})")
    if joint.type not in ("revolute", "continuous"):
        raise ModelError(f"URDF {tree.name!r}: {role} joint {name!r} is {joint.type}, not a revolute joint")
    if name in tree.locked:
        raise ModelError(f"URDF {tree.name!r}: {role} joint {name!r} cannot be locked")
    return joint


def robot_from_urdf(source, platform: str = "unicycle", wheels=None, tip_link: str | None = None,
                    base_link: str | None = None, locked=None, name: str | None = None, casters=None,
                    gravity: float = 9.81, steering=None, **platform_overrides) -> MobileManipulator:
    """A whole mobile manipulator from one URDF: the declared platform class, its wheels, the arm.

    See :func:`platform_from_urdf` for the platform (and the module's notes for what is merged
    and neglected); the arm is :meth:`SerialArm.from_urdf` on the chain from the platform's
    rigid part to ``tip_link``, with the same ``locked`` joints.

    Parameters
    ----------
    source : str or path
        URDF file path or XML text.
    platform : {"unicycle", "omni", "car_like"}
        The platform class (a URDF cannot say which rolling constraints hold).
    wheels : sequence of str
        The wheel joints (``continuous``), as :func:`platform_from_urdf` orders them.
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
    steering : (str, str), optional
        ``"car_like"``: the front right and front left steering joints.
    **platform_overrides
        Platform parameters that replace the file's (e.g. ``r=``).

    Returns
    -------
    MobileManipulator
        Inputs: the platform class's (``(τ_R, τ_L)`` on the wheel joints as the file declares them;
        the omni's three wheel torques; the car's drive and steering torques), then the arm joints';
        ``actuator_limits`` from the joints' ``effort``.

    Raises
    ------
    ModelError
        As :func:`platform_from_urdf`; a wheel whose inertia is not symmetric about its spin axis
        (the model's invariant-coordinate check), named by its joint.
    """
    part = platform_from_urdf(source, platform, wheels, tip_link, base_link, locked, casters, steering,
                              **platform_overrides)
    joints, tool_xyz, tool_R, _ = SerialArm._chain(part.tree, part.arm_base, tip_link)
    arm = SerialArm(tuple(joints), tool_xyz=tool_xyz, tool_R=tool_R, mount_xyz=part.mount_xyz,
                    mount_R=part.mount_R)  # the arm base's rigid mass is in the platform body
    model_name = name or "".join(c if c.isalnum() else "_" for c in part.tree.name)
    try:
        return build_model(model_name, part.platform, arm, gravity)
    except ModelError as exc:
        if "invariant" in str(exc):
            spins = [c for c in part.platform.coordinate_names if c.startswith("phi")]
            for k, coordinate in enumerate(spins[:len(part.wheel_joints)]):
                if repr(coordinate) in str(exc):
                    raise ModelError(f"URDF {part.tree.name!r}: the inertia of wheel {part.wheel_joints[k]!r} is "
                                     "not symmetric about its spin axis: the dynamics depend on the wheel angle "
                                     f"({exc})") from None
        raise

