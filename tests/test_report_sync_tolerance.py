"""The report's two sections beyond the paper (issue 13, last point): two cylinders in
step (:mod:`flowdivider.report.sync`) and the manufacturing tolerances
(:mod:`flowdivider.report.tolerance`).

What is proved:

* the sentences are generated from the numbers shown: on the values docs/model.md
  Sec. 10.1 measured, the report says that the conventional divider ends closer in step
  with equal bores at 50:50 and that only the valve keeps unequal bores in step, by its
  angle; with the numbers swapped, tied or the conventional divider ahead in the
  matched case (hand-made comparisons) the sentences turn, and every claim holds for
  its table each time (the independent checker of ``test_report_claims``);
* the driver threshold is an F test: on independent noise it is exceeded at its
  nominal rate (and the library's noise floor, a mean, about half the time); a real
  effect passes it;
* on a hand-made study (each metric a known function of one tolerance, one pure noise)
  the sentences name that tolerance, say "no tolerance stands out" for the noise and
  give the yield counted by hand;
* the real sections (Table 3 design, the three sync cases, 40 parts) make only claims
  that hold, each printed on the page, and return the JSON blocks ``sync`` and
  ``tolerance``.
"""

from __future__ import annotations

import html
import math
from types import SimpleNamespace

import numpy as np
import pytest

from flowdivider.analysis.sync import DIVIDER_ROWS, SyncMetrics
from flowdivider.report.html import Report
from flowdivider.report.sync import SYNC_TABLE, SyncCase, write_sync
from flowdivider.report.tolerance import DRIVERS_TABLE, driver_threshold, write_tolerance
from flowdivider.scenarios.sync import sync_test
from flowdivider.studies.tolerance import first_order_index
from test_report_claims import as_dicts, assert_claims_hold

MM = 1e-3


def page_text(rep: Report) -> str:
    return html.unescape("\n".join(rep.parts))


# ---------------------------------------------------------------------------------------
# cylinders in step: the sentences follow the numbers
# ---------------------------------------------------------------------------------------

#: docs/model.md Sec. 10.1, "Measured" (Table 3, defaults): (end, max) [mm] per divider
#: in DIVIDER_ROWS order (valve, conventional, ideal valve, perfect divider)
DOC_A = [(9.93, 9.93), (9.37, 9.37), (9.00, 9.00), (0.0, 0.0)]
DOC_B = [(-155.0, 155.0), (-156.0, 156.0), (-156.0, 156.0), (-168.0, 168.0)]
DOC_C = [(-27.5, 27.5), (-104.0, 167.0), (6.3, 6.3), (0.0, 0.0)]


def fake_case(key: str, numbers, **options) -> SyncCase:
    """A case with the given (end, max) errors [mm] and the real sync scenario of its
    options (its bores, angle and description; nothing is simulated)."""
    rows = {k: SyncMetrics(sync_error_max=mx * MM, sync_error_end=end * MM, time_of_max=1.0,
                           y1=0.4, y2=0.4 - end * MM)
            for k, (end, mx) in zip(DIVIDER_ROWS, numbers, strict=True)}
    return SyncCase(key, SimpleNamespace(rows=rows, scenario=sync_test(**options)))


def sync_report(a=DOC_A, b=DOC_B, c=DOC_C) -> tuple[Report, str]:
    rep = Report("sync")
    write_sync(rep, [fake_case("A", a), fake_case("B", b, bore2=0.04),
                     fake_case("C", c, bore2=0.04, match_areas=True)])
    assert_claims_hold(*as_dicts(rep))
    return rep, page_text(rep)


def test_the_documented_numbers_give_the_honest_finding():
    rep, text = sync_report()
    assert ("With equal bores at 50:50 the conventional divider ends closer in step than "
            "this valve (|e| = 9.37 mm against 9.93 mm at the end).") in text
    assert "the valve's bridges pass on half of it" in text  # docs/model.md 10.1, item 3
    assert "With every effect off (Effects.ideal()) the valve ends closer, at 9.00 mm." in text
    # case B by hand: the smallest |e| is 155 mm, rounded down to two figures 150 mm;
    # every e < 0: cylinder 2, the 40 mm one, leads
    assert ("With 50 and 40 mm bores at 50:50 every divider, the perfect one included, "
            "ends more than 150 mm out of step.") in text
    assert "Cylinder 2 (40 mm) leads on every divider" in text
    # case C: the angle of Eq. 6 inverted at (50/40)^2, phi/phi0 = 1/(1 + 1.5625^2)
    assert 1 / (1 + (50 / 40) ** 4) == pytest.approx(0.2906, abs=1e-4)
    assert "Turned to phi/phi0 = 0.291" in text
    assert "(|e| at the end 155 mm at 50:50, 27.5 mm turned)" in text
    assert "ends farther apart (104 mm against the valve's 27.5 mm) and is farther out of " \
           "step over the stroke (max |e| 167 against 27.5 mm)." in text
    assert ("So only the variable valve can keep cylinders of unequal bore in step, by its "
            "angle; with equal cylinders at 50:50 a conventional divider keeps them "
            "closer.") in text
    assert {c.kind for c in rep.claims} == {"largest_abs_in_column", "all_abs_above",
                                             "all_sign", "top_abs_in_row"}


def test_the_sentences_turn_when_the_valve_is_ahead():
    a = [(9.37, 9.37), (9.93, 9.93), (9.50, 9.50), (0.0, 0.0)]
    _, text = sync_report(a=a)
    assert "this valve ends at least as close in step as the conventional divider " \
           "(|e| = 9.93 mm against 9.37 mm at the end)." in text
    assert "pass on half of it" not in text  # the explanation of a finding not made
    assert "does not bring the valve closer in step (9.50 mm)" in text
    assert text.count("So only the variable valve") == 1
    assert "by its angle." in text and "conventional divider keeps them closer" not in text


def test_a_tie_is_not_called_a_lead():
    # equal as displayed: neither "closer" claim may be made
    a = [(9.40, 9.40), (9.40, 9.40), (9.00, 9.00), (0.0, 0.0)]
    _, text = sync_report(a=a)
    assert "this valve ends at least as close in step as the conventional divider" in text


def test_the_bound_stays_below_a_round_smallest_error():
    # smallest |e| exactly 150 mm: "more than 150" would be false, the bound steps down
    b = [(-150.0, 150.0), (-156.0, 156.0), (-156.0, 156.0), (-168.0, 168.0)]
    _, text = sync_report(b=b)
    assert "ends more than 140 mm out of step." in text


def test_no_conclusion_when_the_conventional_divider_keeps_up():
    c = [(-27.5, 27.5), (-20.0, 30.0), (6.3, 6.3), (0.0, 0.0)]
    _, text = sync_report(c=c)
    assert "ends at least as close in step (20.0 mm against the valve's 27.5 mm) but is " \
           "farther out of step over the stroke (max |e| 30.0 against 27.5 mm)." in text
    assert "So only" not in text


def test_the_table_shows_every_divider_and_case():
    rep, _ = sync_report()
    t = rep.tables[SYNC_TABLE]
    assert [r[0] for r in t.rows] == ["this valve", "conventional divider (Fig. 1)",
                                      "this valve, Effects.ideal()", "perfect divider (Eq. 6)"]
    assert t.rows[1][t.header.index("C: max |e| [mm]")] == "167"
    assert t.rows[3][t.header.index("A: e at end [mm]")] == "0"


# ---------------------------------------------------------------------------------------
# tolerances: the driver threshold
# ---------------------------------------------------------------------------------------


def test_the_driver_threshold_is_exceeded_at_its_rate_by_noise():
    # 600 draws of a metric independent of the tolerance, 100 parts in 10 classes:
    # P(S1 > threshold) = alpha = 5 % (one field); binomial sd sqrt(.05 .95/600) = 0.9 %,
    # so 3 sd is [2.3, 7.7] %.  The library's noise floor 9/99 is the mean of S1 and is
    # exceeded about half the time (the F distribution is right-skewed: a little less)
    rng = np.random.default_rng(11)
    n, trials = 100, 600
    thr = driver_threshold(n, 10, fields=1, alpha=0.05)
    s1 = np.array([first_order_index(rng.random(n), rng.normal(size=n))
                   for _ in range(trials)])
    assert np.mean(s1) == pytest.approx(9 / 99, rel=0.1)
    assert 0.023 <= np.mean(s1 > thr) <= 0.077
    assert 0.3 <= np.mean(s1 > 9 / 99) <= 0.6


def test_the_driver_threshold_by_hand_and_a_real_effect_passes():
    from scipy.stats import f

    # (m - 1) F / ((m - 1) F + n - m), F the upper 1 %/5 quantile of F(9, 90)
    q = f.ppf(1 - 0.01 / 5, 9, 90)
    assert driver_threshold(100, 10, 5) == pytest.approx(9 * q / (9 * q + 90), rel=1e-12)
    assert math.isnan(driver_threshold(10, 10, 5))  # no degrees of freedom left
    rng = np.random.default_rng(2)
    x = rng.random(100)
    assert first_order_index(x, x + 0.1 * rng.normal(size=100)) > driver_threshold(100, 10, 5)


# ---------------------------------------------------------------------------------------
# tolerances: the sentences of a hand-made study
# ---------------------------------------------------------------------------------------


def hand_study(n: int = 60):
    """Metrics known functions of one tolerance each (uniform parts): %E_ss = 50 |dA_o|
    (Eq. 6 at 50:50 without the bypass, tests/test_tolerance.py), |E_CUDY| linear in
    dphi_2, pressure loss linear in trim, settling time pure noise; the nominal design
    meets every goal."""
    from flowdivider.design import ValveDesign
    from flowdivider.studies.tolerance import METRICS, ToleranceStudy, sample_deviations

    names = ("dA_o", "dphi_2", "trim")
    nominal = (0.0, 0.0, 0.8e-3)
    bands = (0.02, 0.5 * math.pi / 180, 5e-5)
    Z = sample_deviations(n, 3, seed=3, dist="uniform")
    X = np.asarray(nominal) + Z * np.asarray(bands)
    err = 50.0 * X[:, 0]
    known = dict(ess_percent=np.abs(err), error_percent=err, ess_static_percent=np.abs(err),
                 error_static_percent=err, dynamic_error=4e-6 + 1e-6 * Z[:, 1],
                 settling_time=0.3 + 0.01 * np.random.default_rng(5).normal(size=n),
                 pressure_loss=4e6 + 1e5 * Z[:, 2])
    nominal_known = {"dynamic_error": 4e-6, "settling_time": 0.3, "pressure_loss": 4e6}
    # any other metric of the study (an error against another split): as %E_ss
    values = {k: known.get(k, np.abs(err)) for k in METRICS}
    nominal_metrics = {k: nominal_known.get(k, 0.0) for k in METRICS}
    return ToleranceStudy(
        design=ValveDesign.paper_optimum(), names=names, nominal=nominal, bands=bands,
        sources=("given",) * 3, distribution="uniform", seed=3, scenario="standard",
        backend="fast", X=X, values=values, stable=np.ones(n, bool), ok=np.ones(n, bool),
        failures=(), nominal_metrics=nominal_metrics, nominal_stable=True)


def test_the_tolerance_sentences_name_the_known_drivers():
    study = hand_study()
    rep = Report("tolerance")
    write_tolerance(rep, study)
    assert_claims_hold(*as_dicts(rep))
    text = page_text(rep)
    assert "%E_ss depends most on dA_o" in text
    assert "|E_CUDY| depends most on dphi_2" in text
    assert "The pressure loss depends most on trim" in text
    assert "The settling time: no tolerance stands out" in text
    # by hand: a part meets every goal when 50 |dA_o| <= 0.05 % (|E_CUDY| <= 5 mL and
    # 4.1 MPa <= 5 MPa always hold), i.e. |dA_o| <= 0.001
    y = 100 * np.mean(np.abs(study.X[:, 0]) <= 0.001)
    assert f"The nominal design meets every goal; {y:#.3g} % of the parts do." in text
    assert "Manufacturing raises %E_ss from the nominal design's 0 % to a median of" in text
    # the static error is odd in dA_o: S1 near 1 (up to the binning), the sign in rho
    cell = rep.tables[DRIVERS_TABLE].rows[0][3]
    assert float(cell.split()[0]) > 0.9 and "rho +1.0" in cell


def test_the_yield_sentence_says_when_the_nominal_misses_a_goal():
    import dataclasses

    study = hand_study()
    study = dataclasses.replace(study, nominal_metrics={**study.nominal_metrics,
                                                        "pressure_loss": 6e6})
    rep = Report("tolerance")
    write_tolerance(rep, study)
    assert_claims_hold(*as_dicts(rep))
    assert "The nominal design itself misses the goals on pressure loss" in page_text(rep)


# ---------------------------------------------------------------------------------------
# the real sections
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def beyond_report(tmp_path_factory):
    """The sync and tolerance sections as reproduce runs them, 40 parts (about 5 s)."""
    from flowdivider.design import ValveDesign
    from flowdivider.report.context import Context, ReproduceConfig
    from flowdivider.report.sync import sync_section
    from flowdivider.report.tolerance import tolerance_section

    out = tmp_path_factory.mktemp("beyond")
    rep = Report("beyond the paper")
    ctx = Context(rep=rep, design=ValveDesign.paper_optimum(),
                  cfg=ReproduceConfig(quick=True, tolerance_samples=40), out=out,
                  say=lambda _m: None)
    ctx.figs.mkdir(parents=True)
    sync = sync_section(ctx)
    tol = tolerance_section(ctx)
    return rep, rep.write(out / "report.html"), sync, tol


def test_every_claim_of_the_two_sections_holds(beyond_report):
    rep, path, _, _ = beyond_report
    claims, tables = as_dicts(rep)
    assert {t for c in claims for t in c["tables"]} == {
        "sync_dividers", "tolerance_metrics", "tolerance_yield", "tolerance_drivers"}
    assert_claims_hold(claims, tables)
    page = html.unescape(path.read_text())
    for c in claims:
        assert c["text"] in page, c["text"]
    assert rep.n_figures == 3  # cases A and C, the histograms


def test_the_sections_return_their_json_blocks(beyond_report):
    from flowdivider.files import dumps

    _, _, sync, tol = beyond_report
    assert set(sync) == {"A", "B", "C"}
    for case in sync.values():
        assert set(case["dividers"]) == set(DIVIDER_ROWS)
    # the perfect divider of equal bores at 50:50 is exactly in step (Eq. 6, shares 1/2)
    assert abs(sync["A"]["dividers"]["analytic"]["sync_error_end"]) < 1e-12
    assert sync["C"]["match_areas"] and sync["C"]["phi_frac"] == pytest.approx(0.2906,
                                                                               abs=1e-3)
    # the interface keys of `flowdivider tolerance --json` (docs interface.md)
    assert {"samples", "failed", "metrics", "yield_percent", "drivers"} <= set(tol)
    assert tol["samples"] == 40
    dumps(sync), dumps(tol)  # JSON-ready (raises on NaN or a non-serialisable value)
