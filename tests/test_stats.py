"""Tests of anticipate.protocol.stats: counts of long lives, the table, the test, crash rates."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from anticipate.protocol.stats import (
    CRASH,
    PAPER,
    PAPER_SOURCES,
    TARGET,
    TIMEOUT,
    architecture_table,
    crash_rate,
    crash_summary,
    crashes_per_1000,
    mann_whitney,
    per_run_rows,
    summary_markdown,
)

T, C, N = TARGET, CRASH, TIMEOUT  # N: neither target nor crash (a timeout)
OUTCOME = np.array(
    [
        [T, C, N, C, T, C],  # crashes at epochs 1, 3, 5
        [T, T, N, N, T, T],  # no crash
        [N, N, N, N, C, N],  # one crash, at epoch 4
    ],
    dtype=np.int8,
)
STEP = np.array(
    [
        [100, 3, 500, 40, 300, 5],
        [10, 20, 500, 500, 30, 40],
        [500, 500, 500, 500, 1, 500],
    ]
)
COLOUR = np.array([0, 0, 1, 1, 0, 0], dtype=np.int8)  # dark, dark, white, white, dark, dark


def test_codes():
    """Outcome codes are TIMEOUT 0, TARGET 1, CRASH 2 (as anticipate.kernel)."""
    assert (TIMEOUT, TARGET, CRASH) == (0, 1, 2)


def test_crash_summary_counts_by_hand():
    """Counts, first crash epoch, per-colour crashes, start crashes and crash-free flags match
    the hand-made arrays."""
    s = crash_summary(OUTCOME, colour=COLOUR, start_crash_steps=5, step=STEP)
    assert s["n_runs"] == 3 and s["n_epochs"] == 6
    assert s["crashes"].tolist() == [3, 0, 1]
    assert s["targets"].tolist() == [2, 4, 0]
    assert s["timeouts"].tolist() == [1, 2, 5]
    assert s["first_crash_epoch"] == [1, None, 4]
    assert s["crash_free"].tolist() == [False, True, False]
    # run 0 crashes at epochs 1 (dark), 3 (white), 5 (dark); run 2 at epoch 4 (dark)
    assert s["crashes_dark"].tolist() == [2, 0, 1]
    assert s["crashes_white"].tolist() == [1, 0, 0]
    # crash steps: run 0 -> 3, 40, 5 (two <= 5); run 2 -> 1
    assert s["start_crashes"].tolist() == [2, 0, 1]
    np.testing.assert_allclose(s["crashes_per_1000"], [500.0, 0.0, 1000.0 / 6])
    np.testing.assert_allclose(s["target_rate"], [2 / 6, 4 / 6, 0.0])
    np.testing.assert_allclose(s["mean_target_step"], [200.0, 25.0, np.nan])


def test_crash_summary_without_colour_or_step_and_per_run_colour():
    """Without colour/step those entries are None; a colour[run, epoch] array works too."""
    s = crash_summary(OUTCOME)
    assert s["crashes_dark"] is None and s["start_crashes"] is None
    col2 = np.tile(COLOUR, (3, 1))
    col2[0] = 1  # run 0 all white
    s2 = crash_summary(OUTCOME, colour=col2)
    assert s2["crashes_white"].tolist() == [3, 0, 0]
    assert s2["crashes_dark"].tolist() == [0, 0, 1]


def test_crash_summary_one_run_and_bad_input():
    """A 1-D outcome is one run; bad codes or shapes raise ValueError."""
    s = crash_summary(OUTCOME[0])
    assert s["n_runs"] == 1 and s["crashes"].tolist() == [3]
    with pytest.raises(ValueError, match="codes"):
        crash_summary(np.array([0, 3, 1]))
    with pytest.raises(ValueError, match="colour"):
        crash_summary(OUTCOME, colour=np.zeros(5))


def test_per_run_rows():
    """per_run_rows gives one plain dict per run with python scalars, for a CSV."""
    rows = per_run_rows(crash_summary(OUTCOME, colour=COLOUR, step=STEP))
    assert [r["run"] for r in rows] == [0, 1, 2]
    assert rows[1]["crashes"] == 0 and rows[1]["first_crash_epoch"] is None
    assert type(rows[0]["crashes"]) is int and type(rows[0]["crash_free"]) is bool


def test_crashes_per_1000():
    """crashes_per_1000 scales each run's crashes to 1000 epochs."""
    out = np.zeros((2, 2000), dtype=np.int8)
    out[0, :284] = CRASH
    assert crashes_per_1000(out).tolist() == [142.0, 0.0]


def test_architecture_table():
    """Rows hold mean, median, min, max, crash-free runs and n runs, in the input order."""
    rows = architecture_table({"autoteaching": [400, 142, 600, 300], "aaa": [0, 0, 7]})
    assert [r["architecture"] for r in rows] == ["autoteaching", "aaa"]
    at, aaa = rows
    assert at == {"architecture": "autoteaching", "n_runs": 4, "mean": 360.5, "median": 350.0,
                  "min": 142.0, "max": 600.0, "crash_free_runs": 0}
    assert aaa["crash_free_runs"] == 2 and aaa["median"] == 0.0 and aaa["n_runs"] == 3
    empty = architecture_table({"none": []})[0]
    assert empty["n_runs"] == 0 and math.isnan(empty["mean"])


def test_mann_whitney_hand_computed():
    """U counts the pairs with a > b (ties one half): a=[1,3,5], b=[2,4] gives U = 0+1+1+2 = 3
    (pairs (3,2), (5,2), (5,4)); fully separated samples of 3 give U = 0 and the exact
    two-sided p = 2/C(6,3) = 0.1."""
    u, p = mann_whitney([1, 3, 5], [2, 4])
    assert u == 3.0 and 0.0 < p <= 1.0
    u, p = mann_whitney([1, 2, 3], [4, 5, 6])
    assert u == 0.0 and p == pytest.approx(0.1)
    u, _ = mann_whitney([1, 2, 2], [2, 3])  # pairs: (2,2) twice count 1/2 each -> 1.0
    assert u == 1.0


def test_mann_whitney_all_equal_no_warning():
    """All-equal samples (e.g. every run crash-free) give p = 1.0, U = n_a n_b / 2, no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert mann_whitney(np.zeros(11), np.zeros(11)) == (60.5, 1.0)
        assert mann_whitney([3], [3, 3]) == (1.0, 1.0)
    with pytest.raises(ValueError):
        mann_whitney([], [1])


def test_mann_whitney_symmetry():
    """U_a + U_b = n_a n_b and the two-sided p does not depend on the order."""
    rng = np.random.default_rng(1)
    a, b = rng.integers(0, 50, 11), rng.integers(0, 60, 11)
    ua, pa = mann_whitney(a, b)
    ub, pb = mann_whitney(b, a)
    assert ua + ub == 121 and pa == pytest.approx(pb)


def test_crash_rate_windows():
    """crash_rate is the fraction of crashes per window, averaged over runs; a shorter last
    window is divided by its own length."""
    out = np.zeros((2, 10), dtype=np.int8)
    out[0, [0, 1, 5]] = CRASH  # windows of 4: [2/4, 1/4, 0/2]
    out[1, [9]] = CRASH  #                      [0,   0,   1/2]
    np.testing.assert_allclose(crash_rate(out, 4), [0.25, 0.125, 0.25])
    np.testing.assert_allclose(crash_rate(out[0], 5), [0.4, 0.2])
    assert crash_rate(out, 100).shape == (1,)
    with pytest.raises(ValueError):
        crash_rate(out, 0)


def test_crash_rate_fig5_shape():
    """1000 epochs in windows of 100 give 10 windows whose mean is the overall crash fraction."""
    rng = np.random.default_rng(0)
    out = rng.choice([0, 1, 2], size=(11, 1000)).astype(np.int8)
    r = crash_rate(out, 100)
    assert r.shape == (10,)
    assert r.mean() == pytest.approx((out == CRASH).mean())


def test_paper_numbers():
    """PAPER holds the paper's numbers (§2.2, §2.3, §4.2), each with its source."""
    assert PAPER["autoteaching_crashes_per_1000_mean"] == 400
    assert PAPER["autoteaching_best_crashes_per_1000"] == 142
    assert PAPER["aaa_crash_free_runs"] == 8 and PAPER["n_runs"] == 11
    assert PAPER["aaa_crashing_runs"] == 3 and PAPER["aaa_crash_colour"] == "dark"
    assert PAPER["aaa_crash_onset_epochs"] == (700, 800)
    assert PAPER["aaa_crash_free_long_epochs"] == 50000
    assert PAPER["online_fitness_plateau"] == 2500
    assert set(PAPER_SOURCES) == set(PAPER)


def test_summary_markdown():
    """The summary has our table beside the paper's numbers, the test, the config hash and the
    figures with captions."""
    rows = architecture_table({"autoteaching": [400, 142, 600], "aaa": [0, 0, 7],
                               "aaa (frozen)": [5, 9, 1]})
    md = summary_markdown(rows, 0.0123, "cafe1234", {"figures/fig5.png": "Fig. 5: crash rate"},
                          u_statistic=9.0, online_plateau={"aaa": 2410.0})
    assert md.endswith("\n")
    assert "`cafe1234`" in md
    assert "| autoteaching | 3 | 380.7 | 400 | 142 | 600 | 0 of 3 |" in md
    assert "| aaa | 3 | 2.3 | 0 | 0 | 7 | 2 of 3 |" in md
    assert "| aaa (frozen) | 3 |" in md and md.count("(§4.2)") >= 2
    assert "U = 9, p = 0.012" in md
    assert "8 of 11 (§4.2)" in md and "≈400 (§2.3)" in md and "≈2500 plateau (§2.2)" in md
    assert "![Fig. 5: crash rate](figures/fig5.png)" in md
    md2 = summary_markdown(rows, None, "x", n_epochs=2000)
    assert "p = —" in md2 and "in 2000 epochs" in md2 and "## Figures" not in md2
    assert "| auto-teaching: mean crashes per 1000 epochs | 190.3 |" in md2
