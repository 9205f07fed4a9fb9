"""The runtime of a compiled robot model: :func:`compile_model` and :class:`CompiledModel`.

:func:`compile_model` finds the robot's generated module in the disk cache
(:mod:`~mr_gym.symbolic.compiler.cache`) or generates it
(:mod:`~mr_gym.symbolic.compiler.generate`), imports it, and has numba compile
each kernel for its declared signature (a warm process loads them from numba's
cache instead, on first use). :class:`CompiledModel` calls those kernels on one
state or a batch and checks shapes; its :attr:`~CompiledModel.kernels` are the
raw numba functions, for code that stays in machine code (the environments'
fused step kernels).

Every dynamics method takes an optional ``params``: the ``10 n`` inertial parameters
(:func:`~mr_gym.symbolic.parameters.inertial_parameters`; :attr:`CompiledModel.parameters` is the robot's own),
one vector or one per state of a batch. They run the kernels of the parametric module
(:attr:`CompiledModel.parametric_kernels`, generated on first use and shared by every robot of the same kinematic
chain); without them the robot's own inertias are constants in the code (the default, what environments run).

A :class:`CompiledModel` holds no compiled function as state: it pickles as its
robot and re-opens the cached module on unpickling, so it survives
``copy.deepcopy`` and subprocess vector environments.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ..dynamics import Derivation
from ..identification import base_parameters
from ..parameters import PARAMETER_NAMES, inertial_parameters
from ..robots import Robot
from .cache import (
    DISK_FULL,
    NO_SPACE,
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
    os_reason,
    private_cache_dir,
    record_numba_cache,
    writable_dir,
    write_atomic,
    write_error,
)
from .generate import companion_kernels, companion_source, free_parameters, generate_source

__all__ = ["CompiledModel", "KernelSet", "compile_model"]

_LOADED: dict = {}
#: the integrators by name, as the kernels number them (``method``)
METHODS = {"euler": 0, "semi-implicit-euler": 0, "rk4": 1}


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
        error = write_error(path.parent)
        problem = None if error is None else os_reason(error)
        if error is not None and error.errno in NO_SPACE:  # numba cannot save the kernels beside it either
            _warn_memory_only(f"{path.parent}: {problem}")
            return import_generated(path, in_memory(generate())), path
    if problem is not None:  # another user's or a shared folder, a file, read-only without this robot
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


def _module(robot, part, cache, progress, free=None):
    directory = Path(cache) if cache is not None else None
    path = module_path(robot, directory, part, free)
    if path not in _LOADED:

        def generate():
            say = (lambda k: _say(progress, f"  generated {k}")) if progress else None
            imports = {"derivatives": "core", "parametric_derivatives": "parametric"}.get(part)  # whose bias_1
            core = module_name(module_path(robot, directory, imports)) if imports else None
            return generate_source(robot, progress=say, part=part, free=free, core_module=core)

        what = part if free is None else f"{part}, {int(np.sum(free))} of {free.size} parameters free"
        _LOADED[path] = _load_or_build(path, generate, progress, f"deriving {robot.name} ({what}) symbolically")
    return _LOADED[path]


class KernelSet:
    """The raw numba kernels of one compiled model, by name: ``model.kernels.fk_1``, ``model.kernels["step_b"]``.

    Each is compiled for its declared signature on first access (or loaded from numba's cache)
    and frozen: a call with other argument types raises ``TypeError``. Names: ``<quantity>_1``
    (one state: ``fk``, ``jacobian_space``, ``jacobian_body``, ``mass_matrix``, ``christoffel``,
    ``gravity_forces``, ``potential_energy``, ``inverse_dynamics``, ``velocity_forces``,
    ``bias_forces``, ``forward_dynamics``), ``<quantity>_b`` (a batch), ``bias_1(q, qd, M, hw, None)``
    (lower triangle of ``M`` and ``h``), ``step_1`` / ``step_b`` and ``step_work`` (the integrator with
    caller-owned work arrays). Each writes its result into its last argument.

    The parametric module's kernels (:attr:`CompiledModel.parametric_kernels`) are named as the baked ones with
    ``_p`` before ``_1`` / ``_b`` (``inverse_dynamics_p_1``, ``mass_matrix_p_b``, ``gravity_forces_p_1``,
    ``velocity_forces_p_1``, ``bias_forces_p_1``, ``potential_energy_p_1``, ``forward_dynamics_p_1``,
    ``step_p_1``, ``step_p_b``) and take ``params`` after the state (a batch kernel: ``(B, 10 n)`` or
    ``(1, 10 n)``); they return ``False``, computing nothing, where ``params`` is not all finite, else ``True``.
    ``step_work_p(q, qd, tau, b, params, dt, substeps, method, Mw, k)`` and ``step_rows_p`` (a block of a batch side
    by side, as the baked ``step_rows``; both for other kernels: no check);
    ``bias_1(q, qd, M, hw, params)``. The regressor's module (keyed as the parametric one) has ``regressor_1`` /
    ``regressor_b`` (``Y(q, qd, qdd)``, no parameters).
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
    "regressor": ("q", "qd", "qdd"),
    "inverse_dynamics_derivatives": ("q", "qd", "qdd"),
    "forward_dynamics_derivatives": ("q", "qd", "tau"),
}


class CompiledModel:
    """Numeric kinematics and dynamics of one robot, from generated machine code.

    Every method takes one state (arrays of shape ``(n,)``) or a batch
    (``(B, n)``) and returns the matching shape: ``mass_matrix`` ``(n, n)`` or
    ``(B, n, n)``, ``christoffel`` ``(n, n, n)`` with ``Gamma[i, j, k]``, ...
    :attr:`kernels` are the raw numba functions (:class:`KernelSet`);
    :attr:`source_path` is the generated module.

    ``params`` (the dynamics methods, :meth:`step`): the ``10 n`` inertial parameters in the order of
    :func:`~mr_gym.symbolic.parameters.inertial_parameters` (per link ``m, m c, I`` about the link frame of
    ``Robot.Mlist``), shape ``(10 n,)`` for one state or for every state of a batch, or ``(B, 10 n)``, one
    vector per state; ``None``, the robot's own inertias, compiled in as constants.
    """

    #: the integrators by name, as the kernels number them (a caller of the raw kernels' ``method``)
    METHODS = METHODS

    def __init__(self, robot: Robot, core, cache=None, progress=False):
        module, path = core
        self.robot = robot
        self.n = robot.n
        self.source_path = path
        self.kernels = KernelSet(module, path, progress)
        self._cache = cache
        self._progress = progress
        self._vec = (robot.n,)
        self._pvec = (10 * robot.n,)
        self._extra: dict = {}
        self._own_parameters = None
        self._parametric = None  # the parametric module's kernels, once asked for (parametric_kernels)
        self._one_p: dict = {}  # quantity -> its parametric one-state kernel, once called (the fast path)

    def _part(self, part, free=None) -> KernelSet:
        """The kernels of a module generated on first use (the Christoffel symbols; a parametric module, reading
        the parameters ``free``)."""
        key = part if free is None else (part, free.tobytes())
        if key not in self._extra:
            module, path = _module(self.robot, part, self._cache, self._progress, free)
            self._extra[key] = KernelSet(module, path, self._progress)
        return self._extra[key]

    @property
    def parametric_kernels(self) -> KernelSet:
        """The raw kernels of the parametric module (:class:`KernelSet`: ``inverse_dynamics_p_1``,
        ``step_work_p``, ...), generated on first use and cached under the kinematic chain's key
        (:func:`~mr_gym.symbolic.compiler.cache.kinematic_key`): every robot that differs from this one only in
        its inertias, damping, limits or names loads the same module."""
        if self._parametric is None:
            self._parametric = self._part("parametric")
        return self._parametric

    @property
    def derivative_kernels(self) -> KernelSet:
        """The raw kernels of the derivatives module (:mod:`~mr_gym.symbolic.compiler.template_derivatives`:
        ``inverse_dynamics_derivatives_1`` / ``_b``, ``forward_dynamics_derivatives_1`` / ``_b``,
        ``step_derivatives_1`` / ``_b``, ``rollout``), generated and compiled on first use."""
        return self._part("derivatives")

    @property
    def parametric_derivative_kernels(self) -> KernelSet:
        """The raw kernels of the parametric model's derivatives (``inverse_dynamics_derivatives_p_1`` / ``_b``,
        ``forward_dynamics_derivatives_p_1`` / ``_b``, ``step_derivatives_p_1`` / ``_b``: ``params`` after the
        state, ``False`` if it is not all finite), generated on first use and keyed by the kinematic chain, as
        :attr:`parametric_kernels` (whose ``bias_1`` they call)."""
        _ = self.parametric_kernels  # imported first: the derivatives import its bias_1 by name
        return self._part("parametric_derivatives")

    def parametric_kernels_for(self, free) -> KernelSet:
        """The kernels of a sparser parametric module: one that reads only the inertial parameters ``free`` (a
        boolean array of ``10 n``) and takes every other one as 0, so that it has fewer operations to compile and
        to run (:func:`~mr_gym.symbolic.compiler.generate.free_parameters`). Its results are those of
        :attr:`parametric_kernels` for every ``params`` that is 0 outside ``free``, and wrong for any other: the
        caller guarantees it, as a randomized environment does from what it draws
        (:attr:`mr_gym.envs.randomization.ArmDraws.free`). All ``True``: :attr:`parametric_kernels`."""
        free = free_parameters(self.n, free)
        return self.parametric_kernels if free.all() else self._part("parametric", free)

    @property
    def parameters(self) -> np.ndarray:
        """The robot's own ``10 n`` inertial parameters (:func:`~mr_gym.symbolic.parameters.inertial_parameters`;
        a fresh copy, to change at will), the ``params`` at which every method equals its default."""
        if self._own_parameters is None:
            self._own_parameters = inertial_parameters(self.robot)
        return self._own_parameters.copy()

    def _kernel_of(self, name: str, free=None) -> KernelSet:
        """The kernels that hold ``name``: this model's own, else the parametric module's (reading ``free``)."""
        if name in self.kernels:
            return self.kernels
        if name in self.parametric_kernels_for(free):
            return self.parametric_kernels_for(free)
        raise KeyError(f"no kernel {name!r} in the model ({sorted(self.kernels)}) or its parametric module "
                       f"({sorted(self.parametric_kernels)})")  # fmt: skip

    def companion(self, template: str | os.PathLike, free=None) -> KernelSet:
        """The kernels of ``template`` written around this model's own: a module of numba kernels (with
        ``SIGNATURES``, as the compiler's template has) whose block ``# -- model kernels: fk_1, step_work --``
        ... ``# -- end of model kernels --`` stands in for the model kernels it calls
        (:func:`~mr_gym.symbolic.compiler.generate.companion_source`). A name the model's own module lacks is
        taken from its parametric module (:attr:`parametric_kernels`: ``step_work_p``, ``gravity_forces_p_1``,
        ...), so a fused kernel can step each arm with its own inertial parameters. It is cached beside the
        model, keyed by the template's text, so numba caches its kernels on disk too: a program's own fused
        loops (an environment's whole step) load in a fresh process instead of compiling. ``free``: the parametric
        kernels are those of :meth:`parametric_kernels_for` (``free``), not of the full parametric module."""
        template = Path(template)
        free = free_parameters(self.n, free)
        key = ("companion", str(template.resolve()), free.tobytes())
        if key not in self._extra:
            text = template.read_text()
            modules = {}
            for name in companion_kernels(text):  # compiled and frozen as the model's own, before the companion's
                kernels = self._kernel_of(name, free)
                kernels[name]
                modules[name] = module_name(kernels.path)
            named = _with_dependencies(text) + repr(sorted(modules.items()))  # the modules it imports name it too
            digest = hashlib.sha256(named.encode()).hexdigest()[:12]
            path = self.source_path.with_name(f"{self.source_path.stem}_{template.stem}_{digest}.py")
            module, path = _load_or_build(
                path,
                lambda: companion_source(text, modules),
                self._progress,
                f"writing {template.name} around {self.robot.name}'s kernels",
            )
            self._extra[key] = KernelSet(module, path, self._progress)
        return self._extra[key]

    def __reduce__(self):
        return (_reopen, (self.robot, self._cache))

    def __repr__(self):
        return f"CompiledModel({self.robot.name!r}, n={self.n})"

    def _params(self, params, batch: int | None) -> np.ndarray:
        """``params`` as the parametric kernels take it: a float64 C array ``(10 n,)`` for one state (``batch``
        None), ``(1, 10 n)`` or ``(B, 10 n)`` for a batch of ``B``; ``ValueError`` naming ``params`` else. The
        kernels check that the entries are finite (:meth:`_ran`)."""
        k = 10 * self.n
        try:
            p = np.require(params, np.float64, ("C", "W"))  # a read-only array is copied, as numba's types ask
        except (TypeError, ValueError) as e:
            raise ValueError(
                f"params must be an array of numbers, the {k} inertial parameters; got {params!r:.200}"
            ) from e
        if batch is not None and p.shape == self._pvec:
            p = p[None]
        if p.shape != (self._pvec if batch is None else (1, k)) and p.shape != (batch, k):
            per = "" if batch is None else f", or ({batch}, {k}) for one vector per state of the batch"
            raise ValueError(
                f"params must have shape ({k},): the {k // self.n} inertial parameters {PARAMETER_NAMES} of each "
                f"of the {self.n} links (model.parameters is the robot's own){per}; got shape {p.shape}"
            )
        return p

    @staticmethod
    def _ran(finite: bool, params):
        """The ``ValueError`` of a parametric kernel that found ``params`` not all finite (and computed nothing)."""
        if not finite:
            bad = np.argwhere(~np.isfinite(params))[:10]
            where = bad[:, 0].tolist() if params.ndim == 1 else f"{[tuple(i) for i in bad.tolist()]} (row, index)"
            raise ValueError(f"params must be finite; entries {where} are not")

    def _run(self, name, tail, *args, kernels=None, params=None):
        if params is not None:
            return self._run_params(name, tail, args, params)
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
        kern, arrs, out = self._checked(name, tail, args, kernels, name)
        kern(*arrs, out)
        return out

    def _run_params(self, name, tail, args, params):
        """:meth:`_run` of the parametric module's kernel of the quantity ``name``: ``params`` after the state."""
        try:  # fast path, one state and one vector of float64 arrays, the kernel ready
            if params.shape == self._pvec:
                for a in args:
                    if a.shape != self._vec:
                        break
                else:
                    out = np.empty(tail)
                    if self._one_p[name](*args, params, out):
                        return out
                    self._ran(False, params)
        except (AttributeError, TypeError, KeyError):
            pass
        kern, arrs, out = self._checked(name, tail, args, self.parametric_kernels, name + "_p")
        one = arrs[0].ndim == 1
        p = self._params(params, None if one else arrs[0].shape[0])
        self._ran(kern(*arrs, p, out), p)
        if one:
            self._one_p[name] = kern
        return out

    def _checked(self, name, tail, args, kernels, kernel):
        """The kernel (``kernel + "_1"`` or ``"_b"``) for the arguments ``args`` of the quantity ``name``, the
        arguments as float64 C arrays the kernels take (a read-only array, as Robot.home is, is copied) and the
        output array; ``ValueError`` naming an argument of a wrong shape."""
        n = self.n
        arrs = [np.require(a, np.float64, ("C", "W")) for a in args]
        shape = arrs[0].shape
        names = _ARGS[name]
        if shape == (n,):
            out = np.empty(tail)
            kern = kernels[kernel + "_1"]
        elif len(shape) == 2 and shape[1] == n:
            out = np.empty((shape[0], *tail))
            kern = kernels[kernel + "_b"]
        else:
            raise ValueError(f"{names[0]} must have shape ({n},) or (B, {n}); got {shape}")
        for a, argname in zip(arrs[1:], names[1:], strict=True):
            if a.shape != shape:
                raise ValueError(f"{argname} must have the shape of {names[0]}, {shape}; got {a.shape}")
        return kern, arrs, out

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
    def mass_matrix(self, q, params=None):
        """``M(q)`` (ch 8, eq 8.55), compiled from Newton-Euler's columns (the library's ``MassMatrix``): ``(n, n)``."""
        return self._run("mass_matrix", (self.n, self.n), q, params=params)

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

    def velocity_forces(self, q, qd, params=None):
        """Coriolis and centripetal torques ``c(q, qd) = C(q, qd) qd`` (by Newton-Euler): ``(n,)``."""
        return self._run("velocity_forces", (self.n,), q, qd, params=params)

    def bias_forces(self, q, qd, params=None):
        """``h(q, qd) = c(q, qd) + g(q)``, pinocchio's ``nonLinearEffects`` (by Newton-Euler): ``(n,)``."""
        return self._run("bias_forces", (self.n,), q, qd, params=params)

    def gravity_forces(self, q, params=None):
        """``g(q) = dU/dq`` (ch 8; with ``params``, Newton-Euler's torques at rest): ``(n,)``."""
        return self._run("gravity_forces", (self.n,), q, params=params)

    def potential_energy(self, q, params=None):
        """``U(q) = -g . sum_i m_i p_i(q)``, ``p_i`` link ``i``'s centre of mass: a float, or ``(B,)``."""
        out = self._run("potential_energy", (1,), q, params=params)
        return float(out[0]) if out.ndim == 1 else out[:, 0]

    def kinetic_energy(self, q, qd, params=None):
        """``K = 1/2 qd^T M(q) qd`` (ch 8, eq 8.54): a float, or ``(B,)``."""
        qd = np.asarray(qd, dtype=float)
        K = 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q, params), qd)
        return float(K) if np.ndim(K) == 0 else K

    def inverse_dynamics(self, q, qd, qdd, params=None):
        """``tau = M(q) qdd + c(q, qd) + g(q)`` (ch 8, eq 8.1): ``(n,)``."""
        return self._run("inverse_dynamics", (self.n,), q, qd, qdd, params=params)

    def regressor(self, q, qd, qdd):
        """The joint-torque regressor ``Y(q, qd, qdd)``, ``tau = Y pi`` for the ``10 n`` inertial parameters
        ``pi`` (ch 8.4; pinocchio's ``computeJointTorqueRegressor``, in the link frames of ``Robot.Mlist``):
        ``(n, 10 n)``, a batch ``(B, n, 10 n)``. ``Y @ model.parameters`` is :meth:`inverse_dynamics`."""
        return self._run("regressor", (self.n, 10 * self.n), q, qd, qdd, kernels=self._part("regressor"))

    def base_parameters(self, samples: int | None = None, seed: int = 0):
        """The identifiable combinations of the inertial parameters (:func:`~mr_gym.symbolic.base_parameters` of
        this model's compiled :meth:`regressor`): ``.count``, ``.columns``, ``E`` with ``pi_base = E pi``."""
        return base_parameters(self, samples=samples, seed=seed)

    def forward_dynamics(self, q, qd, tau, params=None):
        """``qdd = M(q)^{-1} (tau - c(q, qd) - g(q))`` (ch 8.3.3), by Cholesky: ``(n,)``.

        A non-positive-definite ``M`` (never, for a valid robot; possible for made-up ``params``) gives NaN.
        """
        return self._run("forward_dynamics", (self.n,), q, qd, tau, params=params)

    # ----- derivatives (ch 8; analytical, as pinocchio's computeRNEADerivatives / computeABADerivatives)
    def inverse_dynamics_derivatives(self, q, qd, qdd, params=None):
        """The partial derivatives of inverse dynamics ``tau = M(q) qdd + c(q, qd) + g(q)`` (ch 8, eq 8.1):
        ``(dtau/dq, dtau/dqd, M)``, each ``(n, n)`` (``[i, k] = dtau_i / dx_k``), or ``(B, n, n)`` for a batch;
        ``dtau/dqdd`` is ``M(q)``. The Newton-Euler torques (ch 8.3.2) differentiated symbolically, printed after
        common-subexpression elimination, compiled on first use (:mod:`~mr_gym.symbolic.compiler.template_derivatives`).
        ``params``: the inertial parameters (the class docstring; the parametric model's derivatives,
        :attr:`parametric_derivative_kernels`)."""
        return self._derivatives("inverse_dynamics_derivatives", q, qd, qdd, params=params)

    def forward_dynamics_derivatives(self, q, qd, tau, params=None):
        """The partial derivatives of forward dynamics ``qdd = M(q)^-1 (tau - c(q, qd) - g(q))`` (ch 8.3.3):
        ``(dqdd/dq, dqdd/dqd, M^-1)``, each ``(n, n)``, or ``(B, n, n)``; ``dqdd/dtau`` is ``M^-1``. By the chain
        rule through one Cholesky solve: ``dqdd/dx = -M^-1 dtau/dx``, the torques' partials taken at ``qdd``
        (:meth:`inverse_dynamics_derivatives`). ``params``: the inertial parameters, as there."""
        return self._derivatives("forward_dynamics_derivatives", q, qd, tau, params=params)

    def _derivatives(self, name, *args, params=None):
        if params is not None:
            try:  # fast path, one state and one vector of float64 arrays, the kernel ready (as _run_params)
                if params.shape == self._pvec:
                    for a in args:
                        if a.shape != self._vec:
                            break
                    else:
                        out = np.empty((3, self.n, self.n))
                        if self._one_p[name](*args, params, out[0], out[1], out[2]):
                            return out[0], out[1], out[2]
                        self._ran(False, params)
            except (AttributeError, TypeError, KeyError):
                pass
            kern, arrs, first = self._checked(name, (self.n, self.n), args, self.parametric_derivative_kernels,
                                              name + "_p")  # fmt: skip
            p = self._params(params, None if arrs[0].ndim == 1 else arrs[0].shape[0])
            out = np.empty((3, *first.shape))
            self._ran(kern(*arrs, p, out[0], out[1], out[2]), p)
            if arrs[0].ndim == 1:
                self._one_p[name] = kern
            return out[0], out[1], out[2]
        kernels = self.derivative_kernels
        try:  # fast path, one state of float64 arrays
            for a in args:
                if a.shape != self._vec:
                    break
            else:
                out = np.empty((3, self.n, self.n))  # one allocation, three C-contiguous views
                kernels[name + "_1"](*args, out[0], out[1], out[2])
                return out[0], out[1], out[2]
        except (AttributeError, TypeError):
            pass
        kern, arrs, first = self._checked(name, (self.n, self.n), args, kernels, name)
        out = np.empty((3, *first.shape))
        kern(*arrs, out[0], out[1], out[2])
        return out[0], out[1], out[2]

    def step(
        self,
        q,
        qd,
        tau,
        dt: float,
        substeps: int = 1,
        method: str = "rk4",
        inplace: bool = False,
        damping=None,
        params=None,
    ):
        """Integrate ``M(q) qdd = tau - c(q, qd) - g(q) - B qd`` for ``dt`` seconds under constant ``tau``.

        ``method``: ``"rk4"`` (classical Runge-Kutta, 4th order) or ``"euler"``
        (semi-implicit: velocity first, then position; 1st order, one dynamics
        evaluation per substep). ``damping``: the joints' viscous friction ``B =
        diag(damping)`` (default none), evaluated at every RK4 stage and
        implicit in semi-implicit Euler (stable for any damping). ``params``: the
        inertial parameters (the class docstring). Returns new
        ``(q, qd)``; with ``inplace=True`` the float64 C-contiguous arrays ``q``
        and ``qd`` are advanced in place (and returned), which simulators use
        to avoid copies.
        """
        b = self.step_arguments(dt, substeps, method, damping)
        if inplace:
            for name, a in (("q", q), ("qd", qd)):
                if not (
                    isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable
                ):
                    raise ValueError(f"{name} must be a writeable C-contiguous float64 array for inplace=True")
        else:
            q = np.array(q, dtype=np.float64, order="C")
            qd = np.array(qd, dtype=np.float64, order="C")
        tau = self._step_torques(q, qd, tau)
        one = q.ndim == 1
        if params is None:
            self.kernels["step_1" if one else "step_b"](q, qd, tau, b, float(dt), int(substeps), METHODS[method])
        else:
            p = self._params(params, None if one else q.shape[0])
            kern = self.parametric_kernels["step_p_1" if one else "step_p_b"]
            self._ran(kern(q, qd, tau, b, p, float(dt), int(substeps), METHODS[method]), p)  # q, qd untouched if not
        return q, qd

    def step_derivatives(
        self, q, qd, tau, dt: float, substeps: int = 1, method: str = "rk4", damping=None, params=None
    ):
        """The linearization of :meth:`step` (the same arguments; what the environments integrate): ``(A, B)``
        with ``A = d(q', qd')/d(q, qd)`` ``(2n, 2n)`` and ``B = d(q', qd')/dtau`` ``(2n, n)``, or ``(B, 2n, 2n)``,
        ``(B, 2n, n)`` for a batch, of exactly the discrete map: semi-implicit Euler with its implicit damping
        (``qd' = qd + h a``, ``q' = q + h qd'``, ``(M + h B) a = tau - h(q, qd) - B qd``), or the four stages of
        RK4, each substep by the chain rule through :meth:`forward_dynamics_derivatives`' partials. Joint-limit
        stops, which an environment applies after the step, are not part of it. ``params``: the inertial
        parameters (the class docstring), as :meth:`step` takes them."""
        _, _, P = self.step_with_derivatives(q, qd, tau, dt, substeps, method, damping, params)
        n = self.n
        return P[..., : 2 * n], P[..., 2 * n :]

    def step_with_derivatives(
        self, q, qd, tau, dt: float, substeps: int = 1, method: str = "rk4", damping=None, params=None
    ):
        """:meth:`step` and :meth:`step_derivatives` in one pass: ``(q', qd', P)``, ``P = [A B]`` ``(2n, 3n)`` (or a
        batch), the new state bit-identical to :meth:`step`'s (a trajectory optimiser's rollout and its
        linearization at once)."""
        b = self.step_arguments(dt, substeps, method, damping)
        q = np.array(q, dtype=np.float64, order="C")
        qd = np.array(qd, dtype=np.float64, order="C")
        tau = self._step_torques(q, qd, tau)
        one = q.ndim == 1
        n = self.n
        P = np.empty((2 * n, 3 * n) if one else (q.shape[0], 2 * n, 3 * n))
        if params is None:
            kern = self.derivative_kernels["step_derivatives_1" if one else "step_derivatives_b"]
            kern(q, qd, tau, b, float(dt), int(substeps), METHODS[method], P)
        else:
            p = self._params(params, None if one else q.shape[0])
            kern = self.parametric_derivative_kernels["step_derivatives_p_1" if one else "step_derivatives_p_b"]
            self._ran(kern(q, qd, tau, b, p, float(dt), int(substeps), METHODS[method], P), p)
        return q, qd, P

    def step_arguments(self, dt, substeps=1, method="rk4", damping=None) -> np.ndarray:
        """:meth:`step`'s arguments checked (a ``ValueError`` naming the bad one) and its damping as the kernels take
        it: a float64 array ``(n,)`` (a controller that calls the raw kernels, :attr:`derivative_kernels`)."""
        if method not in METHODS:
            raise ValueError(f"method must be one of {sorted(METHODS)}; got {method!r}")
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a positive number; got {dt!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer; got {substeps!r}")
        b = np.zeros(self.n) if damping is None else np.array(np.broadcast_to(damping, (self.n,)), dtype=np.float64)
        if not (np.all(np.isfinite(b)) and np.all(b >= 0)):
            raise ValueError(f"damping must be finite and non-negative; got {damping!r}")
        return b

    def _step_torques(self, q, qd, tau) -> np.ndarray:
        tau = np.ascontiguousarray(tau, dtype=np.float64)
        if q.shape != qd.shape or q.shape != tau.shape or q.shape[-1:] != (self.n,) or q.ndim > 2:
            raise ValueError(
                f"q, qd and tau must share a shape ({self.n},) or (B, {self.n}); got {q.shape}, {qd.shape}, {tau.shape}"
            )
        return tau


_PROJECT_IMPORT = re.compile(r"^from (mr_gym(?:\.\w+)+) import", re.M)


def _with_dependencies(text: str) -> str:
    """A companion template's text followed by the text of every mr-gym module it imports from: numba caches a
    kernel by its own file only, so an edit to a helper it calls must give the companion a new name."""
    import importlib.util

    parts = [text]
    for name in sorted(set(_PROJECT_IMPORT.findall(text))):
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.origin and spec.origin.endswith(".py"):
            parts.append(Path(spec.origin).read_text())
    return "\n".join(parts)


def _reopen(robot, cache):
    return compile_model(robot, cache=cache, progress=False)
