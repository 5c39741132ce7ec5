"""The last section of the reproduction report: versions, configuration and wall times."""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path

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


#: the distributions whose versions the report states: the package, what it computes
#: with, and the optional libraries (optimiser, sensitivity, parallel runs, units)
PACKAGES = ("flowdivider", "numpy", "scipy", "numba", "matplotlib", "pymoo", "SALib",
            "dask", "distributed", "pint")


def package_version(name: str) -> str:
    """The installed version of the distribution ``name`` (``importlib.metadata``, not a
    module's ``__version__``, which SALib for one does not define); ``"not installed"``
    only when the distribution is not found."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        if name == "flowdivider":  # running from a source tree that was never installed
            return f"{__version__} (source tree, not installed)"
        return "not installed"


def versions() -> dict[str, str]:
    """Versions of the package, its dependencies, Python and the platform."""
    v = {name: package_version(name) for name in PACKAGES}
    v.update(git=git_commit(), python=platform.python_version(),
             platform=platform.platform())
    return v


def provenance_section(ctx: Context, timings: dict[str, float]) -> None:
    """9. What produced the report: versions, the run's configuration, section times."""
    rep, cfg = ctx.rep, ctx.cfg
    rep.section("Provenance", "provenance")
    rep.table(["component", "version"], [[k, v] for k, v in versions().items()],
              classes=["", ""], left_cols=2, name="versions")
    conf = {"quick": cfg.quick, "backend": cfg.backend, "seed": cfg.seed,
            "optimisation_budget_per_algorithm": cfg.optimisation_budget(),
            "tolerance_samples": cfg.tolerance_sample_count(),
            "workers": cfg.workers or ("1 for the optimisation (quick mode), all cores for "
                                       "the House of Quality" if cfg.quick else "all cores"),
            "design": ctx.design.to_dict()}
    rep.raw(f"<details><summary>configuration (JSON)</summary><pre>"
            f"{esc(dumps(conf, indent=1))}</pre></details>")
    rep.table(["section", "wall time [s]"], [[k, f"{v:.1f}"] for k, v in timings.items()])
