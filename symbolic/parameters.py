"""Inertial parameters (ch 8.2.1 and 8.4): the ten numbers of each link that the dynamics are linear in.

A link's spatial inertia about a frame ``{i}`` that is not at its centre of mass (ch 8, eq 8.42 moved by
``G_a = [Ad_{T_ba}]^T G_b [Ad_{T_ba}]``, eq 8.42's sequel) is, in the book's ``(omega, v)`` order,

    G_i = [[I_o, [h]], [[h]^T, m 1]],   h = m c,   I_o = I_c + m [c]^T [c]

with ``c`` the centre of mass in ``{i}`` and ``I_o`` the inertia about ``{i}``'s origin. Every entry is linear in
the ten parameters, in pinocchio's ``Inertia.toDynamicParameters`` order:

    pi_i = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)

**Frame convention.** ``{i}`` is the book's link frame, the frame of ``Robot.Mlist`` (at link ``i``'s *nominal*
centre of mass, axes as the robot's ``G_i`` has them), so a robot's own vector has ``m c = 0`` and ``I_o = I_c``;
a shifted centre of mass or a payload appears in ``m c`` and ``I_o``. The joint torques are then
``tau = Y(q, qd, qdd) pi`` with ``pi`` the ``10 n`` stacked vector (:func:`inertial_parameters`).
pinocchio's own regressor (``computeJointTorqueRegressor``) expresses each link in its joint frame: another frame,
the same torques, and a stacked regressor of the same rank.
"""

from __future__ import annotations

import numpy as np

from ._backend import backend_of, is_symbolic
from .rigid_motions import vec_to_so3

__all__ = [
    "PARAMETER_NAMES",
    "inertial_parameters",
    "joint_torque_regressor",
    "link_parameters",
    "parameter_symbols",
    "point_mass_parameters",
    "spatial_inertia_from_parameters",
]

#: the ten inertial parameters of a link, in pinocchio's ``toDynamicParameters`` order (``I`` about the frame's origin)
PARAMETER_NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


def spatial_inertia_from_parameters(pi):
    """The 6x6 spatial inertia ``[[I_o, [h]], [[h]^T, m 1]]`` (``(omega, v)`` order) of the ten parameters ``pi``
    (:data:`PARAMETER_NAMES`): NumPy for numbers, SymPy or SymEngine for symbols (module doc; ch 8, eq 8.42)."""
    xp = backend_of(pi)
    p = list(pi) if is_symbolic(pi) else np.asarray(pi, dtype=float).ravel()
    if len(p) != 10:
        raise ValueError(f"pi must hold the 10 inertial parameters {PARAMETER_NAMES}; got {len(p)} entries")
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = p
    rows = [
        [ixx, ixy, ixz, 0, -hz, hy],
        [ixy, iyy, iyz, hz, 0, -hx],
        [ixz, iyz, izz, -hy, hx, 0],
        [0, hz, -hy, m, 0, 0],
        [-hz, 0, hx, 0, m, 0],
        [hy, -hx, 0, 0, 0, m],
    ]
    if is_symbolic(pi):
        return xp.matrix(rows)
    return np.array(rows, dtype=float)


def link_parameters(G) -> np.ndarray:
    """The ten parameters (:data:`PARAMETER_NAMES`) of a numeric 6x6 spatial inertia ``G`` about a frame (the
    inverse of :func:`spatial_inertia_from_parameters`; ``ValueError`` if ``G`` has not that structure)."""
    G = np.asarray(G, dtype=float)
    if G.shape != (6, 6):
        raise ValueError(f"G must be a 6x6 spatial inertia; got shape {G.shape}")
    I_o, H, mI = G[:3, :3], G[:3, 3:], G[3:, 3:]
    m = mI[0, 0]
    h = np.array([H[2, 1], H[0, 2], H[1, 0]])  # [h] = H
    scale = max(1.0, np.abs(G).max())
    if (
        np.abs(G - G.T).max() > 1e-12 * scale
        or np.abs(mI - m * np.eye(3)).max() > 1e-12 * scale
        or np.abs(H - vec_to_so3(h)).max() > 1e-12 * scale
    ):
        raise ValueError("G must be [[I_o, [h]], [[h]^T, m 1]]: symmetric, m 1 below, [h] skew-symmetric beside it")
    return np.array([m, *h, I_o[0, 0], I_o[0, 1], I_o[1, 1], I_o[0, 2], I_o[1, 2], I_o[2, 2]])


def inertial_parameters(robot):
    """The robot's ``10 n`` inertial parameters ``pi`` (link by link, :data:`PARAMETER_NAMES` each, in the links'
    frames: the module's convention), so that ``Y(q, qd, qdd) pi`` is its inverse dynamics: a float array, or for
    a robot with symbols (``robot.is_symbolic``) a SymPy column of its expressions."""
    if getattr(robot, "is_symbolic", False):
        import sympy as sp

        def entries(G):
            return [G[3, 3], G[2, 4], G[0, 5], G[1, 3], G[0, 0], G[0, 1], G[1, 1], G[0, 2], G[1, 2], G[2, 2]]

        return sp.Matrix([e for G in robot.Glist for e in entries(np.asarray(G, dtype=object))])
    return np.concatenate([link_parameters(G) for G in robot.Glist])


def parameter_symbols(n: int, lib: str = "sympy"):
    """The ``10 n`` parameter symbols ``m_1, mc_x_1, ..., I_zz_n`` (``lib``: ``"sympy"`` or ``"symengine"``), real;
    the masses positive."""
    if lib == "symengine":
        import symengine as se

        return [se.Symbol(f"{name}_{i + 1}") for i in range(n) for name in PARAMETER_NAMES]
    if lib != "sympy":
        raise ValueError(f"lib must be 'sympy' or 'symengine'; got {lib!r}")
    import sympy as sp

    return [
        sp.Symbol(f"{name}_{i + 1}", real=True, positive=True if name == "m" else None)
        for i in range(n)
        for name in PARAMETER_NAMES
    ]


def _momentum_regressor(V) -> np.ndarray:
    """``K(V)`` (6 x 10) with ``G(pi) V = K(V) pi`` for a twist ``V = (omega, v)`` (``G`` of
    :func:`spatial_inertia_from_parameters`): ``[I_o omega + h x v ; m v + omega x h]``, linear in ``pi``."""
    w, v = V[:3], V[3:]
    K = np.zeros((6, 10))
    K[:3, 1:4] = -vec_to_so3(v)  # h x v = -[v] h
    K[:3, 4:] = [[w[0], w[1], 0, w[2], 0, 0], [0, w[0], w[1], 0, w[2], 0], [0, 0, 0, w[0], w[1], w[2]]]
    K[3:, 0] = v
    K[3:, 1:4] = vec_to_so3(w)  # omega x h
    return K


def joint_torque_regressor(robot, q, qd, qdd) -> np.ndarray:
    """The joint-torque regressor ``Y(q, qd, qdd)`` (n x 10n) with ``tau = Y pi`` (:func:`inertial_parameters`):
    recursive Newton-Euler (ch 8.3.2) with each link's wrench ``F_i = G_i Vdot_i - [ad_{V_i}]^T G_i V_i`` (eq 8.42)
    written ``(K(Vdot_i) - [ad_{V_i}]^T K(V_i)) pi_i`` and carried inwards by ``[Ad_{T_{i,i-1}}]^T`` to every joint
    it loads: ``Y_{j, i} = A_j^T [Ad_{T_{i,j}}]^T (K(Vdot_i) - [ad_{V_i}]^T K(V_i))`` for ``j <= i``.

    NumPy, one state, gravity ``robot.gravity``: the reference the compiled ``CompiledModel.regressor`` is tested
    against."""
    from .rigid_motions import ad, adjoint, matrix_exp6, trans_inv, vec_to_se3

    S, Mlist = np.asarray(robot.Slist, dtype=float), [np.asarray(M, dtype=float) for M in robot.Mlist]
    n = S.shape[1]
    q, qd, qdd = (np.asarray(x, dtype=float).reshape(n) for x in (q, qd, qdd))
    Mi = np.eye(4)
    V, Vd = np.zeros(6), np.concatenate([np.zeros(3), -np.asarray(robot.gravity, dtype=float)])
    A, Ad, blocks = [], [], []
    for i in range(n):  # the forward pass of Newton-Euler
        Mi = Mi @ Mlist[i]
        Ai = adjoint(trans_inv(Mi)) @ S[:, i]
        Adi = adjoint(matrix_exp6(vec_to_se3(Ai * -q[i])) @ trans_inv(Mlist[i]))  # [Ad_{T_{i,i-1}}]
        V = Adi @ V + Ai * qd[i]
        Vd = Adi @ Vd + Ai * qdd[i] + ad(V) @ Ai * qd[i]
        A.append(Ai)
        Ad.append(Adi)
        blocks.append(_momentum_regressor(Vd) - ad(V).T @ _momentum_regressor(V))
    Y = np.zeros((n, 10 * n))
    for i in range(n):  # link i's wrench, carried inwards
        P = blocks[i]
        for j in range(i, -1, -1):
            Y[j, 10 * i : 10 * i + 10] = A[j] @ P
            P = Ad[j].T @ P
    return Y


def point_mass_parameters(mass, position) -> np.ndarray:
    """The ten parameters of a point mass ``mass`` at ``position`` of a frame: ``(m, m p, m [p]^T [p])`` (ch 8:
    ``I_o = I_c + m [p]^T [p]`` with ``I_c = 0``). Many at once: masses ``(...,)`` and positions ``(..., 3)`` give
    ``(..., 10)``."""
    m = np.asarray(mass, dtype=float)
    p = np.asarray(position, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"position must be a point (x, y, z), or (..., 3); got shape {p.shape}")
    m, p = np.broadcast_arrays(m[..., None], p)
    m = m[..., 0]
    pp = np.einsum("...i,...i->...", p, p)
    I = m[..., None, None] * (pp[..., None, None] * np.eye(3) - p[..., :, None] * p[..., None, :])
    out = np.concatenate([m[..., None], m[..., None] * p, I[..., [0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]], axis=-1)
    return out
