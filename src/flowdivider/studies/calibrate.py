"""Calibration of the assumed rig parameters against the paper's Tables 4 and 5.

The paper gives no friction, pilot-line loss or plumbing volumes for its test rig.
:func:`calibrate` fits them by weighted least squares (``scipy.optimize.least_squares``,
trust-region reflective, bounded, started from the local minima of a coarse grid) to the
measured ``%E_ss`` of the Tables 4-5 rows, holding out rows to show that the fitted
model predicts rather than memorises:

* ``friction_scale`` [-]: factor on the whole friction, ``F_c``, ``F_s`` of the lands and
  ``F_seal`` of the shaft glands (default 4 + 2 x 2 = 8 N breakaway);
* ``pilot_fraction`` [-]: pilot-line resistance over the groove resistance ``R_g``;
* ``volume_factor`` [-]: factor on ``V_s, V_a, V_L`` for the external plumbing.

Which are fitted (:data:`FITTED`): with stick-slip (LuGre) friction the slowly driven
rig spool stops at the edge of its friction dead band, the static equilibrium holding
the breakaway force ``F = F_s + shaft_ends F_seal`` (:func:`rig_dead_band`; the lead's
measurement, checked in ``tests/test_calibrate.py``).  ``%E_ss`` is then a *static*
quantity set by friction and by the pressures the bridges feel (pilot line), and the
plumbing volumes, which act only on the dynamics, do not move it
(:func:`volume_factor_effect`: under 1e-4 points over ``volume_factor`` 1-20).  So
``friction_scale`` is identifiable now and ``volume_factor`` is not: the default fit
is ``friction_scale`` and ``pilot_fraction``, ``volume_factor`` stays at its assumed
value (5).

Residuals: ``(sim - paper)/sigma`` of ``%E_ss`` with ``sigma_ess = 0.1 %`` (the paper's
values are averages of several trials; Figs. 11-12 show a repeatability of the order of
0.1 %).  ``%E_ss`` is Eq. 8, an absolute value, and the stuck spool's error is the sum
of a friction-free part (the flow forces'; negative: branch 1 short) and the
friction lag (positive: the spool stops short of compensating branch 1's pressure drop),
so the cost has several minima (mirror images: friction lag or flow forces the larger
part): least-squares searches start from the local minima of the grid :data:`START_GRID`
and the best is kept.  ``E_CUDY`` is *not* fitted: its printed unit and sign are
doubtful (``docs/model.md`` Sec. 9) and the plumbing volumes, which would move it, are
not identified by ``%E_ss``; it is shown beside the paper before and after, in both
sign conventions.  Uncertainty: the covariance ``s^2 (J^T J)^-1`` from the Jacobian at
the optimum, ``s^2`` the residual variance, over the parameters that are not at a bound
(a parameter at its bound has no standard error: NaN).
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.named import RIG_PILOT_FRACTION, RIG_VOLUME_FACTOR, rig_test
from flowdivider.studies.paperdata import TABLE4, TABLE5, RigRow

PARAMS = ("friction_scale", "pilot_fraction", "volume_factor")
#: fitted by default: ``volume_factor`` does not move a stuck spool's %E_ss (module doc)
FITTED = ("friction_scale", "pilot_fraction")
DEFAULTS = {"friction_scale": 1.0, "pilot_fraction": RIG_PILOT_FRACTION,
            "volume_factor": RIG_VOLUME_FACTOR}
BOUNDS = {"friction_scale": (0.05, 10.0), "pilot_fraction": (0.0, 2.0),
          "volume_factor": (1.0, 20.0)}
#: starting grid of the fit: the best grid point (by cost) starts the least squares
START_GRID = {"friction_scale": (0.05, 0.1, 0.2, 0.5, 1.0, 2.0),
              "pilot_fraction": (0.0, 0.2, 0.5, 1.0, 2.0),
              "volume_factor": (1.0, 5.0, 20.0)}
SIGMA_ESS = 0.1  # [%]


@dataclass(frozen=True)
class RowResult:
    """One simulated rig row (SI).

    ``ecudy`` is Eq. 12 as printed, ``int (Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss) dt`` [m^3]
    from the step to the settling time; :attr:`ecudy_guo` the same integral in Guo's
    order (Eq. 9, ``Q_L2 - Q_L1``), its negative.  ``error_percent`` is the signed
    steady error ``[(Q_L1ss - Q_L1d) - (Q_L2ss - Q_L2d)] / Q_s`` [%] (positive: branch 1
    gets too much; ``|.|`` is ``%E_ss`` at 50:50), ``t_end`` the record used [s],
    ``steady`` the run's steady verdict (``metrics["steady"]``).
    """

    row: RigRow
    ess_percent: float
    ecudy: float  # [m^3], Eq. 12 as printed
    steady: bool
    error_percent: float = math.nan
    t_end: float = math.nan

    @property
    def ecudy_guo(self) -> float:
        """Eq. 12 in Guo's order (Eq. 9: ``Q_L2 - Q_L1``) [m^3]: ``-ecudy``."""
        return -self.ecudy


def rig_setup(row: RigRow, values: dict | None = None, *, design: ValveDesign | None = None,
              phi_frac: float = 0.5):
    """``(design, scenario)`` of one table row with the assumed parameters ``values``.

    ``friction_scale`` multiplies the design's ``F_c``, ``F_s`` and ``F_seal``; the rig
    scenario (:func:`flowdivider.scenarios.scenario.rig_test`) gets the row's ``Qs``,
    ``dP_fixed``, ``dP_L`` and the ``volume_factor``, ``pilot_fraction`` of ``values``
    (the rest keep :data:`DEFAULTS`).
    """
    v = {**DEFAULTS, **(values or {})}
    d = design or ValveDesign()
    k = v["friction_scale"]
    d = d.with_values(F_c=d.F_c * k, F_s=d.F_s * k, F_seal=d.F_seal * k)
    sc = rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs, phi_frac=phi_frac,
                  volume_factor=v["volume_factor"], pilot_fraction=v["pilot_fraction"])
    return d, sc


def simulate_row(row: RigRow, values: dict | None = None, *, design: ValveDesign | None = None,
                 backend: str = "fast", phi_frac: float = 0.5) -> RowResult:
    """The rig scenario at one table row with the assumed parameters ``values``.

    Parameters
    ----------
    row : RigRow
        The table row: its ``Qs``, ``dP_fixed`` and ``dP_L`` set the rig test.
    values : dict, optional
        Some of :data:`PARAMS` (the rest keep :data:`DEFAULTS`).
    design : ValveDesign, optional
        The valve (default: Table 3); ``friction_scale`` multiplies its ``F_c``, ``F_s``
        and ``F_seal``.
    backend : str
        Simulation backend.
    phi_frac : float
        Spool angle ``phi/phi0`` [-].

    The record is the scenario's default: extended until steady up to its
    ``record_limit`` (:func:`flowdivider.simulation.simulate`).
    """
    from flowdivider.simulation import simulate

    d, sc = rig_setup(row, values, design=design, phi_frac=phi_frac)
    return _row_result(row, simulate(d, sc, backend=backend))


def _row_result(row: RigRow, res) -> RowResult:
    m = res.metrics
    # signed steady error: Eq. 11 over t_cum, with the sign of Eq. 11 and the size of
    # Eq. 14 (|E_CUSS| / (Q_s t_cum)) [%]
    signed = math.copysign(float(m["ecuss_percent"]), float(m["ecuss"]))
    rec = getattr(res, "record", None) or {}
    t_end = float(rec.get("t_end", res.t[-1]))
    return RowResult(row, float(m["ess_percent"]), float(m["ecudy"]), bool(m["steady"]),
                     signed, t_end)


@dataclass(frozen=True)
class RigBand:
    """The friction dead band of one rig row after its load step (static solves, SI).

    ``force`` is the breakaway level ``F = F_s + shaft_ends F_seal`` [N];
    ``error_percent`` the signed steady error [%] (:func:`flowdivider.deadband.
    flow_error_percent`) of the equilibria holding the friction force ``-F``, ``0`` and
    ``+F`` (positive toward b2), ``x`` their spool positions [m].  A spool brought to
    rest anywhere between the edges stays there.
    """

    row: RigRow
    force: float
    error_percent: tuple[float, float, float]
    x: tuple[float, float, float]

    @property
    def band_percent(self) -> tuple[float, float]:
        """Signed error at the two edges, low to high [%]."""
        lo, _, hi = self.error_percent
        return (min(lo, hi), max(lo, hi))

    @property
    def free_percent(self) -> float:
        """Signed error of the friction-free equilibrium [%]."""
        return self.error_percent[1]

    def edge_of(self, error_percent: float) -> str:
        """Which equilibrium (``"-F"``, ``"0"``, ``"+F"``) a signed error is nearest."""
        i = int(np.argmin([abs(e - error_percent) for e in self.error_percent]))
        return ("-F", "0", "+F")[i]


def rig_dead_band(row: RigRow, values: dict | None = None, *,
                  design: ValveDesign | None = None, phi_frac: float = 0.5) -> RigBand:
    """The stick band of the rig spool after the load step of ``row``.

    The rig scenario of :func:`rig_setup`, its inputs after the step (held from the end
    of its first record on), solved statically three times
    (:func:`flowdivider.steady.static_equilibrium`) with the held friction force
    ``friction_offset = -F, 0, +F``, ``F = F_s + shaft_ends F_seal`` [N] (LuGre's
    breakaway level ``g(0)``, docs/model.md 2.6).  The spool at rest holds ``sigma0 z``
    = the offset, so these are the equilibria at the band's edges and centre.
    """
    from flowdivider import model as m
    from flowdivider.deadband import flow_error_percent
    from flowdivider.steady import static_equilibrium, steady_from_state

    d, sc = rig_setup(row, values, design=design, phi_frac=phi_frac)
    prep = sc.prepare(d)
    p = prep.p
    u = np.array([sg.right(sc.t_end) for sg in prep.signals], dtype=float)
    F = float(p[m.P_FS] + p[m.P_FSEAL]) if p[m.P_ON_FRIC] else 0.0
    y0 = static_equilibrium(p, u)
    sts = [steady_from_state(p, u, y0 if off == 0.0 else
                             static_equilibrium(p, u, friction_offset=off, guess=y0), off)
           for off in (-F, 0.0, F)]
    e = tuple(float(flow_error_percent(st, p)) for st in sts)
    return RigBand(row=row, force=F, error_percent=(e[0], e[1], e[2]),
                   x=(sts[0].x, sts[1].x, sts[2].x))


def volume_factor_effect(rows: Sequence[RigRow] = TABLE4 + TABLE5,
                         factors: Sequence[float] = (1.0, 20.0), *,
                         backend: str = "fast") -> float:
    """Largest change of the simulated ``%E_ss`` [points of %] over the rows when the
    plumbing volumes go from ``factors[0]`` to ``factors[-1]`` times the design's.

    Says whether ``volume_factor`` is identifiable from ``%E_ss`` (the module
    docstring): a stuck spool's error is a static quantity.
    """
    out = 0.0
    for r in rows:
        es = [simulate_row(r, {"volume_factor": f}, backend=backend).ess_percent
              for f in factors]
        out = max(out, max(es) - min(es))
    return float(out)


@dataclass(frozen=True)
class Calibration:
    """Fitted values, their standard errors, and the rows fitted and held out.

    ``start`` is the grid point the winning least-squares search started from,
    ``grid_cost`` its cost; ``nfev`` counts every residual evaluation (grid, searches
    and their finite-difference Jacobians).
    """

    values: dict
    stderr: dict
    fitted_rows: tuple
    holdout_rows: tuple
    before: tuple  # RowResult per row (all rows) with the defaults
    after: tuple   # RowResult per row (all rows) with the fitted values
    cost: float
    nfev: int
    message: str
    start: dict | None = None
    grid_cost: float = math.nan


def _residuals(results: Sequence[RowResult]) -> np.ndarray:
    """``(simulated - paper) / SIGMA_ESS`` of ``%E_ss``, one per row [-]."""
    return np.array([(rr.ess_percent - rr.row.ess_percent) / SIGMA_ESS for rr in results])


def split_holdout(rows: Sequence[RigRow], holdout: Sequence[int]) -> tuple[tuple, tuple]:
    """``(fitted rows, held-out rows)``: the rows whose index is in ``holdout`` are held out.

    Raises :class:`ParameterError` for an index outside ``rows`` or when no row is left
    to fit.
    """
    rows = tuple(rows)
    bad = [i for i in holdout if not 0 <= i < len(rows)]
    if bad:
        raise ParameterError(f"holdout index {bad[0]!r} is outside the accepted range "
                             f"0..{len(rows) - 1} (one per row)")
    fit = tuple(r for i, r in enumerate(rows) if i not in holdout)
    if not fit:
        raise ParameterError("holdout leaves no row to fit; hold out fewer rows")
    return fit, tuple(r for i, r in enumerate(rows) if i in holdout)


def standard_errors(jac: np.ndarray, cost: float, free: np.ndarray) -> np.ndarray:
    """Standard errors from the Jacobian at a least-squares optimum.

    The covariance of the free parameters is ``s^2 (J^T J)^-1`` with ``J`` the Jacobian
    columns of the free parameters and ``s^2 = 2 cost / (m - n_free)`` the residual
    variance (``cost = 0.5 sum(residual^2)``, as scipy's ``least_squares`` reports it).
    A parameter that is not free (at a bound) has no standard error: NaN; so has every
    parameter when there are no degrees of freedom left or ``J^T J`` is singular.

    Parameters
    ----------
    jac : ndarray, shape (m, n)
        Jacobian of the residuals.
    cost : float
        Half the sum of squared residuals at the optimum.
    free : ndarray of bool, shape (n,)
        Which parameters are off their bounds.
    """
    free = np.asarray(free, dtype=bool)
    se = np.full(free.size, math.nan)
    J = np.asarray(jac, dtype=float)[:, free]
    dof = J.shape[0] - J.shape[1]
    if J.shape[1] and dof > 0:
        s2 = 2.0 * cost / dof
        try:
            se[free] = np.sqrt(np.clip(np.diag(np.linalg.inv(J.T @ J)) * s2, 0.0, None))
        except np.linalg.LinAlgError:
            pass
    return se


def _free(sol, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Parameters inactive in ``sol.active_mask`` and off both bounds (1e-6 of the span)."""
    tol = 1e-6 * (hi - lo)
    return (np.abs(sol.active_mask) == 0) & (np.abs(sol.x - lo) > tol) & (
        np.abs(sol.x - hi) > tol)


def _check_params(params: Sequence[str]) -> tuple[str, ...]:
    params = tuple(params)
    unknown = [p for p in params if p not in PARAMS]
    if unknown or not params or len(set(params)) != len(params):
        raise ParameterError(f"params = {params!r}: give distinct names out of "
                             f"{', '.join(PARAMS)}")
    return params


def grid_points(fun: Callable[[np.ndarray], np.ndarray], params: Sequence[str],
                grid: dict | None = None) -> list[tuple[np.ndarray, float]]:
    """Every point of the grid ``grid`` (default :data:`START_GRID`, one axis per name in
    ``params``, the product of the axes) with its cost ``0.5 |fun(x)|^2``, cheapest
    first.  ``%E_ss`` is an absolute value of two opposing parts (module docstring), so
    the cost has several minima (mirror images: friction lag or flow forces larger) and
    a local search needs starts in each basin.
    """
    axes = [(grid or START_GRID)[p] for p in params]
    out = []
    for pt in itertools.product(*axes):
        x = np.array(pt, dtype=float)
        r = fun(x)
        out.append((x, 0.5 * float(r @ r)))
    return sorted(out, key=lambda xc: xc[1])


def grid_start(fun: Callable[[np.ndarray], np.ndarray], params: Sequence[str],
               grid: dict | None = None) -> tuple[np.ndarray, float]:
    """The cheapest point of :func:`grid_points` and its cost."""
    return grid_points(fun, params, grid)[0]


def _local_minima(pts: list[tuple[np.ndarray, float]], grid: dict, params: Sequence[str],
                  n: int) -> list[tuple[np.ndarray, float]]:
    """Up to ``n`` grid points (cheapest first) no cheaper than none of their grid
    neighbours (one step along one axis): one start per basin of the grid."""
    axes = [list((grid or START_GRID)[p]) for p in params]
    cost = {tuple(x): c for x, c in pts}
    out = []
    for x, c in pts:
        idx = [ax.index(v) for ax, v in zip(axes, x, strict=True)]
        nb = []
        for j, ax in enumerate(axes):
            for d in (-1, 1):
                if 0 <= idx[j] + d < len(ax):
                    y = list(x)
                    y[j] = ax[idx[j] + d]
                    nb.append(cost[tuple(y)])
        if all(c <= v for v in nb):
            out.append((x, c))
        if len(out) == n:
            break
    return out or pts[:1]


def _multistart(fun: Callable[[np.ndarray], np.ndarray], starts: Sequence, lo: np.ndarray,
                hi: np.ndarray, max_nfev: int,
                on_start: Callable[[int], None] | None = None):
    """``least_squares`` (trust-region reflective, bounded) from each ``(x, cost)`` of
    ``starts``; returns the best solution, its start and the start's grid cost.
    ``on_start(k)`` is told before the ``k``-th search (from 1), for progress."""
    from scipy.optimize import least_squares

    best = None
    for k, (xs, cs) in enumerate(starts, start=1):
        if on_start:
            on_start(k)
        # a start on a bound freezes trust-region-reflective's scaled step there: start
        # 0.1 % of the span inside
        xs = np.clip(xs, lo + 1e-3 * (hi - lo), hi - 1e-3 * (hi - lo))
        trial = least_squares(fun, xs, bounds=(lo, hi), x_scale=np.maximum(xs, 0.1),
                              diff_step=1e-2, max_nfev=max_nfev, method="trf")
        if best is None or trial.cost < best[0].cost:
            best = (trial, xs, cs)
    assert best is not None
    return best


class ProgressLine:
    """The calibration's progress: one updating line on a terminal, sparse lines elsewhere.

    :meth:`update` is called once per residual evaluation (dozens a second).  When
    ``stream`` (default ``sys.stderr``) is a terminal and ``live`` is not False, the
    line is rewritten in place there (carriage return, at most every
    :attr:`tty_interval` s); ``sink`` then gets only the final line.  Otherwise ``sink``
    gets a line at the first evaluation and then at most one every :attr:`interval` s.
    :meth:`close` clears the live line and sends the final one (evaluations, best cost,
    elapsed time) to ``sink``.

    Parameters
    ----------
    sink : callable
        Receives whole lines (the caller's logger, e.g. ``flowdivider reproduce``'s).
    stream : text stream, optional
        Where the live line goes (default ``sys.stderr``; never stdout, which
        ``--json`` owns).
    live : bool, optional
        Force the live line on or off (default: when ``stream`` is a terminal).
    interval, tty_interval : float
        Least seconds between two lines to ``sink`` / two redraws of the live line.
    clock : callable
        Seconds, monotonic (a test's fake clock).
    """

    def __init__(self, sink: Callable[[str], None], stream: TextIO | None = None, *,
                 live: bool | None = None, interval: float = 10.0,
                 tty_interval: float = 0.1,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.sink = sink
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.live = bool(isatty and isatty()) if live is None else bool(live)
        self.interval, self.tty_interval = float(interval), float(tty_interval)
        self.clock = clock
        self.t0 = clock()
        self.evaluations = 0
        self.failed = 0
        self.best = math.inf
        self.stage = ""
        self._last = -math.inf
        self._width = 0

    def set_stage(self, stage: str) -> None:
        """What the evaluations are for (``"grid 30 points"``, ``"search 2/4"``)."""
        self.stage = stage

    def update(self, cost: float | None) -> None:
        """Count one evaluation (``cost`` None: the model could not run the point)."""
        self.evaluations += 1
        if cost is None:
            self.failed += 1
        elif cost < self.best:
            self.best = cost
        now = self.clock()
        wait = self.tty_interval if self.live else self.interval
        if self.evaluations > 1 and now - self._last < wait:
            return
        self._last = now
        text = self._text(now)
        if self.live:
            self.stream.write("\r" + text.ljust(self._width))
            self.stream.flush()
            self._width = max(self._width, len(text))
        else:
            self.sink(text)

    def close(self, done: bool = True) -> None:
        """Clear the live line; with ``done`` (the fit finished) the final line to
        ``sink`` (not after an interruption or a failure: the caller says what
        happened)."""
        if self.live and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0
        if done:
            self.sink(self._text(self.clock(), final=True))

    def _text(self, now: float, final: bool = False) -> str:
        parts = [f"{self.evaluations} evaluation" + ("s" if self.evaluations != 1 else "")]
        if self.stage and not final:
            parts[0] += f" ({self.stage})"
        if self.failed:
            parts.append(f"{self.failed} failed")
        if math.isfinite(self.best):
            parts.append(f"best cost {self.best:.4g}")
        parts.append(f"{now - self.t0:.0f} s")
        return "calibration: " + ", ".join(parts) + (", done" if final else "")


def calibrate(rows: Sequence[RigRow] = TABLE4 + TABLE5, holdout: Sequence[int] = (4,), *,
              params: Sequence[str] = FITTED, backend: str = "fast", max_nfev: int = 40,
              grid: dict | None = None, n_starts: int = 4,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Fit the assumed rig parameters to ``rows`` except those indexed by ``holdout``.

    Weighted least squares (``scipy.optimize.least_squares``, trust-region reflective
    within :data:`BOUNDS`) on the residuals ``(simulated - paper) / SIGMA_ESS`` of
    ``%E_ss``, started from each of up to ``n_starts`` local minima of a coarse grid
    (:func:`grid_points`; the cheapest first), the lowest final cost kept.  The held-out
    rows are never simulated during the fit; they are simulated before and after it,
    as predictions.

    Parameters
    ----------
    rows : sequence of RigRow
        The measurements (default: Tables 4 and 5).
    holdout : sequence of int
        Indices into ``rows`` to hold out (default: the fifth row, Table 5's 1649 kPa).
    params : sequence of str
        Which of :data:`PARAMS` to fit (default :data:`FITTED`: friction and pilot
        line); the others keep :data:`DEFAULTS`.
    backend : str
        Simulation backend.
    max_nfev : int
        Budget of residual evaluations (each simulates every fitted row) of each
        least-squares start, after the grid's.
    grid : dict, optional
        Starting grid, name -> values (default :data:`START_GRID`); give one value per
        name to start from a chosen point.
    n_starts : int
        Most local least-squares searches, one from each of the cheapest local minima
        of the grid.
    progress : callable, optional
        Receives progress lines (:class:`ProgressLine`): sparse ones, or on a terminal
        only the final one while one updating line on stderr shows the evaluations.

    Returns
    -------
    Calibration
        ``values`` and ``stderr`` keyed by ``params``; ``before`` and ``after`` hold
        one :class:`RowResult` per row of ``rows``.
    """
    params = _check_params(params)
    rows = tuple(rows)
    fit_rows, held = split_holdout(rows, holdout)
    lo = np.array([BOUNDS[p][0] for p in params])
    hi = np.array([BOUNDS[p][1] for p in params])
    count = [0]
    line = ProgressLine(progress) if progress else None

    def fun(x: np.ndarray) -> np.ndarray:
        count[0] += 1
        vals = dict(zip(params, map(float, x), strict=True))
        try:
            res = [simulate_row(r, vals, backend=backend) for r in fit_rows]
        except (SolverError, ValueError, ArithmeticError):
            # a trial point the model cannot run (solver failure, refused value) is a
            # large residual; a programming error still propagates
            if line:
                line.update(None)
            return np.full(len(fit_rows), 1e3)
        out = _residuals(res)
        if line:
            line.update(0.5 * float(out @ out))
        return out

    def stage(text: str) -> None:
        if line:
            line.set_stage(text)

    n_grid = math.prod(len((grid or START_GRID)[p]) for p in params)
    stage(f"grid of {n_grid} points")
    try:
        starts = _local_minima(grid_points(fun, params, grid), grid, params, n_starts)
        sol, x0, c0 = _multistart(fun, starts, lo, hi, max_nfev,
                                  on_start=lambda k: stage(f"search {k}/{len(starts)}"))
    except BaseException:
        if line:
            line.close(done=False)
        raise
    if line:
        line.close()
    nfev = count[0]
    se = standard_errors(sol.jac, float(sol.cost), _free(sol, lo, hi))
    values = dict(zip(params, map(float, sol.x), strict=True))
    before = tuple(simulate_row(r, None, backend=backend) for r in rows)
    after = tuple(simulate_row(r, values, backend=backend) for r in rows)
    return Calibration(values=values, stderr=dict(zip(params, map(float, se), strict=True)),
                       fitted_rows=fit_rows, holdout_rows=held, before=before, after=after,
                       cost=float(sol.cost), nfev=int(nfev), message=str(sol.message),
                       start=dict(zip(params, map(float, x0), strict=True)), grid_cost=c0)


def assumed_parameter_influence(row: RigRow, rel_step: float = 0.2, *,
                                backend: str = "fast") -> dict[str, dict[str, float]]:
    """Elasticity of the simulated ``%E_ss`` and ``|E_CUDY|`` to each assumed rig parameter.

    ``(dF/F)/(dp/p)`` by a forward difference of ``rel_step``: says which assumption the
    model's disagreement with a measurement is most sensitive to.
    """
    from flowdivider.simulation import simulate

    base = simulate_row(row, None, backend=backend)
    out: dict[str, dict[str, float]] = {}
    for name in PARAMS:
        r = simulate_row(row, {name: DEFAULTS[name] * (1 + rel_step)}, backend=backend)
        out[name] = _elasticities(base, r, rel_step)
    sc_base = rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs)
    for name in ("tau_load", "P_L0"):
        val = getattr(sc_base, name) * (1 + rel_step)
        res = simulate(ValveDesign(), rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs,
                                               **{name: val}), backend=backend)
        out[name] = _elasticities(base, _row_result(row, res), rel_step)
    return out


def _elasticities(base: RowResult, r: RowResult, rel_step: float) -> dict[str, float]:
    def el(a: float, b: float) -> float:
        return (b - a) / a / rel_step if a != 0 else math.nan

    return {"ess_percent": el(base.ess_percent, r.ess_percent),
            "ecudy": el(abs(base.ecudy), abs(r.ecudy))}
