"""The pieces of the Rodas5P method that do not call the right-hand side.

Coefficients (Steinebach, *BIT Numer. Math.* 63, 2023; the digits of OrdinaryDiffEq.jl's
``Rodas5PTableau``), the controller constants, the work-array layout and the
``jitable`` step pieces (starting step, iteration matrix, error norm,
step-size controller, dense output).  See :mod:`flowdivider.simulation.rosenbrock`
for the method; it assembles these.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from flowdivider.jitable import jitable
from flowdivider.simulation._linalg import copy_to, lu_factor_lead, lu_solve_lead

#: entries of the info vector the kernel writes for each run
I_STATUS, I_TFAIL, I_HFAIL, I_NACC, I_NREJ, I_NJAC, I_NFEV, I_KEY = range(8)
N_INFO = 8
#: the outcome codes the kernel writes (``rosenbrock.Status``; plain ints: numba freezes
#: them into the kernels as constants)
ST_OK, ST_UNDERFLOW, ST_MAX_STEPS, ST_NONFINITE = range(4)

# ---------------------------------------------------------------- Rodas5P coefficients
# G. Steinebach, "Construction of Rosenbrock-Wanner method Rodas5P and numerical
# benchmarks within the Julia Differential Equations package", BIT Numer. Math. 63:27
# (2023); the digits of Rodas5PTableau in SciML/OrdinaryDiffEq.jl
# (lib/OrdinaryDiffEqRosenbrock/src/rosenbrock_tableaus.jl), which are in rodas.f's
# transformed form: E k_i = f(t + alpha_i h, y + sum_j a_ij k_j) + sum_j c_ij k_j / h
# + gamma_i h f_t with E = I/(gamma h) - J (Julia's W = J - I/(gamma h) = -E solves
# W k = -(...): the same equations).  Order 5, embedded order 4 (the argument of the last
# stage), stiffly accurate, L-stable; dense output of order 4.  The orders are checked in
# tests/test_fast_core.py (fixed-step convergence on a problem with a known solution).
GAMMA = 0.21193756319429014
N_STAGES = 8
#: the controller's exponent 1/(p + 1), p = 4 the order of the embedded solution
ERR_EXP = 0.2
ALPHA = np.array([0.0, 0.6358126895828704, 0.4095798393397535, 0.9769306725060716,
                  0.4288403609558664, 1.0, 1.0, 1.0])
GAMMA_I = np.array([0.21193756319429014, -0.42387512638858027, -0.3384627126235924,
                    1.8046452872882734, 2.325825639765069, 0.0, 0.0, 0.0])
A = np.zeros((N_STAGES, N_STAGES))
C = np.zeros((N_STAGES, N_STAGES))
A[1, :1] = (3.0,)
A[2, :2] = (2.849394379747939, 0.45842242204463923)
A[3, :3] = (-6.954028509809101, 2.489845061869568, -10.358996098473584)
A[4, :4] = (2.8029986275628964, 0.5072464736228206, -0.3988312541770524,
            -0.04721187230404641)
A[5, :5] = (-7.502846399306121, 2.561846144803919, -11.627539656261098,
            -0.18268767659942256, 0.030198172008377946)
A[6, :6] = (*A[5, :5], 1.0)  # stage 7 at stage 6's argument plus k6
A[7, :7] = (*A[5, :5], 1.0, 1.0)  # stage 8 at stage 7's; the solution adds k8
C[1, :1] = (-14.155112264123755,)
C[2, :2] = (-17.97296035885952, -2.859693295451294)
C[3, :3] = (147.12150275711716, -1.41221402718213, 71.68940251302358)
C[4, :4] = (165.43517024871676, -0.4592823456491126, 42.90938336958603,
            -5.961986721573306)
C[5, :5] = (24.854864614690072, -3.0009227002832186, 47.4931110020768,
            5.5814197821558125, -0.6610691825249471)
C[6, :6] = (30.91273214028599, -3.1208243349937974, 77.79954646070892,
            34.28646028294783, -19.097331116725623, -28.087943162872662)
C[7, :7] = (37.80277123390563, -3.2571969029072276, 112.26918849496327,
            66.9347231244047, -40.06618937091002, -54.66780262877968, -9.48861652309627)
#: dense output (Julia's H): D_r = sum_j H[r, j] k_j,
#: y(s) = (1 - s) y + s (y_new + (1 - s) (D_0 + s (D_1 + s D_2)))
H = np.array([
    [25.948786856663858, -2.5579724845846235, 10.433815404888879, -2.3679251022685204,
     0.524948541321073, 1.1241088310450404, 0.4272876194431874, -0.17202221070155493],
    [-9.91568850695171, -0.9689944594115154, 3.0438037242978453, -24.495224566215796,
     20.176138334709044, 15.98066361424651, -6.789040303419874, -6.710236069923372],
    [11.419903575922262, 2.8879645146136994, 72.92137995996029, 80.12511834622643,
     -52.072871366152654, -59.78993625266729, -0.15582684282751913, 4.883087185713722],
])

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
    state vectors, the inputs and the ``out`` array, flat), the stages ``K`` (N_STAGES, n),
    ``J`` and ``E`` (n, n) and the pivots ``wi`` (n,).  Two-dimensional arrays come
    ready made: a reshape inside the kernel costs a second of compile."""
    return (np.empty(7 * n + n_in + n_out), np.empty((N_STAGES, n)), np.empty((n, n)),
            np.empty((n, n)), np.zeros(n, dtype=np.int64))


@jitable
def work_views(wf, K, J, E, wi, y0, n_in, n_out):
    """:data:`Work` from the buffers of :func:`work_arrays` (views into ``wf``), set up
    for a fresh run: ``y``, ``ynew`` and ``ytmp`` hold a copy of ``y0``; ``ft``, ``u``,
    ``out``, the stages and the pivots are zero.  (The stage loops then skip the inert
    states after the ``na`` moving ones, :func:`iteration_matrix`: they keep these
    values, a stage of exactly zero and the state itself.)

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
    copy_to(y0, ynew)
    copy_to(y0, ytmp)
    for i in range(n):
        ft[i] = 0.0
        piv[i] = 0
        for st in range(N_STAGES):
            K[st, i] = 0.0
    for i in range(n_in):
        u[i] = 0.0
    for i in range(n_out):
        out[i] = 0.0
    return Work(y, ynew, f0, ft, ftmp, ytmp, b, K, J, E, piv, u, out)


@jitable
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


@jitable
def initial_step(y, f0, f1, atol, rtol, h0, d1, span, h_max):
    """Hairer's starting step, second part: ``d2 = ||f(t+h0, y+h0 f0) - f0|| / h0``
    (``f1`` is the first argument), then ``h = (0.01/max(d1, d2))^(1/5)`` for the
    error order 4 of the embedded method (exponent :data:`ERR_EXP`), bounded by ``100 h0``,
    the span and ``h_max``."""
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
        h = (0.01 / dm) ** ERR_EXP
    return min(100.0 * h0, h, span, h_max)


@jitable
def leading_block(J, na):
    """The size ``k`` of the leading block of ``J[:na, :na]``: rows ``k..na-1`` have
    nothing off the diagonal (states that depend on themselves alone, placed last by
    the model)."""
    k = na
    while k > 0:
        i = k - 1
        for j in range(na):
            if j != i and J[i, j] != 0.0:
                return k
        k -= 1
    return k


@jitable
def iteration_matrix(J, h, E, piv, na):
    r"""``E = I/(gamma h) - J`` over the ``na`` moving states (:func:`work_views`: the
    inert ones after them never enter it) and the LU of its leading block; returns
    ``k``, its size (-1 if singular).

    The trailing rows of ``J`` with nothing off the diagonal (:func:`leading_block`:
    the valve's load lags, an unconnected cylinder) make ``E`` block triangular, so each
    of those stage values is ``b_i / E_ii`` and only the leading ``k x k`` block needs
    the LU (:func:`solve_stage`): exact block elimination, the standard test's 10
    states factorised instead of 16 (``LU + 6 solves``: 1.0 instead of 2.4 us).
    """
    ghi = 1.0 / (GAMMA * h)
    for i in range(na):
        for j in range(na):
            E[i, j] = -J[i, j]
        E[i, i] += ghi
    k = leading_block(J, na)
    for i in range(k, na):
        if not (E[i, i] != 0.0 and np.isfinite(E[i, i])):
            return -1
    return k if lu_factor_lead(E, piv, k) else -1


@jitable
def solve_stage(E, piv, k, b, na):
    """Solve ``E x = b`` over the ``na`` moving states in place with
    :func:`iteration_matrix`'s factors: the trailing states first (``x_i = b_i /
    E_ii``), their terms moved to the right-hand side of the leading block, then the
    block's LU."""
    for i in range(k, na):
        b[i] /= E[i, i]
    if k < na:
        for r in range(k):
            acc = b[r]
            for i in range(k, na):
                acc -= E[r, i] * b[i]
            b[r] = acc
    lu_solve_lead(E, piv, b, k)


@jitable
def solution_and_error(y, y_last, K, atol, rtol, ynew, na):
    """``ynew = y_last + k_8`` (stiffly accurate: the last stage's argument plus its
    stage) and Hairer's error norm of ``k_8``, the estimate
    (``sqrt(mean((k8_i / (atol_i + rtol max(|y_i|, |ynew_i|)))^2))``) [-], the mean over
    all ``n`` states (the inert ones after the ``na`` moving ones add exact zeros: the
    same norm as a loop over all)."""
    n = y.size
    err = 0.0
    for i in range(na):
        ynew[i] = y_last[i] + K[N_STAGES - 1, i]
        sk = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        err += (K[N_STAGES - 1, i] / sk) ** 2
    return math.sqrt(err / n)


@jitable
def controller(h, err, first, reject, hold, errold):
    """The step-size controller of rodas.f with Gustafsson's predictive step.

    Returns ``(h_new, first, hold, errold)``: the next step size [s] and the controller
    state (no accepted step yet; the last accepted step size and its error, floored at
    0.01).  A rejected step (``err > 1``) leaves the state as it was; right after a
    rejection the step may not grow.
    """
    fac = min(FAC_MAX, max(FAC_MIN, err ** ERR_EXP / SAFE))
    hnew = h / fac
    if err > 1.0:
        return hnew, first, hold, errold
    if not first:
        facgus = (hold / h) * (err * err / errold) ** ERR_EXP / SAFE
        facgus = min(FAC_MAX, max(FAC_MIN, facgus))
        fac = max(fac, facgus)
        hnew = h / fac
    if reject:
        hnew = min(hnew, h)
    return hnew, False, h, max(1e-2, err)


@jitable
def dense_coefficients(K, D0, D1, D2):
    """The step's dense-output coefficients ``D_r = sum_j H[r, j] k_j`` (:data:`H`)."""
    for i in range(D0.size):
        d0 = 0.0
        d1 = 0.0
        d2 = 0.0
        for j in range(N_STAGES):
            d0 += H[0, j] * K[j, i]
            d1 += H[1, j] * K[j, i]
            d2 += H[2, j] * K[j, i]
        D0[i] = d0
        D1[i] = d1
        D2[i] = d2


@jitable
def dense_at(y, ynew, D0, D1, D2, s, out):
    """``y(s) = (1 - s) y + s (y_new + (1 - s) (D_0 + s (D_1 + s D_2)))`` at ``s`` in [0, 1]."""
    s1 = 1.0 - s
    for i in range(y.size):
        out[i] = y[i] * s1 + s * (ynew[i] + s1 * (D0[i] + s * (D1[i] + s * D2[i])))


@jitable
def dense_rows(t_out, io, t, h, tn, y, ynew, K, Yo, D0, D1, D2):
    """Dense output rows for the outputs ``t_out[io:]`` up to ``tn`` of the step
    ``[t, t + h]``; returns the next output index.  The coefficients are formed once per
    step (into the work vectors ``D0, D1, D2``), only if an output falls in it: the
    standard test writes about ten rows a step, and forming them per row had cost a
    seventh of the kernel."""
    if io >= t_out.size or t_out[io] > tn:
        return io
    dense_coefficients(K, D0, D1, D2)
    while io < t_out.size and t_out[io] <= tn:
        s = min(max((t_out[io] - t) / h, 0.0), 1.0)
        dense_at(y, ynew, D0, D1, D2, s, Yo[io])
        io += 1
    return io


@jitable
def fill_rows(t_out, io, t, y, Yo):
    """Rows ``Yo[io:]`` for the outputs at or before ``t`` get ``y``; the next index."""
    while io < t_out.size and t_out[io] <= t:
        copy_to(y, Yo[io])
        io += 1
    return io


@jitable
def next_knot(T, kn, t):
    """Index of the first table knot after ``t`` (from ``kn`` on; the last one at most)."""
    while kn < T.size - 1 and T[kn] <= t:
        kn += 1
    return kn


@jitable
def inputs_ramp(U, kn):
    """Whether any input changes between knots ``kn - 1`` and ``kn``."""
    for j in range(U.shape[1]):
        if U[kn, j] != U[kn - 1, j]:
            return True
    return False


@jitable
def record_failure(info, t, h):
    """Write the time and step size of a failure into ``info``."""
    info[I_TFAIL] = t
    info[I_HFAIL] = h


