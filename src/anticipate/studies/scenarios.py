"""The adaptation scenarios of a study (paper §4.3, Fig. 5): scenarios.csv read back, and the
statistics and figures of each (cell, arch, scenario).

With ``scenarios = true`` every job's champion lives the three scenarios ``reproduce`` lives
at its paper scale, learning on, for 1000 epochs whatever the study's ``long_epochs`` (the
paper's figure): 100 epochs of one wall colour, then the switch (:mod:`anticipate.studies.jobs`,
``SCENARIO_*``).  ``DIR/scenarios.csv`` holds its crashes per window of 50 epochs.  From it
alone (no champion, no kernel):

- :func:`read_scenarios`: the table, checked row by row; a malformed one is a one-line
  :class:`~anticipate.files.RunError` naming the file and line.
- :func:`scenario_rows`: per (cell, arch, scenario), the crash rate per window (crashes per
  epoch), mean over runs with a percentile bootstrap band over runs, and the paired test
  the paper's reading asks for ("the number of crashes gradually decreases"): per run, the
  crashes in the :data:`COMPARE` epochs right after the switch against the last
  :data:`COMPARE`, Wilcoxon signed-rank p and the median paired difference with its bootstrap
  CI; ``crash_rate`` says ``falls`` (CI above 0), ``rises`` (CI below 0) or ``no fall``.
- :func:`plot_scenarios`: one figure per (cell, arch), the three scenarios' mean crash rate
  with its band and the switch (:func:`anticipate.viz.plots.plot_crash_rate`).

Bootstraps are seeded from their coordinates (:func:`anticipate.studies.tables._seed`) and
take each group's runs in seed order: the same table, in any row order, gives the same bits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import files
from anticipate.files import RunError
from anticipate.protocol import stats
from anticipate.studies.jobs import SCENARIO_SWITCH
from anticipate.studies.results import SCENARIO_COLUMNS, checked_header
from anticipate.studies.tables import (
    LEVEL,
    N_RESAMPLES,
    StudyTables,
    bootstrap_seed,
    grid_values,
)
from anticipate.studies.tables import overrides_in_words as _words
from anticipate.viz import plots

__all__ = ["COMPARE", "ORDER", "SUMMARY_COLUMNS", "Life", "plot_scenarios", "read_scenarios",
           "scenario_rows", "summary_header"]

SCENARIOS = "scenarios.csv"
SCENARIO_SUMMARY = "scenario_summary.csv"
#: epochs compared per run: right after the switch, and the last of the life (paper §4.3: "no
#: crash takes place during the last 100 epochs")
COMPARE = 100
#: the scenarios in the order of ``reproduce``'s (others, from another build, sorted after)
ORDER = ("white_then_dark", "white_then_alternate", "dark_then_alternate")
#: what each scenario is, in words (summary.md)
DESCRIPTIONS = {
    "white_then_dark": f"{SCENARIO_SWITCH} epochs of white walls, then dark ones (Fig. 5-left)",
    "white_then_alternate": f"{SCENARIO_SWITCH} epochs of white walls, then dark and white by "
                            f"turns every {SCENARIO_SWITCH} (Fig. 5-right)",
    "dark_then_alternate": f"{SCENARIO_SWITCH} epochs of dark walls, then white and dark by "
                           f"turns every {SCENARIO_SWITCH} (the reverse)",
}
#: the columns of scenario_summary.csv after the cell, its grid keys and overrides
SUMMARY_COLUMNS = ("arch", "scenario", "n", "after_switch_mean", "last_mean",
                   "difference_median", "difference_lo", "difference_hi",
                   "wilcoxon_statistic", "wilcoxon_p", "crash_rate")


def summary_header(grid_keys: Sequence[str]) -> list[str]:
    """The header of scenario_summary.csv for a study with these grid keys."""
    return ["cell", *grid_keys, "overrides", *SUMMARY_COLUMNS]


@dataclass(frozen=True)
class Life:
    """One run's life in one scenario: its windows (first epoch, length) and their crashes."""

    cell: str
    arch: str
    seed: int
    scenario: str
    starts: tuple[int, ...]
    lengths: tuple[int, ...]
    crashes: tuple[int, ...]

    @property
    def epochs(self) -> int:
        return self.starts[-1] + self.lengths[-1]

    def crashes_in(self, lo: int, hi: int) -> int | None:
        """Crashes in epochs ``[lo, hi)``; None unless whole windows cover exactly that."""
        inside = [i for i, s in enumerate(self.starts)
                  if s >= lo and s + self.lengths[i] <= hi]
        if not inside or sum(self.lengths[i] for i in inside) != hi - lo:
            return None
        return sum(self.crashes[i] for i in inside)


# ------------------------------------------------------------------------------ reading

def _whole(path: Path, line: int, column: str, text: str, least: int) -> int:
    t = text.strip()
    try:
        v = int(t)
    except ValueError:
        raise RunError(f"{path} line {line}: {column} = {t!r} is not a whole number") from None
    if v < least:
        raise RunError(f"{path} line {line}: {column} = {t!r} is below {least}")
    return v


def read_scenarios(path: str | Path, study: StudyTables | None = None) -> list[Life]:
    """The lives of ``scenarios.csv``, one per (cell, arch, seed, scenario), sorted so.  Each
    row is checked (whole numbers, at most as many crashes as epochs in its window, no window
    twice), each life's windows must follow one another from epoch 0, and with ``study``
    every cell and arch must be the study's.  Anything else is a one-line RunError."""
    path = Path(path)
    table = files.read_input_csv(path, "scenarios table")
    header = checked_header(path, table, SCENARIO_COLUMNS, "scenarios.csv")
    col = {h: i for i, h in enumerate(header)}
    windows: dict[tuple, dict[int, tuple[int, int, int]]] = {}  # life -> start -> (len, c, line)
    cells = {c for c, _ in study.cells} if study is not None else None
    for line, row in enumerate(table[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise RunError(f"{path} line {line}: {len(row)} values for {len(header)} columns")
        get = {h: row[col[h]].strip() for h in SCENARIO_COLUMNS}
        for name in ("cell", "arch", "scenario"):
            if not get[name]:
                raise RunError(f"{path} line {line}: {name} is empty")
        if cells is not None and get["cell"] not in cells:
            raise RunError(f"{path} line {line}: cell {get['cell']!r} is not a cell of the study")
        if study is not None and get["arch"] not in study.archs:
            raise RunError(f"{path} line {line}: arch {get['arch']!r} is not one of the "
                           f"study's archs ({', '.join(study.archs)})")
        seed = _whole(path, line, "seed", get["seed"], 1)
        start = _whole(path, line, "window_start", get["window_start"], 0)
        length = _whole(path, line, "window_epochs", get["window_epochs"], 1)
        crashes = _whole(path, line, "crashes", get["crashes"], 0)
        if crashes > length:
            raise RunError(f"{path} line {line}: {crashes} crashes in a window of {length} "
                           "epochs")
        life = windows.setdefault((get["cell"], get["arch"], seed, get["scenario"]), {})
        if start in life:
            raise RunError(f"{path} line {line}: cell {get['cell']}, arch {get['arch']}, seed "
                           f"{seed}, scenario {get['scenario']}, window {start} appears twice "
                           f"(first on line {life[start][2]})")
        life[start] = (length, crashes, line)
    lives = []
    for (cell, arch, seed, scenario), w in windows.items():
        expect = 0
        for start in sorted(w):
            if start != expect:
                raise RunError(f"{path} line {w[start][2]}: window_start = {start}, but the "
                               f"windows of cell {cell}, arch {arch}, seed {seed}, scenario "
                               f"{scenario} before it end at epoch {expect}")
            expect = start + w[start][0]
        starts = tuple(sorted(w))
        lives.append(Life(cell, arch, seed, scenario, starts, tuple(w[s][0] for s in starts),
                          tuple(w[s][1] for s in starts)))
    if not lives:
        raise RunError(f"{path} holds no scenario life")
    return sorted(lives, key=lambda v: (v.cell, v.arch, v.seed, _rank(v.scenario)))


def _rank(name: str) -> tuple:
    return (ORDER.index(name), "") if name in ORDER else (len(ORDER), name)


# ------------------------------------------------------------------------------ statistics

def _group(path: str, lives: list[Life]) -> None:
    """The lives of one (cell, arch, scenario) must share their windows."""
    for v in lives[1:]:
        if (v.starts, v.lengths) != (lives[0].starts, lives[0].lengths):
            raise RunError(f"{path}: cell {v.cell}, arch {v.arch}, scenario {v.scenario}: seed "
                           f"{v.seed} has other windows than seed {lives[0].seed}")


def _word(lo: float, hi: float) -> str:
    if lo > 0:
        return "falls"
    if hi < 0:
        return "rises"
    return "no fall"


def scenario_rows(study: StudyTables, lives: Sequence[Life],
                  source: str = SCENARIOS) -> tuple[list[dict], dict[tuple[str, str, str], dict]]:
    """Per (cell, arch, scenario) of ``lives`` in the study's order: a row of
    scenario_summary.csv (:func:`summary_header`; NaN / None: no value) and the curve
    ``{"starts", "lengths", "mean", "lo", "hi"}`` of its crash rate per window (crashes per
    epoch, mean over runs, percentile bootstrap band over runs).

    Per run, ``after`` is the crashes in epochs ``[SWITCH, SWITCH + COMPARE)`` and ``last``
    in the last :data:`COMPARE`; the row gives their means, the median of ``after - last``
    with its bootstrap CI (positive: fewer crashes at the end), the paired Wilcoxon
    signed-rank statistic and p (:func:`~anticipate.protocol.stats.paired_wilcoxon`), and
    ``crash_rate``, that CI in a word (``falls``, ``rises``, ``no fall``)."""
    names = sorted({v.scenario for v in lives}, key=_rank)
    by: dict[tuple[str, str, str], list[Life]] = {}
    for v in sorted(lives, key=lambda v: v.seed):
        by.setdefault((v.cell, v.arch, v.scenario), []).append(v)
    rows, curves = [], {}
    for cell, overrides in study.cells:
        grid = dict(zip(study.grid_keys, grid_values(study, cell, overrides), strict=True))
        for arch in study.archs:
            for name in names:
                group = by.get((cell, arch, name), [])
                row = {"cell": cell, **grid, "overrides": _words(overrides), "arch": arch,
                       "scenario": name, "n": len(group), "after_switch_mean": math.nan,
                       "last_mean": math.nan, "difference_median": math.nan,
                       "difference_lo": math.nan, "difference_hi": math.nan,
                       "wilcoxon_statistic": math.nan, "wilcoxon_p": math.nan, "crash_rate": ""}
                rows.append(row)
                if not group:
                    continue
                _group(source, group)
                first = group[0]
                rate = np.array([v.crashes for v in group], dtype=float) / np.array(first.lengths)
                band = [stats.bootstrap_mean_ci(rate[:, i], LEVEL, N_RESAMPLES,
                                                bootstrap_seed(cell, arch, name, f"rate{s}"))
                        for i, s in enumerate(first.starts)]
                curves[(cell, arch, name)] = {
                    "starts": np.array(first.starts), "lengths": np.array(first.lengths),
                    **{k: np.array([b[j] for b in band]) for j, k in enumerate(("mean", "lo",
                                                                                  "hi"))}}
                end = first.epochs
                after = [v.crashes_in(SCENARIO_SWITCH, SCENARIO_SWITCH + COMPARE) for v in group]
                last = [v.crashes_in(end - COMPARE, end) for v in group]
                if None in after or None in last or end - COMPARE < SCENARIO_SWITCH:
                    continue  # windows that do not cover both spans: no test
                a, b = np.array(after, dtype=float), np.array(last, dtype=float)
                diff = stats.paired_median_difference(
                    a, b, LEVEL, N_RESAMPLES, bootstrap_seed(cell, arch, name, "after-last"))
                w = stats.paired_wilcoxon(a, b)
                row.update({"after_switch_mean": float(a.mean()), "last_mean": float(b.mean()),
                            "difference_median": diff[0], "difference_lo": diff[1],
                            "difference_hi": diff[2], "wilcoxon_statistic": w[0],
                            "wilcoxon_p": w[1], "crash_rate": _word(diff[1], diff[2])})
    return rows, curves


# ------------------------------------------------------------------------------ figures

def plot_scenarios(study: StudyTables, curves: dict[tuple[str, str, str], dict],
                   fig_dir: Path) -> tuple[list[Path], list[tuple[str, str]]]:
    """One figure per (cell, arch) with scenario lives: ``scenarios_<cell>_<arch>``, each
    scenario's mean crash rate per window with its bootstrap band, the switch dashed.
    Returns the paths and the (figure, caption) pairs of summary.md."""
    written, captions = [], []
    for cell, overrides in study.cells:
        for arch in study.archs:
            mine = {n: c for (ce, a, n), c in curves.items() if (ce, a) == (cell, arch)}
            if not mine:
                continue
            window = int(max(int(c["lengths"].max()) for c in mine.values()))
            rates = {n: c["mean"] for n, c in mine.items()}
            bands = {n: (c["lo"], c["hi"]) for n, c in mine.items()
                     if np.isfinite(c["lo"]).all() and np.isfinite(c["hi"]).all()}
            end = max(int(c["starts"][-1] + c["lengths"][-1]) for c in mine.values())
            stem = fig_dir / f"scenarios_{cell}_{arch}"
            written += plots.plot_crash_rate(
                rates, window, stem, n_epochs=end, bands=bands, switch=SCENARIO_SWITCH,
                title=f"{arch}, {cell} ({_words(overrides)}): crash rate in the adaptation "
                      "scenarios")
            captions.append((f"{fig_dir.name}/{stem.name}.png",
                             f"{arch} in cell {cell}: crash rate (crashes per epoch, windows of "
                             f"{window} epochs), mean over runs with its 95 % bootstrap band, "
                             f"in each adaptation scenario; the walls switch at epoch "
                             f"{SCENARIO_SWITCH} (dashed) (paper Fig. 5)."))
    return written, captions
