"""The README's training-results table from ``mr-gym train`` run folders.

    python benchmarks/training_results.py runs/reach2r-sac runs/goalreachur5-sac-her [--docs docs/training]

Each row: env, algorithm, timesteps, wall time, success rate and mean return of
the trained policy over its 100 seeded evaluation episodes beside the
model-based baseline and a random policy on the same episodes (all read from
the run's ``results.json``), and the exact command that trained it (rebuilt from
``config.json``: hyperparameters that differ from ``envs/hyperparams.toml`` become
``--hp`` flags). With ``--docs`` each run's learning curve and policy GIF are
copied there for the README to show.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from mr_gym.envs.training import train_command


def row(run: Path) -> str:
    res = json.loads((run / "results.json").read_text())
    config = res["config"]
    by = {r["policy"]: r for r in res["evaluation"]}
    t, b, r = by["trained"], by["model-based"], by["random"]

    def cell(x):
        return f"{100 * x['success_rate']:.0f} % / {x['mean_return']:.1f}"

    return (
        f"| `{config['env']}` | {config['algo'].upper()}{' + HER' if config['hyperparams'].get('her') else ''} "
        f"| {config['timesteps']:,} | {res['wall_seconds'] / 60:.1f} min | {cell(t)} | {cell(b)} | {cell(r)} "
        f"| `{train_command(config, 'runs/' + run.name)}` |"
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--docs", type=Path, help="copy learning_curve.png and policy.gif to DOCS/<run name>.*")
    args = ap.parse_args(argv)
    print("| env | algorithm | steps | wall time | trained: success / return | model-based | random | command |")
    print("|---|---|---|---|---|---|---|---|")
    for run in args.runs:
        print(row(run))
        if args.docs:
            args.docs.mkdir(parents=True, exist_ok=True)
            for src, suffix in (("learning_curve.png", ".png"), ("policy.gif", ".gif")):
                if (run / src).exists():
                    shutil.copyfile(run / src, args.docs / f"{run.name}{suffix}")


if __name__ == "__main__":
    main()
