"""Valve optimisation (flowdivider.studies.valve_optimization, .objectives): bounds,
a short goal-attainment run from Table 3, its result files, and infeasible designs.

The infeasible handling is the point of issue 11's bug: a failed or unstable design
must be infeasible to Complex-RF (value >= its threshold, the evaluator's PENALTY) and
penalised alike in the GA and NSGA-II, not a finite cost that can win a comparison.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.optimize import PENALTY, ComplexRF, Evaluator, Infeasible, minimize, read_log
from flowdivider.studies.objectives import (
    DEFAULT_BOUNDS,
    DEFAULT_GOALS,
    DEFAULT_WEIGHTS,
    DesignEvaluation,
    ValveObjective,
    evaluate_designs,
    goal_cost,
    goal_lambdas,
    goal_spec,
    violation,
)
from flowdivider.studies.valve_optimization import optimize_valve, parse_bounds

NAMES = tuple(DEFAULT_BOUNDS)


# ------------------------------------------------------------------ parse_bounds
def test_parse_bounds_defaults_and_overrides():
    assert parse_bounds(None, NAMES) == DEFAULT_BOUNDS
    b = parse_bounds(["r=0.01:0.015", "delta=1e-6:5e-6"], ("r", "delta"))
    assert b == {"r": (0.01, 0.015), "delta": (1e-6, 5e-6)}


@pytest.mark.parametrize(("items", "names", "match"), [
    (["r=0.02:0.01"], NAMES, "need finite LOW < HIGH"),
    (["r=0.01:0.01"], NAMES, "need finite LOW < HIGH"),
    (["r=nan:0.01"], NAMES, "need finite LOW < HIGH"),
    (["r=abc:0.01"], NAMES, "must be numbers"),
    (["r0.01:0.02"], NAMES, "expected NAME=LOW:HIGH"),
    (["r=0.01"], NAMES, "expected NAME=LOW:HIGH"),
    (["nosuch=1:2"], NAMES, "unknown parameter 'nosuch'"),
    ([], ("r", "delta"), "no bounds for delta"),
])
def test_parse_bounds_refuses_bad_forms(items, names, match):
    with pytest.raises(ParameterError, match=match):
        parse_bounds(items, names)


# --------------------------------------------------------- one goal attainment
def test_goal_spec_is_the_papers_eq15():
    # lambda_i = w_i (F_i - F_i*) / F_i*, with the Table 2 importances 3, 3, 1
    ev = DesignEvaluation(ok=True, steady_state_error=0.1, dynamic_error=4e-6,
                          pressure_loss=6e6, stable=True, max_real=-10.0)
    lam = goal_lambdas(ev)
    assert lam == pytest.approx([3 * (0.1 - 0.05) / 0.05, 3 * (4e-6 - 5e-6) / 5e-6,
                                 (6e6 - 5e6) / 5e6])
    assert goal_cost(ev) == pytest.approx(3.0) == ValveObjective().cost(ev)
    assert goal_cost(ev, form="signed") == pytest.approx(3.0)
    assert goal_spec() == ValveObjective().spec
    with pytest.raises(ParameterError, match="unknown objective 'nosuch'"):
        goal_spec({"nosuch": 1.0})


def test_failed_and_unstable_designs_cost_the_one_penalty():
    failed = DesignEvaluation(ok=False, message="no equilibrium")
    unstable = DesignEvaluation(ok=True, steady_state_error=0.1, dynamic_error=4e-6,
                                pressure_loss=6e6, stable=False, max_real=500.0)
    assert violation(failed) == 1.0
    assert violation(unstable) == pytest.approx(0.5 * math.tanh(0.5))
    assert PENALTY <= goal_cost(unstable) < goal_cost(failed) == PENALTY + 1.0
    assert np.isnan(goal_lambdas(failed)).all()


def test_a_design_the_model_refuses_raises_infeasible():
    obj = ValveObjective(names=("PoPt",))
    with pytest.raises(Infeasible, match="PoPt = 1.5 is outside") as info:
        obj(np.array([1.5]))
    assert info.value.violation == 1.0


# ------------------------------------------------- infeasible handling (the bug)
@dataclasses.dataclass(frozen=True)
class PatchyValve(ValveObjective):
    """A cheap stand-in for the model: a smooth bowl in (r, b), with the design
    failing for r > 16 mm and unstable for b > 2 mm (eigenvalue real part +200 1/s)."""

    names: tuple[str, ...] = ("r", "b")

    def evaluate(self, x):
        r, b = x
        if r > 16e-3:
            return DesignEvaluation(ok=False, message="SolverError: no equilibrium")
        g = DEFAULT_GOALS
        s = 1.0 + ((r - 12e-3) / 4e-3) ** 2 + ((b - 1e-3) / 1e-3) ** 2
        return DesignEvaluation(
            ok=True, steady_state_error=g["steady_state_error"] * s,
            dynamic_error=g["dynamic_error"] * s, pressure_loss=g["pressure_loss"] * s,
            stability=0.2, stable=b <= 2e-3, max_real=-50.0 if b <= 2e-3 else 200.0,
            message="" if b <= 2e-3 else "unstable (eigenvalues)")


PATCHY_BOUNDS = [DEFAULT_BOUNDS["r"], DEFAULT_BOUNDS["b"]]


def _bad(x):
    return x[0] > 16e-3 or x[1] > 2e-3


def test_complex_rf_treats_failed_and_unstable_valves_as_infeasible():
    obj = PatchyValve()
    with Evaluator(obj) as ev:
        opt = ComplexRF(PATCHY_BOUNDS, seed=1, k=6)
        X = opt.ask()
        E = ev.evaluate(X)
        opt.tell(X, E.F)
        bad = np.array([_bad(x) for x in X])
        assert bad.any() and not bad.all()
        assert [s == "infeasible" for s in E.status] == bad.tolist()
        assert np.all(opt.raw[bad] >= opt.infeasible)  # was 1e3..2e3 < 1e10: "feasible"
        rejected = 0
        while not opt.done and opt.evaluations < 400:
            before = opt.points.copy()
            X = opt.ask()
            E = ev.evaluate(X)
            opt.tell(X, E.F)
            for x, s in zip(X, E.status, strict=True):
                assert (s == "infeasible") == _bad(x)
                if s == "infeasible":
                    # never placed in the complex; the point to replace is kept and
                    # the next candidate is a retraction toward the centroid
                    assert not any(np.array_equal(x, p) for p in opt.points)
                    assert np.array_equal(opt.points, before)
                    rejected += 1
        assert rejected > 0
        assert not any(_bad(p) for p in opt.points)  # the failed starting points replaced
        assert opt.best_f < 1.0 and not _bad(opt.best_x)


@pytest.mark.parametrize("algorithm", ["complex", "ga"])
def test_no_algorithm_returns_an_infeasible_valve(algorithm, tmp_path):
    res = minimize(PatchyValve(), PATCHY_BOUNDS, algorithm=algorithm, budget=300, seed=2,
                   out=tmp_path)
    assert not _bad(res.x) and res.fun < PENALTY and res.failed > 0
    rows = read_log(tmp_path)
    for row in rows:  # every failure penalised the same way: PENALTY + violation
        if row["status"] == "infeasible":
            v = 1.0 if row["x"][0] > 16e-3 else 0.5 * math.tanh(0.2)
            assert row["f"] == pytest.approx(PENALTY + v, abs=1e-6)
    assert {r["status"] for r in rows} == {"ok", "infeasible"}


def test_nsga2_penalises_infeasible_valves_alike():
    vec = PatchyValve(vector=True)
    X = np.array([[12e-3, 1e-3], [18e-3, 1e-3], [12e-3, 2.2e-3]])
    with Evaluator(vec, n_obj=3) as ev:
        res = ev.evaluate(X)
    assert res.status == ("ok", "infeasible", "infeasible")
    assert res.F[0] == pytest.approx([1.0, 1.0, 1.0])
    assert res.F[1].tolist() == [PENALTY + 1.0] * 3
    assert res.F[2] == pytest.approx([PENALTY + 0.5 * math.tanh(0.2)] * 3, abs=1e-6)


def test_complex_rf_on_the_real_model_rejects_designs_it_refuses(tmp_path):
    # PoPt >= 1 is refused by ValveDesign: ~35 % of this box fails for real
    bounds = [DEFAULT_BOUNDS["r"], (0.3, 1.4)]
    obj = ValveObjective(names=("r", "PoPt"))
    res = minimize(obj, bounds, algorithm="complex", budget=30, seed=1, workers=1,
                   out=tmp_path)
    rows = read_log(tmp_path)
    statuses = {r["status"] for r in rows if r["x"][1] >= 1.0}
    assert statuses == {"infeasible"} and res.failed >= 1
    assert res.x[1] < 1.0 and res.fun < PENALTY


# ------------------------------------------------------------- optimize_valve
def test_short_run_improves_on_table3_inside_the_bounds(tmp_path):
    """Complex-RF, 30 evaluations, seed 1: Table 3's max |lambda| (about 2.7 with
    the default goals and the LuGre friction of issue 10; 3.0 with the old tanh law,
    whose creeping spool read a larger %E_ss) is beaten, inside the default bounds; the
    run directory holds the log, the optimiser's result and valve_optimization.json."""
    out = tmp_path / "run"
    res = optimize_valve(algorithm="complex", budget=30, seed=1, workers=1, out=out)
    assert res.feasible and res.evaluations == 30
    assert res.start == {n: getattr(ValveDesign(), n) for n in NAMES}
    assert res.max_abs_lambda < res.start_max_abs_lambda < PENALTY
    assert res.max_abs_lambda == pytest.approx(res.runs["complex"].fun)
    for name, v in res.best.items():
        lo, hi = DEFAULT_BOUNDS[name]
        assert lo <= v <= hi
    d = json.loads((out / "valve_optimization.json").read_text())
    for key in ("best", "objectives", "lambda", "max_abs_lambda", "evaluations"):
        assert key in d
    assert d["best"] == res.best and d["max_abs_lambda"] == res.max_abs_lambda
    assert d["config"]["goals"] == DEFAULT_GOALS and d["config"]["weights"] == DEFAULT_WEIGHTS
    assert d["config"]["temperature"] == 40.0
    assert json.loads((out / "result.json").read_text())["fun"] == res.runs["complex"].fun
    assert len(read_log(out)) <= 30


def test_optimize_valve_refuses_bad_settings():
    with pytest.raises(ParameterError, match="algorithm = 'pso'"):
        optimize_valve(algorithm="pso")
    with pytest.raises(ParameterError, match="unknown parameter name"):
        optimize_valve(names=("nosuch",))
    with pytest.raises(ParameterError, match="goal steady_state_error = 0.0 must be"):
        optimize_valve(goals={"steady_state_error": 0.0})
    with pytest.raises(ParameterError, match="unknown objective 'speed'"):
        optimize_valve(weights={"speed": 1.0})


# ------------------------------------------------------------- oil temperature
def test_objective_runs_at_its_oil_temperature():
    """The temperature is a condition of the run (issue 10): the same Table 3 design
    evaluated at 80 degC keeps its sizing and reads other physics (thinner oil: a
    smaller dynamic error, observed 3.1e-6 vs 9.4e-6 m^3 at 40 degC), and the
    objective's description (a run's configuration) names the temperature."""
    x0 = np.array([getattr(ValveDesign(), n) for n in NAMES])
    cold, hot = ValveObjective(), ValveObjective(temperature=80.0)
    assert cold.design(x0) == hot.design(x0)
    e40, e80 = cold.evaluate(x0), hot.evaluate(x0)
    assert e40.feasible and e80.feasible
    assert e80.dynamic_error < e40.dynamic_error
    assert "temperature=80.0" in hot.describe() and "temperature=40.0" in cold.describe()
    with pytest.raises(ParameterError, match="temperature"):
        ValveObjective(temperature=500.0)


def test_resume_at_another_temperature_is_refused(tmp_path):
    """The run's config holds the temperature; resuming the logged run at another
    temperature would mix evaluations of two physics, so it is refused (runlog's
    configuration check), while the same temperature resumes."""
    kw = dict(algorithm="complex", names=("r",), budget=4, seed=1, workers=1,
              out=tmp_path / "run")
    res = optimize_valve(temperature=80.0, **kw)
    assert res.config["temperature"] == 80.0
    cfg = json.loads((tmp_path / "run" / "config.json").read_text())
    assert cfg["objective"]["temperature"] == 80.0
    with pytest.raises(ParameterError, match="was made with temperature = 80, not 40"):
        optimize_valve(temperature=40.0, resume=True, **kw)
    again = optimize_valve(temperature=80.0, resume=True, **kw)
    assert again.best == res.best


def test_evaluations_in_a_batch_are_each_designs_own():
    """``evaluate_designs`` of a round with failures in the middle (a refused design,
    an entry that is no design) gives each design what it gives alone, to the bit, and
    each simulated design's stability objective is ``modal_stability``'s at its nominal
    point (least damping ratio over all poles, largest real part), at 40 and 0 degC;
    the failures are evaluations with ``ok`` False and a message, never an exception."""
    from flowdivider.analysis.stability import modal_stability

    base = ValveDesign.paper_optimum()
    rng = np.random.default_rng(8)
    good = [base.with_values(**{n: lo + (hi - lo) * rng.random()
                                for n, (lo, hi) in DEFAULT_BOUNDS.items()})
            for _ in range(10)]
    designs = good[:3] + [base.with_values(b=0.02, h_g=0.005), "junk"] + good[3:]
    for temp in (40.0, 0.0):
        got = evaluate_designs(designs, temperature=temp)
        assert [e.ok for e in got][3:5] == [False, False]
        assert "bridge" in got[3].message and "not a ValveDesign" in got[4].message
        for d, e in zip(designs, got, strict=True):
            if not isinstance(d, ValveDesign) or not e.ok:
                continue
            alone = evaluate_designs([d], temperature=temp)[0]
            assert dataclasses.replace(e, metrics={}) == dataclasses.replace(alone,
                                                                              metrics={})
            assert json.dumps(e.metrics) == json.dumps(alone.metrics)
            ref = modal_stability(d, temperature=temp)
            assert e.stability == float(np.min(ref.damping_ratios))
            assert e.max_real == float(np.max(ref.eigenvalues.real))
