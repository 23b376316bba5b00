"""A sensitivity map around a reading: each searched setting one step down and one step up.

A calibration points to a reading, one value for each setting of its ``[space]``.  Does the
headline hold only at that point, or around it?  :func:`study_text` writes a one-at-a-time
study file (:mod:`anticipate.studies.spec`) whose ``[set]`` is the calibration's ``[set]``
plus the reading, whose first ``[[variant]]`` is empty (the reading itself), and which then
moves each setting of ``[space]`` one step down and one step up, the others fixed::

    anticipate calibrate paper --sensitivity runs/calibrate-paper/best.toml \\
        --runs 30 --write sensitivity.toml
    anticipate study sensitivity.toml --out runs/sensitivity

Its summary draws the tornado (:mod:`anticipate.viz.tornado`), and the report's
``STUDY/sensitivity`` region tables it (:mod:`anticipate.report.sensitivity`).

The step rule (:func:`steps`) is a choice, written down here so the study file says what it
did.  A step is a sixth of the searched range, on the range's own scale:

* a log-scale setting is multiplied and divided by ``(high / low) ** (1 / 6)``;
* a linear one moves by ``± (high − low) / 6``;
* an integer setting is rounded, and moves by at least 1;
* a real is rounded to 3 significant digits (the study file reads well; the reading itself is
  kept exact in ``[set]``);
* a side that would leave ``[low, high]`` is clipped to the bound, and dropped (None) when
  the bound is the reading itself;
* a choice setting has no order: its "down" side is None, its "up" side the other choice (of
  more than two choices, every other one, as a tuple, one cell each).

So a calibration of K settings gives at most ``1 + 2 K`` cells (fewer by the clipped sides and
the choices).  The default seeds are fresh: they start after every seed the calibration used
(its top rung, then its confirmation), :func:`fresh_seed`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from anticipate import config as config_mod
from anticipate.calibration.spec import Calibration, Param
from anticipate.config import ConfigError
from anticipate.fmt import sig
from anticipate.studies import spec as study_spec

__all__ = ["STEPS", "check_loads", "fresh_seed", "reading_from_toml", "sides", "steps",
           "study_text"]

#: a step is this fraction of the searched range (on its own scale): a sixth
STEPS = 6
#: significant digits of a stepped real
DIGITS = 3


def _round(x: float) -> float:
    return float(f"{x:.{DIGITS}g}")


def steps(param: Param, value: Any) -> tuple[Any | None, Any | None]:
    """One step of ``param`` down and up from ``value`` (None: no such side), by the rule of
    the module docstring: × / ÷ ``(high/low)**(1/6)`` on a log scale, ± ``(high−low)/6``
    on a linear one, integers rounded and moved by at least 1, reals to 3 significant digits,
    clipped to ``[low, high]`` (None when that is ``value``); a choice: None down, the other
    choice up (more than two choices: the others, a tuple)."""
    if param.choices:
        others = tuple(c for c in param.choices if not _same(c, value))
        return None, (others[0] if len(others) == 1 else others) if others else None
    down, up = _unclipped(param, value)
    low, high = (int(param.low), int(param.high)) if param.integer else (param.low, param.high)
    down, up = max(down, low), min(up, high)
    return (None if _same(down, value) else down), (None if _same(up, value) else up)


def _unclipped(param: Param, value: Any) -> tuple[float | int, float | int]:
    """A range setting's steps from ``value``, rounded, before they are clipped to it."""
    if param.log:
        factor = (param.high / param.low) ** (1 / STEPS)
        down, up = value / factor, value * factor
    else:
        delta = (param.high - param.low) / STEPS
        down, up = value - delta, value + delta
    if param.integer:
        v = int(round(value))
        return min(int(round(down)), v - 1), max(int(round(up)), v + 1)
    return _round(down), _round(up)


def _same(a: Any, b: Any) -> bool:
    """Equal as settings: ``True`` is not ``1``, ``0.5`` is ``0.5``."""
    return type(a) is type(b) and a == b or (
        isinstance(a, (int, float)) and isinstance(b, (int, float))
        and not isinstance(a, bool) and not isinstance(b, bool) and a == b)


def sides(param: Param, value: Any) -> list[tuple[str, Any]]:
    """The cells of ``param`` around ``value``: ``("down", v)`` then ``("up", v)`` (each one
    there is), a choice's others each as ``("up", v)``."""
    down, up = steps(param, value)
    out = [] if down is None else [("down", down)]
    if isinstance(up, tuple):
        out += [("up", u) for u in up]
    elif up is not None:
        out.append(("up", up))
    return out


def fresh_seed(cal: Calibration) -> int:
    """The first seed the calibration did not use: after its top rung (or its ``runs``) and
    its confirmation's seeds."""
    return cal.racing.rungs[-1] + cal.confirm_runs + 1


def _check_reading(cal: Calibration, reading: Mapping[str, Any], src: str) -> dict[str, Any]:
    """The reading checked as the study's settings are, each value canonical, and every
    ``[space]`` setting given and inside its range."""
    out: dict[str, Any] = {}
    cfg = cal.study.config
    for key, v in reading.items():
        study_spec.check_key(key, src)
        cfg = study_spec.apply_settings(cfg, {key: v}, src)
        out[key] = study_spec.canonical_value(cfg, key)
    for p in cal.space:
        if p.key not in out:
            raise ConfigError(f"the reading lacks {p.key!r}", f"allowed: a value for every "
                              f"setting of {cal.path.name}'s [space] ({p.describe()})",
                              key=p.key, source=src)
        v = out[p.key]
        inside = (any(_same(v, c) for c in p.choices) if p.choices
                  else p.low <= v <= p.high)
        if not inside:
            raise ConfigError(f"the reading's {p.key} = {v!r} is outside [space]",
                              f"allowed: {p.describe()}", key=p.key, source=src)
    return out


def reading_from_toml(path: str | Path, cal: Calibration) -> dict[str, Any]:
    """The reading of a config layer of ``[section]`` tables of ``key = value`` (the
    ``best.toml`` that :func:`anticipate.calibration.report.best_toml` writes): every setting
    it holds, as ``{"section.key": value}``, checked against the calibration (each
    ``[space]`` setting there and inside its range).  A mistake is one ConfigError line."""
    src = str(path)
    text = config_mod.read_toml_text(path, "reading file",
                                     "the path of a readable TOML layer ([section] key = value, "
                                     "as a calibration's best.toml)")
    d = config_mod.parse_toml(text, src)
    flat: dict[str, Any] = {}
    for section, table in d.items():
        if not isinstance(table, Mapping) or section not in config_mod.SECTIONS:
            raise ConfigError(f"{section!r} is not a [section] of settings",
                              "allowed: [section] tables of key = value "
                              f"({', '.join(config_mod.SECTIONS)})", key=section, source=src)
        flat.update({f"{section}.{k}": v for k, v in table.items()})
    return _check_reading(cal, flat, src)


def _line(key: str, value: Any) -> str:
    return f"{config_mod.toml_value(key)} = {config_mod.toml_value(_plain(value))}"


def _plain(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _words(v: Any) -> str:
    """A value in a comment: a real to 3 significant digits."""
    return sig(v, DIGITS) if isinstance(v, float) else study_spec.format_value(v)


def study_text(cal: Calibration, reading: Mapping[str, Any], runs: int = 30,
               first_seed: int | None = None, name: str | None = None,
               source: str = "") -> str:
    """The one-at-a-time study around ``reading`` (``{"section.key": value}``, every
    ``[space]`` setting of ``cal``): ``cal``'s base, archs, ``long_epochs`` and ``switch``,
    no frozen control and no extended life, ``runs`` seeds from ``first_seed`` (default:
    :func:`fresh_seed`); ``[set]`` is ``cal``'s plus the reading; an empty first
    ``[[variant]]`` (the reading), then each ``[space]`` setting a step down and a step up
    (:func:`sides`), each with a comment naming the setting and the side.  ``source``:
    where the reading comes from (its file), named in the file's head.  It loads with
    :func:`anticipate.studies.spec.load_study`."""
    reading = _check_reading(cal, reading, source or "the reading")
    if not 1 <= runs <= study_spec.MAX_RUNS:
        raise ConfigError(f"invalid value for 'runs': {runs!r}",
                          f"allowed: {study_spec.STUDY_KEYS['runs']}", key="runs")
    seed = fresh_seed(cal) if first_seed is None else first_seed
    if not 1 <= seed <= study_spec.MAX_SEED - runs + 1:
        raise ConfigError(f"invalid value for 'first_seed': {seed!r}",
                          f"allowed: {study_spec.STUDY_KEYS['first_seed']}", key="first_seed")
    st = cal.study
    name = name or f"{cal.name}-sensitivity"
    space = {p.key for p in cal.space}
    settings = {**st.settings, **reading}
    lines = [
        f"# Sensitivity around a reading of {cal.path.name}: each searched setting one step down",
        "# and one step up, the others fixed; cell c00 is the reading itself"
        + (f" ({source})." if source else "."),
        f"# A step is a sixth of the searched range: × / ÷ (high/low)^(1/{STEPS}) on a log "
        "scale,",
        f"# ± (high − low)/{STEPS} on a linear one, integers by at least 1, clipped to the "
        "range;",
        "# a choice: the other choice (anticipate.calibration.sensitivity).",
        f"#   anticipate study {name}.toml --out runs/{name}",
        f"name = {config_mod.toml_value(name)}",
        f"base = {config_mod.toml_value(st.base)}",
        "archs = [" + ", ".join(config_mod.toml_value(a) for a in st.archs) + "]",
        f"runs = {runs}",
        f"first_seed = {seed}",
        f"long_epochs = {st.long_epochs}",
        f"switch = {st.switch}",
        "frozen_control = false",
        "extended_epochs = 0",
        "",
        "[set]                       # the calibration's [set], then the reading",
    ]
    for key, v in settings.items():
        mark = "  # searched" if key in space else ""
        lines.append(_line(key, v) + mark)
    lines += ["", "[[variant]]                 # c00: the reading"]
    for p in cal.space:
        at = reading[p.key]
        for side, v in sides(p, at):
            what = "the other choice" if p.choices else f"one step {side}"
            bound = "" if p.choices or v == _unclipped(p, at)[side == "up"] else " (clipped)"
            lines += ["", f"[[variant]]                 # {p.key}: {what}{bound}, from "
                          f"{_words(at)}", _line(p.key, v)]
    return "\n".join(lines) + "\n"


def check_loads(path: str | Path) -> int:
    """Load the written study file ``path`` as ``anticipate study`` would; its cell count."""
    return len(study_spec.load_study(path).cells)
