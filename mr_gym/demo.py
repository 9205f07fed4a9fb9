"""The main job (``make demo``, ``python -m mr_gym``, ``mr-gym demo``) on its embedded default.

First the math: for a planar 2R arm and the UR5, the symbolic forward kinematics and Jacobians, a numeric
pose, inverse kinematics, the Lagrangian dynamics and the speed of the compiled model. Then the
environments on top of them: episodes of each driven by its model-based controller beside random actions,
and the speed of a native vector env of 1024 arms.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import sympy as sp

from mr_gym.envs import ENV_IDS
from mr_gym.envs.baselines import RandomPolicy, baseline_for, evaluate
from mr_gym.symbolic import compile_model, derive, fkin_space, ik_planar_2r, ikin, robots


def _section(title):
    print(f"\n{'=' * 78}\n{title}\n{'=' * 78}")


def _timeit(fn, *args, repeat=20000):
    fn(*args)
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn(*args)
    return (time.perf_counter() - t0) / repeat * 1e6


def planar_2r():
    robot = robots.planar_2r(point_mass=True)
    d = derive(robot)
    _section("Planar 2R arm (the book's point-mass model, L1 = L2 = 1, m1 = m2 = 1, gravity -y)")
    shown = (
        ("Forward kinematics T(theta) = e^[S1]th1 e^[S2]th2 M   (ch 4, PoE):", d.T),
        ("Space Jacobian J_s(theta)   (ch 5):", d.Js),
        ("Body Jacobian J_b(theta) = Ad_{T_bs} J_s:", d.Jb),
        ("Mass matrix M(theta) = sum_i J_i^T G_i J_i   (ch 8):", d.M),
        ("Gravity torques g(theta) = dU/dtheta:", d.g),
        ("Velocity-product torques c = thetadot^T Gamma(theta) thetadot:", d.c),
    )
    for k, (title, expr) in enumerate(shown):
        print(("\n" if k else "") + title)
        sp.pprint(sp.simplify(expr), use_unicode=True)

    x, y = 1.2, 0.8
    sols = ik_planar_2r(x, y, 1.0, 1.0)
    print(f"\nAnalytic IK (law of cosines) for the tip at ({x}, {y}): both elbows")
    for s in sols:
        T = fkin_space(robot.M, robot.Slist, s)
        print(f"  theta = {np.round(s, 6)}  ->  tip = {np.round(T[:2, 3], 12)}")


def ur5():
    robot = robots.ur5()
    d = derive(robot)
    _section("UR5 (Modern Robotics parameters)")
    print("Symbolic space Jacobian, first three columns (ch 5, 4 digits shown):")
    sp.pprint(sp.simplify(d.Js[:, :3]).evalf(4), use_unicode=True, num_columns=120)
    q = np.array([0.3, -1.2, 1.4, -0.2, 1.1, 0.5])
    T = fkin_space(robot.M, robot.Slist, q)
    print(f"\nNumeric pose at theta = {q}:")
    print(np.array2string(T, precision=5, suppress_small=True))
    t0 = time.perf_counter()
    ikin(robot.Slist, robot.M, T, seed=1)  # the first solve loads (or, once, compiles) the solver's kernel
    ready = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = ikin(robot.Slist, robot.M, T, seed=0)
    dt = time.perf_counter() - t0
    print(
        f"\nRobust IK from a random initial guess: success={res.success}, {res.iterations} iterations, "
        f"{res.restarts} restarts, solved in {dt * 1e6:.0f} µs (the solver's kernel ready in {ready:.2f} s), "
        f"|omega_b| = {res.error_omega:.1e}, |v_b| = {res.error_v:.1e}"
    )
    print(f"  theta = {np.round(res.theta, 6)}")
    print(f"  pose error |T(theta) - T| = {np.abs(fkin_space(robot.M, robot.Slist, res.theta) - T).max():.1e}")

    t0 = time.perf_counter()
    m = compile_model(robot)
    print(f"\nCompiled model ready in {time.perf_counter() - t0:.2f} s (cold: derive + numba once; then cached)")
    qd = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.3])
    tau = np.array([10.0, 20.0, 5.0, 1.0, 0.5, 0.1])
    print("M(theta) =")
    print(np.array2string(m.mass_matrix(q), precision=4, suppress_small=True))
    print(f"c(theta, thetadot) = {np.round(m.velocity_forces(q, qd), 5)}")
    print(f"g(theta)           = {np.round(m.gravity_forces(q), 5)}")
    print(f"forward dynamics   = {np.round(m.forward_dynamics(q, qd, tau), 5)}")
    print(f"one forward-dynamics call: {_timeit(m.forward_dynamics, q, qd, tau):.2f} us")
    B = 1024
    rng = np.random.default_rng(0)
    Q, QD, TAU = (rng.normal(size=(B, 6)) for _ in range(3))
    per = _timeit(m.forward_dynamics, Q, QD, TAU, repeat=200) / B
    print(f"a batch of {B}: {per:.3f} us per state")


def environments():
    _section("Gymnasium environments (namespace mr): model-based controller vs random actions")
    print(f"{'env':24s} {'controller':>22s} {'random':>22s}")
    for env_id in ENV_IDS:
        good = evaluate(env_id, baseline_for, episodes=5)
        rnd = evaluate(env_id, RandomPolicy, episodes=5)
        print(
            f"{env_id:24s} {100 * good['success_rate']:4.0f} % return {good['mean_return']:8.1f} "
            f"{100 * rnd['success_rate']:4.0f} % return {rnd['mean_return']:8.1f}"
        )
    t0 = time.perf_counter()
    venv = gym.make_vec("mr_gym:mr/ReachUR5-v0", num_envs=1024)
    venv.reset(seed=0)
    ready = time.perf_counter() - t0
    act = np.zeros((1024, 6), np.float32)
    physics = venv.unwrapped.task.physics
    choices = physics.thread_choices.values()
    while not all(c.calibrated for c in choices):  # each build timed once: the first thread choice made
        venv.step(act)
    t0 = time.perf_counter()
    for _ in range(100):
        venv.step(act)
    rate = 100 * 1024 / (time.perf_counter() - t0)
    print(
        f"\nmr/ReachUR5-v0 as a native vector env of 1024 arms: ready in {ready:.2f} s, {rate:,.0f} steps/s "
        f"({physics.threads['physics']} thread(s))"
    )
    print("Animations of each env: python -m mr_gym.envs.gifs (written to docs/gifs/)")


def main():
    planar_2r()
    ur5()
    environments()


if __name__ == "__main__":
    main()
