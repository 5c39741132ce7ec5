"""Units at the edge (docs interface.md, issue 13 point 1): numbers on the command line
and in design files may carry a unit, parsed by pint; a bare number is SI (degC for
temperatures); a unit of the wrong dimension, or garbage, is refused naming the input."""

from __future__ import annotations

import json
import math
import re

import pytest

from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.errors import InputFileError, ParameterError
from flowdivider.units import DIMENSIONS, METADATA_DIMENSIONS, parse_quantity


def _json(capsys, *argv: str) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


# exact by definition: 1 bar = 1e5 Pa, 1 L = 1e-3 m^3, 1 degC = 273.15 K offset (SI
# brochure); the values are rounded to 15 significant digits, so equality is exact
@pytest.mark.parametrize("text, dimension, si", [
    ("13.3mm", "length", 0.0133),
    ("7.91MPa", "pressure", 7.91e6),
    ("79bar", "pressure", 7.9e6),
    ("60L/min", "flow", 1e-3),
    ("154kPa", "pressure", 154e3),
    ("40degC", "temperature", 40.0),
    ("313.15 K", "temperature", 40.0),
    ("1e-3 m^3/s", "flow", 1e-3),
    ("0.5 s", "time", 0.5),
    ("250ms", "time", 0.25),
    ("30 mPa s", "viscosity", 0.03),
    ("1.5 GPa", "bulk", 1.5e9),
    ("4e6 N/m", "stiffness", 4e6),
    ("2.4e3 N s/m", "damping", 2.4e3),
    ("870 kg/m^3", "density", 870.0),
    ("2 mm^2", "area", 2e-6),
    ("20 cm^3", "volume", 2e-5),
    ("1 mm/s", "velocity", 1e-3),
    ("350 g", "mass", 0.35),
    ("4 N", "force", 4.0),
    ("1e9 Pa s/m^3", "resistance", 1e9),
    ("50 %", "dimensionless", 0.5),
])
def test_units_convert_to_si(text, dimension, si):
    assert parse_quantity(text, dimension, "x") == si


def test_angle_in_degrees_converts_to_radians():
    assert parse_quantity("69deg", "angle", "jet_angle") == pytest.approx(
        69 * math.pi / 180, rel=1e-14)


@pytest.mark.parametrize("dimension", list(DIMENSIONS))
def test_bare_number_stays_as_given(dimension):
    # SI for every dimension; for temperature the documented default unit, degC
    assert parse_quantity("12.5", dimension, "x") == 12.5


@pytest.mark.parametrize("text, dimension, needle", [
    ("13.3MPa", "length", "a length is expected.*got a pressure"),
    ("60L/min", "pressure", "a pressure is expected.*got a flow"),
    ("40degC", "time", "a time is expected.*got a temperature"),
    ("1 mm", "dimensionless", "a dimensionless number is expected.*got a length"),
])
def test_wrong_dimension_refused_naming_input_and_dimension(text, dimension, needle):
    with pytest.raises(ParameterError, match=rf"--opt = '{text}': {needle}"):
        parse_quantity(text, dimension, "--opt")


@pytest.mark.parametrize("text", ["abc", "13.3 furlongz", "mm", "", "1..2 m", "3 m m m ^"])
def test_garbage_refused_naming_it(text):
    with pytest.raises(ParameterError, match=rf"r = '{re.escape(text)}' is not a number.*a length"):
        parse_quantity(text, "length", "r")


def test_every_metadata_unit_has_a_dimension():
    for name, m in ValveDesign.field_info().items():
        assert METADATA_DIMENSIONS[m["unit"]] in DIMENSIONS, name


def test_set_with_unit_gives_the_same_size_result(capsys):
    assert _json(capsys, "size", "--set", "r=13.3mm") == _json(capsys, "size", "--set",
                                                                "r=0.0133")


def test_set_with_units_in_with_overrides():
    d = ValveDesign().with_overrides(["dPt=79bar", "Qs_nom=60L/min", "delta=3um",
                                      "mu=30 mPa s"])
    assert (d.dPt, d.Qs_nom, d.delta, d.mu) == (7.9e6, 1e-3, 3e-6, 0.03)


def test_set_wrong_dimension_exits_2_naming_the_dimension(capsys):
    assert main(["size", "--set", "r=13.3MPa"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
    assert "--set r" in lines[0] and "a length is expected" in lines[0]
    assert "got a pressure" in lines[0]


def test_set_garbage_exits_2(capsys):
    assert main(["size", "--set", "r=13.3 bananas"]) == 2
    assert "r = '13.3 bananas' is not a number" in capsys.readouterr().err


def test_qs_with_unit_gives_the_same_simulation(capsys):
    a = _json(capsys, "simulate", "--qs", "60L/min", "--t-end", "800ms")
    b = _json(capsys, "simulate", "--qs", "1e-3", "--t-end", "0.8")
    assert a["metrics"] == b["metrics"]


@pytest.mark.parametrize("argv, needle", [
    (("simulate", "--qs", "13mm"), "a flow is expected"),
    (("simulate", "--temperature", "5bar"), "a temperature is expected"),
    (("simulate", "--t-end", "1 m"), "a time is expected"),
    (("steady", "--load-pressure", "1 L"), "a pressure is expected"),
    (("simulate", "--qs=-60L/min"), "must be > 0"),
    (("simulate", "--qs", "lots"), "is not a number"),
])
def test_cli_options_refuse_wrong_units(capsys, argv, needle):
    assert main(list(argv)) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and needle in err and argv[1].split("=")[0] in err


def test_temperature_option_in_degc_and_kelvin(capsys):
    # 40 degC is the rated temperature: the same run bare, with degC and in kelvin
    runs = [_json(capsys, "steady", "--temperature", t) for t in ("40", "40degC", "313.15K")]
    assert runs[0] == runs[1] == runs[2]


def test_pressure_option_in_bar(capsys):
    assert _json(capsys, "steady", "--load-pressure", "79bar") == _json(
        capsys, "steady", "--load-pressure", "7.9e6")


def test_toml_string_with_unit_loads(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text('[design]\nr = "13.3 mm"\ndPt = "79bar"\nb = 1.35e-3\n')
    d = ValveDesign.from_toml(f)
    assert (d.r, d.dPt, d.b) == (0.0133, 7.9e6, 1.35e-3)


@pytest.mark.parametrize("value, needle", [
    ('"13.3 MPa"', "a length is expected.*got a pressure"),
    ('"big"', "is not a number"),
    ('"0.0133"', "is not a number.*TOML string"),  # a number is written as a number
])
def test_toml_bad_string_refused_naming_file_and_key(tmp_path, value, needle):
    f = tmp_path / "d.toml"
    f.write_text(f"r = {value}\n")
    with pytest.raises(InputFileError, match=rf"d\.toml.*r = .*{needle}"):
        ValveDesign.from_toml(f)
