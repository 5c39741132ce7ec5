"""ValveDesign: the paper's Table 3, TOML files, overrides, and refused inputs."""

from __future__ import annotations

import dataclasses
import math

import pytest

from flowdivider.design import HOQ_PARAMETERS, OPTIMISED, ValveDesign, parameter_table_markdown
from flowdivider.errors import InputFileError, ParameterError
from flowdivider.units import MM, MPA


def test_paper_optimum_is_table3_and_the_fixed_values():
    # paperdata stores Table 3 and the Sec. 4 fixed values (delta = 3 um, t_rim = 0.8 mm,
    # "supplied by the intended manufacturer") apart from design.py's defaults, so a
    # default that drifts from the paper fails here.  Both are SI, printed to 3 digits:
    # exact equality is the right test.
    from flowdivider.studies.paperdata import FIXED, TABLE3

    d = ValveDesign.paper_optimum()
    assert set(TABLE3) == set(OPTIMISED)
    for name, value in {**TABLE3, **FIXED}.items():
        assert getattr(d, name) == pytest.approx(value, rel=1e-12), name
    # the paper's text again, in its printed units: r 13.3 mm, b 1.35 mm, dPt 7.91 MPa,
    # PoPt 0.886, Fo 0.421 (Table 3); delta 3 um, t_rim 0.8 mm (Sec. 4)
    printed = {"r": (13.3, MM), "b": (1.35, MM), "dPt": (7.91, MPA), "PoPt": (0.886, 1.0),
               "Fo": (0.421, 1.0), "delta": (3.0, 1e-6), "trim": (0.8, MM)}
    for name, (value, unit) in printed.items():
        assert getattr(d, name) == pytest.approx(value * unit, rel=1e-12), name
    # the standard test's nominal point (Sec. 4): 1e-3 m^3/s (60 L/min), both loads 10 MPa
    assert d.Qs_nom == pytest.approx(1e-3, rel=1e-12)
    assert d.PL_nom == pytest.approx(10e6, rel=1e-12)
    assert d == ValveDesign()
    assert OPTIMISED == ("r", "b", "dPt", "PoPt", "Fo")
    assert set(HOQ_PARAMETERS) == set(OPTIMISED) | {"delta", "trim"}


def test_paper_optimum_operating_point_by_hand():
    # quantities derived from Table 3 by hand, so a wrong unit or a swapped field in the
    # design shows: fixed-orifice drop P_o = PoPt dPt = 0.886 x 7.91 MPa = 7.00826 MPa,
    # variable-orifice drop 0.114 x 7.91 MPa = 0.90174 MPa, supply pressure at the
    # nominal point 10 + 7.91 = 17.91 MPa, spool end area pi r^2 = pi (13.3 mm)^2 =
    # 5.5572e-4 m^2, branch flow Q_s/2 = 5e-4 m^3/s.
    from flowdivider.sizing import size_design

    s = size_design(ValveDesign.paper_optimum())
    assert s.dP_o == pytest.approx(7.00826e6, rel=1e-12)
    assert s.dP_v == pytest.approx(0.90174e6, rel=1e-9)
    assert s.Ps_nom == pytest.approx(17.91e6, rel=1e-12)
    assert s.A_e == pytest.approx(5.55716e-4, rel=1e-5)
    assert s.Q_branch == pytest.approx(5e-4, rel=1e-12)


def test_every_field_documented():
    info = ValveDesign.field_info()
    for name, m in info.items():
        assert m["unit"] and m["description"] and m["source"], name
    table = parameter_table_markdown()
    for name in info:
        assert f"`{name}`" in table


def test_docs_parameter_table_is_generated_from_the_metadata():
    # docs/model.md embeds the output of `python -m flowdivider.design`; they must agree.
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "model.md"
    assert parameter_table_markdown() in doc.read_text()


def test_frozen_and_replace():
    d = ValveDesign()
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.r = 0.01  # type: ignore[misc]
    assert dataclasses.replace(d, r=0.012).r == 0.012
    with pytest.raises(ParameterError, match="r = -0.012"):
        dataclasses.replace(d, r=-0.012)


def test_toml_round_trip(tmp_path):
    d = ValveDesign().with_values(r=0.0121, b=1.1e-3, PoPt=0.8, phi0=2.5, F_c=3.0)
    path = tmp_path / "design.toml"
    d.to_toml(path)
    back = ValveDesign.from_toml(path)
    assert back == d  # repr() of floats round-trips exactly
    # the default design round-trips too, and the text carries the units
    text = ValveDesign().to_toml()
    assert "[design]" in text and "# [m] spool radius" in text


def test_toml_partial_file_keeps_defaults(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text("r = 0.012\nFo = 0.5\n")  # flat, without [design]
    d = ValveDesign.from_toml(path)
    assert d.r == 0.012 and d.Fo == 0.5 and d.b == ValveDesign().b
    path.write_text("[design]\nb = 1.2e-3\n")
    assert ValveDesign.from_toml(path).b == 1.2e-3


def test_with_overrides():
    d = ValveDesign().with_overrides(["r=0.012", " PoPt = 0.9 ", "n_notch=6"])
    assert (d.r, d.PoPt, d.n_notch) == (0.012, 0.9, 6.0)
    assert ValveDesign().with_overrides([]) == ValveDesign()
    assert ValveDesign().with_overrides(None) == ValveDesign()


@pytest.mark.parametrize("name, value, accepted", [
    ("PoPt", 0.0, "(0, 1)"), ("PoPt", 1.0, "(0, 1)"), ("PoPt", 1.2, "(0, 1)"),
    ("PoPt", -0.1, "(0, 1)"),
    ("Fo", 0.0, "(0, 1]"), ("Fo", 1.01, "(0, 1]"),
    ("r", -0.01, "(0, 0.1]"), ("b", 0.0, "(0, 0.02]"), ("delta", -3e-6, "(0, 0.001]"),
    ("trim", -1e-3, "(0, 0.05]"), ("dPt", -1e6, "(0, 1e+08]"), ("mass", 0.0, "(0, 100]"),
])
def test_out_of_range_refused_with_name_and_range(name, value, accepted):
    with pytest.raises(ParameterError) as e:
        ValveDesign().with_values(**{name: value})
    msg = str(e.value)
    assert msg.startswith(f"{name} = ") and accepted in msg


def test_boundary_values_accepted():
    assert ValveDesign().with_values(Fo=1.0).Fo == 1.0  # Fo in (0, 1]
    assert ValveDesign().with_values(PoPt=0.999).PoPt == 0.999


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "nan", "inf"])
def test_non_finite_refused(value):
    with pytest.raises(ParameterError, match="r = .*finite"):
        ValveDesign().with_values(r=value)


@pytest.mark.parametrize("value", ["abc", "", True, [1.0]])
def test_non_numbers_refused(value):
    with pytest.raises(ParameterError, match="r = .*not a number"):
        ValveDesign().with_values(r=value)


def test_unknown_name_refused():
    with pytest.raises(ParameterError, match="unknown design parameter 'nosuch'"):
        ValveDesign().with_values(nosuch=1.0)
    with pytest.raises(ParameterError, match="unknown design parameter 'nosuch'"):
        ValveDesign().with_overrides(["nosuch=1"])


def test_malformed_override_refused():
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        ValveDesign().with_overrides(["r"])


def test_cross_field_checks():
    with pytest.raises(ParameterError, match="F_s"):
        ValveDesign().with_values(F_s=2.0)  # below F_c = 8 N
    with pytest.raises(ParameterError, match="h_g"):
        ValveDesign().with_values(h_g=2e-3)  # deeper than b = 1.35 mm
    with pytest.raises(ParameterError, match="Fo_mode"):
        ValveDesign().with_values(Fo_mode=0.5)


def test_missing_file_refused(tmp_path):
    path = tmp_path / "missing.toml"
    with pytest.raises(InputFileError, match="missing.toml.*cannot be read"):
        ValveDesign.from_toml(path)


@pytest.mark.parametrize("text, match", [
    ("r = [\n", "not valid TOML"),
    ("r = 0.012\nr = 0.013\n", "not valid TOML"),  # duplicate key
    ("nosuch = 1.0\n", "unknown design parameter 'nosuch'"),
    ("r = 'big'\n", "r = 'big' is not a number"),
    ("PoPt = 1.5\n", "PoPt = 1.5 is outside"),
    ("[other]\nr = 0.01\n", "unexpected table"),
    ("design = 3\n", r"\[design\] must be a table"),
])
def test_malformed_file_refused_naming_the_file(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputFileError, match=match) as e:
        ValveDesign.from_toml(path)
    assert "bad.toml" in str(e.value)
    assert isinstance(e.value, ParameterError)  # the CLI maps both to exit 2


def test_with_values_is_dataclasses_replace():
    """``with_values`` checks only the changed fields and the relations between fields
    (the others kept their checked values): the same design, or the same refusal, as
    ``dataclasses.replace`` (which re-checks everything), for random values of random
    fields inside, at and beyond their bounds; a subclass with its own checks gets them."""
    import random

    rnd = random.Random(7)
    base = ValveDesign()
    names = ValveDesign.names()
    info = ValveDesign.field_info()
    for _ in range(400):
        changes = {}
        for name in rnd.sample(names, rnd.randint(1, 4)):
            lo, hi = info[name]["bounds"]
            lo = max(lo, -1e9)
            hi = min(hi, 1e9)
            changes[name] = rnd.choice([lo, hi, lo + (hi - lo) * rnd.random(),
                                        hi + abs(hi - lo) * 0.5, lo - abs(hi - lo) * 0.5,
                                        getattr(base, name) * rnd.uniform(0.5, 2.0)])
        try:
            want = dataclasses.replace(base, **changes)
        except ParameterError as exc:
            with pytest.raises(ParameterError) as got:
                base.with_values(**changes)
            assert str(got.value) == str(exc)
            continue
        got = base.with_values(**changes)
        assert got == want and got.__dict__ == want.__dict__ and hash(got) == hash(want)
        assert all(type(v) is float for v in got.__dict__.values())

    @dataclasses.dataclass(frozen=True)
    class Strict(ValveDesign):
        def __post_init__(self) -> None:
            super().__post_init__()
            if self.r != ValveDesign().r:
                raise ParameterError("this shop makes one spool radius only")

    with pytest.raises(ParameterError, match="this shop"):
        Strict().with_values(r=0.0132)
