"""Results of simulations: one run (:class:`SimulationResult`), many (:class:`BatchResult`).

Also the vocabulary they share: :class:`RunStatus` (how a run of a batch ended) and
:data:`STATS_KEYS` (the solver statistics every backend reports, :func:`run_stats`).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign

#: keys of ``SimulationResult.stats``, the same on every backend (None where a backend
#: cannot tell): accepted steps, rejected steps, right-hand-side evaluations (Jacobian
#: columns included), Jacobian evaluations, LU factorisations, input segments
#: integrated, and the wall-clock time of the integration [s]
STATS_KEYS: tuple[str, ...] = ("n_steps", "n_rejected", "n_rhs", "n_jac", "n_lu",
                               "n_segments", "wall_time")


def run_stats(**values: float | int | None) -> dict:
    """A ``stats`` dict with every key of :data:`STATS_KEYS` (None for those not given).

    Raises
    ------
    KeyError
        For a key that is not in :data:`STATS_KEYS` (a backend must not invent its own).
    """
    unknown = set(values) - set(STATS_KEYS)
    if unknown:
        raise KeyError(f"unknown solver statistics {sorted(unknown)}; the keys are "
                       f"{', '.join(STATS_KEYS)}")
    return {k: values.get(k) for k in STATS_KEYS}


class RunStatus(IntEnum):
    """How one run of a batch ended: ``OK`` or the stage that failed.

    ``BatchResult.status`` holds these as integers (``status == RunStatus.OK`` works);
    :attr:`message` says in words what the code means (``BatchResult.messages`` has the
    particular error).
    """

    OK = 0
    REFUSED = 1
    NO_EQUILIBRIUM = 2
    SOLVER_FAILED = 3
    POSTPROCESS_FAILED = 4

    @property
    def message(self) -> str:
        return _RUN_STATUS_MESSAGES[self]


_RUN_STATUS_MESSAGES = {
    RunStatus.OK: "ok",
    RunStatus.REFUSED: "refused before integration: the design or scenario failed its "
                       "checks (sizing, parameter ranges)",
    RunStatus.NO_EQUILIBRIUM: "no initial equilibrium: the static solve at t = 0 failed",
    RunStatus.SOLVER_FAILED: "the integration failed (step size, step limit or a "
                             "non-finite state)",
    RunStatus.POSTPROCESS_FAILED: "the run finished but its outputs or metrics could not "
                                  "be computed",
}


class LazyOutputs:
    """The algebraic outputs of a state history, computed when first read: the model at
    every sample (:func:`flowdivider.simulation._outputs.outputs_series_nb`, ~0.1 ms for
    a standard test, as long as the run's summary).  ``simulate`` reads only the load
    flows for its summary, so it hands :class:`SimulationResult` one of these for
    ``out``.  Plain arrays, so it pickles (every protocol)."""

    def __init__(self, Y: np.ndarray, p: np.ndarray, U: np.ndarray) -> None:
        self.Y, self.p, self.U = Y, p, U

    def __call__(self) -> np.ndarray:
        from flowdivider.simulation._outputs import outputs_series_nb

        return outputs_series_nb(self.Y, self.p, self.U)


class _OutputsField:
    """The ``out`` field of :class:`SimulationResult` (a dataclass descriptor field): an
    array, or a :class:`LazyOutputs` that makes the array on first access (then kept)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.key = "_" + name

    def __get__(self, obj: object, objtype: type | None = None) -> np.ndarray:
        if obj is None:  # no default: ``out`` stays a required field
            raise AttributeError("out")
        try:
            v = obj.__dict__[self.key]
        except KeyError:  # an instance made without __init__
            raise AttributeError("out") from None
        if isinstance(v, LazyOutputs):
            v = v()
            obj.__dict__[self.key] = v
        return v

    def __set__(self, obj: object, value: np.ndarray | LazyOutputs) -> None:
        obj.__dict__[self.key] = value


@dataclass(frozen=True)
class SimulationResult:
    """States ``Y`` (n, 16), algebraic outputs ``out`` (n, 22) and inputs ``U`` (n, 8) at ``t``.

    Every state (``x, v, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2, Pc1, Pc2, z, y1, yd1, y2,
    yd2``), output (``QL1, QL2, Q_o1, Q_v1, Q_sb1, ... F_flow, F_fric``) and input
    (``Qs, phi_frac, A_L1, A_L2, Pc1_cmd, Pc2_cmd, F1, F2``) is an attribute by name, SI
    units.  ``metrics`` is the dict of the paper's error metrics (Eqs. 7-14) and
    ``pressure_loss`` (with load cylinders also ``sync_error_max``, ``sync_error_end``
    [m], :mod:`flowdivider.analysis.sync`); ``initial`` and ``final`` the settled values
    before the disturbance and at the end (with cylinders ``final`` also has their
    travels ``y1``, ``y2`` [m] at the end of the record);
    ``stable`` and ``oscillation`` the oscillation check of ``Q_L1 - Q_L2`` over the
    second half of the record after the disturbance.  ``steadiness`` is the steady check
    of the record's end (:mod:`~flowdivider.simulation.steadiness`: spool at rest, no
    drift of ``%E_ss``; ``metrics["steady"]`` is its verdict together with the metrics'
    settling-band test) and ``record`` the record used: ``t_end`` [s], ``fixed`` (an
    explicit ``t_end``) and ``limit`` (the longest record the run could extend to, s).

    ``stats`` has the same keys on every backend (:data:`STATS_KEYS`; a value the
    backend cannot tell is None):

    ============== ================================ ========================
    key            meaning                          ``fast`` / ``scipy``
    ============== ================================ ========================
    ``n_steps``    accepted steps                   yes / None
    ``n_rejected`` rejected steps                   yes / None
    ``n_rhs``      right-hand-side evaluations      yes (single runs) / yes
    ``n_jac``      Jacobian evaluations             yes / yes
    ``n_lu``       LU factorisations                None / yes
    ``n_segments`` input segments integrated        yes / yes
    ``wall_time``  wall-clock time of the solve [s] single runs / yes
    ============== ================================ ========================

    In a batch (``simulate_batch``) the fast backend runs designs concurrently, so
    ``wall_time`` (and ``n_rhs``, which its batch kernel does not count) is None there.
    """

    t: np.ndarray
    Y: np.ndarray
    out: np.ndarray = _OutputsField()  # type: ignore[assignment]  # or a LazyOutputs
    U: np.ndarray
    design: ValveDesign
    scenario: Any
    backend: str
    metrics: dict = field(default_factory=dict)
    initial: dict = field(default_factory=dict)
    final: dict = field(default_factory=dict)
    stable: bool = True
    oscillation: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    effects: Any = None
    steadiness: dict = field(default_factory=dict)
    record: dict = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        # only called when normal lookup fails: states, outputs and inputs by name
        if name in m.STATE_NAMES:
            return self.Y[:, m.STATE_NAMES.index(name)]
        if name in m.OUTPUT_NAMES:
            return self.out[:, m.OUTPUT_NAMES.index(name)]
        if name in m.INPUT_NAMES:
            return self.U[:, m.INPUT_NAMES.index(name)]
        raise AttributeError(name)

    @property
    def sync_error(self) -> np.ndarray:
        """The load cylinders' position difference ``y1 - y2`` [m] along ``t`` (zero
        without cylinders; :mod:`flowdivider.analysis.sync`)."""
        return self.Y[:, m.S_Y1] - self.Y[:, m.S_Y2]

    @property
    def columns(self) -> list[str]:
        """Column names of :meth:`table` (time, states, outputs, inputs)."""
        return ["t", *m.STATE_NAMES, *m.OUTPUT_NAMES, *m.INPUT_NAMES]

    def table(self) -> np.ndarray:
        return np.column_stack([self.t, self.Y, self.out, self.U])

    def to_csv(self, path: str | Path) -> Path:
        """Write every column (SI units, named in the header) to ``path``."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.columns)
            for row in self.table():
                w.writerow([f"{v:.10g}" for v in row])
        return path

    def to_dataframe(self):
        """A pandas DataFrame of :meth:`table` indexed by ``t`` (pandas is optional)."""
        import pandas as pd

        return pd.DataFrame(self.table(), columns=self.columns).set_index("t")

    def summary(self) -> dict:
        """The JSON form of ``flowdivider simulate`` (interface.md keys)."""
        return {
            "scenario": self.scenario.name,
            "backend": self.backend,
            "metrics": self.metrics,
            "initial": self.initial,
            "final": self.final,
            "stable": bool(self.stable),
            "oscillation": self.oscillation,
            "steadiness": self.steadiness,
            "record": self.record,
            "stats": self.stats,
        }

    def plot(self, path: str | Path) -> Path:
        """Flows and pressures versus time (paper Figs. 5, 9, 10), PNG or SVG by suffix."""
        from flowdivider.plots.response import plot_response

        return plot_response(self, path)


@dataclass(frozen=True)
class BatchResult:
    """Results of many designs through one scenario; failures recorded, not raised.

    ``summaries[i]`` is design ``i``'s ``SimulationResult.summary()`` (metrics,
    initial and final values, stability) or None when it failed; ``results[i]`` the
    full :class:`SimulationResult` when the batch was run with ``keep_series=True``
    (else None: a thousand full time series would need gigabytes); ``status[i]`` is
    ``RunStatus.OK`` (0) for success, else the :class:`RunStatus` of the stage that
    failed (see :attr:`codes`); ``messages[i]`` says what failed.  ``initial[i]`` is
    the run's initial point ``(p, u0, y0)`` (parameters, inputs at ``t = 0`` and their
    static equilibrium, SI) where the compiled Newton solved it (the fast backend;
    else None): a caller that needs the same equilibrium (the optimiser's stability
    objective at a standard test's nominal point) takes it from here.
    """

    summaries: list
    results: list
    status: np.ndarray
    messages: list[str]
    initial: list | None = None

    @property
    def ok(self) -> np.ndarray:
        return self.status == RunStatus.OK

    @property
    def codes(self) -> list[RunStatus]:
        """``status`` as :class:`RunStatus` members."""
        return [RunStatus(int(s)) for s in self.status]

    def metric(self, name: str) -> np.ndarray:
        """One metric for every design (NaN where the design failed)."""
        return np.array([s["metrics"][name] if s is not None else np.nan
                         for s in self.summaries])
