"""``minimize`` / ``minimize_both`` (flowdivider.optimize.minimize): contract and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flowdivider.errors import ParameterError
from flowdivider.optimize import (
    ComplexRF,
    GeneticAlgorithm,
    OptimizeResult,
    minimize,
    minimize_both,
)
from flowdivider.optimize.testfunctions import rosenbrock, sphere

BOUNDS = [(-5.0, 5.0)] * 3


def test_interface_example():
    # docs/interface.md: res.x, res.fun, res.evaluations
    res = minimize(sphere, BOUNDS, algorithm="complex", budget=2000, seed=1, workers=1)
    assert isinstance(res, OptimizeResult)
    assert res.x.shape == (3,) and res.fun == sphere(res.x) and res.evaluations <= 2000
    assert res.algorithm == "complex" and res.seed == 1 and res.success
    assert res.status in ("converged", "budget", "stalled") and res.message


def test_history_and_trajectory():
    res = minimize(sphere, BOUNDS, algorithm="ga", budget=120, seed=2, options={"pop_size": 20})
    h, t = res.history, res.trajectory
    assert h.shape == (120,) and t.shape == (120, 3)
    assert np.all(np.diff(h) <= 0)  # best so far never gets worse
    assert h[-1] == res.fun and np.array_equal(t[-1], res.x)
    assert all(sphere(t[i]) == h[i] for i in range(0, 120, 17))
    with pytest.raises(ValueError):  # frozen arrays
        res.history[0] = 0.0
    assert res.to_dict()["evaluations"] == 120


def test_minimize_both_equals_the_separate_runs():
    both = minimize_both(rosenbrock, [(-2.0, 2.0)] * 3, budget=1500, seed=4)
    alone_c = minimize(rosenbrock, [(-2.0, 2.0)] * 3, algorithm="complex", budget=1500, seed=4)
    alone_g = minimize(rosenbrock, [(-2.0, 2.0)] * 3, algorithm="ga", budget=1500, seed=4)
    for a, b in ((both.complex, alone_c), (both.ga, alone_g)):
        assert np.array_equal(a.history, b.history) and np.array_equal(a.x, b.x)
    cmp = both.comparison
    assert cmp["fun"] == {"complex": alone_c.fun, "ga": alone_g.fun}
    assert cmp["fun_difference"] == alone_g.fun - alone_c.fun
    assert both.best == ("complex" if alone_c.fun <= alone_g.fun else "ga")
    assert both.fun == min(alone_c.fun, alone_g.fun)
    assert 0.0 <= cmp["x_distance"] <= 1.0 and cmp["shared"] >= 0
    # the paper's rationale: the Complex refines Rosenbrock's valley, the GA does not
    assert both.best == "complex" and both.fun < 1e-2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"budget": 0}, r"budget = 0 is outside the accepted range \[1, inf\)"),
        ({"budget": -5}, r"budget = -5 is outside the accepted range \[1, inf\)"),
        ({"budget": 10.5}, r"budget = 10.5 must be an integer"),
        ({"workers": 0}, r"workers = 0 is outside the accepted range \[1, inf\)"),
        ({"workers": -2}, r"workers = -2 is outside"),
        ({"seed": -1}, r"seed = -1 is outside the accepted range \[0, inf\)"),
        ({"algorithm": "pso"}, r"algorithm = 'pso' is not one of 'complex', 'ga'"),
        ({"bounds": [(0.0, 1.0), (2.0, 2.0)]}, r"bounds\[1\] = \(2, 2\): low must be strictly"),
        ({"bounds": [(3.0, 1.0)]}, r"bounds\[0\] = \(3, 1\): low must be strictly less"),
        ({"bounds": [(0.0, math.inf)]}, r"bounds\[0\] = \(0, inf\): both bounds must be finite"),
        ({"bounds": [(math.nan, 1.0)]}, r"bounds\[0\].*finite"),
        ({"bounds": []}, r"bounds must be a non-empty sequence of \(low, high\) pairs"),
        ({"bounds": [1.0, 2.0]}, r"bounds must be a non-empty sequence"),
        ({"options": {"popsize": 3}}, r"'popsize' is not an option of algorithm 'complex'"),
        ({"penalty": math.inf}, r"penalty = inf must be a finite number"),
    ],
)
def test_invalid_inputs_are_refused(kwargs, match):
    args = {"bounds": BOUNDS, **kwargs}
    with pytest.raises(ParameterError, match=match):
        minimize(sphere, **args)


def test_minimize_both_validates_too():
    with pytest.raises(ParameterError, match="budget = 0"):
        minimize_both(sphere, BOUNDS, budget=0)
    with pytest.raises(ParameterError, match="'pop_size' is not an option of algorithm 'complex'"):
        minimize_both(sphere, BOUNDS, complex_options={"pop_size": 10})
    with pytest.raises(ParameterError, match="func = 3 must be callable"):
        minimize_both(3, BOUNDS)


def test_an_algorithm_object_runs_like_its_name():
    # an ask/tell instance is driven exactly as the same algorithm chosen by name
    by_obj = minimize(sphere, BOUNDS, algorithm=ComplexRF(BOUNDS, seed=3, k=8), budget=300)
    by_name = minimize(sphere, BOUNDS, algorithm="complex", budget=300, seed=3,
                       options={"k": 8})
    assert np.array_equal(by_obj.history, by_name.history)
    assert (by_obj.algorithm, by_obj.seed, by_obj.fun) == ("complex", 3, by_name.fun)
    ga = minimize(sphere, BOUNDS, algorithm=GeneticAlgorithm(BOUNDS, seed=2, pop_size=20),
                  budget=100)
    ref = minimize(sphere, BOUNDS, algorithm="ga", budget=100, seed=2,
                   options={"pop_size": 20})
    assert np.array_equal(ga.history, ref.history)


class RandomSearch:
    """The smallest thing satisfying the AskTell protocol: 10 uniform points a round."""

    name = "random"

    def __init__(self, bounds, seed):
        self.lb, self.ub = np.asarray(bounds, dtype=float).T
        self.rng = np.random.default_rng(seed)
        self.status, self.message, self.best = "running", "", math.inf
        self._X = None

    @property
    def done(self):
        return self.best < 1.0

    def ask(self):
        if self._X is None:
            self._X = self.lb + (self.ub - self.lb) * self.rng.random((10, self.lb.size))
        return self._X

    def tell(self, X, F):
        self.best = min(self.best, float(np.min(F)))
        self._X = None
        if self.done:
            self.status, self.message = "converged", "found f < 1"


def test_any_ask_tell_object_is_accepted_and_stops_itself(tmp_path):
    res = minimize(sphere, BOUNDS, algorithm=RandomSearch(BOUNDS, 0), budget=5000,
                   out=tmp_path)
    assert res.algorithm == "random" and res.status == "converged"
    assert res.fun < 1.0 and res.evaluations % 10 == 0 and res.evaluations < 5000
    import json

    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["algorithms"] == {"random": {"object": "test_optimize_minimize.RandomSearch"}}


@pytest.mark.parametrize(
    ("algorithm", "options", "match"),
    [
        (object(), None, "nor an ask/tell object"),
        (ComplexRF(BOUNDS), {"k": 7}, "options apply to an algorithm given by name"),
        (ComplexRF([(-1.0, 1.0)] * 3), None, "built for other bounds"),
        (ComplexRF(BOUNDS, infeasible=1e12), None, "failed evaluations would look feasible"),
    ],
)
def test_bad_algorithm_objects_are_refused(algorithm, options, match):
    with pytest.raises(ParameterError, match=match):
        minimize(sphere, BOUNDS, algorithm=algorithm, options=options, budget=10)
