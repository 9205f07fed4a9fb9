"""The callbacks a run learns with: the learning curve (``curve.json``, and the best model on it:
``best_model.zip``), checkpoints (``checkpoints/``) and a torque curriculum (``curriculum.json``)."""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path

import numpy as np

from ..baselines import evaluate
from .config import RunConfig
from .curriculum import CHECK_SEEDS, TorqueCurriculum, failed_in_a_row, live_physics, scaled_policy
from .evaluation import deterministic_policy
from .rundir import BEST, checkpoint_path, write_json, write_state, write_whole
from .vecenv import training_env_kwargs

__all__ = ["better", "checkpoint_callback", "curriculum_callback", "curve_callback", "time_to"]


def time_to(points, success: float = 0.9) -> dict | None:
    """The first curve point at ``success`` or better: ``{"timesteps", "seconds"}``; ``None`` if none is."""
    for p in points:
        if p["success_rate"] >= success:
            return {"timesteps": p["timesteps"], "seconds": p.get("seconds")}
    return None


def better(point: dict, best: dict | None) -> bool:
    """Whether a curve point beats the best so far: a higher success rate, or the same and a higher mean return
    (``best`` ``None``: any point does)."""
    if best is None:
        return True
    return (point["success_rate"], point["mean_return"]) > (best["success_rate"], best["mean_return"])


def curve_callback(config: RunConfig, out: Path, every: int, episodes: int):
    """The learning-curve callback of a run (an SB3 ``BaseCallback``; stable-baselines3 imported here)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LearningCurve(BaseCallback):
        """Every ``every`` steps: ``episodes`` seeded evaluation episodes at once (a native vector env) ->
        ``curve.json``: success rate and return against steps and against ``seconds``, the wall-clock time of
        training so far (the evaluations themselves not counted). The model of the best point so far
        (:func:`better`) is ``best_model.zip``, its point ``best.json`` (SB3's ``EvalCallback`` keeps one the
        same way): a learner whose success swings from point to point ends on a draw from that swing, and the
        best one is kept beside it."""

        def __init__(self):
            super().__init__()
            self.points = []
            self.best = None  # the best point so far, whose model is best_model.zip
            self.next = 0
            self.seconds_before = 0.0  # training time of earlier sessions of a resumed run
            self.eval_seconds = 0.0
            self.t0 = None

        def _on_training_start(self):
            self.t0 = time.perf_counter()
            self.eval_seconds = 0.0

        def seconds(self) -> float:
            return self.seconds_before + time.perf_counter() - self.t0 - self.eval_seconds

        def record(self, model, timesteps: int):
            """Evaluate ``model`` now and add the point (also the final point, after learning)."""
            seconds = self.seconds() if self.t0 is not None else self.seconds_before
            t = time.perf_counter()
            r = evaluate(config.env, deterministic_policy(model), episodes=episodes, seed=config.seed + 10_000,
                         batched=True, **training_env_kwargs(config.env_kwargs))  # fmt: skip
            self.eval_seconds += time.perf_counter() - t
            point = {"timesteps": int(timesteps), "seconds": round(seconds, 2), **r}
            self.points.append(point)
            (out / "curve.json").write_text(json.dumps(self.points, indent=1))
            if better(point, self.best):
                write_whole(model.save, out / "best_model.zip")
                self.best = point
                write_json(out / BEST, point)
            return r

        def _on_step(self):
            if self.num_timesteps >= self.next:
                self.next += every
                r = self.record(self.model, self.num_timesteps)
                self.logger.record("eval/success_rate", r["success_rate"])
                self.logger.record("eval/mean_return", r["mean_return"])
            return True

    return LearningCurve()


def checkpoint_callback(out: Path, every: int, off_policy: bool):
    """Every ``every`` calls: ``checkpoints/model_STEPS_steps.zip``, the replay buffer (off-policy; the latest
    only, it is large) and ``state.json`` naming the checkpoint, each written whole before it is named."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoints(BaseCallback):
        def _on_step(self):
            if self.n_calls % every == 0:
                self.save()
            return True

        def save(self):
            folder = out / "checkpoints"
            folder.mkdir(exist_ok=True)
            steps = int(self.model.num_timesteps)
            if off_policy:
                write_whole(self.model.save_replay_buffer, folder / "replay_buffer.pkl")
            write_whole(self.model.save, checkpoint_path(out, steps))
            write_state(out, checkpoint=steps, replay_buffer_steps=steps if off_policy else None)

    return Checkpoints()


def curriculum_callback(config: RunConfig, out: Path, curriculum: TorqueCurriculum, points: list | None = None):
    """The SB3 callback that carries out ``curriculum`` on a run (``points``: a resumed run's checks so far,
    :func:`~.curriculum.resumed_checks`; it goes on from the last one's scale, else from ``curriculum.start``).
    It sets the training env's limits when training starts and checks after each rollout once ``every`` steps
    have passed, each check a point of ``curriculum.json``. A check that ends the run
    (:meth:`~.curriculum.TorqueCurriculum.ends_run`) keeps the policy's parameters; SB3 updates the policy once
    more before the next step, where they are put back and training stops."""
    from stable_baselines3.common.callbacks import BaseCallback

    class TorqueCurriculumCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            self.points = list(points or [])
            self.scale = float(self.points[-1]["next_scale"]) if self.points else curriculum.start
            self.nominal = self.physics = None
            self.next = 0
            self.passed = None  # the parameters of the policy whose check ended the run

        def _on_training_start(self):
            self.physics = live_physics(self.training_env)
            self.nominal = self.physics.tau_limits.copy()
            self._apply()
            self.next = self.model.num_timesteps + curriculum.every

        def _apply(self):
            self.physics.tau_limits[:] = self.nominal * self.scale
            self.logger.record("curriculum/torque_scale", self.scale)

        def _on_step(self):
            if self.passed is None:
                return True
            self.model.policy.load_state_dict(self.passed)  # the policy checked, not the one updated since
            return False

        def _on_rollout_end(self):
            if (self.scale <= 1.0 and not curriculum.stop) or self.model.num_timesteps < self.next:
                return
            self.next = self.model.num_timesteps + curriculum.every
            t = time.perf_counter()
            r = evaluate(config.env, scaled_policy(deterministic_policy(self.model), self.scale),
                         episodes=curriculum.episodes, seed=config.seed + CHECK_SEEDS, batched=True,
                         **training_env_kwargs(config.env_kwargs))  # fmt: skip
            before = self.scale
            self.scale, _ = curriculum.after_check(self.scale, r["success_rate"], failed_in_a_row(self.points))
            self.points.append({"timesteps": int(self.model.num_timesteps), "scale": before,
                                "success_rate": r["success_rate"], "next_scale": self.scale,
                                "check_seconds": round(time.perf_counter() - t, 2)})  # fmt: skip
            write_json(out / "curriculum.json", self.points)
            if curriculum.ends_run(before, r["success_rate"]):
                self.passed = copy.deepcopy(self.model.policy.state_dict())
                print(
                    f"curriculum: {r['success_rate']:.0%} succeed at the env's own torque limits "
                    f"({self.model.num_timesteps:,} steps); the run ends with this policy (stop)",
                    flush=True,
                )
            elif self.scale != before:
                self._apply()
                limits = np.array2string(self.physics.tau_limits, precision=1, separator=", ")
                what = "back off" if self.scale > before else "now"
                print(f"curriculum: {r['success_rate']:.0%} succeed at {before:.2f} times the env's torque limits "
                      f"({self.model.num_timesteps:,} steps); {what} {self.scale:.2f} times: {limits} N m", flush=True)  # fmt: skip

    return TorqueCurriculumCallback()
