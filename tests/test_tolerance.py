"""``flowdivider tolerance`` and :mod:`flowdivider.studies.tolerance`: the Monte Carlo of
manufacturing tolerances.

What is proved: zero tolerances give zero spread; the fixed-orifice mismatch moves the
division error exactly as Eq. 6 (with the sizing's bridge bypass) predicts; the sampler
stratifies and truncates as documented; the variance-share estimator meets its closed
forms; failures are counted, never raised; the command's JSON keys and refusals.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.special import ndtr
from scipy.stats import norm, spearmanr

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.model import Effects
from flowdivider.sizing import size_design
from flowdivider.studies.tolerance import (
    DEFAULT_TOLERANCES,
    METRICS,
    SIGMA_PER_BAND,
    Tolerance,
    first_order_index,
    sample_deviations,
    tolerance_study,
)
from test_cli_foundation import run_cli  # the shared CLI helpers

#: the standard test's source flow [m^3/s] (paper Sec. 4)
QS = 1e-3


def _eq6_error_percent(dA_o: np.ndarray) -> np.ndarray:
    """The signed division error [%] Eq. 6 predicts for a fixed-orifice mismatch at 50:50.

    At ``phi = phi0/2`` both bridges tap the same fraction, so the balanced spool
    (``P_b1 = P_b2``, Eq. 5) has ``P_a1 = P_a2``: both fixed orifices see one drop, and
    by Eqs. 1-2 (Eq. 6 with ``sqrt(phi0/phi - 1) = 1``) their flows are in the ratio of
    their areas, ``Q_o1/Q_o2 = (1 + e/2)/(1 - e/2)``.  Since ``A_o1 + A_o2 = 2 A_o``
    the drop is the sized ``dP_o``, and each bridge adds the same bypass
    ``Q_b = dP_o / R_bridge`` (:mod:`flowdivider.sizing`) to its branch.  So
    ``Q_L1 - Q_L2 = Q_o1 - Q_o2 = (Q_s - 2 Q_b) e/2`` and, against the nominal 50:50
    split, ``((Q_L1 - Q_s/2) - (Q_L2 - Q_s/2))/Q_s = (1 - 2 Q_b/Q_s) e/2``: in percent
    ``50 e (1 - 2 Q_b/Q_s)``; Eq. 8's ``%E_ss`` is its magnitude.  Without the bypass
    (the paper's Eq. 6 alone) it is ``50 e``.
    """
    s = size_design(ValveDesign())
    return 50.0 * dA_o * (1.0 - 2.0 * s.Q_bridge / QS)


# ------------------------------------------------------------------ zero spread
def test_zero_tolerances_give_zero_spread():
    """Every part is the nominal design: each metric's spread is zero and its mean the
    nominal run's.  The fast batch integrates each design on its own, so equal designs
    give equal numbers; the only round-off left is that of the mean of equal doubles
    (the sum of n equal values carries at most n ulp, so |std| <= 1e-15 |mean|)."""
    zero = {k: Tolerance(0.0) for k in DEFAULT_TOLERANCES}
    st = tolerance_study(tolerances=zero, samples=6, seed=3)
    assert st.failed == 0 and st.samples == 6
    for k, s in st.stats().items():
        assert s["n"] == 6, k
        assert s["std"] <= 1e-15 * abs(s["mean"]), k
        assert s["p05"] == s["p50"] == s["p95"], k
        assert s["mean"] == pytest.approx(s["nominal"], rel=1e-15, abs=1e-300), k
    # no field varies, so none can drive anything
    assert all(v == [] for v in st.drivers().values())
    # an empty mapping is the same: samples copies of the nominal part
    empty = tolerance_study(tolerances={}, samples=2)
    assert empty.X.shape == (2, 0)
    assert empty.stats()["ess_percent"]["std"] == 0.0


# ------------------------------------------------------------------ Eq. 6
def test_orifice_mismatch_moves_ess_as_eq6_predicts():
    """dA_o alone in the ideal model (no flow forces, friction, leakage or entrance
    losses; end stops off too, since their smoothed contact law leaves a mN force near
    the centre that tilts the balance): the static error of every part is
    :func:`_eq6_error_percent` to 1e-8 (the static solve's scaled residual is 1e-9 and
    the orifice law's laminar smoothing below 1 kPa shifts the 7 MPa drop by 1e-8;
    measured 2e-10).  The standard test's error after its step is the same: Eq. 6 holds
    whatever the loads, and the run's flows are exact to the integrator's relative
    tolerance 1e-6 of Q_s, 1e-4 points (measured 4e-7)."""
    eff = Effects.ideal().without("stops")
    st = tolerance_study(tolerances={"dA_o": Tolerance(0.04)}, samples=16, seed=5,
                         effects=eff, dist="uniform")
    assert st.failed == 0 and st.static_failed == 0
    dA_o = st.X[:, 0]
    want = _eq6_error_percent(dA_o)
    np.testing.assert_allclose(st.values["error_static_percent"], want, rtol=1e-8)
    np.testing.assert_allclose(st.values["ess_static_percent"], np.abs(want), rtol=1e-8)
    np.testing.assert_allclose(st.values["error_percent"], want, rtol=0, atol=1e-4)
    np.testing.assert_allclose(st.values["ess_percent"], np.abs(want), rtol=0, atol=1e-4)
    # the sign: a larger orifice 1 sends more flow to branch 1; the magnitude: the
    # paper's Eq. 6 alone (50 |dA_o|) less the bypass share 2 Q_b/Q_s = 1.73 %
    assert np.all(np.sign(st.values["error_percent"]) == np.sign(dA_o))
    bypass = 2.0 * size_design(ValveDesign()).Q_bridge / QS
    assert bypass == pytest.approx(0.0173, abs=1e-4)
    np.testing.assert_allclose(st.values["ess_static_percent"] / (50.0 * np.abs(dA_o)),
                               1.0 - bypass, rtol=1e-8)


def test_orifice_mismatch_in_the_full_model():
    """With every effect on, the friction-free static error is still Eq. 6's: within
    2.5 % of 50 dA_o (the bypass takes 1.73 %; flow forces and leakage, symmetric at
    50:50, act on the mismatch only at second order: measured 0.1 %), and with dA_o the
    only deviation it is strictly increasing in dA_o, so its rank correlation is 1."""
    st = tolerance_study(tolerances={"dA_o": Tolerance(0.02)}, samples=12, seed=2)
    dA_o = st.X[:, 0]
    ratio = st.values["error_static_percent"] / (50.0 * dA_o)
    assert np.all(np.abs(ratio - 1.0) < 0.025)
    ranked = st.drivers()["error_static_percent"]
    assert ranked[0]["name"] == "dA_o" and ranked[0]["spearman"] == pytest.approx(1.0,
                                                                                 abs=1e-12)


# ------------------------------------------------------------------ sampling
def test_sampler_stratifies_every_column():
    """Latin hypercube: in each column every one of the N equal-probability strata holds
    exactly one sample (uniform: the strata are N equal intervals of [-1, 1])."""
    z = sample_deviations(50, 3, seed=11, dist="uniform")
    assert z.shape == (50, 3) and np.all(np.abs(z) <= 1.0)
    for j in range(3):
        strata = np.floor((z[:, j] + 1.0) / 2.0 * 50).astype(int)
        assert sorted(strata) == list(range(50))
    # normal: the strata are equal-probability intervals of the truncated normal
    zn = sample_deviations(50, 2, seed=11, dist="normal")
    lo = ndtr(-SIGMA_PER_BAND)
    u = (ndtr(zn * SIGMA_PER_BAND) - lo) / (1.0 - 2.0 * lo)
    for j in range(2):
        assert sorted(np.floor(u[:, j] * 50).astype(int)) == list(range(50))


def test_normal_band_is_three_sigma_truncated():
    """The normal reading: sigma = band/3, truncated at the band.  The standard
    deviation of a normal truncated at +-3 sigma is sigma sqrt(1 - 2 c phi(c) /
    (2 Phi(c) - 1)) with c = 3 (0.9866 sigma); stratified sampling estimates it to well
    under 1 % with 4000 samples (a plain sample would be within 1.1 % at 1 sigma)."""
    z = sample_deviations(4000, 1, seed=1, dist="normal")[:, 0]
    c = SIGMA_PER_BAND
    factor = math.sqrt(1.0 - 2.0 * c * norm.pdf(c) / (2.0 * norm.cdf(c) - 1.0))
    assert factor == pytest.approx(0.9866, abs=1e-4)
    assert np.std(z) == pytest.approx(factor / c, rel=0.01)
    assert np.max(np.abs(z)) <= 1.0 and np.max(np.abs(z)) > 0.95
    # uniform over the band: std = band / sqrt(3)
    zu = sample_deviations(4000, 1, seed=1, dist="uniform")[:, 0]
    assert np.std(zu) == pytest.approx(1.0 / math.sqrt(3.0), rel=0.01)


def test_same_seed_same_parts_other_seed_other_parts():
    a = sample_deviations(20, 4, seed=7)
    assert np.array_equal(a, sample_deviations(20, 4, seed=7))
    assert not np.allclose(a, sample_deviations(20, 4, seed=8))


# ------------------------------------------------------------------ drivers
def test_first_order_index_closed_forms():
    """Var(E[y|x])/Var(y) with equal-count bins: y = x uniform gives 1 - 1/M^2 (the
    within-bin variance of a uniform of width 1/M is (1/M)^2/12 of the total 1/12); an
    independent y gives the noise (M - 1)/(N - 1) (the between-bin share of pure noise,
    a Beta((M-1)/2, (N-M)/2) with sd about sqrt(2 (M-1))/N = 0.005 here); y = x^2 on a
    symmetric x has no rank correlation (|rho| < 4/sqrt(N) at 4 sd) but is explained."""
    rng = np.random.default_rng(0)
    n, bins = 2000, 45
    x = rng.uniform(-1.0, 1.0, n)
    assert first_order_index(x, x, bins) == pytest.approx(1.0 - 1.0 / bins**2, abs=2e-3)
    noise = first_order_index(x, rng.normal(size=n), bins)
    assert noise == pytest.approx((bins - 1) / (n - 1), abs=0.02)
    y = x**2
    assert abs(spearmanr(x, y).statistic) < 4.0 / math.sqrt(n)
    assert first_order_index(x, y, bins) > 0.99
    # additive: y = x1 + 2 x2 with independent uniforms -> shares 1/5 and 4/5
    x2 = rng.uniform(-1.0, 1.0, n)
    y = x + 2.0 * x2
    assert first_order_index(x, y, bins) == pytest.approx(0.2, abs=0.04)
    assert first_order_index(x2, y, bins) == pytest.approx(0.8, abs=0.04)
    assert first_order_index(x, np.ones(n)) is None  # nothing to explain


# ------------------------------------------------------------------ failures, yield
@pytest.fixture(scope="module")
def clearance_study():
    """V_b0 +-1.5e-6 m^3 (uniform) on 2e-6: a part whose end chamber the stroke could
    empty (V_b0 <= pi r^2 x_stop = 0.83e-6 m^3) cannot be built (ValveDesign refuses it;
    a clearance band that crosses zero is refused up front, see below)."""
    return tolerance_study(tolerances={"V_b0": Tolerance(1.5e-6)}, samples=12, seed=7,
                           dist="uniform")


def test_unbuildable_parts_are_counted_not_raised(clearance_study):
    st = clearance_study
    d = ValveDesign()
    refused = st.X[:, 0] <= math.pi * d.r**2 * d.x_stop  # exactly these parts
    assert 0 < refused.sum() < st.samples
    assert st.failed == int(refused.sum())
    assert [f["sample"] for f in st.failures] == list(np.flatnonzero(refused))
    assert all(f["stage"] == "design" and "swept volume" in f["message"]
               for f in st.failures)
    assert np.all(np.isnan(st.values["ess_percent"][refused]))
    assert not st.good[refused].any()  # a failed part is a bad part
    d = st.to_dict()
    assert d["failed"] == st.failed
    assert list(d["failure_reasons"].values()) == [st.failed]  # one reason, numbers aside
    assert d["metrics"]["ess_percent"]["n"] == st.samples - st.failed


def test_ess_against_the_nominal_split_is_eq8(clearance_study):
    """simulate judges a part against the designed split (Scenario.prepare leaves dA_o
    out of it), so the study's %E_ss (|Eq. 7 - (s1 - s2)|, from the steady flows'
    difference) equals the run's own Eq. 8 (the two flows' deviations, window means): at
    a steady state Q_L1 + Q_L2 = Q_s, so both are |e| (round-off and the window's 1e-9
    drift)."""
    st = clearance_study
    ok = st.ok
    np.testing.assert_allclose(st.values["ess_percent"][ok],
                               st.values["ess_run_percent"][ok], rtol=1e-6, atol=1e-9)


def test_yield_against_goals(clearance_study):
    """Goals every built part meets -> the yield is the built share; a goal no part can
    meet -> 0; the nominal design misses the default goals (Table 3 sits near, not at,
    them), so its every_goal verdict is False."""
    st = clearance_study
    built = 100.0 * (st.samples - st.failed) / st.samples
    assert st.stable[st.ok].all()
    loose = dataclasses.replace(st, goals={"steady_state_error": 10.0, "dynamic_error": 1e-3,
                                           "pressure_loss": 1e8})
    assert loose.yield_percent == pytest.approx(built)
    p = built / 100.0
    assert loose.yield_stderr_percent == pytest.approx(100 * math.sqrt(p * (1 - p) / 12))
    tight = dataclasses.replace(loose, goals={**loose.goals, "pressure_loss": 1.0})
    assert tight.yield_percent == 0.0
    assert st.to_dict()["nominal_meets"]["every_goal"] is False


# ------------------------------------------------------------------ library refusals
@pytest.mark.parametrize("tols, words", [
    ({"dA_x": Tolerance(0.01)}, "unknown design parameter 'dA_x'"),
    ({"dA_o": Tolerance(0.6)}, "leaves dA_o's accepted range"),
    ({"ddelta_1": Tolerance(0.1, relative=True)}, "ddelta_1's is 0"),
    ({"delta": Tolerance(1.5, relative=True)}, "leaves delta's accepted range"),
])
def test_bad_tolerances_are_refused(tols, words):
    with pytest.raises(ParameterError, match=words):
        tolerance_study(tolerances=tols, samples=2)


def test_tolerance_band_forms():
    assert Tolerance(0.1, relative=True).absolute("delta", 3e-6) == pytest.approx(3e-7)
    assert Tolerance(1e-6).absolute("ddelta_1", 0.0) == 1e-6
    with pytest.raises(ParameterError, match=">= 0"):
        Tolerance(-1e-6)
    with pytest.raises(ParameterError):
        tolerance_study(samples=1)


# ------------------------------------------------------------------ command line
def test_cli_200_samples_json_and_files(tmp_path, capsys):
    """The interface keys through the batch path, with the files of --out.  The spread
    of the static error is Eq. 6's: std = 50 (1 - 2 Q_b/Q_s) std(dA_o) within 3 %
    (dA_o explains 96 % of its variance at the defaults, the other fields add the rest
    in quadrature: 2 % in std)."""
    code, out, err = run_cli(capsys, "tolerance", "--samples", "200", "--json",
                             "--out", str(tmp_path / "run"))
    assert code == 0, err
    res = json.loads(out)
    assert {"samples", "failed", "metrics", "yield_percent", "drivers"} <= set(res)
    assert res["samples"] == 200 and res["failed"] == 0
    for k in METRICS:
        s = res["metrics"][k]
        assert {"mean", "std", "p05", "p50", "p95"} <= set(s), k
        assert s["p05"] <= s["p50"] <= s["p95"], k
    assert 0.0 <= res["yield_percent"] <= 100.0
    assert set(res["tolerances"]) == set(DEFAULT_TOLERANCES)
    assert res["drivers"]["error_percent"][0]["name"] == "dA_o"
    files = {p.rsplit("/", 1)[-1] for p in res["files"]}
    assert files == {"tolerance.json", "samples.csv", "tolerance.png"}
    saved = json.loads((tmp_path / "run" / "tolerance.json").read_text())
    assert saved["metrics"] == res["metrics"]
    rows = (tmp_path / "run" / "samples.csv").read_text().splitlines()
    assert len(rows) == 201 and rows[0].startswith("sample,dA_o,")
    col = rows[0].split(",").index("dA_o")
    dA_o = np.array([float(r.split(",")[col]) for r in rows[1:]])
    want = 50.0 * (1.0 - 2.0 * size_design(ValveDesign()).Q_bridge / QS) * np.std(dA_o,
                                                                                   ddof=1)
    assert res["metrics"]["error_static_percent"]["std"] == pytest.approx(want, rel=0.03)


def test_cli_text_and_seed(capsys):
    argv = ("tolerance", "--samples", "4", "--seed", "9", "--no-default-tol",
            "--tol", "dA_o=±2%", "--tol", "dphi_2=+-0.5deg")
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    assert "metric" in out and "MPa" in out and "mL" in out and "yield:" in out
    assert "drivers" in out and "dA_o" in out and "+-0.5" in out
    # the same seed gives the same parts and numbers
    a = json.loads(run_cli(capsys, *argv, "--json")[1])
    b = json.loads(run_cli(capsys, *argv, "--json")[1])
    assert a["metrics"] == b["metrics"]
    assert a["tolerances"]["dphi_2"]["band"] == pytest.approx(math.radians(0.5))


@pytest.mark.parametrize("argv, words", [
    (["--tol", "dA_o=0.02"], "--tol 'dA_o=0.02' must have the form NAME=+-VALUE"),
    (["--tol", "dA_x=+-2%"], "unknown design parameter 'dA_x' (did you mean 'dA_o'?)"),
    (["--tol", "ddelta_1=+-1bar"], "--tol ddelta_1 = '1bar': a length is expected"),
    (["--tol", "ddelta_1=+--1um"], "the band must be a finite number >= 0"),
    (["--tol", "ddelta_1=±-1um"], "the band must be a finite number >= 0"),
    (["--tol", "ddelta_1=+-1%"], "a percentage is of the nominal value"),
    (["--tol", "delta=+-200%"], "--tol delta: +-6e-06 m: the band"),
    (["--tol", "dA_o=+-1%", "--tol", "dA_o=+-2%"], "--tol dA_o given twice"),
    (["--samples", "1"], "--samples: '1' is outside the accepted range [2, 20000]"),
    (["--samples", "20001"], "outside the accepted range [2, 20000]"),
    (["--seed", "-1"], "--seed: '-1' must be a whole number >= 0"),
    (["--goal", "foo=1"], "--goal 'foo=1': unknown objective"),
    (["--goal", "dynamic_error=5bar"], "a volume is expected"),
    (["--dist", "gauss"], "--dist: invalid choice"),
])
def test_cli_bad_input_exits_2(argv, words, capsys):
    code, out, err = run_cli(capsys, "tolerance", "--samples", "2", *argv) if \
        "--samples" not in argv else run_cli(capsys, "tolerance", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err
    assert "Traceback" not in err


def test_simulate_judges_a_mismatched_part_against_the_designed_split():
    """A part with dA_o = 0.02 is asked for the designed 50:50 split (Scenario.prepare
    leaves the mismatch out of the desired flows), so simulate's %E_ss moves by about
    50 |dA_o| (1 - 2 Q_b/Q_s) = 0.98 points (docs/model.md Sec. 5.2, 16), not by the
    0.04 points it would against the part's own Eq. 6 ratio.  The run's stuck spool sits
    in its dead band (+-0.1 %), hence the 0.15-point tolerance."""
    from flowdivider.design import ValveDesign
    from flowdivider.simulation import simulate

    part = ValveDesign().with_values(dA_o=0.02)
    ess = simulate(part).metrics["ess_percent"]
    assert abs(ess - 50 * 0.02 * (1 - 2 * 0.0173)) < 0.15


def test_a_clearance_band_that_closes_the_gap_is_refused_up_front():
    """delta = 3 um: ddelta_1 +-5 um would close side 1's clearance for some parts, and
    with delta itself +-10 % so would +-2.9 um (3 - 0.3 - 2.9 < 0): refused before any
    run, naming the band."""
    with pytest.raises(ParameterError, match="ddelta_1 = \\+-5e-06 m"):
        tolerance_study(tolerances={"ddelta_1": Tolerance(5e-6)}, samples=4)
    with pytest.raises(ParameterError, match="reaches -2e-07 m"):
        tolerance_study(tolerances={"ddelta_1": Tolerance(2.9e-6),
                                    "delta": Tolerance(0.1, relative=True)}, samples=4)


def test_too_few_parts_give_no_variance_shares(capsys):
    """Two parts: one per class, every share would be 1; shares None, the text says why."""
    st = tolerance_study(samples=2, static=False)
    assert all(r["first_order"] is None for rows in st.drivers().values() for r in rows)
    code, out, _ = run_cli(capsys, "tolerance", "--samples", "2", "--no-static")
    assert code == 0 and "too few parts" in out


def test_the_adjusted_share_removes_the_correlation_ratios_bias():
    """For y independent of x the correlation ratio over m classes averages (m-1)/(n-1)
    (0.091 at n = 100, m = 10); Kelley's epsilon squared averages 0 (floored at 0 it
    is then small and positive: under 0.02 here, 400 repetitions), and an exact
    dependence keeps its share (y = x: 1 - 1/m^2 = 0.99 -> 0.99)."""
    from flowdivider.studies.tolerance import adjusted_share

    rng = np.random.default_rng(11)
    raw, adj = [], []
    for _ in range(400):
        x, y = rng.random(100), rng.random(100)
        s1 = first_order_index(x, y, bins=10)
        raw.append(s1)
        adj.append(adjusted_share(s1, 100, 10))
    assert np.mean(raw) == pytest.approx(9 / 99, rel=0.1)
    assert np.mean(adj) < 0.02
    x = rng.random(100)
    assert adjusted_share(first_order_index(x, x, bins=10), 100, 10) > 0.98
    assert adjusted_share(None, 100, 10) is None and adjusted_share(0.5, 10, 10) is None
