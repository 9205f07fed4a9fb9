"""Underactuated arms and their swing-up (``mr/AcrobotSwingUp-v0``, ``mr/PendubotSwingUp-v0``): the ``actuated``
mask (a passive joint's torque is exactly 0: the env's step against the compiled model's with that torque), its
checks, the task's observation, reward and 2 s hold against their definitions, the swing-up controller's parts
(energy pumping raises the energy, the iLQR plan keeps the passive torque 0, the LQR holds the Pendubot upright)
and :class:`~mr_gym.symbolic.control.StateCost`'s gradients against finite differences.

The env checkers, determinism, pickling, the vector env equal to single envs in every autoreset mode, rendering and
the action and option fuzzing run on these ids with every other env's (``tests/test_envs.py``,
``tests/test_reliability.py``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import mr_gym  # noqa: F401 - registers the ids
from mr_gym.envs import baselines
from mr_gym.envs.physics import ArmPhysics
from mr_gym.registry import SWING_LIMITS
from mr_gym.symbolic.control import StateCost, ilqr

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """``python examples/<name>.py args...`` as a user runs it: a fresh process, its output captured."""
    return subprocess.run([sys.executable, str(EXAMPLES / f"{name}.py"), *args], capture_output=True, text=True,
                          timeout=600, check=check)  # fmt: skip


@pytest.mark.parametrize(("env_id", "actuated"), [("mr/AcrobotSwingUp-v0", 1), ("mr/PendubotSwingUp-v0", 0)])
def test_the_passive_joint_gets_no_torque(env_id, actuated):
    """One action for the motor; the env's step is the compiled model's step (the same integrator, substeps and
    damping) under ``tau = (a tau_limit)`` on the actuated joint and exactly 0 on the other."""
    env = gym.make(env_id)
    assert env.action_space.shape == (1,)
    env.reset(seed=0)
    t = env.unwrapped.task.physics
    q, qd = t.q[0].copy(), t.qd[0].copy()
    tau = np.zeros(2)
    tau[actuated] = 0.7 * SWING_LIMITS[actuated]
    env.step(np.array([0.7], np.float32))
    q1, qd1 = t.model.step(q, qd, tau, t.dt, t.substeps, t.sim.integrator, damping=t.sim.damping)
    np.testing.assert_allclose(t.q[0], q1, atol=1e-12)
    np.testing.assert_allclose(t.qd[0], qd1, atol=1e-12)
    np.testing.assert_array_equal(t.a[0, 1 - actuated], 0.0)
    with pytest.raises(ValueError, match=r"action must have shape \(1,\)"):
        env.step(np.zeros(2, np.float32))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"actuated": (False, False)}, "at least one True"),
        ({"actuated": (1, 0)}, "booleans"),
        ({"actuated": (True,)}, "2 booleans"),
        ({"actuated": (True, False), "control": "velocity"}, "passive joint"),
        ({"actuated": (True, False), "gravity_compensation": True}, "passive joint"),
    ],
)
def test_the_actuated_mask_is_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ArmPhysics(1, "planar_2r", **kwargs)


def test_the_swing_up_needs_a_planar_arm_in_a_vertical_plane():
    with pytest.raises(ValueError, match="vertical plane"):
        gym.make("mr/PendubotSwingUp-v0", robot_kwargs={"gravity": (0, 0, -9.81), "tau_limits": SWING_LIMITS})


def test_the_observation_reward_and_hold_are_their_definitions():
    """Started exactly upright at rest (an equilibrium, held by zero torque for a while), ``held`` counts the steps'
    time and success comes at 2 s; the tip, the height reward and the bonus are as documented; a reset starts the
    count again."""
    env = gym.make("mr/PendubotSwingUp-v0")
    task = env.unwrapped.task
    t = task.physics
    obs, info = env.reset(seed=0, options={"q": task.upright})
    assert info["held"] == 0.0 and not info["is_success"]
    L = task.layout
    np.testing.assert_allclose(obs[L["tip"]], [0.0, 1.0], atol=1e-6)  # the tip at the arm's length, straight up
    for k in range(1, 101):
        obs, r, *_, info = env.step(np.zeros(1, np.float32))
        assert info["held"] == pytest.approx(k * t.dt)
        assert info["is_success"] == (k >= 100)
    T = t.model.fk(t.q[0])
    assert r == pytest.approx(T[1, 3] / 2.0 + 1.0, abs=1e-9)  # height 1 plus the bonus, no control cost
    np.testing.assert_allclose(obs[L["cos_q"]], np.cos(t.q[0]), atol=1e-6)
    obs, info = env.reset(seed=1)
    assert info["held"] == 0.0 and info["upright_error"] > 2.5  # hanging
    obs, r, *_, info = env.step(np.ones(1, np.float32))
    assert r == pytest.approx(info["reward_height"] - task.ctrl_cost, abs=1e-9) and info["reward_upright"] == 0.0


@pytest.mark.parametrize("env_id", ["mr/AcrobotSwingUp-v0", "mr/PendubotSwingUp-v0"])
def test_start_upright_is_the_balance_alone_and_hanging_is_the_default(env_id):
    """``start="upright"``: every reset (single and vector env, autoreset included) is at rest within
    ``start_spread`` of upright; the default is hanging within 0.1 rad, the very draws of ``start="hanging",
    start_spread=0.1``; both pass Gymnasium's checker."""
    from gymnasium.utils.env_checker import check_env

    up = gym.make(env_id, start="upright", start_spread=0.02)
    task = up.unwrapped.task
    for seed in range(20):
        _, info = up.reset(seed=seed)
        err = np.angle(np.exp(1j * (task.physics.q[0] - task.upright)))
        assert np.abs(err).max() <= 0.02 and info["upright_error"] <= 0.02
        np.testing.assert_array_equal(task.physics.qd[0], 0.0)
    check_env(up.unwrapped, skip_render_check=True)
    default, hanging = gym.make(env_id), gym.make(env_id, start="hanging", start_spread=0.1)
    for seed in range(5):
        a, b = default.reset(seed=seed)[0], hanging.reset(seed=seed)[0]
        np.testing.assert_array_equal(a, b)
        err = np.angle(np.exp(1j * (default.unwrapped.task.physics.q[0] - task.hanging)))
        assert np.abs(err).max() <= 0.1
    vec = gym.make_vec(env_id, num_envs=8, max_episode_steps=5, autoreset_mode="SAME_STEP", start="upright",
                       start_spread=0.05)  # fmt: skip
    vp = vec.unwrapped.task.physics
    vec.reset(seed=0)
    for k in range(11):  # the arms reset at once (truncated at 5 steps, reset in the same step), twice
        *_, trunc, _ = vec.step(np.ones((8, 1), np.float32))
        if k in (4, 9):
            assert trunc.all()
            err = np.angle(np.exp(1j * (vp.q - task.upright)))
            assert np.abs(err).max() <= 0.05 and np.all(vp.qd == 0.0)
    vec.close()


@pytest.mark.parametrize(("kwargs", "match"), [({"start": "top"}, "start must be one of 'hanging', 'upright'"),
                                              ({"start_spread": -0.1}, "start_spread must be non-negative"),
                                              ({"start_spread": 4.0}, "start_spread must be .* at most 3.14")])  # fmt: skip
def test_the_start_is_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("mr/AcrobotSwingUp-v0", **kwargs)


def test_energy_pumping_raises_the_energy_toward_the_top():
    """The pumping law ``sat(k (E_up - E) qd_a)`` makes the energy's rate ``tau_a qd_a`` non-negative below ``E_up``:
    rolled out from hanging, the energy rises, and with a strong gain (saturated: bang-bang) it climbs most of the way
    to the upright's."""
    env = gym.make("mr/PendubotSwingUp-v0")
    pol = baselines.SwingUpController(env)
    env.reset(seed=0)
    t = env.unwrapped.task.physics
    for k_energy, share in ((pol.k_energy, 0.15), (1.0, 0.75)):
        pol.k_energy = k_energy
        q, qd = t.q[0].copy(), t.qd[0].copy()
        U = pol.energy_pumping(q, qd)
        assert np.all(U[:, 1] == 0.0) and np.all(np.abs(U[:, 0]) <= SWING_LIMITS[0])
        E = []
        for u in U:
            E.append(float(t.model.kinetic_energy(q, qd) + t.model.potential_energy(q)))
            q, qd = t.model.step(q, qd, u, t.dt, t.substeps, t.sim.integrator, damping=t.sim.damping)
        E = np.array(E)
        quarter = len(E) // 4
        assert E[-quarter:].mean() > E[:quarter].mean()  # rising (the integrator's own energy error oscillates)
        assert E.max() > E[0] + share * (pol.E_up - E[0])


def test_the_plan_keeps_the_passive_torque_zero_and_the_lqr_holds_the_pendubot():
    env = gym.make("mr/PendubotSwingUp-v0")
    pol = baselines.SwingUpController(env)
    env.reset(seed=0)
    pol()
    np.testing.assert_array_equal(pol.plan.tau[:, 1], 0.0)
    assert np.abs(pol.plan.tau[:, 0]).max() <= SWING_LIMITS[0] + 1e-12
    task = env.unwrapped.task
    env.reset(seed=0, options={"q": task.upright + np.array([0.1, -0.1])})
    pol.catch = 0.3  # the Pendubot's basin is wide: its LQR alone holds it from 0.1 rad
    for _ in range(200):
        *_, info = env.step(pol())
    assert info["upright_error"] < 1e-3


def test_the_catch_policy_is_the_lqr_alone_and_holds_the_pendubot_from_the_top():
    """``baselines.catch_policy``: ``-K e`` (the state error to upright) over the torque limit, clipped, whatever the
    observation it is given; from rest 0.1 rad off upright in each joint it holds the Pendubot, where the arm left
    alone falls."""
    env = gym.make("mr/PendubotSwingUp-v0")
    policy = baselines.catch_policy(env)
    task = env.unwrapped.task
    p = task.physics
    env.reset(seed=0, options={"q": task.upright + np.array([0.1, -0.1])})
    e = np.concatenate([np.array([0.1, -0.1]), np.zeros(2)])
    K = baselines.SwingUpController(env).K
    np.testing.assert_allclose(policy(None), np.clip(-K @ e / p.tau_limits[p.actuated], -1, 1), rtol=1e-6)
    for _ in range(200):
        *_, info = env.step(policy(None))
    assert info["upright_error"] < 1e-3
    env.reset(seed=0, options={"q": task.upright + np.array([0.1, -0.1])})
    for _ in range(200):
        *_, info = env.step(np.zeros(1, np.float32))
    assert info["upright_error"] > 1.0


def test_the_acrobot_is_caught_by_replanning_where_one_plan_falls_short():
    """One iLQR plan of the Acrobot's swing-up (its 4 N m elbow) ends some tenths of a radian off upright, outside
    its LQR's basin (about 0.02 rad at rest: ``examples/swingup_catch_basin.py``); replanning every ``replan``
    steps from the measured state gets it up and holds it for the 2 s."""
    env = gym.make("mr/AcrobotSwingUp-v0")
    env.reset(seed=1)
    t = env.unwrapped.task.physics
    once = baselines.SwingUpController(env)
    plan = once.make_plan(t.q[0], t.qd[0], once.energy_pumping(t.q[0], t.qd[0]), once.iterations[0])
    end = once.cost.error(np.concatenate([plan.q[-1], plan.qd[-1]]))
    assert not once.in_basin(end) and np.abs(end[:2]).max() > 0.05
    pol = baselines.SwingUpController(env)
    done = False
    while not done:
        *_, term, trunc, info = env.step(pol())
        done = term or trunc
    assert info["is_success"] and pol.plans > 10, (info, pol.plans)
    np.testing.assert_array_equal(pol.plan.tau[:, 0], 0.0)  # the shoulder is passive in every plan


@pytest.mark.parametrize(("kwargs", "match"), [({"deadline": 0}, "deadline must be a whole number >= 1"),
                                              ({"replan": 2.5}, "replan must be a whole number >= 1"),
                                              ({"iterations": 50}, "iterations must be two whole numbers"),
                                              ({"iterations": (300, 0)}, r"iterations\[1\] must be a whole number")])  # fmt: skip
def test_swing_up_controller_refuses_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        baselines.SwingUpController(gym.make("mr/AcrobotSwingUp-v0"), **kwargs)


def test_state_cost_gradients_are_its_finite_differences():
    """``running`` and ``final``: the gradients against central differences of ``l`` (the speed bound's quadratic
    penalty active at some knots), and the angles of wrapping joints compared the short way round."""
    rng = np.random.default_rng(0)
    goal = np.array([np.pi / 2, 0.0, 0.0, 0.0])
    cost = StateCost(goal, [1.0, 2.0, 0.3, 0.4], 0.01, [100.0, 100.0, 10.0, 10.0], wrap=[True, True],
                     speed_limits=[3.0, 3.0])  # fmt: skip
    X = np.column_stack([rng.uniform(-3, 3, (6, 2)), rng.uniform(-5, 5, (6, 2))])
    U = rng.normal(size=(6, 2))
    _, lx, lu, _, _ = cost.running(X, U, 0.02)
    h = 1e-6
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        fd = (cost.running(X + e, U, 0.02)[0] - cost.running(X - e, U, 0.02)[0]) / (2 * h)
        np.testing.assert_allclose(lx[:, i], fd, atol=1e-6)
    np.testing.assert_allclose(lu, 0.02 * 0.01 * U)
    x = np.array([np.pi / 2 + 2 * np.pi - 0.1, 0.2, 1.0, -1.0])  # a full turn away: 0.1 rad off, not 2 pi
    np.testing.assert_allclose(cost.error(x)[:2], [-0.1, 0.2], atol=1e-12)
    lf, _, _ = cost.final(x)
    assert lf == pytest.approx(0.5 * (100 * 0.01 + 100 * 0.04 + 10 + 10))
    with pytest.raises(ValueError, match="speed_limits must be 2 positive numbers"):
        StateCost(goal, 1.0, 0.01, 1.0, speed_limits=[1.0, 0.0])
    with pytest.raises(ValueError, match="r must be a positive number"):
        StateCost(goal, 1.0, 0.0, 1.0)


def test_ilqr_with_a_passive_joint_swings_the_pendubot_up():
    """The box limit 0 on the passive joint: its torque stays 0, and the plan ends near upright."""
    env = gym.make("mr/PendubotSwingUp-v0")
    task = env.unwrapped.task
    t = task.physics
    env.reset(seed=2)
    pol = baselines.SwingUpController(env)
    res = ilqr(t.model, t.q[0], t.qd[0], pol.cost, 250, t.dt, tau_init=pol.energy_pumping(t.q[0], t.qd[0], 250),
               tau_limits=[SWING_LIMITS[0], 0.0], substeps=t.substeps, damping=t.sim.damping)  # fmt: skip
    np.testing.assert_array_equal(res.tau[:, 1], 0.0)
    assert np.abs(pol.cost.error(np.concatenate([res.q[-1], res.qd[-1]]))[:2]).max() < 0.1
    assert all(b <= a for a, b in zip(res.costs, res.costs[1:]))


def test_the_catch_basin_example_shows_the_acrobots_narrow_basin():
    """``python examples/swingup_catch_basin.py`` as a user runs it, in a fresh process: the LQR catch alone holds
    the Pendubot from rest within 0.1 rad of upright in (nearly) every episode, the Acrobot from 0.02 rad but from
    0.1 rad in at most half, at its own torque and at 4 times it (docs/training.md, "Why the Acrobot's catch is the
    harder one")."""
    import re

    out = run_example("swingup_catch_basin", "20").stdout
    rows = {(m[1], m[2]): [int(x) for x in re.findall(r"(\d+) %", m[3])]
            for m in re.finditer(r"\| mr/(\w+)SwingUp-v0 \| (\w+) \|(.*)\|", out)}  # fmt: skip
    assert set(rows) == {(arm, s) for arm in ("Acrobot", "Pendubot") for s in ("1x", "4x")}, out
    for scale in ("1x", "4x"):
        acrobot, pendubot = rows["Acrobot", scale], rows["Pendubot", scale]  # spreads 0.02, 0.05, 0.1, 0.2 rad
        assert acrobot[0] >= 85 and acrobot[2] <= 50, out
        assert pendubot[0] == pendubot[1] == 100 and pendubot[2] >= 90, out


def test_the_action_noise_example_shows_the_baselines_long_replans_lose_a_noisy_swing(tmp_path):
    """``python examples/swingup_action_noise.py`` as a user runs it, in a fresh process, on the Pendubot with
    noise of 2 % of its motor on every action: the baseline with its defaults (2 s replans past the deadline) ends
    no more than one of 3 episodes held, with ``min_horizon=50`` (1 s replans) and the LQR catch alone from the top
    every one; and ``--run`` adds a trained run's policy on the same episodes (a run of a few steps here: its column
    is there, whatever its rate). docs/training.md, "How precise the swing-up must be"."""
    import re

    from mr_gym.envs import cli

    run = tmp_path / "run"
    cli.main(["train", "--env", "mr/PendubotSwingUp-v0", "--algo", "ar-eapo", "--timesteps", "1024", "--n-envs", "8",
              "--seed", "0", "--out", str(run), "--eval-episodes", "2", "--curve-points", "1", "--curve-episodes", "1",
              "--no-progress"])  # fmt: skip
    out = run_example("swingup_action_noise", "--episodes", "3", "--sigmas", "0.02", "--env", "mr/PendubotSwingUp-v0",
                      "--run", str(run)).stdout  # fmt: skip
    assert "| the baseline | min_horizon=50 | the catch alone, from 0.02 rad | the run's policy |" in out, out
    rows = re.findall(r"\| mr/PendubotSwingUp-v0 \| 0\.02 \|(.*)\|", out)
    assert len(rows) == 1, out
    baseline, short_replans, catch, trained = (int(x) for x in re.findall(r"(\d+) %", rows[0]))
    assert baseline <= 34 and short_replans == 100 and catch == 100, out
    assert 0 <= trained <= 100, out
    for args, message in ((["--episodes", "0"], "--episodes must be a whole number >= 1"),
                          (["--sigmas", "-0.1"], "--sigmas must be finite numbers >= 0"),
                          (["--sigmas", "nan"], "--sigmas must be finite numbers >= 0"),
                          (["--env", "mr/AcrobotSwingUp-v0", "--run", str(run)],
                           "trained mr/PendubotSwingUp-v0, not one of --env mr/AcrobotSwingUp-v0")):  # fmt: skip
        bad = run_example("swingup_action_noise", *args, check=False)
        assert bad.returncode == 2 and message in bad.stderr, (args, bad.stderr)


def test_the_catch_clone_example_shows_the_acrobot_needs_a_standardised_observation():
    """``python examples/swingup_catch_clone.py`` as a user runs it, in a fresh process, on the Acrobot: the LQR
    catch cloned into a [64, 64] network holds the arm at the top in few episodes on the raw observation and in
    nearly every one on the observation standardised by the data's spread, as the catch itself
    (docs/training.md, "What a policy network needs to hold the Acrobot"); a bad count is refused by name."""
    import re

    out = run_example("swingup_catch_clone", "--episodes", "20", "--env", "mr/AcrobotSwingUp-v0").stdout
    assert "| arm | the LQR catch | clone, raw observation (mse) | clone, standardised (mse) |" in out, out
    rows = re.findall(r"\| mr/AcrobotSwingUp-v0 \|(.*)\|", out)
    assert len(rows) == 1, out
    catch, raw, standardised = (int(x) for x in re.findall(r"(\d+) %", rows[0]))
    mse_raw, mse_standardised = (float(x) for x in re.findall(r"\(([\d.]+)\)", rows[0]))
    assert catch >= 85 and standardised >= 80 and raw <= 50, out
    assert mse_standardised < mse_raw, out
    for flag in ("--episodes", "--epochs"):
        bad = run_example("swingup_catch_clone", flag, "0", check=False)
        assert bad.returncode == 2 and f"{flag} must be a whole number >= 1" in bad.stderr, bad.stderr


def test_the_es_example_learns_toward_the_catch_whose_gate_holds_the_top(tmp_path):
    """``python examples/swingup_es.py`` as a user runs it, in a fresh process: with no training the policy is the
    LQR catch inside its cost-to-go basin (it holds nearly every start within 0.02 rad of upright, as
    ``examples/swingup_catch_basin.py`` measures the catch, and the untrained network alone holds none, so the
    gate and the error computed from the observation are the catch's); a few generations of evolution strategies
    raise the fitness (the closest approach to the basin) and write the learning curve, and the policy saved is the
    one loaded (the same final success and error on the same episodes), which DAgger distils into one network;
    bad arguments are refused by name (docs/training.md, "The swing-up learnt by evolution strategies")."""
    import re

    top = ("--generations", "0", "--episodes", "20", "--env-kwarg", "start=upright", "--env-kwarg", "start_spread=0.02")
    for flag, least, most in (((), 85, 100), (("--no-catch",), 0, 20)):
        out = run_example("swingup_es", *top, *flag).stdout
        row = re.findall(r"\| mr/AcrobotSwingUp-v0 \| (LQR|none) \| approach \| 0 \| (\d+) % \|", out)
        assert len(row) == 1 and least <= int(row[0][1]) <= most, (flag, out)
    curve = tmp_path / "curve.png"
    saved = tmp_path / "policy.npz"
    args = ("--generations", "30", "--pairs", "32", "--episodes", "10", "--eval-every", "10", "--plot", str(curve),
            "--save", str(saved), "--keep-best")  # fmt: skip
    out = run_example("swingup_es", *args).stdout
    fitness = [float(x) for x in re.findall(r"fitness (-?[\d.]+) \(best", out)]
    assert len(fitness) == 3 and fitness[-1] > fitness[0] + 0.5, out
    assert curve.stat().st_size > 1000, out
    with np.load(saved) as policy:  # the curve's three points, the parameters of a [32, 32] network on 12 inputs
        assert policy["curve"].shape == (3, 3) and policy["theta"].shape == (12 * 32 + 32 + 32 * 32 + 32 + 32 + 1,)
    row = re.findall(r"\| LQR \| approach \| 30 \| (\d+ %) \|.*\| ([\d.]+) rad \|", out)
    loaded = run_example("swingup_es", "--load", str(saved), "--episodes", "10", "--distill", "1").stdout
    assert len(row) == 1 and re.findall(r"\| LQR \| approach \| 30 \| (\d+ %) \|.*\| ([\d.]+) rad \|", loaded) == row
    distilled = re.findall(r"\| \[256, 256\] ReLU \(1\) \| 256000 \| ([\d.]+) \| (\d+) % \|", loaded)
    assert len(distilled) == 1 and float(distilled[0][0]) < 1.0, loaded  # two rounds of 500 steps of 256 arms
    # --keep-best (in the run above, whose kept policy is the one saved and loaded) ends with the curve's best
    # point's policy (success, then the earliest), its parameters and input statistics both: flown again on the
    # curve's episodes it has that point's success and final error
    points = re.findall(r"generation (\d+) \(.*the policy's (\d+) %, final error ([\d.]+) rad", out)
    kept = re.findall(r"kept the curve's best: generation (\d+) of 30; on the curve's episodes again (\d+) %, "
                      r"final error ([\d.]+) rad", out)  # fmt: skip
    assert len(points) == 3 and len(kept) == 1, out
    best = max(points, key=lambda p: (int(p[1]), -int(p[0])))
    assert kept[0] == best, out
    for bad, message in ((("--pairs", "0"), "--pairs must be a whole number >= 1"),
                         (("--minutes", "0"), "--minutes must be a positive number"),
                         (("--env-kwarg", "start"), "--env-kwarg must be KEY=VALUE")):  # fmt: skip
        result = run_example("swingup_es", *bad, check=False)
        assert result.returncode == 2 and message in result.stderr, (bad, result.stderr)
