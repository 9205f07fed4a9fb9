"""A stable-baselines3 ``VecEnv`` over mr-gym's native batched environments.

SB3 does not take Gymnasium vector envs, and its convention differs: an
episode that ends is reset in the same step, its last observation is handed
over in ``info["terminal_observation"]``, and ``info["TimeLimit.truncated"]``
marks time-outs (so off-policy algorithms bootstrap through them). This
adapter steps the same batched task the :class:`envs.ArmVectorEnv` does.

    from envs.sb3 import SB3VecEnv
    venv = SB3VecEnv("mr/Reach2R-v0", num_envs=16, seed=0)
    model = stable_baselines3.SAC("MlpPolicy", venv)
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """``num_envs`` arms of one registered env id, stepped together, in SB3's ``VecEnv`` interface."""

    def __init__(
        self, env_id: str, num_envs: int = 1, seed: int | None = None, max_episode_steps: int | None = None, **kwargs
    ):
        import envs  # noqa: F401 - registers the ids

        spec = gym.spec(env_id)
        venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
        self.venv = venv
        self.task = venv.task
        self.env_id = env_id
        self.max_episode_steps = max_episode_steps or spec.max_episode_steps
        self.render_mode = "rgb_array"  # before VecEnv.__init__, which reads it
        super().__init__(num_envs, venv.single_observation_space, venv.single_action_space)
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._rngs = [seeding.np_random(None if seed is None else seed + i)[0] for i in range(num_envs)]
        self._actions = None

    # ----- the VecEnv interface
    def reset(self):
        if self._seeds[0] is not None:
            self._rngs = [seeding.np_random(s)[0] for s in self._seeds]
        self._reset_seeds()
        self.task.reset(range(self.num_envs), self._rngs, self._options[0] or None)
        self._reset_options()
        self._steps[:] = 0
        self.reset_infos = [self.task.info(i) for i in range(self.num_envs)]
        return self.task.observe()

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        reward, terminated = self.task.step(self._actions)
        self._steps += 1
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        done = terminated | truncated
        infos = [self.task.info(i) for i in range(self.num_envs)]
        if done.any():
            idx = np.flatnonzero(done)
            last = self.task.observe()
            for i in idx:
                infos[i]["terminal_observation"] = (
                    {k: v[i] for k, v in last.items()} if isinstance(last, dict) else last[i]
                )
                infos[i]["TimeLimit.truncated"] = bool(truncated[i])
            self.task.reset(idx, self._rngs, None)
            self._steps[idx] = 0
        return self.task.observe(), reward.astype(np.float32), done, infos

    def close(self):
        self.venv.close()

    def get_images(self):
        return [self.venv.render()] + [None] * (self.num_envs - 1)

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.task, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.task, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        fn = getattr(self.task, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
