"""Nothing lost (issue 5, part 2): Ctrl-C (SIGINT) or SIGTERM during evolve, longrun or
reproduce keeps the finished work on disk, prints how to resume and exits 130 (143); SIGKILL
at random moments, then resuming, gives byte-identical files to an uninterrupted run.

The commands run as subprocesses; each test first runs the same command uninterrupted
(in-process, to save the start-up) as the reference and to time it, then interrupts a second
copy at a random moment of its main loop (seeded, so a failure can be replayed).  The long
lives are the shared AAA ``champion``'s (tests/conftest.py)."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from anticipate.cli import main
from anticipate.protocol import runs

# the random moments of the signals, as fractions of the reference run's time; drawn once
# from a fixed seed, so that a failure can be replayed
_R = random.Random(20040918)
EVOLVE_AT = {"SIGINT": _R.uniform(0.1, 0.5), "SIGTERM": _R.uniform(0.1, 0.5)}
LONGRUN_INT_AT = _R.uniform(0.1, 0.5)
LONGRUN_KILL_AT = [_R.uniform(0.05, 0.3), _R.uniform(0.3, 0.55), _R.uniform(0.55, 0.8)]
REPRODUCE_INT_AT = _R.uniform(0.05, 0.3)
REPRODUCE_KILL_AT = [_R.uniform(0.05, 0.4), _R.uniform(0.4, 0.75)]
EVOLVE_KILL_AT = [_R.uniform(0.05, 0.45), _R.uniform(0.45, 0.85)]


def _default_sigint() -> None:  # a background shell starts its children with SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "anticipate.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)


def _wait_for(path: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.time() + timeout
    while not path.exists():
        assert proc.poll() is None, f"exited before {path} appeared: {proc.communicate()}"
        assert time.time() < deadline, f"{path} did not appear"
        time.sleep(0.002)


def _interrupt(argv: list[str], started: Path, delay: float, sig: int) -> tuple[int, str]:
    """Start ``anticipate argv``, wait until ``started`` exists, wait ``delay`` s, send ``sig``."""
    proc = _start(argv)
    _wait_for(started, proc)
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def _tree(d: Path) -> dict[str, bytes]:
    """Every file under ``d`` by relative path (timing.csv and timing.json, wall-clock
    seconds, left out)."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file() and p.name not in ("timing.csv", "timing.json")}


def _no_temp_files(d: Path) -> bool:
    return not [p for p in d.rglob(".*.tmp")]


def _kill_then_rerun(argv: list[str], out: Path, ref: Path, started: str, delay: float,
                     last: str) -> None:
    """SIGKILL ``anticipate argv`` ``delay`` s after ``out/started`` appears, check it died
    before writing ``out/last``, rerun it to the end: every file equals ``ref``'s."""
    rc, _ = _interrupt(argv, out / started, delay, signal.SIGKILL)
    assert rc == -signal.SIGKILL
    assert not (out / last).exists(), f"{argv[0]} finished before the kill: make it longer"
    assert main(argv) == 0
    assert _tree(out) == _tree(ref)
    assert _no_temp_files(out)


def _timed(argv: list[str]) -> float:
    t0 = time.perf_counter()
    assert main(argv) == 0
    return time.perf_counter() - t0


# ------------------------------------------------------------------------------------- evolve

EVOLVE = ["evolve", "--arch", "aaa", "--seed", "3", "--preset", "quick", "--quiet",
          "--set", "evolution.generations=800"]
GENERATIONS = 800


@pytest.fixture(scope="module")
def evolve_ref(tmp_path_factory) -> tuple[Path, float]:
    """The uninterrupted run, and the time its generation loop takes."""
    ref = tmp_path_factory.mktemp("evolve") / "ref"
    assert main([*EVOLVE, "--out", str(ref)]) == 0
    per_gen = [float(r.split(",")[1]) for r in (ref / "timing.csv").read_text().splitlines()[1:]]
    return ref, float(np.median(per_gen)) * len(per_gen)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_during_evolve_keeps_the_last_generation(evolve_ref, tmp_path, sig, code):
    """Ctrl-C (or SIGTERM) in the middle of evolve: exit 130 (143); stderr says how many
    generations are in checkpoint.npz and the command that resumes; generations.csv and
    timing.csv agree with the checkpoint (a generation's writes are never cut in two); the
    resumed run ends byte-identical to the uninterrupted one."""
    ref, loop_s = evolve_ref
    out = tmp_path / "run"
    rc, err = _interrupt([*EVOLVE, "--out", str(out)], out / "checkpoint.npz",
                         EVOLVE_AT[signal.Signals(sig).name] * loop_s, sig)
    assert rc == code, err
    assert "Traceback" not in err
    assert f"resume with: anticipate evolve --resume {out}" in err
    done = int(runs.load_npz(out / "checkpoint.npz", ("es_generation",), "c")["es_generation"])
    assert 0 < done < GENERATIONS, "the run finished before the signal: make it longer"
    assert f"{done} of {GENERATIONS} generations are in {out / 'checkpoint.npz'}" in err
    assert len(runs.read_csv(out / "generations.csv")["generation"]) == done
    assert len((out / "timing.csv").read_text().splitlines()) == done + 1
    assert not (out / "champion.npz").exists() and _no_temp_files(out)
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert _tree(out) == _tree(ref)


# every optimizer of the ask/tell seam (issue 14): its checkpoint (the ES's parents, CMA-ES's
# fitness history replayed into pycma, OpenAI-ES's centre and Adam moments) must resume to the
# same bytes after a SIGKILL at any moment
ALGORITHMS = ["es", "cmaes", "openai_es"]


def _evolve_algorithm(algorithm: str, out: Path) -> list[str]:
    return [*EVOLVE, "--set", f"evolution.algorithm={algorithm}", "--out", str(out)]


@pytest.fixture(scope="module", params=ALGORITHMS)
def evolve_algorithm_ref(request, tmp_path_factory) -> tuple[str, Path, float]:
    """An uninterrupted run of each algorithm, and the time its generation loop takes."""
    if request.param == "cmaes":
        pytest.importorskip("cma")
    ref = tmp_path_factory.mktemp(f"evolve-{request.param}") / "ref"
    assert main(_evolve_algorithm(request.param, ref)) == 0
    per_gen = [float(r.split(",")[1]) for r in (ref / "timing.csv").read_text().splitlines()[1:]]
    return request.param, ref, float(np.median(per_gen)) * len(per_gen)


@pytest.mark.parametrize("moment", EVOLVE_KILL_AT, ids=["early", "late"])
def test_sigkill_during_evolve_then_resume_is_byte_identical(evolve_algorithm_ref, tmp_path,
                                                             moment):
    """SIGKILL at a random moment of evolve (inside a generation or inside its checkpoint
    write), then ``evolve --resume``: every file equals the uninterrupted run's, for every
    algorithm."""
    algorithm, ref, loop_s = evolve_algorithm_ref
    out = tmp_path / "run"
    rc, _ = _interrupt(_evolve_algorithm(algorithm, out), out / "checkpoint.npz",
                       moment * loop_s, signal.SIGKILL)
    assert rc == -signal.SIGKILL
    assert not (out / "champion.npz").exists(), "evolve finished before the kill: make it longer"
    done = int(runs.load_npz(out / "checkpoint.npz", ("es_generation",), "c")["es_generation"])
    assert 0 < done < GENERATIONS
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert _tree(out) == _tree(ref)
    assert _no_temp_files(out)


# ------------------------------------------------------------------------------------ longrun

LONG_EPOCHS = 40_000  # the kernel got faster: enough work that the kill moments land inside it


def _longrun(champion: Path, out: Path) -> list[str]:
    return ["longrun", str(champion), "--epochs", str(LONG_EPOCHS),
            "--schedule", "white:100,alternate:10", "--seed", "2", "--out", str(out), "--quiet"]


@pytest.fixture(scope="module")
def longrun_ref(champion, tmp_path_factory) -> tuple[Path, float]:
    ref = tmp_path_factory.mktemp("longrun") / "ref"
    _timed(_longrun(champion, ref))
    # timed a second time, warm (kernel loaded): the kill moments then fall inside the work
    # of the subprocess, which also has to start Python and load the kernel
    return ref, _timed(_longrun(champion, ref.with_name("ref2")))


def test_ctrl_c_during_longrun_keeps_the_finished_segments(champion, longrun_ref, tmp_path):
    """Ctrl-C in a long life: exit 130; the finished segments are in life.npz.partial.npz
    (stderr says how many epochs); rerunning the same command finishes it, byte-identical."""
    ref, total_s = longrun_ref
    out = tmp_path / "life"
    argv = _longrun(champion, out)
    rc, err = _interrupt(argv, out / "life.npz.partial.npz", LONGRUN_INT_AT * total_s,
                         signal.SIGINT)
    assert rc == 130, err
    partial = runs.load_npz(out / "life.npz.partial.npz", ("done", "outcome"), "partial")
    done = int(partial["done"])
    assert 0 < done < LONG_EPOCHS and partial["outcome"].shape == (1, done)
    assert f"{done} of {LONG_EPOCHS} epochs are in {out / 'life.npz.partial.npz'}" in err
    assert f"resume with: anticipate {' '.join(argv)}" in err
    assert not (out / "life.npz").exists()
    assert main(argv) == 0
    assert _tree(out) == _tree(ref)
    assert not (out / "life.npz.partial.npz").exists() and _no_temp_files(out)


@pytest.mark.parametrize("moment", LONGRUN_KILL_AT, ids=["early", "middle", "late"])
def test_sigkill_during_longrun_then_rerun_is_byte_identical(champion, longrun_ref, tmp_path,
                                                             moment):
    """SIGKILL at a random moment of a long life (inside a segment or inside a write), then
    the same command again: the files equal the uninterrupted run's."""
    ref, total_s = longrun_ref
    out = tmp_path / "life"
    _kill_then_rerun(_longrun(champion, out), out, ref, "longrun.json", moment * total_s,
                     "summary.json")


# ---------------------------------------------------------------------------------- reproduce

def _reproduce(out: Path) -> list[str]:
    return ["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa", "--out", str(out),
            "--set", "evolution.generations=300", "--quiet"]


@pytest.fixture(scope="module")
def reproduce_ref(tmp_path_factory) -> tuple[Path, float]:
    ref = tmp_path_factory.mktemp("reproduce") / "ref"
    _timed(_reproduce(ref))
    # timed a second time, from scratch but warm (kernels compiled and cached): the first
    # run's one-time costs would put the kill moments after the subprocess has finished
    return ref, _timed(_reproduce(ref.with_name("ref2")))


def test_ctrl_c_during_reproduce_keeps_finished_work(reproduce_ref, tmp_path):
    """Ctrl-C during reproduce's evolution: exit 130, the run's checkpoint.npz on disk, the
    hint is the same command; rerunning it finishes byte-identical to an uninterrupted one."""
    ref, total_s = reproduce_ref
    out = tmp_path / "q"
    argv = _reproduce(out)
    ckpt = out / "evolve" / "aaa" / "seed01" / "checkpoint.npz"
    rc, err = _interrupt(argv, ckpt, REPRODUCE_INT_AT * total_s, signal.SIGINT)
    assert rc == 130, err
    assert f"finished runs, lives and tables are kept in {out}" in err
    assert f"resume with: anticipate {' '.join(argv)}" in err
    assert ckpt.exists() and not (out / "summary.md").exists()
    assert main(argv) == 0
    assert _tree(out) == _tree(ref)
    assert _no_temp_files(out)


@pytest.mark.parametrize("moment", REPRODUCE_KILL_AT, ids=["early", "late"])
def test_sigkill_during_reproduce_then_rerun_is_byte_identical(reproduce_ref, tmp_path, moment):
    """SIGKILL at a random moment of reproduce (evolution, long lives, scenarios, figures),
    then the same command again: every file equals the uninterrupted run's."""
    ref, total_s = reproduce_ref
    out = tmp_path / "q"
    _kill_then_rerun(_reproduce(out), out, ref, "reproduce.json", moment * total_s, "summary.md")
