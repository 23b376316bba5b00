"""Tests of the many-run statistics of anticipate.protocol.stats (SPEC §4): bootstrap CIs of
medians,
Wilson CIs of fractions, Cliff's delta, the paired Wilcoxon test of learning vs frozen."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest
from scipy import stats as sps

from anticipate import stats as generic_stats
from anticipate.protocol.stats import (
    bootstrap_median_ci,
    cliffs_delta,
    cliffs_delta_ci,
    mann_whitney,
    paired_median_difference,
    paired_wilcoxon,
    wilson_ci,
)

Z95 = 1.959963984540054  # the 0.975 quantile of the standard normal


def wilson_by_formula(k, n, z=Z95):
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return p, centre - half, centre + half


def cliffs_by_double_loop(a, b):
    s = 0
    for x, y in itertools.product(a, b):
        s += (x > y) - (x < y)
    return s / (len(a) * len(b))


def crashes_like(rng, n):
    """Zero-inflated crash counts, as a study gives: ~40 % crash-free, the rest spread 1..1000."""
    free = rng.random(n) < 0.4
    return np.where(free, 0, rng.integers(1, 1000, n))


# ------------------------------------------------------------------------------------ Wilson

def test_wilson_by_hand_8_of_11():
    """The paper's 8 of 11 crash-free AAA runs: p = 0.7273, CI 0.4344-0.9025 (computed by
    hand: z² = 3.8415, centre = (8/11 + z²/22) / (1 + z²/11) = 0.66845, half-width
    z / (1 + z²/11) · √(8·3/11³ + z²/484) = 0.23409)."""
    p, lo, hi = wilson_ci(8, 11)
    assert p == pytest.approx(8 / 11)
    assert lo == pytest.approx(0.66845 - 0.23409, abs=1e-4)
    assert hi == pytest.approx(0.66845 + 0.23409, abs=1e-4)
    assert (p, lo, hi) == pytest.approx(wilson_by_formula(8, 11), rel=1e-12)


@pytest.mark.parametrize("k,n", [(0, 1), (0, 11), (11, 11), (1, 2), (3, 100), (50, 100),
                                 (97, 100), (1000, 1000)])
def test_wilson_matches_formula_and_edges(k, n):
    """Wilson by the formula for any k, n; at k = 0 the interval starts at 0, at k = n it ends
    at 1, and it is never empty and stays in [0, 1]."""
    p, lo, hi = wilson_ci(k, n)
    fp, flo, fhi = wilson_by_formula(k, n)
    assert p == fp
    assert lo == pytest.approx(flo, abs=1e-12) and hi == pytest.approx(fhi, abs=1e-12)
    assert 0.0 <= lo <= p <= hi <= 1.0 and hi > lo
    if k == 0:
        assert lo == 0.0
    if k == n:
        assert hi == 1.0


def test_wilson_level_and_errors():
    """A higher level widens the interval; n = 0 is all NaN; bad counts are errors."""
    _, lo90, hi90 = wilson_ci(8, 11, level=0.90)
    _, lo99, hi99 = wilson_ci(8, 11, level=0.99)
    assert lo99 < lo90 and hi99 > hi90
    assert all(math.isnan(v) for v in wilson_ci(0, 0))
    for k, n in ((12, 11), (-1, 5), (1.5, 3), (True, 3)):
        with pytest.raises(ValueError):
            wilson_ci(k, n)
    with pytest.raises(ValueError, match="level"):
        wilson_ci(1, 2, level=1.0)


# ------------------------------------------------------------------------- bootstrap median

def test_bootstrap_median_contains_median_and_is_deterministic():
    """The CI contains the sample median and lies in the data's range; the same input and
    seed give the same bits, another seed (usually) other bounds."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = crashes_like(rng, int(rng.integers(5, 60)))
        m, lo, hi = bootstrap_median_ci(x)
        assert m == np.median(x)
        assert x.min() <= lo <= m <= hi <= x.max()
        assert bootstrap_median_ci(x, seed=0) == (m, lo, hi)
    x = crashes_like(np.random.default_rng(4), 40)
    a = np.array(bootstrap_median_ci(x, seed=7))
    b = np.array(bootstrap_median_ci(x.copy(), seed=7))
    assert a.tobytes() == b.tobytes()


def test_bootstrap_median_matches_a_direct_percentile_bootstrap():
    """Against an independent computation: resample by hand with the same generator, take
    the medians' percentiles. The bounds agree to within one order statistic of x."""
    x = np.random.default_rng(5).normal(10, 3, 51)
    m, lo, hi = bootstrap_median_ci(x, n_resamples=20_000, seed=1)
    rng = np.random.default_rng(123)
    meds = np.median(x[rng.integers(0, x.size, (20_000, x.size))], axis=1)
    qlo, qhi = np.percentile(meds, [2.5, 97.5])
    xs = np.sort(x)
    step = np.diff(xs).max()
    assert abs(lo - qlo) <= step and abs(hi - qhi) <= step


def test_bootstrap_median_width_shrinks_with_n():
    """Quadrupling the sample roughly halves the CI (1/√n), and always narrows it here."""
    rng = np.random.default_rng(6)
    widths = []
    for n in (25, 100, 400, 1600):
        _, lo, hi = bootstrap_median_ci(rng.normal(0, 1, n), seed=0)
        widths.append(hi - lo)
    assert all(w1 < w0 for w0, w1 in itertools.pairwise(widths))
    assert widths[-1] < 0.25 * widths[0]


def test_bootstrap_median_edges():
    """No value: NaN; one value: no CI; a constant sample (every run crash-free): a point;
    a higher level gives a wider interval; infinite values are refused."""
    assert all(math.isnan(v) for v in bootstrap_median_ci([]))
    m, lo, hi = bootstrap_median_ci([4])
    assert m == 4 and math.isnan(lo) and math.isnan(hi)
    assert bootstrap_median_ci([0] * 30) == (0.0, 0.0, 0.0)
    x = crashes_like(np.random.default_rng(8), 60)
    _, lo80, hi80 = bootstrap_median_ci(x, level=0.8)
    _, lo99, hi99 = bootstrap_median_ci(x, level=0.99)
    assert lo99 <= lo80 and hi99 >= hi80 and (hi99 - lo99) > (hi80 - lo80)
    with pytest.raises(ValueError, match="finite"):
        bootstrap_median_ci([1, np.inf])
    with pytest.raises(ValueError, match="n_resamples"):
        bootstrap_median_ci([1, 2], n_resamples=0)


# ------------------------------------------------------------------------------ Cliff's delta

def test_cliffs_delta_by_hand_and_sign():
    """[3, 4] vs [1, 2, 3]: 5 pairs a > b, 1 tie, none a < b: 5/6. Positive when a is larger,
    antisymmetric, ±1 for separated samples, 0 for identical ones."""
    assert cliffs_delta([3, 4], [1, 2, 3]) == pytest.approx(5 / 6)
    assert cliffs_delta([1, 2, 3], [3, 4]) == pytest.approx(-5 / 6)
    assert cliffs_delta([10, 11], [0, 1, 2]) == 1.0
    assert cliffs_delta([0, 1], [5]) == -1.0
    assert cliffs_delta([1, 2, 2], [1, 2, 2]) == 0.0


def test_cliffs_delta_against_double_loop_and_mann_whitney():
    """Random zero-inflated samples: equal to the brute-force double loop, and to
    2 U / (n m) - 1 with U from Mann-Whitney; the vectorised bootstrap statistic agrees."""
    rng = np.random.default_rng(9)
    for _ in range(25):
        a = crashes_like(rng, int(rng.integers(1, 30)))
        b = crashes_like(rng, int(rng.integers(1, 30)))
        d = cliffs_delta(a, b)
        assert d == pytest.approx(cliffs_by_double_loop(a.tolist(), b.tolist()), abs=1e-12)
        if np.concatenate([a, b]).std() > 0:
            u, _ = mann_whitney(a, b)
            assert d == pytest.approx(2 * u / (a.size * b.size) - 1, abs=1e-12)
        vec = generic_stats._cliffs_delta_axis(np.stack([a, a]).astype(float),
                                              np.stack([b, b]).astype(float))
        assert vec.tolist() == [d, d]  # the same bits


def test_cliffs_delta_ci():
    """The CI contains delta and lies in [-1, 1]; deterministic for a seed; excludes 0 for
    clearly shifted samples and includes it for two orderings of one sample; NaN bounds
    below two values in a sample; constant samples give a point."""
    rng = np.random.default_rng(10)
    a, b = rng.normal(1.0, 1, 40), rng.normal(0.0, 1, 40)
    d, lo, hi = cliffs_delta_ci(a, b, seed=2)
    assert -1 <= lo <= d <= hi <= 1 and lo > 0
    assert np.array(cliffs_delta_ci(a, b, seed=2)).tobytes() == np.array((d, lo, hi)).tobytes()
    same = rng.normal(0, 1, 40)
    d0, lo0, hi0 = cliffs_delta_ci(same, rng.permutation(same), seed=2)  # one multiset
    assert d0 == 0.0 and lo0 < 0 < hi0
    dn, lon, hin = cliffs_delta_ci([1.0], [0.0, 2.0])
    assert dn == 0.0 and math.isnan(lon) and math.isnan(hin)
    assert cliffs_delta_ci([0, 0, 0], [0, 0]) == (0.0, 0.0, 0.0)
    assert cliffs_delta_ci([5, 6, 7], [0, 1, 2]) == (1.0, 1.0, 1.0)


# ---------------------------------------------------------------------------- paired Wilcoxon

def test_paired_wilcoxon_by_hand():
    """Differences 3, -1, 2, 4, 0, 5 (one zero, dropped): ranks of |d| = 3, 1, 2, 4, 5;
    W- = 1, W+ = 14, statistic min = 1; exact two-sided p = 2 · P(W <= 1) = 2 · 2/32 = 0.125."""
    learning = [3, 0, 2, 4, 7, 5]
    frozen = [0, 1, 0, 0, 7, 0]
    w, p = paired_wilcoxon(learning, frozen)
    assert w == 1.0
    assert p == pytest.approx(0.125)


def test_paired_wilcoxon_all_zero_and_scipy():
    """All differences zero (every champion crash-free either way): p = 1, no warning; otherwise
    exactly scipy's wilcoxon of the differences."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert paired_wilcoxon([0, 0, 0], [0, 0, 0]) == (0.0, 1.0)
        assert paired_wilcoxon([4, 2], [4, 2]) == (0.0, 1.0)
    rng = np.random.default_rng(11)
    x, y = crashes_like(rng, 30), crashes_like(rng, 30)
    ref = sps.wilcoxon(x - y)
    assert paired_wilcoxon(x, y) == (float(ref.statistic), float(ref.pvalue))
    with pytest.raises(ValueError, match="paired"):
        paired_wilcoxon([1, 2], [1])
    with pytest.raises(ValueError, match="at least one pair"):
        paired_wilcoxon([], [])


def test_paired_median_difference():
    """The median of learning - frozen per pair, with the bootstrap CI of those differences;
    negative when learning avoids crashes; all-zero differences give (0, 0, 0)."""
    learning = np.array([0, 0, 1, 2, 0, 3, 0, 1, 0, 0])
    frozen = np.array([5, 9, 4, 2, 7, 30, 0, 8, 6, 1])
    m, lo, hi = paired_median_difference(learning, frozen, seed=4)
    assert m == np.median(learning - frozen) == -5.5  # of -27 -9 -7 -7 -6 -5 -3 -1 0 0
    assert (m, lo, hi) == bootstrap_median_ci(learning - frozen, seed=4)
    assert lo <= m <= hi < 0
    assert paired_median_difference([0, 0, 0], [0, 0, 0]) == (0.0, 0.0, 0.0)
