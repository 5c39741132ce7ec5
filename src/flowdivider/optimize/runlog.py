"""Exact-key cache and the run log: every evaluation once, on disk, resumable.

* :class:`Cache` holds each value under the exact parameter vector (the bytes of the
  float64 row), numbering distinct points ``0, 1, ...`` in the order they are first
  asked; so algorithms run side by side share their work, a point asked twice costs
  one evaluation, and an interrupted run and its resumption number points alike.
* :class:`RunLog` owns a run directory: ``config.json`` (the run's configuration,
  written atomically with :func:`flowdivider.files.write_json`) and
  ``evaluations.jsonl``, one JSON line per evaluation, appended as soon as it
  finishes (flushed and fsynced, so a killed run loses at most the evaluations in
  flight).  On resume it refuses a directory written with another configuration,
  reloads the complete lines and drops a torn last line left by a kill.

Log line keys: ``index`` (the point's number in asking order), ``x`` (list of floats,
exact: JSON floats round-trip), ``f`` (float, or a list for vector objectives; the
penalised value for a failure), ``status`` (one of :data:`STATUSES`), ``error``
(message, empty when ok), ``wall_time`` [s] (time spent in the objective).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from flowdivider.errors import InputFileError, ParameterError
from flowdivider.files import write_json

LOG_NAME = "evaluations.jsonl"
CONFIG_NAME = "config.json"
#: ``ok``; ``error`` (the objective raised or returned the wrong shape); ``nonfinite``
#: (NaN or infinity); ``infeasible`` (the objective raised
#: :class:`~flowdivider.optimize.evaluate.Infeasible`)
STATUSES = ("ok", "error", "nonfinite", "infeasible")

__all__ = ["CONFIG_NAME", "LOG_NAME", "STATUSES", "Cache", "Entry", "RunLog", "key_of",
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


class RunLog:
    """The run directory ``out``: ``config.json`` and the fsynced ``evaluations.jsonl``.

    Parameters
    ----------
    out : path
        Directory (created if needed).  Without ``resume`` it must not hold a run.
    config : dict
        JSON-ready description of the run, stored, and compared on resume.
    n_obj : int
        Objective values per point (checked on every reloaded line).
    resume : bool
        Reload the log (:attr:`entries`) after checking the stored configuration;
        without a run there, a new one starts.
    """

    def __init__(self, out: str | os.PathLike[str], config: dict[str, Any], n_obj: int,
                 resume: bool = False) -> None:
        self.out = Path(out)
        self.path = self.out / LOG_NAME
        self.config = config
        self.n_obj = n_obj
        self.entries: dict[bytes, Entry] = {}
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(
                f"out = {str(self.out)!r}: cannot create the directory ({exc})"
            ) from None
        cfg_path = self.out / CONFIG_NAME
        exists = cfg_path.exists() or (self.path.exists() and self.path.stat().st_size > 0)
        if exists and not resume:
            raise ParameterError(
                f"out = {str(self.out)!r} already holds a run ({CONFIG_NAME} or {LOG_NAME}); "
                "pass resume=True (--resume) to continue it, or choose another directory"
            )
        if exists:
            self._check_config(cfg_path)
            self._load()
        else:
            write_json(cfg_path, config)
        self._fh: TextIO | None = open(self.path, "a", encoding="utf-8")  # noqa: SIM115

    def append(self, key: bytes, entry: Entry) -> None:
        """Write one evaluation as a JSON line, flushed and fsynced."""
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
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    # ------------------------------------------------------------------ resume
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
