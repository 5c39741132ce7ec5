"""Measured (or exported simulated) step responses: CSV input and repeatability.

CSV form (``docs``/interface): a header row naming the columns ``t`` [s], ``QL1``,
``QL2`` and optionally ``Qs`` (flows in the unit given to :func:`read_response_csv`,
m^3/s by default), then one row per sample, time strictly increasing.  Column names
are matched case-insensitively, other columns are ignored, blank lines and lines
starting with ``#`` are skipped.

:func:`repeatability` superimposes several recordings on a common time grid and gives
the pointwise mean and standard deviation (paper Sec. 5, Figs. 11-12), and, with a
step time, the metrics of each recording (Eqs. 7-14) with their mean and spread.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flowdivider.analysis.metrics import (
    METRIC_KEYS,
    SS_WINDOW_FRACTION,
    SS_WINDOW_MAX,
    StepMetrics,
    step_metrics,
)
from flowdivider.errors import InputFileError, ParameterError
from flowdivider.units import flow_factor
from flowdivider.validate import finite_array

REQUIRED_COLUMNS = ("t", "QL1", "QL2")
OPTIONAL_COLUMNS = ("Qs", "v")
MIN_ROWS = 3
#: samples the steady-state window at the end of a record must hold for its steadiness
#: (the band check and the drift's straight-line fit) to be judged at all
MIN_WINDOW_SAMPLES = 3


@dataclass(frozen=True)
class Recording:
    """One recorded step response, SI units.

    Attributes
    ----------
    t : ndarray
        Sample times [s], strictly increasing.
    QL1, QL2 : ndarray
        Load flows [m^3/s].
    Qs : ndarray
        Source flow [m^3/s]: the ``Qs`` column, or ``QL1 + QL2`` if there was none.
    source : str
        Where the data came from (the file path).
    qs_measured : bool
        True if ``Qs`` was a column of the file.
    v : ndarray or None
        Spool speed [m/s] when the file has a ``v`` column (a simulated record,
        ``simulate --out``): the steady check then also asks the spool to be at rest.
    """

    t: np.ndarray
    QL1: np.ndarray
    QL2: np.ndarray
    Qs: np.ndarray
    source: str = ""
    qs_measured: bool = True
    v: np.ndarray | None = None

    def metrics(self, step_time: float, **kwargs) -> StepMetrics:
        """:func:`flowdivider.analysis.metrics.step_metrics` of this recording.

        The recorded ``Qs`` is used unless ``qs`` is passed; keyword arguments go to
        :func:`~flowdivider.analysis.metrics.step_metrics`.

        Refused with :class:`ParameterError` naming :attr:`source` (besides
        :func:`~flowdivider.analysis.metrics.step_metrics`'s own rules): a record whose
        steady-state window holds fewer than :data:`MIN_WINDOW_SAMPLES` samples (too
        few after the step to judge steadiness, e.g. one lone sample long after it),
        and values so large that the metrics' sums and integrals overflow.
        """
        kwargs.setdefault("qs", self.Qs if self.qs_measured else None)
        self._check_sampling(step_time, kwargs.get("ss_window"))
        return step_metrics(self.t, self.QL1, self.QL2, step_time, **kwargs)

    def _check_sampling(self, step_time, ss_window) -> None:
        """Enough samples after the step, in the steady-state window, to judge it."""
        t = self.t
        try:
            step, t_end = float(step_time), float(t[-1])
            win = (min(SS_WINDOW_FRACTION * (t_end - step), SS_WINDOW_MAX)
                   if ss_window is None else float(ss_window))
        except (TypeError, ValueError):
            return  # step_metrics names the bad option
        if not (math.isfinite(step) and t[0] <= step < t_end and 0 < win <= t_end - step):
            return  # out of range: step_metrics's message
        n_win = int(np.count_nonzero(t >= t_end - win))
        if n_win < MIN_WINDOW_SAMPLES:
            n_post = int(np.count_nonzero(t > step))
            raise ParameterError(
                f"{self.source}: too few samples after the step to judge steadiness: "
                f"the steady-state window [{t_end - win:g}, {t_end:g}] s holds {n_win} "
                f"sample{'s' if n_win != 1 else ''} (at least {MIN_WINDOW_SAMPLES} are "
                f"needed) and {n_post} sample{' follows' if n_post == 1 else 's follow'} the step "
                f"at {step:g} s; give a record sampled through its end")


def _overflow_message(source: str, what: str, *arrays: np.ndarray) -> str:
    """The one line for values too large for float64 arithmetic."""
    big = max(float(np.max(np.abs(a))) for a in arrays)
    return (f"{source}: values too large: {what} overflow float64 arithmetic (largest "
            f"|flow| {big:g} m^3/s); every flow must be small enough that sums and "
            "integrals of flows stay finite (check the values and the flow unit)")


def _fail(path: str, msg: str) -> InputFileError:
    return InputFileError(f"{path}: {msg}")


def read_response_csv(path, unit: str = "m3/s") -> Recording:
    """Read a step response from a CSV file with columns ``t``, ``QL1``, ``QL2`` [, ``Qs``].

    Parameters
    ----------
    path : str or Path
        The CSV file.
    unit : str
        Unit of the flow columns, a key of :data:`flowdivider.units.FLOW_UNITS`
        (``"m3/s"``, ``"L/min"``, ``"L/s"``, ``"cm3/s"``, ``"gpm"``, case-insensitive);
        time is always in seconds.

    Returns
    -------
    Recording
        In SI units.

    Raises
    ------
    InputFileError
        Missing or unreadable file, no header, a missing or duplicated column, a row
        with too few fields, a non-numeric or non-finite value, time not strictly
        increasing, or fewer than 3 data rows; the message names the file, the line
        and the data row.
    ParameterError
        Unknown ``unit``.
    """
    factor = flow_factor(unit)
    name = str(path)
    lines = _data_lines(_read_text(Path(path), name), name)
    rows = list(csv.reader([ln for _, ln in lines]))
    header = [h.strip() for h in rows[0]]
    idx = _column_index(header, lines[0][0], name)
    data = _parse_rows(rows[1:], [lineno for lineno, _ in lines[1:]], header, idx, name)
    nrows = len(rows) - 1
    if nrows < MIN_ROWS:
        raise _fail(name, f"has {nrows} data row{'s' if nrows != 1 else ''}; at least "
                          f"{MIN_ROWS} are needed")
    t = np.array(data["t"])
    has_qs = "Qs" in data
    with np.errstate(over="raise"):
        try:
            q1 = np.array(data["QL1"]) * factor
            q2 = np.array(data["QL2"]) * factor
            qs = np.array(data["Qs"]) * factor if has_qs else q1 + q2
        except FloatingPointError:
            cols = [np.array(data[c]) for c in ("QL1", "QL2", "Qs") if c in data]
            what = "the flows in m^3/s" if factor != 1.0 else "QL1 + QL2"
            raise InputFileError(_overflow_message(name, what, *cols)) from None
    v = np.array(data["v"]) if "v" in data else None
    return Recording(t=t, QL1=q1, QL2=q2, Qs=qs, source=name, qs_measured=has_qs, v=v)


def _read_text(p: Path, name: str) -> str:
    """The file's text (a UTF-8 byte-order mark dropped), or an error naming it.

    Only a regular file is read (a FIFO or device such as ``/dev/zero`` is refused
    without reading), at most :func:`flowdivider.files.max_input_bytes` long (64 MiB by
    default; the environment variable ``FLOWDIVIDER_MAX_INPUT_BYTES`` raises it); a
    byte that is not UTF-8 is named with its line (:func:`flowdivider.files.read_text`).
    """
    from flowdivider.files import read_text

    try:
        return read_text(p, "CSV file")
    except InputFileError as e:
        msg = str(e).removeprefix(f"CSV file {name!r}").lstrip(": ")
        raise _fail(name, msg) from None


def _data_lines(text: str, name: str) -> list[tuple[int, str]]:
    """``(line number, line)`` of the non-blank, non-comment lines; the first is the header."""
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise _fail(name, "is empty; expected a header row with columns t, QL1, QL2 [, Qs]")
    return lines


def _column_index(header: list[str], header_line: int, name: str) -> dict[str, int]:
    """Column name -> field index, matched case-insensitively; each at most once."""
    lower = [h.lower() for h in header]
    idx: dict[str, int] = {}
    for col in REQUIRED_COLUMNS + OPTIONAL_COLUMNS:
        hits = [j for j, h in enumerate(lower) if h == col.lower()]
        if len(hits) > 1:
            raise _fail(name, f"line {header_line}: column {col!r} appears {len(hits)} times "
                              "in the header")
        if hits:
            idx[col] = hits[0]
        elif col in REQUIRED_COLUMNS:
            found = ", ".join(header) if any(header) else "none"
            raise _fail(name, f"line {header_line}: missing column {col!r} in the header "
                              f"(found: {found}; required: t, QL1, QL2, optional Qs)")
    return idx


def _parse_rows(rows: list[list[str]], linenos: list[int], header: list[str],
                idx: dict[str, int], name: str) -> dict[str, list[float]]:
    """The columns of ``idx`` as finite floats, time strictly increasing."""
    data: dict[str, list[float]] = {c: [] for c in idx}
    need = max(idx.values()) + 1
    for r, (row, lineno) in enumerate(zip(rows, linenos, strict=True), start=1):
        where = f"line {lineno} (data row {r})"
        if len(row) < need:
            raise _fail(name, f"{where}: {len(row)} fields, but column "
                              f"{header[need - 1]!r} is field {need} of the header")
        for c, j in idx.items():
            data[c].append(_number(row[j].strip(), c, where, name))
        tt = data["t"]
        if r > 1 and not tt[-1] > tt[-2]:
            raise _fail(name, f"{where}: t = {tt[-1]:g} s is not greater than the previous "
                              f"t = {tt[-2]:g} s; time must be strictly increasing")
    return data


def _number(s: str, column: str, where: str, name: str) -> float:
    """One field as a finite float, or an error naming the file, line and column."""
    try:
        v = float(s)
    except ValueError:
        raise _fail(name, f"{where}: {column} = {s!r} is not a number") from None
    if not math.isfinite(v):
        raise _fail(name, f"{where}: {column} = {s!r} is not finite; every value must "
                          "be a finite number")
    return v


@dataclass(frozen=True)
class Repeatability:
    """Several recordings on a common time grid (paper Figs. 11-12), SI units.

    Attributes
    ----------
    t : ndarray
        Common time grid [s] (clock of the first recording), over the interval all
        recordings cover after alignment.
    QL1, QL2 : ndarray
        Each recording interpolated linearly on ``t``, shape ``(recordings, len(t))``
        [m^3/s].
    QL1_mean, QL2_mean : ndarray
        Pointwise mean [m^3/s].
    QL1_std, QL2_std : ndarray
        Pointwise sample standard deviation (``ddof=1``) [m^3/s] (Fig. 12).
    sources : tuple of str
    offsets : ndarray
        Time shift subtracted from each recording to align the steps [s].
    step_time : float or None
        The (aligned) step time on the grid's clock [s].
    metrics : tuple of StepMetrics
        Metrics of each recording (empty without a step time).
    metrics_mean, metrics_std : dict
        Mean and sample standard deviation (``ddof=1``) of each metric key of
        :data:`flowdivider.analysis.metrics.METRIC_KEYS` over the recordings (empty without a
        step time).
    """

    t: np.ndarray
    QL1: np.ndarray
    QL2: np.ndarray
    QL1_mean: np.ndarray
    QL1_std: np.ndarray
    QL2_mean: np.ndarray
    QL2_std: np.ndarray
    sources: tuple[str, ...]
    offsets: np.ndarray
    step_time: float | None = None
    metrics: tuple[StepMetrics, ...] = ()
    metrics_mean: dict = field(default_factory=dict)
    metrics_std: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Scalars for reports: the grid span and the largest pointwise spread."""
        i1, i2 = int(np.argmax(self.QL1_std)), int(np.argmax(self.QL2_std))
        return {
            "recordings": len(self.sources),
            "t_start": float(self.t[0]),
            "t_end": float(self.t[-1]),
            "max_std_QL1": float(self.QL1_std[i1]),
            "t_max_std_QL1": float(self.t[i1]),
            "max_std_QL2": float(self.QL2_std[i2]),
            "t_max_std_QL2": float(self.t[i2]),
        }


def repeatability(recordings: Sequence[Recording], n: int = 1000, step_time=None,
                  **metric_kwargs) -> Repeatability:
    """Superimpose recordings: pointwise mean and standard deviation (Figs. 11-12).

    Each recording is interpolated linearly onto ``n`` equally spaced times over the
    interval that every recording covers.  With one step time per recording, the
    recordings are first shifted so that their steps coincide with the first one's.
    The standard deviation is the sample one, ``ddof = 1`` (the paper's three tests).

    Parameters
    ----------
    recordings : sequence of Recording
        At least 2.
    n : int
        Number of grid points, >= 3.
    step_time : float, sequence of float, or None
        Step time [s] (one for all, or one per recording in its own clock).  If given,
        the metrics of every recording are computed too.
    **metric_kwargs
        Passed to :meth:`Recording.metrics` (``t_cum``, ``phi_frac``, ``flow_ratio``,
        ``band``, ...).

    Raises
    ------
    ParameterError
        Fewer than 2 recordings, bad ``n`` or ``step_time``, or recordings that share
        no time interval.
    """
    recs = list(recordings)
    if len(recs) < 2:
        raise ParameterError(f"repeatability needs at least 2 recordings, got {len(recs)}")
    for i, r in enumerate(recs):
        if not isinstance(r, Recording):
            raise ParameterError(f"recordings[{i}] is a {type(r).__name__}, not a Recording")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise ParameterError(f"n = {n!r} must be a whole number >= 3")
    if step_time is None:
        steps = None
        offsets = np.zeros(len(recs))
    else:
        if np.ndim(step_time) == 0:
            steps = np.full(len(recs), float(step_time))
        else:
            steps = finite_array("step_time", step_time)
            if steps.size != len(recs):
                raise ParameterError(f"step_time has {steps.size} values for {len(recs)} "
                                     "recordings; give one, or one per recording")
        offsets = steps - steps[0]
    lo = max(float(r.t[0]) - o for r, o in zip(recs, offsets, strict=True))
    hi = min(float(r.t[-1]) - o for r, o in zip(recs, offsets, strict=True))
    if not hi > lo:
        raise ParameterError("the recordings share no common time interval "
                             f"(latest start {lo:g} s, earliest end {hi:g} s after alignment)")
    t = np.linspace(lo, hi, int(n))
    q1 = np.array([np.interp(t + o, r.t, r.QL1) for r, o in zip(recs, offsets, strict=True)])
    q2 = np.array([np.interp(t + o, r.t, r.QL2) for r, o in zip(recs, offsets, strict=True)])
    mets: tuple[StepMetrics, ...] = ()
    mmean: dict = {}
    mstd: dict = {}
    if steps is not None:
        mets = tuple(r.metrics(float(s), **metric_kwargs)
                     for r, s in zip(recs, steps, strict=True))
        for k in METRIC_KEYS:
            vals = np.array([getattr(m, k) for m in mets])
            mmean[k] = float(np.mean(vals))
            mstd[k] = float(np.std(vals, ddof=1))
    return Repeatability(
        t=t, QL1=q1, QL2=q2, QL1_mean=q1.mean(axis=0), QL1_std=q1.std(axis=0, ddof=1),
        QL2_mean=q2.mean(axis=0), QL2_std=q2.std(axis=0, ddof=1),
        sources=tuple(r.source for r in recs), offsets=offsets,
        step_time=None if steps is None else float(steps[0]),
        metrics=mets, metrics_mean=mmean, metrics_std=mstd,
    )


__all__ = ["Recording", "Repeatability", "read_response_csv", "repeatability"]
