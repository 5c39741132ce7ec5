"""The compiled summary arithmetic (simulation/_summary_core.py) against independent
numpy computations, and the lazily computed outputs of a result.

Each number of the core has a textbook definition computed here another way: window
means (``np.mean``), the least-squares slope and its standard error (``np.polyfit``
with its covariance: Montgomery & Runger, Sec. 11-4), the peak-to-peak and the
monotone test of the oscillation check.  Tolerances: 1e-12 relative, a few ulps of
sums over at most a thousand samples in a different order.
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from flowdivider import model as m
from flowdivider.errors import ParameterError
from flowdivider.scenarios.named import standard_test
from flowdivider.simulation import _summary_core as sc
from flowdivider.simulation import postprocess as pp
from flowdivider.simulation import simulate
from flowdivider.simulation.result import LazyOutputs, SimulationResult
from flowdivider.simulation.steadiness import projected_drift


def _core(t, Q1, Q2, QS, S, V, s1, s2, windows, horizon):
    """The core on histories laid out as a simulation's (outputs, inputs, states
    arrays, in the model's columns), built from the separate quantities; ``S`` of
    shape (m, 0, 6) skips the states (a verdict)."""
    mr, n = Q1.shape
    OUT = np.full((mr, n, m.N_OUTPUTS), np.nan)  # the columns the core must not read
    OUT[:, :, m.O_QL1], OUT[:, :, m.O_QL2] = Q1, Q2
    UU = np.full((mr, n, m.N_INPUTS), np.nan)
    UU[:, :, m.U_QS] = QS
    Y = np.full((mr, n, m.N_STATES), np.nan)
    Y[:, :, m.S_V] = V
    states = S.shape[1] == n
    if states:
        Y[:, :, pp._STATE_COLUMNS] = S
    res = np.empty((mr, sc.N_COLUMNS))
    sc.summary_core(t, sc.readonly_c(OUT), sc.readonly_c(UU), sc.readonly_c(Y),
                    pp._CORE_COLUMNS, s1, s2, np.asarray(windows, dtype=np.int64),
                    float(horizon), states, res)
    return dict(zip(sc.COLUMNS, res.T, strict=True))


def _random_runs(rng, m=3, n=200):
    t = np.sort(rng.uniform(0.0, 2.0, n))
    t[0] = 0.0
    Q1 = 5e-4 + 1e-6 * rng.standard_normal((m, n))
    Q2 = 5e-4 + 1e-6 * rng.standard_normal((m, n))
    QS = np.full((m, n), 1e-3) + 1e-7 * rng.standard_normal((m, n))
    S = 1e6 * rng.standard_normal((m, n, 6))
    V = 1e-9 * rng.standard_normal((m, n))
    s = np.full(m, 0.5)
    return t, Q1, Q2, QS, S, V, s


def test_window_means_match_numpy():
    rng = np.random.default_rng(1)
    t, Q1, Q2, QS, S, V, s = _random_runs(rng)
    w = (20, 60, 150, 170, 100, 50)
    r = _core(t, Q1, Q2, QS, S, V, s, s, w, 1.0)
    for which, (lo, hi) in (("pre", (20, 60)), ("end", (150, t.size))):
        np.testing.assert_allclose(r[f"{which}_QL1"], Q1[:, lo:hi].mean(axis=1), rtol=1e-12)
        np.testing.assert_allclose(r[f"{which}_QL2"], Q2[:, lo:hi].mean(axis=1), rtol=1e-12)
        np.testing.assert_allclose(r[f"{which}_Qs"], QS[:, lo:hi].mean(axis=1), rtol=1e-12)
        for j, name in enumerate(sc.STATE_COLUMNS):
            np.testing.assert_allclose(r[f"{which}_{name}"], S[:, lo:hi, j].mean(axis=1),
                                       rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(r["v_max"], np.abs(V[:, 170:]).max(axis=1), rtol=0)
    np.testing.assert_allclose(r["qs_min_after"], QS[:, 50:].min(axis=1), rtol=0)
    assert (r["finite"] == 1).all()


def test_drift_is_the_least_squares_slope_and_its_standard_error():
    """``np.polyfit(..., cov="unscaled")`` gives the slope and ``(X'X)^-1``; the standard
    error is ``sqrt(s^2 [(X'X)^-1]_00)`` with ``s^2 = SSR/(n-2)``."""
    rng = np.random.default_rng(2)
    t = np.linspace(1.0, 2.0, 57)
    E = 0.3 + 0.02 * (t - 1.0)[None, :] * np.array([[1.0], [-2.0]]) \
        + 1e-3 * rng.standard_normal((2, t.size))
    drift, se = projected_drift(t, E, 1.5)
    for r in range(2):
        (slope, icpt), cov = np.polyfit(t, E[r], 1, cov="unscaled")
        ssr = float(((E[r] - (slope * t + icpt)) ** 2).sum())
        np.testing.assert_allclose(drift[r], abs(slope) * 1.5, rtol=1e-10)
        np.testing.assert_allclose(se[r], np.sqrt(ssr / (t.size - 2) * cov[0, 0]) * 1.5,
                                   rtol=1e-9)


def test_an_exact_line_has_its_slope_and_no_scatter():
    t = np.linspace(0.0, 1.0, 11)
    drift, se = projected_drift(t, (2.0 - 0.25 * t)[None, :], 4.0)
    assert drift[0] == pytest.approx(1.0, rel=1e-13)  # |-0.25| * 4
    assert se[0] < 1e-14


def test_the_oscillation_shortcuts():
    """A tail inside its floor, a monotone tail and an oscillating one (the detector's
    case): the peak-to-peak and the monotone flag the Python check used to compute."""
    t = np.linspace(0.0, 1.0, 101)
    tail0 = 50
    base = np.full(t.size, 5e-4)
    flat = base.copy()
    ramp = base + 1e-5 * t
    wave = base + 1e-5 * np.sin(40 * t)
    Q1 = np.array([flat, ramp, wave])
    Q2 = np.full_like(Q1, 5e-4)
    QS = np.full_like(Q1, 1e-3)
    S, V, s = np.zeros((3, t.size, 6)), np.zeros_like(Q1), np.full(3, 0.5)
    r = _core(t, Q1, Q2, QS, S, V, s, s, (0, 10, 90, 90, tail0, 20), 0.8)
    e = Q1 - Q2
    np.testing.assert_allclose(r["tail_ptp"], np.ptp(e[:, tail0:], axis=1), rtol=1e-12,
                               atol=1e-20)
    assert r["tail_monotone"].tolist() == [1.0, 1.0, 0.0]  # a constant tail is monotone


def test_a_non_finite_sample_is_flagged_and_refused():
    rng = np.random.default_rng(3)
    t, Q1, Q2, QS, S, V, s = _random_runs(rng, m=2)
    S[1, 7, 3] = np.nan
    r = _core(t, Q1, Q2, QS, S, V, s, s, (20, 60, 150, 170, 100, 50), 1.0)
    assert r["finite"].tolist() == [1.0, 0.0]
    prep = standard_test().prepare(None, None)
    res = simulate(None, standard_test(t_end=prep.t_out[-1]))  # the same grid, fixed
    Y = res.Y.copy()
    Y[400, m.S_PA1] = np.nan
    U, OUT = pp.load_flows(prep, Y)
    with pytest.raises(ParameterError, match="not finite"):
        pp.summaries([prep], Y[None], OUT[None], U[None], "fast", [res.stats],
                     with_metrics=False)
    OUT[300, m.O_QL1] = np.nan
    with pytest.raises(ParameterError, match=r"q_l1\[0, 300\] = nan must be finite"):
        pp.summaries([prep], Y[None], OUT[None], U[None], "fast", [res.stats])


def test_the_result_outputs_are_the_model_and_made_once():
    res = simulate(None, "sync")
    lazy = res.__dict__["_out"]
    assert isinstance(lazy, LazyOutputs)
    out = res.out
    assert res.out is out  # kept
    ref = np.empty(m.N_OUTPUTS)
    dy = np.empty(m.N_STATES)
    for i in range(0, res.t.size, 97):  # the plain-Python model, sample by sample
        m.model_eval(res.Y[i], lazy.p, res.U[i], dy, ref)
        np.testing.assert_allclose(out[i], ref, rtol=1e-12, atol=1e-18)
        # the load law the summary reads is the model's own
        assert m.load_flows_at(res.Y[i], lazy.p, res.U[i]) == pytest.approx(
            (ref[m.O_QL1], ref[m.O_QL2]), rel=1e-14)


def test_a_lazy_result_pickles_compares_and_replaces():
    res = simulate()
    back = pickle.loads(pickle.dumps(res))
    np.testing.assert_array_equal(back.out, res.out)
    assert dataclasses.replace(res, backend="fast").out is res.out
    with pytest.raises(TypeError):  # out stays a required field
        SimulationResult(t=res.t, Y=res.Y, U=res.U, design=res.design,
                         scenario=res.scenario, backend="fast")


def test_histories_that_do_not_fit_the_runs_are_refused():
    """The compiled cores read without bounds checks: every public entry checks the
    shapes first (a review found a batch of 3 rows for 1 run corrupting the heap)."""
    from flowdivider.analysis.metrics import metrics_rows

    prep = standard_test().prepare(None, None)
    res = simulate(None, standard_test(t_end=prep.t_out[-1]))
    U, OUT = pp.load_flows(prep, res.Y)
    Y = res.Y
    for args in ((Y[None].repeat(3, 0), OUT[None], U[None]),  # 3 histories, 1 run
                 (Y[None, :5], OUT[None, :5], U[None, :5]),  # 5 samples, 851 times
                 (Y[None, :, :1], OUT[None], U[None])):  # no spool speed column
        with pytest.raises(ParameterError, match="is needed for 1 runs"):
            pp.summaries([prep], *args, "fast", [res.stats])
        with pytest.raises(ParameterError, match="is needed for 1 runs"):
            pp.verdicts([prep], *args)
    with pytest.raises(ParameterError, match="one value per time"):
        projected_drift(np.linspace(0.0, 1.0, 1000), np.ones((1, 3)), 1.0)
    t = np.linspace(0.0, 1.0, 50)
    q, s = np.ones((1, 50)), np.full(1, 0.5)
    with pytest.raises(ParameterError, match="metrics_rows"):
        metrics_rows(t, q, np.ones((2, 50)), q, s, s, 0.2)
    with pytest.raises(ParameterError, match="metrics_rows"):
        metrics_rows(np.linspace(0.0, 1.0, 10_000), q, q, q, s, s, 0.2)


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_a_lazy_result_pickles_with_every_protocol(protocol):
    res = simulate()
    back = pickle.loads(pickle.dumps(res, protocol=protocol))
    np.testing.assert_array_equal(back.out, res.out)


def test_a_result_made_without_init_has_no_out_attribute():
    blank = object.__new__(SimulationResult)
    assert not hasattr(blank, "out")


def test_finish_keeps_a_given_series():
    """``finish(..., U_out=(U, out))`` (the series already computed) keeps that ``out``:
    the keyword of earlier versions still works."""
    prep = standard_test().prepare(None, None)
    res = simulate(None, standard_test(t_end=prep.t_out[-1]))
    U, out = pp.series(prep, res.Y)
    r = pp.finish(prep, res.Y, "fast", res.stats, None, True, U_out=(U, out))
    assert r.out is out
    assert r.metrics["ess_percent"] == res.metrics["ess_percent"]


@pytest.mark.parametrize("name", ["standard", "rig", "sync"])
def test_a_summary_steadiness_is_the_public_check(name):
    """The summary core forms the pointwise Eq. 8 error and its drift itself; they equal
    the public numpy path (``eq8_error`` -> ``check_steadiness_rows``) on a run's record,
    so the two copies of Eq. 8 cannot drift apart.  1e-9 relative: sums in another order
    over ~100 samples of a drift that is itself near 0."""
    from flowdivider.scenarios import get_scenario
    from flowdivider.simulation.steadiness import check_steadiness_rows, eq8_error
    from flowdivider.steady import desired_shares

    res = simulate(None, name)
    prep = get_scenario(name).prepare(None, None)
    s1, s2 = desired_shares(prep.phi_frac_desired, prep.cda_ratio)  # Eq. 6's shares
    e8 = eq8_error(res.QL1, res.QL2, res.Qs, s1, s2)
    ref = check_steadiness_rows(res.t, e8[None], res.scenario.step_time, res.v[None])[0]
    got = res.steadiness
    assert got["at_rest"] == ref.at_rest
    assert got["v_max"] == pytest.approx(ref.v_max, rel=1e-12)
    assert got["ess_drift"] == pytest.approx(ref.ess_drift, rel=1e-9, abs=1e-15)
    assert got["ess_drift_stderr"] == pytest.approx(ref.ess_drift_stderr, rel=1e-9,
                                                    abs=1e-15)
    assert list(got["window"]) == list(ref.window) and got["horizon"] == ref.horizon


def test_a_verdict_reads_only_its_columns_in_place():
    """The core reads the histories where they lie: every column it does not need is
    NaN here (see ``_core``), so a read of one would clear the finite flag.  A verdict
    (no states) leaves the state columns unread too (their means NaN, the flag set),
    and gives the same steadiness numbers as the full summary."""
    rng = np.random.default_rng(5)
    t, Q1, Q2, QS, S, V, s = _random_runs(rng)
    w = (20, 60, 150, 170, 100, 50)
    full = _core(t, Q1, Q2, QS, S, V, s, s, w, 1.0)
    verdict = _core(t, Q1, Q2, QS, np.empty((3, 0, 6)), V, s, s, w, 1.0)
    assert full["finite"].tolist() == verdict["finite"].tolist() == [1.0, 1.0, 1.0]
    assert np.all(np.isnan(verdict["end_Ps"])) and np.all(np.isfinite(full["end_Ps"]))
    for k in ("ess_drift", "ess_drift_stderr", "v_max", "tail_ptp", "end_QL1", "pre_Qs"):
        assert np.array_equal(full[k], verdict[k])
