"""The parametric model (kernels that take the inertial parameters at run time) beside pinocchio, which also takes
its inertias at run time, and beside the baked model (the inertias compiled in as constants), in one run, as ratios;
plus cold builds of both.

    python -m benchmarks.parametric
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from . import fresh
from .arms import beside_pinocchio
from .timing import per_call_us, table

ARMS = ("ur5", "panda")


def run(batch: int = 1024) -> tuple[str, dict]:
    """The parametric table and the measured numbers."""
    rows, res = [], {}
    for name in ARMS:
        r, m, pm, pd, (q, qd, qdd), rng = beside_pinocchio(name)
        n, p = r.n, m.parameters
        tau = m.inverse_dynamics(q, qd, qdd)
        Q, QD = rng.uniform(-np.pi, np.pi, (batch, n)), rng.normal(size=(batch, n))
        T = rng.normal(size=(batch, n)) * 10
        P = p * rng.uniform(0.8, 1.2, (batch, 10 * n))  # one parameter vector per arm
        aba = per_call_us(pin.aba, pm, pd, q, qd, tau)
        fd_p = per_call_us(lambda: m.forward_dynamics(q, qd, tau, params=p))  # noqa: B023 - called at once
        fd = per_call_us(m.forward_dynamics, q, qd, tau)
        batch_p = per_call_us(lambda: m.forward_dynamics(Q, QD, T, params=P)) / batch  # noqa: B023
        batch_b = per_call_us(m.forward_dynamics, Q, QD, T) / batch
        reg = per_call_us(m.regressor, q, qd, qdd)
        reg_pin = per_call_us(pin.computeJointTorqueRegressor, pm, pd, q, qd, qdd)
        build = {kind: fresh.cold("parametric_build", name, kind) for kind in ("baked", "parametric", "sparse")}
        ratio = build["parametric"]["first_call"] / build["baked"]["first_call"]
        sparse = build["sparse"]["first_call"] / build["baked"]["first_call"]
        res[name] = {"aba_us": aba, "fd_param_us": fd_p, "fd_baked_us": fd, "batch_param_us": batch_p,
                     "batch_baked_us": batch_b, "regressor_us": reg, "pin_regressor_us": reg_pin,
                     "build": build, "build_ratio": ratio, "build_ratio_sparse": sparse}  # fmt: skip
        rows += [
            [f"{name}: forward dynamics, one state, `params=`", f"{fd_p:.2f} µs", f"`aba` {aba:.2f} µs",
             f"{fd_p / aba:.2f}", "<= 1.0"],
            [f"{name}: forward dynamics, batch of {batch}, a `params` row per arm (per state)", f"{batch_p:.3f} µs",
             f"`aba` {aba:.2f} µs (one call)", f"{batch_p / aba:.2f}", "<= 0.35"],
            [f"{name}: regressor `Y(q, qd, qdd)`", f"{reg:.2f} µs", f"`computeJointTorqueRegressor` {reg_pin:.2f} µs",
             f"{reg / reg_pin:.2f}", "<= 1.0"],
            [f"{name}: cold build to the first forward-dynamics call, parametric vs baked",
             f"{build['parametric']['first_call']:.1f} s", f"baked {build['baked']['first_call']:.1f} s",
             f"{ratio:.2f}", "<= 1.3"],
            [f"{name}: cold build, the randomized env's sparser parametric model (masses and payload) vs baked",
             f"{build['sparse']['first_call']:.1f} s", f"baked {build['baked']['first_call']:.1f} s",
             f"{sparse:.2f}", "<= 1.3"],
            [f"{name}: baked vs parametric forward dynamics, one state / batch (per state)",
             f"{fd:.2f} / {batch_b:.3f} µs", f"parametric {fd_p:.2f} / {batch_p:.3f} µs",
             f"{fd / fd_p:.2f} / {batch_b / batch_p:.2f}", "-"],
        ]  # fmt: skip
    text = (
        "The parametric model (`params=`: the 10 n inertial parameters at run time) beside pinocchio, which takes its "
        "inertias at run time too, in the same run (one state per call unless stated, best of 5); the last rows are "
        "the baked model (inertias compiled in, the default) over the parametric one. Cold builds: a fresh process "
        "with an empty cache, from `import` to the first forward-dynamics call (the faster of two); the sparser "
        "model reads only the parameters a randomized env's link masses and payload can change (the nominal "
        "arm's nonzero ones and the last link's ten: `model.parametric_kernels_for(free)`), the others 0.\n\n"
        + table(["what", "mr-gym", "reference", "ratio", "target"], rows)
    )
    return text, res


if __name__ == "__main__":
    print(run()[0])
