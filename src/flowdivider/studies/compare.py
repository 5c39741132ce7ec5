"""Designs side by side through one scenario (``flowdivider compare``).

For each design :func:`compare_designs` gathers, all SI:

* the scenario's metrics (paper Eqs. 7-14, ``pressure_loss``), the run's steady and
  oscillation verdicts: every design through one :func:`flowdivider.simulation.
  simulate_batch` call (a design that fails is reported, the rest complete);
* the small-signal stability verdict (:func:`flowdivider.analysis.stability.stability`,
  eigenvalues and Routh-Hurwitz) and
* the static steady state with friction's stick band
  (:func:`flowdivider.deadband.steady_state`: friction-free ``%E_ss``, the signed error
  at the band's edges, the valve's pressure loss there),

both of the design as the scenario's hardware realises it (:meth:`Scenario.hardware`:
the rig's plumbing volumes and pilot line) at the scenario's spool angle ``phi_frac``,
source flow (the design's nominal one when the scenario has none) and oil temperature,
the loads at the design's nominal load pressure; and the design's own ``dPt`` (its
parameter: the pressure loss it was sized for).  An unstable design is a result of the
comparison, not a failure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.scenario import Scenario

__all__ = ["Comparison", "DesignResult", "compare_designs", "unique_names"]


def unique_names(names: Sequence[str]) -> list[str]:
    """``names`` with repeats made unique: the second ``"a"`` becomes ``"a-2"``, the
    third ``"a-3"`` (skipping any name already taken)."""
    given = set(names)
    used: set[str] = set()
    out: list[str] = []
    for n in names:
        name, k = n, 1
        while name in used or (name != n and name in given):
            k += 1
            name = f"{n}-{k}"
        used.add(name)
        out.append(name)
    return out


@dataclass(frozen=True)
class DesignResult:
    """One design of a :class:`Comparison` (SI).

    ``metrics`` are the scenario's (empty when the run failed, then ``message`` says
    why); ``simulation_stable`` the run's oscillation check, ``steady`` its steady
    verdict at the end of the record; ``stable``, ``routh_hurwitz_stable`` and
    ``spectral_abscissa`` [1/s] the linearisation's (None when it could not be made);
    ``dPt`` the design's parameter [Pa]; ``steady_pressure_loss`` [Pa],
    ``static_ess_percent`` [%] and ``stick_band_percent`` (signed error at the band's
    edges, low to high [%]) the static steady state's; ``result`` the full
    :class:`~flowdivider.simulation.SimulationResult` when the series were kept.
    """

    name: str
    design: ValveDesign
    metrics: dict = field(default_factory=dict)
    simulation_stable: bool | None = None
    steady: bool | None = None
    stable: bool | None = None
    routh_hurwitz_stable: bool | None = None
    spectral_abscissa: float | None = None
    dPt: float = math.nan
    steady_pressure_loss: float | None = None
    static_ess_percent: float | None = None
    stick_band_percent: tuple[float, float] | None = None
    initial: dict = field(default_factory=dict)
    final: dict = field(default_factory=dict)
    messages: tuple[str, ...] = ()
    result: Any = None

    @property
    def ok(self) -> bool:
        """Every part (run, linearisation, static steady state) was computed."""
        return not self.messages

    def to_dict(self) -> dict:
        """JSON-ready (interface.md: ``name``, ``metrics``, ``stable``), SI."""
        return {
            "name": self.name, "ok": self.ok, "messages": list(self.messages),
            "metrics": dict(self.metrics), "stable": self.stable,
            "routh_hurwitz_stable": self.routh_hurwitz_stable,
            "spectral_abscissa": self.spectral_abscissa,
            "simulation_stable": self.simulation_stable, "steady": self.steady,
            "dPt": self.dPt, "steady_pressure_loss": self.steady_pressure_loss,
            "static_ess_percent": self.static_ess_percent,
            "stick_band_percent": (None if self.stick_band_percent is None else
                                   list(self.stick_band_percent)),
            "initial": dict(self.initial), "final": dict(self.final),
        }


@dataclass(frozen=True)
class Comparison:
    """Designs through one scenario, in the order given; :meth:`differing_parameters`
    names the design parameters that are not the same in all of them."""

    scenario: Scenario
    designs: tuple[DesignResult, ...]

    @property
    def names(self) -> list[str]:
        return [d.name for d in self.designs]

    def differing_parameters(self) -> list[str]:
        """Design parameters whose value is not the same in every design, field order."""
        first = self.designs[0].design.to_dict() if self.designs else {}
        return [n for n in first
                if any(getattr(d.design, n) != first[n] for d in self.designs[1:])]

    def title(self) -> str:
        """``"standard scenario, phi/phi0 = 0.5, 2 designs"`` (for figures)."""
        from flowdivider.plots.response import spool_angle_label

        n = len(self.designs)
        return (f"{self.scenario.name} scenario, {spool_angle_label(self.scenario)}, "
                f"{n} design{'s' if n != 1 else ''}")

    def to_dict(self) -> dict:
        """JSON-ready: ``scenario``, ``scenario_options``, ``designs`` (list of
        :meth:`DesignResult.to_dict`), ``differing_parameters`` (name -> value per
        design)."""
        return {
            "scenario": self.scenario.name,
            "scenario_options": self.scenario.to_dict(),
            "designs": [d.to_dict() for d in self.designs],
            "differing_parameters": {n: [getattr(d.design, n) for d in self.designs]
                                     for n in self.differing_parameters()},
        }


def compare_designs(designs: Sequence[tuple[str, ValveDesign]],
                    scenario: Scenario | str | None = None, *, backend: str = "fast",
                    keep_series: bool = False) -> Comparison:
    """Run every design through ``scenario`` and gather what tells them apart.

    Parameters
    ----------
    designs : sequence of (name, ValveDesign)
        At least one; repeated names are made unique (:func:`unique_names`).
    scenario : Scenario or str, optional
        Default: the standard test; a name as :func:`flowdivider.simulation.simulate`
        takes.
    backend : str
        Simulation backend (``"fast"`` or ``"scipy"``).
    keep_series : bool
        Keep every run's :class:`~flowdivider.simulation.SimulationResult` (for plots).

    Returns
    -------
    Comparison
        A design that cannot be run, linearised or solved statically is reported in
        its :attr:`DesignResult.messages`; the others complete.

    Raises
    ------
    ParameterError
        No designs, an entry that is not ``(str, ValveDesign)``, an unknown scenario
        or backend.
    """
    from flowdivider.simulation import simulate_batch
    from flowdivider.simulation.run import check_scenario

    pairs = list(designs)
    if not pairs:
        raise ParameterError("designs is empty; give at least one (name, ValveDesign)")
    for i, pair in enumerate(pairs):
        if (not isinstance(pair, tuple) or len(pair) != 2 or not isinstance(pair[0], str)
                or not isinstance(pair[1], ValveDesign)):
            raise ParameterError(f"designs[{i}] must be a (name, ValveDesign) pair, got "
                                 f"{type(pair).__name__}")
    sc = check_scenario(scenario)
    names = unique_names([n for n, _ in pairs])
    batch = simulate_batch([d for _, d in pairs], sc, backend, keep_series=keep_series)
    out = []
    for i, (name, (_, design)) in enumerate(zip(names, pairs, strict=True)):
        summary = batch.summaries[i]
        messages = [] if summary is not None else [f"simulation: {batch.messages[i]}"]
        run = summary or {}
        metrics = run.get("metrics", {})
        hw = _hardware(design, sc)
        lin, msg = _stability(hw, sc)
        messages += [msg] if msg else []
        st, msg = _steady(hw, sc)
        messages += [msg] if msg else []
        out.append(DesignResult(
            name=name, design=design, metrics=dict(metrics),
            simulation_stable=run.get("stable"),
            steady=None if summary is None else bool(metrics.get("steady", True)),
            stable=None if lin is None else bool(lin.stable),
            routh_hurwitz_stable=None if lin is None else bool(lin.routh_hurwitz_stable),
            spectral_abscissa=None if lin is None else float(lin.spectral_abscissa),
            dPt=float(design.dPt),
            steady_pressure_loss=None if st is None else float(st.steady.pressure_loss),
            static_ess_percent=None if st is None else float(st.ess_percent),
            stick_band_percent=None if st is None else (float(st.stick_band_percent[0]),
                                                        float(st.stick_band_percent[1])),
            initial=dict(run.get("initial", {})), final=dict(run.get("final", {})),
            messages=tuple(messages),
            result=batch.results[i] if keep_series else None))
    return Comparison(scenario=sc, designs=tuple(out))


def _hardware(design: ValveDesign, sc: Scenario) -> ValveDesign:
    """The design as the scenario's hardware realises it (the rig's plumbing volumes
    and pilot line, :meth:`Scenario.hardware`); the design itself if that fails (the run
    reports why)."""
    try:
        return sc.hardware(design)
    except (ParameterError, SolverError, ArithmeticError):
        return design


def _qs(design: ValveDesign, sc: Scenario) -> float:
    return float(design.Qs_nom if sc.Qs is None else sc.Qs)


def _stability(design: ValveDesign, sc: Scenario):
    """The linearisation's verdict at the scenario's operating point, or a message."""
    from flowdivider.analysis.stability import stability

    try:
        return stability(design, phi_frac=sc.phi_frac, Qs=_qs(design, sc),
                         temperature=sc.temperature), ""
    except (ParameterError, SolverError, ArithmeticError) as e:
        return None, f"stability: {e}"


def _steady(design: ValveDesign, sc: Scenario):
    """The static steady state with its stick band at the scenario's point, or a
    message."""
    from flowdivider.deadband import steady_state

    try:
        return steady_state(design, phi_frac=sc.phi_frac, qs=_qs(design, sc),
                            temperature=sc.temperature), ""
    except (ParameterError, SolverError, ArithmeticError) as e:
        return None, f"steady state: {e}"
