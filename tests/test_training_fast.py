"""The fast path: PPO on the batched physics with tuned settings, curves against wall-clock time, batched
evaluation, and the recipes for the clients people already use (rl-zoo3, a CleanRL-style script)."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from mr_gym.envs import baselines, cli, training
from mr_gym.envs.training.zoo import write_zoo_config, zoo_config

ROOT = Path(__file__).resolve().parents[1]


def _fresh_env():
    """A process that never imported us, with the project's numba cache kept apart."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)} | {"PYTHONUNBUFFERED": "1"}


def test_ppo_is_tuned_for_the_batched_physics():
    config = training.RunConfig.tuned("mr/Reach2R-v0", "ppo")
    assert config.n_envs == 256 and config.timesteps == 2_000_000
    assert config.hyperparams["n_steps"] == 32 and "n_envs" not in config.hyperparams
    assert "timesteps" not in config.hyperparams
    mine = training.RunConfig.tuned("mr/Reach2R-v0", "ppo", n_envs=8, timesteps=1000)
    assert mine.n_envs == 8 and mine.timesteps == 1000  # the command line wins
    assert training.RunConfig.tuned("mr/Reach2R-v0", "sac").n_envs == 1
    assert "--n-envs 256" in training.train_command(config, "runs/x")


def test_training_gives_the_batched_physics_one_thread_unless_told():
    """Training's vector env runs its kernels on one thread (docs/reliability.md: what the env's own choice cost
    a training loop beside a busy core); ``--env-kwarg threads=...`` still chooses, ``"auto"`` the env's choice."""
    from mr_gym.symbolic.jit.threads import usable_cpus

    def physics(**kw):
        venv = training.make_vec_env("mr/Reach2R-v0", 128, 0, kw)
        return venv.venv.venv.unwrapped.task.physics

    assert physics().threads == {"physics": 1, "observe": 1}
    assert all(list(c.builds) == [1] for c in physics().thread_choices.values())
    auto = physics(threads="auto")
    assert all(max(c.builds) == usable_cpus() for c in auto.thread_choices.values())
    assert training.training_env_kwargs({"threads": 2, "ctrl_cost": 0.1}) == {"threads": 2, "ctrl_cost": 0.1}


def test_batched_evaluation_is_the_same_episodes():
    """All episodes at once in one vector env, seeded like the single env's one by one: the same numbers for a
    deterministic policy that takes a batch as well as one observation."""

    def factory(env):
        n = env.action_space.shape[-1]
        return lambda obs: np.clip(-3.0 * obs[..., 2 * n : 3 * n] + obs[..., -2:].sum(-1, keepdims=True), -1, 1)

    one = baselines.evaluate("mr/Reach2R-v0", factory, episodes=6, seed=5)
    many = baselines.evaluate("mr/Reach2R-v0", factory, episodes=6, seed=5, batched=True)
    assert one.keys() == many.keys()
    for key in ("success_rate", "mean_return", "std_return", "final_error"):
        assert many[key] == pytest.approx(one[key], rel=1e-5, abs=1e-6), key


def test_curves_are_against_steps_and_seconds(tmp_path):
    out = tmp_path / "ppo"
    cli.main(["train", "--env", "mr/Reach2R-v0", "--algo", "ppo", "--timesteps", "1024", "--n-envs", "16",
              "--hp", "n_steps=16", "--hp", "batch_size=64", "--out", str(out), "--eval-episodes", "2",
              "--curve-points", "4", "--curve-episodes", "8", "--no-progress"])  # fmt: skip
    points = json.loads((out / "curve.json").read_text())
    assert len(points) >= 4 and all(p["episodes"] == 8 for p in points)
    seconds = [p["seconds"] for p in points]
    assert seconds[0] >= 0 and all(b >= a for a, b in itertools.pairwise(seconds)) and seconds[-1] > 0
    results = json.loads((out / "results.json").read_text())
    assert results["train_seconds"] == seconds[-1] <= results["wall_seconds"]
    assert results["to_90"] == training.time_to(points)
    assert training.time_to([{"timesteps": 5, "seconds": 1.0, "success_rate": 0.5},
                             {"timesteps": 9, "seconds": 2.0, "success_rate": 0.93}]) == {"timesteps": 9, "seconds": 2.0}  # fmt: skip
    assert training.time_to([{"timesteps": 5, "seconds": 1.0, "success_rate": 0.5}]) is None
    training.plot_curves({"a": points, "b": points}, tmp_path / "both.png")
    assert (tmp_path / "both.png").stat().st_size > 10_000


def test_zoo_config_carries_the_tuned_settings(tmp_path):
    ppo = zoo_config("ppo")
    entry = ppo["mr/Reach2R-v0"]
    tuned = training.RunConfig.tuned("mr/Reach2R-v0", "ppo")
    assert entry["n_envs"] == tuned.n_envs and entry["n_timesteps"] == tuned.timesteps
    assert entry["policy_kwargs"] == "dict(net_arch=[64, 64])" and entry["n_steps"] == 32
    her = zoo_config("sac")["mr/GoalReachUR5-v0"]
    assert her["policy"] == "MultiInputPolicy" and her["replay_buffer_class"] == "HerReplayBuffer"
    assert her["replay_buffer_kwargs"] == "dict(n_sampled_goal=4, goal_selection_strategy='future')"
    td3 = zoo_config("td3")["mr/Reach2R-v0"]
    assert td3["noise_type"] == "normal" and td3["noise_std"] == 0.1 and "action_noise_std" not in td3
    path = write_zoo_config("ppo", tmp_path / "conf" / "ppo.yml")
    assert yaml.safe_load(path.read_text()) == ppo
    with pytest.raises(training.RunError, match="unknown algorithm"):
        zoo_config("dqn")


@pytest.mark.parametrize(("algo", "env_id"), [("ppo", "mr/Reach2R-v0"), ("sac", "mr/GoalReachUR5-v0")])
def test_rl_zoo3_trains_with_our_settings(tmp_path, algo, env_id):
    """The README's rl-zoo3 command, as written, in a fresh process, for a few hundred steps."""
    conf = tmp_path / f"{algo}.yml"
    subprocess.run([sys.executable, "-m", "mr_gym.envs.cli", "zoo-config", "--algo", algo, "--out", str(conf)],
                   check=True, env=_fresh_env())  # fmt: skip
    n_envs = "n_envs:4" if algo == "ppo" else "n_envs:1"
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id, "--gym-packages", "mr_gym",
           "-conf", str(conf), "-n", "256", "--eval-freq", "-1", "--log-folder", str(tmp_path / "logs"),
           "--seed", "0", "--hyperparams", n_envs, "n_steps:32", "batch_size:64"] if algo == "ppo" else \
          [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id, "--gym-packages", "mr_gym",
           "-conf", str(conf), "-n", "300", "--eval-freq", "-1", "--log-folder", str(tmp_path / "logs"),
           "--seed", "0", "--hyperparams", "learning_starts:250"]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, env=_fresh_env(), cwd=tmp_path, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "Loading hyperparameters from" in run.stdout
    assert "('gamma', 0.95)" in run.stdout or "'gamma': 0.95" in run.stdout  # our tuned value, not the zoo's
    saved = list((tmp_path / "logs" / algo).rglob("*.zip"))
    assert saved, list((tmp_path / "logs").rglob("*"))


def test_cleanrl_style_script_runs():
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "cleanrl_ppo.py"), "--total-timesteps", "512", "--num-envs", "8",
         "--num-steps", "16", "--eval-episodes", "4"],
        capture_output=True, text=True, env=_fresh_env(), timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    assert "evaluation:" in run.stdout and "seeded episodes reach the target" in run.stdout
    assert "step       512" in run.stdout
    rates = [float(line.split("rate")[1].split()[0]) for line in run.stdout.splitlines() if line.startswith("step")]
    assert rates and all(r == pytest.approx(1e-3) for r in rates), rates  # Reach2R's table: a constant 1e-3


def _example(name):
    """An example script's module, imported from its file (the scripts are not part of the package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_example_scripts_anneal_a_rate_the_table_decays():
    """An env whose tuned rate decays (``lin_1e-3``, PoseReachUR5) gives the CleanRL and RLlib scripts its initial
    rate with annealing on, as CleanRL's ``--anneal-lr`` and as RLlib's ``[[timestep, rate], ...]`` schedule; a
    constant rate (Reach2R) leaves annealing off. (The table's string once reached ``type=float`` as a default, and
    argparse refused it for the env.)"""
    from mr_gym.envs.training import LinearSchedule

    assert LinearSchedule.initial_and_decay("learning_rate", "lin_1e-3") == (1e-3, True)
    assert LinearSchedule.initial_and_decay("learning_rate", 3e-4) == (3e-4, False)
    with pytest.raises(training.RunError, match="learning_rate takes a number or lin_"):
        LinearSchedule.initial_and_decay("learning_rate", "cos_1e-3")
    cleanrl, rllib = _example("cleanrl_ppo"), _example("rllib_ppo")
    pose = cleanrl.parse_args(["--env-id", "mr/PoseReachUR5-v0"])
    assert (pose.learning_rate, pose.anneal_lr) == (1e-3, True)
    assert cleanrl.parse_args(["--env-id", "mr/PoseReachUR5-v0", "--no-anneal-lr"]).anneal_lr is False
    assert cleanrl.parse_args(["--env-id", "mr/Reach2R-v0"]).anneal_lr is False
    args = rllib.parse_args(["--env", "mr/PoseReachUR5-v0", "--iterations", "10", "--train-batch", "4096"])
    assert rllib.learning_rate(args) == [[0, 1e-3], [40960, 0.0]]
    assert rllib.learning_rate(rllib.parse_args(["--env", "mr/Reach2R-v0"])) == pytest.approx(1e-3)


def test_cleanrl_style_script_anneals_the_rate():
    """The CleanRL script as a user runs it on PoseReachUR5 (its table decays the rate): the rate printed falls
    linearly from 1e-3, iteration by iteration."""
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "cleanrl_ppo.py"), "--env-id", "mr/PoseReachUR5-v0",
         "--total-timesteps", "1280", "--num-envs", "8", "--num-steps", "16", "--num-minibatches", "2",
         "--eval-episodes", "2"],
        capture_output=True, text=True, env=_fresh_env(), timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    rates = [float(line.split("rate")[1].split()[0]) for line in run.stdout.splitlines() if line.startswith("step")]
    # 10 iterations of 128 samples, a line each: iteration i trains at (1 - (i - 1) / 10) 1e-3
    assert rates == pytest.approx([(1 - i / 10) * 1e-3 for i in range(10)], rel=1e-2), rates


@pytest.mark.slow
def test_ppo_reaches_90_percent_on_reach2r_within_two_minutes(tmp_path):
    """The README's fast path as written: ``mr-gym train --env mr/Reach2R-v0 --algo ppo`` with its tuned
    settings, >= 90 % of 100 seeded episodes, its training within 120 s (a slow test: it is the target, quoted
    in the closing note; not a wall-clock assertion of the fast suite)."""
    out = tmp_path / "reach2r-ppo"
    cli.main(["train", "--env", "mr/Reach2R-v0", "--algo", "ppo", "--seed", "0", "--out", str(out), "--no-progress"])
    results = json.loads((out / "results.json").read_text())
    trained = results["evaluation"][0]
    assert trained["policy"] == "trained" and trained["success_rate"] >= 0.9, trained
    assert results["to_90"] is not None and results["to_90"]["seconds"] <= 120, results["to_90"]
    assert results["train_seconds"] <= 120, results["train_seconds"]


def test_linear_schedules_in_rl_zoo3_notation():
    from mr_gym.envs.sb3 import SB3VecEnv
    from mr_gym.envs.training.algorithms import ALGORITHMS

    venv = SB3VecEnv("mr/Reach2R-v0", num_envs=4, seed=0)
    model = ALGORITHMS["ppo"].build(venv, {"learning_rate": "lin_1e-3", "clip_range": "lin_0.2", "n_steps": 8,
                                           "batch_size": 16}, seed=0)  # fmt: skip
    assert model.lr_schedule(1.0) == pytest.approx(1e-3) and model.lr_schedule(0.25) == pytest.approx(2.5e-4)
    assert model.clip_range(0.5) == pytest.approx(0.1)
    with pytest.raises(training.RunError, match="learning_rate takes a number or lin_"):
        ALGORITHMS["ppo"].build(venv, {"learning_rate": "exp_1e-3"}, seed=0)
    with pytest.raises(training.RunError, match="clip_range takes a number or lin_"):
        ALGORITHMS["ppo"].build(venv, {"clip_range": "lin_x"}, seed=0)


def test_the_policys_initial_spread_is_a_hyperparameter(tmp_path):
    """``log_std_init`` reaches PPO's Gaussian policy (its log standard deviations at the start, SB3's default 0),
    beside ``net_arch``, in ``mr-gym train`` and in the zoo's ``policy_kwargs``; out of range or for an algorithm
    whose policy has no such parameter, it is refused by name."""
    from mr_gym.envs.sb3 import SB3VecEnv
    from mr_gym.envs.training.algorithms import ALGORITHMS
    from mr_gym.envs.training.limits import check_hyperparams

    venv = SB3VecEnv("mr/Reach2R-v0", num_envs=4, seed=0)
    hp = check_hyperparams("ppo", {"log_std_init": -1, "net_arch": [16, 16], "n_steps": 8, "batch_size": 16})
    model = ALGORITHMS["ppo"].build(venv, hp, seed=0)
    assert np.all(model.policy.log_std.detach().numpy() == -1.0)
    assert model.policy.net_arch == [16, 16]
    default = ALGORITHMS["ppo"].build(venv, {"n_steps": 8, "batch_size": 16}, seed=0)
    assert np.all(default.policy.log_std.detach().numpy() == 0.0)
    with pytest.raises(training.RunError, match=r"--hp log_std_init takes a finite number in \[-10, 2\]; got 5"):
        check_hyperparams("ppo", {"log_std_init": 5})
    with pytest.raises(training.RunError, match="td3 takes no hyperparameter 'log_std_init'"):
        check_hyperparams("td3", {"log_std_init": -1})
    entry = zoo_entry_with({"log_std_init": -1.5})
    assert entry["policy_kwargs"] == "dict(net_arch=[64, 64], log_std_init=-1.5)" and "log_std_init" not in entry


def zoo_entry_with(extra: dict) -> dict:
    """Reach2R's PPO zoo entry with ``extra`` hyperparameters over the tuned ones."""
    from unittest import mock

    from mr_gym.envs.training import zoo

    tuned = zoo.load_hyperparams("mr/Reach2R-v0", "ppo")
    with mock.patch.object(zoo, "load_hyperparams", lambda env_id, algo: {**tuned, **extra}):
        return zoo.zoo_entry("mr/Reach2R-v0", "ppo")
