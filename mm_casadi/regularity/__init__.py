"""Workspace regularity: margin sweeps, trajectory pre-flight, zero dynamics.

One module per concept: :mod:`.results` (``SweepResult``), :mod:`.sweeps`, :mod:`.preflight`,
:mod:`.zero_dynamics`, and :mod:`.chunks` (the chunked, checkpointed evaluation engine).
"""
from .chunks import DEFAULT_CHUNK_SIZE
from .ik import arm_start, seeds_within_limits
from .preflight import PreflightReport, Violation, preflight
from .results import MARGINS, SweepResult
from .steerable import SteerablePreflightReport, steerable_preflight
from .sweeps import sweep_joint_space, sweep_platform_frame
from .zero_dynamics import ZeroDynamics, mirrored_trajectory, zero_dynamics

__all__ = ["SweepResult", "MARGINS", "sweep_joint_space", "sweep_platform_frame", "PreflightReport",
           "Violation", "preflight", "ZeroDynamics", "zero_dynamics", "mirrored_trajectory",
           "DEFAULT_CHUNK_SIZE", "steerable_preflight", "SteerablePreflightReport", "arm_start",
           "seeds_within_limits"]
