"""A run keeps the model of its learning curve's best point (``best_model.zip``, ``best.json``), evaluates it on the
final episodes beside the last model, and ``mr-gym eval/render --best`` use it; a resume keeps it only if it is
not newer than the model the resume loads."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest

from benchmarks.training_results import row
from mr_gym.envs import baselines, cli, training
from mr_gym.envs.training.callbacks import better
from mr_gym.envs.training.commands import _best, _resumed_best
from mr_gym.envs.training.evaluation import deterministic_policy
from mr_gym.envs.training.rundir import read_config
from mr_gym.envs.training.vecenv import training_env_kwargs

pytestmark = pytest.mark.xdist_group("best_model")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("best") / "ppo"
    cli.main(["train", "--env", "mr/Reach2R-v0", "--algo", "ppo", "--timesteps", "4096", "--n-envs", "16",
              "--hp", "n_steps=32", "--hp", "batch_size=128", "--out", str(out), "--eval-episodes", "6",
              "--curve-points", "4", "--curve-episodes", "8", "--no-progress"])  # fmt: skip
    return out


def _fails(argv, match, capsys):
    """One line ``mr-gym: ...`` naming ``match`` on stderr, and exit status 2."""
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and match in err and err.count("\n") == 1, err


def test_better_is_success_then_return():
    assert better({"success_rate": 0.1, "mean_return": -9.0}, None)
    assert better({"success_rate": 0.5, "mean_return": -9.0}, {"success_rate": 0.4, "mean_return": 5.0})
    assert better({"success_rate": 0.5, "mean_return": -1.0}, {"success_rate": 0.5, "mean_return": -2.0})
    assert not better({"success_rate": 0.5, "mean_return": -2.0}, {"success_rate": 0.5, "mean_return": -2.0})
    assert not better({"success_rate": 0.3, "mean_return": 9.0}, {"success_rate": 0.5, "mean_return": -2.0})


def test_the_best_point_and_its_model_are_kept(run):
    """best.json is the curve's best point (the first of equals), and best_model.zip is the model that scored
    it: evaluated again on the curve's own seeds, it gives that point's numbers."""
    points = json.loads((run / "curve.json").read_text())
    assert len(points) >= 4
    top = max((p["success_rate"], p["mean_return"]) for p in points)
    first_top = next(p for p in points if (p["success_rate"], p["mean_return"]) == top)
    best = json.loads((run / "best.json").read_text())
    assert best == first_top
    config, model = training.load_run(run, best=True)
    again = baselines.evaluate(config.env, deterministic_policy(model), episodes=8, seed=config.seed + 10_000,
                               batched=True, **training_env_kwargs(config.env_kwargs))  # fmt: skip
    assert again["success_rate"] == best["success_rate"]
    assert again["mean_return"] == pytest.approx(best["mean_return"], rel=1e-6)
    results = json.loads((run / "results.json").read_text())
    assert results["best"]["timesteps"] == best["timesteps"]
    assert results["best"]["curve_success_rate"] == best["success_rate"]


def test_the_best_model_is_evaluated_on_the_final_episodes(run):
    """Where the best point is not the last, the best model is loaded and run on the final evaluation's
    episodes: the same row ``mr-gym eval --run RUN --best`` prints."""
    config = read_config(run / "config.json")
    best = json.loads((run / "best.json").read_text())
    got = _best(config, run, training.TrainOptions(eval_episodes=6), best, [{"policy": "final"}], final=False)
    assert got["timesteps"] == best["timesteps"] and got["evaluation"]["policy"] == "trained" and not got["final"]
    assert got["evaluation"] == training.evaluate_run(run, episodes=6, best=True)[0]
    final = _best(config, run, training.TrainOptions(), best, [{"policy": "final"}], final=True)
    assert final["evaluation"] == {"policy": "final"} and final["final"]
    assert _best(config, run, training.TrainOptions(), None, [], final=False) is None


def test_a_best_point_of_the_last_rollout_is_not_the_final_model(run):
    """This run's curve points fall on the last step of a rollout, before that rollout's update: the last
    point has the final model's steps but not its weights, so the best model is evaluated as itself even when it
    is that point (results.json's row is ``mr-gym eval --best``'s on the same episodes)."""
    points = json.loads((run / "curve.json").read_text())
    config = json.loads((run / "config.json").read_text())
    assert points[-1]["timesteps"] == config["timesteps"]  # no point recorded after the last update
    results = json.loads((run / "results.json").read_text())
    assert results["best"]["final"] is False
    assert results["best"]["evaluation"] == training.evaluate_run(run, episodes=6, best=True)[0]


def test_eval_and_render_take_the_best_model(run, capsys):
    assert cli.main(["eval", "--run", str(run), "--episodes", "2", "--best"]) == 0
    assert "trained" in capsys.readouterr().out
    assert cli.main(["render", "--run", str(run), "--best"]) == 0
    assert (run / "best_policy.gif").stat().st_size > 1000
    _fails(
        ["eval", "--run", str(run), "--best", "--checkpoint", "5"], "--best and --checkpoint name two models", capsys
    )


def test_a_run_without_a_best_model_says_so(run, tmp_path, capsys):
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("config.json", "model.zip"):
        (bare / name).write_bytes((run / name).read_bytes())
    _fails(["eval", "--run", str(bare), "--best", "--episodes", "1"], "has no best model yet", capsys)


def test_a_resume_keeps_the_best_only_if_it_is_not_newer_than_its_model(run, tmp_path):
    out = tmp_path / "resumed"
    out.mkdir()
    for name in ("best.json", "best_model.zip"):
        (out / name).write_bytes((run / name).read_bytes())
    best = json.loads((out / "best.json").read_text())
    assert _resumed_best(out, best["timesteps"]) == best
    assert _resumed_best(out, best["timesteps"] - 1) is None  # a best of training the resume repeats
    assert not (out / "best.json").exists() and not (out / "best_model.zip").exists()
    for damaged in ('{"timesteps": "x"}', "{ not json", "[]"):
        (out / "best.json").write_text(damaged)
        assert _resumed_best(out, 10**9) is None and not (out / "best.json").exists()


def test_the_training_table_shows_a_best_model_that_is_not_the_last():
    def result(seed, final, best, best_steps):
        rows = [{"policy": "trained", "success_rate": final}, {"policy": "model-based", "success_rate": 1.0},
                {"policy": "random", "success_rate": 0.0}]  # fmt: skip
        config = {"env": "mr/Reach2R-v0", "algo": "ppo", "timesteps": 100, "seed": seed, "n_envs": 1,
                  "env_kwargs": {}, "hyperparams": {}}  # fmt: skip
        return {"config": config, "evaluation": rows, "wall_seconds": 60.0, "run": SimpleNamespace(name=f"r-s{seed}"),
                "curve": [{"timesteps": 100, "seconds": 1.0, "success_rate": final}],
                "best": {"timesteps": best_steps, "final": best_steps == 100, "evaluation": {"success_rate": best}}}  # fmt: skip

    text = row([result(0, 0.1, 0.5, 50), result(1, 0.3, 0.7, 100)])
    assert "**20 % (10–30)**; the curve's best model: **60 % (50–70)**" in text
    assert "best model" not in row([result(0, 0.1, 0.1, 100)])  # the final model is the best
    assert "best model" not in row([result(0, 0.0, 0.0, 50)])  # another model, the same success
