"""Run every benchmark; write ``benchmarks/RESULTS.md`` and the README's measured blocks from the same numbers.

    python benchmarks/run_all.py [--ik-targets 1000] [--no-readme]

Each table is a block ``<!-- results:NAME -->`` ... ``<!-- /results -->``; the README holds the same
blocks and this script rewrites them, so the README quotes nothing by hand (a test checks the two agree).
"""

from __future__ import annotations

import argparse
import platform
import re
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE)]

import dynamics  # noqa: E402
import envs_speed  # noqa: E402
import ik  # noqa: E402
import scaling  # noqa: E402
import vector_threads  # noqa: E402

from mr_gym import envs  # noqa: E402
from mr_gym.envs import baselines  # noqa: E402

README = HERE.parent / "README.md"


def block(name: str, text: str) -> str:
    return f"<!-- results:{name} -->\n{text.strip()}\n<!-- /results -->"


def targets(dyn: dict, env: dict, base: list[dict], iks: dict, scale: dict, threads: dict) -> str:
    """Each target beside what this run measured."""
    fd = dyn["forward dynamics"]
    per_state = dyn["forward dynamics, batch"]["ours_us_per_state"]
    cold, warm = dyn["build"]["cold"]["first_call"], dyn["build"]["warm"]["seconds"]
    worst = min(r["success_rate"] for r in base if r["policy"] == "model-based")
    rows = [
        ("UR5 forward dynamics vs pinocchio `aba`", "<= 1.0x", fd["ours_us"] / fd["pinocchio_us"], "{:.2f}x"),
        ("UR5 forward dynamics vs the library", ">= 1000x", fd["mr_us"] / fd["ours_us"], "{:,.0f}x"),
        ("UR5 batch of 1024 vs `aba`, per state", "<= 0.3x", per_state / fd["pinocchio_us"], "{:.2f}x"),
        ("UR5 cold: derived and forward dynamics compiled", "<= 60 s", cold, "{:.1f} s"),
        ("UR5 warm load", "<= 1 s", warm, "{:.2f} s"),
        ("`mr/Reach2R-v0` vs Reacher-v5", ">= 3x", env["mr/Reach2R-v0"], "{:.1f}x"),
        ("`mr/ReachUR5-v0` vs Reacher-v5", ">= 2x", env["mr/ReachUR5-v0"], "{:.1f}x"),
        ("`mr/Reach2R-v0`, 1024 envs, vs Reacher-v5", ">= 100x", env["mr/Reach2R-v0 x1024"], "{:.0f}x"),
        ("`mr/ReachUR5-v0`, 1024 envs, vs Reacher-v5", ">= 30x", env["mr/ReachUR5-v0 x1024"], "{:.0f}x"),
        ("UR5 IK solved within 1e-7 (random targets and guesses)", ">= 99.9 %", 100 * iks["ur5"]["solved"], "{:.1f} %"),
        ("UR5 IK, median time a solve", "<= 50 µs", iks["ur5"]["median_us"], "{:.0f} µs"),
        ("Panda IK solved within 1e-7, within its joint limits", ">= 99.9 %", 100 * iks["panda"]["solved"], "{:.1f} %"),
        ("Panda IK, median time a solve", "<= 50 µs", iks["panda"]["median_us"], "{:.0f} µs"),
        ("UR5 closed form: every branch solves its pose", ">= 100 %", 100 * iks["ur5"]["analytic_solved"], "{:.1f} %"),
        (
            "UR5 closed form, median time a pose (all branches)",
            "<= 50 µs",
            iks["ur5"]["analytic_median_us"],
            "{:.0f} µs",
        ),
        ("model-based baselines, worst env", ">= 99 %", 100 * worst, "{:.0f} %"),
    ]
    # the env's thread choice against one thread, in every condition and batch (the worst of them)
    worst_choice = min(r["auto"] / r["one"] for r in threads.values())
    rows.append(("vector envs, own thread choice vs one thread, worst case", ">= 0.8x", worst_choice, "{:.2f}x"))
    panda, ur5 = scale.get("panda (URDF)"), scale.get("ur5")
    if panda and ur5:
        rows += [
            ("Panda from URDF to a ready env, cold", "<= 15 s", panda["env_ready"], "{:.1f} s"),
            ("UR5 to a ready env, cold", "<= 10 s", ur5["env_ready"], "{:.1f} s"),
            ("Panda full model (Christoffel included), cold", "<= 60 s", panda["full"], "{:.1f} s"),
            ("Panda forward dynamics vs `aba`", "<= 1.0x", panda["fd_us"] / panda["aba_us"], "{:.2f}x"),
            ("Panda batch of 1024 vs `aba`, per state", "<= 0.3x", panda["batch_us"] / panda["aba_us"], "{:.2f}x"),
        ]
    lines = ["| target | bound | this run | met |", "|---|---|---|---|"]
    for name, bound, value, fmt in rows:
        op, limit = bound.split()[0], float(re.sub(r"[^\d.]", "", bound.split()[1]))
        met = value <= limit if op == "<=" else value >= limit
        lines.append(f"| {name} | {bound} | {fmt.format(value)} | {'yes' if met else '**no**'} |")
    return "\n".join(lines)


def sync_readme(blocks: dict, path: Path = README) -> list[str]:
    """Replace each ``results`` block of the README with this run's; returns the names replaced."""
    text = path.read_text()
    done = []
    for name, new in blocks.items():
        pattern = re.compile(rf"<!-- results:{name} -->\n.*?<!-- /results -->", re.S)
        if pattern.search(text):
            text = pattern.sub(lambda _m, new=new: new, text)
            done.append(name)
    path.write_text(text)
    return done


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ik-targets", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per baseline evaluation")
    ap.add_argument("--no-readme", action="store_true", help="write RESULTS.md only")
    args = ap.parse_args()
    dyn_text, build_text, dyn = dynamics.run()
    env_text, env = envs_speed.run()
    threads_text, threads = vector_threads.run()
    base = baselines.results(envs.ENV_IDS, args.episodes)
    ik_text, iks = ik.run(args.ik_targets)
    scale_text, scale = scaling.run()
    blocks = {
        "dynamics": dyn_text,
        "build": build_text,
        "envs": env_text,
        "threads": threads_text,
        "baselines": "Final error: the tip's distance to the target (m) or the largest joint tracking error (rad) "
        "at the last step.\n\n" + baselines.table(base),
        "ik": ik_text,
        "scaling": scale_text,
        "targets": targets(dyn, env, base, iks, scale, threads),
    }
    blocks = {k: block(k, v) for k, v in blocks.items()}
    parts = [
        "# mr-gym benchmark results",
        f"Written by `python benchmarks/run_all.py` on {time.strftime('%Y-%m-%d')}, "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}. "
        "Every row is measured side by side in the same run; compare ratios, not absolute times.",
        "## Dynamics",
        blocks["dynamics"],
        blocks["build"],
        "## Environments",
        blocks["envs"],
        "### Threads, quiet and contended (`python benchmarks/vector_threads.py`)",
        blocks["threads"],
        "## Model-based baselines (`python -m mr_gym.envs.baselines`)",
        blocks["baselines"],
        "## Inverse kinematics",
        blocks["ik"],
        "## Scaling with the arm (`python benchmarks/scaling.py`)",
        blocks["scaling"],
        "## Targets",
        blocks["targets"],
    ]
    text = "\n\n".join(parts) + "\n"
    (HERE / "RESULTS.md").write_text(text)
    print(text)
    if not args.no_readme:
        print(f"README blocks rewritten: {', '.join(sync_readme(blocks)) or 'none'}")


if __name__ == "__main__":
    main()
