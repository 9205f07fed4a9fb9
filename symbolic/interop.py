"""Export a :class:`~mr_gym.symbolic.robots.Robot` to other libraries' models.

:func:`to_pinocchio` builds the same arm as a pinocchio ``Model`` (joint frames
on the screw axes, link inertias at their centres of mass) so that pinocchio's
``crba``, ``rnea``, ``aba`` and ``nonLinearEffects`` can be compared with the
compiled model, as the tests and benchmarks do. pinocchio is optional (the
``bench`` extra).
"""

from __future__ import annotations

import numpy as np

from .robots import Robot

__all__ = ["to_pinocchio"]


def to_pinocchio(robot: Robot):
    """A pinocchio ``Model`` of ``robot`` with one revolute (or prismatic) joint per screw axis.

    Joint ``i``'s frame has link ``i``'s orientation and sits on the joint axis at the
    point ``p = omega x v`` nearest the link frame, where ``(omega, v)`` is the axis in
    the link frame, ``A_i = Ad_{M_{0i}^{-1}} S_i``; the link inertia is placed at ``-p``.
    """
    import pinocchio as pin

    from .rigid_motions import adjoint, trans_inv

    model = pin.Model()
    model.gravity.linear = np.asarray(robot.gravity, dtype=float)
    parent = 0
    prev_joint = np.eye(4)
    for i, M0i in enumerate(robot.link_frames_home):
        A = adjoint(trans_inv(M0i)) @ robot.Slist[:, i]
        w, v = A[:3], A[3:]
        if np.linalg.norm(w) > 0.5:
            p = np.cross(w, v)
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
