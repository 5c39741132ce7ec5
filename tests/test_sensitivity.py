"""Tests of flowdivider.studies.sensitivity (House of Quality), its command and its figure.

What is proved, and against what:

* the 0-4 binning rule on synthetic sensitivity matrices whose answers follow from the
  documented half-decade edges, plus its invariances (hypothesis);
* OAT on power laws ``F = c prod x_i^e_i``, whose elasticities are the exponents: the
  central difference is exact for exponents 0, 1 and 2 (``((1+h)^2 - (1-h)^2)/(2h) = 2``),
  so ``F = a x^2 y`` must give 2 and 1 to rounding; the one-sided fallback gives
  ``(1 - (1-h)^2)/h = 2 - h`` exactly;
* every registered method's own sample/analyse pair on a power law, whose elasticities
  are its exponents, and the registry's refusal of an unknown name;
* Morris and Sobol' through the wrapper on a linear model (exact elementary effects,
  closed-form total indices) and on the Ishigami function, against SALib's own
  regression values (SALib ``tests/test_regression.py``: ``mu_star`` of ``x2`` =
  7.875; ``ST`` = [0.55, 0.44, 0.24] with atol 5e-2, rtol 1e-1);
* the valve model (scipy reference backend, 5 evaluations): the signs the physics and
  the paper's Table 4 trend demand;
* the comparison with Table 1, the JSON/CSV/text/figure outputs and the command's
  exit statuses.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import spearmanr

from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.studies.objectives import OBJECTIVE_NAMES
from flowdivider.studies.paperdata import HOQ_PARAMETERS, TABLE1
from flowdivider.studies.sensitivity import (
    ABSOLUTE_EDGES,
    METHOD_REGISTRY,
    METHODS,
    RELATIVE_EDGES,
    PowerLaw,
    Problem,
    compare_scores,
    evaluate_many,
    get_method,
    house_of_quality,
    paper_scores,
    score_matrix,
)

# ------------------------------------------------------------------ binning rule


def test_relative_rule_known_answers():
    # ratios to the row maximum 1, 0.5, 0.1, 0.05, 0.01, 0.005, 0 against the edges
    # 10^-0.5, 10^-1, 10^-1.5, 10^-2 (scores 4..1): 4, 4, 3, 2, 1, 0, 0
    S = [[10.0, -5.0, 1.0, 0.5, 0.1, 0.05, 0.0],
         [0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
    got = score_matrix(S)
    assert got.tolist()[0] == [4, 4, 3, 2, 1, 0, 0]
    # a row with a single non-zero effect above the floor: that effect scores 4
    assert got.tolist()[1] == [4, 0, 0, 0, 0, 0, 0]
    assert got.dtype.kind == "i"


def test_relative_rule_edges_are_inclusive():
    e = RELATIVE_EDGES
    S = [[1.0, e[0], e[1], e[2], e[3], e[3] * 0.99]]
    assert score_matrix(S).tolist() == [[4, 4, 3, 2, 1, 0]]


def test_absolute_rule_known_answers():
    # |S| 2, 0.5, 0.2, 0.05, 0.01 against 1, 0.316, 0.1, 0.0316: 4, 3, 2, 1, 0
    S = [[2.0, -0.5, 0.2, 0.05, 0.01], [1.0, *ABSOLUTE_EDGES[1:], 0.0]]
    assert score_matrix(S, "absolute").tolist() == [[4, 3, 2, 1, 0], [4, 3, 2, 1, 0]]


def test_floor_and_nan():
    # every |S| below the noise floor: all 0, not a 4 for the largest noise
    assert score_matrix([[5e-4, 1e-5]]).tolist() == [[0, 0]]
    # a NaN cell (not estimable) scores 0 and does not disturb the row maximum
    assert score_matrix([[np.nan, 2.0, 0.3]]).tolist() == [[0, 4, 3]]
    assert score_matrix([[0.5, 0.05]], floor=0.1).tolist() == [[4, 0]]


def test_custom_edges_and_bad_input():
    assert score_matrix([[1.0, 0.6, 0.3, 0.15, 0.05]],
                        edges=(0.8, 0.5, 0.2, 0.1)).tolist() == [[4, 3, 2, 1, 0]]
    for bad in (dict(rule="median"), dict(edges=(0.1, 0.2, 0.3, 0.4)),
                dict(edges=(1.0, 0.5)), dict(floor=-1.0)):
        with pytest.raises(ParameterError):
            score_matrix([[1.0]], **bad)
    with pytest.raises(ParameterError):
        score_matrix([1.0, 2.0])


# magnitudes far from underflow: k * 5e-324 rounding to 0 is not the rule's business
_values = st.one_of(st.just(0.0), st.floats(1e-200, 1e3), st.floats(-1e3, -1e-200))
_rows = st.lists(_values, min_size=1, max_size=8)


@settings(max_examples=60, deadline=None)
@given(_rows, st.floats(1e-3, 1e3))
def test_relative_rule_is_scale_and_sign_invariant(row, k):
    # the relative rule depends only on |S| / max |S| (floor off)
    a = score_matrix([row], floor=0.0)
    b = score_matrix([[-k * v for v in row]], floor=0.0)
    assert a.tolist() == b.tolist()


@settings(max_examples=60, deadline=None)
@given(_rows, st.sampled_from(["relative", "absolute"]))
def test_scores_are_monotone_in_magnitude(row, rule):
    s = score_matrix([row], rule)[0]
    order = np.argsort(np.abs(row), kind="stable")
    assert np.all(np.diff(s[order]) >= 0)
    assert s.min() >= 0 and s.max() <= 4


# ------------------------------------------------------------ OAT, analytic stand-in


def test_oat_power_law_exact_elasticities():
    # F1 = 3 x^2 y, F2 = 5 y, F3 = x z^2: elasticities (2, 1, 0), (0, 1, 0), (1, 0, 2)
    f = PowerLaw(("x", "y", "z"), ((2, 1, 0), (0, 1, 0), (1, 0, 2)), (3.0, 5.0, 1.0))
    h = house_of_quality(method="oat", func=f, nominal={"x": 2.0, "y": 0.7, "z": 1.3},
                         parameters=("x", "y", "z"), objectives=("F1", "F2", "F3"),
                         rel_step=0.1, workers=1)
    # central differences are exact for exponents 0-2; only rounding remains
    np.testing.assert_allclose(h.sensitivities, [[2, 1, 0], [0, 1, 0], [1, 0, 2]],
                               rtol=0, atol=1e-12)
    assert h.n_evaluations == 7 and not h.failures and not h.missing
    assert h.scores.tolist() == [[4, 4, 0], [0, 4, 0], [4, 0, 4]]
    # the steps used are x0 (1 +- h)
    assert h.bounds["x"] == pytest.approx((1.8, 2.2))
    # the result is frozen
    with pytest.raises(dataclasses.FrozenInstanceError):
        h.method = "sobol"
    with pytest.raises(ValueError):
        h.scores[0, 0] = 1


def _square_below(values):
    """F = x^2, refused (raises) above x = 2.1: the +h side fails at x0 = 2."""
    if values["x"] > 2.1:
        raise ParameterError(f"x = {values['x']} is outside the accepted range (0, 2.1]")
    return (values["x"] ** 2,)


def test_oat_failure_is_reported_and_one_sided_difference_used():
    h = house_of_quality(func=_square_below, nominal={"x": 2.0}, parameters=("x",),
                         objectives=("F",), rel_step=0.1, workers=1)
    # backward difference of x^2: (1 - (1-h)^2)/h = 2 - h, exactly
    assert h.sensitivities[0, 0] == pytest.approx(1.9, abs=1e-12)
    assert len(h.failures) == 1
    assert h.failures[0].values == {"x": pytest.approx(2.2)}
    assert "outside the accepted range" in h.failures[0].message
    d = h.to_dict()
    assert d["n_failed"] == 1 and d["failures"][0]["message"]


def _always_fails(values):
    raise ParameterError("refused")


def test_missing_cell_and_failing_nominal():
    def both_sides_fail(values):
        if values["x"] != 2.0:
            raise ParameterError("refused")
        return (4.0,)

    h = house_of_quality(func=both_sides_fail, nominal={"x": 2.0}, parameters=("x",),
                         objectives=("F",), workers=1)
    assert math.isnan(h.sensitivities[0, 0]) and h.scores[0, 0] == 0
    assert h.missing == (("F", "x"),)
    assert h.to_dict()["sensitivities"] == [[None]]
    from flowdivider.errors import SolverError

    with pytest.raises(SolverError, match="nominal"):
        house_of_quality(func=_always_fails, nominal={"x": 1.0}, parameters=("x",),
                         objectives=("F",), workers=1)


# ------------------------------------------- each method's sample/analyse pair

_E = np.array(((2, 1, 0), (0, 1, 0.5), (1, -1, 2)), float)
_H = 1e-3
#: |S - e| allowed at h = 1e-3 (elasticities of order 1; the 0-4 bins are half a
#: decade wide, so all of these are far inside one bin):
#: oat: the central-difference remainder e (e-1) (e-2) h^2 / 6, at most h^2 here (e = -1);
#: morris: first order in h: the other parameters sit up to +-h off nominal and the
#:   grid step is 4h/3, so |S - |e|| <= (sum |e| + |e - 1|) h ~ 4h;
#: sobol: the same O(h) non-linearity plus the Saltelli/Jansen estimator's error with
#:   256 scrambled Sobol' base samples on a model that is additive to O(h): 1e-2.
_TOLERANCE = {"oat": 2 * _H**2, "morris": 4 * _H, "sobol": 1e-2}


@pytest.mark.parametrize("name", list(METHOD_REGISTRY))
def test_each_method_recovers_power_law_elasticities(name):
    # F1 = 3 x^2 y, F2 = 5 y z^0.5, F3 = x z^2 / y: the elasticities are the exponents
    f = PowerLaw(("x", "y", "z"), tuple(map(tuple, _E)), (3.0, 5.0, 1.0))
    x0 = {"x": 2.0, "y": 0.7, "z": 1.3}
    m = get_method(name)
    assert m.name == name
    problem = Problem.around(x0, _H)
    n = m.check_n(None)
    X = m.sample(problem, n, 3)
    assert X.shape[1] == 3
    Y = np.array([f(row) for row in problem.rows(X)])
    S, details = m.analyse(problem, X, Y, np.array(f(x0)), 3)
    assert S.shape == _E.shape
    np.testing.assert_allclose(np.abs(S), np.abs(_E), rtol=0, atol=_TOLERANCE[name])
    # a parameter an objective does not depend on has no effect at all, exactly
    assert np.all(S[_E == 0] == 0)
    if name == "oat":  # OAT keeps the sign of the effect
        assert np.all(np.sign(S) == np.sign(_E))


def _linear_stub(values):
    return (values["x"],)


def test_unknown_method_is_refused_naming_the_choices():
    assert METHODS == tuple(METHOD_REGISTRY) == ("oat", "morris", "sobol")
    with pytest.raises(ParameterError, match="'fourier' is not one of oat, morris, sobol"):
        get_method("fourier")
    with pytest.raises(ParameterError, match="oat, morris, sobol"):
        house_of_quality(method="fourier", func=_linear_stub, nominal={"x": 1.0},
                         parameters=("x",), objectives=("F",), workers=1)


# ------------------------------------------------- Morris / Sobol' via the wrapper

_A = (2.0, -1.0, 0.5)
_X0 = {"x1": 1.0, "x2": 2.0, "x3": 4.0}


def _linear(values):
    """F = 10 + 2 x1 - x2 + 0.5 x3 (F0 = 12 at _X0); elasticity a_i x0_i / F0."""
    return (10.0 + sum(a * values[k] for a, k in zip(_A, ("x1", "x2", "x3"), strict=True)),)


def test_morris_linear_model_exact():
    h = house_of_quality(method="morris", func=_linear, nominal=_X0,
                         parameters=tuple(_X0), objectives=("F",), n=10, seed=3,
                         workers=1)
    F0 = 12.0
    expected = [abs(a) * x / F0 for a, x in zip(_A, _X0.values(), strict=True)]
    # every elementary effect of a linear model is exactly a_i (x_hi - x_lo)
    np.testing.assert_allclose(h.sensitivities[0], expected, rtol=1e-9)
    np.testing.assert_allclose(h.details["mu_normalised"][0],
                               [a * x / F0 for a, x in zip(_A, _X0.values(), strict=True)],
                               rtol=1e-9)
    np.testing.assert_allclose(h.details["sigma"][0], 0.0, atol=1e-9)
    assert h.n_evaluations == 1 + 10 * 4


def test_sobol_linear_model_indices():
    bounds = {"x1": (0.5, 1.5), "x2": (1.0, 3.0), "x3": (3.0, 6.0)}
    h = house_of_quality(method="sobol", func=_linear, nominal=_X0, bounds=bounds,
                         parameters=tuple(_X0), objectives=("F",), n=1024, seed=2,
                         workers=1)
    w = np.array([hi - lo for lo, hi in bounds.values()])
    v = (np.array(_A) * w) ** 2  # variance shares a_i^2 w_i^2 / 12
    # closed-form ST of an additive model = first-order index = share of variance;
    # tolerance: Saltelli-2010 estimator with N = 1024 scrambled Sobol' points
    np.testing.assert_allclose(h.details["ST"][0], v / v.sum(), atol=0.03)
    expected = [abs(a) * x / 12.0 for a, x in zip(_A, _X0.values(), strict=True)]
    np.testing.assert_allclose(h.sensitivities[0], expected, rtol=0.05)


def _ishigami(values):
    """Ishigami & Homma (1990), a = 7, b = 0.1 (SALib.test_functions.Ishigami)."""
    x1, x2, x3 = values["x1"], values["x2"], values["x3"]
    return (math.sin(x1) + 7.0 * math.sin(x2) ** 2 + 0.1 * x3**4 * math.sin(x1),)


_PI_BOUNDS = {k: (-math.pi, math.pi) for k in ("x1", "x2", "x3")}


def test_morris_ishigami_salib_regression_value():
    h = house_of_quality(method="morris", func=_ishigami,
                         nominal={"x1": 1.0, "x2": 1.0, "x3": 1.0}, bounds=_PI_BOUNDS,
                         parameters=("x1", "x2", "x3"), objectives=("F",), n=50, seed=7,
                         workers=1)
    # SALib tests/test_regression.py (TestMorris): mu_star of x2 = 7.875, rtol 1e-5.
    # On the 4-level grid every x2 step is between sin^2 = 0 and 3/4:
    # 7 * 3/4 / (2/3) = 7.875 for any seed.
    assert h.details["mu_star"][0, 1] == pytest.approx(7.875, rel=1e-5)


def test_sobol_ishigami_salib_regression_values():
    h = house_of_quality(method="sobol", func=_ishigami,
                         nominal={"x1": 1.0, "x2": 1.0, "x3": 1.0}, bounds=_PI_BOUNDS,
                         parameters=("x1", "x2", "x3"), objectives=("F",), n=2048, seed=1,
                         workers=1)
    # SALib tests/test_regression.py (test_regression_sobol): ST = [0.55, 0.44, 0.24],
    # atol 5e-2, rtol 1e-1 (analytic: 0.5576, 0.4424, 0.2437)
    np.testing.assert_allclose(h.details["ST"][0], [0.55, 0.44, 0.24], atol=5e-2, rtol=1e-1)
    np.testing.assert_allclose(h.details["S1"][0], [0.31, 0.44, 0.00], atol=5e-2, rtol=1e-1)


def test_process_pool_matches_serial_and_reports_failures():
    # x^0.5 of a negative x is NaN: a non-finite result, reported, not a crash
    f = PowerLaw(("x", "y"), ((0.5, 1.0), (2.0, 0.0)))
    rows = [{"x": 4.0, "y": 2.0}, {"x": -1.0, "y": 1.0}, {"x": 9.0, "y": 1.0}]
    serial = evaluate_many(f, rows, 2, workers=1)
    pooled = evaluate_many(f, rows, 2, workers=2)
    assert serial == pooled
    assert serial[0] == ((4.0, 16.0), "") and serial[2] == ((3.0, 81.0), "")
    assert serial[1][0] is None and "non-finite" in serial[1][1]


def test_progress_lines_go_to_stderr(capsys):
    f = PowerLaw(("x", "y"), ((1.0, 2.0),))
    house_of_quality(func=f, nominal={"x": 1.0, "y": 2.0}, parameters=("x", "y"),
                     objectives=("F",), workers=1, progress=True)
    out, err = capsys.readouterr()
    assert out == ""
    # the nominal point, then the 2 D = 4 OAT rows (the last line is never throttled)
    assert "sensitivity: 1/1 evaluations" in err and "sensitivity: 4/4 evaluations" in err


def _die(values):
    """Kills the worker process that runs it (a crash no exception handler sees)."""
    import os

    os._exit(3)


def test_runner_is_used_and_a_dead_worker_is_a_recorded_failure():
    from flowdivider.optimize.runners import make_runner

    f = PowerLaw(("x", "y"), ((0.5, 1.0), (2.0, 0.0)))
    rows = [{"x": float(k), "y": 2.0} for k in range(1, 9)]
    with make_runner(2) as runner:
        assert evaluate_many(f, rows, 2, runner=runner) == evaluate_many(f, rows, 2,
                                                                         workers=1)
        # a dead worker: every row it left unanswered is a failure with the reason
        lost = evaluate_many(_die, rows, 1, runner=runner)
        assert all(v is None and "BrokenProcessPool" in msg for v, msg in lost)
        # the runner recovers: the same house on it as in this process
        kw = dict(func=f, nominal={"x": 4.0, "y": 2.0}, parameters=("x", "y"),
                  objectives=("F1", "F2"), method="morris", n=4, seed=2)
        pooled = house_of_quality(runner=runner, **kw)
    serial = house_of_quality(workers=1, **kw)
    np.testing.assert_array_equal(pooled.sensitivities, serial.sensitivities)
    assert pooled.settings["workers"] == 2


# ------------------------------------------------------------- paper comparison


def test_table1_agrees_with_itself_and_with_a_shifted_copy():
    objs = OBJECTIVE_NAMES
    ref = np.array([TABLE1[o] for o in objs])
    ag = compare_scores(ref, objs, HOQ_PARAMETERS)
    assert ag.n_cells == 28
    assert ag.spearman == pytest.approx(1.0) and ag.within_one == 1.0 and ag.exact == 1.0
    # a monotone change of every score keeps the rank correlation at 1
    ag2 = compare_scores(np.minimum(ref + 1, 4), objs, HOQ_PARAMETERS)
    assert ag2.spearman == pytest.approx(
        spearmanr(np.minimum(ref + 1, 4).ravel(), ref.ravel()).statistic)
    assert ag2.within_one == 1.0 and ag2.exact < 1.0
    # a constant row has no rank correlation: None, not NaN
    flat = ref.copy()
    flat[0] = 2
    assert compare_scores(flat, objs, HOQ_PARAMETERS).per_objective[objs[0]] is None
    # cells the paper does not have
    assert paper_scores(("stability", "other"), ("r", "h_g")) == ((4, None), (None, None))
    assert compare_scores([[1]], ("other",), ("r",)) is None


def _table1_power_law():
    """Elasticities placed mid-bin for Table 1's scores: 1 for a 4 (every row has one,
    so it is the row maximum), 10^((s - 4)/2 - 1/4) for s = 1-3, 0 for 0; the
    relative rule must then return Table 1 exactly."""
    exps = tuple(tuple(1.0 if s == 4 else 10 ** ((s - 4) / 2 - 0.25) if s else 0.0
                       for s in TABLE1[o]) for o in OBJECTIVE_NAMES)
    return PowerLaw(HOQ_PARAMETERS, exps)


def test_outputs_of_a_computed_house(tmp_path):
    design = ValveDesign()
    h = house_of_quality(design, func=_table1_power_law(), workers=1, rel_step=0.01)
    # central differences of x^e: exact to O(h^2) relative -> Table 1 recovered
    assert h.scores.tolist() == [list(TABLE1[o]) for o in OBJECTIVE_NAMES]
    assert h.agreement.spearman == pytest.approx(1.0) and h.agreement.within_one == 1.0
    d = h.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["objectives"] == list(OBJECTIVE_NAMES)
    assert d["parameters"] == list(HOQ_PARAMETERS)
    assert all(isinstance(v, int) and 0 <= v <= 4 for row in d["scores"] for v in row)
    assert d["paper_table1"] == [list(TABLE1[o]) for o in OBJECTIVE_NAMES]
    assert d["weights"]["stability"] == "D"
    for k in ("sensitivities", "agreement", "rule", "nominal", "failures"):
        assert k in d
    lines = h.to_csv(tmp_path / "h.csv").read_text().splitlines()
    assert lines[0] == "objective,weight,parameter,sensitivity,score,paper_score"
    assert len(lines) == 1 + 28
    assert lines[-1].startswith("stability,D,trim,")
    text = h.to_text()
    assert "stability           D" in text and "4 / 4" in text and "Spearman" in text
    from flowdivider.plots.hoq_plots import plot_hoq

    for name in ("h.png", "h.svg"):
        p = plot_hoq(h, tmp_path / name)
        assert p.stat().st_size > 1000
    assert (tmp_path / "h.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ParameterError):
        plot_hoq(h, tmp_path / "h.jpg")


@pytest.mark.parametrize("kwargs", [
    dict(method="fast"), dict(rel_step=0.0), dict(rel_step=1.0), dict(rel_step=True),
    dict(parameters=("r", "nope")), dict(parameters=()), dict(parameters=("r", "r")),
    dict(workers=0), dict(seed=-1), dict(method="sobol", n=100), dict(method="morris", n=1),
    dict(backend="julia"), dict(rule="max"),
    dict(method="morris", bounds={"r": (0.02, 0.03)}),
])
def test_bad_options_raise_parameter_error(kwargs):
    with pytest.raises(ParameterError):
        house_of_quality(**kwargs)


def test_custom_function_needs_nominal_values():
    with pytest.raises(ParameterError, match="nominal"):
        house_of_quality(func=_linear, parameters=("x1",), objectives=("F",))
    with pytest.raises(ParameterError, match="non-zero"):
        house_of_quality(func=_linear, nominal={"x1": 0.0}, parameters=("x1",),
                         objectives=("F",))


# ---------------------------------------------------------------- the real valve


def test_valve_oat_physical_signs():
    # reference backend, 5 evaluations (~3 s)
    h = house_of_quality(parameters=("dPt", "PoPt"), backend="scipy", workers=1)
    # the drop in the loaded branch is a part of dPt: it grows about in proportion
    assert 0.5 < h.sensitivity("pressure_loss", "dPt") < 1.5
    assert h.failures == () and h.n_evaluations == 5
    assert np.isfinite(h.sensitivity("steady_state_error", "PoPt"))


def test_larger_fixed_orifice_share_narrows_the_friction_dead_band():
    # A larger share of the drop across the fixed orifices gives the pilot a stronger
    # signal per unit flow error, so the same breakaway force holds a smaller error: the
    # dead band shrinks (the paper's Table 4 trend with dP_fixed).  Since 0.2 (LuGre
    # friction, docs/model.md 2.6) the standard test's simulated %E_ss is where the
    # spool stopped INSIDE that band after the transient's overshoot; it is not monotone
    # in PoPt (measured 0.036 / 0.059 / 0.071 % at PoPt 0.7 / 0.886 / 0.95, inside bands
    # of +-0.130 / 0.102 / 0.096 %), so the House of Quality's sign for it is not pinned.
    from flowdivider.deadband import steady_state

    half = [steady_state(ValveDesign(PoPt=v)).stick_band_percent[1] for v in (0.7, 0.886, 0.95)]
    assert half[0] > half[1] > half[2] > 0


def test_valve_design_validation_is_a_reported_failure():
    # Fo = 0.95: the +10 % variant, Fo = 1.045, is refused by ValveDesign
    h = house_of_quality(ValveDesign(Fo=0.95), parameters=("Fo",), backend="scipy",
                         workers=1)
    assert len(h.failures) == 1 and "Fo = 1.045" in h.failures[0].message
    assert np.all(np.isfinite(h.sensitivities))  # one-sided difference instead


# -------------------------------------------------------------------- command


def test_cli_json_and_files(tmp_path, capsys):
    rc = main(["sensitivity", "--json", "--parameters", "dPt", "--backend", "scipy",
               "--workers", "1", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    d = json.loads(out)
    assert d["objectives"] == list(OBJECTIVE_NAMES)
    assert d["parameters"] == ["dPt"]
    assert len(d["scores"]) == 4 and all(len(r) == 1 for r in d["scores"])
    assert d["paper_table1"] == [[4], [4], [4], [3]]
    for name in ("hoq.csv", "hoq.png", "hoq.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert json.loads((tmp_path / "hoq.json").read_text())["scores"] == d["scores"]


@pytest.mark.parametrize("argv", [
    ["--method", "fourier"], ["--rel-step", "0"], ["--rel-step", "-0.1"],
    ["--rel-step", "1.5"], ["--workers", "0"], ["--workers", "-2"], ["--n", "0"],
    ["--parameters", "r,zz"], ["--method", "sobol", "--n", "100"], ["--n", "8"],
])
def test_cli_bad_options_exit_2(argv, capsys):
    args = ["sensitivity", *argv]
    if "--workers" not in argv:
        args += ["--workers", "1"]  # never start a pool for a refused command
    rc = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("error:")
