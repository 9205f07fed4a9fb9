"""The entry points of a parametric model module: forward dynamics and the integrators with the inertial parameters
as an argument.

A parametric module (:func:`mr_gym.symbolic.compiler.generate_source` with ``part="parametric"``) is the
compiler's template head (:mod:`mr_gym.symbolic.compiler.template`, ``N`` set), the chain's generated kernels
(``inverse_dynamics_p_1``, ..., and ``bias_1(q, qd, M, hw, params)``), the template's solver and integrators
(:func:`~mr_gym.symbolic.compiler.template.solve_fd`, :func:`~mr_gym.symbolic.compiler.template.integrate`), then
this file below the line ``# -- end of template --``. Between the two ``template`` lines an import of the template
(its unit model: ``M = I``, ``h = 0``, the parameters ignored) makes this file a module of its own that the linter
reads and the tests run.

``params`` is the ``10 n`` vector of :func:`mr_gym.symbolic.parameters.inertial_parameters` (pinocchio's order, the
link frames of ``Robot.Mlist``). A batch kernel takes ``params`` of shape ``(B, 10 n)``, one row per state, or
``(1, 10 n)``, one row for every state. The kernels Python calls return whether ``params`` is all finite
(:func:`all_finite`; ``False``: nothing computed); ``step_work_p``, for other kernels' loops, does not check.
"""

import numpy as np

# isort: split
# -- template --
from mr_gym.symbolic.compiler.template import (  # the unit model: M = I, h = 0
    LANES,
    MIN_LANES,
    ROW_P,
    N,
    helper,
    integrate,
    integrate_lanes,
    kernel,
    lanes_in,
    lanes_out,
    solve_fd,
)

# -- end of template --


@helper
def all_finite(x):
    """Whether every entry of the array ``x`` is finite (``x * 0`` is NaN for an infinity or a NaN)."""
    s = 0.0
    for v in x.reshape(-1):
        s += v * 0.0
    return s == 0.0


@kernel("boolean(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1])")
def forward_dynamics_p_1(q, qd, tau, params, out):
    """``qdd = M(q)^-1 (tau - h(q, qd))`` (ch 8.3.3) of the chain with the inertial parameters ``params``;
    ``False`` (nothing computed) if they are not all finite, as every kernel here that takes them."""
    if not all_finite(params):
        return False
    solve_fd(q, qd, tau, np.zeros(N), 0.0, out, np.empty((N, N)), np.empty(N), params)
    return True


@kernel("boolean(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])")
def forward_dynamics_p_b(q, qd, tau, params, out):
    if not all_finite(params):
        return False
    Mw = np.empty((N, N))
    hw = np.empty(N)
    b0 = np.zeros(N)
    one = params.shape[0] == 1
    for b in range(q.shape[0]):
        solve_fd(q[b], qd[b], tau[b], b0, 0.0, out[b], Mw, hw, params[0 if one else b])
    return True


@kernel(
    "void(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64, int64, int64, "
    "float64[:, ::1], float64[:, ::1])"
)
def step_work_p(q, qd, tau, b, params, dt, substeps, method, Mw, k):
    """The template's ``step_work`` (semi-implicit Euler or RK4 under constant ``tau`` and damping ``b``, caller-owned
    work arrays ``Mw`` (N, N) and ``k`` (9, N)) of the chain with the inertial parameters ``params`` (unchecked:
    the caller's, drawn once per episode)."""
    integrate(q, qd, tau, b, dt, substeps, method, Mw, k, params)


@kernel(
    "void(float64[:, ::1], float64[:, ::1], int64, int64, float64[:, ::1], float64[:, ::1], float64[:, ::1], float64, "
    "int64, float64[::1], float64[:, ::1], float64[:, ::1])"
)
def step_rows_p(q, qd, r0, r1, tau, b, params, dt, method, W, Mw, k):
    """The baked model's ``step_rows`` of the chain with each state's own inertial parameters ``params[r]`` ((B, 10
    N), unchecked: the caller's, drawn once per episode): the states ``r0`` to ``r1 - 1`` of a batch, one step ``dt``
    each, side by side in the lanes of ``W`` (the baked model's ``lane_work``: the parameters in its rows ``ROW_P``
    on) if they are at least ``MIN_LANES``, else one at a time through ``integrate``."""
    if r1 - r0 < MIN_LANES:
        for r in range(r0, r1):
            integrate(q[r], qd[r], tau[r - r0], b[r - r0], dt, 1, method, Mw, k, params[r])
        return
    lanes_in(q, qd, r0, r1, tau, b, W)
    for r in range(r0, r1):
        for i in range(10 * N):
            W[(ROW_P + i) * LANES + r - r0] = params[r, i]
    integrate_lanes(W, dt, method)
    lanes_out(q, qd, r0, r1, W)


@kernel("boolean(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64, int64, int64)")
def step_p_1(q, qd, tau, b, params, dt, substeps, method):
    if not all_finite(params):
        return False
    integrate(q, qd, tau, b, dt, substeps, method, np.empty((N, N)), np.empty((9, N)), params)
    return True


@kernel(
    "boolean(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64[:, ::1], float64, int64, int64)"
)
def step_p_b(q, qd, tau, b, params, dt, substeps, method):
    if not all_finite(params):
        return False
    Mw = np.empty((N, N))
    k = np.empty((9, N))
    one = params.shape[0] == 1
    for i in range(q.shape[0]):
        integrate(q[i], qd[i], tau[i], b, dt, substeps, method, Mw, k, params[0 if one else i])
    return True
