"""mr-gym: *Modern Robotics* (Lynch & Park) derived symbolically, compiled to fast numeric code,
served as Gymnasium environments.

The repository's ``symbolic/`` and ``envs/`` folders install as :mod:`mr_gym.symbolic` (the math)
and :mod:`mr_gym.envs` (the environments), so no generic top-level name is taken from a user's
project or from PyPI. Importing :mod:`mr_gym` registers the environment ids under the
namespace ``mr``; in a process that never imported it, Gymnasium's ``module:id`` form does that
first: ``gymnasium.make("mr_gym:mr/Reach2R-v0")``.
"""

from importlib.metadata import PackageNotFoundError, version

from . import envs, symbolic  # envs registers the ids

try:
    __version__ = version("mr-gym")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__", "envs", "symbolic"]
