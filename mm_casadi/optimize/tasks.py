"""Tasks on which the naive free outputs are singular: a backward segment, a U-turn, the paper's run with
a = −0.2 m; and the task of any scenario (its own robot, outputs and y_d), planned and simulated alike."""
from __future__ import annotations

import casadi as ca
import numpy as np

from dataclasses import dataclass

from ..control import DecouplingController
from ..outputs import mazur_outputs
from ..paper import paper_robot
from ..results import SimulationResult
from ..simulate import simulate
from ..trajectories import DesiredTrajectory, paper_trajectory
from .plan import Plan, Task, plan_free_outputs
from .start import start_configurations

__all__ = ["TORQUE_LIMITS", "EPSILON", "backward_task", "u_turn_task", "paper_task", "demo",
           "DEMOS", "DemoRun", "run_demo", "scenario_task", "plan_scenario"]

#: Names accepted by :func:`demo` and :func:`run_demo`.
DEMOS = ("backward", "u_turn", "paper_a_minus")

#: Per-actuator limits |u| [N m, N m, N m, N, N m] (the README's saturation set).
TORQUE_LIMITS = np.array([60.0, 60.0, 20.0, 20.0, 3.0])
#: Bounds on the policy's margins for the paper's robot [m]: the end-effector 3 cm or more from
#: the wheel axle, the arm's lever arm √|det Φ_r| at least 0.15 m (|det Φ_r| ≥ 0.0225 m²).
EPSILON = np.array([0.03, 0.15])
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
                np.array([0.7, 0.5, 0.1]), np.array([0.2, -0.1, 0.0]), naive_q0=q0)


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


@dataclass(frozen=True, eq=False)
class DemoRun:
    """A demonstration planned and simulated: ``naive`` and ``planned`` closed-loop runs
    (``K_p = K_d = 100``, CVODES), the :class:`Plan` and the robot."""

    robot: object
    task: Task
    plan: Plan
    naive: SimulationResult
    planned: SimulationResult


def run_demo(name: str, **options) -> DemoRun:
    """Plan demonstration ``name`` (options as :func:`plan_free_outputs`; defaults
    :data:`EPSILON`, :data:`TORQUE_LIMITS`) and simulate the naive and the planned reference.

    The naive run starts on its own ``y_d(0)`` (heading 0, first branch) or at ``task.naive_q0``
    from rest, without the pre-flight check (which refuses it) so that it shows where it stops;
    the planned run at the plan's start, without initial error, after the pre-flight check.
    """
    robot, task = demo(name)
    outputs = mazur_outputs(robot)
    controller = DecouplingController(robot, outputs, 100.0, 100.0)
    naive = task.naive()
    if task.naive_q0 is None:
        q0 = start_configurations(outputs, naive(0.0)[0], {robot.q_names[robot.platform.heading_index]: 0.0})[0]
        z0 = np.linalg.solve(np.asarray(outputs.functions["Phi"](q0)), naive(0.0)[1])
    else:
        q0, z0 = task.naive_q0, np.zeros(robot.nz)
    return _plan_and_run(robot, controller, task, q0, z0, options.pop("epsilon", EPSILON),
                         options.pop("u_max", TORQUE_LIMITS), options)


def _plan_and_run(robot, controller, task, q0, z0, epsilon, u_max, options) -> DemoRun:
    """The plan, the naive run from ``(q0, z0)`` (no pre-flight: to see where it stops), and the
    planned run from the plan's start (after the pre-flight)."""
    plan = plan_free_outputs(controller.outputs, task, epsilon, u_max=u_max, **options)
    naive_run = simulate(robot, controller, task.naive(), task.t_final, q0, z0, preflight=False)
    planned = simulate(robot, controller, plan.trajectory, task.t_final, plan.q0, plan.z0)
    return DemoRun(robot, task, plan, naive_run, planned)


def scenario_task(scenario, name: str = "scenario") -> Task:
    """The task of a :class:`~mm_casadi.scenario.Scenario`: its ``y1_d`` as the world task, its
    ``y2_d`` as the nominal (the designer's wish), no bounds on ``y2_d``, and the guess ``y2(q0)``
    of its start (regular and reachable where the scenario's start is).

    Parameters
    ----------
    scenario : Scenario
        Robot, controller (its output map), desired trajectory, start and horizon [s].
    name : str
        The task's name (file names of ``mm-casadi plan``).

    Returns
    -------
    Task
    """
    outputs, yd = scenario.controller.outputs, scenario.trajectory
    m, p = outputs.n_platform_outputs, outputs.ny - outputs.n_platform_outputs
    if p == 0:
        raise ValueError(f"{name}: the outputs {outputs.labels} leave no free (arm) output to plan")
    world = DesiredTrajectory(yd.t, yd.expr[:m], f"{name}_world")
    nominal = DesiredTrajectory(yd.t, yd.expr[m:], f"{name}_nominal")
    guess = np.asarray(outputs.functions["y"](scenario.q0)).ravel()[m:]
    return Task(name, world, nominal, scenario.t_final, np.full(p, -np.inf), np.full(p, np.inf), guess,
                naive_q0=np.asarray(scenario.q0, float))


def plan_scenario(scenario, epsilon=None, u_max=None, name: str = "scenario", **options) -> DemoRun:
    """Plan the free outputs and the start of a scenario's task (:func:`scenario_task`) for its
    own robot and controller, and simulate the naive (the scenario's own run, from its start) and
    the planned reference.

    Parameters
    ----------
    scenario : Scenario
    epsilon : float or array_like, optional
        Bounds on the margins (one per condition of the output map, in its units); default the
        controller's thresholds.
    u_max : array_like (nz), optional
        Actuator limits [N m, N]; default the controller's policy's (``inf`` entries unbounded).
    name : str
        The task's name.
    **options
        Passed to :func:`~mm_casadi.optimize.plan_free_outputs` (``nodes``, ``knots``, ...);
        the start's heading is guessed at the scenario's.

    Returns
    -------
    DemoRun
    """
    robot, controller = scenario.robot, scenario.controller
    task = scenario_task(scenario, name)
    if epsilon is None:
        epsilon = [controller.threshold(c) for c in controller.outputs.condition_names]
    if u_max is None and controller.policy.torque_limits is not None:
        u_max = controller.policy.torque_limits
    heading = robot.platform.heading_index
    if heading is not None and "start_guess" not in options:
        options["start_guess"] = {robot.q_names[heading]: float(scenario.q0[heading])}
    return _plan_and_run(robot, controller, task, task.naive_q0, np.asarray(scenario.z0, float), epsilon,
                         u_max, options)
