"""Environment throughput beside MuJoCo's Reacher-v5, in one run, as ratios.

python -m benchmarks.envs_speed
"""

from __future__ import annotations

from .rates import single_steps_per_s, vector_rate, vector_steps_per_s
from .timing import table


def run() -> tuple[str, dict]:
    """The throughput table and the measured ratios to Reacher-v5."""
    ref = single_steps_per_s("Reacher-v5")
    ref_vec = vector_steps_per_s("Reacher-v5", num_envs=8, steps=1000, vectorization_mode="sync")
    rows = [["MuJoCo Reacher-v5, `gymnasium.make`", f"{ref:,.0f}", "1.0", "reference"]]
    rows.append(["MuJoCo Reacher-v5, `make_vec` sync, 8 envs", f"{ref_vec:,.0f}", f"{ref_vec / ref:.1f}", ""])
    ratios = {}
    for env_id, target in (("mr/Reach2R-v0", 3), ("mr/ReachUR5-v0", 2), ("mr/TorqueTrackUR5-v0", None)):
        s = single_steps_per_s(env_id)
        ratios[env_id] = s / ref
        rows.append([f"{env_id}, `gymnasium.make`", f"{s:,.0f}", f"{s / ref:.1f}", f">= {target}" if target else ""])
    for env_id, target in (("mr/Reach2R-v0", 100), ("mr/ReachUR5-v0", 30)):
        s = vector_rate(env_id, 1024, "auto")[0]
        ratios[f"{env_id} x1024"] = s / ref
        rows.append([f"{env_id}, native vector env, 1024 envs", f"{s:,.0f}", f"{s / ref:.0f}", f">= {target}"])
    text = (
        "Environment steps per second (random actions; one env: best of 3; our native vector envs: the mean over 1.5 s):\n\n"
        + table(["environment", "steps/s", "ratio to Reacher-v5", "target"], rows)
    )
    return text, ratios


if __name__ == "__main__":
    print(run()[0])
