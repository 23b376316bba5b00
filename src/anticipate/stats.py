"""Statistics for many-run studies, on plain arrays of per-run values.

A leaf of the package (numpy and scipy only): the studies, the protocol's summaries, the
calibration and the reproduction report all draw their intervals and tests from here, so a
CI or a p-value means the same on every page.

* Intervals: :func:`bootstrap_median_ci`, :func:`bootstrap_mean_ci` (percentile bootstrap,
  seeded), :func:`wilson_ci` (a fraction), :func:`cliffs_delta_ci` (an effect size).
* Two samples: :func:`mann_whitney` with :func:`cliffs_delta` beside it, :func:`fisher_exact`
  for two fractions.
* Paired samples (learning on vs frozen, crashes after a switch vs at the end of a life):
  :func:`paired_wilcoxon` (zero differences dropped, scipy's ``"wilcox"`` handling),
  :func:`paired_wilcoxon_pratt` (zeros kept in the ranking, Pratt 1959), :func:`sign_test`,
  :func:`paired_median_difference`.
* A small study against ours: :func:`binomial_p` (the two-sided probability of ``k`` of
  ``n`` at a fraction), :func:`binomial_acceptance` (the fractions a test at ``n`` would not
  reject), :func:`resampled_statistic_p` (where a statistic of ``n`` runs, such as the mean
  of 11, falls among the same statistic of ``n`` runs drawn from ours).
* How plausible a small study's observation is under ours (the probability of the very
  data, not a tail): :func:`beta_binomial_pmf` (``k`` of ``n`` under a fraction known from
  ``x`` of ``m``), :func:`predictive_mean_in` (a mean of ``n`` runs inside an interval, under
  ours and its uncertainty: the Bayesian bootstrap).

Every bootstrap takes a ``seed``: the same input and seed give the same bits.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "BOOTSTRAP_BATCH",
    "beta_binomial_pmf",
    "binomial_acceptance",
    "binomial_p",
    "bootstrap_mean_ci",
    "bootstrap_median_ci",
    "cliffs_delta",
    "cliffs_delta_ci",
    "fisher_exact",
    "mann_whitney",
    "paired_median_difference",
    "paired_wilcoxon",
    "paired_wilcoxon_pratt",
    "predictive_mean_in",
    "resampled_statistic_interval",
    "resampled_statistic_p",
    "sign_test",
    "wilson_ci",
]


def _sps():
    """scipy.stats, imported when a test needs it (1.5 s): not by every worker and command
    that only counts crashes."""
    from scipy import stats

    return stats


def mann_whitney(a, b) -> tuple[float, float]:
    """Two-sided Mann-Whitney U test of ``a`` against ``b``: ``(U, p)``.

    ``U`` is the statistic of ``a`` (the number of pairs with a > b, ties counting one half),
    as :func:`scipy.stats.mannwhitneyu` returns it. When all values of both samples are equal
    (e.g. every run crash-free) the samples are indistinguishable: ``(n_a * n_b / 2, 1.0)``,
    without scipy's zero-variance warning.
    """
    x = np.asarray(a, dtype=float).ravel()
    y = np.asarray(b, dtype=float).ravel()
    if x.size == 0 or y.size == 0:
        raise ValueError("mann_whitney needs at least one value in each sample")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ValueError("mann_whitney needs finite values")
    both = np.concatenate([x, y])
    if (both == both[0]).all():
        return x.size * y.size / 2.0, 1.0
    res = _sps().mannwhitneyu(x, y, alternative="two-sided")
    return float(res.statistic), float(res.pvalue)




#
# The bootstrap CIs below are *percentile* intervals (scipy.stats.bootstrap, method
# "percentile"), not BCa. Crash counts are discrete and zero-inflated (a good architecture
# leaves many runs at exactly 0): the median is a non-smooth statistic whose jackknife
# acceleration, which BCa needs, is unstable, and BCa is undefined (NaN, with a warning) as soon
# as the jackknife values are all equal, e.g. most runs crash-free. A percentile interval is
# always defined, lies within the range of the data, and is invariant under monotone
# transformations; its price is some under-coverage at small n (about 11 runs), which a study
# of 30-100 runs per cell keeps small.

#: resamples drawn per batch of a bootstrap (memory stays ~batch * n values; fixed, so the
#: draws, hence the bits of a CI, never depend on the machine)
BOOTSTRAP_BATCH = 1000


def _sample(name: str, x) -> np.ndarray:
    v = np.asarray(x, dtype=float).ravel()
    if not np.isfinite(v).all():
        raise ValueError(f"{name} must hold finite values")
    return v


def _check_level(level: float, n_resamples: int) -> None:
    if not 0.0 < float(level) < 1.0:
        raise ValueError(f"level must lie strictly between 0 and 1, got {level!r}")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) \
            or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive integer, got {n_resamples!r}")


def _percentile_bootstrap(samples: tuple[np.ndarray, ...], statistic, level: float,
                          n_resamples: int, seed) -> tuple[float, float]:
    res = _sps().bootstrap(samples, statistic, n_resamples=int(n_resamples),
                         batch=BOOTSTRAP_BATCH, vectorized=True, paired=False, axis=-1,
                         confidence_level=float(level), method="percentile",
                         rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _bootstrap_ci(x, statistic, level: float, n_resamples: int,
                  seed) -> tuple[float, float, float]:
    """``statistic`` of ``x`` and its percentile bootstrap CI, with the edge cases of
    :func:`bootstrap_median_ci` (no sample, one value, all values equal)."""
    _check_level(level, n_resamples)
    v = _sample("x", x)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    centre = float(statistic(v))
    if v.size == 1:
        return centre, math.nan, math.nan
    if (v == v[0]).all():
        return centre, centre, centre
    lo, hi = _percentile_bootstrap((v,), statistic, level, n_resamples, seed)
    return centre, lo, hi


def bootstrap_median_ci(x, level: float = 0.95, n_resamples: int = 10_000,
                        seed=0) -> tuple[float, float, float]:
    """The median of ``x`` and its percentile bootstrap CI: ``(median, lo, hi)``.

    ``n_resamples`` resamples of ``x`` (with replacement, same size) drawn from
    ``np.random.default_rng(seed)`` (``seed``: anything ``default_rng`` accepts); ``lo`` and
    ``hi`` are the ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles of their medians.
    Percentile, not BCa: see the comment above :data:`BOOTSTRAP_BATCH`. Deterministic: the
    same values in the same order with the same seed give the same bits.

    No sample, no median: ``(nan, nan, nan)``; one value: ``(x, nan, nan)`` (one run says
    nothing about the spread); all values equal: ``(v, v, v)``.

    >>> bootstrap_median_ci([0, 0, 0])
    (0.0, 0.0, 0.0)
    """
    return _bootstrap_ci(x, np.median, level, n_resamples, seed)


def bootstrap_mean_ci(x, level: float = 0.95, n_resamples: int = 10_000,
                      seed=0) -> tuple[float, float, float]:
    """The mean of ``x`` and its percentile bootstrap CI: ``(mean, lo, hi)``, drawn as
    :func:`bootstrap_median_ci` draws its resamples (and with its edge cases: no sample
    ``nan`` thrice, one value ``(x, nan, nan)``, all equal ``(v, v, v)``).  The paper reports
    means (auto-teaching's "about 400 crashes", the on-line best fitness).

    >>> bootstrap_mean_ci([2, 2])
    (2.0, 2.0, 2.0)
    """
    return _bootstrap_ci(x, np.mean, level, n_resamples, seed)


def wilson_ci(k: int, n: int, level: float = 0.95) -> tuple[float, float, float]:
    """The fraction ``k / n`` and its Wilson score interval: ``(p, lo, hi)``.

    With ``z`` the ``(1 + level) / 2`` normal quantile, the interval is
    ``(p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` (Wilson 1927), as
    :meth:`scipy.stats.binomtest(k, n).proportion_ci(level, "wilson")
    <scipy.stats._result_classes.BinomTestResult.proportion_ci>` computes it. Unlike the
    normal (Wald) interval it stays inside [0, 1] and is not empty at ``k = 0`` or ``k = n``
    (the paper's 8 of 11 crash-free AAA runs: 0.727, CI 0.434-0.903). ``n = 0``: all NaN.

    >>> [round(v, 4) for v in wilson_ci(8, 11)]
    [0.7273, 0.4344, 0.9025]
    """
    for name, v in (("k", k), ("n", n)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
    if k > n:
        raise ValueError(f"k must be at most n, got k={k}, n={n}")
    _check_level(level, 1)
    if n == 0:
        return math.nan, math.nan, math.nan
    ci = _sps().binomtest(int(k), int(n)).proportion_ci(float(level), method="wilson")
    return k / n, float(ci.low), float(ci.high)


def cliffs_delta(a, b) -> float:
    """Cliff's delta of ``a`` against ``b``: ``P(a > b) - P(a < b)`` over all pairs, in [-1, 1].

    Positive: values of ``a`` tend to be larger than values of ``b`` (for crashes: ``a``
    crashes more); 0: neither tends to be larger; ±1: every pair is ordered the same way. It is
    the effect size of :func:`mann_whitney`: ``delta = 2 U / (n_a n_b) - 1``.

    >>> cliffs_delta([3, 4], [1, 2, 3])
    0.8333333333333334
    """
    x, y = _sample("a", a), _sample("b", b)
    if x.size == 0 or y.size == 0:
        raise ValueError("cliffs_delta needs at least one value in each sample")
    ys = np.sort(y)
    below = np.searchsorted(ys, x, side="left")  # values of b smaller than each a
    above = y.size - np.searchsorted(ys, x, side="right")  # values of b larger
    return float((below.sum() - above.sum()) / (x.size * y.size))


def _cliffs_delta_axis(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """Cliff's delta along ``axis`` from the mid-ranks of both samples (vectorised for the
    bootstrap): ``(2 U - n m) / (n m)``, ``U = R_a - n (n + 1) / 2``. The numerator is a
    whole number computed exactly (mid-ranks are halves), so the value has the bits of
    :func:`cliffs_delta`'s ``(#(a > b) - #(a < b)) / (n m)``."""
    a, b = np.moveaxis(a, axis, -1), np.moveaxis(b, axis, -1)
    n, m = a.shape[-1], b.shape[-1]
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    both = np.concatenate([np.broadcast_to(a, (*shape, n)), np.broadcast_to(b, (*shape, m))],
                          axis=-1)
    ranks_a = _sps().rankdata(both, axis=-1)[..., :n].sum(axis=-1)
    return (2.0 * ranks_a - n * (n + 1) - n * m) / (n * m)


def cliffs_delta_ci(a, b, level: float = 0.95, n_resamples: int = 10_000,
                    seed=0) -> tuple[float, float, float]:
    """Cliff's delta of ``a`` against ``b`` (sign as :func:`cliffs_delta`) and its percentile
    bootstrap CI: ``(delta, lo, hi)``.

    Each resample draws ``a`` and ``b`` independently, with replacement (two independent
    samples, as the architectures' runs are). A CI that excludes 0 says one sample tends to
    be larger. Fewer than 2 values in a sample: the CI is NaN; both samples one constant
    value: ``(0, 0, 0)``.
    """
    _check_level(level, n_resamples)
    x, y = _sample("a", a), _sample("b", b)
    delta = cliffs_delta(x, y)
    if x.size < 2 or y.size < 2:
        return delta, math.nan, math.nan
    both = np.concatenate([x, y])
    if (both == both[0]).all():
        return delta, delta, delta
    lo, hi = _percentile_bootstrap((x, y), _cliffs_delta_axis, level, n_resamples, seed)
    return delta, lo, hi


def _paired(x, y) -> np.ndarray:
    u, v = _sample("x", x), _sample("y", y)
    if u.shape != v.shape:
        raise ValueError(f"x and y must be paired (same length), got {u.size} and {v.size}")
    if u.size == 0:
        raise ValueError("a paired test needs at least one pair")
    return u - v


def paired_wilcoxon(x, y) -> tuple[float, float]:
    """Two-sided Wilcoxon signed-rank test of the pairs ``(x[i], y[i])``: ``(statistic, p)``.

    For a study: ``x`` the crashes of each champion with learning on, ``y`` the crashes of the
    same champion in the same lives with learning frozen. Zero differences are dropped (the
    ``"wilcox"`` zero method, scipy's default); ``statistic`` is the smaller of the signed
    rank sums, as :func:`scipy.stats.wilcoxon` returns it. When every difference is zero
    (e.g. every champion crash-free either way) learning changes nothing: ``(0.0, 1.0)``,
    where scipy would divide by zero.
    """
    d = _paired(x, y)
    if (d == 0).all():
        return 0.0, 1.0
    res = _sps().wilcoxon(d, zero_method="wilcox", alternative="two-sided")
    return float(res.statistic), float(res.pvalue)


def paired_median_difference(x, y, level: float = 0.95, n_resamples: int = 10_000,
                             seed=0) -> tuple[float, float, float]:
    """The median of the paired differences ``x[i] - y[i]`` with its percentile bootstrap CI
    (:func:`bootstrap_median_ci` of the differences: resampling differences is resampling
    pairs). For learning (``x``) vs frozen (``y``) crashes, negative: learning avoids crashes.
    All differences zero: ``(0, 0, 0)``."""
    return bootstrap_median_ci(_paired(x, y), level, n_resamples, seed)



def paired_wilcoxon_pratt(x, y) -> tuple[float, float]:
    """Two-sided Wilcoxon signed-rank test of the pairs with Pratt's handling of zero
    differences: the zeros are ranked with the others, then their ranks dropped (Pratt 1959),
    so many ties at zero (runs that never crash either way) weigh in the ranking instead of
    vanishing. ``(statistic, p)``; every difference zero: ``(0.0, 1.0)``."""
    d = _paired(x, y)
    if (d == 0).all():
        return 0.0, 1.0
    res = _sps().wilcoxon(d, zero_method="pratt", alternative="two-sided")
    return float(res.statistic), float(res.pvalue)


def sign_test(x, y) -> tuple[int, int, float]:
    """Two-sided sign test of the pairs: ``(n_up, n_down, p)``, with ``n_up`` the pairs with
    ``x > y``, ``n_down`` those with ``x < y`` (ties dropped) and ``p`` the exact binomial
    probability at one half. No untied pair: ``(0, 0, 1.0)``."""
    d = _paired(x, y)
    up, down = int((d > 0).sum()), int((d < 0).sum())
    if up + down == 0:
        return 0, 0, 1.0
    return up, down, float(_sps().binomtest(up, up + down, 0.5).pvalue)


def fisher_exact(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher exact p that ``k1`` of ``n1`` and ``k2`` of ``n2`` come from one
    fraction (e.g. the paper's 8 of 11 crash-free champions against our k of n)."""
    for name, (k, n) in (("first", (k1, n1)), ("second", (k2, n2))):
        if not 0 <= k <= n:
            raise ValueError(f"the {name} fraction must have 0 <= k <= n, got {k} of {n}")
    if n1 == 0 or n2 == 0:
        return math.nan
    table = [[k1, n1 - k1], [k2, n2 - k2]]
    return float(_sps().fisher_exact(table, alternative="two-sided").pvalue)


def binomial_p(k: int, n: int, fraction: float) -> float:
    """Two-sided exact binomial probability of ``k`` of ``n`` when the true fraction is
    ``fraction`` (scipy's ``binomtest``: outcomes no more likely than ``k`` summed). How
    likely the paper's own count is under our estimate, taking our estimate as exact."""
    if not 0 <= k <= n or n == 0:
        raise ValueError(f"binomial_p needs 0 <= k <= n and n > 0, got {k} of {n}")
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"fraction must lie in [0, 1], got {fraction!r}")
    return float(_sps().binomtest(int(k), int(n), float(fraction)).pvalue)


def binomial_acceptance(k: int, n: int, level: float = 0.95,
                        grid: int = 10_001) -> tuple[float, float]:
    """The fractions that a two-sided exact binomial test of ``k`` of ``n`` does not reject at
    ``1 - level``: the smallest and largest ``f`` on a grid of ``grid`` points in [0, 1] with
    :func:`binomial_p` ``(k, n, f) >= 1 - level``. What ``n`` runs can and cannot tell apart:
    the paper's 8 of 11 does not reject any fraction from about 0.39 to 0.94."""
    if not 0 <= k <= n or n == 0:
        raise ValueError(f"binomial_acceptance needs 0 <= k <= n and n > 0, got {k} of {n}")
    alpha = 1.0 - float(level)
    f = np.linspace(0.0, 1.0, int(grid))
    # binomtest's two-sided p at every f at once: the outcomes no more likely than k, summed
    pmf = _sps().binom.pmf(np.arange(n + 1)[None, :], n, f[:, None])
    p = np.where(pmf <= pmf[:, [k]] * (1 + 1e-7), pmf, 0.0).sum(axis=1)
    keep = f[np.minimum(p, 1.0) >= alpha]
    return (float(keep.min()), float(keep.max())) if keep.size else (math.nan, math.nan)


def _resampled(x, n: int, statistic, n_resamples: int, seed) -> np.ndarray:
    v = _sample("x", x)
    if v.size == 0:
        raise ValueError("a resampled statistic needs at least one value")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    _check_level(0.5, n_resamples)
    rng = np.random.default_rng(seed)
    return statistic(rng.choice(v, size=(int(n_resamples), int(n)), replace=True), axis=1)


def resampled_statistic_p(x, n: int, observed: float, statistic=np.mean,
                          n_resamples: int = 10_000, seed=0) -> float:
    """Two-sided probability of ``observed`` as ``statistic`` of ``n`` runs drawn from ours.

    ``n_resamples`` sets of ``n`` values drawn with replacement from ``x`` give the sampling
    distribution of ``statistic`` (``np.mean``, ``np.min``: anything with an ``axis``) for a
    study of ``n`` runs under our reading; the result is ``2 min(P(s <= observed),
    P(s >= observed))``, capped at 1. The paper's mean of 11 champions against ours."""
    s = _resampled(x, n, statistic, n_resamples, seed)
    lower = float((s <= observed).mean())
    upper = float((s >= observed).mean())
    return min(1.0, 2.0 * min(lower, upper))


def resampled_statistic_interval(x, n: int, statistic=np.mean, level: float = 0.95,
                                 n_resamples: int = 10_000, seed=0) -> tuple[float, float]:
    """The central ``level`` interval of ``statistic`` of ``n`` runs drawn from ours (as
    :func:`resampled_statistic_p` draws them): the values a study of ``n`` runs under our
    reading would give 95 % of the time, e.g. the best of 11 champions."""
    _check_level(level, n_resamples)
    s = _resampled(x, n, statistic, n_resamples, seed)
    lo, hi = np.quantile(s, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def beta_binomial_pmf(k: int, n: int, x: int, m: int, prior: tuple[float, float] = (1.0, 1.0),
                      ) -> float:
    """The probability of exactly ``k`` of ``n`` when our study saw ``x`` of ``m``.

    The fraction's posterior after ``x`` of ``m`` is Beta(a + x, b + m - x) from the prior
    Beta(a, b) (uniform by default), and ``k`` of ``n`` is its beta-binomial predictive: the
    binomial averaged over what the fraction may be, so a fraction known from few runs gives
    a flatter answer than its point estimate would."""
    for name, v in (("k", k), ("n", n), ("x", x), ("m", m)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be a whole number >= 0, got {v!r}")
    if k > n or x > m:
        raise ValueError(f"k <= n and x <= m, got {k} of {n} and {x} of {m}")
    a, b = prior
    if not (a > 0 and b > 0):
        raise ValueError(f"the prior's a and b must be > 0, got {prior!r}")
    return float(_sps().betabinom.pmf(k, n, a + x, b + m - x))


def predictive_mean_in(x, n: int, low: float, high: float, n_draws: int = 20_000,
                       seed=0) -> float:
    """The probability that the mean of ``n`` new runs falls in ``[low, high]`` under ours.

    Ours is the values ``x`` of our runs, with their uncertainty: each draw takes Dirichlet(1,
    ..., 1) weights over our runs (Rubin's Bayesian bootstrap: a distribution our runs could
    have come from), then ``n`` runs from those weights, and their mean.  The answer is the
    share of ``n_draws`` draws whose mean is in the interval, floored at ``0.5 / n_draws`` so
    that no observation is impossible (the draws cannot tell apart what they never saw)."""
    v = _sample("x", x)
    if v.size == 0:
        raise ValueError("a predictive mean needs at least one value")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if not low <= high:
        raise ValueError(f"low <= high, got [{low}, {high}]")
    _check_level(0.5, n_draws)
    rng = np.random.default_rng(seed)
    hits = 0
    for start in range(0, int(n_draws), BOOTSTRAP_BATCH):
        size = min(BOOTSTRAP_BATCH, int(n_draws) - start)
        w = rng.dirichlet(np.ones(v.size), size=size)
        cum = np.cumsum(w, axis=1)
        cum[:, -1] = 1.0
        u = rng.random((size, int(n)))
        idx = np.stack([np.searchsorted(c, r, side="right") for c, r in zip(cum, u, strict=True)])
        means = v[np.minimum(idx, v.size - 1)].mean(axis=1)
        hits += int(((means >= low) & (means <= high)).sum())
    return max(hits / int(n_draws), 0.5 / int(n_draws))
