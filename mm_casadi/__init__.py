"""mm_casadi: input-output decoupling control of nonholonomic mobile manipulators on CasADi.

The method of "New approach to designing input-output decoupling controllers for
mobile manipulators" (an RTR arm on a unicycle, Section 5), SI units throughout.

Main entry points
-----------------
paper_robot(**overrides) -> MobileManipulator
    The paper's robot; ``robot.dynamics`` holds CasADi Functions (M, Q_star, C_star, forward, ...).
mazur_outputs(robot) -> OutputMap
    The paper's outputs y = (X, Y, x_p, y_p, z_p), with Φ and the regularity margins.
DecouplingController(robot, outputs, Kp, Kd), ExtendedController(robot, outputs, K0, K1, K2)
    The law (14) + (18) + (19); ``.torque(q, z, yd, yd_dot, yd_ddot)`` for one sample. Both are
    ``ControlLaw`` s (:mod:`mm_casadi.laws`): what simulation, code generation and scenario files use.
DesiredTrajectory.from_function(lambda t: [...]), paper_trajectory()
    Desired outputs y_d(t), differentiated by CasADi.
simulate(plant, controller, trajectory, t_final, q0, z0) -> SimulationResult
    Closed loop (CVODES or RK4); ``result.closed_form()``, ``.save()``, ``SimulationResult.load()``.
paper_scenario().run()
    Section 5 end to end.
compile_controller(controller, trajectory) -> CompiledController
    The same law as C, loaded through ctypes.
regularity.sweep_joint_space, regularity.preflight, regularity.zero_dynamics
    Where the law exists, whether a trajectory stays there, and the uncontrolled heading.
plots.paper_figures(result, robot)
    The paper's Figs. 2–8.

The command line is ``mm-casadi`` (or ``python -m mm_casadi``); the documentation (``make docs``)
has the tour. The top level holds what a user needs (``__all__``); the rest lives in the
subpackages (``mm_casadi.codegen``, ``.regularity``, ``.optimize``, ``.scenario_file``,
``.plots``, ``.bodies``, …). A name that left the top level in 0.2.0 still resolves there, with a
``DeprecationWarning`` naming its place.
"""
import importlib as _importlib
import warnings as _warnings

from . import continuous as _continuous  # noqa: F401  (registers the CVODES and RK4 backends)
from ._version import __version__  # noqa: F401 (the package's version, written once)
from .arms import Arm, Inertial, RTRArm, SerialArm
from .compiled import CompiledController, compile_controller
from .error_dynamics import OvershootWarning, closed_form_error
from .errors import (LibraryError, MMCasadiError, ModelError, NonFiniteResultError, OptimizationError,
                     OutputSpecificationError, ScenarioFileError, SingularConfigurationError, SteeringLimitError,
                     StructurallySingularError, TorqueLimitError, UnreachableStartError, UnreachableTargetError,
                     JointLimitError)
from .gallery import gallery_scenarios
from .lie import decouplability
from .laws import ControlLaw, DecouplingController, ExtendedController, IntegralController
from .laws.startup import start_from_rest
from .margins import RegularityPolicy
from .model import MobileManipulator, build_model
from .outputs import (Expression, Heading, JointCoordinates, OutputMap, OutputSpec, PlatformPoint, ToolAngle, ToolOrientation,
                      WorldPoint, mazur_outputs, output_map, yamamoto_yun_outputs)
from .paper import paper_robot, paper_scenario
from .urdf_robot import robot_from_urdf
from .parameters import RobotParameters
from .platforms import (CarLikePlatform, DualSteerPlatform, OmniPlatform, Platform, SteeredWheelPlatform,
                        UnicyclePlatform, platform_of_class)
from .regularity import PreflightReport, SweepResult, preflight, sweep_joint_space, sweep_platform_frame, zero_dynamics
from .regularity.steerable import steerable_preflight
from .results import SimulationResult, SingularityEvent
from .scenario import Scenario
from .scenario_file import ScenarioRun, load_scenario
from .simulate import simulate
from .trajectories import DesiredTrajectory, paper_trajectory

__all__ = [
    # the robot: parameters, platforms, arms, bodies, the model
    "RobotParameters", "Platform", "UnicyclePlatform", "OmniPlatform", "CarLikePlatform", "DualSteerPlatform",
    "SteeredWheelPlatform", "platform_of_class",
    "Arm", "RTRArm", "SerialArm", "Inertial", "MobileManipulator", "build_model",
    "paper_robot", "robot_from_urdf",
    # outputs
    "OutputMap", "OutputSpec", "WorldPoint", "PlatformPoint", "JointCoordinates", "Heading", "ToolAngle", "ToolOrientation",
    "Expression", "output_map", "mazur_outputs", "yamamoto_yun_outputs",
    # laws, trajectories, simulation
    "ControlLaw", "DecouplingController", "ExtendedController", "IntegralController", "start_from_rest",
    "RegularityPolicy",
    "DesiredTrajectory", "paper_trajectory",
    "simulate", "SimulationResult", "SingularityEvent", "closed_form_error", "OvershootWarning", "Scenario",
    "paper_scenario",
    "gallery_scenarios", "load_scenario", "ScenarioRun",
    # C code
    "compile_controller", "CompiledController",
    # regularity
    "preflight", "PreflightReport", "sweep_joint_space", "sweep_platform_frame", "SweepResult", "zero_dynamics",
    "decouplability", "steerable_preflight",
    # errors
    "MMCasadiError", "SingularConfigurationError", "UnreachableTargetError", "UnreachableStartError",
    "NonFiniteResultError", "LibraryError", "ModelError", "OutputSpecificationError", "StructurallySingularError",
    "TorqueLimitError", "JointLimitError", "SteeringLimitError", "ScenarioFileError", "OptimizationError",
]

#: Subpackages and modules reached as attributes (``mm.optimize``, ``mm.plots``), imported on first use.
_SUBMODULES = ("animation", "arms", "backends", "bodies", "c_api", "codegen", "compiled", "continuous", "control",
               "error_dynamics", "errors", "extension", "fastcall", "gallery", "laws", "lie", "limited", "linalg", "loops",
               "margins", "model", "optimize", "outputs", "paper", "parameters", "platforms", "plots", "registry",
               "regularity", "results", "runtime", "sampled", "scenario", "scenario_file", "simulate", "stops",
               "trajectories", "urdf_robot", "validation")
#: Where the names that left the top level in 0.2.0 live (the first module whose ``__all__`` has it).
_HOMES = ("parameters", "bodies", "platforms", "arms", "model", "errors", "margins", "validation", "outputs",
          "error_dynamics", "laws", "control", "trajectories", "lie", "results", "loops", "simulate", "sampled",
          "continuous", "extension", "limited",
          "scenario", "paper", "gallery", "runtime", "fastcall", "compiled", "regularity", "regularity.steerable",
          "scenario_file", "animation", "optimize", "urdf_robot")


def __getattr__(name: str):
    """Submodules on first use; a name that left the top level, with a ``DeprecationWarning``
    naming its place (PEP 562)."""
    if name in _SUBMODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    if not name.startswith("_"):
        for home in _HOMES:
            module = _importlib.import_module(f"{__name__}.{home}")
            if name in getattr(module, "__all__", ()):
                _warnings.warn(f"mm_casadi.{name} is not in the top-level API since 0.2.0: use "
                               f"mm_casadi.{home}.{name}", DeprecationWarning, stacklevel=2)
                return getattr(module, name)
    raise AttributeError(f"module 'mm_casadi' has no attribute {name!r}")


def __dir__():
    return sorted(set(__all__) | {"__version__"} | set(_SUBMODULES))
