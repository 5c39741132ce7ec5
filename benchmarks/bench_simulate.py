"""Side-by-side benchmark of the two simulation backends (issue 6), in one run.

    python benchmarks/bench_simulate.py                 # print the table
    python benchmarks/bench_simulate.py --readme        # and rewrite README's table

Measures, on this machine:
* the standard test with the scipy reference and the fast path (the fastest and the
  median of 31 repeats each, after compilation) and their ratios: the fastest is
  timeit's rule for a shared machine, the medians show the spread;
* a batch of 1000 designs (a +-5 % Monte Carlo sample around Table 3) through
  ``simulate_batch`` (the fastest of three) against 1000 reference runs (the
  reference's median time per design on a subsample of the same designs, each design's
  faster of two runs, times 1000: running 1000 reference runs would take ~10 minutes
  and measure nothing new);
* peak memory (resident set) of a process that runs the batch;
* a fresh machine's first run (empty compile cache; the fastest of three, all three
  printed) and the first call in a fresh process with the cache warm;
* the largest difference between the backends' load flows and metrics.

Each run ends when steady (simulation/steadiness.py): the standard test of Table 3 is
integrated to 1 s and continued to 2 s; so is a batch design that is not steady at 1 s.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn, *args, **kwargs):
    """``(fn(*args, **kwargs), seconds)`` with the garbage collector off during the call
    (timeit's convention).  No collection right before it: a full collection walks the
    whole heap and leaves the caches cold, which costs the next call ~0.6 ms."""
    import gc

    gc.disable()
    try:
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        return out, time.perf_counter() - t
    finally:
        gc.enable()


def _sample(n: int, seed: int = 3):
    import flowdivider as fd

    rng = np.random.default_rng(seed)
    base = fd.ValveDesign.paper_optimum()
    return [base.with_values(**{k: getattr(base, k) * rng.uniform(0.95, 1.05)
                                for k in ("r", "b", "dPt", "PoPt", "Fo")})
            for _ in range(n)]


def _child_batch(n: int) -> dict:
    """Run in a fresh process: the batch, its wall time and the process's peak RSS."""
    import resource

    from flowdivider.simulation import simulate_batch

    designs = _sample(n)
    simulate_batch(designs[:4])  # compile / load cache
    walls = []
    for _ in range(3):  # the fastest of three, as for the single runs (timeit's rule)
        res, wall = _timed(simulate_batch, designs)
        walls.append(wall)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {"wall": min(walls), "walls": walls, "ok": int(res.ok.sum()), "n": n,
            "peak_rss": peak}


def _fresh_compile() -> tuple[float, bool]:
    """A fresh machine's first run: a process with an empty numba cache (a temporary
    ``NUMBA_CACHE_DIR``) imports the package and runs the standard test; its wall time
    [s] and whether it announced the compilation on stderr."""
    import os
    import tempfile

    code = ("import time; t=time.perf_counter(); import flowdivider as fd; "
            "fd.simulate(None, fd.standard_test()); print(time.perf_counter()-t)")
    with tempfile.TemporaryDirectory(prefix="fd-numba-") as cache:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, env={**os.environ, "NUMBA_CACHE_DIR": cache})
    return (float(out.stdout.strip().splitlines()[-1]),
            "compiling the simulation core" in out.stderr)


def _first_call() -> float:
    code = ("import time; t=time.perf_counter(); import flowdivider as fd; "
            "fd.simulate(None, fd.standard_test()); print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=31)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--ref-sample", type=int, default=10)
    ap.add_argument("--readme", action="store_true")
    ap.add_argument("--child", type=int, default=0, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(_child_batch(a.child)))
        return

    import flowdivider as fd
    from flowdivider.simulation import simulate

    sc = fd.standard_test()
    d = fd.ValveDesign.paper_optimum()
    simulate(d, sc, backend="fast")
    ref_t, fast_t = [], []
    # each call timed as timeit does (garbage collector off during the call), for both
    # backends alike: otherwise a collection triggered by the other backend's garbage
    # lands in whichever call comes next
    # and each backend's repeats in a block of their own (each measured warm, as a user
    # running many simulations sees it), reference first
    for _ in range(a.repeats):
        ref, dt = _timed(simulate, d, sc, backend="scipy")
        ref_t.append(dt)
    for _ in range(a.repeats):
        fast, dt = _timed(simulate, d, sc, backend="fast")
        fast_t.append(dt)
    # the speed-up from the fastest of the repeats of each backend (timeit's rule: the
    # minimum is what the machine can do; higher values are other processes
    # interfering, and this shared machine has phases of about 0.1 s in which
    # everything runs up to twice as slow); the medians are printed beside it
    t_ref, t_fast = float(np.min(ref_t)), float(np.min(fast_t))
    med_ref, med_fast = float(np.median(ref_t)), float(np.median(fast_t))
    n = min(ref.t.size, fast.t.size)  # records end when steady: compare what both have
    dq = float(max(np.max(np.abs(ref.QL1[:n] - fast.QL1[:n])),
                   np.max(np.abs(ref.QL2[:n] - fast.QL2[:n]))) / 1e-3)
    dm = max(abs(fast.metrics[k] - ref.metrics[k]) / abs(ref.metrics[k])
             for k in ("ess_percent", "ecudy", "ecu", "pressure_loss"))
    dess = abs(fast.metrics["ess_percent"] - ref.metrics["ess_percent"])
    # reference per design on a subsample of the batch's designs
    sub = _sample(a.batch)[: a.ref_sample]
    per = []
    for dd in sub:  # each design's faster of two runs (this machine has slow phases)
        per.append(min(_timed(simulate, dd, sc, backend="scipy")[1] for _ in range(2)))
    t_ref_design = float(np.median(per))
    child = subprocess.run([sys.executable, __file__, "--child", str(a.batch)],
                           capture_output=True, text=True, check=True)
    b = json.loads(child.stdout.strip().splitlines()[-1])
    first = _first_call()
    # three fresh machines (empty caches): the fastest, as for the repeats above, and all
    trials = [_fresh_compile() for _ in range(3)]
    compile_s, announced = min(trials)[0], all(a for _, a in trials)
    compile_all = ", ".join(f"{c:.1f}" for c, _ in trials)
    rows = [
        ("standard test, scipy reference (Radau), fastest (median) of "
         f"{a.repeats}", f"{t_ref * 1e3:.1f} ms ({med_ref * 1e3:.1f} ms)"),
        ("standard test, fast path (numba Rodas5P), fastest (median) of "
         f"{a.repeats}", f"{t_fast * 1e3:.2f} ms ({med_fast * 1e3:.2f} ms)"),
        ("speed-up, one standard test (fastest; medians)",
         f"{t_ref / t_fast:.0f}x ({med_ref / med_fast:.0f}x)"),
        (f"batch of {b['n']} designs, fast path ({b['ok']} ok), fastest of 3",
         f"{b['wall']:.2f} s ({', '.join(f'{w:.2f}' for w in b['walls'])} s; "
         f"{b['n'] / b['wall']:.0f} designs/s)"),
        (f"{b['n']} reference runs (median over {len(per)} of the designs, each the faster "
         f"of 2: {t_ref_design * 1e3:.0f} ms, x {b['n']})", f"{t_ref_design * b['n']:.0f} s"),
        ("speed-up, batch against reference runs", f"{t_ref_design * b['n'] / b['wall']:.0f}x"),
        ("peak memory of the batch process (RSS)", f"{b['peak_rss'] / 2**20:.0f} MiB"),
        ("first run on a fresh machine (empty compile cache: compile + run), fastest of 3",
         f"{compile_s:.1f} s ({compile_all} s)"
         f"{', announced on stderr' if announced else ', NOT announced'}"),
        ("first call in a fresh process (import + cached compile + run)", f"{first:.2f} s"),
        ("largest load-flow difference between backends", f"{dq * 100:.4f} % of Q_s"),
        ("largest metric difference between backends", f"{dm * 100:.3f} %"),
        ("%E_ss difference between backends", f"{dess:.2g} points"),
        ("standard test record (ends when steady), reference / fast",
         f"{ref.t[-1]:g} s / {fast.t[-1]:g} s"),
    ]
    table = "| quantity | measured |\n|---|---|\n" + "\n".join(f"| {k} | {v} |" for k, v in rows)
    import os
    import platform

    head = (f"Measured by `python benchmarks/bench_simulate.py` on {platform.machine()} with "
            f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}:\n\n")
    print(head + table)
    if a.readme:
        path = ROOT / "README.md"
        text = path.read_text()
        block = f"<!-- bench:simulate -->\n{head}{table}\n<!-- /bench:simulate -->"
        new = re.sub(r"<!-- bench:simulate -->.*?<!-- /bench:simulate -->", block, text,
                     flags=re.S)
        path.write_text(new)


if __name__ == "__main__":
    main()
