"""Running a teaching notebook top to bottom: the one way the tests, the course site and a handout's check
execute one.

A notebook's length is its ``FAST`` flag, set in a collapsed cell tagged ``parameters`` (papermill's
convention): ``FAST = False`` as shipped, the full length a student runs and the tests check. ``execute(nb,
cwd, fast=True)`` runs a shortened copy by adding a cell ``FAST = True``, tagged ``injected-parameters``,
right after it (as ``papermill -p FAST True`` does); the notebook's own cells never read the environment.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["PARAMETERS_TAG", "execute", "with_fast"]

#: the tag of the cell that holds a notebook's settings (``FAST``)
PARAMETERS_TAG = "parameters"


def with_fast(nb):
    """``nb`` with a cell ``FAST = True`` after its ``parameters`` cell (in place; returned). A notebook without
    that cell is an error: it has no length to shorten."""
    import nbformat

    tagged = [i for i, c in enumerate(nb.cells) if PARAMETERS_TAG in c.get("metadata", {}).get("tags", [])]
    if not tagged:
        raise ValueError(f"the notebook has no cell tagged {PARAMETERS_TAG!r} to set FAST in")
    cell = nbformat.v4.new_code_cell("FAST = True", metadata={"tags": ["injected-parameters"]})
    nb.cells.insert(tagged[0] + 1, cell)
    return nb


def execute(nb, cwd: Path | str, *, timeout: int = 900, env: dict | None = None, fast: bool = False):
    """Run every cell of ``nb`` (an ``nbformat`` notebook, filled in place with its outputs and returned) in a
    fresh ``python3`` kernel started in ``cwd``; a failing cell raises nbclient's ``CellExecutionError``
    naming it. ``env`` is the kernel's environment (default: this process's). ``fast=True`` runs it shortened
    (:func:`with_fast`); the default runs it as shipped.

    The kernel talks over IPC sockets in a private temporary folder, not TCP, so kernels started at the same
    moment (parallel test workers, the site build) cannot take each other's ports, and no network port is
    opened."""
    from nbclient import NotebookClient
    from traitlets.config import Config

    if fast:
        with_fast(nb)
    with tempfile.TemporaryDirectory(prefix="mr-gym-kernel-") as sockets:
        config = Config()
        config.KernelManager.transport = "ipc"  # the client's own kernel manager (it shuts the kernel down)
        config.KernelManager.ip = os.path.join(sockets, "kernel")
        client = NotebookClient(nb, timeout=timeout, kernel_name="python3", config=config,
                                resources={"metadata": {"path": str(cwd)}})  # fmt: skip
        client.execute(env=dict(os.environ) if env is None else env)
    return nb
