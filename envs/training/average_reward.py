"""Average-reward PPO with an entropy advantage: the objective of AR-EAPO (Kim et al., arXiv 2409.08938 and
2505.07516), the AI Olympics' winning swing-up learner for the Acrobot and the Pendubot, on stable-baselines3's PPO.

A continuing task's return is the long-run **average reward** ``rho``, not a discounted sum: every reward has
the running average subtracted (``r - rho``), the discount is 1, and GAE(lambda) gives the differential
advantages. Beside the reward runs a second stream, the policy's own **entropy** (``entropy_weight (-log pi(a|s))`` each
step, averaged and differenced the same way), with its own critic: its advantage is added to the reward's, so the
policy is pushed toward states where it can stay uncertain (maximum-entropy RL's objective, estimated on-policy).
Each stream's average moves by the mean of its advantages at a step size ``rho_step`` normalised by a trace
(``trace += rho_step (1 - trace)``, the step ``rho_step / trace``: an unbiased running mean from the first
rollout). The averages are driven by the advantages, as AR-EAPO's are (``use_advantage``), not by the rewards.

As the competition's code has it (``double_pendulum/controller/AR_EAPO/ar_eapo.py``, read for reference): the
policy a squashed Gaussian (:class:`SquashedGaussianPolicy`), with three differences: its spread is a parameter
of its own by default, not a head of the policy network (state independent, as SB3's; ``state_dependent_std=True``
in ``policy_kwargs`` makes it theirs, a linear head on the policy network's last layer); the entropy critic is a network of
its own, as the value network is built (their option ``use_shared_entropy_net = False``), trained on its own
after PPO's epochs; and a time-limit truncation bootstraps the reward stream only (SB3's ``gamma V(s_T)``), not
the entropy stream.

    from mr_gym.envs.training.average_reward import AverageRewardPPO
    model = AverageRewardPPO("MlpPolicy", venv, policy_kwargs=AR_EAPO_POLICY)
    model.learn(50_000_000)
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.utils import obs_as_tensor
from torch import nn

from .errors import RunError

__all__ = [
    "AR_EAPO",
    "AR_EAPO_POLICY",
    "LOG_STD_RANGE",
    "AverageRewardPPO",
    "SquashedGaussianPolicy",
    "gae",
    "moving_average_step",
]

#: AR-EAPO's PPO settings for the Pendubot (``examples/reinforcement_learning/AR_EAPO/config.yaml`` of
#: dfki-ric-underactuated-lab/double_pendulum; 64 envs, 50 M steps there)
AR_EAPO = {"learning_rate": 5e-4, "n_steps": 128, "batch_size": 1024, "n_epochs": 6, "gamma": 1.0,
           "gae_lambda": 0.8, "clip_range": 0.05, "vf_coef": 0.25, "max_grad_norm": 10.0}  # fmt: skip
#: and its networks (ReLU: :class:`SquashedGaussianPolicy`'s default): the policy [256, 256], the critics
#: [512, 512], the initial spread exp(-1). ``mr-gym train --algo ar-eapo`` takes both from ``hyperparams.toml``.
AR_EAPO_POLICY = {"net_arch": {"pi": [256, 256], "vf": [512, 512]}, "log_std_init": -1.0}
#: the range a state-dependent log standard deviation is clamped to (SAC's, in SB3)
LOG_STD_RANGE = (-20.0, 2.0)


def gae(rewards, values, last_values, episode_starts, last_dones, gamma: float, lam: float) -> np.ndarray:
    """GAE(lambda) advantages (Schulman et al. 2016) of a rollout ``(steps, envs)``: ``delta_t = r_t + gamma
    V_{t+1} - V_t`` summed back with weights ``(gamma lambda)^k``, cut where an episode starts (``episode_starts``
    of the next step; ``last_dones`` after the last). ``last_values``: ``V`` of the observation after the last
    step."""
    steps = rewards.shape[0]
    adv = np.zeros_like(rewards)
    running = np.zeros_like(rewards[0])
    for t in reversed(range(steps)):
        if t == steps - 1:
            going_on, next_values = 1.0 - last_dones.astype(rewards.dtype), last_values
        else:
            going_on, next_values = 1.0 - episode_starts[t + 1], values[t + 1]
        delta = rewards[t] + gamma * next_values * going_on - values[t]
        running = delta + gamma * lam * going_on * running
        adv[t] = running
    return adv


def moving_average_step(rho: float, trace: float, step: float, mean_advantage: float) -> tuple[float, float]:
    """One update of a stream's average: ``trace += step (1 - trace)``, then ``rho += (step / trace) mean(A)``
    (``mean_advantage``: the mean differential advantage of the rollout, computed with the old ``rho``).
    Returns ``(rho, trace)``."""
    trace = trace + step * (1.0 - trace)
    return rho + step / trace * mean_advantage, trace


class SquashedGaussianPolicy(ActorCriticPolicy):
    """SB3's actor-critic with a **squashed** Gaussian: the action is ``tanh(u)``, ``u`` Gaussian, and
    ``log pi(a|s)`` carries the squash's ``-sum log(1 - a^2)``. With an entropy reward the squash is needed: the
    entropy of a Gaussian that the env clips into [-1, 1] grows without end as its spread does, at no cost in the
    env (the actions pile up at the limits), so a learner paid for entropy would widen it without end; a squashed
    Gaussian's entropy is at most ``log 2`` an action dimension. ``MlpPolicy`` of :class:`AverageRewardPPO`; ReLU
    unless ``activation_fn`` is given, as AR-EAPO's networks. ``state_dependent_std``: the log standard deviation
    a linear head of the policy network (clamped to :data:`LOG_STD_RANGE`), as AR-EAPO's, instead of one
    parameter."""

    def __init__(self, *args, state_dependent_std: bool = False, **kwargs):
        kwargs.setdefault("activation_fn", nn.ReLU)  # AR-EAPO's (SB3's default is tanh)
        self.state_dependent_std = bool(state_dependent_std)
        super().__init__(*args, **kwargs)
        self._squash_output = True  # actions are in [-1, 1] already: SB3 unscales them, never clips

    def _build(self, lr_schedule) -> None:
        self.action_dist = SquashedDiagGaussianDistribution(get_action_dim(self.action_space))
        super()._build(lr_schedule)  # a DiagGaussian's mean head and log_std, which the squashed one takes
        if self.state_dependent_std:
            # the spread a head of the policy network, as AR-EAPO's: it starts at exp(log_std_init) everywhere
            # (weights 0) and can then narrow where precision pays (the catch at the top) and stay wide elsewhere
            self.log_std_net = nn.Linear(self.mlp_extractor.latent_dim_pi, get_action_dim(self.action_space))
            nn.init.zeros_(self.log_std_net.weight)
            nn.init.constant_(self.log_std_net.bias, self.log_std_init)
            del self.log_std  # SB3's parameter, unused (and PPO logs train/std from it only if it is there)
            self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    #: set by :class:`AverageRewardPPO`: its buffer keeps the Gaussian samples ``u``, and :meth:`evaluate_actions`
    #: takes them (SB3's contract, the squashed actions, where it is not set)
    evaluates_gaussian_samples = False

    def forward(self, obs: th.Tensor, deterministic: bool = False):
        """SB3's, with ``log pi`` of the Gaussian sample ``u`` itself, kept in :attr:`gaussian_actions`. SB3
        recovers ``u`` from the squashed action as ``atanh(a)``, which float32 caps at 8.3 (``tanh`` is 1 past
        it): a policy whose mean ran past that had every saturated action read as ``u = 8.3``, its
        ``log pi`` thousands below the truth, its entropy reward as large the other way, and an update's
        gradient on it pushing the mean further out without bound, until an update overflowed."""
        actions, values, _ = super().forward(obs, deterministic)
        dist = self.action_dist  # the distribution super() just sampled from, holding its sample
        self.gaussian_actions = dist.gaussian_actions.detach().reshape(actions.shape)
        return actions, values, dist.log_prob(actions, dist.gaussian_actions)

    def evaluate_actions(self, obs: th.Tensor, actions: th.Tensor):
        """SB3's, but with :attr:`evaluates_gaussian_samples` ``actions`` are the Gaussian samples ``u`` (before
        the squash), whose ``log pi`` is exact however far past the squash's saturation they are."""
        if not self.evaluates_gaussian_samples:
            return super().evaluate_actions(obs, actions)
        squashed = th.tanh(actions)
        values, _, entropy = super().evaluate_actions(obs, squashed)
        return values, self.action_dist.log_prob(squashed, actions), entropy

    def _get_action_dist_from_latent(self, latent_pi: th.Tensor):
        if not self.state_dependent_std:
            return super()._get_action_dist_from_latent(latent_pi)
        log_std = th.clamp(self.log_std_net(latent_pi), LOG_STD_RANGE[0], LOG_STD_RANGE[1])
        return self.action_dist.proba_distribution(self.action_net(latent_pi), log_std)

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "state_dependent_std": self.state_dependent_std}


class _DeferredBuffer(RolloutBuffer):
    """SB3's rollout buffer whose returns and advantages are left to :class:`AverageRewardPPO` (which needs the
    whole rollout first: its averages and the entropy stream), and which keeps the Gaussian samples ``u`` of
    :attr:`policy` (a :class:`SquashedGaussianPolicy`) in place of the squashed actions: ``tanh(u)`` is what
    the env was given, ``u`` what the update needs (:meth:`SquashedGaussianPolicy.forward`)."""

    policy: SquashedGaussianPolicy | None = None

    def add(self, obs, action, reward, episode_start, value, log_prob) -> None:
        if self.policy is not None:
            sample = self.policy.gaussian_actions.cpu().numpy()
            if not np.allclose(np.tanh(sample), action, rtol=0.0, atol=1e-5):  # a forward pass between (a callback)
                raise RuntimeError("the policy's last Gaussian samples are not those of the actions the env was given")
            action = sample
        super().add(obs, action, reward, episode_start, value, log_prob)

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: np.ndarray) -> None:
        self.last_values = last_values.clone().cpu().numpy().flatten()
        self.last_dones = np.asarray(dones).copy()


class AverageRewardPPO(PPO):
    """SB3's :class:`~stable_baselines3.PPO` on the average-reward objective with an entropy advantage (see the
    module docstring). ``entropy_weight``: the entropy's weight as a reward (AR-EAPO's ``tau``); ``e_lambda``:
    the entropy stream's GAE lambda; ``rho_step``: the step size of both averages. The other arguments are PPO's;
    those of :data:`AR_EAPO` are the defaults (``gamma = 1``). :attr:`rho_r` and :attr:`rho_e` hold the averages
    (per step)."""

    policy_aliases = {**PPO.policy_aliases, "MlpPolicy": SquashedGaussianPolicy}

    def __init__(
        self, policy, env, *, entropy_weight: float = 2.0, e_lambda: float = 0.6, rho_step: float = 0.01, **kwargs
    ):
        for key, value, most in (
            ("entropy_weight", entropy_weight, np.inf),
            ("e_lambda", e_lambda, 1.0),
            ("rho_step", rho_step, 1.0),
        ):
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            low_ok = number and (value > 0 if key == "rho_step" else value >= 0)  # a step of 0 never moves rho
            if not (low_ok and value <= most):
                raise ValueError(
                    f"{key} must be a number in {'(' if key == 'rho_step' else '['}0, {most}]; got {value!r}"
                )
        self.entropy_weight, self.e_lambda, self.rho_step = float(entropy_weight), float(e_lambda), float(rho_step)
        self.rho_r = self.rho_e = 0.0
        self._trace_r = self._trace_e = 0.0
        if kwargs.get("_init_setup_model", True):  # a new learner; a loaded one takes its saved settings
            kwargs = {**AR_EAPO, **kwargs}
        kwargs.setdefault("rollout_buffer_class", _DeferredBuffer)
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        if not isinstance(self.observation_space, spaces.Box):
            raise ValueError(f"AverageRewardPPO takes a flat (Box) observation, not {type(self.observation_space).__name__}"
                             " (a goal env's Dict: use its flat twin)")  # fmt: skip
        super()._setup_model()
        if isinstance(self.policy, SquashedGaussianPolicy) and isinstance(self.rollout_buffer, _DeferredBuffer):
            self.rollout_buffer.policy = self.policy  # it keeps the Gaussian samples, the update takes them
            self.policy.evaluates_gaussian_samples = True
        # the entropy critic: a network built as the value network is (its layers, its activation), saved with
        # the policy (a submodule), trained by an optimizer of its own
        p = self.policy
        arch = p.net_arch["vf"] if isinstance(p.net_arch, dict) else p.net_arch
        layers, width = [], p.features_dim
        for size in arch:
            layers += [nn.Linear(width, size), p.activation_fn()]
            width = size
        p.entropy_net = nn.Sequential(*layers, nn.Linear(width, 1)).to(self.device)
        self.entropy_optimizer = th.optim.Adam(p.entropy_net.parameters(), lr=self.lr_schedule(1))

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "entropy_optimizer", "_entropy_returns"]

    def _check_finite(self) -> None:
        """A :class:`~.errors.RunError` if the policy's parameters are not all finite."""
        if not all(bool(th.isfinite(x).all()) for x in self.policy.parameters()):
            raise RunError(
                f"AR-EAPO's policy is no longer finite after {self.num_timesteps:,} steps: an update overflowed. "
                "The run's checkpoints and best model are kept (docs/training.md, the swing-ups' notes: one such "
                "run, its policy's mean far past the squash's saturation before it)."
            ) from None

    def _entropy_values(self, obs: np.ndarray) -> np.ndarray:
        """The entropy critic's values of observations ``(..., obs_dim)``."""
        with th.no_grad():
            flat = obs.reshape(-1, *self.observation_space.shape)
            features = BaseModel.extract_features(self.policy, obs_as_tensor(flat, self.device),
                                                  self.policy.vf_features_extractor)  # fmt: skip
            lead = obs.shape[: obs.ndim - len(self.observation_space.shape)]
            return self.policy.entropy_net(features).cpu().numpy().reshape(lead)

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps) -> bool:
        if not super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps):
            return False
        self._advantages(rollout_buffer)
        return True

    def _advantages(self, buf) -> None:
        """The rollout's differential advantages of both streams (each with the averages before this rollout),
        their sum into ``buf.advantages``, the reward stream's TD(lambda) returns into ``buf.returns`` (the value
        loss), the entropy stream's into :attr:`_entropy_returns`; then both averages updated."""
        entropies = -self.entropy_weight * buf.log_probs
        e_values = self._entropy_values(buf.observations)
        e_last = self._entropy_values(np.asarray(self._last_obs))
        a_r = gae(buf.rewards - self.rho_r, buf.values, buf.last_values, buf.episode_starts, buf.last_dones,
                  self.gamma, self.gae_lambda)  # fmt: skip
        a_e = gae(entropies - self.rho_e, e_values, e_last, buf.episode_starts, buf.last_dones, self.gamma,
                  self.e_lambda)  # fmt: skip
        buf.returns = a_r + buf.values
        buf.advantages = a_r + a_e
        self._entropy_returns = (a_e + e_values).astype(np.float32)
        self.rho_r, self._trace_r = moving_average_step(self.rho_r, self._trace_r, self.rho_step, float(a_r.mean()))
        self.rho_e, self._trace_e = moving_average_step(self.rho_e, self._trace_e, self.rho_step, float(a_e.mean()))
        self.logger.record("rollout/rho_reward", self.rho_r)
        self.logger.record("rollout/rho_entropy", self.rho_e)

    def train(self) -> None:
        """PPO's epochs on the summed advantages, then as many epochs of the entropy critic on its returns. An
        update that left the policy's parameters not finite is a :class:`~.errors.RunError` that says so (not
        torch's error at the next forward pass)."""
        try:
            super().train()
        except ValueError:  # torch's, at the forward pass after the update that overflowed
            self._check_finite()
            raise
        self._check_finite()
        # PPO's epochs left the buffer's rows env-major (SB3's swap_and_flatten): the targets the same way
        obs = self.rollout_buffer.observations.reshape(-1, *self.observation_space.shape)
        target = th.as_tensor(self._entropy_returns.swapaxes(0, 1).reshape(-1), device=self.device)
        for group in self.entropy_optimizer.param_groups:
            group["lr"] = self.lr_schedule(self._current_progress_remaining)
        p = self.policy
        losses = []
        for _ in range(self.n_epochs):
            for idx in np.array_split(np.random.permutation(len(obs)), max(1, len(obs) // self.batch_size)):
                features = BaseModel.extract_features(p, obs_as_tensor(obs[idx], self.device), p.vf_features_extractor)
                loss = nn.functional.mse_loss(p.entropy_net(features).flatten(), target[idx])
                self.entropy_optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(p.entropy_net.parameters(), self.max_grad_norm)
                self.entropy_optimizer.step()
                losses.append(loss.item())
        self.logger.record("train/entropy_value_loss", float(np.mean(losses)))
