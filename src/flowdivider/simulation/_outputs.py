"""Compiled evaluation of the model's algebraic outputs along a state history."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from flowdivider import model as m
from flowdivider.simulation.fast import _model_sources, _stamp, _tag, _tagged, source_key
from flowdivider.steady import _ideal_guess_core

_NS, _NO = m.N_STATES, m.N_OUTPUTS


@njit(cache=True, nogil=True)
def _inputs_nb(t, T, U, start):  # pragma: no cover - compiled
    """Segment ``k`` owns ``T[start[k]:start[k+1]]``; a time on a boundary belongs to
    the later segment (right values at jumps), the last point to the last segment."""
    n_seg = start.size - 1
    out = np.empty((t.size, U.shape[1]))
    k = 0
    for i in range(t.size):
        ti = t[i]
        while k < n_seg - 1 and ti >= T[start[k + 1]]:
            k += 1
        a, b = start[k], start[k + 1]
        if ti <= T[a]:
            out[i, :] = U[a]
        elif ti >= T[b - 1]:
            out[i, :] = U[b - 1]
        else:
            j = a
            while T[j + 1] < ti:
                j += 1
            w = (ti - T[j]) / (T[j + 1] - T[j])
            out[i, :] = U[j] + w * (U[j + 1] - U[j])
    return out


def inputs_at(segs, signals, t: np.ndarray) -> np.ndarray:
    """Inputs at the (increasing) times ``t`` from the segment tables (right values at
    jumps), by linear interpolation inside each segment (compiled)."""
    T = np.concatenate([s.T for s in segs])
    U = np.concatenate([s.U for s in segs])
    start = np.cumsum([0] + [s.T.size for s in segs])
    return _inputs_nb(np.asarray(t, dtype=float), T, U, start)



def _build(stamp: float):
    """The model-dependent kernels, closing over a stamp of the sources they inline
    (``model.py``, ``physics/*.py``, ``steady.py``): numba's on-disk cache does not
    notice edits to called functions, the stamp makes an edit recompile them (the same
    guard as ``fast.py``)."""
    tag = _tag("outputs", stamp)

    @_tagged(tag, njit(cache=True, nogil=True))
    def outputs_series(Y, p, U):  # pragma: no cover - compiled
        n = Y.shape[0]
        out = np.empty((n, _NO))
        dy = np.empty(_NS)
        o = np.empty(_NO)
        _stamp(stamp)
        for i in range(n):
            m.model_eval(Y[i], p, U[i], dy, o)
            out[i, :] = o
        return out

    @_tagged(tag, njit(cache=True, nogil=True))
    def guesses(P, U0):  # pragma: no cover - compiled
        """Initial-state guesses for many designs (``steady._ideal_guess`` compiled)."""
        n = P.shape[0]
        Y = np.zeros((n, _NS))
        z = np.empty(8)
        _stamp(stamp)
        for i in range(n):
            _ideal_guess_core(P[i], U0[i], z)
            Y[i, m.S_X] = z[0]
            for j in range(7):
                Y[i, m.S_PS + j] = z[1 + j]
            Y[i, m.S_PC1] = U0[i, m.U_PC1]
            Y[i, m.S_PC2] = U0[i, m.U_PC2]
        return Y

    return outputs_series, guesses


outputs_series_nb, guesses_nb = _build(
    source_key([*_model_sources(), Path(__file__).resolve().parents[1] / "steady.py"]))
