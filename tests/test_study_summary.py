"""Tests of anticipate.studies.tables and .summary: a study's statistics, tables and figures
from its results.csv (+ cells.json) alone, checked against the statistics computed directly."""

from __future__ import annotations

import csv
import itertools
import json
import os
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest

from anticipate.files import RunError
from anticipate.protocol import stats
from anticipate.studies import tables
from anticipate.studies.summary import summarize
from anticipate.viz import study_figures, style

KEY = "controller.aaa_learning_rate"
HEADER = ["cell", KEY, "arch", "seed", "config_hash", "online_best", "reeval_score", "crashes",
          "start_crashes", "targets", "crash_free", "first_crash_epoch", "frozen_crashes",
          "extended_epochs", "extended_crashes"]
N = 20

#: known crashes per (cell, arch), seeds 1..20, and the frozen controls' crashes
CRASHES = {
    ("c00", "aaa"): [0] * 12 + [1, 2, 3, 5, 8, 13, 21, 34],
    ("c00", "autoteaching"): list(range(100, 900, 40)),
    ("c01", "aaa"): [0] * 20,
    ("c01", "autoteaching"): [0, 0, 3, 7, 9, 10, 11, 40, 60, 90, 120, 150, 200, 260, 300, 400,
                              500, 600, 700, 999],
}
FROZEN = {
    ("c00", "aaa"): [c + 5 * (i % 3) for i, c in enumerate(CRASHES[("c00", "aaa")])],
    ("c00", "autoteaching"): [c - 10 + i for i, c in enumerate(CRASHES[("c00", "autoteaching")])],
    ("c01", "aaa"): [0] * 20,  # every difference zero: p = 1
    ("c01", "autoteaching"): [c + 3 for c in CRASHES[("c01", "autoteaching")]],
}
CELLS = [("c00", {KEY: 0.03}), ("c01", {KEY: 0.3})]


def job_row(cell, arch, seed, crashes, frozen, value):
    free = crashes == 0
    return [cell, value, arch, seed, "h" + cell, 2400.5 + seed, 2300.25, crashes, 0, 500,
            "yes" if free else "no", "" if free else 10 * seed, frozen,
            50_000 if free else "", (seed % 7 == 0) * 2 if free else ""]


def write_study(d, *, order=None, long_epochs=1000, crashes=CRASHES, frozen=FROZEN, cells=CELLS,
                archs=("aaa", "autoteaching"), runs=N):
    d.mkdir(parents=True, exist_ok=True)
    rows = []
    for (cell, arch), cr in crashes.items():
        value = dict(cells)[cell][KEY]
        for i, c in enumerate(cr):
            f = frozen[(cell, arch)][i] if frozen else ""
            rows.append(job_row(cell, arch, i + 1, c, f, value))
    if order is not None:
        rows = [rows[i] for i in order(len(rows))]
    with open(d / "results.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(HEADER)
        w.writerows(rows)
    (d / "cells.json").write_text(json.dumps({
        "name": "toy", "grid_keys": [KEY], "archs": list(archs), "runs": runs,
        "long_epochs": long_epochs, "cells": [{"id": c, "overrides": o} for c, o in cells]}))
    return d


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(text):
    return float("nan") if text == "" else float(text)


def double_loop_delta(a, b):
    return sum((x > y) - (x < y) for x, y in itertools.product(a, b)) / (len(a) * len(b))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = write_study(tmp_path_factory.mktemp("study") / "toy")
    paths = summarize(d)
    return d, paths


# ------------------------------------------------------------------------------- the numbers

def test_summary_rows_match_stats_computed_directly(study):
    """Every (cell, arch) row of summary.csv: n, the median crashes and its bootstrap CI, the
    crash-free and <= 10-crash fractions with Wilson CIs, learning vs frozen (median paired
    difference with CI, Wilcoxon), the first crash and the extended lives: equal to the same
    statistics computed here from the known counts."""
    d, _ = study
    rows = read_rows(d / "summary.csv")
    assert list(rows[0]) == tables.summary_columns([KEY])
    assert [(r["cell"], r["arch"]) for r in rows] == list(CRASHES)
    for r in rows:
        cell, arch = r["cell"], r["arch"]
        c = np.array(CRASHES[(cell, arch)], dtype=float)
        f = np.array(FROZEN[(cell, arch)], dtype=float)
        assert r[KEY] == str(dict(CELLS)[cell][KEY])
        assert r["overrides"] == f"{KEY} = {dict(CELLS)[cell][KEY]}"
        assert int(r["n"]) == N
        med = stats.bootstrap_median_ci(c, 0.95, 10_000,
                                        tables.bootstrap_seed(cell, arch, "crashes"))
        got = (num(r["crashes_median"]), num(r["crashes_median_lo"]), num(r["crashes_median_hi"]))
        assert got == med and got[0] == np.median(c)
        assert got[1] <= got[0] <= got[2]
        mean = stats.bootstrap_mean_ci(c, 0.95, 10_000,
                                       tables.bootstrap_seed(cell, arch, "crashes-mean"))
        got = (num(r["crashes_mean"]), num(r["crashes_mean_lo"]), num(r["crashes_mean_hi"]))
        assert got == mean and got[0] == pytest.approx(c.mean())
        best = 2400.5 + np.arange(1, N + 1)  # the on-line best of the last generation
        got = (num(r["online_best_mean"]), num(r["online_best_lo"]), num(r["online_best_hi"]))
        assert got[0] == pytest.approx(best.mean()) and got[1] < got[0] < got[2]
        k = int((c == 0).sum())
        assert int(r["crash_free"]) == k
        assert (num(r["crash_free_fraction"]), num(r["crash_free_lo"]),
                num(r["crash_free_hi"])) == stats.wilson_ci(k, N)
        assert int(r["few_crashes_max"]) == 10
        k10 = int((c <= 10).sum())
        assert int(r["few_crashes"]) == k10
        assert (num(r["few_crashes_fraction"]), num(r["few_crashes_lo"]),
                num(r["few_crashes_hi"])) == stats.wilson_ci(k10, N)
        assert int(r["frozen_n"]) == N
        assert num(r["frozen_crashes_median"]) == np.median(f)
        diff = stats.paired_median_difference(c, f, 0.95, 10_000,
                                              tables.bootstrap_seed(cell, arch, "learning-frozen"))
        assert (num(r["learning_minus_frozen_median"]), num(r["learning_minus_frozen_lo"]),
                num(r["learning_minus_frozen_hi"])) == diff
        assert (num(r["wilcoxon_statistic"]), num(r["wilcoxon_p"])) == \
            stats.paired_wilcoxon(c, f)
        firsts = [10 * (i + 1) for i, v in enumerate(c) if v > 0]
        if firsts:
            assert num(r["first_crash_epoch_median"]) == np.median(firsts)
        else:
            assert r["first_crash_epoch_median"] == ""
        seeds_free = [i + 1 for i, v in enumerate(c) if v == 0]
        assert int(r["extended_n"]) == len(seeds_free)
        assert int(r["extended_crash_free"]) == sum(s % 7 != 0 for s in seeds_free)
        assert r["extended_epochs"] == ("50000" if seeds_free else "")


def test_hand_checked_cells(study):
    """A few numbers by hand: c00 aaa has 12 crash-free runs of 20 and 17 with <= 10 crashes;
    c01 aaa is crash-free everywhere, learning or frozen: median 0 [0, 0], Wilcoxon p = 1,
    paired difference 0 [0, 0]; c01 autoteaching crashes 3 fewer with learning in every run."""
    d, _ = study
    rows = {(r["cell"], r["arch"]): r for r in read_rows(d / "summary.csv")}
    r = rows[("c00", "aaa")]
    assert (r["crash_free"], r["few_crashes"], r["crashes_median"]) == ("12", "17", "0.0")
    r = rows[("c01", "aaa")]
    assert (r["crashes_median"], r["crashes_median_lo"], r["crashes_median_hi"]) == \
        ("0.0", "0.0", "0.0")
    assert (r["crash_free_fraction"], r["crash_free_hi"]) == ("1.0", "1.0")
    assert (r["wilcoxon_statistic"], r["wilcoxon_p"]) == ("0.0", "1.0")
    assert (r["learning_minus_frozen_median"], r["learning_minus_frozen_lo"],
            r["learning_minus_frozen_hi"]) == ("0.0", "0.0", "0.0")
    assert r["first_crash_epoch_median"] == ""
    r = rows[("c01", "autoteaching")]
    assert float(r["learning_minus_frozen_median"]) == -3.0
    assert float(r["wilcoxon_p"]) < 1e-4


def test_comparisons_match_mann_whitney_and_double_loop(study):
    """comparisons.csv, one row per cell, auto-teaching vs AAA: U and p as mann_whitney, Cliff's
    delta as the brute-force double loop, its CI as cliffs_delta_ci with the cell's seed, and
    the architecture with fewer crashes named where the CI excludes 0."""
    d, _ = study
    rows = read_rows(d / "comparisons.csv")
    assert [r["cell"] for r in rows] == ["c00", "c01"]
    for r in rows:
        cell = r["cell"]
        assert (r["arch_a"], r["arch_b"]) == ("autoteaching", "aaa")
        a = CRASHES[(cell, "autoteaching")]
        b = CRASHES[(cell, "aaa")]
        assert (int(r["n_a"]), int(r["n_b"])) == (N, N)
        assert (float(r["mann_whitney_u"]), float(r["mann_whitney_p"])) == \
            stats.mann_whitney(a, b)
        assert float(r["cliffs_delta"]) == pytest.approx(double_loop_delta(a, b), abs=1e-15)
        ci = stats.cliffs_delta_ci(a, b, 0.95, 10_000,
                                   tables.bootstrap_seed(cell, "autoteaching", "aaa", "cliff"))
        assert (float(r["cliffs_delta"]), float(r["cliffs_delta_lo"]),
                float(r["cliffs_delta_hi"])) == ci
        assert float(r["cliffs_delta_lo"]) > 0 and r["fewer_crashes"] == "aaa"


def test_markdown_tables_reading_and_figures(study):
    """summary.md holds the cells, both tables, a reading generated from the numbers (AAA
    fewer crashes in 2 of 2 cells; the paper's 8/11 beside the CIs) and the figures."""
    d, _ = study
    md = (d / "summary.md").read_text()
    assert md.startswith("# Study toy: summary\n")
    assert f"| c00 | {KEY} = 0.03 |" in md
    assert "| c00 | aaa | 20 | 0 [0, " in md
    assert "12/20 = 0.60 [" in md
    assert "| c01 | aaa | 20 | 0 [0, 0] | 20 of 20 = 1.00 [0.84, 1.00] |" in md
    assert "aaa crashes less than autoteaching (Cliff's δ CI above 0) in both cells;" in md
    assert "The paper's AAA** (8 of 11 = 0.73 crash-free, §4.2)" in md
    assert "![" in md and "](figures/forest.png)" in md and "](figures/crashes.png)" in md
    assert "Not finished" not in md


def test_figures_written(study):
    """The forest plot and the strip plot exist as PNG and SVG; the PNGs decode and are not
    blank; summarize returns every path it wrote."""
    d, paths = study
    fig = d / "figures"
    expected = [fig / f"{s}.{e}" for s in ("forest", "crashes") for e in ("png", "svg")]
    for p in expected:
        assert p in paths and p.stat().st_size > 1000
    for p in (d / "summary.csv", d / "comparisons.csv", d / "summary.md"):
        assert p in paths
    for s in ("forest", "crashes"):
        img = mpimg.imread(fig / f"{s}.png")
        assert img.shape[1] == round(9.0 * style.DPI) and float(img[..., :3].std()) > 0.01
        assert b"<svg" in (fig / f"{s}.svg").read_bytes()[:2000]


def test_replot_is_byte_identical_and_independent_of_row_order(study, tmp_path):
    """Summarizing the same results.csv again rewrites every file with the same bytes
    (seeded bootstraps, deterministic PNG/SVG); a results.csv with the rows in another order
    (jobs finish in any order) gives the same tables."""
    d, paths = study
    before = {p: p.read_bytes() for p in paths}
    assert summarize(d) == paths
    assert {p: p.read_bytes() for p in paths} == before
    shuffled = write_study(tmp_path / "toy",
                           order=lambda n: np.random.default_rng(1).permutation(n).tolist())
    summarize(shuffled)
    for name in ("summary.csv", "comparisons.csv", "summary.md"):
        assert (shuffled / name).read_bytes() == (d / name).read_bytes(), name


# ----------------------------------------------------------------------------- other studies

def test_scaled_threshold_partial_study_and_no_frozen(tmp_path):
    """long_epochs = 500: "few" is at most 5 crashes; no frozen control: no paired columns; a
    cell without jobs yet: n = 0 and empty statistics, and the reading says the study is not
    finished."""
    crashes = {k: v for k, v in CRASHES.items() if k[0] == "c00"}
    d = write_study(tmp_path / "s", long_epochs=500, crashes=crashes, frozen=None)
    summarize(d)
    rows = {(r["cell"], r["arch"]): r for r in read_rows(d / "summary.csv")}
    r = rows[("c00", "aaa")]
    assert r["few_crashes_max"] == "5" and r["few_crashes"] == str(12 + 4)  # 0 x 12, 1, 2, 3, 5
    assert (r["frozen_n"], r["wilcoxon_p"], r["learning_minus_frozen_median"]) == ("0", "", "")
    empty = rows[("c01", "aaa")]
    assert empty["n"] == "0" and empty["crashes_median"] == "" and empty["crash_free_lo"] == ""
    assert empty[KEY] == "0.3"
    comp = {r["cell"]: r for r in read_rows(d / "comparisons.csv")}
    assert comp["c01"]["mann_whitney_p"] == "" and comp["c01"]["fewer_crashes"] == "unclear"
    md = (d / "summary.md").read_text()
    assert "**Not finished:** 40 of 80 jobs" in md
    assert "learning vs frozen:**" not in md
    assert "≤ 5 crashes" in md


def test_without_cells_json(tmp_path):
    """cells.json is optional: the cells come from results.csv (their grid columns as the
    overrides), the architectures sorted, "few" unscaled (10), and the page says the life's
    length is unknown."""
    d = write_study(tmp_path / "s")
    (d / "cells.json").unlink()
    summarize(d)
    rows = read_rows(d / "summary.csv")
    assert [(r["cell"], r["arch"]) for r in rows] == list(CRASHES)
    assert rows[0]["overrides"] == f"{KEY} = 0.03" and rows[0]["few_crashes_max"] == "10"
    assert "unknown length (no cells.json)" in (d / "summary.md").read_text()


def test_one_architecture_and_quoted_values(tmp_path):
    """One architecture: no comparison (comparisons.csv holds its header only) and no
    'vs' in the reading; a value holding a comma survives the CSV round trip."""
    cells = [("c00", {KEY: "white:100,dark:900"})]
    crashes = {("c00", "aaa"): CRASHES[("c00", "aaa")]}
    d = write_study(tmp_path / "s", cells=cells, crashes=crashes, frozen=FROZEN, archs=("aaa",))
    summarize(d)
    assert (d / "comparisons.csv").read_text().count("\n") == 1
    rows = read_rows(d / "summary.csv")
    assert rows[0][KEY] == "white:100,dark:900"
    assert rows[0]["overrides"] == f"{KEY} = white:100,dark:900"
    reading = (d / "summary.md").read_text().split("## Reading")[1]
    assert "crashes less than" not in reading and "1 of 1 cell " in reading


def test_compared_pair():
    """auto-teaching vs AAA whenever both are there, else the study's two, else none."""
    assert tables.compared_pair(("aaa", "autoteaching")) == ("autoteaching", "aaa")
    assert tables.compared_pair(("reactive", "aaa", "autoteaching")) == ("autoteaching", "aaa")
    assert tables.compared_pair(("reactive", "aaa")) == ("reactive", "aaa")
    assert tables.compared_pair(("reactive", "aaa", "x")) is None
    assert tables.compared_pair(("aaa",)) is None


# ---------------------------------------------------------------------------------- errors

def corrupt(d, old, new):
    p = d / "results.csv"
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("damage,message", [
    (lambda d: (d / "results.csv").unlink(), "results.csv does not exist"),
    (lambda d: (d / "results.csv").write_text(""), "results.csv is empty"),
    (lambda d: (d / "results.csv").write_text(",".join(HEADER) + "\n"), "holds no job yet"),
    (lambda d: corrupt(d, ",crashes,", ",crash,"), "lacks the column crashes"),
    (lambda d: corrupt(d, "\nc00,0.03,aaa,1,hc00,2401.5,2300.25,0,",
                       "\nc00,0.03,aaa,1,hc00,2401.5,2300.25,many,"),
     "line 2: crashes = 'many' is not a whole number"),
    (lambda d: corrupt(d, "\nc00,0.03,aaa,1,hc00,2401.5,", "\nc00,0.03,aaa,1,hc00,nan,"),
     "line 2: online_best = 'nan' is not a finite number"),
    (lambda d: corrupt(d, "\nc00,0.03,aaa,1,hc00,2401.5,2300.25,0,",
                       "\nc00,0.03,aaa,1,hc00,2401.5,2300.25,-1,"),
     "line 2: crashes = '-1' is negative"),
    (lambda d: corrupt(d, ",yes,", ",maybe,"), "crash_free = 'maybe' is neither yes nor no"),
    (lambda d: corrupt(d, "\nc00,0.03,aaa,2,", "\nc00,0.03,aaa,1,"), "seed 1 appears twice"),
    (lambda d: corrupt(d, "\nc00,0.03,aaa,1,hc00,", "\nc00,0.03,aaa,1,"),
     "line 2: 14 values for 15 columns"),
    (lambda d: corrupt(d, "\nc00,", "\nc09,"), "cell 'c09' (seed 1) is not a cell of"),
    (lambda d: corrupt(d, "\nc00,0.03,aaa,", "\nc00,0.03,bbb,"), "arch 'bbb'"),
    (lambda d: (d / "cells.json").write_text("{"), "cells.json is not valid JSON"),
    (lambda d: (d / "cells.json").write_text('{"cells": 3}'), 'cells.json: "cells" must be'),
])
def test_malformed_input_is_one_line_error(tmp_path, damage, message):
    """A missing or malformed results.csv (or cells.json) is a one-line RunError naming the
    file and what is wrong, and nothing is written."""
    d = write_study(tmp_path / "s")
    damage(d)
    with pytest.raises(RunError) as e:
        summarize(d)
    text = str(e.value)
    assert message in text and "\n" not in text
    assert str(d) in text
    assert not (d / "summary.csv").exists() and not (d / "figures").exists()


# -------------------------------------------------------------------------- figures, imports

def test_study_plots_handle_empty_cells_and_check_shapes(tmp_path):
    """The two study figures draw cells without runs (NaN, empty arrays) and long labels,
    and refuse arrays of the wrong shape with a message."""
    labels = ["c00: defaults", "c01: " + ", ".join(f"a.very_long_key_{i} = {i}" for i in range(4))]
    nan = np.full(2, np.nan)
    per_arch = {"aaa": {"crash_free": np.array([[0.5, np.nan], [0.3, np.nan], [0.7, np.nan]]),
                        "crashes": np.array([[0.0, np.nan], [0.0, np.nan], [4.0, np.nan]])},
                "autoteaching": {"crash_free": np.vstack([nan] * 3),
                                 "crashes": np.vstack([nan] * 3)}}
    paths = study_figures.plot_study_forest(labels, per_arch, tmp_path / "f",
                                            paper_crash_free=("paper", 8 / 11), max_crashes=1000)
    assert all(p.stat().st_size > 1000 for p in paths)
    runs_of = {"aaa": [np.array([0, 3, 900]), np.array([])], "x": [np.array([]), np.array([])]}
    paths = study_figures.plot_crash_distribution(labels, runs_of, tmp_path / "c")
    assert all(p.stat().st_size > 1000 for p in paths)
    with pytest.raises(ValueError, match=r"array\[3, 2\]"):
        study_figures.plot_study_forest(labels, {"aaa": {"crash_free": np.zeros((3, 3)),
                                                         "crashes": np.zeros((3, 2))}},
                                        tmp_path / "g")
    with pytest.raises(ValueError, match="one array per cell"):
        study_figures.plot_crash_distribution(labels, {"aaa": [np.zeros(3)]}, tmp_path / "h")


def test_summary_imports_no_kernel():
    """The summary needs no simulation: importing it loads neither the kernel nor pyplot, and
    compiles nothing (anticipate.protocol.runs reads configs, whose controllers declare numba
    functions:
    none of them has a compiled signature)."""
    code = (
        "import gc, sys, anticipate.studies.summary\n"
        "from numba.core.registry import CPUDispatcher\n"
        "bad = [m for m in ('matplotlib.pyplot', 'anticipate.kernel', 'anticipate.sim.world', "
        "'anticipate.protocol.experiments', 'anticipate.protocol.longlife',\n"
        "'anticipate.protocol.reproduce') if m in sys.modules]\n"
        "bad += [o.__name__ for o in gc.get_objects() if isinstance(o, CPUDispatcher) "
        "and o.signatures]\n"
        "print(bad)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    assert res.stdout.strip() == "[]", res.stdout + res.stderr


def test_skipped_cells_are_listed_not_summarized(tmp_path):
    """A cell skipped for want of a data file (skipped.json; it has no row in results.csv):
    no row of summary.csv or comparisons.csv, not counted as unfinished, listed under its own
    heading with the file it lacks and where that comes from; a listed cell that has rows
    (a later run found the file) is summarized as any other."""
    table = {"sensors.model": "table", "sensors.table_file": "khepera-wall.sample"}
    d = write_study(tmp_path / "s", cells=[*CELLS, ("c02", table)])
    missing = [{"key": "sensors.table_file", "value": "khepera-wall.sample"}]
    (d / "skipped.json").write_text(json.dumps({"cells": [
        {"id": "c02", "overrides": table, "missing": missing},
        {"id": "c01", "overrides": {KEY: 0.3}, "missing": missing}]}))
    summarize(d)
    assert {r["cell"] for r in read_rows(d / "summary.csv")} == {"c00", "c01"}
    assert [r["cell"] for r in read_rows(d / "comparisons.csv")] == ["c00", "c01"]
    md = (d / "summary.md").read_text()
    assert "2 cells (1 more skipped) × 2 architectures" in md and "Not finished" not in md
    section = md.split("## Skipped cells\n", 1)[1].split("\n## ", 1)[0]
    assert "ANTICIPATE_DATA" in section and "c01" not in section
    assert ("| c02 | sensors.model = table, sensors.table_file = khepera-wall.sample | "
            "sensors.table_file = khepera-wall.sample (evorobotpy2, folder xdiscrim/, file "
            "khepera-wall.sample) |") in section
    (d / "skipped.json").write_text('{"cells": [{"id": 3}]}')
    with pytest.raises(RunError, match="skipped.json"):
        summarize(d)
