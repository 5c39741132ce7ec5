"""The named tests: the paper's standard test (Sec. 4), its test rig (Sec. 5) and a ratio
step (Fig. 13), each a :class:`~flowdivider.scenarios.scenario.Scenario` described by
the values it runs with; :func:`get_scenario` finds them (and ``sync``,
:mod:`flowdivider.scenarios.sync`) by name."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.scenarios.scenario import SCENARIO_NAMES, Scenario
from flowdivider.scenarios.signals import Signal, stepper


# ---------------------------------------------------------------------- the scenarios
def standard_test(**options: Any) -> Scenario:
    """The paper's standard test (Sec. 4, Fig. 5).

    ``phi = phi0/2``, ``Q_s = 1e-3 m^3/s``, both load orifices sized so both load
    pressures are 10 MPa at steady state; at ``t = 0.4 s`` branch 1's load orifice is
    reduced so that its steady load pressure becomes 15 MPa.  First record 2.0 s (extended
    until steady, :mod:`flowdivider.simulation.steadiness`).

    Without options the one (immutable) default instance is returned: an optimiser
    asks for it at every evaluation, and building it costs as much as a tenth of one.
    """
    if not options:
        return _default_standard_test()
    return _described(_standard_base(), options, _standard_description)


def _standard_base() -> Scenario:
    return Scenario(
        name="standard", description="",
        t_end=2.0, dt_out=1e-3, step_time=0.4, phi_frac=0.5, Qs=1e-3, load="orifice",
        PL1_after=15.0e6)


@functools.cache
def _default_standard_test() -> Scenario:
    return _described(_standard_base(), {}, _standard_description)


def _flow_text(Qs: float | None) -> str:
    """``Qs = 0.001 m^3/s (60 L/min)``, or the design's nominal flow when None."""
    from flowdivider.units import LPM

    if Qs is None:
        return "Qs = the design's Qs_nom"
    return f"Qs = {Qs:g} m^3/s ({Qs / LPM:.4g} L/min)"


def _standard_description(sc: Scenario) -> str:
    """The standard test's one-line description, from the values it runs with."""
    step = ("" if sc.PL1_after is None else
            f", branch-1 load orifice reduced at {sc.step_time:g} s so PL1 -> "
            f"{sc.PL1_after / 1e6:g} MPa")
    return (f"paper Sec. 4 standard test: phi_frac = phi/phi0 = {sc.phi_frac:g}, "
            f"{_flow_text(sc.Qs)}, oil {sc.temperature:g} degC, both loads at the design's "
            f"PL_nom (10 MPa in Table 3){step}")


def _rig_description(sc: Scenario) -> str:
    """The rig test's one-line description, from the values it runs with."""
    fixed = ("the design's PoPt dPt" if sc.dP_fixed is None else
             f"{sc.dP_fixed:g} Pa ({sc.dP_fixed / 1e3:.4g} kPa)")
    return (f"paper Sec. 5 test rig: phi_frac = phi/phi0 = {sc.phi_frac:g}, "
            f"{_flow_text(sc.Qs)}, oil {sc.temperature:g} degC, dP_fixed = {fixed}, "
            f"branch-1 counterbalance load bypassed at {sc.step_time:g} s (dP_L = "
            f"{sc.dP_L:g} Pa, {sc.dP_L / 1e3:.4g} kPa)")


def _ratio_description(sc: Scenario) -> str:
    """The ratio step's one-line description, from the values it runs with."""
    return (f"spool rotated from phi_frac {sc.phi_frac:g} to {sc.phi_frac_after:g} at "
            f"{sc.step_time:g} s (paper Fig. 13), {_flow_text(sc.Qs)}, oil "
            f"{sc.temperature:g} degC, fixed load orifices")


def _described(base: Scenario, options: dict[str, Any],
               describe: Callable[[Scenario], str]) -> Scenario:
    """``base`` with ``options``, described by ``describe`` from the values it runs with
    (so a header shows the overrides), unless ``options`` gives its own description."""
    sc = base.with_options(**options) if options else base
    if options.get("description"):
        return sc
    return replace(sc, description=describe(sc))


#: assumed hardware of the paper's test rig (Sec. 5): external plumbing and drilled
#: measurement ports enlarge every volume ("greatly increased the involved volumes"),
#: and the long pilot line adds a resistance in series with each bridge.  Values are
#: assumptions (the paper gives none); the volumes do not move a stuck spool's %E_ss, so
#: the report's calibration keeps them and fits the friction and the pilot line.
RIG_VOLUME_FACTOR = 5.0
RIG_PILOT_FRACTION = 0.2


def rig_test(dP_fixed: float = 427e3, dP_L: float = 1640e3, *, Qs: float = 4.99e-4,
             phi_frac: float = 0.5, P_L0: float = 5.0e6, tau_load: float = 0.05,
             volume_factor: float = RIG_VOLUME_FACTOR,
             pilot_fraction: float = RIG_PILOT_FRACTION,
             design: ValveDesign | None = None, **options: Any) -> Scenario:
    """The experimental circuit of Sec. 5 (Fig. 8) and its step test (Figs. 9-10).

    The branch-1 load is bypassed at 0.5 s and the first record is 3 s (extended until
    steady, to 6 s at 154 and 430 kPa): with the rig's low fixed-orifice drops
    (0.15-1.5 MPa instead of the design's 7 MPa) the bridges drive the spool an order of
    magnitude more slowly than in the standard test.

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
        Deprecated, no effect.  It once froze the rig's volumes and pilot line from this
        design into the scenario; they are now relative (``volume_factor``,
        ``pilot_fraction``) and applied to whichever design the scenario is run with.
    """
    if design is not None:
        warnings.warn("rig_test(design=...) has no effect: the rig's volumes and pilot line "
                      "follow the simulated design; drop the argument",
                      DeprecationWarning, stacklevel=2)
    base = Scenario(
        name="rig",
        description="",
        t_end=3.0, dt_out=2e-3, step_time=0.5, phi_frac=phi_frac, Qs=Qs, load="setting",
        PL1_after=None, P_L0=P_L0, dP_L=dP_L, dP_fixed=dP_fixed, tau_load=tau_load,
        volume_factor=volume_factor, pilot_fraction=pilot_fraction)
    return _described(base, options, _rig_description)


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
        description="",
        t_end=0.8, dt_out=1e-3, step_time=0.3, phi_frac=phi_frac,
        phi_frac_after=phi_frac_after, Qs=1e-3, load="orifice", PL1_after=None,
        rotate_time=rotate_time)
    return _described(base, options, _ratio_description)


def stepper_rotation(phi_frac: float, phi_frac_after: float, step_frac: float,
                     step_period: float, t0: float) -> Signal:
    """A stepper-motor staircase for ``phi_frac`` (for users' own scenarios)."""
    return stepper(t0, phi_frac, phi_frac_after, step_frac, step_period)


def get_scenario(name: str, **options: Any) -> Scenario:
    """A scenario by name (``standard``, ``rig``, ``ratio-step``, ``sync``) with options."""
    from flowdivider.scenarios.sync import sync_test

    makers = {"standard": standard_test, "rig": rig_test, "ratio-step": ratio_step,
              "sync": sync_test}
    if not isinstance(name, str) or name not in makers:
        raise ParameterError(
            f"scenario = {name!r} is not one of {', '.join(SCENARIO_NAMES)}")
    return makers[name](**options)
