"""Swing-up of an underactuated planar arm: from hanging to upright, then balance, with a joint that has no motor.

A passive joint is ch 8's equations of motion with that row's torque zero (``actuated=``, the physics' mask: the
action has one entry for each actuated joint). The Acrobot drives the elbow, the Pendubot the shoulder; both are the
planar 2R in a vertical plane, with torque limits too small to lift the arm directly (the Pendubot's 8 N m against
the 19.6 N m that holds the arm straight out; the Acrobot's 4 N m against the 4.9 N m that holds the forearm out),
so the arm must pump energy in, swing by swing, and be caught at the top.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.vector import VectorEnv

from mr_gym.symbolic.checks import check_number

from ..env import ArmEnv, ArmVectorEnv
from ..layout import ObsLayout
from ..task import ArmTask
from .sampling import uniform

__all__ = ["STARTS", "SwingUpEnv", "SwingUpTask", "SwingUpVectorEnv"]

#: where an episode starts (``start=``): hanging (the swing-up) or upright (the balance alone), at rest
STARTS = ("hanging", "upright")


class SwingUpTask(ArmTask):
    """Start hanging at rest (each joint within ``start_spread``, 0.1 rad, of it), end upright: every joint within
    ``upright_tolerance`` of the upright configuration (wrapped) for ``hold_seconds`` running. ``start="upright"``
    starts within ``start_spread`` of upright instead, at rest: the balance alone (the catch a swing-up ends in)."""

    name = "swing_up"
    info_keys = ("upright_error", "held", "reward_height", "reward_upright", "reward_ctrl")
    reset_options = {"q": "joints", "qd": "speeds"}
    observe_kernel = "swing_up"

    def __init__(
        self,
        num=1,
        robot="planar_2r",
        *,
        actuated=(False, True),
        upright_tolerance: float = 0.2,
        hold_seconds: float = 2.0,
        upright_bonus: float = 1.0,
        start: str = "hanging",
        start_spread: float = 0.1,
        **kwargs,
    ):
        super().__init__(num, robot, actuated=actuated, **kwargs)
        p = self.physics
        r = p.robot
        g = np.asarray(r.gravity, dtype=float)
        if not r.planar or abs(g[2]) > 1e-12 or not np.any(g[:2]):
            raise ValueError(f"robot {r.name!r}: a swing-up needs a planar arm in a vertical plane (gravity in its "
                             f"plane); got gravity {g.tolist()}")  # fmt: skip
        if not p.wrap.all():
            raise ValueError("a swing-up needs joints that turn freely (every joint wraps)")
        self.upright_tolerance = check_number("upright_tolerance", upright_tolerance, positive=True)
        self.hold_seconds = check_number("hold_seconds", hold_seconds, positive=True)
        self.upright_bonus = check_number("upright_bonus", upright_bonus)
        if start not in STARTS:
            raise ValueError(f"start must be one of {', '.join(map(repr, STARTS))}; got {start!r}")
        self.start = start
        self.start_spread = check_number("start_spread", start_spread, most=math.pi)
        self.length = float(r.M[0, 3])  # the links' lengths (the arm lies along x at q = 0)
        #: the upright configuration: the first link against gravity, the others straight (and hanging: with it)
        self.upright = np.zeros(p.n)
        self.upright[0] = math.atan2(-g[1], -g[0])
        self.hanging = np.zeros(p.n)
        self.hanging[0] = math.atan2(g[1], g[0])
        self.held = np.zeros(p.num)  # each arm's seconds upright, running
        self._step_dt = 0.0
        self._weights = np.array([self.upright_bonus, self.ctrl_cost, self.upright_tolerance, self.hold_seconds,
                                  self.length])  # fmt: skip
        n = p.n
        self.layout = ObsLayout([("cos_q", n), ("sin_q", n), ("qd", n), ("tip", 2)])
        self._offsets = self.layout.offsets(list(self.layout))
        self.single_observation_space = self.layout.box(
            {"cos_q": (-1, 1), "sin_q": (-1, 1), "qd": (-1, 1), "tip": (-1, 1)}
        )
        self.alloc_obs()
        p.thread_choice("observe", self.observe_kernel)

    def sample(self, i, rng, options):
        p = self.physics
        s = self.start_spread
        p.q[i] = (self.upright if self.start == "upright" else self.hanging) + uniform(rng, -s, s, p.n)
        p.qd[i] = 0.0
        self.held[i] = 0.0
        for key, where in (("q", p.q), ("qd", p.qd)):
            if key in options:
                where[i] = options[key]

    def step(self, action):
        self._step_dt = self.physics.dt  # the time upright counts on steps, not on resets
        try:
            return super().step(action)
        finally:
            self._step_dt = 0.0

    def observe_args(self, rows=slice(None)):
        p = self.physics
        return (p.q[rows], p.qd[rows], p.a[rows], self.upright, self.held[rows], self._step_dt, p.qd_limits,
                self._weights, self._offsets, self.obs[rows], self.out[rows])  # fmt: skip

    def render_targets(self, i):
        return {"reference": self.upright.copy(), "passive": ~self.physics.actuated}


_DOC = """
    ## Description
    The planar 2R of :func:`mr_gym.symbolic.robots.planar_2r` (uniform 1 m, 1 kg rods) in a vertical plane, one
    joint passive (``actuated``): ch 8's forward dynamics with that joint's torque 0, integrated as every env's
    (semi-implicit Euler, here 4 substeps of 5 ms, the robot's joint damping). The arm starts hanging at rest and
    must swing up and balance upright.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the actuated joint's torque as a fraction of its limit (``tau_limits``).

    ## Observation Space
    ``Box(float32)`` of ``cos q`` (2), ``sin q`` (2), ``qd / qd_limits`` (2) and the tip's position over the arm's
    length (2).

    ## Rewards
    ``h + upright_bonus [upright] - ctrl_cost |action|^2``: ``h`` the tip's height over the arm's length (-1
    hanging, 1 upright), the bonus (1) while every joint is within ``upright_tolerance`` (0.2 rad) of upright.
    ``info`` has ``upright_error`` (the largest joint error, rad), ``held`` (seconds upright, running),
    ``reward_height``, ``reward_upright``, ``reward_ctrl`` and ``is_success`` (upright for ``hold_seconds``, 2 s).

    ## Starting State
    Hanging, each joint within +-``start_spread`` (0.1 rad) of it, at rest; with ``start="upright"``, upright (the
    balance alone: the catch that ends a swing-up); ``reset(options={"q": ..., "qd": ...})`` sets them.

    ## Episode End
    Truncation after 500 steps (10 s); termination only if the integration became unstable.

    ## Arguments
    ``actuated`` (two booleans), ``upright_tolerance``, ``hold_seconds``, ``upright_bonus``, ``start`` (``"hanging"``
    or ``"upright"``), ``start_spread`` (rad), ``ctrl_cost``, ``sim``
    or its fields, ``robot`` (a planar arm in a vertical plane) and ``robot_kwargs`` (``tau_limits``), ``render_mode``
    (the upright configuration as a ghost, the passive joint hollow).

    ## Version History
    * v0: initial release.
"""


class SwingUpEnv(ArmEnv):
    __doc__ = (
        """Swing an underactuated planar arm (Acrobot: elbow driven; Pendubot: shoulder driven) up and hold it.
"""
        + _DOC
    )
    task_class = SwingUpTask


class SwingUpVectorEnv(ArmVectorEnv, VectorEnv):  # VectorEnv named: skrl reads direct bases
    """The native batched form of :class:`SwingUpEnv`."""

    task_class = SwingUpTask
