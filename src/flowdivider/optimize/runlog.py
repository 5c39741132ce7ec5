"""Exact-key cache and the run log: every evaluation once, on disk, resumable.

* :class:`Cache` holds each value under the exact parameter vector (the bytes of the
  float64 row), numbering distinct points ``0, 1, ...`` in the order they are first
  asked; so algorithms run side by side share their work, a point asked twice costs
  one evaluation, and an interrupted run and its resumption number points alike.
* :class:`RunLog` owns a run directory: ``config.json`` (the run's configuration,
  written atomically with :func:`flowdivider.files.write_json`) and
  ``evaluations.jsonl``, one JSON line per evaluation, appended as soon as it
  finishes and flushed to the operating system at once (a killed or interrupted
  process loses at most the evaluations in flight), and fsynced to the disk at most
  every :data:`FSYNC_INTERVAL` seconds and on close (a power cut loses at most that
  long; an fsync per line cost 0.8 ms, a quarter of an evaluation).  On resume it
  refuses a directory written with another configuration, naming what differs
  (:func:`config_differences`), reloads the complete lines and drops a torn last line
  left by a kill.
* :class:`RunLock`: an OS file lock (``fcntl.flock`` on ``<out>/run.lock``) held for
  the whole run, so that a second process (or a second run in this process) on the
  same directory is refused at once instead of writing the log twice.  The OS
  releases it when its holder dies, so a killed run's lock never blocks a resume.

Log line keys: ``index`` (the point's number in asking order), ``x`` (list of floats,
exact: JSON floats round-trip), ``f`` (float, or a list for vector objectives; the
penalised value for a failure), ``status`` (one of :data:`STATUSES`), ``error``
(message, empty when ok), ``wall_time`` [s] (time spent in the objective).
"""

from __future__ import annotations

import contextvars
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from flowdivider.errors import InputFileError, ParameterError
from flowdivider.files import write_json

LOG_NAME = "evaluations.jsonl"
CONFIG_NAME = "config.json"
LOCK_NAME = "run.lock"
#: ``resume`` values: False (a new run; the directory must not hold one), True
#: (continue the run there, refused if its configuration differs), ``"auto"`` (continue
#: it if its configuration is the same, otherwise discard it and start afresh)
RESUME_MODES = (False, True, "auto")
#: ``ok``; ``error`` (the objective raised or returned the wrong shape); ``nonfinite``
#: (NaN or infinity); ``infeasible`` (the objective raised
#: :class:`~flowdivider.optimize.evaluate.Infeasible`)
STATUSES = ("ok", "error", "nonfinite", "infeasible")

__all__ = ["CONFIG_NAME", "LOCK_NAME", "LOG_NAME", "RESUME_MODES", "STATUSES", "Cache",
           "Entry", "RunLocked", "RunLock", "RunLog", "config_differences", "key_of",
           "read_log"]


@dataclass
class Entry:
    """One evaluated point: values ``f`` (penalised on failure), outcome and log index."""

    f: np.ndarray
    status: str
    error: str
    wall_time: float
    index: int


def key_of(row: np.ndarray) -> bytes:
    """The cache key of a point: the bytes of its float64 vector (1 ulp is a new point)."""
    return np.ascontiguousarray(row, dtype=float).tobytes()


class Cache:
    """Values by exact point, and the asking-order number of every point.

    Parameters
    ----------
    logged : dict, optional
        Entries reloaded from a run log (``key -> Entry``); each must be asked again
        under the number it was logged with.
    source : str
        Where ``logged`` came from, for error messages.
    """

    def __init__(self, logged: dict[bytes, Entry] | None = None, source: str = "") -> None:
        self._entries: dict[bytes, Entry] = dict(logged or {})
        self._logged = {k: e.index for k, e in self._entries.items()}
        self._index: dict[bytes, int] = {}  # key -> number, for keys asked in this session
        self._source = source
        self.n_reused = 0  # values answered from the log

    def number(self, key: bytes) -> int:
        """The number of ``key``, assigned at its first ask (checked against the log)."""
        index = self._index.get(key)
        if index is not None:
            return index
        index = self._index[key] = len(self._index)
        logged = self._logged.get(key)
        if logged is not None:
            if logged != index:
                x = np.frombuffer(key, dtype=float).tolist()
                raise InputFileError(
                    f"{self._source}: the logged evaluation of x = {x} has index {logged}, "
                    f"but this run asks it as evaluation {index}; the log was not written "
                    "by this run (use another out directory)"
                )
            self.n_reused += 1
        return index

    def __contains__(self, key: bytes) -> bool:
        return key in self._entries

    def __getitem__(self, key: bytes) -> Entry:
        return self._entries[key]

    def __setitem__(self, key: bytes, entry: Entry) -> None:
        self._entries[key] = entry

    def __len__(self) -> int:
        return len(self._entries)

class RunLocked(ParameterError):
    """The run directory is in use by another run (its lock is held)."""


#: real paths of the run directories whose lock this context holds (nested use is free)
_HELD: contextvars.ContextVar[frozenset[str]] = contextvars.ContextVar(
    "flowdivider_run_locks", default=frozenset())


class RunLock:
    """Exclusive use of the run directory ``out`` (``fcntl.flock`` on ``out/run.lock``).

    A context manager (or :meth:`acquire` / :meth:`release`).  Acquiring never waits:
    a directory locked by another process, or by another run in this process, raises
    :class:`RunLocked` naming it and the holder's pid.  Inside a ``with RunLock(out)``
    block (``share=True``, the default), a nested ``RunLock(out)`` (the run's own
    :class:`RunLog`, which takes its lock with ``share=False``) is free.  The lock
    file stays; the lock dies with its holder, so a killed run does not block.
    """

    def __init__(self, out: str | os.PathLike[str], share: bool = True) -> None:
        self.out = Path(out)
        self.share = share
        self.path = self.out / LOCK_NAME
        self._fd: int | None = None
        self._token: contextvars.Token | None = None

    def acquire(self) -> RunLock:
        key = os.path.realpath(self.out)
        if key in _HELD.get():  # this run already holds it (an outer RunLock)
            return self
        import fcntl

        try:
            self.out.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ParameterError(
                f"out = {str(self.out)!r}: cannot create the run directory or its lock "
                f"({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            os.close(fd)
            who = f"process {holder}" if holder.isdigit() else "another process"
            raise RunLocked(
                f"out = {str(self.out)!r} is in use by another run ({who} holds "
                f"{self.path}); wait for it to finish, or choose another directory"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._fd = fd
        if self.share:
            self._token = _HELD.set(_HELD.get() | {key})
        return self

    def release(self) -> None:
        fd, self._fd = self._fd, None
        if self._token is not None:
            try:
                _HELD.reset(self._token)
            except ValueError:  # released in another context: drop just this key
                _HELD.set(_HELD.get() - {os.path.realpath(self.out)})
            self._token = None
        if fd is not None:
            os.close(fd)  # closing the descriptor releases the flock

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _flatten(d: Any, prefix: tuple[str, ...] = ()) -> dict[tuple[str, ...], Any]:
    if isinstance(d, dict) and d:
        out: dict[tuple[str, ...], Any] = {}
        for k, v in d.items():
            out.update(_flatten(v, (*prefix, str(k))))
        return out
    return {prefix: d}


def _show(v: Any) -> str:
    if v is _MISSING:
        return "(not set)"
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.12g}"
    if isinstance(v, str):
        return repr(v) if len(v) <= 60 else repr(v[:57] + "...")
    text = json.dumps(v, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."


_MISSING = object()
#: wrapping sections whose name is left out of a difference's label
_QUIET = {"objective", "config"}


def _label(path: tuple[str, ...]) -> str:
    parts = [p for p in path if p not in _QUIET] or list(path)
    head = parts[0].replace("_", " ")
    return " ".join([head, ".".join(parts[1:])]) if len(parts) > 1 else head


def config_differences(stored: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """What differs between two run configurations, one phrase per leaf, in the order
    of the configuration: ``["base design Cd = 0.61, not 0.7", "temperature = 40, not
    60"]`` (the stored value first)."""
    a, b = _flatten(stored), _flatten(now)
    keys = list(a) + [k for k in b if k not in a]
    out = []
    for k in (k for k in keys if a.get(k, _MISSING) != b.get(k, _MISSING)):
        out.append(f"{_label(k)} = {_show(a.get(k, _MISSING))}, "
                   f"not {_show(b.get(k, _MISSING))}")
    return out


#: longest time between two fsyncs of the run log [s] (module docstring)
FSYNC_INTERVAL = 1.0


class RunLog:
    """The run directory ``out``: ``config.json`` and the fsynced ``evaluations.jsonl``.

    Holds the directory's :class:`RunLock` from construction to :meth:`close`.

    Parameters
    ----------
    out : path
        Directory (created if needed).  Without ``resume`` it must not hold a run.
    config : dict
        JSON-ready description of the run, stored, and compared on resume.
    n_obj : int
        Objective values per point (checked on every reloaded line).
    resume : bool or "auto"
        True: reload the log (:attr:`entries`) after checking the stored
        configuration (a different one is refused, naming what differs); without a
        run there, a new one starts.  ``"auto"``: the same, but a run with a different
        configuration is discarded and a new one starts (:attr:`discarded` is True).
    """

    def __init__(self, out: str | os.PathLike[str], config: dict[str, Any], n_obj: int,
                 resume: bool | str = False) -> None:
        if not any(resume is m or (isinstance(m, str) and resume == m) for m in RESUME_MODES):
            raise ParameterError(f"resume = {resume!r} must be True, False or 'auto'")
        self.out = Path(out)
        self.path = self.out / LOG_NAME
        self.config = config
        self.n_obj = n_obj
        self.entries: dict[bytes, Entry] = {}
        self.discarded = False
        self._fh: TextIO | None = None
        if self.out.exists() and not self.out.is_dir():
            raise ParameterError(f"out = {str(self.out)!r} exists and is not a directory")
        self._lock = RunLock(self.out, share=False).acquire()
        try:
            self._open(resume)
        except BaseException:
            self._lock.release()
            raise

    def _open(self, resume: bool | str) -> None:
        cfg_path = self.out / CONFIG_NAME
        exists = cfg_path.exists() or (self.path.exists() and self.path.stat().st_size > 0)
        if exists and resume is False:
            raise ParameterError(
                f"out = {str(self.out)!r} already holds a run ({CONFIG_NAME} or {LOG_NAME}); "
                "pass resume=True to continue it, or choose another directory"
            )
        if exists and resume == "auto" and self._differences(cfg_path):
            self._discard(cfg_path)
            exists = False
        if exists:
            self._check_config(cfg_path)
            self._load()
        else:
            write_json(cfg_path, self.config)
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115
        self._synced = time.monotonic()

    def _discard(self, cfg_path: Path) -> None:
        """Remove the old run's configuration and log (under the lock); the files a run
        writes at its end (results, plots) are replaced by the new run."""
        for p in (cfg_path, self.path):
            p.unlink(missing_ok=True)
        self.discarded = True

    def append(self, key: bytes, entry: Entry) -> None:
        """Write one evaluation as a JSON line, flushed (fsynced at most every
        :data:`FSYNC_INTERVAL` s)."""
        if self._fh is None:
            raise ValueError(f"{self.path}: the run log is closed")
        line = {
            "index": entry.index,
            "x": np.frombuffer(key, dtype=float).tolist(),
            "f": float(entry.f[0]) if self.n_obj == 1 else entry.f.tolist(),
            "status": entry.status,
            "error": entry.error,
            "wall_time": entry.wall_time,
        }
        self._fh.write(json.dumps(line, allow_nan=False) + "\n")
        self._fh.flush()  # in the OS's hands: survives a kill of this process
        now = time.monotonic()
        if now - self._synced >= FSYNC_INTERVAL:
            os.fsync(self._fh.fileno())
            self._synced = now

    def close(self) -> None:
        """Close the log and release the directory's lock."""
        try:
            if self._fh is not None:
                self._fh.flush()
                os.fsync(self._fh.fileno())
                self._fh.close()
                self._fh = None
        finally:
            self._lock.release()

    # ------------------------------------------------------------------ resume
    def _stored(self, cfg_path: Path) -> dict[str, Any]:
        try:
            stored = json.loads(cfg_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputFileError(
                f"{cfg_path}: missing; cannot check that the log belongs to this run"
            ) from None
        except (OSError, ValueError) as exc:
            raise InputFileError(f"{cfg_path}: unreadable ({exc})") from None
        if not isinstance(stored, dict):
            raise InputFileError(f"{cfg_path}: not a run configuration (a JSON object)")
        return stored

    def _differences(self, cfg_path: Path) -> list[str]:
        """What differs from the stored configuration (everything, if unreadable)."""
        try:
            stored = self._stored(cfg_path)
        except InputFileError as exc:
            return [str(exc)]
        return config_differences(stored, self.config)

    def _check_config(self, cfg_path: Path) -> None:
        diff = config_differences(self._stored(cfg_path), self.config)
        if diff:
            more = f" (and {len(diff) - 3} more differences)" if len(diff) > 3 else ""
            raise ParameterError(
                f"--resume: the run in {str(self.out)!r} was made with "
                f"{'; '.join(diff[:3])}{more}; resume with the same settings, or choose "
                "another directory"
            )

    def _load(self) -> None:
        """Reload the complete lines; cut a torn or damaged last line (from a kill)."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        good_end = pos = lineno = 0
        while pos < len(data):
            nl = data.find(b"\n", pos)
            lineno += 1
            if nl < 0:  # an unterminated last line: written when the run was killed
                break
            raw, pos = data[pos:nl], nl + 1
            if raw.strip():
                try:
                    rec = json.loads(raw)
                    key, entry = self._parse(rec)
                except (ValueError, KeyError, TypeError) as exc:
                    if pos >= len(data):  # a damaged last line: also from a kill
                        break
                    raise InputFileError(
                        f"{self.path}:{lineno}: malformed log line ({exc})"
                    ) from None
                if key in self.entries:
                    raise InputFileError(
                        f"{self.path}:{lineno}: x = {rec['x']} is logged twice; the log is corrupt"
                    )
                self.entries[key] = entry
            good_end = pos
        if good_end < len(data):
            with open(self.path, "r+b") as fh:
                fh.truncate(good_end)
                fh.flush()
                os.fsync(fh.fileno())

    def _parse(self, rec: dict[str, Any]) -> tuple[bytes, Entry]:
        x = np.asarray(rec["x"], dtype=float)
        f = np.asarray(rec["f"], dtype=float).reshape(-1)
        if x.ndim != 1 or f.size != self.n_obj:
            raise ValueError(f"expected {self.n_obj} objective value(s)")
        status = rec["status"]
        if status not in STATUSES:
            raise ValueError(f"unknown status {status!r}")
        index = rec["index"]
        if not isinstance(index, int) or index < 0:
            raise ValueError(f"bad index {index!r}")
        entry = Entry(f=f, status=status, error=str(rec.get("error", "")),
                      wall_time=float(rec.get("wall_time", 0.0)), index=index)
        return key_of(x), entry


def read_log(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The complete lines of ``<out>/evaluations.jsonl`` as dicts (for analysis and tests)."""
    path = Path(out) / LOG_NAME
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read the run log ({exc})") from None
    return [json.loads(line) for line in text.splitlines(keepends=True)
            if line.endswith("\n") and line.strip()]
