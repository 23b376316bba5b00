"""Errors for people (issue 5, part 1): every mistake a user can make, in every command, is
one line ``error: ...`` on stderr naming the problem (and where, and what is allowed), exit
code 2, no traceback (unless --debug).  Plus: a failed write leaves the previous file intact."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import controllers, files
from anticipate.cli import main
from anticipate.protocol import experiments, runs

QUICK = ["--preset", "quick", "--quiet"]
#: the registered architectures as the messages list them
ARCHS = ", ".join(controllers.ARCHITECTURES)
ARCHS_QUOTED = ", ".join(repr(a) for a in controllers.ARCHITECTURES)


def error_line(capsys, argv: list[str]) -> str:
    """Run ``anticipate argv``; assert exit code 2 and exactly one stderr line ``error: ...``;
    return that line."""
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def expect(capsys, argv: list[str], *parts: str) -> str:
    line = error_line(capsys, argv)
    for p in parts:
        assert p in line, (p, line)
    return line


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A finished quick AAA evolve run (champion.npz, checkpoint.npz).  Not the shared
    champion of tests/conftest.py: the tests here name its settings (3 generations, seed 4,
    the quick preset's epochs) in the commands they expect to be refused or accepted."""
    d = tmp_path_factory.mktemp("run") / "aaa"
    cfg = config_mod.load_config("quick", overrides=["evolution.generations=3", "run.seed=4"])
    experiments.evolve(cfg, d, progress=False)
    return d


@pytest.fixture()
def private_champion(run_dir, tmp_path) -> Path:
    """A private copy of the champion (tests may damage it)."""
    p = tmp_path / "champion.npz"
    shutil.copy(run_dir / "champion.npz", p)
    return p


# ------------------------------------------------------------------------------ configuration

def test_malformed_toml_names_file_and_line(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text("[evolution]\nmu = 4\nlam = = 5\n")
    expect(capsys, ["config", "show", "--config", str(f)], "malformed TOML", str(f), "line 3")
    expect(capsys, ["evolve", "--config", str(f), "--out", str(tmp_path / "o")], "line 3")
    assert not (tmp_path / "o").exists()


def test_unknown_key_names_the_closest_valid_one(tmp_path, capsys):
    f = tmp_path / "k.toml"
    f.write_text("[evolution]\nmutaton_rate = 0.2\n")
    expect(capsys, ["config", "show", "--config", str(f)], "unknown key 'evolution.mutaton_rate'",
           str(f), "did you mean 'evolution.mutation_rate'")
    expect(capsys, ["evolve", "--out", str(tmp_path / "o"), "--set", "evolution.generatons=3"],
           "unknown key 'evolution.generatons'", "did you mean 'evolution.generations'")
    expect(capsys, ["reproduce", "--out", str(tmp_path / "r"), "--set", "world.epoch_step=3"],
           "unknown key 'world.epoch_step'", "did you mean 'world.epoch_steps'")


def test_missing_config_file(tmp_path, capsys):
    expect(capsys, ["config", "show", "--config", str(tmp_path / "none.toml")],
           "cannot read config file", "none.toml", "No such file")


@pytest.mark.parametrize("setting, parts", [
    ("evolution.mu='three'", ("invalid type for 'evolution.mu'",
                              "allowed: an integer in [1, 100000]")),
    ("controller.learning=1", ("invalid type for 'controller.learning'", "allowed: a boolean")),
    ("evolution.epochs=-5", ("invalid value for 'evolution.epochs': -5",
                             "allowed: an integer in [1, 100000]")),
    ("evolution.mutation_rate=1.5", ("'evolution.mutation_rate': 1.5",
                                     "allowed: a finite number in [0, 1]")),
    ("controller.aaa_learning_rate=nan", ("'controller.aaa_learning_rate': nan",
                                          "a finite number >= 0")),
    ("controller.autoteaching_learning_rate=inf", ("'controller.autoteaching_learning_rate': inf",
                                                   "a finite number >= 0")),
    ("controller.arch=lstm", ("'controller.arch': 'lstm'", f"one of {ARCHS_QUOTED}")),
    ("sensors.model=table", ("sensors.table_file", "a non-empty path")),
])
def test_wrong_type_and_out_of_range_values(setting, parts, capsys, tmp_path):
    """The same message from `config show`, `evolve` and `reproduce`, naming the --set item."""
    for argv in (["config", "show"], ["evolve", "--out", str(tmp_path / "o"), "--quiet"],
                 ["reproduce", "--scale", "quick", "--out", str(tmp_path / "r"), "--quiet"]):
        expect(capsys, [*argv, "--set", setting], *parts, "--set")
    assert not (tmp_path / "o").exists() and not (tmp_path / "r").exists()


def test_mu_above_lambda_with_comma_selection(capsys):
    expect(capsys, ["config", "show", "--preset", "nolfi1997", "--set", "evolution.mu=150"],
           "'evolution.lam': 100", "--set evolution.mu=150",
           "lam >= mu (150) with selection = 'comma'")
    expect(capsys, ["config", "show", "--set", "evolution.selection=comma",
                    "--set", "evolution.mu=101"], "lam >= mu (101)")


def test_wrong_type_in_a_file(tmp_path, capsys):
    f = tmp_path / "t.toml"
    f.write_text('[evolution]\nmu = "three"\n')
    expect(capsys, ["config", "show", "--config", str(f)], "invalid type for 'evolution.mu'",
           str(f), "allowed: an integer in [1, 100000]")


def test_malformed_override(capsys):
    expect(capsys, ["config", "show", "--set", "evolution.mu"], "malformed override 'evolution.mu'",
           "section.key=value")


# ------------------------------------------------------------------- architecture, preset, ...

def test_unknown_architecture_in_every_command(run_dir, tmp_path, capsys):
    allowed = ARCHS
    expect(capsys, ["evolve", "--arch", "aaaa", "--out", str(tmp_path / "o")],
           "unknown architecture 'aaaa' in --arch", "did you mean 'aaa'", allowed)
    expect(capsys, ["bench", "--arch", "lstm"], "unknown architecture 'lstm'", allowed)
    expect(capsys, ["reproduce", "--archs", "aaa,lstm", "--out", str(tmp_path / "r")],
           "unknown architecture 'lstm' in --archs", allowed)
    expect(capsys, ["reproduce", "--archs", ",", "--out", str(tmp_path / "r")],
           "names no architecture")
    expect(capsys, ["longrun", str(run_dir), "--arch", "lstm", "--out", str(tmp_path / "l")],
           "unknown architecture 'lstm'", allowed)


def test_unknown_preset_and_scale(tmp_path, capsys):
    expect(capsys, ["config", "show", "--preset", "quik"], "unknown preset 'quik'",
           "did you mean 'quick'")
    expect(capsys, ["evolve", "--preset", "nope", "--out", str(tmp_path / "o")],
           "unknown preset 'nope'", "'paper', 'nolfi1997', 'quick'")
    expect(capsys, ["reproduce", "--scale", "huge", "--out", str(tmp_path / "r")],
           "unknown scale 'huge' in --scale", "allowed: paper, quick")
    assert not (tmp_path / "o").exists() and not (tmp_path / "r").exists()


@pytest.mark.parametrize("flag, value, parts", [
    ("--schedule", "purple:10", ("--schedule", "purple", "COLOUR in dark|white")),
    ("--schedule", "alternate:0", ("--schedule", "positive integer")),
    ("--schedule", "alternate:10,white:5", ("--schedule", "alternate")),
    ("--schedule", "white:5", ("--schedule", "covers 5 epochs, asked for 20")),
])
def test_bad_schedule_in_longrun(flag, value, parts, run_dir, tmp_path, capsys):
    expect(capsys, ["longrun", str(run_dir), "--epochs", "20", flag, value,
                    "--out", str(tmp_path / "l")], *parts)
    assert not (tmp_path / "l").exists()


def test_bad_adaptation_schedule_in_trajectories(run_dir, tmp_path, capsys):
    expect(capsys, ["trajectories", str(run_dir), "--adapt", "grey:100",
                    "--out", str(tmp_path / "t")], "--adapt", "grey")
    expect(capsys, ["trajectories", str(run_dir), "--adapt", "alternate:10",
                    "--out", str(tmp_path / "t")],
           "--adapt 'alternate:10' must be a fixed number of epochs")


@pytest.mark.parametrize("argv, parts", [
    (["longrun", "{champ}", "--epochs", "-5"], ("--epochs: -5", "an integer in [1, 10000000]")),
    (["longrun", "{champ}", "--epochs", "0"], ("--epochs: 0",)),
    (["longrun", "{champ}", "--seed", "-1"], ("--seed: -1", "an integer >= 0")),
    (["trajectories", "{champ}", "--starts", "0"], ("--starts: 0", "an integer in [1, 200]")),
    (["reproduce", "--runs", "0"], ("--runs: 0", "an integer in [1, 10000]")),
    (["evolve", "--seed", "-1"], ("'run.seed': -1 in --seed -1", "an integer >= 0")),
    (["evolve", "--threads", "-2"], ("'run.threads': -2 in --threads -2", "an integer >= 0")),
    (["bench", "--robots", "0"], ("--robots: 0", "an integer >= 1")),
    (["bench", "--steps", "-1"], ("--steps: -1", "an integer in [1, ")),
    (["bench", "--repeats", "0"], ("--repeats: 0",)),
])
def test_out_of_range_command_line_numbers(argv, parts, run_dir, tmp_path, capsys):
    argv = [a.replace("{champ}", str(run_dir)) for a in argv]
    if argv[0] != "bench":
        argv += ["--out", str(tmp_path / "o")]
    expect(capsys, argv, "invalid value for", *parts)
    assert not (tmp_path / "o").exists()


def test_usage_mistakes_are_one_line(capsys, tmp_path):
    """argparse's own errors (a word for a number, an unknown flag or command) are one line."""
    expect(capsys, ["longrun", "x", "--epochs", "many", "--out", str(tmp_path)], "--epochs",
           "invalid int value: 'many'")
    expect(capsys, ["evolv"], "invalid choice: 'evolv'")
    expect(capsys, ["evolve", "--generations", "3"], "unrecognized arguments: --generations")
    expect(capsys, ["longrun", "x"], "--out")


def test_resume_cannot_change_the_run(run_dir, capsys):
    expect(capsys, ["evolve", "--resume", str(run_dir), "--seed", "3"], "--resume DIR continues",
           "--seed cannot change it")
    expect(capsys, ["evolve", "--resume", str(run_dir), "--set", "evolution.generations=9"],
           "--set")
    expect(capsys, ["evolve"], "evolve needs --out DIR")


# ------------------------------------------------------------------- checkpoints and champions

def _copy_run(run_dir: Path, tmp_path: Path) -> Path:
    d = tmp_path / "copy"
    shutil.copytree(run_dir, d)
    return d


def test_missing_checkpoint_or_run(run_dir, tmp_path, capsys):
    expect(capsys, ["evolve", "--resume", str(tmp_path / "none")],
           "holds no run to resume (no config.toml)")


def test_truncated_checkpoint(run_dir, tmp_path, capsys):
    d = _copy_run(run_dir, tmp_path)
    data = (d / "checkpoint.npz").read_bytes()
    (d / "checkpoint.npz").write_bytes(data[: len(data) // 2])
    expect(capsys, ["evolve", "--resume", str(d), "--quiet"], "checkpoint", "checkpoint.npz",
           "truncated or corrupted", "delete it and resume again to start this run over")


def test_corrupted_checkpoint(run_dir, tmp_path, capsys):
    d = _copy_run(run_dir, tmp_path)
    data = bytearray((d / "checkpoint.npz").read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte inside a stored array: the CRC catches it
    (d / "checkpoint.npz").write_bytes(bytes(data))
    expect(capsys, ["evolve", "--resume", str(d), "--quiet"], "checkpoint.npz", "corrupted", "CRC")


def test_checkpoint_of_another_run(run_dir, tmp_path, capsys):
    d = _copy_run(run_dir, tmp_path)
    other = tmp_path / "other"
    cfg = config_mod.load_config("quick", overrides=["evolution.generations=3", "run.seed=5"])
    experiments.evolve(cfg, other, progress=False, stop_after=1)
    shutil.copy(other / "checkpoint.npz", d / "checkpoint.npz")
    expect(capsys, ["evolve", "--resume", str(d), "--quiet"], "belongs to another config",
           "delete it and resume again")
    (d / "checkpoint.npz").unlink()  # as the message says: the run starts over
    assert main(["evolve", "--resume", str(d), "--quiet"]) == 0
    assert (d / "champion.npz").read_bytes() == (run_dir / "champion.npz").read_bytes()


def test_missing_truncated_corrupted_champion(private_champion, tmp_path, capsys):
    champion = private_champion
    out = ["--out", str(tmp_path / "l")]
    expect(capsys, ["longrun", str(tmp_path / "none.npz"), *out], "champion", "none.npz",
           "does not exist")
    (tmp_path / "empty").mkdir()
    expect(capsys, ["trajectories", str(tmp_path / "empty"), "--out", str(tmp_path / "t")],
           "empty/champion.npz", "does not exist")
    data = champion.read_bytes()
    champion.write_bytes(data[:200])
    expect(capsys, ["longrun", str(champion), *out], "truncated or corrupted")
    bad = bytearray(data)
    bad[len(bad) // 3] ^= 0xFF
    champion.write_bytes(bytes(bad))
    expect(capsys, ["trajectories", str(champion), "--out", str(tmp_path / "t")], "corrupted")
    champion.write_text("not a champion\n")
    expect(capsys, ["longrun", str(champion), *out], "not an .npz archive")
    np.savez(champion, genome=np.zeros(101))
    expect(capsys, ["longrun", str(champion), *out], "lacks", "not a file anticipate wrote")
    assert not (tmp_path / "l").exists() and not (tmp_path / "t").exists()


def test_champion_of_another_architecture(run_dir, tmp_path, capsys):
    expect(capsys, ["longrun", str(run_dir), "--arch", "autoteaching",
                    "--out", str(tmp_path / "l")], "is an 'aaa' controller, not 'autoteaching'")
    expect(capsys, ["trajectories", str(run_dir), "--arch", "reactive",
                    "--out", str(tmp_path / "t")], "not 'reactive'")


def test_altered_champion(private_champion, tmp_path, capsys):
    champion = private_champion
    d = files.load_npz(champion, runs.CHAMPION_KEYS, "champion")
    d["config"] = np.array(str(d["config"]).replace("generations = 3", "generations = 4"))
    files.save_npz(champion, d)
    expect(capsys, ["longrun", str(champion), "--out", str(tmp_path / "l")],
           "its config does not match its config hash")
    d["genome"] = np.zeros(20)
    files.save_npz(champion, d)
    expect(capsys, ["longrun", str(champion), "--out", str(tmp_path / "l")],
           "genome has shape (20,)")


def test_reproduce_refuses_a_champion_of_another_config(run_dir, tmp_path, capsys):
    """A champion already in a reproduction's evolve/ARCH/seedNN must be the one this
    reproduction evolves there (architecture and config): checked before any work."""
    out = tmp_path / "q"
    argv = ["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa", "--out", str(out),
            "--set", "evolution.generations=3", "--quiet"]
    (out / "evolve" / "aaa").mkdir(parents=True)
    shutil.copytree(run_dir, out / "evolve" / "aaa" / "seed01")  # evolved with run.seed=4, not 1
    expect(capsys, argv, "seed01/champion.npz was evolved with another config",
           "differ in run.seed")
    assert not (out / "reproduce.json").exists()
    shutil.rmtree(out / "evolve" / "aaa" / "seed01")
    shutil.copytree(run_dir, out / "evolve" / "autoteaching" / "seed01")
    argv[argv.index("aaa")] = "autoteaching"
    expect(capsys, argv, "is an 'aaa' controller, not 'autoteaching'")


# ------------------------------------------------------------------------------- sample files

GOOD_HEADER = "8 2 2 5 10\n"


def _sample(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "k.sample"
    f.write_text(text)
    return f


def _table_argv(tmp_path: Path, f: Path) -> list[str]:
    return ["evolve", "--out", str(tmp_path / "o"), *QUICK, "--set", "sensors.model=table",
            "--set", f"sensors.table_file={f}"]


@pytest.mark.parametrize("text, line, parts", [
    ("garbage\n", 1, ("expected a header of 5 integers", "'garbage'")),
    ("8 2 2 5\n", 1, ("expected a header of 5 integers",)),
    ("5 2 2 5 10\n", 1, ("expected 8 sensors in the header, got 5",)),
    (GOOD_HEADER + "TURN 0\n" + "0.5 " * 8 + "\n" + "0.5 " * 7 + "\n", 4,
     ("expected 8 values, got 7",)),
    (GOOD_HEADER + "TURN 0\n" + "0.5 " * 8 + "\n" + "0.5 " * 7 + "1.5\n", 4,
     ("expected a value in [0, 1]",)),
    (GOOD_HEADER + "TURN 0\n" + "0.5 " * 8 + "\n" + "0.5 " * 7 + "x\n", 4, ("expected a number",)),
    (GOOD_HEADER + "TURN 0\n" + ("0.5 " * 8 + "\n") * 2 + "TURN 7\n", 5, ("expected 'TURN 1'",)),
    (GOOD_HEADER + "TURN 0\n" + ("0.5 " * 8 + "\n") * 2, 5, ("file ends early",)),
])
def test_malformed_sample_file_names_its_line(text, line, parts, tmp_path, capsys):
    f = _sample(tmp_path, text)
    expect(capsys, _table_argv(tmp_path, f), "malformed sensors.table_file",
           f"{f}: line {line}:", *parts)
    assert not (tmp_path / "o").exists(), "the run directory is made only after the table loads"


def test_unreadable_sample_file(tmp_path, capsys):
    expect(capsys, _table_argv(tmp_path, tmp_path / "none.sample"), "sensors.table_file",
           "none.sample", "cannot read the file", "No such file", "allowed:")
    expect(capsys, ["reproduce", "--scale", "quick", "--out", str(tmp_path / "r"),
                    "--set", "sensors.model=table",
                    "--set", f"sensors.table_file={tmp_path}/none.sample"],
           "cannot read the file")
    assert not (tmp_path / "o").exists() and not (tmp_path / "r").exists()


# --------------------------------------------------------------------------- output directories

def test_output_directory_holding_a_different_run(run_dir, tmp_path, capsys):
    d = _copy_run(run_dir, tmp_path)
    evolve = ["evolve", "--arch", "aaa", "--out", str(d), *QUICK,
              "--set", "evolution.generations=3"]
    expect(capsys, [*evolve, "--seed", "5"], "holds a different run", "differs in run.seed",
           "--force")
    expect(capsys, [*evolve, "--seed", "4"], "already holds this run", "pass --resume")
    # another command's output, or anything else, is refused unless --force
    expect(capsys, ["longrun", str(run_dir), "--epochs", "10", "--out", str(d)],
           "is not empty and holds no long life", "--force")
    expect(capsys, ["trajectories", str(run_dir), "--out", str(d)], "holds no trajectories")
    expect(capsys, ["reproduce", "--scale", "quick", "--out", str(d)], "holds no reproduction",
           "--force")
    other = tmp_path / "files"
    other.mkdir()
    (other / "notes.txt").write_text("mine\n")
    expect(capsys, ["evolve", "--out", str(other), *QUICK],
           "is not empty and holds no anticipate run")
    assert (other / "notes.txt").read_text() == "mine\n"


def test_output_directory_holding_another_long_life_or_trajectories(run_dir, tmp_path, capsys):
    out = tmp_path / "l"
    assert main(["longrun", str(run_dir), "--epochs", "10", "--out", str(out), "--quiet"]) == 0
    expect(capsys, ["longrun", str(run_dir), "--epochs", "20", "--out", str(out)],
           "holds another long life")
    # the same long life again: reused
    assert main(["longrun", str(run_dir), "--epochs", "10", "--out", str(out), "--quiet"]) == 0
    t = tmp_path / "t"
    traj = ["trajectories", str(run_dir), "--adapt", "white:3", "--out", str(t)]
    assert main([*traj, "--starts", "2"]) == 0
    expect(capsys, [*traj, "--starts", "3"],
           "holds trajectories of another champion or other settings", "--force")
    assert main([*traj, "--starts", "3", "--force"]) == 0


def test_damaged_long_life_needs_force(run_dir, tmp_path, capsys):
    """A finished life.npz damaged on disk is named; --force starts the long life over."""
    out = tmp_path / "l"
    argv = ["longrun", str(run_dir), "--epochs", "10", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    good = (out / "life.npz").read_bytes()
    (out / "life.npz").write_bytes(good[:100])
    expect(capsys, argv, "long-life table", "life.npz", "truncated or corrupted",
           "pass --force to compute the long life again")
    assert main([*argv, "--force"]) == 0
    assert (out / "life.npz").read_bytes() == good


def test_output_directory_that_cannot_be_made_or_written(run_dir, tmp_path, capsys, monkeypatch):
    """Tests run as root, where permissions do not stop writes: a path under a regular file
    cannot be made, and a refused temporary file stands for a read-only disk."""
    f = tmp_path / "file"
    f.write_text("x")
    bad = str(f / "sub")
    expect(capsys, ["evolve", "--out", bad, *QUICK], "cannot create output directory",
           "Not a directory", "choose a writable --out")
    expect(capsys, ["evolve", "--out", str(f), *QUICK], "exists and is not a directory")
    expect(capsys, ["longrun", str(run_dir), "--out", bad], "cannot create --out",
           "writable directory")
    expect(capsys, ["trajectories", str(run_dir), "--out", bad], "cannot create --out")
    expect(capsys, ["reproduce", "--scale", "quick", "--out", bad], "cannot create --out")

    def refuse(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")
    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    expect(capsys, ["evolve", "--out", str(tmp_path / "ro"), *QUICK], "cannot write in",
           "Read-only file system", "choose a writable --out")
    expect(capsys, ["longrun", str(run_dir), "--out", str(tmp_path / "ro2")],
           "cannot write in --out", "Read-only file system")


def test_plot_of_nothing(tmp_path, capsys):
    expect(capsys, ["plot", str(tmp_path / "none")], "does not exist",
           "allowed: a reproduce, longrun")
    expect(capsys, ["plot", str(tmp_path)], "holds nothing to plot")


def test_other_disk_errors_are_one_line(run_dir, tmp_path, capsys, monkeypatch):
    """An OSError outside the atomic writers (here: a figure on a full disk) is one line too."""
    from anticipate.viz import plots

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device",
                      str(tmp_path / "t" / "trajectories.png"))
    monkeypatch.setattr(plots, "plot_trajectories", full)
    expect(capsys, ["trajectories", str(run_dir), "--starts", "2", "--adapt", "white:3",
                    "--out", str(tmp_path / "t")], "trajectories.png", "No space left on device",
           "free some disk space")


# ------------------------------------------------------------------------------ failing writes

@pytest.mark.parametrize("where", ["replace", "fsync"])
def test_failed_write_keeps_the_previous_version(tmp_path, monkeypatch, where):
    """A write that fails (disk full at the rename or while flushing) leaves the previous
    checkpoint.npz byte for byte, no temporary file, and an error that says so."""
    p = tmp_path / "checkpoint.npz"
    files.save_npz(p, {"x": np.arange(5)})
    before = p.read_bytes()

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(os, where, full)
    with pytest.raises(files.RunError) as e:
        files.save_npz(p, {"x": np.arange(6)})
    msg = str(e.value)
    assert "could not write" in msg and "checkpoint.npz" in msg and "No space left on device" in msg
    assert "its previous version is intact" in msg and "free some disk space" in msg
    assert p.read_bytes() == before
    assert sorted(q.name for q in tmp_path.iterdir()) == ["checkpoint.npz"]
    # a first version that cannot be written says that nothing was written
    with pytest.raises(files.RunError, match="nothing was written there"):
        files.save_npz(tmp_path / "new.npz", {"x": np.arange(6)})
    assert sorted(q.name for q in tmp_path.iterdir()) == ["checkpoint.npz"]


def test_evolve_on_a_full_disk_keeps_the_last_checkpoint_and_resumes(tmp_path, capsys, monkeypatch):
    """evolve whose checkpoint write fails at generation 3: exit 2, one line saying the
    previous checkpoint is intact; that checkpoint holds generation 2; a resume (disk freed)
    ends byte-identical to an uninterrupted run."""
    argv = ["evolve", "--arch", "autoteaching", "--seed", "2", *QUICK,
            "--set", "evolution.generations=6"]
    ref, out = tmp_path / "ref", tmp_path / "out"
    assert main([*argv, "--out", str(ref)]) == 0
    cfg = runs.stored_config(ref)
    experiments.evolve(cfg, out, progress=False, stop_after=2)
    real_replace = os.replace

    def full(src, dst, *a, **k):
        if str(dst).endswith("checkpoint.npz"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(src, dst, *a, **k)
    monkeypatch.setattr(os, "replace", full)
    line = expect(capsys, ["evolve", "--resume", str(out), "--quiet"], "could not write",
                  "checkpoint.npz", "No space left on device", "its previous version is intact")
    assert "free some disk space" in line
    monkeypatch.setattr(os, "replace", real_replace)
    ckpt = files.load_npz(out / "checkpoint.npz", ("es_generation",), "c")
    assert int(ckpt["es_generation"]) == 2
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    for f in ("generations.csv", "checkpoint.npz", "reevaluation.csv", "champion.npz"):
        assert (ref / f).read_bytes() == (out / f).read_bytes(), f


def test_written_files_get_the_usual_mode(tmp_path):
    """Atomic writes go through mkstemp (mode 0600); the result has a plain file's mode."""
    p = tmp_path / "a.txt"
    files.atomic_write_text(p, "x")
    umask = os.umask(0)
    os.umask(umask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~umask


# ---------------------------------------------------------------------------- no tracebacks

def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "anticipate.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_subprocess_errors_have_no_traceback_unless_debug(tmp_path, run_dir):
    """As a real process: exit 2, one stderr line, no traceback; --debug shows it."""
    f = tmp_path / "bad.toml"
    f.write_text("[evolution]\nmu = = 3\n")
    cases = [
        ["config", "show", "--config", str(f)],
        ["evolve", "--preset", "nope", "--out", str(tmp_path / "o")],
        ["longrun", str(tmp_path / "none.npz"), "--out", str(tmp_path / "l")],
        ["longrun", str(run_dir), "--epochs", "-5", "--out", str(tmp_path / "l")],
        ["bench", "--robots", "0"],
        ["evolve", "--seed", "x"],
    ]
    for argv in cases:
        r = _cli(*argv)
        assert r.returncode == 2, (argv, r.stderr)
        assert "Traceback" not in r.stderr, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
        assert r.stdout == ""
    r = _cli("--debug", "config", "show", "--config", str(f))
    assert r.returncode != 0 and "Traceback" in r.stderr and "ConfigError" in r.stderr
