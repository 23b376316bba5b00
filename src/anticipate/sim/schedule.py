"""Wall-colour schedules: the colour of every epoch of a long life, as a short string.

The paper changes the wall colour of the whole arena on fixed patterns: every generation during
evolution (§2.1), every 10 epochs in the long lives (§4.2, Fig. 4-right), and 100 white epochs
followed by 900 dark ones or by an alternation every 100 epochs (§4.3, Fig. 5). A schedule
string names such a pattern so that the CLI and a run's config can carry it as one value.

Grammar (whitespace around tokens is ignored, keywords are case-insensitive)::

    schedule := segment ("," segment)*
    segment  := COLOUR ":" N                      N epochs of COLOUR
              | "alternate" ":" N [";start=" COLOUR]
                                                  switch colour every N epochs, forever
    COLOUR   := "dark" | "white"
    N        := positive decimal integer

Rules:

* An ``alternate`` segment is open-ended, so it may only be the last segment.
* The first colour of an ``alternate`` segment is, in order of precedence: its own
  ``;start=COLOUR``; else the colour after the previous segment's last colour (the opposite
  colour); else, for a leading ``alternate``, the ``start`` argument of :func:`parse_schedule`
  (``"dark"`` by default).
* A schedule of fixed segments only covers the sum of their N; asking it for more epochs is an
  error (it never silently repeats its last colour).

Examples the CLI uses::

    >>> parse_schedule("alternate:10").colours(25).tolist()        # Fig. 4-right
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0]
    >>> s = parse_schedule("white:100,alternate:100")                # Fig. 5-right
    >>> [int(c) for c in s.colours(300)[[0, 99, 100, 199, 200, 299]]]
    [1, 1, 0, 0, 1, 1]
    >>> str(parse_schedule("alternate:10", start="white"))
    'alternate:10;start=white'
    >>> str(parse_schedule("white:100, ALTERNATE:100"))
    'white:100,alternate:100'

``str(schedule)`` is canonical and self-contained: a leading ``alternate`` always carries its
``;start=``, and a later one carries it only where it overrides the opposite-colour rule, so
``parse_schedule(str(s)) == s`` whatever ``start`` ``s`` was parsed with.

Colour codes are :mod:`anticipate.sim.codes` (``DARK = 0``, ``WHITE = 1``), re-exported here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from anticipate.sim.codes import COLOURS, DARK, WHITE

__all__ = [
    "COLOURS",
    "DARK",
    "WHITE",
    "Schedule",
    "ScheduleError",
    "Segment",
    "colour_code",
    "evolution_colours",
    "parse_schedule",
    "reevaluation_colours",
]


_ALLOWED = (
    "allowed: COLOUR:N or alternate:N[;start=COLOUR] with COLOUR in dark|white and N a "
    "positive integer, comma-separated, alternate last, e.g. 'white:100,alternate:100'"
)
_INT = re.compile(r"[0-9]+")


def _is_count(x) -> bool:
    """True for a non-negative int (numpy ints included, bools not)."""
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool) and x >= 0


class ScheduleError(ValueError):
    """A schedule string, or a request to a schedule, that cannot be honoured."""


@dataclass(frozen=True)
class Segment:
    """One segment of a schedule.

    ``colour`` is the colour code of the segment's first epoch; ``epochs`` is N; ``alternate``
    says whether the segment switches colour every ``epochs`` epochs forever (open-ended) or is
    ``epochs`` epochs of ``colour``.
    """

    colour: int
    epochs: int
    alternate: bool = False

    def __post_init__(self) -> None:
        if not _is_count(self.colour) or self.colour not in (DARK, WHITE):
            raise ScheduleError(f"segment colour must be DARK (0) or WHITE (1): {self.colour!r}")
        if not _is_count(self.epochs) or self.epochs < 1:
            raise ScheduleError(f"segment N must be a positive integer, got {self.epochs!r}")
        object.__setattr__(self, "colour", int(self.colour))
        object.__setattr__(self, "epochs", int(self.epochs))
        object.__setattr__(self, "alternate", bool(self.alternate))

    @property
    def last_colour(self) -> int | None:
        """Colour of the last epoch of a fixed segment; None for an open-ended one."""
        return None if self.alternate else self.colour


@dataclass(frozen=True)
class Schedule:
    """A wall-colour schedule: fixed segments, optionally ended by one open-ended alternation.

    Build it with :func:`parse_schedule`; ``Schedule(segments)`` checks the same structural
    rules (at least one segment, ``alternate`` only last).
    """

    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "segments", tuple(self.segments))
        if not self.segments:
            raise ScheduleError("a schedule needs at least one segment")
        for i, seg in enumerate(self.segments[:-1]):
            if seg.alternate:
                raise ScheduleError(
                    f"segment {i + 1} is an open-ended alternate; only the last segment may be"
                )

    @property
    def open_ended(self) -> bool:
        """True when the schedule ends with an ``alternate`` segment (covers any length)."""
        return self.segments[-1].alternate

    @property
    def covered_epochs(self) -> int | None:
        """Number of epochs the schedule covers; None when it is open-ended."""
        if self.open_ended:
            return None
        return int(sum(seg.epochs for seg in self.segments))

    def colours(self, n_epochs: int) -> np.ndarray:
        """Wall colour of epochs 0 .. n_epochs-1, an int8 array of DARK/WHITE codes.

        Raises :class:`ScheduleError` when a schedule of fixed segments covers fewer than
        ``n_epochs`` epochs.
        """
        if not _is_count(n_epochs):
            raise ScheduleError(f"n_epochs must be a non-negative integer, got {n_epochs!r}")
        n_epochs = int(n_epochs)
        covered = self.covered_epochs
        if covered is not None and n_epochs > covered:
            raise ScheduleError(
                f"schedule '{self}' covers {covered} epochs, asked for {n_epochs}; "
                "extend it or end it with an open-ended alternate:N segment"
            )
        out = np.empty(n_epochs, dtype=np.int8)
        pos = 0
        for seg in self.segments:
            if pos >= n_epochs:
                break
            if seg.alternate:
                k = np.arange(n_epochs - pos)
                out[pos:] = (seg.colour + (k // seg.epochs)) % 2
                pos = n_epochs
            else:
                end = min(pos + seg.epochs, n_epochs)
                out[pos:end] = seg.colour
                pos = end
        return out

    def __str__(self) -> str:
        parts = []
        previous: int | None = None
        for seg in self.segments:
            if not seg.alternate:
                parts.append(f"{COLOURS[seg.colour]}:{seg.epochs}")
            elif previous is None or seg.colour != 1 - previous:
                parts.append(f"alternate:{seg.epochs};start={COLOURS[seg.colour]}")
            else:
                parts.append(f"alternate:{seg.epochs}")
            previous = seg.last_colour
        return ",".join(parts)


def colour_code(colour: str | int) -> int:
    """DARK/WHITE code of a colour given by name (``"dark"``, ``"white"``) or by code."""
    if isinstance(colour, str):
        name = colour.strip().lower()
        if name in COLOURS:
            return COLOURS.index(name)
    elif _is_count(colour) and colour in (DARK, WHITE):
        return int(colour)
    raise ScheduleError(f"unknown colour {colour!r}; allowed: dark|white (codes {DARK}|{WHITE})")


def parse_schedule(text: str, start: str | int = "dark") -> Schedule:
    """Parse a schedule string (grammar in the module docstring).

    ``start`` is the first colour of a leading ``alternate`` segment that has no
    ``;start=COLOUR`` of its own; it is ignored otherwise. Every error is a one-line
    :class:`ScheduleError` that quotes the string, names the bad segment and says what is
    allowed.
    """
    try:
        default_start = colour_code(start)
    except ScheduleError:
        raise ScheduleError(f"bad start colour {start!r}; allowed: dark|white") from None
    if not isinstance(text, str):
        raise ScheduleError(f"bad schedule {text!r}: not a string; {_ALLOWED}")
    if not text.strip():
        raise ScheduleError(f"bad schedule {text!r}: empty; {_ALLOWED}")

    def fail(i: int, raw: str, why: str) -> ScheduleError:
        where = f"segment {i} {raw.strip()!r}"
        return ScheduleError(f"bad schedule {text!r}: {where}: {why}; {_ALLOWED}")

    raws = text.split(",")
    segments: list[Segment] = []
    previous: int | None = None
    for i, raw in enumerate(raws, start=1):
        body = raw.strip()
        if not body:
            raise fail(i, raw, "empty segment")
        if segments and segments[-1].alternate:
            raise fail(i, raw, f"follows the open-ended segment {i - 1}; alternate must be last")
        head, *options = [p.strip() for p in body.split(";")]
        if ":" not in head:
            raise fail(i, raw, "missing ':N'")
        kind, _, number = (p.strip() for p in head.partition(":"))
        kind = kind.lower()
        if kind != "alternate" and kind not in COLOURS:
            raise fail(i, raw, f"unknown colour {kind!r} (not dark, white or alternate)")
        if not _INT.fullmatch(number) or int(number) < 1:
            raise fail(i, raw, f"N must be a positive integer, got {number!r}")
        n = int(number)
        if kind != "alternate":
            if options:
                raise fail(i, raw, "options such as ';start=' only apply to alternate:N")
            seg = Segment(COLOURS.index(kind), n)
        else:
            own: int | None = None
            for opt in options:
                key, eq, value = (p.strip() for p in opt.partition("="))
                if key.lower() != "start" or not eq:
                    why = f"unknown option {opt!r}; alternate takes only ';start=COLOUR'"
                    raise fail(i, raw, why)
                if own is not None:
                    raise fail(i, raw, "';start=' given twice")
                if value.lower() not in COLOURS:
                    raise fail(i, raw, f"unknown start colour {value!r}")
                own = COLOURS.index(value.lower())
            if own is not None:
                first = own
            elif previous is not None:
                first = 1 - previous
            else:
                first = default_start
            seg = Segment(first, n, alternate=True)
        segments.append(seg)
        previous = seg.last_colour
    return Schedule(tuple(segments))


def _alternating(n: int, first: str | int, what: str) -> np.ndarray:
    if not _is_count(n):
        raise ScheduleError(f"{what} must be a non-negative integer, got {n!r}")
    return ((colour_code(first) + np.arange(int(n))) % 2).astype(np.int8)


def evolution_colours(n_generations: int, first: str | int = "dark") -> np.ndarray:
    """Wall colour of each generation of evolution: alternating every generation (§2.1).

    ``evolution_colours(4)`` is ``[DARK, WHITE, DARK, WHITE]`` (docs/assumptions.md: generation 0
    dark).
    """
    return _alternating(n_generations, first, "n_generations")


def reevaluation_colours(n_lives: int, first: str | int = "dark") -> np.ndarray:
    """Wall colour of each life of the champion re-evaluation: alternating by life
    (docs/assumptions.md)."""
    return _alternating(n_lives, first, "n_lives")
