"""Chapter 6 of *Modern Robotics*: inverse kinematics.

- Analytic: the law of cosines and the planar 2R / 3R arms (both elbow branches).
- Newton-Raphson root finding and ``ikin_body`` / ``ikin_space`` exactly as the
  sheet and the Modern Robotics library state them, returning ``(theta, success)``.
- :func:`ikin`: a robust solver (damped least squares with adaptive damping,
  random restarts, angle wrapping, joint limits) for real use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._backend import NUMPY, backend_of
from .checks import check_count, check_number
from .closed_form_kernel import (
    BEYOND_THE_LINKS,
    ELBOW,
    FAR_FROM_AXIS_1,
    GEOMETRY_ROWS,
    SHOULDER,
    WRIST,
    ur_closed_form,
    ur_closed_form_checked,
)
from .ik_kernel import (
    ERR_OMEGA,
    ERR_V,
    ITERATIONS,
    LAMBDA_DOWN,
    LAMBDA_MIN,
    LAMBDA_STALL,
    LAMBDA_UP,
    RESTARTS,
    STAGNATION_ERROR,
    STAGNATION_RATIO,
    STAGNATION_WINDOW,
    SUCCESS,
    ik_batch,
    ik_one,
    ik_single,
    pcg64_seed,
    seed_sequence_words,
    transform_defects,
)
from .kinematics import fkin_body, fkin_space, jacobian_body, jacobian_space
from .rigid_motions import (
    ROTATION_TOL,
    adjoint,
    checked_transform,
    matrix_log6,
    project_to_so3,
    se3_to_vec,
    trans_inv,
)
from .threads import ThreadChoice, on_threads, thread_candidates, usable_cpus

__all__ = [
    "ClosedFormIK",
    "IKResult",
    "analytic_ik",
    "generalized_inverse",
    "ik_planar_2r",
    "ik_planar_3r",
    "ikin",
    "ikin_body",
    "ikin_space",
    "law_of_cosines",
    "left_inverse",
    "newton_raphson",
    "right_inverse",
    "ur_family_parameters",
    "wrap_angles",
]


def law_of_cosines(a, b, c):
    """The interior angle ``gamma`` opposite side ``c``: ``c^2 = a^2 + b^2 - 2ab cos(gamma)`` (ch 6.1)."""
    xp = backend_of(a, b, c)
    a, b, c = (xp.scalar(v, n) for v, n in ((a, "a"), (b, "b"), (c, "c")))
    if xp.symbolic:
        return xp.lib.acos((a**2 + b**2 - c**2) / (2 * a * b))
    if min(a, b) <= 0 or c < 0:
        raise ValueError(f"side lengths must be positive; got a={a}, b={b}, c={c}")
    cos_g = (a * a + b * b - c * c) / (2 * a * b)
    if abs(cos_g) > 1 + 1e-12:
        raise ValueError(f"no triangle has sides a={a}, b={b}, c={c}")
    return math.acos(min(1.0, max(-1.0, cos_g)))


def ik_planar_2r(x, y, L1, L2):
    """All joint solutions ``(theta1, theta2)`` placing a planar 2R tip at ``(x, y)`` (ch 6.1, Figure 6.1).

    Returns an array of shape ``(k, 2)``: ``k = 2`` (righty and lefty elbow) inside
    the workspace annulus ``|L1 - L2| <= r <= L1 + L2``, ``k = 1`` on its boundary,
    ``k = 0`` for an unreachable target.
    """
    x, y, L1, L2 = (NUMPY.scalar(v, n) for v, n in ((x, "x"), (y, "y"), (L1, "L1"), (L2, "L2")))
    if L1 <= 0 or L2 <= 0:
        raise ValueError(f"link lengths must be positive; got L1={L1}, L2={L2}")
    r = math.hypot(x, y)
    if r > L1 + L2 + 1e-12 or r < abs(L1 - L2) - 1e-12 or r == 0.0:
        return np.zeros((0, 2))
    r = min(max(r, abs(L1 - L2)), L1 + L2)
    beta = law_of_cosines(L1, L2, r)  # interior angle at the elbow
    alpha = law_of_cosines(L1, r, L2)  # angle between link 1 and the line to the target
    gamma = math.atan2(y, x)
    sols = [(gamma - alpha, math.pi - beta), (gamma + alpha, beta - math.pi)]
    if abs(sols[0][1] - sols[1][1]) < 1e-12:
        sols = sols[:1]
    return wrap_angles(np.array(sols))


def ik_planar_3r(x, y, phi, L1, L2, L3):
    """Planar 3R solutions for tip ``(x, y)`` and orientation ``phi = theta1 + theta2 + theta3`` (ch 6.1).

    The wrist point ``(x - L3 cos phi, y - L3 sin phi)`` is solved as a 2R arm.
    """
    phi = NUMPY.scalar(phi, "phi")
    L3 = NUMPY.scalar(L3, "L3")
    two = ik_planar_2r(x - L3 * math.cos(phi), y - L3 * math.sin(phi), L1, L2)
    return wrap_angles(np.column_stack([two, phi - two.sum(axis=1)])) if len(two) else np.zeros((0, 3))


def wrap_angles(theta):
    """Wrap angles into ``(-pi, pi]``."""
    t = np.asarray(theta, dtype=float)
    w = np.mod(t + math.pi, 2 * math.pi) - math.pi
    return np.where(w == -math.pi, math.pi, w)


# --------------------------------------------------------------------------- generalized inverses
def right_inverse(J):
    """``J^+ = J^T (J J^T)^{-1}`` for a wide ``J`` (n > m) of full row rank (ch 6.2)."""
    J = NUMPY.mat(J, (None, None), "J")
    return J.T @ np.linalg.inv(J @ J.T)


def left_inverse(J):
    """``J^+ = (J^T J)^{-1} J^T`` for a tall ``J`` (n < m) of full column rank (ch 6.2)."""
    J = NUMPY.mat(J, (None, None), "J")
    return np.linalg.inv(J.T @ J) @ J.T


def generalized_inverse(J, rcond: float = 1e-12):
    """``J^{-1}``, the right or the left inverse of the sheet, by the shape of ``J`` (ch 6.2).

    At or near a singularity (condition number above ``1/rcond``) those formulas
    do not exist; the Moore-Penrose pseudoinverse, their limit, is returned instead.
    """
    J = NUMPY.mat(J, (None, None), "J")
    m, n = J.shape
    s = np.linalg.svd(J, compute_uv=False)
    if s.size == 0 or s[-1] <= rcond * s[0] or min(m, n) > len(s):
        return np.linalg.pinv(J)
    if m == n:
        return np.linalg.inv(J)
    return right_inverse(J) if n > m else left_inverse(J)


# --------------------------------------------------------------------------- Newton-Raphson
def newton_raphson(f, jacobian, x_desired, theta0, tol: float = 1e-9, max_iterations: int = 50):
    """Solve ``x_desired = f(theta)`` by ``theta <- theta + J(theta)^{-1} (x_desired - f(theta))`` (ch 6.2, eq 6.7).

    ``f`` and ``jacobian`` are callables of ``theta``; non-square Jacobians use
    :func:`generalized_inverse`. Returns ``(theta, success, iterations)``.
    """
    theta = NUMPY.mat(theta0, (None,), "theta0").copy()
    xd = NUMPY.mat(x_desired, (None,), "x_desired")
    tol, max_iterations = check_number("tol", tol), check_count("max_iterations", max_iterations, 0)
    for i in range(max_iterations + 1):
        e = xd - np.asarray(f(theta), dtype=float)
        if np.linalg.norm(e) < tol:
            return theta, True, i
        if i < max_iterations:
            theta = theta + generalized_inverse(np.atleast_2d(jacobian(theta))) @ e
    return theta, False, max_iterations


def _body_error(M, Slist, theta, T):
    """``V_b = log(T(theta)^{-1} X)`` as a twist, and ``T(theta)`` (ch 6.2)."""
    Tsb = fkin_space(M, Slist, theta)
    return se3_to_vec(matrix_log6(trans_inv(Tsb) @ T)), Tsb


def _ikin(M, Xlist, T, thetalist0, eomg, ev, max_iterations, frame):
    M = checked_transform(NUMPY, M, "M")
    T = checked_transform(NUMPY, T, "T")
    X = NUMPY.mat(Xlist, (6, None), "Blist" if frame == "body" else "Slist")
    theta = NUMPY.mat(thetalist0, (X.shape[1],), "thetalist0").copy()
    eomg, ev = check_number("eomg", eomg), check_number("ev", ev)
    max_iterations = check_count("max_iterations", max_iterations, 0)
    fk, jac = (fkin_body, jacobian_body) if frame == "body" else (fkin_space, jacobian_space)
    for i in range(max_iterations + 1):
        Tsb = fk(M, X, theta)
        V = se3_to_vec(matrix_log6(trans_inv(Tsb) @ T))
        if frame == "space":
            V = adjoint(Tsb) @ V  # V_s = Ad_Tsb V_b
        if np.linalg.norm(V[:3]) <= eomg and np.linalg.norm(V[3:]) <= ev:
            return theta, True
        if i < max_iterations:
            theta = theta + generalized_inverse(jac(X, theta)) @ V
    return theta, False


def ikin_body(Blist, M, T, thetalist0, eomg: float = 1e-3, ev: float = 1e-3, max_iterations: int = 20):
    """Newton-Raphson IK in the body frame, ``theta += J_b^{-1} V_b`` with ``[V_b] = log(T(theta)^{-1} X)`` (ch 6.2, eq 6.8).

    Like the library's ``IKinBody``: returns ``(theta, success)``.
    """
    return _ikin(M, Blist, T, thetalist0, eomg, ev, max_iterations, "body")


def ikin_space(Slist, M, T, thetalist0, eomg: float = 1e-3, ev: float = 1e-3, max_iterations: int = 20):
    """Newton-Raphson IK in the space frame, ``theta += J_s^{-1} V_s``, ``V_s = Ad_{T_sb} V_b`` (ch 6.2).

    Like the library's ``IKinSpace``: returns ``(theta, success)``.
    """
    return _ikin(M, Slist, T, thetalist0, eomg, ev, max_iterations, "space")


# --------------------------------------------------------------------------- robust IK
@dataclass
class IKResult:
    """The outcome of :func:`ikin`: for a batch of poses each field has the batch's leading dimension
    (``theta`` (B, n), ``success`` (B,), ...)."""

    theta: np.ndarray
    success: bool | np.ndarray
    iterations: int | np.ndarray  # total over all attempts
    restarts: int | np.ndarray
    error_omega: float | np.ndarray  # |omega_b| of the final error twist
    error_v: float | np.ndarray  # |v_b|

    def __iter__(self):  # allows ``theta, success = ikin(...)`` like the library
        return iter((self.theta, self.success))


def ikin(
    Slist,
    M,
    T,
    theta0=None,
    *,
    eomg: float = 1e-7,
    ev: float = 1e-7,
    max_iterations: int = 60,
    restarts: int = 30,
    damping: float = 1e-4,
    joint_limits=None,
    seed=None,
    compiled: bool = True,
) -> IKResult:
    """Robust numerical IK: damped Newton-Raphson (Levenberg-Marquardt) on the body error twist (ch 6.2).

    Each step solves ``(J_b^T J_b + lambda I) dtheta = J_b^T V_b``; a step that does
    not reduce ``|V_b|`` is rejected and ``lambda`` raised, an accepted one lowers
    it, so the solver is Newton-Raphson near a solution and gradient descent near
    singularities. Angles are wrapped into ``(-pi, pi]`` (revolute joints) or
    clipped to ``joint_limits`` (an ``(n, 2)`` array of ``[low, high]``); a joint at a limit whose step
    points out of it is held there and the step solved for the others (the active set of box-constrained
    least squares). When an
    attempt stalls (``lambda`` past 1e6, or the error not halved in 4 iterations while above 1e-3) it restarts from a uniformly random configuration (drawn from
    ``np.random.default_rng(seed)``, in order). ``theta0=None`` starts from a random configuration too.

    ``T`` of shape ``(B, 4, 4)`` (and ``theta0`` ``(B, n)`` or ``None``) solves a batch in one call, pose ``b``
    exactly as ``ikin(Slist, M, T[b], theta0[b], seed=np.random.SeedSequence(seed).spawn(B)[b])`` alone, in
    parallel where it pays (:class:`~mr_gym.symbolic.threads.ThreadChoice`).

    ``compiled=True`` (the default) runs every iteration inside one numba kernel
    (:mod:`mr_gym.symbolic.ik_kernel`); ``compiled=False`` runs the same algorithm as a NumPy loop (the
    reference the kernel is tested against, iteration for iteration).
    """
    S, M, lo, hi, wrap = _chain_checked(Slist, M, joint_limits)
    n = S.shape[1]
    eomg, ev = check_number("eomg", eomg, positive=True), check_number("ev", ev, positive=True)
    max_iterations, restarts = check_count("max_iterations", max_iterations), check_count("restarts", restarts, 0)
    damping = check_number("damping", damping, positive=True)
    Ta = np.asarray(T, dtype=float) if not (isinstance(T, np.ndarray) and T.dtype == np.float64) else T
    if compiled and Ta.shape == (4, 4) and (theta0 is None or np.shape(theta0) == (n,)):
        fast = _ikin_one_fast(S, M, lo, hi, wrap, Ta, theta0, eomg, ev, max_iterations, restarts, damping, seed)
        if fast is not None:
            return fast
    Ts = _transforms(T, "T")
    batched = np.ndim(T) == 3
    B = Ts.shape[0]
    if theta0 is not None:
        theta0 = NUMPY.mat(theta0, (B, n) if batched else (n,), "theta0").reshape(B, n)
    args = (S, M, eomg, ev, max_iterations, damping, lo, hi, wrap)
    if not compiled:
        rngs = _generators(seed, B, batched)
        firsts = [_legal(t, lo, hi, wrap) for t in theta0] if theta0 is not None else [r.uniform(lo, hi) for r in rngs]
        outs = [_ikin_numpy(*args, Ts[b], firsts[b], restarts, rngs[b]) for b in range(B)]
        cols = list(zip(*outs, strict=True))
        out = _result(np.array(cols[0]), *(np.array(c) for c in cols[1:]))
    else:
        theta = np.empty((B, n)) if theta0 is None else np.array([_legal(t, lo, hi, wrap) for t in theta0])
        out = _ikin_compiled(args, Ts, theta, restarts, seed, batched, draw_first=theta0 is None)
    if batched:
        return out
    return IKResult(out.theta[0], bool(out.success[0]), int(out.iterations[0]), int(out.restarts[0]),
                    float(out.error_omega[0]), float(out.error_v[0]))  # fmt: skip


def _memo(cache: dict, values, build):
    """``build()``, once for each set of array-like ``values`` (keyed by their shapes and bytes; at most 64
    entries kept): a loop of calls on one arm checks and prepares the arm once. Values that are not numbers
    are not cached: ``build`` runs and its checks say what is wrong."""
    key = []
    try:
        for v in values:
            a = None if v is None else np.asarray(v, dtype=float)
            key.append(None if a is None else (a.shape, a.tobytes()))
    except (TypeError, ValueError):
        return build()
    key = tuple(key)
    hit = cache.get(key)
    if hit is None:
        hit = build()
        if len(cache) > 64:
            cache.clear()
        cache[key] = hit
    return hit


#: (Slist, M, joint_limits) -> their checked arrays and the joints that wrap
_CHAINS: dict = {}


def _chain_checked(Slist, M, joint_limits):
    def build():
        S = NUMPY.mat(Slist, (6, None), "Slist")
        Mc = _transforms(M, "M")[0]  # checked and projected onto SO(3) like T
        lo, hi, wrap = _limits(S, joint_limits)
        return np.ascontiguousarray(S), np.ascontiguousarray(Mc), lo, hi, wrap

    return _memo(_CHAINS, (Slist, M, joint_limits), build)


def _ikin_one_fast(S, M, lo, hi, wrap, T, theta0, eomg, ev, max_iterations, restarts, damping, seed):
    """One pose, the common case in one kernel call (first attempt and restarts): ``T`` an exact transform,
    ``theta0`` given (or drawn). ``None`` when ``T`` needs checking or projecting (the general path does it)."""
    n = S.shape[1]
    theta = np.empty(n) if theta0 is None else np.array(theta0, dtype=float)
    out, defects = np.empty(5), np.empty(4)
    Tc = T if T.flags.c_contiguous else np.ascontiguousarray(T)
    state, entropy, generator = _stream(seed) if (restarts or theta0 is None) else (_UNSEEDED, _NO_WORDS, None)
    code = ik_single(S, M, Tc, theta, restarts, state, entropy, theta0 is None, lo, hi, wrap, eomg, ev,
                     max_iterations, damping, ROTATION_TOL, defects, out)  # fmt: skip
    if code == 2:
        raise ValueError("theta0 contains NaN or infinite entries")
    if code:
        return None
    _advance(generator, state)
    return IKResult(theta, bool(out[SUCCESS]), int(out[ITERATIONS]), int(out[RESTARTS]), float(out[ERR_OMEGA]),
                    float(out[ERR_V]))  # fmt: skip


#: a stream not seeded yet (the kernel seeds it from the entropy words at its first draw), and no words
_UNSEEDED, _NO_WORDS = np.zeros(4, np.uint64), np.zeros(0, np.uint64)


def _words(x) -> list:
    """A non-negative integer's 32-bit words, least significant first (SeedSequence's coercion)."""
    x, out = int(x), []
    while True:
        out.append(x & 0xFFFFFFFF)
        x >>= 32
        if not x:
            return out


def _entropy_words(seq: np.random.SeedSequence):
    """The assembled entropy of ``seq`` as the kernel's words (uint64, each < 2^32), as SeedSequence mixes it:
    its entropy's words, padded to the pool when a spawn key follows, then the spawn key's words; ``None``
    when it is not the plain kind the kernel mixes (another pool size, an entropy array)."""
    ent = seq.entropy
    if seq.pool_size != 4 or not (isinstance(ent, int) or (isinstance(ent, (list, tuple)) and
                                                            all(isinstance(e, int) for e in ent))):  # fmt: skip
        return None
    run = [w for e in (ent if isinstance(ent, (list, tuple)) else [ent]) for w in _words(e)]
    spawn = [w for k in seq.spawn_key for w in _words(k)]
    if spawn and len(run) < 4:
        run += [0] * (4 - len(run))
    return np.array(run + spawn, np.uint64)


def _stream(seed):
    """The kernel's stream of ``np.random.default_rng(seed)``: a PCG64 state (uint64[4]), the entropy words
    it is seeded from at its first draw, and the Generator to advance afterwards when ``seed`` is one (its
    PCG64 state read, used and written back: the draws are its own; another bit generator seeds a fresh
    stream from four of its words). A plain integer seed costs no SeedSequence object."""
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        return np.zeros(4, np.uint64), np.array(_words(seed), np.uint64), None
    if isinstance(seed, np.random.Generator):
        bitgen = seed.bit_generator
        if isinstance(bitgen, np.random.PCG64):
            st, mask = bitgen.state["state"], (1 << 64) - 1
            state = np.array([st["state"] >> 64, st["state"] & mask, st["inc"] >> 64, st["inc"] & mask], np.uint64)
            return state, _NO_WORDS, seed
        seed = np.random.SeedSequence(seed.integers(0, 2**63, 4).tolist())
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)  # checks the seed
    words = _entropy_words(seq)
    if words is not None:
        return np.zeros(4, np.uint64), words, None
    state = np.empty(4, np.uint64)  # seeded here, as NumPy does
    pcg64_seed(seq.generate_state(4, np.uint64), state)
    return state, _NO_WORDS, None


def _advance(generator, state):
    """Write a used stream's state back into the Generator it was read from (``None``: nothing to do)."""
    if generator is not None:
        st = dict(generator.bit_generator.state)
        st["state"] = {"state": int(state[0]) << 64 | int(state[1]), "inc": int(state[2]) << 64 | int(state[3])}
        generator.bit_generator.state = st


def _result(theta, success, iterations, restarts, wo, wv) -> IKResult:
    return IKResult(theta, success.astype(bool), iterations.astype(int), restarts.astype(int), wo, wv)


def _transforms(T, name) -> np.ndarray:
    """``T`` as (B, 4, 4) float64, each a homogeneous transform (checked in one compiled pass; a defect goes
    to :func:`checked_transform` for its message); rotations off SO(3) by more than 1e-12 are projected."""
    a = np.asarray(T, dtype=float) if not isinstance(T, np.ndarray) or T.dtype != np.float64 else T
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        checked_transform(NUMPY, T, name)  # raises with the shape
        raise ValueError(f"{name} must have shape (4, 4) or (B, 4, 4); got {np.shape(T)}")
    a = np.ascontiguousarray(a)
    defects = np.empty((a.shape[0], 4))
    transform_defects(a, defects)
    bad = (defects[:, 0] < 1) | (defects[:, 1] > ROTATION_TOL) | (defects[:, 2] > ROTATION_TOL) | (defects[:, 3] <= 0)
    for b in np.flatnonzero(bad):
        checked_transform(NUMPY, a[b], name if a.shape[0] == 1 else f"{name}[{b}]")
    off = defects[:, 2] > 1e-12
    if off.any():
        a = a.copy()
        for b in np.flatnonzero(off):
            a[b, :3, :3] = project_to_so3(a[b, :3, :3])
    return a


def _limits(S, joint_limits):
    n = S.shape[1]
    if joint_limits is None:
        lo, hi = np.full(n, -math.pi), np.full(n, math.pi)
    else:
        lim = NUMPY.mat(joint_limits, (n, 2), "joint_limits")
        lo, hi = np.ascontiguousarray(lim[:, 0]), np.ascontiguousarray(lim[:, 1])
        if np.any(lo >= hi):
            raise ValueError("joint_limits rows must be [low, high] with low < high")
    revolute = np.linalg.norm(S[:3], axis=0) > 0.5
    wrap = revolute & (hi - lo >= 2 * math.pi - 1e-9)
    return lo, hi, wrap


def _legal(theta, lo, hi, wrap):
    theta = np.where(wrap, wrap_angles(theta), theta)
    return np.clip(theta, lo, hi)


def _generators(seed, B, batched):
    """One generator a pose: ``default_rng(seed)`` alone; pose ``b`` of a batch from ``SeedSequence(seed)``'s
    ``b``-th child (a Generator as ``seed`` is used as it is for a single pose)."""
    if not batched:
        return [np.random.default_rng(seed)]
    return [np.random.default_rng(child) for child in _children(seed, B)]


def _children(seed, B):
    """``SeedSequence(seed).spawn(B)``: the seeds of a batch's poses (a Generator's own SeedSequence)."""
    if isinstance(seed, np.random.Generator):
        seed = seed.bit_generator.seed_seq if hasattr(seed.bit_generator, "seed_seq") else None
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return seq.spawn(B)


def _ikin_numpy(S, M, eomg, ev, max_iterations, damping, lo, hi, wrap, T, theta, restarts, rng):
    """The NumPy reference loop; returns ``(theta, success, iterations, restarts, |omega_b|, |v_b|)``."""
    n = S.shape[1]
    total = 0
    best = None
    for attempt in range(restarts + 1):
        if attempt:
            theta = rng.uniform(lo, hi)
        V, Tsb = _body_error(M, S, theta, T)
        err = float(np.linalg.norm(V))
        lam = damping
        history = [math.inf] * STAGNATION_WINDOW
        for it in range(max_iterations):
            if np.linalg.norm(V[:3]) <= eomg and np.linalg.norm(V[3:]) <= ev:
                break
            k = it % STAGNATION_WINDOW
            if err > STAGNATION_ERROR and err > STAGNATION_RATIO * history[k]:
                break  # stalled: no real progress for a while
            history[k] = err
            total += 1
            Jb = adjoint(trans_inv(Tsb)) @ jacobian_space(S, theta)
            JtJ = Jb.T @ Jb
            g = Jb.T @ V
            while True:
                K = JtJ + lam * np.eye(n)
                step = np.linalg.solve(K, g)
                fixed = ~wrap & (((theta <= lo) & (step < 0)) | ((theta >= hi) & (step > 0)))
                if fixed.any():  # joints pushed past a limit stay there; the step is solved for the others
                    K[fixed, :] = 0.0
                    K[:, fixed] = 0.0
                    K[fixed, fixed] = 1.0
                    step = np.linalg.solve(K, np.where(fixed, 0.0, g))
                cand = _legal(theta + step, lo, hi, wrap)
                Vc, Tc = _body_error(M, S, cand, T)
                ec = float(np.linalg.norm(Vc))
                if ec < err:
                    theta, V, Tsb, err = cand, Vc, Tc, ec
                    lam = max(lam / LAMBDA_DOWN, LAMBDA_MIN)
                    break
                lam *= LAMBDA_UP
                if lam > LAMBDA_STALL:
                    break
            if lam > LAMBDA_STALL:
                break  # stalled: a local minimum or a joint limit
        wo, wv = float(np.linalg.norm(V[:3])), float(np.linalg.norm(V[3:]))
        if best is None or err < best[1]:
            best = (theta.copy(), err, wo, wv)
        if wo <= eomg and wv <= ev:
            return theta, True, total, attempt, wo, wv
    theta, _, wo, wv = best
    return theta, False, total, restarts, wo, wv


#: (n, batch size's bit length) -> the ThreadChoice that runs batched solves of that size
_CHOICES: dict = {}


def _batch_kernel(n: int, B: int):
    key = (n, B.bit_length())
    if key not in _CHOICES:
        counts = thread_candidates(usable_cpus()) if B >= 64 else [1]
        builds = {k: on_threads(ik_batch[True], k) if k > 1 else ik_batch[False] for k in counts}
        _CHOICES[key] = ThreadChoice(builds, window=1, span=0.0)
    return _CHOICES[key]


def _streams(seed, B, batched):
    """The kernel's streams for a call, as :func:`_stream`'s but (B, 4) states and (B, k) words: one pose's,
    or ``SeedSequence(seed)``'s children (as :func:`_generators`) for a batch (the Generator to advance: one
    pose only)."""
    if not batched:
        state, words, generator = _stream(seed)
        return state[None], words[None], generator
    streams = [_stream(child) for child in _children(seed, B)]
    width = max(len(w) for _, w, _ in streams)
    if any(len(w) != width for _, w, _ in streams):  # spawn keys of different lengths: seed them here
        four = np.empty(4, np.uint64)
        for state, w, _ in streams:
            if len(w):
                seed_sequence_words(w, four)
                pcg64_seed(four, state)
        return np.array([st for st, _, _ in streams]), np.zeros((B, 0), np.uint64), None
    return np.array([st for st, _, _ in streams]), np.array([w for _, w, _ in streams]).reshape(B, width), None


def _ikin_compiled(args, Ts, theta, restarts, seed, batched, draw_first) -> IKResult:
    """Every pose's attempts in the kernel (in place): one pose by :func:`ik_one`, a batch on its threads."""
    S, M, eomg, ev, max_iterations, damping, lo, hi, wrap = args
    B, n = theta.shape
    out = np.empty((B, 5))
    states, words, generator = _streams(seed, B, batched)
    kernel_args = (restarts, states, words, draw_first, lo, hi, wrap, eomg, ev, max_iterations, damping)
    if B == 1:
        ik_one(S, M, Ts[0], theta[0], restarts, states[0], words[0], draw_first, *kernel_args[4:], out[0])
    else:
        _batch_kernel(n, B)(S, M, Ts, theta, *kernel_args, out)
    _advance(generator, states[0])
    return _result(theta, out[:, SUCCESS] > 0, out[:, ITERATIONS], out[:, RESTARTS], out[:, ERR_OMEGA], out[:, ERR_V])


# --------------------------------------------------------------------------- closed form: the UR family
@dataclass
class ClosedFormIK:
    """Every solution of a pose in closed form: ``solutions`` ``(k, 6)`` (angles in ``(-pi, pi]``; ``k`` up
    to 8, 0 when the pose is out of reach), the singular configurations met (``"shoulder"``, ``"elbow"``,
    ``"wrist"``: there a branch pair merges into one, or at the wrist ``theta_6`` is free and 0 is returned
    for it) and why a pose has none (``reason``)."""

    solutions: np.ndarray
    singular: tuple = ()
    reason: str = ""

    def __len__(self):
        return len(self.solutions)


def _axis_point(S_col):
    """A screw axis's direction and its point nearest the origin: ``q = omega x v`` for ``v = -omega x q``."""
    w, v = S_col[:3], S_col[3:]
    return w, np.cross(w, v)


def ur_family_parameters(Slist, M, tol: float = 1e-9) -> dict:
    """The geometry that makes an arm's IK closed-form the way the UR arms' is: six revolute joints, axis 1
    perpendicular to axes 2, 3, 4, which are parallel; axis 5 perpendicular to them; axis 6 parallel to
    them and meeting axis 5. A ``ValueError`` says which condition an arm breaks."""
    S = NUMPY.mat(Slist, (6, None), "Slist")
    M = checked_transform(NUMPY, M, "M")
    if S.shape[1] != 6:
        raise ValueError(f"no closed form known here: the UR family has 6 joints, this arm {S.shape[1]}")
    axes = [_axis_point(S[:, j]) for j in range(6)]
    for j, (w, _) in enumerate(axes):
        if abs(np.linalg.norm(w) - 1) > tol:
            raise ValueError(f"no closed form known here: joint {j + 1} is not revolute (the UR family's are)")
    (w1, q1), (u0, q2), (w3, q3), (w4, q4), (w5, q5), (w6, q6) = axes
    if np.linalg.norm(np.cross(u0, w3)) > tol or np.linalg.norm(np.cross(u0, w4)) > tol:
        raise ValueError("no closed form known here: axes 2, 3 and 4 are not parallel")
    if abs(w1 @ u0) > tol or abs(w5 @ u0) > tol:
        raise ValueError("no closed form known here: axes 1 and 5 are not perpendicular to axes 2-4")
    if np.linalg.norm(np.cross(u0, w6)) > tol:
        raise ValueError("no closed form known here: axis 6 is not parallel to axes 2-4")
    # where axes 5 and 6 meet: q5 + s w5 = q6 + t w6 (they are perpendicular)
    A = np.column_stack([w5, -w6])
    st, *_ = np.linalg.lstsq(A, q6 - q5, rcond=None)
    p5, p6 = q5 + st[0] * w5, q6 + st[1] * w6
    if np.linalg.norm(p5 - p6) > 1e-7:
        raise ValueError(f"no closed form known here: axes 5 and 6 do not meet ({np.linalg.norm(p5 - p6):.3g} apart)")
    p56 = 0.5 * (p5 + p6)
    A2, B2 = q3 - q2 - ((q3 - q2) @ u0) * u0, q4 - q3 - ((q4 - q3) @ u0) * u0  # the planar links, normal to u
    ref = np.cross(u0, w1)
    return {"w1": w1, "q1": q1, "u0": u0, "q2": q2, "q3": q3, "q4": q4, "w5": w5, "w6": w6,
            "s6": float(np.sign(w6 @ u0)), "p56": p56, "A2": A2, "B2": B2, "ref": ref / np.linalg.norm(ref),
            "la": float(np.linalg.norm(A2)), "lb": float(np.linalg.norm(B2)),
            "phi_home": math.atan2(u0 @ np.cross(A2, B2), A2 @ B2), "w": float(u0 @ (p56 - q1)),
            "S": S, "M": M}  # fmt: skip


#: (Slist, M) -> the closed-form kernel's arguments (an arm's geometry is found once)
_UR_ARMS: dict = {}


def _ur_arm(Slist, M):
    def build():
        g = ur_family_parameters(Slist, M)
        geometry = np.ascontiguousarray([g[k] for k in GEOMETRY_ROWS], dtype=float)
        return (np.ascontiguousarray(g["S"]), np.ascontiguousarray(g["M"]), trans_inv(g["M"]), geometry, g["w"],
                g["s6"], g["la"], g["lb"], g["phi_home"])  # fmt: skip

    return _memo(_UR_ARMS, (Slist, M), build)


def analytic_ik(robot, T, *, tol: float = 1e-9) -> ClosedFormIK:
    """All inverse-kinematics solutions of a UR-type arm (three parallel axes) in closed form (ch 6.1, the
    approach of the 6R PUMA extended to the UR geometry by Paden-Kahan subproblems), for ``robot`` (a
    :class:`~mr_gym.symbolic.robots.Robot`, or anything with ``Slist`` and ``M``) and a pose ``T``.

    With ``u`` the direction of axes 2-4 and ``P`` the point where axes 5 and 6 meet (it moves with joints
    1-4 only): (1) joints 2-5 keep ``P``'s distance along ``u`` from axis 1, one equation
    ``a cos(theta_1) + b sin(theta_1) = w`` with two roots (shoulder left / right); (2) ``u`` makes the angle
    ``theta_5`` with axis 6, two roots (wrist flip); (3) ``theta_6`` rotates ``u`` seen from the tool into
    place (subproblem 1); (4) what is left is a planar 3R arm about ``u``: the law of cosines gives
    ``theta_3`` (elbow up / down), subproblem 1 ``theta_2``, and ``theta_4 = theta_234 - theta_2 - theta_3``.
    Every candidate is checked by the forward kinematics (within 1e-8) before it is returned.
    An arm of another geometry is a ``ValueError`` saying why (:func:`ur_family_parameters`).
    """
    arm = _ur_arm(robot.Slist, robot.M)
    solutions, flags, defects = np.empty((8, 6)), np.zeros(5, np.bool_), np.empty(4)
    Ta = np.asarray(T, dtype=float) if not (isinstance(T, np.ndarray) and T.dtype == np.float64) else T
    k = -1
    if Ta.shape == (4, 4):  # the common case checked in the kernel; a pose to check or project goes the long way
        k = ur_closed_form_checked(*arm, np.ascontiguousarray(Ta), tol, ROTATION_TOL, defects, solutions, flags)
    if k < 0:
        Tc = _transforms(T, "T")
        if Tc.shape[0] != 1:
            raise ValueError(f"T must be one pose of shape (4, 4); got {np.shape(T)}")
        k = ur_closed_form(*arm, Tc[0], tol, solutions, flags)
    singular = tuple(name for name, f in (("elbow", ELBOW), ("shoulder", SHOULDER), ("wrist", WRIST)) if flags[f])
    reasons = [text for f, text in ((BEYOND_THE_LINKS, "out of reach: the wrist point is beyond the arm's two links"),
                                    (FAR_FROM_AXIS_1, "out of reach: the wrist point is too near axis 1")) if flags[f]]  # fmt: skip
    reason = "" if k else (" ; ".join(reasons) or "out of reach")
    return ClosedFormIK(solutions[:k].copy(), singular, reason)
