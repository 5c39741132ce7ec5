"""The dynamic model of the variable-ratio 2D flow divider, written once.

:func:`model_eval` is the whole right-hand side: unpack the state, the algebraic
relations (flows, forces), the derivatives.  It is a plain Python/numpy function
(the ``scipy`` reference backend calls it directly) that numba can also compile
(``jitable``; the ``fast`` backend), so both backends integrate the same
equations by construction.  Every equation is listed with its source in
``docs/model.md``; the layout and signs are those of the design reconstruction:

``b1 | pilot land 1 | a1 | metering land 1 | L1 | centre land | L2 |``
``metering land 2 | a2 | pilot land 2 | b2``

``x > 0`` moves the spool toward ``b2``: it opens variable orifice 1 and closes 2.

States (``S_*`` indices, SI): ``x`` [m], ``v`` [m/s], ``Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2``
[Pa], ``Pc1, Pc2`` [Pa], the back-pressure of each load (0 for a plain load
orifice to tank; the lagged setting of a pressure-setting load such as the test
rig's counterbalance valves), ``z`` [m], the LuGre bristle deflection of the
spool's friction contact (Canudas de Wit et al. 1995): friction that holds a spool
still below breakaway, and the two load cylinders' piston travel and speed
``y1, yd1, y2, yd2`` [m, m/s] (zero and inert unless a cylinder is connected:
``A_c1, A_c2 > 0``, :func:`set_cylinders`).  Inputs (``U_*``): ``Qs`` [m^3/s],
``phi_frac`` [-], ``A_L1, A_L2`` [m^2], the commanded load settings ``Pc1_cmd,
Pc2_cmd`` [Pa] and the cylinders' external (load) forces ``F1, F2`` [N].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba.core import types as nbtypes

from flowdivider.design import ValveDesign
from flowdivider.fluid import DEFAULT_OIL, RATED_TEMPERATURE
from flowdivider.jitable import compiled_once, jitable
from flowdivider.physics import (
    annular_leakage_conductance,
    cylinder_friction,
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
#: the states whose derivative can depend on themselves alone (the load lags; the
#: cylinders when none is connected) come last, so that the integrator factorises only
#: the leading block of its iteration matrix when they do (rosenbrock.iteration_matrix)
STATE_NAMES = ("x", "v", "Ps", "Pa1", "Pa2", "PL1", "PL2", "Pb1", "Pb2", "z", "Pc1", "Pc2",
               "y1", "yd1", "y2", "yd2")
(S_X, S_V, S_PS, S_PA1, S_PA2, S_PL1, S_PL2, S_PB1, S_PB2, S_Z, S_PC1, S_PC2,
 S_Y1, S_YD1, S_Y2, S_YD2) = range(16)
N_STATES = 16
#: typical magnitude of each state, for tolerances and scaling [m, m/s, Pa ..., m of
#: bristle, Pa of the load lags, then m, m/s for the cylinders]
STATE_SCALE = np.array([1e-3, 1e-2] + [1e6] * 7 + [1e-6] + [1e6, 1e6] + [0.1] * 4)

#: structural nonzeros of d(dy/dt)/dy (row: derivative, column: state), read off the
#: equations of :func:`model_eval` (docs/model.md Sec. 5): the spool's acceleration sees
#: every pressure but Ps and the load lags; each chamber its own neighbours; z only v and
#: itself.  A superset of the entries any state or parameter can make nonzero (tested in
#: tests/test_fast_core.py); the analytic Jacobian (model_jacobian.py) writes nothing
#: outside it (tested), and an integrator built with ``sparsity=`` groups columns with it.
JAC_PATTERN = np.zeros((16, 16), dtype=bool)
for _row, _cols in (
    (S_X, (S_V,)),                                        # dx/dt = v
    (S_V, (S_X, S_V, S_PA1, S_PA2, S_PL1, S_PL2, S_PB1, S_PB2, S_Z)),  # forces
    (S_PS, (S_PS, S_PA1, S_PA2, S_PB1, S_PB2)),           # fixed orifices, bridges
    (S_PA1, (S_X, S_PS, S_PA1, S_PL1, S_PB1)),            # Q_o1, Q_ba1, Q_lk, Q_v1(x)
    (S_PA2, (S_X, S_PS, S_PA2, S_PL2, S_PB2)),
    (S_PL1, (S_X, S_PA1, S_PL1, S_PL2, S_PC1, S_Y1, S_YD1)),  # Q_v1, Q_L1, Q_lk12, V(y1)
    (S_PL2, (S_X, S_PA2, S_PL1, S_PL2, S_PC2, S_Y2, S_YD2)),
    (S_PB1, (S_X, S_V, S_PS, S_PA1, S_PB1)),              # V_b1(x), A_e1 v, bridge 1
    (S_PB2, (S_X, S_V, S_PS, S_PA2, S_PB2)),
    (S_Z, (S_V, S_Z)),                                    # LuGre bristle
    (S_PC1, (S_PC1,)), (S_PC2, (S_PC2,)),                 # load lags
    (S_Y1, (S_YD1,)), (S_Y2, (S_YD2,)),                   # dy/dt = yd
    (S_YD1, (S_PL1, S_Y1, S_YD1)), (S_YD2, (S_PL2, S_Y2, S_YD2)),  # pistons
):
    JAC_PATTERN[_row, list(_cols)] = True
del _row, _cols

# ---------------------------------------------------------------- input layout
INPUT_NAMES = ("Qs", "phi_frac", "A_L1", "A_L2", "Pc1_cmd", "Pc2_cmd", "F1", "F2")
U_QS, U_PHI, U_AL1, U_AL2, U_PC1, U_PC2, U_F1, U_F2 = range(8)
N_INPUTS = 8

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
    "df2", "G_lk_pilot2", "G_lk_rim2", "on_bridge",
    "A_c1", "A_c2", "m_c1", "m_c2", "B_c1", "B_c2", "F_cc1", "F_cc2", "v_cc",
    "stroke", "y_c0", "k_cstop", "c_cstop",
)
(P_RHO, P_BETA, P_CD, P_CV, P_JET, P_PCR, P_AO1, P_AO2, P_RN, P_NN, P_H0, P_ALEAK, P_RG,
 P_RMIN, P_RPIL, P_GLKP, P_GLKR, P_GLKC, P_AE, P_MASS, P_BV, P_FC, P_FS, P_VS, P_VEPS,
 P_XSTOP, P_KSTOP, P_CSTOP, P_EPSSTOP, P_VSRC, P_VA, P_VL, P_VB0, P_TAU, P_ON_FLOW,
 P_ON_FRIC, P_ON_LEAK, P_ON_DAMP, P_ON_STOPS, P_SIG0, P_SIG1, P_FSEAL, P_AE1, P_AE2,
 P_KG, P_DF2, P_GLKP2, P_GLKR2, P_ON_BRIDGE, P_AC1, P_AC2, P_MC1, P_MC2, P_BC1, P_BC2,
 P_FCC1, P_FCC2, P_VCC, P_STROKE, P_YC0, P_KCS, P_CCS) = range(62)
N_PARAMS = 62

#: smoothing width of the end stops [m] (assumed; far below the stroke)
EPS_STOP = 1e-6
#: smallest chamber volume allowed when the spool moves [m^3] (numerical guard)
V_MIN = 1e-9
#: velocity scale of a cylinder's regularised Coulomb friction ``F_c tanh(yd / v_cc)``
#: [m/s] (numerical; a cylinder of this model moves at 0.1-1 m/s, far above it)
V_CC = 1e-3
#: cylinder end-stop stiffness [N/m] and damping [N s/m] (assumed: a stiff penalty
#: contact, as the spool's stops) and smoothing width [m]
K_CSTOP = 1e9
C_CSTOP = 1e5
EPS_CSTOP = 1e-5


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
    # the valve's own fixed orifices carry the manufacturing mismatch dA_o; external
    # orifices given as A_o1, A_o2 (the rig's) are taken as set
    p[P_AO1] = s.A_o * (1.0 + 0.5 * d.dA_o) if A_o1 is None else A_o1
    p[P_AO2] = s.A_o * (1.0 - 0.5 * d.dA_o) if A_o2 is None else A_o2
    p[P_RN] = s.R_n
    p[P_NN] = d.n_notch
    p[P_H0] = s.h0
    p[P_ALEAK] = d.A_leak
    p[P_RG] = s.R_g * f_mu  # laminar: R ~ mu (geometry sized at 40 degC)
    p[P_RMIN] = d.R_min_frac * p[P_RG]
    p[P_RPIL] = d.R_pilot * f_mu
    # clearances of the side-1 and side-2 lands (delta + ddelta_i; the centre land sees
    # their mean), Merritt 1967 Eq. 4-11
    dl1, dl2 = d.delta + d.ddelta_1, d.delta + d.ddelta_2
    p[P_GLKP] = annular_leakage_conductance(d.r, dl1, d.L_pilot, mu, d.ecc)
    p[P_GLKR] = annular_leakage_conductance(d.r, dl1, d.trim, mu, d.ecc)
    p[P_GLKP2] = annular_leakage_conductance(d.r, dl2, d.L_pilot, mu, d.ecc)
    p[P_GLKR2] = annular_leakage_conductance(d.r, dl2, d.trim, mu, d.ecc)
    p[P_GLKC] = annular_leakage_conductance(d.r, 0.5 * (dl1 + dl2), d.L_centre, mu, d.ecc)
    p[P_AE] = s.A_e
    p[P_MASS] = d.mass
    # film shear ~ 1/clearance: half the lands on each side (Newton's law of viscosity)
    p[P_BV] = s.B_visc * f_mu * 0.5 * (d.delta / dl1 + d.delta / dl2)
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
    p[P_DF2] = d.dphi_2 / d.phi0  # bridge 2's tap moved by its channel's angular offset
    p[P_ON_BRIDGE] = 1.0
    # no cylinders: A_c = 0 makes the four cylinder states inert (set_cylinders)
    p[P_AC1] = p[P_AC2] = 0.0
    p[P_MC1] = p[P_MC2] = 1.0
    p[P_BC1] = p[P_BC2] = p[P_FCC1] = p[P_FCC2] = 0.0
    p[P_VCC] = V_CC
    p[P_STROKE] = 1.0
    p[P_YC0] = 0.0
    p[P_KCS] = K_CSTOP
    p[P_CCS] = C_CSTOP
    return p


def conventional(p: np.ndarray) -> np.ndarray:
    """The parameters of a conventional fixed-ratio divider (paper Fig. 1) with the same
    orifices, spool and chambers: the bridges are cut from ``P_s`` (``Q_sb = 0``), so
    each spool end sees its ``P_a`` through the groove's ``(1 - f) R_g + R_min`` (a
    damping orifice) and the ratio is that of the fixed orifices, whatever ``phi_frac``
    (paper Sec. 2: "the pressures downstream of the fixed orifices, P_a1 and P_a2, act
    on the spool ends")."""
    q = np.array(p, dtype=float)
    q[P_ON_BRIDGE] = 0.0
    return q


def set_cylinders(p: np.ndarray, A_c: tuple[float, float], mass: tuple[float, float],
                  B: tuple[float, float], F_c: tuple[float, float], stroke: float,
                  y0: float) -> np.ndarray:
    r"""Parameters with a load cylinder on each outlet (a copy of ``p``).

    Each outlet line (volume ``V_L``) feeds the cap side of a cylinder of piston area
    ``A_c`` [m^2]; the rod side drains to tank (0 gauge; its return line is neglected).
    The load flow is the swept flow ``Q_L = A_c \dot y`` (plus any load orifice
    ``A_L``, normally 0 with a cylinder), the line's volume grows with the travel
    ``V_L + A_c y``, and the piston obeys Newton's law (docs/model.md Sec. 5.1)

    .. math::
        m_c \ddot y = A_c P_L - F(t) - B \dot y - F_c \tanh(\dot y / v_{cc}) + F_{stop}

    with end stops at ``y = -y0`` (the cap end) and ``y = stroke - y0`` [m]: ``y`` is
    the travel from the start position, ``y0`` from the cap end.

    Parameters
    ----------
    A_c : (2,) piston (cap-side) areas [m^2], > 0
    mass : (2,) moving masses of piston, rod and load [kg], > 0
    B : (2,) viscous friction coefficients [N s/m], >= 0
    F_c : (2,) Coulomb (seal) friction [N], >= 0
    stroke : float
        Stroke of both cylinders [m].
    y0 : float
        Start position from the cap-end stop [m], in [0, stroke).
    """
    from flowdivider.validate import in_range, positive

    q = np.array(p, dtype=float)
    for i, (a, mc, b, fc) in enumerate(zip(A_c, mass, B, F_c, strict=True)):
        positive(f"A_c{i + 1}", a, "m^2")
        positive(f"m_c{i + 1}", mc, "kg")
        in_range(f"B_c{i + 1}", b, 0.0, 1e9, low_open=False, unit="N s/m")
        in_range(f"F_cc{i + 1}", fc, 0.0, 1e9, low_open=False, unit="N")
    positive("stroke", stroke, "m")
    in_range("y0", y0, 0.0, stroke, low_open=False, high_open=True, unit="m")
    q[P_AC1], q[P_AC2] = A_c
    q[P_MC1], q[P_MC2] = mass
    q[P_BC1], q[P_BC2] = B
    q[P_FCC1], q[P_FCC2] = F_c
    q[P_STROKE] = stroke
    q[P_YC0] = y0
    return q


@jitable
def load_flows_at(y, p, u):
    """The load flows ``(Q_L1, Q_L2)`` [m^3/s] at the state ``y``, parameters ``p`` and
    inputs ``u``: each load orifice ``A_L`` to its back-pressure ``P_c`` (paper Eq. 2,
    regularised, :func:`~flowdivider.physics.orifice_flow`) plus the flow a cylinder's
    piston sweeps, ``A_c dy/dt`` (``A_c = 0`` without a cylinder).  Part of
    :func:`model_eval`; also what a run's summary reads along its record."""
    rho = p[P_RHO]
    cd = p[P_CD]
    pcr = p[P_PCR]
    QL1 = orifice_flow(cd * u[U_AL1], y[S_PL1] - y[S_PC1], rho, pcr) + p[P_AC1] * y[S_YD1]
    QL2 = orifice_flow(cd * u[U_AL2], y[S_PL2] - y[S_PC2], rho, pcr) + p[P_AC2] * y[S_YD2]
    return QL1, QL2


@jitable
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

    # ---- loads: orifice A_L to the load's back-pressure Pc (0 = tank), plus the flow a
    # cylinder's piston sweeps, A_c dy/dt (set_cylinders; A_c = 0 without a cylinder)
    Ac1 = p[P_AC1]
    Ac2 = p[P_AC2]
    QL1, QL2 = load_flows_at(y, p, u)

    # ---- hydraulic bridges (laminar grooves; tap at f = phi/phi0), paper Eqs. 3-4
    # bridge 2's tap f2 is f moved by its sensing channel's angular offset (df2 =
    # dphi_2/phi0, a manufacturing deviation); on_bridge = 0 cuts both bridges from P_s:
    # a conventional divider (Fig. 1, :func:`conventional`)
    f = min(max(u[U_PHI], 0.0), 1.0)
    f2 = min(max(u[U_PHI] + p[P_DF2], 0.0), 1.0)
    Rg = p[P_RG]
    Rmin = p[P_RMIN]
    Rpil = p[P_RPIL]
    # entrance loss where the groove is fed from P_s (Idelchik; resistive_flow)
    kg = p[P_KG]
    onb = p[P_ON_BRIDGE]
    Qsb1 = onb * resistive_flow(Ps - Pb1, f * Rg + Rmin + Rpil, kg)
    Qba1 = (Pb1 - Pa1) / ((1.0 - f) * Rg + Rmin)
    Qsb2 = onb * resistive_flow(Ps - Pb2, (1.0 - f2) * Rg + Rmin + Rpil, kg)
    Qba2 = (Pb2 - Pa2) / (f2 * Rg + Rmin)

    # ---- clearance leakage (Merritt Eq. 4-11), b->a, a->L, L1->L2
    lk = p[P_ON_LEAK]
    Qlkb1 = lk * p[P_GLKP] * (Pb1 - Pa1)
    Qlkb2 = lk * p[P_GLKP2] * (Pb2 - Pa2)
    Qlka1 = lk * p[P_GLKR] * (Pa1 - PL1)
    Qlka2 = lk * p[P_GLKR2] * (Pa2 - PL2)
    Qlk12 = lk * p[P_GLKC] * (PL1 - PL2)

    # ---- forces on the spool (positive toward b2); a shaft through an end cap takes
    # its area off that end (A_e1, A_e2; atmosphere on the shaft, 0 gauge)
    Ae1 = p[P_AE1]
    Ae2 = p[P_AE2]
    Fhyd = Ae1 * Pb1 - Ae2 * Pb2
    # flow_force is 2 Cd Cv cos(theta) A dp: its coefficient once (the same products in
    # the same order, so the same numbers), not a cosine per orifice
    kf = flow_force(cd, p[P_CV], p[P_JET], 1.0, 1.0)
    Fflow = p[P_ON_FLOW] * (kf * Av2 * (Pa2 - PL2) - kf * Av1 * (Pa1 - PL1))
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
    dy[S_PL1] = beta / (p[P_VL] + Ac1 * y[S_Y1]) * (Qv1 + Qlka1 - QL1 - Qlk12)
    dy[S_PL2] = beta / (p[P_VL] + Ac2 * y[S_Y2]) * (Qv2 + Qlka2 - QL2 + Qlk12)
    dy[S_PB1] = beta / Vb1 * (Qsb1 - Qba1 - Qlkb1 - Ae1 * v)
    dy[S_PB2] = beta / Vb2 * (Qsb2 - Qba2 - Qlkb2 + Ae2 * v)
    dy[S_PC1] = (u[U_PC1] - Pc1) / p[P_TAU]
    dy[S_PC2] = (u[U_PC2] - Pc2) / p[P_TAU]
    dy[S_Z] = p[P_ON_FRIC] * dz
    # ---- load cylinders (set_cylinders): travel and Newton's law of each piston
    half = 0.5 * p[P_STROKE]
    centre = half - p[P_YC0]
    if Ac1 > 0.0:
        yd = y[S_YD1]
        dy[S_Y1] = yd
        dy[S_YD1] = (Ac1 * PL1 - u[U_F1] - cylinder_friction(yd, p[P_BC1], p[P_FCC1], p[P_VCC])
                     + stop_force(y[S_Y1] - centre, yd, half, p[P_KCS], p[P_CCS], EPS_CSTOP)
                     ) / p[P_MC1]
    else:
        dy[S_Y1] = 0.0
        dy[S_YD1] = 0.0
    if Ac2 > 0.0:
        yd = y[S_YD2]
        dy[S_Y2] = yd
        dy[S_YD2] = (Ac2 * PL2 - u[U_F2] - cylinder_friction(yd, p[P_BC2], p[P_FCC2], p[P_VCC])
                     + stop_force(y[S_Y2] - centre, yd, half, p[P_KCS], p[P_CCS], EPS_CSTOP)
                     ) / p[P_MC2]
    else:
        dy[S_Y2] = 0.0
        dy[S_YD2] = 0.0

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


_VEC_IN = nbtypes.Array(nbtypes.float64, 1, "C", readonly=True)
_VEC_OUT = nbtypes.Array(nbtypes.float64, 1, "C")
#: :func:`model_eval` as compiled kernels call it: one disk-cached build for the kernels
#: of every process (:func:`flowdivider.jitable.compiled_once`); from Python, model_eval
model_eval_once = compiled_once(
    model_eval, nbtypes.void(_VEC_IN, _VEC_IN, _VEC_IN, _VEC_OUT, _VEC_OUT))


def active_states(p: np.ndarray) -> np.ndarray:
    """Indices of the states that move for parameters ``p``: every state but the
    cylinder states of an outlet with no cylinder (``A_c = 0``: zero rows and columns
    of the Jacobian, on which nothing depends).  The reference backend integrates only
    these (scipy's difference Jacobian grows its step for a column that never changes
    without bound)."""
    idle = []
    if p[P_AC1] <= 0.0:
        idle += [S_Y1, S_YD1]
    if p[P_AC2] <= 0.0:
        idle += [S_Y2, S_YD2]
    return np.delete(np.arange(N_STATES), idle)


def moving_states(P: np.ndarray) -> np.ndarray:
    """For parameter rows ``P`` (m, N_PARAMS) or one vector: how many leading states
    move (int64, per row): the cylinder states last in the layout are inert without a
    cylinder (:func:`active_states`), so 12 without cylinders, 14 with only the first
    one, 16 with the second (whose states come last).  The compiled integrator skips
    the inert trailing states (``rosenbrock.integrate_batch``'s ``n_active``)."""
    if np.ndim(P) == 1:  # one vector: the same rule without array arithmetic
        return np.array([N_STATES if P[P_AC2] > 0.0 else S_Y2 if P[P_AC1] > 0.0 else S_Y1],
                        dtype=np.int64)
    P = np.atleast_2d(P)
    return np.where(P[:, P_AC2] > 0.0, N_STATES,
                    np.where(P[:, P_AC1] > 0.0, S_Y2, S_Y1)).astype(np.int64)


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
