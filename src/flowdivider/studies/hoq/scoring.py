r"""Scoring: normalised sensitivities binned to the House of Quality's 0-4 scores.

The 0-4 scores are ordinal strengths, and sensitivities of a physical model span
orders of magnitude (1e-6 to 10 here), so the bins are logarithmic: half a decade per
score.

``rule="relative"`` (default)
    Within each objective row, ``q = |S| / max_row |S|``; score 4 for
    ``q >= 10^-0.5``, 3 for ``q >= 10^-1``, 2 for ``q >= 10^-1.5``, 1 for
    ``q >= 10^-2``, else 0.  A House of Quality ranks the parameters *for each
    objective* (Andersson 2001; the paper uses it to decide which parameters to drop),
    the paper's Table 1 has a 4 in every row, and the row scaling puts OAT, Morris and
    Sobol, and objectives in different units, on one footing.  0 means "below 1 % of
    the strongest effect on this objective".
``rule="absolute"``
    The same half-decade ladder anchored at unit elasticity: 4 for ``|S| >= 1`` (the
    objective changes at least in proportion to the parameter), 3 for
    ``|S| >= 10^-0.5``, 2 for ``|S| >= 0.1``, 1 for ``|S| >= 10^-1.5``, else 0.

Under either rule ``|S| < floor`` (default ``1e-3``) scores 0: the fast and reference
integrators agree on the objectives to about 1e-4 relative, i.e. to ~1e-3 in ``S`` for
a 10 % step, so smaller values are not distinguishable from integration error.  A
row whose largest ``|S|`` is below the floor scores 0 everywhere.

Reference: Andersson, J. (2001), *Multiobjective optimization in engineering design*
(the paper's House of Quality).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError

RULES = ("relative", "absolute")
#: lower edges for scores 4, 3, 2, 1 (half-decade bins): ratio to the row maximum
RELATIVE_EDGES = (10**-0.5, 10**-1.0, 10**-1.5, 10**-2.0)
#: lower edges for scores 4, 3, 2, 1 on |S| itself (unit elasticity scores 4)
ABSOLUTE_EDGES = (1.0, 10**-0.5, 10**-1.0, 10**-1.5)
#: |S| below this is integration noise and scores 0 [-]
NOISE_FLOOR = 1e-3
_EDGE_TOL = 1e-9


def rule_edges(rule: str, edges: Sequence[float] | None = None) -> tuple[float, ...]:
    """The lower edges of scores 4, 3, 2, 1: ``edges`` if given, else the rule's.

    Raises
    ------
    ParameterError
        ``rule`` is not one of :data:`RULES`.
    """
    if rule not in RULES:
        raise ParameterError(f"rule = {rule!r} is not one of {', '.join(RULES)}")
    if edges is not None:
        return tuple(edges)
    return RELATIVE_EDGES if rule == "relative" else ABSOLUTE_EDGES


def score_matrix(sensitivities: Any, rule: str = "relative", *,
                 edges: Sequence[float] | None = None,
                 floor: float = NOISE_FLOOR) -> np.ndarray:
    """Bin normalised sensitivities to the House of Quality's 0-4 scores.

    Parameters
    ----------
    sensitivities : array_like, shape (n_objectives, n_parameters)
        Normalised sensitivities ``S`` [-] (signed or not: ``|S|`` is scored).
        NaN cells (not estimable) score 0.
    rule : {"relative", "absolute"}
        ``relative``: ``q = |S| / max_row |S|`` against :data:`RELATIVE_EDGES`;
        ``absolute``: ``|S|`` against :data:`ABSOLUTE_EDGES` (see the module text).
    edges : sequence of 4 floats, optional
        Lower edges of scores 4, 3, 2, 1 (decreasing, > 0), replacing the rule's.
    floor : float
        ``|S| < floor`` scores 0 [-].

    Returns
    -------
    ndarray of int, same shape: score = number of edges ``e`` with value ``>= e``.
    """
    e = np.asarray(rule_edges(rule, edges), float)
    if e.shape != (4,) or not np.all(np.isfinite(e)) or np.any(e <= 0) \
            or np.any(np.diff(e) >= 0):
        raise ParameterError(f"edges = {list(e)} must be 4 strictly decreasing numbers > 0")
    if not (math.isfinite(floor) and floor >= 0):
        raise ParameterError(f"floor = {floor!r} must be a finite number >= 0")
    S = np.abs(np.asarray(sensitivities, dtype=float))
    if S.ndim != 2:
        raise ParameterError(f"sensitivities must be a 2-D matrix, got shape {S.shape}")
    known = np.isfinite(S)
    A = np.where(known, S, 0.0)
    if rule == "relative":
        top = A.max(axis=1, keepdims=True) if A.size else A
        with np.errstate(divide="ignore", invalid="ignore"):
            value = np.where(top > 0, A / np.where(top > 0, top, 1.0), 0.0)
    else:
        value = A
    scores = (value[..., None] >= e * (1 - _EDGE_TOL)).sum(axis=-1)
    scores[(A < floor) | ~known] = 0
    return scores.astype(int)


def rule_description(rule: str, edges: Sequence[float] | None = None,
                     floor: float = NOISE_FLOOR) -> str:
    """One line stating the binning rule (for tables and JSON)."""
    e = rule_edges(rule, edges)
    what = "|S| / max|S| of the row" if rule == "relative" else "|S|"
    steps = ", ".join(f"{s} if >= {v:.3g}" for s, v in zip((4, 3, 2, 1), e, strict=True))
    return f"{rule}: score of {what}: {steps}, else 0; |S| < {floor:g} scores 0"


__all__ = ["ABSOLUTE_EDGES", "NOISE_FLOOR", "RELATIVE_EDGES", "RULES", "rule_description",
           "rule_edges", "score_matrix"]
