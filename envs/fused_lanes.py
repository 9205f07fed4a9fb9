"""The physics kernels of a batch of arms: :func:`mr_gym.envs.fused.arms` around the model's lane kernels.

A companion template, as :mod:`mr_gym.envs.fused` is (see there): written out for each robot beside its model, the
block between the two ``model kernels`` lines replaced by an import of the model's kernels (``step_rows``, its
integrator of a block of up to ``LANES`` arms side by side, vectorized over them; ``gravity_forces_1``;
``lane_work``), and cached by numba on disk. A module of its own, so that a program that steps fewer arms than the
model's ``MIN_LANES`` at once (a single env, :func:`mr_gym.envs.fused.physics_few_serial`) never compiles the
lane code: a companion's model kernels are compiled when it is first made.
"""

import numba

from mr_gym.envs.fused import CHUNK, PHYSICS_ARGS, arms, bad_actions, kernels_into

# isort: split
# -- model kernels: gravity_forces_1, step_rows, lane_work --
from mr_gym.envs.fused import gravity_forces_1  # the stand-ins: the unit model, no gravity
from mr_gym.symbolic.compiler.template import lane_work, step_rows

# -- end of model kernels --

SIGNATURES = {}  # name -> numba signature; compiled on first use, loaded from numba's cache afterwards
kernel = kernels_into(SIGNATURES)


@kernel(f"int64({PHYSICS_ARGS})")
def physics_serial(q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity, gravity_comp,
                   unstable, at_limit):  # fmt: skip
    """One control step of every arm, in place: clip ``a[b]`` to [-1, 1]; torque control integrates
    ``M qdd = a tau_lim (+ g(q)) - c - g - damping qd`` with the model's ``step_rows`` one substep at a time
    (compensation re-evaluated every substep; the damping implicit in semi-implicit Euler, at every stage in
    RK4); velocity control sets ``qd = a qd_lim`` and ``q += dt qd``. Joints that do not wrap stop at
    ``q_lim`` (flagged per arm in ``at_limit``); speeds are limited to ``qd_lim``; a state that left the
    finite numbers is restored and flagged in ``unstable``; wrapping joints are wrapped into [-pi, pi).
    Returns the count of non-finite actions, having changed nothing if it is not zero (the caller raises)."""
    bad = bad_actions(a)
    if bad == 0:
        arms(step_rows, gravity_forces_1, lane_work, 0, q.shape[0], q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim,
             dt, substeps, method, velocity, gravity_comp, unstable, at_limit)  # fmt: skip
    return bad


@kernel(f"int64({PHYSICS_ARGS})", parallel=True)
def physics_parallel(q, qd, a, tau_lim, qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity,
                     gravity_comp, unstable, at_limit):  # fmt: skip
    """:func:`physics_serial` with the batch split into chunks of :data:`~mr_gym.envs.fused.CHUNK` arms, run across
    the threads."""
    bad = bad_actions(a)
    if bad == 0:
        B = q.shape[0]
        for c in numba.prange((B + CHUNK - 1) // CHUNK):
            arms(step_rows, gravity_forces_1, lane_work, c * CHUNK, min(B, (c + 1) * CHUNK), q, qd, a, tau_lim,
                 qd_lim, damping, wrap, q_lim, dt, substeps, method, velocity, gravity_comp, unstable,
                 at_limit)  # fmt: skip
    return bad
