"""Chapter 8 of *Modern Robotics*: dynamics of open chains, derived symbolically.

Two independent routes to the same joint torques:

- **Lagrangian** (:func:`derive`): ``L = K - U`` with ``K = 1/2 qd^T M(q) qd``,
  ``M = sum_i J_i^T G_i J_i`` from each link's body Jacobian, ``U`` from the
  links' heights; the Euler-Lagrange equations; the Christoffel symbols,
  ``C(q, qd)``, ``c(q, qd)`` and ``g(q)``; the equations of motion in the
  sheet's three forms (0.2)-(0.4).
- **Newton-Euler** (:func:`inverse_dynamics`): the recursive algorithm of
  ch 8.3, whose backward pass is the rigid-body equation
  ``F_b = G_b Vdot_b - [ad_{V_b}]^T G_b V_b`` for each link. The functions here
  are the Modern Robotics library's (``InverseDynamics``, ``MassMatrix``, ...),
  numeric or symbolic.

``derive`` works in SymEngine (:class:`SymEngineFace`, much faster than SymPy on
large expression trees) and hands out SymPy matrices (:class:`Derivation`).

A robot may hold SymPy symbols (its lengths, masses, gravity: :class:`~mr_gym.symbolic.robots.Robot`), and
``derive(robot, parameters="inertial")`` writes the model in each link's ten inertial parameters
(:mod:`~mr_gym.symbolic.parameters`), with the regressor ``Y = d tau / d pi`` (``tau = Y pi``, ch 8.2.1).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import symengine as se

from ._backend import SYMENGINE, backend_of, is_symbolic
from .checks import expands_to_zero
from .kinematics import fkin_space, jacobian_space
from .parameters import PARAMETER_NAMES, parameter_symbols, spatial_inertia_from_parameters
from .rigid_motions import ad, adjoint, matrix_exp6, trans_inv, transform_twist, vec_to_se3
from .robots import Robot

__all__ = [
    "Derivation",
    "SymEngineFace",
    "derive",
    "end_effector_forces",
    "forward_dynamics",
    "gravity_forces",
    "identically_zero",
    "inverse_dynamics",
    "mass_matrix",
    "rigid_body_wrench",
    "vel_quadratic_forces",
]


# --------------------------------------------------------------------------- Newton-Euler (numeric or symbolic)
def rigid_body_wrench(G_b, V_b, Vdot_b):
    """The rigid-body equations in the body frame ``F_b = G_b Vdot_b - [ad_{V_b}]^T G_b V_b`` (ch 8, eq 8.42)."""
    xp = backend_of(G_b, V_b, Vdot_b)
    G = xp.mat(G_b, (6, 6), "G_b")
    V = xp.mat(V_b, (6,), "V_b")
    Vd = xp.mat(Vdot_b, (6,), "Vdot_b")
    return xp.mm(G, Vd) - xp.mm(xp.T(ad(V)), xp.mm(G, V))


def _rnea_args(thetalist, dthetalist, ddthetalist, g, Ftip, Mlist, Glist, Slist):
    xp = backend_of(thetalist, dthetalist, ddthetalist, g, Ftip)
    S = xp.mat(Slist, (6, None), "Slist")
    n = S.shape[1]
    Ml = [xp.mat(m, (4, 4), f"Mlist[{i}]") for i, m in enumerate(Mlist)]
    Gl = [xp.mat(G, (6, 6), f"Glist[{i}]") for i, G in enumerate(Glist)]
    if len(Ml) != n + 1 or len(Gl) != n:
        raise ValueError(
            f"Mlist must hold n + 1 = {n + 1} frames and Glist n = {n} inertias; got {len(Ml)} and {len(Gl)}"
        )
    vals = [
        xp.mat(v, (n,), name)
        for v, name in ((thetalist, "thetalist"), (dthetalist, "dthetalist"), (ddthetalist, "ddthetalist"))
    ]
    return xp, S, n, Ml, Gl, vals, xp.mat(g, (3,), "g"), xp.mat(Ftip, (6,), "Ftip")


def inverse_dynamics(thetalist, dthetalist, ddthetalist, g, Ftip, Mlist, Glist, Slist):
    """Recursive Newton-Euler inverse dynamics ``tau(theta, theta_dot, theta_ddot)`` (ch 8.3.2, the library's ``InverseDynamics``).

    Forward pass: each link's twist ``V_i = Ad_{T_i,i-1} V_{i-1} + A_i thd_i`` and
    acceleration ``Vd_i = Ad_{T_i,i-1} Vd_{i-1} + ad_{V_i} A_i thd_i + A_i thdd_i``, the
    base accelerating at ``-g`` to account for gravity. Backward pass: the
    rigid-body equation :func:`rigid_body_wrench` for each link, plus the
    wrench its child applies; ``tau_i = F_i^T A_i``. ``Ftip`` is the wrench the
    end-effector applies to the environment, in the end-effector frame.
    """
    xp, S, n, Ml, Gl, (th, thd, thdd), g, Ftip = _rnea_args(
        thetalist, dthetalist, ddthetalist, g, Ftip, Mlist, Glist, Slist
    )
    Mi = xp.eye(4)
    A, AdT = [], []
    V = xp.zeros(6)
    Vd = xp.vstack(xp.zeros(3), -g) if xp.symbolic else np.concatenate([np.zeros(3), -g])
    Vs, Vds = [], []
    for i in range(n):
        Mi = xp.mm(Mi, Ml[i])
        Ai = xp.mm(adjoint(trans_inv(Mi)), xp.col(S, i))
        Ti = xp.mm(matrix_exp6(vec_to_se3(Ai * -th[i])), trans_inv(Ml[i]))  # T_{i,i-1}
        Adi = adjoint(Ti)
        V = xp.mm(Adi, V) + Ai * thd[i]
        Vd = xp.mm(Adi, Vd) + Ai * thdd[i] + xp.mm(ad(V), Ai) * thd[i]
        A.append(Ai)
        AdT.append(Adi)
        Vs.append(V)
        Vds.append(Vd)
    AdT.append(adjoint(trans_inv(Ml[n])))
    F = Ftip
    tau = [None] * n
    for i in reversed(range(n)):
        F = xp.mm(xp.T(AdT[i + 1]), F) + rigid_body_wrench(Gl[i], Vs[i], Vds[i])
        tau[i] = xp.dot(F, A[i])
    return xp.vec(tau)


def mass_matrix(thetalist, Mlist, Glist, Slist):
    """``M(theta)``, column ``i`` the torques for ``theta_ddot = e_i`` without gravity or velocity (the library's ``MassMatrix``)."""
    xp = backend_of(thetalist)
    n = len(thetalist)
    cols = []
    for i in range(n):
        e = [0] * n
        e[i] = 1
        cols.append(inverse_dynamics(thetalist, [0] * n, e, [0, 0, 0], [0] * 6, Mlist, Glist, Slist))
    return xp.hstack(*cols) if xp.symbolic else np.column_stack(cols)


def vel_quadratic_forces(thetalist, dthetalist, Mlist, Glist, Slist):
    """Coriolis and centripetal torques ``c(theta, theta_dot)`` (the library's ``VelQuadraticForces``)."""
    n = len(thetalist)
    return inverse_dynamics(thetalist, dthetalist, [0] * n, [0, 0, 0], [0] * 6, Mlist, Glist, Slist)


def gravity_forces(thetalist, g, Mlist, Glist, Slist):
    """Gravity torques ``g(theta)`` (the library's ``GravityForces``)."""
    n = len(thetalist)
    return inverse_dynamics(thetalist, [0] * n, [0] * n, g, [0] * 6, Mlist, Glist, Slist)


def end_effector_forces(thetalist, Ftip, Mlist, Glist, Slist):
    """Joint torques ``J_b^T F_tip`` that create the tip wrench ``Ftip`` (the library's ``EndEffectorForces``)."""
    n = len(thetalist)
    return inverse_dynamics(thetalist, [0] * n, [0] * n, [0, 0, 0], Ftip, Mlist, Glist, Slist)


def forward_dynamics(thetalist, dthetalist, taulist, g, Ftip, Mlist, Glist, Slist):
    """``theta_ddot = M^{-1} (tau - c - g - J^T F_tip)`` (ch 8.3.3, the library's ``ForwardDynamics``)."""
    n = len(thetalist)
    h = inverse_dynamics(thetalist, dthetalist, [0] * n, g, Ftip, Mlist, Glist, Slist)
    Mm = mass_matrix(thetalist, Mlist, Glist, Slist)
    xp = backend_of(thetalist, dthetalist, taulist)
    tau = xp.mat(taulist, (n,), "taulist")
    return Mm.LUsolve(tau - h) if xp.symbolic else np.linalg.solve(Mm, tau - h)


# --------------------------------------------------------------------------- Lagrangian derivation
def _matrix(rows, cols, entry):
    return se.Matrix([[entry(i, j) for j in range(cols)] for i in range(rows)])


def identically_zero(expr, tol: float = 1e-10) -> bool:
    """Whether a trigonometric-polynomial expression (or every entry of a matrix) is identically zero.

    The equations of motion of a revolute arm (ch 8) are polynomials in ``sin``
    and ``cos`` of its joint angles and in the speeds; rewriting ``sin``/``cos``
    as exponentials and expanding leaves a sum of distinct monomials, zero
    exactly when every coefficient is (below ``tol``: floats such as ``g = 9.81``
    are inexact). A fraction of the time ``sympy.simplify`` takes, which is also
    not guaranteed to find zero.
    """
    import sympy as sp

    expr = _to_sympy(expr)
    return all(expands_to_zero(e, tol) for e in (list(expr) if isinstance(expr, sp.MatrixBase) else [expr]))


def _to_sympy(x):
    import sympy as sp

    return sp.Matrix(x) if isinstance(x, se.DenseMatrix) else sp.sympify(x)


def _sympy_column(entries):
    import sympy as sp

    return sp.Matrix(entries)


def _to_symengine(x):
    """A number (exact where a small fraction, :meth:`~mr_gym.symbolic._backend._Symbolic.exact`) or a SymPy
    or SymEngine expression, as SymEngine."""
    return se.sympify(x) if is_symbolic(x) else SYMENGINE.exact(float(x))


#: what ``derive``'s ``parameters`` may be
PARAMETERS = (None, "inertial")


class SymEngineFace:
    """A robot's kinematics and Lagrangian dynamics as SymEngine objects (what the compiler prints), each computed
    on first use; :class:`Derivation` hands the same quantities out as SymPy.

    ``q``, ``qd``, ``qdd`` (symbol columns ``theta_i``, ``thetadot_i``, ``thetaddot_i``), ``T``, ``Js``, ``Jb``,
    ``M`` (matrices), ``dM`` and ``Gamma`` (nested lists), ``g``, ``U``, ``K``, ``C``, ``c`` (Lagrangian),
    ``tau_newton_euler``, ``c_newton_euler``, ``bias_newton_euler`` (recursive Newton-Euler), ``link_frames``,
    ``link_jacobians``, ``euler_lagrange``, ``regressor`` (``Y = d tau / d pi``).

    ``parameters="inertial"``: each link's ``G_i`` is :func:`~mr_gym.symbolic.parameters.spatial_inertia_from_parameters`
    of its ten symbols, ``parameters`` the ``10 n`` column of them (:func:`~mr_gym.symbolic.parameters.parameter_symbols`,
    pinocchio's order); ``None``: the robot's ``Glist``, and ``parameters`` is ``None``. ``Glist``: the
    inertias used, SymEngine matrices.
    """

    def __init__(self, robot: Robot, progress: bool = False, parameters: str | None = None):
        if parameters not in PARAMETERS:
            raise ValueError(f"parameters must be one of {PARAMETERS}; got {parameters!r}")
        self.robot = robot
        self.n = n = robot.n
        self.progress = progress
        self.q = se.Matrix([se.Symbol(f"theta_{i + 1}") for i in range(n)])
        self.qd = se.Matrix([se.Symbol(f"thetadot_{i + 1}") for i in range(n)])
        self.qdd = se.Matrix([se.Symbol(f"thetaddot_{i + 1}") for i in range(n)])
        if parameters == "inertial":
            pi = parameter_symbols(n, "symengine")
            self.parameters = se.Matrix(pi)
            self.Glist = [spatial_inertia_from_parameters(pi[10 * i : 10 * i + 10]) for i in range(n)]
        else:
            self.parameters = None
            self.Glist = [SYMENGINE.mat(G, (6, 6), f"Glist[{i}]") for i, G in enumerate(robot.Glist)]

    def _step(self, what):
        if self.progress:
            import sys

            print(f"[derive {self.robot.name}] {what}", file=sys.stderr, flush=True)

    # ----- kinematics (SymEngine)
    @cached_property
    def link_frames(self):
        """``T_{0i}(q) = e^{[S1]q1} ... e^{[Si]qi} M_{0i}`` for each link (ch 4)."""
        self._step("link frames T_0i(q)")
        r = self.robot
        S = SYMENGINE.mat(r.Slist, (6, self.n), "Slist")
        P = se.eye(4)
        frames = []
        for i, M0i in enumerate(r.link_frames_home):
            P = P * matrix_exp6(vec_to_se3(S[:, i] * self.q[i]))
            frames.append(P * SYMENGINE.mat(M0i, (4, 4), "M0i"))
        return frames

    @cached_property
    def T(self):
        return fkin_space(
            SYMENGINE.mat(self.robot.M, (4, 4), "M"), SYMENGINE.mat(self.robot.Slist, (6, self.n), "S"), self.q
        )

    @cached_property
    def Js(self):
        self._step("space Jacobian J_s(q)")
        return jacobian_space(SYMENGINE.mat(self.robot.Slist, (6, self.n), "S"), self.q)

    @cached_property
    def Jb(self):
        return transform_twist(trans_inv(self.T), self.Js)  # J_b = Ad_{T_bs} J_s (ch 5, eq 5.22)

    @cached_property
    def link_jacobians(self):
        """Body Jacobian of each link frame, built outwards in the links' own frames (ch 5.1.3, 8.3):
        ``J_i = [Ad_{T_{i,i-1}} J_{i-1} | A_i | 0]`` with ``A_i = Ad_{M_{0i}^{-1}} S_i`` and
        ``T_{i,i-1} = e^{-[A_i] q_i} M_{i-1,i}^{-1}``.

        Column ``k`` of ``J_i`` then depends only on ``q_{k+1} .. q_i``, the joints between them, so
        ``M = sum_i J_i^T G_i J_i`` (eq 8.55) comes out in short entries (``M_nn`` is a constant), where
        ``Ad_{T_{0i}^{-1}} J_s`` carries every joint angle into every entry, to cancel only after
        trigonometric simplification. The same matrices, by construction and as the tests check."""
        self._step("link Jacobians J_i(q)")
        r = self.robot
        S = SYMENGINE.mat(r.Slist, (6, self.n), "Slist")
        out = []
        J = None
        for i, M0i in enumerate(r.link_frames_home):
            A = adjoint(trans_inv(SYMENGINE.mat(M0i, (4, 4), "M0i"))) * S[:, i]
            Mprev = SYMENGINE.mat(r.Mlist[i], (4, 4), "Mlist")
            T_back = matrix_exp6(vec_to_se3(A * -self.q[i])) * trans_inv(Mprev)  # T_{i,i-1}
            cols = A if J is None else transform_twist(T_back, J).row_join(A)
            J = cols
            full = cols if i + 1 == self.n else cols.row_join(se.zeros(6, self.n - i - 1))
            out.append(full)
        return out

    # ----- dynamics (SymEngine)
    @cached_property
    def M(self):
        """``M(q) = sum_i J_i^T G_i J_i`` (ch 8, eq 8.55)."""
        self._step("mass matrix M(q) = sum J_i^T G_i J_i")
        n = self.n
        Mm = se.zeros(n, n)
        for Ji, G in zip(self.link_jacobians, self.Glist, strict=True):
            Mm = Mm + Ji.T * (G * Ji)
        # exact symmetry: the upper triangle, mirrored. Not expanded: without trigonometric
        # simplification an expansion only grows the expressions (sin^4 cos^4 ... for the 2R arm).
        return _matrix(n, n, lambda i, j: Mm[min(i, j), max(i, j)])

    @cached_property
    def U(self):
        """Potential energy ``U(q) = -sum_i g . (m_i p_i(q) + R_i(q) h_i)`` of the links' centres of mass, ``h_i``
        the first moment ``m_i c_i`` in link ``i``'s frame ``T_0i = (R_i, p_i)`` (zero for a robot's own
        inertias, its frames at the centres of mass; :mod:`~mr_gym.symbolic.parameters`)."""
        g = [_to_symengine(gk) for gk in self.robot.gravity]
        U = se.Integer(0)
        for G, T in zip(self.Glist, self.link_frames, strict=True):
            m, h = G[3, 3], (G[2, 4], G[0, 5], G[1, 3])  # [h] = G[:3, 3:]
            U = U - m * sum(g[k] * T[k, 3] for k in range(3))
            if any(hj != 0 for hj in h):
                U = U - sum(g[k] * T[k, j] * h[j] for k in range(3) for j in range(3))
        return U

    @cached_property
    def g(self):
        """``g(q) = dU/dq`` (ch 8, eq 8.1)."""
        return se.Matrix([self.U.diff(qi) for qi in self.q])

    @cached_property
    def dM(self):
        """``dM_ij/dq_k`` as a nested list ``[k][i][j]``."""
        self._step("derivatives dM/dq_k")
        n = self.n
        out = []
        for k in range(n):
            Dk = [[None] * n for _ in range(n)]
            for i in range(n):
                for j in range(i, n):
                    Dk[i][j] = Dk[j][i] = self.M[i, j].diff(self.q[k])
            out.append(Dk)
        return out

    @cached_property
    def Gamma(self):
        """Christoffel symbols ``Gamma_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)`` (ch 8, eq 8.9), ``[i][j][k]``."""
        self._step("Christoffel symbols Gamma_ijk")
        n, dM = self.n, self.dM
        G = [[[None] * n for _ in range(n)] for _ in range(n)]
        for i in range(n):
            for j in range(n):
                for k in range(j, n):
                    G[i][j][k] = G[i][k][j] = (dM[k][i][j] + dM[j][i][k] - dM[i][j][k]) / 2
        return G

    @cached_property
    def C(self):
        """Coriolis matrix ``C_ij(q, qd) = sum_k Gamma_ijk qd_k`` (ch 8, eq 8.10)."""
        n = self.n
        return _matrix(n, n, lambda i, j: sum(self.Gamma[i][j][k] * self.qd[k] for k in range(n)))

    @cached_property
    def c(self):
        """``c(q, qd) = C(q, qd) qd = qd^T Gamma(q) qd``."""
        return self.C * self.qd

    @cached_property
    def K(self):
        return (self.qd.T * self.M * self.qd)[0, 0] / 2

    @cached_property
    def tau_newton_euler(self):
        self._step("recursive Newton-Euler tau(q, qd, qdd)")
        r = self.robot
        return inverse_dynamics(self.q, self.qd, self.qdd, r.gravity, [0] * 6, r.Mlist, self.Glist, r.Slist)

    @cached_property
    def regressor(self):
        """The regressor ``Y(q, qd, qdd) = d tau / d pi`` (``n x 10 n``): the Newton-Euler torques are linear in
        the inertial parameters, ``tau = Y pi`` (ch 8.2.1, the rigid-body equation 8.42 linear in ``G_i``), so
        the Jacobian is exact. Columns in :func:`~mr_gym.symbolic.parameters.parameter_symbols`' order; for a
        face without ``parameters``, that of the same robot with them (``Y @ inertial_parameters(robot)`` is
        its ``tau``)."""
        if self.parameters is None:
            return SymEngineFace(self.robot, self.progress, "inertial").regressor
        self._step("regressor Y = d tau / d pi")
        return self.tau_newton_euler.jacobian(self.parameters)

    @cached_property
    def c_newton_euler(self):
        """``c(q, qd)`` by Newton-Euler: the torques with ``qdd = 0`` and no gravity."""
        r = self.robot
        return inverse_dynamics(self.q, self.qd, [0] * self.n, [0, 0, 0], [0] * 6, r.Mlist, self.Glist, r.Slist)

    @cached_property
    def bias_newton_euler(self):
        """``h(q, qd) = c(q, qd) + g(q)`` by Newton-Euler with ``qdd = 0`` (computed afresh, not by substituting
        ``qdd = 0`` into the full torques: the same expressions, in a form common-subexpression elimination
        handles far worse)."""
        r = self.robot
        return inverse_dynamics(self.q, self.qd, [0] * self.n, r.gravity, [0] * 6, r.Mlist, self.Glist, r.Slist)

    @cached_property
    def euler_lagrange(self):
        """``tau = d/dt (dL/dqd) - dL/dq`` with the time derivative by the chain rule (ch 8, eq 8.3).

        This differentiates the whole Lagrangian, whose size grows steeply with the joint count;
        :meth:`Derivation.equations_of_motion` gives the same torques from ``M``, ``Gamma`` and ``g`` at a
        fraction of the cost.
        """
        self._step("Euler-Lagrange equations")
        L = self.K - self.U
        q, qd, qdd = self.q, self.qd, self.qdd
        dL_dqd = [L.diff(v) for v in qd]
        return se.Matrix(
            [
                sum(p.diff(q[j]) * qd[j] + p.diff(qd[j]) * qdd[j] for j in range(self.n)) - L.diff(q[i])
                for i, p in enumerate(dL_dqd)
            ]
        )


class Derivation:
    """The symbolic model of one robot: kinematics and Lagrangian dynamics.

    Every attribute is computed on first use (SymEngine inside: :attr:`symengine`) and returned as
    SymPy. Symbols: ``q`` (``theta_i``), ``qd`` (``thetadot_i``), ``qdd``, the robot's own
    (:attr:`Robot.symbols <mr_gym.symbolic.robots.Robot.symbols>`, as given, assumptions kept) and, with
    ``parameters="inertial"``, :attr:`parameters`.
    """

    def __init__(self, robot: Robot, progress: bool = False, parameters: str | None = None):
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be a mr_gym.symbolic.robots.Robot; got {type(robot).__name__}")
        self.robot = robot
        self.n = robot.n
        self.progress = progress
        #: the same quantities as SymEngine objects (what the compiler prints), without the conversion to SymPy
        self.symengine = SymEngineFace(robot, progress, parameters)
        #: the ``10 n`` inertial parameters (SymPy column, pinocchio's order) with ``parameters="inertial"``, else None
        self.parameters = None if parameters is None else _sympy_column(parameter_symbols(self.n))
        self._symbols = self._own_symbols()
        self.q, self.qd, self.qdd = (_to_sympy(v) for v in (self.symengine.q, self.symengine.qd, self.symengine.qdd))

    def _own_symbols(self):
        """SymPy's symbols by the SymEngine face's plain ones (SymEngine drops ``positive=True``): the robot's and
        the parameters'; a ``ValueError`` where a robot's symbol takes a name the derivation uses."""
        import sympy as sp

        own = [] if self.parameters is None else list(self.parameters)
        if not self.robot.symbols:
            return {sp.Symbol(s.name): s for s in own}
        fields = ("M", "Slist", "Mlist", "gravity") + (("Glist",) if self.parameters is None else ())
        used = set().union(*(e.free_symbols for k in fields for e in getattr(self.robot, k).flat))
        taken = {f"{v}_{i + 1}" for v in ("theta", "thetadot", "thetaddot") for i in range(self.n)}
        taken |= {f"{p}_{i + 1}" for p in PARAMETER_NAMES for i in range(self.n)} if own else set()
        clash = sorted(s.name for s in used if s.name in taken)
        if clash:
            raise ValueError(f"the robot's symbols {clash} take names the derivation uses (theta_i, thetadot_i, "
                             "thetaddot_i and the inertial parameters' m_i, mc_x_i, ...): rename them")  # fmt: skip
        return {sp.Symbol(s.name): s for s in (*used, *own)}

    def _sympy(self, x):
        """A SymEngine result as SymPy, in the robot's own symbols."""
        out = _to_sympy(x)
        return out.xreplace(self._symbols) if self._symbols else out

    # ----- the public SymPy face
    T = property(lambda self: self._sympy(self.symengine.T), doc="End-effector pose ``T(q)`` (ch 4, eq 4.14).")
    Js = property(lambda self: self._sympy(self.symengine.Js), doc="Space Jacobian ``J_s(q)`` (ch 5, eq 5.11).")
    Jb = property(lambda self: self._sympy(self.symengine.Jb), doc="Body Jacobian ``J_b(q)`` (ch 5, eq 5.18).")
    link_frames = property(lambda self: [self._sympy(T) for T in self.symengine.link_frames], doc="``T_{0i}(q)``.")
    link_jacobians = property(
        lambda self: [self._sympy(J) for J in self.symengine.link_jacobians], doc="Body Jacobian of each link."
    )
    M = property(lambda self: self._sympy(self.symengine.M), doc="Mass matrix ``M(q)``.")
    g = property(lambda self: self._sympy(self.symengine.g), doc="Gravity torques ``g(q) = dU/dq``.")
    C = property(lambda self: self._sympy(self.symengine.C), doc="Coriolis matrix ``C(q, qd)``.")
    c = property(lambda self: self._sympy(self.symengine.c), doc="Velocity-product torques ``c(q, qd) = C qd``.")
    kinetic_energy = property(
        lambda self: self._sympy(self.symengine.K), doc="``K = 1/2 qd^T M(q) qd`` (ch 8, eq 8.54)."
    )
    potential_energy = property(lambda self: self._sympy(self.symengine.U), doc="``U(q)``.")
    lagrangian = property(
        lambda self: self._sympy(self.symengine.K - self.symengine.U), doc="``L = K - U`` (ch 8, eq 8.2)."
    )
    euler_lagrange = property(lambda self: self._sympy(self.symengine.euler_lagrange), doc="``d/dt dL/dqd - dL/dq``.")
    tau_newton_euler = property(
        lambda self: self._sympy(self.symengine.tau_newton_euler), doc="``tau`` by Newton-Euler."
    )
    regressor = property(
        lambda self: self._sympy(self.symengine.regressor),
        doc="The regressor ``Y(q, qd, qdd)`` (``n x 10 n``), ``tau = Y pi`` (:attr:`SymEngineFace.regressor`).",
    )

    @property
    def Gamma(self):
        """Christoffel symbols as a SymPy ``Array`` of shape ``(n, n, n)``, ``Gamma[i, j, k]``."""
        import sympy as sp

        return sp.Array([[[self._sympy(e) for e in row] for row in plane] for plane in self.symengine.Gamma])

    def equations_of_motion(self, form: str = "christoffel"):
        """``tau`` as the sheet writes it (ch 8): ``"c"`` eq 0.2 ``M qdd + c + dU/dq``,
        ``"coriolis"`` eq 0.3 ``M qdd + C qd + g``, ``"christoffel"`` eq 0.4 ``M qdd + qd^T Gamma qd + g``.

        Returns a SymPy column; the forms are equal, term by term.
        """
        s = self.symengine
        if form == "c":
            e = s.M * s.qdd + s.c + s.g
        elif form == "coriolis":
            e = s.M * s.qdd + s.C * s.qd + s.g
        elif form == "christoffel":
            n, G, qd = self.n, s.Gamma, s.qd
            quad = se.Matrix([sum(qd[j] * G[i][j][k] * qd[k] for j in range(n) for k in range(n)) for i in range(n)])
            e = s.M * s.qdd + quad + s.g
        else:
            raise ValueError(f"form must be 'c', 'coriolis' or 'christoffel'; got {form!r}")
        return self._sympy(e)

    def linearize(self, q0, qd0=None, tau0=None, simplify: bool | None = None):
        """The linearization ``d/dt dx = A dx + B dtau`` of ``x' = (qd, M(q)^-1 (tau - c(q, qd) - g(q)))`` (ch 8.1)
        about ``(q0, qd0, tau0)``, in closed form: ``(A, B)``, SymPy matrices ``(2n, 2n)`` and ``(2n, n)``,

            A = [[0, 1], [-M^-1 dtau/dq, -M^-1 dtau/dqd]],   B = [[0], [M^-1]],

        the torques' partials ``dtau/dq``, ``dtau/dqd`` of ``tau = M qdd + c + g`` taken at ``qdd0 = M^-1 (tau0 - c
        - g)`` (differentiate ``tau(q, qd, qdd(q, qd, tau)) = tau``). ``qd0`` defaults to 0 and ``tau0`` to the
        torques that hold ``(q0, qd0)`` (``c + g``: ``qdd0 = 0``, an equilibrium at rest). Entries may be SymPy
        numbers or expressions (``sympy.pi / 2``) and the robot's own symbols stay symbols: the 2R arm about upright
        in the book's ``L1, L2, m1, m2, g``. ``simplify``: ``sympy.simplify`` each entry (default: for arms of up
        to 3 joints). No joint damping (the compiled :meth:`~mr_gym.symbolic.CompiledModel.step_derivatives`
        has it)."""
        import sympy as sp

        n = self.n

        def column(name, v):
            if v is None:
                return sp.zeros(n, 1)
            v = sp.Matrix(list(v) if not isinstance(v, sp.MatrixBase) else v)
            if v.shape != (n, 1):
                raise ValueError(f"{name} must have {n} entries; got {v.shape[0] * v.shape[1]}")
            return v.applyfunc(sp.sympify)

        q0, qd0 = column("q0", q0), column("qd0", qd0)
        at = {**dict(zip(self.q, q0, strict=True)), **dict(zip(self.qd, qd0, strict=True))}
        M, h = self.M, self.c + self.g
        M0, h0 = M.xreplace(at), h.xreplace(at)
        tau0 = h0 if tau0 is None else column("tau0", tau0)
        if simplify is None:
            simplify = n <= 3
        tidy = sp.simplify if simplify else (lambda e: e)
        Minv = M0.inv().applyfunc(tidy)
        qdd0 = (Minv * (tau0 - h0)).applyfunc(tidy)
        tau = M * sp.Matrix(self.qdd) + h
        at_qdd = {**at, **dict(zip(self.qdd, qdd0, strict=True))}
        dq = tau.jacobian(sp.Matrix(self.q)).xreplace(at_qdd)
        dqd = tau.jacobian(sp.Matrix(self.qd)).xreplace(at_qdd)
        A = sp.zeros(2 * n, 2 * n)
        A[:n, n:] = sp.eye(n)
        A[n:, :n] = -Minv * dq
        A[n:, n:] = -Minv * dqd
        B = sp.zeros(2 * n, n)
        B[n:, :] = Minv
        return A.applyfunc(tidy), B

    def latex(self, name: str) -> str:
        """LaTeX of one attribute (``"M"``, ``"g"``, ``"C"``, ...), simplified for arms of up to 3 joints."""
        import sympy as sp

        e = getattr(self, name)
        if self.n <= 3:
            e = sp.simplify(e) if not isinstance(e, sp.NDimArray) else e.applyfunc(sp.simplify)
        return sp.latex(e)


def derive(robot: Robot, progress: bool = False, parameters: str | None = None) -> Derivation:
    """Derive a robot's kinematics and dynamics symbolically (lazily, attribute by attribute).

    ``parameters="inertial"``: in each link's ten inertial parameters (:attr:`Derivation.parameters`,
    pinocchio's order, ``I`` about the link frame's origin: :mod:`~mr_gym.symbolic.parameters`) in place of its
    ``G_i``; ``None``: the robot's own inertias."""
    return Derivation(robot, progress=progress, parameters=parameters)
