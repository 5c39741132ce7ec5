"""Argument checks shared by the optimisers and the evaluator (one message style).

Each raises :class:`~flowdivider.errors.ParameterError` naming the argument and the
accepted range, as scipy does ("``bounds[1] = (2, 2)``: low must be strictly less
than high").
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError

__all__ = ["as_bounds", "as_count", "as_seed", "as_workers", "cap_workers", "core_count",
           "describe_function"]


def as_bounds(bounds: Any, name: str = "bounds") -> tuple[np.ndarray, np.ndarray]:
    """Check a sequence of ``(low, high)`` pairs; return the arrays ``(low, high)``.

    Every bound must be a finite number and ``low < high``; at least one pair.
    """
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a sequence of (low, high) pairs of numbers, got {bounds!r}"
        ) from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ParameterError(
            f"{name} must be a non-empty sequence of (low, high) pairs, got shape {b.shape}"
        )
    for j, (lo, hi) in enumerate(b):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ParameterError(
                f"{name}[{j}] = ({lo:g}, {hi:g}): both bounds must be finite numbers"
            )
        if not lo < hi:
            raise ParameterError(
                f"{name}[{j}] = ({lo:g}, {hi:g}): low must be strictly less than high"
            )
    return b[:, 0].copy(), b[:, 1].copy()


def as_count(name: str, value: Any, low: int = 1) -> int:
    """An integer ``>= low`` (bool refused), else :class:`ParameterError`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(
            f"{name} = {value!r} must be an integer in the accepted range [{low}, inf)"
        )
    if value < low:
        raise ParameterError(f"{name} = {value} is outside the accepted range [{low}, inf)")
    return int(value)


def as_seed(value: Any) -> int:
    """A seed for :func:`numpy.random.default_rng`: an integer ``>= 0``."""
    return as_count("seed", value, low=0)


def as_workers(value: Any) -> int:
    """``None`` means every local core (``os.cpu_count()``); otherwise an integer >= 1."""
    if value is None:
        return max(1, os.cpu_count() or 1)
    return as_count("workers", value, low=1)


def core_count() -> int:
    """Cores this process may run on (its CPU affinity where known), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def cap_workers(value: Any, option: str = "--workers") -> int | None:
    """``value`` (checked as by :func:`as_workers`; None stays None) capped at
    :func:`core_count`, with one ``warning:`` line on stderr when it is cut: more
    local worker processes than cores only add start-up time and memory."""
    if value is None:
        return None
    n = as_count(option, value, low=1)
    cores = core_count()
    if n > cores:
        import sys

        print(f"warning: {option} {n} is above the {cores} cores available; using {cores}",
              file=sys.stderr)
        return cores
    return n


def describe_function(func: Callable[..., Any]) -> str:
    """A stable text naming ``func`` (``module.qualname``), for the run configuration."""
    if isinstance(func, functools.partial):
        args = ", ".join(
            [describe_function(func.func)]
            + [repr(a) for a in func.args]
            + [f"{k}={v!r}" for k, v in sorted(func.keywords.items())]
        )
        return f"functools.partial({args})"
    qual = getattr(func, "__qualname__", None)
    if qual is not None:
        return f"{getattr(func, '__module__', '?')}.{qual}"
    t = type(func)
    text = getattr(func, "describe", None)
    suffix = f"({text()})" if callable(text) else ""
    return f"{t.__module__}.{t.__qualname__}{suffix}"
