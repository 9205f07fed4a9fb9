"""What randomized training and identification are for, measured on the same perturbed arms.

Every evaluation episode draws its own arm from :data:`PERTURBED` (a payload of 0-3 kg at the tool, each link's
mass and inertia within +-20 %, each joint's damping x0.5-2), seeded, so every policy meets the same arms:

- PPO trained on the nominal arm and PPO trained randomized (over :data:`PERTURBED`), 3 seeds each, on
  ``mr/ReachUR5-v0`` and ``mr/TorqueTrackUR5-v0`` (the runs under ``runs/robust/``, trained by ``--train``);
- on ``mr/TorqueTrackUR5-v0``, computed-torque tracking with the nominal model, with the model identified from one
  excitation run of that very arm (:func:`mr_gym.symbolic.identify`, base parameters and joint damping, from
  filtered noisy positions and 1 % torque noise), and with the true model (the arm's drawn parameters);
- on ``mr/ReachUR5-v0``, the model-based reacher (nominal model).

    python -m benchmarks.robustness --train      # trains the 12 runs (about 30 min on 2 cores), then evaluates
    python -m benchmarks.robustness              # evaluates the runs there are
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import mr_gym.symbolic as S
from mr_gym.envs.baselines import ComputedTorqueTracker, ResolvedRateReacher, evaluate

from .timing import table

__all__ = ["PERTURBED", "TRAINING", "run", "train"]

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "runs" / "robust"
#: the perturbed arms every policy is evaluated on (and the randomized policies are trained on)
PERTURBED = {"payload_mass": [0.0, 3.0], "mass_scale": [0.8, 1.2], "damping_scale": [0.5, 2.0]}
#: env id: (PPO timesteps, the runs' folder name); n_envs and the rest from hyperparams.toml
TRAINING = {"mr/ReachUR5-v0": (6_000_000, "reachur5"), "mr/TorqueTrackUR5-v0": (2_000_000, "torquetrackur5")}
SEEDS = (0, 1, 2)
#: the evaluation episodes' first seed (training never used these)
EVAL_SEED = 10_000
HEADER = ["env", "policy", "seeds", "success, perturbed arms (mean, min–max)", "success, nominal arm",
          "final error, perturbed"]  # fmt: skip


def _run_dir(env_id: str, kind: str, seed: int) -> Path:
    return RUNS / f"{TRAINING[env_id][1]}-{kind}-s{seed}"


def train_command(env_id: str, kind: str, seed: int) -> list[str]:
    """The ``mr-gym train`` command of one run (``kind``: ``"nominal"`` or ``"randomized"``)."""
    steps, _ = TRAINING[env_id]
    cmd = ["mr-gym", "train", "--env", env_id, "--algo", "ppo", "--timesteps", str(steps), "--seed", str(seed),
           "--out", str(_run_dir(env_id, kind, seed)), "--n-envs", "256"]  # fmt: skip
    if kind == "randomized":
        for field, (low, high) in PERTURBED.items():
            cmd += ["--randomize", f"{field}=[{low},{high}]"]
    return cmd


def train(seeds=SEEDS, force: bool = False):
    """Train every run that is not there yet (one after another: two at once would share the 2 cores)."""
    exe = Path(sys.executable).with_name("mr-gym")
    for env_id in TRAINING:
        for kind in ("nominal", "randomized"):
            for seed in seeds:
                out = _run_dir(env_id, kind, seed)
                if (out / "results.json").exists() and not force:
                    continue
                cmd = [str(exe), *train_command(env_id, kind, seed)[1:], *(["--force"] if out.exists() else [])]
                print("$", " ".join(train_command(env_id, kind, seed)), flush=True)
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, cwd=ROOT)
                print(f"  done in {time.perf_counter() - t0:.0f} s", flush=True)


class IdentifiedTracker(ComputedTorqueTracker):
    """Computed torque with the model identified from one excitation run of the episode's own arm: at each
    episode's start, the lab runs :data:`EXCITATION` on the arm, records positions (1e-5 rad noise) and motor
    torques ``Y pi + B qd`` (1 % noise; the arm's drawn ``pi`` and ``B`` make the measurements, nothing else),
    filters speeds and accelerations from the positions and identifies the base parameters and damping."""

    def __init__(self, env, excitation, seed: int = 0, **kwargs):
        super().__init__(env, **kwargs)
        self.excitation = excitation
        self.rng = np.random.default_rng(seed)

    def _identify(self):
        p = self.task.physics
        model, draws = p.model, p.draws
        t, q, qd, qdd = self.excitation
        tau = model.inverse_dynamics(q, qd, qdd, params=draws.params[0]) + draws.damping[0] * qd
        tau = tau + 0.01 * tau.std(axis=0) * self.rng.normal(size=tau.shape)
        qf, qdf, qddf = S.differentiate(q + 1e-5 * self.rng.normal(size=q.shape), t[1] - t[0], window=0.1)
        keep = slice(10, -10)
        fit = S.identify(model, qf[keep], qdf[keep], qddf[keep], tau[keep], damping=True)
        self.params, self.damping = fit.parameters, fit.damping

    def __call__(self, obs=None):
        if self.params is None or self.task.physics.t[0] <= self._t:  # a new episode: identify its arm first
            self._identify()
        return super().__call__(obs)


def _trained(env_id, kind, episodes):
    from mr_gym.envs.training.evaluation import deterministic_policy
    from mr_gym.envs.training.rundir import load_run

    rows = []
    for seed in SEEDS:
        run = _run_dir(env_id, kind, seed)
        if not (run / "results.json").exists():
            continue
        config, model = load_run(run)
        kwargs = {k: v for k, v in (config.env_kwargs or {}).items() if k != "randomize"}
        perturbed = evaluate(env_id, deterministic_policy(model), episodes=episodes, seed=EVAL_SEED, batched=True,
                             randomize=PERTURBED, **kwargs)  # fmt: skip
        nominal = evaluate(env_id, deterministic_policy(model), episodes=episodes, seed=EVAL_SEED, batched=True,
                           **kwargs)  # fmt: skip
        rows.append((perturbed["success_rate"], nominal["success_rate"], perturbed["final_error"]))
    return rows


def run(episodes: int = 100) -> tuple[str, dict]:
    """The table (markdown) and its numbers: ``{(env, policy): {"perturbed", "nominal", "error", "seeds"}}``."""
    results = {}
    for env_id in TRAINING:
        for kind in ("nominal", "randomized"):
            rows = _trained(env_id, kind, episodes)
            if rows:
                a = np.array(rows)
                results[(env_id, f"PPO trained {kind}")] = {
                    "perturbed": a[:, 0].tolist(), "nominal": a[:, 1].tolist(), "error": float(a[:, 2].mean()),
                    "seeds": len(rows)}  # fmt: skip
                print(f"{env_id} PPO {kind}: {a[:, 0]} on perturbed arms", flush=True)
    # the model-based controllers: one arm at a time
    controllers = {
        "mr/ReachUR5-v0": [("model-based reacher, nominal model", ResolvedRateReacher)],
        "mr/TorqueTrackUR5-v0": [
            ("computed torque, nominal model", ComputedTorqueTracker),
            ("computed torque, identified model", "identified"),
            ("computed torque, true model", lambda env: ComputedTorqueTracker(env, params="drawn", damping="drawn")),
        ],
    }
    for env_id, entries in controllers.items():
        for name, factory in entries:
            if factory == "identified":
                from mr_gym.symbolic import compile_model, robots

                excite = S.excitation_trajectory(compile_model(robots.ur5(), progress=False), seed=0)
                sampled = excite.sample(rate=100.0)

                def factory(env, sampled=sampled):
                    return IdentifiedTracker(env, sampled)

            t0 = time.perf_counter()
            perturbed = evaluate(env_id, factory, episodes=episodes, seed=EVAL_SEED, randomize=PERTURBED)
            nominal = None  # the identified and the true model need an arm that drew its parameters
            if name.endswith("nominal model"):
                nominal = [evaluate(env_id, factory, episodes=episodes, seed=EVAL_SEED)["success_rate"]]
            results[(env_id, name)] = {"perturbed": [perturbed["success_rate"]], "nominal": nominal,
                                       "error": perturbed["final_error"], "seeds": 1}  # fmt: skip
            print(f"{env_id} {name}: {100 * perturbed['success_rate']:.0f} % on perturbed arms "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
    lines = []
    for (env_id, policy), r in results.items():
        p = np.array(r["perturbed"])
        spread = f" ({100 * p.min():.0f}–{100 * p.max():.0f})" if len(p) > 1 else ""
        lines.append([f"`{env_id}`", policy, str(r["seeds"]), f"**{100 * p.mean():.0f} %**{spread}",
                      "—" if r["nominal"] is None else f"{100 * np.mean(r['nominal']):.0f} %",
                      f"{r['error']:.1e}"])  # fmt: skip
    text = (
        f"Perturbed arms: payload {PERTURBED['payload_mass'][0]:g}–{PERTURBED['payload_mass'][1]:g} kg at the tool, "
        f"link masses ×{PERTURBED['mass_scale'][0]:g}–{PERTURBED['mass_scale'][1]:g}, damping "
        f"×{PERTURBED['damping_scale'][0]:g}–{PERTURBED['damping_scale'][1]:g}; {episodes} seeded episodes (the same "
        "arms for every row). Trained runs: `python -m benchmarks.robustness --train`.\n\n" + table(HEADER, lines)
    )
    return text, {f"{e} | {p}": r for (e, p), r in results.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.robustness", description=__doc__.splitlines()[0])
    ap.add_argument("--train", action="store_true", help="train the runs that are missing first")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    args = ap.parse_args(argv)
    if args.train:
        train()
    text, numbers = run(args.episodes)
    print(text)
    if args.json:
        args.json.write_text(json.dumps(numbers, indent=2))


if __name__ == "__main__":
    main()
