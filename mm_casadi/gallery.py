"""Presets beyond the paper: one robot per platform class and arm route, each with a task of its own.

Every robot here is a description only (platform, arm, outputs, task), written once as a
packaged scenario file (``mm_casadi/data/<name>.toml``, linked from ``examples/``) that these
functions load: nothing outside it was edited to make it work. ``notebooks/robot_gallery.ipynb``
runs them all.
"""
from __future__ import annotations

from importlib import resources

import casadi as ca
import numpy as np

from .arms import SerialArm
from .bodies import rotation_matrix
from .control import DecouplingController
from .model import build_model
from .outputs import JointCoordinates, OutputSpec, PlatformPoint, ToolOrientation, WorldPoint, output_map
from .parameters import RobotParameters
from .platforms import UnicyclePlatform
from .trajectories import DesiredTrajectory
from .urdf_robot import robot_from_urdf
from .scenario import Scenario
from .scenario_file.files import load_scenario

__all__ = ["rrr_dh_rows", "rrr_unicycle_scenario", "urdf_offset_scenario", "omni_scenario",
           "gallery_scenarios", "preset_file", "RTR_URDF", "GALLERY_URDFS", "six_axis_scenario",
           "seven_axis_scenario", "mobile_manipulator_scenario", "urdf_task_scenario", "full_pose_spec"]

#: The paper's RTR arm as a URDF file shipped with the package (``paper.rtr_urdf()`` writes it).
RTR_URDF = resources.files("mm_casadi") / "data" / "rtr_arm.urdf"

#: Vendor-style URDFs written for the package (fixed joints, grippers with a mimic finger,
#: ``package://`` meshes, ``<transmission>`` and ``<gazebo>`` blocks, effort and velocity limits).
GALLERY_URDFS = {name: resources.files("mm_casadi") / "data" / f"{name}.urdf"
                 for name in ("six_axis_arm", "seven_axis_arm", "mobile_manipulator")}


def rrr_dh_rows() -> list:
    """A 3-DOF anthropomorphic (elbow) arm as standard DH rows: a 0.25 m column (base yaw q1),
    a 0.30 m upper arm (shoulder q2) and a 0.25 m forearm (elbow q3), uniform links."""
    rod = lambda m, L: (0.0, m * L**2 / 12, m * L**2 / 12)  # noqa: E731 (about x, the rod's axis)
    return [
        dict(name="q1", type="revolute", d=0.25, alpha=np.pi / 2, mass=1.5, com=(0, -0.125, 0),
             inertia=(1.5 * 0.25**2 / 12, 0.002, 1.5 * 0.25**2 / 12)),
        dict(name="q2", type="revolute", a=0.30, mass=1.0, com=(-0.15, 0, 0), inertia=rod(1.0, 0.30)),
        dict(name="q3", type="revolute", a=0.25, mass=0.6, com=(-0.125, 0, 0), inertia=rod(0.6, 0.25)),
    ]


def preset_file(name: str):
    """The packaged scenario file of the preset ``name`` (``mm_casadi/data/<name>.toml``; the
    ``examples/`` files link to them): the one description of each gallery robot and task."""
    return resources.files("mm_casadi") / "data" / f"{name}.toml"


def _preset(name: str, **overrides) -> Scenario:
    """The scenario of a packaged preset file, with ``overrides`` by key path (None: the file's)."""
    given = {k: (list(v) if isinstance(v, (tuple, list, np.ndarray)) else v) for k, v in overrides.items()
             if v is not None}
    return load_scenario(preset_file(name), given).scenario


def rrr_unicycle_scenario(Kp=None, Kd=None, t_final=None) -> Scenario:
    """An elbow arm from DH rows (:func:`rrr_dh_rows`) on the paper's unicycle, mounted at
    (0.15, 0, 0.1) m (``mm_casadi/data/rrr_unicycle.toml``).

    The platform drives forward along a gentle S while the tool, ahead of the wheel axle, waves
    sideways and up and down in the platform frame. Critically damped gains by default
    (``Kp = 25``, ``Kd = 10``, 8 s); arguments replace the file's values.
    """
    return _preset("rrr_unicycle", **{"controller.Kp": Kp, "controller.Kd": Kd, "run.t_final": t_final})


def urdf_offset_scenario(Kp=None, Kd=None, d=None, t_final=None) -> Scenario:
    """The paper's RTR arm read from its URDF (:data:`RTR_URDF`), on a differential drive whose
    mass centre is ``d`` (0.1 m) ahead of the wheel axle: the singular line is the axle,
    ``x_p + d = 0`` (``mm_casadi/data/urdf_offset.toml``).

    The end-effector follows a curved floor path while the arm sweeps it sideways; gains
    ``Kp = (100, 100, 64, 64, 64)``, ``Kd = (20, 20, 16, 16, 16)``, 8 s unless given.
    """
    return _preset("urdf_offset", **{"controller.Kp": Kp, "controller.Kd": Kd, "platform.d": d,
                                     "run.t_final": t_final})


def omni_scenario(Kp=None, Kd=None, t_final=None) -> Scenario:
    """The paper's RTR arm on a three-wheel omnidirectional platform (class (3, 0))
    (``mm_casadi/data/omni.toml``).

    Three platform inputs, so ``y1 = (X, Y, θ)``: the tool's world position and the heading.
    ``det Φ_m ≡ 1`` and no zero dynamics remain: the platform circles while turning on itself
    (``Kp = 36``, ``Kd = 12``, 8 s unless given).
    """
    return _preset("omni", **{"controller.Kp": Kp, "controller.Kd": Kd, "run.t_final": t_final})


def urdf_task_scenario(robot, q0, spec: OutputSpec, Kp=25.0, Kd=10.0, t_final: float = 4.0,
                       speed: float = 0.15, wave: float = 0.03) -> Scenario:
    """A task around the start ``q0`` for any robot: the tool's world (X, Y) starts 3 cm off and
    moves forward at ``speed`` [m/s] along a gentle S; every other ``y2`` entry starts on its value
    at ``q0`` and waves by ``wave`` (m or rad) at its own frequency. An orientation-error output
    (``ToolOrientation(representation="error")``) follows ``R_d(t) = R(q0) Rz(a(t)) Ry(b(t))``
    with ``a = 0.04 + wave sin 0.9t``, ``b = −0.03 + wave sin 1.2t`` [rad]: it starts 0.05 rad off
    the start's orientation. Critically damped by default."""
    outputs = output_map(robot, spec)
    y0 = np.asarray(outputs.functions["y"](q0)).ravel()
    t = ca.SX.sym("t")
    if len(outputs.references) > 1:
        raise ValueError(f"urdf_task_scenario: one orientation-error output at most, {spec.name!r} has "
                         f"{len(outputs.references)}")
    orientation_rows = {r + i for r, _ in outputs.references for i in range(3)}
    entries = [y0[0] - 0.03 + speed * t, y0[1] + 0.02 + 0.05 * ca.sin(0.5 * t)]
    entries += [y0[k] + wave * ca.sin((0.7 + 0.3 * k) * t) for k in range(2, outputs.ny) if k not in orientation_rows]
    orientation, row = None, None
    if outputs.references:
        row, R = outputs.references[0]
        R0 = ca.DM(np.asarray(ca.Function("R0", [robot.q], [R])(q0)))
        turn = ((("z", 0.04 + wave * ca.sin(0.9 * t)), ("y", -0.03 + wave * ca.sin(1.2 * t))))
        orientation = ca.mtimes(R0, rotation_matrix(turn))
    trajectory = DesiredTrajectory(t, ca.vertcat(*entries), f"{robot.name}_desired", orientation, row)
    return Scenario(robot, DecouplingController(robot, outputs, Kp, Kd), trajectory, np.asarray(q0, float),
                    np.zeros(robot.nz), float(t_final))


def _arm_on_unicycle(name, path, tip, locked, mount):
    P = RobotParameters()
    platform = UnicyclePlatform(b=P.b, r=P.r, m_p=P.m_p, I_p=P.I_p, m_w=P.m_w, I_w=P.I_w, I_wd=P.I_wd)
    arm = SerialArm.from_urdf(str(path), tip_link=tip, locked=locked, mount=mount)
    return build_model(name, platform, arm, P.g)


def six_axis_scenario(**task) -> Scenario:
    """The gallery's 6-joint arm (``six_axis_arm.urdf``, gripper locked half open) on the paper's
    unicycle, mounted 0.15 m ahead of the mass centre, tracking the tool's full pose: y1 the tool's
    world (X, Y), y2 its position in the platform frame [m] and its orientation error
    ``e = Log(R_dᵀ R)`` [rad] (:func:`full_pose_spec`): six outputs for six joints."""
    robot = _arm_on_unicycle("six_axis_unicycle", GALLERY_URDFS["six_axis_arm"], "gripper_tcp",
                             {"finger_left_joint": 0.02}, (0.15, 0.0, 0.2))
    q0 = np.r_[np.zeros(5), 0.53, -0.78, 1.44, -2.22, -0.67, -0.13]  # arm margin 0.65 m with the full pose
    return urdf_task_scenario(robot, q0, full_pose_spec("six_axis_task"), **task)


def full_pose_spec(name: str, free_joints=()) -> OutputSpec:
    """The full-pose output choice of the gallery's arms: y1 the tool's world (X, Y); y2 its
    position in the platform frame [m], its orientation error ``Log(R_dᵀ R)`` [rad] (free of
    representation singularities near ``R_d``), then ``free_joints`` [rad]: a 7-joint arm needs a
    seventh output the pose does not fix. On the gallery's 7-joint arms that is ``arm_3_joint``,
    the upper-arm rotation (a spherical shoulder and wrist: the pose fixes the elbow flexion
    ``arm_4_joint``, which as an output is structurally singular)."""
    y2 = (PlatformPoint("tool"), ToolOrientation(representation="error"))
    return OutputSpec(name, (WorldPoint("tool", axes="XY"),), y2 + ((JointCoordinates(tuple(free_joints)),)
                                                                    if free_joints else ()))


def seven_axis_scenario(**task) -> Scenario:
    """The gallery's 7-joint arm (``seven_axis_arm.urdf``, hand locked) on the paper's unicycle,
    tracking the hand TCP's full pose plus ``arm_3_joint`` (the upper-arm rotation, which the pose
    leaves free on this spherical-shoulder arm; :func:`full_pose_spec`)."""
    robot = _arm_on_unicycle("seven_axis_unicycle", GALLERY_URDFS["seven_axis_arm"], "hand_tcp",
                             {"hand_finger_joint1": 0.02}, (0.15, 0.0, 0.2))
    q0 = np.r_[np.zeros(5), SEVEN_AXIS_START]
    return urdf_task_scenario(robot, q0, _seven_axis_spec("seven_axis_task"), **task)


#: The 7-joint arms' start (a sampled best within the limits of the earlier position + yaw/pitch task).
SEVEN_AXIS_START = (1.12, 0.5, 0.25, -1.72, 1.94, 3.03, 1.27)


def _seven_axis_spec(name):
    return full_pose_spec(name, ("arm_3_joint",))


#: The whole robot's locked joints in its gallery scenario: torso lift at 0.15 m, head level, hand half open.
MOBILE_MANIPULATOR_LOCKED = {"torso_lift_joint": 0.15, "head_1_joint": 0.0, "head_2_joint": 0.0,
                             "hand_finger_joint1": 0.02}


def mobile_manipulator_scenario(**task) -> Scenario:
    """The whole mobile manipulator of ``mobile_manipulator.urdf`` from one file
    (:func:`~mm_casadi.robot_from_urdf`: differential base, casters merged, torso, head and hand
    locked), with the seven-joint task of :func:`seven_axis_scenario`."""
    robot = robot_from_urdf(str(GALLERY_URDFS["mobile_manipulator"]), wheels=("wheel_right_joint", "wheel_left_joint"),
                            tip_link="hand_tcp", locked=MOBILE_MANIPULATOR_LOCKED)
    q0 = np.r_[np.zeros(5), SEVEN_AXIS_START]
    return urdf_task_scenario(robot, q0, _seven_axis_spec("mobile_manipulator_task"), **task)


def gallery_scenarios(t_final: float | None = None) -> dict:
    """The gallery's scenarios by name (the paper's first).

    Parameters
    ----------
    t_final : float, optional
        Every scenario's horizon [s] (default: each its own, the paper's 10 s).
    """
    from .paper import paper_scenario

    paper = paper_scenario() if t_final is None else paper_scenario(t_final=t_final)
    return {"paper": paper, "rrr_unicycle": rrr_unicycle_scenario(t_final=t_final),
            "urdf_offset": urdf_offset_scenario(t_final=t_final), "omni": omni_scenario(t_final=t_final)}
