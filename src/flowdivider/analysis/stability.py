r"""Small-signal stability of the flow divider: poles, damping, Routh-Hurwitz.

The paper (Sec. 4) names stability a *demand* on the valve and suggests "linearizing
the model equations and applying the Routh-Hurwitz criterion (Phillips and Harbor,
2000)", repeated over the operating points.  The work is split as python-control
splits it - operating point, linear system, damping:

* :mod:`flowdivider.analysis.linearization` - :func:`linearize` (the Jacobian at the
  static equilibrium of a design) and :func:`linearize_state` (at a given state and
  inputs: a rig point, a state with overrides, a simulated state);
* :mod:`flowdivider.analysis.friction_linear` - how friction enters the linear model
  (``"sliding"``: conservative, the bristle ``z`` dropped; ``"describing"``;
  ``"stuck"``: the literal Jacobian at rest with ``z``, the neutral stick-band mode set
  apart; ``"regularised"`` an alias of it: :data:`FRICTION_MODES`);
* :mod:`flowdivider.analysis.routh` - the exact characteristic polynomial and the
  Routh array (:func:`characteristic_polynomial`, :func:`routh_hurwitz`);
* this module - :func:`damp` (poles, natural frequencies, damping ratios, time
  constants) and :func:`stability` (both verdicts and whether they agree);
* :mod:`flowdivider.analysis.stability_map` - :func:`stability_map` over a grid of
  ``phi_frac``, ``Q_s`` and load pressure;
* :mod:`flowdivider.analysis.oscillation` - :func:`detect_oscillation`, sustained
  oscillation in a simulated (or measured) response, the time-domain counterpart of
  an unstable eigenvalue pair.

Every name of those modules that this module held before the split is importable
from here as well.

References: Merritt, *Hydraulic Control Systems* (1967), ch. 5 (spool-valve
stability); Phillips & Harbor, *Feedback Control Systems* (2000), sec. 7.3 (Routh).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flowdivider import model as m
from flowdivider.analysis.friction_linear import FRICTION_CHOICES, FRICTION_MODES
from flowdivider.analysis.linearization import (
    LIN_STATES,
    LIN_STATES_SLIDING,
    N_LIN,
    Linearization,
    OperatingPoint,
    linearize,
    linearize_state,
    numerical_jacobian,
    operating_point,
    scenario_operating_point,
)
from flowdivider.analysis.oscillation import (
    OscillationResult,
    detect_oscillation,
    zero_crossings,
)
from flowdivider.analysis.routh import (
    CharPoly,
    RouthResult,
    characteristic_polynomial,
    routh_hurwitz,
)
from flowdivider.analysis.stability_map import (
    StabilityMap,
    load_orifice_areas,
    stability_map,
)
from flowdivider.design import ValveDesign
from flowdivider.errors import FlowDividerError, ParameterError, SolverError
from flowdivider.files import jsonable
from flowdivider.validate import in_range


@dataclass(frozen=True)
class Damping:
    """Poles of a linear system and their damping (python-control's ``damp``), SI.

    Sorted slowest first (by ``|Re lambda|``, then by ``Im lambda`` descending).
    Per pole ``lambda = -zeta w_n + i w_n sqrt(1 - zeta^2)``: ``natural_frequencies``
    ``w_n = |lambda|`` [rad/s], ``damping_ratios`` ``zeta = -Re lambda / |lambda|`` [-]
    (1 for a pole at the origin), ``time_constants`` ``1/|Re lambda|`` [s] (``inf``
    for a zero real part).
    """

    poles: np.ndarray
    natural_frequencies: np.ndarray
    damping_ratios: np.ndarray
    time_constants: np.ndarray

    @property
    def slowest_time_constant(self) -> float:
        """Largest time constant [s]."""
        return float(np.max(self.time_constants))

    @property
    def fastest_time_constant(self) -> float:
        """Smallest time constant [s]."""
        return float(np.min(self.time_constants))

    @property
    def spectral_abscissa(self) -> float:
        """Largest real part of a pole [1/s]: the system is stable iff it is < 0."""
        return float(np.max(self.poles.real))

    @property
    def min_damping_ratio(self) -> float:
        """Least damping ratio of the oscillatory poles (of all poles if none) [-]."""
        osc = self.poles.imag != 0
        return float(np.min(self.damping_ratios[osc] if np.any(osc) else self.damping_ratios))


def damp(system: Linearization | np.ndarray) -> Damping:
    r"""Poles, natural frequencies, damping ratios and time constants.

    .. math::  \omega_n = |\lambda|, \quad \zeta = -\frac{\Re\lambda}{|\lambda|},
               \quad \tau = \frac{1}{|\Re\lambda|}

    (python-control's ``damp``; Ogata, *Modern Control Engineering*, sec. 5-3).

    Parameters
    ----------
    system : Linearization, (n, n) array or (n,) array
        A linearisation (its state-scaled ``A``: the same poles, better conditioned),
        a system matrix [1/s], or the poles themselves [1/s].

    Returns
    -------
    Damping
    """
    if isinstance(system, Linearization):
        ev = np.linalg.eigvals(system.scaled_dynamics())
    else:
        a = np.asarray(system)
        if a.ndim == 2 and a.shape[0] == a.shape[1]:
            ev = np.linalg.eigvals(a.astype(float))
        elif a.ndim == 1:
            ev = a.astype(complex)
        else:
            raise ParameterError(f"system must be a Linearization, a square matrix or a "
                                 f"1-D array of poles, got an array of shape {a.shape}")
    ev = np.asarray(ev, dtype=complex)
    ev = ev[np.lexsort((-ev.imag, np.abs(ev.real)))]
    wn = np.abs(ev)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(wn > 0, -ev.real / np.where(wn > 0, wn, 1.0), 1.0)
        tau = np.where(ev.real != 0, 1.0 / np.abs(np.where(ev.real != 0, ev.real, 1.0)),
                       np.inf)
    return Damping(poles=ev, natural_frequencies=wn, damping_ratios=zeta, time_constants=tau)


def eigen_summary(ev: np.ndarray) -> dict[str, np.ndarray | float]:
    """Damping ratios, natural frequencies and time constants of eigenvalues [1/s]
    (:func:`damp` of the eigenvalues, as a dictionary)."""
    dm = damp(np.asarray(ev, dtype=complex))
    return {
        "eigenvalues": dm.poles, "damping_ratios": dm.damping_ratios,
        "natural_frequencies": dm.natural_frequencies, "time_constants": dm.time_constants,
        "slowest": dm.slowest_time_constant, "fastest": dm.fastest_time_constant,
        "abscissa": dm.spectral_abscissa, "min_zeta": dm.min_damping_ratio,
    }


@dataclass(frozen=True)
class StabilityResult:
    """Small-signal stability of a design at one operating point (SI).

    Per eigenvalue ``lambda`` (sorted slowest first, by ``|Re lambda|``):
    ``damping_ratios = -Re/|lambda|`` [-], ``natural_frequencies = |lambda|`` [rad/s],
    ``time_constants = 1/|Re lambda|`` [s] (``inf`` for a zero real part).
    ``stable``: every ``Re lambda < -tol`` [1/s]; ``routh_hurwitz_stable``: the Routh
    array of the characteristic polynomial has no sign change and no special case;
    ``agree``: the two verdicts coincide.  For a stuck spool
    (``friction="stuck"``) the neutral mode of the stick band (one exact zero
    eigenvalue: the spool stays wherever it is held) is set apart
    (``linearization.neutral_modes``) and both verdicts are on the other modes.
    """

    eigenvalues: np.ndarray
    damping_ratios: np.ndarray
    natural_frequencies: np.ndarray
    time_constants: np.ndarray
    slowest_time_constant: float
    fastest_time_constant: float
    spectral_abscissa: float
    min_damping_ratio: float
    stable: bool
    tol: float
    char_poly: CharPoly
    routh: RouthResult
    routh_hurwitz_stable: bool
    agree: bool
    linearization: Linearization

    def to_dict(self) -> dict:
        """JSON-ready summary with the interface keys ``stable``, ``eigenvalues``
        (``[re, im]`` pairs, 1/s) and ``routh_hurwitz_stable``; infinite time
        constants are ``None``."""
        lin = self.linearization
        return jsonable({
            "stable": bool(self.stable),
            "eigenvalues": [[z.real, z.imag] for z in self.eigenvalues],
            "routh_hurwitz_stable": bool(self.routh_hurwitz_stable),
            "agree": bool(self.agree),
            "damping_ratios": self.damping_ratios,
            "natural_frequencies": self.natural_frequencies,
            "time_constants": self.time_constants,
            "slowest_time_constant": self.slowest_time_constant,
            "fastest_time_constant": self.fastest_time_constant,
            "spectral_abscissa": self.spectral_abscissa,
            "min_damping_ratio": self.min_damping_ratio,
            "tol": self.tol,
            "characteristic_polynomial": self.char_poly.coeffs,
            "routh_first_column": self.routh.first_column,
            "routh_sign_changes": int(self.routh.sign_changes),
            "routh_marginal": bool(self.routh.marginal),
            "friction": lin.friction,
            "friction_damping": lin.friction_damping,
            "friction_stiffness": lin.friction_stiffness,
            "neutral_modes": lin.neutral_modes,
            "temperature": lin.temperature,
            "states": lin.state_names,
            "phi_frac": lin.phi_frac,
            "Qs": lin.Qs,
            "A_L1": lin.u[m.U_AL1],
            "A_L2": lin.u[m.U_AL2],
            "equilibrium": dict(zip(m.STATE_NAMES, lin.y0, strict=True)),
        })


@dataclass(frozen=True)
class ModalStability:
    """The eigenvalue verdict alone (:func:`modal_stability`): ``stable`` when every
    ``Re lambda < -tol`` [1/s]; ``damping`` the modes (:class:`Damping`)."""

    damping: Damping
    stable: bool
    tol: float
    linearization: Linearization

    @property
    def eigenvalues(self) -> np.ndarray:
        return self.damping.poles

    @property
    def damping_ratios(self) -> np.ndarray:
        return self.damping.damping_ratios


def modal_stability(design: ValveDesign | Linearization | None = None, *,
                    tol: float | None = None, **linearize_kwargs) -> ModalStability:
    """The eigenvalues of :func:`stability` and their verdict, without the Routh array.

    The optimiser's stability objective needs only these: the exact (rational)
    Routh-Hurwitz array of :func:`stability` costs about 2 ms, ten times the
    linearisation.  Same arguments as :func:`stability`.
    """
    if isinstance(design, Linearization):
        if linearize_kwargs:
            raise ParameterError("give either a Linearization or linearize() options, "
                                 f"not both (got {', '.join(linearize_kwargs)})")
        lin = design
    else:
        lin = linearize(design, **linearize_kwargs)
    ev = np.linalg.eigvals(lin.scaled_dynamics())
    if not np.all(np.isfinite(ev)):
        raise SolverError("the eigenvalues of the linearised model are not finite")
    dm = damp(ev)
    rho = float(np.max(np.abs(ev)))
    t = 1e-9 * rho if tol is None else in_range("tol", tol, 0.0, math.inf)
    return ModalStability(damping=dm, stable=bool(dm.spectral_abscissa < -t), tol=float(t),
                          linearization=lin)



@dataclass(frozen=True)
class ModalVerdict:
    """The optimiser's stability objective at one operating point (:func:`modal_verdicts`):
    what :func:`modal_stability` of its sliding linearisation says, without the
    :class:`Linearization` and :class:`Damping` records.

    ``least_damping_ratio``: least ``-Re lambda/|lambda|`` over *all* poles [-] (the
    objective's; :attr:`Damping.min_damping_ratio` takes the oscillatory poles only, and
    the two differ when a real pole is the least damped, e.g. an unstable one, -1);
    ``spectral_abscissa``: largest ``Re lambda`` [1/s]; ``stable``: every
    ``Re lambda < -tol``, ``tol = 1e-9 max |lambda|`` [1/s].  ``message`` is empty, or
    says why the point has no verdict (then the numbers are NaN and ``stable`` False).
    """

    least_damping_ratio: float
    spectral_abscissa: float
    stable: bool
    tol: float
    message: str = ""

    @property
    def ok(self) -> bool:
        return not self.message


def modal_verdicts(points: Sequence[OperatingPoint], rel_step: float = 1e-6
                   ) -> list[ModalVerdict]:
    """:func:`modal_stability` of many operating points' sliding linearisations
    (:func:`~flowdivider.analysis.linearization.linearize_state`, ``friction="sliding"``)
    at once: the same Jacobian (:func:`~flowdivider.analysis.linearization.
    valve_jacobian`), the same state scaling, the eigenvalues of all the scaled matrices
    in one LAPACK call (``numpy.linalg.eigvals`` of the stack: ``dgeev`` on each matrix,
    as for one) and the same verdict, to the bit (tests/test_stability.py), at about a
    third of the cost.  The optimiser's stability objective
    (:func:`flowdivider.studies.objectives.evaluate_designs`).

    A point whose Jacobian or eigenvalues are not finite gets a verdict with a
    ``message``; the others are unaffected.  The points' ``y`` hold all
    :data:`~flowdivider.model.N_STATES` states (as :func:`operating_point` gives them;
    :func:`~flowdivider.analysis.linearization.linearize_state` also takes the valve
    states alone).
    """
    from flowdivider.analysis.linearization import valve_jacobian

    rs = in_range("rel_step", rel_step, 0.0, 1e-2, low_open=True)
    out: list[ModalVerdict | None] = [None] * len(points)
    mats, where = [], []
    for k, op in enumerate(points):
        try:
            A, _, _, idx, bristle = valve_jacobian(op.p, op.y, op.u, "sliding", None, rs)
        except (FlowDividerError, ValueError, ArithmeticError) as exc:
            out[k] = _no_verdict(f"{type(exc).__name__}: {exc}")
            continue
        sc = m.STATE_SCALE[idx]  # Linearization.scaled_A (no stuck restriction: sliding)
        mats.append(A * sc[None, :] / sc[:, None])
        where.append(k)
    if mats:
        S = np.array(mats)
        failed: set[int] = set()
        try:
            E = np.linalg.eigvals(S)
        except np.linalg.LinAlgError:  # find the matrix at fault: the others go on
            E = np.zeros(S.shape[:2], dtype=complex)
            for r, a in enumerate(S):
                try:
                    E[r] = np.linalg.eigvals(a)
                except np.linalg.LinAlgError:
                    failed.add(r)
        for r, (k, v) in enumerate(zip(where, _verdict_rows(E), strict=True)):
            out[k] = _no_verdict("LinAlgError: the eigenvalues did not converge") if (
                r in failed) else v
    return out  # type: ignore[return-value]


def _verdict_rows(E: np.ndarray) -> list[ModalVerdict]:
    """:func:`modal_stability`'s verdict on each row of poles ``E`` [1/s]: :func:`damp`'s
    damping ratios (elementwise, the same arithmetic), its tolerance."""
    wn = np.abs(E)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(wn > 0, -E.real / np.where(wn > 0, wn, 1.0), 1.0)
    finite = np.isfinite(E).all(axis=1)
    zmin, absc, rho = zeta.min(axis=1), E.real.max(axis=1), wn.max(axis=1)
    out = []
    for r in range(E.shape[0]):
        if not finite[r]:
            out.append(_no_verdict("SolverError: the eigenvalues of the linearised model "
                                   "are not finite"))
            continue
        t = 1e-9 * float(rho[r])
        a = float(absc[r])
        out.append(ModalVerdict(least_damping_ratio=float(zmin[r]), spectral_abscissa=a,
                                stable=a < -t, tol=t))
    return out


def _no_verdict(message: str) -> ModalVerdict:
    return ModalVerdict(math.nan, math.nan, False, math.nan, message)


def stability(
    design: ValveDesign | Linearization | None = None,
    *,
    tol: float | None = None,
    **linearize_kwargs,
) -> StabilityResult:
    r"""Small-signal stability of a design at an operating point, or of a linearisation.

    Eigenvalues of the linearisation ``A`` (:func:`linearize`, computed on the
    state-scaled matrix; :func:`damp`), and the Routh-Hurwitz criterion on its
    characteristic polynomial (:func:`characteristic_polynomial`,
    :func:`routh_hurwitz`) - the paper's suggested test (Sec. 4).  For a mode
    ``lambda = -zeta w_n + i w_n sqrt(1-zeta^2)``: damping ratio ``zeta``, natural
    frequency ``w_n`` [rad/s], time constant ``1/(zeta w_n)`` [s].

    Parameters
    ----------
    design : ValveDesign or Linearization, optional
        A design (then ``linearize_kwargs`` go to :func:`linearize`) or a ready
        linearisation (e.g. :func:`linearize_state` of a given state).  Default: the
        Table 3 design at its nominal point.
    tol : float, optional
        Stability margin [1/s]: ``stable`` needs every ``Re lambda < -tol``.  Default
        ``1e-9 * max |lambda|``, above the error of the difference Jacobian.
    **linearize_kwargs
        ``phi_frac``, ``Qs``, ``A_L1``, ``A_L2``, ``effects``, ``friction``,
        ``x_amp``, ``temperature`` [degC], ``friction_offset`` [N], ... (see
        :func:`linearize`).

    Returns
    -------
    StabilityResult
    """
    md = modal_stability(design, tol=tol, **linearize_kwargs)
    lin, dm, t, stable = md.linearization, md.damping, md.tol, md.stable
    cp = characteristic_polynomial(lin.scaled_dynamics())
    rh = routh_hurwitz(cp.exact)
    return StabilityResult(
        eigenvalues=dm.poles, damping_ratios=dm.damping_ratios,
        natural_frequencies=dm.natural_frequencies, time_constants=dm.time_constants,
        slowest_time_constant=dm.slowest_time_constant,
        fastest_time_constant=dm.fastest_time_constant,
        spectral_abscissa=dm.spectral_abscissa, min_damping_ratio=dm.min_damping_ratio,
        stable=stable, tol=float(t), char_poly=cp, routh=rh,
        routh_hurwitz_stable=rh.stable, agree=stable == rh.stable, linearization=lin,
    )


__all__ = [
    "FRICTION_CHOICES", "FRICTION_MODES", "LIN_STATES", "LIN_STATES_SLIDING", "N_LIN",
    "CharPoly", "Damping", "Linearization", "ModalStability", "ModalVerdict",
    "modal_stability", "modal_verdicts",
    "OperatingPoint", "OscillationResult", "RouthResult", "StabilityMap",
    "StabilityResult", "characteristic_polynomial", "damp", "detect_oscillation",
    "eigen_summary", "linearize", "linearize_state", "load_orifice_areas",
    "numerical_jacobian", "operating_point", "routh_hurwitz", "scenario_operating_point",
    "stability", "stability_map", "zero_crossings",
]
