"""The Gymnasium environments: API conformance, determinism, pickling, vector = single,
physics = the compiled model, baselines that solve the tasks, rendering, bad input."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from mr_gym import envs
from mr_gym.envs.baselines import ComputedTorqueTracker, RandomPolicy, ResolvedRateReacher, evaluate

IDS = list(envs.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id).unwrapped
    gym_check_env(env, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    sb3_check_env(gym.make(env_id).unwrapped, warn=True, skip_render_check=True)


def _rollout(env, seed, steps=60, action_seed=1):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
        assert isinstance(info["is_success"], bool)
        out.append(obs)
        out.append(r)
    return out


def _flat(x):
    return np.concatenate([np.ravel(x[k]) for k in sorted(x)]) if isinstance(x, dict) else np.ravel(x)


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism_and_pickling(env_id):
    a, b = gym.make(env_id), gym.make(env_id)
    ra, rb = _rollout(a, 3), _rollout(b, 3)
    for x, y in zip(ra, rb):
        np.testing.assert_array_equal(
            _flat(x) if not isinstance(x, float) else x, _flat(y) if not isinstance(y, float) else y
        )
    assert not np.allclose(_flat(_rollout(a, 4)[0]), _flat(ra[0]))  # another seed, another start
    # a pickled or deep-copied env continues exactly where the original is
    env = gym.make(env_id)
    env.reset(seed=5)
    env.step(env.action_space.sample())
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        act = np.full(env.action_space.shape, 0.3, np.float32)
        o1 = env.unwrapped.task.physics.q.copy()
        np.testing.assert_array_equal(clone.unwrapped.task.physics.q, o1)
        np.testing.assert_array_equal(_flat(clone.step(act)[0]), _flat(copy.deepcopy(env).step(act)[0]))


def _assert_steps_equal(s1, s2):
    for x, y in zip(s1[:4], s2[:4]):
        np.testing.assert_allclose(_flat(x).astype(float), _flat(y).astype(float), atol=1e-9)
    np.testing.assert_array_equal(s1[4]["is_success"], s2[4]["is_success"])


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=lambda m: m.name)
@pytest.mark.parametrize(
    "env_id",
    [
        "mr/Reach2R-v0",
        "mr/ReachUR5-v0",
        "mr/GoalReachUR5-v0",
        "mr/TorqueTrack2R-v0",
        "mr/PoseReachUR5-v0",
        "mr/GoalPoseReachPanda-v0",
        "mr/PendubotSwingUp-v0",
    ],
)
def test_vector_env_equals_single_envs(env_id, mode):
    """Native vector env vs Gymnasium's SyncVectorEnv of single envs in the same autoreset mode, across
    autoresets (short episodes): observations, rewards, flags, and (same step) the final observations and infos."""
    n, T = 4, 12
    native = gym.make_vec(env_id, num_envs=n, max_episode_steps=T, autoreset_mode=mode)
    assert type(native).__name__.endswith("VectorEnv") and "Sync" not in type(native).__name__
    assert native.autoreset_mode is mode and native.metadata["autoreset_mode"] is mode
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=T) for _ in range(n)],
                                    autoreset_mode=mode)  # fmt: skip
    o1, _ = native.reset(seed=10)
    o2, _ = sync.reset(seed=10)
    np.testing.assert_allclose(_flat(o1), _flat(o2), atol=1e-9)
    rng = np.random.default_rng(0)
    finals = 0
    for _ in range(3 * T):
        act = rng.uniform(-1, 1, (n, native.single_action_space.shape[0])).astype(np.float32)
        s1, s2 = native.step(act), sync.step(act)
        _assert_steps_equal(s1, s2)
        assert ("final_obs" in s1[4]) == ("final_obs" in s2[4])
        if "final_obs" in s2[4]:
            finals += 1
            np.testing.assert_array_equal(s1[4]["_final_obs"], s2[4]["_final_obs"])
            for i in np.flatnonzero(s2[4]["_final_obs"]):
                np.testing.assert_allclose(_flat(s1[4]["final_obs"][i]), _flat(s2[4]["final_obs"][i]), atol=1e-9)
                f1, f2 = s1[4]["final_info"], s2[4]["final_info"]
                assert f1["is_success"][i] == f2["is_success"][i] and f1["_is_success"][i] and f2["_is_success"][i]
    assert finals == (3 if mode is AutoresetMode.SAME_STEP else 0)  # every sub-env truncated at steps 12, 24, 36


@pytest.mark.parametrize("env_id", ["mr/ReachUR5-v0", "mr/PendubotSwingUp-v0", "mr/PoseReachPanda-v0"])
def test_an_arm_steps_bit_for_bit_alike_in_any_lane_block(env_id):
    """The physics steps the arms a block of ``LANES`` at a time (the model's ``step_rows``, vectorized over the
    block's arms): 20 arms are a full block and a part one of 4 lanes in use. An arm's state is the same bits in any
    lane of either block (the arms reversed: each moves to another lane, most to the other block), step after step
    (a chaotic swing-up too), and what single envs compute (one arm, stepped alone) to rounding."""
    from mr_gym.symbolic.compiler.template import LANES

    n = LANES + 4
    envs = [gym.make_vec(env_id, num_envs=n) for _ in range(2)]
    singles = [gym.make(env_id).unwrapped for _ in range(n)]
    envs[0].reset(seed=0)
    envs[1].reset(seed=0)
    p, rev = (e.unwrapped.task.physics for e in envs)
    rev.q[:], rev.qd[:] = p.q[::-1], p.qd[::-1]
    for i, e in enumerate(singles):
        e.reset(seed=0)
        e.task.physics.q[0], e.task.physics.qd[0] = p.q[i], p.qd[i]
    rng = np.random.default_rng(1)
    for _ in range(40):
        act = rng.uniform(-1, 1, (n, envs[0].single_action_space.shape[0])).astype(np.float32)
        p.advance(act)
        rev.advance(act[::-1])
        for i, e in enumerate(singles):
            e.task.physics.advance(act[i])
    assert not p.unstable.any()
    np.testing.assert_array_equal(rev.q, p.q[::-1])
    np.testing.assert_array_equal(rev.qd, p.qd[::-1])
    np.testing.assert_allclose(np.array([e.task.physics.q[0] for e in singles]), p.q, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.array([e.task.physics.qd[0] for e in singles]), p.qd, rtol=1e-9, atol=1e-8)


def _staggered_rollout(env, steps=24):
    """A seeded rollout of a 32-arm vector env in which a few arms at a time restart: 3 by ``reset_mask`` at steps
    4, 9 and 14, each then truncated (10-step episodes) a few at a time, in the env's autoreset mode."""
    rng = np.random.default_rng(5)
    out = [env.reset(seed=0)]
    for t in range(steps):
        if t in (4, 9, 14):
            mask = np.zeros(env.num_envs, bool)
            mask[rng.choice(env.num_envs, 3, replace=False)] = True
            out.append(env.reset(seed=100 + t, options={"reset_mask": mask}))
        out.append(env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)))
    return out


#: the randomization the few-arm reset is checked under too: observation noise (added to the reset rows only) and
#: drawn masses
NOISY = {"obs_noise": 0.01, "mass_scale": [0.8, 1.2]}


FLOOR = 0.05  # an arm standing on a table: a target's tip 5 cm above the base or higher


def _targets_one_try_at_a_time(task, rng):
    """The rule of ``ReachTask.target_configuration``'s docstring, written out one try at a time in NumPy (the
    loop it replaced): ``(q, T)`` of the first good try, else of the last of 1000."""
    from mr_gym.envs.tasks.sampling import sample_around_home

    p = task.physics
    standing = p.model.fk(np.zeros(p.n) if task.home is None else task.home)[2, 3] > 0  # on a table: a floor
    for _ in range(1000):
        q = sample_around_home(p, task.home, rng, 1.2)
        T = p.model.fk(q)
        rho = np.linalg.norm(T[:2, 3])
        if p.robot.planar:
            good = 0.2 * task.reach <= rho <= 0.95 * task.reach
        else:
            good = not (rho < 0.2 or (standing and T[2, 3] < FLOOR))
            if good and p.control == "torque" and not p.gravity_compensation:
                good = bool(np.all(np.abs(p.model.gravity_forces(q)) <= 0.8 * p.tau_limits))
        if good:
            break
    return q, T


@pytest.mark.parametrize(
    "env_id, kwargs",
    [("mr/Reach2R-v0", {}), ("mr/Reach3R-v0", {}), ("mr/ReachUR5-v0", {}), ("mr/ReachUR5-v0", {"gravity_compensation": True}),
     ("mr/ReachPanda-v0", {}), ("mr/PoseReachUR5-v0", {}), ("mr/ReachAroundPanda-v0", {}), ("mr/Reach-v0", {"robot": "planar_3r"})],
)  # fmt: skip
def test_targets_are_drawn_as_one_try_at_a_time(env_id, kwargs):
    """The compiled tries (the fused kernel ``target_tries``, 8 a call) give the very targets of a NumPy loop of
    one try at a time, and leave the generator where that loop does (the next draw equal), on 200 seeds; with
    torque limits no target can hold against gravity, both keep the last of the 1000 tries."""
    task = gym.make(env_id, **kwargs).unwrapped.task
    for seed in range(200):
        ours, loop = np.random.default_rng(seed), np.random.default_rng(seed)
        (q, T), (q_ref, T_ref) = task.target_configuration(ours), _targets_one_try_at_a_time(task, loop)
        assert np.array_equal(q, q_ref) and np.array_equal(T, T_ref), (env_id, seed)
        assert ours.random() == loop.random(), (env_id, seed)
    if not task.physics.robot.planar and not task.physics.gravity_compensation:
        task.physics.tau_limits[:] = 1e-6  # nothing holds: every try fails
        ours, loop = np.random.default_rng(7), np.random.default_rng(7)
        (q, T), (q_ref, T_ref) = task.target_configuration(ours), _targets_one_try_at_a_time(task, loop)
        assert np.array_equal(q, q_ref) and np.array_equal(T, T_ref)
        assert ours.random() == loop.random()


@pytest.mark.parametrize(
    "env_id, randomize",
    [(i, None) for i in IDS]
    + [(i, NOISY) for i in ("mr/ReachUR5-v0", "mr/GoalPoseReachUR5-v0", "mr/ReachAroundPanda-v0")],
)
def test_a_reset_of_a_few_arms_computes_only_their_rows(env_id, randomize, monkeypatch):
    """A reset of a few arms (at most one in ``ROW_PASS_FRACTION`` of the batch) computes only their rows, one by
    one through the one-thread kernel: bit for bit what one pass over the whole batch gives (observations, noise
    included, rewards, flags and infos, final observations too), across staggered resets and autoresets."""
    from mr_gym.envs import task as task_module

    kw = {"randomize": randomize} if randomize else {}

    def make():
        return gym.make_vec(env_id, num_envs=32, max_episode_steps=10, autoreset_mode="SAME_STEP", **kw)

    rows = make()
    task = rows.unwrapped.task
    assert task.passes(np.array([3, 7, 9])) == [slice(3, 4), slice(7, 8), slice(9, 10)]
    assert task.passes(np.arange(5)) == [slice(None)] and task.passes(None) == [slice(None)]
    batch, one = task.observe_kernels()
    per_row = []  # the arms each one-row call saw
    task.observe_kernels = lambda: (batch, lambda *args: (per_row.append(args[0].shape[0]), one(*args)))
    fast = _staggered_rollout(rows)
    assert per_row and set(per_row) == {1}, per_row
    monkeypatch.setattr(task_module, "ROW_PASS_FRACTION", 10**9)  # every reset: one pass over the whole batch
    whole = _staggered_rollout(make())
    assert len(fast) == len(whole)
    for a, b in zip(fast, whole):
        for x, y in zip(a[:-1], b[:-1]):
            np.testing.assert_array_equal(_flat(x), _flat(y))
        _assert_infos_equal(a[-1], b[-1])


def _assert_infos_equal(a: dict, b: dict):
    """Two vector infos equal key for key (nested dicts likewise; the final observations entry by entry)."""
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], dict):
            _assert_infos_equal(a[k], b[k])
        elif k == "final_obs":
            for x, y in zip(a[k], b[k]):
                assert (x is None) == (y is None)
                if x is not None:
                    np.testing.assert_array_equal(_flat(x), _flat(y))
        elif k == "final_info":
            _assert_infos_equal(a[k], b[k])
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize("env_id", ["mr/Reach2R-v0", "mr/PoseReachUR5-v0", "mr/PendubotSwingUp-v0"])
def test_vector_env_with_autoreset_disabled_resets_by_mask(env_id):
    n, T = 3, 5
    native = gym.make_vec(env_id, num_envs=n, max_episode_steps=T, autoreset_mode="disabled")
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=T) for _ in range(n)],
                                    autoreset_mode=AutoresetMode.DISABLED)  # fmt: skip
    assert native.autoreset_mode is AutoresetMode.DISABLED
    np.testing.assert_allclose(native.reset(seed=3)[0], sync.reset(seed=3)[0], atol=1e-9)
    act = np.full((n, native.single_action_space.shape[0]), 0.4, np.float32)
    for _ in range(T):
        s1, s2 = native.step(act), sync.step(act)
        _assert_steps_equal(s1, s2)
    assert s1[3].all()  # every sub-env truncated: stepping on would be an error until they are reset
    with pytest.raises(ValueError, match="reset_mask"):
        native.step(act)
    mask = np.array([True, False, True])
    o1, i1 = native.reset(options={"reset_mask": mask})
    o2, i2 = sync.reset(options={"reset_mask": mask.copy()})
    np.testing.assert_allclose(o1, o2, atol=1e-9)
    np.testing.assert_array_equal(i1["_is_success"], mask)
    np.testing.assert_array_equal(i2["_is_success"], mask)  # the infos of the reset sub-envs, as SyncVectorEnv's
    with pytest.raises(ValueError, match="reset_mask"):
        native.reset(options={"reset_mask": [True, False, True]})


def test_vector_env_seeds_and_modes_are_checked():
    venv = gym.make_vec("mr/Reach2R-v0", num_envs=4)
    with pytest.raises(ValueError, match="a list of 4 seeds"):
        venv.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        gym.make_vec("mr/Reach2R-v0", num_envs=2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="render_mode must be"):
        gym.make_vec("mr/Reach2R-v0", num_envs=2, render_mode="bogus")


def test_parallel_batches_equal_serial_ones():
    """Batches of 64 or more run on all threads; every arm's numbers are the serial ones."""
    from mr_gym.envs.physics import PARALLEL_MIN_BATCH

    n = PARALLEL_MIN_BATCH + 8
    big = gym.make_vec("mr/ReachUR5-v0", num_envs=n)
    small = [gym.make_vec("mr/ReachUR5-v0", num_envs=8) for _ in range(n // 8)]
    o_big, _ = big.reset(seed=0)
    o_small = np.concatenate([v.reset(seed=8 * i)[0] for i, v in enumerate(small)])
    np.testing.assert_array_equal(o_big, o_small)
    act = np.random.default_rng(0).uniform(-1, 1, (n, 6)).astype(np.float32)
    for _ in range(5):
        o_big = big.step(act)[0]
        o_small = np.concatenate([v.step(act[8 * i : 8 * i + 8])[0] for i, v in enumerate(small)])
    np.testing.assert_array_equal(o_big, o_small)


def test_env_physics_is_the_compiled_model():
    """One torque step equals semi-implicit Euler with the damping implicit, written here from the model's M and
    h = c + g: (M + h B) qdd = tau - h - B qd, then qd += h qdd, q += h qd (so M (qd' - qd) = h (tau - h - B qd'))."""
    env = gym.make("mr/Reach3R-v0").unwrapped
    env.reset(seed=0, options={"qd": [1.0, -2.0, 3.0]})
    t = env.task.physics
    q, qd = t.q[0].copy(), t.qd[0].copy()
    a = np.array([0.3, -0.5, 0.8], np.float32)
    env.step(a)
    h = t.dt / t.substeps
    B = np.diag(t.sim.damping)
    for _ in range(t.substeps):
        M, bias = t.model.mass_matrix(q), t.model.bias_forces(q, qd)
        qdd = np.linalg.solve(M + h * B, a.astype(float) * t.tau_limits - bias - B @ qd)
        qd = qd + h * qdd
        q = q + h * qd
    np.testing.assert_allclose(t.qd[0], np.clip(qd, -t.qd_limits, t.qd_limits), atol=1e-12)
    np.testing.assert_allclose(t.q[0], np.mod(q + np.pi, 2 * np.pi) - np.pi, atol=1e-12)
    # the observation's tip is the model's forward kinematics
    obs = env.task.observe()[0]
    np.testing.assert_allclose(obs[env.task.layout["tip"]], t.model.fk(t.q[0])[:2, 3], atol=1e-6)


def test_rk4_option_and_gravity_compensation():
    env = gym.make("mr/ReachUR5-v0", integrator="rk4", gravity_compensation=True).unwrapped
    env.reset(seed=1)
    q0 = env.task.physics.q[0].copy()
    for _ in range(50):  # zero action: gravity compensated, damped -> the arm stays put
        env.step(np.zeros(6, np.float32))
    np.testing.assert_allclose(env.task.physics.q[0], q0, atol=1e-6)
    env2 = gym.make("mr/ReachUR5-v0").unwrapped
    env2.reset(seed=1)
    for _ in range(50):
        env2.step(np.zeros(6, np.float32))
    assert np.abs(env2.task.physics.q[0] - q0).max() > 0.1  # without compensation it falls


@pytest.mark.parametrize("env_id", ["mr/Reach2R-v0", "mr/Reach3R-v0"])
def test_table_top_arms_come_to_rest_when_released(env_id):
    """Their joints are damped (envs.TABLE_DAMPING): spun at 3 rad/s and left alone, they stop within the episode."""
    env = gym.make(env_id)
    task = env.unwrapped.task
    np.testing.assert_allclose(task.physics.damping, envs.TABLE_DAMPING[task.physics.robot.name.split("_rod")[0]])
    env.reset(seed=0, options={"qd": 3.0 * (-1.0) ** np.arange(task.physics.n)})
    for _ in range(envs.MAX_EPISODE_STEPS):
        env.step(np.zeros(task.physics.n, np.float32))
    assert np.abs(task.physics.qd[0]).max() < 0.15 * 3.0


def test_velocity_control_is_kinematic():
    env = gym.make("mr/Reach2R-v0", control="velocity").unwrapped
    env.reset(seed=0)
    q0 = env.task.physics.q[0].copy()
    env.step(np.array([0.5, -0.25], np.float32))
    np.testing.assert_allclose(
        env.task.physics.q[0],
        q0 + env.task.physics.dt * np.array([0.5, -0.25]) * env.task.physics.qd_limits,
        atol=1e-12,
    )


@pytest.mark.parametrize("env_id", IDS)
def test_observations_stay_finite_and_in_bounds_under_extreme_actions(env_id):
    env = gym.make(env_id)
    space = env.observation_space
    env.reset(seed=0)
    rng = np.random.default_rng(2)
    for i in range(400):
        act = np.sign(rng.normal(size=env.action_space.shape)).astype(np.float32)  # bang-bang at the limits
        obs, r, term, trunc, _ = env.step(act)
        assert space.contains(obs), (i, obs)
        assert np.isfinite(r)
        if term or trunc:
            env.reset()


def test_instability_terminates_with_a_reason_and_no_nan():
    # motors far too strong: the state overflows within a step. A Robot with such limits is refused when it is
    # built (docs/reliability.md, finite by construction), so the physics' own copy of the limits is raised here
    env = gym.make("mr/Reach2R-v0").unwrapped
    env.task.physics.tau_limits[:] = 1e300
    env.reset(seed=0)
    obs, r, term, _trunc, info = env.step(np.ones(2, np.float32))
    assert term and "unstable" in info["reason"]
    assert np.all(np.isfinite(obs)) and np.isfinite(r)


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.array([np.nan, 0.0]), "NaN"),
        (np.zeros(3), r"action must have shape \(2,\)"),
        (np.array([np.inf, 1.0]), "NaN"),
    ],
)
def test_bad_actions_raise(action, match):
    env = gym.make("mr/Reach2R-v0").unwrapped
    env.reset(seed=0)
    q = env.task.physics.q.copy()
    with pytest.raises(ValueError, match=match):
        env.step(action)
    np.testing.assert_array_equal(env.task.physics.q, q)  # nothing moved


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"robot": "kuka"}, "robot must be"),
        ({"control": "force"}, "control must be"),
        ({"integrator": "leapfrog"}, "integrator must be"),
        ({"dt": -0.1}, "dt must be positive"),
        ({"render_mode": "ascii"}, "render_mode must be"),
        ({"home": [float("nan"), 0.0]}, "home contains NaN or infinite"),
        ({"home": [1e308, 0.0]}, "home contains NaN or infinite entries, or one beyond 1e"),
        ({"home": [0.0]}, r"home must have shape \(2,\)"),
        ({"home": "up"}, "home must be numbers"),
        ({"robot_kwargs": {"gravity": 1}}, r"gravity must have shape \(3,\)"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("mr/Reach2R-v0", **kwargs)


def test_reset_options_fix_target_and_state():
    env = gym.make("mr/Reach2R-v0").unwrapped
    obs, info = env.reset(seed=0, options={"target": [1.0, 0.5], "q": [0.1, 0.2]})
    np.testing.assert_allclose(obs[env.task.layout["target"]], [1.0, 0.5])
    np.testing.assert_allclose(env.task.physics.q[0], [0.1, 0.2])
    tip = env.task.physics.model.fk(np.array([0.1, 0.2]))[:2, 3]
    assert info["distance"] == pytest.approx(np.linalg.norm(tip - [1.0, 0.5]))


def test_goal_env_compute_reward_is_vectorised_and_matches_step():
    env = gym.make("mr/GoalReachUR5-v0")
    obs, _ = env.reset(seed=0)
    obs, r, *_ = env.step(env.action_space.sample())
    u = env.unwrapped
    assert r == u.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})
    ag = np.random.default_rng(0).normal(size=(5, 7, 3))
    out = u.compute_reward(ag, ag + 0.01, None)
    assert out.shape == (5, 7) and np.all(out == 0.0)
    assert np.all(u.compute_reward(ag, ag + 1.0, None) == -1.0)


#: the ids whose baseline does not solve every episode yet, and why (a strict xfail: it fails the suite once fixed)
UNSOLVED: dict[str, str] = {}


#: the ids whose baseline's rate is measured rather than required to be 100 % (issue 23 asks for it "whatever it
#: is"), each with the least it must keep: the obstacle avoider stalls in a few episodes (docs/environments.md)
PARTLY_SOLVED = {"mr/ReachAroundPanda-v0": 0.8}

#: the ids whose baseline plans as it goes (about 4 s an episode: the Acrobot's replanning iLQR) run fewer episodes
#: here; the tasks benchmark holds every baseline to 100 episodes (benchmarks/RESULTS.md)
FEWER_EPISODES = {"mr/AcrobotSwingUp-v0": 5}


@pytest.mark.parametrize(
    "env_id",
    [pytest.param(i, marks=pytest.mark.xfail(strict=True, reason=UNSOLVED[i])) if i in UNSOLVED else i for i in IDS],
)
def test_model_based_baselines_solve_the_tasks(env_id):
    res = evaluate(env_id, envs.baselines.baseline_for, episodes=FEWER_EPISODES.get(env_id, 10), seed=100)
    assert res["success_rate"] >= PARTLY_SOLVED.get(env_id, 1.0), res
    rnd = evaluate(env_id, RandomPolicy, episodes=3, seed=100)
    assert rnd["mean_return"] < res["mean_return"]


def test_baseline_classes_work_in_velocity_mode():
    env = gym.make("mr/ReachUR5-v0", control="velocity")
    pol = ResolvedRateReacher(env)
    env.reset(seed=7)
    for _ in range(200):
        *_, info = env.step(pol())
    assert info["is_success"]


def test_computed_torque_holds_the_reference_at_rest():
    """On the reference at rest (the hold phase) computed torque is exactly gravity compensation, g(q)."""
    env = gym.make("mr/TorqueTrack2R-v0")
    env.reset(seed=3)
    task = env.unwrapped.task
    action = ComputedTorqueTracker(env)()
    np.testing.assert_allclose(
        action, task.physics.model.gravity_forces(task.physics.q[0]) / task.physics.tau_limits, rtol=1e-6
    )


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_rendering(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    assert f0.dtype == np.uint8 and f0.ndim == 3 and f0.shape[2] == 3 and f0.shape[0] > 100
    for _ in range(10):
        env.step(np.ones(env.action_space.shape, np.float32))
    assert not np.array_equal(env.render(), f0)  # the arm moved
    venv = gym.make_vec(env_id, num_envs=2, render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()  # one frame a sub-env, as SyncVectorEnv gives (vector RecordVideo takes them)
    assert len(frames) == 2 and all(f.shape == f0.shape for f in frames) and not np.array_equal(*frames)


def test_sb3_vec_env_adapter_semantics():
    from mr_gym.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv("mr/Reach2R-v0", num_envs=3, max_episode_steps=5)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (3, 12) and obs.dtype == np.float32
    for _t in range(5):
        obs, _rew, done, infos = venv.step(np.zeros((3, 2), np.float32))
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == (12,) for i in infos)
    assert not np.allclose(obs, np.stack([i["terminal_observation"] for i in infos]))  # reset in the same step
    # the same seeds give the native vector env's first observation
    native = gym.make_vec("mr/Reach2R-v0", num_envs=3)
    o, _ = native.reset(seed=0)
    venv.seed(0)
    np.testing.assert_array_equal(venv.reset(), o)
    g = SB3VecEnv("mr/GoalReachUR5-v0", num_envs=2)
    ob = g.reset()
    r = g.env_method("compute_reward", ob["achieved_goal"], ob["desired_goal"], [{}, {}], indices=[0])[0]
    assert r.shape == (2,)


def test_the_sb3_adapter_splits_a_vector_info_as_one_sub_env_at_a_time():
    """``per_env_infos`` (one pass a key) against the reading of a Gymnasium vector info one sub-env at a time,
    written here: a key is in sub-env ``i``'s dict iff its ``_key`` mask holds there (no mask: everywhere), a 1-D
    entry is a Python scalar, a wider array's entry is its row, a nested dict is split the same way. On hand-made
    infos with every case, and on the steps of envs whose infos differ: staggered autoresets (collisions end
    ReachAround's episodes), drawn parameters (a nested dict of arrays), the goal envs."""
    from mr_gym.envs.sb3 import SB3VecEnv, per_env_infos

    def one_at_a_time(info, i):
        out = {}
        for k, v in info.items():
            if k.startswith("_") or k in ("final_obs", "final_info"):
                continue
            if f"_{k}" in info and not info[f"_{k}"][i]:
                continue
            x = one_at_a_time(v, i) if isinstance(v, dict) else v[i]
            out[k] = x.item() if isinstance(x, np.generic) else x
        return out

    def same(a, b):
        assert a.keys() == b.keys()
        for k, x in a.items():
            y = b[k]
            if isinstance(x, dict):
                same(x, y)
            elif isinstance(x, np.ndarray):
                assert isinstance(y, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y)
            else:
                assert type(x) is type(y) and (x == y or (x != x and y != y)), (k, x, y)

    hand = {
        "d": np.array([0.5, np.nan, 2.0]),
        "_d": np.array([True, True, False]),
        "ok": np.array([True, False, True]),
        "n": np.array([1, 2, 3], dtype=np.int64),
        "_n": np.array([False, True, True]),
        "why": np.array(["", "unstable", ""]),
        "rows": np.arange(6.0).reshape(3, 2),
        "objs": np.array([{"a": 1}, None, np.float32(2)], dtype=object),
        "nested": {"m": np.array([0.1, 0.2, 0.3]), "_m": np.array([False, True, False]), "v": np.ones((3, 3))},
        "_nested": np.array([True, True, False]),
        "final_obs": np.zeros((3, 2)),
        "final_info": {"d": np.zeros(3)},
    }
    split = per_env_infos(hand, 3)
    assert split[2] == {"ok": True, "n": 3, "why": "", "rows": split[2]["rows"], "objs": 2.0} and "d" not in split[2]
    assert type(split[1]["d"]) is float and type(split[0]["ok"]) is bool and type(split[1]["n"]) is int
    for i in range(3):
        same(one_at_a_time(hand, i), split[i])

    rng = np.random.default_rng(0)
    for env_id, kwargs in [
        ("mr/ReachAroundPanda-v0", {}),
        ("mr/Reach2R-v0", {"randomize": {"payload_mass": [0, 1], "com_shift": 0.01}}),
        ("mr/GoalPoseReachUR5-v0", {}),
        ("mr/PendubotSwingUp-v0", {}),
    ]:
        venv = SB3VecEnv(env_id, num_envs=16, seed=0, max_episode_steps=7, **kwargs).venv
        _, info = venv.reset(seed=0)
        ended = 0
        for _ in range(15):
            for part in (info, info.get("final_info")):
                if part is not None:
                    split = per_env_infos(part, 16)
                    for i in range(16):
                        same(one_at_a_time(part, i), split[i])
            actions = rng.uniform(-1, 1, (16, *venv.single_action_space.shape)).astype(np.float32)
            _, _, terminated, truncated, info = venv.step(actions)
            ended += int((terminated | truncated).sum())
        assert ended >= 16  # the final infos were split too


def test_sb3_trains_on_the_adapter_and_on_a_subprocess_vec_env():
    """PPO on the batched adapter and on SubprocVecEnv (the envs pickle into workers): each learns the steps
    asked for, its updates change the policy, and the learned policy's actions are finite and in the action space."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from mr_gym.envs.sb3 import SB3VecEnv

    def learns(venv, steps):
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, seed=0)
        before = [p.detach().clone() for p in model.policy.parameters()]
        model.learn(steps)
        assert model.num_timesteps == steps
        assert any(not torch.equal(b, a) for b, a in zip(before, model.policy.parameters(), strict=True))
        actions, _ = model.predict(venv.reset(), deterministic=True)
        assert actions.shape == (venv.num_envs, *venv.action_space.shape) and np.isfinite(actions).all()
        assert all(venv.action_space.contains(a) for a in actions)

    torch.set_num_threads(1)
    learns(SB3VecEnv("mr/Reach2R-v0", num_envs=4, seed=0), 256)
    sub = make_vec_env("mr/Reach2R-v0", n_envs=2, vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "fork"})
    try:
        learns(sub, 128)
    finally:
        sub.close()


def test_vector_env_call_get_attr_set_attr_as_sync_vector_env():
    """SyncVectorEnv's call / get_attr / set_attr, one value a sub-env: frames, single spaces, each sub-env's
    generator; an attribute the batch shares takes one value, and unequal ones, unknown names or a batch
    method through call are refused by name."""
    venv = gym.make_vec("mr/Reach2R-v0", num_envs=3, render_mode="rgb_array")
    sync = gym.make_vec("mr/Reach2R-v0", num_envs=3, vectorization_mode="sync", render_mode="rgb_array")
    venv.reset(seed=0)
    sync.reset(seed=0)
    frames = venv.call("render")
    assert isinstance(frames, tuple) and len(frames) == 3 and frames[0].dtype == np.uint8
    assert [f.shape for f in frames] == [f.shape for f in sync.call("render")]
    assert venv.get_attr("observation_space") == sync.get_attr("observation_space")
    assert venv.get_attr("action_space") == sync.get_attr("action_space")
    assert venv.call("render_mode") == sync.get_attr("render_mode") == ("rgb_array",) * 3
    rngs = venv.get_attr("np_random")
    assert len({id(g) for g in rngs}) == 3
    venv.set_attr("np_random", [np.random.default_rng(s) for s in (5, 5, 5)])
    assert [g.random() for g in venv.get_attr("np_random")] == [np.random.default_rng(5).random()] * 3
    venv.set_attr("max_episode_steps", 7)
    assert venv.get_attr("max_episode_steps") == (7, 7, 7)
    venv.set_attr("max_episode_steps", [9, 9, 9])
    venv.reset(seed=0)
    for _ in range(9):
        truncated = venv.step(np.zeros((3, 2), np.float32))[3]
    assert truncated.all()
    with pytest.raises(ValueError, match="share 'max_episode_steps'"):
        venv.set_attr("max_episode_steps", [1, 2, 3])
    with pytest.raises(ValueError, match="give one value or 3; got 2"):
        venv.set_attr("max_episode_steps", [1, 1])
    with pytest.raises(AttributeError, match="no settable attribute 'no_such'"):
        venv.set_attr("no_such", 1)
    with pytest.raises(AttributeError, match="no attribute 'no_such'"):
        venv.get_attr("no_such")
    with pytest.raises(AttributeError, match=r"call\('reset'\).*whole batch"):
        venv.call("reset")
    with pytest.warns(UserWarning, match="without a render_mode"):  # no render_mode: None a sub-env, as Sync
        assert gym.make_vec("mr/Reach2R-v0", num_envs=2).call("render") == (None, None)


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_classes_name_gymnasium_vector_env_among_their_direct_bases(env_id):
    """Clients that tell a vector env by the classes it directly derives from (skrl's ``wrap_env``) see one."""
    venv = gym.make_vec(env_id, num_envs=2)
    assert gym.vector.VectorEnv in type(venv).__bases__
    assert type(venv).__mro__.index(gym.vector.VectorEnv) > type(venv).__mro__.index(envs.ArmVectorEnv)
    venv.close()
