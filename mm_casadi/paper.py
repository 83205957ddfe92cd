"""The paper's Section 5 scenario: robot, initial state, gains, horizon and desired outputs."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .control import DecouplingController
from .model import MobileManipulator, paper_robot
from .outputs import mazur_outputs
from .simulate import SimulationResult, simulate
from .trajectories import DesiredTrajectory, paper_trajectory

__all__ = ["Scenario", "paper_scenario"]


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
