"""One driver per output directory: a command that writes ``DIR`` for long (study, calibrate,
reproduce, evolve) holds ``DIR/.lock`` (an exclusive flock naming its host, pid, start and
command line) for its whole run.

- two drivers started together on one ``--out``: one runs, the other exits 2 at once with one
  line naming the holder, and the finished results.csv is that of the study run alone;
- a driver refused touches nothing in DIR (no file written, no job started);
- a lock file left by a killed holder is taken over, with one line on stderr naming it;
- a file system without locks (ENOLCK) is refused in one line, unless
  ``ANTICIPATE_NO_LOCK=1``, which runs without the lock;
- the lock ends with the driver (its file removed), and it does not stop ``study --replot``.

The second driver is started only once the first holds the lock (its pid in the lock file),
so nothing here depends on timing but the "at once" (2 s, a Python start on a busy machine).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from anticipate import files
from anticipate.cli import main
from support import default_sigint, tiny_calibration, tiny_study

#: a tiny study (tests/test_study_files.py): a few seconds on one worker
TINY = tiny_study()

#: a tiny calibration (tests/test_calibrate.py)
TINY_CALIBRATION = tiny_calibration()

#: a process that holds the lock of argv[1] as command argv[2] until its stdin closes
HOLDER = """\
import sys
from anticipate.files import hold_lock
with hold_lock(sys.argv[1], sys.argv[2]):
    print("held", flush=True)
    sys.stdin.read()
"""

#: "at once": a refused driver's whole life, from its start to its exit, on a quiet machine;
#: on a loaded one, no longer than this many times the start of a command that does nothing
#: (`anticipate --help`), so that the check measures work done before refusing, not the load
AT_ONCE_S = 2.0
AT_ONCE_STARTS = 3.0


def _start_time() -> float:
    """How long starting the command line and exiting takes here, now."""
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "anticipate.cli", "--help"], capture_output=True,
                   timeout=120, check=True)
    return time.monotonic() - t0


def _file(d: Path, text: str, name: str) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    p = d / name
    p.write_text(text)
    return p


def _start(*argv: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "anticipate.cli", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint, env=env)


def _wait_until_it_holds(proc: subprocess.Popen, d: Path, timeout: float = 300.0) -> dict:
    """The lock record of ``d`` once it names ``proc``."""
    deadline = time.monotonic() + timeout
    while True:
        h = files.read_holder(d)
        if h is not None and h["pid"] == proc.pid:
            return h
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the first driver never took the lock"
        time.sleep(0.01)


def _refused_at_once(argv: list[str], holder_pid: int) -> str:
    """Run ``anticipate argv``; it must exit 2 at once (within AT_ONCE_S, or AT_ONCE_STARTS
    bare starts on a loaded machine) with one line naming the holder's pid; returns that
    line."""
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], capture_output=True,
                       text=True, timeout=120)
    took = time.monotonic() - t0
    err = r.stderr.strip()
    assert r.returncode == 2, (r.returncode, err)
    assert "\n" not in err, err
    assert err.startswith("error: --out ") and f"pid {holder_pid}," in err, err
    assert "is in use by another anticipate" in err and "wait for it to finish or stop it" in err
    if took >= AT_ONCE_S:  # a loaded machine: compare with a bare start measured now
        start = _start_time()
        assert took < AT_ONCE_STARTS * start, f"refused after {took:.2f} s (a start: {start:.2f} s)"
    return err


class _Holder:
    """A process that holds the lock of a directory (:data:`HOLDER`) until :meth:`release`
    (or is killed, leaving a stale lock file)."""

    def __init__(self, d: Path, command: str = "study") -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(d), command],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline() == "held\n"
        self.pid = self.proc.pid

    def release(self) -> None:
        self.proc.stdin.close()
        assert self.proc.wait(timeout=60) == 0

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=60)
        self.proc.stdin.close()


def _snapshot(d: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(d)): p.read_bytes() if p.is_file() else None
            for p in sorted(d.rglob("*"))}


@pytest.fixture(scope="module")
def alone(tmp_path_factory) -> tuple[Path, Path]:
    """The tiny study run alone, to the end: (study file, its --out)."""
    d = tmp_path_factory.mktemp("alone")
    f = _file(d, TINY, "tiny.toml")
    assert main(["study", str(f), "--out", str(d / "out"), "--workers", "1", "--quiet"]) == 0
    return f, d / "out"


# ------------------------------------------------------------------------ two drivers at once

def test_two_studies_on_one_out_one_runs_the_other_refuses_at_once(alone, tmp_path):
    """The second driver, started once the first holds the lock, exits 2 within 2 s with one
    line naming the first's pid; the first finishes, releases the lock (its file removed)
    and its results.csv is byte-identical to the study run alone."""
    f, ref = alone
    out = tmp_path / "out"
    argv = ["study", str(f), "--out", str(out), "--workers", "1", "--quiet"]
    first = _start(*argv)
    try:
        h = _wait_until_it_holds(first, out)
        assert h["command"] == "study" and h["host"] and "T" in h["since"]
        assert "study" in h["argv"] and str(out) in h["argv"]
        _refused_at_once(argv, first.pid)
        assert first.poll() is None, "the first driver ended before the second was refused"
        _, err = first.communicate(timeout=600)
    finally:
        first.kill()
    assert first.returncode == 0, err
    assert not (out / files.LOCK_FILE).exists()
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()


def test_two_calibrations_on_one_out_the_second_refuses_at_once(tmp_path):
    """The same for calibrate: the second exits 2 within 2 s, naming the first, which goes
    on (stopped here by SIGTERM, which releases the lock)."""
    pytest.importorskip("optuna")
    f = _file(tmp_path, TINY_CALIBRATION, "tiny.toml")
    out = tmp_path / "out"
    argv = ["calibrate", str(f), "--out", str(out), "--workers", "1", "--quiet"]
    first = _start(*argv)
    try:
        assert _wait_until_it_holds(first, out)["command"] == "calibrate"
        err = _refused_at_once(argv, first.pid)
        assert "another anticipate calibrate" in err
        assert first.poll() is None, "the first driver ended before the second was refused"
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate(timeout=120)
    finally:
        first.kill()
    assert first.returncode in (0, 143), err
    assert not (out / files.LOCK_FILE).exists()


@pytest.mark.parametrize("command", ["study", "calibrate", "reproduce", "evolve"])
def test_a_refused_driver_touches_nothing(command, tmp_path, capsys):
    """While another process holds DIR's lock, each command that locks exits 2 with one line
    naming that process, and DIR (the lock file included) is byte for byte as it was."""
    if command == "calibrate":
        pytest.importorskip("optuna")
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    argv = {
        "study": ["study", str(_file(tmp_path, TINY, "s.toml")), "--out", str(out)],
        "calibrate": ["calibrate", str(_file(tmp_path, TINY_CALIBRATION, "c.toml")),
                      "--out", str(out)],
        "reproduce": ["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa",
                      "--out", str(out)],
        "evolve": ["evolve", "--preset", "quick", "--out", str(out)],
    }[command]
    holder = _Holder(out, "study")
    try:
        before = _snapshot(out)
        assert main([*argv, "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert _snapshot(out) == before
    finally:
        holder.release()
    assert "\n" not in err, err
    assert err.startswith(f"error: --out {out} is in use by another anticipate study "
                          f"(host "), err
    assert f"pid {holder.pid}, since " in err, err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_evolve_resume_names_the_directory_by_its_flag(tmp_path, capsys):
    """``evolve --resume DIR`` on a held DIR: the line names ``--resume DIR``."""
    d = tmp_path / "run"
    d.mkdir()
    holder = _Holder(d, "evolve")
    try:
        assert main(["evolve", "--resume", str(d)]) == 2
    finally:
        holder.release()
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: --resume {d} is in use by another anticipate evolve"), err


# ----------------------------------------------------------------------------- a stale lock

def test_a_stale_lock_is_taken_over_with_one_line(alone, tmp_path, capsys):
    """A holder killed (SIGKILL) leaves its lock file; the next driver takes it over, says so
    in one line naming the old holder, runs, and removes the file at the end."""
    f, ref = alone
    out = tmp_path / "out"
    shutil.copytree(ref, out)
    holder = _Holder(out, "study")
    old = files.read_holder(out)
    holder.kill()
    assert files.read_holder(out) == old and old["pid"] == holder.pid
    assert main(["study", str(f), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if "stale" in line]
    assert notes == [f"note: --out {out}: the lock of anticipate study (host {old['host']}, "
                     f"pid {holder.pid}, since {old['since']}) is stale (that process is "
                     "gone); taking it over"], notes
    assert not (out / files.LOCK_FILE).exists()
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()


def test_a_lock_file_naming_a_dead_pid_is_taken_over(tmp_path, capsys):
    """hold_lock itself: a lock file written by hand for a pid that is gone is no lock."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / files.LOCK_FILE).write_text(json.dumps(
        {"host": "elsewhere", "pid": dead.pid, "since": "2026-12-17T22:30:01",
         "command": "calibrate", "argv": "anticipate calibrate x"}))
    with files.hold_lock(tmp_path, "study") as lock:
        assert files.read_holder(tmp_path) == lock.holder
        assert lock.holder["pid"] == os.getpid() and lock.holder["command"] == "study"
    err = capsys.readouterr().err
    assert err == (f"note: --out {tmp_path}: the lock of anticipate calibrate (host elsewhere, "
                   f"pid {dead.pid}, since 2026-12-17T22:30:01) is stale (that process is "
                   "gone); taking it over\n")
    assert not (tmp_path / files.LOCK_FILE).exists()


def test_the_same_process_may_lock_again(tmp_path):
    """A command that calls a function that locks too (reproduce's CLI and reproduce()): the
    inner block shares the lock, which the outer one releases."""
    with files.hold_lock(tmp_path, "reproduce") as outer:
        with files.hold_lock(tmp_path, "reproduce") as inner:
            assert inner is outer
        assert files.read_holder(tmp_path) == outer.holder
    assert not (tmp_path / files.LOCK_FILE).exists()


# ------------------------------------------------------------------- no locks on this disk

def _no_locks(monkeypatch) -> list[int]:
    calls = []

    def flock(fd, op):
        calls.append(op)
        raise OSError(errno.ENOLCK, "No locks available")
    monkeypatch.setattr(fcntl, "flock", flock)
    return calls


@pytest.mark.parametrize("command", ["study", "evolve", "reproduce"])
def test_a_file_system_without_locks_is_refused(command, tmp_path, capsys, monkeypatch):
    """flock fails with ENOLCK: one line saying locks do not work there and naming
    ANTICIPATE_NO_LOCK; nothing is left in DIR (not even the lock file)."""
    monkeypatch.delenv(files.NO_LOCK_ENV, raising=False)
    calls = _no_locks(monkeypatch)
    out = tmp_path / "out"
    argv = {"study": ["study", str(_file(tmp_path, TINY, "s.toml")), "--out", str(out)],
            "evolve": ["evolve", "--preset", "quick", "--out", str(out)],
            "reproduce": ["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa",
                          "--out", str(out)]}[command]
    assert main([*argv, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert calls
    assert "\n" not in err, err
    assert err.startswith(f"error: --out {out} is on a file system where file locks do not "
                          "work (No locks available)"), err
    assert "ANTICIPATE_NO_LOCK=1" in err
    assert list(out.iterdir()) == []


def test_anticipate_no_lock_skips_the_lock(alone, tmp_path, capsys, monkeypatch):
    """ANTICIPATE_NO_LOCK=1: no flock and no lock file; the study runs as without it."""
    f, ref = alone
    calls = _no_locks(monkeypatch)
    monkeypatch.setenv(files.NO_LOCK_ENV, "1")
    with files.hold_lock(tmp_path, "study") as lock:
        assert lock is None and not (tmp_path / files.LOCK_FILE).exists()
    out = tmp_path / "out"
    shutil.copytree(ref, out)
    assert main(["study", str(f), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert calls == []
    assert "error" not in capsys.readouterr().err
    assert not (out / files.LOCK_FILE).exists()


# ----------------------------------------------------------------------- the end of a driver

def test_the_lock_ends_with_the_driver_and_replot_ignores_it(alone, tmp_path, capsys):
    """A rerun right after a driver ended takes the lock again (and does no new work); a
    held lock does not stop ``study --replot DIR``, which only reads results.csv."""
    f, ref = alone
    out = tmp_path / "out"
    shutil.copytree(ref, out)
    argv = ["study", str(f), "--out", str(out), "--workers", "1"]
    assert main(argv) == 0
    assert main(argv) == 0
    assert "4 distinct jobs, 4 done already" in capsys.readouterr().err
    assert not (out / files.LOCK_FILE).exists()
    holder = _Holder(out, "study")
    try:
        assert main(["study", "--replot", str(out)]) == 0
        assert files.read_holder(out)["pid"] == holder.pid
    finally:
        holder.release()
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()


def test_the_lock_file_is_neither_foreign_nor_temporary(tmp_path):
    """``.lock`` does not make a directory foreign to a command, and the clean-up of the
    temporary files of a killed command leaves it."""
    from anticipate.protocol import runs
    from anticipate.studies import runner

    (tmp_path / files.LOCK_FILE).write_text("{}")
    (tmp_path / ".x.npz.abc.tmp").write_text("")
    assert not files.is_temp_file(tmp_path / files.LOCK_FILE)
    runs.prepare_out(tmp_path, runner.OWN_FILES, False, "study", recursive=True,
                     can_force=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == [files.LOCK_FILE]
    assert files.remove_temp_files(tmp_path, recursive=True) == 0
    cfg = "[run]\nseed = 1\n"
    runs.prepare_run_dir(tmp_path, cfg, resume=False, force=False)
    assert (tmp_path / files.LOCK_FILE).exists()
