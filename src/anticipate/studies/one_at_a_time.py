"""One-at-a-time studies: a center cell, and cells that each move one setting away from it.

A study is *one at a time* when exactly one of its cells changes nothing (the center: the
empty first ``[[variant]]`` of the assumptions study, or of the sensitivity study around a
calibration's reading, :mod:`anticipate.calibration.sensitivity`) and it has other cells.  A
grid has no such cell (each of its cells sets every grid key), so it is not one.  The cells
that change the same setting (or the same few settings together, as the sensor table and its
file) form one :class:`Setting`, in the order they first appear.

Each cell of a setting is a step **down** or **up** from the center:

* a number below the center's value is down, above it up;
* a value without an order (a string, a boolean, several settings at once) is up: "the other
  choice", as :func:`anticipate.calibration.sensitivity.steps` writes it;
* the center's values are the study's ``[set]`` over its ``base`` preset, from ``cells.json``
  (:func:`center_values`); where they are not known (no cells.json), a setting's numbers are
  split by rank: the lower half down, the rest up (right for a step each side, which a
  sensitivity study has; a study whose tables are committed without cells.json and that moves
  a setting to one side only should keep its cells.json).

:func:`tornado` draws the tornado of such a study (:mod:`anticipate.viz.tornado`) for the
summary; the report's ``STUDY/sensitivity`` region reads the same settings.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anticipate import config as config_mod
from anticipate.files import read_input_text
from anticipate.protocol import stats
from anticipate.studies.spec import canonical_value, format_value
from anticipate.studies.tables import CELLS, StudyTables

__all__ = ["DOWN", "UP", "Setting", "Step", "center_cell", "center_values", "settings",
           "tornado"]

DOWN, UP = "down", "up"
#: the figure's file stem, under the study's figures/
TORNADO = "tornado"


@dataclass(frozen=True)
class Step:
    """One cell of a setting: its id, its side, and its value(s) in words."""

    cell: str
    side: str
    value: str


@dataclass(frozen=True)
class Setting:
    """The cells that move the same setting(s) from the center: the steps down first, each
    side in the order of its values (the farthest down first, the nearest up first)."""

    keys: tuple[str, ...]
    center: str  # the center's value(s) in words; "" when not known
    steps: tuple[Step, ...]
    order: bool = True  # numbers of one setting: down and up by value

    @property
    def name(self) -> str:
        return " + ".join(self.keys)

    def side(self, side: str) -> list[Step]:
        return [s for s in self.steps if s.side == side]

    def label(self) -> str:
        """The setting and its values: ``key: down 0.108; up 0.275 (center 0.172)``, or
        ``key = max (center mean)`` for a value without an order."""
        center = f" (center {self.center})" if self.center else ""
        if not self.order:
            return f"{self.name} = {'; '.join(s.value for s in self.steps)}{center}"
        parts = [f"{side} {', '.join(s.value for s in self.side(side))}"
                 for side in (DOWN, UP) if self.side(side)]
        return f"{self.name}: {'; '.join(parts)}{center}"


def center_cell(study: StudyTables) -> str | None:
    """The center of a one-at-a-time study: its one cell that changes nothing, when it has
    other cells; None for any other study (a grid, a single cell)."""
    empty = [c for c, o in study.cells if not o]
    return empty[0] if len(empty) == 1 and len(study.cells) > 1 else None


def _parse(v: Any) -> Any:
    """A value as results.csv writes it (text) or cells.json holds it, as a plain value."""
    if not isinstance(v, str):
        return v
    if v in ("true", "false"):
        return v == "true"
    for tp in (int, float):
        try:
            return tp(v)
        except ValueError:
            pass
    return v


def _words(v: Any) -> str:
    """A value as the tables write it; an empty string as ``""``."""
    return '""' if v == "" else format_value(v)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def center_values(out_dir: str | Path) -> dict[str, Any]:
    """The center's value of every setting a study's ``cells.json`` can tell: its ``[set]``,
    over the defaults of its ``base`` when that is a preset; empty without cells.json."""
    path = Path(out_dir) / CELLS
    if not path.is_file():
        return {}
    try:
        data = json.loads(read_input_text(path, "study cells file"))
    except (json.JSONDecodeError, OSError, UnicodeDecodeError):
        return {}  # read_study refuses such a file first, in one line
    if not isinstance(data, dict):
        return {}
    out: dict[str, Any] = {}
    base = data.get("base")
    if isinstance(base, str) and base in config_mod.PRESETS:
        cfg = config_mod.preset(base)
        keys = {k for c in data.get("cells", []) if isinstance(c, dict)
                for k in c.get("overrides", {})}
        for key in keys:
            try:
                out[key] = canonical_value(cfg, key)
            except (KeyError, ValueError):
                pass
    given = data.get("set")
    if isinstance(given, dict):
        out.update(given)
    return out


def settings(study: StudyTables, center: Mapping[str, Any] | None = None
             ) -> list[Setting] | None:
    """The settings of a one-at-a-time study (None: the study is not one), each with its
    steps by the rule of the module docstring; ``center``: the center's known values
    (:func:`center_values`)."""
    if center_cell(study) is None:
        return None
    center = dict(center or {})
    groups: dict[tuple[str, ...], list[tuple[str, dict]]] = {}
    for cell, overrides in study.cells:
        if overrides:
            groups.setdefault(tuple(overrides), []).append(
                (cell, {k: _parse(v) for k, v in overrides.items()}))
    out = []
    for keys, cells in groups.items():
        known = all(k in center for k in keys)
        c_text = ", ".join(_words(center[k]) for k in keys) if known else ""
        if len(keys) == 1 and all(_number(o[keys[0]]) for _, o in cells):
            key = keys[0]
            ordered = sorted(cells, key=lambda x: x[1][key])
            if known and _number(center[key]):
                sides = [DOWN if o[key] < center[key] else UP for _, o in ordered]
            else:  # by rank: the lower half down
                sides = [DOWN if i < len(ordered) // 2 else UP for i in range(len(ordered))]
            steps = [Step(cell, side, _words(o[key]))
                     for (cell, o), side in zip(ordered, sides, strict=True)]
        else:
            steps = [Step(cell, UP, ", ".join(_words(o[k]) for k in keys))
                     for cell, o in cells]
            out.append(Setting(keys, c_text, tuple(steps), order=False))
            continue
        out.append(Setting(keys, c_text, tuple(steps)))
    return out


# ------------------------------------------------------------------------------ the figure

def _panels(study: StudyTables, rows: Sequence[dict], found: Sequence[Setting],
            center: str) -> list:
    """One panel per architecture: AAA (and any but auto-teaching) its crash-free fraction
    beside the paper's 8 of 11; auto-teaching its mean crashes beside the paper's ~400 per
    1000 epochs."""
    from anticipate.viz.tornado import Bar, Panel

    by = {(r["cell"], r["arch"]): r for r in rows}
    epochs = study.long_epochs or stats.PAPER["long_life_epochs"]
    panels = []
    for arch in study.archs:
        if arch == "autoteaching":
            cols = ("crashes_mean", "crashes_mean_lo", "crashes_mean_hi")
            label = "auto-teaching: mean crashes per run (95 % bootstrap CI)"
            paper = stats.PAPER["autoteaching_crashes_per_1000_mean"] * epochs / 1000
            reference = (f"paper: auto-teaching ≈ {paper:g} crashes (§2.3)", paper)
            limits = None
        else:
            cols = ("crash_free_fraction", "crash_free_lo", "crash_free_hi")
            label = f"{'AAA' if arch == 'aaa' else arch}: crash-free fraction (95 % Wilson CI)"
            k, n = stats.PAPER["aaa_crash_free_runs"], stats.PAPER["n_runs"]
            reference = (f"paper: AAA {k} of {n} crash-free (§4.2)", k / n) \
                if arch == "aaa" else None
            limits = (-0.03, 1.03)
        mid = by.get((center, arch))
        if mid is None:
            continue
        bars = [[Bar(s.side, *(float(by[(s.cell, arch)][c]) for c in cols))
                 for s in setting.steps if (s.cell, arch) in by] for setting in found]
        panels.append(Panel(label, tuple(float(mid[c]) for c in cols), bars, reference,
                            limits))
    return panels


def _swing(panel, i: int) -> float:
    c = panel.center[0]
    moves = [abs(b.value - c) for b in panel.bars[i] if b.value == b.value]
    return max(moves, default=0.0) if c == c else 0.0


def tornado(study: StudyTables, rows: Sequence[dict], fig_dir: Path,
            center: Mapping[str, Any] | None = None) -> tuple[list[Path], list]:
    """The tornado of a one-at-a-time study (figures/tornado.png and .svg) and its caption,
    from the summary's ``rows``; nothing (and a stale one removed) for any other study.  The
    rows are ordered by how far the first panel's statistic moves, the farthest on top."""
    from anticipate.viz.tornado import Panel, plot_tornado

    mid = center_cell(study)
    found = settings(study, center) if mid is not None else None
    panels = _panels(study, rows, found, mid) if found else []
    if not panels:
        for ext in (".png", ".svg"):
            (fig_dir / f"{TORNADO}{ext}").unlink(missing_ok=True)
        return [], []
    order = sorted(range(len(found)), key=lambda i: -_swing(panels[0], i))
    panels = [Panel(p.label, p.center, [p.bars[i] for i in order], p.reference, p.limits)
              for p in panels]
    life = f", {study.long_epochs}-epoch lives" if study.long_epochs else ""
    written = plot_tornado(
        [found[i].label() for i in order], panels, fig_dir / TORNADO,
        title=f"Study {study.name}: one setting at a time around {mid}{life}, 95 % CIs")
    caption = (f"{fig_dir.name}/{TORNADO}.png",
               f"One setting at a time around the center ({mid}, the line; grey: its 95 % "
               "CI): per setting (rows, the one that moves the first panel most on top), a "
               "bar from the center to each cell that moves it, blue a step down, orange a "
               "step up (or another value of a setting without an order), with the cell's "
               "95 % CI; the dashed line is the paper's value.")
    return written, [caption]
