"""How far the fast backend's results are from the scipy reference's (issue 14).

    python benchmarks/bench_accuracy.py                # default tolerances
    python benchmarks/bench_accuracy.py --rtol 1e-5    # the fast backend at another rtol

For the standard test, the rig at its three Table 4 drops, the ratio step, the sync
scenario and 20 random designs inside the optimiser's default bounds (seed 7), both
backends run the same scenario; printed per case: the largest load-flow difference over
the record [% of Q_s], the %E_ss difference [points], the cylinders' end error
difference [mm] (sync) and the two records' lengths.  The reference is scipy's Radau at
its default tolerances (rtol 1e-6); issue 14 asks for load flows within 0.1 % of Q_s
and %E_ss within 0.01 points.
"""

from __future__ import annotations

import argparse

import numpy as np


def cases():
    import flowdivider as fd
    from flowdivider.scenarios import ratio_step, rig_test, standard_test, sync_test
    from flowdivider.studies.objectives import DEFAULT_BOUNDS

    base = fd.ValveDesign()
    yield "standard", base, standard_test()
    for dp in (154e3, 430e3, 1459e3):
        yield f"rig {dp / 1e3:.0f} kPa", base, rig_test(dp, 1630e3)
    yield "ratio-step", base, ratio_step()
    yield "sync", base, sync_test()
    rng = np.random.default_rng(7)
    k = 0
    while k < 20:
        vals = {n: rng.uniform(lo, hi) for n, (lo, hi) in DEFAULT_BOUNDS.items()}
        try:
            d = base.with_values(**vals)
            fd.size_design(d)
        except (fd.ParameterError, ValueError, ArithmeticError):
            continue  # a corner the sizing cannot build
        k += 1
        yield f"random {k:2d}", d, standard_test()


def main() -> None:
    from flowdivider.errors import FlowDividerError
    from flowdivider.simulation import simulate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtol", type=float, default=None, help="the fast backend's rtol")
    args = ap.parse_args()
    kw = {} if args.rtol is None else {"rtol": args.rtol}
    print(f"{'case':16s} {'max dQ [% Qs]':>14s} {'d %E_ss':>10s} {'d sync [mm]':>12s} "
          f"{'records [s]':>12s}")
    worst_q = worst_e = 0.0
    for name, d, sc in cases():
        try:
            ref = simulate(d, sc, backend="scipy")
            got = simulate(d, sc, backend="fast", **kw)
        except FlowDividerError as exc:
            print(f"{name:16s} failed: {exc}")
            continue
        n = min(ref.t.size, got.t.size)
        qs = float(np.mean(ref.Qs))  # the source flow (constant in every case)
        dq = max(np.max(np.abs(ref.QL1[:n] - got.QL1[:n])),
                 np.max(np.abs(ref.QL2[:n] - got.QL2[:n]))) / qs * 100.0
        de = abs(ref.metrics["ess_percent"] - got.metrics["ess_percent"])
        ds = ""
        if "sync_error_end" in ref.metrics:
            ds = f"{abs(ref.metrics['sync_error_end'] - got.metrics['sync_error_end']) * 1e3:.2e}"
        worst_q, worst_e = max(worst_q, dq), max(worst_e, de)
        print(f"{name:16s} {dq:14.2e} {de:10.2e} {ds:>12s} "
              f"{ref.t[-1]:5.2f} /{got.t[-1]:5.2f}")
    print(f"largest: load flows {worst_q:.2e} % of Q_s, %E_ss {worst_e:.2e} points")


if __name__ == "__main__":
    main()
