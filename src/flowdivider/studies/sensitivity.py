r"""The House of Quality (paper Sec. 4, Tables 1-2), computed instead of judged.

The paper filled its parameter-versus-objective matrix "by systematically varying
each parameter and examining the result of the output of the simulation" and scored
each cell 0-4 (4: strong effect).  :func:`house_of_quality` does that with the
project's model, by one of three methods (:mod:`flowdivider.studies.hoq.methods`),
each a ``sample`` / ``analyse`` pair chosen by name:

``method="oat"`` (one at a time, the paper's procedure)
    Central differences ``S = (F(x(1+h)) - F(x(1-h))) / (2 h |F(x)|)`` [-], the
    signed elasticity; exact for power laws with exponents 0, 1, 2.  ``1 + 2 D``
    evaluations.
``method="morris"`` (Morris 1991 elementary effects, SALib)
    ``n`` trajectories (default 20) on a 4-level grid over the bounds; ``mu_star``
    normalised to the elasticity it equals for a linear model,
    ``S = mu_star x0 / (|F0| (x_hi - x_lo))``.  ``n (D + 1)`` evaluations.
``method="sobol"`` (Sobol' total indices, Saltelli 2010 estimators, SALib)
    ``n`` base samples (a power of two, default 256); the total index ``ST`` as the
    equivalent elasticity of a model linear in ``x``,
    ``S = sqrt(ST Var F) / (|F0| sigma_x)``, ``sigma_x = (x_hi - x_lo)/(sqrt(12) x0)``.
    ``n (D + 2)`` evaluations.

Bounds default to ``x0 (1 +- h)``; the same ``h`` sets the OAT step, so the three
methods look at the same neighbourhood of the design and their ``S`` are on one scale
(exactly equal for a linear model).

The objectives (:mod:`flowdivider.studies.hoq.evaluation`) are ``steady_state_error``
(Eq. 8), ``dynamic_error`` (Eq. 12), ``pressure_loss`` and ``stability``, the least
damping ratio ``zeta_min`` of the linearisation (the margin to instability).  The
evaluations run on the optimiser's runners (:mod:`flowdivider.optimize.runners`).

Scoring (:func:`score_matrix`, :mod:`flowdivider.studies.hoq.scoring`): half-decade
bins of ``|S|`` relative to the row maximum (default) or of ``|S|`` itself; ``|S|``
below the noise floor ``1e-3`` scores 0.  The scores are compared with the paper's
Table 1 and Table 2 (:mod:`flowdivider.studies.hoq.compare`).

Failures
--------
A variant refused by :class:`~flowdivider.design.ValveDesign` (e.g. ``h_g >= b``) or
whose evaluation fails is reported in ``HouseOfQuality.failures`` with its message;
it never stops the run.  OAT falls back to the one-sided difference; Morris drops the
trajectories and Sobol the base samples (blocks of ``D + 2`` rows) that contain a
failure.  A cell that cannot be estimated has ``S = NaN`` (``None`` in JSON), scores 0
and is listed in ``missing``.  Only a failing nominal design stops the run
(:class:`~flowdivider.errors.SolverError`).

References: Andersson, J. (2001), *Multiobjective optimization in engineering design*
(the paper's House of Quality); Morris, M. (1991), Technometrics 33(2):161-174;
Saltelli, A. et al. (2010), Comput. Phys. Commun. 181:259-270; SALib (Herman & Usher
2017, J. Open Source Softw. 2(9):97).
"""

from __future__ import annotations

from flowdivider.studies import hoq as _hoq
from flowdivider.studies.hoq import *  # noqa: F403 - this module is the public face of hoq

__all__ = list(_hoq.__all__)
