"""Manufacturing tolerances: a Monte Carlo of the valve as built (``flowdivider tolerance``).

Each toleranced design field ``name`` is drawn in ``nominal +- band`` (:class:`Tolerance`;
the four deviation fields ``dA_o, dphi_2, ddelta_1, ddelta_2`` of docs/model.md 5.2, or
any other field such as ``delta``, ``trim`` or ``r``), independently, on a Latin
hypercube (each field's ``N`` draws one per equal-probability stratum, seeded, so a
seed gives the same parts).  The distribution over the band is

* ``"normal"`` (default): the statistical-tolerancing convention, the band is
  ``3 sigma`` (a process of capability ``C_p = 1``), truncated at the band (a part
  outside its tolerance is rejected by inspection);
* ``"uniform"``: flat over the band (only the limits are known; GUM's rectangular
  distribution), the pessimistic reading.

Every part runs the scenario (default: the standard test) through one
:func:`flowdivider.simulation.simulate_batch` call, together with the nominal design;
and, for a clean property of the part, the friction-free static steady state at the
scenario's spool angle, source flow and oil temperature with both loads at the design's
``PL_nom`` (:func:`flowdivider.deadband.loads_at_pressure`).  The standard test's
``%E_ss`` is where friction stopped the spool, somewhere in its dead band, so its spread
mixes the deviations' steady shift with the stick; the static one is the shift alone.

The division errors are judged against the split the *nominal* valve is asked for
(Eq. 6 with the nominal design's orifices): a part whose fixed orifices differ delivers
another ratio than the one the operator set, and that is its error.  ``simulate`` judges
a part the same way (``Scenario.prepare`` leaves the mismatch ``dA_o`` out of the
desired split); its own Eq. 8 value, from the two flows' window means, is kept as
``ess_run_percent``, a check on the study's Eq. 7 form.  A part that cannot be built or
run is counted in ``failed`` with its reason, never raised.

Statistics (:meth:`ToleranceStudy.to_dict`): per metric mean, sample standard deviation
and the 5/50/95 % percentiles; the yield, the share of all samples meeting every goal of
:data:`flowdivider.studies.objectives.DEFAULT_GOALS` and the stability demand (no
sustained oscillation in the run), with its binomial standard error; the drivers, per
metric each tolerance's Spearman rank correlation (direction, monotone effects) and
first-order variance share estimated from the sample itself (:func:`first_order_index`,
which also sees effects that are not monotone, such as ``|dA_o|`` in ``%E_ss``).
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import FlowDividerError, ParameterError
from flowdivider.scenarios.scenario import Scenario
from flowdivider.studies.objectives import DEFAULT_GOALS, GOAL_NAMES
from flowdivider.studies.tolerance_stats import (  # also re-exported
    DISTRIBUTIONS,
    DRIVER_ALPHA,
    SIGMA_PER_BAND,
    adjusted_share,
    default_bins,
    driver_threshold,
    drivers_of,
    first_order_index,
    sample_deviations,
    summary_stats,
)
from flowdivider.validate import finite

__all__ = ["DEFAULT_TOLERANCES", "DISTRIBUTIONS", "DRIVER_ALPHA", "METRICS", "GOAL_METRICS",
           "MAX_SAMPLES", "SIGMA_PER_BAND", "Tolerance", "ToleranceStudy", "adjusted_share",
           "driver_threshold", "first_order_index", "sample_deviations", "tolerance_study"]

#: fewest and most samples: a spread needs two; at 20000 a yield's standard error is
#: +-0.35 points at 50 %, far below the model's own uncertainty (2 min on the fast path)
MIN_SAMPLES = 2
MAX_SAMPLES = 20000


@dataclass(frozen=True)
class Tolerance:
    """A tolerance band ``+-band`` about a field's nominal value.

    ``band`` is absolute, SI in the field's unit, ``>= 0`` (0: the field stays nominal);
    with ``relative=True`` it is a fraction of the nominal value's magnitude (``0.1`` for
    ``delta=+-10%``), which needs a nonzero nominal.
    """

    band: float
    relative: bool = False
    source: str = ""

    def __post_init__(self) -> None:
        b = finite("tolerance band", self.band)
        if b < 0.0:
            raise ParameterError(f"tolerance band {b:g} must be >= 0 (it is a +- half-width)")
        object.__setattr__(self, "band", b)

    def absolute(self, name: str, nominal: float) -> float:
        """The band in SI for the field ``name`` of nominal value ``nominal``."""
        if not self.relative:
            return self.band
        if nominal == 0.0:
            raise ParameterError(
                f"tolerance {name} = +-{100 * self.band:g} %: a percentage is of the nominal "
                f"value, and {name}'s is 0; give the band as an absolute value")
        return self.band * abs(nominal)


#: default tolerances of the part (absolute, SI), with where they come from
DEFAULT_TOLERANCES: dict[str, Tolerance] = {
    "dA_o": Tolerance(0.02, source=(
        "assumed: Cd A of the two drilled 2.8 mm fixed orifices, the bores (ISO 286 IT7, "
        "10 um: 0.7 % in area) and their edges (deburring moves a small sharp-edged "
        "orifice's Cd by a few percent); a flow-matched pair would be tighter")),
    "dphi_2": Tolerance(0.5 * math.pi / 180.0, source=(
        "ISO 2768-1 fine (f): +-0.1 mm on the position of bridge 2's sensing hole, "
        "at the spool radius 13.3 mm that is +-0.43 deg, rounded to +-0.5 deg")),
    "ddelta_1": Tolerance(1e-6, source=(
        "assumed: ground spool lands in a honed bore matched to the 3 um radial "
        "clearance, the diametral fit held to about 2 um (servo-valve practice)")),
    "ddelta_2": Tolerance(1e-6, source="as ddelta_1, for the side-2 lands"),
    "trim": Tolerance(0.05e-3, source=(
        "ISO 2768-1 fine (f): +-0.05 mm on a 0.5-3 mm dimension, the 0.8 mm orifice "
        "rim")),
}

#: metric -> (unit, description); the values of each sample, SI
METRICS: dict[str, tuple[str, str]] = {
    "ess_percent": ("%", "%E_ss (Eq. 8) of the scenario after its step, against the "
                         "nominal valve's split (Eq. 6)"),
    "error_percent": ("%", "the same, signed: ((Q_L1 - Q_L1d) - (Q_L2 - Q_L2d))/Q_s, > 0 "
                           "when branch 1 gets more"),
    "ess_static_percent": ("%", "friction-free static %E_ss at the nominal point (both "
                                "loads at PL_nom), against the nominal split"),
    "error_static_percent": ("%", "the same, signed"),
    "ess_run_percent": ("%", "%E_ss of the scenario as simulate reports it (Eq. 8 from "
                             "the two flows' window means, the designed split)"),
    "dynamic_error": ("m^3", "|E_CUDY| (Eq. 12)"),
    "settling_time": ("s", "settling time after the step"),
    "pressure_loss": ("Pa", "pressure loss, the drop across the valve in the more loaded "
                            "branch"),
}
#: goal objective (:data:`~flowdivider.studies.objectives.GOAL_NAMES`) -> metric judged
GOAL_METRICS = {"steady_state_error": "ess_percent", "dynamic_error": "dynamic_error",
                "pressure_loss": "pressure_loss"}
#: the demand counted in the yield besides the goals
STABILITY = "stability"
#: a number in a failure message (not part of a name such as ``ddelta_1``)
_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
#: most failures listed one by one in :meth:`ToleranceStudy.to_dict` (all are counted)
MAX_LISTED_FAILURES = 50


# ======================================================================================
# Sampling
# ======================================================================================


# ======================================================================================
# The study
# ======================================================================================

@dataclass(frozen=True)
class ToleranceStudy:
    """The outcome of :func:`tolerance_study` (SI; JSON form :meth:`to_dict`).

    ``names`` are the toleranced fields, ``nominal`` and ``bands`` their nominal values
    and absolute bands; ``X`` (samples, fields) each part's values; ``values`` metric ->
    (samples,) array (NaN where missing); ``stable`` (samples,) the run's oscillation
    verdict; ``ok`` (samples,) whether the part's run gave metrics; ``failures`` one
    ``{"sample", "stage", "message"}`` per failure; ``nominal_metrics`` the nominal
    design's values of the metrics.
    """

    design: ValveDesign
    names: tuple[str, ...]
    nominal: tuple[float, ...]
    bands: tuple[float, ...]
    sources: tuple[str, ...]
    distribution: str
    seed: int
    scenario: str
    backend: str
    X: np.ndarray
    values: dict[str, np.ndarray]
    stable: np.ndarray
    ok: np.ndarray
    failures: tuple[dict, ...]
    nominal_metrics: dict[str, float]
    nominal_stable: bool
    goals: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_GOALS))

    @property
    def samples(self) -> int:
        return int(self.X.shape[0])

    @property
    def failed(self) -> int:
        """Samples whose scenario run gave no metrics (refused or failed)."""
        return int(np.count_nonzero(~self.ok))

    @property
    def static_failed(self) -> int:
        """Samples whose static steady state could not be solved (0 without static)."""
        return sum(1 for f in self.failures if f["stage"] == "static")

    def passes(self) -> dict[str, np.ndarray]:
        """Goal (and ``stability``) -> (samples,) bool: the part meets it."""
        out = {g: self.ok & (self.values[GOAL_METRICS[g]] <= v) for g, v in self.goals.items()}
        out[STABILITY] = self.ok & self.stable
        return out

    @property
    def good(self) -> np.ndarray:
        """(samples,) bool: the part meets every goal and the stability demand."""
        p = self.passes()
        return np.logical_and.reduce(list(p.values()))

    @property
    def yield_percent(self) -> float:
        """Share of all samples (failed ones included, as bad parts) meeting every goal [%]."""
        return 100.0 * float(np.count_nonzero(self.good)) / self.samples

    @property
    def yield_stderr_percent(self) -> float:
        """Binomial standard error of :attr:`yield_percent` [%]: ``sqrt(p (1 - p) / N)``."""
        p = self.yield_percent / 100.0
        return 100.0 * math.sqrt(p * (1.0 - p) / self.samples)

    def stats(self) -> dict[str, dict]:
        """Metric -> :func:`summary_stats` of its values, with ``nominal``, ``unit``."""
        return {k: {**summary_stats(v), "nominal": self.nominal_metrics.get(k),
                    "unit": METRICS[k][0]} for k, v in self.values.items()}

    def drivers(self) -> dict[str, list[dict]]:
        """Metric -> :func:`drivers_of` ranking of the toleranced fields with a band;
        with too few parts for a variance share (no more than its classes: every share
        would be 1) the shares are None."""
        active = [j for j, b in enumerate(self.bands) if b > 0.0]
        names = tuple(self.names[j] for j in active)
        X = self.X[:, active]
        out = {k: drivers_of(X, names, v) for k, v in self.values.items()}
        n = int(np.count_nonzero(self.ok))
        if n <= default_bins(n):
            for rows in out.values():
                for r in rows:
                    r["first_order"] = r["first_order_adjusted"] = None
        return out

    def driver_threshold(self) -> float:
        """The first-order share above which a tolerance counts as a driver
        (:func:`driver_threshold` at this sample: an F test at :data:`DRIVER_ALPHA`,
        Bonferroni over the toleranced fields)."""
        n = int(np.count_nonzero(self.ok))
        fields = sum(1 for b in self.bands if b > 0.0)
        return driver_threshold(n, default_bins(n), fields) if n > 1 else math.nan

    def noise_floor(self) -> float:
        """``first_order`` of an input with no effect, about ``(bins - 1)/(n - 1)``."""
        n = int(np.count_nonzero(self.ok))
        return (default_bins(n) - 1) / (n - 1) if n > 1 else math.nan

    def tolerance_table(self) -> dict[str, dict]:
        """Field -> ``nominal``, ``band`` (SI), ``unit``, ``sigma`` (normal), ``source``."""
        info = ValveDesign.field_info()
        sig = SIGMA_PER_BAND if self.distribution == "normal" else None
        return {n: {"nominal": v, "band": b, "unit": info[n]["unit"],
                    "sigma": b / sig if sig else None, "source": s}
                for n, v, b, s in zip(self.names, self.nominal, self.bands, self.sources,
                                      strict=True)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``samples``, ``failed``, ``metrics`` (name -> mean, std, p05, p50,
        p95, n, nominal, unit), ``yield_percent``, ``drivers`` (the interface keys), and
        ``tolerances``, ``goals``, ``goal_pass_percent``, ``failures``, ..."""
        passes = self.passes()
        reasons: dict[str, int] = {}
        examples: dict[str, str] = {}
        for f in self.failures:  # the same reason with other numbers counts as one
            key = f"{f['stage']}: {_NUMBER.sub('#', f['message'])}"
            reasons[key] = reasons.get(key, 0) + 1
            examples.setdefault(key, f"{f['stage']}: {f['message']}")
        return {
            "samples": self.samples, "failed": self.failed,
            "static_failed": self.static_failed,
            "metrics": self.stats(),
            "yield_percent": self.yield_percent,
            "yield_stderr_percent": self.yield_stderr_percent,
            "goals": dict(self.goals),
            "goal_pass_percent": {k: 100.0 * float(np.count_nonzero(v)) / self.samples
                                  for k, v in passes.items()},
            "nominal_meets": {"every_goal": bool(self._nominal_good()),
                              **self._nominal_passes()},
            "drivers": self.drivers(),
            "driver_method": {
                "spearman": "Spearman rank correlation of the field's value with the metric",
                "first_order": "variance share Var(E[metric | field])/Var(metric), "
                               "equal-count bins (Plischke et al. 2013)",
                "bins": default_bins(int(np.count_nonzero(self.ok))),
                "noise_floor": self.noise_floor(),
                "driver_threshold": self.driver_threshold(),
                "driver_alpha": DRIVER_ALPHA},
            "tolerances": self.tolerance_table(),
            "distribution": self.distribution,
            "sampling": "Latin hypercube, independent fields",
            "seed": self.seed, "scenario": self.scenario, "backend": self.backend,
            "metric_descriptions": {k: v[1] for k, v in METRICS.items()},
            "failures": list(self.failures[:MAX_LISTED_FAILURES]),
            "failure_examples": examples,
            "failure_reasons": reasons,  # numbers shown as '#'; in full in failures
        }

    def _nominal_passes(self) -> dict[str, bool]:
        m = self.nominal_metrics
        out = {g: bool(m.get(GOAL_METRICS[g], math.nan) <= v) for g, v in self.goals.items()}
        out[STABILITY] = bool(self.nominal_stable)
        return out

    def _nominal_good(self) -> bool:
        return all(self._nominal_passes().values())


def _check_goals(goals: Mapping[str, float] | None) -> dict[str, float]:
    out = dict(DEFAULT_GOALS)
    for k, v in (goals or {}).items():
        if k not in GOAL_NAMES:
            raise ParameterError(f"goal {k!r} is unknown; known: {', '.join(GOAL_NAMES)}")
        g = finite(f"goal {k}", v)
        if not g > 0.0:
            raise ParameterError(f"goal {k} = {g:g} must be > 0")
        out[k] = g
    return out


def _check_bands(design: ValveDesign, tolerances: Mapping[str, Tolerance]
                 ) -> tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]:
    """Names, nominal values and absolute bands; each band inside its field's range."""
    info = ValveDesign.field_info()
    names, nominal, bands = [], [], []
    for n, tol in tolerances.items():
        if n not in info:
            close = difflib.get_close_matches(n, list(info), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(f"tolerance on unknown design parameter {n!r}{hint}")
        if not isinstance(tol, Tolerance):
            raise ParameterError(f"tolerance {n} = {tol!r} must be a Tolerance")
        v = float(getattr(design, n))
        b = tol.absolute(n, v)
        m = info[n]
        lo, hi = m["bounds"]
        bad_lo = v - b <= lo if m["low_open"] else v - b < lo
        bad_hi = v + b >= hi if m["high_open"] else v + b > hi
        if b > 0.0 and (bad_lo or bad_hi):
            unit = "" if m["unit"] == "-" else f" {m['unit']}"
            rng = (f"{'(' if m['low_open'] else '['}{lo:g}, {hi:g}"
                   f"{')' if m['high_open'] else ']'}")
            raise ParameterError(
                f"tolerance {n} = +-{b:g}{unit}: the band [{v - b:g}, {v + b:g}]{unit} "
                f"leaves {n}'s accepted range {rng}{unit}")
        names.append(n)
        nominal.append(v)
        bands.append(b)
    band = dict(zip(names, bands, strict=True))
    for side in ("ddelta_1", "ddelta_2"):  # the clearance must stay open over the band
        low = (design.delta - band.get("delta", 0.0)
               + getattr(design, side) - band.get(side, 0.0))
        if side in band and low <= 0.0:
            raise ParameterError(
                f"tolerance {side} = +-{band[side]:g} m: with delta = {design.delta:g} m"
                + (f" +- {band['delta']:g} m" if "delta" in band else "")
                + f" the side's clearance delta + {side} reaches {low:g} m; its band must "
                  "keep it > 0")
    return tuple(names), tuple(nominal), tuple(bands)


def _whole(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ParameterError(f"{name} = {value!r} must be a whole number")
    if not low <= value <= high:
        raise ParameterError(f"{name} = {value} is outside the accepted range [{low}, {high}]")
    return int(value)


def _scenario(scenario: Scenario | str | None, temperature: float | None) -> Scenario:
    from flowdivider.simulation.run import check_scenario

    sc = check_scenario(scenario)
    if temperature is not None:
        from flowdivider.analysis.linearization import check_temperature

        sc = sc.with_options(temperature=check_temperature(temperature))
    return sc


def _static_error(d: ValveDesign, sc: Scenario, effects, phi: float, shares) -> float:
    """Signed friction-free static error [%] of part ``d`` against ``shares`` (the nominal
    split): ``((Q_L1 - s1 Q_s) - (Q_L2 - s2 Q_s)) / Q_s``, loads at ``PL_nom``."""
    from flowdivider import model as m
    from flowdivider.analysis.linearization import equilibrium
    from flowdivider.deadband import loads_at_pressure

    hw = sc.hardware(d)
    qs = hw.Qs_nom if sc.Qs is None else sc.Qs
    p = m.build_params(hw, effects, temperature=sc.temperature)
    # the compiled Newton on the static residual (MINPACK as its fallback)
    u, y = loads_at_pressure(p, qs, phi, hw.PL_nom, solve=equilibrium)
    out = m.outputs(y, p, u)
    return float(((out[m.O_QL1] - shares[0] * qs) - (out[m.O_QL2] - shares[1] * qs))
                 / qs * 100.0)


def _run_metrics(summary: dict, shares: tuple[float, float]) -> dict[str, float]:
    """The metrics of one run's summary; the signed error against the nominal ``shares``
    from Eq. 7 (``(Q_L1ss - Q_L2ss)/Q_s``, window means): with ``Q_L1ss + Q_L2ss = Q_s``
    at steady state, ``e = E_7 - (s1 - s2)`` and Eq. 8 is ``|e|``."""
    mt = summary["metrics"]
    err = float(mt["ess_conventional_percent"]) - 100.0 * (shares[0] - shares[1])
    return {"ess_percent": abs(err), "error_percent": err,
            "ess_run_percent": float(mt["ess_percent"]),
            "dynamic_error": abs(float(mt["ecudy"])),
            "settling_time": float(mt["settling_time"]),
            "pressure_loss": float(mt["pressure_loss"])}


def tolerance_study(design: ValveDesign | None = None,
                    tolerances: Mapping[str, Tolerance] | None = None, samples: int = 200,
                    seed: int = 1, scenario: Scenario | str | None = None,
                    goals: Mapping[str, float] | None = None, backend: str = "fast", *,
                    dist: str = "normal", effects=None, temperature: float | None = None,
                    static: bool = True) -> ToleranceStudy:
    """A Monte Carlo of ``samples`` parts of ``design`` within ``tolerances``.

    Parameters
    ----------
    design : ValveDesign, optional
        The nominal design (default: paper Table 3).
    tolerances : mapping of field name -> Tolerance, optional
        Default :data:`DEFAULT_TOLERANCES`; an empty mapping gives ``samples`` copies of
        the nominal part (zero spread).
    samples : int
        In [:data:`MIN_SAMPLES`, :data:`MAX_SAMPLES`].
    seed : int
        Seed of the Latin hypercube (>= 0); the same seed gives the same parts.
    scenario : Scenario or name, optional
        The test each part runs (default: the standard test).
    goals : mapping, optional
        Overrides of :data:`~flowdivider.studies.objectives.DEFAULT_GOALS`
        (``steady_state_error`` [%], ``dynamic_error`` [m^3], ``pressure_loss`` [Pa]).
    backend : {"fast", "scipy"}
    dist : {"normal", "uniform"}
        Distribution over each band (module docstring).
    effects : Effects, optional
        Model effects of every run and static solve (default: all on).
    temperature : float, optional
        Oil temperature [degC] overriding the scenario's.
    static : bool
        Also solve each part's friction-free static steady state.

    Raises
    ------
    ParameterError
        For a bad argument (unknown field, negative band, a band leaving its field's
        range, a percentage of a zero nominal, samples out of range, ...), or a nominal
        design the scenario refuses; never for one part.
    """
    from flowdivider.simulation import simulate_batch
    from flowdivider.simulation.run import check_backend
    from flowdivider.steady import desired_shares

    base = ValveDesign() if design is None else design
    if not isinstance(base, ValveDesign):
        raise ParameterError(f"design = {base!r} must be a ValveDesign")
    tols = dict(DEFAULT_TOLERANCES if tolerances is None else tolerances)
    n = _whole("samples", samples, MIN_SAMPLES, MAX_SAMPLES)
    seed = _whole("seed", seed, 0, 2**63 - 1)
    if dist not in DISTRIBUTIONS:
        raise ParameterError(f"dist = {dist!r} is not one of {', '.join(DISTRIBUTIONS)}")
    check_backend(backend)
    goal_values = _check_goals(goals)
    names, nominal, bands = _check_bands(base, tols)
    sc = _scenario(scenario, temperature)
    prep = sc.prepare(base, effects)  # the nominal part must run: else bad input
    shares = desired_shares(prep.phi_frac_desired, prep.cda_ratio)
    phi = prep.phi_frac_desired

    Z = sample_deviations(n, len(names), seed, dist) if names else np.zeros((n, 0))
    X = np.asarray(nominal) + Z * np.asarray(bands)
    failures: list[dict] = []
    parts: list[ValveDesign | None] = []
    for i in range(n):
        try:
            parts.append(base.with_values(**dict(zip(names, map(float, X[i]), strict=True))))
        except ParameterError as exc:
            parts.append(None)
            failures.append({"sample": i, "stage": "design", "message": str(exc)})
    built = [i for i in range(n) if parts[i] is not None]
    batch = simulate_batch([parts[i] for i in built] + [base], sc, backend, effects=effects)

    values = {k: np.full(n, np.nan) for k in METRICS}
    stable = np.zeros(n, dtype=bool)
    ok = np.zeros(n, dtype=bool)
    for j, i in enumerate(built):
        s = batch.summaries[j]
        if s is None:
            code = batch.codes[j]
            failures.append({"sample": i, "stage": f"simulation ({code.name})",
                             "message": batch.messages[j]})
            continue
        for k, v in _run_metrics(s, shares).items():
            values[k][i] = v
        stable[i], ok[i] = bool(s["stable"]), True
    nom = batch.summaries[-1]
    if nom is None:
        raise ParameterError(f"the nominal design fails the {sc.name} scenario "
                             f"({batch.messages[-1]}); no tolerance study around it")
    nominal_metrics = _run_metrics(nom, shares)
    if static:
        for i in built:
            try:
                e = _static_error(parts[i], sc, effects, phi, shares)
            except (FlowDividerError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                failures.append({"sample": i, "stage": "static", "message": str(exc)})
                continue
            values["error_static_percent"][i] = e
            values["ess_static_percent"][i] = abs(e)
        try:
            e0 = _static_error(base, sc, effects, phi, shares)
        except (FlowDividerError, ValueError, ArithmeticError, np.linalg.LinAlgError):
            e0 = math.nan  # the nominal's static metrics are then missing, not fatal
        nominal_metrics.update(error_static_percent=e0, ess_static_percent=abs(e0))
    failures.sort(key=lambda f: f["sample"])
    return ToleranceStudy(
        design=base, names=names, nominal=nominal, bands=bands,
        sources=tuple(tols[k].source or "given" for k in names),
        distribution=dist, seed=seed, scenario=sc.name, backend=backend, X=X,
        values=values, stable=stable, ok=ok, failures=tuple(failures),
        nominal_metrics=nominal_metrics, nominal_stable=bool(nom["stable"]),
        goals=goal_values)
