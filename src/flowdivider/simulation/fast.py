r"""The compiled simulation core: an adaptive Rosenbrock integrator (Rodas4) in numba.

Everything that runs per step is compiled (``numba.njit(cache=True)``): the model
right-hand side (:func:`flowdivider.model.model_eval`, the same function the scipy
reference integrates), the input interpolation (the arithmetic of
:func:`flowdivider.scenarios.signals.interp_inputs`),
a finite-difference Jacobian, a hand LU, the Rodas4 stages, the step-size controller and
the dense output.  Python only validates the arguments, packs the segments into flat
arrays, and wraps the results.

Method
------
Rodas4 (Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed., 1996,
Sec. IV.7; the coefficients of Hairer's ``rodas.f``, ``METH = 1``): a 6-stage,
order-4, stiffly accurate, L-stable Rosenbrock method with an embedded order-3 error
estimate and a continuous (dense) output of order 3.  Each step solves, with one LU of
``E = I/(gamma h) - J`` (``gamma = 1/4``),

.. math::
    E\,k_i = f\Big(t + \alpha_i h,\; y + \sum_{j<i} a_{ij} k_j\Big)
             + \frac{1}{h}\sum_{j<i} c_{ij} k_j + \gamma_i h\, \frac{\partial f}{\partial t}

for ``i = 1..6``; ``y_{n+1} = y + \sum_{j\le 5} a_{6j} k_j + k_6`` (stiffly accurate: the
solution is the last stage's argument plus ``k_6``), and ``k_6`` is the error estimate
(the difference to the embedded order-3 solution).  ``J`` is a forward-difference Jacobian with
perturbation ``sqrt(eps) max(|y_j|, scale_j)``, recomputed at every step (Rosenbrock
methods need the exact Jacobian for their order).  ``df/dt`` is a forward difference
in ``t`` taken only where the inputs ramp (the model depends on time only through
them).  Steps never cross an input-table knot: inside a segment the inputs are linear
between knots, so the right-hand side is smooth over every step.

Step size: Hairer's error norm ``sqrt(mean((err_i / (atol_i + rtol max(|y_i|,
|y_new_i|)))^2))`` and the predictive (Gustafsson) controller of ``rodas.f``
(safety 0.9, growth at most 6x, shrink at most 5x per step, no growth right after a
rejection); a non-finite stage or a singular ``E`` rejects the step and quarters
``h``.  Each segment starts afresh (Hairer's starting-step estimate, a new Jacobian).

Failures are reported, never silent: a status code, the time, and NaN only in the
output rows after the failure (see :data:`STATUS_MESSAGES`).

Compilation is cached on disk.  numba invalidates its cache only when the file that
defines a function changes, not when a function it calls changes, so every compiled
kernel here closes over a hash of the sources it inlines (``model.py``,
``physics/*.py``): editing the model recompiles instead of silently reusing stale code.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
from numba.extending import register_jitable

from flowdivider.errors import ParameterError
from flowdivider.model import (
    N_INPUTS,
    N_OUTPUTS,
    N_PARAMS,
    N_STATES,
    P_AE,
    P_BETA,
    P_MASS,
    P_VA,
    P_VB0,
    P_VL,
    P_VSRC,
    S_PC1,
    S_PC2,
    S_PS,
    S_V,
    S_X,
    STATE_SCALE,
    U_PC1,
    U_PC2,
    U_QS,
    model_eval,
)
from flowdivider.scenarios.signals import Segment

__all__ = [
    "STATUS_MESSAGES",
    "FastBatch",
    "FastRun",
    "Integrator",
    "equilibrium_fast",
    "equilibrium_fast_batch",
    "integrate",
    "integrate_batch",
    "make_integrator",
    "rhs_compiled",
    "run_fast",
    "run_fast_batch",
    "source_key",
]

# ---------------------------------------------------------------- status codes
ST_OK = 0
ST_UNDERFLOW = 1
ST_MAX_STEPS = 2
ST_NONFINITE = 3
#: what each status code means
STATUS_MESSAGES = {
    ST_OK: "ok",
    ST_UNDERFLOW: "step size underflow",
    ST_MAX_STEPS: "too many steps",
    ST_NONFINITE: "non-finite state or derivative",
}

# info vector written by the kernel for each run
_I_STATUS, _I_TFAIL, _I_HFAIL, _I_NACC, _I_NREJ, _I_NJAC, _I_NFEV, _I_KEY = range(8)
_N_INFO = 8

# ---------------------------------------------------------------- Rodas4 coefficients
# Hairer & Wanner, Solving ODEs II, Sec. IV.7; the digits of rodas.f (ROCOE, METH = 1).
_GAMMA = 0.25
_C2, _C3, _C4 = 0.386, 0.21, 0.63
_D1, _D2, _D3, _D4 = 0.25, -0.1043, 0.1035, -0.3620000000000023e-01
_A21 = 0.1544000000000000e01
_A31, _A32 = 0.9466785280815826e00, 0.2557011698983284e00
_A41, _A42, _A43 = 0.3314825187068521e01, 0.2896124015972201e01, 0.9986419139977817e00
_A51, _A52 = 0.1221224509226641e01, 0.6019134481288629e01
_A53, _A54 = 0.1253708332932087e02, -0.6878860361058950e00
_C21 = -0.5668800000000000e01
_C31, _C32 = -0.2430093356833875e01, -0.2063599157091915e00
_C41, _C42, _C43 = -0.1073529058151375e00, -0.9594562251023355e01, -0.2047028614809616e02
_C51, _C52 = 0.7496443313967647e01, -0.1024680431464352e02
_C53, _C54 = -0.3399990352819905e02, 0.1170890893206160e02
_C61, _C62, _C63 = 0.8083246795921522e01, -0.7981132988064893e01, -0.3152159432874371e02
_C64, _C65 = 0.1631930543123136e02, -0.6058818238834054e01
# dense output
_E21, _E22, _E23 = 0.1012623508344586e02, -0.7487995877610167e01, -0.3480091861555747e02
_E24, _E25 = -0.7992771707568823e01, 0.1025137723295662e01
_E31, _E32, _E33 = -0.6762803392801253e00, 0.6087714651680015e01, 0.1643084320892478e02
_E34, _E35 = 0.2476722511418386e02, -0.6594389125716872e01

# the same coefficients as tables, row = stage (0-based); stage 5 evaluates at y5 + k5
_RALPHA = np.array([0.0, _C2, _C3, _C4, 1.0, 1.0])
_RGAM = np.array([_D1, _D2, _D3, _D4, 0.0, 0.0])
_RA = np.zeros((6, 6))
_RC = np.zeros((6, 6))
_RA[1, :1] = (_A21,)
_RA[2, :2] = (_A31, _A32)
_RA[3, :3] = (_A41, _A42, _A43)
_RA[4, :4] = (_A51, _A52, _A53, _A54)
_RA[5, :5] = (_A51, _A52, _A53, _A54, 1.0)
_RC[1, :1] = (_C21,)
_RC[2, :2] = (_C31, _C32)
_RC[3, :3] = (_C41, _C42, _C43)
_RC[4, :4] = (_C51, _C52, _C53, _C54)
_RC[5, :5] = (_C61, _C62, _C63, _C64, _C65)

_EPS = float(np.finfo(np.float64).eps)
_SQRT_EPS = math.sqrt(_EPS)
# controller (rodas.f defaults): h_new = h / fac, fac in [1/6, 5]
_SAFE = 0.9
_FAC_MIN = 1.0 / 6.0  # largest growth 6x
_FAC_MAX = 5.0  # largest shrink 5x


def source_key(paths) -> float:
    """A stamp of source files (for :func:`make_integrator`'s ``key``) [-].

    numba's cache does not notice edits to the functions a kernel calls; a kernel that
    closes over this stamp of their files is recompiled when they change.
    """
    h = hashlib.sha256()
    for f in paths:
        try:
            h.update(Path(f).read_bytes())
        except OSError:
            h.update(str(f).encode())
    return float(int.from_bytes(h.digest()[:6], "little"))


def _model_sources() -> list[Path]:
    """The files whose code the model kernels inline: the model and its physics."""
    root = Path(__file__).resolve().parent.parent
    return [root / "model.py", *sorted((root / "physics").glob("*.py"))]


def _tag(*parts) -> str:
    """A short, stable name suffix for the functions a factory compiles."""
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:12]


def _tagged(tag: str, decorator):
    """Rename a factory-made function, then apply the numba decorator.

    numba names compiled functions by qualified name plus a per-process counter, so two
    closures of one factory (``solve_one`` of the model and of another right-hand side)
    cached by different processes can get the same symbol, and a process that loads
    both links one kernel to the other's code.  A tag that depends on the right-hand
    side and its source stamp keeps the names (and the cache files) apart.
    """
    def wrap(fn):
        fn.__name__ = f"{fn.__name__}_{tag}"
        fn.__qualname__ = f"{fn.__qualname__}_{tag}"
        return decorator(fn)
    return wrap


@register_jitable
def _stamp(key):
    """No-op.  Referencing ``key`` makes it a closure variable of the calling kernel,
    and numba hashes closure variables into the cache key (see the module docstring)."""
    return key


# ---------------------------------------------------------------- linear algebra
@register_jitable
def _lu_factor(A, piv):
    """In-place LU with partial pivoting (Doolittle); False if singular or non-finite."""
    n = A.shape[0]
    for k in range(n):
        m = k
        amax = abs(A[k, k])
        for i in range(k + 1, n):
            a = abs(A[i, k])
            if a > amax:
                amax = a
                m = i
        if not (amax > 0.0) or not np.isfinite(amax):
            return False
        piv[k] = m
        if m != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[m, j]
                A[m, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            lik = A[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= lik * A[k, j]
    return True


@register_jitable
def _lu_solve(A, piv, b):
    """Solve ``A x = b`` in place in ``b`` with the factors of :func:`_lu_factor`."""
    n = A.shape[0]
    for k in range(n):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@register_jitable
def _interp(t, T, U, u):
    """:func:`flowdivider.scenarios.signals.interp_inputs` in scalar loops: the same arithmetic, so
    bitwise the same inputs (``k = searchsorted(T, t) - 1``, ``U[k] + w (U[k+1] - U[k])``),
    but it compiles in a fraction of the time (numba's array expressions are costly to
    compile); ``tests/test_fast_core.py`` checks the equality."""
    n = T.size
    m = U.shape[1]
    if t <= T[0]:
        for j in range(m):
            u[j] = U[0, j]
        return
    if t >= T[n - 1]:
        for j in range(m):
            u[j] = U[n - 1, j]
        return
    lo = 0
    hi = n
    while lo < hi:  # bisect_left: first index with T[i] >= t
        mid = (lo + hi) // 2
        if T[mid] < t:
            lo = mid + 1
        else:
            hi = mid
    k = lo - 1
    w = (t - T[k]) / (T[k + 1] - T[k])
    for j in range(m):
        u[j] = U[k, j] + w * (U[k + 1, j] - U[k, j])


@register_jitable
def _all_finite(a):
    for i in range(a.size):
        if not np.isfinite(a[i]):
            return False
    return True


@register_jitable
def _dense(y, ynew, K, s, out):
    """Rodas4's continuous output at ``s = (t - t_n)/h`` in [0, 1] (rodas.f CONTRO)."""
    s1 = 1.0 - s
    for i in range(y.size):
        c3 = _E21 * K[0, i] + _E22 * K[1, i] + _E23 * K[2, i] + _E24 * K[3, i] + _E25 * K[4, i]
        c4 = _E31 * K[0, i] + _E32 * K[1, i] + _E33 * K[2, i] + _E34 * K[3, i] + _E35 * K[4, i]
        out[i] = y[i] * s1 + s * (ynew[i] + s1 * (c3 + s * c4))


# ---------------------------------------------------------------- the integrator
@dataclass(frozen=True)
class Integrator:
    """A compiled Rodas4 integrator specialised to one right-hand side.

    Built by :func:`make_integrator`; run with :func:`integrate` / :func:`integrate_batch`.
    ``kernel(lo, hi, Y0, P, segt, segK, segT, segU, nseg, t_out, rtol, atol, jscale,
    max_steps, h_max, tdep, Yout, info)`` integrates the designs ``lo..hi-1`` of packed
    arrays (see :func:`_pack_segments`) and releases the GIL, so threads can share a
    batch.  The kernel is generic in the sizes: one compiled ``rhs`` may serve several
    problems (``dataclasses.replace(integ, n_states=..., n_inputs=...)``).
    """

    kernel: object
    n_states: int
    n_inputs: int
    time_dependent: bool = False
    name: str = "rhs"


def make_integrator(rhs, n_states: int, n_inputs: int, n_out: int = 1, *,
                    time_dependent: bool = False, cache: bool = True,
                    key: float = 0.0, name: str = "") -> Integrator:
    """Compile a Rodas4 integrator for ``rhs`` (see the module docstring for the method).

    Parameters
    ----------
    rhs : register_jitable function
        ``rhs(t, y, p, u, out, dy)``: fill ``dy`` with ``dy/dt`` at time ``t`` [s],
        state ``y``, parameters ``p`` and inputs ``u`` (length ``n_inputs``, interpolated
        by the kernel in the segment's table as ``interp_inputs`` does); ``out`` (length
        ``n_out``) is a work array for it.
    n_states, n_inputs, n_out : int
        Sizes of the state, the input vector and the ``out`` work array.
    time_dependent : bool
        True if ``rhs`` depends on ``t`` other than through the input table; then
        ``df/dt`` is computed at every step, otherwise only where an input ramps.
    cache : bool
        Cache the compiled kernel on disk (numba ``cache=True``).
    key : float
        A stamp of the sources ``rhs`` depends on (:func:`source_key`); part of the
        cache key, so editing them recompiles.
    name : str
        For messages.
    """
    n_out = max(int(n_out), 1)
    stamp = float(key)
    tag = _tag(getattr(rhs, "__module__", ""), getattr(rhs, "__qualname__", repr(rhs)), stamp)

    @_tagged(tag, register_jitable)
    def solve_one(y0, p, segt, segK, segT, segU, nseg, t_out, rtol, atol, jscale,
                  max_steps, h_max, tdep, Yo, info):
        n = y0.size
        n_in = segU.shape[2]
        nt = t_out.size
        y = y0.copy()
        ynew = np.empty(n)
        f0 = np.empty(n)
        ft = np.zeros(n)
        ftmp = np.empty(n)
        ytmp = np.empty(n)
        b = np.empty(n)
        Kst = np.empty((6, n))
        J = np.empty((n, n))
        E = np.empty((n, n))
        piv = np.zeros(n, dtype=np.int64)
        u = np.zeros(n_in)
        out = np.zeros(n_out)
        status = 0
        tfail = np.nan
        hfail = np.nan
        nacc = 0
        nrej = 0
        njac = 0
        nfev = 0
        io = 0
        t = segt[0, 0]
        while io < nt and t_out[io] <= t:
            Yo[io, :] = y
            io += 1
        for s in range(nseg):
            t0 = segt[s, 0]
            t1 = segt[s, 1]
            K = segK[s]
            T = segT[s, :K]
            U = segU[s, :K, :]
            t = t0
            _interp(t, T, U, u)
            rhs(t, y, p, u, out, f0)
            nfev += 1
            if not (_all_finite(f0) and _all_finite(y)):
                status = 3
                tfail = t
                break
            # ---- Hairer's starting step (Solving ODEs I, Sec. II.4), error order 3
            d0 = 0.0
            d1 = 0.0
            for i in range(n):
                sc = atol[i] + rtol * abs(y[i])
                d0 += (y[i] / sc) ** 2
                d1 += (f0[i] / sc) ** 2
            d0 = math.sqrt(d0 / n)
            d1 = math.sqrt(d1 / n)
            if d0 < 1e-5 or d1 < 1e-5:
                h0 = 1e-6 * (t1 - t0)
            else:
                h0 = min(0.01 * d0 / d1, t1 - t0)
            for i in range(n):
                ytmp[i] = y[i] + h0 * f0[i]
            _interp(t + h0, T, U, u)
            rhs(t + h0, ytmp, p, u, out, ftmp)
            nfev += 1
            d2 = 0.0
            for i in range(n):
                sc = atol[i] + rtol * abs(y[i])
                d2 += ((ftmp[i] - f0[i]) / sc) ** 2
            d2 = math.sqrt(d2 / n) / h0
            dm = max(d1, d2)
            if not np.isfinite(dm):
                h = h0 * 1e-3
            elif dm <= 1e-15:
                h = max(1e-6 * (t1 - t0), h0 * 1e-3)
            else:
                h = (0.01 / dm) ** 0.25
            h = min(100.0 * h0, h, t1 - t0, h_max)
            # ---- step loop
            first = True
            reject = False
            errold = 1.0
            hold = h
            need_jac = True
            ramp = tdep
            kn = 1
            while True:
                # next knot of the input table after t (steps never cross one)
                while kn < K - 1 and T[kn] <= t:
                    kn += 1
                tstop = T[kn]
                if t >= t1:
                    break
                if nacc + nrej >= max_steps:
                    status = 2
                    tfail = t
                    hfail = h
                    break
                hmin = 16.0 * _EPS * max(abs(t), abs(tstop))
                if not (h >= hmin):
                    status = 1
                    tfail = t
                    hfail = h
                    break
                h = min(h, h_max)
                hit = False
                if t + 1.05 * h >= tstop:
                    h = tstop - t
                    hit = True
                if need_jac:
                    # do the inputs ramp on this piece of the table?
                    ramp = tdep
                    for j in range(n_in):
                        if U[kn, j] != U[kn - 1, j]:
                            ramp = True
                    _interp(t, T, U, u)
                    if ramp:
                        # df/dt by a forward difference inside the current piece
                        dt = _SQRT_EPS * max(abs(t), 1e-3 * (tstop - t0))
                        dt = min(dt, 0.5 * (tstop - t))
                        _interp(t + dt, T, U, u)
                        rhs(t + dt, y, p, u, out, ftmp)
                        nfev += 1
                        for i in range(n):
                            ft[i] = (ftmp[i] - f0[i]) / dt
                        _interp(t, T, U, u)
                    else:
                        for i in range(n):
                            ft[i] = 0.0
                    for j in range(n):
                        yj = y[j]
                        dj = _SQRT_EPS * max(abs(yj), jscale[j])
                        y[j] = yj + dj
                        dj = y[j] - yj
                        rhs(t, y, p, u, out, ftmp)
                        y[j] = yj
                        for i in range(n):
                            J[i, j] = (ftmp[i] - f0[i]) / dj
                    nfev += n
                    njac += 1
                    need_jac = False
                # ---- one Rodas4 step: stage i solves E k_i = f(t + alpha_i h,
                # y + sum_j a_ij k_j) + gamma_i h df/dt + sum_j c_ij k_j / h
                ok = True
                ghi = 1.0 / (_GAMMA * h)
                for i in range(n):
                    for j in range(n):
                        E[i, j] = -J[i, j]
                    E[i, i] += ghi
                if not _lu_factor(E, piv):
                    ok = False
                if ok:
                    hi_ = 1.0 / h
                    for st in range(6):
                        if st == 0:
                            ftmp[:] = f0
                        else:
                            for i in range(n):
                                acc = y[i]
                                for j in range(st):
                                    acc += _RA[st, j] * Kst[j, i]
                                ytmp[i] = acc
                            ts = t + _RALPHA[st] * h
                            if ramp:
                                _interp(ts, T, U, u)
                            rhs(ts, ytmp, p, u, out, ftmp)
                        gh = _RGAM[st] * h
                        for i in range(n):
                            acc = 0.0
                            for j in range(st):
                                acc += _RC[st, j] * Kst[j, i]
                            b[i] = ftmp[i] + gh * ft[i] + acc * hi_
                        _lu_solve(E, piv, b)
                        Kst[st, :] = b
                    nfev += 5
                    if ramp:
                        _interp(t, T, U, u)
                    err = 0.0
                    for i in range(n):
                        ynew[i] = ytmp[i] + Kst[5, i]
                        sk = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
                        err += (Kst[5, i] / sk) ** 2
                    err = math.sqrt(err / n)
                    if not np.isfinite(err):
                        ok = False
                if not ok:
                    nrej += 1
                    reject = True
                    h *= 0.25
                    continue
                # ---- controller (rodas.f, with Gustafsson's predictive step)
                fac = min(_FAC_MAX, max(_FAC_MIN, err ** 0.25 / _SAFE))
                hnew = h / fac
                if err <= 1.0:
                    if not first:
                        facgus = (hold / h) * (err * err / errold) ** 0.25 / _SAFE
                        facgus = min(_FAC_MAX, max(_FAC_MIN, facgus))
                        fac = max(fac, facgus)
                        hnew = h / fac
                    first = False
                    hold = h
                    errold = max(1e-2, err)
                    if reject:
                        hnew = min(hnew, h)
                    reject = False
                    nacc += 1
                    tn = tstop if hit else t + h
                    while io < nt and t_out[io] <= tn:
                        sfr = (t_out[io] - t) / h
                        sfr = min(max(sfr, 0.0), 1.0)
                        _dense(y, ynew, Kst, sfr, Yo[io])
                        io += 1
                    y[:] = ynew
                    t = tn
                    _interp(t, T, U, u)
                    rhs(t, y, p, u, out, f0)
                    nfev += 1
                    if not (_all_finite(f0) and _all_finite(y)):
                        status = 3
                        tfail = t
                        hfail = h
                        break
                    need_jac = True
                    h = hnew
                else:
                    nrej += 1
                    reject = True
                    h = hnew
            if status != 0:
                break
        if status == 0:
            while io < nt:
                Yo[io, :] = y
                io += 1
        else:
            while io < nt:
                Yo[io, :] = np.nan
                io += 1
        info[_I_STATUS] = status
        info[_I_TFAIL] = tfail
        info[_I_HFAIL] = hfail
        info[_I_NACC] = nacc
        info[_I_NREJ] = nrej
        info[_I_NJAC] = njac
        info[_I_NFEV] = nfev
        info[_I_KEY] = stamp

    @_tagged(tag, numba.njit(cache=cache, nogil=True, error_model="numpy"))
    def kernel(lo, hi, Y0, P, segt, segK, segT, segU, nseg, t_out, rtol, atol, jscale,
               max_steps, h_max, tdep, Yout, info):
        ms = segt.shape[0]
        for d in range(lo, hi):
            ds = d if ms > 1 else 0
            solve_one(Y0[d], P[d], segt[ds], segK[ds], segT[ds], segU[ds], nseg[ds],
                      t_out, rtol, atol, jscale, max_steps, h_max, tdep, Yout[d], info[d])

    return Integrator(kernel, int(n_states), int(n_inputs), bool(time_dependent),
                      name or getattr(rhs, "__name__", "rhs"))


# ---------------------------------------------------------------- packing and results
@dataclass(frozen=True)
class FastRun:
    """One compiled integration.

    Attributes
    ----------
    Y : (len(t_out), n_states) ndarray
        States at ``t_out`` (dense output); NaN rows after a failure only.
    status : int
        0 ok; 1 step size underflow; 2 too many steps; 3 non-finite state or derivative.
    message : str
        ``"ok"`` or what failed and at which time.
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
        return self.status == 0


@dataclass(frozen=True)
class FastBatch:
    """Many compiled integrations (one per design); failures are recorded, never raised.

    ``Y`` (m, len(t_out), n_states); ``status``, ``n_steps``, ``n_rejected``, ``n_jac``,
    ``t_fail`` (m,); ``messages`` one string per design (``"ok"`` or the failure).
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
        return self.status == 0


def _message(info: np.ndarray, max_steps: int) -> str:
    st = int(info[_I_STATUS])
    if st == ST_OK:
        return "ok"
    t, h = info[_I_TFAIL], info[_I_HFAIL]
    if st == ST_UNDERFLOW:
        return f"step size underflow (h = {h:.3g} s) at t = {t:.9g} s"
    if st == ST_MAX_STEPS:
        return f"too many steps (max_steps = {max_steps}) at t = {t:.9g} s"
    if st == ST_NONFINITE:
        return f"non-finite state or derivative at t = {t:.9g} s"
    return f"failure code {st} at t = {t:.9g} s"


def _check_segments(segs: Sequence[Segment], n_inputs: int, what: str) -> None:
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


def _pack_segments(segs_per_design: Sequence[Sequence[Segment]], n_inputs: int):
    """Flat arrays of the segments (padded): ``segt (m,S,2)``, ``segK (m,S)``,
    ``segT (m,S,K)``, ``segU (m,S,K,n_in)``, ``nseg (m,)``."""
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


def _check_t_out(t_out, t_start: float, t_end: float) -> np.ndarray:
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


def _check_tols(rtol, atol, n: int) -> tuple[float, np.ndarray]:
    rtol = float(rtol)
    if not (np.isfinite(rtol) and rtol > 0):
        raise ParameterError(f"rtol = {rtol!r} must be > 0")
    if rtol < 100 * _EPS:
        raise ParameterError(f"rtol = {rtol:g} must be at least {100 * _EPS:.3g}")
    a = _vec("atol", 1e-6 if atol is None else atol, n)
    if not (np.all(np.isfinite(a)) and np.all(a > 0)):
        raise ParameterError("atol must be > 0 and finite for every state")
    return rtol, a


def _as_rows(name: str, a, m: int, width: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = np.broadcast_to(a, (m, a.size))
    if a.shape != (m, width):
        raise ParameterError(f"{name} must have shape ({m}, {width}) (or ({width},)), "
                             f"got {a.shape}")
    return np.ascontiguousarray(a)


def _n_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _check_options(rtol, atol, jscale, max_steps, h_max, n: int):
    rtol, atol = _check_tols(rtol, atol, n)
    js = _vec("jscale", 1e-5 if jscale is None else jscale, n)
    if not (np.all(np.isfinite(js)) and np.all(js > 0)):
        raise ParameterError("jscale must be > 0 and finite for every state")
    max_steps = int(max_steps)
    if max_steps < 1:
        raise ParameterError(f"max_steps = {max_steps} must be >= 1")
    h_max = math.inf if h_max is None else float(h_max)
    if not h_max > 0:
        raise ParameterError(f"h_max = {h_max!r} s must be > 0")
    return rtol, atol, js, max_steps, h_max


def _run(integ: Integrator, Y0: np.ndarray, P: np.ndarray, segs_list, t_out, rtol, atol,
         jscale, max_steps, h_max, parallel: bool, n_workers: int | None):
    """Validate, pack, run the kernel (serially or on threads); the raw info array."""
    n = integ.n_states
    t_start, t_end = segs_list[0][0].t0, segs_list[0][-1].t1
    for i, s in enumerate(segs_list):
        what = f"design {i} segments" if len(segs_list) > 1 else "segments"
        _check_segments(s, integ.n_inputs, what)
        if s[0].t0 != t_start or s[-1].t1 != t_end:
            raise ParameterError(f"{what} span [{s[0].t0:g}, {s[-1].t1:g}] s, "
                                 f"not [{t_start:g}, {t_end:g}] s like design 0")
    t = _check_t_out(t_out, t_start, t_end)
    rtol, atol, js, max_steps, h_max = _check_options(rtol, atol, jscale, max_steps, h_max, n)
    if not (np.all(np.isfinite(Y0)) and np.all(np.isfinite(P))):
        raise ParameterError("initial states and parameters must be finite")
    m = Y0.shape[0]
    packed = _pack_segments(segs_list, integ.n_inputs)
    Yout = np.empty((m, t.size, n))
    info = np.zeros((m, _N_INFO))
    args = (Y0, P, *packed, t, rtol, atol, js, max_steps, h_max,
            bool(integ.time_dependent), Yout, info)
    workers = _n_workers() if n_workers is None else max(1, int(n_workers))
    if not parallel or workers == 1 or m < 2:
        integ.kernel(0, m, *args)
    else:
        # small chunks handed out dynamically: designs differ in cost
        chunk = max(1, min(32, m // (8 * workers)))
        bounds = [(i, min(i + chunk, m)) for i in range(0, m, chunk)]
        with ThreadPoolExecutor(max_workers=workers) as ex:
            for _ in ex.map(lambda b: integ.kernel(b[0], b[1], *args), bounds):
                pass
    return Yout, info, max_steps


def integrate_batch(integ: Integrator, Y0, P, segs_per_design, t_out, *, rtol: float = 1e-6,
                    atol=None, jscale=None, max_steps: int = 500_000,
                    h_max: float | None = None, parallel: bool = True,
                    n_workers: int | None = None) -> FastBatch:
    """Integrate ``m`` problems with one compiled integrator (see :func:`run_fast_batch`).

    ``segs_per_design`` is one list of segments per design, or a single list shared by
    all.  ``jscale`` (n,) sets the Jacobian perturbation: ``sqrt(eps) max(|y_j|,
    jscale_j)`` (default ``jscale = 1e-5``, as in rodas.f); ``h_max`` caps the step
    size [s].  ``parallel`` runs chunks of designs on a pool of
    ``n_workers`` threads (default: the usable cores; the kernel releases the GIL); the
    results do not depend on it.
    """
    n = integ.n_states
    Y0 = np.asarray(Y0, dtype=float)
    P = np.asarray(P, dtype=float)
    if len(segs_per_design) > 0 and isinstance(segs_per_design[0], Segment):
        segs_list = [list(segs_per_design)]
        m = Y0.shape[0] if Y0.ndim == 2 else (P.shape[0] if P.ndim == 2 else 1)
    else:
        segs_list = [list(s) for s in segs_per_design]
        m = len(segs_list)
        if m == 0:
            raise ParameterError("segs_per_design: at least one design is needed")
        first = segs_list[0]
        if all(len(s) == len(first) and all(a is b for a, b in zip(s, first, strict=True))
               for s in segs_list[1:]):
            segs_list = segs_list[:1]
    Y0 = _as_rows("Y0", Y0, m, n)
    P = _as_rows("P", P, m, P.shape[-1])
    Yout, info, max_steps = _run(integ, Y0, P, segs_list, t_out, rtol, atol, jscale,
                                 max_steps, h_max, parallel, n_workers)
    return FastBatch(
        Y=Yout, status=info[:, _I_STATUS].astype(np.int64),
        n_steps=info[:, _I_NACC].astype(np.int64),
        messages=[_message(info[d], max_steps) for d in range(m)],
        n_rejected=info[:, _I_NREJ].astype(np.int64),
        n_jac=info[:, _I_NJAC].astype(np.int64), t_fail=info[:, _I_TFAIL].copy(),
    )


def integrate(integ: Integrator, y0, p, segs: Sequence[Segment], t_out, *,
              rtol: float = 1e-6, atol=None, jscale=None, max_steps: int = 500_000,
              h_max: float | None = None) -> FastRun:
    """Integrate one problem with a compiled integrator (see :func:`run_fast`)."""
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
                                 t_out, rtol, atol, jscale, max_steps, h_max, False, 1)
    inf = info[0]
    return FastRun(Y=Yout[0], status=int(inf[_I_STATUS]), message=_message(inf, max_steps),
                   n_steps=int(inf[_I_NACC]), n_rejected=int(inf[_I_NREJ]),
                   n_jac=int(inf[_I_NJAC]), t_fail=float(inf[_I_TFAIL]),
                   n_fev=int(inf[_I_NFEV]))


# ---------------------------------------------------------------- the valve model
_KEY = source_key(_model_sources())


@register_jitable
def _model_rhs(t, y, p, u, out, dy):
    model_eval(y, p, u, dy, out)


_MODEL = make_integrator(_model_rhs, N_STATES, N_INPUTS, N_OUTPUTS, key=_KEY,
                         name="flowdivider model")
#: default absolute tolerance per state (same as the scipy reference backend)
DEFAULT_ATOL = 1e-6 * STATE_SCALE


def _model_args(p) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    if p.shape[-1] != N_PARAMS:
        raise ParameterError(f"p must have {N_PARAMS} parameters (model.build_params), "
                             f"got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ParameterError("p: every model parameter must be finite")
    return p


def run_fast(y0: np.ndarray, p: np.ndarray, segs: list[Segment], t_out: np.ndarray,
             rtol: float = 1e-6, atol: np.ndarray | None = None,
             max_steps: int = 500_000, *, h_max: float | None = None) -> FastRun:
    """Simulate the valve model with the compiled Rodas4 integrator.

    Parameters
    ----------
    y0 : (N_STATES,) initial state (SI, ``model.S_*`` layout)
    p : (N_PARAMS,) parameters (:func:`flowdivider.model.build_params`)
    segs : list of Segment
        Contiguous time segments with continuous inputs
        (:func:`flowdivider.scenarios.signals.segments`).
        The integration restarts (new step size, new Jacobian) at each ``t0``.
    t_out : (nt,) non-decreasing output times [s] inside ``[segs[0].t0, segs[-1].t1]``.
        A time on a segment boundary gets the state at the end of the earlier segment.
    rtol : float
        Relative tolerance [-].
    atol : (N_STATES,), optional
        Absolute tolerance per state (SI); default ``1e-6 * model.STATE_SCALE``.
    max_steps : int
        Largest number of step attempts (accepted plus rejected), all segments together.
    h_max : float, optional
        Largest step size [s] (default: none).  An L-stable method damps a mode it
        does not resolve even where that mode is physically *unstable*; cap the step
        (below ~1/|lambda| of the mode) to see such a growing oscillation.

    Returns
    -------
    FastRun
        ``status != 0`` on failure, with ``message`` and ``t_fail``; never raises for
        a numerical failure.
    """
    p = _model_args(p)
    if atol is None:
        atol = DEFAULT_ATOL
    return integrate(_MODEL, y0, p, segs, t_out, rtol=rtol, atol=atol, jscale=STATE_SCALE,
                     max_steps=max_steps, h_max=h_max)


def run_fast_batch(Y0: np.ndarray, P: np.ndarray, segs_per_design: Sequence[list[Segment]],
                   t_out: np.ndarray, rtol: float = 1e-6, atol: np.ndarray | None = None,
                   max_steps: int = 500_000, parallel: bool = True, *,
                   h_max: float | None = None) -> FastBatch:
    """Simulate ``m`` designs with the compiled integrator (one run each, as :func:`run_fast`).

    Parameters
    ----------
    Y0 : (m, N_STATES) initial states (a single (N_STATES,) row is shared)
    P : (m, N_PARAMS) parameters (a single row is shared)
    segs_per_design : one list of segments per design, or one list for all
        Tables may differ in length between designs (they are padded); every design
        must span the same time interval.
    t_out : (nt,) output times [s], shared.
    rtol, atol, max_steps, h_max : as :func:`run_fast`.
    parallel : bool
        Spread the designs over the machine's cores (threads; the compiled kernel
        releases the GIL).  Results are identical either way.

    Returns
    -------
    FastBatch
        Per-design ``status`` and ``messages``; failures are recorded, never raised.
    """
    P = _model_args(P)
    if atol is None:
        atol = DEFAULT_ATOL
    return integrate_batch(_MODEL, Y0, P, segs_per_design, t_out, rtol=rtol, atol=atol,
                           jscale=STATE_SCALE, max_steps=max_steps, h_max=h_max,
                           parallel=parallel)


# ---------------------------------------------------------------- compiled model helpers
# unknowns of the equilibrium: x, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2
_NZ = 8
_Z_SCALE = np.array([1e-3] + [1e6] * 7)


def _build_model_helpers(key: float):
    stamp = float(key)
    tag = _tag("model helpers", stamp)

    @_tagged(tag, numba.njit(cache=True, error_model="numpy"))
    def rhs_c(y, p, u):
        dy = np.empty(N_STATES)
        out = np.empty(N_OUTPUTS)
        model_eval(y, p, u, dy, out)
        _stamp(stamp)
        return dy

    @_tagged(tag, register_jitable)
    def resid(z, y, p, u, dy, out, r):
        # same scaling as flowdivider.steady.static_equilibrium
        y[S_X] = z[0] * 1e-3
        for i in range(7):
            y[S_PS + i] = z[1 + i] * 1e6
        model_eval(y, p, u, dy, out)
        q_scale = max(abs(u[U_QS]), 1e-6)
        f_scale = p[P_AE] * 1e5
        beta = p[P_BETA]
        r[0] = dy[S_V] * p[P_MASS] / f_scale
        r[1] = dy[S_PS] * p[P_VSRC] / beta / q_scale
        r[2] = dy[S_PS + 1] * p[P_VA] / beta / q_scale
        r[3] = dy[S_PS + 2] * p[P_VA] / beta / q_scale
        r[4] = dy[S_PS + 3] * p[P_VL] / beta / q_scale
        r[5] = dy[S_PS + 4] * p[P_VL] / beta / q_scale
        x = y[S_X]
        r[6] = dy[S_PS + 5] * (p[P_VB0] + p[P_AE] * x) / beta / q_scale
        r[7] = dy[S_PS + 6] * (p[P_VB0] - p[P_AE] * x) / beta / q_scale

    @_tagged(tag, register_jitable)
    def newton(y_guess, p, u, tol, max_iter, y_out):
        y = y_guess.copy()
        y[S_V] = 0.0
        y[S_PC1] = u[U_PC1]
        y[S_PC2] = u[U_PC2]
        z = np.empty(_NZ)
        z[0] = y[S_X] / 1e-3
        for i in range(7):
            z[1 + i] = y[S_PS + i] / 1e6
        dy = np.empty(N_STATES)
        out = np.empty(N_OUTPUTS)
        r = np.empty(_NZ)
        r2 = np.empty(_NZ)
        zt = np.empty(_NZ)
        Jz = np.empty((_NZ, _NZ))
        piv = np.zeros(_NZ, dtype=np.int64)
        dz = np.empty(_NZ)
        resid(z, y, p, u, dy, out, r)
        nrm = 0.0
        for i in range(_NZ):
            nrm += r[i] * r[i]
        ok = False
        for _it in range(max_iter):
            rmax = 0.0
            for i in range(_NZ):
                rmax = max(rmax, abs(r[i]))
            if not np.isfinite(rmax):
                break
            if rmax < tol:
                ok = True
                break
            for j in range(_NZ):
                zj = z[j]
                dj = _SQRT_EPS * max(abs(zj), 1.0)
                z[j] = zj + dj
                dj = z[j] - zj
                resid(z, y, p, u, dy, out, r2)
                z[j] = zj
                for i in range(_NZ):
                    Jz[i, j] = (r2[i] - r[i]) / dj
            if not _lu_factor(Jz, piv):
                break
            for i in range(_NZ):
                dz[i] = -r[i]
            _lu_solve(Jz, piv, dz)
            lam = 1.0
            improved = False
            for _ls in range(40):
                for i in range(_NZ):
                    zt[i] = z[i] + lam * dz[i]
                resid(zt, y, p, u, dy, out, r2)
                n2 = 0.0
                for i in range(_NZ):
                    n2 += r2[i] * r2[i]
                if np.isfinite(n2) and n2 <= (1.0 - 1e-4 * lam) * nrm:
                    improved = True
                    break
                lam *= 0.5
            if not improved:
                break
            z[:] = zt
            r[:] = r2
            nrm = n2
        if not ok:
            rmax = 0.0
            for i in range(_NZ):
                rmax = max(rmax, abs(r[i]))
            ok = rmax < tol
        resid(z, y, p, u, dy, out, r)
        y_out[:] = y
        return ok

    @_tagged(tag, numba.njit(cache=True, nogil=True, error_model="numpy"))
    def equilibrium_c(Yg, P, Ub, tol, max_iter, Yout, okv):
        for d in range(Yg.shape[0]):
            okv[d] = newton(Yg[d], P[d], Ub[d], tol, max_iter, Yout[d])
        _stamp(stamp)

    return rhs_c, equilibrium_c


_rhs_c, _equilibrium_c = _build_model_helpers(_KEY)


def rhs_compiled(y: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``d state/dt`` from the compiled model (the fast backend's right-hand side)."""
    return _rhs_c(np.ascontiguousarray(y, dtype=float), np.ascontiguousarray(p, dtype=float),
                  np.ascontiguousarray(u, dtype=float))


def equilibrium_fast_batch(Yg: np.ndarray, P: np.ndarray, Ubatch: np.ndarray,
                           tol: float = 1e-9, max_iter: int = 60):
    """Static equilibria of many designs by compiled damped Newton (see :func:`equilibrium_fast`).

    ``Yg`` (m, N_STATES) guesses, ``P`` (m, N_PARAMS), ``Ubatch`` (m, N_INPUTS); single
    rows are shared.  Returns ``(Y, ok)``: (m, N_STATES) states and (m,) bool.
    """
    P = _model_args(P)
    Yg = np.asarray(Yg, dtype=float)
    Ubatch = np.asarray(Ubatch, dtype=float)
    m = max(a.shape[0] if a.ndim == 2 else 1 for a in (Yg, P, Ubatch))
    Yg = _as_rows("Yg", Yg, m, N_STATES)
    P = _as_rows("P", P, m, N_PARAMS)
    Ub = _as_rows("Ubatch", Ubatch, m, N_INPUTS)
    if not (np.all(np.isfinite(Yg)) and np.all(np.isfinite(Ub))):
        raise ParameterError("Yg and Ubatch must be finite")
    tol = float(tol)
    if not tol > 0:
        raise ParameterError(f"tol = {tol!r} must be > 0")
    Y = np.empty((m, N_STATES))
    ok = np.zeros(m, dtype=np.bool_)
    _equilibrium_c(Yg, P, Ub, tol, int(max_iter), Y, ok)
    return Y, ok


def equilibrium_fast(y_guess: np.ndarray, p: np.ndarray, u: np.ndarray, tol: float = 1e-9,
                     max_iter: int = 60) -> tuple[np.ndarray, bool]:
    """Static equilibrium (spool at rest) by compiled damped Newton, for initial conditions.

    Solves ``dy[1:] = 0`` for ``x, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2`` with ``v = 0`` and
    ``Pc1, Pc2`` fixed at the commanded ``u[U_PC1], u[U_PC2]`` (then ``dx/dt = v = 0``
    and ``dPc/dt = 0`` hold exactly).  The residuals are scaled as in
    :func:`flowdivider.steady.static_equilibrium` (force over ``A_e 1e5 Pa``, each
    continuity equation times ``V/beta`` over ``Q_s``); Newton with a forward-difference
    Jacobian and a backtracking (Armijo) line search.

    Parameters
    ----------
    y_guess : (N_STATES,) initial guess (e.g. from ``steady._ideal_guess``)
    p : (N_PARAMS,), u : (N_INPUTS,)
    tol : float
        Converged when every scaled residual is below ``tol`` [-].

    Returns
    -------
    y : (N_STATES,) the equilibrium state (the last iterate if not converged)
    ok : bool
        Whether it converged; never raises for a numerical failure.
    """
    Y, ok = equilibrium_fast_batch(np.asarray(y_guess, dtype=float)[None, :],
                                   np.asarray(p, dtype=float)[None, :],
                                   np.asarray(u, dtype=float)[None, :], tol, max_iter)
    return Y[0], bool(ok[0])
