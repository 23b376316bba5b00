"""The sensitivity map around a reading: the step rule, the study file it writes (and that
file loads), ``calibrate --sensitivity``, the ``STUDY/sensitivity`` region (keeps or breaks)
and the tornado figure of a one-at-a-time study (and none for a grid)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from anticipate.calibration import sensitivity as sens
from anticipate.calibration import spec
from anticipate.calibration.report import best_toml
from anticipate.calibration.spec import Param
from anticipate.cli import main
from anticipate.config import ConfigError
from anticipate.report import ReportError
from anticipate.report.render import Context, render
from anticipate.report.sensitivity import sensitivity_region
from anticipate.report.tables import load_study as load_stored
from anticipate.studies import one_at_a_time
from anticipate.studies.results import RESULT_KEYS
from anticipate.studies.spec import load_study
from anticipate.studies.summary import summarize
from anticipate.studies.tables import read_study
from support import tiny_calibration

LR = "controller.aaa_learning_rate"
SPEED = "world.max_speed"
GENERATIONS = "evolution.generations"
NOISE = "sensors.noise_sigma"
CHAMPION = "evolution.champion_by"

# ------------------------------------------------------------------------ the step rule


def test_a_log_step_multiplies_and_divides_by_a_sixth_of_the_range():
    p = Param(LR, 0.03, 0.5, log=True)
    f = (0.5 / 0.03) ** (1 / 6)
    assert sens.steps(p, 0.172) == (0.108, 0.275)  # 0.172 / 1.598, 0.172 * 1.598
    assert sens.steps(p, 0.172) == (float(f"{0.172 / f:.3g}"), float(f"{0.172 * f:.3g}"))


def test_a_linear_step_moves_by_a_sixth_of_the_range():
    assert sens.steps(Param(NOISE, 0.0, 0.1), 0.05) == (0.0333, 0.0667)
    assert sens.steps(Param("sensors.dark_factor", 0.3, 0.7), 0.5) == (0.433, 0.567)


def test_an_integer_step_is_rounded_and_at_least_one():
    assert sens.steps(Param(GENERATIONS, 100, 300, integer=True), 214) == (181, 247)
    assert sens.steps(Param(GENERATIONS, 1, 4, integer=True), 2) == (1, 3)  # 0.5 -> 1
    assert sens.steps(Param(GENERATIONS, 1, 64, log=True, integer=True), 8) == (4, 16)
    assert sens.steps(Param(GENERATIONS, 10, 11, log=True, integer=True), 10) == (None, 11)


def test_a_side_past_the_range_is_clipped_and_dropped_at_the_bound():
    p = Param(SPEED, 0.06, 0.16)
    assert sens.steps(p, 0.0738) == (0.06, 0.0905)  # 0.0571 clipped to the low end
    assert sens.steps(p, 0.06) == (None, 0.0767)
    assert sens.steps(p, 0.16) == (0.143, None)
    assert sens.steps(Param(NOISE, 0.0, 0.1), 0.0) == (None, 0.0167)
    assert sens.steps(Param(GENERATIONS, 1, 4, integer=True), 4) == (3, None)


def test_a_choice_has_no_down_and_the_other_choices_up():
    assert sens.steps(Param(CHAMPION, choices=("mean", "max")), "max") == (None, "mean")
    three = Param("sensors.model", choices=("a", "b", "c"))
    assert sens.steps(three, "b") == (None, ("a", "c"))
    assert sens.sides(three, "b") == [("up", "a"), ("up", "c")]
    assert sens.sides(Param(SPEED, 0.06, 0.16), 0.06) == [("up", 0.0767)]


# ------------------------------------------------------------------------ the study file

SPACE = (f'"{LR}" = {{low = 0.03, high = 0.3, log = true}}\n'
         f'"{SPEED}" = {{choices = [0.08, 0.144]}}\n'
         f'"{GENERATIONS}" = {{low = 1, high = 4, int = true}}\n'
         f'"{NOISE}" = {{low = 0.0, high = 0.1}}\n')
#: lr both sides, speed the other choice, generations at its low end (up only), noise both
READING = {LR: 0.1, SPEED: 0.08, GENERATIONS: 1, NOISE: 0.05}


def _calibration(d: Path) -> Path:
    text = tiny_calibration(space=SPACE).replace(f'"{GENERATIONS}" = 2\n', "")
    p = d / "tiny.toml"
    p.write_text(text)
    return p


@pytest.fixture()
def cal(tmp_path):
    return spec.load_calibration(_calibration(tmp_path))


def test_the_study_text_loads_with_a_cell_per_side_the_range_allows(tmp_path, cal):
    text = sens.study_text(cal, READING, runs=30)
    path = tmp_path / "around.toml"
    path.write_text(text)
    st = load_study(path)
    # 1 + 2 * 4 settings, less the choice's down side and generations' clipped down side
    assert len(st.cells) == 1 + 2 * 4 - 2
    assert [c.overrides for c in st.cells] == [
        {}, {LR: 0.0681}, {LR: 0.147}, {SPEED: 0.144}, {GENERATIONS: 2},
        {NOISE: 0.0333}, {NOISE: 0.0667}]
    assert (st.runs, st.first_seed, st.frozen_control, st.extended_epochs) == (30, 5, False, 0)
    assert st.first_seed == sens.fresh_seed(cal) == cal.study.runs + cal.confirm_runs + 1
    assert (st.base, st.archs, st.long_epochs, st.switch) == (
        cal.study.base, cal.study.archs, cal.study.long_epochs, cal.study.switch)
    assert st.settings == {**cal.study.settings, **READING}
    assert "# controller.aaa_learning_rate: one step down, from 0.1" in text
    assert "# world.max_speed: the other choice, from 0.08" in text
    named = sens.study_text(cal, READING, runs=7, first_seed=100, name="x")
    assert 'name = "x"' in named and "runs = 7" in named and "first_seed = 100" in named


@pytest.mark.parametrize("reading, message", [
    ({LR: 0.1, SPEED: 0.08, GENERATIONS: 1}, "the reading lacks 'sensors.noise_sigma'"),
    ({**READING, LR: 0.9}, "outside [space]"),
    ({**READING, SPEED: 0.1}, "outside [space]"),
    ({**READING, "world.max_sped": 0.1}, "unknown key"),
])
def test_a_bad_reading_is_one_line(cal, reading, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[")) as e:
        sens.study_text(cal, reading)
    assert "\n" not in str(e.value)


def _best_toml(cal, params: dict) -> str:
    """best.toml as the calibration report writes it, for a trial of these settings."""
    run = SimpleNamespace(cal=cal, best_distance=lambda: 0.5)
    return best_toml(run, 3, SimpleNamespace(params=params))


def test_the_reading_of_a_best_toml(tmp_path, cal):
    path = tmp_path / "best.toml"
    path.write_text(_best_toml(cal, READING))
    assert sens.reading_from_toml(path, cal) == {**cal.study.settings, **READING}
    path.write_text("top = 1\n")
    with pytest.raises(ConfigError, match="not a \\[section\\]"):
        sens.reading_from_toml(path, cal)


# ------------------------------------------------------------------------ the command

def test_calibrate_sensitivity_writes_the_study_and_refuses_in_one_line(tmp_path, cal, capsys):
    f = _calibration(tmp_path)
    best = tmp_path / "best.toml"
    best.write_text(_best_toml(cal, READING))
    out = tmp_path / "around.toml"
    rc = main(["calibrate", str(f), "--sensitivity", str(best), "--runs", "12",
               "--first-seed", "40", "--write", str(out)])
    assert rc == 0, capsys.readouterr().err
    st = load_study(out)
    assert (st.name, st.runs, st.first_seed, len(st.cells)) == ("around", 12, 40, 7)
    assert str(out) in capsys.readouterr().out
    for argv in (["--sensitivity", str(tmp_path / "nope.toml"), "--write",
                  str(tmp_path / "b.toml")],                       # no such reading
                 ["--sensitivity", str(best), "--write", str(out)],  # the file exists
                 ["--sensitivity", str(best), "--write", str(tmp_path / "c.toml"),
                  "--runs", "0"],
                 ["--sensitivity", str(best)],                       # no --write
                 ["--out", str(tmp_path / "o"), "--runs", "3"]):    # --runs without it
        assert main(["calibrate", str(f), *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1, err
    assert not (tmp_path / "b.toml").exists() and not (tmp_path / "c.toml").exists()


# ------------------------------------------------------------- the region and the figure

HEADER_KEYS = [LR, CHAMPION]
#: cell: (overrides, AAA crash-free runs of 30); the paper's 8 of 11 is inside the CI of
#: 20 of 30 (the center), 21 and 22 of 30, outside that of 5 of 30
CELLS = {"c00": ({}, 20), "c01": ({LR: 0.05}, 21), "c02": ({LR: 0.2}, 5),
         "c03": ({CHAMPION: "max"}, 22)}
RUNS = 30


def _write_study(d: Path, cells=CELLS, cells_json: bool = True) -> Path:
    d.mkdir(parents=True)
    with (d / "results.csv").open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["cell", *HEADER_KEYS, *RESULT_KEYS])
        for cell, (over, free) in cells.items():
            grid = [str(over.get(k, "")) for k in HEADER_KEYS]
            for arch in ("aaa", "autoteaching"):
                for seed in range(1, RUNS + 1):
                    crashes = (0 if seed <= free else seed) if arch == "aaa" else 300 + seed
                    w.writerow([cell, *grid, arch, seed, "h", 2400.0, 2300.0, crashes, 0, 500,
                                "yes" if crashes == 0 else "no", "" if crashes == 0 else 5,
                                "", 0, ""])
    if cells_json:
        (d / "cells.json").write_text(json.dumps({
            "name": d.name, "base": "paper", "grid_keys": HEADER_KEYS,
            "archs": ["aaa", "autoteaching"], "runs": RUNS, "long_epochs": 1000,
            "set": {LR: 0.1},
            "cells": [{"id": c, "overrides": o} for c, (o, _) in cells.items()]}))
    return d


def test_the_settings_of_a_one_at_a_time_study(tmp_path):
    d = _write_study(tmp_path / "around")
    lr, champ = one_at_a_time.settings(read_study(d), one_at_a_time.center_values(d))
    assert (lr.keys, lr.center, [(s.cell, s.side) for s in lr.steps]) == (
        (LR,), "0.1", [("c01", "down"), ("c02", "up")])
    assert (champ.center, champ.order, [(s.cell, s.side, s.value) for s in champ.steps]) == (
        "mean", False, [("c03", "up", "max")])  # the paper preset's default, the other value
    bare = _write_study(tmp_path / "bare", cells_json=False)  # by rank without cells.json
    lr, _ = one_at_a_time.settings(read_study(bare), one_at_a_time.center_values(bare))
    assert [(s.cell, s.side) for s in lr.steps] == [("c01", "down"), ("c02", "up")]
    assert lr.center == ""


def test_the_region_names_the_settings_that_keep_and_break_the_headline(tmp_path):
    d = _write_study(tmp_path / "results" / "around")
    text = render(Context(tmp_path / "results", [], []), "around/sensitivity", "page.md")
    assert text == sensitivity_region(load_stored(d))
    table, _, verdicts = text.partition("\n\n")
    lr_row = next(r for r in table.splitlines() if r.startswith(f"| `{LR}`"))
    assert "| 0.05 | 0.2 |" in lr_row
    assert "21 of 30 = 0.70" in lr_row and "20 of 30 = 0.67" in lr_row
    assert "5 of 30 = 0.17" in lr_row and lr_row.count("**inside**") == 2
    assert "**outside**" in lr_row
    assert "| 316 [" in lr_row  # auto-teaching's mean crashes, 301..330
    lines = verdicts.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"- `{LR}`: **breaks**") and "at 0.2 (up) it is **outside**" \
        in lines[0]
    assert lines[1].startswith(f"- `{CHAMPION}`: **keeps**") and "(max)" in lines[1]


def test_the_region_refuses_a_grid(tmp_path):
    cells = {"c00": ({LR: 0.05}, 20), "c01": ({LR: 0.2}, 5)}
    d = _write_study(tmp_path / "grid", cells=cells)
    with pytest.raises(ReportError, match="not a one-at-a-time study"):
        sensitivity_region(load_stored(d))


def test_the_tornado_is_drawn_for_a_one_at_a_time_study_and_not_for_a_grid(tmp_path):
    d = _write_study(tmp_path / "around")
    written = summarize(d)
    png = d / "figures" / "tornado.png"
    assert png in written and png.stat().st_size > 10_000
    assert (d / "figures" / "tornado.svg").stat().st_size > 0
    assert "](figures/tornado.png)" in (d / "summary.md").read_text()
    grid = _write_study(tmp_path / "grid", cells={"c00": ({LR: 0.05}, 20),
                                                  "c01": ({LR: 0.2}, 5)})
    summarize(grid)
    assert (grid / "figures" / "forest.png").exists()
    assert not (grid / "figures" / "tornado.png").exists()
