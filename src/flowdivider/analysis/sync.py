"""Two cylinders in step: the position error of a run with load cylinders (issue 13).

A flow divider keeps two actuators in step (paper Sec. 1); for two cylinders fed by its
outlets (the ``sync`` scenario) "in step" means equal travel, whatever their bores.  The
error of a record is the position difference

.. math::
    e(t) = y_1(t) - y_2(t) \\quad [m]

(> 0 when cylinder 1 leads), with ``sync_error_max = max |e|`` and ``sync_error_end``,
the value at the end of the stroke (signed): when the leading cylinder reaches its
rod-end stop, or at the end of the record if neither does (the supply is a flow source
without a relief valve, so after one cylinder stops the other takes the whole flow and
catches up: an error after that is not the divider's).  :func:`sync_metrics` computes
them from a record; :func:`analytic_travel` is the perfect divider's travel, ``y_i =
integral of Q_s s_i / A_ci dt`` with the shares ``s_i`` of Eq. 6 (incompressible oil,
no spool dynamics); :func:`compare_dividers` runs the same loads on the valve, a
conventional fixed-ratio divider (paper Fig. 1, ``model.conventional``) and the valve
with ``Effects.ideal()``, side by side with the analytic travel (docs/model.md
Sec. 10.1 says what each error is made of).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from flowdivider import model as m
from flowdivider.errors import ParameterError
from flowdivider.validate import finite_array

__all__ = ["DIVIDER_ROWS", "SyncComparison", "SyncMetrics", "analytic_travel",
           "compare_dividers", "has_cylinders", "sync_metrics"]

#: the rows of a comparison, in order: the valve as run, a conventional divider on the
#: same loads, the valve with ``Effects.ideal()``, the perfect divider (Eq. 6)
DIVIDER_ROWS = ("variable", "conventional", "ideal", "analytic")


@dataclass(frozen=True)
class SyncMetrics:
    """The position error of two cylinders over a record.

    Attributes
    ----------
    sync_error_max : float
        ``max |y1 - y2|`` over the record [m].
    sync_error_end : float
        ``y1 - y2`` at the end of the stroke [m], signed (> 0: cylinder 1 leads).
    time_of_max : float
        When ``|y1 - y2|`` is largest [s].
    y1, y2 : float
        Travel of each cylinder at the end of the stroke [m].
    time_of_end : float
        The end of the stroke [s]: when a cylinder reached its rod-end stop, or the end
        of the record.
    at_stop : bool
        Whether a cylinder reached its rod-end stop within the record.
    """

    sync_error_max: float
    sync_error_end: float
    time_of_max: float
    y1: float
    y2: float
    time_of_end: float = float("nan")
    at_stop: bool = False

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


#: a piston within this of its rod-end stop has reached it [m] (the stops' contact is
#: smoothed over 10 um, docs/model.md Sec. 5.1)
STOP_REACHED = 1e-4


def sync_metrics(t: Any, y1: Any, y2: Any, end: float = np.inf) -> SyncMetrics:
    """:class:`SyncMetrics` of the travels ``y1, y2`` [m] at times ``t`` [s], up to the
    first sample at which a piston is within :data:`STOP_REACHED` of the rod-end stop's
    travel ``end`` [m] (``stroke - y0``; default none).

    Raises
    ------
    ParameterError
        For arrays of different lengths, an empty or non-finite one.
    """
    t, y1, y2 = (finite_array(n, v) for n, v in (("t", t), ("y1", y1), ("y2", y2)))
    if not t.size or t.size != y1.size or t.size != y2.size:
        raise ParameterError(f"t, y1, y2 must have the same, non-zero length (got "
                             f"{t.size}, {y1.size}, {y2.size})")
    hit = np.flatnonzero(np.maximum(y1, y2) >= end - STOP_REACHED)
    n = int(hit[0]) + 1 if hit.size else t.size
    e = y1[:n] - y2[:n]
    k = int(np.argmax(np.abs(e)))
    return SyncMetrics(sync_error_max=float(abs(e[k])), sync_error_end=float(e[-1]),
                       time_of_max=float(t[k]), y1=float(y1[n - 1]), y2=float(y2[n - 1]),
                       time_of_end=float(t[n - 1]), at_stop=bool(hit.size))


def analytic_travel(t: Any, qs: Any, shares: tuple[float, float],
                    areas: tuple[float, float], limits: tuple[float, float] = (-np.inf,
                                                                              np.inf)
                    ) -> tuple[np.ndarray, np.ndarray]:
    r"""The perfect divider's travels [m]: each cylinder at its share of the flow over
    its piston area,

    .. math::
        y_i(t) = \int_0^t \frac{s_i Q_s(\tau)}{A_{ci}} d\tau

    (trapezoid rule on ``t``; exact for the piecewise-linear source flows of a
    scenario), held inside the stops ``limits`` [m] (a piston at its stop stays there).

    Parameters
    ----------
    t : (n,) times [s] from 0
    qs : float or (n,) source flow [m^3/s]
    shares : ``(Q_L1, Q_L2)/Q_s`` of the divider [-] (``steady.desired_shares``: Eq. 6)
    areas : piston areas ``(A_c1, A_c2)`` [m^2]
    limits : the travels of the cap-end and rod-end stops [m]
    """
    t = finite_array("t", t)
    q = np.broadcast_to(np.asarray(qs, dtype=float), t.shape)
    vol = np.concatenate(([0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))))
    return tuple(np.clip(s * vol / a, *limits) for s, a in zip(shares, areas, strict=True))


def has_cylinders(p: np.ndarray) -> bool:
    """True if the parameters ``p`` connect a load cylinder to each outlet."""
    return bool(p[m.P_AC1] > 0.0 and p[m.P_AC2] > 0.0)


@dataclass(frozen=True)
class SyncComparison:
    """The same loads on the valve, a conventional divider, the ideal valve and the
    perfect divider (:data:`DIVIDER_ROWS`): each row's :class:`SyncMetrics` and its
    travels ``(t, y1, y2)`` [s, m, m] for a figure."""

    rows: dict[str, SyncMetrics]
    series: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    scenario: Any

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{row: SyncMetrics.to_dict()}``, the JSON ``sync`` block of ``simulate``."""
        return {k: v.to_dict() for k, v in self.rows.items()}


def compare_dividers(design: Any = None, scenario: Any = None, backend: str = "fast", *,
                     effects: m.Effects | None = None, variable: Any = None,
                     rtol: float | None = None) -> SyncComparison:
    """Run a cylinder scenario's loads on the valve (``effects``), a conventional
    fixed-ratio divider (the same effects, ``divider = "conventional"``) and the valve
    with ``Effects.ideal()``, and add the perfect divider's :func:`analytic_travel`.

    ``variable``: the valve's :class:`~flowdivider.simulation.SimulationResult` if it
    was already run (``simulate`` with the same design, scenario and effects).

    Raises
    ------
    ParameterError
        If the scenario has no cylinders (``load = "cylinder"``, e.g. ``sync``).
    """
    from flowdivider.simulation import simulate
    from flowdivider.simulation.run import check_design, check_scenario
    from flowdivider.steady import desired_shares

    design, scenario = check_design(design), check_scenario(scenario)
    if scenario.cylinders is None:
        raise ParameterError(f"scenario {scenario.name!r} has no load cylinders; the "
                             "divider comparison needs one with load = 'cylinder' (sync)")
    kw: dict[str, Any] = {} if rtol is None else {"rtol": rtol}
    runs = {
        "variable": variable if variable is not None else
        simulate(design, replace(scenario, divider="variable"), backend, effects=effects,
                 **kw),
        "conventional": simulate(design, replace(scenario, divider="conventional"),
                                 backend, effects=effects, **kw),
        "ideal": simulate(design, replace(scenario, divider="variable"), backend,
                          effects=m.Effects.ideal(), **kw),
    }
    series = {k: (r.t, r.y1, r.y2) for k, r in runs.items()}
    prep = runs["variable"].scenario.prepare(design, effects)
    p = prep.p
    t = prep.t_out
    y0, stroke = float(p[m.P_YC0]), float(p[m.P_STROKE])
    # the perfect divider delivers the split asked for (Eq. 6 at the angle the metrics
    # judge against: for cylinders matched to their areas, A_c1 : A_c2)
    series["analytic"] = (t, *analytic_travel(
        t, runs["variable"].Qs, desired_shares(prep.phi_frac_desired, prep.cda_ratio),
        (float(p[m.P_AC1]), float(p[m.P_AC2])), (-y0, stroke - y0)))
    rows = {k: sync_metrics(*series[k], end=stroke - y0) for k in DIVIDER_ROWS}
    return SyncComparison(rows=rows, series=series, scenario=runs["variable"].scenario)
