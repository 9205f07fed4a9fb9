"""A :class:`~mr_gym.symbolic.robots.Robot` to and from pinocchio's models.

:func:`to_pinocchio` builds the same arm as a pinocchio ``Model`` (joint frames
on the screw axes, link inertias at their centres of mass) so that pinocchio's
``crba``, ``rnea``, ``aba`` and ``nonLinearEffects`` can be compared with the
compiled model, as the tests and benchmarks do; :func:`from_pinocchio` converts
a pinocchio ``Model`` a user already holds. pinocchio is optional (the
``bench`` extra).
"""

from __future__ import annotations

import numpy as np

from ..rigid_motions import adjoint, trans_inv
from .model import Robot, axis_point
from .urdf import relative_frames, safe_name, snap

__all__ = ["from_pinocchio", "to_pinocchio"]


def to_pinocchio(robot: Robot):
    """A pinocchio ``Model`` of ``robot`` with one revolute (or prismatic) joint per screw axis.

    Joint ``i``'s frame has link ``i``'s orientation and sits on the joint axis at the
    point ``p = omega x v`` nearest the link frame, where ``(omega, v)`` is the axis in
    the link frame, ``A_i = Ad_{M_{0i}^{-1}} S_i``; the link inertia is placed at ``-p``.
    """
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = np.asarray(robot.gravity, dtype=float)
    parent = 0
    prev_joint, revolute = np.eye(4), robot.is_revolute
    for i, M0i in enumerate(robot.link_frames_home):
        A = adjoint(trans_inv(M0i)) @ robot.Slist[:, i]
        w, v = A[:3], A[3:]
        if revolute[i]:  # the adjoint turns omega, so the joint stays revolute in the link frame
            p = axis_point(A)
            joint = pin.JointModelRevoluteUnaligned(w)
        else:
            p = np.zeros(3)
            joint = pin.JointModelPrismaticUnaligned(v)
        J0 = M0i.copy()
        J0[:3, 3] = M0i[:3, :3] @ p + M0i[:3, 3]
        rel = trans_inv(prev_joint) @ J0
        placement = pin.SE3(rel[:3, :3], rel[:3, 3])
        jid = model.addJoint(parent, joint, placement, f"joint{i + 1}")
        G = robot.Glist[i]
        model.appendBodyToJoint(jid, pin.Inertia(G[3, 3], -p, G[:3, :3]), pin.SE3.Identity())
        parent, prev_joint = jid, J0
    return model


def from_pinocchio(model, tip_frame: str, name=None, **robot_kwargs) -> Robot:
    """A :class:`Robot` of a pinocchio ``Model`` of a serial arm, its end-effector at frame ``tip_frame``.

    Every joint must have one degree of freedom (revolute or prismatic, any axis); the screw axes are
    the columns of pinocchio's world-frame joint Jacobian at the neutral configuration.
    """
    import pinocchio as pin

    if model.nq != model.nv:
        raise ValueError("every joint must have one configuration variable (no continuous, spherical or free joints)")
    if not model.existFrame(tip_frame):
        raise ValueError(f"no frame {tip_frame!r}; the frames are {[f.name for f in model.frames]}")
    data = model.createData()
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    J = pin.computeJointJacobians(model, data, q0)  # rows: linear (3), angular (3), world frame
    S = snap(np.vstack([J[3:], J[:3]]))
    frames, Glist = [], []
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        oMi = data.oMi[i]
        F = np.eye(4)
        F[:3, :3] = oMi.rotation
        F[:3, 3] = oMi.act(inertia.lever)
        frames.append(snap(F))
        G = np.zeros((6, 6))
        G[:3, :3] = inertia.inertia
        G[3:, 3:] = inertia.mass * np.eye(3)
        Glist.append(G)
    M = snap(data.oMf[model.getFrameId(tip_frame)].homogeneous)
    Mlist = relative_frames(frames, M)
    return Robot(
        name=safe_name(name or model.name or "pinocchio_robot"),
        M=M, Slist=S, Mlist=Mlist, Glist=Glist, gravity=np.array(model.gravity.linear),
        q_limits=np.column_stack([model.lowerPositionLimit, model.upperPositionLimit]),
        qd_limits=np.array(model.velocityLimit), tau_limits=np.array(model.effortLimit), **robot_kwargs,
    )  # fmt: skip
