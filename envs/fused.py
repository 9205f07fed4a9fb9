"""The fused kernels that step a batch of arms and compute the reaching task's observations and rewards.

This file is a template: :meth:`CompiledModel.companion <mr_gym.symbolic.compiler.CompiledModel.companion>`
writes it out for each robot, beside the robot's generated model module, with the block between the two
``model kernels`` lines replaced by an import of that model's own kernels (``step_rows``, ``fk_1``,
``gravity_forces_1``, ...). numba caches the result on disk like any module's kernels, so a fresh process loads
the whole fused step instead of compiling it. Between the markers, stand-ins (the compiler template's unit
model, ``N = 2``) make this file a module of its own that the linter reads and the tests can run.

Each task kernel has a serial and a ``parallel=True`` build; the batch's
:class:`~mr_gym.symbolic.jit.threads.ThreadChoice` picks between them. Every arm's arithmetic is the same in both
builds. The physics of a batch, :func:`arms` around the model's lane kernels, is in :mod:`mr_gym.envs.fused_lanes`
(a companion of its own, so that a single env, :func:`physics_few_serial`, never compiles the lane code).
"""

import math

import numba
import numpy as np
from numba import njit

from mr_gym.envs.kernels import link_clearances, place_spheres, skeleton_into
from mr_gym.symbolic.compiler.template import LANES
from mr_gym.symbolic.jit.angles import wrap_angle
from mr_gym.symbolic.jit.lie import log6_into

# isort: split
# -- model kernels: fk_1, gravity_forces_1, step_each, lane_work --
from mr_gym.symbolic.compiler.template import N, lane_work, step_each  # noqa: F401 - the unit model: M = I, h = 0


@njit(cache=True, nogil=True)
def fk_1(q, out):
    """Stand-in: a planar 2R arm with unit links."""
    for i in range(4):
        for j in range(4):
            out[i, j] = 1.0 if i == j else 0.0
    c1, s1, c12, s12 = math.cos(q[0]), math.sin(q[0]), math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = c12, -s12, s12, c12
    out[0, 3], out[1, 3] = c1 + c12, s1 + s12


@njit(cache=True, nogil=True)
def gravity_forces_1(q, out):
    """Stand-in: no gravity."""
    for i in range(q.shape[0]):
        out[i] = 0.0


# -- end of model kernels --

SIGNATURES = {}  # name -> numba signature; compiled on first use, loaded from numba's cache afterwards


def kernels_into(signatures: dict):
    """The decorator ``kernel(signature, parallel=False)`` that registers ``fn`` in ``signatures`` under its numba
    ``signature``: a cached, GIL-free ``njit`` (``parallel`` for ``prange``). Each companion template has one."""

    def kernel(signature, parallel=False):
        def register(fn):
            signatures[fn.__name__] = signature
            return njit(cache=True, nogil=True, parallel=parallel)(fn)

        return register

    return kernel


kernel = kernels_into(SIGNATURES)


#: the numba argument types of the physics kernels (this module's physics_few_serial, fused_lanes' two builds)
PHYSICS_ARGS = (
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64[::1], float64[::1], boolean[::1], "
    "float64[:, ::1], float64, int64, int64, boolean, boolean, boolean[::1], boolean[::1]"
)
_REACH = (
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64, float64, float64, "
    "int64[::1], int64[::1], float32[:, ::1], float64[:, ::1]"
)


@njit(cache=True, nogil=True)
def stops(q, qd, wrap, q_lim):
    """Hold the non-wrapping joints within their limits (an inelastic stop); whether any is at a stop."""
    hit = False
    for j in range(q.shape[0]):
        if wrap[j]:
            continue
        if q[j] <= q_lim[j, 0]:
            q[j] = q_lim[j, 0]
            qd[j] = max(qd[j], 0.0)
            hit = True
        elif q[j] >= q_lim[j, 1]:
            q[j] = q_lim[j, 1]
            qd[j] = min(qd[j], 0.0)
            hit = True
    return hit


@njit(cache=True, nogil=True)
def limit_speeds(q, qd, b, qd_lim):
    """Arm ``b``'s speeds limited to ``qd_lim`` after its control step; whether its state is finite."""
    finite = True
    for j in range(q.shape[1]):
        qd[b, j] = min(qd_lim[j], max(-qd_lim[j], qd[b, j]))
        finite = finite and math.isfinite(q[b, j]) and math.isfinite(qd[b, j])
    return finite


@njit(cache=True, nogil=True)
def restore_or_wrap(q, qd, b, q0, qd0, wrap, finite):
    """Arm ``b``'s state restored to ``(q0, qd0)`` if it is not ``finite``; its wrapping joints wrapped into
    [-pi, pi)."""
    for j in range(q.shape[1]):
        if not finite:
            q[b, j] = q0[j]
            qd[b, j] = qd0[j]
        if wrap[j]:
            q[b, j] = wrap_angle(q[b, j])


@njit(cache=True, nogil=True)
def end_step(q, qd, b, qd_lim, wrap, q0, qd0, hit, unstable, at_limit):
    """Arm ``b`` after its control step: its speeds limited, flagged ``unstable`` (its state restored to ``(q0,
    qd0)``) if not finite, ``at_limit`` if it ``hit`` a stop, its wrapping joints wrapped."""
    finite = limit_speeds(q, qd, b, qd_lim)
    unstable[b] = not finite
    at_limit[b] = hit and finite
    restore_or_wrap(q, qd, b, q0, qd0, wrap, finite)


# inlined into each physics kernel in numba's IR, never compiled on its own: numba cannot cache a function that takes
# other kernels as arguments (its callers can, with them inlined), and LLVM optimizes the lane code linked into a
# physics kernel once less (a cold build of the UR5's batch physics 1 s shorter)
@njit(cache=True, nogil=True, inline="always")
def arms(step, gravity, work, lo, hi, q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method,
         velocity, gravity_comp, unstable, at_limit):  # fmt: skip
    """Arms ``lo`` to ``hi - 1`` of the batch, one control step each (see
    :func:`mr_gym.envs.fused_lanes.physics_serial`), a block of up to
    ``LANES`` arms at a time through ``step``: the model's ``step_rows`` (side by side, vectorized over the arms, in
    a block of at least its ``MIN_LANES``) or ``step_each`` (one at a time); ``gravity`` is its ``gravity_forces_1``,
    ``work`` its ``lane_work``. A block starts at a multiple of ``LANES``, so the serial and the parallel builds make
    the same blocks and the same bits. The model's kernels are arguments (numba specialises on each), so that
    :mod:`mr_gym.envs.fused_lanes` steps batches with this same code around the lane kernels, which this module
    does not import (a single env never compiles them)."""
    n = q.shape[1]
    g = np.zeros(n)
    q0 = np.empty((LANES, n))
    qd0 = np.empty((LANES, n))
    hit = np.zeros(LANES, np.bool_)
    T, D, W, Mw, k = np.empty((LANES, n)), np.empty((LANES, n)), work(), np.empty((n, n)), np.empty((9, n))
    for r in range(LANES):
        D[r] = damping
    h = dt / substeps
    for c0 in range(lo, hi, LANES):
        c1 = min(hi, c0 + LANES)
        for b in range(c0, c1):
            hit[b - c0] = False
            for j in range(n):
                a[b, j] = min(1.0, max(-1.0, a[b, j]))
                q0[b - c0, j] = q[b, j]
                qd0[b - c0, j] = qd[b, j]
        if velocity:
            for b in range(c0, c1):
                for j in range(n):
                    qd[b, j] = a[b, j] * qd_lim[j]
                    q[b, j] += dt * qd[b, j]
                hit[b - c0] = stops(q[b], qd[b], wrap, q_lim)
        else:  # compensation and damping re-evaluated every substep: they are physics, not the controller
            for _ in range(substeps):
                for b in range(c0, c1):
                    if gravity_comp:
                        gravity(q[b], g)
                    for j in range(n):
                        T[b - c0, j] = a[b, j] * tau_lim[j] + g[j]
                step(q, qd, c0, c1, T, D, h, method, W, Mw, k)
                for b in range(c0, c1):
                    hit[b - c0] = stops(q[b], qd[b], wrap, q_lim) or hit[b - c0]
        for b in range(c0, c1):
            end_step(q, qd, b, qd_lim, wrap, q0[b - c0], qd0[b - c0], hit[b - c0], unstable, at_limit)


@njit(cache=True, nogil=True)
def bad_actions(a):
    """The count of non-finite entries of ``a``."""
    bad = 0
    for b in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[b, j]):
                bad += 1
    return bad


@kernel(f"int64({PHYSICS_ARGS})")
def physics_few_serial(q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity,
                       gravity_comp, unstable, at_limit):  # fmt: skip
    """One control step of every arm of a batch of fewer arms than the model's ``MIN_LANES`` (a single env's), in
    place: :func:`mr_gym.envs.fused_lanes.physics_serial` (see there) with each arm stepped alone (the model's
    ``step_each``, which its ``step_rows`` calls for so few: the same arithmetic, the same bits), and none of the
    lane code compiled, so that a single env's first build does not wait for it."""
    bad = bad_actions(a)
    if bad == 0:
        arms(step_each, gravity_forces_1, lane_work, 0, q.shape[0], q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim,
             dt, substeps, method, velocity, gravity_comp, unstable, at_limit)  # fmt: skip
    return bad


#: arms a chunk of a parallel build (its work arrays are allocated once a chunk): four lane blocks
CHUNK = 4 * LANES


@njit(cache=True, nogil=True)
def joint_fields(q, qd, b, qd_lim, off, obs, sc):
    """Arm ``b``'s joint observation fields ``cos q, sin q, qd / qd_lim`` at the offsets ``off[0:3]``; ``sin q`` and
    ``cos q`` into ``sc`` (2, n) too, for the caller's kinematics."""
    for j in range(q.shape[1]):
        s, c = math.sin(q[b, j]), math.cos(q[b, j])
        sc[0, j], sc[1, j] = s, c
        obs[b, off[0] + j] = c
        obs[b, off[1] + j] = s
        obs[b, off[2] + j] = qd[b, j] / qd_lim[j]


@njit(cache=True, nogil=True)
def reach_arms(lo, hi, q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, dims, off, obs, out):
    """Arms ``lo`` to ``hi - 1``: the reaching observation fields ``cos q, sin q, qd / qd_lim, tip, target,
    target - tip`` at the offsets ``off``, and ``out[b] = (reward, distance, reward_dist, reward_ctrl, success)``
    (a range a call: a call an arm would cost more than the arm)."""
    n = q.shape[1]
    sc = np.empty((2, n))
    T = np.empty((4, 4))
    for b in range(lo, hi):
        fk_1(q[b], T)
        joint_fields(q, qd, b, qd_lim, off, obs, sc)
        d2 = 0.0
        for i in range(dims.shape[0]):
            p = T[dims[i], 3]
            e = target[b, i] - p
            d2 += e * e
            obs[b, off[3] + i] = p
            obs[b, off[4] + i] = target[b, i]
            obs[b, off[5] + i] = e
        a2 = 0.0
        for j in range(n):
            a2 += a[b, j] * a[b, j]
        dist = math.sqrt(d2)
        out[b, 0] = -weight * dist - ctrl_cost * a2
        out[b, 1] = dist
        out[b, 2] = -weight * dist
        out[b, 3] = -ctrl_cost * a2
        out[b, 4] = 1.0 if dist < threshold else 0.0


@kernel(f"void({_REACH})")
def reach_serial(q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, dims, off, obs, out):
    """The reaching task's observations and rewards of every arm (:func:`reach_arms`)."""
    reach_arms(0, q.shape[0], q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, dims, off, obs, out)


@kernel(f"void({_REACH})", parallel=True)
def reach_parallel(q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, dims, off, obs, out):
    """:func:`reach_serial` in chunks of :data:`CHUNK` arms across the threads."""
    B = q.shape[0]
    for c in numba.prange((B + CHUNK - 1) // CHUNK):
        reach_arms(c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, dims,
                   off, obs, out)  # fmt: skip


_POSE = (
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, :, ::1], float64[::1], "
    "float64[::1], float64[::1], int64[::1], float32[:, ::1], float64[:, ::1]"
)


@njit(cache=True, nogil=True)
def pose_reach_arms(lo, hi, q, qd, a, target, target_R, qd_lim, weights, thresholds, off, obs, out):
    """Arms ``lo`` to ``hi - 1`` of the full-pose reaching task: the observation fields ``cos q, sin q, qd / qd_lim,
    tip, tip_rot, target, target_rot, error`` at the offsets ``off`` (a rotation as its first two columns, the 6D
    representation; ``error`` the body error twist ``V_b = log(T_sb^-1 T_sd)``, ch 3 eq 3.87 and ch 6.2, as
    ``(omega theta, v theta)``) and ``out[b] = (reward, distance, rotation_error, reward_dist, reward_rot,
    reward_fine, reward_ctrl, success)``: ``distance = |p_d - p|``, ``rotation_error = |omega theta|`` (the angle of
    ``R^T R_d``, in [0, pi]), ``reward = -w_pos distance - w_rot rotation_error + w_fine (2 - tanh(distance /
    s_pos) - tanh(rotation_error / s_rot)) / 2 - ctrl_cost |a|^2`` (``weights = (w_pos, w_rot, w_fine, s_pos, s_rot,
    ctrl_cost)``; the ``tanh`` term rewards the last centimetres, where the linear terms barely change), success
    within both ``thresholds = (metres, radians)``."""
    n = q.shape[1]
    sc = np.empty((2, n))
    T = np.empty((4, 4))
    E = np.zeros((4, 4))
    E[3, 3] = 1.0
    V = np.empty(6)
    for b in range(lo, hi):
        fk_1(q[b], T)
        joint_fields(q, qd, b, qd_lim, off, obs, sc)
        d2 = 0.0
        for i in range(3):
            e = target[b, i] - T[i, 3]
            d2 += e * e
            obs[b, off[3] + i] = T[i, 3]
            obs[b, off[5] + i] = target[b, i]
            for c in range(2):
                obs[b, off[4] + 3 * c + i] = T[i, c]
                obs[b, off[6] + 3 * c + i] = target_R[b, i, c]
        for i in range(3):  # T_sb^-1 T_sd = (R^T R_d, R^T (p_d - p))
            x = 0.0
            for k in range(3):
                x += T[k, i] * (target[b, k] - T[k, 3])
                s = 0.0
                for m in range(3):
                    s += T[m, i] * target_R[b, m, k]
                E[i, k] = s
            E[i, 3] = x
        log6_into(E, V)
        for i in range(6):
            obs[b, off[7] + i] = V[i]
        a2 = 0.0
        for j in range(n):
            a2 += a[b, j] * a[b, j]
        dist = math.sqrt(d2)
        angle = math.sqrt(V[0] * V[0] + V[1] * V[1] + V[2] * V[2])
        fine = 0.5 * weights[2] * (2.0 - math.tanh(dist / weights[3]) - math.tanh(angle / weights[4]))
        out[b, 1] = dist
        out[b, 2] = angle
        out[b, 3] = -weights[0] * dist
        out[b, 4] = -weights[1] * angle
        out[b, 5] = fine
        out[b, 6] = -weights[5] * a2
        out[b, 0] = out[b, 3] + out[b, 4] + out[b, 5] + out[b, 6]
        out[b, 7] = 1.0 if dist < thresholds[0] and angle < thresholds[1] else 0.0


@kernel(f"void({_POSE})")
def pose_reach_serial(q, qd, a, target, target_R, qd_lim, weights, thresholds, off, obs, out):
    """The full-pose reaching task's observations and rewards of every arm (:func:`pose_reach_arms`)."""
    pose_reach_arms(0, q.shape[0], q, qd, a, target, target_R, qd_lim, weights, thresholds, off, obs, out)


@kernel(f"void({_POSE})", parallel=True)
def pose_reach_parallel(q, qd, a, target, target_R, qd_lim, weights, thresholds, off, obs, out):
    """:func:`pose_reach_serial` in chunks of :data:`CHUNK` arms across the threads."""
    B = q.shape[0]
    for c in numba.prange((B + CHUNK - 1) // CHUNK):
        pose_reach_arms(c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, target, target_R, qd_lim, weights, thresholds,
                        off, obs, out)  # fmt: skip


_SWING = (
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64[::1], float64, float64[::1], "
    "float64[::1], int64[::1], float32[:, ::1], float64[:, ::1]"
)


@njit(cache=True, nogil=True)
def swing_up_arms(lo, hi, q, qd, a, up, held, step_dt, qd_lim, weights, off, obs, out):
    """Arms ``lo`` to ``hi - 1`` of the swing-up task: the observation fields ``cos q, sin q, qd / qd_lim, tip``
    (the tip's plane coordinates over the arm's length) at the offsets ``off``; each arm's time upright ``held``
    advanced by ``step_dt`` while every joint is within ``tol`` of ``up`` (wrapped), else 0; and ``out[b] =
    (reward, upright_error, held, reward_height, reward_upright, reward_ctrl, success)``: ``reward = h + bonus
    [upright] - ctrl_cost |a|^2`` with ``h = tip_y / length`` in [-1, 1] and ``weights = (bonus, ctrl_cost, tol,
    hold_seconds, length)``, success once upright for ``hold_seconds``."""
    n = q.shape[1]
    sc = np.empty((2, n))
    T = np.empty((4, 4))
    for b in range(lo, hi):
        fk_1(q[b], T)
        joint_fields(q, qd, b, qd_lim, off, obs, sc)
        err = 0.0
        a2 = 0.0
        for j in range(n):
            err = max(err, abs(wrap_angle(q[b, j] - up[j])))
            a2 += a[b, j] * a[b, j]
        upright = err < weights[2]
        held[b] = held[b] + step_dt if upright else 0.0
        obs[b, off[3]] = T[0, 3] / weights[4]
        obs[b, off[3] + 1] = T[1, 3] / weights[4]
        height = T[1, 3] / weights[4]
        out[b, 1] = err
        out[b, 2] = held[b]
        out[b, 3] = height
        out[b, 4] = weights[0] if upright else 0.0
        out[b, 5] = -weights[1] * a2
        out[b, 0] = out[b, 3] + out[b, 4] + out[b, 5]
        out[b, 6] = 1.0 if held[b] >= weights[3] - 1e-9 else 0.0


@kernel(f"void({_SWING})")
def swing_up_serial(q, qd, a, up, held, step_dt, qd_lim, weights, off, obs, out):
    """The swing-up task's observations and rewards of every arm (:func:`swing_up_arms`)."""
    swing_up_arms(0, q.shape[0], q, qd, a, up, held, step_dt, qd_lim, weights, off, obs, out)


@kernel(f"void({_SWING})", parallel=True)
def swing_up_parallel(q, qd, a, up, held, step_dt, qd_lim, weights, off, obs, out):
    """:func:`swing_up_serial` in chunks of :data:`CHUNK` arms across the threads."""
    B = q.shape[0]
    for c in numba.prange((B + CHUNK - 1) // CHUNK):
        swing_up_arms(c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, up, held, step_dt, qd_lim, weights, off, obs,
                      out)  # fmt: skip


_AROUND = (
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], "
    "float64[:, :, ::1], float64[::1], float64[::1], int64[::1], int64[::1], float32[:, ::1], float64[:, ::1]"
)


@njit(cache=True, nogil=True)
def reach_around_arms(lo, hi, q, qd, a, target, S, home, spheres, qd_lim, weights, dims, off, obs, out):
    """Arms ``lo`` to ``hi - 1`` of reaching around obstacles: the observation fields ``cos q, sin q, qd / qd_lim,
    tip, target, target - tip, obstacles, clearance`` at the offsets ``off`` (``obstacles``: each sphere's centre
    (``dims``) and radius; ``clearance``: each link capsule's, :func:`mr_gym.envs.kernels.link_clearances` on the
    skeleton of :func:`mr_gym.envs.kernels.skeleton_into`, from ``S`` and ``home``) and ``out[b] = (reward, distance,
    clearance, reward_dist, reward_margin, reward_ctrl, collision, success)``: ``reward = alive - w_d distance -
    w_m sum_k max(0, 1 - c_k / margin) - ctrl_cost |a|^2 - penalty [collision]`` with ``weights = (w_d, ctrl_cost,
    threshold, alive, margin, w_m, penalty, link_radius, cap)``; a collision is a clearance below 0, success the tip
    within ``threshold`` of the target without one."""
    n = q.shape[1]
    K = spheres.shape[1]
    k = dims.shape[0]
    pts = np.empty((n + 2, 3))
    clear = np.empty(n)
    sc = np.empty((2, n))
    for b in range(lo, hi):
        joint_fields(q, qd, b, qd_lim, off, obs, sc)
        skeleton_into(S, home, q[b], pts, sc)
        d2 = 0.0
        for i in range(k):
            p = pts[n + 1, dims[i]]
            e = target[b, i] - p
            d2 += e * e
            obs[b, off[3] + i] = p
            obs[b, off[4] + i] = target[b, i]
            obs[b, off[5] + i] = e
        for s in range(K):
            for i in range(k):
                obs[b, off[6] + (k + 1) * s + i] = spheres[b, s, dims[i]]
            obs[b, off[6] + (k + 1) * s + k] = max(0.0, spheres[b, s, 3])
        least = link_clearances(pts, spheres[b], weights[7], weights[8], clear)
        margin = 0.0
        for j in range(n):
            obs[b, off[7] + j] = clear[j]
            margin += max(0.0, 1.0 - clear[j] / weights[4])
        a2 = 0.0
        for j in range(a.shape[1]):
            a2 += a[b, j] * a[b, j]
        dist = math.sqrt(d2)
        hit = least < 0.0
        out[b, 1] = dist
        out[b, 2] = least
        out[b, 3] = -weights[0] * dist
        out[b, 4] = -weights[5] * margin
        out[b, 5] = -weights[1] * a2
        out[b, 6] = 1.0 if hit else 0.0
        out[b, 0] = weights[3] + out[b, 3] + out[b, 4] + out[b, 5] - (weights[6] if hit else 0.0)
        out[b, 7] = 1.0 if dist < weights[2] and not hit else 0.0


@kernel(f"void({_AROUND})")
def reach_around_serial(q, qd, a, target, S, home, spheres, qd_lim, weights, dims, off, obs, out):
    """Reaching around obstacles: the observations and rewards of every arm (:func:`reach_around_arms`)."""
    reach_around_arms(0, q.shape[0], q, qd, a, target, S, home, spheres, qd_lim, weights, dims, off, obs, out)


@kernel(f"void({_AROUND})", parallel=True)
def reach_around_parallel(q, qd, a, target, S, home, spheres, qd_lim, weights, dims, off, obs, out):
    """:func:`reach_around_serial` in chunks of :data:`CHUNK` arms across the threads."""
    B = q.shape[0]
    for c in numba.prange((B + CHUNK - 1) // CHUNK):
        reach_around_arms(c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, target, S, home, spheres, qd_lim, weights,
                          dims, off, obs, out)  # fmt: skip


_TRIES = (
    "float64[:, ::1], float64[::1], boolean, float64, float64[::1], float64[::1], boolean, float64, float64, "
    "boolean, float64[::1], float64[::1], float64[:, ::1]"
)


@njit(cache=True, nogil=True)
def try_configuration(u, home, around, spread, low, high, q):
    """The configuration ``q`` (n,) of the uniform draws ``u`` (n,) in [0, 1): ``home`` plus noise uniform in
    +-``spread``, clipped into ``[low, high]`` (``around``), else ``low + (high - low) u`` (uniform within the
    limits): :func:`mr_gym.envs.tasks.sampling.sample_around_home`'s arithmetic, number for number."""
    for j in range(q.shape[0]):
        if around:
            lo = -spread
            q[j] = min(max(home[j] + (lo + (spread - lo) * u[j]), low[j]), high[j])
        else:
            q[j] = low[j] + (high[j] - low[j]) * u[j]


@njit(cache=True, nogil=True)
def good_target(u, home, around, spread, low, high, planar, reach, floor, hold_check, hold, qt, T, g):
    """Whether the try ``u`` (:func:`try_configuration`, into ``qt``; its tool pose into ``T``) makes a good target
    (:meth:`mr_gym.envs.tasks.reach.ReachTask.target_configuration`): a planar arm's tip between 0.2 and 0.95 of
    ``reach`` from the base; a spatial arm's at least 0.2 m from the base axis and not below ``floor`` (``-inf``:
    none), and with ``hold_check`` (torque control without gravity compensation) its gravity torques (ch 8's
    ``g(q)``, into the work array ``g``) within ``hold`` (the torque limits' hold fraction)."""
    try_configuration(u, home, around, spread, low, high, qt)
    fk_1(qt, T)
    rho = math.sqrt(T[0, 3] * T[0, 3] + T[1, 3] * T[1, 3])
    if planar:
        return 0.2 * reach <= rho <= 0.95 * reach
    good = not (rho < 0.2 or T[2, 3] < floor)
    if good and hold_check:
        gravity_forces_1(qt, g)
        for j in range(qt.shape[0]):
            if not abs(g[j]) <= hold[j]:
                good = False
    return good


@kernel(f"int64({_TRIES})")
def target_tries(draws, home, around, spread, low, high, planar, reach, floor, hold_check, hold, qt, T):
    """The first of the tries ``draws`` (tries, n; each row uniform in [0, 1)) whose configuration makes a good
    target (:func:`good_target`), or -1; ``qt`` (n,) holds that try's configuration and ``T`` (4, 4) its tool pose
    (with -1, the last try's)."""
    g = np.empty(draws.shape[1])
    for t in range(draws.shape[0]):
        if good_target(draws[t], home, around, spread, low, high, planar, reach, floor, hold_check, hold, qt, T, g):
            return t
    return -1


_START = (
    "float64[::1], float64[::1], boolean, float64[::1], boolean, boolean, float64[::1], boolean, float64, float64, "
    "float64[::1], float64[::1], boolean, float64, float64, boolean, float64[::1], float64, int64, int64, int64, "
    "int64, float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], float64, float64, float64, float64[:, ::1]"
)


@kernel(f"int64({_START})")
def reach_around_start(draws, q, q_given, target, target_given, place, home, around, start_spread, spread, low,
                       high, planar, reach, floor, hold_check, hold, separation, tries, target_tries_most, least,
                       most, S, points, dims, radii, radius, margin, ground, spheres):  # fmt: skip
    """One start of reaching around obstacles (:meth:`mr_gym.envs.tasks.around.ReachAroundTask.sample`) from the
    uniform ``draws`` (m,) in [0, 1), taken in order; returns how many it took, or -1 if they ran out (the caller
    draws more and calls again: the same draws give the same start).

    In order: the start ``q`` (:func:`try_configuration` of ``start_spread``; drawn and then left as it is if
    ``q_given``); then up to ``tries`` times: a target configuration (up to ``target_tries_most`` tries of
    :func:`good_target`, the last if none is good), drawn again (up to ``tries`` times; once if ``target_given``)
    until its tip is ``separation`` or more from the start's; its tip into ``target`` (unless ``target_given``);
    then, if ``place``, the spheres into ``spheres`` (slots, 4): a count uniform in ``[least, most]`` (one draw),
    placed by :func:`mr_gym.envs.kernels.place_spheres` from up to ``tries`` tries a sphere, shared (2 + len(dims)
    draws each; ``ground``: the floor's height, ``-inf`` for none), clear of the target's configuration unless the
    target was given; done once a sphere is placed or if ``least`` is 0."""
    n = q.shape[0]
    k = dims.shape[0]
    m = draws.shape[0]
    qt = np.empty(n)
    T = np.empty((4, 4))
    g = np.empty(n)
    tip = np.empty(k)
    none = np.full(n, np.nan)  # no target configuration to keep clear: the target was given
    if m < n:
        return -1
    if not q_given:
        try_configuration(draws[0:n], home, around, start_spread, low, high, q)
    pos = n
    fk_1(q, T)
    for i in range(k):
        tip[i] = T[dims[i], 3]
    for _ in range(tries):
        for _ in range(1 if target_given else tries):
            for _ in range(target_tries_most):
                if pos + n > m:
                    return -1
                pos += n
                if good_target(draws[pos - n : pos], home, around, spread, low, high, planar, reach, floor,
                               hold_check, hold, qt, T, g):  # fmt: skip
                    break
            d2 = 0.0
            for i in range(k):
                d2 += (T[dims[i], 3] - tip[i]) ** 2
            if math.sqrt(d2) >= separation:
                break
        if not target_given:
            for i in range(k):
                target[i] = T[dims[i], 3]
        if not place:
            break
        if pos + 1 > m:
            return -1
        count = least + min(int(draws[pos] * (most - least + 1)), most - least)
        pos += 1
        spheres[:] = 0.0
        if count > 0:
            width = 2 + k
            rows = min(tries * count, (m - pos) // width)
            placed, used = place_spheres(S, points, q, none if target_given else qt, target, dims,
                                         draws[pos : pos + rows * width].reshape((rows, width)), radii, radius,
                                         margin, reach, ground, count, spheres)  # fmt: skip
            if placed < count and rows < tries * count:
                return -1
            pos += used * width
        if spheres[0, 3] > 0 or least == 0:
            break
    return pos


_STARTS = (
    "int64[::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], boolean, float64, float64, "
    "float64[::1], float64[::1], boolean, float64, float64, boolean, float64[::1], float64, int64, int64, int64, "
    "int64, float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], float64, float64, float64, "
    "float64[:, :, ::1], int64[::1]"
)


@kernel(f"void({_STARTS})")
def reach_around_starts(rows, draws, q, target, home, around, start_spread, spread, low, high, planar, reach, floor,
                        hold_check, hold, separation, tries, target_tries_most, least, most, S, points, dims, radii,
                        radius, margin, ground, spheres, taken):  # fmt: skip
    """The starts of the arms ``rows`` (R,) in one call, nothing given (the batch's autoreset): arm ``rows[r]``'s
    :func:`reach_around_start` from its own block of draws ``draws[r]`` into its rows of ``q``, ``target`` and
    ``spheres``; ``taken[r]`` its return (-1: the block ran out, and that arm's caller draws more and starts it
    again, as one arm's reset does)."""
    for r in range(rows.shape[0]):
        b = rows[r]
        taken[r] = reach_around_start(draws[r], q[b], False, target[b], False, True, home, around, start_spread,
                                      spread, low, high, planar, reach, floor, hold_check, hold, separation, tries,
                                      target_tries_most, least, most, S, points, dims, radii, radius, margin, ground,
                                      spheres[b])  # fmt: skip
