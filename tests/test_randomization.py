"""Domain randomization (``randomize=``): the draws (deterministic under the seed, within their ranges, the vector
env equal to single envs draw for draw), what each field does to the step (checked against the Modern Robotics
library, the compiled model with the drawn parameters, and the mathematics), bad values, and the command line."""

from __future__ import annotations

import copy
import re

import gymnasium as gym
import modern_robotics as mr
import numpy as np
import pytest
import scipy.stats
import yaml
from gymnasium.vector import AutoresetMode

from mr_gym.envs import Randomization, cli, training
from mr_gym.envs.kernels import fill_normal
from mr_gym.envs.randomization import FRICTION_SPEED
from mr_gym.envs.training.hyperparams import read_table
from mr_gym.envs.training.zoo import zoo_config
from mr_gym.symbolic import robots
from mr_gym.symbolic.jit.pcg64 import pcg64_seed
from mr_gym.symbolic.parameters import spatial_inertia_from_parameters
from mr_gym.symbolic.robots import Robot
from tests.test_envs import _assert_steps_equal, _flat

#: every field drawn
EVERYTHING = {
    "payload_mass": [0.0, 3.0],
    "payload_offset": [[-0.05, -0.05, 0.0], [0.05, 0.05, 0.1]],
    "mass_scale": [0.8, 1.2],
    "com_shift": 0.02,
    "damping_scale": [0.5, 2.0],
    "friction": [0.0, 0.02],
    "actuator_scale": [0.8, 1.2],
    "obs_noise": 0.01,
    "action_delay": 0.5,
}


def _glist(robot):
    return np.array(robot.Glist, float)


def _point_mass_in(m, p):
    """The spatial inertia, in a frame ``{n}``, of a point mass ``m`` at ``p`` (in ``{n}``): ``Ad_{T_pn}^T G_p
    Ad_{T_pn}`` (ch 8, eq 8.42) with ``G_p = diag(0, 0, 0, m, m, m)`` in a frame at ``p``."""
    T = np.eye(4)
    T[:3, 3] = -p
    Ad = mr.Adjoint(T)
    return Ad.T @ np.diag([0, 0, 0, m, m, m]).astype(float) @ Ad


# ----- the fields and their checks
def test_the_default_is_the_nominal_arm():
    r = Randomization()
    assert r.payload_mass == (0.0, 0.0) and r.mass_scale == (1.0, 1.0) and r.com_shift == 0.0
    assert r.damping_scale == r.actuator_scale == (1.0, 1.0) and r.friction == (0.0, 0.0)
    assert r.obs_noise == 0.0 and r.action_delay == 0.0 and not r.inertial
    assert Randomization.from_value(None) is None and Randomization.from_value(r) is r
    same = Randomization.from_value({"payload_mass": [0, 3], "com_shift": 0.01, "payload_offset": [0, 0, 0.1]})
    assert same.payload_mass == (0.0, 3.0) and same.payload_offset == ((0.0, 0.0, 0.1), (0.0, 0.0, 0.1))
    assert same.inertial and Randomization.from_value(same.to_dict()) == same


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ({"payload_mass": [-1, 2]}, r"payload_mass must lie within \[0"),
        ({"payload_mass": -1}, "payload_mass must lie within"),
        ({"mass_scale": [1.2, 0.8]}, "mass_scale has low 1.2 > high 0.8"),
        ({"mass_scale": [0, 1]}, "mass_scale must lie within"),
        ({"damping_scale": [1, 2, 3]}, r"damping_scale must be a number or \(low, high\)"),
        ({"friction": [0, 2]}, "friction must lie within"),
        ({"actuator_scale": "big"}, "actuator_scale must be a number"),
        ({"obs_noise": -0.1}, "obs_noise must lie within"),
        ({"obs_noise": float("nan")}, "obs_noise must be finite"),
        ({"action_delay": 2}, "action_delay must lie within"),
        ({"com_shift": True}, "com_shift must be a number"),
        ({"payload_offset": [0, 0]}, r"payload_offset must be \(x, y, z\)"),
        ({"payload_offset": [[0, 0, 1], [0, 0, 0]]}, "payload_offset has a low corner"),
        ({"payload_mas": [0, 3]}, "unknown field.* payload_mas; the fields are payload_mass, payload_offset"),
        ([0, 3], "randomize must be a Randomization, a dict of its fields or None"),
    ],
)
def test_bad_values_are_refused_naming_the_field(value, match):
    with pytest.raises(ValueError, match=match):
        Randomization.from_value(value)
    with pytest.raises(ValueError, match=match):  # before anything is compiled
        gym.make("mr/Reach2R-v0", randomize=value)


def test_what_the_integrator_cannot_take_is_refused():
    with pytest.raises(ValueError, match="friction needs integrator='euler'"):
        gym.make("mr/Reach2R-v0", integrator="rk4", randomize={"friction": [0, 0.1]})
    with pytest.raises(ValueError, match="too stiff for integrator='rk4'"):
        gym.make("mr/Reach2R-v0", integrator="rk4", randomize={"damping_scale": [1, 1000]})


# ----- the draws
def test_draws_are_deterministic_within_their_ranges_and_after_the_tasks_own():
    env, again, other = (gym.make("mr/ReachUR5-v0", randomize=EVERYTHING) for _ in range(3))
    nominal = gym.make("mr/ReachUR5-v0")
    o, info = env.reset(seed=7)
    o2, info2 = again.reset(seed=7)
    _, info3 = other.reset(seed=8)
    _, info_nominal = nominal.reset(seed=7)
    assert "parameters" not in info_nominal
    p, p2 = info["parameters"], info2["parameters"]
    assert p.keys() == p2.keys() and all(np.array_equal(p[k], p2[k]) for k in p)
    np.testing.assert_array_equal(o, o2)
    assert p["payload_mass"] != info3["parameters"]["payload_mass"]
    # the start and the target are the nominal env's of the same seed: the draws come after them
    t, tn = env.unwrapped.task, nominal.unwrapped.task
    np.testing.assert_array_equal(t.physics.q, tn.physics.q)
    np.testing.assert_array_equal(t.target, tn.target)
    # within the ranges, and the absolute values the scales give
    phys, n = t.physics, 6
    assert 0 <= p["payload_mass"] <= 3 and isinstance(p["payload_mass"], float)
    assert np.all(np.abs(p["payload_offset"][:2]) <= 0.05) and 0 <= p["payload_offset"][2] <= 0.1
    assert p["mass_scale"].shape == (n,) and np.all((0.8 <= p["mass_scale"]) & (p["mass_scale"] <= 1.2))
    assert p["com_shift"].shape == (n, 3) and np.all(np.abs(p["com_shift"]) <= 0.02)
    assert np.all((0.5 <= p["damping_scale"]) & (p["damping_scale"] <= 2))
    np.testing.assert_allclose(p["damping"], phys.robot.damping * p["damping_scale"])
    assert np.all((0 <= p["friction"]) & (p["friction"] <= 0.02 * phys.tau_limits))
    assert np.all((0.8 <= p["actuator_scale"]) & (p["actuator_scale"] <= 1.2))
    assert isinstance(p["action_delay"], bool) and p["obs_noise"] == 0.01
    assert p["inertial_parameters"].shape == (10 * n,)
    # the nominal arrays, which the model-based controllers read, are untouched
    np.testing.assert_array_equal(phys.damping, phys.robot.damping)
    np.testing.assert_array_equal(phys.tau_limits, phys.robot.tau_limits)
    # every episode draws anew, and the delay is drawn with its probability
    delays = [env.reset()[1]["parameters"]["action_delay"] for _ in range(200)]
    assert 70 < sum(delays) < 130


def test_the_drawn_inertias_are_the_modern_robotics_librarys():
    """Each link's parameters from its mass scale and centre-of-mass shift, and the payload on the last link, equal
    the spatial inertias built independently: ``s G_i`` moved to a centre of mass at ``d`` (eq 8.42), plus the point
    mass; and the mass matrix and gravity torques of the drawn parameters are the library's with that ``Glist``."""
    env = gym.make("mr/ReachUR5-v0", randomize=EVERYTHING).unwrapped
    _, info = env.reset(seed=3)
    p = info["parameters"]
    r = robots.ur5()
    G = _glist(r)
    for i in range(r.n):
        T = np.eye(4)
        T[:3, 3] = -p["com_shift"][i]  # {i} seen from the moved centre of mass
        Ad = mr.Adjoint(T)
        G[i] = Ad.T @ (p["mass_scale"][i] * G[i]) @ Ad
    T_tool = np.array(r.Mlist[-1], float)
    G[-1] += _point_mass_in(p["payload_mass"], T_tool[:3, :3] @ p["payload_offset"] + T_tool[:3, 3])
    params = p["inertial_parameters"]
    for i in range(r.n):
        np.testing.assert_allclose(spatial_inertia_from_parameters(params[10 * i : 10 * i + 10]), G[i], atol=1e-12)
    q = env.task.physics.q[0]
    Ml, Sl, g = np.array(r.Mlist, float), np.array(r.Slist, float), np.array(r.gravity, float)
    model = env.task.physics.model
    np.testing.assert_allclose(model.mass_matrix(q, params=params), mr.MassMatrix(q, Ml, G, Sl), atol=1e-10)
    np.testing.assert_allclose(model.gravity_forces(q, params=params), mr.GravityForces(q, g, Ml, G, Sl), atol=1e-10)


def test_a_payload_changes_the_torque_that_holds_the_arm_still():
    """A 2 kg point mass 10 cm beyond the tool: the gravity torques that hold the arm change by the library's
    ``GravityForces`` with the payload in ``Glist``; those torques hold it still, the nominal ones do not."""
    r = robots.ur5()
    offset = np.array([0.0, 0.0, 0.1])
    env = gym.make("mr/ReachUR5-v0", randomize={"payload_mass": 2.0, "payload_offset": offset.tolist()}).unwrapped
    env.reset(seed=0)
    phys = env.task.physics
    q = phys.q[0].copy()
    T = np.array(r.Mlist[-1], float)
    G = _glist(r)
    G[-1] += _point_mass_in(2.0, T[:3, :3] @ offset + T[:3, 3])
    Ml, Sl, g = np.array(r.Mlist, float), np.array(r.Slist, float), np.array(r.gravity, float)
    g_true, g_nominal = mr.GravityForces(q, g, Ml, G, Sl), mr.GravityForces(q, g, Ml, _glist(r), Sl)
    assert np.abs(g_true - g_nominal).max() > 1.0  # N m: 2 kg at up to 0.9 m
    for torque, still in ((g_true, True), (g_nominal, False)):
        env.reset(seed=0)
        env.step((torque / phys.tau_limits).astype(np.float32))
        assert (np.abs(phys.qd[0]).max() < 1e-6) == still, phys.qd[0]


@pytest.mark.parametrize("fields", [("payload_mass", "payload_offset", "mass_scale", "com_shift", "damping_scale",
                                     "actuator_scale"), ("payload_mass", "payload_offset", "mass_scale")])  # fmt: skip
def test_the_step_is_the_compiled_model_with_the_drawn_parameters(fields):
    """One control step of a randomized arm equals the compiled model's ``step`` with the arm's drawn damping and
    inertial parameters under the torque ``action * tau_limits * actuator_scale`` (then the speed limiter); velocity
    control's speed is scaled by the same factor. Without a centre-of-mass shift the step reads fewer parameters
    (:meth:`~mr_gym.symbolic.CompiledModel.parametric_kernels_for`), and equals the full model's all the same."""
    venv = gym.make_vec("mr/TorqueTrackUR5-v0", num_envs=5, randomize={k: EVERYTHING[k] for k in fields})
    _, info = venv.reset(seed=1)
    phys = venv.unwrapped.task.physics
    assert phys.draws.free.all() == ("com_shift" in fields)
    p = info["parameters"]
    a = np.random.default_rng(0).uniform(-1, 1, (5, 6))
    q, qd = phys.q.copy(), phys.qd.copy()
    venv.step(a.astype(np.float32))
    a = a.astype(np.float32).astype(float)
    for b in range(5):
        qe, qde = phys.model.step(q[b], qd[b], a[b] * phys.tau_limits * p["actuator_scale"][b], phys.dt, phys.substeps,
                                  "euler", damping=p["damping"][b], params=p["inertial_parameters"][b])  # fmt: skip
        qe[phys.wrap] = np.mod(qe[phys.wrap] + np.pi, 2 * np.pi) - np.pi
        np.testing.assert_allclose(phys.q[b], qe, atol=1e-12)
        np.testing.assert_allclose(phys.qd[b], np.clip(qde, -phys.qd_limits, phys.qd_limits), atol=1e-12)  # limiter
    env = gym.make("mr/ReachUR5-v0", control="velocity", randomize={"actuator_scale": [0.5, 0.9]}).unwrapped
    _, info = env.reset(seed=0)
    env.step(np.full(6, 0.5, np.float32))
    phys = env.task.physics
    np.testing.assert_allclose(phys.qd[0], 0.5 * phys.qd_limits * info["parameters"]["actuator_scale"])


def test_the_step_reads_the_parameters_the_draws_can_change():
    """The parameters a randomized step reads (``ArmDraws.free``): the nominal arm's nonzero ones under a mass
    scale (it keeps a zero), with every one of the last link under a payload, every one of each link with mass
    under a centre-of-mass shift; a massless link's stay 0 (it has no centre of mass to move)."""
    ur5 = robots.ur5()
    nominal = (_free(ur5, {"mass_scale": [0.5, 2]}), _free(ur5, {"damping_scale": [0.5, 2]}))
    own = gym.make("mr/ReachUR5-v0").unwrapped.task.physics.model.parameters != 0
    for free in nominal:
        np.testing.assert_array_equal(free, own)
    payload = _free(ur5, {"payload_mass": [0, 1]}).reshape(6, 10)
    assert payload[-1].all() and (payload[:-1] == own.reshape(6, 10)[:-1]).all()
    assert _free(ur5, {"com_shift": 0.01}).all()
    r = robots.planar_3r()
    dummy = np.zeros((6, 6))  # a URDF's massless link between two joints, at the same place as the next one
    pitch = np.array([0, 1, 0, 0, 0, 1.8])  # a joint about y where joint 3 is, after it: link 3 between them
    light = Robot(name="light", M=r.M, Slist=np.column_stack([r.Slist, pitch]),
                  Mlist=[*r.Mlist[:3], np.eye(4), r.Mlist[3]], Glist=[*r.Glist[:2], dummy, r.Glist[2]])  # fmt: skip
    free = _free(light, {"com_shift": 0.01}).reshape(4, 10)
    assert free[[0, 1, 3]].all() and not free[2].any()


def _free(robot, randomize):
    from mr_gym.envs.randomization import ArmDraws

    return ArmDraws(Randomization(**randomize), robot, 2, np.zeros(robot.n), np.ones(robot.n)).free


def test_nominal_draws_step_exactly_as_the_nominal_env():
    """``randomize={}`` (every field nominal) runs the randomized kernels and gives the nominal env's numbers bit
    for bit (the nominal env itself is checked by tests/test_envs.py)."""
    a, b = gym.make("mr/TorqueTrackUR5-v0"), gym.make("mr/TorqueTrackUR5-v0", randomize={})
    rng = np.random.default_rng(0)
    oa, _ = a.reset(seed=4)
    ob, info = b.reset(seed=4)
    assert b.unwrapped.task.physics.draws is not None and info["parameters"]["payload_mass"] == 0.0
    np.testing.assert_array_equal(oa, ob)
    for _ in range(50):
        act = rng.uniform(-1, 1, 6).astype(np.float32)
        sa, sb = a.step(act), b.step(act)
        np.testing.assert_array_equal(sa[0], sb[0])
        assert sa[1] == sb[1]


def test_coulomb_friction_holds_an_arm_that_pushes_less_than_it():
    """A push of 30 % of the torque limits against friction of 50 %: the arm creeps at the speed where the smoothed
    friction ``f x / sqrt(1 + x^2)`` (``x = qd / FRICTION_SPEED``) balances it, ``x = 0.75`` at most; without
    friction it swings."""
    push = np.full(2, 0.3, np.float32)
    for friction, slow in ((0.5, True), (0.0, False)):
        env = gym.make("mr/Reach2R-v0", randomize={"friction": friction}).unwrapped
        env.reset(seed=0)
        for _ in range(50):
            env.step(push)
        speed = np.abs(env.task.physics.qd[0])
        assert np.all(speed <= 0.75 * FRICTION_SPEED) if slow else np.all(speed > 0.1), speed


def test_a_delayed_arm_applies_the_previous_action():
    delayed = gym.make("mr/TorqueTrack2R-v0", randomize={"action_delay": 1.0}).unwrapped
    prompt = gym.make("mr/TorqueTrack2R-v0", randomize={"action_delay": 0.0}).unwrapped
    assert delayed.reset(seed=2)[1]["parameters"]["action_delay"] is True
    assert prompt.reset(seed=2)[1]["parameters"]["action_delay"] is False
    acts = np.random.default_rng(0).uniform(-1, 1, (20, 2)).astype(np.float32)
    prompt.step(np.zeros(2, np.float32))  # the delayed arm's first step applies nothing
    for k in range(19):
        delayed.step(acts[k])
        np.testing.assert_array_equal(delayed.task.physics.q, prompt.task.physics.q)
        prompt.step(acts[k])
    delayed.reset(seed=2)  # a reset forgets the action pending
    prompt.reset(seed=2)
    prompt.step(np.zeros(2, np.float32))
    delayed.step(acts[0])
    np.testing.assert_array_equal(delayed.task.physics.q, prompt.task.physics.q)


def test_observation_noise_is_gaussian_and_leaves_the_rewards_alone():
    noisy = gym.make("mr/ReachUR5-v0", randomize={"obs_noise": 0.02})
    clean = gym.make("mr/ReachUR5-v0", randomize={})
    rng = np.random.default_rng(0)
    o1, _ = noisy.reset(seed=0)
    o2, _ = clean.reset(seed=0)
    noisy_obs, clean_obs = [o1], [o2]
    for _ in range(300):
        act = rng.uniform(-1, 1, 6).astype(np.float32)
        s1, s2 = noisy.step(act), clean.step(act)
        assert s1[1] == s2[1] and s1[4]["distance"] == s2[4]["distance"]  # rewards and infos: the true state
        assert noisy.observation_space.contains(s1[0])  # clipped into the space
        noisy_obs.append(s1[0])
        clean_obs.append(s2[0])
    clean_obs = np.array(clean_obs)
    d = (np.array(noisy_obs) - clean_obs)[np.abs(clean_obs) < 0.9]  # entries away from the bounds (+-1 the nearest)
    assert d.size > 3000 and abs(d.mean()) < 0.002 and abs(d.std() - 0.02) < 0.002


def test_the_noise_kernel_draws_standard_normal_numbers():
    """The ziggurat's numbers against the normal distribution (Kolmogorov-Smirnov), its tail beyond the base strip
    included, and against NumPy's moments."""
    st = np.zeros(4, np.uint64)
    pcg64_seed(np.array([11, 12, 13, 14], np.uint64), st)
    z = np.empty(1_000_000)
    fill_normal(z, 1.0, st)
    assert scipy.stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(z.mean()) < 0.005 and abs(z.std() - 1) < 0.005 and abs(scipy.stats.kurtosis(z)) < 0.03
    tail = np.mean(np.abs(z) > 3.6541528853610088)
    assert abs(tail - 2 * scipy.stats.norm.sf(3.6541528853610088)) < 1e-4
    assert np.abs(z).max() > 4.0


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=lambda m: m.name)
@pytest.mark.parametrize("env_id", ["mr/ReachUR5-v0", "mr/GoalReachUR5-v0", "mr/TorqueTrack2R-v0"])
def test_vector_env_equals_single_envs_draw_for_draw(env_id, mode):
    """The native vector env against ``SyncVectorEnv`` of single envs, every field randomized: the same
    observations (noise included), rewards and flags across autoresets, and the same ``info["parameters"]`` at
    the reset and at every autoreset, with the masks ``SyncVectorEnv`` sets."""
    n, T = 4, 7
    kwargs = {"randomize": EVERYTHING, "max_episode_steps": T}
    native = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode, **kwargs)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)], autoreset_mode=mode)
    (o1, i1), (o2, i2) = native.reset(seed=10), sync.reset(seed=10)
    np.testing.assert_allclose(_flat(o1), _flat(o2), atol=1e-9)

    def same_parameters(a, b):
        assert ("parameters" in a) == ("parameters" in b)
        if "parameters" in b:
            np.testing.assert_array_equal(a["_parameters"], b["_parameters"])
            pa, pb = a["parameters"], b["parameters"]
            assert sorted(pa) == sorted(pb)
            for k in pb:
                if not k.startswith("_"):
                    rows = pb[f"_{k}"]
                    np.testing.assert_array_equal(pa[f"_{k}"], rows)
                    np.testing.assert_allclose(pa[k][rows].astype(float), pb[k][rows].astype(float), atol=1e-12)
        return "parameters" in b

    assert same_parameters(i1, i2)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(3 * T):
        act = rng.uniform(-1, 1, (n, native.single_action_space.shape[0])).astype(np.float32)
        s1, s2 = native.step(act), sync.step(act)
        _assert_steps_equal(s1, s2)
        resets += same_parameters(s1[4], s2[4])
    assert resets == (3 if mode is AutoresetMode.SAME_STEP else 2)  # truncated at 7, 14, 21; or reset at 8, 16


def test_a_copy_of_a_randomized_env_continues_as_it_does():
    env = gym.make("mr/ReachUR5-v0", randomize=EVERYTHING)
    env.reset(seed=5)
    env.step(env.action_space.sample())
    act = np.full(6, 0.3, np.float32)
    clone = copy.deepcopy(env)
    np.testing.assert_array_equal(clone.step(act)[0], env.step(act)[0])


def test_extreme_draws_stay_finite():
    """The widest valid ranges: the state stays finite, and an arm the integrator loses is ended with a reason."""
    wild = {"payload_mass": [0, 1e4], "payload_offset": [[-1, -1, -1], [1, 1, 1]], "mass_scale": [1e-3, 1e3],
            "com_shift": 10.0, "damping_scale": [0, 1e3], "friction": [0, 1], "actuator_scale": [0, 1e3],
            "obs_noise": 1e3, "action_delay": 0.5}  # fmt: skip
    venv = gym.make_vec("mr/ReachUR5-v0", num_envs=16, randomize=wild, max_episode_steps=30)
    phys = venv.unwrapped.task.physics
    obs, _ = venv.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(60):
        obs, reward, term, _, info = venv.step(rng.uniform(-1, 1, (16, 6)).astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert np.all(np.isfinite(phys.q)) and np.all(np.isfinite(phys.qd))
        if term.any():
            assert all("unstable" in info["reason"][i] for i in np.flatnonzero(term))


# ----- the command line, the run config, the hyperparameter table and rl-zoo3
def test_randomize_through_the_command_line_and_the_run_config(tmp_path, capsys):
    from tests.test_cli import _fails

    out = tmp_path / "r"
    argv = ["train", "--check", "--env", "mr/Reach2R-v0", "--algo", "ppo", "--out", str(out), "--no-progress"]
    cli.main([*argv, "--randomize", "payload_mass=[0,3]", "--randomize", "damping_scale=[0.5,2]",
              "--env-kwarg", "randomize={obs_noise=0.01, payload_mass=1}"])  # fmt: skip
    said = capsys.readouterr().out
    assert "checked; nothing written" in said and not out.exists()
    # --randomize over the table's fields, the command line that reproduces the run says them again
    command = said.split("nothing written. ")[1].strip()
    assert "--randomize obs_noise=0.01 --randomize payload_mass=[0,3] --randomize damping_scale=[0.5,2]" in command
    cli.main([*command.split()[1:], "--check"])
    assert "checked; nothing written" in capsys.readouterr().out  # the printed line runs as printed
    config = training.RunConfig.tuned("mr/Reach2R-v0", "ppo", env_kwargs={
        "randomize": {"obs_noise": 0.01, "payload_mass": [0, 3], "damping_scale": [0.5, 2]}})  # fmt: skip
    assert training.RunConfig.from_dict(config.to_dict()) == config
    assert training.train_command(config, out) == command
    # a Randomization itself is kept as its fields (config.json holds them)
    r = training.RunConfig.tuned("mr/Reach2R-v0", "ppo", env_kwargs={"randomize": Randomization(obs_noise=0.1)})
    assert r.env_kwargs["randomize"]["obs_noise"] == 0.1
    assert r.to_dict()["env_kwargs"]["randomize"]["friction"] == [0, 0]
    for extra, match in [
        (["--randomize", "payload_mass=[3,0]"], "mr-gym: randomize: payload_mass has low 3 > high 0"),
        (["--randomize", "payload_mass=-1"], r"randomize: payload_mass must lie within \[0"),
        (["--randomize", "mass=[0,3]"], "unknown field.* mass; the fields are payload_mass"),
        (["--env-kwarg", "randomize={mass_scale=[0.8]}"], r"mass_scale must be a number or \(low, high\)"),
        (["--env-kwarg", "randomize=3", "--randomize", "obs_noise=0.1"], "randomize must be a table of fields"),
        (["--randomize", "friction"], "--randomize takes key=value"),
    ]:
        _fails([*argv, *extra], match, capsys)
    _fails(["train", "--resume", str(out), "--randomize", "obs_noise=0.1"], "drop --randomize", capsys)


def test_the_hyperparameter_table_and_rl_zoo3_carry_it(tmp_path):
    table = read_table()
    table["mr/ReachUR5-v0"]["ppo"]["env_kwargs"] = {"randomize": {"payload_mass": [0, 3]}}
    assert training.tuned_env_kwargs("mr/ReachUR5-v0", "ppo", table) == {"randomize": {"payload_mass": [0, 3]}}
    assert "env_kwargs" not in training.load_hyperparams("mr/ReachUR5-v0", "ppo")
    assert training.tuned_env_kwargs("mr/ReachUR5-v0", "ppo") == {}  # the shipped table trains the nominal arm
    path = tmp_path / "ppo.yml"
    cli.main(["zoo-config", "--algo", "ppo", "--out", str(path), "--randomize", "payload_mass=[0,3]"])
    zoo = yaml.safe_load(path.read_text())
    assert zoo["mr/ReachUR5-v0"]["env_kwargs"] == {"randomize": {"payload_mass": [0, 3]}}
    # as rl-zoo3 builds its envs: gym.make(env_id, **env_kwargs)
    env = gym.make("mr/ReachUR5-v0", **zoo["mr/ReachUR5-v0"]["env_kwargs"])
    assert 0 <= env.reset(seed=0)[1]["parameters"]["payload_mass"] <= 3
    assert "env_kwargs" not in zoo_config("ppo")["mr/ReachUR5-v0"]
    with pytest.raises(training.RunError, match=re.escape("randomize: payload_mass has low 3 > high 0")):
        zoo_config("ppo", {"randomize": {"payload_mass": [3, 0]}})


def test_the_sb3_adapter_hands_each_arm_its_parameters():
    from mr_gym.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv("mr/Reach2R-v0", num_envs=3, seed=0, max_episode_steps=2, randomize={"payload_mass": [0, 1]})
    venv.reset()
    single = gym.make("mr/Reach2R-v0", randomize={"payload_mass": [0, 1]})
    for i in range(3):
        drawn = single.reset(seed=i)[1]["parameters"]["payload_mass"]
        assert venv.reset_infos[i]["parameters"]["payload_mass"] == drawn
    venv.step(np.zeros((3, 2), np.float32))
    venv.step(np.zeros((3, 2), np.float32))  # every episode ends, and the next one draws
    assert 0 <= venv.reset_infos[2]["parameters"]["payload_mass"] <= 1
