"""Chapter 6 of *Modern Robotics*: inverse kinematics, one module a job.

- :mod:`~mr_gym.symbolic.ik.textbook`: the book's and the sheet's functions (analytic planar arms, Newton-Raphson,
  the generalized inverses, ``ikin_body`` / ``ikin_space`` as the Modern Robotics library has them);
- :mod:`~mr_gym.symbolic.ik.robust`: :func:`ikin`, the robust solver for real use (damping, restarts, limits,
  batches), with :mod:`~mr_gym.symbolic.ik.seeds` (its random streams) and :mod:`~mr_gym.symbolic.ik.poses`
  (its checks);
- :mod:`~mr_gym.symbolic.ik.reference`: that solver as a NumPy loop, the reference its kernel is tested against;
- :mod:`~mr_gym.symbolic.ik.lm_kernel`: the solver compiled (numba);
- :mod:`~mr_gym.symbolic.ik.closed_form` and :mod:`~mr_gym.symbolic.ik.closed_form_kernel`: every solution of a
  UR-type arm in closed form.

Importing this package does not import numba: the kernels load at the first compiled solve.
"""

from . import closed_form, robust, textbook
from .closed_form import *  # noqa: F403
from .robust import *  # noqa: F403
from .textbook import *  # noqa: F403

__all__ = sorted([*closed_form.__all__, *robust.__all__, *textbook.__all__])
