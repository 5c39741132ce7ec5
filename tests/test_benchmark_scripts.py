"""The benchmark scripts still run against the current API.

``benchmarks/bench_fast_core.py`` had silently broken when the model grew its cylinder
inputs (6 -> 8 inputs): nothing ran it.  This runs it on a tiny problem and checks what
it reports is a real integration, never how fast it was (speed is not asserted in
tests; it is measured by the scripts themselves).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from flowdivider import model

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_fast_core_runs_the_standard_test_and_a_batch():
    bfc = _load("bench_fast_core")
    c = bfc.standard_case()
    # its inputs are the model's, and its initial state is an equilibrium: every
    # derivative below 1e-9 of its state's scale per second (the static solve leaves
    # ~1e-11; a state that is not an equilibrium moves at ~1e3 scales per second)
    assert c["u0"].shape == (model.N_INPUTS,)
    dy = model.rhs(c["y0"], c["p"], c["u0"])
    assert np.all(np.abs(dy) < 1e-9 * model.STATE_SCALE)
    res = bfc.main(["--repeat", "1", "--designs", "3", "--json"])
    s, b = res["single"], res["batch"]
    assert s["status"] == 0 and s["n_steps"] > 10 and s["n_fev"] > s["n_steps"]
    assert b["equilibrium_ok"] == 3 and b["serial_failed"] == 0 and b["threads_failed"] == 0
