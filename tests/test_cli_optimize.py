"""``flowdivider optimize``: bad options refused (exit 2, one error line), and a short
goal-attainment run inside the default bounds improves on its start (issue 5)."""

from __future__ import annotations

import json

import pytest

from flowdivider.cli.main import main
from flowdivider.studies.objectives import DEFAULT_BOUNDS


@pytest.mark.parametrize("argv, needle", [
    (["--budget", "0"], "budget"),
    (["--budget", "-5"], "budget"),
    (["--workers", "0"], "workers"),
    (["--bounds", "r=0.02:0.01"], "LOW < HIGH"),
    (["--bounds", "r=abc:0.01"], "numbers"),
    (["--algorithm", "simplex"], "algorithm"),
    (["--params", "r,nosuch"], "nosuch"),
    (["--form", "weird"], "form"),
    (["--goal", "nosuch=1"], "nosuch"),
    (["--resume"], "--out"),
    (["--temperature", "200", "--budget", "4", "--no-progress"], "temperature"),
    (["--scheduler", "127.0.0.1:9", "--budget", "4", "--no-progress"], "scheduler"),
    (["--scheduler-timeout", "0", "--budget", "4", "--no-progress"], "scheduler-timeout"),
    (["--bounds", "r=0.5:0.9"], "r"),
])
def test_bad_options_exit_2_with_one_error_line(argv, needle, capsys, tmp_path):
    code = main(["optimize", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("error:")
    assert needle.lower() in err[0].lower()


def test_short_optimisation_improves_on_the_table3_start(capsys, tmp_path):
    """Complex-RF, 40 evaluations, seed 1, fast backend: the best design lies strictly
    inside the default bounds and its max |lambda| is below the start design's."""
    out = tmp_path / "run"
    code = main(["optimize", "--algorithm", "complex", "--budget", "40", "--workers", "1",
                 "--out", str(out), "--no-progress", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["max_abs_lambda"] < d["start_max_abs_lambda"]
    for name, v in d["best"].items():
        lo, hi = DEFAULT_BOUNDS[name]
        assert lo < v < hi
    assert d["evaluations"] == 40
    log = (out / "evaluations.jsonl").read_text().strip().splitlines()
    assert 0 < len(log) <= 40
    assert (out / "convergence.png").stat().st_size > 1000
    for key in ("best", "objectives", "lambda", "max_abs_lambda", "evaluations"):
        assert key in d
    assert d["config"]["temperature"] == 40.0      # the default oil temperature


def test_optimize_temperature_reaches_the_config(capsys, tmp_path):
    """``--temperature`` is the oil temperature of every evaluation and part of the
    run's configuration (JSON ``config.temperature`` and the text header)."""
    code = main(["optimize", "--algorithm", "complex", "--params", "r", "--budget", "4",
                 "--workers", "1", "--temperature", "80", "--out", str(tmp_path / "run"),
                 "--no-progress"])
    assert code == 0
    assert "oil 80 degC" in capsys.readouterr().out
    stored = json.loads((tmp_path / "run" / "valve_optimization.json").read_text())
    assert stored["config"]["temperature"] == 80.0


@pytest.mark.slow
def test_interrupted_valve_optimisation_resumes_to_the_same_result(tmp_path):
    """``flowdivider optimize`` killed half-way (SIGINT once the log holds 60 lines) and
    run again with ``--resume``: every evaluation is logged exactly once and the result
    equals an uninterrupted run with the same seed (issue 5)."""
    import signal
    import subprocess
    import sys
    import time

    args = ["--algorithm", "both", "--budget", "150", "--workers", "1", "--no-progress",
            "--json"]
    base = [sys.executable, "-m", "flowdivider", "optimize", *args]
    full = subprocess.run([*base, "--out", str(tmp_path / "a")], capture_output=True,
                          text=True, timeout=600, check=True)
    log = tmp_path / "b" / "evaluations.jsonl"
    proc = subprocess.Popen([*base, "--out", str(tmp_path / "b")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline:
        if log.exists() and len(log.read_text().splitlines()) >= 60:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    n_cut = len(log.read_text().splitlines())
    resumed = subprocess.run([*base, "--out", str(tmp_path / "b"), "--resume"],
                             capture_output=True, text=True, timeout=600, check=True)
    a, b = json.loads(full.stdout), json.loads(resumed.stdout)
    assert a["best"] == b["best"] and a["max_abs_lambda"] == b["max_abs_lambda"]
    idx = [json.loads(line)["index"] for line in log.read_text().splitlines()]
    assert len(idx) == len(set(idx)) > n_cut >= 60
