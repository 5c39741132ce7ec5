"""The statistics of a tolerance study (:mod:`flowdivider.studies.tolerance`): the
seeded Latin hypercube of the parts' deviations, the summary of a metric's spread, and
which tolerance drives it (rank correlation, a first-order variance share from the
sample itself, its bias correction and its significance test)."""

from __future__ import annotations

import math

import numpy as np

from flowdivider.errors import ParameterError

#: distributions of a part's deviation over its tolerance band
DISTRIBUTIONS = ("normal", "uniform")
#: a ``"normal"`` band is this many standard deviations (process capability C_p = 1)
SIGMA_PER_BAND = 3.0

def sample_deviations(samples: int, k: int, seed: int, dist: str = "normal") -> np.ndarray:
    """``(samples, k)`` deviations in ``[-1, 1]`` (multiples of each band), one Latin
    hypercube stratum per sample and column: ``u = (permutation + U(0, 1)) / N``, then
    ``2u - 1`` (uniform) or the standard normal of the band ``3 sigma`` truncated at
    ``+-1`` (``Phi^-1`` of ``u`` mapped into ``[Phi(-3), Phi(3)]``, over 3)."""
    from scipy.special import ndtr, ndtri

    if dist not in DISTRIBUTIONS:
        raise ParameterError(f"dist = {dist!r} is not one of {', '.join(DISTRIBUTIONS)}")
    rng = np.random.default_rng(seed)
    u = np.empty((samples, k))
    for j in range(k):
        u[:, j] = (rng.permutation(samples) + rng.random(samples)) / samples
    if dist == "uniform":
        return 2.0 * u - 1.0
    lo = ndtr(-SIGMA_PER_BAND)
    z = ndtri(lo + u * (1.0 - 2.0 * lo)) / SIGMA_PER_BAND
    return np.clip(z, -1.0, 1.0)


# ======================================================================================
# Statistics of the sample
# ======================================================================================

def summary_stats(values: np.ndarray) -> dict[str, float | int | None]:
    """``mean``, ``std`` (sample, ``ddof=1``), ``p05``, ``p50``, ``p95`` and ``n`` of the
    finite values (None for each when there are fewer than two)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return {"mean": None, "std": None, "p05": None, "p50": None, "p95": None,
                "n": int(v.size)}
    p05, p50, p95 = np.percentile(v, [5.0, 50.0, 95.0])
    return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)), "p05": float(p05),
            "p50": float(p50), "p95": float(p95), "n": int(v.size)}


#: significance of a named driver, over all tolerances of a metric (:func:`driver_threshold`)
DRIVER_ALPHA = 0.01


def driver_threshold(n: int, bins: int, fields: int, alpha: float = DRIVER_ALPHA) -> float:
    r"""The first-order share S1 above which a tolerance counts as a driver of a metric.

    S1 is the correlation ratio of the metric over ``bins`` equal-count classes of the
    tolerance (:func:`first_order_index`).  For a metric
    independent of the tolerance, ``F = (S1/(m - 1)) / ((1 - S1)/(n - m))`` follows
    Fisher's F with ``(m - 1, n - m)`` degrees of freedom (one-way analysis of variance
    over the classes, normal errors), so S1 exceeds

    .. math::
        S_1^* = \frac{(m - 1) F^*}{(m - 1) F^* + n - m}

    with probability ``alpha / fields``, ``F*`` its upper quantile (Bonferroni over the
    ``fields`` tolerances, so that the leading one of an unrelated metric passes with
    probability at most ``alpha``).  The library's noise floor ``(m - 1)/(n - 1)`` is the
    *mean* of S1 then: an unrelated tolerance exceeds it about half the time.
    NaN for fewer than ``bins + 1`` parts.
    """
    from scipy.stats import f as fisher

    m, n = int(bins), int(n)
    if n <= m or m < 2:
        return math.nan
    q = float(fisher.ppf(1.0 - alpha / max(1, fields), m - 1, n - m))
    return (m - 1) * q / ((m - 1) * q + n - m)


def default_bins(n: int) -> int:
    """Bins of :func:`first_order_index` for ``n`` samples: ``round(sqrt(n))`` in [2, 50]."""
    return int(min(50, max(2, round(math.sqrt(n)))))


def first_order_index(x: np.ndarray, y: np.ndarray, bins: int | None = None) -> float | None:
    """First-order variance share of ``y`` explained by ``x``, from the sample itself.

    ``Var(E[y | x]) / Var(y)`` with the conditional mean taken over ``bins`` classes of
    equal count along ``x`` (the correlation ratio; Plischke, Borgonovo and Smith 2013,
    "Global sensitivity measures from given data", Eur. J. Oper. Res. 226: the first-order
    Sobol' index without a dedicated design).  For ``y`` independent of ``x`` it is about
    ``(bins - 1)/(n - 1)`` (the noise floor); for ``y = x`` uniform, ``1 - 1/bins^2``.
    None when ``y`` or ``x`` does not vary.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 2 or np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return None
    m = default_bins(x.size) if bins is None else int(bins)
    ys = y[np.argsort(x, kind="stable")]
    mean = ys.mean()
    total = float(np.sum((ys - mean) ** 2))
    between = sum(g.size * (g.mean() - mean) ** 2 for g in np.array_split(ys, m))
    return float(between / total)


def adjusted_share(s1: float | None, n: int, bins: int) -> float | None:
    """The correlation ratio corrected for its sampling bias (Kelley's epsilon squared,
    Kelley 1935, "An unbiased correlation ratio measure", PNAS 21):
    ``1 - (1 - S1)(n - 1)/(n - m)``, about 0 for an input with no effect (where S1 is
    about ``(m - 1)/(n - 1)``); floored at 0.  None when S1 is, or ``n <= m``."""
    if s1 is None or n <= bins:
        return None
    return max(0.0, 1.0 - (1.0 - s1) * (n - 1) / (n - bins))


def _spearman(x: np.ndarray, y: np.ndarray) -> float | None:
    from scipy.stats import spearmanr

    if x.size < 3 or np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return None
    rho = float(spearmanr(x, y).statistic)
    return rho if math.isfinite(rho) else None


def drivers_of(X: np.ndarray, names: tuple[str, ...], y: np.ndarray) -> list[dict]:
    """Per toleranced field: ``spearman`` (rank correlation with ``y``) and
    ``first_order`` (:func:`first_order_index`) and ``first_order_adjusted``
    (:func:`adjusted_share`, its bias removed: the size of an effect, where
    ``first_order`` with :func:`driver_threshold` says whether there is one) over the
    samples where ``y`` is finite, ranked by ``first_order``, then ``|spearman|`` (None
    last)."""
    ok = np.isfinite(y)
    n_ok = int(np.count_nonzero(ok))
    rows = []
    for j, n in enumerate(names):
        x = X[ok, j]
        s1 = first_order_index(x, y[ok])
        rows.append({"name": n, "spearman": _spearman(x, y[ok]), "first_order": s1,
                     "first_order_adjusted": adjusted_share(s1, n_ok, default_bins(n_ok))})

    def key(r: dict) -> tuple:
        s1, rho = r["first_order"], r["spearman"]
        return (s1 is None, -(s1 or 0.0), -abs(rho or 0.0))

    return sorted(rows, key=key)
