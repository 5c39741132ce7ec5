r"""Small-signal stability of the flow divider: linearisation, eigenvalues, Routh-Hurwitz.

The paper (Sec. 4) names stability a *demand* on the valve and suggests "linearizing
the model equations and applying the Routh-Hurwitz criterion (Phillips and Harbor,
2000)", repeated over the operating points.  This module does exactly that for the
dynamic model of :mod:`flowdivider.model`:

* :func:`linearize` - the Jacobian ``A = d rhs/d y`` at the static equilibrium of
  :func:`flowdivider.steady.static_equilibrium`, by central differences;
* :func:`stability` - eigenvalues, damping ratios, natural frequencies and time
  constants of ``A``, its characteristic polynomial and the Routh-Hurwitz verdict
  from the Routh array (:func:`routh_hurwitz`), and whether the two verdicts agree;
* :func:`stability_map` - the same over a grid of ``phi_frac``, ``Q_s`` and load
  pressure;
* :func:`detect_oscillation` - sustained oscillation in a simulated (or measured)
  response, the time-domain counterpart of an unstable eigenvalue pair.

States of the linear model
--------------------------
The model has 11 states; the last two, ``Pc1`` and ``Pc2``, are first-order lags
of the loads' commanded back-pressures, ``dPc/dt = (Pc_cmd - Pc)/tau_load``.  No
valve state enters their equations, so the Jacobian is block triangular and its
eigenvalues are those of the 9x9 valve block (``x, v, Ps, Pa1, Pa2, PL1, PL2, Pb1,
Pb2``) plus ``-1/tau_load`` twice, whatever the design.  They say nothing about the
valve, so they are **dropped consistently**: ``Linearization.A`` is the 9x9 valve
block with ``Pc1, Pc2`` held at their commanded values (inputs); the full 11x11
Jacobian is kept as ``Linearization.A_full`` for reference.

Friction
--------
The model's friction (:func:`flowdivider.physics.friction_force`) is
``[F_c + (F_s - F_c) exp(-(v/v_s)^2)] tanh(v/v_eps)``.  Its slope at ``v = 0`` is
``F_s/v_eps`` (~3e5 N s/m for the defaults), a viscous damper thousands of times
stronger than the oil film's: that is the regularised model's way of *sticking*,
not a physical damping.  Linearised as it stands it overdamps the spool's
hydraulic-spring mode and leaves a slow creep mode whose rate is set by ``v_eps``
alone - an artefact.  ``friction=`` chooses the treatment:

``"sliding"`` (default)
    The friction term is left out of the Jacobian.  Once the spool slides
    (``|v| >> v_eps``) the Coulomb force is constant and contributes no small-signal
    stiffness or damping (``dF/dv -> 0``; the Stribeck term's slope also vanishes at
    ``v -> 0``).  Because Coulomb friction can only dissipate energy, this is the
    conservative verdict a hydraulic engineer wants: a valve stable without friction
    is stable with it, and a valve unstable without it may be held by stiction for
    small disturbances but will hunt (stick-slip limit cycle) after larger ones.
``"describing"``
    The Coulomb part as its describing-function equivalent viscous damping
    (Gelb & Vander Velde 1968): for ``x = X sin(w t)``,
    ``B_eq = 4 F_c / (pi w X)`` [N s/m], with ``X = x_amp`` given and ``w`` the
    frequency of the least-damped oscillatory mode (fixed-point iteration).  It tells
    whether friction damps oscillations of that amplitude.
``"regularised"``
    The model's own Jacobian, ``tanh`` slope included: the local behaviour of the
    simulation model with its stick approximation (creep mode and all).

References: Merritt, *Hydraulic Control Systems* (1967), ch. 5 (spool-valve
stability); Phillips & Harbor, *Feedback Control Systems* (2000), sec. 7.3 (Routh).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.validate import finite, finite_array, in_range, positive

#: states of the linear valve model (the 11-state model without the load lags)
LIN_STATES = m.STATE_NAMES[: m.S_PB2 + 1]
N_LIN = len(LIN_STATES)
#: the friction treatments :func:`linearize` accepts
FRICTION_MODES = ("sliding", "describing", "regularised")


# ======================================================================================
# Jacobian and linearisation
# ======================================================================================


def numerical_jacobian(f: Callable[[np.ndarray], np.ndarray], y0: np.ndarray,
                       steps: np.ndarray) -> np.ndarray:
    r"""Jacobian of ``f`` at ``y0`` by central differences.

    .. math::  A_{ij} \approx \frac{f_i(y_0 + h_j e_j) - f_i(y_0 - h_j e_j)}{2 h_j}

    Truncation error ``O(h_j^2 f''')``, rounding error ``O(eps |f| / h_j)`` (any
    numerical-analysis text, e.g. Nocedal & Wright 2006, sec. 8.1).  Exact (up to
    rounding) for ``f`` linear or quadratic in ``y_j``.

    Parameters
    ----------
    f : callable
        ``f(y) -> dy``, both 1-D arrays of length ``n``.
    y0 : (n,) array
        Point of linearisation.
    steps : (n,) array
        Step ``h_j > 0`` of each variable, in its own unit.

    Returns
    -------
    A : (n, n) array
        ``d f_i / d y_j``, in ``[f unit]/[y unit]``.
    """
    y0 = finite_array("y0", y0)
    h = finite_array("steps", steps)
    if h.shape != y0.shape or np.any(h <= 0):
        raise ParameterError("steps must be positive, one per state")
    n = y0.size
    A = np.empty((n, n))
    for j in range(n):
        yp = y0.copy()
        ym = y0.copy()
        yp[j] += h[j]
        ym[j] -= h[j]
        A[:, j] = (np.asarray(f(yp), dtype=float) - np.asarray(f(ym), dtype=float)) / (2 * h[j])
    if not np.all(np.isfinite(A)):
        raise SolverError("the model's Jacobian is not finite at the equilibrium")
    return A


@dataclass(frozen=True)
class Linearization:
    """The valve model linearised at a static equilibrium (all SI).

    ``d(dy)/dt = A dy`` for the deviation ``dy`` of the 9 valve states
    :data:`LIN_STATES` (``x`` [m], ``v`` [m/s], pressures [Pa]); ``A`` has the unit
    ``[state_i]/([state_j] s)``.  ``scaled_A()`` is the same matrix for the states
    divided by :data:`flowdivider.model.STATE_SCALE` (dimensionless states, unit 1/s).
    """

    A: np.ndarray
    A_full: np.ndarray
    y0: np.ndarray
    u: np.ndarray
    p: np.ndarray
    design: ValveDesign
    effects: m.Effects
    friction: str
    friction_damping: float
    rel_step: float
    state_names: tuple = LIN_STATES
    scale: np.ndarray = field(default_factory=lambda: m.STATE_SCALE[:N_LIN].copy())

    @property
    def phi_frac(self) -> float:
        return float(self.u[m.U_PHI])

    @property
    def Qs(self) -> float:
        return float(self.u[m.U_QS])

    def scaled_A(self) -> np.ndarray:
        """``D^-1 A D`` with ``D = diag(STATE_SCALE)``: the same eigenvalues, entries
        of comparable size (a similarity transform)."""
        return self.A * self.scale[None, :] / self.scale[:, None]


def _check_friction(friction: str, x_amp: float | None) -> float | None:
    if friction not in FRICTION_MODES:
        raise ParameterError(
            f"friction = {friction!r} is not accepted; use one of {', '.join(FRICTION_MODES)}")
    if friction == "describing":
        if x_amp is None:
            raise ParameterError("friction = 'describing' needs x_amp, the oscillation "
                                 "amplitude [m], in (0, inf)")
        return positive("x_amp", x_amp, "m")
    return None


def _least_damped_frequency(A: np.ndarray) -> float | None:
    """Imaginary part [rad/s] of the oscillatory eigenvalue with the largest real part."""
    ev = np.linalg.eigvals(A)
    osc = ev[ev.imag > 1e-9 * np.max(np.abs(ev))]
    if osc.size == 0:
        return None
    return float(osc[np.argmax(osc.real)].imag)


def linearize(
    design: ValveDesign | None = None,
    *,
    phi_frac: float = 0.5,
    Qs: float | None = None,
    A_L1: float | None = None,
    A_L2: float | None = None,
    effects: m.Effects | None = None,
    friction: str = "sliding",
    x_amp: float | None = None,
    Pc1: float = 0.0,
    Pc2: float = 0.0,
    rel_step: float = 1e-6,
) -> Linearization:
    r"""Linearise the dynamic model at its static equilibrium.

    The equilibrium is :func:`flowdivider.steady.solve_steady` (spool at rest, all
    pressures constant, no friction force held).  The Jacobian of
    :func:`flowdivider.model.rhs` there is taken by central differences with the step
    of state ``j`` ``h_j = rel_step * STATE_SCALE[j]`` (1 nm, 10 nm/s, 1 Pa by
    default: far inside the orifice law's 1 kPa transition and the end stops'
    smoothing, far above rounding).  See the module docstring for the treatment of
    friction and of the load lags ``Pc1, Pc2`` (dropped: ``A`` is 9x9).

    Parameters
    ----------
    design : ValveDesign, optional
        Default: the paper's Table 3 design.
    phi_frac : float
        Spool angle ``phi/phi0`` [-], in (0, 1).
    Qs : float, optional
        Source flow [m^3/s]; default the design's nominal flow.
    A_L1, A_L2 : float, optional
        Load orifice areas [m^2]; default sized for the nominal load pressure.
    effects : Effects, optional
        Which non-ideal effects the model includes (default all).
    friction : {"sliding", "describing", "regularised"}
        Treatment of the friction's ``tanh`` at ``v = 0`` (module docstring).
    x_amp : float, optional
        Spool oscillation amplitude [m] for ``friction="describing"``.
    Pc1, Pc2 : float
        Load back-pressures [Pa] (held).
    rel_step : float
        Difference step over the state scale [-], in (0, 1e-2].

    Returns
    -------
    Linearization
    """
    from flowdivider.sizing import size_design
    from flowdivider.steady import solve_steady

    d = design or ValveDesign.paper_optimum()
    eff = effects or m.Effects()
    xa = _check_friction(friction, x_amp)
    rs = in_range("rel_step", rel_step, 0.0, 1e-2, low_open=True)
    ss = solve_steady(d, phi_frac=phi_frac, Qs=Qs, A_L1=A_L1, A_L2=A_L2, Pc1=Pc1, Pc2=Pc2,
                      effects=eff)
    p = m.build_params(d, eff, sizing=size_design(d))
    y0, u = ss.y.copy(), ss.u.copy()
    p_lin = p.copy()
    if friction != "regularised":
        p_lin[m.P_ON_FRIC] = 0.0
    A_full = numerical_jacobian(lambda y: m.rhs(y, p_lin, u), y0, rs * m.STATE_SCALE)
    A = A_full[:N_LIN, :N_LIN].copy()
    B_eq = 0.0
    if friction == "describing" and eff.friction and d.F_c > 0:
        mass = p[m.P_MASS]
        w = _least_damped_frequency(A)
        for _ in range(50):
            if w is None or w <= 0:
                break
            B_new = 4.0 * d.F_c / (math.pi * w * xa)
            Ad = A.copy()
            Ad[m.S_V, m.S_V] -= B_new / mass
            w_new = _least_damped_frequency(Ad)
            converged = abs(B_new - B_eq) <= 1e-9 * B_new
            B_eq, w = B_new, w_new
            if converged:
                break
        A[m.S_V, m.S_V] -= B_eq / mass
        A_full[m.S_V, m.S_V] -= B_eq / mass
    elif friction == "regularised" and eff.friction:
        # the slope of the regularised friction at v = 0, for the record [N s/m]
        B_eq = d.F_s / d.v_eps
    return Linearization(A=A, A_full=A_full, y0=y0, u=u, p=p, design=d, effects=eff,
                         friction=friction, friction_damping=float(B_eq), rel_step=rs)


# ======================================================================================
# Characteristic polynomial and the Routh-Hurwitz criterion
# ======================================================================================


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
    axis), ``eps_used`` (the epsilon rule was applied), ``stable`` (every root in the
    open left half-plane).
    """

    first_column: tuple
    sign_changes: int
    marginal: bool
    eps_used: bool
    zero_row: bool
    stable: bool
    array: tuple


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
    c = []
    for i, v in enumerate(coeffs):
        if isinstance(v, Fraction):
            c.append(v)
        else:
            c.append(Fraction(finite(f"coeffs[{i}]", v)))
    while len(c) > 1 and c[0] == 0:
        c.pop(0)
    n = len(c) - 1
    if n < 1 or c[0] == 0:
        raise ParameterError("coeffs must describe a polynomial of degree >= 1 "
                             "(a nonzero leading coefficient)")
    if c[0] < 0:
        c = [-v for v in c]
    width = n // 2 + 1
    r0 = (c[0::2] + [Fraction(0)] * width)[:width]
    r1 = (c[1::2] + [Fraction(0)] * width)[:width]
    rows = [r0, r1]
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
            rows[i] = cur
        if cur[0] == 0:
            eps_used = True
            cur = list(cur)
            cur[0] = eps_f * big
            rows[i] = cur
        big = max(big, max(abs(v) for v in cur))
        if i == n:
            break
        nxt = []
        for j in range(width):
            a = above[j + 1] if j + 1 < width else Fraction(0)
            b = cur[j + 1] if j + 1 < width else Fraction(0)
            nxt.append((cur[0] * a - above[0] * b) / cur[0])
        rows.append(nxt)
    first = [r[0] for r in rows[: n + 1]]
    changes = sum(1 for a, b in zip(first[:-1], first[1:], strict=True) if (a > 0) != (b > 0))
    marginal = zero_row or (eps_used and changes == 0)
    stable = changes == 0 and not zero_row and not eps_used
    return RouthResult(
        first_column=tuple(float(v) for v in first), sign_changes=changes, marginal=marginal,
        eps_used=eps_used, zero_row=zero_row, stable=stable,
        array=tuple(tuple(float(v) for v in r) for r in rows[: n + 1]),
    )


# ======================================================================================
# Stability of one operating point
# ======================================================================================


@dataclass(frozen=True)
class StabilityResult:
    """Small-signal stability of a design at one operating point (SI).

    Per eigenvalue ``lambda`` (sorted slowest first, by ``|Re lambda|``):
    ``damping_ratios = -Re/|lambda|`` [-], ``natural_frequencies = |lambda|`` [rad/s],
    ``time_constants = 1/|Re lambda|`` [s] (``inf`` for a zero real part).
    ``stable``: every ``Re lambda < -tol`` [1/s]; ``routh_hurwitz_stable``: the Routh
    array of the characteristic polynomial has no sign change and no special case;
    ``agree``: the two verdicts coincide.
    """

    eigenvalues: np.ndarray
    damping_ratios: np.ndarray
    natural_frequencies: np.ndarray
    time_constants: np.ndarray
    slowest_time_constant: float
    fastest_time_constant: float
    spectral_abscissa: float
    min_damping_ratio: float
    stable: bool
    tol: float
    char_poly: CharPoly
    routh: RouthResult
    routh_hurwitz_stable: bool
    agree: bool
    linearization: Linearization

    def to_dict(self) -> dict:
        """JSON-ready summary with the interface keys ``stable``, ``eigenvalues``
        (``[re, im]`` pairs, 1/s) and ``routh_hurwitz_stable``."""
        lin = self.linearization
        eq = {name: float(lin.y0[i]) for i, name in enumerate(m.STATE_NAMES)}
        return {
            "stable": bool(self.stable),
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "routh_hurwitz_stable": bool(self.routh_hurwitz_stable),
            "agree": bool(self.agree),
            "damping_ratios": [float(v) for v in self.damping_ratios],
            "natural_frequencies": [float(v) for v in self.natural_frequencies],
            "time_constants": [_finite_or_none(v) for v in self.time_constants],
            "slowest_time_constant": _finite_or_none(self.slowest_time_constant),
            "fastest_time_constant": _finite_or_none(self.fastest_time_constant),
            "spectral_abscissa": float(self.spectral_abscissa),
            "min_damping_ratio": float(self.min_damping_ratio),
            "tol": float(self.tol),
            "characteristic_polynomial": [float(v) for v in self.char_poly.coeffs],
            "routh_first_column": list(self.routh.first_column),
            "routh_sign_changes": int(self.routh.sign_changes),
            "routh_marginal": bool(self.routh.marginal),
            "friction": lin.friction,
            "friction_damping": float(lin.friction_damping),
            "states": list(lin.state_names),
            "phi_frac": lin.phi_frac,
            "Qs": lin.Qs,
            "A_L1": float(lin.u[m.U_AL1]),
            "A_L2": float(lin.u[m.U_AL2]),
            "equilibrium": eq,
        }


def _finite_or_none(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def eigen_summary(ev: np.ndarray) -> dict[str, np.ndarray | float]:
    """Damping ratios, natural frequencies and time constants of eigenvalues [1/s]."""
    ev = np.asarray(ev, dtype=complex)
    order = np.lexsort((-ev.imag, np.abs(ev.real)))
    ev = ev[order]
    wn = np.abs(ev)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(wn > 0, -ev.real / np.where(wn > 0, wn, 1.0), 1.0)
        tau = np.where(ev.real != 0, 1.0 / np.abs(np.where(ev.real != 0, ev.real, 1.0)),
                       np.inf)
    osc = ev.imag != 0
    return {
        "eigenvalues": ev, "damping_ratios": zeta, "natural_frequencies": wn,
        "time_constants": tau, "slowest": float(np.max(tau)), "fastest": float(np.min(tau)),
        "abscissa": float(np.max(ev.real)),
        "min_zeta": float(np.min(zeta[osc])) if np.any(osc) else float(np.min(zeta)),
    }


def stability(
    design: ValveDesign | Linearization | None = None,
    *,
    tol: float | None = None,
    **linearize_kwargs,
) -> StabilityResult:
    r"""Small-signal stability of a design at an operating point.

    Eigenvalues of the linearisation ``A`` (:func:`linearize`, computed on the
    state-scaled matrix), and the Routh-Hurwitz criterion on its characteristic
    polynomial (:func:`characteristic_polynomial`, :func:`routh_hurwitz`) - the
    paper's suggested test (Sec. 4).  For a mode ``lambda = -zeta w_n + i w_n
    sqrt(1-zeta^2)``: damping ratio ``zeta``, natural frequency ``w_n`` [rad/s], time
    constant ``1/(zeta w_n)`` [s].

    Parameters
    ----------
    design : ValveDesign or Linearization, optional
        A design (then ``linearize_kwargs`` go to :func:`linearize`) or a ready
        linearisation.  Default: the Table 3 design at its nominal point.
    tol : float, optional
        Stability margin [1/s]: ``stable`` needs every ``Re lambda < -tol``.  Default
        ``1e-9 * max |lambda|``, above the error of the difference Jacobian.
    **linearize_kwargs
        ``phi_frac``, ``Qs``, ``A_L1``, ``A_L2``, ``effects``, ``friction``,
        ``x_amp``, ... (see :func:`linearize`).

    Returns
    -------
    StabilityResult
    """
    if isinstance(design, Linearization):
        if linearize_kwargs:
            raise ParameterError("give either a Linearization or linearize() options, "
                                 f"not both (got {', '.join(linearize_kwargs)})")
        lin = design
    else:
        lin = linearize(design, **linearize_kwargs)
    As = lin.scaled_A()
    ev = np.linalg.eigvals(As)
    if not np.all(np.isfinite(ev)):
        raise SolverError("the eigenvalues of the linearised model are not finite")
    s = eigen_summary(ev)
    rho = float(np.max(np.abs(ev)))
    t = 1e-9 * rho if tol is None else in_range("tol", tol, 0.0, math.inf)
    stable = bool(s["abscissa"] < -t)
    cp = characteristic_polynomial(As)
    rh = routh_hurwitz(cp.exact)
    return StabilityResult(
        eigenvalues=s["eigenvalues"], damping_ratios=s["damping_ratios"],
        natural_frequencies=s["natural_frequencies"], time_constants=s["time_constants"],
        slowest_time_constant=s["slowest"], fastest_time_constant=s["fastest"],
        spectral_abscissa=s["abscissa"], min_damping_ratio=s["min_zeta"], stable=stable,
        tol=float(t), char_poly=cp, routh=rh, routh_hurwitz_stable=rh.stable,
        agree=stable == rh.stable, linearization=lin,
    )


# ======================================================================================
# Stability map
# ======================================================================================


def load_orifice_areas(design: ValveDesign, phi_frac: float, Qs: float,
                       load_pressure: float) -> tuple[float, float]:
    r"""Load orifice areas [m^2] that put both loads at ``load_pressure`` [Pa].

    .. math::  A_{Li} = \frac{Q_{Lid}}{C_d \sqrt{2 P_L / \rho}}

    (the orifice equation, paper Eqs. 1-2, to tank), with the desired branch flows
    ``Q_L1d, Q_L2d`` of Eq. 6 at ``phi_frac`` and ``Qs`` (identical fixed orifices).
    """
    from flowdivider.steady import desired_flows

    positive("load_pressure", load_pressure, "Pa")
    q1, q2 = desired_flows(positive("Qs", Qs, "m^3/s"),
                           in_range("phi_frac", phi_frac, 0.0, 1.0, low_open=True,
                                    high_open=True))
    k = design.Cd * math.sqrt(2.0 * load_pressure / design.rho)
    return q1 / k, q2 / k


@dataclass(frozen=True)
class StabilityMap:
    """Stability over a grid of operating points, in table form (one row a point).

    Columns (tuples of equal length): ``phi_frac`` [-], ``Qs`` [m^3/s], ``load_pressure``
    [Pa], ``A_L1``, ``A_L2`` [m^2], ``stable``, ``routh_hurwitz_stable``, ``agree``,
    ``spectral_abscissa`` [1/s], ``min_damping_ratio`` [-], ``slowest_time_constant``
    [s], ``error`` (``None``, or why the point has no result - e.g. no equilibrium; such
    points count as not stable and are left out of ``all_agree``), and
    ``eigenvalues`` (one array per point, empty where ``error``).
    """

    phi_frac: tuple
    Qs: tuple
    load_pressure: tuple
    A_L1: tuple
    A_L2: tuple
    stable: tuple
    routh_hurwitz_stable: tuple
    agree: tuple
    spectral_abscissa: tuple
    min_damping_ratio: tuple
    slowest_time_constant: tuple
    error: tuple
    eigenvalues: tuple
    friction: str

    COLUMNS = ("phi_frac", "Qs", "load_pressure", "A_L1", "A_L2", "stable",
               "routh_hurwitz_stable", "agree", "spectral_abscissa", "min_damping_ratio",
               "slowest_time_constant", "error")

    def __len__(self) -> int:
        return len(self.phi_frac)

    @property
    def solved(self) -> tuple:
        return tuple(e is None for e in self.error)

    @property
    def all_agree(self) -> bool:
        """Eigenvalue and Routh-Hurwitz verdicts agree at every solved point."""
        return all(a for a, ok in zip(self.agree, self.solved, strict=True) if ok)

    @property
    def all_stable(self) -> bool:
        return all(self.stable) and len(self) > 0

    def rows(self) -> list[dict]:
        return [{c: getattr(self, c)[i] for c in self.COLUMNS} for i in range(len(self))]

    def to_dict(self) -> dict:
        return {
            "columns": list(self.COLUMNS),
            "rows": [[_jsonable_cell(r[c]) for c in self.COLUMNS] for r in self.rows()],
            "all_agree": self.all_agree,
            "all_stable": self.all_stable,
            "friction": self.friction,
        }


def _jsonable_cell(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(v) else None
    return v


def stability_map(
    design: ValveDesign | None,
    phi_fracs: Sequence[float],
    Qss: Sequence[float],
    load_pressures: Sequence[float],
    *,
    effects: m.Effects | None = None,
    friction: str = "sliding",
    x_amp: float | None = None,
) -> StabilityMap:
    """Stability over every combination of ``phi_frac``, ``Q_s`` and load pressure.

    At each point both load orifices are set by :func:`load_orifice_areas` so that
    the loads sit at the given pressure [Pa] with the ideal flow division, the model
    is linearised (:func:`linearize`) and :func:`stability` gives both verdicts.  A
    point whose equilibrium cannot be found is recorded with its ``error`` and the
    rest of the map still completes.

    Parameters
    ----------
    design : ValveDesign or None (Table 3)
    phi_fracs : sequence of float in (0, 1)
    Qss : sequence of float > 0 [m^3/s]
    load_pressures : sequence of float > 0 [Pa]
    effects, friction, x_amp
        As for :func:`linearize`.
    """
    d = design or ValveDesign.paper_optimum()
    _check_friction(friction, x_amp)
    grids = []
    for name, vals, lo in (("phi_fracs", phi_fracs, 0.0), ("Qss", Qss, 0.0),
                           ("load_pressures", load_pressures, 0.0)):
        a = finite_array(name, vals)
        if a.size == 0:
            raise ParameterError(f"{name} must hold at least one value")
        if np.any(a <= lo):
            raise ParameterError(f"{name} must be > 0")
        grids.append(a)
    if np.any(grids[0] >= 1.0):
        raise ParameterError("phi_fracs must lie in the accepted range (0, 1)")
    cols: dict[str, list] = {c: [] for c in StabilityMap.COLUMNS}
    eigs = []
    for f in grids[0]:
        for q in grids[1]:
            for pl in grids[2]:
                a1, a2 = load_orifice_areas(d, f, q, pl)
                row = {"phi_frac": float(f), "Qs": float(q), "load_pressure": float(pl),
                       "A_L1": a1, "A_L2": a2}
                try:
                    r = stability(d, phi_frac=float(f), Qs=float(q), A_L1=a1, A_L2=a2,
                                  effects=effects, friction=friction, x_amp=x_amp)
                except SolverError as e:
                    row.update(stable=False, routh_hurwitz_stable=False, agree=False,
                               spectral_abscissa=math.nan, min_damping_ratio=math.nan,
                               slowest_time_constant=math.nan, error=str(e))
                    eigs.append(np.zeros(0, dtype=complex))
                else:
                    row.update(stable=r.stable, routh_hurwitz_stable=r.routh_hurwitz_stable,
                               agree=r.agree, spectral_abscissa=r.spectral_abscissa,
                               min_damping_ratio=r.min_damping_ratio,
                               slowest_time_constant=r.slowest_time_constant, error=None)
                    eigs.append(r.eigenvalues)
                for c in StabilityMap.COLUMNS:
                    cols[c].append(row[c])
    return StabilityMap(**{c: tuple(v) for c, v in cols.items()}, eigenvalues=tuple(eigs),
                        friction=friction)


# ======================================================================================
# Oscillation in a time response
# ======================================================================================


@dataclass(frozen=True)
class OscillationResult:
    """Whether a response keeps oscillating after ``t_after``.

    ``amplitudes``: half the peak-to-peak of the detrended signal in each window
    [signal unit]; ``growth_ratio``: last window's amplitude over the first's [-];
    ``frequency`` [Hz] and ``period`` [s] from the zero crossings of the detrended
    signal (``None`` when there are fewer than two crossings); ``cycles_per_window``
    the smallest number of half-cycles in a window over two; ``floor`` the amplitude
    below which the signal counts as settled [signal unit].
    """

    oscillating: bool
    amplitude: float
    amplitudes: tuple
    growth_ratio: float
    frequency: float | None
    period: float | None
    cycles_per_window: float
    floor: float
    reason: str


def detect_oscillation(
    t,
    y,
    t_after: float,
    *,
    rel_tol: float = 0.1,
    n_windows: int = 4,
    atol: float | None = None,
    min_cycles: float = 1.0,
) -> OscillationResult:
    r"""Detect a sustained oscillation in a response after it should have settled.

    The part of ``y(t)`` with ``t >= t_after`` is resampled uniformly (linear
    interpolation; solver output is not uniform) and cut into ``n_windows`` equal
    windows.  The signal is detrended (slow drift and the settled value do not
    count): by its moving average over one period of the detected frequency, which
    removes a sinusoid of that period and keeps a linear trend exactly, or by a
    least-squares line when there is no period.  In each window the amplitude ``a_k``
    is half the peak-to-peak of the detrended signal.  The response oscillates when

    * the last window's amplitude exceeds the floor ``atol``,
    * it has not decayed: ``a_last >= (1 - rel_tol) a_first`` (a mode with damping
      ``sigma`` decays by ``exp(-sigma T)`` over the span ``T`` between the windows'
      centres), and
    * every window holds at least ``min_cycles`` cycles (two zero crossings of the
      detrended signal per cycle) - a trend is not an oscillation.

    The frequency is half the number of zero crossings per unit time of the
    detrended signal over the whole analysed span, with crossing times interpolated.

    Parameters
    ----------
    t : (n,) array
        Time [s], strictly increasing.
    y : (n,) array
        Signal (any unit).
    t_after : float
        Start of the analysed span [s]; at least 8 samples must follow it.
    rel_tol : float
        Accepted relative decay of the amplitude across the span, in (0, 1).
    n_windows : int
        Number of windows, >= 2.
    atol : float, optional
        Amplitude floor [signal unit]; default ``1e-3`` times the peak-to-peak of
        ``y`` over the whole record, so that the size of the disturbance (or of the
        oscillation itself) sets the scale and integrator noise at the tolerance level
        does not count.
    min_cycles : float
        Cycles required in each window, > 0.

    Returns
    -------
    OscillationResult
    """
    t = finite_array("t", t)
    y = finite_array("y", y)
    if t.shape != y.shape:
        raise ParameterError(f"t and y must have the same length, got {t.size} and {y.size}")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ParameterError("t must be strictly increasing with at least two samples")
    ta = in_range("t_after", t_after, t[0], t[-1], high_open=True, unit="s")
    in_range("rel_tol", rel_tol, 0.0, 1.0, low_open=True, high_open=True)
    positive("min_cycles", min_cycles)
    if int(n_windows) != n_windows or n_windows < 2:
        raise ParameterError(f"n_windows = {n_windows!r} must be a whole number >= 2")
    n_windows = int(n_windows)
    sel = t >= ta
    n_sel = int(np.count_nonzero(sel))
    if n_sel < 8:
        raise ParameterError(f"only {n_sel} samples after t_after = {ta:g} s; need >= 8")
    floor = (1e-3 * float(np.ptp(y)) if atol is None
             else in_range("atol", atol, 0.0, math.inf))
    floor = max(floor, 1e-300)
    n_uni = max(64 * n_windows, 2 * n_sel)
    tu = np.linspace(ta, t[-1], n_uni)
    yu = np.interp(tu, t, y)
    # frequency from the crossings of the whole span, detrended as one piece
    coef = np.polyfit(tu - ta, yu, 1)
    ru = yu - np.polyval(coef, tu - ta)
    tc = _zero_crossings(tu, ru, 0.01 * max(0.5 * float(np.ptp(ru)), floor))
    if tc.size >= 2:
        period = 2.0 * float(np.mean(np.diff(tc)))
        freq = 1.0 / period
    else:
        period = freq = None
    # detrend: a moving average over exactly one period removes a sinusoid of that
    # period exactly and keeps a linear trend exactly; without a period, a line
    tr, rr = tu, ru
    if period is not None:
        dt = tu[1] - tu[0]
        w = int(round(period / dt)) | 1          # odd, so the average is centred
        if 1 < w < n_uni // 2:
            cs = np.concatenate([[0.0], np.cumsum(yu)])
            ma = (cs[w:] - cs[:-w]) / w
            h = (w - 1) // 2
            tr, rr = tu[h:h + ma.size], yu[h:h + ma.size] - ma
    edges = np.linspace(0, tr.size, n_windows + 1).astype(int)
    amps, crossings = [], []
    for k in range(n_windows):
        tw, r = tr[edges[k]:edges[k + 1]], rr[edges[k]:edges[k + 1]]
        amps.append(0.5 * float(np.ptp(r)))
        crossings.append(_zero_crossings(tw, r, 0.01 * max(amps[-1], floor)))
    half_cycles = min(c.size for c in crossings)
    cycles = half_cycles / 2.0
    growth = amps[-1] / amps[0] if amps[0] > 0 else (math.inf if amps[-1] > 0 else 1.0)
    if amps[-1] <= floor:
        ok, reason = False, f"settled: amplitude {amps[-1]:.3g} below the floor {floor:.3g}"
    elif cycles < min_cycles:
        ok, reason = False, (f"no oscillation: {cycles:g} cycles in the sparsest window "
                             f"(< {min_cycles:g}); a trend or a single transient")
    elif growth < 1.0 - rel_tol:
        ok, reason = False, f"decaying: amplitude ratio last/first window {growth:.3g}"
    else:
        ok, reason = True, (f"sustained: amplitude ratio last/first window {growth:.3g}"
                            + (f", {freq:.4g} Hz" if freq else ""))
    return OscillationResult(
        oscillating=ok, amplitude=amps[-1], amplitudes=tuple(amps),
        growth_ratio=float(growth), frequency=freq, period=period, cycles_per_window=cycles,
        floor=floor, reason=reason,
    )


def _zero_crossings(t: np.ndarray, r: np.ndarray, hyst: float) -> np.ndarray:
    """Times where ``r`` changes sign, with a hysteresis band ``+-hyst`` against noise.

    Samples inside the band keep the previous sign; a crossing is counted where the
    (band-filtered) sign flips, interpolated linearly between the two samples around
    it.  Vectorised: the band's hold is a forward fill of the last non-zero sign.
    """
    s = np.where(r > hyst, 1, np.where(r < -hyst, -1, 0))
    nz = np.flatnonzero(s)
    if nz.size < 2:
        return np.empty(0)
    flips = nz[1:][s[nz[1:]] != s[nz[:-1]]]  # first sample of each new sign
    if flips.size == 0:
        return np.empty(0)
    i0 = flips - 1
    t0, t1, r0, r1 = t[i0], t[flips], r[i0], r[flips]
    with np.errstate(divide="ignore", invalid="ignore"):
        tz = np.where(r1 != r0, t0 + (t1 - t0) * (0.0 - r0) / (r1 - r0), t1)
    return tz
