"""Parallel evaluation (flowdivider.optimize.runners, .evaluate): same seed, same result everywhere.

Candidate batches depend only on the seed and values come back in the order they
were asked, so a run with 1 worker, 2 local processes or a Dask cluster must give
bit-identical results (same machine, same function, same floating point).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from flowdivider.errors import ParameterError
from flowdivider.optimize import PENALTY, Evaluator, minimize, minimize_both, read_log
from flowdivider.optimize.runners import (
    DaskRunner,
    ProcessRunner,
    Runner,
    SchedulerUnavailable,
    SerialRunner,
    make_runner,
)
from flowdivider.optimize.testfunctions import (
    exit_process,
    failing_sphere,
    infeasible_sphere,
    process_id,
    sphere,
)

BOUNDS = [(-5.0, 5.0)] * 4


def same(a, b):
    assert np.array_equal(a.x, b.x)
    assert a.fun == b.fun
    assert a.evaluations == b.evaluations
    assert np.array_equal(a.history, b.history)
    assert np.array_equal(a.trajectory, b.trajectory)
    assert a.status == b.status


@pytest.fixture(scope="module")
def dask_cluster():
    import distributed

    cluster = distributed.LocalCluster(
        n_workers=2,
        processes=True,
        host="127.0.0.1",
        threads_per_worker=1,
        dashboard_address=None,
    )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


@pytest.mark.parametrize(("algorithm", "budget"), [("complex", 150), ("ga", 200)])
def test_workers_1_2_and_dask_agree(algorithm, budget, dask_cluster):
    serial = minimize(sphere, BOUNDS, algorithm=algorithm, budget=budget, seed=3, workers=1)
    pool = minimize(sphere, BOUNDS, algorithm=algorithm, budget=budget, seed=3, workers=2)
    dask = minimize(
        sphere, BOUNDS, algorithm=algorithm, budget=budget, seed=3, scheduler=dask_cluster
    )
    same(serial, pool)
    same(serial, dask)


def test_valve_optimisation_on_the_batch_path_agrees_on_1_and_2_workers_and_dask(
        dask_cluster):
    """The valve objective evaluates each round's points as one batch (the compiled core
    on threads, in this process; one task on Dask): the same batches everywhere, so the
    same values and the same best design, bit for bit (issue 14)."""
    from flowdivider.studies.valve_optimization import optimize_valve

    runs = [optimize_valve(algorithm="both", budget=10, seed=2, workers=w) for w in (1, 2)]
    runs.append(optimize_valve(algorithm="both", budget=10, seed=2, scheduler=dask_cluster))
    for other in runs[1:]:
        assert other.best == runs[0].best
        assert other.max_abs_lambda == runs[0].max_abs_lambda


def test_complex_batches_on_workers_agree():
    opts = {"batch": 3}
    a = minimize(sphere, BOUNDS, budget=120, seed=5, options=opts)
    b = minimize(sphere, BOUNDS, budget=120, seed=5, options=opts, workers=2)
    same(a, b)


def test_minimize_both_on_workers_agrees(tmp_path):
    a = minimize_both(sphere, BOUNDS, budget=150, seed=2)
    b = minimize_both(sphere, BOUNDS, budget=150, seed=2, workers=2, out=tmp_path / "run")
    same(a.complex, b.complex)
    same(a.ga, b.ga)
    assert a.comparison == b.comparison
    # logged in completion order, but the indices are those of the asking order
    rows = read_log(tmp_path / "run")
    assert sorted(r["index"] for r in rows) == list(range(len(rows)))


def test_pool_spreads_work_over_worker_processes():
    X = np.arange(12.0).reshape(6, 2)
    with Evaluator(process_id, workers=2) as ev:
        pids = set(ev.evaluate(X).F.tolist())
    assert len(pids) == 2 and float(os.getpid()) not in pids
    with Evaluator(process_id, workers=1) as ev:
        assert set(ev.evaluate(X).F.tolist()) == {float(os.getpid())}


@pytest.mark.timeout(60)  # a connection attempt that ignored ``timeout`` would hang here
def test_unreachable_scheduler_is_refused():
    with pytest.raises(SchedulerUnavailable,
                       match=r"scheduler = 'tcp://127.0.0.1:9'.*cannot connect"):
        minimize(sphere, BOUNDS, scheduler="tcp://127.0.0.1:9", timeout=2.0)
    with pytest.raises(ParameterError, match="scheduler address"):
        minimize(sphere, BOUNDS, scheduler="127.0.0.1:8786")


def test_cache_shares_points_and_deduplicates():
    calls = []

    def f(x):
        calls.append(1)
        return sphere(x)

    X = np.array([[1.0, 2.0], [3.0, 4.0], [1.0, 2.0]])
    with Evaluator(f, workers=1) as ev:
        first = ev.evaluate(X)
        assert len(calls) == 2  # the repeated row is evaluated once
        assert first.cached.tolist() == [False, False, True]
        again = ev.evaluate(X[::-1])
        assert len(calls) == 2 and again.cached.all()
        assert np.array_equal(again.F, first.F[::-1])
        # the key is the exact float64 vector: a 1-ulp change is a new point
        ev.evaluate([[np.nextafter(1.0, 2.0), 2.0]])
        assert len(calls) == 3


@pytest.mark.parametrize("workers", [1, 2])
def test_failures_are_penalised_and_recorded(workers, tmp_path):
    X = np.array([[0.0, 1.0], [1.0, 0.0], [-1.0, 0.0], [0.2, 0.2]])
    with Evaluator(failing_sphere, workers=workers, out=tmp_path, penalty=1e6) as ev:
        res = ev.evaluate(X)
    assert res.status == ("ok", "error", "nonfinite", "ok")
    assert res.F.tolist() == [1.0, 1e6, 1e6, pytest.approx(0.08)]
    rows = sorted(read_log(tmp_path), key=lambda r: r["index"])
    assert [r["status"] for r in rows] == list(res.status)
    assert "ZeroDivisionError" in rows[1]["error"] and "nan" in rows[2]["error"]
    assert all(r["wall_time"] >= 0 for r in rows)


def test_wrong_shape_is_a_failed_evaluation():
    def vector(x):
        return np.array([1.0, 2.0])

    with Evaluator(vector, workers=1) as ev:
        res = ev.evaluate([[0.0]])
    assert res.status == ("error",)
    assert res.F[0] == ev.penalty


def test_default_workers_is_every_core():
    with Evaluator(sphere, workers=None) as ev:
        assert ev.workers == (os.cpu_count() or 1)
    with pytest.raises(ParameterError, match=r"workers = 0 is outside the accepted range \[1"):
        Evaluator(sphere, workers=0)


def test_progress_goes_to_stderr(capsys):
    minimize(sphere, BOUNDS, budget=50, seed=1, progress=True)
    out, err = capsys.readouterr()
    assert out == ""
    assert "optimize:" in err and "/50 evaluations" in err and "best" in err
    assert err.strip().splitlines()[-1].endswith("done")


# ---------------------------------------------------------------------- runners
def _failing_at_3(i):
    if i == 3:
        raise ZeroDivisionError("item 3")
    return i * i


@pytest.mark.parametrize("workers", [1, 2])
def test_runner_map_imap_and_errors(workers):
    with make_runner(workers) as runner:
        assert isinstance(runner, Runner)
        assert type(runner) is (SerialRunner if workers == 1 else ProcessRunner)
        assert runner.workers == workers
        items = [float(i) for i in range(7)]
        assert runner.map(abs, [-x for x in items]) == items  # item order
        pairs = list(runner.imap(abs, [-x for x in items]))
        assert sorted(pairs) == list(enumerate(items))  # each index once, any order
        assert runner.map(abs, []) == []
        # an exception raised by func propagates; the runner stays usable
        with pytest.raises(ZeroDivisionError, match="item 3"):
            runner.map(_failing_at_3, range(6))
        assert runner.map(_failing_at_3, [2]) == [4]


@pytest.mark.timeout(120)
def test_dead_worker_propagates_and_the_next_call_gets_a_new_pool():
    with ProcessRunner(2) as runner:
        with pytest.raises(Exception, match="terminated abruptly|BrokenProcessPool"):
            runner.map(exit_process, [np.zeros(1)] * 2)
        pids = runner.map(process_id, [np.zeros(1)] * 4)
        assert os.getpid() not in pids


@pytest.mark.timeout(120)
def test_dead_worker_is_a_penalised_evaluation_not_a_crash():
    X = np.array([[0.0], [1.0]])
    with Evaluator(exit_process, workers=2, penalty=1e6) as ev:
        res = ev.evaluate(X)
        assert res.status == ("error", "error") and res.F.tolist() == [1e6, 1e6]
        assert ev.evaluate([[3.0]]).status == ("error",)
    with Evaluator(sphere, runner=ProcessRunner(2)) as ev:  # a runner handed in is used
        assert ev.evaluate(X).F.tolist() == [0.0, 1.0]


def test_make_runner_validates():
    with pytest.raises(ParameterError, match=r"workers = 0 is outside the accepted range"):
        make_runner(0)
    with pytest.raises(ParameterError, match="scheduler address"):
        make_runner(scheduler="localhost:8786")


def test_dask_runner(dask_cluster):
    with DaskRunner(dask_cluster) as runner:
        assert isinstance(runner, Runner) and runner.workers == 2
        assert runner.map(abs, [-1.0, 2.0, -3.0]) == [1.0, 2.0, 3.0]
        with pytest.raises(ZeroDivisionError, match="item 3"):
            runner.map(_failing_at_3, range(5))


@pytest.mark.parametrize("workers", [1, 2])
def test_infeasible_points_get_the_penalty_plus_their_violation(workers, tmp_path):
    X = np.array([[0.0, 1.0], [1.5, 0.0]])
    with Evaluator(infeasible_sphere, workers=workers, out=tmp_path) as ev:
        res = ev.evaluate(X)
    assert res.status == ("ok", "infeasible")
    assert res.F.tolist() == [1.0, PENALTY + 1.0]
    rows = sorted(read_log(tmp_path), key=lambda r: r["index"])
    assert rows[1]["status"] == "infeasible" and "x[0] > 0.5" in rows[1]["error"]
