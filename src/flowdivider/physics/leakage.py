"""Laminar leakage through the annular clearance between spool and casing."""

from __future__ import annotations

import numpy as np

from flowdivider.jitable import jitable


@jitable
def annular_leakage_conductance(r, delta, L, mu, ecc):
    r"""Conductance of an annular clearance of a spool land, with eccentricity.

    .. math::
        G = \frac{\pi D \delta^3}{12 \mu L}\left(1 + 1.5 \varepsilon^2\right), \quad D = 2r

    Laminar flow in a narrow annulus (``delta << r``), Merritt 1967 Eq. 4-11 (concentric)
    with the eccentricity factor of Tao & Donovan (1955); ``ecc = 0`` concentric,
    ``ecc = 1`` fully eccentric (2.5 times the concentric leakage).

    Parameters
    ----------
    r : float
        Spool radius [m].
    delta : float
        Radial clearance [m].
    L : float
        Sealing length of the land [m].
    mu : float
        Dynamic viscosity [Pa s].
    ecc : float
        Eccentricity ratio, 0 to 1 [-].

    Returns
    -------
    G : float
        Conductance ``Q / dp`` [m^3/(s Pa)].
    """
    return np.pi * 2.0 * r * delta**3 * (1.0 + 1.5 * ecc * ecc) / (12.0 * mu * L)
