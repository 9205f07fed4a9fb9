"""Average-reward PPO with an entropy advantage (AR-EAPO's objective, :mod:`mr_gym.envs.training.average_reward`):
GAE against its closed forms, the trace-normalised average against the plain mean, and the learner's two
averages against what they must converge to (a constant reward, a fixed Gaussian's entropy)."""

from __future__ import annotations

import math
import re

import gymnasium as gym
import numpy as np
import pytest
import torch

import mr_gym.envs  # noqa: F401 - registers the ids
from mr_gym.envs.training.average_reward import AverageRewardPPO, gae, moving_average_step


def _rollout(steps=7, envs=3, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(steps, envs)).astype(np.float32), rng.normal(size=(steps, envs)).astype(np.float32),
            rng.normal(size=envs).astype(np.float32))  # fmt: skip


def test_gae_with_lambda_one_is_the_sum_of_rewards_to_the_bootstrap_less_the_value():
    """lambda = 1, gamma = 1, no episode ending: ``A_t = sum_{k >= t} r_k + V_T - V_t`` (Monte Carlo to the
    bootstrap), written out here as a sum, not as the recursion."""
    r, v, last = _rollout()
    starts, dones = np.zeros_like(r), np.zeros(r.shape[1], bool)
    adv = gae(r, v, last, starts, dones, 1.0, 1.0)
    for t in range(r.shape[0]):
        np.testing.assert_allclose(adv[t], r[t:].sum(axis=0) + last - v[t], rtol=1e-5, atol=1e-5)


def test_gae_with_lambda_zero_is_the_one_step_td_error_and_an_episode_start_cuts_it():
    r, v, last = _rollout()
    starts = np.zeros_like(r)
    starts[4, 1] = 1.0  # env 1's episode ended after step 3
    dones = np.array([False, False, True])
    g = 0.9
    adv = gae(r, v, last, starts, dones, g, 0.0)
    nxt = np.concatenate([v[1:], last[None]])
    going_on = 1.0 - np.concatenate([starts[1:], dones[None].astype(np.float32)])
    np.testing.assert_allclose(adv, r + g * nxt * going_on - v, rtol=1e-5, atol=1e-6)
    # lambda = 1 across the cut: env 1's steps 0-3 sum only to step 3 (no bootstrap past an episode's end)
    adv1 = gae(r, v, last, starts, dones, 1.0, 1.0)
    np.testing.assert_allclose(adv1[0, 1], r[:4, 1].sum() - v[0, 1], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(adv1[0, 2], r[:, 2].sum() - v[0, 2], rtol=1e-5, atol=1e-5)  # ended at the last step


def test_the_trace_normalised_average_is_the_first_sample_then_an_unbiased_running_mean():
    """With the trace, the first step takes the whole first mean (no bias toward the initial 0), and a constant
    signal is tracked exactly from then on; the weights of earlier samples decay as ``1 - step``."""
    rho, trace = moving_average_step(0.0, 0.0, 0.01, 5.0)
    assert rho == pytest.approx(5.0) and trace == pytest.approx(0.01)
    for _ in range(50):
        rho, trace = moving_average_step(rho, trace, 0.01, 5.0 - rho)  # the advantage of x = 5 under rho
    assert rho == pytest.approx(5.0)
    # samples 1, 2, 3 at step 0.5: weights (1-s)^2 s, (1-s) s, s normalised by 1 - (1-s)^3
    rho, trace, xs = 0.0, 0.0, [1.0, 2.0, 3.0]
    for x in xs:
        rho, trace = moving_average_step(rho, trace, 0.5, x - rho)
    w = np.array([0.25, 0.5, 1.0]) * 0.5
    assert rho == pytest.approx(float(w @ xs / w.sum()))


class _ConstantReward(gym.Wrapper):
    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        return obs, 0.5, terminated, truncated, info


def _squashed_gaussian_entropy(sigma: float) -> float:
    """The differential entropy of ``tanh(u)``, ``u ~ N(0, sigma^2)``: ``H(u) + E[log(1 - tanh(u)^2)]`` (the change
    of variables), the expectation by the trapezoidal rule on a fine grid."""
    u = np.linspace(-12 * sigma, 12 * sigma, 200_001)
    pdf = np.exp(-0.5 * (u / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi))
    log_jac = 2.0 * (math.log(2.0) - u - np.log1p(np.exp(-2.0 * u)))  # log(1 - tanh(u)^2), stable
    return 0.5 * math.log(2 * math.pi * math.e * sigma**2) + float(np.trapezoid(pdf * log_jac, u))


def test_the_averages_converge_to_the_average_reward_and_the_policys_entropy():
    """A frozen policy (learning rate 0: its spread stays ``exp(log_std_init)``, its mean near 0) on a reward of 0.5
    a step: the reward's average must come to 0.5 and the entropy stream's to ``tau`` times the squashed
    Gaussian's entropy per action dimension (the expectation of ``-log pi(a|s)``), summed over the dimensions."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    venv = DummyVecEnv([lambda: _ConstantReward(gym.make("mr/Reach2R-v0")) for _ in range(4)])
    log_std, tau = -0.5, 2.0
    model = AverageRewardPPO("MlpPolicy", venv, learning_rate=0.0, n_steps=64, batch_size=256, n_epochs=1,
                             entropy_weight=tau, rho_step=0.05, policy_kwargs={"net_arch": [16], "log_std_init": log_std},
                             seed=0)  # fmt: skip
    model.learn(64 * 4 * 40)
    n = venv.action_space.shape[0]
    assert model.rho_r == pytest.approx(0.5, abs=0.02)
    entropy = n * _squashed_gaussian_entropy(math.exp(log_std))
    assert entropy < n * 0.5 * math.log(2 * math.pi * math.e * math.exp(2 * log_std))  # the squash lowers it
    assert model.rho_e == pytest.approx(tau * entropy, abs=0.05 * abs(tau * entropy) + 0.02)


def test_the_policy_is_a_squashed_gaussian_whose_actions_stay_within_the_limits():
    """The entropy reward cannot be bought by widening the spread: actions are ``tanh`` of a Gaussian, inside
    [-1, 1] however wide it is, and their log-probability carries the squash's correction."""
    from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
    from stable_baselines3.common.vec_env import DummyVecEnv

    from mr_gym.envs.training.average_reward import SquashedGaussianPolicy

    venv = DummyVecEnv([lambda: gym.make("mr/Reach2R-v0")])
    model = AverageRewardPPO("MlpPolicy", venv, n_steps=64, batch_size=64, policy_kwargs={"log_std_init": 3.0})
    assert isinstance(model.policy, SquashedGaussianPolicy) and model.policy.squash_output
    assert isinstance(model.policy.action_dist, SquashedDiagGaussianDistribution)
    obs = torch.zeros((5000, *venv.observation_space.shape))
    with torch.no_grad():
        actions, _, log_prob = model.policy(obs)
    assert actions.abs().max() <= 1.0 and (actions.abs() > 0.99).float().mean() > 0.5  # piled at the limits
    assert float((-log_prob).mean()) < 2 * math.log(2.0)  # below the uniform's entropy: log 2 a dimension


class _ActionsSeen(gym.Wrapper):
    """Records every action the env is given."""

    def __init__(self, env):
        super().__init__(env)
        self.seen = []

    def step(self, action):
        self.seen.append(np.array(action, dtype=np.float64))
        return self.env.step(action)


def test_a_saturated_policys_log_probability_is_that_of_its_gaussian_sample_and_its_update_stays_finite():
    """A policy whose mean (before the squash) is 40, far past where float32's ``tanh`` is 1 (8.3): every
    action is at the limit, so ``atanh`` of the action (SB3's way back to the sample) reads 8.3 for all of them.
    The buffer must keep the Gaussian sample ``u`` itself: ``tanh(u)`` is what the env was given, ``(u - 40) /
    sigma`` a standard normal draw, and the stored ``log pi`` the squashed Gaussian's density at ``u``, computed
    here with torch's ``Normal`` (with ``u = 8.3`` it is about -3,700 lower). The update then sees a ratio of 1 and
    leaves the policy finite and its mean where it was, give or take PPO's clipped step."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    seen = _ActionsSeen(gym.make("mr/Reach2R-v0"))
    venv = DummyVecEnv([lambda: seen])
    log_std = -1.0
    model = AverageRewardPPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, seed=0,
                             policy_kwargs={"net_arch": [16], "log_std_init": log_std})  # fmt: skip
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.fill_(40.0)
    model.learn(64)
    buf = model.rollout_buffer
    u = buf.actions.reshape(64, -1).astype(np.float64)
    sigma = math.exp(log_std)
    z = (u - 40.0) / sigma
    assert np.abs(z).max() < 6.0 and abs(z.mean()) < 0.5 and 0.6 < z.std() < 1.4  # the samples, not 8.3
    given = np.array(seen.seen[:64]).reshape(64, -1)
    np.testing.assert_allclose(given, np.tanh(u) * venv.action_space.high, rtol=0, atol=1e-6)
    normal = torch.distributions.Normal(torch.tensor(40.0, dtype=torch.float64), sigma)
    expected = normal.log_prob(torch.as_tensor(u)).sum(1).numpy() - np.log(1 - np.tanh(u) ** 2 + 1e-6).sum(1)
    np.testing.assert_allclose(buf.log_probs.reshape(-1), expected, rtol=1e-5, atol=1e-3)
    before = model.policy.action_net.bias.detach().clone()
    model.train()  # finite, or a RunError
    assert model.logger.name_to_value["train/approx_kl"] < 0.1  # the ratios near 1
    assert float((model.policy.action_net.bias.detach() - before).abs().max()) < 1.0


def test_a_forward_pass_between_the_action_and_the_buffer_is_an_error_not_a_wrong_sample():
    """The buffer takes the policy's last Gaussian samples: a callback that runs the policy between the env's
    step and the buffer's ``add`` would hand it another batch's, so that is an error."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    class _Peeks(BaseCallback):
        def _on_step(self):
            self.model.policy(torch.as_tensor(self.locals["new_obs"], dtype=torch.float32))
            return True

    torch.set_num_threads(1)
    venv = DummyVecEnv([lambda: gym.make("mr/Reach2R-v0")])
    model = AverageRewardPPO("MlpPolicy", venv, n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}, seed=0)
    with pytest.raises(RuntimeError, match="last Gaussian samples are not those of the actions"):
        model.learn(16, callback=_Peeks())


def test_a_saved_learner_loads_with_its_averages_and_entropy_critic_and_trains_on(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    venv = DummyVecEnv([lambda: gym.make("mr/Reach2R-v0") for _ in range(2)])
    model = AverageRewardPPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2,
                             policy_kwargs={"net_arch": [16]}, seed=1)  # fmt: skip
    model.learn(256)
    assert model.rho_r != 0.0 and model.rho_e != 0.0
    model.save(tmp_path / "m")
    back = AverageRewardPPO.load(tmp_path / "m", env=venv)
    assert (back.rho_r, back.rho_e, back.entropy_weight) == (model.rho_r, model.rho_e, model.entropy_weight)
    obs = venv.reset()
    x = torch.as_tensor(obs, dtype=torch.float32)
    with torch.no_grad():
        np.testing.assert_array_equal(back.policy.entropy_net(x).numpy(), model.policy.entropy_net(x).numpy())
    np.testing.assert_array_equal(back.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    back.learn(64, reset_num_timesteps=False)
    assert back.rho_r != model.rho_r  # it trained on, moving its average


def test_an_update_that_leaves_the_policy_not_finite_is_an_error_that_says_so():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from mr_gym.envs.training import RunError

    torch.set_num_threads(1)
    venv = DummyVecEnv([lambda: gym.make("mr/Reach2R-v0") for _ in range(2)])
    model = AverageRewardPPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2,
                             policy_kwargs={"net_arch": [16]}, seed=1)  # fmt: skip
    model.learn(64)  # a full rollout in the buffer
    model.train()  # finite: trains on
    with torch.no_grad():
        model.policy.action_net.weight[0, 0] = float("nan")  # an overflowed step's result
    with pytest.raises(RunError, match=r"AR-EAPO's policy is no longer finite after 64 steps"):
        model.train()


def test_a_state_dependent_spread_starts_as_the_constant_one_and_then_differs_across_states(tmp_path):
    """``state_dependent_std``: the spread is a head of the policy network (AR-EAPO's). It starts at
    ``exp(log_std_init)`` at every state, learning makes it a function of the state, and it survives a save."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    venv = DummyVecEnv([lambda: gym.make("mr/PendubotSwingUp-v0") for _ in range(2)])
    kwargs = {"net_arch": [16], "log_std_init": -1.0, "state_dependent_std": True}
    model = AverageRewardPPO("MlpPolicy", venv, n_steps=64, batch_size=64, policy_kwargs=kwargs, seed=2)
    obs = torch.as_tensor(np.random.default_rng(0).uniform(-1, 1, (50, *venv.observation_space.shape)),
                          dtype=torch.float32)  # fmt: skip

    def spread(m):
        with torch.no_grad():
            return m.policy.get_distribution(obs).distribution.stddev.numpy()

    np.testing.assert_allclose(spread(model), math.exp(-1.0), rtol=1e-6)
    assert not hasattr(model.policy, "log_std")  # SB3's constant spread is gone (PPO would log train/std from it)
    model.learn(512)
    after = spread(model)
    assert after.std() > 1e-4  # no longer one number for every state
    model.save(tmp_path / "m")
    np.testing.assert_array_equal(spread(AverageRewardPPO.load(tmp_path / "m", env=venv)), after)
    plain = AverageRewardPPO("MlpPolicy", venv, n_steps=64, batch_size=64, policy_kwargs={"net_arch": [16]}, seed=2)
    plain.learn(128)
    assert spread(plain).std() < 1e-6  # the default: one parameter, as SB3's (float32 rounding only)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"entropy_weight": -1.0},
        {"e_lambda": 1.5},
        {"rho_step": float("nan")},
        {"rho_step": 0.0},
        {"entropy_weight": "2"},
    ],
)
def test_bad_settings_are_errors_that_name_them(kwargs):
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: gym.make("mr/Reach2R-v0")])
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        AverageRewardPPO("MlpPolicy", venv, **kwargs)


@pytest.mark.filterwarnings("ignore:You have specified a mini-batch size")  # the defaults on one env, never run
def test_a_goal_envs_dict_observation_is_an_error_that_says_so():
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: gym.make("mr/GoalReachUR5-v0")])
    with pytest.raises(ValueError, match="flat"):
        AverageRewardPPO("MultiInputPolicy", venv)


def test_the_swing_up_script_runs_as_a_user_runs_it(tmp_path):
    """``examples/swingup_ar_eapo.py`` in a fresh process, a few rollouts on the Pendubot with a stronger shoulder
    (``--tau-limit``): its progress lines, its curve and a model that loads with the env's torque limit."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"PYTHONUNBUFFERED": "1"}
    run = subprocess.run(
        [sys.executable, str(root / "examples" / "swingup_ar_eapo.py"), "--total-timesteps", "2048", "--num-envs", "8",
         "--eval-every", "1024", "--eval-episodes", "3", "--small", "--tau-limit", "20", "--out", str(tmp_path)],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    lines = [line for line in run.stdout.splitlines() if "M steps" in line]
    assert len(lines) == 2 and "success" in lines[0] and "longest hold" in lines[0], run.stdout
    saved = json.loads((tmp_path / "curve.json").read_text())
    assert [p["timesteps"] for p in saved["curve"]] == [1024, 2048]
    assert saved["args"]["tau_limit"] == 20.0
    assert all(0 <= p["success_rate"] <= 1 and p["mean_longest_hold_s"] >= 0 for p in saved["curve"])
    model = AverageRewardPPO.load(tmp_path / "model.zip")
    assert model.policy.net_arch == {"pi": [64, 64], "vf": [64, 64]}
    assert model.rho_r != 0.0 and model.entropy_weight == 2.0  # its averages and settings saved with it


def test_mr_gym_trains_it_with_the_competitions_settings_from_the_table():
    """``--algo ar-eapo`` takes ``hyperparams.toml``'s defaults, which are the class's own (:data:`AR_EAPO`,
    :data:`AR_EAPO_POLICY`, the entropy stream's): one set of numbers, not two that drift apart."""
    from mr_gym.envs import training
    from mr_gym.envs.training.average_reward import AR_EAPO, AR_EAPO_POLICY

    hp = training.load_hyperparams("mr/Reach2R-v0", "ar-eapo")
    assert hp == {**AR_EAPO, **AR_EAPO_POLICY, "entropy_weight": 2.0, "e_lambda": 0.6, "rho_step": 0.01}
    assert training.ALGORITHMS["ar-eapo"].sb3_class() is AverageRewardPPO


def test_its_settings_are_its_own_on_the_command_line(tmp_path, capsys):
    """The entropy stream's settings are ar-eapo's alone, and gSDE (SB3's, which a squashed Gaussian does not
    take) is not ar-eapo's: each a one-line error naming it, before anything is built."""
    from mr_gym.envs import cli

    base = ["train", "--env", "mr/Reach2R-v0", "--timesteps", "100", "--out", str(tmp_path / "x"), "--check"]
    for algo, hp, why in (("ppo", "entropy_weight=1", "it is ar-eapo's"), ("ar-eapo", "use_sde=true", "ppo/sac/td3"),
                          ("ar-eapo", "rho_step=0", "rho_step takes a finite number in \\(0, 1\\]"),
                          ("ppo", "state_dependent_std=true", "it is ar-eapo's")):  # fmt: skip
        with pytest.raises(SystemExit) as e:
            cli.main([*base, "--algo", algo, "--hp", hp])
        assert e.value.code == 2
        err = [x for x in capsys.readouterr().err.splitlines() if x.startswith("mr-gym: ")]
        assert len(err) == 1 and re.search(why, err[0]), err
    assert not (tmp_path / "x").exists()
