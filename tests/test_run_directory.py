"""A run directory is a unit (issue 12): its configuration decides every evaluation,
one run at a time holds it (an OS lock), and bad boxes, all-failed runs, silent
schedulers and too many workers end with one line, never a traceback or a NaN."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest

from flowdivider.cli.main import main
from flowdivider.errors import ParameterError
from flowdivider.optimize import Evaluator, minimize, read_log
from flowdivider.optimize.runlog import RunLock, RunLocked, RunLog, config_differences
from flowdivider.optimize.testfunctions import sphere
from flowdivider.studies.objectives import DesignEvaluation, ValveObjective

BOUNDS = [(-5.0, 5.0)] * 3
QUICK = ["optimize", "--algorithm", "complex", "--budget", "4", "--workers", "1",
         "--params", "r", "--no-progress", "--json"]


def one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("error:") and "Traceback" not in err[0]
    return err[0]


# ------------------------------------------------------------------ configuration
@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    """A short run logged with the default design, standard test, 40 degC."""
    out = tmp_path_factory.mktemp("run") / "o"
    assert main([*QUICK, "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize(("extra", "needle"), [
    (["--set", "Cd=0.7"], "base design Cd = 0.61, not 0.7"),
    (["--scenario", "rig"], "scenario = 'standard', not 'rig'"),
    (["--temperature", "60"], "temperature = 40, not 60"),
    (["--backend", "scipy"], "backend = 'fast', not 'scipy'"),
    (["--goal", "pressure_loss=4e6"], "goals pressure_loss = 5000000, not 4000000"),
])
def test_resume_with_another_setting_is_refused_naming_it(logged_run, extra, needle, capsys):
    """Old behaviour: the base design was not compared field by field, and the message
    was two pages of repr; now one line names the setting that differs."""
    capsys.readouterr()
    n_lines = len(read_log(logged_run))
    assert main([*QUICK, "--out", str(logged_run), "--resume", *extra]) == 2
    line = one_error(capsys)
    assert f"--resume: the run in {str(logged_run)!r} was made with {needle}" in line
    assert len(read_log(logged_run)) == n_lines  # nothing was evaluated


def test_config_holds_everything_that_decides_an_evaluation(logged_run):
    cfg = json.loads((logged_run / "config.json").read_text())
    obj = cfg["objective"]
    from flowdivider.design import ValveDesign

    assert set(obj["base_design"]) == set(ValveDesign.names())
    assert {"scenario", "scenario_options", "backend", "temperature", "parameters", "goals",
            "weights", "form"} <= set(obj)
    assert {"bounds", "seed", "package_version", "algorithms"} <= set(cfg)


def test_config_differences_name_the_leaf():
    a = {"objective": {"base_design": {"Cd": 0.61, "mu": 0.03}, "temperature": 40.0}}
    b = {"objective": {"base_design": {"Cd": 0.7, "mu": 0.03}, "temperature": 40.0}}
    assert config_differences(a, b) == ["base design Cd = 0.61, not 0.7"]
    assert config_differences(a, a) == []


def test_auto_resume_reuses_an_identical_run_and_restarts_a_different_one(tmp_path):
    """For commands rerun onto one directory (reproduce): an identical finished run
    costs no evaluation; a different configuration starts afresh."""
    kw = dict(func=sphere, bounds=BOUNDS, budget=20, seed=1, out=tmp_path)
    first = minimize(**kw)
    again = minimize(**kw, resume="auto")
    assert np.array_equal(again.x, first.x)
    with Evaluator(sphere, workers=1, out=tmp_path, resume="auto",
                   config=json.loads((tmp_path / "config.json").read_text())) as ev:
        assert ev.cache_size == len(read_log(tmp_path))
    other = minimize(**{**kw, "seed": 2}, resume="auto")
    log = read_log(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["seed"] == 2
    assert len(log) == other.evaluations
    assert len({tuple(r["x"]) for r in log}) == len(log)


# ------------------------------------------------------------------------- locking
def test_second_evaluator_on_a_held_directory_is_refused_and_the_first_finishes(tmp_path):
    """Old behaviour: two runs both wrote the log (523 lines for 300 evaluations)."""
    X = np.random.default_rng(0).uniform(-5, 5, size=(30, 3))
    with Evaluator(sphere, workers=1, out=tmp_path, config={"k": 1}) as first:
        with pytest.raises(RunLocked, match="is in use by another run"):
            Evaluator(sphere, workers=1, out=tmp_path, resume=True, config={"k": 1})
        first.evaluate(X)
    log = read_log(tmp_path)
    assert sorted(r["index"] for r in log) == list(range(30))
    assert len({tuple(r["x"]) for r in log}) == 30
    with Evaluator(sphere, workers=1, out=tmp_path, resume=True, config={"k": 1}) as ev:
        assert ev.evaluate(X).cached.all()  # released on close; each point once


HOLDER = """
import sys, time
from flowdivider.optimize.runlog import RunLog
log = RunLog(sys.argv[1], {"k": 1}, 1)
print("ready", flush=True)
time.sleep(120)
"""


@pytest.mark.timeout(60)
def test_another_process_is_refused_and_a_killed_holder_does_not_block(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        with pytest.raises(RunLocked, match=f"process {proc.pid} holds"):
            RunLog(tmp_path, {"k": 1}, 1, resume=True)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
    assert (tmp_path / "run.lock").exists()  # the stale lock file stays, unlocked
    log = RunLog(tmp_path, {"k": 1}, 1, resume=True)
    log.close()


def test_cli_refuses_a_directory_in_use(tmp_path, capsys):
    with RunLock(tmp_path / "o"):
        # in this context the lock is re-entrant; a second open file is what another
        # run would use, so take it from another thread's fresh context
        result = {}

        def other():
            result["code"] = main([*QUICK, "--out", str(tmp_path / "o")])

        t = threading.Thread(target=other)
        t.start()
        t.join()
    assert result["code"] == 2
    assert "is in use by another run" in one_error(capsys)


# -------------------------------------------------------------- boxes and failures
@pytest.mark.parametrize("argv", [
    ["--params", "r", "--bounds", "r=0.5:0.9"],
    ["--params", "Fo", "--bounds", "Fo=1e-10:1e-9"],
    ["--params", "r,b", "--set", "Fo=1e-9"],
])
def test_box_without_buildable_designs_exits_2_before_any_work(argv, tmp_path, capsys):
    """Old behaviour: exit 0 with best NaN (null in JSON)."""
    out = tmp_path / "o"
    code = main(["optimize", "--algorithm", "complex", "--budget", "4", "--workers", "1",
                 "--no-progress", "--json", "--out", str(out), *argv])
    assert code == 2
    line = one_error(capsys)
    assert "bounds" in line and ("r" in line or "Fo" in line)
    assert not (out / "evaluations.jsonl").exists()


def test_all_evaluations_failed_exits_1_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(ValveObjective, "evaluate",
                        lambda self, x: DesignEvaluation(ok=False, message="no equilibrium"))
    code = main([*QUICK, "--out", str(tmp_path / "o")])
    assert code == 1
    line = one_error(capsys)
    assert "all 4 evaluated designs failed" in line
    assert capsys.readouterr().out == ""  # no result with a NaN best


def test_successful_run_has_no_nan(logged_run):
    d = json.loads((logged_run / "valve_optimization.json").read_text())
    assert all(v is not None and np.isfinite(v) for v in d["best"].values())
    assert d["max_abs_lambda"] is not None


# ------------------------------------------------------------ schedulers, workers
def _server(reply: bytes | None):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []

    def serve():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if reply:
                c.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return srv, conns


@pytest.mark.timeout(30)
@pytest.mark.parametrize(("reply", "needle"), [
    (None, "accepted but sent no Dask handshake"),
    (b"SSH-2.0-OpenSSH_8.9\r\n", "is not a Dask scheduler"),
])
def test_scheduler_that_never_answers_or_is_not_dask_exits_1(reply, needle, capsys):
    """Old behaviour: a silent peer hung for minutes; an SSH server made the client
    try to allocate 3 EiB.  The pytest timeout is the proof of the deadline."""
    srv, conns = _server(reply)
    try:
        port = srv.getsockname()[1]
        code = main([*QUICK, "--scheduler", f"tcp://127.0.0.1:{port}",
                     "--scheduler-timeout", "1"])
    finally:
        srv.close()
        for c in conns:
            c.close()
    assert code == 1
    line = one_error(capsys)
    assert needle in line and f"127.0.0.1:{port}" in line


def test_workers_above_the_cores_are_capped_with_a_warning(monkeypatch, capsys):
    """Old behaviour: --workers 1000 started ~31 processes on 2 cores."""
    import flowdivider.optimize.checks as checks

    monkeypatch.setattr(checks, "core_count", lambda: 1)
    assert main([*QUICK, "--workers", "1000"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["warning: --workers 1000 is above the 1 cores available; using 1"]


def test_cap_workers_keeps_counts_within_the_cores():
    from flowdivider.optimize.checks import cap_workers, core_count

    assert cap_workers(None) is None
    assert cap_workers(1) == 1
    assert cap_workers(core_count()) == core_count()
    with pytest.raises(ParameterError, match="workers"):
        cap_workers(0)
