"""Tests of flowdivider.analysis.metrics: the paper's Eqs. 7-14, settling time, pressure loss.

Reference responses are synthetic first-order step responses whose integrals are known
in closed form.  With ``tau = t - step_time`` (the paper's time origin at the step),

    QL1(tau) = QL1d + d1 + a exp(-tau/T)          QL2(tau) = QL2d + d2 - b exp(-tau/T)

so that ``QL1ss = QL1d + d1``, ``QL2ss = QL2d + d2`` and the Eq. 12 integrand is
``e(tau) = (QL1 - QL1ss) - (QL2 - QL2ss) = (a + b) exp(-tau/T)``.  Then

    Eq. 7   (QL1ss - QL2ss) / Qs * 100
    Eq. 8   (|d1| + |d2|) / Qs * 100
    Eq. 10  int_0^tc [(d1 - d2) + (a + b) e^{-tau/T}] dtau
              = (d1 - d2) tc + (a + b) T (1 - e^{-tc/T})
    Eq. 11  (d1 - d2) tc
    t_s     |a + b| e^{-t_s/T} = band Qs   =>   t_s = T ln(A / band),  A = |a + b| / Qs
    Eq. 12  int_0^ts (a + b) e^{-tau/T} dtau = (a + b) T (1 - e^{-ts/T})
              = (a + b) T (1 - band / A)
    Eq. 13  Eq. 12 / (Qs tc) * 100
    Eq. 14  |d1 - d2| / Qs * 100

Numerical tolerance: the samples are 200 per time constant, so the trapezoid rule on
an exponential is off by about (dt/T)^2/12 = 2e-6 relative, the linear interpolation of
the settling crossing by less than (dt/T)^2/8 * T; the record lasts > 40 T after the
step, so the tail left in the steady-state window is below e^-40.  We assert 1e-3
relative, well inside the 1 % the issue asks for.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flowdivider as fd
from flowdivider.analysis.metrics import (
    METRIC_KEYS,
    StepMetrics,
    integrate,
    pressure_loss,
    step_metrics,
)
from flowdivider.errors import ParameterError
from flowdivider.steady import desired_flows

QS = 1.0e-3  # m^3/s, the paper's standard test flow (60 L/min)
REL = 1e-3


def response(*, qs=QS, q1d=QS / 2, q2d=QS / 2, d1=0.0, d2=0.0, a=0.0, b=None, T=0.01,
             step=0.4, t_end=None, n_per_tau=200):
    """Samples of the closed-form response above (steady at the desired flows before)."""
    b = a if b is None else b
    t_end = step + 50 * T if t_end is None else t_end
    t = np.arange(0.0, t_end + 0.5 * T / n_per_tau, T / n_per_tau)
    tau = t - step
    decay = np.where(tau >= 0, np.exp(-np.clip(tau, 0, None) / T), 0.0)
    post = tau >= 0
    q1 = np.where(post, q1d + d1 + a * decay, q1d)
    q2 = np.where(post, q2d + d2 - b * decay, q2d)
    return t, q1, q2


def closed_form(*, qs, q1d, q2d, d1, d2, a, b, T, tc, band):
    amp = abs(a + b) / qs
    ts = T * math.log(amp / band) if amp > band else 0.0
    q1ss, q2ss = q1d + d1, q2d + d2
    ecudy = (a + b) * T * (1 - math.exp(-ts / T))
    return {
        "ess_conventional_percent": (q1ss - q2ss) / qs * 100,
        "ess_percent": (abs(d1) + abs(d2)) / qs * 100,
        "ecu": (d1 - d2) * tc + (a + b) * T * (1 - math.exp(-tc / T)),
        "ecuss": (d1 - d2) * tc,
        "settling_time": ts,
        "ecudy": ecudy,
        "ecudy_percent": ecudy / (qs * tc) * 100,
        "ecuss_percent": abs(d1 - d2) / qs * 100,
        "t_cum": tc,
    }


def assert_metrics(m: StepMetrics, ref: dict, scale: float):
    for k, v in ref.items():
        # absolute floor for values that are zero in closed form (scale: a typical size)
        assert getattr(m, k) == pytest.approx(v, rel=REL, abs=1e-9 * scale), k


# ---------------------------------------------------------------------------------------
# closed-form responses
# ---------------------------------------------------------------------------------------


def test_closed_form_50_50():
    # centred spool (phi/phi0 = 1/2): QL1d = QL2d = Qs/2; QL2 = Qs - QL1 (d2 = -d1, b = a)
    d, a, T, tc, band = 0.004 * QS, 0.05 * QS, 0.01, 0.2, 0.005
    t, q1, q2 = response(d1=d, d2=-d, a=a, T=T)
    m = step_metrics(t, q1, q2, 0.4, t_cum=tc)
    ref = closed_form(qs=QS, q1d=QS / 2, q2d=QS / 2, d1=d, d2=-d, a=a, b=a, T=T, tc=tc,
                      band=band)
    assert_metrics(m, ref, QS)
    # the numbers themselves: %E_ss = 2*0.4 % = 0.8 %; t_s = T ln(0.1/0.005) = 0.02996 s
    assert m.ess_percent == pytest.approx(0.8, rel=REL)
    assert m.settling_time == pytest.approx(0.01 * math.log(20.0), rel=REL)
    assert m.steady
    assert (m.q_l1ss, m.q_l2ss) == pytest.approx((QS / 2 + d, QS / 2 - d), rel=1e-9)


@pytest.mark.parametrize("how", ["phi_frac", "flow_ratio", "cda_ratio"])
def test_closed_form_variable_ratio(how):
    # phi/phi0 = 0.3: k = sqrt(1/0.3 - 1) = 1.5275 (Eq. 6); or the same ratio given
    # directly, or reached with phi/phi0 = 1/2 and Cd1 A_o1/(Cd2 A_o2) = k
    k = math.sqrt(1 / 0.3 - 1)
    kw = {"phi_frac": {"phi_frac": 0.3}, "flow_ratio": {"flow_ratio": k},
          "cda_ratio": {"phi_frac": 0.5, "cda_ratio": k}}[how]
    q1d, q2d = QS * k / (1 + k), QS / (1 + k)
    d, a, T, tc, band = -0.006 * QS, -0.08 * QS, 0.005, 0.15, 0.005
    t, q1, q2 = response(q1d=q1d, q2d=q2d, d1=d, d2=-d, a=a, T=T, step=0.3)
    m = step_metrics(t, q1, q2, 0.3, t_cum=tc, **kw)
    ref = closed_form(qs=QS, q1d=q1d, q2d=q2d, d1=d, d2=-d, a=a, b=a, T=T, tc=tc, band=band)
    assert_metrics(m, ref, QS)
    assert (m.q_l1d, m.q_l2d) == pytest.approx((q1d, q2d), rel=1e-12)
    assert m.flow_ratio == pytest.approx(k, rel=1e-12)
    # Eq. 7 assumes 50:50 and so reports the intended imbalance as an "error"
    assert m.ess_conventional_percent == pytest.approx((q1d - q2d + 2 * d) / QS * 100, rel=REL)


def test_closed_form_with_leakage_and_given_qs():
    # QL1 + QL2 < Qs (leakage): the branch offsets d1, d2 are independent, Qs is given
    qs = 5.0e-4  # the paper's rig flow, Sec. 5
    q1d = q2d = qs / 2
    d1, d2, a, b, T, tc, band = 0.002 * qs, -0.007 * qs, 0.03 * qs, 0.01 * qs, 0.02, 0.2, 0.002
    t, q1, q2 = response(qs=qs, q1d=q1d, q2d=q2d, d1=d1, d2=d2, a=a, b=b, T=T, step=0.1,
                         t_end=1.2)
    m = step_metrics(t, q1, q2, 0.1, t_cum=tc, qs=qs, band=band)
    ref = closed_form(qs=qs, q1d=q1d, q2d=q2d, d1=d1, d2=d2, a=a, b=b, T=T, tc=tc, band=band)
    assert_metrics(m, ref, qs)
    # the same with Qs as a (constant) array
    m2 = step_metrics(t, q1, q2, 0.1, t_cum=tc, qs=np.full(t.size, qs), band=band)
    assert m2.to_dict() == pytest.approx(m.to_dict(), rel=1e-12, abs=1e-15)


def test_eq8_is_the_magnitude_of_eq7_at_50_50():
    # At 50:50 with QL1 + QL2 = Qs: QL1d = QL2d = Qs/2 and, writing QL1ss = Qs/2 + d,
    # QL2ss = Qs/2 - d:
    #   Eq. 7 = (QL1ss - QL2ss)/Qs = 2d/Qs
    #   Eq. 8 = (|QL1ss - Qs/2| + |QL2ss - Qs/2|)/Qs = 2|d|/Qs = |Eq. 7|
    # i.e. Eq. 8 is twice the one-branch deviation |QL1ss - QL1d|/Qs and equals the
    # magnitude of Eq. 7 (not twice it).  Both signs of d.
    for d in (0.0062 * QS, -0.0031 * QS):
        t, q1, q2 = response(d1=d, d2=-d, a=0.05 * QS)
        m = step_metrics(t, q1, q2, 0.4)
        assert m.ess_percent == pytest.approx(abs(m.ess_conventional_percent), rel=1e-9)
        assert m.ess_percent == pytest.approx(2 * abs(m.q_l1ss - m.q_l1d) / QS * 100, rel=1e-9)
        assert math.copysign(1, m.ess_conventional_percent) == math.copysign(1, d)
    # with leakage (QL1 + QL2 != Qs) they differ: d1 = +0.2 %, d2 = +0.2 % of Qs gives
    # Eq. 8 = 0.4 % but Eq. 7 = 0
    t, q1, q2 = response(d1=0.002 * QS, d2=0.002 * QS, a=0.05 * QS)
    m = step_metrics(t, q1, q2, 0.4, qs=QS)
    assert m.ess_percent == pytest.approx(0.4, rel=1e-6)
    assert m.ess_conventional_percent == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("amp", "band"), [(0.1, 0.005), (0.3, 0.005), (0.02, 0.001),
                                           (0.5, 0.05)])
def test_settling_time_closed_form(amp, band):
    # error amplitude A = |a + b|/Qs = amp: t_s = T ln(A/band)
    T = 0.008
    t, q1, q2 = response(a=amp * QS / 2, T=T, step=0.2)
    m = step_metrics(t, q1, q2, 0.2, band=band)
    assert m.settling_time == pytest.approx(T * math.log(amp / band), rel=REL)
    assert m.band == band


def test_settling_time_zero_inside_band_and_sign_independent():
    t, q1, q2 = response(a=0.001 * QS, T=0.01)  # error amplitude 0.2 % < 0.5 %
    assert step_metrics(t, q1, q2, 0.4).settling_time == 0.0
    assert step_metrics(t, q1, q2, 0.4).ecudy == 0.0
    tp, p1, p2 = response(a=0.05 * QS)
    tn, n1, n2 = response(a=-0.05 * QS)
    assert step_metrics(tp, p1, p2, 0.4).settling_time == pytest.approx(
        step_metrics(tn, n1, n2, 0.4).settling_time, rel=1e-12)


def test_eq12_sign_convention():
    # Eq. 12 as written: extra flow into branch 1 after the step (e.g. load 1 drops, as in
    # the paper's rig tests) gives E_CUDY > 0; the paper's Tables 4-5 list such tests as
    # negative (Guo's Q_L2 - Q_L1 sign), so only their magnitudes compare.
    t, q1, q2 = response(a=0.05 * QS)
    m = step_metrics(t, q1, q2, 0.4)
    assert m.ecudy > 0 and m.ecudy_percent > 0
    t, q1, q2 = response(a=-0.05 * QS)
    assert step_metrics(t, q1, q2, 0.4).ecudy < 0


def test_ecu_splits_into_steady_and_dynamic_parts():
    # for t_s << t_cum, E_CU = E_CUSS + E_CUDY + the part of the transient beyond t_s,
    # which is (a+b) T e^{-ts/T} = band Qs T (closed form)
    band, T = 0.005, 0.01
    t, q1, q2 = response(d1=0.003 * QS, d2=-0.003 * QS, a=0.05 * QS, T=T)
    m = step_metrics(t, q1, q2, 0.4, band=band)
    assert m.ecu == pytest.approx(m.ecuss + m.ecudy + band * QS * T, rel=REL)


def test_step_between_samples_and_end_point_interpolation():
    # linear data: the trapezoid rule with interpolated end points is exact
    t = np.linspace(0.0, 1.0, 11)
    y = 3.0 * t + 1.0
    assert integrate(t, y, 0.123, 0.789) == pytest.approx(
        1.5 * (0.789**2 - 0.123**2) + (0.789 - 0.123), rel=1e-12)
    assert integrate(t, y, 0.5, 0.5) == 0.0
    # a step time off the sample grid gives the same metrics within the sampling error
    t, q1, q2 = response(a=0.05 * QS, d1=0.001 * QS, d2=-0.001 * QS)
    m0 = step_metrics(t, q1, q2, 0.4)
    m1 = step_metrics(t, q1, q2, 0.4 + 0.3 * (t[1] - t[0]))
    assert m1.ecuss == pytest.approx(m0.ecuss, rel=1e-6)
    assert m1.ess_percent == pytest.approx(m0.ess_percent, rel=1e-6)


# ---------------------------------------------------------------------------------------
# steady-state window
# ---------------------------------------------------------------------------------------


def test_default_steady_state_window_rule():
    # min(10 % of the post-step record, 0.05 s)
    t, q1, q2 = response(a=0.05 * QS, T=0.002, step=0.1, t_end=0.4)  # post-step 0.3 s
    assert step_metrics(t, q1, q2, 0.1).ss_window == pytest.approx(0.03)
    t, q1, q2 = response(a=0.05 * QS, T=0.01, step=0.4, t_end=1.4)  # post-step 1.0 s
    m = step_metrics(t, q1, q2, 0.4)
    assert m.ss_window == pytest.approx(0.05)
    assert m.record_end == pytest.approx(1.0)
    assert step_metrics(t, q1, q2, 0.4, ss_window=0.2).ss_window == 0.2


def test_steady_state_is_the_window_mean_of_a_noisy_record():
    # zero-mean ripple at the end averages out in the window mean (4 whole periods)
    t, q1, q2 = response(d1=0.002 * QS, d2=-0.002 * QS, a=0.05 * QS, T=0.01, t_end=1.4)
    ripple = 0.001 * QS * np.sin(2 * np.pi * 80.0 * t)
    m = step_metrics(t, q1 + ripple, q2 - ripple, 0.4, band=0.005)
    assert m.q_l1ss == pytest.approx(QS / 2 + 0.002 * QS, rel=1e-5)


def test_not_steady_oscillation_is_refused_or_flagged():
    # a 1 % of Qs oscillation that never decays: outside the 0.5 % band in the window
    t, q1, q2 = response(a=0.05 * QS, T=0.01, t_end=1.0)
    osc = 0.01 * QS * np.sin(2 * np.pi * 30.0 * t) * (t > 0.4)
    with pytest.raises(ParameterError, match="not steady.*leaves the band"):
        step_metrics(t, q1 + osc, q2 - osc, 0.4)
    m = step_metrics(t, q1 + osc, q2 - osc, 0.4, require_steady=False)
    assert not m.steady
    assert all(math.isfinite(getattr(m, k)) for k in METRIC_KEYS)
    # a wider band accepts it
    assert step_metrics(t, q1 + osc, q2 - osc, 0.4, band=0.05).steady


def test_not_steady_drift_is_refused():
    # QL1 - QL2 ramps at 0.1 Qs/s: over the 0.05 s window it moves 0.005 Qs, i.e. only
    # +-0.0025 Qs about the window mean (inside the band) but more than half the band
    t = np.linspace(0.0, 1.0, 5001)
    tau = np.clip(t - 0.4, 0, None)
    q1, q2 = QS / 2 + 0.05 * QS * tau, QS / 2 - 0.05 * QS * tau
    with pytest.raises(ParameterError, match="not steady.*drifts by 5e-06 m\\^3/s"):
        step_metrics(t, q1, q2, 0.4, qs=QS)
    m = step_metrics(t, q1, q2, 0.4, qs=QS, require_steady=False)
    assert m.ss_drift == pytest.approx(0.1 * QS * 0.05, rel=1e-6)


# ---------------------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------------------


@pytest.fixture()
def good():
    return response(a=0.05 * QS)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda t, a, b: (t, a[:-1], b), r"q_l1 has \d+ samples but t has"),
        (lambda t, a, b: (t, a, np.append(b, 0.0)), r"q_l2 has \d+ samples"),
        (lambda t, a, b: (t, np.where(np.arange(a.size) == 7, np.nan, a), b), r"q_l1\[7\]"),
        (lambda t, a, b: (t, a, np.where(np.arange(b.size) == 9, np.inf, b)), r"q_l2\[9\]"),
        (lambda t, a, b: (np.where(np.arange(t.size) == 5, t[4], t), a, b),
         r"strictly increasing: t\[5\].*row 5"),
        (lambda t, a, b: (t[:2], a[:2], b[:2]), "at least 3"),
    ],
)
def test_bad_arrays(good, change, match):
    t, q1, q2 = change(*good)
    with pytest.raises(ParameterError, match=match):
        step_metrics(t, q1, q2, 0.4)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"step_time": 0.9}, r"step_time = 0.9 s is outside the accepted range \[0, 0.7"),
        ({"step_time": -0.1}, "step_time = -0.1 s is outside"),
        ({"step_time": math.nan}, "step_time"),
        ({"t_cum": 0.0}, r"t_cum = 0 s is outside the accepted range \(0, inf"),
        ({"t_cum": 5.0}, "t_cum = 5 s is longer than the record"),
        ({"band": 0.0}, r"band = 0 is outside the accepted range \(0, 1\)"),
        ({"band": 1.0}, "band = 1 is outside"),
        ({"ss_window": 0.0}, "ss_window"),
        ({"ss_window": 10.0}, "ss_window = 10 s is outside"),
        ({"qs": -1e-3}, "qs = -0.001"),
        ({"phi_frac": 1.5}, r"phi_frac = 1.5 is outside the accepted range \[0, 1\]"),
        ({"flow_ratio": 0.0}, "flow_ratio"),
        ({"cda_ratio": -1.0}, "cda_ratio"),
    ],
)
def test_bad_options(good, kwargs, match):
    t, q1, q2 = good
    kw = {"step_time": 0.4} | kwargs
    with pytest.raises(ParameterError, match=match):
        step_metrics(t, q1, q2, **kw)


def test_non_positive_source_flow_named(good):
    t, q1, q2 = good
    with pytest.raises(ParameterError, match=r"Qs = QL1 \+ QL2 = .* must be > 0"):
        step_metrics(t, -q1, -q2, 0.4)


# ---------------------------------------------------------------------------------------
# result object
# ---------------------------------------------------------------------------------------


def test_result_is_frozen_and_to_dict_has_the_interface_keys(good):
    m = fd.step_metrics(*good, 0.4, t_cum=0.2, qs=None, phi_frac=0.5)
    assert isinstance(m, fd.StepMetrics)
    d = m.to_dict()
    assert tuple(d) == METRIC_KEYS == (
        "ess_percent", "ess_conventional_percent", "ecu", "ecuss", "ecudy",
        "ecudy_percent", "ecuss_percent", "settling_time", "t_cum")
    assert all(isinstance(v, float) for v in d.values())
    full = m.to_dict(full=True)
    assert {"q_l1ss", "q_l2ss", "q_l1d", "q_l2d", "step_time", "qs_mean", "steady"} <= set(full)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.ecu = 0.0  # type: ignore[misc]


def test_percentages_are_plain_numbers(good):
    # 0.8 means 0.8 % (interface.md), not 0.008
    t, q1, q2 = response(d1=0.004 * QS, d2=-0.004 * QS, a=0.05 * QS)
    assert step_metrics(t, q1, q2, 0.4).ess_percent == pytest.approx(0.8, rel=1e-6)


def test_desired_flows_are_eq6_by_hand():
    # Eq. 6 at phi/phi0 = 0.3 with equal fixed orifices: k = QL1/QL2 = sqrt(phi0/phi - 1)
    # = sqrt(0.7/0.3) = 1.527525; with Qs = 1e-3 m^3/s, QL1d = Qs k/(1 + k) =
    # 1e-3 * 1.527525/2.527525 = 6.043561e-4 and QL2d = Qs/(1 + k) = 3.956439e-4 m^3/s
    # (7 digits by hand, so rel 1e-6)
    t, q1, q2 = response(a=0.05 * QS)
    m = step_metrics(t, q1, q2, 0.4, qs=1e-3, phi_frac=0.3)
    assert m.q_l1d == pytest.approx(6.043561e-4, rel=1e-6)
    assert m.q_l2d == pytest.approx(3.956439e-4, rel=1e-6)
    assert m.flow_ratio == pytest.approx(1.527525, rel=1e-6)
    # the flows are 50:50, so Eq. 8 counts the whole difference from the wanted split:
    # (|5e-4 - 6.043561e-4| + |5e-4 - 3.956439e-4|)/1e-3 * 100 = 20.87122 %
    assert m.ess_percent == pytest.approx(20.87122, rel=1e-6)


# ---------------------------------------------------------------------------------------
# properties (hypothesis)
# ---------------------------------------------------------------------------------------

_T = np.linspace(0.0, 0.8, 4001)  # dt = 0.2 ms, step at 0.3 s, 0.5 s after it


def _synthetic(f, d1, d2, amp, T, qs=QS):
    q1d, q2d = desired_flows(qs, f)
    tau = _T - 0.3
    decay = np.where(tau >= 0, np.exp(-np.clip(tau, 0, None) / T), 0.0)
    post = tau >= 0
    q1 = np.where(post, q1d + d1 * qs + 0.6 * amp * qs * decay, q1d)
    q2 = np.where(post, q2d + d2 * qs - 0.4 * amp * qs * decay, q2d)
    return q1, q2


_params = dict(
    f=st.floats(0.15, 0.85),
    d1=st.floats(-0.02, 0.02),
    d2=st.floats(-0.02, 0.02),
    amp=st.floats(-0.3, 0.3),
    T=st.floats(0.002, 0.02),
)


def _close(a, b, scale):
    return math.isclose(a, b, rel_tol=1e-7, abs_tol=1e-9 * scale)


@settings(max_examples=40, deadline=None)
@given(**_params, use_ratio=st.booleans())
def test_swapping_branches_and_ratio_mirrors_the_metrics(f, d1, d2, amp, T, use_ratio):
    # branch 1 <-> branch 2 with phi/phi0 -> 1 - phi/phi0 (Eq. 6: k -> 1/k) or R -> 1/R:
    # signed metrics change sign, magnitudes and the settling time stay
    q1, q2 = _synthetic(f, d1, d2, amp, T)
    if use_ratio:
        k = fd.ideal_flow_ratio(f)
        m = step_metrics(_T, q1, q2, 0.3, qs=QS, flow_ratio=k)
        w = step_metrics(_T, q2, q1, 0.3, qs=QS, flow_ratio=1 / k)
    else:
        m = step_metrics(_T, q1, q2, 0.3, qs=QS, phi_frac=f)
        w = step_metrics(_T, q2, q1, 0.3, qs=QS, phi_frac=1 - f)
    vol = QS * 0.2
    for key, sign, scale in (("ess_percent", 1, 1), ("ecuss_percent", 1, 1),
                             ("ess_conventional_percent", -1, 1), ("ecudy_percent", -1, 1),
                             ("ecu", -1, vol), ("ecuss", -1, vol), ("ecudy", -1, vol),
                             ("settling_time", 1, 0.2)):
        assert _close(getattr(w, key), sign * getattr(m, key), scale), key
    assert _close(w.q_l1ss, m.q_l2ss, QS) and _close(w.q_l1d, m.q_l2d, QS)


@settings(max_examples=40, deadline=None)
@given(**_params, c=st.floats(1e-3, 1e3))
def test_scaling_all_flows_leaves_percentages_unchanged(f, d1, d2, amp, T, c):
    q1, q2 = _synthetic(f, d1, d2, amp, T)
    m = step_metrics(_T, q1, q2, 0.3, qs=QS, phi_frac=f)
    s = step_metrics(_T, c * q1, c * q2, 0.3, qs=c * QS, phi_frac=f)
    for key in ("ess_percent", "ess_conventional_percent", "ecudy_percent", "ecuss_percent"):
        assert _close(s.__getattribute__(key), getattr(m, key), 1.0), key
    assert _close(s.settling_time, m.settling_time, 0.2)
    for key in ("ecu", "ecuss", "ecudy"):  # volumes scale with the flows
        assert _close(getattr(s, key), c * getattr(m, key), c * QS * 0.2), key


# ---------------------------------------------------------------------------------------
# pressure loss
# ---------------------------------------------------------------------------------------


def test_pressure_loss_is_the_drop_in_the_higher_loaded_branch():
    # standard test after the step: PL1 = 15 MPa, PL2 = 10 MPa, Ps = 17 MPa -> 2 MPa
    assert pressure_loss(17e6, 15e6, 10e6) == pytest.approx(2e6)
    assert pressure_loss(17e6, 10e6, 15e6) == pytest.approx(2e6)
    assert isinstance(pressure_loss(17e6, 15e6, 10e6), float)
    ps = np.array([12e6, 17e6, 18e6])
    out = pressure_loss(ps, np.array([10e6, 15e6, 9e6]), np.array([10e6, 10e6, 16e6]))
    assert out == pytest.approx([2e6, 2e6, 2e6])
    assert pressure_loss(ps, 10e6, 10e6) == pytest.approx(ps - 10e6)


@pytest.mark.parametrize(("args", "match"), [
    ((math.nan, 1.0, 1.0), "Ps"),
    ((1.0, "x", 1.0), "PL1"),
    ((np.ones(3), np.ones(2), 1.0), "incompatible shapes"),
    ((np.ones(3), 1.0, np.array([1.0, np.inf, 1.0])), r"PL2\[1\]"),
])
def test_pressure_loss_validation(args, match):
    with pytest.raises(ParameterError, match=match):
        pressure_loss(*args)


# ---------------------------------------------------------------------------------------
# Fig. 6 picture
# ---------------------------------------------------------------------------------------


def test_plot_error_shading_png_and_svg(tmp_path):
    from flowdivider.plots.metrics_plots import plot_error_shading

    t, q1, q2 = response(d1=0.003 * QS, d2=-0.003 * QS, a=0.05 * QS)
    m = step_metrics(t, q1, q2, 0.4)
    png = plot_error_shading(t, q1, q2, m, tmp_path / "fig6.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = plot_error_shading(t, q1, q2, m, tmp_path / "fig6.svg")
    assert "<svg" in svg.read_text()[:2000]
    with pytest.raises(ParameterError, match=r"\.png or \.svg"):
        plot_error_shading(t, q1, q2, m, tmp_path / "fig6.jpg")


def test_compiled_core_is_exact_for_linear_records():
    """The compiled metric core (analysis._metrics_core) on an irregular grid with
    limits between samples: the trapezoid rule with interpolated end points is exact
    for a linear integrand (closed form ``c0 (b - a) + c1 (b^2 - a^2) / 2``), as is the
    least-squares drift of a linear error (its slope times the window), and the same
    weights come from the plain-Python execution of the same function."""
    from flowdivider.analysis._metrics_core import COLUMNS, metric_core, trapezoid_weights

    rng = np.random.default_rng(3)
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, 300)]))
    c0, c1 = 2e-4, 3e-4
    a, b = 0.4123, 0.6123
    exact = c0 * (b - a) + c1 * (b**2 - a**2) / 2
    w = np.empty(t.size)
    trapezoid_weights(t, a, b, w)  # plain Python
    assert (c0 + c1 * t) @ w == pytest.approx(exact, rel=1e-13)
    # compiled: vs = integral of QS over [step, step + t_cum]; QL2 - QL1 a ramp
    qs = (c0 + c1 * t)[None, :]
    q1 = 0.5 * qs + 1e-6 * t
    q2 = 0.5 * qs - 1e-6 * t
    res = np.empty((1, len(COLUMNS)))
    win = 0.1
    metric_core(t, q1, q2, qs, np.array([0.5]), np.array([0.5]), a, b - a, 0.005, win, res)
    got = dict(zip(COLUMNS, res[0], strict=True))
    assert got["vs"] == pytest.approx(exact, rel=1e-13)
    # the error 2e-6 t minus its window mean: slope 2e-6 m^3/s per s over the window
    assert got["ss_drift"] == pytest.approx(2e-6 * win, rel=1e-9)
    # the window means of linear flows: their values at the window's middle
    assert got["qs_ss"] == pytest.approx(c0 + c1 * (1.0 - win / 2), rel=1e-13)
