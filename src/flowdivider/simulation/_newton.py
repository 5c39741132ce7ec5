"""The compiled static equilibrium: damped Newton on the one equilibrium residual.

:func:`flowdivider.steady.equilibrium_residual` is the residual of both static solvers:
scipy's MINPACK in :func:`flowdivider.steady.static_equilibrium` and the compiled
Newton here (for the initial states of the fast backend and of batches), so the two
solve the same equations by construction.  Newton with a forward-difference Jacobian
and a backtracking (Armijo) line search, in scalar loops (``jitable``).
"""

from __future__ import annotations

import numba
import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.jitable import jitable
from flowdivider.model import (
    N_INPUTS,
    N_OUTPUTS,
    N_PARAMS,
    N_STATES,
    S_PC1,
    S_PC2,
    S_PS,
    S_V,
    S_X,
    S_YD1,
    S_YD2,
    U_PC1,
    U_PC2,
    check_params,
)
from flowdivider.simulation._jit import source_key, stamp, tag, tagged, valve_sources
from flowdivider.simulation._linalg import copy_to, lu_factor, lu_solve, max_abs, sum_squares
from flowdivider.simulation._packing import as_rows
from flowdivider.simulation._rosenbrock_steps import SQRT_EPS
from flowdivider.steady import (
    N_Z,
    N_ZP,
    P_SCALE,
    X_SCALE,
    YD_SCALE,
    equilibrium_residual,
    equilibrium_state,
)

__all__ = ["N_WORK", "equilibrium_fast", "equilibrium_fast_batch",
           "equilibrium_residual_compiled", "newton"]

#: sufficient decrease of the squared residual norm per unit step (Armijo)
ARMIJO = 1e-4
#: largest number of step halvings of one line search
MAX_HALVINGS = 40


@jitable
def _start(y_guess, u, y, z):
    """The iteration's state ``y`` (the guess with ``v = 0`` and ``Pc1, Pc2`` at the
    commanded values) and its scaled unknowns ``z``."""
    copy_to(y_guess, y)
    y[S_V] = 0.0
    y[S_PC1] = u[U_PC1]
    y[S_PC2] = u[U_PC2]
    z[0] = y[S_X] / X_SCALE
    for i in range(N_ZP):
        z[1 + i] = y[S_PS + i] / P_SCALE
    z[8] = y[S_YD1] / YD_SCALE
    z[9] = y[S_YD2] / YD_SCALE


@jitable
def _jacobian(z, p, u, y, dy, out, r, r2, Jz):
    """``Jz = d r / d z`` by forward differences (step ``sqrt(eps) max(|z_j|, 1)``)."""
    for j in range(N_Z):
        zj = z[j]
        dj = SQRT_EPS * max(abs(zj), 1.0)
        z[j] = zj + dj
        dj = z[j] - zj
        equilibrium_residual(z, p, u, 0.0, y, dy, out, r2)
        z[j] = zj
        for i in range(N_Z):
            Jz[i, j] = (r2[i] - r[i]) / dj


@jitable
def _line_search(z, dz, nrm, p, u, y, dy, out, zt, r2):
    """Backtrack ``zt = z + lam dz`` (``lam = 1, 1/2, ...``) until the squared residual
    norm falls below ``(1 - ARMIJO lam) nrm``; ``(found, that norm)``, ``r2`` its residual."""
    lam = 1.0
    for _ in range(MAX_HALVINGS):
        for i in range(N_Z):
            zt[i] = z[i] + lam * dz[i]
        equilibrium_residual(zt, p, u, 0.0, y, dy, out, r2)
        n2 = sum_squares(r2)
        if np.isfinite(n2) and n2 <= (1.0 - ARMIJO * lam) * nrm:
            return True, n2
        lam *= 0.5
    return False, nrm


#: floats of one Newton's work buffer (``y, dy, out, z, r, r2, zt, dz``)
N_WORK = 2 * N_STATES + N_OUTPUTS + 5 * N_Z


@jitable
def newton(y_guess, p, u, tol, max_iter, y_out, wf, Jz, piv):
    """Damped Newton on :func:`flowdivider.steady.equilibrium_residual` (no friction
    offset) from ``y_guess``; the last iterate's state into ``y_out``.  Returns whether
    every scaled residual fell below ``tol``.

    ``wf`` (:data:`N_WORK`,), ``Jz`` (N_Z, N_Z) and ``piv`` (N_Z,) int64 are scratch
    space of the caller's: nothing is allocated here (each array type numba allocates
    is one more compiled function on a fresh machine's first run)."""
    n, no = N_STATES, N_OUTPUTS
    y, dy, out = wf[:n], wf[n:2 * n], wf[2 * n:2 * n + no]
    k = 2 * n + no
    z, r, r2 = wf[k:k + N_Z], wf[k + N_Z:k + 2 * N_Z], wf[k + 2 * N_Z:k + 3 * N_Z]
    zt, dz = wf[k + 3 * N_Z:k + 4 * N_Z], wf[k + 4 * N_Z:k + 5 * N_Z]
    _start(y_guess, u, y, z)
    equilibrium_residual(z, p, u, 0.0, y, dy, out, r)
    nrm = sum_squares(r)
    for _ in range(max_iter):
        rmax = max_abs(r)
        if not np.isfinite(rmax) or rmax < tol:
            break
        _jacobian(z, p, u, y, dy, out, r, r2, Jz)
        if not lu_factor(Jz, piv):
            break
        for i in range(N_Z):
            dz[i] = -r[i]
        lu_solve(Jz, piv, dz)
        found, n2 = _line_search(z, dz, nrm, p, u, y, dy, out, zt, r2)
        if not found:
            break
        copy_to(zt, z)
        copy_to(r2, r)
        nrm = n2
    equilibrium_state(z, y)
    copy_to(y, y_out)
    return max_abs(r) < tol


def _build(key: float):
    """The compiled kernels, closing over a stamp of their sources (see ``_jit``)."""
    suffix = tag("equilibrium newton", key)

    @tagged(suffix, numba.njit(cache=True, nogil=True, error_model="numpy"))
    def equilibrium_kernel(Yg, P, Ub, tol, max_iter, Yout, okv, wf, Jz, piv):
        for d in range(Yg.shape[0]):
            okv[d] = newton(Yg[d], P[d], Ub[d], tol, max_iter, Yout[d], wf, Jz, piv)
        stamp(key)

    @tagged(suffix, numba.njit(cache=True, error_model="numpy"))
    def residual_kernel(zs, p, u, friction_offset, y):
        dy = np.empty(N_STATES)
        out = np.empty(N_OUTPUTS)
        r = np.empty(N_Z)
        equilibrium_residual(zs, p, u, friction_offset, y, dy, out, r)
        stamp(key)
        return r

    return equilibrium_kernel, residual_kernel


_equilibrium_kernel, _residual_kernel = _build(source_key(valve_sources()))


def equilibrium_residual_compiled(zs: np.ndarray, p: np.ndarray, u: np.ndarray,
                                  friction_offset: float = 0.0) -> np.ndarray:
    """:func:`flowdivider.steady.equilibrium_residual` compiled, as the Newton runs it:
    the (N_Z,) scaled residual at the scaled unknowns ``zs`` (``v = 0``, ``Pc1, Pc2``
    at their commanded values)."""
    u = np.ascontiguousarray(u, dtype=float)
    y = np.zeros(N_STATES)
    y[S_PC1], y[S_PC2] = u[U_PC1], u[U_PC2]
    return _residual_kernel(np.ascontiguousarray(zs, dtype=float),
                            np.ascontiguousarray(p, dtype=float), u,
                            float(friction_offset), y)


def equilibrium_fast_batch(Yg: np.ndarray, P: np.ndarray, Ubatch: np.ndarray,
                           tol: float = 1e-9, max_iter: int = 60):
    """Static equilibria of many designs by compiled damped Newton (see :func:`equilibrium_fast`).

    ``Yg`` (m, N_STATES) guesses, ``P`` (m, N_PARAMS), ``Ubatch`` (m, N_INPUTS); single
    rows are shared.  Returns ``(Y, ok)``: (m, N_STATES) states and (m,) bool.
    """
    P = check_params(P)
    Yg = np.asarray(Yg, dtype=float)
    Ubatch = np.asarray(Ubatch, dtype=float)
    m = max(a.shape[0] if a.ndim == 2 else 1 for a in (Yg, P, Ubatch))
    Yg = as_rows("Yg", Yg, m, N_STATES)
    P = as_rows("P", P, m, N_PARAMS)
    Ub = as_rows("Ubatch", Ubatch, m, N_INPUTS)
    if not (np.all(np.isfinite(Yg)) and np.all(np.isfinite(Ub))):
        raise ParameterError("Yg and Ubatch must be finite")
    tol = float(tol)
    if not tol > 0:
        raise ParameterError(f"tol = {tol!r} must be > 0")
    Y = np.empty((m, N_STATES))
    ok = np.zeros(m, dtype=np.bool_)
    _equilibrium_kernel(Yg, P, Ub, tol, int(max_iter), Y, ok, np.empty(N_WORK),
                        np.empty((N_Z, N_Z)), np.zeros(N_Z, dtype=np.int64))
    return Y, ok


def equilibrium_fast(y_guess: np.ndarray, p: np.ndarray, u: np.ndarray, tol: float = 1e-9,
                     max_iter: int = 60) -> tuple[np.ndarray, bool]:
    """Static equilibrium (spool at rest) by compiled damped Newton, for initial conditions.

    Solves ``dy[1:] = 0`` for ``x, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2`` with ``v = 0`` and
    ``Pc1, Pc2`` fixed at the commanded ``u[U_PC1], u[U_PC2]`` (then ``dx/dt = v = 0``
    and ``dPc/dt = 0`` hold exactly): the zeros of
    :func:`flowdivider.steady.equilibrium_residual`, the residual
    :func:`flowdivider.steady.static_equilibrium` solves too.  Newton with a
    forward-difference Jacobian and a backtracking (Armijo) line search.

    Parameters
    ----------
    y_guess : (N_STATES,) initial guess (e.g. from ``steady._ideal_guess``)
    p : (N_PARAMS,), u : (N_INPUTS,)
    tol : float
        Converged when every scaled residual is below ``tol`` [-].
    max_iter : int
        Largest number of Newton iterations.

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
