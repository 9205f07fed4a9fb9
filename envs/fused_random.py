"""The fused step kernels of randomized arms (:mod:`mr_gym.envs.randomization`): each arm with its own damping,
friction, actuator strength, action delay and observation noise.

A companion template, as :mod:`mr_gym.envs.fused` is (see there): written out for each robot beside its model,
the block between the two ``model kernels`` lines replaced by an import of the model's kernels (``gravity_forces_1``
and ``step_work``, the nominal arm's, and ``step_work_p``, the integrator of its parametric module, which takes each
arm's ten inertial parameters a link at run time), and cached by numba on disk. Arms whose inertias are not drawn
step with the nominal (baked) ``step_work``. The arithmetic of an arm is :mod:`mr_gym.envs.fused`'s (its joint stops,
speed limiter and instability check), with the applied torque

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

from mr_gym.envs.fused import CHUNK, bad_actions, kernels_into, limit_speeds, restore_or_wrap, stops
from mr_gym.envs.kernels import fill_normal
from mr_gym.envs.randomization import FRICTION_SPEED

# isort: split
# -- model kernels: gravity_forces_1, step_work, step_work_p --
from mr_gym.envs.fused import gravity_forces_1, step_work  # the stand-ins: the unit model, no gravity
from mr_gym.symbolic.compiler.template_parametric import step_work_p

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
def arms_random(lo, hi, q, qd, a, tau_lim, scale, qd_lim, damping, friction, params, delay, pending, wrap, q_lim,
                dt, substeps, method, velocity, gravity_comp, inertial, unstable, at_limit, noise_std, noise,
                streams):  # fmt: skip
    """Arms ``lo`` to ``hi - 1``, one control step each (see :func:`physics_random_serial`)."""
    n = q.shape[1]
    tau = np.empty(n)
    beff = np.empty(n)
    u = np.empty(n)
    g = np.zeros(n)
    q0 = np.empty(n)
    qd0 = np.empty(n)
    Mw = np.empty((n, n))
    work = np.empty((9, n))
    for b in range(lo, hi):
        for j in range(n):
            a[b, j] = min(1.0, max(-1.0, a[b, j]))
            if delay[b]:
                u[j] = pending[b, j]
                pending[b, j] = a[b, j]
            else:
                u[j] = a[b, j]
            q0[j] = q[b, j]
            qd0[j] = qd[b, j]
        hit = False
        if velocity:
            for j in range(n):
                qd[b, j] = u[j] * qd_lim[j] * scale[b, j]
                q[b, j] += dt * qd[b, j]
            hit = stops(q[b], qd[b], wrap, q_lim)
        else:
            h = dt / substeps
            for _ in range(substeps):
                if gravity_comp:
                    gravity_forces_1(q[b], g)
                for j in range(n):
                    tau[j] = u[j] * tau_lim[j] * scale[b, j] + g[j]
                friction_terms(tau, beff, qd[b], damping[b], friction[b])
                if inertial:
                    step_work_p(q[b], qd[b], tau, beff, params[b], h, 1, method, Mw, work)
                else:
                    step_work(q[b], qd[b], tau, beff, h, 1, method, Mw, work)
                hit = stops(q[b], qd[b], wrap, q_lim) or hit
        finite = limit_speeds(q, qd, b, qd_lim)
        unstable[b] = not finite
        at_limit[b] = hit and finite
        restore_or_wrap(q, qd, b, q0, qd0, wrap, finite)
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
        arms_random(0, q.shape[0], q, qd, a, tau_lim, scale, qd_lim, damping, friction, params, delay, pending, wrap,
                    q_lim, dt, substeps, method, velocity, gravity_comp, inertial, unstable, at_limit, noise_std,
                    noise, streams)  # fmt: skip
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
            arms_random(c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, tau_lim, scale, qd_lim, damping, friction,
                        params, delay, pending, wrap, q_lim, dt, substeps, method, velocity, gravity_comp, inertial,
                        unstable, at_limit, noise_std, noise, streams)  # fmt: skip
    return bad
