"""One run: :func:`simulate` a design through a scenario on a backend.

Backends by name (:data:`BACKENDS`): ``"fast"`` (the default) is the model compiled by
numba inside a compiled Rosenbrock (Rodas5P) integrator; ``"scipy"`` is scipy's
``solve_ivp`` (Radau) on the plain Python model, the trusted reference.  Both
integrate the same :func:`flowdivider.model.model_eval`, start from the static
equilibrium of the inputs at ``t = 0`` and restart at every input discontinuity.

A run ends when its response is steady (:mod:`~flowdivider.simulation.steadiness`) or at
the scenario's ``record_limit``, whichever comes first: it is integrated to the
scenario's ``t_end`` and, while not steady (and not oscillating, which no longer record
cures), continued from its last state over a record twice as long (capped at
``record_limit``).  An explicit ``t_end`` (``scenario.fixed_record``) fixes the record.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.named import get_scenario, standard_test
from flowdivider.scenarios.scenario import SCENARIO_NAMES, Prepared, Scenario
from flowdivider.scenarios.signals import segments
from flowdivider.simulation.postprocess import finish
from flowdivider.simulation.reference import ATOL, RTOL, run_reference
from flowdivider.simulation.result import SimulationResult, run_stats
from flowdivider.steady import static_equilibrium
from flowdivider.validate import finite_array, in_range, of_type, real

#: the simulation backends, by name (the first is the default)
BACKENDS = ("fast", "scipy")


def check_backend(backend: str) -> None:
    """Raise :class:`ParameterError` unless ``backend`` is one of :data:`BACKENDS`."""
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")


def check_design(design: object, name: str = "design") -> ValveDesign:
    """``design`` if it is a :class:`ValveDesign`; None gives the paper's (Table 3).

    Raises
    ------
    ParameterError
        For anything else (a dict, a path, a string), naming the argument.
    """
    if design is None:
        return ValveDesign()
    return of_type(name, design, ValveDesign, "a ValveDesign (or None for Table 3)")


def check_scenario(scenario: object) -> Scenario:
    """``scenario`` as a :class:`Scenario`: None is the standard test, and a name
    (``"standard"``, ``"rig"``, ``"ratio-step"``, ``"sync"``) is looked up with
    :func:`~flowdivider.scenarios.scenario.get_scenario` (its default options).

    Raises
    ------
    ParameterError
        For an unknown name or another type, naming the argument.
    """
    if scenario is None:
        return standard_test()
    if isinstance(scenario, str):
        return get_scenario(scenario)
    return of_type("scenario", scenario, Scenario,
                   f"a Scenario or one of the names {', '.join(SCENARIO_NAMES)}")


def check_options(effects: object, rtol: object, atol: object, metrics: object) -> None:
    """The keyword options shared by ``simulate`` and ``simulate_batch``."""
    if effects is not None:
        of_type("effects", effects, m.Effects, "an Effects (or None)")
    in_range("rtol", real("rtol", rtol), 0.0, 1.0, low_open=True, high_open=True)
    if atol is not None:
        a = finite_array("atol", np.ravel(atol))
        if (a <= 0).any():
            raise ParameterError("atol must be positive (one value, or one per state)")
    of_type("metrics", metrics, bool | np.bool_, "True or False")


def initial_state(prep: Prepared, compiled: bool) -> np.ndarray:
    """The settled state at t = 0: the compiled Newton solve (fast backend) from the
    ideal-model guess, falling back to scipy's MINPACK solve (always, for the reference).

    Raises
    ------
    SolverError
        If no equilibrium is found.
    """
    if compiled:
        from flowdivider.simulation.fast import settled_state

        return settled_state(prep.p, prep.u0)
    return static_equilibrium(prep.p, prep.u0)


def integrate(prep: Prepared, y0: np.ndarray, backend: str, rtol: float = RTOL,
              atol: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """States at ``prep.t_out`` from ``y0``, and the solver statistics (``run_stats``).

    Raises
    ------
    SolverError
        If the integration fails (the message names the time and the scenario).
    """
    atol = ATOL if atol is None else np.asarray(atol, dtype=float)
    where = f"{prep.scenario.name} scenario"
    start = time.perf_counter()
    if backend == "scipy":
        Y, st = run_reference(y0, prep.p, prep.segs, prep.t_out, rtol, atol, where=where)
        return Y, run_stats(n_rhs=st["nfev"], n_jac=st["njev"], n_lu=st["nlu"],
                            n_segments=st["n_segments"],
                            wall_time=time.perf_counter() - start)
    from flowdivider.simulation.fast import run_fast

    # the segments and grid come from the prepared scenario: no need to check them again
    run = run_fast(y0, prep.p, prep.segs, prep.t_out, rtol, atol, check=False)
    wall = time.perf_counter() - start
    if run.status != 0:
        raise SolverError(f"the fast solver failed in the {where}: {run.message}")
    return run.Y, run_stats(n_steps=int(run.n_steps), n_rejected=int(run.n_rejected),
                            n_rhs=int(run.n_fev), n_jac=int(run.n_jac),
                            n_segments=len(prep.segs), wall_time=wall)


def stack_rows(arrays: Sequence[np.ndarray], width: int | None = None) -> np.ndarray:
    """``np.stack(arrays)``, without a copy where one is not needed: one array gets a
    leading axis (an optimiser's one-design rounds), and arrays that lie one after the
    other in one buffer (rows ``B[k], B[k+1], ...`` of one array: a batch's state
    histories when no run was continued, ~10 MB a chunk) are viewed as one.

    ``width``: the reader needs only the leading ``width`` columns (of the last axis);
    a copy, when one has to be made, holds just those (a view holds them all).  A
    history is ~0.1 MB a run and this machine copies ~5 GB/s: a round of 50 designs
    whose rows are not one block would otherwise copy its three histories whole
    (~100 us a design, measured).
    """
    a0 = arrays[0]
    if len(arrays) == 1:
        v = a0[None]
        v.flags.writeable = False  # a view like the others: read-only
        return v
    p0, n = a0.__array_interface__["data"][0], a0.nbytes
    if a0.base is not None and n and all(
            a.base is a0.base and a.shape == a0.shape and a.dtype == a0.dtype
            and a.flags.c_contiguous and a.__array_interface__["data"][0] == p0 + i * n
            for i, a in enumerate(arrays)):
        return np.lib.stride_tricks.as_strided(a0, (len(arrays), *a0.shape),
                                               (n, *a0.strides), writeable=False)
    if width is not None and width < a0.shape[-1]:
        return np.stack([a[..., :width] for a in arrays])
    return np.stack(arrays)


def needs_longer_record(prep: Prepared, steady: bool, stable: bool) -> bool:
    """True if a run should be continued: not steady, not oscillating (a sustained
    oscillation does not settle with a longer record), its record not fixed and shorter
    than the scenario's ``record_limit``."""
    sc = prep.scenario
    return (not steady and stable and not sc.fixed_record
            and prep.t_out[-1] < sc.record_limit * (1.0 - 1e-9))


def longer_record(prep: Prepared) -> tuple[Prepared, Prepared]:
    """The run ``prep`` with its record doubled (capped at ``record_limit``).

    Returns ``(whole, piece)``: the whole longer record (its scenario's ``t_end`` the new
    length, ``t_max`` the old limit, so the limit stays) and the piece to integrate,
    from the old end (its first output time) to the new one.
    """
    sc = prep.scenario
    t_old = float(prep.t_out[-1])
    t_new = min(2.0 * t_old, sc.record_limit)
    sc2 = replace(sc, t_end=t_new, t_max=sc.record_limit)
    grid = sc2.output_times()
    new = grid[grid > t_old + 1e-9 * t_new]
    whole = replace(prep, scenario=sc2, segs=segments(prep.signals, t_new),
                    t_out=np.concatenate([prep.t_out, new]))
    piece = replace(whole, segs=segments(prep.signals, t_new, t_start=t_old),
                    t_out=np.concatenate([[t_old], new]))
    return whole, piece


def add_stats(a: dict, b: dict) -> dict:
    """Solver statistics of two consecutive pieces of a run (None stays None)."""
    return {k: (None if a.get(k) is None or b.get(k) is None else a[k] + b[k])
            for k in a}


def continue_runs(preps: Sequence[Prepared], Ys: Sequence[np.ndarray], backend: str,
                  rtol: float = RTOL, atol: np.ndarray | None = None, parallel: bool = True
                  ) -> list[tuple[Prepared, np.ndarray, dict] | str]:
    """Continue runs that share an output grid over a record twice as long.

    Each run goes on from its last state (the integrators restart there as at an input
    discontinuity).  Returns, per run, ``(whole prepared run, whole state history,
    statistics of the new piece)`` or the failure message.
    """
    parts = [longer_record(p) for p in preps]
    if backend == "scipy" or len(preps) == 1:
        out: list = []
        for (whole, piece), Y in zip(parts, Ys, strict=True):
            try:
                Yp, st = integrate(piece, Y[-1], backend, rtol, atol)
            except SolverError as exc:
                out.append(str(exc))
                continue
            out.append((whole, np.concatenate([Y, Yp[1:]]), st))
        return out
    from flowdivider.simulation.fast import run_fast_batch

    atol = ATOL if atol is None else np.asarray(atol, dtype=float)
    b = run_fast_batch(np.array([Y[-1] for Y in Ys]), np.array([p.p for p in preps]),
                       [pc.segs for _, pc in parts], parts[0][1].t_out, rtol, atol,
                       parallel=parallel, check=False)
    return [(whole, np.concatenate([Y, b.Y[j][1:]]),
             run_stats(n_steps=int(b.n_steps[j]), n_rejected=int(b.n_rejected[j]),
                       n_jac=int(b.n_jac[j]), n_segments=len(piece.segs)))
            if b.status[j] == 0 else str(b.messages[j])
            for j, ((whole, piece), Y) in enumerate(zip(parts, Ys, strict=True))]


def until_steady(preps: Sequence[Prepared], Ys: Sequence[np.ndarray], stats: Sequence[dict],
                 backend: str, rtol: float = RTOL, atol: np.ndarray | None = None,
                 parallel: bool = True, outputs=None, rows_out: list | None = None
                 ) -> list[tuple | str]:
    """Continue runs that share an output grid, round by round, until each is steady or
    at its record limit (:func:`needs_longer_record`).

    Each round checks the runs cheaply (:func:`~flowdivider.simulation.postprocess.
    verdicts`, from the load flows and the spool speed) and continues only those that
    need it, together (:func:`continue_runs`).  Returns, per run, ``(prepared run, state
    history, statistics, (U, out))`` or the message of a failed continuation; ``(U,
    out)`` are ``outputs(prep, Y)`` of the final record (default
    :func:`~flowdivider.simulation.postprocess.load_flows`; pass ``series`` for every
    output), computed once: the check of the last round reuses them.

    ``rows_out``: a list to which the check's compiled numbers
    (:class:`~flowdivider.simulation.postprocess.Rows`, with the state means) are
    appended when the first check covered every run, read their whole histories (one
    block of them, or one run) and continued none: those of the runs'
    :func:`~flowdivider.simulation.postprocess.summaries` (``rows=``), which then need
    not make them again (as ``simulate`` does for one run).  With the state means the
    check's finiteness test covers the averaged states too, which a successful
    integration always leaves finite (the integrator stops at a non-finite state).
    """
    from flowdivider.simulation.postprocess import (
        Rows,
        load_flows,
        load_flows_rows,
        summary_widths,
        verdicts,
    )

    outputs = outputs or load_flows
    if outputs is load_flows and len(preps) > 1:  # all at once: rows of one array each
        UU, OUT = load_flows_rows(preps, Ys)
        UO = [(UU[j], OUT[j]) for j in range(len(preps))]
    else:
        UO = [outputs(p, Y) for p, Y in zip(preps, Ys, strict=True)]
    res: list = [(p, Y, st, uo) for p, Y, st, uo in zip(preps, Ys, stats, UO, strict=True)]
    # a fixed record, or one at its limit, is never continued: no check needed
    todo = [r for r, p in enumerate(preps) if needs_longer_record(p, False, True)]
    first = rows_out is not None and len(todo) == len(preps)
    while todo:
        # the check reads v, Q_L1, Q_L2 and Q_s only: whole histories where they are
        # one block (a view), else a copy of just the leading columns that hold them
        # (indices unchanged)
        ps = [res[r][0] for r in todo]
        Y = stack_rows([res[r][1] for r in todo], m.S_V + 1)
        OUT = stack_rows([res[r][3][1] for r in todo], max(m.O_QL1, m.O_QL2) + 1)
        UU = stack_rows([res[r][3][0] for r in todo], m.U_QS + 1)
        rows = None
        if first and Y.shape[-1] >= summary_widths(ps)[0]:  # whole histories: the
            rows = Rows(ps, Y, OUT, UU)  # summaries' numbers too (state means and all)
        v = verdicts(ps, Y, OUT, UU, rows)
        todo = [r for r, (steady, stable) in zip(todo, v, strict=True)
                if needs_longer_record(res[r][0], steady, stable)]
        if not todo:
            if rows is not None:
                rows_out.append(rows)  # type: ignore[union-attr]
            break
        first = False
        got = continue_runs([res[r][0] for r in todo], [res[r][1] for r in todo], backend,
                            rtol, atol, parallel)
        for r, g in zip(todo, got, strict=True):
            res[r] = g if isinstance(g, str) else (
                g[0], g[1], add_stats(res[r][2], g[2]), outputs(g[0], g[1]))
        todo = [r for r in todo if not isinstance(res[r], str)]
    return res


def simulate(design: ValveDesign | None = None, scenario: Scenario | None = None,
             backend: str = "fast", *, effects: m.Effects | None = None,
             rtol: float = RTOL, atol: np.ndarray | None = None,
             metrics: bool = True) -> SimulationResult:
    """Run ``scenario`` (default: the standard test) for ``design`` (default: Table 3).

    Parameters
    ----------
    design : ValveDesign, optional
    scenario : Scenario or str, optional
        A scenario, or its name (``"standard"``, ``"rig"``, ``"ratio-step"``, ``"sync"``:
        the scenario with its default options, :func:`~flowdivider.scenarios.get_scenario`).
    backend : ``"fast"`` (compiled, default) or ``"scipy"`` (reference)
    effects : Effects, optional
        Which non-ideal effects are on (``Effects.ideal()``: the paper's ideal model).
    rtol, atol : tolerances (relative; absolute per state, default 1e-6 x STATE_SCALE)
    metrics : bool
        Compute the paper's error metrics (Eqs. 7-14).

    Returns
    -------
    SimulationResult
        Post-processed by :func:`~flowdivider.simulation.postprocess.finish`, the same
        summary code as ``simulate_batch``.  The record ends when steady or at
        ``scenario.record_limit`` (module docstring); ``result.record`` says how long
        it is and ``metrics["steady"]`` whether it is steady.

    Raises
    ------
    ParameterError
        For an argument of the wrong type or value (named), a design the scenario
        cannot size.
    SolverError
        If no initial equilibrium exists or the integration fails (names the time).
    """
    check_backend(backend)
    design, scenario = check_design(design), check_scenario(scenario)
    check_options(effects, rtol, atol, metrics)
    prep = scenario.prepare(design, effects)  # first: a design it cannot size fails at once
    if backend == "fast":  # on a cold cache the core builds on both cores (fast.py)
        from flowdivider.simulation.fast import expect_integration

        expect_integration()
    y0 = initial_state(prep, compiled=backend == "fast")
    Y, stats = integrate(prep, y0, backend, rtol, atol)
    from flowdivider.simulation.postprocess import Rows, load_flows, verdicts

    # until_steady for one run: each record judged on its load flows, the last record's
    # kept for finish (the other outputs are made only if the result's ``out`` is read)
    while True:
        U, OUT = load_flows(prep, Y)
        rows = None
        if not needs_longer_record(prep, False, True):
            break
        rows = Rows([prep], Y[None], OUT[None], U[None])  # the verdict's, and finish's
        steady, stable = verdicts([prep], Y[None], OUT[None], U[None], rows)[0]
        if not needs_longer_record(prep, steady, stable):
            break
        got = continue_runs([prep], [Y], backend, rtol, atol)[0]
        if isinstance(got, str):
            raise SolverError(got)
        prep, Y, stats = got[0], got[1], add_stats(stats, got[2])
    return finish(prep, Y, backend, stats, effects, metrics, U_loads=(U, OUT), rows=rows)
