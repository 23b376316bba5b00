"""The generated regions: each a Markdown table (or a paragraph) drawn from the tables alone.

A region is named in its markers, ``<!-- BEGIN report:NAME -->`` ... ``<!-- END
report:NAME -->``:

========================  ====================================================================
``claims``                the claim table: every claim under every reading, with its verdict
``rule``                  the verdict rule, as :mod:`anticipate.report.judge` applies it
``headline``              the claims and readings marked ``headline`` (README, docs home)
``fig5``                  Fig. 5 counted both ways, per reading with scenarios
``plausibility``          the paper's observations' probability per reading, × the defaults'
``STUDY/archs``           a study's per-architecture table (STUDY: its folder under results/)
``STUDY/comparison``      its two architectures compared (Mann-Whitney, Cliff's δ)
``STUDY/scenarios``       its adaptation scenarios, counted both ways
``STUDY/cells``           a study of several cells: one row a cell
``STUDY/effects``         a factorial's effects (its ``effects.csv``)
``STUDY/cell-archs``      every cell's per-architecture table
``STUDY/comparisons``     every cell's two architectures compared
``STUDY/fitness``         on-line best and re-evaluation score per cell and architecture
``STUDY/registered``      a pre-registered study's file: the packaged one is the one that ran
``STUDY/sensitivity``     a one-at-a-time study: each setting down and up, keeps or breaks
``RUN/reproduce``         a reproduction's summary (``summary.csv``, ``longlife/ARCH.csv``)
``calibration/best``      the calibration's best trial, in-sample, beside its confirmation
``FOLDER/race``           a racing search's rungs and its top-rung trials (its trials.csv)
========================  ====================================================================
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from anticipate import stats
from anticipate.fmt import MISSING, ci, fraction, markdown_table, num, p_value, sig, signed
from anticipate.report.claims import Claim, Reading, ReportError
from anticipate.report.judge import RULE, judge, paper_cell
from anticipate.report.plausible import plausibility_region
from anticipate.report.race import race_region
from anticipate.report.registered import registered_region
from anticipate.report.sensitivity import sensitivity_region
from anticipate.report.tables import StoredStudy, load_study, read_rows
from anticipate.studies.jobs import SCENARIO_SWITCH
from anticipate.studies.scenarios import COMPARE, ORDER

__all__ = ["FIG5_LIKE", "Context", "render"]

#: a champion "looks like the paper's Fig. 5" when it crashes at least this often in the
#: COMPARE epochs right after the switch and never in the last COMPARE
FIG5_LIKE = 5
ARCH_NAMES = {"aaa": "AAA", "autoteaching": "auto-teaching"}


class Context:
    """What every region is drawn from: the claims file and the studies under ``results``,
    each read once."""

    def __init__(self, results: Path, readings: Sequence[Reading], claims: Sequence[Claim]):
        self.results = results
        self.readings = list(readings)
        self.claims = list(claims)
        self._studies: dict[str, StoredStudy] = {}
        #: committed summaries found to differ from their per-run tables while rendering
        self.stale: list[str] = []

    def study(self, name: str) -> StoredStudy:
        if name not in self._studies:
            self._studies[name] = load_study(self.results / name)
        return self._studies[name]

    def studies(self) -> dict[str, StoredStudy]:
        """Every study read so far, by name."""
        return dict(self._studies)


def _runs(ctx: Context, r: Reading) -> int:
    t = ctx.study(r.study)
    return max((row["n"] for row in t.cells if row["cell"] == r.cell), default=0)


def _column(ctx: Context, r: Reading) -> str:
    return f"{r.label} ({_runs(ctx, r)} runs, {r.kind})"


def _claims(ctx: Context, claims: Sequence[Claim], readings: Sequence[Reading]) -> str:
    header = ["claim (paper §)", "paper", *(_column(ctx, r) for r in readings)]
    rows = []
    for c in claims:
        cells = [judge(c, ctx.study(r.study), r.cell, r.id).text for r in readings]
        rows.append([f"{c.text} ({c.section})", paper_cell(c), *cells])
    return markdown_table(header, "l" * len(header), rows)


ARCH_HEADER = ["n", "median crashes [CI]", "mean crashes [CI]", "crash-free [CI]",
               "≤ 10 crashes [CI]", "frozen: median", "learning − frozen: median [CI]",
               "Wilcoxon p (zeros dropped)", "crash-free at 50,000 epochs",
               "on-line best: mean [CI]"]


def _arch_cells(r: dict) -> list[str]:
    ext = f"{r['extended_crash_free']} of {r['extended_n']}" if r["extended_n"] else MISSING
    frozen = bool(r["frozen_n"])
    return [
        str(r["n"]),
        ci(r["crashes_median"], r["crashes_median_lo"], r["crashes_median_hi"]),
        ci(r["crashes_mean"], r["crashes_mean_lo"], r["crashes_mean_hi"],
           lambda v: num(round(v))),
        fraction(r["crash_free"], r["n"], r["crash_free_lo"], r["crash_free_hi"]),
        fraction(r["few_crashes"], r["n"], r["few_crashes_lo"], r["few_crashes_hi"]),
        num(r["frozen_crashes_median"]) if frozen else MISSING,
        ci(r["learning_minus_frozen_median"], r["learning_minus_frozen_lo"],
           r["learning_minus_frozen_hi"]) if frozen else MISSING,
        p_value(r["wilcoxon_p"]) if frozen else MISSING,
        ext,
        ci(r["online_best_mean"], r["online_best_lo"], r["online_best_hi"],
           lambda v: num(round(v))),
    ]


def _archs(t: StoredStudy, cell: str = "c00") -> str:
    rows = [[arch, *_arch_cells(r)] for arch in t.study.archs
            if (r := t.row(cell, arch)) is not None]
    return markdown_table(["arch", *ARCH_HEADER], "l" + "r" * len(ARCH_HEADER), rows)


def _grid(t: StoredStudy, cell: str) -> list[str]:
    r = next(x for x in t.cells if x["cell"] == cell)
    return [str(r[k]) for k in t.study.grid_keys]


def _cell_archs(t: StoredStudy) -> str:
    """The per-architecture table of every cell of a study, one row a (cell, arch)."""
    keys = list(t.study.grid_keys)
    rows = [[cell, *_grid(t, cell), arch, *_arch_cells(r)]
            for cell, _ in t.study.cells for arch in t.study.archs
            if (r := t.row(cell, arch)) is not None]
    return markdown_table(["cell", *keys, "arch", *ARCH_HEADER],
                          "l" * (len(keys) + 2) + "r" * len(ARCH_HEADER), rows)


def _comparisons(t: StoredStudy) -> str:
    """Every cell's two architectures compared: Mann-Whitney and Cliff's δ."""
    keys = list(t.study.grid_keys)
    rows = []
    for cell, _ in t.study.cells:
        r = t.comparison(cell)
        if r is None:
            continue
        rows.append([cell, *_grid(t, cell),
                     f"{num(r['crashes_median_a'])} / {num(r['crashes_median_b'])}",
                     f"{num(r['mann_whitney_u'])}, p = {p_value(r['mann_whitney_p'])}",
                     ci(r["cliffs_delta"], r["cliffs_delta_lo"], r["cliffs_delta_hi"], signed),
                     ARCH_NAMES.get(r["fewer_crashes"], r["fewer_crashes"])])
    a, b = (ARCH_NAMES.get(x, x) for x in (t.comparisons[0]["arch_a"],
                                            t.comparisons[0]["arch_b"]))
    return markdown_table(["cell", *keys, f"median crashes {a} / {b}", "Mann-Whitney U, p",
                           f"Cliff's δ [CI] (> 0: {a} crashes more)", "fewer crashes"],
                          "l" * (len(keys) + 1) + "rrrl", rows)


def _fitness(t: StoredStudy) -> str:
    """Per (cell, arch): the on-line best fitness of the last generation and the champion's
    re-evaluation score, median [inter-quartile range] and mean over runs."""
    keys = list(t.study.grid_keys)
    with_scores = {(r["cell"], r["arch"], int(r["seed"])): r
                   for r in read_rows(t.path / "results.csv")}
    rows = []
    for cell, _ in t.study.cells:
        for arch in t.study.archs:
            runs = [with_scores[(cell, arch, j.seed)] for j in t.runs(cell, arch)]
            if not runs:
                continue
            best = np.array([float(r["online_best"]) for r in runs])
            score = np.array([float(r["reeval_score"]) for r in runs])
            q = [np.percentile(v, [50, 25, 75]) for v in (best, score)]
            rows.append([cell, *_grid(t, cell), arch, str(len(runs)),
                         f"{q[0][0]:.0f} [{q[0][1]:.0f}, {q[0][2]:.0f}]", f"{best.mean():.0f}",
                         f"{q[1][0]:.0f} [{q[1][1]:.0f}, {q[1][2]:.0f}]"])
    header = ["cell", *keys, "arch", "n", "on-line best at the end: median [IQR]", "mean",
              "re-evaluated champion score: median [IQR]"]
    return markdown_table(header, "l" * (len(keys) + 2) + "rrrr", rows)


def _comparison(t: StoredStudy, cell: str = "c00") -> str:
    r = t.comparison(cell)
    if r is None:
        raise ReportError(f"{t.path}: cell {cell} compares no two architectures")
    a, b = ARCH_NAMES.get(r["arch_a"], r["arch_a"]), ARCH_NAMES.get(r["arch_b"], r["arch_b"])
    delta = ci(r["cliffs_delta"], r["cliffs_delta_lo"], r["cliffs_delta_hi"], signed)
    return (f"{a} vs {b}, crashes per run in 1000 epochs: Mann-Whitney U = "
            f"{num(r['mann_whitney_u'])}, two-sided p = {p_value(r['mann_whitney_p'])}; "
            f"Cliff's δ = {delta} (δ > 0: {a} crashes more).")


def _scenario_names(t: StoredStudy) -> list[str]:
    names = {v.scenario for v in t.lives}
    return [n for n in ORDER if n in names] + sorted(names - set(ORDER))


def _fig5_rows(t: StoredStudy, cell: str, label: str | None) -> list[list[str]]:
    rows = []
    for arch in t.study.archs:
        for name in _scenario_names(t):
            spans = t.spans(cell, arch, name)
            row = t.scenario(cell, arch, name)
            if not spans or row is None:
                continue
            a = np.array([s.after for s in spans], float)
            b = np.array([s.last for s in spans], float)
            stop = int(((a > 0) & (b == 0)).sum())
            start = int(((a == 0) & (b > 0)).sum())
            like = int(((a >= FIG5_LIKE) & (b == 0)).sum())
            up, down, sign_p = stats.sign_test(a, b)
            _, pratt_p = stats.paired_wilcoxon_pratt(a, b)
            cells = [arch, name, str(len(spans)), num(a.mean()), num(b.mean()),
                     ci(row["difference_median"], row["difference_lo"], row["difference_hi"]),
                     f"{stop} of {int((a > 0).sum())}", f"{start} of {int((a == 0).sum())}",
                     f"{up} / {down}", str(like), p_value(row["wilcoxon_p"]),
                     p_value(pratt_p), p_value(sign_p)]
            rows.append(([label] if label is not None else []) + cells)
    return rows


FIG5_HEADER = ["arch", "scenario", "n",
               f"crashes in {SCENARIO_SWITCH}–{SCENARIO_SWITCH + COMPARE - 1}: mean",
               f"in the last {COMPARE}: mean", "after − last: median [CI]",
               "stop crashing", "start crashing", "fewer / more at the end",
               f"like Fig. 5 (≥ {FIG5_LIKE}, then 0)", "Wilcoxon p (zeros dropped)",
               "Wilcoxon p (Pratt)", "sign test p"]


def _scenarios(t: StoredStudy, cell: str = "c00") -> str:
    rows = _fig5_rows(t, cell, None)
    if not rows:
        raise ReportError(f"{t.path}: no scenarios.csv, so no scenario table")
    return markdown_table(FIG5_HEADER, "llrrrrrrrrrrr", rows)


def _fig5(ctx: Context) -> str:
    rows = []
    for r in ctx.readings:
        t = ctx.study(r.study)
        if t.lives:
            rows += _fig5_rows(t, r.cell, r.label)
    return markdown_table(["reading", *FIG5_HEADER], "lllrrrrrrrrrrr", rows)


#: a study of more grid keys than this names each cell's changes in words, in one column
WORDS_OVER = 3


def _cells(t: StoredStudy) -> str:
    """One row a cell: AAA's crash-free fraction and crashes, its learning against frozen,
    auto-teaching's crashes, the contrast. The cell's settings one column a grid key, or in
    words for a study of many keys (one changed at a time)."""
    keys = list(t.study.grid_keys)
    words = len(keys) > WORDS_OVER
    header = ["cell", *(["changes"] if words else keys), "AAA crash-free [CI]",
              "AAA median crashes [CI]", "AAA mean crashes [CI]",
              "AAA learning − frozen: median [CI], Wilcoxon p",
              "auto-teaching mean crashes [CI]", "Cliff's δ [CI]", "fewer crashes"]
    rows = []
    for cell, _ in t.study.cells:
        aaa, at, comp = t.row(cell, "aaa"), t.row(cell, "autoteaching"), t.comparison(cell)
        if aaa is None or at is None or comp is None:
            continue
        settings = ([aaa["overrides"]] if words else
                    [sig(aaa[k], 3) if _numeric(aaa[k]) else str(aaa[k]) for k in keys])
        learn = MISSING
        if aaa["frozen_n"]:
            d = ci(aaa["learning_minus_frozen_median"], aaa["learning_minus_frozen_lo"],
                   aaa["learning_minus_frozen_hi"])
            learn = f"{d}, p = {p_value(aaa['wilcoxon_p'])}"
        rows.append([
            cell, *settings,
            fraction(aaa["crash_free"], aaa["n"], aaa["crash_free_lo"], aaa["crash_free_hi"]),
            ci(aaa["crashes_median"], aaa["crashes_median_lo"], aaa["crashes_median_hi"]),
            ci(aaa["crashes_mean"], aaa["crashes_mean_lo"], aaa["crashes_mean_hi"],
               lambda v: num(round(v))),
            learn,
            ci(at["crashes_mean"], at["crashes_mean_lo"], at["crashes_mean_hi"],
               lambda v: num(round(v))),
            ci(comp["cliffs_delta"], comp["cliffs_delta_lo"], comp["cliffs_delta_hi"], signed),
            ARCH_NAMES.get(comp["fewer_crashes"], comp["fewer_crashes"]),
        ])
    return markdown_table(header, "l" * (len(header) - 7) + "rrrrrrl", rows)


def _effects(t: StoredStudy) -> str:
    """A factorial's main effects and interactions (``effects.csv``, written by
    ``scripts/factorial_effects.py`` from the same results.csv), with their CIs."""
    path = t.path / "effects.csv"
    if not path.is_file():
        raise ReportError(f"{path}: no such table")
    rows = read_rows(path)
    out = []
    for r in rows:
        est, lo, hi = (float(r[k]) for k in ("estimate", "lo", "hi"))
        word = "clear" if lo > 0 or hi < 0 else "CI holds 0"
        out.append([ARCH_NAMES.get(r["arch"], r["arch"]), r["effect"], r["quantity"],
                    ci(est, lo, hi, lambda v: signed(v, 2)), word])
    return markdown_table(["arch", "effect", "quantity", "estimate [95 % CI]", ""], "lllrl", out)


def _reproduce(ctx: Context, name: str) -> str:
    """A reproduction's ``summary.csv`` (crashes per champion in its long life, learning on
    and frozen), each learning-on row with its share of crashes on dark walls from the
    per-run ``longlife/ARCH.csv``; the rows are checked against those per-run tables."""
    path = ctx.results / name / "summary.csv"
    if not path.is_file():
        raise ReportError(f"{path}: no such table")
    rows = read_rows(path)
    out = []
    for r in rows:
        arch = r["architecture"]
        per = ctx.results / name / "longlife" / f"{arch}.csv"
        dark = MISSING
        if per.is_file():
            runs = read_rows(per)
            crashes = np.array([float(x["crashes"]) for x in runs])
            again = stats_row(crashes)
            for key, value in again.items():
                if float(r[key]) != value:
                    ctx.stale.append(f"{path}: {arch} {key} is {r[key]}, its per-run table "
                                     f"{per} gives {value!r}")
            total = crashes.sum()
            if total:
                dark = f"{sum(float(x['crashes_dark']) for x in runs) / total:.0%}"
        out.append([arch, r["n_runs"], num(float(r["mean"])), num(float(r["median"])),
                    num(float(r["min"])), num(float(r["max"])),
                    f"{r['crash_free_runs']} of {r['n_runs']}", dark])
    return markdown_table(["architecture", "runs", "mean", "median", "min", "max", "no crash",
                           "crashes on dark walls"], "lrrrrrrr", out)


def stats_row(crashes: np.ndarray) -> dict[str, float]:
    """The columns of a reproduction's summary row, from its crashes per run."""
    return {"n_runs": float(crashes.size), "mean": float(crashes.mean()),
            "median": float(np.median(crashes)), "min": float(crashes.min()),
            "max": float(crashes.max()), "crash_free_runs": float((crashes == 0).sum())}


def _numeric(text: object) -> bool:
    try:
        float(str(text))
        return True
    except ValueError:
        return False


def _calibration_best(ctx: Context) -> str:
    """The best trial's in-sample statistics (trials.csv) beside its confirmation."""
    path = ctx.results / "calibration" / "trials.csv"
    if not path.is_file():
        raise ReportError(f"{path}: no such table")
    trials = read_rows(path)
    finite = [t for t in trials if t.get("distance") not in ("", None)]
    if not finite:
        raise ReportError(f"{path}: no finished trial")
    best = min(finite, key=lambda t: float(t["distance"]))
    conf = ctx.study("calibration/confirm")
    aaa, at = conf.row("c00", "aaa"), conf.row("c00", "autoteaching")
    if aaa is None or at is None:
        raise ReportError(f"{conf.path}: the confirmation needs both architectures")
    lines: list[tuple[str, str, str, Callable]] = [
        ("AAA crash-free fraction", "aaa.crash_free_fraction", "8 of 11 = 0.73",
         lambda: fraction(aaa["crash_free"], aaa["n"], aaa["crash_free_lo"],
                          aaa["crash_free_hi"])),
        ("auto-teaching mean crashes", "autoteaching.crashes_mean", "≈ 400",
         lambda: ci(at["crashes_mean"], at["crashes_mean_lo"], at["crashes_mean_hi"],
                    lambda v: num(round(v)))),
        ("auto-teaching on-line best", "autoteaching.online_best_mean", "≈ 2500",
         lambda: ci(at["online_best_mean"], at["online_best_lo"], at["online_best_hi"],
                    lambda v: num(round(v)))),
        ("AAA mean crashes", "aaa.crashes_mean", MISSING,
         lambda: ci(aaa["crashes_mean"], aaa["crashes_mean_lo"], aaa["crashes_mean_hi"],
                    lambda v: num(round(v)))),
    ]
    rows = []
    for label, column, paper, confirmed in lines:
        v = best.get(column, "")
        rows.append([label, paper, sig(float(v), 3) if v else MISSING, confirmed()])
    return (f"Trial {best['trial']} (distance {sig(float(best['distance']), 3)}), in-sample "
            f"beside its confirmation at {aaa['n']} fresh seeds:\n\n"
            + markdown_table(["statistic", "paper", f"trial {best['trial']} (in-sample)",
                              f"confirmed ({aaa['n']} fresh runs) [95 % CI]"], "lrrr", rows))


def render(ctx: Context, name: str, where: str) -> str:
    """The text of the region ``name`` (``where``: the file and line, for an error)."""
    if name == "claims":
        return _claims(ctx, ctx.claims, ctx.readings)
    if name == "headline":
        return _claims(ctx, [c for c in ctx.claims if c.headline],
                       [r for r in ctx.readings if r.headline])
    if name == "rule":
        return RULE
    if name == "fig5":
        return _fig5(ctx)
    if name == "plausibility":
        return plausibility_region(ctx)
    if name == "calibration/best":
        return _calibration_best(ctx)
    study, _, table = name.rpartition("/")
    if table == "reproduce" and (ctx.results / study).is_dir():
        return _reproduce(ctx, study)
    if table == "race" and (ctx.results / study).is_dir():
        return race_region(ctx.results / study)
    tables = {"archs": _archs, "comparison": _comparison, "scenarios": _scenarios,
              "cells": _cells, "effects": _effects, "cell-archs": _cell_archs,
              "comparisons": _comparisons, "fitness": _fitness,
              "sensitivity": sensitivity_region, "registered": registered_region}
    if study and table in tables and (ctx.results / study).is_dir():
        return tables[table](ctx.study(study))
    raise ReportError(f"{where}: unknown region report:{name} (known: claims, headline, rule, "
                      f"fig5, plausibility, calibration/best, FOLDER/race, "
                      f"STUDY/{{{', '.join(tables)}}} "
                      f"with STUDY a folder under {ctx.results})")

