r"""A generic compiled Rosenbrock (Rodas5P) integrator (numba) for stiff ODEs with
tabulated inputs.

It knows nothing of the valve: :func:`make_integrator` compiles it for any
``jitable`` (or ``register_jitable``) right-hand side ``rhs(t, y, p, u, out, dy)``
whose inputs ``u`` are piecewise linear in time (tables of
:class:`flowdivider.scenarios.signals.Segment`, interpolated by
:func:`flowdivider.scenarios.signals.interp_inputs`, the interpolator the scipy
reference uses too).  Everything that runs per step is compiled: the Jacobian
(the problem's analytic one, ``jac=``, or finite differences), the LU, the stages, the
error norm, the step-size controller and the dense output.  Python only validates the
arguments, packs the segments into flat arrays (:mod:`flowdivider.simulation._packing`)
and wraps the results.

Method
------
Rodas5P (G. Steinebach, *BIT Numer. Math.* 63:27, 2023; the coefficients of
OrdinaryDiffEq.jl, :mod:`flowdivider.simulation._rosenbrock_steps`): an 8-stage,
order-5, stiffly accurate, L-stable Rosenbrock method with an embedded order-4 error
estimate and a continuous (dense) output of order 4, in the transformed form of Hairer
& Wanner (*Solving Ordinary Differential Equations II*, 2nd ed., 1996, Sec. IV.7, the
code ``rodas.f``).  Each step solves, with one LU of ``E = I/(gamma h) - J``
(``gamma = 0.2119...``),

.. math::
    E\,k_i = f\Big(t + \alpha_i h,\; y + \sum_{j<i} a_{ij} k_j\Big)
             + \frac{1}{h}\sum_{j<i} c_{ij} k_j + \gamma_i h\, \frac{\partial f}{\partial t}

for ``i = 1..8``; ``y_{n+1} = y + \sum_{j\le 7} a_{8j} k_j + k_8`` (stiffly accurate: the
solution is the last stage's argument plus ``k_8``), and ``k_8`` is the error estimate
(the difference to the embedded order-4 solution, the last stage's argument).
Steinebach built Rodas5P to keep its order on stiff problems where Rodas4 (``rodas.f``,
this module's method until December 2026) drops to order 1 (Prothero-Robinson); on the
standard test it takes 30 % fewer step attempts than Rodas4 at the same tolerance, with
half the error (docs/model.md Sec. 11).  ``J`` is recomputed at every step (Rosenbrock
methods need the exact Jacobian for their order): the problem's own ``jac`` (the
valve's, :mod:`flowdivider.model_jacobian`), or else a forward-difference Jacobian with
perturbation ``sqrt(eps) max(|y_j|, jscale_j)`` (one difference per group of
structurally independent columns with ``sparsity=``).  States after the ``n_active``
leading ones that the caller declares inert are left out of the step's arithmetic.
``df/dt`` is a forward difference in ``t`` taken only where the inputs ramp (unless the
problem is declared ``time_dependent``).  Steps never cross an input-table knot: inside
a segment the inputs are linear between knots, so the right-hand side is smooth over
every step.

Step size: Hairer's error norm ``sqrt(mean((err_i / (atol_i + rtol max(|y_i|,
|y_new_i|)))^2))`` and the predictive (Gustafsson) controller of ``rodas.f`` with the
exponent ``1/5`` of an order-4 estimate (safety 0.9, growth at most 6x, shrink at most
5x per step, no growth right after a rejection); a non-finite stage or a singular ``E``
rejects the step and quarters ``h``.  Each segment starts afresh (Hairer's
starting-step estimate, a new Jacobian).

Failures are reported, never silent: a :class:`Status`, the time, and NaN only in the
output rows after the failure.

Layout: the stages, the Jacobian and the segment loop call ``rhs`` and are therefore
made per right-hand side by :func:`make_integrator` (closures, renamed and cache-stamped
by :mod:`flowdivider.simulation._jit`, from the factories of
:mod:`flowdivider.simulation._rosenbrock_kernel`); the coefficients and every piece that
does not call ``rhs`` are module-level ``jitable`` functions in
:mod:`flowdivider.simulation._rosenbrock_steps`.  This module checks, packs, runs and
reports.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.scenarios.signals import Segment
from flowdivider.simulation._jit import combine_keys, core_sources, source_key, tag
from flowdivider.simulation._packing import (
    as_rows,
    check_options,
    check_segments,
    check_t_out,
    n_workers,
    pack_segments,
)
from flowdivider.simulation._rosenbrock_kernel import (
    column_groups,
    kernel_function,
    segment_function,
    stage_functions,
)
from flowdivider.simulation._rosenbrock_steps import (
    I_HFAIL,
    I_NACC,
    I_NFEV,
    I_NJAC,
    I_NREJ,
    I_STATUS,
    I_TFAIL,
    N_INFO,
    ST_MAX_STEPS,
    ST_NONFINITE,
    ST_OK,
    ST_UNDERFLOW,
    work_arrays,
)
from flowdivider.simulation._threads import drain_with

__all__ = ["ST_MAX_STEPS", "ST_NONFINITE", "ST_OK", "ST_UNDERFLOW", "STATUS_MESSAGES",
           "FastBatch", "FastRun", "Integrator", "Status", "column_groups", "integrate",
           "integrate_batch", "make_integrator", "status_message"]


# ---------------------------------------------------------------- status codes
class Status(IntEnum):
    """Outcome of one integration (``FastRun.status``, ``FastBatch.status``); the
    kernel writes the same codes as the plain ints ``ST_*`` (``_rosenbrock_steps``)."""

    OK = ST_OK
    UNDERFLOW = ST_UNDERFLOW  #: the step size fell below 16 eps |t|
    MAX_STEPS = ST_MAX_STEPS  #: ``max_steps`` step attempts spent
    NONFINITE = ST_NONFINITE  #: a non-finite state or derivative after an accepted step


#: what each status code means
STATUS_MESSAGES = {
    Status.OK: "ok",
    Status.UNDERFLOW: "step size underflow",
    Status.MAX_STEPS: "too many steps",
    Status.NONFINITE: "non-finite state or derivative",
}


# ---------------------------------------------------------------- the integrator


#: stamp of the integrator's own sources, part of every kernel's cache key
CORE_KEY = source_key(core_sources())


@dataclass(frozen=True)
class Integrator:
    """A compiled Rodas5P integrator specialised to one right-hand side.

    Built by :func:`make_integrator`; run with :func:`integrate` / :func:`integrate_batch`.
    ``kernel(lo, hi, Y0, P, segt, segK, segT, segU, nseg, t_out, rtol, atol, jscale,
    max_steps, h_max, tdep, Yout, info, NA, wf, wK, wJ, wE, wi)`` integrates the designs
    ``lo..hi-1`` of packed arrays (:mod:`flowdivider.simulation._packing`) and releases
    the GIL, so threads can share a batch; ``info (m, N_INFO)`` receives the ``I_*``
    entries, ``NA (m,)`` the number of moving states of each design (the inert rest
    after them, :func:`integrate_batch`'s ``n_active``) and ``wf, wK, wJ, wE, wi`` are
    the caller's work buffers
    (``_rosenbrock_steps.work_arrays(n_states, n_inputs, n_out)``, one set per thread: the
    kernel allocates nothing).  The kernel is
    generic in the sizes: one compiled ``rhs`` may serve several problems
    (``dataclasses.replace(integ, n_states=..., n_inputs=...)``).
    """

    kernel: object
    n_states: int
    n_inputs: int
    time_dependent: bool = False
    name: str = "rhs"
    #: length of the ``out`` work array the rhs writes (``make_integrator`` sets it;
    #: one built by hand must give the rhs's own, the kernel does not check it)
    n_out: int = 1


def make_integrator(rhs, n_states: int, n_inputs: int, n_out: int = 1, *,
                    time_dependent: bool = False, cache: bool = True,
                    key: float = 0.0, name: str = "",
                    sparsity: np.ndarray | None = None, jac=None) -> Integrator:
    """Compile a Rodas5P integrator for ``rhs`` (see the module docstring for the method).

    Parameters
    ----------
    rhs : jitable (or register_jitable) function
        ``rhs(t, y, p, u, out, dy)``: fill ``dy`` with ``dy/dt`` at time ``t`` [s],
        state ``y``, parameters ``p`` and inputs ``u`` (length ``n_inputs``, interpolated
        by the kernel in the segment's table by ``interp_inputs``); ``out`` (length
        ``n_out``) is a work array for it.
    n_states, n_inputs, n_out : int
        Sizes of the state, the input vector and the ``out`` work array.
    time_dependent : bool
        True if ``rhs`` depends on ``t`` other than through the input table; then
        ``df/dt`` is computed at every step, otherwise only where an input ramps.
    cache : bool
        Cache the compiled kernel on disk (numba ``cache=True``).
    key : float
        A stamp of the sources ``rhs`` depends on
        (:func:`flowdivider.simulation._jit.source_key`); combined with the stamp of the
        integrator's own sources into the cache key, so editing either recompiles.
    name : str
        For messages.
    sparsity : (n_states, n_states) bool array, optional
        Structural nonzeros of ``d rhs / d y`` (row: derivative, column: state), a
        superset of every entry that can be nonzero.  The finite-difference Jacobian then
        perturbs whole groups of structurally independent columns at once
        (:func:`column_groups`): the same matrix for fewer ``rhs`` calls (and the
        integrator's ``n_states`` is then fixed).  Default: dense, one call per state.
    jac : jitable (or register_jitable) function, optional
        ``jac(t, y, p, u, out, J)``: fill ``J`` (n_states, n_states) with the exact
        ``d rhs / d y`` (every entry).  It replaces the finite differences (``sparsity``
        is then unused); ``df/dt`` stays a forward difference where the inputs ramp.
        Rosenbrock methods are derived for the exact Jacobian, so this is the method as
        designed, not an approximation of it.
    """
    n_out = max(int(n_out), 1)
    n = int(n_states)
    groups = mask = None
    if sparsity is not None:
        groups, mask = column_groups(sparsity)
        if mask.shape != (n, n):
            raise ValueError(f"sparsity must be ({n}, {n}), got {mask.shape}")
    full_key = combine_keys(float(key), CORE_KEY)
    suffix = tag(getattr(rhs, "__module__", ""), getattr(rhs, "__qualname__", repr(rhs)),
                 full_key, None if mask is None else mask.tobytes(),
                 None if jac is None else (getattr(jac, "__module__", ""),
                                           getattr(jac, "__qualname__", repr(jac))))
    start, jacobian, step = stage_functions(rhs, suffix, groups, mask, jac)
    segment = segment_function(rhs, suffix, start, jacobian, step)
    kernel = kernel_function(suffix, segment, n_out, full_key, cache)
    return Integrator(kernel, int(n_states), int(n_inputs), bool(time_dependent),
                      name or getattr(rhs, "__name__", "rhs"), n_out)


# ---------------------------------------------------------------- results
@dataclass(frozen=True)
class FastRun:
    """One compiled integration.

    Attributes
    ----------
    Y : (len(t_out), n_states) ndarray
        States at ``t_out`` (dense output); NaN rows after a failure only.
    status : int
        A :class:`Status` code: 0 ok; 1 step size underflow; 2 too many steps;
        3 non-finite state or derivative.
    message : str
        ``"ok"`` or what failed and at which time (:func:`status_message`).
    n_steps, n_rejected, n_jac : int
        Accepted steps, rejected steps, Jacobian evaluations.
    t_fail : float
        Time of the failure [s] (NaN if ok).
    n_fev : int
        Right-hand-side evaluations (Jacobian columns included).
    """

    Y: np.ndarray
    status: int
    message: str
    n_steps: int
    n_rejected: int
    n_jac: int
    t_fail: float
    n_fev: int = 0

    @property
    def ok(self) -> bool:
        return self.status == ST_OK


@dataclass(frozen=True)
class FastBatch:
    """Many compiled integrations (one per design); failures are recorded, never raised.

    ``Y`` (m, len(t_out), n_states); ``status`` (:class:`Status` codes), ``n_steps``,
    ``n_rejected``, ``n_jac``, ``t_fail`` (m,); ``messages`` one string per design
    (``"ok"`` or the failure).
    """

    Y: np.ndarray
    status: np.ndarray
    n_steps: np.ndarray
    messages: list[str]
    n_rejected: np.ndarray
    n_jac: np.ndarray
    t_fail: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        return self.status == ST_OK


def status_message(status: int, t_fail: float = math.nan, h_fail: float = math.nan,
                   max_steps: int | None = None) -> str:
    """The message of a run's outcome: :data:`STATUS_MESSAGES` with the time of the
    failure (and the step size, or the step limit, where they explain it)."""
    try:
        st = Status(int(status))
    except ValueError:
        return f"failure code {int(status)} at t = {t_fail:.9g} s"
    text = STATUS_MESSAGES[st]
    if st == Status.OK:
        return text
    if st == Status.UNDERFLOW:
        text += f" (h = {h_fail:.3g} s)"
    elif st == Status.MAX_STEPS and max_steps is not None:
        text += f" (max_steps = {max_steps})"
    return f"{text} at t = {t_fail:.9g} s"


def _message(info: np.ndarray, max_steps: int) -> str:
    return status_message(int(info[I_STATUS]), info[I_TFAIL], info[I_HFAIL], max_steps)


# ---------------------------------------------------------------- running
#: tasks a batch is cut into per worker thread (more balance the threads' loads, fewer
#: need the GIL less often: each task starts from Python)
TASKS_PER_WORKER = 8


def _bounds(m: int, workers: int) -> list[tuple[int, int]]:
    """``m`` designs as runs ``(lo, hi)`` for ``workers`` threads: small enough that
    the threads' loads balance (designs differ in cost), :data:`TASKS_PER_WORKER` each."""
    chunk = max(1, min(32, m // (TASKS_PER_WORKER * workers)))
    return [(i, min(i + chunk, m)) for i in range(0, m, chunk)]


class Tasks:
    """A batch's designs cut into tasks (runs of designs) that any thread may take and
    integrate (:meth:`drain`): the integrating threads and, when it would otherwise
    wait, another (a batch's collecting thread, :mod:`flowdivider.simulation.batch`).
    Each design's numbers do not depend on the thread that integrated it.  A task that
    fails (an exception on any thread) abandons the rest: :meth:`wait` then raises
    instead of reporting rows that were never integrated."""

    def __init__(self, run, m: int, workers: int) -> None:
        self._bounds = _bounds(m, workers)
        self._next = 0
        self._busy = 0
        self._failed = False
        self._run = run
        self._cond = threading.Condition()

    def drain(self) -> None:
        """Integrate tasks on this thread until none is left to take."""
        while True:
            with self._cond:
                if self._failed or self._next >= len(self._bounds):
                    return
                lo, hi = self._bounds[self._next]
                self._next += 1
                self._busy += 1
            try:
                self._run(lo, hi)
            except BaseException:
                self.abandon()
                raise
            finally:
                with self._cond:
                    self._busy -= 1
                    self._cond.notify_all()

    def abandon(self) -> None:
        """Stop handing out tasks (a thread failed, or was interrupted)."""
        with self._cond:
            self._failed = True
            self._cond.notify_all()

    def wait(self) -> None:
        """Until every task is taken and finished (by whichever thread), or abandoned.

        Raises
        ------
        RuntimeError
            When the tasks were abandoned: some designs were not integrated.
        """
        with self._cond:
            self._cond.wait_for(lambda: self._failed or (
                self._next >= len(self._bounds) and not self._busy))
            if self._failed:
                raise RuntimeError("the batch's integration was abandoned: a task failed "
                                   "or was interrupted on another thread")


def _run(integ: Integrator, Y0: np.ndarray, P: np.ndarray, segs_list, t_out, rtol, atol,
         jscale, max_steps, h_max, parallel: bool, workers: int | None, check: bool = True,
         n_active=None, share=None):
    """Validate (unless ``check`` is False), pack, run the kernel (serially or on
    threads; with ``share``, as :class:`Tasks` handed to ``share(tasks)`` first, so
    that other threads may take some); the raw info array."""
    n = integ.n_states
    NA = _n_active(n_active, Y0.shape[0], n)
    t_start, t_end = segs_list[0][0].t0, segs_list[0][-1].t1
    if check:
        _check_problem(integ, Y0, P, segs_list, t_start, t_end)
        t = check_t_out(t_out, t_start, t_end)
    else:  # a writable copy: one argument type for the kernel
        t = np.array(t_out, dtype=float)
    rtol, atol, js, max_steps, h_max = check_options(rtol, atol, jscale, max_steps, h_max, n)
    m = Y0.shape[0]
    packed = pack_segments(segs_list, integ.n_inputs)
    Yout = np.empty((m, t.size, n))
    info = np.zeros((m, N_INFO))
    args = (Y0, P, *packed, t, rtol, atol, js, max_steps, h_max,
            bool(integ.time_dependent), Yout, info, NA)
    workers = n_workers() if workers is None else max(1, int(workers))
    def run(lo: int, hi: int) -> None:  # one set of work buffers per call (thread)
        integ.kernel(lo, hi, *args, *work_arrays(n, integ.n_inputs, integ.n_out))

    if share is not None:  # this thread, the sharer's and (beyond two cores) the pool
        tasks = Tasks(run, m, max(workers, 2))
        share(tasks)
        drain_with(tasks, max(0, workers - 2) if parallel and m > 1 else 0)
    elif not parallel or workers == 1 or m < 2:
        run(0, m)
    else:  # small chunks taken dynamically (designs differ in cost) by this thread
        # and workers - 1 of the process's pool (_threads: no thread start per call)
        drain_with(Tasks(run, m, workers), workers - 1)
    return Yout, info, max_steps


def _n_active(n_active, m: int, n: int) -> np.ndarray:
    """``n_active`` (None: every state; an int for all designs; one per design) as the
    kernel's (m,) int64 array, each in [1, n]."""
    if n_active is None:
        return np.full(m, n, dtype=np.int64)
    if type(n_active) is int and 1 <= n_active <= n:  # the common case, without arrays
        return np.full(m, n_active, dtype=np.int64)
    na = np.asarray(n_active)
    if na.dtype.kind not in "iu" or na.ndim > 1 or (na.ndim == 1 and na.size != m):
        raise ParameterError(f"n_active must be a whole number or one per design ({m}), "
                             f"got {n_active!r}")
    # a writable copy always (a broadcast view is read-only: another kernel type, and a
    # second compile that the prebuilt cache would not cover)
    na = np.array(np.broadcast_to(na, (m,)), dtype=np.int64)
    if np.any(na < 1) or np.any(na > n):
        raise ParameterError(f"n_active must be in [1, {n}] (the states), got {n_active!r}")
    return na


def _check_problem(integ: Integrator, Y0: np.ndarray, P: np.ndarray, segs_list,
                   t_start: float, t_end: float) -> None:
    """The checks that keep the kernel (compiled without bounds checks) inside its
    arrays: contiguous, finite segment tables of the right width over one span, finite
    initial states and parameters."""
    for i, s in enumerate(segs_list):
        what = f"design {i} segments" if len(segs_list) > 1 else "segments"
        check_segments(s, integ.n_inputs, what)
        if s[0].t0 != t_start or s[-1].t1 != t_end:
            raise ParameterError(f"{what} span [{s[0].t0:g}, {s[-1].t1:g}] s, "
                                 f"not [{t_start:g}, {t_end:g}] s like design 0")
    if not (np.all(np.isfinite(Y0)) and np.all(np.isfinite(P))):
        raise ParameterError("initial states and parameters must be finite")


def _segment_lists(segs_per_design, Y0: np.ndarray, P: np.ndarray):
    """``(segs_list, m)``: one list per design, or one shared list (then ``m`` from
    the rows of ``Y0`` or ``P``)."""
    if len(segs_per_design) > 0 and isinstance(segs_per_design[0], Segment):
        m = Y0.shape[0] if Y0.ndim == 2 else (P.shape[0] if P.ndim == 2 else 1)
        return [list(segs_per_design)], m
    segs_list = [list(s) for s in segs_per_design]
    m = len(segs_list)
    if m == 0:
        raise ParameterError("segs_per_design: at least one design is needed")
    first = segs_list[0]
    if all(len(s) == len(first) and all(a is b for a, b in zip(s, first, strict=True))
           for s in segs_list[1:]):
        segs_list = segs_list[:1]
    return segs_list, m


def integrate_batch(integ: Integrator, Y0, P, segs_per_design, t_out, *, rtol: float = 1e-6,
                    atol=None, jscale=None, max_steps: int = 500_000,
                    h_max: float | None = None, parallel: bool = True,
                    n_workers: int | None = None, check: bool = True,
                    n_active=None, share=None) -> FastBatch:
    """Integrate ``m`` problems with one compiled integrator.

    ``segs_per_design`` is one list of segments per design, or a single list shared by
    all.  ``jscale`` (n,) sets the Jacobian perturbation: ``sqrt(eps) max(|y_j|,
    jscale_j)`` (default ``jscale = 1e-5``, as in rodas.f); ``h_max`` caps the step
    size [s].  ``parallel`` runs chunks of designs on ``n_workers`` threads (default:
    the usable cores; the kernel releases the GIL): this one and ``n_workers - 1`` of
    the process's pool (:mod:`~flowdivider.simulation._threads`); the
    results do not depend on it.  ``check=False`` skips the checks of the segments, the
    output times, the initial states and the parameters, for a caller that built them
    itself (``simulate`` from a prepared scenario): the kernel checks no bounds, so
    malformed tables would be read out of bounds.  ``n_active`` (a whole number, or
    one per design; default all states): only the leading ``n_active`` states move, the
    states after them are *inert* (their derivative is zero and no derivative depends on
    them: the caller's promise, as the valve's unconnected cylinders, ``model.
    active_states``): they keep their initial values and the step's arithmetic skips
    them.  The same numbers as integrating them (their stages are exact zeros).
    ``share(tasks)``, if given, receives the batch's :class:`Tasks` before this thread
    integrates them (instead of a pool): another thread may call ``tasks.drain()`` to
    take some; this returns when all are done.
    """
    Y0 = np.asarray(Y0, dtype=float)
    P = np.asarray(P, dtype=float)
    segs_list, m = _segment_lists(segs_per_design, Y0, P)
    Y0 = as_rows("Y0", Y0, m, integ.n_states)
    P = as_rows("P", P, m, P.shape[-1])
    Yout, info, max_steps = _run(integ, Y0, P, segs_list, t_out, rtol, atol, jscale,
                                 max_steps, h_max, parallel, n_workers, check, n_active,
                                 share)
    return FastBatch(
        Y=Yout, status=info[:, I_STATUS].astype(np.int64),
        n_steps=info[:, I_NACC].astype(np.int64),
        messages=[_message(info[d], max_steps) for d in range(m)],
        n_rejected=info[:, I_NREJ].astype(np.int64),
        n_jac=info[:, I_NJAC].astype(np.int64), t_fail=info[:, I_TFAIL].copy(),
    )


def integrate(integ: Integrator, y0, p, segs: Sequence[Segment], t_out, *,
              rtol: float = 1e-6, atol=None, jscale=None, max_steps: int = 500_000,
              h_max: float | None = None, check: bool = True,
              n_active: int | None = None) -> FastRun:
    """Integrate one problem with a compiled integrator (options as :func:`integrate_batch`)."""
    y0 = np.asarray(y0, dtype=float)
    if y0.shape != (integ.n_states,):
        raise ParameterError(f"y0 must have shape ({integ.n_states},), got {y0.shape}")
    p = np.atleast_1d(np.asarray(p, dtype=float))
    if p.ndim != 1:
        raise ParameterError(f"p must be one-dimensional, got shape {p.shape}")
    if isinstance(segs, Segment) or not isinstance(segs, Sequence) or not segs \
            or not all(isinstance(g, Segment) for g in segs):
        raise ParameterError("segs must be a non-empty list of Segment")
    Yout, info, max_steps = _run(integ, y0[None, :].copy(), p[None, :].copy(), [list(segs)],
                                 t_out, rtol, atol, jscale, max_steps, h_max, False, 1, check,
                                 n_active)
    inf = info[0]
    return FastRun(Y=Yout[0], status=int(inf[I_STATUS]), message=_message(inf, max_steps),
                   n_steps=int(inf[I_NACC]), n_rejected=int(inf[I_NREJ]),
                   n_jac=int(inf[I_NJAC]), t_fail=float(inf[I_TFAIL]),
                   n_fev=int(inf[I_NFEV]))
