"""Simulate a design through a scenario: ``simulate`` (one) and ``simulate_batch`` (many).

Both backends integrate the same equations (:func:`flowdivider.model.model_eval`,
written once): ``backend="scipy"`` is scipy's ``solve_ivp`` (BDF) on the plain Python
function, the trusted reference; ``backend="fast"`` (the default) is the same function
compiled by numba inside a compiled Rosenbrock integrator.  Both start from the static
equilibrium of the inputs at ``t = 0`` and restart at every input discontinuity.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.scenario import Prepared, Scenario, standard_test
from flowdivider.simulation.reference import ATOL, RTOL, run_reference
from flowdivider.simulation.result import SimulationResult
from flowdivider.steady import static_equilibrium

BACKENDS = ("fast", "scipy")

__all__ = ["BACKENDS", "SimulationResult", "BatchResult", "simulate", "simulate_batch",
           "finish", "RTOL", "ATOL"]


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")


#: smallest oscillation of Q_L1 - Q_L2 that counts, as a fraction of Q_s [-]: 0.1 %, a
#: fifth of the settling band (+-0.5 %) and about a good flow meter's resolution
OSCILLATION_FLOOR = 1e-3

_SETTLED_STATES = {"PL1": m.S_PL1, "PL2": m.S_PL2, "Ps": m.S_PS, "Pa1": m.S_PA1,
                   "Pa2": m.S_PA2, "x": m.S_X}


def _settled(prep: Prepared, t: np.ndarray, Y: np.ndarray, out: np.ndarray, U: np.ndarray,
             sel: np.ndarray) -> dict:
    """Mean of the main quantities over the samples ``sel`` (a settled window)."""
    ys = Y[sel][:, list(_SETTLED_STATES.values())].mean(axis=0)
    d = {"QL1": float(out[sel, m.O_QL1].mean()), "QL2": float(out[sel, m.O_QL2].mean())}
    d.update({k: float(v) for k, v in zip(_SETTLED_STATES, ys, strict=True)})
    d["Qs"] = float(U[sel, m.U_QS].mean())
    d["flow_ratio"] = d["QL1"] / d["QL2"] if d["QL2"] != 0 else float("inf")
    return d


def _oscillation(t: np.ndarray, e: np.ndarray, t_after: float, floor: float) -> dict:
    """The oscillation check of the error ``e`` after ``t_after``; a tail whose whole
    peak-to-peak is within the floor is settled without further analysis (the detector
    would say the same: its detrended amplitude cannot exceed the raw one by more than
    the trend, which is inside that peak-to-peak too)."""
    from flowdivider.analysis.stability import detect_oscillation

    tail = e[t >= t_after]
    if tail.size and float(np.ptp(tail)) <= floor:
        return {"oscillating": False, "amplitude": 0.5 * float(np.ptp(tail)),
                "floor": floor, "reason": "settled: the whole tail is inside the floor"}
    d = np.diff(tail)
    if d.size and (np.all(d >= 0.0) or np.all(d <= 0.0)):  # a monotone tail cannot oscillate
        return {"oscillating": False, "amplitude": 0.0, "floor": floor,
                "reason": "no oscillation: the tail is monotone (a trend or a recovery)"}
    r = detect_oscillation(t, e, t_after=t_after, atol=floor)
    return {f.name: getattr(r, f.name) for f in fields(r)}


def _initial_state(prep: Prepared, compiled: bool) -> np.ndarray:
    """The settled state at t = 0: the compiled Newton solve (fast backend) from the
    ideal-model guess, falling back to scipy's MINPACK solve (always, for the reference)."""
    if compiled:
        from flowdivider.simulation._outputs import guesses_nb
        from flowdivider.simulation.fast import equilibrium_fast

        y, ok = equilibrium_fast(guesses_nb(prep.p[None, :], prep.u0[None, :])[0], prep.p,
                                 prep.u0)
        if ok:
            return y
    return static_equilibrium(prep.p, prep.u0)


def series(prep: Prepared, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inputs ``U`` and algebraic outputs ``out`` along a state history (compiled)."""
    from flowdivider.simulation._outputs import inputs_at, outputs_series_nb

    U = inputs_at(prep.segs, prep.signals, prep.t_out)
    return U, outputs_series_nb(Y, prep.p, U)


def finish(prep: Prepared, Y: np.ndarray, backend: str, stats: dict,
           effects: m.Effects | None, with_metrics: bool = True,
           U_out: tuple[np.ndarray, np.ndarray] | None = None) -> SimulationResult:
    """Outputs, settled values, metrics and the oscillation check for a state history."""
    from flowdivider.analysis.metrics import pressure_loss, step_metrics

    t = prep.t_out
    U, out = U_out if U_out is not None else series(prep, Y)
    ts = prep.step_time
    pre = (t >= 0.8 * ts) & (t < ts)
    if not pre.any():
        pre = t <= ts
    tail = t >= t[-1] - max(0.1 * (t[-1] - ts), 2 * (t[1] - t[0]))
    initial = _settled(prep, t, Y, out, U, pre)
    final = _settled(prep, t, Y, out, U, tail)
    final["pressure_loss"] = float(pressure_loss(final["Ps"], final["PL1"], final["PL2"]))
    initial["pressure_loss"] = float(pressure_loss(initial["Ps"], initial["PL1"],
                                                   initial["PL2"]))
    after = t > ts
    osc = _oscillation(t[after], out[after, m.O_QL1] - out[after, m.O_QL2],
                       ts + 0.5 * (t[-1] - ts), OSCILLATION_FLOOR * prep.qs)
    metrics: dict = {}
    if with_metrics:
        sm = step_metrics(t, out[:, m.O_QL1], out[:, m.O_QL2], ts,
                          qs=U[:, m.U_QS], phi_frac=prep.phi_frac_desired,
                          cda_ratio=prep.cda_ratio, require_steady=False)
        metrics = sm.to_dict()
        metrics["steady"] = bool(sm.steady)
        metrics["pressure_loss"] = final["pressure_loss"]
    return SimulationResult(
        t=t, Y=Y, out=out, U=U, design=prep.design, scenario=prep.scenario, backend=backend,
        metrics=metrics, initial=initial, final=final, stable=not osc["oscillating"],
        oscillation=osc, stats=stats, effects=effects)


def simulate(design: ValveDesign | None = None, scenario: Scenario | None = None,
             backend: str = "fast", *, effects: m.Effects | None = None,
             rtol: float = RTOL, atol: np.ndarray | None = None,
             metrics: bool = True) -> SimulationResult:
    """Run ``scenario`` (default: the standard test) for ``design`` (default: Table 3).

    Parameters
    ----------
    design : ValveDesign, optional
    scenario : Scenario, optional
    backend : ``"fast"`` (compiled, default) or ``"scipy"`` (reference)
    effects : Effects, optional
        Which non-ideal effects are on (``Effects.ideal()``: the paper's ideal model).
    rtol, atol : tolerances (relative; absolute per state, default 1e-6 x STATE_SCALE)
    metrics : bool
        Compute the paper's error metrics (Eqs. 7-14).

    Raises
    ------
    SolverError
        If no initial equilibrium exists or the integration fails (names the time).
    """
    _check_backend(backend)
    scenario = scenario or standard_test()
    prep = scenario.prepare(design, effects)
    atol = ATOL if atol is None else np.asarray(atol, dtype=float)
    y0 = _initial_state(prep, compiled=backend == "fast")
    where = f"{scenario.name} scenario"
    if backend == "scipy":
        Y, stats = run_reference(y0, prep.p, prep.segs, prep.t_out, rtol, atol, where=where)
    else:
        from flowdivider.simulation.fast import run_fast

        run = run_fast(y0, prep.p, prep.segs, prep.t_out, rtol, atol)
        if run.status != 0:
            raise SolverError(f"the fast solver failed in the {where}: {run.message}")
        Y = run.Y
        stats = {"n_steps": int(run.n_steps), "n_rejected": int(run.n_rejected),
                 "n_jac": int(run.n_jac), "n_segments": len(prep.segs)}
    return finish(prep, Y, backend, stats, effects, metrics)


@dataclass(frozen=True)
class BatchResult:
    """Results of many designs through one scenario; failures recorded, not raised.

    ``summaries[i]`` is design ``i``'s ``SimulationResult.summary()`` (metrics,
    initial and final values, stability) or None when it failed; ``results[i]`` the
    full :class:`SimulationResult` when the batch was run with ``keep_series=True``
    (else None: a thousand full time series would need gigabytes); ``status[i]`` is 0
    for success; ``messages[i]`` says what failed.
    """

    summaries: list
    results: list
    status: np.ndarray
    messages: list[str]

    @property
    def ok(self) -> np.ndarray:
        return self.status == 0

    def metric(self, name: str) -> np.ndarray:
        """One metric for every design (NaN where the design failed)."""
        return np.array([s["metrics"][name] if s is not None else np.nan
                         for s in self.summaries])


def simulate_batch(designs: Sequence[ValveDesign], scenario: Scenario | None = None,
                   backend: str = "fast", *, effects: m.Effects | None = None,
                   rtol: float = RTOL, atol: np.ndarray | None = None,
                   metrics: bool = True, parallel: bool = True, keep_series: bool = False,
                   chunk: int = 100) -> BatchResult:
    """A population, Monte Carlo sample or sweep of designs through one scenario.

    With ``backend="fast"`` the designs are integrated by the compiled core on a pool
    of threads (one per core; the kernel releases the GIL), each design with its own
    adaptive steps, ``chunk`` designs at a time so that memory stays bounded;
    ``backend="scipy"`` runs the reference one after another.  A design that fails
    (refused by sizing, no equilibrium, solver failure) is reported in
    ``status``/``messages`` and the rest of the batch completes.
    """
    _check_backend(backend)
    scenario = scenario or standard_test()
    atol = ATOL if atol is None else np.asarray(atol, dtype=float)
    n = len(designs)
    summaries: list = [None] * n
    results: list = [None] * n
    status = np.zeros(n, dtype=np.int64)
    messages = [""] * n

    def done(i: int, res) -> None:
        # a SimulationResult (keep_series) or an already-made summary dict (fast rows)
        if isinstance(res, dict):
            summaries[i] = res
            return
        summaries[i] = res.summary()
        if keep_series:
            results[i] = res

    def prepare(c0: int) -> dict[int, Prepared]:
        preps: dict[int, Prepared] = {}
        for i in range(c0, min(n, c0 + chunk)):
            try:
                preps[i] = scenario.prepare(designs[i], effects)
            except (ParameterError, SolverError) as exc:
                status[i], messages[i] = 1, str(exc)
        return preps

    if backend == "scipy":
        for c0 in range(0, n, chunk):
            for i, prep in prepare(c0).items():
                try:
                    y0 = static_equilibrium(prep.p, prep.u0)
                    Y, stats = run_reference(y0, prep.p, prep.segs, prep.t_out, rtol, atol)
                    done(i, finish(prep, Y, backend, stats, effects, metrics))
                except (ParameterError, SolverError) as exc:
                    status[i], messages[i] = 2, str(exc)
        return BatchResult(summaries, results, status, messages)

    # fast: a pipeline. While the compiled core integrates chunk k on its threads (it
    # releases the GIL), the main thread post-processes chunk k-1 and prepares k+1.

    # the kernel threads need the GIL for a moment between designs; with Python's 5 ms
    # default switch interval the busy main thread would stall them that long each time
    old_switch = sys.getswitchinterval()
    sys.setswitchinterval(2e-4)
    try:
        _fast_pipeline(n, chunk, prepare, status, messages, done, backend, effects, metrics,
                       metrics and not keep_series, rtol, atol, parallel)
    finally:
        sys.setswitchinterval(old_switch)
    return BatchResult(summaries, results, status, messages)


def _fast_pipeline(n, chunk, prepare, status, messages, done, backend, effects, metrics,
                   rows, rtol, atol, parallel) -> None:
    """``rows``: summaries by the vectorised chunk path instead of one finish() each."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=1) as bg:
        pending = None
        for c0 in range(0, n, chunk):
            job = _fast_launch(prepare(c0), status, messages, rtol, atol, parallel, bg, rows)
            if pending is not None:
                _fast_collect(pending, status, messages, done, backend, effects, metrics, rows)
            pending = job
        if pending is not None:
            _fast_collect(pending, status, messages, done, backend, effects, metrics, rows)


def _load_flows(prep: Prepared, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inputs, and an outputs array in which only the load-flow columns are filled (the
    batch summaries read no other): ``Q_L = Cd A_L f(P_L - P_c)`` (paper Eq. 2, the
    model's load law, the same ``orifice_flow`` as ``model_eval``)."""
    from flowdivider.physics import orifice_flow
    from flowdivider.simulation._outputs import inputs_at

    U = inputs_at(prep.segs, prep.signals, prep.t_out)
    p = prep.p
    out = np.zeros((Y.shape[0], m.N_OUTPUTS))
    out[:, m.O_QL1] = orifice_flow(p[m.P_CD] * U[:, m.U_AL1], Y[:, m.S_PL1] - Y[:, m.S_PC1],
                                   p[m.P_RHO], p[m.P_PCR])
    out[:, m.O_QL2] = orifice_flow(p[m.P_CD] * U[:, m.U_AL2], Y[:, m.S_PL2] - Y[:, m.S_PC2],
                                   p[m.P_RHO], p[m.P_PCR])
    return U, out


def _fast_launch(preps, status, messages, rtol, atol, parallel, executor, rows=False):
    """Initial equilibria of a chunk (compiled Newton, scipy fallback), then its
    integration submitted to ``executor``; returns what :func:`_fast_collect` needs."""
    from flowdivider.simulation.fast import equilibrium_fast_batch, run_fast_batch

    idx = list(preps)
    if not idx:
        return None
    P = np.array([preps[i].p for i in idx])
    Ub = np.array([preps[i].u0 for i in idx])
    from flowdivider.simulation._outputs import guesses_nb

    Y0, ok = equilibrium_fast_batch(guesses_nb(P, Ub), P, Ub)
    for k, i in enumerate(idx):
        if not ok[k]:  # fall back to the robust (scipy) static solve
            try:
                Y0[k] = static_equilibrium(preps[i].p, preps[i].u0)
            except SolverError as exc:
                status[i], messages[i] = 1, str(exc)
    run = [k for k, i in enumerate(idx) if status[i] == 0]
    if not run:
        return None
    t_out = preps[idx[run[0]]].t_out
    def work():
        # integration and outputs, off the main thread (compiled code releases the GIL)
        b = run_fast_batch(Y0[run], P[run], [preps[idx[k]].segs for k in run], t_out, rtol,
                           atol, parallel=parallel)
        make = _load_flows if rows else series  # rows: only the load flows are needed
        so = [make(preps[idx[k]], b.Y[j]) if b.status[j] == 0 else None
              for j, k in enumerate(run)]
        return b, so

    return preps, idx, run, executor.submit(work)


def _fast_collect(job, status, messages, done, backend, effects, metrics, rows=False) -> None:
    if job is None:
        return
    preps, idx, run, fut = job
    batch, so = fut.result()
    if rows:
        _summaries_rows(preps, idx, run, batch, so, status, messages, done, backend)
        return
    for j, k in enumerate(run):
        i = idx[k]
        if batch.status[j] != 0:
            status[i], messages[i] = 2, batch.messages[j]
            continue
        try:
            done(i, finish(preps[i], batch.Y[j], backend,
                           {"n_steps": int(batch.n_steps[j])}, effects, metrics, so[j]))
        except (ParameterError, SolverError) as exc:
            status[i], messages[i] = 3, str(exc)


def _summaries_rows(preps, idx, run, batch, so, status, messages, done, backend) -> None:
    """The summaries of a chunk at once: the same settled windows, metrics (vectorised
    :func:`~flowdivider.analysis.metrics.step_metrics_rows`) and oscillation check as
    :func:`finish`, without building a SimulationResult per design."""
    from flowdivider.analysis.metrics import step_metrics_rows

    good = []
    for j, k in enumerate(run):
        i = idx[k]
        if batch.status[j] != 0:
            status[i], messages[i] = 2, batch.messages[j]
        else:
            good.append((j, i))
    if not good:
        return
    p0 = preps[good[0][1]]
    t, ts = p0.t_out, p0.step_time
    Y = np.stack([batch.Y[j] for j, _ in good])
    OUT = np.stack([so[j][1] for j, _ in good])
    UU = np.stack([so[j][0] for j, _ in good])
    pre = (t >= 0.8 * ts) & (t < ts)
    if not pre.any():
        pre = t <= ts
    tail = t >= t[-1] - max(0.1 * (t[-1] - ts), 2 * (t[1] - t[0]))
    cols = list(_SETTLED_STATES.values())

    def settled(sel):
        ys = Y[:, sel][:, :, cols].mean(axis=1)
        q1 = OUT[:, sel, m.O_QL1].mean(axis=1)
        q2 = OUT[:, sel, m.O_QL2].mean(axis=1)
        qs = UU[:, sel, m.U_QS].mean(axis=1)
        res = []
        for r in range(Y.shape[0]):
            d = {"QL1": float(q1[r]), "QL2": float(q2[r])}
            d.update({kk: float(v) for kk, v in zip(_SETTLED_STATES, ys[r], strict=True)})
            d["Qs"] = float(qs[r])
            d["flow_ratio"] = d["QL1"] / d["QL2"] if d["QL2"] != 0 else float("inf")
            d["pressure_loss"] = d["Ps"] - max(d["PL1"], d["PL2"])
            res.append(d)
        return res

    ini, fin = settled(pre), settled(tail)
    qs = np.array([preps[i].qs for _, i in good])
    rows = step_metrics_rows(t, OUT[:, :, m.O_QL1], OUT[:, :, m.O_QL2], ts, qs,
                             phi_frac=p0.phi_frac_desired,
                             cda_ratio=np.array([preps[i].cda_ratio for _, i in good]))
    after = t > ts
    t_after = ts + 0.5 * (t[-1] - ts)
    E = OUT[:, after, m.O_QL1] - OUT[:, after, m.O_QL2]
    for r, (j, i) in enumerate(good):
        osc = _oscillation(t[after], E[r], t_after, OSCILLATION_FLOOR * preps[i].qs)
        mt = rows[r]
        mt["pressure_loss"] = fin[r]["pressure_loss"]
        done(i, {"scenario": preps[i].scenario.name, "backend": backend, "metrics": mt,
                 "initial": ini[r], "final": fin[r], "stable": not osc["oscillating"],
                 "oscillation": osc, "stats": {"n_steps": int(batch.n_steps[j])}})
