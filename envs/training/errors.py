"""The errors of a training run and the one check of a count argument, shared by every module of the room."""

from __future__ import annotations

from mr_gym.symbolic.checks import check_count

__all__ = ["RunError", "RunInterrupted", "count"]


class RunError(ValueError):
    """A run that cannot be trained, loaded or evaluated as asked; the message says why (the CLI prints it)."""


class RunInterrupted(RunError):
    """Training was interrupted (Ctrl-C); the model and a consistent run folder were saved; ``resume`` continues it."""


def count(flag: str, value, least: int = 1) -> int:
    """``value`` if it is a whole number ``>= least`` (:func:`~mr_gym.symbolic.checks.check_count`); else a
    :class:`RunError` naming the flag."""
    try:
        return check_count(flag, value, least)
    except ValueError as e:
        raise RunError(str(e)) from None
