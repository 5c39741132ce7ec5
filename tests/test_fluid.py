"""Hydraulic oil model: the ASTM D341 (Walther) viscosity-temperature line."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flowdivider.errors import ParameterError
from flowdivider.fluid import HydraulicOil


def _walther_z(nu_m2s: float) -> float:
    """ASTM D341: z = log10(log10(nu_cSt + 0.7))."""
    return math.log10(math.log10(nu_m2s * 1e6 + 0.7))


def test_reproduces_its_two_reference_points():
    # ISO VG 32 mineral oil: 32 cSt at 40 degC, 5.4 cSt at 100 degC (typical VI ~ 100).
    oil = HydraulicOil()
    assert oil.kinematic_viscosity(40.0) == pytest.approx(32.0e-6, rel=1e-10)
    assert oil.kinematic_viscosity(100.0) == pytest.approx(5.4e-6, rel=1e-10)
    other = HydraulicOil(nu40=46e-6, nu100=6.8e-6)  # ISO VG 46
    assert other.kinematic_viscosity(40.0) == pytest.approx(46e-6, rel=1e-10)
    assert other.kinematic_viscosity(100.0) == pytest.approx(6.8e-6, rel=1e-10)


def test_walther_line_is_straight_in_loglog_vs_log_temperature():
    # ASTM D341: z is linear in log10(T [K]).  Three points on the line must be collinear,
    # checked through the slope between (0, 40) and (40, 100) degC.
    oil = HydraulicOil()
    pts = [(t + 273.15, _walther_z(oil.kinematic_viscosity(t))) for t in (0.0, 40.0, 100.0)]
    (x0, z0), (x1, z1), (x2, z2) = [(math.log10(t), z) for t, z in pts]
    assert (z1 - z0) / (x1 - x0) == pytest.approx((z2 - z1) / (x2 - x1), rel=1e-9)


def test_hand_value_at_0_degC():
    # Hand calculation of the Walther line through (313.15 K, 32 cSt), (373.15 K, 5.4 cSt):
    # z40 = log10(log10(32.7)) = 0.180283, z100 = log10(log10(6.1)) = -0.104948,
    # B = (z40 - z100)/log10(373.15/313.15) = 3.74658,
    # z(273.15 K) = z40 - B log10(273.15/313.15) = 0.402647
    # -> nu = 10^(10^0.402647) - 0.7 = 336.0 cSt.  (Data sheets of VG 32 mineral oils
    # with VI ~ 100 list roughly 300-340 cSt at 0 degC, so the line is also plausible.)
    nu0 = HydraulicOil().kinematic_viscosity(0.0)
    assert nu0 == pytest.approx(336.0e-6, rel=1e-3)  # 4 digits of the hand value


@settings(max_examples=100, deadline=None)
@given(st.floats(min_value=-20.0, max_value=149.0), st.floats(min_value=0.1, max_value=50.0))
def test_viscosity_falls_with_temperature(t, dt):
    oil = HydraulicOil()
    assert oil.kinematic_viscosity(t + dt) < oil.kinematic_viscosity(t)
    assert oil.dynamic_viscosity(t + dt) < oil.dynamic_viscosity(t)


def test_dynamic_viscosity_is_rho_nu():
    # 870 kg/m^3 * 32e-6 m^2/s = 0.02784 Pa s at 40 degC (the design default mu = 0.03
    # rounds this up).
    assert HydraulicOil().dynamic_viscosity(40.0) == pytest.approx(0.02784, rel=1e-9)


@pytest.mark.parametrize("kwargs, name", [
    ({"rho": -1.0}, "rho"),
    ({"beta": 0.0}, "beta"),
    ({"nu40": float("nan")}, "nu40"),
    ({"nu40": 5e-6, "nu100": 6e-6}, "nu100"),
])
def test_bad_oil_refused(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        HydraulicOil(**kwargs)


@pytest.mark.parametrize("t", [-60.0, 250.0, float("inf")])
def test_temperature_outside_range_refused(t):
    with pytest.raises(ParameterError, match="temperature_c"):
        HydraulicOil().kinematic_viscosity(t)


# ---- density and bulk modulus with temperature (issue 10: temperature is a condition of a run)
def test_density_follows_the_thermal_expansion_line():
    # rho(T) = rho40 / (1 + alpha (T - 40)): hand values for alpha = 7e-4 1/K, rho40 = 870.
    oil = HydraulicOil()
    assert oil.density(40.0) == pytest.approx(870.0, rel=1e-12)
    assert oil.density(80.0) == pytest.approx(870.0 / 1.028, rel=1e-12)
    assert oil.density(0.0) == pytest.approx(870.0 / 0.972, rel=1e-12)


def test_bulk_modulus_falls_with_temperature_and_is_floored():
    oil = HydraulicOil()
    assert oil.bulk_modulus(40.0) == pytest.approx(1.0e9, rel=1e-12)
    assert oil.bulk_modulus(80.0) == pytest.approx(1.0e9 * (1 - 4e-3 * 40), rel=1e-12)
    assert oil.bulk_modulus(200.0) == pytest.approx(1.0e9 * (1 - 4e-3 * 160), rel=1e-12)
    steep = HydraulicOil(beta_T=1e-2)  # 1 - 0.01 x 160 < 0.2: the 20 % floor holds
    assert steep.bulk_modulus(200.0) == pytest.approx(0.2e9, rel=1e-12)


def test_factors_are_one_at_the_rated_temperature_and_monotone():
    oil = HydraulicOil()
    assert oil.factors(40.0) == pytest.approx((1.0, 1.0, 1.0), rel=1e-12)
    cold, hot = oil.factors(0.0), oil.factors(80.0)
    # colder oil is denser, far more viscous and stiffer; hotter the reverse
    assert cold[0] > 1.0 > hot[0]
    assert cold[1] > 5.0 and hot[1] < 0.5  # VG 32: ~10x at 0 degC, ~0.27x at 80 degC
    assert cold[2] > 1.0 > hot[2]
    # the dynamic viscosity uses the density at that temperature: mu = rho(T) nu(T)
    assert oil.dynamic_viscosity(80.0) == pytest.approx(
        oil.density(80.0) * oil.kinematic_viscosity(80.0), rel=1e-12)


@pytest.mark.parametrize("name,value", [("alpha_T", -1e-4), ("beta_T", 0.5)])
def test_bad_temperature_coefficients_are_refused(name, value):
    with pytest.raises(ParameterError, match=name):
        HydraulicOil(**{name: value})
