"""A full disk, for every command that writes: evolve, longrun, reproduce, study, monitor,
animate, calibrate.

A write that fails (ENOSPC, EFBIG, EIO), also in the middle of a checkpoint or another atomic
write, gives one line naming the file and the errno, and exit 2; the last checkpoint (or
partial long life) stays intact and no partial file is left under a final name; once space is
freed, the same command resumes and ends byte-identical to a run that never failed.

The failures are injected at the write (:mod:`anticipate.faults`: ``write@FILE:K:ERRNO``):
in-process for the command's own writes, through the environment for a study's workers.  Two
tests fill a file-size limit for real (``RLIMIT_FSIZE``: the kernel answers EFBIG), where the
platform has one.  Budgets are tiny: the whole file runs in well under a minute and a half on
a quiet machine."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest

from anticipate import faults, files
from anticipate.cli import main
from fault_runs import longrun_argv, study_argv
from support import byte_tree, tiny_calibration

GENERATIONS = 12


def same_files(out: Path, ref: Path) -> bool:
    """Whether ``out`` holds the files of ``ref``, byte for byte, where a file naming its own
    directory (monitor's summary.json) names it."""
    a = {k: v.replace(str(out).encode(), b"DIR") for k, v in byte_tree(out).items()}
    return a == {k: v.replace(str(ref).encode(), b"DIR") for k, v in byte_tree(ref).items()}


def fails_in_one_line(capsys, argv: list[str], fault: str | None, file: str) -> str:
    """``anticipate argv`` in-process with ``fault`` armed (None: armed in the environment,
    for a study's workers): exit 2 and one line on stderr naming ``file`` and the errno."""
    capsys.readouterr()
    with faults.injected(fault):
        rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    name = (fault or os.environ[faults.ENV]).rsplit(":", 1)[1].upper()
    assert file in lines[0] and f"({name}: {os.strerror(getattr(errno, name))})" in lines[0], \
        lines[0]
    assert "Traceback" not in err
    return lines[0]


def nothing_partial(d: Path) -> None:
    """No temporary file and no partial file under a final name: every .npz is a whole
    archive, no animation is half written."""
    assert not list(d.rglob(".*.tmp")), list(d.rglob(".*.tmp"))
    assert not list(d.rglob(".*.partial.*")), list(d.rglob(".*.partial.*"))
    for p in d.rglob("*.npz"):
        with zipfile.ZipFile(p) as z:
            assert z.testzip() is None, p


# ------------------------------------------------------------------------------------- evolve

# a checkpoint every generation: the tests count them
EVOLVE = ["evolve", "--arch", "aaa", "--seed", "3", "--preset", "quick", "--quiet",
          "--set", f"evolution.generations={GENERATIONS}", "--checkpoint-seconds", "0"]


@pytest.fixture(scope="module")
def evolve_ref(tmp_path_factory) -> Path:
    ref = tmp_path_factory.mktemp("evolve") / "ref"
    assert main([*EVOLVE, "--out", str(ref)]) == 0
    return ref


@pytest.mark.parametrize("fault, kept", [
    ("write@checkpoint.npz:5:enospc", 4),  # the 5th generation's checkpoint
    # the generation's rows, after its checkpoint (the first write is the run's start)
    ("write@generations.csv:4:eio", 3),
    ("write@champion.npz:1:efbig", GENERATIONS),  # the end
], ids=["checkpoint", "generations.csv", "champion"])
def test_evolve(evolve_ref, tmp_path, capsys, fault, kept):
    """evolve on a full disk: one line, exit 2; checkpoint.npz holds the generations before
    the failed write; ``evolve --resume`` ends byte-identical."""
    out = tmp_path / "run"
    file = fault.split("@")[1].split(":")[0]
    fails_in_one_line(capsys, [*EVOLVE, "--out", str(out)], fault, str(out / file))
    nothing_partial(out)
    ckpt = files.load_npz(out / "checkpoint.npz", ("es_generation",), "checkpoint")
    assert int(ckpt["es_generation"]) == kept
    assert not (out / "champion.npz").exists()
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert byte_tree(out) == byte_tree(evolve_ref)


# ------------------------------------------------------------------------------------ longrun

# longrun_ref: conftest.py's session fixture, the long life of fault_runs.longrun_argv

@pytest.mark.parametrize("fault, segments", [
    ("write@life.npz.partial.npz:3:enospc", 2),  # the third segment's partial file
    ("write@life.npz:1:efbig", 4),  # the table, every segment lived
    ("write@life.csv:1:eio", None),  # after the table
], ids=["partial", "table", "csv"])
def testlongrun_argv(champion, longrun_ref, tmp_path, capsys, fault, segments):
    """longrun on a full disk: one line, exit 2; the partial file keeps the segments written
    before (or the table is whole); the same command again ends byte-identical."""
    out = tmp_path / "life"
    file = fault.split("@")[1].split(":")[0]
    fails_in_one_line(capsys, longrun_argv(champion, out), fault, str(out / file))
    nothing_partial(out)
    if segments is not None:
        partial = files.load_npz(out / "life.npz.partial.npz", ("done",), "partial")
        assert int(partial["done"]) == segments * 1000 and not (out / "life.npz").exists()
    assert not (out / "summary.json").exists()
    assert main(longrun_argv(champion, out)) == 0
    assert byte_tree(out) == byte_tree(longrun_ref)


# ---------------------------------------------------------------------------------- reproduce

def _reproduce(out: Path) -> list[str]:
    return ["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa", "--out", str(out),
            "--set", "evolution.generations=8", "--quiet", "--checkpoint-seconds", "0"]


def test_reproduce(tmp_path, capsys):
    """reproduce whose long-life table cannot be written: one line, exit 2, the evolved
    champion kept; the same command again skips the evolution and ends byte-identical to a
    reproduction that never failed."""
    ref, out = tmp_path / "ref", tmp_path / "q"
    assert main(_reproduce(ref)) == 0
    fails_in_one_line(capsys, _reproduce(out), "write@longlife/aaa.npz:1:enospc",
                      str(out / "longlife" / "aaa.npz"))
    nothing_partial(out)
    champion = Path("evolve", "aaa", "seed01", "champion.npz")
    assert (out / champion).read_bytes() == (ref / champion).read_bytes()
    assert not (out / "summary.md").exists()
    assert main(_reproduce(out)) == 0
    assert byte_tree(out) == byte_tree(ref)


# -------------------------------------------------------------------------------------- study



def test_study(tiny_study, tmp_path, capsys, monkeypatch):
    """A study whose jobs cannot write their long lives (in the workers), then whose
    results.csv cannot be written (in the driver): each time one line naming the file and the
    errno, exit 2, finished jobs kept; then the same command ends byte-identical to a study
    that never failed."""
    f, ref = tiny_study
    out = tmp_path / "s"
    study = study_argv(f)
    with monkeypatch.context() as m:
        m.setenv(faults.ENV, "write@long.npz:1+:enospc")  # every long life, in the workers
        line = fails_in_one_line(capsys, [*study, "--out", str(out)], None, "long.npz")
    assert "jobs failed" in line
    nothing_partial(out)
    assert not list((out / "jobs").rglob("long.npz")) and not (out / "results.csv").exists()
    # the evolutions were finished and are kept
    assert sorted(p.parent.name for p in (out / "jobs").rglob("champion.npz")) == [
        "seed01", "seed02"]
    fails_in_one_line(capsys, [*study, "--out", str(out)], "write@results.csv:1:eio",
                      str(out / "results.csv"))
    nothing_partial(out)
    assert len(list((out / "jobs").rglob("result.json"))) == 2
    assert main([*study, "--out", str(out)]) == 0
    assert byte_tree(out) == byte_tree(ref)


# ---------------------------------------------------------------------------- monitor, animate

SCHEDULE = "white:5,alternate:2"


def test_monitor(champion, tmp_path, capsys):
    """monitor whose weights.npz cannot be written: one line, exit 2; the same command again
    writes what a monitor that never failed writes."""
    def monitor(out: Path) -> list[str]:
        return ["monitor", str(champion), "--epochs", "8", "--schedule", SCHEDULE, "--seed",
                "2", "--out", str(out), "--quiet"]
    ref, out = tmp_path / "ref", tmp_path / "mon"
    assert main(monitor(ref)) == 0
    fails_in_one_line(capsys, monitor(out), "write@weights.npz:1:enospc", str(out / "weights.npz"))
    nothing_partial(out)
    assert not (out / "weights.npz").exists() and not (out / "summary.json").exists()
    assert main(monitor(out)) == 0
    assert same_files(out, ref)


def test_animate(champion, tmp_path, capsys):
    """animate whose GIF cannot be written: one line, exit 2, neither the GIF nor its partial
    file left; the same command again writes the same bytes."""
    def animate(out: Path) -> list[str]:
        return ["animate", str(champion), "--epochs", "0,1", "--adapt", "white:1", "--frames",
                "8", "--out", str(out), "--quiet"]
    ref, out = tmp_path / "ref" / "a.gif", tmp_path / "out" / "a.gif"
    assert main(animate(ref)) == 0
    fails_in_one_line(capsys, animate(out), "write@a.gif:1:enospc", str(out))
    nothing_partial(out.parent)
    assert not out.exists()
    assert main(animate(out)) == 0
    assert out.read_bytes() == ref.read_bytes()


# ---------------------------------------------------------------------------------- calibrate

CALIBRATION = tiny_calibration(archs=["aaa"], runs=1, trials=2, confirm_runs=1,
                               generations=3, name="tinycal")


def test_calibrate(tmp_path, capsys, monkeypatch):
    """A calibration whose jobs cannot write their result.json (in the workers), then whose
    figure cannot be written (in the driver): each time one line, exit 2, no
    trial lost; then the same command ends with the same trials.csv, best.toml and
    confirmation as a calibration that never failed."""
    pytest.importorskip("optuna")
    f = tmp_path / "cal.toml"
    f.write_text(CALIBRATION)
    ref, out = tmp_path / "ref", tmp_path / "c"
    cal = ["calibrate", str(f), "--workers", "1", "--quiet"]
    assert main([*cal, "--out", str(ref)]) == 0
    with monkeypatch.context() as m:
        m.setenv(faults.ENV, "write@result.json:1+:eio")
        fails_in_one_line(capsys, [*cal, "--out", str(out)], None, "result.json")
    nothing_partial(out)
    fails_in_one_line(capsys, [*cal, "--out", str(out)],
                      "write@figures/optimization_history.png:1:efbig",
                      str(out / "figures" / "optimization_history.png"))
    nothing_partial(out)
    assert not (out / "figures" / "optimization_history.png").exists()
    assert main([*cal, "--out", str(out)]) == 0
    for name in ("trials.csv", "best.toml", "confirm/results.csv"):
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name


# ------------------------------------------------------------------ a file-size limit, for real

def _limited(max_bytes: int) -> Callable[[], None]:
    def limit() -> None:
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a signal
        resource.setrlimit(resource.RLIMIT_FSIZE,
                           (max_bytes, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
    return limit


def run_limited(argv: list[str], max_bytes: int) -> str:
    """``anticipate argv`` in a subprocess that may write no file larger than ``max_bytes``:
    exit 2 and one line naming EFBIG; returns the line."""
    env = {k: v for k, v in os.environ.items() if k not in (faults.ENV, faults.ONCE_ENV)}
    p = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], env=env, text=True,
                       capture_output=True, timeout=300, preexec_fn=_limited(max_bytes))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "(EFBIG: File too large)" in lines[0] and "ulimit -f" in lines[0]
    return lines[0]


@pytest.fixture
def fsize_limit_works(tmp_path) -> None:
    """Skip where RLIMIT_FSIZE cannot be lowered or does not stop a write."""
    pytest.importorskip("resource")
    code = ("import os, resource, signal; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
            "resource.setrlimit(resource.RLIMIT_FSIZE, (1000, resource.getrlimit("
            "resource.RLIMIT_FSIZE)[1]))\n"
            "try:\n  f = open(os.sys.argv[1], 'wb'); f.write(bytes(5000)); f.close(); "
            "print('wrote')\n"
            "except OSError as e: print(e.errno)")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "probe")], text=True,
                       capture_output=True)
    if p.stdout.strip() != str(errno.EFBIG):
        pytest.skip(f"RLIMIT_FSIZE does not stop a write here ({p.stdout.strip() or p.stderr})")


def test_evolve_under_a_real_file_size_limit(fsize_limit_works, evolve_ref, tmp_path):
    """Files of at most 20,000 bytes: config.toml and checkpoint.npz fit, champion.npz
    (~39 kB) does not: one line naming it, exit 2, every generation in the checkpoint, no
    champion; resumed without the limit, byte-identical."""
    out = tmp_path / "run"
    line = run_limited([*EVOLVE, "--out", str(out)], 20_000)
    assert str(out / "champion.npz") in line and "nothing was written there" in line
    nothing_partial(out)
    ckpt = files.load_npz(out / "checkpoint.npz", ("es_generation",), "checkpoint")
    assert int(ckpt["es_generation"]) == GENERATIONS and not (out / "champion.npz").exists()
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert byte_tree(out) == byte_tree(evolve_ref)


def test_longrun_under_a_real_file_size_limit(fsize_limit_works, champion, longrun_ref, tmp_path):
    """Files of at most 60,000 bytes: the partial file of two segments (~53 kB) fits, that of
    three (~78 kB) does not: one line naming it, exit 2, the partial file of two segments
    intact (its previous version); rerun without the limit, byte-identical."""
    out = tmp_path / "life"
    line = run_limited(longrun_argv(champion, out), 60_000)
    assert str(out / "life.npz.partial.npz") in line and "its previous version is intact" in line
    nothing_partial(out)
    partial = files.load_npz(out / "life.npz.partial.npz", ("done",), "partial")
    assert int(partial["done"]) == 2000
    assert main(longrun_argv(champion, out)) == 0
    assert byte_tree(out) == byte_tree(longrun_ref)
