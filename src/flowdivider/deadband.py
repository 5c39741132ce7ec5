"""The static steady state at an operating point, with friction's dead band and the
bridges' flow regime (issue 10; ``flowdivider steady``, ``fd.steady_state``).

A spool held by stick-slip friction (docs/model.md 2.6) can rest anywhere its net force
stays below the breakaway level ``F = F_s + shaft_ends F_seal``: the **dead band**.  Its
edges are static solves of the network (:func:`flowdivider.steady.static_equilibrium`)
with the held force ``-F`` and ``+F``; the friction-free equilibrium lies inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flowdivider import model as m
from flowdivider.errors import SolverError
from flowdivider.physics.groove import RE_LAMINAR, BridgeRegime, groove_regime
from flowdivider.sizing import size_design
from flowdivider.steady import (
    SteadyState,
    desired_flows,
    held_bristle,
    static_equilibrium,
    steady_from_state,
)
from flowdivider.validate import in_range, positive

# ======================================================================================
# The operating point: friction dead band and bridge flow regime (issue 10)
# ======================================================================================

def bridge_regime(design, p: np.ndarray, y: np.ndarray, u: np.ndarray,
                  sizing=None) -> BridgeRegime:
    """The bridge grooves' Reynolds numbers, velocity heads and laminar verdict.

    ``design`` gives the groove section ``b x h_g``; ``p`` (:func:`model.build_params`,
    at the run's temperature) the density and, through ``R_g ~ mu``, the run's viscosity
    ``mu = design.mu R_g(p) / R_g(sized)``; ``y, u`` a state and its inputs (SI); each
    bridge passes ``Q_sb`` over the drop ``P_s - P_a`` (:func:`physics.groove_regime`).
    The model's laminar groove law with entrance losses (docs/model.md 2.3) holds while
    ``Re < RE_LAMINAR``; above it the groove's own friction turns turbulent
    (``dp ~ Q^1.75``, Blasius), which the model does not have: ``warning`` says so.
    """

    s = sizing or size_design(design)
    rho, kg = float(p[m.P_RHO]), float(p[m.P_KG])
    mu = design.mu * float(p[m.P_RG]) / s.R_g
    out = m.outputs(y, p, u)
    (re1, h1, l1), (re2, h2, l2) = (
        groove_regime(out[q], y[m.S_PS] - y[pa], design.b, design.h_g, rho, mu, kg)
        for q, pa in ((m.O_QSB1, m.S_PA1), (m.O_QSB2, m.S_PA2)))
    laminar = max(re1, re2) < RE_LAMINAR
    warning = None
    if not laminar:
        warning = (f"bridge groove flow is not laminar (Re = {re1:.0f} / {re2:.0f} > "
                   f"{RE_LAMINAR:.0f}; White, Viscous Fluid Flow, sec. 6-1): the model's "
                   "laminar groove law with entrance losses is outside its valid regime, "
                   "so its bridge flows and tap pressures are not to be trusted here")
    elif kg == 0.0 and max(h1, h2) > 0.05:
        warning = ("the bridge entrance losses are switched off although the groove's "
                   f"velocity head is {100 * max(h1, h2):.1f} % of the bridge drop")
    return BridgeRegime(reynolds=(re1, re2), head_fraction=(h1, h2),
                        entrance_loss_fraction=(l1, l2), laminar=laminar,
                        re_limit=RE_LAMINAR, warning=warning)


def flow_error_percent(st: SteadyState, p: np.ndarray) -> float:
    """Signed division error ``e = [(Q_L1 - Q_L1d) - (Q_L2 - Q_L2d)] / Q_s`` [%].

    The integrand of the paper's Eq. 10 over ``Q_s``; at a static equilibrium
    ``Q_L1 + Q_L2 = Q_s = Q_L1d + Q_L2d``, so ``|e|`` is Eq. 8's ``%E_ss``.  Positive:
    branch 1 receives more than Eq. 6 asks.
    """
    q1d, q2d = desired_flows(st.Qs, st.phi_frac, float(p[m.P_AO1] / p[m.P_AO2]))
    return ((st.QL1 - q1d) - (st.QL2 - q2d)) / st.Qs * 100.0


@dataclass(frozen=True)
class SteadyOperatingPoint:
    """Static steady state of a design at an operating point, with friction's dead band.

    ``steady`` is the friction-free equilibrium (``ess_percent``, Eq. 8, and every
    pressure and flow); ``edges`` the two equilibria at the edges of the stick band,
    the static solves with the friction force held at ``-F`` and ``+F``
    (``F = F_s + shaft_ends F_seal`` [N], the breakaway level), ordered by their signed
    error (:func:`flow_error_percent`): a spool brought to rest anywhere between them
    stays there.  ``stick_band_percent`` is that signed error at each edge [%],
    ``stick_band_ess_percent`` Eq. 8 there (its absolute value), ``stick_band_x`` the
    spool positions [m].  ``load_pressure`` [Pa] is the pressure both load orifices
    ``A_L1, A_L2`` [m^2] are sized for (on the friction-free flows); ``temperature``
    [degC] the oil's.
    """

    steady: SteadyState
    edges: tuple[SteadyState, SteadyState]
    error_percent: float
    stick_band_percent: tuple[float, float]
    band_force: float
    temperature: float
    load_pressure: float
    A_L: tuple[float, float]
    bridge: BridgeRegime

    @property
    def ess_percent(self) -> float:
        return self.steady.ess_percent

    @property
    def stick_band_ess_percent(self) -> tuple[float, float]:
        return (abs(self.stick_band_percent[0]), abs(self.stick_band_percent[1]))

    @property
    def stick_band_x(self) -> tuple[float, float]:
        return (self.edges[0].x, self.edges[1].x)

    def to_dict(self) -> dict:
        """JSON-ready, SI (interface.md: ``ess_percent``, ``stick_band_percent``, ...)."""
        st = self.steady
        d = {"ess_percent": st.ess_percent, "error_percent": self.error_percent,
             "stick_band_percent": list(self.stick_band_percent),
             "stick_band_ess_percent": list(self.stick_band_ess_percent),
             "stick_band_x": list(self.stick_band_x), "stick_band_force": self.band_force}
        d.update(st.summary())
        d.update(temperature=self.temperature, load_pressure=self.load_pressure,
                 A_L1=self.A_L[0], A_L2=self.A_L[1], bridge_regime=self.bridge.to_dict())
        d["stick_band_edges"] = [
            {"friction_offset": e.friction_offset, "error_percent": b,
             **e.summary(), **{k: e.flows[k] for k in ("A_v1", "A_v2", "F_hyd",
                                                       "F_flow", "F_stop")}}
            for e, b in zip(self.edges, self.stick_band_percent, strict=True)]
        return d


def _load_flows(p: np.ndarray, y: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """``Q_L1, Q_L2`` [m^3/s] of state ``y``: the model's load law
    (:func:`flowdivider.model.load_flows_at`, part of ``model_eval``: ``Cd A_L`` orifice
    to the back-pressure, plus a cylinder's swept flow), without evaluating the rest of
    the model."""
    q1, q2 = m.load_flows_at(y, p, u)
    return float(q1), float(q2)


def loads_at_pressure(p: np.ndarray, qs: float, phi_frac: float, PL: float,
                      Pc1: float = 0.0, Pc2: float = 0.0, *, solve=None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Inputs ``u`` whose load orifices put both loads at ``PL`` [Pa] in the friction-free
    equilibrium, and that equilibrium ``y``.

    ``solve(p, u, guess=...)`` is the static solver (default
    :func:`flowdivider.steady.static_equilibrium`; the analysis passes the compiled
    Newton on the same residual, :func:`flowdivider.analysis.linearization.equilibrium`).

    ``A_Li = Q_Li / (Cd sqrt(2 (PL - Pc_i) / rho))`` (Eq. 1 inverted, ``rho`` of ``p``: the
    run's temperature) on the flows the valve delivers, iterated from Eq. 6's flows (the
    flows hardly depend on the loads: 1 pass at 50:50, 2-3 elsewhere), as a test engineer
    sets the loads by their gauges.
    """
    flows = desired_flows(qs, phi_frac, float(p[m.P_AO1] / p[m.P_AO2]))
    y = None
    for _ in range(8):
        u = load_inputs(p, qs, phi_frac, flows, PL, Pc1, Pc2)
        y = (solve or static_equilibrium)(p, u, guess=y)
        flows = _load_flows(p, y, u)
        if loads_at(y, PL):
            break
    return u, y


def load_inputs(p: np.ndarray, qs: float, phi_frac: float, flows: tuple[float, float],
                PL: float, Pc1: float = 0.0, Pc2: float = 0.0) -> np.ndarray:
    """The inputs ``u`` of :func:`loads_at_pressure`'s passes: load orifices
    ``A_Li = Q_Li / (Cd sqrt(2 (PL - Pc_i) / rho))`` [m^2] (Eq. 1 inverted) passing the
    branch flows ``flows`` [m^3/s] at ``PL`` [Pa]; the first pass's flows are Eq. 6's
    (:func:`flowdivider.steady.desired_flows`)."""
    cd1 = p[m.P_CD] * math.sqrt(2.0 * (PL - Pc1) / p[m.P_RHO])  # Q / A_L at PL [m/s]
    cd2 = p[m.P_CD] * math.sqrt(2.0 * (PL - Pc2) / p[m.P_RHO])
    return np.array([qs, phi_frac, flows[0] / cd1, flows[1] / cd2, Pc1, Pc2, 0.0, 0.0])


def loads_at(y: np.ndarray, PL: float) -> bool:
    """:func:`loads_at_pressure`'s test: both load pressures of the state ``y`` at
    ``PL`` [Pa] to 1e-8 (relative)."""
    return max(abs(y[m.S_PL1] / PL - 1.0), abs(y[m.S_PL2] / PL - 1.0)) < 1e-8


def phi_for_ratio(p: np.ndarray, qs: float, ratio: float, PL: float) -> float:
    """The spool angle ``phi/phi0`` [-] at which the valve's friction-free static steady
    state divides ``Q_L1/Q_L2 = ratio`` with both loads at ``PL`` [Pa]
    (:func:`loads_at_pressure`): Eq. 6 inverted on the valve's own characteristic,
    bypass and entrance losses included.  Brent's method on ``ln(Q_L1/Q_L2) - ln(ratio)``
    (monotone in the angle) over ``phi/phi0`` in [0.02, 0.98], to 1e-7.

    Raises
    ------
    SolverError
        When the ratio is outside what the valve reaches over that range.
    """
    from scipy.optimize import brentq

    from flowdivider.errors import SolverError

    target = math.log(positive("ratio", ratio))

    def g(phi: float) -> float:
        u, y = loads_at_pressure(p, qs, phi, PL)
        q1, q2 = _load_flows(p, y, u)
        return math.log(q1 / q2) - target

    lo, hi = 0.02, 0.98
    glo, ghi = g(lo), g(hi)
    if glo * ghi > 0.0:
        raise SolverError(f"the valve's static ratio over phi/phi0 {lo:g}..{hi:g} is "
                          f"{math.exp(glo + target):.4g}..{math.exp(ghi + target):.4g}; "
                          f"Q_L1/Q_L2 = {ratio:g} is out of reach")
    return float(brentq(g, lo, hi, xtol=1e-7))


def steady_state(design=None, phi_frac: float = 0.5, qs: float | None = None, *,
                 temperature: float = 40.0, PL: float | None = None, effects=None,
                 A_o1: float | None = None, A_o2: float | None = None) -> SteadyOperatingPoint:
    """The static steady state at an operating point and the friction dead band around it.

    Both load orifices are sized so that the friction-free equilibrium has both loads at
    ``PL``: ``A_Li = Q_Li / (Cd sqrt(2 PL / rho))`` (Eq. 1 inverted, ``rho`` at the run's
    temperature) on the flows the valve delivers, iterated from Eq. 6's flows.  Then
    the equilibrium is solved three times with the same loads (:func:`static_equilibrium`):
    friction free, and with the held friction force at ``-F`` and ``+F``
    (``F = F_s + shaft_ends F_seal`` [N], LuGre's breakaway level ``g(0)``,
    docs/model.md 2.6), the edges of the band in which friction holds the spool.

    Parameters
    ----------
    design : ValveDesign, optional (default: paper Table 3)
    phi_frac : float
        ``phi/phi0`` [-], in (0, 1).
    qs : float, optional
        Source flow [m^3/s] (default ``design.Qs_nom``).
    temperature : float
        Oil temperature [degC], in [-30, 120]; scales the fluid, never the sizing.
    PL : float, optional
        Load pressure the load orifices are sized for [Pa] (default ``design.PL_nom``).
    effects : Effects, optional
    A_o1, A_o2 : float, optional
        Fixed-orifice areas overriding the sized ones [m^2].
    """
    from flowdivider.design import ValveDesign

    d = design or ValveDesign()
    s = size_design(d)
    f = in_range("phi_frac", phi_frac, 0.0, 1.0, low_open=True, high_open=True)
    q = positive("qs", d.Qs_nom if qs is None else qs, "m^3/s")
    T = in_range("temperature", temperature, -30.0, 120.0, unit="degC")
    pl = positive("PL", d.PL_nom if PL is None else PL, "Pa")
    p = m.build_params(d, effects, sizing=s, A_o1=A_o1, A_o2=A_o2, temperature=T)
    u, y = loads_at_pressure(p, q, f, pl)
    st = steady_from_state(p, u, y)
    F = float(p[m.P_FS] + p[m.P_FSEAL]) if p[m.P_ON_FRIC] else 0.0
    edges = sorted((_band_edge(p, u, off, y) for off in (-F, F)),
                   key=lambda e: flow_error_percent(e, p))
    band = tuple(flow_error_percent(e, p) for e in edges)
    return SteadyOperatingPoint(
        steady=st, edges=(edges[0], edges[1]), error_percent=flow_error_percent(st, p),
        stick_band_percent=(band[0], band[1]), band_force=F, temperature=T,
        load_pressure=pl, A_L=(float(u[m.U_AL1]), float(u[m.U_AL2])),
        bridge=bridge_regime(d, p, y, u, s))


def _band_edge(p: np.ndarray, u: np.ndarray, off: float, y: np.ndarray) -> SteadyState:
    """The equilibrium whose spool holds the friction force ``off`` [N] (positive toward
    b2, as in :func:`equilibrium_residual`).

    Solved directly from the friction-free state ``y``; where that fails (a flat force
    curve: a small ``Q_s`` gives the bridges little stiffness) or leaves the stroke, by
    bracketing along the stroke: the spool held at ``x`` (:func:`static_equilibrium`
    with ``x_fixed``) feels the net force ``F(x) = F_hyd + F_flow + F_stop``, and the
    edge is the root of ``F(x) + off`` between the centre and the stop (Brent's method),
    inside the stop's contact if friction can hold the spool all the way there.
    """
    from scipy.optimize import brentq

    try:
        ye = static_equilibrium(p, u, friction_offset=off, guess=y)
        if abs(ye[m.S_X]) < p[m.P_XSTOP]:
            return steady_from_state(p, u, ye, off)
    except SolverError:
        pass
    state = [y]

    def gap(x: float) -> float:
        state[0] = static_equilibrium(p, u, guess=state[0], x_fixed=x)
        fl = m.outputs(state[0], p, u)
        return float(fl[m.O_FHYD] + fl[m.O_FFLOW] + fl[m.O_FSTOP]) + off

    x_end = math.copysign(float(p[m.P_XSTOP] + 20.0 * p[m.P_EPSSTOP]), off)
    if gap(y[m.S_X]) * off < 0.0 or gap(x_end) * off > 0.0:
        raise SolverError(f"no static equilibrium holding the friction force {off:+.3g} N "
                          "between the centre and the end stop (the design may be unstable)")
    state[0] = y
    x = brentq(gap, float(y[m.S_X]), x_end, xtol=1e-13, rtol=1e-13)
    ye = static_equilibrium(p, u, guess=state[0], x_fixed=x)
    ye[m.S_Z] = held_bristle(p, off)
    return steady_from_state(p, u, ye, off)
