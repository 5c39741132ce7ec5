"""Two cylinders in step (issue 13, part 4): the cylinder load, the ``sync`` scenario and
its position error, checked against hand calculations.

Hand calculations, written out here independently of the package:

* a piston moving at a steady speed: ``yd = Q / A_c`` and the force balance ``A_c P_L =
  F + B yd + F_c`` (Newton's second law with zero acceleration, docs/model.md Sec. 5.1);
* continuity: no oil leaves the circuit but through the pistons (every leakage path of
  the valve is internal), so ``A_c1 yd1 + A_c2 yd2 = Q_s`` once the pressures are
  steady;
* the load-change error of the divider (docs/model.md Sec. 10.1): the spool's travel
  ``dx`` needs the end chambers' oil ``A_e dx`` to pass the bridge grooves, which takes
  ``integral (P_a1 - P_a2) dt = A_e (R_g + 2 R_min) dx``; the fixed orifices turn that
  into a flow difference, plus the chambers' own oil, and the line of the rising load
  stores ``V dP / beta``.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from flowdivider import model as m
from flowdivider.analysis.sync import (
    DIVIDER_ROWS,
    analytic_travel,
    compare_dividers,
    sync_metrics,
)
from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.model import Effects
from flowdivider.scenarios import CylinderCircuit, CylinderLoad, get_scenario, sync_test
from flowdivider.simulation import simulate
from flowdivider.simulation.run import initial_state
from flowdivider.sizing import size_design

TABLE3 = ValveDesign()
QS = 1e-3  # the sync scenario's source flow [m^3/s] (Table 3's Qs_nom)


def _area(bore: float) -> float:
    return math.pi * bore ** 2 / 4.0


def _stop_tail(d: float) -> float:
    """The push [N] of a smoothed end stop on a piston ``d`` [m] off it: the tail of
    ``k ramp_eps(-d)`` = ``k eps^2 / (4 d)`` for ``d >> eps`` (docs/model.md Sec. 2.7),
    2.5 N at 10 mm with the model's stiffness 1e9 N/m and smoothing 10 um."""
    return m.K_CSTOP * m.EPS_CSTOP ** 2 / (4.0 * d)


#: the stops' net push [N] on a piston at the start, 10 mm off the cap end and 490 mm
#: off the rod end: 2.5 N forward, 0.05 N back
START_STOPS = _stop_tail(0.01) - _stop_tail(0.49)


# --------------------------------------------------------------------- the component
def test_cylinder_load_states_its_parameters_and_feeds_only_a_force():
    names = [p.name for p in CylinderLoad.parameters()]
    assert names == ["bore", "rod", "stroke", "y0", "mass", "F_coulomb", "B_viscous", "force",
                     "line_volume"]
    assert all(p.unit and p.source for p in CylinderLoad.parameters())
    c = CylinderLoad(bore=0.05, rod=0.028)
    # pi/4 d^2 by hand: 1963.5 mm^2 piston, 1963.5 - 615.8 = 1347.7 mm^2 annulus
    assert c.area == pytest.approx(1.9634954e-3, rel=1e-7)
    assert c.annulus_area == pytest.approx(1.9634954e-3 - 6.1575216e-4, rel=1e-7)
    # 10 kN, 0.25 m/s: (10000 + 2000 * 0.25 + 200) / 1.9635e-3 m^2 = 5.4495 MPa
    assert c.load_pressure(1e4, 0.25) == pytest.approx(10700.0 / 1.9634954e-3, rel=1e-7)


@pytest.mark.parametrize(("kwargs", "named"), [
    ({"bore": 0.0}, "bore"), ({"rod": 0.05}, "rod"), ({"y0": 0.5}, "y0"),
    ({"mass": -1.0}, "mass"), ({"F_coulomb": -1.0}, "F_coulomb"),
    ({"line_volume": -1e-4}, "line_volume"), ({"force": 1e4}, "force"),
])
def test_cylinder_load_refuses_bad_parameters(kwargs, named):
    with pytest.raises(ParameterError, match=named):
        CylinderLoad(**kwargs)


# --------------------------------------------------------------------- the scenario
def test_sync_defaults_time_the_record_on_the_ideal_stroke():
    sc = sync_test()
    c = sc.cylinders
    # leading cylinder's ideal stroke time by hand: (0.5 - 0.01) m over
    # (1e-3 / 2) / 1.9635e-3 = 0.25465 m/s -> 1.9242 s; record 95 %, ramp 20 % to 60 %
    T = 0.49 / (0.5e-3 / _area(0.05))
    assert sc.t_end == pytest.approx(0.95 * T, rel=1e-12)
    assert sc.step_time == pytest.approx(0.2 * T, rel=1e-12)
    assert c.ramp_time == pytest.approx(0.4 * T, rel=1e-12)
    assert sc.fixed_record and sc.load == "cylinder" and sc.divider == "variable"
    prep = sc.prepare(TABLE3)
    # the hose adds to the model's one line volume: 2e-5 + 1e-4 m^3
    assert prep.design.V_L == pytest.approx(TABLE3.V_L + 1e-4, rel=1e-12)
    assert prep.p[m.P_AC1] == pytest.approx(_area(0.05), rel=1e-12)
    # forces: 0.8 * 10 MPa * A on branch 1; branch 2 ramps 0.4 -> 1.0 * 10 MPa * A
    f1, f2 = prep.signals[m.U_F1], prep.signals[m.U_F2]
    assert f1(0.0) == pytest.approx(0.8e7 * _area(0.05), rel=1e-12)
    assert f2(0.0) == pytest.approx(0.4e7 * _area(0.05), rel=1e-12)
    assert f2(sc.t_end) == pytest.approx(1.0e7 * _area(0.05), rel=1e-12)
    assert prep.signals[m.U_AL1](0.0) == 0.0  # no load orifice: the piston is the load


@pytest.mark.parametrize(("options", "named"), [
    ({"bore1": 0.0}, "bore1"), ({"bore2": 2.0}, "bore2"), ({"rod": 0.06}, "rod"),
    ({"PL1_frac": 0.0}, "PL1_frac"), ({"PL2_frac_after": 3.0}, "PL2_frac_after"),
    ({"stroke": -1.0}, "stroke"), ({"match_areas": True, "phi_frac": 0.3}, "match_areas"),
    ({"t_end": 0.1}, "t_end"), ({"Qs": -1.0}, "Qs"), ({"bogus": 1.0}, "bogus"),
    ({"divider": "hydrostatic"}, "divider"),
])
def test_sync_refuses_bad_options_naming_them(options, named):
    with pytest.raises(ParameterError, match=named):
        sync_test(**options)


def test_a_cylinder_scenario_needs_its_circuit():
    with pytest.raises(ParameterError, match="needs cylinders"):
        replace(sync_test(), cylinders=None)


# --------------------------------------------------------------------- steady motion
@pytest.mark.parametrize("effects", [Effects(), Effects.ideal()], ids=["full", "ideal"])
@pytest.mark.parametrize("bore2", [0.05, 0.04])
def test_static_solve_moves_each_cylinder_at_its_flow_over_its_area(effects, bore2):
    prep = sync_test(bore2=bore2).prepare(TABLE3, effects)
    y = initial_state(prep, compiled=False)
    a1, a2 = _area(0.05), _area(bore2)
    # continuity (no oil leaves but through the pistons), to the solve's 1e-10
    assert a1 * y[m.S_YD1] + a2 * y[m.S_YD2] == pytest.approx(QS, rel=1e-9)
    # force balances at zero acceleration: A P_L = F + B yd + F_c - F_stop (the stops'
    # tails, START_STOPS), forces 0.8 and 0.4 x 10 MPa x A; tanh(yd/v_cc) = 1 to 1e-100
    # at 0.25 m/s
    for a, frac, yd, pl in ((a1, 0.8, y[m.S_YD1], y[m.S_PL1]),
                            (a2, 0.4, y[m.S_YD2], y[m.S_PL2])):
        hand = (frac * 1e7 * a + 2000.0 * yd + 200.0 - START_STOPS) / a
        assert pl == pytest.approx(hand, rel=1e-9)
    # the speeds are the branch flows over the areas: at 50:50 each Q_s/2 (the ideal
    # valve to 1e-5, measured 2e-6: the bypass of two bridges at unequal loads; the
    # full valve to 0.5 %, measured 0.14-0.25 %: its flow forces), so on unequal bores
    # the speeds are in the inverse ratio of the areas
    tol = 1e-5 if effects == Effects.ideal() else 5e-3
    assert y[m.S_YD1] == pytest.approx(QS / 2 / a1, rel=tol)
    assert y[m.S_YD2] / y[m.S_YD1] == pytest.approx(a1 / a2, rel=2 * tol)


def test_simulation_keeps_the_speeds_and_ends_on_the_force_balance():
    res = simulate(TABLE3, sync_test(bore2=0.04))
    a1, a2 = _area(0.05), _area(0.04)
    ts = res.scenario.step_time
    i = int(np.searchsorted(res.t, ts))
    assert res.t[i] == pytest.approx(ts, abs=1e-12)
    # before the ramp the pressures are constant, so no oil is stored: the swept volume
    # is Q_s t (the integrator's rtol 1e-6 on travels of 0.1 m)
    assert a1 * res.y1[i] + a2 * res.y2[i] == pytest.approx(QS * ts, rel=1e-5)
    # settled again at the end: branch 2 carries the full 10 MPa load, P_L2 = (1e7 A2 +
    # B yd2 + F_c - F_stop) / A2 (acceleration m dyd/dt < 1 N here; 1e-4)
    yd2 = res.yd2[-1]
    assert res.PL2[-1] == pytest.approx((1e7 * a2 + 2000.0 * yd2 + 200.0) / a2, rel=1e-4)
    assert a1 * res.yd1[-1] + a2 * yd2 == pytest.approx(QS, rel=1e-4)
    # summary: the last sample, not a window mean
    assert res.final["y1"] == res.y1[-1] and res.final["y2"] == res.y2[-1]
    e = res.y1 - res.y2
    assert res.metrics["sync_error_end"] == e[-1]
    assert res.metrics["sync_error_max"] == np.max(np.abs(e))


def test_other_scenarios_keep_their_keys():
    res = simulate(TABLE3, "standard")
    assert "sync_error_end" not in res.metrics and "y1" not in res.final


# --------------------------------------------------------------------- the error
def test_ideal_valve_end_error_is_the_bridge_lag_plus_compressibility():
    """The ideal valve (no friction, flow forces, leakage) on equal cylinders still ends
    9 mm out of step: the price of moving its spool through the bridge grooves, plus the
    oil the rising load compresses.  By hand (docs/model.md Sec. 10.1):

    * lag: with the spool moving at v the end chambers pass ``A_e v`` through the
      grooves (each ``R = R_g/2 + R_min`` on either side of the tap at 1/2), so the
      spool balance needs ``P_a1 - P_a2 = 2 R A_e v``; the fixed orifices turn that
      into ``Q_o1 - Q_o2 = -Q_o (P_a1 - P_a2) / (2 dp_o)`` and the chambers add their
      own ``2 A_e |v|`` to branch 1's side: for a spool travel dx,
      ``e_lag = (Q_o (R_g + 2 R_min) / (2 dp_o) + 2) A_e |dx| / A_c``;
    * compressibility: ``e_c = V dP / (beta A_c)`` for branch 2's 6 MPa rise, its line
      holding ``V = V_L + line + A_c y2`` (at mid-ramp).
    """
    sc = sync_test()
    res = simulate(TABLE3, sc, effects=Effects.ideal())
    s = size_design(TABLE3)
    c = sc.cylinders
    a = _area(c.bore1)
    a_e = s.A_e - math.pi * TABLE3.d_shaft ** 2 / 4.0  # the shaft through each end cap
    r_g, r_min = s.R_g, TABLE3.R_min_frac * s.R_g
    dpo = res.initial["Ps"] - res.initial["Pa1"]  # 7.0 MPa, the same at the end to 1e-5
    q_o = QS / 2 - dpo / (r_g + 2 * r_min)  # the orifice's share, net of the bypass
    dx = res.final["x"] - res.initial["x"]  # the spool's travel between the equilibria
    e_lag = (q_o * (r_g + 2 * r_min) / (2 * dpo) + 2.0) * a_e * abs(dx) / a
    t_mid = sc.step_time + c.ramp_time / 2
    vol = TABLE3.V_L + c.line_volume + a * (QS / 2 / a) * t_mid
    e_c = vol * 0.6 * TABLE3.PL_nom / TABLE3.beta / a
    e = res.metrics["sync_error_end"]
    assert e_lag == pytest.approx(7.47e-3, rel=0.01) and e_c == pytest.approx(1.54e-3, rel=0.01)
    # 2 %: the linearised orifice law and the mid-ramp volume (each under 1 %)
    assert e == pytest.approx(e_lag + e_c, rel=0.02)
    # the perfect divider (Eq. 6, incompressible) is exactly in step
    cmp = compare_dividers(TABLE3, sc)
    assert cmp.rows["analytic"].sync_error_max == 0.0


def test_conventional_divider_ends_closer_in_step_than_the_valve():
    """Issue 13 expected the variable valve to end closer in step than a conventional
    divider; in this model it does not, at 0.5 m and at 1 m of stroke.

    Both share the load-change lag (the conventional's ends see P_a through the same
    grooves: the bridges halve the drive and the resistance alike, so ``P_a1 - P_a2 =
    A_e v (R_g + 2 R_min)`` in both) and the compressibility; what differs is the
    steady error of the forces on the spool (flow forces, friction), which the bridges'
    halved pressure feedback ``P_b1 - P_b2 = (P_a1 - P_a2)/2`` doubles.  Measured
    (docs/model.md Sec. 10.1): 9.93 mm (valve), 9.37 (conventional), 9.00 (ideal valve).
    """
    for stroke in (0.5, 1.0):
        sc = sync_test(stroke=stroke)
        cmp = compare_dividers(TABLE3, sc)
        e = {k: cmp.rows[k].sync_error_end for k in DIVIDER_ROWS}
        assert 0.0 < e["ideal"] < e["conventional"] < e["variable"], (stroke, e)
        # before the ramp (steady loads, the spool still) only the flow forces act: the
        # halved feedback doubles the valve's rate of error (10 %: the forces themselves
        # differ a little with the spool's position)
        at_ts = {k: _e_at(cmp.series[k], sc.step_time) for k in ("variable", "conventional")}
        assert at_ts["variable"] / at_ts["conventional"] == pytest.approx(2.0, rel=0.1)
    assert e["variable"] - e["ideal"] > 1.5 * (e["conventional"] - e["ideal"])


def _e_at(series, t: float) -> float:
    ts, y1, y2 = series
    return float(np.interp(t, ts, y1 - y2))


def test_match_areas_keeps_unequal_bores_in_step():
    # 50 and 40 mm bores; at 50:50 the smaller leads: by hand e = Q_s/2 t (1/A1 - 1/A2)
    a1, a2 = _area(0.05), _area(0.04)
    at_half = simulate(TABLE3, sync_test(bore2=0.04))
    t_end = at_half.t[-1]
    hand = QS / 2 * t_end * (1 / a1 - 1 / a2)  # -0.168 m at 1.17 s
    # 10 %: the valve is also 11 mm behind the perfect split, as in the equal-bore case
    # (lag and compressibility, test above)
    assert at_half.metrics["sync_error_end"] == pytest.approx(hand, rel=0.1)
    matched = sync_test(bore2=0.04, match_areas=True)
    res = simulate(TABLE3, matched)
    # Eq. 6 inverted by hand: phi/phi0 = 1 / (1 + (A1/A2)^2) = 1 / (1 + 1.5625^2)
    assert res.scenario.phi_frac == pytest.approx(1 / (1 + (a1 / a2) ** 2), rel=1e-12)
    assert res.metrics["sync_error_end"] / at_half.metrics["sync_error_end"] == \
        pytest.approx(0.177, abs=0.03)  # measured: -27.5 mm against -155 mm
    # the residual is the valve's ratio off Eq. 6 at phi 0.29 (the grooves' entrance
    # loss pulls it toward 50:50, 1.46 instead of 1.5625); the ideal valve is 6 mm
    ideal = simulate(TABLE3, matched, effects=Effects.ideal())
    assert abs(ideal.metrics["sync_error_end"]) < 0.05 * abs(at_half.metrics["sync_error_end"])
    assert res.initial["flow_ratio"] == pytest.approx(1.46, abs=0.01)


def test_static_match_puts_the_valve_on_its_own_ratio():
    """match_by="static" inverts the valve's own friction-free static characteristic
    (deadband.phi_for_ratio) instead of Eq. 6: at the angle found, the static solve
    divides the flows as the piston areas to the root finder's 1e-7 in the angle, and
    the cylinders end within 3 % of the 50:50 error (measured +4.0 mm against -155 mm;
    the Eq. 6 match leaves -27.5 mm)."""
    from flowdivider.deadband import _load_flows, loads_at_pressure, phi_for_ratio

    a1, a2 = _area(0.05), _area(0.04)
    sc = sync_test(bore2=0.04, match_areas=True, match_by="static")
    res = simulate(TABLE3, sc)
    p = m.build_params(TABLE3)
    phi = phi_for_ratio(p, QS, a1 / a2, TABLE3.PL_nom)
    u, y = loads_at_pressure(p, QS, phi, TABLE3.PL_nom)
    q1, q2 = _load_flows(p, y, u)
    assert q1 / q2 == pytest.approx(a1 / a2, rel=1e-5)
    at_half = simulate(TABLE3, sync_test(bore2=0.04))
    eq6 = simulate(TABLE3, sync_test(bore2=0.04, match_areas=True))
    e = res.metrics["sync_error_end"]
    assert abs(e) < 0.03 * abs(at_half.metrics["sync_error_end"])
    assert abs(e) < 0.5 * abs(eq6.metrics["sync_error_end"])


def test_static_match_refuses_a_ratio_out_of_reach():
    from flowdivider.deadband import phi_for_ratio
    from flowdivider.errors import SolverError

    with pytest.raises(SolverError, match="out of reach"):
        phi_for_ratio(m.build_params(TABLE3), QS, 50.0, TABLE3.PL_nom)


@pytest.mark.parametrize("phi_frac", [0.3, 0.7])
def test_conventional_ratio_is_the_fixed_orifice_ratio_whatever_phi_frac(phi_frac):
    # paper Fig. 1: the spool balances P_a1 = P_a2 (equal end areas, no bridge flow at
    # rest), so Q_L1/Q_L2 = A_o1/A_o2 = (1 + 0.05)/(1 - 0.05) for dA_o = 0.1 (leakage
    # off so nothing bypasses the orifices); 1e-5: the smoothed spool stops' tail, 0.015
    # N at 0.9 mm from a stop, leaves 28 Pa between P_a1 and P_a2 (2e-6 of the ratio)
    d = TABLE3.with_values(dA_o=0.1)
    sc = sync_test(phi_frac=phi_frac)
    prep = replace(sc, divider="conventional").prepare(d, Effects.ideal())
    y = initial_state(prep, compiled=False)
    ratio = y[m.S_YD1] / y[m.S_YD2]  # equal areas: the speed ratio is the flow ratio
    assert ratio == pytest.approx(1.05 / 0.95, rel=1e-5)
    # the valve itself follows phi_frac (Eq. 6: K sqrt(1/f - 1), 2 % at the bypass)
    y = initial_state(sc.prepare(d, Effects.ideal()), compiled=False)
    assert y[m.S_YD1] / y[m.S_YD2] == pytest.approx(
        1.05 / 0.95 * math.sqrt(1 / phi_frac - 1), rel=0.02)


def test_backends_and_tolerances_agree_on_the_end_error():
    # 1 um on a 10 mm error: the integrators' error on 0.46 m travels at rtol 1e-6
    # (atol 1e-7 m); measured 1e-12 m between the backends and a 1e-8 rtol
    sc = sync_test()
    fast = simulate(TABLE3, sc, backend="fast").metrics["sync_error_end"]
    ref = simulate(TABLE3, sc, backend="scipy").metrics["sync_error_end"]
    tight = simulate(TABLE3, sc, backend="fast", rtol=1e-8).metrics["sync_error_end"]
    assert fast == pytest.approx(ref, abs=1e-6)
    assert fast == pytest.approx(tight, abs=1e-6)


# --------------------------------------------------------------------- metric helpers
def test_sync_metrics_of_a_known_record():
    t = np.linspace(0.0, 2.0, 201)
    y1 = 0.25 * t
    y2 = 0.25 * t - 0.01 * np.sin(np.pi * t / 2.0)  # e = 0.01 sin(pi t / 2): peak at 1 s
    sm = sync_metrics(t, y1, y2)
    assert sm.sync_error_max == pytest.approx(0.01, rel=1e-12)
    assert sm.time_of_max == pytest.approx(1.0, abs=1e-12)
    assert sm.sync_error_end == pytest.approx(0.0, abs=1e-15)
    assert (sm.y1, sm.y2) == (y1[-1], y2[-1])
    with pytest.raises(ParameterError, match="same"):
        sync_metrics(t, y1, y2[:-1])


def test_analytic_travel_is_the_swept_volume_over_the_area():
    t = np.linspace(0.0, 1.0, 11)
    qs = 1e-3 + 1e-3 * t  # a ramp: the trapezoid rule is exact, Q_s t + 0.5e-3 t^2
    y1, y2 = analytic_travel(t, qs, (0.6, 0.4), (2e-3, 1e-3), limits=(-0.01, 0.5))
    vol = 1e-3 * t + 0.5e-3 * t ** 2
    assert y1 == pytest.approx(0.6 * vol / 2e-3, rel=1e-12)
    assert y2 == pytest.approx(np.minimum(0.4 * vol / 1e-3, 0.5), rel=1e-12)  # at its stop


def test_compare_dividers_needs_cylinders():
    with pytest.raises(ParameterError, match="no load cylinders"):
        compare_dividers(TABLE3, "standard")


# --------------------------------------------------------------------- command line
def test_cli_json_has_the_sync_keys_and_the_comparison(capsys):
    assert main(["simulate", "--scenario", "sync", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("sync_error_max", "sync_error_end", "ess_percent", "ecudy", "settling_time"):
        assert isinstance(d["metrics"][k], float), k
    assert isinstance(d["final"]["y1"], float) and isinstance(d["final"]["y2"], float)
    assert list(d["sync"]) == list(DIVIDER_ROWS)
    assert d["sync"]["variable"]["sync_error_end"] == d["metrics"]["sync_error_end"]
    # the valve's 9.9 mm, the conventional's 9.4 mm (test above)
    assert d["metrics"]["sync_error_end"] == pytest.approx(9.93e-3, rel=0.01)
    assert d["scenario_options"]["cylinders"]["bore1"] == 0.05


def test_cli_units_match_areas_text_and_figure(tmp_path, capsys):
    out = tmp_path / "sync"
    argv = ["simulate", "--scenario", "sync", "--bore2", "40mm", "--match-areas",
            "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "conventional divider (Fig. 1)" in text and "perfect divider (Eq. 6)" in text
    assert "matched to the areas" in text
    m_json = json.loads((out / "metrics.json").read_text())
    assert m_json["scenario_options"]["cylinders"]["bore2"] == pytest.approx(0.04)
    assert m_json["scenario_options"]["phi_frac"] == pytest.approx(
        1 / (1 + (0.05 / 0.04) ** 4), rel=1e-12)
    assert (out / "sync.png").stat().st_size > 10_000


@pytest.mark.parametrize(("argv", "needle"), [
    (("--match-areas",), "--scenario sync"),
    (("--bore1", "50mm"), "--scenario sync"),
    (("--scenario", "sync", "--match-areas", "--phi-frac", "0.3"), "match_areas"),
    (("--scenario", "sync", "--bore1", "13kg"), "--bore1"),
    (("--scenario", "sync", "--bore2", "20mm"), "rod"),
    (("--scenario", "sync", "--t-end", "0.1"), "t_end"),
    (("--scenario", "sync", "--match-by", "static"), "--match-areas"),
    (("--scenario", "sync", "--match-areas", "--match-by", "guess"), "--match-by"),
])
def test_cli_bad_options_exit_2_with_one_error_line(capsys, argv, needle):
    code = main(["simulate", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], err
    assert "Traceback" not in err


def test_circuit_is_reachable_by_name_with_its_options():
    sc = get_scenario("sync", bore1=0.063, PL1_frac=0.5)
    assert isinstance(sc.cylinders, CylinderCircuit)
    assert (sc.cylinders.bore1, sc.cylinders.PL1_frac) == (0.063, 0.5)


def test_the_end_of_the_stroke_is_when_a_cylinder_reaches_its_stop():
    """A flow source has no relief valve: once one piston is at its stop the other
    takes the whole flow and catches up, so the error at the end of the stroke is taken
    when the first piston reaches it (hand-made travels: cylinder 2 at 0.49 m at
    t = 0.6 s, then cylinder 1 catching up)."""
    from flowdivider.analysis.sync import sync_metrics

    t = np.linspace(0.0, 1.0, 11)
    y2 = np.minimum(0.49, 0.49 / 0.6 * t)
    y1 = np.where(t <= 0.6, 0.6 * y2, 0.6 * 0.49 + (t - 0.6))
    sm = sync_metrics(t, y1, y2, end=0.49)
    assert sm.at_stop and sm.time_of_end == pytest.approx(0.6)
    assert sm.sync_error_end == pytest.approx(-0.4 * 0.49)
    assert sm.y2 == pytest.approx(0.49)
    free = sync_metrics(t, y1, y2)  # no stop given: the record's end
    assert not free.at_stop and free.time_of_end == 1.0


def test_the_conventional_divider_of_unequal_bores_is_judged_at_its_stop():
    """At 50:50 the conventional divider drives the 40 mm cylinder to its stop before the
    record ends (the variable valve's matched angle sets the record): its end error is
    taken there, the largest error (167 mm), not after the other cylinder caught up."""
    from flowdivider.analysis.sync import compare_dividers

    cmp = compare_dividers(TABLE3, sync_test(bore2=0.04, match_areas=True))
    conv = cmp.rows["conventional"]
    assert conv.at_stop and conv.time_of_end < cmp.series["conventional"][0][-1]
    assert conv.sync_error_end == pytest.approx(-conv.sync_error_max, rel=1e-6)
    assert not cmp.rows["variable"].at_stop
