"""The reference backend: scipy's ``solve_ivp`` on the model as plain Python/numpy.

It is the trusted baseline the compiled backend is measured against: the implicit
Runge-Kutta method Radau IIA of order 5 (``method="Radau"``, Hairer & Wanner, *Solving
Ordinary Differential Equations II*, Sec. IV.8) with explicit relative and per-state
absolute tolerances,
integrated segment by segment so that it never steps across an input discontinuity
(every segment restarts with a fresh step size and Jacobian, which solve_ivp estimates
by finite differences).

Why Radau and not BDF: the spool on its oil-spring end chambers is a stiff, lightly
damped oscillator (for the Table 3 design an eigenvalue pair near -1.3e3 +- 3.0e4j rad/s,
damping ratio ~0.04, beside real modes down to -2e6 1/s).  BDF of order above 2 is not
A-stable near the imaginary axis, so ``solve_ivp(method="BDF")`` crawls (about 150,000
right-hand-side calls and 30 s for the standard test), while the L-stable Radau IIA
takes about 3,400 calls and 0.5 s at ``rtol = 1e-6``; LSODA is in between.
"""


from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flowdivider import model as m
from flowdivider.errors import SolverError
from flowdivider.scenarios.signals import Segment, interp_inputs

#: default tolerances shared by both backends: relative 1e-6, absolute 1e-6 of each
#: state's typical magnitude (1 nm for x, 1 Pa for pressures)
RTOL = 1e-6
ATOL = 1e-6 * m.STATE_SCALE
#: work limit of one reference run [right-hand-side calls]: a normal standard test needs
#: ~1,500; a pathological design (a limit cycle, a spool hammering a stop) can need
#: millions (minutes), which an optimisation must not wait for
MAX_NFEV = 200_000


class _WorkLimit(Exception):
    pass


def run_reference(y0: np.ndarray, p: np.ndarray, segs: Sequence[Segment], t_out: np.ndarray,
                  rtol: float = RTOL, atol: np.ndarray | None = None, method: str = "Radau",
                  where: str = "scenario", max_nfev: int = MAX_NFEV
                  ) -> tuple[np.ndarray, dict]:
    """Integrate the model from ``y0`` through ``segs``; states at ``t_out``.

    Returns
    -------
    Y : (len(t_out), N_STATES) array
    stats : dict with ``nfev``, ``njev``, ``nlu``, ``n_segments``

    Raises
    ------
    SolverError
        When solve_ivp fails or a state becomes non-finite, naming the time.
    """
    from scipy.integrate import solve_ivp  # here: the fast path's start-up need not load it

    atol = ATOL if atol is None else atol
    Y = np.empty((t_out.size, m.N_STATES))
    y = np.array(y0, dtype=float)
    stats = {"nfev": 0, "njev": 0, "nlu": 0, "n_segments": len(segs)}
    dy = np.empty(m.N_STATES)
    out = np.empty(m.N_OUTPUTS)
    u = np.empty(m.N_INPUTS)
    calls = [0]
    idx = m.active_states(p)  # the inert cylinder states of plain loads held out
    for k, seg in enumerate(segs):
        last = k == len(segs) - 1
        mask = (t_out >= seg.t0) & ((t_out <= seg.t1) if last else (t_out < seg.t1))
        T, U = seg.T, seg.U

        def fun(t, yy, T=T, U=U):
            calls[0] += 1
            if calls[0] > max_nfev:
                raise _WorkLimit(t)
            interp_inputs(t, T, U, u)
            y[idx] = yy
            m.model_eval(y, p, u, dy, out)
            return dy[idx]

        te = t_out[mask]
        add_end = te.size == 0 or te[-1] < seg.t1
        if add_end:  # evaluate at the segment end too: the next segment starts there
            te = np.append(te, seg.t1)
        try:
            sol = solve_ivp(fun, (seg.t0, seg.t1), y[idx], method=method, t_eval=te,
                            rtol=rtol, atol=np.broadcast_to(atol, y.shape)[idx],
                            dense_output=False)
        except _WorkLimit as exc:
            raise SolverError(
                f"the reference solver ({method}) gave up at t = {exc.args[0]:.6g} s in the "
                f"{where} after {max_nfev} right-hand-side calls; likely cause: a sustained "
                "oscillation (flowdivider stability) or a very slow design; the fast "
                "backend handles such runs") from None
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise SolverError(
                f"the reference solver ({method}) failed at t = {seg.t0:.6g} s (start of a "
                f"segment) in the {where}: {exc}; the model produced a non-finite value: "
                "check the design for zero or non-finite parameters") from exc
        if sol.status != 0 or not np.all(np.isfinite(sol.y)):
            t_fail = float(sol.t[-1]) if sol.t.size else seg.t0
            raise SolverError(
                f"the reference solver ({method}) failed at t = {t_fail:.6g} s in the "
                f"{where}: {sol.message}; likely causes: a design far outside its "
                "operating range (an orifice or bridge near zero), or tolerances too tight")
        stats["nfev"] += sol.nfev
        stats["njev"] += sol.njev
        stats["nlu"] += sol.nlu
        Y[mask] = y  # the held-out states keep their values
        Y[np.ix_(mask, idx)] = (sol.y[:, :-1] if add_end else sol.y).T
        y[idx] = sol.y[:, -1]
    return Y, stats
