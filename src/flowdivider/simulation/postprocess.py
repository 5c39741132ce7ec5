"""From state histories to results: one post-processing path for one run or many.

:func:`summaries` turns the state histories of runs on one output grid (rows of
``(n_runs, n_t, ...)`` arrays) into their summaries: settled values before the
disturbance and at the end, the paper's metrics (by the vectorised
:func:`~flowdivider.analysis.metrics.step_metrics_batch`) and the oscillation check.
:func:`finish` (one run, used by ``simulate``) is that with one row, and
``simulate_batch`` calls it on whole chunks; both therefore give the same numbers.
A run with load cylinders (the ``sync`` scenario) adds their position error
(:mod:`flowdivider.analysis.sync`): ``metrics["sync_error_max"]``,
``metrics["sync_error_end"]`` [m] and the travels at the end of the record,
``final["y1"]``, ``final["y2"]`` [m] (the last sample, not a window mean: a moving
cylinder never settles).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields

import numpy as np

from flowdivider import model as m
from flowdivider.scenarios.scenario import Prepared
from flowdivider.simulation.result import LazyOutputs, SimulationResult

#: smallest oscillation of Q_L1 - Q_L2 that counts, as a fraction of Q_s [-]: 0.1 %, a
#: fifth of the settling band (+-0.5 %) and about a good flow meter's resolution
OSCILLATION_FLOOR = 1e-3

#: states averaged into ``initial``/``final`` (besides the load flows and ``Qs``)
_SETTLED_STATES = {"PL1": m.S_PL1, "PL2": m.S_PL2, "Ps": m.S_PS, "Pa1": m.S_PA1,
                   "Pa2": m.S_PA2, "x": m.S_X}
#: the state columns the summary core averages (``_summary_core.STATE_COLUMNS``)
_STATE_COLUMNS = list(_SETTLED_STATES.values())


def series(prep: Prepared, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inputs ``U`` and algebraic outputs ``out`` along a state history (compiled)."""
    from flowdivider.simulation._outputs import inputs_at, outputs_series_nb

    U = inputs_at(prep.segs, prep.signals, prep.t_out)
    return U, outputs_series_nb(Y, prep.p, U)


def load_flows(prep: Prepared, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inputs, and the leading columns of the outputs array up to the load flows, in
    which only the load-flow columns are filled: :func:`load_flows_rows` of one run.

    :func:`summaries` reads no other output, so a batch that keeps no time series
    computes (and stacks) only these.
    """
    UU, OUT = load_flows_rows([prep], [Y])
    return UU[0], OUT[0]


def load_flows_rows(preps: Sequence[Prepared], Ys: Sequence[np.ndarray]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`load_flows` of runs on one output grid at once: ``UU (m, n, N_INPUTS)``
    and ``OUT (m, n, k)``, one array each, so that the rows a batch later stacks are
    views of one buffer (:func:`~flowdivider.simulation.run.stack_rows` copies
    nothing).  ``Q_L = Cd A_L f(P_L - P_c) + A_c dy/dt`` (paper Eq. 2 and a cylinder's
    swept flow: :func:`flowdivider.model.load_flows_at`, the model's load law), with
    each run's own parameters (compiled).
    """
    from flowdivider.simulation._outputs import inputs_at, load_flows_nb
    from flowdivider.simulation.run import stack_rows

    n = Ys[0].shape[0]
    UU = np.empty((len(preps), n, m.N_INPUTS))
    for j, prep in enumerate(preps):
        UU[j] = inputs_at(prep.segs, prep.signals, prep.t_out, shared=True)
    Y = stack_rows(Ys)
    if not Y.flags.c_contiguous:
        Y = np.ascontiguousarray(Y)
    if Y.flags.writeable:  # one argument type for the compiled loop: read-only C
        Y = Y.view()
        Y.flags.writeable = False
    P = np.array([prep.p for prep in preps], dtype=float)
    OUT = np.zeros((len(preps), n, max(m.O_QL1, m.O_QL2) + 1))
    load_flows_nb(Y, P, UU, OUT)
    return UU, OUT


def settled_windows(t: np.ndarray, step_time: float) -> tuple[slice, slice]:
    """The samples of the settled windows (``t`` is sorted, so each is a slice): before
    the disturbance (the last 20 % of the time before it, or all of it if that holds no
    sample) and at the end (the last 10 % of the post-disturbance record, at least two
    samples)."""
    i0, i1 = np.searchsorted(t, (0.8 * step_time, step_time), side="left")
    pre = slice(int(i0), int(i1))  # 0.8 step_time <= t < step_time
    if i1 <= i0:
        pre = slice(0, int(np.searchsorted(t, step_time, side="right")))  # t <= step_time
    end = t[-1] - max(0.1 * (t[-1] - step_time), 2 * (t[1] - t[0]))
    return pre, slice(int(np.searchsorted(t, end, side="left")), t.size)


def _check_shapes(m_runs: int, n: int, Y: np.ndarray, OUT: np.ndarray, UU: np.ndarray,
                  states: bool) -> None:
    """Refuse histories that do not fit the runs and their grid: the compiled summary
    core reads them without bounds checks (``states``: the averaged states are read
    too, else the spool speed only)."""
    from flowdivider.errors import ParameterError

    c = _CORE_COLUMNS  # the widths from the very columns the core reads
    y_width = int(max(c[3:]) if states else c[3]) + 1
    for name, a, width in (("Y", Y, y_width), ("OUT", OUT, int(max(c[0], c[1])) + 1),
                           ("UU", UU, int(c[2]) + 1)):
        if np.ndim(a) != 3 or a.shape[:2] != (m_runs, n) or a.shape[2] < width:
            raise ParameterError(f"{name} has shape {np.shape(a)}; ({m_runs}, {n}, >= "
                                 f"{width}) is needed for {m_runs} runs on a grid of {n} "
                                 "samples")


#: the history columns the summary core reads (``_summary_core.summary_core``'s
#: ``cols``): the load flows in the outputs, Q_s in the inputs, the spool speed and the
#: averaged states in the states
_CORE_COLUMNS = np.array([m.O_QL1, m.O_QL2, m.U_QS, m.S_V, *_STATE_COLUMNS], dtype=np.int64)
#: :func:`summary_widths` without cylinders and with them (their positions read too)
_WIDTHS = (int(max(_CORE_COLUMNS[3:])) + 1, int(max(_CORE_COLUMNS[:2])) + 1,
           int(_CORE_COLUMNS[2]) + 1)
_WIDTHS_SYNC = (max(_WIDTHS[0], m.S_Y1 + 1, m.S_Y2 + 1), *_WIDTHS[1:])


def summary_widths(preps: Sequence[Prepared]) -> tuple[int, int, int]:
    """How many leading columns of the states, outputs and inputs :func:`summaries`
    reads (``(Y, OUT, UU)``): the summary core's columns, and the cylinder positions
    for runs with cylinders (:func:`_add_sync`)."""
    from flowdivider.analysis.sync import has_cylinders

    if any(has_cylinders(p.p) for p in preps):
        return _WIDTHS_SYNC
    return _WIDTHS


class Rows:
    """The compiled summary numbers of runs on one grid: the
    :mod:`~flowdivider.simulation._summary_core` result ``res`` (m, N_COLUMNS), the
    desired shares ``s1``, ``s2`` (m,), the windows, and whether the states were
    averaged (``states``: a verdict's rows have none).  The load flows and source flow
    as C rows ``Q1``, ``Q2``, ``QS`` (m, n) are copied out of the histories only when
    read (the metrics and the oscillation detector read them; a verdict does not)."""

    __slots__ = ("_OUT", "_UU", "_q", "res", "s1", "s2", "fw", "t_after", "states")

    def __init__(self, preps: Sequence[Prepared], Y: np.ndarray, OUT: np.ndarray,
                 UU: np.ndarray, states: bool = True) -> None:
        from flowdivider.analysis.metrics import _plain
        from flowdivider.simulation._summary_core import N_COLUMNS, readonly_c, summary_core
        from flowdivider.simulation.steadiness import final_window
        from flowdivider.steady import desired_shares

        p0 = preps[0]
        t, ts = p0.t_out, p0.step_time
        _check_shapes(len(preps), t.size, Y, OUT, UU, states)
        self.states = bool(states)
        keys = {(p.phi_frac_desired, p.cda_ratio) for p in preps}
        share = {k: desired_shares(*k) for k in keys}
        shares = np.array([share[(p.phi_frac_desired, p.cda_ratio)] for p in preps])
        self.s1, self.s2 = shares[:, 0].copy(), shares[:, 1].copy()
        pre, end = settled_windows(t, ts)
        self.fw = final_window(t, ts)
        self.t_after = ts + 0.5 * (t[-1] - ts)
        tail0, k_step = np.searchsorted(t, (self.t_after, ts), side="left")
        windows = np.array([pre.start, pre.stop, end.start, self.fw.start, tail0, k_step],
                           dtype=np.int64)
        self._OUT, self._UU, self._q = readonly_c(OUT), readonly_c(UU), None
        self.res = np.empty((len(preps), N_COLUMNS))
        summary_core(_plain(t), self._OUT, self._UU, readonly_c(Y), _CORE_COLUMNS, self.s1,
                     self.s2, windows, float(t[-1] - ts), self.states, self.res)

    def _flows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._q is None:
            self._q = (np.ascontiguousarray(self._OUT[:, :, m.O_QL1]),
                       np.ascontiguousarray(self._OUT[:, :, m.O_QL2]),
                       np.ascontiguousarray(self._UU[:, :, m.U_QS]))
        return self._q

    @property
    def Q1(self) -> np.ndarray:
        return self._flows()[0]

    @property
    def Q2(self) -> np.ndarray:
        return self._flows()[1]

    @property
    def QS(self) -> np.ndarray:
        return self._flows()[2]


def _settled_rows(rows: Rows, which: str) -> list[dict]:
    """Mean of the main quantities of every run over a settled window (``which``:
    ``"pre"`` or ``"end"``), with the flow ratio and the pressure loss
    (``Ps - max(PL1, PL2)``, :func:`~flowdivider.analysis.metrics.pressure_loss`)."""
    from flowdivider.simulation._summary_core import MEANS

    c0 = 0 if which == "pre" else len(MEANS)
    out = []
    for vals in rows.res[:, c0:c0 + len(MEANS)].tolist():
        d = dict(zip(MEANS, vals, strict=True))
        d["flow_ratio"] = d["QL1"] / d["QL2"] if d["QL2"] != 0 else math.inf
        d["pressure_loss"] = d["Ps"] - max(d["PL1"], d["PL2"])
        out.append(d)
    return out


def oscillation(t: np.ndarray, e: np.ndarray, t_after: float, floor: float) -> dict:
    """The oscillation check of the error ``e`` after ``t_after`` (a dict of
    :func:`~flowdivider.analysis.stability.detect_oscillation`'s result).

    Two tails are decided without the detector: one whose whole peak-to-peak is
    within the floor is settled (the detector would say the same: its detrended
    amplitude cannot exceed the raw one by more than the trend, which is inside that
    peak-to-peak too), and a monotone one cannot oscillate.
    """
    from flowdivider.analysis.stability import detect_oscillation

    tail = e[t >= t_after]
    if tail.size and float(np.ptp(tail)) <= floor:
        return {"oscillating": False, "amplitude": 0.5 * float(np.ptp(tail)),
                "floor": floor, "reason": "settled: the whole tail is inside the floor"}
    d = np.diff(tail)
    if d.size and (np.all(d >= 0.0) or np.all(d <= 0.0)):
        return {"oscillating": False, "amplitude": 0.0, "floor": floor,
                "reason": "no oscillation: the tail is monotone (a trend or a recovery)"}
    r = detect_oscillation(t, e, t_after=t_after, atol=floor)
    return {f.name: getattr(r, f.name) for f in fields(r)}


def _oscillation_row(rows: Rows, r: int, t: np.ndarray, after: np.ndarray,
                     floor: float) -> dict:
    """:func:`oscillation` of run ``r``, its two shortcuts read off the compiled rows
    (the detector runs only when neither decides)."""
    from flowdivider.simulation._summary_core import C_MONO, C_PTP

    ptp, mono = rows.res[r, C_PTP], rows.res[r, C_MONO]
    if ptp <= floor:
        return {"oscillating": False, "amplitude": 0.5 * float(ptp), "floor": floor,
                "reason": "settled: the whole tail is inside the floor"}
    if mono:
        return {"oscillating": False, "amplitude": 0.0, "floor": floor,
                "reason": "no oscillation: the tail is monotone (a trend or a recovery)"}
    e = rows.Q1[r, after] - rows.Q2[r, after]
    return oscillation(t[after], e, rows.t_after, floor)


def _metric_rows(preps: Sequence[Prepared], rows: Rows, final: list[dict]) -> list[dict]:
    """The paper's metrics (Eqs. 7-14) of every run, with ``steady`` and the pressure loss
    (:func:`~flowdivider.analysis.metrics.metrics_rows`: the records are known good)."""
    from flowdivider.analysis.metrics import _plain, metrics_rows

    p0 = preps[0]
    t = _plain(p0.t_out)
    out = []
    for sm, fin in zip(metrics_rows(t, rows.Q1, rows.Q2, rows.QS, rows.s1, rows.s2,
                                    p0.step_time), final, strict=True):
        d = sm.to_dict()
        d["steady"] = bool(sm.steady)
        d["pressure_loss"] = fin["pressure_loss"]
        out.append(d)
    return out


def _check_rows(preps: Sequence[Prepared], rows: Rows, OUT: np.ndarray, UU: np.ndarray,
                with_metrics: bool) -> None:
    """Refuse runs whose summary cannot be formed: a non-finite sample, a source flow
    not positive after the step, a record too short for the metrics' ``t_cum``.  With
    metrics, :func:`~flowdivider.analysis.metrics.step_metrics_batch` (which checks
    everything) gives its message."""
    from flowdivider.analysis.metrics import T_CUM, step_metrics_batch
    from flowdivider.errors import ParameterError
    from flowdivider.simulation._summary_core import C_FINITE, C_QSMIN

    p0 = preps[0]
    t, ts = p0.t_out, p0.step_time
    good = rows.res[:, C_FINITE].all()
    if with_metrics:
        good = good and rows.res[:, C_QSMIN].min() > 0 and t.size >= 3 \
            and t[0] <= ts <= t[-1] - T_CUM
    if good:
        return
    if with_metrics:
        step_metrics_batch(t, OUT[:, :, m.O_QL1], OUT[:, :, m.O_QL2], ts,
                           qs=UU[:, :, m.U_QS], phi_frac=[p.phi_frac_desired for p in preps],
                           cda_ratio=[p.cda_ratio for p in preps], require_steady=False)
    r = int(np.flatnonzero(rows.res[:, C_FINITE] == 0)[0])
    which = f" of run {r}" if len(preps) > 1 else ""
    raise ParameterError(f"the outputs{which} are not finite: no summary can be formed")


def _steadiness(preps: Sequence[Prepared], rows: Rows) -> list:
    """The steady check (:func:`~flowdivider.simulation.steadiness.verdict_rows`: spool
    at rest, no drift of the Eq. 8 error) of runs on one grid, from the compiled rows."""
    from flowdivider.simulation._summary_core import C_DRIFT, C_SE, C_VMAX
    from flowdivider.simulation.steadiness import verdict_rows

    t, ts = preps[0].t_out, preps[0].step_time
    return verdict_rows(rows.res[:, C_DRIFT], rows.res[:, C_SE], rows.res[:, C_VMAX],
                        (float(t[rows.fw.start]), float(t[-1])), float(t[-1] - ts))


def steadiness_rows(preps: Sequence[Prepared], Y: np.ndarray, OUT: np.ndarray,
                    UU: np.ndarray) -> list:
    """The steady check (:class:`~flowdivider.simulation.steadiness.Steadiness`) of runs
    on one grid; only the load flows of ``OUT``, the source flow and the spool speed are
    read."""
    return _steadiness(preps, Rows(preps, Y, OUT, UU, states=False))


def verdicts(preps: Sequence[Prepared], Y: np.ndarray, OUT: np.ndarray, UU: np.ndarray,
             rows: Rows | None = None) -> list[tuple[bool, bool]]:
    """``(steady, stable)`` of runs on one grid, cheaply (no metrics): the steady check
    and, only for runs that are not steady, the oscillation check of :func:`summaries`.
    The continuation of records (:func:`~flowdivider.simulation.run.until_steady`)
    decides on these; a run with a non-finite sample is neither (it is not continued,
    and its summary says why).  ``rows``: the runs' :class:`Rows`, if already made."""
    from flowdivider.simulation._summary_core import C_FINITE

    if rows is None:  # Y may hold its leading columns only: no state means
        rows = Rows(preps, Y, OUT, UU, states=False)
    t, ts = preps[0].t_out, preps[0].step_time
    after = t > ts
    out = []
    for r, (st, p) in enumerate(zip(_steadiness(preps, rows), preps, strict=True)):
        if not rows.res[r, C_FINITE]:
            out.append((False, False))
        elif st.steady:
            out.append((True, True))
        else:
            osc = _oscillation_row(rows, r, t, after, OSCILLATION_FLOOR * p.qs)
            out.append((False, not osc["oscillating"]))
    return out


def _steadiness_rows(preps: Sequence[Prepared], rows: Rows, metrics: list[dict]
                     ) -> list[dict]:
    """:func:`_steadiness` as dicts; with metrics, ``metrics["steady"]`` becomes the
    check and the metrics' own settling-band test together (a record is steady only if
    both say so)."""
    out = []
    for st, mt in zip(_steadiness(preps, rows), metrics, strict=True):
        d = st.to_dict()
        if mt and not mt["steady"]:  # the settling-band test of the metrics failed
            d["steady"] = False
            d["reason"] = "; ".join(filter(None, (
                "the flow error is still outside the settling band in the steady-state "
                "window", d["reason"])))
        if mt:
            mt["steady"] = d["steady"]
        out.append(d)
    return out


def _record(prep: Prepared, t: np.ndarray) -> dict:
    """The record a run used [s]: its length, whether it was fixed, and the limit."""
    sc = prep.scenario
    return {"t_end": float(t[-1]), "fixed": bool(sc.fixed_record),
            "limit": float(sc.record_limit)}


def summaries(preps: Sequence[Prepared], Y: np.ndarray, OUT: np.ndarray, UU: np.ndarray,
              backend: str, stats: Sequence[dict], with_metrics: bool = True,
              rows: Rows | None = None) -> list[dict]:
    """The summary (``SimulationResult.summary()``) of each of several runs at once.

    Parameters
    ----------
    preps : sequence of Prepared
        The runs' prepared scenarios; they share the output grid and the step time
        (one scenario, as in a batch).
    Y, OUT, UU : arrays (n_runs, n_t, ...)
        States, outputs (only the load flows are read) and inputs along ``t_out``.
    backend : str
    stats : sequence of dict
        Each run's solver statistics (:func:`~flowdivider.simulation.result.run_stats`).
    with_metrics : bool
        Compute the paper's metrics (else ``metrics`` is empty).
    rows : Rows, optional
        The runs' compiled numbers (:class:`Rows`, with the states), if already made.

    Raises
    ------
    ParameterError
        For histories whose shapes do not fit the runs and the grid; for a run with a
        non-finite sample in what the summary reads (its load flows, source flow, spool
        speed or averaged states: with metrics, the metrics' own message), which a
        successful integration never gives (the integrator stops at a non-finite
        state); when the metrics cannot be computed for a run.
    """
    p0 = preps[0]
    t, ts = p0.t_out, p0.step_time
    if any(p.step_time != ts or (p.t_out is not t and not np.array_equal(p.t_out, t))
           for p in preps[1:]):
        raise ValueError("summaries: the runs must share their output grid and step time")
    rows = Rows(preps, Y, OUT, UU) if rows is None else rows
    if not rows.states:
        raise ValueError("summaries: the rows of a verdict (states=False) have no state means")
    _check_rows(preps, rows, OUT, UU, with_metrics)
    initial, final = _settled_rows(rows, "pre"), _settled_rows(rows, "end")
    metrics = _metric_rows(preps, rows, final) if with_metrics else [{} for _ in preps]
    steadiness = _steadiness_rows(preps, rows, metrics)
    after = t > ts
    _add_sync(preps, t, Y, metrics, final, with_metrics)
    out = []
    for r, p in enumerate(preps):
        osc = _oscillation_row(rows, r, t, after, OSCILLATION_FLOOR * p.qs)
        out.append({"scenario": p.scenario.name, "backend": backend, "metrics": metrics[r],
                    "initial": initial[r], "final": final[r],
                    "stable": not osc["oscillating"], "oscillation": osc,
                    "steadiness": steadiness[r], "record": _record(p, t),
                    "stats": stats[r]})
    return out


def _add_sync(preps: Sequence[Prepared], t: np.ndarray, Y: np.ndarray, metrics: list[dict],
              final: list[dict], with_metrics: bool) -> None:
    """Add the cylinders' position error (:func:`~flowdivider.analysis.sync.
    sync_metrics`) to the metrics and final values of the runs that have cylinders."""
    from flowdivider.analysis.sync import has_cylinders, sync_metrics

    for r, p in enumerate(preps):
        if not has_cylinders(p.p):
            continue
        sm = sync_metrics(t, Y[r, :, m.S_Y1], Y[r, :, m.S_Y2],
                          end=float(p.p[m.P_STROKE] - p.p[m.P_YC0]))
        final[r].update(y1=sm.y1, y2=sm.y2)
        if with_metrics:
            metrics[r].update(sync_error_max=sm.sync_error_max,
                              sync_error_end=sm.sync_error_end)


def to_result(prep: Prepared, Y: np.ndarray, out: np.ndarray | LazyOutputs, U: np.ndarray,
              summary: dict, effects: m.Effects | None) -> SimulationResult:
    """A :class:`SimulationResult` of one run's series and its :func:`summaries` entry."""
    return SimulationResult(
        t=prep.t_out, Y=Y, out=out, U=U, design=prep.design, scenario=prep.scenario,
        backend=summary["backend"], metrics=summary["metrics"], initial=summary["initial"],
        final=summary["final"], stable=summary["stable"], oscillation=summary["oscillation"],
        stats=summary["stats"], effects=effects, steadiness=summary["steadiness"],
        record=summary["record"])


def finish(prep: Prepared, Y: np.ndarray, backend: str, stats: dict,
           effects: m.Effects | None, with_metrics: bool = True,
           U_out: tuple[np.ndarray, np.ndarray] | None = None, *,
           U_loads: tuple[np.ndarray, np.ndarray] | None = None,
           rows: Rows | None = None) -> SimulationResult:
    """Settled values, metrics and the oscillation check for a state history:
    :func:`summaries` with one row.

    The summary reads the inputs and the load flows only (:func:`load_flows`;
    ``U_loads``: them, and ``rows`` their :class:`Rows`, if already computed); the
    result's other outputs are computed when first read
    (:class:`~flowdivider.simulation.result.LazyOutputs`).  ``U_out``: the ``(U, out)``
    of :func:`series`, if already computed (the result keeps that ``out``).
    """
    if U_out is not None:
        U, OUT = U_out
        out: np.ndarray | LazyOutputs = OUT
    else:
        U, OUT = U_loads if U_loads is not None else load_flows(prep, Y)
        out = LazyOutputs(Y, prep.p, U)
    s = summaries([prep], Y[None], OUT[None], U[None], backend, [stats], with_metrics,
                  rows)[0]
    return to_result(prep, Y, out, U, s, effects)
