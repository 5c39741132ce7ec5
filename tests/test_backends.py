"""The compiled backend agrees with the scipy reference (issue 6).

Both integrate the same ``model_eval`` at ``rtol = 1e-6`` (per-state ``atol`` 1e-6 of
each state's scale): the reference with Radau IIA (order 5), the fast path with Rodas4
(order 4).  Acceptance: load flows within 0.1 % of ``Q_s`` at every output time, and
every metric within 1 % (relative, or 1e-3 % of Q_s absolute for metrics near zero,
where a relative comparison is meaningless) on the three scenarios and on random
designs inside the optimisation bounds.
"""

from __future__ import annotations

import numpy as np
import pytest

import flowdivider as fd
from flowdivider.scenarios.scenario import ratio_step, rig_test, standard_test
from flowdivider.simulation import simulate, simulate_batch
from flowdivider.studies.objectives import DEFAULT_BOUNDS

METRICS = ("ess_percent", "ecu", "ecuss", "ecudy", "ecudy_percent", "pressure_loss")


def _compare(a, b, qs: float) -> None:
    assert np.max(np.abs(a.QL1 - b.QL1)) < 1e-3 * qs
    assert np.max(np.abs(a.QL2 - b.QL2)) < 1e-3 * qs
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


def test_fast_matches_reference_on_random_designs():
    """Five designs drawn uniformly inside the default optimisation bounds (seeded).

    (With the earlier Stribeck friction default one of them, a 0.5 mm groove on an
    18.5 mm spool, took the reference 2 minutes; see docs/model.md Sec. 2.6.)
    """
    rng = np.random.default_rng(7)
    base = fd.ValveDesign.paper_optimum()
    designs = []
    while len(designs) < 5:
        vals = {k: rng.uniform(lo, hi) for k, (lo, hi) in DEFAULT_BOUNDS.items()}
        try:
            designs.append(base.with_values(**vals))
        except fd.ParameterError:
            continue
    batch = simulate_batch(designs, standard_test(), backend="fast", keep_series=True)
    for d, fast in zip(designs, batch.results, strict=True):
        ref = simulate(d, standard_test(), backend="scipy")
        assert fast is not None
        _compare(fast, ref, 1e-3)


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
        # the batch starts from the compiled equilibrium solve, the single run from
        # scipy's: initial states differ at ~1e-9, the creeping spool carries it to ~1e-5
        assert r.metrics["ess_percent"] == pytest.approx(single.metrics["ess_percent"],
                                                         rel=1e-4)
    assert batch.ok.tolist() == [True, True, False]
    assert batch.results[2] is None
    assert "bridge" in batch.messages[2]
    assert np.isnan(batch.metric("ess_percent")[2])
