r"""How the spool friction is treated when the valve model is linearised.

The model's friction is LuGre (Canudas de Wit, Olsson, Astrom & Lischinsky 1995;
:func:`flowdivider.physics.lugre_bristle_rate`, :func:`~flowdivider.physics.lugre_force`)
with the bristle deflection ``z`` [m] as the model's 12th state:

.. math::
    \dot z = v - \sigma_0 \frac{|v|_\epsilon}{g(v)} z, \qquad
    F_f = \sigma_0 z + \sigma_1 \dot z, \qquad
    g(v) = F_c' + (F_s' - F_c')\, e^{-(v/v_s)^2}

with ``F_c' = F_c + n F_seal`` and ``F_s' = F_s + n F_seal`` the lands' Coulomb and
breakaway levels plus the ``n = shaft_ends`` seal glands [N], ``sigma0`` [N/m] the
presliding stiffness, ``sigma1`` [N s/m] the bristle damping; the oil film's shear
``B_visc v`` is the model's separate viscous term.  Such a friction has two regimes,
and a small-signal model is a statement about one of them.
:func:`flowdivider.analysis.linearization.linearize` and
:func:`~flowdivider.analysis.linearization.linearize_state` take ``friction=``, one of
:data:`FRICTION_MODES`:

``"sliding"`` (default)
    The spool **slides** through the operating point: the bristles sit at their
    saturation ``z = g(v)/sigma0`` (``dz/dt = 0`` in steady sliding), so ``z`` carries
    no dynamics of its own and is **dropped** (9 states, ``x .. Pb2``); the friction
    force is the Stribeck level ``g(v) sign(v)``, whose slope
    ``dg/d|v| = -2 |v| (F_s - F_c) e^{-(v/v_s)^2} / v_s^2`` (:func:`sliding_friction_slope`)
    enters as a viscous damping [N s/m] (negative on the falling Stribeck branch, 0 for
    ``F_s = F_c`` and at ``v = 0``) and adds **no stiffness**.  At an equilibrium
    (``v = 0``) this is the frictionless Jacobian.  Coulomb friction can only dissipate
    energy, so this is the conservative verdict a hydraulic engineer wants: a valve
    stable without friction is stable with it; a valve unstable without it may be held
    by stiction for small disturbances but will hunt (stick-slip limit cycle) after
    larger ones.
``"describing"``
    As ``"sliding"``, plus the Coulomb level ``F_c'`` as its describing-function
    equivalent viscous damping (Gelb & Vander Velde 1968): for ``x = X sin(w t)``,
    ``B_eq = 4 F_c' / (pi w X)`` [N s/m], with ``X = x_amp`` given and ``w`` the
    frequency of the least-damped oscillatory mode (fixed-point iteration,
    :func:`describing_damping`).  It tells whether friction damps oscillations of
    that amplitude.  (Stribeck and presliding are neglected: ``X`` must be well above
    the presliding range ``F_s'/sigma0``, 2 um by default.)
``"stuck"`` (``"regularised"`` is accepted as an alias: the old name of "the model's own
Jacobian"; the tanh law it meant is gone from the model)
    The spool is **stuck**: the literal Jacobian of the model at rest, bristle
    included (10 states, ``x .. Pb2, z``).  At ``v = 0`` the LuGre model is the
    presliding spring ``sigma0`` and damper ``sigma1`` in parallel with the film shear
    ``B_visc``: ``d(dz/dt)/dv = 1`` and ``d(dz/dt)/dz = -sigma0 |v|_eps / g = 0``
    (``|v|_eps`` has zero slope at rest), so ``F_f = sigma0 z + sigma1 v`` to first
    order.  The spool then has the presliding mode of its mass on ``sigma0`` plus the
    end chambers' hydraulic spring, ``w ~ sqrt((sigma0 + k_h)/m)``.  Because
    ``dx/dt = dz/dt = v``, the slip ``x - z`` is conserved: the Jacobian has one exact
    zero eigenvalue, the **neutral mode** of the stick band (a stuck spool nudged below
    breakaway stays where it is put, anywhere in the dead band).  It is not an
    instability; :func:`bristle_restriction` sets it apart (the dynamics on the invariant
    subspace ``dz = dx``, where the spool and its bristles move together: the other
    eigenvalues exactly), and the stability verdict is taken on that restriction.  At a
    given state that is not at rest (``v != 0``) the literal Jacobian is kept as it is
    (the bristle then relaxes at ``sigma0 |v|/g``).  Linearised at the edge of the stick
    band (``z = +-F_s'/sigma0``) the model holds one way and breaks away the other: the
    linear model is the stuck side's.

When the model's friction is switched off (``Effects(friction=False)``) every treatment
is the frictionless Jacobian without ``z``.

References: Canudas de Wit, Olsson, Astrom & Lischinsky, "A new model for control of
systems with friction", *IEEE Trans. Autom. Control* 40 (1995) 419 (LuGre; its
linearisation at rest, sec. III.A: the presliding spring-damper); Gelb & Vander Velde,
*Multiple-Input Describing Functions and Nonlinear System Design* (1968), ch. 2 (the
relay; Coulomb friction); Armstrong-Helouvry, Dupont & Canudas de Wit, *Automatica* 30
(1994) 1083 (Stribeck curve).
"""

from __future__ import annotations

import math

import numpy as np

from flowdivider import model as m
from flowdivider.errors import ParameterError
from flowdivider.validate import positive

#: the friction treatments the linearisation accepts (module docstring)
FRICTION_MODES = ("sliding", "describing", "stuck")
#: other accepted names -> treatment ("regularised": the model's own Jacobian, as before)
FRICTION_ALIASES = {"regularised": "stuck"}
#: every name ``friction=`` (and ``flowdivider stability --friction``) accepts
FRICTION_CHOICES = FRICTION_MODES + tuple(FRICTION_ALIASES)
#: iterations and relative tolerance of the describing-function fixed point
DESCRIBING_MAX_ITER = 50
DESCRIBING_RTOL = 1e-9


def canonical_friction(friction: str) -> str:
    """The treatment a name stands for (an alias resolved); unknown names refused."""
    if friction not in FRICTION_CHOICES:
        raise ParameterError(
            f"friction = {friction!r} is not accepted; use one of "
            f"{', '.join(FRICTION_MODES)} ('regularised' is an alias of 'stuck')")
    return FRICTION_ALIASES.get(friction, friction)


def check_friction(friction: str, x_amp: float | None) -> float | None:
    """Validate a friction treatment; returns ``x_amp`` [m] for ``"describing"``."""
    if canonical_friction(friction) == "describing":
        if x_amp is None:
            raise ParameterError("friction = 'describing' needs x_amp, the oscillation "
                                 "amplitude [m], in (0, inf)")
        return positive("x_amp", x_amp, "m")
    return None


def keeps_bristle(p: np.ndarray, friction: str) -> bool:
    """True when the linear model keeps the bristle state ``z``: ``"stuck"`` with the
    model's friction on (otherwise ``z`` is decoupled and dropped)."""
    return canonical_friction(friction) == "stuck" and bool(p[m.P_ON_FRIC])


def jacobian_params(p: np.ndarray, friction: str) -> np.ndarray:
    """The parameter vector whose Jacobian is taken: a copy of ``p`` with the friction
    switched off, except for ``"stuck"`` (the model's own LuGre friction)."""
    p_lin = np.array(p, dtype=float)
    if canonical_friction(friction) != "stuck":
        p_lin[m.P_ON_FRIC] = 0.0
    return p_lin


def friction_levels(p: np.ndarray) -> tuple[float, float]:
    """``(F_c', F_s')`` [N]: the lands' Coulomb and breakaway levels plus the seal glands
    (``F_c + n F_seal``, ``F_s + n F_seal``), the LuGre model's ``g`` at speed and at rest."""
    fseal = float(p[m.P_FSEAL])
    return float(p[m.P_FC]) + fseal, float(p[m.P_FS]) + fseal


def sliding_friction_slope(v: float, F_c: float, F_s: float, v_s: float) -> float:
    r"""Slope ``d(g(v) sign v)/dv`` [N s/m] of the steady-sliding friction force.

    .. math::  \frac{d}{dv}\left[g(v)\,\mathrm{sign}\,v\right]
               = -\frac{2 |v|}{v_s^2} (F_s - F_c)\, e^{-(v/v_s)^2}

    (the derivative of the Stribeck level :func:`flowdivider.physics.stribeck_level`,
    Armstrong-Helouvry et al. 1994, Eq. 2, for ``v != 0``); 0 at ``v = 0``, for
    ``F_s = F_c`` and for ``|v| >> v_s``; negative (a negative damping) on the falling
    branch ``F_s > F_c``.

    Parameters
    ----------
    v : float
        Spool velocity [m/s].
    F_c, F_s : float
        Coulomb and breakaway friction levels [N].
    v_s : float
        Stribeck velocity [m/s], > 0.
    """
    return -2.0 * abs(v) / v_s**2 * (F_s - F_c) * math.exp(-((v / v_s) ** 2))


def describing_function_damping(F_c: float, omega: float, x_amp: float) -> float:
    r"""Equivalent viscous damping [N s/m] of Coulomb friction for ``x = X sin(w t)``.

    .. math::  B_{eq} = \frac{4 F_c}{\pi \omega X}

    The first harmonic of the friction force ``F_c sign(v)`` (amplitude ``4 F_c/pi``)
    over the velocity amplitude ``w X`` (Gelb & Vander Velde 1968, ch. 2).

    Parameters
    ----------
    F_c : float
        Coulomb friction force [N].
    omega : float
        Oscillation frequency [rad/s], > 0.
    x_amp : float
        Displacement amplitude ``X`` [m], > 0.
    """
    return 4.0 * F_c / (math.pi * omega * x_amp)


def least_damped_frequency(A: np.ndarray) -> float | None:
    """Imaginary part [rad/s] of the oscillatory eigenvalue of ``A`` with the largest
    real part, or ``None`` when ``A`` has no oscillatory mode."""
    ev = np.linalg.eigvals(A)
    osc = ev[ev.imag > 1e-9 * np.max(np.abs(ev))]
    if osc.size == 0:
        return None
    return float(osc[np.argmax(osc.real)].imag)


def describing_damping(A: np.ndarray, mass: float, F_c: float, x_amp: float) -> float:
    """The describing-function damping consistent with its own mode frequency.

    Fixed point ``B = B_eq(F_c, w(B), x_amp)`` (:func:`describing_function_damping`),
    where ``w(B)`` is :func:`least_damped_frequency` of ``A`` with ``B/mass`` taken
    from its ``(v, v)`` entry; iterated from the frictionless frequency until ``B``
    changes by less than ``DESCRIBING_RTOL`` (or ``DESCRIBING_MAX_ITER`` steps).
    Returns 0 when ``A`` has no oscillatory mode (nothing to damp).

    Parameters
    ----------
    A : (9, 9) array
        Valve block of the frictionless Jacobian, states ``x .. Pb2`` (SI).
    mass : float
        Spool mass [kg].
    F_c : float
        Coulomb friction level [N] (lands and seal glands).
    x_amp : float
        Oscillation amplitude [m].
    """
    B_eq = 0.0
    w = least_damped_frequency(A)
    for _ in range(DESCRIBING_MAX_ITER):
        if w is None or w <= 0:
            break
        B_new = describing_function_damping(F_c, w, x_amp)
        Ad = A.copy()
        Ad[m.S_V, m.S_V] -= B_new / mass
        w_new = least_damped_frequency(Ad)
        converged = abs(B_new - B_eq) <= DESCRIBING_RTOL * B_new
        B_eq, w = B_new, w_new
        if converged:
            break
    return B_eq


def friction_damping(A: np.ndarray, p: np.ndarray, v: float, friction: str,
                     x_amp: float | None) -> float:
    """Viscous damping [N s/m] that stands for the friction in the linear model.

    ``"sliding"``: :func:`sliding_friction_slope` at ``v`` (0 at rest), to be added to
    the frictionless Jacobian ``A``.  ``"describing"``: that plus
    :func:`describing_damping` of the Coulomb level ``F_c'``.  ``"stuck"``: the bristle
    damper ``sigma1`` at rest, already in the Jacobian (a record only; ``sigma1 (1 -
    sigma0 z sign(v)/g)`` away from rest is the Jacobian's too).  0 when the model's
    friction is switched off.

    Parameters
    ----------
    A : (9, 9) or (10, 10) array
        Valve block of the Jacobian (SI), frictionless except for ``"stuck"``.
    p : (N_PARAMS,) array
        The model's parameters (with its friction switches as simulated).
    v : float
        Spool velocity of the linearised state [m/s].
    friction : {"sliding", "describing", "stuck"} (or an alias)
    x_amp : float or None
        Oscillation amplitude [m] for ``"describing"``.
    """
    if not p[m.P_ON_FRIC]:
        return 0.0
    mode = canonical_friction(friction)
    if mode == "stuck":
        return float(p[m.P_SIG1])
    F_c, F_s = friction_levels(p)
    B = sliding_friction_slope(v, F_c, F_s, float(p[m.P_VS]))
    if mode == "describing" and F_c > 0:
        Ab = A.copy()
        Ab[m.S_V, m.S_V] -= B / p[m.P_MASS]
        B += describing_damping(Ab, p[m.P_MASS], F_c, x_amp)
    return B


def friction_stiffness(p: np.ndarray, friction: str) -> float:
    """Small-signal stiffness [N/m] of the friction: ``sigma0`` for a stuck spool (the
    presliding spring, in the Jacobian), 0 for a sliding one (or friction off)."""
    return float(p[m.P_SIG0]) if keeps_bristle(p, friction) else 0.0


def bristle_restriction(A: np.ndarray, ix: int, iz: int, scale: np.ndarray | None = None,
                        tol: float = 1e-9) -> np.ndarray | None:
    r"""The stuck spool's dynamics with the neutral stick-band mode set apart.

    With ``dx/dt = dz/dt = v`` (spool at rest, module docstring) the slip
    ``l = x - z`` is conserved: ``w = e_x - e_z`` is a left null vector of ``A``
    (``w^T A = 0``), so ``im A`` lies in the subspace ``S = {dz = dx}``, ``S`` is
    invariant and the eigenvalues of ``A`` are those of ``A`` restricted to ``S`` plus
    one zero (that of the quotient, the conserved slip).  In the coordinates of ``S``
    (every state but ``z``; ``z`` moves with ``x``) the restriction is

    .. math::  A_S = P A T, \quad T = \begin{bmatrix} I \\ e_x^T \end{bmatrix},
               \quad P = [\,I \;\; 0\,]

    i.e. ``A`` without ``z``'s row and column, ``z``'s column added to ``x``'s: the
    presliding spring ``sigma0`` in parallel with the hydraulic springs (any linear
    algebra text on invariant subspaces, e.g. Horn & Johnson, *Matrix Analysis*, 2nd
    ed. 2013, sec. 1.3).

    The slip counts as conserved when its rate ``w^T A`` (in the state-scaled
    coordinates, per unit of ``x``'s scale) is below ``tol`` times the spectral radius
    of the scaled ``A``: the margin below which the stability verdict calls an
    eigenvalue neither stable nor unstable.  Exactly 0 at rest; a spool stuck at the
    end of a simulation still creeping at 1e-14 m/s has a slip rate ~1e-10 of that
    radius (its bristle relaxes at ``sigma0 |v|_eps/g``), and is linearised as stuck.

    Parameters
    ----------
    A : (n, n) array
        Jacobian over states that include ``x`` (index ``ix``) and ``z`` (``iz``) [SI].
    ix, iz : int
        Indices of ``x`` and ``z`` in ``A``.
    scale : (n,) array, optional
        Typical magnitudes of the states (``STATE_SCALE``); default all 1.
    tol : float
        Relative margin (above).

    Returns
    -------
    (n-1, n-1) array or None
        ``A_S`` [SI] in the order of ``A`` without ``z``; None when the slip is not
        conserved (a state not at rest: there is no neutral mode to set apart).
    """
    sc = np.ones(A.shape[0]) if scale is None else np.asarray(scale, dtype=float)
    As = A * sc[None, :] / sc[:, None]
    slip = As[ix] - As[iz] * sc[iz] / sc[ix]
    radius = float(np.max(np.abs(np.linalg.eigvals(As))))
    if float(np.max(np.abs(slip))) > tol * max(radius, 1e-300):
        return None
    keep = [i for i in range(A.shape[0]) if i != iz]
    A_s = A[np.ix_(keep, keep)].copy()
    A_s[:, keep.index(ix)] += A[keep, iz]
    return A_s


__all__ = [
    "DESCRIBING_MAX_ITER", "DESCRIBING_RTOL", "FRICTION_ALIASES", "FRICTION_CHOICES",
    "FRICTION_MODES", "bristle_restriction", "canonical_friction", "check_friction",
    "describing_damping", "describing_function_damping", "friction_damping",
    "friction_levels", "friction_stiffness", "jacobian_params", "keeps_bristle",
    "least_damped_frequency", "sliding_friction_slope",
]
