"""``mr-gym train / eval / render``: every algorithm round-trips, the error paths are clear."""

from __future__ import annotations

import json
import re

import pytest

from mr_gym import envs
from mr_gym.envs import cli, training


def _fails(argv, match, capsys):
    """The command exits with status 2 after one line ``mr-gym: ...`` on stderr that matches ``match``."""
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("mr-gym: ")]
    assert len(err) == 1 and re.search(match, err[0]), err


def _train(tmp_path, env_id, algo, steps, *extra):
    out = tmp_path / f"{algo}-{env_id.split('/')[1]}"
    args = ["train", "--env", env_id, "--algo", algo, "--timesteps", str(steps), "--seed", "0", "--out", str(out),
            "--eval-episodes", "2", "--curve-points", "1", "--curve-episodes", "1", "--no-progress", *extra]  # fmt: skip
    cli.main(args)
    return out


@pytest.mark.parametrize(
    ("env_id", "algo", "extra"),
    [
        ("mr/Reach2R-v0", "sac", ()),
        ("mr/Reach2R-v0", "td3", ("--n-envs", "2")),
        ("mr/TorqueTrack2R-v0", "ppo", ("--hp", "n_steps=128", "--hp", "batch_size=64", "--n-envs", "4")),
        ("mr/GoalReachUR5-v0", "sac", ()),  # HER
    ],
)
def test_train_save_load_eval_render(tmp_path, env_id, algo, extra, capsys):
    out = _train(tmp_path, env_id, algo, 300, *extra)
    for name in ("config.json", "model.zip", "results.json", "curve.json", "learning_curve.png", "policy.gif"):
        assert (out / name).exists(), name
    assert any((out / "tb").iterdir()) and any((out / "checkpoints").iterdir())
    results = json.loads((out / "results.json").read_text())
    assert [r["policy"] for r in results["evaluation"]] == ["trained", "model-based", "random"]
    assert cli.main(["eval", "--run", str(out), "--episodes", "2"]) == 0  # the console script's exit status
    rows = training.evaluate_run(out, episodes=2)
    assert rows[0]["policy"] == "trained" and rows[0]["episodes"] == 2
    steps = int(next((out / "checkpoints").glob("model_*_steps.zip")).stem.split("_")[1])
    assert training.evaluate_run(out, episodes=1, checkpoint=steps)[0]["episodes"] == 1
    assert "| trained |" in capsys.readouterr().out
    _fails(["eval", "--run", str(out), "--checkpoint", "7"], "no checkpoint at 7 steps", capsys)
    cli.main(["render", "--run", str(out), "--gif", str(tmp_path / "again.gif")])
    assert (tmp_path / "again.gif").stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out


def test_hyperparameters_come_from_the_file_and_the_command_line():
    overrides = training.parse_pairs(
        ["learning_rate=3e-4", "net_arch=[64, 64]", "goal_selection_strategy=final"], "--hp"
    )
    hp = training.load_hyperparams("mr/GoalReachUR5-v0", "sac", overrides)
    assert hp["her"] is True and hp["learning_rate"] == 3e-4 and hp["net_arch"] == [64, 64] and hp["gamma"] == 0.95
    assert hp["goal_selection_strategy"] == "final"  # a bare word is a string


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["train", "--env", "mr/Nope-v0", "--algo", "sac", "--out", "x"], "unknown env 'mr/Nope-v0'"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "dqn", "--out", "x"], "unknown algorithm 'dqn'"),
        (
            [
                "train",
                "--env",
                "mr/GoalReachUR5-v0",
                "--algo",
                "ppo",
                "--out",
                "OUT",
                "--hp",
                "her=true",
                "--timesteps",
                "10",
            ],
            "off-policy",
        ),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "x", "--hp", "nonsense"], "key=value"),
        (["eval", "--run", "nowhere"], "holds no trained run"),
    ],
)
def test_clear_errors(tmp_path, argv, match, capsys):
    argv = [a.replace("OUT", str(tmp_path / "her")) for a in argv]
    _fails(argv, match, capsys)
    assert not (tmp_path / "her").exists()  # a run that cannot start writes nothing


def test_a_run_folder_is_never_silently_overwritten(tmp_path, capsys):
    out = _train(tmp_path, "mr/Reach2R-v0", "sac", 200)
    capsys.readouterr()
    _fails(["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--timesteps", "300", "--out", str(out)],
           r"already holds a different run .*timesteps", capsys)  # fmt: skip
    _fails(["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--timesteps", "200", "--seed", "0", "--out", str(out)],
           "already holds this run; pass --force", capsys)  # fmt: skip
    config = json.loads((out / "config.json").read_text())  # the README's commands are rebuilt from config.json
    config["hyperparams"].update(gamma=0.9, net_arch=[32, 32])
    config["env_kwargs"] = {"damping": list(envs.TABLE_DAMPING["planar_2r"]), "ctrl_cost": 0.01}
    again = training.train_command(config, out)
    assert "--hp gamma=0.9 --hp net_arch=[32,32]" in again and "--hp learning_rate" not in again
    assert "--env-kwarg ctrl_cost=0.01" in again and "damping" not in again  # the registered default is left out
    config["env_kwargs"] = {"ctrl_cost": 0.01}
    assert training.train_command(config, out) == again
    (out / "config.json").write_text(json.dumps(config))
    _fails(again.split()[1:], "already holds this run", capsys)  # the command reproduces the same config
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine")
    _fails(["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", str(stranger)], "holds no mr-gym run", capsys)


@pytest.mark.slow
def test_sac_learns_reach2r(tmp_path):
    """The README's result: SAC reaches >= 90 % success on mr/Reach2R-v0 within 50k steps (about an hour on 2 cores)."""
    out = _train(tmp_path, "mr/Reach2R-v0", "sac", 50_000)
    rows = training.evaluate_run(out, episodes=100)  # the README's 100 seeded episodes
    assert rows[0]["policy"] == "trained" and rows[0]["success_rate"] >= 0.9, rows[0]
