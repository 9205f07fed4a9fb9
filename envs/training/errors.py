"""The errors of a training run, shared by every module of the room."""

from __future__ import annotations

__all__ = ["RunError", "RunInterrupted"]


class RunError(ValueError):
    """A run that cannot be trained, loaded or evaluated as asked; the message says why (the CLI prints it)."""


class RunInterrupted(RunError):
    """Training was interrupted (Ctrl-C); the model and a consistent run folder were saved; ``resume`` continues it."""
