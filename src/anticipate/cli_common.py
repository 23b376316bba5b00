"""What the command modules share: errors, exit codes, argument and output-directory checks.

A leaf module: :mod:`anticipate.cli` (the parser and ``main``) and :mod:`anticipate.cli_study`
(longrun, trajectories, reproduce, plot) both import it at the top, and it imports neither, so
there is no import cycle.  It imports only the standard library at the top, so that
``anticipate --help`` stays fast; the checks that need the package import it when they run.

Exit codes: 0 done, :data:`EXIT_USAGE` a mistake the user can fix (one line ``error: ...``),
:data:`EXIT_INTERRUPTED` Ctrl-C, :data:`EXIT_TERMINATED` SIGTERM.
"""

from __future__ import annotations

import difflib
import os
import shlex
import signal
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # for annotations only: importing runs at run time would load numba
    from anticipate.runs import Champion
    from anticipate.schedule import Schedule

#: a mistake the user can fix (bad value, file or directory), as argparse uses for usage errors
EXIT_USAGE = 2
#: Ctrl-C, the shell's convention 128 + SIGINT
EXIT_INTERRUPTED = 128 + signal.SIGINT
#: SIGTERM (a job scheduler's stop), 128 + SIGTERM
EXIT_TERMINATED = 128 + signal.SIGTERM


class UserError(Exception):
    """Raised for problems the user can fix; printed as one line."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a job scheduler's stop) is handled like Ctrl-C: finish the write in progress,
    say how to resume, exit 143."""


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
        close = difflib.get_close_matches(arch, list(controllers.ARCHITECTURES), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise UserError(f"unknown architecture {arch!r} in {flag}; {hint}"
                        f"allowed: {', '.join(controllers.ARCHITECTURES)}")
    return arch


def check_champion(path: str, arch: str | None) -> Champion:
    """Load the champion at ``path`` (a ``champion.npz`` or a run directory), checked before
    any work: complete, and of architecture ``arch`` when one is given."""
    from anticipate import runs

    if arch is not None:
        check_arch(arch)
    return runs.load_champion(path, arch=arch)


def check_schedule(text: str, flag: str, epochs: int | None = None) -> Schedule:
    """Parse the schedule ``text`` given with ``flag``; with ``epochs``, it must also cover
    that many epochs.  The error names the flag."""
    from anticipate.schedule import ScheduleError, parse_schedule

    try:
        s = parse_schedule(text)
        if epochs is not None:
            s.colours(epochs)
    except ScheduleError as e:
        raise ScheduleError(f"{flag}: {e}") from None
    return s


def resume_command(argv: list[str], drop: tuple[str, ...] = ("--force",)) -> str:
    """The command line that resumes an interrupted command: the same one, without ``--force``
    (which would start it over)."""
    return shlex.join(["anticipate", *[a for a in argv if a not in drop]])


def prepare_out(out: str | Path, own: tuple[str, ...], force: bool, what: str,
                recursive: bool = False) -> Path:
    """Check an output directory before work starts: create it (or say why it cannot be),
    check it can be written, and refuse one that holds something other than this command's
    own files (``own``: the names that mark them) unless ``force``."""
    from anticipate.runs import RunError, is_temp_file, remove_temp_files

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunError(f"--out {out} exists and is not a directory; choose a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"cannot create --out {out} ({e.strerror}); choose a writable "
                       "directory") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test.", suffix=".tmp", dir=out)
    except OSError as e:
        raise RunError(f"cannot write in --out {out} ({e.strerror}); choose a writable "
                       "directory") from None
    os.close(fd)
    os.unlink(probe)
    names = {p.name for p in out.iterdir() if not is_temp_file(p)}
    if names and not names & set(own) and not force:
        raise RunError(f"--out {out} is not empty and holds no {what}; choose another --out, "
                       "or pass --force to write there anyway")
    remove_temp_files(out, recursive=recursive)  # left by a command killed while writing
    return out
