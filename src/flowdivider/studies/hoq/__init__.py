"""The House of Quality (paper Sec. 4, Tables 1-2), in layers.

* :mod:`.methods`: the sensitivity methods (OAT, Morris, Sobol'), each one
  ``sample`` / ``analyse`` pair on a :class:`~.methods.Problem`, chosen by name from
  :data:`~.methods.METHOD_REGISTRY`;
* :mod:`.evaluation`: the objective functions (:class:`~.evaluation.ValveFunction`,
  :class:`~.evaluation.PowerLaw`) and :func:`~.evaluation.evaluate_many` on the
  optimiser's runners;
* :mod:`.scoring`: sensitivities binned to 0-4 scores;
* :mod:`.compare`: agreement with the paper's Table 1 and Table 2;
* :mod:`.result`: :class:`~.result.HouseOfQuality` and its JSON, CSV and text;
* :mod:`.house`: :func:`~.house.house_of_quality`, the driver.

The public entry point is :mod:`flowdivider.studies.sensitivity`, which re-exports
these names.
"""

from flowdivider.studies.hoq.compare import (
    Agreement,
    compare_scores,
    compare_table2,
    paper_scores,
)
from flowdivider.studies.hoq.evaluation import PowerLaw, ValveFunction, evaluate_many
from flowdivider.studies.hoq.house import BACKENDS, house_of_quality
from flowdivider.studies.hoq.methods import (
    DEFAULT_N,
    METHOD_REGISTRY,
    METHODS,
    MORRIS_LEVELS,
    Method,
    Morris,
    OneAtATime,
    Problem,
    Sobol,
    get_method,
)
from flowdivider.studies.hoq.result import SYMBOLS, Failure, HouseOfQuality
from flowdivider.studies.hoq.scoring import (
    ABSOLUTE_EDGES,
    NOISE_FLOOR,
    RELATIVE_EDGES,
    RULES,
    rule_description,
    rule_edges,
    score_matrix,
)

__all__ = [
    "ABSOLUTE_EDGES",
    "Agreement",
    "BACKENDS",
    "DEFAULT_N",
    "Failure",
    "HouseOfQuality",
    "METHODS",
    "METHOD_REGISTRY",
    "MORRIS_LEVELS",
    "Method",
    "Morris",
    "NOISE_FLOOR",
    "OneAtATime",
    "PowerLaw",
    "Problem",
    "RELATIVE_EDGES",
    "RULES",
    "SYMBOLS",
    "Sobol",
    "ValveFunction",
    "compare_scores",
    "compare_table2",
    "evaluate_many",
    "get_method",
    "house_of_quality",
    "paper_scores",
    "rule_description",
    "rule_edges",
    "score_matrix",
]
