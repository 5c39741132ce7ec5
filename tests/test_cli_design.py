"""``flowdivider design template`` and ``design show``: the template round-trips and
documents every parameter; ``show`` resolves files and overrides; bad ``--out`` exits 2."""

from __future__ import annotations

import math
import tomllib

import pytest

from flowdivider.cli.design import engineering
from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from test_cli_foundation import run_cli, run_json  # the shared CLI helpers


def _blocks(text: str) -> dict[str, list[str]]:
    """Key -> the comment lines right above it (up to the blank line before)."""
    lines = text.splitlines()
    out = {}
    for i, line in enumerate(lines):
        if line and not line.startswith("#") and "=" in line:
            j = i
            while j > 0 and lines[j - 1].startswith("#"):
                j -= 1
            out[line.split("=", 1)[0].strip()] = lines[j:i]
    return out


# ------------------------------------------------------------------ template
def test_template_round_trips_to_the_paper_design(tmp_path, capsys):
    code, out, err = run_cli(capsys, "design", "template")
    assert code == 0 and err == ""
    path = tmp_path / "t.toml"
    path.write_text(out)
    # exact equality: every value is written with repr(), which reads back bit for bit
    assert ValveDesign.from_toml(path) == ValveDesign.paper_optimum()
    # and through --out, the same text
    f = tmp_path / "sub" / "valve.toml"
    assert main(["design", "template", "--out", str(f)]) == 0
    assert f.read_text() == out
    assert ValveDesign.from_toml(f) == ValveDesign.paper_optimum()


def test_template_documents_every_field(capsys):
    _, out, _ = run_cli(capsys, "design", "template")
    data = tomllib.loads(out)
    assert set(data) == {"design"}  # the one table a design file may hold
    info = ValveDesign.field_info()
    assert list(data["design"]) == [n for g in dict.fromkeys(m["group"] for m in
                                                             info.values())
                                    for n, m in info.items() if m["group"] == g]
    blocks = _blocks(out)
    for name, m in info.items():
        text = "\n".join(blocks[name])
        lo, hi = m["bounds"]
        rng = f"{'(' if m['low_open'] else '['}{lo:g}, {hi:g}{')' if m['high_open'] else ']'}"
        assert f"# {name}: {m['description']}" in text, name
        assert f"unit: {m['unit']}" in text, name
        assert f"default: {m['default']:.6g}" in text, name
        assert f"accepted range: {rng}" in text, name
        assert f"group: {m['group']}" in text, name
        assert f"source: {m['source']}" in text, name
    # the groups are section headers, in the order of the fields
    heads = [line[2:].split(":")[0] for line in out.splitlines()
             if line.startswith("# ") and ": " in line and line[2:].split(":")[0]
             in {"optimised", "fixed", "fluid", "operating", "assumed"}]
    assert heads == ["optimised", "fixed", "fluid", "operating", "assumed"]
    assert "SI" in out.splitlines()[2]


def test_template_of_a_changed_design_round_trips(tmp_path, capsys):
    d = ValveDesign().with_values(r=0.0121, b=1.1e-3, R_pilot=3.3e11, F_c=3.0)
    text = d.template_toml()
    path = tmp_path / "d.toml"
    path.write_text(text)
    assert ValveDesign.from_toml(path) == d
    assert d.to_toml(template=True) == text
    # the command with --set writes the same text
    code, out, _ = run_cli(capsys, "design", "template", "--set", "r=0.0121",
                           "--set", "b=1.1e-3", "--set", "R_pilot=3.3e11", "--set", "F_c=3.0")
    assert code == 0 and out == text
    # the defaults in the comments stay the paper's: r's block says 0.0133, the key 0.0121
    assert "default: 0.0133" in "\n".join(_blocks(text)["r"])
    assert "r = 0.0121  # [m]" in text


def test_template_json(tmp_path, capsys):
    res = run_json(capsys, "design", "template")
    assert res["parameters"] == len(ValveDesign.names())
    assert res["template"] == ValveDesign().template_toml()
    f = tmp_path / "v.toml"
    res = run_json(capsys, "design", "template", "--out", str(f))
    assert res == {"out": str(f), "parameters": len(ValveDesign.names())}


@pytest.mark.parametrize("case", ["exists", "directory", "under_file", "devnull"])
def test_template_bad_out_exits_2(case, tmp_path, capsys):
    f = tmp_path / "old.toml"
    f.write_text("r = 0.012\n")
    target = {"exists": f, "directory": tmp_path, "under_file": f / "x.toml",
              "devnull": "/dev/null"}[case]
    code, out, err = run_cli(capsys, "design", "template", "--out", str(target))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: --out")
    assert f.read_text() == "r = 0.012\n"  # nothing replaced
    if case == "exists":
        assert "--force" in err
        assert main(["design", "template", "--out", str(f), "--force"]) == 0
        assert ValveDesign.from_toml(f) == ValveDesign.paper_optimum()
    if case == "directory":
        assert "directory" in err


def test_design_needs_a_subcommand(capsys):
    code, _, err = run_cli(capsys, "design")
    assert code == 2 and err.startswith("error:")


# ------------------------------------------------------------------ show
def test_show_json_has_every_field(capsys):
    res = run_json(capsys, "design", "show")
    d = ValveDesign.paper_optimum().to_dict()
    assert res["design"] == d  # SI, exactly the dataclass values
    assert list(res["design"]) == ValveDesign.names()
    assert res["units"] == {k: m["unit"] for k, m in ValveDesign.field_info().items()}
    assert res["changed"] == []


def test_show_set_and_file_overrides(tmp_path, capsys):
    res = run_json(capsys, "design", "show", "--set", "r=0.012", "--set", "PoPt=0.9")
    assert res["design"]["r"] == 0.012 and res["design"]["PoPt"] == 0.9
    assert res["changed"] == ["r", "PoPt"]
    assert res["design"]["b"] == ValveDesign().b
    # a file, then --set on top of it
    f = tmp_path / "mine.toml"
    f.write_text("[design]\nb = 1.2e-3\nr = 0.011\n")
    res = run_json(capsys, "design", "show", "--design", str(f), "--set", "r=0.0125")
    assert (res["design"]["b"], res["design"]["r"]) == (1.2e-3, 0.0125)
    assert res["changed"] == ["r", "b"]
    assert str(f) in res["source"] and "r=0.0125" in res["source"]
    # text: the changed value is marked, engineering units beside SI
    code, out, _ = run_cli(capsys, "design", "show", "--set", "r=0.012")
    assert code == 0
    row = next(line for line in out.splitlines() if line.startswith("r "))
    assert "0.012 *" in row and "12 mm" in row and "spool radius" in row
    assert "r=0.012" in out.splitlines()[0]


def test_show_text_has_every_field_with_unit_and_meaning(capsys):
    code, out, err = run_cli(capsys, "design", "show")
    assert code == 0 and err == ""
    rows = {line.split()[0]: line for line in out.splitlines()[3:]}
    for name, m in ValveDesign.field_info().items():
        assert m["unit"] in rows[name] and m["description"] in rows[name], name
    # engineering units by hand: dPt 7.91e6 Pa = 7.91 MPa, delta 3e-6 m = 3 um,
    # Qs_nom 1e-3 m^3/s = 60 L/min, jet_angle 69 deg, mu 0.03 Pa s = 30 mPa s
    for name, also in [("dPt", "7.91 MPa"), ("delta", "3 um"), ("Qs_nom", "60 L/min"),
                       ("jet_angle", "69 deg"), ("mu", "30 mPa s"), ("beta", "1 GPa")]:
        assert also in rows[name], name


def test_engineering_units_by_hand():
    assert engineering(13.3e-3, "m") == "13.3 mm"
    assert engineering(7.91e6, "Pa") == "7.91 MPa"
    assert engineering(154e3, "Pa") == "0.154 MPa"
    assert engineering(1e3, "Pa") == "1 kPa"
    assert engineering(math.pi, "rad") == "180 deg"
    assert engineering(2e-5, "m^3") == "20 cm^3"
    assert engineering(0.886, "-") == "" and engineering(0.0, "m") == ""


@pytest.mark.parametrize("argv, words", [
    (["--set", "r=-1"], "r = -1"),
    (["--set", "nope=1"], "unknown design parameter"),
    (["--design", "/nonexistent/x.toml"], "--design"),
])
def test_show_bad_input_exits_2(argv, words, capsys):
    code, out, err = run_cli(capsys, "design", "show", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error:") and words in err
