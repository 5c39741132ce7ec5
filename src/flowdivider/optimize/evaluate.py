"""Evaluate an objective over many candidates: serially, on local processes or on Dask.

:class:`Evaluator` is the one place where objective functions are called.  It

* maps ``func`` over the rows of a candidate array, serially (``workers=1``), on a
  local :class:`concurrent.futures.ProcessPoolExecutor` (``workers > 1``; ``None``
  means every local core, ``os.cpu_count()``) or on an existing Dask distributed
  cluster (``scheduler="tcp://host:port"``);
* caches every value under the exact parameter vector (the bytes of the float64
  row), so algorithms run side by side on one evaluator share their work and a
  point asked twice costs one evaluation;
* turns a failing evaluation (an exception, a NaN or an infinity, a wrong shape,
  a dead worker process) into a valid, penalised result: value ``penalty``, the
  status and the error message recorded, never a crash;
* with ``out`` set, appends every evaluation as one JSON line to
  ``<out>/evaluations.jsonl`` as soon as it finishes (flushed and fsynced, so a
  killed run loses at most the evaluations in flight), and stores the run's
  configuration and seed in ``<out>/config.json``;
* with ``resume=True``, reloads that log into the cache (refusing a log written
  with another configuration), so that a deterministic algorithm re-run from the
  start gets the logged values back instead of re-evaluating.

Values are returned in the order of the rows asked, whatever the order in which
they finish; together with algorithms whose batches depend only on their seed,
this makes results independent of the number of workers and of Dask.

Log line keys: ``index`` (0, 1, ... in the order the distinct points were first
asked, the same in an interrupted and a resumed run), ``x`` (list of floats,
exact: JSON floats round-trip), ``f`` (float, or a list for vector objectives;
``penalty`` for a failure), ``status`` (``"ok"``, ``"error"``, ``"nonfinite"``),
``error`` (message, empty when ok), ``wall_time`` [s] (time spent in ``func``).
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import multiprocessing
import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from flowdivider.errors import InputFileError, ParameterError

#: Value given to a failed evaluation [same unit as the objective].  It must be
#: worse than any real value; the goal-attainment objectives are of order 1-100.
PENALTY = 1.0e10

#: Seconds allowed to connect to a Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0

LOG_NAME = "evaluations.jsonl"
CONFIG_NAME = "config.json"

_STATUSES = ("ok", "error", "nonfinite")


# --------------------------------------------------------------------- validation
def as_bounds(bounds: Any, name: str = "bounds") -> tuple[np.ndarray, np.ndarray]:
    """Check a sequence of ``(low, high)`` pairs; return the arrays ``(low, high)``.

    Every bound must be a finite number and ``low < high``; at least one pair.
    """
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a sequence of (low, high) pairs of numbers, got {bounds!r}"
        ) from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ParameterError(
            f"{name} must be a non-empty sequence of (low, high) pairs, got shape {b.shape}"
        )
    for j, (lo, hi) in enumerate(b):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ParameterError(
                f"{name}[{j}] = ({lo:g}, {hi:g}): both bounds must be finite numbers"
            )
        if not lo < hi:
            raise ParameterError(
                f"{name}[{j}] = ({lo:g}, {hi:g}): low must be strictly less than high"
            )
    return b[:, 0].copy(), b[:, 1].copy()


def as_count(name: str, value: Any, low: int = 1) -> int:
    """An integer ``>= low`` (bool refused), else :class:`ParameterError`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(
            f"{name} = {value!r} must be an integer in the accepted range [{low}, inf)"
        )
    if value < low:
        raise ParameterError(f"{name} = {value} is outside the accepted range [{low}, inf)")
    return int(value)


def as_seed(value: Any) -> int:
    """A seed for :func:`numpy.random.default_rng`: an integer ``>= 0``."""
    return as_count("seed", value, low=0)


def as_workers(value: Any) -> int:
    """``None`` means every local core (``os.cpu_count()``); otherwise an integer >= 1."""
    if value is None:
        return max(1, os.cpu_count() or 1)
    return as_count("workers", value, low=1)


def describe_function(func: Callable[..., Any]) -> str:
    """A stable text naming ``func`` (``module.qualname``), for the run configuration."""
    import functools

    if isinstance(func, functools.partial):
        args = ", ".join(
            [describe_function(func.func)]
            + [repr(a) for a in func.args]
            + [f"{k}={v!r}" for k, v in sorted(func.keywords.items())]
        )
        return f"functools.partial({args})"
    qual = getattr(func, "__qualname__", None)
    if qual is not None:
        return f"{getattr(func, '__module__', '?')}.{qual}"
    t = type(func)
    text = getattr(func, "describe", None)
    suffix = f"({text()})" if callable(text) else ""
    return f"{t.__module__}.{t.__qualname__}{suffix}"


# ----------------------------------------------------------------- one evaluation
def _call(func: Callable[[np.ndarray], Any], x: np.ndarray, n_obj: int):
    """Run ``func(x)`` and classify the outcome; never raises (runs in workers).

    Returns ``(values or None, status, error message, wall time [s])``.
    """
    t0 = time.perf_counter()
    try:
        raw = func(np.array(x, dtype=float))
        f = np.asarray(raw, dtype=float).reshape(-1)
    except Exception as exc:  # noqa: BLE001 - any failure of the objective is a result
        msg = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        return None, "error", msg, time.perf_counter() - t0
    dt = time.perf_counter() - t0
    if f.size != n_obj:
        what = "a scalar" if n_obj == 1 else f"{n_obj} values"
        return None, "error", f"objective returned {f.size} values, expected {what}", dt
    if not np.all(np.isfinite(f)):
        return None, "nonfinite", f"objective returned {f.tolist()}", dt
    return f, "ok", "", dt


@dataclass(frozen=True, eq=False)
class Evaluations:
    """Values of one batch, in the order of the rows asked.

    Attributes
    ----------
    F : ndarray
        ``(m,)`` for a scalar objective, ``(m, n_obj)`` otherwise; penalised where
        the evaluation failed.
    status : tuple of str
        ``"ok"``, ``"error"`` or ``"nonfinite"`` per row.
    cached : ndarray of bool
        True where the value came from the cache (or the resumed log).
    """

    F: np.ndarray
    status: tuple[str, ...]
    cached: np.ndarray


@dataclass
class _Entry:
    f: np.ndarray
    status: str
    error: str
    wall_time: float
    index: int


# ------------------------------------------------------------------------ progress
class Progress:
    """Throttled progress line on stderr: evaluations done, best so far, time left.

    Parameters
    ----------
    total : int or None
        Evaluations expected (the budget); unknown if None.
    interval : float
        Minimum seconds between two lines [s].
    stream : text stream, optional
        Defaults to ``sys.stderr`` (never stdout: ``--json`` owns it).
    """

    def __init__(
        self, total: int | None = None, interval: float = 2.0, stream: TextIO | None = None
    ) -> None:
        self.total = total
        self.interval = float(interval)
        self.stream = stream
        self.done = 0
        self.calls = 0
        self.failed = 0
        self.best = math.inf
        self._t0 = time.monotonic()
        self._call_time = 0.0
        self._last = -math.inf

    def record(self, value: float | None, cached: bool, status: str) -> None:
        """Count one candidate (``value`` None for vector objectives)."""
        self.done += 1
        if not cached:
            self.calls += 1
            self._call_time = time.monotonic() - self._t0
        if status != "ok":
            self.failed += 1
        elif value is not None and value < self.best:
            self.best = value
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            self._print()

    def close(self) -> None:
        """Print the final line."""
        self._print(final=True)

    def _print(self, final: bool = False) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        elapsed = time.monotonic() - self._t0
        parts = [f"{self.done}" + (f"/{self.total}" if self.total else "") + " evaluations"]
        if self.failed:
            parts.append(f"{self.failed} failed")
        if math.isfinite(self.best):
            parts.append(f"best {self.best:.6g}")
        parts.append(f"elapsed {_duration(elapsed)}")
        if final:
            parts.append("done")
        elif self.total and self.calls >= 5:  # a rate from fewer is noise
            left = self._call_time / self.calls * max(0, self.total - self.done)
            parts.append(f"about {_duration(left)} left")
        print("optimize: " + ", ".join(parts), file=stream, flush=True)


def _duration(s: float) -> str:
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


# ----------------------------------------------------------------------- evaluator
class Evaluator:
    """Evaluate ``func`` on batches of candidates, with cache, log, resume and progress.

    Parameters
    ----------
    func : callable
        ``func(x) -> float`` (or a vector of ``n_obj`` floats), ``x`` a 1-D float
        array.  Must be picklable (a module-level function) for ``workers > 1``
        and for Dask.  Worker processes are started with ``forkserver`` (safe in
        a process that runs threads), so a script using ``workers > 1`` needs the
        usual ``if __name__ == "__main__":`` guard.
    workers : int or None
        1: evaluate in this process.  ``> 1``: a local process pool of that many
        processes.  None: every local core (``os.cpu_count()``).  Ignored when
        ``scheduler`` is given.
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"``.
    out : path, optional
        Directory for ``evaluations.jsonl`` and ``config.json``.
    resume : bool
        Reload ``<out>/evaluations.jsonl`` into the cache.  The stored
        ``config.json`` must equal ``config``.  Without a log there, a new run starts.
    config : dict, optional
        JSON-serialisable description of the run (algorithm, bounds, seed, ...),
        stored in ``config.json`` and compared on resume.
    n_obj : int
        Number of objective values ``func`` returns.
    penalty : float
        Value of a failed evaluation (every component for vector objectives).
    progress : bool or Progress
        Print throttled progress on stderr.
    timeout : float
        Seconds allowed to connect to ``scheduler`` [s].
    """

    def __init__(
        self,
        func: Callable[[np.ndarray], Any],
        *,
        workers: int | None = None,
        scheduler: str | None = None,
        out: str | os.PathLike[str] | None = None,
        resume: bool = False,
        config: dict[str, Any] | None = None,
        n_obj: int = 1,
        penalty: float = PENALTY,
        progress: bool | Progress = False,
        timeout: float = CONNECT_TIMEOUT,
    ) -> None:
        if not callable(func):
            raise ParameterError(f"func = {func!r} must be callable")
        self.func = func
        self.workers = as_workers(workers)
        self.n_obj = as_count("n_obj", n_obj)
        self.penalty = float(penalty)
        if not math.isfinite(self.penalty):
            raise ParameterError(f"penalty = {penalty!r} must be a finite number")
        if resume and out is None:
            raise ParameterError("resume = True needs out, the directory of the run to resume")
        self.config = _normalise(config if config is not None else {})
        self.scheduler = scheduler
        self.timeout = float(timeout)
        if isinstance(progress, Progress):
            self.progress: Progress | None = progress
        else:
            self.progress = Progress() if progress else None

        self._cache: dict[bytes, _Entry] = {}
        self._logged: dict[bytes, int] = {}  # key -> index, from a resumed log
        self._seen: set[bytes] = set()  # keys asked in this session
        self._index: dict[bytes, int] = {}  # key -> log index
        self._next_index = 0
        self.n_calls = 0  # evaluations actually run in this session
        self.n_reused = 0  # values taken from the resumed log
        self._log: TextIO | None = None
        self._pool: cf.ProcessPoolExecutor | None = None
        self._client: Any = None
        self._func_future: Any = None
        self.out = Path(out) if out is not None else None

        if scheduler is not None:
            self._connect(scheduler)
        try:
            if self.out is not None:
                self._open_out(resume)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ public API
    def evaluate(self, X: Any) -> Evaluations:
        """Values of ``func`` at the rows of ``X`` (shape ``(m, n)``), in row order."""
        X = np.ascontiguousarray(np.asarray(X, dtype=float))
        if X.ndim != 2:
            raise ParameterError(f"X must be a 2-D array of candidates, got shape {X.shape}")
        keys = [row.tobytes() for row in X]
        jobs: list[tuple[int, bytes, np.ndarray]] = []
        queued: set[bytes] = set()
        for key, row in zip(keys, X, strict=True):
            if key not in self._seen:
                # indices follow the order in which distinct points are first asked,
                # so an interrupted run and its resumption number them alike
                self._seen.add(key)
                index = self._next_index
                self._next_index += 1
                self._index[key] = index
                if key in self._logged:
                    if self._logged[key] != index:
                        raise InputFileError(
                            f"{self._log_path()}: the logged evaluation of x = {row.tolist()} "
                            f"has index {self._logged[key]}, but this run asks it as "
                            f"evaluation {index}; the log was not written by this run "
                            "(use another out directory)"
                        )
                    self.n_reused += 1
            if key not in self._cache and key not in queued:
                queued.add(key)
                jobs.append((self._index[key], key, row))
        if jobs:
            self._run(jobs)
        shape = (len(X),) if self.n_obj == 1 else (len(X), self.n_obj)
        F = np.empty(shape)
        status: list[str] = []
        cached = np.ones(len(X), dtype=bool)
        fresh = {key for _, key, _ in jobs}
        for i, key in enumerate(keys):
            e = self._cache[key]
            F[i] = e.f[0] if self.n_obj == 1 else e.f
            status.append(e.status)
            if key in fresh:  # first row of a fresh evaluation: counted in _finish
                cached[i] = False
                fresh.discard(key)
            elif self.progress is not None:
                value = float(e.f[0]) if self.n_obj == 1 else None
                self.progress.record(value, True, e.status)
        return Evaluations(F=F, status=tuple(status), cached=cached)

    def __call__(self, x: Any) -> float | np.ndarray:
        """Evaluate one point (through the cache and the log)."""
        ev = self.evaluate(np.atleast_2d(np.asarray(x, dtype=float)))
        return float(ev.F[0]) if self.n_obj == 1 else ev.F[0].copy()

    def close(self) -> None:
        """Shut down the process pool or the Dask client and close the log."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            try:
                self._client.close()
            finally:
                self._client = None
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

    # -------------------------------------------------------------------- running
    def _run(self, jobs: list[tuple[int, bytes, np.ndarray]]) -> None:
        if self._client is not None:
            self._run_dask(jobs)
        elif self.workers > 1 and len(jobs) > 0:
            self._run_pool(jobs)
        else:
            for index, key, x in jobs:
                self._finish(index, key, x, _call(self.func, x, self.n_obj))

    def _run_pool(self, jobs: list[tuple[int, bytes, np.ndarray]]) -> None:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=_context(),
                initializer=_watch_parent,
                initargs=(os.getpid(),),
            )
        futures = {
            self._pool.submit(_call, self.func, x, self.n_obj): (index, key, x)
            for index, key, x in jobs
        }
        broken = False
        try:
            for fut in cf.as_completed(futures):
                index, key, x = futures[fut]
                try:
                    result = fut.result()
                except cf.process.BrokenProcessPool as exc:
                    broken = True
                    result = (None, "error", f"worker process died: {exc}", 0.0)
                except Exception as exc:  # noqa: BLE001 - e.g. func not picklable
                    result = (None, "error", f"{type(exc).__name__}: {exc}", 0.0)
                self._finish(index, key, x, result)
        except BaseException:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
            raise
        if broken:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def _run_dask(self, jobs: list[tuple[int, bytes, np.ndarray]]) -> None:
        import distributed

        futures = {}
        for index, key, x in jobs:
            fut = self._client.submit(_call, self._func_future, x, self.n_obj, pure=False)
            futures[fut.key] = (fut, index, key, x)
        try:
            for fut in distributed.as_completed(
                [v[0] for v in futures.values()], loop=self._client.loop
            ):
                _, index, key, x = futures[fut.key]
                try:
                    result = fut.result()
                except Exception as exc:  # noqa: BLE001 - a worker lost for good
                    result = (None, "error", f"Dask task failed: {type(exc).__name__}: {exc}", 0.0)
                self._finish(index, key, x, result)
        except BaseException:
            for fut, *_ in futures.values():
                fut.cancel()
            raise

    def _finish(self, index: int, key: bytes, x: np.ndarray, result: tuple) -> None:
        f, status, error, wall = result
        if f is None:
            f = np.full(self.n_obj, self.penalty)
        f = np.asarray(f, dtype=float).reshape(-1)
        self._cache[key] = _Entry(f=f, status=status, error=error, wall_time=wall, index=index)
        self.n_calls += 1
        if self.progress is not None:
            self.progress.record(float(f[0]) if self.n_obj == 1 else None, False, status)
        if self._log is not None:
            line = {
                "index": index,
                "x": np.frombuffer(key, dtype=float).tolist(),
                "f": float(f[0]) if self.n_obj == 1 else f.tolist(),
                "status": status,
                "error": error,
                "wall_time": wall,
            }
            self._log.write(json.dumps(line, allow_nan=False) + "\n")
            self._log.flush()
            os.fsync(self._log.fileno())

    # ------------------------------------------------------------------ dask setup
    def _connect(self, address: str) -> None:
        if not isinstance(address, str) or "://" not in address:
            raise ParameterError(
                f"scheduler = {address!r} must be a Dask scheduler address such as "
                "'tcp://host:8786'"
            )
        import distributed

        try:
            self._client = distributed.Client(address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParameterError(
                f"scheduler = {address!r}: cannot connect to a Dask scheduler within "
                f"{self.timeout:g} s ({type(exc).__name__}: {exc}); start one with "
                "`dask scheduler` or leave scheduler unset to run locally"
            ) from None
        self._func_future = self._client.scatter(self.func, broadcast=True, hash=False)

    # -------------------------------------------------------------------- log setup
    def _log_path(self) -> Path:
        assert self.out is not None
        return self.out / LOG_NAME

    def _open_out(self, resume: bool) -> None:
        assert self.out is not None
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(
                f"out = {str(self.out)!r}: cannot create the directory ({exc})"
            ) from None
        log_path = self.out / LOG_NAME
        cfg_path = self.out / CONFIG_NAME
        exists = cfg_path.exists() or (log_path.exists() and log_path.stat().st_size > 0)
        if exists and not resume:
            raise ParameterError(
                f"out = {str(self.out)!r} already holds a run ({CONFIG_NAME} or {LOG_NAME}); "
                "pass resume=True (--resume) to continue it, or choose another directory"
            )
        if resume and exists:
            self._check_config(cfg_path)
            self._load_log(log_path)
        else:
            _write_json_atomic(cfg_path, self.config)
        self._log = open(log_path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def _check_config(self, cfg_path: Path) -> None:
        try:
            stored = json.loads(cfg_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputFileError(
                f"{cfg_path}: missing; cannot check that the log belongs to this run"
            ) from None
        except (OSError, ValueError) as exc:
            raise InputFileError(f"{cfg_path}: unreadable ({exc})") from None
        if stored != self.config:
            keys = sorted(set(stored) | set(self.config))
            diff = [k for k in keys if stored.get(k) != self.config.get(k)]
            details = "; ".join(
                f"{k}: logged {stored.get(k)!r}, now {self.config.get(k)!r}" for k in diff[:4]
            )
            raise ParameterError(
                f"out = {str(self.out)!r}: refusing to resume a run written with a different "
                f"configuration ({details}); use the same settings or another directory"
            )

    def _load_log(self, log_path: Path) -> None:
        if not log_path.exists():
            return
        data = log_path.read_bytes()
        good_end = 0
        pos = 0
        lineno = 0
        while pos < len(data):
            nl = data.find(b"\n", pos)
            lineno += 1
            if nl < 0:  # an unterminated last line: written when the run was killed
                break
            raw = data[pos:nl]
            pos = nl + 1
            if not raw.strip():
                good_end = pos
                continue
            try:
                rec = json.loads(raw)
                entry, key = self._parse_record(rec)
            except (ValueError, KeyError, TypeError) as exc:
                if pos >= len(data):  # a damaged last line: also from a kill
                    break
                raise InputFileError(f"{log_path}:{lineno}: malformed log line ({exc})") from None
            if key in self._cache:
                raise InputFileError(
                    f"{log_path}:{lineno}: x = {rec['x']} is logged twice; the log is corrupt"
                )
            self._cache[key] = entry
            self._logged[key] = entry.index
            good_end = pos
        if good_end < len(data):
            with open(log_path, "r+b") as fh:
                fh.truncate(good_end)
                fh.flush()
                os.fsync(fh.fileno())

    def _parse_record(self, rec: dict[str, Any]) -> tuple[_Entry, bytes]:
        x = np.asarray(rec["x"], dtype=float)
        f = np.asarray(rec["f"], dtype=float).reshape(-1)
        if x.ndim != 1 or f.size != self.n_obj:
            raise ValueError(f"expected {self.n_obj} objective value(s)")
        status = rec["status"]
        if status not in _STATUSES:
            raise ValueError(f"unknown status {status!r}")
        index = rec["index"]
        if not isinstance(index, int) or index < 0:
            raise ValueError(f"bad index {index!r}")
        entry = _Entry(
            f=f,
            status=status,
            error=str(rec.get("error", "")),
            wall_time=float(rec.get("wall_time", 0.0)),
            index=index,
        )
        return entry, np.ascontiguousarray(x).tobytes()


def read_log(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The complete lines of ``<out>/evaluations.jsonl`` as dicts (for analysis and tests)."""
    path = Path(out) / LOG_NAME
    rows = []
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read the run log ({exc})") from None
    for line in text.splitlines(keepends=True):
        if line.endswith("\n") and line.strip():
            rows.append(json.loads(line))
    return rows


def _normalise(config: dict[str, Any]) -> dict[str, Any]:
    try:
        return json.loads(json.dumps(config, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"config must be JSON-serialisable with finite numbers ({exc})"
        ) from None


def _write_json_atomic(path: Path, obj: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=2, sort_keys=True)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as JSON atomically (temporary file, fsync, rename)."""
    _write_json_atomic(Path(path), obj)


def _watch_parent(pid: int, interval: float = 0.5) -> None:
    """Worker initializer: exit when the process that made the pool is gone.

    A pool worker blocks forever on its task queue when its parent is killed
    (SIGKILL, or SIGTERM without cleanup); this daemon thread ends it instead.
    """
    import threading

    def watch() -> None:
        while True:
            time.sleep(interval)
            if not _alive(pid):
                os._exit(1)

    threading.Thread(target=watch, name="flowdivider-parent-watch", daemon=True).start()


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, killed but not yet reaped, counts as gone)."""
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _context() -> multiprocessing.context.BaseContext:
    # "forkserver" (POSIX) forks workers from a clean server process: safe even when
    # this process runs threads (Dask client, GUI); "spawn" elsewhere.
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
