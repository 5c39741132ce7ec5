"""Orifice flow and the area of the spool's semicircular metering notches."""

from __future__ import annotations

import math

import numpy as np

from flowdivider.jitable import jitable


@jitable
def orifice_flow(cda, dp, rho, p_cr):
    r"""Turbulent orifice flow, regularised through zero pressure drop.

    .. math::
        Q = C_d A \sqrt{2/\rho}\; \frac{\Delta p}{(\Delta p^2 + p_{cr}^2)^{1/4}}

    For ``|dp| >> p_cr`` this is the turbulent orifice equation
    ``Q = Cd A sqrt(2 |dp| / rho) sign(dp)`` (paper Eqs. 1-2; Merritt 1967, Eq. 3-6).
    Near zero it becomes linear, ``Q ~ Cd A sqrt(2/rho) dp / sqrt(p_cr)``, a laminar-like
    transition that keeps the ODE right-hand side smooth.  The function is odd in
    ``dp`` and strictly increasing.

    Parameters
    ----------
    cda : float or array
        Discharge coefficient times area, ``Cd A`` [m^2].
    dp : float or array
        Pressure drop across the orifice, upstream minus downstream [Pa].
    rho : float
        Fluid density [kg/m^3].
    p_cr : float
        Transition pressure [Pa] (default 1 kPa in :class:`ValveDesign`; assumed).

    Returns
    -------
    Q : float or array
        Volume flow [m^3/s], positive from upstream to downstream.
    """
    return cda * np.sqrt(2.0 / rho) * dp / np.sqrt(np.sqrt(dp * dp + p_cr * p_cr))


@jitable
def orifice_flow_per_area(dp, rho, p_cr):
    r"""``orifice_flow / (C_d A) = sqrt(2/rho) dp / (dp^2 + p_cr^2)^(1/4)`` [m/s]: the
    flow's derivative with respect to ``C_d A`` (it is linear in it)."""
    return math.sqrt(2.0 / rho) * dp / math.sqrt(math.sqrt(dp * dp + p_cr * p_cr))


@jitable
def orifice_flow_slope(cda, dp, rho, p_cr):
    r"""``d orifice_flow / d dp`` [m^3/(s Pa)], the derivative of :func:`orifice_flow`:

    .. math::
        \frac{\partial Q}{\partial \Delta p} = C_d A \sqrt{2/\rho}\;
            \frac{\Delta p^2/2 + p_{cr}^2}{(\Delta p^2 + p_{cr}^2)^{5/4}}

    positive everywhere; ``C_d A sqrt(2/rho) / sqrt(p_cr)`` at ``dp = 0`` and ``Q / (2 dp)``
    (the turbulent law's) for ``|dp| >> p_cr``.
    """
    s = dp * dp + p_cr * p_cr
    return (cda * math.sqrt(2.0 / rho) * (0.5 * dp * dp + p_cr * p_cr)
            / (s * math.sqrt(math.sqrt(s))))


@jitable
def notch_area_fraction(F):
    r"""Normalised area of a circular segment cut from a semicircular notch.

    A semicircular notch of radius ``R`` whose straight edge is perpendicular to the
    spool axis is uncovered by the casing groove edge to a depth ``h``
    (``F = h/R``, clipped to [0, 1]).  The open area is the circular segment

    .. math::
        A = R^2 \left[\cos^{-1}(1-F) - (1-F)\sqrt{2F - F^2}\right]

    and ``a(F) = A / (pi R^2 / 2)`` runs from 0 (closed) to 1 (the whole half disc).
    Source: area of a circular segment of height ``h`` (any geometry handbook);
    the notch shape is that of the paper's Fig. 3 item 5.
    """
    Fc = np.minimum(np.maximum(F, 0.0), 1.0)
    one = 1.0 - Fc
    # both terms from the same rounded 1 - F, with 2F - F^2 = (1 - one)(1 + one): near
    # F = 0 they nearly cancel (the area grows like F^1.5), and taking F itself in the
    # root but its rounded complement in the arccos left an error of ~1e-9 there (F =
    # 7e-17 gave more area than F = 1e-6); the maximum keeps a rounding off negative
    seg = np.arccos(one) - one * np.sqrt((1.0 - one) * (1.0 + one))
    return np.maximum(seg, 0.0) / (np.pi / 2.0)


@jitable
def notch_area(h, R_n, n, A_leak):
    r"""Open area of ``n`` semicircular notches of radius ``R_n`` at opening ``h``.

    .. math::  A_v = n \frac{\pi R_n^2}{2} a(h/R_n) + A_{leak}

    Parameters
    ----------
    h : float or array
        Opening, the depth of notch uncovered [m]; ``h <= 0`` is closed.
    R_n : float
        Notch radius [m].
    n : float
        Number of notches [-].
    A_leak : float
        Residual area of a closed orifice (lap clearance) [m^2], keeps the
        closed orifice from being a perfect seal.

    Returns
    -------
    A_v : float or array
        Area [m^2]; saturates at ``n pi R_n^2 / 2 + A_leak`` for ``h >= R_n``.
    """
    return n * (np.pi * R_n * R_n / 2.0) * notch_area_fraction(h / R_n) + A_leak


@jitable
def notch_area_slope(h, R_n, n):
    r"""``d notch_area / dh`` [m], the derivative of :func:`notch_area`:

    .. math::  \frac{dA_v}{dh} = 2 n R_n \sqrt{F (2 - F)}, \quad F = h / R_n \in (0, 1)

    the total chord width of the ``n`` notches at the uncovering edge (the derivative of
    the circular segment's area by its height); 0 where the notches are shut or wide
    open (the one-sided value at ``F = 1``, where the area stops growing, is taken as 0).
    """
    F = h / R_n
    if F <= 0.0 or F >= 1.0:
        return 0.0
    return 2.0 * n * R_n * math.sqrt(F * (2.0 - F))


def notch_opening_fraction(a: float) -> float:
    """Inverse of :func:`notch_area_fraction`: the ``F = h/R`` that gives area fraction ``a``.

    Solved by bisection (the area fraction is strictly increasing on [0, 1]).
    """
    from flowdivider.validate import in_range

    a = in_range("area fraction", a, 0.0, 1.0)
    lo, hi = 0.0, 1.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if notch_area_fraction(mid) < a:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
