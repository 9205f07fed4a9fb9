"""The fused step kernels of randomized arms (:mod:`mr_gym.envs.randomization`): each arm with its own damping,
friction, actuator strength, action delay and observation noise.

A companion template, as :mod:`mr_gym.envs.fused` is (see there): written out for each robot beside its model,
the block between the two ``model kernels`` lines replaced by an import of the model's kernels (``gravity_forces_1``
and ``step_rows``, the nominal arm's integrator of a block of arms, and ``step_rows_p``, the same of its
parametric module, which takes each arm's ten inertial parameters a link at run time), and cached by numba on disk.
Arms whose inertias are not drawn step with the nominal (baked) ``step_rows``, side by side. The arithmetic of an
arm is :mod:`mr_gym.envs.fused`'s (its joint stops, speed limiter and instability check), with the applied torque

    tau = u tau_lim s (+ g(q)) - f sigma(qd / v_f),   sigma(x) = x / sqrt(1 + x^2)

``u`` the clipped action (a delayed arm's: the one before), ``s`` the arm's actuator scale, ``g`` the nominal
gravity (compensation knows the nominal arm only), ``f`` its Coulomb friction, smoothed within the speed ``v_f``
(:data:`~mr_gym.envs.randomization.FRICTION_SPEED`) by the sigmoid ``sigma`` (``sign(qd)`` beyond it, as ``tanh``
but cheaper). The friction is linearised about each substep's speed and its slope
``f' = f (1 + x^2)^(-3/2) / v_f`` added to the damping that semi-implicit Euler treats implicitly, so friction of
any size is stable: ``M (qd' - qd) = h (tau - h(q, qd) - B qd' - f sigma(qd / v_f) - f' (qd' - qd))``.
"""

import math

import numba
import numpy as np
from numba import njit

from mr_gym.envs.fused import CHUNK, bad_actions, end_step, kernels_into, stops
from mr_gym.envs.kernels import fill_normal
from mr_gym.envs.randomization import FRICTION_SPEED
from mr_gym.symbolic.compiler.template import LANES

# isort: split
# -- model kernels: gravity_forces_1, lane_work, step_rows, step_rows_p --
from mr_gym.envs.fused import gravity_forces_1  # the stand-ins: the unit model, no gravity
from mr_gym.symbolic.compiler.template import lane_work, step_rows
from mr_gym.symbolic.compiler.template_parametric import step_rows_p

# -- end of model kernels --

SIGNATURES = {}  # name -> numba signature; compiled on first use, loaded from numba's cache afterwards
kernel = kernels_into(SIGNATURES)

_ARMS = (
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64[:, ::1], float64[::1], "
    "float64[:, ::1], float64[:, ::1], float64[:, ::1], boolean[::1], float64[:, ::1], boolean[::1], "
    "float64[:, ::1], float64, int64, int64, boolean, boolean, boolean, boolean[::1], boolean[::1], float64, "
    "float32[:, ::1], uint64[:, ::1]"
)


@njit(cache=True, nogil=True)
def friction_terms(tau, beff, qd, damping, friction):
    """Add each joint's linearised Coulomb friction (module doc) to ``tau`` and its slope to the damping ``beff``."""
    for j in range(qd.shape[0]):
        beff[j] = damping[j]
        f = friction[j]
        if f > 0.0:
            x = qd[j] / FRICTION_SPEED
            root = math.sqrt(1.0 + x * x)
            slope = f / (FRICTION_SPEED * root * root * root)
            tau[j] += slope * qd[j] - f * x / root
            beff[j] += slope


@njit(cache=True, nogil=True)
def random_torques(q, qd, b, u, tau_lim, scale, gravity_comp, damping, friction, g, tau, beff):
    """Arm ``b``'s applied torques ``tau`` (module doc) for its clipped (or delayed) action ``u`` and its damping
    ``beff`` with the friction's slope, at its state now."""
    if gravity_comp:
        gravity_forces_1(q[b], g)
    for j in range(q.shape[1]):
        tau[j] = u[j] * tau_lim[j] * scale[b, j] + g[j]
    friction_terms(tau, beff, qd[b], damping[b], friction[b])


# inlined into each physics kernel in numba's IR, never compiled on its own, as mr_gym.envs.fused.arms is: LLVM
# optimizes the lane code linked into a physics kernel once less
@njit(cache=True, nogil=True, inline="always")
def arms_random(lo, hi, q, qd, a, tau_lim, scale, qd_lim, damping, friction, params, delay, pending, wrap, q_lim,
                dt, substeps, method, velocity, gravity_comp, inertial, unstable, at_limit, noise_std, noise,
                streams):  # fmt: skip
    """Arms ``lo`` to ``hi - 1``, one control step each (see :func:`physics_random_serial`): a block of up to
    ``LANES`` arms at a time through the nominal model's ``step_rows``, as :func:`mr_gym.envs.fused.arms` steps them;
    arms with their own inertial parameters through the parametric module's ``step_rows_p``, side by side too."""
    n = q.shape[1]
    u = np.empty((LANES, n))
    g = np.zeros(n)
    q0 = np.empty((LANES, n))
    qd0 = np.empty((LANES, n))
    hit = np.zeros(LANES, np.bool_)
    T, D, W, Mw, work = np.empty((LANES, n)), np.empty((LANES, n)), lane_work(), np.empty((n, n)), np.empty((9, n))
    h = dt / substeps
    for c0 in range(lo, hi, LANES):
        c1 = min(hi, c0 + LANES)
        for b in range(c0, c1):
            hit[b - c0] = False
            for j in range(n):
                a[b, j] = min(1.0, max(-1.0, a[b, j]))
                if delay[b]:
                    u[b - c0, j] = pending[b, j]
                    pending[b, j] = a[b, j]
                else:
                    u[b - c0, j] = a[b, j]
                q0[b - c0, j] = q[b, j]
                qd0[b - c0, j] = qd[b, j]
        if velocity:
            for b in range(c0, c1):
                for j in range(n):
                    qd[b, j] = u[b - c0, j] * qd_lim[j] * scale[b, j]
                    q[b, j] += dt * qd[b, j]
                hit[b - c0] = stops(q[b], qd[b], wrap, q_lim)
        else:
            for _ in range(substeps):
                for b in range(c0, c1):
                    random_torques(q, qd, b, u[b - c0], tau_lim, scale, gravity_comp, damping, friction, g, T[b - c0],
                                   D[b - c0])  # fmt: skip
                if inertial:  # each arm its own inertias: the parametric model's lanes
                    step_rows_p(q, qd, c0, c1, T, D, params, h, method, W, Mw, work)
                else:
                    step_rows(q, qd, c0, c1, T, D, h, method, W, Mw, work)
                for b in range(c0, c1):
                    hit[b - c0] = stops(q[b], qd[b], wrap, q_lim) or hit[b - c0]
        for b in range(c0, c1):
            end_step(q, qd, b, qd_lim, wrap, q0[b - c0], qd0[b - c0], hit[b - c0], unstable, at_limit)
            if noise_std > 0.0:
                fill_normal(noise[b], noise_std, streams[b])


@kernel(f"int64({_ARMS})")
def physics_random_serial(q, qd, a, tau_lim, scale, qd_lim, damping, friction, params, delay, pending, wrap, q_lim,
                          dt, substeps, method, velocity, gravity_comp, inertial, unstable, at_limit, noise_std,
                          noise, streams):  # fmt: skip
    """One control step of every randomized arm, in place, as :func:`mr_gym.envs.fused.physics_serial` with the
    arm's own actuator ``scale``, ``damping``, ``friction`` (module doc) and, if ``inertial``, its inertial
    ``params`` (``(B, 10 n)``; else the nominal arm's); an arm with ``delay`` applies ``pending`` (its last action)
    and keeps the new one there. Then the noise of each arm's next observation, ``noise[b]``, drawn from its stream
    ``streams[b]`` if ``noise_std > 0``. Returns the count of non-finite actions, having changed nothing if it is
    not zero (the caller raises)."""
    bad = bad_actions(a)
    if bad == 0:
        arms_random(0, q.shape[0], q, qd, a, tau_lim, scale, qd_lim, damping, friction, params, delay,
                    pending, wrap, q_lim, dt, substeps, method, velocity, gravity_comp, inertial, unstable, at_limit,
                    noise_std, noise, streams)  # fmt: skip
    return bad


@kernel(f"int64({_ARMS})", parallel=True)
def physics_random_parallel(q, qd, a, tau_lim, scale, qd_lim, damping, friction, params, delay, pending, wrap,
                            q_lim, dt, substeps, method, velocity, gravity_comp, inertial, unstable, at_limit,
                            noise_std, noise, streams):  # fmt: skip
    """:func:`physics_random_serial` in chunks of :data:`~mr_gym.envs.fused.CHUNK` arms across the threads."""
    bad = bad_actions(a)
    if bad == 0:
        B = q.shape[0]
        for c in numba.prange((B + CHUNK - 1) // CHUNK):
            arms_random(c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, tau_lim, scale, qd_lim, damping,
                        friction, params, delay, pending, wrap, q_lim, dt, substeps, method, velocity, gravity_comp,
                        inertial, unstable, at_limit, noise_std, noise, streams)  # fmt: skip
    return bad
