"""The model-based reaching baseline on every arm of example-robot-data's arm set that ``from_urdf`` accepts: each
arm's URDF as the wheel ships it, its tip link (where the file leaves a choice: the flange or tool frame, never a
gripper's jaw), the env's own home and sampling, 100 seeded episodes of ``mr/Reach-v0`` (torque control).

    python -m benchmarks.urdf_arms [--episodes 100] [ARM ...]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import time

from mr_gym.envs import baselines

from .timing import table

__all__ = ["ARM_SET", "run", "urdf_path"]

#: name: (the URDF's path inside example-robot-data's ``robots/`` folder, ``tip_link`` or ``None`` where the file
#: has one leaf that is no gripper's)
ARM_SET = {
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
    "z1": ("z1_description/urdf/z1.urdf", "gripperStator"),
    "so100": ("so_arm_description/urdf/so100.urdf", "gripper"),
    "so101": ("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "talos_arm": ("talos_data/robots/talos_left_arm.urdf", "arm_left_7_link"),
    "asr_twodof": ("asr_twodof_description/urdf/TwoDofs.urdf", None),
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", None),
    "double_pendulum_continuous": ("double_pendulum_description/urdf/double_pendulum_continuous.urdf", None),
    "double_pendulum_simple": ("double_pendulum_description/urdf/double_pendulum_simple.urdf", None),
}


def urdf_path(relative: str) -> str:
    """The installed example-robot-data wheel's file ``robots/<relative>`` (``ImportError`` without the wheel)."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as e:
        raise ImportError("the URDF arm set needs the example-robot-data wheel (the bench extra)") from e
    tail = "robots/" + relative
    found = next((f.locate() for f in files if str(f).endswith(tail)), None)
    if found is None:
        raise FileNotFoundError(f"example-robot-data has no {tail}")
    return str(found)


def evaluate_arm(name: str, episodes: int = 100) -> dict:
    """:func:`mr_gym.envs.baselines.evaluate` of the model-based controller on arm ``name`` of :data:`ARM_SET`."""
    relative, tip = ARM_SET[name]
    kwargs = {"robot_kwargs": {"tip_link": tip}} if tip else {}
    t0 = time.perf_counter()
    res = baselines.evaluate("mr/Reach-v0", baselines.baseline_for, episodes=episodes, robot=urdf_path(relative),
                             **kwargs)  # fmt: skip
    res["seconds"] = time.perf_counter() - t0
    res["arm"], res["tip_link"] = name, tip
    return res


def run(episodes: int = 100, names=None) -> tuple[str, list[dict]]:
    """The table and the rows (one per arm)."""
    rows = []
    for name in names or ARM_SET:
        res = evaluate_arm(name, episodes)
        print(f"{name}: {100 * res['success_rate']:.0f} % of {episodes} episodes ({res['seconds']:.1f} s)", flush=True)
        rows.append(res)
    cells = []
    for r in rows:
        tip = f"`{r['tip_link']}`" if r["tip_link"] else "the only leaf"
        cells.append([r["arm"], tip, str(r["episodes"]), f"{100 * r['success_rate']:.0f} %", f"{r['final_error']:.1e}"])
    text = table(["arm", "tip link", "episodes", "success", "final error (m)"], cells)
    return text, rows


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.urdf_arms", description=__doc__.splitlines()[0])
    ap.add_argument("arms", nargs="*", metavar="ARM", help=f"some of: {', '.join(ARM_SET)} (default: all)")
    ap.add_argument("--episodes", type=int, default=100)
    args = ap.parse_args(argv)
    print(run(args.episodes, args.arms or None)[0])


if __name__ == "__main__":
    main()
