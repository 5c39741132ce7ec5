"""Run log and ``resume`` (flowdivider.optimize.evaluate): kill a run, resume it, same result.

The promise: every evaluation is in ``evaluations.jsonl`` exactly once, and a run
killed half-way then resumed with the same configuration ends with exactly the
result of an uninterrupted run with the same seed (the algorithm is re-run from
the start and logged points are answered from the log instead of evaluated).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from flowdivider.errors import InputFileError, ParameterError
from flowdivider.optimize import minimize, minimize_both, read_log
from flowdivider.optimize.testfunctions import slow_sphere, sphere

BOUNDS = [(-5.0, 5.0)] * 3

CALLS: list[int] = []


def counted_sphere(x):
    """sphere, counting its calls (serial runs only: the counter is this process's)."""
    CALLS.append(1)
    return sphere(x)


def same(a, b):
    assert np.array_equal(a.x, b.x)
    assert a.fun == b.fun
    assert a.evaluations == b.evaluations
    assert np.array_equal(a.history, b.history)
    assert np.array_equal(a.trajectory, b.trajectory)
    assert (a.status, a.message) == (b.status, b.message)


def log_lines(out):
    path = out / "evaluations.jsonl"
    return path.read_text().count("\n") if path.exists() else 0


def logged_set(out):
    return {(r["index"], tuple(r["x"]), r["f"], r["status"]) for r in read_log(out)}


def check_log_once(out, reference_out):
    rows = read_log(out)
    assert sorted(r["index"] for r in rows) == list(range(len(rows)))
    assert len({tuple(r["x"]) for r in rows}) == len(rows)  # each point once
    assert logged_set(out) == logged_set(reference_out)  # same evaluations as no kill


@pytest.mark.parametrize(
    ("algorithm", "workers", "sig", "budget", "options"),
    [
        ("complex", 1, signal.SIGKILL, 80, {}),
        ("ga", 2, signal.SIGTERM, 120, {"pop_size": 20}),
    ],
)
def test_kill_then_resume_equals_uninterrupted(tmp_path, algorithm, workers, sig, budget, options):
    out = tmp_path / "run"
    kwargs = dict(algorithm=algorithm, budget=budget, seed=4, workers=workers, options=options)
    code = (
        "from flowdivider.optimize import minimize\n"
        "from flowdivider.optimize.testfunctions import slow_sphere\n"
        f"minimize(slow_sphere, {BOUNDS!r}, out={str(out)!r}, **{kwargs!r})\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        while log_lines(out) < 25 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        proc.send_signal(sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    killed_at = log_lines(out)
    assert proc.returncode == -sig  # it was killed, it did not finish
    assert 25 <= killed_at < budget
    assert not (out / "result.json").exists()

    resumed = minimize(slow_sphere, BOUNDS, out=out, resume=True, **kwargs)
    reference = minimize(sphere, BOUNDS, out=tmp_path / "ref", **kwargs)
    same(resumed, reference)
    check_log_once(out, tmp_path / "ref")
    assert json.loads((out / "result.json").read_text())["fun"] == reference.fun


def test_resume_both_from_a_cut_log_with_a_torn_last_line(tmp_path):
    out, ref = tmp_path / "run", tmp_path / "ref"
    reference = minimize_both(sphere, BOUNDS, budget=200, seed=8, out=ref)
    minimize_both(sphere, BOUNDS, budget=200, seed=8, out=out)
    lines = (out / "evaluations.jsonl").read_text().splitlines(keepends=True)
    # as if killed while writing line 151: 150 complete lines and half of the next
    (out / "evaluations.jsonl").write_text("".join(lines[:150]) + lines[150][:20])
    (out / "result.json").unlink()
    resumed = minimize_both(sphere, BOUNDS, budget=200, seed=8, out=out, resume=True)
    same(resumed.complex, reference.complex)
    same(resumed.ga, reference.ga)
    assert resumed.comparison == reference.comparison
    check_log_once(out, ref)


def test_resuming_a_finished_run_evaluates_nothing(tmp_path):
    CALLS.clear()
    first = minimize(counted_sphere, BOUNDS, budget=100, seed=2, out=tmp_path)
    n = len(CALLS)
    assert n == len(read_log(tmp_path)) <= 100
    again = minimize(counted_sphere, BOUNDS, budget=100, seed=2, out=tmp_path, resume=True)
    assert len(CALLS) == n
    same(first, again)
    assert len(read_log(tmp_path)) == n


def test_config_json_records_the_run(tmp_path):
    minimize(
        sphere, BOUNDS, algorithm="ga", budget=40, seed=6, out=tmp_path, options={"pop_size": 20}
    )
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["seed"] == 6 and cfg["budget"] == 40
    assert cfg["algorithms"] == {"ga": {"pop_size": 20}}
    assert cfg["bounds"] == [list(b) for b in BOUNDS]
    assert cfg["function"] == "flowdivider.optimize.testfunctions.sphere"


@pytest.mark.parametrize(
    "change",
    [
        {"seed": 3},
        {"budget": 61},
        {"algorithm": "ga"},
        {"func": slow_sphere},
        {"bounds": [(-5.0, 5.0)] * 2 + [(-4.0, 5.0)]},
        {"options": {"alpha": 1.2}},
    ],
)
def test_resume_with_another_config_is_refused(tmp_path, change):
    base = dict(func=sphere, bounds=BOUNDS, budget=60, seed=2, algorithm="complex")
    minimize(**base, out=tmp_path)
    with pytest.raises(ParameterError, match=r"--resume: the run in .* was made with \w+"):
        minimize(**{**base, **change}, out=tmp_path, resume=True)


def test_existing_run_is_not_overwritten(tmp_path):
    minimize(sphere, BOUNDS, budget=30, out=tmp_path)
    with pytest.raises(ParameterError, match="already holds a run"):
        minimize(sphere, BOUNDS, budget=30, out=tmp_path)


def test_resume_needs_out_and_starts_fresh_without_a_log(tmp_path):
    with pytest.raises(ParameterError, match="resume = True needs out"):
        minimize(sphere, BOUNDS, resume=True)
    res = minimize(sphere, BOUNDS, budget=30, out=tmp_path / "new", resume=True)
    assert len(read_log(tmp_path / "new")) == res.evaluations


def test_damaged_or_foreign_logs_are_refused(tmp_path):
    minimize(sphere, BOUNDS, budget=40, seed=1, out=tmp_path)
    path = tmp_path / "evaluations.jsonl"
    good = path.read_text().splitlines(keepends=True)
    path.write_text("".join(good[:5]) + "{not json\n" + "".join(good[5:]))
    with pytest.raises(InputFileError, match=r"evaluations.jsonl:6: malformed log line"):
        minimize(sphere, BOUNDS, budget=40, seed=1, out=tmp_path, resume=True)
    # swapped indices: the log does not follow this run's order of asking
    rows = [json.loads(line) for line in good]
    rows[0]["index"], rows[1]["index"] = rows[1]["index"], rows[0]["index"]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    with pytest.raises(InputFileError, match="was not written by this run"):
        minimize(sphere, BOUNDS, budget=40, seed=1, out=tmp_path, resume=True)
