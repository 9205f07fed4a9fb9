"""Measurements made in a fresh process, each a module of this package run as ``python -m benchmarks.fresh.NAME``
that prints one JSON line last. This package imports nothing heavy: what a child times is its own imports.

``cache`` given: a cold start, ``MR_GYM_CACHE`` set to it (an empty folder the first time) and
``NUMBA_CACHE_DIR`` unset; ``None``: the caller's own caches.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

__all__ = ["ROOT", "cold", "run"]

#: the repository: the working folder of a child, so that ``benchmarks`` is importable there
ROOT = Path(__file__).resolve().parents[2]


def run(name: str, *args, cache=None) -> dict:
    """``python -m benchmarks.fresh.<name> ARGS`` in a fresh interpreter (no ``PYTHONPATH``); its last JSON line."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if cache is not None:
        env.pop("NUMBA_CACHE_DIR", None)
        env["MR_GYM_CACHE"] = str(cache)
    p = subprocess.run([sys.executable, "-m", f"benchmarks.fresh.{name}", *map(str, args)], env=env, cwd=ROOT,
                       capture_output=True, text=True)  # fmt: skip
    if p.returncode:
        raise RuntimeError(f"benchmarks.fresh.{name} {' '.join(map(str, args))} failed:\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def cold(name: str, *args, repeat: int = 2) -> dict:
    """:func:`run` of ``name`` with ``args`` in a fresh process with an empty cache each time, the faster (by its
    ``"first_call"``) of ``repeat`` runs."""
    import tempfile

    runs = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as cache:
            runs.append(run(name, *args, cache=cache))
    return min(runs, key=lambda r: r["first_call"])
