"""The arms the scaling benchmark builds: shipped, from URDF, and synthetic (:data:`ARMS`, by name)."""

from __future__ import annotations

import math

import numpy as np

from mr_gym.symbolic import robots

__all__ = ["ARMS", "arm", "beside_pinocchio", "chain", "xarm7"]


def chain(n: int = 10) -> robots.Robot:
    """A synthetic arm of ``n`` revolute joints, 0.2 m apart along x, axes alternating z and y."""
    S, Mlist, Glist = [], [], []
    for i in range(n):
        w = np.array([0.0, 0.0, 1.0]) if i % 2 == 0 else np.array([0.0, 1.0, 0.0])
        S.append(np.concatenate([w, -np.cross(w, [0.2 * i, 0.0, 0.0])]))
        T = np.eye(4)
        T[0, 3] = 0.1 if i == 0 else 0.2
        Mlist.append(T)
        Glist.append(robots.spatial_inertia([1e-4, 0.004, 0.004], 1.0))
    end = np.eye(4)
    end[0, 3] = 0.1
    M = np.eye(4)
    M[0, 3] = 0.2 * n
    return robots.Robot(name=f"chain{n}", M=M, Slist=np.array(S).T, Mlist=[*Mlist, end], Glist=Glist,
                        q_limits=np.tile([-math.pi, math.pi], (n, 1)), qd_limits=np.full(n, 3.0),
                        tau_limits=np.full(n, 50.0), damping=0.5)  # fmt: skip


def xarm7() -> robots.Robot:
    """The xArm7 from the URDF that the ``example-robot-data`` wheel ships (its ``rpy="1.5708"`` are data)."""
    from .urdf_arms import ARM_SET, urdf_path

    return robots.from_urdf(urdf_path(ARM_SET["xarm7"][0]), tip_link="link7", home=np.zeros(7))


ARMS = {
    "planar_2r": lambda: robots.planar_2r(),
    "planar_3r": lambda: robots.planar_3r(),
    "ur5": robots.ur5,
    "ur10 (URDF)": robots.ur10,
    "panda (URDF)": robots.panda,
    "xarm7 (URDF)": xarm7,
    "chain10 (synthetic)": lambda: chain(10),
}


def arm(name: str) -> robots.Robot:
    return ARMS[name]()


def beside_pinocchio(name: str, seed: int = 0):
    """A shipped arm (``robots.ROBOTS[name]``), its compiled model, pinocchio's model of it (``to_pinocchio``) and
    data, and a random state ``q, qd, qdd`` (``q`` uniform in +-pi): what a benchmark times side by side."""
    from mr_gym.symbolic import compile_model
    from mr_gym.symbolic.robots import to_pinocchio

    r = robots.ROBOTS[name]()
    pm = to_pinocchio(r)
    rng = np.random.default_rng(seed)
    state = rng.uniform(-np.pi, np.pi, r.n), rng.normal(size=r.n), rng.normal(size=r.n)
    return r, compile_model(r, progress=False), pm, pm.createData(), state, rng
