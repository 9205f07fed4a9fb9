"""Fused numba kernels that step a batch of arms and compute the tasks' observations and rewards.

Each kernel is built around one compiled model's own kernels (``step_work``,
``fk_1``, ``gravity_forces_1``: :attr:`CompiledModel.kernels
<mr_gym.symbolic.compiler.CompiledModel.kernels>`), so a whole environment step
stays in machine code. The task kernels write each observation field at the
offset its :class:`~mr_gym.envs.layout.ObsLayout` declares (the ``off`` argument). They are closures over those
dispatchers, compiled once per process and robot (about half a second) and
kept in :data:`_BUILT`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit

__all__ = [
    "PARALLEL_MIN_BATCH",
    "REACH_FIELDS",
    "TRACK_FIELDS",
    "offsets",
    "physics_kernel",
    "quintic",
    "reach_kernel",
    "track",
]

_BUILT: dict = {}


@njit(cache=True, nogil=True)
def quintic(Tf, t):
    """Quintic time scaling ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``, ``tau = t / Tf`` in [0, 1], with
    ``ds/dt`` and ``d2s/dt2`` (Modern Robotics ch 9, eq 9.9): ``(s, sd, sdd)``."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= Tf:
        return 1.0, 0.0, 0.0
    x = t / Tf
    s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
    sd = 30.0 * x * x * (1.0 - x) * (1.0 - x) / Tf
    sdd = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x * x) / (Tf * Tf)
    return s, sd, sdd


#: batches at least this large are split across the CPU's threads
PARALLEL_MIN_BATCH = 64


def physics_kernel(model, parallel: bool = False):
    """``physics(q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity, gravity_comp,
    unstable, at_limit)``.

    In place, for each arm ``b``: clip ``a[b]`` to [-1, 1]; torque control integrates
    ``M qdd = a tau_lim (+ g(q)) - c - g - damping qd`` with the model's ``step_work`` one
    substep at a time (compensation re-evaluated every substep; the damping implicit in
    semi-implicit Euler, at every stage in RK4); velocity control sets ``qd = a qd_lim`` and
    ``q += dt qd``. Joints that do not wrap (prismatic joints, revolute joints whose range is
    less than a turn) stop at ``q_lim``: the position is held at the limit and the speed into
    it removed (an inelastic stop: it takes energy out, never puts it in), flagged per arm in
    ``at_limit``. Speeds are limited to ``qd_lim``; a state that left the finite numbers is
    restored and flagged in ``unstable``; revolute angles (``wrap``) are wrapped into
    [-pi, pi). Returns the count of non-finite actions, having changed nothing if it is not
    zero (the caller raises). ``parallel=True`` splits the batch into one chunk per thread;
    each arm's arithmetic is the same either way.
    """
    key = ("physics", str(model.source_path), parallel)
    if key in _BUILT:
        return _BUILT[key]
    step_work = model.kernels.step_work
    grav1 = model.kernels.gravity_forces_1

    @njit(nogil=True)
    def stops(q, qd, wrap, q_lim):
        """Hold the non-wrapping joints within their limits; whether any is at a stop."""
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

    @njit(nogil=True)
    def arms(lo, hi, q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity, gravity_comp,
             unstable, at_limit):  # fmt: skip
        n = q.shape[1]
        tau = np.empty(n)
        g = np.zeros(n)
        q0 = np.empty(n)
        qd0 = np.empty(n)
        Mw = np.empty((n, n))  # the integrator's work arrays, allocated once per chunk
        work = np.empty((9, n))
        for b in range(lo, hi):
            for j in range(n):
                a[b, j] = min(1.0, max(-1.0, a[b, j]))
                q0[j] = q[b, j]
                qd0[j] = qd[b, j]
            hit = False
            if velocity:
                for j in range(n):
                    qd[b, j] = a[b, j] * qd_lim[j]
                    q[b, j] += dt * qd[b, j]
                hit = stops(q[b], qd[b], wrap, q_lim)
            else:  # compensation and damping re-evaluated every substep: they are physics, not the controller
                h = dt / substeps
                for _ in range(substeps):
                    if gravity_comp:
                        grav1(q[b], g)
                    for j in range(n):
                        tau[j] = a[b, j] * tau_lim[j] + g[j]
                    step_work(q[b], qd[b], tau, damping, h, 1, method, Mw, work)
                    hit = stops(q[b], qd[b], wrap, q_lim) or hit
            finite = True
            for j in range(n):
                qd[b, j] = min(qd_lim[j], max(-qd_lim[j], qd[b, j]))
                finite = finite and math.isfinite(q[b, j]) and math.isfinite(qd[b, j])
            unstable[b] = not finite
            at_limit[b] = hit and finite
            for j in range(n):
                if not finite:
                    q[b, j] = q0[j]
                    qd[b, j] = qd0[j]
                if wrap[j]:
                    q[b, j] = (q[b, j] + math.pi) % (2.0 * math.pi) - math.pi

    @njit(nogil=True, parallel=parallel)
    def physics(q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity, gravity_comp,
                unstable, at_limit):  # fmt: skip
        B, n = q.shape
        bad_actions = 0
        for b in range(B):  # check everything before changing anything
            for j in range(n):
                if not math.isfinite(a[b, j]):
                    bad_actions += 1
        if bad_actions:
            return bad_actions
        chunks = numba.get_num_threads() if parallel else 1
        for c in numba.prange(chunks):
            arms(c * B // chunks, (c + 1) * B // chunks, q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt,
                 substeps, method, velocity, gravity_comp, unstable, at_limit)  # fmt: skip
        return 0

    _BUILT[key] = physics
    return physics


#: the reaching layout's fields, in the order of the kernels' ``off`` argument
REACH_FIELDS = ("cos_q", "sin_q", "qd", "tip", "target", "error")
#: the tracking layout's fields, in the order of :func:`track`'s ``off`` argument
TRACK_FIELDS = ("cos_q", "sin_q", "qd", "error", "velocity_error", "phase")


def offsets(layout, fields) -> np.ndarray:
    """The start of each of ``fields`` in ``layout``, as the kernels' ``off`` argument."""
    return np.array([layout.start(f) for f in fields], dtype=np.int64)


def reach_kernel(model, dims, parallel: bool = False):
    """``reach(q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, off, obs, out)``: the observation fields
    :data:`REACH_FIELDS` ``cos q, sin q, qd / qd_lim, tip, target, target - tip`` (float32) at the offsets ``off``,
    and per arm ``out[b] = (reward, distance, reward_dist, reward_ctrl, success)``."""
    dims = tuple(int(d) for d in dims)
    key = ("reach", str(model.source_path), dims, parallel)
    if key in _BUILT:
        return _BUILT[key]
    fk1 = model.kernels.fk_1
    dim_arr = np.array(dims, dtype=np.int64)
    k = len(dims)

    @njit(nogil=True, parallel=parallel)
    def reach(q, qd, a, target, qd_lim, weight, ctrl_cost, threshold, off, obs, out):
        B, n = q.shape
        o_cos, o_sin, o_qd, o_tip, o_target, o_err = off[0], off[1], off[2], off[3], off[4], off[5]
        for b in numba.prange(B):
            T = np.empty((4, 4))
            fk1(q[b], T)
            for j in range(n):
                obs[b, o_cos + j] = math.cos(q[b, j])
                obs[b, o_sin + j] = math.sin(q[b, j])
                obs[b, o_qd + j] = qd[b, j] / qd_lim[j]
            d2 = 0.0
            for i in range(k):
                p = T[dim_arr[i], 3]
                e = target[b, i] - p
                d2 += e * e
                obs[b, o_tip + i] = p
                obs[b, o_target + i] = target[b, i]
                obs[b, o_err + i] = e
            a2 = 0.0
            for j in range(n):
                a2 += a[b, j] * a[b, j]
            dist = math.sqrt(d2)
            out[b, 0] = -weight * dist - ctrl_cost * a2
            out[b, 1] = dist
            out[b, 2] = -weight * dist
            out[b, 3] = -ctrl_cost * a2
            out[b, 4] = 1.0 if dist < threshold else 0.0

    _BUILT[key] = reach
    return reach


@njit(cache=True, nogil=True)
def track(
    q, qd, a, t, q_start, q_goal, hold, duration, qd_lim, episode_seconds, weight, ctrl_cost, threshold, off, obs, out
):
    """Tracking observation fields :data:`TRACK_FIELDS` ``cos q, sin q, qd / qd_lim, e, (qd_ref - qd) / (2 qd_lim),
    phase`` at the offsets ``off``, with ``e = q_ref - q`` wrapped to [-pi, pi), and
    ``out[b] = (reward, max |e|, reward_track, reward_ctrl, success)``."""
    B, n = q.shape
    o_cos, o_sin, o_qd, o_err, o_verr, o_phase = off[0], off[1], off[2], off[3], off[4], off[5]
    for b in range(B):
        s, sd, _ = quintic(duration, t[b] - hold)
        e2 = 0.0
        emax = 0.0
        a2 = 0.0
        for j in range(n):
            dq = q_goal[b, j] - q_start[b, j]
            e = (q_start[b, j] + s * dq - q[b, j] + math.pi) % (2.0 * math.pi) - math.pi
            ed = (sd * dq - qd[b, j]) / (2.0 * qd_lim[j])
            obs[b, o_cos + j] = math.cos(q[b, j])
            obs[b, o_sin + j] = math.sin(q[b, j])
            obs[b, o_qd + j] = qd[b, j] / qd_lim[j]
            obs[b, o_err + j] = e
            obs[b, o_verr + j] = min(1.0, max(-1.0, ed))
            e2 += e * e
            emax = max(emax, abs(e))
            a2 += a[b, j] * a[b, j]
        obs[b, o_phase] = min(1.0, max(0.0, t[b] / episode_seconds))
        r_track = -weight * math.sqrt(e2)
        out[b, 0] = r_track - ctrl_cost * a2
        out[b, 1] = emax
        out[b, 2] = r_track
        out[b, 3] = -ctrl_cost * a2
        out[b, 4] = 1.0 if emax < threshold else 0.0
