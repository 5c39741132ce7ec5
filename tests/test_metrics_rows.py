"""The vectorised batch path gives the same summaries as one simulation at a time.

``metrics.step_metrics_rows`` re-expresses :func:`step_metrics` over many rows that
share a time grid (for ``simulate_batch``); the two must agree to rounding (1e-9
relative, 1e-15 m^3/s absolute for near-zero values) on real responses: a +-5 %
Monte Carlo sample around Table 3 in the standard test and rig rows of Table 4.
"""

from __future__ import annotations

import numpy as np
import pytest

import flowdivider as fd
from flowdivider.scenarios.scenario import rig_test, standard_test
from flowdivider.simulation import simulate, simulate_batch


def _designs(n: int):
    rng = np.random.default_rng(11)
    base = fd.ValveDesign.paper_optimum()
    return [base.with_values(**{k: getattr(base, k) * rng.uniform(0.95, 1.05)
                                for k in ("r", "b", "dPt", "PoPt", "Fo")}) for _ in range(n)]


@pytest.mark.parametrize("scenario", [standard_test(), rig_test(dP_fixed=154e3, dP_L=1630e3)],
                         ids=["standard", "rig"])
def test_batch_rows_equal_single_finish(scenario):
    designs = _designs(6)
    lean = simulate_batch(designs, scenario)               # vectorised summaries
    full = simulate_batch(designs, scenario, keep_series=True)  # one finish() per design
    assert lean.ok.all() and full.ok.all()
    for a, b in zip(lean.summaries, full.summaries, strict=True):
        for part in ("metrics", "initial", "final"):
            for k, v in b[part].items():
                if isinstance(v, bool):
                    assert a[part][k] == v, (part, k)
                else:
                    assert a[part][k] == pytest.approx(v, rel=1e-9, abs=1e-15), (part, k)
        assert a["stable"] == b["stable"]


def test_single_simulation_matches_batch_summary():
    d = _designs(1)
    single = simulate(d[0], standard_test())
    row = simulate_batch(d, standard_test()).summaries[0]
    # the batch starts from the compiled equilibrium, the single run too: same numbers
    assert row["metrics"]["ess_percent"] == pytest.approx(single.metrics["ess_percent"],
                                                          rel=1e-6)
