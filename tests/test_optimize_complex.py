"""Complex-RF (flowdivider.optimize.complex_rf): minima reached, protocol, constants.

Tolerances: Complex-RF stops when the relative spread of its points
``d = max_j (max x_j - min x_j) / (ub_j - lb_j)`` falls below ``xtol``.  On the
sphere over [-5, 5]^5 with ``xtol = 1e-4`` the points then lie within
``1e-3`` of each other and of the minimum, so ``|x|_inf < 1e-3`` and
``f < 5 * (1e-3)^2 = 5e-6``; observed over seeds 1-8: ``|x|_inf <= 5e-4``,
``f <= 5e-7`` in 630-770 evaluations (budget 2000).  On Rosenbrock's valley the
default ``xtol`` stops the creeping complex early (observed over seeds 1-8:
``f <= 4.9e-3``, ``|x - 1|_inf <= 0.12`` in 3600-5700 evaluations); with
``xtol = 1e-7`` and 10 000 evaluations ``f <= 2.7e-5`` and ``|x - 1|_inf <= 0.009``
(11 of seeds 1-12; seed 5 ends in the local minimum, see the slow test).
The bounds below leave about a factor 2 (4 for f) of margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flowdivider.errors import ParameterError
from flowdivider.optimize import ComplexRF, Evaluator, minimize
from flowdivider.optimize.complex_rf import ALPHA, BETA, GAMMA
from flowdivider.optimize.testfunctions import (
    failing_sphere,
    infeasible_sphere,
    rosenbrock,
    sphere,
)

SPHERE_BOUNDS = [(-5.0, 5.0)] * 5
ROSEN_BOUNDS = [(-2.0, 2.0)] * 5


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sphere_5d(seed):
    res = minimize(sphere, SPHERE_BOUNDS, algorithm="complex", budget=2000, seed=seed)
    assert res.status == "converged", res.message
    assert res.evaluations < 2000
    assert np.max(np.abs(res.x)) < 1e-3
    assert res.fun < 2e-6
    assert res.fun == sphere(res.x)


def test_rosenbrock_5d_default_tolerance():
    res = minimize(rosenbrock, ROSEN_BOUNDS, algorithm="complex", budget=6000, seed=1)
    assert res.status == "converged", res.message
    assert res.fun < 2e-2
    assert np.max(np.abs(res.x - 1.0)) < 0.25


def test_rosenbrock_5d_tight_tolerance():
    res = minimize(
        rosenbrock, ROSEN_BOUNDS, budget=10_000, seed=1, options={"xtol": 1e-7, "ftol": 0.0}
    )
    assert res.fun < 1e-4
    assert np.max(np.abs(res.x - 1.0)) < 0.02


@pytest.mark.slow
def test_rosenbrock_5d_over_seeds_global_or_known_local_minimum():
    # Complex-RF is a local method: over seeds 1-12, 11 runs reach the global minimum
    # and seed 5 settles in the known local minimum f = 3.9308 near (-0.96, 0.94, ...)
    # (see testfunctions.rosenbrock); no run may end anywhere else.
    glob = 0
    for seed in range(1, 13):
        res = minimize(
            rosenbrock, ROSEN_BOUNDS, budget=10_000, seed=seed, options={"xtol": 1e-7, "ftol": 0}
        )
        if res.fun < 1e-4:
            assert np.max(np.abs(res.x - 1.0)) < 0.02
            glob += 1
        else:
            assert res.fun == pytest.approx(3.9308, abs=1e-3)
            assert res.x[0] == pytest.approx(-0.962, abs=0.01)
    assert glob >= 10


def test_constants_and_forgetting_constant():
    # Box (1965) alpha, Krus & Andersson (2003) randomisation and forgetting
    assert (ALPHA, BETA, GAMMA) == (1.3, 0.3, 0.3)
    opt = ComplexRF(SPHERE_BOUNDS, seed=1)
    assert opt.k == 10  # k = 2 n
    # K_f = 1 - (alpha/2)^(gamma/k) = 1 - 0.65^0.03 = 1 - exp(0.03 ln 0.65);
    # 0.03 ln 0.65 = -0.01292349, 1 - exp(-u) = u - u^2/2 + u^3/6 = 0.01284034
    assert opt.kf == pytest.approx(1.0 - 0.65**0.03, rel=1e-12)
    assert opt.kf == pytest.approx(0.01284034, rel=1e-6)
    assert ComplexRF(SPHERE_BOUNDS, gamma=0.0).kf == 0.0  # gamma = 0 disables forgetting


def test_ask_tell_protocol():
    opt = ComplexRF([(0.0, 1.0), (-2.0, 3.0)], seed=7)
    X = opt.ask()
    assert X.shape == (4, 2)
    assert np.array_equal(X, opt.ask())  # asking again returns the same batch
    assert np.all(X >= [0.0, -2.0]) and np.all(X <= [1.0, 3.0])
    with pytest.raises(ParameterError, match="batch returned by ask"):
        opt.tell(X[:3], np.zeros(3))
    with pytest.raises(ParameterError, match="finite"):
        opt.tell(X, [1.0, np.nan, 2.0, 3.0])
    opt.tell(X, [sphere(x) for x in X])
    assert opt.evaluations == 4
    nxt = opt.ask()
    assert nxt.shape == (1, 2)  # classic method: one reflection at a time


def test_same_seed_same_run_and_seeds_differ():
    a = minimize(sphere, SPHERE_BOUNDS, budget=400, seed=11)
    b = minimize(sphere, SPHERE_BOUNDS, budget=400, seed=11)
    c = minimize(sphere, SPHERE_BOUNDS, budget=400, seed=12)
    assert np.array_equal(a.history, b.history) and np.array_equal(a.x, b.x)
    assert not np.array_equal(a.history, c.history)


def drive(opt, func, budget):
    while not opt.done and opt.evaluations < budget:
        X = opt.ask()
        opt.tell(X, [func(x) for x in X])
    return opt


def test_batch_only_adds_speculative_retractions():
    # each candidate has its own random stream (seed, iteration, retraction), so the
    # accepted points, and hence the complex, are the same for every batch size
    one = drive(ComplexRF(SPHERE_BOUNDS, seed=3, batch=1), sphere, 5000)
    four = drive(ComplexRF(SPHERE_BOUNDS, seed=3, batch=4), sphere, 5000)
    assert one.done and four.done
    assert one.iteration == four.iteration
    assert np.array_equal(one.points, four.points)
    assert four.evaluations > one.evaluations


def test_minimum_on_the_boundary_is_reached_and_bounds_are_respected():
    seen = []

    def shifted(x):  # minimum at (7, 7, 7), outside the box: the answer is the corner 5
        seen.append(np.array(x))
        return float(np.sum((np.asarray(x) - 7.0) ** 2))

    opt = drive(ComplexRF([(-5.0, 5.0)] * 3, seed=2), shifted, 3000)
    X = np.array(seen)
    assert np.all(X >= -5.0) and np.all(X <= 5.0)
    assert np.max(np.abs(opt.best_x - 5.0)) < 1e-3


def test_failed_evaluations_are_retracted_not_accepted():
    # failing_sphere raises for x0 > 0.5 and is NaN for x0 < -0.5: 90 % of the box.
    # Treated as Box's implicit constraints, the complex still finds the minimum.
    res = minimize(failing_sphere, SPHERE_BOUNDS, budget=2000, seed=1)
    assert res.failed > 0
    assert res.status == "converged", res.message
    assert res.fun < 2e-6


def test_infeasible_points_are_never_accepted_and_the_minimum_is_found():
    # infeasible_sphere raises Infeasible for x0 > 0.5 (value PENALTY + violation,
    # 45 % of the box): Complex-RF must reject those points, whatever their value
    res = minimize(infeasible_sphere, SPHERE_BOUNDS, budget=2000, seed=2)
    assert res.failed > 0 and res.x[0] <= 0.5
    assert res.status == "converged", res.message
    assert res.fun < 2e-6
    with Evaluator(infeasible_sphere) as ev:
        opt = ComplexRF(SPHERE_BOUNDS, seed=2)
        X = opt.ask()
        opt.tell(X, ev.evaluate(X).F)
        start_bad = X[:, 0] > 0.5
        assert start_bad.any() and np.all(opt.raw[start_bad] >= opt.infeasible)
        while not opt.done and opt.evaluations < 2000:
            X = opt.ask()
            opt.tell(X, ev.evaluate(X).F)
            if opt.raw[start_bad].max() < opt.infeasible:
                break  # every failed starting point has been replaced
        # replaced first (they rank worst), by feasible points
        assert opt.raw.max() < opt.infeasible and opt.points[:, 0].max() <= 0.5


def test_noisy_objective_keeps_moving_with_forgetting():
    # the forgetting factor ages lucky old values: with noise of amplitude 0.01 the
    # complex still gets to the noise floor around the minimum
    rng = np.random.default_rng(0)

    def noisy(x):
        return sphere(x) + 0.01 * rng.random()

    opt = drive(ComplexRF(SPHERE_BOUNDS, seed=4), noisy, 3000)
    assert np.max(np.abs(opt.best_x)) < 0.5


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"k": 5}, r"k = 5 is outside the accepted range \[6, inf\)"),
        ({"alpha": 0.0}, "alpha"),
        ({"beta": -0.1}, "beta"),
        ({"batch": 0}, "batch"),
        ({"xtol": math.nan}, "xtol"),
    ],
)
def test_invalid_settings_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ComplexRF(SPHERE_BOUNDS, **kwargs)
