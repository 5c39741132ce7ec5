"""The analytic Jacobian (``model_jacobian``) and the derivatives of the physics
primitives it is built from.

Each ``*_slope`` is checked against closed forms an engineer can verify by hand (the
laminar and turbulent limits of the orifice, the chord of a circular segment, the
``1/R`` of a laminar resistance) and against central differences of its function;
the whole Jacobian against central differences of the Python ``model_eval`` at random
points of every regime (the same points as the sparsity test: effects on and off,
stops, both velocity signs, the bristle over its presliding range, cylinders, a
conventional divider).  Central differences with a relative step of 1e-6 carry a
truncation error ~1e-12 and a round-off ~1e-10 of an entry, so the tolerances below
(1e-6 of the largest scaled entry of a row) leave four decades of margin; a wrong
sign or a missing term is an O(1) error.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flowdivider import model
from flowdivider.design import ValveDesign
from flowdivider.model_jacobian import model_jacobian
from flowdivider.physics import (
    cylinder_friction,
    cylinder_friction_slope,
    lugre_bristle_rate,
    lugre_bristle_rate_slopes,
    notch_area,
    notch_area_slope,
    orifice_flow,
    orifice_flow_per_area,
    orifice_flow_slope,
    resistive_flow,
    resistive_flow_slope,
    stop_force,
    stop_force_slopes,
    stribeck_level,
    stribeck_level_slope,
)
from flowdivider.simulation import fast, rosenbrock
from test_fast_core import _random_model_points, _standard_setup, grouped_integrator


def _central(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


# ---------------------------------------------------------------- physics slopes
RHO, PCR, CDA = 870.0, 1e3, 0.61 * 2e-6


def test_orifice_slope_limits_by_hand():
    """Laminar limit at dp = 0: Q ~ Cd A sqrt(2/rho) dp / sqrt(p_cr), slope
    Cd A sqrt(2/rho/p_cr); turbulent limit: Q = Cd A sqrt(2 dp/rho), slope Q/(2 dp)."""
    assert orifice_flow_slope(CDA, 0.0, RHO, PCR) == pytest.approx(
        CDA * math.sqrt(2.0 / RHO / PCR), rel=1e-14)
    dp = 5e6  # 5000 p_cr: the regularisation is 1e-8 relative here
    q = CDA * math.sqrt(2.0 * dp / RHO)
    assert orifice_flow_slope(CDA, dp, RHO, PCR) == pytest.approx(q / (2.0 * dp), rel=1e-6)
    assert orifice_flow_per_area(dp, RHO, PCR) * CDA == pytest.approx(
        orifice_flow(CDA, dp, RHO, PCR), rel=1e-15)


@given(st.floats(-2e7, 2e7))
def test_orifice_slope_is_the_derivative(dp):
    h = 1e-6 * max(abs(dp), PCR)
    num = _central(lambda d: orifice_flow(CDA, d, RHO, PCR), dp, h)
    assert orifice_flow_slope(CDA, dp, RHO, PCR) == pytest.approx(num, rel=1e-7)


def test_notch_slope_is_the_chord_width():
    """d(area)/d(depth) of a circular segment is its chord, 2 sqrt(R^2 - (R - h)^2): half
    uncovered (h = R) the chord is the diameter; shut and saturated, no growth."""
    R, n = 1.5e-3, 2.0
    assert notch_area_slope(R * (1 - 1e-12), R, n) == pytest.approx(n * 2.0 * R, rel=1e-9)
    h = 0.3 * R
    assert notch_area_slope(h, R, n) == pytest.approx(
        n * 2.0 * math.sqrt(R * R - (R - h) ** 2), rel=1e-14)
    assert notch_area_slope(-1e-4, R, n) == 0.0 and notch_area_slope(2 * R, R, n) == 0.0


@given(st.floats(0.01, 0.99))
def test_notch_slope_is_the_derivative(F):
    R, n = 1.5e-3, 3.0
    num = _central(lambda h: notch_area(h, R, n, 1e-9), F * R, 1e-7 * R)
    assert notch_area_slope(F * R, R, n) == pytest.approx(num, rel=1e-6)


@given(st.floats(-2e7, 2e7), st.floats(0.0, 1e16))
def test_resistive_slope_is_the_derivative(dp, k):
    R = 1e11  # Pa s/m^3: a groove of the nominal bridge
    assert resistive_flow_slope(0.0, R, k) == pytest.approx(1.0 / R, rel=1e-15)
    q = resistive_flow(dp, R, k)  # the inverse of d(dp)/dQ = R + 2 k |Q|
    assert resistive_flow_slope(dp, R, k) == pytest.approx(1.0 / (R + 2 * k * abs(q)),
                                                           rel=1e-9)
    h = 1e-6 * max(abs(dp), 1.0)
    num = _central(lambda d: resistive_flow(d, R, k), dp, h)
    assert resistive_flow_slope(dp, R, k) == pytest.approx(num, rel=1e-6)


@given(st.floats(-0.05, 0.05), st.floats(-2.0, 2.0))
def test_friction_slopes_are_the_derivatives(v, zf):
    Fc, Fs, vs, s0, ve = 20.0, 30.0, 1e-3, 1e7, 1e-9
    z = zf * Fs / s0
    g = stribeck_level(v, Fc, Fs, vs)
    hv = 1e-6 * max(abs(v), 1e-4)
    dg = stribeck_level_slope(v, Fc, Fs, vs)
    assert dg == pytest.approx(_central(lambda w: stribeck_level(w, Fc, Fs, vs), v, hv),
                               rel=1e-6, abs=1e-9 * Fs / vs)
    dzv, dzz = lugre_bristle_rate_slopes(v, z, g, dg, s0, ve)
    def rate(w, zz):
        return lugre_bristle_rate(w, zz, stribeck_level(w, Fc, Fs, vs), s0, ve)
    if abs(v) > 1e-6:  # |v|_eps bends over 1e-9 m/s: differences need |v| >> h there
        assert dzv == pytest.approx(_central(lambda w: rate(w, z), v, hv), rel=1e-5,
                                    abs=1e-9)
    assert dzz == pytest.approx(_central(lambda zz: rate(v, zz), z, 1e-6 * Fs / s0),
                                rel=1e-6, abs=1e-6)


@given(st.floats(-2e-3, 2e-3), st.floats(-0.1, 0.1))
def test_stop_and_cylinder_slopes_are_the_derivatives(x, v):
    xs, k, c, eps = 1e-3, 1e8, 1e3, 1e-6
    fx, fv = stop_force_slopes(x, v, xs, k, c, eps)
    assert fx == pytest.approx(_central(lambda q: stop_force(q, v, xs, k, c, eps), x, 1e-10),
                               rel=1e-5, abs=1e-6 * k)
    assert fv == pytest.approx(_central(lambda w: stop_force(x, w, xs, k, c, eps), v, 1e-6),
                               rel=1e-6, abs=1e-9 * c)
    B, Fcc, vc = 300.0, 200.0, 1e-3
    assert cylinder_friction_slope(v, B, Fcc, vc) == pytest.approx(
        _central(lambda w: cylinder_friction(w, B, Fcc, vc), v, 1e-9), rel=1e-5)


# ---------------------------------------------------------------- the model's Jacobian
def _scaled_difference_jacobian(y, p, u, steps=None):
    """Central differences of the Python model, scaled: ``J_ij s_j / s_i`` (``steps``:
    the absolute step per state, default 1e-6 of the state or its scale)."""
    S = model.STATE_SCALE
    J = np.empty((model.N_STATES, model.N_STATES))
    for j in range(model.N_STATES):
        h = 1e-6 * max(abs(y[j]), S[j]) if steps is None else steps[j]
        a, b = y.copy(), y.copy()
        a[j] += h
        b[j] -= h
        J[:, j] = (model.rhs(a, p, u) - model.rhs(b, p, u)) / (2.0 * h)
    return J * S[None, :] / S[:, None]


def _near_a_kink(y, p):
    """Points where a difference straddles a clip of ``model_eval`` (the notch at its
    edges) or a smoothing narrower than a hundred steps (the bristle rate's |v| over
    1e-9 m/s; a cylinder's end stop over 1e-5 m, where the travel's step is 1e-7 m):
    one-sided slopes differ at a clip, and a difference is not accurate there."""
    F1 = (p[model.P_H0] + y[model.S_X]) / p[model.P_RN]
    F2 = (p[model.P_H0] - y[model.S_X]) / p[model.P_RN]
    half = 0.5 * p[model.P_STROKE]
    ys = y[[model.S_Y1, model.S_Y2]] - (half - p[model.P_YC0])
    cyl = p[model.P_AC1] > 0 and np.min(np.abs(np.abs(ys) - half)) < 100 * model.EPS_CSTOP
    return (min(abs(F1), abs(F1 - 1), abs(F2), abs(F2 - 1)) < 1e-4
            or abs(y[model.S_V]) < 1e-6 or cyl)


def test_model_jacobian_matches_central_differences_everywhere():
    S = model.STATE_SCALE
    checked = 0
    for y, p, u in _random_model_points(11, 300):
        if _near_a_kink(y, p):
            continue
        J = np.empty((model.N_STATES, model.N_STATES))
        model_jacobian(y, p, u, J)
        Ja = J * S[None, :] / S[:, None]
        Jn = _scaled_difference_jacobian(y, p, u)
        row = np.maximum(np.abs(Jn).max(axis=1, keepdims=True), 1e-300)
        err = np.abs(Ja - Jn) / row
        # a piston's rows see its end stop's force, k ramp(y) with k = 1e9 N/m, whose
        # ramp far from the stop cancels to ~1e-17 m: 1e-8 N of round-off over the
        # travel's step 1e-7 m puts ~1e-5 of noise into the differences (not into the
        # analytic slope), so those two rows get 1e-4
        err[[model.S_YD1, model.S_YD2]] *= 1e-2
        assert err.max() < 1e-6, (np.unravel_index(err.argmax(), err.shape), err.max())
        # exact zeros outside the structural pattern (the block elimination relies on it)
        assert not np.any(J[~model.JAC_PATTERN])
        checked += 1
    assert checked > 250


@numba.njit(cache=True)
def _compiled_jacobian(y, p, u):
    J = np.empty((model.N_STATES, model.N_STATES))
    fast.model_jac(0.0, y, p, u, np.empty(model.N_OUTPUTS), J)
    return J


def test_compiled_jacobian_equals_python_jacobian():
    """The integrator's ``model_jac`` is ``model_jacobian`` compiled: the same numbers to
    a few ulp (numba may contract a product into a fused multiply-add)."""
    compiled = _compiled_jacobian
    for y, p, u in _random_model_points(5, 30):
        J = np.empty((model.N_STATES, model.N_STATES))
        model_jacobian(y, p, u, J)
        np.testing.assert_allclose(compiled(y, p, u), J, rtol=1e-13, atol=0.0)


def test_analytic_jacobian_integrates_like_the_difference_one():
    """Rodas5P with the exact Jacobian against the same method with the grouped forward
    difference (accurate to ~sqrt(eps)): the same run within the integrator's own
    error (rtol 1e-6), the step pattern within a few steps, a third of the model
    calls."""
    grouped = grouped_integrator()
    s = _standard_setup(ValveDesign())
    kw = dict(atol=fast.DEFAULT_ATOL, jscale=model.STATE_SCALE)
    a = rosenbrock.integrate(fast.MODEL_INTEGRATOR, s["y0"], s["p"], s["segs"], s["t_out"],
                             **kw)
    b = rosenbrock.integrate(grouped, s["y0"], s["p"], s["segs"], s["t_out"], **kw)
    assert a.ok and b.ok
    assert abs(a.n_steps - b.n_steps) <= 0.05 * b.n_steps
    dev = np.abs(a.Y - b.Y) / (fast.DEFAULT_ATOL + 1e-6 * np.abs(b.Y))
    assert dev.max() < 10.0  # within ten tolerance units of each other
    assert a.n_fev < 0.6 * b.n_fev


def _edge_points():
    """The regimes the random points never reach, built on purpose: a spool with no
    friction level at all (``F_c = F_s = 0``, no seals: LuGre's ``g = 0``, the force is
    0 whatever ``z``), a spool pressed far past its stop into the end chamber's volume
    floor (``V_b`` clipped), one cylinder only, and a stuck spool (``|v| < v_eps``:
    its differences need a step far below ``v_eps``).  ``(name, y, p, u, steps)``."""
    from dataclasses import replace

    d = ValveDesign()
    y, p, u = next(iter(_random_model_points(3, 1)))
    p = model.build_params(d)
    p[model.P_DF2] = 0.0
    u = np.array([1e-3, 0.5, 2e-6, 2e-6, 0.0, 0.0, 0.0, 0.0])
    y = np.zeros(model.N_STATES)
    y[model.S_PS:model.S_PB2 + 1] = (8e6, 6e6, 6.1e6, 4e6, 4.1e6, 7e6, 7.1e6)
    y[model.S_X], y[model.S_V], y[model.S_Z] = 2e-4, 3e-3, 1e-7
    S = model.STATE_SCALE
    default = 1e-6 * np.maximum(np.abs(y), S)
    pts = []
    p0 = model.build_params(replace(d, F_c=0.0, F_s=0.0, shaft_ends=0))
    assert p0[model.P_FC] + p0[model.P_FSEAL] == 0.0
    pts.append(("no friction level", y.copy(), p0, u, None))
    yv = y.copy()
    yv[model.S_X] = 1.5 * p[model.P_VB0] / p[model.P_AE1]  # far past the stop
    pts.append(("volume floor", yv, p, u, None))
    p1 = model.set_cylinders(p, A_c=(1e-3, 1.2e-3), mass=(50.0, 60.0), B=(100.0, 80.0),
                             F_c=(50.0, 40.0), stroke=0.5, y0=0.01)
    p1[model.P_AC2] = 0.0
    y1 = y.copy()
    y1[model.S_Y1], y1[model.S_YD1] = 0.1, 0.05
    pts.append(("one cylinder", y1, p1, u, None))
    ys = y.copy()
    ys[model.S_V] = 3e-10  # stuck: below v_eps = 1e-9 m/s
    st = default.copy()
    st[model.S_V] = 1e-13  # for the friction rows' v column only (see the test)
    pts.append(("stuck", ys, p, u, st))
    return pts


def _worst(Ja, Jn):
    """The largest difference of each entry over its row's largest scaled entry, the
    pistons' rows weighted by 1e-2 (their stop's round-off, see the random test)."""
    row = np.maximum(np.abs(Jn).max(axis=1, keepdims=True), 1e-300)
    err = np.abs(Ja - Jn) / row
    err[[model.S_YD1, model.S_YD2]] *= 1e-2
    return np.unravel_index(err.argmax(), err.shape), err.max()


@pytest.mark.parametrize("case", range(4))
def test_model_jacobian_in_the_regimes_random_points_miss(case):
    name, y, p, u, steps = _edge_points()[case]
    S = model.STATE_SCALE
    J = np.empty((model.N_STATES, model.N_STATES))
    model_jacobian(y, p, u, J)
    Ja = J * S[None, :] / S[:, None]
    Jn = _scaled_difference_jacobian(y, p, u)
    if steps is not None:  # stuck: |v|_eps bends over 1e-9 m/s, so the friction rows'
        # v column needs a step far below it (the other rows are linear in v, and a
        # step that small would only add round-off to them)
        fine = _scaled_difference_jacobian(y, p, u, steps)
        Jn[[model.S_V, model.S_Z], model.S_V] = fine[[model.S_V, model.S_Z], model.S_V]
    where, worst = _worst(Ja, Jn)
    assert worst < 1e-6, (name, where, worst)
    assert not np.any(J[~model.JAC_PATTERN])
    if name == "no friction level":
        assert J[model.S_V, model.S_Z] == 0.0 and J[model.S_Z, model.S_Z] == 0.0
    if name == "volume floor":
        assert J[model.S_PB1, model.S_X] == 0.0 or J[model.S_PB2, model.S_X] == 0.0
