"""mr-gym: *Modern Robotics* (Lynch & Park) derived symbolically, compiled to fast numeric code,
served as Gymnasium environments.

The repository's ``symbolic/`` and ``envs/`` folders install as :mod:`mr_gym.symbolic` (the math)
and :mod:`mr_gym.envs` (the environments), so no generic top-level name is taken from a user's
project or from PyPI. Both load on first use: ``import mr_gym.symbolic`` imports neither Gymnasium
nor torch nor numba. Importing :mod:`mr_gym` registers the environment ids under the namespace
``mr`` (when Gymnasium loads, :mod:`mr_gym.registry`); in a process that never imported it,
Gymnasium's ``module:id`` form does that first: ``gymnasium.make("mr_gym:mr/Reach2R-v0")``.
"""

import importlib
from importlib.metadata import PackageNotFoundError, version

from .registry import register_when_gymnasium_loads

register_when_gymnasium_loads()

try:
    __version__ = version("mr-gym")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__", "envs", "symbolic"]


def __getattr__(name):
    """``mr_gym.envs`` and ``mr_gym.symbolic``, imported on first use."""
    if name in ("envs", "symbolic"):
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
