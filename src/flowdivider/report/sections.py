"""The sections of the reproduction report, in order: the one list to extend.

Each :class:`Section` names its key (in the report's timings and in the outputs the
later sections and the JSON read), the progress line announcing it, and the function
that appends it to the page.  The function receives the run's
:class:`~flowdivider.report.context.Context` and the outputs of the sections before it
(key -> what their function returned).  Headings are numbered by the page in the order
the sections run (:meth:`flowdivider.report.html.Report.section`), and cross references
name a section by its anchor (:meth:`~flowdivider.report.html.Report.ref`), so adding
a section here renumbers nothing by hand.  Provenance always comes last
(:func:`flowdivider.report.provenance.provenance_section`, it reports every section's
time).

To add a section: write ``my_section(ctx) -> data`` in its own module under
``report/`` (a heading by ``ctx.rep.section(title, anchor)``; sentences about its
tables generated from the numbers, recorded with ``ctx.rep.claim``), then add a
:class:`Section` to :data:`SECTIONS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from flowdivider.report.calibration import calibration_section, disagreement_section
from flowdivider.report.context import Context
from flowdivider.report.hoq import house_of_quality_section
from flowdivider.report.model_sections import ratio_section, stability_section, standard_section
from flowdivider.report.optimisation import STAMP_NAME, optimisation_section, prepare_run_dir
from flowdivider.report.rig import rig_section
from flowdivider.report.sync import sync_section
from flowdivider.report.tolerance import tolerance_section


@dataclass(frozen=True)
class Section:
    """One section of the report: ``key``, the progress ``message`` (a string or a
    function of the context) and ``run(ctx, outputs) -> data``."""

    key: str
    message: str | Callable[[Context], str]
    run: Callable[[Context, dict[str, Any]], Any]

    def announce(self, ctx: Context) -> str:
        return self.message(ctx) if callable(self.message) else self.message


#: the report's sections, in page order
SECTIONS: tuple[Section, ...] = (
    Section("ratio", "ideal ratio curve (Eq. 6) against the static model",
            lambda ctx, _: ratio_section(ctx)),
    Section("standard", "standard test (Fig. 5) and its error areas (Fig. 6)",
            lambda ctx, _: standard_section(ctx)),
    Section("stability", "stability at the nominal point",
            lambda ctx, _: stability_section(ctx)),
    Section("house_of_quality", "House of Quality (one-at-a-time sensitivities)",
            lambda ctx, _: house_of_quality_section(ctx)),
    Section("optimisation",
            lambda ctx: ("optimisation: GA and Complex-RF side by side, budget "
                         f"{ctx.cfg.optimisation_budget()} each"),
            lambda ctx, done: optimisation_section(ctx, done.get("house_of_quality"))),
    Section("rig", "rig experiments: Fig. 9-10, Tables 4-5, Fig. 13",
            lambda ctx, _: rig_section(ctx)),
    Section("disagreement", "which assumed parameter the disagreement depends on",
            lambda ctx, done: disagreement_section(ctx, done["rig"])),
    Section("calibration", "calibration of friction and pilot line against Tables 4-5 "
            "(Table 5's middle row held out)", lambda ctx, _: calibration_section(ctx)),
    Section("sync", "two cylinders in step: the valve beside a conventional divider",
            lambda ctx, _: sync_section(ctx)),
    Section("tolerance",
            lambda ctx: (f"manufacturing tolerances: {ctx.cfg.tolerance_sample_count()} "
                         "parts"),
            lambda ctx, _: tolerance_section(ctx)),
)


__all__ = ["SECTIONS", "STAMP_NAME", "Section", "prepare_run_dir"]
