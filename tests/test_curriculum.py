"""The torque curriculum (``mr-gym train --curriculum``): its schedule, the live limits it changes, its checks, its
state across a resume, and its errors."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from mr_gym.envs import cli, training
from mr_gym.envs.baselines import evaluate
from mr_gym.envs.training import RunConfig, RunError, callbacks
from mr_gym.envs.training.curriculum import (
    TorqueCurriculum,
    failed_in_a_row,
    live_physics,
    resumed_checks,
    scaled_policy,
)
from mr_gym.envs.training.rundir import prepare_folder

PENDUBOT = "mr/PendubotSwingUp-v0"


def test_the_schedule_lowers_by_its_factor_on_success_and_stops_at_the_env_limits():
    c = TorqueCurriculum(start=4.0, factor=0.5, threshold=0.75)
    assert c.next_scale(4.0, 0.75) == 2.0  # the threshold itself passes
    assert c.next_scale(4.0, 0.74) == 4.0
    assert c.next_scale(1.5, 1.0) == 1.0  # never below the env's own limits
    scale, steps = c.start, 0
    while scale > 1.0:
        scale, steps = c.next_scale(scale, 1.0), steps + 1
    assert steps == 2  # 4 -> 2 -> 1
    assert TorqueCurriculum.from_dict({}) is None and TorqueCurriculum.from_dict({"start": 1}) is None


def test_back_off_raises_the_scale_one_step_after_failed_checks_in_a_row():
    c = TorqueCurriculum(start=4.0, factor=0.5, back_off=2)
    assert c.after_check(2.0, 0.0, 0) == (2.0, 1)
    assert c.after_check(2.0, 0.0, 1) == (4.0, 0)  # the second failure in a row: one step up, counted afresh
    assert c.after_check(4.0, 0.0, 1) == (4.0, 0)  # never above the start
    assert c.after_check(2.0, 0.9, 1) == (1.0, 0)  # a pass lowers it and ends the run of failures
    never = TorqueCurriculum(start=4.0, factor=0.5)
    assert never.after_check(2.0, 0.0, 99) == (2.0, 100)  # back_off 0: the scale only ever falls
    points = [{"scale": 4, "next_scale": 2}, {"scale": 2, "next_scale": 2}, {"scale": 2, "next_scale": 2}]
    assert failed_in_a_row(points) == 2 and failed_in_a_row(points[:1]) == 0 and failed_in_a_row([]) == 0
    assert failed_in_a_row([*points, {"scale": 2, "next_scale": 4}]) == 0  # a back-off ends it too


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"start": 0.5}, "start must be a number from 1"),
        ({"start": float("nan")}, "start must be a number"),
        ({"factor": 1.0}, "factor must be a number between 0 and 1"),
        ({"factor": 0}, "factor must be a number between 0 and 1"),
        ({"threshold": 0}, r"threshold must be a number in \(0, 1\]"),
        ({"threshold": "high"}, "threshold must be a number"),
        ({"every": 0}, "every must be a whole number"),
        ({"every": 2.5e5 + 0.5}, "every must be a whole number"),
        ({"start": 10**400}, "start must be a number"),
        ({"episodes": 2.5}, "episodes must be a whole number"),
        ({"start": True}, "start must be a number"),
        ({"speed": 2}, "unknown field.* speed; the fields are start, factor, threshold, every, episodes, back_off"),
        ({"back_off": -1}, "back_off must be a whole number from 0"),
        ([2], "curriculum must be a table"),
    ],
)
def test_bad_curricula_are_named(table, match):
    with pytest.raises(RunError, match=match):
        RunConfig.tuned(PENDUBOT, "ar-eapo", curriculum=table)


def test_counts_may_be_written_as_floats_as_every_count_of_a_run():
    c = TorqueCurriculum.from_dict({"start": 2, "every": 5e5, "episodes": 64.0})
    assert (c.every, c.episodes) == (500_000, 64) and isinstance(c.every, int) and isinstance(c.start, float)


def test_a_curriculum_needs_torque_control():
    with pytest.raises(RunError, match="needs control=torque"):
        RunConfig.tuned("mr/Reach2R-v0", "ppo", env_kwargs={"control": "velocity"}, curriculum={"start": 2})


def _states(venv, steps=60):
    """The observations of ``steps`` steps of full positive torque from the seeded starts, stacked."""
    venv.reset()
    return np.stack([venv.step(np.ones((venv.num_envs, 1)))[0] for _ in range(steps)])


@pytest.mark.parametrize("n_envs", [4, 1])
def test_the_live_limits_move_the_arm_as_an_arm_built_with_them(n_envs):
    """The oracle: the same env built with twice the shoulder's limit (``robot_kwargs``); a live change of the
    training env's limits must step exactly as it does."""
    kwargs = gym.spec(PENDUBOT).kwargs["robot_kwargs"]
    stronger = {"robot_kwargs": {**kwargs, "tau_limits": [2 * t for t in kwargs["tau_limits"]]}}
    live = training.make_vec_env(PENDUBOT, n_envs, seed=3)
    physics = live_physics(live)
    physics.tau_limits[:] = 2 * physics.tau_limits
    built = training.make_vec_env(PENDUBOT, n_envs, seed=3, env_kwargs=stronger)
    plain = training.make_vec_env(PENDUBOT, n_envs, seed=3)
    a, b, c = _states(live), _states(built), _states(plain)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.1  # and the change matters


def test_a_check_at_a_scale_is_an_evaluation_of_the_arm_built_with_that_scale():
    kwargs = gym.spec(PENDUBOT).kwargs["robot_kwargs"]
    stronger = {"robot_kwargs": {**kwargs, "tau_limits": [3 * t for t in kwargs["tau_limits"]]}}
    push = lambda env: lambda obs: np.ones((len(obs), 1))  # noqa: E731 - a policy factory
    scaled = evaluate(PENDUBOT, scaled_policy(push, 3.0), episodes=4, seed=5, batched=True)
    built = evaluate(PENDUBOT, push, episodes=4, seed=5, batched=True, **stronger)
    plain = evaluate(PENDUBOT, push, episodes=4, seed=5, batched=True)
    assert scaled["mean_return"] == built["mean_return"] != plain["mean_return"]


class _Model:
    """What the callback reads of a model: its env, logger and steps (``predict`` is not reached: evaluate is
    replaced)."""

    def __init__(self, venv):
        import torch
        from stable_baselines3.common.logger import configure

        self.venv, self.num_timesteps, self.logger = venv, 0, configure(None, [])
        self.policy = torch.nn.Linear(3, 2)  # parameters a run's stop keeps and puts back

    def get_env(self):
        return self.venv


def _run_callback(tmp_path, monkeypatch, successes, points=None, every=100, first=100, back_off=0, stop=False):
    """The curriculum callback on a Pendubot vector env, its checks' success rates ``successes`` in turn (the
    first check at ``first`` steps); the training env's limits before and after each check."""
    rates = iter(successes)
    monkeypatch.setattr(callbacks, "evaluate", lambda *a, **k: {"success_rate": next(rates)})
    table = {"start": 4, "factor": 0.5, "every": every, "back_off": back_off, "stop": stop}
    config = RunConfig.tuned(PENDUBOT, "ar-eapo", n_envs=4, curriculum=table)
    venv = training.make_vec_env(PENDUBOT, 4, seed=0)
    cb = callbacks.curriculum_callback(config, tmp_path, TorqueCurriculum.from_dict(config.curriculum), points)
    model = _Model(venv)
    model.num_timesteps = first - every
    cb.init_callback(model)
    cb.on_training_start({}, {})
    physics = live_physics(venv)
    limits = [physics.tau_limits.copy()]
    for steps in range(first, first + every * len(successes), every):
        model.num_timesteps = steps
        cb.on_rollout_end()
        limits.append(physics.tau_limits.copy())
    cb.model_ = model
    return cb, np.array(limits)


def test_the_callback_lowers_the_training_limits_only_after_a_passed_check(tmp_path, monkeypatch):
    nominal = np.array(gym.spec(PENDUBOT).kwargs["robot_kwargs"]["tau_limits"])
    _, limits = _run_callback(tmp_path, monkeypatch, [0.5, 0.9, 0.8, 1.0])
    np.testing.assert_allclose(limits, nominal * np.array([[4], [4], [2], [1], [1]]))
    points = json.loads((tmp_path / "curriculum.json").read_text())
    assert [(p["scale"], p["next_scale"]) for p in points] == [(4, 4), (4, 2), (2, 1)]  # none at scale 1
    assert not (tmp_path / "curriculum.tmp.json").exists()  # written whole, then named


def test_the_callback_backs_off_after_failed_checks_in_a_row_and_a_resume_counts_them(tmp_path, monkeypatch):
    nominal = np.array(gym.spec(PENDUBOT).kwargs["robot_kwargs"]["tau_limits"])
    _, limits = _run_callback(tmp_path, monkeypatch, [1.0, 0.0, 0.0, 1.0, 0.0], back_off=2)
    np.testing.assert_allclose(limits, nominal * np.array([[4], [2], [2], [4], [2], [2]]))
    points = json.loads((tmp_path / "curriculum.json").read_text())
    assert [(p["scale"], p["next_scale"]) for p in points] == [(4, 2), (2, 2), (2, 4), (4, 2), (2, 2)]
    # resumed after the last check: one failure at 2 already counted, so the next failure backs off
    _, limits = _run_callback(tmp_path, monkeypatch, [0.0], points=points, first=600, back_off=2)
    np.testing.assert_allclose(limits, nominal * np.array([[2], [4]]))


def test_stop_ends_the_run_at_the_first_passed_check_at_the_env_limits_with_the_policy_checked(tmp_path, monkeypatch):
    import torch

    # without stop there is no check at scale 1 (above); with it a failed one goes on, a passed one ends the run
    nominal = np.array(gym.spec(PENDUBOT).kwargs["robot_kwargs"]["tau_limits"])
    cb, limits = _run_callback(tmp_path, monkeypatch, [1.0, 1.0, 0.5, 0.9], stop=True)
    np.testing.assert_allclose(limits, nominal * np.array([[4], [2], [1], [1], [1]]))
    points = json.loads((tmp_path / "curriculum.json").read_text())
    assert [(p["scale"], p["next_scale"], p["success_rate"]) for p in points] == [
        (4, 2, 1.0), (2, 1, 1.0), (1, 1, 0.5), (1, 1, 0.9)]  # fmt: skip
    policy = cb.model_.policy
    checked = {k: v.clone() for k, v in policy.state_dict().items()}
    with torch.no_grad():  # SB3's update after the rollout whose check ended the run
        policy.weight.add_(1.0)
    assert cb.on_step() is False  # training stops at the next step
    for k, v in policy.state_dict().items():
        torch.testing.assert_close(v, checked[k], rtol=0, atol=0)
    # a pass above the env's limits, or a failure at them, does not end it
    cb, _ = _run_callback(tmp_path, monkeypatch, [1.0, 1.0, 0.5], stop=True)
    assert cb.on_step() is True
    with pytest.raises(RunError, match="curriculum stop must be true or false; got 'yes'"):
        TorqueCurriculum(stop="yes")


def test_stop_on_the_command_line_ends_a_real_run_early(tmp_path, monkeypatch, capsys):
    """``--curriculum stop=true`` through ``mr-gym train``: the checks (made to pass) take the limits down to the
    env's own and then end the run; it is complete, at fewer steps than asked, and its command says stop."""
    from mr_gym.envs.training.curriculum import CHECK_SEEDS

    real = callbacks.evaluate

    def checks_pass(*a, **k):
        r = real(*a, **k)
        return {**r, "success_rate": 1.0} if k["seed"] >= CHECK_SEEDS else r

    monkeypatch.setattr(callbacks, "evaluate", checks_pass)
    out = tmp_path / "run"
    cli.main(["train", "--env", PENDUBOT, "--algo", "ppo", "--timesteps", "4096", "--n-envs", "4",
              "--hp", "n_steps=64", "--hp", "batch_size=256", "--hp", "net_arch=[16]",
              "--curriculum", "start=2", "--curriculum", "factor=0.5", "--curriculum", "every=256",
              "--curriculum", "episodes=2", "--curriculum", "stop=true",
              "--out", str(out), "--eval-episodes", "2", "--curve-points", "1", "--curve-episodes", "1",
              "--no-progress"])  # fmt: skip
    assert "the run ends with this policy (stop)" in capsys.readouterr().out
    points = json.loads((out / "curriculum.json").read_text())
    assert [(p["scale"], p["next_scale"]) for p in points] == [(2, 1), (1, 1)]
    state = json.loads((out / "state.json").read_text())
    assert state["status"] == "complete" and state["timesteps"] < 4096
    assert "--curriculum stop=true" in training.train_command(json.loads((out / "config.json").read_text()), out)


def test_a_resumed_run_goes_on_from_the_scale_of_its_model(tmp_path, monkeypatch):
    """A resume loads the last checkpoint, which may be older than the last check: the checks after it are
    dropped and the scale is the one the model trained at."""
    nominal = np.array(gym.spec(PENDUBOT).kwargs["robot_kwargs"]["tau_limits"])
    _run_callback(tmp_path, monkeypatch, [1.0, 1.0])  # at 100 steps 4 -> 2, at 200 steps 2 -> 1
    checks = json.loads((tmp_path / "curriculum.json").read_text())
    kept = resumed_checks(checks, 150)  # a checkpoint at 150 steps
    assert [p["timesteps"] for p in kept] == [100]
    _, limits = _run_callback(tmp_path, monkeypatch, [0.0], points=kept, first=250)
    np.testing.assert_allclose(limits, nominal * np.array([[2], [2]]))  # 2, not the later 1
    assert [p["timesteps"] for p in json.loads((tmp_path / "curriculum.json").read_text())] == [100, 250]
    for bad in ([{"timesteps": 1}], [{"timesteps": 1, "next_scale": 0.5}], ["x"]):
        with pytest.raises(RunError, match="not a curriculum's checks"):
            resumed_checks(bad, 10)


def test_the_command_line_keeps_the_curriculum_in_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    cli.main(["train", "--env", PENDUBOT, "--algo", "ar-eapo", "--timesteps", "1024", "--n-envs", "4",
              "--hp", "n_steps=128", "--hp", "batch_size=256", "--hp", "net_arch={pi=[16], vf=[16]}",
              "--curriculum", "start=2", "--curriculum", "every=512", "--curriculum", "episodes=2",
              "--out", str(out), "--eval-episodes", "2", "--curve-points", "1", "--curve-episodes", "1",
              "--no-progress"])  # fmt: skip
    config = json.loads((out / "config.json").read_text())
    # back_off and stop are the table's; the others are given or the defaults
    assert config["curriculum"] == {"start": 2.0, "factor": 0.9, "threshold": 0.8, "every": 512, "episodes": 2,
                                    "back_off": 4, "stop": True}  # fmt: skip
    points = json.loads((out / "curriculum.json").read_text())
    assert points and all(p["scale"] == 2.0 for p in points)  # an untrained policy passes no check
    again = training.train_command(config, out)
    assert "--curriculum start=2.0 --curriculum every=512 --curriculum episodes=2" in again
    assert "factor" not in again  # the default is left out
    with pytest.raises(SystemExit):
        cli.main(["train", "--resume", str(out), "--curriculum", "start=3"])
    assert "drop --curriculum" in capsys.readouterr().err


def test_a_run_written_before_back_off_is_the_same_run(tmp_path, capsys):
    """A config.json whose curriculum lacks ``back_off`` (written before it existed) ran without it: it loads as
    back_off 0, and ``--force`` retrains it as the same run."""
    config = RunConfig.tuned(PENDUBOT, "ar-eapo", n_envs=4, curriculum={"start": 2, "back_off": 0})
    old = config.to_dict()
    del old["curriculum"]["back_off"]
    assert RunConfig.from_dict(old) == config
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.json").write_text(json.dumps(old))
    prepare_folder(out, config.to_dict(), force=True)  # the same run: cleared, not refused
    assert not (out / "config.json").exists()
    # the Pendubot's table backs off now; the old run did not, and its rebuilt command says so
    assert TorqueCurriculum.from_dict(training.RunConfig.tuned(PENDUBOT, "ar-eapo").curriculum).back_off > 0
    assert "--curriculum back_off=0" in training.train_command(old, "runs/old")


def test_a_run_written_before_the_curriculum_still_loads_and_its_command_rebuilds_it():
    config = RunConfig.tuned("mr/Reach2R-v0", "ppo").to_dict()
    del config["curriculum"]
    assert RunConfig.from_dict(config).curriculum == {}
    # a Pendubot ar-eapo run of before: no curriculum, no state_dependent_std, which the table now sets
    old = RunConfig.tuned(PENDUBOT, "ar-eapo", overrides={"state_dependent_std": False}, curriculum={"start": 1})
    old = old.to_dict()
    del old["curriculum"], old["hyperparams"]["state_dependent_std"]
    again = training.train_command(old, "runs/old")
    assert "--hp state_dependent_std=false" in again and "--curriculum start=1" in again
