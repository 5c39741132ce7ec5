"""Sizing of the Table 3 design against the numbers of the design reconstruction.

``../shared/design/model.md`` ("Sizing a design from its parameters") quotes, for the
Table 3 design with rho = 870, Cd = 0.61, mu = 0.03 Pa s, h_g = 0.25 mm, phi0 = pi, n = 4:
dP_o = 7.01 MPa, dP_v = 0.90 MPa, A_o = 6.3e-6 m^2 (2.8 mm diameter), A_vmax = 5.9e-5 m^2,
R_n = 3.1 mm, h_0 = 1.3 mm, A_L = 5.4e-6 m^2, A_e = 5.6e-4 m^2, bypass ~1.7 % of the
branch flow.  Those are quoted to two or three significant figures, so the tolerance
is half a unit of the last quoted digit (the rounding interval of the quoted value).
"""

from __future__ import annotations

import math

import pytest

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.physics import notch_area, orifice_flow
from flowdivider.sizing import SIZING_UNITS, Sizing, fixed_orifice_area, size_design

# quantity -> (value quoted in model.md, half a unit of its last digit)
MODEL_MD = {
    "dP_o": (7.01e6, 0.005e6),
    "dP_v": (0.90e6, 0.005e6),
    "A_o": (6.3e-6, 0.05e-6),
    "d_o": (2.8e-3, 0.05e-3),
    "A_vmax": (5.9e-5, 0.05e-5),
    "R_n": (3.1e-3, 0.05e-3),
    "h0": (1.3e-3, 0.05e-3),
    "A_L": (5.4e-6, 0.05e-6),
    "A_e": (5.6e-4, 0.05e-4),
    "bypass_fraction": (0.017, 0.0005),
}


@pytest.fixture(scope="module")
def sized() -> Sizing:
    return size_design(ValveDesign.paper_optimum())


@pytest.mark.parametrize("name", sorted(MODEL_MD))
def test_table3_sizing_matches_model_md(sized, name):
    value, half_unit = MODEL_MD[name]
    assert getattr(sized, name) == pytest.approx(value, abs=half_unit)


def test_table3_sizing_hand_calculation(sized):
    # The same numbers by hand, to four digits (rel 1e-3):
    # dP_o = 0.886 * 7.91 MPa = 7.00826 MPa; dP_v = 0.114 * 7.91 = 0.90174 MPa
    assert sized.dP_o == pytest.approx(7.00826e6, rel=1e-6)
    assert sized.dP_v == pytest.approx(0.90174e6, rel=1e-5)
    # bridge: G_g = 1.2387e-12 m^3/(s Pa) (see test_physics), R = R_g (1 + 2e-3);
    # Q_bridge = 7.00826e6 * 1.2387e-12 / 1.002 = 8.664e-6 m^3/s = 1.733 % of 5e-4
    assert sized.Q_bridge == pytest.approx(8.664e-6, rel=1e-3)
    assert sized.bypass_fraction == pytest.approx(0.01733, rel=1e-3)
    # A_o = (5e-4 - 8.664e-6) / (0.61 sqrt(2 * 7.00826e6 / 870)) = 4.9134e-4 / 77.426
    #     = 6.346e-6 m^2
    assert sized.A_o == pytest.approx(6.346e-6, rel=1e-3)
    # A_v0 = 5e-4 / (0.61 sqrt(2 * 0.90174e6 / 870)) = 5e-4 / 27.773 = 1.8003e-5 m^2
    assert sized.A_v0 == pytest.approx(1.8003e-5, rel=1e-3)
    # a(0.421) = [acos(0.579) - 0.579 sqrt(2*0.421 - 0.421^2)] / (pi/2)
    #          = [0.954916 - 0.579 * 0.819408] / 1.570796 = 0.306354
    assert sized.F0_area == pytest.approx(0.306354, rel=1e-5)
    # A_vmax = 1.8003e-5 / 0.306354 = 5.8766e-5; R_n = sqrt(2 A_vmax / (4 pi)) = 3.0583 mm
    assert sized.A_vmax == pytest.approx(5.8766e-5, rel=1e-3)
    assert sized.R_n == pytest.approx(3.0583e-3, rel=1e-3)
    assert sized.h0 == pytest.approx(0.421 * 3.0583e-3, rel=1e-3)
    # A_L = 5e-4 / (0.61 sqrt(2e7/870)) = 5e-4 / 92.488 = 5.4061e-6; step: * sqrt(10/15)
    assert sized.A_L == pytest.approx(5.4061e-6, rel=1e-3)
    assert sized.A_L_step == pytest.approx(5.4061e-6 * math.sqrt(10 / 15), rel=1e-3)
    # A_e = pi 0.0133^2 = 5.5572e-4 m^2; source pressure 10 + 7.91 MPa
    assert sized.A_e == pytest.approx(5.5572e-4, rel=1e-4)
    assert sized.Ps_nom == pytest.approx(17.91e6, rel=1e-12)


def test_sized_orifices_pass_the_branch_flow(sized):
    # Consistency with the model's own laws at the nominal point: the fixed orifice plus
    # the bridge bypass carry Q_b at dP_o, the notches carry Q_b at dP_v, the load orifice
    # Q_b at 10 MPa.  The regularisation (p_cr = 1 kPa) changes these by the factor
    # (1 + (p_cr/dp)^2)^(-1/4) ~ 1 - (p_cr/dp)^2/4: 3e-7 at dP_v = 0.9 MPa, so rel 1e-6.
    d = ValveDesign()
    qb = d.Qs_nom / 2
    q_fixed = orifice_flow(d.Cd * sized.A_o, sized.dP_o, d.rho, d.p_cr) + sized.Q_bridge
    assert q_fixed == pytest.approx(qb, rel=1e-6)
    a_v = notch_area(sized.h0, sized.R_n, d.n_notch, 0.0)
    assert orifice_flow(d.Cd * a_v, sized.dP_v, d.rho, d.p_cr) == pytest.approx(qb, rel=1e-6)
    assert orifice_flow(d.Cd * sized.A_L, d.PL_nom, d.rho, d.p_cr) == pytest.approx(qb, rel=1e-6)


def test_every_quantity_has_a_unit(sized):
    assert set(sized.to_dict()) == set(SIZING_UNITS)


def test_fo_as_area_fraction():
    # Fo_mode = 1 reads Fo as the area fraction: A_vmax = A_v0 / Fo.
    s = size_design(ValveDesign().with_values(Fo_mode=1.0))
    assert s.F0_area == pytest.approx(0.421, rel=1e-12)
    assert s.A_vmax == pytest.approx(s.A_v0 / 0.421, rel=1e-12)


def test_fixed_orifice_for_the_rig():
    # Paper Sec. 5 rig: external orifices set by their drop, e.g. 427 kPa at 4.99e-4/2.
    d = ValveDesign()
    a = fixed_orifice_area(d, 4.99e-4 / 2, 427e3)
    q_bridge = 427e3 / size_design(d).R_bridge
    assert a == pytest.approx((4.99e-4 / 2 - q_bridge) / (0.61 * math.sqrt(2 * 427e3 / 870)),
                              rel=1e-12)
    with pytest.raises(ParameterError, match="dP_fixed"):
        fixed_orifice_area(d, 1e-6, 7e6)  # the bridge alone passes more than the branch


def test_too_conductive_bridge_refused():
    with pytest.raises(ParameterError, match="bridge"):
        size_design(ValveDesign().with_values(b=0.02, h_g=5e-3, mu=1e-3))


def test_bad_step_pressure_refused():
    with pytest.raises(ParameterError, match="PL_step"):
        size_design(ValveDesign(), PL_step=-1.0)


def test_a_kept_sizing_is_the_sizing_of_that_design():
    """``size_design`` keeps its recent results (frozen): a repeated request gives the
    very object computed from that design, a different design its own, and a design
    that cannot be built is refused every time (a failure is never kept)."""
    from flowdivider.sizing import _size

    d = ValveDesign()
    first = size_design(d)
    assert size_design(ValveDesign()) is first  # equal designs: one entry
    assert first == _size(d, 15.0e6)  # the uncached computation
    other = size_design(d.with_values(r=d.r * 1.01))
    assert other != first and other == _size(d.with_values(r=d.r * 1.01), 15.0e6)
    assert size_design(d, 14.0e6) == _size(d, 14.0e6)
    bad = d.with_values(r=8e-3, b=2.5e-3, Fo=0.15)  # notches wider than the spool
    for _ in range(2):
        with pytest.raises(ParameterError, match="geometry cannot be built"):
            size_design(bad)
