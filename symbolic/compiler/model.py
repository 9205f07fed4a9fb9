"""The runtime of a compiled robot model: :func:`compile_model` and :class:`CompiledModel`.

:func:`compile_model` finds the robot's generated module in the disk cache
(:mod:`~mr_gym.symbolic.compiler.cache`) or generates it
(:mod:`~mr_gym.symbolic.compiler.generate`), imports it, and has numba compile
each kernel for its declared signature (a warm process loads them from numba's
cache instead, on first use). :class:`CompiledModel` calls those kernels on one
state or a batch and checks shapes; its :attr:`~CompiledModel.kernels` are the
raw numba functions, for code that stays in machine code (the environments'
fused step kernels).

A :class:`CompiledModel` holds no compiled function as state: it pickles as its
robot and re-opens the cached module on unpickling, so it survives
``copy.deepcopy`` and subprocess vector environments.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ..dynamics import Derivation
from ..robots import Robot
from .cache import (
    DISK_FULL,
    cache_problem,
    checked_source,
    clear_numba_cache,
    damaged_numba_files,
    import_generated,
    in_memory,
    locked,
    make_dirs,
    module_name,
    module_path,
    private_cache_dir,
    record_numba_cache,
    writable_dir,
    write_atomic,
)
from .generate import companion_kernels, companion_source, generate_source

__all__ = ["CompiledModel", "KernelSet", "compile_model"]

_LOADED: dict = {}
_METHODS = {"euler": 0, "semi-implicit-euler": 0, "rk4": 1}


def _say(progress, msg):
    if progress:
        print(f"[mr-gym compile] {msg}", file=sys.stderr, flush=True)


def _compile_kernel(module, name, path, progress=False):
    """Compile (or load from numba's cache) one kernel for its declared signature, then freeze it, so that
    a call with other types raises ``TypeError`` instead of compiling a new specialisation. A kernel that
    was compiled (not loaded) has its new cache files recorded in the module's manifest."""
    disp = getattr(module, name)
    if disp.signatures:  # compiled already (in this process)
        return disp
    t0 = time.perf_counter()
    try:
        disp.compile(module.SIGNATURES[name])
    except Exception:  # a cache entry numba cannot use: drop numba's cache of this module and compile afresh
        clear_numba_cache(path)
        disp.compile(module.SIGNATURES[name])
    disp.disable_compile()
    if sum(disp.stats.cache_misses.values()):
        record_numba_cache(path)
        if time.perf_counter() - t0 > 1:
            _say(progress, f"numba compiled {name} in {time.perf_counter() - t0:.1f} s (once; cached)")
    return disp


def _build(path: Path, generate, progress, what: str):
    """Under the lock: (re)write the module from ``generate()`` if its checksum fails, drop numba cache files
    its manifest does not vouch for, then import it. Kernels compile on first use (:class:`KernelSet`)."""
    with locked(path.with_name(path.name + ".lock")):
        if checked_source(path) is None:
            t0 = time.perf_counter()
            _say(progress, f"{what} (once; cached in {path.parent})")
            write_atomic(path, generate())
            clear_numba_cache(path)
            _say(progress, f"written in {time.perf_counter() - t0:.1f} s; kernels compile with numba on first use")
        make_dirs(path.parent / "__pycache__")  # numba's folder, made ours before numba makes it as the umask says
        for f in damaged_numba_files(path):
            f.unlink()
    return import_generated(path), path


_WARNED: set = set()


def _usable(path: Path) -> str | None:
    """The module's checked text (:func:`~mr_gym.symbolic.compiler.cache.checked_source`) if it and numba's files
    beside it may be used, else ``None``: read once, then executed (:func:`import_generated` with the text)."""
    text = checked_source(path)
    return text if text is not None and not damaged_numba_files(path) else None


def _load_or_build(path: Path, generate, progress, what: str):
    """The generated module at ``path`` (written from ``generate()`` if missing or damaged) and where it is: in
    a private cache (:func:`~mr_gym.symbolic.compiler.cache.private_cache_dir`) if ``path``'s folder may not be
    trusted (:func:`~mr_gym.symbolic.compiler.cache.cache_problem`) or written."""
    problem = cache_problem(path.parent)
    text = _usable(path) if problem is None else None
    if text is not None:
        return import_generated(path, text), path  # warm: no lock, nothing written (a read-only cache works)
    if _MEMORY_ONLY in _WARNED:  # the disk was full before: in memory, no second warning
        return import_generated(path, in_memory(generate())), path
    if problem is None:
        problem = writable_dir(path.parent)
    if problem is not None:  # another user's or a shared folder, a file, read-only without this robot, a full disk
        fallback = private_cache_dir()
        there = fallback / path.name
        text = _usable(there)
        again = None if text is not None else writable_dir(fallback)
        if again is not None:  # one warning says both
            _warn_memory_only(f"{path.parent}: {problem}; {fallback}: {again}")
            return import_generated(there, in_memory(generate())), there
        if path.parent not in _WARNED:
            _WARNED.add(path.parent)
            warnings.warn(
                f"mr-gym: the model cache {path.parent} cannot be used ({problem}); using {fallback} "
                "(set MR_GYM_CACHE to choose another)",
                stacklevel=3,
            )
        path = there
        if text is not None:
            return import_generated(path, text), path
    try:
        return _build(path, generate, progress, what)
    except OSError as e:  # the disk filled up while the module was written
        if e.errno not in DISK_FULL:
            raise
        _warn_memory_only(f"{path.parent}: {e.strerror}")
        return import_generated(path, in_memory(generate())), path


_MEMORY_ONLY = "memory only"


def _warn_memory_only(why: str):
    if _MEMORY_ONLY not in _WARNED:
        _WARNED.add(_MEMORY_ONLY)
        warnings.warn(
            f"mr-gym: no model cache can be written ({why}); compiling in memory only, so each new process "
            "compiles again (free some disk space, or set MR_GYM_CACHE)",
            stacklevel=4,
        )


def compile_model(robot, *, cache: str | os.PathLike | None = None, progress: bool = True) -> CompiledModel:
    """The fast numeric model of ``robot`` (a :class:`~mr_gym.symbolic.robots.Robot` or its
    :class:`~mr_gym.symbolic.Derivation`): derived once, then loaded from the disk cache.

    Each kernel is compiled by numba the first time it is used (and cached), and the Christoffel
    symbols, by far the largest, are derived only when first asked for: an environment pays only
    for what it calls. ``cache`` overrides the directory (default
    :func:`~mr_gym.symbolic.compiler.cache.cache_dir`); ``progress`` reports the steps of a cold
    build on stderr.
    """
    if isinstance(robot, Derivation):
        robot = robot.robot
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a mr_gym.symbolic.robots.Robot; got {type(robot).__name__}")
    return CompiledModel(robot, _module(robot, "core", cache, progress), cache, progress)


def _module(robot, part, cache, progress):
    path = module_path(robot, Path(cache) if cache is not None else None, part)
    if path not in _LOADED:

        def generate():
            say = (lambda k: _say(progress, f"  generated {k}")) if progress else None
            return generate_source(robot, progress=say, part=part)

        _LOADED[path] = _load_or_build(path, generate, progress, f"deriving {robot.name} ({part}) symbolically")
    return _LOADED[path]


class KernelSet:
    """The raw numba kernels of one compiled model, by name: ``model.kernels.fk_1``, ``model.kernels["step_b"]``.

    Each is compiled for its declared signature on first access (or loaded from numba's cache)
    and frozen: a call with other argument types raises ``TypeError``. Names: ``<quantity>_1``
    (one state: ``fk``, ``jacobian_space``, ``jacobian_body``, ``mass_matrix``, ``christoffel``,
    ``gravity_forces``, ``potential_energy``, ``inverse_dynamics``, ``velocity_forces``,
    ``bias_forces``, ``forward_dynamics``), ``<quantity>_b`` (a batch), ``bias_1`` (lower
    triangle of ``M`` and ``h``), ``step_1`` / ``step_b`` and ``step_work`` (the integrator with
    caller-owned work arrays). Each writes its result into its last argument.
    """

    def __init__(self, module, path: Path, progress=False):
        self._module = module
        self._path = path
        self._progress = progress
        self._ready: dict = {}

    def __getitem__(self, name: str):
        try:
            return self._ready[name]
        except KeyError:
            if name not in self._module.SIGNATURES:
                raise KeyError(f"no kernel {name!r}; the kernels are {sorted(self._module.SIGNATURES)}") from None
            try:
                fn = _compile_kernel(self._module, name, self._path, self._progress)
            except OSError as e:  # numba could not save its cache (a full disk): this module in memory from now on
                if e.errno not in DISK_FULL:
                    raise
                _warn_memory_only(f"numba could not save {name}: {e.strerror}")
                self._module = import_generated(self._path, in_memory(checked_source(self._path)))
                fn = _compile_kernel(self._module, name, self._path, self._progress)
            self._ready[name] = fn
            return fn

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(str(e)) from None

    @property
    def path(self) -> Path:
        """The generated module these kernels are in (numba's cache of them is beside it)."""
        return self._path

    def __iter__(self):
        return iter(self._module.SIGNATURES)

    def __contains__(self, name) -> bool:
        return name in self._module.SIGNATURES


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


class CompiledModel:
    """Numeric kinematics and dynamics of one robot, from generated machine code.

    Every method takes one state (arrays of shape ``(n,)``) or a batch
    (``(B, n)``) and returns the matching shape: ``mass_matrix`` ``(n, n)`` or
    ``(B, n, n)``, ``christoffel`` ``(n, n, n)`` with ``Gamma[i, j, k]``, ...
    :attr:`kernels` are the raw numba functions (:class:`KernelSet`);
    :attr:`source_path` is the generated module.
    """

    def __init__(self, robot: Robot, core, cache=None, progress=False):
        module, path = core
        self.robot = robot
        self.n = robot.n
        self.source_path = path
        self.kernels = KernelSet(module, path, progress)
        self._cache = cache
        self._progress = progress
        self._vec = (robot.n,)
        self._extra: dict = {}

    def _part(self, part) -> KernelSet:
        """The kernels of a module generated on first use (the Christoffel symbols)."""
        if part not in self._extra:
            module, path = _module(self.robot, part, self._cache, self._progress)
            self._extra[part] = KernelSet(module, path, self._progress)
        return self._extra[part]

    def companion(self, template: str | os.PathLike) -> KernelSet:
        """The kernels of ``template`` written around this model's own: a module of numba kernels (with
        ``SIGNATURES``, as the compiler's template has) whose block ``# -- model kernels: fk_1, step_work --``
        ... ``# -- end of model kernels --`` stands in for the model kernels it calls
        (:func:`~mr_gym.symbolic.compiler.generate.companion_source`). It is cached beside the model, keyed by
        the template's text, so numba caches its kernels on disk too: a program's own fused loops (an
        environment's whole step) load in a fresh process instead of compiling."""
        template = Path(template)
        key = ("companion", str(template.resolve()))
        if key not in self._extra:
            text = template.read_text()
            for name in companion_kernels(text):  # compiled and frozen as the model's own, before the companion's
                self.kernels[name]
            digest = hashlib.sha256(text.encode()).hexdigest()[:12]
            path = self.source_path.with_name(f"{self.source_path.stem}_{template.stem}_{digest}.py")
            model = module_name(self.source_path)
            module, path = _load_or_build(
                path,
                lambda: companion_source(text, model),
                self._progress,
                f"writing {template.name} around {self.robot.name}'s kernels",
            )
            self._extra[key] = KernelSet(module, path, self._progress)
        return self._extra[key]

    def __reduce__(self):
        return (_reopen, (self.robot, self._cache))

    def __repr__(self):
        return f"CompiledModel({self.robot.name!r}, n={self.n})"

    def _run(self, name, tail, *args, kernels=None):
        n = self.n
        kernels = kernels or self.kernels
        try:  # fast path, one state of float64 arrays: numba's signature check does the rest
            for a in args:
                if a.shape != self._vec:
                    break
            else:
                out = np.empty(tail)
                kernels[name + "_1"](*args, out)
                return out
        except (AttributeError, TypeError):
            pass
        # float64 C arrays the kernels may take (a read-only array, as Robot.home is, is copied)
        arrs = [np.require(a, np.float64, ("C", "W")) for a in args]
        shape = arrs[0].shape
        if shape == (n,):
            out = np.empty(tail)
            kern = kernels[name + "_1"]
        elif len(shape) == 2 and shape[1] == n:
            out = np.empty((shape[0], *tail))
            kern = kernels[name + "_b"]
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
        """``M(q)`` (ch 8, eq 8.55), compiled from Newton-Euler's columns (the library's ``MassMatrix``): ``(n, n)``."""
        return self._run("mass_matrix", (self.n, self.n), q)

    def christoffel(self, q):
        """Christoffel symbols ``Gamma[i, j, k]`` of ``M`` (ch 8, eq 8.9): ``(n, n, n)``."""
        return self._run("christoffel", (self.n,) * 3, q, kernels=self._part("christoffel"))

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

    def step(self, q, qd, tau, dt: float, substeps: int = 1, method: str = "rk4", inplace: bool = False, damping=None):
        """Integrate ``M(q) qdd = tau - c(q, qd) - g(q) - B qd`` for ``dt`` seconds under constant ``tau``.

        ``method``: ``"rk4"`` (classical Runge-Kutta, 4th order) or ``"euler"``
        (semi-implicit: velocity first, then position; 1st order, one dynamics
        evaluation per substep). ``damping``: the joints' viscous friction ``B =
        diag(damping)`` (default none), evaluated at every RK4 stage and
        implicit in semi-implicit Euler (stable for any damping). Returns new
        ``(q, qd)``; with ``inplace=True`` the float64 C-contiguous arrays ``q``
        and ``qd`` are advanced in place (and returned), which simulators use
        to avoid copies.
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
        b = np.zeros(self.n) if damping is None else np.array(np.broadcast_to(damping, (self.n,)), dtype=np.float64)
        if not (np.all(np.isfinite(b)) and np.all(b >= 0)):
            raise ValueError(f"damping must be finite and non-negative; got {damping!r}")
        kern = self.kernels["step_1" if q.ndim == 1 else "step_b"]
        kern(q, qd, tau, b, float(dt), int(substeps), _METHODS[method])
        return q, qd


def _reopen(robot, cache):
    return compile_model(robot, cache=cache, progress=False)
