"""Manufacturing tolerances (``flowdivider tolerance``) in the reproduction report.

A Monte Carlo of the Table 3 valve as built (:func:`flowdivider.studies.tolerance.
tolerance_study` with its default tolerances, the standard test, the run's seed and
backend; :meth:`ReproduceConfig.tolerance_sample_count
<flowdivider.report.context.ReproduceConfig.tolerance_sample_count>` parts), shown as
histograms (:func:`flowdivider.plots.tolerance_plots.plot_tolerance`) and three short
tables: the metrics' spread with units and each one's leading tolerance
(:data:`METRICS_TABLE`), the goals met (:data:`YIELD_TABLE`) and every tolerance's
first-order variance share of every metric (:data:`DRIVERS_TABLE`).  Whether the
nominal design meets the goals at all, whether manufacturing moves ``%E_ss`` off the
nominal design's value and which tolerance drives each metric (a share above
:func:`driver_threshold`, an F test) are generated from those tables
(:func:`tolerance_claims`) and recorded as claims.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from flowdivider.report.claims import Claim, claim, join_words
from flowdivider.report.context import Context
from flowdivider.report.html import Report
from flowdivider.report.numbers import fmt, signed, with_unit
from flowdivider.studies.tolerance import DRIVER_ALPHA, driver_threshold
from flowdivider.units import DEG, LITRE, MPA

#: names of the section's tables (claims refer to them)
METRICS_TABLE, YIELD_TABLE, DRIVERS_TABLE = ("tolerance_metrics", "tolerance_yield",
                                              "tolerance_drivers")
#: the metrics shown: key of :data:`flowdivider.studies.tolerance.METRICS` -> (label,
#: shown unit, SI per shown unit, signed)
SHOWN: dict[str, tuple[str, str, float, bool]] = {
    "ess_percent": ("%E_ss after the step", "%", 1.0, False),
    "error_static_percent": ("friction-free static error, signed", "%", 1.0, True),
    "dynamic_error": ("|E_CUDY|", "mL", LITRE / 1000.0, False),
    "settling_time": ("settling time", "s", 1.0, False),
    "pressure_loss": ("pressure loss", "MPa", MPA, False),
}
#: how a sentence names each metric
SUBJECT = {"ess_percent": "%E_ss", "error_static_percent": "the friction-free static error",
           "dynamic_error": "|E_CUDY|", "settling_time": "the settling time",
           "pressure_loss": "the pressure loss"}
#: the goal objectives as the yield table names them, with the metric they judge
GOAL_LABELS = {"steady_state_error": "%E_ss", "dynamic_error": "|E_CUDY|",
               "pressure_loss": "pressure loss"}
#: statistics columns of the metrics table
STATS = ("nominal", "mean", "std", "p05", "p50", "p95")
MEETS, MISSES = "meets", "misses"
YIELD_ROW = "every goal and stable (yield)"


def _shown(key: str, v: float | None, spread: bool = False) -> str:
    """Metric ``key``'s SI value ``v`` in its shown unit (3 figures; a spread unsigned)."""
    if v is None or not math.isfinite(v):
        return "-"
    _, _, f, sign = SHOWN[key]
    return signed(v / f) if sign and not spread else fmt(v / f)


def _band(unit: str, band: float) -> str:
    """A tolerance band for reading: ``+-1.00 um``, ``+-0.500 deg``, ``+-2.00 %``."""
    if unit == "-":
        return f"+-{fmt(100.0 * band)} %"
    if unit == "rad":
        return f"+-{fmt(band / DEG)} deg"
    return "+-" + with_unit(band, unit, si=False)


def metrics_table(rep: Report, study: Any, result: dict) -> list[str]:
    """:data:`METRICS_TABLE`: per metric its unit, nominal value, mean, std and 5/50/95 %
    percentiles and its leading tolerance (the largest first-order share, if it exceeds
    :func:`driver_threshold`); returns the metric keys in row order."""
    floor = _threshold(result)
    rows = []
    for k, (label, unit, _, _) in SHOWN.items():
        s = result["metrics"][k]
        ranked = [d for d in result["drivers"][k] if d["first_order"] is not None]
        lead = (f"{ranked[0]['name']} ({fmt(ranked[0]['first_order'])})"
                if ranked and ranked[0]["first_order"] > floor else "none stands out")
        rows.append([label, unit, *(_shown(k, s[c], spread=c == "std") for c in STATS), lead])
    rep.table(["metric", "unit", *STATS, "leading tolerance (S1)"], rows, left_cols=2,
              classes=["", "", *["sim"] * (len(STATS) + 1)], name=METRICS_TABLE,
              title=f"Spread of the metrics over {study.samples} parts ({study.failed} "
                    "failed); the nominal design's value beside it")
    return list(SHOWN)


def yield_table(rep: Report, study: Any, result: dict) -> list[str]:
    """:data:`YIELD_TABLE`: per goal its limit, whether the nominal design meets it and
    the share of parts that do; then stability and the yield.  Returns the row keys."""
    from flowdivider.studies.tolerance import GOAL_METRICS

    passes, nominal = result["goal_pass_percent"], result["nominal_meets"]
    rows, keys = [], []
    for g, limit in result["goals"].items():
        m = GOAL_METRICS[g]
        rows.append([f"{GOAL_LABELS.get(g, g)} <= {_shown(m, limit)} {SHOWN[m][1]}",
                     MEETS if nominal[g] else MISSES, fmt(passes[g])])
        keys.append(g)
    rows.append(["stable (no sustained oscillation)",
                 MEETS if nominal["stability"] else MISSES, fmt(passes["stability"])])
    keys.append("stability")
    rows.append([YIELD_ROW, MEETS if nominal["every_goal"] else MISSES,
                 f"{fmt(result['yield_percent'])} +- {fmt(result['yield_stderr_percent'])}"])
    keys.append("every_goal")
    rep.table(["demand", "nominal design", "parts meeting it [%]"], rows,
              classes=["", "", "sim"], name=YIELD_TABLE,
              title="The goals of the optimisation met by the parts (failed parts count "
                    "as bad; +- the binomial standard error)")
    return keys


def drivers_table(rep: Report, study: Any, result: dict) -> list[str]:
    """:data:`DRIVERS_TABLE`: one row per toleranced field (its band), one column per
    metric: the first-order variance share S1 and Spearman's rho.  Returns the field
    names in row order."""
    tols = result["tolerances"]
    names = [n for n, t in tols.items() if t["band"] > 0.0]
    share = {k: {d["name"]: d for d in result["drivers"][k]} for k in SHOWN}
    rows = []
    for n in names:
        row = [n, _band(tols[n]["unit"], tols[n]["band"])]
        for k in SHOWN:
            d = share[k][n]
            rho = "-" if d["spearman"] is None else signed(d["spearman"], 2)
            row.append("-" if d["first_order"] is None else
                       f"{fmt(d['first_order'])} (rho {rho})")
        rows.append(row)
    rep.table(["tolerance", "band", *(SHOWN[k][0] for k in SHOWN)], rows, left_cols=2,
              classes=["", "", *["sim"] * len(SHOWN)], name=DRIVERS_TABLE,
              title="First-order variance share S1 of each metric per tolerance (Spearman "
                    "rank correlation in brackets); an unrelated tolerance averages S1 = "
                    f"{fmt(result['driver_method']['noise_floor'])}, a driver exceeds "
                    f"{fmt(_threshold(result))}")
    return names


def _threshold(result: dict) -> float:
    """:func:`driver_threshold` of a study's JSON form."""
    active = sum(1 for t in result["tolerances"].values() if t["band"] > 0.0)
    return driver_threshold(result["samples"] - result["failed"],
                            result["driver_method"]["bins"], active)


def _cell(rep: Report, table: str, row: int, column: str) -> str:
    t = rep.tables[table]
    return t.rows[row][t.header.index(column)]


def _first(cell: str) -> float:
    """The first number of a displayed cell (``"0.900 (rho +0.24)"`` -> 0.9)."""
    head = cell.split(" ")[0]
    try:
        return float(head)
    except ValueError:
        return math.nan


def tolerance_claims(rep: Report, result: dict, metric_rows: Sequence[str],
                     yield_rows: Sequence[str], fields: Sequence[str]
                     ) -> list[list[Claim | str]]:
    """The section's paragraphs from its three (displayed) tables: the goals the nominal
    design misses, the spread of ``%E_ss`` against its nominal value, each metric's
    leading tolerance with its variance share.  Numeric statements are claims."""
    floor = float(fmt(_threshold(result)))
    out: list[list[Claim | str]] = []
    # the goals: does the nominal design meet them?
    goal_rows = [i for i, g in enumerate(yield_rows) if g in GOAL_LABELS]
    missed = [i for i in goal_rows if _cell(rep, YIELD_TABLE, i, "nominal design") == MISSES]
    y_row = yield_rows.index("every_goal")
    y = _cell(rep, YIELD_TABLE, y_row, "parts meeting it [%]").split(" ")[0]
    if missed:
        names = join_words([GOAL_LABELS[yield_rows[i]] for i in missed])
        where = (f"the optimisation's goals, {rep.ref('optimisation')}"
                 if "optimisation" in rep.sections else "the goals of flowdivider optimize")
        out.append([claim(
            f"The nominal design itself misses the goals on {names} ({where}), so the "
            f"yield against every goal, {y} %, says how far the design is from them "
            "rather than what its tolerances cost.",
            YIELD_TABLE, "all_equal", column="nominal design", value=MISSES, rows=missed)])
    else:
        out.append([claim(
            f"The nominal design meets every goal; {y} % of the parts do.", YIELD_TABLE,
            "all_equal", column="nominal design", value=MEETS, rows=goal_rows)])
    # %E_ss: manufacturing against the nominal value
    e = metric_rows.index("ess_percent")
    nom, med = (_cell(rep, METRICS_TABLE, e, c) for c in ("nominal", "p50"))
    p95 = _cell(rep, METRICS_TABLE, e, "p95")
    raised = _first(med) > _first(nom)
    out.append([claim(
        (f"Manufacturing raises %E_ss from the nominal design's {nom} % to a median of "
         f"{med} % (95 % of the parts below {p95} %)" if raised else
         f"Manufacturing does not raise %E_ss above the nominal design's {nom} % in the "
         f"median ({med} %; 95 % of the parts below {p95} %)") + ".",
        METRICS_TABLE, "top_abs_in_row", holds=raised, row=e, columns=["p50"],
        among=["nominal", "p50"])])
    # the drivers
    drivers: list[Claim | str] = [
        f"A tolerance drives a metric when its variance share S1 exceeds {fmt(floor)} "
        f"(an F test at {100 * DRIVER_ALPHA:g} % over the {len(fields)} tolerances, "
        f"{result['samples'] - result['failed']} parts in "
        f"{result['driver_method']['bins']} classes; an unrelated one averages "
        f"{fmt(result['driver_method']['noise_floor'])})."]
    for k in metric_rows:
        col = SHOWN[k][0]
        vals = [_first(_cell(rep, DRIVERS_TABLE, i, col)) for i in range(len(fields))]
        if not fields or all(math.isnan(v) for v in vals):
            continue
        lead = max(range(len(fields)),
                   key=lambda i: abs(vals[i]) if math.isfinite(vals[i]) else -1.0)
        above, name, subject = vals[lead] > floor, fields[lead], SUBJECT[k]
        subject = subject[0].upper() + subject[1:]
        drivers.append(claim(
            f"{subject} depends most on {name} (S1 = {fmt(vals[lead])})." if above else
            f"{subject}: no tolerance stands out (the largest S1, {name}'s, is "
            f"{fmt(vals[lead])}).", DRIVERS_TABLE, "largest_abs_in_column", column=col,
            row=lead))
        drivers.append(claim("", DRIVERS_TABLE, "above", holds=above, row=lead, column=col,
                             limit=floor))
    out.append(drivers)
    return out


def write_tolerance(rep: Report, study: Any, result: dict | None = None) -> list[Claim]:
    """The three tables of ``study`` and the paragraphs generated from them; returns the
    claims made."""
    result = study.to_dict() if result is None else result
    metric_rows = metrics_table(rep, study, result)
    yield_rows = yield_table(rep, study, result)
    fields = drivers_table(rep, study, result)
    made: list[Claim] = []
    for para in tolerance_claims(rep, result, metric_rows, yield_rows, fields):
        made += [x for x in para if isinstance(x, Claim)]
        rep.claims_paragraph(para, "sim")
    return made


def tolerance_section(ctx: Context) -> dict[str, Any]:
    """The section: histograms, the three tables, the generated sentences; returns the
    ``tolerance`` block of ``reproduce.json``
    (:meth:`~flowdivider.studies.tolerance.ToleranceStudy.to_dict`, SI)."""
    from flowdivider.plots.tolerance_plots import plot_tolerance
    from flowdivider.studies.tolerance import tolerance_study

    rep, cfg = ctx.rep, ctx.cfg
    n = cfg.tolerance_sample_count()
    study = tolerance_study(ctx.design, samples=n, seed=cfg.seed, backend=cfg.backend)
    result = study.to_dict()
    rep.section("Manufacturing tolerances (beyond the paper)", "tolerance")
    tols = result["tolerances"]
    dist = ("normal, each band 3 sigma, truncated at the band"
            if study.distribution == "normal" else "uniform over each band")
    rep.p(f"{study.samples} parts of the Table 3 valve as built (flowdivider tolerance: "
          f"Latin hypercube, seed {study.seed}, {dist}), each run through the {study.scenario} "
          "test and solved for its friction-free steady state at 50:50. Tolerances "
          '<span class="assumed">assumed</span> (the paper gives none): '
          + "; ".join(f"{n} {_band(t['unit'], t['band'])}" for n, t in tols.items())
          + ". The errors are judged against the split the nominal valve is asked for, "
          "so a mismatch of the fixed orifices counts as error.", raw=True)
    rep.figure(plot_tolerance(study, ctx.figs / "tolerance.png"),
               f"Spread over {study.samples} parts: %E_ss after the step, the friction-free "
               "static error, |E_CUDY| and the pressure loss; the nominal design dashed, "
               "the goal red.")
    write_tolerance(rep, study, result)
    if study.failed:
        reasons = "; ".join(f"{c} x {r}" for r, c in list(result["failure_reasons"].items())[:3])
        rep.p(f"{study.failed} of {study.samples} parts failed: {reasons}.", "warn")
    return result


__all__ = ["DRIVERS_TABLE", "DRIVER_ALPHA", "METRICS_TABLE", "SHOWN", "YIELD_TABLE",
           "driver_threshold", "drivers_table", "metrics_table", "tolerance_claims",
           "tolerance_section", "write_tolerance", "yield_table"]
