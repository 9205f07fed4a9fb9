"""Run every benchmark; write ``benchmarks/RESULTS.md`` and the measured blocks of ``README.md`` and ``docs/*.md``
from the same numbers (:mod:`benchmarks.results`).

    python -m benchmarks [--ik-targets 1000] [--training RUN ...] [--no-docs]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

from mr_gym import envs
from mr_gym.envs import baselines

from . import (
    dynamics,
    envs_speed,
    identification,
    ik,
    parametric,
    randomization,
    results,
    robustness,
    scaling,
    training_load,
    training_results,
    urdf_arms,
    vector_threads,
    warm_start,
)

HERE = Path(__file__).resolve().parent


def _training(runs) -> list[dict] | None:
    """The run folders of PPO on ``mr/Reach2R-v0`` among ``runs`` (default ``runs/reach2r-ppo-s*``), one group."""
    runs = runs if runs is not None else sorted((results.ROOT / "runs").glob("reach2r-ppo-s*"))
    runs = [r for r in runs if (r / "results.json").exists()]
    groups = [g for g in training_results.group(runs) if (g[0]["config"]["env"], g[0]["config"]["algo"])
              == ("mr/Reach2R-v0", "ppo")]  # fmt: skip
    return groups[0] if groups else None


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--ik-targets", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per baseline evaluation")
    ap.add_argument("--training", nargs="*", type=Path, metavar="RUN",
                    help="run folders of PPO on mr/Reach2R-v0 for the headline (default: runs/reach2r-ppo-s*)")  # fmt: skip
    ap.add_argument("--no-docs", "--no-readme", action="store_true", help="write RESULTS.md only")
    args = ap.parse_args(argv)
    dyn_text, build_text, dyn = dynamics.run()
    env_text, env = envs_speed.run()
    threads_text, threads = vector_threads.run()
    warm_text, warm = warm_start.run()
    base = baselines.results(envs.ENV_IDS, args.episodes)
    arms_text, arms = urdf_arms.run(args.episodes)
    ik_text, iks = ik.run(args.ik_targets)
    scale_text, scale = scaling.run()
    load_text, load = training_load.run()
    param_text, param = parametric.run()
    random_text, random = randomization.run()
    ident_text, ident = identification.run()
    robust_text, robust = robustness.run(args.episodes)
    blocks = {
        "headline": results.headline(dyn, env, iks, _training(args.training)),
        "dynamics": dyn_text,
        "build": build_text,
        "envs": env_text,
        "threads": threads_text,
        "warm_start": warm_text,
        "baselines": "Final error: the tip's distance to the target (m) or the largest joint tracking error (rad) "
        "at the last step.\n\n" + baselines.table(base),
        "urdf_arms": arms_text,
        "ik": ik_text,
        "scaling": scale_text,
        "training_load": load_text,
        "parametric": param_text,
        "randomization": random_text,
        "identification": ident_text,
        "robustness": robust_text,
        "targets": results.targets(
            dyn,
            env,
            base,
            iks,
            scale,
            threads,
            warm,
            load,
            arms,
            extra=results.parameter_targets(param, random, ident, robust),
        ),
    }
    blocks = {k: results.block(k, v) for k, v in blocks.items()}
    parts = [
        "# mr-gym benchmark results",
        f"Written by `python -m benchmarks` on {time.strftime('%Y-%m-%d')}, "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}. "
        "Every row is measured side by side in the same run; compare ratios, not absolute times.",
        "## Headline",
        blocks["headline"],
        "## Dynamics (`python -m benchmarks.dynamics`)",
        blocks["dynamics"],
        blocks["build"],
        "## Environments (`python -m benchmarks.envs_speed`)",
        blocks["envs"],
        "### Threads, quiet and contended (`python -m benchmarks.vector_threads`)",
        blocks["threads"],
        "### Warm start (`python -m benchmarks.warm_start`)",
        blocks["warm_start"],
        "## Model-based baselines (`python -m mr_gym.envs.baselines`)",
        blocks["baselines"],
        "### Every arm of example-robot-data's arm set (`python -m benchmarks.urdf_arms`)",
        blocks["urdf_arms"],
        "## Inverse kinematics (`python -m benchmarks.ik`)",
        blocks["ik"],
        "## Scaling with the arm (`python -m benchmarks.scaling`)",
        blocks["scaling"],
        "## Training beside other work (`python -m benchmarks.training_load`)",
        blocks["training_load"],
        "## The model as a function of its parameters (`python -m benchmarks.parametric`)",
        blocks["parametric"],
        "### Randomized environments (`python -m benchmarks.randomization`)",
        blocks["randomization"],
        "### Identification (`python -m benchmarks.identification`)",
        blocks["identification"],
        "### Randomized training and identified models on perturbed arms (`python -m benchmarks.robustness`)",
        blocks["robustness"],
        "## Targets",
        blocks["targets"],
    ]
    text = "\n\n".join(parts) + "\n"
    (HERE / "RESULTS.md").write_text(text)
    print(text)
    if not args.no_docs:
        done = results.sync_docs(blocks)
        for page, names in done.items():
            print(f"{page}: blocks rewritten: {', '.join(names)}")
        if not done:
            print("no page holds a results block")


if __name__ == "__main__":
    main()
