"""mr-gym's math: *Modern Robotics* chapters 2-8, symbolic and numeric."""

from . import robots  # noqa: F401
from .compiler import CompiledModel, compile_model  # noqa: F401
from .config_space import *  # noqa: F403
from .dynamics import *  # noqa: F403
from .identification import *  # noqa: F403
from .ik import *  # noqa: F403
from .kinematics import *  # noqa: F403
from .parameters import *  # noqa: F403
from .rigid_motions import *  # noqa: F403
