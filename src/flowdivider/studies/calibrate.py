"""Calibration of the assumed rig parameters against the paper's Tables 4 and 5.

The paper gives no friction, pilot-line loss or plumbing volumes for its test rig.
:func:`calibrate` fits three of them by weighted least squares
(``scipy.optimize.least_squares``, trust-region reflective, bounded) to the measured
``%E_ss`` and ``|E_CUDY|`` of the Tables 4-5 rows, holding out rows to show that the
fitted model predicts rather than memorises:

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
no standard error: NaN).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flowdivider.design import ValveDesign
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
    """The rig scenario at one table row with the assumed parameters ``values``."""
    from flowdivider.simulation import simulate

    v = {**DEFAULTS, **(values or {})}
    d = design or ValveDesign()
    d = d.with_values(F_c=d.F_c * v["friction_scale"], F_s=d.F_s * v["friction_scale"])
    sc = rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs, phi_frac=phi_frac,
                  volume_factor=v["volume_factor"], pilot_fraction=v["pilot_fraction"],
                  design=d)
    res = simulate(d, sc, backend=backend)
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
    return np.array([(rr.ess_percent - rr.row.ess_percent) / SIGMA_ESS for rr in results])


def calibrate(rows: Sequence[RigRow] = TABLE4 + TABLE5, holdout: Sequence[int] = (4,), *,
              backend: str = "fast", max_nfev: int = 40,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Fit :data:`PARAMS` to ``rows`` except those indexed by ``holdout``."""
    from scipy.optimize import least_squares

    rows = tuple(rows)
    fit_rows = tuple(r for i, r in enumerate(rows) if i not in holdout)
    held = tuple(r for i, r in enumerate(rows) if i in holdout)
    lo = np.array([BOUNDS[p][0] for p in PARAMS])
    hi = np.array([BOUNDS[p][1] for p in PARAMS])
    x0 = np.array([DEFAULTS[p] for p in PARAMS])
    count = [0]

    def fun(x: np.ndarray) -> np.ndarray:
        count[0] += 1
        vals = dict(zip(PARAMS, x, strict=True))
        try:
            res = [simulate_row(r, vals, backend=backend) for r in fit_rows]
        except Exception:  # noqa: BLE001 - a failed trial point is a large residual
            return np.full(len(fit_rows), 1e3)
        out = _residuals(res)
        if progress:
            progress(f"calibration evaluation {count[0]}: cost {0.5 * out @ out:.4g}")
        return out

    sol = least_squares(fun, x0, bounds=(lo, hi), x_scale=np.maximum(x0, 0.1),
                        diff_step=1e-2, max_nfev=max_nfev, method="trf")
    free = (np.abs(sol.active_mask) == 0) & (np.abs(sol.x - lo) > 1e-6 * (hi - lo)) & (
        np.abs(sol.x - hi) > 1e-6 * (hi - lo))
    se = np.full(len(PARAMS), math.nan)
    J = sol.jac[:, free]
    dof = J.shape[0] - J.shape[1]
    if J.shape[1] and dof > 0:
        s2 = 2.0 * sol.cost / dof
        try:
            se[free] = np.sqrt(np.clip(np.diag(np.linalg.inv(J.T @ J)) * s2, 0.0, None))
        except np.linalg.LinAlgError:
            pass
    values = dict(zip(PARAMS, map(float, sol.x), strict=True))
    before = tuple(simulate_row(r, None, backend=backend) for r in rows)
    after = tuple(simulate_row(r, values, backend=backend) for r in rows)
    return Calibration(values=values, stderr=dict(zip(PARAMS, map(float, se), strict=True)),
                       fitted_rows=fit_rows, holdout_rows=held, before=before, after=after,
                       cost=float(sol.cost), nfev=int(sol.nfev), message=str(sol.message))


def assumed_parameter_influence(row: RigRow, rel_step: float = 0.2, *,
                                backend: str = "fast") -> dict[str, dict[str, float]]:
    """Elasticity of the simulated ``%E_ss`` and ``|E_CUDY|`` to each assumed rig parameter.

    ``(dF/F)/(dp/p)`` by a forward difference of ``rel_step``: says which assumption the
    model's disagreement with a measurement is most sensitive to.
    """
    base = simulate_row(row, None, backend=backend)
    out: dict[str, dict[str, float]] = {}
    d0 = ValveDesign()
    for name in ("friction_scale", "pilot_fraction", "volume_factor"):
        v = {name: DEFAULTS[name] * (1 + rel_step)}
        r = simulate_row(row, v, backend=backend)
        out[name] = _elasticities(base, r, rel_step)
    for name in ("tau_load", "P_L0"):
        sc_base = rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs)
        val = getattr(sc_base, name) * (1 + rel_step)
        from flowdivider.simulation import simulate

        res = simulate(d0, rig_test(dP_fixed=row.dP_fixed, dP_L=row.dP_L, Qs=row.Qs,
                                    **{name: val}), backend=backend)
        r = RowResult(row, float(res.metrics["ess_percent"]), float(res.metrics["ecudy"]),
                      bool(res.metrics["steady"]))
        out[name] = _elasticities(base, r, rel_step)
    return out


def _elasticities(base: RowResult, r: RowResult, rel_step: float) -> dict[str, float]:
    def el(a: float, b: float) -> float:
        return (b - a) / a / rel_step if a != 0 else math.nan

    return {"ess_percent": el(base.ess_percent, r.ess_percent),
            "ecudy": el(abs(base.ecudy), abs(r.ecudy))}
