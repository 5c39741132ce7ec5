"""Scenarios: the rig's plumbing follows each design, loads are sized as the paper says.

Hand calculations use the orifice equation (paper Eqs. 1-2, Merritt 1967 Eq. 3-6),
``Q = Cd A sqrt(2 dP / rho)``, written out here independently of the package.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.physics import orifice_flow
from flowdivider.scenarios import (
    RIG_PILOT_FRACTION,
    RIG_VOLUME_FACTOR,
    SCENARIO_NAMES,
    Scenario,
    get_scenario,
    ratio_step,
    rig_test,
    standard_test,
)
from flowdivider.scenarios import scenario as scenario_module
from flowdivider.scenarios.loads import (
    CylinderLoad,
    Load,
    LoadContext,
    LoadSignals,
    LoadWithStates,
    OrificeLoad,
    SettingLoad,
    load_orifice_area,
)
from flowdivider.scenarios.signals import Constant
from flowdivider.sizing import size_design

#: one to a few roundings of the same arithmetic written two ways (products, a square
#: root, a quotient): 1e-12 relative is far above that and far below any physics change
ROUNDOFF = 1e-12

TABLE3 = ValveDesign()
#: a candidate with its own plumbing: a larger source volume and a narrower groove
#: (b = 1.0 mm raises R_g by 1.35/1.0, so its pilot line differs from Table 3's)
CANDIDATE = ValveDesign().with_values(V_s=1e-4, b=1.0e-3)


def _hand_area(q: float, dp: float, design: ValveDesign) -> float:
    """Eqs. 1-2 inverted by hand: A = Q / (Cd sqrt(2 dP / rho))."""
    return q / (design.Cd * math.sqrt(2.0 * dp / design.rho))


# --------------------------------------------------------------------- rig plumbing
def test_rig_runs_each_design_on_its_own_volumes_and_pilot_line():
    prep = rig_test().prepare(CANDIDATE)
    p = prep.p
    f = RIG_VOLUME_FACTOR
    assert p[m.P_VSRC] == pytest.approx(f * 1e-4, rel=ROUNDOFF)  # 5e-4, not Table 3's 1e-4
    assert p[m.P_VA] == pytest.approx(f * CANDIDATE.V_a, rel=ROUNDOFF)
    assert p[m.P_VL] == pytest.approx(f * CANDIDATE.V_L, rel=ROUNDOFF)
    R_g = size_design(CANDIDATE).R_g
    assert p[m.P_RPIL] == pytest.approx(RIG_PILOT_FRACTION * R_g, rel=ROUNDOFF)
    # and not Table 3's pilot line (the frozen value of the old rig_test): 2.29e11
    # against 1.61e11 Pa s/m^3
    assert p[m.P_RPIL] > 1.4 * RIG_PILOT_FRACTION * size_design(TABLE3).R_g
    assert prep.design.V_s == p[m.P_VSRC] and prep.design.R_pilot == p[m.P_RPIL]


def test_rig_design_argument_is_deprecated_and_never_applied_twice():
    plain = rig_test().prepare(CANDIDATE)
    with pytest.warns(DeprecationWarning, match="design"):
        sc = rig_test(design=CANDIDATE)
    twice = sc.prepare(CANDIDATE)
    np.testing.assert_array_equal(twice.p, plain.p)
    # passing another design changes nothing either: the plumbing follows the run's design
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        other = rig_test(design=TABLE3).prepare(CANDIDATE)
    np.testing.assert_array_equal(other.p, plain.p)


def test_rig_volume_factor_and_pilot_fraction_are_options():
    prep = get_scenario("rig", volume_factor=2.0, pilot_fraction=0.0).prepare(CANDIDATE)
    assert prep.p[m.P_VSRC] == pytest.approx(2.0 * CANDIDATE.V_s, rel=ROUNDOFF)
    assert prep.p[m.P_RPIL] == 0.0
    # the standard test runs the valve alone: the design's own volumes and pilot line
    std = standard_test().prepare(CANDIDATE)
    assert std.p[m.P_VSRC] == CANDIDATE.V_s and std.p[m.P_RPIL] == CANDIDATE.R_pilot


def test_absolute_design_changes_come_before_the_relative_plumbing():
    sc = rig_test().with_options(design_changes=(("V_s", 1e-3),))
    assert sc.prepare(TABLE3).p[m.P_VSRC] == pytest.approx(RIG_VOLUME_FACTOR * 1e-3,
                                                           rel=ROUNDOFF)


def test_rig_objective_evaluates_a_candidate_on_its_own_plumbing():
    """``optimize --scenario rig`` judges each candidate on its own rig: the objective's
    metrics are those of ``simulate(candidate, rig)``, and differ from a run on Table 3's
    frozen plumbing (the old behaviour) by far more than the solver tolerance."""
    from flowdivider.simulation import simulate
    from flowdivider.studies.objectives import ValveObjective

    base = ValveDesign().with_values(V_s=1e-4)
    obj = ValveObjective(names=("b",), base=base, scenario_name="rig")
    x = np.array([1.0e-3])
    ev = obj.evaluate(x)
    assert ev.ok, ev.message
    cand = obj.design(x)
    own = simulate(cand, rig_test()).metrics
    # the same simulation on the same inputs: equal up to roundoff
    assert ev.metrics["ess_percent"] == pytest.approx(own["ess_percent"], rel=ROUNDOFF)
    assert ev.metrics["ecudy"] == pytest.approx(own["ecudy"], rel=ROUNDOFF)
    t3_plumbing = cand.with_values(V_s=RIG_VOLUME_FACTOR * TABLE3.V_s,
                                   V_a=RIG_VOLUME_FACTOR * TABLE3.V_a,
                                   V_L=RIG_VOLUME_FACTOR * TABLE3.V_L,
                                   R_pilot=RIG_PILOT_FRACTION * size_design(TABLE3).R_g)
    frozen = simulate(t3_plumbing, rig_test(volume_factor=1.0, pilot_fraction=None)).metrics
    # 0.384 % against 0.390 %: a 1.5 % change, three orders above the solver's 1e-6
    assert abs(frozen["ess_percent"] - own["ess_percent"]) > 1e-3


# --------------------------------------------------------------------- load sizing
def test_standard_load_orifices_sized_for_10_MPa_and_stepped_to_15_MPa():
    """Paper Sec. 4: both loads 10 MPa at steady state; branch 1 -> 15 MPa at 0.4 s."""
    prep = standard_test().prepare(TABLE3)
    q_b = 1e-3 / 2.0
    a10 = _hand_area(q_b, 10e6, TABLE3)
    a15 = _hand_area(q_b, 15e6, TABLE3)
    assert a10 == pytest.approx(5.406e-6, rel=1e-3)  # 0.5 L/s at 10 MPa, Cd 0.61, 870 kg/m^3
    assert prep.u0[m.U_AL1] == pytest.approx(a10, rel=ROUNDOFF)
    assert prep.u0[m.U_AL2] == pytest.approx(a10, rel=ROUNDOFF)
    assert [(s.t0, s.t1) for s in prep.segs] == [(0.0, 0.4), (0.4, 2.0)]
    after = prep.segs[1].U[0]
    assert after[m.U_AL1] == pytest.approx(a15, rel=ROUNDOFF)
    assert after[m.U_AL2] == pytest.approx(a10, rel=ROUNDOFF)
    assert prep.segs[0].U[-1, m.U_AL1] == pytest.approx(a10, rel=ROUNDOFF)  # left limit
    # the model's (regularised) load law gives back the sizing pressures: the transition
    # pressure p_cr lowers the flow by a factor (1 + (p_cr/dP)^2)^(-1/4), i.e. by
    # (p_cr/dP)^2 / 4 = 2.5e-9 at 10 MPa for p_cr = 1 kPa; (p_cr/dP)^2 bounds it
    for area, dp in ((a10, 10e6), (a15, 15e6)):
        q = orifice_flow(TABLE3.Cd * area, dp, TABLE3.rho, TABLE3.p_cr)
        assert q == pytest.approx(q_b, rel=(TABLE3.p_cr / dp) ** 2)
    assert np.all(prep.u0[[m.U_PC1, m.U_PC2]] == 0.0)  # to tank


def test_load_orifices_follow_the_designs_Cd_rho_PL_nom_and_the_flow():
    d = ValveDesign().with_values(Cd=0.7, rho=850.0, PL_nom=12e6)
    prep = standard_test(Qs=8e-4, PL1_after=18e6).prepare(d)
    assert prep.u0[m.U_AL1] == pytest.approx(_hand_area(4e-4, 12e6, d), rel=ROUNDOFF)
    assert prep.segs[1].U[0, m.U_AL1] == pytest.approx(_hand_area(4e-4, 18e6, d),
                                                       rel=ROUNDOFF)


def test_rig_fixed_orifices_sized_for_dP_fixed_at_half_the_source_flow():
    """Sec. 5: the external orifices are set by their drop; the bridge (groove, ends and
    pilot line) bypasses ``dP / R_bridge`` of the branch flow in parallel."""
    qs, dp = 4.99e-4, 427e3
    prep = rig_test(dP_fixed=dp, Qs=qs).prepare(CANDIDATE)
    R_g = size_design(CANDIDATE).R_g
    R_bridge = R_g * (1.0 + 2.0 * CANDIDATE.R_min_frac) + RIG_PILOT_FRACTION * R_g
    hand = _hand_area(qs / 2.0 - dp / R_bridge, dp, CANDIDATE)
    assert prep.p[m.P_AO1] == pytest.approx(hand, rel=ROUNDOFF)
    assert prep.p[m.P_AO2] == prep.p[m.P_AO1] and prep.cda_ratio == 1.0
    # orifice plus bridge pass the branch flow at dP_fixed, up to the orifice law's
    # regularisation, (p_cr/dP)^2 / 4 = 1.4e-6 at 427 kPa (see the standard test above)
    q = orifice_flow(CANDIDATE.Cd * hand, dp, CANDIDATE.rho, CANDIDATE.p_cr) + dp / R_bridge
    assert q == pytest.approx(qs / 2.0, rel=(CANDIDATE.p_cr / dp) ** 2)


def test_rig_loads_are_counterbalance_settings_with_the_bypass_step():
    sc = rig_test(dP_L=1640e3, P_L0=5e6, tau_load=0.05)
    prep = sc.prepare(TABLE3)
    assert prep.p[m.P_TAU] == 0.05
    assert [(s.t0, s.t1) for s in prep.segs] == [(0.0, 0.5), (0.5, 3.0)]
    before, after = prep.segs[0].U[-1], prep.segs[1].U[0]
    assert before[m.U_PC1] == 5e6 and after[m.U_PC1] == 5e6 - 1640e3
    assert before[m.U_PC2] == after[m.U_PC2] == 5e6
    assert prep.u0[m.U_AL1] == prep.u0[m.U_AL2] == sc.A_cb
    assert [type(ld) for ld in prep.loads] == [SettingLoad, SettingLoad]


def test_ratio_step_rotates_the_spool_and_holds_the_loads():
    prep = ratio_step(0.35, rotate_time=0.05).prepare(TABLE3)
    assert prep.phi_frac_desired == 0.35
    sig = prep.signals[m.U_PHI]
    assert sig(0.3) == 0.5 and sig(0.35) == 0.35 and sig(0.325) == pytest.approx(0.425)
    assert len(prep.segs) == 1  # no jump anywhere: loads constant, rotation a ramp
    # a ratio step on the standard test keeps its loads too (PL1_after is not applied)
    prep2 = standard_test(phi_frac_after=0.4).prepare(TABLE3)
    assert prep2.signals[m.U_AL1](0.9) == prep2.signals[m.U_AL1](0.0)


def test_output_grid_joins_coarse_and_fine_samples_without_near_duplicates():
    sc = standard_test()
    t = sc.prepare(TABLE3).t_out
    assert t[0] == 0.0 and t[-1] == sc.t_end == 2.0  # the first record (extended if unsteady)
    assert np.min(np.diff(t)) > 1e-9
    fine = t[(t >= 0.4) & (t <= 0.42)]
    assert np.allclose(np.diff(fine), 5e-5)  # dt_fine over fine_span after the step
    mid = t[(t >= 0.42) & (t <= 0.4 + sc.late_span)]
    assert np.allclose(np.diff(mid), sc.dt_out)  # dt_out over late_span (t_cum inside)
    late = t[t >= 0.4 + sc.late_span]
    assert np.allclose(np.diff(late), 10 * sc.dt_out)  # dt_late after it
    assert np.allclose(np.diff(t[t <= 0.4]), 10 * sc.dt_out)  # and before the step
    with pytest.raises(ValueError):  # shared by every run: read-only, so none can alter it
        t[:] = -1.0
    assert sc.prepare(TABLE3).t_out[0] == 0.0


# --------------------------------------------------------------------- components
def test_load_components_state_their_parameters():
    for cls in (OrificeLoad, SettingLoad):
        params = cls.parameters()
        assert params
        for par in params:
            assert par.unit and par.description and par.source, (cls.__name__, par.name)
            assert getattr(cls(), par.name) == par.default
    names = {par.name: par for par in OrificeLoad.parameters()}
    assert names["P_L"].default == 10e6 and names["P_L"].unit == "Pa"


def test_load_orifice_area_is_the_orifice_equation_inverted():
    assert load_orifice_area(0.5e-3, 10e6, 0.61, 870.0) == pytest.approx(
        0.5e-3 / (0.61 * math.sqrt(2e7 / 870.0)), rel=ROUNDOFF)
    with pytest.raises(ParameterError, match="load pressure drop"):
        load_orifice_area(1e-3, 0.0, 0.61, 870.0)


def test_load_components_validate_their_parameters():
    with pytest.raises(ParameterError, match="P_L_after"):
        OrificeLoad(P_L_after=-1.0)
    with pytest.raises(ParameterError, match="dP_bypass"):
        SettingLoad(P_set=1e6, dP_bypass=2e6)
    with pytest.raises(ParameterError, match="tau_load"):
        SettingLoad(tau_load=0.0)


class _Actuator(Load):
    """A load with states of its own that is not a cylinder: no backend integrates it."""

    state_names = ("y", "dy")

    def signals(self, ctx: LoadContext) -> LoadSignals:
        return LoadSignals(A_L=Constant(1e-6), Pc_cmd=Constant(0.0))

    def model_states(self, branch: int) -> tuple[int, ...]:
        return ()

    def initial_state(self, ctx: LoadContext) -> np.ndarray:
        return np.zeros(2)


def test_a_load_with_states_other_than_a_cylinder_is_refused(monkeypatch):
    # the model integrates a cylinder's states only (model.set_cylinders); any other
    # load with states must be refused, naming them, not run with its states frozen
    assert isinstance(_Actuator(), LoadWithStates)
    assert isinstance(CylinderLoad(), LoadWithStates)
    assert not isinstance(OrificeLoad(), LoadWithStates)
    monkeypatch.setitem(scenario_module.LOAD_BUILDERS, "actuator",
                        lambda sc, d: (_Actuator(), _Actuator()))
    sc = standard_test(load="actuator")
    with pytest.raises(ParameterError, match="states y, dy.*only a CylinderLoad"):
        sc.prepare(TABLE3)


@pytest.mark.parametrize(("pair", "named"), [
    ((CylinderLoad(), OrificeLoad()), "one outlet only"),
    ((CylinderLoad(stroke=0.5), CylinderLoad(stroke=0.6)), "stroke"),
    ((CylinderLoad(y0=0.0), CylinderLoad(y0=0.01)), "y0"),
    ((CylinderLoad(line_volume=1e-4), CylinderLoad(line_volume=2e-4)), "one V_L"),
])
def test_cylinder_pairs_the_model_cannot_hold_are_refused(monkeypatch, pair, named):
    # the model has one cylinder per outlet, one stroke, one start position and one
    # line volume V_L for both branches (model.set_cylinders, docs/model.md Sec. 5.1)
    monkeypatch.setitem(scenario_module.LOAD_BUILDERS, "pair", lambda sc, d: pair)
    with pytest.raises(ParameterError, match=named):
        standard_test(load="pair", PL1_after=None).prepare(TABLE3)


def test_loads_with_different_lags_are_refused(monkeypatch):
    monkeypatch.setitem(scenario_module.LOAD_BUILDERS, "mixed",
                        lambda sc, d: (SettingLoad(tau_load=0.01), SettingLoad(tau_load=0.02)))
    with pytest.raises(ParameterError, match="one tau_load"):
        rig_test(load="mixed").prepare(TABLE3)


# --------------------------------------------------------------------- names, options
def test_get_scenario_by_name():
    assert SCENARIO_NAMES == ("standard", "rig", "ratio-step", "sync")
    for name in SCENARIO_NAMES:
        sc = get_scenario(name)
        assert isinstance(sc, Scenario) and sc.name == name
    assert get_scenario("rig", dP_fixed=154e3).dP_fixed == 154e3
    assert get_scenario("standard", t_end=2.0).t_end == 2.0
    assert get_scenario("ratio-step", phi_frac_after=0.6).phi_frac_after == 0.6
    assert get_scenario("sync", bore2=0.04).cylinders.bore2 == 0.04
    with pytest.raises(ParameterError, match="'bogus'.*standard, rig, ratio-step, sync"):
        get_scenario("bogus")


@pytest.mark.parametrize(("make", "options", "named"), [
    (standard_test, {"bogus": 1.0}, "bogus"),
    (standard_test, {"load": "cylinder"}, "load"),
    (standard_test, {"phi_frac": 1.0}, "phi_frac"),
    (standard_test, {"Qs": -1e-3}, "Qs"),
    (standard_test, {"PL1_after": 0.0}, "PL1_after"),
    (standard_test, {"t_end": math.nan}, "t_end"),
    (standard_test, {"step_time": 2.0}, "step_time"),
    (rig_test, {"dP_L": 6e6}, "dP_L"),
    (rig_test, {"dP_fixed": 0.0}, "dP_fixed"),
    (rig_test, {"tau_load": 0.0}, "tau_load"),
    (rig_test, {"volume_factor": 0.0}, "volume_factor"),
    (rig_test, {"pilot_fraction": -0.1}, "pilot_fraction"),
    (ratio_step, {"phi_frac_after": 0.0}, "phi_frac_after"),
    (ratio_step, {"rotate_time": -1.0}, "rotate_time"),
])
def test_bad_options_raise_parameter_error_naming_them(make, options, named):
    with pytest.raises(ParameterError, match=named):
        make(**options)


def test_to_dict_is_json_and_names_the_relative_plumbing():
    d = rig_test().to_dict()
    assert d["volume_factor"] == RIG_VOLUME_FACTOR
    assert d["pilot_fraction"] == RIG_PILOT_FRACTION
    assert d["design_changes"] == {}
    json.dumps(d)


def test_the_default_standard_test_is_built_once_and_is_the_standard_test():
    """``standard_test()`` returns one immutable instance (an optimiser asks for it at
    every evaluation); with options a new scenario, and the default is untouched."""
    from dataclasses import FrozenInstanceError

    from flowdivider.scenarios.named import _standard_base, _standard_description, standard_test

    sc = standard_test()
    assert standard_test() is sc
    assert sc == replace(_standard_base(), description=_standard_description(sc))
    hot = standard_test(temperature=60.0)
    assert hot is not sc and hot.temperature == 60.0 and sc.temperature == 40.0
    assert "60" in hot.description
    with pytest.raises(FrozenInstanceError):
        sc.t_end = 3.0  # type: ignore[misc]


def test_orifice_load_signals_are_kept_by_their_numbers():
    """Equal numbers give the same (frozen) signals, so that the segments of an
    optimiser's candidates are one kept table; any number that differs gives its own,
    with the area of Eq. 2 inverted (Q = Cd A sqrt(2 dp / rho)); a number given as a 0-d
    array is still served (not kept)."""
    from flowdivider.scenarios.loads import LoadContext, OrificeLoad

    d = ValveDesign()
    ld = OrificeLoad(P_L=10e6, P_L_after=15e6, step_time=0.4)
    a = ld.signals(LoadContext(design=d, q_branch=5e-5))
    b = OrificeLoad(P_L=10e6, P_L_after=15e6, step_time=0.4).signals(
        LoadContext(design=d.with_values(r=0.012), q_branch=5e-5))
    assert a is b
    c = ld.signals(LoadContext(design=d.with_values(Cd=0.65), q_branch=5e-5))
    assert c is not a
    area = 5e-5 / (0.65 * math.sqrt(2 * 10e6 / d.rho))
    assert c.A_L.before == pytest.approx(area, rel=1e-12)
    assert c.A_L.after == pytest.approx(area * math.sqrt(10e6 / 15e6), rel=1e-12)
    z = OrificeLoad(P_L=10e6, P_L_after=15e6, step_time=np.array(0.4)).signals(
        LoadContext(design=d, q_branch=5e-5))
    assert z == a and z is not a
