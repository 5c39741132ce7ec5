"""How the report prints numbers (issue 13, items 2, 3 and 7): three significant figures
that stay three (``0.30``, not ``0.3``), the paper's values as published, and SI values
with the engineering unit beside.  Expected strings are worked out by hand."""

from __future__ import annotations

import math

import pytest

from flowdivider.report.numbers import engineering, fmt, fmt_paper, signed, with_unit


@pytest.mark.parametrize("value, text", [
    (0.3, "0.300"),            # the E_CUDY ratio that printed as "0.3": one figure
    (0.0241, "0.0241"),
    (-0.00944, "-0.00944"),
    (2.0, "2.00"),             # a record of 2 s
    (100.0, "100"),            # no trailing decimal point
    (7.91e6, "7.91e+06"),
    (5.89e-6, "5.89e-06"),
    (0.0, "0"),
    (None, "-"),
    (math.nan, "n/a"),
    (math.inf, "inf"),
])
def test_fmt_keeps_three_significant_figures(value, text):
    assert fmt(value) == text


def test_fmt_digits_and_text_passthrough():
    assert fmt(0.3, 2) == "0.30"
    assert fmt(1.257, 2) == "1.3"
    assert fmt("+F edge") == "+F edge"


def test_signed_shows_the_sign_of_an_effect():
    assert signed(2.42) == "+2.42"
    assert signed(-1.54) == "-1.54"
    assert signed(0.0) == "0"


def test_paper_values_print_as_published():
    # Table 4 prints 0.87 and Table 5 0.07 and 1.257: no false precision, none lost
    assert [fmt_paper(v) for v in (0.87, 0.070, 1.257, -0.712)] == \
        ["0.87", "0.07", "1.257", "-0.712"]


@pytest.mark.parametrize("value, unit, text", [
    (0.0133, "m", "0.0133 m (13.3 mm)"),         # Table 3's r
    (3e-6, "m", "3.00e-06 m (3.00 um)"),         # delta: micrometres below 0.1 mm
    (7.91e6, "Pa", "7.91e+06 Pa (7.91 MPa)"),    # Table 3's dPt
    (154e3, "Pa", "1.54e+05 Pa (0.154 MPa)"),
    (5e-6, "m^3", "5.00e-06 m^3 (5.00 mL)"),     # the |E_CUDY| goal: 5e-6 m^3 = 5 mL
    (1e-3, "m^3/s", "0.00100 m^3/s (60.0 L/min)"),
    (0.886, "-", "0.886"),                       # dimensionless: the number alone
    (4.0, "N", "4.00 N"),                        # SI is what an engineer reads
])
def test_with_unit_gives_si_and_engineering_units(value, unit, text):
    assert with_unit(value, unit) == text


def test_with_unit_engineering_only_and_no_conversion():
    assert with_unit(2.5e-3, "m", si=False) == "2.50 mm"
    assert engineering(0.0, "m") is None
    assert engineering(1.0, "N") is None


@pytest.mark.parametrize("name, value, text", [
    ("steady_state_error", 0.05, "0.05 %"),
    ("dynamic_error", 5e-6, "5 mL (5e-06 m^3)"),
    ("pressure_loss", 5e6, "5 MPa (5e+06 Pa)"),
    ("pressure_loss", 1.5e6, "1.5 MPa (1.5e+06 Pa)"),
])
def test_goals_print_with_units(name, value, text):
    # issue 13 item 2: goals were a Python dict without units
    from flowdivider.report.optimisation import goal_text

    assert goal_text(name, value) == text
