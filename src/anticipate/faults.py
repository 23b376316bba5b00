"""Faults on purpose, at named moments: how the tests kill a command, interrupt it or fill
its disk exactly where they mean to, instead of guessing a moment on the wall clock.

One environment variable arms one fault for the whole process::

    ANTICIPATE_FAULT=POINT[@WHERE]:COUNT[+]:ACTION

- ``POINT``: a named moment of the code (:data:`POINTS`): ``checkpoint`` (an evolution run's
  checkpoint.npz is written: every ``--checkpoint-seconds``, 0 every generation), ``segment``
  (a long life's segment is lived, its partial file not yet written), ``job`` (a study job's
  result.json is written, the next job not started), ``result`` (a study's driver has taken
  in a finished job: the moment to stop the driver itself), ``write`` (inside an atomic
  write: the data is in the temporary file, not yet renamed to its final name).
- ``@WHERE`` (optional): only where the moment's path ends with these path components (the
  file written, the checkpoint, the long life's table, the job's label ``c00/aaa/seed01``),
  e.g. ``write@checkpoint.npz`` or ``checkpoint@aaa/seed02/checkpoint.npz``.
- ``COUNT``: the fault fires the COUNT-th time this process reaches the (matching) moment
  (counted from the process's start: a resumed command counts afresh), once; ``COUNT+``:
  then every time after it too, as a disk that stays full.
- ``ACTION``: ``kill`` (SIGKILL: nothing runs after it), ``int`` (SIGINT: Ctrl-C), ``term``
  (SIGTERM: a scheduler's stop), or, at ``write`` only, an errno name (``enospc``, ``efbig``,
  ``eio``, ...): the write fails with that error, as on a full disk.

``ANTICIPATE_FAULT_ONCE=FILE`` makes the fault fire in one process only, of all that have it
(the workers of a study, a retried Ray task): the first to reach its COUNT creates FILE, and
no other fires while FILE exists.

The variable is read once, when this module is imported, and :func:`at` costs one global
lookup when it is unset.  In-process tests use :func:`injected` instead.  A low module: it
imports only the standard library.
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import PurePath

__all__ = ["ENV", "ONCE_ENV", "POINTS", "Fault", "FaultSpecError", "at", "injected", "parse"]

#: the variable that arms a fault, and the one that makes it fire once among processes
ENV = "ANTICIPATE_FAULT"
ONCE_ENV = "ANTICIPATE_FAULT_ONCE"
#: the named moments, and what reaching one means
POINTS = {
    "checkpoint": "an evolution run's checkpoint.npz is written (every --checkpoint-seconds)",
    "segment": "a long life's segment is lived, its partial file not yet written",
    "job": "a study job's result.json is written, the next job not yet started",
    "result": "a study's driver has taken in a finished job (its result.json on disk)",
    "write": "an atomic write's data is in its temporary file, not yet renamed",
}
#: the signal actions
SIGNALS = {"kill": signal.SIGKILL, "int": signal.SIGINT, "term": signal.SIGTERM}


class FaultSpecError(ValueError):
    """A malformed ``ANTICIPATE_FAULT``: one line saying what is allowed."""


@dataclass(frozen=True)
class Fault:
    """One armed fault: at the ``count``-th ``point`` (whose path ends with ``where``), and
    at every one after it when it ``repeats``."""

    point: str
    where: str
    count: int
    action: str
    repeats: bool = False

    def matches(self, point: str, where: str) -> bool:
        if point != self.point:
            return False
        if not self.where:
            return True
        return PurePath(where).parts[-len(self.want):] == self.want

    @property
    def want(self) -> tuple[str, ...]:
        return PurePath(self.where).parts


def parse(spec: str) -> Fault:
    """``POINT[@WHERE]:COUNT[+]:ACTION`` as a :class:`Fault`; :class:`FaultSpecError`
    otherwise."""
    head, _, rest = spec.partition(":")
    count_text, _, action = rest.partition(":")
    point, _, where = head.partition("@")
    form = f"{ENV}={spec!r}: expected POINT[@WHERE]:COUNT[+]:ACTION"
    repeats = count_text.endswith("+")
    if point not in POINTS:
        raise FaultSpecError(f"{form}; POINT is one of {', '.join(POINTS)}, not {point!r}")
    if "@" in head and not where:
        raise FaultSpecError(f"{form}; WHERE after '@' is empty")
    try:
        count = int(count_text.removesuffix("+"))
    except ValueError:
        count = 0
    if count < 1:
        raise FaultSpecError(f"{form}; COUNT is an integer >= 1 (COUNT+: and every time "
                             f"after), not {count_text!r}")
    action = action.lower()
    if action not in SIGNALS:
        code = getattr(errno, action.upper(), None) if action.startswith("e") else None
        if code is None:
            raise FaultSpecError(f"{form}; ACTION is kill, int, term or an errno name (enospc, "
                                 f"efbig, eio, ...), not {action!r}")
        if point != "write":
            raise FaultSpecError(f"{form}; an errno ({action}) fails a write: only at POINT "
                                 "write")
    return Fault(point, where, count, action, repeats)


def _armed() -> Fault | None:
    """The fault ``ANTICIPATE_FAULT`` arms; a malformed one stops the process at once, in one
    line and exit 2, rather than let a test run without its fault."""
    spec = os.environ.get(ENV)
    if not spec:
        return None
    try:
        return parse(spec)
    except FaultSpecError as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None


_fault: Fault | None = _armed()
_seen = 0  # how often this process has reached the armed fault's moment
_lost = False  # another process fired first (ANTICIPATE_FAULT_ONCE): this one never does


def at(point: str, where: str | os.PathLike = "") -> None:
    """The moment ``point`` (:data:`POINTS`), at the path or label ``where``: fire the armed
    fault if this is its moment.  Nothing at all when no fault is armed."""
    if _fault is None:
        return
    _reached(point, os.fspath(where))


def _reached(point: str, where: str) -> None:
    global _seen, _lost
    f = _fault
    if f is None or _lost or not f.matches(point, where):
        return
    _seen += 1
    if _seen < f.count or (_seen > f.count and not f.repeats):
        return
    if _seen == f.count and not _first_everywhere():
        _lost = True
        return
    if f.action in SIGNALS:
        os.kill(os.getpid(), SIGNALS[f.action])  # SIGINT/SIGTERM: raised on return, right here
        return
    code = getattr(errno, f.action.upper())
    raise OSError(code, os.strerror(code), where)


def _first_everywhere() -> bool:
    """Whether this process is the first of all to fire (``ANTICIPATE_FAULT_ONCE``)."""
    marker = os.environ.get(ONCE_ENV)
    if not marker:
        return True
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
    except FileExistsError:
        return False
    return True


@contextlib.contextmanager
def injected(spec: str | None) -> Iterator[Fault | None]:
    """Arm ``spec`` (``POINT[@WHERE]:COUNT[+]:ACTION``, or None for none) in this process for
    the block, counting from zero, then put back what was armed before (for tests that run a
    command in-process)."""
    global _fault, _seen, _lost
    before = (_fault, _seen, _lost)
    _fault, _seen, _lost = (parse(spec) if spec else None), 0, False
    try:
        yield _fault
    finally:
        _fault, _seen, _lost = before
