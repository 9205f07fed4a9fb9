"""Compile a robot's symbolic model into fast numeric functions, cached on disk.

Pipeline (:func:`compile_model`):

1. :func:`symbolic.derive` gives SymEngine expressions for ``T(q)``, ``J_s``,
   ``J_b``, ``M(q)``, ``Gamma(q)`` and ``g(q)`` (Lagrangian) and the recursive
   Newton-Euler torques (fewer operations for ``c``, inverse dynamics and the
   forward-dynamics bias ``h = c + g``).
2. Common-subexpression elimination (SymEngine's ``cse``) turns each group of
   outputs into straight-line code, printed to a Python module with numba
   ``@njit(cache=True)`` kernels: one for a single state, a loop over a batch;
   the builder compiles each for its declared signature, and a warm process
   loads each from numba's cache on first use.
   Forward dynamics is ``M qdd = tau - h`` solved by an unrolled Cholesky
   factorisation in the same kernel; integrators (semi-implicit Euler, RK4)
   step it without leaving machine code.
3. The module is written atomically into the cache directory
   (``$MR_GYM_CACHE``, else ``$XDG_CACHE_HOME/mr-gym``, else ``~/.cache/mr-gym``)
   under a name keyed by a hash of the robot and of this generator, with a
   checksum line, under a file lock: concurrent compiles derive once and the
   rest wait and load. A corrupt or truncated file is rebuilt.

The :class:`CompiledModel` holds no compiled function as state: it pickles as
its robot and re-opens the cached module on unpickling, so it survives
``copy.deepcopy`` and ``SubprocVecEnv``.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import symengine as se

from .dynamics import Derivation
from .robots import Robot

__all__ = ["CompiledModel", "cache_dir", "compile_model", "generated_source_path"]

_HERE = Path(__file__).resolve().parent


def _generator_hash() -> str:
    h = hashlib.sha256()
    for name in ("codegen.py", "dynamics.py", "kinematics.py", "rigid_motions.py", "_backend.py", "robots.py"):
        h.update((_HERE / name).read_bytes())
    import numba

    h.update(f"numba {numba.__version__} symengine {se.__version__} py {sys.version_info[:2]}".encode())
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    """Where generated models live: ``$MR_GYM_CACHE``, ``$XDG_CACHE_HOME/mr-gym`` or ``~/.cache/mr-gym``."""
    if os.environ.get("MR_GYM_CACHE"):
        return Path(os.environ["MR_GYM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mr-gym"


def generated_source_path(robot: Robot, directory: Path | None = None) -> Path:
    """The path of the generated module for ``robot``."""
    return Path(directory or cache_dir()) / f"mr_model_{robot.name}_{robot.key()}_{_generator_hash()}.py"


# --------------------------------------------------------------------------- printing
_FUNCS = {"sin": "sin", "cos": "cos", "tan": "tan", "exp": "exp", "log": "log", "Abs": "abs"}


class _Printer:
    """SymEngine expression -> Python source, floats at full precision, small powers unrolled."""

    def __init__(self, names):
        self.names = names

    def __call__(self, e) -> str:
        kind = type(e).__name__
        if e in self.names:
            return self.names[e]
        if kind in ("Integer", "Zero", "One", "NegativeOne"):
            return f"{int(e)}.0"
        if kind in ("Rational", "Half"):
            return repr(float(e))
        if kind == "RealDouble":
            return repr(float(e))
        if kind == "Pi":
            return repr(float(np.pi))
        if kind == "Add":
            return "(" + " + ".join(self(a) for a in e.args) + ")"
        if kind == "Mul":
            args = list(e.args)
            if type(args[0]).__name__ == "NegativeOne":
                return "(-" + "*".join(self(a) for a in args[1:]) + ")"
            return "(" + "*".join(self(a) for a in args) + ")"
        if kind == "Pow":
            b, x = e.args
            bs = self(b)
            if type(x).__name__ in ("Integer", "NegativeOne") and 1 <= abs(int(x)) <= 8:
                prod = "*".join([bs] * abs(int(x)))  # a few multiplications, not a call to pow()
                return f"({prod})" if int(x) > 0 else f"(1.0/({prod}))"
            if x == se.Rational(1, 2):
                return f"sqrt({bs})"
            return f"({bs}**{self(x)})"
        if kind in _FUNCS:
            return f"{_FUNCS[kind]}({self(e.args[0])})"
        raise NotImplementedError(f"cannot print {kind}: {e}")


def _body(outputs, names, indent="    "):
    """Straight-line code assigning ``target = expr`` for each ``(target, expr)``, after CSE."""
    targets = [t for t, _ in outputs]
    exprs = [e for _, e in outputs]
    reps, reduced = se.cse(exprs)
    names = dict(names)
    pr = _Printer(names)
    lines = []
    for i, (sym, val) in enumerate(reps):
        code = pr(val)
        var = f"x{i}"
        names[sym] = var
        lines.append(f"{indent}{var} = {code}")
    for t, e in zip(targets, reduced, strict=True):
        lines.append(f"{indent}{t} = {pr(e)}")
    return lines, len(reps)


def _unpack(symbols, arg):
    return [f"    {_local(s)} = {arg}[{i}]" for i, s in enumerate(symbols)], {s: _local(s) for s in symbols}


def _local(s):
    return str(s).replace("theta", "q").replace("qdot", "qd").replace("qddot", "qdd")


# --------------------------------------------------------------------------- the generated module
_HEADER = """\
# Generated by mr-gym symbolic.codegen for robot {name!r} (n = {n}); do not edit.
import numpy as np
from math import sin, cos, tan, exp, log, sqrt
from numba import njit

N = {n}
SIGNATURES = {{}}  # name -> numba signature; compiled by the builder, loaded lazily afterwards


def kernel(signature):
    def register(fn):
        SIGNATURES[fn.__name__] = signature
        return njit(cache=True, nogil=True, error_model="numpy")(fn)

    return register
"""

_TEMPLATE = '''

@kernel("void(float64[::1], float64[::1], float64[::1], float64[::1], float64[:, ::1], float64[::1])")
def _solve_fd(q, qd, tau, out, Mw, hw):
    """qdd = M^-1 (tau - h): Cholesky M = L L^T in place, then two triangular solves."""
    bias_1(q, qd, Mw, hw)
    for j in range(N):
        s = Mw[j, j]
        for k in range(j):
            s -= Mw[j, k] * Mw[j, k]
        if s <= 0.0:
            for i in range(N):
                out[i] = np.nan
            return
        d = sqrt(s)
        Mw[j, j] = d
        for i in range(j + 1, N):
            s = Mw[i, j]
            for k in range(j):
                s -= Mw[i, k] * Mw[j, k]
            Mw[i, j] = s / d
    for i in range(N):
        s = tau[i] - hw[i]
        for k in range(i):
            s -= Mw[i, k] * out[k]
        out[i] = s / Mw[i, i]
    for i in range(N - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, N):
            s -= Mw[k, i] * out[k]
        out[i] = s / Mw[i, i]


@kernel("void(float64[::1], float64[::1], float64[::1], float64[::1])")
def forward_dynamics_1(q, qd, tau, out):
    _solve_fd(q, qd, tau, out, np.empty((N, N)), np.empty(N))


@kernel("void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])")
def forward_dynamics_b(q, qd, tau, out):
    Mw = np.empty((N, N))
    hw = np.empty(N)
    for b in range(q.shape[0]):
        _solve_fd(q[b], qd[b], tau[b], out[b], Mw, hw)


@kernel("void(float64[::1], float64[::1], float64[::1], float64, int64, int64, float64[:, ::1], float64[:, ::1])")
def step_work(q, qd, tau, dt, substeps, method, Mw, k):
    """Advance (q, qd) in place by substeps of dt/substeps under constant tau.

    method 0: semi-implicit Euler (velocity, then position; first order); 1: classical RK4.
    Mw (N, N) and k (9, N) are work arrays, so kernels that step in a loop allocate nothing.
    """
    h = dt / substeps
    hw = k[8]
    for _ in range(substeps):
        if method == 0:
            _solve_fd(q, qd, tau, k[0], Mw, hw)
            for i in range(N):
                qd[i] += h * k[0, i]
                q[i] += h * qd[i]
        else:
            # k rows: 0 a1, 1 a2, 2 a3, 3 a4, 4 q_tmp, 5 qd_tmp, 6 acc q-rate, 7 acc qd-rate
            _solve_fd(q, qd, tau, k[0], Mw, hw)
            for i in range(N):
                k[4, i] = q[i] + 0.5 * h * qd[i]
                k[5, i] = qd[i] + 0.5 * h * k[0, i]
                k[6, i] = qd[i]
                k[7, i] = k[0, i]
            _solve_fd(k[4], k[5], tau, k[1], Mw, hw)
            for i in range(N):
                k[6, i] += 2.0 * k[5, i]
                k[7, i] += 2.0 * k[1, i]
                k[4, i] = q[i] + 0.5 * h * k[5, i]
                k[5, i] = qd[i] + 0.5 * h * k[1, i]
            _solve_fd(k[4], k[5], tau, k[2], Mw, hw)
            for i in range(N):
                k[6, i] += 2.0 * k[5, i]
                k[7, i] += 2.0 * k[2, i]
                k[4, i] = q[i] + h * k[5, i]
                k[5, i] = qd[i] + h * k[2, i]
            _solve_fd(k[4], k[5], tau, k[3], Mw, hw)
            for i in range(N):
                q[i] += h / 6.0 * (k[6, i] + k[5, i])
                qd[i] += h / 6.0 * (k[7, i] + k[3, i])


@kernel("void(float64[::1], float64[::1], float64[::1], float64, int64, int64)")
def step_1(q, qd, tau, dt, substeps, method):
    step_work(q, qd, tau, dt, substeps, method, np.empty((N, N)), np.empty((9, N)))


@kernel("void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64, int64, int64)")
def step_b(q, qd, tau, dt, substeps, method):
    Mw = np.empty((N, N))
    k = np.empty((9, N))
    for b in range(q.shape[0]):
        step_work(q[b], qd[b], tau[b], dt, substeps, method, Mw, k)
'''


def _kernel(name, inputs, out_rank, lines, batch=True):
    """Source of ``name_1`` (one state) and ``name_b`` (a batch) around the body ``lines``."""
    one = ", ".join(["float64[::1]"] * len(inputs) + [_arr(out_rank)])
    src = [f'@kernel("void({one})")', f"def {name}_1({', '.join(inputs)}, out):", *lines, ""]
    if batch:
        many = ", ".join(["float64[:, ::1]"] * len(inputs) + [_arr(out_rank + 1)])
        args = ", ".join(f"{a}[b]" for a in inputs)
        src += [
            f'@kernel("void({many})")',
            f"def {name}_b({', '.join(inputs)}, out):",
            f"    for b in range({inputs[0]}.shape[0]):",
            f"        {name}_1({args}, out[b])",
            "",
        ]
    return "\n".join(src) + "\n"


def _arr(rank):
    return "float64[" + ", ".join([":"] * (rank - 1) + ["::1"]) + "]"


def generate_source(robot: Robot, progress=None) -> str:
    """The Python source of the compiled model of ``robot`` (see the module docstring)."""
    d = Derivation(robot)
    n = robot.n
    q_un, qn = _unpack(list(d._q), "q")
    qd_un, qdn = _unpack(list(d._qd), "qd")
    qdd_un, qddn = _unpack(list(d._qdd), "qdd")
    zero_qdd = {s: se.Integer(0) for s in d._qdd}

    def tick(what):
        if progress is not None:
            progress(what)

    parts = [_HEADER.format(name=robot.name, n=n)]

    def emit(name, inputs, out_rank, outputs, unpack, names):
        lines, _ = _body(outputs, names)
        parts.append("\n" + _kernel(name, inputs, out_rank, unpack + lines))
        tick(name)

    T = d._T
    emit(
        "fk",
        ["q"],
        2,
        [
            (f"out[{i}, {j}]", T[i, j] if i < 3 else se.Integer(int(i == 3 and j == 3)))
            for i in range(4)
            for j in range(4)
        ],
        q_un,
        qn,
    )
    for nm, J in (("jacobian_space", d._Js), ("jacobian_body", d._Jb)):
        emit(nm, ["q"], 2, [(f"out[{i}, {j}]", J[i, j]) for i in range(6) for j in range(n)], q_un, qn)
    M = d._M  # symmetric by construction: CSE shares M[i, j] and M[j, i]
    emit("mass_matrix", ["q"], 2, [(f"out[{i}, {j}]", M[i, j]) for i in range(n) for j in range(n)], q_un, qn)
    G = d._Gamma
    emit(
        "christoffel",
        ["q"],
        3,
        [(f"out[{i}, {j}, {k}]", G[i][j][k]) for i in range(n) for j in range(n) for k in range(n)],
        q_un,
        qn,
    )
    emit("gravity_forces", ["q"], 1, [(f"out[{i}]", d._g[i]) for i in range(n)], q_un, qn)
    emit("potential_energy", ["q"], 1, [("out[0]", d._U)], q_un, qn)
    tau = d._tau_newton_euler
    emit(
        "inverse_dynamics",
        ["q", "qd", "qdd"],
        1,
        [(f"out[{i}]", tau[i]) for i in range(n)],
        q_un + qd_un + qdd_un,
        {**qn, **qdn, **qddn},
    )
    h = tau.subs(zero_qdd)
    c = _without_gravity(d)
    emit("velocity_forces", ["q", "qd"], 1, [(f"out[{i}]", c[i]) for i in range(n)], q_un + qd_un, {**qn, **qdn})
    emit("bias_forces", ["q", "qd"], 1, [(f"out[{i}]", h[i]) for i in range(n)], q_un + qd_un, {**qn, **qdn})
    # M (lower triangle, all the Cholesky reads) and h = c + g in one CSE pass, for forward dynamics
    mh = [(f"M[{i}, {j}]", M[i, j]) for i in range(n) for j in range(i + 1)] + [(f"hw[{i}]", h[i]) for i in range(n)]
    lines, _ = _body(mh, {**qn, **qdn})
    parts.append(
        '\n@kernel("void(float64[::1], float64[::1], float64[:, ::1], float64[::1])")\n'
        "def bias_1(q, qd, M, hw):\n" + "\n".join(q_un + qd_un + lines) + "\n"
    )
    tick("forward dynamics")
    parts.append(_TEMPLATE)
    return "".join(parts)


def _without_gravity(d):
    """Newton-Euler ``c(q, qd)``: the torques with ``qdd = 0`` and no gravity."""
    r = d.robot
    from .dynamics import inverse_dynamics

    return inverse_dynamics(d._q, d._qd, [0] * r.n, [0, 0, 0], [0] * 6, r.Mlist, r.Glist, r.Slist)


# --------------------------------------------------------------------------- cache and loading
_LOADED: dict = {}
_METHODS = {"euler": 0, "semi-implicit-euler": 0, "rk4": 1}


@contextlib.contextmanager
def _locked(path: Path):
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _checked_source(path: Path):
    """The cached source if it exists and its checksum line matches, else None."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError):
        return None
    head, _, body = text.partition("\n")
    if head != f"# sha256: {hashlib.sha256(body.encode()).hexdigest()}":
        return None
    return body


def _write_atomic(path: Path, body: str):
    text = f"# sha256: {hashlib.sha256(body.encode()).hexdigest()}\n{body}"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _clear_numba_cache(path: Path):
    for f in (path.parent / "__pycache__").glob(f"{path.stem}.*"):
        with contextlib.suppress(OSError):
            f.unlink()


def _import(path: Path):
    name = f"mr_gym_generated_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # before executing: numba's cache re-imports the module by name
    try:
        spec.loader.exec_module(mod)  # numba compiles here, or loads its own cache
    except BaseException:
        del sys.modules[name]
        raise
    return mod


def _say(progress, msg):
    if progress:
        print(f"[mr-gym compile] {msg}", file=sys.stderr, flush=True)


def _load_or_build(robot: Robot, path: Path, progress):
    path.parent.mkdir(parents=True, exist_ok=True)
    with _locked(path.with_name(path.name + ".lock")):
        fresh = _checked_source(path) is None
        if fresh:
            t0 = time.perf_counter()
            _say(progress, f"deriving {robot.name} symbolically (once; cached in {path.parent})")
            body = generate_source(robot, progress=(lambda k: _say(progress, f"  generated {k}")) if progress else None)
            _write_atomic(path, body)
            _clear_numba_cache(path)
            _say(progress, f"derived in {time.perf_counter() - t0:.1f} s; compiling with numba")
        mod = _import(path)
        if not fresh:
            return mod  # each kernel loads from numba's cache on first use
        t0 = time.perf_counter()
        names = list(mod.SIGNATURES)
        for i, name in enumerate(names):
            _compile(mod, name, path)  # cache hits are milliseconds; misses compile and save
            if time.perf_counter() - t0 > 2 and progress and i % 6 == 0:
                _say(progress, f"  numba {i + 1}/{len(names)}: {name}")
        if time.perf_counter() - t0 > 2:
            _say(progress, f"compiled in {time.perf_counter() - t0:.1f} s")
    return mod


def _compile(mod, name, path):
    """Compile (or load from numba's cache) one kernel for its declared signature, then freeze it so that
    a call with other types raises ``TypeError`` instead of compiling a new specialisation."""
    disp = getattr(mod, name)
    if disp.signatures:  # compiled already (in this process)
        return disp
    try:
        disp.compile(mod.SIGNATURES[name])
    except Exception:
        _clear_numba_cache(path)
        disp.compile(mod.SIGNATURES[name])
    disp.disable_compile()
    return disp


def compile_model(robot: Robot, *, cache: str | os.PathLike | None = None, progress: bool = True) -> CompiledModel:
    """The fast numeric model of ``robot``: derived and compiled once, then loaded from the disk cache.

    ``cache`` overrides the directory (default :func:`cache_dir`); ``progress``
    reports the steps of a cold build on stderr.
    """
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a symbolic.robots.Robot; got {type(robot).__name__}")
    path = generated_source_path(robot, Path(cache) if cache is not None else None)
    mod = _LOADED.get(path)
    if mod is None:
        mod = _LOADED[path] = _load_or_build(robot, path, progress)
    return CompiledModel(robot, mod, path, cache)


class CompiledModel:
    """Numeric kinematics and dynamics of one robot, from generated machine code.

    Every method takes one state (arrays of shape ``(n,)``) or a batch
    (``(B, n)``) and returns the matching shape: ``mass_matrix`` ``(n, n)`` or
    ``(B, n, n)``, ``christoffel`` ``(n, n, n)`` with ``Gamma[i, j, k]``, ...
    """

    def __init__(self, robot: Robot, module, path: Path, cache=None):
        self.robot = robot
        self.n = robot.n
        self.source_path = path
        self._k = module
        self._cache = cache
        self._vec = (robot.n,)
        self._ready = {}

    def __reduce__(self):
        return (_reopen, (self.robot, self._cache))

    def __repr__(self):
        return f"CompiledModel({self.robot.name!r}, n={self.n})"

    # ----- dispatch
    def _fn(self, name):
        """The compiled kernel ``name``, loaded from numba's cache on first use."""
        try:
            return self._ready[name]
        except KeyError:
            fn = self._ready[name] = _compile(self._k, name, self.source_path)
            return fn

    def _run(self, name, tail, *args):
        n = self.n
        try:  # fast path, one state of float64 arrays: numba's signature check does the rest
            for a in args:
                if a.shape != self._vec:
                    break
            else:
                out = np.empty(tail)
                self._fn(name + "_1")(*args, out)
                return out
        except (AttributeError, TypeError):
            pass
        arrs = [np.ascontiguousarray(a, dtype=np.float64) for a in args]
        shape = arrs[0].shape
        if shape == (n,):
            out = np.empty(tail)
            kern = self._fn(name + "_1")
        elif len(shape) == 2 and shape[1] == n:
            out = np.empty((shape[0], *tail))
            kern = self._fn(name + "_b")
        else:
            raise ValueError(f"{_ARGS[name][0]} must have shape ({n},) or (B, {n}); got {shape}")
        for a, argname in zip(arrs[1:], _ARGS[name][1:], strict=True):
            if a.shape != shape:
                raise ValueError(f"{argname} must have the shape of {_ARGS[name][0]}, {shape}; got {a.shape}")
        kern(*arrs, out)
        return out

    # ----- kinematics (ch 4, 5)
    def fk(self, q):
        """End-effector pose ``T(q)`` (ch 4, eq 4.14): ``(4, 4)``."""
        return self._run("fk", (4, 4), q)

    def jacobian_space(self, q):
        """Space Jacobian ``J_s(q)`` (ch 5, eq 5.11): ``(6, n)``."""
        return self._run("jacobian_space", (6, self.n), q)

    def jacobian_body(self, q):
        """Body Jacobian ``J_b(q)`` (ch 5, eq 5.18): ``(6, n)``."""
        return self._run("jacobian_body", (6, self.n), q)

    # ----- dynamics (ch 8)
    def mass_matrix(self, q):
        """``M(q)`` (ch 8, eq 8.55): ``(n, n)``."""
        return self._run("mass_matrix", (self.n, self.n), q)

    def christoffel(self, q):
        """Christoffel symbols ``Gamma[i, j, k]`` of ``M`` (ch 8, eq 8.9): ``(n, n, n)``."""
        return self._run("christoffel", (self.n,) * 3, q)

    def coriolis_matrix(self, q, qd):
        """``C(q, qd)_ij = sum_k Gamma_ijk qd_k`` (ch 8, eq 8.10): ``(n, n)``."""
        G = self.christoffel(q)
        qd = np.asarray(qd, dtype=float)
        if qd.shape != (*G.shape[:-3], self.n):
            raise ValueError(f"qd must have the shape of q; got {qd.shape}")
        return np.einsum("...ijk,...k->...ij", G, qd)

    def velocity_forces(self, q, qd):
        """Coriolis and centripetal torques ``c(q, qd) = C(q, qd) qd`` (by Newton-Euler): ``(n,)``."""
        return self._run("velocity_forces", (self.n,), q, qd)

    def bias_forces(self, q, qd):
        """``h(q, qd) = c(q, qd) + g(q)``, pinocchio's ``nonLinearEffects`` (by Newton-Euler): ``(n,)``."""
        return self._run("bias_forces", (self.n,), q, qd)

    def gravity_forces(self, q):
        """``g(q) = dU/dq`` (ch 8): ``(n,)``."""
        return self._run("gravity_forces", (self.n,), q)

    def potential_energy(self, q):
        """``U(q)``: a float, or ``(B,)``."""
        out = self._run("potential_energy", (1,), q)
        return float(out[0]) if out.ndim == 1 else out[:, 0]

    def kinetic_energy(self, q, qd):
        """``K = 1/2 qd^T M(q) qd`` (ch 8, eq 8.54): a float, or ``(B,)``."""
        qd = np.asarray(qd, dtype=float)
        K = 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q), qd)
        return float(K) if np.ndim(K) == 0 else K

    def inverse_dynamics(self, q, qd, qdd):
        """``tau = M(q) qdd + c(q, qd) + g(q)`` (ch 8, eq 8.1): ``(n,)``."""
        return self._run("inverse_dynamics", (self.n,), q, qd, qdd)

    def forward_dynamics(self, q, qd, tau):
        """``qdd = M(q)^{-1} (tau - c(q, qd) - g(q))`` (ch 8.3.3), by Cholesky: ``(n,)``.

        A non-positive-definite ``M`` (never, for a valid robot) would give NaN.
        """
        return self._run("forward_dynamics", (self.n,), q, qd, tau)

    def step(self, q, qd, tau, dt: float, substeps: int = 1, method: str = "rk4", inplace: bool = False):
        """Integrate ``qdd = forward_dynamics(q, qd, tau)`` for ``dt`` seconds under constant ``tau``.

        ``method``: ``"rk4"`` (classical Runge-Kutta, 4th order) or ``"euler"``
        (semi-implicit: velocity first, then position; 1st order, one dynamics
        evaluation per substep). Returns new ``(q, qd)``; with ``inplace=True``
        the float64 C-contiguous arrays ``q`` and ``qd`` are advanced in place
        (and returned), which simulators use to avoid copies.
        """
        if method not in _METHODS:
            raise ValueError(f"method must be one of {sorted(_METHODS)}; got {method!r}")
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a positive number; got {dt!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer; got {substeps!r}")
        if inplace:
            for name, a in (("q", q), ("qd", qd)):
                if not (
                    isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable
                ):
                    raise ValueError(f"{name} must be a writeable C-contiguous float64 array for inplace=True")
        else:
            q = np.array(q, dtype=np.float64, order="C")
            qd = np.array(qd, dtype=np.float64, order="C")
        tau = np.ascontiguousarray(tau, dtype=np.float64)
        if q.shape != qd.shape or q.shape != tau.shape or q.shape[-1:] != (self.n,) or q.ndim > 2:
            raise ValueError(
                f"q, qd and tau must share a shape ({self.n},) or (B, {self.n}); got {q.shape}, {qd.shape}, {tau.shape}"
            )
        kern = self._fn("step_1" if q.ndim == 1 else "step_b")
        kern(q, qd, tau, float(dt), int(substeps), _METHODS[method])
        return q, qd

    @property
    def kernels(self):
        """The generated module (its ``*_1`` / ``*_b`` numba functions), for code that stays in machine code."""
        return self._k


_ARGS = {
    "fk": ("q",),
    "jacobian_space": ("q",),
    "jacobian_body": ("q",),
    "mass_matrix": ("q",),
    "christoffel": ("q",),
    "gravity_forces": ("q",),
    "potential_energy": ("q",),
    "velocity_forces": ("q", "qd"),
    "bias_forces": ("q", "qd"),
    "inverse_dynamics": ("q", "qd", "qdd"),
    "forward_dynamics": ("q", "qd", "tau"),
}


def _reopen(robot, cache):
    return compile_model(robot, cache=cache, progress=False)
