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
The model has ``N_STATES`` states (the valve's, the load lags and, last, the
cylinders').  ``Pc1`` and ``Pc2`` are first-order lags of the loads'
commanded back-pressures, ``dPc/dt = (Pc_cmd - Pc)/tau_load``.  No valve state enters
their equations, so the Jacobian is block triangular and its eigenvalues are those of
the valve block plus ``-1/tau_load`` twice, whatever the design.  They say nothing
about the valve, so they are **dropped consistently**, held at their values in the
state (inputs); the full Jacobian is kept as ``Linearization.A_full``.

The valve block :data:`LIN_STATES` is ``x, v, Ps, Pa1, Pa2, PL1, PL2, Pb1, Pb2, z``:
the bristle deflection ``z`` of the LuGre friction is what a **stuck** spool needs
(``friction="stuck"``: the presliding spring and damper, 10 states); a **sliding**
spool's bristles sit at saturation and ``z`` is dropped (``"sliding"``,
``"describing"``: the 9 states :data:`LIN_STATES_SLIDING`), as it is whenever the
model's friction is off.  A stuck spool's Jacobian has one exact zero eigenvalue, the
neutral mode of the stick band (the slip ``x - z`` is conserved): it is set apart and
the verdict is taken on the rest (``Linearization.A_restricted``,
:func:`flowdivider.analysis.friction_linear.bristle_restriction`).  How the friction
enters in each case is :mod:`flowdivider.analysis.friction_linear`.

A state that is not an equilibrium is linearised all the same (the linear model of
the deviation from the trajectory through it, to first order);
``Linearization.rhs0``, the model's derivative there, says how far from rest it is.

Reference: Merritt, *Hydraulic Control Systems* (1967), ch. 5 (spool-valve stability).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from flowdivider import model as m
from flowdivider.analysis.friction_linear import (
    bristle_restriction,
    canonical_friction,
    check_friction,
    friction_damping,
    friction_stiffness,
    jacobian_params,
    keeps_bristle,
)
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.fluid import RATED_TEMPERATURE
from flowdivider.validate import finite, finite_array, in_range

#: model indices of the linear valve block: ``x .. Pb2`` and the bristle ``z``
_LIN_IDX = tuple(range(m.S_PB2 + 1)) + (m.S_Z,)
#: states of the linear valve model (the 12-state model without the load lags); the
#: bristle ``z`` is kept for a stuck spool (``friction="stuck"``)
LIN_STATES = tuple(m.STATE_NAMES[i] for i in _LIN_IDX)
N_LIN = len(LIN_STATES)
#: states of a sliding spool's linear model (``z`` at saturation, dropped)
LIN_STATES_SLIDING = LIN_STATES[:-1]
#: accepted oil temperatures [degC] (those of :class:`flowdivider.scenarios.Scenario`)
TEMPERATURE_RANGE = (-30.0, 120.0)


def check_temperature(temperature: float) -> float:
    """The oil temperature [degC] of a run, in :data:`TEMPERATURE_RANGE`."""
    return in_range("temperature", temperature, *TEMPERATURE_RANGE, low_open=False,
                    unit="degC")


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

    ``d(dy)/dt = A dy`` for the deviation ``dy`` of the valve states ``state_names``
    (``x`` [m], ``v`` [m/s], pressures [Pa], and for a stuck spool the bristle ``z``
    [m]); ``A`` has the unit ``[state_i]/([state_j] s)``.  ``scaled_A()`` is the same
    matrix for the states divided by :data:`flowdivider.model.STATE_SCALE`
    (dimensionless states, unit 1/s); ``scaled_dynamics()`` is the one whose
    eigenvalues give the verdict (the stuck spool's neutral mode set apart).

    Attributes
    ----------
    A : (9, 9) or (10, 10) array
        Valve block of the Jacobian, friction treated as ``friction`` says: states
        :data:`LIN_STATES_SLIDING` (``"sliding"``, ``"describing"``, or friction off)
        or :data:`LIN_STATES` (``"stuck"``, bristle included).
    A_full : (N_STATES, N_STATES) array
        The whole Jacobian, load lags (and a dropped ``z``) included.
    y0 : (N_STATES,) array
        The linearised state.
    u : (N_INPUTS,) array
        The inputs held (``flowdivider.model.INPUT_NAMES``).
    p : (N_PARAMS,) array
        The model's parameters (friction switched as simulated).
    design : ValveDesign or None
        The design, when the state came from one.
    effects : Effects
        The model effects (read from ``p``'s switches when not given).
    friction : str
        One of :data:`flowdivider.analysis.friction_linear.FRICTION_MODES` (an alias
        resolved).
    friction_damping : float
        The viscous damping of the friction in the linear model [N s/m].
    rel_step : float
        Difference step over the state scale [-].
    state_names : tuple of str
        The states of ``A``.
    scale : array
        Their typical magnitudes (``STATE_SCALE``) [state units].
    rhs0 : (N_STATES,) array or None
        The model's derivative at ``(y0, u)`` [state unit/s]: zero at an equilibrium.
    friction_stiffness : float
        The small-signal stiffness of the friction [N/m] (``sigma0`` for a stuck spool).
    A_restricted : (9, 9) array or None
        For a stuck spool at rest: ``A`` on the invariant subspace ``dz = dx``
        (states :data:`LIN_STATES_SLIDING`, ``z`` moving with ``x``), the neutral
        stick-band mode (eigenvalue 0) set apart
        (:func:`~flowdivider.analysis.friction_linear.bristle_restriction`).
    temperature : float or None
        Oil temperature of the parameters [degC], when known.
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
    state_names: tuple = LIN_STATES_SLIDING
    scale: np.ndarray | None = None
    rhs0: np.ndarray | None = None
    friction_stiffness: float = 0.0
    A_restricted: np.ndarray | None = None
    temperature: float | None = None

    def __post_init__(self) -> None:
        if self.scale is None:
            idx = [m.STATE_NAMES.index(n) for n in self.state_names]
            object.__setattr__(self, "scale", m.STATE_SCALE[idx].copy())

    @property
    def phi_frac(self) -> float:
        return float(self.u[m.U_PHI])

    @property
    def Qs(self) -> float:
        return float(self.u[m.U_QS])

    @property
    def neutral_modes(self) -> int:
        """Number of exact zero eigenvalues set apart (1: a stuck spool's stick band)."""
        return 0 if self.A_restricted is None else 1

    @property
    def dynamics_states(self) -> tuple:
        """The states of :meth:`scaled_dynamics` (``z`` folded into ``x`` if restricted)."""
        return self.state_names if self.A_restricted is None else LIN_STATES_SLIDING

    def scaled_A(self) -> np.ndarray:
        """``D^-1 A D`` with ``D = diag(STATE_SCALE)``: the same eigenvalues, entries
        of comparable size (a similarity transform)."""
        return self.A * self.scale[None, :] / self.scale[:, None]

    def scaled_dynamics(self) -> np.ndarray:
        """The state-scaled matrix the verdict is taken on: :meth:`scaled_A`, or for a
        stuck spool at rest the scaled ``A_restricted`` (its eigenvalues are ``A``'s
        without the neutral zero)."""
        if self.A_restricted is None:
            return self.scaled_A()
        sc = self.scale[: len(LIN_STATES_SLIDING)]
        return self.A_restricted * sc[None, :] / sc[:, None]


@dataclass(frozen=True)
class OperatingPoint:
    """A state of the model, the inputs it is held at and the model's parameters (SI).

    ``y`` (``N_STATES`` states, :data:`flowdivider.model.STATE_NAMES`), ``u`` (the inputs,
    :data:`flowdivider.model.INPUT_NAMES`), ``p`` (:func:`flowdivider.model.build_params`),
    the ``design`` it came from (``None`` if unknown) and the oil ``temperature``
    [degC] of ``p`` (``None`` if unknown).
    """

    p: np.ndarray
    y: np.ndarray
    u: np.ndarray
    design: ValveDesign | None = None
    temperature: float | None = None

    def linearize(self, **options) -> Linearization:
        """:func:`linearize_state` at this point (``friction``, ``x_amp``, ``rel_step``)."""
        options.setdefault("temperature", self.temperature)
        return linearize_state(self.p, self.y, self.u, design=self.design, **options)


def equilibrium(p: np.ndarray, u: np.ndarray, *, guess: np.ndarray | None = None,
                friction_offset: float = 0.0) -> np.ndarray:
    """The operating point's static equilibrium: the compiled Newton with MINPACK as its
    fallback, the solver of a fast run's initial state
    (:func:`flowdivider.simulation.fast.settled_state`)."""
    from flowdivider.simulation.fast import settled_state

    return settled_state(p, u, guess=guess, friction_offset=friction_offset)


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
    temperature: float = RATED_TEMPERATURE,
    friction_offset: float = 0.0,
) -> OperatingPoint:
    """The static equilibrium of a design at an operating point.

    :func:`flowdivider.steady.static_equilibrium` (spool at rest, all pressures
    constant) with the parameters of :func:`flowdivider.model.build_params` at the oil
    ``temperature`` (the design sized at its rated 40 degC), the inputs as
    :func:`flowdivider.steady.solve_steady` sets them.

    Parameters
    ----------
    design : ValveDesign, optional
        Default: the paper's Table 3 design.
    phi_frac : float
        Spool angle ``phi/phi0`` [-], in (0, 1).
    Qs : float, optional
        Source flow [m^3/s]; default the design's nominal flow.
    A_L1, A_L2 : float, optional
        Load orifice areas [m^2]; default (both omitted): sized so that both loads sit
        at ``PL_nom`` at this ratio, flow and temperature
        (:func:`flowdivider.deadband.loads_at_pressure`, as the standard test does); one
        given alone: the other sized for ``PL_nom`` at half the flow.
    effects : Effects, optional
        Which non-ideal effects the model includes (default all).
    Pc1, Pc2 : float
        Load back-pressures [Pa] (held).
    temperature : float
        Oil temperature [degC], in :data:`TEMPERATURE_RANGE` (default 40).
    friction_offset : float
        Friction force held by the stuck spool [N], positive toward b2 (0: the
        frictionless equilibrium; ``+-(F_s + shaft_ends F_seal)``: the edges of the
        stick band); the bristle ``z`` holds it (:func:`flowdivider.steady.held_bristle`).
    """
    from flowdivider.sizing import size_design

    d = design or ValveDesign.paper_optimum()
    eff = effects or m.Effects()
    temp = check_temperature(temperature)
    f = in_range("phi_frac", phi_frac, 0.0, 1.0, low_open=True, high_open=True)
    s = size_design(d)
    qs = float(d.Qs_nom if Qs is None else Qs)
    p = m.build_params(d, eff, sizing=s, temperature=temp)
    off = finite("friction_offset", friction_offset)
    pc1, pc2 = finite("Pc1", Pc1), finite("Pc2", Pc2)
    in_range("Qs", qs, 0.0, float("inf"), low_open=True, unit="m^3/s")
    if A_L1 is None and A_L2 is None:
        # the load orifices set as the standard test sets them: both loads at PL_nom at
        # this ratio, flow and oil temperature (one static solve at 50:50)
        from flowdivider.deadband import loads_at_pressure

        u, y = loads_at_pressure(p, qs, f, d.PL_nom, pc1, pc2, solve=equilibrium)
        if off != 0.0:
            y = equilibrium(p, u, friction_offset=off, guess=y)
    else:
        a1 = float(s.A_L if A_L1 is None else A_L1)
        a2 = float(s.A_L if A_L2 is None else A_L2)
        for name, val in (("A_L1", a1), ("A_L2", a2)):
            in_range(name, val, 0.0, float("inf"), low_open=True, unit="m^2")
        u = np.array([qs, f, a1, a2, pc1, pc2, 0.0, 0.0])
        y = equilibrium(p, u, friction_offset=off)
    return OperatingPoint(p=p, y=y, u=u, design=d, temperature=temp)



def nominal_point(design: ValveDesign, p: np.ndarray, u: np.ndarray, y: np.ndarray,
                  temperature: float = RATED_TEMPERATURE) -> OperatingPoint | None:
    """:func:`operating_point` of ``design`` at ``temperature`` (its defaults: half
    angle, nominal flow, both loads at ``PL_nom``, no back-pressure, every effect) from
    an equilibrium solved already, when that is the one it would solve, else None.

    ``(p, u, y)`` is it when ``p`` and ``u`` are, to the bit, the parameters and the
    first pass's inputs of :func:`~flowdivider.deadband.loads_at_pressure`
    (:func:`~flowdivider.deadband.load_inputs`), ``y`` passes its test
    (:func:`~flowdivider.deadband.loads_at`: no second pass) and ``y`` came from the
    compiled Newton from the ideal-model guess (:func:`~flowdivider.simulation.fast.
    settled_state`'s first try; the caller vouches for that): a standard test's initial
    point in a batch (:attr:`~flowdivider.simulation.BatchResult.initial`).  The
    check costs a parameter build (~15 us), the solve it saves ~40 us.
    """
    from flowdivider.deadband import load_inputs, loads_at
    from flowdivider.sizing import size_design
    from flowdivider.steady import desired_flows

    temp = check_temperature(temperature)
    p_nom = m.build_params(design, m.Effects(), sizing=size_design(design), temperature=temp)
    if not np.array_equal(p_nom, p):
        return None
    qs, PL = float(design.Qs_nom), float(design.PL_nom)
    flows = desired_flows(qs, 0.5, float(p_nom[m.P_AO1] / p_nom[m.P_AO2]))
    u_nom = load_inputs(p_nom, qs, 0.5, flows, PL, 0.0, 0.0)
    if not (np.array_equal(u_nom, u) and loads_at(y, PL)):
        return None
    return OperatingPoint(p=p_nom, y=np.array(y, dtype=float), u=u_nom, design=design,
                          temperature=temp)


def scenario_operating_point(prepared, t: float = 0.0, friction_offset: float = 0.0
                             ) -> OperatingPoint:
    """The static equilibrium of a prepared scenario at its inputs at time ``t``.

    The inputs are the scenario's signals just after ``t`` (``t = 0``: the initial
    point; ``t = step_time``: the point the step leads to), the parameters those of
    the scenario's hardware (rig volumes, fixed orifices, load lags, oil temperature).
    Solved by :func:`flowdivider.steady.static_equilibrium` with the held friction
    force ``friction_offset`` [N] (default none).

    Parameters
    ----------
    prepared : Prepared
        ``Scenario.prepare(design)``.
    t : float
        Time [s] at which the inputs are read, >= 0.
    friction_offset : float
        As for :func:`operating_point`.
    """
    from flowdivider.steady import static_equilibrium

    t = in_range("t", t, 0.0, float("inf"), unit="s")
    u = np.array([sg.right(t) for sg in prepared.signals], dtype=float)
    y = static_equilibrium(prepared.p, u,
                           friction_offset=finite("friction_offset", friction_offset))
    temp = getattr(prepared.scenario, "temperature", None)
    return OperatingPoint(p=np.array(prepared.p, dtype=float), y=y, u=u,
                          design=prepared.design, temperature=temp)


def _effects_of(p: np.ndarray) -> m.Effects:
    """The :class:`~flowdivider.model.Effects` that ``p``'s switches encode (entrance
    losses: on when ``p`` has a groove entrance loss)."""
    return m.Effects(flow_forces=bool(p[m.P_ON_FLOW]), friction=bool(p[m.P_ON_FRIC]),
                     leakage=bool(p[m.P_ON_LEAK]), damping=bool(p[m.P_ON_DAMP]),
                     stops=bool(p[m.P_ON_STOPS]), entrance_losses=bool(p[m.P_KG] > 0))


def _state_arrays(p, y, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``p``, a 12-state ``y`` and ``u``.  A ``y`` of the 10 valve states
    :data:`LIN_STATES` gets ``Pc = Pc_cmd``; of the 9 :data:`LIN_STATES_SLIDING` also
    ``z = 0`` (no friction force held)."""
    p = finite_array("p", p)
    y = finite_array("y", y)
    u = finite_array("u", u)
    if p.shape != (m.N_PARAMS,):
        raise ParameterError(f"p must hold the {m.N_PARAMS} model parameters "
                             f"(flowdivider.model.build_params), got shape {p.shape}")
    if u.shape != (m.N_INPUTS,):
        raise ParameterError(f"u must hold the {m.N_INPUTS} inputs "
                             f"{', '.join(m.INPUT_NAMES)}, got shape {u.shape}")
    if y.shape in ((N_LIN,), (N_LIN - 1,)):
        full = np.zeros(m.N_STATES)
        full[list(_LIN_IDX[: y.size])] = y
        full[[m.S_PC1, m.S_PC2]] = u[[m.U_PC1, m.U_PC2]]
        y = full
    if y.shape != (m.N_STATES,):
        raise ParameterError(f"y must hold the {m.N_STATES} states "
                             f"{', '.join(m.STATE_NAMES)} (or the {N_LIN} valve states "
                             f"{', '.join(LIN_STATES)}, or the first {N_LIN - 1} of them), "
                             f"got shape {y.shape}")
    return p, y, u



def valve_jacobian(p: np.ndarray, y0: np.ndarray, u: np.ndarray, mode: str,
                   x_amp: float | None, rel_step: float
                   ) -> tuple[np.ndarray, np.ndarray, float, list[int], bool]:
    """The arithmetic of :func:`linearize_state` on checked arguments (``mode`` a
    canonical friction mode, ``y0`` all ``N_STATES`` states): ``(A, A_full, B, idx,
    bristle)``,
    the valve block ``A`` over the states ``idx`` (the bristle ``z`` kept iff
    ``bristle``), the whole Jacobian ``A_full`` [state unit/(state unit s)] and the
    friction's viscous damping ``B`` [N s/m], already added to both.

    The compiled ``model_eval`` (the same equations; equal to the Python one to
    round-off, tests/test_fast_core.py), differenced in one compiled call:
    :func:`numerical_jacobian`'s arithmetic on it, to the bit (tests/test_stability.py),
    ~10 us instead of ~1 ms.
    """
    from flowdivider.simulation.fast import jacobian_compiled

    A_full = jacobian_compiled(y0, jacobian_params(p, mode), u, rel_step * m.STATE_SCALE)
    bristle = keeps_bristle(p, mode)
    idx = list(_LIN_IDX if bristle else _LIN_IDX[:-1])
    # the sliding block is the leading one (states 0..S_PB2): a slice, not a gather
    A = A_full[np.ix_(idx, idx)] if bristle else A_full[: len(idx), : len(idx)].copy()
    B = friction_damping(A, p, float(y0[m.S_V]), mode, x_amp)
    if not bristle and B != 0.0:
        A[m.S_V, m.S_V] -= B / p[m.P_MASS]
        A_full[m.S_V, m.S_V] -= B / p[m.P_MASS]
    return A, A_full, float(B), idx, bristle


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
    temperature: float | None = None,
) -> Linearization:
    r"""Linearise the dynamic model at a given state and inputs.

    The Jacobian of :func:`flowdivider.model.rhs` at ``(y, u)`` is taken by central
    differences with the step of state ``j`` ``h_j = rel_step * STATE_SCALE[j]``
    (1 nm, 10 nm/s, 1 Pa, 1 pm of bristle by default: far inside the orifice law's
    1 kPa transition and the end stops' smoothing, far above rounding).  The friction
    is treated as ``friction`` says (:mod:`flowdivider.analysis.friction_linear`:
    ``"sliding"`` and ``"describing"`` drop ``z`` and add their damping to the
    ``(v, v)`` entry; ``"stuck"`` keeps the model's own LuGre terms and ``z``, and at
    rest sets the neutral stick-band mode apart); the load lags ``Pc1, Pc2`` are
    dropped (module docstring).

    Parameters
    ----------
    p : (N_PARAMS,) array
        Model parameters, :func:`flowdivider.model.build_params` (or ``Prepared.p``).
    y : (N_STATES,), (10,) or (9,) array
        The state (SI); 10 values are the valve states :data:`LIN_STATES`, 9 the first
        nine of them (``z = 0``), with ``Pc1, Pc2`` at ``u``'s commanded values.
    u : (N_INPUTS,) array
        Inputs ``Qs`` [m^3/s], ``phi_frac`` [-], ``A_L1, A_L2`` [m^2], ``Pc1_cmd,
        Pc2_cmd`` [Pa].
    design : ValveDesign, optional
        Recorded in the result (the state's design, if known).
    effects : Effects, optional
        Recorded in the result; default read from ``p``'s switches.
    friction : {"sliding", "describing", "stuck"} (``"regularised"``: alias of ``"stuck"``)
        Treatment of the friction.
    x_amp : float, optional
        Spool oscillation amplitude [m] for ``friction="describing"``.
    rel_step : float
        Difference step over the state scale [-], in (0, 1e-2].
    temperature : float, optional
        Oil temperature [degC] ``p`` was built for (a record only).

    Returns
    -------
    Linearization
    """
    xa = check_friction(friction, x_amp)
    mode = canonical_friction(friction)
    rs = in_range("rel_step", rel_step, 0.0, 1e-2, low_open=True)
    p, y0, u = _state_arrays(p, y, u)
    from flowdivider.simulation.fast import rhs_compiled

    A, A_full, B, idx, bristle = valve_jacobian(p, y0, u, mode, xa, rs)
    A_r = (bristle_restriction(A, idx.index(m.S_X), idx.index(m.S_Z), m.STATE_SCALE[idx])
           if bristle else None)
    return Linearization(
        A=A, A_full=A_full, y0=y0, u=u, p=p, design=design,
        effects=effects or _effects_of(p), friction=mode, friction_damping=float(B),
        rel_step=rs, state_names=tuple(m.STATE_NAMES[i] for i in idx),
        rhs0=rhs_compiled(y0, p, u), friction_stiffness=friction_stiffness(p, mode),
        A_restricted=A_r, temperature=None if temperature is None else float(temperature))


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
    temperature: float = RATED_TEMPERATURE,
    friction_offset: float = 0.0,
) -> Linearization:
    r"""Linearise the dynamic model at its static equilibrium.

    :func:`operating_point` (spool at rest, all pressures constant, the friction force
    ``friction_offset`` held, none by default), then :func:`linearize_state` there.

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
    friction : {"sliding", "describing", "stuck"} (``"regularised"``: alias of ``"stuck"``)
        Treatment of the friction (:mod:`flowdivider.analysis.friction_linear`).
    x_amp : float, optional
        Spool oscillation amplitude [m] for ``friction="describing"``.
    Pc1, Pc2 : float
        Load back-pressures [Pa] (held).
    rel_step : float
        Difference step over the state scale [-], in (0, 1e-2].
    temperature : float
        Oil temperature [degC] (default 40; the design is sized at 40 degC whatever
        the run's temperature).
    friction_offset : float
        Friction force held by the stuck spool [N] (:func:`operating_point`).

    Returns
    -------
    Linearization
    """
    # options first: a bad one is reported before the equilibrium is solved
    check_friction(friction, x_amp)
    in_range("rel_step", rel_step, 0.0, 1e-2, low_open=True)
    temp = check_temperature(temperature)
    d = design or ValveDesign.paper_optimum()
    eff = effects or m.Effects()
    op = operating_point(d, phi_frac=phi_frac, Qs=Qs, A_L1=A_L1, A_L2=A_L2, effects=eff,
                         Pc1=Pc1, Pc2=Pc2, temperature=temp, friction_offset=friction_offset)
    return linearize_state(op.p, op.y, op.u, design=d, effects=eff, friction=friction,
                           x_amp=x_amp, rel_step=rel_step, temperature=temp)


__all__ = [
    "LIN_STATES", "LIN_STATES_SLIDING", "N_LIN", "TEMPERATURE_RANGE", "Linearization",
    "OperatingPoint", "check_temperature", "linearize", "linearize_state",
    "nominal_point", "numerical_jacobian", "operating_point", "scenario_operating_point",
    "valve_jacobian",
]
