"""The ``anticipate`` command.

    anticipate config show [--preset P] [--config FILE] [--set k=v ...]
    anticipate evolve --arch A --seed S --out DIR [--preset P] [--config FILE] [--set k=v ...]
    anticipate evolve --resume DIR
    anticipate longrun CHAMPION --epochs N --schedule S [--seed K] --out DIR
    anticipate trajectories CHAMPION --starts K --adapt white:100 --out DIR
    anticipate monitor CHAMPION --epochs N --schedule S [--frozen] [--every K]
                       [--trace-epochs 0,100,500] --out DIR
    anticipate animate CHAMPION --epochs 0,100 [--adapt white:100] --out FILE.gif|.mp4
    anticipate reproduce [--out DIR] [--scale paper|quick] [--runs 11] [--archs ...]
    anticipate plot DIR
    anticipate study FILE --out DIR [--executor local|ray] [--workers N] [--runs N]
    anticipate study --replot DIR
    anticipate calibrate FILE --out DIR [--trials N] [--executor local|ray] [--workers N]
    anticipate calibrate FILE --sensitivity READING.toml --write STUDY.toml [--runs N]
    anticipate compile [--archs A,B] [--precision P] [--models M] [--json]
    anticipate bench [--arch A] [--task K,...] [--robots N] [--steps T] [--json]

A mistake a user can make (bad value, bad file, bad directory) prints one line
``error: ...`` and exits with code 2 (``--debug`` shows the traceback); Ctrl-C exits 130
after saying how to resume.

One parser (:func:`build_parser`), one module per command group: :mod:`~anticipate.cli.run`
(config, evolve, longrun, trajectories, reproduce, plot), :mod:`~anticipate.cli.watch`
(monitor, animate), :mod:`~anticipate.cli.study` (study), :mod:`~anticipate.cli.calibrate`
(calibrate), :mod:`~anticipate.cli.kernel`
(compile, bench); the errors, exit codes and checks they share are in
:mod:`anticipate.cli.common`.
"""

from __future__ import annotations

import argparse
import errno
import signal
import sys
import threading

from anticipate.cli import calibrate, kernel, report, run, study, watch
from anticipate.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    EXIT_USAGE,
    Terminated,
    UserError,
)
from anticipate.version import __version__


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line ``error: ...`` (exit 2), like every other."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"error: {message} (see: {self.prog} --help)\n")


def _user_errors() -> tuple[type[BaseException], ...]:
    """The exceptions that are a mistake the user can fix: one line ``error: ...``, exit 2."""
    from anticipate.config import ConfigError
    from anticipate.files import RunError
    from anticipate.sim.schedule import ScheduleError

    errors: tuple[type[BaseException], ...] = (UserError, ConfigError, RunError, ScheduleError)
    # a sample-table error can only come from the sensors module once it is loaded: do not
    # load it (and numba with it) to catch an error that refuses before any work
    sensors = sys.modules.get("anticipate.sim.sensors")
    return (*errors, sensors.SampleFileError) if sensors is not None else errors


def build_parser() -> argparse.ArgumentParser:
    """The one parser: each command group adds its subcommands."""
    ap = _Parser(prog="anticipate", description=__doc__.split("\n\n")[0].replace("``", ""))
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = ap.add_subparsers(dest="command", required=True)
    for group in (run, watch, study, calibrate, report, kernel):
        group.add_commands(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the command ``argv`` (default: ``sys.argv[1:]``); returns the exit code: 0 done,
    2 a mistake the user can fix (one line ``error: ...`` on stderr), 130 interrupted (Ctrl-C),
    143 terminated (SIGTERM)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # --help, or a usage error (already printed as one line)
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    args.argv = argv
    with _sigterm_as_interrupt() as term:
        try:
            rc = int(args.func(args) or 0)
        except _user_errors() as e:
            if args.debug:
                raise
            print(f"error: {_one_line(str(e))}", file=sys.stderr)
            rc = EXIT_USAGE
        except OSError as e:  # a disk or permission problem outside the atomic writers
            if args.debug:
                raise
            print(f"error: {_one_line(_os_error(e))}", file=sys.stderr)
            rc = EXIT_USAGE
        except KeyboardInterrupt:
            print("\ninterrupted", file=sys.stderr)
            rc = EXIT_INTERRUPTED
    if rc == EXIT_INTERRUPTED and term.fired:
        rc = EXIT_TERMINATED
    return rc


#: what str.splitlines() breaks a line at, as an escape: a value or path holding one (a --set
#: item, a file name) still makes a one-line message
_LINE_BREAKS = {ord(c): repr(c)[1:-1] for c in "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"}


def _one_line(message: str) -> str:
    return message.translate(_LINE_BREAKS)


def _os_error(e: OSError) -> str:
    where = f" {e.filename}" if e.filename else ""
    what = e.strerror or str(e)
    if e.errno in errno.errorcode:  # its name too: ENOSPC: No space left on device
        what = f"{errno.errorcode[e.errno]}: {what}"
    verb = "cannot access"
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        verb, fix = "could not write", ("free some disk space and rerun the command (finished "
                                        "work is kept)")
    elif e.errno == errno.EFBIG:
        verb, fix = "could not write", ("raise the file-size limit (ulimit -f) and rerun the "
                                        "command (finished work is kept)")
    elif e.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        fix = "choose a path you can write (e.g. another --out)"
    elif e.errno in (errno.ENOENT, errno.ENOTDIR):
        fix = "check the path"
    else:
        fix = "check the disk and the path"
    return f"{verb}{where} ({what}); {fix}"


class _sigterm_as_interrupt:
    """While a command runs, SIGTERM raises :class:`Terminated` (a KeyboardInterrupt), so the
    write in progress completes or is undone and the command says how to resume."""

    def __init__(self) -> None:
        self.fired = False
        self.previous = None

    def _handler(self, signum, frame) -> None:
        self.fired = True
        raise Terminated()

    def __enter__(self) -> _sigterm_as_interrupt:
        if threading.current_thread() is threading.main_thread():
            try:
                self.previous = signal.signal(signal.SIGTERM, self._handler)
            except (ValueError, OSError):  # pragma: no cover - no signals here
                self.previous = None
        return self

    def __exit__(self, *exc) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGTERM, self.previous)
