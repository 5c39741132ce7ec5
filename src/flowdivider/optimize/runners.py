"""Runners: map a function over items serially, on local processes or on Dask.

A runner is the one plug-in point for parallel evaluation (as in pymoo), so that the
optimisers, the House of Quality and users' own studies share one implementation:

* :class:`SerialRunner`: in this process, in item order;
* :class:`ProcessRunner`: a local :class:`concurrent.futures.ProcessPoolExecutor`
  (``forkserver`` start, safe in a process that runs threads; workers exit when the
  parent dies);
* :class:`DaskRunner`: an existing Dask distributed cluster, by scheduler address;
* :func:`make_runner`: the runner for ``workers`` and ``scheduler``.

Every runner has ``imap(func, items)``, yielding ``(index in items, func(item))`` in
completion order, ``map(func, items)``, the results in item order, and ``close()``
(also a context manager).  ``func`` must be picklable for the process and Dask runners
(a module-level callable or a picklable instance).  An exception raised by ``func``
propagates from ``imap``/``map``; so does a worker process that died
(:class:`concurrent.futures.process.BrokenProcessPool`; the next call starts a new pool)
or a Dask task lost for good.

Example
-------
>>> from flowdivider.optimize.runners import make_runner
>>> with make_runner(workers=1) as runner:
...     runner.map(abs, [-1, 2, -3])
[1, 2, 3]
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol, runtime_checkable

from flowdivider.errors import ParameterError, SolverError
from flowdivider.optimize.checks import as_count

#: Overall deadline for connecting to a Dask scheduler and hearing from it [s]
#: (``--scheduler-timeout``).
SCHEDULER_TIMEOUT = 30.0
#: The same deadline under its former name.
CONNECT_TIMEOUT = SCHEDULER_TIMEOUT
#: Largest first frame a Dask scheduler's handshake may announce [bytes]; a bigger
#: one means another service answers on the port.
_MAX_HANDSHAKE = 1 << 24


class SchedulerUnavailable(SolverError):  # noqa: N818 - reads as a state, like Infeasible
    """No Dask scheduler answered at the address within the deadline (exit status 1)."""

__all__ = [
    "CONNECT_TIMEOUT",
    "SCHEDULER_TIMEOUT",
    "DaskRunner",
    "ProcessRunner",
    "Runner",
    "SchedulerUnavailable",
    "SerialRunner",
    "make_runner",
]


@runtime_checkable
class Runner(Protocol):
    """What the evaluators need of a runner (serial, process pool, Dask, your own)."""

    workers: int

    def imap(self, func: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any]]:
        """``(index in items, func(item))`` pairs in completion order."""
        ...

    def map(self, func: Callable[[Any], Any], items: Iterable[Any]) -> list:
        """``[func(item) for item in items]``, in item order."""
        ...

    def close(self) -> None:
        """Release the processes or the connection (the runner may not be used after)."""
        ...


class _Base(ABC):
    """``map`` from ``imap`` and the context manager, shared by the runners."""

    workers: int = 1

    @abstractmethod
    def imap(self, func: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any]]:
        """The subclass's own."""

    def map(self, func: Callable[[Any], Any], items: Iterable[Any]) -> list:
        items = list(items)
        out: list[Any] = [None] * len(items)
        for i, value in self.imap(func, items):
            out[i] = value
        return out

    def close(self) -> None:  # noqa: B027 - a runner with nothing to release keeps this
        """Release the runner's workers (none for the serial runner)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialRunner(_Base):
    """Evaluate in this process, in item order (``workers = 1``)."""

    workers = 1

    def imap(self, func: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any]]:
        for i, item in enumerate(items):
            yield i, func(item)

    def __repr__(self) -> str:
        return "SerialRunner()"


class ProcessRunner(_Base):
    """A local process pool of ``workers`` processes, started on first use.

    Worker processes are started with ``forkserver`` (``spawn`` where there is none),
    so a script that uses it needs the usual ``if __name__ == "__main__":`` guard.
    They exit on their own when the process that made the pool dies.
    """

    def __init__(self, workers: int) -> None:
        self.workers = as_count("workers", workers)
        self._pool: cf.ProcessPoolExecutor | None = None

    def imap(self, func: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any]]:
        items = list(items)
        if not items:
            return
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=_context(),
                initializer=_watch_parent,
                initargs=(os.getpid(),),
            )
        pool = self._pool
        futures = {pool.submit(func, item): i for i, item in enumerate(items)}
        done = False
        try:
            for fut in cf.as_completed(futures):
                yield futures[fut], fut.result()
            done = True
        finally:
            if not done:  # an exception, a dead worker or the caller stopped early
                for fut in futures:
                    fut.cancel()
                if _broken(pool) and self._pool is pool:
                    pool.shutdown(wait=False, cancel_futures=True)
                    self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __repr__(self) -> str:
        return f"ProcessRunner(workers={self.workers})"


class DaskRunner(_Base):
    """Evaluate on a running Dask distributed cluster.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``"tcp://10.0.0.5:8786"``.
    timeout : float
        Overall deadline [s] for connecting and hearing the scheduler's handshake
        and worker count; then :class:`SchedulerUnavailable` (a ``SolverError``).
        A ``tcp://`` address is first probed with a plain socket: a peer that
        accepts but never answers, or another service on the port (whose first
        bytes do not form a Dask handshake frame), is refused within the deadline,
        before Dask's client reads (and allocates) anything.

    ``workers`` is the number of worker threads in the cluster when connected.  The
    scheduler and its workers unpickle what they are sent and run it: reach only a
    scheduler you trust, on a private network.
    """

    def __init__(self, address: str, timeout: float = SCHEDULER_TIMEOUT) -> None:
        if not isinstance(address, str) or "://" not in address:
            raise ParameterError(
                f"scheduler = {address!r} must be a Dask scheduler address such as "
                "'tcp://host:8786'"
            )
        t = float(timeout) if not isinstance(timeout, bool) else math.nan
        if not (math.isfinite(t) and t > 0):
            raise ParameterError(
                f"scheduler timeout = {timeout!r} must be a finite number of seconds > 0")
        self.address = address
        self.timeout = t
        deadline = time.monotonic() + t
        _probe(address, t)
        import distributed

        def fail(why: str) -> SchedulerUnavailable:
            return SchedulerUnavailable(
                f"scheduler = {address!r}: no Dask scheduler answered within {t:g} s "
                f"({why}); start one with `dask scheduler`, raise --scheduler-timeout, or "
                "leave --scheduler unset to run locally")

        try:
            self._client = distributed.Client(
                address, timeout=max(0.5, deadline - time.monotonic()),
                set_as_default=False)
        except Exception as exc:  # noqa: BLE001 - any failure to connect is one message
            raise fail(f"{type(exc).__name__}: {exc}") from None
        try:
            nthreads = self._client.sync(self._client.scheduler.ncores,
                                         callback_timeout=max(0.5, deadline - time.monotonic()))
            self.workers = max(1, sum(nthreads.values()))
        except Exception as exc:  # noqa: BLE001
            self.close()
            raise fail(f"no worker count: {type(exc).__name__}: {exc}") from None
        self._scattered: tuple[Any, Any] | None = None  # (func, its future on the cluster)

    def _remote(self, func: Callable[[Any], Any]) -> Any:
        """``func`` sent once to every worker (re-used while the same object is mapped)."""
        if self._scattered is None or self._scattered[0] is not func:
            future = self._client.scatter(func, broadcast=True, hash=False)
            self._scattered = (func, future)
        return self._scattered[1]

    def imap(self, func: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any]]:
        import distributed

        items = list(items)
        if not items:
            return
        remote = self._remote(func)
        futures = [self._client.submit(_apply, remote, item, pure=False) for item in items]
        index = {fut.key: i for i, fut in enumerate(futures)}
        done = False
        try:
            for fut in distributed.as_completed(futures, loop=self._client.loop):
                yield index[fut.key], fut.result()
            done = True
        finally:
            if not done:
                for fut in futures:
                    fut.cancel()

    def close(self) -> None:
        client, self._client = getattr(self, "_client", None), None
        self._scattered = None
        if client is not None:
            client.close()

    def __repr__(self) -> str:
        return f"DaskRunner({self.address!r})"


def make_runner(
    workers: int = 1, scheduler: str | None = None, *, timeout: float = SCHEDULER_TIMEOUT
) -> Runner:
    """The runner for ``workers`` local processes or a Dask ``scheduler``.

    Parameters
    ----------
    workers : int
        1: :class:`SerialRunner`; ``> 1``: :class:`ProcessRunner`.  Ignored when
        ``scheduler`` is given.
    scheduler : str, optional
        A Dask scheduler address: :class:`DaskRunner`.
    timeout : float
        Overall deadline for reaching ``scheduler`` [s].
    """
    if scheduler is not None:
        return DaskRunner(scheduler, timeout=timeout)
    workers = as_count("workers", workers)
    return SerialRunner() if workers == 1 else ProcessRunner(workers)


# --------------------------------------------------------------------- helpers
def _probe(address: str, timeout: float) -> None:
    """Check that a ``tcp://`` peer speaks first with a Dask handshake frame.

    A Dask scheduler writes its handshake as soon as it accepts a connection; its
    first 8 bytes are the frame length (``struct`` format ``"Q"``, as in
    ``distributed.comm.tcp``).  Raises :class:`SchedulerUnavailable` if nothing
    connects or answers within ``timeout`` [s], or the length is not plausible.
    Other schemes (``tls://``, ``inproc://``, ...) are left to Dask.
    """
    import socket
    import struct
    from urllib.parse import urlsplit

    parts = urlsplit(address)
    if parts.scheme != "tcp":
        return
    try:
        host, port = parts.hostname, parts.port or 8786
    except ValueError:
        raise ParameterError(f"scheduler = {address!r}: the port is not a number in "
                             "[0, 65535]") from None
    if not host:
        raise ParameterError(f"scheduler = {address!r}: no host; expected tcp://host:port")
    deadline = time.monotonic() + timeout

    def fail(why: str) -> SchedulerUnavailable:
        return SchedulerUnavailable(
            f"scheduler = {address!r}: {why}; start one with `dask scheduler`, raise "
            "--scheduler-timeout, or leave --scheduler unset to run locally")

    head, connected = b"", False
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            connected = True
            while len(head) < 8:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                sock.settimeout(left)
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    raise fail("the peer closed the connection without a Dask handshake")
                head += chunk
    except TimeoutError:
        raise fail(f"the peer accepted but sent no Dask handshake within {timeout:g} s"
                   if connected else f"cannot connect within {timeout:g} s") from None
    except OSError as exc:
        raise fail(f"cannot connect ({exc.strerror or exc})") from None
    (n,) = struct.unpack("Q", head)
    if not 0 < n <= _MAX_HANDSHAKE:
        raise fail(f"the service on port {port} is not a Dask scheduler (its first bytes "
                   f"{head!r} are not a Dask handshake)")


def _apply(func: Callable[[Any], Any], item: Any) -> Any:
    """``func(item)`` (a module-level function, so that Dask can resolve ``func``)."""
    return func(item)


def _broken(pool: cf.ProcessPoolExecutor) -> bool:
    return bool(getattr(pool, "_broken", False))


def _watch_parent(pid: int, interval: float = 0.5) -> None:
    """Worker initializer: exit when the process that made the pool is gone.

    A pool worker blocks forever on its task queue when its parent is killed
    (SIGKILL, or SIGTERM without cleanup); this daemon thread ends it instead.  Ctrl-C
    is the parent's to handle (it logs what finished and says how to resume): workers
    ignore SIGINT, so the terminal shows no worker tracebacks.
    """
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            time.sleep(interval)
            if not _alive(pid):
                os._exit(1)

    threading.Thread(target=watch, name="flowdivider-parent-watch", daemon=True).start()


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, killed but not yet reaped, counts as gone)."""
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _context() -> multiprocessing.context.BaseContext:
    # "forkserver" (POSIX) forks workers from a clean server process: safe even when
    # this process runs threads (Dask client, GUI); "spawn" elsewhere.
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
