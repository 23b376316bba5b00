"""Study files: the packaged studies load, by name too; cells come from [grid] (cartesian) or
[[variant]] (one each); every key is checked like a config's, with a one-line error and exit 2
before any work; DIR holds study.toml, cells.json and one run directory per distinct job;
equal jobs run once; a rerun does nothing new; an extended life follows a crash-free long
life; a cell whose data file is absent is skipped, and says so.

The studies run here are tiny (the quick preset, a few generations) on the local executor."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from anticipate import data, files
from anticipate.cli import main
from anticipate.protocol import runs
from anticipate.studies import runner, spec
from support import tiny_study

#: a tiny study: a few seconds on one worker
TINY = tiny_study()


def _file(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _study(argv: list[str]) -> int:
    return main(["study", *argv, "--quiet"])


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ------------------------------------------------------------------------ the shipped studies

def check_shipped_studies() -> None:
    """The packaged studies, by name: paper-100: one cell, 100 seeds per architecture, 50,000
    extended epochs; assumptions: the defaults and 15 one-at-a-time changes at 30 runs,
    AAA-only and auto-teaching-only learning rates shared by the other architecture, the
    last cell the real wall table by name (skipped, and its jobs not planned, when
    anticipate.data does not find it); smoke: 2 x 2 x 3.  (tests/test_data.py runs this with
    no data folder at all.)  interactions: the 2 x 2 x 2 x 2 factorial of how the champion is
    chosen, wheel speed, AAA's step and start margin at 30 runs with 50,000-epoch lives,
    auto-teaching run once per (champion, speed, margin)."""
    assert list(spec.packaged_studies()) == ["assumptions", "closest-reading", "confirmation",
                                             "interactions", "optimizers", "paper-100",
                                             "sensitivity", "smoke"]
    paper = spec.load_study("paper-100")
    assert (paper.runs, paper.archs, len(paper.cells)) == (100, ("aaa", "autoteaching"), 1)
    assert (paper.long_epochs, paper.switch, paper.frozen_control, paper.extended_epochs) == \
        (1000, 10, True, 50_000)
    assert paper.cells[0].config.evolution.generations == 200

    a = spec.load_study("assumptions")
    assert a.runs == 30 and len(a.cells) == 16 and a.cells[0].overrides == {}
    assert all(len(c.overrides) == 1 for c in a.cells[1:15])
    assert a.cells[15].overrides == {"sensors.model": "table",
                                     "sensors.table_file": "khepera-wall.sample"}
    here = data.locate("khepera-wall.sample") is not None
    assert [c.id for c in a.skipped] == ([] if here else ["c15"])
    assert a.cells[15].missing == (() if here else (("sensors.table_file",
                                                      "khepera-wall.sample"),))
    rows, jobs = runner.plan(a, Path("/nowhere"))
    # 3 AAA learning rates run auto-teaching once, 2 auto-teaching ones run AAA once
    n = 16 if here else 15
    assert len(rows) == n * 2 * 30 and len(jobs) == (n * 2 - 5) * 30

    inter = spec.load_study("interactions")
    assert inter.runs == 30 and len(inter.cells) == 16 and inter.cells[0].overrides == {
        "evolution.champion_by": "mean", "world.max_speed": 0.08,
        "controller.aaa_learning_rate": 0.1, "world.start_margin": 0.001}
    assert inter.extended_epochs == 50_000
    assert inter.cells[3].overrides["controller.aaa_learning_rate"] == 0.3  # c03 as before
    assert inter.cells[8].overrides["evolution.champion_by"] == "max"
    rows, jobs = runner.plan(inter, Path("/nowhere"))
    assert len(rows) == 16 * 2 * 30 and len(jobs) == (16 + 8) * 30

    closest = spec.load_study("closest-reading")
    assert (closest.runs, list(closest.seeds)[0], closest.extended_epochs, closest.scenarios) == \
        (30, 31, 50_000, True)
    assert closest.cells[0].config.controller.aaa_learning_rate == 0.3
    assert closest.cells[0].config.world.start_margin == 0.01

    # the pre-registered confirmation: 100 fresh seeds a side, every life; the sensitivity
    # map around its reading starts at the same seeds, AAA alone
    conf = spec.load_study("confirmation")
    assert (conf.runs, conf.first_seed, conf.frozen_control, conf.extended_epochs,
            conf.scenarios) == (100, 1001, True, 50_000, True)
    sens = spec.load_study("sensitivity")
    assert (sens.archs, sens.runs, sens.first_seed, len(sens.cells)) == (("aaa",), 30, 1001, 14)
    from anticipate.config import config_hash

    assert config_hash(sens.cells[0].config) == config_hash(conf.cells[0].config)

    smoke = spec.load_study("smoke")
    assert (len(smoke.cells), len(smoke.archs), smoke.runs, smoke.extended_epochs) == (2, 2, 3, 0)
    assert smoke.path == spec.packaged_studies()["smoke"]


def test_the_shipped_studies_load_with_their_cells():
    """The packaged studies load with the data folders as this machine has them."""
    check_shipped_studies()


def test_a_name_is_a_packaged_study_and_a_path_is_a_path(tmp_path, monkeypatch, capsys):
    """A bare name (no '/', no .toml) that is no file here is the packaged study; a file of
    that name here is that file; a path is used as given; an unknown name is one line with
    the closest packaged name; --list prints each packaged study with its first comment
    line."""
    shipped = spec.packaged_studies()
    assert spec.study_path("smoke") == shipped["smoke"]
    monkeypatch.chdir(tmp_path)
    _file(tmp_path, TINY, "smoke")
    assert spec.study_path("smoke") == Path("smoke")
    assert spec.load_study("smoke").name == "tiny"
    assert spec.study_path("studies/smoke.toml") == Path("studies/smoke.toml")
    assert spec.study_path("smoke.toml") == Path("smoke.toml")
    assert _study(["paper-10", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no study file or packaged study 'paper-10'" in err
    assert "did you mean 'paper-100'?" in err
    assert ("assumptions, closest-reading, confirmation, interactions, optimizers, paper-100, "
            "sensitivity, smoke") in err
    assert main(["study", "--list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == list(shipped)
    assert out[-1].split(None, 1)[1] == ("A tiny study for CI and for trying the command: 2 "
                                         "cells x 2 architectures x 3 runs.")
    assert all(len(line.split(None, 1)) == 2 for line in out)
    assert main(["study", "--list", "smoke"]) == 2


def test_grid_cells_are_the_cartesian_product_last_key_fastest(tmp_path):
    """[grid] with two keys of 2 values: 4 cells c00..c03 in file order, the last key varying
    fastest; a sub-table ([grid.sensors]) is the same as dotted keys."""
    dotted = spec.load_study(_file(tmp_path, TINY + '[grid]\n"world.start_margin" = [0.001, '
                                   '0.002]\n"sensors.noise_sigma" = [0, 0.1]\n', "a.toml"))
    nested = spec.load_study(_file(tmp_path, TINY + '[grid.world]\nstart_margin = [0.001, 0.002]'
                                   '\n[grid.sensors]\nnoise_sigma = [0, 0.1]\n', "b.toml"))
    assert [c.id for c in dotted.cells] == ["c00", "c01", "c02", "c03"]
    assert [c.overrides for c in dotted.cells] == [
        {"world.start_margin": 0.001, "sensors.noise_sigma": 0.0},
        {"world.start_margin": 0.001, "sensors.noise_sigma": 0.1},
        {"world.start_margin": 0.002, "sensors.noise_sigma": 0.0},
        {"world.start_margin": 0.002, "sensors.noise_sigma": 0.1}]
    assert [c.overrides for c in nested.cells] == [c.overrides for c in dotted.cells]
    assert dotted.grid_keys == ("world.start_margin", "sensors.noise_sigma")
    assert dotted.cells[3].config.sensors.noise_sigma == 0.1


def test_set_layers_and_command_line_set(tmp_path):
    """base, then [set], then --set, then the cell: each layer wins over the one before."""
    text = TINY + '[[variant]]\n[[variant]]\n"evolution.generations" = 4\n'
    s = spec.load_study(_file(tmp_path, text), overrides=["evolution.generations=3",
                                                          "sensors.noise_sigma=0"])
    assert s.settings == {"evolution.generations": 3, "world.epoch_steps": 50,
                          "sensors.noise_sigma": 0.0}
    assert [c.config.evolution.generations for c in s.cells] == [3, 4]
    assert all(c.config.world.epoch_steps == 50 for c in s.cells)
    assert s.job_config(s.cells[1], "aaa", 7).run.seed == 7


# ------------------------------------------------------------------------------ bad files

BAD = [
    ("unknown-key", TINY.replace("long_epochs", "long_epoch"), [],
     ["unknown key 'long_epoch'", "did you mean 'long_epochs'?"]),
    ("grid-key-not-a-setting", TINY + '[grid]\n"sensors.noise_sigmaa" = [0.1]\n', [],
     ["unknown key 'sensors.noise_sigmaa'", "[grid]", "did you mean 'sensors.noise_sigma'?"]),
    ("grid-value-out-of-range", TINY + '[grid]\n"sensors.noise_sigma" = [0.1, -1]\n', [],
     ["invalid value for 'sensors.noise_sigma': -1", "allowed: a finite number >= 0"]),
    ("empty-grid-list", TINY + '[grid]\n"sensors.noise_sigma" = []\n', [],
     ["empty list for 'sensors.noise_sigma'"]),
    ("empty-grid", TINY + "[grid]\n", [], ["empty [grid]"]),
    ("grid-value-not-a-list", TINY + '[grid]\n"sensors.noise_sigma" = 0.1\n', [],
     ["invalid value for 'sensors.noise_sigma': 0.1", "allowed: a list of values"]),
    ("runs-below-1", TINY.replace("runs = 2", "runs = 0"), [],
     ["invalid value for 'runs': 0", "allowed: an integer in [1, 10000]"]),
    ("runs-not-an-integer", TINY.replace("runs = 2", "runs = true"), [],
     ["invalid value for 'runs': True"]),
    ("--runs-below-1", TINY, ["--runs", "0"], ["invalid value for --runs: 0"]),
    ("missing-archs", TINY.replace('archs = ["aaa", "autoteaching"]\n', ""), [],
     ["missing key 'archs'"]),
    ("unknown-arch", TINY.replace('"aaa", ', '"aa", '), [],
     ["unknown architecture 'aa'", "did you mean 'aaa'?"]),
    ("grid-and-variant", TINY + '[grid]\n"sensors.noise_sigma" = [0.1]\n'
     '[[variant]]\n"sensors.noise_sigma" = 0.1\n', [],
     ["[grid] and [[variant]] together", "allowed: one of them"]),
    ("arch-is-the-study's", TINY + '"controller.arch" = "aaa"\n', [],
     ["'controller.arch' cannot be set", "archs"]),
    ("seed-in-a-variant", TINY + '[[variant]]\n"run.seed" = 3\n', [],
     ["'run.seed' cannot be set", "runs"]),
    ("bad---set", TINY, ["--set", "evolution.generatons=3"],
     ["unknown key 'evolution.generatons'", "did you mean 'evolution.generations'?"]),
    ("variant-constraint", TINY + '[[variant]]\n"sensors.model" = "table"\n', [],
     ["sensors.table_file", "[[variant]] 1", "non-empty path"]),
    ("missing-table-file", TINY + '[[variant]]\n"sensors.model" = "table"\n'
     '"sensors.table_file" = "no/such.sample"\n', [], ["cell c00", "no/such.sample"]),
    ("same-cell-twice", TINY + '[[variant]]\n"sensors.noise_sigma" = 0.1\n'
     '[[variant]]\n"sensors.noise_sigma" = 0.1\n', [], ["cells c00 and c01 are the same"]),
    ("unknown-base", TINY.replace('"quick"', '"quik"'), [],
     ["'quik' is neither a preset nor a file", "did you mean 'quick'?"]),
    ("unknown-executor", TINY, ["--executor", "rya"],
     ["unknown executor 'rya'", "did you mean 'ray'?"]),
    ("address-without-ray", TINY, ["--address", "auto"], ["--address is for --executor ray"]),
]


@pytest.mark.parametrize("text, extra, expected", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_a_bad_study_is_one_line_exit_2_before_any_work(tmp_path, capsys, text, extra,
                                                        expected):
    """Each mistake: exit 2, one line ``error: ...`` naming the key (the closest valid one for
    a misspelt name, the allowed values for a bad one), and nothing written."""
    out = tmp_path / "out"
    rc = _study([str(_file(tmp_path, text)), "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for snippet in expected:
        assert snippet in lines[0], (snippet, lines[0])
    assert not out.exists() or not (out / "jobs").exists()


def test_an_out_holding_another_study_is_refused(tmp_path, capsys):
    """--out with another study's cells.json, or with files of no study: one line, exit 2;
    the study already there is left as it is."""
    out = tmp_path / "out"
    assert _study([str(_file(tmp_path, TINY.replace("runs = 2", "runs = 1"))), "--out",
                   str(out)]) == 0
    before = (out / "cells.json").read_bytes()
    capsys.readouterr()
    other = _file(tmp_path, TINY.replace("runs = 2", "runs = 1") + '[grid]\n'
                  '"sensors.noise_sigma" = [0.0, 0.1]\n', "other.toml")
    assert _study([str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert "holds another study" in err and "grid_keys" in err and "cells" in err
    assert (out / "cells.json").read_bytes() == before
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("mine")
    assert _study([str(other), "--out", str(junk)]) == 2
    err = capsys.readouterr().err.strip()
    assert "not empty and holds no study" in err and "\n" not in err


# ---------------------------------------------------------------------------- what DIR holds

@pytest.fixture(scope="module")
def dedupe_study(tmp_path_factory) -> tuple[Path, Path]:
    """TINY over an AAA-only grid key (3 values): (study file, DIR) after the study ran."""
    d = tmp_path_factory.mktemp("dedupe")
    f = _file(d, TINY + '[grid]\n"controller.aaa_learning_rate" = [0.03, 0.1, 0.3]\n')
    out = d / "out"
    assert _study([str(f), "--out", str(out), "--workers", "2"]) == 0
    return f, out


def test_an_aaa_only_grid_key_runs_autoteaching_once_per_seed(dedupe_study):
    """Auto-teaching does not read controller.aaa_learning_rate: its jobs in the 3 cells have
    one config hash per seed, so each runs once (in the first cell's directory), and the rows
    of the other cells share its result; AAA runs in every cell."""
    _, out = dedupe_study
    dirs = sorted(str(p.parent.relative_to(out / "jobs"))
                  for p in (out / "jobs").rglob("config.toml"))
    assert dirs == ["c00/aaa/seed01", "c00/aaa/seed02", "c00/autoteaching/seed01",
                    "c00/autoteaching/seed02", "c01/aaa/seed01", "c01/aaa/seed02",
                    "c02/aaa/seed01", "c02/aaa/seed02"]
    rows = _rows(out / "results.csv")
    assert len(rows) == 3 * 2 * 2
    at = [r for r in rows if r["arch"] == "autoteaching"]
    assert [r["cell"] for r in at] == ["c00", "c00", "c01", "c01", "c02", "c02"]
    assert [r["controller.aaa_learning_rate"] for r in at] == ["0.03", "0.03", "0.1", "0.1",
                                                                "0.3", "0.3"]
    strip = [{k: v for k, v in r.items() if k not in ("cell", "controller.aaa_learning_rate")}
             for r in at]
    assert strip[0::2] == [strip[0]] * 3 and strip[1::2] == [strip[1]] * 3
    aaa = [r for r in rows if r["arch"] == "aaa"]
    assert len({r["config_hash"] for r in aaa}) == 6


def test_the_study_directory_and_results_csv(dedupe_study):
    """DIR: study.toml (the file as given), cells.json (what part B reads), results.csv with
    the documented columns, sorted by (cell, arch, seed), and each job's result.json equal to
    its row; a job's champion feeds `anticipate longrun --seed S`, which lives its long life."""
    f, out = dedupe_study
    assert (out / "study.toml").read_bytes() == f.read_bytes()
    cells = json.loads((out / "cells.json").read_text())
    assert cells["name"] == "tiny" and cells["runs"] == 2 and cells["long_epochs"] == 20
    assert cells["grid_keys"] == ["controller.aaa_learning_rate"]
    assert cells["archs"] == ["aaa", "autoteaching"]
    assert [(c["id"], c["overrides"]) for c in cells["cells"]] == [
        ("c00", {"controller.aaa_learning_rate": 0.03}),
        ("c01", {"controller.aaa_learning_rate": 0.1}),
        ("c02", {"controller.aaa_learning_rate": 0.3})]
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header == ["cell", "controller.aaa_learning_rate", "arch", "seed", "config_hash",
                      "online_best", "reeval_score", "crashes", "start_crashes", "targets",
                      "crash_free", "first_crash_epoch", "frozen_crashes", "extended_epochs",
                      "extended_crashes"]
    rows = _rows(out / "results.csv")
    assert [(r["cell"], r["arch"], int(r["seed"])) for r in rows] == sorted(
        (r["cell"], r["arch"], int(r["seed"])) for r in rows)
    for r in rows:
        assert r["crash_free"] == ("yes" if r["crashes"] == "0" else "no")
        assert (r["first_crash_epoch"] == "") == (r["crashes"] == "0")
        assert int(r["start_crashes"]) <= int(r["crashes"]) <= 20 and r["frozen_crashes"] != ""
        assert r["extended_epochs"] == "0" and r["extended_crashes"] == ""
    r = rows[0]
    job = out / "jobs" / "c00" / "aaa" / "seed01"
    res = json.loads((job / "result.json").read_text())
    assert res["config_hash"] == r["config_hash"] and res["crashes"] == int(r["crashes"])
    gens = files.read_csv(job / "generations.csv")
    assert float(r["online_best"]) == gens["best"][-1]
    assert float(r["reeval_score"]) == runs.load_champion(job).score
    life = job.parent / "life"
    assert main(["longrun", str(job), "--epochs", "20", "--schedule", "alternate:10", "--seed",
                 "1", "--out", str(life), "--quiet"]) == 0
    assert json.loads((life / "summary.json").read_text())["crashes"] == int(r["crashes"])


def test_a_rerun_does_nothing_new_and_more_runs_keep_the_seeds_done(dedupe_study, tmp_path,
                                                                    capsys):
    """The same command again: every job is found done, no job file is rewritten, results.csv
    is the same bytes.  --runs 3 on the same DIR keeps seeds 1-2 and adds seed 3: its
    results.csv equals a fresh study's with --runs 3 minus nothing (rows of seeds 1-2
    included)."""
    f, out = dedupe_study
    before = {p: p.stat().st_mtime_ns for p in (out / "jobs").rglob("*") if p.is_file()}
    csv_before = (out / "results.csv").read_bytes()
    capsys.readouterr()
    assert main(["study", str(f), "--out", str(out)]) == 0
    assert "8 distinct jobs, 8 done already" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert (out / "results.csv").read_bytes() == csv_before
    grown = tmp_path / "grown"
    import shutil

    shutil.copytree(out, grown)
    assert _study([str(f), "--out", str(grown), "--runs", "3"]) == 0
    rows = _rows(grown / "results.csv")
    assert len(rows) == 3 * 2 * 3
    old = {(r["cell"], r["arch"], r["seed"]): r for r in _rows(out / "results.csv")}
    assert all(r == old[k] for r in rows if (k := (r["cell"], r["arch"], r["seed"])) in old)
    assert json.loads((grown / "cells.json").read_text())["runs"] == 3


def test_a_crash_free_champion_lives_its_extended_life(tmp_path):
    """With extended_epochs > 0, exactly the crash-free champions live the extended life; it
    meets the long life's start draws, so its first long_epochs epochs are the long life's.
    (At this budget the auto-teaching champion of seed 1 is crash-free in 50 epochs.)"""
    text = _extended_text()
    out = tmp_path / "out"
    assert _study([str(_file(tmp_path, text)), "--out", str(out), "--workers", "2"]) == 0
    rows = _rows(out / "results.csv")
    assert any(r["crash_free"] == "yes" for r in rows), rows
    for r in rows:
        job = out / "jobs" / r["cell"] / r["arch"] / f"seed{int(r['seed']):02d}"
        if r["crash_free"] == "yes":
            assert r["extended_epochs"] == "80" and r["extended_crashes"] != ""
            fields = ("outcome", "step", "fitness", "error", "weight_norm")
            ext = files.load_npz(job / "extended.npz", fields, "extended")
            long = files.load_npz(job / "long.npz", fields, "long")
            for k in fields:  # the same life: its first long_epochs epochs bit for bit
                assert np.array_equal(ext[k][:, :50], long[k]), k
            assert int(r["extended_crashes"]) == int((ext["outcome"] == 2).sum())
        else:
            assert r["extended_epochs"] == "0" and r["extended_crashes"] == ""
            assert not (job / "extended.npz").exists()


def _extended_text() -> str:
    """TINY, auto-teaching, 3 runs of 5 generations: seed 1's champion is crash-free."""
    return (TINY.replace("runs = 2", "runs = 3").replace("long_epochs = 20", "long_epochs = 50")
            .replace("extended_epochs = 0", "extended_epochs = 80")
            .replace('"evolution.generations" = 2', '"evolution.generations" = 5')
            .replace('"world.epoch_steps" = 50', '"world.epoch_steps" = 100')
            .replace('archs = ["aaa", "autoteaching"]', 'archs = ["autoteaching"]'))


def test_jobs_run_together_are_the_jobs_run_alone_byte_for_byte(tmp_path):
    """A worker that runs a cell's 3 jobs together (their evolutions in lockstep, their long
    lives, frozen controls and extended lives in shared kernel calls) writes the same bytes
    in every job file (timing.csv aside: wall-clock seconds) and the same results.csv as one
    job a task (--batch 1).  timing.json adds up: the evolve phase's robot-steps are those of
    the runs' timing.csv, and the total is the sum of the phases."""
    f = _file(tmp_path, _extended_text())
    alone, together = tmp_path / "alone", tmp_path / "together"
    assert _study([str(f), "--out", str(alone), "--workers", "1", "--batch", "1"]) == 0
    assert _study([str(f), "--out", str(together), "--workers", "1"]) == 0
    assert (alone / "results.csv").read_bytes() == (together / "results.csv").read_bytes()
    assert any(r["crash_free"] == "yes" for r in _rows(together / "results.csv"))
    names = sorted(p.relative_to(alone) for p in (alone / "jobs").rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(together) for p in (together / "jobs").rglob("*")
                           if p.is_file())
    for rel in names:
        if rel.name != "timing.csv":
            assert (alone / rel).read_bytes() == (together / rel).read_bytes(), rel
    t = json.loads((together / "timing.json").read_text())
    assert (t["batch"], t["workers"], t["jobs_run"]) == (8, 1, 3)
    evolved = sum(int(sum(files.read_csv(p)["robot_steps"]))
                  for p in (together / "jobs").rglob("timing.csv"))
    ph = t["phases"]
    assert 0 < evolved <= ph["evolve"]["robot_steps"]  # + the final re-evaluations
    assert ph["extended"]["robot_steps"] > 0 and ph["long_lives"]["robot_steps"] > 0
    assert t["total"]["robot_steps"] == sum(p["robot_steps"] for p in ph.values())
    assert t["archs"]["autoteaching"]["evolve"] == ph["evolve"]
    assert t["total"]["seconds"] >= ph["evolve"]["worker_seconds"] > 0


# ----------------------------------------------------------------- cells whose data is absent

#: TINY (auto-teaching, one run): the defaults, and the wall table named by its file name
WITH_TABLE = (TINY.replace('archs = ["aaa", "autoteaching"]', 'archs = ["autoteaching"]')
              .replace("runs = 2", "runs = 1")
              + '[[variant]]\n[[variant]]\n"sensors.model" = "table"\n'
                '"sensors.table_file" = "khepera-wall.sample"\n')
SKIP_LINE = ("skipping cell c01 (sensors.table_file = khepera-wall.sample): not found; it comes "
             "from evorobotpy2, folder xdiscrim/ — set ANTICIPATE_DATA")


def test_a_cell_whose_table_is_absent_is_skipped_and_the_others_are_unchanged(
        made_up_data, tmp_path, monkeypatch, capsys):
    """With the table (a made-up one) the study runs both cells.  Without it: one line on
    stderr for the cell left out, which has no job and no row; the other cell's rows are the
    full study's, byte for byte; skipped.json and summary.md list the cell left out.  The
    same command once the table is there runs the cell left out: the full study's results."""
    f = _file(tmp_path, WITH_TABLE)
    full = tmp_path / "full"
    assert _study([str(f), "--out", str(full), "--workers", "1"]) == 0
    assert not (full / runner.SKIPPED).exists()
    assert "skipping" not in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setenv(data.ENV_VAR, str(empty))
    out = tmp_path / "out"
    assert _study([str(f), "--out", str(out), "--workers", "1"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert [line for line in err if "skipping" in line] == [SKIP_LINE]
    full_rows = (full / "results.csv").read_text().splitlines()
    assert len(full_rows) == 3
    assert (out / "results.csv").read_text().splitlines() == [
        r for r in full_rows if not r.startswith("c01,")]
    assert not (out / "jobs" / "c01").exists()
    assert (out / "cells.json").read_bytes() == (full / "cells.json").read_bytes()
    skipped = json.loads((out / runner.SKIPPED).read_text())
    assert [(c["id"], c["missing"]) for c in skipped["cells"]] == [
        ("c01", [{"key": "sensors.table_file", "value": "khepera-wall.sample",
                  "comes_from": "evorobotpy2, folder xdiscrim/, file khepera-wall.sample"}])]
    assert skipped["searched"] == [str(empty)]
    assert {r["cell"] for r in _rows(out / "summary.csv")} == {"c00"}
    md = (out / "summary.md").read_text()
    assert "## Skipped cells" in md and "| c01 |" in md.split("## Skipped cells", 1)[1]
    monkeypatch.setenv(data.ENV_VAR, str(made_up_data))
    assert _study([str(f), "--out", str(out), "--workers", "1"]) == 0
    assert "skipping" not in capsys.readouterr().err
    assert not (out / runner.SKIPPED).exists()
    assert (out / "results.csv").read_bytes() == (full / "results.csv").read_bytes()
    assert "Skipped cells" not in (out / "summary.md").read_text()


def test_a_study_whose_every_cell_lacks_its_table_is_refused_in_one_line(no_data, tmp_path,
                                                                          capsys):
    """Every cell reads the absent table: exit 2 and one line before anything is written,
    naming the cells, the file, where it was looked for and where it comes from."""
    text = (TINY + '"sensors.model" = "table"\n"sensors.table_file" = "khepera-wall.sample"\n'
            '[grid]\n"sensors.noise_sigma" = [0.0, 0.1]\n')
    out = tmp_path / "out"
    assert _study([str(_file(tmp_path, text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err, err
    assert err.startswith("error: no cell of study tiny can run: cells c00, c01 need "
                          "sensors.table_file = khepera-wall.sample: data file "
                          "khepera-wall.sample not found (looked in "), err
    assert str(no_data) in err
    assert err.endswith("it comes from evorobotpy2, folder xdiscrim/, file khepera-wall.sample; "
                        "put it in a folder named by ANTICIPATE_DATA")
    assert not out.exists()


def test_first_seed_moves_the_seeds(tmp_path):
    """``first_seed = 3`` with 2 runs: seeds 3 and 4 for every (cell, arch), in results.csv and
    in the run directories; cells.json records it (and a study of seeds from 1 does not, so
    the directories of earlier studies still match their files)."""
    f = _file(tmp_path, TINY.replace("runs = 2\n", "runs = 2\nfirst_seed = 3\n"))
    s = spec.load_study(f)
    assert list(s.seeds) == [3, 4] and s.identity()["first_seed"] == 3
    assert "first_seed" not in spec.load_study(_file(tmp_path, TINY, "plain.toml")).identity()
    out = tmp_path / "out"
    assert _study([str(f), "--out", str(out), "--workers", "1"]) == 0
    rows = _rows(out / "results.csv")
    assert sorted({int(r["seed"]) for r in rows}) == [3, 4] and len(rows) == 4
    assert json.loads((out / "cells.json").read_text())["first_seed"] == 3
    assert sorted(p.name for p in (out / "jobs" / "c00" / "aaa").iterdir()) == ["seed03", "seed04"]
    bad = _file(tmp_path, TINY.replace("runs = 2\n", "runs = 2\nfirst_seed = 0\n"), "bad.toml")
    with pytest.raises(spec.ConfigError, match="first_seed"):
        spec.load_study(bad)
