"""Run every benchmark; write ``benchmarks/RESULTS.md`` and the measured blocks of ``README.md`` and ``docs/*.md``
from the same numbers (:mod:`benchmarks.results`).

    python -m benchmarks [--ik-targets 1000] [--training RUN ...] [--no-docs]
    python -m benchmarks --only parametric randomization derivatives tasks envs scaling

``--only`` runs the named benchmarks alone and rewrites their blocks and their rows of the targets table (``envs``:
the headline's env row too), the rest of ``RESULTS.md`` kept (a machine without the trained runs the robustness and training rows read, say).
"""

from __future__ import annotations

import argparse
import platform
import re
import time
from pathlib import Path

from mr_gym import envs
from mr_gym.envs import baselines

from . import (
    derivatives,
    dynamics,
    envs_speed,
    identification,
    ik,
    parametric,
    randomization,
    results,
    robustness,
    sb3_adapter,
    scaling,
    tasks,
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


#: the benchmarks ``--only`` runs: name -> (run, the rows of the targets table from its numbers)
ONLY = {
    "parametric": (parametric.run, lambda r: results.parameter_targets(r, {}, {}, {})),
    "randomization": (randomization.run, lambda r: results.parameter_targets({}, r, {}, {})),
    "identification": (identification.run, lambda r: results.parameter_targets({}, {}, r, {})),
    "derivatives": (derivatives.run, results.derivative_targets),
    "tasks": (tasks.run, results.task_targets),
    "sb3_adapter": (sb3_adapter.run, results.adapter_targets),
    "envs": (envs_speed.run, results.env_targets),
    "scaling": (scaling.run, results.scaling_targets),
}


def only(names, docs: bool = True):
    """Run the benchmarks ``names`` (:data:`ONLY`) and rewrite their blocks of ``RESULTS.md`` (and the pages that
    hold them) and their rows of the targets block."""
    path = HERE / "RESULTS.md"
    text = path.read_text()
    blocks, rows, numbers_of = {}, [], {}
    for name in names:
        run, targets_of = ONLY[name]
        body, numbers = run()
        blocks[name] = results.block(name, body)
        rows += targets_of(numbers)
        numbers_of[name] = numbers
    current = re.search(r"<!-- results:targets -->\n(.*?)<!-- /results -->", text, re.S)
    blocks["targets"] = results.block("targets", results.merge_targets(current[1], rows))
    if "envs" in numbers_of:  # the headline's env row is envs_speed's number too
        head = re.search(r"<!-- results:headline -->\n(.*?)<!-- /results -->", text, re.S)
        row = results.headline_env_row(numbers_of["envs"])
        blocks["headline"] = results.block("headline", results.with_headline_row(head[1], row))
    for name, new in blocks.items():
        pattern = re.compile(rf"<!-- results:{name} -->\n.*?<!-- /results -->", re.S)
        if not pattern.search(text):
            raise SystemExit(f"{path} has no block {name!r}: run the whole of python -m benchmarks once")
        text = pattern.sub(lambda _m, new=new: new, text)
    path.write_text(text)
    print(text)
    if docs:
        for page, done in results.sync_docs(blocks).items():
            print(f"{page}: blocks rewritten: {', '.join(done)}")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--ik-targets", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per baseline evaluation")
    ap.add_argument("--training", nargs="*", type=Path, metavar="RUN",
                    help="run folders of PPO on mr/Reach2R-v0 for the headline (default: runs/reach2r-ppo-s*)")  # fmt: skip
    ap.add_argument("--no-docs", "--no-readme", action="store_true", help="write RESULTS.md only")
    ap.add_argument("--only", nargs="+", choices=sorted(ONLY), metavar="NAME",
                    help=f"run only these benchmarks ({', '.join(sorted(ONLY))}) and rewrite their blocks")  # fmt: skip
    args = ap.parse_args(argv)
    if args.only:
        return only(args.only, docs=not args.no_docs)
    dyn_text, build_text, dyn = dynamics.run()
    env_text, env = envs_speed.run()
    threads_text, threads = vector_threads.run()
    warm_text, warm = warm_start.run()
    adapter_text, adapter = sb3_adapter.run()
    base = baselines.results(envs.ENV_IDS, args.episodes)
    arms_text, arms = urdf_arms.run(args.episodes)
    ik_text, iks = ik.run(args.ik_targets)
    scale_text, scale = scaling.run()
    load_text, load = training_load.run()
    param_text, param = parametric.run()
    random_text, random = randomization.run()
    ident_text, ident = identification.run()
    robust_text, robust = robustness.run(args.episodes)
    deriv_text, deriv = derivatives.run()
    task_text, task = tasks.run(args.episodes)
    blocks = {
        "headline": results.headline(dyn, env, iks, _training(args.training)),
        "dynamics": dyn_text,
        "build": build_text,
        "envs": env_text,
        "threads": threads_text,
        "warm_start": warm_text,
        "sb3_adapter": adapter_text,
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
        "derivatives": deriv_text,
        "tasks": task_text,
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
            extra=results.parameter_targets(param, random, ident, robust)
            + results.derivative_targets(deriv)
            + results.task_targets(task)
            + results.adapter_targets(adapter),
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
        "### Through stable-baselines3's VecEnv (`python -m benchmarks.sb3_adapter`)",
        blocks["sb3_adapter"],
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
        "## Derivatives and trajectory optimisation (`python -m benchmarks.derivatives`)",
        blocks["derivatives"],
        "## Tasks: full-pose reaching and swing-up (`python -m benchmarks.tasks`)",
        blocks["tasks"],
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
