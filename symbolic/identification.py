"""Identifying an arm's inertial parameters from measured motion and torques (ch 8, ``tau = Y(q, qd, qdd) pi``).

The joint torques are linear in the ``10 n`` inertial parameters (:mod:`~mr_gym.symbolic.parameters`), so a
trajectory's torques stacked over its samples are ``tau = W pi`` with ``W`` the stacked regressor. Some
parameters never move a joint and others move them only in fixed combinations: the **base parameters**
(:func:`base_parameters`) are the independent combinations, found from the structure of ``W`` by QR with column
pivoting. The pieces a user needs, each one function:

- :func:`excitation_trajectory`: periodic joint motion (a finite Fourier series) within the joint limits, chosen
  among seeded candidates for the smallest condition number of its base regressor;
- :func:`differentiate`: velocities and accelerations from sampled positions (Savitzky-Golay, zero phase);
- :func:`identify`: least squares on the base parameters, or (``physical=True``) on all ``10 n`` parameters
  kept physically consistent (positive mass, inertia triangle inequality) by the log-Cholesky parametrisation;
- :func:`identify_payload`: the mass (and centre of mass) of a payload at the tool, the arm known.

Every function takes a ``model``: a :class:`~mr_gym.symbolic.compiler.CompiledModel` (its compiled
``regressor``) or a :class:`~mr_gym.symbolic.robots.Robot` (the NumPy reference
:func:`~mr_gym.symbolic.parameters.joint_torque_regressor`, sample by sample).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .parameters import (
    PARAMETER_NAMES,
    inertial_parameters,
    joint_torque_regressor,
    point_mass_parameters,
    spatial_inertia_from_parameters,
)

__all__ = [
    "BaseParameters",
    "ExcitationTrajectory",
    "Identification",
    "Payload",
    "base_parameters",
    "differentiate",
    "excitation_trajectory",
    "identify",
    "identify_payload",
    "stacked_regressor",
]


def _robot(model):
    return getattr(model, "robot", model)


def _states(model, q, qd, qdd):
    n = _robot(model).n
    out = []
    for name, x in (("q", q), ("qd", qd), ("qdd", qdd)):
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != n:
            raise ValueError(f"{name} must have shape (K, {n}) (one row a sample); got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} contains NaN or infinite entries")
        out.append(np.ascontiguousarray(x))
    if not out[0].shape == out[1].shape == out[2].shape:
        raise ValueError(f"q, qd and qdd must have the same shape; got {[x.shape for x in out]}")
    return out


def stacked_regressor(model, q, qd, qdd) -> np.ndarray:
    """``W`` (K n x 10 n): the regressors ``Y(q_k, qd_k, qdd_k)`` of K samples stacked, so that the stacked
    torques are ``W pi``. ``q``, ``qd``, ``qdd``: ``(K, n)``."""
    q, qd, qdd = _states(model, q, qd, qdd)
    if hasattr(model, "regressor"):
        Y = model.regressor(q, qd, qdd)
    else:
        Y = np.stack([joint_torque_regressor(model, *s) for s in zip(q, qd, qdd, strict=True)])
    return Y.reshape(-1, Y.shape[-1])


# --------------------------------------------------------------------------- base parameters
@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of the inertial parameters: ``pi_base = E pi`` and ``W pi = W[:, columns] pi_base``.

    ``columns``: the independent columns of the stacked regressor (one parameter each); ``E`` (r x 10 n):
    ``pi_base = pi[columns] + beta pi[others]``, ``beta = R11^-1 R12`` from the pivoted QR ``W P = Q R``.
    """

    columns: np.ndarray
    E: np.ndarray
    names: tuple

    @property
    def count(self) -> int:
        return len(self.columns)

    def of(self, pi) -> np.ndarray:
        """The base parameters ``E pi`` of a full vector ``pi`` (10 n)."""
        return self.E @ np.asarray(pi, dtype=float)

    def describe(self, digits: int = 3) -> list[str]:
        """Each base parameter as a readable combination, e.g. ``I_zz_1 + 0.425 mc_x_2 + 0.181 m_2``."""
        out = []
        for row in self.E:
            terms = [(c, self.names[k]) for k, c in enumerate(row) if abs(c) > 10 ** (-digits - 3)]
            lead = [t for t in terms if abs(t[0] - 1) < 1e-12][:1] or terms[:1]
            rest = [t for t in terms if t not in lead]
            text = lead[0][1] + "".join(
                f" {'+' if c > 0 else '-'} " + (nm if abs(abs(c) - 1) < 1e-9 else f"{abs(c):.{digits}g} {nm}")
                for c, nm in rest
            )
            out.append(text)
        return out


def _random_states(robot, samples, rng):
    lim = robot.q_limits
    low, high = np.maximum(lim[:, 0], -np.pi), np.minimum(lim[:, 1], np.pi)
    q = low + (high - low) * rng.random((samples, robot.n))
    return q, rng.normal(size=(samples, robot.n)), rng.normal(size=(samples, robot.n))


def base_parameters(model, samples: int | None = None, seed: int = 0, tol: float = 1e-8) -> BaseParameters:
    """The base parameters of ``model``'s arm (:class:`BaseParameters`): QR with column pivoting (scipy) of the
    regressor stacked over ``samples`` random states (default ``20 n``, uniform joint angles within the limits,
    normal speeds and accelerations); a column counts as independent while ``|R_kk| > tol |R_11|``."""
    from scipy.linalg import qr

    robot = _robot(model)
    n = robot.n
    samples = 20 * n if samples is None else samples
    W = stacked_regressor(model, *_random_states(robot, samples, np.random.default_rng(seed)))
    scale = np.linalg.norm(W, axis=0)
    used = scale > tol * max(scale.max(), 1.0)  # columns that move no joint at all
    idx = np.flatnonzero(used)
    _, R, P = qr(W[:, idx] / scale[idx], mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    r = int(np.sum(d > tol * d[0]))
    beta = np.linalg.solve(R[:r, :r], R[:r, r:])  # W2 = W1 beta (in scaled columns)
    cols = idx[P[:r]]
    others = idx[P[r:]]
    E = np.zeros((r, 10 * n))
    E[np.arange(r), cols] = 1.0
    E[:, others] = beta * scale[others][None, :] / scale[cols][:, None]  # undo the column scaling
    order = np.argsort(cols)
    names = tuple(f"{nm}_{i + 1}" for i in range(n) for nm in PARAMETER_NAMES)
    return BaseParameters(columns=cols[order], E=E[order], names=names)


# --------------------------------------------------------------------------- excitation
@dataclass(frozen=True)
class ExcitationTrajectory:
    """``q_j(t) = q0_j + sum_l a_jl / (l w) sin(l w t) - b_jl / (l w) cos(l w t)``, ``w = 2 pi / period``
    (a finite Fourier series: periodic, so its samples average out noise over whole periods; Swevers et al., 1997).

    ``condition``: the condition number of its base regressor (columns scaled to unit norm), sampled at ``rate``.
    """

    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    period: float
    condition: float = field(default=np.nan)

    def __call__(self, t):
        """``(q, qd, qdd)`` at times ``t`` (K,): each ``(K, n)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2 * np.pi / self.period
        L = self.a.shape[1]
        lw = w * np.arange(1, L + 1)
        s, c = np.sin(np.outer(t, lw)), np.cos(np.outer(t, lw))  # (K, L)
        q = self.q0 + s @ (self.a / lw).T - c @ (self.b / lw).T
        qd = c @ self.a.T + s @ self.b.T
        qdd = (-s * lw) @ self.a.T + (c * lw) @ self.b.T
        return q, qd, qdd

    def sample(self, rate: float = 100.0, periods: int = 1):
        """``(t, q, qd, qdd)`` at ``rate`` Hz over ``periods`` whole periods."""
        t = np.arange(round(self.period * periods * rate)) / rate
        return (t, *self(t))


def _fit_limits(traj, robot, margin):
    """Scale the amplitudes so the motion keeps ``margin`` inside the joint-angle and speed limits."""
    t = np.linspace(0, traj.period, 400, endpoint=False)
    q, qd, _ = traj(t)
    lim = robot.q_limits
    low, high = np.maximum(lim[:, 0], -np.pi), np.minimum(lim[:, 1], np.pi)
    half = (1 - margin) * (high - low) / 2
    dev = np.abs(q - traj.q0).max(axis=0)
    speed = np.abs(qd).max(axis=0)
    k = np.minimum(half / np.maximum(dev, 1e-12), (1 - margin) * robot.qd_limits / np.maximum(speed, 1e-12))
    return ExcitationTrajectory((low + high) / 2, traj.a * k[:, None], traj.b * k[:, None], traj.period)


def excitation_trajectory(
    model, period: float = 10.0, harmonics: int = 5, candidates: int = 30, seed: int = 0, rate: float = 50.0,
    margin: float = 0.1,
) -> ExcitationTrajectory:  # fmt: skip
    """A well-conditioned excitation trajectory for identification (:class:`ExcitationTrajectory`).

    ``candidates`` seeded random Fourier series of ``harmonics`` harmonics of ``1 / period`` Hz, each centred
    mid-range and scaled to stay ``margin`` (a fraction) inside the joint-angle and speed limits; the one whose
    base regressor, sampled at ``rate`` Hz over a period, has the smallest condition number (columns scaled to
    unit norm) is returned, with that number as ``condition``."""
    if isinstance(harmonics, bool) or int(harmonics) != harmonics or harmonics < 1:
        raise ValueError(f"harmonics must be a whole number of at least 1; got {harmonics!r}")
    for name, x in (("period", period), ("rate", rate)):
        if not (np.isfinite(x) and x > 0):
            raise ValueError(f"{name} must be a positive number; got {x!r}")
    if not 0 <= margin < 1:
        raise ValueError(f"margin must be a fraction in [0, 1); got {margin!r}")
    harmonics = int(harmonics)
    robot = _robot(model)
    n = robot.n
    base = base_parameters(model)
    rng = np.random.default_rng(seed)
    best = None
    for _ in range(max(int(candidates), 1)):
        raw = ExcitationTrajectory(np.zeros(n), rng.normal(size=(n, harmonics)), rng.normal(size=(n, harmonics)),
                                   float(period))  # fmt: skip
        traj = _fit_limits(raw, robot, margin)
        _, q, qd, qdd = traj.sample(rate)
        W = stacked_regressor(model, q, qd, qdd)[:, base.columns]
        cond = float(np.linalg.cond(W / np.linalg.norm(W, axis=0)))
        if best is None or cond < best.condition:
            best = ExcitationTrajectory(traj.q0, traj.a, traj.b, traj.period, cond)
    return best


# --------------------------------------------------------------------------- filtering
def differentiate(q, dt: float, window: float = 0.1, order: int = 3):
    """``(q, qd, qdd)`` from positions ``q`` (K, n) sampled every ``dt`` seconds: a Savitzky-Golay filter
    (``scipy.signal.savgol_filter``: a least-squares polynomial of ``order`` over a sliding window of
    ``window`` seconds, differentiated; zero phase, so the torques need no matching delay)."""
    from scipy.signal import savgol_filter

    q = np.asarray(q, dtype=float)
    if q.ndim != 2:
        raise ValueError(f"q must have shape (K, n); got {q.shape}")
    if not dt > 0:
        raise ValueError(f"dt must be positive; got {dt!r}")
    length = round(window / dt) | 1  # odd
    if length <= order or length > len(q):
        raise ValueError(f"window must span more than order = {order} samples and at most all {len(q)}; got {length}")
    return tuple(savgol_filter(q, length, order, deriv=d, delta=dt, axis=0) for d in (0, 1, 2))


# --------------------------------------------------------------------------- identification
@dataclass(frozen=True)
class Identification:
    """What :func:`identify` found: ``base`` (the base parameters' values), ``parameters`` (a full 10 n vector
    consistent with them: physically consistent with ``physical=True``, else the base values on their columns and
    zero elsewhere), ``structure`` (:class:`BaseParameters`), the fit's RMS torque ``residual`` and, with
    ``damping=True``, the joints' viscous ``damping`` (n,), else ``None``."""

    base: np.ndarray
    parameters: np.ndarray
    structure: BaseParameters
    residual: float
    damping: np.ndarray | None = None

    def predict(self, model, q, qd, qdd) -> np.ndarray:
        """The identified model's torques ``(K, n)`` along ``(q, qd, qdd)`` (its damping ``b qd`` included)."""
        W = stacked_regressor(model, q, qd, qdd)[:, self.structure.columns]
        tau = (W @ self.base).reshape(len(np.atleast_2d(q)), -1)
        return tau if self.damping is None else tau + self.damping * np.asarray(qd, dtype=float)


def _torques(model, tau, K):
    tau = np.asarray(tau, dtype=float)
    n = _robot(model).n
    if tau.shape != (K, n) or not np.all(np.isfinite(tau)):
        raise ValueError(f"tau must be a finite array of shape ({K}, {n}), as q; got {tau.shape}")
    return tau.ravel()


def _pseudo_inertia_to_parameters(J) -> np.ndarray:
    """The ten parameters of a 4x4 pseudo-inertia ``J = [[Sigma, h], [h^T, m]]``, ``I_o = tr(Sigma) 1 - Sigma``."""
    S, h, m = J[:3, :3], J[:3, 3], J[3, 3]
    I = np.trace(S) * np.eye(3) - S
    return np.array([m, *h, I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def _log_cholesky(theta) -> np.ndarray:
    """The parameters of ``J = U U^T`` with ``U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2],
    [0, 0, e^d3, t3], [0, 0, 0, 1]]``: every ``theta`` in R^10 a physically consistent link (positive mass, inertia
    that satisfies the triangle inequality: ``J`` positive definite; Rucker and Wensing, 2022)."""
    al, d1, d2, d3, s12, s23, s13, t1, t2, t3 = theta
    U = np.exp(al) * np.array([[np.exp(d1), s12, s13, t1], [0, np.exp(d2), s23, t2], [0, 0, np.exp(d3), t3],
                               [0, 0, 0, 1.0]])  # fmt: skip
    return _pseudo_inertia_to_parameters(U @ U.T)


def _pseudo_inertia(pi10) -> np.ndarray:
    """The 4x4 pseudo-inertia ``J = [[Sigma, h], [h^T, m]]``, ``Sigma = tr(I_o)/2 1 - I_o``, of ten parameters."""
    I = spatial_inertia_from_parameters(pi10)[:3, :3]
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = pi10[1:4]
    J[3, 3] = pi10[0]
    return J


def _physical(pi10) -> bool:
    """Whether a link is physically consistent: its pseudo-inertia positive definite (Wensing et al., 2017)."""
    return bool(np.linalg.eigvalsh(_pseudo_inertia(pi10)).min() > 0)


def _log_cholesky_of(pi10) -> np.ndarray:
    """The inverse of :func:`_log_cholesky` for a physically consistent link (``J`` positive definite)."""
    J = _pseudo_inertia(pi10)
    # U upper triangular with U U^T = J: the Cholesky factor of J reversed
    P = np.eye(4)[::-1]
    U = P @ np.linalg.cholesky(P @ J @ P) @ P
    al = np.log(U[3, 3])
    U = U / U[3, 3]
    return np.array([al, np.log(U[0, 0]), np.log(U[1, 1]), np.log(U[2, 2]), U[0, 1], U[1, 2], U[0, 2], *U[:3, 3]])


def identify(
    model, q, qd, qdd, tau, *, physical: bool = False, damping: bool = False, prior=None, regularization: float = 1e-4
) -> Identification:
    """The inertial parameters that best explain torques ``tau`` (K, n) measured along ``(q, qd, qdd)`` (K, n).

    ``physical=False``: ordinary least squares on the base parameters (:func:`base_parameters`), ``W_b pi_b = tau``.
    ``physical=True``: all ``10 n`` parameters, each link's kept physically consistent by the log-Cholesky
    parametrisation (positive mass, the inertia's triangle inequality), by nonlinear least squares
    (``scipy.optimize.least_squares``) with a small pull (``regularization``, relative) towards ``prior`` (default
    the robot's own parameters), which fixes what the torques cannot see; its ``base`` is then ``E pi``.
    ``damping=True`` also fits each joint's viscous friction ``b_i`` (the torques ``tau = Y pi + B qd`` a motor
    delivers; columns ``diag(qd_k)`` beside the regressor's; kept ``b >= 0`` with ``physical=True``).
    """
    from scipy.optimize import least_squares

    q, qd, qdd = _states(model, q, qd, qdd)
    y = _torques(model, tau, len(q))
    structure = base_parameters(model)
    W = stacked_regressor(model, q, qd, qdd)
    n = _robot(model).n
    # viscous friction: torque b_i qd_i on joint i, the columns diag(qd_k) stacked (none without damping=True)
    D = (qd[:, :, None] * np.eye(n)).reshape(-1, n) if damping else np.zeros((len(y), 0))
    Wb = np.hstack([W[:, structure.columns], D])
    if len(y) < Wb.shape[1]:
        raise ValueError(f"{len(q)} samples give {len(y)} torques, fewer than the {Wb.shape[1]} unknowns: record more")
    x = np.linalg.lstsq(Wb, y, rcond=None)[0]
    r = structure.count
    if not physical:
        full = np.zeros(10 * n)
        full[structure.columns] = x[:r]
        b = x[r:] if damping else None
        return Identification(x[:r], full, structure, float(np.sqrt(np.mean((Wb @ x - y) ** 2))), b)
    prior = inertial_parameters(_robot(model)) if prior is None else np.asarray(prior, dtype=float)
    if prior.shape != (10 * n,):
        raise ValueError(f"prior must hold the {10 * n} inertial parameters; got shape {prior.shape}")
    k = D.shape[1]
    for i in range(n):
        if not _physical(prior[10 * i : 10 * i + 10]):
            raise ValueError(f"prior: link {i + 1}'s parameters are not physically consistent (its pseudo-inertia is "
                             "not positive definite: a point mass, a massless link); pass a prior that is")  # fmt: skip
    theta0 = np.concatenate(
        [*(_log_cholesky_of(prior[10 * i : 10 * i + 10]) for i in range(n)), np.sqrt(np.maximum(x[r:], 1e-6))]
    )
    scale = np.sqrt(regularization) * np.linalg.norm(y) / max(np.linalg.norm(prior), 1e-12)

    def params(theta):
        return np.concatenate([_log_cholesky(theta[10 * i : 10 * i + 10]) for i in range(n)])

    def residuals(theta):
        p, beta = params(theta), theta[10 * n :]
        return np.concatenate([W @ p + D @ beta**2 - y, scale * (p - prior)])

    def jacobian(theta):  # [W; scale 1] dpi/dtheta, dpi/dtheta block-diagonal (central differences, link by link)
        Dp = np.zeros((10 * n, 10 * n))
        for i in range(n):
            th = theta[10 * i : 10 * i + 10]
            for j in range(10):
                e = np.zeros(10)
                e[j] = 1e-6
                Dp[10 * i : 10 * i + 10, 10 * i + j] = (_log_cholesky(th + e) - _log_cholesky(th - e)) / 2e-6
        top = np.hstack([W @ Dp, D * (2 * theta[10 * n :])])
        return np.vstack([top, np.hstack([scale * Dp, np.zeros((10 * n, k))])])

    fit = least_squares(residuals, theta0, jac=jacobian, method="lm")
    full = params(fit.x)
    b = fit.x[10 * n :] ** 2 if damping else None
    predicted = W @ full + (D @ b if damping else 0.0)
    return Identification(structure.of(full), full, structure, float(np.sqrt(np.mean((predicted - y) ** 2))), b)


# --------------------------------------------------------------------------- payload
@dataclass(frozen=True)
class Payload:
    """A payload at the tool: ``mass`` (kg), ``com`` (its centre of mass in the tool frame, m) and ``parameters``
    (its ten parameters in the last link's frame, :data:`~mr_gym.symbolic.parameters.PARAMETER_NAMES`)."""

    mass: float
    com: np.ndarray
    parameters: np.ndarray


def identify_payload(model, q, qd, qdd, tau, *, offset=(0.0, 0.0, 0.0), full: bool = False, damping=None) -> Payload:
    """The payload at the tool that explains the torques ``tau`` beyond the known arm's own (``model``'s robot).

    The residual torques are linear in the last link's added parameters: ``tau - Y pi = Y_n delta_pi_n``.
    ``full=False``: a point mass at ``offset`` (the tool frame's coordinates, default its origin): one unknown,
    ``delta_pi_n = m pi_point(offset)``, by least squares. ``full=True``: its ten parameters (a full inertia) by
    minimum-norm least squares; the mass and centre of mass read from them (the mass is identifiable on any arm
    whose last link does not only spin about its own axis). ``tau`` are the motor torques, the joints' viscous
    friction ``B qd`` included: ``damping`` is ``B``'s diagonal (default the robot's own ``damping``; ``0`` for
    torques without friction)."""
    robot = _robot(model)
    n = robot.n
    q, qd, qdd = _states(model, q, qd, qdd)
    y = _torques(model, tau, len(q))
    offset = np.asarray(offset, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ValueError(f"offset must be a finite point (x, y, z) in the tool frame; got {offset!r}")
    b = np.broadcast_to(np.asarray(robot.damping if damping is None else damping, dtype=float), (n,))
    if not np.all(np.isfinite(b)):
        raise ValueError(f"damping must be finite; got {damping!r}")
    W = stacked_regressor(model, q, qd, qdd)
    residual = y - W @ inertial_parameters(robot) - (b * qd).ravel()
    Yn = W[:, 10 * (n - 1) :]
    T_tool = np.asarray(robot.Mlist[n], dtype=float)  # the tool frame in the last link's frame
    if not full:
        p = T_tool[:3, :3] @ offset + T_tool[:3, 3]
        unit = Yn @ point_mass_parameters(1.0, p)
        mass = float(unit @ residual / (unit @ unit))
        return Payload(mass, offset, point_mass_parameters(mass, p))
    delta = np.linalg.lstsq(Yn, residual, rcond=None)[0]
    mass = float(delta[0])
    c_link = delta[1:4] / mass if mass != 0 else np.zeros(3)
    com = T_tool[:3, :3].T @ (c_link - T_tool[:3, 3])  # into the tool frame
    return Payload(mass, com, delta)
