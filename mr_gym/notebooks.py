"""Running a teaching notebook top to bottom as shipped: the one way the tests, the course site and a
handout's check execute one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["execute"]


def execute(nb, cwd: Path | str, *, timeout: int = 900, env: dict | None = None):
    """Run every cell of ``nb`` (an ``nbformat`` notebook, filled in place with its outputs and returned) in a
    fresh ``python3`` kernel started in ``cwd``; a failing cell raises nbclient's ``CellExecutionError``
    naming it. ``env`` is the kernel's environment (default: this process's).

    The kernel talks over IPC sockets in a private temporary folder, not TCP: kernels started at the same
    moment by parallel test workers raced for the same free TCP ports, and a client whose kernel lost the
    race waited on a reply that went elsewhere until the cell's timeout (seen: a CI run stuck 10 minutes).
    No network port is opened either."""
    from nbclient import NotebookClient
    from traitlets.config import Config

    with tempfile.TemporaryDirectory(prefix="mr-gym-kernel-") as sockets:
        config = Config()
        config.KernelManager.transport = "ipc"  # the client's own kernel manager (it shuts the kernel down)
        config.KernelManager.ip = os.path.join(sockets, "kernel")
        client = NotebookClient(nb, timeout=timeout, kernel_name="python3", config=config,
                                resources={"metadata": {"path": str(cwd)}})  # fmt: skip
        client.execute(env=dict(os.environ) if env is None else env)
    return nb
