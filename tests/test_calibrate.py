"""`anticipate calibrate`: the file's checks, the distance, a search that resumes after a
SIGKILL to the same trials.csv, job reuse, the same bytes on Ray, best.toml as a config.

The tiny calibration: the ``quick`` preset, 2 generations, 20-epoch lives of 50 steps, 2 runs
a trial, 4 trials (2 random, then TPE), a confirmation at 2 fresh seeds."""

from __future__ import annotations

import csv
import math
import random
import signal
import sqlite3
import time
from pathlib import Path

import pytest

from anticipate import config as config_mod
from anticipate.calibration import spec
from anticipate.calibration.search import trial_seed
from anticipate.cli import main
from anticipate.config import ConfigError
from support import killed_cli, tiny_calibration

pytest.importorskip("optuna")


# the random moment of the kill: after this many jobs have finished, plus a fraction of a
# second (drawn once from a fixed seed, so that a failure can be replayed; counted in jobs,
# not in seconds, so that a loaded machine does not move it past the end)
_R = random.Random(20041217)
KILL_AFTER_JOBS = _R.randint(1, 6)


def tiny(d: Path, name: str = "tiny.toml", *, extra_set: str = "", extra_space: str = "",
         extra_target: str = "", replace: tuple[str, str] | None = None) -> Path:
    text = tiny_calibration(extra_set=extra_set, extra_space=extra_space,
                            extra_target=extra_target)
    if replace:
        assert replace[0] in text
        text = text.replace(*replace)
    d.mkdir(parents=True, exist_ok=True)
    p = d / name
    p.write_text(text)
    return p


def calibrate(*argv: str) -> int:
    return main(["calibrate", *argv, "--quiet"])


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, Path, float]:
    """The tiny calibration run uninterrupted on the local executor: (file, out, seconds)."""
    d = tmp_path_factory.mktemp("cal")
    f = tiny(d)
    t0 = time.perf_counter()
    assert calibrate(str(f), "--out", str(d / "ref"), "--workers", "2") == 0
    return f, d / "ref", time.perf_counter() - t0


# ------------------------------------------------------------------------------- the file

def test_the_file_is_a_study_with_a_space_and_targets(tmp_path):
    cal = spec.load_calibration(tiny(tmp_path))
    assert (cal.trials, cal.seed, cal.startup_trials, cal.confirm_runs) == (4, 3, 2, 2)
    assert cal.study.runs == 2 and cal.study.archs == ("aaa", "autoteaching")
    lr, speed = cal.space
    assert (lr.key, lr.low, lr.high, lr.log, lr.integer) == (
        "controller.aaa_learning_rate", 0.03, 0.3, True, False)
    assert speed.choices == (0.08, 0.144)
    a, b = cal.targets
    assert (a.name, a.value, a.weight, a.scale) == ("aaa.crashes_mean", 1.0, 1.0, 5.0)
    assert (b.name, b.value, b.weight, b.scale) == ("autoteaching.crashes_mean", 5.0, 1.0, 5.0)
    assert spec.load_calibration(tiny(tmp_path), trials=9).trials == 9


def test_the_distance_is_the_weighted_rms_of_scaled_errors(tmp_path):
    """Computed by hand: errors (3 - 1) / 5 = 0.4 and (2 - 5) / 5 = -0.6 with weights 1 and 3:
    sqrt((1 * 0.16 + 3 * 0.36) / 4) = sqrt(0.31)."""
    cal = spec.load_calibration(tiny(tmp_path, replace=(
        '"autoteaching.crashes_mean" = 5',
        '"autoteaching.crashes_mean" = {value = 5, weight = 3}')))
    d = cal.distance({"aaa.crashes_mean": 3.0, "autoteaching.crashes_mean": 2.0})
    assert d == pytest.approx(math.sqrt(0.31), rel=1e-15)
    assert cal.distance({"aaa.crashes_mean": 1.0, "autoteaching.crashes_mean": 5.0}) == 0.0
    assert cal.distance({"aaa.crashes_mean": math.nan, "autoteaching.crashes_mean": 5.0}) \
        == math.inf
    assert cal.distance({"autoteaching.crashes_mean": 5.0}) == math.inf


def test_every_statistic_of_the_summary_can_be_a_target(tmp_path):
    """The names follow the study summary's numeric columns; the mean crashes and the
    on-line best are among them."""
    assert {"crashes_mean", "online_best_mean", "crash_free_fraction",
            "crashes_median"} <= set(spec.STATISTICS)
    assert "arch" not in spec.STATISTICS and "cell" not in spec.STATISTICS


def test_trial_seeds_differ_and_depend_on_the_file_seed():
    seeds = {trial_seed(1, k) for k in range(1000)}
    assert len(seeds) == 1000
    assert trial_seed(1, 0) != trial_seed(2, 0) and trial_seed(1, 5) == trial_seed(1, 5)


def test_packaged_calibrations_are_found_by_name_and_listed(capsys, tmp_path):
    """``calibrate paper`` is the packaged file, ``calibrate --list`` names each with its
    first comment line; a path works as before, and an unknown name gets the closest one."""
    shipped = spec.packaged_calibrations()
    assert {"paper", "paper-single-rung"} <= set(shipped) and shipped["paper"].is_file()
    assert spec.calibration_path("paper") == shipped["paper"]
    assert spec.load_calibration("paper").name == "calibrate-paper"
    assert spec.load_calibration("paper-single-rung").name == "calibrate-paper-single-rung"
    copy = tmp_path / "mine.toml"
    copy.write_text(shipped["paper"].read_text())
    assert spec.load_calibration(str(copy)).text == shipped["paper"].read_text()
    assert main(["calibrate", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == sorted(shipped)
    assert lines[0].split(None, 1)[1].startswith("Under which reading")
    with pytest.raises(ConfigError, match="did you mean 'paper'"):
        spec.calibration_path("papr")
    assert main(["calibrate", "--list", "--out", "x"]) == 2
    assert main(["calibrate", "paper"]) == 2  # no --out
    assert capsys.readouterr().err.count("\n") == 2


BAD = [
    ({"extra_target": '"aaa.crash_rate" = 1\n'}, "unknown statistic 'aaa.crash_rate'"),
    ({"extra_target": '"reactive.crashes_mean" = 1\n'},
     "unknown statistic 'reactive.crashes_mean'"),
    ({"extra_target": '"aaa.wilcoxon_p" = 0.5\n'}, "needs the frozen control"),
    ({"extra_target": '"aaa.crashes_median" = nan\n'}, "allowed: a finite number"),
    ({"extra_target": '"aaa.crashes_median" = {value = 1, weight = 0}\n'}, "weight"),
    ({"replace": ('"world.max_speed" = {choices = [0.08, 0.144]}',
                  '"world.max_speed" = {low = 0.2, high = 0.1}')},
     "low = 0.2 is not below high = 0.1"),
    ({"replace": ('"world.max_speed" = {choices = [0.08, 0.144]}',
                  '"world.max_speed" = {low = 0.1, high = 0.1}')}, "is not below high"),
    ({"extra_space": '"world.max_sped" = {low = 0.1, high = 0.2}\n'}, "world.max_speed"),
    ({"extra_space": '"evolution.generations" = {low = 1, high = 5, int = true}\n'},
     "'evolution.generations' is both in [space] and in [set]"),
    ({"extra_space": '"world.start_margin" = {low = 0.001, high = 0.01, step = 2}\n'},
     "unknown field 'step'"),
    ({"extra_space": '"world.start_margin" = {low = 0, high = 0.01, log = true}\n'},
     "a number > 0 on a log scale"),
    ({"replace": ('"world.max_speed" = {choices = [0.08, 0.144]}',
                  '"world.max_speed" = {choices = []}')}, "a non-empty list of values"),
    ({"replace": ("trials = 4", "trials = 0")}, "invalid value for 'trials': 0"),
    ({"extra_target": '[grid]\n"sensors.noise_sigma" = [0, 0.1]\n'},
     "a calibration file has no [grid]"),
    ({"extra_target": '[[variant]]\n"sensors.noise_sigma" = 0.1\n'},
     "a calibration file has no [variant]"),
    ({"replace": ("seed = 3", "seeds = 3")}, "unknown key 'seeds'"),
    ({"replace": ("trials = 4", "trials = 4\nscenarios = 1")}, "'scenarios'"),
    ({"replace": ("trials = 4", "trials = 4\nrungs = [3, 6]")}, "does not start at runs"),
    ({"extra_target": '"aaa.fig5_fall_mean" = 1\n'}, "needs the adaptation scenarios"),
]


@pytest.mark.parametrize("edit, message", BAD, ids=[m for _, m in BAD])
def test_a_bad_file_is_one_line_and_exit_2(tmp_path, capsys, edit, message):
    f = tiny(tmp_path, **edit)
    assert calibrate(str(f), "--out", str(tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert not (tmp_path / "out" / "optuna.db").exists()


def test_an_empty_space_and_bad_trials_are_refused(tmp_path, capsys):
    f = tiny(tmp_path, replace=('[space]\n"controller.aaa_learning_rate" = {low = 0.03, high = '
                                '0.3, log = true}\n"world.max_speed" = {choices = [0.08, 0.144]}',
                                "[space]"))
    assert calibrate(str(f), "--out", str(tmp_path / "o")) == 2
    assert "empty [space]" in capsys.readouterr().err
    assert calibrate(str(tiny(tmp_path)), "--out", str(tmp_path / "o"), "--trials", "0") == 2
    assert "--trials" in capsys.readouterr().err


def test_an_out_holding_another_calibration_is_refused(reference, tmp_path, capsys):
    _, ref, _ = reference
    other = tiny(tmp_path, replace=("seed = 3", "seed = 4"))
    assert calibrate(str(other), "--out", str(ref)) == 2
    err = capsys.readouterr().err
    assert "holds another calibration" in err and "seed" in err and err.count("\n") == 1


# ---------------------------------------------------------------------------- the search

def _trials_in_db(out: Path) -> list[tuple[int, str]]:
    """(k, state) of every trial in the storage."""
    con = sqlite3.connect(out / "optuna.db")
    try:
        rows = con.execute(
            "SELECT a.value_json, t.state FROM trials t JOIN trial_user_attributes a "
            "ON a.trial_id = t.trial_id WHERE a.key = 'k' ORDER BY t.number").fetchall()
    finally:
        con.close()
    return [(int(k), state) for k, state in rows]


def test_a_calibration_writes_its_outputs(reference):
    f, out, _ = reference
    lines = (out / "trials.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["trial", "controller.aaa_learning_rate", "world.max_speed"]
    assert header[3:5] == ["aaa.crashes_mean", "autoteaching.crashes_mean"]
    assert header[-1] == "distance"
    assert [r.split(",")[0] for r in lines[1:]] == ["0", "1", "2", "3"]
    assert [k for k, s in _trials_in_db(out) if s == "COMPLETE"] == [0, 1, 2, 3]
    for name in ("best.toml", "summary.md", "figures/optimization_history.png",
                 "figures/param_importances.png", "confirm/results.csv", "confirm/summary.md"):
        assert (out / name).is_file(), name
    md = (out / "summary.md").read_text()
    assert "## Confirmation" in md and "optuna-dashboard sqlite:///optuna.db" in md
    # the confirmation's seeds are fresh: 3 and 4, after the trials' 1 and 2
    conf = (out / "confirm" / "results.csv").read_text().splitlines()
    seeds = {int(r.split(",")[header_index(conf[0], "seed")]) for r in conf[1:]}
    assert seeds == {3, 4}


def header_index(header: str, name: str) -> int:
    return header.split(",").index(name)


def test_best_toml_is_a_config_layer_with_the_best_settings(reference):
    _, out, _ = reference
    rows = [r.split(",") for r in (out / "trials.csv").read_text().splitlines()]
    best = min(rows[1:], key=lambda r: (float(r[-1]), int(r[0])))
    cfg = config_mod.load_config("quick", out / "best.toml")
    assert cfg.controller.aaa_learning_rate == float(best[1])
    assert cfg.world.max_speed == float(best[2])
    assert cfg.evolution.generations == 2 and cfg.world.epoch_steps == 50


def test_equal_jobs_of_two_trials_run_once(reference):
    """Every run directory is one (config, seed): the trials' jobs number the distinct
    configs they proposed, not the trials; auto-teaching does not read AAA's step, so it
    runs once per wheel speed."""
    _, out, _ = reference
    rows = [r.split(",") for r in (out / "trials.csv").read_text().splitlines()[1:]]
    aaa_configs = {(r[1], r[2]) for r in rows}
    speeds = {r[2] for r in rows}
    dirs = [p.parent for p in (out / "jobs").rglob("result.json")]
    trial_dirs = {d for d in dirs if int(d.name.removeprefix("seed")) <= 2}
    by_arch = {a: [d for d in trial_dirs if d.parent.name == a] for a in ("aaa", "autoteaching")}
    assert len(by_arch["aaa"]) == 2 * len(aaa_configs)
    assert len(by_arch["autoteaching"]) == 2 * len(speeds) < 2 * len(rows)


def test_more_trials_extend_the_search(reference, tmp_path):
    """Trials 0-1, then --trials 4 in the same --out: the same trials.csv as 4 at once."""
    f, ref, _ = reference
    out = tmp_path / "grown"
    assert calibrate(str(f), "--out", str(out), "--trials", "2") == 0
    assert len((out / "trials.csv").read_text().splitlines()) == 3
    assert calibrate(str(f), "--out", str(out)) == 0
    assert (out / "trials.csv").read_bytes() == (ref / "trials.csv").read_bytes()


def test_a_killed_calibration_resumes_with_no_trial_lost_or_counted_twice(reference, tmp_path):
    """SIGKILL of the calibration at a named moment (its driver has taken in a seeded number
    of finished jobs), then the same command: every
    finished trial is kept, none is in the storage twice, and trials.csv equals the
    uninterrupted calibration's byte for byte."""
    f, ref, _ = reference
    out = tmp_path / "killed"
    argv = ["calibrate", str(f), "--out", str(out), "--workers", "2", "--quiet"]
    # the driver kills itself once it has taken in its KILL_AFTER_JOBS-th finished job
    assert killed_cli(argv, f"result:{KILL_AFTER_JOBS}:kill") == -signal.SIGKILL
    assert not (out / "summary.md").exists(), "it finished before the kill"
    before = [k for k, s in _trials_in_db(out) if s == "COMPLETE"]
    assert before == list(range(len(before)))
    assert main(argv) == 0
    complete = [k for k, s in _trials_in_db(out) if s == "COMPLETE"]
    assert complete == [0, 1, 2, 3]  # each k once, the ones done before the kill kept
    assert (out / "trials.csv").read_bytes() == (ref / "trials.csv").read_bytes()
    assert (out / "best.toml").read_bytes() == (ref / "best.toml").read_bytes()
    assert (out / "confirm" / "results.csv").read_bytes() == \
        (ref / "confirm" / "results.csv").read_bytes()


def test_ray_gives_the_same_trials_csv(reference, tmp_path):
    """The same tiny calibration on Ray tasks, its first 2 trials (a search's first trials do
    not depend on how many follow): trials.csv byte-identical to the local one's first rows."""
    pytest.importorskip("ray")
    import ray

    from anticipate.studies import executors

    f, ref, _ = reference
    executors.start_local_ray(2)
    try:
        out = tmp_path / "ray"
        assert calibrate(str(f), "--out", str(out), "--executor", "ray", "--workers", "2",
                         "--trials", "2") == 0
    finally:
        ray.shutdown()
    local = (ref / "trials.csv").read_text().splitlines(keepends=True)
    assert (out / "trials.csv").read_text() == "".join(local[:3])


def test_a_space_key_is_checked_against_the_setting(tmp_path):
    """Both ends of a range must be valid values of the setting (its own allowed range)."""
    f = tiny(tmp_path, extra_space='"sensors.noise_sigma" = {low = -0.1, high = 0.1}\n')
    with pytest.raises(ConfigError, match="noise_sigma"):
        spec.load_calibration(f)


def test_the_confirmation_may_ask_for_more_lives(reference, tmp_path):
    """The same calibration with the confirmation's frozen control, extended lives and
    adaptation scenarios turned on, in a copy of the finished --out: the trials are kept
    (trials.csv byte-identical, no trial rerun) and the confirmation's jobs add the lives."""
    import shutil

    f, ref, _ = reference
    out = tmp_path / "more"
    shutil.copytree(ref, out)
    more = tiny(tmp_path, "more.toml", replace=("confirm_runs = 2", "confirm_runs = 2\n"
                                                "confirm_frozen_control = true\n"
                                                "confirm_extended_epochs = 40\n"
                                                "confirm_scenarios = true"))
    cal = spec.load_calibration(more)
    assert (cal.confirm_frozen_control, cal.confirm_extended_epochs, cal.confirm_scenarios) == \
        (True, 40, True)
    assert calibrate(str(more), "--out", str(out)) == 0
    assert (out / "trials.csv").read_bytes() == (ref / "trials.csv").read_bytes()
    assert [k for k, s in _trials_in_db(out) if s == "COMPLETE"] == [0, 1, 2, 3]
    with open(out / "confirm" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 and all(r["frozen_crashes"] != "" for r in rows)
    assert all(r["extended_epochs"] == ("40" if r["crash_free"] == "yes" else "0") for r in rows)
    scen = (out / "confirm" / "scenarios.csv").read_text().splitlines()
    assert len(scen) == 1 + 4 * 3 * 20  # 4 jobs x 3 scenarios x 20 windows of 50 epochs
    assert "Adaptation scenarios" in (out / "confirm" / "summary.md").read_text()
