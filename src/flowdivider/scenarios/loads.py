"""Loads as components: what each outlet of the divider drains into.

Each load is a small frozen dataclass in the manner of Hopsan's components: its
parameters are fields that state their unit, description, default and source
(:meth:`Load.parameters` lists them), and :meth:`Load.signals` turns them into the
model's two inputs for one branch: the load orifice area ``A_L`` [m^2] and the
commanded back-pressure ``Pc_cmd`` [Pa] (``model.INPUT_NAMES``).  Every load obeys the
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

A load with dynamics of its own (a cylinder: position and velocity) would also
implement :class:`LoadWithStates`; the model's state vector has no room for such
states yet, so :meth:`Scenario.prepare <flowdivider.scenarios.scenario.Scenario.prepare>`
refuses them until the backends integrate them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.scenarios.signals import Constant, Signal, Step
from flowdivider.validate import finite, in_range, positive

__all__ = ["Load", "LoadContext", "LoadParameter", "LoadSignals",
           "LoadWithStates", "OrificeLoad", "SettingLoad", "load_orifice_area"]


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
    #: model's back-pressure lag); a cylinder would list e.g. ``("y", "dy")``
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
        """The model inputs ``A_L(t)`` and ``Pc_cmd(t)`` of this load's branch."""

    def lag_time(self) -> float | None:
        """Time constant of the back-pressure's response to its command [s].

        None: the command never changes, so the lag plays no part (the model's single
        ``tau_load`` parameter is then free for the other branch).
        """
        return None


@runtime_checkable
class LoadWithStates(Protocol):
    """What a load with its own dynamics (e.g. a cylinder) would implement.

    Not integrated by the backends yet (the model has no room for extra states); the
    protocol fixes the interface a cylinder load will fill: its states, their settled
    values, and their derivatives given the branch's load pressure and flow.
    """

    state_names: tuple[str, ...]

    def initial_state(self, ctx: LoadContext) -> np.ndarray:
        """The load's states at the start of the run."""
        ...

    def derivatives(self, z: np.ndarray, P_L: float, Q_L: float, dz: np.ndarray) -> None:
        """Fill ``dz`` with d(state)/dt for states ``z`` at load pressure ``P_L`` [Pa] and
        load flow ``Q_L`` [m^3/s]."""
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
        a = load_orifice_area(ctx.q_branch, self.P_L, d.Cd, d.rho if ctx.rho is None else ctx.rho)
        a_l: Signal = Constant(a)
        if self.P_L_after is not None:
            a_l = Step(self.step_time, a, a * math.sqrt(self.P_L / self.P_L_after))
        return LoadSignals(A_L=a_l, Pc_cmd=Constant(0.0))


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
