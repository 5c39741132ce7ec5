"""Calibration of the assumed rig parameters against the paper's Tables 4 and 5.

The paper gives no friction, pilot-line loss or plumbing volumes for its test rig.
:func:`calibrate` fits three of them by weighted least squares
(``scipy.optimize.least_squares``, trust-region reflective, bounded) to the measured
``%E_ss`` of the Tables 4-5 rows, holding out rows to show that the fitted model
predicts rather than memorises:

* ``friction_scale`` [-]: factor on both ``F_c`` and ``F_s`` (default 8 N / 8 N);
* ``pilot_fraction`` [-]: pilot-line resistance over the groove resistance ``R_g``;
* ``volume_factor`` [-]: factor on ``V_s, V_a, V_L`` for the external plumbing.

Residuals: ``(sim - paper)/sigma`` of ``%E_ss`` with ``sigma_ess = 0.1 %`` (the paper's
values are averages of several trials; Figs. 11-12 show a repeatability of the order of
0.1 %).  ``E_CUDY`` is *not* fitted: its printed unit is doubtful (``docs/model.md``)
and no plausible parameter closes its gap (fitting it drives the plumbing volumes to
their bound); it is shown beside the paper before and after.  Uncertainty: the
covariance ``s^2 (J^T J)^-1`` from the Jacobian at the optimum, ``s^2`` the residual
variance, over the parameters that are not at a bound (a parameter at its bound has
no standard error: NaN).  ``%E_ss`` is a steady-state quantity and the plumbing volumes
act on the dynamics, so ``volume_factor`` is only weakly identified by this fit (a
noise-free recovery test finds friction and pilot line to 1 % but not the volume
factor; ``tests/test_calibrate.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.scenario import RIG_PILOT_FRACTION, RIG_VOLUME_FACTOR, rig_test
from flowdivider.studies.paperdata import TABLE4, TABLE5, RigRow

PARAMS = ("friction_scale", "pilot_fraction", "volume_factor")
DEFAULTS = {"friction_scale": 1.0, "pilot_fraction": RIG_PILOT_FRACTION,
            "volume_factor": RIG_VOLUME_FACTOR}
BOUNDS = {"friction_scale": (0.05, 10.0), "pilot_fraction": (0.0, 2.0),
          "volume_factor": (1.0, 20.0)}
SIGMA_ESS = 0.1  # [%]


@dataclass(frozen=True)
class RowResult:
    row: RigRow
    ess_percent: float
    ecudy: float  # [m^3], Eq. 12 as written
    steady: bool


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
        The valve (default: Table 3); ``friction_scale`` multiplies its ``F_c``, ``F_s``.
    backend : str
        Simulation backend.
    phi_frac : float
        Spool angle ``phi/phi0`` [-].
    """
    from flowdivider.simulation import simulate

    v = {**DEFAULTS, **(values or {})}
    d = design or ValveDesign()
    d = d.with_values(F_c=d.F_c * v["friction_scale"], F_s=d.F_s * v["friction_scale"])
    sc = rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs, phi_frac=phi_frac,
                  volume_factor=v["volume_factor"], pilot_fraction=v["pilot_fraction"])
    return _row_result(row, simulate(d, sc, backend=backend))


def _row_result(row: RigRow, res) -> RowResult:
    m = res.metrics
    return RowResult(row, float(m["ess_percent"]), float(m["ecudy"]), bool(m["steady"]))


@dataclass(frozen=True)
class Calibration:
    """Fitted values, their standard errors, and the rows fitted and held out."""

    values: dict
    stderr: dict
    fitted_rows: tuple
    holdout_rows: tuple
    before: tuple  # RowResult per row (all rows) with the defaults
    after: tuple   # RowResult per row (all rows) with the fitted values
    cost: float
    nfev: int
    message: str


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


def calibrate(rows: Sequence[RigRow] = TABLE4 + TABLE5, holdout: Sequence[int] = (4,), *,
              params: Sequence[str] = PARAMS, backend: str = "fast", max_nfev: int = 40,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Fit the assumed rig parameters to ``rows`` except those indexed by ``holdout``.

    Weighted least squares (``scipy.optimize.least_squares``, trust-region reflective
    within :data:`BOUNDS`, started from :data:`DEFAULTS`) on the residuals
    ``(simulated - paper) / SIGMA_ESS`` of ``%E_ss``.  The held-out rows are never
    simulated during the fit; they are simulated before and after it, as predictions.

    Parameters
    ----------
    rows : sequence of RigRow
        The measurements (default: Tables 4 and 5).
    holdout : sequence of int
        Indices into ``rows`` to hold out (default: the fifth row, Table 5's 1649 kPa).
    params : sequence of str
        Which of :data:`PARAMS` to fit (default all three); the others keep
        :data:`DEFAULTS`.
    backend : str
        Simulation backend.
    max_nfev : int
        Budget of residual evaluations (each simulates every fitted row).
    progress : callable, optional
        Receives one line per evaluation.

    Returns
    -------
    Calibration
        ``values`` and ``stderr`` keyed by ``params``; ``before`` and ``after`` hold
        one :class:`RowResult` per row of ``rows``.
    """
    from scipy.optimize import least_squares

    params = tuple(params)
    unknown = [p for p in params if p not in PARAMS]
    if unknown or not params or len(set(params)) != len(params):
        raise ParameterError(f"params = {params!r}: give distinct names out of "
                             f"{', '.join(PARAMS)}")
    rows = tuple(rows)
    fit_rows, held = split_holdout(rows, holdout)
    lo = np.array([BOUNDS[p][0] for p in params])
    hi = np.array([BOUNDS[p][1] for p in params])
    x0 = np.array([DEFAULTS[p] for p in params])
    count = [0]

    def fun(x: np.ndarray) -> np.ndarray:
        count[0] += 1
        vals = dict(zip(params, x, strict=True))
        try:
            res = [simulate_row(r, vals, backend=backend) for r in fit_rows]
        except (SolverError, ValueError, ArithmeticError):
            # a trial point the model cannot run (solver failure, refused value) is a
            # large residual; a programming error still propagates
            return np.full(len(fit_rows), 1e3)
        out = _residuals(res)
        if progress:
            progress(f"calibration evaluation {count[0]}: cost {0.5 * out @ out:.4g}")
        return out

    sol = least_squares(fun, x0, bounds=(lo, hi), x_scale=np.maximum(x0, 0.1),
                        diff_step=1e-2, max_nfev=max_nfev, method="trf")
    se = standard_errors(sol.jac, float(sol.cost), _free(sol, lo, hi))
    values = dict(zip(params, map(float, sol.x), strict=True))
    before = tuple(simulate_row(r, None, backend=backend) for r in rows)
    after = tuple(simulate_row(r, values, backend=backend) for r in rows)
    return Calibration(values=values, stderr=dict(zip(params, map(float, se), strict=True)),
                       fitted_rows=fit_rows, holdout_rows=held, before=before, after=after,
                       cost=float(sol.cost), nfev=int(sol.nfev), message=str(sol.message))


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
