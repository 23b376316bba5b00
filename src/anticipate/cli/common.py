"""What the command modules share: errors, exit codes, argument and output-directory checks.

A leaf module: :mod:`anticipate.cli` (the parser and ``main``) and :mod:`anticipate.cli.run`
(longrun, trajectories, reproduce, plot) both import it at the top, and it imports neither, so
there is no import cycle.  It imports only the standard library at the top, so that
``anticipate --help`` stays fast; the checks that need the package import it when they run.

Exit codes: 0 done, :data:`EXIT_USAGE` a mistake the user can fix (one line ``error: ...``),
:data:`EXIT_INTERRUPTED` Ctrl-C, :data:`EXIT_TERMINATED` SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import shlex
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from anticipate.console import did_you_mean

if TYPE_CHECKING:  # for annotations only: importing runs at run time would load numba
    from anticipate.config import Config
    from anticipate.protocol.runs import Champion
    from anticipate.sim.schedule import Schedule

#: a mistake the user can fix (bad value, file or directory), as argparse uses for usage errors
EXIT_USAGE = 2
#: Ctrl-C, the shell's convention 128 + SIGINT
EXIT_INTERRUPTED = 128 + signal.SIGINT
#: SIGTERM (a job scheduler's stop), 128 + SIGTERM
EXIT_TERMINATED = 128 + signal.SIGTERM


#: the most epochs of one long life (its tables hold ~25 bytes per epoch and life)
MAX_EPOCHS = 10_000_000


def interrupted(what: str, how: str) -> int:
    """Say what an interrupted command kept and the command that resumes it; exit 130."""
    print(f"\ninterrupted: {what}; resume with: {how}", file=sys.stderr)
    return EXIT_INTERRUPTED


def add_config_args(p: argparse.ArgumentParser) -> None:
    """--preset, --config and --set: the settings of a command that loads a config."""
    p.add_argument("--preset", default=None,
                   help="named preset: paper, nolfi1997, quick or a registered one "
                        "(config show --presets lists them)")
    p.add_argument("--config", default=None, metavar="FILE", help="a TOML file of settings")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. --set evolution.generations=50 (repeatable)")


def load_config_args(args: argparse.Namespace, extra: list[str] = ()) -> Config:
    """The config that --preset, --config and --set name (default preset: paper)."""
    from anticipate.config import load_config

    return load_config(args.preset or "paper", args.config, [*args.overrides, *extra])


class UserError(Exception):
    """Raised for problems the user can fix; printed as one line."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a job scheduler's stop) is handled like Ctrl-C: finish the write in progress,
    say how to resume, exit 143."""


def add_batch_option(p: argparse.ArgumentParser) -> None:
    """``--batch N``: the most jobs one worker runs together (study, calibrate)."""
    from anticipate.studies.runner import MAX_BATCH

    p.add_argument("--batch", type=int, default=MAX_BATCH,
                   help="the most jobs a worker runs together, their evolutions in lockstep "
                        f"(default {MAX_BATCH}; 1: one job at a time; results do not depend "
                        "on it)")


def add_checkpoint_option(p: argparse.ArgumentParser) -> None:
    """``--checkpoint-seconds S``: how often an evolution writes its checkpoint (evolve,
    study, reproduce)."""
    from anticipate.protocol.runs import CHECKPOINT_SECONDS

    p.add_argument("--checkpoint-seconds", type=float, default=CHECKPOINT_SECONDS, metavar="S",
                   help="write each evolution's checkpoint every S seconds and after its last "
                        f"generation (default {CHECKPOINT_SECONDS:g}; 0: every generation); a "
                        "killed run loses at most S seconds, Ctrl-C none; results do not "
                        "depend on it")


def check_seconds(name: str, value: float) -> None:
    """A command-line number of seconds ``name`` must be >= 0 (``inf``: never but at the
    end); else a one-line UserError."""
    if not value >= 0:  # NaN too
        raise UserError(f"invalid value for {name}: {value}; allowed: a number of seconds >= 0")


def check_count(name: str, value: int | None, lo: int, hi: int | None = None) -> None:
    """A command-line integer ``name`` must lie in [lo, hi]; else a one-line UserError."""
    if value is None:
        return
    if value < lo or (hi is not None and value > hi):
        allowed = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
        raise UserError(f"invalid value for {name}: {value}; allowed: {allowed}")


def check_arch(arch: str, flag: str = "--arch") -> str:
    """``arch`` must name a registered controller; else a UserError naming ``flag``, the
    closest name and the choices."""
    from anticipate import controllers

    if arch not in controllers.REGISTRY:
        hint = did_you_mean(arch, controllers.ARCHITECTURES)
        hint = f"{hint} " if hint else ""
        raise UserError(f"unknown architecture {arch!r} in {flag}; {hint}"
                        f"allowed: {', '.join(controllers.ARCHITECTURES)}")
    return arch


def check_champion(path: str, arch: str | None) -> Champion:
    """Load the champion at ``path`` (a ``champion.npz`` or a run directory), checked before
    any work: complete, and of architecture ``arch`` when one is given."""
    from anticipate.protocol import runs

    if arch is not None:
        check_arch(arch)
    return runs.load_champion(path, arch=arch)


def check_schedule(text: str, flag: str, epochs: int | None = None) -> Schedule:
    """Parse the schedule ``text`` given with ``flag``; with ``epochs``, it must also cover
    that many epochs.  The error names the flag."""
    from anticipate.sim.schedule import ScheduleError, parse_schedule

    try:
        s = parse_schedule(text)
        if epochs is not None:
            s.colours(epochs)
    except ScheduleError as e:
        raise ScheduleError(f"{flag}: {e}") from None
    return s


def lock_existing(directory: str | Path | None, command: str,
                  flag: str = "--out") -> contextlib.AbstractContextManager:
    """The lock of an output directory that exists already (:func:`anticipate.files.hold_lock`),
    taken before the command loads its file or its modules: a second command on it refuses
    within a fraction of a second.  A directory still to be made is locked where it is made
    (the command's own lock, which this one then holds already)."""
    if directory is None or not Path(directory).is_dir():
        return contextlib.nullcontext()
    from anticipate.files import hold_lock

    return hold_lock(directory, command, flag)


def resume_command(argv: list[str], drop: tuple[str, ...] = ("--force",)) -> str:
    """The command line that resumes an interrupted command: the same one, without ``--force``
    (which would start it over)."""
    return shlex.join(["anticipate", *[a for a in argv if a not in drop]])
