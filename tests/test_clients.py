"""Install and clients: what a plain install carries, the wheel, ``make demo``'s install, and one tested line each
for torchrl, skrl and Tianshou (docs/environments.md, "torchrl, skrl, Tianshou").

The client tests skip where the client is not installed (the main ``.venv`` has none of them); ``make test-clients``
runs this file in ``.venv-clients`` (the ``clients`` extra), with ``MR_GYM_REQUIRE_CLIENTS=1`` turning those skips
into failures.
"""

from __future__ import annotations

import importlib
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import mr_gym  # noqa: F401  (registers the ids)
from mr_gym.registry import ALL_IDS, ANY_ARM

ROOT = Path(__file__).resolve().parents[1]
DESCRIPTIONS = ROOT / "symbolic" / "robots" / "descriptions"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _client(module: str):
    """``module`` imported, or the test skipped with the reason (a failure under ``MR_GYM_REQUIRE_CLIENTS=1``)."""
    if os.environ.get("MR_GYM_REQUIRE_CLIENTS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module, reason=f"{module} is not installed here (make test-clients installs it)")


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _name(requirement: str) -> str:
    return re.match(r"[A-Za-z0-9_.-]+", requirement).group(0).lower()


# ---- a plain install ----------------------------------------------------------------------------------------------


def test_yourdfpy_is_a_core_dependency_and_the_urdf_extra_stays():
    """The Panda ids read their arm from a URDF: ``pip install mr-gym`` alone must bring the parser."""
    project = _project()
    assert "yourdfpy" in {_name(r) for r in project["dependencies"]}
    assert "urdf" in project["optional-dependencies"]  # old install lines keep working


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_every_registered_id_makes_and_steps(env_id):
    kwargs = {"robot": "ur5"} if env_id in ANY_ARM else {}
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    env.step(env.action_space.sample())
    env.close()


@pytest.mark.parametrize("env_id", tuple(ANY_ARM))
def test_any_arm_ids_need_a_robot_and_list_the_choices(env_id):
    for make in (lambda: gym.make(env_id), lambda: gym.make_vec(env_id, num_envs=2)):
        with pytest.raises(ValueError, match=r"robot= is required.*'panda'.*'planar_2r'.*'ur5'"):
            make()


# ---- the wheel ----------------------------------------------------------------------------------------------------


def test_wheel_builds_without_warnings_and_ships_every_description_and_licence(tmp_path):
    """setuptools' own backend on a copy of the sources (no network, no build isolation): no warning line, every
    file of ``descriptions/`` in the package, each shipped URDF beside a licence, and the licences in the
    wheel's ``.dist-info/licenses``."""
    pytest.importorskip("setuptools")
    src = tmp_path / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    for name in ("mr_gym", "symbolic", "envs"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    out = subprocess.run(
        [sys.executable, "-W", "always", "-c", "import sys, setuptools.build_meta as b; print(b.build_wheel(sys.argv[1]))",
         str(tmp_path / "dist")],
        cwd=src, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    log = (out.stdout + out.stderr).replace(str(tmp_path), "<tmp>")  # the test's own name holds "warn"
    assert out.returncode == 0, log[-3000:]
    warnings = [line for line in log.splitlines() if "warn" in line.lower()]
    assert not warnings, "\n".join(warnings)
    wheel = tmp_path / "dist" / out.stdout.strip().splitlines()[-1]
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = sorted(p.name for p in DESCRIPTIONS.iterdir() if p.is_file())
    missing = [n for n in shipped if f"mr_gym/symbolic/robots/descriptions/{n}" not in names]
    assert not missing, missing
    for urdf in DESCRIPTIONS.glob("*.urdf"):
        assert list(DESCRIPTIONS.glob(f"LICENSE.{urdf.stem}-*")), f"no licence beside {urdf.name}"
    licences = {n.split(".dist-info/licenses/", 1)[1] for n in names if ".dist-info/licenses/" in n}
    expected = {"LICENSE"} | {f"symbolic/robots/descriptions/{p.name}" for p in DESCRIPTIONS.glob("LICENSE*")}
    assert licences == expected


# ---- make demo ----------------------------------------------------------------------------------------------------


def test_make_demo_installs_the_core_only_and_names_it():
    """``make demo`` has its own install (``.installed-demo``: ``pip install -e .``, no extra, no torch) and its
    message names exactly pyproject's core dependencies."""
    makefile = (ROOT / "Makefile").read_text()
    rule = re.search(r"^\$\(VENV\)/\.installed-demo:.*?\n((?:\t.*\n)+)", makefile, re.M)
    assert rule, "no $(VENV)/.installed-demo rule"
    recipe = rule.group(1)
    assert re.search(r"pip install -q -e \.\s*$", recipe, re.M), recipe
    assert "TORCH" not in recipe and "[" not in recipe.replace("$(", "")
    assert re.search(r"^demo: \$\(VENV\)/\.installed-demo\s*$", makefile, re.M)
    said = re.search(r"core dependencies into \$\(VENV\) \(([^)]*)\)", recipe)
    assert said, recipe
    core = {_name(r) for r in _project()["dependencies"] if ";" not in r}  # tomli: only before Python 3.11
    assert set(said.group(1).replace(" ", "").split(",")) == core


def test_the_demo_imports_nothing_outside_the_core():
    """The demo module, imported in a fresh interpreter, loads no optional dependency."""
    optional = ("torch", "stable_baselines3", "matplotlib", "tensorboard", "pinocchio", "mujoco", "ray")
    code = f"import sys, mr_gym.demo; print(' '.join(m for m in {optional!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == ""


# ---- torchrl, skrl, Tianshou --------------------------------------------------------------------------------------


def test_torchrl_disabled_autoreset_for_box_and_dict_observations():
    """``GymWrapper(gym.make_vec(id, num_envs, autoreset_mode="disabled"))``: torchrl resets the ended sub-envs
    itself (``reset_mask``); a DISABLED env refuses to step an ended sub-env, so a rollout across two time-outs
    that completes shows every reset was made."""
    _client("torch")
    _client("torchrl")
    from torchrl.envs import GymWrapper

    for env_id in ("mr/Reach2R-v0", "mr/GoalReachUR5-v0"):  # a Box and a Dict observation
        env = GymWrapper(gym.make_vec(env_id, num_envs=4, autoreset_mode="disabled"))
        td = env.rollout(450, break_when_any_done=False)
        assert td.batch_size == (4, 450)
        assert (td["next", "done"].sum(dim=1) >= 2).all()  # two 200-step time-outs at least, each reset
        env.close()


def test_torchrl_rejects_next_step_and_takes_same_step_for_box():
    _client("torch")
    _client("torchrl")
    from torchrl.envs import GymWrapper

    with pytest.raises(RuntimeError, match="SAME_STEP or DISABLED"):
        GymWrapper(gym.make_vec("mr/Reach2R-v0", num_envs=2))  # the default NEXT_STEP
    env = GymWrapper(gym.make_vec("mr/Reach2R-v0", num_envs=2, autoreset_mode="same_step"))
    td = env.rollout(250, break_when_any_done=False)
    assert (td["next", "done"].sum(dim=1) >= 1).all()
    env.close()


def test_skrl_wrap_env_detects_the_native_vector_env():
    """``wrap_env(gym.make_vec(id, num_envs, autoreset_mode="same_step"))``: skrl's Gymnasium wrapper, vectorised,
    and its ``render`` through the vector env's ``call("render")``."""
    torch = _client("torch")
    _client("skrl")
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.envs.wrappers.torch.gymnasium_envs import GymnasiumWrapper

    env = wrap_env(gym.make_vec("mr/Reach2R-v0", num_envs=4, autoreset_mode="same_step", render_mode="rgb_array"))
    assert isinstance(env, GymnasiumWrapper) and env.num_envs == 4
    obs, _ = env.reset()
    assert obs.shape == (4, 12)
    ended = torch.zeros(4, 1)
    for _ in range(210):
        obs, reward, terminated, truncated, _ = env.step(torch.rand(4, 2) * 2 - 1)
        ended += terminated | truncated
    assert obs.shape == (4, 12) and reward.shape == (4, 1)
    assert (ended >= 1).all()  # each sub-env ended (a 200-step time-out at the latest) and went on
    frames = env.render()
    assert len(frames) == 4 and frames[0].dtype == np.uint8
    env.close()


def test_tianshou_dummy_vector_env_of_single_envs():
    """Tianshou steps its own vector envs of single envs: ``DummyVectorEnv([lambda: gym.make(id)] * n)``,
    collected by its ``Collector`` (here with uniform random actions)."""
    _client("torch")
    _client("tianshou")
    from tianshou.algorithm.algorithm_base import Policy
    from tianshou.data import Batch, Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv

    envs = DummyVectorEnv([lambda: gym.make("mr/Reach2R-v0") for _ in range(4)])
    envs.seed(0)

    class Uniform(Policy):
        def forward(self, batch, state=None, **kwargs):
            return Batch(act=np.stack([self.action_space.sample() for _ in range(len(batch.obs))]))

    collector = Collector(Uniform(action_space=envs.action_space[0]), envs, VectorReplayBuffer(2000, 4))
    collector.reset()
    stats = collector.collect(n_step=900)
    assert stats.n_collected_steps == 900 and len(collector.buffer) == 900
    assert stats.n_collected_episodes >= 4  # each of the 4 envs timed out at step 200
    envs.close()
