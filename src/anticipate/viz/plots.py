"""The paper's figures, drawn from plain arrays (no simulation import).

=========================  ====================================================================
function                   figure of the paper
=========================  ====================================================================
plot_online_fitness        Fig. 1-left, 4-left: best and mean fitness per generation, 11 runs
plot_lifetime_bars         Fig. 1-right, 2, 4-right: per epoch, step of target (+) or crash (-)
plot_crash_rate            Fig. 5: crash rate per window of epochs in adaptation scenarios
plot_trajectories          Fig. 6: trajectories in the arena, dark walls thick, white thin
=========================  ====================================================================

A study's own figures are in :mod:`anticipate.viz.study_figures`.

Each function writes ``stem.png`` and ``stem.svg`` and returns their paths, in the style of
:mod:`anticipate.viz.style` (no pyplot; a PNG is ``figsize * style.DPI`` pixels).

Codes: wall colour ``DARK = 0``, ``WHITE = 1``; outcome ``TIMEOUT = 0``, ``TARGET = 1``,
``CRASH = 2`` (:mod:`anticipate.sim.codes`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle

from anticipate.sim.codes import CRASH, DARK, TARGET, WHITE
from anticipate.viz.style import (
    CRASH_COLOUR,
    DARK_GREY,
    TARGET_COLOUR,
    WALL_CMAP,
    figure,
    save_figure,
)

__all__ = [
    "plot_crash_rate",
    "plot_lifetime_bars",
    "plot_online_fitness",
    "plot_trajectories",
]

MAX_LINES = 4000  # above this many epochs, lifetime bars are binned (envelope per bin)



def _runs_by_gen(name: str, arr) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] == 0 or a.shape[0] == 0:
        raise ValueError(
            f"{name} must be array[run, generation] with data, got shape {np.shape(arr)}")
    return a


def plot_online_fitness(
    curves: Mapping[str, Mapping[str, np.ndarray]],
    stem,
    paper_plateau: float | None = 2500,
    *,
    band: str = "minmax",
    title: str = "On-line fitness during evolution",
    figsize: tuple[float, float] = (7.0, 3.5),
) -> list[Path]:
    """Fig. 1-left / 4-left: best and mean fitness per generation, mean over runs.

    ``curves[arch] = {"best": array[run, gen], "mean": array[run, gen]}``, the best and the
    mean fitness of each generation of each run. For each architecture: the mean over runs of
    the best (solid) and of the mean (dotted), with a band over runs, ``band="minmax"`` (min to
    max) or ``"sd"`` (±1 standard deviation); a dashed line at the paper's plateau (§2.2,
    ``None`` for none).
    """
    if not curves:
        raise ValueError("curves is empty")
    if band not in ("minmax", "sd"):
        raise ValueError(f"band must be 'minmax' or 'sd', got {band!r}")
    fig = figure(figsize)
    ax = fig.add_subplot()
    palette = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (arch, c) in enumerate(curves.items()):
        colour = palette[i % len(palette)]
        for key, style, label in (("best", "-", "best"), ("mean", ":", "population mean")):
            if key not in c:
                raise ValueError(f"curves[{arch!r}] has no {key!r} array")
            a = _runs_by_gen(f"curves[{arch!r}][{key!r}]", c[key])
            gens = np.arange(a.shape[1])
            m = a.mean(axis=0)
            if band == "minmax":
                lo, hi = a.min(axis=0), a.max(axis=0)
            else:
                sd = a.std(axis=0)
                lo, hi = m - sd, m + sd
            ax.fill_between(gens, lo, hi, color=colour, alpha=0.15 if key == "best" else 0.08,
                            linewidth=0)
            ax.plot(gens, m, style, color=colour, lw=1.6,
                    label=f"{arch}: {label} (mean of {a.shape[0]} runs)")
    if paper_plateau is not None:
        ax.axhline(paper_plateau, ls="--", color="0.35", lw=1.0,
                   label=f"paper's plateau ≈ {paper_plateau:g} (§2.2)")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (Σ over epochs of T − t, steps)")
    band_text = "min–max" if band == "minmax" else "±1 sd"
    ax.set_title(f"{title} (bands: {band_text} over runs)", fontsize="medium")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small", loc="lower right")
    return save_figure(fig, stem)


def _lifetime_values(outcome, step) -> np.ndarray:
    """Signed bar height per epoch: +step on target, -step on crash, 0 on timeout."""
    out = np.asarray(outcome).ravel()
    st = np.asarray(step, dtype=float).ravel()
    if out.shape != st.shape:
        raise ValueError(
            f"outcome and step must have the same length, got {out.shape} and {st.shape}")
    return np.where(out == TARGET, st, np.where(out == CRASH, -st, 0.0))


def _envelope(values: np.ndarray, max_lines: int):
    """Bin the epochs so that at most ``max_lines`` bins remain (width 1 when n <= max_lines).

    Per bin: x centre, highest positive bar, lowest negative bar (what overdrawn bars at that
    pixel would show), and the fraction of the bin's epochs with a positive / negative bar.
    """
    n = values.size
    width = max(1, math.ceil(n / max_lines))
    starts = np.arange(0, n, width)
    ends = np.minimum(starts + width, n)
    lengths = ends - starts
    pos = np.maximum.reduceat(np.maximum(values, 0.0), starts)
    neg = np.minimum.reduceat(np.minimum(values, 0.0), starts)
    pos_frac = np.add.reduceat((values > 0).astype(float), starts) / lengths
    neg_frac = np.add.reduceat((values < 0).astype(float), starts) / lengths
    return (starts + ends - 1) / 2.0, pos, neg, pos_frac, neg_frac, width


def _bars(ax, values: np.ndarray, x0: int) -> int:
    """Draw the signed bars of ``values`` (epochs x0, x0+1, ...) on ``ax``; return bin width.

    Binned bars are shaded by how many epochs of the bin had that outcome (alpha 0.2 for a
    lone one, opaque from 40 %), so that the density of crashes stays visible.
    """
    n = values.size
    if n <= 200:
        x = x0 + np.arange(n)
        ax.bar(x, np.maximum(values, 0), width=0.8, color=TARGET_COLOUR, linewidth=0)
        ax.bar(x, np.minimum(values, 0), width=0.8, color=CRASH_COLOUR, linewidth=0)
        return 1
    x, pos, neg, pos_frac, neg_frac, width = _envelope(values, MAX_LINES)
    x = x + x0
    for heights, frac, colour in ((pos, pos_frac, TARGET_COLOUR), (neg, neg_frac, CRASH_COLOUR)):
        keep = heights != 0
        segs = np.zeros((int(keep.sum()), 2, 2))
        segs[:, 0, 0] = segs[:, 1, 0] = x[keep]
        segs[:, 1, 1] = heights[keep]
        rgba = np.tile(to_rgba(colour), (segs.shape[0], 1))
        if width > 1:
            rgba[:, 3] = np.clip(0.2 + 2.0 * frac[keep], 0.0, 1.0)
        lines = LineCollection(segs, colors=rgba, linewidths=0.6)
        lines.set_rasterized(width > 1)  # keeps the SVG of a 50,000-epoch life small
        ax.add_collection(lines)
    return width


def _colour_strip(ax, colour: np.ndarray, x0: float) -> None:
    n = colour.size
    ax.imshow(colour[None, :].astype(float), cmap=WALL_CMAP, vmin=DARK, vmax=WHITE,
              aspect="auto", interpolation="antialiased", interpolation_stage="rgba",
              extent=(x0 - 0.5, x0 + n - 0.5, 0, 1))
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_edgecolor("black")
        spine.set_linewidth(0.8)


def plot_lifetime_bars(
    outcome,
    step,
    colour,
    stem,
    title: str = "Long life",
    zoom: int | None = 50,
    *,
    epoch_steps: int = 500,
    figsize: tuple[float, float] = (8.0, 3.5),
) -> list[Path]:
    """Fig. 1-right / 2 / 4-right: the outcome of every epoch of one long life.

    ``outcome[epoch]`` (TIMEOUT/TARGET/CRASH), ``step[epoch]`` (1-based step at which the epoch
    ended), ``colour[epoch]`` (DARK/WHITE). A positive bar is the step at which the target was
    reached (the smaller the better), a negative bar minus the crash step; timeouts draw
    nothing (§2.3). A strip under each panel shows the wall colour (dark grey / white). A
    second panel zooms on the first ``zoom`` epochs (Fig. 2-right; ``None`` or 0: no zoom).
    Above :data:`MAX_LINES` epochs the bars are binned to the envelope of each bin (its
    highest target bar and deepest crash bar), which is what overdrawn bars would show, so a
    50,000-epoch life draws a few thousand lines, not 50,000 patches; each binned bar is
    shaded by the fraction of the bin's epochs with that outcome, so crash density shows.
    """
    values = _lifetime_values(outcome, step)
    col = np.asarray(colour).ravel()
    if col.shape != values.shape:
        raise ValueError(f"colour must have one value per epoch ({values.size}), got {col.shape}")
    n = values.size
    if n == 0:
        raise ValueError("no epochs to plot")
    zoom = int(min(zoom, n)) if zoom else 0
    panels = [(0, n, f"all {n} epochs")]
    if zoom:
        panels.append((0, zoom, f"first {zoom} epochs"))

    fig = figure(figsize)
    grid = fig.add_gridspec(2, len(panels), height_ratios=(12, 1),
                            width_ratios=(2, 1)[: len(panels)])
    limit = max(float(np.abs(values).max()), 1.0)
    limit = max(limit, float(epoch_steps)) if epoch_steps else limit
    first_ax = None
    for j, (a, b, label) in enumerate(panels):
        ax = fig.add_subplot(grid[0, j], sharey=first_ax)
        strip = fig.add_subplot(grid[1, j], sharex=ax)
        first_ax = first_ax or ax
        width = _bars(ax, values[a:b], a)
        ax.axhline(0, color="black", lw=0.6)
        ax.set_xlim(a - 0.5, b - 0.5)
        ax.set_ylim(-limit * 1.05, limit * 1.05)
        ax.tick_params(labelbottom=False)
        ax.grid(axis="y", alpha=0.3)
        binned = f", bins of {width} epochs" if width > 1 else ""
        ax.set_title(f"{label}{binned}", fontsize="small")
        _colour_strip(strip, col[a:b], a)
        strip.set_xlabel("epoch")
        if j == 0:
            ax.set_ylabel("target step (+) / crash step (−)")
            strip.set_ylabel("wall", rotation=0, ha="right", va="center", fontsize="small")
    n_target = int((np.asarray(outcome).ravel() == TARGET).sum())
    n_crash = int((np.asarray(outcome).ravel() == CRASH).sum())
    handles = [
        Patch(color=TARGET_COLOUR, label=f"target reached at step t ({n_target})"),
        Patch(color=CRASH_COLOUR, label=f"crash at step t, drawn −t ({n_crash})"),
        Patch(facecolor=DARK_GREY, edgecolor="black", label="dark walls"),
        Patch(facecolor="white", edgecolor="black", label="white walls"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize="x-small",
               frameon=False)
    fig.suptitle(title, fontsize="medium")
    return save_figure(fig, stem)


def plot_crash_rate(
    rates: Mapping[str, np.ndarray],
    window: int,
    stem,
    *,
    n_epochs: int | None = None,
    title: str = "Crash rate over a long life",
    figsize: tuple[float, float] = (7.0, 3.5),
    bands: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    switch: int | None = None,
) -> list[Path]:
    """Fig. 5: crash rate per window of ``window`` epochs, one step line per scenario.

    ``rates[scenario]`` is :func:`anticipate.protocol.stats.crash_rate` output (fraction of the
    epochs of each window that ended in a crash, mean over runs). ``n_epochs`` clips the last
    window when it is shorter than ``window``. ``bands[scenario]``: ``(lo, hi)`` per window,
    shaded in the line's colour (a confidence band); ``switch``: a dashed line at that epoch.
    """
    if not rates:
        raise ValueError("rates is empty")
    if window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    fig = figure(figsize)
    ax = fig.add_subplot()
    right = 0
    for name, r in rates.items():
        r = np.asarray(r, dtype=float).ravel()
        edges = np.arange(r.size + 1, dtype=float) * window
        if n_epochs is not None:
            edges[-1] = min(edges[-1], n_epochs)
        right = max(right, edges[-1])
        line = ax.stairs(r, edges, label=str(name), lw=1.6, baseline=None)
        if bands and name in bands:
            lo, hi = (np.asarray(b, dtype=float).ravel() for b in bands[name])
            ax.stairs(hi, edges, baseline=lo, fill=True, alpha=0.2, lw=0,
                      color=line.get_edgecolor())
    if switch is not None:
        ax.axvline(switch, color="0.3", ls="--", lw=1.0)
    ax.set_xlim(0, right)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("epoch")
    ax.set_ylabel(f"crash rate (crashes / epoch, windows of {window})")
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return save_figure(fig, stem)


def _trajectory_panel(ax, trajs: Sequence[Mapping], arena: tuple[float, float], title: str,
                      object_radius: float = 0.0125) -> None:
    w, h = arena
    ax.add_patch(Rectangle((0, 0), w, h, fill=False, edgecolor="black", lw=1.2))
    palette = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, t in enumerate(trajs):
        x = np.asarray(t["x"], dtype=float).ravel()
        y = np.asarray(t["y"], dtype=float).ravel()
        if x.shape != y.shape or x.size == 0:
            raise ValueError(f"trajectory {i}: x and y must be non-empty and of the same length")
        dark = int(t.get("colour", WHITE)) == DARK
        c = palette[i % len(palette)]
        ax.plot(x, y, color=c, lw=2.6 if dark else 0.9, solid_capstyle="round")
        ax.plot(x[0], y[0], "o", ms=4.5, mfc="white", mec="black", mew=1.0, zorder=3)
        if t.get("crashed", False):
            ax.plot(x[-1], y[-1], "x", ms=9, mew=2.2, color="red", zorder=4)
        if "object_x" in t:  # a moving object (the tracking task): its path and last place
            ox = np.asarray(t["object_x"], dtype=float).ravel()
            oy = np.asarray(t["object_y"], dtype=float).ravel()
            ax.plot(ox, oy, ":", color=c, lw=0.9, zorder=2)
            if ox.size:
                ax.add_patch(Circle((ox[-1], oy[-1]), object_radius, facecolor="none",
                                    edgecolor=c, lw=1.0, zorder=2))
    ax.set_xlim(-0.01 * w, 1.01 * w)
    ax.set_ylim(-0.03 * h, 1.03 * h)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize="small")


def plot_trajectories(
    trajs: Sequence[Mapping] | Mapping[str, Sequence[Mapping]],
    stem,
    title: str = "Trajectories",
    *,
    arena: tuple[float, float] = (0.6, 0.2),
    columns: int | None = None,
    width: float = 7.0,
    object_radius: float = 0.0125,
) -> list[Path]:
    """Fig. 6: trajectories in the arena, to scale (equal aspect, metres).

    ``trajs`` is a list of trajectories (one panel) or a mapping panel title -> list (panels
    side by side, e.g. ``{"first epoch": [...], "after 100 epochs in white": [...]}``). A
    trajectory is a dict with ``x``, ``y`` (arrays of robot centre positions, m), ``colour``
    (DARK/WHITE wall colour; dark walls are drawn thick, white thin), ``crashed`` (a red
    cross at the end point) and an optional ``label``. Start points are hollow circles;
    trajectory ``i`` has the same line colour in every panel, so the same start point is
    easy to follow. ``columns`` panels per row (default: all in one row); the figure is
    ``width`` inches wide and as tall as the arenas need.  A trajectory with ``object_x``,
    ``object_y`` (a moving object's centre at each step, the tracking task) has that path
    drawn dotted in its colour and the object, a circle of ``object_radius`` (m), where it
    was at the last step.
    """
    if isinstance(trajs, Mapping):
        panels = [(str(k), list(v)) for k, v in trajs.items()]
    else:
        panels = [("", list(trajs))]
    if not panels:
        raise ValueError("no trajectories to plot")
    ncols = columns or len(panels)
    nrows = math.ceil(len(panels) / ncols)
    panel_h = (width / ncols) * arena[1] / arena[0]
    figsize = (width, nrows * (0.85 * panel_h + 0.6) + 0.6)
    fig = figure(figsize)
    for k, (name, items) in enumerate(panels):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        _trajectory_panel(ax, items, arena, name, object_radius)
    handles = [
        Line2D([], [], color="0.2", lw=2.6, label="dark walls"),
        Line2D([], [], color="0.2", lw=0.9, label="white walls"),
        Line2D([], [], ls="", marker="o", ms=4.5, mfc="white", mec="black", label="start"),
        Line2D([], [], ls="", marker="x", ms=9, mew=2.2, color="red", label="crash"),
    ]
    palette = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    seen: set[str] = set()
    for _, items in panels:
        for i, t in enumerate(items):
            label = t.get("label")
            if label and label not in seen:
                seen.add(label)
                handles.append(Line2D([], [], color=palette[i % len(palette)], lw=1.5, label=label))
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 6),
               fontsize="x-small", frameon=False)
    if title:
        fig.suptitle(title, fontsize="medium")
    return save_figure(fig, stem)


# --------------------------------------------------------------------- many-run studies (§4)
