"""What a command shows on stderr while it works, how it times its phases, and how it
suggests a name: one status line, one rate meter, one phase timer, one "did you mean" for
every command.

:class:`StatusLine`   one line on stderr: redrawn in place on a terminal; elsewhere (a log
                      file, CI) printed at most every ``every`` seconds, and always the last one
:class:`Meter`        work done against a total since a start: the rate and the time left
:class:`PhaseTimer`   seconds and work (the kernel's robot-steps) per phase and architecture:
                      what a ``timing.json`` is written from
:func:`did_you_mean`  the closest of some names to a mistyped one, as a message's hint
"""

from __future__ import annotations

import difflib
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager

__all__ = ["Meter", "PhaseTimer", "StatusLine", "closest", "did_you_mean"]

#: the width a status line is padded to on a terminal (so a shorter line wipes a longer one)
WIDTH = 78


class StatusLine:
    """One status line on stderr.  ``show(text)`` redraws it on a terminal; elsewhere it
    prints ``text`` as a line of its own when ``every`` seconds have passed since the last
    one printed (0: every time) or when ``final``.  ``close()`` ends the terminal's line.
    Disabled (``enabled`` False: ``--quiet``), it shows nothing."""

    def __init__(self, enabled: bool = True, every: float = 10.0, width: int = WIDTH) -> None:
        self.enabled, self.every, self.width = enabled, every, width
        self.tty = sys.stderr.isatty()
        self._last = time.perf_counter()
        self._open = False  # a line drawn on the terminal and not ended yet

    def show(self, text: str, final: bool = False, due: bool | None = None) -> None:
        """Show ``text``; ``final``: the last line (a terminal's line ends, elsewhere it is
        printed); ``due``: elsewhere, print it or not, instead of every ``every`` seconds."""
        if not self.enabled:
            return
        if self.tty:
            print("\r" + text.ljust(self.width), end="", file=sys.stderr, flush=True)
            self._open = True
            if final:
                self.close()
            return
        now = time.perf_counter()
        if final or (now - self._last >= self.every if due is None else due):
            print(text, file=sys.stderr, flush=True)
            self._last = now

    def close(self) -> None:
        """End the line drawn on a terminal (nothing elsewhere, or when none is drawn)."""
        if self.enabled and self.tty and self._open:
            print(file=sys.stderr, flush=True)
            self._open = False


class Meter:
    """Work done against ``total`` units: the seconds per unit since the first unit counted
    (``start(done)``: units done before it do not count) and the seconds left."""

    def __init__(self, total: int, done: int = 0) -> None:
        self.total = total
        self.start(done)

    def start(self, done: int) -> None:
        """Count from now, with ``done`` units already done (they are not timed)."""
        self.done0, self.t0 = done, time.perf_counter()

    def per_unit(self, done: int) -> float | None:
        """Seconds per unit done since the start; None before the first."""
        new = done - self.done0
        return (time.perf_counter() - self.t0) / new if new > 0 else None

    def left(self, done: int) -> float | None:
        """Seconds left for the units not done, at the rate so far; None before the first."""
        per = self.per_unit(done)
        return None if per is None else per * (self.total - done)

    def eta(self, done: int, digits: int = 0) -> str:
        """:meth:`left` as ``"12 s"`` (``digits`` after the point), ``"?"`` before the first."""
        left = self.left(done)
        return "?" if left is None else f"{left:.{digits}f} s"


class PhaseTimer:
    """Seconds and work (``count()``: a running total, the kernel's robot-steps) per phase of
    each key (an architecture; None: no one's), in ``acc[key][phase] = [seconds, work]``:
    ``into``, when given, is the dict added to.  A phase may be timed many times (and from
    several threads); its figures add up.  ``t0``: when the timer was made."""

    def __init__(self, count: Callable[[], int], into: dict | None = None) -> None:
        self.count, self.t0 = count, time.perf_counter()
        self.acc: dict = {} if into is None else into
        self._lock = threading.Lock()

    def add(self, phase: str, key: str | None, seconds: float, work: int) -> None:
        """Add ``seconds`` and ``work`` to ``phase`` of ``key``."""
        with self._lock:
            acc = self.acc.setdefault(key, {}).setdefault(phase, [0.0, 0])
            acc[0] += seconds
            acc[1] += work

    @contextmanager
    def phase(self, phase: str, key: str | None = None) -> Iterator[None]:
        """Time the block as ``phase`` of ``key``: its seconds and the work counted meanwhile
        (a block that raises adds nothing)."""
        t0, n0 = time.perf_counter(), self.count()
        yield
        self.add(phase, key, time.perf_counter() - t0, self.count() - n0)

    def share(self, seconds: float, parts: dict[str, int], key: str | None = None) -> None:
        """Work done for several phases at once (one batch of kernel calls): ``parts`` gives
        each phase's work, and ``seconds`` go to the phases in the same proportions; a phase
        of no work stays out."""
        total = sum(parts.values())
        for phase, n in parts.items():
            if n:
                self.add(phase, key, seconds * n / total, n)

    def summed(self, phase: str) -> tuple[float, int]:
        """``phase``'s seconds and work, all keys together."""
        got = [ph[phase] for ph in self.acc.values() if phase in ph]
        return sum(g[0] for g in got), sum(g[1] for g in got)


def closest(name: str, names: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The name of ``names`` closest to ``name`` (:func:`difflib.get_close_matches`), or None."""
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=cutoff)
    return close[0] if close else None


def did_you_mean(name: str, names: Iterable[str], cutoff: float = 0.6) -> str:
    """``"did you mean 'x'?"`` for the name of ``names`` closest to ``name``; empty when none
    is close."""
    close = closest(name, names, cutoff)
    return f"did you mean {close!r}?" if close else ""
