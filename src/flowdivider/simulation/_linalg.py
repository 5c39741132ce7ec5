"""Small dense linear algebra for the compiled core, in scalar loops.

``@jitable`` (:mod:`flowdivider.jitable`): compiled into the kernels that call them (and
plain Python when called from Python).  Scalar loops compile much faster than numba's
array expressions and LAPACK bindings, and the systems are tiny (the valve has 11 states).
"""

from __future__ import annotations

import numpy as np

from flowdivider.jitable import jitable

__all__ = ["all_finite", "copy_to", "fill", "lu_factor", "lu_solve", "max_abs", "sum_squares"]


@jitable
def lu_factor(A, piv):
    """In-place LU factorisation with partial pivoting (Doolittle), ``P A = L U``.

    Parameters
    ----------
    A : (n, n) float array, overwritten by ``L`` (unit diagonal, below) and ``U``.
    piv : (n,) int array, filled with the row swapped into row ``k`` at step ``k``.

    Returns
    -------
    bool
        False if ``A`` is singular (a zero pivot column) or holds a non-finite value.
    """
    return lu_factor_lead(A, piv, A.shape[0])


@jitable
def lu_factor_lead(A, piv, n):
    """:func:`lu_factor` of the leading ``n x n`` block of ``A`` (the rest untouched)."""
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


@jitable
def lu_solve(A, piv, b):
    """Solve ``A x = b`` in place in ``b`` with the factors of :func:`lu_factor`."""
    lu_solve_lead(A, piv, b, A.shape[0])


@jitable
def lu_solve_lead(A, piv, b, n):
    """:func:`lu_solve` with the factors of :func:`lu_factor_lead` (``b[:n]``)."""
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


@jitable
def copy_to(src, dst):
    """``dst[i] = src[i]`` for 1-D arrays of one length.

    A loop rather than ``dst[:] = src``: numba's slice assignment checks the shapes
    and compiles a formatted error message with it, seconds of compile time."""
    for i in range(src.size):
        dst[i] = src[i]


@jitable
def fill(a, value):
    """``a[i] = value`` for every entry of a 1-D array."""
    for i in range(a.size):
        a[i] = value


@jitable
def all_finite(a):
    """Whether every entry of the 1-D array ``a`` is finite."""
    for i in range(a.size):
        if not np.isfinite(a[i]):
            return False
    return True


@jitable
def max_abs(a):
    """``max |a_i|`` of a 1-D array; NaN if any entry is NaN (unlike the builtin
    ``max``, which drops a NaN argument), 0 if empty."""
    r = 0.0
    for i in range(a.size):
        ai = abs(a[i])
        if ai != ai:
            return ai
        r = max(r, ai)
    return r


@jitable
def sum_squares(a):
    """``sum a_i^2`` of a 1-D array."""
    s = 0.0
    for i in range(a.size):
        s += a[i] * a[i]
    return s
