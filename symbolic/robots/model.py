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

import numpy as np

from ..checks import LARGEST
from ..rigid_motions import distance_to_so3

__all__ = ["MAX_NAME", "MIN_INERTIA_RATIO", "Robot", "axis_point", "mass_matrices", "revolute_joints",
           "spatial_inertia", "wrapping_joints"]  # fmt: skip


_NAME = re.compile(r"[A-Za-z0-9_.\-]+")
#: the longest robot, joint or link name (a robot's name is part of its cache file's name)
MAX_NAME = 200
#: ``M(q)`` must have ``lambda_min > MIN_INERTIA_RATIO * lambda_max`` at every configuration tried: below that
#: forward dynamics ``M^-1 (tau - h)`` loses every digit (a moving body without mass or inertia)
MIN_INERTIA_RATIO = 1e-12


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


def revolute_joints(Slist) -> np.ndarray:
    """Which joints of a screw list ``Slist`` (6, n) are revolute: ``S = (omega, v)`` with ``|omega| = 1``; a
    prismatic joint's is ``(0, v)`` with ``|v| = 1`` (ch 3.3.2, ch 4.1.1)."""
    return np.linalg.norm(np.asarray(Slist, dtype=float)[:3], axis=0) > 0.5


def wrapping_joints(Slist, low, high) -> np.ndarray:
    """Which joints wrap: revolute (:func:`revolute_joints`) with a range ``high - low`` of a full turn, so that
    their angle lives on the circle and is kept within one turn (ch 2.3.1: a revolute joint's C-space is S^1);
    the other joints stop at their limits."""
    return revolute_joints(Slist) & (np.asarray(high) - np.asarray(low) >= 2 * math.pi - 1e-9)


def axis_point(S) -> np.ndarray:
    """The point of a revolute screw axis ``S = (omega, v)`` nearest the origin: ``q = omega x v``, since
    ``v = -omega x q`` (ch 3.3.2, ch 4.1.1) and ``omega x (-omega x q) = q - (omega . q) omega`` for
    ``|omega| = 1``."""
    S = np.asarray(S, dtype=float)
    return np.cross(S[:3], S[3:])


def mass_matrices(Mlist, Glist, Slist, qs) -> np.ndarray:
    """``M(q)`` at each row of ``qs`` (K, n), as ``sum_i J_i^T G_i J_i`` (ch 8, eq 8.37), ``J_i`` the body
    Jacobian of link ``i``'s frame: the space Jacobian's columns up to ``i`` (eq 5.11) moved into the frame
    ``T_si = e^{[S_1] q_1} ... e^{[S_i] q_i} M_i`` by ``[Ad_{T_si^-1}]``; NumPy, every configuration at once."""
    Mlist, Glist, Slist = (np.asarray(a, dtype=float) for a in (Mlist, Glist, Slist))
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    K, n = qs.shape
    R, p = np.broadcast_to(np.eye(3), (K, 3, 3)), np.zeros((K, 3))  # e^{[S_1] q_1} ... e^{[S_j] q_j}
    Js = np.zeros((K, 6, n))
    home = np.eye(4)
    out = np.zeros((K, n, n))
    for j in range(n):
        w, v = Slist[:3, j], Slist[3:, j]
        Rw = R @ w
        Js[:, :3, j], Js[:, 3:, j] = Rw, np.cross(p, Rw) + R @ v  # [Ad_T] S_j (Definition 3.20)
        t = qs[:, j, None, None]
        W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        Re = np.eye(3) + np.sin(t) * W + (1 - np.cos(t)) * (W @ W)  # Proposition 3.25
        pe = (t * np.eye(3) + (1 - np.cos(t)) * W + (t - np.sin(t)) * (W @ W)) @ v
        R, p = R @ Re, p + (R @ pe[..., None])[..., 0]
        home = home @ Mlist[j]
        Ri, pi = R @ home[:3, :3], p + (R @ home[:3, 3])  # link j's frame T_sj
        wb = np.swapaxes(Ri, 1, 2) @ Js[:, :3, : j + 1]  # [Ad_{T^-1}]: (R^T w, R^T (v - p x w))
        vb = np.swapaxes(Ri, 1, 2) @ (Js[:, 3:, : j + 1] - np.cross(pi[:, :, None], Js[:, :3, : j + 1], axis=1))
        Jb = np.concatenate([wb, vb], axis=1)
        out[:, : j + 1, : j + 1] += np.swapaxes(Jb, 1, 2) @ Glist[j] @ Jb
    return out


def _frozen(a, shape, name):
    a = np.array(a, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}; got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite entries")
    if a.size and np.abs(a).max() > LARGEST:
        raise ValueError(
            f"{name} has an entry of size {np.abs(a).max():.3g}, beyond {LARGEST:g}: the model's equations "
            "would leave the finite numbers"
        )
    a.setflags(write=False)
    return a


def _names(names, n, kind):
    """``names`` (n strings, distinct, each at most :data:`MAX_NAME` long) as a tuple; ``None``: kind1 ... kindn."""
    if names is None:
        return tuple(f"{kind}{i + 1}" for i in range(n))
    if isinstance(names, str) or not all(isinstance(x, str) for x in names) or len(names) != n:
        raise ValueError(f"{kind}_names must be {n} strings (one a joint); got {names!r:.200}")
    names = tuple(names)
    if len(set(names)) != n or any(not x or len(x) > MAX_NAME for x in names):
        raise ValueError(
            f"{kind}_names must be distinct, non-empty and at most {MAX_NAME} characters; got {names!r:.200}"
        )
    return names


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
    starts and targets around (``None``: anywhere within ``q_limits``). ``joint_names`` and
    ``link_names``: ``n`` names each, link ``i`` the body joint ``i`` moves (``None``: ``joint1``, ...,
    ``link1``, ...); they label the robot only (not part of :meth:`key`).

    Construction refuses what would give a wrong or non-finite model: entries beyond 1e12
    (:data:`~mr_gym.symbolic.checks.LARGEST`), and a mass matrix that is singular or nearly so
    (:data:`MIN_INERTIA_RATIO`) at any of a few configurations, naming the joint whose links carry no inertia.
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
    joint_names: tuple[str, ...] | None = None
    link_names: tuple[str, ...] | None = None

    def __post_init__(self):
        name = self.name
        if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name or len(name) > MAX_NAME:
            raise ValueError(
                f"name must be a string of at most {MAX_NAME} letters, digits, '_', '-' or '.' (it names the "
                f"robot's cache file); got {name!r:.240}"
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
        put("joint_names", _names(self.joint_names, n, "joint"))
        put("link_names", _names(self.link_names, n, "link"))
        self._validate()
        self._check_mass_matrix()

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

    def _check_mass_matrix(self):
        """Refuse a singular or nearly singular ``M(q)`` (:func:`mass_matrices` at ``q = 0``, ``home`` and 8
        configurations drawn within the limits): forward dynamics would be NaN or noise. A massless link is
        fine where the links after it give its joint inertia to move."""
        lim = np.clip(self.q_limits, -math.pi, math.pi)
        qs = np.vstack([np.clip(np.zeros(self.n), lim[:, 0], lim[:, 1]),
                        np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], (8, self.n))])  # fmt: skip
        if self.home is not None:
            qs = np.vstack([qs, self.home])
        values, vectors = np.linalg.eigh(mass_matrices(self.Mlist, self.Glist, self.Slist, qs))
        k = int(np.argmin(values[:, 0] / np.maximum(values[:, -1], 1e-300)))
        low, high = values[k, 0], values[k, -1]
        if high > 0 and low > MIN_INERTIA_RATIO * high:
            return
        j = int(np.argmax(np.abs(vectors[k, :, 0])))  # the joint the (near) null motion turns most
        massless = [self.link_names[i] for i in range(j, self.n) if not np.any(self.Glist[i])]
        raise ValueError(
            f"the mass matrix M(q) is singular or nearly so (eigenvalues {low:.3g} to {high:.3g} at q = "
            f"{np.round(qs[k], 3).tolist()}): joint {j} ({self.joint_names[j]!r}) moves almost no mass or inertia; "
            f"give link {self.link_names[j]!r} (or a link after it) a mass and inertia"
            + (f" (massless links it moves: {massless})" if massless else "")
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.Slist.shape[1]

    @property
    def is_revolute(self) -> np.ndarray:
        """``(n,)`` bool: which joints are revolute (``|omega_i| = 1``; the others prismatic, ``omega_i = 0``;
        ch 3.3.2, ch 4.1.1)."""
        return revolute_joints(self.Slist)

    @property
    def wraps(self) -> np.ndarray:
        """``(n,)`` bool: the revolute joints whose ``q_limits`` span a full turn, whose angle is wrapped
        (:func:`wrapping_joints`); the others stop at their limits."""
        return wrapping_joints(self.Slist, self.q_limits[:, 0], self.q_limits[:, 1])

    def axis_point(self, i: int) -> np.ndarray:
        """The point of joint ``i``'s axis nearest the origin at home, ``q_i = omega_i x v_i`` (from
        ``v_i = -omega_i x q_i``, ch 4.1.1; :func:`axis_point`); a prismatic joint has none (``ValueError``)."""
        if not self.is_revolute[i]:
            raise ValueError(f"joint {i} is prismatic: its screw axis (0, v) has no axis point")
        return axis_point(self.Slist[:, i])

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
