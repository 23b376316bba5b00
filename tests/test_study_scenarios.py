"""The adaptation scenarios of a study (paper §4.3, Fig. 5): ``scenarios = true`` makes every
job's champion live ``reproduce``'s three scenarios (1000 epochs, the switch at epoch 100),
stored per job and in DIR/scenarios.csv; their statistics (mean crash rate per 50 epochs with
a bootstrap band; after the switch vs the last 100 epochs, paired Wilcoxon) go into
scenario_summary.csv, summary.md and one figure per (cell, arch).

The statistics are checked on a hand-written table; the real study is tiny (the quick preset,
2 generations, 50-step epochs, one architecture)."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from anticipate import files, kernel
from anticipate.cli import main
from anticipate.config import ConfigError
from anticipate.files import RunError
from anticipate.protocol import longlife, reproduce, runs, stats
from anticipate.studies import jobs, scenarios, spec, tables
from anticipate.studies import results as results_csv
from anticipate.studies.summary import summarize
from anticipate.studies.tables import RESULT_COLUMNS
from anticipate.viz import plots
from support import tiny_study

NAMES = ("white_then_dark", "white_then_alternate", "dark_then_alternate")
LIFE_FIELDS = ("outcome", "step", "fitness", "error", "weight_norm", "final_weights")


def read_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(text: str) -> float:
    return float("nan") if text == "" else float(text)


# ----------------------------------------------------------------- the scenarios themselves

def test_the_studies_live_reproduces_paper_scenarios():
    """One definition: a study's scenarios are ``reproduce.scenarios`` at the paper scale, 1000
    epochs with the switch after the first 100 (paper §4.3: "100 epochs are run with white
    walls; the robot is then put in the dark environment for 900 epochs"), counted per 50."""
    scale = reproduce.SCALES["paper"]
    assert jobs.scenario_schedules() == tuple(reproduce.scenarios(scale).items())
    assert dict(jobs.scenario_schedules()) == {
        "white_then_dark": "white:100,dark:900", "white_then_alternate": "white:100,alternate:100",
        "dark_then_alternate": "dark:100,alternate:100"}
    assert (jobs.SCENARIO_EPOCHS, jobs.SCENARIO_SWITCH, jobs.SCENARIO_WINDOW) == (
        scale.scenario_epochs, scale.phase, scale.window) == (1000, 100, 50)
    assert set(scenarios.ORDER) == set(scenarios.DESCRIPTIONS) == set(NAMES)


def test_the_study_key(tmp_path):
    """``scenarios``: a boolean, false by default, recorded in cells.json's identity;
    paper-100 turns it on."""
    base = 'archs = ["aaa"]\nruns = 1\n'
    p = tmp_path / "s.toml"
    p.write_text(base)
    s = spec.load_study(p)
    assert s.scenarios is False and s.identity()["scenarios"] is False
    p.write_text(base + "scenarios = true\n")
    assert spec.load_study(p).identity()["scenarios"] is True
    p.write_text(base + "scenarios = 1\n")
    with pytest.raises(ConfigError) as e:
        spec.load_study(p)
    assert "'scenarios'" in str(e.value) and "a boolean" in str(e.value)
    assert "\n" not in str(e.value)
    assert spec.load_study("paper-100").scenarios is True


def test_the_crash_rate_figure_draws_bands_and_the_switch(tmp_path):
    """plot_crash_rate with a band and a switch line writes its files; without them it is the
    figure reproduce draws (byte-identical to a call without the new arguments)."""
    r = np.array([0.2, 0.1, 0.05, 0.0])
    a = plots.plot_crash_rate({"x": r}, 50, tmp_path / "a")
    b = plots.plot_crash_rate({"x": r}, 50, tmp_path / "b", bands=None, switch=None)
    assert a[0].read_bytes() == b[0].read_bytes()
    c = plots.plot_crash_rate({"x": r}, 50, tmp_path / "c", bands={"x": (r * 0.5, r * 1.5)},
                              switch=100)
    assert c[0].read_bytes() != a[0].read_bytes() and all(p.stat().st_size > 1000 for p in c)


# ------------------------------------------------------------- statistics, by hand

CELL, ARCHS, SEEDS = "c00", ("aaa", "autoteaching"), range(1, 7)
#: crashes per run (seeds 1..6) in epochs 100-199 and 900-999, per (arch, scenario); the other
#: windows crash once in every run (so the curve has a known mean everywhere)
AFTER_LAST = {
    ("aaa", "white_then_dark"): ([5, 6, 7, 8, 9, 10], [0, 0, 0, 1, 0, 0]),      # falls
    ("aaa", "white_then_alternate"): ([3, 1, 4, 1, 5, 9], [3, 1, 4, 1, 5, 9]),  # all equal
    ("aaa", "dark_then_alternate"): ([2, 0, 3, 1, 0, 2], [1, 2, 0, 1, 3, 0]),   # unclear
    ("autoteaching", "white_then_dark"): ([0, 1, 0, 0, 1, 0], [7, 8, 9, 6, 9, 10]),  # rises
    ("autoteaching", "white_then_alternate"): ([9, 8, 9, 7, 8, 9], [1, 0, 2, 0, 1, 0]),
    ("autoteaching", "dark_then_alternate"): ([4, 4, 5, 3, 4, 6], [0, 0, 1, 0, 0, 0]),
}
WORD = {("aaa", "white_then_dark"): "falls", ("aaa", "white_then_alternate"): "no fall",
        ("aaa", "dark_then_alternate"): "no fall", ("autoteaching", "white_then_dark"): "rises",
        ("autoteaching", "white_then_alternate"): "falls",
        ("autoteaching", "dark_then_alternate"): "falls"}


def window_counts(arch: str, name: str, i: int) -> list[int]:
    """The 20 windows of 50 epochs of run i: the after-switch and last counts split in two."""
    after, last = AFTER_LAST[(arch, name)]
    w = [1] * 20
    w[2], w[3] = after[i] - after[i] // 2, after[i] // 2      # epochs 100-149, 150-199
    w[18], w[19] = last[i] // 2, last[i] - last[i] // 2       # epochs 900-949, 950-999
    return w


def write_hand_study(d: Path, order=None) -> Path:
    """results.csv and cells.json of one cell x two archs x six runs, and scenarios.csv from
    :data:`AFTER_LAST` (rows in ``order``, a permutation, when given)."""
    d.mkdir(parents=True, exist_ok=True)
    with open(d / "results.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(RESULT_COLUMNS)
        for arch in ARCHS:
            for s in SEEDS:
                w.writerow([CELL, arch, s, "h", 2400.0, 2300.0, 3, 0, 500, "no", 10, 4, 0, ""])
    (d / "cells.json").write_text(json.dumps({
        "name": "hand", "grid_keys": [], "archs": list(ARCHS), "runs": 6, "long_epochs": 1000,
        "cells": [{"id": CELL, "overrides": {}}]}))
    rows = [[CELL, arch, s, name, 50 * k, 50, c]
            for arch in ARCHS for s in SEEDS for name in NAMES
            for k, c in enumerate(window_counts(arch, name, s - 1))]
    if order is not None:
        rows = [rows[i] for i in order(len(rows))]
    with open(d / "scenarios.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(results_csv.SCENARIO_COLUMNS)
        w.writerows(rows)
    return d


@pytest.fixture(scope="module")
def hand(tmp_path_factory) -> Path:
    d = write_hand_study(tmp_path_factory.mktemp("hand") / "s")
    summarize(d)
    return d


def test_paired_tests_match_scipy_and_the_known_counts(hand):
    """Per (arch, scenario): n, the mean crashes right after the switch and in the last 100
    epochs, the median paired difference and its bootstrap CI, and the Wilcoxon statistic
    and p equal to scipy.stats.wilcoxon's computed here; the word follows the CI."""
    rows = read_rows(hand / "scenario_summary.csv")
    assert list(rows[0]) == scenarios.summary_header([])
    assert [(r["arch"], r["scenario"]) for r in rows] == [(a, n) for a in ARCHS for n in NAMES]
    for r in rows:
        after, last = (np.array(v, dtype=float) for v in AFTER_LAST[(r["arch"], r["scenario"])])
        assert r["cell"] == CELL and r["overrides"] == "defaults" and int(r["n"]) == 6
        assert num(r["after_switch_mean"]) == pytest.approx(after.mean())
        assert num(r["last_mean"]) == pytest.approx(last.mean())
        diff = stats.paired_median_difference(
            after, last, tables.LEVEL, tables.N_RESAMPLES,
            tables.bootstrap_seed(CELL, r["arch"], r["scenario"], "after-last"))
        got = (num(r["difference_median"]), num(r["difference_lo"]), num(r["difference_hi"]))
        assert got == diff and got[0] == np.median(after - last)
        if (after == last).all():
            assert (num(r["wilcoxon_statistic"]), num(r["wilcoxon_p"])) == (0.0, 1.0)
        else:
            ref = sps.wilcoxon(after, last)
            assert num(r["wilcoxon_p"]) == float(ref.pvalue)
            assert num(r["wilcoxon_statistic"]) == float(ref.statistic)
        assert r["crash_rate"] == WORD[(r["arch"], r["scenario"])], r


def test_the_curve_is_the_mean_crash_rate_per_window_with_a_band(tmp_path):
    """The crash rate per 50-epoch window is crashes / 50, mean over the runs; its band is the
    seeded percentile bootstrap of that mean (lo <= mean <= hi); a window where every run
    crashed once has the band (0.02, 0.02)."""
    d = write_hand_study(tmp_path / "s")
    study = tables.read_study(d)
    lives = scenarios.read_scenarios(d / "scenarios.csv", study)
    assert len(lives) == 2 * 6 * 3
    _, curves = scenarios.scenario_rows(study, lives)
    for (cell, arch, name), c in curves.items():
        counts = np.array([window_counts(arch, name, i) for i in range(6)], dtype=float)
        assert list(c["starts"]) == list(range(0, 1000, 50)) and set(c["lengths"]) == {50}
        assert np.allclose(c["mean"], (counts / 50).mean(axis=0))
        assert np.all(c["lo"] <= c["mean"] + 1e-15) and np.all(c["mean"] <= c["hi"] + 1e-15)
        assert (c["lo"][0], c["mean"][0], c["hi"][0]) == (0.02, 0.02, 0.02)
        lo, hi = stats.bootstrap_mean_ci(counts[:, 2] / 50, tables.LEVEL, tables.N_RESAMPLES,
                                         tables.bootstrap_seed(cell, arch, name, "rate100"))[1:]
        assert (c["lo"][2], c["hi"][2]) == (lo, hi)


def test_markdown_figures_and_replot(hand, tmp_path):
    """summary.md has the scenario section (its table and one sentence per arch and
    scenario), one figure per (cell, arch) is drawn; a replot, and a table with its rows in
    another order, give byte-identical files."""
    md = (hand / "summary.md").read_text()
    section = md.split("## Adaptation scenarios (paper §4.3, Fig. 5)\n", 1)[1].split("\n## ")[0]
    assert "| c00 | aaa | white_then_dark | 6 |" in section
    assert ("- **aaa, white_then_dark:** the crash rate falls after the switch: 7.50 crashes "
            "per run in epochs 100–199, 0.17 in the last 100") in section
    assert "- **autoteaching, white_then_dark:** the crash rate rises" in section
    assert "- **aaa, dark_then_alternate:** the crash rate does not clearly fall" in section
    assert "results.csv and scenarios.csv alone" in md
    figs = sorted(p.name for p in (hand / "figures").glob("scenarios_*"))
    assert figs == ["scenarios_c00_aaa.png", "scenarios_c00_aaa.svg",
                    "scenarios_c00_autoteaching.png", "scenarios_c00_autoteaching.svg"]
    assert "](figures/scenarios_c00_aaa.png)" in md
    names = ["summary.md", "scenario_summary.csv", "figures/scenarios_c00_aaa.png"]
    before = {n: (hand / n).read_bytes() for n in names}
    summarize(hand)
    assert {n: (hand / n).read_bytes() for n in names} == before
    rng = np.random.default_rng(3)
    other = write_hand_study(tmp_path / "shuffled", order=rng.permutation)
    summarize(other)
    for n in names:
        assert (other / n).read_bytes() == before[n], n


def test_without_scenarios_csv_the_scenario_outputs_go(hand, tmp_path):
    """A study without scenarios.csv has no scenario_summary.csv, no scenario figures and no
    scenario section (a replot after it was removed takes them away)."""
    d = tmp_path / "s"
    shutil.copytree(hand, d)
    (d / "scenarios.csv").unlink()
    summarize(d)
    assert not (d / "scenario_summary.csv").exists()
    assert not list((d / "figures").glob("scenarios_*"))
    assert "Adaptation scenarios" not in (d / "summary.md").read_text()


def _edit(d: Path, old: str, new: str) -> None:
    p = d / "scenarios.csv"
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))


def _drop_line(d: Path, n: int) -> None:
    p = d / "scenarios.csv"
    lines = p.read_text().splitlines(keepends=True)
    p.write_text("".join(lines[:n - 1] + lines[n:]))


@pytest.mark.parametrize("damage,message", [
    (lambda d: (d / "scenarios.csv").write_text(""), "scenarios.csv is empty"),
    (lambda d: (d / "scenarios.csv").write_text(",".join(results_csv.SCENARIO_COLUMNS) + "\n"),
     "holds no scenario life"),
    (lambda d: _edit(d, ",crashes\n", ",crash\n"), "lacks the column crashes"),
    (lambda d: _edit(d, "\nc00,aaa,1,white_then_dark,0,50,1\n",
                     "\nc00,aaa,1,white_then_dark,0,50,x\n"),
     "line 2: crashes = 'x' is not a whole number"),
    (lambda d: _edit(d, "\nc00,aaa,1,white_then_dark,0,50,1\n",
                     "\nc00,aaa,1,white_then_dark,0,50,-2\n"), "line 2: crashes = '-2' is below 0"),
    (lambda d: _edit(d, "\nc00,aaa,1,white_then_dark,0,50,1\n",
                     "\nc00,aaa,1,white_then_dark,0,50,51\n"),
     "line 2: 51 crashes in a window of 50 epochs"),
    (lambda d: _edit(d, "\nc00,aaa,1,white_then_dark,0,50,1\n",
                     "\nc00,aaa,1,white_then_dark,0,50\n"), "line 2: 6 values for 7 columns"),
    (lambda d: _edit(d, "\nc00,aaa,1,white_then_dark,50,50,1\n",
                     "\nc00,aaa,1,white_then_dark,0,50,1\n"),
     "line 3: cell c00, arch aaa, seed 1, scenario white_then_dark, window 0 appears twice "
     "(first on line 2)"),
    (lambda d: _drop_line(d, 3),
     "line 3: window_start = 100, but the windows of cell c00, arch aaa, seed 1, scenario "
     "white_then_dark before it end at epoch 50"),
    (lambda d: _edit(d, "\nc00,aaa,1,", "\nc07,aaa,1,"),
     "line 2: cell 'c07' is not a cell of the study"),
    (lambda d: _edit(d, "\nc00,aaa,1,", "\nc00,bbb,1,"), "line 2: arch 'bbb' is not one of"),
    (lambda d: _edit(d, "\nc00,aaa,1,white_then_dark,0,", "\nc00,aaa,1,,0,"),
     "line 2: scenario is empty"),
])
def test_a_malformed_scenarios_csv_is_one_line_error(tmp_path, damage, message):
    """A malformed scenarios.csv is a one-line RunError naming the file, its line and what is
    wrong, and the summary writes nothing."""
    d = write_hand_study(tmp_path / "s")
    damage(d)
    with pytest.raises(RunError) as e:
        summarize(d)
    text = str(e.value)
    assert message in text and "\n" not in text, text
    assert str(d / "scenarios.csv") in text
    assert not (d / "summary.md").exists() and not (d / "figures").exists()


def test_lives_of_other_windows_in_one_group_are_refused(tmp_path):
    """The runs of one (cell, arch, scenario) must share their windows: a run cut short is a
    one-line error naming the file and the seeds."""
    d = write_hand_study(tmp_path / "s")
    p = d / "scenarios.csv"
    p.write_text("".join(line for line in p.read_text().splitlines(keepends=True)
                         if not line.startswith("c00,aaa,2,white_then_dark,950,")))
    with pytest.raises(RunError) as e:
        summarize(d)
    assert str(e.value) == (f"{p}: cell c00, arch aaa, scenario white_then_dark: seed 2 has "
                            "other windows than seed 1")


# ------------------------------------------------------------------ a tiny study, for real

TINY = tiny_study(archs=["aaa"])


def _study(f: Path, out: Path) -> None:
    assert main(["study", str(f), "--out", str(out), "--workers", "2", "--quiet"]) == 0


def _files(d: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in (d / "jobs").rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> dict[str, Path]:
    """TINY without scenarios (``plain``), then the same DIR with ``scenarios = true``
    (``grown``: the jobs done live their scenarios), and TINY with scenarios from the start
    (``fresh``: the scenarios in the kernel calls of the long lives)."""
    root = tmp_path_factory.mktemp("tiny")
    plain_file, grown_file = root / "plain.toml", root / "grown.toml"
    plain_file.write_text(TINY)
    grown_file.write_text(TINY.replace("[set]", "scenarios = true\n[set]"))
    plain, grown = root / "plain", root / "grown"
    _study(plain_file, plain)
    shutil.copytree(plain, grown)
    _study(grown_file, grown)
    fresh = root / "fresh"
    _study(grown_file, fresh)
    return {"plain": plain, "grown": grown, "grown_file": grown_file, "fresh": fresh}


def test_a_study_without_scenarios_writes_none(tiny):
    """No scenarios key: no scenario lives, no scenarios.csv or scenario_summary.csv, no
    ``scenarios`` in result.json, and results.csv has exactly its usual columns."""
    d = tiny["plain"]
    assert not (d / "scenarios.csv").exists() and not (d / "scenario_summary.csv").exists()
    assert not list((d / "jobs").rglob("scenario_*.npz"))
    header = (d / "results.csv").read_text().splitlines()[0].split(",")
    assert header == list(RESULT_COLUMNS)
    res = json.loads((d / "jobs" / "c00" / "aaa" / "seed01" / "result.json").read_text())
    assert list(res) == list(results_csv.RESULT_KEYS)


def test_scenarios_turned_on_are_added_to_the_jobs_done(tiny):
    """The same DIR with ``scenarios = true``: accepted (only the scenarios changed), each job
    resumes (a result.json without them is not finished) and lives its three scenarios;
    evolution and the long lives are not redone, and results.csv is the same bytes."""
    plain, grown = tiny["plain"], tiny["grown"]
    assert (grown / "results.csv").read_bytes() == (plain / "results.csv").read_bytes()
    for seed in (1, 2):
        job = grown / "jobs" / "c00" / "aaa" / f"seed{seed:02d}"
        for f in ("champion.npz", "long.npz", "frozen.npz", "generations.csv"):
            assert (job / f).read_bytes() == (plain / job.relative_to(grown) / f).read_bytes()
        assert sorted(p.name for p in job.glob("scenario_*.npz")) == sorted(
            f"scenario_{n}.npz" for n in NAMES)
        res = json.loads((job / "result.json").read_text())
        assert list(res) == [*results_csv.RESULT_KEYS, "scenarios"] and list(res["scenarios"]) == [
            n for n, _ in jobs.scenario_schedules()]
    assert json.loads((grown / "cells.json").read_text())["scenarios"] is True
    assert (grown / "scenario_summary.csv").exists()


def test_scenarios_csv_rows_and_the_lives_behind_them(tiny, tmp_path):
    """scenarios.csv: for each seed, scenario and 50-epoch window of its 1000-epoch life, the
    crashes in that window, as its scenario_<name>.npz holds them; each scenario life is bit
    for bit the one ``longlife.long_lives`` lives with the same champion, schedule and seed,
    though it shared its kernel calls with the long life and its frozen control, whose
    results do not change either; scenarios added later are the same bytes."""
    d = tiny["fresh"]
    for name in ("results.csv", "scenarios.csv", "scenario_summary.csv"):
        assert (d / name).read_bytes() == (tiny["grown"] / name).read_bytes(), name
    assert (d / "results.csv").read_bytes() == (tiny["plain"] / "results.csv").read_bytes()
    rows = read_rows(d / "scenarios.csv")
    assert list(rows[0]) == list(results_csv.SCENARIO_COLUMNS)
    assert [(r["cell"], r["arch"], r["seed"], r["scenario"], r["window_start"],
             r["window_epochs"]) for r in rows] == [
        ("c00", "aaa", str(s), n, str(k), "50") for s in (1, 2) for n in NAMES
        for k in range(0, 1000, 50)]
    for (name, schedule) in jobs.scenario_schedules():
        for seed in (1, 2):
            job = d / "jobs" / "c00" / "aaa" / f"seed{seed:02d}"
            stored = files.load_npz(job / f"scenario_{name}.npz", LIFE_FIELDS, "scenario")
            assert stored["outcome"].shape == (1, 1000)
            crash = stored["outcome"][0] == kernel.CRASH
            got = [int(r["crashes"]) for r in rows if (r["seed"], r["scenario"]) == (str(seed),
                                                                                   name)]
            assert got == [int(crash[k:k + 50].sum()) for k in range(0, 1000, 50)]
            direct = longlife.long_lives([runs.load_champion(job)], 1000, schedule,
                                         tmp_path / f"{name}{seed}.npz", seed=seed,
                                         progress=False)
            for k in LIFE_FIELDS:
                assert np.array_equal(stored[k], direct[k]), (name, seed, k)


def test_a_rerun_does_no_new_work(tiny, capsys):
    """The scenario study again: every job is found done, no job file is rewritten, and
    scenarios.csv and results.csv are the same bytes."""
    d = tiny["grown"]
    before = _files(d)
    csvs = {n: (d / n).read_bytes() for n in ("scenarios.csv", "results.csv")}
    capsys.readouterr()
    assert main(["study", str(tiny["grown_file"]), "--out", str(d)]) == 0
    assert "2 distinct jobs, 2 done already" in capsys.readouterr().err
    assert _files(d) == before
    assert {n: (d / n).read_bytes() for n in csvs} == csvs
