"""``results.csv`` and ``scenarios.csv``: their one schema, their writer and their reader.

A study writes them when every job is done (:class:`~anticipate.studies.runner.StudyRun`, and a
calibration for each trial); the summary and the calibration read them back
(:func:`~anticipate.studies.tables.read_study`).  Both sides use the columns below, so a column
added to a job's result is added here once.

``results.csv``    ``cell``, one column per grid (or variant) key, then :data:`RESULT_KEYS`: one
                   row per (cell, arch, seed), sorted so
``scenarios.csv``  :data:`SCENARIO_COLUMNS`: one row per (cell, arch, seed, scenario, window of
                   50 epochs) and its crashes, in results.csv's row order
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anticipate import files
from anticipate.files import RunError, atomic_write_text
from anticipate.studies.spec import format_value

__all__ = ["RESULT_COLUMNS", "RESULT_KEYS", "SCENARIO_COLUMNS", "ResultRow", "read_results",
           "results_header", "write_results", "write_scenarios"]

#: a job's result (``result.json``), in the order of its columns in results.csv
RESULT_KEYS = ("arch", "seed", "config_hash", "online_best", "reeval_score", "crashes",
               "start_crashes", "targets", "crash_free", "first_crash_epoch", "frozen_crashes",
               "extended_epochs", "extended_crashes")
#: the columns of results.csv besides the grid keys: the cell, then a job's result
RESULT_COLUMNS = ("cell", *RESULT_KEYS)
#: the columns of ``DIR/scenarios.csv``: one row per (cell, arch, seed, scenario, window)
SCENARIO_COLUMNS = ("cell", "arch", "seed", "scenario", "window_start", "window_epochs",
                    "crashes")


# ------------------------------------------------------------------------------ writing

def results_header(grid_keys: Sequence[str]) -> list[str]:
    """The columns of results.csv: ``cell``, one per grid (or variant) key, then the job's."""
    return ["cell", *grid_keys, *RESULT_KEYS]


def write_results(grid_keys: Sequence[str], rows: Iterable[Any],
                  results: Mapping[tuple[str, int], dict], path: Path) -> None:
    """results.csv, atomically: one row per (cell, arch, seed) of ``rows`` (each with
    ``cell``, ``arch``, ``seed`` and ``key``: :class:`~anticipate.studies.runner.Row`), in
    their order, filled from the job results by key."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(results_header(grid_keys))
    for row in rows:
        r = results[row.key]
        w.writerow([row.cell.id, *(format_value(row.cell.overrides.get(k)) for k in grid_keys),
                    row.arch, row.seed,
                    *(format_value(r[k]) for k in RESULT_KEYS if k not in ("arch", "seed"))])
    atomic_write_text(path, buf.getvalue())


def write_scenarios(rows: Iterable[Any], results: Mapping[tuple[str, int], dict],
                    order: Sequence[str], path: Path) -> None:
    """scenarios.csv, atomically: for each row of results.csv (in its order), each scenario
    (in ``order``) and each window of its life, the crashes in that window."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SCENARIO_COLUMNS)
    for row in rows:
        got = results[row.key]["scenarios"]
        for name in order:
            s = got[name]
            for i, c in enumerate(s["crashes"]):
                start = i * s["window"]
                w.writerow([row.cell.id, row.arch, row.seed, name, start,
                            min(s["window"], s["epochs"] - start), c])
    atomic_write_text(path, buf.getvalue())


# ------------------------------------------------------------------------------ reading

@dataclass(frozen=True)
class ResultRow:
    """One row of results.csv as read back: what the summary uses of it (None: the cell was
    empty)."""

    cell: str
    arch: str
    seed: int
    crashes: int
    crash_free: bool
    first_crash_epoch: int | None
    frozen_crashes: int | None
    extended_epochs: int | None
    extended_crashes: int | None
    grid: tuple[str, ...]  # the grid columns' values, as written
    online_best: float | None = None  # the on-line best fitness of the last generation


def _int(path: Path, line: int, column: str, text: str, optional: bool) -> int | None:
    t = text.strip()
    if t == "":
        if optional:
            return None
        raise RunError(f"{path} line {line}: {column} is empty")
    try:
        v = float(t)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v == int(v)):
        raise RunError(f"{path} line {line}: {column} = {t!r} is not a whole number")
    if v < 0:
        raise RunError(f"{path} line {line}: {column} = {t!r} is negative")
    return int(v)


def _float(path: Path, line: int, column: str, text: str) -> float | None:
    t = text.strip()
    if t == "":
        return None
    try:
        v = float(t)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise RunError(f"{path} line {line}: {column} = {t!r} is not a finite number")
    return v


def checked_header(path: Path, table: list[list[str]], required: Sequence[str],
                   name: str) -> list[str]:
    """The stripped header of a study's CSV ``table`` read from ``path``, once it is there and
    holds every ``required`` column; else a one-line RunError saying it is not a ``name`` of
    `anticipate study`."""
    if not table or not any(c.strip() for c in table[0]):
        raise RunError(f"{path} is empty: no header line")
    header = [h.strip() for h in table[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise RunError(f"{path} lacks the column{'s' * (len(missing) > 1)} "
                       f"{', '.join(missing)}: not a {name} of `anticipate study`")
    return header


def read_results(path: Path) -> tuple[list[str], list[ResultRow]]:
    """results.csv read and checked row by row: its grid keys (the columns besides
    :data:`RESULT_COLUMNS`) and its rows; a malformed file is a one-line RunError naming the
    line."""
    if not path.exists():
        raise RunError(f"{path} does not exist: not a study directory, or no job of the study has "
                       "finished yet")
    table = files.read_input_csv(path, "results table")
    header = checked_header(path, table, RESULT_COLUMNS, "results.csv")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise RunError(f"{path}: the column{'s' * (len(dup) > 1)} {', '.join(dup)} "
                       "appear more than once")
    grid_keys = [h for h in header if h not in RESULT_COLUMNS]
    col = {h: i for i, h in enumerate(header)}
    jobs: list[ResultRow] = []
    seen: dict[tuple[str, str, int], int] = {}
    for line, row in enumerate(table[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise RunError(f"{path} line {line}: {len(row)} values for {len(header)} columns")
        get = {h: row[i] for h, i in col.items()}
        cell, arch = get["cell"].strip(), get["arch"].strip()
        for name, v in (("cell", cell), ("arch", arch)):
            if not v:
                raise RunError(f"{path} line {line}: {name} is empty")
        free = get["crash_free"].strip().lower()
        if free not in ("yes", "no"):
            raise RunError(f"{path} line {line}: crash_free = {get['crash_free']!r} is neither "
                           "yes nor no")
        job = ResultRow(
            cell=cell, arch=arch,
            seed=_int(path, line, "seed", get["seed"], False),
            crashes=_int(path, line, "crashes", get["crashes"], False),
            crash_free=free == "yes",
            first_crash_epoch=_int(path, line, "first_crash_epoch", get["first_crash_epoch"],
                                   True),
            frozen_crashes=_int(path, line, "frozen_crashes", get["frozen_crashes"], True),
            extended_epochs=_int(path, line, "extended_epochs", get["extended_epochs"], True),
            extended_crashes=_int(path, line, "extended_crashes", get["extended_crashes"], True),
            grid=tuple(get[k] for k in grid_keys),
            online_best=_float(path, line, "online_best", get["online_best"]),
        )
        key = (cell, arch, job.seed)
        if key in seen:
            raise RunError(f"{path} line {line}: cell {cell}, arch {arch}, seed {job.seed} "
                           f"appears twice (first on line {seen[key]})")
        seen[key] = line
        jobs.append(job)
    if not jobs:
        raise RunError(f"{path} holds no job yet: nothing to summarize")
    return grid_keys, jobs
