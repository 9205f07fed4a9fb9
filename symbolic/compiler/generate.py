"""A robot's model module: its derivation printed as numba kernels around the template.

:func:`generate_source` asks :func:`mr_gym.symbolic.derive` for SymEngine expressions
(through the derivation's public :attr:`~mr_gym.symbolic.Derivation.symengine` face):
``T(q)``, ``J_s``, ``J_b``, ``M(q)``, ``Gamma(q)``, ``g(q)`` and ``U(q)`` from the
Lagrangian, and the recursive Newton-Euler torques (fewer operations for ``M``, ``c``,
the inverse dynamics and the forward-dynamics bias ``h = c + g``). The Christoffel
symbols are a module of their own, generated and compiled only when first asked for. Each group of
outputs becomes straight-line code (:mod:`~mr_gym.symbolic.compiler.printer`);
the template (:mod:`~mr_gym.symbolic.compiler.template`) adds forward dynamics
and the integrators.

The parametric module (``part="parametric"``) is the same Newton-Euler recursion with each link's spatial
inertia written in its ten inertial parameters (:func:`~mr_gym.symbolic.parameters.spatial_inertia_from_parameters`,
ch 8, eq 8.42), so its kernels take them as an argument ``params`` and read nothing of the robot's ``Glist``;
:mod:`~mr_gym.symbolic.compiler.template_parametric` adds forward dynamics and the integrators. The joint-torque
regressor ``Y = dtau/dpi`` (tau is linear in pi, ch 8.4), the Jacobian of those torques, is a module of its own
(``part="regressor"``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import symengine as se

from .._backend import SYMENGINE
from ..dynamics import SymEngineFace, inverse_dynamics
from ..parameters import parameter_symbols, spatial_inertia_from_parameters
from ..robots import Robot
from .printer import kernel_source, local_name, program_lines, straight_line, unpack

__all__ = [
    "CHAIN_PARTS",
    "DERIVATIVES_TEMPLATE_PATH",
    "PARAMETRIC_TEMPLATE_PATH",
    "PARTS",
    "TEMPLATE_PATH",
    "companion_kernels",
    "companion_source",
    "free_parameters",
    "generate_source",
    "kinematic_chain",
]

TEMPLATE_PATH = Path(__file__).with_name("template.py")
PARAMETRIC_TEMPLATE_PATH = Path(__file__).with_name("template_parametric.py")
DERIVATIVES_TEMPLATE_PATH = Path(__file__).with_name("template_derivatives.py")
_BEGIN, _END = "# -- generated kernels --\n", "# -- end of stand-ins --\n"
_BAKED = "# -- a baked model's entry points --\n"  # the template's solver and integrators end here
_PARAMETRIC = "# -- end of template --\n"  # the parametric template's entry points begin here
_PARAMETRIC_ENTRIES = "# -- a parametric model's entry points --\n"  # the derivatives template's, after the baked ones
#: the templates as this process read them on import, with the rest of the generator (cache.generator_hash)
_TEMPLATES = {path: path.read_text() for path in (TEMPLATE_PATH, PARAMETRIC_TEMPLATE_PATH, DERIVATIVES_TEMPLATE_PATH)}


def _template_parts(n: int, part: str = "core") -> tuple[str, str]:
    """The template's text above the generated kernels (with ``N = n``) and below them: for the parametric part,
    the template's solver and integrators, then the parametric template's entry points."""
    text = _TEMPLATES[TEMPLATE_PATH]
    head, rest = text.split(_BEGIN)
    _, tail = rest.split(_END)
    head, count = re.subn(r"^N = \d+.*$", f"N = {n}", head, count=1, flags=re.MULTILINE)
    if count != 1:
        raise RuntimeError(f"{TEMPLATE_PATH} has no line 'N = ...' to set the joint count in")
    if part == "parametric":
        tail = tail.split(_BAKED)[0] + _TEMPLATES[PARAMETRIC_TEMPLATE_PATH].split(_PARAMETRIC)[1]
    if part in ("derivatives", "parametric_derivatives"):  # the solver and the integrators, then the derivatives'
        helpers, entries = _TEMPLATES[DERIVATIVES_TEMPLATE_PATH].split(_PARAMETRIC)[1].split(_BAKED)
        baked, parametric = entries.split(_PARAMETRIC_ENTRIES)  # helpers, then the entry points of one kind
        entries = _BAKED + baked if part == "derivatives" else _PARAMETRIC_ENTRIES + parametric
        tail = tail.split(_BAKED)[0] + helpers + entries
    return head, tail


#: the kernels of each generated module: "core" (what environments and controllers call), the
#: Christoffel symbols (the largest by far: generated and compiled only when first asked for), the
#: parametric model (the inertial parameters an argument) and the joint-torque regressor (both also generated
#: when first asked for, and keyed by the kinematic chain alone: :data:`CHAIN_PARTS`), and the derivatives of
#: inverse and forward dynamics (first use too; they call the core module's ``bias_1``), of a baked model and of
#: the parametric one (which calls the parametric module's)
PARTS = ("core", "christoffel", "parametric", "regressor", "derivatives", "parametric_derivatives")
CHAIN_PARTS = ("parametric", "regressor", "parametric_derivatives")


#: the decimals a parametric model's kinematic data are rounded to, in its text and its cache key: a URDF's link
#: frame at a merged centre of mass (``sum m c / sum m``) moves by a rounding error when a mass changes
CHAIN_DECIMALS = 12


def kinematic_chain(robot: Robot) -> Robot:
    """What a parametric model is made of: ``robot`` with ``Slist``, ``M``, ``Mlist`` and ``gravity`` rounded to
    :data:`CHAIN_DECIMALS` decimals (``-0.0`` read as ``0.0``), named ``"chain"``. Its inertias, the robot's own,
    enter no parametric kernel."""

    def rounded(a):
        return np.round(np.asarray(a, dtype=float), CHAIN_DECIMALS) + 0.0

    return Robot(name="chain", M=rounded(robot.M), Slist=rounded(robot.Slist), Mlist=rounded(robot.Mlist),
                 Glist=robot.Glist, gravity=rounded(robot.gravity), q_limits=robot.q_limits,
                 home=robot.home)  # fmt: skip


def _mass_matrix_newton_euler(q, robot, Glist):
    """``M(q)`` column by column from recursive Newton-Euler with ``qdd = e_j`` (the library's ``MassMatrix``):
    about half the operations of the Lagrangian ``sum_i J_i^T G_i J_i`` after CSE, the same matrix."""
    n = robot.n
    cols = []
    for j in range(n):
        e = [0] * n
        e[j] = 1
        cols.append(inverse_dynamics(q, [0] * n, e, [0, 0, 0], [0] * 6, robot.Mlist, Glist, robot.Slist))
    return [[cols[min(i, j)][max(i, j)] for j in range(n)] for i in range(n)]  # exactly symmetric


def _bias_source(p, M, h, unpacked, names) -> str:
    """The kernel ``bias_1(q, qd, M, hw, p)`` the template's Cholesky solve reads: the lower triangle of ``M`` and
    ``h = c + g`` in one CSE pass. ``p``: ``"params"`` (a parametric model's, which it reads) or ``None`` (a baked
    model's: the argument is ``None``, and ignored)."""
    n = len(h)
    mh = [(f"M[{i}, {j}]", M[i][j]) for i in range(n) for j in range(i + 1)] + [(f"hw[{i}]", h[i]) for i in range(n)]
    sig = f"float64[::1], float64[::1], float64[:, ::1], float64[::1], {'none' if p is None else 'float64[::1]'}"
    return (
        f'\n@kernel("void({sig})")\ndef bias_1(q, qd, M, hw, {p or "p"}):\n'
        + "\n".join(unpacked + straight_line(mh, names))
        + "\n\n"
    )


def _bias_lanes_source(q, qd, M, h, params=None) -> str:
    """The kernel ``bias_lanes(W)``: :func:`_bias_source`'s ``M`` and ``h`` of the template's ``LANES`` states at
    once, one loop over the lanes (its trip count a constant) around the same straight-line program, each ``sin q_i``
    and ``cos q_i`` read from the work array (the template's ``solve_fd_lanes`` computes them before the loop): with
    no call left inside it, LLVM vectorizes the loop. It reads the rows ``ROW_X`` on (``sin q``, ``cos q``, ``q``,
    ``qd``; n each) and writes the rows ``ROW_Y`` on (``M``'s lower triangle row by row, then ``h``); row ``r``'s
    lane ``l`` is ``W[r * LANES + l]``. ``params`` (a parametric module's): ``{symbol: k}``, the inertial parameters
    it reads, parameter ``k`` of each lane from the row ``ROW_P + k``."""
    n = len(h)
    trig = {}
    rows = {}
    for i, (a, ad) in enumerate(zip(q, qd, strict=True)):
        s_i, c_i = se.Symbol(f"sin_{a}"), se.Symbol(f"cos_{a}")
        trig[se.sin(a)], trig[se.cos(a)] = s_i, c_i
        rows.update({s_i: ("ROW_X", i), c_i: ("ROW_X", n + i), a: ("ROW_X", 2 * n + i), ad: ("ROW_X", 3 * n + i)})
    rows.update({p: ("ROW_P", k) for p, k in (params or {}).items()})
    names = {s: local_name(s) for s in rows}  # each read once into a local, as unpack does
    unpacked = [f"        {names[s]} = W[({base} + {r}) * LANES + l]" for s, (base, r) in rows.items()]
    tri = [(i, j) for i in range(n) for j in range(i + 1)]
    out = [(f"W[(ROW_Y + {k}) * LANES + l]", se.sympify(M[i][j])) for k, (i, j) in enumerate(tri)]
    out += [(f"W[(ROW_Y + {len(tri) + i}) * LANES + l]", se.sympify(h[i])) for i in range(n)]
    body = straight_line(out, names, indent="        ", subs=trig)
    used = {name for line in body for name in re.findall(r"\b\w+\b", line)}
    return (
        "\n@helper\ndef bias_lanes(W):\n    for l in range(LANES):\n"
        + "\n".join([u for u in unpacked if u.split()[0] in used] + body)
        + "\n\n"
    )


def generate_source(robot: Robot, progress=None, part: str = "core", free=None, core_module=None) -> str:
    """The Python source of one part (:data:`PARTS`) of the compiled model of ``robot``; ``progress(name)`` is
    called after each kernel. ``free`` (the parametric part only): which of the ``10 n`` inertial parameters its
    kernels read (:func:`free_parameters`); the others enter as the constant 0, so the kernels are those of a
    sparser model (fewer operations to compile and to run). ``None``: all of them. ``core_module`` (the
    derivatives parts only, which need it): the name the robot's core module (its parametric module, for the
    parametric derivatives) is imported under, whose ``bias_1`` the derivatives call."""
    if part not in PARTS:
        raise ValueError(f"part must be one of {PARTS}; got {part!r}")
    free = free_parameters(robot.n, free)
    if part != "parametric" and not free.all():
        raise ValueError(f"free applies to the parametric part only; got part={part!r}")
    if part in CHAIN_PARTS:
        robot = kinematic_chain(robot)
    s = SymEngineFace(robot)
    n = robot.n
    q_un, qn = unpack(list(s.q), "q")
    qd_un, qdn = unpack(list(s.qd), "qd")
    qdd_un, qddn = unpack(list(s.qdd), "qdd")
    head, tail = _template_parts(n, part)
    # the parametric module is keyed by the kinematic chain alone (cache.kinematic_key): its text names no robot
    what = f"a chain of {n} joints" if part in CHAIN_PARTS else f"robot {robot.name!r}"
    parts = [f"# Generated by mr-gym for {what} (n = {n}, {part}) from the compiler's template; do not edit.\n", head]

    def emit(name, inputs, out_rank, outputs, unpacked, names):
        lines = unpacked + straight_line(outputs, names)
        parts.append("\n" + kernel_source(name, inputs, out_rank, lines, shared=("params",)))
        if progress is not None:
            progress(name)

    if part == "parametric":
        parts.append(_parametric_kernels(robot, s, emit, (q_un, qn), (qd_un, qdn), (qdd_un, qddn), free))
        if progress is not None:
            progress("forward dynamics")
        parts.append(tail)
        return "".join(parts)
    if part == "regressor":
        Y = _regressor(robot, s)
        emit("regressor", ["q", "qd", "qdd"], 2, [(f"out[{i}, {k}]", Y[i, k]) for i in range(n) for k in range(10 * n)],
             q_un + qd_un + qdd_un, {**qn, **qdn, **qddn})  # fmt: skip
        return "".join(parts)
    if part in ("derivatives", "parametric_derivatives"):
        if not core_module:
            raise ValueError(f"the {part} part needs core_module, the name of the module whose bias_1 it calls")
        names, p_un, imported = {**qn, **qdn, **qddn}, [], "bias_1"
        if part == "derivatives":
            tau = list(s.tau_newton_euler)
        else:
            _, _, rnea = _parametric_rnea(robot, s)
            tau = list(rnea(s.qd, s.qdd, robot.gravity))
            p_un, pn = unpack(parameter_symbols(n, "symengine"), "params")
            names, imported = {**names, **pn}, "all_finite, bias_1"
        statements, J = forward_jacobian(tau, [*s.q, *s.qd])
        partials = [(f"dq[{i}, {k}]", J[i][k]) for i in range(n) for k in range(n)]
        partials += [(f"dqd[{i}, {k}]", J[i][n + k]) for i in range(n) for k in range(n)]
        lines = q_un + qd_un + qdd_un + p_un + program_lines(statements, partials, names)
        parts.append(f"from {core_module} import {imported}  # the model's own: compiled once for both modules\n\n\n")
        parts.append("@helper\ndef id_partials(q, qd, qdd, dq, dqd, params=None):\n" + "\n".join(lines) + "\n\n")
        if progress is not None:
            progress("id_partials")
        parts.append(tail)
        return "".join(parts)
    if part == "christoffel":
        G = s.Gamma
        gamma = [(f"out[{i}, {j}, {k}]", G[i][j][k]) for i in range(n) for j in range(n) for k in range(n)]
        emit("christoffel", ["q"], 3, gamma, q_un, qn)
        return "".join(parts)
    T = s.T
    one = se.Integer(1)
    zero = se.Integer(0)
    fk = [(f"out[{i}, {j}]", T[i, j] if i < 3 else (one if j == 3 else zero)) for i in range(4) for j in range(4)]
    emit("fk", ["q"], 2, fk, q_un, qn)
    for name, J in (("jacobian_space", s.Js), ("jacobian_body", s.Jb)):
        emit(name, ["q"], 2, [(f"out[{i}, {j}]", J[i, j]) for i in range(6) for j in range(n)], q_un, qn)
    M = _mass_matrix_newton_euler(s.q, robot, robot.Glist)
    emit("mass_matrix", ["q"], 2, [(f"out[{i}, {j}]", M[i][j]) for i in range(n) for j in range(n)], q_un, qn)
    emit("gravity_forces", ["q"], 1, [(f"out[{i}]", s.g[i]) for i in range(n)], q_un, qn)
    emit("potential_energy", ["q"], 1, [("out[0]", s.U)], q_un, qn)
    tau = s.tau_newton_euler
    states = {**qn, **qdn}
    emit("inverse_dynamics", ["q", "qd", "qdd"], 1, [(f"out[{i}]", tau[i]) for i in range(n)],
         q_un + qd_un + qdd_un, {**states, **qddn})  # fmt: skip
    h = s.bias_newton_euler
    c = s.c_newton_euler
    emit("velocity_forces", ["q", "qd"], 1, [(f"out[{i}]", c[i]) for i in range(n)], q_un + qd_un, states)
    emit("bias_forces", ["q", "qd"], 1, [(f"out[{i}]", h[i]) for i in range(n)], q_un + qd_un, states)
    parts.append(_bias_source(None, M, h, q_un + qd_un, states))
    parts.append(_bias_lanes_source(list(s.q), list(s.qd), M, h))
    if progress is not None:
        progress("forward dynamics")
    parts.append(tail)
    return "".join(parts)


def free_parameters(n: int, free=None) -> np.ndarray:
    """``free`` as a parametric module takes it: a boolean array of the ``10 n`` inertial parameters its kernels
    read (``True``) or take as 0 (``False``); ``None``: all of them. ``ValueError`` naming ``free`` else."""
    if free is None:
        return np.ones(10 * n, dtype=bool)
    f = np.asarray(free)
    if f.dtype != bool or f.shape != (10 * n,):
        raise ValueError(f"free must be a boolean array of shape ({10 * n},), one entry per inertial parameter; "
                         f"got {f.dtype} of shape {f.shape}")  # fmt: skip
    return f


def forward_jacobian(exprs, variables):
    """The Jacobian ``d exprs / d variables`` as a straight-line program, by forward-mode differentiation of the
    expressions' own common-subexpression program: each temporary ``x_j = f(...)`` gets a derivative temporary
    ``d_j_k = sum_a (df/da) d_a_k`` for each variable ``k`` it depends on (none where it does not). ``(statements,
    J)``: the ``(symbol, expr)`` statements in order (the temporaries and their derivatives) and ``J[i][k]`` in
    them. For the Newton-Euler torques this has about a third fewer operations than SymEngine's ``jacobian`` of
    the expressions followed by one elimination pass (the Panda's ``dtau/d(q, qd)``: 9.8k against 15k; the
    UR5's: 3.9k against 4.0k), as a derivative of a shared subexpression is shared too."""
    reps, reduced = se.cse(list(exprs))
    own = {sym: se.Symbol(f"t{j}") for j, (sym, _) in enumerate(reps)}  # names no later elimination pass reuses
    reps = [(own[sym], val.xreplace(own)) for sym, val in reps]
    reduced = [e.xreplace(own) for e in reduced]
    deriv = {v: {k: se.Integer(1)} for k, v in enumerate(variables)}
    statements = []

    def slope(e):
        d = {}
        for a in e.free_symbols:
            for k, da in deriv.get(a, {}).items():
                term = e.diff(a) * da
                d[k] = d[k] + term if k in d else term
        return d

    for sym, val in reps:
        statements.append((sym, val))
        named = {}
        for k, e in slope(val).items():
            if e != 0:
                d = se.Symbol(f"d{len(statements)}")
                statements.append((d, e))
                named[k] = d
        deriv[sym] = named
    zero = se.Integer(0)
    J = []
    for e in reduced:
        d = slope(e)
        J.append([d.get(k, zero) for k in range(len(variables))])
    return statements, J


def _parametric_rnea(robot, s, free=None):
    """The parameter symbols ``pi`` (:func:`~mr_gym.symbolic.parameters.parameter_symbols`; those not ``free``
    replaced by 0), the links' spatial inertias in them
    (:func:`~mr_gym.symbolic.parameters.spatial_inertia_from_parameters`, ch 8, eq 8.42), and ``rnea(qd, qdd, g)``:
    recursive Newton-Euler (ch 8.3.2) of ``robot``'s chain with those inertias. Only ``Slist``, ``Mlist`` and
    ``gravity`` enter."""
    zero = se.Integer(0)
    pi = [p if f else zero for p, f in zip(parameter_symbols(robot.n, "symengine"), free_parameters(robot.n, free))]
    G = [spatial_inertia_from_parameters(pi[10 * i : 10 * i + 10]) for i in range(robot.n)]

    def rnea(qd, qdd, g):
        return inverse_dynamics(s.q, qd, qdd, g, [0] * 6, robot.Mlist, G, robot.Slist)

    return pi, G, rnea


def _regressor(robot, s):
    """The joint-torque regressor ``Y = dtau/dpi`` (ch 8.4, ``tau = Y(q, qd, qdd) pi``): the Jacobian of the
    parametric Newton-Euler torques, free of ``pi`` (they are linear in it)."""
    pi, _, rnea = _parametric_rnea(robot, s)
    Y = se.Matrix(list(rnea(s.qd, s.qdd, robot.gravity))).jacobian(se.Matrix(pi))
    if Y.free_symbols & set(pi):
        raise RuntimeError("the joint torques are not linear in the inertial parameters")
    return Y


def _parametric_kernels(robot, s, emit, q, qd, qdd, free) -> str:
    """Emit the parametric kernels of ``robot``'s chain (``<quantity>_p_1`` and ``_p_b``: ``params`` after the
    state, before ``out``) that read the parameters ``free``; return the source of its ``bias_1`` and its
    ``bias_lanes``."""
    n = robot.n
    (q_un, qn), (qd_un, qdn), (qdd_un, qddn) = q, qd, qdd
    pi, G, rnea = _parametric_rnea(robot, s, free)
    p_un, pn = unpack(parameter_symbols(n, "symengine"), "params")
    p_un = [line for line, f in zip(p_un, free, strict=True) if f]  # a parameter taken as 0 is not read
    pn = {p: name for (p, name), f in zip(pn.items(), free, strict=True) if f}
    zero = [0] * n

    def vec(e):
        return [(f"out[{i}]", e[i]) for i in range(n)]

    tau = rnea(s.qd, s.qdd, robot.gravity)
    M = _mass_matrix_newton_euler(s.q, robot, G)
    h = rnea(s.qd, zero, robot.gravity)
    states = {**qn, **qdn, **pn}
    emit("inverse_dynamics_p", ["q", "qd", "qdd", "params"], 1, vec(tau),
         q_un + qd_un + qdd_un + p_un, {**states, **qddn})  # fmt: skip
    emit("mass_matrix_p", ["q", "params"], 2, [(f"out[{i}, {j}]", M[i][j]) for i in range(n) for j in range(n)],
         q_un + p_un, {**qn, **pn})  # fmt: skip
    emit("gravity_forces_p", ["q", "params"], 1, vec(rnea(zero, zero, robot.gravity)), q_un + p_un, {**qn, **pn})
    emit("velocity_forces_p", ["q", "qd", "params"], 1, vec(rnea(s.qd, zero, [0, 0, 0])), q_un + qd_un + p_un, states)
    emit("bias_forces_p", ["q", "qd", "params"], 1, vec(h), q_un + qd_un + p_un, states)
    g = SYMENGINE.mat(robot.gravity, (3,), "gravity").T
    U = se.Integer(0)
    for i, T in enumerate(s.link_frames):  # U = -g . sum_i (m_i p_i + R_i h_i): T_0i (h_i, m_i) is m_i times the CoM
        m_com = T[:3, :] * se.Matrix([*pi[10 * i + 1 : 10 * i + 4], pi[10 * i]])
        U = U - (g * m_com)[0, 0]
    emit("potential_energy_p", ["q", "params"], 1, [("out[0]", U)], q_un + p_un, {**qn, **pn})
    read = {p: k for k, p in enumerate(parameter_symbols(n, "symengine")) if p in pn}
    return _bias_source("params", M, h, q_un + qd_un + p_un, states) + _bias_lanes_source(
        list(s.q), list(s.qd), M, h, read
    )


_COMPANION = re.compile(r"^# -- model kernels: (?P<names>[\w, ]+) --\n.*?^# -- end of model kernels --\n", re.S | re.M)


def _kernel_names(match: re.Match) -> list[str]:
    return [n.strip() for n in match["names"].split(",")]


def _companion_block(template_text: str) -> re.Match:
    match = _COMPANION.search(template_text)
    if match is None:
        raise ValueError(
            "the template has no block '# -- model kernels: <names> --' ... '# -- end of model kernels --'"
        )
    return match


def companion_kernels(template_text: str) -> list[str]:
    """The model kernels a companion template calls: the names in its line ``# -- model kernels: fk_1, step_work --``."""
    return _kernel_names(_companion_block(template_text))


def companion_source(template_text: str, model_module) -> str:
    """A companion module's source: ``template_text`` (a module of kernels that call a model's kernels) with its
    block ``# -- model kernels: fk_1, step_work --`` ... ``# -- end of model kernels --`` (the stand-ins that
    make the template a module of its own) replaced by an import of those kernels from ``model_module``: one
    module's name, or a dict from each kernel's name to the module it is in (the model's own, its parametric one)."""
    match = _companion_block(template_text)
    names = _kernel_names(match)
    where = {name: model_module for name in names} if isinstance(model_module, str) else model_module
    modules = sorted({where[name] for name in names})
    imports = "".join(f"from {m} import {', '.join(k for k in names if where[k] == m)}\n" for m in modules)
    head = f"# Generated by mr-gym around {', '.join(modules)} from a companion template; do not edit.\n"
    return head + template_text[: match.start()] + imports + template_text[match.end() :]
