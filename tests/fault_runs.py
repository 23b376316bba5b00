"""What the fault tests (test_interrupts.py, test_full_disk.py, test_faults.py) stop and
resume: one long life of ``longrun`` in four segments, and a tiny study.  Their uninterrupted
references are the session fixtures ``longrun_ref`` and ``tiny_study`` of conftest.py, lived
once for all three files."""

from __future__ import annotations

from pathlib import Path

from support import tiny_study

#: the long life: four segments of longrun's 1000 epochs
LONG_EPOCHS, SEGMENT = 4000, 1000

#: a tiny study: AAA, two runs of three generations, on one worker
TINY_STUDY = tiny_study(archs=["aaa"], generations=3, frozen_control=False)


def longrun_argv(champion: Path, out: Path) -> list[str]:
    """``anticipate longrun`` of ``champion``'s long life into ``out``."""
    return ["longrun", str(champion), "--epochs", str(LONG_EPOCHS),
            "--schedule", "white:100,alternate:10", "--seed", "2", "--out", str(out), "--quiet"]


def study_argv(study_file: Path) -> list[str]:
    """``anticipate study`` of ``study_file`` on one worker, a checkpoint every generation
    (the tests count them), ``--out`` still to add."""
    return ["study", str(study_file), "--workers", "1", "--quiet", "--checkpoint-seconds", "0"]
