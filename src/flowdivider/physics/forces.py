"""Forces on the spool: steady flow force, friction (LuGre), end stops."""

from __future__ import annotations

import math

import numpy as np

from flowdivider.jitable import jitable
from flowdivider.physics.smooth import (
    smooth_ramp,
    smooth_ramp_slope,
    smooth_step,
    smooth_step_slope,
)


@jitable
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


@jitable
def stribeck_level(v, F_c, F_s, v_s):
    r"""Steady-sliding friction level of the Stribeck curve, ``g(v) > 0`` [N].

    .. math::  g(v) = F_c + (F_s - F_c)\, e^{-(v/v_s)^2}

    Armstrong-Helouvry, Dupont & Canudas de Wit, *Automatica* 30 (1994) 1083, Eq. 2;
    the LuGre model's ``g`` (Canudas de Wit et al. 1995, Eq. 3).  ``F_s`` is the
    breakaway (static) force, ``F_c`` the Coulomb level reached above ``v_s``.
    """
    return F_c + (F_s - F_c) * np.exp(-((v / v_s) ** 2))


@jitable
def stribeck_level_slope(v, F_c, F_s, v_s):
    """``d stribeck_level / dv = -2 v / v_s^2 (F_s - F_c) exp(-(v/v_s)^2)`` [N s/m]."""
    return -2.0 * v / (v_s * v_s) * (F_s - F_c) * math.exp(-((v / v_s) ** 2))


@jitable
def lugre_bristle_rate(v, z, g, sigma0, v_eps):
    r"""Bristle deflection rate of the LuGre friction model [m/s].

    .. math::  \dot z = v - \sigma_0 \frac{|v|_\epsilon}{g(v)} z

    Canudas de Wit, Olsson, Astrom & Lischinsky, "A new model for control of systems
    with friction", *IEEE Trans. Autom. Control* 40 (1995) 419, Eq. 2.  ``z`` [m] is
    the mean deflection of the contact's asperities ("bristles"); the friction force
    is :func:`lugre_force`.  ``|v|_eps = sqrt(v^2 + eps^2) - eps`` makes the
    right-hand side C^1 at ``v = 0`` for the implicit integrators; it differs from
    ``|v|`` by less than ``eps`` (default 1e-9 m/s, a numerical choice whose tenfold
    refinement changes ``%E_ss`` by well under 1 %: ``tests/test_friction.py``).

    While ``|sigma0 z| < g`` the spool is *stuck*: ``z`` follows ``x`` (``dz/dt = v``),
    the friction force is the elastic presliding force ``sigma0 z`` and holds any net
    force up to the breakaway level ``F_s``.  In steady sliding ``z -> g/sigma0``
    and the force is the Stribeck level ``g(v)``.
    """
    abs_v = np.sqrt(v * v + v_eps * v_eps) - v_eps
    return v - sigma0 * abs_v * z / g


@jitable
def lugre_bristle_rate_slopes(v, z, g, dg, sigma0, v_eps):
    r"""Partial derivatives ``(d zdot/dv [-], d zdot/dz [1/s])`` of
    :func:`lugre_bristle_rate`, given the Stribeck level ``g`` and its slope ``dg =
    dg/dv`` (:func:`stribeck_level_slope`):

    .. math::
        \frac{\partial \dot z}{\partial v} = 1 - \sigma_0 z
            \frac{(v/\sqrt{v^2+\epsilon^2})\, g - |v|_\epsilon\, g'}{g^2}, \qquad
        \frac{\partial \dot z}{\partial z} = -\sigma_0 \frac{|v|_\epsilon}{g}
    """
    r = math.sqrt(v * v + v_eps * v_eps)
    abs_v = r - v_eps
    return (1.0 - sigma0 * z * ((v / r) * g - abs_v * dg) / (g * g),
            -sigma0 * abs_v / g)


@jitable
def lugre_force(z, dz, sigma0, sigma1):
    r"""LuGre friction force ``F = sigma0 z + sigma1 dz/dt`` [N] (opposes the motion).

    Canudas de Wit et al. 1995, Eq. 3, without the viscous term ``sigma2 v`` (the
    model keeps the oil-film shear ``B_visc v`` apart, it is the lubricated spool's
    ``sigma2``).  ``sigma0`` [N/m] is the presliding stiffness, ``sigma1`` [N s/m]
    the bristle damping.
    """
    return sigma0 * z + sigma1 * dz


@jitable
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


@jitable
def stop_force_slopes(x, v, x_stop, k_stop, c_stop, eps):
    """Partial derivatives ``(dF/dx [N/m], dF/dv [N s/m])`` of :func:`stop_force`."""
    dpen = smooth_ramp_slope(x - x_stop, eps) + smooth_ramp_slope(-x - x_stop, eps)
    dcontact = smooth_step_slope(x - x_stop, eps) - smooth_step_slope(-x - x_stop, eps)
    contact = smooth_step(x - x_stop, eps) + smooth_step(-x - x_stop, eps)
    return -k_stop * dpen - c_stop * v * dcontact, -c_stop * contact


@jitable
def cylinder_friction(yd, B, F_c, v_c):
    r"""Friction of a cylinder's piston and rod seals, viscous plus regularised Coulomb.

    .. math::
        F = B\,\dot y + F_c \tanh(\dot y / v_c)

    (the usual seal model of fluid-power texts, e.g. Merritt 1967 Sec. 6; the
    ``tanh`` smooths the Coulomb sign over ``v_c``, far below a moving cylinder's speed).

    Parameters
    ----------
    yd : float
        Piston speed [m/s].
    B : float
        Viscous coefficient [N s/m].
    F_c : float
        Coulomb (seal) force [N].
    v_c : float
        Smoothing speed [m/s], > 0.

    Returns
    -------
    F : float
        Friction force [N], opposing ``yd``.
    """
    return B * yd + F_c * np.tanh(yd / v_c)


@jitable
def cylinder_friction_slope(yd, B, F_c, v_c):
    """``d cylinder_friction / d yd = B + F_c (1 - tanh^2(yd/v_c)) / v_c`` [N s/m]."""
    th = math.tanh(yd / v_c)
    return B + F_c * (1.0 - th * th) / v_c
