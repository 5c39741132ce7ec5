r"""The characteristic polynomial of a linearisation and the Routh-Hurwitz criterion.

The paper (Sec. 4) suggests "linearizing the model equations and applying the
Routh-Hurwitz criterion (Phillips and Harbor, 2000)".  Here:

* :func:`characteristic_polynomial` - ``det(sI - A)`` computed without an eigenvalue
  routine (scaling, balancing, Hessenberg form, exact rational expansion), so that
  the Routh verdict is an independent check of the eigenvalue verdict;
* :func:`routh_hurwitz` - the Routh array in exact rational arithmetic, with the
  epsilon rule and the auxiliary polynomial for the special cases.

References: Phillips & Harbor, *Feedback Control Systems* (2000), sec. 7.3; Ogata,
*Modern Control Engineering*, sec. 5-6; Nise, *Control Systems Engineering*, ch. 6;
Wilkinson, *The Algebraic Eigenvalue Problem* (1965), sec. 6.57.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.validate import finite, in_range


def _hessenberg_charpoly_exact(H: np.ndarray) -> list[Fraction]:
    r"""Exact characteristic polynomial ``det(sI - H)`` of an upper Hessenberg matrix.

    The recurrence on the leading principal minors (Wilkinson 1965, *The Algebraic
    Eigenvalue Problem*, sec. 6.57; "Hyman's method" / La Budde):

    .. math::
        p_k(s) = (s - h_{kk}) p_{k-1}(s)
                 - \sum_{i<k} h_{ik} \Big(\prod_{j=i+1}^{k} h_{j,j-1}\Big) p_{i-1}(s)

    in rational arithmetic (every float is a dyadic rational), so the only error is
    that of the Hessenberg reduction itself.  Returns descending coefficients.
    """
    n = H.shape[0]
    h = [[Fraction(float(H[i, j])) for j in range(n)] for i in range(n)]
    polys: list[list[Fraction]] = [[Fraction(1)]]  # p_0 = 1, ascending coefficients
    for k in range(n):
        # (s - h_kk) p_{k-1}
        prev = polys[k]
        new = [Fraction(0)] * (len(prev) + 1)
        for i, c in enumerate(prev):
            new[i + 1] += c
            new[i] -= h[k][k] * c
        prod = Fraction(1)
        for i in range(k - 1, -1, -1):
            prod *= h[i + 1][i]
            if prod == 0:
                break
            coef = h[i][k] * prod
            if coef:
                for j, c in enumerate(polys[i]):
                    new[j] -= coef * c
        polys.append(new)
    return polys[n][::-1]


@dataclass(frozen=True)
class CharPoly:
    """Characteristic polynomial of a linearisation.

    ``coeffs`` [descending, monic] in the physical Laplace variable ``s`` [1/s];
    ``scaled`` the same for ``s' = s / time_scale`` (coefficients of order one at both
    ends), ``exact`` its exact rational coefficients (used for the Routh array).
    ``mismatch`` is the largest relative difference between ``scaled`` and
    ``numpy.poly`` of the eigenvalues - a cross-check of the two computations.
    """

    coeffs: np.ndarray
    scaled: np.ndarray
    exact: tuple
    time_scale: float
    mismatch: float


def characteristic_polynomial(A: np.ndarray, scale: np.ndarray | None = None) -> CharPoly:
    r"""Characteristic polynomial ``det(sI - A)``, computed so that it stays accurate.

    ``numpy.poly(A)`` multiplies out the computed eigenvalues; for a stiff matrix like
    the valve's (eigenvalues from ~1e-1 to ~1e6 1/s, entries from 1e-4 to 1e14 in SI)
    the coefficients then carry the eigenvalue routine's errors and the Routh array,
    built from them in floating point, suffers cancellation.  Here instead:

    1. the states are scaled by ``scale`` (``STATE_SCALE``: ``D^-1 A D``) and the
       matrix is balanced (``scipy.linalg.matrix_balance``, exact powers of two) -
       similarity transforms that keep the eigenvalues and reduce the norm;
    2. time is scaled by ``w0``, the power of two nearest ``|det A|^(1/n)`` (the
       geometric mean of the eigenvalue magnitudes, from an LU factorisation), so that
       the polynomial in ``s' = s/w0`` has both end coefficients near 1;
    3. the matrix is reduced to Hessenberg form (orthogonal, backward stable) and
       ``det(s'I - H)`` is expanded exactly in rational arithmetic
       (:func:`_hessenberg_charpoly_exact`).

    No eigenvalue routine is used, so the Routh-Hurwitz verdict on these coefficients
    is an independent check of the eigenvalue verdict.

    Parameters
    ----------
    A : (n, n) array
        System matrix [1/s].
    scale : (n,) array, optional
        State scales (same units as the states).
    """
    from scipy.linalg import hessenberg, matrix_balance

    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = A if scale is None else A * scale[None, :] / scale[:, None]
    B, _ = matrix_balance(B, permute=False)
    sign, logdet = np.linalg.slogdet(B)
    if sign != 0 and np.isfinite(logdet):
        w0 = 2.0 ** round(logdet / n / math.log(2.0))
    else:
        nrm = np.linalg.norm(B) / math.sqrt(n)
        w0 = 2.0 ** round(math.log2(nrm)) if nrm > 0 else 1.0
    H = hessenberg(B / w0)
    exact = _hessenberg_charpoly_exact(H)
    scaled = np.array([float(c) for c in exact])
    coeffs = scaled * w0 ** np.arange(n + 1)
    ref = np.real(np.poly(np.linalg.eigvals(B / w0)))
    denom = np.maximum(np.abs(ref), np.max(np.abs(ref)) * 1e-300)
    mismatch = float(np.max(np.abs(scaled - ref) / denom))
    return CharPoly(coeffs=coeffs, scaled=scaled, exact=tuple(exact), time_scale=float(w0),
                    mismatch=mismatch)


@dataclass(frozen=True)
class RouthResult:
    """The Routh array of a polynomial and what it says.

    ``first_column`` (floats, the leading coefficient made positive), ``sign_changes``
    in it (= number of roots in the open right half-plane), ``marginal`` (a row of
    zeros or a zero first element was met: roots on, or symmetric about, the imaginary
    axis), ``eps_used`` (the epsilon rule was applied), ``zero_row`` (a row of zeros
    was replaced by the auxiliary polynomial's derivative), ``stable`` (every root in
    the open left half-plane), ``array`` (the rows ``s^n ... s^0`` as floats).
    """

    first_column: tuple
    sign_changes: int
    marginal: bool
    eps_used: bool
    zero_row: bool
    stable: bool
    array: tuple


def _exact_coefficients(coeffs: Sequence) -> list[Fraction]:
    """Descending coefficients as exact fractions, leading zeros removed, leading one
    made positive (the sign of the whole polynomial does not move its roots)."""
    c = [v if isinstance(v, Fraction) else Fraction(finite(f"coeffs[{i}]", v))
         for i, v in enumerate(coeffs)]
    while len(c) > 1 and c[0] == 0:
        c.pop(0)
    if len(c) < 2 or c[0] == 0:
        raise ParameterError("coeffs must describe a polynomial of degree >= 1 "
                             "(a nonzero leading coefficient)")
    return [-v for v in c] if c[0] < 0 else c


def _next_row(above: list[Fraction], cur: list[Fraction]) -> list[Fraction]:
    r"""``r_{i+1,j} = (r_{i,0} r_{i-1,j+1} - r_{i-1,0} r_{i,j+1}) / r_{i,0}``."""
    width = len(cur)
    zero = Fraction(0)
    nxt = []
    for j in range(width):
        a = above[j + 1] if j + 1 < width else zero
        b = cur[j + 1] if j + 1 < width else zero
        nxt.append((cur[0] * a - above[0] * b) / cur[0])
    return nxt


def _routh_array(c: list[Fraction], eps: float) -> tuple[list[list[Fraction]], bool, bool]:
    """The Routh array of ``c`` (rows ``s^n ... s^0``) with the special cases applied;
    returns ``(rows, eps_used, zero_row)``."""
    n = len(c) - 1
    width = n // 2 + 1
    rows = [(c[0::2] + [Fraction(0)] * width)[:width],
            (c[1::2] + [Fraction(0)] * width)[:width]]
    eps_used = zero_row = False
    big = max(abs(v) for v in c)
    eps_f = Fraction(eps)
    for i in range(1, n + 1):
        cur, above = rows[i], rows[i - 1]
        if all(v == 0 for v in cur):
            # row of zeros: derivative of the auxiliary polynomial of the row above,
            # whose powers are n-i+1, n-i-1, ...
            zero_row = True
            deg = n - i + 1
            cur = [above[j] * (deg - 2 * j) for j in range(width)]
        if cur[0] == 0:
            # epsilon rule: a small positive first element, eps -> 0+
            eps_used = True
            cur = [eps_f * big] + list(cur[1:])
        rows[i] = cur
        big = max(big, max(abs(v) for v in cur))
        if i < n:
            rows.append(_next_row(above, cur))
    return rows[: n + 1], eps_used, zero_row


def routh_hurwitz(coeffs: Sequence, *, eps: float = 1e-30) -> RouthResult:
    r"""Routh-Hurwitz test of a real polynomial ``c_0 s^n + c_1 s^(n-1) + ... + c_n``.

    The Routh array (Phillips & Harbor 2000, sec. 7.3; Ogata, *Modern Control
    Engineering*, sec. 5-6): rows ``s^n: c_0 c_2 c_4 ...``, ``s^(n-1): c_1 c_3 ...``,
    then

    .. math::  r_{i,j} = \frac{r_{i-1,0}\, r_{i-2,j+1} - r_{i-2,0}\, r_{i-1,j+1}}{r_{i-1,0}}

    The number of sign changes in the first column is the number of roots in the
    right half-plane.  Special cases:

    * a zero first element in a row that is not all zero: replaced by ``eps`` times
      the largest magnitude in the array so far (the epsilon rule, ``eps -> 0+``);
      if the signs then do not change the zero marks roots on the imaginary axis;
    * a row of zeros: the polynomial has roots symmetric about the origin; the row is
      replaced by the coefficients of the derivative of the auxiliary polynomial
      formed from the row above.

    Either case makes the polynomial not (asymptotically) stable.  The array is
    computed in exact rational arithmetic (floats are converted exactly), so the
    verdict has no rounding error of its own.

    Parameters
    ----------
    coeffs : sequence of real numbers (or ``Fraction``)
        Descending coefficients, leading one nonzero; degree >= 1.
    eps : float
        Relative size of the epsilon of the epsilon rule, in (0, 1e-6].

    Returns
    -------
    RouthResult
    """
    in_range("eps", eps, 0.0, 1e-6, low_open=True)
    rows, eps_used, zero_row = _routh_array(_exact_coefficients(coeffs), eps)
    first = [r[0] for r in rows]
    changes = sum(1 for a, b in zip(first[:-1], first[1:], strict=True) if (a > 0) != (b > 0))
    return RouthResult(
        first_column=tuple(float(v) for v in first), sign_changes=changes,
        marginal=zero_row or (eps_used and changes == 0), eps_used=eps_used,
        zero_row=zero_row, stable=changes == 0 and not zero_row and not eps_used,
        array=tuple(tuple(float(v) for v in r) for r in rows),
    )


__all__ = ["CharPoly", "RouthResult", "characteristic_polynomial", "routh_hurwitz"]
