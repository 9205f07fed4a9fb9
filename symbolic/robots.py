"""Robots as data: the arguments the Modern Robotics library takes, validated.

A :class:`Robot` holds the home configuration ``M``, the space screw axes
``Slist``, the link frames ``Mlist`` (each relative to the previous one; link
frames at the links' centres of mass), the spatial inertias ``Glist``, gravity
and the joint limits. A new robot is one ``Robot(...)`` literal.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from functools import reduce
from pathlib import Path

import numpy as np

from .rigid_motions import distance_to_so3

__all__ = [
    "ROBOTS",
    "Robot",
    "from_pinocchio",
    "from_urdf",
    "panda",
    "planar_2r",
    "planar_3r",
    "spatial_inertia",
    "to_urdf",
    "ur5",
    "ur10",
]


_NAME = re.compile(r"[A-Za-z0-9_.\-]+")


def spatial_inertia(I_b, mass):
    """The body-frame 6x6 spatial inertia ``G_b = [[I_b, 0], [0, m I]]`` at the centre of mass (ch 8, eq 8.32)."""
    I_b = np.asarray(I_b, dtype=float)
    if I_b.shape == (3,):
        I_b = np.diag(I_b)
    if I_b.shape != (3, 3):
        raise ValueError(f"I_b must be a 3x3 inertia matrix or its 3 principal moments; got shape {I_b.shape}")
    G = np.zeros((6, 6))
    G[:3, :3] = I_b
    G[3:, 3:] = float(mass) * np.eye(3)
    return G


def _frozen(a, shape, name):
    a = np.array(a, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}; got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite entries")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial open chain of ``n`` one-freedom joints in Modern Robotics form.

    ``Slist`` is ``6 x n`` (columns ``S_i = (omega, v)``), ``Mlist`` has ``n + 1``
    frames ``M_{i-1,i}`` (the last places the end-effector in the last link's
    frame), ``Glist`` has ``n`` spatial inertias ``diag-block(I_b, m I)`` in the link
    frames. Limits: ``q_limits`` ``(n, 2)`` radians (or metres), ``qd_limits``
    ``(n,)`` rad/s, ``tau_limits`` ``(n,)`` N m (or N). ``damping`` ``(n,)``: the
    joints' viscous friction ``b`` (N m s/rad, or N s/m), the torque ``-b qd`` a
    simulator applies (not part of the rigid-body equations, so not of :meth:`key`).
    ``home`` ``(n,)`` or ``None``: a nominal working configuration that tasks sample
    starts and targets around (``None``: anywhere within ``q_limits``).
    """

    name: str
    M: np.ndarray
    Slist: np.ndarray
    Mlist: np.ndarray
    Glist: np.ndarray
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    q_limits: np.ndarray | None = None
    qd_limits: np.ndarray | None = None
    tau_limits: np.ndarray | None = None
    damping: np.ndarray | None = None
    home: np.ndarray | None = None
    planar: bool = False  # joints about parallel z axes, motion in the xy-plane (for drawing)

    def __post_init__(self):
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name) or ".." in self.name:
            raise ValueError(
                f"name must be a string of letters, digits, '_', '-' or '.' (it names the robot's cache file); "
                f"got {self.name!r}"
            )
        S = np.array(self.Slist, dtype=float)
        if S.ndim != 2 or S.shape[0] != 6 or S.shape[1] < 1:
            raise ValueError(f"Slist must be 6 x n with n >= 1; got shape {S.shape}")
        n = S.shape[1]
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        put("Slist", _frozen(S, (6, n), "Slist"))
        put("M", _frozen(self.M, (4, 4), "M"))
        put("Mlist", _frozen(self.Mlist, (n + 1, 4, 4), "Mlist"))
        put("Glist", _frozen(self.Glist, (n, 6, 6), "Glist"))
        put("gravity", _frozen(self.gravity, (3,), "gravity"))
        lim = np.tile([-math.pi, math.pi], (n, 1)) if self.q_limits is None else self.q_limits
        put("q_limits", _frozen(lim, (n, 2), "q_limits"))
        put("qd_limits", _frozen(np.full(n, 10.0) if self.qd_limits is None else self.qd_limits, (n,), "qd_limits"))
        put("tau_limits", _frozen(np.full(n, 10.0) if self.tau_limits is None else self.tau_limits, (n,), "tau_limits"))
        b = np.zeros(n) if self.damping is None else np.broadcast_to(np.asarray(self.damping, dtype=float), (n,))
        put("damping", _frozen(b, (n,), "damping"))
        if self.home is not None:
            put("home", _frozen(self.home, (n,), "home"))
        self._validate()

    def _validate(self):
        for i in range(self.n):
            w, v = self.Slist[:3, i], self.Slist[3:, i]
            nw = np.linalg.norm(w)
            if not (abs(nw - 1) < 1e-6 or (nw < 1e-12 and abs(np.linalg.norm(v) - 1) < 1e-6)):
                raise ValueError(f"Slist column {i} is not a unit screw axis (|omega| = 1, or omega = 0 and |v| = 1)")
        for name, T in [("M", self.M)] + [(f"Mlist[{i}]", T) for i, T in enumerate(self.Mlist)]:
            if distance_to_so3(T[:3, :3]) > 1e-6 or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-12:
                raise ValueError(f"{name} is not a homogeneous transform")
        home = reduce(np.matmul, self.Mlist)
        if np.abs(home - self.M).max() > 1e-6:
            raise ValueError("M must equal the product of Mlist (the end-effector's home frame)")
        for i, G in enumerate(self.Glist):
            if np.abs(G - G.T).max() > 1e-12:
                raise ValueError(f"Glist[{i}] is not symmetric")
            if np.abs(G[:3, 3:]).max() > 0 or np.abs(G[3:, :3]).max() > 0:
                raise ValueError(
                    f"Glist[{i}] couples rotation and translation: link frames must sit at the centre of mass"
                )
            m = G[3, 3]
            if not np.any(G):  # a massless body (a URDF's dummy link between two joints): allowed
                continue
            if m <= 0 or np.abs(G[3:, 3:] - m * np.eye(3)).max() > 1e-12:
                raise ValueError(f"Glist[{i}] must have a positive mass m I in its lower-right block")
            moments = np.linalg.eigvalsh(G[:3, :3])  # principal moments, ascending
            scale = max(moments.max(), 1e-300)
            if moments.min() < -1e-12 * scale:
                raise ValueError(f"Glist[{i}] has a rotational inertia that is not positive semi-definite")
            if moments[0] + moments[1] < moments[2] * (1 - 1e-9) - 1e-12:
                raise ValueError(
                    f"Glist[{i}]'s principal moments {moments.tolist()} violate the triangle inequality "
                    "I1 + I2 >= I3 that every rigid body's satisfy"
                )
        if np.any(self.q_limits[:, 0] >= self.q_limits[:, 1]):
            raise ValueError("q_limits rows must be [low, high] with low < high")
        if np.any(self.qd_limits <= 0) or np.any(self.tau_limits <= 0):
            raise ValueError("qd_limits and tau_limits must be positive")
        if np.any(self.damping < 0):
            raise ValueError("damping must be non-negative")
        if self.home is not None and np.any((self.home < self.q_limits[:, 0]) | (self.home > self.q_limits[:, 1])):
            raise ValueError("home must lie within q_limits")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.Slist.shape[1]

    @property
    def masses(self) -> np.ndarray:
        return self.Glist[:, 3, 3].copy()

    @property
    def link_frames_home(self) -> np.ndarray:
        """``M_{0i}``, each link's frame at the home configuration, ``(n, 4, 4)``."""
        return np.array([reduce(np.matmul, self.Mlist[: i + 1]) for i in range(self.n)])

    def key(self) -> str:
        """A hash of everything that determines the robot's equations (the compile cache key)."""
        h = hashlib.sha256(self.name.encode())
        for a in (self.M, self.Slist, self.Mlist, self.Glist, self.gravity):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    def __reduce__(self):
        return (_rebuild, (self.__dict__.copy(),))

    def __repr__(self):
        return f"Robot({self.name!r}, n={self.n})"


def _rebuild(d):
    return Robot(**d)


def _translation(x=0.0, y=0.0, z=0.0):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _rod(mass, length, radius=0.02):
    """A solid cylinder along x with its frame at the centre."""
    ixx = 0.5 * mass * radius**2
    iyy = mass * (3 * radius**2 + length**2) / 12.0
    return spatial_inertia([ixx, iyy, iyy], mass)


def _planar(name, lengths, masses, point_mass, tau_limits, gravity, damping):
    n = len(lengths)
    x = np.concatenate([[0.0], np.cumsum(lengths)])  # joint i at x[i]
    S = np.zeros((6, n))
    S[2] = 1.0
    S[4] = -x[:n]  # v = -omega x q for q = (x_i, 0, 0)
    # Link i's frame: its mass at the link's end (point mass) or centre (rod).
    com = x[1:] if point_mass else x[:n] + 0.5 * np.asarray(lengths)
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
        qd_limits=np.full(n, 4 * math.pi),
        tau_limits=tau_limits,
        damping=damping,
        planar=True,
    )


def _planar_name(base, point_mass, gravity):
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
) -> Robot:
    """A planar 2R arm in the xy-plane, joints about z; by default in a vertical plane, gravity along -y.

    ``point_mass=True`` is the book's model (Example 8.1 / Figure 8.1): masses
    ``m1``, ``m2`` at the links' far ends, whose ``M(theta)``, ``c`` and ``g`` are in
    closed form in the text. Otherwise the links are uniform rods (radius 2 cm).
    ``gravity=(0, 0, -9.81)`` lays the arm on a table (gravity along the joint axes
    does no work), like MuJoCo's Reacher. The default torque limits hold either
    arm at any angle with a margin; ``damping`` is the joints' viscous friction (N m s/rad).
    """
    name = _planar_name("planar_2r", point_mass, gravity)
    return _planar(name, [L1, L2], [m1, m2], point_mass, tau_limits, gravity, damping)


def planar_3r(
    lengths=(1.0, 0.8, 0.6),
    masses=(1.0, 0.8, 0.6),
    point_mass: bool = False,
    tau_limits=(50.0, 25.0, 10.0),
    gravity=(0.0, -9.81, 0.0),
    damping=0.05,
) -> Robot:
    """A planar 3R arm (uniform rods by default), in a vertical plane (gravity -y) unless ``gravity`` says otherwise."""
    name = _planar_name("planar_3r", point_mass, gravity)
    return _planar(name, list(lengths), list(masses), point_mass, tau_limits, gravity, damping)


def ur5() -> Robot:
    """The Universal Robots UR5 with the Modern Robotics library's parameters (``docs/ur5_parameters.md``
    in the repository: home pose, screw axes, link frames and inertias, and where they come from).

    Limits: joints +-2 pi (the arm's +-360 deg), speeds pi rad/s, torques 150 N m
    (shoulder and elbow joints) and 28 N m (wrist), the manufacturer's ratings.
    Joint damping 1 N m s/rad (shoulder and elbow) and 0.1 (wrist), as geared joints have.
    ``home``: elbow up, the wrist pointing down.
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

from .urdf import from_pinocchio, from_urdf, to_urdf  # noqa: E402 - urdf builds on Robot, defined above
