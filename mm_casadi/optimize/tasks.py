"""Tasks on which the naive free outputs are singular: a backward segment, a U-turn, the paper's run with a = −0.2 m."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..paper import paper_robot
from ..trajectories import DesiredTrajectory, paper_trajectory
from .plan import Task

__all__ = ["TORQUE_LIMITS", "EPSILON", "backward_task", "u_turn_task", "paper_task", "demo"]

#: Per-actuator limits |u| [N m, N m, N m, N, N m] (the README's saturation set).
TORQUE_LIMITS = np.array([60.0, 60.0, 20.0, 20.0, 3.0])
#: Bounds on (|det Φ_m|, |det Φ_r|) for the paper's robot: |x_p| ≥ 2 cm, l3 ρ |sin θ3| ≥ 0.02 m².
EPSILON = np.array([0.2, 0.02])
_LOWER, _UPPER = np.array([-0.7, -0.5, -0.1]), np.array([0.7, 0.5, 0.1])


def _smoothstep(s):
    """Quintic rest-to-rest profile on [0, 1] (zero rate and acceleration at both ends)."""
    s = ca.fmin(ca.fmax(s, 0), 1)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _swing(phi):
    """The platform-frame point at 0.3 m from the paper's arm base (0.2, 0) in direction ``phi``."""
    return ca.vertcat(0.2 + 0.3 * ca.cos(phi), 0.3 * ca.sin(phi), 0)


def backward_task(t_final: float = 10.0, distance: float = 1.5) -> Task:
    """Forward ``distance`` along X and back, rest to rest; the nominal keeps the tool leading.

    The nominal swings the arm (θ1: 0 → π, reach 0.3 m) around the reversal so that the
    end-effector leads the direction of travel in both halves, the usual cure for the unstable
    heading; it crosses the wheel axle (``x_p = 0``, ``det Φ_m = 0``) on the way.
    """
    t = ca.SX.sym("t")
    s = _smoothstep(t / t_final)
    world = DesiredTrajectory(t, ca.vertcat(distance * ca.sin(np.pi * s), 0), "backward_world")
    swing = _smoothstep((t / t_final - 0.35) / 0.3)
    nominal = DesiredTrajectory(t, _swing(np.pi * swing), "backward_nominal")
    return Task("backward", world, nominal, t_final, _LOWER, _UPPER, np.array([0.45, 0.0, 0.0]))


def u_turn_task(t_final: float = 10.0, length: float = 1.5, half_width: float = 0.5) -> Task:
    """A U-turn (half ellipse ``length`` × ``half_width``, rest to rest); the tool faces world +X.

    The nominal counter-rotates the arm against the path's heading ψ (θ1 = −ψ, reach 0.3 m)
    so that the tool keeps pointing along the world X axis; when the platform has turned
    past 132° the end-effector crosses the wheel axle.
    """
    t = ca.SX.sym("t")
    s = _smoothstep(t / t_final)
    world = DesiredTrajectory(t, ca.vertcat(length * ca.sin(np.pi * s),
                                            half_width * (1 - ca.cos(np.pi * s))), "u_turn_world")
    psi = ca.atan2(half_width * ca.sin(np.pi * s), length * ca.cos(np.pi * s))
    nominal = DesiredTrajectory(t, _swing(-psi), "u_turn_nominal")
    return Task("u_turn", world, nominal, t_final, _LOWER, _UPPER, np.array([0.45, 0.0, 0.0]))


def paper_task(t_final: float = 10.0) -> Task:
    """The paper's run: world ``(2t, 0)``, nominal ``(0.5, −0.3 cos 2t, 0)`` from the paper's start.

    On ``paper_robot(a=-0.2)`` the nominal is out of reach (the arm base is 0.7 m behind it)
    and the paper's run stops at 0.86 s.
    """
    yd = paper_trajectory()
    world = DesiredTrajectory(yd.t, yd.expr[:2], "paper_world")
    nominal = DesiredTrajectory(yd.t, yd.expr[2:], "paper_nominal")
    q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.2, -np.pi / 2])
    return Task("paper", world, nominal, t_final, np.array([-0.7, -0.5, -0.1]),
                np.array([0.7, 0.5, 0.1]), np.array([0.2, 0.0, 0.0]), naive_q0=q0)


def demo(name: str):
    """``(robot, task)`` of a demonstration: ``"backward"``, ``"u_turn"`` or ``"paper_a_minus"``
    (the paper's task on ``paper_robot(a=-0.2)``)."""
    if name == "backward":
        return paper_robot(), backward_task()
    if name == "u_turn":
        return paper_robot(), u_turn_task()
    if name == "paper_a_minus":
        return paper_robot(a=-0.2), paper_task()
    raise ValueError(f"unknown demonstration {name!r}: 'backward', 'u_turn' or 'paper_a_minus'")
