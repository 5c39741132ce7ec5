"""Compiled evaluations of the model along a state history: inputs, outputs, guesses.

The inputs come from :func:`flowdivider.scenarios.signals.interp_inputs`, the one
interpolator of the reference and the compiled integrator; the initial-state guesses
from :func:`flowdivider.steady._ideal_guess_core` (the ideal model, Eqs. 1-6).
"""

from __future__ import annotations

import os
import threading

import numpy as np
from numba import njit

from flowdivider import model as m
from flowdivider.scenarios.signals import interp_inputs
from flowdivider.simulation._jit import source_key, stamp, tag, tagged, valve_sources
from flowdivider.steady import N_Z, N_ZP, _ideal_guess_core

__all__ = ["guesses_nb", "inputs_at", "load_flows_nb", "outputs_series_nb"]

_NS, _NO = m.N_STATES, m.N_OUTPUTS


def inputs_at(segs, signals, t: np.ndarray, shared: bool = False) -> np.ndarray:
    """Inputs at the (increasing) times ``t`` [s] from the segment tables (right values
    at jumps), by linear interpolation inside each segment (compiled).  ``signals`` is
    not used (the tables hold the inputs); it stays for the callers.

    The series of read-only tables (:func:`~flowdivider.scenarios.signals.segments`
    hands out the same ones for the same signals) on a read-only grid (a scenario's) is
    kept (:data:`INPUTS_CACHE` of them): ``shared=True`` may return that read-only
    array itself, else a copy is returned.
    """
    if INPUTS_CACHE < 1 or not (isinstance(t, np.ndarray) and not t.flags.writeable and all(
            not (s.T.flags.writeable or s.U.flags.writeable) for s in segs)):
        return _inputs_at(segs, t)
    key = (id(t), *map(id, segs))
    hit = _inputs_kept.get(key)  # the entry holds t and the segments: ids not reused
    if hit is None or hit[0] is not t or any(a is not b for a, b in zip(hit[1], segs,
                                                                         strict=True)):
        U = _inputs_at(segs, t)
        U.flags.writeable = False  # kept read-only; handed out as views, which cannot
        # be made writable again (numpy refuses for a view of a read-only array)
        with _inputs_lock:
            while _inputs_kept and len(_inputs_kept) >= INPUTS_CACHE:
                _inputs_kept.pop(next(iter(_inputs_kept)))  # the oldest
            _inputs_kept[key] = hit = (t, tuple(segs), U)
    return hit[2].view() if shared else hit[2].copy()


#: how many input series :func:`inputs_at` keeps
INPUTS_CACHE = 64
_inputs_kept: dict[tuple, tuple] = {}
_inputs_lock = threading.Lock()


def _forget_inputs() -> None:
    """In a forked child: a fresh lock (the parent's may have been held by another of
    its threads at the fork)."""
    global _inputs_lock
    _inputs_lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_inputs)


def _inputs_at(segs, t: np.ndarray) -> np.ndarray:
    """:func:`inputs_at` itself."""
    T = np.concatenate([s.T for s in segs]).astype(float)
    U = np.ascontiguousarray(np.concatenate([s.U for s in segs]), dtype=float)
    start = np.cumsum([0] + [s.T.size for s in segs])
    t = np.ascontiguousarray(t, dtype=float)
    if not t.flags.writeable:  # a scenario's shared grid: one argument type for all
        t = t.copy()
    out = np.empty((t.size, U.shape[1]))
    inputs_series_nb(t, T, U, start, out)
    return out


def _build(key: float):
    """The model-dependent kernels, closing over a stamp of the sources they inline
    (see :mod:`flowdivider.simulation._jit`)."""
    suffix = tag("outputs", key)

    # _nrt=False: no reference counting of the table slices (allocates nothing)
    @tagged(suffix, njit(cache=True, nogil=True, _nrt=False))
    def inputs_series(t, T, U, start, out):  # pragma: no cover - compiled
        """Segment ``k`` owns ``T[start[k]:start[k+1]]``; a time on a boundary belongs
        to the later segment (right values at jumps), the last point to the last one."""
        n_seg = start.size - 1
        k = 0
        stamp(key)
        for i in range(t.size):
            ti = t[i]
            while k < n_seg - 1 and ti >= T[start[k + 1]]:
                k += 1
            a, b = start[k], start[k + 1]
            interp_inputs(ti, T[a:b], U[a:b], out[i])

    # numpy's division semantics, as in the integrator that made Y (and the model's
    # cached build, flowdivider.model.model_eval_once)
    @tagged(suffix, njit(cache=True, nogil=True, _nrt=False, error_model="numpy"))
    def outputs_series(Y, p, U, out, dy):  # pragma: no cover - compiled
        """``out[i]`` the outputs at ``Y[i]``, ``U[i]`` (``dy``: work, N_STATES)."""
        stamp(key)
        for i in range(Y.shape[0]):
            m.model_eval_once(Y[i], p, U[i], dy, out[i])

    @tagged(suffix, njit(cache=True, nogil=True, _nrt=False))
    def load_flows_series(Y, P, UU, OUT):  # pragma: no cover - compiled
        """``OUT[r, i, O_QL1/O_QL2]``: the load flows of run ``r`` at sample ``i``
        (``model.load_flows_at``, the model's own load law); nothing else is written."""
        stamp(key)
        for r in range(Y.shape[0]):
            for i in range(Y.shape[1]):
                q1, q2 = m.load_flows_at(Y[r, i], P[r], UU[r, i])
                OUT[r, i, m.O_QL1] = q1
                OUT[r, i, m.O_QL2] = q2

    @tagged(suffix, njit(cache=True, nogil=True))
    def guesses(P, U0):  # pragma: no cover - compiled
        """Initial-state guesses for many designs (``steady._ideal_guess`` compiled)."""
        n = P.shape[0]
        Y = np.zeros((n, _NS))
        z = np.empty(N_Z)
        stamp(key)
        for i in range(n):
            _ideal_guess_core(P[i], U0[i], z)
            Y[i, m.S_X] = z[0]
            for j in range(N_ZP):
                Y[i, m.S_PS + j] = z[1 + j]
            Y[i, m.S_YD1] = z[8]
            Y[i, m.S_YD2] = z[9]
            Y[i, m.S_PC1] = U0[i, m.U_PC1]
            Y[i, m.S_PC2] = U0[i, m.U_PC2]
        return Y

    return inputs_series, outputs_series, load_flows_series, guesses


#: ``outputs_series_nb(Y, p, U)``: the model's algebraic outputs (N, N_OUTPUTS) along a
#: history; ``guesses_nb(P, U0)``: ideal-model initial states (m, N_STATES);
#: ``inputs_series_nb(t, T, U, start, out)``: the kernel of :func:`inputs_at`;
#: ``load_flows_nb(Y, P, UU, OUT)``: the load-flow columns of ``OUT`` (m, n, k) for the
#: runs ``Y`` (m, n, N_STATES, read-only), ``P`` (m, N_PARAMS), ``UU`` (m, n, N_INPUTS)
inputs_series_nb, _outputs_series, load_flows_nb, guesses_nb = _build(
    source_key(valve_sources()))


def outputs_series_nb(Y: np.ndarray, p: np.ndarray, U: np.ndarray) -> np.ndarray:
    """The model's algebraic outputs (N, N_OUTPUTS) along the states ``Y`` (N,
    N_STATES) with the inputs ``U`` (N, N_INPUTS) and parameters ``p`` (compiled)."""
    out = np.empty((Y.shape[0], _NO))
    _outputs_series(np.ascontiguousarray(Y, dtype=float), np.ascontiguousarray(p, dtype=float),
                    np.ascontiguousarray(U, dtype=float), out, np.empty(_NS))
    return out
