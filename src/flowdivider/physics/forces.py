"""Forces on the spool: steady flow force, friction, end stops."""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from flowdivider.physics.smooth import smooth_ramp, smooth_step


@register_jitable
def flow_force(cd, cv, jet_angle, area, dp):
    r"""Steady flow (Bernoulli) force of the jet through a spool orifice.

    .. math::  F = 2 C_d C_v A \,\Delta p \cos\theta

    Merritt 1967 Eq. 5-24.  The force always acts to close the orifice; the caller
    gives it the sign of the closing direction.  ``theta`` ~ 69 deg for a sharp-edged
    spool port with negligible radial clearance (Merritt sec. 5.4).

    Parameters
    ----------
    cd, cv : float
        Discharge and velocity coefficients [-] (0.61 and 0.98, Merritt).
    jet_angle : float
        Jet angle [rad].
    area : float or array
        Orifice area [m^2].
    dp : float or array
        Pressure drop across the orifice [Pa].

    Returns
    -------
    F : float or array
        Magnitude of the closing force [N] (odd in ``dp``).
    """
    return 2.0 * cd * cv * np.cos(jet_angle) * area * dp


@register_jitable
def friction_force(v, F_c, F_s, v_s, v_eps):
    r"""Coulomb plus static (Stribeck) friction, smoothed at zero velocity.

    .. math::
        F_f = \left[F_c + (F_s - F_c)\, e^{-(v/v_s)^2}\right] \tanh(v / v_{\epsilon})

    The Stribeck curve (Armstrong-Helouvry 1994) with a ``tanh`` regularisation of
    the sign function.  Below ``v_eps`` the friction acts as a very stiff viscous
    damper of coefficient ``F_s / v_eps``: a spool whose net force is below ``F_s``
    creeps at a velocity of order ``v_eps``, which over the test times of interest
    approximates sticking (static friction).

    Parameters
    ----------
    v : float or array
        Spool velocity [m/s].
    F_c, F_s : float
        Coulomb and static friction forces [N], ``F_s >= F_c``.
    v_s : float
        Stribeck velocity [m/s].
    v_eps : float
        Regularisation velocity [m/s].

    Returns
    -------
    F : float or array
        Friction force [N], with the sign of ``v`` (it opposes the motion).
    """
    return (F_c + (F_s - F_c) * np.exp(-((v / v_s) ** 2))) * np.tanh(v / v_eps)


@register_jitable
def stop_force(x, v, x_stop, k_stop, c_stop, eps):
    r"""Spring-damper end stops at ``+-x_stop``.

    .. math::
        F = -k\,[\mathrm{ramp}(x - x_s) - \mathrm{ramp}(-x - x_s)]
            - c\, v\, [\mathrm{step}(x - x_s) + \mathrm{step}(-x - x_s)]

    with the smoothed ramp and step of :mod:`flowdivider.physics.smooth` over ``eps`` [m].
    A penalty (compliant-contact) model of a hard stop.

    Returns
    -------
    F : float
        Force on the spool [N], positive in +x.
    """
    pen = smooth_ramp(x - x_stop, eps) - smooth_ramp(-x - x_stop, eps)
    contact = smooth_step(x - x_stop, eps) + smooth_step(-x - x_stop, eps)
    return -k_stop * pen - c_stop * v * contact
