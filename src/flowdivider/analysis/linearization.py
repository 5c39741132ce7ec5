r"""The valve model linearised: at a given state, or at a static equilibrium.

python-control's order of work: an operating point (a state and the inputs it is
held at), then the linear system there, then its poles and damping
(:mod:`flowdivider.analysis.stability`).

* :func:`linearize_state` - the Jacobian ``A = d rhs/d y`` of
  :func:`flowdivider.model.rhs` at a **given** state ``y`` and inputs ``u`` with the
  parameters ``p`` (a rig operating point, a state with overrides, the final state of
  a simulation), by central differences (:func:`numerical_jacobian`);
* :func:`operating_point` - the static equilibrium of a design at its operating
  point (:func:`flowdivider.steady.solve_steady`), and
  :func:`scenario_operating_point` - that of a prepared scenario at a time;
* :func:`linearize` - :func:`operating_point` then :func:`linearize_state`.

States of the linear model
--------------------------
The model has 11 states; the last two, ``Pc1`` and ``Pc2``, are first-order lags
of the loads' commanded back-pressures, ``dPc/dt = (Pc_cmd - Pc)/tau_load``.  No
valve state enters their equations, so the Jacobian is block triangular and its
eigenvalues are those of the 9x9 valve block (``x, v, Ps, Pa1, Pa2, PL1, PL2, Pb1,
Pb2``) plus ``-1/tau_load`` twice, whatever the design.  They say nothing about the
valve, so they are **dropped consistently**: ``Linearization.A`` is the 9x9 valve
block with ``Pc1, Pc2`` held at their values in the state (inputs); the full 11x11
Jacobian is kept as ``Linearization.A_full`` for reference.

A state that is not an equilibrium is linearised all the same (the linear model of
the deviation from the trajectory through it, to first order);
``Linearization.rhs0``, the model's derivative there, says how far from rest it is.
How the friction enters is :mod:`flowdivider.analysis.friction_linear`.

Reference: Merritt, *Hydraulic Control Systems* (1967), ch. 5 (spool-valve stability).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from flowdivider import model as m
from flowdivider.analysis.friction_linear import (
    check_friction,
    friction_damping,
    jacobian_params,
)
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.validate import finite_array, in_range

#: states of the linear valve model (the 11-state model without the load lags)
LIN_STATES = m.STATE_NAMES[: m.S_PB2 + 1]
N_LIN = len(LIN_STATES)


def numerical_jacobian(f: Callable[[np.ndarray], np.ndarray], y0: np.ndarray,
                       steps: np.ndarray) -> np.ndarray:
    r"""Jacobian of ``f`` at ``y0`` by central differences.

    .. math::  A_{ij} \approx \frac{f_i(y_0 + h_j e_j) - f_i(y_0 - h_j e_j)}{2 h_j}

    Truncation error ``O(h_j^2 f''')``, rounding error ``O(eps |f| / h_j)`` (any
    numerical-analysis text, e.g. Nocedal & Wright 2006, sec. 8.1).  Exact (up to
    rounding) for ``f`` linear or quadratic in ``y_j``.

    Parameters
    ----------
    f : callable
        ``f(y) -> dy``, both 1-D arrays of length ``n``.
    y0 : (n,) array
        Point of linearisation.
    steps : (n,) array
        Step ``h_j > 0`` of each variable, in its own unit.

    Returns
    -------
    A : (n, n) array
        ``d f_i / d y_j``, in ``[f unit]/[y unit]``.
    """
    y0 = finite_array("y0", y0)
    h = finite_array("steps", steps)
    if h.shape != y0.shape or np.any(h <= 0):
        raise ParameterError("steps must be positive, one per state")
    n = y0.size
    A = np.empty((n, n))
    for j in range(n):
        yp = y0.copy()
        ym = y0.copy()
        yp[j] += h[j]
        ym[j] -= h[j]
        A[:, j] = (np.asarray(f(yp), dtype=float) - np.asarray(f(ym), dtype=float)) / (2 * h[j])
    if not np.all(np.isfinite(A)):
        raise SolverError("the model's Jacobian is not finite at the linearised state")
    return A


@dataclass(frozen=True)
class Linearization:
    """The valve model linearised at a state (all SI).

    ``d(dy)/dt = A dy`` for the deviation ``dy`` of the 9 valve states
    :data:`LIN_STATES` (``x`` [m], ``v`` [m/s], pressures [Pa]); ``A`` has the unit
    ``[state_i]/([state_j] s)``.  ``scaled_A()`` is the same matrix for the states
    divided by :data:`flowdivider.model.STATE_SCALE` (dimensionless states, unit 1/s).

    Attributes
    ----------
    A : (9, 9) array
        Valve block of the Jacobian, friction treated as ``friction`` says.
    A_full : (11, 11) array
        The whole Jacobian, load lags included.
    y0 : (11,) array
        The linearised state.
    u : (6,) array
        The inputs held (``flowdivider.model.INPUT_NAMES``).
    p : (39,) array
        The model's parameters (friction switched as simulated).
    design : ValveDesign or None
        The design, when the state came from one.
    effects : Effects
        The model effects (read from ``p``'s switches when not given).
    friction : str
        One of :data:`flowdivider.analysis.friction_linear.FRICTION_MODES`.
    friction_damping : float
        The equivalent viscous damping of the friction [N s/m].
    rel_step : float
        Difference step over the state scale [-].
    rhs0 : (11,) array or None
        The model's derivative at ``(y0, u)`` [state unit/s]: zero at an equilibrium.
    """

    A: np.ndarray
    A_full: np.ndarray
    y0: np.ndarray
    u: np.ndarray
    p: np.ndarray
    design: ValveDesign | None
    effects: m.Effects
    friction: str
    friction_damping: float
    rel_step: float
    state_names: tuple = LIN_STATES
    scale: np.ndarray = field(default_factory=lambda: m.STATE_SCALE[:N_LIN].copy())
    rhs0: np.ndarray | None = None

    @property
    def phi_frac(self) -> float:
        return float(self.u[m.U_PHI])

    @property
    def Qs(self) -> float:
        return float(self.u[m.U_QS])

    def scaled_A(self) -> np.ndarray:
        """``D^-1 A D`` with ``D = diag(STATE_SCALE)``: the same eigenvalues, entries
        of comparable size (a similarity transform)."""
        return self.A * self.scale[None, :] / self.scale[:, None]


@dataclass(frozen=True)
class OperatingPoint:
    """A state of the model, the inputs it is held at and the model's parameters (SI).

    ``y`` (11 states, :data:`flowdivider.model.STATE_NAMES`), ``u`` (6 inputs,
    :data:`flowdivider.model.INPUT_NAMES`), ``p`` (:func:`flowdivider.model.build_params`),
    and the ``design`` it came from (``None`` if unknown).
    """

    p: np.ndarray
    y: np.ndarray
    u: np.ndarray
    design: ValveDesign | None = None

    def linearize(self, **options) -> Linearization:
        """:func:`linearize_state` at this point (``friction``, ``x_amp``, ``rel_step``)."""
        return linearize_state(self.p, self.y, self.u, design=self.design, **options)


def operating_point(
    design: ValveDesign | None = None,
    *,
    phi_frac: float = 0.5,
    Qs: float | None = None,
    A_L1: float | None = None,
    A_L2: float | None = None,
    effects: m.Effects | None = None,
    Pc1: float = 0.0,
    Pc2: float = 0.0,
) -> OperatingPoint:
    """The static equilibrium of a design at an operating point.

    :func:`flowdivider.steady.solve_steady` (spool at rest, all pressures constant, no
    friction force held) with the parameters of :func:`flowdivider.model.build_params`.

    Parameters
    ----------
    design : ValveDesign, optional
        Default: the paper's Table 3 design.
    phi_frac : float
        Spool angle ``phi/phi0`` [-], in (0, 1).
    Qs : float, optional
        Source flow [m^3/s]; default the design's nominal flow.
    A_L1, A_L2 : float, optional
        Load orifice areas [m^2]; default sized for the nominal load pressure.
    effects : Effects, optional
        Which non-ideal effects the model includes (default all).
    Pc1, Pc2 : float
        Load back-pressures [Pa] (held).
    """
    from flowdivider.sizing import size_design
    from flowdivider.steady import solve_steady

    d = design or ValveDesign.paper_optimum()
    eff = effects or m.Effects()
    ss = solve_steady(d, phi_frac=phi_frac, Qs=Qs, A_L1=A_L1, A_L2=A_L2, Pc1=Pc1, Pc2=Pc2,
                      effects=eff)
    p = m.build_params(d, eff, sizing=size_design(d))
    return OperatingPoint(p=p, y=ss.y.copy(), u=ss.u.copy(), design=d)


def scenario_operating_point(prepared, t: float = 0.0) -> OperatingPoint:
    """The static equilibrium of a prepared scenario at its inputs at time ``t``.

    The inputs are the scenario's signals just after ``t`` (``t = 0``: the initial
    point; ``t = step_time``: the point the step leads to), the parameters those of
    the scenario's hardware (rig volumes, fixed orifices, load lags).  Solved by
    :func:`flowdivider.steady.static_equilibrium` without friction force held.

    Parameters
    ----------
    prepared : Prepared
        ``Scenario.prepare(design)``.
    t : float
        Time [s] at which the inputs are read, >= 0.
    """
    from flowdivider.steady import static_equilibrium

    t = in_range("t", t, 0.0, float("inf"), unit="s")
    u = np.array([sg.right(t) for sg in prepared.signals], dtype=float)
    y = static_equilibrium(prepared.p, u)
    return OperatingPoint(p=np.array(prepared.p, dtype=float), y=y, u=u,
                          design=prepared.design)


def _effects_of(p: np.ndarray) -> m.Effects:
    """The :class:`~flowdivider.model.Effects` that ``p``'s switches encode."""
    return m.Effects(flow_forces=bool(p[m.P_ON_FLOW]), friction=bool(p[m.P_ON_FRIC]),
                     leakage=bool(p[m.P_ON_LEAK]), damping=bool(p[m.P_ON_DAMP]),
                     stops=bool(p[m.P_ON_STOPS]))


def _state_arrays(p, y, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``p``, an 11-state ``y`` (a 9-state ``y`` gets ``Pc = Pc_cmd``), ``u``."""
    p = finite_array("p", p)
    y = finite_array("y", y)
    u = finite_array("u", u)
    if p.shape != (m.N_PARAMS,):
        raise ParameterError(f"p must hold the {m.N_PARAMS} model parameters "
                             f"(flowdivider.model.build_params), got shape {p.shape}")
    if u.shape != (m.N_INPUTS,):
        raise ParameterError(f"u must hold the {m.N_INPUTS} inputs "
                             f"{', '.join(m.INPUT_NAMES)}, got shape {u.shape}")
    if y.shape == (N_LIN,):
        y = np.concatenate([y, u[[m.U_PC1, m.U_PC2]]])
    if y.shape != (m.N_STATES,):
        raise ParameterError(f"y must hold the {m.N_STATES} states "
                             f"{', '.join(m.STATE_NAMES)} (or the first {N_LIN}), "
                             f"got shape {y.shape}")
    return p, y, u


def linearize_state(
    p: np.ndarray,
    y: np.ndarray,
    u: np.ndarray,
    *,
    design: ValveDesign | None = None,
    effects: m.Effects | None = None,
    friction: str = "sliding",
    x_amp: float | None = None,
    rel_step: float = 1e-6,
) -> Linearization:
    r"""Linearise the dynamic model at a given state and inputs.

    The Jacobian of :func:`flowdivider.model.rhs` at ``(y, u)`` is taken by central
    differences with the step of state ``j`` ``h_j = rel_step * STATE_SCALE[j]``
    (1 nm, 10 nm/s, 1 Pa by default: far inside the orifice law's 1 kPa transition
    and the end stops' smoothing, far above rounding).  The friction is treated as
    ``friction`` says (:mod:`flowdivider.analysis.friction_linear`); the load lags
    ``Pc1, Pc2`` are dropped (``A`` is 9x9, module docstring).

    Parameters
    ----------
    p : (39,) array
        Model parameters, :func:`flowdivider.model.build_params` (or ``Prepared.p``).
    y : (11,) or (9,) array
        The state (SI); 9 values are the valve states, with ``Pc1, Pc2`` at ``u``'s
        commanded values.
    u : (6,) array
        Inputs ``Qs`` [m^3/s], ``phi_frac`` [-], ``A_L1, A_L2`` [m^2], ``Pc1_cmd,
        Pc2_cmd`` [Pa].
    design : ValveDesign, optional
        Recorded in the result (the state's design, if known).
    effects : Effects, optional
        Recorded in the result; default read from ``p``'s switches.
    friction : {"sliding", "describing", "regularised"}
        Treatment of the friction.
    x_amp : float, optional
        Spool oscillation amplitude [m] for ``friction="describing"``.
    rel_step : float
        Difference step over the state scale [-], in (0, 1e-2].

    Returns
    -------
    Linearization
    """
    xa = check_friction(friction, x_amp)
    rs = in_range("rel_step", rel_step, 0.0, 1e-2, low_open=True)
    p, y0, u = _state_arrays(p, y, u)
    p_lin = jacobian_params(p, friction)
    A_full = numerical_jacobian(lambda yy: m.rhs(yy, p_lin, u), y0, rs * m.STATE_SCALE)
    A = A_full[:N_LIN, :N_LIN].copy()
    B_eq = friction_damping(A, p, float(y0[m.S_V]), friction, xa)
    if friction == "describing":
        A[m.S_V, m.S_V] -= B_eq / p[m.P_MASS]
        A_full[m.S_V, m.S_V] -= B_eq / p[m.P_MASS]
    return Linearization(A=A, A_full=A_full, y0=y0, u=u, p=p, design=design,
                         effects=effects or _effects_of(p), friction=friction,
                         friction_damping=float(B_eq), rel_step=rs, rhs0=m.rhs(y0, p, u))


def linearize(
    design: ValveDesign | None = None,
    *,
    phi_frac: float = 0.5,
    Qs: float | None = None,
    A_L1: float | None = None,
    A_L2: float | None = None,
    effects: m.Effects | None = None,
    friction: str = "sliding",
    x_amp: float | None = None,
    Pc1: float = 0.0,
    Pc2: float = 0.0,
    rel_step: float = 1e-6,
) -> Linearization:
    r"""Linearise the dynamic model at its static equilibrium.

    :func:`operating_point` (spool at rest, all pressures constant, no friction
    force held), then :func:`linearize_state` there.

    Parameters
    ----------
    design : ValveDesign, optional
        Default: the paper's Table 3 design.
    phi_frac : float
        Spool angle ``phi/phi0`` [-], in (0, 1).
    Qs : float, optional
        Source flow [m^3/s]; default the design's nominal flow.
    A_L1, A_L2 : float, optional
        Load orifice areas [m^2]; default sized for the nominal load pressure.
    effects : Effects, optional
        Which non-ideal effects the model includes (default all).
    friction : {"sliding", "describing", "regularised"}
        Treatment of the friction (:mod:`flowdivider.analysis.friction_linear`).
    x_amp : float, optional
        Spool oscillation amplitude [m] for ``friction="describing"``.
    Pc1, Pc2 : float
        Load back-pressures [Pa] (held).
    rel_step : float
        Difference step over the state scale [-], in (0, 1e-2].

    Returns
    -------
    Linearization
    """
    # options first: a bad one is reported before the equilibrium is solved
    check_friction(friction, x_amp)
    in_range("rel_step", rel_step, 0.0, 1e-2, low_open=True)
    d = design or ValveDesign.paper_optimum()
    eff = effects or m.Effects()
    op = operating_point(d, phi_frac=phi_frac, Qs=Qs, A_L1=A_L1, A_L2=A_L2, effects=eff,
                         Pc1=Pc1, Pc2=Pc2)
    return linearize_state(op.p, op.y, op.u, design=d, effects=eff, friction=friction,
                           x_amp=x_amp, rel_step=rel_step)


__all__ = [
    "LIN_STATES", "N_LIN", "Linearization", "OperatingPoint", "linearize",
    "linearize_state", "numerical_jacobian", "operating_point", "scenario_operating_point",
]
