"""Tests of flowdivider.analysis.stability (and the modules it gathers: linearization,
friction_linear, routh, stability_map, oscillation), its command and its figures.

The designs:

* the paper's Table 3 design (``ValveDesign.paper_optimum()``), which must be stable;
* ``UNSTABLE``, a variant made unstable on purpose.  Mechanism (derived from the
  model, checked in ``test_pilot_stiffness_criterion``): with the fast chamber
  pressures quasi-static, the spool ``m x'' = A_e (P_b1 - P_b2) - k_f x - B x'`` is
  driven by the end-chamber pressures, which follow the pilot pressure through the
  bridges with the lag ``tau_b = V_b / (beta G_bridge)``.  For ``B = 0`` the
  characteristic polynomial is ``s^3 + s^2/tau_b + (k_h + k_f)/m s + (k_p + k_f)/(m tau_b)``
  with ``k_h = 2 beta A_e^2 / V_b0`` (the end chambers' hydraulic spring) and ``k_p``
  the pilot's static position stiffness ``A_e |d(P_b1 - P_b2)/dx|``; Routh says it is
  stable iff ``k_h > k_p``.  Viscous damping ``B`` and friction add margin.  So: no
  friction (``F_c = F_s = 0`` on the lands and ``F_seal = 0`` in the shaft's glands, which
  with LuGre friction would otherwise hold the spool), next to no viscous film damping
  (``L_lands = 10 um``),
  soft end chambers (``V_b0 = 0.3 L``, e.g. end caps piped to remote volumes), a
  high-gain pilot (``dPt = 15 MPa`` with ``PoPt = 0.6``: large drops across both
  orifices) and a deeper bridge groove (``h_g = 0.5 mm``: a faster pilot, hence a
  faster-growing oscillation).

The end areas are net of the rotation shaft (``shaft_ends = 2``: through both end caps,
``A_e' = pi (r^2 - d_shaft^2/4)`` on each end, :func:`_end_areas`).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flowdivider import model as m
from flowdivider.analysis.friction_linear import (
    FRICTION_CHOICES,
    bristle_restriction,
    sliding_friction_slope,
)
from flowdivider.analysis.linearization import (
    OperatingPoint,
    linearize_state,
    operating_point,
    scenario_operating_point,
)
from flowdivider.analysis.stability import (
    characteristic_polynomial,
    damp,
    detect_oscillation,
    linearize,
    modal_stability,
    numerical_jacobian,
    routh_hurwitz,
    stability,
    stability_map,
)
from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.physics import stribeck_level
from flowdivider.scenarios import rig_test, standard_test
from flowdivider.simulation import simulate

UNSTABLE_SET = {"F_c": 0.0, "F_s": 0.0, "F_seal": 0.0, "L_lands": 1e-5, "V_b0": 3e-4, "dPt": 15e6,
                "PoPt": 0.6, "h_g": 0.5e-3}
UNSTABLE = ValveDesign.paper_optimum().with_values(**UNSTABLE_SET)


def _end_areas(p) -> tuple[float, float]:
    """The end areas [m^2] the model uses, net of the shaft: ``A_e1, A_e2``."""
    return float(p[m.P_AE1]), float(p[m.P_AE2])


def _hydraulic_spring(lin) -> float:
    r"""The end chambers' hydraulic spring [N/m] at the linearised spool position.

    .. math::  k_h = \beta \left(\frac{A_{e1}^2}{V_{b1}} + \frac{A_{e2}^2}{V_{b2}}\right),
               \quad V_{b1,2} = V_{b0} \pm A_{e1,2}\, x

    (Merritt 1967, sec. 3.6: a piston between two trapped volumes; ``2 beta A_e^2/V_b0``
    at the centre with equal ends).
    """
    p, x = lin.p, lin.y0[m.S_X]
    a1, a2 = _end_areas(p)
    return p[m.P_BETA] * (a1**2 / (p[m.P_VB0] + a1 * x) + a2**2 / (p[m.P_VB0] - a2 * x))


@pytest.fixture(scope="module")
def table3():
    return stability(ValveDesign.paper_optimum())


@pytest.fixture(scope="module")
def unstable():
    # "no friction" as the effect switch: the LuGre model with F_c = F_s = F_seal = 0
    # (g = 0) would hold the spool on its presliding spring in the simulations below
    return stability(UNSTABLE, effects=m.Effects(friction=False))


# ------------------------------------------------------------------ the Table 3 design


def test_table3_nominal_stable_by_both(table3):
    r = table3
    assert r.stable and r.routh_hurwitz_stable and r.agree
    assert r.routh.sign_changes == 0 and not r.routh.marginal
    assert r.eigenvalues.shape == (9,)
    assert np.all(r.eigenvalues.real < 0)
    # sorted slowest first; time constants consistent with the eigenvalues
    assert r.slowest_time_constant == pytest.approx(1 / abs(r.eigenvalues[0].real))
    assert r.fastest_time_constant == pytest.approx(1 / np.max(np.abs(r.eigenvalues.real)))
    assert np.all(np.diff(np.abs(r.eigenvalues.real)) >= 0)


def test_table3_spool_mode_is_the_hydraulic_spring(table3):
    """The only oscillatory mode is the spool on the end chambers' oil springs.

    The hydraulic natural frequency of a mass between two trapped oil volumes
    (Merritt 1967, ch. 3: ``w_h = sqrt(4 beta A^2 / (V_t m))`` with the total volume
    ``V_t = 2 V_b0``): ``w_h = sqrt(k_h / m)`` (:func:`_hydraulic_spring`, the end areas
    net of the shaft, 2.8e8 N/m).  The flow-force stiffness (~1.5e4 N/m) is 5e-5 of
    the hydraulic spring, so 1 % is ample.  The spool slides (default treatment): the
    LuGre bristle is at saturation and adds no stiffness, the state list has no ``z``.
    """
    d = ValveDesign.paper_optimum()
    lin = table3.linearization
    w_h = math.sqrt(_hydraulic_spring(lin) / d.mass)
    assert _end_areas(lin.p)[0] == pytest.approx(math.pi * (d.r**2 - d.d_shaft**2 / 4))
    assert "z" not in lin.state_names and lin.friction_stiffness == 0.0
    osc = table3.eigenvalues[table3.eigenvalues.imag > 0]
    assert osc.size == 1
    assert abs(osc[0]) == pytest.approx(w_h, rel=0.01)
    assert 0 < table3.min_damping_ratio < 1


def test_load_lags_dropped_consistently(table3):
    """The Pc lags are block-triangular: their eigenvalues are -1/tau_load exactly.
    The sliding Jacobian is taken with the friction off, so the bristle ``z`` of the
    12-state model is decoupled (zero row and column): its eigenvalue is 0, dropped
    with it."""
    lin = table3.linearization
    full = np.sort_complex(np.linalg.eigvals(
        lin.A_full * m.STATE_SCALE[None, :] / m.STATE_SCALE[:, None]))
    tau = lin.p[m.P_TAU]
    # and the four states of the (absent) load cylinders are inert: four zeros more
    expect = np.sort_complex(np.concatenate([table3.eigenvalues, [-1 / tau, -1 / tau, 0],
                                             [0.0] * 4]))
    np.testing.assert_allclose(full, expect, rtol=1e-7, atol=1e-9 * np.abs(expect).max())
    assert not np.any(lin.A_full[m.S_Z]) and not np.any(lin.A_full[:, m.S_Z])
    assert lin.A.shape == (9, 9) and lin.state_names == m.STATE_NAMES[:9]


def test_friction_treatments():
    """The three treatments of the LuGre friction (friction_linear's docstring).

    * sliding (default): bristle at saturation, ``z`` dropped, the Stribeck slope (0 at
      rest) as damping: at an equilibrium exactly the frictionless Jacobian;
    * stuck: the model's Jacobian at rest with ``z``: presliding spring ``sigma0`` and
      damper ``sigma1`` (the presliding mode: ``test_stuck_spool_presliding_mode``);
      "regularised", the old name of "the model's own Jacobian", is its alias;
    * describing: ``B_eq = 4 F_c' / (pi w X)`` with the Coulomb level of the lands and
      the two seal glands, ``F_c' = F_c + 2 F_seal`` = 8 N.
    """
    d = ValveDesign.paper_optimum()
    assert FRICTION_CHOICES == ("sliding", "describing", "stuck", "regularised")
    sliding = stability(d)
    frictionless = stability(d, effects=m.Effects(friction=False))
    assert sliding.linearization.friction == "sliding"
    assert sliding.linearization.friction_damping == 0.0          # dg/dv = 0 at v = 0
    np.testing.assert_array_equal(sliding.linearization.A, frictionless.linearization.A)
    stuck = stability(d, friction="stuck")
    lin = stuck.linearization
    assert lin.state_names == m.STATE_NAMES[:9] + ("z",) and lin.A.shape == (10, 10)
    assert lin.friction_stiffness == d.sigma0 and lin.friction_damping == d.sigma1
    assert stuck.stable and stuck.routh_hurwitz_stable and stuck.agree
    assert stuck.eigenvalues.shape == (9,) and lin.neutral_modes == 1
    reg = stability(d, friction="regularised")
    assert reg.linearization.friction == "stuck"
    np.testing.assert_array_equal(reg.eigenvalues, stuck.eigenvalues)
    # the stuck spool's mode is stiffer and better damped than the sliding one's
    s_osc = sliding.eigenvalues[sliding.eigenvalues.imag > 0][0]
    k_osc = stuck.eigenvalues[stuck.eigenvalues.imag > 0][0]
    assert abs(k_osc) > abs(s_osc) and k_osc.real < s_osc.real
    # describing function: B_eq = 4 F_c' / (pi w x_amp) at the final mode frequency
    x_amp = 1e-5
    dsc = stability(d, friction="describing", x_amp=x_amp)
    w = dsc.eigenvalues[dsc.eigenvalues.imag > 0].imag.max()
    B_eq = dsc.linearization.friction_damping
    F_c = d.F_c + d.shaft_ends * d.F_seal
    assert F_c == 8.0
    assert B_eq == pytest.approx(4 * F_c / (math.pi * w * x_amp), rel=1e-6)
    assert "z" not in dsc.linearization.state_names
    # extra damping: the spool mode decays faster than with sliding friction
    d_osc = dsc.eigenvalues[dsc.eigenvalues.imag > 0][0]
    assert d_osc.real < s_osc.real


def test_stuck_spool_presliding_mode(table3):
    r"""A stuck spool's presliding mode, by hand.

    At rest the LuGre force is ``sigma0 z + sigma1 v`` with ``dz/dt = v``: the spool
    (mass ``m``) sits on the presliding spring ``sigma0`` in parallel with the end
    chambers' hydraulic spring ``k_h`` (:func:`_hydraulic_spring`), damped by
    ``sigma1`` and the film ``B``.  The chambers relax through the bridges at the rate
    ``a = -dP'_b1/dP_b1`` (their own row of the Jacobian), so their spring is
    ``k_h s/(s + a)``, and the spool's characteristic equation is

    .. math::  (m s^2 + (B + \sigma_1) s + \sigma_0)(s + a) + k_h s = 0

    (sliding: ``sigma0 = sigma1 = 0``).  To first order in ``a/w`` the mode is at
    ``|s|^2 = (sigma0 + k_h + (B + sigma1) a)/m``: near ``sqrt((sigma0 + k_h)/m)``, the
    bristle damper working against the chambers' relaxation adding ``sigma1 a`` (5e6 N/m,
    as much as ``sigma0``).  Tolerances: the cubic neglects the pilot and the supply
    chamber (flow-force and pilot stiffness below 1e-2 of ``k_h``, test_pilot_stiffness_
    criterion): 0.2 % on the complex root (observed 2e-4 for the sliding, 3e-4 for the
    stuck mode); 2 % against the plain ``sqrt((sigma0 + k_h)/m)`` (the ``sigma1 a`` term
    is 1.9 % of the stiffness, so the modulus is 0.9 % higher).
    """
    d = ValveDesign.paper_optimum()
    stuck = stability(d, friction="stuck")
    for res, s0, s1 in ((table3, 0.0, 0.0), (stuck, d.sigma0, d.sigma1)):
        lin = res.linearization
        k_h = _hydraulic_spring(lin)
        a = -lin.A[m.S_PB1, m.S_PB1]
        B, M = lin.p[m.P_BV], d.mass
        roots = np.roots([M, B + s1 + M * a, s0 + (B + s1) * a + k_h, s0 * a])
        want = roots[roots.imag > 0][0]
        got = res.eigenvalues[res.eigenvalues.imag > 0]
        assert got.size == 1
        assert abs(got[0] - want) < 2e-3 * abs(want)
    w = abs(stuck.eigenvalues[stuck.eigenvalues.imag > 0][0])
    assert w == pytest.approx(math.sqrt((d.sigma0 + _hydraulic_spring(stuck.linearization))
                                        / d.mass), rel=0.02)
    # the sliding linearisation has no bristle state and no presliding spring
    sl = table3.linearization
    assert "z" not in sl.state_names and sl.friction_stiffness == 0.0
    assert sl.A.shape == (9, 9) and sl.neutral_modes == 0


def test_stuck_spool_neutral_mode_is_the_stick_band():
    """With ``dx/dt = dz/dt = v`` at rest the slip ``x - z`` is conserved: the stuck
    Jacobian has exactly one zero eigenvalue and its other nine are those of the
    restriction to ``dz = dx`` (bristle_restriction; an invariant-subspace identity,
    so equal to eigenvalue rounding, 1e-9).  Its right null vector is a neighbouring
    stuck equilibrium: the spool displaced, the bristle holding the net force, the
    pressures at rest.  The same at the stick band's edge (a held force ``F_s'`` = 8 N,
    ``z = -F_s'/sigma0``): to first order the stuck side's linear model is the same
    presliding spring, so the verdicts hold there too."""
    d = ValveDesign.paper_optimum()
    F = d.F_s + d.shaft_ends * d.F_seal
    for off in (0.0, F, -F):
        lin = linearize(d, friction="stuck", friction_offset=off)
        assert lin.y0[m.S_Z] == pytest.approx(-off / d.sigma0, abs=1e-18)
        ev = np.linalg.eigvals(lin.scaled_A())
        zero = ev[np.argmin(np.abs(ev))]
        assert abs(zero) < 1e-9 * np.abs(ev).max()
        rest = np.sort_complex(np.delete(ev, np.argmin(np.abs(ev))))
        np.testing.assert_allclose(rest, np.sort_complex(np.linalg.eigvals(
            lin.scaled_dynamics())), rtol=1e-9)
        r = stability(lin)
        assert r.stable and r.agree
        # the null vector: v = 0, x and z displaced (z by the held force's change)
        _, vecs = np.linalg.eig(lin.A)
        nv = np.real(vecs[:, np.argmin(np.abs(np.linalg.eigvals(lin.A)))])
        assert abs(nv[m.S_V]) < 1e-9 * np.abs(nv).max()
        assert abs(nv[m.S_X]) > 0 and abs(nv[9]) > 0
    # a state that is not at rest has no neutral mode to set apart
    A = np.array([[0.0, 1.0, 0.0], [-1.0, -1.0, -1.0], [0.0, 1.0, -0.5]])
    assert bristle_restriction(A, 0, 2) is None


def test_sliding_friction_slope_is_the_derivative_of_the_stribeck_level():
    """``sliding_friction_slope`` is d/dv of ``stribeck_level(v) sign(v)`` (central
    difference with a step 1e-6 v_s: truncation (h/v_s)^2 ~ 1e-12, agreement 1e-6):
    0 at rest and for ``F_s = F_c``; negative on the falling branch.  The linearisation
    of a spool sliding at ``v`` adds it as damping on the ``(v, v)`` entry."""
    F_c, F_s, v_s = 6.0, 9.0, 1e-3
    assert sliding_friction_slope(0.0, F_c, F_s, v_s) == 0.0
    assert sliding_friction_slope(0.5 * v_s, F_c, F_c, v_s) == 0.0
    for v in (0.1 * v_s, 0.7 * v_s, -0.7 * v_s, 3 * v_s):
        h = 1e-6 * v_s
        num = (stribeck_level(v + h, F_c, F_s, v_s) - stribeck_level(v - h, F_c, F_s, v_s)
               ) / (2 * h) * math.copysign(1.0, v)
        assert sliding_friction_slope(v, F_c, F_s, v_s) == pytest.approx(num, rel=1e-6)
        assert sliding_friction_slope(v, F_c, F_s, v_s) < 0
    # in the linearisation of a sliding state (F_s > F_c, v = 0.5 v_s)
    d = ValveDesign.paper_optimum().with_values(F_s=6.0, v_s=v_s)
    op = operating_point(d)
    y = op.y.copy()
    y[m.S_V] = 0.5 * v_s
    lin = linearize_state(op.p, y, op.u)
    p_off = op.p.copy()
    p_off[m.P_ON_FRIC] = 0.0                       # the same model, friction switched off
    ref = linearize_state(p_off, y, op.u)
    assert ref.friction_damping == 0.0
    # lands 4 -> 6 N, plus the two glands' 2 x 2 N
    slope = sliding_friction_slope(0.5 * v_s, d.F_c + 4.0, d.F_s + 4.0, v_s)
    assert slope < 0 and lin.friction_damping == pytest.approx(slope)
    assert lin.A[m.S_V, m.S_V] == pytest.approx(ref.A[m.S_V, m.S_V] - slope / d.mass,
                                                rel=1e-9)
    np.testing.assert_array_equal(np.delete(lin.A.ravel(), m.S_V * 9 + m.S_V),
                                  np.delete(ref.A.ravel(), m.S_V * 9 + m.S_V))


def test_linearize_input_errors():
    with pytest.raises(ParameterError, match="friction"):
        linearize(friction="coulomb")
    with pytest.raises(ParameterError, match="x_amp"):
        linearize(friction="describing")
    with pytest.raises(ParameterError, match="phi_frac"):
        linearize(phi_frac=1.5)
    lin = linearize()
    with pytest.raises(ParameterError):
        stability(lin, phi_frac=0.3)


def test_top_level_name_whatever_the_import_order():
    import flowdivider as fd
    import flowdivider.analysis.stability  # noqa: F401  (binds fd.stability to the module)

    assert fd.stability(ValveDesign.paper_optimum()).stable
    assert fd.linearize().A.shape == (9, 9)


def test_to_dict_is_json(table3):
    d = table3.to_dict()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert back["stable"] is True and back["routh_hurwitz_stable"] is True
    assert len(back["eigenvalues"]) == 9 and all(len(e) == 2 for e in back["eigenvalues"])


@pytest.mark.parametrize("friction", ["sliding", "stuck"])
def test_stability_at_0_40_and_80_degC(friction):
    """Oil temperature is a condition of the run (build_params): at 0, 40 and 80 degC
    the design keeps its sizing (fixed orifices, notch opening, end areas identical),
    the viscous terms scale with the viscosity (laminar groove resistance ``R_g ~ mu``,
    HydraulicOil.factors), eigenvalues and Routh-Hurwitz agree, and the slowest mode
    (the pilot positioning the spool through the viscous bridges) gets faster as the
    oil thins (Walther: mu(0 degC)/mu(40 degC) ~ 9; observed tau 2.9 / 0.29 / 0.087 s
    sliding, 0.28 / 0.030 / 0.012 s stuck)."""
    from flowdivider.fluid import DEFAULT_OIL

    d = ValveDesign.paper_optimum()
    res = {t: stability(d, temperature=t, friction=friction) for t in (0.0, 40.0, 80.0)}
    p40 = res[40.0].linearization.p
    for t, r in res.items():
        assert r.stable and r.routh_hurwitz_stable and r.agree
        p = r.linearization.p
        for i in (m.P_AO1, m.P_AO2, m.P_H0, m.P_AE1, m.P_AE2, m.P_RN):
            assert p[i] == p40[i]
        assert p[m.P_RG] / p40[m.P_RG] == pytest.approx(DEFAULT_OIL.factors(t)[1], rel=1e-12)
        assert r.to_dict()["temperature"] == t
    taus = [res[t].slowest_time_constant for t in (0.0, 40.0, 80.0)]
    assert taus[0] > taus[1] > taus[2]
    with pytest.raises(ParameterError, match="temperature"):
        linearize(d, temperature=150.0)


# ------------------------------------------------------------------ a given state


def _notch_flow_gain(p, y, branch):
    r"""``d(dPL_i/dt)/dx`` [Pa/(m s)] in closed form: ``beta/V_L * dQ_vi/dx``.

    Flow gain of a metering orifice (Merritt 1967, sec. 5.2: ``K_q = C_d w sqrt(2 dp /
    rho)``) with the model's regularised orifice law (``dp / (dp^2 + p_cr^2)^(1/4)``
    in place of ``sqrt(dp)``) and the area gradient of ``n`` semicircular notches of
    radius ``R_n`` uncovered to ``h``: ``w = dA/dh = 2 n sqrt(h (2 R_n - h))`` (the
    chord of the circular segment).  Opening ``h = h0 + x`` for orifice 1 and
    ``h0 - x`` for orifice 2 (which ``x > 0`` closes: negative gain).
    """
    sign = 1.0 if branch == 1 else -1.0
    pa, pl = (m.S_PA1, m.S_PL1) if branch == 1 else (m.S_PA2, m.S_PL2)
    h = p[m.P_H0] + sign * y[m.S_X]
    w = 2.0 * p[m.P_NN] * math.sqrt(h * (2.0 * p[m.P_RN] - h))
    dp = y[pa] - y[pl]
    q_gain = p[m.P_CD] * w * math.sqrt(2.0 / p[m.P_RHO]) * dp / (dp**2 + p[m.P_PCR]**2) ** 0.25
    return sign * p[m.P_BETA] / p[m.P_VL] * q_gain


def test_linearize_state_at_the_design_point_is_linearize():
    """The standard test's initial point (``Scenario.prepare``, then the static
    equilibrium of that prepared problem) is the design point: the linearisation of
    that given state is ``linearize(design)``.  Same equations and the same
    equilibrium solver (the analysis' compiled Newton, ``linearization.equilibrium``),
    only ``p`` and ``u`` are assembled by the scenario (load orifices ``A_L *
    Qs/Qs_nom``): equal up to rounding, so 1e-12 relative (the difference Jacobian's own
    error, ~1e-10, does not enter: it is the same on both sides)."""
    from flowdivider.analysis.linearization import equilibrium

    d = ValveDesign.paper_optimum()
    prep = standard_test().prepare(d)
    y = equilibrium(prep.p, prep.u0)
    lin = linearize_state(prep.p, y, prep.u0, design=prep.design)
    ref = linearize(d)
    np.testing.assert_allclose(lin.y0 / m.STATE_SCALE, ref.y0 / m.STATE_SCALE, rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(lin.A, ref.A, rtol=1e-12, atol=1e-12 * np.abs(ref.A).max())
    got, want = stability(lin), stability(ref)
    np.testing.assert_allclose(got.eigenvalues, want.eigenvalues, rtol=1e-9)
    assert got.stable and got.agree
    # an equilibrium: the model is at rest there (scaled residual of the solver, 1e-9)
    assert np.max(np.abs(lin.rhs0 / m.STATE_SCALE)) < 1e-6
    # the 9-state form (load lags at their commanded values) is the same state
    np.testing.assert_array_equal(linearize_state(prep.p, y[:9], prep.u0).A, lin.A)


def test_rig_operating_point_is_linearised_with_the_rig_hardware():
    """The Sec. 5 rig point cannot be reached by ``linearize(design)`` (its fixed
    orifices are sized for 427 kPa, its volumes enlarged, its loads pressure-setting
    valves with a 50 ms lag); ``scenario_operating_point`` + ``linearize_state`` take it
    from the prepared scenario."""
    sc = rig_test()
    prep = sc.prepare(ValveDesign.paper_optimum())
    for t in (0.0, prep.step_time):                 # before and after the load step
        op = scenario_operating_point(prep, t)
        lin = op.linearize()
        assert lin.y0[m.S_PC1] == pytest.approx(prep.signals[m.U_PC1].right(t))
        r = stability(lin)
        assert r.stable and r.routh_hurwitz_stable and r.agree
        # the load lags of the rig (tau_load = 0.05 s, not the default 1 ms) are the
        # two eigenvalues the full Jacobian adds: the prepared parameters are used
        full = np.linalg.eigvals(lin.A_full * m.STATE_SCALE[None, :] / m.STATE_SCALE[:, None])
        lags = full[np.argsort(np.abs(full + 1.0 / sc.tau_load))[:2]]
        np.testing.assert_allclose(lags, [-1.0 / sc.tau_load] * 2, rtol=1e-9)
    # the rig does not touch the end chambers: the spool mode is still the hydraulic
    # spring w_h = sqrt(k_h / m) (see the Table 3 test; 1 %)
    r0 = stability(scenario_operating_point(prep).linearize())
    hd = prep.design
    assert r0.linearization.p[m.P_VB0] == hd.V_b0
    w_h = math.sqrt(_hydraulic_spring(r0.linearization) / hd.mass)
    assert abs(r0.eigenvalues[r0.eigenvalues.imag > 0][0]) == pytest.approx(w_h, rel=0.01)


def test_final_state_of_a_rig_simulation_is_linearised():
    """The state a simulation ends in is a given state too.  With LuGre friction the
    rig test's spool, driven slowly toward its new rest point after the step, stops
    where the held friction reaches breakaway: at the stick band's edge, the static
    equilibrium holding ``F_s' = F_s + 2 F_seal`` = 8 N (the bristle at
    ``z = -F_s'/sigma0``), not at the frictionless equilibrium (10 um and 15 kPa away:
    1e-2 of the state scales; the tanh law this replaced let it creep to within 1 um).
    The end state matches that edge to 1e-4 of the state scales (observed 1e-5; the
    bristle to 0.3 %, it saturates dynamically at ``g/sigma0`` up to the ``v_eps``
    smoothing) and its stuck and sliding linearisations match those at the edge to
    1e-3 (the Jacobian moves by the same relative order as the state)."""
    d = ValveDesign.paper_optimum()
    sc = rig_test()
    res = simulate(d, sc)
    prep = sc.prepare(d)
    y_end = res.Y[-1]
    F = d.F_s + d.shaft_ends * d.F_seal
    edge = scenario_operating_point(prep, prep.step_time, friction_offset=F)
    centre = scenario_operating_point(prep, prep.step_time)
    valve = slice(0, m.S_PB2 + 1)
    off_edge = np.abs((y_end - edge.y) / m.STATE_SCALE)
    assert np.max(off_edge[valve]) < 1e-4
    assert y_end[m.S_Z] == pytest.approx(-F / d.sigma0, rel=3e-3)
    assert np.max(np.abs((y_end - centre.y) / m.STATE_SCALE)[valve]) > 5e-3
    for friction in ("sliding", "stuck"):
        lin = linearize_state(prep.p, y_end, res.U[-1], design=prep.design,
                              friction=friction)
        np.testing.assert_array_equal(lin.y0, y_end)
        got, want = stability(lin), stability(edge.linearize(friction=friction))
        assert got.stable and got.agree
        # stuck: still creeping at ~1e-14 m/s, far below the verdict's margin: the
        # neutral stick-band mode is set apart as at rest
        assert lin.neutral_modes == (1 if friction == "stuck" else 0)
        np.testing.assert_allclose(got.eigenvalues, want.eigenvalues, rtol=1e-3)


def test_linearize_state_uses_the_given_spool_position():
    """Shift only the spool of the design-point equilibrium by +0.3 mm: orifice 1
    opens further (a wider notch chord), orifice 2 closes, and the flow-gain entries
    ``d(dPL_i/dt)/dx`` follow: branch 1's grows, branch 2's (negative) shrinks in
    magnitude.  Both match the closed form at either state to 1e-7 (central
    differences with a 1 nm step: rounding ~1e-10, truncation (h/R_n)^2 ~ 1e-13)."""
    op = operating_point(ValveDesign.paper_optimum())
    y1 = op.y.copy()
    y1[m.S_X] += 0.3e-3
    at_eq, shifted = op.linearize(), linearize_state(op.p, y1, op.u)
    assert np.array_equal(shifted.y0, y1)
    for lin in (at_eq, shifted):
        for branch, row in ((1, m.S_PL1), (2, m.S_PL2)):
            assert lin.A[row, m.S_X] == pytest.approx(_notch_flow_gain(op.p, lin.y0, branch),
                                                      rel=1e-7)
    assert shifted.A[m.S_PL1, m.S_X] > 1.05 * at_eq.A[m.S_PL1, m.S_X] > 0
    assert 0 > shifted.A[m.S_PL2, m.S_X] > 0.95 * at_eq.A[m.S_PL2, m.S_X]
    # not an equilibrium: more flow into load 1, less into load 2
    assert shifted.rhs0[m.S_PL1] > 0 > shifted.rhs0[m.S_PL2]
    # effects read from p's switches when not given
    assert shifted.effects == m.Effects() and shifted.design is None


def test_linearize_state_input_errors():
    op = operating_point()
    with pytest.raises(ParameterError, match="p must"):
        linearize_state(op.p[:-1], op.y, op.u)
    with pytest.raises(ParameterError, match="y must"):
        linearize_state(op.p, op.y[:11], op.u)
    with pytest.raises(ParameterError, match="u must"):
        linearize_state(op.p, op.y, op.u[:5])
    with pytest.raises(ParameterError, match="y"):
        linearize_state(op.p, np.full(12, np.nan), op.u)
    with pytest.raises(ParameterError, match="friction"):
        linearize_state(op.p, op.y, op.u, friction="coulomb")


def test_damp_second_order_system():
    """python-control's ``damp`` on the textbook mass-spring-damper
    ``x'' + 2 zeta w_n x' + w_n^2 x = 0`` (Ogata, sec. 5-3) and a first-order pole:
    ``w_n``, ``zeta`` and ``tau = 1/(zeta w_n)`` are recovered to rounding."""
    wn, zeta, a = 300.0, 0.05, 7.0
    A = np.array([[0.0, 1.0, 0.0], [-wn**2, -2 * zeta * wn, 0.0], [0.0, 0.0, -a]])
    dm = damp(A)
    # slowest first: the real pole at -7 (tau 1/7 s), then the pair (tau 1/15 s)
    assert dm.poles[0] == pytest.approx(-a)
    np.testing.assert_allclose(dm.natural_frequencies, [a, wn, wn], rtol=1e-12)
    np.testing.assert_allclose(dm.damping_ratios, [1.0, zeta, zeta], rtol=1e-10)
    np.testing.assert_allclose(dm.time_constants, [1 / a, 1 / (zeta * wn), 1 / (zeta * wn)],
                               rtol=1e-10)
    assert dm.min_damping_ratio == pytest.approx(zeta)
    assert dm.spectral_abscissa == pytest.approx(-a)          # the largest real part
    assert dm.poles[1].imag > 0 > dm.poles[2].imag
    # the same from the poles themselves; a pole at the origin has tau = inf
    assert np.array_equal(damp(np.array([0.0, -1.0])).time_constants, [np.inf, 1.0])
    with pytest.raises(ParameterError, match="square"):
        damp(np.zeros((2, 3)))


# ------------------------------------------------------------------ Routh-Hurwitz


def test_routh_textbook_unstable_cubic():
    """s^3 + s^2 + 2 s + 24 = (s + 3)(s^2 - 2 s + 8): two roots at 1 +- i sqrt(7).

    Routh array by hand: [1, 2], [1, 24], [-22], [24]: two sign changes.
    """
    r = routh_hurwitz([1, 1, 2, 24])
    assert r.first_column == (1.0, 1.0, -22.0, 24.0)
    assert r.sign_changes == 2 and not r.stable and not r.marginal
    assert np.sum(np.roots([1, 1, 2, 24]).real > 0) == 2


def test_routh_stable_quintic():
    """(s + 1)^5 = s^5 + 5 s^4 + 10 s^3 + 10 s^2 + 5 s + 1: all roots at -1."""
    r = routh_hurwitz([1, 5, 10, 10, 5, 1])
    assert r.stable and r.sign_changes == 0
    # hand: rows s^3: (50-10)/5 = 8, (25-1)/5 = 4.8; s^2: (80-24)/8 = 7, 1; ...
    assert r.first_column[:4] == pytest.approx((1, 5, 8, 7))


def test_routh_epsilon_rule():
    """Nise, Control Systems Engineering, Example 6.2:
    s^5 + 2 s^4 + 3 s^3 + 6 s^2 + 5 s + 3 has a zero first element in the s^3 row
    and two right-half-plane roots."""
    c = [1, 2, 3, 6, 5, 3]
    r = routh_hurwitz(c)
    assert r.eps_used and r.sign_changes == 2 and not r.stable
    assert np.sum(np.roots(c).real > 0) == 2


@pytest.mark.parametrize("coeffs", [
    [1, 1, 4, 4],        # (s + 1)(s^2 + 4): roots +-2i -> row of zeros
    [1, 0, 1],           # s^2 + 1
    [1, 0, 2, 0, 1],     # (s^2 + 1)^2: the s^3 row is zero at once
    [1, 1, 0],           # s (s + 1): a root at the origin
])
def test_routh_marginal(coeffs):
    r = routh_hurwitz(coeffs)
    assert r.marginal and not r.stable and r.sign_changes == 0


def test_routh_sign_and_errors():
    assert routh_hurwitz([-1, -2, -1]).stable          # -(s + 1)^2
    assert not routh_hurwitz([1, -1]).stable           # s - 1
    with pytest.raises(ParameterError):
        routh_hurwitz([0, 0])
    with pytest.raises(ParameterError):
        routh_hurwitz([1, float("nan")])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.1, 50.0), st.floats(0.0, 50.0), st.booleans(),
                          st.booleans()), min_size=1, max_size=5))
def test_routh_counts_right_half_plane_roots(spec):
    """Property: sign changes = number of roots with Re > 0 (roots off the axis)."""
    roots = []
    for a, b, rhp, pair in spec:
        re = a if rhp else -a
        roots += [complex(re, b), complex(re, -b)] if pair and b > 0.1 else [complex(re, 0)]
    c = np.real(np.poly(roots))
    r = routh_hurwitz(c)
    n_rhp = sum(1 for z in roots if z.real > 0)
    assert r.sign_changes == n_rhp
    assert r.stable == (n_rhp == 0)


# ------------------------------------------------------------------ numerics


def test_numerical_jacobian_linear_toy():
    """Central differences are exact for a linear map (up to rounding)."""
    rng = np.random.default_rng(1)
    M = rng.normal(size=(5, 5)) * np.logspace(-3, 6, 5)[:, None]
    b = rng.normal(size=5)
    y0 = rng.normal(size=5)
    J = numerical_jacobian(lambda y: M @ y + b, y0, np.full(5, 1e-3))
    np.testing.assert_allclose(J, M, rtol=1e-9, atol=1e-12 * np.abs(M).max())


def test_numerical_jacobian_nonlinear_toy():
    """f = (sin y0 * y1, y0^2): error of central differences ~ h^2 |f'''| / 6."""
    def f(y):
        return np.array([np.sin(y[0]) * y[1], y[0] ** 2])

    y0 = np.array([0.7, 2.0])
    J = numerical_jacobian(f, y0, np.array([1e-4, 1e-4]))
    exact = np.array([[np.cos(0.7) * 2.0, np.sin(0.7)], [1.4, 0.0]])
    np.testing.assert_allclose(J, exact, atol=1e-8)


def test_characteristic_polynomial_stiff():
    """A stiff matrix with eigenvalues from -0.3 to -2e6 1/s (the valve's span) and a
    lightly damped pair: every coefficient of the computed polynomial matches the
    product of the known root factors to 1e-9 relative (all coefficients positive,
    no cancellation in the reference)."""
    rng = np.random.default_rng(3)
    lam = np.array([-0.3, -650.0, -1277 + 29675j, -1277 - 29675j, -2.7e3, -5.2e3,
                    -1.7e5, -1.7e5 * 1.002, -2.3e6])
    # real block-diagonal form, then a random similarity with widely scaled states
    D = np.zeros((9, 9))
    i = 0
    while i < 9:
        if lam[i].imag != 0:
            D[i:i + 2, i:i + 2] = [[lam[i].real, lam[i].imag], [-lam[i].imag, lam[i].real]]
            i += 2
        else:
            D[i, i] = lam[i].real
            i += 1
    S = rng.normal(size=(9, 9)) + 3 * np.eye(9)
    scale = np.logspace(-3, 7, 9)
    A = np.diag(scale) @ S @ D @ np.linalg.inv(S) @ np.diag(1 / scale)
    cp = characteristic_polynomial(A, scale=scale)
    ref = np.real(np.poly(lam))
    np.testing.assert_allclose(cp.coeffs, ref, rtol=1e-9)
    assert routh_hurwitz(cp.exact).stable
    assert cp.mismatch < 1e-9


# ------------------------------------------------------------------ the unstable design


def test_unstable_design_by_both(unstable):
    r = unstable
    assert not r.stable and not r.routh_hurwitz_stable and r.agree
    assert r.routh.sign_changes == 2            # one complex pair in the right half-plane
    pair = r.eigenvalues[r.eigenvalues.real > 0]
    assert pair.size == 2 and np.all(pair.imag != 0)
    # the growing mode is the spool on its (now soft) end-chamber springs
    w_h = math.sqrt(_hydraulic_spring(r.linearization) / UNSTABLE.mass)
    assert abs(pair[0].imag) == pytest.approx(w_h, rel=0.05)


def _pilot_and_hydraulic_stiffness(lin):
    """(k_p, k_h) [N/m]: the pilot's static position stiffness and the end chambers'
    hydraulic spring (see the module docstring)."""
    A = lin.A
    fast = [m.S_PS, m.S_PA1, m.S_PA2, m.S_PL1, m.S_PL2, m.S_PB1, m.S_PB2]
    dz = -np.linalg.solve(A[np.ix_(fast, fast)], A[fast, m.S_X])
    a1, a2 = _end_areas(lin.p)
    k_p = abs(a1 * dz[5] - a2 * dz[6])
    return k_p, _hydraulic_spring(lin)


def test_pilot_stiffness_criterion(table3, unstable):
    """The physics of the unstable design: k_p > k_h (Routh on the reduced cubic)."""
    kp, kh = _pilot_and_hydraulic_stiffness(table3.linearization)
    assert kp < 1e-2 * kh                        # Table 3: a stiff end-chamber spring
    kp, kh = _pilot_and_hydraulic_stiffness(unstable.linearization)
    assert kp > kh


def test_stability_maps_agree():
    """Table 3 is stable over a map of operating points; the unstable design has both
    stable and unstable points; eigenvalue and Routh verdicts agree at every point."""
    grid = ([0.2, 0.5, 0.8], [5e-4, 1e-3, 1.5e-3], [5e6, 10e6, 15e6])
    smap = stability_map(ValveDesign.paper_optimum(), *grid)
    assert len(smap) == 27 and all(smap.solved)
    assert smap.all_stable and smap.all_agree
    json.dumps(smap.to_dict(), allow_nan=False)
    # the load orifices really set the load pressure (orifice equation)
    r = stability(ValveDesign.paper_optimum(), phi_frac=0.5, Qs=1e-3,
                  A_L1=smap.A_L1[13], A_L2=smap.A_L2[13])
    assert smap.load_pressure[13] == 10e6
    assert r.linearization.y0[m.S_PL1] == pytest.approx(10e6, rel=0.01)
    umap = stability_map(UNSTABLE, [0.5], [5e-4, 1e-3], [10e6])
    assert umap.stable == (True, False) and umap.all_agree


# ------------------------------------------------------------------ oscillation detection


def test_detect_decaying_sinusoid():
    t = np.linspace(0, 5, 5001)
    y = 3.0 + np.exp(-2 * t) * np.sin(2 * np.pi * 10 * t)
    r = detect_oscillation(t, y, 1.0)
    assert not r.oscillating
    # four windows over the analysed 4 s less one period (the moving-average detrend):
    # the first and last windows start 3/4 * 3.9 s apart, so the ratio is exp(-2 * 2.925)
    assert r.growth_ratio == pytest.approx(math.exp(-2.0 * 0.75 * 3.9), rel=0.05)
    assert r.frequency == pytest.approx(10.0, rel=0.01)


def test_detect_sustained_sinusoid():
    t = np.sort(np.random.default_rng(0).uniform(0, 2, 6000))   # uneven, like a solver
    y = 1e7 + 2e5 * np.sin(2 * np.pi * 37.0 * t + 0.3) + 1e5 * t   # on a drift
    r = detect_oscillation(t, y, 0.5)
    assert r.oscillating
    assert r.frequency == pytest.approx(37.0, rel=0.01)
    assert r.amplitude == pytest.approx(2e5, rel=0.02)


def test_detect_growing_and_step_and_ramp():
    t = np.linspace(0, 2, 4001)
    assert detect_oscillation(t, np.exp(t) * np.sin(2 * np.pi * 20 * t), 0.5).oscillating
    step = np.where(t < 0.3, 0.0, 1.0 - np.exp(-(t - 0.3) / 0.02))
    r = detect_oscillation(t, step, 0.6)
    assert not r.oscillating and r.frequency is None
    assert not detect_oscillation(t, 2.0 * t, 0.5).oscillating


def test_detect_input_errors():
    t = np.linspace(0, 1, 100)
    with pytest.raises(ParameterError, match="t_after"):
        detect_oscillation(t, t, 2.0)
    with pytest.raises(ParameterError):
        detect_oscillation(t[::-1], t, 0.5)
    with pytest.raises(ParameterError):
        detect_oscillation(t, t[:50], 0.5)
    with pytest.raises(ParameterError, match="samples"):
        detect_oscillation(t, t, 0.99)


def _simulate(lin, dx, t_end):
    """Integrate model.rhs from the equilibrium with the spool displaced by dx [m].

    With the model's friction switched off the bristle ``z`` is constant (``dz/dt =
    0``) and is held out of the integration (a state on which nothing depends makes
    scipy's difference Jacobian grow its step for that column without bound)."""
    from scipy.integrate import solve_ivp

    p, u = lin.p, lin.u
    y0 = lin.y0.copy()
    y0[m.S_X] += dx
    idx = m.active_states(p)  # no cylinders here: their states are inert
    if not p[m.P_ON_FRIC]:
        idx = idx[idx != m.S_Z]

    def f(t, yy):
        y = y0.copy()
        y[idx] = yy
        return m.rhs(y, p, u)[idx]

    sol = solve_ivp(f, (0.0, t_end), y0[idx], method="BDF", rtol=1e-6,
                    atol=1e-6 * m.STATE_SCALE[idx], t_eval=np.linspace(0.0, t_end, 4001))
    assert sol.status == 0, sol.message
    y = np.repeat(y0[:, None], sol.t.size, axis=1)
    y[idx] = sol.y
    return sol.t, y


def test_simulated_unstable_design_oscillates(unstable):
    """From 0.1 mm off equilibrium the growing mode (+96 1/s) reaches the end stops
    within ~0.05 s and the spool hunts from stop to stop: a limit cycle."""
    t, y = _simulate(unstable.linearization, 1e-4, 0.08)
    r = detect_oscillation(t, y[m.S_X], 0.05)
    assert r.oscillating
    x_stop = UNSTABLE.x_stop
    assert 0.5 * x_stop < r.amplitude < 1.3 * x_stop
    # near the linear mode's frequency (the stops stiffen the cycle somewhat)
    f_lin = unstable.eigenvalues[unstable.eigenvalues.real > 0][0].imag / (2 * math.pi)
    assert r.frequency == pytest.approx(abs(f_lin), rel=0.15)
    assert detect_oscillation(t, y[m.S_PL1], 0.05).oscillating


def test_simulated_table3_settles(table3):
    t, y = _simulate(table3.linearization, 3e-5, 0.08)
    assert not detect_oscillation(t, y[m.S_X], 0.04).oscillating
    assert not detect_oscillation(t, y[m.S_PL1], 0.04).oscillating


# ------------------------------------------------------------------ command line and figures


def test_cli_json_keys(capsys):
    assert main(["stability", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"stable", "eigenvalues", "routh_hurwitz_stable"} <= set(out)
    assert out["stable"] is True and out["routh_hurwitz_stable"] is True
    assert all(len(e) == 2 for e in out["eigenvalues"])


def test_cli_unstable_design_text(capsys):
    argv = ["stability"] + [a for k, v in UNSTABLE_SET.items() for a in ("--set", f"{k}={v}")]
    # interface.md: an unstable design exits 1 with one error line; the verdicts are
    # still printed on stdout for the engineer
    assert main(argv) == 1
    cap = capsys.readouterr()
    text = cap.out
    assert "eigenvalues:    UNSTABLE" in text and "Routh-Hurwitz:  UNSTABLE" in text
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "unstable" in err[0]


def test_cli_temperature_and_friction_alias(capsys):
    """``--temperature`` reaches the linearisation and the JSON; ``regularised`` is
    still accepted (alias of ``stuck``); a temperature outside [-30, 120] degC is bad
    input: exit 2, one error line naming it."""
    assert main(["stability", "--temperature", "80", "--friction", "regularised",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["temperature"] == 80.0 and out["friction"] == "stuck"
    assert out["neutral_modes"] == 1 and out["stable"] and out["agree"]
    assert out["states"][-1] == "z"
    assert main(["stability", "--temperature", "0"]) == 0
    assert "oil 0 degC" in capsys.readouterr().out
    assert main(["stability", "--temperature", "200"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "temperature" in err[0]


def test_cli_bad_phi_frac(capsys):
    assert main(["stability", "--phi-frac", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "phi_frac" in err[0]


def test_cli_map_and_figures(tmp_path, capsys):
    assert main(["stability", "--map", "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["map"]["all_agree"] is True and len(out["map"]["rows"]) == 45
    for f in out["figures"]:
        assert (tmp_path / f.split("/")[-1]).stat().st_size > 1000


def test_plots_svg_and_suffix(tmp_path, table3):
    from flowdivider.plots.stability_plots import plot_eigenvalues, plot_stability_map

    p = plot_eigenvalues([table3], tmp_path / "e.svg", color_by="Qs")
    assert p.read_text().lstrip().startswith("<?xml")
    smap = stability_map(None, [0.5], [1e-3], [10e6])
    assert plot_stability_map(smap, tmp_path / "m.png").stat().st_size > 1000
    with pytest.raises(ParameterError, match="png"):
        plot_eigenvalues(table3, tmp_path / "e.pdf")


def test_compiled_jacobian_is_the_central_difference_to_the_bit(table3):
    """``fast.jacobian_compiled`` is ``numerical_jacobian`` of ``rhs_compiled`` (the same
    arithmetic in one compiled call): equal to the bit at the Table 3 operating point
    and at a perturbed state; its dx/dt row is the closed form (dx/dt = v: 1 in the v
    column, exactly, since the difference of a linear function has no truncation
    error); bad steps are refused."""
    from flowdivider.simulation.fast import jacobian_compiled, rhs_compiled

    lin = table3.linearization
    steps = lin.rel_step * m.STATE_SCALE
    for y in (lin.y0, lin.y0 * (1 + 1e-3 * np.sin(np.arange(m.N_STATES)))):
        A = jacobian_compiled(y, lin.p, lin.u, steps)
        B = numerical_jacobian(lambda yy: rhs_compiled(yy, lin.p, lin.u), y, steps)
        assert np.array_equal(A, B)
        expect = np.zeros(m.N_STATES)
        expect[m.S_V] = 1.0
        assert np.allclose(A[m.S_X], expect, rtol=1e-9, atol=0)
    for bad in (np.zeros(m.N_STATES), -steps, steps[:-1], np.full(m.N_STATES, np.nan),
                np.full(m.N_STATES, np.inf)):
        with pytest.raises(ParameterError, match="steps must be positive"):
            jacobian_compiled(lin.y0, lin.p, lin.u, bad)
    # the compiled loops do not check bounds: short vectors are refused before them
    for name, args in (("y", (lin.y0[:3], lin.p, lin.u)), ("p", (lin.y0, lin.p[:5], lin.u)),
                       ("u", (lin.y0, lin.p, lin.u[:2]))):
        with pytest.raises(ParameterError, match=f"{name} must have shape"):
            jacobian_compiled(*args, steps)
        with pytest.raises(ParameterError, match=f"{name} must have shape"):
            rhs_compiled(*args)


def test_modal_verdicts_are_modal_stability_to_the_bit():
    """The optimiser's stability objective (``modal_verdicts``: the eigenvalues of many
    operating points in one LAPACK call) says what ``modal_stability`` of each point's
    sliding linearisation says, to the bit: least damping ratio, spectral abscissa,
    tolerance and verdict, at 0, 40 and 80 degC over designs spread through the
    optimiser's box, the unstable design included; a point's verdict does not depend on
    the other points in its call (reversed order, alone); a point whose Jacobian is not
    finite gets a message and leaves the others' verdicts as they were."""
    from flowdivider.analysis.stability import modal_verdicts
    from flowdivider.studies.objectives import DEFAULT_BOUNDS

    names = list(DEFAULT_BOUNDS)
    lo = np.array([DEFAULT_BOUNDS[n][0] for n in names])
    hi = np.array([DEFAULT_BOUNDS[n][1] for n in names])
    X = lo + (hi - lo) * np.random.default_rng(3).random((12, len(names)))
    designs = [ValveDesign.paper_optimum().with_values(**dict(zip(names, x, strict=True)))
               for x in X] + [UNSTABLE]
    for temp in (0.0, 40.0, 80.0):
        ops = [operating_point(d, temperature=temp) for d in designs]
        got = modal_verdicts(ops)
        assert modal_verdicts(ops[::-1])[::-1] == got
        for op, v in zip(ops, got, strict=True):
            ref = modal_stability(op.linearize(friction="sliding"))
            assert v.ok and v == modal_verdicts([op])[0]
            assert v.least_damping_ratio == float(np.min(ref.damping_ratios))
            assert v.spectral_abscissa == float(np.max(ref.eigenvalues.real))
            assert (v.stable, v.tol) == (ref.stable, ref.tol)
    assert not got[-1].stable and got[-1].spectral_abscissa > 0  # the unstable design
    assert any(v.stable for v in got)
    broken = OperatingPoint(p=ops[0].p, y=np.full(m.N_STATES, np.nan), u=ops[0].u)
    with_broken = modal_verdicts([ops[0], broken, ops[1]])
    assert with_broken[0] == got[0] and with_broken[2] == got[1]
    assert not with_broken[1].ok and not with_broken[1].stable
    assert "not finite" in with_broken[1].message


def test_nominal_point_from_a_batch_is_the_operating_point_to_the_bit():
    """A standard test's initial equilibrium in a batch (``BatchResult.initial``) is
    the nominal operating point the stability objective linearises at: ``nominal_point``
    returns ``operating_point``'s ``p``, ``u`` and ``y`` to the bit, at 40 and 0 degC,
    for designs across the optimiser's box; it returns None (and the objective solves
    the point itself) for the rig test (other hardware), for inputs a bit off, and for
    a state whose load pressures are not at ``PL_nom``."""
    from flowdivider.analysis.linearization import nominal_point
    from flowdivider.simulation import simulate_batch
    from flowdivider.studies.objectives import DEFAULT_BOUNDS

    names = list(DEFAULT_BOUNDS)
    lo = np.array([DEFAULT_BOUNDS[n][0] for n in names])
    hi = np.array([DEFAULT_BOUNDS[n][1] for n in names])
    X = lo + (hi - lo) * np.random.default_rng(4).random((10, len(names)))
    designs = [ValveDesign.paper_optimum().with_values(**dict(zip(names, x, strict=True)))
               for x in X]
    for temp in (40.0, 0.0):
        batch = simulate_batch(designs, standard_test(temperature=temp))
        assert all(ini is not None for ini in batch.initial)
        for d, (p, u, y) in zip(designs, batch.initial, strict=True):
            op, ref = nominal_point(d, p, u, y, temp), operating_point(d, temperature=temp)
            assert op is not None
            for a, b in ((op.p, ref.p), (op.u, ref.u), (op.y, ref.y)):
                assert np.array_equal(a, b)
    p, u, y = batch.initial[0]
    assert nominal_point(designs[0], p, u, y, 40.0) is None  # built at 0 degC
    assert nominal_point(designs[0], p, u * (1 + 1e-12), y, 0.0) is None
    y_off = np.array(y)
    y_off[m.S_PL1] *= 1 + 1e-6
    assert nominal_point(designs[0], p, u, y_off, 0.0) is None
    rig = simulate_batch(designs[:3], rig_test())
    assert all(nominal_point(d, *ini, 40.0) is None
               for d, ini in zip(designs[:3], rig.initial, strict=True))
