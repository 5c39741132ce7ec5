"""``flowdivider reproduce``: the paper rerun, simulation beside experiment, as one report.

Sections, in the order of :data:`flowdivider.report.sections.SECTIONS` (each marks
which numbers come from the paper, which from the simulation and which parameters are
assumed): the ideal ratio (Eq. 6) against the static and dynamic models, the standard
test (Fig. 5) and its error areas (Fig. 6), stability
(:mod:`flowdivider.report.model_sections`); the House of Quality beside Table 1
(:mod:`flowdivider.report.hoq`); the optimisation (GA and Complex-RF side by side,
Pareto front) beside Table 3, with its convergence and bounds verdicts
(:mod:`flowdivider.report.optimisation`); the rig experiments (Figs. 9-10, Tables 4-5,
Fig. 13, :mod:`flowdivider.report.rig`), the disagreement and the calibration
(:mod:`flowdivider.report.calibration`); beyond the paper, two cylinders in step on
the valve and a conventional divider (:mod:`flowdivider.report.sync`) and the
manufacturing-tolerance Monte Carlo (:mod:`flowdivider.report.tolerance`); provenance
(versions, configuration, :mod:`flowdivider.report.provenance`).

Output in ``out``: ``report.html`` (self-contained, figures embedded),
``figures/*.png``, ``reproduce.json`` (:meth:`ReproduceResult.to_dict`: besides the
results, every named table as displayed and every claim the text makes about them,
:mod:`flowdivider.report.claims`) and the optimisation's run logs under
``optimisation/``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flowdivider import __version__
from flowdivider.design import ValveDesign
from flowdivider.files import check_output_dir, write_json
from flowdivider.report.context import Context, ReproduceConfig
from flowdivider.report.html import Report
from flowdivider.report.provenance import provenance_section
from flowdivider.report.rig import FIG13_PHI_FRAC
from flowdivider.report.sections import SECTIONS, Section
from flowdivider.studies.paperdata import CITATION, TABLE4, TABLE5


@dataclass(frozen=True)
class ReproduceResult:
    """What ``reproduce`` found; :meth:`to_dict` is the command's JSON.

    Attributes
    ----------
    report : Path
        The ``report.html`` written.
    table4, table5 : list of dict
        Rows ``{"dp_fixed" | "dp_l": Pa, "Qs": m^3/s, "paper": {...}, "simulated":
        {...}}``, each inner object with ``ess_percent`` [%] and ``ecudy`` [m^3].
    trends : dict
        The paper's Sec. 5 trends, name -> reproduced (bool).
    calibration, optimisation, hoq : dict
        Summaries of the calibration, optimisation and House of Quality sections.
    sync : dict
        The cylinders-in-step cases (key ``A``, ``B``, ``C`` -> ``label``,
        ``description``, ``phi_frac``, ``bore1``, ``bore2`` [m], ``match_areas``,
        ``t_end`` [s] and ``dividers``: divider -> ``sync_error_max``,
        ``sync_error_end``, ``time_of_max``, ``y1``, ``y2``, SI), from
        :func:`flowdivider.report.sync.sync_section`.
    tolerance : dict
        The tolerance study as ``flowdivider tolerance --json`` gives it
        (:meth:`flowdivider.studies.tolerance.ToleranceStudy.to_dict`).
    timings : dict
        Wall time of each section [s].
    tables : dict
        Every named table of the page as displayed (name -> ``{"title", "header",
        "rows"}``).
    claims : list of dict
        Every statement the text makes about those tables
        (:class:`flowdivider.report.claims.Claim`).
    """

    report: Path
    table4: list
    table5: list
    trends: dict
    calibration: dict
    optimisation: dict
    hoq: dict
    timings: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)
    claims: list = field(default_factory=list)
    sync: dict = field(default_factory=dict)
    tolerance: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"report": str(self.report), "table4": self.table4, "table5": self.table5,
                "trends": self.trends, "calibration": self.calibration,
                "optimisation": self.optimisation, "house_of_quality": self.hoq,
                "sync": self.sync, "tolerance": self.tolerance,
                "timings": self.timings, "tables": self.tables, "claims": self.claims}


def _log(msg: str) -> None:
    print(f"[reproduce] {msg}", file=sys.stderr, flush=True)


def _row_dict(row, sim, key: str, band=None) -> dict:
    """One Table 4/5 row for the JSON: the paper's numbers beside the simulated ones.

    ``simulated.ecudy`` is Eq. 12 as printed [m^3], ``ecudy_guo`` Guo's order (its
    negative, the sign the paper's tables carry); ``error_percent`` the signed steady
    error [%]; ``t_end`` the record used [s]; ``steady`` the run's verdict;
    ``stick_band_percent`` the signed error at the dead band's ``-F`` and ``+F`` edges
    and ``friction_free_percent`` at its centre [%].
    """
    sim_d = {"ess_percent": sim.ess_percent, "ecudy": sim.ecudy, "ecudy_guo": sim.ecudy_guo,
             "error_percent": sim.error_percent, "t_end": sim.t_end, "steady": sim.steady}
    if band is not None:
        sim_d.update(stick_band_percent=[band.error_percent[0], band.error_percent[2]],
                     friction_free_percent=band.free_percent, stick_band_force=band.force,
                     stops_at=band.edge_of(sim.error_percent))
    return {key: row.dP_fixed if key == "dp_fixed" else row.dP_L,
            "Qs": row.Qs,
            "paper": {"ess_percent": row.ess_percent, "ecudy": row.ecudy},
            "simulated": sim_d}


def _calibration_dict(cal) -> dict:
    """Section 8's summary for the JSON: values, standard errors, hold-out prediction."""
    rows = TABLE4 + TABLE5
    held = [i for i, r in enumerate(rows) if any(r is h for h in cal.holdout_rows)]
    return {"values": cal.values, "stderr": cal.stderr, "start": cal.start,
            "cost": cal.cost, "nfev": cal.nfev,
            "holdout": [r.source + f" dP_L {r.dP_L:g}" for r in cal.holdout_rows],
            "holdout_prediction": [
                {"row": rows[i].source, "dp_fixed": rows[i].dP_fixed, "dp_l": rows[i].dP_L,
                 "paper_ess_percent": rows[i].ess_percent,
                 "default_ess_percent": cal.before[i].ess_percent,
                 "calibrated_ess_percent": cal.after[i].ess_percent} for i in held],
            "calibrated_ess_percent": [a.ess_percent for a in cal.after]}


def _introduction(rep: Report, cfg: ReproduceConfig) -> None:
    mode = " (quick mode: small optimisation budgets)" if cfg.quick else ""
    rep.p(f"Reproduces {CITATION}. Generated {time.strftime('%Y-%m-%d %H:%M:%S %Z')} by "
          f"flowdivider {__version__}{mode}.")
    rep.raw('<p class="note">Colour key: <span class="paper">numbers from the paper</span>, '
            '<span class="sim">numbers from this simulation</span>, '
            '<span class="assumed">assumed parameters (the paper does not give them)</span>. '
            "All simulations use the Table 3 design with the fixed values (delta = 3 um, "
            "t_rim = 0.8 mm) and the assumed defaults listed in docs/model.md.</p>")


def run_sections(ctx: Context, sections: tuple[Section, ...] = SECTIONS
                 ) -> tuple[dict[str, Any], dict[str, float]]:
    """Each section in order, announced through ``ctx.say``; returns the outputs (key
    -> what the section returned) and each section's wall time [s]."""
    done: dict[str, Any] = {}
    timings: dict[str, float] = {}
    for sec in sections:
        t0 = time.perf_counter()
        ctx.say(sec.announce(ctx))
        done[sec.key] = sec.run(ctx, done)
        timings[sec.key] = time.perf_counter() - t0
    return done, timings


def reproduce(out: str | Path = "report", *, config: ReproduceConfig | None = None,
              progress: Callable[[str], None] | None = _log) -> ReproduceResult:
    """Run every section and write ``out/report.html`` (and its figures and data).

    Parameters
    ----------
    out : str or Path
        Output directory (created).  Checked before any work: an existing file, a
        device, a path under a file or an unwritable directory is a
        :class:`~flowdivider.errors.ParameterError` naming it.  Run again onto the same
        directory, the report is replaced and the optimisation resumes its logged run
        when nothing that decides it changed (a finished run costs no new evaluation),
        else starts afresh (:func:`flowdivider.report.optimisation.prepare_run_dir`).
    config : ReproduceConfig, optional
        Budgets, backend, workers, seed (default: the full run).
    progress : callable, optional
        Receives one line per section and calibration step (default: stderr).
    """
    cfg = config or ReproduceConfig()
    check_output_dir(out, "out")
    say = progress or (lambda _m: None)
    t_all = time.perf_counter()
    rep = Report("flowdivider: the variable-ratio flow divider paper, reproduced")
    ctx = Context(rep=rep, design=ValveDesign.paper_optimum(), cfg=cfg, out=Path(out),
                  say=say)
    ctx.figs.mkdir(parents=True, exist_ok=True)
    _introduction(rep, cfg)
    done, timings = run_sections(ctx)
    timings["total"] = time.perf_counter() - t_all
    provenance_section(ctx, timings)
    path = rep.write(ctx.out / "report.html")
    rig, hoq = done["rig"], done["house_of_quality"]
    result = ReproduceResult(
        report=path,
        table4=[_row_dict(r, s, "dp_fixed", b) for r, s, b in
                zip(TABLE4, rig.table4, rig.bands4 or [None] * 3, strict=True)],
        table5=[_row_dict(r, s, "dp_l", b) for r, s, b in
                zip(TABLE5, rig.table5, rig.bands5 or [None] * 3, strict=True)],
        trends=rig.trends,
        calibration=_calibration_dict(done["calibration"]),
        optimisation=done["optimisation"], hoq=hoq.to_dict(), timings=timings,
        sync=done["sync"], tolerance=done["tolerance"],
        tables={k: t.to_dict() for k, t in rep.tables.items()},
        claims=[c.to_dict() for c in rep.resolved_claims()])
    write_json(ctx.out / "reproduce.json", result.to_dict(), indent=1)
    say(f"wrote {path} in {timings['total']:.0f} s")
    return result


__all__ = ["FIG13_PHI_FRAC", "ReproduceConfig", "ReproduceResult", "reproduce"]
