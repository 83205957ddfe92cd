"""Optimisation on the model's SX graphs with IPOPT: free outputs and start, start branch, gains, design."""
from .gains import GainChoice, choose_gains, error_response
from .plan import Plan, Task, full_trajectory, plan_free_outputs
from .solver import IPOPT_OPTIONS
from .splines import CubicSpline
from .start import StartChoice, choose_start, start_configurations
from .tasks import EPSILON, TORQUE_LIMITS, backward_task, demo, paper_task, u_turn_task
from .tracking import PerfectTracking, regularity_margins

__all__ = ["PerfectTracking", "GainChoice", "choose_gains", "error_response", "regularity_margins", "CubicSpline", "IPOPT_OPTIONS",
           "start_configurations", "StartChoice", "choose_start", "Task", "Plan", "plan_free_outputs", "full_trajectory",
           "TORQUE_LIMITS", "EPSILON", "backward_task", "u_turn_task", "paper_task", "demo"]
