"""Wall time of the paper-style optimisation (issue 5): GA and Complex-RF side by side
on Eq. 15, thousands of evaluations, on all local cores, with each backend.

    python benchmarks/bench_optimize.py --budget 1000            # print
    python benchmarks/bench_optimize.py --budget 1000 --readme   # and rewrite README
    python benchmarks/bench_optimize.py --overhead               # evaluator cost alone

``--overhead`` times :class:`flowdivider.optimize.Evaluator` (runner, exact-key cache,
bookkeeping) on the sphere, whose own cost is ~1 us: microseconds per evaluation,
serial and on a 2-process pool, one candidate per batch (Complex-RF) and 50 (the GA).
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


def overhead(workers: int, batch: int, n: int, repeat: int = 3) -> float:
    """Best of ``repeat``: evaluator time per evaluation [us] for ``n`` distinct points."""
    import numpy as np

    from flowdivider.optimize import Evaluator
    from flowdivider.optimize.testfunctions import sphere

    X = np.random.default_rng(0).random((n, 5))
    best = float("inf")
    for _ in range(repeat):
        with Evaluator(sphere, workers=workers) as ev:
            ev.evaluate(X[:batch] + 10.0)  # start the pool outside the timing
            t = time.perf_counter()
            for i in range(0, n, batch):
                ev.evaluate(X[i:i + batch])
            best = min(best, (time.perf_counter() - t) / n * 1e6)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=int, default=1000, help="evaluations per optimiser")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--backends", default="scipy,fast")
    ap.add_argument("--readme", action="store_true")
    ap.add_argument("--overhead", action="store_true", help="time the evaluator alone")
    a = ap.parse_args()
    if a.overhead:
        for workers, batch in [(1, 1), (1, 50), (2, 1), (2, 50)]:
            us = overhead(workers, batch, 4000 if workers == 1 else 1000)
            print(f"workers={workers} batch={batch:2d}: {us:7.1f} us per evaluation")
        return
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
