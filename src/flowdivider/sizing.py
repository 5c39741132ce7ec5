"""Sizing: the dimensions a design's targets imply at its nominal operating point.

The optimised parameters of Table 3 are partly targets, not dimensions: ``dPt`` and
``PoPt`` set pressure drops at the nominal point (``Q_s = Qs_nom``, ``phi = phi0/2``,
both loads at ``PL_nom``), ``Fo`` the centred opening.  The orifice areas follow
(``docs/model.md`` sec. "Sizing"):

1. ``dP_o = PoPt dPt`` across each fixed orifice, ``dP_v = (1 - PoPt) dPt`` across
   each variable orifice, ``P_s = P_L + dPt``.
2. Fixed orifice (Eq. 1 inverted): ``A_o = (Q_b - Q_bridge) / (Cd sqrt(2 dP_o/rho))``
   with the bridge bypass ``Q_bridge = dP_o / R_bridge`` (it flows in parallel).
3. Variable orifice: ``A_v0 = Q_b / (Cd sqrt(2 dP_v/rho))``; ``A_vmax = A_v0 / a(Fo)``
   (``Fo`` a fraction of the notch opening; of the area if ``Fo_mode = 1``);
   ``R_n = sqrt(2 A_vmax / (n pi))``; ``h_0 = F R_n``.
4. Load orifices for ``PL_nom``: ``A_L = Q_b / (Cd sqrt(2 PL_nom/rho))``; the standard
   test's stepped branch ``A_L sqrt(PL_nom / PL_step)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.physics import groove_conductance, notch_area_fraction, notch_opening_fraction
from flowdivider.validate import positive

#: units of the derived quantities, for tables and JSON documentation
SIZING_UNITS = {
    "dP_o": "Pa", "dP_v": "Pa", "Ps_nom": "Pa", "Q_branch": "m^3/s", "A_o": "m^2",
    "d_o": "m", "A_v0": "m^2", "A_vmax": "m^2", "R_n": "m", "h0": "m", "F0_area": "-",
    "A_L": "m^2", "A_L_step": "m^2", "PL_step": "Pa", "A_e": "m^2", "L_g": "m",
    "G_g": "m^3/(s Pa)", "R_g": "Pa s/m^3", "R_bridge": "Pa s/m^3", "Q_bridge": "m^3/s",
    "bypass_fraction": "-", "B_visc": "N s/m", "G_leak_pilot": "m^3/(s Pa)",
    "G_leak_rim": "m^3/(s Pa)", "G_leak_centre": "m^3/(s Pa)", "x_open": "m",
}


@dataclass(frozen=True)
class Sizing:
    """Dimensions derived from a :class:`ValveDesign` (all SI, see ``SIZING_UNITS``)."""

    dP_o: float
    dP_v: float
    Ps_nom: float
    Q_branch: float
    A_o: float
    d_o: float
    A_v0: float
    A_vmax: float
    R_n: float
    h0: float
    F0_area: float
    A_L: float
    A_L_step: float
    PL_step: float
    A_e: float
    L_g: float
    G_g: float
    R_g: float
    R_bridge: float
    Q_bridge: float
    bypass_fraction: float
    B_visc: float
    G_leak_pilot: float
    G_leak_rim: float
    G_leak_centre: float
    x_open: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def fixed_orifice_area(design: ValveDesign, q_branch: float, dp: float) -> float:
    """Fixed-orifice area [m^2] that passes ``q_branch`` [m^3/s] at ``dp`` [Pa].

    Eq. 1 inverted, net of the bridge bypass that flows in parallel with the orifice.
    Used for the test rig's external, adjustable orifices ("set by their pressure drop").
    """
    positive("dP_fixed", dp, "Pa")
    r_bridge = bridge_resistance(design)
    q_or = q_branch - dp / r_bridge
    if q_or <= 0:
        raise ParameterError(
            f"dP_fixed = {dp:g} Pa drives {dp / r_bridge:g} m^3/s through the bridge alone, "
            f"more than the branch flow {q_branch:g} m^3/s; lower dP_fixed")
    return q_or / (design.Cd * math.sqrt(2.0 * dp / design.rho))


def bridge_resistance(design: ValveDesign) -> float:
    """Total resistance of one bridge path P_s -> P_a [Pa s/m^3] (groove, ends, pilot line)."""
    L_g = design.r * design.phi0
    R_g = 1.0 / groove_conductance(design.b, design.h_g, L_g, design.mu)
    return R_g * (1.0 + 2.0 * design.R_min_frac) + design.R_pilot


def check_notches(design: ValveDesign, R_n: float) -> None:
    """Refuse metering notches that cannot be cut into the spool.

    Two rules of the geometry (paper Fig. 3 item 5: ``n_notch`` semicircular notches of
    radius ``R_n`` in the edge of each metering land): a notch is shallower than the
    spool's radius, ``R_n < r``; and the ``n`` notches, each ``2 R_n`` wide, fit side by
    side around the land, ``n 2 R_n <= 2 pi r``.  ``R_n`` [m] follows from the flow
    targets (``Qs_nom``, ``dPt``, ``PoPt``, ``Fo``), so the message names those too.

    Raises
    ------
    ParameterError
        Naming every rule broken, with the numbers.
    """
    d = design
    broken = []
    if not R_n < d.r:
        broken.append(f"the notch radius R_n = {R_n:.4g} m must be below the spool radius "
                      f"r = {d.r:g} m")
    width, circ = d.n_notch * 2.0 * R_n, 2.0 * math.pi * d.r
    if width > circ:
        broken.append(f"n_notch = {d.n_notch:g} notches of width 2 R_n = {2.0 * R_n:.4g} m "
                      f"need {width:.4g} m, more than the spool circumference 2 pi r = "
                      f"{circ:.4g} m")
    if broken:
        raise ParameterError(
            "geometry cannot be built: " + "; ".join(broken) + " (R_n follows from Qs_nom, "
            f"dPt = {d.dPt:g} Pa, PoPt = {d.PoPt:g} and Fo = {d.Fo:g}: raise r or the "
            "variable-orifice drop (1 - PoPt) dPt, or open the notches further, Fo)")


def size_design(design: ValveDesign, PL_step: float = 15.0e6) -> Sizing:
    """Derive the valve's dimensions from its targets (see the module docstring).

    Parameters
    ----------
    design : ValveDesign
    PL_step : float
        Steady load pressure of branch 1 after the standard test's step [Pa]
        (15 MPa in the paper, Sec. 4).

    The result of a design (frozen, hashable) is kept for its next request: a run and
    its stability objective size the same design (:data:`_SIZE_CACHE` entries).
    """
    if type(design) is ValveDesign and type(PL_step) is float:
        return _size_cached(design, PL_step)
    return _size(design, PL_step)


#: how many sized designs :func:`size_design` keeps (an optimiser's recent ones)
_SIZE_CACHE = 512


def _size(design: ValveDesign, PL_step: float) -> Sizing:
    """:func:`size_design` itself."""
    from flowdivider.physics import annular_leakage_conductance

    d = design
    positive("PL_step", PL_step, "Pa")
    dP_o = d.PoPt * d.dPt
    dP_v = (1.0 - d.PoPt) * d.dPt
    Q_b = d.Qs_nom / 2.0
    L_g = d.r * d.phi0
    G_g = groove_conductance(d.b, d.h_g, L_g, d.mu)
    R_g = 1.0 / G_g
    R_bridge = bridge_resistance(d)
    Q_bridge = dP_o / R_bridge
    if Q_bridge >= Q_b:
        raise ParameterError(
            f"the bridge (b = {d.b:g} m, h_g = {d.h_g:g} m) bypasses {Q_bridge:g} m^3/s, more "
            f"than the branch flow {Q_b:g} m^3/s: the groove is far too conductive")
    A_o = (Q_b - Q_bridge) / (d.Cd * math.sqrt(2.0 * dP_o / d.rho))
    A_v0 = Q_b / (d.Cd * math.sqrt(2.0 * dP_v / d.rho))
    if d.Fo_mode == 0.0:
        F_open = d.Fo
        a0 = float(notch_area_fraction(d.Fo))
    else:
        a0 = d.Fo
        F_open = notch_opening_fraction(d.Fo)
    if not (math.isfinite(a0) and a0 > 0.0):
        raise ParameterError(
            f"Fo = {d.Fo:g} is too small: the centred notch opening a(Fo) = {a0:g} of the "
            "notch area must be positive (the notches could never pass the nominal flow)")
    A_vmax = A_v0 / a0
    R_n = math.sqrt(2.0 * A_vmax / (d.n_notch * math.pi))
    check_notches(d, R_n)
    h0 = F_open * R_n
    A_L = Q_b / (d.Cd * math.sqrt(2.0 * d.PL_nom / d.rho))
    A_L_step = A_L * math.sqrt(d.PL_nom / PL_step)
    A_e = math.pi * d.r**2
    B_visc = d.mu * math.pi * 2.0 * d.r * d.L_lands / d.delta
    return Sizing(
        dP_o=dP_o, dP_v=dP_v, Ps_nom=d.PL_nom + d.dPt, Q_branch=Q_b, A_o=A_o,
        d_o=math.sqrt(4.0 * A_o / math.pi), A_v0=A_v0, A_vmax=A_vmax, R_n=R_n, h0=h0,
        F0_area=a0, A_L=A_L, A_L_step=A_L_step, PL_step=PL_step, A_e=A_e, L_g=L_g, G_g=G_g,
        R_g=R_g, R_bridge=R_bridge, Q_bridge=Q_bridge, bypass_fraction=Q_bridge / Q_b,
        B_visc=B_visc,
        G_leak_pilot=annular_leakage_conductance(d.r, d.delta, d.L_pilot, d.mu, d.ecc),
        G_leak_rim=annular_leakage_conductance(d.r, d.delta, d.trim, d.mu, d.ecc),
        G_leak_centre=annular_leakage_conductance(d.r, d.delta, d.L_centre, d.mu, d.ecc),
        x_open=R_n - h0,
    )


_size_cached = functools.lru_cache(maxsize=_SIZE_CACHE)(_size)
