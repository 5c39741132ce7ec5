"""A steady state that is real (issue 10, point 2): simulation/steadiness.py and the
records of ``simulate``/``simulate_batch`` that end when steady.

What must hold (issue 10, "What must be true"): ``%E_ss`` of the rig test (154, 430,
1459 kPa, dP_L 1630 kPa) and of the standard test changes by less than 2 % (relative)
between the default record and one four times longer, and by less than 2 % when the
friction model's numerical parameter ``v_eps`` is refined tenfold or its presliding
stiffness ``sigma0`` changed tenfold; the steady check catches a drift that would move
``%E_ss`` by 0.01 points and passes a stuck spool.

The reference backend (scipy Radau) is used for the physics; test_backends.py checks
the compiled one against it.
"""

from __future__ import annotations

import numpy as np
import pytest

import flowdivider as fd
from flowdivider.errors import ParameterError
from flowdivider.simulation import run as run_mod
from flowdivider.simulation import simulate, simulate_batch
from flowdivider.simulation.steadiness import (
    DRIFT_TOL,
    V_REST,
    check_steadiness,
    check_steadiness_rows,
    eq8_error,
    final_window,
    projected_drift,
)

BACKEND = "scipy"
#: issue 10's acceptance: < 2 % relative change of %E_ss
REL = 0.02

SCENARIOS = {
    "rig-154kPa": lambda **o: fd.rig_test(154e3, 1630e3, **o),
    "rig-430kPa": lambda **o: fd.rig_test(430e3, 1630e3, **o),
    "rig-1459kPa": lambda **o: fd.rig_test(1459e3, 1630e3, **o),
    "standard": lambda **o: fd.standard_test(**o),
}


@pytest.fixture(scope="module")
def auto():
    """Each scenario with its default record (extended until steady)."""
    return {k: simulate(None, make(), backend=BACKEND) for k, make in SCENARIOS.items()}


# ------------------------------------------------------------------- the criterion


def test_a_linear_drift_that_would_move_ess_by_001_points_is_caught():
    """Synthetic record: %E_ss drifting linearly so that over the post-step record T it
    would move by 0.01 points.  The projected drift |s| T is exactly 0.01 (least
    squares recovers a straight line exactly), twice DRIFT_TOL: not steady.  Half of
    that drift rate (0.005 over T, at the tolerance) passes only just, and a constant
    error passes."""
    t = np.linspace(0.0, 3.0, 1501)
    step, T = 0.5, 2.5
    for total, steady in ((0.01, False), (0.004, True), (0.0, True)):
        e = 2.0 + total * (t - step) / T
        st = check_steadiness(t, e, step)
        assert st.ess_drift == pytest.approx(total, abs=1e-12)
        assert st.steady is steady, (total, st)
        assert st.at_rest is None  # no spool speed: a measured record


def test_a_stuck_spool_and_an_exponential_settling_pass():
    """A stuck LuGre spool (speed ~1e-15 m/s, constant flows) and a first-order settling
    after many time constants (tau = 0.05 s, 50 tau of record) are steady; the same
    settling cut after 3 tau is not (remaining change 0.05 e^-3 = 2.5e-3 points, but its
    slope projected over the record is 0.05/tau e^-3 T = 0.05 points)."""
    t = np.linspace(0.0, 3.0, 1501)
    stuck = check_steadiness(t, np.full(t.size, 2.07), 0.5, v=np.full(t.size, 1e-15))
    assert stuck.steady and stuck.at_rest and stuck.v_max == pytest.approx(1e-15)
    e = 2.0 + 0.05 * np.exp(-np.clip(t - 0.5, 0, None) / 0.05)
    assert check_steadiness(t, e, 0.5).steady
    t3 = t[t <= 0.5 + 3 * 0.05 + 1e-12]
    short = check_steadiness(t3, e[: t3.size], 0.5)
    assert not short.steady and "drifts" in short.reason


def test_a_moving_spool_is_not_at_rest():
    """Constant flows but the spool speed above V_REST over the final window: not steady,
    and the reason names the speed."""
    t = np.linspace(0.0, 2.0, 1001)
    st = check_steadiness(t, np.full(t.size, 0.05), 0.4, v=np.full(t.size, 10 * V_REST))
    assert not st.steady and st.at_rest is False
    assert "spool still moves" in st.reason


def test_projected_drift_ignores_noise_it_cannot_resolve():
    """Least-squares slope and its standard error (Montgomery & Runger Sec. 11-4): white
    noise of 0.1 points has a slope whose projection exceeds DRIFT_TOL but is not
    significant (< 3 SE), so a noisy measured record is not called unsteady for it."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 201)
    e = 1.0 + 0.1 * rng.standard_normal(t.size)
    drift, se = projected_drift(t, e[None, :], 10.0)
    assert drift[0] > DRIFT_TOL
    assert check_steadiness(t, e, 0.0).steady
    # and the slope of an exact line is exact, with no error
    drift, se = projected_drift(t, (3.0 * t)[None, :], 2.0)
    assert drift[0] == pytest.approx(6.0) and se[0] == pytest.approx(0.0, abs=1e-9)


def test_eq8_error_pointwise():
    """Eq. 8 at every sample: (|Q1 - s1 Qs| + |Q2 - s2 Qs|)/Qs 100 (hand values)."""
    e = eq8_error(np.array([0.51, 0.5]), np.array([0.49, 0.5]), np.array([1.0, 1.0]),
                  0.5, 0.5)
    assert e == pytest.approx([2.0, 0.0])


# ------------------------------------------------------------------- the simulations


def test_a_rig_record_cut_short_is_not_steady(auto):
    """Table 4 row 1 with the old 3 s record: the spool still slides (|v| ~ 5e-6 m/s) and
    %E_ss reads 0.19 points above the steady value; the check must say not steady (it
    catches a drift of 0.01 points, this is twenty times more)."""
    short = simulate(None, fd.rig_test(154e3, 1630e3, t_end=3.0), backend=BACKEND)
    assert short.record == {"t_end": 3.0, "fixed": True, "limit": 3.0}
    assert not short.metrics["steady"] and not short.steadiness["steady"]
    assert short.steadiness["v_max"] > 100 * V_REST
    steady = auto["rig-154kPa"].metrics["ess_percent"]
    assert abs(short.metrics["ess_percent"] - steady) > 0.01


def test_a_stuck_spool_is_steady(auto):
    """With LuGre friction the spool sticks: at the end of each auto record its speed has
    decayed far below V_REST (docstring of steadiness.py: ~1e-13..1e-15 m/s)."""
    for name, r in auto.items():
        assert r.metrics["steady"], (name, r.steadiness)
        assert r.steadiness["v_max"] < 1e-3 * V_REST, name
        assert not r.record["fixed"] and r.record["t_end"] <= r.record["limit"]


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_ess_does_not_depend_on_the_record(auto, name):
    """Default (auto) record against a fixed record four times longer: < 2 %."""
    r = auto[name]
    longer = simulate(None, SCENARIOS[name](t_end=4 * r.record["t_end"]), backend=BACKEND)
    assert longer.metrics["steady"]
    assert longer.metrics["ess_percent"] == pytest.approx(r.metrics["ess_percent"], rel=REL)


@pytest.mark.parametrize("change", [{"v_eps": 1e-10}, {"sigma0": 4e7}, {"sigma0": 4e5}],
                         ids=["v_eps/10", "sigma0x10", "sigma0/10"])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_ess_does_not_depend_on_the_friction_numerics(auto, name, change):
    """v_eps (the |v| smoothing of the bristle equation, numerical) refined tenfold
    (1e-9 -> 1e-10 m/s), and the presliding stiffness sigma0 changed tenfold either way
    (4e6 -> 4e7, 4e5 N/m): %E_ss within 2 % of the design's."""
    d = fd.ValveDesign.paper_optimum().with_values(**change)
    r = simulate(d, SCENARIOS[name](), backend=BACKEND)
    assert r.metrics["steady"]
    assert r.metrics["ess_percent"] == pytest.approx(auto[name].metrics["ess_percent"],
                                                     rel=REL)


def test_an_explicit_t_end_fixes_the_record():
    """t_end as an option (standard_test(t_end=), rig_test(..., t_end=)) is kept even when
    the record is not steady; t_max caps an auto record (then reported not steady)."""
    r = simulate(None, fd.standard_test(t_end=1.0), backend=BACKEND)
    assert r.t[-1] == pytest.approx(1.0) and r.record["fixed"]
    capped = simulate(None, fd.rig_test(154e3, 1630e3, t_max=4.0), backend=BACKEND)
    assert capped.record == {"t_end": 4.0, "fixed": False, "limit": 4.0}
    assert not capped.metrics["steady"]


def test_a_continued_record_equals_a_longer_run():
    """Continuing a run from its last state (the integrator restarts there as at an input
    discontinuity) gives the run integrated in one go to the same length: %E_ss within
    1e-4 points (both at rtol 1e-6; the restart changes only the step sequence)."""
    auto = simulate(None, fd.standard_test(), backend=BACKEND)  # 1 s, continued to 2 s
    assert auto.record["t_end"] == pytest.approx(2.0)
    once = simulate(None, fd.standard_test(t_end=2.0), backend=BACKEND)
    assert np.array_equal(auto.t, once.t)
    assert auto.metrics["ess_percent"] == pytest.approx(once.metrics["ess_percent"],
                                                        abs=1e-4)
    assert np.max(np.abs(auto.QL1 - once.QL1)) < 1e-4 * 1e-3  # 0.01 % of Q_s


def test_a_batch_continues_only_the_unsteady_rows(monkeypatch):
    """Designs inside the bounds need 2, 4 or 8 s of the standard test; the batch
    continues only those not steady after the first record (2 s), and each row equals
    its single run."""
    from test_backends import _random_designs

    designs = _random_designs(6, seed=10)
    first = fd.standard_test().t_end
    fixed = simulate_batch(designs, fd.standard_test(t_end=first))
    unsteady = [i for i, s in enumerate(fixed.summaries) if not s["metrics"]["steady"]]
    assert 0 < len(unsteady) < len(designs)  # the sample mixes both kinds
    sizes = []
    real = run_mod.continue_runs

    def spy(preps, *args, **kw):
        sizes.append(len(preps))
        return real(preps, *args, **kw)

    monkeypatch.setattr(run_mod, "continue_runs", spy)
    b = simulate_batch(designs, fd.standard_test())
    assert sizes[0] == len(unsteady)
    for i, (d, s) in enumerate(zip(designs, b.summaries, strict=True)):
        assert s["metrics"]["steady"]
        assert (s["record"]["t_end"] > first) == (i in unsteady)
        single = simulate(d, fd.standard_test())
        assert s["record"] == single.record
        assert s["metrics"]["ess_percent"] == pytest.approx(
            single.metrics["ess_percent"], rel=1e-9, abs=1e-12)


def test_rows_accept_the_error_on_the_final_window_only():
    """``check_steadiness_rows`` reads the Eq. 8 error in the final window only, so the
    window's samples give the same verdict, drift and standard error as the whole
    record (a drifting and a steady row); any other length is refused, naming both."""
    t = np.linspace(0.0, 2.0, 401)
    E = np.vstack([0.05 + 0.02 * t, 0.05 + 0.0 * t])
    sel = final_window(t, 0.4)
    whole = check_steadiness_rows(t, E, 0.4)
    part = check_steadiness_rows(t, E[:, sel], 0.4)
    assert [r.to_dict() for r in whole] == [r.to_dict() for r in part]
    assert [r.steady for r in whole] == [False, True]
    with pytest.raises(ParameterError, match="E8 has 7 samples"):
        check_steadiness_rows(t, E[:, :7], 0.4)
