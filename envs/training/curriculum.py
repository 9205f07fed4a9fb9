"""A torque curriculum: a run's motors start stronger than the env's and are weakened towards the env's own
each time the policy succeeds at the strength it has (``mr-gym train --curriculum start=4``). The callback that carries it out is
:func:`~.callbacks.curriculum_callback`.

Why: on the swing-ups the motor is too weak to lift the arm (the Pendubot's shoulder has 0.41 of the torque
that holds its arm straight out), so the policy must pump energy over several swings before it ever sees the
top, and it never learns the catch there (docs/training.md, the swing-ups' notes). With four times the torque it
lifts the arm and learns to balance it in a few million steps; the balance is kept while the motor is weakened
step by step, and the swing grows as it must.

The schedule is driven by the deterministic policy's success, not by the step count: every ``every`` steps it
runs ``episodes`` seeded episodes (seeds ``seed + 20000`` on) at the limits it trains with, and if at least
``threshold`` of them succeed the limits are multiplied by ``factor``, never below the env's own (scale 1). With
``back_off = N``, ``N`` failed checks in a row at one scale raise it one step again (divided by ``factor``, not
above ``start``): a policy that lost the catch at a weaker motor relearns it at the stronger one it last passed.
Each check is counted as training time (it decides what is trained next) and is a point of the run's
``curriculum.json``, which ``mr-gym train --resume`` reads back: it goes on from the scale of the last check up
to the model it resumes. With ``stop = true`` the checks go on at the env's own limits, and the first that
passes there ends the run with the policy it checked (SB3's ``StopTrainingOnRewardThreshold``, on the success
at the env's own motor): a run's last model is otherwise a draw (docs/training.md, the swing-ups' notes).
The learning curve and every evaluation of the run are at the env's own limits.
Whatever the env derives from its limits follows them while they are scaled: a randomized friction (a fraction
of the limits) and, on the reaching tasks, the targets the motors can hold still.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from mr_gym.symbolic.checks import check_fields

from .errors import RunError
from .limits import real_number, whole_number

__all__ = ["CHECK_SEEDS", "TorqueCurriculum", "failed_in_a_row", "live_physics", "resumed_checks", "scaled_policy"]

#: the evaluation seeds of the curriculum's checks start here (past the run's seed; the curve's are at 10000)
CHECK_SEEDS = 20_000


@dataclass(frozen=True)
class TorqueCurriculum:
    """The schedule of a run's torque limits, as multiples (the *scale*) of the env's own.

    ``start`` (>= 1): the first scale; ``factor`` (0 < factor < 1): what a passed check multiplies it by;
    ``threshold`` (0-1]: the deterministic policy's success at the current scale that passes a check;
    ``every``: steps between checks; ``episodes``: seeded episodes a check runs; ``back_off``: failed checks in a
    row that raise the scale one step (0: never); ``stop``: whether a passed check at the env's own limits ends
    the run (checks go on there only then).
    """

    start: float = 4.0
    factor: float = 0.9
    threshold: float = 0.8
    every: int = 500_000
    episodes: int = 64
    back_off: int = 0
    stop: bool = False

    #: the fields added since the first runs with a curriculum, as those ran (a run config's older table lacks them)
    LATER_FIELDS = {"back_off": 0, "stop": False}

    def __post_init__(self):
        _number("start", self.start, 1.0, 100.0, "from 1 (the env's own limits) to 100")
        _number("factor", self.factor, 0.0, 1.0, "between 0 and 1, both excluded", open_low=True, open_high=True)
        _number("threshold", self.threshold, 0.0, 1.0, "in (0, 1]", open_low=True)
        object.__setattr__(self, "every", _count("every", self.every, 1, 10**10))
        object.__setattr__(self, "episodes", _count("episodes", self.episodes, 1, 10_000))
        object.__setattr__(self, "back_off", _count("back_off", self.back_off, 0, 10_000))
        if not isinstance(self.stop, bool):
            raise RunError(f"curriculum stop must be true or false; got {self.stop!r}")
        for name in ("start", "factor", "threshold"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_dict(cls, d) -> TorqueCurriculum | None:
        """A run config's ``curriculum`` table (missing fields the defaults), checked; ``None`` for no curriculum:
        ``{}``, ``None`` or ``start = 1`` (the env's own limits from the first step)."""
        if d is None or d == {}:
            return None
        try:
            d = check_fields(
                "curriculum", d, cls, "a table of start, factor, threshold, every, episodes, back_off, stop"
            )
        except ValueError as e:
            raise RunError(str(e)) from None
        curriculum = cls(**d)
        return curriculum if curriculum.start > 1.0 else None

    def to_dict(self) -> dict:
        return asdict(self)

    def next_scale(self, scale: float, success: float) -> float:
        """The scale after a check whose success rate was ``success``: lowered by ``factor`` (not below 1) if it
        reached ``threshold``, else kept."""
        return max(1.0, scale * self.factor) if success >= self.threshold else scale

    def after_check(self, scale: float, success: float, failed: int) -> tuple[float, int]:
        """The scale after a check, and the failed checks in a row at it (``failed`` before this one): lowered on
        a pass (:meth:`next_scale`); on the ``back_off``-th failure in a row raised one step, not above ``start``,
        and the count begun again."""
        if success >= self.threshold:
            return self.next_scale(scale, success), 0
        failed += 1
        if self.back_off and failed >= self.back_off:
            return min(self.start, scale / self.factor), 0
        return scale, failed

    def ends_run(self, scale: float, success: float) -> bool:
        """Whether a check at ``scale`` whose success rate was ``success`` ends the run: ``stop`` set, the scale
        the env's own, the threshold reached."""
        return self.stop and scale <= 1.0 and success >= self.threshold


def _number(name, value, low, high, what, open_low=False, open_high=False):
    ok = (
        real_number(value)
        and (value > low if open_low else value >= low)
        and (value < high if open_high else value <= high)
    )
    if not ok:
        raise RunError(f"curriculum {name} must be a number {what}; got {value!r}")


def _count(name, value, low, high) -> int:
    """A whole number (``5e5`` too, as every count of a run) from ``low`` to ``high``, as an int."""
    n = whole_number(value)
    if n is None or not low <= n <= high:
        raise RunError(f"curriculum {name} must be a whole number from {low:,} to {high:,}; got {value!r}")
    return n


def live_physics(venv):
    """The batched physics a training vector env steps (under SB3's wrappers: ``VecMonitor``, ...): the native
    vector env's, or the one env's of a ``DummyVecEnv``."""
    while hasattr(venv, "venv") and not hasattr(venv.venv, "task"):  # SB3's VecEnvWrapper chain
        venv = venv.venv
    if hasattr(venv, "venv") and hasattr(venv.venv, "task"):  # SB3VecEnv: the native vector env inside
        return venv.venv.task.physics
    if hasattr(venv, "envs"):  # DummyVecEnv of one mr-gym env
        return venv.envs[0].unwrapped.task.physics
    raise RunError(f"a torque curriculum needs an mr-gym env's physics; {type(venv).__name__} has none")


def scaled_policy(policy_factory, scale: float):
    """A policy factory (as :func:`~mr_gym.envs.baselines.evaluate` takes) that first multiplies the env's torque
    limits by ``scale``: the env is built, handed to the factory, and only then reset and stepped."""

    def make(env):
        physics = env.unwrapped.task.physics if hasattr(env, "unwrapped") else env.task.physics
        physics.tau_limits[:] = physics.tau_limits * scale
        return policy_factory(env)

    return make


def resumed_checks(points: list, timesteps: int) -> list:
    """The checks of a run's ``curriculum.json`` up to ``timesteps`` (the model a resume loads: its last checkpoint
    may be older than the last check), each a dict with ``timesteps`` and ``next_scale``; else a
    :class:`RunError`. The last one's ``next_scale`` is where the resumed run stands (:func:`failed_in_a_row`: how
    many failed checks lead up to it)."""
    for p in points:
        ok = isinstance(p, dict) and all(real_number(p.get(k)) for k in ("timesteps", "next_scale"))
        if not ok or p["next_scale"] < 1.0:
            raise RunError(f"curriculum.json is not a curriculum's checks: a point {p!r} lacks steps and a scale >= 1")
    return [p for p in points if p["timesteps"] <= timesteps]


def failed_in_a_row(points: list) -> int:
    """The failed checks at the end of a run's checks: those that left the scale as it was (a pass lowers it, a
    back-off raises it)."""
    n = 0
    for p in reversed(points):
        if p["next_scale"] != p.get("scale"):
            break
        n += 1
    return n
