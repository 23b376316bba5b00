"""A study's figures (``anticipate study``'s summary), drawn from plain arrays as
:mod:`anticipate.viz.plots` draws the paper's, and saved the same way (``stem.png`` and
``stem.svg``).

=========================  ====================================================================
function                   figure
=========================  ====================================================================
plot_study_forest          crash-free fraction and median crashes per cell, with CIs
plot_crash_distribution    crashes per run per cell and architecture, a strip plot
=========================  ====================================================================
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, NullFormatter

from anticipate.viz.style import figure, save_figure

__all__ = ["plot_crash_distribution", "plot_study_forest"]

_STUDY_MARKERS = ("o", "s", "D", "^", "v", "P", "X")
_LABEL_WIDTH = 42  # characters per line of a cell's label


def _cell_rows(labels: Sequence[str]) -> tuple[list[str], float]:
    """Wrapped labels and the height (inches) their rows need."""
    wrapped = [textwrap.fill(str(s), _LABEL_WIDTH, break_on_hyphens=False) for s in labels]
    lines = sum(max(1, w.count("\n") + 1) for w in wrapped)
    return wrapped, max(0.45 * len(wrapped), 0.22 * lines)


def _arch_offsets(n_arch: int) -> np.ndarray:
    """Vertical offsets of the architectures inside a cell's row (within ±0.25; the y axis
    points down, so the first architecture is on top)."""
    return np.zeros(1) if n_arch == 1 else np.linspace(-0.25, 0.25, n_arch)


def _figure(labels: Sequence[str], data: Mapping, name: str, width: float,
            ) -> tuple[Figure, list[str], list[str]]:
    """A study figure's start: ``data`` (by architecture) and ``labels`` checked, the figure
    sized for the wrapped cell labels, the colour cycle."""
    if not data:
        raise ValueError(f"{name} is empty")
    if len(labels) == 0:
        raise ValueError("no cells to plot")
    wrapped, rows_h = _cell_rows(labels)
    fig = figure((width, 1.5 + rows_h))
    return fig, wrapped, matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]


def _stripe_rows(ax, n: int) -> None:
    for i in range(n):
        if i % 2:
            ax.axhspan(i - 0.5, i + 0.5, color="0.94", zorder=0, linewidth=0)
    ax.set_ylim(n - 0.5, -0.5)  # first cell at the top


def _crash_axis(ax, max_crashes: float | None, largest: float) -> None:
    ax.set_xscale("symlog", linthresh=1.0, linscale=0.6)
    right = max_crashes if max_crashes else max(largest, 1.0)
    ax.set_xlim(-0.15, right * 1.6)
    # ticks as plain numbers (0, 1, 10, 100, 1000): the log scale's 10^k labels are mathtext,
    # whose parser cost a study's summary 0.65 s of its 1.6 s
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(axis="x", alpha=0.3)


def _triple(name: str, arr, n: int) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.shape != (3, n):
        raise ValueError(f"{name} must be array[3, {n}] (value, lo, hi per cell), "
                         f"got shape {np.shape(arr)}")
    return a


def plot_study_forest(
    labels: Sequence[str],
    per_arch: Mapping[str, Mapping[str, np.ndarray]],
    stem,
    *,
    paper_crash_free: tuple[str, float] | None = None,
    max_crashes: float | None = None,
    title: str = "Crash-free fraction and median crashes per cell",
    width: float = 9.0,
) -> list[Path]:
    """A forest plot of a study: one row per cell, one marker per architecture.

    ``labels[i]``: cell ``i``'s label (its overrides in words; wrapped), top to bottom.
    ``per_arch[arch] = {"crash_free": array[3, n_cells], "crashes": array[3, n_cells]}``:
    per cell the fraction of runs crash-free with its CI (rows: value, lo, hi), and the median
    crashes per run with its CI; NaN where a cell has no runs or no CI. Left panel: the
    fraction (0..1), with a dashed line at ``paper_crash_free = (label, fraction)`` (the
    paper's AAA: 8 of 11); right panel: the median, on a symlog axis (linear below 1 crash,
    logarithmic above: crashes span 0..1000) up to ``max_crashes`` (the life's epochs).
    """
    fig, wrapped, palette = _figure(labels, per_arch, "per_arch", width)
    n = len(labels)
    ax_f, ax_m = fig.subplots(1, 2, sharey=True, width_ratios=(1, 1))
    offsets = _arch_offsets(len(per_arch))
    y0 = np.arange(n, dtype=float)
    handles = []
    largest = 0.0
    for j, (arch, d) in enumerate(per_arch.items()):
        for key in ("crash_free", "crashes"):
            if key not in d:
                raise ValueError(f"per_arch[{arch!r}] has no {key!r} array")
        frac = _triple(f"per_arch[{arch!r}]['crash_free']", d["crash_free"], n)
        med = _triple(f"per_arch[{arch!r}]['crashes']", d["crashes"], n)
        colour, marker = palette[j % len(palette)], _STUDY_MARKERS[j % len(_STUDY_MARKERS)]
        y = y0 + offsets[j]
        for ax, (v, lo, hi) in ((ax_f, frac), (ax_m, med)):
            ax.hlines(y, lo, hi, color=colour, lw=1.6, zorder=2)
            ax.plot(v, y, ls="", marker=marker, ms=5.5, color=colour, mec="black", mew=0.5,
                    zorder=3)
        finite = med[np.isfinite(med)]
        largest = max(largest, float(finite.max()) if finite.size else 0.0)
        handles.append(Line2D([], [], color=colour, marker=marker, mec="black", mew=0.5,
                              lw=1.6, label=str(arch)))
    for ax in (ax_f, ax_m):
        _stripe_rows(ax, n)
    ax_f.set_yticks(y0, wrapped, fontsize="x-small")
    ax_f.set_xlim(-0.03, 1.03)
    ax_f.grid(axis="x", alpha=0.3)
    ax_f.set_xlabel("fraction of runs crash-free (95 % Wilson CI)", fontsize="small")
    if paper_crash_free is not None:
        text, value = paper_crash_free
        ax_f.axvline(value, ls="--", color="0.35", lw=1.0, zorder=1)
        handles.append(Line2D([], [], ls="--", color="0.35", lw=1.0, label=str(text)))
    _crash_axis(ax_m, max_crashes, largest)
    ax_m.set_xlabel("median crashes per run (95 % bootstrap CI; symlog)", fontsize="small")
    ax_m.tick_params(labelleft=False)
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5),
               fontsize="x-small", frameon=False)
    fig.suptitle(title, fontsize="medium")
    return save_figure(fig, stem)


def _spread(n: int) -> np.ndarray:
    """``n`` deterministic offsets in [-0.5, 0.5), evenly filled (golden-ratio sequence): a
    strip plot's jitter without a random generator."""
    return (np.arange(n) * 0.6180339887498949) % 1.0 - 0.5


def plot_crash_distribution(
    labels: Sequence[str],
    crashes: Mapping[str, Sequence[np.ndarray]],
    stem,
    *,
    max_crashes: float | None = None,
    title: str = "Crashes per run, per cell and architecture",
    width: float = 9.0,
) -> list[Path]:
    """A strip plot of a study's crashes per run: one row per cell, the runs of each
    architecture as points (spread vertically inside the row, deterministic), a bar at
    their median, the number of runs at 0 written beside them (they overlap), the x axis
    symlog (0 stays visible; 1..1000 logarithmic).

    ``labels[i]``: cell ``i``'s label, top to bottom; ``crashes[arch][i]``: the crashes of
    each run of ``arch`` in cell ``i`` (an empty array: no runs there). ``max_crashes``: the
    right end of the axis (the life's epochs); the legend counts the runs drawn.
    """
    fig, wrapped, palette = _figure(labels, crashes, "crashes", width)
    n = len(labels)
    ax = fig.add_subplot()
    offsets = _arch_offsets(len(crashes))
    band = 0.4 / max(len(crashes), 1)  # height of an architecture's strip
    handles = []
    largest = 0.0
    for j, (arch, per_cell) in enumerate(crashes.items()):
        if len(per_cell) != n:
            raise ValueError(f"crashes[{arch!r}] must have one array per cell ({n}), "
                             f"got {len(per_cell)}")
        colour, marker = palette[j % len(palette)], _STUDY_MARKERS[j % len(_STUDY_MARKERS)]
        total = 0
        for i, values in enumerate(per_cell):
            v = np.asarray(values, dtype=float).ravel()
            if v.size == 0:
                continue
            total += v.size
            largest = max(largest, float(v.max()))
            y = i + offsets[j] + band * _spread(v.size)
            ax.plot(np.sort(v), y, ls="", marker=marker, ms=3.2, color=colour, alpha=0.6,
                    mew=0, zorder=2)
            ax.plot([np.median(v)] * 2, [i + offsets[j] - band * 0.7, i + offsets[j] + band * 0.7],
                    color="black", lw=1.8, zorder=3)
            zeros = int((v == 0).sum())
            if zeros:  # the crash-free runs overlap at 0: say how many
                ax.text(0.18, i + offsets[j], f"{zeros} at 0", color=colour, fontsize=6,
                        ha="left", va="center", zorder=4)
        handles.append(Line2D([], [], ls="", marker=marker, ms=5, color=colour,
                              label=f"{arch} ({total} runs)"))
    handles.append(Line2D([], [], color="black", lw=1.8, label="median"))
    _stripe_rows(ax, n)
    ax.set_yticks(np.arange(n), wrapped, fontsize="x-small")
    _crash_axis(ax, max_crashes, largest)
    ax.set_xlabel("crashes per run (symlog: linear below 1, logarithmic above)",
                  fontsize="small")
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5),
               fontsize="x-small", frameon=False)
    fig.suptitle(title, fontsize="medium")
    return save_figure(fig, stem)
