"""Evaluate an objective over many candidates: the one place objective functions are called.

:class:`Evaluator` composes small pieces:

* a runner (:mod:`flowdivider.optimize.runners`): serially (``workers=1``), on a local
  process pool (``workers > 1``; ``None`` means every local core) or on an existing
  Dask cluster (``scheduler="tcp://host:port"``);
* the exact-key cache and, with ``out``, the fsynced run log with its configuration
  check and ``resume`` (:mod:`flowdivider.optimize.runlog`);
* a throttled progress line on stderr (:mod:`flowdivider.optimize.progress`).

It turns a failing evaluation (an exception, a NaN or an infinity, a wrong shape, a
dead worker process) into a valid, penalised result, value :data:`PENALTY`, with the
status and the message recorded, never a crash.  An objective signals a point where
the problem is not defined, or a constraint (a demand) is violated, by raising
:class:`Infeasible`: the value is then ``penalty + violation``; the optimisers treat
every value ``>= penalty`` as infeasible (Complex-RF never accepts such a point; the
GA and NSGA-II rank it behind every feasible one), so that there is one penalty, here.

Values are returned in the order of the rows asked, whatever the order in which they
finish; together with algorithms whose batches depend only on their seed, this makes
results independent of the number of workers and of Dask.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.optimize.checks import (  # noqa: F401 - re-exported, imported from here
    as_bounds,
    as_count,
    as_seed,
    as_workers,
    describe_function,
)
from flowdivider.optimize.progress import Progress
from flowdivider.optimize.runlog import (  # noqa: F401 - re-exported
    CONFIG_NAME,
    LOG_NAME,
    Cache,
    Entry,
    RunLog,
    key_of,
    read_log,
)
from flowdivider.optimize.runners import CONNECT_TIMEOUT, Runner, SerialRunner, make_runner

#: Value given to a failed or infeasible evaluation [unit of the objective].  It must
#: be worse than any real value (the goal-attainment objectives are of order 1-100);
#: it is also Complex-RF's default threshold of infeasibility.
PENALTY = 1.0e10


class Infeasible(Exception):  # noqa: N818 - a signal, like StopIteration, not an error
    """Raised by an objective where the point is infeasible (a failed or unstable design).

    The evaluator records status ``"infeasible"``, the message, and the value
    ``penalty + violation`` (every component for vector objectives).

    Parameters
    ----------
    message : str
        Why (recorded in the run log).
    violation : float
        How far from feasible, ``>= 0`` [-]; orders infeasible points for the GA.
    """

    def __init__(self, message: str = "infeasible", violation: float = 0.0) -> None:
        super().__init__(message)
        v = float(violation)
        if not (math.isfinite(v) and v >= 0.0):
            raise ParameterError(f"violation = {violation!r} must be a finite number >= 0")
        self.violation = v


class Outcome(NamedTuple):
    """One call of the objective (computed in the worker)."""

    f: np.ndarray | None  # None when failed
    status: str
    error: str
    wall_time: float  # [s]
    violation: float = 0.0


class _Task:
    """``x -> Outcome``: the objective, classified; never raises (runs in the workers)."""

    def __init__(self, func: Callable[[np.ndarray], Any], n_obj: int) -> None:
        self.func = func
        self.n_obj = n_obj

    def __call__(self, x: np.ndarray) -> Outcome:
        t0 = time.perf_counter()
        try:
            raw = self.func(np.array(x, dtype=float))
        except Exception as exc:  # noqa: BLE001 - any failure of the objective is a result
            raw = exc
        return self.classify(raw, time.perf_counter() - t0)

    def batch(self, X: list[np.ndarray]) -> list[Outcome]:
        """Outcomes of ``func.evaluate_batch(X)`` (one call for the whole batch: see
        :class:`Evaluator`), each classified as :meth:`__call__` would; the batch's wall
        time is shared equally."""
        t0 = time.perf_counter()
        try:
            raws = list(self.func.evaluate_batch([np.array(x, dtype=float) for x in X]))
            if len(raws) != len(X):
                raise ValueError(f"evaluate_batch returned {len(raws)} values for "
                                 f"{len(X)} points")
        except Exception as exc:  # noqa: BLE001 - the whole batch failed: each point did
            raws = [exc] * len(X)
        dt = (time.perf_counter() - t0) / max(len(X), 1)
        return [self.classify(raw, dt) for raw in raws]

    def classify(self, raw: Any, dt: float) -> Outcome:
        """An :class:`Outcome` of what the objective returned or raised (``raw``)."""
        if isinstance(raw, Infeasible):
            return Outcome(None, "infeasible", str(raw), dt, raw.violation)
        if isinstance(raw, BaseException):
            msg = "".join(traceback.format_exception_only(type(raw), raw)).strip()
            return Outcome(None, "error", msg, dt)
        try:
            f = np.asarray(raw, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            return Outcome(None, "error", f"objective returned {raw!r}: {exc}", dt)
        if f.size != self.n_obj:
            what = "a scalar" if self.n_obj == 1 else f"{self.n_obj} values"
            return Outcome(None, "error", f"objective returned {f.size} values, expected {what}",
                           dt)
        if not np.all(np.isfinite(f)):
            return Outcome(None, "nonfinite", f"objective returned {f.tolist()}", dt)
        return Outcome(f, "ok", "", dt)


@dataclass(frozen=True, eq=False)
class Evaluations:
    """Values of one batch, in the order of the rows asked.

    Attributes
    ----------
    F : ndarray
        ``(m,)`` for a scalar objective, ``(m, n_obj)`` otherwise; penalised where
        the evaluation failed or was infeasible.
    status : tuple of str
        ``"ok"``, ``"error"``, ``"nonfinite"`` or ``"infeasible"`` per row.
    cached : ndarray of bool
        True where the value came from the cache (or the resumed log).
    """

    F: np.ndarray
    status: tuple[str, ...]
    cached: np.ndarray


class Evaluator:
    """Evaluate ``func`` on batches of candidates, with cache, log, resume and progress.

    Parameters
    ----------
    func : callable
        ``func(x) -> float`` (or a vector of ``n_obj`` floats), ``x`` a 1-D float
        array; may raise :class:`Infeasible`.  Must be picklable (a module-level
        function) for ``workers > 1`` and for Dask; a script using ``workers > 1``
        needs the usual ``if __name__ == "__main__":`` guard.
    workers : int or None
        1: in this process; ``> 1``: a local process pool; None: every local core
        (``os.cpu_count()``).  Ignored when ``scheduler`` or ``runner`` is given.
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"``.
    out : path, optional
        Directory for ``evaluations.jsonl`` and ``config.json``.
    resume : bool or "auto"
        Reload ``<out>/evaluations.jsonl`` into the cache.  The stored
        ``config.json`` must equal ``config`` (``"auto"``: otherwise the old run is
        discarded).  Without a log there, a new run starts.  ``out`` is locked
        (:class:`~flowdivider.optimize.runlog.RunLock`) until :meth:`close`.
    config : dict, optional
        JSON-serialisable description of the run (algorithm, bounds, seed, ...).
    n_obj : int
        Number of objective values ``func`` returns.
    penalty : float
        Value of a failed evaluation (every component for vector objectives).
    progress : bool or Progress
        Print throttled progress on stderr.
    timeout : float
        Seconds allowed to connect to ``scheduler`` [s].
    runner : Runner, optional
        Use this runner (not closed by :meth:`close`) instead of making one.

    An objective that evaluates a whole batch itself, on threads (a compiled simulation
    core that releases the GIL), says so with ``func.in_process = True`` and a method
    ``func.evaluate_batch(X) -> list`` whose items are what ``func(x)`` returns or the
    exception it raises.  It is then run in this process whatever ``workers`` (a process
    pool would only add pickling and start-up), each batch in one call; on a Dask
    ``scheduler`` each batch is one task (the same batches, so the same values as in
    this process); an explicit ``runner`` calls it point by point.
    """

    def __init__(
        self,
        func: Callable[[np.ndarray], Any],
        *,
        workers: int | None = None,
        scheduler: str | None = None,
        out: str | os.PathLike[str] | None = None,
        resume: bool | str = False,
        config: dict[str, Any] | None = None,
        n_obj: int = 1,
        penalty: float = PENALTY,
        progress: bool | Progress = False,
        timeout: float = CONNECT_TIMEOUT,
        runner: Runner | None = None,
    ) -> None:
        if not callable(func):
            raise ParameterError(f"func = {func!r} must be callable")
        self.func = func
        self.workers = runner.workers if runner is not None else as_workers(workers)
        self.n_obj = as_count("n_obj", n_obj)
        self.penalty = float(penalty)
        if not math.isfinite(self.penalty):
            raise ParameterError(f"penalty = {penalty!r} must be a finite number")
        if resume and out is None:
            raise ParameterError("resume = True needs out, the directory of the run to resume")
        self.config = _normalise(config if config is not None else {})
        if isinstance(progress, Progress):
            self.progress: Progress | None = progress
        else:
            self.progress = Progress() if progress else None
        self.n_calls = 0  # evaluations actually run in this session
        self._task = _Task(func, self.n_obj)
        self._log: RunLog | None = None
        self._own_runner = runner is None
        batches = (runner is None and bool(getattr(func, "in_process", False))
                   and callable(getattr(func, "evaluate_batch", None)))
        self._batched = batches
        if batches and scheduler is None:
            runner = SerialRunner()
        self.runner: Runner | None = runner or make_runner(self.workers, scheduler,
                                                           timeout=timeout)
        try:
            if out is not None:
                self._log = RunLog(out, self.config, self.n_obj, resume)
        except BaseException:
            self.close()
            raise
        self._cache = Cache(self._log.entries if self._log else None,
                            str(self._log.path) if self._log else "")

    # ------------------------------------------------------------------ public API
    def evaluate(self, X: Any) -> Evaluations:
        """Values of ``func`` at the rows of ``X`` (shape ``(m, n)``), in row order."""
        X = np.ascontiguousarray(np.asarray(X, dtype=float))
        if X.ndim != 2:
            raise ParameterError(f"X must be a 2-D array of candidates, got shape {X.shape}")
        keys = [key_of(row) for row in X]
        jobs: dict[bytes, tuple[int, np.ndarray]] = {}
        for key, row in zip(keys, X, strict=True):
            index = self._cache.number(key)
            if key not in self._cache and key not in jobs:
                jobs[key] = (index, row)
        if jobs:
            self._run(jobs)
        F = np.empty((len(X),) if self.n_obj == 1 else (len(X), self.n_obj))
        status: list[str] = []
        cached = np.ones(len(X), dtype=bool)
        for i, key in enumerate(keys):
            e = self._cache[key]
            F[i] = e.f[0] if self.n_obj == 1 else e.f
            status.append(e.status)
            if jobs.pop(key, None) is not None:  # first row of a fresh evaluation
                cached[i] = False
            elif self.progress is not None:
                self.progress.record(float(e.f[0]) if self.n_obj == 1 else None, True, e.status)
        return Evaluations(F=F, status=tuple(status), cached=cached)

    def __call__(self, x: Any) -> float | np.ndarray:
        """Evaluate one point (through the cache and the log)."""
        ev = self.evaluate(np.atleast_2d(np.asarray(x, dtype=float)))
        return float(ev.F[0]) if self.n_obj == 1 else ev.F[0].copy()

    def close(self) -> None:
        """Shut down the runner (unless it was given) and close the log."""
        runner, self.runner = self.runner, None
        try:
            if runner is not None and self._own_runner:
                runner.close()
        finally:
            if self._log is not None:
                self._log.close()
                self._log = None
            if self.progress is not None and self.progress.done:
                self.progress.close()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def cache_size(self) -> int:
        """Number of distinct points with a value."""
        return len(self._cache)

    @property
    def n_reused(self) -> int:
        """Values taken from the resumed log."""
        return self._cache.n_reused

    # -------------------------------------------------------------------- running
    def _run(self, jobs: dict[bytes, tuple[int, np.ndarray]]) -> None:
        if self.runner is None:
            raise ParameterError("the evaluator is closed")
        keys = list(jobs)
        if self._batched:  # the objective's own batch path (class docstring)
            xs = [jobs[k][1] for k in keys]
            try:  # here (serial runner) or as one Dask task
                outcomes = self.runner.map(self._task.batch, [xs])[0]
            except Exception as exc:  # noqa: BLE001 - a lost task: every point failed
                msg = f"evaluation not completed: {type(exc).__name__}: {exc}"
                outcomes = [Outcome(None, "error", msg, 0.0)] * len(xs)
            for key, outcome in zip(keys, outcomes, strict=True):
                self._finish(key, jobs[key][0], outcome)
            return
        results = self.runner.imap(self._task, [jobs[k][1] for k in keys])
        done: set[bytes] = set()
        while True:
            try:
                j, outcome = next(results)
            except StopIteration:
                return
            except Exception as exc:  # noqa: BLE001 - a dead worker, a lost Dask task, ...
                failure = exc  # (_Task never raises: this failed in the runner)
                break
            done.add(keys[j])
            self._finish(keys[j], jobs[keys[j]][0], outcome)
        msg = f"evaluation not completed: {type(failure).__name__}: {failure}"
        for key in keys:
            if key not in done:
                self._finish(key, jobs[key][0], Outcome(None, "error", msg, 0.0))

    def _finish(self, key: bytes, index: int, outcome: Outcome) -> None:
        f = outcome.f
        if f is None:
            f = np.full(self.n_obj, self.penalty + outcome.violation)
        entry = Entry(f=np.asarray(f, dtype=float).reshape(-1), status=outcome.status,
                      error=outcome.error, wall_time=outcome.wall_time, index=index)
        self._cache[key] = entry
        self.n_calls += 1
        if self.progress is not None:
            value = float(entry.f[0]) if self.n_obj == 1 else None
            self.progress.record(value, False, entry.status)
        if self._log is not None:
            self._log.append(key, entry)


def _normalise(config: dict[str, Any]) -> dict[str, Any]:
    try:
        return json.loads(json.dumps(config, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"config must be JSON-serialisable with finite numbers ({exc})"
        ) from None
