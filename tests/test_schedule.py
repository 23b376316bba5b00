"""Tests of anticipate.sim.schedule: the wall-colour schedule language."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from anticipate.sim.schedule import (
    COLOURS,
    DARK,
    WHITE,
    Schedule,
    ScheduleError,
    Segment,
    colour_code,
    evolution_colours,
    parse_schedule,
    reevaluation_colours,
)


def runs(colours: np.ndarray) -> list[tuple[int, int, int]]:
    """(first epoch, last epoch, colour) of each run of equal colours."""
    out, start = [], 0
    for i in range(1, colours.size + 1):
        if i == colours.size or colours[i] != colours[start]:
            out.append((start, i - 1, int(colours[start])))
            start = i
    return out


def test_codes_match_sensing_convention():
    """DARK = 0, WHITE = 1 and COLOURS names them in code order (as anticipate.sim.sensing)."""
    assert (DARK, WHITE) == (0, 1)
    assert COLOURS[DARK] == "dark" and COLOURS[WHITE] == "white"


def test_alternate_10_switches_every_10_epochs_from_dark():
    """alternate:10 gives epochs 0-9 dark, 10-19 white, 20-29 dark, ... (Fig. 4-right)."""
    c = parse_schedule("alternate:10").colours(1000)
    assert c.dtype == np.int8 and c.shape == (1000,)
    expected = [(10 * k, 10 * k + 9, k % 2) for k in range(100)]
    assert runs(c) == expected


def test_alternate_start_white_by_option_and_by_argument():
    """Both spellings of the start colour give epochs 0-9 white, 10-19 dark, ..."""
    a = parse_schedule("alternate:10;start=white").colours(40)
    b = parse_schedule("alternate:10", start="white").colours(40)
    c = parse_schedule("alternate:10", start=WHITE).colours(40)
    assert runs(a) == [(0, 9, WHITE), (10, 19, DARK), (20, 29, WHITE), (30, 39, DARK)]
    assert np.array_equal(a, b) and np.array_equal(a, c)


def test_own_start_option_wins_over_argument():
    """An alternate's own ';start=' overrides the start argument of parse_schedule."""
    c = parse_schedule("alternate:5;start=dark", start="white").colours(10)
    assert runs(c) == [(0, 4, DARK), (5, 9, WHITE)]


def test_white_100_dark_900():
    """white:100,dark:900 is epochs 0-99 white then 100-999 dark, and covers 1000 epochs."""
    s = parse_schedule("white:100,dark:900")
    assert runs(s.colours(1000)) == [(0, 99, WHITE), (100, 999, DARK)]
    assert s.covered_epochs == 1000 and not s.open_ended
    assert runs(s.colours(150)) == [(0, 99, WHITE), (100, 149, DARK)]


def test_white_100_then_alternate_100():
    """white:100,alternate:100: 0-99 white, 100-199 dark, 200-299 white, ... (Fig. 5-right)."""
    s = parse_schedule("white:100,alternate:100")
    assert s.open_ended and s.covered_epochs is None
    assert runs(s.colours(1000)) == [(100 * k, 100 * k + 99, (k + 1) % 2) for k in range(10)]


def test_dark_100_then_alternate_100():
    """dark:100,alternate:100: 0-99 dark, 100-199 white, 200-299 dark (the reverse scenario)."""
    c = parse_schedule("dark:100,alternate:100").colours(400)
    assert runs(c) == [(0, 99, DARK), (100, 199, WHITE), (200, 299, DARK), (300, 399, WHITE)]


def test_alternate_after_fixed_ignores_start_argument():
    """A non-leading alternate starts with the colour after the previous one, whatever start."""
    a = parse_schedule("white:3,alternate:2", start="white").colours(7)
    assert a.tolist() == [1, 1, 1, 0, 0, 1, 1]


def test_whitespace_and_case_are_ignored():
    """Spaces around tokens and upper case do not change the schedule."""
    assert parse_schedule(" White : 100 , ALTERNATE:100 ; Start = Dark ") == parse_schedule(
        "white:100,alternate:100;start=dark"
    )


def test_zero_epochs_and_alternate_1():
    """colours(0) is empty; alternate:1 switches every epoch."""
    assert parse_schedule("dark:3").colours(0).shape == (0,)
    assert parse_schedule("alternate:1").colours(5).tolist() == [0, 1, 0, 1, 0]


def test_evolution_and_reevaluation_colours_alternate():
    """Evolution alternates by generation (0 dark), re-evaluation by life (SPEC §1)."""
    assert evolution_colours(5).tolist() == [0, 1, 0, 1, 0]
    assert evolution_colours(3, first="white").tolist() == [1, 0, 1]
    assert reevaluation_colours(4).tolist() == [0, 1, 0, 1]
    assert reevaluation_colours(2, first=WHITE).tolist() == [1, 0]
    assert evolution_colours(0).dtype == np.int8
    assert np.array_equal(evolution_colours(50), parse_schedule("alternate:1").colours(50))


@pytest.mark.parametrize(
    "text, words",
    [
        ("", ["empty"]),
        ("   ", ["empty"]),
        ("red:10", ["segment 1", "'red:10'", "unknown colour 'red'"]),
        ("white:10,black:5", ["segment 2", "'black:5'", "unknown colour"]),
        ("white:0", ["segment 1", "positive integer", "'0'"]),
        ("alternate:0", ["positive integer"]),
        ("white:-5", ["positive integer", "'-5'"]),
        ("white:1O0", ["segment 1", "'white:1O0'", "N must be a positive integer"]),
        ("white:2.5", ["positive integer", "'2.5'"]),
        ("white:", ["positive integer"]),
        ("white", ["missing ':N'"]),
        ("alternate:10,white:100", ["segment 2", "'white:100'", "alternate must be last"]),
        ("alternate:10,alternate:5", ["segment 2", "alternate must be last"]),
        ("white:10,,dark:5", ["segment 2", "empty segment"]),
        ("white:10,", ["segment 2", "empty segment"]),
        ("alternate:10;start=red", ["unknown start colour 'red'"]),
        ("alternate:10;stop=white", ["unknown option"]),
        ("alternate:10;start=white;start=dark", ["given twice"]),
        ("white:10;start=dark", ["only apply to alternate"]),
        ("@#!$", ["segment 1"]),
        ("10:white", ["unknown colour '10'"]),
    ],
)
def test_invalid_strings_raise_with_a_message_naming_the_problem(text, words):
    """Every bad string raises ScheduleError (a ValueError) on one line that quotes the string,
    names the problem and says what is allowed."""
    with pytest.raises(ScheduleError) as info:
        parse_schedule(text)
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "\n" not in msg
    assert msg.startswith(f"bad schedule {text!r}")
    assert "allowed: COLOUR:N or alternate:N" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_too_short_schedule_names_covered_and_asked_epochs():
    """A fixed schedule asked for more epochs than it covers raises, naming both numbers."""
    s = parse_schedule("white:100,dark:900")
    with pytest.raises(ScheduleError, match=r"covers 1000 epochs, asked for 5000"):
        s.colours(5000)


def test_bad_start_and_bad_n_epochs():
    """An unknown start colour or a negative epoch count raise ScheduleError."""
    with pytest.raises(ScheduleError, match="start colour"):
        parse_schedule("alternate:10", start="grey")
    with pytest.raises(ScheduleError, match="non-negative"):
        parse_schedule("alternate:10").colours(-1)
    with pytest.raises(ScheduleError):
        colour_code(2)


def test_schedule_constructor_checks_structure():
    """Schedule() itself refuses no segment, an alternate before the end, or a bad segment."""
    with pytest.raises(ScheduleError):
        Schedule(())
    with pytest.raises(ScheduleError):
        Schedule((Segment(DARK, 5, alternate=True), Segment(WHITE, 5)))
    with pytest.raises(ScheduleError):
        Segment(DARK, 0)
    with pytest.raises(ScheduleError):
        Segment(3, 5)


@pytest.mark.parametrize(
    "text, canonical",
    [
        ("alternate:10", "alternate:10;start=dark"),
        ("white:100,dark:900", "white:100,dark:900"),
        ("white:100,alternate:100", "white:100,alternate:100"),
        ("dark:100,alternate:100", "dark:100,alternate:100"),
        ("dark:100,alternate:100;start=dark", "dark:100,alternate:100;start=dark"),
    ],
)
def test_canonical_strings(text, canonical):
    """str() is canonical: a leading alternate names its start, a later one only an override."""
    assert str(parse_schedule(text)) == canonical


@st.composite
def schedules(draw) -> Schedule:
    n_fixed = draw(st.integers(0, 5))
    segs = [Segment(draw(st.sampled_from((DARK, WHITE))), draw(st.integers(1, 10_000)))
            for _ in range(n_fixed)]
    if n_fixed == 0 or draw(st.booleans()):
        segs.append(Segment(draw(st.sampled_from((DARK, WHITE))), draw(st.integers(1, 500)),
                            alternate=True))
    return Schedule(tuple(segs))


@given(schedules(), st.sampled_from(("dark", "white")))
def test_round_trip(s, start):
    """parse_schedule(str(s)) == s for any schedule, whatever start argument is given."""
    text = str(s)
    assert parse_schedule(text) == s
    assert parse_schedule(text, start=start) == s


@given(schedules(), st.integers(0, 3000))
def test_colours_follow_segments(s, n):
    """Epoch by epoch, colours() follows the segments: N epochs of each fixed colour, then the
    alternation switching every N epochs; a fixed schedule refuses epochs beyond its cover."""
    covered = s.covered_epochs
    if covered is not None and n > covered:
        with pytest.raises(ScheduleError):
            s.colours(n)
        return
    c = s.colours(n)
    assert c.shape == (n,) and c.dtype == np.int8
    e = 0
    for seg in s.segments:
        if seg.alternate:
            for k in range(e, n):
                assert c[k] == (seg.colour + (k - e) // seg.epochs) % 2
            break
        assert (c[e:min(e + seg.epochs, n)] == seg.colour).all()
        e += seg.epochs
        if e >= n:
            break
