"""The design objectives of the paper (Sec. 4) and the goal-attainment cost (Eq. 15).

A design is judged on four qualities (Sec. 4): steady-state error ``%E_ss`` (Eq. 8),
dynamic error ``|E_CUDY|`` (Eq. 12), pressure loss (the drop across the valve in the
more loaded branch), all from the standard test (or any scenario named), and
stability, a *demand* ("D" in Tables 1-2): it must hold, but more of it is worth nothing.
Stability is judged by the linearisation's eigenvalues (least damping ratio, which must
be positive) and by the oscillation detector on the simulated response.

Goal attainment (Eq. 15): ``lambda_i = w_i (F_i - F_i*)/F_i*``; the paper minimises
``max_i |lambda_i|`` (``form="absolute"``); MATLAB's ``fgoalattain`` minimises
``max_i lambda_i`` (``form="signed"``, beating a goal is not penalised).  The paper
gives no goals or bounds: the defaults below are this project's, chosen so that the
Table 3 design sits near, but not at, the goals.  A failed design (refused by
``ValveDesign``, no equilibrium, solver failure) or an unstable one is a valid,
penalised evaluation: ``cost = PENALTY + (violation)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import FlowDividerError, ParameterError

OBJECTIVE_NAMES = ("steady_state_error", "dynamic_error", "pressure_loss", "stability")
#: goals F_i* (project defaults; the paper gives none): %E_ss [%], |E_CUDY| [m^3],
#: pressure loss [Pa]
DEFAULT_GOALS = {"steady_state_error": 0.05, "dynamic_error": 5e-6, "pressure_loss": 5e6}
#: weights w_i from the paper's Table 2 ("D" for stability: a demand, not a weight)
DEFAULT_WEIGHTS = {"steady_state_error": 3.0, "dynamic_error": 3.0, "pressure_loss": 1.0}
#: the optimised parameters (paper Table 2-3) and their default bounds [SI]: a spool of
#: 8-20 mm radius, grooves 0.5-2.5 mm wide (deeper than h_g = 0.25 mm), 3-15 MPa total
#: drop, 30-95 % of it across the fixed orifices, notches 15-90 % open when centred
DEFAULT_BOUNDS = {
    "r": (8e-3, 20e-3),
    "b": (0.5e-3, 2.5e-3),
    "dPt": (3e6, 15e6),
    "PoPt": (0.3, 0.95),
    "Fo": (0.15, 0.9),
}
#: cost of a failed evaluation (any real design scores far below it)
PENALTY = 1e3


@dataclass(frozen=True)
class DesignEvaluation:
    """The four qualities of one design; ``ok`` False when it could not be evaluated."""

    ok: bool
    steady_state_error: float = math.nan  # %E_ss, Eq. 8 [%]
    dynamic_error: float = math.nan       # |E_CUDY|, Eq. 12 [m^3]
    pressure_loss: float = math.nan       # [Pa]
    stability: float = math.nan           # least damping ratio of the linearisation [-]
    stable: bool = False
    max_real: float = math.nan            # largest real part of the eigenvalues [1/s]
    message: str = ""
    metrics: dict = field(default_factory=dict)

    def vector(self) -> np.ndarray:
        return np.array([self.steady_state_error, self.dynamic_error, self.pressure_loss])


def evaluate_design(design: ValveDesign, scenario=None, backend: str = "fast"
                    ) -> DesignEvaluation:
    """Simulate ``scenario`` (default: the standard test) and linearise at the nominal point."""
    from flowdivider.analysis.stability import stability
    from flowdivider.scenarios.scenario import standard_test
    from flowdivider.simulation import simulate

    try:
        res = simulate(design, scenario or standard_test(), backend=backend)
        st = stability(design)
    except (FlowDividerError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return DesignEvaluation(ok=False, message=f"{type(exc).__name__}: {exc}")
    m = res.metrics
    zeta = float(np.min(st.damping_ratios)) if len(st.damping_ratios) else math.nan
    stable = bool(st.stable and res.stable)
    return DesignEvaluation(
        ok=True, steady_state_error=float(m["ess_percent"]),
        dynamic_error=abs(float(m["ecudy"])), pressure_loss=float(m["pressure_loss"]),
        stability=zeta, stable=stable, max_real=float(np.max(np.real(st.eigenvalues))),
        message="" if stable else "unstable (eigenvalues or sustained oscillation)",
        metrics=m)


def goal_lambdas(ev: DesignEvaluation, goals: dict | None = None,
                 weights: dict | None = None) -> np.ndarray:
    """``lambda_i = w_i (F_i - F_i*)/F_i*`` (paper Eq. 15) for the three goal objectives."""
    goals = goals or DEFAULT_GOALS
    weights = weights or DEFAULT_WEIGHTS
    names = OBJECTIVE_NAMES[:3]
    F = ev.vector()
    return np.array([weights[n] * (F[i] - goals[n]) / goals[n] for i, n in enumerate(names)])


def goal_cost(ev: DesignEvaluation, goals: dict | None = None, weights: dict | None = None,
              form: str = "absolute") -> float:
    """Eq. 15 aggregate: ``max |lambda|`` (paper) or ``max lambda`` (fgoalattain).

    The stability demand is a penalty: an unstable or failed design costs ``PENALTY``
    plus its violation (the largest eigenvalue real part, scaled), so that the
    optimisers are pushed back toward stable designs without ever crashing.
    """
    if form not in ("absolute", "signed"):
        raise ParameterError(f"form = {form!r} is not one of 'absolute', 'signed'")
    if not ev.ok:
        return 2.0 * PENALTY
    if not ev.stable:
        return PENALTY + max(0.0, math.tanh(ev.max_real / 1e3)) * PENALTY / 2
    lam = goal_lambdas(ev, goals, weights)
    return float(np.max(np.abs(lam)) if form == "absolute" else np.max(lam))


@dataclass(frozen=True)
class ValveObjective:
    """A picklable ``x -> cost`` for the optimisers: ``x`` holds ``names`` in SI.

    ``base`` supplies every other parameter (default: the Table 3 design with its
    fixed and assumed values); ``vector=True`` returns the three goal objectives
    (for NSGA-II) instead of the scalar goal-attainment cost.
    """

    names: tuple[str, ...] = tuple(DEFAULT_BOUNDS)
    base: ValveDesign = field(default_factory=ValveDesign)
    scenario_name: str = "standard"
    backend: str = "fast"
    goals: tuple[tuple[str, float], ...] = tuple(DEFAULT_GOALS.items())
    weights: tuple[tuple[str, float], ...] = tuple(DEFAULT_WEIGHTS.items())
    form: str = "absolute"
    vector: bool = False

    def design(self, x: np.ndarray) -> ValveDesign:
        return self.base.with_values(**{n: float(v) for n, v in zip(self.names, x,
                                                                      strict=True)})

    def evaluate(self, x: np.ndarray) -> DesignEvaluation:
        from flowdivider.scenarios.scenario import get_scenario

        try:
            d = self.design(x)
        except ParameterError as exc:
            return DesignEvaluation(ok=False, message=str(exc))
        return evaluate_design(d, get_scenario(self.scenario_name), self.backend)

    def __call__(self, x: np.ndarray):
        ev = self.evaluate(np.asarray(x, dtype=float))
        if self.vector:
            if not (ev.ok and ev.stable):
                return np.full(3, PENALTY)
            return ev.vector() / np.array([g for _, g in self.goals])
        return goal_cost(ev, dict(self.goals), dict(self.weights), self.form)
