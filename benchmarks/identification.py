"""Identification on simulated measurements of the UR5: the torques of a held-out trajectory predicted by the model
identified with 1 % torque noise, and unknown payloads of 0.5-3 kg.

A lab's data, simulated: the arm follows an excitation trajectory (:func:`mr_gym.symbolic.excitation_trajectory`);
positions are recorded with 1e-5 rad noise and differentiated (:func:`mr_gym.symbolic.differentiate`), torques are
the true arm's (``params=``: 20 % off the data sheet, with a payload) plus 1 % Gaussian noise.

    python -m benchmarks.identification
"""

from __future__ import annotations

import time

import numpy as np

import mr_gym.symbolic as S
from mr_gym.symbolic import compile_model, robots

from .timing import table

__all__ = ["PAYLOADS", "run"]

PAYLOADS = (0.5, 1.0, 2.0, 3.0)


def measured(model, traj, pi_true, rng, rate=100.0, noise=0.01):
    """``(q, qd, qdd, tau)`` as a lab records them along ``traj`` (the filter's edges dropped)."""
    _, q, qd, qdd = traj.sample(rate)
    tau = model.inverse_dynamics(q, qd, qdd, params=pi_true) + model.robot.damping * qd  # motor torques
    tau = tau + noise * tau.std(axis=0) * rng.normal(size=tau.shape)
    qf, qdf, qddf = S.differentiate(q + 1e-5 * rng.normal(size=q.shape), 1 / rate, window=0.1)
    keep = slice(10, -10)
    return qf[keep], qdf[keep], qddf[keep], tau[keep]


def _rms(x):
    return float(np.sqrt(np.mean(x**2)))


def run() -> tuple[str, dict]:
    ur5 = robots.ur5()
    m = compile_model(ur5, progress=False)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    excite = S.excitation_trajectory(m, seed=0)
    t_excite = time.perf_counter() - t0
    held_out = S.excitation_trajectory(m, candidates=1, seed=7)
    tool = np.asarray(ur5.Mlist[ur5.n])[:3, 3]
    pi_true = m.parameters * (1 + 0.2 * rng.uniform(-1, 1, 10 * ur5.n))
    pi_true[-10:] += S.point_mass_parameters(1.5, tool)
    _, q2, qd2, qdd2 = held_out.sample(50.0)
    truth = m.inverse_dynamics(q2, qd2, qdd2, params=pi_true) + ur5.damping * qd2
    data = measured(m, excite, pi_true, rng)
    t0 = time.perf_counter()
    fit = S.identify(m, *data, damping=True)
    t_fit = time.perf_counter() - t0
    physical = S.identify(m, *data, physical=True, damping=True)
    res = {
        "base_parameters": fit.structure.count,
        "condition": excite.condition,
        "held_out_error": _rms(fit.predict(m, q2, qd2, qdd2) - truth) / _rms(truth),
        "held_out_error_physical": _rms(physical.predict(m, q2, qd2, qdd2) - truth) / _rms(truth),
        "held_out_error_nominal": _rms(m.inverse_dynamics(q2, qd2, qdd2) + ur5.damping * qd2 - truth) / _rms(truth),
        "seconds_excitation": t_excite,
        "seconds_identify": t_fit,
        "payload_errors": {},
    }
    for mass in PAYLOADS:
        pi = m.parameters.copy()
        pi[-10:] += S.point_mass_parameters(mass, tool)
        found = S.identify_payload(m, *measured(m, excite, pi, rng)).mass
        res["payload_errors"][mass] = abs(found / mass - 1)
    worst = max(res["payload_errors"].values())
    rows = [
        ["base parameters of the UR5 (of 60)", str(res["base_parameters"]), "pinocchio's stacked rank: 36"],
        ["excitation trajectory: condition number of its base regressor", f"{excite.condition:.1f}",
         f"{t_excite:.1f} s to choose (30 candidates)"],
        ["held-out torques, identified (least squares on the base parameters and damping), 1 % torque noise",
         f"{100 * res['held_out_error']:.2f} % RMS", "target <= 2 %"],
        ["the same, physically consistent (log-Cholesky)", f"{100 * res['held_out_error_physical']:.2f} % RMS",
         "target <= 2 %"],
        ["the same torques by the data-sheet model", f"{100 * res['held_out_error_nominal']:.1f} % RMS", ""],
        [f"payload {', '.join(f'{x:g}' for x in PAYLOADS)} kg: the worst mass error", f"{100 * worst:.2f} %",
         "target <= 2 %"],
    ]  # fmt: skip
    text = (
        "Simulated measurements of the UR5 (positions with 1e-5 rad noise, differentiated by Savitzky–Golay; "
        "motor torques (the joints' viscous friction included) with 1 % noise; the true arm 20 % off its data sheet with a "
        "1.5 kg payload).\n\n" + table(["what", "this run", "note"], rows)
    )
    return text, res


if __name__ == "__main__":
    print(run()[0])
