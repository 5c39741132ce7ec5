"""The process's worker threads for the compiled kernels (which release the GIL).

A thread start costs ~0.25 ms on the 2-core test machine and a hand-over to a waiting
thread ~0.05-0.1 ms; a pool made for each call paid the start every time (a round of
two or three designs, an optimiser's small batch, spent longer starting threads than
integrating).  One pool per process, started on first use and grown only while more
threads are busy at once, serves every call (:func:`worker_pool`); the calling thread
works too (:func:`drain_with`).

A forked child inherits the pool object but not its threads, and would wait for ever
on work queued to them: the pid is checked (and ``os.register_at_fork`` forgets the
pool and its lock in the child).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

__all__ = ["drain_with", "worker_pool"]

#: the most threads the pool grows to (it grows only while that many are busy at
#: once: several callers' batches, each with its helpers), at least two per core
MAX_POOL_THREADS = max(32, 2 * (os.cpu_count() or 1))

_pool: tuple[int, ThreadPoolExecutor] | None = None
_lock = threading.Lock()


def _forget() -> None:
    """In a forked child: no pool (its threads were not copied) and a fresh lock (the
    parent's may have been held by another of its threads at the fork)."""
    global _pool, _lock
    _pool, _lock = None, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget)


def worker_pool() -> ThreadPoolExecutor:
    """The process's pool of kernel threads (started on first use)."""
    global _pool
    pid = os.getpid()
    with _lock:
        if _pool is None or _pool[0] != pid:
            _pool = (pid, ThreadPoolExecutor(max_workers=MAX_POOL_THREADS,
                                             thread_name_prefix="flowdivider-kernel"))
        return _pool[1]


def drain_with(tasks, extra: int) -> None:
    """``tasks.drain()`` on this thread and on ``extra`` pool threads, until every
    task is done (``tasks``: :class:`~flowdivider.simulation.rosenbrock.Tasks`).

    Only this thread waits for the tasks: a helper that has not started by then (the
    pool busy with another caller's work) is cancelled, never waited for, so a caller
    cannot stall behind unrelated work; one that runs is waited for, and its exception
    (it abandoned the tasks) is raised in preference to the abandonment's.
    """
    helpers = []
    try:
        for _ in range(extra):
            helpers.append(worker_pool().submit(tasks.drain))
    except RuntimeError:  # the interpreter is shutting down: this thread alone
        pass
    lost: RuntimeError | None = None
    try:
        tasks.drain()
        try:
            tasks.wait()
        except RuntimeError as exc:  # a helper failed: its own exception below
            lost = exc
    except BaseException:  # interrupted here: the helpers take no further task
        tasks.abandon()
        raise
    finally:
        for h in helpers:
            h.cancel()  # not started yet: it never will be
        errors = [e for h in helpers if not h.cancelled() and (e := h.exception())]
    if errors:
        raise errors[0]
    if lost is not None:
        raise lost
