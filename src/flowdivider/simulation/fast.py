"""The fast backend: the valve model bound to the compiled Rodas5P integrator.

The compiled core is in parts:

* :mod:`flowdivider.simulation.rosenbrock`: the generic Rosenbrock (Rodas5P) integrator
  (:func:`make_integrator`, :func:`integrate`, :func:`integrate_batch`, :class:`Status`);
* :mod:`flowdivider.simulation._newton`: the compiled static equilibrium
  (:func:`equilibrium_fast`, :func:`equilibrium_fast_batch`) on the one residual
  :func:`flowdivider.steady.equilibrium_residual`;
* :mod:`flowdivider.simulation._outputs`: inputs, outputs and initial guesses along a
  history; :mod:`flowdivider.simulation._jit`: the numba cache guards;
* this module: the model's right-hand side for the integrator
  (:func:`flowdivider.model.model_eval`, the same function the scipy reference
  integrates), :func:`run_fast` and :func:`run_fast_batch`.

The names of those modules that callers used to import from here are re-exported.
"""

from __future__ import annotations

import atexit
import math
import os
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

import numba
import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.jitable import jitable
from flowdivider.model import (
    N_INPUTS,
    N_OUTPUTS,
    N_PARAMS,
    N_STATES,
    STATE_SCALE,
    check_params,
    model_eval_once,
    moving_states,
)
from flowdivider.model_jacobian import model_jacobian
from flowdivider.scenarios.signals import Segment
from flowdivider.simulation._jit import (
    COLD_CACHE_HOOKS,
    install_compile_notice,
    model_sources,
    source_key,
    stamp,
    tag,
    tagged,
    valve_sources,
)
from flowdivider.simulation._newton import equilibrium_fast, equilibrium_fast_batch
from flowdivider.simulation.rosenbrock import (
    ST_MAX_STEPS,
    ST_NONFINITE,
    ST_OK,
    ST_UNDERFLOW,
    STATUS_MESSAGES,
    FastBatch,
    FastRun,
    Integrator,
    Status,
    integrate,
    integrate_batch,
    make_integrator,
)

__all__ = [
    "DEFAULT_ATOL",
    "STATUS_MESSAGES",
    "ST_MAX_STEPS",
    "ST_NONFINITE",
    "ST_OK",
    "ST_UNDERFLOW",
    "FastBatch",
    "FastRun",
    "Integrator",
    "Status",
    "equilibrium_fast",
    "settled_state",
    "equilibrium_fast_batch",
    "integrate",
    "integrate_batch",
    "make_integrator",
    "model_sources",
    "await_parallel_build",
    "expect_integration",
    "precompile_kernel",
    "precompile_rest",
    "start_parallel_build",
    "jacobian_compiled",
    "rhs_compiled",
    "run_fast",
    "run_fast_batch",
    "source_key",
]

#: default absolute tolerance per state (same as the scipy reference backend)
DEFAULT_ATOL = 1e-6 * STATE_SCALE
#: stamp of every source a valve kernel inlines (part of their numba cache keys)
VALVE_KEY = source_key(valve_sources())


@jitable
def model_rhs(t, y, p, u, out, dy):
    """The valve model in the integrator's form ``rhs(t, y, p, u, out, dy)``
    (autonomous: time enters only through the inputs ``u``)."""
    model_eval_once(y, p, u, dy, out)


@jitable
def model_jac(t, y, p, u, out, J):
    """The valve model's analytic Jacobian in the integrator's form ``jac(t, y, p, u,
    out, J)`` (:func:`flowdivider.model_jacobian.model_jacobian`)."""
    model_jacobian(y, p, u, J)


#: the compiled Rodas5P integrator of the valve model, with its analytic Jacobian
MODEL_INTEGRATOR = make_integrator(model_rhs, N_STATES, N_INPUTS, N_OUTPUTS, key=VALVE_KEY,
                                   name="flowdivider model", jac=model_jac)


# ---------------------------------------------------------------- a cold cache, in parallel
#: set in the helper process that builds half of the core (it starts no helper)
PRECOMPILE_ENV = "FLOWDIVIDER_PRECOMPILE_CHILD"
#: longest wait for the helper [s] (its build takes ~8 s); past it this process
#: stops it and compiles the helper's half itself
PRECOMPILE_WAIT = 60.0
_build_lock = threading.RLock()
_helper: subprocess.Popen | None = None  # the running helper, if any
_helper_started = False  # at most one helper per process
_helper_job = "integrator"  # what the helper builds: "integrator" or "rest"
_cold_cache = False  # the cache is known to be cold (a compile here, or the probe)
_integration_expected = False  # a fast simulation has started in this process
_probed = False  # expect_integration has looked into the cache


def precompile_kernel() -> None:
    """Compile (or load) the integrator kernel into numba's disk cache: one tiny run
    through :func:`run_fast`, so that its argument types are those of every run.  About
    half of a first run's compiling, the model's equations
    (:data:`flowdivider.model.model_eval_once`, cached within its first 2-3 s for the
    static solve) included; the static solve and the post-processing are the other half
    (:func:`precompile_rest`).  Run by this process on a cold cache found before
    anything compiled (:func:`_build_integrator_here`), else by the helper of
    :func:`start_parallel_build`."""
    from flowdivider.design import ValveDesign
    from flowdivider.model import build_params
    from flowdivider.scenarios.signals import Constant, segments
    from flowdivider.sizing import size_design

    d = ValveDesign()
    s = size_design(d)
    sig = [Constant(d.Qs_nom), Constant(0.5), Constant(s.A_L), Constant(s.A_L)] + \
        [Constant(0.0)] * (N_INPUTS - 4)
    run_fast(np.zeros(N_STATES), build_params(d, sizing=s), segments(sig, 1e-6),
             np.array([0.0, 1e-6]), max_steps=2)


def _warm_summaries() -> None:
    """Compile (or load) the summary core (:mod:`flowdivider.simulation._summary_core`)
    with the argument types of every summary and verdict."""
    from flowdivider.simulation import _summary_core as sc
    from flowdivider.simulation.postprocess import _CORE_COLUMNS

    t, share = np.linspace(0.0, 1.0, 5), np.full(1, 0.5)
    h = sc.readonly_c(np.ones((1, 5, N_STATES)))
    windows = np.array([0, 2, 3, 2, 3, 2], dtype=np.int64)
    # one argument type serves a summary and a verdict (states False)
    sc.summary_core(t, h, h, h, _CORE_COLUMNS, share, share, windows, 0.75, True,
                    np.empty((1, sc.N_COLUMNS)))


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def start_parallel_build(job: str = "integrator") -> None:
    """Start a second process that builds half of the compiled core while this one
    builds the other half, then load its builds from the cache
    (:func:`await_parallel_build`).  ``job`` is the helper's half: ``"integrator"``
    (:func:`precompile_kernel`; this process builds the post-processing, then the static
    solve, which loads the model's equations from the helper's build) or ``"rest"``
    (:func:`precompile_rest`, while this process builds the integrator:
    :func:`_build_integrator_here`).

    The integrator is the largest compile (about half of the core) and numba compiles
    one function at a time per process, so on two cores the first run on a fresh
    machine takes about half the time of the sum.  Started only when both hold: the
    cache is cold (:func:`_kernel_in_cache` or :func:`_on_cold_cache`) and a fast
    simulation has begun (:func:`expect_integration`), so a command that never
    integrates (``stability``, ``metrics``) starts none; at most once per process, never
    inside the helper, never on a single core or without an interpreter to run, and not
    once the kernel is built. A helper that fails or is too slow only costs the time
    (its half is then compiled here); one still running at exit is stopped
    (:func:`_stop_helper`).
    """
    if job not in ("integrator", "rest"):
        raise ValueError(f"job must be 'integrator' or 'rest', got {job!r}")
    global _helper, _helper_job, _helper_started
    if _helper_started or os.environ.get(PRECOMPILE_ENV) or not sys.executable \
            or _usable_cores() < 2 or MODEL_INTEGRATOR.kernel.signatures:
        return
    with _build_lock:
        if _helper_started:
            return
        _helper_started = True
        # the helper imports this very package, wherever it was imported from
        root = str(Path(__file__).resolve().parents[2])
        path = os.pathsep.join(filter(None, (root, os.environ.get("PYTHONPATH"))))
        # numba colours the message of every overload it tries and rejects while typing
        # (tens of thousands in this build); its documented switch turns that off
        env = dict(os.environ, **{PRECOMPILE_ENV: "1", "PYTHONPATH": path,
                                  "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING": "1"})
        entry = "precompile_kernel" if job == "integrator" else "precompile_rest"
        _helper_job = job
        try:
            _helper = subprocess.Popen(
                [sys.executable, "-c",
                 f"from flowdivider.simulation.fast import {entry}; {entry}()"],
                env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL)
        except OSError:  # no helper: this process compiles each kernel when it needs it
            _helper = None


def _on_cold_cache(dispatcher: object = None) -> None:
    """The :data:`~flowdivider.simulation._jit.COLD_CACHE_HOOKS` entry: the cache is cold;
    start the helper if a fast simulation is under way (else
    :func:`expect_integration` will)."""
    global _cold_cache
    _cold_cache = True
    if _integration_expected:
        start_parallel_build()


def _kernel_in_cache() -> bool | None:
    """Whether numba's disk cache holds an entry of the integrator kernel for this
    source and this machine (its index file exists, matches the source and has an
    entry with this CPU's code-generation key), read without compiling anything; None
    when that cannot be told (the private layout of numba's cache differs).

    An entry for other argument types would count too: the mistake costs only the head
    start (the compile event still starts the helper); a cached kernel is never taken
    for a cold cache."""
    try:
        kernel = MODEL_INTEGRATOR.kernel
        magic = kernel.targetctx.codegen().magic_tuple()
        return any(key[1] == magic for key in kernel._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - only a head start: the compile event still tells
        return None


def expect_integration() -> None:
    """A fast simulation begins (``simulate``, ``simulate_batch`` with the fast
    backend): if the cache is cold, start the helper now.

    The first call in a process looks into the cache itself (:func:`_kernel_in_cache`)
    rather than waiting for numba to compile the first kernel (the static solve, about
    0.4 s later).  A cold look prints the compile notice at once and builds the
    integrator here while a helper builds the rest (:func:`_build_integrator_here`);
    a cold cache found by a compile under way (:func:`_on_cold_cache`) starts a helper
    that builds the integrator while this process goes on."""
    global _integration_expected, _probed
    _integration_expected = True
    if not (_probed or _cold_cache):
        _probed = True
        if not getattr(MODEL_INTEGRATOR.kernel, "signatures", True) \
                and _kernel_in_cache() is False:
            install_compile_notice().announce()
            _build_integrator_here()
            return
    if _cold_cache:
        start_parallel_build()


def _build_integrator_here() -> None:
    """The cache found cold before anything compiled (:func:`expect_integration`): this
    process builds the integrator (:func:`precompile_kernel`, the first run's longest
    build, about 8.4 s) while a helper builds the rest (:func:`precompile_rest`); then
    wait for the helper, whose builds the run loads from the cache.

    This way round because this process is ready to compile at once, and the helper
    only about 0.55 s later (its interpreter and numba to start): the longer build goes
    where it can begin first (the first run 8.9-9.3 s instead of 9.6-10.4 s, measured
    interleaved, ``docs/model.md`` Sec. 11).  Without a helper this process builds
    everything as it goes."""
    global _cold_cache
    _cold_cache = True
    start_parallel_build("rest")
    if _helper is None:
        return
    try:
        precompile_kernel()
    except Exception:  # noqa: BLE001 - a head start only; the run compiles it anyway
        pass
    await_parallel_build("rest")


def precompile_rest() -> None:
    """Compile (or load) what a first run needs besides the integrator: the
    post-processing (:func:`_warm_postprocessing`), then the static solve of the
    standard test, which loads the model's equations
    (:data:`flowdivider.model.model_eval_once`) that the integrator's build caches
    within its first 2 s.  The helper's job when this process builds the integrator
    (:func:`_build_integrator_here`)."""
    from flowdivider.scenarios.named import standard_test
    from flowdivider.simulation.run import initial_state

    _warm_postprocessing()
    initial_state(standard_test().prepare(), compiled=True)


def _warm_postprocessing() -> None:
    """Compile (or load) what a run needs after the integrator, with the argument types
    of every run, while the helper builds the integrator: the input series and the load
    flows (:mod:`flowdivider.simulation._outputs`), the metric core
    (:mod:`flowdivider.analysis._metrics_core`) and the summary core
    (:func:`_warm_summaries`).  The full output series (``SimulationResult.out``) is
    computed only when read, and compiled then."""
    from flowdivider.analysis._metrics_core import N_COLUMNS, metric_core
    from flowdivider.scenarios.signals import Constant, segments
    from flowdivider.simulation._outputs import inputs_at, load_flows_nb

    sig = [Constant(0.0)] * N_INPUTS
    U = inputs_at(segments(sig, 1.0), sig, np.array([0.0, 1.0]))
    Y = np.zeros((1, 2, N_STATES))
    Y.flags.writeable = False  # the type of every call (postprocess.load_flows_rows)
    load_flows_nb(Y, np.ones((1, N_PARAMS)), U[None], np.zeros((1, 2, 6)))
    t, q, share = np.linspace(0.0, 1.0, 5), np.ones((1, 5)), np.full(1, 0.5)
    metric_core(t, q, q, q, share, share, 0.25, 0.5, 0.005, 0.25, np.empty((1, N_COLUMNS)))
    _warm_summaries()


def await_parallel_build(job: str = "integrator") -> None:
    """Wait (at most :data:`PRECOMPILE_WAIT`) for the helper of :func:`start_parallel_build`,
    if one runs ``job``: before the first call of the integrator kernel for a helper that
    builds it (the kernel then loads the helper's build from the cache; meanwhile build
    here what a run needs after the integrator, :func:`_warm_postprocessing`, which would
    otherwise follow the wait), or after this process's own build of the integrator for
    one that builds the rest (:func:`_build_integrator_here`).  Other threads arriving
    meanwhile wait for the same helper (the lock)."""
    global _helper
    if _helper is None:
        return
    if job != _helper_job:
        with _build_lock:  # the other job's helper: reaped if it has ended (say after
            if _helper is not None and _helper.poll() is not None:  # an interrupt left
                _helper = None  # it unwaited), never waited for here
        return
    if job == "integrator":  # meanwhile what a run needs after it; outside our lock:
        try:  # compiling takes numba's compiler lock, which the cold-cache hook holds
            _warm_postprocessing()  # when it takes ours
        except Exception:  # noqa: BLE001 - a head start only; the run compiles it anyway
            pass
    with _build_lock:
        h = _helper
        if h is None:
            return
        try:
            h.wait(timeout=PRECOMPILE_WAIT)
        except subprocess.TimeoutExpired:
            h.kill()
            h.wait()
        _helper = None


@atexit.register
def _stop_helper() -> None:
    """At exit, stop a helper nobody waited for (its work is lost, the cache stays
    consistent: numba writes each entry whole) and reap it."""
    h = _helper
    if h is not None and h.poll() is None:
        h.kill()
        h.wait()


COLD_CACHE_HOOKS.append(_on_cold_cache)


def _moving_states_of(p) -> int:
    """:func:`~flowdivider.model.moving_states` of one parameter vector, as an int."""
    return int(moving_states(np.asarray(p, dtype=float))[0])


def run_fast(y0: np.ndarray, p: np.ndarray, segs: list[Segment], t_out: np.ndarray,
             rtol: float = 1e-6, atol: np.ndarray | None = None,
             max_steps: int = 500_000, *, h_max: float | None = None,
             check: bool = True) -> FastRun:
    """Simulate the valve model with the compiled Rodas5P integrator.

    Parameters
    ----------
    y0 : (N_STATES,) initial state (SI, ``model.S_*`` layout)
    p : (N_PARAMS,) parameters (:func:`flowdivider.model.build_params`)
    segs : list of Segment
        Contiguous time segments with continuous inputs
        (:func:`flowdivider.scenarios.signals.segments`).
        The integration restarts (new step size, new Jacobian) at each ``t0``.
    t_out : (nt,) non-decreasing output times [s] inside ``[segs[0].t0, segs[-1].t1]``.
        A time on a segment boundary gets the state at the end of the earlier segment.
    rtol : float
        Relative tolerance [-].
    atol : (N_STATES,), optional
        Absolute tolerance per state (SI); default ``1e-6 * model.STATE_SCALE``.
    max_steps : int
        Largest number of step attempts (accepted plus rejected), all segments together.
    h_max : float, optional
        Largest step size [s] (default: none).  An L-stable method damps a mode it
        does not resolve even where that mode is physically *unstable*; cap the step
        (below ~1/|lambda| of the mode) to see such a growing oscillation.
    check : bool
        False skips the argument checks (:func:`~flowdivider.simulation.rosenbrock.
        integrate_batch`) for arguments made by a prepared scenario (``simulate``).

    Returns
    -------
    FastRun
        ``status != Status.OK`` on failure, with ``message`` and ``t_fail``; never
        raises for a numerical failure.
    """
    if check:
        p = check_params(p)
    if atol is None:
        atol = DEFAULT_ATOL
    await_parallel_build()
    return integrate(MODEL_INTEGRATOR, y0, p, segs, t_out, rtol=rtol, atol=atol,
                     jscale=STATE_SCALE, max_steps=max_steps, h_max=h_max, check=check,
                     n_active=_moving_states_of(p))


def run_fast_batch(Y0: np.ndarray, P: np.ndarray, segs_per_design: Sequence[list[Segment]],
                   t_out: np.ndarray, rtol: float = 1e-6, atol: np.ndarray | None = None,
                   max_steps: int = 500_000, parallel: bool = True, *,
                   h_max: float | None = None, check: bool = True,
                   workers: int | None = None, share=None) -> FastBatch:
    """Simulate ``m`` designs with the compiled integrator (one run each, as :func:`run_fast`).

    Parameters
    ----------
    Y0 : (m, N_STATES) initial states (a single (N_STATES,) row is shared)
    P : (m, N_PARAMS) parameters (a single row is shared)
    segs_per_design : one list of segments per design, or one list for all
        Tables may differ in length between designs (they are padded); every design
        must span the same time interval.
    t_out : (nt,) output times [s], shared.
    rtol, atol, max_steps, h_max, check : as :func:`run_fast`.
    parallel : bool
        Spread the designs over the machine's cores (threads; the compiled kernel
        releases the GIL).  Results are identical either way.
    workers : int, optional
        Threads for ``parallel`` (default: the usable cores).
    share : callable, optional
        ``share(tasks)`` receives the designs as :class:`~flowdivider.simulation.
        rosenbrock.Tasks` that the sharer's thread may help integrate: this thread and
        the sharer's, and with ``parallel`` a pool of ``workers - 2`` more.

    Returns
    -------
    FastBatch
        Per-design ``status`` and ``messages``; failures are recorded, never raised.
    """
    if check:
        P = check_params(P)
    if atol is None:
        atol = DEFAULT_ATOL
    await_parallel_build()
    na = moving_states(np.asarray(P, dtype=float))  # the inert cylinder states skipped
    return integrate_batch(MODEL_INTEGRATOR, Y0, P, segs_per_design, t_out, rtol=rtol,
                           atol=atol, jscale=STATE_SCALE, max_steps=max_steps, h_max=h_max,
                           parallel=parallel, check=check, n_workers=workers,
                           n_active=int(na[0]) if na.size == 1 else na, share=share)


def _build_rhs_kernel(key: float):
    """``_rhs_kernel(y, p, u, h) -> (dy, A)``, closing over the stamp ``key`` (see
    ``_jit``): the model's derivative and, for ``h`` of one step per state (an empty
    ``h``: none), its central-difference Jacobian (one compiled entry point for both)."""

    @tagged(tag("model rhs", key), numba.njit(cache=True, error_model="numpy"))
    def rhs_kernel(y, p, u, h):  # pragma: no cover - compiled
        dy = np.empty(N_STATES)
        out = np.empty(N_OUTPUTS)
        model_eval_once(y, p, u, dy, out)
        stamp(key)
        nj = h.size
        A = np.empty((N_STATES, nj))
        yp = y.copy()
        dp = np.empty(N_STATES)
        dm = np.empty(N_STATES)
        for j in range(nj):  # the arithmetic of analysis.linearization.numerical_jacobian
            yj = y[j]
            yp[j] = yj + h[j]
            model_eval_once(yp, p, u, dp, out)
            yp[j] = yj - h[j]
            model_eval_once(yp, p, u, dm, out)
            yp[j] = yj
            for i in range(N_STATES):
                A[i, j] = (dp[i] - dm[i]) / (2 * h[j])
        return dy, A

    return rhs_kernel


_rhs_kernel = _build_rhs_kernel(VALVE_KEY)
_NO_STEPS = np.empty(0)


def _model_args(y, p, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``y, p, u`` as contiguous float vectors of the model's sizes (the compiled loops
    index them without bounds checks: a short vector would be read or written past its
    end)."""
    out = []
    for name, a, n in (("y", y, N_STATES), ("p", p, N_PARAMS), ("u", u, N_INPUTS)):
        a = np.ascontiguousarray(a, dtype=float)
        if a.shape != (n,):
            raise ParameterError(f"{name} must have shape ({n},), got {a.shape}")
        out.append(a)
    return out[0], out[1], out[2]


def rhs_compiled(y: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``d state/dt`` from the compiled model (the fast backend's right-hand side).

    Raises
    ------
    ParameterError
        If ``y``, ``p`` or ``u`` is not a vector of the model's size.
    """
    return _rhs_kernel(*_model_args(y, p, u), _NO_STEPS)[0]


def jacobian_compiled(y: np.ndarray, p: np.ndarray, u: np.ndarray, steps: np.ndarray
                      ) -> np.ndarray:
    r"""``d(d state/dt)/d state`` (N_STATES, N_STATES) of the compiled model by central
    differences with the step ``steps[j]`` of each state (in its unit):
    :func:`flowdivider.analysis.linearization.numerical_jacobian` of
    :func:`rhs_compiled`, the same arithmetic (the same numbers, to the bit), in one
    compiled call instead of 32 from Python (~10 us instead of ~0.2 ms).

    Raises
    ------
    ParameterError
        For steps that are not positive, one per state, or ``y``, ``p``, ``u`` not
        vectors of the model's sizes.
    SolverError
        If the Jacobian is not finite.
    """
    from flowdivider.errors import SolverError

    h = np.ascontiguousarray(steps, dtype=float)
    # positive and finite (a NaN fails both comparisons)
    if h.shape != (N_STATES,) or not (h.min() > 0.0 and h.max() < math.inf):
        raise ParameterError(f"steps must be positive and finite, one per state "
                             f"({N_STATES})")
    A = _rhs_kernel(*_model_args(y, p, u), h)[1]
    if not np.isfinite(A).all():
        raise SolverError("the model's Jacobian is not finite at the linearised state")
    return A


def settled_state(p: np.ndarray, u: np.ndarray, *, guess: np.ndarray | None = None,
                  friction_offset: float = 0.0) -> np.ndarray:
    """The static equilibrium ``y`` of :func:`flowdivider.steady.static_equilibrium`,
    by the compiled damped Newton on the same residual (:func:`equilibrium_fast`: about
    50 us instead of 2 ms of MINPACK on the Python model) from ``guess`` or the
    ideal-model guess; MINPACK when the Newton does not converge or a friction force is
    held (the Newton solves the frictionless balance only).  Both stop at scaled
    residuals below 1e-9 (``tests/test_fast_core.py``: states agree to ~1e-8 relative).
    The one solver of a fast run's initial state and of the analysis' operating points."""
    from flowdivider.simulation._outputs import guesses_nb
    from flowdivider.steady import static_equilibrium

    p = np.asarray(p, dtype=float)
    u = np.asarray(u, dtype=float)
    if friction_offset == 0.0:
        if guess is None:  # the ideal-model guess, compiled (steady._ideal_guess_core)
            guess = guesses_nb(p[None, :], u[None, :])[0]
        y, ok = equilibrium_fast(guess, p, u)  # v = 0, z = 0, Pc at their commands
        if ok:
            return y
    return static_equilibrium(p, u, friction_offset=friction_offset, guess=guess)
