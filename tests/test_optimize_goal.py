"""Goal attainment (flowdivider.optimize.goal) against hand-computed values.

Absolute form (paper Eq. 15): ``max_i |F_i - F_i*| / w_i``; signed form (MATLAB
``fgoalattain``): ``max_i (F_i - F_i*) / w_i``.  Exact arithmetic on binary
fractions, so the comparisons are exact or at 1e-12.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flowdivider.errors import ParameterError
from flowdivider.optimize import GoalObjective, GoalSpec, goal_attainment, minimize
from flowdivider.optimize.testfunctions import two_spheres

NAMES = ("steady_state_error", "dynamic_error", "pressure_loss")


def spec(form="absolute"):
    return GoalSpec(NAMES, goals=(1.0, 4.0, 1.0), weights=(0.5, 2.0, 0.25), form=form)


def test_missed_goals_hand_computed():
    # lambda = ((2-1)/0.5, (5-4)/2, (0.5-1)/0.25) = (2, 0.5, -2)
    F = (2.0, 5.0, 0.5)
    assert spec().lambdas(F).tolist() == [2.0, 0.5, -2.0]
    assert spec("absolute")(F) == 2.0
    assert spec("signed")(F) == 2.0


def test_beaten_goals_differ_between_forms():
    # lambda = (-1, 0.25, -4): the paper's form penalises beating goal 3 by 4 weights,
    # fgoalattain's form only sees the one missed goal
    F = (0.5, 4.5, 0.0)
    assert spec().lambdas(F).tolist() == [-1.0, 0.25, -4.0]
    assert spec("absolute")(F) == 4.0
    assert spec("signed")(F) == 0.25
    # every goal beaten: the signed form goes negative
    assert spec("signed")((0.5, 3.0, 0.75)) == -0.5


def test_paper_eq15_weights():
    # paper: lambda_i = w'_i (F_i - F_i*) / F_i*, importance w' = 3, 3, 1 (Table 2)
    s = GoalSpec.from_paper(NAMES, goals=(1e-3, 2e-2, 1e6), importance=(3, 3, 1))
    assert s.weights == pytest.approx((1e-3 / 3, 2e-2 / 3, 1e6), rel=1e-15)
    F = (0.9e-3, 1e-2, 1.1e6)
    # (3 * -0.1, 3 * -0.5, 1 * 0.1) = (-0.3, -1.5, 0.1)
    assert s.lambdas(F) == pytest.approx([-0.3, -1.5, 0.1], rel=1e-12)
    assert s(F) == pytest.approx(1.5, rel=1e-12)
    signed = GoalSpec.from_paper(NAMES, (1e-3, 2e-2, 1e6), (3, 3, 1), form="signed")
    assert signed(F) == pytest.approx(0.1, rel=1e-12)
    # a negative goal keeps the paper's sign convention for |.| and a positive weight
    neg = GoalSpec.from_paper(("a",), (-2.0,), (1.0,))
    assert neg.weights == (2.0,) and neg((-3.0,)) == 0.5


def test_batch_of_objective_vectors_and_select():
    F = np.array([[2.0, 5.0, 0.5], [0.5, 4.5, 0.0], [1.0, 4.0, 1.25]])
    assert spec()(F).tolist() == [2.0, 4.0, 1.0]
    assert spec().select(F) == 2
    assert spec("signed").select(F) == 1
    assert goal_attainment(F[0], (1.0, 4.0, 1.0), (0.5, 2.0, 0.25)) == 2.0


@given(
    st.lists(st.floats(0.01, 100.0), min_size=1, max_size=5).flatmap(
        lambda g: st.tuples(
            st.just(g),
            st.lists(st.floats(0.01, 10.0), min_size=len(g), max_size=len(g)),
            st.lists(st.floats(0.0, 50.0), min_size=len(g), max_size=len(g)),
        )
    )
)
def test_forms_coincide_when_no_goal_is_attained(data):
    goals, weights, excess = data
    F = np.array(goals) + np.array(excess)  # F_i >= F_i*: nothing beaten
    names = tuple(f"f{i}" for i in range(len(goals)))
    a = GoalSpec(names, goals, weights, "absolute")(F)
    s = GoalSpec(names, goals, weights, "signed")(F)
    assert a == s >= 0.0


@given(st.lists(st.floats(-10, 10), min_size=2, max_size=2))
def test_absolute_never_below_signed(F):
    s = GoalSpec(("a", "b"), (1.0, -1.0), (0.5, 2.0))
    assert s(F) >= GoalSpec(("a", "b"), (1.0, -1.0), (0.5, 2.0), "signed")(F)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"weights": (0.5, 0.0, 1.0)}, r"weights\[1\] \(dynamic_error\) = 0 is outside"),
        ({"weights": (0.5, 1.0)}, "weights has 2 values, expected 3"),
        ({"goals": (1.0, float("nan"), 1.0)}, r"goals\[1\] = nan must be a finite"),
        ({"form": "relative"}, "form = 'relative' is not one of absolute, signed"),
        ({"names": ("a", "a", "b")}, "'a' appears more than once"),
        ({"names": ("a", "", "b")}, r"names\[1\]"),
    ],
)
def test_invalid_specs(kwargs, match):
    base = dict(names=NAMES, goals=(1.0, 4.0, 1.0), weights=(0.5, 2.0, 0.25))
    with pytest.raises(ParameterError, match=match):
        GoalSpec(**{**base, **kwargs})


def test_invalid_objective_values_and_paper_zero_goal():
    with pytest.raises(ParameterError, match=r"F \(dynamic_error\) = nan must be finite"):
        spec()((1.0, np.nan, 1.0))
    with pytest.raises(ParameterError, match="3 objective values"):
        spec()((1.0, 2.0))
    with pytest.raises(ParameterError, match="divides by the goal"):
        GoalSpec.from_paper(("a",), (0.0,), (1.0,))


def test_spec_is_frozen():
    s = spec()
    with pytest.raises(AttributeError):
        s.form = "signed"  # type: ignore[misc]
    assert isinstance(s.goals, tuple) and s.to_dict()["weights"] == [0.5, 2.0, 0.25]


def test_goal_objective_is_picklable_and_optimisable():
    # two_spheres: F = (|x|^2, |x - 2 e1|^2); goals (1, 1) are attained exactly at
    # x = (1, 0), so the absolute goal attainment has its minimum 0 there
    obj = GoalObjective(two_spheres, GoalSpec(("a", "b"), (1.0, 1.0), (1.0, 1.0)))
    assert pickle.loads(pickle.dumps(obj))(np.array([1.0, 0.0])) == 0.0
    assert obj(np.array([0.0, 0.0])) == 3.0  # |0 - 1| = 1 and |4 - 1| = 3
    # the max makes a kink along x1 = 1 (there F = 1 + x2^2 in both objectives, so
    # the value is x2^2): the complex collapses onto the kink before reaching
    # x2 = 0; seeds 1-5 end at |x2| <= 0.042, value <= 1.9e-3
    res = minimize(obj, [(-3.0, 3.0)] * 2, budget=1500, seed=1)
    assert res.fun < 5e-3
    assert abs(res.x[0] - 1.0) < 1e-3 and abs(res.x[1]) < 0.07


@given(st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
       st.sampled_from(["absolute", "signed"]))
def test_one_vector_is_the_row_of_a_batch_to_the_bit(F, form):
    """One design's vector (the optimisers' every call, on plain floats) gives what its
    row of a batch gives (numpy on arrays), to the bit, in both forms; a non-finite
    value is still refused, naming the objective."""
    sp = spec(form)
    one = sp(np.array(F))
    assert type(one) is float
    assert np.float64(one).tobytes() == sp(np.array([F, F]))[1].tobytes()  # -0.0 too
    bad = np.array(F)
    bad[1] = np.nan
    with pytest.raises(ParameterError, match="dynamic_error"):
        sp(bad)
