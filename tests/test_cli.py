"""``mr-gym train / eval / render``: every algorithm round-trips, the error paths are clear."""

from __future__ import annotations

import json
import re

import pytest

from mr_gym import envs
from mr_gym.envs import cli, training


def _fails(argv, match, capsys):
    """The command exits with status 2 after one line ``mr-gym: ...`` on stderr that matches ``match`` (and no
    other line but a first build's ``[mr-gym compile]`` progress)."""
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("[mr-gym compile]")]
    assert len(err) == 1 and err[0].startswith("mr-gym: ") and re.search(match, err[0]), err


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
        (
            "mr/Reach2R-v0",
            "ar-eapo",
            ("--hp", "n_steps=64", "--hp", "batch_size=128", "--hp", "net_arch={pi=[16], vf=[16]}", "--n-envs", "4"),
        ),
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
            "hindsight experience replay.*off-policy",
        ),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "x", "--hp", "nonsense"], "key=value"),
        (["train", "--timesteps", "many"], "train: argument --timesteps: invalid int value: 'many'"),
        (["zoo-config", "--algo", "dqn", "--out", "OUT/ppo.yml"], "unknown algorithm 'dqn'"),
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


def _check(tmp_path, *extra, env="mr/Reach2R-v0", algo="ppo"):
    """A ``train --check`` command line into ``tmp_path/out``, small enough to build at once."""
    n_envs = ["--n-envs", "2"] if algo == "ppo" else []
    return ["train", "--check", "--env", env, "--algo", algo, "--timesteps", "64", *n_envs,
            "--out", str(tmp_path / "out"), *extra]  # fmt: skip


def test_check_builds_everything_and_writes_nothing(tmp_path, capsys):
    assert cli.main(_check(tmp_path, "--hp", "n_steps=16", "--hp", "batch_size=32")) == 0
    out = capsys.readouterr().out
    assert "checked; nothing written" in out and "--hp n_steps=16" in out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--env-kwarg", "ctrl_cost=1979-05-27"], "ctrl_cost takes no TOML date or time"),
        (["--hp", "gamma=1979-05-27T07:32:00Z"], "gamma takes no TOML date or time"),
        (["--hp", "gamma=07:32:00"], "gamma takes no TOML date or time"),
        (["--env-kwarg", "robot_kwargs={when=1979-05-27}"], "robot_kwargs takes no TOML date"),
        (["--hp", "gamma={a=1}"], r"gamma takes a finite number in \[0, 1\]; got \{'a': 1\}"),
        (["--hp", "gamma=[{a=1}]"], "gamma takes a finite number"),
        (["--hp", "net_arch=[{a=1}]"], "net_arch takes a list of 1 to 8 layer widths"),
        (["--env-kwarg", "ctrl_cost={a=1}"], "ctrl_cost takes a number"),
        (["--env-kwarg", "sim={a=1}"], "sim takes a SimSpec"),
        (["--env-kwarg", "render_mode=movie"], "render_mode takes one of"),
        (["--hp", "n_steps=10**12"], r"n_steps takes a whole number from 1 to 10,000,000; got '10\*\*12'"),
        (["--hp", "n_steps=1000000000000"], "n_steps takes a whole number from 1 to 10,000,000"),
        (["--hp", "n_steps=2.5"], "n_steps takes a whole number"),
        (["--hp", "n_steps=-8"], "n_steps takes a whole number"),
        (["--hp", "n_epochs=0"], "n_epochs takes a whole number from 1"),
        (["--hp", "batch_size=0"], "batch_size takes a whole number from 2"),
        (["--hp", "n_steps=10000000", "--n-envs", "4096"], "rollout buffer would take .* GiB, over the limit"),
        (["--hp", "learning_rate=nan"], r"learning_rate takes a finite number in \(0, 1\]"),
        (["--hp", "learning_rate=-inf"], "learning_rate takes a finite number"),
        (["--hp", "learning_rate=lin_inf"], "learning_rate takes a finite number"),
        (["--hp", "buffer_size=1000"], "ppo takes no hyperparameter 'buffer_size'"),
        (["--hp", "n_envs=8"], "n_envs is not a hyperparameter; pass --n-envs"),
        (["--hp", "device=cuda"], "ppo takes no hyperparameter 'device'; it takes learning_rate"),
        (["--n-envs", "1", "--hp", "n_steps=1"], "PPO needs a rollout of at least 2 samples"),
        (["--seed", str(2**40)], "--seed must be a whole number from 0 to 4,294,967,295"),
        (["--curve-episodes", str(10**9)], "--curve-episodes must be a whole number from 1 to 100,000"),
    ],
)
def test_bad_values_are_one_line_and_write_nothing(tmp_path, extra, match, capsys):
    _fails(_check(tmp_path, *extra), match, capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--hp", "buffer_size=1000000000000"], "buffer_size takes a whole number from 1 to 1,000,000,000"),
        (["--hp", "buffer_size=1000000000"], "replay buffer would take .* GiB, over the limit"),
        (["--hp", "batch_size=0"], "batch_size takes a whole number from 2"),
        (["--hp", "learning_rate=nan"], "learning_rate takes a finite number"),
        (["--hp", "learning_rate=inf"], "learning_rate takes a finite number"),
        (["--hp", "learning_rate=-0.001"], "learning_rate takes a finite number"),
        (["--hp", "tau=0"], r"tau takes a finite number in \(0, 1\]"),
        (["--hp", "ent_coef=auto_nan"], "ent_coef takes .* or auto_<number in that range>"),
        (["--hp", "her=true"], "her = true needs a goal env"),
        (["--hp", "n_sampled_goal=4"], "n_sampled_goal needs --hp her=true"),
    ],
)
def test_sac_values_are_checked(tmp_path, extra, match, capsys):
    _fails(_check(tmp_path, *extra, algo="sac"), match, capsys)
    assert list(tmp_path.iterdir()) == []


def test_her_starts_after_one_episode(tmp_path, capsys):
    """Hindsight relabelling samples finished episodes: learning before the first one ends would crash SB3."""
    argv = _check(tmp_path, "--hp", "learning_starts=50", env="mr/GoalReachUR5-v0", algo="sac")
    _fails(argv, r"learning_starts must be at least one episode \(200 steps\) with her", capsys)


def test_every_tuned_table_passes_its_own_checks():
    for env_id in envs.ALL_IDS:
        for algo in training.ALGORITHMS:
            config = training.RunConfig.tuned(env_id, algo)
            assert config.hyperparams == training.load_hyperparams(env_id, algo), (env_id, algo)


def test_out_is_checked_before_anything_is_built(tmp_path, capsys, monkeypatch):
    """A folder that cannot be written is refused before the env or the model is built (they take seconds)."""
    from mr_gym.envs.training import commands

    def built(*args, **kwargs):
        raise AssertionError("the env was built before --out was checked")

    monkeypatch.setattr(commands, "run_vec_env", built)
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "file").write_text("x")
    cases = {
        "/proc/mr-gym-run": "cannot be written",
        "/sys/mr-gym-run": "cannot be written",
        str(tmp_path / "loop"): "symlink that leads nowhere",
        str(tmp_path / "loop" / "run"): "symlink that leads nowhere",
        str(tmp_path / "dangling"): "symlink that leads nowhere",
        str(tmp_path / "file"): "is a file, not a folder",
        str(tmp_path / "file" / "run"): "is a file, not a folder",
        str(tmp_path / ("x" * 300)): "cannot be written",
    }
    for out, match in cases.items():
        _fails(["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", out], match, capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "file", "loop"]
    _fails(["zoo-config", "--algo", "ppo", "--out", str(tmp_path / "loop" / "ppo.yml")], "leads nowhere", capsys)
    _fails(["zoo-config", "--algo", "ppo", "--out", str(tmp_path)], "is a folder", capsys)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One small trained SAC run on mr/Reach2R-v0 (a few hundred steps)."""
    tmp = tmp_path_factory.mktemp("tiny")
    return _train(tmp, "mr/Reach2R-v0", "sac", 200)


_CONFIG = {"env": "mr/Reach2R-v0", "algo": "sac", "timesteps": 200, "seed": 0, "n_envs": 1, "env_kwargs": {},
           "hyperparams": {}}  # fmt: skip


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ("[]", "config.json is not a run config: it holds a JSON list, not an object"),
        ('"run"', "holds a JSON str"),
        ("{}", "it lacks env, algo"),
        ('{"env": "mr/Reach2R-v0"}', "it lacks algo, timesteps"),
        ({**_CONFIG, "extra": 1}, "it has extra too"),
        ({**_CONFIG, "timesteps": "200"}, "--timesteps must be a whole number"),
        ({**_CONFIG, "seed": -1}, "--seed must be a whole number from 0"),
        ({**_CONFIG, "env": ["mr/Reach2R-v0"]}, "unknown env"),
        ({**_CONFIG, "env_kwargs": []}, "env arguments must be a table"),
        ({**_CONFIG, "hyperparams": [1]}, "hyperparameters must be a table"),
        ({**_CONFIG, "hyperparams": {"gamma": float("nan")}}, "gamma takes a finite number"),
        ("[" * 100_000, "is not a readable run config"),
    ],
)
def test_broken_run_folders_are_refused(tmp_path, tiny_run, config, match, capsys):
    run = tmp_path / "run"
    run.mkdir()
    for name in ("model.zip", "state.json"):
        (run / name).write_bytes((tiny_run / name).read_bytes())
    (run / "state.json").write_text('{"status": "interrupted", "timesteps": 100}')
    (run / "config.json").write_text(config if isinstance(config, str) else json.dumps(config))
    before = sorted(p.name for p in run.iterdir())
    for argv in (["train", "--resume", str(run)], ["eval", "--run", str(run)], ["render", "--run", str(run)]):
        _fails(argv, match, capsys)
    assert sorted(p.name for p in run.iterdir()) == before  # nothing written


@pytest.mark.parametrize(
    ("state", "match"),
    [
        ("[]", "state.json is not a run state: it holds a JSON list"),
        ('{"status": 5}', "not a run state: status = 5"),
        ('{"checkpoint": "a"}', "not a run state: checkpoint = 'a'"),
        ('{"wall_seconds": NaN}', "not a run state: wall_seconds = nan"),
        ('{"checkpoint": 7}', "names .*model_7_steps.zip, which is missing"),
    ],
)
def test_broken_run_states_are_refused(tmp_path, tiny_run, state, match, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_bytes((tiny_run / "config.json").read_bytes())
    (run / "state.json").write_text(state)
    _fails(["train", "--resume", str(run)], match, capsys)


def test_eval_checks_the_models_spaces(tmp_path, tiny_run, capsys):
    """A model whose observation size is not its config's env's is refused with both shapes named."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_bytes((tiny_run / "model.zip").read_bytes())
    config = json.loads((tiny_run / "config.json").read_text())
    config["env"] = "mr/Reach3R-v0"
    (run / "config.json").write_text(json.dumps(config))
    match = r"model.zip takes observations Box\(\d+,\), but its config's env mr/Reach3R-v0 .* gives Box\(\d+,\)"
    _fails(["eval", "--run", str(run), "--episodes", "1"], match, capsys)
    _fails(["render", "--run", str(run)], match, capsys)
    (run / "state.json").write_text('{"status": "interrupted", "timesteps": 100}')
    _fails(["train", "--resume", str(run)], match, capsys)
    assert sorted(p.name for p in run.iterdir()) == ["config.json", "model.zip", "state.json"]
