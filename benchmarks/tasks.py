"""The tasks of issue 23 (full-pose reaching, reaching around obstacles, the swing-up): each env's 1024-arm native vector env beside MuJoCo's Reacher-v5 in
the same run, its model-based baseline on 100 seeded episodes, and the PPO runs (and the swing-ups' AR-EAPO runs) of
the training table found on this machine (``runs/<env>-<algo>-s<S>``: success on the same episodes, time to the
target or to the best reached).

    python -m benchmarks.tasks
"""

from __future__ import annotations

import json

import numpy as np

from mr_gym.envs import baselines

from .derivatives import trained_ppo
from .rates import single_steps_per_s, vector_rate
from .results import ROOT
from .timing import table

#: the new ids, each with its PPO targets (success, minutes; None: not trained here), its baseline and its target
#: (None: its rate reported, whatever it is, as the issue asks of the obstacle avoider)
TASKS = {
    "mr/PoseReachUR5-v0": (0.90, 15, "PoseReacher", 1.0),
    "mr/PoseReachPanda-v0": (0.85, 30, "PoseReacher", 1.0),
    "mr/GoalPoseReachUR5-v0": (None, None, "PoseReacher", 1.0),
    "mr/ReachAroundPanda-v0": (0.85, 30, "ObstacleAvoider", None),
    "mr/PendubotSwingUp-v0": (0.80, 15, "SwingUpController", 0.95),
    "mr/AcrobotSwingUp-v0": (0.80, 15, "SwingUpController", 0.95),
}
#: the learners whose runs are looked for, each env's (PPO's unless named here: AR-EAPO is PPO on the average
#: reward, the swing-ups' learner with the torque curriculum)
LEARNERS = {"mr/PendubotSwingUp-v0": ("ppo", "ar-eapo"), "mr/AcrobotSwingUp-v0": ("ppo", "ar-eapo")}


def _curve_best(env_id: str, algo: str = "ppo") -> list[dict]:
    """Each run's learning curve summary (``algo``'s runs): the first point at its target (or the best point), and
    the curve's last training seconds."""
    stem = env_id.removeprefix("mr/").removesuffix("-v0").lower()
    target = TASKS[env_id][0] or 0.9
    out = []
    for run in sorted((ROOT / "runs").glob(f"{stem}-{algo}-s*")):
        if not (run / "curve.json").exists():
            continue
        curve = json.loads((run / "curve.json").read_text())
        hit = next((p for p in curve if p["success_rate"] >= target), None)
        best = max(curve, key=lambda p: p["success_rate"])
        out.append({"run": run.name, "reached": hit is not None, "point": hit or best, "seconds": curve[-1]["seconds"]})
    return out


def run(episodes: int = 100, num_envs: int = 1024) -> tuple[str, dict]:
    """The tasks table and the measured numbers."""
    ref = single_steps_per_s("Reacher-v5")
    rows = [["MuJoCo Reacher-v5, `gymnasium.make`", f"{ref:,.0f} steps/s", "-", "1.0", "reference"]]
    res: dict = {"reacher_v5": ref}
    for env_id in TASKS:
        rate = vector_rate(env_id, num_envs, "auto", repeats=3)[0]  # best of 3, as the reference
        base = baselines.evaluate(env_id, baselines.baseline_for, episodes=episodes)
        res[env_id] = {"steps_per_s": rate, "ratio": rate / ref, "baseline": base}
        rows.append([f"`{env_id}`, native vector env, {num_envs} arms", f"{rate:,.0f} steps/s", "-",
                     f"{rate / ref:.0f}", ">= 30"])  # fmt: skip
        want, minutes, controller, base_target = TASKS[env_id]
        unit = "rad" if "SwingUp" in env_id else "m"
        rows.append([f"`{env_id}`, model-based baseline (`baselines.{controller}`), {episodes} seeded episodes",
                     f"{100 * base['success_rate']:.0f} %", f"final error {base['final_error']:.1e} {unit}", "-",
                     "reported" if base_target is None else f">= {base_target:.0%}"])  # fmt: skip
        if want:
            for algo in LEARNERS.get(env_id, ("ppo",)):
                trained, curves = trained_ppo(env_id, episodes, algo), _curve_best(env_id, algo)
                best = trained_ppo(env_id, episodes, algo, best=True)
                res[env_id][algo] = {"trained": trained, "best": best, "curves": curves}
                rows.append(_learner_row(env_id, algo, trained, curves, want, minutes))
                if best and len(best) == len(trained):
                    rows.append([f"`{env_id}`, {algo.upper()}: the runs' learning-curve best models, the same episodes",
                                 f"{100 * np.mean([b['success_rate'] for b in best]):.0f} %",
                                 ", ".join(f"{100 * b['success_rate']:.0f} %" for b in best), "-",
                                 f">= {want:.0%} within {minutes} min"])  # fmt: skip
    text = (
        "The tasks of issue 23 (full-pose reaching: 2 cm and 0.1 rad; reaching around 1-4 spheres: 5 cm, a collision "
        "ends the episode as a failure, so no successful episode has one; the swing-up of an underactuated 2R: "
        "upright for 2 s): each native vector env of 1024 arms (random actions, the best of 3 means over 1.5 s, as "
        "Reacher-v5's rate is the best of 3 runs) beside Reacher-v5 in the same run, its model-based baseline, and the "
        "PPO runs (the swing-ups' AR-EAPO runs too) of the training table found on this machine, evaluated on the same "
        "seeded episodes (the learning curve's time: training seconds, evaluations not counted).\n\n"
        + table(["what", "measured", "beside", "ratio to Reacher-v5", "target"], rows)
    )
    return text, res


def _learner_row(env_id, algo, trained, curves, want, minutes) -> list[str]:
    """The row of ``algo``'s runs of ``env_id`` (``trained``: their evaluations; ``curves``: :func:`_curve_best`)."""
    name = algo.upper()
    if trained:
        reach = [c for c in curves if c["reached"]]
        short = [c["point"] for c in curves if not c["reached"]]  # each one's best point
        best = max(short, key=lambda point: point["success_rate"], default=None)
        if not reach and best["success_rate"] == 0:
            when = f"0 % at every point of the curve, to {max(c['seconds'] for c in curves) / 60:.1f} min"
        elif not reach:
            when = f"best {best['success_rate']:.0%} at {best['seconds'] / 60:.1f} min"
        else:
            when = f"{want:.0%} after {np.mean([c['point']['seconds'] for c in reach]) / 60:.1f} min"
            if short:
                when += f" ({len(reach)} of {len(curves)} seeds; the others' best {best['success_rate']:.0%})"
        return [f"`{env_id}`, {name} on 256 arms ({len(trained)} seed{'s' * (len(trained) > 1)}), the same episodes",
                f"{100 * np.mean([p['success_rate'] for p in trained]):.0f} %", when, "-",
                f">= {want:.0%} within {minutes} min"]  # fmt: skip
    # trained elsewhere: its row of the training table is what there is
    return [f"`{env_id}`, {name} on 256 arms", "no run on this machine", "the training table's row: docs/training.md",
            "-", f">= {want:.0%} within {minutes} min"]  # fmt: skip


if __name__ == "__main__":
    print(run()[0])
