"""``flowdivider simulate``: the interface's JSON keys for every scenario, the files
under ``--out``, and bad input refused with exit 2 and one ``error:`` line."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from flowdivider.cli.main import main

METRIC_KEYS = ("ess_percent", "ess_conventional_percent", "ecu", "ecuss", "ecudy",
               "ecudy_percent", "ecuss_percent", "settling_time", "t_cum", "pressure_loss")
STATE_KEYS = ("QL1", "QL2", "PL1", "PL2", "Ps", "x")


@pytest.mark.parametrize("scenario", ["standard", "rig", "ratio-step"])
def test_json_has_metrics_initial_final_stable(scenario, capsys):
    assert main(["simulate", "--scenario", scenario, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in METRIC_KEYS:
        assert isinstance(d["metrics"][k], float), k
    for part in ("initial", "final"):
        for k in STATE_KEYS:
            assert isinstance(d[part][k], float), (part, k)
    assert d["stable"] is True


def test_out_writes_timeseries_metrics_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--out", str(out), "--ideal"]) == 0
    capsys.readouterr()
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    for col in ("t", "QL1", "QL2", "Ps", "PL1", "PL2", "x", "Qs", "phi_frac"):
        assert col in header
    m = json.loads((out / "metrics.json").read_text())
    assert m["metrics"]["ess_percent"] < 0.05  # ideal valve: bridge bypass only
    assert (out / "response.png").stat().st_size > 10_000


def test_rig_runs_the_design_given_on_the_command_line(capsys):
    # the rig's plumbing volumes and pilot line follow the simulated design (scenario
    # factors, not values frozen from another design): the CLI with --set equals the
    # library call on the same design, and differs from the default design's run
    import flowdivider as fd

    argv = ["simulate", "--scenario", "rig", "--set", "V_s=1e-4", "--set", "r=0.012",
            "--json"]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)["metrics"]
    d = fd.ValveDesign().with_values(V_s=1e-4, r=0.012)
    ref = fd.simulate(d, fd.rig_test()).metrics
    default = fd.simulate(fd.ValveDesign(), fd.rig_test()).metrics
    for k in ("ess_percent", "ecudy", "settling_time"):
        assert got[k] == pytest.approx(ref[k], rel=1e-12, abs=1e-15), k
    assert got["ess_percent"] != pytest.approx(default["ess_percent"], rel=1e-3)


@pytest.mark.parametrize("argv, needle", [
    (["--scenario", "nosuch"], "scenario"),
    (["--phi-frac", "1.5"], "phi_frac"),
    (["--phi-frac", "nan"], "finite"),
    (["--backend", "gpu"], "backend"),
    (["--dp-fixed", "4e5"], "rig"),
    (["--set", "PoPt=1.5"], "PoPt"),
    (["--without", "magic"], "effect"),
    (["--scenario", "rig", "--dp-l", "9e6"], "dP_L"),
])
def test_bad_input_exit_2(argv, needle, capsys):
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert needle.lower() in err[0].lower()


def test_example_script_runs(tmp_path):
    """examples/standard_test.py (issue 3: an example that runs the standard test and
    writes its plot)."""
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "standard_test.py"
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "E_ss" in proc.stdout
    assert (tmp_path / "standard_test.png").stat().st_size > 10_000


def test_simulated_timeseries_round_trips_through_metrics(tmp_path, capsys):
    """A user's natural workflow: ``simulate --out`` then ``metrics timeseries.csv``
    recomputes the same metrics from the exported file (to the CSV's 10 digits)."""
    out = tmp_path / "run"
    assert main(["simulate", "--out", str(out), "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)["metrics"]
    assert main(["metrics", str(out / "timeseries.csv"), "--step-time", "0.4", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for k in ("ess_percent", "ecu", "ecuss", "ecudy", "settling_time"):
        assert rec[k] == pytest.approx(sim[k], rel=1e-5, abs=1e-12), k


def test_t_end_fixes_the_record_and_an_unsteady_one_says_so(capsys):
    """Issue 10: --t-end fixes the record.  Table 4 row 1 cut at 3 s is still sliding
    (tests/test_steadiness.py), so the text has a NOT STEADY line that names --t-end and
    the JSON has metrics.steady false; without --t-end the run ends when steady."""
    argv = ["simulate", "--scenario", "rig", "--dp-fixed", "154e3", "--dp-l", "1630e3"]
    assert main([*argv, "--t-end", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    bad = [ln for ln in lines if ln.startswith("NOT STEADY")]
    assert len(bad) == 1 and "--t-end" in bad[0] and "spool still moves" in bad[0]
    assert main([*argv, "--t-end", "3", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["metrics"]["steady"] is False and d["steadiness"]["steady"] is False
    assert d["record"] == {"t_end": 3.0, "fixed": True, "limit": 3.0}
    assert d["scenario_options"]["t_end"] == 3.0
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["metrics"]["steady"] is True and d["record"]["t_end"] > 3.0
    assert d["record"]["fixed"] is False


def test_temperature_is_a_condition_of_the_run(capsys):
    """--temperature C reaches the scenario (degC) and never re-sizes the design: the
    initial load pressures stay at 10 MPa (the orifices are sized per run for that) and
    the library call with the same scenario option gives the same metrics."""
    import flowdivider as fd

    assert main(["simulate", "--temperature", "80", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["scenario_options"]["temperature"] == 80.0
    ref = fd.simulate(None, fd.standard_test(temperature=80.0)).metrics
    assert d["metrics"]["ess_percent"] == pytest.approx(ref["ess_percent"], rel=1e-12)
    assert main(["simulate", "--temperature", "500"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "temperature" in err[0]


def test_eq7_shown_only_at_50_50_or_labelled(capsys):
    """Eq. 7 is the conventional (50:50) divider's error: at phi_frac 0.5 its line is
    "%E_ss conventional (Eq. 7)"; at 0.3 it is labelled as the 50:50 error, not an
    error at this ratio; --json keeps the key in both cases."""
    assert main(["simulate", "--t-end", "1"]) == 0
    text = capsys.readouterr().out
    assert "%E_ss conventional (Eq. 7)" in text
    assert main(["simulate", "--phi-frac", "0.3", "--t-end", "1"]) == 0
    text = capsys.readouterr().out
    assert "%E_ss conventional (Eq. 7)" not in text
    assert "conventional 50:50" in text and "not an error at this ratio" in text
    assert main(["simulate", "--phi-frac", "0.3", "--t-end", "1", "--json"]) == 0
    assert "ess_conventional_percent" in json.loads(capsys.readouterr().out)["metrics"]


def test_a_valve_driven_far_beyond_its_size_is_flagged(capsys):
    """A design sized for 2 L/min in the standard test (the paper's 60 L/min source):
    the supply pressure climbs to thousands of bar, far above the 100 MPa of any
    hydraulic circuit (``PLAUSIBLE["pressure"]``), and the output says so and why; the
    paper's valve at its own flow gets no such warning."""
    assert main(["simulate", "--set", "Qs_nom=2L/min", "--t-end", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "supply pressure reaches" in out["pressure_warning"]
    assert "Qs = 60 L/min" in out["pressure_warning"] and "Qs_nom = 2 L/min" in (
        out["pressure_warning"])
    assert main(["simulate", "--set", "Qs_nom=2L/min", "--t-end", "1"]) == 0
    assert "WARNING: the supply pressure reaches" in capsys.readouterr().out
    assert main(["simulate", "--t-end", "1", "--json"]) == 0
    assert "pressure_warning" not in json.loads(capsys.readouterr().out)
