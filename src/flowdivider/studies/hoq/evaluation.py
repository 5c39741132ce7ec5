r"""Evaluating the objectives of the House of Quality at many parameter rows.

The objectives
--------------
:class:`ValveFunction` gives the valve's four: ``steady_state_error`` (``%E_ss``,
Eq. 8), ``dynamic_error`` (``|E_CUDY|``, Eq. 12) and ``pressure_loss`` (drop in the
more loaded branch) from the standard test, as in
:func:`flowdivider.studies.objectives.evaluate_design`.  ``stability`` is a demand
("D" in Table 1): more of it is worth nothing, so the meaningful quality is the
*margin* to instability.  It is measured by the least damping ratio of the
linearisation, ``zeta_min = min_k (-Re lambda_k / |lambda_k|)`` [-], which is 0 on the
stability boundary, is dimensionless and says how oscillatory the worst mode is (the
"signs of instability" the paper looks for).  The spectral abscissa ``max Re lambda``
is not used: it is set by the slowest real mode (a few 1/s for the Table 3 design),
not by the oscillatory spool mode that goes unstable.  Because ``zeta_min`` of a
lightly damped valve is small (0.043 for Table 3), its elasticities are large; the
default row-relative scoring makes that scale irrelevant.

:class:`PowerLaw` is a stand-in with known elasticities, for testing the methods.

Running them
------------
:func:`evaluate_many` maps an objective function over rows on a runner of
:mod:`flowdivider.optimize.runners` (the optimiser's: serial, local processes or
Dask), in chunks, with a throttled progress line on stderr.  A failing evaluation is
a result, ``(None, message)``, never an exception.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import SolverError
from flowdivider.studies.objectives import OBJECTIVE_NAMES

if TYPE_CHECKING:
    from flowdivider.optimize.runners import Runner

#: rows per task sent to a worker, at most (fewer when there are few rows)
MAX_CHUNK = 64


@dataclass(frozen=True)
class ValveFunction:
    """The valve's four objectives as a picklable ``values -> tuple`` (for the workers).

    ``values`` maps parameter names to SI values, applied to ``base`` with
    :meth:`ValveDesign.with_values` (so the design's validation applies: a refused
    variant raises :class:`ParameterError`).  Returns ``(%E_ss [%], |E_CUDY| [m^3],
    pressure loss [Pa], zeta_min [-])`` from
    :func:`flowdivider.studies.objectives.evaluate_design`; a failed evaluation raises
    :class:`SolverError` with its message.
    """

    base: ValveDesign = field(default_factory=ValveDesign)
    backend: str = "fast"

    def __call__(self, values: Mapping[str, float]) -> tuple[float, ...]:
        from flowdivider.studies.objectives import evaluate_design

        design = self.base.with_values(**values)
        ev = evaluate_design(design, backend=self.backend)
        if not ev.ok:
            raise SolverError(ev.message or "evaluation failed")
        return tuple(float(getattr(ev, n)) for n in OBJECTIVE_NAMES)


@dataclass(frozen=True)
class PowerLaw:
    r"""A stand-in objective with known elasticities: ``F_k = c_k prod_i x_i^{e_ki}``.

    The elasticity of ``F_k`` with respect to ``x_i`` is ``e_ki`` everywhere (for
    ``x_i > 0``), so OAT, Morris and Sobol can be checked against exact answers.

    Parameters
    ----------
    names : tuple of str
        Parameter names ``x_i``.
    exponents : tuple of tuples
        ``e_ki``, one row per objective.
    coefficients : tuple of float, optional
        ``c_k`` (default 1).
    """

    names: tuple[str, ...]
    exponents: tuple[tuple[float, ...], ...]
    coefficients: tuple[float, ...] | None = None

    def __call__(self, values: Mapping[str, float]) -> tuple[float, ...]:
        x = np.array([float(values[n]) for n in self.names])
        c = self.coefficients or (1.0,) * len(self.exponents)
        with np.errstate(invalid="ignore", divide="ignore"):  # NaN/inf are reported
            return tuple(float(ck * np.prod(x ** np.asarray(ek, float)))
                         for ck, ek in zip(c, self.exponents, strict=True))


# ----------------------------------------------------------------- mapping rows
def evaluate_one(func: Callable[[Mapping[str, float]], Any], values: dict[str, float],
                 n_obj: int) -> tuple[tuple[float, ...] | None, str]:
    """``func(values)`` -> (objective values, "") or (None, message); never raises.

    A failure is an exception, a result of another length than ``n_obj`` or a
    non-finite value.
    """
    try:
        raw = np.asarray(func(values), dtype=float).reshape(-1)
    except Exception as exc:  # noqa: BLE001 - a failed evaluation is a result
        return None, f"{type(exc).__name__}: {exc}"
    if raw.size != n_obj:
        return None, f"objective function returned {raw.size} values, expected {n_obj}"
    if not np.all(np.isfinite(raw)):
        return None, f"objective function returned non-finite values {raw.tolist()}"
    return tuple(float(v) for v in raw), ""


@dataclass(frozen=True)
class _Chunk:
    """``rows -> [evaluate_one(func, row, n_obj), ...]``, picklable for the workers."""

    func: Callable[[Mapping[str, float]], Any]
    n_obj: int

    def __call__(self, rows: list[dict[str, float]]) -> list:
        return [evaluate_one(self.func, r, self.n_obj) for r in rows]


class _Progress:
    """Throttled ``sensitivity: done/total evaluations`` lines on stderr."""

    def __init__(self, total: int, enabled: bool, interval: float = 5.0) -> None:
        self.total, self.enabled, self.interval = total, enabled, interval
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self.last = self.t0

    def add(self, results: list) -> None:
        self.done += len(results)
        self.failed += sum(1 for v, _ in results if v is None)
        now = time.monotonic()
        if self.enabled and (now - self.last >= self.interval or self.done == self.total):
            self.last = now
            print(f"sensitivity: {self.done}/{self.total} evaluations"
                  + (f", {self.failed} failed" if self.failed else "")
                  + f", elapsed {now - self.t0:.0f} s", file=sys.stderr, flush=True)


def evaluate_many(func: Callable[[Mapping[str, float]], Any],
                  rows: Sequence[Mapping[str, float]], n_obj: int, *,
                  workers: int | None = None, progress: bool = False,
                  runner: Runner | None = None) -> list:
    """Evaluate ``func`` at each row; ``[(values or None, message), ...]`` in row order.

    Parameters
    ----------
    func : callable
        ``func(values) -> n_obj floats``, ``values`` a dict ``name -> value``;
        picklable when it runs in other processes.
    rows : sequence of mappings
        The parameter values of each evaluation.
    n_obj : int
        Number of objective values ``func`` returns.
    workers : int, optional
        Without ``runner``: 1 runs in this process, ``> 1`` on a local process pool
        (:func:`flowdivider.optimize.runners.make_runner`), ``None`` on
        ``os.cpu_count()`` processes.
    progress : bool
        Throttled progress lines on stderr.
    runner : Runner, optional
        Runs the evaluations (left open); replaces ``workers``.

    Returns
    -------
    list of ``(tuple of floats, "")`` or ``(None, message)``, one per row.  A failing
    evaluation (exception, wrong length, non-finite value) gives ``(None, message)``;
    so does every row not yet answered when a worker dies or ``func`` cannot be sent.
    """
    from flowdivider.optimize.checks import as_workers
    from flowdivider.optimize.runners import SerialRunner, make_runner

    rows = [dict(r) for r in rows]
    if runner is None:
        w = as_workers(workers)
        if w > 1 and len(rows) > 1:
            with make_runner(w) as own:
                return evaluate_many(func, rows, n_obj, progress=progress, runner=own)
    prog = _Progress(len(rows), progress)
    if runner is None or isinstance(runner, SerialRunner) or len(rows) <= 1:
        out = []
        for r in rows:
            res = evaluate_one(func, r, n_obj)
            out.append(res)
            prog.add([res])
        return out
    return _on_runner(runner, _Chunk(func, n_obj), rows, prog)


def _on_runner(runner: Runner, chunk: _Chunk, rows: list[dict[str, float]],
               prog: _Progress) -> list:
    """The rows in chunks (about four per worker, at most :data:`MAX_CHUNK` rows)."""
    size = max(1, min(MAX_CHUNK, len(rows) // (4 * runner.workers)))
    starts = range(0, len(rows), size)
    results: list = [None] * len(rows)
    try:
        for k, part in runner.imap(chunk, [rows[i:i + size] for i in starts]):
            results[starts[k]:starts[k] + len(part)] = part
            prog.add(part)
    except Exception as exc:  # noqa: BLE001 - dead worker, unpicklable func
        lost = (None, f"{type(exc).__name__}: {exc}")
        missing = [i for i, r in enumerate(results) if r is None]
        for i in missing:
            results[i] = lost
        prog.add([lost] * len(missing))
    return results


__all__ = ["MAX_CHUNK", "PowerLaw", "ValveFunction", "evaluate_many", "evaluate_one"]
