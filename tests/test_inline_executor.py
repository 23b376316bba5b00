"""The inline executor: every job in the driver's process, one batch at a time, on every core.

The packaged smoke study gives the local executor's bytes; Ctrl-C stops it with the resume
command and the rerun finishes byte-identical; the flags it has no use for are refused in
one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from anticipate import faults
from anticipate.cli import main
from anticipate.studies.executors import InlineExecutor, get_executor
from support import byte_tree

SMOKE = "smoke"  # the packaged study: 2 cells x 2 architectures x 3 runs


def test_inline_gives_the_local_executors_bytes(smoke_local, tmp_path):
    out = tmp_path / "inline"
    assert main(["study", SMOKE, "--out", str(out), "--executor", "inline", "--quiet"]) == 0
    assert (out / "results.csv").read_bytes() == (smoke_local / "results.csv").read_bytes()
    assert byte_tree(out) == byte_tree(smoke_local)
    timing = (out / "timing.json").read_text()
    assert '"executor": "inline"' in timing and '"workers": 1' in timing


def test_inline_runs_the_jobs_in_this_process():
    ex = get_executor("inline")
    assert isinstance(ex, InlineExecutor) and ex.slots == 1
    assert list(ex.map(lambda _: os.getpid(), range(3))) == [os.getpid()] * 3


@pytest.mark.parametrize("flags, word", [(["--workers", "2"], "--workers"),
                                         (["--address", "auto"], "--address")])
def test_flags_inline_has_no_use_for_are_refused_in_one_line(tmp_path, capsys, flags, word):
    rc = main(["study", SMOKE, "--out", str(tmp_path / "x"), "--executor", "inline", *flags])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("error:") and word in err[0], err
    assert not (tmp_path / "x" / "results.csv").exists()


def test_ctrl_c_stops_an_inline_study_and_the_rerun_is_byte_identical(smoke_local, tmp_path):
    """Ctrl-C (the fault hook's SIGINT when the driver has taken in its 4th job, that is, while
    the 2nd batch's jobs run here): exit 130, how many jobs are kept and the command that
    resumes; that command finishes the study with the uninterrupted bytes."""
    out = tmp_path / "out"
    argv = ["study", SMOKE, "--out", str(out), "--executor", "inline", "--quiet"]
    done = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], capture_output=True,
                          text=True, timeout=300, env={**os.environ, faults.ENV: "result:4:int"},
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr
    assert "jobs finished" in done.stderr and "resume with: anticipate study" in done.stderr
    assert not (out / "results.csv").exists()
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(smoke_local)


def test_ctrl_c_in_the_middle_of_an_evolution_then_rerun_is_byte_identical(smoke_local,
                                                                           tmp_path):
    """Ctrl-C at the 9th checkpoint of the first batch's three evolutions (on whichever of
    their threads writes it): every run keeps what it did, and the rerun ends with the
    uninterrupted bytes."""
    out = tmp_path / "out"
    argv = ["study", SMOKE, "--out", str(out), "--executor", "inline", "--quiet",
            "--checkpoint-seconds", "0"]
    done = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], capture_output=True,
                          text=True, timeout=300,
                          env={**os.environ, faults.ENV: "checkpoint:9:int"},
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert done.returncode == 130, done.stderr
    assert "0 of 12 jobs finished" in done.stderr, done.stderr
    assert list(out.rglob("checkpoint.npz")), "no run had checkpointed"
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(smoke_local)
