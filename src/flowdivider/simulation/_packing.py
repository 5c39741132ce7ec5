"""Argument checks and packing for the compiled integrator (the Python side of it).

The kernels take flat arrays, one signature for every problem:

* ``segt (m, S, 2)``: ``(t0, t1)`` of each of a design's ``S`` segments [s];
* ``segK (m, S)``: how many table rows each segment uses;
* ``segT (m, S, K)``, ``segU (m, S, K, n_inputs)``: the input tables, padded to the
  longest (rows past ``segK`` are unused);
* ``nseg (m,)``: how many segments each design has.

A single design row (``m = 1``) is shared by every design of a batch.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.scenarios.signals import Segment

__all__ = ["as_rows", "check_options", "check_segments", "check_t_out", "n_workers",
           "pack_segments"]

_EPS = float(np.finfo(np.float64).eps)


def check_segments(segs: Sequence[Segment], n_inputs: int, what: str) -> None:
    """Raise :class:`ParameterError` unless ``segs`` are contiguous, finite tables of
    ``n_inputs`` inputs, each running from its ``t0`` to its ``t1``."""
    if len(segs) == 0:
        raise ParameterError(f"{what}: at least one segment is needed")
    prev = None
    for k, s in enumerate(segs):
        T = np.asarray(s.T, dtype=float)
        U = np.asarray(s.U, dtype=float)
        if not (np.isfinite(s.t0) and np.isfinite(s.t1) and s.t1 > s.t0):
            raise ParameterError(f"{what}: segment {k} needs finite t0 < t1, "
                                 f"got [{s.t0:g}, {s.t1:g}] s")
        if prev is not None and s.t0 != prev:
            raise ParameterError(f"{what}: segment {k} starts at {s.t0:g} s, not at the end "
                                 f"{prev:g} s of the previous one (segments must be contiguous)")
        if T.ndim != 1 or T.size < 1 or U.shape != (T.size, n_inputs):
            raise ParameterError(f"{what}: segment {k} tables must be T (K,) and "
                                 f"U (K, {n_inputs}), got {T.shape} and {U.shape}")
        if np.any(np.diff(T) <= 0) or not (np.all(np.isfinite(T)) and np.all(np.isfinite(U))):
            raise ParameterError(f"{what}: segment {k} table times must be finite and "
                                 "strictly increasing, its inputs finite")
        if T[0] != s.t0 or T[-1] != s.t1:
            raise ParameterError(f"{what}: segment {k} table must run from t0 = {s.t0:g} s "
                                 f"to t1 = {s.t1:g} s, got [{T[0]:g}, {T[-1]:g}] s")
        prev = s.t1


def pack_segments(segs_per_design: Sequence[Sequence[Segment]], n_inputs: int):
    """The flat, padded arrays of the module docstring:
    ``(segt, segK, segT, segU, nseg)``."""
    m = len(segs_per_design)
    S = max(len(s) for s in segs_per_design)
    K = max(np.asarray(g.T).size for s in segs_per_design for g in s)
    segt = np.zeros((m, S, 2))
    segK = np.ones((m, S), dtype=np.int64)
    segT = np.zeros((m, S, K))
    segU = np.zeros((m, S, K, n_inputs))
    nseg = np.zeros(m, dtype=np.int64)
    for d, segs in enumerate(segs_per_design):
        nseg[d] = len(segs)
        for k, g in enumerate(segs):
            T = np.asarray(g.T, dtype=float)
            segt[d, k] = (g.t0, g.t1)
            segK[d, k] = T.size
            segT[d, k, :T.size] = T
            segU[d, k, :T.size] = np.asarray(g.U, dtype=float).reshape(T.size, n_inputs)
    return segt, segK, segT, segU, nseg


def check_t_out(t_out, t_start: float, t_end: float) -> np.ndarray:
    """Output times as a contiguous float vector inside ``[t_start, t_end]`` [s]."""
    t = np.ascontiguousarray(t_out, dtype=float).ravel()
    if t.size == 0:
        raise ParameterError("t_out: at least one output time is needed")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ParameterError("t_out must be finite and non-decreasing")
    slack = 1e-12 * max(abs(t_start), abs(t_end), t_end - t_start)
    if t[0] < t_start - slack or t[-1] > t_end + slack:
        raise ParameterError(f"t_out must lie in the simulated interval [{t_start:g}, "
                             f"{t_end:g}] s, got [{t[0]:g}, {t[-1]:g}] s")
    return np.clip(t, t_start, t_end)


def _vec(name: str, a, n: int) -> np.ndarray:
    """A fresh, writable, contiguous float vector of length ``n`` (one numba signature)."""
    try:
        return np.array(np.broadcast_to(np.asarray(a, dtype=float), (n,)), dtype=float)
    except ValueError:
        raise ParameterError(f"{name} must be a scalar or have {n} entries, "
                             f"got shape {np.shape(a)}") from None


def _positive_vec(name: str, a, n: int) -> np.ndarray:
    if isinstance(a, np.ndarray) and a.shape == (n,) and a.dtype == np.float64:
        v = a.copy()  # the common case (the model's tolerance vectors): no broadcast
    else:
        v = _vec(name, a, n)
    # min > 0 is False for a NaN (min propagates it); max < inf excludes infinity
    if not (v.min() > 0 and v.max() < math.inf):
        raise ParameterError(f"{name} must be > 0 and finite for every state")
    return v


def check_options(rtol, atol, jscale, max_steps, h_max, n: int):
    """Checked ``(rtol, atol (n,), jscale (n,), max_steps, h_max)``; defaults ``atol =
    1e-6``, ``jscale = 1e-5`` (rodas.f), ``h_max = inf``."""
    rtol = float(rtol)
    if not (np.isfinite(rtol) and rtol > 0):
        raise ParameterError(f"rtol = {rtol!r} must be > 0")
    if rtol < 100 * _EPS:
        raise ParameterError(f"rtol = {rtol:g} must be at least {100 * _EPS:.3g}")
    atol = _positive_vec("atol", 1e-6 if atol is None else atol, n)
    js = _positive_vec("jscale", 1e-5 if jscale is None else jscale, n)
    max_steps = int(max_steps)
    if max_steps < 1:
        raise ParameterError(f"max_steps = {max_steps} must be >= 1")
    h_max = math.inf if h_max is None else float(h_max)
    if not h_max > 0:
        raise ParameterError(f"h_max = {h_max!r} s must be > 0")
    return rtol, atol, js, max_steps, h_max


def as_rows(name: str, a, m: int, width: int) -> np.ndarray:
    """``a`` as a contiguous ``(m, width)`` float array; a single row is shared."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = np.broadcast_to(a, (m, a.size))
    if a.shape != (m, width):
        raise ParameterError(f"{name} must have shape ({m}, {width}) (or ({width},)), "
                             f"got {a.shape}")
    return np.ascontiguousarray(a)


def n_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
