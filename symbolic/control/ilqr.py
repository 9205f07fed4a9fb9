"""Iterative LQR over the compiled step and its exact derivatives, with box torque limits.

The problem: torques ``u_0 .. u_{N-1}`` that minimise ``sum_k dt l(x_k, u_k) + l_N(x_N)`` where ``x_{k+1} =
f(x_k, u_k)`` is :meth:`~mr_gym.symbolic.CompiledModel.step` (semi-implicit Euler or RK4, what the environments
integrate) and ``lo <= u_k <= hi``. Each iteration linearises the step along the current trajectory
(:meth:`~mr_gym.symbolic.CompiledModel.step_derivatives`, one batch call), runs the Riccati recursion backwards
with Gauss-Newton cost Hessians (``J^T W J`` of each residual, as Crocoddyl does), solving each step's box QP by
projected Newton (Tassa, Mansard and Todorov, ICRA 2014), then rolls the new controls ``u + alpha k + K (x - x_ref)``
forward with a backtracking line search on the expected reduction, adapting a Levenberg-Marquardt term ``mu``
(Tassa, Erez and Todorov, IROS 2012). Every accepted iteration lowers the cost, and every trajectory it returns
satisfies the dynamics exactly (it is a rollout).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..rigid_motions import matrix_log3, so3_to_vec

__all__ = ["ILQRResult", "PoseCost", "StateCost", "ilqr"]


def _rotation_error(R_err):
    """``phi = log(R_err)`` as a vector (ch 3, eq 3.58; exact at and near pi) and the inverse of the right
    Jacobian of SO(3) there, ``Jr^-1(phi) = 1 + [phi]/2 + (1/theta^2 - (1 + cos theta) / (2 theta sin theta))
    [phi]^2``: ``d phi = Jr^-1 omega_b`` for a body rotation ``omega_b`` (pinocchio's ``Jlog3``)."""
    phi = np.asarray(so3_to_vec(matrix_log3(R_err)), dtype=float)
    theta = float(np.linalg.norm(phi))
    W = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    if theta < 1e-6:
        c = 1.0 / 12.0 + theta * theta / 720.0  # the series of the coefficient below
    elif np.pi - theta < 1e-6:
        c = 1.0 / (theta * theta)  # (1 + cos theta) / sin theta -> 0 at pi
    else:
        c = 1.0 / (theta * theta) - (1.0 + np.cos(theta)) / (2.0 * theta * np.sin(theta))
    return phi, np.eye(3) + 0.5 * W + c * (W @ W)


@dataclass
class PoseCost:
    """Reaching the pose ``target`` (4 x 4, in SE(3)) with the tool frame of ``model``'s robot:

    - running, times ``dt``: ``1/2 w_state |x - x_ref|^2 + 1/2 w_torque |u|^2`` (``x_ref = (q_ref, 0)``);
    - final: ``1/2 w_position |p(q) - p_d|^2 + 1/2 w_rotation |log(R_d^T R(q))|^2 + 1/2 w_velocity |qd|^2``.

    These are Crocoddyl's ``ResidualModelState``, ``ResidualModelControl``, ``ResidualModelFrameTranslation``
    and ``ResidualModelFrameRotation`` with quadratic activations, weighted the same way, so its solvers minimise the
    very same function. Gradients are exact (the compiled ``J_b``, ch 5.1.3, and ``Jr^-1`` of the log, ch 3); the
    Hessians are Gauss-Newton, ``J^T W J``.
    """

    model: object
    target: np.ndarray
    q_ref: np.ndarray
    w_state: float = 1e-2
    w_torque: float = 1e-4
    w_position: float = 1e4
    w_rotation: float = 1e3
    w_velocity: float = 10.0
    _n: int = field(init=False, repr=False)

    def __post_init__(self):
        self._n = n = self.model.n
        T = np.asarray(self.target, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"target must be a finite 4 x 4 pose; got shape {T.shape}")
        if np.abs(T[:3, :3] @ T[:3, :3].T - np.eye(3)).max() > 1e-6:
            raise ValueError("target's rotation must be orthonormal")
        self.target = T
        self.q_ref = np.asarray(self.q_ref, dtype=float)
        if self.q_ref.shape != (n,):
            raise ValueError(f"q_ref must have shape ({n},); got {self.q_ref.shape}")
        for name in ("w_state", "w_torque", "w_position", "w_rotation", "w_velocity"):
            w = getattr(self, name)
            if not (np.isfinite(w) and w >= 0):
                raise ValueError(f"{name} must be a non-negative number; got {w!r}")
        if self.w_torque <= 0:
            raise ValueError("w_torque must be positive (the torque Hessian)")

    def running(self, X, U, dt):
        """``(l, lx, lu, lxx, luu)`` of the running cost at ``X`` ``(N, 2n)``, ``U`` ``(N, n)``: ``l`` ``(N,)``,
        the gradients per knot, the (constant) Hessians."""
        n = self._n
        dx = X.copy()
        dx[:, :n] -= self.q_ref
        l = 0.5 * dt * (self.w_state * np.sum(dx * dx, axis=1) + self.w_torque * np.sum(U * U, axis=1))
        return (l, dt * self.w_state * dx, dt * self.w_torque * U, dt * self.w_state * np.eye(2 * n),
                dt * self.w_torque * np.eye(n))  # fmt: skip

    def errors(self, q):
        """The final pose's position error ``p(q) - p_d`` (m) and rotation error ``log(R_d^T R(q))`` (rad)."""
        T = self.model.fk(q)
        phi, _ = _rotation_error(self.target[:3, :3].T @ T[:3, :3])
        return T[:3, 3] - self.target[:3, 3], phi

    def final(self, x):
        """``(l, lx, lxx)`` of the final cost at ``x`` ``(2n,)``."""
        n = self._n
        q, qd = x[:n], x[n:]
        T = self.model.fk(q)
        R = T[:3, :3]
        Jb = self.model.jacobian_body(q)  # rows: omega_b, v_b (ch 5.1.3)
        e_p = T[:3, 3] - self.target[:3, 3]
        J_p = R @ Jb[3:]  # dp/dq: the body linear velocity in the space frame
        phi, Jr_inv = _rotation_error(self.target[:3, :3].T @ R)
        J_r = Jr_inv @ Jb[:3]
        l = 0.5 * (self.w_position * e_p @ e_p + self.w_rotation * phi @ phi + self.w_velocity * qd @ qd)
        lx = np.concatenate([self.w_position * J_p.T @ e_p + self.w_rotation * J_r.T @ phi, self.w_velocity * qd])
        lxx = np.zeros((2 * n, 2 * n))
        lxx[:n, :n] = self.w_position * J_p.T @ J_p + self.w_rotation * J_r.T @ J_r
        lxx[n:, n:] = self.w_velocity * np.eye(n)
        return l, lx, lxx


class StateCost:
    """Reaching the state ``goal`` ``(2n,)``: running ``1/2 dt ((x - goal)^T Q (x - goal) + r |u|^2)``, final
    ``1/2 (x - goal)^T Q_final (x - goal)``; ``Q``, ``Q_final`` the diagonals ``(2n,)``, ``r > 0``. The angles of the
    joints ``wrap`` (booleans ``(n,)``; default none) are compared the short way round, ``x - goal`` wrapped into
    ``[-pi, pi)``: a swing-up to upright from either side. ``speed_limits`` ``(n,)`` (default none) adds ``1/2 dt
    w_limit sum_j max(0, |qd_j| - limit_j)^2``, a soft bound that keeps the plan within an environment's speed
    limiter. Exact gradients, Gauss-Newton Hessians."""

    def __init__(self, goal, Q, r, Q_final, wrap=None, speed_limits=None, w_limit: float = 1e3):
        self.goal = np.asarray(goal, dtype=float)
        k = self.goal.shape[0]
        if self.goal.shape != (k,) or k % 2 or not np.all(np.isfinite(self.goal)):
            raise ValueError(f"goal must be a finite state (q, qd) of shape (2n,); got shape {self.goal.shape}")
        self._n = n = k // 2
        self.Q, self.Q_final = (np.diag(self._weights(name, w, k)) for name, w in (("Q", Q), ("Q_final", Q_final)))
        if not (np.isfinite(r) and r > 0):
            raise ValueError(f"r must be a positive number (the torque Hessian); got {r!r}")
        self.r = float(r)
        self.wrap = np.zeros(n, dtype=bool) if wrap is None else np.asarray(wrap, dtype=bool)
        if self.wrap.shape != (n,):
            raise ValueError(f"wrap must be {n} booleans; got shape {self.wrap.shape}")
        self.speed_limits = None
        if speed_limits is not None:
            self.speed_limits = np.asarray(speed_limits, dtype=float)
            if self.speed_limits.shape != (n,) or not np.all(self.speed_limits > 0):
                raise ValueError(f"speed_limits must be {n} positive numbers; got {speed_limits!r}")
        if not (np.isfinite(w_limit) and w_limit >= 0):
            raise ValueError(f"w_limit must be a non-negative number; got {w_limit!r}")
        self.w_limit = float(w_limit)

    @staticmethod
    def _weights(name, w, k):
        w = np.broadcast_to(np.asarray(w, dtype=float), (k,)) if np.ndim(w) == 0 else np.asarray(w, dtype=float)
        if w.shape != (k,) or not np.all(np.isfinite(w) & (w >= 0)):
            raise ValueError(f"{name} must be {k} non-negative weights (the diagonal); got {w!r}")
        return w

    def error(self, X):
        """``X - goal`` (any leading shape), the wrapping joints' angles wrapped into ``[-pi, pi)``."""
        d = np.array(X, dtype=float) - self.goal
        q = d[..., : self._n]
        q[..., self.wrap] = np.mod(q[..., self.wrap] + np.pi, 2 * np.pi) - np.pi
        return d

    def running(self, X, U, dt):
        n = self._n
        d = self.error(X)
        l = 0.5 * dt * (np.einsum("ni,ij,nj->n", d, self.Q, d) + self.r * np.sum(U * U, axis=1))
        lx, lxx = dt * d @ self.Q, dt * self.Q
        if self.speed_limits is not None:
            qd = X[:, n:]
            over = np.maximum(np.abs(qd) - self.speed_limits, 0.0)
            l = l + 0.5 * dt * self.w_limit * np.sum(over * over, axis=1)
            lx = lx.copy()
            lx[:, n:] += dt * self.w_limit * over * np.sign(qd)
            lxx = np.repeat(lxx[None], X.shape[0], axis=0)
            lxx[:, np.arange(n, 2 * n), np.arange(n, 2 * n)] += dt * self.w_limit * (over > 0)
        return l, lx, dt * self.r * U, lxx, dt * self.r * np.eye(n)

    def final(self, x):
        d = self.error(x)
        return 0.5 * d @ self.Q_final @ d, self.Q_final @ d, self.Q_final


@dataclass
class ILQRResult:
    """What :func:`ilqr` found: the trajectory ``q``, ``qd`` ``(N + 1, n)``, the torques ``tau`` ``(N, n)``, the
    feedback gains ``K`` ``(N, n, 2n)`` (``u = tau + K (x - x_k)`` tracks it), the ``cost`` and the cost after
    each iteration (``costs[0]`` the initial guess's), whether it ``converged``, and the wall time."""

    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    K: np.ndarray
    cost: float
    costs: list
    iterations: int
    converged: bool
    seconds: float


def ilqr(model, q0, qd0, cost, horizon: int, dt: float, *, tau_init=None, tau_limits=None, substeps: int = 1,
         method: str = "euler", damping=None, iterations: int = 200, tolerance: float = 1e-7,
         progress=None) -> ILQRResult:  # fmt: skip
    """Optimise ``horizon`` torques from ``(q0, qd0)`` for ``cost`` (:class:`PoseCost` or an object with its
    ``running(X, U, dt)`` and ``final(x)``; :class:`StateCost`) through ``model.step(..., dt, substeps, method, damping)``, within
    ``|tau| <= tau_limits`` (``None``: no limits; a limit 0 is a passive joint, whose torque stays 0). ``tau_init`` ``(horizon, n)`` (default: the gravity torque at
    ``q0`` at every step). Stops when an iteration's expected reduction is below ``tolerance`` times the cost, or
    after ``iterations``; ``progress(iteration, cost, mu)`` after each iteration."""
    t0 = time.perf_counter()
    n = model.n
    q0 = np.asarray(q0, dtype=float)
    qd0 = np.asarray(qd0, dtype=float)
    if q0.shape != (n,) or qd0.shape != (n,):
        raise ValueError(f"q0 and qd0 must have shape ({n},); got {q0.shape}, {qd0.shape}")
    if int(horizon) != horizon or horizon < 1:
        raise ValueError(f"horizon must be a positive integer; got {horizon!r}")
    b = model.step_arguments(dt, substeps, method, damping)
    N = int(horizon)
    if tau_init is None:
        U = np.tile(model.gravity_forces(q0), (N, 1))
    else:
        U = np.array(tau_init, dtype=float)
        if U.shape != (N, n):
            raise ValueError(f"tau_init must have shape ({N}, {n}); got {U.shape}")
    limited = tau_limits is not None
    hi = np.full(n, np.inf)  # no limits: the bounds at infinity, which the kernels then skip
    if limited:
        hi = np.broadcast_to(np.asarray(tau_limits, dtype=float), (n,)).copy()
        if not (np.all(hi >= 0) and np.any(hi > 0)):
            raise ValueError(f"tau_limits must be non-negative (0: a passive joint), not all 0; got {tau_limits!r}")
        U = np.clip(U, -hi, hi)
    lo = -hi
    from ._riccati import backward  # numba: compiled on first use, then cached

    kernel = model.derivative_kernels.rollout
    code = model.METHODS[method]  # the integrator as the kernels number it (checked by step_arguments)

    def rollout(U, K=None, X_ref=None, U_ref=None, k=None, alpha=0.0):
        """The states of the torques ``U`` from ``x0`` (with ``K``: ``U_ref + alpha k + K (x - X_ref)``, written
        into ``U``), by the model's own integrator (the derivatives module's ``rollout`` kernel)."""
        X = np.empty((N + 1, 2 * n))
        if K is None:
            K, X_ref, U_ref, k = Kzero, X, U.copy(), np.zeros((N, n))
        kernel(x0, U, U_ref, k, K, X_ref, float(alpha), lo, hi, limited, b, float(dt), int(substeps), code, X)
        return X

    def total(X, U):
        if not np.all(np.isfinite(X)):
            return np.inf
        with np.errstate(over="ignore", invalid="ignore"):  # a line-search trial that flew off: an infinite cost
            J = float(cost.running(X[:-1], U, dt)[0].sum() + cost.final(X[-1])[0])
        return J if np.isfinite(J) else np.inf

    x0 = np.concatenate([q0, qd0])
    Kzero = np.zeros((N, n, 2 * n))
    X = rollout(U)
    J = total(X, U)
    if not np.isfinite(J):
        raise ValueError("the initial torques make the arm diverge: give tau_init")
    costs = [J]
    mu, mu_min, converged = 1e-6, 1e-9, False
    k = np.zeros((N, n))
    K = np.zeros((N, n, 2 * n))
    it = 0
    for it in range(1, iterations + 1):
        _, _, P = model.step_with_derivatives(X[:-1, :n], X[:-1, n:], U, dt, substeps, method, damping)
        A, B = np.ascontiguousarray(P[:, :, : 2 * n]), np.ascontiguousarray(P[:, :, 2 * n :])
        _, lx, lu, lxx, luu = (
            np.ascontiguousarray(np.broadcast_to(a, shape), dtype=float)
            for a, shape in zip(
                cost.running(X[:-1], U, dt), ((N,), (N, 2 * n), (N, n), (N, 2 * n, 2 * n), (N, n, n)), strict=True
            )
        )
        _, Vx, Vxx = cost.final(X[-1])
        dV = np.zeros(2)
        while True:  # the backward pass, mu raised until every Q_uu + mu 1 is positive definite
            ok = backward(A, B, lx, lu, lxx, luu, Vx.astype(float), Vxx.astype(float), mu, U, lo, hi, limited, k, K,
                          dV)  # fmt: skip
            if ok:
                break
            mu = max(10 * mu, 1e-6)
            if mu > 1e10:
                break
        if not ok:
            break
        if -(dV[0] + dV[1]) < tolerance * max(1.0, abs(J)):
            converged = True
            break
        accepted = False
        for alpha in 0.5 ** np.arange(12):
            Un = U.copy()
            Xn = rollout(Un, K, X, U, k, alpha)
            Jn = total(Xn, Un)
            expected = -(alpha * dV[0] + alpha * alpha * dV[1])
            if Jn < J and (J - Jn) >= 1e-4 * expected:
                accepted = True
                break
        if accepted:
            X, U, J = Xn, Un, Jn
            costs.append(J)
            mu = max(mu / 4, mu_min) if mu > mu_min else 0.0
        else:
            mu = max(10 * mu, 1e-6)
            if mu > 1e10:
                break
        if progress is not None:
            progress(it, J, mu)
    return ILQRResult(q=X[:, :n].copy(), qd=X[:, n:].copy(), tau=U, K=K, cost=J, costs=costs, iterations=it,
                      converged=converged, seconds=time.perf_counter() - t0)  # fmt: skip
