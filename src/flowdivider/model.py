"""The dynamic model of the variable-ratio 2D flow divider, written once.

:func:`model_eval` is the whole right-hand side: unpack the state, the algebraic
relations (flows, forces), the derivatives.  It is a plain Python/numpy function
(the ``scipy`` reference backend calls it directly) that numba can also compile
(``register_jitable``; the ``fast`` backend), so both backends integrate the same
equations by construction.  Every equation is listed with its source in
``docs/model.md``; the layout and signs are those of the design reconstruction:

``b1 | pilot land 1 | a1 | metering land 1 | L1 | centre land | L2 |``
``metering land 2 | a2 | pilot land 2 | b2``

``x > 0`` moves the spool toward ``b2``: it opens variable orifice 1 and closes 2.

States (``S_*`` indices, SI): ``x`` [m], ``v`` [m/s], ``Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2``
[Pa], ``Pc1, Pc2`` [Pa], the back-pressure of each load (0 for a plain load
orifice to tank; the lagged setting of a pressure-setting load such as the test
rig's counterbalance valves), and ``z`` [m], the LuGre bristle deflection of the
spool's friction contact (Canudas de Wit et al. 1995): friction that holds a spool
still below breakaway.  Inputs (``U_*``): ``Qs`` [m^3/s], ``phi_frac`` [-],
``A_L1, A_L2`` [m^2] and the commanded load settings ``Pc1_cmd, Pc2_cmd`` [Pa].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba.extending import register_jitable

from flowdivider.design import ValveDesign
from flowdivider.fluid import DEFAULT_OIL, RATED_TEMPERATURE
from flowdivider.physics import (
    annular_leakage_conductance,
    flow_force,
    lugre_bristle_rate,
    lugre_force,
    notch_area,
    orifice_flow,
    resistive_flow,
    stop_force,
    stribeck_level,
)
from flowdivider.sizing import Sizing, size_design

# ---------------------------------------------------------------- state layout
STATE_NAMES = ("x", "v", "Ps", "Pa1", "Pa2", "PL1", "PL2", "Pb1", "Pb2", "Pc1", "Pc2", "z")
S_X, S_V, S_PS, S_PA1, S_PA2, S_PL1, S_PL2, S_PB1, S_PB2, S_PC1, S_PC2, S_Z = range(12)
N_STATES = 12
#: typical magnitude of each state, for tolerances and scaling [m, m/s, Pa ..., m]
STATE_SCALE = np.array([1e-3, 1e-2] + [1e6] * 9 + [1e-6])

#: structural nonzeros of d(dy/dt)/dy (row: derivative, column: state), read off the
#: equations of :func:`model_eval` (docs/model.md Sec. 5): the spool's acceleration sees
#: every pressure but Ps and the load lags; each chamber its own neighbours; z only v and
#: itself.  A superset of the entries any state or parameter can make nonzero (tested in
#: tests/test_fast_core.py); the compiled integrator groups independent columns with it.
JAC_PATTERN = np.zeros((12, 12), dtype=bool)
for _row, _cols in (
    (0, (1,)),                                  # dx/dt = v
    (1, (0, 1, 3, 4, 5, 6, 7, 8, 11)),          # m dv/dt: forces of x, v, Pa, PL, Pb, z
    (2, (2, 3, 4, 7, 8)),                       # Ps: fixed orifices, bridge supply sides
    (3, (0, 2, 3, 5, 7)),                       # Pa1: Q_o1, Q_ba1, Q_lk, Q_v1(x)
    (4, (0, 2, 4, 6, 8)),                       # Pa2
    (5, (0, 3, 5, 6, 9)),                       # PL1: Q_v1(x), Q_L1(Pc1), Q_lk12
    (6, (0, 4, 5, 6, 10)),                      # PL2
    (7, (0, 1, 2, 3, 7)),                       # Pb1: V_b1(x), A_e1 v, bridge 1
    (8, (0, 1, 2, 4, 8)),                       # Pb2
    (9, (9,)), (10, (10,)),                     # load lags
    (11, (1, 11)),                              # LuGre bristle
):
    JAC_PATTERN[_row, list(_cols)] = True
del _row, _cols

# ---------------------------------------------------------------- input layout
INPUT_NAMES = ("Qs", "phi_frac", "A_L1", "A_L2", "Pc1_cmd", "Pc2_cmd")
U_QS, U_PHI, U_AL1, U_AL2, U_PC1, U_PC2 = range(6)
N_INPUTS = 6

# ---------------------------------------------------------------- algebraic outputs
OUTPUT_NAMES = (
    "Q_o1", "Q_o2", "Q_v1", "Q_v2", "QL1", "QL2", "Q_sb1", "Q_ba1", "Q_sb2", "Q_ba2",
    "Q_lk_b1", "Q_lk_b2", "Q_lk_a1", "Q_lk_a2", "Q_lk_12", "A_v1", "A_v2",
    "F_hyd", "F_flow", "F_fric", "F_visc", "F_stop",
)
(O_QO1, O_QO2, O_QV1, O_QV2, O_QL1, O_QL2, O_QSB1, O_QBA1, O_QSB2, O_QBA2, O_QLKB1,
 O_QLKB2, O_QLKA1, O_QLKA2, O_QLK12, O_AV1, O_AV2, O_FHYD, O_FFLOW, O_FFRIC, O_FVISC,
 O_FSTOP) = range(22)
N_OUTPUTS = 22

# ---------------------------------------------------------------- parameter vector
PARAM_NAMES = (
    "rho", "beta", "Cd", "Cv", "jet_angle", "p_cr", "A_o1", "A_o2", "R_n", "n_notch", "h0",
    "A_leak", "R_g", "R_min", "R_pilot", "G_lk_pilot", "G_lk_rim", "G_lk_centre", "A_e",
    "mass", "B_visc", "F_c", "F_s", "v_s", "v_eps", "x_stop", "k_stop", "c_stop",
    "eps_stop", "V_s", "V_a", "V_L", "V_b0", "tau_load",
    "on_flow_forces", "on_friction", "on_leakage", "on_damping", "on_stops",
    "sigma0", "sigma1", "F_seal_total", "A_e1", "A_e2", "k_groove",
)
(P_RHO, P_BETA, P_CD, P_CV, P_JET, P_PCR, P_AO1, P_AO2, P_RN, P_NN, P_H0, P_ALEAK, P_RG,
 P_RMIN, P_RPIL, P_GLKP, P_GLKR, P_GLKC, P_AE, P_MASS, P_BV, P_FC, P_FS, P_VS, P_VEPS,
 P_XSTOP, P_KSTOP, P_CSTOP, P_EPSSTOP, P_VSRC, P_VA, P_VL, P_VB0, P_TAU, P_ON_FLOW,
 P_ON_FRIC, P_ON_LEAK, P_ON_DAMP, P_ON_STOPS, P_SIG0, P_SIG1, P_FSEAL, P_AE1, P_AE2,
 P_KG) = range(45)
N_PARAMS = 45

#: smoothing width of the end stops [m] (assumed; far below the stroke)
EPS_STOP = 1e-6
#: smallest chamber volume allowed when the spool moves [m^3] (numerical guard)
V_MIN = 1e-9


@dataclass(frozen=True)
class Effects:
    """Which non-ideal effects the model includes (each can be switched off by name).

    ``Effects.ideal()`` switches off flow forces, friction, leakage and the bridge
    grooves' entrance losses at once: the paper's ideal model (Sec. 3: a linear
    pressure distribution along the groove "if there are no leakage or entrance
    effects"), whose steady state is Eq. 6 up to the bridge bypass.  Viscous damping
    and end stops stay on so that the ideal spool still settles.
    """

    flow_forces: bool = True
    friction: bool = True
    leakage: bool = True
    damping: bool = True
    stops: bool = True
    entrance_losses: bool = True

    @classmethod
    def ideal(cls) -> Effects:
        return cls(flow_forces=False, friction=False, leakage=False, entrance_losses=False)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    def without(self, *names: str) -> Effects:
        """A copy with the named effects switched off."""
        from dataclasses import replace

        from flowdivider.errors import ParameterError

        for n in names:
            if n not in self.names():
                raise ParameterError(
                    f"unknown effect {n!r}; known: {', '.join(self.names())}")
        return replace(self, **{n: False for n in names})


def build_params(
    design: ValveDesign,
    effects: Effects | None = None,
    *,
    sizing: Sizing | None = None,
    A_o1: float | None = None,
    A_o2: float | None = None,
    tau_load: float = 1e-3,
    temperature: float = RATED_TEMPERATURE,
) -> np.ndarray:
    """The model's parameter vector (``P_*`` indices) for a design.

    Parameters
    ----------
    design : ValveDesign
    effects : Effects, optional
        Default: every effect on.
    sizing : Sizing, optional
        Precomputed :func:`size_design` result.
    A_o1, A_o2 : float, optional
        Fixed-orifice areas [m^2] overriding the sized ones (the test rig's adjustable
        external orifices; manufacturing mismatch studies).
    tau_load : float
        Time constant of the pressure-setting loads' response [s].
    temperature : float
        Oil temperature of the run [degC].  The design states its fluid at the rated
        40 degC and is sized there (:func:`size_design`); the run's temperature scales
        density, viscosity and bulk modulus (:meth:`HydraulicOil.factors`) and with
        them every viscous conductance (grooves, clearances, film shear), never the
        geometry.
    """
    d = design
    e = effects or Effects()
    s = sizing or size_design(d)
    f_rho, f_mu, f_beta = DEFAULT_OIL.factors(temperature)
    rho = d.rho * f_rho
    mu = d.mu * f_mu
    p = np.empty(N_PARAMS)
    p[P_RHO] = rho
    p[P_BETA] = d.beta * f_beta
    p[P_CD] = d.Cd
    p[P_CV] = d.Cv
    p[P_JET] = d.jet_angle
    p[P_PCR] = d.p_cr
    p[P_AO1] = s.A_o if A_o1 is None else A_o1
    p[P_AO2] = s.A_o if A_o2 is None else A_o2
    p[P_RN] = s.R_n
    p[P_NN] = d.n_notch
    p[P_H0] = s.h0
    p[P_ALEAK] = d.A_leak
    p[P_RG] = s.R_g * f_mu  # laminar: R ~ mu (geometry sized at 40 degC)
    p[P_RMIN] = d.R_min_frac * p[P_RG]
    p[P_RPIL] = d.R_pilot * f_mu
    p[P_GLKP] = annular_leakage_conductance(d.r, d.delta, d.L_pilot, mu, d.ecc)
    p[P_GLKR] = annular_leakage_conductance(d.r, d.delta, d.trim, mu, d.ecc)
    p[P_GLKC] = annular_leakage_conductance(d.r, d.delta, d.L_centre, mu, d.ecc)
    p[P_AE] = s.A_e
    p[P_MASS] = d.mass
    p[P_BV] = s.B_visc * f_mu
    p[P_FC] = d.F_c
    p[P_FS] = d.F_s
    p[P_VS] = d.v_s
    p[P_VEPS] = d.v_eps
    p[P_XSTOP] = d.x_stop
    p[P_KSTOP] = d.k_stop
    p[P_CSTOP] = d.c_stop
    p[P_EPSSTOP] = EPS_STOP
    p[P_VSRC] = d.V_s
    p[P_VA] = d.V_a
    p[P_VL] = d.V_L
    p[P_VB0] = d.V_b0
    p[P_TAU] = tau_load
    p[P_ON_FLOW] = float(e.flow_forces)
    p[P_ON_FRIC] = float(e.friction)
    p[P_ON_LEAK] = float(e.leakage)
    p[P_ON_DAMP] = float(e.damping)
    p[P_ON_STOPS] = float(e.stops)
    p[P_SIG0] = d.sigma0
    p[P_SIG1] = d.sigma1
    p[P_FSEAL] = d.F_seal * d.shaft_ends
    a_sh = math.pi * d.d_shaft**2 / 4.0
    p[P_AE1] = s.A_e - (a_sh if d.shaft_ends >= 1.0 else 0.0)
    p[P_AE2] = s.A_e - (a_sh if d.shaft_ends >= 2.0 else 0.0)
    a_g = d.b * d.h_g
    p[P_KG] = d.K_groove * rho / (2.0 * a_g * a_g) if e.entrance_losses else 0.0
    return p


@register_jitable
def model_eval(y, p, u, dy, out):
    """Evaluate the model: fill ``dy`` (d state/dt) and ``out`` (algebraic outputs).

    Parameters
    ----------
    y : (N_STATES,) state, p : (N_PARAMS,) parameters, u : (N_INPUTS,) inputs
    dy : (N_STATES,) output array for the derivatives
    out : (N_OUTPUTS,) output array for flows [m^3/s], areas [m^2] and forces [N]
    """
    # ---- unpack state
    x = y[S_X]
    v = y[S_V]
    Ps = y[S_PS]
    Pa1 = y[S_PA1]
    Pa2 = y[S_PA2]
    PL1 = y[S_PL1]
    PL2 = y[S_PL2]
    Pb1 = y[S_PB1]
    Pb2 = y[S_PB2]
    Pc1 = y[S_PC1]
    Pc2 = y[S_PC2]
    rho = p[P_RHO]
    cd = p[P_CD]
    pcr = p[P_PCR]

    # ---- fixed orifices (paper Eqs. 1-2, regularised)
    Qo1 = orifice_flow(cd * p[P_AO1], Ps - Pa1, rho, pcr)
    Qo2 = orifice_flow(cd * p[P_AO2], Ps - Pa2, rho, pcr)

    # ---- variable (metering) orifices: n semicircular notches, opening h0 +- x
    Av1 = notch_area(p[P_H0] + x, p[P_RN], p[P_NN], p[P_ALEAK])
    Av2 = notch_area(p[P_H0] - x, p[P_RN], p[P_NN], p[P_ALEAK])
    Qv1 = orifice_flow(cd * Av1, Pa1 - PL1, rho, pcr)
    Qv2 = orifice_flow(cd * Av2, Pa2 - PL2, rho, pcr)

    # ---- loads: orifice A_L to the load's back-pressure Pc (0 = tank)
    QL1 = orifice_flow(cd * u[U_AL1], PL1 - Pc1, rho, pcr)
    QL2 = orifice_flow(cd * u[U_AL2], PL2 - Pc2, rho, pcr)

    # ---- hydraulic bridges (laminar grooves; tap at f = phi/phi0), paper Eqs. 3-4
    f = min(max(u[U_PHI], 0.0), 1.0)
    Rg = p[P_RG]
    Rmin = p[P_RMIN]
    Rpil = p[P_RPIL]
    # entrance loss where the groove is fed from P_s (Idelchik; resistive_flow)
    kg = p[P_KG]
    Qsb1 = resistive_flow(Ps - Pb1, f * Rg + Rmin + Rpil, kg)
    Qba1 = (Pb1 - Pa1) / ((1.0 - f) * Rg + Rmin)
    Qsb2 = resistive_flow(Ps - Pb2, (1.0 - f) * Rg + Rmin + Rpil, kg)
    Qba2 = (Pb2 - Pa2) / (f * Rg + Rmin)

    # ---- clearance leakage (Merritt Eq. 4-11), b->a, a->L, L1->L2
    lk = p[P_ON_LEAK]
    Qlkb1 = lk * p[P_GLKP] * (Pb1 - Pa1)
    Qlkb2 = lk * p[P_GLKP] * (Pb2 - Pa2)
    Qlka1 = lk * p[P_GLKR] * (Pa1 - PL1)
    Qlka2 = lk * p[P_GLKR] * (Pa2 - PL2)
    Qlk12 = lk * p[P_GLKC] * (PL1 - PL2)

    # ---- forces on the spool (positive toward b2); a shaft through an end cap takes
    # its area off that end (A_e1, A_e2; atmosphere on the shaft, 0 gauge)
    Ae1 = p[P_AE1]
    Ae2 = p[P_AE2]
    Fhyd = Ae1 * Pb1 - Ae2 * Pb2
    Fflow = p[P_ON_FLOW] * (
        flow_force(cd, p[P_CV], p[P_JET], Av2, Pa2 - PL2)
        - flow_force(cd, p[P_CV], p[P_JET], Av1, Pa1 - PL1)
    )
    # LuGre friction (Canudas de Wit et al. 1995): bristle state z, Stribeck level g
    # of the lands plus the shaft's seal glands
    fseal = p[P_FSEAL]
    g = stribeck_level(v, p[P_FC] + fseal, p[P_FS] + fseal, p[P_VS])
    zb = y[S_Z]
    if g > 0.0:
        dz = lugre_bristle_rate(v, zb, g, p[P_SIG0], p[P_VEPS])
        Ffric = p[P_ON_FRIC] * lugre_force(zb, dz, p[P_SIG0], p[P_SIG1])
    else:  # no friction at all: LuGre's limit g -> 0 is zero force
        dz = 0.0
        Ffric = 0.0
    Fvisc = p[P_ON_DAMP] * p[P_BV] * v
    Fstop = p[P_ON_STOPS] * stop_force(x, v, p[P_XSTOP], p[P_KSTOP], p[P_CSTOP], p[P_EPSSTOP])

    # ---- derivatives: spool motion (Newton) and continuity (dP/dt = beta/V sum Q)
    beta = p[P_BETA]
    Vb1 = max(p[P_VB0] + Ae1 * x, 1e-9)
    Vb2 = max(p[P_VB0] - Ae2 * x, 1e-9)
    dy[S_X] = v
    dy[S_V] = (Fhyd + Fflow - Ffric - Fvisc + Fstop) / p[P_MASS]
    dy[S_PS] = beta / p[P_VSRC] * (u[U_QS] - Qo1 - Qo2 - Qsb1 - Qsb2)
    dy[S_PA1] = beta / p[P_VA] * (Qo1 + Qba1 + Qlkb1 - Qv1 - Qlka1)
    dy[S_PA2] = beta / p[P_VA] * (Qo2 + Qba2 + Qlkb2 - Qv2 - Qlka2)
    dy[S_PL1] = beta / p[P_VL] * (Qv1 + Qlka1 - QL1 - Qlk12)
    dy[S_PL2] = beta / p[P_VL] * (Qv2 + Qlka2 - QL2 + Qlk12)
    dy[S_PB1] = beta / Vb1 * (Qsb1 - Qba1 - Qlkb1 - Ae1 * v)
    dy[S_PB2] = beta / Vb2 * (Qsb2 - Qba2 - Qlkb2 + Ae2 * v)
    dy[S_PC1] = (u[U_PC1] - Pc1) / p[P_TAU]
    dy[S_PC2] = (u[U_PC2] - Pc2) / p[P_TAU]
    dy[S_Z] = p[P_ON_FRIC] * dz

    # ---- algebraic outputs
    out[O_QO1] = Qo1
    out[O_QO2] = Qo2
    out[O_QV1] = Qv1
    out[O_QV2] = Qv2
    out[O_QL1] = QL1
    out[O_QL2] = QL2
    out[O_QSB1] = Qsb1
    out[O_QBA1] = Qba1
    out[O_QSB2] = Qsb2
    out[O_QBA2] = Qba2
    out[O_QLKB1] = Qlkb1
    out[O_QLKB2] = Qlkb2
    out[O_QLKA1] = Qlka1
    out[O_QLKA2] = Qlka2
    out[O_QLK12] = Qlk12
    out[O_AV1] = Av1
    out[O_AV2] = Av2
    out[O_FHYD] = Fhyd
    out[O_FFLOW] = Fflow
    out[O_FFRIC] = Ffric
    out[O_FVISC] = Fvisc
    out[O_FSTOP] = Fstop


def check_params(p) -> np.ndarray:
    """``p`` as a float array whose last axis holds the :data:`N_PARAMS` model parameters.

    Raises :class:`~flowdivider.errors.ParameterError` for another length or a
    non-finite entry (one parameter vector or a stack of them).
    """
    from flowdivider.errors import ParameterError

    p = np.asarray(p, dtype=float)
    if p.shape[-1] != N_PARAMS:
        raise ParameterError(f"p must have {N_PARAMS} parameters (model.build_params), "
                             f"got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ParameterError("p: every model parameter must be finite")
    return p


def rhs(y: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """d state/dt for one state (convenience wrapper of :func:`model_eval`)."""
    dy = np.empty(N_STATES)
    model_eval(y, p, u, dy, np.empty(N_OUTPUTS))
    return dy


def outputs(y: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Algebraic outputs (flows, areas, forces) for one state."""
    out = np.empty(N_OUTPUTS)
    model_eval(y, p, u, np.empty(N_STATES), out)
    return out


def outputs_series(Y: np.ndarray, p: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Outputs for a series of states ``Y`` (n, N_STATES) and inputs ``U`` (n, N_INPUTS)."""
    n = Y.shape[0]
    out = np.empty((n, N_OUTPUTS))
    dy = np.empty(N_STATES)
    for i in range(n):
        model_eval(Y[i], p, U[i], dy, out[i])
    return out


def state_vector(**values: float) -> np.ndarray:
    """A state vector from named values (missing states are 0)."""
    y = np.zeros(N_STATES)
    for k, v in values.items():
        y[STATE_NAMES.index(k)] = v
    return y


def ideal_bypass_fraction(p: np.ndarray, dp: float, q_branch: float) -> float:
    """Bridge bypass flow over branch flow for a fixed-orifice drop ``dp`` [-]."""
    R = p[P_RG] + 2.0 * p[P_RMIN] + p[P_RPIL]
    return dp / R / q_branch if q_branch > 0 else math.inf
