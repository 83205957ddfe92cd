"""mm_casadi: input-output decoupling control of nonholonomic mobile manipulators on CasADi."""
from .parameters import *  # noqa: F401,F403
from .bodies import *  # noqa: F401,F403
from .platforms import *  # noqa: F401,F403
from .arms import *  # noqa: F401,F403
from .model import *  # noqa: F401,F403
from .errors import *  # noqa: F401,F403
from .margins import *  # noqa: F401,F403
from .validation import *  # noqa: F401,F403
from .outputs import *  # noqa: F401,F403
from .control import *  # noqa: F401,F403
from .trajectories import *  # noqa: F401,F403
from .lie import *  # noqa: F401,F403
from .results import *  # noqa: F401,F403
from .simulate import *  # noqa: F401,F403
from .sampled import *  # noqa: F401,F403
from .extension import *  # noqa: F401,F403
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

__version__ = "0.1.0"
