"""The exercises' checkers: right answers (worked out here by hand or by the Modern Robotics library, not by
the checkers) pass, wrong ones fail with a reason, ``None`` is "no answer yet", an answer of the wrong kind
is named, never a crash; and every notebook's exercises are checked and its worked solutions tagged."""

from __future__ import annotations

import json
from pathlib import Path

import modern_robotics as mr
import numpy as np
import pytest
import sympy as sp

from mr_gym.teaching import exercises as E

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
CHECKERS = [name for name in E.__all__ if name.startswith("check_exercise_")]


def _fails(verdict, *words):
    assert not verdict and not verdict.right, verdict
    text = str(verdict)
    assert all(w in text for w in words), text
    return text


@pytest.mark.parametrize("name", CHECKERS)
def test_no_answer_yet_is_said_not_raised(name):
    check = getattr(E, name)
    n_args = check.__code__.co_argcount
    v = check(*([None] * n_args))
    _fails(v, "no answer yet")
    assert "not yet" in v._repr_markdown_()


def test_chapter_2():
    assert E.check_exercise_2_1(3)  # N = 8 (ground, platform, 2 a leg), J = 9: 3 (8 - 1 - 9) + 9
    _fails(E.check_exercise_2_1(0), "ground is a link")  # N = 7 forgot the ground
    _fails(E.check_exercise_2_1("3"), "whole number")
    _fails(E.check_exercise_2_1(True), "whole number")
    assert E.check_exercise_2_2(1)
    _fails(E.check_exercise_2_2(2), "before welding")


def test_chapter_3():
    Vs = np.array([0, 0, 2, 2, 0, 0])  # omega = 2 z, v = -omega x (0, 1, 0) = (2, 0, 0)
    T = mr.RpToTrans(np.eye(3), [1, 0, 0])
    Vb = mr.Adjoint(mr.TransInv(T)) @ Vs  # the library as the oracle: (0, 0, 2, 2, 2, 0)
    assert np.allclose(Vb, [0, 0, 2, 2, 2, 0])
    assert E.check_exercise_3_1(Vs, Vb) and E.check_exercise_3_1(Vs)
    _fails(E.check_exercise_3_1([0, 0, 2, -2, 0, 0]), "sign")
    _fails(E.check_exercise_3_1([0, 0, 1, 1, 0, 0]), "speed")
    _fails(E.check_exercise_3_1(Vs, mr.Adjoint(T) @ Vs), "T_bs = T^-1")
    _fails(E.check_exercise_3_1([1, 2, 3]), "shape (6,)")
    _fails(E.check_exercise_3_1(["a"] * 6), "numbers")
    assert E.check_exercise_3_2([0, 0, -np.pi / 2])
    _fails(E.check_exercise_3_2([0, 0, 3 * np.pi / 2]), "[0, pi]")
    _fails(E.check_exercise_3_2([0, 0, np.nan]), "NaN")


def test_chapter_4():
    by_hand = np.array([[0, 0, 1, 0, -x, 0] for x in (0.0, 1.0, 1.8)]).T
    assert E.check_exercise_4_1(by_hand)
    _fails(E.check_exercise_4_1(-by_hand), "v = -omega x q")
    _fails(E.check_exercise_4_1(by_hand.T), "shape (6, 3)")


def test_chapter_5():
    assert E.check_exercise_5_1(5, (4, 6)) and E.check_exercise_5_1(5, [6, 4]) and E.check_exercise_5_1(5)
    _fails(E.check_exercise_5_1(6), "line up")
    _fails(E.check_exercise_5_1(4), "drops by one")
    _fails(E.check_exercise_5_1(5, (3, 5)), "omega parts")
    _fails(E.check_exercise_5_1(5, "four and six"), "two joint numbers")


def test_chapter_6():
    # the library's Newton-Raphson on the 3R arm (links 1, 0.8, 0.6) as the oracle
    M = np.array([[1, 0, 0, 2.4], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    Slist = np.array([[0, 0, 1, 0, -x, 0] for x in (0.0, 1.0, 1.8)]).T
    phi, x, y = 0.4, 1.2, 0.6
    Tsd = np.array([[np.cos(phi), -np.sin(phi), 0, x], [np.sin(phi), np.cos(phi), 0, y], [0, 0, 1, 0], [0, 0, 0, 1]])
    theta, ok = mr.IKinSpace(Slist, M, Tsd, np.array([0.1, 0.5, -0.5]), 1e-10, 1e-10)
    assert ok
    v = E.check_exercise_6_1(theta)
    assert v and "other elbow" in str(v)
    wrong = theta + np.array([0.1, 0, 0])
    _fails(E.check_exercise_6_1(wrong), "puts the tip at")
    _fails(E.check_exercise_6_1(np.ones(4)), "shape")


def test_chapter_8():
    t1, t2 = sp.symbols("theta_1 theta_2")
    td1 = sp.Symbol("thetadot_1")
    tdd1, tdd2 = sp.symbols("thetaddot_1 thetaddot_2")
    # Lynch & Park eq 8.9, m1 = m2 = L1 = L2 = 1, g = 9.81, by hand
    tau2 = (sp.cos(t2) + 1) * tdd1 + tdd2 + sp.sin(t2) * td1**2 + 9.81 * sp.cos(t1 + t2)
    assert E.check_exercise_8_1(tau2)
    _fails(E.check_exercise_8_1(-tau2), "sign")
    _fails(E.check_exercise_8_1(tau2 - 9.81 * sp.cos(t1 + t2)), "differentiate")
    _fails(E.check_exercise_8_1(tau2 + sp.Symbol("x")), "['x']")
    _fails(E.check_exercise_8_1(object()), "SymPy expression")


def test_chapter_9():
    good = {"env": "mr/TorqueTrackUR5-v0", "success_rate": 1.0}
    bad = {"env": "mr/TorqueTrackUR5-v0", "success_rate": 0.0}
    assert E.check_exercise_9_1(good, bad)
    _fails(E.check_exercise_9_1({**good, "success_rate": 0.5}, bad), "baseline_for")
    _fails(E.check_exercise_9_1({**good, "env": "mr/Reach2R-v0"}, bad), "not mr/TorqueTrackUR5-v0")
    _fails(E.check_exercise_9_1([1.0], bad), "success_rate")


def test_chapter_10():
    assert E.check_exercise_10_1(4)  # UR10: joints 2, 3, 4 parallel; joint 4's axis the farthest out
    _fails(E.check_exercise_10_1(3), "largest |v|")
    _fails(E.check_exercise_10_1(1), "not parallel")
    assert E.check_exercise_10_2(True)
    _fails(E.check_exercise_10_2(False), "continuous joint")
    _fails(E.check_exercise_10_2("yes"), "True or False")


def test_chapter_11():
    import pinocchio as pin

    from mr_gym.symbolic import robots
    from mr_gym.symbolic.robots.interop import to_pinocchio

    r = robots.planar_3r()
    model, rng = to_pinocchio(r), np.random.default_rng(0)
    data = model.createData()
    W = np.vstack([pin.computeJointTorqueRegressor(model, data, rng.uniform(-3, 3, 3), *rng.normal(size=(2, 3)))
                   for _ in range(60)])  # fmt: skip
    assert E.check_exercise_11_1(int(np.linalg.matrix_rank(W)))  # pinocchio's rank: 9
    _fails(E.check_exercise_11_1(30), "every parameter")
    _fails(E.check_exercise_11_1(12), "combine")
    _fails(E.check_exercise_11_1(2.5), "whole number")
    assert E.check_exercise_11_2(1.15) and E.check_exercise_11_2(1.17)
    _fails(E.check_exercise_11_2(1.5), "within 3 %")
    _fails(E.check_exercise_11_2(-1.0), "positive")
    _fails(E.check_exercise_11_2("heavy"), "numbers")


def test_chapter_12():
    """Example 8.1 by hand about upright (``theta_2 = 0``): ``M = [[m1 + 4 m2, 2 m2], [2 m2, m2]]`` with unit
    lengths and ``dg/dq = -g [[m1 + 2 m2, m2], [m2, m2]]``; ``A = [[0, 1], [-M^-1 dg, 0]]`` has eigenvalues
    ``+-sqrt(eig(-M^-1 dg))``."""
    g = 9.81
    M = np.array([[1 + 4, 2], [2, 1.0]])
    dg = -g * np.array([[1 + 2, 1], [1, 1.0]])
    rate = float(np.sqrt(np.max(np.linalg.eigvals(-np.linalg.solve(M, dg)).real)))
    assert E.check_exercise_12_1(rate) and E.check_exercise_12_1(1.005 * rate)
    _fails(E.check_exercise_12_1(rate**2), "square")
    _fails(E.check_exercise_12_1(-rate), "stable")
    _fails(E.check_exercise_12_1(2 * rate), "largest real eigenvalue")
    _fails(E.check_exercise_12_1("fast"), "numbers")
    t, q, tau = E.mystery_payload_data()
    assert q.shape == tau.shape == (len(t), 6) and np.all(np.isfinite(tau))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_each_notebook_checks_its_exercises_and_tags_its_solutions(path):
    cells = json.loads(path.read_text())["cells"]
    heading = [i for i, c in enumerate(cells) if "".join(c["source"]).startswith("## Exercise")]
    assert len(heading) == 1, heading
    tagged = [i for i, c in enumerate(cells) if "solution" in c["metadata"].get("tags", [])]
    assert tagged and min(tagged) > heading[0] and tagged == list(range(min(tagged), len(cells)))
    assert "".join(cells[min(tagged)]["source"]).startswith("### Worked solution")
    student = "".join("".join(c["source"]) for c in cells[heading[0] : min(tagged)])
    solution = "".join("".join(c["source"]) for c in cells[min(tagged) :])
    called = {n for n in CHECKERS if n + "(" in student}
    assert called, "the exercises have no check cell"
    assert all(f"assert {n}(" in solution or f"and {n}(" in solution for n in called)  # the worked answer passes
    chapter = int(path.name[:2])
    assert all(n.startswith(f"check_exercise_{chapter}_") for n in called), called
