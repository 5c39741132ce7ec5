r"""Stability over a grid of operating points: ``phi_frac`` x ``Q_s`` x load pressure.

The paper (Sec. 4) asks for the Routh-Hurwitz test "repeated over the operating
points".  :func:`stability_map` sets both load orifices for each load pressure
(:func:`load_orifice_areas`), runs :func:`flowdivider.analysis.stability.stability` at
every point and collects the verdicts in a :class:`StabilityMap` table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flowdivider import model as m
from flowdivider.analysis.friction_linear import canonical_friction, check_friction
from flowdivider.analysis.linearization import check_temperature
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.files import jsonable
from flowdivider.fluid import DEFAULT_OIL, RATED_TEMPERATURE
from flowdivider.validate import finite_array, in_range, positive


def load_orifice_areas(design: ValveDesign, phi_frac: float, Qs: float,
                       load_pressure: float, temperature: float = RATED_TEMPERATURE
                       ) -> tuple[float, float]:
    r"""Load orifice areas [m^2] that put both loads at ``load_pressure`` [Pa].

    .. math::  A_{Li} = \frac{Q_{Lid}}{C_d \sqrt{2 P_L / \rho(T)}}

    (the orifice equation, paper Eqs. 1-2, to tank), with the desired branch flows
    ``Q_L1d, Q_L2d`` of Eq. 6 at ``phi_frac`` and ``Qs`` (identical fixed orifices)
    and the oil density at the run's temperature ``T`` (the loads are set for their
    pressure at the oil they see: :meth:`flowdivider.fluid.HydraulicOil.factors`).

    Parameters
    ----------
    design : ValveDesign
        Gives ``Cd`` [-] and ``rho`` [kg/m^3].
    phi_frac : float
        ``phi/phi0`` [-], in (0, 1).
    Qs : float
        Source flow [m^3/s], > 0.
    load_pressure : float
        Load pressure of both branches [Pa], > 0.
    temperature : float
        Oil temperature [degC] (default the rated 40).
    """
    from flowdivider.steady import desired_flows

    positive("load_pressure", load_pressure, "Pa")
    q1, q2 = desired_flows(positive("Qs", Qs, "m^3/s"),
                           in_range("phi_frac", phi_frac, 0.0, 1.0, low_open=True,
                                    high_open=True))
    rho = design.rho * DEFAULT_OIL.factors(check_temperature(temperature))[0]
    k = design.Cd * math.sqrt(2.0 * load_pressure / rho)
    return q1 / k, q2 / k


@dataclass(frozen=True)
class StabilityMap:
    """Stability over a grid of operating points, in table form (one row a point).

    Columns (tuples of equal length): ``phi_frac`` [-], ``Qs`` [m^3/s], ``load_pressure``
    [Pa], ``A_L1``, ``A_L2`` [m^2], ``stable``, ``routh_hurwitz_stable``, ``agree``,
    ``spectral_abscissa`` [1/s], ``min_damping_ratio`` [-], ``slowest_time_constant``
    [s], ``error`` (``None``, or why the point has no result - e.g. no equilibrium; such
    points count as not stable and are left out of ``all_agree``), and
    ``eigenvalues`` (one array per point, empty where ``error``).
    """

    phi_frac: tuple
    Qs: tuple
    load_pressure: tuple
    A_L1: tuple
    A_L2: tuple
    stable: tuple
    routh_hurwitz_stable: tuple
    agree: tuple
    spectral_abscissa: tuple
    min_damping_ratio: tuple
    slowest_time_constant: tuple
    error: tuple
    eigenvalues: tuple
    friction: str
    temperature: float = RATED_TEMPERATURE

    COLUMNS = ("phi_frac", "Qs", "load_pressure", "A_L1", "A_L2", "stable",
               "routh_hurwitz_stable", "agree", "spectral_abscissa", "min_damping_ratio",
               "slowest_time_constant", "error")

    def __len__(self) -> int:
        return len(self.phi_frac)

    @property
    def solved(self) -> tuple:
        return tuple(e is None for e in self.error)

    @property
    def all_agree(self) -> bool:
        """Eigenvalue and Routh-Hurwitz verdicts agree at every solved point."""
        return all(a for a, ok in zip(self.agree, self.solved, strict=True) if ok)

    @property
    def all_stable(self) -> bool:
        return all(self.stable) and len(self) > 0

    def rows(self) -> list[dict]:
        return [{c: getattr(self, c)[i] for c in self.COLUMNS} for i in range(len(self))]

    def to_dict(self) -> dict:
        """JSON-ready table: ``columns``, ``rows`` (non-finite numbers as ``None``),
        ``all_agree``, ``all_stable``, ``friction``, ``temperature`` [degC]."""
        return {
            "columns": list(self.COLUMNS),
            "rows": [[jsonable(r[c]) for c in self.COLUMNS] for r in self.rows()],
            "all_agree": self.all_agree,
            "all_stable": self.all_stable,
            "friction": self.friction,
            "temperature": self.temperature,
        }


def _grids(phi_fracs, Qss, load_pressures) -> list[np.ndarray]:
    """The three axes, validated: non-empty, > 0, and ``phi_fracs`` < 1."""
    grids = []
    for name, vals in (("phi_fracs", phi_fracs), ("Qss", Qss),
                       ("load_pressures", load_pressures)):
        a = finite_array(name, vals)
        if a.size == 0:
            raise ParameterError(f"{name} must hold at least one value")
        if np.any(a <= 0.0):
            raise ParameterError(f"{name} must be > 0")
        grids.append(a)
    if np.any(grids[0] >= 1.0):
        raise ParameterError("phi_fracs must lie in the accepted range (0, 1)")
    return grids


def _map_point(d: ValveDesign, f: float, q: float, pl: float, **options
               ) -> tuple[dict, np.ndarray]:
    """One row of the map (and its eigenvalues); a failed equilibrium is recorded."""
    from flowdivider.analysis.stability import stability

    a1, a2 = load_orifice_areas(d, f, q, pl, options.get("temperature", RATED_TEMPERATURE))
    row = {"phi_frac": float(f), "Qs": float(q), "load_pressure": float(pl),
           "A_L1": a1, "A_L2": a2}
    try:
        r = stability(d, phi_frac=float(f), Qs=float(q), A_L1=a1, A_L2=a2, **options)
    except SolverError as e:
        row.update(stable=False, routh_hurwitz_stable=False, agree=False,
                   spectral_abscissa=math.nan, min_damping_ratio=math.nan,
                   slowest_time_constant=math.nan, error=str(e))
        return row, np.zeros(0, dtype=complex)
    row.update(stable=r.stable, routh_hurwitz_stable=r.routh_hurwitz_stable,
               agree=r.agree, spectral_abscissa=r.spectral_abscissa,
               min_damping_ratio=r.min_damping_ratio,
               slowest_time_constant=r.slowest_time_constant, error=None)
    return row, r.eigenvalues


def stability_map(
    design: ValveDesign | None,
    phi_fracs: Sequence[float],
    Qss: Sequence[float],
    load_pressures: Sequence[float],
    *,
    effects: m.Effects | None = None,
    friction: str = "sliding",
    x_amp: float | None = None,
    temperature: float = RATED_TEMPERATURE,
) -> StabilityMap:
    """Stability over every combination of ``phi_frac``, ``Q_s`` and load pressure.

    At each point both load orifices are set by :func:`load_orifice_areas` so that
    the loads sit at the given pressure [Pa] with the ideal flow division, the model
    is linearised (:func:`flowdivider.analysis.linearization.linearize`) and
    :func:`flowdivider.analysis.stability.stability` gives both verdicts.  A point
    whose equilibrium cannot be found is recorded with its ``error`` and the rest of
    the map still completes.

    Parameters
    ----------
    design : ValveDesign or None (Table 3)
    phi_fracs : sequence of float in (0, 1)
    Qss : sequence of float > 0 [m^3/s]
    load_pressures : sequence of float > 0 [Pa]
    effects, friction, x_amp, temperature
        As for :func:`flowdivider.analysis.linearization.linearize` (``temperature``:
        oil temperature [degC]; the design is sized at 40 degC, the loads set at ``T``).
    """
    d = design or ValveDesign.paper_optimum()
    check_friction(friction, x_amp)
    temp = check_temperature(temperature)
    phis, qss, pls = _grids(phi_fracs, Qss, load_pressures)
    cols: dict[str, list] = {c: [] for c in StabilityMap.COLUMNS}
    eigs = []
    for f in phis:
        for q in qss:
            for pl in pls:
                row, ev = _map_point(d, f, q, pl, effects=effects, friction=friction,
                                     x_amp=x_amp, temperature=temp)
                for c in StabilityMap.COLUMNS:
                    cols[c].append(row[c])
                eigs.append(ev)
    return StabilityMap(**{c: tuple(v) for c, v in cols.items()}, eigenvalues=tuple(eigs),
                        friction=canonical_friction(friction), temperature=temp)


__all__ = ["StabilityMap", "load_orifice_areas", "stability_map"]
