"""Named, documented test scenarios: the paper's standard test, its test rig, a ratio
step, and two cylinders kept in step (``sync``).

A scenario is a recipe: given a :class:`~flowdivider.design.ValveDesign` it builds the
model's parameter vector and one input signal per model input (``Qs``, ``phi_frac``,
``A_L1``, ``A_L2``, ``Pc1_cmd``, ``Pc2_cmd``, ``F1``, ``F2``), because the inputs depend
on the design (the load orifices are sized from the design's own nominal point).
:meth:`Scenario.prepare` returns everything a backend needs: parameters, signals cut into
segments at every input jump, output times, and the settled initial state from the
static solve.

Composition
-----------
:meth:`Scenario.prepare` composes, for the design it is given:

* the **hardware** (:meth:`Scenario.hardware`): the test circuit's plumbing, expressed
  relative to the design (``volume_factor`` on its volumes, a pilot line of
  ``pilot_fraction`` times its own groove resistance), so every design runs the rig with
  its own volumes and pilot line; the rig's external fixed orifices are sized for
  ``dP_fixed`` at ``Qs/2`` through that design's bridges;
* the **source**: a constant flow ``Qs``;
* the **rotation**: the spool angle ``phi_frac``, constant or a ramp (ratio step);
* the **two loads**, components of :mod:`flowdivider.scenarios.loads` chosen by
  ``load``: ``"orifice"`` (load orifices to tank sized for the design's ``PL_nom``, the
  paper's standard test, Sec. 4), ``"setting"`` (the rig's counterbalance valves with
  the bypass step on branch 1, Sec. 5 / Fig. 8) or ``"cylinder"`` (two load cylinders,
  :class:`~flowdivider.scenarios.loads.CylinderCircuit`: their parameters enter the
  model through :func:`~flowdivider.scenarios.loads.connect_loads`, their line volume
  the design's ``V_L``);
* the **divider**: the variable-ratio valve itself, or (``divider = "conventional"``)
  a conventional fixed-ratio divider with the same orifices and spool
  (``model.conventional``, paper Fig. 1), for comparison on the same loads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.scenarios.loads import (
    CylinderCircuit,
    Load,
    LoadContext,
    OrificeLoad,
    SettingLoad,
    connect_loads,
    line_volume,
)
from flowdivider.scenarios.signals import Constant, Ramp, Segment, Signal, segments
from flowdivider.sizing import Sizing, fixed_orifice_area, size_design
from flowdivider.steady import desired_shares, ideal_phi_frac
from flowdivider.validate import (
    FLOW_HINTS,
    PRESSURE_HINTS,
    finite,
    in_range,
    of_type,
    plausible,
    positive,
)

SCENARIO_NAMES = ("standard", "rig", "ratio-step", "sync")
#: the dividers a scenario can run: the valve itself, or a conventional fixed-ratio
#: divider with its orifices and spool (``model.conventional``, paper Fig. 1)
DIVIDERS = ("variable", "conventional")

#: plausible ranges of the operating inputs [SI], (low, high): a value outside is
#: refused with a hint at the unit it was probably typed in (``Qs = 60`` -> "did you
#: mean 60 L/min?", ``dP_fixed = 154`` -> "did you mean 154 kPa?").  Source flow
#: 1 mL/s to 100 L/s (6000 L/min); pressures (load settings and pressures, the rig's
#: fixed-orifice drop, a load step ``dP_L > 0``) 10 kPa (0.1 bar) to 100 MPa (1000 bar)
#: for a hydraulic valve; the oil temperature -30 to 120 degC (mineral oil's range;
#: a value in kelvin is hinted).
PLAUSIBLE = {
    "Qs": (1e-6, 0.1),
    "pressure": (1e4, 1e8),
    "temperature": (-30.0, 120.0),
}


@dataclass(frozen=True)
class Prepared:
    """A scenario made concrete for one design: what a simulation backend integrates.

    ``design`` is the design as the scenario's hardware realises it (the rig's volumes
    and pilot line applied), ``loads`` the two load components (branch 1, branch 2)
    whose signals are ``signals[2:]``.
    """

    scenario: Scenario
    design: ValveDesign
    sizing: Sizing
    p: np.ndarray
    signals: tuple[Signal, ...]
    segs: list[Segment]
    t_out: np.ndarray
    u0: np.ndarray
    step_time: float
    phi_frac_desired: float
    cda_ratio: float
    qs: float
    loads: tuple[Load, ...] = ()


def _orifice_loads(sc: Scenario, design: ValveDesign) -> tuple[Load, Load]:
    # both orifices sized for the design's nominal load pressure at this flow (Eq. 2
    # inverted, paper Sec. 4: both loads 10 MPa); branch 1 stepped to PL1_after, except
    # in a ratio step, which holds the loads while the spool turns
    step = sc.PL1_after if sc.phi_frac_after is None else None
    return (OrificeLoad(P_L=design.PL_nom, P_L_after=step, step_time=sc.step_time),
            OrificeLoad(P_L=design.PL_nom, P_L_after=None, step_time=sc.step_time))


def _setting_loads(sc: Scenario, design: ValveDesign) -> tuple[Load, Load]:
    # the rig's counterbalance valves, both set to P_L0; branch 1 bypassed at the step
    def one(drop: float) -> SettingLoad:
        return SettingLoad(P_set=sc.P_L0, A_cb=sc.A_cb, tau_load=sc.tau_load,
                           dP_bypass=drop, step_time=sc.step_time)

    return one(sc.dP_L), one(0.0)


def _cylinder_loads(sc: Scenario, design: ValveDesign) -> tuple[Load, Load]:
    # the circuit's two cylinders, their loads sized on the design's PL_nom
    assert sc.cylinders is not None  # Scenario.__post_init__
    return sc.cylinders.loads(design, sc.step_time)


#: how each value of :attr:`Scenario.load` connects its two load components
LOAD_BUILDERS: dict[str, Callable[[Scenario, ValveDesign], tuple[Load, Load]]] = {
    "orifice": _orifice_loads, "setting": _setting_loads, "cylinder": _cylinder_loads}


@dataclass(frozen=True)
class Scenario:
    """A named test: inputs versus time for a design, and how its response is judged.

    Attributes
    ----------
    name : str
        ``standard``, ``rig``, ``ratio-step`` or ``sync`` (or a user's own).
    description : str
    t_end : float
        Length of the record [s].
    dt_out : float
        Output sampling interval [s] (metrics integrate on these samples).
    dt_late, late_span : float
        Coarser sampling ``dt_late`` [s] (None: ``10 dt_out``) before the disturbance and
        from ``late_span`` [s] after it to the end: the valve sits at a steady state or
        settles slowly there, and the metrics' integrals (``t_cum = 0.2 s`` after the
        step) lie inside the ``dt_out`` part.  Metrics agree with the uniform ``dt_out``
        grid to well inside their tolerances (``tests/test_scenarios.py``).
    dt_fine, fine_span : float
        Finer sampling ``dt_fine`` [s] for ``fine_span`` [s] after the disturbance,
        where the fast transient (the first milliseconds of Fig. 5's dip) lives; the
        output grid is the union of both, so the metrics' trapezoid integrals resolve the
        dip without sampling the whole record finely.
    step_time : float
        Time of the disturbance [s]; the metrics' time origin (paper Sec. 4).
    phi_frac : float
        Spool angle ``phi/phi0`` before the disturbance [-].
    phi_frac_after : float or None
        Spool angle after a ratio step (``ratio-step``); None: no rotation.
    rotate_time : float
        Duration of the ratio step's rotation ramp [s].
    Qs : float or None
        Source flow [m^3/s]; None: the design's ``Qs_nom``.
    load : str
        ``"orifice"`` (load orifices to tank), ``"setting"`` (pressure-setting loads) or
        ``"cylinder"`` (two load cylinders, ``cylinders``); the components are
        :class:`~flowdivider.scenarios.loads.OrificeLoad`,
        :class:`~flowdivider.scenarios.loads.SettingLoad` and
        :class:`~flowdivider.scenarios.loads.CylinderLoad` (see :data:`LOAD_BUILDERS`).
    cylinders : CylinderCircuit or None
        ``cylinder`` load: the two cylinders and their loads.  With its
        ``match_areas``, :meth:`prepare` replaces ``phi_frac`` by the inverse of Eq. 6 at
        the piston-area ratio and the valve's ``CdA`` ratio.
    divider : str
        ``"variable"`` (the valve) or ``"conventional"`` (a fixed-ratio divider with the
        same orifices and spool, ``model.conventional``: the ratio of its fixed
        orifices whatever ``phi_frac``).
    PL1_after : float or None
        ``orifice`` load: branch-1 steady load pressure after the step [Pa] (15 MPa in
        the paper); the load orifice is sized for it.  Ignored in a ratio step.
    P_L0 : float
        ``setting`` load: both load settings before the step [Pa].
    dP_L : float
        ``setting`` load: drop of branch 1's setting at the step [Pa] (the bypass valve).
    dP_fixed : float or None
        Fixed-orifice pressure drop at the operating point [Pa]: the rig's external
        orifices are sized to give it (Sec. 5); None: the design's own ``PoPt dPt``.
    tau_load : float
        Response time constant of the pressure-setting loads [s].
    A_cb : float
        Override orifice area of a pressure-setting load [m^2].
    design_changes : tuple of (name, value)
        Design parameters set to absolute values by the scenario's hardware, applied on
        top of the user's design (before ``volume_factor`` and ``pilot_fraction``).
    volume_factor : float
        Factor on the design's own ``V_s, V_a, V_L`` [-]: the test circuit's plumbing
        (1: the valve alone).
    pilot_fraction : float or None
        Pilot-line resistance ``R_pilot`` as a fraction of the design's own groove
        resistance ``R_g`` [-]; None: the design's ``R_pilot``.
    temperature : float
        Oil temperature of the run [degC] (default 40, the rated temperature at which a
        design states its fluid and is sized); it scales density, viscosity and bulk
        modulus (:func:`flowdivider.model.build_params`), never the geometry.
    t_max : float or None
        Longest record [s] a simulation may extend to while its response is not yet
        steady (:mod:`flowdivider.simulation.steadiness`); None: ``16 t_end``.
    fixed_record : bool
        True: the record is exactly ``t_end`` (set whenever ``t_end`` is given as an
        option); False: ``t_end`` is the first record, extended until steady.
    """

    name: str
    description: str
    t_end: float
    dt_out: float
    step_time: float
    phi_frac: float = 0.5
    phi_frac_after: float | None = None
    Qs: float | None = None
    load: str = "orifice"
    PL1_after: float | None = 15.0e6
    P_L0: float = 5.0e6
    dP_L: float = 0.0
    dP_fixed: float | None = None
    tau_load: float = 1e-3
    A_cb: float = 5e-5
    rotate_time: float = 0.05
    dt_fine: float = 5e-5
    fine_span: float = 0.02
    dt_late: float | None = None
    late_span: float = 0.3
    design_changes: tuple[tuple[str, float], ...] = field(default_factory=tuple)
    volume_factor: float = 1.0
    pilot_fraction: float | None = None
    temperature: float = 40.0
    t_max: float | None = None
    fixed_record: bool = False
    cylinders: CylinderCircuit | None = None
    divider: str = "variable"

    def __post_init__(self) -> None:
        positive("t_end", self.t_end, "s")
        in_range("dt_out", self.dt_out, 0.0, self.t_end / 10.0, low_open=True, unit="s")
        in_range("step_time", self.step_time, 0.0, self.t_end, low_open=True, high_open=True,
                 unit="s")
        in_range("phi_frac", self.phi_frac, 0.0, 1.0, low_open=True, high_open=True)
        if self.phi_frac_after is not None:
            in_range("phi_frac_after", self.phi_frac_after, 0.0, 1.0, low_open=True,
                     high_open=True)
        if self.Qs is not None:
            _plausible_flow("Qs", self.Qs)
        if self.load not in LOAD_BUILDERS:
            raise ParameterError(
                f"load = {self.load!r} is not one of {', '.join(map(repr, LOAD_BUILDERS))}")
        if self.cylinders is not None:
            of_type("cylinders", self.cylinders, CylinderCircuit, "a CylinderCircuit or None")
        elif self.load == "cylinder":
            raise ParameterError("load = 'cylinder' needs cylinders (a CylinderCircuit)")
        if self.divider not in DIVIDERS:
            raise ParameterError(
                f"divider = {self.divider!r} is not one of {', '.join(map(repr, DIVIDERS))}")
        if self.PL1_after is not None:
            _plausible_pressure("PL1_after", self.PL1_after)
        _plausible_pressure("P_L0", self.P_L0)
        if self.dP_fixed is not None:
            _plausible_pressure("dP_fixed", self.dP_fixed)
        in_range("dP_L", self.dP_L, 0.0, self.P_L0, unit="Pa")
        if self.dP_L != 0.0:  # 0: no load step
            _plausible_pressure("dP_L", self.dP_L)
        positive("tau_load", self.tau_load, "s")
        positive("A_cb", self.A_cb, "m^2")
        positive("rotate_time", self.rotate_time, "s")
        in_range("dt_fine", self.dt_fine, 0.0, self.dt_out, low_open=True, unit="s")
        in_range("fine_span", self.fine_span, 0.0, self.t_end, unit="s")
        if self.dt_late is not None:
            in_range("dt_late", self.dt_late, self.dt_out, self.t_end / 10.0, low_open=False,
                     unit="s")
        positive("late_span", self.late_span, "s")
        positive("volume_factor", self.volume_factor)
        if self.pilot_fraction is not None:
            in_range("pilot_fraction", self.pilot_fraction, 0.0, 10.0)
        _plausible_temperature(self.temperature)
        if self.t_max is not None:
            in_range("t_max", self.t_max, self.t_end, 3600.0, low_open=False, unit="s")

    @property
    def record_limit(self) -> float:
        """The longest record [s]: ``t_end`` if fixed, else ``t_max`` (``16 t_end``)."""
        if self.fixed_record:
            return self.t_end
        return self.t_max if self.t_max is not None else 16.0 * self.t_end

    def with_options(self, **options: Any) -> Scenario:
        """A copy with options changed (unknown names refused)."""
        known = {f for f in self.__dataclass_fields__}
        bad = sorted(set(options) - known)
        if bad:
            raise ParameterError(
                f"unknown scenario option(s) {', '.join(bad)}; known: {', '.join(sorted(known))}")
        if options.get("t_end") is not None and "fixed_record" not in options:
            options = {**options, "fixed_record": True}  # an explicit record is kept
        elif "t_end" in options and options["t_end"] is None:
            options = {k: v for k, v in options.items() if k != "t_end"}
        return replace(self, **options)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["design_changes"] = dict(self.design_changes)
        # the cylinders and the divider only when used: the other scenarios' options (and
        # the optimisation run configurations that store them) stay what they were
        if self.cylinders is None:
            del d["cylinders"]
        if self.divider == "variable":
            del d["divider"]
        return d

    # ------------------------------------------------------------------ components
    def hardware(self, design: ValveDesign) -> ValveDesign:
        """The design as the scenario's hardware realises it (rig volumes, pilot line).

        ``design_changes`` first, then ``volume_factor`` on that design's ``V_s, V_a,
        V_L`` and a pilot line of ``pilot_fraction`` times its own groove resistance:
        the plumbing is relative to the design, so each candidate runs on its own; and
        the cylinders' hoses on ``V_L`` (the model's one load-line volume).
        """
        return self._hardware_loads(design)[0]

    def _hardware_loads(self, design: ValveDesign) -> tuple[ValveDesign, tuple[Load, Load]]:
        """:meth:`hardware` and the :meth:`loads` connected to it (made once when the
        hardware is the design as it was: the loads are a function of the design)."""
        d = design.with_values(**dict(self.design_changes)) if self.design_changes else design
        rel: dict[str, float] = {}
        if self.volume_factor != 1.0:
            f = self.volume_factor
            rel.update(V_s=d.V_s * f, V_a=d.V_a * f, V_L=d.V_L * f)
        if self.pilot_fraction is not None:
            rel["R_pilot"] = self.pilot_fraction * size_design(d).R_g
        loads = self.loads(d)
        extra = line_volume(loads)  # a cylinder's hose (0 for other loads)
        if extra > 0.0:
            rel["V_L"] = rel.get("V_L", d.V_L) + extra
        if not rel:
            return d, loads
        d = d.with_values(**rel)
        return d, self.loads(d)

    def loads(self, design: ValveDesign) -> tuple[Load, Load]:
        """The two load components (branch 1, branch 2) connected to ``design``."""
        return LOAD_BUILDERS[self.load](self, design)

    def rotation(self) -> Signal:
        """The spool angle ``phi_frac(t)``: constant, or a ramp of ``rotate_time``."""
        if self.phi_frac_after is None:
            return Constant(self.phi_frac)
        ts = self.step_time
        return Ramp(ts, ts + self.rotate_time, self.phi_frac, self.phi_frac_after)

    def output_times(self) -> np.ndarray:
        """Output grid [s] (see the attributes ``dt_out``, ``dt_fine``, ``dt_late``),
        computed once per scenario and shared read-only by every run of it."""
        return self._output_grid

    @cached_property
    def _output_grid(self) -> np.ndarray:
        dt_late = 10.0 * self.dt_out if self.dt_late is None else self.dt_late
        return _output_grid(*(float(v) for v in (self.step_time, self.t_end, self.dt_out,
                                                   self.dt_fine, dt_late, self.late_span,
                                                   self.fine_span)))

    def _signals(self, d: ValveDesign, loads, qs: float, q1: float, q2: float,
                 rho: float | None = None):
        """The eight model inputs (``model.INPUT_NAMES``) with each load sized for its
        branch flow [m^3/s] at the run's density ``rho`` [kg/m^3]."""
        l1, l2 = (ld.signals(LoadContext(design=d, q_branch=q, rho=rho))
                  for ld, q in zip(loads, (q1, q2), strict=True))
        return (Constant(qs), self.rotation(), l1.A_L, l2.A_L, l1.Pc_cmd, l2.Pc_cmd,
                l1.F, l2.F)

    # ------------------------------------------------------------------ build
    def prepare(self, design: ValveDesign | None = None, effects: m.Effects | None = None,
                ) -> Prepared:
        """Make the scenario concrete for ``design`` (default: paper Table 3).

        Composes the hardware, the source, the rotation, the two loads and the divider
        (see the module docstring) into the model's parameters and input signals.
        """
        d, loads = self._hardware_loads(design or ValveDesign())
        s = size_design(d)
        qs = d.Qs_nom if self.Qs is None else self.Qs
        A_o = None
        if self.dP_fixed is not None:
            A_o = fixed_orifice_area(d, qs / 2.0, self.dP_fixed)
        p = m.build_params(d, effects, sizing=s, A_o1=A_o, A_o2=A_o,
                           tau_load=_model_tau_load(loads, self.tau_load),
                           temperature=self.temperature)
        # the valve with every effect and its hardware, before the loads' own parameters:
        # what a static angle match is made on (the operator sets the angle for the real
        # valve; a run with effects switched off keeps that angle)
        p_valve = p if effects is None else m.build_params(
            d, None, sizing=s, A_o1=A_o, A_o2=A_o, tau_load=_model_tau_load(loads,
            self.tau_load), temperature=self.temperature)
        p = connect_loads(p, loads)
        if self.divider == "conventional":
            p = m.conventional(p)
        # the split the valve is asked for: Eq. 6 with the fixed orifices as designed;
        # a manufacturing mismatch dA_o of the valve's own orifices is an error of the
        # part, not a change of what it is asked to deliver (docs/model.md Sec. 5.2)
        cda = float(p[m.P_AO1] / p[m.P_AO2])
        if A_o is None:
            cda /= (1.0 + 0.5 * d.dA_o) / (1.0 - 0.5 * d.dA_o)
        sc = self._matched(p_valve, cda, float(qs), d.PL_nom)
        # each load sized for its own branch flow at the scenario's ratio (Eq. 6), so
        # that at any phi_frac both loads start at their pressure (paper Sec. 4 defines
        # the standard test by its load pressures)
        s1, s2 = desired_shares(sc.phi_frac, cda)
        q1, q2 = qs * s1, qs * s2
        rho = float(p[m.P_RHO])
        signals = sc._signals(d, loads, qs, q1, q2, rho)
        if self.load == "orifice" and abs(q1 - q2) > 1e-9 * qs:
            # off 50:50 the valve's own ratio differs from Eq. 6 (bypass, entrance
            # losses, flow forces): size the orifices on the flows it really delivers,
            # as a test engineer sets the loads by their gauges (two passes suffice:
            # the flows hardly depend on the load pressures)
            for _ in range(2):
                q1, q2 = _initial_load_flows(p, signals)
                signals = sc._signals(d, loads, qs, q1, q2, rho)
        return Prepared(
            scenario=sc, design=d, sizing=s, p=p, signals=signals,
            segs=segments(signals, sc.t_end), t_out=sc.output_times(),
            u0=np.array([sg.right(0.0) for sg in signals]), step_time=sc.step_time,
            phi_frac_desired=self._desired_angle(sc, cda),
            cda_ratio=cda, qs=float(qs), loads=loads)

    def _desired_angle(self, sc: Scenario, cda: float) -> float:
        """The angle whose Eq. 6 split the metrics judge the flows against (Eqs. 8-14):
        the one set, the ratio step's final one, or, for cylinders matched to their
        areas, the Eq. 6 angle of ``Q_L1/Q_L2 = A_c1/A_c2`` (the split asked for, even
        when the valve is set by its own static ratio, ``match_by = "static"``)."""
        if sc.phi_frac_after is not None:
            return sc.phi_frac_after
        if sc.cylinders is not None and sc.cylinders.match_areas:
            a1, a2 = sc.cylinders.areas
            return ideal_phi_frac(a1 / a2, cda)
        return sc.phi_frac

    def _matched(self, p: np.ndarray, cda: float, qs: float, PL: float) -> Scenario:
        """This scenario, or with ``cylinders.match_areas`` a copy whose ``phi_frac``
        divides the flows as the piston areas, ``Q_L1/Q_L2 = A_c1/A_c2``, so that
        cylinders of unequal bore move at the same speed: the inverse of Eq. 6 with the
        valve's designed ``CdA`` ratio ``cda`` (``A_o1/A_o2`` without a manufacturing
        mismatch; :func:`~flowdivider.steady.ideal_phi_frac`), or with ``match_by =
        "static"`` the angle at which the valve ``p`` (without its loads) divides so in
        its friction-free static steady state at ``qs`` with both loads at ``PL``
        (:func:`~flowdivider.deadband.phi_for_ratio`)."""
        if self.cylinders is None or not self.cylinders.match_areas:
            return self
        a1, a2 = self.cylinders.areas
        if self.cylinders.match_by == "static":
            from flowdivider.deadband import phi_for_ratio

            phi = phi_for_ratio(p, qs, a1 / a2, PL)
        else:
            phi = ideal_phi_frac(a1 / a2, cda)
        if phi == self.phi_frac:
            return self
        sc = replace(self, phi_frac=phi)
        from flowdivider.scenarios.sync import _sync_description  # (imports us)

        if self.description == _sync_description(self):  # generated, not the user's own
            sc = replace(sc, description=_sync_description(sc))  # names the angle used
        return sc


def _plausible_flow(name: str, value: float) -> None:
    positive(name, value, "m^3/s")
    plausible(name, value, *PLAUSIBLE["Qs"], "m^3/s", FLOW_HINTS)


def _plausible_pressure(name: str, value: float) -> None:
    positive(name, value, "Pa")
    plausible(name, value, *PLAUSIBLE["pressure"], "Pa", PRESSURE_HINTS)


def _plausible_temperature(value: float) -> None:
    lo, hi = PLAUSIBLE["temperature"]
    v = finite("temperature", value)
    if not lo <= v <= hi:
        hint = (f"; did you mean {v:g} K = {v - 273.15:.4g} degC?"
                if lo <= v - 273.15 <= hi else "")
        raise ParameterError(f"temperature = {v:g} degC is outside the accepted range "
                             f"[{lo:g}, {hi:g}] degC{hint}")


@lru_cache(maxsize=64)
def _output_grid(ts: float, te: float, dt_out: float, dt_fine: float, dt_late: float,
                 late_span: float, fine_span: float) -> np.ndarray:
    """The output grid of :meth:`Scenario.output_times` [s], read-only, computed once
    per distinct grid (a record's continuations build scenarios with the same grids)."""

    def span(a: float, b: float, dt: float) -> np.ndarray:
        return np.linspace(a, b, max(int(round((b - a) / dt)), 1) + 1) if b > a else \
            np.array([a])

    t_mid = min(ts + late_span, te)
    parts = [span(0.0, ts, dt_late), span(ts, t_mid, dt_out), span(t_mid, te, dt_late),
             span(ts, min(ts + fine_span, te), dt_fine)]
    t_out = np.unique(np.concatenate(parts))
    # the grids meet at rounding distance (0.417 and 0.41700000000000004):
    # keep one of each such pair, so that times stay distinct in every export
    t_out = t_out[np.concatenate(([True], np.diff(t_out) > 1e-9 * te))]
    t_out.flags.writeable = False  # shared by every run with this grid
    return t_out


def _initial_load_flows(p: np.ndarray, signals) -> tuple[float, float]:
    """Load flows ``Q_L1, Q_L2`` [m^3/s] of the static equilibrium at ``t = 0``."""
    from flowdivider.steady import static_equilibrium

    u0 = np.array([sg.right(0.0) for sg in signals])
    out = m.outputs(static_equilibrium(p, u0), p, u0)
    return float(out[m.O_QL1]), float(out[m.O_QL2])


def _model_tau_load(loads: tuple[Load, ...], default: float) -> float:
    """The model's one ``tau_load`` [s] for both loads (``default`` if neither has a
    lag)."""
    lags = {ld.lag_time() for ld in loads} - {None}
    if len(lags) > 1:
        raise ParameterError(
            f"the loads' lag times {', '.join(f'{t:g}' for t in sorted(lags))} s differ; "
            "the model has one tau_load for both branches")
    return lags.pop() if lags else default
