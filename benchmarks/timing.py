"""Timing helpers shared by the benchmarks: best of several repeats in microseconds, and markdown tables."""

from __future__ import annotations

import time


def per_call_us(fn, *args, number: int | None = None, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean time of ``fn(*args)`` in microseconds (``number`` calls a repeat)."""
    fn(*args)
    if number is None:  # aim at ~0.2 s a repeat
        t0 = time.perf_counter()
        fn(*args)
        one = max(time.perf_counter() - t0, 1e-7)
        number = max(1, int(0.2 / one))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn(*args)
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e6


def table(header, rows) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)
