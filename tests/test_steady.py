"""Steady state: the paper's ideal model (Eqs. 1-6) and the full static network solve."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import flowdivider as fd
from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.model import Effects
from flowdivider.sizing import size_design
from flowdivider.steady import (
    conventional_flow_ratio,
    desired_flows,
    ideal_branch_pressures,
    ideal_flow_ratio,
    ideal_phi_frac,
    solve_steady,
    static_equilibrium,
)

# ------------------------------------------------------------------ Eq. 6, hand values
# Q_L1/Q_L2 = K sqrt(phi0/phi - 1), worked by hand:
#   f = 1/2: sqrt(1) = 1;  f = 1/5: sqrt(4) = 2;  f = 4/5: sqrt(1/4) = 1/2;
#   f = 1/10: sqrt(9) = 3; f = 9/10: 1/3;  f = 1/3: sqrt(2) = 1.414214;
#   f = 1/4: sqrt(3) = 1.732051; f = 0.05: sqrt(19) = 4.358899
HAND = [
    (0.5, 1.0, 1.0), (0.2, 1.0, 2.0), (0.8, 1.0, 0.5), (0.1, 1.0, 3.0), (0.9, 1.0, 1 / 3),
    (1 / 3, 1.0, 1.414214), (0.25, 1.0, 1.732051), (0.05, 1.0, 4.358899),
    (0.2, 2.0, 4.0), (0.1, 0.5, 1.5), (0.5, 1.3, 1.3), (0.8, 0.8, 0.4), (0.25, 0.5, 0.866025),
]


@pytest.mark.parametrize("phi_frac, k, expected", HAND)
def test_eq6_hand_values(phi_frac, k, expected):
    assert ideal_flow_ratio(phi_frac, k) == pytest.approx(expected, rel=1e-6)
    assert fd.ideal_flow_ratio(phi_frac, cda_ratio=k) == pytest.approx(expected, rel=1e-6)


def test_eq6_end_points_and_arrays():
    assert math.isinf(ideal_flow_ratio(0.0))  # all the flow to branch 1
    assert ideal_flow_ratio(1.0) == 0.0  # all to branch 2
    f = np.array([0.2, 0.5, 0.8])
    np.testing.assert_allclose(ideal_flow_ratio(f), [2.0, 1.0, 0.5], rtol=1e-12)


@pytest.mark.parametrize("phi_frac, k", [(0.15, 1.0), (0.5, 1.0), (0.7, 1.0), (0.3, 1.7),
                                         (0.6, 0.6)])
def test_eq6_follows_from_eqs_1_to_5(phi_frac, k):
    # Independent of the closed form: fix P_s and P_a1, compute P_b1 (Eq. 3), find the
    # P_a2 at which P_b2 (Eq. 4) equals P_b1 (Eq. 5) by root finding, then take the
    # ratio of the orifice flows of Eqs. 1-2.  Cd1 A_o1 = k, Cd2 A_o2 = 1, rho = 870.
    Ps, Pa1, rho = 18e6, 11e6, 870.0
    Pb1 = Ps - phi_frac * (Ps - Pa1)  # Eq. 3

    def gap(Pa2):
        Pb2 = Pa2 - phi_frac * (Pa2 - Ps)  # Eq. 4
        return Pb2 - Pb1  # Eq. 5

    Pa2 = brentq(gap, 0.0, Ps, xtol=1e-6)
    Q1 = k * math.sqrt(2 / rho * (Ps - Pa1))  # Eq. 1
    Q2 = 1.0 * math.sqrt(2 / rho * (Ps - Pa2))  # Eq. 2
    assert Q1 / Q2 == pytest.approx(ideal_flow_ratio(phi_frac, k), rel=1e-9)


# ------------------------------------------------------------------ inverse, desired flows
@pytest.mark.parametrize("ratio, k, expected", [(1.0, 1.0, 0.5), (2.0, 1.0, 0.2),
                                                (0.5, 1.0, 0.8), (4.0, 2.0, 0.2)])
def test_inverse_hand_values(ratio, k, expected):
    # phi/phi0 = 1 / (1 + (R/K)^2): R = 2, K = 1 -> 1/5
    assert ideal_phi_frac(ratio, k) == pytest.approx(expected, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1e-3, max_value=1 - 1e-3), st.floats(min_value=0.1, max_value=10.0))
def test_inverse_round_trip(phi_frac, k):
    r = ideal_flow_ratio(phi_frac, k)
    assert ideal_phi_frac(r, k) == pytest.approx(phi_frac, rel=1e-9)
    assert ideal_flow_ratio(ideal_phi_frac(r, k), k) == pytest.approx(r, rel=1e-9)


def test_desired_flows():
    # Q_L1d = Q_s k/(1+k), Q_L2d = Q_s/(1+k): k = 2 -> 2/3 and 1/3 of 1e-3 m^3/s
    q1, q2 = desired_flows(1e-3, 0.2)
    assert (q1, q2) == pytest.approx((2e-3 / 3, 1e-3 / 3), rel=1e-12)
    assert desired_flows(1e-3, flow_ratio=3.0) == pytest.approx((0.75e-3, 0.25e-3), rel=1e-12)
    assert desired_flows(1e-3, 0.0) == (1e-3, 0.0)
    assert desired_flows(1e-3, 1.0) == pytest.approx((0.0, 1e-3))
    q1a, q2a = desired_flows(np.array([1e-3, 2e-3]), 0.5)
    np.testing.assert_allclose(q1a + q2a, [1e-3, 2e-3])


def test_ideal_branch_pressures_satisfy_eq5():
    # Eqs. 3-5 give f (Ps - Pa1) = (1 - f)(Ps - Pa2) at equilibrium.
    f = 0.3
    dp1, dp2 = ideal_branch_pressures(1e-3, f, 0.61 * 6.3e-6, 0.61 * 6.3e-6, 870.0)
    assert f * dp1 == pytest.approx((1 - f) * dp2, rel=1e-12)


# ------------------------------------------------------------------ conventional divider
@pytest.mark.parametrize("k", [0.5, 1.0, 2.0])
def test_conventional_divider_is_the_centred_special_case(k):
    # Fig. 1: with P_a1 = P_a2 the ratio is Cd1 A_o1/(Cd2 A_o2) (Eqs. 1-2);
    # Eq. 6 reduces to it at phi = phi0/2, where both bridges tap the same fraction.
    assert conventional_flow_ratio(k) == pytest.approx(k, rel=1e-12)
    assert ideal_flow_ratio(0.5, k) == pytest.approx(k, rel=1e-12)
    dp1, dp2 = ideal_branch_pressures(1e-3, 0.5, 2e-6 * k, 2e-6, 870.0)
    assert dp1 == pytest.approx(dp2, rel=1e-12)  # P_a1 = P_a2


# ------------------------------------------------------------------ symmetry, monotonicity
@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1e-4, max_value=1 - 1e-4), st.floats(min_value=0.05, max_value=20.0))
def test_swapping_branches_mirrors_the_ratio(phi_frac, k):
    # Relabelling branch 1 <-> 2 turns Q_L1/Q_L2 into its inverse, the tap fraction into
    # 1 - f (each bridge taps from the other end) and K into 1/K.
    assert ideal_flow_ratio(phi_frac, k) * ideal_flow_ratio(1 - phi_frac, 1 / k) == (
        pytest.approx(1.0, rel=1e-9))


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0.0, max_value=1.0, allow_subnormal=False),
       st.floats(min_value=1e-6, max_value=1.0),
       st.floats(min_value=0.05, max_value=20.0))
def test_ratio_falls_as_phi_frac_rises(f, df, k):
    g = min(f + df, 1.0)
    if g > f:
        assert ideal_flow_ratio(g, k) < ideal_flow_ratio(f, k)


# ------------------------------------------------------------------ refused inputs
@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan, math.inf])
def test_phi_frac_outside_0_1_refused(bad):
    with pytest.raises(ParameterError, match="phi_frac"):
        ideal_flow_ratio(bad)
    with pytest.raises(ParameterError, match="phi_frac"):
        desired_flows(1e-3, bad)


def test_phi_frac_array_with_bad_value_refused():
    with pytest.raises(ParameterError, match="phi_frac = 1.2"):
        ideal_flow_ratio(np.array([0.2, 1.2]))


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_ratios_refused(bad):
    with pytest.raises(ParameterError, match="flow_ratio"):
        ideal_phi_frac(bad)
    with pytest.raises(ParameterError, match="cda_ratio"):
        ideal_flow_ratio(0.5, bad)
    with pytest.raises(ParameterError, match="cda_ratio"):
        ideal_phi_frac(1.0, bad)
    with pytest.raises(ParameterError, match="flow_ratio"):
        desired_flows(1e-3, flow_ratio=bad)


@pytest.mark.parametrize("kwargs, name", [({"phi_frac": 0.0}, "phi_frac"),
                                          ({"phi_frac": 1.0}, "phi_frac"),
                                          ({"phi_frac": 1.5}, "phi_frac"),
                                          ({"Qs": -1e-3}, "Qs"), ({"A_L1": 0.0}, "A_L1"),
                                          ({"friction_offset": math.nan}, "friction_offset")])
def test_static_solve_refuses_bad_inputs(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        solve_steady(**kwargs)


# ------------------------------------------------------------------ static solve, ideal limit
# In the ideal limit (Effects.ideal(): no flow forces, friction or leakage) the solved
# load flows differ from Eq. 6 by about 1 % at phi_frac = 0.2 (model.md says so too).
# The whole difference is the bridge bypass: Eq. 6 is the ratio of the fixed-orifice
# flows Q_s1/Q_s2 (Eqs. 1-2; the paper assumes "small pilot flows"), while in the network
# each load also receives its bridge's flow, Q_Li = Q_oi + Q_ba,i, and the two bridges
# carry unequal flows when phi != phi0/2.  The comparison is therefore corrected with the
# solved bridge flows: (Q_L1 - Q_ba1)/(Q_L2 - Q_ba2) must equal Eq. 6 within 0.1 %.
#
# A second, smaller difference comes from the bridges' end resistances R_min (assumed
# 1e-3 R_g, which keep the bridge finite at phi = 0 and phi0): they move the tap to the
# effective fraction g = (f R_g + R_min)/(R_g + 2 R_min), 0.19 % off in ratio at f = 0.2
# and 0.44 % at f = 0.1.  So the Eq. 6 limit is tested with R_min_frac = 0 (the paper's
# ideal bridge), and the default design against Eq. 6 evaluated at g.
PHI_FRACS = (0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9)


@pytest.fixture(scope="module")
def ideal_bridge_design() -> ValveDesign:
    return ValveDesign().with_values(R_min_frac=0.0)


def _bypass_corrected_ratio(s) -> float:
    fl = s.flows
    return (s.QL1 - fl["Q_ba1"]) / (s.QL2 - fl["Q_ba2"])


@pytest.mark.parametrize("phi_frac", PHI_FRACS)
def test_static_ideal_limit_reproduces_eq6(ideal_bridge_design, phi_frac):
    s = solve_steady(ideal_bridge_design, phi_frac=phi_frac, effects=Effects.ideal())
    eq6 = ideal_flow_ratio(phi_frac)
    assert _bypass_corrected_ratio(s) == pytest.approx(eq6, rel=1e-3)
    assert s.flows["Q_o1"] / s.flows["Q_o2"] == pytest.approx(eq6, rel=1e-3)
    # the uncorrected deviation is the bypass: at most ~2 % here, zero when centred
    assert s.flow_ratio == pytest.approx(eq6, rel=0.02)
    # Eq. 5 holds: Pb1 = Pb2 up to the end-stop smoothing tail (< 0.1 N / A_e ~ 200 Pa)
    assert abs(s.Pb1 - s.Pb2) < 200.0


def test_static_ideal_limit_centred_is_exact():
    s = solve_steady(phi_frac=0.5, effects=Effects.ideal())
    assert s.flow_ratio == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("phi_frac", (0.2, 0.5, 0.8))
def test_static_ideal_limit_independent_of_load_pressures(ideal_bridge_design, phi_frac):
    # Eq. 6 does not depend on the loads: the stepped branch of the standard test
    # (15 MPa) gives the same corrected ratio.
    s = size_design(ideal_bridge_design)
    st_ = solve_steady(ideal_bridge_design, phi_frac=phi_frac, A_L1=s.A_L_step,
                       effects=Effects.ideal())
    assert abs(st_.PL1 - st_.PL2) > 4e6  # loads far apart (5 MPa apart when centred)
    assert _bypass_corrected_ratio(st_) == pytest.approx(ideal_flow_ratio(phi_frac), rel=1e-3)


@pytest.mark.parametrize("phi_frac", (0.1, 0.2, 0.8))
def test_static_ideal_default_design_taps_the_effective_fraction(phi_frac):
    d = ValveDesign()
    s = solve_steady(d, phi_frac=phi_frac, effects=Effects.ideal())
    eq6 = ideal_flow_ratio(phi_frac)
    g = (phi_frac + d.R_min_frac) / (1 + 2 * d.R_min_frac)
    assert _bypass_corrected_ratio(s) == pytest.approx(ideal_flow_ratio(g), rel=1e-3)
    # the end resistances alone shift the ratio by more than the 0.1 % tolerance here
    assert abs(_bypass_corrected_ratio(s) / eq6 - 1) > 1e-3


# ------------------------------------------------------------------ static solve, general
@pytest.mark.parametrize("phi_frac, step, effects", [
    (0.5, False, None), (0.2, False, None), (0.5, True, None), (0.7, True, None),
    (0.3, True, Effects.ideal()),
])
def test_mass_conservation_at_static_solution(phi_frac, step, effects):
    # At equilibrium every chamber's net inflow is zero, so QL1 + QL2 = Qs (the leakage
    # paths end inside the valve; there is no external drain in the model).  The solver
    # stops at a scaled residual of 1e-9 of Qs.
    d = ValveDesign()
    a1 = size_design(d).A_L_step if step else None
    s = solve_steady(d, phi_frac=phi_frac, A_L1=a1, effects=effects)
    assert s.QL1 + s.QL2 == pytest.approx(s.Qs, rel=1e-8)
    assert s.QL1 > 0 and s.QL2 > 0


def test_force_balance_and_friction_offset():
    # In the non-ideal case A_e1 P_b1 - A_e2 P_b2 = -(F_flow + F_stop + friction_offset)
    # (F_hyd; with the shaft through both ends A_e1 = A_e2 = pi r^2 - pi d_shaft^2/4):
    # the pressure difference that holds the spool is the source of steady-state error.
    # 8 N is the whole breakaway level of the LuGre friction, F_s + 2 F_seal = 4 + 2 x 2.
    s0 = solve_steady(phi_frac=0.5, A_L1=size_design(ValveDesign()).A_L_step)
    s1 = solve_steady(phi_frac=0.5, A_L1=size_design(ValveDesign()).A_L_step,
                      friction_offset=8.0)
    for s, off in ((s0, 0.0), (s1, 8.0)):
        fl = s.flows
        assert fl["F_hyd"] + fl["F_flow"] + fl["F_stop"] + off == pytest.approx(0.0, abs=1e-3)
    assert s1.ess_percent != pytest.approx(s0.ess_percent, rel=1e-3)

    # the stuck spool's bristles hold the offset: sigma0 z = -friction_offset (LuGre at
    # rest, dz/dt = v = 0, force sigma0 z), 8 N / 4e6 N/m = 2 um
    assert s1.y[m.S_Z] == pytest.approx(-8.0 / 4e6, rel=1e-12)
    assert s0.y[m.S_Z] == 0.0


def test_static_solve_from_a_centred_guess():
    # a guess with x = 0 exactly (the friction-free state at 50:50) must still move x:
    # the static solve's Jacobian takes absolute steps on its scaled unknowns (MINPACK's
    # relative steps vanish at 0); at a fifth of the nominal flow the force curve is flat
    # (~600 N/m) and the held 2 N needs x ~ 0.3 mm
    d = ValveDesign()
    p = m.build_params(d)
    q = 0.5e-3
    a = q / 2 / (d.Cd * math.sqrt(2 * 5e6 / d.rho))
    u = np.array([q, 0.5, a, a, 0.0, 0.0])
    y0 = static_equilibrium(p, u)
    assert abs(y0[m.S_X]) < 1e-12
    y1 = static_equilibrium(p, u, friction_offset=8.0, guess=y0)
    out = m.outputs(y1, p, u)
    assert out[m.O_FHYD] + out[m.O_FFLOW] + out[m.O_FSTOP] == pytest.approx(-8.0, abs=1e-6)
    assert y1[m.S_X] > 1e-5


def test_static_solve_with_the_spool_held_in_place():
    # x_fixed replaces the force balance by x = x_fixed; the seven continuity equations
    # still hold (mass conservation Q_L1 + Q_L2 = Q_s)
    d = ValveDesign()
    s = size_design(d)
    p = m.build_params(d)
    u = np.array([d.Qs_nom, 0.5, s.A_L, s.A_L, 0.0, 0.0])
    y = static_equilibrium(p, u, x_fixed=1e-4)
    assert y[m.S_X] == pytest.approx(1e-4, rel=1e-9)
    out = m.outputs(y, p, u)
    assert out[m.O_QL1] + out[m.O_QL2] == pytest.approx(d.Qs_nom, rel=1e-8)
    assert out[m.O_QL1] > out[m.O_QL2]  # x > 0 opens variable orifice 1


@given(st.floats(0.0, 1.0), st.floats(0.1, 10.0))
def test_eq6_of_one_angle_is_the_array_formula(f, k):
    """``ideal_flow_ratio`` of a float takes a scalar path (the optimiser's stability
    objective calls it per design): the same number as the array formula, the ends
    included (inf at 0, 0 at 1)."""
    from flowdivider.steady import ideal_flow_ratio

    assert ideal_flow_ratio(f, k) == ideal_flow_ratio(np.array([f]), k)[0]
