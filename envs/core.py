"""The machinery every mr-gym environment shares.

A *task* (:class:`ArmTask`) holds a batch of ``B`` arms and everything about
them: the compiled model from :mod:`symbolic`, the joint state ``(B, n)``, the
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
``integrator="rk4"`` is available for accuracy. Joint speeds are limited to the
robot's ``qd_limits`` (a speed limiter, as real controllers have), which also
bounds the observations. Velocity control (``control="velocity"``) is
kinematic: ``q += qd dt`` with ``qd = action * qd_limits``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from symbolic import compile_model, robots
from symbolic.robots import Robot

from . import kernels

__all__ = ["DEFAULTS", "ArmEnv", "ArmTask", "ArmVectorEnv", "resolve_robot"]

#: Per-robot physics defaults: control step, substeps, joint damping (N m s/rad).
DEFAULTS = {
    "planar_2r": dict(dt=0.02, substeps=2, damping=0.05),
    "planar_3r": dict(dt=0.02, substeps=2, damping=0.05),
    "ur5": dict(dt=0.02, substeps=2, damping=(1.0, 1.0, 1.0, 0.1, 0.1, 0.1)),
}


def resolve_robot(robot, robot_kwargs=None) -> Robot:
    """A :class:`~symbolic.robots.Robot` from itself or a shipped name (``"planar_2r"``, ``"planar_3r"``, ``"ur5"``),
    built with ``robot_kwargs`` (e.g. ``{"gravity": (0, 0, -9.81)}`` for a table-top planar arm)."""
    if isinstance(robot, Robot):
        return robot
    if robot in robots.ROBOTS:
        return robots.ROBOTS[robot](**(robot_kwargs or {}))
    raise ValueError(f"robot must be a Robot or one of {sorted(robots.ROBOTS)}; got {robot!r}")


def _defaults_for(robot: Robot) -> dict:
    for key, vals in DEFAULTS.items():
        if robot.name.startswith(key):
            return vals
    return dict(dt=0.02, substeps=4, damping=0.0)


class ArmTask:
    """A batch of ``num`` arms and one task on them (subclasses define the task).

    The physics and the task's observations and rewards run in fused numba
    kernels (:mod:`envs.kernels`) writing into preallocated buffers. Subclasses
    set ``single_observation_space``, ``info_keys`` and implement
    :meth:`_sample` and :meth:`_compute`.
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
        dt: float | None = None,
        substeps: int | None = None,
        integrator: str = "euler",
        damping=None,
        gravity_compensation: bool = False,
        ctrl_cost: float = 1e-3,
        robot_kwargs: dict | None = None,
    ):
        self.robot = resolve_robot(robot, robot_kwargs)
        self.model = compile_model(self.robot, progress=True)
        d = _defaults_for(self.robot)
        self.num = int(num)
        if self.num < 1:
            raise ValueError(f"num_envs must be at least 1; got {num!r}")
        if control not in ("torque", "velocity"):
            raise ValueError(f"control must be 'torque' or 'velocity'; got {control!r}")
        if integrator not in ("euler", "rk4"):
            raise ValueError(f"integrator must be 'euler' or 'rk4'; got {integrator!r}")
        self.control = control
        self.dt = float(d["dt"] if dt is None else dt)
        self.substeps = int(d["substeps"] if substeps is None else substeps)
        if not (self.dt > 0 and self.substeps >= 1):
            raise ValueError(f"dt must be positive and substeps at least 1; got dt={dt!r}, substeps={substeps!r}")
        self.integrator = integrator
        n = self.n = self.robot.n
        self.damping = np.broadcast_to(np.asarray(d["damping"] if damping is None else damping, float), (n,)).copy()
        self.gravity_compensation = bool(gravity_compensation)
        self.ctrl_cost = float(ctrl_cost)
        self.tau_limits = self.robot.tau_limits.copy()
        self.qd_limits = self.robot.qd_limits.copy()
        lim = self.robot.q_limits
        self.wrap = (np.linalg.norm(self.robot.Slist[:3], axis=0) > 0.5) & (lim[:, 1] - lim[:, 0] >= 2 * math.pi - 1e-9)
        self.q = np.zeros((self.num, n))
        self.qd = np.zeros((self.num, n))
        self.t = np.zeros(self.num)  # time since reset, seconds
        self.unstable = np.zeros(self.num, bool)
        self.a = np.zeros((self.num, n))  # the last clipped action
        self.out = np.zeros((self.num, len(self.info_keys) + 2))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self._physics = kernels.physics_kernel(self.model, parallel=self.num >= kernels.PARALLEL_MIN_BATCH)
        self._method = {"euler": 0, "rk4": 1}[integrator]

    # ----- what subclasses provide
    single_observation_space: gym.Space

    def _sample(self, i: int, rng: np.random.Generator, options: dict | None) -> None:
        raise NotImplementedError

    def _compute(self) -> None:
        """Fill ``self.obs`` and ``self.out`` (reward, info columns, success) from the state and ``self.a``."""
        raise NotImplementedError

    def _alloc_obs(self, dim):
        self.obs = np.zeros((self.num, dim), np.float32)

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
        bad = self._physics(
            self.q, self.qd, self.a, self.tau_limits, self.qd_limits, self.damping, self.wrap, self.dt,
            self.substeps, self._method, self.control == "velocity", self.gravity_compensation, self.unstable,
        )  # fmt: skip
        if bad:
            raise ValueError(f"action contains NaN or infinite entries ({bad})")
        self.t += self.dt

    # ----- the API the envs call
    def reset(self, idx, rngs, options=None) -> None:
        for i in idx:
            self.t[i] = 0.0
            self.unstable[i] = False
            self.a[i] = 0.0
            self._sample(i, rngs[i], options)
        self._compute()

    def step(self, action):
        """Advance, then ``(reward (B,), terminated (B,))``; the observations are in ``self.obs``."""
        self.advance(action)
        self._compute()
        return self.out[:, 0].copy(), self.unstable.copy()

    def observe(self):
        return self.obs.copy()

    def info(self, i=None) -> dict:
        """The step's info: per arm ``i`` as Python scalars, or all as arrays."""
        if i is None:
            d = {k: self.out[:, c + 1].copy() for c, k in enumerate(self.info_keys)}
            d["is_success"] = self.out[:, -1] > 0.5
            if self.unstable.any():
                d["reason"] = np.where(self.unstable, UNSTABLE, "")
            return d
        row = self.out[i]
        d = {k: float(row[c + 1]) for c, k in enumerate(self.info_keys)}
        d["is_success"] = bool(row[-1] > 0.5)
        if self.unstable[i]:
            d["reason"] = UNSTABLE
        return d

    def ee_position(self):
        """End-effector positions ``(B, 3)`` from the compiled forward kinematics."""
        return self.model.fk(self.q)[:, :3, 3]


UNSTABLE = "unstable: the integration left the finite numbers; the last finite state is kept"


class ArmEnv(gym.Env):
    """One arm (a task with ``B = 1``): the base of every registered single environment."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}
    task_class: type[ArmTask] = ArmTask

    def __init__(self, render_mode: str | None = None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None; got {render_mode!r}")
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
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.task.robot)
        frame = self._renderer.draw(self.task.q[0], self.task.render_targets(0))
        if self.render_mode == "human":
            self._renderer.show(frame, fps=self.metadata["render_fps"])
            return None
        return frame

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # the compiled model does not pickle as closures would; the task pickles as its arguments
    def __getstate__(self):
        d = self.__dict__.copy()
        d["_renderer"] = None
        return d


class ArmVectorEnv(VectorEnv):
    """``num_envs`` arms stepped together by the compiled batch kernels (next-step autoreset).

    Equal, step for step, to ``num_envs`` single environments seeded ``seed, seed + 1, ...``
    in a ``SyncVectorEnv``: the same task code runs both.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50, "autoreset_mode": AutoresetMode.NEXT_STEP}
    task_class: type[ArmTask] = ArmTask

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None, **kwargs
    ):
        self.task = self.task_class(num=num_envs, **kwargs)
        self.num_envs = self.task.num
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.single_observation_space = self.task.single_observation_space
        self.single_action_space = self.task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._renderer = None

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            seeds = seed if isinstance(seed, (list, tuple)) else [seed + i for i in range(self.num_envs)]
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self.task.reset(range(self.num_envs), self._rngs, options)
        self._steps[:] = 0
        self._autoreset[:] = False
        return self.task.observe(), self._vector_info(self.task.info())

    def step(self, actions):
        was_done = self._autoreset.copy()
        reward, terminated = self.task.step(actions)
        self._steps += 1
        truncated = np.zeros(self.num_envs, bool)
        if self.max_episode_steps is not None:
            truncated = (self._steps >= self.max_episode_steps) & ~terminated
        if was_done.any():  # next-step autoreset: these ignore the action and start afresh
            idx = np.flatnonzero(was_done)
            self.task.reset(idx, self._rngs, None)  # recomputes every observation; stepped ones are unchanged
            self._steps[idx] = 0
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
        self._autoreset = terminated | truncated
        return self.task.observe(), reward, terminated, truncated, self._vector_info(self.task.info())

    def _vector_info(self, info):
        out = {}
        for k, v in info.items():
            out[k] = v
            out[f"_{k}"] = np.ones(self.num_envs, bool) if k != "reason" else v != ""
        return out

    def render(self):
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.task.robot)
        return self._renderer.draw(self.task.q[0], self.task.render_targets(0))

    def close_extras(self, **kwargs):
        self._renderer = None
