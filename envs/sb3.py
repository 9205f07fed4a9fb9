"""A stable-baselines3 ``VecEnv`` over mr-gym's native batched environments.

SB3 does not take Gymnasium vector envs, and its convention differs: an
episode that ends is reset in the same step, its last observation is handed
over in ``info["terminal_observation"]``, and ``info["TimeLimit.truncated"]``
marks time-outs (so off-policy algorithms bootstrap through them). That is
Gymnasium's ``SAME_STEP`` autoreset, which the native vector env speaks: this
adapter is a thin translation of its ``final_obs`` / ``final_info`` into SB3's
per-env info dicts, through SB3's public ``VecEnv`` API only.

    from mr_gym.envs.sb3 import SB3VecEnv
    venv = SB3VecEnv("mr/Reach2R-v0", num_envs=16, seed=0)
    model = stable_baselines3.SAC("MlpPolicy", venv)
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

__all__ = ["SB3VecEnv", "per_env_infos"]


def per_env_infos(info: dict, n: int) -> list[dict]:
    """The ``n`` sub-envs' dicts of a Gymnasium vector info: each holds the keys whose ``_key`` mask holds for it (a
    nested dict, such as ``parameters``, split the same way), a 1-D array's entries as Python scalars, a row of a
    wider array as that row. One pass a key, not one a key and sub-env: SB3 asks for these dicts every step, and at
    256 arms splitting them one sub-env at a time took 7-15 ms a step, against 0.2-1 ms for the physics
    (``python -m benchmarks.sb3_adapter``)."""
    out = [{} for _ in range(n)]
    for k, v in info.items():
        if k.startswith("_") or k in ("final_obs", "final_info"):
            continue
        mask = info.get(f"_{k}")
        rows = range(n) if mask is None else np.flatnonzero(mask).tolist()
        if isinstance(v, dict):
            values = per_env_infos(v, n)
        elif isinstance(v, np.ndarray) and v.dtype != object:
            values = v.tolist() if v.ndim == 1 else list(v)  # Python scalars (as .item() gives), or rows
        else:
            values = {i: v[i].item() if isinstance(v[i], np.generic) else v[i] for i in rows}
        for i in rows:
            out[i][k] = values[i]
    return out


class SB3VecEnv(VecEnv):
    """``num_envs`` arms of one registered env id, stepped together, in SB3's ``VecEnv`` interface."""

    def __init__(
        self, env_id: str, num_envs: int = 1, seed: int | None = None, max_episode_steps: int | None = None, **kwargs
    ):
        import mr_gym  # noqa: F401 - registers the ids

        spec = gym.spec(env_id)
        self.venv = gym.make_vec(
            env_id,
            num_envs=num_envs,
            vectorization_mode="vector_entry_point",
            autoreset_mode=AutoresetMode.SAME_STEP,
            max_episode_steps=max_episode_steps or spec.max_episode_steps,
            render_mode="rgb_array",
            **kwargs,
        )
        self.env_id = env_id
        self.render_mode = "rgb_array"  # before VecEnv.__init__, which reads it
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._next_seed = seed  # what the next reset seeds the sub-envs with (SB3's seed())
        self._next_options = None  # and the options it passes (SB3's set_options())
        self._actions = None

    # ----- seeding and options: SB3's public methods, applied at the next reset
    def seed(self, seed: int | None = None):
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._next_seed = seed
        return [seed + i for i in range(self.num_envs)]

    def set_options(self, options=None):
        if isinstance(options, (list, tuple)):
            if any(o != options[0] for o in options):
                raise ValueError("the batched env resets every sub-env with the same options; got different ones")
            options = options[0] if options else None
        self._next_options = dict(options) if options else None

    # ----- the VecEnv interface
    def reset(self):
        obs, info = self.venv.reset(seed=self._next_seed, options=self._next_options)
        self._next_seed = self._next_options = None
        self.reset_infos = per_env_infos(info, self.num_envs)
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        done = terminated | truncated
        infos = per_env_infos(info, self.num_envs)
        ended = np.flatnonzero(done)
        final = per_env_infos(info["final_info"], self.num_envs) if len(ended) else None
        for i in ended:
            self.reset_infos[i] = infos[i]  # the new episode's (its draws, if randomized), as DummyVecEnv keeps it
            infos[i] = final[i]  # the info of the step that ended it
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), done, infos

    def close(self):
        self.venv.close()

    def get_images(self):
        return list(self.venv.render())

    def _target(self, attr_name):
        """An attribute of the vector env, else of the task it steps (``compute_reward``), else of the task's
        physics (``dt``, ``robot``, ...)."""
        for owner in (self.venv, self.venv.task, self.venv.task.physics):
            if hasattr(owner, attr_name):
                return getattr(owner, attr_name)
        raise AttributeError(f"neither the vector env, its task nor its physics has {attr_name!r}")

    def get_attr(self, attr_name, indices=None):
        return [self._target(attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv.task, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        fn = self._target(method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
