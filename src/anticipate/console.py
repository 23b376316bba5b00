"""What a command shows on stderr while it works, and how it suggests a name: one status line,
one rate meter, one "did you mean" for every command.

:class:`StatusLine`   one line on stderr: redrawn in place on a terminal; elsewhere (a log
                      file, CI) printed at most every ``every`` seconds, and always the last one
:class:`Meter`        work done against a total since a start: the rate and the time left
:func:`did_you_mean`  the closest of some names to a mistyped one, as a message's hint
"""

from __future__ import annotations

import difflib
import sys
import time
from collections.abc import Iterable

__all__ = ["Meter", "StatusLine", "closest", "did_you_mean"]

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


def closest(name: str, names: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The name of ``names`` closest to ``name`` (:func:`difflib.get_close_matches`), or None."""
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=cutoff)
    return close[0] if close else None


def did_you_mean(name: str, names: Iterable[str], cutoff: float = 0.6) -> str:
    """``"did you mean 'x'?"`` for the name of ``names`` closest to ``name``; empty when none
    is close."""
    close = closest(name, names, cutoff)
    return f"did you mean {close!r}?" if close else ""
