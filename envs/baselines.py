"""Model-based controllers that solve the tasks without learning, and an evaluation loop.

- :class:`ResolvedRateReacher`: resolved-rate control (Modern Robotics ch 11):
  the tip's desired velocity ``v = K_p (target - tip)`` mapped to joint speeds by
  the damped pseudo-inverse of the tip Jacobian, then (torque control) tracked
  by computed torque ``tau = M(q) K_v (qd_des - qd) + h(q, qd) + b qd`` (the compiled inverse dynamics).
- :class:`ComputedTorqueTracker`: ``tau = M(q)(qdd_d + K_p e + K_i int e + K_d e_dot) + h(q, qd) + b qd``
  (ch 11, eq 11.35), ``h = c + g`` from the compiled model.
- :class:`RandomPolicy`: uniform actions, the floor any learner must beat.

``python -m mr_gym.envs.baselines`` evaluates all three on every registered env over
100 seeded episodes and prints a table.
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

from mr_gym.registry import ENV_IDS
from mr_gym.symbolic import vec_to_so3

from .tasks.track import TrackTask

__all__ = ["ComputedTorqueTracker", "RandomPolicy", "ResolvedRateReacher", "baseline_for", "evaluate", "main"]


def _to_action(physics, tau):
    """Torques to the env's scaled action (undoing the env's own gravity compensation)."""
    if physics.gravity_compensation:
        tau = tau - physics.model.gravity_forces(physics.q[0])
    return np.clip(tau / physics.tau_limits, -1.0, 1.0).astype(np.float32)


class ResolvedRateReacher:
    """Resolved-rate reaching for :class:`mr_gym.envs.ReachEnv` / :class:`mr_gym.envs.GoalReachEnv` (either control mode)."""

    def __init__(self, env, kp: float = 4.0, kv: float = 25.0, damping: float = 1e-3):
        self.task = env.unwrapped.task
        self.kp, self.kv, self.lam = kp, kv, damping

    def __call__(self, obs=None):
        task, t = self.task, self.task.physics
        q, qd = t.q[0], t.qd[0]
        T = t.model.fk(q)
        Js = t.model.jacobian_space(q)
        p = T[:3, 3]
        # the tip's velocity from the space twist (omega_s, v_s) = J_s qd: p_dot = v_s + omega_s x p (ch 5)
        Jp = (Js[3:] - vec_to_so3(p) @ Js[:3])[task.dims]  # v_s - [p] omega_s
        err = task.target[0] - T[task.dims, 3]
        v = self.kp * err
        qd_des = Jp.T @ np.linalg.solve(Jp @ Jp.T + self.lam * np.eye(len(task.dims)), v)
        scale = np.max(np.abs(qd_des) / (0.8 * t.qd_limits))
        if scale > 1:
            qd_des = qd_des / scale
        if t.control == "velocity":
            return np.clip(qd_des / t.qd_limits, -1, 1).astype(np.float32)
        qdd = self.kv * (qd_des - qd)
        tau = t.model.inverse_dynamics(q, qd, qdd) + t.sim.damping * qd  # M qdd + c + g, and the damping
        return _to_action(t, tau)


class ComputedTorqueTracker:
    """Computed-torque PID tracking for :class:`mr_gym.envs.TorqueTrackEnv` (ch 11.4)."""

    def __init__(self, env, kp: float = 100.0, ki: float = 10.0, kd: float = 20.0):
        self.task = env.unwrapped.task
        self.kp, self.ki, self.kd = kp, ki, kd
        self.integral = np.zeros(self.task.physics.n)
        self._t = -1.0

    def __call__(self, obs=None):
        t = self.task.physics
        if t.t[0] <= self._t:  # a new episode
            self.integral[:] = 0.0
        self._t = t.t[0]
        q, qd = t.q[0], t.qd[0]
        q_ref, qd_ref, qdd_ref = (x[0] for x in self.task.reference())
        e = np.mod(q_ref - q + np.pi, 2 * np.pi) - np.pi
        ed = qd_ref - qd
        self.integral += e * t.dt
        qdd = qdd_ref + self.kp * e + self.ki * self.integral + self.kd * ed
        tau = t.model.inverse_dynamics(q, qd, qdd) + t.sim.damping * qd  # M qdd + c + g, and the damping
        return _to_action(t, tau)


class RandomPolicy:
    """Uniformly random actions (seeded)."""

    def __init__(self, env, seed: int = 0):
        self.space = env.action_space
        self.space.seed(seed)

    def __call__(self, obs=None):
        return self.space.sample()


def baseline_for(env):
    """The model-based controller for this env's task."""
    return ComputedTorqueTracker(env) if isinstance(env.unwrapped.task, TrackTask) else ResolvedRateReacher(env)


def evaluate(
    env_id: str, policy_factory, episodes: int = 100, seed: int = 0, batched: bool = False, **env_kwargs
) -> dict:
    """Run ``episodes`` seeded episodes (seeds ``seed .. seed + episodes - 1``) of ``policy_factory(env)``.

    Returns the success rate (``info["is_success"]`` at the episode's last step),
    the mean and standard deviation of the return, and the mean final error
    (distance or tracking error). ``batched=True`` runs all the episodes at once in one native vector env
    (``policy_factory(vector_env)`` maps a batch of observations to a batch of actions, as a trained
    network does): the same seeded episodes (sub-env ``i`` is seeded ``seed + i``, as a single env would be)
    in a fraction of the time.
    """
    if batched:
        returns, successes, errors = _episodes_batched(env_id, policy_factory, episodes, seed, env_kwargs)
    else:
        returns, successes, errors = _episodes_one_by_one(env_id, policy_factory, episodes, seed, env_kwargs)
    return {
        "env": env_id,
        "episodes": episodes,
        "success_rate": float(np.mean(successes)),
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "final_error": float(np.mean(errors)),
    }


def _final_error(info):
    return info["distance"] if "distance" in info else info["tracking_error"]


def _episodes_one_by_one(env_id, policy_factory, episodes, seed, env_kwargs):
    env = gym.make(env_id, **env_kwargs)
    policy = policy_factory(env)
    returns, successes, errors = [], [], []
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            total += r
            done = term or trunc
        returns.append(total)
        successes.append(bool(info["is_success"]))
        errors.append(_final_error(info))
    env.close()
    return returns, successes, errors


def _episodes_batched(env_id, policy_factory, episodes, seed, env_kwargs):
    """Each sub-env's first episode; an arm whose episode ended is reset by the next step and ignored."""
    venv = gym.make_vec(env_id, num_envs=episodes, vectorization_mode="vector_entry_point", **env_kwargs)
    policy = policy_factory(venv)
    obs, _ = venv.reset(seed=seed)
    returns, successes, errors = np.zeros(episodes), np.zeros(episodes, bool), np.zeros(episodes)
    done = np.zeros(episodes, bool)
    while not done.all():
        obs, r, term, trunc, info = venv.step(policy(obs))
        returns += np.where(done, 0.0, r)
        end = (term | trunc) & ~done
        successes[end] = info["is_success"][end]
        errors[end] = _final_error(info)[end]
        done |= end
    venv.close()
    return returns, successes, errors


def results(env_ids, episodes: int = 100) -> list[dict]:
    """The model-based controller and the random policy on each env."""
    rows = []
    for env_id in env_ids:
        for name, factory in (("model-based", baseline_for), ("random", RandomPolicy)):
            res = evaluate(env_id, factory, episodes=episodes)
            res["policy"] = name
            rows.append(res)
    return rows


def table(rows) -> str:
    """A markdown table of :func:`results`."""
    lines = ["| env | policy | episodes | success | mean return | final error |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['policy']} | {r['episodes']} | {100 * r['success_rate']:.0f} % | "
            f"{r['mean_return']:.1f} ± {r['std_return']:.1f} | {r['final_error']:.1e} |"
        )
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description="Evaluate the model-based baselines and a random policy.")
    ap.add_argument("--env", nargs="*", default=list(ENV_IDS))
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args(argv)
    rows = results(args.env, args.episodes)
    print(table(rows))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return rows


if __name__ == "__main__":
    main()
