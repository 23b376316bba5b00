"""Helpers the test files share: byte trees of run directories, the tiny study and
calibration files, a child process's Ctrl-C.

Import as ``from support import byte_tree`` (pytest puts ``tests/`` on ``sys.path``, as it
does for ``fault_runs`` and ``toy_controller``).  The references that several files compare
against (the smoke study on the local executor, the shared champions) are session fixtures in
``tests/conftest.py``: computed once per test run.
"""

from __future__ import annotations

import signal
from collections.abc import Iterable
from pathlib import Path

__all__ = ["WALL_CLOCK", "byte_tree", "default_sigint", "killed_cli", "tiny_calibration",
           "tiny_race", "tiny_study"]

#: the files that hold wall-clock seconds (or the executor's name): the one difference
#: between two runs that must otherwise be byte-identical
WALL_CLOCK = ("timing.csv", "timing.json")


def byte_tree(d: Path, leave_out: Iterable[str] = WALL_CLOCK,
              skip: Path | None = None) -> dict[str, bytes]:
    """Every file under ``d``, by path relative to ``d``, with its bytes: files named in
    ``leave_out`` (default :data:`WALL_CLOCK`) and everything under ``skip`` left out."""
    leave_out = frozenset(leave_out)
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(Path(d).rglob("*"))
            if p.is_file() and p.name not in leave_out
            and (skip is None or Path(skip) not in p.parents)}


def default_sigint() -> None:
    """``preexec_fn`` of a child that must stop on Ctrl-C: a background shell starts its
    children with SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def killed_cli(argv: Iterable[str], kill_at: str, timeout: float = 600) -> int:
    """``python -m anticipate.cli ARGV`` in a child that SIGKILLs itself at the named fault
    point ``kill_at`` (:mod:`anticipate.faults`, e.g. ``result:3:kill``); its return code."""
    import os
    import subprocess
    import sys

    from anticipate import faults

    proc = subprocess.Popen([sys.executable, "-m", "anticipate.cli", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, faults.ENV: kill_at}, preexec_fn=default_sigint)
    proc.communicate(timeout=timeout)
    return proc.returncode


def _toml_list(values: Iterable[str]) -> str:
    return "[" + ", ".join(f'"{v}"' for v in values) + "]"


def tiny_study(archs: Iterable[str] = ("aaa", "autoteaching"), runs: int = 2,
               generations: int = 2, frozen_control: bool = True, name: str = "tiny",
               extended_epochs: int | None = 0, extra: str = "") -> str:
    """A study file of a few seconds: quick preset, 50-step epochs, long lives of 20 epochs
    switching at 10; ``extra`` lines go at the end of its ``[set]`` table."""
    ext = "" if extended_epochs is None else f"extended_epochs = {extended_epochs}\n"
    return (f'name = "{name}"\nbase = "quick"\narchs = {_toml_list(archs)}\nruns = {runs}\n'
            f"long_epochs = 20\nswitch = 10\nfrozen_control = {str(frozen_control).lower()}\n"
            f'{ext}[set]\n"evolution.generations" = {generations}\n'
            f'"world.epoch_steps" = 50\n{extra}')


def tiny_calibration(archs: Iterable[str] = ("aaa", "autoteaching"), runs: int = 2,
                     trials: int = 4, confirm_runs: int = 2, generations: int = 2,
                     name: str = "tiny", space: str | None = None, target: str | None = None,
                     extra_set: str = "", extra_space: str = "", extra_target: str = "") -> str:
    """A calibration file of a few seconds a trial: the tiny study's runs, a search over the
    AAA learning rate (and, for two architectures, the maximum speed) towards a crash count;
    ``extra_*`` lines go at the end of its ``[set]``, ``[space]`` and ``[target]`` tables."""
    archs = tuple(archs)
    if space is None:
        space = '"controller.aaa_learning_rate" = {low = 0.03, high = 0.3, log = true}\n'
        if len(archs) > 1:
            space += '"world.max_speed" = {choices = [0.08, 0.144]}\n'
    if target is None:
        target = '"aaa.crashes_mean" = {value = 1, scale = 5}\n'
        if "autoteaching" in archs:
            target += '"autoteaching.crashes_mean" = 5\n'
    return (f'name = "{name}"\nbase = "quick"\narchs = {_toml_list(archs)}\nruns = {runs}\n'
            "long_epochs = 20\nswitch = 10\nfrozen_control = false\n"
            f"trials = {trials}\nseed = 3\nstartup_trials = 2\nconfirm_runs = {confirm_runs}\n\n"
            f'[set]\n"evolution.generations" = {generations}\n"world.epoch_steps" = 50\n'
            f"{extra_set}\n[space]\n{space}{extra_space}\n[target]\n{target}{extra_target}")


def tiny_race(trials: int = 6, budget: int = 30) -> str:
    """The tiny calibration raced over rungs of 1, 2 and 4 runs (the best half promoted, a
    budget in runs), the defaults as the reference trial 0, the scenarios of Fig. 5 and a
    40-epoch extended life at the top rung, Fig. 5's fall as a target, and the paper-like
    observations of the plausibility."""
    text = tiny_calibration(runs=1, trials=trials, confirm_runs=0,
                            extra_target='"aaa.fig5_fall_fraction" = {value = 1, weight = 0.5}\n')
    racing = (f"rungs = [1, 2, 4]\npromote = 2\nbudget = {budget}\n"
              "top_rung_extended_epochs = 40\nreference = true\nscenarios = true\n")
    text = text.replace("confirm_runs = 0\n", "confirm_runs = 0\n" + racing)
    return text + ('\n[observed]\n"aaa.crash_free" = {k = 8, n = 11}\n'
                   '"aaa.extended_crash_free" = {k = 8, n = 8}\n'
                   '"autoteaching.crashes" = {mean_of = 11, low = 3, high = 6}\n')
