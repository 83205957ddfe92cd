"""Optimisation on the model's SX graphs with IPOPT: free outputs and start, start branch, gains, design.

One module per formulation: :mod:`.tracking` (the motion under perfect tracking and the margins
ε bounds), :mod:`.splines`, :mod:`.solver` (IPOPT, typed failures), :mod:`.start`, :mod:`.plan`,
:mod:`.gains`, :mod:`.design`, :mod:`.tasks` (the demonstrations and a scenario's task) and :mod:`.figures`.
"""
from .design import DesignChoice, choose_design, soft_min
from .gains import GainChoice, choose_gains, error_response, settling_conditions
from .plan import Plan, Task, full_trajectory, plan_free_outputs
from .solver import IPOPT_OPTIONS
from .splines import CubicSpline
from .start import StartChoice, choose_start, polish_start, start_configurations
from .tasks import (DEMOS, EPSILON, TORQUE_LIMITS, DemoRun, backward_task, demo, paper_task,
                    plan_scenario, run_demo, scenario_task, u_turn_task)
from .tracking import PerfectTracking, margins_of_Phi, regularity_margins

__all__ = ["PerfectTracking", "regularity_margins", "margins_of_Phi", "CubicSpline", "IPOPT_OPTIONS",
           "start_configurations", "polish_start", "StartChoice", "choose_start",
           "Task", "Plan", "plan_free_outputs", "full_trajectory",
           "GainChoice", "choose_gains", "error_response", "settling_conditions",
           "DesignChoice", "choose_design", "soft_min",
           "TORQUE_LIMITS", "EPSILON", "DEMOS", "DemoRun", "backward_task", "u_turn_task",
           "paper_task", "demo", "run_demo", "scenario_task", "plan_scenario"]
