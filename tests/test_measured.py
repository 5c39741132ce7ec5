"""Tests of flowdivider.analysis.measured: CSV input of recorded responses and repeatability.

Reference data are synthetic step responses ``QL1 = Qs/2 + s_i a exp(-(t - ts)/T)``,
``QL2 = Qs - QL1`` with a different amplitude factor ``s_i`` per "test", so the
pointwise mean and standard deviation of Figs. 11-12 are known in closed form:
``mean = Qs/2 + mean(s) a e``, ``std = |a| e std(s, ddof=1)`` (``e`` the decay).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import warnings

import numpy as np
import pytest

from flowdivider.analysis.measured import Recording, read_response_csv, repeatability
from flowdivider.analysis.metrics import METRIC_KEYS, step_metrics
from flowdivider.errors import InputFileError, ParameterError
from flowdivider.units import LPM

QS = 5.0e-4  # m^3/s, the rig flow of the paper's Sec. 5 (about 30 L/min)


def synthetic(s=1.0, *, a=0.05 * QS, T=0.01, step=0.4, t_end=1.0, n=2001, shift=0.0):
    t0 = np.linspace(0.0, t_end, n)
    t, tau = t0 + shift, t0 - step  # same samples on a shifted clock
    decay = np.where(tau >= 0, np.exp(-np.clip(tau, 0, None) / T), 0.0)
    q1 = QS / 2 + 0.001 * QS * (tau >= 0) + s * a * decay
    return t, q1, QS - q1, decay


def write_csv(path, header, rows):
    lines = [",".join(header)] + [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def good_rows():
    t, q1, q2, _ = synthetic()
    return t, q1, q2


# ---------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------


def test_read_si_file_without_qs(tmp_path):
    t, q1, q2 = good_rows()
    p = write_csv(tmp_path / "r.csv", ("t", "QL1", "QL2"), zip(t, q1, q2, strict=True))
    rec = read_response_csv(p)
    assert isinstance(rec, Recording)
    np.testing.assert_allclose(rec.t, t, rtol=1e-15)
    np.testing.assert_allclose(rec.QL1, q1, rtol=1e-15)
    np.testing.assert_allclose(rec.Qs, q1 + q2, rtol=1e-15)
    assert not rec.qs_measured
    assert rec.source == str(p)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rec.source = "x"  # type: ignore[misc]


def test_read_lpm_file_with_qs_comments_and_case(tmp_path):
    # 30 L/min = 5e-4 m^3/s (1 L/min = 1e-3/60 m^3/s)
    text = ("\ufeff# rig test 3, Sec. 5\n"
            "T, ql1 ,QL2,qs,PL1\n"
            "0.0, 15, 15, 30, 1e6\n"
            "\n"
            "0.1, 16, 14, 30.5, 1e6\n"
            "0.2, 15.2, 14.8, 30, 2e6\n")
    p = tmp_path / "lpm.csv"
    p.write_text(text, encoding="utf-8")
    rec = read_response_csv(p, unit="L/min")
    np.testing.assert_allclose(rec.QL1, np.array([15, 16, 15.2]) * LPM, rtol=1e-14)
    np.testing.assert_allclose(rec.Qs, np.array([30, 30.5, 30]) * LPM, rtol=1e-14)
    assert rec.Qs[0] == pytest.approx(5e-4, rel=1e-14)
    assert rec.qs_measured


def test_unknown_unit_is_refused(tmp_path):
    t, q1, q2 = good_rows()
    p = write_csv(tmp_path / "r.csv", ("t", "QL1", "QL2"), zip(t, q1, q2, strict=True))
    with pytest.raises(ParameterError, match="flow unit 'furlongs' is not known; accepted:"):
        read_response_csv(p, unit="furlongs")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t,QL1\n0,1\n1,1\n2,1\n", r"line 1: missing column 'QL2' in the header \(found: t, QL1"),
        ("t,QL1,QL2\n0,1,1\n1,abc,1\n2,1,1\n",
         r"line 3 \(data row 2\): QL1 = 'abc' is not a number"),
        ("t,QL1,QL2\n0,1,1\n1,1,nan\n2,1,1\n", r"line 3 \(data row 2\): QL2 = 'nan' is not finite"),
        ("t,QL1,QL2\n0,1,1\n1,1,1\n2,inf,1\n", r"line 4 \(data row 3\): QL1 = 'inf' is not finite"),
        ("t,QL1,QL2\n0,1,1\n1,1,1\n1,1,1\n", r"line 4 \(data row 3\): t = 1 s is not greater than"
                                             r" the previous t = 1 s; time must be strictly"),
        ("t,QL1,QL2\n0,1,1\n2,1,1\n1,1,1\n", r"line 4 \(data row 3\).*strictly increasing"),
        ("t,QL1,QL2\n0,1,1\n1,1,1\n", "has 2 data rows; at least 3 are needed"),
        ("t,QL1,QL2\n", "has 0 data rows"),
        ("", "is empty; expected a header row"),
        ("# only a comment\n", "is empty"),
        ("t,QL1,QL2\n0,1,1\n1,1\n2,1,1\n", r"line 3 \(data row 2\): 2 fields"),
        ("t,QL1,ql1,QL2\n0,1,1,1\n", "column 'QL1' appears 2 times"),
        ("t,QL1,QL2,Qs\n0,1,1,x\n1,1,1,2\n2,1,1,2\n", r"line 2 \(data row 1\): Qs = 'x'"),
    ],
)
def test_malformed_files(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(InputFileError, match=match) as info:
        read_response_csv(p)
    assert str(p) in str(info.value)
    assert isinstance(info.value, ParameterError)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InputFileError, match="nope.csv: file not found"):
        read_response_csv(tmp_path / "nope.csv")
    with pytest.raises(InputFileError, match="is a directory"):
        read_response_csv(tmp_path)


def test_recording_metrics_equal_step_metrics(tmp_path):
    t, q1, q2 = good_rows()
    p = write_csv(tmp_path / "r.csv", ("t", "QL1", "QL2"), zip(t, q1, q2, strict=True))
    rec = read_response_csv(p)
    assert rec.metrics(0.4).to_dict() == pytest.approx(step_metrics(t, q1, q2, 0.4).to_dict(),
                                                       rel=1e-12, abs=1e-18)
    # a measured Qs is used (here 1 % above QL1 + QL2: leakage)
    p2 = write_csv(tmp_path / "r2.csv", ("t", "QL1", "QL2", "Qs"),
                   zip(t, q1, q2, 1.01 * (q1 + q2), strict=True))
    m = read_response_csv(p2).metrics(0.4)
    assert m.qs_ss == pytest.approx(1.01 * QS, rel=1e-9)


# ---------------------------------------------------------------------------------------
# repeatability (Figs. 11-12)
# ---------------------------------------------------------------------------------------


def _recs(factors, **kw):
    out = []
    for i, s in enumerate(factors):
        t, q1, q2, _ = synthetic(s, **kw)
        out.append(Recording(t=t, QL1=q1, QL2=q2, Qs=q1 + q2, source=f"test{i}",
                             qs_measured=False))
    return out


def test_repeatability_mean_and_std_closed_form():
    s = np.array([0.9, 1.0, 1.25])
    a = 0.05 * QS
    rep = repeatability(_recs(s), n=801)
    tau = rep.t - 0.4
    decay = np.where(tau >= 0, np.exp(-np.clip(tau, 0, None) / 0.01), 0.0)
    # the recordings are sampled every T/20 and interpolated linearly onto the grid:
    # for an exponential that is off by at most (dt/T)^2/8 = 3e-4 of its amplitude a
    # (both grids hold the step time itself, so the jump is not smeared); 1e-2 * a
    base = QS / 2 + 0.001 * QS * (tau >= 0)
    np.testing.assert_allclose(rep.QL1_mean, base + s.mean() * a * decay, atol=1e-2 * a)
    np.testing.assert_allclose(rep.QL1_std, abs(a) * decay * s.std(ddof=1), atol=1e-2 * a)
    np.testing.assert_allclose(rep.QL2_std, rep.QL1_std, atol=1e-12 * QS)
    assert rep.QL1.shape == (3, 801)
    assert rep.sources == ("test0", "test1", "test2")
    # the spread is largest just after the step and vanishes later (paper Fig. 12)
    summ = rep.summary()
    assert 0.4 <= summ["t_max_std_QL1"] <= 0.402
    assert rep.QL1_std[-1] < 1e-12 * QS
    assert rep.metrics == () and rep.metrics_mean == {}


def test_repeatability_metrics_and_alignment():
    s = [0.9, 1.0, 1.25]
    recs = _recs(s)
    rep = repeatability(recs, n=500, step_time=0.4, t_cum=0.2)
    singles = [step_metrics(r.t, r.QL1, r.QL2, 0.4) for r in recs]
    for k in METRIC_KEYS:
        vals = np.array([getattr(m, k) for m in singles])
        assert rep.metrics_mean[k] == pytest.approx(vals.mean(), rel=1e-12, abs=1e-18)
        assert rep.metrics_std[k] == pytest.approx(vals.std(ddof=1), rel=1e-9, abs=1e-15)
    # E_CUDY is linear in the amplitude (closed form 2 s a T (1 - band/A)) -> it varies
    assert rep.metrics_std["ecudy"] > 0
    # the same tests recorded with clocks shifted by 0.1 and 0.25 s, steps per recording
    shifted = [_recs([f], shift=sh)[0] for f, sh in zip(s, (0.0, 0.1, 0.25), strict=True)]
    rep2 = repeatability(shifted, n=500, step_time=[0.4, 0.5, 0.65], t_cum=0.2)
    np.testing.assert_allclose(rep2.offsets, [0.0, 0.1, 0.25], atol=1e-15)
    assert rep2.step_time == 0.4
    for k in METRIC_KEYS:
        assert rep2.metrics_mean[k] == pytest.approx(rep.metrics_mean[k], rel=1e-6, abs=1e-15)
    np.testing.assert_allclose(rep2.QL1_mean, rep.QL1_mean, atol=1e-9 * QS)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r: repeatability(r[:1]), "at least 2 recordings, got 1"),
        (lambda r: repeatability(r, n=2), "n = 2 must be a whole number >= 3"),
        (lambda r: repeatability(r, n=10.5), "n = 10.5"),
        (lambda r: repeatability(r, step_time=[0.4, 0.4]), "step_time has 2 values for 3"),
        (lambda r: repeatability([r[0], "x"]), r"recordings\[1\] is a str"),
        (lambda r: repeatability(r, step_time=5.0), "step_time = 5 s is outside"),
    ],
)
def test_repeatability_validation(call, match):
    with pytest.raises(ParameterError, match=match):
        call(_recs([1.0, 1.1, 0.9]))


def test_repeatability_needs_a_common_interval():
    a = _recs([1.0])[0]
    b = _recs([1.0], shift=5.0)[0]
    with pytest.raises(ParameterError, match="share no common time interval"):
        repeatability([a, b])


def test_plot_repeatability(tmp_path):
    from flowdivider.plots.metrics_plots import plot_repeatability

    rep = repeatability(_recs([0.9, 1.0, 1.2]), n=300, step_time=0.4)
    png = plot_repeatability(rep, tmp_path / "fig11.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = plot_repeatability(rep, tmp_path / "fig11.svg")
    assert "<svg" in svg.read_text()[:2000]
    # one rule for every figure (flowdivider.files.save_figure): a missing directory is
    # created, a suffix other than .png/.svg is refused with the path in the message
    made = plot_repeatability(rep, tmp_path / "missing" / "f.png")
    assert made == tmp_path / "missing" / "f.png" and made.stat().st_size > 1000
    bad = tmp_path / "f.jpg"
    with pytest.raises(ParameterError, match=r"\.png or \.svg") as info:
        plot_repeatability(rep, bad)
    assert str(bad) in str(info.value) and not bad.exists()
    assert math.isfinite(rep.summary()["max_std_QL2"])


# ---- issue 12, item 7: records that cannot be judged, values that overflow


def _gap_record(tmp_path):
    # the case: samples to 0.398 s, one lone sample at 0.919 s, step at 0.4 s;
    # the flows are flat, so the old check found it "steady", settling 0, E_CUDY 0
    t = np.r_[np.linspace(0.0, 0.398, 200), 0.919]
    q1 = np.full(t.size, 2.5e-4)
    p = tmp_path / "gap.csv"
    np.savetxt(p, np.column_stack([t, q1, q1]), delimiter=",", header="t,QL1,QL2",
               comments="", fmt="%.17g")
    return p, t, q1


def test_too_few_samples_after_the_step_refused(tmp_path):
    p, t, q1 = _gap_record(tmp_path)
    # the bare formulas still call it steady (what the old reader passed on) ...
    assert step_metrics(t, q1, q1, 0.4).steady
    # ... the recording is refused: one sample in the steady-state window cannot show it
    rec = read_response_csv(p)
    with pytest.raises(ParameterError, match="too few samples after the step") as info:
        rec.metrics(0.4)
    msg = str(info.value)
    assert msg.startswith(str(p)) and "holds 1 sample" in msg and "at least 3" in msg
    with pytest.raises(ParameterError, match="too few samples"):
        rec.metrics(0.4, require_steady=False)  # cannot be judged, so not reported either


def test_dense_window_accepted():
    t = np.linspace(0.0, 1.0, 101)  # 6 samples in the default 0.05 s window
    q = np.full(t.size, 2.5e-4)
    m = Recording(t=t, QL1=q, QL2=q, Qs=2 * q, source="x").metrics(0.4)
    assert m.steady and m.ess_percent == pytest.approx(0.0, abs=1e-9)


def test_flows_that_overflow_refused_in_one_line(tmp_path):
    # old behaviour: eleven RuntimeWarnings (overflow) and "drifts by nan"
    t = np.linspace(0.0, 1.0, 201)
    p = tmp_path / "big.csv"
    np.savetxt(p, np.column_stack([t, np.full(t.size, 1e308), np.full(t.size, 1e308)]),
               delimiter=",", header="t,QL1,QL2", comments="", fmt="%.17g")
    with _no_warnings(), pytest.raises(InputFileError, match="values too large") as info:
        read_response_csv(p)
    assert str(p) in str(info.value) and "overflow" in str(info.value)
    # and the formulas themselves: one ParameterError, no warnings
    q = np.full(t.size, 1e308)
    with _no_warnings(), pytest.raises(ParameterError, match="too large.*overflow"):
        step_metrics(t, q, q, 0.4)


@contextlib.contextmanager
def _no_warnings():
    """Every warning an error: a refusal must be one line, not a page of warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield
