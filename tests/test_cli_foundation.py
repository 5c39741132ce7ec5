"""``flowdivider ratio`` and ``flowdivider size``: outputs, JSON keys, refused inputs."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.sizing import Sizing, size_design


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv: str) -> dict:
    code, out, err = run_cli(capsys, *argv, "--json")
    assert code == 0, err
    assert out.count("\n") == 1  # exactly one JSON object on stdout
    return json.loads(out)


# ------------------------------------------------------------------ ratio
def test_ratio_default_is_the_table(capsys):
    code, out, err = run_cli(capsys, "ratio")
    assert code == 0 and err == ""
    assert "Eq. 6" in out and "Q_L1/Q_L2" in out
    # 19 rows from 0.05 to 0.95, e.g. phi/phi0 = 0.20 -> ratio 2, split 66.7 : 33.3
    assert "0.05" in out and "0.95" in out
    assert any(line.startswith("0.20") and " 2 " in line and "66.7 : 33.3" in line
               for line in out.splitlines())
    res = run_json(capsys, "ratio")
    assert res == run_json(capsys, "ratio", "--table")
    rows = res["rows"]
    assert [r["phi_frac"] for r in rows] == pytest.approx([0.05 * i for i in range(1, 20)])
    for r in rows:
        assert r["flow_ratio"] == pytest.approx(math.sqrt(1 / r["phi_frac"] - 1), rel=1e-12)
        assert r["q1"] + r["q2"] == pytest.approx(1e-3, rel=1e-12)


def test_ratio_phi_frac(capsys):
    res = run_json(capsys, "ratio", "--phi-frac", "0.2")
    assert {"phi_frac", "flow_ratio", "q1", "q2"} <= set(res)
    # Eq. 6: sqrt(1/0.2 - 1) = 2; 60 L/min split 40 : 20 L/min
    assert res["flow_ratio"] == pytest.approx(2.0, rel=1e-12)
    assert res["q1"] == pytest.approx(2e-3 / 3) and res["q2"] == pytest.approx(1e-3 / 3)
    res = run_json(capsys, "ratio", "--phi-frac", "0.1", "--cda-ratio", "0.5", "--qs", "2e-3")
    assert res["flow_ratio"] == pytest.approx(1.5, rel=1e-12)  # 0.5 sqrt(9)
    assert res["q1"] == pytest.approx(2e-3 * 0.6) and res["q2"] == pytest.approx(2e-3 * 0.4)
    code, out, _ = run_cli(capsys, "ratio", "--phi-frac", "0.2")
    assert code == 0 and "Q_L1/Q_L2 = 2" in out and "40 L/min" in out


def test_ratio_at_the_end_of_the_groove(capsys):
    # phi = 0: all the flow to branch 1; the infinite ratio is null in JSON, not NaN
    res = run_json(capsys, "ratio", "--phi-frac", "0")
    assert res["flow_ratio"] is None and res["q1"] == 1e-3 and res["q2"] == 0.0
    res = run_json(capsys, "ratio", "--phi-frac", "1")
    assert res["flow_ratio"] == 0.0 and res["q2"] == pytest.approx(1e-3)


def test_ratio_inverse(capsys):
    res = run_json(capsys, "ratio", "--flow-ratio", "2")
    assert {"phi_frac", "flow_ratio"} <= set(res)
    assert res["phi_frac"] == pytest.approx(0.2, rel=1e-12)  # 1/(1 + 2^2)
    res = run_json(capsys, "ratio", "--flow-ratio", "4", "--cda-ratio", "2")
    assert res["phi_frac"] == pytest.approx(0.2, rel=1e-12)
    back = run_json(capsys, "ratio", "--phi-frac", repr(res["phi_frac"]), "--cda-ratio", "2")
    assert back["flow_ratio"] == pytest.approx(4.0, rel=1e-12)


# ------------------------------------------------------------------ size
def test_size_text_has_units(capsys):
    code, out, err = run_cli(capsys, "size")
    assert code == 0 and err == ""
    for needle in ("A_o", "m^2", "mm^2", "R_n", "MPa", "L/min", "bypass_fraction", "Table 3"):
        assert needle in out


def test_size_json_one_key_per_derived_quantity(capsys):
    res = run_json(capsys, "size")
    expected = size_design(ValveDesign()).to_dict()
    assert set(res) == set(Sizing.__dataclass_fields__)
    for k, v in expected.items():
        assert res[k] == pytest.approx(v, rel=1e-12), k
    # the model.md numbers, SI (see test_sizing for the tolerances)
    assert res["A_o"] == pytest.approx(6.3e-6, abs=0.05e-6)
    assert res["R_n"] == pytest.approx(3.1e-3, abs=0.05e-3)


def test_size_with_overrides_and_file(capsys, tmp_path):
    res = run_json(capsys, "size", "--set", "r=0.012", "--set", "PoPt=0.8")
    assert res["A_e"] == pytest.approx(math.pi * 0.012**2, rel=1e-12)
    assert res["dP_o"] == pytest.approx(0.8 * 7.91e6, rel=1e-12)
    path = tmp_path / "d.toml"
    ValveDesign().with_values(r=0.011).to_toml(path)
    res = run_json(capsys, "size", "--design", str(path))
    assert res["A_e"] == pytest.approx(math.pi * 0.011**2, rel=1e-12)
    # --set applies on top of the file
    res = run_json(capsys, "size", "--design", str(path), "--set", "r=0.01")
    assert res["A_e"] == pytest.approx(math.pi * 0.01**2, rel=1e-12)


# ------------------------------------------------------------------ refused inputs
BAD = [
    (("ratio", "--phi-frac", "1.5"), "--phi-frac"),
    (("ratio", "--phi-frac", "-0.1"), "--phi-frac"),
    (("ratio", "--phi-frac", "nan"), "--phi-frac"),
    (("ratio", "--phi-frac", "abc"), "--phi-frac"),
    (("ratio", "--flow-ratio", "-1"), "--flow-ratio"),
    (("ratio", "--flow-ratio", "0"), "--flow-ratio"),
    (("ratio", "--flow-ratio", "inf"), "--flow-ratio"),
    (("ratio", "--phi-frac", "0.5", "--cda-ratio", "0"), "--cda-ratio"),
    (("ratio", "--phi-frac", "0.5", "--qs", "-1e-3"), "--qs"),
    (("ratio", "--phi-frac", "0.5", "--flow-ratio", "2"), "not allowed"),
    (("ratio", "--bogus"), "--bogus"),
    (("size", "--set", "PoPt=1.2"), "PoPt = 1.2 is outside the accepted range (0, 1)"),
    (("size", "--set", "Fo=0"), "Fo = 0 is outside the accepted range (0, 1]"),
    (("size", "--set", "r=-0.01"), "r = -0.01"),
    (("size", "--set", "nosuch=1"), "unknown design parameter 'nosuch'"),
    (("size", "--set", "r=nan"), "r = nan must be a finite number"),
    (("size", "--set", "r=abc"), "r = 'abc' is not a number"),
    (("size", "--set", "r"), "NAME=VALUE"),
    (("size", "--design", "missing.toml"), "missing.toml"),
]


def _assert_one_error_line(code: int, out: str, err: str, needle: str) -> None:
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error:")
    assert needle in lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("argv, needle", BAD)
def test_bad_input_exit_2_one_error_line(capsys, argv, needle):
    code, out, err = run_cli(capsys, *argv)
    _assert_one_error_line(code, out, err, needle)
    # and the same with --json: still nothing on stdout
    code, out, err = run_cli(capsys, *argv, "--json")
    _assert_one_error_line(code, out, err, needle)


@pytest.mark.parametrize("text", ["r = [\n", "r = 0.01\nr = 0.02\n", "[design\n",
                                  "nosuch = 1\n", "PoPt = 1.2\n"])
def test_malformed_design_file(capsys, tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, out, err = run_cli(capsys, "size", "--design", str(path))
    _assert_one_error_line(code, out, err, "bad.toml")


# ------------------------------------------------------------------ through a real process
def _python_m(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flowdivider", *argv], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("argv, needle", [
    (("ratio", "--phi-frac", "1.5"), "--phi-frac"),
    (("size", "--set", "nosuch=1"), "nosuch"),
    (("size", "--design", "missing.toml"), "missing.toml"),
])
def test_subprocess_bad_input(argv, needle):
    p = _python_m(*argv)
    _assert_one_error_line(p.returncode, p.stdout, p.stderr, needle)


def test_subprocess_good_runs():
    p = _python_m("ratio", "--phi-frac", "0.2", "--json")
    assert p.returncode == 0 and p.stderr == ""
    assert json.loads(p.stdout)["flow_ratio"] == pytest.approx(2.0)
    p = _python_m("size", "--json")
    assert p.returncode == 0
    assert json.loads(p.stdout)["A_o"] == pytest.approx(6.3e-6, abs=0.05e-6)
