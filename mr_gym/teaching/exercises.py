"""Exercises that check themselves: ``check_exercise_C_K(answer)`` for exercise K of the notebook of
chapter C says right, or wrong and why, without showing the solution.

Each checker works the answer out itself from the library (the worked solution, kept out of the
notebook a student gets: ``make handout`` strips the notebooks' worked-solution cells) and compares.
``None`` (the handout's placeholder) is "no answer yet", never an error; an answer of the wrong kind says
what kind is expected. A checker returns a :class:`Verdict` (``bool(v)`` is whether it is right) and
shows it in the notebook.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mr_gym import symbolic as S
from mr_gym.symbolic import robots

__all__ = [
    "Verdict",
    "check_exercise_2_1",
    "check_exercise_2_2",
    "check_exercise_3_1",
    "check_exercise_3_2",
    "check_exercise_4_1",
    "check_exercise_5_1",
    "check_exercise_6_1",
    "check_exercise_8_1",
    "check_exercise_9_1",
    "check_exercise_10_1",
    "check_exercise_10_2",
    "check_exercise_11_1",
    "check_exercise_11_2",
    "check_exercise_12_1",
    "mystery_payload_data",
]


@dataclass(frozen=True)
class Verdict:
    """Whether an answer is right, and what to say about it."""

    exercise: str
    right: bool
    message: str

    def __bool__(self) -> bool:
        return self.right

    def __str__(self) -> str:
        mark = "right" if self.right else "not yet"
        return f"Exercise {self.exercise}: {mark} — {self.message}"

    def _repr_markdown_(self) -> str:
        mark = "✅ **right**" if self.right else "❌ **not yet**"
        return f"Exercise {self.exercise}: {mark} — {self.message}"

    __repr__ = __str__


def _no_answer(exercise: str, what: str) -> Verdict:
    return Verdict(exercise, False, f"no answer yet: set it to {what} and run the cell again.")


def _array(answer, shape, exercise: str, what: str):
    """``answer`` as a float array of ``shape``, or a Verdict: "no answer yet" for ``None``, else what was
    expected."""
    if answer is None:
        return _no_answer(exercise, what)
    try:
        a = np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return Verdict(exercise, False, f"expected {what} (numbers); got {type(answer).__name__}.")
    if a.shape != shape:
        return Verdict(exercise, False, f"expected {what} of shape {shape}; got shape {a.shape}.")
    if not np.all(np.isfinite(a)):
        return Verdict(exercise, False, "the answer has NaN or infinite entries.")
    return a


def _count(answer, exercise: str, what: str):
    """``answer`` as an int, or a Verdict: "no answer yet" for ``None``, what was expected for another kind."""
    if answer is None:
        return _no_answer(exercise, what)
    if isinstance(answer, bool) or not isinstance(answer, int | np.integer):
        return Verdict(exercise, False, f"expected {what} as a whole number; got {answer!r}.")
    return int(answer)


# --------------------------------------------------------------------------- chapter 2
def _freedoms(ex: str, answer, right: int, because: str, hints: dict, otherwise: str) -> Verdict:
    """A count of degrees of freedom against Grübler's ``right``; ``hints``: wrong count -> what it suggests."""
    n = _count(answer, ex, "a number of freedoms")
    if isinstance(n, Verdict):
        return n
    if n == right:
        return Verdict(ex, True, because)
    return Verdict(ex, False, hints.get(n, otherwise))


def check_exercise_2_1(answer) -> Verdict:
    """Ch 2, exercise 1: the planar 3-RRR parallel manipulator's degrees of freedom (Grübler, eq 2.4)."""
    hints = {
        S.grubler(N=7, J=9, f=1, m=3): "count the links again: the ground is a link too.",
        S.grubler(N=8, J=6, f=1, m=3): "each leg has three R joints (RRR): 9 joints in all.",
        S.grubler(N=5, J=9, f=1, m=3): "each RRR leg has two moving links of its own, besides ground and platform.",
    }
    return _freedoms("2.1", answer, S.grubler(N=8, J=9, f=1, m=3),
                     "the platform can translate in x and y and turn: 3 freedoms.", hints,
                     "Grübler's formula: dof = m (N - 1 - J) + sum f_i with m = 3 (planar).")  # fmt: skip


def check_exercise_2_2(answer) -> Verdict:
    """Ch 2, exercise 2: a planar five-bar with one joint welded (two links merge)."""
    hints = {S.MECHANISMS["planar 5R"].dof: "that is the five-bar before welding: a weld removes a joint and a link."}
    return _freedoms("2.2", answer, S.grubler(N=4, J=4, f=1, m=3),
                     "welding merges two links: N = 4, J = 4, a four-bar with 1 freedom.", hints,
                     "a welded joint merges the two links it joined: count N and J again.")  # fmt: skip


# --------------------------------------------------------------------------- chapter 3
def check_exercise_3_1(Vs, Vb=None) -> Verdict:
    """Ch 3, exercise 1: the twist of a spin at 2 rad/s about the vertical axis through (0, 1, 0), in the
    space frame (screw axis, eq 3.70) and in the frame translated by (1, 0, 0) (``Ad``, eq 3.83)."""
    ex = "3.1"
    a = _array(Vs, (6,), ex, "the twist V_s = (omega, v)")
    if isinstance(a, Verdict):
        return a
    right = 2 * S.screw_to_axis([0, 1, 0], [0, 0, 1], 0)
    if not np.allclose(a, right, atol=1e-9):
        if np.allclose(a[:3], right[:3]) and np.allclose(a[3:], -right[3:]):
            return Verdict(ex, False, "omega is right; v = -omega x q (the sign: the axis passes through q).")
        if np.allclose(a[:3], right[:3] / 2):
            return Verdict(ex, False, "the twist is the screw axis times the speed, 2 rad/s.")
        return Verdict(ex, False, "V_s = (omega, -omega x q + h omega) with omega = 2 z-hat, q = (0, 1, 0), h = 0.")
    if Vb is None:
        return Verdict(ex, True, "V_s is right; now V_b in the frame translated by (1, 0, 0).")
    b = _array(Vb, (6,), ex, "a twist (omega, v)")
    if isinstance(b, Verdict):
        return b
    T = np.eye(4)
    T[:3, 3] = [1, 0, 0]
    if np.allclose(b, S.transform_twist(S.trans_inv(T), right), atol=1e-9):
        return Verdict(ex, True, "both twists are right: V_b = [Ad_{T^-1}] V_s.")
    if np.allclose(b, S.transform_twist(T, right), atol=1e-9):
        return Verdict(ex, False, "V_s is right; for V_b use Ad of T_bs = T^-1, not of T.")
    return Verdict(ex, False, "V_s is right; V_b = [Ad_{T_bs}] V_s with T_bs = T^-1.")


def check_exercise_3_2(answer) -> Verdict:
    """Ch 3, exercise 2: ``omega theta`` of ``log(e^{[z] 3 pi / 2})``: the logarithm picks theta <= pi
    (the sheet's eq 0.1)."""
    ex = "3.2"
    a = _array(answer, (3,), ex, "omega * theta (a 3-vector)")
    if isinstance(a, Verdict):
        return a
    right = S.so3_to_vec(S.matrix_log3(S.matrix_exp3(S.vec_to_so3([0, 0, 3 * np.pi / 2]))))
    if np.allclose(a, right, atol=1e-9):
        return Verdict(ex, True, "a 3 pi / 2 turn about z is a pi / 2 turn about -z, and log gives theta <= pi.")
    if np.allclose(a, [0, 0, 3 * np.pi / 2]):
        return Verdict(ex, False, "that is the exponent you started from; log returns theta in [0, pi].")
    return Verdict(ex, False, "the same rotation can be written with theta <= pi: which axis and angle?")


# --------------------------------------------------------------------------- chapter 4
def check_exercise_4_1(answer) -> Verdict:
    """Ch 4, exercise 1: the planar 3R arm's screw axes (links 1, 0.8, 0.6), columns (6, 3) (eq 4.14)."""
    ex = "4.1"
    a = _array(answer, (6, 3), ex, "the screw axes as the columns of a (6, 3) array")
    if isinstance(a, Verdict):
        return a
    right = robots.planar_3r().Slist
    if np.allclose(a, right, atol=1e-9):
        return Verdict(ex, True, "each joint at (x_i, 0, 0) about z: S_i = (0, 0, 1, 0, -x_i, 0).")
    if np.allclose(a, -right, atol=1e-9) or np.allclose(a[3:], -right[3:]):
        return Verdict(ex, False, "check the sign of v: v = -omega x q.")
    return Verdict(ex, False, "joint i sits where links 1..i-1 end, on the x axis, and turns about z.")


# --------------------------------------------------------------------------- chapter 5
def check_exercise_5_1(rank, parallel_joints=None) -> Verdict:
    """Ch 5, exercise 1: the rank of the UR5's space Jacobian at theta_5 = 0 (the wrist singularity), and
    which two joints' axes are then parallel (1-based)."""
    ex = "5.1"
    r = _count(rank, ex, "the rank of J_s at theta_5 = 0")
    if isinstance(r, Verdict):
        return r
    ur5 = robots.ur5()
    right = S.jacobian_rank(S.jacobian_space(ur5.Slist, np.array([0.3, -0.7, 0.9, 0.2, 0.0, 0.4])))
    if r != right:
        if r == 6:
            return Verdict(ex, False, "at theta_5 = 0 two joint axes line up: the columns are no longer independent.")
        return Verdict(ex, False, "one pair of columns becomes dependent, no more: the rank drops by one.")
    if parallel_joints is None:
        return Verdict(ex, True, "rank 5; which two joints' axes are parallel there?")
    try:
        pair = sorted(int(j) for j in parallel_joints)
    except (TypeError, ValueError):
        return Verdict(ex, False, f"expected two joint numbers, e.g. (1, 2); got {parallel_joints!r}.")
    if pair == [4, 6]:
        return Verdict(ex, True, "rank 5: joints 4 and 6 turn about parallel axes, so the wrist loses a freedom.")
    return Verdict(ex, False, "the rank is right; compare the omega parts of the columns at theta_5 = 0.")


# --------------------------------------------------------------------------- chapter 6
def check_exercise_6_1(answer) -> Verdict:
    """Ch 6, exercise 1: joint angles of the planar 3R arm (links 1, 0.8, 0.6) putting its tip at
    (1.2, 0.6) with orientation 0.4: one solution (3,) or both (2, 3)."""
    ex = "6.1"
    if answer is None:
        return _no_answer(ex, "the joint angles, (3,) or both branches (2, 3)")
    try:
        a = np.atleast_2d(np.asarray(answer, dtype=float))
    except (TypeError, ValueError):
        return Verdict(ex, False, f"expected joint angles (numbers); got {type(answer).__name__}.")
    if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
        return Verdict(ex, False, f"expected shape (3,) or (k, 3) of finite angles; got {np.shape(answer)}.")
    r3 = robots.planar_3r()
    target = S.fkin_space(r3.M, r3.Slist, S.ik_planar_3r(1.2, 0.6, 0.4, 1.0, 0.8, 0.6)[0])
    for th in a:
        T = S.fkin_space(r3.M, r3.Slist, th)
        if np.abs(T - target).max() > 1e-6:
            tip, phi = T[:2, 3], float(np.arctan2(T[1, 0], T[0, 0]))
            return Verdict(ex, False, f"{np.round(th, 4)} puts the tip at {np.round(tip, 4)}, orientation {phi:.4f}.")
    branches = {tuple(np.round(S.wrap_angles(th), 6)) for th in a}
    if len(branches) == 2:
        return Verdict(ex, True, "both branches (elbow up and down) reach the pose.")
    return Verdict(ex, True, "this reaches the pose; the other elbow does too (law of cosines: two roots).")


# --------------------------------------------------------------------------- chapter 8
def check_exercise_8_1(tau2) -> Verdict:
    """Ch 8, exercise 1: the point-mass 2R arm's second joint torque from the Lagrangian (eq 8.1), a SymPy
    expression in the derivation's symbols ``d.q``, ``d.qd``, ``d.qdd`` (and the arm's numbers)."""
    ex = "8.1"
    if tau2 is None:
        return _no_answer(ex, "tau_2, a SymPy expression in d.q, d.qd, d.qdd")
    import sympy as sp

    d = S.derive(robots.planar_2r(point_mass=True))
    try:
        expr = sp.sympify(tau2)
    except (sp.SympifyError, TypeError):
        return Verdict(ex, False, f"expected a SymPy expression; got {type(tau2).__name__}.")
    names = {str(s) for s in (*d.q, *d.qd, *d.qdd)}
    stray = sorted(str(s) for s in expr.free_symbols if str(s) not in names)
    if stray:
        return Verdict(ex, False, f"the torque depends on {stray}: write it in d.q, d.qd and d.qdd only.")
    by_name = {str(s): s for s in (*d.q, *d.qd, *d.qdd)}
    expr = expr.subs({s: by_name[str(s)] for s in expr.free_symbols})
    right = d.euler_lagrange[1]
    if S.identically_zero(expr - right):
        return Verdict(ex, True, "d/dt dL/d(theta2') - dL/d(theta2) is the second joint's torque.")
    if S.identically_zero(expr + right):
        return Verdict(ex, False, "the sign: tau = d/dt (dL/d qdot) - dL/dq.")
    gravity_free = right.subs({sp.Symbol("g"): 0}) if sp.Symbol("g") in right.free_symbols else None
    if gravity_free is not None and S.identically_zero(expr - gravity_free):
        return Verdict(ex, False, "the potential energy's term is missing (gravity).")
    return Verdict(ex, False, "differentiate dL/d(theta2') in time through theta1, theta2 and their rates.")


# --------------------------------------------------------------------------- chapter 9
def check_exercise_9_1(model_based, random) -> Verdict:
    """Ch 9, exercise 1: ``evaluate`` results (dicts) of the computed-torque tracker and of a random policy
    on ``mr/TorqueTrackUR5-v0``."""
    ex = "9.1"
    if model_based is None or random is None:
        return _no_answer(ex, "the two results of evaluate(...)")
    for name, r in (("model_based", model_based), ("random", random)):
        if not isinstance(r, dict) or "success_rate" not in r:
            return Verdict(ex, False, f"{name} must be what evaluate(...) returns (a dict with success_rate).")
        if r.get("env", "mr/TorqueTrackUR5-v0") != "mr/TorqueTrackUR5-v0":
            return Verdict(ex, False, f"{name} was evaluated on {r['env']}, not mr/TorqueTrackUR5-v0.")
    good, bad = model_based["success_rate"], random["success_rate"]
    if good == 1.0 and bad == 0.0:
        return Verdict(ex, True, "the computed-torque law tracks every episode; random torques none.")
    if good < 1.0:
        return Verdict(ex, False, f"the tracker succeeded {good:.0%}: use baseline_for, the env's own model-based law.")
    return Verdict(ex, False, f"a random policy succeeding {bad:.0%} is suspicious: was it RandomPolicy?")


# --------------------------------------------------------------------------- chapter 10
def check_exercise_10_1(joint) -> Verdict:
    """Your own robot, exercise 1: the UR10's joint (1-based) parallel to joint 2 with the largest offset."""
    ex = "10.1"
    j = _count(joint, ex, "a joint number (1-based)")
    if isinstance(j, Verdict):
        return j
    ur10 = robots.ur10()
    w2 = ur10.Slist[:3, 1]
    parallel = [i for i in range(6) if abs(abs(ur10.Slist[:3, i] @ w2) - 1) < 1e-9]
    right = 1 + max(parallel, key=lambda i: np.linalg.norm(ur10.Slist[3:, i]))
    if j == right:
        return Verdict(ex, True, f"joint {right}: its offset |v| is the upper arm plus the forearm.")
    if j - 1 not in parallel:
        return Verdict(ex, False, f"joint {j}'s axis is not parallel to joint 2's: compare the omega parts.")
    return Verdict(ex, False, "parallel, yes; now the largest |v| (the axis' distance from the base's).")


def check_exercise_10_2(wraps) -> Verdict:
    """Your own robot, exercise 2: does the environment wrap a continuous joint's angle (True) or stop it at
    a limit (False)?"""
    ex = "10.2"
    if wraps is None:
        return _no_answer(ex, "True or False")
    if not isinstance(wraps, bool | np.bool_):
        return Verdict(ex, False, f"expected True or False; got {wraps!r}.")
    if wraps:
        return Verdict(ex, True, "a continuous joint has a full turn of range: its angle is wrapped into [-pi, pi).")
    return Verdict(ex, False, "look at the env's joint limits: a continuous joint has none to stop at.")


# --------------------------------------------------------------------------- identification (notebook 11)
#: the mystery tool's mass (kg) and where its centre of mass sits in the tool frame (m): exercise 11.2
_MYSTERY = (1.15, (0.0, 0.0, 0.03))


def mystery_payload_data(rate: float = 100.0, seed: int = 3):
    """Exercise 11.2's measurements: ``(t, q, tau)`` of a UR5 carrying a tool of unknown mass along an excitation
    trajectory (one period at ``rate`` Hz), positions with 1e-5 rad and motor torques (the joints' viscous
    friction included) with 1 % Gaussian noise."""
    ur5 = robots.ur5()
    model = S.compile_model(ur5, progress=False)
    traj = S.excitation_trajectory(model, candidates=3, seed=seed)
    t, q, qd, qdd = traj.sample(rate)
    mass, com = _MYSTERY
    T = np.asarray(ur5.Mlist[ur5.n], dtype=float)
    pi = S.inertial_parameters(ur5)
    pi[-10:] += S.point_mass_parameters(mass, T[:3, :3] @ np.asarray(com) + T[:3, 3])
    tau = model.inverse_dynamics(q, qd, qdd, params=pi) + ur5.damping * qd  # motor torques: friction too
    rng = np.random.default_rng(seed)
    return t, q + 1e-5 * rng.normal(size=q.shape), tau + 0.01 * tau.std(axis=0) * rng.normal(size=tau.shape)


def check_exercise_11_1(count) -> Verdict:
    """Identification, exercise 1: the planar 3R arm's number of base parameters."""
    ex = "11.1"
    c = _count(count, ex, "a number of base parameters")
    if isinstance(c, Verdict):
        return c
    right = S.base_parameters(robots.planar_3r()).count
    if c == right:
        return Verdict(ex, True, f"{right}: each link contributes three combinations the torques can see.")
    if c == 30:
        return Verdict(ex, False, "30 is every parameter; a planar arm's torques cannot see most of them.")
    if c == 12:
        return Verdict(ex, False, "m, m c_x, m c_y and I_zz a link is 12, but some combine with the next link's.")
    return Verdict(ex, False, "stack the regressors of many states and count their independent columns.")


def check_exercise_11_2(mass) -> Verdict:
    """Identification, exercise 2: the mystery tool's mass in kg (within 3 %)."""
    ex = "11.2"
    if mass is None:
        return _no_answer(ex, "a mass in kg")
    m = _array(mass, (), ex, "a mass in kg")
    if isinstance(m, Verdict):
        return m
    right = _MYSTERY[0]
    if abs(float(m) / right - 1) <= 0.03:
        return Verdict(ex, True, f"{float(m):.2f} kg; the tool weighs {right} kg.")
    if float(m) <= 0:
        return Verdict(ex, False, "a mass is positive: compare the measured torques with the arm's own model.")
    return Verdict(ex, False, "not within 3 %: filter the positions first (differentiate), then identify_payload.")


def check_exercise_12_1(rate) -> Verdict:
    """Derivatives and control, exercise 1: how fast the book's point-mass 2R arm (``L1 = L2 = 1`` m, ``m1 = m2 = 1``
    kg, ``g = 9.81``) falls from upright: the largest eigenvalue of its linearization's ``A`` there, in 1/s (within
    1 %)."""
    ex = "12.1"
    if rate is None:
        return _no_answer(ex, "a rate in 1/s")
    x = _array(rate, (), ex, "a rate in 1/s")
    if isinstance(x, Verdict):
        return x
    import sympy as sp

    arm = robots.planar_2r(L1=1, L2=1, m1=1, m2=1, point_mass=True, gravity=(0, sp.Rational(-981, 100), 0))
    A, _ = S.derive(arm).linearize([sp.pi / 2, 0])
    right = float(np.max(np.linalg.eigvals(np.array(A, dtype=float)).real))
    x = float(x)
    if abs(x / right - 1) <= 0.01:
        return Verdict(ex, True, f"{right:.3f} 1/s: a small tilt grows e-fold every {1 / right:.2f} s.")
    if abs(x / right**2 - 1) <= 0.01:
        return Verdict(ex, False, "that is the square of it: A's lower-left block has the squares of the rates.")
    if x < 0:
        return Verdict(ex, False, "that is the stable one: the rate at which a tilt grows is the positive eigenvalue.")
    return Verdict(ex, False, "linearize about upright (q = (pi/2, 0)) and take the largest real eigenvalue of A.")
