"""The measured blocks: each table a block ``<!-- results:NAME -->`` ... ``<!-- /results -->`` in
``benchmarks/RESULTS.md``, the same block rewritten wherever ``README.md`` or ``docs/*.md`` holds it (a test checks
they agree), so no page quotes a number by hand. :func:`targets` sets each measured number beside its bound;
:func:`headline` picks the three the README leads with, each with the command that measures it.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from . import training_results
from .timing import table

__all__ = ["ROOT", "block", "headline", "markdown_files", "merge_targets", "sync_docs", "targets"]

ROOT = Path(__file__).resolve().parents[1]


def block(name: str, text: str) -> str:
    return f"<!-- results:{name} -->\n{text.strip()}\n<!-- /results -->"


def targets(
    dyn: dict,
    env: dict,
    base: list[dict],
    iks: dict,
    scale: dict,
    threads: dict,
    warm: dict,
    load: dict | None = None,
    arms: list[dict] | None = None,
    extra: list | None = None,
) -> str:
    """Each target beside what this run measured."""
    fd = dyn["forward dynamics"]
    per_state = dyn["forward dynamics, batch"]["ours_us_per_state"]
    cold, warm_load = dyn["build"]["cold"]["first_call"], dyn["build"]["warm"]["seconds"]
    worst = min(r["success_rate"] for r in base if r["policy"] == "model-based")
    rows = [
        ("UR5 forward dynamics vs pinocchio `aba`", "<= 1.0x", fd["ours_us"] / fd["pinocchio_us"], "{:.2f}x"),
        ("UR5 forward dynamics vs the library", ">= 1000x", fd["mr_us"] / fd["ours_us"], "{:,.0f}x"),
        ("UR5 batch of 1024 vs `aba`, per state", "<= 0.3x", per_state / fd["pinocchio_us"], "{:.2f}x"),
        ("UR5 cold: derived and forward dynamics compiled", "<= 60 s", cold, "{:.1f} s"),
        ("UR5 warm load", "<= 1 s", warm_load, "{:.2f} s"),
        *env_targets(env),
        ("UR5 IK solved within 1e-7 (random targets and guesses)", ">= 99.9 %", 100 * iks["ur5"]["solved"], "{:.1f} %"),
        ("UR5 IK, median time a solve", "<= 50 µs", iks["ur5"]["median_us"], "{:.0f} µs"),
        ("Panda IK solved within 1e-7, within its joint limits", ">= 99.9 %", 100 * iks["panda"]["solved"], "{:.1f} %"),
        ("Panda IK, median time a solve", "<= 50 µs", iks["panda"]["median_us"], "{:.0f} µs"),
        ("UR5 closed form: every branch solves its pose", ">= 100 %", 100 * iks["ur5"]["analytic_solved"], "{:.1f} %"),
        (
            "UR5 closed form, median time a pose (all branches)",
            "<= 50 µs",
            iks["ur5"]["analytic_median_us"],
            "{:.0f} µs",
        ),
        ("model-based baselines, worst env", ">= 99 %", 100 * worst, "{:.0f} %"),
    ]
    if arms:
        weakest = min(arms, key=lambda r: r["success_rate"])
        rows.append((f"model-based reaching, example-robot-data arms, worst (`{weakest['arm']}`)", ">= 95 %",
                     100 * weakest["success_rate"], "{:.0f} %"))  # fmt: skip
    # the env's thread choice against one thread, in every condition and batch (the worst of them)
    worst_choice = min(r["auto"] / r["one"] for r in threads.values())
    rows.append(("vector envs, own thread choice vs one thread, worst case", ">= 0.8x", worst_choice, "{:.2f}x"))
    if warm:
        slowest = max(warm, key=lambda e: warm[e]["warm"]["seconds"])
        rows.append((f"warm start: `make_vec` 1024 envs + reset + 100 steps, fresh process (slowest: `{slowest}`)",
                     "<= 1.5 s", warm[slowest]["warm"]["seconds"], "{:.2f} s"))  # fmt: skip
    if load:
        quiet = load["quiet, default"]
        rows += [
            ("PPO Reach2R, one core busy, vs `threads=1` under the same load", "<= 1.2x",
             load["one core busy, default"] / load["one core busy, threads=1"], "{:.2f}x"),
            ("PPO Reach2R, two seeds at once, each vs one alone", "<= 2.2x", load["two seeds at once (each)"] / quiet,
             "{:.2f}x"),
            ('PPO Reach2R quiet, vs the env\'s own thread choice (the default before)', "<= 1.1x",
             quiet / load['quiet, threads="auto"'], "{:.2f}x"),
        ]  # fmt: skip
    rows += scaling_targets(scale)
    rows += extra or []
    return table(TARGET_HEADER, target_lines(rows))


def env_targets(env: dict) -> list:
    """The throughput rows of the targets table (:mod:`benchmarks.envs_speed`'s ratios to Reacher-v5)."""
    return [
        ("`mr/Reach2R-v0` vs Reacher-v5", ">= 3x", env["mr/Reach2R-v0"], "{:.1f}x"),
        ("`mr/ReachUR5-v0` vs Reacher-v5", ">= 2x", env["mr/ReachUR5-v0"], "{:.1f}x"),
        ("`mr/Reach2R-v0`, 1024 envs, vs Reacher-v5", ">= 100x", env["mr/Reach2R-v0 x1024"], "{:.0f}x"),
        ("`mr/ReachUR5-v0`, 1024 envs, vs Reacher-v5", ">= 30x", env["mr/ReachUR5-v0 x1024"], "{:.0f}x"),
    ]


def scaling_targets(scale: dict) -> list:
    """The cold-build and Panda rows of the targets table (:mod:`benchmarks.scaling`'s numbers)."""
    panda, ur5 = scale.get("panda (URDF)"), scale.get("ur5")
    if not (panda and ur5):
        return []
    return [
        ("Panda from URDF to a ready env, cold", "<= 15 s", panda["env_ready"], "{:.1f} s"),
        ("UR5 to a ready env, cold", "<= 10 s", ur5["env_ready"], "{:.1f} s"),
        ("Panda full model (Christoffel included), cold", "<= 60 s", panda["full"], "{:.1f} s"),
        ("Panda forward dynamics vs `aba`", "<= 1.0x", panda["fd_us"] / panda["aba_us"], "{:.2f}x"),
        ("Panda batch of 1024 vs `aba`, per state", "<= 0.3x", panda["batch_us"] / panda["aba_us"], "{:.2f}x"),
    ]


TARGET_HEADER = ["target", "bound", "this run", "met"]


def target_lines(rows) -> list[list[str]]:
    """The targets table's rows of ``(name, bound, value, format)``: the value formatted, and whether it is met."""
    lines = []
    for name, bound, value, fmt in rows:
        op, limit = bound.split()[0], float(re.sub(r"[^\d.]", "", bound.split()[1]))
        met = value <= limit if op == "<=" else value >= limit
        lines.append([name, bound, fmt.format(value), "yes" if met else "**no**"])
    return lines


def merge_targets(table_text: str, rows) -> str:
    """The targets table ``table_text`` with ``rows`` (:func:`target_lines`' input) measured again: a row of the same
    name replaced in place, a new one inserted after the row before it in ``rows`` (at the end if none)."""
    lines = table_text.strip().splitlines()
    head, body = lines[:2], lines[2:]
    names = [line.split(" | ")[0].removeprefix("| ") for line in body]
    after = len(body) - 1
    for cells in target_lines(rows):
        line = "| " + " | ".join(cells) + " |"
        if cells[0] in names:
            after = names.index(cells[0])
            body[after] = line
        else:
            after += 1
            body.insert(after, line)
            names.insert(after, cells[0])
    return "\n".join(head + body)


def parameter_targets(param: dict, random: dict, ident: dict, robust: dict) -> list:
    """The rows of issue 21's numbers: the parametric model, randomization, identification, robustness."""
    rows = []
    for arm in ("ur5", "panda"):
        p = param.get(arm)
        if p:
            rows += [
                (f"{arm} parametric forward dynamics vs `aba`", "<= 1.0x", p["fd_param_us"] / p["aba_us"], "{:.2f}x"),
                (f"{arm} parametric batch of 1024, a `params` row per arm, vs `aba` per state", "<= 0.35x",
                 p["batch_param_us"] / p["aba_us"], "{:.2f}x"),
                (f"{arm} compiled regressor vs `computeJointTorqueRegressor`", "<= 1.0x",
                 p["regressor_us"] / p["pin_regressor_us"], "{:.2f}x"),
                (f"{arm} cold build, parametric vs baked", "<= 1.3x", p["build_ratio"], "{:.2f}x"),
                (f"{arm} cold build, the randomized env's sparser parametric model vs baked", "<= 1.3x",
                 p["build_ratio_sparse"], "{:.2f}x"),
            ]  # fmt: skip
    if random:
        rows += [
            ("`mr/ReachUR5-v0` x1024, randomization on (payload, link masses, damping) vs off", ">= 0.8x",
             random["ratio_dynamics"], "{:.2f}x"),
            ("`mr/ReachUR5-v0` x1024, randomization on (every field) vs off", ">= 0.8x", random["ratio"], "{:.2f}x"),
        ]  # fmt: skip
    if ident:
        rows += [
            ("identification, 1 % torque noise: held-out torques vs noise-free", "<= 2 %",
             100 * ident["held_out_error"], "{:.2f} %"),
            ("payload identification, UR5, 0.5-3 kg: worst mass error", "<= 2 %",
             100 * max(ident["payload_errors"].values()), "{:.2f} %"),
        ]  # fmt: skip
    randomized = robust.get("mr/ReachUR5-v0 | PPO trained randomized")
    nominal = robust.get("mr/ReachUR5-v0 | PPO trained nominal")
    if randomized:
        rows.append(("PPO ReachUR5 trained randomized, on perturbed arms", ">= 90 %",
                     100 * float(np.mean(randomized["perturbed"])), "{:.0f} %"))  # fmt: skip
    if randomized and nominal:
        rows.append(("... minus the nominally trained policy on the same arms", ">= 1 %",
                     100 * float(np.mean(randomized["perturbed"]) - np.mean(nominal["perturbed"])), "{:+.0f} %"))  # fmt: skip
    return rows


def derivative_targets(deriv: dict) -> list:
    """The rows of issue 22's numbers: the derivatives beside pinocchio's, iLQR beside Crocoddyl, the cold build."""
    rows = []
    for arm in ("ur5", "panda"):
        d = deriv.get(arm)
        if d:
            rows += [
                (f"{arm} forward-dynamics derivatives vs `computeABADerivatives`", "<= 1.0x",
                 d["fd_us"] / d["aba_derivatives_us"], "{:.2f}x"),
                (f"{arm} inverse-dynamics derivatives vs `computeRNEADerivatives`", "<= 1.0x",
                 d["id_us"] / d["rnea_derivatives_us"], "{:.2f}x"),
                (f"{arm} forward-dynamics derivatives, batch of 1024, per state vs one `computeABADerivatives`",
                 "<= 0.3x", d["fd_batch_us"] / d["aba_derivatives_us"], "{:.2f}x"),
                (f"{arm} parametric forward-dynamics derivatives (`params=`) vs `computeABADerivatives`", "<= 1.0x",
                 d["fd_parametric_us"] / d["aba_derivatives_us"], "{:.2f}x"),
                (f"{arm} parametric, batch of 1024, per state vs one `computeABADerivatives`", "<= 0.3x",
                 d["fd_parametric_batch_us"] / d["aba_derivatives_us"], "{:.2f}x"),
                (f"{arm} iLQR reach, 100 steps: solve time vs Crocoddyl box-FDDP", "<= 2.0x",
                 d["ilqr_seconds"] / d["crocoddyl_seconds"], "{:.2f}x"),
                (f"{arm} iLQR final cost vs Crocoddyl's", "<= 1 %",
                 100 * abs(d["ilqr_cost"] / d["crocoddyl_cost"] - 1), "{:.3f} %"),
            ]  # fmt: skip
    cold = deriv.get("cold_build")
    if cold:
        rows.append(("panda cold build with the derivatives vs without", "<= 2.0x", cold["ratio"], "{:.2f}x"))
    return rows


def task_targets(tasks: dict) -> list:
    """The rows of issue 23's numbers: each new env's throughput beside Reacher-v5, the learners' success (PPO's,
    the swing-ups' AR-EAPO's; the last models and the learning-curve best ones) and the baseline's."""
    rows = []
    for env_id, t in tasks.items():
        if not isinstance(t, dict) or "ratio" not in t:
            continue
        name = env_id.removeprefix("mr/").removesuffix("-v0")
        rows.append((f"{name} vector env, 1024 arms, vs Reacher-v5", ">= 30x", t["ratio"], "{:.0f}x"))
        swing = "SwingUp" in name
        if "ReachAround" not in name:  # the obstacle avoider's rate is reported in the tasks block, with no target
            rows.append((f"{name} model-based baseline success", ">= 95 %" if swing else ">= 100 %",
                         100 * t["baseline"]["success_rate"], "{:.0f} %"))  # fmt: skip
        want = ">= 80 %" if swing else {"PoseReachUR5": ">= 90 %"}.get(name, ">= 85 %")
        for algo in ("ppo", "ar-eapo"):  # the learners benchmarks.tasks found runs of
            runs = t.get(algo) or {}
            for key, which in (("trained", "last models"), ("best", "learning-curve best models")):
                if runs.get(key):
                    rows.append((f"{name} {algo.upper()} success (256 arms, {which})", want,
                                 100 * float(np.mean([p["success_rate"] for p in runs[key]])), "{:.0f} %"))  # fmt: skip
    return rows


def adapter_targets(ratios: dict) -> list:
    """Each env's rate through ``SB3VecEnv`` over its native vector env's (:mod:`benchmarks.sb3_adapter`)."""
    from .sb3_adapter import NUM_ENVS, TARGET

    return [(f"{env_id.removeprefix('mr/').removesuffix('-v0')} through SB3VecEnv, {NUM_ENVS} arms, share of the "
             "native rate", f">= {TARGET}", r, "{:.2f}") for env_id, r in ratios.items()]  # fmt: skip


def headline(dyn: dict, env: dict, iks: dict, training: list[dict] | None = None) -> str:
    """Three rows, from the numbers of the other blocks: UR5 forward dynamics beside pinocchio's ``aba``; 1024
    ``mr/Reach2R-v0`` arms beside Reacher-v5; PPO's time to 90 % success on ``mr/Reach2R-v0`` when ``training``
    (its seeds' run folders, :func:`benchmarks.training_results.group`) is given, else the UR5 IK median."""
    fd = dyn["forward dynamics"]
    rows = [
        ["UR5 forward dynamics, one state", f"{fd['pinocchio_us'] / fd['ours_us']:.1f}x as fast as pinocchio's `aba` "
         f"({fd['ours_us']:.2f} µs vs {fd['pinocchio_us']:.2f} µs)", "`python -m benchmarks.dynamics`"],
        headline_env_row(env),
    ]  # fmt: skip
    if training:
        r90 = training_results.reached(training)
        seeds = f" (S = {', '.join(map(str, r90['seeds']))})" if len(training) > 1 else ""
        to_90 = training_results.spread(r90["seconds"], "{:.0f}", " s")
        rows.append(["PPO on `mr/Reach2R-v0`, time to 90 % success", f"{to_90} of training, "
                     f"{len(training) - r90['never']} of {len(training)} seeds", f"`{r90['command']}`{seeds}"])  # fmt: skip
    else:
        ur5 = iks["ur5"]
        rows.append(["UR5 inverse kinematics, random targets and guesses", f"{100 * ur5['solved']:.1f} % solved "
                     f"within 1e-7, median {ur5['median_us']:.0f} µs a solve", "`python -m benchmarks.ik`"])  # fmt: skip
    return table(["result", "this run", "command"], rows)


def headline_env_row(env: dict) -> list[str]:
    """The headline's row of 1024 ``mr/Reach2R-v0`` arms beside Reacher-v5 (:mod:`benchmarks.envs_speed`)."""
    return ["`mr/Reach2R-v0`, 1024 arms in one native vector env", f"{env['mr/Reach2R-v0 x1024']:.0f}x the steps per "
            "second of MuJoCo's Reacher-v5", "`python -m benchmarks.envs_speed`"]  # fmt: skip


def with_headline_row(headline_text: str, row: list[str]) -> str:
    """The headline block's table ``headline_text`` with the row of the same first cell as ``row`` replaced by it."""
    line = table(["result", "this run", "command"], [row]).splitlines()[-1]
    first = "| " + row[0] + " |"
    return "\n".join(line if old.startswith(first) else old for old in headline_text.splitlines())


def markdown_files(root: Path = ROOT) -> list[Path]:
    """The pages that may hold blocks: ``README.md`` and ``docs/*.md``."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def sync_docs(blocks: dict, paths=None) -> dict[str, list[str]]:
    """Replace each ``results`` block of every page in ``paths`` (:func:`markdown_files`) with this run's (a full
    :func:`block` each); returns ``{page: names replaced}`` for the pages that held any."""
    done = {}
    for path in markdown_files() if paths is None else paths:
        if not path.exists():
            continue
        text = path.read_text()
        names = []
        for name, new in blocks.items():
            pattern = re.compile(rf"<!-- results:{name} -->\n.*?<!-- /results -->", re.S)
            if pattern.search(text):
                text = pattern.sub(lambda _m, new=new: new, text)
                names.append(name)
        if names:
            path.write_text(text)
            done[str(path)] = names
    return done
