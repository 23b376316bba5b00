"""The figures of ``anticipate monitor``: a life seen weight by weight.

=========================  ====================================================================
function                   figure
=========================  ====================================================================
plot_weight_heatmap        every weight over the life, grouped by block; wall colours and
                           crashes along the top
plot_block_drift           per block, the distance of its weights from the genome's, wall
                           colour behind
plot_error_crashes         the epoch's mean learning error, crashes marked
plot_traces                per trace epoch, actual inputs against the predictions made one step
                           before (AAA), motors against the teacher (auto-teaching)
=========================  ====================================================================

In the style of :mod:`anticipate.viz.style`, as the paper's figures (PNG only: a heat map of
50,000 records is no SVG).  Takes a
:class:`anticipate.protocol.monitor.MonitoredLife`.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from anticipate.sim.codes import CRASH, DARK, WHITE
from anticipate.viz.style import CRASH_COLOUR, WALL_CMAP, figure, save_png

__all__ = ["plot_block_drift", "plot_error_crashes", "plot_monitor", "plot_traces",
           "plot_weight_heatmap"]

_INPUTS = ("left", "front", "right", "back")  # the pair means, paper §4.1


def _wall_background(ax, colour: np.ndarray, alpha: float = 0.18) -> None:
    """The wall colour of every epoch behind a plot: grey for dark walls, none for white."""
    ax.imshow(colour[None, :].astype(float), cmap=WALL_CMAP, vmin=DARK, vmax=WHITE,
              aspect="auto", interpolation="nearest", alpha=alpha, zorder=0,
              extent=(-0.5, colour.size - 0.5, *ax.get_ylim()))


def _strip(ax, colour: np.ndarray, outcome: np.ndarray) -> None:
    """A strip of wall colours with the crashes as red ticks."""
    ax.imshow(colour[None, :].astype(float), cmap=WALL_CMAP, vmin=DARK, vmax=WHITE,
              aspect="auto", interpolation="nearest", extent=(-0.5, colour.size - 0.5, 0, 1))
    crash = np.flatnonzero(outcome == CRASH)
    if crash.size:
        ax.vlines(crash, 0.0, 1.0, colors=CRASH_COLOUR, linewidth=0.8)
    ax.set_yticks([])
    ax.set_xlim(-0.5, colour.size - 0.5)


def _title(life) -> str:
    mode = "learning" if life.learning else "learning frozen"
    crashes = int((life.outcome == CRASH).sum())
    return (f"{life.arch}: {life.epochs} epochs, {life.schedule}, {mode}; "
            f"{crashes} crashes")


def plot_weight_heatmap(life, path: Path) -> Path:
    """Every weight at every record (left) and its change from the genome (right), genes
    grouped by block (rows), records along x; the wall colours and the crashes (red) in a
    strip on top of each."""
    w = life.weights.T  # [gene, record]
    d = w - life.genome[:, None]
    fig = figure((11, 5.2))
    gs = fig.add_gridspec(2, 4, height_ratios=(0.06, 1), width_ratios=(1, 0.025, 1, 0.025))
    # records at the end of epochs every-1, 2 every-1, ...: one column each, placed at its epoch
    edges = np.concatenate([[-0.5], life.record + 0.5])
    for col, (values, label) in enumerate(((w, "weight"), (d, "weight - genome's"))):
        top = fig.add_subplot(gs[0, 2 * col])
        ax = fig.add_subplot(gs[1, 2 * col], sharex=top)
        cax = fig.add_subplot(gs[1, 2 * col + 1])
        _strip(top, life.colour, life.outcome)
        top.tick_params(labelbottom=False)
        top.set_title(label, fontsize=9)
        vmax = float(np.quantile(np.abs(values), 0.99)) or 1.0
        im = ax.pcolormesh(edges, np.arange(w.shape[0] + 1) - 0.5, values, cmap="RdBu_r",
                           vmin=-vmax, vmax=vmax, rasterized=True)
        for b in life.blocks:
            ax.axhline(b.start - 0.5, color="black", linewidth=0.8)
        ax.set_yticks([(b.start + b.stop - 1) / 2 for b in life.blocks],
                      [f"{b.name}\n({b.size})" for b in life.blocks], fontsize=8)
        ax.set_ylim(life.blocks[-1].stop - 0.5, -0.5)
        ax.set_xlabel("epoch")
        fig.colorbar(im, cax=cax)
    fig.suptitle(_title(life) + " (strips: wall colour, red: crashes)", fontsize=9)
    return save_png(fig, path)


def plot_block_drift(life, blocks: dict[str, np.ndarray], path: Path) -> Path:
    """Per block, the distance ``||w_B - g_B|| / sqrt(n_B)`` (root-mean-square change of a
    weight) from the genome's weights, over the life; dark-wall epochs shaded, crashes red.
    ``blocks``: the monitor's block table (:func:`anticipate.protocol.monitor.block_table`)."""
    t = blocks
    fig = figure((9, 3.8))
    ax = fig.add_subplot()
    x = np.concatenate([[-1], life.record])
    top = 0.0
    for b in life.blocks:
        y = np.concatenate([[0.0], t[f"{b.name}_drift"] / np.sqrt(b.size)])
        ax.plot(x, y, linewidth=1.3, label=f"{b.name} ({b.size} weights)")
        top = max(top, float(y.max()))
    top = top * 1.08 or 1.0
    ax.set_xlim(-0.5, life.epochs - 0.5)
    ax.set_ylim(0, top)
    _wall_background(ax, life.colour)
    crash = np.flatnonzero(life.outcome == CRASH)
    if crash.size:
        ax.plot(crash, np.full(crash.size, 0.015 * top), "|", color=CRASH_COLOUR, markersize=6,
                label="crash")
    ax.set_xlabel("epoch (grey: dark walls)", labelpad=1)
    ax.set_ylabel("RMS distance from the genome")
    ax.set_title(_title(life), fontsize=9)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=6,
              frameon=False)
    return save_png(fig, path)


def plot_error_crashes(life, path: Path) -> Path:
    """The mean learning error of every epoch (AAA: prediction error; auto-teaching: distance
    to the teacher), crashes as red dots, dark-wall epochs shaded."""
    fig = figure((9, 3.6))
    ax = fig.add_subplot()
    e = np.arange(life.epochs)
    ax.plot(e, life.error, color="0.15", linewidth=0.7, label="mean error of the epoch")
    crash = life.outcome == CRASH
    ax.plot(e[crash], life.error[crash], "o", color=CRASH_COLOUR, markersize=3, label="crash")
    hi = float(np.quantile(life.error, 0.995)) * 1.15 or 1.0
    ax.set_xlim(-0.5, life.epochs - 0.5)
    ax.set_ylim(0, max(hi, float(life.error.max()) * 1.02 if life.epochs < 2000 else hi))
    _wall_background(ax, life.colour)
    ax.set_xlabel("epoch (grey: dark walls)")
    ax.set_ylabel("learning error")
    ax.set_title(_title(life), fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    return save_png(fig, path)


def plot_traces(life, path: Path) -> Path:
    """One row a trace epoch: the 4 inputs over the epoch's steps, with the prediction of
    each made at the step before (dashed), where the controller makes one; then the motors
    (and the teacher's targets, dashed, where it has one)."""
    f = {n: i for i, n in enumerate(life.trace_fields)}
    n_tr = life.trace_epochs.size
    # watched rows without a kernel value to pair with (e.g. predicted hidden units): a panel
    others = [n for n in life.trace_fields[f["event"] + 1:]  # after the kernel's fields
              if not n.startswith(("predicted_in", "teacher_out"))]
    cols = 5 + bool(others)
    fig = figure((11 + 2.2 * bool(others), 1.9 * n_tr + 0.6))
    axes = fig.subplots(n_tr, cols, squeeze=False, sharex="row")
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
    for row, (ep, tr) in enumerate(zip(life.trace_epochs, life.traces, strict=True)):
        ok = np.isfinite(tr[:, f["step"]])
        t = tr[ok, f["step"]]
        wall = "dark" if life.colour[ep] == DARK else "white"
        for i in range(4):
            ax = axes[row, i]
            ax.plot(t, tr[ok, f[f"in{i}"]], color=colours[i], linewidth=1.0, label="actual")
            name = f"predicted_in{i}"
            if name in f:  # the prediction made at step t-1 is about step t
                ax.plot(t[1:], tr[ok, f[name]][:-1], color="black", linewidth=0.9,
                        linestyle="--", label="predicted")
                err = tr[ok, f[f"in{i}"]][1:] - tr[ok, f[name]][:-1]
                ax.text(0.98, 0.95, f"RMS err {np.sqrt(np.mean(err ** 2)):.3f}",
                        transform=ax.transAxes, ha="right", va="top", fontsize=7)
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(f"epoch {ep} ({wall}): input {_INPUTS[i]}", fontsize=8)
            if row == n_tr - 1:
                ax.set_xlabel("step")
        ax = axes[row, 4]
        for m, c in ((0, "tab:brown"), (1, "tab:cyan")):
            ax.plot(t, tr[ok, f[f"out{m}"]], color=c, linewidth=1.0, label=f"motor {m}")
            if f"teacher_out{m}" in f:
                ax.plot(t, tr[ok, f[f"teacher_out{m}"]], color=c, linewidth=0.9,
                        linestyle="--", label=f"teacher {m}")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"epoch {ep}: motors", fontsize=8)
        if row == 0:
            axes[0, 0].legend(fontsize=7, loc="lower left")
            ax.legend(fontsize=6, loc="lower left", ncol=2)
        if row == n_tr - 1:
            ax.set_xlabel("step")
        if others:
            ax = axes[row, 5]
            for name in others:
                ax.plot(t, tr[ok, f[name]], linewidth=0.9, label=name)
            ax.set_title(f"epoch {ep}: other watched rows", fontsize=8)
            if row == 0:
                ax.legend(fontsize=6, loc="lower left", ncol=2)
            if row == n_tr - 1:
                ax.set_xlabel("step")
    fig.suptitle(_title(life), fontsize=9)
    return save_png(fig, path)


def plot_monitor(life, blocks: dict[str, np.ndarray], out: Path) -> list[Path]:
    """All the figures of a monitored life into ``out``; the trace figure only with traces.
    ``blocks``: its block table (:func:`anticipate.protocol.monitor.block_table`)."""
    out.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context({"font.size": 8}):
        paths = [plot_weight_heatmap(life, out / "monitor_weights.png"),
                 plot_block_drift(life, blocks, out / "monitor_drift.png"),
                 plot_error_crashes(life, out / "monitor_error.png")]
        if life.trace_epochs.size:
            paths.append(plot_traces(life, out / "monitor_traces.png"))
    return paths
