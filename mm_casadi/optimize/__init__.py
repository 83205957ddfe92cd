"""Optimisation on the model's SX graphs with IPOPT: free outputs and start, start branch, gains, design."""
from .design import DesignChoice, choose_design, soft_min
from .gains import GainChoice, choose_gains, error_response
from .plan import Plan, Task, full_trajectory, plan_free_outputs
from .solver import IPOPT_OPTIONS
from .splines import CubicSpline
from .start import StartChoice, choose_start, polish_start, start_configurations
from .tasks import (DEMOS, EPSILON, TORQUE_LIMITS, DemoRun, backward_task, demo, paper_task,
                    run_demo, u_turn_task)
from .tracking import PerfectTracking, margins_of_Phi, regularity_margins

__all__ = ["PerfectTracking", "DesignChoice", "choose_design", "soft_min", "GainChoice", "choose_gains", "error_response", "regularity_margins", "margins_of_Phi", "CubicSpline", "IPOPT_OPTIONS",
           "start_configurations", "polish_start", "StartChoice", "choose_start", "Task", "Plan", "plan_free_outputs", "full_trajectory",
           "TORQUE_LIMITS", "EPSILON", "backward_task", "u_turn_task", "paper_task", "demo",
           "DEMOS", "DemoRun", "run_demo"]
