"""The shipped arms: the planar 2R and 3R of the book's examples, the UR5 with the Modern Robotics library's
parameters, and the Panda and UR10 from their URDFs (``descriptions/``).

The planar arms take SymPy (or SymEngine) symbols for their lengths, masses, gravity and damping: the robot is
then symbolic (:class:`~mr_gym.symbolic.robots.Robot`), for :func:`~mr_gym.symbolic.derive` in the book's
symbols (Example 8.1)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._backend import is_symbolic, sympy_backend
from ..checks import check_vector
from .model import Robot, spatial_inertia
from .urdf import from_urdf

__all__ = ["DESCRIPTIONS", "ROBOTS", "panda", "planar_2r", "planar_3r", "ur5", "ur10"]


def _translation(x=0.0, y=0.0, z=0.0):
    T = np.eye(4, dtype=object if is_symbolic(x, y, z) else float)
    T[:3, 3] = (x, y, z)
    return T


def _rod(mass, length, radius=0.02):
    """A solid cylinder along x with its frame at the centre: ``I_xx = m r^2 / 2``,
    ``I_yy = I_zz = m (3 r^2 + L^2) / 12``; the numbers exact (``r = 1/50``) when the mass or length is a symbol."""
    if is_symbolic(mass, length):
        mass, length, radius = (sympy_backend().exact(x) for x in (mass, length, radius))
    ixx = mass * radius**2 / 2
    iyy = mass * (3 * radius**2 + length**2) / 12
    return spatial_inertia([ixx, iyy, iyy], mass)


def _planar(name, lengths, masses, point_mass, tau_limits, gravity, damping, qd_limits=None):
    n = len(lengths)
    symbolic = is_symbolic(lengths)
    x = np.concatenate([[0], np.cumsum(np.array(lengths, dtype=object))]) if symbolic else \
        np.concatenate([[0.0], np.cumsum(lengths)])  # joint i at x[i]  # fmt: skip
    S = np.zeros((6, n), dtype=x.dtype)
    S[2] = 1
    S[4] = -x[:n]  # v = -omega x q for q = (x_i, 0, 0)
    # Link i's frame: its mass at the link's end (point mass) or centre (rod).
    com = x[1:] if point_mass else x[:n] + np.asarray(lengths, dtype=x.dtype) / 2
    frames = [_translation(c) for c in com]
    Mlist = [frames[0]] + [_translation(com[i] - com[i - 1]) for i in range(1, n)] + [_translation(x[n] - com[-1])]
    if point_mass:
        Glist = [spatial_inertia([0.0, 0.0, 0.0], m) for m in masses]
    else:
        Glist = [_rod(m, L) for m, L in zip(masses, lengths, strict=True)]
    return Robot(
        name=name,
        M=_translation(x[n]),
        Slist=S,
        Mlist=Mlist,
        Glist=Glist,
        gravity=gravity,
        q_limits=np.tile([-math.pi, math.pi], (n, 1)),
        qd_limits=np.full(n, 4 * math.pi) if qd_limits is None else qd_limits,
        tau_limits=tau_limits,
        damping=damping,
        planar=True,
    )


def _planar_name(base, point_mass, gravity):
    if not is_symbolic(gravity):
        gravity = check_vector("gravity", gravity, (3,))
    elif len(gravity) != 3:
        raise ValueError(f"gravity must have 3 entries; got {gravity!r}")
    kind = "point-mass" if point_mass else "rod"
    table = "_table" if abs(gravity[0]) + abs(gravity[1]) == 0 else ""
    return f"{base}_{kind}{table}"


def planar_2r(
    L1=1.0,
    L2=1.0,
    m1=1.0,
    m2=1.0,
    point_mass: bool = False,
    tau_limits=(40.0, 20.0),
    gravity=(0.0, -9.81, 0.0),
    damping=0.05,
    qd_limits=None,
) -> Robot:
    """A planar 2R arm in the xy-plane, joints about z; by default in a vertical plane, gravity along -y.

    ``point_mass=True`` is the book's model (Example 8.1 / Figure 8.1): masses
    ``m1``, ``m2`` at the links' far ends, whose ``M(theta)``, ``c`` and ``g`` are in
    closed form in the text. Otherwise the links are uniform rods (radius 2 cm). SymPy symbols for the
    lengths, masses, gravity or damping give a symbolic robot (Example 8.1 in the book's symbols:
    ``planar_2r(L1=L1, L2=L2, m1=m1, m2=m2, point_mass=True, gravity=(0, -g, 0))``).
    ``gravity=(0, 0, -9.81)`` lays the arm on a table (gravity along the joint axes
    does no work), like MuJoCo's Reacher. The default torque limits hold either
    arm at any angle with a margin; ``damping`` is the joints' viscous friction (N m s/rad); ``qd_limits`` the
    joints' speed limits (rad/s; default 4 pi each).
    """
    name = _planar_name("planar_2r", point_mass, gravity)
    return _planar(name, [L1, L2], [m1, m2], point_mass, tau_limits, gravity, damping, qd_limits)


def planar_3r(
    lengths=(1.0, 0.8, 0.6),
    masses=(1.0, 0.8, 0.6),
    point_mass: bool = False,
    tau_limits=(50.0, 25.0, 10.0),
    gravity=(0.0, -9.81, 0.0),
    damping=0.05,
) -> Robot:
    """A planar 3R arm (uniform rods by default), in a vertical plane (gravity -y) unless ``gravity`` says otherwise;
    symbols as :func:`planar_2r`'s."""
    name = _planar_name("planar_3r", point_mass, gravity)
    return _planar(name, list(lengths), list(masses), point_mass, tau_limits, gravity, damping)


def ur5() -> Robot:
    """The Universal Robots UR5 with the Modern Robotics library's parameters (``docs/ur5_parameters.md``
    in the repository: home pose, screw axes, link frames and inertias, and where they come from).

    Limits: joints +-2 pi (the arm's +-360 deg), speeds pi rad/s, torques 150 N m
    (shoulder and elbow joints) and 28 N m (wrist), the manufacturer's ratings.
    Joint damping 1 N m s/rad (shoulder and elbow) and 0.1 (wrist), as geared joints have.
    ``home``: elbow up, the wrist pointing down. Joint and link names: Universal Robots' (``shoulder_pan_joint``,
    ``shoulder_link``, ...).
    """
    Mlist = [
        [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.089159], [0, 0, 0, 1]],
        [[0, 0, 1, 0.28], [0, 1, 0, 0.13585], [-1, 0, 0, 0], [0, 0, 0, 1]],
        [[1, 0, 0, 0], [0, 1, 0, -0.1197], [0, 0, 1, 0.395], [0, 0, 0, 1]],
        [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0.14225], [0, 0, 0, 1]],
        [[1, 0, 0, 0], [0, 1, 0, 0.093], [0, 0, 1, 0], [0, 0, 0, 1]],
        [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.09465], [0, 0, 0, 1]],
        [[1, 0, 0, 0], [0, 0, 1, 0.0823], [0, -1, 0, 0], [0, 0, 0, 1]],
    ]
    inertias = [
        (0.010267495893, 0.010267495893, 0.00666, 3.7),
        (0.22689067591, 0.22689067591, 0.0151074, 8.393),
        (0.049443313556, 0.049443313556, 0.004095, 2.275),
        (0.111172755531, 0.111172755531, 0.21942, 1.219),
        (0.111172755531, 0.111172755531, 0.21942, 1.219),
        (0.0171364731454, 0.0171364731454, 0.033822, 0.1879),
    ]
    Slist = np.array(
        [
            [0, 0, 1, 0, 0, 0],
            [0, 1, 0, -0.089159, 0, 0],
            [0, 1, 0, -0.089159, 0, 0.425],
            [0, 1, 0, -0.089159, 0, 0.81725],
            [0, 0, -1, -0.10915, 0.81725, 0],
            [0, 1, 0, 0.005491, 0, 0.81725],
        ]
    ).T
    return Robot(
        name="ur5",
        M=[[-1, 0, 0, 0.81725], [0, 0, 1, 0.19145], [0, 1, 0, -0.005491], [0, 0, 0, 1]],
        Slist=Slist,
        Mlist=Mlist,
        Glist=[spatial_inertia(i[:3], i[3]) for i in inertias],
        gravity=[0.0, 0.0, -9.81],
        q_limits=np.tile([-2 * math.pi, 2 * math.pi], (6, 1)),
        qd_limits=np.full(6, math.pi),
        tau_limits=[150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
        damping=[1.0, 1.0, 1.0, 0.1, 0.1, 0.1],
        home=[0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0],
        joint_names=[f"{j}_joint" for j in ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")],
        link_names=["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"],
    )


DESCRIPTIONS = Path(__file__).resolve().parent / "descriptions"


def panda(**kwargs) -> Robot:
    """The Franka Emika Panda (7 joints) from its URDF (``descriptions/panda.urdf``, Apache-2.0): the chain
    ``panda_link0`` -> ``panda_hand``, the hand and fingers locked and merged into link 7.

    The URDF's limits; joint damping 1 N m s/rad (joints 1-4) and 0.1 (5-7), geared joints like the
    UR5's (the file's 0.003 is a simulator setting); ``home``: Franka's "ready" pose. ``kwargs`` go to
    :func:`from_urdf` (``gravity``, ``damping``, ``home``, ...).
    """
    kwargs.setdefault("damping", [1.0, 1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    kwargs.setdefault("home", [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])
    return from_urdf(DESCRIPTIONS / "panda.urdf", base_link="panda_link0", tip_link="panda_hand", **kwargs)


def ur10(**kwargs) -> Robot:
    """The Universal Robots UR10 (6 joints) from its URDF (``descriptions/ur10.urdf``, BSD): ``base_link`` ->
    ``tool0``, the URDF's limits, damping as the UR5's, ``home`` elbow up like the UR5's."""
    kwargs.setdefault("damping", [1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    kwargs.setdefault("home", [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
    return from_urdf(DESCRIPTIONS / "ur10.urdf", base_link="base_link", tip_link="tool0", **kwargs)


#: The shipped robots by name.
ROBOTS = {"planar_2r": planar_2r, "planar_3r": planar_3r, "ur5": ur5, "panda": panda, "ur10": ur10}
