"""The committed tables of one study, read once and recomputed from the per-run rows.

A study folder under ``docs/results/`` holds ``results.csv`` (one row a run) and, where the
study ran them, ``scenarios.csv`` (crashes per window of the adaptation scenarios). Every
statistic the report prints is computed here from those two, by the same functions (and the
same seeded bootstraps) that ``anticipate study`` uses, so the report and a study's own
``summary.csv`` agree to the bit. :func:`stale_tables` says where a committed summary no
longer matches its per-run rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate.files import read_input_csv
from anticipate.report.claims import ReportError
from anticipate.studies.jobs import SCENARIO_SWITCH
from anticipate.studies.scenarios import COMPARE, Life, read_scenarios, scenario_rows
from anticipate.studies.tables import StudyTables, cell_rows, comparison_rows, read_study

__all__ = ["Span", "StoredStudy", "load_study", "read_rows", "stale_tables"]

RESULTS = "results.csv"
SCENARIOS = "scenarios.csv"
#: the committed summaries and the rows of the recomputation they must equal
SUMMARIES = ("summary.csv", "comparisons.csv", "scenario_summary.csv")


@dataclass(frozen=True)
class Span:
    """One run's crashes right after a scenario's switch and in its last epochs."""

    seed: int
    after: int  # crashes in epochs [SWITCH, SWITCH + COMPARE)
    last: int  # crashes in the last COMPARE epochs
    after_switch_total: int  # crashes in every epoch from the switch on


@dataclass(frozen=True)
class StoredStudy:
    """A study's per-run rows and everything recomputed from them."""

    path: Path
    study: StudyTables
    cells: list[dict]  # summary.csv's rows, recomputed
    comparisons: list[dict]  # comparisons.csv's rows, recomputed
    scenarios: list[dict]  # scenario_summary.csv's rows, recomputed (empty: no scenarios)
    lives: tuple[Life, ...]

    def row(self, cell: str, arch: str) -> dict | None:
        return next((r for r in self.cells if r["cell"] == cell and r["arch"] == arch), None)

    def comparison(self, cell: str) -> dict | None:
        return next((r for r in self.comparisons if r["cell"] == cell), None)

    def scenario(self, cell: str, arch: str, scenario: str) -> dict | None:
        return next((r for r in self.scenarios if r["cell"] == cell and r["arch"] == arch
                     and r["scenario"] == scenario and r["n"]), None)

    def runs(self, cell: str, arch: str) -> list:
        return self.study.group(cell, arch)

    def spans(self, cell: str, arch: str, scenario: str) -> list[Span]:
        """Per run (in seed order): the crashes the Fig. 5 counts compare."""
        out = []
        for v in sorted(self.lives, key=lambda v: v.seed):
            if (v.cell, v.arch, v.scenario) != (cell, arch, scenario):
                continue
            end = v.epochs
            after = v.crashes_in(SCENARIO_SWITCH, SCENARIO_SWITCH + COMPARE)
            last = v.crashes_in(end - COMPARE, end)
            total = v.crashes_in(SCENARIO_SWITCH, end)
            if after is None or last is None or total is None:
                raise ReportError(f"{self.path / SCENARIOS}: the windows of seed {v.seed} "
                                  f"({arch}, {scenario}) do not cover epochs "
                                  f"{SCENARIO_SWITCH}-{SCENARIO_SWITCH + COMPARE - 1} and the "
                                  f"last {COMPARE}")
            out.append(Span(v.seed, after, last, total))
        return out


def load_study(path: str | Path) -> StoredStudy:
    """The study stored in ``path``: results.csv (and scenarios.csv when there), read and
    checked, with its summary rows recomputed."""
    p = Path(path)
    if not (p / RESULTS).exists():
        raise ReportError(f"{p / RESULTS}: no such table (the report reads the committed "
                          f"results of every study it cites)")
    study = read_study(p)
    lives: tuple[Life, ...] = ()
    scen: list[dict] = []
    if (p / SCENARIOS).exists():  # a FIFO or a device there is refused when read
        lives = tuple(read_scenarios(p / SCENARIOS, study))
        scen, _ = scenario_rows(study, lives)
    return StoredStudy(p, study, cell_rows(study), comparison_rows(study), scen, lives)


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a committed table as dicts keyed by its header, read through the
    input-file checks (:func:`anticipate.files.read_input_csv`)."""
    table = read_input_csv(path, "results table")
    if not table:
        raise ReportError(f"{path} is empty: no header line")
    return [dict(zip(table[0], row, strict=False)) for row in table[1:] if row]


def _same(text: str, value: object) -> bool:
    if isinstance(value, (float, np.floating)):
        if math.isnan(value):
            return text == ""
        try:
            return float(text) == float(value)
        except ValueError:
            return False
    if value is None:
        return text == ""
    if isinstance(value, bool):
        return text in ("yes", "true", "True") if value else text in ("no", "false", "False")
    return text == str(value)


def stale_tables(tables: StoredStudy) -> list[str]:
    """One line per committed summary cell that differs from its recomputation from
    results.csv and scenarios.csv (a summary left behind by an edit of the rows)."""
    found = []
    for name, rows in zip(SUMMARIES, (tables.cells, tables.comparisons, tables.scenarios),
                          strict=True):
        path = tables.path / name
        if not path.is_file():
            continue
        committed = read_rows(path)
        if len(committed) != len(rows):
            found.append(f"{path}: {len(committed)} rows, its regeneration from the per-run "
                         f"tables has {len(rows)}")
            continue
        for line, (old, new) in enumerate(zip(committed, rows, strict=True), start=2):
            for key, text in old.items():
                if key in new and not _same(text, new[key]):
                    found.append(f"{path}:{line}: {key} is {text!r}, its regeneration from "
                                 f"the per-run tables gives {new[key]!r}")
    return found
