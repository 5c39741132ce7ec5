r"""A generic compiled Rosenbrock (Rodas5P) integrator (numba) for stiff ODEs with
tabulated inputs.

It knows nothing of the valve: :func:`make_integrator` compiles it for any
``register_jitable`` right-hand side ``rhs(t, y, p, u, out, dy)`` whose inputs ``u`` are
piecewise linear in time (tables of :class:`flowdivider.scenarios.signals.Segment`,
interpolated by :func:`flowdivider.scenarios.signals.interp_inputs`, the interpolator
the scipy reference uses too).  Everything that runs per step is compiled: the Jacobian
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
by :mod:`flowdivider.simulation._jit`); the coefficients and every piece that does not
call ``rhs`` are module-level ``register_jitable`` functions in
:mod:`flowdivider.simulation._rosenbrock_steps`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from enum import IntEnum

import numba
import numpy as np
from numba.extending import register_jitable

from flowdivider.errors import ParameterError
from flowdivider.scenarios.signals import Segment, interp_inputs
from flowdivider.simulation._jit import (
    combine_keys,
    core_sources,
    source_key,
    stamp,
    tag,
    tagged,
)
from flowdivider.simulation._linalg import all_finite, copy_to, fill
from flowdivider.simulation._packing import (
    as_rows,
    check_options,
    check_segments,
    check_t_out,
    n_workers,
    pack_segments,
)
from flowdivider.simulation._rosenbrock_steps import (
    ALPHA,
    FAILED_STEP_SHRINK,
    GAMMA_I,
    H_MIN_EPS,
    I_HFAIL,
    I_KEY,
    I_NACC,
    I_NFEV,
    I_NJAC,
    I_NREJ,
    I_STATUS,
    I_TFAIL,
    KNOT_STRETCH,
    N_INFO,
    N_STAGES,
    SQRT_EPS,
    A,
    C,
    Opts,
    controller,
    dense_rows,
    fill_rows,
    initial_step,
    initial_step_trial,
    inputs_ramp,
    iteration_matrix,
    next_knot,
    record_failure,
    solution_and_error,
    solve_stage,
    work_arrays,
    work_views,
)

__all__ = ["ST_MAX_STEPS", "ST_NONFINITE", "ST_OK", "ST_UNDERFLOW", "STATUS_MESSAGES",
           "FastBatch", "FastRun", "Integrator", "Status", "integrate", "integrate_batch",
           "make_integrator", "status_message"]


# ---------------------------------------------------------------- status codes
class Status(IntEnum):
    """Outcome of one integration (``FastRun.status``, ``FastBatch.status``)."""

    OK = 0
    UNDERFLOW = 1  #: the step size fell below 16 eps |t|
    MAX_STEPS = 2  #: ``max_steps`` step attempts spent
    NONFINITE = 3  #: a non-finite state or derivative after an accepted step


# the same codes as plain ints: numba freezes them into the kernels as constants
ST_OK = int(Status.OK)
ST_UNDERFLOW = int(Status.UNDERFLOW)
ST_MAX_STEPS = int(Status.MAX_STEPS)
ST_NONFINITE = int(Status.NONFINITE)
#: what each status code means
STATUS_MESSAGES = {
    Status.OK: "ok",
    Status.UNDERFLOW: "step size underflow",
    Status.MAX_STEPS: "too many steps",
    Status.NONFINITE: "non-finite state or derivative",
}


# ---------------------------------------------------------------- the integrator
def column_groups(pattern: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Columns of a Jacobian sparsity ``pattern`` (n, n) grouped so that no two columns
    of a group share a row (greedy colouring, Curtis, Powell & Reid, *J. Inst. Maths
    Applics* 13, 1974): one forward difference per group gives all its columns.

    Returns ``(groups, mask)``: ``groups`` (n_groups, n) the column indices of each
    group, padded with -1; ``mask`` (n, n) uint8, the pattern.
    """
    P = np.asarray(pattern, dtype=bool)
    n = P.shape[0]
    if P.shape != (n, n):
        raise ValueError(f"pattern must be square, got shape {P.shape}")
    groups: list[list[int]] = []
    for j in range(n):
        for g in groups:
            if not any(np.any(P[:, j] & P[:, k]) for k in g):
                g.append(j)
                break
        else:
            groups.append([j])
    G = np.full((len(groups), n), -1, dtype=np.int64)
    for r, g in enumerate(groups):
        G[r, :len(g)] = g
    return G, P.astype(np.uint8)


def _stage_functions(rhs, suffix: str, groups: np.ndarray | None, mask: np.ndarray | None,
                     jac=None):
    """The compiled pieces that call ``rhs``: segment start, Jacobian, one step.

    One factory for the three closures (each under 50 lines): they share ``rhs`` (and
    ``jac``) and the name suffix, and numba needs them as closures over ``rhs``.

    Each unpacks the :data:`Work` fields it uses into locals first: the loops then
    index plain arrays (no reference counting of tuple members inside them)."""
    jit = tagged(suffix, register_jitable)
    analytic = jac is not None
    dense = groups is None
    if dense:  # placeholders numba can type (never read)
        groups, mask = np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1), dtype=np.uint8)

    @jit
    def start(t0, t1, T, U, p, w, o, info):
        """``f0`` at the segment start and the initial step; ``(ok, h)``."""
        y, f0, ytmp, ftmp, u, out = w.y, w.f0, w.ytmp, w.ftmp, w.u, w.out
        interp_inputs(t0, T, U, u)
        rhs(t0, y, p, u, out, f0)
        info[I_NFEV] += 1
        if not (all_finite(f0) and all_finite(y)):
            return False, np.nan
        h0, d1 = initial_step_trial(y, f0, o.atol, o.rtol, t1 - t0)
        for i in range(y.size):
            ytmp[i] = y[i] + h0 * f0[i]
        interp_inputs(t0 + h0, T, U, u)
        rhs(t0 + h0, ytmp, p, u, out, ftmp)
        info[I_NFEV] += 1
        return True, initial_step(y, f0, ftmp, o.atol, o.rtol, h0, d1, t1 - t0, o.h_max)

    @jit
    def time_derivative(t, t0, tstop, T, U, p, w, ramp, info):
        """``w.ft = df/dt`` by a forward difference inside the current piece of the
        table (0 unless ``ramp``); leaves ``w.u`` at the inputs at ``t``."""
        y, f0, ft, ftmp, u, out = w.y, w.f0, w.ft, w.ftmp, w.u, w.out
        interp_inputs(t, T, U, u)
        if ramp:
            dt = SQRT_EPS * max(abs(t), 1e-3 * (tstop - t0))
            dt = min(dt, 0.5 * (tstop - t))
            interp_inputs(t + dt, T, U, u)
            rhs(t + dt, y, p, u, out, ftmp)
            info[I_NFEV] += 1
            for i in range(y.size):
                ft[i] = (ftmp[i] - f0[i]) / dt
            interp_inputs(t, T, U, u)
        else:
            fill(ft, 0.0)

    if analytic:  # no difference code is compiled at all (it cost seconds of build)
        @jit
        def jacobian(t, t0, tstop, T, U, p, w, o, ramp, info):
            """``w.J`` from ``jac`` and ``w.ft = df/dt`` (:func:`time_derivative`)."""
            time_derivative(t, t0, tstop, T, U, p, w, ramp, info)
            jac(t, w.y, p, w.u, w.out, w.J)
            info[I_NJAC] += 1
    elif dense:
        @jit
        def jacobian(t, t0, tstop, T, U, p, w, o, ramp, info):
            """``w.J`` by forward differences, one per state, and ``w.ft``."""
            time_derivative(t, t0, tstop, T, U, p, w, ramp, info)
            y, f0, ftmp, J, u, out = w.y, w.f0, w.ftmp, w.J, w.u, w.out
            jscale = o.jscale
            n = y.size
            for j in range(n):
                yj = y[j]
                y[j] = yj + SQRT_EPS * max(abs(yj), jscale[j])
                dj = y[j] - yj
                rhs(t, y, p, u, out, ftmp)
                y[j] = yj
                for i in range(n):
                    J[i, j] = (ftmp[i] - f0[i]) / dj
            info[I_NFEV] += n
            info[I_NJAC] += 1
    else:
        @jit
        def jacobian(t, t0, tstop, T, U, p, w, o, ramp, info):
            """``w.J`` by one forward difference per column group (columns of a group
            share no row, so each entry is the same number a difference of its column
            alone gives), and ``w.ft``."""
            time_derivative(t, t0, tstop, T, U, p, w, ramp, info)
            y, f0, ftmp, ytmp, J, u, out = w.y, w.f0, w.ftmp, w.ytmp, w.J, w.u, w.out
            jscale = o.jscale
            n = y.size
            n_groups, width = groups.shape
            for g in range(n_groups):
                for k in range(width):
                    j = groups[g, k]
                    if j < 0:
                        break
                    yj = y[j]
                    ytmp[j] = yj  # saved
                    y[j] = yj + SQRT_EPS * max(abs(yj), jscale[j])
                rhs(t, y, p, u, out, ftmp)
                for k in range(width):
                    j = groups[g, k]
                    if j < 0:
                        break
                    dj = y[j] - ytmp[j]
                    y[j] = ytmp[j]
                    for i in range(n):
                        J[i, j] = (ftmp[i] - f0[i]) / dj if mask[i, j] else 0.0
            info[I_NFEV] += n_groups
            info[I_NJAC] += 1

    @jit
    def step(t, h, T, U, p, w, o, ramp, info, na):
        """One Rodas5P step from ``(t, w.y)``: the stages into ``w.K``, the solution into
        ``w.ynew``; returns the error norm (inf if ``E`` is singular).  Only the ``na``
        leading states move: the inert ones after them keep their values (a zero stage).

        The stage sums are written out here rather than in helpers: they run eight times
        per step, and a call with array arguments costs reference counting (measured:
        4 % of the kernel's time)."""
        y, f0, ft, ftmp, ytmp, b, K = w.y, w.f0, w.ft, w.ftmp, w.ytmp, w.b, w.K
        E, piv, u, out = w.E, w.piv, w.u, w.out
        k = iteration_matrix(w.J, h, E, piv, na)
        if k < 0:
            return np.inf
        n = na
        hi = 1.0 / h
        for st in range(N_STAGES):
            if st == 0:
                fst = f0
            else:  # f at t + alpha_st h, y + sum_j a_st,j k_j
                for i in range(n):
                    acc = y[i]
                    for j in range(st):
                        acc += A[st, j] * K[j, i]
                    ytmp[i] = acc
                ts = t + ALPHA[st] * h
                if ramp:
                    interp_inputs(ts, T, U, u)
                rhs(ts, ytmp, p, u, out, ftmp)
                fst = ftmp
            gh = GAMMA_I[st] * h  # b = f + gamma_st h df/dt + sum_j c_st,j k_j / h
            for i in range(n):
                acc = 0.0
                for j in range(st):
                    acc += C[st, j] * K[j, i]
                b[i] = fst[i] + gh * ft[i] + acc * hi
            solve_stage(E, piv, k, b, na)
            for i in range(n):
                K[st, i] = b[i]
        info[I_NFEV] += N_STAGES - 1
        if ramp:
            interp_inputs(t, T, U, u)
        return solution_and_error(y, ytmp, K, o.atol, o.rtol, w.ynew, na)

    return start, jacobian, step


def _segment_function(rhs, suffix: str, start, jacobian, step):
    """The compiled step loop over one segment."""

    @tagged(suffix, register_jitable)
    def segment(t0, t1, T, U, p, w, o, t_out, io, Yo, info, na):
        """Integrate ``w.y`` from ``t0`` to ``t1``; ``(status, next output index)``."""
        y, ynew, K, f0, u, out = w.y, w.ynew, w.K, w.f0, w.u, w.out
        ok, h = start(t0, t1, T, U, p, w, o, info)
        if not ok:
            record_failure(info, t0, np.nan)
            return ST_NONFINITE, io
        t = t0
        first, reject, errold, hold = True, False, 1.0, h
        need_jac, ramp, kn = True, o.tdep, 1
        while True:
            kn = next_knot(T, kn, t)  # steps never cross a knot
            tstop = T[kn]
            if t >= t1:
                return ST_OK, io
            if info[I_NACC] + info[I_NREJ] >= o.max_steps:
                record_failure(info, t, h)
                return ST_MAX_STEPS, io
            if not (h >= H_MIN_EPS * max(abs(t), abs(tstop))):
                record_failure(info, t, h)
                return ST_UNDERFLOW, io
            h = min(h, o.h_max)
            hit = t + KNOT_STRETCH * h >= tstop
            if hit:
                h = tstop - t
            if need_jac:
                ramp = o.tdep or inputs_ramp(U, kn)
                jacobian(t, t0, tstop, T, U, p, w, o, ramp, info)
                need_jac = False
            err = step(t, h, T, U, p, w, o, ramp, info, na)
            if not np.isfinite(err):
                info[I_NREJ] += 1
                reject = True
                h *= FAILED_STEP_SHRINK
                continue
            hnew, first, hold, errold = controller(h, err, first, reject, hold, errold)
            if err > 1.0:
                info[I_NREJ] += 1
                reject = True
                h = hnew
                continue
            reject = False
            info[I_NACC] += 1
            tn = tstop if hit else t + h
            # b, ftmp and f0 are free once the step is accepted (f0 is made anew below;
            # ytmp is not: it holds the inert states): the coefficients
            io = dense_rows(t_out, io, t, h, tn, y, ynew, K, Yo, w.b, w.ftmp, f0)
            copy_to(ynew, y)
            t = tn
            interp_inputs(t, T, U, u)
            rhs(t, y, p, u, out, f0)
            info[I_NFEV] += 1
            if not (all_finite(f0) and all_finite(y)):
                record_failure(info, t, h)
                return ST_NONFINITE, io
            need_jac = True
            h = hnew

    return segment


def _kernel(suffix: str, segment, n_out: int, key: float, cache: bool):
    """The compiled entry point over designs ``lo..hi-1`` (releases the GIL)."""

    @tagged(suffix, register_jitable)
    def solve_one(y0, p, segt, segK, segT, segU, nseg, t_out, o, Yo, info, wf, wK, wJ, wE,
                  wi, na):
        fill(info, 0.0)
        info[I_TFAIL] = np.nan
        info[I_HFAIL] = np.nan
        w = work_views(wf, wK, wJ, wE, wi, y0, segU.shape[2], n_out)
        io = fill_rows(t_out, 0, segt[0, 0], w.y, Yo)
        status = ST_OK
        for s in range(nseg):
            K = segK[s]
            status, io = segment(segt[s, 0], segt[s, 1], segT[s, :K], segU[s, :K, :], p, w,
                                 o, t_out, io, Yo, info, na)
            if status != ST_OK:
                break
        if status != ST_OK:
            fill(w.y, np.nan)  # the rows after a failure
        io = fill_rows(t_out, io, np.inf, w.y, Yo)
        info[I_STATUS] = status
        info[I_KEY] = stamp(key)

    # _nrt=False: no reference counting (and no allocation) inside; see work_views
    @tagged(suffix, numba.njit(cache=cache, nogil=True, error_model="numpy", _nrt=False))
    def kernel(lo, hi, Y0, P, segt, segK, segT, segU, nseg, t_out, rtol, atol, jscale,
               max_steps, h_max, tdep, Yout, info, NA, wf, wK, wJ, wE, wi):
        o = Opts(rtol, atol, jscale, max_steps, h_max, tdep)
        ms = segt.shape[0]
        for d in range(lo, hi):
            ds = d if ms > 1 else 0
            solve_one(Y0[d], P[d], segt[ds], segK[ds], segT[ds], segU[ds], nseg[ds],
                      t_out, o, Yout[d], info[d], wf, wK, wJ, wE, wi, NA[d])
        stamp(key)

    return kernel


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
    rhs : register_jitable function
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
    jac : register_jitable function, optional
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
    start, jacobian, step = _stage_functions(rhs, suffix, groups, mask, jac)
    segment = _segment_function(rhs, suffix, start, jacobian, step)
    kernel = _kernel(suffix, segment, n_out, full_key, cache)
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

def _run(integ: Integrator, Y0: np.ndarray, P: np.ndarray, segs_list, t_out, rtol, atol,
         jscale, max_steps, h_max, parallel: bool, workers: int | None, check: bool = True,
         n_active=None):
    """Validate (unless ``check`` is False), pack, run the kernel (serially or on
    threads); the raw info array."""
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

    if not parallel or workers == 1 or m < 2:
        run(0, m)
    else:
        # small chunks handed out dynamically: designs differ in cost
        chunk = max(1, min(32, m // (TASKS_PER_WORKER * workers)))
        bounds = [(i, min(i + chunk, m)) for i in range(0, m, chunk)]
        with ThreadPoolExecutor(max_workers=workers) as ex:
            for _ in ex.map(lambda b: run(*b), bounds):
                pass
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
                    n_active=None) -> FastBatch:
    """Integrate ``m`` problems with one compiled integrator.

    ``segs_per_design`` is one list of segments per design, or a single list shared by
    all.  ``jscale`` (n,) sets the Jacobian perturbation: ``sqrt(eps) max(|y_j|,
    jscale_j)`` (default ``jscale = 1e-5``, as in rodas.f); ``h_max`` caps the step
    size [s].  ``parallel`` runs chunks of designs on a pool of
    ``n_workers`` threads (default: the usable cores; the kernel releases the GIL); the
    results do not depend on it.  ``check=False`` skips the checks of the segments, the
    output times, the initial states and the parameters, for a caller that built them
    itself (``simulate`` from a prepared scenario): the kernel checks no bounds, so
    malformed tables would be read out of bounds.  ``n_active`` (a whole number, or
    one per design; default all states): only the leading ``n_active`` states move, the
    states after them are *inert* (their derivative is zero and no derivative depends on
    them: the caller's promise, as the valve's unconnected cylinders, ``model.
    active_states``): they keep their initial values and the step's arithmetic skips
    them.  The same numbers as integrating them (their stages are exact zeros).
    """
    Y0 = np.asarray(Y0, dtype=float)
    P = np.asarray(P, dtype=float)
    segs_list, m = _segment_lists(segs_per_design, Y0, P)
    Y0 = as_rows("Y0", Y0, m, integ.n_states)
    P = as_rows("P", P, m, P.shape[-1])
    Yout, info, max_steps = _run(integ, Y0, P, segs_list, t_out, rtol, atol, jscale,
                                 max_steps, h_max, parallel, n_workers, check, n_active)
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
