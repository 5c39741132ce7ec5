"""Smoothed versions of non-smooth functions, so the ODE right-hand side stays C^1.

Adaptive stiff integrators (BDF, Rosenbrock) lose order and take tiny steps at kinks;
these helpers trade an error of order ``eps`` for smoothness.
"""

from __future__ import annotations

import math

import numpy as np

from flowdivider.jitable import jitable


@jitable
def smooth_abs(z, eps):
    """``sqrt(z^2 + eps^2)``: |z| smoothed over a width ``eps`` (same unit as z)."""
    return np.sqrt(z * z + eps * eps)


@jitable
def smooth_ramp(z, eps):
    """``0.5 (z + sqrt(z^2 + eps^2))``: max(z, 0) smoothed over ``eps``."""
    return 0.5 * (z + np.sqrt(z * z + eps * eps))


@jitable
def smooth_step(z, eps):
    """``0.5 (1 + tanh(z/eps))``: the unit step smoothed over ``eps``."""
    return 0.5 * (1.0 + np.tanh(z / eps))


@jitable
def smooth_ramp_slope(z, eps):
    """``d smooth_ramp / dz = 0.5 (1 + z / sqrt(z^2 + eps^2))`` [-]."""
    return 0.5 * (1.0 + z / math.sqrt(z * z + eps * eps))


@jitable
def smooth_step_slope(z, eps):
    """``d smooth_step / dz = 0.5 (1 - tanh^2(z/eps)) / eps`` [1/unit of z]."""
    th = math.tanh(z / eps)
    return 0.5 * (1.0 - th * th) / eps
