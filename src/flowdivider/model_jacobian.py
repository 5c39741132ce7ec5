r"""The analytic Jacobian ``d(dy/dt)/dy`` of the dynamic model (:func:`model.model_eval`).

:func:`model_jacobian` differentiates :func:`~flowdivider.model.model_eval` term by
term, in the same order and with the same names, using the derivative of each physics
primitive written beside it (``*_slope`` in :mod:`flowdivider.physics`).  It is what the
compiled Rodas5P integrator uses at every step instead of forward differences: one call
of about the cost of one model evaluation instead of nine (the column groups of
:data:`~flowdivider.model.JAC_PATTERN`), and exact rather than accurate to ``sqrt(eps)``
(docs/model.md Sec. 11).  It is one long function on purpose: it follows ``model_eval``
line by line, so that a change to one is easy to carry to the other.
``tests/test_model_jacobian.py`` checks every entry against central differences of
``model_eval`` over random states of every regime (stops, stuck and sliding friction,
cylinders, a conventional divider) and that its nonzeros stay inside ``JAC_PATTERN``.

Rows ``i`` of the chambers are ``dP_i/dt = (beta / V_i) N_i`` with ``N_i`` the net inflow
(paper Eq. 5; Merritt 1967 Eq. 3-43), so ``d/dy_j = (beta / V_i) dN_i/dy_j - (beta /
V_i^2) (dV_i/dy_j) N_i``; the spool's row is Newton's law divided by the mass.  Where
``model_eval`` clips (the chamber volume floor, the notch saturating) the derivative is
the clipped branch's (0), as a one-sided difference would give.

Units: ``J[i, j]`` is in (unit of ``dy_i/dt``) per (unit of ``y_j``), SI.
"""

from __future__ import annotations

import numpy as np

from flowdivider import model as m
from flowdivider.jitable import jitable
from flowdivider.physics import (
    cylinder_friction_slope,
    lugre_bristle_rate_slopes,
    notch_area,
    notch_area_slope,
    orifice_flow,
    orifice_flow_per_area,
    orifice_flow_slope,
    resistive_flow,
    resistive_flow_slope,
    stop_force_slopes,
    stribeck_level,
    stribeck_level_slope,
)

__all__ = ["model_jacobian"]


@jitable
def _chamber_row(J, i, c, dc_col, dc, N):
    """Finish row ``i`` of a chamber: ``J[i, :] *= c`` (the rows were filled with
    ``dN/dy``), then the volume's term ``N dc/dy_dc_col`` (``dc_col < 0``: none)."""
    for j in range(m.N_STATES):
        J[i, j] *= c
    if dc_col >= 0:
        J[i, dc_col] += N * dc


@jitable
def model_jacobian(y, p, u, J):
    """Fill ``J`` (m.N_STATES, m.N_STATES) with ``d(dy/dt)/dy`` of :func:`model_eval` at the
    state ``y``, parameters ``p`` and inputs ``u`` (every entry is written)."""
    for i in range(m.N_STATES):
        for j in range(m.N_STATES):
            J[i, j] = 0.0
    x = y[m.S_X]
    v = y[m.S_V]
    Ps = y[m.S_PS]
    Pa1 = y[m.S_PA1]
    Pa2 = y[m.S_PA2]
    PL1 = y[m.S_PL1]
    PL2 = y[m.S_PL2]
    Pb1 = y[m.S_PB1]
    Pb2 = y[m.S_PB2]
    rho = p[m.P_RHO]
    cd = p[m.P_CD]
    pcr = p[m.P_PCR]

    # ---- fixed orifices: Qo = of(cd A_o, Ps - Pa)
    go1 = orifice_flow_slope(cd * p[m.P_AO1], Ps - Pa1, rho, pcr)
    go2 = orifice_flow_slope(cd * p[m.P_AO2], Ps - Pa2, rho, pcr)
    # ---- metering orifices: Qv = of(cd Av(h0 +- x), Pa - PL)
    Av1 = notch_area(p[m.P_H0] + x, p[m.P_RN], p[m.P_NN], p[m.P_ALEAK])
    Av2 = notch_area(p[m.P_H0] - x, p[m.P_RN], p[m.P_NN], p[m.P_ALEAK])
    dAv1 = notch_area_slope(p[m.P_H0] + x, p[m.P_RN], p[m.P_NN])
    dAv2 = -notch_area_slope(p[m.P_H0] - x, p[m.P_RN], p[m.P_NN])
    gv1 = orifice_flow_slope(cd * Av1, Pa1 - PL1, rho, pcr)
    gv2 = orifice_flow_slope(cd * Av2, Pa2 - PL2, rho, pcr)
    qv1x = cd * dAv1 * orifice_flow_per_area(Pa1 - PL1, rho, pcr)  # dQv1/dx
    qv2x = cd * dAv2 * orifice_flow_per_area(Pa2 - PL2, rho, pcr)
    Qv1 = orifice_flow(cd * Av1, Pa1 - PL1, rho, pcr)
    Qv2 = orifice_flow(cd * Av2, Pa2 - PL2, rho, pcr)
    # ---- loads: QL = of(cd A_L, PL - Pc) + A_c yd
    Ac1 = p[m.P_AC1]
    Ac2 = p[m.P_AC2]
    gL1 = orifice_flow_slope(cd * u[m.U_AL1], PL1 - y[m.S_PC1], rho, pcr)
    gL2 = orifice_flow_slope(cd * u[m.U_AL2], PL2 - y[m.S_PC2], rho, pcr)
    QL1, QL2 = m.load_flows_at(y, p, u)
    # ---- bridges (paper Eqs. 3-4): Qsb = onb rf(Ps - Pb, R_sb, k), Qba = (Pb - Pa)/R_ba
    f = min(max(u[m.U_PHI], 0.0), 1.0)
    f2 = min(max(u[m.U_PHI] + p[m.P_DF2], 0.0), 1.0)
    Rg = p[m.P_RG]
    Rmin = p[m.P_RMIN]
    kg = p[m.P_KG]
    onb = p[m.P_ON_BRIDGE]
    Rsb1 = f * Rg + Rmin + p[m.P_RPIL]
    Rsb2 = (1.0 - f2) * Rg + Rmin + p[m.P_RPIL]
    gsb1 = onb * resistive_flow_slope(Ps - Pb1, Rsb1, kg)
    gsb2 = onb * resistive_flow_slope(Ps - Pb2, Rsb2, kg)
    Qsb1 = onb * resistive_flow(Ps - Pb1, Rsb1, kg)
    Qsb2 = onb * resistive_flow(Ps - Pb2, Rsb2, kg)
    gba1 = 1.0 / ((1.0 - f) * Rg + Rmin)
    gba2 = 1.0 / (f2 * Rg + Rmin)
    # ---- leakage conductances (Merritt Eq. 4-11)
    lk = p[m.P_ON_LEAK]
    Gb1 = lk * p[m.P_GLKP]
    Gb2 = lk * p[m.P_GLKP2]
    Ga1 = lk * p[m.P_GLKR]
    Ga2 = lk * p[m.P_GLKR2]
    G12 = lk * p[m.P_GLKC]

    # ---- dx/dt = v
    J[m.S_X, m.S_V] = 1.0
    # ---- spool: m dv/dt = Fhyd + Fflow - Ffric - Fvisc + Fstop
    mi = 1.0 / p[m.P_MASS]
    J[m.S_V, m.S_PB1] = p[m.P_AE1] * mi
    J[m.S_V, m.S_PB2] = -p[m.P_AE2] * mi
    kf = p[m.P_ON_FLOW] * 2.0 * cd * p[m.P_CV] * np.cos(p[m.P_JET])  # F = kf A dp (Merritt 5-24)
    J[m.S_V, m.S_PA2] = kf * Av2 * mi
    J[m.S_V, m.S_PL2] = -kf * Av2 * mi
    J[m.S_V, m.S_PA1] = -kf * Av1 * mi
    J[m.S_V, m.S_PL1] = kf * Av1 * mi
    dfx = kf * (dAv2 * (Pa2 - PL2) - dAv1 * (Pa1 - PL1))
    fseal = p[m.P_FSEAL]
    g = stribeck_level(v, p[m.P_FC] + fseal, p[m.P_FS] + fseal, p[m.P_VS])
    onf = p[m.P_ON_FRIC]
    dzv = 0.0
    dzz = 0.0
    if g > 0.0:  # LuGre (Canudas de Wit et al. 1995): F = sigma0 z + sigma1 zdot
        dg = stribeck_level_slope(v, p[m.P_FC] + fseal, p[m.P_FS] + fseal, p[m.P_VS])
        dzv, dzz = lugre_bristle_rate_slopes(v, y[m.S_Z], g, dg, p[m.P_SIG0], p[m.P_VEPS])
    sfx, sfv = stop_force_slopes(x, v, p[m.P_XSTOP], p[m.P_KSTOP], p[m.P_CSTOP], p[m.P_EPSSTOP])
    ons = p[m.P_ON_STOPS]
    J[m.S_V, m.S_X] = (dfx + ons * sfx) * mi
    J[m.S_V, m.S_V] = (-onf * p[m.P_SIG1] * dzv - p[m.P_ON_DAMP] * p[m.P_BV] + ons * sfv) * mi
    if g > 0.0:  # without any friction level the force is 0 whatever z (model_eval)
        J[m.S_V, m.S_Z] = -onf * (p[m.P_SIG0] + p[m.P_SIG1] * dzz) * mi
    # ---- bristle: dz/dt = on_fric zdot
    J[m.S_Z, m.S_V] = onf * dzv
    J[m.S_Z, m.S_Z] = onf * dzz

    beta = p[m.P_BETA]
    # ---- supply: N = Qs - Qo1 - Qo2 - Qsb1 - Qsb2
    J[m.S_PS, m.S_PS] = -go1 - go2 - gsb1 - gsb2
    J[m.S_PS, m.S_PA1] = go1
    J[m.S_PS, m.S_PA2] = go2
    J[m.S_PS, m.S_PB1] = gsb1
    J[m.S_PS, m.S_PB2] = gsb2
    _chamber_row(J, m.S_PS, beta / p[m.P_VSRC], -1, 0.0, 0.0)
    # ---- a chambers: N = Qo + Qba + Qlkb - Qv - Qlka
    J[m.S_PA1, m.S_PS] = go1
    J[m.S_PA1, m.S_PA1] = -go1 - gba1 - Gb1 - gv1 - Ga1
    J[m.S_PA1, m.S_PB1] = gba1 + Gb1
    J[m.S_PA1, m.S_PL1] = gv1 + Ga1
    J[m.S_PA1, m.S_X] = -qv1x
    _chamber_row(J, m.S_PA1, beta / p[m.P_VA], -1, 0.0, 0.0)
    J[m.S_PA2, m.S_PS] = go2
    J[m.S_PA2, m.S_PA2] = -go2 - gba2 - Gb2 - gv2 - Ga2
    J[m.S_PA2, m.S_PB2] = gba2 + Gb2
    J[m.S_PA2, m.S_PL2] = gv2 + Ga2
    J[m.S_PA2, m.S_X] = -qv2x
    _chamber_row(J, m.S_PA2, beta / p[m.P_VA], -1, 0.0, 0.0)
    # ---- outlet lines: N = Qv + Qlka - QL -+ Qlk12, V = V_L + A_c y
    N1 = Qv1 + Ga1 * (Pa1 - PL1) - QL1 - G12 * (PL1 - PL2)
    N2 = Qv2 + Ga2 * (Pa2 - PL2) - QL2 + G12 * (PL1 - PL2)
    J[m.S_PL1, m.S_X] = qv1x
    J[m.S_PL1, m.S_PA1] = gv1 + Ga1
    J[m.S_PL1, m.S_PL1] = -gv1 - Ga1 - gL1 - G12
    J[m.S_PL1, m.S_PL2] = G12
    J[m.S_PL1, m.S_PC1] = gL1
    J[m.S_PL1, m.S_YD1] = -Ac1
    V1 = p[m.P_VL] + Ac1 * y[m.S_Y1]
    _chamber_row(J, m.S_PL1, beta / V1, m.S_Y1, -beta * Ac1 / (V1 * V1), N1)
    J[m.S_PL2, m.S_X] = qv2x
    J[m.S_PL2, m.S_PA2] = gv2 + Ga2
    J[m.S_PL2, m.S_PL2] = -gv2 - Ga2 - gL2 - G12
    J[m.S_PL2, m.S_PL1] = G12
    J[m.S_PL2, m.S_PC2] = gL2
    J[m.S_PL2, m.S_YD2] = -Ac2
    V2 = p[m.P_VL] + Ac2 * y[m.S_Y2]
    _chamber_row(J, m.S_PL2, beta / V2, m.S_Y2, -beta * Ac2 / (V2 * V2), N2)
    # ---- b chambers: N = Qsb - Qba - Qlkb -+ A_e v, V_b = max(V_b0 +- A_e x, m.V_MIN)
    Ae1 = p[m.P_AE1]
    Ae2 = p[m.P_AE2]
    Nb1 = Qsb1 - (gba1 + Gb1) * (Pb1 - Pa1) - Ae1 * v
    Nb2 = Qsb2 - (gba2 + Gb2) * (Pb2 - Pa2) + Ae2 * v
    J[m.S_PB1, m.S_PS] = gsb1
    J[m.S_PB1, m.S_PB1] = -gsb1 - gba1 - Gb1
    J[m.S_PB1, m.S_PA1] = gba1 + Gb1
    J[m.S_PB1, m.S_V] = -Ae1
    Vb1 = p[m.P_VB0] + Ae1 * x
    dVb1 = Ae1
    if Vb1 <= m.V_MIN:
        Vb1, dVb1 = m.V_MIN, 0.0
    _chamber_row(J, m.S_PB1, beta / Vb1, m.S_X, -beta * dVb1 / (Vb1 * Vb1), Nb1)
    J[m.S_PB2, m.S_PS] = gsb2
    J[m.S_PB2, m.S_PB2] = -gsb2 - gba2 - Gb2
    J[m.S_PB2, m.S_PA2] = gba2 + Gb2
    J[m.S_PB2, m.S_V] = Ae2
    Vb2 = p[m.P_VB0] - Ae2 * x
    dVb2 = -Ae2
    if Vb2 <= m.V_MIN:
        Vb2, dVb2 = m.V_MIN, 0.0
    _chamber_row(J, m.S_PB2, beta / Vb2, m.S_X, -beta * dVb2 / (Vb2 * Vb2), Nb2)
    # ---- load lags
    J[m.S_PC1, m.S_PC1] = -1.0 / p[m.P_TAU]
    J[m.S_PC2, m.S_PC2] = -1.0 / p[m.P_TAU]
    # ---- cylinders (set_cylinders): m_c yddot = A_c PL - F - friction + stop
    half = 0.5 * p[m.P_STROKE]
    centre = half - p[m.P_YC0]
    if Ac1 > 0.0:
        _cylinder_rows(J, m.S_Y1, m.S_YD1, m.S_PL1, y[m.S_Y1] - centre, y[m.S_YD1], Ac1, p[m.P_MC1],
                       p[m.P_BC1], p[m.P_FCC1], p[m.P_VCC], half, p[m.P_KCS], p[m.P_CCS])
    if Ac2 > 0.0:
        _cylinder_rows(J, m.S_Y2, m.S_YD2, m.S_PL2, y[m.S_Y2] - centre, y[m.S_YD2], Ac2, p[m.P_MC2],
                       p[m.P_BC2], p[m.P_FCC2], p[m.P_VCC], half, p[m.P_KCS], p[m.P_CCS])


@jitable
def _cylinder_rows(J, iy, iyd, ipl, ys, yd, Ac, mc, B, Fc, vc, half, kcs, ccs):
    """Rows ``dy/dt = yd`` and Newton's law of one cylinder's piston (``ys``: its
    travel from the stroke's centre [m])."""
    J[iy, iyd] = 1.0
    sx, sv = stop_force_slopes(ys, yd, half, kcs, ccs, m.EPS_CSTOP)
    J[iyd, ipl] = Ac / mc
    J[iyd, iy] = sx / mc
    J[iyd, iyd] = (-cylinder_friction_slope(yd, B, Fc, vc) + sv) / mc
