"""Wall time of the paper-style optimisation (issue 5): GA and Complex-RF side by side
on Eq. 15, thousands of evaluations, on all local cores, with each backend.

    python benchmarks/bench_optimize.py                          # print (1500 each)
    python benchmarks/bench_optimize.py --readme                 # and rewrite README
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


def run(backend: str, budget: int, workers: int | None, keep: Path | None = None
        ) -> tuple[float, object]:
    """Wall time [s] and result of ``optimize_valve`` (both algorithms) with a run log;
    ``keep``: the run directory to keep (else a temporary one)."""
    from flowdivider.studies.valve_optimization import optimize_valve

    out = keep or Path(tempfile.mkdtemp(prefix=f"fd-bench-{backend}-")) / "run"
    try:
        t = time.perf_counter()
        res = optimize_valve(algorithm="both", backend=backend, budget=budget, seed=1,
                             workers=workers, out=out)
        return time.perf_counter() - t, res
    finally:
        if keep is None:
            shutil.rmtree(out.parent, ignore_errors=True)


def reference_per_evaluation(log: Path, n: int) -> float:
    """Mean wall time [s] of one serial evaluation on the reference backend, over ``n``
    designs spread over the fast run's evaluation log (the designs the optimisers
    actually visited, the failed ones included); each design's time the faster of two
    evaluations (timeit's rule, as for the fast runs: this machine has slow phases).
    The mean, not the median: the total of the evaluations is their number times their
    mean, and the times are skewed (a design whose record is continued costs twice);
    the median had estimated 94-98 ms where the whole reference optimisation measured
    113 ms an evaluation (``--full-reference``)."""
    import json

    import numpy as np

    from flowdivider.studies.valve_optimization import ValveObjective

    lines = (log / "evaluations.jsonl").read_text().splitlines()
    pick = np.linspace(0, len(lines) - 1, n).astype(int)
    obj = ValveObjective(backend="scipy")
    times = []
    for i in pick:
        x = np.array(json.loads(lines[i])["x"])
        best = float("inf")
        for _ in range(2):
            t = time.perf_counter()
            obj.evaluate(x)
            best = min(best, time.perf_counter() - t)
        times.append(best)
    return float(np.mean(times))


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
    ap.add_argument("--budget", type=int, default=1500, help="evaluations per optimiser")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--full-reference", action="store_true",
                    help="run the whole optimisation on the reference backend serially "
                         "(minutes) instead of timing a sample of its evaluations")
    ap.add_argument("--sample", type=int, default=40,
                    help="reference evaluations timed for the estimate (default 40)")
    ap.add_argument("--readme", action="store_true")
    ap.add_argument("--overhead", action="store_true", help="time the evaluator alone")
    a = ap.parse_args()
    if a.overhead:
        for workers, batch in [(1, 1), (1, 50), (2, 1), (2, 50)]:
            us = overhead(workers, batch, 4000 if workers == 1 else 1000)
            print(f"workers={workers} batch={batch:2d}: {us:7.1f} us per evaluation")
        return
    keep = Path(tempfile.mkdtemp(prefix="fd-bench-fast-")) / "run"
    try:
        run("fast", 20, a.workers)  # load the compiled core outside the timing
        wall, res = run("fast", a.budget, a.workers, keep)
        walls = [wall] + [run("fast", a.budget, a.workers)[0] for _ in range(2)]
        wall = min(walls)  # the fastest of three (the same optimisation each time)
        print("fast runs: " + ", ".join(f"{w:.2f} s" for w in walls), flush=True)
        runs = ", ".join(f"{k} {v.fun:.3g}" for k, v in res.runs.items())
        rows = [f"| fast (compiled, batch path), fastest of 3 | {res.evaluations} | "
                f"{wall:.1f} s | "
                f"{wall / res.evaluations * 1e3:.2f} ms | "
                f"{res.start_max_abs_lambda:.3g} -> {res.max_abs_lambda:.3g} ({runs}) |"]
        print(rows[-1], flush=True)
        if a.full_reference:
            rwall, rres = run("scipy", a.budget, 1)
            rruns = ", ".join(f"{k} {v.fun:.3g}" for k, v in rres.runs.items())
            rows.append(f"| scipy reference, serial | {rres.evaluations} | {rwall:.0f} s | "
                        f"{rwall / rres.evaluations * 1e3:.1f} ms | "
                        f"{rres.start_max_abs_lambda:.3g} -> {rres.max_abs_lambda:.3g} "
                        f"({rruns}) |")
        else:
            per = reference_per_evaluation(keep, a.sample)
            rwall = per * res.evaluations
            rows.append(f"| scipy reference, serial (mean of {a.sample} of the same "
                        f"designs, each the faster of 2, x {res.evaluations}) | "
                        f"{res.evaluations} | {rwall:.0f} s "
                        f"| {per * 1e3:.1f} ms | |")
        print(rows[-1], flush=True)
        rows.append(f"| speed-up | | {rwall / wall:.0f}x | | |")
    finally:
        shutil.rmtree(keep.parent, ignore_errors=True)
    head = (f"Paper-style optimisation (`python benchmarks/bench_optimize.py --budget "
            f"{a.budget}`: GA and Complex-RF side by side, {a.budget} evaluations each, "
            f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}):\n\n"
            "| backend | evaluations | wall time | per evaluation | max abs(lambda): "
            "Table 3 -> best |\n|---|---|---|---|---|\n")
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
