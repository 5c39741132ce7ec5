"""Wall time of the paper-style optimisation (issue 5): GA and Complex-RF side by side
on Eq. 15, thousands of evaluations, on all local cores, with each backend.

    python benchmarks/bench_optimize.py --budget 1000            # print
    python benchmarks/bench_optimize.py --budget 1000 --readme   # and rewrite README
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(backend: str, budget: int, workers: int | None) -> tuple[float, object]:
    from flowdivider.studies.valve_optimization import optimize_valve

    out = Path(tempfile.mkdtemp(prefix=f"fd-bench-{backend}-"))
    try:
        t = time.perf_counter()
        res = optimize_valve(algorithm="both", backend=backend, budget=budget, seed=1,
                             workers=workers, out=out / "run")
        return time.perf_counter() - t, res
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=int, default=1000, help="evaluations per optimiser")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--backends", default="scipy,fast")
    ap.add_argument("--readme", action="store_true")
    a = ap.parse_args()
    rows = []
    for backend in a.backends.split(","):
        wall, res = run(backend, a.budget, a.workers)
        runs = ", ".join(f"{k} {v.fun:.3g}" for k, v in res.runs.items())
        rows.append(f"| {backend} | {res.evaluations} | {wall:.0f} s ({wall / 60:.1f} min) | "
                    f"{res.start_max_abs_lambda:.3g} -> {res.max_abs_lambda:.3g} ({runs}) |")
        print(rows[-1], flush=True)
    head = (f"Paper-style optimisation (`python benchmarks/bench_optimize.py --budget "
            f"{a.budget}`: GA and Complex-RF side by side, {a.budget} evaluations each, "
            f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}):\n\n"
            "| backend | evaluations | wall time | max abs(lambda): Table 3 -> best |\n"
            "|---|---|---|---|\n")
    table = head + "\n".join(rows)
    print(table)
    if a.readme:
        path = ROOT / "README.md"
        text = path.read_text()
        block = f"<!-- bench:optimize -->\n{table}\n<!-- /bench:optimize -->"
        path.write_text(re.sub(r"<!-- bench:optimize -->.*?<!-- /bench:optimize -->", block,
                               text, flags=re.S))


if __name__ == "__main__":
    main()
