"""Robots as data (ch 3, 4, 8): the :class:`Robot` model, the shipped arms, URDF in and out, pinocchio interop.

- :mod:`~mr_gym.symbolic.robots.model`: :class:`Robot` (validated ``M``, ``Slist``, ``Mlist``, ``Glist``,
  limits) and the screw-axis helpers it answers with (:attr:`Robot.is_revolute`, :attr:`Robot.wraps`,
  :meth:`Robot.axis_point`);
- :mod:`~mr_gym.symbolic.robots.arms`: the shipped arms (:data:`ROBOTS`) and their description files;
- :mod:`~mr_gym.symbolic.robots.urdf`: :func:`from_urdf`, :func:`to_urdf`;
- :mod:`~mr_gym.symbolic.robots.interop`: :func:`to_pinocchio`, :func:`from_pinocchio`.
"""

from .arms import DESCRIPTIONS, ROBOTS, panda, planar_2r, planar_3r, ur5, ur10
from .interop import from_pinocchio, to_pinocchio
from .model import Robot, spatial_inertia
from .urdf import from_urdf, to_urdf

__all__ = [
    "DESCRIPTIONS",
    "ROBOTS",
    "Robot",
    "from_pinocchio",
    "from_urdf",
    "panda",
    "planar_2r",
    "planar_3r",
    "spatial_inertia",
    "to_pinocchio",
    "to_urdf",
    "ur5",
    "ur10",
]
