"""The paper's presets (Section 5): its robot, and its scenario (initial state, gains, horizon, desired outputs)."""
from __future__ import annotations

import dataclasses

import numpy as np

from .arms import RTRArm
from .control import DecouplingController
from .margins import RegularityPolicy
from .model import MobileManipulator, build_model
from .parameters import RobotParameters
from .platforms import UnicyclePlatform
from .scenario import Scenario

__all__ = ["PAPER_TORQUE_LIMITS", "paper_robot", "paper_scenario", "rtr_dh_rows", "rtr_urdf"]


#: Actuator limits of the paper preset ``(τ_R, τ_L, τ_1, f_2, τ_3)`` [N m, N m, N m, N, N m] — ours,
#: the paper gives none — above the peaks of its own scenario (K_p = K_d = 100, 10 s, CVODES):
#: |τ_R| 217.6, |τ_L| 190.9, |τ_1| 54.55 N m, |f_2| 18.20 N, |τ_3| 0.530 N m (the start's transient;
#: measured by ``np.abs(simulate(...).u).max(axis=0)``, tests/test_limits.py). :func:`paper_robot`
#: declares them (its ``actuator_limits``), so a controller given no policy refuses torques above them
#: (:meth:`RegularityPolicy.for_robot`): a runaway such as the 2.8e4 N on the prismatic joint of a
#: singular RK4 run stops with a ``torque_limit`` event at 50 N. ``paper_robot(actuator_limits=None)``
#: is the unlimited robot; ``mm_casadi/data/paper.toml`` (``make run``) carries them in ``[policy]``.
PAPER_TORQUE_LIMITS = (300.0, 300.0, 100.0, 50.0, 10.0)


def _actuator_limits(given) -> np.ndarray:
    """``(5,)`` limits [N m, N m, N m, N, N m] of ``given`` (None: all inf)."""
    limits = np.full(5, np.inf) if given is None else np.asarray(given, dtype=float).ravel()
    if limits.shape != (5,) or not np.all(limits > 0):  # NaN fails too
        raise ValueError(f"paper_robot: actuator_limits must be 5 values > 0 (tau_R, tau_L, tau_1, f_2, tau_3; "
                         f"inf: unlimited) or None, got {given!r}")
    return limits


def paper_robot(actuator_limits=PAPER_TORQUE_LIMITS, **overrides) -> MobileManipulator:
    """The paper's robot (Section 5): an RTR arm on a unicycle, named ``rtr_unicycle``.

    Parameters
    ----------
    actuator_limits : sequence of 5 float or None
        ``|u_i|`` limits of ``(τ_R, τ_L, τ_1, f_2, τ_3)`` [N m, N m, N m, N, N m] the robot declares
        (:attr:`MobileManipulator.actuator_limits`; a controller given no policy refuses torques
        above them); default :data:`PAPER_TORQUE_LIMITS`, None: unlimited.
    **overrides
        Any :class:`RobotParameters` field by name, e.g. ``paper_robot(a=0.25, l2=0.35)``;
        a single ``params=RobotParameters(...)`` is accepted too.

    Raises
    ------
    ValueError
        A non-physical parameter value (named in the message).
    TypeError
        An unknown parameter name.
    """
    params = overrides.pop("params", None) or RobotParameters()
    params = params.replace(**overrides) if overrides else params
    P = params
    limits = _actuator_limits(actuator_limits)
    platform = UnicyclePlatform(b=P.b, r=P.r, m_p=P.m_p, I_p=P.I_p, m_w=P.m_w, I_w=P.I_w, I_wd=P.I_wd,
                                effort_limits=tuple(limits[:2]))
    arm = RTRArm(a=P.a, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3,
                 effort_limits=tuple(limits[2:]))
    return build_model("rtr_unicycle", platform, arm, P.g, params)


def rtr_dh_rows(params: RobotParameters | None = None) -> list:
    """The paper's RTR arm as standard DH rows (for :meth:`SerialArm.from_dh`, mount ``(a, 0, 0)``).

    Joint 3's axis is DH ``z2 = −y1`` (α2 = π/2), so a positive θ3 pitches link 3 up, as in
    :class:`RTRArm`. Links are the same uniform rods and column as :class:`RTRArm`'s.
    """
    P = params or RobotParameters()
    return [
        dict(name="theta1", type="revolute", mass=P.m1, com=(0, 0, 0), inertia=(P.I1, P.I1, P.I1)),
        dict(name="theta2", type="prismatic", a=P.l2, alpha=np.pi / 2, mass=P.m2,
             com=(-P.l2 / 2, 0, 0), inertia=(0, P.I2, P.I2)),
        dict(name="theta3", type="revolute", a=P.l3, mass=P.m3, com=(-P.l3 / 2, 0, 0),
             inertia=(0, P.I3, P.I3)),
    ]


def rtr_urdf(params: RobotParameters | None = None) -> str:
    """The paper's RTR arm as URDF text (base link ``base``, tool link ``tool``), for
    :meth:`SerialArm.from_urdf` with mount ``(a, 0, 0)``; ``mm_casadi/data/rtr_arm.urdf`` is its output."""
    P = params or RobotParameters()

    def link(name, mass=0.0, xyz=(0, 0, 0), inertia=(0, 0, 0)):
        ixx, iyy, izz = inertia
        return (f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}"/>\n'
                f'      <mass value="{mass!r}"/>\n      <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" '
                f'iyz="0" izz="{izz!r}"/>\n    </inertial>\n  </link>\n')

    def joint(name, kind, parent, child, xyz, axis=None, limits=None):
        text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
                f'    <child link="{child}"/>\n    <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="0 0 0"/>\n')
        if axis:
            text += f'    <axis xyz="{axis}"/>\n'
        if limits:
            text += f'    <limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="100" velocity="10"/>\n'
        return text + "  </joint>\n"

    return ('<?xml version="1.0"?>\n<robot name="rtr_arm">\n'
            + link("base") + link("link1", P.m1, inertia=(P.I1, P.I1, P.I1))
            + link("link2", P.m2, (P.l2 / 2, 0.0, 0.0), (0.0, P.I2, P.I2))
            + link("link3", P.m3, (P.l3 / 2, 0.0, 0.0), (0.0, P.I3, P.I3)) + link("tool")
            + joint("theta1", "continuous", "base", "link1", (0.0, 0.0, 0.0), "0 0 1")
            + joint("theta2", "prismatic", "link1", "link2", (0.0, 0.0, 0.0), "0 0 1", (-0.5, 0.5))
            + joint("theta3", "revolute", "link2", "link3", (P.l2, 0.0, 0.0), "0 -1 0", (-np.pi, np.pi))
            + joint("tool_joint", "fixed", "link3", "tool", (P.l3, 0.0, 0.0))
            + "</robot>\n")




def paper_scenario(Kp=100.0, Kd=100.0, t_final: float = 10.0, policy=None, **robot_overrides) -> Scenario:
    """Section 5: ``q(0)`` = platform ``(0, 0, 0)``, arm ``(π/2, l3, −π/2)``, ``z(0) = 0``,
    ``K_p = K_d = 100``, ``T = 10 s``, ``y_d(t) = (2t, 0, 0.5, −0.3 cos 2t, 0)``: the packaged
    scenario file ``mm_casadi/data/paper.toml`` (``examples/paper.toml``), loaded with these
    arguments as overrides.

    Parameters
    ----------
    Kp, Kd : float or array_like (5,)
        Gains of (19) [1/s², 1/s].
    t_final : float
        Duration [s].
    policy : RegularityPolicy, optional
        The controller's policy (default: the robot's own, :data:`PAPER_TORQUE_LIMITS` refused;
        ``actuator_limits=None`` among the overrides for none).
    **robot_overrides
        :class:`RobotParameters` fields to change (``a=0.25``, ``m3=0.7``, …), or
        ``params=RobotParameters(...)``; ``θ2(0)`` follows ``l3``; ``actuator_limits`` as in
        :func:`paper_robot` (refused by the law unless ``policy`` is given; None: no limits).

    Raises
    ------
    TypeError
        An unknown parameter name.
    ValueError
        A non-physical parameter value, or gains that are not positive.
    """
    from .scenario_file.files import PAPER_SCENARIO, load_scenario

    limits = robot_overrides.pop("actuator_limits", PAPER_TORQUE_LIMITS)
    finite = _actuator_limits(limits)
    given = robot_overrides.pop("params", None)
    given = given.as_dict() if given is not None else {}
    params = RobotParameters().replace(**given, **robot_overrides)  # TypeError / ValueError as paper_robot
    changed = {k: v for k, v in params.as_dict().items() if k in set(given) | set(robot_overrides)}
    platform = {f for f in UnicyclePlatform.__dataclass_fields__}
    sections = {k: ("robot.gravity" if k == "g" else f"platform.{k}" if k in platform else f"arm.{k}") for k in changed}
    gains = {f"controller.{name}": (np.asarray(v, float).tolist() if np.ndim(v) else float(v))
             for name, v in (("Kp", Kp), ("Kd", Kd))}
    overrides = {**gains, "run.t_final": float(t_final), **{sections[k]: v for k, v in changed.items()}}
    if policy is None and not np.array_equal(finite, PAPER_TORQUE_LIMITS):  # the file refuses the preset's
        policy = RegularityPolicy(torque_limits=tuple(finite)) if np.isfinite(finite).any() else RegularityPolicy()
    if "l3" in changed:  # θ2(0) = l3: the arm starts folded as in Section 5
        overrides["initial.q"] = [0.0, 0.0, 0.0, 0.0, 0.0, float(np.pi / 2), params.l3, float(-np.pi / 2)]
    scenario = load_scenario(PAPER_SCENARIO, overrides).scenario
    if policy is not None:
        controller = DecouplingController(scenario.robot, scenario.controller.outputs, Kp, Kd, policy=policy)
        scenario = dataclasses.replace(scenario, controller=controller)
    return scenario
