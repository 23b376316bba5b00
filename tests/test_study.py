"""Long lives, trajectories, `reproduce --scale quick` end to end, `plot` from stored tables.

``champion`` and ``champion_of`` are the shared, read-only champions of tests/conftest.py."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest

from anticipate import controllers, files, kernel
from anticipate.cli import main
from anticipate.protocol import longlife, runs
from anticipate.sim.schedule import DARK, WHITE

LEARNERS = [a for a, c in controllers.REGISTRY.items() if c.learns]


def test_long_life_follows_its_schedule_epoch_by_epoch(champion, tmp_path):
    """`longrun --schedule white:30,alternate:20` writes one row per epoch whose colour is
    white for epochs 0-29, then dark 30-49, white 50-69, dark 70-89, ..."""
    assert main(["longrun", str(champion), "--epochs", "110", "--schedule", "white:30,alternate:20",
                 "--out", str(tmp_path / "l"), "--quiet"]) == 0
    t = files.read_csv(tmp_path / "l" / "life.csv")
    expected = ["white"] * 30 + (["dark"] * 20 + ["white"] * 20) * 2
    assert list(t["colour"]) == expected
    assert list(t["epoch"]) == list(range(110))
    assert set(t["outcome"]) <= {"target", "crash", "timeout"}
    s = json.loads((tmp_path / "l" / "summary.json").read_text())
    assert s["crashes"] == int(np.sum(t["outcome"] == "crash"))
    assert s["crashes_dark"] + s["crashes_white"] == s["crashes"]
    hit = t["outcome"] == "target"
    assert np.all(t["fitness"][hit] == 200 - t["step"][hit]) and np.all(t["fitness"][~hit] == 0)


@pytest.mark.parametrize("arch", controllers.ARCHITECTURES)
def test_interrupted_long_life_resumes_to_the_same_bits(champion_of, arch, tmp_path):
    """A long life stopped after its first segments and resumed equals one run straight."""
    c = runs.load_champion(champion_of(arch))
    whole = longlife.long_lives([c], 60, "alternate:10", tmp_path / "a.npz", segment=60,
                             progress=False)
    part = longlife.long_lives([c], 60, "alternate:10", tmp_path / "b.npz", segment=25,
                            progress=False)
    for k in ("outcome", "step", "error", "weight_norm", "final_weights"):
        assert np.array_equal(whole[k], part[k]), k


def test_a_long_life_killed_after_its_last_segment_finishes_on_rerun(champion, tmp_path):
    """A kill between the last segment's partial file and the final table leaves a partial
    file that holds the whole life: the rerun writes the table from it (no zero-epoch kernel
    call), equal to a life run straight."""
    c = runs.load_champion(champion)
    whole = longlife.long_lives([c], 30, "alternate:10", tmp_path / "a.npz", progress=False)
    longlife.long_lives([c], 30, "alternate:10", tmp_path / "b.npz", progress=False)
    b, partial = tmp_path / "b.npz", tmp_path / "b.npz.partial.npz"
    d = files.load_npz(b, ("outcome",), "t")
    files.save_npz(partial, {**{k: d[k] for k in ("outcome", "step", "fitness", "error",
                                                 "weight_norm")},
                            "weights": d["final_weights"], "done": np.array(30),
                            "schedule": np.array("alternate:10"),
                            "ident": np.array(longlife._LongLifeState(longlife.LongLife(
                                [c], 30, "alternate:10", tmp_path / "c.npz")).ident)})
    b.unlink()
    again = longlife.long_lives([c], 30, "alternate:10", b, progress=False)
    assert not partial.exists()
    for k in ("outcome", "step", "error", "weight_norm", "final_weights"):
        assert np.array_equal(whole[k], again[k]), k


def test_an_extended_life_is_the_long_life_continued(champion, tmp_path, monkeypatch):
    """An extended life goes on from the end of the long life, with its weights, its own keys
    and the same schedule (paper §4.2: "the 8 crash-free best individuals ... up to 50000
    epochs"): its first epochs are the long life bit for bit, and the whole is one life of
    that length lived in one go; also for a subset of the lives (life 2 of 3 keeps life 2's
    keys, not the first position's), and it resumes after a kill mid-way."""
    champ = runs.load_champion(champion)
    three = [champ] * 3  # one genome, three lives: their keys alone tell them apart
    sched = "alternate:10"
    long = longlife.long_lives(three, 30, sched, tmp_path / "long.npz", progress=False)
    ext = longlife.long_lives([champ], 75, sched, tmp_path / "ext.npz", progress=False,
                              segment=20, lived=longlife.continued(long, [2]))
    whole = longlife.long_lives(three, 75, sched, tmp_path / "whole.npz", progress=False)
    fields = ("outcome", "step", "fitness", "error", "weight_norm")
    for k in fields:
        assert np.array_equal(ext[k][0, :30], long[k][2]), k
        assert np.array_equal(ext[k][0], whole[k][2]), k
        assert not np.array_equal(ext[k][0], whole[k][0]) or k == "outcome", k
    assert np.array_equal(ext["final_weights"][0], whole["final_weights"][2])
    assert np.array_equal(ext["colour"], whole["colour"])
    # the same continuation interrupted after its first segment resumes from its partial file
    real, calls = kernel.run_lives, []

    def stop_second(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    again = tmp_path / "again.npz"
    monkeypatch.setattr(kernel, "run_lives", stop_second)
    with pytest.raises(KeyboardInterrupt):
        longlife.long_lives([champ], 75, sched, again, progress=False, segment=20,
                            lived=longlife.continued(long, [2]))
    monkeypatch.setattr(kernel, "run_lives", real)
    assert again.with_name(again.name + ".partial.npz").exists() and not again.exists()
    resumed = longlife.long_lives([champ], 75, sched, again, progress=False, segment=20,
                                  lived=longlife.continued(long, [2]))
    for k in (*fields, "final_weights"):
        assert np.array_equal(resumed[k], ext[k]), k
    # a table of lives started afresh is not taken for the continued one
    with pytest.raises(files.RunError, match="holds other lives"):
        longlife.long_lives([champ], 75, sched, tmp_path / "whole.npz", progress=False,
                            lived=longlife.continued(long, [2]))


@pytest.mark.parametrize("arch", LEARNERS)
def test_frozen_control_keeps_the_genome(champion_of, arch, tmp_path):
    """With learning frozen the weights stay the genome's for the whole life (the genome as
    the float32 kernel holds it)."""
    c = runs.load_champion(champion_of(arch))
    t = longlife.long_lives([c], 30, "alternate:10", tmp_path / "f.npz", learning=False,
                         progress=False)
    assert np.array_equal(t["final_weights"][0], c.genome.astype(np.float32).astype(np.float64))


def test_trajectories_share_their_start_points(champion, tmp_path):
    """Fig. 6: initial and adapted trajectories, dark and white, start from the same points."""
    assert main(["trajectories", str(champion), "--starts", "3", "--adapt", "white:20",
                 "--out", str(tmp_path / "t")]) == 0
    t = files.load_npz(tmp_path / "t" / "trajectories.npz", ("traces_initial_dark",),
                       "trajectories")
    ix = kernel.TRACE_FIELDS.index("x")
    first = [t[f"traces_{w}_{c}"][:, 0, ix]
             for w in ("initial", "adapted") for c in ("dark", "white")]
    # the first recorded pose is one step from the common start: within one step's travel
    for f in first[1:]:
        assert np.all(np.abs(f - first[0]) <= 2 * 0.008 + 1e-12)
    assert (tmp_path / "t" / "trajectories.png").stat().st_size > 0


def test_bad_schedule_and_champion_are_one_line_errors(champion, tmp_path, capsys):
    """A bad schedule string or a corrupted champion file: exit 2 and a message naming it."""
    assert main(["longrun", str(champion), "--schedule", "purple:10",
                 "--out", str(tmp_path / "x")]) == 2
    assert "purple" in capsys.readouterr().err
    bad = tmp_path / "champion.npz"
    bad.write_bytes(champion.read_bytes()[:200])
    assert main(["longrun", str(bad), "--out", str(tmp_path / "y")]) == 2
    assert "truncated or corrupted" in capsys.readouterr().err


def test_reproduce_quick_end_to_end_then_plot_from_tables_alone(tmp_path, capsys):
    """`reproduce --scale quick` writes every table, figure and the summary; `plot` redraws
    all figures from the stored tables alone (the evolution runs' champions removed).  Its
    progress lines count their steps and seconds from the protocol's start, never back."""
    out = tmp_path / "q"
    assert main(["reproduce", "--scale", "quick", "--out", str(out), "--runs", "2",
                 "--archs", "autoteaching,aaa"]) == 0
    said = re.findall(r"^\[(\d+)/(\d+) \|\s+([\d.]+) s\]", capsys.readouterr().err, re.M)
    assert len(said) > 10 and len({total for _, total, _ in said}) == 1
    steps, seconds = [int(s) for s, _, _ in said], [float(x) for _, _, x in said]
    assert steps == sorted(steps) and seconds == sorted(seconds), said
    for f in ("summary.md", "summary.csv", "reproduce.json", "longlife/aaa.npz",
              "longlife/autoteaching.npz", "frozen/aaa.npz", "trajectories/aaa.npz",
              "scenarios/aaa__white_then_dark.npz",
              "scenarios/autoteaching__dark_then_alternate.npz",
              "figures/online_fitness.png", "figures/crash_rate_aaa.png",
              "figures/trajectories_aaa.png", "figures/lifetime_aaa_most_crashes.svg"):
        assert (out / f).exists(), f
    md = (out / "summary.md").read_text()
    assert "Mann-Whitney" in md and "≈400" in md
    # timing.json: seconds and the kernel's robot-steps per phase, adding up to the total
    timing = json.loads((out / "timing.json").read_text())
    assert set(timing["phases"]) == {"evolve", "long_lives", "extended", "scenarios",
                                     "trajectories", "figures"}
    ph = timing["phases"]
    assert ph["evolve"]["robot_steps"] > 0 and ph["long_lives"]["robot_steps"] > 0
    assert ph["figures"]["robot_steps"] == 0
    assert timing["total"]["robot_steps"] == sum(p["robot_steps"] for p in ph.values())
    # the extended lives run on a thread of their own, beside the other phases
    assert timing["total"]["seconds"] >= sum(p["seconds"] for k, p in ph.items()
                                             if k != "extended") - 0.01
    assert (ph["extended"]["robot_steps"] > 0) == any((out / "extended").glob("*.npz"))
    by_arch = timing["archs"]
    assert set(by_arch) == {"aaa", "autoteaching"}
    for k in ("evolve", "long_lives", "scenarios", "extended"):
        assert sum(by_arch[a].get(k, {"robot_steps": 0})["robot_steps"]
                   for a in by_arch) == ph[k]["robot_steps"], k
    per_gen = files.read_csv(out / "evolve" / "aaa" / "seed01" / "timing.csv")
    assert list(per_gen) == ["generation", "seconds", "robot_steps"]
    gens = files.read_csv(out / "evolve" / "aaa" / "seed01" / "generations.csv")
    assert len(per_gen["robot_steps"]) == len(gens["generation"])
    assert (per_gen["robot_steps"] > 0).all()
    t = files.load_npz(out / "longlife" / "aaa.npz", ("outcome", "colour"), "table")
    assert list(t["colour"][:20]) == [DARK] * 10 + [WHITE] * 10
    # rerunning skips what is finished
    before = (out / "longlife" / "aaa.npz").stat().st_mtime_ns
    assert main(["reproduce", "--scale", "quick", "--out", str(out), "--runs", "2",
                 "--archs", "autoteaching,aaa", "--quiet"]) == 0
    assert (out / "longlife" / "aaa.npz").stat().st_mtime_ns == before
    # the figures drawn by worker processes are the bytes drawn here
    pooled = {f: f.read_bytes() for f in (out / "figures").iterdir()}
    from anticipate.protocol import reproduce
    drawn = reproduce.draw_figures(out, workers=1)
    assert sorted(p for paths, _ in drawn for p in paths) == sorted(pooled)
    assert all(f.read_bytes() == b for f, b in pooled.items())
    # plot from the tables alone
    shutil.rmtree(out / "figures")
    (out / "summary.md").unlink()
    assert main(["plot", str(out)]) == 0
    assert (out / "figures" / "online_fitness.png").exists() and (out / "summary.md").exists()
