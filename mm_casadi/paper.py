"""The paper's presets (Section 5): its robot, and its scenario (initial state, gains, horizon, desired outputs)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arms import RTRArm
from .control import DecouplingController
from .model import MobileManipulator, build_model
from .outputs import mazur_outputs
from .parameters import RobotParameters
from .platforms import UnicyclePlatform
from .results import SimulationResult
from .simulate import simulate
from .trajectories import DesiredTrajectory, paper_trajectory

__all__ = ["Scenario", "paper_robot", "paper_scenario"]


def paper_robot(**overrides) -> MobileManipulator:
    """The paper's robot (Section 5): an RTR arm on a unicycle, named ``rtr_unicycle``.

    Parameters
    ----------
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
    platform = UnicyclePlatform(b=P.b, r=P.r, m_p=P.m_p, I_p=P.I_p, m_w=P.m_w, I_w=P.I_w, I_wd=P.I_wd)
    arm = RTRArm(a=P.a, l2=P.l2, l3=P.l3, m1=P.m1, I1=P.I1, m2=P.m2, I2=P.I2, m3=P.m3, I3=P.I3)
    return build_model("rtr_unicycle", platform, arm, P.g, params)


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs.

    Attributes
    ----------
    robot : MobileManipulator
        Model used by the controller (and the plant unless :meth:`run` gets another).
    controller : DecouplingController
    trajectory : DesiredTrajectory
    q0, z0 : numpy.ndarray
        Initial configuration and auxiliary velocities.
    t_final : float
        Horizon [s].
    """

    robot: MobileManipulator
    controller: DecouplingController
    trajectory: DesiredTrajectory
    q0: np.ndarray
    z0: np.ndarray
    t_final: float

    def run(self, plant: MobileManipulator | None = None, **options) -> SimulationResult:
        """Simulate (options as :func:`simulate`); ``plant`` defaults to the controller's model."""
        return simulate(plant or self.robot, self.controller, self.trajectory, self.t_final,
                        self.q0, self.z0, **options)


def paper_scenario(Kp=100.0, Kd=100.0, t_final: float = 10.0, **robot_overrides) -> Scenario:
    """Section 5: ``q(0)`` = platform ``(0, 0, 0)``, arm ``(π/2, l3, −π/2)``, ``z(0) = 0``,
    ``K_p = K_d = 100``, ``T = 10 s``, ``y_d(t) = (2t, 0, 0.5, −0.3 cos 2t, 0)``."""
    robot = paper_robot(**robot_overrides)
    controller = DecouplingController(robot, mazur_outputs(robot), Kp, Kd)
    q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2, robot.params.l3, -np.pi / 2])
    return Scenario(robot, controller, paper_trajectory(), q0, np.zeros(robot.nz), float(t_final))
