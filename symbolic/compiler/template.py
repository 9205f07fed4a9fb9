"""The fixed part of every generated model module: forward dynamics and the integrators.

The generator (:mod:`mr_gym.symbolic.compiler.generate`) writes a robot's module
from this file's text: everything above the line ``# -- generated kernels --``
(with ``N`` set to the robot's joint count), then the robot's own kernels
(``fk_1``, ``mass_matrix_1``, ..., ``bias_1``), then everything below the line
``# -- end of stand-ins --``. Between those two lines, a stand-in ``bias_1``
(``M = I``, ``h = 0``: unit masses and no forces) makes this file a real module
that the linter reads and the tests import and run on its own.

Forward dynamics is ``M(q) qdd = tau - h(q, qd)`` (Modern Robotics ch 8.3.3)
solved by a Cholesky factorisation ``M = L L^T`` in place; the integrators are
semi-implicit Euler (MuJoCo's default; viscous joint damping treated implicitly,
so no damping makes it unstable) and classical RK4. Every kernel is
compiled by numba for the signature it declares in ``SIGNATURES``; the helpers (:func:`helper`) compile with
the kernels that call them.

A parametric module (:mod:`mr_gym.symbolic.compiler.template_parametric`) shares the solver and the
integrators, :func:`solve_fd` and :func:`integrate`, and their lane versions (:func:`solve_fd_lanes`,
:func:`integrate_lanes`; its ``bias_lanes`` reads each lane's parameters from the rows ``ROW_P`` on): the text from
``# -- end of stand-ins --`` down to ``# -- a baked model's entry points --``. Every module's ``bias_1`` takes a fifth argument ``p``, which the
helpers pass through: ``None`` (left out) for a baked model, whose ``bias_1`` ignores it; the inertial parameters for
a parametric one.
"""

from math import cos, exp, log, sin, sqrt, tan  # noqa: F401 - the generated kernels call them

import numpy as np
from numba import njit, prange  # noqa: F401 - prange: the derivatives module's batch kernels

from mr_gym.symbolic.jit.linalg import FASTMATH, cholesky_inplace, cholesky_solve_inplace

N = 2  # the generator writes the robot's joint count here
#: the most states the lane kernels (:func:`bias_lanes`, :func:`step_rows`) advance at once: each quantity of a
#: block is ``LANES`` numbers side by side (row ``r``, lane ``l`` at ``r * LANES + l`` of one work array), so LLVM's
#: loop vectorizer turns the straight-line model into SIMD instructions over the lanes (8 doubles a register with
#: AVX-512); one array, read and written at offsets a multiple of ``LANES`` apart, so no run-time check of overlap
LANES = 16
TRI = N * (N + 1) // 2  # the entries of M's lower triangle, row by row: (i, j) at i (i + 1) / 2 + j
ROW_X = 0  # the rows of a lane block's work array (lane_work): bias_lanes' input, sin q, cos q, q, qd (N each)
ROW_Y = 4 * N  # its output: M's lower triangle (TRI rows), then h (N)
ROW_A = ROW_Y + TRI + N  # solve_fd_lanes' output, the accelerations (N)
ROW_S = ROW_A + N  # the state integrated, q and qd, its torques and its damping (N each)
ROW_T = ROW_S + 4 * N  # RK4's trial state q and qd, and its sums of the q and qd rates (N each)
ROW_P = ROW_T + 4 * N  # a parametric model's inertial parameters (10 N; a baked model's lanes leave them unread)
ROWS = ROW_P + 10 * N
#: a batch's rows step side by side in lanes (``step_rows``) in blocks of at least this many; fewer, one at a time
#: through :func:`integrate` (a lane block costs its ``LANES`` states whatever the count in use, and a single state,
#: a single environment's, is fastest alone)
MIN_LANES = LANES // 4
SIGNATURES = {}  # name -> numba signature; compiled by the builder, loaded from numba's cache afterwards


def kernel(signature, parallel=False):
    """Register ``fn`` under its numba ``signature`` and wrap it in a cached, GIL-free ``njit`` (``parallel``: its
    ``prange`` loops across numba's threads)."""

    def register(fn):
        SIGNATURES[fn.__name__] = signature
        if parallel:
            return njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH, parallel=True)(fn)
        return helper(fn)

    return register


def helper(fn):
    """A cached, GIL-free ``njit`` of no declared signature: compiled for the types of the kernels that call it."""
    return njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)(fn)


# -- generated kernels --
@helper
def bias_1(q, qd, M, hw, p):
    """Stand-in for the generated kernel: the lower triangle of ``M(q)`` and ``h(q, qd) = c + g`` (a parametric
    model's reads its inertial parameters ``p``; this unit model, as a baked one, ignores them)."""
    for i in range(N):
        hw[i] = 0.0
        for j in range(i + 1):
            M[i, j] = 1.0 if i == j else 0.0


@helper
def bias_lanes(W):
    """Stand-in for the generated kernel: :func:`bias_1` of ``LANES`` states at once, in the lane block's work array ``W``: from its rows ``ROW_X`` on (``sin q``, ``cos q``, ``q``, ``qd``; N each) to its rows
    ``ROW_Y`` on (``M``'s lower triangle, :data:`TRI` rows, row by row, then ``h``, N rows); this unit model: ``M = I``,
    ``h = 0``."""
    for l in range(LANES):
        t = 0
        for i in range(N):
            for j in range(i + 1):
                W[(ROW_Y + t) * LANES + l] = 1.0 if i == j else 0.0
                t += 1
        for i in range(N):
            W[(ROW_Y + TRI + i) * LANES + l] = 0.0


# -- end of stand-ins --


@helper
def solve_fd(q, qd, tau, b, h, out, Mw, hw, p=None):
    """``qdd = (M + h B)^-1 (tau - h(q, qd) - B qd)`` with ``B = diag(b)`` the viscous joint damping.

    ``h = 0`` is forward dynamics with damping; ``h`` the step of semi-implicit Euler treats the damping
    implicitly (``M (qd' - qd) = h (tau - bias - B qd')``), stable for any damping. Cholesky ``M = L L^T`` in
    place, then two triangular solves (:mod:`mr_gym.symbolic.jit.linalg`; NaN if the matrix is not positive definite).
    Returns whether it was; ``Mw`` then holds the factor ``L`` (a caller's further solves, the derivatives').
    ``p``: the inertial parameters ``bias_1`` reads (``None`` for a baked model).
    """
    bias_1(q, qd, Mw, hw, p)
    for j in range(N):
        Mw[j, j] += h * b[j]
    if not cholesky_inplace(Mw, N):
        for i in range(N):
            out[i] = np.nan
        return False
    for i in range(N):
        out[i] = tau[i] - hw[i] - b[i] * qd[i]
    cholesky_solve_inplace(Mw, out, N)
    return True


@helper
def integrate(q, qd, tau, b, dt, substeps, method, Mw, k, p=None):
    """Advance (q, qd) in place by substeps of dt/substeps under constant tau and viscous joint damping b.

    method 0: semi-implicit Euler (velocity, then position; first order), the damping implicit;
    1: classical RK4, the damping ``-b qd`` evaluated at every stage.
    Mw (N, N) and k (9, N) are work arrays, so kernels that step in a loop allocate nothing.
    ``p``: the inertial parameters (``None`` for a baked model), passed to :func:`solve_fd`.
    """
    h = dt / substeps
    hw = k[8]
    for _ in range(substeps):
        if method == 0:
            solve_fd(q, qd, tau, b, h, k[0], Mw, hw, p)
            for i in range(N):
                qd[i] += h * k[0, i]
                q[i] += h * qd[i]
        else:
            # k rows: 0 a1, 1 a2, 2 a3, 3 a4, 4 q_tmp, 5 qd_tmp, 6 acc q-rate, 7 acc qd-rate
            solve_fd(q, qd, tau, b, 0.0, k[0], Mw, hw, p)
            for i in range(N):
                k[4, i] = q[i] + 0.5 * h * qd[i]
                k[5, i] = qd[i] + 0.5 * h * k[0, i]
                k[6, i] = qd[i]
                k[7, i] = k[0, i]
            solve_fd(k[4], k[5], tau, b, 0.0, k[1], Mw, hw, p)
            for i in range(N):
                k[6, i] += 2.0 * k[5, i]
                k[7, i] += 2.0 * k[1, i]
                k[4, i] = q[i] + 0.5 * h * k[5, i]
                k[5, i] = qd[i] + 0.5 * h * k[1, i]
            solve_fd(k[4], k[5], tau, b, 0.0, k[2], Mw, hw, p)
            for i in range(N):
                k[6, i] += 2.0 * k[5, i]
                k[7, i] += 2.0 * k[2, i]
                k[4, i] = q[i] + h * k[5, i]
                k[5, i] = qd[i] + h * k[2, i]
            solve_fd(k[4], k[5], tau, b, 0.0, k[3], Mw, hw, p)
            for i in range(N):
                q[i] += h / 6.0 * (k[6, i] + k[5, i])
                qd[i] += h / 6.0 * (k[7, i] + k[3, i])


@helper
def solve_fd_lanes(W, src, h):
    """:func:`solve_fd` of ``LANES`` states at once, in the work array ``W``: the states ``q``,
    ``qd`` at its rows ``src``, ``src + N`` (``ROW_S``, or RK4's trial state ``ROW_T``), the torques and the damping
    ``B`` (each state's own diagonal) at ``ROW_S + 2 N``, ``ROW_S + 3 N``; the accelerations ``(M + h B)^-1 (tau -
    h(q, qd) - B qd)`` (ch 8.3.3) into the rows ``ROW_A``. :func:`bias_lanes`, then the Cholesky factorisation ``M +
    h B = L L^T`` in place of ``M`` and the two triangular solves, :func:`solve_fd`'s arithmetic in its order: each
    lane's is its own, so a state's result depends neither on its lane nor on the states beside it. A pivot that is
    not positive (``M + h B`` not positive definite) makes its lane's accelerations NaN, as :func:`solve_fd` does."""
    for i in range(N):
        for l in range(LANES):
            x = W[(src + i) * LANES + l]
            W[(ROW_X + i) * LANES + l] = sin(x)
            W[(ROW_X + N + i) * LANES + l] = cos(x)
            W[(ROW_X + 2 * N + i) * LANES + l] = x
            W[(ROW_X + 3 * N + i) * LANES + l] = W[(src + N + i) * LANES + l]
    bias_lanes(W)
    for i in range(N):
        d = (ROW_Y + i * (i + 1) // 2 + i) * LANES
        for l in range(LANES):
            W[d + l] += h * W[(ROW_S + 3 * N + i) * LANES + l]
    for j in range(N):
        jj = ROW_Y + j * (j + 1) // 2
        for l in range(LANES):
            s = W[(jj + j) * LANES + l]
            for k in range(j):
                s -= W[(jj + k) * LANES + l] * W[(jj + k) * LANES + l]
            W[(jj + j) * LANES + l] = sqrt(s) if s > 0.0 else np.nan
        for i in range(j + 1, N):
            ii = ROW_Y + i * (i + 1) // 2
            for l in range(LANES):
                s = W[(ii + j) * LANES + l]
                for k in range(j):
                    s -= W[(ii + k) * LANES + l] * W[(jj + k) * LANES + l]
                W[(ii + j) * LANES + l] = s / W[(jj + j) * LANES + l]
    for i in range(N):  # L y = tau - h - B qd
        ii = ROW_Y + i * (i + 1) // 2
        for l in range(LANES):
            s = (W[(ROW_S + 2 * N + i) * LANES + l] - W[(ROW_Y + TRI + i) * LANES + l]
                 - W[(ROW_S + 3 * N + i) * LANES + l] * W[(ROW_X + 3 * N + i) * LANES + l])  # fmt: skip
            for k in range(i):
                s -= W[(ii + k) * LANES + l] * W[(ROW_A + k) * LANES + l]
            W[(ROW_A + i) * LANES + l] = s / W[(ii + i) * LANES + l]
    for i in range(N - 1, -1, -1):  # L^T x = y
        for l in range(LANES):
            s = W[(ROW_A + i) * LANES + l]
            for k in range(i + 1, N):
                s -= W[(ROW_Y + k * (k + 1) // 2 + i) * LANES + l] * W[(ROW_A + k) * LANES + l]
            W[(ROW_A + i) * LANES + l] = s / W[(ROW_Y + i * (i + 1) // 2 + i) * LANES + l]


@helper
def lanes_in(q, qd, r0, r1, tau, b, W):
    """The states ``r0`` to ``r1 - 1`` of a batch (``q``, ``qd``: (B, N)), their torques ``tau[r - r0]`` and damping
    ``b[r - r0]`` into the lanes ``0`` to ``r1 - r0 - 1`` of the work array ``W``, from its row ``ROW_S`` on."""
    for r in range(r0, r1):
        for i in range(N):
            W[(ROW_S + i) * LANES + r - r0] = q[r, i]
            W[(ROW_S + N + i) * LANES + r - r0] = qd[r, i]
            W[(ROW_S + 2 * N + i) * LANES + r - r0] = tau[r - r0, i]
            W[(ROW_S + 3 * N + i) * LANES + r - r0] = b[r - r0, i]


@helper
def lanes_out(q, qd, r0, r1, W):
    """The states ``r0`` to ``r1 - 1`` of a batch back from their lanes (:func:`lanes_in`)."""
    for r in range(r0, r1):
        for i in range(N):
            q[r, i] = W[(ROW_S + i) * LANES + r - r0]
            qd[r, i] = W[(ROW_S + N + i) * LANES + r - r0]


@helper
def integrate_lanes(W, h, method):
    """:func:`integrate` of the ``LANES`` states of the work array ``W`` (:func:`lanes_in`'s rows), one step ``h``:
    semi-implicit Euler (``method`` 0, the damping implicit) or RK4 (1), through :func:`solve_fd_lanes`,
    :func:`integrate`'s arithmetic in its order."""
    # each a row's first entry: of a block of N rows of LANES, one flat stretch of W
    q_, qd_, a_ = ROW_S * LANES, (ROW_S + N) * LANES, ROW_A * LANES
    qt, qdt, rq, rqd = ROW_T * LANES, (ROW_T + N) * LANES, (ROW_T + 2 * N) * LANES, (ROW_T + 3 * N) * LANES
    for stage in range(1 if method == 0 else 4):  # one call of solve_fd_lanes in the code: one copy of the model
        solve_fd_lanes(W, ROW_S if stage == 0 else ROW_T, h if method == 0 else 0.0)
        if method == 0:
            for e in range(N * LANES):
                W[qd_ + e] += h * W[a_ + e]
                W[q_ + e] += h * W[qd_ + e]
        elif stage == 0:  # as integrate: the trial state (qt, qdt), and the sums of the rates (rq, rqd)
            for e in range(N * LANES):
                W[qt + e] = W[q_ + e] + 0.5 * h * W[qd_ + e]
                W[qdt + e] = W[qd_ + e] + 0.5 * h * W[a_ + e]
                W[rq + e] = W[qd_ + e]
                W[rqd + e] = W[a_ + e]
        elif stage < 3:
            step = 0.5 * h if stage == 1 else h
            for e in range(N * LANES):
                W[rq + e] += 2.0 * W[qdt + e]
                W[rqd + e] += 2.0 * W[a_ + e]
                W[qt + e] = W[q_ + e] + step * W[qdt + e]
                W[qdt + e] = W[qd_ + e] + step * W[a_ + e]
        else:
            for e in range(N * LANES):
                W[q_ + e] += h / 6.0 * (W[rq + e] + W[qdt + e])
                W[qd_ + e] += h / 6.0 * (W[rqd + e] + W[a_ + e])


# -- a baked model's entry points --


@kernel("void(float64[::1], float64[::1], float64[::1], float64[::1])")
def forward_dynamics_1(q, qd, tau, out):
    solve_fd(q, qd, tau, np.zeros(N), 0.0, out, np.empty((N, N)), np.empty(N))


@kernel("void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])")
def forward_dynamics_b(q, qd, tau, out):
    Mw = np.empty((N, N))
    hw = np.empty(N)
    b0 = np.zeros(N)
    for b in range(q.shape[0]):
        solve_fd(q[b], qd[b], tau[b], b0, 0.0, out[b], Mw, hw)


@kernel(
    "void(float64[::1], float64[::1], float64[::1], float64[::1], float64, int64, int64, float64[:, ::1], "
    "float64[:, ::1])"
)
def step_work(q, qd, tau, b, dt, substeps, method, Mw, k):
    """:func:`integrate` with caller-owned work arrays Mw (N, N) and k (9, N), so kernels that step in a loop
    allocate nothing."""
    integrate(q, qd, tau, b, dt, substeps, method, Mw, k)


@kernel("float64[::1]()")
def lane_work():
    """A lane block's work array (:data:`ROWS` rows of ``LANES``), for :func:`step_rows`; zeros, so that lanes no
    state was written into compute a state at rest, never uninitialised memory."""
    return np.zeros(ROWS * LANES)


#: the signature of the two block integrators, :func:`step_each` and :func:`step_rows`: one can stand for the other
ROWS_SIGNATURE = (
    "void(float64[:, ::1], float64[:, ::1], int64, int64, float64[:, ::1], float64[:, ::1], float64, int64, "
    "float64[::1], float64[:, ::1], float64[:, ::1])"
)


@kernel(ROWS_SIGNATURE)
def step_each(q, qd, r0, r1, tau, b, dt, method, W, Mw, k):
    """:func:`step_rows` of a block too small for the lanes: the states ``r0`` to ``r1 - 1`` one at a time through
    :func:`integrate` (``W`` unread). A program that only ever steps fewer than :data:`MIN_LANES` states at once (a
    single environment) calls this and never compiles the lane code."""
    for r in range(r0, r1):
        integrate(q[r], qd[r], tau[r - r0], b[r - r0], dt, 1, method, Mw, k)


@kernel(ROWS_SIGNATURE)
def step_rows(q, qd, r0, r1, tau, b, dt, method, W, Mw, k):
    """The states ``r0`` to ``r1 - 1`` of a batch (``q``, ``qd``: (B, N), advanced in place; at most ``LANES``
    states), one step ``dt`` each under its torques ``tau[r - r0]`` and its damping ``b[r - r0]`` (``(LANES, N)``
    each): semi-implicit Euler (``method`` 0, the damping implicit) or RK4 (1), :func:`integrate`'s arithmetic in
    its order. At least :data:`MIN_LANES` states go side by side in the lanes of the work array ``W``
    (:func:`lane_work`; from its row ``ROW_S`` on ``q``, ``qd``, the torques and the damping, N rows of ``LANES``
    each) through :func:`solve_fd_lanes`; fewer, one at a time (:func:`step_each`; work arrays ``Mw`` (N, N), ``k``
    (9, N)). Every lane runs the same instructions (each loop over the lanes has a constant trip count: no
    lane is left to a scalar remainder loop), so a state steps to the same bits in any lane, whatever the other lanes
    hold (lanes not in use are computed and ignored); those bits may differ from :func:`integrate`'s in the last
    place (a fused multiply-add formed in one and not in the other)."""
    if r1 - r0 < MIN_LANES:
        step_each(q, qd, r0, r1, tau, b, dt, method, W, Mw, k)
        return
    lanes_in(q, qd, r0, r1, tau, b, W)
    integrate_lanes(W, dt, method)
    lanes_out(q, qd, r0, r1, W)


@kernel("void(float64[::1], float64[::1], float64[::1], float64[::1], float64, int64, int64)")
def step_1(q, qd, tau, b, dt, substeps, method):
    integrate(q, qd, tau, b, dt, substeps, method, np.empty((N, N)), np.empty((9, N)))


@kernel("void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64, int64, int64)")
def step_b(q, qd, tau, b, dt, substeps, method):
    Mw = np.empty((N, N))
    k = np.empty((9, N))
    for i in range(q.shape[0]):
        integrate(q[i], qd[i], tau[i], b, dt, substeps, method, Mw, k)
