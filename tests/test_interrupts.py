"""Nothing lost: Ctrl-C (SIGINT) or SIGTERM during evolve, longrun or reproduce keeps the
finished work on disk, prints how to resume and exits 130 (143); SIGKILL at any moment, then
resuming, gives byte-identical files to an uninterrupted run.

Every fault lands at a named moment (:mod:`anticipate.faults`: ``ANTICIPATE_FAULT`` in the
subprocess's environment), never at a moment guessed on the wall clock: after the k-th
checkpoint, inside a long life's segment, inside an atomic write.  So a loaded machine moves
nothing, and each test can say exactly what must be on disk afterwards.  The counts k are drawn
once from a fixed seed, so a failure can be replayed.  The uninterrupted reference and every
rerun run in-process (no start-up); the long lives are the shared AAA ``champion``'s
(tests/conftest.py)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from anticipate import faults, files
from anticipate.cli import main
from fault_runs import LONG_EPOCHS, SEGMENT, longrun_argv, study_argv
from support import byte_tree, default_sigint

GENERATIONS = 12
SEGMENTS = LONG_EPOCHS // SEGMENT
REPRODUCE_GENERATIONS = 12

# the counts of the named moments, drawn once from a fixed seed
_R = random.Random(20041218)
K_EVOLVE = [_R.randint(1, GENERATIONS - 1) for _ in range(6)]
K_SEGMENT = _R.randint(2, SEGMENTS)
K_REPRODUCE = _R.randint(1, REPRODUCE_GENERATIONS - 1)


def run_faulty(argv: list[str], fault: str, rc: int) -> str:
    """``anticipate argv`` in a subprocess with ``fault`` armed; it must end with ``rc``
    (negative: killed by that signal).  Returns its stderr."""
    env = {k: v for k, v in os.environ.items() if k not in (faults.ENV, faults.ONCE_ENV)}
    env[faults.ENV] = fault
    p = subprocess.run([sys.executable, "-m", "anticipate.cli", *argv], env=env, text=True,
                       capture_output=True, timeout=300, preexec_fn=default_sigint)
    assert p.returncode == rc, f"{fault}: exit {p.returncode}, not {rc}: {p.stderr[-3000:]}"
    return p.stderr


def temp_files(d: Path) -> list[Path]:
    return list(d.rglob(".*.tmp"))


def generations_in(ckpt: Path) -> int:
    return int(files.load_npz(ckpt, ("es_generation",), "checkpoint")["es_generation"])


# ------------------------------------------------------------------------------------- evolve

# a checkpoint every generation: the tests count them
EVOLVE = ["evolve", "--arch", "aaa", "--seed", "3", "--preset", "quick", "--quiet",
          "--set", f"evolution.generations={GENERATIONS}", "--checkpoint-seconds", "0"]
ALGORITHMS = ["es", "cmaes", "openai_es"]


def _evolve(algorithm: str, out: Path) -> list[str]:
    return [*EVOLVE, "--set", f"evolution.algorithm={algorithm}", "--out", str(out)]


@pytest.fixture(scope="module")
def evolve_refs(tmp_path_factory) -> Callable[[str], Path]:
    """An uninterrupted run of each algorithm, made the first time a test asks for it."""
    made: dict[str, Path] = {}

    def get(algorithm: str) -> Path:
        if algorithm == "cmaes":
            pytest.importorskip("cma")
        if algorithm not in made:
            ref = tmp_path_factory.mktemp(f"evolve-{algorithm}") / "ref"
            assert main(_evolve(algorithm, ref)) == 0
            made[algorithm] = ref
        return made[algorithm]

    return get


@pytest.mark.parametrize("sig, code, fault, kept", [
    # after the k-th checkpoint: k generations kept
    (signal.SIGINT, 130, f"checkpoint:{K_EVOLVE[0]}:int", K_EVOLVE[0]),
    # inside a generation's group of writes (its generations.csv, the k-th write of it: the
    # first is the run's start): the signal waits for the group to end, k - 1 kept
    (signal.SIGTERM, 143, f"write@generations.csv:{K_EVOLVE[1] + 1}:term", K_EVOLVE[1]),
    (signal.SIGINT, 130, f"write@checkpoint.npz:{K_EVOLVE[2]}:int", K_EVOLVE[2]),
], ids=["SIGINT-after-checkpoint", "SIGTERM-inside-the-writes", "SIGINT-inside-the-checkpoint"])
def test_ctrl_c_during_evolve_keeps_the_last_generation(evolve_refs, tmp_path, sig, code, fault,
                                                         kept):
    """Ctrl-C (or SIGTERM) in evolve: exit 130 (143); stderr says how many generations are in
    checkpoint.npz and the command that resumes; generations.csv and timing.csv agree with the
    checkpoint (a generation's writes are never cut in two, even by a signal in their middle);
    the resumed run ends byte-identical to the uninterrupted one."""
    ref = evolve_refs("es")
    out = tmp_path / "run"
    err = run_faulty(_evolve("es", out), fault, code)
    assert "Traceback" not in err
    assert f"resume with: anticipate evolve --resume {out}" in err
    assert generations_in(out / "checkpoint.npz") == kept
    assert f"{kept} of {GENERATIONS} generations are in {out / 'checkpoint.npz'}" in err
    assert len(files.read_csv(out / "generations.csv")["generation"]) == kept
    assert len((out / "timing.csv").read_text().splitlines()) == kept + 1
    assert not (out / "champion.npz").exists() and not temp_files(out)
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert byte_tree(out) == byte_tree(ref)


# every optimizer of the ask/tell seam: its checkpoint (the ES's parents, CMA-ES's fitness
# history replayed into pycma, OpenAI-ES's centre and Adam moments) must resume to the same
# bytes after a SIGKILL at any moment: after a checkpoint, inside its write, between it and
# the generation's other files, inside the final re-evaluation's writes
EVOLVE_KILLS = [
    ("es", f"checkpoint:{K_EVOLVE[3]}:kill"),
    ("es", f"write@checkpoint.npz:{K_EVOLVE[4]}:kill"),
    ("es", "write@champion.npz:1:kill"),
    ("cmaes", f"checkpoint:{K_EVOLVE[5]}:kill"),
    ("cmaes", f"write@generations.csv:{K_EVOLVE[3]}:kill"),
    ("openai_es", f"write@checkpoint.npz:{K_EVOLVE[0]}:kill"),
    ("openai_es", "write@reevaluation.csv:1:kill"),
]


@pytest.mark.parametrize("algorithm, fault", EVOLVE_KILLS,
                         ids=[f"{a}-{f}" for a, f in EVOLVE_KILLS])
def test_sigkill_during_evolve_then_resume_is_byte_identical(evolve_refs, tmp_path, algorithm,
                                                             fault):
    """SIGKILL at a named moment of evolve, then ``evolve --resume``: every file equals the
    uninterrupted run's, for every algorithm; the checkpoint holds the generations finished
    before the kill and no file under its final name is partial."""
    ref = evolve_refs(algorithm)
    out = tmp_path / "run"
    run_faulty(_evolve(algorithm, out), fault, -signal.SIGKILL)
    point, k = fault.split(":")[0], int(fault.split(":")[1])
    done = generations_in(out / "checkpoint.npz")
    if point == "checkpoint":
        assert done == k
    elif point == "write@checkpoint.npz":  # the k-th checkpoint was not renamed: k - 1 kept
        assert done == k - 1
    elif point in ("write@champion.npz", "write@reevaluation.csv"):
        assert done == GENERATIONS and not (out / "champion.npz").exists()
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert byte_tree(out) == byte_tree(ref)
    assert not temp_files(out)


def _rarely(argv: list[str]) -> list[str]:
    """``argv`` with no checkpoint but the last generation's (``--checkpoint-seconds inf``):
    what a run between two timed checkpoints has on disk."""
    i = argv.index("--checkpoint-seconds")
    return [*argv[:i], "--checkpoint-seconds", "inf", *argv[i + 2:]]


@pytest.mark.parametrize("sig, code, point", [
    (signal.SIGINT, 130, "int"), (signal.SIGTERM, 143, "term")], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_between_timed_checkpoints_loses_no_generation(evolve_refs, tmp_path, sig,
                                                              code, point):
    """Ctrl-C (SIGTERM) with no checkpoint due since the start: the run writes its finished
    generations to checkpoint.npz before it stops (here after the k-th generation's timing
    row: the first write of timing.csv is the run's start), so nothing is lost; the resumed
    run ends byte-identical."""
    ref = evolve_refs("es")
    out = tmp_path / "run"
    k = K_EVOLVE[2]
    err = run_faulty(_rarely(_evolve("es", out)), f"write@timing.csv:{k + 1}:{point}", code)
    assert generations_in(out / "checkpoint.npz") == k
    assert f"{k} of {GENERATIONS} generations are in {out / 'checkpoint.npz'}" in err
    assert len(files.read_csv(out / "generations.csv")["generation"]) == k
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert byte_tree(out) == byte_tree(ref)


def test_sigkill_between_timed_checkpoints_then_resume_is_byte_identical(evolve_refs, tmp_path):
    """SIGKILL with no checkpoint written yet: generations.csv holds rows that no checkpoint
    does; the resumed run starts over from generation 0, rewrites them, and ends
    byte-identical."""
    ref = evolve_refs("es")
    out = tmp_path / "run"
    k = K_EVOLVE[4]
    run_faulty(_rarely(_evolve("es", out)), f"write@timing.csv:{k + 1}:kill", -signal.SIGKILL)
    assert not (out / "checkpoint.npz").exists()
    assert len(files.read_csv(out / "generations.csv")["generation"]) == k
    assert main(["evolve", "--resume", str(out), "--quiet"]) == 0
    assert byte_tree(out) == byte_tree(ref)


# ------------------------------------------------------------------------------------ longrun

# longrun_ref: conftest.py's session fixture, the long life of fault_runs.longrun_argv

@pytest.mark.parametrize("fault, code, segments", [
    # the k-th segment lived, not yet written: k - 1 segments kept
    (f"segment@life.npz:{K_SEGMENT}:int", 130, K_SEGMENT - 1),
    # inside the write of the second partial file: the write is undone, one segment kept
    ("write@life.npz.partial.npz:2:term", 143, 1),
], ids=["SIGINT-inside-a-segment", "SIGTERM-inside-a-write"])
def test_ctrl_c_during_longrun_keeps_the_finished_segments(champion, longrun_ref, tmp_path,
                                                           fault, code, segments):
    """Ctrl-C in a long life: exit 130 (143); the finished segments are in
    life.npz.partial.npz (stderr says how many epochs); rerunning the same command finishes
    it, byte-identical."""
    out = tmp_path / "life"
    argv = longrun_argv(champion, out)
    err = run_faulty(argv, fault, code)
    partial = files.load_npz(out / "life.npz.partial.npz", ("done", "outcome"), "partial")
    done = int(partial["done"])
    assert done == segments * SEGMENT and partial["outcome"].shape == (1, done)
    assert f"{done} of {LONG_EPOCHS} epochs are in {out / 'life.npz.partial.npz'}" in err
    assert f"resume with: anticipate {' '.join(argv)}" in err
    assert not (out / "life.npz").exists() and not temp_files(out)
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(longrun_ref)
    assert not (out / "life.npz.partial.npz").exists() and not temp_files(out)


@pytest.mark.parametrize("fault", [
    "segment@life.npz:1:kill",  # nothing on disk but the marker
    f"segment@life.npz:{K_SEGMENT}:kill",
    f"write@life.npz.partial.npz:{K_SEGMENT}:kill",
    "write@life.npz:1:kill",  # every segment in the partial file, the table not renamed
    "write@summary.json:1:kill",  # the table and life.csv written, the summary not
])
def test_sigkill_during_longrun_then_rerun_is_byte_identical(champion, longrun_ref, tmp_path,
                                                             fault):
    """SIGKILL at a named moment of a long life (inside a segment, inside a write), then the
    same command again: the files equal the uninterrupted run's."""
    out = tmp_path / "life"
    argv = longrun_argv(champion, out)
    run_faulty(argv, fault, -signal.SIGKILL)
    assert not (out / "summary.json").exists()
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(longrun_ref)
    assert not temp_files(out)


# ---------------------------------------------------------------------------------- reproduce

CKPT = Path("evolve", "aaa", "seed01", "checkpoint.npz")


def _reproduce(out: Path) -> list[str]:
    return ["reproduce", "--scale", "quick", "--runs", "1", "--archs", "aaa", "--out", str(out),
            "--set", f"evolution.generations={REPRODUCE_GENERATIONS}", "--quiet",
            "--checkpoint-seconds", "0"]


@pytest.fixture(scope="module")
def reproduce_ref(tmp_path_factory) -> Path:
    ref = tmp_path_factory.mktemp("reproduce") / "ref"
    assert main(_reproduce(ref)) == 0
    return ref


def test_ctrl_c_during_reproduce_keeps_finished_work(reproduce_ref, tmp_path):
    """Ctrl-C during reproduce's evolution, after its k-th checkpoint: exit 130, the run's
    checkpoint.npz on disk with k generations, the hint is the same command; rerunning it
    finishes byte-identical to an uninterrupted one."""
    out = tmp_path / "q"
    argv = _reproduce(out)
    err = run_faulty(argv, f"checkpoint@{CKPT}:{K_REPRODUCE}:int", 130)
    assert f"finished runs, lives and tables are kept in {out}" in err
    assert f"resume with: anticipate {' '.join(argv)}" in err
    assert generations_in(out / CKPT) == K_REPRODUCE and not (out / "summary.md").exists()
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(reproduce_ref)
    assert not temp_files(out)


@pytest.mark.parametrize("fault", [
    f"checkpoint@{CKPT}:{K_REPRODUCE}:kill",  # the evolution
    "segment@longlife/aaa.npz:1:kill",  # the long lives (the scenarios write the same way)
    "write@summary.md:1:kill",  # the last file, the figures drawn
])
def test_sigkill_during_reproduce_then_rerun_is_byte_identical(reproduce_ref, tmp_path, fault):
    """SIGKILL of reproduce at a named moment of each phase it runs itself (evolution, long
    lives, summary; its figures are drawn in worker processes), then the same
    command again: every file equals the uninterrupted run's."""
    out = tmp_path / "q"
    argv = _reproduce(out)
    run_faulty(argv, fault, -signal.SIGKILL)
    assert not (out / "summary.md").exists()
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(reproduce_ref)
    assert not temp_files(out)


# -------------------------------------------------------------------------------------- study

def test_ctrl_c_in_a_studys_summary_says_how_to_resume(tiny_study, tmp_path):
    """Ctrl-C while a study writes its summary (every job finished, results.csv written, the
    figures and summary.csv drawn, inside the write of comparisons.csv): exit 130, one line
    with the command that resumes, no traceback, no temporary file; that command then writes
    the summary, and every file equals the uninterrupted study's (timing aside)."""
    f, ref = tiny_study
    out = tmp_path / "s"
    argv = [*study_argv(f), "--out", str(out)]
    err = run_faulty(argv, "write@comparisons.csv:1:int", 130)
    assert err.strip().splitlines() == [
        f"interrupted: every job finished and {out / 'results.csv'} is written; the summary "
        f"and figures are written again when the study resumes; resume with: "
        f"anticipate {' '.join(argv)}"]
    assert (out / "results.csv").exists() and not (out / "comparisons.csv").exists()
    assert not temp_files(out)
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(ref)


def test_ctrl_c_before_a_studys_jobs_says_how_to_resume(tiny_study, tmp_path):
    """Ctrl-C before the jobs start (inside the write of study.toml, while the study directory
    is set up) prints the command that resumes too, in one line; that command then runs the
    whole study to the uninterrupted one's files."""
    out = tmp_path / "s"
    argv = [*study_argv(tiny_study[0]), "--out", str(out)]
    err = run_faulty(argv, "write@study.toml:1:int", 130)
    assert err.strip().splitlines() == [
        f"interrupted: what is finished is kept in {out}; resume with: "
        f"anticipate {' '.join(argv)}"]
    assert main(argv) == 0
    assert byte_tree(out) == byte_tree(tiny_study[1])
