"""Inverse kinematics of the UR family in closed form (ch 6.1): every solution of a pose, its singular branches.

:func:`ur_family_parameters` finds an arm's geometry once (the directions and points of its screw axes); the
branches are evaluated in one numba kernel (:mod:`~mr_gym.symbolic.ik.closed_form_kernel`, imported with numba
at the first solve). The equations are derived in notebook 06, where SymPy checks each on the UR5.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .._backend import NUMPY
from ..rigid_motions import ROTATION_TOL, checked_transform, trans_inv
from ..robots.model import axis_point
from .poses import checked_transforms, memo

__all__ = ["ClosedFormIK", "analytic_ik", "ur_family_parameters"]


@functools.cache
def _kernel():
    """The closed-form kernel (:mod:`~mr_gym.symbolic.ik.closed_form_kernel`), imported with numba at first use."""
    from . import closed_form_kernel

    return closed_form_kernel


@dataclass
class ClosedFormIK:
    """Every solution of a pose in closed form: ``solutions`` ``(k, 6)`` (angles in ``(-pi, pi]``; ``k`` up
    to 8, 0 when the pose is out of reach), the singular configurations met (``"shoulder"``, ``"elbow"``,
    ``"wrist"``: there a branch pair merges into one, or at the wrist ``theta_6`` is free and 0 is returned
    for it) and why a pose has none (``reason``)."""

    solutions: np.ndarray
    singular: tuple = ()
    reason: str = ""

    def __len__(self):
        return len(self.solutions)


def ur_family_parameters(Slist, M, tol: float = 1e-9) -> dict:
    """The geometry that makes an arm's IK closed-form the way the UR arms' is: six revolute joints, axis 1
    perpendicular to axes 2, 3, 4, which are parallel; axis 5 perpendicular to them; axis 6 parallel to
    them and meeting axis 5. A ``ValueError`` says which condition an arm breaks."""
    S = NUMPY.mat(Slist, (6, None), "Slist")
    M = checked_transform(NUMPY, M, "M")
    if S.shape[1] != 6:
        raise ValueError(f"no closed form known here: the UR family has 6 joints, this arm {S.shape[1]}")
    axes = [(S[:3, j], axis_point(S[:, j])) for j in range(6)]
    for j, (w, _) in enumerate(axes):
        if abs(np.linalg.norm(w) - 1) > tol:
            raise ValueError(f"no closed form known here: joint {j + 1} is not revolute (the UR family's are)")
    (w1, q1), (u0, q2), (w3, q3), (w4, q4), (w5, q5), (w6, q6) = axes
    if np.linalg.norm(np.cross(u0, w3)) > tol or np.linalg.norm(np.cross(u0, w4)) > tol:
        raise ValueError("no closed form known here: axes 2, 3 and 4 are not parallel")
    if abs(w1 @ u0) > tol or abs(w5 @ u0) > tol:
        raise ValueError("no closed form known here: axes 1 and 5 are not perpendicular to axes 2-4")
    if np.linalg.norm(np.cross(u0, w6)) > tol:
        raise ValueError("no closed form known here: axis 6 is not parallel to axes 2-4")
    # where axes 5 and 6 meet: q5 + s w5 = q6 + t w6 (they are perpendicular)
    A = np.column_stack([w5, -w6])
    st, *_ = np.linalg.lstsq(A, q6 - q5, rcond=None)
    p5, p6 = q5 + st[0] * w5, q6 + st[1] * w6
    if np.linalg.norm(p5 - p6) > 1e-7:
        raise ValueError(f"no closed form known here: axes 5 and 6 do not meet ({np.linalg.norm(p5 - p6):.3g} apart)")
    p56 = 0.5 * (p5 + p6)
    A2, B2 = q3 - q2 - ((q3 - q2) @ u0) * u0, q4 - q3 - ((q4 - q3) @ u0) * u0  # the planar links, normal to u
    ref = np.cross(u0, w1)
    return {"w1": w1, "q1": q1, "u0": u0, "q2": q2, "q3": q3, "q4": q4, "w5": w5, "w6": w6,
            "s6": float(np.sign(w6 @ u0)), "p56": p56, "A2": A2, "B2": B2, "ref": ref / np.linalg.norm(ref),
            "la": float(np.linalg.norm(A2)), "lb": float(np.linalg.norm(B2)),
            "phi_home": math.atan2(u0 @ np.cross(A2, B2), A2 @ B2), "w": float(u0 @ (p56 - q1)),
            "S": S, "M": M}  # fmt: skip


#: (Slist, M) -> the closed-form kernel's arguments (an arm's geometry is found once)
_UR_ARMS: dict = {}


def _ur_arm(Slist, M):
    def build():
        g = ur_family_parameters(Slist, M)
        geometry = np.ascontiguousarray([g[k] for k in _kernel().GEOMETRY_ROWS], dtype=float)
        return (np.ascontiguousarray(g["S"]), np.ascontiguousarray(g["M"]), trans_inv(g["M"]), geometry, g["w"],
                g["s6"], g["la"], g["lb"], g["phi_home"])  # fmt: skip

    return memo(_UR_ARMS, (Slist, M), build)


def analytic_ik(robot, T, *, tol: float = 1e-9) -> ClosedFormIK:
    """All inverse-kinematics solutions of a UR-type arm (three parallel axes) in closed form (ch 6.1, the
    approach of the 6R PUMA extended to the UR geometry by Paden-Kahan subproblems), for ``robot`` (a
    :class:`~mr_gym.symbolic.robots.Robot`, or anything with ``Slist`` and ``M``) and a pose ``T``.

    With ``u`` the direction of axes 2-4 and ``P`` the point where axes 5 and 6 meet (it moves with joints
    1-4 only): (1) joints 2-5 keep ``P``'s distance along ``u`` from axis 1, one equation
    ``a cos(theta_1) + b sin(theta_1) = w`` with two roots (shoulder left / right); (2) ``u`` makes the angle
    ``theta_5`` with axis 6, two roots (wrist flip); (3) ``theta_6`` rotates ``u`` seen from the tool into
    place (subproblem 1); (4) what is left is a planar 3R arm about ``u``: the law of cosines gives
    ``theta_3`` (elbow up / down), subproblem 1 ``theta_2``, and ``theta_4 = theta_234 - theta_2 - theta_3``.
    Every candidate is checked by the forward kinematics (within 1e-8) before it is returned.
    An arm of another geometry is a ``ValueError`` saying why (:func:`ur_family_parameters`).
    """
    arm, ck = _ur_arm(robot.Slist, robot.M), _kernel()
    solutions, flags, defects = np.empty((8, 6)), np.zeros(5, np.bool_), np.empty(4)
    Ta = np.asarray(T, dtype=float) if not (isinstance(T, np.ndarray) and T.dtype == np.float64) else T
    k = -1
    if Ta.shape == (4, 4):  # the common case checked in the kernel; a pose to check or project goes the long way
        k = ck.ur_closed_form_checked(*arm, np.ascontiguousarray(Ta), tol, ROTATION_TOL, defects, solutions, flags)
    if k < 0:
        Tc = checked_transforms(T, "T")
        if Tc.shape[0] != 1:
            raise ValueError(f"T must be one pose of shape (4, 4); got {np.shape(T)}")
        k = ck.ur_closed_form(*arm, Tc[0], tol, solutions, flags)
    singular = tuple(
        name for name, f in (("elbow", ck.ELBOW), ("shoulder", ck.SHOULDER), ("wrist", ck.WRIST)) if flags[f]
    )
    reasons = [text for f, text in ((ck.BEYOND_THE_LINKS, "out of reach: the wrist point is beyond the arm's two links"),
                                    (ck.FAR_FROM_AXIS_1, "out of reach: the wrist point is too near axis 1")) if flags[f]]  # fmt: skip
    reason = "" if k else (" ; ".join(reasons) or "out of reach")
    return ClosedFormIK(solutions[:k].copy(), singular, reason)
