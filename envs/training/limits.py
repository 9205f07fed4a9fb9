"""The hyperparameters ``mr-gym train`` takes, each with its type and range, and the limits of a run's counts and
of the memory its rollout or replay buffer takes: a value outside them is a :class:`RunError` naming it, before
anything is built or written (docs/training.md lists them).

A count is a whole number (an integral float such as ``1e6`` is taken as the int); a rate is a finite real
number in its range; ``learning_rate`` and ``clip_range`` may also be ``lin_<initial>`` (a linear schedule), SAC's
``ent_coef`` ``auto`` or ``auto_<initial>``, the initial value in the same range. Buffer memory (:func:`check_buffer_memory`) is SB3's layout: a PPO rollout holds
``n_steps * n_envs`` rows of observation, action and six float32 scalars; a replay buffer ``buffer_size`` rows
of observation, next observation, action and three float32 scalars (two int64 episode indices more with HER).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .errors import RunError

__all__ = [
    "EPISODES",
    "HYPERPARAMETERS",
    "MEMORY_LIMIT",
    "POLICY_KWARGS",
    "RUN_LIMITS",
    "UNSET",
    "Param",
    "buffer_bytes",
    "check_buffer_memory",
    "check_hyperparams",
    "check_run_count",
    "check_together",
    "pop_policy_kwargs",
    "real_number",
    "whole_number",
]

OFF_POLICY = frozenset({"sac", "td3"})
#: PPO and PPO on the average reward (``ar-eapo``: :mod:`.average_reward`), which takes PPO's settings and its own
PPO_LIKE = frozenset({"ppo", "ar-eapo"})
ALL = OFF_POLICY | PPO_LIKE
#: SB3's own algorithms (gSDE is theirs: ``ar-eapo``'s squashed Gaussian takes none)
SB3_ALGOS = frozenset({"sac", "td3", "ppo"})

#: the most episodes one evaluation or learning-curve point runs (all at once, in one vector env)
EPISODES = 100_000

#: ``flag: (least, most)`` of a run's counts
RUN_LIMITS = {
    "--timesteps": (1, 10**10),
    "--n-envs": (1, 65_536),
    "--seed": (0, 2**32 - 1),  # NumPy's seed range
    "--eval-episodes": (1, EPISODES),
    "--curve-episodes": (1, EPISODES),
    "--episodes": (1, EPISODES),
    "--curve-points": (1, 10_000),
    "--threads": (1, 1024),
}

#: the most bytes a rollout or replay buffer may take: half the physical memory, at most 16 GiB
MEMORY_LIMIT = min(16 * 2**30, os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2)


def whole_number(value):
    """``value`` as an int if it is a whole number (an integral finite float included), else ``None``."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    return None


def real_number(x) -> bool:
    """Whether ``x`` is a finite real number (an int or a float, not a bool); an int too large for a float is
    one (it compares, it does not overflow)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and -math.inf < x < math.inf


def check_run_count(flag: str, value) -> int:
    """A count of :data:`RUN_LIMITS` as an int within its range; else a :class:`RunError` naming ``flag``."""
    least, most = RUN_LIMITS[flag]
    n = value if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)) else None
    if n is None or not least <= n <= most:
        raise RunError(f"{flag} must be a whole number from {least:,} to {most:,}; got {value!r}")
    return int(n)


@dataclass(frozen=True)
class Param:
    """One hyperparameter: ``kind`` is ``count`` (a whole number), ``rate`` (a finite number), ``flag``,
    ``choice`` or ``net_arch``; ``low``/``high`` its range (``open_low``: ``low`` itself excluded); ``also``
    values allowed beside the range (``-1``: as many as collected; ``"auto"``); ``prefix`` a string form
    ``PREFIX<number in range>`` (``lin_``: a linear schedule; ``auto_``: learned from an initial value);
    ``algos`` the algorithms that take it, ``needs`` what it is for where an algorithm does not take it;
    ``networks`` the networks a ``net_arch`` table names (``pi`` and ``vf``, or ``pi`` and ``qf``)."""

    kind: str
    low: float = 0.0
    high: float = 1.0
    open_low: bool = False
    also: tuple = ()
    prefix: str = ""
    algos: frozenset = ALL
    needs: str = ""
    networks: tuple = ()

    def describe(self) -> str:
        """What the parameter takes, in words."""
        if self.kind == "flag":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(self.also)
        if self.kind == "net_arch":
            return (
                f"a list of 1 to 8 layer widths from 1 to 4096, or a table of such lists: {' and '.join(self.networks)}"
            )
        if self.kind == "count":
            text = f"a whole number from {self.low:,} to {self.high:,}"
        else:
            text = f"a finite number in {'(' if self.open_low else '['}{self.low:g}, {self.high:g}]"
        text += "".join(f" or {a}" for a in self.also)
        return text + (f" or {self.prefix}<number in that range>" if self.prefix else "")

    def check(self, name: str, value):
        """``value`` as it is kept (a count as an int, a rate as a float); else a :class:`RunError`."""
        out = self._value(value)
        if out is None:
            raise RunError(f"--hp {name} takes {self.describe()}; got {value!r}")
        return out

    def _in_range(self, x) -> bool:
        return (x > self.low if self.open_low else x >= self.low) and x <= self.high

    def _value(self, value):
        """The kept value, or ``None`` if ``value`` is not one this parameter takes."""
        if isinstance(value, str):
            if value in self.also:
                return value
            if self.prefix and value.startswith(self.prefix):
                return value if self._value(_number(value[len(self.prefix) :])) is not None else None
            return None
        if self.kind == "flag":
            return value if isinstance(value, bool) else None
        if self.kind == "net_arch":
            return _net_arch(value, self.networks)
        if self.kind == "count":
            n = whole_number(value)
            return n if n is not None and (n in self.also or self._in_range(n)) else None
        if self.kind != "rate" or isinstance(value, bool) or not isinstance(value, (int, float)):
            return None
        x = float(value) if abs(value) < 1e308 else math.inf
        return x if math.isfinite(x) and self._in_range(x) else None


def _number(text: str):
    """``text`` as a float, or ``None``."""
    try:
        return float(text)
    except ValueError:
        return None


def _layers(value):
    ok = isinstance(value, list) and 1 <= len(value) <= 8 and all(whole_number(w) is not None for w in value)
    return [int(w) for w in value] if ok and all(1 <= w <= 4096 for w in value) else None


def _net_arch(value, networks: tuple):
    """A list of layer widths, or a table of them, one for each of ``networks``."""
    if isinstance(value, dict):
        if set(value) != set(networks):
            return None
        out = {k: _layers(v) for k, v in value.items()}
        return None if None in out.values() else out
    return _layers(value)


_HER = "hindsight experience replay (her = true), which needs an off-policy algorithm (sac, td3)"
_NOISE = "action noise, which needs an off-policy algorithm (sac, td3)"

#: the hyperparameters that are the policy's keywords (SB3's ``policy_kwargs``), not the algorithm's
POLICY_KWARGS = ("net_arch", "log_std_init", "state_dependent_std")

#: every hyperparameter ``mr-gym train`` takes; the SB3 constructor keyword of the same name unless
#: one of :data:`POLICY_KWARGS`, ``her``, ``n_sampled_goal``, ``goal_selection_strategy`` or ``action_noise_std``
#: (translated by :meth:`~.algorithms.Algorithm.build`). ``log_std_init`` is the Gaussian policy's initial log
#: standard deviation (SB3's default 0: a standard deviation of 1, the whole action range); ``state_dependent_std``
#: makes ar-eapo's spread a head of the policy network (:class:`~.average_reward.SquashedGaussianPolicy`)
HYPERPARAMETERS = {
    "learning_rate": Param("rate", 0.0, 1.0, open_low=True, prefix="lin_"),
    "gamma": Param("rate", 0.0, 1.0),
    "batch_size": Param("count", 2, 1_000_000),
    "net_arch": Param("net_arch", networks=("pi", "qf")),
    "log_std_init": Param("rate", -10.0, 2.0, algos=PPO_LIKE),
    "use_sde": Param("flag", algos=SB3_ALGOS),
    "sde_sample_freq": Param("count", 1, 1_000_000, also=(-1,), algos=SB3_ALGOS),
    "buffer_size": Param("count", 1, 10**9, algos=OFF_POLICY),
    "learning_starts": Param("count", 0, 10**10, algos=OFF_POLICY),
    "tau": Param("rate", 0.0, 1.0, open_low=True, algos=OFF_POLICY),
    "train_freq": Param("count", 1, 1_000_000, algos=OFF_POLICY),
    "gradient_steps": Param("count", 1, 1000, also=(-1,), algos=OFF_POLICY),
    "her": Param("flag", algos=OFF_POLICY, needs=_HER),
    "n_sampled_goal": Param("count", 1, 100, algos=OFF_POLICY, needs=_HER),
    "goal_selection_strategy": Param("choice", also=("future", "final", "episode"), algos=OFF_POLICY, needs=_HER),
    "action_noise_std": Param("rate", 0.0, 10.0, algos=OFF_POLICY, needs=_NOISE),
    "ent_coef": Param("rate", 0.0, 10.0, also=("auto",), prefix="auto_", algos=frozenset({"sac"}) | PPO_LIKE),
    "target_update_interval": Param("count", 1, 1_000_000, algos=frozenset({"sac"})),
    "target_entropy": Param("rate", -1e6, 1e6, also=("auto",), algos=frozenset({"sac"})),
    "use_sde_at_warmup": Param("flag", algos=frozenset({"sac"})),
    "policy_delay": Param("count", 1, 1000, algos=frozenset({"td3"})),
    "target_policy_noise": Param("rate", 0.0, 10.0, algos=frozenset({"td3"})),
    "target_noise_clip": Param("rate", 0.0, 10.0, algos=frozenset({"td3"})),
    "n_steps": Param("count", 1, 10**7, algos=PPO_LIKE),
    "n_epochs": Param("count", 1, 1000, algos=PPO_LIKE),
    "gae_lambda": Param("rate", 0.0, 1.0, algos=PPO_LIKE),
    "clip_range": Param("rate", 0.0, 10.0, open_low=True, prefix="lin_", algos=PPO_LIKE),
    "clip_range_vf": Param("rate", 0.0, 10.0, open_low=True, algos=PPO_LIKE),
    "normalize_advantage": Param("flag", algos=PPO_LIKE),
    "vf_coef": Param("rate", 0.0, 10.0, algos=PPO_LIKE),
    "max_grad_norm": Param("rate", 0.0, 1e6, open_low=True, algos=PPO_LIKE),
    "target_kl": Param("rate", 0.0, 10.0, open_low=True, algos=PPO_LIKE),
    "entropy_weight": Param("rate", 0.0, 100.0, algos=frozenset({"ar-eapo"})),
    "e_lambda": Param("rate", 0.0, 1.0, algos=frozenset({"ar-eapo"})),
    "rho_step": Param("rate", 0.0, 1.0, open_low=True, algos=frozenset({"ar-eapo"})),
    "state_dependent_std": Param("flag", algos=frozenset({"ar-eapo"})),
}

#: what a hyperparameter is in a run whose config.json lacks it (written before it existed), where the table
#: now sets it otherwise: the command that rebuilds such a run names it
UNSET = {"state_dependent_std": False}

#: hyperparameters that mean something only with another one set
_REQUIRES = {"n_sampled_goal": "her", "goal_selection_strategy": "her", "sde_sample_freq": "use_sde",
             "use_sde_at_warmup": "use_sde"}  # fmt: skip


#: where an algorithm takes a hyperparameter in another form (PPO's entropy coefficient is not learned; its
#: networks are the policy and the value function, not Q-functions)
_NARROWER = {
    **{(a, "ent_coef"): Param("rate", 0.0, 10.0, algos=PPO_LIKE) for a in PPO_LIKE},
    **{(a, "net_arch"): Param("net_arch", networks=("pi", "vf")) for a in PPO_LIKE},
}


def pop_policy_kwargs(hp: dict) -> dict:
    """The :data:`POLICY_KWARGS` of checked hyperparameters ``hp``, taken out of it (SB3's ``policy_kwargs``)."""
    return {k: hp.pop(k) for k in POLICY_KWARGS if k in hp}


def check_hyperparams(algo: str, hyperparams) -> dict:
    """``hyperparams`` (a dict) checked against :data:`HYPERPARAMETERS` for ``algo``: every key known to it and
    every value in its range; returns them as kept (counts as ints, rates as floats)."""
    if not isinstance(hyperparams, dict):
        raise RunError(f"hyperparameters must be a table of name = value; got {hyperparams!r}")
    out = {}
    for name, value in hyperparams.items():
        param = HYPERPARAMETERS.get(name)
        if name in ("n_envs", "timesteps"):
            raise RunError(f"{name} is not a hyperparameter; pass --{name.replace('_', '-')}")
        if param is None:
            takes = ", ".join(k for k, p in HYPERPARAMETERS.items() if algo in p.algos)
            raise RunError(f"{algo} takes no hyperparameter {name!r}; it takes {takes}")
        if algo not in param.algos:
            why = f"it is for {param.needs}" if param.needs else f"it is {'/'.join(sorted(param.algos))}'s"
            raise RunError(f"{algo} takes no hyperparameter {name!r}: {why}")
        out[name] = _NARROWER.get((algo, name), param).check(name, value)
    for name, flag in _REQUIRES.items():
        if name in out and not out.get(flag, False):
            raise RunError(f"--hp {name} needs --hp {flag}=true")
    return out


def check_together(algo: str, hyperparams: dict, n_envs: int, episode_steps: int | None):
    """What a run's checked values must satisfy together: a PPO rollout of at least two samples
    (``n_steps * n_envs``), and with HER a ``learning_starts`` of at least one episode (``episode_steps``:
    relabelling samples only finished episodes)."""
    if algo in PPO_LIKE and hyperparams.get("n_steps", 2048) * n_envs < 2:
        raise RunError("PPO needs a rollout of at least 2 samples; raise --hp n_steps or --n-envs")
    starts = hyperparams.get("learning_starts", 100)
    if hyperparams.get("her") and episode_steps and starts < episode_steps:
        raise RunError(
            f"--hp learning_starts must be at least one episode ({episode_steps} steps) with her = true: "
            f"hindsight relabelling samples only finished episodes; got {starts}"
        )


def _row_bytes(space) -> int:
    """The bytes one sample of a Gymnasium space takes in an SB3 buffer (a ``Dict`` space: its parts')."""
    spaces = getattr(space, "spaces", None)
    if isinstance(spaces, dict):
        return sum(_row_bytes(s) for s in spaces.values())
    return int(np.prod(space.shape, dtype=np.int64)) * np.dtype(space.dtype or np.float32).itemsize


def buffer_bytes(off_policy: bool, hyperparams: dict, n_envs: int, observation_space, action_space) -> int:
    """The bytes of the rollout buffer (on-policy: ``n_steps * n_envs`` rows) or the replay buffer (off-policy:
    ``buffer_size`` rows) SB3 allocates for these hyperparameters and spaces."""
    obs, act = _row_bytes(observation_space), _row_bytes(action_space)
    if off_policy:
        rows = max(int(hyperparams.get("buffer_size", 1_000_000)) // n_envs, 1) * n_envs
        return rows * (2 * obs + act + 3 * 4 + (16 if hyperparams.get("her") else 0))
    return int(hyperparams.get("n_steps", 2048)) * n_envs * (obs + act + 6 * 4)


def check_buffer_memory(off_policy: bool, hyperparams: dict, n_envs: int, observation_space, action_space):
    """A :class:`RunError` when :func:`buffer_bytes` exceeds :data:`MEMORY_LIMIT`, naming the counts to lower."""
    need = buffer_bytes(off_policy, hyperparams, n_envs, observation_space, action_space)
    if need > MEMORY_LIMIT:
        what = "--hp buffer_size" if off_policy else "--hp n_steps or --n-envs (n_steps * n_envs rows)"
        raise RunError(
            f"the {'replay' if off_policy else 'rollout'} buffer would take {need / 2**30:,.1f} GiB, over the "
            f"limit of {MEMORY_LIMIT / 2**30:.1f} GiB (half the memory, at most 16 GiB); lower {what}"
        )
