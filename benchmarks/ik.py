"""Inverse kinematics on random reachable UR5 poses from uniformly random initial guesses:
success rate and iterations of mr-gym's robust ``ikin`` beside the library's ``IKinBody``.

    python benchmarks/ik.py [--targets 1000]
"""

from __future__ import annotations

import argparse
import time

import modern_robotics as mr
import numpy as np

import mr_gym.symbolic as S
from mr_gym.symbolic import robots

try:
    from benchmarks._timing import table
except ImportError:  # run as a script
    from _timing import table


def run(targets: int = 1000, seed: int = 0) -> tuple[str, dict]:
    r = robots.ur5()
    Blist = mr.Adjoint(mr.TransInv(r.M)) @ r.Slist
    rng = np.random.default_rng(seed)
    poses = [S.fkin_space(r.M, r.Slist, rng.uniform(-np.pi, np.pi, 6)) for _ in range(targets)]
    guesses = rng.uniform(-np.pi, np.pi, (targets, 6))
    rows = []
    ok, its, t0 = [], [], time.perf_counter()
    for i, (T, g) in enumerate(zip(poses, guesses)):
        res = S.ikin(r.Slist, r.M, T, g, seed=i)
        err = np.abs(S.fkin_space(r.M, r.Slist, res.theta) - T).max()
        ok.append(res.success and err < 1e-6)
        its.append(res.iterations)
    dt = (time.perf_counter() - t0) / targets
    rows.append(
        ["mr-gym `ikin` (tol 1e-7)", f"{100 * np.mean(ok):.1f} %", f"{np.median(its):.0f}", f"{dt * 1e3:.1f} ms"]
    )
    measured = {"ikin_solved": float(np.mean(ok)), "ikin_ms": dt * 1e3}
    for label, solve in (
        ("library `IKinBody` (20 iterations, tol 1e-3)", lambda T, g: mr.IKinBody(Blist, r.M, T, g, 1e-3, 1e-3)),
        (
            "the same algorithm, 100 iterations (`ikin_body`, tested equal to `IKinBody`)",
            lambda T, g: S.ikin_body(Blist, r.M, T, g, 1e-3, 1e-3, max_iterations=100),
        ),
    ):
        ok, t0 = [], time.perf_counter()
        for T, g in zip(poses, guesses):
            ok.append(solve(T, g)[1])
        dt = (time.perf_counter() - t0) / targets
        rows.append([label, f"{100 * np.mean(ok):.1f} %", "-", f"{dt * 1e3:.1f} ms"])
    text = f"UR5 IK, {targets} random reachable targets, uniformly random initial guesses (seed {seed}):\n\n" + table(
        ["solver", "solved", "median iterations", "time per solve"], rows
    )
    return text, measured


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(run(args.targets, args.seed)[0])


if __name__ == "__main__":
    main()
