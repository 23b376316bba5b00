"""The reproduction report: every generated region of the docs equals its regeneration from
the committed tables, a changed table cell shows, and the verdicts follow the page's rule."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from anticipate import report, stats
from anticipate.report import judge as judge_mod
from anticipate.report.claims import Claim, ReportError, load_claims

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"

ONE_READING = """
[[reading]]
id = "defaults"
label = "defaults"
study = "paper-100"
cell = "c00"
kind = "fresh"
headline = true

[[claim]]
id = "aaa-crash-free"
section = "§4.2"
text = "8 of 11 AAA champions never crash in 1000 epochs"
arch = "aaa"
test = "fraction"
paper_k = 8
paper_n = 11
paper_text = "8 of 11"
headline = true
"""

PAGE = """# a page

Prose stays as it is.

<!-- BEGIN report:headline -->
<!-- END report:headline -->

<!-- BEGIN report:paper-100/archs -->
<!-- END report:paper-100/archs -->
"""


def test_the_committed_docs_equal_their_regeneration():
    """`anticipate report --check` on the repository: every region of README.md and docs/
    as generated, every committed summary equal to its per-run rows."""
    assert report.check(ROOT) == []


def test_the_reproduction_page_states_the_rule_the_code_applies():
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    assert judge_mod.RULE in text
    assert "<!-- BEGIN report:claims -->" in text and "<!-- BEGIN report:fig5 -->" in text


@pytest.fixture()
def small_repo(tmp_path: Path) -> Path:
    """A copy of paper-100's tables, one page with two regions, and a one-reading claims
    file, the regions written."""
    shutil.copytree(RESULTS / "paper-100", tmp_path / "docs" / "results" / "paper-100")
    (tmp_path / "docs" / "page.md").write_text(PAGE, encoding="utf-8")
    (tmp_path / "claims.toml").write_text(ONE_READING, encoding="utf-8")
    changed = report.write(tmp_path, tmp_path / "claims.toml")
    assert changed == [tmp_path / "docs" / "page.md"]
    assert report.check(tmp_path, tmp_path / "claims.toml") == []
    return tmp_path


def _edit_cell(path: Path, row: int, column: str, value: str) -> None:
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    header = list(rows[0])
    rows[row][column] = value
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, header, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def test_a_written_region_holds_the_numbers_and_keeps_the_prose(small_repo: Path):
    text = (small_repo / "docs" / "page.md").read_text(encoding="utf-8")
    assert text.startswith("# a page\n\nProse stays as it is.\n")
    assert "19 of 100 = 0.19 [0.13, 0.28]: **outside** (Fisher p = 0.00048)" in text
    assert "| aaa | 100 | 19.5 [6, 66] |" in text


def test_one_changed_cell_of_results_csv_fails_the_check(small_repo: Path):
    """A crash-free champion made to crash once: its region and the committed summary both
    differ from the regeneration."""
    results = small_repo / "docs" / "results" / "paper-100" / "results.csv"
    with results.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    i = next(k for k, r in enumerate(rows) if r["arch"] == "aaa" and r["crash_free"] == "yes")
    _edit_cell(results, i, "crashes", "1")
    _edit_cell(results, i, "crash_free", "no")
    found = report.check(small_repo, small_repo / "claims.toml")
    assert any("page.md" in line and "report:headline" in line for line in found), found
    assert any("summary.csv" in line and "crash_free" in line for line in found), found


def test_one_changed_cell_of_a_summary_fails_the_check(small_repo: Path):
    summary = small_repo / "docs" / "results" / "paper-100" / "summary.csv"
    _edit_cell(summary, 0, "crashes_mean", "262.3")
    found = report.check(small_repo, small_repo / "claims.toml")
    assert found == [f"{summary}:2: crashes_mean is '262.3', its regeneration from the "
                     f"per-run tables gives 262.26"]
    with pytest.raises(ReportError, match="crashes_mean"):
        report.write(small_repo, small_repo / "claims.toml")


def test_a_hand_edit_inside_a_region_fails_the_check(small_repo: Path):
    page = small_repo / "docs" / "page.md"
    page.write_text(page.read_text(encoding="utf-8").replace("19.5 [6, 66]", "19 [6, 66]"),
                    encoding="utf-8")
    found = report.check(small_repo, small_repo / "claims.toml")
    assert found == [f"{page}: region report:paper-100/archs differ from their regeneration "
                     f"(run `anticipate report`)"]


def test_the_command_checks_and_refuses_in_one_line(small_repo: Path):
    cmd = [sys.executable, "-m", "anticipate.cli", "report", "--check", "--root", str(small_repo),
           "--claims", str(small_repo / "claims.toml")]
    ok = subprocess.run(cmd, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    summary = small_repo / "docs" / "results" / "paper-100" / "summary.csv"
    _edit_cell(summary, 1, "n", "99")
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and bad.stderr.startswith("error: ")


@pytest.mark.parametrize("text, message", [
    ('[[claim]]\nid = "x"\n', "missing key"),
    (ONE_READING.replace('test = "fraction"', 'test = "median"'), "test 'median' is not one"),
    (ONE_READING.replace('kind = "fresh"', 'kind = "pooled"'), "kind 'pooled'"),
    (ONE_READING.replace('paper_k = 8\n', ''), "needs 'paper_k'"),
    (ONE_READING.replace('id = "aaa-crash-free"', 'id = "defaults"'), "used twice"),
    (ONE_READING.replace('arch = "aaa"', 'arch = "aaa"\ncolour = "dark"'), "unknown key 'colour'"),
])
def test_a_bad_claims_file_is_one_line_naming_the_key(tmp_path: Path, text: str, message: str):
    path = tmp_path / "claims.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ReportError, match=message) as e:
        load_claims(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)


def test_an_unknown_region_and_an_unclosed_marker_are_refused(small_repo: Path):
    page = small_repo / "docs" / "page.md"
    page.write_text(PAGE + "<!-- BEGIN report:nothing -->\n<!-- END report:nothing -->\n",
                    encoding="utf-8")
    with pytest.raises(ReportError, match="unknown region report:nothing"):
        report.check(small_repo, small_repo / "claims.toml")
    page.write_text(PAGE + "<!-- BEGIN report:headline -->\n", encoding="utf-8")
    with pytest.raises(ReportError, match="has no END marker"):
        report.check(small_repo, small_repo / "claims.toml")


# ------------------------------------------------------------------ the verdict rule

def _claim(**kw) -> Claim:
    base = dict(id="c", section="§", text="t", arch="aaa", test="fraction", paper_text="p")
    return Claim(**{**base, **kw})


def test_a_fraction_is_inside_exactly_when_the_papers_value_is_in_the_wilson_ci():
    """The rule: inside iff the paper's k/n lies in our Wilson CI; outside gives Fisher p."""
    c = _claim(paper_k=8, paper_n=11)
    for k, n in [(16, 30), (19, 30), (19, 100), (30, 30), (0, 5)]:
        _, lo, hi = stats.wilson_ci(k, n)
        j = judge_mod._fraction(c, k, n)
        assert j.verdict == ("inside" if lo <= 8 / 11 <= hi else "outside")
        if j.verdict == "outside":
            assert f"Fisher p = {stats.fisher_exact(8, 11, k, n):.2g}" in j.text


def test_a_direction_holds_only_when_the_ci_is_on_the_papers_side():
    assert judge_mod._side(0.1, 0.5, 1) == "holds"
    assert judge_mod._side(-0.1, 0.5, 1) == "unclear"
    assert judge_mod._side(-0.5, -0.1, 1) == "contradicted"
    assert judge_mod._side(-0.5, -0.1, -1) == "holds"
    assert judge_mod._side(0.0, 0.0, 1) == "unclear"


def test_the_committed_claim_table_follows_the_rule():
    """Every fraction verdict of the claim table, recomputed by hand from summary.csv."""
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    with (RESULTS / "paper-100" / "summary.csv").open(newline="", encoding="utf-8") as f:
        aaa = next(r for r in csv.DictReader(f) if r["arch"] == "aaa")
    lo, hi = float(aaa["crash_free_lo"]), float(aaa["crash_free_hi"])
    assert not lo <= 8 / 11 <= hi
    assert f"{aaa['crash_free']} of {aaa['n']} = 0.19 [{lo:.2f}, {hi:.2f}]: **outside**" in text


# ------------------------------------------------------------------ the statistics it adds

def test_binomial_acceptance_of_8_of_11():
    """The fractions a two-sided exact test of 8 of 11 does not reject at 5 %: every grid
    point inside has p >= 0.05, the points just outside have p < 0.05."""
    lo, hi = stats.binomial_acceptance(8, 11)
    assert (round(lo, 2), round(hi, 2)) == (0.40, 0.92)
    assert stats.binomial_p(8, 11, lo) >= 0.05 and stats.binomial_p(8, 11, hi) >= 0.05
    assert stats.binomial_p(8, 11, lo - 1e-3) < 0.05 and stats.binomial_p(8, 11, hi + 1e-3) < 0.05


def test_the_paired_tests_beside_wilcoxon():
    from scipy import stats as sps

    x = np.array([3, 0, 0, 5, 2, 0, 7, 1, 0, 4], float)
    y = np.array([1, 0, 2, 0, 2, 0, 3, 0, 1, 0], float)
    assert stats.sign_test(x, y) == (5, 2, pytest.approx(sps.binomtest(5, 7).pvalue))
    assert stats.paired_wilcoxon_pratt(x, y)[1] == pytest.approx(
        sps.wilcoxon(x - y, zero_method="pratt").pvalue)
    assert stats.sign_test(x, x) == (0, 0, 1.0)
    assert stats.fisher_exact(8, 11, 16, 30) == pytest.approx(0.3092, abs=1e-4)


def test_the_statistic_of_n_resampled_runs():
    """A mean of 11 drawn from runs all equal to 400 is 400: p = 1 there and 0 elsewhere;
    the best of 11 of (0, 1000) is 0 nearly always."""
    x = np.full(30, 400.0)
    assert stats.resampled_statistic_p(x, 11, 400.0) == 1.0
    assert stats.resampled_statistic_p(x, 11, 401.0) == 0.0
    assert stats.resampled_statistic_interval([0.0, 1000.0], 11, np.min) == (0.0, 0.0)
    a = stats.resampled_statistic_p(np.arange(100.0), 11, 30.0, seed=3)
    assert a == stats.resampled_statistic_p(np.arange(100.0), 11, 30.0, seed=3)


# ------------------------------------------------------------------ how sure: plausibility

def test_the_plausibility_of_8_of_11_is_the_beta_binomial_predictive():
    """Under the defaults (19 of 100 crash-free AAA champions in paper-100), the probability
    of the paper's 8 of 11, by hand: C(11, 8) B(8 + 20, 3 + 82) / B(20, 82)."""
    from math import comb, exp, lgamma

    def log_beta(a: float, b: float) -> float:
        return lgamma(a) + lgamma(b) - lgamma(a + b)

    want = comb(11, 8) * exp(log_beta(8 + 20, 3 + 82) - log_beta(20, 82))
    assert stats.beta_binomial_pmf(8, 11, 19, 100) == pytest.approx(want, rel=1e-12)
    # no run to go on: the uniform prior's predictive, 1 / (n + 1)
    assert stats.beta_binomial_pmf(8, 8, 0, 0) == pytest.approx(1 / 9)
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    region = text.split("<!-- BEGIN report:plausibility -->")[1].split("<!-- END")[0]
    defaults = next(line for line in region.splitlines() if line.startswith("| defaults"))
    assert defaults.split(" | ")[1] == f"{want:.2g}"


def test_a_predictive_mean_is_certain_or_impossible_at_the_extremes():
    """Runs all at 400: a mean of 11 is 400, inside [350, 450] in every draw (probability 1)
    and never inside [500, 600] (the floor, 0.5 / draws); the same seed, the same bits."""
    x = np.full(30, 400.0)
    assert stats.predictive_mean_in(x, 11, 350, 450, 2000, seed=1) == 1.0
    assert stats.predictive_mean_in(x, 11, 500, 600, 2000, seed=1) == 0.5 / 2000
    y = np.arange(60.0) * 15
    assert stats.predictive_mean_in(y, 11, 350, 450, seed=4) == \
        stats.predictive_mean_in(y, 11, 350, 450, seed=4)
    # the Bayesian bootstrap adds the runs' own uncertainty: a mean of 11 falls outside
    # the central 95 % of the plain resampled means more often than 5 % of the time
    lo, hi = stats.resampled_statistic_interval(y, 11, seed=4)
    inside = stats.predictive_mean_in(y, 11, lo, hi, 20_000, seed=4)
    assert 0.80 < inside < 0.95


def test_the_race_region_lists_the_top_rung_best_first(tmp_path: Path):
    """A raced search's trials.csv: the counts per rung, the runs spent, and the top-rung
    trials best first with their Bayes factor against the reference."""
    from anticipate.report.race import race_region

    header = ("trial,controller.aaa_learning_rate,rung,runs,spent,aaa.crash_free_fraction,"
              "distance_at_5,distance_at_15,distance,log10_plausibility,log10_bayes_factor")
    rows = ["0,0.1,1,15,30,0.2,0.7,0.6,0.6,-5,0",
            "1,0.3,1,15,30,0.6,0.5,0.3,0.3,-3,2",
            "2,0.05,0,5,10,0.0,0.9,,0.9,,"]
    (tmp_path / "trials.csv").write_text("\n".join([header, *rows]) + "\n")
    text = race_region(tmp_path)
    assert text.startswith("3 trials, 70 runs spent; trials that reached each rung: "
                           "3 at 5 runs, 2 at 15 runs.")
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert table[1].startswith("| 1 | 0.3 | 0.6 | 0.3 | 1e+02 |")
    assert table[2].startswith("| 0 (defaults) | 0.1 | 0.2 | 0.6 | 1 |")
    assert len(table) == 3
