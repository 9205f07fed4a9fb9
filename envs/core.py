"""The machinery every mr-gym environment shares.

A *task* (:class:`ArmTask`) holds a batch of ``B`` arms and everything about
them: the compiled model from :mod:`mr_gym.symbolic`, the joint state ``(B, n)``, the
integrator, action scaling, instability checks and the task's observations
and rewards. The single environment (:class:`ArmEnv`) is a task with
``B = 1``; the native vector environment (:class:`ArmVectorEnv`) is the same
task with ``B = num_envs``, so the two cannot drift apart: one piece of code
computes both, and the vector env equals ``num_envs`` single envs step for step.

Physics: torque control integrates the compiled forward dynamics
``qdd = M(q)^{-1} (tau - b qd - c(q, qd) - g(q))`` with viscous joint damping
``b``; the default integrator is semi-implicit Euler (velocity, then position),
MuJoCo's default, with ``substeps`` per control step: one dynamics evaluation
per substep, stable at the default step for every shipped robot because the
arms have no stiff elements and their joint damping is small against
``inertia / substep`` (checked in the tests by long random-action rollouts).
``integrator="rk4"`` is available for accuracy. These settings are a
:class:`~mr_gym.envs.sim.SimSpec` whose defaults come from the robot's own data. Joint speeds are limited to the
robot's ``qd_limits`` (a speed limiter, as real controllers have), which also
bounds the observations. Velocity control (``control="velocity"``) is
kinematic: ``q += qd dt`` with ``qd = action * qd_limits``.
"""

from __future__ import annotations

import importlib.util
import math
import os
from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.checks import check_count, check_flag, check_number
from mr_gym.symbolic.robots import Robot
from mr_gym.symbolic.threads import ThreadChoice, on_threads, thread_candidates, usable_cpus

from . import kernels
from .sim import SimSpec

__all__ = ["UNSTABLE", "ArmEnv", "ArmTask", "ArmVectorEnv", "resolve_robot"]


def resolve_robot(robot, robot_kwargs=None) -> Robot:
    """A :class:`~mr_gym.symbolic.robots.Robot` from itself, a shipped name (``"planar_2r"``, ``"planar_3r"``,
    ``"ur5"``, ``"panda"``, ``"ur10"``) or a URDF file (a path ending ``.urdf``), built with ``robot_kwargs``
    (e.g. ``{"gravity": (0, 0, -9.81)}`` for a table-top planar arm; ``{"tip_link": "tool0"}`` for a URDF)."""
    if isinstance(robot, Robot):
        return robot
    if isinstance(robot, str) and robot in robots.ROBOTS:
        return robots.ROBOTS[robot](**(robot_kwargs or {}))
    if isinstance(robot, (str, os.PathLike)) and str(robot).endswith(".urdf"):
        if not os.path.isfile(robot):
            raise ValueError(f"robot: no URDF file {str(robot)!r}")
        return robots.from_urdf(robot, **(robot_kwargs or {}))
    raise ValueError(f"robot must be a Robot, a URDF file or one of {sorted(robots.ROBOTS)}; got {robot!r}")


class ArmTask:
    """A batch of ``num`` arms and one task on them (subclasses define the task).

    The physics and the task's observations and rewards run in fused numba
    kernels (:mod:`mr_gym.envs.kernels`) writing into preallocated buffers.
    The simulation settings are one :class:`~mr_gym.envs.sim.SimSpec`
    (``sim=``, or its fields ``dt``, ``substeps``, ``integrator``, ``damping``
    one by one; unset fields come from the robot). Subclasses set ``layout``
    (an :class:`~mr_gym.envs.layout.ObsLayout`), ``single_observation_space``
    and ``info_keys``, and implement :meth:`_sample` and :meth:`_compute`.
    """

    name = "arm"
    #: names of the columns 1.. of ``out`` (column 0 is the reward, the last the success flag)
    info_keys: tuple = ()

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
        ctrl_cost: float = 1e-3,
        robot_kwargs: dict | None = None,
        threads: int | None = None,
    ):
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
        self.ctrl_cost = check_number("ctrl_cost", ctrl_cost)
        self.tau_limits = self.robot.tau_limits.copy()
        self.qd_limits = self.robot.qd_limits.copy()
        lim = self.robot.q_limits
        #: revolute joints with a full turn of range wrap into [-pi, pi); the others stop at their limits
        self.wrap = (np.linalg.norm(self.robot.Slist[:3], axis=0) > 0.5) & (lim[:, 1] - lim[:, 0] >= 2 * math.pi - 1e-9)
        self.q_limits = np.ascontiguousarray(lim, dtype=np.float64)
        # within_limits' bounds: a wrapping joint is not clipped (one np.clip a call, not np.where of two)
        self._clip_low = np.where(self.wrap, -np.inf, self.q_limits[:, 0])
        self._clip_high = np.where(self.wrap, np.inf, self.q_limits[:, 1])
        self.q = np.zeros((self.num, n))
        self.qd = np.zeros((self.num, n))
        self.t = np.zeros(self.num)  # time since reset, seconds
        self.unstable = np.zeros(self.num, bool)
        self.at_limit = np.zeros(self.num, bool)  # some joint at its position stop after the last step
        self.a = np.zeros((self.num, n))  # the last clipped action
        self.out = np.zeros((self.num, len(self.info_keys) + 2))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        if threads is not None:
            check_count("threads", threads, most=numba.config.NUMBA_NUM_THREADS)
        self.requested_threads = threads
        #: name -> the :class:`~mr_gym.symbolic.threads.ThreadChoice` running that batched kernel
        self.thread_choices: dict[str, ThreadChoice] = {}
        self._physics = self._thread_choice("physics", lambda parallel: kernels.physics_kernel(self.model, parallel))

    def _thread_choice(self, name: str, build) -> ThreadChoice:
        """The kernel ``build(parallel)`` on the threads asked for (``threads=``), else on whichever count its
        timings favour (:class:`~mr_gym.symbolic.threads.ThreadChoice`; batches under
        :data:`~mr_gym.envs.kernels.PARALLEL_MIN_BATCH` stay serial)."""
        if self.requested_threads is not None:
            counts = [self.requested_threads]
        elif self.num < kernels.PARALLEL_MIN_BATCH:
            counts = [1]
        else:
            counts = thread_candidates(usable_cpus())
        builds = {k: on_threads(build(True), k) if k > 1 else build(False) for k in counts}
        choice = self.thread_choices[name] = ThreadChoice(builds)
        return choice

    def _check_explicit_damping(self):
        """RK4 evaluates the damping explicitly: it is stable only while ``h * lambda_max(M^-1 B) < 2.78``. Past
        that the motion would be an artefact of the integrator (the speed limiter would hide the blow-up), so
        it is refused here; semi-implicit Euler treats damping implicitly and takes any."""
        import scipy.linalg

        lim = np.clip(self.robot.q_limits, -math.pi, math.pi)
        qs = np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], (64, self.robot.n))
        B = np.diag(self.sim.damping)
        rate = max(scipy.linalg.eigh(B, M, eigvals_only=True).max() for M in self.model.mass_matrix(qs))
        if self.sim.dt / self.sim.substeps * rate > 2.5:
            need = math.ceil(self.sim.dt * rate / 2.5)
            raise ValueError(
                f"damping {self.sim.damping.tolist()} is too stiff for integrator='rk4' at a substep of "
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

    # ----- what subclasses provide
    single_observation_space: gym.Space
    #: the ``reset(options=...)`` keys a task takes, each with its kind: ``"joints"`` (``(n,)``, non-wrapping
    #: joints within their limits), ``"speeds"`` (``(n,)``, within ``qd_limits``), ``"point"`` (a task-space
    #: point, ``(len(dims),)``, within the arm's reach)
    reset_options: dict = {}

    def _sample(self, i: int, rng: np.random.Generator, options: dict | None) -> None:
        raise NotImplementedError

    def _compute(self) -> None:
        """Fill ``self.obs`` and ``self.out`` (reward, info columns, success) from the state and ``self.a``."""
        raise NotImplementedError

    def render_targets(self, i: int) -> dict:
        """What the renderer draws beside arm ``i`` (``"target"`` point, ``"reference"`` configuration)."""
        return {}

    def _alloc_obs(self):
        self.obs = np.zeros((self.num, self.layout.size), np.float32)

    # ----- physics
    def advance(self, action) -> None:
        """Integrate one control step ``dt`` under ``action`` (in place); see the module docstring."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.a.shape:
            if not (self.num == 1 and a.shape == (self.n,)):
                raise ValueError(
                    f"action must have shape {(self.n,) if self.num == 1 else self.a.shape}; got {a.shape}"
                )
        self.a[...] = a
        sim = self.sim
        bad = self._physics(
            self.q, self.qd, self.a, self.tau_limits, self.qd_limits, self._damping, self.wrap, self.q_limits,
            sim.dt, sim.substeps, sim.method, self.control == "velocity", self.gravity_compensation, self.unstable,
            self.at_limit,
        )  # fmt: skip
        if bad:
            raise ValueError(f"action contains NaN or infinite entries ({bad})")
        self.t += sim.dt

    def checked_options(self, options) -> dict:
        """``reset`` options as float arrays, each checked (shape, finite, within limits or reach); an unknown
        key or a bad value is a ``ValueError`` that names it. Nothing is reset unless all of them pass."""
        if options is None:
            return {}
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict; got {type(options).__name__}")
        unknown = sorted(set(options) - set(self.reset_options))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; this task takes {sorted(self.reset_options)}")
        out = {}
        for key, value in options.items():
            kind = self.reset_options[key]
            shape = (len(self.dims),) if kind == "point" else (self.n,)
            try:
                a = np.array(value, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"options[{key!r}] must be numbers of shape {shape}; got {value!r}") from None
            if a.shape != shape:
                raise ValueError(f"options[{key!r}] must have shape {shape}; got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"options[{key!r}] contains NaN or infinite entries: {a.tolist()}")
            lim = self.q_limits
            if kind == "joints" and np.any(~self.wrap & ((a < lim[:, 0]) | (a > lim[:, 1]))):
                raise ValueError(f"options[{key!r}] = {a.tolist()} leaves the joint limits {lim.tolist()}")
            if kind == "speeds" and np.any(np.abs(a) > self.qd_limits):
                raise ValueError(f"options[{key!r}] = {a.tolist()} exceeds the speed limits {self.qd_limits.tolist()}")
            if kind == "point" and np.linalg.norm(a) > self.reach:
                raise ValueError(f"options[{key!r}] = {a.tolist()} is out of the arm's reach ({self.reach:.3g})")
            out[key] = a
        return out

    def within_limits(self, q):
        """``q`` with its non-wrapping joints clipped into their limits (for sampled starts and goals)."""
        return np.clip(q, self._clip_low, self._clip_high)

    # ----- the API the envs call
    def reset(self, idx, rngs, options=None) -> None:
        options = self.checked_options(options)
        for i in idx:
            self.t[i] = 0.0
            self.unstable[i] = False
            self.at_limit[i] = False
            self.a[i] = 0.0
            self._sample(i, rngs[i], options)
        self._compute()

    def step(self, action):
        """Advance, then ``(reward (B,), terminated (B,))``; the observations are in ``self.obs``."""
        self.advance(action)
        self._compute()
        return self.out[:, 0].copy(), self.unstable.copy()

    def observe(self):
        """The observations of every arm, copied."""
        return self.obs.copy()

    def info(self, i=None) -> dict:
        """The step's info: per arm ``i`` as Python scalars, or all as arrays."""
        if i is None:
            d = {k: self.out[:, c + 1].copy() for c, k in enumerate(self.info_keys)}
            d["is_success"] = self.out[:, -1] > 0.5
            if not self.wrap.all():
                d["at_limit"] = self.at_limit.copy()
            if self.unstable.any():
                d["reason"] = np.where(self.unstable, UNSTABLE, "")
            return d
        row = self.out[i]
        d = {k: float(row[c + 1]) for c, k in enumerate(self.info_keys)}
        d["is_success"] = bool(row[-1] > 0.5)
        if not self.wrap.all():
            d["at_limit"] = bool(self.at_limit[i])
        if self.unstable[i]:
            d["reason"] = UNSTABLE
        return d


UNSTABLE = "unstable: the integration left the finite numbers; the last finite state is kept"


def _check_render_mode(render_mode, modes):
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode must be one of {modes} or None; got {render_mode!r}")


def _render_modes() -> list[str]:
    """``"rgb_array"`` (Pillow, always installed), and ``"human"`` where matplotlib is there to show a window."""
    try:
        has_matplotlib = importlib.util.find_spec("matplotlib") is not None
    except (ImportError, ValueError):
        has_matplotlib = False
    return ["rgb_array", "human"] if has_matplotlib else ["rgb_array"]


class _Frames:
    """Frames of the arms of ``self.task``, drawn by one renderer made on first use (single and vector envs)."""

    _renderer = None

    def _frame(self, i: int):
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.task.robot)
        return self._renderer.draw(self.task.q[i], self.task.render_targets(i))


class ArmEnv(_Frames, gym.Env):
    """One arm (a task with ``B = 1``): the base of every registered single environment.

    ``render_mode="human"`` is offered only where matplotlib is installed (the ``notebooks`` or ``rl``
    extra), so a base install advertises only what it can do."""

    metadata = {"render_modes": _render_modes(), "render_fps": 50}
    task_class: type[ArmTask] = ArmTask

    def __init__(self, render_mode: str | None = None, **kwargs):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        self.task = self.task_class(num=1, **kwargs)
        self.render_mode = render_mode
        self.observation_space = self.task.single_observation_space
        self.action_space = self.task.action_space
        self.metadata = dict(self.metadata, render_fps=round(1 / self.task.dt))
        self._renderer = None

    def _obs(self):
        obs = self.task.observe()
        return {k: v[0] for k, v in obs.items()} if isinstance(obs, dict) else obs[0]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.task.reset([0], [self.np_random], options)
        if self.render_mode == "human":
            self.render()
        return self._obs(), self.task.info(0)

    def step(self, action):
        reward, terminated = self.task.step(action)
        if self.render_mode == "human":
            self.render()
        return self._obs(), float(reward[0]), bool(terminated[0]), False, self.task.info(0)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        frame = self._frame(0)
        if self.render_mode == "human":
            self._renderer.show(frame, fps=self.metadata["render_fps"])
            return None
        return frame

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # the renderer holds a window; the task pickles as its arrays and its robot
    def __getstate__(self):
        d = self.__dict__.copy()
        d["_renderer"] = None
        return d


def _autoreset_mode(mode) -> AutoresetMode:
    if isinstance(mode, AutoresetMode):
        return mode
    for m in AutoresetMode:
        if isinstance(mode, str) and mode.lower().replace("_", "") in (
            m.value.lower(),
            m.name.lower().replace("_", ""),
        ):
            return m
    raise ValueError(f"autoreset_mode must be one of {[m.name for m in AutoresetMode]}; got {mode!r}")


class ArmVectorEnv(_Frames, VectorEnv):
    """``num_envs`` arms stepped together by the compiled batch kernels.

    Speaks all three of Gymnasium's autoreset modes (``autoreset_mode=``, also through
    ``gymnasium.make_vec``): ``NEXT_STEP`` (the default: a sub-env that ended is reset by the
    next ``step``, which ignores its action), ``SAME_STEP`` (reset in the step that ends it; its
    last observation and info in ``info["final_obs"]`` / ``info["final_info"]``) and ``DISABLED``
    (the caller resets with ``reset(options={"reset_mask": mask})``). Equal, step for step, to
    ``num_envs`` single environments seeded ``seed, seed + 1, ...`` in a ``SyncVectorEnv`` of the
    same mode: the same task code runs both. ``render()`` draws every sub-env.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50, "autoreset_mode": AutoresetMode.NEXT_STEP}
    task_class: type[ArmTask] = ArmTask

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs,
    ):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.task = self.task_class(num=num_envs, **kwargs)
        self.num_envs = self.task.num
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode, render_fps=round(1 / self.task.dt))
        self.single_observation_space = self.task.single_observation_space
        self.single_action_space = self.task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._ended = np.zeros(self.num_envs, dtype=bool)  # sub-envs whose episode ended in the last step
        self._renderer = None

    def _reset_arms(self, idx, options=None):
        self.task.reset(idx, self._rngs, options)
        self._steps[idx] = 0
        self._ended[idx] = False

    def reset(self, *, seed=None, options=None):
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},); got {mask!r}")
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or a list of {self.num_envs} seeds; got {len(seeds)} seeds")
            for i in np.flatnonzero(mask):
                if seeds[i] is not None:
                    self._rngs[i] = seeding.np_random(int(seeds[i]))[0]
        self._reset_arms(np.flatnonzero(mask), options or None)
        return self.task.observe(), self._vector_info(self.task.info(), mask)

    def step(self, actions):
        mode = self.autoreset_mode
        if mode is AutoresetMode.DISABLED and self._ended.any():
            raise ValueError(
                f"sub-envs {np.flatnonzero(self._ended).tolist()} ended; with autoreset_mode DISABLED reset them "
                "with reset(options={'reset_mask': mask}) before stepping again"
            )
        restart = self._ended.copy() if mode is AutoresetMode.NEXT_STEP else None
        reward, terminated = self.task.step(actions)
        self._steps += 1
        truncated = np.zeros(self.num_envs, bool)
        if self.max_episode_steps is not None:
            truncated = (self._steps >= self.max_episode_steps) & ~terminated
        final = {}
        if restart is not None and restart.any():  # next step: these ignore the action and start afresh
            self._reset_arms(np.flatnonzero(restart))  # recomputes every observation; stepped ones are unchanged
            reward[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        ended = terminated | truncated
        if mode is AutoresetMode.SAME_STEP and ended.any():
            final = self._final(ended)
            self._reset_arms(np.flatnonzero(ended))
        else:
            self._ended = ended
        info = self._vector_info(self.task.info(), np.ones(self.num_envs, bool))
        info.update(final)
        return self.task.observe(), reward, terminated, truncated, info

    def _final(self, ended) -> dict:
        """``final_obs`` / ``final_info`` of the sub-envs that ended, in ``SyncVectorEnv``'s layout."""
        obs = self.task.observe()
        final_obs = np.empty(self.num_envs, dtype=object)
        for i in np.flatnonzero(ended):
            final_obs[i] = {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]
        return {
            "final_obs": final_obs,
            "_final_obs": ended.copy(),
            "final_info": self._vector_info(self.task.info(), ended),
            "_final_info": ended.copy(),
        }

    @staticmethod
    def _vector_info(info, mask) -> dict:
        """Gymnasium's vector info: each key's array beside a ``_key`` mask of the sub-envs it holds for."""
        out = {}
        for k, v in info.items():
            out[k] = v
            out[f"_{k}"] = mask & (v != "") if k == "reason" else mask.copy()
        return out

    def render(self):
        """One ``uint8`` frame a sub-env (a tuple, as ``SyncVectorEnv`` returns), with ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to make_vec")
            return None
        return tuple(self._frame(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        self._renderer = None
