"""Loads as components: what each outlet of the divider drains into.

Each load is a small frozen dataclass in the manner of Hopsan's components: its
parameters are fields that state their unit, description, default and source
(:meth:`Load.parameters` lists them), and :meth:`Load.signals` turns them into the
model's inputs for one branch: the load orifice area ``A_L`` [m^2], the commanded
back-pressure ``Pc_cmd`` [Pa] and a cylinder's external force ``F`` [N]
(``model.INPUT_NAMES``).  Every load obeys the
model's load law (``model.model_eval``, paper Eqs. 1-2 applied to the load)

.. math::
    Q_L = C_d A_L \\sqrt{2 (P_L - P_c)/\\rho}, \\qquad
    \\frac{dP_c}{dt} = \\frac{P_{c,cmd} - P_c}{\\tau_{load}}

so a load is fixed by the signals it feeds into it:

* :class:`OrificeLoad`: a load orifice to tank (``Pc = 0``), sized for a steady load
  pressure and optionally stepped to another (the paper's standard test, Sec. 4).
* :class:`SettingLoad`: a pressure-setting load (the rig's counterbalance valves, Sec. 5,
  Fig. 8): a relief-type setting plus an override orifice ``A_cb``; the setting follows
  its command with the lag ``tau_load``, and the rig's bypass valve drops the command at
  a step (so the drop is "not a true step", Fig. 10).

* :class:`CylinderLoad`: a load cylinder (bore, rod, stroke, moving mass, Coulomb and
  viscous friction, external force versus time, line volume).  It has dynamics of its
  own (travel and speed, :class:`LoadWithStates`), which the model integrates in its
  cylinder states ``y, yd`` (``model.set_cylinders``, docs/model.md Sec. 5.1): its
  signals are ``A_L = 0``, ``Pc_cmd = 0`` and the force ``F(t)``, and
  :func:`connect_loads` puts its parameters into the model's parameter vector.
  :class:`CylinderCircuit` is the two-cylinder circuit of the ``sync`` scenario: both
  cylinders and their loads, sized relative to a design's ``PL_nom``.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.scenarios.signals import Constant, Ramp, Signal, Step
from flowdivider.validate import finite, in_range, of_type, positive

__all__ = ["CylinderCircuit", "CylinderLoad", "Load", "LoadContext", "LoadParameter",
           "LoadSignals", "LoadWithStates", "OrificeLoad", "SettingLoad",
           "connect_loads", "line_volume", "load_orifice_area"]


def load_orifice_area(q: float, dp: float, Cd: float, rho: float) -> float:
    r"""Orifice area that passes ``q`` at the pressure drop ``dp`` (Eqs. 1-2 inverted).

    .. math::
        A_L = \frac{Q}{C_d \sqrt{2 \Delta p / \rho}}

    Parameters
    ----------
    q : float
        Flow through the orifice [m^3/s], > 0.
    dp : float
        Pressure drop across it [Pa], > 0 (turbulent regime, ``dp >> p_cr``).
    Cd : float
        Discharge coefficient [-].
    rho : float
        Oil density [kg/m^3].

    Returns
    -------
    float
        Area [m^2].

    Examples
    --------
    The paper's standard test: half of 1e-3 m^3/s at 10 MPa, Cd = 0.61, 870 kg/m^3.

    >>> round(load_orifice_area(0.5e-3, 10e6, 0.61, 870.0) * 1e6, 3)  # mm^2
    5.406
    """
    positive("load flow", q, "m^3/s")
    positive("load pressure drop", dp, "Pa")
    return q / (Cd * math.sqrt(2.0 * dp / rho))


def _param(default: Any, unit: str, description: str, source: str) -> Any:
    return field(default=default,
                 metadata={"unit": unit, "description": description, "source": source})


@dataclass(frozen=True)
class LoadParameter:
    """One stated parameter of a load component (Hopsan style)."""

    name: str
    unit: str
    default: Any
    description: str
    source: str


@dataclass(frozen=True)
class LoadContext:
    """What a load needs to know of the circuit it is connected to.

    Attributes
    ----------
    design : ValveDesign
        The design as the scenario's hardware realises it (its ``Cd`` sizes the load
        orifices).
    q_branch : float
        Flow of this branch [m^3/s] the load is sized for (half the source flow at
        50:50; the valve's own share at another ratio).
    rho : float or None
        Oil density of the run [kg/m^3] (at its temperature; None: the design's rated
        ``rho``), so that the loads sit at their pressure whatever the oil temperature,
        as a test engineer sets them by their gauges.
    """

    design: ValveDesign
    q_branch: float
    rho: float | None = None


@dataclass(frozen=True)
class LoadSignals:
    """A load's model inputs for its branch: ``A_L`` [m^2], ``Pc_cmd`` [Pa] and, for a
    cylinder, its external force ``F`` [N] (0 for the other loads)."""

    A_L: Signal
    Pc_cmd: Signal
    F: Signal = field(default_factory=lambda: Constant(0.0))


class Load(ABC):
    """A load on one outlet of the divider, stating its parameters and making its signals.

    Subclasses are frozen dataclasses whose fields are the parameters (declared with
    unit, description and source metadata).
    """

    #: names of the load's own states (none: the load is an algebraic law plus the
    #: model's back-pressure lag); a cylinder lists ``("y", "yd")``
    state_names: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def parameters(cls) -> tuple[LoadParameter, ...]:
        """The stated parameters: name, unit, default, description and source."""
        return tuple(LoadParameter(f.name, f.metadata.get("unit", ""), f.default,
                                   f.metadata.get("description", ""),
                                   f.metadata.get("source", ""))
                     for f in fields(cls))  # type: ignore[arg-type]

    @abstractmethod
    def signals(self, ctx: LoadContext) -> LoadSignals:
        """The model inputs ``A_L(t)``, ``Pc_cmd(t)`` and ``F(t)`` of this load's branch."""

    def lag_time(self) -> float | None:
        """Time constant of the back-pressure's response to its command [s].

        None: the command never changes, so the lag plays no part (the model's single
        ``tau_load`` parameter is then free for the other branch).
        """
        return None


@runtime_checkable
class LoadWithStates(Protocol):
    """What a load with dynamics of its own (a cylinder) implements.

    The model integrates such states itself (its state vector has room for one load
    cylinder per outlet, ``model.S_Y1 .. S_YD2``), so a load with states names them,
    says which model states hold them on each branch, and gives their values at the
    start of a run; :func:`connect_loads` refuses any other kind, which no backend
    integrates.
    """

    state_names: tuple[str, ...]

    def model_states(self, branch: int) -> tuple[int, ...]:
        """Indices into ``model.STATE_NAMES`` of this load's states on ``branch`` (1, 2)."""
        ...

    def initial_state(self, ctx: LoadContext) -> np.ndarray:
        """The load's states at the start of the run."""
        ...


@dataclass(frozen=True)
class OrificeLoad(Load):
    """A load orifice to tank, sized for a steady load pressure (paper Sec. 4).

    The area passes the branch flow at ``P_L`` (:func:`load_orifice_area`); at
    ``step_time`` it is reduced to ``A_L sqrt(P_L / P_L_after)``, the area that passes the
    same flow at ``P_L_after``.  The back-pressure command is 0 (tank).
    """

    P_L: float = _param(10.0e6, "Pa", "steady load pressure the orifice is sized for",
                        "paper Sec. 4: both loads 10 MPa")
    P_L_after: float | None = _param(None, "Pa",
                                     "steady load pressure after the step (None: no step)",
                                     "paper Sec. 4: branch 1 -> 15 MPa")
    step_time: float = _param(0.4, "s", "time the orifice is reduced",
                              "paper Sec. 4: 0.4 s")

    def __post_init__(self) -> None:
        positive("P_L", self.P_L, "Pa")
        if self.P_L_after is not None:
            positive("P_L_after", self.P_L_after, "Pa")
        finite("step_time", self.step_time)

    def signals(self, ctx: LoadContext) -> LoadSignals:
        d = ctx.design
        args = (self.P_L, self.P_L_after, self.step_time, ctx.q_branch, d.Cd,
                d.rho if ctx.rho is None else ctx.rho)
        try:
            return _orifice_signals_kept(*args)
        except TypeError:  # a number given as a 0-d array (not hashable): made anew
            return _orifice_signals(*args)


def _orifice_signals(P_L: float, P_L_after: float | None, step_time: float, q: float,
                     Cd: float, rho: float) -> LoadSignals:
    """:meth:`OrificeLoad.signals` of its numbers (frozen values: kept, as an
    optimiser's candidates mostly share them; the same objects then key the kept
    segments, :func:`~flowdivider.scenarios.signals.segments`)."""
    a = load_orifice_area(q, P_L, Cd, rho)
    a_l: Signal = Constant(a)
    if P_L_after is not None:
        a_l = Step(step_time, a, a * math.sqrt(P_L / P_L_after))
    return LoadSignals(A_L=a_l, Pc_cmd=Constant(0.0))


_orifice_signals_kept = functools.lru_cache(maxsize=256)(_orifice_signals)


@dataclass(frozen=True)
class SettingLoad(Load):
    """A pressure-setting (counterbalance) load with a bypass step (paper Sec. 5, Fig. 8).

    A relief-type characteristic: the setting ``Pc`` plus an override orifice of area
    ``A_cb``.  At ``step_time`` the rig's three-way bypass valve switches the load out,
    so the setting command drops by ``dP_bypass``; the setting follows with the lag
    ``tau_load``.
    """

    P_set: float = _param(5.0e6, "Pa", "load setting before the step",
                          "assumed (not given in the paper)")
    A_cb: float = _param(5e-5, "m^2", "override orifice area of the counterbalance valve",
                         "assumed")
    tau_load: float = _param(0.05, "s", "response time constant of the setting",
                             "assumed: Fig. 10 builds dP_L over tens of ms")
    dP_bypass: float = _param(0.0, "Pa", "drop of the setting when bypassed at step_time",
                              "paper Fig. 9: dP_L = 1640 kPa on branch 1")
    step_time: float = _param(0.5, "s", "time the bypass valve switches",
                              "paper Fig. 9-10")

    def __post_init__(self) -> None:
        positive("P_set", self.P_set, "Pa")
        positive("A_cb", self.A_cb, "m^2")
        positive("tau_load", self.tau_load, "s")
        in_range("dP_bypass", self.dP_bypass, 0.0, self.P_set, unit="Pa")
        finite("step_time", self.step_time)

    def signals(self, ctx: LoadContext) -> LoadSignals:
        pc: Signal = Constant(self.P_set)
        if self.dP_bypass > 0:
            pc = Step(self.step_time, self.P_set, self.P_set - self.dP_bypass)
        return LoadSignals(A_L=Constant(self.A_cb), Pc_cmd=pc)

    def lag_time(self) -> float | None:
        return self.tau_load


@dataclass(frozen=True)
class CylinderLoad(Load):
    r"""A load cylinder on one outlet: the line feeds its cap side, the rod side drains
    to tank (docs/model.md Sec. 5.1, ``model.set_cylinders``).

    Its piston obeys Newton's law in the model's cylinder states (``y`` the travel from
    the start, ``yd`` its speed):

    .. math::
        m \ddot y = A_c P_L - F(t) - B \dot y - F_c \tanh(\dot y / v_{cc}) + F_{stop}

    so at a steady speed the load pressure is :meth:`load_pressure`, ``(F + B yd +
    F_c)/A_c``, and the speed is the branch flow over the piston area, ``yd = Q/A_c``.
    The rod side is at 0 gauge: the rod's diameter sets the annulus (the return flow,
    :attr:`annulus_area`), not the force.  ``line_volume`` is the oil between the outlet
    and the piston at the start (hose and the cap's dead volume), added to the valve's
    own ``V_L`` by the scenario (the model has one ``V_L`` for both branches).
    """

    state_names: ClassVar[tuple[str, ...]] = ("y", "yd")

    bore: float = _param(0.05, "m", "piston (bore) diameter", "assumed: ISO 3320 50 mm bore")
    rod: float = _param(0.028, "m", "rod diameter", "assumed: ISO 3320 50/28")
    stroke: float = _param(0.5, "m", "stroke", "assumed")
    y0: float = _param(0.01, "m", "start position from the cap-end stop",
                       "assumed: clear of the cap-end stop")
    mass: float = _param(200.0, "kg", "moving mass of piston, rod and load", "assumed")
    F_coulomb: float = _param(200.0, "N", "Coulomb (seal) friction",
                              "assumed: about 1 % of the force at 10 MPa")
    B_viscous: float = _param(2000.0, "N s/m", "viscous friction coefficient",
                              "assumed: 0.5 kN at 0.25 m/s")
    force: Signal = _param(Constant(0.0), "N", "external load force versus time",
                           "scenario (a constant, step or ramp)")
    line_volume: float = _param(0.0, "m^3",
                                "line volume from the outlet to the piston at the start",
                                "assumed")

    def __post_init__(self) -> None:
        positive("bore", self.bore, "m")
        positive("stroke", self.stroke, "m")
        if not 0.0 <= self.rod < self.bore:
            raise ParameterError(f"rod = {self.rod:g} m must be in [0, bore) = [0, "
                                 f"{self.bore:g}) m: the rod is narrower than the bore")
        if not 0.0 <= self.y0 < self.stroke:
            raise ParameterError(f"stroke = {self.stroke:g} m must exceed the start "
                                 f"position y0 = {self.y0:g} m (the piston starts y0 off "
                                 f"the cap end)")
        positive("mass", self.mass, "kg")
        in_range("F_coulomb", self.F_coulomb, 0.0, 1e9, low_open=False, unit="N")
        in_range("B_viscous", self.B_viscous, 0.0, 1e9, low_open=False, unit="N s/m")
        of_type("force", self.force, Signal, "a Signal (Constant, Step, Ramp)")
        in_range("line_volume", self.line_volume, 0.0, 1.0, low_open=False, unit="m^3")

    @property
    def area(self) -> float:
        """Piston (cap-side) area ``pi bore^2 / 4`` [m^2]."""
        return math.pi * self.bore ** 2 / 4.0

    @property
    def annulus_area(self) -> float:
        """Rod-side (annulus) area ``pi (bore^2 - rod^2) / 4`` [m^2]."""
        return math.pi * (self.bore ** 2 - self.rod ** 2) / 4.0

    def load_pressure(self, force: float, speed: float) -> float:
        """Cap pressure [Pa] that moves the piston at a steady ``speed`` [m/s] > 0
        against ``force`` [N]: the force balance ``(F + B yd + F_c) / A_c``."""
        return (force + self.B_viscous * speed + self.F_coulomb) / self.area

    def signals(self, ctx: LoadContext) -> LoadSignals:
        return LoadSignals(A_L=Constant(0.0), Pc_cmd=Constant(0.0), F=self.force)

    def model_states(self, branch: int) -> tuple[int, ...]:
        return {1: (m.S_Y1, m.S_YD1), 2: (m.S_Y2, m.S_YD2)}[branch]

    def initial_state(self, ctx: LoadContext) -> np.ndarray:
        """At the start position, moving at the branch flow's speed ``Q/A_c``."""
        return np.array([0.0, ctx.q_branch / self.area])


def connect_loads(p: np.ndarray, loads: tuple[Load, ...]) -> np.ndarray:
    """Parameters ``p`` with the loads' own dynamics connected (a copy, or ``p`` itself
    when no load has states): two :class:`CylinderLoad` s through
    ``model.set_cylinders``.

    Raises
    ------
    ParameterError
        For a load with states of another kind (no backend integrates them), a cylinder
        on one outlet only, or cylinders of different stroke or start position (the
        model has one of each).
    """
    stateful = [ld for ld in loads if ld.state_names]
    if not stateful:
        return p
    for ld in stateful:
        if not isinstance(ld, CylinderLoad):
            raise ParameterError(
                f"load {type(ld).__name__} has states {', '.join(ld.state_names)}; the "
                "model integrates only a CylinderLoad's (model.set_cylinders)")
    if len(stateful) != 2 or len(loads) != 2:
        raise ParameterError("a CylinderLoad on one outlet only: the model connects one "
                             "cylinder to each outlet (model.set_cylinders); give both")
    c1, c2 = stateful
    assert isinstance(c1, CylinderLoad) and isinstance(c2, CylinderLoad)
    if c1.stroke != c2.stroke or c1.y0 != c2.y0:
        raise ParameterError(
            f"the cylinders' stroke ({c1.stroke:g}, {c2.stroke:g} m) and start position "
            f"y0 ({c1.y0:g}, {c2.y0:g} m) must be equal: the model has one of each")
    return m.set_cylinders(p, (c1.area, c2.area), (c1.mass, c2.mass),
                           (c1.B_viscous, c2.B_viscous), (c1.F_coulomb, c2.F_coulomb),
                           c1.stroke, c1.y0)


def line_volume(loads: tuple[Load, ...]) -> float:
    """The cylinders' line volume [m^3] the scenario adds to the design's ``V_L`` (0
    without cylinders).

    Raises
    ------
    ParameterError
        If the two cylinders' line volumes differ (the model has one ``V_L`` for both
        branches).
    """
    vols = sorted({ld.line_volume for ld in loads if isinstance(ld, CylinderLoad)})
    if len(vols) > 1:
        raise ParameterError(
            f"the cylinders' line volumes {', '.join(f'{v:g}' for v in vols)} m^3 differ; "
            "the model has one V_L for both branches")
    return vols[0] if vols else 0.0


#: the load pressures of a CylinderCircuit are fractions of the design's PL_nom in
#: (0, PL_FRAC_MAX]: up to twice the nominal load (the valve's supply pressure then
#: carries its fixed-orifice drop on top)
PL_FRAC_MAX = 2.0


#: how ``match_areas`` sets the spool angle: the inverse of Eq. 6, or the valve's own
#: friction-free static ratio (:class:`CylinderCircuit`)
MATCH_BY = ("eq6", "static")


@dataclass(frozen=True)
class CylinderCircuit:
    """Two load cylinders on the divider's outlets and their loads (the ``sync``
    scenario), sized relative to the design: each external force is a load pressure,
    a fraction of the design's ``PL_nom``, times its piston area.

    Branch 1 carries a steady force ``PL1_frac PL_nom A_c1``; branch 2's ramps from
    ``PL2_frac PL_nom A_c2`` to ``PL2_frac_after PL_nom A_c2`` over ``ramp_time`` from
    the scenario's ``step_time`` (unequal and changing loads, issue 13).  Both
    cylinders share the stroke, start position, moving mass, friction and line volume
    (the model has one stroke and one ``V_L``); the bores may differ.
    ``match_areas``: the scenario sets the spool angle by the inverse of Eq. 6 so that
    the flows divide as the piston areas, ``Q_L1/Q_L2 = A_c1/A_c2``, and cylinders of
    unequal bore move at the same speed (:func:`flowdivider.steady.ideal_phi_frac`);
    with ``match_by = "static"`` by the valve's own friction-free static ratio instead
    (:func:`flowdivider.deadband.phi_for_ratio`: the bridges' entrance losses and
    bypass pull the real ratio toward 50:50, which Eq. 6 does not know).
    """

    bore1: float = 0.05
    bore2: float = 0.05
    rod: float = 0.028
    stroke: float = 0.5
    y0: float = 0.01
    mass: float = 200.0
    F_coulomb: float = 200.0
    B_viscous: float = 2000.0
    line_volume: float = 1e-4
    PL1_frac: float = 0.8
    PL2_frac: float = 0.4
    PL2_frac_after: float = 1.0
    ramp_time: float = 0.8
    match_areas: bool = False
    match_by: str = "eq6"

    def __post_init__(self) -> None:
        for name in ("bore1", "bore2"):
            in_range(name, getattr(self, name), 1e-3, 1.0, low_open=False, unit="m")
        for name in ("PL1_frac", "PL2_frac", "PL2_frac_after"):
            in_range(f"{name} (load pressure / PL_nom)", getattr(self, name), 0.0,
                     PL_FRAC_MAX, low_open=True)
        positive("ramp_time", self.ramp_time, "s")
        of_type("match_areas", self.match_areas, bool, "True or False")
        if self.match_by not in MATCH_BY:
            raise ParameterError(f"match_by = {self.match_by!r} is not one of "
                                 f"{', '.join(MATCH_BY)}")
        for b in (self.bore1, self.bore2):  # the component's own checks, named
            self._cylinder(b, Constant(0.0))

    def _cylinder(self, bore: float, force: Signal) -> CylinderLoad:
        return CylinderLoad(bore=bore, rod=self.rod, stroke=self.stroke, y0=self.y0,
                            mass=self.mass, F_coulomb=self.F_coulomb,
                            B_viscous=self.B_viscous, force=force,
                            line_volume=self.line_volume)

    @property
    def areas(self) -> tuple[float, float]:
        """Piston areas ``(A_c1, A_c2)`` [m^2]."""
        return (math.pi * self.bore1 ** 2 / 4.0, math.pi * self.bore2 ** 2 / 4.0)

    def loads(self, design: ValveDesign, step_time: float) -> tuple[CylinderLoad,
                                                                     CylinderLoad]:
        """The two cylinders with their forces [N] for ``design`` (its ``PL_nom``),
        branch 2's ramp starting at ``step_time`` [s]."""
        a1, a2 = self.areas
        pl = design.PL_nom
        f2: Signal = Constant(self.PL2_frac * pl * a2)
        if self.PL2_frac_after != self.PL2_frac:
            f2 = Ramp(step_time, step_time + self.ramp_time, self.PL2_frac * pl * a2,
                      self.PL2_frac_after * pl * a2)
        return (self._cylinder(self.bore1, Constant(self.PL1_frac * pl * a1)),
                self._cylinder(self.bore2, f2))

    def travel(self) -> float:
        """Travel available from the start position to the rod-end stop [m]."""
        return self.stroke - self.y0
