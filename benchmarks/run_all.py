"""Run every benchmark and write ``benchmarks/RESULTS.md`` (the tables the README quotes).

python benchmarks/run_all.py [--ik-targets 1000]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

import dynamics  # noqa: E402
import envs_speed  # noqa: E402
import ik  # noqa: E402

import envs  # noqa: E402
from envs import baselines  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ik-targets", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per baseline evaluation")
    args = ap.parse_args()
    parts = [
        "# mr-gym benchmark results",
        f"Written by `python benchmarks/run_all.py` on {time.strftime('%Y-%m-%d')}, "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}. "
        "Every row is measured side by side in the same run; compare ratios, not absolute times.",
        "## Dynamics",
        dynamics.run()[0],
        "## Environments",
        envs_speed.run(),
        "## Model-based baselines (`python -m envs.baselines`)",
        "Final error: the tip's distance to the target (m) or the largest joint tracking error (rad) at the last step.",
        baselines.table(baselines.results(envs.ENV_IDS, args.episodes)),
        "## Inverse kinematics",
        ik.run(args.ik_targets),
    ]
    text = "\n\n".join(parts) + "\n"
    (HERE / "RESULTS.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
