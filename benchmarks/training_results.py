"""The README's training-results table from ``mr-gym train`` run folders, seeds of one run in one row.

    python -m benchmarks.training_results runs/reach2r-ppo-s0 runs/reach2r-ppo-s1 runs/reach2r-ppo-s2 \\
        --docs docs/training --compare runs/reach2r-sac runs/reach2r-ppo-s0 --compare-name reach2r-sac-vs-ppo

Runs whose ``config.json`` differ only in the seed are one row: the trained policy's success rate over its
100 seeded evaluation episodes (mean, and the range over the seeds), the time to 90 % success on the learning
curve (training seconds, evaluations not counted; and environment steps), the wall time of the whole run, the
model-based baseline and a random policy on the same episodes (all from the runs' ``results.json`` and
``curve.json``; beside it the learning curve's best models' success on the same episodes, where one is another
model with another success), and the command that trained them (rebuilt from ``config.json``; ``--seed S`` for each
seed). ``--docs`` copies each row's first learning curve and policy GIF there; ``--compare`` draws the given
runs' curves on one plot, against steps and against seconds.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
from pathlib import Path

from mr_gym.envs.training import plot_curves, time_to, train_command


def _load(run: Path) -> dict:
    res = json.loads((run / "results.json").read_text())
    res["curve"] = json.loads((run / "curve.json").read_text()) if (run / "curve.json").exists() else []
    res["run"] = run
    return res


def group(runs) -> list[list[dict]]:
    """The runs, grouped by their config without the seed (in the order first seen)."""
    groups: dict = {}
    for res in map(_load, runs):
        key = json.dumps({k: v for k, v in res["config"].items() if k != "seed"}, sort_keys=True)
        groups.setdefault(key, []).append(res)
    return list(groups.values())


def spread(values, fmt, unit="") -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "—"
    mean = statistics.fmean(values)
    if len(values) == 1:
        return f"{fmt.format(mean)}{unit}"
    return f"{fmt.format(mean)}{unit} ({fmt.format(min(values))}–{fmt.format(max(values))})"


def reached(results: list[dict], success: float = 0.9) -> dict:
    """Seeds of one run: each one's time to ``success`` on its learning curve (``None``: never), the command
    that trained them (``--seed S`` for several seeds) and the seeds."""
    first = results[0]
    config = first["config"]
    points = [time_to(res["curve"], success) for res in results]
    seeds = sorted(res["config"]["seed"] for res in results)
    command = train_command(config, "runs/" + first["run"].name)
    if len(results) > 1:
        command = command.replace(f"--seed {config['seed']}", "--seed S").replace(f"-s{config['seed']}", "-sS")
    return {"seconds": [r["seconds"] if r else None for r in points],
            "steps": [r["timesteps"] if r else None for r in points],
            "never": sum(r is None for r in points), "command": command, "seeds": seeds}  # fmt: skip


def row(results: list[dict]) -> str:
    first = results[0]
    config = first["config"]
    by = [{r["policy"]: r for r in res["evaluation"]} for res in results]
    r90 = reached(results)
    to_90 = spread(r90["seconds"], "{:.0f}", " s") + " / "
    to_90 += spread([s / 1e6 if s else None for s in r90["steps"]], "{:.2f}", " M")
    if r90["never"]:
        to_90 += f"; {r90['never']} of {len(results)} never"
    seeds = r90["seeds"]
    cell = f"`{r90['command']}`" + (f" (S = {', '.join(map(str, seeds))})" if len(results) > 1 else "")
    success = spread([100 * b["trained"]["success_rate"] for b in by], "{:.0f}", " %")
    bests = [res.get("best") for res in results]
    # where a seed's best model is another model with another success (results.json of before "final" was kept:
    # the best is the final model if it is the curve's last point)
    if all(bests) and any(not b.get("final", b["timesteps"] == res["curve"][-1]["timesteps"])
                          and b["evaluation"]["success_rate"] != f["trained"]["success_rate"]
                          for b, res, f in zip(bests, results, by)):  # fmt: skip
        best = spread([100 * b["evaluation"]["success_rate"] for b in bests], "{:.0f}", " %")
        success += f"**; the curve's best model: **{best}"
    b, r = by[0]["model-based"], by[0]["random"]
    algo = config["algo"].upper() + (" + HER" if config["hyperparams"].get("her") else "")
    return (
        f"| `{config['env']}` | {algo} | {config.get('n_envs', 1)} | {config['timesteps']:,} | {len(results)} "
        f"| **{success}** | {to_90} | {spread([res['wall_seconds'] / 60 for res in results], '{:.1f}', ' min')} "
        f"| {100 * b['success_rate']:.0f} % | {100 * r['success_rate']:.0f} % | {cell} |"
    )


HEADER = (
    "| env | algorithm | envs | steps | seeds | trained: success (range) | time to 90 %: seconds / steps "
    "| wall time | model-based | random | command |\n|---|---|---|---|---|---|---|---|---|---|---|"
)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", type=Path)
    ap.add_argument("--docs", type=Path, help="copy learning_curve.png and policy.gif to DOCS/<run name>.*")
    ap.add_argument("--compare", nargs="+", type=Path, help="runs whose curves share one plot")
    ap.add_argument("--compare-name", default="comparison", help="the plot's file name in --docs (no suffix)")
    args = ap.parse_args(argv)
    print(HEADER)
    for results in group(args.runs):
        print(row(results))
        if args.docs:
            args.docs.mkdir(parents=True, exist_ok=True)
            run = results[0]["run"]
            for src, suffix in (("learning_curve.png", ".png"), ("policy.gif", ".gif")):
                if (run / src).exists():
                    shutil.copyfile(run / src, args.docs / f"{run.name}{suffix}")
    if args.compare:
        curves = {}
        for run in args.compare:
            res = _load(run)
            c = res["config"]
            curves[f"{c['algo'].upper()}, {c.get('n_envs', 1)} env(s), seed {c['seed']}"] = res["curve"]
        out = (args.docs or Path(".")) / f"{args.compare_name}.png"
        envs = sorted({_load(run)["config"]["env"] for run in args.compare})
        plot_curves(
            curves, out, title=f"{', '.join(envs)}: " + " vs ".join(dict.fromkeys(k.split(",")[0] for k in curves))
        )
        print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
