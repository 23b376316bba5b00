"""A tornado plot: how far one step of each setting, down and up, moves a statistic.

The figure of a one-at-a-time study around a center (a calibration's reading, the defaults):
one row per setting, one panel per statistic (an architecture's crash-free fraction, its mean
crashes...).  In a row, a bar runs from the center's value to the value of each cell that
moves the setting, blue for a step down and orange for a step up, with that cell's 95 % CI
as whiskers; a solid line marks the center's value, a grey band its CI, and a dashed line the
paper's value.  Drawn from plain numbers as :mod:`anticipate.viz.study_figures` draws its
figures, and saved the same way (``stem.png`` and ``stem.svg``, :mod:`anticipate.viz.style`).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from anticipate.viz.style import figure, save_figure

__all__ = ["SIDE_COLOURS", "Bar", "Panel", "plot_tornado"]

#: the colour of a step down and of a step up
SIDE_COLOURS = {"down": "tab:blue", "up": "tab:orange"}
_CENTER = "0.15"
_REFERENCE = "0.35"
_LABEL_WIDTH = 46  # characters per line of a row's label
_HALF = 0.38  # the part of a row's height a side's bars share


@dataclass(frozen=True)
class Bar:
    """One cell of a row: its side (``"down"`` or ``"up"``), the statistic there with its
    95 % CI (NaN: no value)."""

    side: str
    value: float
    lo: float = math.nan
    hi: float = math.nan


@dataclass(frozen=True)
class Panel:
    """One statistic: its name (the x label), the center's value with its CI, per row the
    bars of its cells, the paper's ``(label, value)`` (None: no line), the x limits."""

    label: str
    center: tuple[float, float, float]
    bars: Sequence[Sequence[Bar]]
    reference: tuple[str, float] | None = None
    limits: tuple[float, float] | None = None


def _finite(x: float) -> bool:
    return x is not None and math.isfinite(x)


def _offsets(bars: Sequence[Bar]) -> list[float]:
    """Each bar's offset inside its row: the steps down above the row's middle, the steps up
    below it (the y axis points down), several on one side stacked."""
    out = []
    count = {s: sum(b.side == s for b in bars) for s in SIDE_COLOURS}
    seen = dict.fromkeys(SIDE_COLOURS, 0)
    for b in bars:
        side = b.side if b.side in SIDE_COLOURS else "up"
        h = _HALF / max(count[side], 1)
        sign = -1 if side == "down" else 1
        out.append(sign * (0.03 + h * (seen[side] + 0.5)))
        seen[side] += 1
    return out


def _height(bars: Sequence[Bar]) -> float:
    most = max([sum(b.side == s for b in bars) for s in SIDE_COLOURS] + [1])
    return 0.8 * _HALF / most


def plot_tornado(labels: Sequence[str], panels: Sequence[Panel], stem, *,
                 title: str = "One step of each setting, down and up",
                 width: float | None = None) -> list[Path]:
    """The tornado plot (see the module docstring): ``labels[i]`` names row ``i`` (the
    setting and its values; wrapped), top to bottom; each panel's ``bars[i]`` are the cells
    of row ``i``.  Returns the paths written."""
    if not panels:
        raise ValueError("no statistic to plot")
    n = len(labels)
    if n == 0:
        raise ValueError("no settings to plot")
    for p in panels:
        if len(p.bars) != n:
            raise ValueError(f"panel {p.label!r} has {len(p.bars)} rows of bars, not {n}")
    wrapped = [textwrap.fill(str(s), _LABEL_WIDTH, break_on_hyphens=False) for s in labels]
    lines = sum(w.count("\n") + 1 for w in wrapped)
    fig = figure((width or 3.0 + 3.4 * len(panels), 1.7 + max(0.5 * n, 0.2 * lines)))
    axes = fig.subplots(1, len(panels), sharey=True, squeeze=False)[0]
    references = []
    for ax, p in zip(axes, panels, strict=True):
        c, c_lo, c_hi = p.center
        for i in range(n):
            if i % 2:
                ax.axhspan(i - 0.5, i + 0.5, color="0.95", zorder=0, linewidth=0)
        if _finite(c_lo) and _finite(c_hi):
            ax.axvspan(c_lo, c_hi, color="0.86", zorder=0.5, linewidth=0)
        if _finite(c):
            ax.axvline(c, color=_CENTER, lw=1.3, zorder=1)
        for i, bars in enumerate(p.bars):
            h = _height(bars)
            for b, dy in zip(bars, _offsets(bars), strict=True):
                if not _finite(b.value):
                    continue
                colour = SIDE_COLOURS.get(b.side, SIDE_COLOURS["up"])
                y = i + dy
                start = c if _finite(c) else b.value
                ax.barh(y, b.value - start, left=start, height=h, color=colour, alpha=0.55,
                        edgecolor=colour, lw=0.8, zorder=2)
                if _finite(b.lo) and _finite(b.hi):
                    ax.errorbar(b.value, y, xerr=[[b.value - b.lo], [b.hi - b.value]],
                                fmt="none", ecolor="black", elinewidth=0.9, capsize=2.2,
                                zorder=3)
                ax.plot(b.value, y, ls="", marker="o", ms=3.6, color=colour, mec="black",
                        mew=0.5, zorder=4)
        if p.reference is not None:
            text, value = p.reference
            ax.axvline(value, ls="--", color=_REFERENCE, lw=1.0, zorder=1.5)
            references.append(Line2D([], [], ls="--", color=_REFERENCE, lw=1.0,
                                     label=str(text)))
        if p.limits is not None:
            ax.set_xlim(*p.limits)
        ax.set_ylim(n - 0.5, -0.5)  # the first row at the top
        ax.grid(axis="x", alpha=0.3)
        ax.set_xlabel(p.label, fontsize="small")
        ax.tick_params(axis="x", labelsize="x-small")
    axes[0].set_yticks(range(n), wrapped, fontsize="x-small")
    for ax in axes[1:]:
        ax.tick_params(labelleft=False)
    handles = [Patch(color=SIDE_COLOURS["down"], alpha=0.55, label="one step down"),
               Patch(color=SIDE_COLOURS["up"], alpha=0.55,
                     label="one step up (or the other value)"),
               Line2D([], [], color="black", marker="|", ls="", ms=8, label="95 % CI"),
               Line2D([], [], color=_CENTER, lw=1.3, label="the center (grey: its 95 % CI)"),
               *references]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 3),
               fontsize="x-small", frameon=False)
    fig.suptitle(title, fontsize="medium")
    return save_figure(fig, stem)
