"""``flowdivider compare`` (issue 13, part 3): designs side by side through one scenario.

What is proved: one design compared with itself gives identical columns (the
comparison treats every column alike); a design that differs only in ``r`` gives
different rows and names ``r`` as the one differing parameter, and ``--set`` of that
``r`` on both makes the columns identical again; repeated file stems are made unique; a
file that fails to load exits 2 with one ``error:`` line naming it; ``--out`` writes
the overlaid load-flow figure and the JSON; figure titles name the design, the
scenario and the spool angle.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.studies.compare import unique_names

# the quantities of the table that come from the run, the linearisation and the static
# steady state (one row each in the text, one key each in JSON)
RUN_KEYS = ("ess_percent", "ecu", "ecuss", "ecudy", "ecudy_percent", "settling_time",
            "pressure_loss")
DESIGN_KEYS = ("stable", "routh_hurwitz_stable", "spectral_abscissa", "simulation_stable",
               "steady", "dPt", "steady_pressure_loss", "static_ess_percent",
               "stick_band_percent")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def table3(tmp_path: Path) -> str:
    """The Table 3 design written as the commented template (``design template``)."""
    p = tmp_path / "table3.toml"
    p.write_text(ValveDesign().template_toml())
    return str(p)


@pytest.fixture()
def small_r(tmp_path: Path) -> str:
    """Table 3 with the spool radius 12 mm instead of 13.3 mm (a unit in the file)."""
    p = tmp_path / "small_r.toml"
    p.write_text('[design]\nr = "12 mm"\n')
    return str(p)


def _table_rows(text: str) -> list[list[str]]:
    """The side-by-side table's data rows, split on the two-space column gaps."""
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("quantity"))
    out = []
    for ln in lines[i + 2:]:
        if not ln.strip():
            break
        out.append([c.strip() for c in ln.split("  ") if c.strip()])
    return out


def test_a_design_against_itself_gives_identical_columns(table3, capsys):
    rc, out, err = run(capsys, "compare", table3, table3)
    assert rc == 0, err
    rows = _table_rows(out)
    assert len(rows) >= 15
    for r in rows:  # quantity, unit (may be empty), one value per design
        assert r[-1] == r[-2], r
    assert "the designs have the same parameters" in out
    # the dPt row is the design's parameter: 7.91 MPa (paper Table 3)
    assert ["dPt (design parameter)", "MPa", "7.91", "7.91"] in rows

    rc, out, _ = run(capsys, "compare", table3, table3, "--json")
    d = json.loads(out)
    a, b = d["designs"]
    assert (a["name"], b["name"]) == ("table3", "table3-2")  # the stem, made unique
    for k in DESIGN_KEYS:
        assert a[k] == b[k], k
    assert a["metrics"] == b["metrics"]
    assert d["differing_parameters"] == {}
    assert a["dPt"] == 7.91e6 and a["stable"] is True and a["ok"] is True


def test_a_changed_radius_gives_different_rows(table3, small_r, capsys):
    rc, out, err = run(capsys, "compare", table3, small_r, "--json")
    assert rc == 0, err
    d = json.loads(out)
    a, b = d["designs"]
    assert [x["name"] for x in d["designs"]] == ["table3", "small_r"]
    assert [x["file"] for x in d["designs"]] == [table3, small_r]
    # "12 mm" is 0.012 m exactly (units rounded to 15 digits, test_units.py)
    assert d["differing_parameters"] == {"r": [0.0133, 0.012]}
    # a 10 % smaller spool changes the bridges and the flow forces: the metrics move by
    # far more than the solver's relative tolerance (1e-6)
    for k in ("ess_percent", "ecudy", "settling_time"):
        assert abs(b["metrics"][k] / a["metrics"][k] - 1) > 1e-3, k
    assert b["stick_band_percent"] != a["stick_band_percent"]
    assert a["dPt"] == b["dPt"] == 7.91e6  # not changed: the same parameter in both

    rc, out, _ = run(capsys, "compare", table3, small_r)
    rows = _table_rows(out)
    assert ["r (design parameter)", "m", "0.0133", "0.012"] in rows
    ess = next(r for r in rows if r[0] == "%E_ss (Eq. 8)")
    assert ess[1] == "%" and ess[2] != ess[3]
    assert "design parameters that differ: r" in out


def test_set_applies_to_every_design(table3, small_r, capsys):
    # small_r differs from Table 3 only in r: --set r on both leaves nothing apart
    rc, out, err = run(capsys, "compare", table3, small_r, "--set", "r=12mm", "--json")
    assert rc == 0, err
    a, b = json.loads(out)["designs"]
    assert a["metrics"] == b["metrics"] and a["stick_band_percent"] == b["stick_band_percent"]


def test_unique_names_keep_firsts_and_skip_taken_names():
    # the second "a" cannot be "a-2": a file of that stem is in the list
    assert unique_names(["a", "a", "a-2", "b", "a"]) == ["a", "a-3", "a-2", "b", "a-4"]
    assert unique_names(["x", "y"]) == ["x", "y"]


@pytest.mark.parametrize(
    ("text", "needle"),
    [("r = [\n", "is not valid TOML"),
     ("rr = 0.01\n", "unknown design parameter 'rr'"),
     ('r = "5 bar"\n', "a length is expected"),
     (None, "file not found")],
    ids=["malformed", "unknown-key", "wrong-unit", "missing"],
)
def test_a_design_file_that_fails_to_load_exits_2_naming_it(table3, tmp_path, capsys,
                                                             text, needle):
    bad = tmp_path / "bad.toml"
    if text is not None:
        bad.write_text(text)
    rc, out, err = run(capsys, "compare", table3, str(bad), "--json")
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert str(bad) in lines[0] and needle in lines[0], lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize(("argv", "needle"), [
    (["--scenario", "nope"], "--scenario 'nope' is not one of"),
    (["--phi-frac", "150%"], "outside the accepted range (0, 1)"),
    (["--backend", "slow"], "--backend 'slow'"),
])
def test_bad_options_exit_2(table3, capsys, argv, needle):
    rc, out, err = run(capsys, "compare", table3, *argv)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error:") and needle in err, err


def test_out_writes_the_overlaid_figure_and_the_json(table3, small_r, tmp_path, capsys):
    out_dir = tmp_path / "cmp"
    rc, out, err = run(capsys, "compare", table3, small_r, "--phi-frac", "40%",
                       "--out", str(out_dir), "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["scenario_options"]["phi_frac"] == 0.4  # 40 % = 0.4 by definition
    png = out_dir / "load_flows.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert d["files"] == [str(png), str(out_dir / "comparison.json")]
    saved = json.loads((out_dir / "comparison.json").read_text())
    assert saved["designs"] == d["designs"]


def test_the_overlay_title_states_scenario_and_spool_angle(tmp_path):
    # the figure --out writes, as SVG: matplotlib's SVG keeps every text as a comment
    from flowdivider.plots.response import plot_load_flows
    from flowdivider.scenarios.named import get_scenario
    from flowdivider.studies.compare import compare_designs

    designs = [("table3", ValveDesign()), ("small_r", ValveDesign().with_values(r=0.012))]
    cmp = compare_designs(designs, get_scenario("ratio-step"), keep_series=True)
    svg = plot_load_flows([d.result for d in cmp.designs], cmp.names, tmp_path / "f.svg",
                          title=cmp.title())
    text = svg.read_text()  # ">" is escaped in the SVG comment
    assert "<!-- ratio-step scenario, phi/phi0 = 0.5 -&gt; 0.35, 2 designs -->" in text
    for name in ("table3", "small_r"):
        assert f"<!-- Q_L1, {name} -->" in text and f"<!-- Q_L2, {name} -->" in text


def test_response_png_title_names_the_design_and_spool_angle(tmp_path):
    # simulate --out writes response.png with plot_response's default title
    import flowdivider as fd
    from flowdivider.plots.response import design_label, plot_response

    assert design_label(ValveDesign()) == "Table 3 design"
    res = fd.simulate(ValveDesign().with_values(r=0.012), "ratio-step")
    text = plot_response(res, tmp_path / "response.svg").read_text()
    assert ("<!-- Table 3 with r = 0.012 m: ratio-step scenario, phi/phi0 = 0.5 -&gt; 0.35 "
            "(fast backend) -->") in text
    # the rig runs Table 3 on its own plumbing (Scenario.hardware): still "Table 3"
    rig = fd.simulate(ValveDesign(), "rig")
    text = plot_response(rig, tmp_path / "rig.svg").read_text()
    assert "<!-- Table 3 design: rig scenario, phi/phi0 = 0.5 (fast backend) -->" in text
