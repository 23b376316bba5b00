"""A study's stored tables, read and checked, and the statistics of its cells.

:func:`read_study` reads what ``anticipate study`` stored in ``DIR`` and nothing else (no
champion, no config, no simulation, no numba kernel)::

    results.csv      one row per job (cell, arch, seed): crashes, crash-free, frozen control...
    cells.json       the study's name, grid keys, architectures, runs, long_epochs and cells
                     (optional: without it the cells and architectures come from results.csv,
                     and "at most 10 crashes" is not scaled to the life's length)
    skipped.json     the cells left out for want of a data file (optional; a listed cell with
                     rows in results.csv is not skipped)

:func:`cell_rows` gives one row per (cell, arch) of the cells that ran, :func:`comparison_rows`
one per cell comparing two architectures; :mod:`anticipate.studies.summary` writes them.

Statistics (:mod:`anticipate.protocol.stats`): percentile bootstrap with
:data:`N_RESAMPLES` resamples at level :data:`LEVEL`; each bootstrap's generator is seeded from
its coordinates (cell, arch, quantity), and each group of runs is taken in seed order, so the
numbers depend on the rows of results.csv only, not on their order. The ``crash_free`` column
is used as the study wrote it. p-values and CIs are per cell, not corrected for the number of
cells.
"""

from __future__ import annotations

import json
import math
import re
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import rankdata

from anticipate import files
from anticipate.files import RunError
from anticipate.protocol import stats
from anticipate.studies.results import RESULT_COLUMNS, ResultRow, read_results

__all__ = [
    "COMPARISON_COLUMNS",
    "LEVEL",
    "N_RESAMPLES",
    "RESULT_COLUMNS",
    "ResultRow",
    "StudyTables",
    "bootstrap_seed",
    "cell_rows",
    "compared_pair",
    "comparison_rows",
    "few_crashes_max",
    "grid_values",
    "overrides_in_words",
    "read_study",
    "summary_columns",
]

RESULTS = "results.csv"
CELLS = "cells.json"
SKIPPED = "skipped.json"
LEVEL = 0.95  # confidence level of every interval
N_RESAMPLES = 10_000  # resamples of every bootstrap
FEW_CRASHES_PER_1000 = 10  # "at most 10 crashes" in a 1000-epoch life, scaled to long_epochs

#: the columns of comparisons.csv after ``cell``, the grid keys and ``overrides``
COMPARISON_COLUMNS = (
    "arch_a", "arch_b", "n_a", "n_b", "crashes_median_a", "crashes_median_b",
    "mann_whitney_u", "mann_whitney_p", "cliffs_delta", "cliffs_delta_lo", "cliffs_delta_hi",
    "fewer_crashes",
)

_STATS_COLUMNS = (
    "n",
    "crashes_median", "crashes_median_lo", "crashes_median_hi",
    "crashes_mean", "crashes_mean_lo", "crashes_mean_hi",
    "crash_free", "crash_free_fraction", "crash_free_lo", "crash_free_hi",
    "few_crashes_max", "few_crashes", "few_crashes_fraction", "few_crashes_lo", "few_crashes_hi",
    "frozen_n", "frozen_crashes_median",
    "learning_minus_frozen_median", "learning_minus_frozen_lo", "learning_minus_frozen_hi",
    "wilcoxon_statistic", "wilcoxon_p",
    "first_crash_epoch_median",
    "extended_epochs", "extended_n", "extended_crash_free",
    "online_best_mean", "online_best_lo", "online_best_hi",
)


def summary_columns(grid_keys: Sequence[str]) -> list[str]:
    """The header of summary.csv for a study with these grid keys."""
    return ["cell", *grid_keys, "overrides", "arch", *_STATS_COLUMNS]


# ------------------------------------------------------------------------------ reading

@dataclass(frozen=True)
class StudyTables:
    """A study as its stored tables describe it."""

    name: str
    grid_keys: tuple[str, ...]
    archs: tuple[str, ...]
    runs: int | None  # runs per (cell, arch) the study asked for (None: unknown)
    long_epochs: int | None  # epochs of a long life (None: unknown, no cells.json)
    cells: tuple[tuple[str, dict], ...]  # (cell id, its overrides), in the study's order
    jobs: tuple[ResultRow, ...]
    #: the cells left out for want of a data file: (cell id, overrides, ((key, value), ...))
    skipped: tuple[tuple[str, dict, tuple[tuple[str, str], ...]], ...] = ()

    def group(self, cell: str, arch: str) -> list[ResultRow]:
        """The jobs of one (cell, arch), in seed order."""
        return sorted((j for j in self.jobs if j.cell == cell and j.arch == arch),
                      key=lambda j: j.seed)


def _natural(s: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def _read_cells(path: Path) -> dict | None:
    if not path.exists():
        return None
    try:
        data = json.loads(files.read_input_text(path, "study cells file"))
    except json.JSONDecodeError as e:
        raise RunError(f"{path} is not valid JSON ({e.msg} at line {e.lineno})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise RunError(f"cannot read {path} ({getattr(e, 'strerror', None) or e})") from None

    def bad(what: str) -> RunError:
        return RunError(f"{path}: {what}: not a cells.json of `anticipate study`")

    if not isinstance(data, dict):
        raise bad("not a JSON object")
    cells = data.get("cells")
    if not isinstance(cells, list) or not all(
            isinstance(c, dict) and isinstance(c.get("id"), str)
            and isinstance(c.get("overrides", {}), dict) for c in cells):
        raise bad('"cells" must be a list of {"id": ..., "overrides": {...}}')
    archs = data.get("archs", [])
    if not isinstance(archs, list) or not all(isinstance(a, str) for a in archs):
        raise bad('"archs" must be a list of names')
    for key in ("runs", "long_epochs"):
        v = data.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise bad(f'"{key}" must be a positive integer, got {v!r}')
    return data


def _read_skipped(path: Path, jobs: Sequence[ResultRow]) -> tuple:
    """The cells ``skipped.json`` lists that have no row in results.csv (a rerun that found
    their data files ran them), as :attr:`StudyTables.skipped`; none without the file."""
    if not path.exists():
        return ()
    try:
        doc = json.loads(files.read_input_text(path, "skipped-cells file"))
    except json.JSONDecodeError as e:
        raise RunError(f"{path} is not valid JSON ({e.msg} at line {e.lineno})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise RunError(f"cannot read {path} ({getattr(e, 'strerror', None) or e})") from None
    cells = doc.get("cells") if isinstance(doc, dict) else None
    ok = isinstance(cells, list) and all(
        isinstance(c, dict) and isinstance(c.get("id"), str)
        and isinstance(c.get("overrides", {}), dict) and isinstance(c.get("missing", []), list)
        and all(isinstance(m, dict) and {"key", "value"} <= set(m) for m in c.get("missing", []))
        for c in cells)
    if not ok:
        raise RunError(f'{path}: "cells" must be a list of {{"id": ..., "overrides": {{...}}, '
                       '"missing": [{"key": ..., "value": ...}]}: not a skipped.json of '
                       "`anticipate study`")
    ran = {j.cell for j in jobs}
    return tuple((c["id"], dict(c.get("overrides", {})),
                  tuple((str(m["key"]), str(m["value"])) for m in c.get("missing", [])))
                 for c in cells if c["id"] not in ran)


def read_study(out_dir: str | Path) -> StudyTables:
    """The study stored in ``out_dir``: results.csv, checked row by row, and cells.json and
    skipped.json when they are there (the cells skipped are not among :attr:`StudyTables.cells`).
    A missing or malformed file is a one-line :class:`~anticipate.files.RunError`
    naming the file (and line) and what is wrong."""
    out = Path(out_dir)
    results = out / RESULTS
    grid_keys, jobs = read_results(results)
    meta = _read_cells(out / CELLS)
    skipped = _read_skipped(out / SKIPPED, jobs)
    if meta is None:
        cell_ids = sorted({j.cell for j in jobs}, key=_natural)
        first = {j.cell: j for j in reversed(jobs)}
        cells = tuple((c, {k: v for k, v in zip(grid_keys, first[c].grid, strict=True) if v})
                      for c in cell_ids)
        archs = tuple(sorted({j.arch for j in jobs}))
        return StudyTables(out.name, tuple(grid_keys), archs, None, None, cells, tuple(jobs),
                     skipped)
    left_out = {c for c, _, _ in skipped}
    cells = tuple((c["id"], dict(c.get("overrides", {}))) for c in meta["cells"]
                  if c["id"] not in left_out)
    ids = {c for c, _ in cells}
    archs = tuple(meta.get("archs") or sorted({j.arch for j in jobs}))
    for j in jobs:
        if j.cell not in ids:
            raise RunError(f"{results}: cell {j.cell!r} (seed {j.seed}) is not a cell of "
                           f"{out / CELLS}")
        if j.arch not in archs:
            raise RunError(f"{results}: arch {j.arch!r} (cell {j.cell}, seed {j.seed}) is not "
                           f"one of the study's archs ({', '.join(archs)}) in {out / CELLS}")
    return StudyTables(str(meta.get("name") or out.name), tuple(grid_keys), archs, meta.get("runs"),
                 meta.get("long_epochs"), cells, tuple(jobs), skipped)


# ------------------------------------------------------------------------------ statistics

def bootstrap_seed(*coords: str) -> int:
    """A bootstrap's seed from its coordinates (cell, arch, quantity): fixed, and different
    for every quantity, so no two intervals share their resamples."""
    return zlib.crc32("/".join(coords).encode())


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v, sort_keys=True)
    return str(v)


def overrides_in_words(overrides: Mapping) -> str:
    """``key = value, ...`` in the study's order; no override: ``defaults``."""
    if not overrides:
        return "defaults"
    return ", ".join(f"{k} = {_value(v)}" for k, v in overrides.items())


def few_crashes_max(long_epochs: int | None) -> int:
    """The most crashes that count as "few": 10 per 1000 epochs of the long life, as
    ``reproduce`` counts them (``10 * long_epochs // 1000``); 10 when the length is unknown."""
    if long_epochs is None:
        return FEW_CRASHES_PER_1000
    return FEW_CRASHES_PER_1000 * long_epochs // 1000


def grid_values(study: StudyTables, cell: str, overrides: Mapping) -> list[str]:
    for j in study.jobs:
        if j.cell == cell:
            return list(j.grid)
    return [_value(overrides[k]) if k in overrides else "" for k in study.grid_keys]


def _direction(d: np.ndarray) -> float:
    """The sign of W+ - W- of the paired differences ``d`` (the direction the Wilcoxon test
    sees): negative when learning avoids crashes, 0 when all differences are zero."""
    d = d[d != 0]
    if d.size == 0:
        return 0.0
    r = rankdata(np.abs(d))
    return float(np.sign(r[d > 0].sum() - r[d < 0].sum()))


def _median(values: Sequence[float]) -> float:
    return float(np.median(values)) if len(values) else math.nan


def cell_rows(study: StudyTables) -> list[dict]:
    """One dict per (cell, arch), keyed by :func:`summary_columns` (NaN / None: no value),
    plus ``_direction`` (not written): the sign of the learning - frozen rank sums."""
    rows = []
    few_max = few_crashes_max(study.long_epochs)
    for cell, overrides in study.cells:
        grid = dict(zip(study.grid_keys, grid_values(study, cell, overrides), strict=True))
        for arch in study.archs:
            jobs = study.group(cell, arch)
            c = np.array([j.crashes for j in jobs], dtype=float)
            med = stats.bootstrap_median_ci(c, LEVEL, N_RESAMPLES,
                                            bootstrap_seed(cell, arch, "crashes"))
            mean = stats.bootstrap_mean_ci(c, LEVEL, N_RESAMPLES,
                                           bootstrap_seed(cell, arch, "crashes-mean"))
            best = stats.bootstrap_mean_ci([j.online_best for j in jobs
                                            if j.online_best is not None], LEVEL, N_RESAMPLES,
                                           bootstrap_seed(cell, arch, "online-best"))
            k_free = sum(j.crash_free for j in jobs)
            k_few = int((c <= few_max).sum())
            free = stats.wilson_ci(k_free, len(jobs), LEVEL)
            few = stats.wilson_ci(k_few, len(jobs), LEVEL)
            paired = [(j.crashes, j.frozen_crashes) for j in jobs if j.frozen_crashes is not None]
            diff = (math.nan,) * 3
            w = (math.nan, math.nan)
            direction = 0.0
            if paired:
                learn, frozen = np.array(paired, dtype=float).T
                diff = stats.paired_median_difference(learn, frozen, LEVEL, N_RESAMPLES,
                                                      bootstrap_seed(cell, arch, "learning-frozen"))
                w = stats.paired_wilcoxon(learn, frozen)
                direction = _direction(learn - frozen)
            firsts = [j.first_crash_epoch for j in jobs if j.first_crash_epoch is not None]
            ext = [j for j in jobs if j.extended_crashes is not None]
            ext_epochs = max((j.extended_epochs or 0 for j in ext), default=0)
            rows.append({
                "cell": cell, **grid, "overrides": overrides_in_words(overrides), "arch": arch,
                "n": len(jobs),
                "crashes_median": med[0], "crashes_median_lo": med[1],
                "crashes_median_hi": med[2],
                "crashes_mean": mean[0], "crashes_mean_lo": mean[1], "crashes_mean_hi": mean[2],
                "crash_free": k_free, "crash_free_fraction": free[0], "crash_free_lo": free[1],
                "crash_free_hi": free[2],
                "few_crashes_max": few_max, "few_crashes": k_few, "few_crashes_fraction": few[0],
                "few_crashes_lo": few[1], "few_crashes_hi": few[2],
                "frozen_n": len(paired),
                "frozen_crashes_median": _median([f for _, f in paired]),
                "learning_minus_frozen_median": diff[0], "learning_minus_frozen_lo": diff[1],
                "learning_minus_frozen_hi": diff[2],
                "wilcoxon_statistic": w[0], "wilcoxon_p": w[1],
                "first_crash_epoch_median": _median(firsts),
                "extended_epochs": ext_epochs or None, "extended_n": len(ext),
                "extended_crash_free": sum(j.extended_crashes == 0 for j in ext),
                "online_best_mean": best[0], "online_best_lo": best[1],
                "online_best_hi": best[2],
                "_direction": direction,
            })
    return rows


def compared_pair(archs: Sequence[str]) -> tuple[str, str] | None:
    """The two architectures compared per cell: auto-teaching vs AAA when both are in the
    study (in that order, as ``reproduce`` compares them), else the study's two, else none."""
    if "autoteaching" in archs and "aaa" in archs:
        return "autoteaching", "aaa"
    if len(archs) == 2:
        return archs[0], archs[1]
    return None


def comparison_rows(study: StudyTables) -> list[dict]:
    """One dict per cell comparing the crashes of :func:`compared_pair`'s ``a`` and ``b``:
    Mann-Whitney U (of ``a``) and two-sided p; Cliff's delta of ``a`` against ``b`` with its
    bootstrap CI (positive: ``a`` crashes more); ``fewer_crashes``: the architecture whose
    crashes the delta CI puts lower, or ``unclear`` when it includes 0. Empty without a pair."""
    pair = compared_pair(study.archs)
    if pair is None:
        return []
    a, b = pair
    rows = []
    for cell, overrides in study.cells:
        ca = np.array([j.crashes for j in study.group(cell, a)], dtype=float)
        cb = np.array([j.crashes for j in study.group(cell, b)], dtype=float)
        row = {"cell": cell,
               **dict(zip(study.grid_keys, grid_values(study, cell, overrides), strict=True)),
               "overrides": overrides_in_words(overrides), "arch_a": a, "arch_b": b,
               "n_a": ca.size, "n_b": cb.size, "crashes_median_a": _median(ca),
               "crashes_median_b": _median(cb)}
        u = p = math.nan
        delta = (math.nan,) * 3
        if ca.size and cb.size:
            u, p = stats.mann_whitney(ca, cb)
            delta = stats.cliffs_delta_ci(ca, cb, LEVEL, N_RESAMPLES,
                                          bootstrap_seed(cell, a, b, "cliff"))
        fewer = "unclear"
        if delta[1] > 0:
            fewer = b
        elif delta[2] < 0:
            fewer = a
        row.update({"mann_whitney_u": u, "mann_whitney_p": p, "cliffs_delta": delta[0],
                    "cliffs_delta_lo": delta[1], "cliffs_delta_hi": delta[2],
                    "fewer_crashes": fewer})
        rows.append(row)
    return rows
