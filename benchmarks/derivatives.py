"""The derivatives of the dynamics beside pinocchio's (``computeRNEADerivatives``, ``computeABADerivatives``), and
iLQR over them beside Crocoddyl's box-FDDP on the same reach-to-pose problem, in one run, as ratios; plus the cold
build of the derivatives.

    python -m benchmarks.derivatives
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from mr_gym.envs import baselines
from mr_gym.symbolic.control import PoseCost, ilqr
from mr_gym.symbolic.robots import to_pinocchio

from . import fresh
from .arms import beside_pinocchio
from .timing import per_call_us, table

ARMS = ("ur5", "panda")
HORIZON, DT = 100, 0.01  # a reach in 1 s
#: the goal of the reach: the arm's home plus this (rad), its tool pose the target
GOAL_OFFSET = np.array([0.5, -0.4, 0.6, 0.3, -0.5, 0.4, 0.3])


def reach_problem(robot, model):
    """The reach-to-pose of issue 22: from rest at ``home`` to the tool pose at ``home + GOAL_OFFSET``, 100 steps of
    10 ms (semi-implicit Euler, no damping: Crocoddyl's ``IntegratedActionModelEuler`` over
    ``DifferentialActionModelFreeFwdDynamics``), within the torque limits. ``(q0, cost)``."""
    q0 = np.asarray(robot.home, dtype=float)
    goal = q0 + GOAL_OFFSET[: robot.n]
    return q0, PoseCost(model, model.fk(goal), q0)


def crocoddyl_problem(robot, cost: PoseCost, q0):
    """Crocoddyl's shooting problem with the same dynamics, limits and cost terms (:class:`PoseCost` names
    them), built on ``to_pinocchio(robot)`` with a frame ``tool`` at the robot's ``M``."""
    import crocoddyl

    pm = to_pinocchio(robot)
    pm.effortLimit = np.asarray(robot.tau_limits, dtype=float)
    data = pm.createData()
    pin.forwardKinematics(pm, data, np.zeros(robot.n))
    last = data.oMi[robot.n]
    M = pin.SE3(np.asarray(robot.M[:3, :3]), np.asarray(robot.M[:3, 3]))
    fid = pm.addFrame(pin.Frame("tool", robot.n, last.inverse() * M, pin.FrameType.OP_FRAME))
    state = crocoddyl.StateMultibody(pm)
    actuation = crocoddyl.ActuationModelFull(state)
    nu = state.nv
    xref = np.concatenate([q0, np.zeros(robot.n)])
    T = cost.target

    def residual(r, activation=None):
        if activation is None:
            return crocoddyl.CostModelResidual(state, r)
        return crocoddyl.CostModelResidual(state, activation, r)

    running = crocoddyl.CostModelSum(state, nu)
    running.addCost("state", residual(crocoddyl.ResidualModelState(state, xref, nu)), cost.w_state)
    running.addCost("torque", residual(crocoddyl.ResidualModelControl(state, nu)), cost.w_torque)
    final = crocoddyl.CostModelSum(state, nu)
    final.addCost("position", residual(crocoddyl.ResidualModelFrameTranslation(state, fid, T[:3, 3], nu)),
                  cost.w_position)  # fmt: skip
    final.addCost("rotation", residual(crocoddyl.ResidualModelFrameRotation(state, fid, T[:3, :3], nu)),
                  cost.w_rotation)  # fmt: skip
    speeds = crocoddyl.ActivationModelWeightedQuad(np.concatenate([np.zeros(robot.n), np.ones(robot.n)]))
    final.addCost("velocity", residual(crocoddyl.ResidualModelState(state, xref, nu), speeds), cost.w_velocity)

    def integrated(costs, dt):
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs)
        return crocoddyl.IntegratedActionModelEuler(dam, dt)

    problem = crocoddyl.ShootingProblem(xref, [integrated(running, DT)] * HORIZON, integrated(final, 0.0))
    problem.keep = (pm, state, actuation, running, final)  # the bindings do not own what the problem points to
    return problem


def solve_crocoddyl(problem, us0, iterations: int = 200):
    """Box-FDDP from the torques ``us0`` (their rollout: a feasible start): ``(seconds, cost, xs, us, iterations)``."""
    import crocoddyl

    solver = crocoddyl.SolverBoxFDDP(problem)
    xs0 = problem.rollout(list(us0))
    t0 = time.perf_counter()
    solver.solve(xs0, list(us0), iterations, True)
    seconds = time.perf_counter() - t0
    return seconds, solver.cost, np.array(solver.xs), np.array(solver.us), solver.iter


def trained_ppo(env_id: str, episodes: int, algo: str = "ppo", best: bool = False) -> list[dict]:
    """The PPO runs (or another ``algo``'s) of the training table (``runs/<env>-<algo>-s<S>``,
    :mod:`benchmarks.training_results`' names; any that exist), each evaluated deterministically on the same
    ``episodes`` seeded targets, on the env as it was trained (its ``env_kwargs``: ``gravity_compensation`` for
    the Panda's pose); ``[]`` without them. ``best``: each run's learning-curve best model instead of its last
    (runs that kept one)."""
    from mr_gym.envs.training.evaluation import evaluate_trained
    from mr_gym.envs.training.rundir import load_run

    from .results import ROOT

    stem = env_id.removeprefix("mr/").removesuffix("-v0").lower()
    out = []
    for run in sorted((ROOT / "runs").glob(f"{stem}-{algo}-s*")):
        if (run / "results.json").exists() and (not best or (run / "best_model.zip").exists()):
            config, model = load_run(run, best=best)
            out.append(evaluate_trained(env_id, model, episodes, env_kwargs=config.env_kwargs))
    return out


def run(batch: int = 1024, episodes: int = 100) -> tuple[str, dict]:
    """The derivatives table and the measured numbers."""
    rows, res = [], {}
    for name in ARMS:
        r, m, pm, pd, (q, qd, qdd), rng = beside_pinocchio(name)
        n = r.n
        tau = m.inverse_dynamics(q, qd, qdd)
        Q, QD, T = rng.uniform(-np.pi, np.pi, (batch, n)), rng.normal(size=(batch, n)), 10 * rng.normal(size=(batch, n))
        m.forward_dynamics_derivatives(q, qd, tau)  # compiled (or loaded) before timing
        fd = per_call_us(m.forward_dynamics_derivatives, q, qd, tau)
        aba = per_call_us(pin.computeABADerivatives, pm, pd, q, qd, tau)
        idd = per_call_us(m.inverse_dynamics_derivatives, q, qd, qdd)
        rnea = per_call_us(pin.computeRNEADerivatives, pm, pd, q, qd, qdd)
        fd_b = per_call_us(m.forward_dynamics_derivatives, Q, QD, T) / batch
        step = per_call_us(m.step_derivatives, q, qd, tau, DT, 1, "euler")
        step_rk4 = per_call_us(m.step_derivatives, q, qd, tau, DT, 1, "rk4")
        params = m.parameters * np.repeat(rng.uniform(0.7, 1.4, n), 10)  # every link's inertia scaled: a new arm
        m.forward_dynamics_derivatives(q, qd, tau, params=params)
        fd_p = per_call_us(m.forward_dynamics_derivatives, q, qd, tau, params)
        fd_p_b = per_call_us(m.forward_dynamics_derivatives, Q, QD, T, params) / batch
        q0, cost = reach_problem(r, m)
        problem = crocoddyl_problem(r, cost, q0)
        us0 = np.tile(m.gravity_forces(q0), (HORIZON, 1))
        ilqr(m, q0, np.zeros(n), cost, HORIZON, DT, tau_limits=r.tau_limits)  # warm: every kernel compiled
        ours = min((ilqr(m, q0, np.zeros(n), cost, HORIZON, DT, tau_limits=r.tau_limits) for _ in range(3)),
                   key=lambda s: s.seconds)  # fmt: skip
        croc = min((solve_crocoddyl(problem, us0) for _ in range(3)), key=lambda s: s[0])
        X = np.hstack([ours.q, ours.qd])
        same = problem.calc(list(X), list(ours.tau))  # Crocoddyl's cost of our trajectory: the same problem?
        e_p, e_r = cost.errors(ours.q[-1])
        res[name] = {"fd_us": fd, "aba_derivatives_us": aba, "id_us": idd, "rnea_derivatives_us": rnea,
                     "fd_batch_us": fd_b, "step_euler_us": step, "step_rk4_us": step_rk4,
                     "fd_parametric_us": fd_p, "fd_parametric_batch_us": fd_p_b,
                     "ilqr_seconds": ours.seconds, "ilqr_cost": ours.cost, "ilqr_iterations": ours.iterations,
                     "crocoddyl_seconds": croc[0], "crocoddyl_cost": croc[1], "crocoddyl_iterations": croc[4],
                     "crocoddyl_cost_of_ours": same, "position_error": float(np.linalg.norm(e_p)),
                     "rotation_error": float(np.linalg.norm(e_r))}  # fmt: skip
        rows += [
            [f"{name}: forward-dynamics derivatives, one state", f"{fd:.2f} µs", f"`computeABADerivatives` {aba:.2f} µs",
             f"{fd / aba:.2f}", "<= 1.0"],
            [f"{name}: inverse-dynamics derivatives, one state", f"{idd:.2f} µs",
             f"`computeRNEADerivatives` {rnea:.2f} µs", f"{idd / rnea:.2f}", "<= 1.0"],
            [f"{name}: forward-dynamics derivatives, batch of {batch} (per state)", f"{fd_b:.2f} µs",
             f"`computeABADerivatives` {aba:.2f} µs (one call)", f"{fd_b / aba:.2f}", "<= 0.3"],
            [f"{name}: parametric model's forward-dynamics derivatives (`params=`), one state / batch of {batch} "
             "(per state)", f"{fd_p:.2f} / {fd_p_b:.2f} µs", f"`computeABADerivatives` {aba:.2f} µs",
             f"{fd_p / aba:.2f} / {fd_p_b / aba:.2f}", "<= 1.0 / <= 0.3"],
            [f"{name}: `step_derivatives`, one 10 ms step, Euler / RK4", f"{step:.2f} / {step_rk4:.2f} µs", "-", "-",
             "-"],
            [f"{name}: iLQR reach to a pose, 100 steps, from rest: solve time", f"{ours.seconds * 1e3:.0f} ms "
             f"({ours.iterations} it.)", f"Crocoddyl box-FDDP {croc[0] * 1e3:.0f} ms ({croc[4]} it.)",
             f"{ours.seconds / croc[0]:.2f}", "<= 2.0"],
            [f"{name}: iLQR final cost (Crocoddyl's cost of our trajectory: {same:.6g})", f"{ours.cost:.6g}",
             f"{croc[1]:.6g}", f"{ours.cost / croc[1]:.4f}", "within 1 %"],
        ]  # fmt: skip
    for env_id in ("mr/ReachUR5-v0", "mr/ReachPanda-v0"):
        planned = baselines.evaluate(env_id, baselines.PlannedReacher, episodes=episodes)
        rate = baselines.evaluate(env_id, baselines.ResolvedRateReacher, episodes=episodes)
        ppo = trained_ppo(env_id, episodes)
        res[env_id] = {"planned": planned, "resolved_rate": rate, "ppo": ppo}
        beside = f"model-based reacher {100 * rate['success_rate']:.0f} % ({rate['final_error']:.1e} m)"
        if ppo:
            beside += (f"; PPO ({len(ppo)} seed{'s' * (len(ppo) > 1)}) "
                       f"{100 * np.mean([r['success_rate'] for r in ppo]):.0f} % "
                       f"({np.mean([r['final_error'] for r in ppo]):.1e} m)")  # fmt: skip
        rows.append([f"`{env_id}`, {episodes} seeded targets: iLQR planned through the env's physics and tracked in it "
                     "(`baselines.PlannedReacher`)", f"{100 * planned['success_rate']:.0f} % (final error "
                     f"{planned['final_error']:.1e} m)", beside, "-", "-"])  # fmt: skip
    cold = {kind: fresh.cold("derivatives_build", "panda", kind) for kind in ("baked", "derivatives")}
    cold["ratio"] = cold["derivatives"]["first_call"] / cold["baked"]["first_call"]
    res["cold_build"] = cold
    rows.append(["panda: cold build to the first forward-dynamics derivatives call, vs without them",
                 f"{cold['derivatives']['first_call']:.1f} s", f"{cold['baked']['first_call']:.1f} s",
                 f"{cold['ratio']:.2f}", "<= 2.0"])  # fmt: skip
    text = (
        "The derivatives of the dynamics beside pinocchio's analytical ones, and iLQR over them beside Crocoddyl's "
        "box-FDDP on the same problem (reach the tool pose of `home + offset` from rest in 100 steps of 10 ms, "
        "semi-implicit Euler, within the torque limits; the cost terms of `PoseCost`, Crocoddyl's residual models "
        "with the same weights), in the same run (best of 5 for the kernels, of 3 for the solvers, both from the "
        "gravity torques' rollout). The reach rows run the same seeded episodes with each controller (PPO: the "
        "training table's runs `runs/<env>-ppo-s<S>` found on this machine). Cold build: a fresh process with an "
        "empty cache, from `import` to the first call (the faster of two).\n\n"
        + table(["what", "mr-gym", "reference", "ratio", "target"], rows)
    )
    return text, res


if __name__ == "__main__":
    print(run()[0])
