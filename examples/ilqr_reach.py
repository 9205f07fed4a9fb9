"""Reach a pose with iLQR over the compiled UR5 (or Panda): the exact derivatives of its step, box torque limits.

    python examples/ilqr_reach.py [ur5|panda]

Plans 100 steps of 10 ms from rest at the arm's home to the tool pose of ``home + offset`` (the problem of
``python -m benchmarks.derivatives``), prints the cost of each iteration, then replays the torques through the
compiled step and prints the final position and rotation errors.
"""

import sys

import numpy as np

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.control import PoseCost, ilqr


def main(name: str = "ur5") -> None:
    robot = robots.ROBOTS[name]()
    model = compile_model(robot)
    q0 = np.asarray(robot.home, dtype=float)
    goal = q0 + np.array([0.5, -0.4, 0.6, 0.3, -0.5, 0.4, 0.3])[: robot.n]
    cost = PoseCost(model, model.fk(goal), q0)
    plan = ilqr(model, q0, np.zeros(robot.n), cost, horizon=100, dt=0.01, tau_limits=robot.tau_limits,
                progress=lambda i, J, mu: print(f"iteration {i:3d}: cost {J:.6g} (mu {mu:.1e})"))  # fmt: skip
    q, qd = q0.copy(), np.zeros(robot.n)
    for tau in plan.tau:  # the plan is a trajectory of the step itself
        q, qd = model.step(q, qd, tau, 0.01, method="euler")
    position, rotation = cost.errors(q)
    print(f"{name}: {plan.iterations} iterations in {plan.seconds:.3f} s; final errors {1e3 * np.linalg.norm(position):.3f} "
          f"mm, {1e3 * np.linalg.norm(rotation):.3f} mrad; largest torque / limit "
          f"{np.max(np.abs(plan.tau) / robot.tau_limits):.2f}")  # fmt: skip


if __name__ == "__main__":
    main(*sys.argv[1:])
