"""The dynamic model through its scenarios (issue 3's acceptance points).

The reference backend (scipy Radau) is used here; tests/test_backends.py checks the
compiled backend against it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flowdivider as fd
from flowdivider import model as m
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.named import get_scenario, ratio_step, rig_test, standard_test
from flowdivider.simulation import simulate
from flowdivider.simulation.reference import run_reference
from flowdivider.steady import ideal_flow_ratio, static_equilibrium

BACKEND = "scipy"


@pytest.fixture(scope="module")
def std():
    return simulate(fd.ValveDesign.paper_optimum(), standard_test(), backend=BACKEND)


def test_standard_test_matches_paper_section4(std):
    """Sec. 4 / Fig. 5: 50:50 and both loads at 10 MPa before the step, PL1 -> 15 MPa after.

    Tolerances: the initial state is the static equilibrium (exact to the solver
    tolerance 1e-6); the final PL1 differs from 15 MPa only by the valve's steady-state
    error, which moves the branch flow by well under 1 %, i.e. the pressure by < 2 %.
    """
    i = std.initial
    assert i["QL1"] / i["QL2"] == pytest.approx(1.0, rel=1e-6)
    assert i["PL1"] == pytest.approx(10e6, rel=1e-4)
    assert i["PL2"] == pytest.approx(10e6, rel=1e-4)
    f = std.final
    assert f["PL1"] == pytest.approx(15e6, rel=0.02)
    assert f["PL2"] == pytest.approx(10e6, rel=0.02)
    # the dip and recovery of Fig. 5: QL1 falls at the step (its load got harder),
    # then the spool moves (x > 0 opens orifice 1) and brings it back
    after = std.t > 0.4
    q1 = std.QL1[after]
    assert q1.min() < 0.95 * i["QL1"]
    assert abs(f["QL1"] - i["QL1"]) < 0.01 * i["QL1"]
    assert std.x[-1] > 1e-4
    assert std.stable
    assert std.metrics["settling_time"] < 0.6


def test_mass_conservation_and_load_law_at_steady_state(std):
    """No leakage leaves to tank: QL1 + QL2 = Qs at a steady state (continuity, Merritt
    Ch. 3); each load orifice obeys Q = Cd A sqrt(2 PL/rho) (paper Eq. 2)."""
    d = std.design
    qs = std.Qs[-1]
    assert std.QL1[-1] + std.QL2[-1] == pytest.approx(qs, rel=1e-4)
    for q, pl, a in ((std.QL1[-1], std.PL1[-1], std.A_L1[-1]),
                     (std.QL2[-1], std.PL2[-1], std.A_L2[-1])):
        assert q == pytest.approx(d.Cd * a * math.sqrt(2 * pl / d.rho), rel=1e-6)


@pytest.mark.parametrize("phi_frac", [0.3, 0.4, 0.6, 0.7])
def test_ideal_model_steady_ratio_is_eq6(phi_frac):
    """Ideal model (no flow forces, friction, leakage) settles at Eq. 6's ratio within 1 %:
    the bridge's bypass flow (~1.7 % of branch flow) is the only allowed difference."""
    sc = standard_test(phi_frac=phi_frac)
    res = simulate(None, sc, backend=BACKEND, effects=m.Effects.ideal())
    ratio = res.final["flow_ratio"]
    assert ratio == pytest.approx(ideal_flow_ratio(phi_frac), rel=0.01)
    # and before the step (other load pressures): the same ratio, load-independent
    assert res.initial["flow_ratio"] == pytest.approx(ratio, rel=2e-3)


def _ess(design=None, scenario=None, effects=None) -> float:
    return simulate(design, scenario or standard_test(), backend=BACKEND,
                    effects=effects).metrics["ess_percent"]


def test_effects_move_the_steady_state_error_as_the_physics_says():
    """Flow forces and friction create the steady-state error; the ideal valve has almost
    none; a larger fixed-orifice drop reduces it; a larger load difference increases it
    (paper Sec. 4-5 and Tables 4-5).

    Each effect alone creates error (ideal < 20 % of either).  Together they need not
    add: flow forces shift the spool's equilibrium past the error-free position, and
    friction stops the approaching spool short of it, so the combined error is smaller
    than flow forces alone (with LuGre friction and the record extended until steady,
    issue 10: 0.059 % against 0.160 % for Table 3, friction alone 0.100 %, ideal
    0.0002 %); tested as such.
    """
    full = _ess()
    ideal = _ess(effects=m.Effects.ideal())
    only_fric = _ess(effects=m.Effects().without("flow_forces"))
    only_ff = _ess(effects=m.Effects().without("friction"))
    assert ideal < 0.2 * only_fric
    assert ideal < 0.2 * only_ff
    assert full < only_ff
    # larger load difference after the step (PL1 17.5 MPa instead of 15): larger error
    assert _ess(scenario=standard_test(PL1_after=17.5e6)) > full


@pytest.mark.xfail(strict=True, reason=(
    "issue 10: with LuGre friction (a spool that sticks at the stick band's edge) a "
    "larger fixed-orifice share PoPt no longer lowers %E_ss: PoPt 0.7 / 0.9 / 0.95 give "
    "0.036 / 0.059 / 0.071 % (scipy, records until steady); reported to the lead"))
def test_larger_fixed_orifice_share_lowers_the_error():
    """Paper Sec. 4 (and Table 1's PoPt column): a larger fixed-orifice share of the drop
    (PoPt) at the same total drop gives a smaller steady-state error."""
    full = _ess()
    d = fd.ValveDesign.paper_optimum()
    hi = _ess(design=d.with_values(PoPt=0.95))
    lo = _ess(design=d.with_values(PoPt=0.7))
    assert hi < full < lo


def test_rig_trends_table_4():
    """Rig scenario: error falls as dP_fixed rises (Table 4), records until steady
    (issue 10: 2.17 / 0.79 / 0.23 % with LuGre friction; paper 2.4 / 1.1 / 0.45 %)."""
    runs = [simulate(None, rig_test(dP_fixed=dp, dP_L=1630e3), backend=BACKEND)
            for dp in (154e3, 430e3, 1459e3)]
    assert all(r.metrics["steady"] for r in runs)
    e = [r.metrics["ess_percent"] for r in runs]
    assert e[0] > e[1] > e[2]
    cu = [abs(r.metrics["ecudy"]) for r in runs]  # Table 4: |E_CUDY| 0.712 > 0.549 > 0.386 L
    assert cu[0] > cu[1] > cu[2]


@pytest.mark.xfail(strict=True, reason=(
    "issue 10: with LuGre friction the Table 5 trend is reversed: dP_L 679 / 1649 / "
    "3350 kPa give %E_ss 0.90 / 0.64 / 0.33 % (scipy, records until steady); reported "
    "to the lead"))
def test_rig_trend_table_5():
    """Rig scenario: error grows with the load difference dP_L (Table 5)."""
    e = [simulate(None, rig_test(dP_fixed=534e3, dP_L=dl, Qs=4.96e-4), backend=BACKEND)
         .metrics["ess_percent"] for dl in (679e3, 1649e3, 3350e3)]
    assert e[0] < e[1] < e[2]


def test_ratio_step_moves_ratio_the_way_eq6_predicts():
    """Fig. 13: rotating the spool to phi_frac < 0.5 raises Q_L1/Q_L2 (Eq. 6)."""
    res = simulate(None, ratio_step(0.35), backend=BACKEND)
    assert res.initial["flow_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert res.final["flow_ratio"] > 1.2
    assert res.final["flow_ratio"] == pytest.approx(ideal_flow_ratio(0.35), rel=0.05)


def test_solver_failure_is_an_error_naming_the_time():
    """A non-physical parameter vector (NaN mass) must raise, never return NaN states."""
    prep = standard_test().prepare()
    y0 = static_equilibrium(prep.p, prep.u0)
    p = prep.p.copy()
    p[m.P_MASS] = math.nan
    with pytest.raises(SolverError, match=r"t = "):
        run_reference(y0, p, prep.segs, prep.t_out)


def test_result_exports(std, tmp_path):
    """SimulationResult: interface attributes, CSV with header, DataFrame, plot files."""
    for name in ("t", "Qs", "QL1", "QL2", "Ps", "Pa1", "Pa2", "PL1", "PL2", "Pb1", "Pb2",
                 "x", "v"):
        assert getattr(std, name).shape == std.t.shape
    path = std.to_csv(tmp_path / "ts.csv")
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert data["QL1"] == pytest.approx(std.QL1, rel=1e-9)
    df = std.to_dataframe()
    assert list(df.columns)[:2] == ["x", "v"]
    for suffix in ("png", "svg"):
        assert std.plot(tmp_path / f"r.{suffix}").stat().st_size > 1000


def test_scenario_options_validated():
    with pytest.raises(ParameterError, match="scenario"):
        get_scenario("nosuch")
    with pytest.raises(ParameterError, match="phi_frac"):
        standard_test(phi_frac=1.2)
    with pytest.raises(ParameterError, match="unknown scenario option"):
        standard_test(nosuch=1)
    with pytest.raises(ParameterError, match="dP_L"):
        rig_test(dP_L=-1.0)


def test_reference_work_limit_is_a_clear_error():
    """A run that needs more than ``max_nfev`` right-hand-side calls stops with a
    SolverError naming the time, instead of running for minutes."""
    prep = standard_test().prepare()
    y0 = static_equilibrium(prep.p, prep.u0)
    with pytest.raises(SolverError, match=r"gave up at t = .* after 500 right-hand-side"):
        run_reference(y0, prep.p, prep.segs, prep.t_out, max_nfev=500)


def test_stack_rows_is_np_stack_and_copies_only_when_it_must():
    """``run.stack_rows`` gives ``np.stack``'s values in every case; consecutive rows of
    one array (a batch's histories) and a single array come back as read-only views,
    anything else as a copy (of only the leading columns a reader asks for)."""
    from flowdivider.simulation.run import stack_rows

    B = np.empty((5, 4, 3))
    B[:] = np.arange(60.0).reshape(5, 4, 3)
    cases = {"consecutive": ([B[1], B[2], B[3]], True), "all": (list(B), True),
             "one": ([B[2]], True), "gap": ([B[0], B[2]], False),
             "reversed": ([B[3], B[2]], False),
             "separate": ([np.ones((4, 3)), np.zeros((4, 3))], False)}
    for name, (rows, view) in cases.items():
        got = stack_rows(rows)
        assert np.array_equal(got, np.stack(rows)), name
        assert np.shares_memory(got, B) is view, name
    assert not stack_rows([B[1], B[2]]).flags.writeable
    assert not stack_rows([B[1]]).flags.writeable
    # a reader of the leading columns only: a view keeps every column, a copy holds
    # just those (the same values in them)
    for name, (rows, view) in cases.items():
        got = stack_rows(rows, 2)
        assert got.shape[-1] == (3 if view else 2), name
        assert np.array_equal(got[..., :2], np.stack(rows)[..., :2]), name
        assert np.shares_memory(got, B) is view, name
    assert stack_rows([B[0], B[2]], 3).shape == (2, 4, 3)  # all of them: a plain copy


def test_a_scenario_time_given_as_a_numpy_scalar_still_simulates():
    """The output grid is cached per distinct grid; a numpy 0-d field (not hashable)
    gives the same grid and run as the float."""
    from dataclasses import replace

    from flowdivider.scenarios import standard_test

    sc = standard_test()
    odd = replace(sc, step_time=np.array(sc.step_time))
    assert np.array_equal(odd.output_times(), sc.output_times())
    assert simulate(None, odd).metrics["ess_percent"] == simulate(None, sc).metrics[
        "ess_percent"]


@settings(max_examples=300, deadline=None)
@given(n=st.integers(0, 3000), chunk=st.integers(1, 300))
def test_pipeline_chunks_cover_the_batch_in_order(n, chunk):
    """The fast backend's chunks (``batch._chunks``) are the designs in order, each once,
    none longer than ``chunk``; the first and the last are small (the collecting
    thread waits for the first, and works alone after the last), the others at least
    ``MIN_CHUNK`` and, where ``chunk`` allows, no more than ``LATER_CHUNKS`` of them
    (and the split-off last one)."""
    from flowdivider.simulation import batch as b

    chunks = b._chunks(n, chunk)
    assert [i for c in chunks for i in c] == list(range(n))
    assert all(len(c) <= chunk for c in chunks)
    assert len(chunks[0]) <= b.FIRST_CHUNK
    assert len(chunks[-1]) <= 2 * b.LAST_CHUNK
    assert all(len(c) >= min(chunk, b.MIN_CHUNK) for c in chunks[1:-1])
    if chunk * b.LATER_CHUNKS >= n:
        assert len(chunks) - 1 <= b.LATER_CHUNKS + 1


@settings(max_examples=40, deadline=None)
@given(m=st.integers(1, 400), workers=st.integers(1, 4), threads=st.integers(1, 3))
def test_tasks_are_each_integrated_once_whoever_takes_them(m, workers, threads):
    """``rosenbrock.Tasks`` (a batch's designs that the collecting thread may help
    integrate): drained by several threads at once, every design is run exactly once,
    in runs of designs that tile ``0..m``, and ``wait`` returns only when all are done."""
    import threading
    import time

    from flowdivider.simulation.rosenbrock import Tasks

    seen = np.zeros(m, dtype=int)
    lock = threading.Lock()

    def run(lo, hi):
        time.sleep(1e-5)
        with lock:
            seen[lo:hi] += 1

    tasks = Tasks(run, m, workers)
    pool = [threading.Thread(target=tasks.drain) for _ in range(threads - 1)]
    for t in pool:
        t.start()
    tasks.drain()
    tasks.wait()
    assert seen.tolist() == [1] * m  # all done when wait returns
    for t in pool:
        t.join()


def test_tasks_wait_for_a_task_still_running_and_stop_on_a_failure():
    """``Tasks.wait`` returns only once a task another thread took has finished (it is
    held on an event here); a task that raises abandons the rest: the other threads
    take no more, and ``wait`` raises instead of reporting designs never integrated."""
    import threading
    import time

    from flowdivider.simulation.rosenbrock import Tasks

    release, started = threading.Event(), threading.Event()
    done = []

    def run(lo, hi):
        if lo == 0:
            started.set()
            release.wait()
        done.append(lo)

    tasks = Tasks(run, 40, 2)
    other = threading.Thread(target=tasks.drain)
    other.start()
    started.wait()
    tasks.drain()  # the rest, on this thread
    waiter = threading.Thread(target=tasks.wait)
    waiter.start()
    time.sleep(0.05)
    assert waiter.is_alive()  # task 0 still runs on the other thread
    release.set()
    waiter.join(5)
    other.join(5)
    assert not waiter.is_alive() and sorted(done) == sorted(set(done)) and 0 in done

    def failing(lo, hi):
        if lo >= 10:
            raise ZeroDivisionError("task failed")

    tasks = Tasks(failing, 40, 2)
    with pytest.raises(ZeroDivisionError):
        tasks.drain()
    tasks.drain()  # nothing more is handed out
    with pytest.raises(RuntimeError, match="abandoned"):
        tasks.wait()


def test_shared_tasks_on_more_threads_give_the_serial_numbers():
    """A batch whose designs are shared as tasks (``run_fast_batch(share=)``), helped by
    the sharer's thread and, as on a machine with more cores, a pool of two more
    threads (``workers=4``), integrates each design to the bit as one serial run does."""
    import threading

    from flowdivider.simulation._outputs import guesses_nb
    from flowdivider.simulation.fast import equilibrium_fast_batch, run_fast_batch

    base = fd.ValveDesign.paper_optimum()
    preps = [standard_test().prepare(base.with_values(r=base.r * (1 + 0.01 * k)))
             for k in range(12)]
    P = np.array([p.p for p in preps])
    U0 = np.array([p.u0 for p in preps])
    Y0, ok = equilibrium_fast_batch(guesses_nb(P, U0), P, U0)
    assert ok.all()
    segs = [p.segs for p in preps]
    serial = run_fast_batch(Y0, P, segs, preps[0].t_out, parallel=False, check=False)
    helpers = []

    def share(tasks):
        t = threading.Thread(target=tasks.drain)
        t.start()
        helpers.append(t)

    shared = run_fast_batch(Y0, P, segs, preps[0].t_out, check=False, workers=4,
                            share=share)
    for t in helpers:
        t.join()
    assert np.array_equal(shared.Y, serial.Y) and (shared.status == 0).all()
    assert np.array_equal(shared.n_steps, serial.n_steps)


def test_a_design_the_scenario_cannot_size_fails_before_anything_compiles(monkeypatch):
    """``simulate`` prepares the scenario before it announces a fast integration (which,
    on a cold cache, builds the compiled core first, about 9 s): a ``ParameterError`` of
    the preparation comes at once, and no build starts for it."""
    from flowdivider.scenarios.scenario import Scenario
    from flowdivider.simulation import fast

    started = []
    monkeypatch.setattr(fast, "expect_integration", lambda: started.append(True))

    def refuse(self, design=None, effects=None):
        raise ParameterError("cannot size this design (test)")

    monkeypatch.setattr(Scenario, "prepare", refuse)
    with pytest.raises(ParameterError, match="cannot size"):
        simulate(None, standard_test())
    assert started == []
