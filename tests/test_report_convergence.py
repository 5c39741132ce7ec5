"""The report's convergence and bounds criterion (issue 13, item 8), on hand-made runs
whose verdicts are worked out by hand from the rule in
:mod:`flowdivider.report.convergence`."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flowdivider.report import convergence as conv

NAMES = ("r", "PoPt")
BOUNDS = {"r": (8e-3, 20e-3), "PoPt": (0.3, 0.95)}


def run(history, x=(0.014, 0.6), status="budget"):
    h = np.asarray(history, float)
    return SimpleNamespace(history=h, fun=float(np.min(h)), x=np.asarray(x), status=status,
                           evaluations=h.size)


def test_late_improvement_by_hand():
    # 6 values, last third = 2: best before it h[3] = 2, at the end 1: (2 - 1)/1 = 1
    assert conv.late_improvement([5, 4, 3, 2, 1, 1]) == pytest.approx(1.0)
    # the best-so-far is used: a worse late value changes nothing
    assert conv.late_improvement([5, 1, 1, 1, 9, 9]) == 0.0
    # below the floor the relative fall is taken against 0.01: (0.004 - 0.002)/0.01
    assert conv.late_improvement([0.004] * 4 + [0.002] * 2) == pytest.approx(0.2)
    assert conv.late_improvement([3.0]) == 0.0


def test_the_quick_run_of_issue_13_is_not_converged():
    # Complex-RF: 0.39 until evaluation 40, 0.0953 from 41 of 60 (its last third starts
    # after evaluation 40: still improving); GA flat at 1.45 from evaluation 14
    cx = run([2.1] * 14 + [0.39] * 26 + [0.0953] * 20)
    ga = run([6.0] + [1.6] * 12 + [1.45] * 47)
    check = conv.check_convergence({"complex": cx, "ga": ga}, NAMES, BOUNDS,
                                   {"complex": "Complex-RF", "ga": "GA"})
    assert not check.converged and not check.agree
    # spread by hand: (1.45 - 0.0953) / 0.0953 = 14.2, far above 0.10
    assert check.spread == pytest.approx((1.45 - 0.0953) / 0.0953)
    cxc, gac = check.runs
    assert cxc.improving and not gac.improving
    assert cxc.late_improvement == pytest.approx((0.39 - 0.0953) / 0.0953)
    assert any("disagree" in r for r in check.reasons)
    assert any(r.startswith("Complex-RF's best value still fell") for r in check.reasons)


def test_two_flat_runs_that_agree_are_converged():
    a = run([1.0] * 10 + [0.100] * 50)
    b = run([2.0] * 20 + [0.105] * 40)
    check = conv.check_convergence({"complex": a, "ga": b}, NAMES, BOUNDS)
    # spread (0.105 - 0.100) / 0.100 = 0.05 <= 0.10
    assert check.agree and check.converged and check.reasons == ()


def test_near_zero_costs_agree_below_the_floor():
    # 2e-4 and 9e-4: differ 4.5x, but by 7e-4 < AGREE_TOL * LAMBDA_FLOOR = 1e-3
    assert conv.spread([2e-4, 9e-4]) == pytest.approx(7e-4 / 0.01)
    assert conv.spread([2e-4, 9e-4]) <= conv.AGREE_TOL


def test_a_run_stopped_by_its_own_test_is_not_still_improving():
    # the same late fall, but the algorithm converged by its own criterion
    r = run([1.0] * 8 + [0.5] * 2, status="converged")
    c = conv.check_run("complex", r, NAMES, BOUNDS)
    assert c.late_improvement > conv.LATE_TOL and not c.improving


def test_bounds_by_position_in_the_box():
    # r at its upper bound 20 mm, PoPt 0.3 + 0.0005 * 0.65 (within 0.1 % of the lower)
    pos = conv.box_position([0.020, 0.3 + 0.0005 * 0.65], NAMES, BOUNDS)
    assert pos["r"] == pytest.approx(1.0) and pos["PoPt"] == pytest.approx(5e-4)
    assert conv.at_bounds(pos) == (("r", "upper"), ("PoPt", "lower"))
    # 0.2 % from the lower bound is inside the box
    assert conv.at_bounds({"PoPt": 2e-3}) == ()
