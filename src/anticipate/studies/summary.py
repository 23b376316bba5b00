"""The summary of a study: its tables and figures, from its stored tables alone.

``summarize(DIR)`` reads what ``anticipate study`` stored in ``DIR`` (results.csv, cells.json,
skipped.json: :func:`anticipate.studies.tables.read_study`; scenarios.csv when the study lived
the adaptation scenarios: :mod:`anticipate.studies.scenarios`) and nothing else, and writes::

    summary.csv      one row per (cell, arch): n; median crashes, 95 % bootstrap CI; fraction
                     crash-free, 95 % Wilson CI; fraction with at most 10 crashes per 1000
                     epochs, Wilson CI; learning vs frozen (median paired difference with CI,
                     paired Wilcoxon p); median first crash epoch; the extended lives
    comparisons.csv  one row per cell: auto-teaching vs AAA (or the study's two architectures):
                     Mann-Whitney U and p, Cliff's delta with a 95 % bootstrap CI
    scenario_summary.csv  with scenarios.csv: one row per (cell, arch, scenario): crashes
                     per run right after the switch and in the last 100 epochs, the median
                     paired difference with a 95 % bootstrap CI, Wilcoxon p, falls or not
    summary.md       the tables, a plain reading generated from the numbers, the cells skipped
                     for want of a data file, the figures
    figures/forest.{png,svg}   crash-free fraction and median crashes per cell and arch, CIs
    figures/crashes.{png,svg}  crashes per run per cell and arch (strip plot, symlog axis)
    figures/tornado.{png,svg}  a one-at-a-time study (:mod:`anticipate.studies.one_at_a_time`):
                     each setting's steps down and up around the center, with CIs
    figures/scenarios_<cell>_<arch>.{png,svg}  with scenarios.csv: crash rate per 50 epochs
                     in each scenario, mean over runs with a bootstrap band (paper Fig. 5)

The numbers are :mod:`anticipate.studies.tables`' (seeded bootstraps): summarizing the same
results.csv twice writes byte-identical files (the figures too, as :mod:`anticipate.viz.plots`
writes them).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from anticipate import data, files, fmt
from anticipate.protocol import stats
from anticipate.studies import one_at_a_time, scenarios
from anticipate.studies.tables import (
    CELLS,
    COMPARISON_COLUMNS,
    FEW_CRASHES_PER_1000,
    LEVEL,
    N_RESAMPLES,
    RESULTS,
    SKIPPED,
    StudyTables,
    cell_rows,
    comparison_rows,
    few_crashes_max,
    overrides_in_words,
    read_study,
    summary_columns,
)
from anticipate.viz import study_figures

__all__ = ["summarize"]

SIGNIFICANCE = 0.05  # the p below which the reading calls a change clear (per cell)
PAPER_AAA_CRASH_FREE = (stats.PAPER["aaa_crash_free_runs"], stats.PAPER["n_runs"])  # 8 of 11


# ------------------------------------------------------------------------------ writing

def _cell(v: object) -> str:
    """A CSV value: floats round-trip exact (repr), NaN and None empty."""
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else repr(float(v))
    if isinstance(v, (np.integer,)):
        return str(int(v))
    return str(v)


def _csv_text(header: Sequence[str], rows: Sequence[Mapping]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([_cell(r[h]) for h in header])
    return buf.getvalue()


def _num(x: float, digits: int = 1) -> str:
    return fmt.num(x, digits)


def _ci(v: float, lo: float, hi: float, digits: int = 1, fmt_=None) -> str:
    return fmt.ci(v, lo, hi, fmt_ or (lambda x: fmt.num(x, digits)))


def _frac(k: int, n: int, p: float, lo: float, hi: float) -> str:
    return fmt.fraction(k, n, lo, hi)


_p = fmt.p_value
_signed = fmt.signed


def _two(x: float) -> str:
    return fmt.num(x, 2)


def _cells(n: int) -> str:
    return f"{n} cell{'s' * (n != 1)}"


def _of(hit: Sequence[str], total: int) -> str:
    """``3 of 17 cells (c00, c04, c09)``, ``all 17 cells``, ``both cells``, ``0 of 2 cells``."""
    if total > 1 and len(hit) == total:
        return "both cells" if total == 2 else f"all {total} cells"
    return f"{len(hit)} of {_cells(total)}" + (f" ({', '.join(hit)})" if hit else "")


def _some(cells: Sequence[str]) -> str:
    """``2 (c00, c03)``, or ``0``."""
    return f"{len(cells)} ({', '.join(cells)})" if cells else "0"


def _reading(study: StudyTables, rows: list[dict], comp: list[dict]) -> list[str]:
    """Plain sentences from the numbers: the comparison, the crash-free fractions beside the
    paper's, what freezing learning does."""
    out = []
    n_cells = len(study.cells)
    if comp:
        a, b = comp[0]["arch_a"], comp[0]["arch_b"]
        valid = [r for r in comp if r["n_a"] and r["n_b"]]
        b_wins = [r["cell"] for r in valid if r["fewer_crashes"] == b]
        a_wins = [r["cell"] for r in valid if r["fewer_crashes"] == a]
        tie = [r["cell"] for r in valid if r["fewer_crashes"] == "unclear"]
        out.append(
            f"- **{b} vs {a}:** {b} crashes less than {a} (Cliff's δ CI above 0) in "
            f"{_of(b_wins, len(valid))}; {a} crashes less in {_some(a_wins)}; no clear "
            f"difference in {_some(tie)}.")
    for arch in study.archs:
        got = [r for r in rows if r["arch"] == arch and r["n"]]
        if not got:
            continue
        lo_r = min(got, key=lambda r: r["crash_free_fraction"])  # the first of the lowest
        hi_r = max(got, key=lambda r: r["crash_free_fraction"])  # the first of the highest

        def frac(r: dict) -> str:
            return (f"{r['crash_free']}/{r['n']} = {r['crash_free_fraction']:.2f} "
                    f"[{r['crash_free_lo']:.2f}, {r['crash_free_hi']:.2f}] in {r['cell']} "
                    f"({r['overrides']})")

        if len(got) == 1:
            text = f"crash-free {frac(got[0])}"
        elif lo_r["crash_free_fraction"] == hi_r["crash_free_fraction"]:
            text = f"crash-free fraction {lo_r['crash_free_fraction']:.2f} in every cell"
        else:
            text = f"crash-free from {frac(lo_r)} to {frac(hi_r)}"
        med = sorted(r["crashes_median"] for r in got)
        if len(got) == 1:
            text += f"; median crashes per run {_num(med[0])}"
        elif med[0] == med[-1]:
            text += f"; median crashes per run {_num(med[0])} in every cell"
        else:
            text += f"; median crashes per run from {_num(med[0])} to {_num(med[-1])}"
        out.append(f"- **{arch}:** {text}.")
    aaa = [r for r in rows if r["arch"] == "aaa" and r["n"]]
    if aaa:
        k, n = PAPER_AAA_CRASH_FREE
        q = k / n
        inside = [r["cell"] for r in aaa if r["crash_free_lo"] <= q <= r["crash_free_hi"]]
        below = [r["cell"] for r in aaa if r["crash_free_hi"] < q]
        above = [r["cell"] for r in aaa if r["crash_free_lo"] > q]
        out.append(
            f"- **The paper's AAA** ({k} of {n} = {q:.2f} crash-free, §4.2) lies inside our "
            f"95 % CI of AAA's crash-free fraction in {_of(inside, len(aaa))}"
            f"; above it (fewer crash-free runs here than in the paper) in {_some(below)}; "
            f"below it in {_some(above)}.")
    for arch in study.archs:
        got = [r for r in rows if r["arch"] == arch and r["frozen_n"]]
        if not got:
            continue
        fewer = [r["cell"] for r in got if r["wilcoxon_p"] < SIGNIFICANCE
                 and r["_direction"] < 0]
        more = [r["cell"] for r in got if r["wilcoxon_p"] < SIGNIFICANCE
                and r["_direction"] > 0]
        out.append(
            f"- **{arch}, learning vs frozen:** with learning on, clearly fewer crashes than in "
            f"the same lives with learning frozen (Wilcoxon p < {SIGNIFICANCE}) in "
            f"{_of(fewer, len(got))}; clearly more in {_some(more)}.")
    partial = [(r["cell"], r["arch"]) for r in rows
               if study.runs is not None and r["n"] < study.runs]
    if partial:
        done = sum(r["n"] for r in rows)
        out.append(f"- **Not finished:** {done} of {study.runs * n_cells * len(study.archs)} "
                   f"jobs are in {RESULTS}; {len(partial)} (cell, arch) groups have fewer than "
                   f"{study.runs} runs.")
    out.append(f"- CIs and p-values are per cell and not corrected for the number of cells: "
               f"at p < {SIGNIFICANCE}, about one cell in 20 is expected to look clear by "
               "chance alone.")
    return out


def _scenario_section(study: StudyTables, srows: list[dict]) -> list[str]:
    """The adaptation scenarios: the table of the paired tests, and per (arch, scenario) one
    sentence: does the crash rate fall after the switch."""
    if not srows:
        return []
    s, k = scenarios.SCENARIO_SWITCH, scenarios.COMPARE
    names = list(dict.fromkeys(r["scenario"] for r in srows))
    lines = ["", "## Adaptation scenarios (paper §4.3, Fig. 5)", "",
             f"Each champion also lived these scenarios, learning on, for 1000 epochs whatever "
             f"the long life's length (the paper's figure), the walls switching at epoch {s}:",
             "", *(f"- `{n}`: {scenarios.DESCRIPTIONS.get(n, 'a scenario of another build')}"
                   for n in names), "",
             f"Per run: crashes in the {k} epochs after the switch (epochs {s}–{s + k - 1}) "
             f"and in the last {k}; the median over runs of (after − last) with its 95 % "
             f"bootstrap CI and the paired Wilcoxon signed-rank p.  The crash rate *falls* when "
             f"that CI lies above 0, *rises* when below; else *no fall*.  Crash rates per "
             f"window: {scenarios.SCENARIOS}, the figures.", "",
             f"| cell | arch | scenario | n | after the switch: mean | last {k}: mean | "
             "after − last: median | Wilcoxon p | crash rate |",
             "|---|---|---|---:|---:|---:|---:|---:|---|"]
    for r in srows:
        lines.append(
            f"| {r['cell']} | {r['arch']} | {r['scenario']} | {r['n']} | "
            f"{_two(r['after_switch_mean'])} | {_two(r['last_mean'])} | "
            f"{_ci(r['difference_median'], r['difference_lo'], r['difference_hi'])} | "
            f"{_p(r['wilcoxon_p'])} | {r['crash_rate'] or fmt.MISSING} |")
    lines += [""]
    for arch in study.archs:
        for n in names:
            got = [r for r in srows if (r["arch"], r["scenario"]) == (arch, n) and r["crash_rate"]]
            if not got:
                continue
            if len(got) == 1:
                r = got[0]
                verb = {"falls": "falls", "rises": "rises",
                        "no fall": "does not clearly fall"}[r["crash_rate"]]
                text = (f"the crash rate {verb} after the switch: "
                        f"{_two(r['after_switch_mean'])} crashes per run in epochs "
                        f"{s}–{s + k - 1}, {_two(r['last_mean'])} in the last {k} (median "
                        f"difference {_ci(r['difference_median'], r['difference_lo'], r['difference_hi'])}, "  # noqa: E501
                        f"Wilcoxon p = {_p(r['wilcoxon_p'])}, {r['n']} runs)")
            else:
                of = {w: [r["cell"] for r in got if r["crash_rate"] == w]
                      for w in ("falls", "rises", "no fall")}
                text = (f"the crash rate falls after the switch (CI above 0) in "
                        f"{_of(of['falls'], len(got))}; rises in {_some(of['rises'])}; no "
                        f"clear fall in {_some(of['no fall'])}")
            lines.append(f"- **{arch}, {n}:** {text}.")
    return lines


def _skipped_section(study: StudyTables) -> list[str]:
    """The cells left out for want of a data file, and where each file comes from."""
    if not study.skipped:
        return []

    def missing(pairs: Sequence[tuple[str, str]]) -> str:
        return ", ".join(f"{k} = {v}" + (f" ({src})" if (src := data.origin(v)) else "")
                         for k, v in pairs)

    return ["", "## Skipped cells", "",
            f"Not run: a data file they read was not found (listed in {SKIPPED}). Put it in a "
            f"folder named by {data.ENV_VAR} and run the study again to add them.", "",
            "| cell | overrides | missing |", "|---|---|---|",
            *(f"| {c} | {overrides_in_words(o)} | {missing(m)} |" for c, o, m in study.skipped)]


def _markdown(study: StudyTables, rows: list[dict], comp: list[dict],
              figures: Sequence[tuple[str, str]], srows: Sequence[dict] = ()) -> str:
    few_max = few_crashes_max(study.long_epochs)
    life = (f"long lives of {study.long_epochs} epochs" if study.long_epochs
            else f"long lives of unknown length (no {CELLS})")
    runs_text = f"{study.runs} runs (seeds) per cell and architecture" if study.runs else \
        "runs per cell and architecture as in results.csv"
    skipped = f" ({len(study.skipped)} more skipped)" if study.skipped else ""
    lines = [
        f"# Study {study.name}: summary", "",
        f"{len(study.cells)} cell{'s' * (len(study.cells) != 1)}{skipped} × "
        f"{len(study.archs)} architecture{'s' * (len(study.archs) != 1)} "
        f"({', '.join(study.archs)}), {runs_text}; {life}; {len(study.jobs)} jobs in "
        f"{RESULTS}. Everything below is computed from {RESULTS}"
        f"{f' and {scenarios.SCENARIOS}' if srows else ''} alone: percentile bootstrap "
        f"CIs ({N_RESAMPLES} resamples, seeded: the same table gives the same numbers), "
        f"Wilson score CIs for fractions, all at {LEVEL:.0%}.",
        "",
        "## Cells", "",
        "| cell | overrides |", "|---|---|",
    ]
    lines += [f"| {c} | {overrides_in_words(o)} |" for c, o in study.cells]
    lines += _skipped_section(study)
    lines += [
        "", "## Crashes per run, per cell and architecture", "",
        f"Median crashes per run in the long life, with its 95 % CI; runs crash-free, and runs "
        f"with at most {few_max} crashes ({FEW_CRASHES_PER_1000} per 1000 epochs), with "
        f"Wilson CIs; learning vs frozen: the median over runs of (crashes with learning − "
        f"crashes in the same lives with learning frozen), with its CI, and the paired "
        f"Wilcoxon signed-rank p (all differences zero: p = 1); extended: crash-free "
        f"champions that stay crash-free in the extended life.",
        "",
        "| cell | arch | n | median crashes | crash-free | "
        f"≤ {few_max} crashes | frozen: median | learning − frozen | Wilcoxon p | "
        "first crash (median epoch) | extended |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ext = (f"{r['extended_crash_free']}/{r['extended_n']} in {r['extended_epochs']}"
               if r["extended_n"] else fmt.MISSING)
        frozen = _num(r["frozen_crashes_median"]) if r["frozen_n"] else fmt.MISSING
        lines.append(
            f"| {r['cell']} | {r['arch']} | {r['n']} | "
            f"{_ci(r['crashes_median'], r['crashes_median_lo'], r['crashes_median_hi'])} | "
            f"{_frac(r['crash_free'], r['n'], r['crash_free_fraction'], r['crash_free_lo'], r['crash_free_hi'])} | "  # noqa: E501
            f"{_frac(r['few_crashes'], r['n'], r['few_crashes_fraction'], r['few_crashes_lo'], r['few_crashes_hi'])} | "  # noqa: E501
            f"{frozen} | "
            f"{_ci(r['learning_minus_frozen_median'], r['learning_minus_frozen_lo'], r['learning_minus_frozen_hi'])} | "  # noqa: E501
            f"{_p(r['wilcoxon_p'])} | {_num(r['first_crash_epoch_median'], 0)} | {ext} |")
    if comp:
        a, b = comp[0]["arch_a"], comp[0]["arch_b"]
        lines += [
            "", f"## {a} vs {b}, per cell", "",
            f"Two-sided Mann-Whitney U test of the crashes per run (U of {a}), and Cliff's δ = "
            f"P({a} > {b}) − P({a} < {b}) over all pairs of runs, with its 95 % bootstrap CI "
            f"(the runs of each architecture resampled independently): δ > 0, {a} crashes "
            f"more; a CI that excludes 0 names the architecture with fewer crashes.",
            "",
            f"| cell | n {a} / {b} | median crashes {a} / {b} | U | p | Cliff's δ | "
            "fewer crashes |",
            "|---|---:|---:|---:|---:|---:|---|",
        ]
        for r in comp:
            lines.append(
                f"| {r['cell']} | {r['n_a']} / {r['n_b']} | {_num(r['crashes_median_a'])} / "
                f"{_num(r['crashes_median_b'])} | {_num(r['mann_whitney_u'])} | "
                f"{_p(r['mann_whitney_p'])} | "
                f"{_ci(r['cliffs_delta'], r['cliffs_delta_lo'], r['cliffs_delta_hi'], fmt_=_signed)} | "  # noqa: E501
                f"{r['fewer_crashes']} |")
    lines += _scenario_section(study, list(srows))
    lines += ["", "## Reading", "", *_reading(study, rows, comp), ""]
    if figures:
        lines += ["## Figures", ""]
        for path, caption in figures:
            lines += [f"![{caption}]({path})", "", f"*{caption}*", ""]
    return "\n".join(lines).rstrip("\n") + "\n"


def _figures(study: StudyTables, rows: list[dict], fig_dir: Path) -> tuple[list[Path], list]:
    labels = [f"{c}: {overrides_in_words(o)}" for c, o in study.cells]
    per_arch = {}
    crashes = {}
    for arch in study.archs:
        mine = [r for r in rows if r["arch"] == arch]
        per_arch[arch] = {
            "crash_free": np.array([[r["crash_free_fraction"], r["crash_free_lo"],
                                     r["crash_free_hi"]] for r in mine], dtype=float).T,
            "crashes": np.array([[r["crashes_median"], r["crashes_median_lo"],
                                  r["crashes_median_hi"]] for r in mine], dtype=float).T,
        }
        crashes[arch] = [np.array([j.crashes for j in study.group(c, arch)], dtype=float)
                         for c, _ in study.cells]
    k, n = PAPER_AAA_CRASH_FREE
    paper = (f"paper: AAA {k} of {n} crash-free (§4.2)", k / n) if "aaa" in study.archs else None
    life = f" in {study.long_epochs} epochs" if study.long_epochs else ""
    written = study_figures.plot_study_forest(
        labels, per_arch, fig_dir / "forest", paper_crash_free=paper,
        max_crashes=study.long_epochs,
        title=f"Study {study.name}: crash-free runs and median crashes{life}, 95 % CIs")
    written += study_figures.plot_crash_distribution(
        labels, crashes, fig_dir / "crashes", max_crashes=study.long_epochs,
        title=f"Study {study.name}: crashes per run{life}")
    captions = [
        (f"{fig_dir.name}/forest.png",
         "Per cell (rows) and architecture (colour, marker): left, the fraction of runs "
         "with no crash in the long life, 95 % Wilson CI"
         + (", the dashed line the paper's AAA 8 of 11" if paper else "")
         + "; right, the median crashes per run, 95 % bootstrap CI (symlog axis)."),
        (f"{fig_dir.name}/crashes.png",
         "Crashes per run, one point per run, per cell (rows) and architecture (colour); the "
         "black bar is the median; symlog axis (linear below 1, logarithmic above)."),
    ]
    more, more_captions = one_at_a_time.tornado(study, rows, fig_dir,
                                                one_at_a_time.center_values(fig_dir.parent))
    return written + more, captions + more_captions


def summarize(out_dir: str | Path) -> list[Path]:
    """Write the summary of the study stored in ``out_dir`` (see the module docstring) from
    its ``results.csv`` (and ``cells.json``) alone; return the paths written.

    A missing or malformed results.csv (no file, a missing column, a non-numeric count) is a
    one-line :class:`~anticipate.files.RunError` naming the file and what is wrong; nothing
    is
    written then. Rerunning on the same results.csv writes byte-identical files.
    """
    out = Path(out_dir)
    study = read_study(out)
    scen_in = out / scenarios.SCENARIOS  # read (and checked) before anything is written
    lives = scenarios.read_scenarios(scen_in, study) if scen_in.exists() else []
    srows, curves = scenarios.scenario_rows(study, lives, str(scen_in)) if lives else ([], {})
    rows = cell_rows(study)
    comp = comparison_rows(study)
    for old in (out / "figures").glob("scenarios_*"):  # drawn anew below, or no longer
        old.unlink()
    figures, captions = _figures(study, rows, out / "figures")
    more, more_captions = scenarios.plot_scenarios(study, curves, out / "figures")
    figures, captions = figures + more, captions + more_captions
    summary_csv, comparisons_csv, summary_md = (out / "summary.csv", out / "comparisons.csv",
                                                out / "summary.md")
    scen_csv = out / scenarios.SCENARIO_SUMMARY
    if srows:
        files.atomic_write_text(scen_csv, _csv_text(scenarios.summary_header(study.grid_keys),
                                                   srows))
    else:
        scen_csv.unlink(missing_ok=True)
    files.atomic_write_text(summary_csv, _csv_text(summary_columns(study.grid_keys), rows))
    comp_header = ["cell", *study.grid_keys, "overrides", *COMPARISON_COLUMNS]
    files.atomic_write_text(comparisons_csv, _csv_text(comp_header, comp))
    files.atomic_write_text(summary_md, _markdown(study, rows, comp, captions, srows))
    return [summary_csv, comparisons_csv, summary_md, *([scen_csv] if srows else []), *figures]
