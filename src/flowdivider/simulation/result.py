"""The result of one simulation: time series of every state, flow, force and input."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign


@dataclass(frozen=True)
class SimulationResult:
    """States ``Y`` (n, 11), algebraic outputs ``out`` (n, 22) and inputs ``U`` (n, 6) at ``t``.

    Every state (``x, v, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2, Pc1, Pc2``), output
    (``QL1, QL2, Q_o1, Q_v1, Q_sb1, ... F_flow, F_fric``) and input (``Qs, phi_frac,
    A_L1, A_L2, Pc1_cmd, Pc2_cmd``) is an attribute by name, SI units.  ``metrics`` is
    the dict of the paper's error metrics (Eqs. 7-14) and ``pressure_loss``; ``initial``
    and ``final`` the settled values before the disturbance and at the end.
    """

    t: np.ndarray
    Y: np.ndarray
    out: np.ndarray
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
            "stats": self.stats,
        }

    def plot(self, path: str | Path) -> Path:
        """Flows and pressures versus time (paper Figs. 5, 9, 10), PNG or SVG by suffix."""
        from flowdivider.plots.response import plot_response

        return plot_response(self, path)
