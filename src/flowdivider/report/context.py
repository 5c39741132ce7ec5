"""What every section of the reproduction report shares: the page, the design, the
configuration and where figures go."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from flowdivider.design import ValveDesign
from flowdivider.report.html import Report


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
    """

    quick: bool = False
    backend: str = "fast"
    workers: int | None = None
    seed: int = 1
    budget: int | None = None

    def optimisation_budget(self) -> int:
        return self.budget or (60 if self.quick else 1500)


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
