"""The ``FOLDER/race`` region: a racing calibration's trials, from its committed trials.csv.

A folder under ``docs/results/`` that holds a raced search's ``trials.csv`` (``anticipate
calibrate`` with ``rungs``: its ``rung``, ``runs``, ``spent`` and ``distance_at_N``
columns) gets one table: how many trials reached each rung and the runs spent, then every
trial of the top rung, best first (the search's choice is the first row), with its settings,
its targeted statistics, its distance and, with ``[observed]``, its plausibility's Bayes
factor against the reference (trial 0, the defaults).
"""

from __future__ import annotations

import math
from pathlib import Path

from anticipate.fmt import MISSING, markdown_table, sig
from anticipate.report.claims import ReportError
from anticipate.report.tables import read_rows

__all__ = ["race_region"]

#: columns of trials.csv that are not a setting
_NOT_SETTINGS = ("trial", "rung", "runs", "spent")


def _cell(text: str) -> str:
    if text in ("", None):
        return MISSING
    try:
        v = float(text)
    except ValueError:
        return text
    return MISSING if math.isnan(v) else sig(v, 3)


def _targets(folder: Path, stats: list[str]) -> list[str]:
    """The targeted statistics: those of the folder's ``calibration.toml`` (the file that
    ran, committed beside its trials), else every statistic."""
    f = folder / "calibration.toml"
    if not f.is_file():
        return stats
    from anticipate.calibration.spec import load_calibration

    names = [t.name for t in load_calibration(f).targets]
    return [c for c in names if c in stats]


def race_region(folder: Path) -> str:
    path = Path(folder) / "trials.csv"
    if not path.is_file():
        raise ReportError(f"{path}: no such table")
    trials = read_rows(path)
    if not trials or "rung" not in trials[0]:
        raise ReportError(f"{path}: not a racing search's trials (no 'rung' column)")
    header = list(trials[0])
    settings = header[1:header.index("rung")]
    dist_cols = [c for c in header if c.startswith("distance_at_")]
    stats = header[header.index("spent") + 1:header.index(dist_cols[0])]
    targets = _targets(Path(folder), stats)
    top = max(int(t["rung"]) for t in trials)
    counts = [sum(1 for t in trials if int(t["rung"]) >= r) for r in range(len(dist_cols))]
    spent = sum(int(t["spent"]) for t in trials)
    runs = [c.removeprefix("distance_at_") for c in dist_cols]
    lines = [f"{len(trials)} trials, {spent} runs spent; trials that reached each rung: "
             + ", ".join(f"{n} at {r} runs" for n, r in zip(counts, runs, strict=True)) + ".",
             ""]
    at_top = sorted((t for t in trials if int(t["rung"]) == top),
                    key=lambda t: (float(t["distance"]), int(t["trial"])))
    bf = "log10_bayes_factor" in header
    cols = ["trial", *settings, *targets, "distance"] + (["× defaults"] if bf else [])
    table = []
    for t in at_top:
        cells = [t["trial"] + (" (defaults)" if t["trial"] == "0" else ""),
                 *(_cell(t[c]) for c in settings), *(_cell(t[c]) for c in targets),
                 _cell(t["distance"])]
        if bf:
            b = t["log10_bayes_factor"]
            cells.append(MISSING if b in ("", "nan") else f"{10 ** float(b):.2g}")
        table.append(cells)
    header = [f"`{c}`" if "." in c else c for c in cols]
    return "\n".join(lines) + "\n" + markdown_table(header, "r" * len(cols), table)
