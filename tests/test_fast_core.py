"""The compiled core: the generic Rosenbrock integrator, Rodas5P
(``simulation.rosenbrock``), the valve binding (``simulation.fast``), the compiled
Newton (``simulation._newton``) and the one input interpolator and equilibrium
residual they share with the Python paths.

1. The integrator on stiff problems with known solutions (Robertson, van der Pol with
   mu = 1000, a stiff linear system against the matrix exponential, stiff linear
   tracking of ramps and steps through segments, explicit time dependence), each with
   its own small compiled right-hand side through :func:`rosenbrock.make_integrator`.
2. Failures are reported with a named status and a time, never as silent NaN.
3. The valve model: the compiled right-hand side equals the Python ``model.rhs``;
   ``run_fast`` agrees with scipy's ``solve_ivp`` on ``model.rhs`` for the standard
   A_L1 step; the batch equals the single runs; the compiled equilibrium equals
   ``steady.static_equilibrium`` and both solve the one residual
   ``steady.equilibrium_residual``; the one interpolator ``signals.interp_inputs``
   gives bitwise the same inputs compiled and in Python.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numba
import numpy as np
import pytest
import scipy.linalg
from numba.extending import register_jitable
from scipy.integrate import solve_ivp

from flowdivider import model, sizing, steady
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.scenarios import signals as inputs
from flowdivider.scenarios.signals import Segment
from flowdivider.simulation import _newton, _outputs, fast, rosenbrock
from flowdivider.simulation._jit import source_key
from flowdivider.simulation.rosenbrock import STATUS_MESSAGES, Status

# ---------------------------------------------------------------- small test problems
# One compiled right-hand side serves every small problem (selected by p[0]), so the
# tests compile one extra integrator, not six.
ROBERTSON, VDP, LINEAR, TRACKING, EXPLICIT_T, BLOWUP = range(6)


@register_jitable
def _problems(t, y, p, u, out, dy):
    kind = int(p[0])
    if kind == ROBERTSON:
        dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2]
        dy[2] = 3e7 * y[1] * y[1]
        dy[1] = -dy[0] - dy[2]
    elif kind == VDP:  # x'' - mu (1 - x^2) x' + x = 0
        dy[0] = y[1]
        dy[1] = p[1] * (1.0 - y[0] * y[0]) * y[1] - y[0]
    elif kind == LINEAR:  # y' = A y, A row-major in p[1:]
        n = y.size
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += p[1 + i * n + j] * y[j]
            dy[i] = s
    elif kind == TRACKING:  # y' = -k (y - g(t)), g = u0 + u1 from the input table
        dy[0] = -p[1] * (y[0] - (u[0] + u[1]))
    elif kind == EXPLICIT_T:
        dy[0] = -p[1] * (y[0] - math.sin(t)) + math.cos(t)
    else:  # BLOWUP
        dy[0] = y[0] * y[0]


_BASE = rosenbrock.make_integrator(_problems, 1, 0, name="test problems",
                                   key=source_key([__file__]))


def _integ(n_states: int, n_inputs: int = 0, time_dependent: bool = False):
    return dataclasses.replace(_BASE, n_states=n_states, n_inputs=n_inputs,
                               time_dependent=time_dependent)


def _plain(t0: float, t1: float, n_inputs: int = 0) -> list[Segment]:
    return [Segment(t0, t1, np.array([t0, t1]), np.zeros((2, n_inputs)))]


def test_robertson_at_t40_matches_hairer_wanner():
    """Robertson's chemical kinetics (Hairer & Wanner II, Sec. IV.1 and IV.10), y(40).

    t = 40 is the classical output point of Hairer & Wanner's experiments; the values
    commonly quoted there are y = (0.7158270687, 0.9185534765e-5, 0.2841637457).  The
    14-digit reference used here is scipy's Radau IIA with the analytic Jacobian at
    rtol = 1e-13 (identical at 1e-11), consistent with those digits.  At rtol = 1e-9
    the global error of an order-4 method is of the order of the tolerance times a
    modest amplification (observed 2e-10 for y2); 1e-8 relative leaves room.
    """
    ref = np.array([7.1582706871941e-01, 9.1855347645578e-06, 2.8416374574583e-01])
    r = rosenbrock.integrate(_integ(3), [1.0, 0.0, 0.0], [ROBERTSON], _plain(0.0, 40.0),
                         [0.0, 40.0], rtol=1e-9, atol=[1e-12, 1e-16, 1e-12])
    assert r.status == 0, r.message
    np.testing.assert_allclose(r.Y[-1], ref, rtol=1e-8)
    assert r.n_steps < 5000
    np.testing.assert_allclose(r.Y[0], [1.0, 0.0, 0.0])
    # mass is conserved by the method exactly up to roundoff (linear invariant)
    assert abs(r.Y[-1].sum() - 1.0) < 1e-12


def test_van_der_pol_mu1000_period_matches_asymptotics():
    """Relaxation oscillation of van der Pol's equation, mu = 1000 (Hairer & Wanner II, IV.1).

    Period (Dorodnitsyn 1947; see Grasman, *Asymptotic Methods for Relaxation
    Oscillations and Applications*, 1987, ch. 2):
    T = (3 - 2 ln 2) mu + 3 a mu^(-1/3) - (2/3) ln(mu)/mu + O(1/mu), a = 2.338107
    (minus the first zero of Ai), i.e. T = 1614.403 for mu = 1000; the neglected
    O(1/mu) term is ~1e-3 (observed: the converged period is 1614.4011, 1.3e-3 below).
    The period is measured between two downward crossings of y1 = 1.5, on the slow
    branch where |y1'| ~ 1e-3 so the crossing time is well defined (a y1 error of 1e-7
    moves it by 1e-4), interpolated linearly between
    dense outputs 0.01 apart (curvature error < 1e-6).  Tolerance 0.005: 3e-6 relative.
    """
    mu = 1000.0
    a = 2.338107410459767
    T_asym = (3.0 - 2.0 * math.log(2.0)) * mu + 3.0 * a * mu ** (-1.0 / 3.0) \
        - 2.0 / 3.0 * math.log(mu) / mu
    t_out = np.arange(0.0, 2500.0 + 1e-9, 0.01)
    r = rosenbrock.integrate(_integ(2), [2.0, 0.0], [VDP, mu], _plain(0.0, 2500.0), t_out,
                         rtol=1e-9, atol=1e-9)
    assert r.status == 0, r.message
    y = r.Y[:, 0] - 1.5
    k = np.nonzero((y[:-1] > 0) & (y[1:] <= 0))[0]
    tc = t_out[k] + y[k] / (y[k] - y[k + 1]) * (t_out[k + 1] - t_out[k])
    assert tc.size >= 2
    assert np.diff(tc)[0] == pytest.approx(T_asym, abs=0.005)
    assert r.n_steps < 20_000  # an explicit method would need ~ mu * T steps


def test_linear_stiff_system_matches_matrix_exponential():
    """y' = A y with eigenvalues -1, -1e3, -1e6 and -2 +- 50i (non-normal A).

    Exact solution ``expm(A t) y0`` (scipy.linalg.expm, accurate to ~1e-14).  4001
    output times in [0, 2], more than the steps taken, so most come from the dense
    output.  rtol = 1e-7 gives a global error of ~5e-8 of max|y| (observed); bound 5e-7.
    (Tighter rtol works too but costs rejected steps: the forward-difference Jacobian
    of this non-normal, 1e6-stiff matrix is only good to ~1e-8 relative.)
    """
    rng = np.random.default_rng(7)
    S = np.eye(5) + 0.3 * rng.standard_normal((5, 5))
    D = np.zeros((5, 5))
    D[0, 0], D[1, 1], D[2, 2] = -1.0, -1e3, -1e6
    D[3:, 3:] = [[-2.0, 50.0], [-50.0, -2.0]]
    A = S @ D @ np.linalg.inv(S)
    y0 = np.array([1.0, -0.5, 0.25, 2.0, 1.0])
    t_out = np.linspace(0.0, 2.0, 4001)
    r = rosenbrock.integrate(_integ(5), y0, np.r_[LINEAR, A.ravel()], _plain(0.0, 2.0), t_out,
                         rtol=1e-7, atol=1e-10, jscale=1.0)
    assert r.status == 0, r.message
    exact = np.array([scipy.linalg.expm(A * t) @ y0 for t in t_out])
    scale = np.abs(exact).max()
    assert np.abs(r.Y - exact).max() < 5e-7 * scale
    assert r.n_steps < t_out.size


def _tracking_exact(t, k, y0, pieces):
    """Exact solution of y' = -k (y - g) with g piecewise linear (pieces of (t0, t1, g0, b))."""
    out = np.empty_like(t)
    y = y0
    for t0, t1, g0, b in pieces:
        c = y - g0 + b / k
        sel = (t >= t0) & (t <= t1)
        out[sel] = g0 + b * (t[sel] - t0) - b / k + c * np.exp(-k * (t[sel] - t0))
        y = g0 + b * (t1 - t0) - b / k + c * math.exp(-k * (t1 - t0))
    return out


def test_tracking_ramp_and_step_through_segments():
    """y' = -k (y - g(t)) with g a ramp on [0.2, 0.6] plus a jump of 2 at 0.8, k = 1e3.

    Exact: on each linear piece g = g0 + b (t - t0), y = g - b/k + C e^(-k (t - t0)).
    The jump makes two segments (restart at 0.8); the ramp's knots inside the first
    segment are steps never crossed, and ``df/dt`` is the ramp's slope.  rtol = 1e-8
    with |y| ~ 1-3: errors ~1e-8, bound 1e-6.  The output on the jump (t = 0.8) is the
    end of the earlier segment.
    """
    k = 1e3
    sig = [inputs.Ramp(0.2, 0.6, 0.0, 1.0), inputs.Step(0.8, 0.0, 2.0)]
    segs = inputs.segments(sig, 1.2)
    assert len(segs) == 2
    t_out = np.unique(np.r_[np.linspace(0.0, 1.2, 241), 0.8])
    r = rosenbrock.integrate(_integ(1, 2), [0.5], [TRACKING, k], segs, t_out, rtol=1e-8,
                         atol=1e-10)
    assert r.status == 0, r.message
    pieces = [(0.0, 0.2, 0.0, 0.0), (0.2, 0.6, 0.0, 2.5), (0.6, 0.8, 1.0, 0.0),
              (0.8, 1.2, 3.0, 0.0)]
    exact = _tracking_exact(t_out, k, 0.5, pieces)
    at_jump = np.searchsorted(t_out, 0.8)
    exact[at_jump] = _tracking_exact(np.array([0.8]), k, 0.5, pieces[:3])[0]
    assert np.abs(r.Y[:, 0] - exact).max() < 1e-6


def test_explicit_time_dependence():
    """y' = -50 (y - sin t) + cos t, y(0) = 1: exactly y = sin t + e^(-50 t).

    ``time_dependent=True`` makes the kernel form ``df/dt`` at every step.
    rtol 1e-8: errors ~1e-8; bound 1e-6.
    """
    t_out = np.linspace(0.0, 3.0, 301)
    r = rosenbrock.integrate(_integ(1, 0, True), [1.0], [EXPLICIT_T, 50.0], _plain(0.0, 3.0),
                         t_out, rtol=1e-8, atol=1e-10)
    assert r.status == 0, r.message
    assert np.abs(r.Y[:, 0] - (np.sin(t_out) + np.exp(-50.0 * t_out))).max() < 1e-6


def test_tighter_tolerance_gives_smaller_error():
    """Tolerance proportionality on the linear system: 1000x tighter rtol, >= 100x smaller error."""
    A = np.diag([-1.0, -10.0, -1e3, -1e4, -1e5])
    y0 = np.ones(5)
    t_out = np.linspace(0.0, 1.0, 51)
    exact = np.exp(np.outer(t_out, np.diag(A))) * y0
    errs = []
    for rtol in (1e-5, 1e-8):
        r = rosenbrock.integrate(_integ(5), y0, np.r_[LINEAR, A.ravel()], _plain(0.0, 1.0),
                             t_out, rtol=rtol, atol=rtol * 1e-3, jscale=1.0)
        errs.append(np.abs(r.Y - exact).max())
    assert errs[1] < errs[0] / 100


# ---------------------------------------------------------------- failures


def test_blow_up_is_reported_with_its_time():
    """y' = y^2, y(0) = 1 blows up at t = 1 (y = 1/(1-t)): a status, the time, NaN only after."""
    t_out = np.linspace(0.0, 2.0, 201)
    r = rosenbrock.integrate(_integ(1), [1.0], [BLOWUP], _plain(0.0, 2.0), t_out, rtol=1e-8,
                         atol=1e-10)
    assert r.status in (Status.UNDERFLOW, Status.NONFINITE)
    assert r.message.startswith(STATUS_MESSAGES[Status(r.status)])
    assert abs(r.t_fail - 1.0) < 1e-3
    assert f"t = {r.t_fail:.9g} s" in r.message
    before = t_out < 0.99
    np.testing.assert_allclose(r.Y[before, 0], 1.0 / (1.0 - t_out[before]), rtol=1e-6)
    assert np.all(np.isnan(r.Y[t_out > 1.0, 0]))


def test_too_many_steps_is_reported(standard):
    r = fast.run_fast(standard["y0"], standard["p"], standard["segs"], standard["t_out"],
                      max_steps=20)
    assert r.status == Status.MAX_STEPS
    assert "too many steps" in r.message and "t = " in r.message
    assert 0.0 <= r.t_fail < 1.0
    assert r.n_steps + r.n_rejected == 20


def test_status_codes_are_named_and_map_to_their_messages():
    """Every status code is a :class:`Status` member with a module-level int twin (what
    the kernels compare against), and :func:`rosenbrock.status_message` starts with its
    :data:`STATUS_MESSAGES` text, then names the time of a failure (and the step size of
    an underflow, the limit of a step budget)."""
    assert [int(s) for s in Status] == [0, 1, 2, 3]
    assert set(STATUS_MESSAGES) == set(Status)
    twins = {"OK": rosenbrock.ST_OK, "UNDERFLOW": rosenbrock.ST_UNDERFLOW,
             "MAX_STEPS": rosenbrock.ST_MAX_STEPS, "NONFINITE": rosenbrock.ST_NONFINITE}
    for name, code in twins.items():
        assert type(code) is int and Status[name] == code
        assert fast.__dict__[f"ST_{name}"] == code  # still importable from fast
    assert rosenbrock.status_message(Status.OK, 0.25, 1e-9, 20) == "ok"
    for st in (Status.UNDERFLOW, Status.MAX_STEPS, Status.NONFINITE):
        msg = rosenbrock.status_message(st, 0.25, 1e-9, 20)
        assert msg.startswith(STATUS_MESSAGES[st]) and msg.endswith("at t = 0.25 s")
    assert "h = 1e-09 s" in rosenbrock.status_message(Status.UNDERFLOW, 0.25, 1e-9, 20)
    assert "max_steps = 20" in rosenbrock.status_message(Status.MAX_STEPS, 0.25, 1e-9, 20)
    assert rosenbrock.status_message(7, 0.25) == "failure code 7 at t = 0.25 s"


def test_bad_arguments_raise_parameter_error(standard):
    s = standard
    with pytest.raises(ParameterError, match="t_out"):
        fast.run_fast(s["y0"], s["p"], s["segs"], np.array([0.0, 2.0]))
    with pytest.raises(ParameterError, match="contiguous"):
        fast.run_fast(s["y0"], s["p"], s["segs"][::-1], s["t_out"])
    with pytest.raises(ParameterError, match="atol"):
        fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"], atol=-1.0)
    with pytest.raises(ParameterError, match="parameters"):
        fast.run_fast(s["y0"], s["p"][:5], s["segs"], s["t_out"])


# ---------------------------------------------------------------- the valve model


@pytest.fixture(scope="module")
def standard():
    """The standard test: nominal design, Qs = 1e-3, phi_frac = 0.5, A_L1 step at 0.4 s."""
    return _standard_setup(ValveDesign())


def _standard_setup(d):
    s = sizing.size_design(d)
    p = model.build_params(d, sizing=s)
    u0 = np.array([1e-3, 0.5, s.A_L, s.A_L, 0.0, 0.0, 0.0, 0.0])
    u1 = u0.copy()
    u1[model.U_AL1] = s.A_L_step
    y0 = steady.static_equilibrium(p, u0)
    sig = [inputs.Constant(1e-3), inputs.Constant(0.5), inputs.Step(0.4, s.A_L, s.A_L_step),
           inputs.Constant(s.A_L), inputs.Constant(0.0), inputs.Constant(0.0),
           inputs.Constant(0.0), inputs.Constant(0.0)]
    segs = inputs.segments(sig, 1.0)
    t_out = np.linspace(0.0, 1.0, 1001)
    U = np.where((t_out <= 0.4)[:, None], u0, u1)  # boundary: end of the earlier segment
    return {"design": d, "sizing": s, "p": p, "u0": u0, "u1": u1, "y0": y0, "segs": segs,
            "t_out": t_out, "U": U}


def _load_flows(Y, p, U):
    o = model.outputs_series(Y, p, U)
    return o[:, [model.O_QL1, model.O_QL2]]


def _scipy_reference(s, method):
    # the (absent) cylinders' inert states held out, as the reference backend does
    # (model.active_states: scipy's difference Jacobian misjudges a column that never
    # changes)
    idx = model.active_states(s["p"])
    Y = np.tile(s["y0"], (s["t_out"].size, 1))
    y = s["y0"].copy()

    def f(t, yy, u):
        full = y.copy()
        full[idx] = yy
        return model.rhs(full, s["p"], u)[idx]

    for seg, u in zip(s["segs"], (s["u0"], s["u1"]), strict=True):
        sel = (s["t_out"] >= seg.t0) & (s["t_out"] <= seg.t1)
        sol = solve_ivp(lambda t, yy, u=u: f(t, yy, u), (seg.t0, seg.t1), y[idx],
                        method=method, rtol=1e-8, atol=1e-8 * model.STATE_SCALE[idx],
                        t_eval=s["t_out"][sel])
        assert sol.status == 0, sol.message
        Y[np.ix_(sel, idx)] = sol.y.T
        y[idx] = sol.y[:, -1]
    return Y


def _random_model_points(seed: int, n: int):
    """``n`` random ``(y, p, u)``: every parameter of Table 3 scaled by 0.7-1.3, the
    effects switched on and off at random, states over the stroke and 0-25 MPa, the
    bristle over its presliding range, inputs around the nominal point."""
    rng = np.random.default_rng(seed)
    d = ValveDesign()
    s = sizing.size_design(d)
    p0 = model.build_params(d, sizing=s)
    flags = [model.P_ON_FLOW, model.P_ON_FRIC, model.P_ON_LEAK, model.P_ON_DAMP,
             model.P_ON_STOPS]
    for _ in range(n):
        p = p0 * rng.uniform(0.7, 1.3, p0.size)
        p[flags] = rng.integers(0, 2, len(flags))
        y = np.empty(model.N_STATES)
        y[model.S_X] = rng.uniform(-1.3, 1.3) * d.x_stop
        y[model.S_V] = rng.uniform(-0.05, 0.05)
        y[model.S_PS:model.S_PB2 + 1] = rng.uniform(0.0, 25e6, 7)
        y[[model.S_PC1, model.S_PC2]] = rng.uniform(0.0, 25e6, 2)
        y[model.S_Z] = rng.uniform(-2.0, 2.0) * d.F_s / d.sigma0  # presliding range
        u = np.array([rng.uniform(2e-4, 2e-3), rng.uniform(0.0, 1.0),
                      s.A_L * rng.uniform(0.5, 2.0), s.A_L * rng.uniform(0.5, 2.0),
                      rng.uniform(0.0, 5e6), rng.uniform(0.0, 5e6),
                      rng.uniform(0.0, 3e4), rng.uniform(0.0, 3e4)])
        p[model.P_ON_BRIDGE] = rng.integers(0, 2)  # the conventional divider too
        p[model.P_DF2] = rng.uniform(-0.02, 0.02)  # a sensing channel off its place
        y[model.S_Y1:] = 0.0
        if rng.random() < 0.5:  # half the points with a cylinder on each outlet
            p = model.set_cylinders(p, A_c=tuple(rng.uniform(5e-4, 3e-3, 2)),
                                    mass=tuple(rng.uniform(10.0, 1e3, 2)),
                                    B=tuple(rng.uniform(0.0, 1e3, 2)),
                                    F_c=tuple(rng.uniform(0.0, 500.0, 2)),
                                    stroke=0.5, y0=0.01)
            y[[model.S_Y1, model.S_Y2]] = rng.uniform(-0.05, 0.55, 2)  # stops included
            y[[model.S_YD1, model.S_YD2]] = rng.uniform(-0.5, 0.5, 2)
        yield y, p, u


def test_compiled_rhs_equals_python_rhs():
    """The fast backend's right-hand side is ``model.model_eval`` compiled: the same numbers.

    Random states (spool beyond the stops included, both velocity signs), random
    designs (every parameter scaled by 0.7-1.3, effects switched on and off at random)
    and inputs.  Differences are only roundoff of the same operations (libm against
    numpy's scalar functions), so 1e-12 relative to the largest term of each equation
    (|dy| where no cancellation, else its flow-or-force scale) is ample.
    """
    worst = 0.0
    for y, p, u in _random_model_points(2024, 300):
        ref = model.rhs(y, p, u)
        got = fast.rhs_compiled(y, p, u)
        # scale of each equation: beta/V * Qs for pressures, |dy| otherwise
        scale = np.abs(ref).copy()
        scale[model.S_PS:model.S_PB2 + 1] = np.maximum(
            scale[model.S_PS:model.S_PB2 + 1], p[model.P_BETA] / p[model.P_VA] * u[0])
        scale = np.maximum(scale, 1e-300)
        worst = max(worst, float(np.max(np.abs(got - ref) / scale)))
    assert worst < 1e-12


def test_standard_step_matches_scipy_radau(standard):
    """``run_fast`` against ``solve_ivp`` (Radau IIA, rtol 1e-8, atol 1e-8 STATE_SCALE) on
    the Python ``model.rhs`` for the standard A_L1 step: load flows within 0.1 % of Qs
    at every output time (the accuracy the paper's error metrics need; the observed
    difference at the default rtol = 1e-6 is ~1e-5 % of Qs).
    """
    s = standard
    ref = _scipy_reference(s, "Radau")
    r = fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"])
    assert r.status == 0, r.message
    dq = np.abs(_load_flows(r.Y, s["p"], s["U"]) - _load_flows(ref, s["p"], s["U"]))
    assert dq.max() < 1e-3 * 1e-3
    # the response is there: QL1 dips at the step, then recovers
    q1 = _load_flows(r.Y, s["p"], s["U"])[:, 0]
    assert q1[s["t_out"] > 0.4].min() < 0.95 * q1[0]


@pytest.mark.slow
def test_standard_step_matches_scipy_bdf(standard):
    """As above against ``solve_ivp(method="BDF")`` (30-60 s: BDF crawls on the lightly
    damped spool mode).  In the creep phase (0.57-0.75 s) the Stribeck friction makes
    that mode unstable (Jacobian eigenvalues ~ +2e3 +- 3e4j 1/s); BDF's small steps
    resolve the small oscillation it grows into, the L-stable Rosenbrock method with large steps
    damps it; the load flows differ by ~2e-3 % of Qs, well inside 0.1 %.
    """
    s = standard
    ref = _scipy_reference(s, "BDF")
    r = fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"])
    dq = np.abs(_load_flows(r.Y, s["p"], s["U"]) - _load_flows(ref, s["p"], s["U"]))
    assert dq.max() < 1e-3 * 1e-3


@numba.njit(cache=False)  # not cached: it must always compile the current interpolator
def _interp_compiled(t, T, U, u):
    inputs.interp_inputs(t, T, U, u)


def _interp_numpy(t, T, U):
    """An independent statement of the interpolation (numpy's searchsorted)."""
    if t <= T[0]:
        return U[0].copy()
    if t >= T[-1]:
        return U[-1].copy()
    k = int(np.searchsorted(T, t)) - 1
    w = (t - T[k]) / (T[k + 1] - T[k])
    return U[k] + w * (U[k + 1] - U[k])


def test_one_interpolator_compiled_and_in_python_gives_bitwise_the_same_inputs():
    """``signals.interp_inputs`` is the one interpolator: the reference backend calls it
    from Python, the compiled integrator and ``_outputs.inputs_at`` inline it.  Compiled
    and in Python it gives bitwise the same inputs (the same scalar operations), equal
    to an independent numpy statement of ``U[k] + w (U[k+1] - U[k])`` too, at knots,
    between them and outside the table."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        K = int(rng.integers(2, 12))
        T = np.cumsum(rng.uniform(0.01, 0.3, K))
        U = (rng.standard_normal((K, model.N_INPUTS))
             * 10.0 ** rng.integers(-6, 7, (1, model.N_INPUTS)))
        ts = np.r_[T, rng.uniform(T[0] - 0.1, T[-1] + 0.1, 30)]
        for t in ts:
            a = np.empty(model.N_INPUTS)
            b = np.empty(model.N_INPUTS)
            inputs.interp_inputs(t, T, U, a)
            _interp_compiled(t, T, U, b)
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(a, _interp_numpy(t, T, U))
    a = np.empty(model.N_INPUTS)
    inputs.interp_inputs(np.nan, T, U, a)
    assert np.all(np.isnan(a))


def test_inputs_at_takes_right_values_at_jumps(standard):
    """``_outputs.inputs_at`` (the output series' inputs) evaluates the same tables with
    the same interpolator; a time on a jump gets the later segment's value."""
    s = standard
    U = _outputs.inputs_at(s["segs"], None, s["t_out"])
    right = np.where((s["t_out"] < 0.4)[:, None], s["u0"], s["u1"])
    np.testing.assert_array_equal(U, right)
    sig = [inputs.Ramp(0.1, 0.3, 1e-3, 2e-3), inputs.Constant(0.5),
           inputs.Step(0.2, 1e-6, 2e-6), inputs.Constant(1e-6), inputs.Constant(0.0),
           inputs.Constant(0.0)]
    segs = inputs.segments(sig, 0.5)
    t = np.linspace(0.0, 0.5, 101)
    want = np.array([[g.right(tk) for g in sig] for tk in t])
    np.testing.assert_allclose(_outputs.inputs_at(segs, sig, t), want, rtol=1e-14, atol=0)


def test_stribeck_decay_hides_no_unresolved_limit_cycle():
    """With the old tanh friction law a Stribeck decay (F_c < F_s) made the creeping
    spool's hydraulic-spring mode locally unstable; L-stable Rosenbrock steps damped that
    micro limit cycle and capping the step (h_max) resolved it (0.1: a 1e-3 m/s
    oscillation).  The LuGre law (docs/model.md 2.6) holds a slow spool stuck instead of
    creeping, so the creep phase the oscillation lived in is gone: resolving the 4.7 kHz
    mode with h_max = 30 us (100x more steps) must change neither the spool speed
    (< 1e-5 m/s, 1 % of the old oscillation) nor the load flows (< 1e-5 Q_s).
    """
    s = _standard_setup(ValveDesign().with_values(F_c=2.0))  # F_s = 4 N: a Stribeck decay
    smooth = fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"])
    resolved = fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"], h_max=3e-5)
    assert smooth.status == 0 and resolved.status == 0
    assert resolved.n_steps > 10 * smooth.n_steps  # the cap really resolved the mode
    assert np.abs(resolved.Y[:, model.S_V] - smooth.Y[:, model.S_V]).max() < 1e-5
    dq = np.abs(_load_flows(smooth.Y, s["p"], s["U"]) - _load_flows(resolved.Y, s["p"], s["U"]))
    assert dq.max() < 1e-5 * 1e-3


def _variants(standard):
    """Three designs / scenarios: nominal, heavier spool at phi_frac 0.4, and one with a
    source-flow ramp (longer input tables: exercises the padding of the packed arrays)."""
    s = standard
    d2 = dataclasses.replace(s["design"], mass=0.5, F_s=10.0)
    p2 = model.build_params(d2)
    u2 = s["u0"].copy()
    u2[model.U_PHI] = 0.4
    sig2 = [inputs.Constant(1e-3), inputs.Constant(0.4),
            inputs.Step(0.4, s["sizing"].A_L, s["sizing"].A_L_step),
            inputs.Constant(s["sizing"].A_L), inputs.Constant(0.0), inputs.Constant(0.0),
            inputs.Constant(0.0), inputs.Constant(0.0)]
    sig3 = [inputs.Ramp(0.1, 0.2, 1e-3, 1.1e-3), inputs.Constant(0.5),
            inputs.Step(0.4, s["sizing"].A_L, s["sizing"].A_L_step),
            inputs.Constant(s["sizing"].A_L), inputs.Constant(0.0), inputs.Constant(0.0),
            inputs.Constant(0.0), inputs.Constant(0.0)]
    P = np.array([s["p"], p2, s["p"]])
    U0 = np.array([s["u0"], u2, s["u0"]])
    segs = [s["segs"], inputs.segments(sig2, 1.0), inputs.segments(sig3, 1.0)]
    return P, U0, segs


def test_equilibrium_fast_matches_static_equilibrium(standard):
    """Compiled damped Newton from the ideal-model guess = scipy's MINPACK static solve.

    Both stop at scaled residuals below 1e-9; the equilibrium is well conditioned
    (pressures ~1e7 Pa, spool position ~1e-5 m), so states agree to ~1e-8 relative
    (pressures) and ~1e-11 m (x).
    """
    P, U0, _ = _variants(standard)
    Yg = np.zeros((3, model.N_STATES))
    for k in range(3):
        z = steady._ideal_guess(P[k], U0[k])
        Yg[k, model.S_X] = z[0]
        Yg[k, model.S_PS:model.S_PB2 + 1] = z[1:1 + steady.N_ZP]
    Y, ok = fast.equilibrium_fast_batch(Yg, P, U0)
    assert ok.all()
    for k in range(3):
        ref = steady.static_equilibrium(P[k], U0[k])
        assert abs(Y[k, model.S_X] - ref[model.S_X]) < 1e-10
        assert Y[k, model.S_V] == 0.0
        np.testing.assert_allclose(Y[k, model.S_PS:], ref[model.S_PS:], rtol=1e-7, atol=1e-3)
        # and it is an equilibrium of the dynamic model
        dy = model.rhs(Y[k], P[k], U0[k])
        assert np.all(np.abs(dy[model.S_PS:]) < 1e-3 * p_rate(P[k], U0[k]))
    y1, ok1 = fast.equilibrium_fast(Yg[0], P[0], U0[0])
    assert ok1
    np.testing.assert_array_equal(y1, Y[0])


def test_one_equilibrium_residual_for_both_static_solvers(standard):
    """``steady.equilibrium_residual`` is the residual of both static solvers: MINPACK in
    ``steady.static_equilibrium`` calls it from Python, the compiled Newton inlines it.

    Compiled and in Python it gives the same numbers at random scaled states, designs
    (parameters scaled by 0.7-1.3, effects on and off), inputs and friction offsets:
    roundoff of the same operations only (libm against numpy's scalar functions), so
    1e-12 of max(|r_i|, 1) is ample (r_i = 1 is a net chamber inflow of Q_s, or 0.1 MPa
    on the end area).  And each solver's equilibrium is a zero of the other's run of it.
    """
    assert _newton.equilibrium_residual is steady.equilibrium_residual
    rng = np.random.default_rng(11)
    s = standard
    flags = [model.P_ON_FLOW, model.P_ON_FRIC, model.P_ON_LEAK, model.P_ON_DAMP,
             model.P_ON_STOPS]
    y = np.zeros(model.N_STATES)
    dy = np.empty(model.N_STATES)
    out = np.empty(model.N_OUTPUTS)
    r_py = np.empty(steady.N_Z)
    for _ in range(200):
        p = s["p"] * rng.uniform(0.7, 1.3, s["p"].size)
        p[flags] = rng.integers(0, 2, len(flags))
        u = s["u0"] * rng.uniform(0.5, 2.0, model.N_INPUTS)
        u[model.U_PHI] = rng.uniform(0.05, 0.95)
        u[[model.U_PC1, model.U_PC2]] = rng.uniform(0.0, 5e6, 2)
        zs = np.r_[rng.uniform(-1.2, 1.2) * s["design"].x_stop / steady.X_SCALE,
                   rng.uniform(0.0, 25.0, steady.N_ZP), 0.0, 0.0]
        f_off = rng.uniform(-10.0, 10.0)
        y[:] = 0.0
        y[model.S_PC1], y[model.S_PC2] = u[model.U_PC1], u[model.U_PC2]
        steady.equilibrium_residual(zs, p, u, f_off, y, dy, out, r_py)
        r_c = _newton.equilibrium_residual_compiled(zs, p, u, f_off)
        assert np.all(np.abs(r_c - r_py) <= 1e-12 * np.maximum(np.abs(r_py), 1.0))
    # the static solve zeroes the compiled residual; the Newton, the Python one
    ref = steady.static_equilibrium(s["p"], s["u0"])
    zs_ref = ref[steady._Z_IDX] / steady.Z_SCALE
    assert np.abs(_newton.equilibrium_residual_compiled(zs_ref, s["p"], s["u0"])).max() < 1e-9
    y_n, ok = fast.equilibrium_fast(s["y0"] * 1.01, s["p"], s["u0"])
    assert ok
    y[:] = y_n
    steady.equilibrium_residual(y_n[steady._Z_IDX] / steady.Z_SCALE, s["p"], s["u0"], 0.0,
                                y, dy, out, r_py)
    assert np.abs(r_py).max() < 1e-9
    # with a held friction force: the static solve zeroes the compiled residual too
    y_f = steady.static_equilibrium(s["p"], s["u0"], friction_offset=3.0)
    zs_f = y_f[steady._Z_IDX] / steady.Z_SCALE
    assert np.abs(_newton.equilibrium_residual_compiled(zs_f, s["p"], s["u0"], 3.0)).max() < 1e-9
    assert abs(y_f[model.S_X] - ref[model.S_X]) > 1e-9  # the offset moved the spool


def p_rate(p, u):
    """A pressure rate scale, beta/V_a * Qs [Pa/s]."""
    return p[model.P_BETA] / p[model.P_VA] * u[model.U_QS]


def test_equilibrium_fast_reports_non_convergence(standard):
    """One Newton iteration from a guess 20 % off is not converged: ok is False (the
    iterate is returned, finite), never a claimed equilibrium."""
    s = standard
    y_guess = s["y0"] * 1.2
    y, ok = fast.equilibrium_fast(y_guess, s["p"], s["u0"], max_iter=1)
    assert not ok
    assert np.all(np.isfinite(y))
    y, ok = fast.equilibrium_fast(y_guess, s["p"], s["u0"])
    assert ok


def test_batch_equals_single_runs(standard):
    """Each design of a batch is integrated exactly as by ``run_fast`` (same compiled code
    path, per-design step sizes), serial or on threads: bitwise-equal results."""
    s = standard
    P, U0, segs = _variants(standard)
    Y0 = np.array([steady.static_equilibrium(P[k], U0[k]) for k in range(3)])
    singles = [fast.run_fast(Y0[k], P[k], segs[k], s["t_out"]) for k in range(3)]
    assert all(r.status == 0 for r in singles)
    for parallel in (False, True):
        b = fast.run_fast_batch(Y0, P, segs, s["t_out"], parallel=parallel)
        assert b.Y.shape == (3, s["t_out"].size, model.N_STATES)
        assert list(b.status) == [0, 0, 0] and b.messages == ["ok"] * 3
        for k in range(3):
            np.testing.assert_array_equal(b.Y[k], singles[k].Y)
            assert b.n_steps[k] == singles[k].n_steps
    # the three runs differ (the variants are not the same problem)
    assert np.abs(singles[0].Y - singles[1].Y).max() > 0
    assert np.abs(singles[0].Y - singles[2].Y).max() > 0


def test_batch_records_failures_without_raising(standard):
    """A design that cannot be integrated (max_steps too small for it) is recorded."""
    s = standard
    P, U0, segs = _variants(standard)
    Y0 = np.array([steady.static_equilibrium(P[k], U0[k]) for k in range(3)])
    Y0[1, model.S_PS] = np.nan
    with pytest.raises(ParameterError):
        fast.run_fast_batch(Y0, P, segs, s["t_out"])
    Y0[1, model.S_PS] = 1e300  # finite but absurd: the model overflows
    Y0[1, model.S_V] = 1e300
    b = fast.run_fast_batch(Y0, P, segs, s["t_out"], parallel=True)
    assert b.status[0] == 0 and b.status[2] == 0
    assert b.status[1] != 0 and "t = " in b.messages[1]
    assert np.isfinite(b.Y[0]).all() and np.isfinite(b.Y[2]).all()


# ---- the Jacobian from the model's sparsity (column groups)
def test_jacobian_pattern_covers_every_nonzero_of_the_model():
    """model.JAC_PATTERN, read off the equations, must contain every entry a forward
    difference finds nonzero, at random states, inputs and parameters (with each effect
    on or off): the grouped Jacobian would otherwise drop a real coupling."""
    found = np.zeros((model.N_STATES, model.N_STATES), dtype=bool)
    for y, p, u in _random_model_points(7, 100):
        f0 = model.rhs(y, p, u)
        for j in range(model.N_STATES):
            yy = y.copy()
            yy[j] += 1e-6 * max(abs(y[j]), model.STATE_SCALE[j])
            found[:, j] |= model.rhs(yy, p, u) != f0
    assert not np.any(found & ~model.JAC_PATTERN), np.argwhere(found & ~model.JAC_PATTERN)
    # and the pattern is not padded: every structural entry shows up somewhere
    assert np.all(found[model.JAC_PATTERN])


def test_column_groups_share_no_row_and_cover_every_column():
    groups, mask = rosenbrock.column_groups(model.JAC_PATTERN)
    cols = groups[groups >= 0]
    assert sorted(cols.tolist()) == list(range(model.N_STATES))
    for g in groups:
        g = g[g >= 0]
        rows = mask[:, g].sum(axis=1)
        assert rows.max() <= 1  # no two columns of a group touch the same derivative
    # 9 differences instead of 12 for the valve (x | v, Pc1, Pc2 | Ps, z | one each)
    assert len(groups) == 9


@functools.lru_cache(maxsize=1)
def grouped_integrator():
    """The valve model with the grouped forward-difference Jacobian (the fast backend's
    until the analytic one), built once per test session (and cached on disk)."""
    return rosenbrock.make_integrator(fast.model_rhs, model.N_STATES, model.N_INPUTS,
                                      model.N_OUTPUTS, key=fast.VALVE_KEY,
                                      name="grouped model", sparsity=model.JAC_PATTERN)


def test_grouped_jacobian_integrates_bitwise_like_the_dense_one():
    """Columns of a group share no row, so each entry of the grouped difference is the
    very number the column's own difference gives: the same run, step for step."""
    dense = rosenbrock.make_integrator(fast.model_rhs, model.N_STATES, model.N_INPUTS,
                                   model.N_OUTPUTS, key=fast.VALVE_KEY, name="dense model")
    grouped = grouped_integrator()
    s = _standard_setup(ValveDesign())
    a = rosenbrock.integrate(grouped, s["y0"], s["p"], s["segs"], s["t_out"],
                         atol=fast.DEFAULT_ATOL, jscale=model.STATE_SCALE)
    b = rosenbrock.integrate(dense, s["y0"], s["p"], s["segs"], s["t_out"],
                         atol=fast.DEFAULT_ATOL, jscale=model.STATE_SCALE)
    assert a.n_steps == b.n_steps and a.n_rejected == b.n_rejected
    assert np.array_equal(a.Y, b.Y)
    assert a.n_fev < b.n_fev  # fewer model calls for the same matrices


def test_block_elimination_of_trailing_uncoupled_states_is_exact():
    """iteration_matrix factorises only the leading block when the last rows of J have
    nothing off the diagonal (the model puts its load lags and unconnected cylinders
    last); solve_stage must give the same solution as the whole matrix: against numpy's
    LAPACK solve, 1e-12 relative (both are backward stable on this well-conditioned E)."""
    from flowdivider.simulation._rosenbrock_steps import GAMMA, iteration_matrix, solve_stage

    rng = np.random.default_rng(5)
    for n_trail in (0, 1, 6):
        n = 16
        J = rng.standard_normal((n, n)) * (rng.random((n, n)) < 0.4)
        for i in range(n - n_trail, n):
            J[i, :] = 0.0
            J[i, i] = -rng.uniform(1.0, 1e3)
        h = 1e-3
        E = np.empty((n, n))
        piv = np.zeros(n, dtype=np.int64)
        k = iteration_matrix(J, h, E, piv, n)
        assert k == n - n_trail
        b = rng.standard_normal(n)
        want = np.linalg.solve(np.eye(n) / (GAMMA * h) - J, b)
        got = b.copy()
        solve_stage(E, piv, k, got, n)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_the_model_puts_its_uncoupled_states_last(standard):
    """The standard test factorises 10 states: its load lags and the four states of the
    absent cylinders depend on themselves alone and come last (model.STATE_NAMES); with
    cylinders connected the whole 16 (they couple to the load lines)."""
    from flowdivider.analysis.linearization import numerical_jacobian
    from flowdivider.scenarios import sync_test
    from flowdivider.simulation._rosenbrock_steps import leading_block
    from flowdivider.simulation.run import initial_state

    s = standard
    J = numerical_jacobian(lambda y: fast.rhs_compiled(y, s["p"], s["u0"]), s["y0"],
                           1e-6 * model.STATE_SCALE)
    assert leading_block(J, model.N_STATES) == 10
    # the four cylinder states are inert: nothing else depends on them either
    assert model.moving_states(s["p"])[0] == 12
    assert not np.any(J[:, 12:]) and not np.any(J[12:, :])
    prep = sync_test().prepare(ValveDesign())
    y0 = initial_state(prep, True)
    J = numerical_jacobian(lambda y: fast.rhs_compiled(y, prep.p, prep.u0), y0,
                           1e-6 * model.STATE_SCALE)
    assert leading_block(J, model.N_STATES) == model.N_STATES
    assert model.moving_states(prep.p)[0] == model.N_STATES


def test_inert_trailing_states_are_skipped_without_changing_a_bit(standard):
    """``n_active``: the step's arithmetic skips the inert states after the moving ones
    (the absent cylinders'), and the run is the very one that integrates all 16 (their
    stages are exact zeros either way): the standard test, and a design with only the
    first cylinder (14 moving) through the sync scenario."""
    from flowdivider.scenarios import sync_test
    from flowdivider.simulation.run import initial_state

    s = standard
    kw = dict(atol=fast.DEFAULT_ATOL, jscale=model.STATE_SCALE)
    a = rosenbrock.integrate(fast.MODEL_INTEGRATOR, s["y0"], s["p"], s["segs"], s["t_out"],
                             n_active=12, **kw)
    b = rosenbrock.integrate(fast.MODEL_INTEGRATOR, s["y0"], s["p"], s["segs"], s["t_out"],
                             **kw)
    assert a.ok and np.array_equal(a.Y, b.Y) and a.n_fev == b.n_fev
    prep = sync_test().prepare(ValveDesign())
    y0 = initial_state(prep, True)
    p1 = prep.p.copy()
    p1[model.P_AC2] = 0.0  # the second cylinder disconnected: its states are inert
    y0[[model.S_Y2, model.S_YD2]] = 0.0  # (a start off equilibrium: any problem will do)
    assert model.moving_states(p1)[0] == 14
    runs = [rosenbrock.integrate(fast.MODEL_INTEGRATOR, y0, p1, prep.segs, prep.t_out,
                                 n_active=na, **kw) for na in (14, 16)]
    assert runs[0].ok and np.array_equal(runs[0].Y, runs[1].Y)
    assert np.any(runs[0].Y[:, model.S_Y1] != y0[model.S_Y1])  # the first one moves
    # and a batch mixing the counts (16, 12, 14, 12, 16 moving states) on reused work
    # buffers, serially and on two threads: every row the one its own run gives
    P = np.array([prep.p, s["p"], p1, s["p"], prep.p])
    Y0 = np.array([initial_state(prep, True), s["y0"], y0, s["y0"], initial_state(prep, True)])
    t_out = s["t_out"][s["t_out"] <= prep.t_out[-1]]
    segs = [prep.segs, s["segs"], prep.segs, s["segs"], prep.segs]
    if s["segs"][-1].t1 != prep.segs[-1].t1:  # one span for the batch: the sync one's
        segs = [prep.segs] * 5
    own = [rosenbrock.integrate(fast.MODEL_INTEGRATOR, Y0[i], P[i], segs[i], t_out, **kw).Y
           for i in range(5)]
    assert model.moving_states(P).tolist() == [16, 12, 14, 12, 16]
    for parallel in (False, True):
        bt = fast.run_fast_batch(Y0, P, segs, t_out, parallel=parallel)
        assert all(np.array_equal(bt.Y[i], own[i]) for i in range(5))
    # one kernel type for single runs and batches: the prebuilt cache serves both
    assert len(fast.MODEL_INTEGRATOR.kernel.signatures) == 1


@pytest.mark.parametrize("bad", [0, 17, 2.5, [12, 12, 12]])
def test_n_active_out_of_range_is_refused(standard, bad):
    s = standard
    with pytest.raises(ParameterError, match="n_active"):
        rosenbrock.integrate(fast.MODEL_INTEGRATOR, s["y0"], s["p"], s["segs"], s["t_out"],
                             n_active=bad)


# ---------------------------------------------------------------- the method's tables
def _fixed_step_run(N: int, T: float = 2.0):
    """The tables of ``_rosenbrock_steps`` (the kernel's own) applied with fixed steps, in
    numpy, to ``y' = N(y) - N(u(t)) + u'(t)`` whose solution is ``u(t)`` (non-autonomous:
    the ``gamma_i h df/dt`` terms count), with the exact Jacobian; the error at ``T`` and
    the largest error of the dense output at three interior points of each step."""
    from flowdivider.simulation import _rosenbrock_steps as rs

    def u(t):
        return np.array([2 + np.sin(t), 1 + np.cos(t) * np.exp(-t / 2)])

    def du(t):
        return np.array([np.cos(t), (-np.sin(t) - 0.5 * np.cos(t)) * np.exp(-t / 2)])

    def d2u(t):
        return np.array([-np.sin(t), (np.sin(t) - 0.75 * np.cos(t)) * np.exp(-t / 2)])

    def nl(y):
        return np.array([-y[0] ** 2 + y[0] * y[1], -y[1] ** 3 + np.sin(y[0])])

    def jac(y):
        return np.array([[-2 * y[0] + y[1], y[0]], [np.cos(y[0]), -3 * y[1] ** 2]])

    h, t, y = T / N, 0.0, u(0.0)
    dense_err = 0.0
    for _ in range(N):
        E = np.eye(2) / (rs.GAMMA * h) - jac(y)
        ft = -jac(u(t)) @ du(t) + d2u(t)
        K = np.zeros((rs.N_STAGES, 2))
        for i in range(rs.N_STAGES):
            yi = y + rs.A[i, :i] @ K[:i]
            b = nl(yi) - nl(u(t + rs.ALPHA[i] * h)) + du(t + rs.ALPHA[i] * h) \
                + rs.C[i, :i] @ K[:i] / h + rs.GAMMA_I[i] * h * ft
            K[i] = np.linalg.solve(E, b)
        ynew = yi + K[-1]
        for s in (0.25, 0.5, 0.75):
            out, D = np.empty(2), np.empty((3, 2))  # the kernel's two dense pieces
            rs.dense_coefficients(K, D[0], D[1], D[2])
            rs.dense_at(y, ynew, D[0], D[1], D[2], s, out)
            dense_err = max(dense_err, float(np.abs(out - u(t + s * h)).max()))
        t, y = t + h, ynew
    return float(np.abs(y - u(T)).max()), dense_err


def test_the_method_tables_are_of_order_five_with_a_dense_output_of_order_four():
    """Rodas5P is of order 5 (Steinebach 2023): halving a fixed step divides the global
    error by 2^5 = 32.  Its dense output is of order 4: a local error ~h^5 at interior
    points, on top of the solution's global h^5, so the interior error falls as h^5 too
    (order 3 would give h^4).  Observed on this problem (N = 40 -> 80 -> 160): 4.81 and
    4.91 for the solution, 4.87 and 4.93 inside the steps.  The bound 4.5 fails the
    previous method, Rodas4 (3.78, 3.90 and 3.84, 3.92 measured on the same problem), and
    any slip in a coefficient that costs an order."""
    errs = [_fixed_step_run(N) for N in (40, 80, 160)]
    g = [errs[k][0] / errs[k + 1][0] for k in range(2)]
    d = [errs[k][1] / errs[k + 1][1] for k in range(2)]
    assert min(np.log2(g)) > 4.5, np.log2(g)
    assert min(np.log2(d)) > 4.5, np.log2(d)


def test_the_error_estimate_is_of_the_embedded_order_four():
    """``k_8`` (the error estimate: the solution minus the embedded order-4 one) is
    ``O(h^5)`` over one step from the exact solution, the order the controller's
    exponent 1/5 assumes (``ERR_EXP``)."""
    from flowdivider.simulation import _rosenbrock_steps as rs

    lam = np.array([[-2.0, 1.0], [0.5, -1.0]])  # f(y) = lam y + 0.1 sin(y)

    def k_last(h):
        y = np.array([1.0, 0.5])
        E = np.eye(2) / (rs.GAMMA * h) - lam
        K = np.zeros((rs.N_STAGES, 2))
        E -= 0.1 * np.diag(np.cos(y))  # with the exact Jacobian of f at y
        for i in range(rs.N_STAGES):
            yi = y + rs.A[i, :i] @ K[:i]
            b = lam @ yi + 0.1 * np.sin(yi) + rs.C[i, :i] @ K[:i] / h
            K[i] = np.linalg.solve(E, b)
        return float(np.abs(K[-1]).max())

    hs = 0.1 / 2.0 ** np.arange(4)
    slopes = np.log2([k_last(hs[k]) / k_last(hs[k + 1]) for k in range(3)])
    assert rs.ERR_EXP == pytest.approx(1.0 / 5.0)
    assert min(slopes) > 4.6 and max(slopes) < 5.4, slopes


def test_skipping_the_checks_of_a_prepared_run_changes_nothing(standard):
    """``check=False`` (``simulate``'s own call, on segments and a grid its prepared
    scenario made) gives the same states to the bit as the checked call."""
    s = standard
    a = fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"])
    b = fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"], check=False)
    np.testing.assert_array_equal(a.Y, b.Y)
    assert (a.n_steps, a.n_rejected) == (b.n_steps, b.n_rejected)


@pytest.mark.parametrize("bad", [np.nan, np.inf, 0.0, -1e-6])
def test_a_tolerance_vector_with_a_bad_entry_is_refused(standard, bad):
    """The tolerance check (two reductions on a vector of the right shape) refuses NaN,
    infinity, zero and a negative entry, naming the option."""
    s = standard
    atol = fast.DEFAULT_ATOL.copy()
    atol[3] = bad
    with pytest.raises(ParameterError, match="atol must be > 0 and finite"):
        fast.run_fast(s["y0"], s["p"], s["segs"], s["t_out"], atol=atol)
