"""Issue 13, point 6 (command line): headers that reflect overrides, and a line on
stderr while the compiled core builds the first time."""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

import pytest

from flowdivider.cli.main import main
from flowdivider.scenarios.named import get_scenario


# ---------------------------------------------------------------- headers and overrides
@pytest.mark.parametrize("name", ["standard", "rig", "ratio-step"])
def test_description_shows_the_values_run(name):
    """Each named scenario's description is built from the values it runs with: the
    spool angle, the source flow (SI and L/min: 6e-4 m^3/s = 36 L/min exactly) and the
    oil temperature."""
    default = get_scenario(name).description
    sc = get_scenario(name, phi_frac=0.4, Qs=6e-4, temperature=55.0)
    assert sc.description != default
    assert "0.4" in sc.description
    assert "Qs = 0.0006 m^3/s (36 L/min)" in sc.description
    assert "oil 55 degC" in sc.description
    assert "oil 40 degC" in default


def test_standard_description_defaults_match_the_paper():
    """Paper Sec. 4: phi = phi0/2, Qs = 1e-3 m^3/s (60 L/min), PL1 stepped to 15 MPa at
    0.4 s; an explicit description is kept."""
    d = get_scenario("standard").description
    for needle in ("phi_frac = phi/phi0 = 0.5", "Qs = 0.001 m^3/s (60 L/min)", "0.4 s",
                   "15 MPa"):
        assert needle in d, needle
    assert get_scenario("standard", description="mine").description == "mine"


def test_rig_description_shows_its_pressures():
    d = get_scenario("rig", dP_fixed=154e3).description
    assert "dP_fixed = 154000 Pa (154 kPa)" in d and "1640 kPa" in d


def test_simulate_header_reflects_overrides(capsys):
    """``simulate --phi-frac 0.45 --qs 8e-4 --temperature 50``: the header line names
    those values, not the default scenario's (8e-4 m^3/s = 48 L/min)."""
    assert main(["simulate", "--phi-frac", "0.45", "--qs", "8e-4", "--temperature", "50",
                 "--t-end", "0.8"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert header.startswith("scenario standard (fast backend): paper Sec. 4")
    for needle in ("phi_frac = phi/phi0 = 0.45", "Qs = 0.0008 m^3/s (48 L/min)",
                   "oil 50 degC"):
        assert needle in header, needle
    assert "phi0/2" not in header and "1e-3" not in header


# ---------------------------------------------------------------- the compile notice
def _event(module: str, cached: bool = True):
    class NullCache:  # numba's class name for a dispatcher without a disk cache
        pass

    class FunctionCache:
        pass

    disp = SimpleNamespace(py_func=SimpleNamespace(__module__=module),
                           _cache=FunctionCache() if cached else NullCache())
    return SimpleNamespace(data={"dispatcher": disp})


def test_compile_notice_once_for_flowdivider_cached_kernels(capsys):
    """Printed once per process, on the first compile of a disk-cached flowdivider
    function; not for other packages' functions nor for uncached ones."""
    from flowdivider.simulation._jit import COMPILE_NOTICE, _CompileNotice

    n = _CompileNotice()
    n.on_start(_event("scipy.something"))
    n.on_start(_event("flowdivider.simulation.rosenbrock", cached=False))
    assert capsys.readouterr().err == ""
    n.on_start(_event("flowdivider.simulation.rosenbrock"))
    n.on_start(_event("flowdivider.simulation._newton"))
    assert capsys.readouterr().err == COMPILE_NOTICE + "\n"
    assert "compiling the simulation core" in COMPILE_NOTICE


def test_compile_notice_is_installed_once():
    from numba.core import event

    from flowdivider.simulation import _jit

    assert _jit.install_compile_notice() is _jit.install_compile_notice()
    assert _jit.install_compile_notice() in event._registered["numba:compile"]


@pytest.mark.slow
def test_compile_notice_only_on_a_cold_cache(tmp_path):
    """A fresh numba cache directory: the first process that compiles the model's
    right-hand side prints the notice (before the compile), a second one loads the
    kernel from the cache and prints nothing."""
    code = ("import numpy as np; from flowdivider.model import N_INPUTS, N_PARAMS, N_STATES; "
            "from flowdivider.simulation.fast import rhs_compiled; "
            "rhs_compiled(np.ones(N_STATES), np.ones(N_PARAMS), np.ones(N_INPUTS))")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=600)
    second = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                            text=True, timeout=600)
    assert "compiling the simulation core" in first.stderr
    assert "compiling the simulation core" not in second.stderr


@pytest.mark.slow
def test_cold_cache_builds_the_integrator_here_and_the_rest_in_a_second_process(tmp_path):
    """A fresh numba cache: the first ``simulate`` finds no kernel in the cache, builds
    the integrator kernel itself (a compile, no cache hit) and starts a helper process
    that builds the rest; this process then loads the static solve and the summary core
    from the cache (hits, no compile of their own, a batch after it neither: the
    helper's builds have the batch's argument types too) and gives the same result as
    a warm process.  A second process finds everything cached."""
    code = ("from flowdivider.simulation.run import simulate; "
            "from flowdivider.simulation import fast, _newton, _outputs, _summary_core; "
            "from flowdivider.simulation import simulate_batch; "
            "from flowdivider.design import ValveDesign; "
            "c = fast._kernel_in_cache(); r = simulate(); h = fast._helper_job; "
            "simulate_batch([ValveDesign(), ValveDesign().with_values(r=0.007)]); "
            "ks = (fast.MODEL_INTEGRATOR.kernel, _newton._equilibrium_kernel, "
            "_outputs.guesses_nb, _summary_core.summary_core); "
            "print(*[f'{sum(k.stats.cache_hits.values())}/{sum(k.stats.cache_misses.values())}'"
            " for k in ks], repr(r.metrics['ess_percent']), c, fast._helper_started, h)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop("FLOWDIVIDER_PRECOMPILE_CHILD", None)
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=900)
    second = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                            text=True, timeout=900)
    integ, newton, guesses, summary, ess, cached, started, job = first.stdout.split()
    assert integ == "0/1", first.stderr  # compiled here
    assert (newton, guesses, summary) == ("1/0", "1/0", "1/0")  # the helper's builds
    # the look into the cache, before anything compiled, found it cold and started it
    assert (cached, started, job) == ("False", "True", "rest")
    assert "compiling the simulation core" in first.stderr
    assert second.stdout.split() == ["1/0"] * 4 + [ess, "True", "False", "integrator"]
    assert "compiling the simulation core" not in second.stderr
    from flowdivider.simulation.run import simulate

    assert float(ess) == simulate().metrics["ess_percent"]


def test_a_cold_look_builds_the_integrator_here_then_waits_for_the_helper(monkeypatch):
    """The cache found cold before anything compiled: the helper is started for the rest,
    this process builds the integrator, then waits for the helper and lets it go (in that
    order).  The integrator's own wait (``run_fast``'s) never waits for a helper of the
    rest, and reaps one that has ended."""
    from flowdivider.simulation import fast

    calls = []

    class Helper:  # a subprocess.Popen that records
        def __init__(self, args, **kwargs):
            calls.append(("start", args[-1]))
            self.ended = False

        def wait(self, timeout=None):
            calls.append(("wait",))
            return 0

        def poll(self):
            return 0 if self.ended else None

    monkeypatch.setattr(fast.subprocess, "Popen", Helper)
    for name, value in (("_helper_started", False), ("_helper", None), ("_cold_cache", False),
                        ("_integration_expected", False), ("_probed", False),
                        ("_helper_job", "integrator")):
        monkeypatch.setattr(fast, name, value)
    monkeypatch.setattr(fast, "_usable_cores", lambda: 2)
    monkeypatch.setattr(fast, "_kernel_in_cache", lambda: False)
    monkeypatch.setattr(fast, "MODEL_INTEGRATOR",
                        SimpleNamespace(kernel=SimpleNamespace(signatures=[])))
    monkeypatch.setattr(fast, "precompile_kernel", lambda: calls.append(("integrator",)))
    monkeypatch.setattr(fast, "_warm_postprocessing", lambda: calls.append(("post",)))
    monkeypatch.delenv(fast.PRECOMPILE_ENV, raising=False)
    fast.expect_integration()
    assert [c[0] for c in calls] == ["start", "integrator", "wait"]
    assert "precompile_rest()" in calls[0][1]
    assert fast._helper is None and fast._helper_job == "rest"
    calls.clear()
    helper = Helper(["rest"])
    calls.clear()
    monkeypatch.setattr(fast, "_helper", helper)
    fast.await_parallel_build()  # running: not waited for, kept
    assert calls == [] and fast._helper is helper
    helper.ended = True
    fast.await_parallel_build()  # ended: reaped
    assert calls == [] and fast._helper is None
    with pytest.raises(ValueError, match="job"):
        fast.start_parallel_build("everything")


def test_parallel_build_starts_only_for_a_fast_simulation_on_a_cold_cache(monkeypatch):
    """The helper starts only when the cache is cold and a fast simulation has begun
    (in either order), once per process; never inside the helper, on one core, or once
    the kernel is built in this process."""
    from flowdivider.simulation import fast

    started = []

    def fresh(cores: int = 2, built: bool = False, index=None) -> None:
        """``index``: what the kernel's cache index holds (None: no cache to look at)."""
        started.clear()
        monkeypatch.setattr(fast.subprocess, "Popen", lambda *a, **k: started.append(a))
        for name, value in (("_helper_started", False), ("_helper", None),
                            ("_cold_cache", False), ("_integration_expected", False),
                            ("_probed", False), ("_helper_job", "integrator")):
            monkeypatch.setattr(fast, name, value)
        monkeypatch.setattr(fast, "_usable_cores", lambda: cores)
        kernel = SimpleNamespace(signatures=["built"] if built else [])
        if index is not None:  # keys (signature, machine, code hashes), as numba's
            kernel._cache = SimpleNamespace(_cache_file=SimpleNamespace(
                _load_index=lambda: index))
            kernel.targetctx = SimpleNamespace(
                codegen=lambda: SimpleNamespace(magic_tuple=lambda: "this machine"))
        monkeypatch.setattr(fast, "MODEL_INTEGRATOR", SimpleNamespace(kernel=kernel))
        monkeypatch.delenv(fast.PRECOMPILE_ENV, raising=False)

    fresh()
    fast._on_cold_cache()  # cold, but nothing integrates (stability, metrics)
    assert started == []
    fast.expect_integration()  # ... then a simulation: now
    assert len(started) == 1
    fast.expect_integration()
    fast._on_cold_cache()
    assert len(started) == 1  # once per process
    fresh()
    fast.expect_integration()  # a simulation first, the cold compile after
    assert started == []
    fast._on_cold_cache()
    assert len(started) == 1
    for kwargs in ({"cores": 1}, {"built": True}):
        fresh(**kwargs)
        fast.expect_integration()
        fast._on_cold_cache()
        assert started == [], kwargs
    fresh()
    monkeypatch.setenv(fast.PRECOMPILE_ENV, "1")  # inside the helper
    fast.expect_integration()
    fast._on_cold_cache()
    assert started == []
    for index in ({}, {("sig", "another machine", "h"): "data"}):
        fresh(index=index)  # no kernel cached for this machine: started at once, for
        fast.expect_integration()  # the rest (this process builds the integrator)
        assert len(started) == 1, index
        assert "precompile_rest()" in started[0][0][-1] and fast._helper_job == "rest"
    fresh(index={("sig", "this machine", "h"): "data"})  # cached: no helper ...
    fast.expect_integration()
    assert started == []
    fast._on_cold_cache()  # ... unless a compile proves the cache cold after all: then
    assert len(started) == 1  # it builds the integrator while this process goes on
    assert "precompile_kernel()" in started[0][0][-1] and fast._helper_job == "integrator"
    fresh()  # leave no fake helper behind
