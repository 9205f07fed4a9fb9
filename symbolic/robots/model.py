"""Robots as data: the arguments the Modern Robotics library takes, validated.

A :class:`Robot` holds the home configuration ``M``, the space screw axes
``Slist``, the link frames ``Mlist`` (each relative to the previous one; link
frames at the links' centres of mass), the spatial inertias ``Glist``, gravity
and the joint limits. A new robot is one ``Robot(...)`` literal.

**Symbols.** SymPy (or SymEngine) symbols and expressions may stand for any number of ``M``, ``Slist``'s
``v`` rows (the axes' positions), ``Mlist``, ``Glist``, ``gravity`` and ``damping``; the limits and the axes'
directions stay numbers. Such a robot holds those six arrays as frozen object arrays of SymPy expressions
(a numeric robot's are frozen float arrays, as ever); :func:`~mr_gym.symbolic.derive` takes it and
:meth:`Robot.subs` gives numbers back.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
import warnings
from dataclasses import dataclass, field
from functools import reduce

import numpy as np

from .._backend import is_symbolic, sympy_backend
from ..checks import LARGEST, decide_zero
from ..rigid_motions import distance_to_so3

__all__ = ["MAX_NAME", "MIN_INERTIA_RATIO", "Robot", "UncheckedWarning", "axis_point", "mass_matrices",
           "revolute_joints", "spatial_inertia", "wrapping_joints"]  # fmt: skip


_NAME = re.compile(r"[A-Za-z0-9_.\-]+")
#: the longest robot, joint or link name (a robot's name is part of its cache file's name)
MAX_NAME = 200
#: ``M(q)`` must have ``lambda_min > MIN_INERTIA_RATIO * lambda_max`` at every configuration tried: below that
#: forward dynamics ``M^-1 (tau - h)`` loses every digit (a moving body without mass or inertia)
MIN_INERTIA_RATIO = 1e-12
#: the check a symbolic robot always leaves to :meth:`Robot.subs` (it samples ``M(q)`` at numbers)
MASS_MATRIX_UNCHECKED = "M(q) positive definite at sample configurations (needs numbers: Robot.subs checks it)"
_MODEL_ARRAYS = ("M", "Slist", "Mlist", "Glist", "gravity", "damping")  # the fields that may hold symbols


class UncheckedWarning(UserWarning):
    """A symbolic robot's check that SymPy could not decide (a mass not known to be positive): accepted, and
    listed in :attr:`Robot.unchecked`."""


def spatial_inertia(I_b, mass):
    """The body-frame 6x6 spatial inertia ``G_b = [[I_b, 0], [0, m I]]`` at the centre of mass (ch 8, eq 8.32);
    an object array of SymPy expressions if ``I_b`` or ``mass`` holds a symbol."""
    if _holds_symbols(I_b) or _holds_symbols(mass):
        I_b = _symbolic(I_b, None, "I_b")
        if I_b.shape == (3,):
            I_b = np.diag(I_b)
        if I_b.shape != (3, 3):
            raise ValueError(f"I_b must be a 3x3 inertia matrix or its 3 principal moments; got shape {I_b.shape}")
        G = np.full((6, 6), sympy_backend().lib.Integer(0), dtype=object)
        G[:3, :3] = I_b
        G[3:, 3:] = _symbolic(mass, (), "mass")[()] * np.eye(3, dtype=int)
        return G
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
    return np.linalg.norm(np.asarray(np.asarray(Slist)[:3], dtype=float), axis=0) > 0.5


def wrapping_joints(Slist, low, high) -> np.ndarray:
    """Which joints wrap: revolute (:func:`revolute_joints`) with a range ``high - low`` of a full turn, so that
    their angle lives on the circle and is kept within one turn (ch 2.3.1: a revolute joint's C-space is S^1);
    the other joints stop at their limits."""
    return revolute_joints(Slist) & (np.asarray(high) - np.asarray(low) >= 2 * math.pi - 1e-9)


def axis_point(S) -> np.ndarray:
    """The point of a revolute screw axis ``S = (omega, v)`` nearest the origin: ``q = omega x v``, since
    ``v = -omega x q`` (ch 3.3.2, ch 4.1.1) and ``omega x (-omega x q) = q - (omega . q) omega`` for
    ``|omega| = 1``; SymPy expressions for a symbolic ``S``."""
    S = np.asarray(S)
    return np.cross(*np.split(S if S.dtype == object else S.astype(float), 2))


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
    try:
        a = np.array(a, dtype=float)
    except (TypeError, RuntimeError):  # a SymPy or SymEngine symbol
        raise ValueError(
            f"{name} must be numbers (symbols may stand for lengths, masses, inertias, gravity and damping only)"
        ) from None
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


def _symbolic(a, shape, name):
    """``a`` as an object array of SymPy expressions (SymEngine ones converted; numbers exact where they are
    small fractions, as :mod:`~mr_gym.symbolic._backend` makes them), of ``shape`` (``None``: any), frozen; its
    numeric entries finite and within :data:`LARGEST`."""
    sp = sympy_backend()
    try:
        a = np.array(a, dtype=object)
        out = np.empty(a.shape, dtype=object)
        for k, e in np.ndenumerate(a):
            out[k] = sp.exact(sp.lib.sympify(e))
    except (TypeError, ValueError, sp.lib.SympifyError) as exc:
        raise ValueError(f"{name} must be numbers or SymPy expressions; got {a!r:.200}") from exc
    if shape is not None and out.shape != shape:
        raise ValueError(f"{name} must have shape {shape}; got {out.shape}")
    for e in out.flat:
        if e.free_symbols:
            continue
        try:
            v = complex(e)
        except TypeError:
            v = complex(math.nan)
        if v.imag != 0 or not math.isfinite(v.real) or abs(v.real) > LARGEST:
            raise ValueError(f"{name} has the entry {e}: its numbers must be real, finite and at most {LARGEST:g}")
    out.setflags(write=False)
    return out


def _holds_symbols(a) -> bool:
    """Whether ``a`` holds a SymPy or SymEngine symbol (tried as floats first: the numeric robot's way)."""
    try:
        np.asarray(a, dtype=float)
    except (TypeError, RuntimeError):  # SymPy's and SymEngine's "cannot convert to float"
        return is_symbolic(a)
    except ValueError:  # a ragged array: the shape checks name it
        return False
    return False


def _zero(a):
    """Whether every entry of an object array is identically zero (:func:`~mr_gym.symbolic.checks.decide_zero`):
    ``True``, ``False`` (one is not) or ``None`` (undecided)."""
    return _all(decide_zero(e, tol=1e-9) for e in np.ravel(a))


def _sign(e, test):
    """``e.is_positive`` (``test="positive"``) or ``e.is_nonnegative``, asked of ``e`` and of its expansion:
    ``True``, ``False`` or ``None`` (SymPy cannot tell: declare the symbols ``positive=True``)."""
    import sympy as sp

    state = getattr(e, f"is_{test}")
    return getattr(sp.expand(e), f"is_{test}") if state is None else state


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

    With symbols (module doc): :attr:`symbols` names them, the checks are decided in SymPy
    (:meth:`_validate_symbolic`; what cannot be is in :attr:`unchecked`, with an :class:`UncheckedWarning`),
    :meth:`subs` gives numbers, and what needs numbers (:meth:`key`, so ``compile_model``) says so.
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
    #: the SymPy symbols the robot's arrays hold, by name (empty for a numeric robot)
    symbols: tuple = field(default=(), init=False, repr=False)
    #: the checks a symbolic robot was accepted without (:class:`UncheckedWarning`; empty for a numeric robot)
    unchecked: tuple[str, ...] = field(default=(), init=False, repr=False)

    def __post_init__(self):
        name = self.name
        if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name or len(name) > MAX_NAME:
            raise ValueError(
                f"name must be a string of at most {MAX_NAME} letters, digits, '_', '-' or '.' (it names the "
                f"robot's cache file); got {name!r:.240}"
            )
        symbolic = any(_holds_symbols(getattr(self, k)) for k in _MODEL_ARRAYS)
        freeze = _symbolic if symbolic else _frozen
        S = np.array(self.Slist, dtype=object if symbolic else float)
        if S.ndim != 2 or S.shape[0] != 6 or S.shape[1] < 1:
            raise ValueError(f"Slist must be 6 x n with n >= 1; got shape {S.shape}")
        n = S.shape[1]
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        put("Slist", freeze(S, (6, n), "Slist"))
        put("M", freeze(self.M, (4, 4), "M"))
        put("Mlist", freeze(self.Mlist, (n + 1, 4, 4), "Mlist"))
        put("Glist", freeze(self.Glist, (n, 6, 6), "Glist"))
        put("gravity", freeze(self.gravity, (3,), "gravity"))
        lim = np.tile([-math.pi, math.pi], (n, 1)) if self.q_limits is None else self.q_limits
        put("q_limits", _frozen(lim, (n, 2), "q_limits"))
        put("qd_limits", _frozen(np.full(n, 10.0) if self.qd_limits is None else self.qd_limits, (n,), "qd_limits"))
        put("tau_limits", _frozen(np.full(n, 10.0) if self.tau_limits is None else self.tau_limits, (n,), "tau_limits"))
        dtype = object if symbolic else float
        b = np.zeros(n) if self.damping is None else np.broadcast_to(np.asarray(self.damping, dtype=dtype), (n,))
        put("damping", freeze(b, (n,), "damping"))
        if self.home is not None:
            put("home", _frozen(self.home, (n,), "home"))
        put("joint_names", _names(self.joint_names, n, "joint"))
        put("link_names", _names(self.link_names, n, "link"))
        if symbolic:
            self._validate_symbolic()
            return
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
            _check_moments(i, np.linalg.eigvalsh(G[:3, :3]))
        self._validate_limits()

    def _validate_limits(self):
        if np.any(self.q_limits[:, 0] >= self.q_limits[:, 1]):
            raise ValueError("q_limits rows must be [low, high] with low < high")
        if np.any(self.qd_limits <= 0) or np.any(self.tau_limits <= 0):
            raise ValueError("qd_limits and tau_limits must be positive")
        if np.any(self.damping < 0):
            raise ValueError("damping must be non-negative")
        if self.home is not None and np.any((self.home < self.q_limits[:, 0]) | (self.home > self.q_limits[:, 1])):
            raise ValueError("home must lie within q_limits")

    def _validate_symbolic(self):
        """:meth:`_validate`'s checks for a robot with symbols, decided in SymPy: an identity (``M`` the product
        of ``Mlist``, a rotation's ``R^T R = 1``) by :func:`~mr_gym.symbolic.checks.decide_zero`, a sign (a
        positive mass) by SymPy's assumptions. A check shown false is a ``ValueError``; one SymPy cannot decide
        is accepted with an :class:`UncheckedWarning` and listed in :attr:`unchecked`, as is the mass matrix's
        (it needs numbers: :meth:`subs`)."""
        symbols = set().union(*(e.free_symbols for k in _MODEL_ARRAYS for e in getattr(self, k).flat))
        object.__setattr__(self, "symbols", tuple(sorted(symbols, key=lambda s: s.name)))
        undecided = []

        def require(state, message, what):
            if state is False:
                raise ValueError(message)
            if state is None:
                undecided.append(what)

        w = self.Slist[:3]
        if any(e.free_symbols for e in w.flat):
            raise ValueError("Slist's rows 1-3 (the joint axes' directions) must be numbers; symbols may stand in v")
        for i, nw in enumerate(np.linalg.norm(w.astype(float), axis=0)):
            v = self.Slist[3:, i]
            unit = True if abs(nw - 1) < 1e-6 else _zero(v @ v - 1) if nw < 1e-12 else False
            require(unit, f"Slist column {i} is not a unit screw axis (|omega| = 1, or omega = 0 and |v| = 1)",
                    f"Slist column {i}: |v| = 1")  # fmt: skip
        for name, T in [("M", self.M)] + [(f"Mlist[{i}]", T) for i, T in enumerate(self.Mlist)]:
            R = T[:3, :3]
            rotation = _zero(np.append(R.T @ R - np.eye(3, dtype=int), T[3] - np.array([0, 0, 0, 1])))
            require(rotation, f"{name} is not a homogeneous transform", f"{name} is a homogeneous transform")
        require(_zero(reduce(np.matmul, self.Mlist) - self.M), "M must equal the product of Mlist (the "
                "end-effector's home frame)", "M is the product of Mlist")  # fmt: skip
        for i, G in enumerate(self.Glist):
            require(_zero(G - G.T), f"Glist[{i}] is not symmetric", f"Glist[{i}] is symmetric")
            require(_zero(G[:3, 3:]), f"Glist[{i}] couples rotation and translation: link frames must sit at the "
                    "centre of mass", f"Glist[{i}]'s frame at the centre of mass")  # fmt: skip
            if _zero(G) is True:  # a massless body: allowed
                continue
            m = G[3, 3]
            positive = _sign(m, "positive")
            mass = False if positive is False else _zero(G[3:, 3:] - m * np.eye(3, dtype=int)) and positive
            require(mass, f"Glist[{i}] must have a positive mass m I in its lower-right block",
                    f"Glist[{i}]'s mass {m} > 0")  # fmt: skip
            inertia = G[:3, :3]
            if not any(e.free_symbols for e in inertia.flat):
                _check_moments(i, np.linalg.eigvalsh(inertia.astype(float)))
            elif _zero(inertia - np.diag(np.diag(inertia))) is True:  # principal moments: decide their signs
                d = np.diag(inertia)
                require(_all(_sign(e, "nonnegative") for e in d),
                        f"Glist[{i}] has a rotational inertia that is not positive semi-definite",
                        f"Glist[{i}]'s principal moments >= 0")  # fmt: skip
                require(_all(_sign(d[a] + d[b] - d[c], "nonnegative") for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1))),
                        f"Glist[{i}]'s principal moments {d.tolist()} violate the triangle inequality I1 + I2 >= I3",
                        f"Glist[{i}]'s principal moments meet the triangle inequality")  # fmt: skip
            else:
                undecided.append(f"Glist[{i}]'s rotational inertia positive semi-definite, triangle inequality")
        require(_all(_sign(b, "nonnegative") for b in self.damping), "damping must be non-negative",
                "damping >= 0")  # fmt: skip
        self._validate_limits()
        if undecided:
            warnings.warn(
                f"robot {self.name!r}: SymPy cannot decide {undecided}; accepted unchecked (Robot.unchecked lists "
                "them; symbols declared positive=True or real=True decide more)",
                UncheckedWarning,
                stacklevel=4,
            )
        object.__setattr__(self, "unchecked", (*undecided, MASS_MATRIX_UNCHECKED))

    @property
    def is_symbolic(self) -> bool:
        """Whether the robot holds symbols (:attr:`symbols`); such a robot is derived symbolically only."""
        return bool(self.symbols)

    def require_numeric(self, what: str):
        """A ``ValueError`` if the robot holds symbols, saying that ``what`` needs numbers and how to give them."""
        if self.symbols:
            names = ", ".join(s.name for s in self.symbols)
            raise ValueError(
                f"{what} needs a numeric robot, and {self.name!r} holds the symbols {names}: substitute numbers "
                f"first, robot.subs({{{self.symbols[0].name!r}: 1.0, ...}}) (a numeric Robot)"
            )

    def subs(self, values) -> Robot:
        """This robot with ``values`` (a dict: symbol, SymPy or SymEngine, or its name -> a number or an
        expression) put for its symbols; numeric, and validated in full (:meth:`_check_mass_matrix` too), once no
        symbol is left."""
        if not isinstance(values, dict):
            raise ValueError(f"values must be a dict of symbols (or their names) to numbers; got {values!r:.200}")
        sp = sympy_backend().lib
        by_name = {s.name: s for s in self.symbols}
        unknown = [str(k) for k in values if str(k) not in by_name]
        if unknown:
            raise ValueError(f"values names {unknown}, not among robot {self.name!r}'s symbols {sorted(by_name)}")
        put = {by_name[str(k)]: sp.sympify(v) for k, v in values.items()}
        out = {k: np.vectorize(lambda e: e.xreplace(put), otypes=[object])(getattr(self, k)) for k in _MODEL_ARRAYS}
        if not any(e.free_symbols for a in out.values() for e in a.flat):
            out = {k: a.astype(float) for k, a in out.items()}
        return dataclasses.replace(self, **out)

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
        """A hash of everything that determines the robot's equations (the compile cache key); numeric robots
        only (:meth:`require_numeric`)."""
        self.require_numeric("compile_model (Robot.key, the compile cache key)")
        h = hashlib.sha256(self.name.encode())
        for a in (self.M, self.Slist, self.Mlist, self.Glist, self.gravity):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    def __reduce__(self):
        return (_rebuild, ({f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init},))

    def __repr__(self):
        symbols = f", symbols=[{', '.join(s.name for s in self.symbols)}]" if self.symbols else ""
        return f"Robot({self.name!r}, n={self.n}{symbols})"


def _check_moments(i, moments):
    """Refuse link ``i``'s principal moments (ascending) if negative or against the triangle inequality."""
    scale = max(moments.max(), 1e-300)
    if moments.min() < -1e-12 * scale:
        raise ValueError(f"Glist[{i}] has a rotational inertia that is not positive semi-definite")
    if moments[0] + moments[1] < moments[2] * (1 - 1e-9) - 1e-12:
        raise ValueError(
            f"Glist[{i}]'s principal moments {moments.tolist()} violate the triangle inequality "
            "I1 + I2 >= I3 that every rigid body's satisfy"
        )


def _all(states):
    """Three-valued ``and``: ``False`` if one is, else ``None`` if one is undecided, else ``True``."""
    states = list(states)
    return False if False in states else None if None in states else True


def _rebuild(d):
    return Robot(**d)
