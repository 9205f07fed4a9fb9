"""How the compiled model scales with the arm: cold build to a ready environment, the full model, generated
code size and per-call speed beside pinocchio, for arms of 2 to 10 joints (shipped, from URDF, synthetic).

    python -m benchmarks.scaling

"Env-ready" is a fresh process with an empty cache, from ``import`` to one environment step and one call of
each kernel the model-based controller uses (forward kinematics, space Jacobian, inverse dynamics): what
``gym.make`` of that arm costs the first time. "Full model" adds every other kernel, the Christoffel symbols
included. pinocchio's model of each arm is built by ``to_pinocchio`` from the same ``Robot`` (for the URDF
arms, pinocchio's own parser gives the same numbers: tests/test_urdf.py).
"""

from __future__ import annotations

import tempfile
import time

import numpy as np
import pinocchio as pin

from mr_gym.symbolic import compile_model
from mr_gym.symbolic.robots import to_pinocchio

from . import fresh
from .arms import ARMS, arm
from .timing import per_call_us, table


def cold(name: str) -> dict:
    """:mod:`benchmarks.fresh.arm` of ``name`` in a fresh process with an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        return fresh.run("arm", name, cache=cache)


def run() -> tuple[str, dict]:
    rows, res = [], {}
    for name in ARMS:
        try:
            r = arm(name)
        except ImportError as e:
            rows.append([name, "-", "-", "-", "-", "-", "-", "-", f"skipped: {e}"])
            continue
        c = cold(name)
        m = compile_model(r, progress=False)
        pm = to_pinocchio(r)
        pd = pm.createData()
        rng = np.random.default_rng(0)
        q, qd = rng.uniform(-1, 1, r.n), rng.normal(size=r.n)
        tau = m.inverse_dynamics(q, qd, rng.normal(size=r.n))
        ours = per_call_us(m.forward_dynamics, q, qd, tau)
        theirs = per_call_us(pin.aba, pm, pd, q, qd, tau)
        B = 1024
        Q, QD, TAU = rng.uniform(-1, 1, (B, r.n)), rng.normal(size=(B, r.n)), rng.normal(size=(B, r.n))
        batch = per_call_us(m.forward_dynamics, Q, QD, TAU) / B
        res[name] = {"n": r.n, **c, "fd_us": ours, "aba_us": theirs, "batch_us": batch}
        rows.append([name, r.n, f"{c['env_ready']:.1f} s", f"{c['full']:.1f} s", f"{c['lines']:,}", f"{ours:.2f}",
                     f"{theirs:.2f}", f"{ours / theirs:.2f}", f"{batch / theirs:.2f}"])  # fmt: skip
    text = (
        "Cold build (fresh process, empty cache) to a ready environment and to the full model, generated lines, "
        "and forward dynamics per call (µs) beside pinocchio's `aba`, one state and per state of a batch of 1024:\n\n"
        + table(
            [
                "arm",
                "joints",
                "env-ready",
                "full model",
                "generated lines",
                "FD µs",
                "aba µs",
                "FD / aba",
                "batch / aba",
            ],
            rows,
        )
    )
    return text, res


if __name__ == "__main__":
    t0 = time.perf_counter()
    print(run()[0])
    print(f"\n({time.perf_counter() - t0:.0f} s)")
