"""UR5 dynamics speed: the compiled model beside pinocchio (C++, called from Python) and the
Modern Robotics library, in one run, as ratios; plus cold and warm build times.

    python -m benchmarks.dynamics
"""

from __future__ import annotations

import tempfile

import modern_robotics as mr
import numpy as np
import pinocchio as pin

from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.robots import to_pinocchio

from . import fresh
from .timing import per_call_us, table


def build_times() -> dict:
    """Cold (fresh cache: derive + generate + numba) and warm (import + load) in fresh processes
    (:mod:`benchmarks.fresh.build`)."""
    with tempfile.TemporaryDirectory() as cache:
        return {kind: fresh.run("build", cache=cache) for kind in ("cold", "warm")}


def run(batch: int = 1024) -> tuple[str, str, dict]:
    """The dynamics table, the build-time line, and the measured numbers."""
    r = robots.ur5()
    m = compile_model(r, progress=False)
    pm = to_pinocchio(r)
    pd = pm.createData()
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6), rng.normal(size=6)
    tau = m.inverse_dynamics(q, qd, qdd)
    g, F0, Ml, Gl, Sl = r.gravity, np.zeros(6), r.Mlist, r.Glist, r.Slist
    cases = [
        (
            "forward dynamics",
            lambda: m.forward_dynamics(q, qd, tau),
            lambda: pin.aba(pm, pd, q, qd, tau),
            lambda: mr.ForwardDynamics(q, qd, tau, g, F0, Ml, Gl, Sl),
        ),
        (
            "inverse dynamics",
            lambda: m.inverse_dynamics(q, qd, qdd),
            lambda: pin.rnea(pm, pd, q, qd, qdd),
            lambda: mr.InverseDynamics(q, qd, qdd, g, F0, Ml, Gl, Sl),
        ),
        ("mass matrix M", lambda: m.mass_matrix(q), lambda: pin.crba(pm, pd, q), lambda: mr.MassMatrix(q, Ml, Gl, Sl)),
        (
            "velocity forces c",
            lambda: m.velocity_forces(q, qd),
            lambda: pin.nonLinearEffects(pm, pd, q, qd) - pin.computeGeneralizedGravity(pm, pd, q),
            lambda: mr.VelQuadraticForces(q, qd, Ml, Gl, Sl),
        ),
        (
            "bias c + g (pinocchio's nonLinearEffects)",
            lambda: m.bias_forces(q, qd),
            lambda: pin.nonLinearEffects(pm, pd, q, qd),
            lambda: mr.VelQuadraticForces(q, qd, Ml, Gl, Sl) + mr.GravityForces(q, g, Ml, Gl, Sl),
        ),
        (
            "gravity g",
            lambda: m.gravity_forces(q),
            lambda: pin.computeGeneralizedGravity(pm, pd, q),
            lambda: mr.GravityForces(q, g, Ml, Gl, Sl),
        ),
    ]
    rows, res = [], {}
    for name, ours, theirs, lib in cases:
        a, b = per_call_us(ours), per_call_us(theirs)
        c = per_call_us(lib, repeat=3)
        rows.append([name, f"{a:.2f}", f"{b:.2f}", f"{c:.0f}", f"{a / b:.2f}", f"{c / a:,.0f}x"])
        res[name] = {"ours_us": a, "pinocchio_us": b, "mr_us": c}
    Q, QD, T = rng.uniform(-np.pi, np.pi, (batch, 6)), rng.normal(size=(batch, 6)), rng.normal(size=(batch, 6)) * 10
    per_state = per_call_us(m.forward_dynamics, Q, QD, T) / batch
    aba = res["forward dynamics"]["pinocchio_us"]
    res["forward dynamics, batch"] = {"ours_us_per_state": per_state, "batch": batch}
    rows.append(
        [
            f"forward dynamics, batch of {batch} (per state)",
            f"{per_state:.3f}",
            f"{aba:.2f} (one call)",
            "-",
            f"{per_state / aba:.2f}",
            "-",
        ]
    )
    bt = build_times()
    res["build"] = bt
    text = "UR5, one state per call unless stated (microseconds, best of 5):\n\n" + table(
        ["quantity", "mr-gym", "pinocchio", "Modern Robotics lib", "mr-gym / pinocchio", "lib / mr-gym"], rows
    )
    build = (
        f"UR5 cold (fresh cache, new process): model derived {bt['cold']['seconds']:.1f} s after `import`, the first "
        f"forward-dynamics call (which compiles its kernels) returns at {bt['cold']['first_call']:.1f} s; "
        f"warm load from cache (new process, `import` to model ready): {bt['warm']['seconds']:.2f} s, "
        f"{bt['warm']['first_call']:.2f} s including the first forward-dynamics call. "
        "Kernels compile on first use: the time to a ready environment of each arm is under *Scaling*."
    )
    return text, build, res


if __name__ == "__main__":
    text, build, _ = run()
    print(text + "\n\n" + build)
