"""Steady-state models: the paper's ideal model (Eqs. 1-6) and the full static solve.

Ideal model (paper Sec. 3).  With no flow forces or friction the spool settles where
``P_b1 = P_b2`` (Eq. 5); with the bridge taps of Eqs. 3-4 and the orifice law of
Eqs. 1-2 this gives the ratio of Eq. 6::

    Q_L1 / Q_L2 = (Cd1 A_o1)/(Cd2 A_o2) * sqrt(phi0/phi - 1)

independent of the load pressures.  ``phi_frac = phi / phi0``.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from flowdivider import model as m
from flowdivider.errors import ParameterError, SolverError
from flowdivider.jitable import jitable
from flowdivider.model import P_ALEAK as P_ALEAK_
from flowdivider.model import P_AO1 as P_AO1_
from flowdivider.model import P_AO2 as P_AO2_
from flowdivider.model import P_CD as P_CD_
from flowdivider.model import P_H0 as P_H0_
from flowdivider.model import P_NN as P_NN_
from flowdivider.model import P_RHO as P_RHO_
from flowdivider.model import P_RN as P_RN_
from flowdivider.model import P_XSTOP as P_XSTOP_
from flowdivider.physics import cylinder_friction, notch_area
from flowdivider.validate import finite, in_range, positive


def _check_phi_frac(phi_frac, *, open_ends: bool) -> np.ndarray:
    a = np.asarray(phi_frac, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"phi_frac = {phi_frac!r} must be finite")
    lo_bad = a <= 0.0 if open_ends else a < 0.0
    hi_bad = a >= 1.0 if open_ends else a > 1.0
    if np.any(lo_bad | hi_bad):
        bad = a[lo_bad | hi_bad].ravel()[0]
        rng = "(0, 1)" if open_ends else "[0, 1]"
        raise ParameterError(f"phi_frac = {bad:g} is outside the accepted range {rng}")
    return a


def ideal_flow_ratio(phi_frac, cda_ratio: float = 1.0):
    r"""Ideal steady-state flow ratio ``Q_L1/Q_L2`` of the variable-ratio divider (Eq. 6).

    .. math::
        \frac{Q_{L1}}{Q_{L2}} = \frac{C_{d1}A_{o1}}{C_{d2}A_{o2}}
        \sqrt{\frac{\phi_0}{\phi} - 1}

    Parameters
    ----------
    phi_frac : float or array
        Spool angle over the groove's angular length, ``phi/phi0`` [-], in [0, 1].
        At 0 the ratio is infinite (all flow to branch 1), at 1 it is zero.
    cda_ratio : float
        ``Cd1 A_o1 / (Cd2 A_o2)`` [-], > 0; 1 for identical fixed orifices.

    Returns
    -------
    ratio : float or array
        ``Q_L1/Q_L2`` [-] (``inf`` at ``phi_frac = 0``).
    """
    k = positive("cda_ratio", cda_ratio)
    if type(phi_frac) is float and 0.0 < phi_frac <= 1.0:  # one angle: the same roots
        return k * (math.sqrt(1.0 - phi_frac) / math.sqrt(phi_frac))  # without arrays
    f = _check_phi_frac(phi_frac, open_ends=False)
    with np.errstate(divide="ignore", over="ignore"):
        # k sqrt((1 - f)/f) written as a quotient of roots: no overflow for tiny f
        out = k * np.where(f > 0, np.sqrt(1.0 - f) / np.sqrt(np.where(f > 0, f, 1.0)),
                           np.inf)
    return float(out) if out.ndim == 0 else out


def ideal_phi_frac(flow_ratio: float, cda_ratio: float = 1.0) -> float:
    """Inverse of Eq. 6: the ``phi/phi0`` that gives the wanted ``Q_L1/Q_L2``.

    ``phi/phi0 = 1 / (1 + (R/K)^2)`` with ``R`` the flow ratio and ``K`` the ``CdA`` ratio.
    """
    r = positive("flow_ratio", flow_ratio)
    k = positive("cda_ratio", cda_ratio)
    return 1.0 / (1.0 + (r / k) ** 2)


def desired_flows(qs, phi_frac: float = 0.5, cda_ratio: float = 1.0,
                  flow_ratio: float | None = None):
    """Desired load flows ``(Q_L1d, Q_L2d)`` [m^3/s] used by Eqs. 8-14.

    ``Q_L1d = Q_s k/(1+k)``, ``Q_L2d = Q_s/(1+k)`` with ``k = Q_L1/Q_L2`` from Eq. 6 at
    ``phi_frac`` (or the given ``flow_ratio``).  ``qs`` may be an array (a source flow
    that varies in time).
    """
    if flow_ratio is not None:
        k = positive("flow_ratio", flow_ratio)
    else:
        f = float(in_range("phi_frac", phi_frac, 0.0, 1.0))
        k = ideal_flow_ratio(f, cda_ratio)
    q = np.asarray(qs, dtype=float)
    if math.isinf(k):
        q1, q2 = q, np.zeros_like(q)
    else:
        q1, q2 = q * k / (1.0 + k), q / (1.0 + k)
    if q.ndim == 0:
        return float(q1), float(q2)
    return q1, q2


@functools.lru_cache(maxsize=256)
def desired_shares(phi_frac: float, cda_ratio: float = 1.0) -> tuple[float, float]:
    """``(Q_L1d, Q_L2d) / Q_s`` [-] of :func:`desired_flows`, cached by key (the
    post-processing of every run asks for the same few)."""
    return desired_flows(1.0, phi_frac, cda_ratio)


def conventional_flow_ratio(cda_ratio: float = 1.0) -> float:
    """Ideal ratio of a conventional fixed-ratio divider (paper Fig. 1, Eqs. 1-2).

    With ``P_a1 = P_a2`` at equilibrium the ratio is that of ``Cd A`` of the fixed
    orifices.  It is Eq. 6 at ``phi/phi0 = 1/2`` (the bridges then tap equal fractions).
    """
    return float(ideal_flow_ratio(0.5, cda_ratio))


def ideal_branch_pressures(qs: float, phi_frac: float, cda1: float, cda2: float,
                           rho: float) -> tuple[float, float]:
    """Fixed-orifice pressure drops ``(P_s - P_a1, P_s - P_a2)`` [Pa] of the ideal model.

    From Eqs. 1-2 with the ideal flows: ``dp_i = rho/2 (Q_i/(Cd A_oi))^2``.
    """
    finite("qs", qs)
    q1, q2 = desired_flows(qs, phi_frac, cda1 / cda2)
    return 0.5 * rho * (q1 / cda1) ** 2, 0.5 * rho * (q2 / cda2) ** 2


# ======================================================================================
# Full static (non-ideal) steady state
# ======================================================================================

from dataclasses import dataclass  # noqa: E402


@dataclass(frozen=True)
class SteadyState:
    """An equilibrium of the dynamic model (spool at rest, every pressure constant).

    Attributes are SI.  ``y`` is the full model state (for starting a simulation),
    ``u`` the inputs it holds for, ``flows`` every algebraic output of the model by name.
    """

    x: float
    Ps: float
    Pa1: float
    Pa2: float
    PL1: float
    PL2: float
    Pb1: float
    Pb2: float
    QL1: float
    QL2: float
    Qs: float
    phi_frac: float
    flow_ratio: float
    ideal_ratio: float
    ess_percent: float
    pressure_loss: float
    friction_offset: float
    residual: float
    y: np.ndarray
    u: np.ndarray
    flows: dict

    def summary(self) -> dict:
        keys = ("x", "Ps", "Pa1", "Pa2", "PL1", "PL2", "Pb1", "Pb2", "QL1", "QL2", "Qs",
                "phi_frac", "flow_ratio", "ideal_ratio", "ess_percent", "pressure_loss")
        return {k: getattr(self, k) for k in keys}


@jitable
def _ideal_guess_core(p, u, z):
    """Fill ``z`` = (x, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2, yd1, yd2) from the ideal model
    (Eqs. 1-6) and the load laws: the ideal branch flows, their load and fixed-orifice
    drops (a cylinder's load pressure is its force balance at the speed ``Q/A_c``), and
    the spool position that balances the two branches' supply pressures (bisection on
    the notch areas).  Plain arithmetic, so numba can compile it for batches."""
    rho, cd = p[P_RHO_], p[P_CD_]
    qs, f = u[m.U_QS], min(max(u[m.U_PHI], 1e-6), 1 - 1e-6)
    if p[m.P_ON_BRIDGE] == 0.0:
        f = 0.5  # a conventional divider: the ratio of its fixed orifices
    k = p[P_AO1_] / p[P_AO2_] * math.sqrt(1.0 / f - 1.0)
    q1, q2 = qs * k / (1 + k), qs / (1 + k)
    yd1 = 0.0
    yd2 = 0.0
    if p[m.P_AC1] > 0.0:
        yd1 = q1 / p[m.P_AC1]
        PL1 = (u[m.U_F1] + cylinder_friction(yd1, p[m.P_BC1], p[m.P_FCC1], p[m.P_VCC])
               ) / p[m.P_AC1]
    else:
        PL1 = u[m.U_PC1] + 0.5 * rho * (q1 / (cd * u[m.U_AL1])) ** 2
    if p[m.P_AC2] > 0.0:
        yd2 = q2 / p[m.P_AC2]
        PL2 = (u[m.U_F2] + cylinder_friction(yd2, p[m.P_BC2], p[m.P_FCC2], p[m.P_VCC])
               ) / p[m.P_AC2]
    else:
        PL2 = u[m.U_PC2] + 0.5 * rho * (q2 / (cd * u[m.U_AL2])) ** 2
    dpo1 = 0.5 * rho * (q1 / (cd * p[P_AO1_])) ** 2
    dpo2 = 0.5 * rho * (q2 / (cd * p[P_AO2_])) ** 2
    h0, rn, nn, al = p[P_H0_], p[P_RN_], p[P_NN_], p[P_ALEAK_]
    lo, hi = -p[P_XSTOP_], p[P_XSTOP_]
    x = 0.0
    for it in range(26):
        # it = 0, 1: the ends of the stroke; then bisection (stroke / 2^24 ~ 0.1 nm)
        xt = lo if it == 0 else (hi if it == 1 else 0.5 * (lo + hi))
        a1 = notch_area(h0 + xt, rn, nn, al)
        a2 = notch_area(h0 - xt, rn, nn, al)
        g = (PL1 + dpo1 + 0.5 * rho * (q1 / (cd * a1)) ** 2
             - PL2 - dpo2 - 0.5 * rho * (q2 / (cd * a2)) ** 2)
        if it == 0:
            if g <= 0:
                x = lo
                break
        elif it == 1:
            if g >= 0:
                x = hi
                break
        elif g > 0:
            lo = xt
        else:
            hi = xt
        x = 0.5 * (lo + hi)
    a1 = notch_area(h0 + x, rn, nn, al)
    Ps = PL1 + dpo1 + 0.5 * rho * (q1 / (cd * a1)) ** 2
    z[0] = x
    z[1] = Ps
    z[2] = Ps - dpo1
    z[3] = Ps - dpo2
    z[4] = PL1
    z[5] = PL2
    z[6] = Ps - f * dpo1
    z[7] = Ps - f * dpo1
    z[8] = yd1
    z[9] = yd2


def _ideal_guess(p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Initial guess from the ideal model (Eqs. 1-6) and the orifice laws."""
    z = np.empty(N_Z)
    _ideal_guess_core(p, u, z)
    return z


# ---- the one equilibrium residual (Python static solve and compiled Newton)
#: the unknowns of an equilibrium: ``z = (x, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2, yd1,
#: yd2)``; the cylinders' speeds (a cylinder moves at constant speed in the steady
#: state of its circuit) are pinned to 0 when no cylinder is connected
N_Z = 10
#: number of pressures among the unknowns (``Ps .. Pb2``)
N_ZP = 7
#: scales of the unknowns (solved as ``z / Z_SCALE ~ 1``): 1 mm, 1 MPa, 0.1 m/s
X_SCALE = 1e-3
P_SCALE = 1e6
YD_SCALE = 0.1
Z_SCALE = np.array([X_SCALE] + [P_SCALE] * N_ZP + [YD_SCALE] * 2)
#: the spool force balance is scaled by ``A_e`` times this pressure [Pa]
F_SCALE_PRESSURE = 1e5
#: smallest flow scale of the continuity residuals [m^3/s] (guards ``Q_s = 0``)
Q_SCALE_MIN = 1e-6


@jitable
def equilibrium_state(zs, y):
    """Write the unknowns ``zs`` (scaled, see :data:`Z_SCALE`) into the state ``y``:
    ``x = zs_0 X_SCALE``, ``Ps .. Pb2 = zs_1..7 P_SCALE``; the bristle deflection ``z`` is
    set to 0 (a held friction force enters the balance as ``friction_offset``); the other
    entries stay."""
    y[m.S_X] = zs[0] * X_SCALE
    y[m.S_Z] = 0.0
    for i in range(N_ZP):
        y[m.S_PS + i] = zs[1 + i] * P_SCALE
    y[m.S_YD1] = zs[8] * YD_SCALE
    y[m.S_YD2] = zs[9] * YD_SCALE


@jitable
def equilibrium_residual(zs, p, u, friction_offset, y, dy, out, r):
    r"""Scaled residual of the static equilibrium (spool at rest, pressures constant).

    The one residual both static solvers use: :func:`static_equilibrium` (MINPACK,
    from Python) and the compiled Newton of
    :func:`flowdivider.simulation.fast.equilibrium_fast` (``jitable``).
    The state ``y`` is ``zs`` unscaled (``x = zs_0 X_SCALE``, the seven pressures
    ``zs_i P_SCALE``) with the rest of ``y`` as the caller set it (``v = 0`` and
    ``Pc1, Pc2`` at their commanded values); then, from :func:`flowdivider.model.model_eval`,

    .. math::
        r_0 = \frac{m \dot v + F_{off}}{A_e \cdot 10^5\,\mathrm{Pa}}, \qquad
        r_i = \frac{V_i}{\beta}\,\frac{\dot P_i}{Q_{ref}} \quad (i = 1..7)

    the spool force balance (Newton's law with ``v = 0``, plus a held friction force
    ``F_off``) and the seven continuity equations (each chamber's net inflow, docs/model.md),
    with ``V_i`` the chamber volumes (``V_b1 = V_b0 + A_e1 x``, ``V_b2 = V_b0 - A_e2 x``)
    and ``Q_ref = max(|Q_s|, 1e-6 m^3/s)``: the force imbalance over 0.1 MPa on the end
    area, each chamber's net inflow as a fraction of the source flow.

    Parameters
    ----------
    zs : (N_Z,) scaled unknowns [-]
    p, u : the model parameters (:func:`flowdivider.model.build_params`) and inputs (SI)
    friction_offset : float
        ``F_off`` [N], positive toward b2 (0 for the frictionless equilibrium).
    y, dy : (N_STATES,) work arrays; ``y`` is updated from ``zs``
    out : (N_OUTPUTS,) work array
    r : (N_Z,) output, the scaled residuals [-]
    """
    equilibrium_state(zs, y)
    m.model_eval_once(y, p, u, dy, out)
    q_scale = max(abs(u[m.U_QS]), Q_SCALE_MIN)
    f_scale = p[m.P_AE] * F_SCALE_PRESSURE
    beta = p[m.P_BETA]
    x = y[m.S_X]
    r[0] = (dy[m.S_V] * p[m.P_MASS] + friction_offset) / f_scale
    r[1] = dy[m.S_PS] * p[m.P_VSRC] / beta / q_scale
    r[2] = dy[m.S_PA1] * p[m.P_VA] / beta / q_scale
    r[3] = dy[m.S_PA2] * p[m.P_VA] / beta / q_scale
    r[4] = dy[m.S_PL1] * p[m.P_VL] / beta / q_scale
    r[5] = dy[m.S_PL2] * p[m.P_VL] / beta / q_scale
    r[6] = dy[m.S_PB1] * (p[m.P_VB0] + p[m.P_AE1] * x) / beta / q_scale
    r[7] = dy[m.S_PB2] * (p[m.P_VB0] - p[m.P_AE2] * x) / beta / q_scale
    # each cylinder's force balance over 0.1 MPa on its piston, or its speed pinned to 0
    ac1, ac2 = p[m.P_AC1], p[m.P_AC2]
    r[8] = dy[m.S_YD1] * p[m.P_MC1] / (ac1 * F_SCALE_PRESSURE) if ac1 > 0.0 else zs[8]
    r[9] = dy[m.S_YD2] * p[m.P_MC2] / (ac2 * F_SCALE_PRESSURE) if ac2 > 0.0 else zs[9]


def static_equilibrium(p: np.ndarray, u: np.ndarray, *, friction_offset: float = 0.0,
                       guess: np.ndarray | None = None, tol: float = 1e-9,
                       x_fixed: float | None = None) -> np.ndarray:
    """Solve the model's equilibrium for the state ``y`` (spool at rest), no integration.

    Unknowns ``x, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2`` (``v = 0``, load back-pressures at
    their commanded values); equations: the seven continuity equations with
    ``dP/dt = 0`` and the spool force balance with an added constant force
    ``friction_offset`` [N] (positive toward b2): a friction force that holds the
    spool away from the frictionless equilibrium, up to ``+-(F_s + shaft_ends F_seal)``
    (:func:`equilibrium_residual`).

    Solved with MINPACK's hybrid Powell method (``scipy.optimize.root``) on scaled
    variables from the ideal-model guess, falling back to Levenberg-Marquardt.
    ``x_fixed`` [m]: the spool held at that position (e.g. at a stop) instead of the
    force balance; only the seven continuity equations are solved.

    Raises
    ------
    SolverError
        If no equilibrium is found (residual above ``tol`` relative to the scales).
    """
    from scipy.optimize import root

    p = np.asarray(p, dtype=float)
    u = np.asarray(u, dtype=float)
    f_off = float(friction_offset)
    y = np.zeros(m.N_STATES)
    y[m.S_PC1], y[m.S_PC2] = u[m.U_PC1], u[m.U_PC2]
    dy = np.empty(m.N_STATES)
    out = np.empty(m.N_OUTPUTS)

    def resid(zs: np.ndarray) -> np.ndarray:
        r = np.empty(N_Z)
        equilibrium_residual(zs, p, u, f_off, y, dy, out, r)
        if x_fixed is not None:
            r[0] = zs[0] - x_fixed / X_SCALE
        return r

    def jac(zs: np.ndarray) -> np.ndarray:
        # forward differences with absolute steps: the unknowns are scaled to O(1), and
        # MINPACK's relative steps vanish for x = 0 (a centred spool given as guess)
        r0, J = resid(zs), np.empty((N_Z, N_Z))
        for j in range(N_Z):
            zj = zs.copy()
            zj[j] += _FD_STEP * max(1.0, abs(zs[j]))
            J[:, j] = (resid(zj) - r0) / (zj[j] - zs[j])
        return J

    z0 = (_ideal_guess(p, u) if guess is None else np.asarray(guess)[_Z_IDX]) / Z_SCALE
    best = None
    for method in ("hybr", "lm"):
        sol = root(resid, z0, method=method, jac=jac, options={"xtol": 1e-13}
                   if method == "hybr" else {"xtol": 1e-13, "ftol": 1e-14})
        err = float(np.max(np.abs(resid(sol.x))))
        if best is None or err < best[1]:
            best = (sol.x, err)
        if err < tol:
            break
    zs, err = best
    if not (err < max(tol, 1e-7)) or not np.all(np.isfinite(zs)):
        raise SolverError(
            f"no static equilibrium found (scaled residual {err:.3g}) for inputs "
            f"Qs = {u[m.U_QS]:g} m^3/s, phi_frac = {u[m.U_PHI]:g}; the spool may be "
            "against a stop with the flows unbalanced, or the design is not physical")
    equilibrium_state(zs, y)
    y[m.S_V] = 0.0
    y[m.S_Z] = held_bristle(p, f_off)
    return y.copy()


def held_bristle(p: np.ndarray, friction_offset: float) -> float:
    """Bristle deflection ``z`` [m] of a spool at rest holding ``friction_offset`` [N].

    At rest ``dz/dt = v = 0`` and the LuGre force is ``sigma0 z`` (docs/model.md 2.6);
    it balances the net force ``-F_off`` of :func:`equilibrium_residual`.
    """
    sig0 = p[m.P_SIG0]
    return -float(friction_offset) / sig0 if sig0 > 0.0 and p[m.P_ON_FRIC] else 0.0


_Z_IDX = [0, 2, 3, 4, 5, 6, 7, 8, 13, 15]
#: forward-difference step of the static solve's Jacobian, on the scaled unknowns [-]
_FD_STEP = 1e-7


def steady_from_state(p: np.ndarray, u: np.ndarray, y: np.ndarray,
                      friction_offset: float = 0.0, residual: float = 0.0) -> SteadyState:
    """Package an equilibrium state as a :class:`SteadyState`."""
    out = m.outputs(y, p, u)
    q1, q2 = out[m.O_QL1], out[m.O_QL2]
    f = float(u[m.U_PHI])
    k = p[m.P_AO1] / p[m.P_AO2]
    q1d, q2d = desired_flows(u[m.U_QS], f, k) if 0 < f < 1 else (np.nan, np.nan)
    ess = (abs(q1 - q1d) + abs(q2 - q2d)) / u[m.U_QS] * 100.0  # paper Eq. 8
    return SteadyState(
        x=float(y[m.S_X]), Ps=float(y[m.S_PS]), Pa1=float(y[m.S_PA1]), Pa2=float(y[m.S_PA2]),
        PL1=float(y[m.S_PL1]), PL2=float(y[m.S_PL2]), Pb1=float(y[m.S_PB1]),
        Pb2=float(y[m.S_PB2]), QL1=float(q1), QL2=float(q2), Qs=float(u[m.U_QS]),
        phi_frac=f, flow_ratio=float(q1 / q2) if q2 != 0 else math.inf,
        ideal_ratio=float(ideal_flow_ratio(f, k)), ess_percent=float(ess),
        pressure_loss=float(y[m.S_PS] - max(y[m.S_PL1], y[m.S_PL2])),
        friction_offset=float(friction_offset), residual=float(residual), y=y.copy(),
        u=np.array(u, dtype=float), flows=dict(zip(m.OUTPUT_NAMES, map(float, out), strict=True)),
    )


def solve_steady(design=None, *, phi_frac: float = 0.5, Qs: float | None = None,
                 A_L1: float | None = None, A_L2: float | None = None,
                 Pc1: float = 0.0, Pc2: float = 0.0, effects=None,
                 friction_offset: float = 0.0, A_o1: float | None = None,
                 A_o2: float | None = None) -> SteadyState:
    """Full static steady state of a design (orifices, bridges, leakage, flow forces).

    Defaults are the design's nominal point: ``Q_s = Qs_nom``, both load orifices
    sized for ``PL_nom`` (10 MPa).  ``effects=Effects.ideal()`` gives the ideal model,
    whose ratio is Eq. 6 up to the bridge bypass flow.

    Parameters
    ----------
    design : ValveDesign, optional (default: paper Table 3)
    phi_frac : float
        ``phi/phi0`` [-], in (0, 1).
    Qs : float, optional
        Source flow [m^3/s].
    A_L1, A_L2 : float, optional
        Load orifice areas [m^2].
    Pc1, Pc2 : float
        Load back-pressures [Pa] (pressure-setting loads).
    effects : Effects, optional
    friction_offset : float
        A friction force held by the stuck spool [N], in ``[-F_s, F_s]`` physically.
    A_o1, A_o2 : float, optional
        Fixed-orifice areas overriding the sized ones [m^2].
    """
    from flowdivider.design import ValveDesign
    from flowdivider.sizing import size_design

    d = design or ValveDesign()
    s = size_design(d)
    f = in_range("phi_frac", phi_frac, 0.0, 1.0, low_open=True, high_open=True)
    qs = positive("Qs", d.Qs_nom if Qs is None else Qs, "m^3/s")
    a1 = positive("A_L1", s.A_L if A_L1 is None else A_L1, "m^2")
    a2 = positive("A_L2", s.A_L if A_L2 is None else A_L2, "m^2")
    finite("friction_offset", friction_offset)
    p = m.build_params(d, effects, sizing=s, A_o1=A_o1, A_o2=A_o2)
    u = np.array([qs, f, a1, a2, finite("Pc1", Pc1), finite("Pc2", Pc2), 0.0, 0.0])
    y = static_equilibrium(p, u, friction_offset=friction_offset)
    return steady_from_state(p, u, y, friction_offset)
