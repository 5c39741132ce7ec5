"""Tests of flowdivider.studies.calibrate: the rig calibration against Tables 4-5.

Four kinds of reference: hand-made rows and Jacobians whose residuals and standard
errors are computed by hand; a linear stand-in for the simulation (monkeypatched
``simulate_row``) whose exact optimum is known, to check which rows the fit uses and
which parameters get a standard error; the static force balance of a stuck spool (the
dead band's edges, which the simulated rig spool must stop at); and synthetic "paper"
rows produced by the valve model itself with known parameters, fitted back (noise free,
so only the solver's tolerance separates the fit from the truth).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.studies import calibrate as cal_mod
from flowdivider.studies.calibrate import (
    BOUNDS,
    DEFAULTS,
    FITTED,
    PARAMS,
    SIGMA_ESS,
    RowResult,
    calibrate,
    grid_start,
    rig_dead_band,
    simulate_row,
    split_holdout,
    standard_errors,
    volume_factor_effect,
)
from flowdivider.studies.paperdata import TABLE4, TABLE5, RigRow

ROWS = TABLE4 + TABLE5


def _rr(row: RigRow, ess: float, ecudy: float = -4e-4) -> RowResult:
    return RowResult(row, ess, ecudy, True)


# ---------------------------------------------------------------------------------------
# residuals, hold-out split, standard errors: by hand
# ---------------------------------------------------------------------------------------


def test_residuals_are_ess_differences_over_sigma():
    # Table 4 rows measure 1.23, 0.87, 0.73 %; simulated 1.43, 0.87, 0.53 % ->
    # (+0.2, 0, -0.2) / 0.1 % = (+2, 0, -2)
    assert SIGMA_ESS == 0.1
    res = [_rr(TABLE4[0], 1.43), _rr(TABLE4[1], 0.87), _rr(TABLE4[2], 0.53)]
    np.testing.assert_allclose(cal_mod._residuals(res), [2.0, 0.0, -2.0], atol=1e-12)


def test_split_holdout():
    fit, held = split_holdout(ROWS, (4,))
    assert held == (ROWS[4],) and len(fit) == 5 and ROWS[4] not in fit
    assert fit == ROWS[:4] + ROWS[5:]  # order kept
    fit, held = split_holdout(ROWS, ())
    assert fit == ROWS and held == ()
    with pytest.raises(ParameterError, match="holdout index 6 is outside"):
        split_holdout(ROWS, (6,))
    with pytest.raises(ParameterError, match="no row to fit"):
        split_holdout(ROWS[:2], (0, 1))


def test_standard_errors_by_hand():
    # J = [[1, 0], [0, 2], [0, 0]], cost 1.5: s^2 = 2 * 1.5 / (3 - 2) = 3,
    # (J^T J)^-1 = diag(1, 1/4) -> se = (sqrt(3), sqrt(3)/2)
    J = np.array([[1.0, 0.0], [0.0, 2.0], [0.0, 0.0]])
    np.testing.assert_allclose(standard_errors(J, 1.5, np.array([True, True])),
                               [math.sqrt(3.0), math.sqrt(3.0) / 2], rtol=1e-12)
    # the second parameter at its bound: no standard error, and one more degree of
    # freedom for the first: s^2 = 3 / 2, se = sqrt(1.5)
    se = standard_errors(J, 1.5, np.array([True, False]))
    assert se[0] == pytest.approx(math.sqrt(1.5), rel=1e-12) and math.isnan(se[1])
    # no degrees of freedom left, or nothing free: all NaN
    assert np.isnan(standard_errors(J[:2], 1.5, np.array([True, True]))).all()
    assert np.isnan(standard_errors(J, 1.5, np.array([False, False]))).all()
    # a singular J^T J gives NaN, not an exception
    Js = np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 2.0]])
    assert np.isnan(standard_errors(Js, 1.0, np.array([True, True]))).all()


def test_elasticities_by_hand():
    row = TABLE4[0]
    base, r = _rr(row, 1.0, -2e-4), _rr(row, 1.2, -1.8e-4)
    el = cal_mod._elasticities(base, r, 0.2)
    # (1.2 - 1)/1/0.2 = 1; |E_CUDY| (1.8 - 2)/2/0.2 = -0.5
    assert el["ess_percent"] == pytest.approx(1.0, rel=1e-12)
    assert el["ecudy"] == pytest.approx(-0.5, rel=1e-12)
    assert math.isnan(cal_mod._elasticities(_rr(row, 0.0), r, 0.2)["ess_percent"])


# ---------------------------------------------------------------------------------------
# the fit, with a linear stand-in for the simulation
# ---------------------------------------------------------------------------------------


def _linear_ess(row: RigRow, v: dict) -> float:
    """A stand-in for the model, linear in the three parameters with row-dependent
    coefficients (independent over any five of the six rows)."""
    return (v["friction_scale"] * row.dP_L / 1e6 + v["pilot_fraction"] * 1e6 / row.dP_fixed
            + v["volume_factor"] * row.dP_fixed * row.dP_L / 1e12)


class FakeSim:
    """Records every call; ``simulate_row``'s signature."""

    def __init__(self):
        self.calls: list[tuple[RigRow, dict | None]] = []

    def __call__(self, row, values=None, *, design=None, backend="fast", phi_frac=0.5):
        self.calls.append((row, values))
        return _rr(row, _linear_ess(row, {**DEFAULTS, **(values or {})}))


def _rows_with(truth: dict, rows=ROWS) -> tuple[RigRow, ...]:
    return tuple(dataclasses.replace(r, ess_percent=_linear_ess(r, {**DEFAULTS, **truth}))
                 for r in rows)


TRUTH = {"friction_scale": 2.0, "pilot_fraction": 0.5, "volume_factor": 3.0}


def test_linear_fit_recovers_the_truth_and_never_simulates_the_held_out_row(monkeypatch):
    fake = FakeSim()
    monkeypatch.setattr(cal_mod, "simulate_row", fake)
    rows = _rows_with(TRUTH)
    c = calibrate(rows, holdout=(4,), params=PARAMS, max_nfev=200)
    # an exact linear model with no noise: the optimum is the truth (to the solver's
    # xtol 1e-8 relative) and the cost vanishes
    for k, v in TRUTH.items():
        assert c.values[k] == pytest.approx(v, rel=1e-5), k
    assert c.cost < 1e-10
    assert c.holdout_rows == (rows[4],) and rows[4] not in c.fitted_rows
    # during the fit the held-out row is never simulated; afterwards it is, twice
    # (before with the defaults, after with the fitted values), as a prediction
    n_fit = len(fake.calls) - 2 * len(rows)
    assert n_fit > 0
    assert all(row is not rows[4] for row, _ in fake.calls[:n_fit])
    assert [v for row, v in fake.calls[n_fit:] if row is rows[4]] == [None, c.values]
    assert len(c.before) == len(c.after) == len(rows)
    assert c.after[4].ess_percent == pytest.approx(rows[4].ess_percent, rel=1e-5)


def test_held_out_measurement_does_not_move_the_fit(monkeypatch):
    monkeypatch.setattr(cal_mod, "simulate_row", FakeSim())
    rows = _rows_with(TRUTH)
    wild = rows[:4] + (dataclasses.replace(rows[4], ess_percent=99.0),) + rows[5:]
    a = calibrate(rows, holdout=(4,), params=PARAMS, max_nfev=50)
    b = calibrate(wild, holdout=(4,), params=PARAMS, max_nfev=50)
    assert a.values == b.values and a.cost == b.cost
    # fitted, the wild row does move it
    c = calibrate(wild, holdout=(), params=PARAMS, max_nfev=50)
    assert c.values != a.values


def test_standard_error_only_for_parameters_off_their_bounds(monkeypatch):
    monkeypatch.setattr(cal_mod, "simulate_row", FakeSim())
    # the truth's pilot fraction (3) lies above its bound (2): the fit stops there
    truth = {**TRUTH, "pilot_fraction": 3.0}
    assert truth["pilot_fraction"] > BOUNDS["pilot_fraction"][1]
    rows = _rows_with(truth)
    # a little scatter, so that the residual variance (and the standard errors) is not 0
    rows = tuple(dataclasses.replace(r, ess_percent=r.ess_percent + 0.01 * (-1) ** i)
                 for i, r in enumerate(rows))
    c = calibrate(rows, holdout=(4,), params=PARAMS, max_nfev=200)
    assert c.values["pilot_fraction"] == pytest.approx(BOUNDS["pilot_fraction"][1], rel=1e-6)
    assert math.isnan(c.stderr["pilot_fraction"])
    for k in ("friction_scale", "volume_factor"):
        assert BOUNDS[k][0] < c.values[k] < BOUNDS[k][1]
        assert math.isfinite(c.stderr[k]) and c.stderr[k] > 0, k


def test_fit_of_some_parameters_keeps_the_others_at_their_defaults(monkeypatch):
    fake = FakeSim()
    monkeypatch.setattr(cal_mod, "simulate_row", fake)
    rows = _rows_with({"friction_scale": 1.7})
    c = calibrate(rows, params=("friction_scale",), max_nfev=50)
    assert set(c.values) == set(c.stderr) == {"friction_scale"}
    assert c.values["friction_scale"] == pytest.approx(1.7, rel=1e-6)
    assert all(set(v or {}) <= {"friction_scale"} for _, v in fake.calls)


@pytest.mark.parametrize("params", [("nope",), (), ("friction_scale", "friction_scale")])
def test_bad_params_refused(params):
    with pytest.raises(ParameterError, match="params"):
        calibrate(params=params)


def test_grid_start_picks_the_lowest_cost_grid_point():
    # residual (x0 - 0.3, x1 - 1.2): on the grid {0, 0.2, 0.5} x {1, 2} the nearest
    # point is (0.2, 1) with cost 0.5 (0.1^2 + 0.2^2) = 0.025, by hand
    def fun(x):
        return np.array([x[0] - 0.3, x[1] - 1.2])

    x, c = grid_start(fun, ("a", "b"), {"a": (0.0, 0.2, 0.5), "b": (1.0, 2.0)})
    np.testing.assert_allclose(x, [0.2, 1.0])
    assert c == pytest.approx(0.025, rel=1e-12)


def test_fit_escapes_a_local_minimum_through_the_grid(monkeypatch):
    # |k - 1| - 0.5 has two zeros (k = 0.5 and 1.5) and a local maximum at 1; a start
    # at 1 (the default) sits on it, the grid puts the start near the zero at 0.5
    # (grid points 0.5 exactly): the fit lands on a zero of the residual
    def fake(row, values=None, **kw):
        k = {**DEFAULTS, **(values or {})}["friction_scale"]
        return _rr(row, row.ess_percent + SIGMA_ESS * (abs(k - 1.0) - 0.5))

    monkeypatch.setattr(cal_mod, "simulate_row", fake)
    c = calibrate(ROWS, params=("friction_scale",), max_nfev=50)
    assert c.cost < 1e-12
    assert min(abs(c.values["friction_scale"] - 0.5), abs(c.values["friction_scale"] - 1.5)
               ) < 1e-6
    assert c.start is not None and c.grid_cost == pytest.approx(0.0, abs=1e-12)


def test_default_fit_is_friction_and_pilot_line_only():
    # volume_factor is not identifiable from %E_ss with stick-slip friction (module doc)
    assert FITTED == ("friction_scale", "pilot_fraction")
    assert set(FITTED) < set(PARAMS)


def test_ecudy_guo_is_the_negative_of_eq12_as_printed():
    rr = RowResult(TABLE4[0], 1.0, 2e-4, True)
    assert rr.ecudy_guo == -2e-4


def test_a_programming_error_is_not_swallowed(monkeypatch):
    # a trial point the model cannot run is a large residual, but a bug must propagate
    def broken(*a, **k):
        raise TypeError("a bug")

    monkeypatch.setattr(cal_mod, "simulate_row", broken)
    with pytest.raises(TypeError, match="a bug"):
        calibrate(max_nfev=3)


# ---------------------------------------------------------------------------------------
# the real model
# ---------------------------------------------------------------------------------------


def test_simulate_row_scales_friction_and_uses_the_rig():
    from flowdivider.scenarios.named import rig_test
    from flowdivider.simulation import simulate

    row = TABLE4[1]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no deprecated rig_test(design=...) any more
        got = simulate_row(row, {"friction_scale": 2.0})
    d = ValveDesign()
    # the whole friction is scaled: lands (F_c, F_s) and shaft glands (F_seal)
    d2 = d.with_values(F_c=2 * d.F_c, F_s=2 * d.F_s, F_seal=2 * d.F_seal)
    ref = simulate(d2, rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs))
    assert got.row is row
    assert got.ess_percent == pytest.approx(ref.metrics["ess_percent"], rel=1e-12)
    assert got.ecudy == pytest.approx(ref.metrics["ecudy"], rel=1e-12)
    assert got.t_end == pytest.approx(float(ref.t[-1]), rel=1e-12)
    # |signed error| is Eq. 8 at 50:50 (both are |dQ_1| + |dQ_2| = |dQ_1 - dQ_2| there)
    assert abs(got.error_percent) == pytest.approx(got.ess_percent, rel=1e-6)
    # the scaling reaches the model: the defaults (8 N breakaway) give another error
    assert got.ess_percent != pytest.approx(simulate_row(row).ess_percent, rel=0.1)


@pytest.mark.parametrize("i", range(6))
def test_rig_spool_stops_at_the_plus_f_edge_of_its_dead_band(i):
    # the slowly driven rig spool sticks as soon as its net force falls to breakaway:
    # the simulated steady error equals the static solve holding +F (the lead measured
    # 4 digits at 154 kPa); 0.01 points is the steadiness tolerance of issue 10
    row = ROWS[i]
    sim = simulate_row(row)
    band = rig_dead_band(row)
    assert sim.steady
    assert band.force == pytest.approx(ValveDesign().F_s + 2 * ValveDesign().F_seal)
    assert sim.error_percent == pytest.approx(band.error_percent[2], abs=0.01)
    assert band.edge_of(sim.error_percent) == "+F"
    # branch 1's load pressure drops: branch 1 transiently gets more flow, so Eq. 12 as
    # printed is positive and Guo's order carries the paper's (negative) sign
    assert sim.ecudy > 0 and sim.ecudy_guo < 0 and row.ecudy < 0


def test_dead_band_centre_ignores_friction_and_width_scales_with_it():
    # the friction-free equilibrium has no friction in it (exact); for a small band the
    # force balance is linear in the error, so the half-width of the band is
    # proportional to F: doubling F doubles it (2 % for the curvature over the band)
    row = TABLE5[1]
    b1, b2 = rig_dead_band(row), rig_dead_band(row, {"friction_scale": 2.0})
    assert b1.free_percent == pytest.approx(b2.free_percent, abs=1e-9)
    assert b1.band_percent[0] < b1.free_percent < b1.band_percent[1]
    w1 = b1.band_percent[1] - b1.band_percent[0]
    w2 = b2.band_percent[1] - b2.band_percent[0]
    assert w2 / w1 == pytest.approx(2.0, rel=0.02)
    assert b2.force == pytest.approx(2.0 * b1.force, rel=1e-12)


def test_volume_factor_does_not_move_a_stuck_spools_error():
    # the spool stops at a static equilibrium, which has no volumes in it: from x1 to
    # x20 plumbing %E_ss moves by less than 1e-3 points (measured 4e-6: the integrators'
    # tolerance), so %E_ss cannot identify volume_factor
    assert volume_factor_effect(ROWS[:3] + ROWS[4:5]) < 1e-3


def _model_rows(truth: dict) -> tuple[RigRow, ...]:
    return tuple(dataclasses.replace(r, ess_percent=simulate_row(r, truth).ess_percent)
                 for r in ROWS)


def test_friction_scale_recovered_from_model_made_rows():
    # rows made by the model with friction_scale = 1.7 (13.6 N breakaway, off the start
    # grid), fitted back: noise free, so the fit lands within the solver's tolerance;
    # 1e-4 relative leaves room for the finite-difference Jacobian (diff_step 1e-2)
    rows = _model_rows({"friction_scale": 1.7})
    c = calibrate(rows, params=("friction_scale",))
    assert c.values["friction_scale"] == pytest.approx(1.7, rel=1e-4)
    assert c.cost < 1e-6
    # the held-out row (Table 5, dP_L 1649 kPa) is predicted as well as it is fitted
    assert c.after[4].ess_percent == pytest.approx(rows[4].ess_percent, abs=1e-3)


def test_friction_and_pilot_line_recovered_from_model_made_rows():
    # the default fit (friction and pilot line) on rows the model made with known
    # values, both off the start grid: friction sets the dead band's width, the pilot
    # line scales the pressures the bridges feel, two patterns over the rows, so both
    # are identified (1 %) and come with standard errors; the held-out row is predicted
    truth = {"friction_scale": 0.7, "pilot_fraction": 0.6}
    rows = _model_rows(truth)
    c = calibrate(rows)
    assert set(c.values) == set(FITTED)
    for k, v in truth.items():
        assert c.values[k] == pytest.approx(v, rel=1e-2), k
    for rr in c.after:
        assert rr.ess_percent == pytest.approx(rr.row.ess_percent, abs=0.01)  # 0.1 sigma
