"""The compiled pieces of the Rodas5P integrator that call the right-hand side.

:func:`column_groups` (the finite-difference Jacobian's column colouring) and the three
factories :func:`stage_functions`, :func:`segment_function` and :func:`kernel_function`
that :func:`flowdivider.simulation.rosenbrock.make_integrator` assembles into one
compiled kernel per right-hand side (closures over ``rhs`` and ``jac``, renamed and
cache-stamped by :mod:`flowdivider.simulation._jit`).  The method, its options and its
results are documented in :mod:`flowdivider.simulation.rosenbrock`; the pieces that do
not call ``rhs`` are in :mod:`flowdivider.simulation._rosenbrock_steps`.
"""

from __future__ import annotations

import numba
import numpy as np

from flowdivider.jitable import jitable
from flowdivider.scenarios.signals import interp_inputs
from flowdivider.simulation._jit import stamp, tagged
from flowdivider.simulation._linalg import all_finite, copy_to, fill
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
    N_STAGES,
    SQRT_EPS,
    ST_MAX_STEPS,
    ST_NONFINITE,
    ST_OK,
    ST_UNDERFLOW,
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
    work_views,
)

__all__ = ["column_groups", "kernel_function", "segment_function", "stage_functions"]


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


def stage_functions(rhs, suffix: str, groups: np.ndarray | None, mask: np.ndarray | None,
                     jac=None):
    """The compiled pieces that call ``rhs``: segment start, Jacobian, one step.

    One factory for the three closures (each under 50 lines): they share ``rhs`` (and
    ``jac``) and the name suffix, and numba needs them as closures over ``rhs``.

    Each unpacks the :data:`Work` fields it uses into locals first: the loops then
    index plain arrays (no reference counting of tuple members inside them)."""
    jit = tagged(suffix, jitable)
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


def segment_function(rhs, suffix: str, start, jacobian, step):
    """The compiled step loop over one segment."""

    @tagged(suffix, jitable)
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


def kernel_function(suffix: str, segment, n_out: int, key: float, cache: bool):
    """The compiled entry point over designs ``lo..hi-1`` (releases the GIL)."""

    # _nrt=False: no reference counting (and no allocation) inside; see work_views.
    # One function for the loop over designs and one design's segments: every level of
    # compiled calls costs a build of everything below it (numba finalises each
    # function whole), so the orchestration is not split further.
    @tagged(suffix, numba.njit(cache=cache, nogil=True, error_model="numpy", _nrt=False))
    def kernel(lo, hi, Y0, P, segt, segK, segT, segU, nseg, t_out, rtol, atol, jscale,
               max_steps, h_max, tdep, Yout, info, NA, wf, wK, wJ, wE, wi):
        o = Opts(rtol, atol, jscale, max_steps, h_max, tdep)
        ms = segt.shape[0]
        for d in range(lo, hi):
            ds = d if ms > 1 else 0
            inf, Yo = info[d], Yout[d]
            fill(inf, 0.0)
            inf[I_TFAIL] = np.nan
            inf[I_HFAIL] = np.nan
            w = work_views(wf, wK, wJ, wE, wi, Y0[d], segU.shape[3], n_out)
            io = fill_rows(t_out, 0, segt[ds, 0, 0], w.y, Yo)
            status = ST_OK
            for s in range(nseg[ds]):
                K = segK[ds, s]
                status, io = segment(segt[ds, s, 0], segt[ds, s, 1], segT[ds, s, :K],
                                     segU[ds, s, :K, :], P[d], w, o, t_out, io, Yo, inf,
                                     NA[d])
                if status != ST_OK:
                    break
            if status != ST_OK:
                fill(w.y, np.nan)  # the rows after a failure
            io = fill_rows(t_out, io, np.inf, w.y, Yo)
            inf[I_STATUS] = status
            inf[I_KEY] = stamp(key)

    return kernel
