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

The command line is ``mm-casadi`` (or ``python -m mm_casadi``); the README has the tour.
"""
from types import ModuleType as _ModuleType
from .parameters import *  # noqa: F401,F403
from .bodies import *  # noqa: F401,F403
from .platforms import *  # noqa: F401,F403
from .arms import *  # noqa: F401,F403
from .model import *  # noqa: F401,F403
from .errors import *  # noqa: F401,F403
from .margins import *  # noqa: F401,F403
from .validation import *  # noqa: F401,F403
from .outputs import *  # noqa: F401,F403
from .error_dynamics import *  # noqa: F401,F403
from .laws import *  # noqa: F401,F403
from .control import *  # noqa: F401,F403
from .trajectories import *  # noqa: F401,F403
from .lie import *  # noqa: F401,F403
from .results import *  # noqa: F401,F403
from .loops import *  # noqa: F401,F403
from .simulate import *  # noqa: F401,F403
from .sampled import *  # noqa: F401,F403
from .continuous import *  # noqa: F401,F403  (registers the CVODES and RK4 backends)
from .extension import *  # noqa: F401,F403
from .limited import *  # noqa: F401,F403
from .scenario import *  # noqa: F401,F403
from .paper import *  # noqa: F401,F403
from .gallery import *  # noqa: F401,F403
from .runtime import *  # noqa: F401,F403
from .fastcall import *  # noqa: F401,F403
from .compiled import *  # noqa: F401,F403
from .regularity import *  # noqa: F401,F403
from .regularity.steerable import *  # noqa: F401,F403
from .scenario_file import *  # noqa: F401,F403
from .animation import *  # noqa: F401,F403
from . import optimize  # noqa: F401  (the demos, figures and helpers stay under mm.optimize)
from .optimize import (DesignChoice, GainChoice, PerfectTracking, Plan, StartChoice, Task,  # noqa: F401
                       choose_design, choose_gains, choose_start, plan_free_outputs,
                       start_configurations)

from ._version import __version__  # noqa: E402

__all__ = sorted(name for name, value in globals().items()  # every re-exported public name
                 if not name.startswith("_") and not isinstance(value, _ModuleType))
