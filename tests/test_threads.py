"""The process's kernel thread pool (``simulation/_threads.py``): every task run once,
a helper's failure reported as itself, never a wait for unrelated work, a forked child
with a working pool of its own."""

from __future__ import annotations

import multiprocessing
import threading

import pytest

from flowdivider.simulation import _threads
from flowdivider.simulation.rosenbrock import Tasks


def _counting(m: int):
    seen: list[int] = []
    lock = threading.Lock()

    def run(lo: int, hi: int) -> None:
        with lock:
            seen.extend(range(lo, hi))

    return seen, run


def test_every_task_runs_once_on_the_caller_and_the_pool():
    seen, run = _counting(200)
    _threads.drain_with(Tasks(run, 200, 4), 3)
    assert sorted(seen) == list(range(200))
    assert _threads.worker_pool() is _threads.worker_pool()  # one pool, reused


def test_a_helpers_exception_is_raised_as_itself():
    """A task failing on a pool thread abandons the rest; the caller gets that
    exception, not only the abandonment's RuntimeError."""
    main = threading.get_ident()
    started = threading.Event()

    def run(lo: int, hi: int) -> None:
        if threading.get_ident() != main:
            started.set()
            raise ZeroDivisionError("failed on a helper")
        started.wait(5)  # the caller's first task waits until a helper has failed

    with pytest.raises(ZeroDivisionError, match="failed on a helper"):
        _threads.drain_with(Tasks(run, 64, 2), 1)


def test_the_caller_never_waits_for_a_helper_queued_behind_other_work(monkeypatch):
    """With the pool busy (here its one thread blocked by another caller's work), the
    caller integrates every task itself and returns; the queued helper is cancelled."""
    monkeypatch.setattr(_threads, "_pool", None)
    monkeypatch.setattr(_threads, "MAX_POOL_THREADS", 1)
    release = threading.Event()
    blocker = _threads.worker_pool().submit(release.wait, 30)
    try:
        seen, run = _counting(40)
        done = threading.Event()
        t = threading.Thread(target=lambda: (_threads.drain_with(Tasks(run, 40, 2), 1),
                                             done.set()))
        t.start()
        assert done.wait(10), "drain_with waited for the busy pool"
        t.join(10)
        assert sorted(seen) == list(range(40))
    finally:
        release.set()
        blocker.result(10)
        _threads.worker_pool().shutdown()


def _child(q) -> None:
    try:  # the first work given to the pool runs (an inherited pool, counting the
        # parent's idle thread, would queue it to that thread, which is not there)
        helped = _threads.worker_pool().submit(threading.get_ident).result(timeout=10)
    except Exception:  # noqa: BLE001 - the timeout: reported as False
        helped = None
    seen, run = _counting(50)
    _threads.drain_with(Tasks(run, 50, 2), 1)
    q.put(sorted(seen) == list(range(50)) and helped not in (None, threading.get_ident()))


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                    reason="no fork on this platform")
def test_a_forked_child_gets_a_pool_of_its_own():
    """The parent's pool has live threads; a forked child inherits the object but not
    the threads, and must not queue work to them (it would wait for ever)."""
    seen, run = _counting(50)
    _threads.drain_with(Tasks(run, 50, 2), 1)  # the parent's pool started
    _threads.worker_pool().submit(int).result(10)  # and its thread idle
    ctx = multiprocessing.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(q,))
    p.start()
    p.join(30)
    assert p.exitcode == 0
    assert q.get(timeout=5) is True
