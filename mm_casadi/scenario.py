"""A closed-loop experiment: robot, controller, desired outputs, initial state and horizon."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .control import DecouplingController
from .model import MobileManipulator
from .results import SimulationResult
from .simulate import simulate
from .trajectories import DesiredTrajectory

__all__ = ["Scenario"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything one closed-loop run needs.

    Attributes
    ----------
    robot : MobileManipulator
        Model used by the controller (and the plant unless :meth:`run` gets another).
    controller : DecouplingController or ExtendedController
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

    def closed_form(self, result: SimulationResult) -> np.ndarray:
        """The errors an exact model must show along ``result``: ``ë + K_d ė + K_p e = 0`` for the
        static law, the third-order dynamics for a controller that has its own (extended law)."""
        return self.controller.closed_form(result, self.trajectory)
