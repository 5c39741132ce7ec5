"""One post-processing path over one run or many (issue 11, point 3).

* :func:`step_metrics_batch` is the one implementation of Eqs. 7-14 over rows: checked
  here on several closed-form responses at once (each row against its own closed form)
  and against :func:`step_metrics` row by row;
* ``simulate()`` is ``simulate_batch`` with one design (same summary code, so the same
  numbers to rounding), and a batch's rows equal the single runs of its designs;
* a failing design is recorded with the :class:`RunStatus` of the stage that failed,
  and the rest of its chunk completes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import flowdivider as fd
from flowdivider import model as m
from flowdivider.analysis.metrics import METRIC_KEYS, step_metrics, step_metrics_batch
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.named import rig_test, standard_test
from flowdivider.simulation import RunStatus, simulate, simulate_batch
from flowdivider.steady import static_equilibrium

# ---------------------------------------------------------------------------------------
# the vectorised core on closed-form responses
# ---------------------------------------------------------------------------------------

STEP, TC = 0.3, 0.2
#: dt = 20 us, 200 samples per time constant of the fastest row (T = 4 ms); the record
#: lasts 50 T of the slowest row after the step (see tests/test_metrics.py for why
#: this bounds the trapezoid and interpolation errors far below REL)
T_GRID = np.arange(0.0, STEP + 0.5 + 1e-9, 2e-5)
REL = 1e-3

#: rows: source flow, phi_frac, cda_ratio, branch offsets d1, d2 and transient a, b
#: (fractions of Q_s), time constant T
ROWS = [
    (1.0e-3, 0.5, 1.0, 0.004, -0.004, 0.05, 0.05, 0.010),     # 50:50, paper standard flow
    (1.0e-3, 0.3, 1.0, -0.006, 0.006, -0.08, -0.08, 0.004),   # Eq. 6 at 0.3, E_CUDY < 0
    (5.0e-4, 0.5, 1.3, 0.002, -0.007, 0.03, 0.01, 0.008),     # rig flow, leakage, CdA ratio
    (1.0e-3, 0.7, 1.0, 0.001, -0.001, 0.001, 0.001, 0.006),   # never leaves the band
    (2.0e-3, 0.45, 0.9, 0.0, 0.0, 0.2, 0.1, 0.005),           # no steady-state error
]


def _row(qs, f, k, d1, d2, a, b, T):
    """Samples of QL1 = QL1d + d1 + a e^(-tau/T), QL2 = QL2d + d2 - b e^(-tau/T) after
    the step (steady at the desired flows before it), and their closed-form metrics."""
    r = k * math.sqrt(1 / f - 1)  # Eq. 6
    q1d, q2d = qs * r / (1 + r), qs / (1 + r)
    d1, d2, a, b = d1 * qs, d2 * qs, a * qs, b * qs
    tau = T_GRID - STEP
    post = tau >= 0
    decay = np.exp(-np.clip(tau, 0, None) / T)
    q1 = np.where(post, q1d + d1 + a * decay, q1d)
    q2 = np.where(post, q2d + d2 - b * decay, q2d)
    amp, band = abs(a + b) / qs, 0.005
    ts = T * math.log(amp / band) if amp > band else 0.0
    ecudy = (a + b) * T * (1 - math.exp(-ts / T))
    ref = {
        "ess_conventional_percent": ((q1d + d1) - (q2d + d2)) / qs * 100,  # Eq. 7
        "ess_percent": (abs(d1) + abs(d2)) / qs * 100,  # Eq. 8
        "ecu": (d1 - d2) * TC + (a + b) * T * (1 - math.exp(-TC / T)),  # Eq. 10
        "ecuss": (d1 - d2) * TC,  # Eq. 11
        "settling_time": ts,
        "ecudy": ecudy,  # Eq. 12
        "ecudy_percent": ecudy / (qs * TC) * 100,  # Eq. 13
        "ecuss_percent": abs(d1 - d2) / qs * 100,  # Eq. 14
        "t_cum": TC,
    }
    return q1, q2, ref


def _closed_form_rows():
    q1, q2, refs = zip(*(_row(*r) for r in ROWS), strict=True)
    qs = np.array([r[0] for r in ROWS])
    return np.array(q1), np.array(q2), qs, list(refs)


def test_core_over_rows_gives_each_rows_closed_form():
    Q1, Q2, qs, refs = _closed_form_rows()
    rows = step_metrics_batch(T_GRID, Q1, Q2, STEP, t_cum=TC,
                              qs=qs[:, None] * np.ones(T_GRID.size),
                              phi_frac=[r[1] for r in ROWS], cda_ratio=[r[2] for r in ROWS])
    assert len(rows) == len(ROWS)
    for sm, ref, qsr in zip(rows, refs, qs, strict=True):
        for k, v in ref.items():
            # absolute floor for values that are zero in closed form
            assert getattr(sm, k) == pytest.approx(v, rel=REL, abs=1e-9 * qsr), k
        assert sm.steady
    assert rows[3].settling_time == 0.0 and rows[3].ecudy == 0.0
    assert rows[1].ecudy < 0 < rows[0].ecudy


def test_core_rows_equal_one_record_at_a_time():
    """Row r of the batch is step_metrics of record r alone (the same code with one
    row: equal to rounding, which in the steady-state errors, differences of flows
    ~1e3 times larger, reaches ~1e-12 relative: asserted at 1e-9), for every field."""
    Q1, Q2, qs, _ = _closed_form_rows()
    f, k = [r[1] for r in ROWS], [r[2] for r in ROWS]
    QS = qs[:, None] * np.ones(T_GRID.size)
    rows = step_metrics_batch(T_GRID, Q1, Q2, STEP, t_cum=TC, qs=QS, phi_frac=f, cda_ratio=k)
    for r, sm in enumerate(rows):
        one = step_metrics(T_GRID, Q1[r], Q2[r], STEP, t_cum=TC, qs=QS[r], phi_frac=f[r],
                           cda_ratio=k[r])
        for key, v in one.to_dict(full=True).items():
            # absolute floors for values that are zero in closed form: 1e-9 % of Q_s,
            # 1e-15 in SI (m^3/s, m^3, s)
            floor = 1e-9 if key.endswith("percent") else 1e-15
            assert getattr(sm, key) == pytest.approx(v, rel=1e-9, abs=floor), (r, key)


def test_core_names_the_record_that_is_not_steady_or_not_finite():
    Q1, Q2, qs, _ = _closed_form_rows()
    osc = 0.01 * qs[2] * np.sin(2 * np.pi * 30.0 * T_GRID) * (T_GRID > STEP)
    Q1[2] += osc
    with pytest.raises(ParameterError, match=r"response \(record 2\) is not steady"):
        step_metrics_batch(T_GRID, Q1, Q2, STEP, qs=qs[:, None] * np.ones(T_GRID.size),
                           phi_frac=[r[1] for r in ROWS], cda_ratio=[r[2] for r in ROWS])
    with pytest.raises(ParameterError, match="cda_ratio has 2 values for 5 records"):
        step_metrics_batch(T_GRID, Q1, Q2, STEP, cda_ratio=[1.0, 1.0])
    Q1[4, 17] = np.nan
    with pytest.raises(ParameterError, match=r"q_l1\[4, 17\] = nan must be finite"):
        step_metrics_batch(T_GRID, Q1, Q2, STEP)
    # step_metrics is one record: many go to step_metrics_batch
    with pytest.raises(ParameterError, match="use step_metrics_batch"):
        step_metrics(T_GRID, Q1, Q2, STEP)


# ---------------------------------------------------------------------------------------
# simulate() is simulate_batch with one design; a batch's rows are single runs
# ---------------------------------------------------------------------------------------


def _designs(n: int):
    # a +-5 % Monte Carlo sample around Table 3
    rng = np.random.default_rng(11)
    base = fd.ValveDesign.paper_optimum()
    return [base.with_values(**{k: getattr(base, k) * rng.uniform(0.95, 1.05)
                                for k in ("r", "b", "dPt", "PoPt", "Fo")}) for _ in range(n)]


def _same_summary(a: dict, b: dict, rel: float) -> None:
    for part in ("metrics", "initial", "final"):
        assert set(a[part]) == set(b[part]), part
        for k, v in b[part].items():
            if isinstance(v, bool):
                assert a[part][k] == v, (part, k)
            else:
                assert a[part][k] == pytest.approx(v, rel=rel, abs=1e-15), (part, k)
    assert a["stable"] == b["stable"]
    assert a["oscillation"]["oscillating"] == b["oscillation"]["oscillating"]
    assert (a["scenario"], a["backend"]) == (b["scenario"], b["backend"])
    assert set(a["stats"]) == set(b["stats"])


@pytest.mark.parametrize("backend", ["fast", "scipy"])
def test_batch_of_one_is_simulate(backend):
    """The same initial solve, integrator and summary code: the same numbers (1e-12;
    the lean batch computes the load flows in numpy instead of the compiled output
    kernel, the same Eq. 2, so to 1e-9)."""
    d = _designs(1)[0]
    single = simulate(d, standard_test(), backend=backend)
    full = simulate_batch([d], standard_test(), backend=backend, keep_series=True)
    lean = simulate_batch([d], standard_test(), backend=backend)
    assert full.ok.all() and lean.ok.all()
    _same_summary(full.summaries[0], single.summary(), rel=1e-12)
    _same_summary(lean.summaries[0], single.summary(), rel=1e-9)
    np.testing.assert_allclose(full.results[0].Y, single.Y, rtol=1e-12, atol=0)
    assert full.results[0].summary() == full.summaries[0]


@pytest.mark.parametrize("scenario", [standard_test(), rig_test(dP_fixed=154e3, dP_L=1630e3)],
                         ids=["standard", "rig"])
def test_batch_rows_equal_single_runs(scenario):
    designs = _designs(6)
    batch = simulate_batch(designs, scenario, chunk=4)  # two chunks through the pipeline
    assert batch.ok.all()
    for d, row in zip(designs, batch.summaries, strict=True):
        _same_summary(row, simulate(d, scenario).summary(), rel=1e-9)
    assert batch.metric("ess_percent") == pytest.approx(
        [s["metrics"]["ess_percent"] for s in batch.summaries], rel=0)
    assert set(METRIC_KEYS) <= set(batch.summaries[0]["metrics"])


def test_batch_numbers_do_not_depend_on_chunks_or_threads():
    """The pipeline (integration on one thread, steadiness rounds and summaries on the
    other, chunks in flight) changes where the arithmetic runs, never its result: the
    same summaries to the bit whether the designs go through in chunks of 3 on threads
    or in one chunk serially.  The designs span the optimiser's bounds, so some records
    are continued (to 4 and 8 s), and one design is refused by sizing."""
    import json

    from flowdivider.studies.objectives import DEFAULT_BOUNDS

    rng = np.random.default_rng(5)
    base = fd.ValveDesign.paper_optimum()
    designs = [base.with_values(**{k: lo + (hi - lo) * rng.random()
                                   for k, (lo, hi) in DEFAULT_BOUNDS.items()})
               for _ in range(8)]
    designs.insert(3, base.with_values(b=0.02, h_g=0.005))  # refused
    piped = simulate_batch(designs, standard_test(), chunk=3)
    whole = simulate_batch(designs, standard_test(), chunk=100, parallel=False)
    assert piped.codes == whole.codes and piped.codes[3] == RunStatus.REFUSED
    t_end = standard_test().t_end  # some records were continued, twice and more
    assert max(s["record"]["t_end"] for s in piped.summaries if s) >= 4 * t_end
    assert json.dumps(piped.summaries) == json.dumps(whole.summaries)
    # and what one simulate gives (its histories whole, never a copy of some columns):
    # in ``whole`` the runs that were not continued are not one block of the chunk
    # (all but the solver statistics: a batch does not time its runs one by one)
    one = [simulate(d, standard_test()).summary() if s else None
           for d, s in zip(designs, whole.summaries, strict=True)]
    assert json.dumps(_but_stats(one)) == json.dumps(_but_stats(whole.summaries))


def _but_stats(summaries: list) -> list:
    return [None if s is None else {k: v for k, v in s.items() if k != "stats"}
            for s in summaries]


def test_summaries_read_only_their_leading_columns():
    """A batch copies, when its runs' histories are not one block, only the leading
    columns ``summary_widths`` names: the summaries of histories cut to those columns
    are the summaries of the whole histories, to the bit, for the standard test and for
    the sync scenario (whose summaries read the cylinder positions too); one column
    fewer of the states is refused (the compiled core reads them without bounds
    checks) or, for the cylinders, fails."""
    import json

    from flowdivider.scenarios.sync import sync_test
    from flowdivider.simulation.postprocess import series, summaries, summary_widths

    base = fd.ValveDesign.paper_optimum()
    for sc in (standard_test(), sync_test()):
        prep = sc.prepare(base)
        res = simulate(base, sc)
        U, OUT = series(prep, res.Y)
        full = (res.Y[None], OUT[None], U[None])
        widths = summary_widths([prep])
        cut = [np.ascontiguousarray(a[..., :w]) for a, w in zip(full, widths, strict=True)]
        assert all(c.shape[-1] < a.shape[-1] for c, a in zip(cut, full, strict=True))
        args = ("fast", [res.stats], True)
        assert (json.dumps(summaries([prep], *cut, *args))
                == json.dumps(summaries([prep], *full, *args)))
        with pytest.raises((ParameterError, IndexError)):
            summaries([prep], np.ascontiguousarray(cut[0][..., :-1]), *cut[1:], *args)

# ---------------------------------------------------------------------------------------
# failures: the stage that failed, for that design only
# ---------------------------------------------------------------------------------------


def test_run_status_codes_and_messages():
    assert [int(s) for s in RunStatus] == list(range(len(RunStatus)))
    assert RunStatus.OK == 0 and RunStatus.OK.message == "ok"
    assert all(s.message and s.message != "ok" for s in RunStatus if s is not RunStatus.OK)
    # sizing refuses a groove whose bridge alone passes more than the branch flow
    base = fd.ValveDesign.paper_optimum()
    batch = simulate_batch([base, base.with_values(b=0.02, h_g=0.005)], standard_test())
    assert batch.codes == [RunStatus.OK, RunStatus.REFUSED]
    assert batch.status.tolist() == [0, 1]
    assert "bridge" in batch.messages[1]


def _poison_solver(monkeypatch, bad: int):
    from flowdivider.simulation import fast

    real = fast.run_fast_batch
    calls = []

    def run(*args, **kw):
        b = real(*args, **kw)
        calls.append(1)
        if len(calls) > 1:  # only the chunk's first integration fails: the later calls
            return b        # continue the other designs' records until steady
        status, msgs = b.status.copy(), list(b.messages)
        status[bad], msgs[bad] = 2, "too many steps (max_steps = 1) at t = 0.1 s"
        return dataclasses.replace(b, status=status, messages=msgs)

    monkeypatch.setattr(fast, "run_fast_batch", run)


def _poison_equilibrium(monkeypatch, bad: int):
    from flowdivider.simulation import batch as batch_mod
    from flowdivider.simulation import fast

    real = fast.equilibrium_fast_batch

    def eq(*args, **kw):
        Y0, ok = real(*args, **kw)
        ok = np.array(ok, copy=True)
        ok[bad] = False
        return Y0, ok

    def refuse(p, u):
        raise SolverError("no static equilibrium found (test)")

    monkeypatch.setattr(fast, "equilibrium_fast_batch", eq)
    monkeypatch.setattr(batch_mod, "static_equilibrium", refuse)


def _poison_postprocess(monkeypatch, bad_design):
    from flowdivider.simulation import batch as batch_mod

    real = batch_mod.summaries

    def summ(preps, *args, **kw):
        if any(p.design == bad_design for p in preps):
            raise ParameterError("the metrics are not finite for these inputs (test)")
        return real(preps, *args, **kw)

    monkeypatch.setattr(batch_mod, "summaries", summ)


@pytest.mark.parametrize("stage", [RunStatus.NO_EQUILIBRIUM, RunStatus.SOLVER_FAILED,
                                   RunStatus.POSTPROCESS_FAILED])
def test_a_failing_stage_is_recorded_for_that_design_only(monkeypatch, stage):
    designs = _designs(3)
    clean = simulate_batch(designs, standard_test())
    if stage is RunStatus.NO_EQUILIBRIUM:
        _poison_equilibrium(monkeypatch, 1)
    elif stage is RunStatus.SOLVER_FAILED:
        _poison_solver(monkeypatch, 1)
    else:
        _poison_postprocess(monkeypatch, standard_test().hardware(designs[1]))
    batch = simulate_batch(designs, standard_test())
    assert batch.codes == [RunStatus.OK, stage, RunStatus.OK]
    assert batch.messages[1] and batch.summaries[1] is None
    assert np.isnan(batch.metric("ess_percent")[1])
    for i in (0, 2):  # the others complete, with the numbers of the clean batch
        _same_summary(batch.summaries[i], clean.summaries[i], rel=1e-12)


def test_initial_points_are_the_runs_own_on_every_path():
    """``BatchResult.initial`` holds each run's parameters, inputs and the compiled
    Newton's equilibrium (read-only), None for a design refused before it, on every
    path: one design, many designs in chunks, a refused design alone, no design; the
    reference backend gives None (no compiled Newton: ``nominal_point`` solves again)."""
    base = fd.ValveDesign.paper_optimum()
    refused = base.with_values(b=0.02, h_g=0.005)
    sc = standard_test()
    cases = {"one": [base], "chunks": [base, refused] + [base.with_values(r=0.012)] * 12,
             "refused": [refused], "none": []}
    for name, designs in cases.items():
        got = simulate_batch(designs, sc)
        assert len(got.initial) == len(designs), name
        for ini, d, s in zip(got.initial, designs, got.summaries, strict=True):
            assert (ini is None) is (s is None), name
            if ini is None:
                continue
            p, u0, y0 = ini  # the run's own parameters and inputs, its equilibrium
            prep = sc.prepare(d)
            assert np.array_equal(p, prep.p) and np.array_equal(u0, prep.u0), name
            # the compiled Newton's equilibrium: MINPACK's on the same residual, to
            # its tolerance (both stop at scaled residuals below 1e-9)
            ref = static_equilibrium(p, u0)
            assert np.all(np.abs(y0 - ref) <= 1e-6 * m.STATE_SCALE + 1e-7 * np.abs(ref))
            assert not any(a.flags.writeable for a in ini), name  # read-only
    assert list(simulate_batch([base], sc, "scipy").initial) == [None]


def test_kept_inputs_change_no_number(monkeypatch):
    """The kept segments and input series (one for a whole batch of designs on the same
    inputs) give every summary of a batch (the standard test, the rig, a ratio step, two
    cylinders in step) to the bit as building them afresh for every run does; an input
    series handed out is a copy unless shared, and the store is bounded."""
    from flowdivider.scenarios import signals as S
    from flowdivider.scenarios.named import get_scenario
    from flowdivider.simulation import _outputs as O

    base = fd.ValveDesign.paper_optimum()
    designs = [base.with_values(r=base.r * (1 + 0.02 * k), PoPt=0.3 + 0.05 * k)
               for k in range(6)]
    other_inputs = [base.with_values(Qs_nom=base.Qs_nom * 1.1), base.with_values(Cd=0.65)]
    cases = [(standard_test(), designs[:3] + other_inputs + designs[3:]), (rig_test(), designs[:2]),
             (get_scenario("ratio-step"), designs[:2]), (get_scenario("sync"), designs[:2])]
    kept = [simulate_batch(ds, sc).summaries for sc, ds in cases]
    prep = standard_test().prepare(base)
    U = O.inputs_at(prep.segs, prep.signals, prep.t_out)
    U[0, 0] = -1.0  # a copy: the kept series is untouched
    shared = O.inputs_at(prep.segs, prep.signals, prep.t_out, shared=True)
    assert shared[0, 0] != -1.0 and not shared.flags.writeable
    with pytest.raises(ValueError):  # and it cannot be made writable again
        shared.flags.writeable = True

    # bounded: with room for two, a third grid evicts the oldest, which is then
    # computed again, to the same bits
    monkeypatch.setattr(O, "_inputs_kept", {})
    monkeypatch.setattr(O, "INPUTS_CACHE", 2)
    grids = [np.linspace(0.0, prep.t_out[-1], n) for n in (50, 60, 70)]
    for g in grids:
        g.flags.writeable = False
    first = [O.inputs_at(prep.segs, prep.signals, g, shared=True) for g in grids]
    assert len(O._inputs_kept) == 2
    assert all(k[0] != id(grids[0]) for k in O._inputs_kept)  # the oldest went
    again = O.inputs_at(prep.segs, prep.signals, grids[0], shared=True)
    assert again.tobytes() == first[0].tobytes() and len(O._inputs_kept) == 2

    monkeypatch.setattr(S, "_segments_cached", lambda sig, t1, t0: S._segments(sig, t1, t0))
    monkeypatch.setattr(O, "INPUTS_CACHE", 0)
    fresh = [simulate_batch(ds, sc).summaries for sc, ds in cases]
    assert kept == fresh
    assert O.inputs_at(prep.segs, prep.signals, prep.t_out).tobytes() == shared.tobytes()
