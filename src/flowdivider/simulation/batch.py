"""Many runs: :func:`simulate_batch`, a population, sample or sweep of designs.

Each design goes through the stages of :class:`~flowdivider.simulation.result.RunStatus`
(prepare, initial equilibrium, integration, post-processing); a design that fails a
stage is recorded with that status and its message, and the rest of the batch goes on.
The summaries come from :func:`~flowdivider.simulation.postprocess.summaries`, the code
that also summarises a single ``simulate``, over whole chunks of designs at once.

With ``backend="fast"`` the chunks run through a pipeline: while the compiled core
integrates chunk ``k`` on a background thread (it releases the GIL), the main thread checks
chunk ``k-1`` for steadiness (continuing the runs that need a longer record),
post-processes it and prepares ``k+1``.  The integrating thread does nothing but
integrate: with the checks on it too, it had been the pipeline's critical path
(measured: a 1,000-design batch 5-15 % faster without them).  The integrating thread
works through a chunk's designs alone while the collecting thread collects the chunk
before; when the collecting thread would wait, it integrates some of the chunk's
designs itself (:class:`~flowdivider.simulation.rosenbrock.Tasks`; beyond two cores
a pool takes some too): on two cores two busy threads and no core idle (a record that
is continued is integrated on the pool, meanwhile, a third).  The first and the last
chunk are small, so that the collecting thread starts early and finishes soon after
the integrating thread (:func:`_chunks`).  Measured alternately: an
optimiser's 51-design round ~0.52-0.6 ms a design instead of ~0.65-0.95 in one chunk,
a 1,000-design batch 0.38-0.39 s instead of 0.45-0.53.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.scenario import Prepared, Scenario
from flowdivider.simulation.postprocess import (
    load_flows,
    series,
    summaries,
    summary_widths,
    to_result,
)
from flowdivider.simulation.reference import ATOL, RTOL
from flowdivider.simulation.result import BatchResult, RunStatus, run_stats
from flowdivider.simulation.run import (
    check_backend,
    check_options,
    check_scenario,
    initial_state,
    integrate,
    stack_rows,
    until_steady,
)
from flowdivider.steady import static_equilibrium
from flowdivider.validate import of_type


@dataclass(frozen=True)
class _Options:
    backend: str
    effects: m.Effects | None
    rtol: float
    atol: np.ndarray
    metrics: bool
    parallel: bool
    keep_series: bool


class _Collector:
    """The batch's results as they arrive, by design index."""

    def __init__(self, n: int, opt: _Options) -> None:
        self.opt = opt
        self.summaries: list = [None] * n
        self.results: list = [None] * n
        self.status = np.zeros(n, dtype=np.int64)
        self.messages = [""] * n
        self.initial: list = [None] * n

    def fail(self, i: int, code: RunStatus, message: str) -> None:
        self.status[i], self.messages[i] = int(code), message

    def prepare(self, scenario: Scenario, designs: Sequence[ValveDesign], idx: range
                ) -> dict[int, Prepared]:
        """The scenario made concrete for the designs ``idx``; refusals recorded."""
        preps: dict[int, Prepared] = {}
        for i in idx:
            d = designs[i]
            if not isinstance(d, ValveDesign):
                self.fail(i, RunStatus.REFUSED, f"designs[{i}] = {_short(d)} is not a "
                          f"ValveDesign but {type(d).__name__}")
                continue
            try:
                preps[i] = scenario.prepare(d, self.opt.effects)
            except Exception as exc:  # noqa: BLE001 - any failure of one design is its own
                self.fail(i, RunStatus.REFUSED, _message(exc))
        return preps

    def _summarise(self, idx: list[int], preps: list[Prepared], Y,
                   UO: list[tuple[np.ndarray, np.ndarray]], stats: list[dict],
                   rows=None) -> list:
        """Summaries of runs on one grid (one call for all, with their compiled
        ``rows`` if made already; one per run only if that fails, recording the
        failures; their rows are None)."""
        wy, wo, wu = summary_widths(preps)  # a copy, if one is needed, of these only
        UU = stack_rows([u for u, _ in UO], wu)
        OUT = stack_rows([o for _, o in UO], wo)
        Y = stack_rows(Y, wy)
        opt = self.opt
        try:
            return summaries(preps, Y, OUT, UU, opt.backend, stats, opt.metrics, rows)
        except Exception:  # noqa: BLE001 - find the run(s) at fault
            rows = []
            for r in range(len(idx)):
                try:
                    rows += summaries(preps[r:r + 1], Y[r:r + 1], OUT[r:r + 1],
                                      UU[r:r + 1], opt.backend, stats[r:r + 1], opt.metrics)
                except Exception as exc:  # noqa: BLE001
                    self.fail(idx[r], RunStatus.POSTPROCESS_FAILED, _message(exc))
                    rows.append(None)
            return rows

    def store(self, idx: list[int], preps: list[Prepared], Ys: Sequence[np.ndarray],
              UO: list[tuple[np.ndarray, np.ndarray]], stats: list[dict],
              rows=None) -> None:
        """Summarise finished runs (records may differ in length: one call per length)
        and keep the results.  ``rows``: the runs' compiled numbers, when their
        steadiness check made them (all the runs, in order, one record length)."""
        groups: dict[int, list[int]] = {}
        for r, Y in enumerate(Ys):
            groups.setdefault(len(Y), []).append(r)
        for rs in groups.values():
            got = self._summarise([idx[r] for r in rs], [preps[r] for r in rs],
                                  [Ys[r] for r in rs], [UO[r] for r in rs],
                                  [stats[r] for r in rs],
                                  rows if len(rs) == len(Ys) else None)
            for r, s in zip(rs, got, strict=True):
                if s is None:
                    continue
                self.summaries[idx[r]] = s
                if self.opt.keep_series:
                    self.results[idx[r]] = to_result(preps[r], Ys[r], UO[r][1], UO[r][0],
                                                     s, self.opt.effects)

    def result(self) -> BatchResult:
        return BatchResult(self.summaries, self.results, self.status, self.messages,
                           self.initial)


def simulate_batch(designs: Sequence[ValveDesign], scenario: Scenario | None = None,
                   backend: str = "fast", *, effects: m.Effects | None = None,
                   rtol: float = RTOL, atol: np.ndarray | None = None,
                   metrics: bool = True, parallel: bool = True, keep_series: bool = False,
                   chunk: int = 100) -> BatchResult:
    """A population, Monte Carlo sample or sweep of designs through one scenario.

    With ``backend="fast"`` the designs are integrated by the compiled core on a pool
    of threads (one per core; the kernel releases the GIL), each design with its own
    adaptive steps, ``chunk`` designs at a time so that memory stays bounded;
    ``backend="scipy"`` runs the reference one after another.  A design that fails
    (refused by sizing, no equilibrium, solver failure) is reported in
    ``status``/``messages`` (:class:`~flowdivider.simulation.result.RunStatus`) and the
    rest of the batch completes.  Each summary is what ``simulate(design, scenario,
    backend).summary()`` gives (the same post-processing code), records included: a
    run that is not steady at the scenario's ``t_end`` is continued over longer records
    (only those runs, together) until steady or at ``record_limit``.

    Parameters
    ----------
    designs : sequence (or iterable) of ValveDesign
        An entry that is not a ValveDesign is reported as ``REFUSED``, like a design
        that fails any stage for any reason (its message then names the exception);
        the rest of the batch completes.
    scenario : Scenario or str, optional
        Default: the standard test; a name as in :func:`~flowdivider.simulation.run.
        simulate`.
    backend, effects, rtol, atol, metrics
        As :func:`~flowdivider.simulation.run.simulate`.
    parallel : bool
        Spread the fast backend's integrations over the cores (False: one thread
        integrates, the collecting thread never helps).
    keep_series : bool
        Keep every design's full :class:`SimulationResult` in ``results``.
    chunk : int
        Most designs per chunk (> 0; the fast backend's pipeline cuts smaller ones,
        :func:`_chunks`).
    Returns
    -------
    BatchResult

    Raises
    ------
    ParameterError
        For an argument of the wrong type or value (``designs`` not a sequence,
        an unknown scenario or backend), naming it; never for one design.
    """
    check_backend(backend)
    designs = _check_designs(designs)
    scenario = check_scenario(scenario)
    check_options(effects, rtol, atol, metrics)
    for name, flag in (("parallel", parallel), ("keep_series", keep_series)):
        of_type(name, flag, bool | np.bool_, "True or False")
    if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
        raise ParameterError(f"chunk = {chunk!r} must be a whole number >= 1")
    opt = _Options(backend, effects, rtol, ATOL if atol is None else np.asarray(atol, float),
                   metrics, parallel, keep_series)
    acc = _Collector(len(designs), opt)
    chunks = (_chunks(len(designs), chunk) if backend == "fast" else
              [range(c0, min(len(designs), c0 + chunk)) for c0 in range(0, len(designs), chunk)])
    if backend == "fast":  # on a cold cache the core builds on both cores (fast.py)
        from flowdivider.simulation.fast import expect_integration

        expect_integration()
    if backend == "scipy":
        for idx in chunks:
            for i, prep in acc.prepare(scenario, designs, idx).items():
                _run_reference(acc, i, prep)
    elif len(chunks) == 1:  # nothing to overlap: no background thread (an optimiser's
        # one-point rounds would pay a thread start and two hand-overs each)
        with _short_switch_interval():
            _fast_collect(acc, _fast_launch(acc, acc.prepare(scenario, designs, chunks[0]),
                                            None))
    else:
        # the integrating thread works through each chunk's designs alone while this
        # one collects the chunk before; when this one would wait, it integrates some
        # of them too (rosenbrock.Tasks): on two cores, two busy threads
        with _short_switch_interval(), ThreadPoolExecutor(max_workers=1) as bg:
            pending = None
            for idx in chunks:
                job = _fast_launch(acc, acc.prepare(scenario, designs, idx), bg)
                _fast_collect(acc, pending)
                pending = job
            _fast_collect(acc, pending)
    return acc.result()


#: designs in a pipelined batch's first chunk (the collecting thread waits for it) and
#: its last (only the collecting thread works after it; split off a last chunk of more
#: than twice that), the fewest in a middle one, and how many middle chunks a batch is
#: cut into where ``chunk`` allows: an optimiser's 51-design round goes through as
#: 8 + 4 x 9 + 7 (measured: ~0.55-0.6 ms a design instead of ~0.65-0.95 as one chunk),
#: a 1,000-design batch as 8 + 9 x 100 + 84 + 8
FIRST_CHUNK, LAST_CHUNK, MIN_CHUNK, LATER_CHUNKS = 8, 8, 8, 5


def _chunks(n: int, chunk: int) -> list[range]:
    """The fast backend's chunks of ``n`` designs, none over ``chunk``: a small first
    one, so that the collecting thread starts early, then chunks small enough that
    the integrating thread stays ahead of it, and a small last one
    (:data:`FIRST_CHUNK`, :data:`LAST_CHUNK`, :data:`MIN_CHUNK`, :data:`LATER_CHUNKS`).
    Where the chunks fall changes no number (the runs are independent;
    tests/test_metrics_rows.py)."""
    first = min(chunk, FIRST_CHUNK, n)
    if first >= n:
        return [range(n)]
    step = min(chunk, max(MIN_CHUNK, -(-(n - first) // LATER_CHUNKS)))
    out = [range(first)] + [range(c0, min(n, c0 + step)) for c0 in range(first, n, step)]
    last = out[-1]
    if len(last) > 2 * LAST_CHUNK:  # a small last chunk too: after it only the
        # collecting thread has work (its Python), the integrating thread none
        out[-1:] = [range(last.start, last.stop - LAST_CHUNK),
                    range(last.stop - LAST_CHUNK, last.stop)]
    return out


def _short(value: object) -> str:
    shown = repr(value)
    return shown if len(shown) <= 60 else shown[:57] + "..."


def _message(exc: Exception) -> str:
    """A failure's message for ``BatchResult.messages``: a flowdivider error as it is,
    any other (a bug or an arithmetic failure) with its type, so it is recognisable."""
    if isinstance(exc, ParameterError | SolverError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}"


def _check_designs(designs: object) -> list:
    """The batch's designs as a list (entries are checked one by one, later)."""
    if isinstance(designs, ValveDesign):
        raise ParameterError("designs must be a sequence of ValveDesign, not one design; "
                             "pass [design], or use simulate(design)")
    if designs is None or isinstance(designs, str | bytes | dict) or not isinstance(
            designs, Iterable):
        raise ParameterError(f"designs = {_short(designs)} must be a sequence of "
                             f"ValveDesign, not {type(designs).__name__}")
    return list(designs)


def _run_reference(acc: _Collector, i: int, prep: Prepared) -> None:
    """One design on the reference backend, through the stages, into ``acc``."""
    try:
        y0 = initial_state(prep, compiled=False)
    except Exception as exc:  # noqa: BLE001 - the design's failure, recorded
        acc.fail(i, RunStatus.NO_EQUILIBRIUM, _message(exc))
        return
    try:
        Y, stats = integrate(prep, y0, "scipy", acc.opt.rtol, acc.opt.atol)
        got = until_steady([prep], [Y], [stats], "scipy", acc.opt.rtol, acc.opt.atol,
                           outputs=series)[0]
    except Exception as exc:  # noqa: BLE001
        acc.fail(i, RunStatus.SOLVER_FAILED, _message(exc))
        return
    if isinstance(got, str):
        acc.fail(i, RunStatus.SOLVER_FAILED, got)
        return
    prep, Y, stats, UO = got
    acc.store([i], [prep], [Y], [UO], [stats])


@contextmanager
def _short_switch_interval() -> Iterator[None]:
    """The kernel threads need the GIL for a moment between designs; with Python's
    5 ms default switch interval the busy main thread would stall them that long."""
    old = sys.getswitchinterval()
    sys.setswitchinterval(2e-4)
    try:
        yield
    finally:
        sys.setswitchinterval(old)


@dataclass
class _Job:
    """A chunk whose first integration runs in the background (``future``: its
    :class:`~flowdivider.simulation.fast.FastBatch`)."""

    idx: list[int]
    preps: list[Prepared]
    future: Future
    shared: _Shared | None = None


class _Shared:
    """A background chunk's designs as tasks (:class:`~flowdivider.simulation.
    rosenbrock.Tasks`), once the integrating thread has made them (``ready``)."""

    def __init__(self) -> None:
        self.tasks = None
        self.ready = threading.Event()

    def offer(self, tasks) -> None:
        self.tasks = tasks
        self.ready.set()

    def help(self) -> None:
        """Integrate what is left of the chunk on this thread (``ready`` is always set
        before the chunk's future completes: the integrating thread's ``finally``)."""
        self.ready.wait()
        if self.tasks is not None:
            try:
                self.tasks.drain()
            except BaseException:  # an interrupt here: the integrating thread stops
                self.tasks.abandon()  # too, it does not wait for this one
                raise


def _fast_launch(acc: _Collector, preps: dict[int, Prepared], executor) -> _Job | None:
    """Initial equilibria of a chunk (compiled Newton, scipy fallback), then its
    integration and outputs submitted to ``executor`` (None: run here and now)."""
    from flowdivider.simulation._outputs import guesses_nb
    from flowdivider.simulation.fast import equilibrium_fast_batch, run_fast_batch

    if not preps:
        return None
    idx = list(preps)
    P = np.array([preps[i].p for i in idx])
    U0 = np.array([preps[i].u0 for i in idx])
    Y0, ok = equilibrium_fast_batch(guesses_nb(P, U0), P, U0)
    run = []
    for k, i in enumerate(idx):
        if not ok[k]:  # fall back to the robust (scipy) static solve
            try:
                Y0[k] = static_equilibrium(preps[i].p, preps[i].u0)
            except Exception as exc:  # noqa: BLE001 - the design's failure, recorded
                acc.fail(i, RunStatus.NO_EQUILIBRIUM, _message(exc))
                continue
        run.append(k)
    for a in (P, U0, Y0):  # read-only before any view is handed out (a view made
        a.flags.writeable = False  # earlier would stay writable)
    for k, i in enumerate(idx):
        if ok[k]:  # the compiled Newton's solutions only (nominal_point relies on it)
            acc.initial[i] = (P[k], U0[k], Y0[k])
    if not run:
        return None
    runs = [preps[idx[k]] for k in run]
    opt = acc.opt

    shared = _Shared()

    def work():
        # the chunk's first record (only the integration: the steadiness rounds follow
        # in the collecting thread, _fast_collect, so that this thread goes straight on
        # to the next chunk's integration); the prepared scenarios' segments and grid
        # need no second check.  In the background its designs are tasks that the
        # collecting thread helps with when it has nothing else to do
        try:
            return run_fast_batch(Y0[run], P[run], [p.segs for p in runs], runs[0].t_out,
                                  opt.rtol, opt.atol,
                                  parallel=opt.parallel and len(runs) > 1, check=False,
                                  share=shared.offer if executor is not None and
                                  opt.parallel else None)
        finally:
            shared.ready.set()  # (also when it failed before offering any task)

    if executor is None:  # here and now: on every core (a pool), nothing to share
        done: Future = Future()
        done.set_result(work())
        return _Job([idx[k] for k in run], runs, done)
    return _Job([idx[k] for k in run], runs, executor.submit(work), shared=shared)


def _until_steady(acc: _Collector, runs: list[Prepared], b) -> tuple[list, object]:
    """A chunk's runs after their first record (``b``): the failed ones' messages,
    the others continued until steady (only those, together) with their outputs; and
    the steadiness check's :class:`~flowdivider.simulation.postprocess.Rows` when it
    covered every run, none failed and none was continued (the summaries' own), else
    None."""
    opt = acc.opt
    outputs = series if opt.keep_series else load_flows  # summaries read QL1, QL2 only
    good = [j for j in range(len(runs)) if b.status[j] == 0]
    stats = [run_stats(n_steps=int(b.n_steps[j]), n_rejected=int(b.n_rejected[j]),
                       n_jac=int(b.n_jac[j]), n_segments=len(runs[j].segs))
             for j in good]
    kept: list = []
    got = until_steady([runs[j] for j in good], [b.Y[j] for j in good], stats, "fast",
                       opt.rtol, opt.atol, opt.parallel, outputs,
                       kept if len(good) == len(runs) else None) if good else []
    done: list = [str(b.messages[j]) for j in range(len(runs))]
    for j, g in zip(good, got, strict=True):
        done[j] = g
    return done, (kept[0] if kept else None)


def _fast_collect(acc: _Collector, job: _Job | None) -> None:
    """Record a chunk's failures and store the summaries of its finished runs."""
    if job is None:
        return
    if job.shared is not None:  # rather than wait: help integrate it
        job.shared.help()
    done, rows = _until_steady(acc, job.preps, job.future.result())
    good = []
    for j, i in enumerate(job.idx):
        if isinstance(done[j], str):
            acc.fail(i, RunStatus.SOLVER_FAILED, done[j])
        else:
            good.append(j)
    if not good:
        return
    acc.store([job.idx[j] for j in good], [done[j][0] for j in good],
              [done[j][1] for j in good], [done[j][3] for j in good],
              [done[j][2] for j in good], rows if len(good) == len(done) else None)
