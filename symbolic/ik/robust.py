"""The robust inverse kinematics for real use: :func:`ikin`, damped Newton-Raphson with restarts (ch 6.2).

The front door checks the arm, the poses, the limits and the seed once, then runs every iteration in the
compiled kernel (:mod:`~mr_gym.symbolic.ik.lm_kernel`, imported with numba at the first compiled solve) or, with
``compiled=False``, in the NumPy reference (:mod:`~mr_gym.symbolic.ik.reference`). The random restarts are
``np.random.default_rng(seed)``'s numbers either way (:mod:`~mr_gym.symbolic.ik.seeds`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .._backend import NUMPY
from ..checks import check_count, check_number
from ..rigid_motions import ROTATION_TOL
from ..robots.model import wrapping_joints
from .poses import checked_transforms, memo
from .reference import ikin_numpy, legal_angles
from .seeds import NO_WORDS, UNSEEDED, advance, generators, stream, streams

__all__ = ["MAX_ITERATIONS", "MAX_RESTARTS", "IKResult", "ikin"]

#: the most iterations an attempt and the most restarts a pose may take (a count past these is a mistake, not a
#: harder pose: the defaults, 60 and 30, solve 99.9 % of reachable poses)
MAX_ITERATIONS = 10_000
MAX_RESTARTS = 10_000


@functools.cache
def _lm():
    """The compiled solver (:mod:`~mr_gym.symbolic.ik.lm_kernel`), imported with numba at the first compiled solve."""
    from . import lm_kernel

    return lm_kernel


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
    parallel where it pays (:class:`~mr_gym.symbolic.jit.threads.ThreadChoice`).

    ``compiled=True`` (the default) runs every iteration inside one numba kernel
    (:mod:`~mr_gym.symbolic.ik.lm_kernel`); ``compiled=False`` runs the same algorithm as a NumPy loop
    (:mod:`~mr_gym.symbolic.ik.reference`, which the kernel is tested against iteration for iteration).
    ``max_iterations`` is at most :data:`MAX_ITERATIONS`, ``restarts`` at most :data:`MAX_RESTARTS`.
    """
    S, M, lo, hi, wrap = _chain_checked(Slist, M, joint_limits)
    n = S.shape[1]
    eomg, ev = check_number("eomg", eomg, positive=True), check_number("ev", ev, positive=True)
    max_iterations = check_count("max_iterations", max_iterations, most=MAX_ITERATIONS)
    restarts = check_count("restarts", restarts, 0, most=MAX_RESTARTS)
    damping = check_number("damping", damping, positive=True)
    Ta = np.asarray(T, dtype=float) if not (isinstance(T, np.ndarray) and T.dtype == np.float64) else T
    if compiled and Ta.shape == (4, 4) and (theta0 is None or np.shape(theta0) == (n,)):
        fast = _ikin_one_fast(S, M, lo, hi, wrap, Ta, theta0, eomg, ev, max_iterations, restarts, damping, seed)
        if fast is not None:
            return fast
    Ts = checked_transforms(T, "T")
    batched = np.ndim(T) == 3
    B = Ts.shape[0]
    if theta0 is not None:
        theta0 = NUMPY.mat(theta0, (B, n) if batched else (n,), "theta0").reshape(B, n)
    args = (S, M, eomg, ev, max_iterations, damping, lo, hi, wrap)
    if not compiled:
        rngs = generators(seed, B, batched)
        firsts = (
            [legal_angles(t, lo, hi, wrap) for t in theta0] if theta0 is not None else [r.uniform(lo, hi) for r in rngs]
        )
        outs = [ikin_numpy(*args, Ts[b], firsts[b], restarts, rngs[b]) for b in range(B)]
        cols = list(zip(*outs, strict=True))
        out = _result(np.array(cols[0]), *(np.array(c) for c in cols[1:]))
    else:
        theta = np.empty((B, n)) if theta0 is None else np.array([legal_angles(t, lo, hi, wrap) for t in theta0])
        out = _ikin_compiled(args, Ts, theta, restarts, seed, batched, draw_first=theta0 is None)
    if batched:
        return out
    return IKResult(out.theta[0], bool(out.success[0]), int(out.iterations[0]), int(out.restarts[0]),
                    float(out.error_omega[0]), float(out.error_v[0]))  # fmt: skip


#: (Slist, M, joint_limits) -> their checked arrays and the joints that wrap
_CHAINS: dict = {}


def _chain_checked(Slist, M, joint_limits):
    def build():
        S = NUMPY.mat(Slist, (6, None), "Slist")
        Mc = checked_transforms(M, "M")[0]  # checked and projected onto SO(3) like T
        lo, hi, wrap = _limits(S, joint_limits)
        return np.ascontiguousarray(S), np.ascontiguousarray(Mc), lo, hi, wrap

    return memo(_CHAINS, (Slist, M, joint_limits), build)


def _ikin_one_fast(S, M, lo, hi, wrap, T, theta0, eomg, ev, max_iterations, restarts, damping, seed):
    """One pose, the common case in one kernel call (first attempt and restarts): ``T`` an exact transform,
    ``theta0`` given (or drawn). ``None`` when ``T`` needs checking or projecting (the general path does it)."""
    lm, n = _lm(), S.shape[1]
    theta = np.empty(n) if theta0 is None else np.array(theta0, dtype=float)
    out, defects = np.empty(5), np.empty(4)
    Tc = T if T.flags.c_contiguous else np.ascontiguousarray(T)
    state, entropy, generator = stream(seed) if (restarts or theta0 is None) else (UNSEEDED, NO_WORDS, None)
    code = lm.ik_single(S, M, Tc, theta, restarts, state, entropy, theta0 is None, lo, hi, wrap, eomg, ev,
                     max_iterations, damping, ROTATION_TOL, defects, out)  # fmt: skip
    if code == 2:
        raise ValueError("theta0 contains NaN or infinite entries")
    if code:
        return None
    advance(generator, state)
    return IKResult(theta, bool(out[lm.SUCCESS]), int(out[lm.ITERATIONS]), int(out[lm.RESTARTS]), float(out[lm.ERR_OMEGA]),
                    float(out[lm.ERR_V]))  # fmt: skip


def _result(theta, success, iterations, restarts, wo, wv) -> IKResult:
    return IKResult(theta, success.astype(bool), iterations.astype(int), restarts.astype(int), wo, wv)


def _limits(S, joint_limits):
    n = S.shape[1]
    if joint_limits is None:
        lo, hi = np.full(n, -math.pi), np.full(n, math.pi)
    else:
        lim = NUMPY.mat(joint_limits, (n, 2), "joint_limits")
        lo, hi = np.ascontiguousarray(lim[:, 0]), np.ascontiguousarray(lim[:, 1])
        if np.any(lo >= hi):
            raise ValueError("joint_limits rows must be [low, high] with low < high")
    return lo, hi, wrapping_joints(S, lo, hi)


#: (n, batch size's bit length) -> the ThreadChoice that runs batched solves of that size
_CHOICES: dict = {}


def _batch_kernel(n: int, B: int):
    key = (n, B.bit_length())
    if key not in _CHOICES:
        from ..jit.threads import ThreadChoice, on_threads, thread_candidates, usable_cpus

        batch = _lm().ik_batch
        counts = thread_candidates(usable_cpus()) if B >= 64 else [1]
        builds = {k: on_threads(batch[True], k) if k > 1 else batch[False] for k in counts}
        _CHOICES[key] = ThreadChoice(builds, window=1, span=0.0)
    return _CHOICES[key]


def _ikin_compiled(args, Ts, theta, restarts, seed, batched, draw_first) -> IKResult:
    """Every pose's attempts in the kernel (in place): one pose by :func:`~mr_gym.symbolic.ik.lm_kernel.ik_one`, a batch on its threads."""
    S, M, eomg, ev, max_iterations, damping, lo, hi, wrap = args
    lm = _lm()
    B, n = theta.shape
    out = np.empty((B, 5))
    states, words, generator = streams(seed, B, batched)
    kernel_args = (restarts, states, words, draw_first, lo, hi, wrap, eomg, ev, max_iterations, damping)
    if B == 1:
        lm.ik_one(S, M, Ts[0], theta[0], restarts, states[0], words[0], draw_first, *kernel_args[4:], out[0])
    else:
        _batch_kernel(n, B)(S, M, Ts, theta, *kernel_args, out)
    advance(generator, states[0])
    return _result(theta, out[:, lm.SUCCESS] > 0, out[:, lm.ITERATIONS], out[:, lm.RESTARTS], out[:, lm.ERR_OMEGA],
                   out[:, lm.ERR_V])  # fmt: skip
