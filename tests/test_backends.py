"""The compiled backend agrees with the scipy reference (issues 6 and 10).

Both integrate the same ``model_eval`` at ``rtol = 1e-6`` (per-state ``atol`` 1e-6 of
each state's scale): the reference with Radau IIA (order 5), the fast path with Rodas5P
(order 5).  Acceptance (issue 10): load flows within 0.1 % of ``Q_s`` at every output
time, ``%E_ss`` within 0.01 points, and every other metric within 1 % (relative, or
1e-3 % of Q_s absolute for metrics near zero, where a relative comparison is
meaningless) on the three scenarios and on random designs inside the optimisation
bounds.  Each run ends when steady (simulation/steadiness.py); the two backends may
stop at different record lengths when one of them is just at the threshold, so the
flows are compared over the times both recorded.
"""

from __future__ import annotations

import numpy as np
import pytest

import flowdivider as fd
from flowdivider.scenarios.named import ratio_step, rig_test, standard_test
from flowdivider.simulation import (
    BACKENDS,
    STATS_KEYS,
    RunStatus,
    simulate,
    simulate_batch,
)
from flowdivider.studies.objectives import DEFAULT_BOUNDS

METRICS = ("ess_percent", "ecu", "ecuss", "ecudy", "ecudy_percent", "pressure_loss")


def _compare(a, b, qs: float) -> None:
    n = min(a.t.size, b.t.size)
    assert np.array_equal(a.t[:n], b.t[:n])
    assert np.max(np.abs(a.QL1[:n] - b.QL1[:n])) < 1e-3 * qs
    assert np.max(np.abs(a.QL2[:n] - b.QL2[:n])) < 1e-3 * qs
    assert a.metrics["steady"] and b.metrics["steady"]
    # issue 10: %E_ss within 0.01 points (the resolution the steady check guarantees)
    assert abs(a.metrics["ess_percent"] - b.metrics["ess_percent"]) <= 0.01
    scale = {"ess_percent": 1e-3, "ecudy_percent": 1e-3, "ecuss_percent": 1e-3,
             "ecu": 1e-5 * qs * 0.2, "ecuss": 1e-5 * qs * 0.2, "ecudy": 1e-5 * qs * 0.2,
             "pressure_loss": 1.0}
    for k in METRICS:
        x, y = a.metrics[k], b.metrics[k]
        assert abs(x - y) <= max(0.01 * abs(y), scale[k]), (k, x, y)


@pytest.mark.parametrize("scenario", [standard_test(), rig_test(), ratio_step(0.35)],
                         ids=["standard", "rig", "ratio-step"])
def test_fast_matches_reference_on_every_scenario(scenario):
    d = fd.ValveDesign.paper_optimum()
    ref = simulate(d, scenario, backend="scipy")
    fast = simulate(d, scenario, backend="fast")
    _compare(fast, ref, ref.Qs[0])


@pytest.mark.parametrize("dp_fixed", [154e3, 430e3, 1459e3])
def test_fast_matches_reference_on_table4_rig_tests(dp_fixed):
    """The three Table 4 rig tests (dP_L 1630 kPa), each until steady."""
    sc = rig_test(dp_fixed, 1630e3)
    _compare(simulate(None, sc, backend="fast"), simulate(None, sc, backend="scipy"),
             sc.Qs)


def _random_designs(n: int, seed: int) -> list:
    """``n`` designs drawn uniformly inside the default optimisation bounds (seeded)."""
    rng = np.random.default_rng(seed)
    base = fd.ValveDesign.paper_optimum()
    designs = []
    while len(designs) < n:
        vals = {k: rng.uniform(lo, hi) for k, (lo, hi) in DEFAULT_BOUNDS.items()}
        try:
            designs.append(base.with_values(**vals))
        except fd.ParameterError:
            continue
    return designs


def _compare_designs(designs) -> None:
    batch = simulate_batch(designs, standard_test(), backend="fast", keep_series=True)
    for d, fast in zip(designs, batch.results, strict=True):
        ref = simulate(d, standard_test(), backend="scipy")
        assert fast is not None
        _compare(fast, ref, 1e-3)


def test_fast_matches_reference_on_random_designs():
    """Five designs inside the bounds, through the batch path (records until steady).

    (With the earlier Stribeck friction default one of them, a 0.5 mm groove on an
    18.5 mm spool, took the reference 2 minutes; see docs/model.md Sec. 2.6.)
    """
    _compare_designs(_random_designs(5, seed=7))


@pytest.mark.slow
def test_fast_matches_reference_on_twenty_random_designs():
    """Issue 10's acceptance: 20 designs inside the bounds (another seed)."""
    _compare_designs(_random_designs(20, seed=10))


def test_batch_equals_single_runs_and_reports_failures():
    """simulate_batch gives the single-run answer, and a design that cannot be solved is
    reported in the result (status, message) instead of raising."""
    base = fd.ValveDesign.paper_optimum()
    good = [base, base.with_values(dPt=9e6)]
    # a groove so wide and deep that the bridge alone passes more than the branch flow:
    # sizing refuses it, and the batch must say so for that design only
    bad = base.with_values(b=0.02, h_g=0.005)
    batch = simulate_batch([*good, bad], standard_test(), backend="fast", keep_series=True)
    for d, r in zip(good, batch.results[:2], strict=True):
        single = simulate(d, standard_test(), backend="fast")
        # both start from the compiled equilibrium solve and run the same kernel and
        # summary code: equal to rounding (tests/test_metrics_rows.py checks every key)
        assert r.metrics["ess_percent"] == pytest.approx(single.metrics["ess_percent"],
                                                         rel=1e-9)
    assert batch.ok.tolist() == [True, True, False]
    assert batch.codes[2] is RunStatus.REFUSED
    assert batch.results[2] is None
    assert "bridge" in batch.messages[2]
    assert np.isnan(batch.metric("ess_percent")[2])


def test_stats_have_the_same_keys_on_every_backend():
    """``stats``: the keys of STATS_KEYS on every backend, single run or batch; a value a
    backend cannot tell is None, the others are counts (wall time in seconds)."""
    # a fixed record: a run extended until steady integrates one more segment per
    # continuation (tested in test_steadiness.py)
    sc = standard_test(t_end=1.0)
    prep = sc.prepare()
    for backend in BACKENDS:
        st = simulate(None, sc, backend=backend).stats
        assert tuple(st) == STATS_KEYS, backend
        assert st["n_segments"] == len(prep.segs)
        assert st["n_rhs"] > st["n_jac"] >= 1  # each Jacobian costs n_states evaluations
        assert st["wall_time"] > 0.0
        for k in ("n_steps", "n_rejected", "n_lu"):
            assert st[k] is None or (isinstance(st[k], int) and st[k] >= 0), (backend, k)
        row = simulate_batch([fd.ValveDesign.paper_optimum()], standard_test(),
                             backend=backend).summaries[0]["stats"]
        assert tuple(row) == STATS_KEYS, backend
    fast = simulate(None, standard_test(), backend="fast").stats
    ref = simulate(None, standard_test(), backend="scipy").stats
    assert fast["n_steps"] > 0 and fast["n_lu"] is None      # Rodas5P counts steps
    assert ref["n_steps"] is None and ref["n_lu"] > 0        # solve_ivp counts LUs
