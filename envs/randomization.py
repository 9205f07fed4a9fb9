"""Domain randomization: each episode of each arm drawn with its own physical parameters, with no recompiling.

:class:`Randomization` says what is drawn, and from which range; :class:`ArmDraws` holds what a batch of arms
drew at their last resets, in the arrays the randomized step kernel reads (:mod:`mr_gym.envs.fused_random`).
Every range is uniform; every draw comes from the sub-env's own seeded generator, at its reset, after the
task's own draws (start and target are those of the same seed without randomization):

- ``payload_mass`` (kg) and ``payload_offset`` (m, a box in the tool frame): a point mass at the tool.
- ``mass_scale``: each link's mass and rotational inertia times a factor (its centre of mass kept).
- ``com_shift`` (m): each link's centre of mass moved by up to this, each coordinate uniform in ``+-com_shift``
  (its rotational inertia about the centre of mass kept).
- ``damping_scale``: each joint's viscous damping times a factor.
- ``friction``: each joint's Coulomb friction torque, as a fraction of its torque limit.
- ``actuator_scale``: each joint's torque (velocity control: its speed) times a factor.
- ``obs_noise``: the standard deviation of Gaussian noise added to every observation entry, every step (in the
  observation's own units; the noisy value clipped into the observation space).
- ``action_delay``: the probability that an episode's actions act one step late (the first step applies zero).

The inertial fields (payload, mass scale, centre-of-mass shift) move each link's ten inertial parameters (ch 8.2,
:mod:`mr_gym.symbolic.parameters`: ``m``, ``m c``, ``I`` about the link frame ``{i}``): mass and inertia scaled
together, a centre of mass moved by Steiner's theorem ``I_o = I_c + m (c^T c 1 - c c^T)`` (ch 8.2.1), a point
mass at ``p`` adding ``m_p``, ``m_p p`` and ``m_p (p^T p 1 - p p^T)`` to the last link.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from mr_gym.symbolic.checks import check_fields
from mr_gym.symbolic.parameters import inertial_parameters, point_mass_parameters

from .kernels import restart_noise

__all__ = ["FRICTION_SPEED", "ArmDraws", "Randomization"]

#: the joint speed (rad/s, or m/s) within which Coulomb friction ``f sigma(qd / FRICTION_SPEED)`` fades in
#: (``sigma(x) = x / sqrt(1 + x^2)``: :mod:`mr_gym.envs.fused_random`)
FRICTION_SPEED = 0.01


def _number(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"randomize: {name} must be a number; got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"randomize: {name} must be finite; got {value!r}")
    return x


def _range(name: str, value, least: float, most: float, unit: str) -> tuple[float, float]:
    """A ``(low, high)`` range (a single number: that value) within ``[least, most]``."""
    pair = value if isinstance(value, (list, tuple)) else (value, value)
    if len(pair) != 2:
        raise ValueError(f"randomize: {name} must be a number or (low, high){unit}; got {value!r}")
    low, high = (_number(name, v) for v in pair)
    if low > high:
        raise ValueError(f"randomize: {name} has low {low:g} > high {high:g}")
    if low < least or high > most:
        raise ValueError(f"randomize: {name} must lie within [{least:g}, {most:g}]{unit}; got {value!r}")
    return low, high


def _one(name: str, value, least: float, most: float, unit: str) -> float:
    """One number within ``[least, most]`` (a field that is a single value, not a range: refused as a pair)."""
    if isinstance(value, (list, tuple)):
        raise ValueError(f"randomize: {name} is one number{unit} (the most it can be), not a range; got {value!r}")
    return _range(name, value, least, most, unit)[0]


def _box(name: str, value) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A box ``((x, y, z) low, (x, y, z) high)``; a single ``(x, y, z)``: that point."""
    v = value if isinstance(value, (list, tuple)) else ()
    if len(v) == 3 and not any(isinstance(x, (list, tuple)) for x in v):
        v = (v, v)
    if len(v) != 2 or not all(isinstance(c, (list, tuple)) and len(c) == 3 for c in v):
        raise ValueError(f"randomize: {name} must be (x, y, z) or ((x, y, z) low, (x, y, z) high) in m; got {value!r}")
    low, high = (tuple(_number(name, x) for x in c) for c in v)
    if any(a > b for a, b in zip(low, high)):
        raise ValueError(f"randomize: {name} has a low corner {low} above its high corner {high}")
    return low, high


@dataclass(frozen=True)
class Randomization:
    """What each episode draws (module doc); the defaults are the nominal arm. A range is ``(low, high)`` or
    one number (that value); ``payload_offset`` a point ``(x, y, z)`` or a box ``(low corner, high corner)``.

    ``Randomization(payload_mass=(0, 3), mass_scale=(0.8, 1.2), damping_scale=(0.5, 2))``, or the same as a
    dict (:meth:`from_value`): ``{"payload_mass": [0, 3]}``. A bad value is a ``ValueError`` naming the field.
    """

    payload_mass: tuple = (0.0, 0.0)  # kg
    payload_offset: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # m, in the tool frame
    mass_scale: tuple = (1.0, 1.0)
    com_shift: float = 0.0  # m
    damping_scale: tuple = (1.0, 1.0)
    friction: tuple = (0.0, 0.0)  # fractions of the torque limits
    actuator_scale: tuple = (1.0, 1.0)
    obs_noise: float = 0.0  # observation units
    action_delay: float = 0.0  # probability

    def __post_init__(self):
        put = object.__setattr__
        put(self, "payload_mass", _range("payload_mass", self.payload_mass, 0.0, 1e4, " kg"))
        put(self, "payload_offset", _box("payload_offset", self.payload_offset))
        put(self, "mass_scale", _range("mass_scale", self.mass_scale, 1e-3, 1e3, ""))
        put(self, "com_shift", _one("com_shift", self.com_shift, 0.0, 10.0, " m"))
        put(self, "damping_scale", _range("damping_scale", self.damping_scale, 0.0, 1e3, ""))
        put(self, "friction", _range("friction", self.friction, 0.0, 1.0, " (fractions of the torque limits)"))
        put(self, "actuator_scale", _range("actuator_scale", self.actuator_scale, 0.0, 1e3, ""))
        put(self, "obs_noise", _one("obs_noise", self.obs_noise, 0.0, 1e3, ""))
        put(self, "action_delay", _one("action_delay", self.action_delay, 0.0, 1.0, " (a probability)"))

    @classmethod
    def from_value(cls, value) -> Randomization | None:
        """``None`` (no randomization), a :class:`Randomization`, or a dict of its fields (an unknown name is a
        ``ValueError`` that lists them)."""
        if value is None or isinstance(value, cls):
            return value
        return cls(**check_fields("randomize", value, cls, "a Randomization, a dict of its fields or None"))

    def to_dict(self) -> dict:
        """The fields as plain lists and numbers (JSON, TOML)."""
        return {k: (np.array(v).tolist() if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @property
    def inertial(self) -> bool:
        """Whether the links' inertial parameters are drawn (a payload, a mass scale or a centre-of-mass shift)."""
        return self.payload_mass != (0.0, 0.0) or self.mass_scale != (1.0, 1.0) or self.com_shift > 0


class ArmDraws:
    """What ``B`` arms of one robot drew at their last resets, as the randomized step kernel reads it.

    Per arm: :attr:`params` ``(B, 10 n)`` (the links' inertial parameters, :mod:`mr_gym.symbolic.parameters`),
    :attr:`damping`, :attr:`friction` (N m, or N for a prismatic joint) and :attr:`scale` ``(B, n)``,
    :attr:`delay` ``(B,)``, :attr:`pending` (the action a delayed arm applies next), and the Gaussian noise of
    its next observation, :attr:`noise` ``(B, m)``, from its own stream :attr:`streams` (PCG64, seeded at the
    reset: :mod:`mr_gym.symbolic.jit.pcg64`).
    """

    def __init__(self, spec: Randomization, robot, num: int, damping, tau_limits):
        self.spec = spec
        n = self.n = robot.n
        self.nominal = inertial_parameters(robot).reshape(n, 10)
        self.free = self._free_parameters()
        self.tool = np.asarray(robot.Mlist[n], dtype=float)  # T_{n, tool}
        self._damping, self._tau_limits = damping, tau_limits  # the physics' own (nominal) arrays
        self.params = np.tile(self.nominal.ravel(), (num, 1))
        self.damping = np.tile(np.asarray(damping, float), (num, 1))
        self.friction = np.zeros((num, n))
        self.scale = np.ones((num, n))
        self.delay = np.zeros(num, bool)
        self.pending = np.zeros((num, n))
        self.noise = np.zeros((num, 0), np.float32)
        self.streams = np.zeros((num, 4), np.uint64)
        self.drawn = {
            "payload_mass": np.zeros(num),
            "payload_offset": np.zeros((num, 3)),
            "mass_scale": np.ones((num, n)),
            "com_shift": np.zeros((num, n, 3)),
            "damping_scale": np.ones((num, n)),
            "actuator_scale": np.ones((num, n)),
        }

    def _free_parameters(self) -> np.ndarray:
        """Which of the ``10 n`` inertial parameters a draw can make nonzero, so that the step reads only those
        (:meth:`mr_gym.symbolic.CompiledModel.parametric_kernels_for`): the nominal arm's nonzero ones (a mass
        scale keeps a zero), every one of the last link with a payload, every one of each link with mass with a
        centre-of-mass shift (a massless link's stay 0: it has no centre of mass to move)."""
        free = self.nominal != 0
        if self.spec.payload_mass[1] > 0:
            free[-1] = True
        if self.spec.com_shift > 0:
            free[self.nominal[:, 0] > 0] = True
        return free.ravel()

    def _count(self) -> int:
        """The uniform numbers a reset draws: payload mass 1, offset 3, mass scale n, centre-of-mass shift 3 n,
        damping scale n, friction n, actuator scale n, delay 1. Every field draws, randomized or not, so each
        field's numbers are the same whatever the others' ranges."""
        return 5 + 7 * self.n

    def observe(self, size: int) -> None:
        """Hold noise for observations of ``size`` entries."""
        self.noise = np.zeros((self.params.shape[0], size), np.float32)

    def draw(self, idx, rngs) -> None:
        """Arms ``idx`` draw their episode's parameters, each from its generator ``rngs[i]``: ``K`` uniform
        numbers, then four 64-bit words that seed its observation noise."""
        idx = np.asarray(idx, dtype=np.int64)
        if idx.size == 0:
            return
        U = np.empty((idx.size, self._count()))
        words = np.empty((idx.size, 4), np.uint64)
        for r, i in enumerate(idx):
            U[r] = rngs[i].random(U.shape[1])
            words[r] = rngs[i].integers(2**64, size=4, dtype=np.uint64)
        s, n = self.spec, self.n
        cut = np.cumsum([1, 3, n, 3 * n, n, n, n])
        mass, offset, mscale, shift, dscale, fric, ascale, delay = np.split(U, cut, axis=1)

        def scaled(u, rng):
            return rng[0] + (rng[1] - rng[0]) * u

        lo, hi = np.array(s.payload_offset)
        payload, offset = scaled(mass[:, 0], s.payload_mass), lo + (hi - lo) * offset
        mscale = scaled(mscale, s.mass_scale)
        shift = s.com_shift * (2 * shift - 1).reshape(-1, n, 3)
        params = self._inertial(payload, offset, mscale, shift).reshape(idx.size, -1)
        if np.any(params[:, ~self.free]):  # the step's kernels read only the free parameters
            raise RuntimeError("randomize drew an inertial parameter outside the free ones: please report this")
        self.params[idx] = params
        dscale, ascale = scaled(dscale, s.damping_scale), scaled(ascale, s.actuator_scale)
        self.damping[idx] = self._damping * dscale
        self.friction[idx] = scaled(fric, s.friction) * self._tau_limits
        self.scale[idx] = ascale
        self.delay[idx] = delay[:, 0] < s.action_delay
        self.pending[idx] = 0.0
        for key, value in (("payload_mass", payload), ("payload_offset", offset), ("mass_scale", mscale),
                           ("com_shift", shift), ("damping_scale", dscale), ("actuator_scale", ascale)):  # fmt: skip
            self.drawn[key][idx] = value
        restart_noise(idx, words, self.spec.obs_noise, self.noise, self.streams)

    def _inertial(self, payload, offset, mscale, shift):
        """The ``(R, n, 10)`` inertial parameters of ``R`` arms: the nominal links' scaled by ``mscale`` ``(R, n)``,
        their centres of mass moved by ``shift`` ``(R, n, 3)``, the point mass ``payload`` ``(R,)`` at ``offset``
        ``(R, 3)`` in the tool frame added to the last link (module doc)."""
        pi = mscale[..., None] * self.nominal
        if self.spec.com_shift > 0:
            m = pi[..., 0]  # a massless link (a URDF's dummy) has no centre of mass to move: c = 0 there
            c = np.divide(pi[..., 1:4], pi[..., :1], out=np.zeros_like(pi[..., 1:4]), where=pi[..., :1] > 0)
            # Steiner's theorem both ways: the link is its inertia about c plus a point mass m at c, so moving
            # the point mass from c to c + shift moves m c and I_o together, I_c kept
            pi += point_mass_parameters(m, c + shift) - point_mass_parameters(m, c)
        p = offset @ self.tool[:3, :3].T + self.tool[:3, 3]  # the payload in the last link's frame {n}
        pi[:, -1] += point_mass_parameters(payload, p)
        return pi

    def parameters(self, i=None) -> dict:
        """What arm ``i`` drew (Python numbers and arrays), or every arm's (arrays with a leading ``B``):
        ``payload_mass`` (kg), ``payload_offset`` (m, tool frame), ``mass_scale`` and ``com_shift`` (m) per link,
        ``damping_scale`` and ``damping``, ``friction`` (N m) and ``actuator_scale`` per joint, ``action_delay``,
        ``obs_noise`` and ``inertial_parameters`` (``10 n``, :func:`~mr_gym.symbolic.inertial_parameters`' order)."""
        rows = slice(None) if i is None else i
        out = {k: v[rows].copy() for k, v in self.drawn.items()}
        out["damping"] = self.damping[rows].copy()
        out["friction"] = self.friction[rows].copy()
        out["action_delay"] = self.delay[rows].copy()
        out["obs_noise"] = np.full(self.delay.shape, self.spec.obs_noise)[rows].copy()
        out["inertial_parameters"] = self.params[rows].copy()
        if i is not None:
            out = {k: v.item() if v.ndim == 0 else v for k, v in out.items()}
        return out
