"""The pieces of the Rodas4 method that do not call the right-hand side.

Coefficients (Hairer & Wanner, *Solving ODEs II*, Sec. IV.7; ``rodas.f``), the
controller constants, the work-array layout and the ``register_jitable`` step pieces
(starting step, iteration matrix, error norm, step-size controller, dense output).
See :mod:`flowdivider.simulation.rodas4` for the method; it assembles these.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba.extending import register_jitable

from flowdivider.simulation._linalg import copy_to, lu_factor_lead, lu_solve_lead

#: entries of the info vector the kernel writes for each run
I_STATUS, I_TFAIL, I_HFAIL, I_NACC, I_NREJ, I_NJAC, I_NFEV, I_KEY = range(8)
N_INFO = 8

# ---------------------------------------------------------------- Rodas4 coefficients
# Hairer & Wanner, Solving ODEs II, Sec. IV.7; the digits of rodas.f (ROCOE, METH = 1).
GAMMA = 0.25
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

N_STAGES = 6
# the coefficients as tables, row = stage (0-based); stage 5 evaluates at y5 + k5
ALPHA = np.array([0.0, _C2, _C3, _C4, 1.0, 1.0])
GAMMA_I = np.array([_D1, _D2, _D3, _D4, 0.0, 0.0])
A = np.zeros((N_STAGES, N_STAGES))
C = np.zeros((N_STAGES, N_STAGES))
A[1, :1] = (_A21,)
A[2, :2] = (_A31, _A32)
A[3, :3] = (_A41, _A42, _A43)
A[4, :4] = (_A51, _A52, _A53, _A54)
A[5, :5] = (_A51, _A52, _A53, _A54, 1.0)
C[1, :1] = (_C21,)
C[2, :2] = (_C31, _C32)
C[3, :3] = (_C41, _C42, _C43)
C[4, :4] = (_C51, _C52, _C53, _C54)
C[5, :5] = (_C61, _C62, _C63, _C64, _C65)

_EPS = float(np.finfo(np.float64).eps)
SQRT_EPS = math.sqrt(_EPS)
# controller (rodas.f defaults): h_new = h / fac, fac in [1/6, 5]
SAFE = 0.9
FAC_MIN = 1.0 / 6.0  # largest growth 6x
FAC_MAX = 5.0  # largest shrink 5x
#: a step is shorter than this many eps of |t| only on a failure (rodas.f: 16 eps)
H_MIN_EPS = 16.0 * _EPS
#: a step within this factor of the next knot is stretched to it (no sliver steps)
KNOT_STRETCH = 1.05
#: factor on h after a rejected step with a non-finite stage or a singular matrix
FAILED_STEP_SHRINK = 0.25

# the work arrays of one run; opts: the checked options of the call
Work = namedtuple("Work", "y ynew f0 ft ftmp ytmp b K J E piv u out")
Opts = namedtuple("Opts", "rtol atol jscale max_steps h_max tdep")


# ---------------------------------------------------------------- step pieces (generic)
def work_arrays(n: int, n_in: int, n_out: int) -> tuple[np.ndarray, ...]:
    """The work buffers of one thread's runs, for :func:`work_views`: ``wf`` (seven
    state vectors, the inputs and the ``out`` array, flat), the stages ``K`` (6, n),
    ``J`` and ``E`` (n, n) and the pivots ``wi`` (n,).  Two-dimensional arrays come
    ready made: a reshape inside the kernel costs a second of compile."""
    return (np.empty(7 * n + n_in + n_out), np.empty((N_STAGES, n)), np.empty((n, n)),
            np.empty((n, n)), np.zeros(n, dtype=np.int64))


@register_jitable
def work_views(wf, K, J, E, wi, y0, n_in, n_out):
    """:data:`Work` from the buffers of :func:`work_arrays` (views into ``wf``), set up
    for a fresh run: ``y`` holds a copy of ``y0``; ``ft``, ``u``, ``out`` and the pivots
    are zero.

    The kernels allocate nothing (they are compiled without numba's reference-counted
    runtime, ``_nrt=False``: every array argument of every call would otherwise be
    reference counted, measured at 40 % of a step); the caller allocates the buffers,
    one set per thread."""
    n = y0.size
    y, ynew, f0, ft = wf[:n], wf[n:2 * n], wf[2 * n:3 * n], wf[3 * n:4 * n]
    ftmp, ytmp, b = wf[4 * n:5 * n], wf[5 * n:6 * n], wf[6 * n:7 * n]
    u = wf[7 * n:7 * n + n_in]
    out = wf[7 * n + n_in:7 * n + n_in + n_out]
    piv = wi[:n]
    copy_to(y0, y)
    for i in range(n):
        ft[i] = 0.0
        piv[i] = 0
    for i in range(n_in):
        u[i] = 0.0
    for i in range(n_out):
        out[i] = 0.0
    return Work(y, ynew, f0, ft, ftmp, ytmp, b, K, J, E, piv, u, out)


@register_jitable
def initial_step_trial(y, f0, atol, rtol, span):
    """Hairer's starting step, first part (*Solving ODEs I*, Sec. II.4): the explicit
    Euler trial step ``h0`` [s] and ``d1 = ||f0||`` in the weighted RMS norm."""
    n = y.size
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6 * span
    else:
        h0 = min(0.01 * d0 / d1, span)
    return h0, d1


@register_jitable
def initial_step(y, f0, f1, atol, rtol, h0, d1, span, h_max):
    """Hairer's starting step, second part: ``d2 = ||f(t+h0, y+h0 f0) - f0|| / h0``
    (``f1`` is the first argument), then ``h = (0.01/max(d1, d2))^(1/4)`` for the
    error order 3 of the embedded method, bounded by ``100 h0``, the span and ``h_max``."""
    n = y.size
    d2 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y[i])
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    dm = max(d1, d2)
    if not np.isfinite(dm):
        h = h0 * 1e-3
    elif dm <= 1e-15:
        h = max(1e-6 * span, h0 * 1e-3)
    else:
        h = (0.01 / dm) ** 0.25
    return min(100.0 * h0, h, span, h_max)


@register_jitable
def leading_block(J):
    """The size ``k`` of ``J``'s leading block: rows ``k..n-1`` have nothing off the
    diagonal (states that depend on themselves alone, placed last by the model)."""
    n = J.shape[0]
    k = n
    while k > 0:
        i = k - 1
        for j in range(n):
            if j != i and J[i, j] != 0.0:
                return k
        k -= 1
    return k


@register_jitable
def iteration_matrix(J, h, E, piv):
    r"""``E = I/(gamma h) - J`` and the LU of its leading block; returns ``k``, its size
    (-1 if singular).

    The trailing rows of ``J`` with nothing off the diagonal (:func:`leading_block`:
    the valve's load lags, an unconnected cylinder) make ``E`` block triangular, so each
    of those stage values is ``b_i / E_ii`` and only the leading ``k x k`` block needs
    the LU (:func:`solve_stage`): exact block elimination, the standard test's 10
    states factorised instead of 16 (``LU + 6 solves``: 1.0 instead of 2.4 us).
    """
    n = J.shape[0]
    ghi = 1.0 / (GAMMA * h)
    for i in range(n):
        for j in range(n):
            E[i, j] = -J[i, j]
        E[i, i] += ghi
    k = leading_block(J)
    for i in range(k, n):
        if not (E[i, i] != 0.0 and np.isfinite(E[i, i])):
            return -1
    return k if lu_factor_lead(E, piv, k) else -1


@register_jitable
def solve_stage(E, piv, k, b):
    """Solve ``E x = b`` in place with :func:`iteration_matrix`'s factors: the trailing
    states first (``x_i = b_i / E_ii``), their terms moved to the right-hand side of the
    leading block, then the block's LU."""
    n = b.size
    for i in range(k, n):
        b[i] /= E[i, i]
    if k < n:
        for r in range(k):
            acc = b[r]
            for i in range(k, n):
                acc -= E[r, i] * b[i]
            b[r] = acc
    lu_solve_lead(E, piv, b, k)


@register_jitable
def solution_and_error(y, y5, K, atol, rtol, ynew):
    """``ynew = y5 + k_6`` (stiffly accurate) and Hairer's error norm of ``k_6``
    (``sqrt(mean((k6_i / (atol_i + rtol max(|y_i|, |ynew_i|)))^2))``) [-]."""
    n = y.size
    err = 0.0
    for i in range(n):
        ynew[i] = y5[i] + K[N_STAGES - 1, i]
        sk = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        err += (K[N_STAGES - 1, i] / sk) ** 2
    return math.sqrt(err / n)


@register_jitable
def controller(h, err, first, reject, hold, errold):
    """The step-size controller of rodas.f with Gustafsson's predictive step.

    Returns ``(h_new, first, hold, errold)``: the next step size [s] and the controller
    state (no accepted step yet; the last accepted step size and its error, floored at
    0.01).  A rejected step (``err > 1``) leaves the state as it was; right after a
    rejection the step may not grow.
    """
    fac = min(FAC_MAX, max(FAC_MIN, err ** 0.25 / SAFE))
    hnew = h / fac
    if err > 1.0:
        return hnew, first, hold, errold
    if not first:
        facgus = (hold / h) * (err * err / errold) ** 0.25 / SAFE
        facgus = min(FAC_MAX, max(FAC_MIN, facgus))
        fac = max(fac, facgus)
        hnew = h / fac
    if reject:
        hnew = min(hnew, h)
    return hnew, False, h, max(1e-2, err)


@register_jitable
def dense(y, ynew, K, s, out):
    """Rodas4's continuous output at ``s = (t - t_n)/h`` in [0, 1] (rodas.f CONTRO)."""
    s1 = 1.0 - s
    for i in range(y.size):
        c3 = _E21 * K[0, i] + _E22 * K[1, i] + _E23 * K[2, i] + _E24 * K[3, i] + _E25 * K[4, i]
        c4 = _E31 * K[0, i] + _E32 * K[1, i] + _E33 * K[2, i] + _E34 * K[3, i] + _E35 * K[4, i]
        out[i] = y[i] * s1 + s * (ynew[i] + s1 * (c3 + s * c4))


@register_jitable
def dense_rows(t_out, io, t, h, tn, y, ynew, K, Yo):
    """Dense output rows for the outputs ``t_out[io:]`` up to ``tn`` of the step
    ``[t, t + h]``; returns the next output index."""
    while io < t_out.size and t_out[io] <= tn:
        s = min(max((t_out[io] - t) / h, 0.0), 1.0)
        dense(y, ynew, K, s, Yo[io])
        io += 1
    return io


@register_jitable
def fill_rows(t_out, io, t, y, Yo):
    """Rows ``Yo[io:]`` for the outputs at or before ``t`` get ``y``; the next index."""
    while io < t_out.size and t_out[io] <= t:
        copy_to(y, Yo[io])
        io += 1
    return io


@register_jitable
def next_knot(T, kn, t):
    """Index of the first table knot after ``t`` (from ``kn`` on; the last one at most)."""
    while kn < T.size - 1 and T[kn] <= t:
        kn += 1
    return kn


@register_jitable
def inputs_ramp(U, kn):
    """Whether any input changes between knots ``kn - 1`` and ``kn``."""
    for j in range(U.shape[1]):
        if U[kn, j] != U[kn - 1, j]:
            return True
    return False


@register_jitable
def record_failure(info, t, h):
    """Write the time and step size of a failure into ``info``."""
    info[I_TFAIL] = t
    info[I_HFAIL] = h


