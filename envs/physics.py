"""The physics of a batch of arms, apart from any task (in the spirit of dm_control's ``Physics``).

:class:`ArmPhysics` holds ``B`` arms of one robot: the compiled model from :mod:`mr_gym.symbolic`, the joint
state ``(B, n)``, the integrator settings (a :class:`~mr_gym.envs.sim.SimSpec`), action scaling, joint and
speed limits, instability checks, and the threads its batched kernels run on. A task
(:class:`~mr_gym.envs.task.ArmTask`) owns one and adds sampling, observations and rewards.

Torque control integrates the compiled forward dynamics ``qdd = M(q)^{-1} (tau - b qd - c(q, qd) - g(q))``
(Modern Robotics ch 8.3.3) with viscous joint damping ``b``; the default integrator is semi-implicit Euler
(velocity, then position), MuJoCo's default, with ``substeps`` per control step, the damping implicit, so it
is stable for any damping. ``integrator="rk4"`` is available for accuracy. Joint speeds are limited to the
robot's ``qd_limits`` (a speed limiter, as real controllers have), which also bounds the observations.
Velocity control (``control="velocity"``) is kinematic: ``q += qd dt`` with ``qd = action * qd_limits``.

The whole step runs in the fused kernels of :mod:`mr_gym.envs.fused`, written around the robot's own model
kernels and cached on disk beside them, so a fresh process loads them instead of compiling. With ``randomize=``
(a :class:`~mr_gym.envs.randomization.Randomization`) each arm draws its own physical parameters at every reset
(:attr:`ArmPhysics.draws`) and steps in the kernels of :mod:`mr_gym.envs.fused_random`; the nominal arrays
(:attr:`ArmPhysics.damping`, :attr:`ArmPhysics.tau_limits`, the compiled model) stay what the controllers read.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from pathlib import Path

import numba
import numpy as np

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.checks import check_count, check_flag
from mr_gym.symbolic.compiler.cache import read_trusted, write_atomic
from mr_gym.symbolic.compiler.template import MIN_LANES
from mr_gym.symbolic.jit.threads import ThreadChoice, on_threads, thread_candidates, usable_cpus
from mr_gym.symbolic.robots import Robot

from .randomization import ArmDraws, Randomization
from .sim import SimSpec

__all__ = ["FUSED", "FUSED_LANES", "FUSED_RANDOM", "PARALLEL_MIN_BATCH", "UNSTABLE", "ArmPhysics", "resolve_robot"]

#: the template of the fused step kernels, cached per robot beside its model
FUSED = Path(__file__).with_name("fused.py")
#: the companion template of a batch's physics, around the model's lane kernels (:mod:`mr_gym.envs.fused_lanes`)
FUSED_LANES = Path(__file__).with_name("fused_lanes.py")
#: the template of the randomized arms' step kernels
FUSED_RANDOM = Path(__file__).with_name("fused_random.py")
#: batches at least this large are split across the CPU's threads
PARALLEL_MIN_BATCH = 64
UNSTABLE = "unstable: the integration left the finite numbers; the last finite state is kept"
#: how many times numba's OpenMP workers spin after a parallel region before they sleep (``GOMP_SPINCOUNT``)
OPENMP_SPINS = 20_000


def resolve_robot(robot, robot_kwargs=None) -> Robot:
    """A :class:`~mr_gym.symbolic.robots.Robot` from itself, a shipped name (``"planar_2r"``, ``"planar_3r"``,
    ``"ur5"``, ``"panda"``, ``"ur10"``) or a URDF file (a path ending ``.urdf``), built with ``robot_kwargs``
    (e.g. ``{"gravity": (0, 0, -9.81)}`` for a table-top planar arm; ``{"tip_link": "tool0"}`` for a URDF).
    ``None`` (the any-arm ids' registered value, ``mr/Reach-v0`` and its kin) is refused: the arm must be named."""
    if robot is None:
        raise ValueError(f"robot= is required: a Robot, a URDF path or one of {sorted(robots.ROBOTS)}")
    if isinstance(robot, Robot):
        return robot
    if isinstance(robot, str) and robot in robots.ROBOTS:
        return robots.ROBOTS[robot](**(robot_kwargs or {}))
    if isinstance(robot, (str, os.PathLike)) and str(robot).endswith(".urdf"):
        if not os.path.isfile(robot):
            raise ValueError(f"robot: no URDF file {str(robot)!r}")
        return robots.from_urdf(robot, **(robot_kwargs or {}))
    raise ValueError(f"robot must be a Robot, a URDF file or one of {sorted(robots.ROBOTS)}; got {robot!r}")


class ArmPhysics:
    """``num`` arms of one robot, stepped together; see the module docstring.

    ``sim`` (or its fields ``dt``, ``substeps``, ``integrator``, ``damping`` one by one; unset fields come
    from the robot) says how they are integrated; ``threads`` fixes the thread count of the batched
    kernels (left out or ``"auto"``, each kernel chooses from its own timings: :attr:`thread_choices`; training
    runs pass 1, see :mod:`mr_gym.envs.training.vecenv`). ``randomize`` (a
    :class:`~mr_gym.envs.randomization.Randomization` or a dict of its fields; ``None``: the nominal arm) says
    what each arm draws at its resets (:attr:`draws`, drawn by the task's ``reset``).
    """

    def __init__(
        self,
        num: int = 1,
        robot="planar_2r",
        *,
        control: str = "torque",
        sim: SimSpec | None = None,
        dt: float | None = None,
        substeps: int | None = None,
        integrator: str | None = None,
        damping=None,
        gravity_compensation: bool = False,
        robot_kwargs: dict | None = None,
        threads: int | str | None = None,
        randomize: Randomization | dict | None = None,
        actuated=None,
    ):
        self.randomization = Randomization.from_value(randomize)
        self.robot = resolve_robot(robot, robot_kwargs)
        self.model = compile_model(self.robot, progress=True)
        self.num = int(num)
        if self.num < 1:
            raise ValueError(f"num_envs must be at least 1; got {num!r}")
        if control not in ("torque", "velocity"):
            raise ValueError(f"control must be 'torque' or 'velocity'; got {control!r}")
        fields = {"dt": dt, "substeps": substeps, "integrator": integrator, "damping": damping}
        if sim is None:
            sim = SimSpec.for_robot(self.robot, **fields)
        elif any(v is not None for v in fields.values()):
            raise ValueError("pass either sim= or its fields (dt, substeps, integrator, damping), not both")
        elif not isinstance(sim, SimSpec) or sim.damping.shape != (self.robot.n,):
            raise ValueError(f"sim must be a SimSpec with one damping value a joint ({self.robot.n}); got {sim!r}")
        self.sim = sim
        self._damping = np.array(sim.damping, dtype=np.float64)  # a writeable copy: what the kernel reads
        if sim.integrator == "rk4" and np.any(sim.damping > 0):
            self._check_explicit_damping()
        self.control = control
        n = self.n = self.robot.n
        self.gravity_compensation = check_flag("gravity_compensation", gravity_compensation)
        self.tau_limits = self.robot.tau_limits.copy()
        self.qd_limits = self.robot.qd_limits.copy()
        #: revolute joints with a full turn of range wrap into [-pi, pi); the others stop at their limits
        self.wrap = np.array(self.robot.wraps, dtype=bool)  # writeable C copies: what the kernels take
        self.q_limits = np.array(self.robot.q_limits, dtype=np.float64)
        # within_limits' bounds: a wrapping joint is not clipped (one np.clip a call, not np.where of two)
        self._clip_low = np.where(self.wrap, -np.inf, self.q_limits[:, 0])
        self._clip_high = np.where(self.wrap, np.inf, self.q_limits[:, 1])
        self.q = np.zeros((self.num, n))
        self.qd = np.zeros((self.num, n))
        self.t = np.zeros(self.num)  # time since reset, seconds
        self.unstable = np.zeros(self.num, bool)
        self.at_limit = np.zeros(self.num, bool)  # some joint at its position stop after the last step
        self.a = np.zeros((self.num, n))  # the last clipped action, a column per joint (0 for a passive one)
        self._set_actuated(actuated)
        if threads == "auto":
            threads = None
        elif threads is not None:
            check_count("threads", threads, most=numba.config.NUMBA_NUM_THREADS)
        self.requested_threads = threads
        #: name -> the :class:`~mr_gym.symbolic.jit.threads.ThreadChoice` running that batched kernel
        self.thread_choices: dict[str, ThreadChoice] = {}
        self._kernel_of: dict[str, str] = {}  # thread choice name -> fused kernel name
        #: what each arm drew at its last reset (:class:`~mr_gym.envs.randomization.ArmDraws`); ``None``: nominal
        self.draws = None
        if self.randomization is not None:
            self._check_randomization()
            self.draws = ArmDraws(self.randomization, self.robot, self.num, self._damping, self.tau_limits)
        self._load_kernels()

    def _set_actuated(self, actuated):
        """:attr:`actuated`, the joints with a motor (``None``: all), checked: a passive joint's torque is 0 (ch 8's
        equations with that row's torque zero), so neither velocity control nor gravity compensation, which drive
        every joint, apply."""
        n = self.n
        if actuated is None:
            mask = np.ones(n, dtype=bool)
        else:
            mask = np.asarray(actuated)
            if mask.dtype != bool or mask.shape != (n,) or not mask.any():
                raise ValueError(f"actuated must be {n} booleans, one a joint (True: it has a motor), at least one "
                                 f"True; got {actuated!r}")  # fmt: skip
        if not mask.all() and (self.control == "velocity" or self.gravity_compensation):
            raise ValueError("a passive joint (actuated=False) has no motor: control='velocity' and "
                             "gravity_compensation=True need every joint actuated")  # fmt: skip
        #: the joints with a motor, ``(n,)`` booleans; the action has one entry for each (:attr:`m`)
        self.actuated = mask
        self.m = int(mask.sum())

    def _load_kernels(self):
        """The companions' kernels, loaded from the disk cache: :attr:`fused` (:mod:`mr_gym.envs.fused`), and for
        randomized arms ``fused_random`` (:data:`FUSED_RANDOM`); and the physics' thread choice."""
        #: the fused kernels of this robot (:mod:`mr_gym.envs.fused`)
        self.fused = self.model.companion(FUSED)
        if self.draws is None:
            # a batch too small for the lanes, on one thread (a single env): the build without the lane code, whose
            # model kernels are compiled when its companion (fused_lanes) is first made; the same bits
            if self.num < MIN_LANES and self.requested_threads in (None, 1):
                self._physics = self.thread_choice("physics", "physics_few")
            else:
                self.fused_lanes = self.model.companion(FUSED_LANES)
                self._physics = self.thread_choice("physics", "physics")
        else:
            self.fused_random = self.model.companion(FUSED_RANDOM, free=self.draws.free)
            self._physics = self.thread_choice("physics", "physics_random")

    def _check_randomization(self):
        """What this physics cannot randomize is refused when it is built, naming the field."""
        r = self.randomization
        if self.sim.integrator == "rk4" and r.friction[1] > 0:
            raise ValueError("randomize: friction needs integrator='euler' (which treats it implicitly); got 'rk4'")
        if self.sim.integrator == "rk4" and r.damping_scale[1] > 1 and np.any(self.sim.damping > 0):
            self._check_explicit_damping(r.damping_scale[1])

    def thread_choice(self, name: str, kernel: str) -> ThreadChoice:
        """The fused kernel ``kernel`` (``<kernel>_serial`` / ``<kernel>_parallel``), as :attr:`thread_choices`
        ``[name]``, on the threads asked for
        (``threads=``), else on whichever count its timings favour (:class:`~mr_gym.symbolic.jit.threads.ThreadChoice`;
        batches under :data:`PARALLEL_MIN_BATCH` stay serial)."""
        if self.requested_threads is not None:
            counts = [self.requested_threads]
        elif self.num < PARALLEL_MIN_BATCH:
            counts = [1]
        else:
            counts = thread_candidates(usable_cpus())
        if max(counts) > 1:
            # OpenMP's workers spin only briefly after a parallel region, then sleep, so they do not hold a core
            # that the work between steps (torch's update) needs; libgomp's default spins 300,000 times, a
            # passive policy (no spin) cost a batch of 256 arms 60 % of its rate (docs/reliability.md). An OpenMP
            # runtime reads it when it starts: numba's here (and torch's, if imported after); a user's value is kept
            os.environ.setdefault("GOMP_SPINCOUNT", str(OPENMP_SPINS))
        kernels = self._companion_of(kernel)
        builds = {
            k: on_threads(kernels[f"{kernel}_parallel"], k) if k > 1 else kernels[f"{kernel}_serial"] for k in counts
        }
        if len(builds) > 1:  # a choice to make: start from the one made before
            key = f"{kernel} B={self.num} cpus={max(counts)}"
            choice = ThreadChoice(
                builds, prior=self._choices_made().get(key), on_choice=lambda k: self._remember(key, k)
            )
        else:
            choice = ThreadChoice(builds)
        self.thread_choices[name] = choice
        self._kernel_of[name] = kernel
        return choice

    def serial_kernel(self, name: str):
        """The one-thread build of :attr:`thread_choices` ``[name]``'s kernel (``<kernel>_serial``), for a few rows
        (the arms a reset restarts) where a whole-batch pass would be wasted."""
        kernel = self._kernel_of[name]
        return self._companion_of(kernel)[f"{kernel}_serial"]

    def _companion_of(self, kernel: str):
        """The companion module that holds ``kernel``'s builds: ``fused_random`` for ``physics_random``,
        ``fused_lanes`` for ``physics``, else :attr:`fused`."""
        if kernel == "physics_random":
            return self.fused_random
        return self.fused_lanes if kernel == "physics" else self.fused

    def _choices_file(self) -> Path:
        return self.fused.path.with_suffix(".threads.json")

    def _choices_made(self) -> dict:
        """The thread choices earlier processes made for these kernels (by kernel, batch size and CPUs), so a
        new process runs the chosen build from its first step."""
        data = read_trusted(self._choices_file())  # as the cache reads its files: ours, no symbolic link
        try:
            made = json.loads(data) if data is not None else {}
        except ValueError:
            return {}
        return {k: v for k, v in made.items() if isinstance(v, int)} if isinstance(made, dict) else {}

    def _remember(self, key: str, threads: int) -> None:
        made = self._choices_made()
        if made.get(key) != threads:
            made[key] = threads
            with contextlib.suppress(OSError):  # a read-only cache remembers nothing
                write_atomic(self._choices_file(), json.dumps(made, indent=0, sort_keys=True), checksum=False)

    # the compiled kernels are not state: a copy (pickle, deepcopy, a subprocess) loads them again from the cache
    def __getstate__(self):
        d = self.__dict__.copy()
        for k in ("fused", "fused_lanes", "fused_random", "thread_choices", "_physics"):
            d.pop(k, None)
        return d

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.thread_choices = {}
        self._load_kernels()
        for name, kernel in list(self._kernel_of.items()):
            if name != "physics":
                self.thread_choice(name, kernel)

    def _check_explicit_damping(self, scale: float = 1.0):
        """RK4 evaluates the damping explicitly: it is stable only while ``h * lambda_max(M^-1 B) < 2.78``. Past
        that the motion would be an artefact of the integrator (the speed limiter would hide the blow-up), so
        it is refused here; semi-implicit Euler treats damping implicitly and takes any. ``scale``: the largest
        factor randomization multiplies the damping by."""
        import scipy.linalg

        lim = np.clip(self.robot.q_limits, -math.pi, math.pi)
        qs = np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], (64, self.robot.n))
        B = np.diag(self.sim.damping * scale)
        rate = max(scipy.linalg.eigh(B, M, eigvals_only=True).max() for M in self.model.mass_matrix(qs))
        if self.sim.dt / self.sim.substeps * rate > 2.5:
            need = math.ceil(self.sim.dt * rate / 2.5)
            raise ValueError(
                f"damping {(self.sim.damping * scale).tolist()} is too stiff for integrator='rk4' at a substep of "
                f"{self.sim.dt / self.sim.substeps:g} s (h * lambda_max(M^-1 B) = {self.sim.dt / self.sim.substeps * rate:.3g} "
                f"> 2.5); use integrator='euler' (damping implicit) or substeps >= {need}"
            )

    @property
    def threads(self) -> dict[str, int]:
        """The thread count each batched kernel runs on now (``{"physics": 1, "observe": 2}``)."""
        return {name: c.threads for name, c in self.thread_choices.items()}

    # the simulation settings, read from the spec
    dt = property(lambda self: self.sim.dt, doc="Seconds a control step.")
    substeps = property(lambda self: self.sim.substeps, doc="Integrator steps a control step.")
    integrator = property(lambda self: self.sim.integrator, doc="``'euler'`` (semi-implicit) or ``'rk4'``.")
    damping = property(lambda self: self.sim.damping, doc="Viscous joint damping, ``(n,)``.")

    def advance(self, action) -> None:
        """Integrate one control step ``dt`` under ``action`` (in place); see the module docstring. ``action``
        must be real numbers (a complex or string array, or a bool, is an error, never converted)."""
        a = np.asarray(action)
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action must be real numbers; got an array of {a.dtype} ({str(action)[:80]})")
        shape = (self.num, self.m)
        if a.shape != shape:
            if not (self.num == 1 and a.shape == (self.m,)):
                raise ValueError(f"action must have shape {(self.m,) if self.num == 1 else shape}; got {a.shape}")
        if self.m == self.n:
            self.a[...] = a
        else:  # a passive joint's column stays 0: no torque
            self.a[:, self.actuated] = a.reshape(shape)
        sim = self.sim
        if self.draws is None:
            bad = self._physics(
                self.q, self.qd, self.a, self.tau_limits, self.qd_limits, self._damping, self.wrap, self.q_limits,
                sim.dt, sim.substeps, sim.method, self.control == "velocity", self.gravity_compensation,
                self.unstable, self.at_limit,
            )  # fmt: skip
        else:
            d = self.draws
            bad = self._physics(
                self.q, self.qd, self.a, self.tau_limits, d.scale, self.qd_limits, d.damping, d.friction, d.params,
                d.delay, d.pending, self.wrap, self.q_limits, sim.dt, sim.substeps, sim.method,
                self.control == "velocity", self.gravity_compensation, d.spec.inertial, self.unstable,
                self.at_limit, d.spec.obs_noise, d.noise, d.streams,
            )  # fmt: skip
        if bad:
            raise ValueError(f"action contains NaN or infinite entries ({bad})")
        self.t += sim.dt

    @property
    def clip_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` (n,) each: the bounds :meth:`within_limits` clips into (``-inf, inf`` for a wrapping
        joint)."""
        return self._clip_low, self._clip_high

    def within_limits(self, q):
        """``q`` with its non-wrapping joints clipped into their limits (for sampled starts and goals)."""
        return np.clip(q, self._clip_low, self._clip_high)

    def outside_limits(self, q) -> bool:
        """Whether a non-wrapping joint of ``q`` lies outside its limits (a start, a goal or a home refused)."""
        return bool(np.any((q < self._clip_low) | (q > self._clip_high)))

    def restart(self, i) -> None:
        """Arm ``i``'s (or the arms ``i``'s, an index array) clock, flags and last action back to zero (the state is
        the task's to sample)."""
        self.t[i] = 0.0
        self.unstable[i] = False
        self.at_limit[i] = False
        self.a[i] = 0.0
