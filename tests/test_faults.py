"""The faults at named moments (:mod:`anticipate.faults`) that the interrupt and full-disk
tests use: the spec, where and when a fault fires, once among processes, nothing read or done
while none is armed, and a study's worker killed between a job's result.json and the next."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys

import pytest

from anticipate import faults
from anticipate.cli import main
from fault_runs import study_argv
from support import byte_tree


@pytest.mark.parametrize("spec, want", [
    ("checkpoint:3:kill", faults.Fault("checkpoint", "", 3, "kill")),
    ("write@seed01/checkpoint.npz:2:enospc",
     faults.Fault("write", "seed01/checkpoint.npz", 2, "enospc")),
    ("write@long.npz:1+:EIO", faults.Fault("write", "long.npz", 1, "eio", repeats=True)),
    ("segment@life.npz:4:int", faults.Fault("segment", "life.npz", 4, "int")),
    ("job@c00/aaa/seed01:1:term", faults.Fault("job", "c00/aaa/seed01", 1, "term")),
])
def test_a_spec_names_a_point_a_place_a_count_and_an_action(spec, want):
    assert faults.parse(spec) == want


@pytest.mark.parametrize("spec, needle", [
    ("chekpoint:1:kill",
     "POINT is one of checkpoint, segment, job, result, write, not 'chekpoint'"),
    ("write@:1:kill", "WHERE after '@' is empty"),
    ("write:0:kill", "COUNT is an integer >= 1"),
    ("write:x:kill", "COUNT is an integer >= 1"),
    ("write:1", "ACTION is kill, int, term or an errno name"),
    ("write:1:ebogus", "ACTION is kill, int, term or an errno name"),
    ("checkpoint:1:enospc", "only at POINT write"),
])
def test_a_malformed_spec_says_what_is_allowed(spec, needle):
    with pytest.raises(faults.FaultSpecError, match="expected POINT") as e:
        faults.parse(spec)
    assert needle in str(e.value)


def test_a_malformed_variable_stops_the_process_in_one_line(tmp_path):
    """Rather than run a test without its fault: one line, exit 2, before any work."""
    env = {**os.environ, faults.ENV: "write:zero:kill"}
    p = subprocess.run([sys.executable, "-m", "anticipate.cli", "--help"], env=env, text=True,
                       capture_output=True)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and p.stderr.startswith(f"error: {faults.ENV}=")


def test_where_matches_whole_trailing_path_components():
    f = faults.parse("write@seed01/checkpoint.npz:1:kill")
    assert f.matches("write", "/r/evolve/aaa/seed01/checkpoint.npz")
    assert f.matches("write", "seed01/checkpoint.npz")
    assert not f.matches("write", "/r/evolve/aaa/seed011/checkpoint.npz")  # not a suffix of text
    assert not f.matches("write", "/r/evolve/aaa/seed01/xcheckpoint.npz")
    assert not f.matches("checkpoint", "/r/evolve/aaa/seed01/checkpoint.npz")
    assert faults.parse("write:1:kill").matches("write", "anything")


def test_it_fires_at_the_count_th_matching_moment_only(tmp_path):
    with faults.injected("write@a.txt:3:enospc"):
        for _ in range(2):
            faults.at("write", tmp_path / "a.txt")
            faults.at("write", tmp_path / "b.txt")  # not counted
        with pytest.raises(OSError) as e:
            faults.at("write", tmp_path / "a.txt")
        assert e.value.errno == errno.ENOSPC and e.value.filename == str(tmp_path / "a.txt")
        faults.at("write", tmp_path / "a.txt")  # once
    with faults.injected("write:2+:eio"):  # COUNT+: a disk that stays full
        faults.at("write", "x")
        for _ in range(3):
            with pytest.raises(OSError, match="Input/output error"):
                faults.at("write", "x")


def test_once_fires_in_one_process_only(tmp_path, monkeypatch):
    """ANTICIPATE_FAULT_ONCE: the first to reach its count makes the marker; while it exists
    nothing fires (a retried task, another worker), not even later counts of a COUNT+."""
    marker = tmp_path / "fired"
    monkeypatch.setenv(faults.ONCE_ENV, str(marker))
    with faults.injected("write:1+:eio"):
        with pytest.raises(OSError):
            faults.at("write", "x")
        with pytest.raises(OSError):
            faults.at("write", "x")  # this process fired: it goes on firing
    assert marker.exists()
    with faults.injected("write:1+:eio"):  # another process, as it were
        for _ in range(3):
            faults.at("write", "x")


def test_unarmed_it_reads_nothing_and_does_nothing(monkeypatch):
    """The variable is read once, at import: an unarmed hook looks at no environment (so it
    costs a function call), whatever the environment says now."""
    class Untouchable(dict):
        def __getitem__(self, k):
            raise AssertionError("the environment was read")
        get = __contains__ = __getitem__

    with faults.injected(None):
        monkeypatch.setattr(os, "environ", Untouchable())
        for point in faults.POINTS:
            faults.at(point, "/somewhere/checkpoint.npz")


@pytest.mark.parametrize("action, sig", [("int", signal.SIGINT), ("term", signal.SIGTERM)])
def test_a_signal_is_raised_at_the_moment(action, sig):
    got = []
    old = signal.signal(sig, lambda s, f: got.append(s))
    try:
        with faults.injected(f"checkpoint:2:{action}"):
            faults.at("checkpoint", "c")
            assert got == []
            faults.at("checkpoint", "c")
            assert got == [sig]
    finally:
        signal.signal(sig, old)




def test_a_worker_killed_between_two_jobs_loses_nothing(tiny_study, tmp_path, monkeypatch):
    """The study's worker is killed right after the first job's result.json, before the next
    job's (``job:1:kill``, once): a new worker finishes the other job from its files, and the
    study's files equal those of a study never killed."""
    f, ref = tiny_study
    out = tmp_path / "s"
    study = study_argv(f)
    marker = tmp_path / "killed"
    monkeypatch.setenv(faults.ENV, "job:1:kill")
    monkeypatch.setenv(faults.ONCE_ENV, str(marker))
    assert main([*study, "--out", str(out)]) == 0
    assert marker.exists(), "no worker was killed"

    assert byte_tree(out) == byte_tree(ref)
    assert not list(out.rglob(".*.tmp"))


def test_a_worker_killed_writing_a_long_life_leaves_no_temporary_file(tiny_study, tmp_path,
                                                                       monkeypatch):
    """The worker is killed inside the atomic write of a job's long-life table (its data in
    the temporary file, not yet renamed; ``write@long.npz:1:kill``, once), after the job's
    evolution is done: the new worker lives the long lives again and removes what the killed
    write left, so the study's files equal those of a study never killed."""
    f, ref = tiny_study
    out = tmp_path / "s"
    marker = tmp_path / "killed"
    monkeypatch.setenv(faults.ENV, "write@long.npz:1:kill")
    monkeypatch.setenv(faults.ONCE_ENV, str(marker))
    assert main([*study_argv(f), "--out", str(out)]) == 0
    assert marker.exists(), "no worker was killed"
    assert not list(out.rglob(".*.tmp"))

    assert byte_tree(out) == byte_tree(ref)
