"""The ``sync`` scenario: two cylinders fed by the divider, kept in step under unequal,
changing loads (issue 13).

The circuit is a :class:`~flowdivider.scenarios.loads.CylinderCircuit` (two
:class:`~flowdivider.scenarios.loads.CylinderLoad` s, their loads sized on the design's
``PL_nom``); :func:`sync_test` times the record and the load ramp on the leading
cylinder's ideal stroke time (:func:`sync_stroke_time`).  The metrics of the run are in
:mod:`flowdivider.analysis.sync`.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from flowdivider.errors import ParameterError
from flowdivider.scenarios.loads import CylinderCircuit
from flowdivider.scenarios.named import _described, _flow_text
from flowdivider.scenarios.scenario import Scenario, _plausible_flow
from flowdivider.steady import desired_shares, ideal_phi_frac
from flowdivider.validate import finite, in_range

__all__ = ["SYNC_RAMP", "SYNC_RECORD_FRACTION", "sync_stroke_time", "sync_test"]

#: the sync record ends at this fraction of the leading cylinder's ideal stroke time,
#: before it reaches its rod-end stop; branch 2's load ramp starts and ends at these
#: fractions of it (``SYNC_RAMP``)
SYNC_RECORD_FRACTION = 0.95
SYNC_RAMP = (0.2, 0.6)


def sync_stroke_time(circuit: CylinderCircuit, qs: float, phi_frac: float) -> float:
    """The leading cylinder's ideal stroke time [s]: the travel over its speed
    ``Q_s s_i / A_ci``, with the shares ``s_i`` of Eq. 6 (``CdA`` ratio 1)."""
    a1, a2 = circuit.areas
    s1, s2 = desired_shares(phi_frac)
    return circuit.travel() / max(qs * s1 / a1, qs * s2 / a2)


def sync_test(**options: Any) -> Scenario:
    """Two cylinders fed by the divider, kept in step under unequal, changing loads.

    Options are :class:`~flowdivider.scenarios.loads.CylinderCircuit`'s fields (``bore1,
    bore2, rod, stroke, y0, mass, F_coulomb, B_viscous, line_volume, PL1_frac,
    PL2_frac, PL2_frac_after, ramp_time, match_areas``) and :class:`Scenario`'s.
    Defaults (assumed, for the Table 3 valve: ``Q_s = 1e-3 m^3/s``, ``PL_nom = 10
    MPa``): two 50 mm bore / 28 mm rod cylinders, 0.5 m stroke starting 10 mm off the
    cap end, 200 kg, 200 N seal and 2000 N s/m viscous friction, 0.1 L of hose each;
    branch 1 steady at 0.8 ``PL_nom``, branch 2 ramping from 0.4 to 1.0 ``PL_nom``
    between 20 % and 60 % of the leading cylinder's ideal stroke time ``T``
    (:func:`sync_stroke_time`; ``step_time``, the metrics' origin, is the ramp's
    start).  The record is fixed (cylinders are never steady) and ends at 95 % of
    ``T``.  ``match_areas`` (with unequal bores) sets ``phi_frac`` by the inverse of
    Eq. 6, so it cannot be given with ``phi_frac``.
    """
    names = {f.name for f in fields(CylinderCircuit)}
    given = {k: options.pop(k) for k in list(options) if k in names}
    circuit = CylinderCircuit(**given)
    phi = options.pop("phi_frac", None)
    if circuit.match_areas and phi is not None:
        raise ParameterError("match_areas sets phi_frac (the inverse of Eq. 6 at the piston "
                             "area ratio): give one or the other")
    qs = options.get("Qs")
    qs = 1e-3 if qs is None else qs
    _plausible_flow("Qs", qs)
    a1, a2 = circuit.areas
    if circuit.match_areas:
        phi = ideal_phi_frac(a1 / a2)
    phi = in_range("phi_frac", 0.5 if phi is None else phi, 0.0, 1.0, low_open=True,
                   high_open=True)
    T = sync_stroke_time(circuit, qs, phi)
    ts = SYNC_RAMP[0] * T
    if "ramp_time" not in given:
        circuit = replace(circuit, ramp_time=(SYNC_RAMP[1] - SYNC_RAMP[0]) * T)
    t_end = options.pop("t_end", None)
    t_end = SYNC_RECORD_FRACTION * T if t_end is None else finite("t_end", t_end)
    if t_end <= ts:
        raise ParameterError(f"t_end = {t_end:g} s must be after the load ramp's start, "
                             f"{ts:.4g} s ({SYNC_RAMP[0]:g} of the ideal stroke time "
                             f"{T:.4g} s)")
    base = Scenario(
        name="sync", description="", t_end=t_end, dt_out=1e-3, step_time=ts,
        phi_frac=phi, Qs=1e-3, load="cylinder", PL1_after=None, late_span=t_end,
        fine_span=0.0, cylinders=circuit, fixed_record=True)
    return _described(base, options, _sync_description)


def _sync_description(sc: Scenario) -> str:
    """The sync test's one-line description, from the values it runs with."""
    c = sc.cylinders
    assert c is not None
    bores = (f"{c.bore1 * 1e3:g} mm bore" if c.bore1 == c.bore2 else
             f"{c.bore1 * 1e3:g} and {c.bore2 * 1e3:g} mm bores")
    how = ("the valve's static ratio" if c.match_by == "static" else "Eq. 6 inverted")
    angle = (f"phi_frac {sc.phi_frac:.4g} matched to the areas ({how})"
             if c.match_areas else f"phi_frac = {sc.phi_frac:g}")
    return (f"two cylinders in step ({bores}, {c.rod * 1e3:g} mm rod, {c.stroke:g} m "
            f"stroke) on the {sc.divider} divider, {angle}, {_flow_text(sc.Qs)}, oil "
            f"{sc.temperature:g} degC; loads {c.PL1_frac:g} PL_nom on branch 1, "
            f"{c.PL2_frac:g} -> {c.PL2_frac_after:g} PL_nom on branch 2 from "
            f"{sc.step_time:.3g} s over {c.ramp_time:.3g} s; record {sc.t_end:.3g} s")
