"""Inverse kinematics on random reachable poses from uniformly random initial guesses, UR5 and Panda:
mr-gym's compiled ``ikin`` (one pose a call, and the whole batch in one call), its NumPy reference loop,
the UR5's compiled closed form ``analytic_ik`` (every branch; solved when each one is within the tolerance),
the Robotics Toolbox's C++ ``ik_LM`` and the Modern Robotics library's ``IKinBody``, on the same targets in
the same run. Every solver's answer is checked the same way: the pose error twist of the forward
kinematics, ``|omega_b| <= 1e-7`` and ``|v_b| <= 1e-7``.

    python -m benchmarks.ik [--targets 1000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import modern_robotics as mr
import numpy as np

import mr_gym.symbolic as S
from mr_gym.symbolic import robots

from .timing import table

TOL = 1e-7


def _solved(robot, theta, T) -> bool:
    V = S.se3_to_vec(S.matrix_log6(S.trans_inv(S.fkin_space(robot.M, robot.Slist, theta)) @ T))
    return bool(np.linalg.norm(V[:3]) <= TOL and np.linalg.norm(V[3:]) <= TOL)


def _problems(robot, targets, seed):
    rng = np.random.default_rng(seed)
    lim = np.clip(robot.q_limits, -np.pi, np.pi)
    poses = np.array(
        [S.fkin_space(robot.M, robot.Slist, q) for q in rng.uniform(lim[:, 0], lim[:, 1], (targets, robot.n))]
    )
    guesses = rng.uniform(lim[:, 0], lim[:, 1], (targets, robot.n))
    return poses, guesses, lim


def _rtb_robot(robot):
    """The Robotics Toolbox's model of the same arm, from our URDF of it (forward kinematics checked equal)."""
    import roboticstoolbox as rtb

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{robot.name}.urdf"
        path.write_text(robots.to_urdf(robot))
        rob = rtb.Robot.URDF(str(path))
    q = np.linspace(-1, 1, robot.n)
    assert np.abs(rob.fkine(q).A - S.fkin_space(robot.M, robot.Slist, q)).max() < 1e-9
    return rob


def _timed(solve, poses, guesses):
    times, answers = [], []
    for i, (T, g) in enumerate(zip(poses, guesses, strict=True)):
        t0 = time.perf_counter()
        out = solve(i, T, g)
        times.append(time.perf_counter() - t0)
        answers.append(out)
    return np.array(times), answers


def arm(robot, targets, seed, limits: bool) -> tuple[list, dict]:
    poses, guesses, _ = _problems(robot, targets, seed)
    jl = robot.q_limits if limits else None
    rows, measured = [], {}

    def row(label, times, solved, iterations="-"):
        rows.append([f"{robot.name}: {label}", f"{100 * np.mean(solved):.1f} %", iterations,
                     f"{np.median(times) * 1e6:,.0f} µs", f"{np.mean(times) * 1e6:,.0f} µs"])  # fmt: skip

    S.ikin(robot.Slist, robot.M, poses[0], guesses[0], joint_limits=jl)  # compiled kernels loaded
    times, res = _timed(lambda i, T, g: S.ikin(robot.Slist, robot.M, T, g, seed=i, joint_limits=jl), poses, guesses)
    solved = [r.success and _solved(robot, r.theta, T) for r, T in zip(res, poses, strict=True)]
    row("mr-gym `ikin`, compiled", times, solved, f"{np.median([r.iterations for r in res]):.0f}")
    measured["solved"], measured["median_us"] = float(np.mean(solved)), float(np.median(times) * 1e6)
    if limits:
        lo, hi = robot.q_limits[:, 0], robot.q_limits[:, 1]  # the arm's own (the Panda's joint 6 goes past pi)
        measured["within_limits"] = bool(all(np.all((r.theta >= lo) & (r.theta <= hi)) for r in res))
    t0 = time.perf_counter()
    batch = S.ikin(robot.Slist, robot.M, poses, guesses, seed=seed, joint_limits=jl)
    per = (time.perf_counter() - t0) / targets
    solved = [ok and _solved(robot, th, T) for ok, th, T in zip(batch.success, batch.theta, poses, strict=True)]
    rows.append([f"{robot.name}: mr-gym `ikin`, the {targets} poses in one call", f"{100 * np.mean(solved):.1f} %",
                 f"{np.median(batch.iterations):.0f}", "—", f"{per * 1e6:,.0f} µs"])  # fmt: skip
    measured["batch_us"] = per * 1e6
    few = min(targets, 100)  # the NumPy loop is slow: the first 100 targets
    times, res = _timed(lambda i, T, g: S.ikin(robot.Slist, robot.M, T, g, seed=i, joint_limits=jl, compiled=False),
                        poses[:few], guesses[:few])  # fmt: skip
    solved = [r.success and _solved(robot, r.theta, T) for r, T in zip(res, poses[:few], strict=True)]
    row(
        f"mr-gym `ikin`, NumPy reference loop (first {few})",
        times,
        solved,
        f"{np.median([r.iterations for r in res]):.0f}",
    )
    measured["numpy_median_us"] = float(np.median(times) * 1e6)
    try:
        rob = _rtb_robot(robot)
    except ImportError:
        rob = None
    if rob is not None:
        rob.ik_LM(poses[0], q0=guesses[0])
        times, res = _timed(lambda i, T, g: rob.ik_LM(T, q0=g, ilimit=30, slimit=100, tol=1e-10, joint_limits=limits),
                            poses, guesses)  # fmt: skip
        solved = [bool(r.success) and _solved(robot, np.asarray(r.q), T) for r, T in zip(res, poses, strict=True)]
        row("Robotics Toolbox `ik_LM` (C++, 30 iterations x 100 searches, tol 1e-10)", times, solved)
        measured["rtb_solved"], measured["rtb_median_us"] = float(np.mean(solved)), float(np.median(times) * 1e6)
    if robot.name == "ur5":
        S.analytic_ik(robot, poses[0])
        times, res = _timed(lambda i, T, g: S.analytic_ik(robot, T), poses, guesses)
        every = [
            len(r) > 0 and all(_solved(robot, th, T) for th in r.solutions) for r, T in zip(res, poses, strict=True)
        ]
        rows.append([f"{robot.name}: mr-gym `analytic_ik`, compiled closed form (every branch a pose: "
                     f"{np.mean([len(r) for r in res]):.1f} on average)", f"{100 * np.mean(every):.1f} %", "—",
                     f"{np.median(times) * 1e6:,.0f} µs", f"{np.mean(times) * 1e6:,.0f} µs"])  # fmt: skip
        measured["analytic_solved"], measured["analytic_median_us"] = (
            float(np.mean(every)),
            float(np.median(times) * 1e6),
        )
        Blist = mr.Adjoint(mr.TransInv(robot.M)) @ robot.Slist
        times, res = _timed(lambda i, T, g: mr.IKinBody(Blist, robot.M, T, g, 1e-3, 1e-3), poses[:few], guesses[:few])
        solved = [ok and _solved(robot, th, T) for (th, ok), T in zip(res, poses[:few], strict=True)]
        row(f"library `IKinBody` (20 iterations, its tol 1e-3; first {few})", times, solved)
    return rows, measured


def run(targets: int = 1000, seed: int = 0) -> tuple[str, dict]:
    rows, measured = [], {}
    for robot, limits in ((robots.ur5(), False), (robots.panda(), True)):
        r, m = arm(robot, targets, seed, limits)
        rows += r
        measured[robot.name] = m
    measured["ikin_solved"] = measured["ur5"]["solved"]
    text = (
        f"IK, {targets} random reachable targets a robot, uniformly random initial guesses (seed {seed}); solved: "
        f"the answer's pose error twist within {TOL:g} (rotation and translation), checked the same way for every "
        "solver. The Panda within its joint limits (every solver told so). Time per solve: median and mean.\n\n"
        + table(["solver", "solved", "median iterations", "median", "mean"], rows)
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
