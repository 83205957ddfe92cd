"""Presets beyond the paper: one robot per platform class and arm route, each with a task of its own.

Every robot here is a description only (platform, arm, outputs, task): nothing outside it was
edited to make it work. ``notebooks/robot_gallery.ipynb`` runs them all.
"""
from __future__ import annotations

from importlib import resources

import casadi as ca
import numpy as np

from .arms import RTRArm, SerialArm
from .control import DecouplingController
from .model import build_model
from .outputs import Heading, OutputSpec, PlatformPoint, WorldPoint, mazur_outputs, output_map
from .parameters import RobotParameters
from .platforms import OmniPlatform, UnicyclePlatform
from .regularity.ik import start_on_task
from .scenario import Scenario
from .trajectories import DesiredTrajectory

__all__ = ["rrr_dh_rows", "rrr_unicycle_scenario", "urdf_offset_scenario", "omni_scenario",
           "gallery_scenarios", "RTR_URDF"]

#: The paper's RTR arm as a URDF file shipped with the package (``paper.rtr_urdf()`` writes it).
RTR_URDF = resources.files("mm_casadi") / "data" / "rtr_arm.urdf"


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


def _trajectory(name, *entries) -> DesiredTrajectory:
    t = ca.SX.sym("t")
    return DesiredTrajectory(t, ca.vertcat(*[e(t) if callable(e) else e for e in entries]), name)


def rrr_unicycle_scenario(Kp=25.0, Kd=10.0, t_final: float = 8.0) -> Scenario:
    """An elbow arm from DH rows on the paper's unicycle, mounted at (0.15, 0, 0.1) m.

    The platform drives forward along a gentle S while the tool, ahead of the wheel axle, waves
    sideways and up and down in the platform frame. Critically damped gains by default.
    """
    P = RobotParameters()
    platform = UnicyclePlatform(b=P.b, r=P.r, m_p=P.m_p, I_p=P.I_p, m_w=P.m_w, I_w=P.I_w, I_wd=P.I_wd)
    arm = SerialArm.from_dh(rrr_dh_rows(), mount=(0.15, 0.0, 0.1))
    robot = build_model("rrr_unicycle", platform, arm, P.g)
    outputs = mazur_outputs(robot)
    trajectory = _trajectory("rrr_desired", lambda t: 0.55 + 0.4 * t, lambda t: 0.1 + 0.2 * ca.sin(0.5 * t),
                             lambda t: 0.55 + 0.05 * ca.sin(t), lambda t: 0.1 * ca.cos(t),
                             lambda t: 0.35 + 0.1 * ca.sin(2 * t))
    q0 = start_on_task(outputs, trajectory, (-0.05, 0.03, 0.1), seed=(0.2, 0.5, -1.0))
    return Scenario(robot, DecouplingController(robot, outputs, Kp, Kd), trajectory, q0,
                    np.zeros(robot.nz), float(t_final))


def urdf_offset_scenario(Kp=(100, 100, 64, 64, 64), Kd=(20, 20, 16, 16, 16), d: float = 0.1,
                         t_final: float = 8.0) -> Scenario:
    """The paper's RTR arm read from its URDF, on a differential drive whose mass centre is
    ``d`` ahead of the wheel axle: the singular line is the axle, ``x_p + d = 0``.

    The end-effector follows a curved floor path while the arm sweeps it sideways.
    """
    P = RobotParameters()
    platform = UnicyclePlatform(b=P.b, r=P.r, m_p=P.m_p, I_p=P.I_p, m_w=P.m_w, I_w=P.I_w, I_wd=P.I_wd, d=d)
    arm = SerialArm.from_urdf(str(RTR_URDF), mount=(P.a, 0.0, 0.0))
    robot = build_model("rtr_urdf_offset", platform, arm, P.g)
    outputs = mazur_outputs(robot)
    trajectory = _trajectory("urdf_desired", lambda t: 0.45 + 0.8 * t, lambda t: 0.4 * ca.sin(0.4 * t),
                             0.45, lambda t: -0.2 * ca.cos(1.5 * t), lambda t: 0.05 * ca.sin(t))
    q0 = start_on_task(outputs, trajectory, (0.05, -0.1, -0.1), seed=(-0.5, 0.0, -0.8))
    return Scenario(robot, DecouplingController(robot, outputs, Kp, Kd), trajectory, q0,
                    np.zeros(robot.nz), float(t_final))


def omni_scenario(Kp=36.0, Kd=12.0, t_final: float = 8.0) -> Scenario:
    """The paper's RTR arm on a three-wheel omnidirectional platform (class (3, 0)).

    Three platform inputs, so ``y1 = (X, Y, θ)``: the tool's world position and the heading.
    ``det Φ_m ≡ 1`` and no zero dynamics remain: the platform circles while turning on itself.
    """
    P = RobotParameters()
    arm = RTRArm(a=P.a, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3)
    robot = build_model("rtr_omni", OmniPlatform(), arm, P.g)
    spec = OutputSpec("omni", (WorldPoint("tool", axes="XY"), Heading()), (PlatformPoint("tool"),))
    outputs = output_map(robot, spec)
    trajectory = _trajectory("omni_desired", lambda t: 0.6 * ca.cos(0.5 * t), lambda t: 0.6 * ca.sin(0.5 * t),
                             lambda t: 0.8 * t, 0.45, lambda t: 0.1 * ca.sin(t), 0.1)
    q0 = start_on_task(outputs, trajectory, (0.0, 0.0, 0.0), seed=(-0.5, 0.1, -0.8))
    q0[:2] = np.asarray(trajectory(0.0)[0][:2]) - np.array([0.45, 0.0]) + [0.04, -0.03]  # tool near its start
    return Scenario(robot, DecouplingController(robot, outputs, Kp, Kd), trajectory, q0,
                    np.zeros(robot.nz), float(t_final))


def gallery_scenarios() -> dict:
    """The gallery's scenarios by name (the paper's first)."""
    from .paper import paper_scenario

    return {"paper": paper_scenario(), "rrr_unicycle": rrr_unicycle_scenario(),
            "urdf_offset": urdf_offset_scenario(), "omni": omni_scenario()}
