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

    # a budget that keeps the run going for about a second after the log holds 60
    # lines (at 150 a run was sometimes done before the signal arrived: a race)
    args = ["--algorithm", "both", "--budget", "600", "--workers", "1", "--no-progress",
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


# ------------------------------------------------------------ issue 13: the text put right
def test_budget_line_states_the_total():
    """``--budget`` is per algorithm: ``both`` runs two, so the total is twice it (issue
    13: "--budget 400 runs 800 evaluations"), and ``--pareto N`` adds N."""
    from flowdivider.cli.optimize import budget_line

    assert budget_line("both", 400) == ("both algorithms (Complex-RF and GA), 400 "
                                        "evaluations each: 800 in total")
    assert budget_line("ga", 400) == "GA, 400 evaluations"
    assert budget_line("complex", 400, pareto=100).endswith("500 in total")
    assert budget_line("both", 10, pareto=5).endswith("25 in total")


def test_objective_lines_give_units():
    """SI with engineering units beside: 1e-5 m^3 = 10 mL, 1.5e6 Pa = 1.5 MPa (exact
    conversions, flowdivider.units); a NaN objective (no feasible design) is "n/a"."""
    from flowdivider.cli.optimize import objective_lines

    lines = objective_lines({"steady_state_error": 0.08, "dynamic_error": 1e-5,
                             "pressure_loss": 1.5e6, "stability": 0.3})
    assert lines[0].startswith("%E_ss") and lines[0].endswith("0.08 %")
    assert "E_CUDY" in lines[1] and lines[1].endswith("1e-05 m^3 (10 mL)")
    assert lines[2].endswith("1.5e+06 Pa (1.5 MPa)")
    assert lines[3].endswith("0.3 [-]")
    nan = objective_lines({"dynamic_error": float("nan")})
    assert nan == ["|E_CUDY| (Eq. 12)      n/a m^3 (n/a mL)"]


def test_winner_line_names_the_better_algorithm():
    """The lower max |lambda| wins; a tie reports Complex-RF's design, as
    ``_summarise`` does (``min`` keeps the first of equal values)."""
    from types import SimpleNamespace as R

    from flowdivider.cli.optimize import winner_line

    line = winner_line({"complex": R(fun=0.4, evaluations=300),
                        "ga": R(fun=0.2, evaluations=400)})
    assert line.startswith("winner: GA (max |lambda| 0.2 after 400 evaluations")
    assert "Complex-RF 0.4 after 300" in line
    tie = winner_line({"complex": R(fun=0.2, evaluations=3), "ga": R(fun=0.2, evaluations=4)})
    assert tie.startswith("winner: a tie") and "Complex-RF's design is reported" in tie
    assert winner_line({"ga": R(fun=0.5, evaluations=9)}).startswith("algorithm: GA")


def test_run_states_budget_units_and_winner(capsys, tmp_path):
    """A short ``both`` run: the total budget on stderr before the progress lines, the
    objectives with units and the winner on stdout."""
    code = main(["optimize", "--algorithm", "both", "--params", "r", "--budget", "6",
                 "--workers", "1", "--out", str(tmp_path / "run")])
    assert code == 0
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert err[0] == ("optimize: both algorithms (Complex-RF and GA), 6 evaluations each: "
                      "12 in total")
    for needle in ("%E_ss (Eq. 8)", " %\n", " m^3 (", " mL)", " Pa (", " MPa)", "winner: "):
        assert needle in cap.out, needle


def test_existing_run_directory_names_the_flags(capsys, tmp_path):
    """A second run on the same ``--out`` is refused naming ``--out`` and ``--resume``,
    not the Python arguments (``out = ...``, ``resume=True``)."""
    argv = ["optimize", "--algorithm", "complex", "--params", "r", "--budget", "3",
            "--workers", "1", "--no-progress", "--out", str(tmp_path / "run")]
    assert main(argv) == 0
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out ")
    assert "--resume" in err[0] and "resume=True" not in err[0] and "out =" not in err[0]


@pytest.mark.parametrize("argv, flag", [
    (["--seed", "-1"], "--seed -1"),
    (["--weight", "steady_state_error=-1"], "--weight steady_state_error=-1"),
    (["--goal", "pressure_loss=0"], "--goal pressure_loss=0"),
    (["--scheduler", "foo"], "--scheduler 'foo'"),
])
def test_refusals_name_the_flags(argv, flag, capsys):
    assert main(["optimize", "--budget", "4", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and flag in err[0], err


def test_flag_names_rewrites_the_library_words():
    from flowdivider.cli.optimize import flag_names

    msg = ("out = '/tmp/r' already holds a run (config.json or evaluations.jsonl); pass "
           "resume=True to continue it, or choose another directory")
    assert flag_names(msg) == ("--out '/tmp/r' already holds a run (config.json or "
                               "evaluations.jsonl); pass --resume to continue it, or "
                               "choose another directory")
    assert flag_names("a longer record (or require_steady=False)") == \
        "a longer record (or --allow-unsteady)"
    assert flag_names("the layout = 3 is fine") == "the layout = 3 is fine"


def test_ctrl_c_ends_with_the_resume_command(monkeypatch, capsys, tmp_path):
    """A KeyboardInterrupt during the run: exit 130 and one stderr line after the budget
    line, the exact command (same arguments plus --resume); no "done" line."""
    import flowdivider.studies.valve_optimization as vo

    def interrupted(**kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(vo, "optimize_valve", interrupted)
    out = str(tmp_path / "my run")
    argv = ["optimize", "--budget", "400", "--seed", "3", "--out", out]
    assert main(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "800 in total" in err[0]
    assert err[1] == (f"error: interrupted; every finished evaluation is logged in {out}; "
                      f"resume with: flowdivider optimize --budget 400 --seed 3 --out "
                      f"'{out}' --resume")
    assert main([*argv, "--resume", "--no-progress"]) == 130  # --resume is not doubled
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(f"--out '{out}' --resume --no-progress")
    assert main(["optimize", "--no-progress"]) == 130  # no --out: nothing to resume
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no --out DIR" in err[0]


def test_progress_is_quiet_when_interrupted(capsys):
    """The run's progress line prints its final "done" after a completed run, and
    nothing while a KeyboardInterrupt unwinds (the resume line ends the output)."""
    from flowdivider.cli.optimize import _progress

    p = _progress()
    p.record(1.0, False, "ok")
    capsys.readouterr()
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt:
        p.close()
    assert capsys.readouterr().err == ""
    p.close()
    assert capsys.readouterr().err.strip().endswith("done")
    assert p.done == 0  # counts afresh for a following run (the Pareto front)


@pytest.mark.slow
def test_sigint_prints_a_resume_command_that_works(tmp_path):
    """A real SIGINT to the process group (what Ctrl-C sends): the last stderr line is
    the resume command, and that command (run as printed) completes the run."""
    import os
    import shlex
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    # long enough to be interrupted (at 150 a run could end before the signal arrived)
    argv = ["optimize", "--budget", "600", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-m", "flowdivider", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    log = out / "evaluations.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and not (log.exists() and
                                          len(log.read_text().splitlines()) >= 20):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    last = err.strip().splitlines()[-1]
    assert ", done" not in err
    cmd = last.split("resume with: ", 1)[1]
    words = shlex.split(cmd)
    assert words[0] == "flowdivider" and words[1:] == [*argv, "--resume"]
    n_cut = len(log.read_text().splitlines())
    done = subprocess.run([sys.executable, "-m", "flowdivider", *words[1:], "--json"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["evaluations"] == 1200  # 600 per algorithm, completed
    assert len(log.read_text().splitlines()) > n_cut
