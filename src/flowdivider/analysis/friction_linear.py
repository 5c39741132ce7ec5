r"""How the spool friction is treated when the valve model is linearised.

The model's friction (:func:`flowdivider.physics.friction_force`) is

.. math::  F_f(v) = \left[F_c + (F_s - F_c)\, e^{-(v/v_s)^2}\right] \tanh(v / v_\epsilon)

Its slope at ``v = 0`` is ``F_s/v_eps`` (~3e5 N s/m for the defaults), a viscous
damper thousands of times stronger than the oil film's: that is the regularised
model's way of *sticking*, not a physical damping.  Linearised as it stands it
overdamps the spool's hydraulic-spring mode and leaves a slow creep mode whose rate is
set by ``v_eps`` alone - an artefact.  :func:`flowdivider.analysis.linearization.linearize`
and :func:`~flowdivider.analysis.linearization.linearize_state` take ``friction=``,
one of :data:`FRICTION_MODES`:

``"sliding"`` (default)
    The friction term is left out of the Jacobian.  Once the spool slides
    (``|v| >> v_eps``) the Coulomb force is constant and contributes no small-signal
    stiffness or damping (``dF/dv -> 0``; the Stribeck term's slope also vanishes at
    ``v -> 0``).  Because Coulomb friction can only dissipate energy, this is the
    conservative verdict a hydraulic engineer wants: a valve stable without friction
    is stable with it, and a valve unstable without it may be held by stiction for
    small disturbances but will hunt (stick-slip limit cycle) after larger ones.
``"describing"``
    The Coulomb part as its describing-function equivalent viscous damping
    (Gelb & Vander Velde 1968): for ``x = X sin(w t)``,
    ``B_eq = 4 F_c / (pi w X)`` [N s/m], with ``X = x_amp`` given and ``w`` the
    frequency of the least-damped oscillatory mode (fixed-point iteration,
    :func:`describing_damping`).  It tells whether friction damps oscillations of
    that amplitude.
``"regularised"``
    The model's own Jacobian, ``tanh`` slope included: the local behaviour of the
    simulation model with its stick approximation (creep mode and all).  The slope
    at the state's velocity (:func:`friction_slope`) is recorded.

References: Gelb & Vander Velde, *Multiple-Input Describing Functions and Nonlinear
System Design* (1968), ch. 2 (the relay with dead zone; Coulomb friction);
Armstrong-Helouvry, *Control of Machines with Friction* (1991) (Stribeck curve).
"""

from __future__ import annotations

import math

import numpy as np

from flowdivider import model as m
from flowdivider.errors import ParameterError
from flowdivider.validate import positive

#: the friction treatments the linearisation accepts (module docstring)
FRICTION_MODES = ("sliding", "describing", "regularised")
#: iterations and relative tolerance of the describing-function fixed point
DESCRIBING_MAX_ITER = 50
DESCRIBING_RTOL = 1e-9


def check_friction(friction: str, x_amp: float | None) -> float | None:
    """Validate a friction treatment; returns ``x_amp`` [m] for ``"describing"``."""
    if friction not in FRICTION_MODES:
        raise ParameterError(
            f"friction = {friction!r} is not accepted; use one of {', '.join(FRICTION_MODES)}")
    if friction == "describing":
        if x_amp is None:
            raise ParameterError("friction = 'describing' needs x_amp, the oscillation "
                                 "amplitude [m], in (0, inf)")
        return positive("x_amp", x_amp, "m")
    return None


def jacobian_params(p: np.ndarray, friction: str) -> np.ndarray:
    """The parameter vector whose Jacobian is taken: a copy of ``p`` with the friction
    switched off, except for ``"regularised"`` (the model's own friction)."""
    p_lin = np.array(p, dtype=float)
    if friction != "regularised":
        p_lin[m.P_ON_FRIC] = 0.0
    return p_lin


def friction_slope(v: float, F_c: float, F_s: float, v_s: float, v_eps: float) -> float:
    r"""Slope ``dF_f/dv`` [N s/m] of the regularised Stribeck friction at velocity ``v``.

    .. math::
        \frac{dF_f}{dv} = -\frac{2 v}{v_s^2} (F_s - F_c) e^{-(v/v_s)^2}
                          \tanh\frac{v}{v_\epsilon}
                        + \left[F_c + (F_s - F_c) e^{-(v/v_s)^2}\right]
                          \frac{1 - \tanh^2(v/v_\epsilon)}{v_\epsilon}

    (the derivative of :func:`flowdivider.physics.friction_force`); ``F_s / v_eps``
    at ``v = 0``, ~0 once ``|v| >> v_eps`` and ``|v| >> v_s``.

    Parameters
    ----------
    v : float
        Spool velocity [m/s].
    F_c, F_s : float
        Coulomb and static friction forces [N].
    v_s, v_eps : float
        Stribeck and regularisation velocities [m/s].
    """
    g = math.exp(-((v / v_s) ** 2))
    th = math.tanh(v / v_eps)
    return (-2.0 * v / v_s**2 * (F_s - F_c) * g * th
            + (F_c + (F_s - F_c) * g) * (1.0 - th * th) / v_eps)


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
        Valve block of the frictionless Jacobian, states ``LIN_STATES`` (SI).
    mass : float
        Spool mass [kg].
    F_c : float
        Coulomb friction force [N].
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

    ``"sliding"``: 0.  ``"describing"``: :func:`describing_damping` (to be added to
    the Jacobian ``A`` of :func:`jacobian_params`, which has no friction).
    ``"regularised"``: the slope :func:`friction_slope` at ``v``, already in the
    Jacobian (a record only).  Also 0 when the model's friction is switched off.

    Parameters
    ----------
    A : (9, 9) array
        Valve block of the Jacobian (SI).
    p : (N_PARAMS,) array
        The model's parameters (with its friction switches as simulated).
    v : float
        Spool velocity of the linearised state [m/s].
    friction : {"sliding", "describing", "regularised"}
    x_amp : float or None
        Oscillation amplitude [m] for ``"describing"``.
    """
    if not p[m.P_ON_FRIC]:
        return 0.0
    if friction == "describing" and p[m.P_FC] > 0:
        return describing_damping(A, p[m.P_MASS], p[m.P_FC], x_amp)
    if friction == "regularised":
        return friction_slope(v, p[m.P_FC], p[m.P_FS], p[m.P_VS], p[m.P_VEPS])
    return 0.0


__all__ = [
    "DESCRIBING_MAX_ITER", "DESCRIBING_RTOL", "FRICTION_MODES", "check_friction",
    "describing_damping", "describing_function_damping", "friction_damping",
    "friction_slope", "jacobian_params", "least_damped_frequency",
]
