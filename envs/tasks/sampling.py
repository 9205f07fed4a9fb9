"""Sampling shared by the tasks: joint vectors around an arm's home, within its limits."""

from __future__ import annotations

__all__ = ["sample_around_home", "uniform"]


def uniform(rng, low, high, n: int):
    """``rng.uniform(low, high, n)``'s very numbers (NumPy computes ``low + (high - low) U[0, 1)``, draw by draw),
    without its broadcasting of array bounds."""
    return low + (high - low) * rng.random(n)


def sample_around_home(physics, home, rng, spread):
    """A joint vector: ``home`` plus uniform noise of +-``spread`` clipped into the limits, or (no home) uniform
    within the limits of ``physics``' robot."""
    if home is None:
        lim = physics.robot.q_limits
        return uniform(rng, lim[:, 0], lim[:, 1], physics.n)
    return physics.within_limits(home + uniform(rng, -spread, spread, physics.n))
