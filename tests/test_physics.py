"""Physics primitives against independently computed values.

Every expected value below is computed in the test from a textbook formula written
out again (or by numerical quadrature of the underlying geometry/flow), never by
calling the function under test a second time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from flowdivider.physics import (
    annular_leakage_conductance,
    flow_force,
    groove_conductance,
    groove_reynolds,
    notch_area,
    notch_area_fraction,
    notch_opening_fraction,
    orifice_flow,
    resistive_flow,
    smooth_abs,
    smooth_ramp,
    smooth_step,
    stop_force,
    stribeck_level,
)

RHO = 870.0  # kg/m^3
CD = 0.61
P_CR = 1.0e3  # Pa


# ----------------------------------------------------------------------------- orifice
def test_orifice_far_from_zero_is_turbulent_orifice_equation():
    # Hand calculation, paper Eq. 1 / Merritt 1967 Ch. 3: Q = Cd A sqrt(2 dp / rho).
    # A = 6.346e-6 m^2, dp = 7.008 MPa (the Table 3 fixed orifice):
    # sqrt(2 * 7.008e6 / 870) = 126.92 m/s; Q = 0.61 * 6.346e-6 * 126.92 = 4.913e-4 m^3/s.
    A, dp = 6.346e-6, 7.008e6
    q = orifice_flow(CD * A, dp, RHO, P_CR)
    assert q == pytest.approx(4.913e-4, rel=1e-3)  # 4 digits of the hand value
    # The regularisation changes the result by the factor (1 + (p_cr/dp)^2)^(-1/4),
    # here 1 - 5.1e-9: far from zero the law is the turbulent one.
    exact = CD * A * math.sqrt(2.0 * dp / RHO)
    assert q == pytest.approx(exact, rel=1e-8)


def test_orifice_at_moderate_drop_matches_regularisation_factor():
    # At dp = 10 p_cr the regularised law is the turbulent one times (1 + 0.01)^(-1/4)
    # = 0.997516 (hand value): the transition is confined to a few kPa.
    dp = 10 * P_CR
    q = orifice_flow(1e-6, dp, RHO, P_CR)
    assert q / (1e-6 * math.sqrt(2 * dp / RHO)) == pytest.approx(0.997516, rel=1e-6)


def test_orifice_linear_near_zero():
    # For |dp| << p_cr: Q ~ Cd A sqrt(2/rho) dp / sqrt(p_cr) (a finite slope, C^1 at 0).
    cda = 1e-6
    slope = cda * math.sqrt(2.0 / RHO) / math.sqrt(P_CR)
    assert orifice_flow(cda, 1.0, RHO, P_CR) == pytest.approx(slope * 1.0, rel=1e-6)
    assert orifice_flow(cda, 0.0, RHO, P_CR) == 0.0


def test_orifice_vectorised():
    dp = np.array([-1e6, 0.0, 1e6])
    q = orifice_flow(1e-6, dp, RHO, P_CR)
    assert q.shape == (3,)
    assert q[0] == -q[2] and q[1] == 0.0


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-5e7, max_value=5e7, allow_nan=False),
       st.floats(min_value=1e-9, max_value=1e-4))
def test_orifice_law_is_odd(dp, cda):
    assert orifice_flow(cda, -dp, RHO, P_CR) == -orifice_flow(cda, dp, RHO, P_CR)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-5e7, max_value=5e7, allow_nan=False),
       st.floats(min_value=1e-3, max_value=1e6))
def test_orifice_law_is_increasing(dp, step):
    cda = 1e-6
    assert orifice_flow(cda, dp + step, RHO, P_CR) > orifice_flow(cda, dp, RHO, P_CR)


# ----------------------------------------------------------------------------- notches
def _segment_area_quadrature(h: float, R: float) -> float:
    """Area of a circular segment of height h: integral of the chord 2 sqrt(R^2 - y^2)."""
    val, _ = quad(lambda y: 2.0 * math.sqrt(max(R * R - y * y, 0.0)), R - h, R)
    return val


@pytest.mark.parametrize("F", [0.05, 0.2, 0.421, 0.5, 0.8, 1.0])
def test_notch_area_fraction_equals_circular_segment_quadrature(F):
    # The semicircular notch uncovered to depth h = F R is a circular segment of height
    # h; its area by quadrature over the chord width, normalised by the half disc.
    R = 1.0
    expected = _segment_area_quadrature(F * R, R) / (math.pi * R * R / 2.0)
    assert notch_area_fraction(F) == pytest.approx(expected, rel=1e-9)


def test_notch_area_hand_values():
    # Half-height segment: R^2 (pi/3 - sqrt(3)/4) = 0.614185 R^2; over pi R^2/2 -> 0.391002.
    assert notch_area_fraction(0.5) == pytest.approx(0.391002, rel=1e-5)
    assert notch_area_fraction(0.0) == 0.0
    assert notch_area_fraction(1.0) == pytest.approx(1.0, rel=1e-12)
    # clipping: closed below 0, saturated above 1
    assert notch_area_fraction(-0.3) == 0.0
    assert notch_area_fraction(1.7) == pytest.approx(1.0, rel=1e-12)
    # n notches of radius 3 mm fully open: 4 * pi * 9e-6 / 2 = 5.6549e-5 m^2 (+ A_leak)
    assert notch_area(3e-3, 3e-3, 4, 1e-9) == pytest.approx(5.6549e-5 + 1e-9, rel=1e-4)
    assert notch_area(-1e-3, 3e-3, 4, 1e-9) == pytest.approx(1e-9, rel=1e-12)


def test_notch_area_near_closed_is_the_series():
    """Just open, the segment area is ``R^2 (2/3) theta^3`` with ``theta^2 ~ 2F``: ``a ~
    (4 sqrt(2)/3) F^1.5 / (pi/2)`` (the circular segment's series; relative rounding
    error ~ eps / F, so 1e-6 holds to F = 1e-8), never negative, and a hair of opening
    (F = 7e-17, below the spacing of doubles under 1) is no more than F = 1e-6."""
    for F in (1e-8, 1e-6, 1e-4):
        series = 4.0 * math.sqrt(2.0) / 3.0 * F**1.5 * (1.0 - 0.15 * F) / (math.pi / 2.0)
        assert notch_area_fraction(F) == pytest.approx(series, rel=1e-6)
    assert 0.0 <= notch_area_fraction(7.225086885039015e-17) < notch_area_fraction(1e-6)


@settings(max_examples=200, deadline=None)
@example(F=7.225086885039015e-17, dF=1e-06)  # rounding near F = 0 (fixed, keep it so)
@given(st.floats(min_value=-0.5, max_value=1.5), st.floats(min_value=1e-6, max_value=1.0))
def test_notch_area_monotone(F, dF):
    # Non-decreasing everywhere, strictly increasing inside (0, 1).
    a0, a1 = notch_area_fraction(F), notch_area_fraction(F + dF)
    assert a1 >= a0
    if 0.0 <= F and F + dF <= 1.0:
        assert a1 > a0


@pytest.mark.parametrize("a", [0.0, 0.1, 0.3063541830440312, 0.5, 0.9, 1.0])
def test_notch_opening_fraction_inverts_area(a):
    # bisection to 80 halvings; near a = 0 the area grows like F^1.5, so the absolute
    # error of the area stays below 1e-8
    assert notch_area_fraction(notch_opening_fraction(a)) == pytest.approx(a, abs=1e-8)


# ----------------------------------------------------------------------------- groove
def _rect_duct_exact_factor(h: float, b: float, terms: int = 200) -> float:
    """Exact series for laminar flow in a b x h rectangle (h <= b), normalised by the
    parallel-plate value b h^3/(12 mu L).

    White, *Viscous Fluid Flow* (3rd ed.), Eq. 3-48; Shah & London (1978) Eq. 7.37:
    Q = b h^3 dp/(12 mu L) [1 - 192 h/(pi^5 b) sum_{i odd} tanh(i pi b/(2h))/i^5].
    """
    s = sum(math.tanh(i * math.pi * b / (2.0 * h)) / i**5 for i in range(1, 2 * terms, 2))
    return 1.0 - 192.0 * h / (math.pi**5 * b) * s


@pytest.mark.parametrize("h_over_b", [0.02, 0.1, 0.25e-3 / 1.35e-3, 0.3, 0.5])
def test_groove_conductance_against_exact_rectangular_duct(h_over_b):
    b, L, mu = 1.35e-3, 0.0418, 0.03
    h = h_over_b * b
    exact = b * h**3 / (12.0 * mu * L) * _rect_duct_exact_factor(h, b)
    # The one-term side-wall correction (1 - 0.63 h/b) is within 0.2 % of the exact
    # series for h/b <= 0.5 (the worst case, 0.15 %, is at h/b = 0.5); 0.3 % allowed.
    assert groove_conductance(b, h, L, mu) == pytest.approx(exact, rel=3e-3)


def test_groove_conductance_table3_hand_value():
    # Table 3 bridge: b = 1.35 mm, h_g = 0.25 mm, L = r phi0 = 13.3 mm * pi, mu = 0.03:
    # 1.35e-3 * 1.5625e-11 / (12 * 0.03 * 0.041783) = 1.4023e-12; * (1 - 0.63 * 0.18519)
    # = 0.88333 -> 1.2387e-12 m^3/(s Pa)
    G = groove_conductance(1.35e-3, 0.25e-3, 13.3e-3 * math.pi, 0.03)
    assert G == pytest.approx(1.2387e-12, rel=1e-4)


def test_square_duct_textbook_value_shows_validity_limit():
    # Textbook: a square duct of side a passes Q = 0.0351 a^4 dp/(mu L) (White, Viscous Fluid Flow;
    # exact series factor 0.4217). The shallow-groove formula is not meant for it:
    # (1 - 0.63) = 0.37 under-predicts by ~12 %, which is why h_g << b is required.
    a = 1e-3
    exact = a**4 / (12.0 * 1.0 * 1.0) * _rect_duct_exact_factor(a, a)
    assert exact / a**4 == pytest.approx(0.0351, rel=2e-3)
    assert groove_conductance(a, a * (1 - 1e-12), 1.0, 1.0) < 0.9 * exact


# ------------------------------------------------------- groove with entrance losses
def test_resistive_flow_is_the_quadratic_root():
    # dp = R Q + k Q|Q| with R = 1e12 Pa s/m^3, k = 1e18 Pa s^2/m^6, dp = 3 MPa, by hand:
    # Q = (-R + sqrt(R^2 + 4 k dp)) / (2k) = (sqrt(13) - 1) 1e12 / 2e18 = 1.3027756e-6
    # (check: R Q = 1.30278 MPa, k Q^2 = 1.69722 MPa, sum 3 MPa)
    q = resistive_flow(3e6, 1e12, 1e18)
    assert q == pytest.approx((math.sqrt(13.0) - 1.0) * 1e12 / 2e18, rel=1e-12)
    assert q == pytest.approx(1.3027756e-6, rel=1e-7)
    assert resistive_flow(-3e6, 1e12, 1e18) == pytest.approx(-q, rel=1e-15)  # odd in dp


def test_resistive_flow_limits():
    # laminar limit k -> 0: Q = dp/R exactly at k = 0, and Q = dp/R (1 - k dp/R^2 + ...)
    # for small k: 1e-6 relative at k dp/R^2 = 1e-6
    assert resistive_flow(1e6, 1e12, 0.0) == 1e6 / 1e12
    assert resistive_flow(1e6, 1e12, 1e12) == pytest.approx(1e-6 * (1 - 1e-6), rel=1e-11)
    # turbulent limit R -> 0: Q = sqrt(dp/k) (the orifice law): 1e-6 m^3/s
    assert resistive_flow(1e6, 0.0, 1e18) == pytest.approx(1e-6, rel=1e-12)
    assert resistive_flow(0.0, 1e12, 1e18) == 0.0


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-3e7, max_value=3e7), st.floats(min_value=1e9, max_value=1e14),
       st.floats(min_value=0.0, max_value=1e19))
def test_resistive_flow_satisfies_its_equation(dp, R, k):
    q = resistive_flow(dp, R, k)
    assert R * q + k * q * abs(q) == pytest.approx(dp, rel=1e-10, abs=1e-6)


def test_groove_reynolds_hand_values():
    # Table 3 groove b x h = 1.35 x 0.25 mm: A = 3.375e-7 m^2, D_h = 2bh/(b + h)
    # = 4.21875e-4 m; Q = 1e-6 m^3/s, rho 870, mu 0.03: Re = 870 (Q/A) D_h / mu
    # = 870 x 1250 x 1e-6 / 0.03 = 36.25
    assert groove_reynolds(1e-6, 1.35e-3, 0.25e-3, 870.0, 0.03) == pytest.approx(36.25,
                                                                                rel=1e-12)
    assert groove_reynolds(-1e-6, 1.35e-3, 0.25e-3, 870.0, 0.03) == pytest.approx(36.25)
    # parallel plates (h << b): D_h -> 2h, Re -> 2 rho Q / (b mu); 1e-4 relative at h/b 1e-4
    assert groove_reynolds(1e-6, 1.0, 1e-4, 870.0, 0.03) == pytest.approx(
        2 * 870.0 * 1e-6 / (1.0 * 0.03), rel=2e-4)


def test_groove_regime_fractions_and_table3_loss_coefficient():
    # velocity head rho/2 (Q/A)^2 at Q = 1e-6 m^3/s: 435 x 2.962963^2 = 3818.9 Pa, over a
    # 0.1 MPa drop 0.038189; the Table 3 entrance loss k = K rho / (2 A^2) with K = 1.5
    # (design K_groove): 1.5 x 870 / (2 x 3.375e-7^2) = 5.7284e15 Pa s^2/m^6, i.e. 1.5
    # velocity heads
    from flowdivider.design import ValveDesign
    from flowdivider.model import P_KG, build_params
    from flowdivider.physics.groove import groove_regime

    k = build_params(ValveDesign())[P_KG]
    assert k == pytest.approx(1.5 * 870.0 / (2 * 3.375e-7**2), rel=1e-12)
    assert k == pytest.approx(5.7284e15, rel=1e-4)
    re, head, loss = groove_regime(1e-6, 1e5, 1.35e-3, 0.25e-3, 870.0, 0.03, k)
    assert re == pytest.approx(36.25, rel=1e-12)
    assert head == pytest.approx(0.038189, rel=1e-4)
    assert loss == pytest.approx(1.5 * head, rel=1e-12)


# ----------------------------------------------------------------------------- leakage
def test_annular_leakage_concentric_hand_value():
    # Merritt 1967 Ch. 3 (laminar leakage through an annulus, delta << r):
    # G = pi D delta^3 / (12 mu L). Rim of Table 3: D = 26.6 mm, delta = 3 um, L = 0.8 mm,
    # mu = 0.03 Pa s: pi * 0.0266 * 2.7e-17 / (12 * 0.03 * 8e-4) = 7.8343e-15 m^3/(s Pa).
    G = annular_leakage_conductance(13.3e-3, 3e-6, 0.8e-3, 0.03, 0.0)
    assert G == pytest.approx(7.8343e-15, rel=1e-4)


@pytest.mark.parametrize("ecc", [0.0, 0.3, 0.7, 1.0])
def test_annular_leakage_eccentricity_against_narrow_gap_integral(ecc):
    # Independent derivation: locally plane Poiseuille flow through the gap
    # h(theta) = delta (1 + e cos theta); G = integral r h^3/(12 mu L) dtheta over 2 pi.
    # Its closed form is Merritt's factor (1 + 1.5 e^2): 2.5 at full eccentricity.
    r, delta, L, mu = 13.3e-3, 3e-6, 5e-3, 0.03
    val, _ = quad(lambda th: r * (delta * (1 + ecc * math.cos(th))) ** 3 / (12 * mu * L),
                  0.0, 2.0 * math.pi)
    assert annular_leakage_conductance(r, delta, L, mu, ecc) == pytest.approx(val, rel=1e-9)
    conc = annular_leakage_conductance(r, delta, L, mu, 0.0)
    assert annular_leakage_conductance(r, delta, L, mu, ecc) / conc == pytest.approx(
        1 + 1.5 * ecc**2, rel=1e-12)


# ----------------------------------------------------------------------------- forces
def test_flow_force_hand_value():
    # Merritt 1967 Ch. 5: F = 2 Cd Cv A dp cos(69 deg).  K = 2 * 0.61 * 0.98 * 0.358368
    # = 0.428465; A = 1.8e-5 m^2, dp = 0.9017 MPa -> F = 0.428465 * 16.231 = 6.954 N.
    K = 2 * 0.61 * 0.98 * math.cos(math.radians(69.0))
    assert K == pytest.approx(0.428465, rel=1e-5)
    F = flow_force(0.61, 0.98, math.radians(69.0), 1.8e-5, 0.9017e6)
    assert F == pytest.approx(6.954, rel=1e-3)
    assert flow_force(0.61, 0.98, math.radians(69.0), 1.8e-5, -0.9017e6) == -F


def test_friction_stribeck_level_limits():
    F_c, F_s, v_s = 5.0, 8.0, 1e-3
    # fast sliding: the Coulomb level (exp(-100) ~ 0)
    assert stribeck_level(1e-2, F_c, F_s, v_s) == pytest.approx(F_c, rel=1e-9)
    # slow sliding, hand value at v = 1e-4: 5 + 3 exp(-0.01) = 7.970150 N
    assert stribeck_level(1e-4, F_c, F_s, v_s) == pytest.approx(7.970150, rel=1e-6)
    # at rest the breakaway level, even in v
    assert stribeck_level(0.0, F_c, F_s, v_s) == F_s
    assert stribeck_level(-3e-4, F_c, F_s, v_s) == stribeck_level(3e-4, F_c, F_s, v_s)


def test_stop_force():
    x_stop, k, c, eps = 1.5e-3, 1e8, 5e3, 1e-6
    # deep inside the stroke: only the smoothing tail, eps^2/(4 |z|) * k ~ 0.05 N
    assert abs(stop_force(0.0, 0.0, x_stop, k, c, eps)) < 0.1
    # 100 um beyond the stop: spring k * 100 um = 1e4 N pushing back; the smoothing adds
    # eps^2/(4 z^2) = 2.5e-5 relative
    assert stop_force(x_stop + 1e-4, 0.0, x_stop, k, c, eps) == pytest.approx(-1e4, rel=1e-4)
    assert stop_force(-x_stop - 1e-4, 0.0, x_stop, k, c, eps) == pytest.approx(1e4, rel=1e-4)
    # moving into the stop adds damping c v
    f_moving = stop_force(x_stop + 1e-4, 0.01, x_stop, k, c, eps)
    assert f_moving == pytest.approx(-1e4 - c * 0.01, rel=1e-4)


def test_smooth_helpers():
    assert smooth_abs(3.0, 4.0) == pytest.approx(5.0)
    assert smooth_ramp(10.0, 1e-3) == pytest.approx(10.0, rel=1e-8)
    assert smooth_ramp(-10.0, 1e-3) == pytest.approx(0.0, abs=1e-7)
    assert smooth_step(0.0, 1.0) == 0.5
    assert smooth_step(50.0, 1.0) == pytest.approx(1.0)


def test_cylinder_friction_is_viscous_plus_coulomb_and_odd():
    """B yd + F_c tanh(yd/v_c): at 0.25 m/s (250 v_c) the Coulomb part is F_c to
    tanh(250) = 1 - 1e-217; the law is odd in the speed and 0 at rest."""
    from flowdivider.physics import cylinder_friction

    assert cylinder_friction(0.25, 2000.0, 200.0, 1e-3) == pytest.approx(2000 * 0.25 + 200)
    assert cylinder_friction(-0.25, 2000.0, 200.0, 1e-3) == \
        -cylinder_friction(0.25, 2000.0, 200.0, 1e-3)
    assert cylinder_friction(0.0, 2000.0, 200.0, 1e-3) == 0.0
