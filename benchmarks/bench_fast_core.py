"""Speed of the compiled core (``simulation.rosenbrock`` bound to the valve in ``simulation.fast``).

Plain script::

    python benchmarks/bench_fast_core.py              # standard step + 1000-design batch
    python benchmarks/bench_fast_core.py --latency    # + first-call latency, cold/warm cache
    python benchmarks/bench_fast_core.py --designs 200 --repeat 20 --json

What is timed
-------------
* the standard test (nominal ``ValveDesign()``, Qs = 1e-3, phi_frac = 0.5, both loads
  at ``A_L``, ``A_L1 -> A_L_step`` at 0.4 s, to 1.0 s, 1001 output points): the
  median of ``--repeat`` calls of ``run_fast`` after a warm-up call, and the same for
  the bare compiled kernel (without argument checking and packing);
* a batch of ``--designs`` random designs (dPt, PoPt, Fo, mass, friction, volumes
  varied around the nominal) through the same test: ``equilibrium_fast_batch`` then
  ``run_fast_batch``, serial and on threads; designs per second and the peak memory
  (Python allocations by tracemalloc, which numpy reports to, and the process's
  peak resident set);
* with ``--latency``: the first ``run_fast`` call in a fresh interpreter with an empty
  numba cache (compilation) and with the cache filled (loading), import excluded.

Functions return plain dicts so the side-by-side benchmark can reuse them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np

from flowdivider import model, sizing, steady
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.scenarios import signals as inputs
from flowdivider.simulation import _packing, fast, rosenbrock
from flowdivider.simulation._rosenbrock_steps import work_arrays


def standard_case(design: ValveDesign | None = None, n_out: int = 1001) -> dict:
    """Inputs of the standard test for one design: ``y0, p, segs, t_out, u0``."""
    d = design or ValveDesign()
    s = sizing.size_design(d)
    p = model.build_params(d, sizing=s)
    u0 = np.array([d.Qs_nom, 0.5, s.A_L, s.A_L, 0.0, 0.0, 0.0, 0.0])
    sig = [inputs.Constant(d.Qs_nom), inputs.Constant(0.5),
           inputs.Step(0.4, s.A_L, s.A_L_step), inputs.Constant(s.A_L),
           inputs.Constant(0.0), inputs.Constant(0.0),
           inputs.Constant(0.0), inputs.Constant(0.0)]
    return {"y0": steady.static_equilibrium(p, u0), "p": p, "u0": u0,
            "segs": inputs.segments(sig, 1.0), "t_out": np.linspace(0.0, 1.0, n_out)}


def bench_single(repeat: int = 20) -> dict:
    """Median wall time of one standard test after a warm-up call [s]."""
    c = standard_case()
    r = fast.run_fast(c["y0"], c["p"], c["segs"], c["t_out"])  # warm-up (compile/load)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fast.run_fast(c["y0"], c["p"], c["segs"], c["t_out"])
        times.append(time.perf_counter() - t0)
    # the bare kernel: what a caller that packs once would pay
    packed = _packing.pack_segments([c["segs"]], model.N_INPUTS)
    Y = np.empty((1, c["t_out"].size, model.N_STATES))
    info = np.zeros((1, rosenbrock.N_INFO))
    args = (c["y0"][None].copy(), c["p"][None].copy(), *packed, c["t_out"], 1e-6,
            fast.DEFAULT_ATOL.copy(), model.STATE_SCALE.copy(), 500_000, np.inf, False, Y,
            info, model.moving_states(c["p"]))
    work = work_arrays(model.N_STATES, model.N_INPUTS, model.N_OUTPUTS)
    fast.MODEL_INTEGRATOR.kernel(0, 1, *args, *work)
    kt = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fast.MODEL_INTEGRATOR.kernel(0, 1, *args, *work)
        kt.append(time.perf_counter() - t0)
    return {"median_s": float(np.median(times)), "min_s": float(np.min(times)),
            "kernel_median_s": float(np.median(kt)), "status": r.status,
            "n_steps": r.n_steps, "n_rejected": r.n_rejected, "n_jac": r.n_jac,
            "n_fev": r.n_fev, "us_per_fev": float(np.median(kt)) / r.n_fev * 1e6}


def random_designs(n: int, seed: int = 1) -> list[ValveDesign]:
    """``n`` sizable designs varied around the nominal one (a population of an optimiser)."""
    rng = np.random.default_rng(seed)
    base = ValveDesign()
    out: list[ValveDesign] = []
    while len(out) < n:
        f = rng.uniform(0.8, 1.2, 8)
        try:
            d = dataclasses.replace(
                base, dPt=base.dPt * f[0], PoPt=min(0.95, base.PoPt * f[1]),
                Fo=min(0.9, base.Fo * f[2]), mass=base.mass * f[3],
                F_c=base.F_c * f[4], F_s=max(base.F_s * f[5], base.F_c * f[4]),
                V_a=base.V_a * f[6], V_L=base.V_L * f[7])
            sizing.size_design(d)
        except ParameterError:
            continue
        out.append(d)
    return out


def bench_batch(n: int = 1000, n_out: int = 1001, seed: int = 1) -> dict:
    """Designs per second of ``equilibrium_fast_batch`` + ``run_fast_batch``; peak memory."""
    designs = random_designs(n, seed)
    cases = [standard_case(d, n_out) for d in designs[:1]]  # warm-up
    c0 = cases[0]
    fast.run_fast_batch(c0["y0"], c0["p"], [c0["segs"]] * 2, c0["t_out"])
    P, U0, segs, Yg = [], [], [], []
    for d in designs:
        s = sizing.size_design(d)
        p = model.build_params(d, sizing=s)
        u0 = np.array([d.Qs_nom, 0.5, s.A_L, s.A_L, 0.0, 0.0, 0.0, 0.0])
        sig = [inputs.Constant(d.Qs_nom), inputs.Constant(0.5),
               inputs.Step(0.4, s.A_L, s.A_L_step), inputs.Constant(s.A_L),
               inputs.Constant(0.0), inputs.Constant(0.0),
               inputs.Constant(0.0), inputs.Constant(0.0)]
        z = steady._ideal_guess(p, u0)
        yg = np.zeros(model.N_STATES)
        steady.equilibrium_state(z / steady.Z_SCALE, yg)
        P.append(p)
        U0.append(u0)
        segs.append(inputs.segments(sig, 1.0))
        Yg.append(yg)
    P, U0, Yg = np.array(P), np.array(U0), np.array(Yg)
    t_out = np.linspace(0.0, 1.0, n_out)
    t0 = time.perf_counter()
    Y0, ok = fast.equilibrium_fast_batch(Yg, P, U0)
    t_eq = time.perf_counter() - t0
    res = {"designs": n, "n_out": n_out, "equilibrium_s": t_eq,
           "equilibrium_ok": int(ok.sum())}
    keep = np.nonzero(ok)[0]
    segs_ok = [segs[i] for i in keep]
    for parallel in (False, True):
        tracemalloc.start()
        t0 = time.perf_counter()
        b = fast.run_fast_batch(Y0[keep], P[keep], segs_ok, t_out, parallel=parallel)
        el = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        key = "threads" if parallel else "serial"
        res[f"{key}_s"] = el
        res[f"{key}_designs_per_s"] = keep.size / el
        res[f"{key}_peak_traced_MiB"] = peak / 2**20
        res[f"{key}_failed"] = int((b.status != 0).sum())
        res[f"{key}_median_steps"] = float(np.median(b.n_steps))
    res["result_MiB"] = b.Y.nbytes / 2**20
    res["peak_rss_MiB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    res["workers"] = _packing.n_workers()
    return res


_LATENCY_SNIPPET = """
import time, numpy as np
import sys; sys.path.insert(0, {here!r})
from bench_fast_core import standard_case
from flowdivider.simulation import fast
c = standard_case()
t0 = time.perf_counter()
r = fast.run_fast(c["y0"], c["p"], c["segs"], c["t_out"])
print(time.perf_counter() - t0, r.status)
"""


def bench_latency() -> dict:
    """First-call latency of ``run_fast`` in a fresh process: empty cache, then filled [s]."""
    here = os.path.dirname(os.path.abspath(__file__))
    code = _LATENCY_SNIPPET.format(here=here)
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for key in ("cold_s", "warm_s"):
            p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, check=True)
            out[key] = float(p.stdout.split()[0])
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--designs", type=int, default=1000)
    ap.add_argument("--latency", action="store_true", help="also time cold/warm first calls")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    res = {"single": bench_single(a.repeat)}
    if a.designs > 0:
        res["batch"] = bench_batch(a.designs)
    if a.latency:
        res["latency"] = bench_latency()
    if a.json:
        print(json.dumps(res, indent=2))
    else:
        s = res["single"]
        print(f"standard test: median {s['median_s'] * 1e3:.2f} ms per run_fast call "
              f"(kernel alone {s['kernel_median_s'] * 1e3:.2f} ms; {s['n_steps']} steps, "
              f"{s['n_rejected']} rejected, {s['n_fev']} rhs calls, "
              f"{s['us_per_fev']:.2f} us per call)")
        if "batch" in res:
            b = res["batch"]
            print(f"batch of {b['designs']} designs x {b['n_out']} outputs: equilibria "
                  f"{b['equilibrium_s'] * 1e3:.0f} ms ({b['equilibrium_ok']} ok); "
                  f"serial {b['serial_designs_per_s']:.0f} designs/s, "
                  f"{b['workers']} threads {b['threads_designs_per_s']:.0f} designs/s; "
                  f"peak traced {b['threads_peak_traced_MiB']:.0f} MiB "
                  f"(result {b['result_MiB']:.0f} MiB), peak RSS {b['peak_rss_MiB']:.0f} MiB")
        if "latency" in res:
            lt = res["latency"]
            print(f"first call: cold cache {lt['cold_s']:.1f} s, warm cache "
                  f"{lt['warm_s']:.2f} s")
    return res


if __name__ == "__main__":
    main()
