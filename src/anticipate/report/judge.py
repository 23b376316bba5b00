"""One verdict rule, applied to every claim under every reading.

:data:`RULE` is the rule in words; the reproduction page prints it from here, so the page
states the rule the code applies:

* a number the paper gives (a fraction, a mean, a best run) is **inside** when it lies in our
  95 % interval and **outside** when it does not; an outside verdict gives the two-sided p
  of the paper's own data under our reading, and what the paper's n cannot tell apart;
* a direction the paper claims (learning causes the crashes, AAA crashes less, the crashes
  fall) **holds** when our 95 % CI of the effect lies on the paper's side of zero, is
  **contradicted** when it lies on the other side, and is **unclear** when it holds zero.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from anticipate import stats
from anticipate.fmt import MISSING, ci, fraction, num, p_value, signed
from anticipate.report.claims import Claim
from anticipate.report.tables import StoredStudy
from anticipate.studies.tables import LEVEL, N_RESAMPLES

__all__ = ["RULE", "Judgement", "judge", "paper_cell"]

INSIDE, OUTSIDE = "inside", "outside"
HOLDS, UNCLEAR, CONTRADICTED = "holds", "unclear", "contradicted"

RULE = (
    "**The verdict rule.** A number the paper gives (a fraction, a mean, its best run) is "
    "**inside** when it lies in our 95 % interval and **outside** when it does not. An "
    "outside verdict gives p: the two-sided probability of the paper's own data under our "
    "reading (a fraction: Fisher's exact test of the paper's k of n against ours; a mean or "
    "a best run of the paper's n runs: where it falls among the same statistic of n runs "
    "drawn from ours). A direction the paper claims **holds** when our 95 % CI of the "
    "effect lies on the paper's side of zero, is **contradicted** when it lies on the other "
    "side, and is **unclear** when it holds zero. CIs: Wilson for fractions, percentile "
    "bootstrap (10,000 resamples, seeded) for means, medians, paired differences and "
    "Cliff's δ. A cell chosen as the best of several is shown apart, marked in-sample, and "
    "never pooled with the fresh seeds that judge it."
)


#: the columns of a study's summary row that hold each statistic's mean and its CI
MEAN_COLUMNS = {
    "crashes": ("crashes_mean", "crashes_mean_lo", "crashes_mean_hi"),
    "online_best": ("online_best_mean", "online_best_lo", "online_best_hi"),
}


@dataclass(frozen=True)
class Judgement:
    """One claim under one reading: the text of its cell, and the verdict (None: no data)."""

    text: str
    verdict: str | None = None


def _seed(*coords: str) -> int:
    return zlib.crc32("/".join(("report", *coords)).encode())


def _bold(word: str) -> str:
    return f"**{word}**"


def paper_cell(claim: Claim) -> str:
    """The paper's column: its words, and for a fraction the fractions its n cannot tell
    apart from its own (a two-sided exact binomial test at 5 %)."""
    if claim.test in ("fraction", "extended") and claim.paper_n and claim.paper_n > 1:
        lo, hi = stats.binomial_acceptance(int(claim.paper_k), int(claim.paper_n), LEVEL)
        return (f"{claim.paper_text}; {claim.paper_n} runs cannot tell it from "
                f"{lo:.2f}–{hi:.2f}")
    return claim.paper_text


def _side(lo: float, hi: float, sign: int) -> str:
    lo, hi = sorted((sign * lo, sign * hi))
    if lo > 0:
        return HOLDS
    if hi < 0:
        return CONTRADICTED
    return UNCLEAR


def _fraction(claim: Claim, k: int, n: int) -> Judgement:
    if n == 0:
        return Judgement(MISSING)
    f, lo, hi = stats.wilson_ci(int(k), int(n), LEVEL)
    if claim.paper_n is None:  # a fraction without its n: no test of the paper's data
        target = float(claim.paper)
    else:
        target = claim.paper_k / claim.paper_n
    text = fraction(k, n, lo, hi)
    if lo <= target <= hi:
        return Judgement(f"{text}: {_bold(INSIDE)}", INSIDE)
    if claim.paper_n is None:
        return Judgement(f"{text}: {_bold(OUTSIDE)} (the paper gives no n: no p)", OUTSIDE)
    p = stats.fisher_exact(int(claim.paper_k), int(claim.paper_n), int(k), int(n))
    return Judgement(f"{text}: {_bold(OUTSIDE)} (Fisher p = {p_value(p)})", OUTSIDE)


def _values(tables: StoredStudy, cell: str, claim: Claim) -> np.ndarray:
    runs = tables.runs(cell, claim.arch)
    if claim.statistic == "online_best":
        return np.array([j.online_best for j in runs if j.online_best is not None], float)
    return np.array([j.crashes for j in runs], float)


def _mean(claim: Claim, tables: StoredStudy, cell: str, reading: str) -> Judgement:
    row = tables.row(cell, claim.arch)
    x = _values(tables, cell, claim)
    if row is None or x.size == 0:
        return Judgement(MISSING)
    m, lo, hi = (row[k] for k in MEAN_COLUMNS[str(claim.statistic)])
    text = ci(m, lo, hi, lambda v: num(round(v)))
    if lo <= claim.paper <= hi:
        return Judgement(f"{text}: {_bold(INSIDE)}", INSIDE)
    n = int(claim.paper_n)
    seed = _seed(reading, claim.id)
    p = stats.resampled_statistic_p(x, n, float(claim.paper), np.mean, N_RESAMPLES, seed)
    a, b = stats.resampled_statistic_interval(x, n, np.mean, LEVEL, N_RESAMPLES, seed)
    return Judgement(f"{text}: {_bold(OUTSIDE)} (p = {p_value(p)}; a mean of {n} runs "
                     f"here: {a:.0f}–{b:.0f})", OUTSIDE)


def _best_of(claim: Claim, tables: StoredStudy, cell: str, reading: str) -> Judgement:
    x = _values(tables, cell, claim)
    if x.size == 0:
        return Judgement(MISSING)
    n = int(claim.paper_n)
    seed = _seed(reading, claim.id)
    a, b = stats.resampled_statistic_interval(x, n, np.min, LEVEL, N_RESAMPLES, seed)
    text = f"best of {n} runs here: {a:.0f}–{b:.0f} (of all {x.size}: {x.min():.0f})"
    if a <= claim.paper <= b:
        return Judgement(f"{text}: {_bold(INSIDE)}", INSIDE)
    p = stats.resampled_statistic_p(x, n, float(claim.paper), np.min, N_RESAMPLES, seed)
    return Judgement(f"{text}: {_bold(OUTSIDE)} (p = {p_value(p)})", OUTSIDE)


def _direction(claim: Claim, tables: StoredStudy, cell: str, reading: str) -> Judgement:
    if claim.effect == "learning_minus_frozen":
        row = tables.row(cell, claim.arch)
        if row is None or not row["frozen_n"]:
            return Judgement(MISSING)
        d, lo, hi = (row[f"learning_minus_frozen_{s}"] for s in ("median", "lo", "hi"))
        verdict = _side(lo, hi, claim.sign)
        return Judgement(f"learning − frozen {ci(d, lo, hi)}, Wilcoxon p = "
                         f"{p_value(row['wilcoxon_p'])}: {_bold(verdict)}", verdict)
    if claim.effect == "cliffs_delta":
        row = tables.comparison(cell)
        if row is None:
            return Judgement(MISSING)
        d, lo, hi = row["cliffs_delta"], row["cliffs_delta_lo"], row["cliffs_delta_hi"]
        verdict = _side(lo, hi, claim.sign)
        return Judgement(f"Cliff's δ {ci(d, lo, hi, signed)}: {_bold(verdict)}", verdict)
    if claim.effect == "scenario_fall":
        row = tables.scenario(cell, claim.arch, str(claim.scenario))
        if row is None:
            return Judgement(MISSING)
        d, lo, hi = row["difference_median"], row["difference_lo"], row["difference_hi"]
        verdict = _side(lo, hi, claim.sign)
        return Judgement(f"after − last {ci(d, lo, hi)}, Wilcoxon p = "
                         f"{p_value(row['wilcoxon_p'])}: {_bold(verdict)}", verdict)
    return _scenario_contrast(claim, tables, cell, reading)


def _scenario_contrast(claim: Claim, tables: StoredStudy, cell: str,
                       reading: str) -> Judgement:
    """Cliff's δ of the other architecture's crashes from the switch on against ``claim.arch``'s
    ... taken the other way: positive when ``claim.arch`` crashes more, in every scenario."""
    names = sorted({v.scenario for v in tables.lives})
    other = next((a for a in tables.study.archs if a != claim.arch), None)
    if not names or other is None:
        return Judgement(MISSING)
    parts, verdicts = [], []
    for name in names:
        mine = [s.after_switch_total for s in tables.spans(cell, claim.arch, name)]
        theirs = [s.after_switch_total for s in tables.spans(cell, other, name)]
        if len(mine) < 2 or len(theirs) < 2:
            return Judgement(MISSING)
        d, lo, hi = stats.cliffs_delta_ci(mine, theirs, LEVEL, N_RESAMPLES,
                                          _seed(reading, claim.id, name))
        parts.append(ci(d, lo, hi, signed))
        verdicts.append(_side(lo, hi, claim.sign))
    verdict = (HOLDS if all(v == HOLDS for v in verdicts) else
               CONTRADICTED if all(v == CONTRADICTED for v in verdicts) else UNCLEAR)
    return Judgement(f"Cliff's δ {'; '.join(parts)}: {_bold(verdict)}", verdict)


def judge(claim: Claim, tables: StoredStudy, cell: str, reading: str) -> Judgement:
    """``claim`` under the reading held by ``cell`` of ``tables``."""
    if claim.test == "fraction":
        row = tables.row(cell, claim.arch)
        return Judgement(MISSING) if row is None else _fraction(claim, row["crash_free"],
                                                                row["n"])
    if claim.test == "extended":
        row = tables.row(cell, claim.arch)
        if row is None or not row["extended_n"]:
            return Judgement(MISSING)
        return _fraction(claim, row["extended_crash_free"], row["extended_n"])
    if claim.test == "mean":
        return _mean(claim, tables, cell, reading)
    if claim.test == "best_of":
        return _best_of(claim, tables, cell, reading)
    if claim.test == "none_after":
        spans = tables.spans(cell, claim.arch, str(claim.scenario)) if tables.lives else []
        if not spans:
            return Judgement(MISSING)
        k = sum(s.after_switch_total == 0 for s in spans)
        return _fraction(claim, k, len(spans))
    return _direction(claim, tables, cell, reading)
