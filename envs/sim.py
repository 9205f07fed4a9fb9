"""The simulation spec: how an arm is stepped, apart from the task it does.

A :class:`SimSpec` holds the control step ``dt``, the integrator substeps,
the integrator and the joints' viscous damping. It travels with the env's
config, and its defaults come from the robot itself (:attr:`Robot.damping
<mr_gym.symbolic.robots.Robot.damping>`), never from a table keyed by the
robot's name: a user's own arm gets the same sensible settings as a shipped
one. The environments integrate with it, and the model-based baselines read
the same spec to compensate the damping they must overcome.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mr_gym.symbolic.checks import check_count, check_number
from mr_gym.symbolic.robots import Robot

__all__ = ["INTEGRATORS", "SimSpec"]

#: integrator name -> the compiled ``step_work`` method code
INTEGRATORS = {"euler": 0, "rk4": 1}


@dataclass(frozen=True, eq=False)
class SimSpec:
    """How one arm is simulated.

    ``dt``: seconds a control step (the action is held over it); ``substeps``:
    integrator steps within it; ``integrator``: ``"euler"`` (semi-implicit:
    velocity, then position; MuJoCo's default; one dynamics evaluation a
    substep) or ``"rk4"`` (classical Runge-Kutta); ``damping``: viscous joint
    damping ``b`` (N m s/rad, or N s/m for a prismatic joint), the torque
    ``-b qd`` re-evaluated every substep.
    """

    dt: float = 0.02
    substeps: int = 2
    integrator: str = "euler"
    damping: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        object.__setattr__(self, "dt", check_number("dt", self.dt, positive=True, most=1.0))  # a control step
        object.__setattr__(self, "substeps", check_count("substeps", self.substeps))
        if self.substeps > 10_000:
            raise ValueError(f"substeps must be at most 10000; got {self.substeps}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}; got {self.integrator!r}")
        b = np.array(self.damping, dtype=float).reshape(-1)
        if not np.all(np.isfinite(b)) or np.any(b < 0) or np.any(b > 1e12):
            raise ValueError(f"damping must be finite and non-negative (at most 1e12); got {self.damping!r}")
        b.setflags(write=False)
        object.__setattr__(self, "damping", b)

    @classmethod
    def for_robot(cls, robot: Robot, **overrides) -> SimSpec:
        """The spec for ``robot``: its own damping, the default step, with ``overrides`` (``None`` values ignored)."""
        given = {k: v for k, v in overrides.items() if v is not None}
        damping = given.pop("damping", robot.damping)
        try:
            damping = np.broadcast_to(np.asarray(damping, dtype=float), (robot.n,)).copy()
        except ValueError:
            raise ValueError(f"damping must be one number or {robot.n} (one a joint); got {damping!r}") from None
        return cls(damping=damping, **given)

    @property
    def method(self) -> int:
        """The integrator's code for the compiled ``step_work``."""
        return INTEGRATORS[self.integrator]

    def __repr__(self):
        return (f"SimSpec(dt={self.dt}, substeps={self.substeps}, integrator={self.integrator!r}, "
                f"damping={self.damping.tolist()})")  # fmt: skip
