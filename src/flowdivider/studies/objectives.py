"""The design objectives of the paper (Sec. 4) and the goal-attainment cost (Eq. 15).

A design is judged on four qualities (Sec. 4): steady-state error ``%E_ss`` (Eq. 8),
dynamic error ``|E_CUDY|`` (Eq. 12), pressure loss (the drop across the valve in the
more loaded branch), all from the standard test (or any scenario named), and
stability, a *demand* ("D" in Tables 1-2): it must hold, but more of it is worth nothing.
Stability is judged by the linearisation's eigenvalues (least damping ratio, which must
be positive) and by the oscillation detector on the simulated response.

Goal attainment (Eq. 15) is :class:`flowdivider.optimize.goal.GoalSpec`, built by
:func:`goal_spec` with the paper's form ``lambda_i = w_i (F_i - F_i*)/F_i*``
(:meth:`GoalSpec.from_paper`, importance ``w_i`` from Table 2); the paper minimises
``max_i |lambda_i|`` (``form="absolute"``); MATLAB's ``fgoalattain`` minimises
``max_i lambda_i`` (``form="signed"``, beating a goal is not penalised).  The paper
gives no goals or bounds: the defaults below are this project's, chosen so that the
Table 3 design sits near, but not at, the goals.

A failed design (refused by ``ValveDesign``, no equilibrium, solver failure) or an
unstable one is infeasible: :class:`ValveObjective` raises
:class:`flowdivider.optimize.evaluate.Infeasible`, and the evaluator gives it the one
penalty of the optimisers, ``PENALTY + violation`` (:func:`violation`: 1 for a failed
design, ``tanh(max Re(eig) / 1000 s^-1) / 2`` in ``[0, 0.5)`` for an unstable one), so
Complex-RF never accepts it and the GA and NSGA-II rank it behind every feasible design.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import FlowDividerError, ParameterError
from flowdivider.fluid import RATED_TEMPERATURE
from flowdivider.optimize.evaluate import PENALTY, Infeasible
from flowdivider.optimize.goal import GoalSpec

if TYPE_CHECKING:
    from flowdivider.analysis.stability import ModalVerdict

OBJECTIVE_NAMES = ("steady_state_error", "dynamic_error", "pressure_loss", "stability")
#: the three objectives with goals (stability is a demand)
GOAL_NAMES = OBJECTIVE_NAMES[:3]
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
#: scale of the instability measure: largest eigenvalue real part [1/s] at which the
#: violation of an unstable design reaches tanh(1)/2
UNSTABLE_SCALE = 1e3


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

    @property
    def feasible(self) -> bool:
        """Evaluated and stable: the stability demand holds."""
        return self.ok and self.stable

    def vector(self) -> np.ndarray:
        """The three goal objectives ``(%E_ss [%], |E_CUDY| [m^3], pressure loss [Pa])``."""
        return np.array([self.steady_state_error, self.dynamic_error, self.pressure_loss])


def evaluate_design(design: ValveDesign, scenario=None, backend: str = "fast",
                    temperature: float | None = None) -> DesignEvaluation:
    """Simulate ``scenario`` (default: the standard test) and linearise at the nominal point.

    ``temperature`` [degC] is the oil temperature of both (default: the scenario's, 40
    for the standard test); given, it overrides the scenario's.  The design is sized at
    its rated 40 degC whatever the temperature (:func:`flowdivider.model.build_params`).
    The linearisation is the conservative sliding one
    (:mod:`flowdivider.analysis.friction_linear`).
    """
    return evaluate_designs([design], scenario, backend, temperature)[0]


def evaluate_designs(designs, scenario=None, backend: str = "fast",
                     temperature: float | None = None) -> list[DesignEvaluation]:
    """:func:`evaluate_design` of many designs at once: one
    :func:`~flowdivider.simulation.simulate_batch` (the compiled core on threads, each
    design's summary the one ``simulate`` gives), and the eigenvalues of the simulated
    designs at their nominal points, all at once
    (:func:`~flowdivider.analysis.stability.modal_verdicts`: the numbers of
    :func:`~flowdivider.analysis.stability.modal_stability`, to the bit, at a third of
    the cost).  The one path of every evaluation, single or batched, so a point's
    value does not depend on how it was evaluated (an optimisation gives the same best
    design serially, on threads or on Dask).  A design that fails is an evaluation
    with ``ok`` False, never an exception.
    """
    from flowdivider.analysis.linearization import (
        check_temperature,
        nominal_point,
        operating_point,
    )
    from flowdivider.analysis.stability import modal_verdicts
    from flowdivider.scenarios.named import standard_test
    from flowdivider.simulation import simulate_batch

    sc = scenario or standard_test()
    if temperature is not None:
        temperature = check_temperature(temperature)
        if temperature != sc.temperature:  # a copy only when it changes something: the
            # scenario's output grid and sizes are cached per instance
            sc = sc.with_options(temperature=temperature)
    designs = list(designs)
    verdict: dict[int, ModalVerdict | str] = {}

    batch = simulate_batch(designs, sc, backend=backend)
    # each simulated design's nominal operating point (the run's own initial
    # equilibrium when it is that point: the standard test's at the same temperature;
    # else solved here), then the eigenvalue verdicts of all at once (modal_verdicts:
    # modal_stability's numbers, to the bit)
    ops, where = [], []
    for k, (d, summary, ini) in enumerate(zip(designs, batch.summaries, batch.initial,
                                              strict=True)):
        if summary is None:
            continue
        try:
            op = nominal_point(d, *ini, temperature=sc.temperature) if (
                ini is not None) else None
            ops.append(op or operating_point(d, temperature=sc.temperature))
            where.append(k)
        except (FlowDividerError, ValueError, ArithmeticError) as exc:
            verdict[k] = f"{type(exc).__name__}: {exc}"
    verdict.update(zip(where, modal_verdicts(ops), strict=True))
    evs = []
    for k, (summary, msg) in enumerate(zip(batch.summaries, batch.messages, strict=True)):
        if summary is None:
            evs.append(DesignEvaluation(ok=False, message=msg))
            continue
        st = verdict[k]
        if isinstance(st, str) or not st.ok:
            evs.append(DesignEvaluation(ok=False, message=st if isinstance(st, str)
                                        else st.message))
            continue
        m = summary["metrics"]
        stable = bool(st.stable and summary["stable"])
        evs.append(DesignEvaluation(
            ok=True, steady_state_error=float(m["ess_percent"]),
            dynamic_error=abs(float(m["ecudy"])), pressure_loss=float(m["pressure_loss"]),
            stability=st.least_damping_ratio, stable=stable, max_real=st.spectral_abscissa,
            message="" if stable else "unstable (eigenvalues or sustained oscillation)",
            metrics=m))
    return evs


def goal_spec(goals: dict | None = None, weights: dict | None = None,
              form: str = "absolute") -> GoalSpec:
    """Eq. 15 over :data:`GOAL_NAMES`: ``lambda_i = w_i (F_i - F_i*)/F_i*``.

    ``goals`` and ``weights`` (name -> value) override :data:`DEFAULT_GOALS` and
    :data:`DEFAULT_WEIGHTS`; an unknown name, a zero goal or a weight ``<= 0`` is a
    :class:`ParameterError`.
    """
    goals = {**DEFAULT_GOALS, **(goals or {})}
    weights = {**DEFAULT_WEIGHTS, **(weights or {})}
    for k in list(goals) + list(weights):
        if k not in GOAL_NAMES:
            raise ParameterError(f"unknown objective {k!r}; known: {', '.join(GOAL_NAMES)}")
    return GoalSpec.from_paper(GOAL_NAMES, [goals[n] for n in GOAL_NAMES],
                               [weights[n] for n in GOAL_NAMES], form)


def violation(ev: DesignEvaluation) -> float | None:
    """How far ``ev`` is from feasible [-]: None if feasible, 1 if it failed, else
    ``tanh(max(0, max Re(eig)) / UNSTABLE_SCALE) / 2`` in ``[0, 0.5)``."""
    if not ev.ok:
        return 1.0
    if ev.stable:
        return None
    growth = ev.max_real if math.isfinite(ev.max_real) else 0.0
    return 0.5 * math.tanh(max(0.0, growth) / UNSTABLE_SCALE)


def goal_lambdas(ev: DesignEvaluation, goals: dict | None = None,
                 weights: dict | None = None) -> np.ndarray:
    """``lambda_i = w_i (F_i - F_i*)/F_i*`` (paper Eq. 15) for the three goal objectives.

    NaN for a design that could not be evaluated.
    """
    if not ev.ok:
        return np.full(len(GOAL_NAMES), math.nan)
    return goal_spec(goals, weights).lambdas(ev.vector())


def goal_cost(ev: DesignEvaluation, goals: dict | None = None, weights: dict | None = None,
              form: str = "absolute") -> float:
    """Eq. 15 aggregate: ``max |lambda|`` (paper) or ``max lambda`` (fgoalattain).

    An unstable or failed design costs what the optimisers give it,
    ``PENALTY + violation(ev)``.
    """
    spec = goal_spec(goals, weights, form)
    v = violation(ev)
    return PENALTY + v if v is not None else spec(ev.vector())


@dataclass(frozen=True)
class ValveObjective:
    """A picklable ``x -> cost`` for the optimisers: ``x`` holds ``names`` in SI.

    ``base`` supplies every other parameter (default: the Table 3 design with its
    fixed and assumed values); the cost is :attr:`spec` (Eq. 15, built from
    ``goals``, ``weights`` and ``form``) of the three goal objectives; ``vector=True``
    returns them over their goals instead (for NSGA-II).  At an infeasible point
    (failed or unstable design) a call raises
    :class:`~flowdivider.optimize.evaluate.Infeasible` with :func:`violation`.
    """

    names: tuple[str, ...] = tuple(DEFAULT_BOUNDS)
    base: ValveDesign = field(default_factory=ValveDesign)
    scenario_name: str = "standard"
    backend: str = "fast"
    goals: tuple[tuple[str, float], ...] = tuple(DEFAULT_GOALS.items())
    weights: tuple[tuple[str, float], ...] = tuple(DEFAULT_WEIGHTS.items())
    form: str = "absolute"
    vector: bool = False
    temperature: float = RATED_TEMPERATURE
    spec: GoalSpec = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from flowdivider.analysis.linearization import check_temperature

        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "temperature", check_temperature(self.temperature))
        object.__setattr__(self, "spec", goal_spec(dict(self.goals), dict(self.weights),
                                                   self.form))

    def design(self, x: np.ndarray) -> ValveDesign:
        """``base`` with ``names`` set to ``x`` [SI]."""
        return self.base.with_values(**{n: float(v) for n, v in zip(self.names, x,
                                                                      strict=True)})

    def evaluate(self, x: np.ndarray) -> DesignEvaluation:
        """The design at ``x`` simulated and linearised (``ok`` False when it fails)."""
        return self.evaluate_many([x])[0]

    def evaluate_many(self, X) -> list[DesignEvaluation]:
        """:meth:`evaluate` of every point of ``X`` through one batch
        (:func:`evaluate_designs`); a point whose design cannot be built is an
        evaluation with ``ok`` False.  A subclass that overrides :meth:`evaluate` alone
        (a stand-in model) is evaluated point by point through it."""
        from flowdivider.scenarios.named import get_scenario

        if type(self).evaluate is not _BATCHED_EVALUATE:
            return [self.evaluate(np.asarray(x, dtype=float)) for x in X]
        evs: list[DesignEvaluation | None] = []
        designs, where = [], []
        for x in X:
            try:
                designs.append(self.design(np.asarray(x, dtype=float)))
                where.append(len(evs))
                evs.append(None)
            except ParameterError as exc:
                evs.append(DesignEvaluation(ok=False, message=str(exc)))
        if designs:
            got = evaluate_designs(designs, get_scenario(self.scenario_name), self.backend,
                                   temperature=self.temperature)
            for i, ev in zip(where, got, strict=True):
                evs[i] = ev
        return evs  # type: ignore[return-value]

    @property
    def in_process(self) -> bool:
        """The compiled backend evaluates a batch on threads in this process
        (:class:`~flowdivider.optimize.evaluate.Evaluator`); the reference backend is
        plain Python and needs processes for parallelism."""
        return self.backend == "fast"

    def evaluate_batch(self, X) -> list:
        """What :meth:`__call__` returns (or the :class:`Infeasible` it raises) for
        every point, from one batch: the optimisers' batch path."""
        return [self._value(ev) for ev in self.evaluate_many(X)]

    def _value(self, ev: DesignEvaluation):
        v = violation(ev)
        if v is not None:
            return Infeasible(ev.message or "infeasible design", violation=v)
        if self.vector:
            return ev.vector() / np.asarray(self.spec.goals)
        return self.spec(ev.vector())

    def cost(self, ev: DesignEvaluation) -> float:
        """The scalar cost of an evaluation (``PENALTY + violation`` if infeasible)."""
        v = violation(ev)
        return PENALTY + v if v is not None else self.spec(ev.vector())

    def __call__(self, x: np.ndarray):
        value = self._value(self.evaluate(np.asarray(x, dtype=float)))
        if isinstance(value, Infeasible):
            raise value
        return value

    def run_config(self) -> dict:
        """Everything that decides a value, JSON-ready, for the run's configuration
        (:func:`flowdivider.optimize.minimize`): a resume with another base design
        (any field), scenario or scenario option, backend, temperature, parameter
        list, goal, weight or form is refused, naming the setting that differs."""
        from flowdivider.files import jsonable
        from flowdivider.scenarios.named import get_scenario

        options = get_scenario(self.scenario_name).to_dict()
        options.pop("temperature", None)  # the run's own, below
        return jsonable({
            "parameters": list(self.names),
            "base_design": {n: getattr(self.base, n) for n in self.base.names()},
            "scenario": self.scenario_name,
            "scenario_options": options,
            "backend": self.backend,
            "temperature": self.temperature,
            "goals": dict(self.goals),
            "weights": dict(self.weights),
            "form": self.form,
            "vector": self.vector,
        })

    def describe(self) -> str:
        """Stable text for run configurations (a resume with other goals, or at another
        oil temperature, is refused)."""
        return (f"names={list(self.names)}, scenario={self.scenario_name!r}, "
                f"backend={self.backend!r}, spec={self.spec.to_dict()}, vector={self.vector}, "
                f"temperature={self.temperature!r}, base={self.base!r}")


#: :meth:`ValveObjective.evaluate` as defined here, which :meth:`~ValveObjective.
#: evaluate_many` batches; a replaced one (a subclass's, a test's stand-in) is called
#: point by point
_BATCHED_EVALUATE = ValveObjective.evaluate
