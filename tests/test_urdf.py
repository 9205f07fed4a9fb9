"""Robots from URDF: every shipped and test description against pinocchio's own model of the same file
(an independent parser and algorithm), the round trip through ``to_urdf``, every error path, envs of any arm."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import mr_gym.symbolic as S
from benchmarks.urdf_arms import ARM_SET, urdf_path
from mr_gym.envs import baselines
from mr_gym.symbolic import compile_model, robots
from mr_gym.symbolic.robots import DESCRIPTIONS
from mr_gym.symbolic.robots.urdf import MAX_JOINTS

# An arm that exercises the converter: a continuous joint, a fixed joint with an offset and a rotation
# into a massless dummy link, a prismatic joint, rotated joint frames (rpy), an axis along no coordinate
# axis, non-diagonal inertias with offset centres of mass, and a side branch (a "finger") to lock.
TEST_URDF = """<?xml version="1.0"?>
<robot name="test arm">
  <link name="world"/>
  <link name="base"><inertial><origin xyz="0 0 0.05"/><mass value="2.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="fix_world" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0.1 0 0.2" rpy="0 0 0.3"/></joint>
  <link name="l1"><inertial><origin xyz="0.02 0.01 0.15" rpy="0.1 0.2 0.3"/><mass value="1.5"/>
    <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.025" iyz="0.0015" izz="0.012"/></inertial></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="3"/></joint>
  <link name="dummy"/>
  <joint name="fix_dummy" type="fixed"><parent link="l1"/><child link="dummy"/><origin xyz="0 0.05 0.3" rpy="1.5707963267948966 0 0"/></joint>
  <link name="l2"><inertial><origin xyz="0.2 0 0.01"/><mass value="1.2"/>
    <inertia ixx="0.004" ixy="0.0005" ixz="0.0" iyy="0.03" iyz="-0.0007" izz="0.031"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="dummy"/><child link="l2"/><origin xyz="0 0 0" rpy="0 0.4 0"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-2.0" upper="2.0" effort="30" velocity="2.5"/>
    <dynamics damping="0.7"/></joint>
  <link name="l3"><inertial><origin xyz="0.0 0.03 0.1"/><mass value="0.8"/>
    <inertia ixx="0.006" ixy="0" ixz="0.0004" iyy="0.006" iyz="0" izz="0.002"/></inertial></link>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0" rpy="0 -1.5707963267948966 0.2"/>
    <axis xyz="0 0 1"/><limit lower="-0.1" upper="0.25" effort="100" velocity="0.5"/></joint>
  <link name="finger"><inertial><origin xyz="0 0 0.02"/><mass value="0.1"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-5"/></inertial></link>
  <joint name="finger_joint" type="prismatic"><parent link="l3"/><child link="finger"/><origin xyz="0 0.02 0.15"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.2"/></joint>
  <link name="l4"><inertial><origin xyz="0.01 0 0.04"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0008"/></inertial></link>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="0 0 0.2" rpy="0.3 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="4"/></joint>
  <link name="tool"/>
  <joint name="tool_fix" type="fixed"><parent link="l4"/><child link="tool"/><origin xyz="0 0 0.1" rpy="0 0 0.5"/></joint>
</robot>
"""


def _pin_model(path_or_xml, lock=()):
    """pinocchio's model of the file: built by its own parser, side joints ``lock`` locked at zero."""
    model = (
        pin.buildModelFromXML(path_or_xml)
        if path_or_xml.lstrip().startswith("<")
        else pin.buildModelFromUrdf(path_or_xml)
    )
    if lock:
        ids = [model.getJointId(name) for name in lock]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return model


def _pin_q(model, q):
    """pinocchio's configuration of our joint angles (a continuous joint is (cos, sin))."""
    out, k = [], 0
    for joint in model.joints[1:]:
        if joint.nq == 2:
            out += [np.cos(q[k]), np.sin(q[k])]
        else:
            out.append(q[k])
        k += 1
    return np.array(out)


CASES = {
    "panda": (
        lambda: robots.panda(),
        str(DESCRIPTIONS / "panda.urdf"),
        ("panda_finger_joint1", "panda_finger_joint2"),
        "panda_hand",
    ),
    "ur10": (lambda: robots.ur10(), str(DESCRIPTIONS / "ur10.urdf"), (), "tool0"),
    "test_arm": (lambda: robots.from_urdf(TEST_URDF, tip_link="tool"), TEST_URDF, ("finger_joint",), "tool"),
}


def _example_robot_data(relative):
    """A URDF of the example-robot-data wheel (``None`` without it)."""
    try:
        return urdf_path(relative)
    except ImportError:
        return None


_XARM7 = _example_robot_data(ARM_SET["xarm7"][0])
if _XARM7:  # rpy="1.5708" (not pi/2) leaves 3.7e-6 entries: data, kept; the model still matches pinocchio
    CASES["xarm7"] = (lambda: robots.from_urdf(_XARM7, tip_link="link7"), _XARM7, (), "link7")


def _rel(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@pytest.mark.parametrize("case", sorted(CASES))
def test_urdf_robots_match_pinocchio(case):
    make, source, lock, tip = CASES[case]
    r = make()
    m = compile_model(r)
    pm = _pin_model(source, lock)
    pd = pm.createData()
    pm.gravity.linear = r.gravity
    assert pm.nv == r.n
    fid = pm.getFrameId(tip)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(np.maximum(r.q_limits[:, 0], -3), np.minimum(r.q_limits[:, 1], 3))
        qd, qdd = rng.normal(size=r.n), rng.normal(size=r.n)
        pq = _pin_q(pm, q)
        tau = pin.rnea(pm, pd, pq, qd, qdd)
        assert _rel(m.inverse_dynamics(q, qd, qdd), tau) < 1e-9
        assert _rel(S.inverse_dynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, r.Glist, r.Slist), tau) < 1e-9
        assert _rel(m.mass_matrix(q), pin.crba(pm, pd, pq)) < 1e-9
        assert _rel(m.gravity_forces(q), pin.computeGeneralizedGravity(pm, pd, pq)) < 1e-9
        assert _rel(m.bias_forces(q, qd), pin.nonLinearEffects(pm, pd, pq, qd)) < 1e-9
        # forward dynamics through pinocchio's M and h: the residual of M qdd + h = tau (the xArm7's M is so
        # ill-conditioned that two correct solves differ by 1e-7 relative; the residual is the fair comparison)
        qdd_ours = m.forward_dynamics(q, qd, tau)
        Mp = pin.crba(pm, pd, pq)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert _rel(Mp @ qdd_ours + pin.nonLinearEffects(pm, pd, pq, qd), tau) < 1e-9
        assert _rel(qdd_ours, pin.aba(pm, pd, pq, qd, tau)) < 1e-5
        pin.framesForwardKinematics(pm, pd, pq)
        T = pd.oMf[fid].homogeneous
        assert _rel(m.fk(q), T) < 1e-9
        pin.computeJointJacobians(pm, pd, pq)
        Jw = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)  # (v at the tip, omega), world axes
        Js = m.jacobian_space(q)
        v_tip = Js[3:] - S.vec_to_so3(T[:3, 3]) @ Js[:3]
        assert _rel(np.vstack([v_tip, Js[:3]]), Jw) < 1e-9


def test_the_test_arm_has_what_its_file_says():
    r = robots.from_urdf(TEST_URDF, tip_link="tool")
    assert r.n == 4 and r.name == "test_arm"  # the finger locked, the fixed joints merged
    np.testing.assert_allclose(r.q_limits, [[-np.pi, np.pi], [-2, 2], [-0.1, 0.25], [-3, 3]])
    np.testing.assert_allclose(r.qd_limits, [3, 2.5, 0.5, 4])
    np.testing.assert_allclose(r.tau_limits, [40, 30, 100, 10])
    np.testing.assert_allclose(r.damping, [0, 0.7, 0, 0])
    assert np.linalg.norm(r.Slist[:3, 2]) == 0  # the prismatic joint
    assert np.isclose(sum(r.masses), 1.5 + 1.2 + 0.8 + 0.1 + 0.4)  # the base is fixed; the finger rides on l3


def test_round_off_in_frames_is_snapped_and_documented():
    r = robots.panda()  # rpy = +-pi/2 leave 6e-17 entries; they are exactly zero now
    small = np.abs(np.concatenate([r.Slist.ravel(), r.Mlist.ravel(), r.M.ravel()]))
    assert not np.any((small > 0) & (small < 1e-10))


def test_to_urdf_round_trips_through_pinocchio_and_back():
    for r in (robots.ur5(), robots.planar_3r(), robots.from_urdf(TEST_URDF, tip_link="tool")):
        xml = robots.to_urdf(r)
        pm = pin.buildModelFromXML(xml)
        pm.gravity.linear = r.gravity
        pd = pm.createData()
        back = robots.from_urdf(xml, gravity=r.gravity)
        rng = np.random.default_rng(0)
        for _ in range(5):
            q, qd, qdd = rng.uniform(-1, 1, r.n), rng.normal(size=r.n), rng.normal(size=r.n)
            ours = S.inverse_dynamics(q, qd, qdd, r.gravity, np.zeros(6), r.Mlist, r.Glist, r.Slist)
            assert _rel(pin.rnea(pm, pd, _pin_q(pm, q), qd, qdd), ours) < 1e-9
            again = S.inverse_dynamics(q, qd, qdd, back.gravity, np.zeros(6), back.Mlist, back.Glist, back.Slist)
            assert _rel(again, ours) < 1e-9
            assert _rel(S.fkin_space(back.M, back.Slist, q), S.fkin_space(r.M, r.Slist, q)) < 1e-9


def test_from_pinocchio_matches_from_urdf():
    pm = _pin_model(str(DESCRIPTIONS / "panda.urdf"), ("panda_finger_joint1", "panda_finger_joint2"))
    a = robots.from_pinocchio(pm, "panda_hand")
    b = robots.from_urdf(DESCRIPTIONS / "panda.urdf", tip_link="panda_hand")
    q, qd, qdd = np.full(7, 0.3), np.full(7, -0.2), np.full(7, 0.1)
    ta = S.inverse_dynamics(q, qd, qdd, a.gravity, np.zeros(6), a.Mlist, a.Glist, a.Slist)
    tb = S.inverse_dynamics(q, qd, qdd, b.gravity, np.zeros(6), b.Mlist, b.Glist, b.Slist)
    assert _rel(ta, tb) < 1e-9
    with pytest.raises(ValueError, match="no frame 'nope'"):
        robots.from_pinocchio(pm, "nope")


def _edit(old, new):
    assert old in TEST_URDF
    return TEST_URDF.replace(old, new)


@pytest.mark.parametrize(
    ("source", "kwargs", "match"),
    [
        (TEST_URDF, {}, "several leaves ['finger', 'tool']; pass tip_link"),
        (TEST_URDF, {"tip_link": "nowhere"}, "tip_link 'nowhere' is not a link"),
        (TEST_URDF, {"base_link": "l2", "tip_link": "l1"}, "tip_link 'l1' is not below base_link 'l2'"),
        (TEST_URDF, {"base_link": "l4", "tip_link": "tool"}, "no revolute, continuous or prismatic joint"),
        (_edit('name="j2" type="revolute"', 'name="j2" type="floating"'), {"tip_link": "tool"}, "is floating"),
        (
            _edit('<axis xyz="1 0 0"/><limit lower="-3"', '<axis xyz="1 0 0"/><mimic joint="j2"/><limit lower="-3"'),
            {"tip_link": "tool"},
            "mimics 'j2'",
        ),
        (
            _edit(
                '<axis xyz="0 0 1"/><limit lower="-0.1" upper="0.25" effort="100" velocity="0.5"/>',
                '<axis xyz="0 0 1"/>',
            ),
            {"tip_link": "tool"},
            "needs <limit",
        ),
        (
            _edit(
                'ixx="0.004" ixy="0.0005" ixz="0.0" iyy="0.03" iyz="-0.0007" izz="0.031"',
                'ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.031"',
            ),
            {"tip_link": "tool"},
            "triangle inequality",
        ),
        ("/no/such/file.urdf", {}, "neither"),
        ("<robot><link name='a'></robot>", {}, "cannot read the URDF"),
    ],
)
def test_from_urdf_errors_are_clear(source, kwargs, match):
    with pytest.raises(ValueError, match=match.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        robots.from_urdf(source, **kwargs)


def test_envs_for_any_arm(tmp_path):
    path = tmp_path / "my_arm.urdf"
    path.write_text(TEST_URDF)
    env = __import__("gymnasium").make("mr/Reach-v0", robot=str(path), robot_kwargs={"tip_link": "tool"})
    obs, _ = env.reset(seed=0)
    task = env.unwrapped.task
    assert task.physics.robot.n == 4 and obs.shape == env.observation_space.shape
    res = baselines.evaluate("mr/Reach-v0", baselines.baseline_for, episodes=5, seed=3, robot="panda")
    assert res["success_rate"] == 1.0
    with pytest.raises(ValueError, match="no URDF file"):
        __import__("gymnasium").make("mr/Reach-v0", robot=str(tmp_path / "missing.urdf"))


# The arms the resolved-rate baseline failed on: Kinova's mid-range home is exactly singular (the arm stretched
# straight up, manipulability 1e-25: resolved rate cannot leave it), TALOS's arm hangs from its shoulder with its
# home at two joint stops, and half its old targets (above the shoulder) needed more torque than its motors have.
HARD_ARMS = ["kinova", "talos_arm"]


@pytest.mark.parametrize("name", HARD_ARMS)
def test_the_baseline_reaches_on_hard_urdf_arms(name):
    path = _example_robot_data(ARM_SET[name][0])
    if path is None:
        pytest.skip("needs the example-robot-data wheel")
    kwargs = {"robot": path, "robot_kwargs": {"tip_link": ARM_SET[name][1]}}
    res = baselines.evaluate("mr/Reach-v0", baselines.baseline_for, episodes=20, seed=100, **kwargs)
    assert res["success_rate"] >= 0.95, res
    # every target is one the arm's motors can hold still, and the hanging arm has no floor below its shoulder
    env = __import__("gymnasium").make("mr/Reach-v0", **kwargs)
    task = env.unwrapped.task
    p = task.physics
    ctrl = baselines.ResolvedRateReacher(env)
    for seed in range(10):
        env.reset(seed=seed)
        goal = ctrl.plan(p.q[0], task.target[0])
        assert goal is not None and not p.outside_limits(goal)
        assert np.linalg.norm(p.model.fk(goal)[:3, 3] - task.target[0]) < 1e-6
        assert np.all(np.abs(p.model.gravity_forces(goal)) <= p.tau_limits)  # and the goal it picks can be held
    assert (task._floor is None) == (name == "talos_arm")


def test_plan_leaves_a_singular_start():
    """From the stretched, singular home (where the tip Jacobian has lost rank), the joint goal is still found."""
    path = _example_robot_data(ARM_SET["kinova"][0])
    if path is None:
        pytest.skip("needs the example-robot-data wheel")
    env = __import__("gymnasium").make("mr/Reach-v0", robot=path, robot_kwargs={"tip_link": "j2s6s200_end_effector"})
    task = env.unwrapped.task
    p = task.physics
    env.reset(seed=0, options={"q": task.home})
    Js = p.model.jacobian_space(task.home)
    assert np.linalg.matrix_rank(Js, tol=1e-9) < 6  # the start is singular
    goal = baselines.ResolvedRateReacher(env).plan(task.home, task.target[0])
    assert goal is not None and np.linalg.norm(p.model.fk(goal)[:3, 3] - task.target[0]) < 1e-6


def test_the_cli_takes_a_urdf_robot(tmp_path):
    from mr_gym.envs import training

    path = tmp_path / "my_arm.urdf"
    path.write_text(TEST_URDF)
    kwargs = training.parse_pairs([f"robot={path}", 'robot_kwargs={tip_link="tool"}'], "--env-kwarg")
    config = training.RunConfig.tuned("mr/Reach-v0", "sac", timesteps=100, env_kwargs=kwargs)
    assert config.env_kwargs == {"robot": str(path), "robot_kwargs": {"tip_link": "tool"}}
    venv = training.make_vec_env(config.env, 1, 0, config.env_kwargs)
    assert venv.observation_space.shape == (3 * 4 + 9,)


# --------------------------------------------------------------------------- every URDF the right robot or refused
_L4 = ('<link name="l4"><inertial><origin xyz="0.01 0 0.04"/><mass value="0.4"/>\n'
       '    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0008"/></inertial></link>')  # fmt: skip
_L2_INERTIA = 'ixx="0.004" ixy="0.0005" ixz="0.0" iyy="0.03" iyz="-0.0007" izz="0.031"'


@pytest.mark.parametrize(
    ("source", "match"),
    [
        (
            _edit(
                '<link name="tool"/>',
                '<link name="tool"/><joint name="back" type="fixed"><parent link="tool"/><child link="world"/></joint>',
            ),
            "form a kinematic loop through link",
        ),
        (
            _edit('<parent link="l3"/><child link="l4"/>', '<parent link="l4"/><child link="l4"/>'),
            r"the joints \['j4'\] form a kinematic loop",
        ),
        (
            _edit('<parent link="l3"/><child link="l4"/>', '<parent link="l2"/><child link="l3"/>'),
            "link 'l3' is the child of two joints, 'j3' and 'j4'",
        ),
        (TEST_URDF[: len(TEST_URDF) // 2], "not well-formed XML"),
        (TEST_URDF[: TEST_URDF.index('<link name="tool"/>')], "not well-formed XML"),  # whole joints, no </robot>
        (_edit('name="j1"', 'name="&foo;"'), "Entity 'foo' not defined"),
        ('<!DOCTYPE robot [<!ENTITY x "j1">]>' + TEST_URDF.split("?>", 1)[1], "entities"),
        (_edit('<link name="dummy"/>', '<link name="dummy"/><link name="dummy"/>'), "two links are named 'dummy'"),
        (_edit('name="j3"', 'name="j2"'), "two joints are named 'j2'"),
        (
            _edit('<parent link="l3"/><child link="l4"/>', '<parent link="nolink"/><child link="l4"/>'),
            "joint 'j4': its parent link 'nolink' is not a link",
        ),
        (
            _edit('<parent link="l3"/><child link="l4"/>', '<parent link="l3"/><child link="nolink"/>'),
            "joint 'j4': its child link 'nolink' is not a link",
        ),
        (_edit('<mass value="1.2"/>', '<mass value="-1"/>'), "link 'l2': mass -1 is negative"),
        (_edit('<mass value="1.2"/>', '<mass value="0"/>'), "link 'l2': mass 0 with a non-zero inertia"),
        (_edit('<origin xyz="0.4 0 0"', '<origin xyz="nan 0 0"'), "joint 'j3': <origin xyz='nan 0 0'> must be 3"),
        (_edit('rpy="0.3 0 0"/>', 'rpy="0.3 inf 0"/>'), "joint 'j4': <origin rpy="),
        (_edit('<axis xyz="1 0 0"/>', '<axis xyz="1 0"/>'), "joint 'j4': <axis xyz='1 0'> must be 3 finite"),
        (_edit('<axis xyz="1 0 0"/>', '<axis xyz="1 0 nan"/>'), "joint 'j4': <axis"),
        (_edit('ixx="0.004"', 'ixx="inf"'), "link 'l2': <inertia ixx='inf'> must be a finite number"),
        (_edit('<origin xyz="0.2 0 0.01"/>', '<origin xyz="0.2 0 -inf"/>'), "link 'l2': <origin xyz="),
        (_edit('lower="-3" upper="3"', 'lower="-3" upper="nan"'), "joint 'j4': <limit upper='nan'>"),
        (_edit('effort="10" velocity="4"', 'effort="1e400" velocity="4"'), "joint 'j4': <limit effort="),
        (_edit('<dynamics damping="0.7"/>', '<dynamics damping="-inf"/>'), "joint 'j2': <dynamics damping="),
        (_edit('<origin xyz="0.4 0 0"', '<origin xyz="1e300 0 0"'), "joint 'j3': .* of size at most 1e\\+12"),
        (_edit('name="j4"', 'name="' + "j" * 5000 + '"'), "needs a name of 1 to 200 characters"),
        (_edit('name="test arm"', 'name="' + "r" * 5000 + '"'), "robot's name is longer than 200"),
        (_edit(_L4, '<link name="l4"/>'), "joint 3 \\('j4'\\) moves almost no mass or inertia; give link 'l4'"),
        ("<robot name='empty'></robot>", "the URDF has no links"),
    ],
)
def test_a_defective_urdf_is_refused_naming_what_is_wrong(source, match):
    with pytest.raises(ValueError, match=match):
        robots.from_urdf(source, tip_link="tool")


def test_a_loop_and_a_truncated_file_are_refused_at_once_from_a_file(tmp_path):
    import time

    looped = tmp_path / "loop.urdf"
    looped.write_text(_edit('<parent link="base"/><child link="l1"/>', '<parent link="tool"/><child link="l1"/>'))
    truncated = tmp_path / "truncated.urdf"
    truncated.write_text(TEST_URDF[: TEST_URDF.index('<link name="l4">')])  # 3 of 4 joints: no shorter chain
    start = time.perf_counter()
    for path, match in ((looped, "kinematic loop"), (truncated, "not well-formed")):
        with pytest.raises(ValueError, match=match):
            robots.from_urdf(path, base_link="world", tip_link="l3")
    assert time.perf_counter() - start < 5


def test_a_massless_dummy_link_is_allowed_where_later_links_give_its_joint_inertia():
    # l2 without mass and inertia: joint j2 still moves l3 and l4, so M stays positive definite
    r = robots.from_urdf(_edit('<mass value="1.2"/>', '<mass value="0"/>').replace(_L2_INERTIA, 'ixx="0" ixy="0" '
                         'ixz="0" iyy="0" iyz="0" izz="0"'), tip_link="tool")  # fmt: skip
    assert not np.any(r.Glist[1])
    from mr_gym.symbolic.robots.model import mass_matrices

    qs = np.random.default_rng(5).uniform(np.maximum(r.q_limits[:, 0], -3), np.minimum(r.q_limits[:, 1], 3), (50, 4))
    eig = np.linalg.eigvalsh(mass_matrices(r.Mlist, r.Glist, r.Slist, qs))
    assert eig[:, 0].min() > 1e-6 * eig[:, -1].max()
    Ms = np.array([S.mass_matrix(q, r.Mlist, r.Glist, r.Slist) for q in qs[:5]])  # the library's M, the same
    np.testing.assert_allclose(mass_matrices(r.Mlist, r.Glist, r.Slist, qs[:5]), Ms, atol=1e-12)


def test_urdf_arms_carry_their_names_a_home_and_log_the_chain(caplog):
    import dataclasses
    import logging

    with caplog.at_level(logging.INFO, logger="mr_gym"):
        r = robots.from_urdf(TEST_URDF, tip_link="tool")
    assert r.joint_names == ("j1", "j2", "j3", "j4") and r.link_names == ("l1", "l2", "l3", "l4")
    assert "'world' -> 'tool'" in caplog.text and "j3 (prismatic)" in caplog.text and "finger_joint" in caplog.text
    np.testing.assert_array_equal(r.home, [0, 0, 0, 0])  # zero is within every range
    shifted = robots.from_urdf(_edit('lower="-0.1" upper="0.25"', 'lower="0.1" upper="0.3"'), tip_link="tool")
    np.testing.assert_allclose(shifted.home, [0, 0, 0.2, 0])  # 0 outside [0.1, 0.3]: mid-range
    assert robots.panda().joint_names[0] == "panda_joint1" and robots.ur5().joint_names[1] == "shoulder_lift_joint"
    assert robots.planar_2r().link_names == ("link1", "link2")
    # names label the robot only: the cache key (the compiled model's file name) does not change with them
    assert dataclasses.replace(r, joint_names=("a", "b", "c", "d")).key() == r.key()
    assert robots.ur5().key() == "afb0c9750785c131"  # as before the names came


def _gripper_arm(joint="jaw_joint", child="moving_jaw"):
    return f"""<robot name="arm_with_jaw">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial></link>
  <link name="hand"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="{child}"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
    </inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="hand"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="{joint}" type="revolute"><parent link="hand"/><child link="{child}"/><origin xyz="0 0.02 0.2"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.8" effort="1" velocity="1"/></joint>
</robot>"""


def test_a_gripper_at_the_only_leaf_is_not_taken_for_an_arm_joint():
    with pytest.raises(ValueError, match=r"through joint 'jaw_joint', a gripper's.*tip_link: 'hand'.*'moving_jaw'"):
        robots.from_urdf(_gripper_arm())
    with pytest.raises(ValueError, match="through joint 'gripper'"):
        robots.from_urdf(_gripper_arm(joint="gripper", child="jaw"))  # the SO-100's names
    assert robots.from_urdf(_gripper_arm(), tip_link="hand").joint_names == ("j1", "j2")
    assert robots.from_urdf(_gripper_arm(), tip_link="moving_jaw").n == 3  # asked for: an arm joint
    assert robots.from_urdf(_gripper_arm(joint="wrist", child="flange")).n == 3  # no gripper's name


def _long_chain(n):
    links = "".join(
        f'<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="1"/><inertia ixx="0.01" '
        'ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        for i in range(1, n + 1)
    )
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="{"0 0 1" if i % 2 else "0 1 0"}"/>'
        '<limit lower="-3" upper="3" effort="10" velocity="2"/></joint>'
        for i in range(1, n + 1)
    )
    return f'<robot name="chain"><link name="l0"/>{links}{joints}</robot>'  # fmt: skip


def test_a_long_chain_is_refused_unless_asked_for():
    assert robots.from_urdf(_long_chain(MAX_JOINTS)).n == MAX_JOINTS
    with pytest.raises(ValueError, match="has 17 moving joints, more than max_joints = 16"):
        robots.from_urdf(_long_chain(17))
    assert robots.from_urdf(_long_chain(30), max_joints=30).n == 30
