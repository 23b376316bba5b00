"""Fuzzed inputs: Hypothesis draws config files (``--config``), study files and ``--set``
values, well-formed and not (wrong types, out-of-range numbers, NaN and infinities, unknown
keys and sections, huge grids, odd unicode, files cut short or holding bytes that are not
UTF-8), and runs the command line on them in this process.

The property, for every input: the command exits 0 or 2, exit 2 is exactly one line
``error: ...`` on stderr, no traceback, and nothing is written outside ``--out``.  An input
that validates stops where the real work would start (the first evaluation of an evolve, the
first job of a study: the test's ``_Validated``), so an example costs milliseconds.

Profiles: ``ci`` (the default: few examples, derandomized, so CI is reproducible) and
``long`` (thousands, random: ``HYPOTHESIS_PROFILE=long pytest tests/test_fuzz.py``).  Each
input that once broke the property is an ``@example`` here.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import io
import math
import os
import tempfile
import typing
from collections.abc import Iterator
from dataclasses import fields
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
from hypothesis import HealthCheck, currently_in_test_context, event, example, given, settings
from hypothesis import strategies as st

from anticipate.cli import main
from anticipate.config import PRESETS, SECTIONS
from anticipate.config._settings import _choices
from anticipate.protocol import experiments
from anticipate.studies import runner, spec
from support import byte_tree

settings.register_profile("ci", max_examples=150, deadline=None, derandomize=True,
                          database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=3000, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
#: the profile of this module's tests (HYPOTHESIS_PROFILE=long for the long run)
FUZZ = settings.get_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


class _Validated(Exception):
    """Raised where the real work of a command would begin: its input was accepted."""


def _stop(*args: Any, **kwargs: Any) -> None:
    raise _Validated


# ------------------------------------------------------------------------------ TOML writing

def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (dt.date, dt.time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(map(_toml_value, v)) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_str(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def dumps(d: dict[str, Any]) -> str:
    """TOML text of ``d``: top-level values first, then each table as a ``[table]`` (deeper
    tables inline), as a person writes a config or a study file."""
    lines = [f"{_toml_str(k)} = {_toml_value(v)}" for k, v in d.items()
             if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"\n[{_toml_str(k)}]")
            lines += [f"{_toml_str(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- strategies

#: odd unicode: controls, combining marks, bidi and zero-width marks, emoji, line separators
ODD = st.sampled_from(["\u202e", "\u200b", "\ufeff", "\u0301", "\U0001f916", "\u2028",
                       "\x85", "\x00", "\x7f", "\t", "\n", "é", "日本", "\ud7ff", "\uffff"])
TEXT = st.one_of(st.text(max_size=12), st.lists(ODD, max_size=4).map("".join))
#: any TOML value (dates and times included)
SCALAR = st.one_of(
    st.booleans(), st.integers(-(2**63), 2**63 - 1), st.floats(), TEXT,
    st.dates(), st.times().map(lambda t: t.replace(tzinfo=None)),
    st.datetimes(min_value=dt.datetime(1, 1, 1)),
)
ANY = st.recursive(SCALAR, lambda c: st.lists(c, max_size=3)
                   | st.dictionaries(TEXT, c, max_size=2), max_leaves=6)

#: every setting: (section, name, type, metadata)
FIELDS = [(s, f.name, typing.get_type_hints(cls)[f.name], f.metadata)
          for s, cls in SECTIONS.items() for f in fields(cls)]
KEYS = [f"{s}.{n}" for s, n, _, _ in FIELDS]


def _edges(meta: Any) -> list[float]:
    vals = [0.0, 1.0, -1.0]
    for b in ("ge", "gt", "le", "lt"):
        if meta.get(b) is not None:
            x = float(meta[b])
            vals += [x, x + 1, x - 1, math.nextafter(x, math.inf), math.nextafter(x, -math.inf)]
    return vals


def value_for(tp: Any, meta: Any, name: str) -> st.SearchStrategy:
    """Values for one setting: mostly of its type near its range's edges, sometimes anything."""
    if tp is bool:
        own = st.booleans()
    elif tp is int:
        edges = [int(x) for x in _edges(meta)]
        own = st.one_of(st.sampled_from(edges), st.integers(-3, 600),
                        st.sampled_from([2**63 - 1, -(2**63), 10**7]))
    elif tp is float:
        own = st.one_of(st.sampled_from(_edges(meta)), st.floats(-2, 2), st.floats())
    elif tp is str:
        choices = _choices(meta) or ()
        if name.endswith("_file"):
            choices = ("", "khepera-wall.sample", "missing.sample", "/dev/null", ".",
                       "sub/../x.sample")
        own = st.one_of(st.sampled_from(list(choices) or [""]), TEXT)
    else:  # a tuple of floats (curve_params)
        own = st.one_of(st.just([]), st.just([0.005, 0.045, 0.01, 0.3]),
                        st.lists(st.floats(), max_size=5))
    return st.one_of(own, own, own, ANY)


SETTING = st.one_of(
    *[st.tuples(st.just(s), st.just(n), value_for(tp, m, n)) for s, n, tp, m in FIELDS],
    st.tuples(st.sampled_from([*SECTIONS, "evolutoin", "Run"]), TEXT, ANY),  # unknown keys
)


def one_in(n: int) -> st.SearchStrategy[bool]:
    """True about once in ``n`` draws (st.integers leans to its lower bound)."""
    return st.sampled_from([False] * (n - 1) + [True])


@st.composite
def config_dicts(draw) -> dict[str, Any]:
    """A config file's table: settings by section, maybe a ``preset``, maybe junk."""
    d: dict[str, Any] = {}
    if draw(one_in(4)):
        d["preset"] = draw(st.one_of(st.sampled_from([*PRESETS, *PRESETS, "Quick"]), ANY))
    for section, name, value in draw(st.lists(SETTING, max_size=6)):
        d.setdefault(section, {})[name] = value
    if draw(one_in(10)):  # a section that is not a table, or an unknown one
        d[draw(st.sampled_from([*SECTIONS, "extra"]))] = draw(ANY)
    return d


@st.composite
def mangled(draw, text: str) -> bytes:
    """``text`` as a file holds it: mostly whole, or cut short (maybe inside a UTF-8
    sequence), or with stray bytes (some not UTF-8) put in."""
    b = text.encode("utf-8")
    how = draw(st.sampled_from([2] * 8 + [0, 1]))
    if how == 0 and b:
        return b[: draw(st.integers(0, len(b) - 1))]
    if how == 1:
        at = draw(st.integers(0, len(b)))
        junk = draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"=", b"[", b'"',
                                     b"\x00", b"\r", "\u2028".encode()]))
        return b[:at] + junk + b[at:]
    return b


def override_item() -> st.SearchStrategy[str]:
    """One ``--set`` item: a setting (or not) = a TOML literal, a bare word, or junk."""
    def literal(triple: tuple[str, str, Any]) -> str:
        s, n, v = triple
        return f"{s}.{n}={_toml_value(v)}"

    return st.one_of(
        SETTING.map(literal),
        st.tuples(st.sampled_from(KEYS), TEXT).map(lambda kv: f"{kv[0]}={kv[1]}"),
        st.tuples(st.sampled_from(KEYS), st.sampled_from(
            ["nan", "inf", "-inf", "1e999", "99999999999999999999", "[1, 2", "", "0x10",
             "true", "'x'", "1_0", "{a = 1}", "1979-05-27"])).map(lambda kv: f"{kv[0]}={kv[1]}"),
        TEXT,
    )


OVERRIDES = st.lists(override_item(), max_size=3)

#: the study's own keys, each with what it may hold, near its allowed range or not
def mostly(valid: st.SearchStrategy, *invalid: Any) -> st.SearchStrategy:
    """``valid`` three times in five, else an edge of ``invalid`` or any TOML value."""
    return st.one_of(valid, valid, valid, st.sampled_from(invalid) if invalid else ANY, ANY)


STUDY_VALUES: dict[str, st.SearchStrategy] = {
    "name": mostly(st.one_of(st.just("s"), TEXT)),
    "base": mostly(st.sampled_from([*PRESETS, "base.toml"]), "nope", "/", "missing.toml"),
    "archs": mostly(st.lists(st.sampled_from(["aaa", "autoteaching", "reactive"]),
                             min_size=1, max_size=3, unique=True), [], ["Aaa"], ["aaa", "aaa"]),
    "runs": mostly(st.integers(1, 3), 0, spec.MAX_RUNS + 1, 2**63 - 1),
    "first_seed": mostly(st.integers(1, 4), 0, 2**63 - 1, 2**62),
    "long_epochs": mostly(st.integers(1, 4), 0, spec.MAX_EPOCHS, spec.MAX_EPOCHS + 1),
    "switch": mostly(st.integers(1, 4), 0, 2**63 - 1),
    "frozen_control": mostly(st.booleans()),
    "extended_epochs": mostly(st.integers(0, 4), -1, spec.MAX_EPOCHS),
    "scenarios": mostly(st.booleans()),
}


def _dotted(triples: list[tuple[str, str, Any]]) -> dict[str, Any]:
    return {f"{s}.{n}": v for s, n, v in triples}


#: a grid: dotted keys, each a list of values (or not a list)
GRID = st.lists(st.tuples(st.sampled_from(FIELDS), st.integers(0, 4)), max_size=3).flatmap(
    lambda spec_: st.tuples(*[st.lists(value_for(tp, m, n), min_size=k, max_size=k)
                              .map(lambda vs, s=s, n=n: (f"{s}.{n}", vs))
                              for (s, n, tp, m), k in spec_]).map(dict))
#: a huge grid: a few integer settings, each with many distinct valid values
HUGE_GRID = st.lists(st.sampled_from(["evolution.generations", "evolution.mu", "evolution.lam",
                                      "evolution.epochs", "evolution.final_lives",
                                      "world.start_crash_steps", "run.threads"]),
                     min_size=2, max_size=7, unique=True).flatmap(
    lambda keys: st.tuples(*[st.integers(2, 60) for _ in keys]).map(
        lambda ns: {k: list(range(1, n + 1)) for k, n in zip(keys, ns, strict=True)}))


@st.composite
def study_dicts(draw) -> dict[str, Any]:
    """A study file's table: the study's keys (some left out, some wrong), ``[set]``, a
    ``[grid]`` (maybe huge) or ``[[variant]]`` tables (or both), maybe unknown keys."""
    d: dict[str, Any] = {"archs": ["aaa"], "runs": 1}  # the two it must have, replaced below
    for key, values in STUDY_VALUES.items():
        if draw(one_in(3)):
            d[key] = draw(values)
    if draw(one_in(10)):
        del d[draw(st.sampled_from(["archs", "runs"]))]
    d["set"] = {"evolution.generations": 1, "world.epoch_steps": 10,
                **_dotted(draw(st.lists(SETTING, max_size=2)))}
    layout = draw(st.sampled_from(range(6)))
    if layout in (1, 2):
        d["grid"] = draw(GRID)
    elif layout == 3:
        d["grid"] = draw(HUGE_GRID)
    elif layout == 4:
        d["variant"] = [_dotted(v) for v in draw(st.lists(st.lists(SETTING, max_size=2),
                                                           max_size=3))]
    elif layout == 5:
        d["grid"], d["variant"] = draw(GRID), [{}]
    if draw(one_in(10)):
        d[draw(TEXT)] = draw(ANY)
    return d


# ------------------------------------------------------------------------------ the property

@contextlib.contextmanager
def workdir() -> Iterator[Path]:
    """A fresh directory, made the working directory while the command runs."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="fuzz-") as d:
        os.chdir(d)
        try:
            yield Path(d)
        finally:
            os.chdir(here)


def check_command(d: Path, argv: list[str], out: Path | None = None) -> int:
    """Run ``anticipate argv`` in ``d`` (its real work stopped before it starts); assert the
    property; return the exit code (0 also for an input accepted and stopped)."""
    out = out if out is not None else d / "out"
    before = byte_tree(d, (), skip=out)
    stdout, stderr = io.StringIO(), io.StringIO()
    with (mock.patch.object(experiments, "evaluate", _stop),
          mock.patch.object(experiments, "reevaluate", _stop),
          mock.patch.object(runner.StudyRun, "run", _stop),
          contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr)):
        try:
            rc = main(argv)
        except _Validated:
            rc = 0
    err = stderr.getvalue()
    assert "Traceback" not in err, err
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert byte_tree(d, (), skip=out) == before, "a file outside --out was written or changed"
    if currently_in_test_context():  # what the examples came to (--hypothesis-show-statistics)
        event(f"{argv[0]}: " + ("accepted" if rc == 0 else err[7:].split(":")[0][:60]))
    return rc


BASE = "[evolution]\ngenerations = 1\n"  # a config file a study's `base` may name


@FUZZ
@given(raw=config_dicts().flatmap(lambda c: mangled(dumps(c))), overrides=OVERRIDES)
@example(raw=b"[world]\nx = \xff\n", overrides=[]).via("a file that is not UTF-8")
@example(raw=b"\n", overrides=['world.arena_width={"\u2028" = false}']).via(
    "a line separator in a --set item: the message stays one line")
@example(raw=b"\n", overrides=["evolution.mu=9223372036854775807"]).via(
    "a population too large to allocate")
@example(raw=b"[evolution]\nepochs = 4611686018427387904\n", overrides=[]).via(
    "lives too long to allocate")
@example(raw=b'[task]\nkind = "area"\ncell_size = 1e-300\n', overrides=[]).via(
    "more area cells than a lane can hold")
def test_config_files_and_set_values(raw, overrides):
    """``config show --config FILE --set ...`` and ``evolve --config FILE --set ... --out``:
    exit 0 or 2 (one line), no traceback, nothing written outside --out."""
    with workdir() as d:
        (d / "c.toml").write_bytes(raw)
        sets = [a for o in overrides for a in ("--set", o)]
        check_command(d, ["config", "show", "--config", "c.toml", *sets])
        check_command(d, ["evolve", "--config", "c.toml", "--out", "out", "--quiet", *sets])


@FUZZ
@given(overrides=st.lists(override_item(), min_size=1, max_size=4),
       arch=st.one_of(st.none(), st.sampled_from(["aaa", "reactive", "lstm", ""])),
       seed=st.one_of(st.none(), st.sampled_from(["-1", "0", "7", str(2**63), "x", "1e3"])),
       out=st.one_of(st.just("out"), TEXT.filter(
           lambda t: t.strip() and "/" not in t and "\x00" not in t and t not in (".", ".."))))
def test_set_values_on_the_command_line(overrides, arch, seed, out):
    """``evolve --preset quick --set ... --out NAME`` (and --arch, --seed; NAME odd unicode
    too): the same property."""
    argv = ["evolve", "--preset", "quick", "--out", out, "--quiet"]
    argv += [a for o in overrides for a in ("--set", o)]
    argv += ["--arch", arch] if arch is not None else []
    argv += ["--seed", seed] if seed is not None else []
    with workdir() as d:
        check_command(d, argv, d / out)


def test_a_set_value_is_one_toml_value():
    """More TOML after a --set value is refused, not cut to its first value (a fuzz find)."""
    with workdir() as d:
        assert check_command(d, ["config", "show", "--set",
                                 "evolution.generations=5\n[run]\nseed = 3"]) == 2


@FUZZ
@given(raw=study_dicts().flatmap(lambda d: mangled(dumps(d))), overrides=OVERRIDES,
       runs=st.one_of(st.none(), st.none(), st.none(),
                      st.sampled_from(["2", "0", str(spec.MAX_RUNS + 1), "x"])),
       base=config_dicts())
@example(raw=b'archs = ["aaa"]\nruns = 1\nname = "\xfe"\n', overrides=[], runs=None,
         base={}).via("a study file that is not UTF-8")
@example(raw=dumps({"archs": ["aaa"], "runs": 1, "grid": {
    k: list(range(1, 61)) for k in ["evolution.mu", "evolution.lam", "evolution.epochs",
                                    "evolution.final_lives", "run.threads"]}}).encode(),
         overrides=[], runs=None, base={}).via("a grid of 60**5 cells: refused before any")
@example(raw=b'archs = ["aaa"]\nruns = 2\nfirst_seed = 9223372036854775807\n', overrides=[],
         runs=None, base={}).via("a last seed beyond 64 bits")
def test_study_files(raw, overrides, runs, base):
    """``study FILE --out DIR --set ... --runs N``, FILE a fuzzed study file whose ``base``
    may name a fuzzed config file: the same property."""
    with workdir() as d:
        (d / "s.toml").write_bytes(raw)
        (d / "base.toml").write_text(dumps(base) if base else BASE, encoding="utf-8")
        argv = ["study", "s.toml", "--out", "out", "--quiet", "--workers", "1"]
        argv += [a for o in overrides for a in ("--set", o)]
        argv += ["--runs", runs] if runs is not None else []
        check_command(d, argv)


@pytest.mark.parametrize("name", sorted(spec.packaged_studies()))
def test_the_shipped_study_files_validate(name):
    """Each shipped study file, and each cut short at every tenth of its bytes: the same
    property (a whole file is accepted unless it lacks a data file here)."""
    text = spec.packaged_studies()[name].read_bytes()
    with workdir() as d:
        for k in range(10):
            (d / "s.toml").write_bytes(text[: len(text) * k // 10] if k else text)
            check_command(d, ["study", "s.toml", "--out", f"out{k}", "--quiet"], d / f"out{k}")


# --------------------------------------------------------------------------- calibration files

def _space_entry() -> st.SearchStrategy:
    """One [space] entry: {low, high[, log][, int]} or {choices}, near what is allowed or not."""
    bound = st.one_of(st.sampled_from([0, 1, 0.5, -1, 1e-300, 2**63 - 1]), st.floats(),
                      TEXT, ANY)
    ranged = st.fixed_dictionaries({"low": bound, "high": bound}, optional={
        "log": mostly(st.booleans()), "int": mostly(st.booleans()), "step": ANY})
    choices = st.fixed_dictionaries({"choices": mostly(
        st.lists(st.one_of(st.sampled_from(["mean", "max"]), st.integers(0, 3), TEXT),
                 max_size=3), [], "mean")})
    return st.one_of(ranged, ranged, choices, ANY)


#: a statistic a target names: ARCH.STAT, real or not
TARGET_NAME = st.one_of(
    st.tuples(st.sampled_from(["aaa", "autoteaching", "reactive", "Aaa", ""]),
              st.sampled_from(["crash_free_fraction", "crashes_mean", "online_best_mean",
                               "frozen_crashes_mean", "extended_crash_free_fraction",
                               "crashes", ""])).map(".".join),
    TEXT)
TARGET_VALUE = st.one_of(
    st.floats(), st.integers(-3, 500),
    st.fixed_dictionaries({"value": mostly(st.floats(-1, 1000))}, optional={
        "weight": mostly(st.floats(0, 2), 0, -1, math.inf), "scale": mostly(st.floats(0, 2), 0),
        "extra": ANY}),
    ANY)

CALIBRATION_VALUES: dict[str, st.SearchStrategy] = {
    "trials": mostly(st.integers(1, 5), 0, 100_001, 2**63 - 1),
    "seed": mostly(st.integers(0, 5), -1, 2**63 - 1),
    "startup_trials": mostly(st.integers(0, 5), -1),
    "confirm_runs": mostly(st.integers(0, 3), -1, spec.MAX_RUNS + 1),
    "confirm_frozen_control": mostly(st.booleans()),
    "confirm_extended_epochs": mostly(st.integers(0, 5), -1, spec.MAX_EPOCHS + 1),
    "confirm_scenarios": mostly(st.booleans()),
}


#: a calibration that validates, to start the fuzzing from
GOOD_CALIBRATION = {
    "archs": ["aaa"], "runs": 1, "long_epochs": 2, "switch": 1, "frozen_control": False,
    "extended_epochs": 0, "trials": 2, "seed": 1,
    "set": {"evolution.generations": 1, "world.epoch_steps": 10},
    "space": {"world.max_speed": {"low": 0.06, "high": 0.16}},
    "target": {"aaa.crash_free_fraction": 0.7}}


SPACE_KEY = st.one_of(st.sampled_from(["controller.aaa_learning_rate", "world.max_speed",
                                       "sensors.noise_sigma", "evolution.champion_by",
                                       "evolution.generations", "run.seed"]),
                      st.sampled_from(KEYS), TEXT)
SPACE = st.one_of(st.dictionaries(SPACE_KEY, _space_entry(), min_size=1, max_size=3),
                  st.just({}), ANY)
TARGET = st.one_of(st.dictionaries(TARGET_NAME, TARGET_VALUE, min_size=1, max_size=3),
                   st.just({}), ANY)


@st.composite
def calibration_dicts(draw) -> dict[str, Any]:
    """A calibration file's table: half the time one that validates with one of its keys
    drawn anew; else a study's (no grid), the calibration's keys (some left out, some
    wrong), a [space] and a [target] (maybe empty, maybe not tables), maybe a [grid] or
    scenarios, which a calibration has not."""
    if draw(st.booleans()):
        d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in GOOD_CALIBRATION.items()}
        key = draw(st.sampled_from([*CALIBRATION_VALUES, "space", "target", "set"]))
        d[key] = draw({**CALIBRATION_VALUES, "space": SPACE, "target": TARGET,
                       "set": st.lists(SETTING, max_size=2).map(_dotted)}[key])
        return d
    d = draw(study_dicts())
    d.pop("grid", None)
    d.pop("variant", None)
    for key, values in CALIBRATION_VALUES.items():
        if draw(one_in(3)):
            d[key] = draw(values)
    d["space"], d["target"] = draw(SPACE), draw(TARGET)
    if draw(one_in(8)):
        d[draw(st.sampled_from(["grid", "variant", "scenarios"]))] = draw(ANY)
    return d


@FUZZ
@given(raw=calibration_dicts().flatmap(lambda d: mangled(dumps(d))), overrides=OVERRIDES,
       trials=st.one_of(st.none(), st.none(), st.sampled_from(["1", "0", "100001", "x", "-1"])))
@example(raw=dumps(GOOD_CALIBRATION).encode(), overrides=[], trials=None).via(
    "a calibration that validates")
@example(raw=dumps({**GOOD_CALIBRATION, "space": {"world.max_speed": {
    "low": 0.2, "high": 0.1}}}).encode(), overrides=[], trials=None).via("low above high")
@example(raw=dumps({**GOOD_CALIBRATION, "target": {"aaa.crash_free_fraction": {
    "value": 0.7, "weight": -1.0}}}).encode(), overrides=[], trials=None).via(
    "a negative weight")
def test_calibration_files(raw, overrides, trials):
    """``calibrate FILE --out DIR --set ... --trials N``, FILE a fuzzed calibration file:
    the same property (the search stopped where its first trial would start)."""
    from anticipate.calibration import search

    with workdir() as d, mock.patch.object(search.CalibrationRun, "__init__", _stop):
        (d / "c.toml").write_bytes(raw)
        (d / "base.toml").write_text(BASE, encoding="utf-8")
        argv = ["calibrate", "c.toml", "--out", "out", "--quiet", "--workers", "1"]
        argv += [a for o in overrides for a in ("--set", o)]
        argv += ["--trials", trials] if trials is not None else []
        check_command(d, argv)


# --------------------------------------------------------------- reproduce, longrun, monitor

def arg(valid: st.SearchStrategy[str], *invalid: str) -> st.SearchStrategy[str]:
    """A command-line argument: ``valid`` four times in six, else one of ``invalid`` or any
    text (a command takes several: most examples get one wrong, some none)."""
    pick = {"valid": valid, "invalid": st.sampled_from(invalid), "text": TEXT}
    return st.sampled_from(["valid"] * 4 + ["invalid", "text"]).flatmap(pick.__getitem__)


#: an integer argument: mostly in range, else at an edge, beyond 64 bits, or not an integer
INT_ARG = arg(st.integers(1, 30).map(str), "0", "-1", str(2**63), "1e3", "x", "", "10000001",
              "٣")
#: a schedule argument
SCHEDULE = arg(st.sampled_from(["white:10", "dark:5", "alternate:10",
                                "white:100,alternate:10", "white:3,dark:3"]),
               "alternate:0", "white:-1", "white", "dark:x", ":10", "white:10,", "white:1e3",
               "white:99999999999999999999", "alternate:10,white:5", "\u2028")


@FUZZ
@given(scale=arg(st.just("quick"), "paper", "smoke", "Quick", ""),
       runs=st.one_of(st.none(), INT_ARG),
       archs=st.one_of(st.none(), arg(st.sampled_from(["aaa", "aaa,reactive"]), ",", "",
                                      "lstm", "aaa,aaa", " aaa , reactive ")),
       seconds=st.one_of(st.none(), st.sampled_from(["0", "10", "-1", "nan", "inf", "x"])),
       overrides=OVERRIDES, force=st.booleans())
def test_reproduce_arguments(scale, runs, archs, seconds, overrides, force):
    """``reproduce --scale S --runs N --archs A --set ... --checkpoint-seconds S --out DIR``:
    the same property (stopped where the protocol would start)."""
    from anticipate.protocol import reproduce

    argv = ["reproduce", "--scale", scale, "--out", "out", "--quiet"]
    argv += ["--runs", runs] if runs is not None else []
    argv += ["--archs", archs] if archs is not None else []
    argv += ["--checkpoint-seconds", seconds] if seconds is not None else []
    argv += [a for o in overrides for a in ("--set", o)] + (["--force"] if force else [])
    with workdir() as d, mock.patch.object(reproduce, "reproduce", _stop):
        check_command(d, argv)


@pytest.fixture(scope="module")
def champions(tmp_path_factory) -> Path:
    """A folder of champion files, good and bad: ``aaa.npz`` (an AAA champion, its genome
    drawn, never evolved), ``reactive.npz``, ``cut.npz`` (the AAA one cut short), ``run/``
    (a run directory holding the AAA one), ``empty/``, ``fifo`` and ``text.npz``."""
    import numpy as np

    from anticipate import config, controllers
    from anticipate.protocol import runs

    d = tmp_path_factory.mktemp("champions")
    for arch in ("aaa", "reactive"):
        cfg = config.load_config("quick", overrides=[f"controller.arch={arch}"])
        genome = np.random.default_rng(1).uniform(-1, 1, controllers.get(arch).n_genes)
        runs.save_champion(d / f"{arch}.npz", runs.Champion(
            genome, arch, cfg, config.config_hash(cfg), np.zeros(3), 0.0, 1))
    data = (d / "aaa.npz").read_bytes()
    (d / "cut.npz").write_bytes(data[: len(data) // 2])
    (d / "run").mkdir()
    (d / "run" / "champion.npz").write_bytes(data)
    (d / "empty").mkdir()
    os.mkfifo(d / "fifo")
    (d / "text.npz").write_text("not an archive\n")
    return d


CHAMPION = st.sampled_from(["aaa.npz", "aaa.npz", "aaa.npz", "reactive.npz", "run", "cut.npz",
                            "empty", "fifo", "text.npz", "missing.npz", "/dev/zero"])


@FUZZ
@given(champion=CHAMPION, epochs=st.one_of(st.none(), INT_ARG), schedule=SCHEDULE,
       seed=st.one_of(st.none(), INT_ARG), frozen=st.booleans(),
       arch=st.one_of(st.none(), st.sampled_from(["aaa", "reactive", "lstm", ""])),
       force=st.booleans())
def test_longrun_arguments(champions, champion, epochs, schedule, seed, frozen, arch, force):
    """``longrun CHAMPION --epochs N --schedule S --seed K [--frozen] [--arch A] --out DIR``,
    CHAMPION good or bad (another architecture, cut short, a FIFO, a device, a directory):
    the same property (stopped where the long life would start)."""
    from anticipate.protocol import longlife

    path = champion if champion.startswith("/") else str(champions / champion)
    argv = ["longrun", path, "--schedule", schedule, "--out", "out", "--quiet"]
    argv += ["--epochs", epochs] if epochs is not None else []
    argv += ["--seed", seed] if seed is not None else []
    argv += ["--arch", arch] if arch is not None else []
    argv += ["--frozen"] if frozen else []
    argv += ["--force"] if force else []
    with workdir() as d, mock.patch.object(longlife, "longrun", _stop):
        check_command(d, argv)


@FUZZ
@given(champion=CHAMPION, epochs=st.one_of(st.none(), INT_ARG), schedule=SCHEDULE,
       every=st.one_of(st.none(), INT_ARG), seed=st.one_of(st.none(), INT_ARG),
       trace=st.one_of(st.none(), st.sampled_from(
           ["0", "0,5,10", "10,0", "5,5", "-1", "x", "", ",", "0,1e3", "999999999"]),
           st.lists(st.integers(0, 40), max_size=25).map(lambda e: ",".join(map(str, e)))),
       frozen=st.booleans(), arch=st.one_of(st.none(), st.sampled_from(["aaa", "lstm"])))
@example(champion="aaa.npz", epochs="10", schedule="white:10", every="3", seed="0",
         trace="0,5", frozen=False, arch=None).via("options that validate")
def test_monitor_options(champions, champion, epochs, schedule, every, seed, trace, frozen,
                         arch):
    """``monitor CHAMPION --epochs N --schedule S --every K --trace-epochs E,... --seed K
    [--frozen] [--arch A] --out DIR``: the same property (stopped where the monitored life
    would start)."""
    from anticipate.protocol import monitor

    path = champion if champion.startswith("/") else str(champions / champion)
    argv = ["monitor", path, "--schedule", schedule, "--out", "out", "--quiet"]
    for flag, value in (("--epochs", epochs), ("--every", every), ("--seed", seed),
                        ("--trace-epochs", trace), ("--arch", arch)):
        argv += [flag, value] if value is not None else []
    argv += ["--frozen"] if frozen else []
    with workdir() as d, mock.patch.object(monitor, "monitor", _stop):
        check_command(d, argv)
