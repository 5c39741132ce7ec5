"""Laminar conductance of the pilot stage's rectangular groove (the hydraulic bridge)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flowdivider.jitable import jitable


@jitable
def groove_conductance(b, h_g, L, mu):
    r"""Laminar conductance of a shallow rectangular duct.

    .. math::
        G = \frac{b h^3}{12 \mu L}\left(1 - 0.63\,\frac{h}{b}\right)

    Plane Poiseuille flow between parallel plates with the first-order correction for
    the side walls of a rectangular duct of aspect ratio ``h/b`` (White, *Viscous Fluid
    Flow*, 3rd ed., Eq. 3-48 truncated; accurate to ~1 % for ``h/b < 0.5``).

    Parameters
    ----------
    b : float
        Groove width [m] (the paper's ``b``).
    h_g : float
        Groove depth [m], must be below ``b``.
    L : float
        Groove length along the flow [m]; for the bridge ``r phi0``.
    mu : float
        Dynamic viscosity [Pa s].

    Returns
    -------
    G : float
        Conductance ``Q / dp`` [m^3/(s Pa)].
    """
    return b * h_g**3 / (12.0 * mu * L) * (1.0 - 0.63 * h_g / b)


@jitable
def resistive_flow(dp, R, k):
    r"""Flow through a laminar resistance in series with local (entry/exit) losses.

    .. math::
        \Delta p = R\,Q + k\,Q|Q| \quad\Rightarrow\quad
        Q = \frac{2\,\Delta p}{R + \sqrt{R^2 + 4 k |\Delta p|}}

    the root of the quadratic written so that it stays exact and smooth as
    ``k -> 0`` (then ``Q = dp/R``).  ``k = K rho / (2 A^2)`` for a loss coefficient
    ``K`` referred to the duct velocity ``Q/A``.  The bridge uses it on the leg fed
    from ``P_s`` with ``K = 1 + K_in = 1.5``: the kinetic head the oil gains entering
    the groove plus the sharp-edged entrance loss ``K_in = 0.5`` (Idelchik, *Handbook of
    Hydraulic Resistance*, 3rd ed. 1994, diagram 3-1); the exit into the ``P_a`` chamber
    (diagram 4-1, ``K = 1``) dumps the dynamic head without changing the groove's static
    pressure, so it does not move the tap.

    Parameters
    ----------
    dp : float
        Pressure difference driving the flow [Pa].
    R : float
        Laminar resistance [Pa s/m^3], > 0.
    k : float
        Quadratic loss coefficient [Pa s^2/m^6], >= 0.

    Returns
    -------
    Q : float
        Flow [m^3/s], with the sign of ``dp``.
    """
    return 2.0 * dp / (R + np.sqrt(R * R + 4.0 * k * np.abs(dp)))


@jitable
def resistive_flow_slope(dp, R, k):
    r"""``d resistive_flow / d dp`` [m^3/(s Pa)], the derivative of :func:`resistive_flow`:

    .. math::
        \frac{\partial Q}{\partial \Delta p} = \frac{2}{R + S}
            - \frac{4 k |\Delta p|}{(R + S)^2 S}, \quad S = \sqrt{R^2 + 4 k |\Delta p|}

    (``1/R`` at ``dp = 0`` or ``k = 0``; equal to ``1 / (R + 2 k |Q|)``, the inverse of
    ``d(dp)/dQ``).
    """
    S = math.sqrt(R * R + 4.0 * k * abs(dp))
    RS = R + S
    return 2.0 / RS - 4.0 * k * abs(dp) / (RS * RS * S)


def groove_reynolds(Q, b, h_g, rho, mu):
    r"""Reynolds number of the flow in a rectangular groove [-].

    .. math::  Re = \frac{\rho\,(Q / b h)\, D_h}{\mu}, \qquad D_h = \frac{2 b h}{b + h}

    The laminar groove law (:func:`groove_conductance`) holds below the transition of
    rectangular ducts, ``Re ~ 2000-2300`` (White, *Viscous Fluid Flow*, sec. 6-1).
    """
    A = b * h_g
    d_h = 2.0 * b * h_g / (b + h_g)
    return rho * abs(Q) / A * d_h / mu


#: Reynolds number below which the groove flow is taken as laminar [-]: the transition of
#: rectangular ducts lies at ``Re_Dh ~ 2000-2300`` (White, *Viscous Fluid Flow*, 3rd ed.,
#: sec. 6-1; Hanks & Ruo, *I&EC Fundamentals* 5 (1966) 558: ~2200 at aspect ratio 0.2)
RE_LAMINAR = 2000.0


@dataclass(frozen=True)
class BridgeRegime:
    """Flow regime of the two bridge grooves at an operating point (paper Eqs. 3-4).

    ``reynolds`` [-] of each groove's flow ``Q_sb`` (:func:`groove_reynolds`);
    ``head_fraction`` [-] the groove's velocity head ``rho/2 (Q_sb/(b h_g))^2`` over the
    bridge's drop ``P_s - P_a``; ``entrance_loss_fraction`` [-] the modelled entrance
    loss ``k Q_sb^2`` (:func:`resistive_flow`) over the same drop (0 with the entrance
    losses off); ``laminar`` when both Reynolds numbers are below ``re_limit``
    (:data:`RE_LAMINAR`); ``warning`` a sentence when the bridge is outside the regime
    the model is valid for, else None.
    """

    reynolds: tuple[float, float]
    head_fraction: tuple[float, float]
    entrance_loss_fraction: tuple[float, float]
    laminar: bool
    re_limit: float
    warning: str | None

    def to_dict(self) -> dict:
        return {"reynolds": list(self.reynolds), "head_fraction": list(self.head_fraction),
                "entrance_loss_fraction": list(self.entrance_loss_fraction),
                "laminar": self.laminar, "re_limit": self.re_limit, "warning": self.warning}


def groove_regime(Q, dp, b, h_g, rho, mu, k):
    r"""``(Re, head fraction, entrance-loss fraction)`` of a groove passing ``Q`` [-].

    ``Re`` from :func:`groove_reynolds`; the velocity head ``rho/2 (Q/(b h))^2`` and
    the modelled local loss ``k Q^2`` (:func:`resistive_flow`), each over the drop
    ``dp`` [Pa] the groove path takes.  ``Q`` [m^3/s], ``b, h_g`` [m], ``rho``
    [kg/m^3], ``mu`` [Pa s], ``k`` [Pa s^2/m^6].
    """
    drop = max(abs(float(dp)), 1e-300)
    q = float(Q)
    return (float(groove_reynolds(q, b, h_g, rho, mu)),
            0.5 * rho * (q / (b * h_g)) ** 2 / drop, k * q * q / drop)
