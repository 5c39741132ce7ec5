"""Physical feasibility (issue 12, items 5-6): design files read strictly, geometry that
cannot be built refused naming the rule, operating inputs far outside their plausible
range refused with a hint at the unit the number was probably typed in.

CLI cases go through ``flowdivider.cli.main.main`` and check the exit status 2 and the
single ``error:`` line naming the input (no traceback)."""

from __future__ import annotations

import dataclasses
import math

import pytest

import flowdivider as fd
from flowdivider.design import ValveDesign
from flowdivider.errors import InputFileError, ParameterError
from flowdivider.sizing import size_design

T3 = ValveDesign()


def _cli(capsys, *argv: str) -> tuple[int, str]:
    from flowdivider.cli.main import main

    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


def _one_error_line(err: str, *words: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error:"), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# ---------------------------------------------------------------- strict design files
def test_toml_value_at_top_level_and_in_design_table_is_refused(tmp_path):
    # old: the top-level r = 0.099 was silently dropped for the [design] table's
    f = tmp_path / "d.toml"
    f.write_text("r = 0.099\n[design]\nr = 0.0133\nb = 1.35e-3\n")
    with pytest.raises(InputFileError, match=r"d\.toml.*r given twice"):
        ValveDesign.from_toml(f)


def test_toml_top_level_and_table_distinct_keys_both_apply(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text("b = 1.4e-3\n[design]\nr = 0.014\n")
    d = ValveDesign.from_toml(f)
    assert (d.r, d.b) == (0.014, 1.4e-3)


def test_toml_unknown_table_refused_with_nearest_name(tmp_path):
    # old: [desing] was ignored silently and the paper's design used
    f = tmp_path / "d.toml"
    f.write_text("[desing]\nr = 0.014\n")
    with pytest.raises(InputFileError, match=r"unexpected table \[desing\].*'design'"):
        ValveDesign.from_toml(f)


def test_toml_unknown_key_refused_with_nearest_name(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text("[design]\nmas = 0.4\n")
    with pytest.raises(InputFileError, match=r"unknown design parameter 'mas'.*'mass'"):
        ValveDesign.from_toml(f)


@pytest.mark.parametrize("value, kind", [('"0.014"', "string"), ("true", "boolean"),
                                         ("[0.014]", "array")])
def test_toml_value_of_wrong_type_refused_naming_the_key(tmp_path, value, kind):
    # old: a string "0.014" was converted and accepted; true became r = 1.0 (refused only
    # by its range, as "not a number" for the bool)
    f = tmp_path / "d.toml"
    f.write_text(f"[design]\nr = {value}\n")
    with pytest.raises(InputFileError, match=rf"d\.toml.*r = .*is not a number.*TOML {kind}"):
        ValveDesign.from_toml(f)


@pytest.mark.parametrize("content", [b"\x00\x01\xff\xfe binary", "r = 0.0133 # Gr\xf6\xdfe\n"
                                     .encode("latin-1")])
def test_toml_not_utf8_refused_naming_the_file(tmp_path, content):
    # old: UnicodeDecodeError (a traceback on the command line)
    f = tmp_path / "bin.toml"
    f.write_bytes(content)
    with pytest.raises(InputFileError, match=r"bin\.toml.*not UTF-8"):
        ValveDesign.from_toml(f)


def test_cli_latin1_design_file_exits_2_naming_it(tmp_path, capsys):
    f = tmp_path / "latin.toml"
    f.write_bytes("[design]\nr = 0.0133  # Gr\xf6\xdfe\n".encode("latin-1"))
    code, err = _cli(capsys, "size", "--design", str(f))
    assert code == 2
    _one_error_line(err, "latin.toml", "UTF-8")


def test_cli_design_file_with_duplicate_value_exits_2(tmp_path, capsys):
    f = tmp_path / "dup.toml"
    f.write_text("r = 0.099\n[design]\nr = 0.0133\n")
    code, err = _cli(capsys, "size", "--design", str(f))
    assert code == 2
    _one_error_line(err, "dup.toml", "twice")


def test_design_file_that_is_a_directory_is_refused(tmp_path):
    with pytest.raises(InputFileError, match="not a regular file"):
        ValveDesign.from_toml(tmp_path)


# ---------------------------------------------------------------- geometry
def test_fo_tiny_is_refused_naming_fo_not_math_domain_error():
    # old: ValueError "math domain error" in sizing (a(1e-9) rounds to a negative area)
    with pytest.raises(ParameterError, match=r"Fo = 1e-09"):
        size_design(dataclasses.replace(T3, Fo=1e-9))


def test_cli_fo_tiny_exits_2(capsys):
    code, err = _cli(capsys, "size", "--set", "Fo=1e-9")
    assert code == 2
    _one_error_line(err, "Fo")


def test_small_fo_gives_a_notch_larger_than_the_spool():
    # Fo = 1e-6: a(Fo) ~ 1.2 Fo^1.5 = 1.2e-9 of the notch area at the centred opening,
    # so R_n ~ 49 m for the nominal flow: refused by the geometry, not simulated
    with pytest.raises(ParameterError, match=r"R_n = .* below the spool radius"):
        size_design(dataclasses.replace(T3, Fo=1e-6))


def test_spool_too_thin_for_its_notches_names_both_rules():
    # r = 2 mm: the Table 3 flow targets give R_n = 3.06 mm (independent of r), larger
    # than the spool's radius, and 4 notches 6.12 mm wide need 24.5 mm of a 12.6 mm
    # circumference
    d = dataclasses.replace(T3, r=2e-3, d_shaft=1e-3)
    with pytest.raises(ParameterError) as e:
        size_design(d)
    msg = str(e.value)
    assert "R_n = 0.003058" in msg and "spool radius r = 0.002" in msg
    assert "n_notch = 4" in msg and "circumference" in msg


def test_notch_count_against_circumference_alone():
    # the Table 3 notch (R_n = 3.06 mm) on the 13.3 mm spool: 2 pi r / (2 R_n) = 13.66,
    # so 13 notches fit and 14 do not (R_n shrinks as 1/sqrt(n): recompute it)
    assert size_design(dataclasses.replace(T3, n_notch=4)).R_n < T3.r
    R4 = size_design(T3).R_n
    n_max = math.floor((math.pi * T3.r / R4) ** 2 / 4.0)  # n 2 R4 sqrt(4/n) <= 2 pi r
    size_design(dataclasses.replace(T3, n_notch=float(n_max)))
    with pytest.raises(ParameterError, match="circumference"):
        size_design(dataclasses.replace(T3, n_notch=float(n_max + 1)))


def test_clearance_against_radius():
    # old: delta = 0.99 mm on a 1 mm spool was accepted (only delta < r was checked)
    with pytest.raises(ParameterError, match=r"delta = 0.00099 m .* r = 0.001 m"):
        dataclasses.replace(T3, r=1e-3, delta=9.9e-4, d_shaft=1e-3)
    dataclasses.replace(T3, delta=0.01 * T3.r)  # the limit itself is accepted


def test_cli_thin_spool_exits_2_naming_the_constraint(capsys):
    code, err = _cli(capsys, "simulate", "--set", "r=2e-3", "--set", "d_shaft=1e-3")
    assert code == 2
    _one_error_line(err, "R_n", "spool radius")


def test_cli_clearance_exits_2(capsys):
    code, err = _cli(capsys, "size", "--set", "r=1e-3", "--set", "delta=9.9e-4",
                     "--set", "d_shaft=1e-3")
    assert code == 2
    _one_error_line(err, "delta", "r = 0.001")


# ---------------------------------------------------------------- plausible ranges
def test_qs_in_litres_per_minute_gets_a_hint():
    with pytest.raises(ParameterError, match=r"Qs = 60 m\^3/s is outside the plausible "
                       r"range 1e-06 \.\. 0\.1 m\^3/s; did you mean 60 L/min = 0\.001"):
        fd.standard_test(Qs=60)


@pytest.mark.parametrize("qs, hint", [("60", "60 L/min"), ("1e3", "1000 L/min")])
def test_cli_qs_far_outside_exits_2(capsys, qs, hint):
    # old: --qs 60 ran and reported Ps = 1.4e10 bar and "stable: yes"; 1e3: 4.9e16 Pa
    code, err = _cli(capsys, "simulate", "--qs", qs)
    assert code == 2
    _one_error_line(err, "Qs", "plausible range", hint)


def test_cli_rig_pressures_in_kpa_exit_2_with_hint(capsys):
    # old: --dp-fixed 154 --dp-l 1630 (kPa typed as Pa) gave E_CUDY 0, settling 0
    code, err = _cli(capsys, "simulate", "--scenario", "rig", "--dp-fixed", "154",
                     "--dp-l", "1630")
    assert code == 2
    _one_error_line(err, "dP_fixed = 154 Pa", "did you mean 154 kPa")


def test_cli_dp_l_in_kpa_exit_2_with_hint(capsys):
    code, err = _cli(capsys, "simulate", "--scenario", "rig", "--dp-fixed", "154e3",
                     "--dp-l", "1630")
    assert code == 2
    _one_error_line(err, "dP_L = 1630 Pa", "did you mean 1630 kPa")


def test_load_pressures_and_temperature_ranges():
    with pytest.raises(ParameterError, match=r"P_L0 = 5 Pa.*did you mean 5 bar"):
        fd.rig_test(P_L0=5)
    with pytest.raises(ParameterError, match=r"PL1_after = 15 Pa.*did you mean 15 kPa"):
        fd.standard_test(PL1_after=15)
    with pytest.raises(ParameterError, match=r"temperature = 313 degC.*313 K = 39\.85"):
        fd.standard_test(temperature=313)
    # the paper's own operating points stay accepted (Sec. 5: 154-1459 kPa, 29.9 L/min)
    for dp in (154e3, 430e3, 1459e3):
        fd.rig_test(dp, 1630e3)
    fd.standard_test(dP_L=0.0)  # no load step is not a pressure


def test_design_operating_point_plausible_with_hint():
    # Qs_nom = 0.5 m^3/s passed the field's bounds (0, 1] before: 30000 L/min
    with pytest.raises(ParameterError, match=r"Qs_nom = 0.5 .*did you mean 0.5 L/min"):
        T3.with_values(Qs_nom=0.5)
    with pytest.raises(ParameterError, match=r"PL_nom = 100 Pa.*did you mean 100 kPa"):
        T3.with_values(PL_nom=100)
