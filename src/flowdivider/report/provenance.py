"""Section 9 of the reproduction report: versions, configuration and wall times."""

from __future__ import annotations

import platform
import subprocess
from pathlib import Path

import numpy as np

from flowdivider import __version__
from flowdivider.files import dumps
from flowdivider.report.context import Context
from flowdivider.report.html import esc


def git_commit() -> str:
    """Short hash of the checkout this package runs from, or ``"unknown"``."""
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict[str, str]:
    """Versions of the package, its dependencies, Python and the platform."""
    import matplotlib
    import numba
    import scipy

    v = {"flowdivider": __version__, "git": git_commit(),
         "python": platform.python_version(), "numpy": np.__version__,
         "scipy": scipy.__version__, "numba": numba.__version__,
         "matplotlib": matplotlib.__version__, "platform": platform.platform()}
    for mod in ("pymoo", "SALib", "dask"):
        try:
            v[mod] = __import__(mod).__version__
        except (ImportError, AttributeError):
            v[mod] = "not installed"
    return v


def provenance_section(ctx: Context, timings: dict[str, float]) -> None:
    """9. What produced the report: versions, the run's configuration, section times."""
    rep, cfg = ctx.rep, ctx.cfg
    rep.h2("9. Provenance", "provenance")
    rep.table(["component", "version"], [[k, v] for k, v in versions().items()],
              classes=["", ""], left_cols=2)
    conf = {"quick": cfg.quick, "backend": cfg.backend, "seed": cfg.seed,
            "optimisation_budget_per_algorithm": cfg.optimisation_budget(),
            "workers": cfg.workers or "all cores", "design": ctx.design.to_dict()}
    rep.raw(f"<details><summary>configuration (JSON)</summary><pre>"
            f"{esc(dumps(conf, indent=1))}</pre></details>")
    rep.table(["section", "wall time [s]"], [[k, f"{v:.1f}"] for k, v in timings.items()])
