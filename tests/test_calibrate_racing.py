"""A calibration that races its trials over seeds: the file's racing keys and their checks,
trials.csv's rungs, runs and plausibility, a SIGKILL and rerun that give the same bytes, and
the same bytes on Ray.  The racing schedule itself is tested on a toy objective
(tests/test_racing.py)."""

from __future__ import annotations

import csv
import math
import signal
from pathlib import Path

import pytest

from anticipate.calibration import spec
from anticipate.cli import main
from anticipate.config import ConfigError
from support import killed_cli, tiny_race

pytest.importorskip("optuna")

KILL_AFTER_JOBS = 7  # mid-race: after the reference's first rungs, before the top one ends


def write(d: Path, text: str, name: str = "race.toml") -> Path:
    d.mkdir(parents=True, exist_ok=True)
    p = d / name
    p.write_text(text)
    return p


def calibrate(*argv: str) -> int:
    return main(["calibrate", *argv, "--quiet"])


def rows(out: Path) -> list[dict]:
    with open(out / "trials.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def raced(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("race")
    f = write(d, tiny_race())
    assert calibrate(str(f), "--out", str(d / "ref"), "--workers", "2") == 0
    return f, d / "ref"


def test_the_racing_keys_are_read_and_checked(tmp_path):
    cal = spec.load_calibration(write(tmp_path, tiny_race()))
    assert cal.raced and cal.racing.rungs == (1, 2, 4) and cal.racing.promote == 2
    assert cal.racing.budget == 30 and cal.racing.reference and cal.racing.archs == 2
    assert cal.top_rung_extended_epochs == 40 and cal.study.scenarios
    assert [o.name for o in cal.observed] == ["aaa.crash_free", "aaa.extended_crash_free",
                                              "autoteaching.crashes"]
    for old, new, match in (
            ("rungs = [1, 2, 4]", "rungs = [2, 4]", "does not start at runs"),
            ("rungs = [1, 2, 4]", "rungs = [1, 4, 2]", "increasing"),
            ("promote = 2", "promote = 1", "promote"),
            ("budget = 30", "budget = 0", "budget"),
            ('"aaa.crash_free" = {k = 8, n = 11}', '"aaa.crash_free" = {k = 12, n = 11}',
             "aaa.crash_free"),
            ('"aaa.crash_free" = {', '"aaa.crashfree" = {', "unknown observation"),
            ("scenarios = true\n", "", "needs the adaptation scenarios")):
        text = tiny_race()
        assert old in text
        with pytest.raises(ConfigError, match=match):
            spec.load_calibration(write(tmp_path, text.replace(old, new), "bad.toml"))


def test_the_reference_must_lie_in_the_space(tmp_path):
    text = tiny_race().replace("{low = 0.03, high = 0.3, log = true}",
                               "{low = 0.2, high = 0.3, log = true}")
    with pytest.raises(ConfigError, match="reference = true, but the default"):
        spec.load_calibration(write(tmp_path, text))


def test_trials_csv_gives_each_trials_rung_runs_and_plausibility(raced):
    f, out = raced
    cal = spec.load_calibration(f)
    table = rows(out)
    assert [int(r["trial"]) for r in table] == list(range(len(table)))
    ref = table[0]  # the defaults, raced to the top
    assert float(ref["controller.aaa_learning_rate"]) == cal.defaults()[
        "controller.aaa_learning_rate"]
    assert (ref["rung"], ref["runs"], ref["spent"]) == ("2", "4", "8")
    assert float(ref["log10_bayes_factor"]) == 0.0
    spent = 0
    for r in table:
        rung = int(r["rung"])
        assert int(r["runs"]) == cal.racing.rungs[rung]
        assert int(r["spent"]) == 2 * cal.racing.rungs[rung]
        spent += int(r["spent"])
        at = [r[f"distance_at_{n}"] for n in cal.racing.rungs]
        assert all(at[: rung + 1]) and not any(at[rung + 1:])
        assert r["distance"] == at[rung]
        assert (r["log10_plausibility"] != "") == (rung == 2)
    assert spent <= cal.racing.budget
    top = [r for r in table if r["rung"] == "2"]
    for r in top:  # the product of the observations' probabilities, in log10
        ps = [float(r[f"p_{o.name}"]) for o in cal.observed]
        total = float(r["log10_plausibility"])
        assert math.isnan(total) or math.isclose(total, sum(math.log10(p) for p in ps))
    assert "## The best trials" in (out / "summary.md").read_text()


def test_the_fig5_fall_is_read_from_the_scenarios(raced):
    """Fig. 5-left's fall, from the trial's scenarios.csv by hand: crashes in epochs
    [switch, switch + compare) minus those in the last compare epochs, mean over runs."""
    from anticipate.studies.scenarios import COMPARE, SCENARIO_SWITCH, read_scenarios

    _, out = raced
    lives = [v for v in read_scenarios(out / "trials" / "k0000-r2" / "scenarios.csv")
             if v.arch == "aaa" and v.scenario == "white_then_dark"]
    assert len(lives) == 4
    after = [v.crashes_in(SCENARIO_SWITCH, SCENARIO_SWITCH + COMPARE) for v in lives]
    last = [v.crashes_in(v.epochs - COMPARE, v.epochs) for v in lives]
    fall = sum(a - b for a, b in zip(after, last, strict=True)) / 4
    ref = rows(out)[0]
    assert float(ref["aaa.fig5_fall_mean"]) == pytest.approx(fall)
    want = fall / (sum(after) / 4) if sum(after) else math.nan
    got = float(ref["aaa.fig5_fall_fraction"])
    assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want)


def test_a_killed_race_resumes_to_the_same_trials_csv(raced, tmp_path):
    f, ref = raced
    out = tmp_path / "killed"
    argv = ["calibrate", str(f), "--out", str(out), "--workers", "2", "--quiet"]
    assert killed_cli(argv, f"result:{KILL_AFTER_JOBS}:kill") == -signal.SIGKILL
    assert not (out / "trials.csv").exists(), "it finished before the kill"
    assert main(argv) == 0
    assert (out / "trials.csv").read_bytes() == (ref / "trials.csv").read_bytes()
    assert (out / "best.toml").read_bytes() == (ref / "best.toml").read_bytes()


def test_ray_races_to_the_same_trials_csv(raced, tmp_path):
    pytest.importorskip("ray")
    import ray

    from anticipate.studies import executors

    f, ref = raced
    executors.start_local_ray(2)
    try:
        out = tmp_path / "ray"
        assert calibrate(str(f), "--out", str(out), "--executor", "ray", "--workers", "2") == 0
    finally:
        ray.shutdown()
    assert (out / "trials.csv").read_bytes() == (ref / "trials.csv").read_bytes()
