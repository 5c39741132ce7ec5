"""Tests of ``flowdivider metrics`` (flowdivider.cli.metrics) through ``cli.main``.

The contract (design/interface.md): bad input exits 2 with exactly one stderr line that
starts with ``error:`` and names the problem (and, for files, the row); ``--json``
prints exactly one JSON object with the metric keys, SI units.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flowdivider.analysis.metrics import METRIC_KEYS, step_metrics
from flowdivider.cli.main import main
from flowdivider.units import LPM

QS = 5.0e-4  # m^3/s, about the paper's rig flow (Sec. 5)


def response(s=1.0, n=2001):
    # first-order recovery after a load step at 0.4 s (closed form in test_metrics.py)
    t = np.linspace(0.0, 1.0, n)
    tau = t - 0.4
    decay = np.where(tau >= 0, np.exp(-np.clip(tau, 0, None) / 0.01), 0.0)
    q1 = QS / 2 + 0.002 * QS * (tau >= 0) + s * 0.04 * QS * decay
    return t, q1, QS - q1


def write(path, t, q1, q2, factor=1.0, qs=None):
    cols = [t, q1 / factor, q2 / factor] + ([qs / factor] if qs is not None else [])
    header = "t,QL1,QL2" + (",Qs" if qs is not None else "")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="",
               fmt="%.17g")
    return str(path)


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_error_line(err, *needles):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error:"), err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert "Traceback" not in err


@pytest.fixture()
def good(tmp_path):
    return write(tmp_path / "good.csv", *response())


# ---------------------------------------------------------------------------------------
# bad input: exit 2, one error line naming the problem and the row
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("t,QL1\n0,1\n1,1\n2,1\n", ("missing column 'QL2'", "line 1")),
        ("t,QL1,QL2\n0,1,1\n0.5,1,oops\n1,1,1\n", ("QL2 = 'oops' is not a number",
                                                 "line 3 (data row 2)")),
        ("t,QL1,QL2\n0,1,1\n0.5,nan,1\n1,1,1\n", ("QL1 = 'nan' is not finite",
                                                "line 3 (data row 2)")),
        ("t,QL1,QL2\n0,1,1\n0.5,1,1\n0.5,1,1\n1,1,1\n", ("not greater than the previous",
                                                       "strictly increasing",
                                                       "line 4 (data row 3)")),
        ("t,QL1,QL2\n0,1,1\n1,1,1\n", ("at least 3",)),
    ],
    ids=["missing-column", "non-numeric", "non-finite", "time-not-increasing", "too-short"],
)
def test_malformed_file_exit_2(tmp_path, capsys, text, needles):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    rc, out, err = run(capsys, "metrics", str(p), "--step-time", "0.4")
    assert rc == 2
    assert out == ""
    assert_one_error_line(err, str(p), *needles)


@pytest.mark.parametrize("step", ["1.5", "-0.2", "0.9"])
def test_step_time_outside_the_record_exit_2(good, capsys, step):
    # the record is [0, 1] s and t_cum = 0.2 s must follow the step: accepted [0, 0.8] s
    rc, out, err = run(capsys, "metrics", good, "--step-time", step, "--json")
    assert rc == 2 and out == ""
    assert_one_error_line(err, good, f"--step-time = {float(step):g} s is outside",
                          "[0, 0.8] s")


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (("--band", "1.5"), ("--band = 1.5", "(0, 1)")),
        (("--unit", "furlong/h"), ("flow unit 'furlong/h' is not known",)),
        (("--t-cum", "5"), ("--t-cum = 5 s is longer than the record",)),
        (("--t-cum", "0"), ("--t-cum",)),
        (("--phi-frac", "0.3", "--flow-ratio", "2"), ("not allowed with argument",)),
        (("--phi-frac", "2"), ("outside the accepted range [0, 1]",)),
        (("--step-time", "0.4"), ("--step-time given 2 times for 1 file;",)),
    ],
)
def test_bad_options_exit_2(good, capsys, extra, needles):
    rc, out, err = run(capsys, "metrics", good, "--step-time", "0.4", *extra)
    assert rc == 2 and out == ""
    assert_one_error_line(err, *needles)


def test_missing_file_exit_2(tmp_path, capsys):
    p = str(tmp_path / "absent.csv")
    rc, _, err = run(capsys, "metrics", p, "--step-time", "0.4")
    assert rc == 2
    assert_one_error_line(err, p, "file not found")


def test_unsteady_record_exit_2_or_allowed(tmp_path, capsys):
    t, q1, q2 = response()
    osc = 0.01 * QS * np.sin(2 * np.pi * 30 * t) * (t > 0.4)
    p = write(tmp_path / "osc.csv", t, q1 + osc, q2 - osc)
    rc, _, err = run(capsys, "metrics", p, "--step-time", "0.4")
    assert rc == 2
    # the message names the command's flag, not the Python argument (issue 10)
    assert_one_error_line(err, "not steady", "--allow-unsteady")
    assert "require_steady" not in err
    rc, out, _ = run(capsys, "metrics", p, "--step-time", "0.4", "--allow-unsteady", "--json")
    assert rc == 0 and json.loads(out)["steady"] is False


def test_a_slowly_drifting_record_is_refused(tmp_path, capsys):
    """Issue 10: a drift that would move %E_ss by 0.01 points is caught.  The flows
    settle inside the band (so the band test alone passes) but QL1 keeps creeping by
    0.01 % of Qs over the 0.6 s after the step: %E_ss (Eq. 8, both branches) moves by
    0.02 points over the record, so the projected drift (steadiness.py) is 0.02 points,
    four times DRIFT_TOL: refused naming --allow-unsteady, accepted with the flag."""
    t, q1, q2 = response()
    creep = 1e-4 * QS * np.clip(t - 0.4, 0.0, None) / 0.6
    p = write(tmp_path / "creep.csv", t, q1 + creep, q2 - creep)
    rc, _, err = run(capsys, "metrics", p, "--step-time", "0.4")
    assert rc == 2
    assert_one_error_line(err, "not steady", "drifts", "--allow-unsteady")
    rc, out, _ = run(capsys, "metrics", p, "--step-time", "0.4", "--allow-unsteady", "--json")
    d = json.loads(out)
    assert rc == 0 and d["steady"] is False
    assert d["steadiness"]["ess_drift"] == pytest.approx(0.02, rel=1e-6)


# ---------------------------------------------------------------------------------------
# good input
# ---------------------------------------------------------------------------------------


def test_json_has_the_metric_keys_in_si(good, capsys):
    rc, out, err = run(capsys, "metrics", good, "--step-time", "0.4", "--json")
    assert rc == 0, err
    assert len(out.strip().splitlines()) == 1
    d = json.loads(out)
    assert set(METRIC_KEYS) <= set(d)
    t, q1, q2 = response()
    ref = step_metrics(t, q1, q2, 0.4).to_dict()
    for k in METRIC_KEYS:
        assert d[k] == pytest.approx(ref[k], rel=1e-12, abs=1e-18), k
    # closed form (test_metrics.py): %E_ss = 2 * 0.2 % = 0.4 %, t_s = T ln(0.08/0.005)
    assert d["ess_percent"] == pytest.approx(0.4, rel=1e-6)
    assert d["settling_time"] == pytest.approx(0.01 * math.log(16.0), rel=1e-3)


def test_lpm_file_gives_the_same_metrics_as_si(tmp_path, capsys):
    t, q1, q2 = response()
    si = write(tmp_path / "si.csv", t, q1, q2, qs=np.full(t.size, QS))
    lpm = write(tmp_path / "lpm.csv", t, q1, q2, factor=LPM, qs=np.full(t.size, QS))
    rc, out_si, _ = run(capsys, "metrics", si, "--step-time", "0.4", "--json")
    assert rc == 0
    rc, out_lpm, _ = run(capsys, "metrics", lpm, "--step-time", "0.4", "--unit", "L/min",
                         "--json")
    assert rc == 0
    a, b = json.loads(out_si), json.loads(out_lpm)
    for k in METRIC_KEYS + ("q_l1ss", "q_l2ss", "qs_ss"):
        # values written with 17 digits; L/min <-> m^3/s round trip is exact to ~1e-15
        assert b[k] == pytest.approx(a[k], rel=1e-9, abs=1e-18), k
    # --qs is in the file's unit too: 30 L/min == 5e-4 m^3/s
    rc, out_q, _ = run(capsys, "metrics", lpm, "--step-time", "0.4", "--unit", "L/min",
                       "--qs", "30", "--json")
    assert json.loads(out_q)["qs_ss"] == pytest.approx(QS, rel=1e-12)


def test_text_output_and_options(good, capsys):
    rc, out, _ = run(capsys, "metrics", good, "--step-time", "0.4", "--t-cum", "0.3",
                     "--band", "0.01", "--flow-ratio", "1")
    assert rc == 0
    assert "%E_ss (Eq. 8)" in out and "E_CUDY (Eq. 12)" in out and " L " in out
    rc, out, _ = run(capsys, "metrics", good, "--step-time", "0.4", "--t-cum", "0.3",
                     "--band", "0.01", "--ss-window", "0.1", "--json")
    d = json.loads(out)
    assert d["t_cum"] == 0.3 and d["band"] == 0.01 and d["ss_window"] == 0.1


def test_several_files_report_repeatability(tmp_path, capsys):
    files = [write(tmp_path / f"r{i}.csv", *response(s)) for i, s in enumerate((0.9, 1.0, 1.2))]
    png = tmp_path / "fig11.png"
    rc, out, err = run(capsys, "metrics", *files, "--step-time", "0.4", "--json",
                       "--plot", str(png))
    assert rc == 0, err
    d = json.loads(out)
    assert [r["file"] for r in d["runs"]] == files
    for k in METRIC_KEYS:
        vals = np.array([r[k] for r in d["runs"]])
        assert d[k] == pytest.approx(vals.mean(), rel=1e-12, abs=1e-18)
        assert d["mean"][k] == d[k]
        assert d["std"][k] == pytest.approx(vals.std(ddof=1), rel=1e-9, abs=1e-15)
    assert d["std"]["ecudy"] > 0
    assert d["repeatability"]["recordings"] == 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and d["plot"] == str(png)
    # one step time per file
    rc, out, _ = run(capsys, "metrics", *files, "--step-time", "0.4", "--step-time", "0.4",
                     "--step-time", "0.4")
    assert rc == 0 and "3 recordings" in out


def test_plot_one_file_svg(good, tmp_path, capsys):
    svg = tmp_path / "fig6.svg"
    rc, out, _ = run(capsys, "metrics", good, "--step-time", "0.4", "--plot", str(svg))
    assert rc == 0 and "figure:" in out
    assert "<svg" in svg.read_text()[:2000]


# ---- issue 12, item 7 through the command: one error line naming the file and the rule


def test_lone_sample_after_the_step_exit_2(tmp_path, capsys):
    # samples to 0.398 s and one at 0.919 s, step at 0.4 s: old exit 0, steady: true
    t = np.r_[np.linspace(0.0, 0.398, 200), 0.919]
    q1 = np.full(t.size, QS / 2)
    p = write(tmp_path / "gap.csv", t, q1, QS - q1)
    for extra in ((), ("--allow-unsteady",)):
        rc, out, err = run(capsys, "metrics", p, "--step-time", "0.4", *extra)
        assert rc == 2 and out == ""
        assert_one_error_line(err, p, "too few samples after the step", "at least 3")
        assert err.count(p) == 1  # named once, not "file: file: ..."


def test_all_flows_1e308_exit_2_one_line(tmp_path, capsys):
    # old behaviour: eleven overflow warnings on stderr and "drifts by nan"
    t = np.linspace(0.0, 1.0, 201)
    big = np.full(t.size, 1e308)
    for qs in (None, big):
        p = write(tmp_path / "big.csv", t, big, big, qs=qs)
        rc, out, err = run(capsys, "metrics", p, "--step-time", "0.4")
        if qs is None:  # the sum QL1 + QL2 overflows: refused on reading
            assert rc == 2 and out == ""
            assert_one_error_line(err, p, "values too large", "overflow")
        else:  # with a Qs column nothing overflows: a finite answer, no warning
            assert rc == 0 and "Warning" not in err and "nan" not in out


@pytest.mark.parametrize("v_end, ok", [(0.0, True), (1e-6, False)])
def test_a_spool_speed_column_adds_the_at_rest_check(tmp_path, capsys, v_end, ok):
    # A file with a v column (simulate --out writes one) is steady only if the spool is
    # at rest at its end (simulation.steadiness: |v| <= 1e-9 m/s), as simulate judges it;
    # the same flows without the column pass on the drift check alone.
    t, q1, q2 = response()
    v = np.where(t > 0.4, v_end, 0.0)
    path = tmp_path / "with_v.csv"
    np.savetxt(path, np.column_stack([t, q1, q2, v]), delimiter=",", header="t,QL1,QL2,v",
               comments="", fmt="%.17g")
    rc, out, err = run(capsys, "metrics", str(path), "--step-time", "0.4", "--json")
    if ok:
        assert rc == 0 and json.loads(out)["steady"] is True
    else:
        assert rc == 2
        assert_one_error_line(err, "with_v.csv", "spool still moves", "--allow-unsteady")
        rc, out, _ = run(capsys, "metrics", write(tmp_path / "no_v.csv", t, q1, q2),
                         "--step-time", "0.4", "--json")
        assert rc == 0 and json.loads(out)["steady"] is True


def test_several_files_plot_one_line_per_recording_with_the_mean(tmp_path, capsys):
    # issue 13 part 3: repeats of one test keep their meaning (mean and spread) and the
    # figure shows each recording, labelled by its file name, with the mean.  matplotlib's
    # SVG keeps every text (title, legend labels) as a comment.
    files = [write(tmp_path / f"r{i}.csv", *response(s)) for i, s in enumerate((0.9, 1.0, 1.2))]
    svg = tmp_path / "rep.svg"
    rc, out, err = run(capsys, "metrics", *files, "--step-time", "0.4", "--plot", str(svg))
    assert rc == 0, err
    text = svg.read_text()
    for name in ("r0.csv", "r1.csv", "r2.csv"):  # one legend entry per file, by name
        assert f"<!-- {name} -->" in text, name
    assert "<!-- mean $Q_{L1}$ -->" in text and "<!-- mean $Q_{L2}$ -->" in text
    assert "3 recordings superimposed" in text


def test_recordings_of_the_same_file_name_are_labelled_by_path():
    from flowdivider.plots.metrics_plots import recording_labels

    assert recording_labels(["a/run.csv", "b/run.csv", "c/other.csv"]) == [
        "a/run.csv", "b/run.csv", "other.csv"]
    assert recording_labels(["_x.csv"]) == [" _x.csv"]  # "_" would hide it in a legend
