"""Named, documented test scenarios: the paper's standard test, its test rig, a ratio step.

A scenario is a recipe: given a :class:`~flowdivider.design.ValveDesign` it builds the
model's parameter vector and one input signal per model input (``Qs``, ``phi_frac``,
``A_L1``, ``A_L2``, ``Pc1_cmd``, ``Pc2_cmd``), because the inputs depend on the design
(the load orifices are sized from the design's own nominal point).  :meth:`Scenario.prepare`
returns everything a backend needs: parameters, signals cut into segments at every input
jump, output times, and the settled initial state from the static solve.

Load models
-----------
* **Load orifice** to tank (``Pc = 0``): ``Q_L = Cd A_L sqrt(2 (P_L - Pc)/rho)``, the
  paper's standard test (Sec. 4).
* **Pressure-setting load** (the rig's counterbalance valves, Sec. 5 / Fig. 8): a
  relief-type characteristic, a setting ``Pc`` plus an orifice override of area
  ``A_cb``, ``Q_L = Cd A_cb sqrt(2 (P_L - Pc)/rho)``; the setting follows its command
  with a first-order lag ``dPc/dt = (Pc_cmd - Pc)/tau_load`` (the valve "took some time
  to respond", Sec. 5).
* **Bypass valve** (Fig. 8's three-way valve): at ``step_time`` branch 1's load is
  switched out, so its setting command drops by ``dP_L``; the lag makes the drop
  "not a true step", as in the paper's Fig. 10.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.scenarios.signals import Constant, Ramp, Segment, Signal, Step, segments, stepper
from flowdivider.sizing import Sizing, fixed_orifice_area, size_design
from flowdivider.validate import in_range, positive

SCENARIO_NAMES = ("standard", "rig", "ratio-step")


@dataclass(frozen=True)
class Prepared:
    """A scenario made concrete for one design: what a simulation backend integrates."""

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


@dataclass(frozen=True)
class Scenario:
    """A named test: inputs versus time for a design, and how its response is judged.

    Attributes
    ----------
    name : str
        ``standard``, ``rig`` or ``ratio-step`` (or a user's own).
    description : str
    t_end : float
        Length of the record [s].
    dt_out : float
        Output sampling interval [s] (metrics integrate on these samples).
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
    Qs : float or None
        Source flow [m^3/s]; None: the design's ``Qs_nom``.
    load : str
        ``"orifice"`` (load orifices to tank) or ``"setting"`` (pressure-setting loads).
    PL1_after : float or None
        ``orifice`` load: branch-1 steady load pressure after the step [Pa] (15 MPa in
        the paper); the load orifice is sized for it.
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
        Design parameters the scenario's hardware changes (rig plumbing volumes, pilot
        line), applied on top of the user's design.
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
    design_changes: tuple[tuple[str, float], ...] = field(default_factory=tuple)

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
            positive("Qs", self.Qs, "m^3/s")
        if self.load not in ("orifice", "setting"):
            raise ParameterError(f"load = {self.load!r} is not one of 'orifice', 'setting'")
        if self.PL1_after is not None:
            positive("PL1_after", self.PL1_after, "Pa")
        positive("P_L0", self.P_L0, "Pa")
        in_range("dP_L", self.dP_L, 0.0, self.P_L0, unit="Pa")
        if self.dP_fixed is not None:
            positive("dP_fixed", self.dP_fixed, "Pa")
        positive("tau_load", self.tau_load, "s")
        positive("A_cb", self.A_cb, "m^2")
        positive("rotate_time", self.rotate_time, "s")
        in_range("dt_fine", self.dt_fine, 0.0, self.dt_out, low_open=True, unit="s")
        in_range("fine_span", self.fine_span, 0.0, self.t_end, unit="s")

    def with_options(self, **options: Any) -> Scenario:
        """A copy with options changed (unknown names refused)."""
        known = {f for f in self.__dataclass_fields__}
        bad = sorted(set(options) - known)
        if bad:
            raise ParameterError(
                f"unknown scenario option(s) {', '.join(bad)}; known: {', '.join(sorted(known))}")
        return replace(self, **options)

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        d = asdict(self)
        d["design_changes"] = dict(self.design_changes)
        return d

    # ------------------------------------------------------------------ build
    def hardware(self, design: ValveDesign) -> ValveDesign:
        """The design as the scenario's hardware realises it (rig volumes, pilot line)."""
        return design.with_values(**dict(self.design_changes)) if self.design_changes else design

    def prepare(self, design: ValveDesign | None = None, effects: m.Effects | None = None,
                ) -> Prepared:
        """Make the scenario concrete for ``design`` (default: paper Table 3)."""
        d = self.hardware(design or ValveDesign())
        s = size_design(d)
        qs = d.Qs_nom if self.Qs is None else self.Qs
        A_o1 = A_o2 = None
        if self.dP_fixed is not None:
            A_o1 = A_o2 = fixed_orifice_area(d, qs / 2.0, self.dP_fixed)
        p = m.build_params(d, effects, sizing=s, A_o1=A_o1, A_o2=A_o2,
                           tau_load=self.tau_load)
        ts = self.step_time
        phi_sig: Signal = Constant(self.phi_frac)
        if self.phi_frac_after is not None:
            phi_sig = Ramp(ts, ts + self.rotate_time, self.phi_frac, self.phi_frac_after)
        if self.load == "orifice":
            # load orifices sized for the design's nominal load pressure at this flow
            # (Eq. 2 inverted, paper Sec. 4: both loads 10 MPa at steady state)
            a_l = s.A_L * (qs / d.Qs_nom)
            a_l1: Signal = Constant(a_l)
            if self.PL1_after is not None and self.phi_frac_after is None:
                a_l1 = Step(ts, a_l, a_l * math.sqrt(d.PL_nom / self.PL1_after))
            signals: tuple[Signal, ...] = (Constant(qs), phi_sig, a_l1, Constant(a_l),
                                           Constant(0.0), Constant(0.0))
        else:
            pc1: Signal = Constant(self.P_L0)
            if self.dP_L > 0:
                pc1 = Step(ts, self.P_L0, self.P_L0 - self.dP_L)
            signals = (Constant(qs), phi_sig, Constant(self.A_cb), Constant(self.A_cb),
                       pc1, Constant(self.P_L0))
        segs = segments(signals, self.t_end)
        n = int(round(self.t_end / self.dt_out))
        t_out = np.linspace(0.0, self.t_end, n + 1)
        t1 = min(ts + self.fine_span, self.t_end)
        fine = np.linspace(ts, t1, int(round((t1 - ts) / self.dt_fine)) + 1)
        t_out = np.unique(np.concatenate([t_out, fine]))
        # the two grids meet at rounding distance (0.417 and 0.41700000000000004):
        # keep one of each such pair, so that times stay distinct in every export
        t_out = t_out[np.concatenate(([True], np.diff(t_out) > 1e-9 * self.t_end))]
        u0 = np.array([sg.right(0.0) for sg in signals])
        return Prepared(
            scenario=self, design=d, sizing=s, p=p, signals=signals, segs=segs, t_out=t_out,
            u0=u0, step_time=ts,
            phi_frac_desired=self.phi_frac if self.phi_frac_after is None
            else self.phi_frac_after,
            cda_ratio=float(p[m.P_AO1] / p[m.P_AO2]), qs=float(qs))


# ---------------------------------------------------------------------- the scenarios
def standard_test(**options: Any) -> Scenario:
    """The paper's standard test (Sec. 4, Fig. 5).

    ``phi = phi0/2``, ``Q_s = 1e-3 m^3/s``, both load orifices sized so both load
    pressures are 10 MPa at steady state; at ``t = 0.4 s`` branch 1's load orifice is
    reduced so that its steady load pressure becomes 15 MPa.  Recorded to 1.0 s.
    """
    base = Scenario(
        name="standard",
        description="paper Sec. 4 standard test: phi = phi0/2, Qs = 1e-3 m^3/s, both loads "
                    "10 MPa, branch-1 load orifice reduced at 0.4 s so PL1 -> 15 MPa",
        t_end=1.0, dt_out=1e-3, step_time=0.4, phi_frac=0.5, Qs=1e-3, load="orifice",
        PL1_after=15.0e6)
    return base.with_options(**options) if options else base


#: assumed hardware of the paper's test rig (Sec. 5): external plumbing and drilled
#: measurement ports enlarge every volume ("greatly increased the involved volumes"),
#: and the long pilot line adds a resistance in series with each bridge.  Values are
#: assumptions (the paper gives none), calibrated against Tables 4-5 in the report.
RIG_VOLUME_FACTOR = 5.0
RIG_PILOT_FRACTION = 0.2


def rig_test(dP_fixed: float = 427e3, dP_L: float = 1640e3, *, Qs: float = 4.99e-4,
             phi_frac: float = 0.5, P_L0: float = 5.0e6, tau_load: float = 0.05,
             volume_factor: float = RIG_VOLUME_FACTOR,
             pilot_fraction: float = RIG_PILOT_FRACTION,
             design: ValveDesign | None = None, **options: Any) -> Scenario:
    """The experimental circuit of Sec. 5 (Fig. 8) and its step test (Figs. 9-10).

    The branch-1 load is bypassed at 0.5 s and the record runs to 3 s: with the rig's
    low fixed-orifice drops (0.15-1.5 MPa instead of the design's 7 MPa) the bridges
    drive the spool an order of magnitude more slowly than in the standard test.

    Parameters
    ----------
    dP_fixed : float
        Pressure drop across the (external, adjustable) fixed orifices [Pa]; the
        orifices are sized to give it at ``Qs/2`` (Fig. 9: 427 kPa).
    dP_L : float
        Load pressure difference after branch 1's load is bypassed [Pa] (Fig. 9: 1640 kPa).
    Qs : float
        Source flow [m^3/s] (Fig. 9: 4.99e-4 = 29.9 L/min).
    P_L0 : float
        Load settings before the step [Pa] (not given in the paper; assumed 5 MPa).
    tau_load : float
        Counterbalance valve response time constant [s] (assumed 50 ms: Fig. 10 shows
        the load pressure difference building over tens of milliseconds).
    volume_factor : float
        Factor on ``V_s, V_a, V_L`` for the external plumbing [-] (assumed 5).
    pilot_fraction : float
        Pilot-line resistance as a fraction of the groove resistance ``R_g`` [-]
        (assumed 0.2; it pulls the ratio toward 50:50, Sec. 5).
    design : ValveDesign, optional
        Used only to turn ``pilot_fraction`` into a resistance (default: Table 3).
    """
    positive("volume_factor", volume_factor)
    in_range("pilot_fraction", pilot_fraction, 0.0, 10.0)
    d = design or ValveDesign()
    R_g = size_design(d).R_g
    changes = (("V_s", d.V_s * volume_factor), ("V_a", d.V_a * volume_factor),
               ("V_L", d.V_L * volume_factor), ("R_pilot", pilot_fraction * R_g))
    base = Scenario(
        name="rig",
        description=f"paper Sec. 5 test rig: Qs = {Qs:g} m^3/s, dP_fixed = {dP_fixed:g} Pa, "
                    f"branch-1 counterbalance load bypassed at 0.5 s (dP_L = {dP_L:g} Pa)",
        t_end=3.0, dt_out=2e-3, step_time=0.5, phi_frac=phi_frac, Qs=Qs, load="setting",
        PL1_after=None, P_L0=P_L0, dP_L=dP_L, dP_fixed=dP_fixed, tau_load=tau_load,
        design_changes=changes)
    return base.with_options(**options) if options else base


def ratio_step(phi_frac_after: float = 0.35, *, phi_frac: float = 0.5,
               rotate_time: float = 0.05, **options: Any) -> Scenario:
    """Rotate the spool from ``phi_frac`` to ``phi_frac_after`` and watch the ratio move.

    The paper's Fig. 13 turns the spool from centred to "fully counter-clockwise"; the
    angle reached is not given, so ``phi_frac_after = 0.35`` is assumed.  The stepper
    motor's move is a ramp of ``rotate_time`` [s] starting at 0.3 s, loads as in the
    standard test (both orifices sized for 10 MPa at 50:50, held constant).
    """
    base = Scenario(
        name="ratio-step",
        description=f"spool rotated from phi_frac {phi_frac:g} to {phi_frac_after:g} at 0.3 s "
                    f"(paper Fig. 13), Qs = 1e-3 m^3/s, fixed load orifices",
        t_end=0.8, dt_out=1e-3, step_time=0.3, phi_frac=phi_frac,
        phi_frac_after=phi_frac_after, Qs=1e-3, load="orifice", PL1_after=None,
        rotate_time=rotate_time)
    return base.with_options(**options) if options else base


def stepper_rotation(phi_frac: float, phi_frac_after: float, step_frac: float,
                     step_period: float, t0: float) -> Signal:
    """A stepper-motor staircase for ``phi_frac`` (for users' own scenarios)."""
    return stepper(t0, phi_frac, phi_frac_after, step_frac, step_period)


def get_scenario(name: str, **options: Any) -> Scenario:
    """A scenario by name (``standard``, ``rig``, ``ratio-step``) with options."""
    makers = {"standard": standard_test, "rig": rig_test, "ratio-step": ratio_step}
    if name not in makers:
        raise ParameterError(
            f"scenario = {name!r} is not one of {', '.join(SCENARIO_NAMES)}")
    return makers[name](**options)
