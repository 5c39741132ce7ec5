"""What every section of the reproduction report shares: the page, the design, the
configuration and where figures go."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from flowdivider.design import ValveDesign
from flowdivider.report.html import Report

#: parts of the tolerance Monte Carlo: quick (about 1 s on the fast path, most of it the
#: parts' static solves; the yield's standard error at most 5 points) and full (about
#: 10 s; at most 1.6 points)
QUICK_TOLERANCE_SAMPLES = 100
FULL_TOLERANCE_SAMPLES = 1000


@dataclass(frozen=True)
class ReproduceConfig:
    """Settings of one ``flowdivider reproduce`` run.

    Attributes
    ----------
    quick : bool
        Small optimisation and calibration budgets (a couple of minutes in all).
    backend : str
        Simulation backend, ``"fast"`` or ``"scipy"``.
    workers : int or None
        Worker processes for the optimisation and the House of Quality (None: 1 in
        quick mode for the optimisation, else all cores).
    seed : int
        Optimiser seed.
    budget : int or None
        Evaluations per optimiser (None: 60 quick, 1500 full).
    tolerance_samples : int or None
        Parts of the manufacturing-tolerance Monte Carlo (None: :data:`QUICK_TOLERANCE_
        SAMPLES` quick, :data:`FULL_TOLERANCE_SAMPLES` full).
    """

    quick: bool = False
    backend: str = "fast"
    workers: int | None = None
    seed: int = 1
    budget: int | None = None
    tolerance_samples: int | None = None

    def optimisation_budget(self) -> int:
        return self.budget or (60 if self.quick else 1500)

    def tolerance_sample_count(self) -> int:
        if self.tolerance_samples is not None:
            return self.tolerance_samples
        return QUICK_TOLERANCE_SAMPLES if self.quick else FULL_TOLERANCE_SAMPLES


@dataclass(frozen=True)
class Context:
    """One run's page (``rep``, appended to by every section) and its settings."""

    rep: Report
    design: ValveDesign
    cfg: ReproduceConfig
    out: Path
    say: Callable[[str], None]

    @property
    def figs(self) -> Path:
        """Directory of the figure files."""
        return self.out / "figures"
