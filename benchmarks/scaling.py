"""How the compiled model scales with the arm: cold build to a ready environment, the full model, generated
code size and per-call speed beside pinocchio, for arms of 2 to 10 joints (shipped, from URDF, synthetic).

    python benchmarks/scaling.py

"Env-ready" is a fresh process with an empty cache, from ``import`` to one environment step and one call of
each kernel the model-based controller uses (forward kinematics, space Jacobian, inverse dynamics): what
``gym.make`` of that arm costs the first time. "Full model" adds every other kernel, the Christoffel symbols
included. pinocchio's model of each arm is built by ``to_pinocchio`` from the same ``Robot`` (for the URDF
arms, pinocchio's own parser gives the same numbers: tests/test_urdf.py).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.interop import to_pinocchio

try:
    from benchmarks._timing import per_call_us, table
except ImportError:
    from _timing import per_call_us, table

COLD = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
sys.path.insert(0, {bench!r})
from scaling import arm
from mr_gym import envs
r = arm({name!r})
env = envs.ReachEnv(robot=r)
env.reset(seed=0)
env.step(np.zeros(r.n, np.float32))
m = env.task.model
q = np.zeros(r.n)
m.fk(q); m.jacobian_space(q); m.inverse_dynamics(q, q, q)
t1 = time.perf_counter()
for f in (m.mass_matrix, m.gravity_forces, m.jacobian_body, m.christoffel):
    f(q)
m.velocity_forces(q, q); m.bias_forces(q, q); m.forward_dynamics(q, q, q); m.coriolis_matrix(q, q)
t2 = time.perf_counter()
lines = sum(len(p.read_text().splitlines()) for p in m.source_path.parent.glob("mr_model_*.py"))
print(json.dumps({{"env_ready": t1 - t0, "full": t2 - t0, "lines": lines}}))
"""


def chain(n: int = 10) -> robots.Robot:
    """A synthetic arm of ``n`` revolute joints, 0.2 m apart along x, axes alternating z and y."""
    S, Mlist, Glist = [], [], []
    for i in range(n):
        w = np.array([0.0, 0.0, 1.0]) if i % 2 == 0 else np.array([0.0, 1.0, 0.0])
        S.append(np.concatenate([w, -np.cross(w, [0.2 * i, 0.0, 0.0])]))
        T = np.eye(4)
        T[0, 3] = 0.1 if i == 0 else 0.2
        Mlist.append(T)
        Glist.append(robots.spatial_inertia([1e-4, 0.004, 0.004], 1.0))
    end = np.eye(4)
    end[0, 3] = 0.1
    M = np.eye(4)
    M[0, 3] = 0.2 * n
    return robots.Robot(name=f"chain{n}", M=M, Slist=np.array(S).T, Mlist=[*Mlist, end], Glist=Glist,
                        q_limits=np.tile([-math.pi, math.pi], (n, 1)), qd_limits=np.full(n, 3.0),
                        tau_limits=np.full(n, 50.0), damping=0.5)  # fmt: skip


def xarm7() -> robots.Robot:
    """The xArm7 from the URDF that the ``example-robot-data`` wheel ships (its ``rpy="1.5708"`` are data)."""
    import importlib.metadata

    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as e:
        raise ImportError("the xArm7 row needs the example-robot-data wheel (the bench extra)") from e
    path = next(f.locate() for f in files if str(f).endswith("xarm_description/urdf/xarm7.urdf"))
    return robots.from_urdf(path, tip_link="link7", home=np.zeros(7))


ARMS = {
    "planar_2r": lambda: robots.planar_2r(),
    "planar_3r": lambda: robots.planar_3r(),
    "ur5": robots.ur5,
    "ur10 (URDF)": robots.ur10,
    "panda (URDF)": robots.panda,
    "xarm7 (URDF)": xarm7,
    "chain10 (synthetic)": lambda: chain(10),
}


def arm(name: str) -> robots.Robot:
    return ARMS[name]()


def cold(name: str) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
        env["MR_GYM_CACHE"] = cache
        code = COLD.format(bench=str(Path(__file__).resolve().parent), name=name)
        p = subprocess.run([sys.executable, "-c", code], env=env, cwd=cache, capture_output=True, text=True)
        if p.returncode:
            raise RuntimeError(p.stderr[-2000:])
        return json.loads(p.stdout.strip().splitlines()[-1])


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
