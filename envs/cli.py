"""``mr-gym``: train, evaluate and render stable-baselines3 agents on mr-gym's environments.

    mr-gym train --env mr/Reach2R-v0 --algo sac --timesteps 50000 --seed 0 --out runs/reach2r-sac
    mr-gym train --resume runs/reach2r-sac     # after Ctrl-C or a crash: on to the run's total steps
    mr-gym train --env mr/ReachUR5-v0 --algo ppo --out runs/r --randomize payload_mass=[0,3]   # domain randomization
    mr-gym train --env mr/PendubotSwingUp-v0 --algo ar-eapo --out runs/p --curriculum start=4   # stronger motors first
    mr-gym train --check --env mr/Reach2R-v0 --algo ppo --out runs/x   # check and build everything, write nothing
    mr-gym eval --run runs/reach2r-sac [--episodes 100] [--checkpoint STEPS | --best]
    mr-gym render --run runs/reach2r-sac [--gif runs/reach2r-sac/policy.gif] [--best]
    mr-gym zoo-config --algo ppo --out ppo.yml   # rl-zoo3 hyperparameters from the tuned ones
    mr-gym demo

This module only parses the command line into :mod:`mr_gym.envs.training`'s types. Bad input — an argument
argparse refuses, or a run that cannot be done — is one line ``mr-gym: ...`` on stderr and exit status 2, with
nothing written (an interrupted run: 130, after saving it). Tuned defaults per env and algorithm are in
``envs/hyperparams.toml``.
"""

from __future__ import annotations

import argparse
import sys

from . import ALL_IDS
from .training import ALGORITHMS, RunConfig, RunError, RunInterrupted, TrainOptions, parse_pairs

__all__ = ["main", "parser"]


class _Parser(argparse.ArgumentParser):
    """``argparse`` with the CLI's one-line refusal (``mr-gym: train: argument --seed: invalid int value: 'x'``)
    in place of its usage text; subcommands' parsers are of this class too."""

    def error(self, message):
        where = self.prog.removeprefix("mr-gym").strip()
        _refuse(f"{where + ': ' if where else ''}{message} (see {self.prog} --help)")


#: the characters ``str.splitlines`` breaks a line at
_LINE_BREAKS = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"


def _refuse(message: str, status: int = 2):
    """The one line ``mr-gym: MESSAGE`` on stderr (any line break in it written as its escape, ``\\n``), then
    exit ``status``."""
    for c in _LINE_BREAKS:
        message = message.replace(c, repr(c)[1:-1])
    print("mr-gym: " + message, file=sys.stderr)
    raise SystemExit(status) from None


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="mr-gym", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train an agent; writes a run folder")
    t.add_argument("--env", help=f"one of {', '.join(ALL_IDS)}")
    t.add_argument("--algo", help=f"one of {', '.join(ALGORITHMS)}")
    t.add_argument("--timesteps", type=int, help="total environment steps (default: the tuned value)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", help="the run folder")
    t.add_argument("--resume", metavar="RUN", help="continue an interrupted run folder to its total steps")
    t.add_argument("--n-envs", type=int, help="arms trained on at once; > 1 is the batched physics (SB3VecEnv); "
                   "default: the tuned value (PPO: hundreds; SAC, TD3: 1)")  # fmt: skip
    t.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE", help="override a hyperparameter")
    t.add_argument("--env-kwarg", action="append", default=[], metavar="KEY=VALUE",
                   help="an env argument, e.g. gravity_compensation=true")  # fmt: skip
    t.add_argument("--randomize", action="append", default=[], metavar="FIELD=VALUE",
                   help="randomize the arm each episode, e.g. payload_mass=[0,3] (docs/environments.md)")  # fmt: skip
    t.add_argument("--curriculum", action="append", default=[], metavar="FIELD=VALUE",
                   help="a torque curriculum: start=4 trains with 4 times the torque limits first, weakened to "
                        "the env's as the policy succeeds (fields start, factor, threshold, every, episodes, back_off, "
                        "stop; start=1: none; docs/training.md)")  # fmt: skip
    t.add_argument("--eval-episodes", type=int, default=100)
    t.add_argument("--curve-points", type=int, default=20, help="learning-curve evaluations during training")
    t.add_argument("--curve-episodes", type=int, default=100,
                   help="seeded episodes each (run at once in a vector env)")  # fmt: skip
    t.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest for small networks)")
    t.add_argument("--force", action="store_true", help="overwrite a run folder that holds this same run")
    t.add_argument("--check", action="store_true",
                   help="check everything and build the env and model, then exit 0 without training or writing")  # fmt: skip
    t.add_argument("--no-progress", action="store_true")
    e = sub.add_parser("eval", help="evaluate a trained run beside the baseline and a random policy")
    e.add_argument("--run", required=True)
    e.add_argument("--episodes", type=int, default=100)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--checkpoint", type=int, metavar="STEPS", help="evaluate checkpoints/model_STEPS_steps.zip")
    e.add_argument("--best", action="store_true", help="evaluate best_model.zip (the learning curve's best point)")
    r = sub.add_parser("render", help="write a GIF of a trained policy")
    r.add_argument("--run", required=True)
    r.add_argument("--gif")
    r.add_argument("--best", action="store_true", help="the learning curve's best model (RUN/best_policy.gif)")
    z = sub.add_parser("zoo-config", help="write rl-zoo3 hyperparameters (YAML) from the tuned ones")
    z.add_argument("--algo", required=True, help=f"one of {', '.join(ALGORITHMS)}")
    z.add_argument("--out", required=True, help="the YAML file, e.g. ppo.yml")
    z.add_argument("--randomize", action="append", default=[], metavar="FIELD=VALUE",
                   help="every entry's env_kwargs randomize the arm, e.g. payload_mass=[0,3]")  # fmt: skip
    sub.add_parser("demo", help="the main job: models, environments, speed")
    return ap


def _options(args) -> TrainOptions:
    return TrainOptions(
        eval_episodes=args.eval_episodes, curve_points=args.curve_points, curve_episodes=args.curve_episodes,
        threads=args.threads, progress=not args.no_progress, force=args.force,
    )  # fmt: skip


def _env_kwargs(args) -> dict:
    """``--env-kwarg`` items, with the ``--randomize`` items over the fields of its ``randomize`` table."""
    env_kwargs = parse_pairs(getattr(args, "env_kwarg", []), "--env-kwarg")
    if args.randomize:
        given = env_kwargs.get("randomize") or {}
        if not isinstance(given, dict):
            raise RunError(f"--env-kwarg randomize must be a table of fields to go with --randomize; got {given!r}")
        env_kwargs["randomize"] = {**given, **parse_pairs(args.randomize, "--randomize")}
    return env_kwargs


def _run(args) -> None:
    from . import training

    if args.cmd == "train" and args.resume:
        given = [f"--{f}" for f in ("env", "algo", "out") if getattr(args, f) is not None]
        given += [
            f"--{f.replace('_', '-')}" for f in ("hp", "env_kwarg", "randomize", "curriculum") if getattr(args, f)
        ]
        if given:
            raise RunError(f"--resume continues a run as its config.json says; drop {', '.join(given)}")
        training.resume(args.resume, _options(args), check=args.check)
        if args.check:
            print(f"mr-gym: --resume {args.resume} checked; nothing written")
    elif args.cmd == "train":
        missing = [f"--{f}" for f in ("env", "algo", "out") if getattr(args, f) is None]
        if missing:
            raise RunError(f"train needs {', '.join(missing)} (or --resume RUN)")
        config = RunConfig.tuned(
            args.env, args.algo, overrides=parse_pairs(args.hp, "--hp"), timesteps=args.timesteps, seed=args.seed,
            n_envs=args.n_envs, env_kwargs=_env_kwargs(args), curriculum=parse_pairs(args.curriculum, "--curriculum"),
        )  # fmt: skip
        training.train(config, args.out, _options(args), check=args.check)
        if args.check:
            print(f"mr-gym: checked; nothing written. {training.train_command(config, args.out)}")
    elif args.cmd == "eval":
        from .baselines import table

        print(table(training.evaluate_run(args.run, args.episodes, args.seed, args.checkpoint, args.best)))
    elif args.cmd == "render":
        print(f"wrote {training.render_run(args.run, args.gif, args.best)}")
    elif args.cmd == "zoo-config":
        from .training.zoo import write_zoo_config

        print(f"wrote {write_zoo_config(args.algo, args.out, _env_kwargs(args))}")
    else:
        from mr_gym.demo import main as demo

        demo()


def main(argv=None) -> int:
    """The console script: 0 on success; bad input exits with status 2 after one line ``mr-gym: ...`` on stderr."""
    args = parser().parse_args(argv)
    try:
        _run(args)
    except RunError as e:
        _refuse(str(e), 130 if isinstance(e, RunInterrupted) else 2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
