"""Every input gets a correct answer or a clear error; runs survive interruption; the cache survives damage.

Each test here failed on the code before it (the repro of the issue it closes, then the promise it keeps).
"""

from __future__ import annotations

import json
import math
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mr_gym.symbolic as S
from mr_gym import envs
from mr_gym.envs import cli, training
from mr_gym.symbolic import robots

IDS = list(envs.ENV_IDS)


def _fails(argv, match, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("mr-gym: ")]
    assert len(err) == 1 and match in err[0], err


# --------------------------------------------------------------------------- silent wrong answers
def test_a_bool_env_argument_is_a_bool_never_a_truthy_string(capsys, tmp_path):
    assert training.check_env_kwargs("mr/ReachUR5-v0", {"gravity_compensation": "False"}) == {
        "gravity_compensation": False
    }
    assert training.check_env_kwargs("mr/ReachUR5-v0", {"gravity_compensation": "TRUE"}) == {
        "gravity_compensation": True
    }
    out = str(tmp_path / "run")
    base = ["train", "--env", "mr/ReachUR5-v0", "--algo", "sac", "--out", out]
    _fails([*base, "--env-kwarg", "gravity_compensation=maybe"], "takes true or false; got 'maybe'", capsys)
    _fails([*base, "--env-kwarg", "gravity_compensaton=true"], "takes no argument 'gravity_compensaton'", capsys)
    _fails([*base, "--env-kwarg", "ctrl_cost=lots"], "ctrl_cost takes a number", capsys)
    assert not Path(out).exists()
    with pytest.raises(ValueError, match="gravity_compensation must be True or False"):
        gym.make("mr/ReachUR5-v0", gravity_compensation="False")  # the library refuses it too


def test_stiff_damping_is_integrated_stably_not_chattering():
    """Damping 200 N m s/rad on a 2R arm whose links weigh 1 kg: explicitly integrated, the speed flipped sign
    every step at the speed limit. Treated implicitly it decays monotonically to rest."""
    env = gym.make("mr/Reach2R-v0", damping=(200.0, 200.0))
    env.reset(seed=0, options={"qd": [3.0, 3.0]})
    task = env.unwrapped.task
    speeds = [task.physics.qd[0].copy()]
    for _ in range(30):
        env.step(np.zeros(2, np.float32))
        speeds.append(task.physics.qd[0].copy())
    v = np.array(speeds)
    assert np.all(np.abs(v[-1]) < 1e-3)
    assert np.all(np.diff(np.linalg.norm(v, axis=1)) <= 1e-12)  # never gains speed
    assert np.all(np.abs(v).max(axis=0) <= 3.0)
    with pytest.raises(ValueError, match="too stiff for integrator='rk4'"):  # RK4 is explicit: refused, not wrong
        gym.make("mr/Reach2R-v0", damping=(200.0, 200.0), integrator="rk4")


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"q": [np.nan, np.nan]}, "NaN or infinite"),
        ({"target": [np.nan, np.nan]}, "NaN or infinite"),
        ({"target": [0.5]}, r"must have shape \(2,\)"),
        ({"target": 0.5}, r"must have shape \(2,\)"),
        ({"target": [5.0, 0.0]}, "out of the arm's reach"),
        ({"qd": [100.0, 0.0]}, "exceeds the speed limits"),
        ({"targte": [0.5, 0.5]}, "unknown reset option(s) ['targte']; this task takes ['q', 'qd', 'target']"),
        ({"q": "up"}, "must be numbers"),
    ],
)
def test_reset_options_are_checked(options, match):
    env = gym.make("mr/Reach2R-v0")
    env.reset(seed=0)
    q = env.unwrapped.task.physics.q.copy()
    with pytest.raises(ValueError, match=match.replace("[", r"\[").replace("]", r"\]").replace("(s)", r"\(s\)")):
        env.reset(seed=1, options=options)
    np.testing.assert_array_equal(env.unwrapped.task.physics.q, q)  # nothing was reset


def test_tracking_reset_options_are_checked():
    env = gym.make("mr/TorqueTrack2R-v0")
    with pytest.raises(ValueError, match="this task takes"):
        env.reset(options={"q": [0.0, 0.0]})
    with pytest.raises(ValueError, match="NaN"):
        env.reset(options={"q_goal": [0.0, np.inf]})


def _at(x, z=0.0):
    T = np.eye(4)
    T[:3, 3] = (x, 0.0, z)
    return T


def rp_arm(**kw):
    """A table-top arm 10 cm above the table: a revolute joint about z, then a slider along the link, +-0.3 m."""
    rod = robots.spatial_inertia([1e-4, 0.02, 0.02], 1.0)
    return robots.Robot(
        name="rp_test_arm",
        M=_at(1.0, 0.1),
        Slist=np.array([[0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0]], float).T,
        Mlist=[_at(0.25, 0.1), _at(0.5), _at(0.25)],
        Glist=[rod, rod],
        gravity=(0.0, 0.0, -9.81),
        q_limits=[[-math.pi, math.pi], [-0.3, 0.3]],
        qd_limits=[6.0, 3.0],
        tau_limits=[5.0, 20.0],
        **kw,
    )


def test_joint_limits_are_physics():
    """The slider used to slide to 14.9 m in 2 s. Now it stops at its limits; observations stay in the space;
    the info says when the arm is at a stop."""
    env = envs.ReachEnv(robot=rp_arm())
    env.reset(seed=0)
    task = env.task
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(10_000):
        obs, _r, term, _trunc, info = env.step(np.sign(rng.normal(size=2)).astype(np.float32))
        assert -0.3 <= task.physics.q[0, 1] <= 0.3
        assert env.observation_space.contains(obs) and not term
        hits += info["at_limit"]
    assert hits > 100


def test_a_stop_takes_energy_out_never_in():
    env = envs.ReachEnv(robot=rp_arm(), damping=0.0)
    env.reset(seed=0, options={"q": [0.0, 0.1], "qd": [1.0, 2.5]})
    t = env.task.physics
    energy = [t.model.kinetic_energy(t.q[0], t.qd[0])]
    stopped = False
    for _ in range(100):  # no torque, no damping, gravity along the joint axis: only the stop changes energy
        *_, info = env.step(np.zeros(2, np.float32))
        energy.append(t.model.kinetic_energy(t.q[0], t.qd[0]))
        stopped = stopped or info["at_limit"]
    assert stopped
    assert max(energy) <= energy[0] * (1 + 1e-3)  # semi-implicit Euler's small wobble, no gain at impact


def test_starts_and_sampled_goals_respect_the_limits():
    env = envs.TorqueTrackEnv(robot=rp_arm(home=[0.0, 0.25]), max_move=1.0)
    for seed in range(30):
        env.reset(seed=seed)
        assert np.all(np.abs(env.task.q_goal[0, 1]) <= 0.3) and np.all(np.abs(env.task.q_start[0, 1]) <= 0.3)


# --------------------------------------------------------------------------- unvalidated input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ctrl_cost": np.nan}, "ctrl_cost must be non-negative and finite"),
        ({"distance_weight": np.nan}, "distance_weight must be"),
        ({"dt": np.inf}, "dt must be positive and finite"),
        ({"dt": 10.0}, "at most 1"),  # a clock that would overflow, a step no controller takes
        ({"ctrl_cost": 1.7e308}, "at most 1e"),  # found by the property test below: the reward overflowed
        ({"success_threshold": -0.1}, "success_threshold must be positive"),
        ({"damping": -1.0}, "damping must be finite and non-negative"),
        ({"damping": (1.0, 2.0, 3.0)}, "damping must be one number or 2"),
        ({"substeps": 1.5}, "substeps must be a whole number"),
    ],
)
def test_env_arguments_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("mr/Reach2R-v0", **kwargs)


@settings(max_examples=40, deadline=None)
@given(
    env_id=st.sampled_from(IDS),
    action=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=7, max_size=7),
    steps=st.integers(1, 5),
)
def test_any_action_is_a_clear_error_or_a_finite_observation_in_the_space(env_id, action, steps):
    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.array(action[: env.action_space.shape[0]], np.float32)
    for _ in range(steps):
        if not np.all(np.isfinite(a)):
            with pytest.raises(ValueError, match="NaN or infinite"):
                env.step(a)
            return
        obs, r, *_ = env.step(a)
        flat = np.concatenate([np.ravel(v) for v in obs.values()]) if isinstance(obs, dict) else obs
        assert np.all(np.isfinite(flat)) and math.isfinite(r) and env.observation_space.contains(obs)


_number = st.one_of(st.floats(-20, 20), st.sampled_from([math.nan, math.inf, -math.inf]))
_value = st.one_of(_number, st.lists(_number, min_size=0, max_size=7), st.text(max_size=3))


@settings(max_examples=40, deadline=None)
@given(
    env_id=st.sampled_from(IDS),
    options=st.dictionaries(
        st.sampled_from(["q", "qd", "target", "q_start", "q_goal", "obstacles", "junk"]),
        st.one_of(_value, st.lists(st.lists(_number, min_size=0, max_size=5), min_size=0, max_size=5)),
        max_size=3,
    ),
)
def test_any_reset_options_are_a_clear_error_or_a_start_in_the_space(env_id, options):
    env = gym.make(env_id)
    try:
        obs, _ = env.reset(seed=0, options=options)
    except ValueError as e:
        assert "options" in str(e) or "reset option" in str(e)
        return
    assert env.observation_space.contains(obs)
    obs, r, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
    assert env.observation_space.contains(obs) and math.isfinite(r)


@settings(max_examples=30, deadline=None)
@given(
    env_id=st.sampled_from(IDS),
    name=st.sampled_from(["ctrl_cost", "dt", "damping", "success_threshold", "substeps"]),
    value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 3), st.text(max_size=2)),
)
def test_any_env_argument_is_a_clear_error_or_a_working_env(env_id, name, value):
    try:
        env = gym.make(env_id, **{name: value})
    except (ValueError, TypeError) as e:
        assert name in str(e)
        return
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, r, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and math.isfinite(r)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "OUT", "--timesteps", "0"], "--timesteps must"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "OUT", "--timesteps", "-100"], "--timesteps"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "OUT", "--n-envs", "0"], "--n-envs must"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "OUT", "--n-envs", "-2"], "--n-envs must"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "OUT", "--threads", "0"], "--threads must"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "OUT", "--hp", "bogus_key=1"], "bogus_key"),
        (["train", "--env", "mr/Reach2R-v0", "--out", "OUT"], "train needs --algo"),
        (["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", "FILE"], "is a file, not a folder"),
        (["eval", "--run", "OUT", "--episodes", "0"], "--episodes must"),
    ],
)
def test_cli_numbers_and_paths_are_checked_before_anything_is_written(tmp_path, argv, match, capsys):
    (tmp_path / "file").write_text("x")
    argv = [a.replace("OUT", str(tmp_path / "run")).replace("FILE", str(tmp_path / "file")) for a in argv]
    _fails(argv, match, capsys)
    assert not (tmp_path / "run").exists()


def _train(out, steps=300, *extra):
    argv = ["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--timesteps", str(steps), "--out", str(out),
            "--eval-episodes", "1", "--curve-points", "2", "--curve-episodes", "1", "--no-progress",
            "--hp", "learning_starts=50", "--hp", "gradient_steps=1", "--hp", "batch_size=32", *extra]  # fmt: skip
    assert cli.main(argv) == 0
    return argv


def test_a_failed_start_writes_nothing_and_the_corrected_command_runs(tmp_path, capsys):
    out = tmp_path / "run"
    _fails(["train", "--env", "mr/Reach2R-v0", "--algo", "sac", "--out", str(out), "--hp", "bogus_key=1"],
           "bogus_key", capsys)  # fmt: skip
    assert not out.exists()
    _train(out, 200)
    assert (out / "model.zip").exists()


def test_force_only_replaces_the_same_run_and_clears_it(tmp_path, capsys):
    out = tmp_path / "run"
    argv = _train(out, 200)
    (out / "checkpoints" / "stale_marker.zip").write_text("from the old run")
    _fails(["train", "--env", "mr/Reach2R-v0", "--algo", "td3", "--out", str(out), "--force"],
           "already holds a different run", capsys)  # fmt: skip
    assert cli.main([*argv, "--force"]) == 0
    assert not (out / "checkpoints" / "stale_marker.zip").exists()  # cleared completely first
    assert json.loads((out / "state.json").read_text())["status"] == "complete"


def test_damaged_run_files_are_clear_errors(tmp_path, capsys):
    out = tmp_path / "run"
    _train(out, 200)
    good = (out / "model.zip").read_bytes()
    (out / "model.zip").write_bytes(good[: len(good) // 3])
    _fails(["eval", "--run", str(out), "--episodes", "1"], "is not a readable SAC model", capsys)
    (out / "model.zip").write_bytes(good)
    (out / "config.json").write_text("{ not json")
    _fails(["eval", "--run", str(out), "--episodes", "1"], "is not a readable run config", capsys)


def test_render_into_a_missing_folder_creates_it(tmp_path):
    out = tmp_path / "run"
    _train(out, 200)
    gif = tmp_path / "new" / "deeper" / "p.gif"
    assert cli.main(["render", "--run", str(out), "--gif", str(gif)]) == 0
    assert gif.stat().st_size > 1000


def test_ctrl_c_saves_a_consistent_run_that_resumes_to_its_total_steps(tmp_path):
    """A real ``mr-gym train`` interrupted by SIGINT (what Ctrl-C sends) once a checkpoint exists."""
    out = tmp_path / "run"
    total = 1500
    cmd = [sys.executable, "-m", "mr_gym.envs.cli", "train", "--env", "mr/Reach2R-v0", "--algo", "sac",
           "--timesteps", str(total), "--out", str(out), "--eval-episodes", "1", "--curve-points", "5",
           "--curve-episodes", "1", "--no-progress", "--hp", "learning_starts=50", "--hp", "gradient_steps=1",
           "--hp", "batch_size=32"]  # fmt: skip
    p = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    state = out / "state.json"
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:
        if state.exists() and json.loads(state.read_text()).get("checkpoint"):
            break
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 130, err
    assert "interrupted at" in err and "mr-gym train --resume" in err
    saved = json.loads(state.read_text())
    assert saved["status"] == "interrupted" and 0 < saved["timesteps"] < total
    assert (out / "model.zip").exists() and (out / "replay_buffer.pkl").exists()
    steps = saved["checkpoint"]
    assert training.evaluate_run(out, episodes=1, checkpoint=steps)[0]["episodes"] == 1  # checkpoints are usable
    assert cli.main(["train", "--resume", str(out), "--eval-episodes", "1", "--curve-episodes", "1",
                     "--no-progress"]) == 0  # fmt: skip
    done = json.loads(state.read_text())
    assert done["status"] == "complete" and done["timesteps"] == total
    _, model = training.load_run(out)
    assert model.num_timesteps == total and (out / "results.json").exists()
    assert not (out / "replay_buffer.pkl").exists()
    with pytest.raises(training.RunError, match="is complete"):
        training.resume(out)


# --------------------------------------------------------------------------- symbolic edge cases
def test_matrix_exp6_of_a_huge_twist_is_finite():
    T = S.matrix_exp6(S.vec_to_se3(np.array([0, 0, 1, 0, -2, 0]) * 1e160))
    assert np.all(np.isfinite(T)) and S.test_if_se3(T)
    w, theta = S.axis_ang3(np.array([3e200, 0.0, 4e200]))  # the norm is scaled, not overflowed
    assert theta == pytest.approx(5e200) and np.allclose(w, [0.6, 0.0, 0.8])


def test_not_in_se3_is_an_error():
    with pytest.raises(ValueError, match="se3mat is not in se"):
        S.matrix_exp6(np.ones((4, 4)))
    with pytest.raises(ValueError, match="se3mat is not in se"):
        S.se3_to_vec(np.eye(4))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"restarts": -1}, "restarts must be a whole number >= 0"),
        ({"eomg": np.nan}, "eomg must be positive"),
        ({"max_iterations": 0}, "max_iterations must be"),
        ({"ev": -1.0}, "ev must be positive"),
    ],
)
def test_ikin_arguments_are_checked(kwargs, match):
    r = robots.ur5()
    with pytest.raises(ValueError, match=match):
        S.ikin(r.Slist, r.M, r.M, **kwargs)


def _one_link(**kw):
    args = dict(name="one", M=np.eye(4), Slist=np.array([[0, 0, 1, 0, 0, 0]], float).T, Mlist=[np.eye(4)] * 2,
                Glist=[np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 1.0])])  # fmt: skip
    args.update(kw)
    return robots.Robot(**args)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Glist": [np.diag([1.0, 1.0, 5.0, 1.0, 1.0, 1.0])]}, "triangle inequality"),
        ({"name": 123}, "name must be a string"),
        ({"name": "../../etc/evil"}, "name must be a string"),
        ({"name": "a/b"}, "name must be a string"),
        ({"damping": [-1.0]}, "damping must be non-negative"),
    ],
)
def test_robot_data_is_checked_on_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        _one_link(**kwargs)
    assert _one_link().n == 1


# --------------------------------------------------------------------------- a cache that survives anything
CHILD = """
import sys, numpy as np
from mr_gym.symbolic import compile_model, robots
m = compile_model(robots.planar_3r(), progress=False)
print(m.forward_dynamics(np.array([0.1, 0.2, 0.3]), np.zeros(3), np.ones(3)).round(12).tolist(), m.source_path)
"""


def _child(cache, read_only=None, **env):
    """A fresh process compiling (or loading) the 3R arm in ``cache``; with ``read_only`` that folder is
    read-only for it."""
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    environ.update(MR_GYM_CACHE=str(cache), **env)
    cmd = [sys.executable, "-c", CHILD]
    if read_only is not None:
        if os.geteuid() == 0:  # root writes through permission bits: a read-only bind mount, in its own namespace
            script = 'mount --bind "$0" "$0" && mount -o remount,ro,bind "$0" && exec "$@"'
            cmd = ["unshare", "-m", "sh", "-c", script, str(read_only), *cmd]
        else:
            _freeze(read_only)
    return subprocess.run(cmd, cwd="/", capture_output=True, text=True, env=environ, timeout=600)


def test_garbled_numba_cache_files_are_rebuilt_not_fatal(tmp_path):
    good = _child(tmp_path)
    assert good.returncode == 0, good.stderr
    files = list((tmp_path / "__pycache__").glob("*.nbc"))
    assert files
    for f in files:  # what aborted every later process with "LLVM ERROR: invalid e_shentsize"
        f.write_bytes(b"\x7fELF" + os.urandom(200))
    again = _child(tmp_path)
    assert again.returncode == 0, again.stderr
    assert again.stdout.split()[0] == good.stdout.split()[0]
    third = _child(tmp_path)
    assert third.returncode == 0 and third.stdout == again.stdout


def test_generated_files_are_readable_by_others(tmp_path):
    assert _child(tmp_path).returncode == 0
    for f in tmp_path.glob("mr_model_*.py"):
        assert f.stat().st_mode & stat.S_IROTH, oct(f.stat().st_mode)


def _freeze(path: Path):
    for p in [path, *path.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def test_a_read_only_warm_cache_loads_without_writing(tmp_path):
    cache = tmp_path / "shared"
    warm = _child(cache)
    assert warm.returncode == 0, warm.stderr
    before = sorted((p.name, p.stat().st_mtime_ns) for p in cache.rglob("*"))
    probe = _child(tmp_path / "elsewhere", read_only=tmp_path)  # the read-only mechanism itself works here
    if "Operation not permitted" in probe.stderr or "unshare" in probe.stderr:
        pytest.skip(f"cannot make a read-only folder here: {probe.stderr.strip()[:200]}")
    out = _child(cache, read_only=cache)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == warm.stdout.split()[0] and str(cache) in out.stdout
    assert "cannot be used" not in out.stderr
    assert sorted((p.name, p.stat().st_mtime_ns) for p in cache.rglob("*")) == before  # nothing written


def test_an_unusable_cache_path_warns_once_and_falls_back(tmp_path):
    bad = tmp_path / "a_file"
    bad.write_text("not a folder")
    out = _child(bad / "cache", TMPDIR=str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert out.stderr.count("cannot be used") == 1 and "using" in out.stderr
    assert str(tmp_path / f"mr-gym-cache-{os.getuid()}") in out.stdout


# --------------------------------------------------------------------------- packaging that matches the code
def test_without_matplotlib_only_rgb_array_is_advertised_and_check_env_passes(tmp_path):
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import gymnasium as gym\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "env = gym.make('mr_gym:mr/Reach2R-v0')\n"
        "print(env.metadata['render_modes'])\n"
        "check_env(env.unwrapped)\n"
        "check_env(gym.make('mr/Reach2R-v0', render_mode='rgb_array').unwrapped)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "['rgb_array']"


# --------------------------------------------------------------------------- finite by construction
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gravity": [0.0, 0.0, -1e308]}, "gravity has an entry of size 1e\\+308, beyond 1e\\+12"),
        (
            {
                "Mlist": [np.eye(4), np.array([[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])],
                "M": np.array([[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]),
            },
            "M has an entry of size 1e\\+300",
        ),
        ({"Glist": [np.zeros((6, 6))]}, r"M\(q\) is singular.*joint 0 \('joint1'\).*link 'link1'"),
        ({"Glist": [np.diag([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])]}, "singular"),  # a point mass on the joint's axis
        ({"name": "r" * 5000}, "at most 200"),
        ({"joint_names": ["a", "b"]}, "joint_names must be 1 strings"),
        ({"link_names": [""]}, "link_names must be distinct, non-empty"),
    ],
)
def test_a_robot_whose_model_would_not_be_finite_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        _one_link(**kwargs)


def test_a_massless_link_is_fine_where_a_later_link_gives_its_joint_inertia():
    S2 = np.array([[0, 0, 1, 0, 0, 0], [0, 0, 1, 0, -1, 0]], float).T
    T = np.eye(4)
    T[0, 3] = 1.0
    args = dict(name="two", M=T @ T, Slist=S2, Mlist=[np.eye(4), T, T])
    r = robots.Robot(**args, Glist=[np.zeros((6, 6)), np.diag([0.1, 0.1, 0.1, 1, 1, 1.0])])  # link 1 a dummy
    from mr_gym.symbolic.robots.model import mass_matrices

    eig = np.linalg.eigvalsh(mass_matrices(r.Mlist, r.Glist, r.Slist, np.random.default_rng(2).uniform(-3, 3, (40, 2))))
    assert eig[:, 0].min() > 1e-3
    with pytest.raises(ValueError, match=r"joint 1 \('joint2'\) moves almost no mass"):
        robots.Robot(**args, Glist=[np.diag([0.1, 0.1, 0.1, 1, 1, 1.0]), np.zeros((6, 6))])  # the moving tip a dummy
    with pytest.raises(ValueError, match=r"nearly so \(eigenvalues 1e-15 .*joint 1 \(.joint2.\)"):
        robots.Robot(**args, Glist=[np.diag([0.1, 0.1, 0.1, 1, 1, 1.0]), np.diag([1e-15] * 6)])  # a speck at the tip


def test_a_constant_that_is_not_finite_is_never_printed_into_code():
    import symengine as se

    from mr_gym.symbolic.compiler.printer import Printer

    for bad in (se.RealDouble(math.inf), se.RealDouble(-math.inf), se.Integer(10**400)):
        with pytest.raises(ValueError, match="not a finite float"):
            Printer({})(bad * se.Symbol("x"))
    assert Printer({})(se.RealDouble(2.5)) == "2.5"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"restarts": 10**9}, "restarts must be at most 10000"), ({"max_iterations": 10**9}, "max_iterations must be at")],
)
def test_ikin_counts_are_capped(kwargs, match):
    r = robots.ur5()
    with pytest.raises(ValueError, match=match):
        S.ikin(r.Slist, r.M, r.M, **kwargs)


@pytest.mark.parametrize(
    "action", [np.array([0.1 + 1j, 0.0]), np.array(["0.1", "0.2"]), ["0.1", "0.2"], np.array([True, False])]
)
def test_actions_must_be_real_numbers(action):
    env = gym.make("mr/Reach2R-v0")
    env.reset(seed=0)
    q = env.unwrapped.task.physics.q.copy()
    with pytest.raises(ValueError, match="action must be real numbers"):
        env.step(action)
    np.testing.assert_array_equal(env.unwrapped.task.physics.q, q)  # nothing moved
    env.step(np.array([1, 0]))  # whole numbers are real numbers
