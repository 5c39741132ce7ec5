"""Units on the remaining numeric flags (issue 13, part 6).

``--phi-frac`` (simulate, stability, compare, metrics) and ``metrics --band`` take a
fraction or a percentage; ``metrics --ss-window`` a time with a unit;
``optimize --bounds NAME=LO:HI`` each bound with a unit of the parameter's dimension.
The expected values are exact by definition (1 % = 0.01, 1 mm = 1e-3 m, 1 bar = 1e5 Pa,
1 ms = 1e-3 s; parse_quantity rounds to 15 significant digits, so ``35%`` is 0.35, not
0.35000000000000003): compared with ``==``.  Refusals exit 2 with one ``error:`` line
naming the option and the accepted range or the expected dimension.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from flowdivider.cli._common import fraction
from flowdivider.cli.main import build_parser, main
from flowdivider.cli.optimize import _parse_bounds, bounds_in_si


def parse(*argv: str):
    return build_parser().parse_args(list(argv))


def one_error_line(capsys, argv: list[str], *needles: str) -> None:
    assert main(argv) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1 and lines[0].startswith("error:"), err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert "Traceback" not in err


# ---------------------------------------------------------------------- --phi-frac


@pytest.mark.parametrize("text, value", [("0.35", 0.35), ("35%", 0.35), ("35 %", 0.35),
                                         ("35 percent", 0.35), ("50%", 0.5)])
@pytest.mark.parametrize("command", [["simulate"], ["stability"], ["compare", "a.toml"],
                                     ["metrics", "a.csv", "--step-time", "0.4"]])
def test_phi_frac_takes_a_fraction_or_a_percentage(command, text, value):
    assert parse(*command, "--phi-frac", text).phi_frac == value


def test_phi_frac_after_takes_a_percentage():
    assert parse("simulate", "--phi-frac-after", "35%").phi_frac_after == 0.35


@pytest.mark.parametrize("text", ["150%", "0%", "100%", "1", "-0.1"])
def test_phi_frac_outside_the_open_range_exits_2(capsys, text):
    # the spool angle of a run is in (0, 1): phi = 0 or phi0 closes a bridge
    one_error_line(capsys, ["stability", "--phi-frac", text], "--phi-frac", repr(text),
                   "outside the accepted range (0, 1)")


def test_phi_frac_of_metrics_is_closed_at_both_ends():
    # metrics' desired ratio (Eq. 6) is defined at phi/phi0 = 0 and 1 too
    f = fraction(low_open=False, high_open=False)
    assert (f("0%"), f("100%")) == (0.0, 1.0)
    assert parse("metrics", "a.csv", "--step-time", "0.4", "--phi-frac", "100%").phi_frac == 1.0


@pytest.mark.parametrize("text, needle", [("13mm", "a dimensionless number is expected"),
                                          ("half", "is not a number")])
def test_phi_frac_with_a_unit_of_another_dimension_exits_2(capsys, text, needle):
    one_error_line(capsys, ["simulate", "--phi-frac", text], "--phi-frac", needle)


# ---------------------------------------------------------------------- metrics


QS = 5.0e-4  # m^3/s


def _recording(tmp_path) -> str:
    # first-order recovery after a load step at 0.4 s (as tests/test_cli_metrics.py)
    t = np.linspace(0.0, 1.0, 2001)
    tau = t - 0.4
    q1 = QS / 2 + 0.002 * QS * (tau >= 0) + 0.04 * QS * np.where(
        tau >= 0, np.exp(-np.clip(tau, 0, None) / 0.01), 0.0)
    p = tmp_path / "rec.csv"
    np.savetxt(p, np.column_stack([t, q1, QS - q1]), delimiter=",", header="t,QL1,QL2",
               comments="", fmt="%.17g")
    return str(p)


def test_band_and_ss_window_take_units(tmp_path, capsys):
    f = _recording(tmp_path)
    assert main(["metrics", f, "--step-time", "0.4", "--band", "1%", "--ss-window", "100ms",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["band"] == 0.01 and d["ss_window"] == 0.1
    # the band took effect: Q_L1 decays by 0.04 Q_s exp(-t/T) and Q_L2 = Q_s - Q_L1, so the
    # error (Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss) = 0.08 Q_s exp(-t/T) leaves the band B Q_s
    # at T ln(0.08 / B) = 0.01 ln 8 s (closed form, as tests/test_cli_metrics.py); the
    # record's grid step is 0.5 ms
    assert d["settling_time"] == pytest.approx(0.01 * np.log(8.0), abs=5e-4)


@pytest.mark.parametrize("argv, needles", [
    (["--band", "150%"], ("--band = 1.5", "(0, 1)")),
    (["--band", "5mm"], ("--band", "a dimensionless number is expected")),
    (["--ss-window", "5bar"], ("--ss-window", "a time is expected")),
    (["--ss-window=-5ms"], ("--ss-window", "must be > 0")),
])
def test_metrics_flags_refused_with_one_line(tmp_path, capsys, argv, needles):
    one_error_line(capsys, ["metrics", _recording(tmp_path), "--step-time", "0.4", *argv],
                   *needles)


# ---------------------------------------------------------------------- optimize --bounds


@pytest.mark.parametrize("item, name, bounds", [
    ("r=10mm:20mm", "r", (0.01, 0.02)),
    ("r=0.01:20mm", "r", (0.01, 0.02)),   # a bare bound is SI
    ("r=10 mm:0.02", "r", (0.01, 0.02)),
    ("dPt=50bar:12MPa", "dPt", (5e6, 12e6)),
    ("b=0.5mm:2500um", "b", (5e-4, 2.5e-3)),
])
def test_bounds_take_the_parameters_unit(item, name, bounds):
    assert _parse_bounds([item], (name,))[name] == bounds


def test_bounds_without_units_pass_through_unchanged():
    items = ["r=0.01:0.02", "dPt=5e6:1.2e7"]
    assert bounds_in_si(items) == (items, {})


@pytest.mark.parametrize("item, needles", [
    ("r=10bar:20mm", ("--bounds r LOW = '10bar'", "a length is expected", "got a pressure")),
    ("dPt=5bar:20mm", ("--bounds dPt HIGH = '20mm'", "a pressure is expected")),
    ("r=20mm:10mm", ("--bounds 'r=20mm:10mm'", "LOW < HIGH")),  # as typed, not in SI
    ("r=1m:2m", ("--bounds 'r=1m:2m'", "must lie in (0, 0.1] m")),
    ("r=10xyz:20mm", ("--bounds 'r=10xyz:20mm'", "must be numbers", "a length")),
])
def test_bad_bounds_exit_2_naming_the_bound(capsys, item, needles):
    one_error_line(capsys, ["optimize", "--bounds", item, "--budget", "1", "--no-progress"],
                   *needles)


# ------------------------------------------------------- the other flags of issue 13
def test_goals_take_their_objectives_units():
    """--goal: %E_ss in percent points (1% is the goal 1, as the bare 1), E_CUDY a volume
    (2.4 mL = 2.4e-6 m^3), the pressure loss a pressure (15 bar = 1.5e6 Pa)."""
    from flowdivider.cli.optimize import _pairs

    got = _pairs(["steady_state_error=1%", "dynamic_error=2.4mL", "pressure_loss=15bar"],
                 "goal")
    assert got == {"steady_state_error": 1.0, "dynamic_error": 2.4e-6,
                   "pressure_loss": 1.5e6}
    assert _pairs(["steady_state_error=1"], "goal") == {"steady_state_error": 1.0}


def test_goal_in_the_wrong_unit_is_refused_naming_the_dimension(capsys):
    one_error_line(capsys, ["optimize", "--goal", "pressure_loss=3mm", "--budget", "2"],
                   "--goal pressure_loss", "pressure")


@pytest.mark.parametrize(("argv", "dest", "want"), [
    (("stability", "--x-amp", "20um"), "x_amp", 2e-5),
    (("optimize", "--scheduler-timeout", "2min"), "scheduler_timeout", 120.0),
    (("steady", "--phi-frac", "40%"), "phi_frac", 0.4),
    (("ratio", "--phi-frac", "100%"), "phi_frac", 1.0),  # Eq. 6 is defined at the ends
])
def test_remaining_physical_flags_take_units(argv, dest, want):
    assert getattr(parse(*argv), dest) == want


def test_ratio_and_steady_refuse_an_angle_outside_their_range(capsys):
    one_error_line(capsys, ["steady", "--phi-frac", "100%"], "--phi-frac", "(0, 1)")
    one_error_line(capsys, ["ratio", "--phi-frac", "120%"], "--phi-frac", "[0, 1]")
    one_error_line(capsys, ["stability", "--x-amp", "3bar"], "--x-amp", "length")


def test_a_negative_value_with_a_unit_is_a_value_not_an_option(capsys):
    """argparse takes '-20degC' for an option ('expected one argument'); the CLI's parser
    reads it as the value it is: accepted inside the range, refused naming it outside."""
    assert parse("simulate", "--temperature", "-20degC").temperature == -20.0
    one_error_line(capsys, ["simulate", "--qs", "-1L/min"], "--qs", "> 0")
    one_error_line(capsys, ["simulate", "--t-end", "-1s"], "--t-end", "> 0")
