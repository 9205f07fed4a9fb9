"""Shared fixtures and hypothesis strategies.

Oracles: the Modern Robotics library (``modern_robotics``), pinocchio (``pin``)
and SciPy's rotations; where the library is wrong (``MatrixLog3/6`` at and near
pi) tests check the mathematics instead and say so.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

settings.register_profile(
    "default",
    max_examples=int(os.environ.get("MR_GYM_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("default")

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
vec3 = st.lists(finite, min_size=3, max_size=3).map(np.array)
vec6 = st.lists(finite, min_size=6, max_size=6).map(np.array)
unit_quat = (
    st.lists(st.floats(-1, 1), min_size=4, max_size=4)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(lambda v: np.array(v) / np.linalg.norm(v))
)
#: Rotations from SciPy (an oracle independent of both libraries).
rotations = unit_quat.map(lambda q: Rotation.from_quat(q).as_matrix())


@st.composite
def transforms(draw):
    T = np.eye(4)
    T[:3, :3] = draw(rotations)
    T[:3, 3] = draw(vec3)
    return T


def rk4(f, x, h, steps):
    """A plain NumPy classical Runge-Kutta integration of ``x' = f(x)``: the tests' reference integrator."""
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def joint_angles(n):
    """Joint vectors; angles in (0, 1e-6) are snapped to 0 because the library's
    MatrixExp6 treats them as no rotation at all (its NearZero), which we do not."""
    angle = st.floats(-np.pi, np.pi).map(lambda x: 0.0 if abs(x) < 1e-6 else x)
    return st.lists(angle, min_size=n, max_size=n).map(np.array)


@pytest.fixture(scope="session")
def ur5():
    from mr_gym.symbolic import robots

    return robots.ur5()


@pytest.fixture(scope="session")
def ur5_model(ur5):
    from mr_gym.symbolic import compile_model

    return compile_model(ur5)


ROBOT_FACTORIES = {
    "planar_2r": lambda r: r.planar_2r(),
    "planar_2r_point": lambda r: r.planar_2r(point_mass=True),
    "planar_3r": lambda r: r.planar_3r(),
    "ur5": lambda r: r.ur5(),
}


@pytest.fixture(scope="session", params=sorted(ROBOT_FACTORIES))
def robot_and_model(request):
    from mr_gym.symbolic import compile_model, robots

    robot = ROBOT_FACTORIES[request.param](robots)
    return robot, compile_model(robot)
