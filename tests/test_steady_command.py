"""``flowdivider steady`` and :func:`flowdivider.deadband.steady_state`: the static steady
state at an operating point, its friction dead band and the bridge flow regime."""

from __future__ import annotations

import json

import pytest

from flowdivider.cli.main import main
from flowdivider.deadband import steady_state
from flowdivider.design import ValveDesign
from flowdivider.fluid import DEFAULT_OIL
from flowdivider.model import Effects

INTERFACE_KEYS = ("ess_percent", "stick_band_percent", "QL1", "QL2", "PL1", "PL2", "Ps", "x")


def _run(capsys, *argv):
    status = main(["steady", *argv])
    cap = capsys.readouterr()
    return status, cap.out, cap.err


def test_json_has_the_interface_keys(capsys):
    status, out, err = _run(capsys, "--json")
    assert status == 0 and err == ""
    r = json.loads(out)
    for k in INTERFACE_KEYS:
        assert k in r
    assert len(r["stick_band_percent"]) == 2
    # both loads at the 10 MPa they are sized for (the orifice law's 1 kPa regularisation
    # adds 0.05 Pa: Q = CdA sqrt(2 dp/rho) (1 + ...) below p_cr only), mass conserved
    assert r["PL1"] == pytest.approx(10e6, rel=1e-8) and r["PL2"] == pytest.approx(10e6,
                                                                                 rel=1e-8)
    assert r["QL1"] + r["QL2"] == pytest.approx(1e-3, rel=1e-8)
    # 50:50 on a mirror-symmetric valve: Eq. 6 gives 1, the model too
    assert r["ess_percent"] == pytest.approx(0.0, abs=1e-9)
    assert r["bridge_regime"]["laminar"] is True and r["bridge_regime"]["warning"] is None


def test_text_output(capsys):
    status, out, _ = _run(capsys)
    assert status == 0
    for s in ("%E_ss (Eq. 8)", "stick band", "L/min", "MPa", "um", "laminar"):
        assert s in out
    assert "WARNING" not in out


def test_hot_oil_leaves_the_laminar_regime_and_warns(capsys):
    # Re = rho (Q/A) D_h / mu.  From 40 to 80 degC the oil's mu falls by the factor
    # mu40/mu80 (3.9, Walther line of fluid.HydraulicOil) at the same geometry; the
    # bridge flow Q_sb rises too (its laminar resistance falls with mu), so Re rises by
    # more than mu40/mu80: measured 297 -> 2743.  Above Re ~ 2000 (White sec. 6-1) the
    # laminar groove law no longer holds: JSON field and a stderr warning line.
    mu_ratio = DEFAULT_OIL.dynamic_viscosity(40.0) / DEFAULT_OIL.dynamic_viscosity(80.0)
    assert mu_ratio > 3.0
    _, out40, err40 = _run(capsys, "--json")
    status, out80, err80 = _run(capsys, "--json", "--temperature", "80")
    assert status == 0
    b40 = json.loads(out40)["bridge_regime"]
    b80 = json.loads(out80)["bridge_regime"]
    assert min(b80["reynolds"]) > mu_ratio * max(b40["reynolds"])
    assert b40["laminar"] and not b80["laminar"]
    assert b80["warning"] and "not laminar" in b80["warning"]
    assert err40 == "" and err80.startswith("warning:") and len(err80.splitlines()) == 1
    status, text, _ = _run(capsys, "--temperature", "80")
    assert status == 0 and "WARNING:" in text and "NOT LAMINAR" in text


def test_temperature_never_resizes_the_valve():
    # the fixed orifices and grooves are sized at the rated 40 degC: the run's
    # temperature only changes the oil (interface.md); so the flows still split 50:50
    # with both loads at 10 MPa, whatever the temperature
    for t in (0.0, 80.0):
        r = steady_state(temperature=t)
        assert r.steady.PL1 == pytest.approx(10e6, rel=1e-8)
        assert r.ess_percent == pytest.approx(0.0, abs=1e-9)
        assert r.temperature == t


def test_off_centre_loads_are_sized_at_the_ratio():
    # issue 10 point 6 for the static solve: at phi_frac 0.3 both loads at PL
    r = steady_state(phi_frac=0.3, PL=8e6)
    assert r.steady.PL1 == pytest.approx(8e6, rel=1e-8)
    assert r.steady.PL2 == pytest.approx(8e6, rel=1e-8)
    assert r.A_L[0] > r.A_L[1]  # branch 1 gets the larger share (Eq. 6: 1.53)
    lo, hi = r.stick_band_percent
    assert lo < r.error_percent < hi
    assert r.ess_percent == pytest.approx(abs(r.error_percent), rel=1e-12)  # Eq. 8 = |e|


def test_band_mirrors_with_the_ratio():
    # relabelling the branches maps phi_frac -> 1 - phi_frac and the signed error e -> -e
    # (shaft through both ends: the valve is mirror symmetric)
    a, b = steady_state(phi_frac=0.3), steady_state(phi_frac=0.7)
    assert b.error_percent == pytest.approx(-a.error_percent, rel=1e-6)
    assert b.stick_band_percent == pytest.approx((-a.stick_band_percent[1],
                                                  -a.stick_band_percent[0]), rel=1e-6)


def test_no_friction_collapses_the_band():
    r = steady_state(effects=Effects.ideal())
    assert r.band_force == 0.0
    assert r.stick_band_percent[0] == pytest.approx(r.stick_band_percent[1], abs=1e-12)


def test_band_widens_as_the_flow_falls():
    # the bridge's restoring force grows with the orifice drops (~Q_s^2) while friction
    # stays 8 N: at a fifth of the nominal flow the band reaches far along the stroke
    # (measured x edge 0.92 mm; found by bracketing when the direct solve fails)
    wide, nominal = steady_state(qs=0.2e-3), steady_state()
    assert wide.stick_band_percent[1] > 10 * nominal.stick_band_percent[1]
    assert 0.0 < wide.stick_band_x[1] <= ValveDesign().x_stop
    for e in wide.edges:
        fl = e.flows
        assert fl["F_hyd"] + fl["F_flow"] + fl["F_stop"] == pytest.approx(
            -e.friction_offset, abs=1e-4)


def test_one_sided_shaft_biases_the_spool():
    # a shaft through the b1 end only takes pi (6 mm)^2/4 = 28.3 mm^2 off that end: at
    # P_b ~ 14 MPa an unbalance of ~400 N, which the spool balances by moving off centre
    r = steady_state(ValveDesign().with_values(shaft_ends=1.0))
    assert r.ess_percent > 1.0
    assert r.band_force == pytest.approx(4.0 + 2.0)  # one gland


@pytest.mark.parametrize("argv, name", [
    (["--phi-frac", "1.2"], "phi_frac"), (["--phi-frac", "0"], "phi_frac"),
    (["--temperature", "200"], "temperature"), (["--qs", "-1"], "--qs"),
    (["--load-pressure", "0"], "--load-pressure"), (["--set", "nope=1"], "nope"),
])
def test_bad_input_exit_2_one_error_line(capsys, argv, name):
    status, out, err = _run(capsys, *argv)
    assert status == 2 and out == ""
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1
    assert name in err
