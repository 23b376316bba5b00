"""A monitored life's epochs drawn as GIF or MP4 frames (``anticipate animate``).

The life comes from the protocol (:func:`anticipate.protocol.monitor.animate` runs it:
:func:`~anticipate.protocol.monitor.monitored_life`, the epochs to show traced step by step,
the controller's watched rows replayed); this module only draws.  Each frame: the arena
(:mod:`anticipate.viz.drawing`, as the Gymnasium environment draws it) with the robot, its 8
IR rays coloured by their reading, its trail and the target; bars of the 4 inputs with the
model's prediction of each made one step before (AAA) and of the 2 motors with the
teacher's targets (auto-teaching); the weight norm over the life with the current step on
it.  Written by matplotlib's animation writers: Pillow for ``.gif``, ffmpeg for ``.mp4``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Protocol

import numpy as np

from anticipate import faults
from anticipate.sim import codes, sensors
from anticipate.sim.codes import COLOURS, DARK, EV_NONE
from anticipate.sim.traces import TRACE_FIELDS

__all__ = ["WRITERS", "AnimateError", "MonitoredLife", "frame_plan", "write_frames",
           "writer_for"]


class MonitoredLife(Protocol):
    """What the frames read of a monitored life (the figures import no protocol: the
    protocol's :class:`anticipate.protocol.monitor.MonitoredLife` is one)."""

    arch: str
    colour: np.ndarray            # int8 [epoch]: wall colour codes
    weight_norm: np.ndarray       # float64 [epoch]
    trace_epochs: np.ndarray      # int64 [trace]: the epochs traced step by step
    traces: np.ndarray            # float64 [trace, step, field]
    trace_fields: tuple[str, ...]

    @property
    def epochs(self) -> int: ...

#: output suffix -> matplotlib animation writer
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}


class AnimateError(ValueError):
    """An output the writers cannot make (wrong suffix, ffmpeg missing): one line."""


def writer_for(path: str | Path, fps: int):
    """The matplotlib writer of ``path``'s suffix; AnimateError naming what is missing."""
    from matplotlib import animation

    suffix = Path(path).suffix.lower()
    if suffix not in WRITERS:
        raise AnimateError(f"--out {path}: unknown suffix {suffix or '(none)'!r}; allowed: "
                           ".gif (Pillow) or .mp4 (ffmpeg)")
    name = WRITERS[suffix]
    if not animation.writers.is_available(name):
        if name == "ffmpeg":
            raise AnimateError(f"--out {path} needs ffmpeg, which is not installed (not on "
                               "PATH); install it (e.g. apt-get install ffmpeg), or write a .gif")
        raise AnimateError(f"--out {path} needs Pillow, which is not installed; "
                           "pip install pillow")
    return animation.writers[name](fps=fps)


def frame_plan(life: MonitoredLife, max_frames: int) -> list[tuple[int, int]]:
    """(trace, step index) of every frame: the steps of the traced epochs one after the other,
    every k-th so that there are at most ``max_frames`` (the last step of each always)."""
    f = TRACE_FIELDS.index("step")
    lengths = [int(np.isfinite(tr[:, f]).sum()) for tr in life.traces]
    stride = max(1, math.ceil(sum(lengths) / max_frames))
    plan = []
    for i, n in enumerate(lengths):
        steps = list(range(0, n, stride))
        if steps[-1] != n - 1:
            steps.append(n - 1)
        plan += [(i, t) for t in steps]
    return plan


def _figure(life: MonitoredLife, cfg, dpi: int, has_pred: bool, has_teacher: bool):
    """The frame's figure and its moving artists (see :func:`_freeze_static`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from anticipate.viz.drawing import draw_arena

    w = cfg.world
    fig = Figure(figsize=(8.0, 4.6), dpi=dpi)
    FigureCanvasAgg(fig)
    arena = fig.add_axes((0.01, 0.40, 0.98, 0.59))
    art = draw_arena(arena, w.arena_width, w.arena_height, w.robot_radius, w.target_radius)
    # bars: the 4 inputs (and their predictions), the 2 motors (and the teacher's targets)
    ax = fig.add_axes((0.06, 0.07, 0.42, 0.28))
    labels = ["left", "front", "right", "back", "motor L", "motor R"]
    bars = ax.bar(range(6), np.zeros(6), color=["tab:blue"] * 4 + ["tab:brown"] * 2)
    ax.set_xticks(range(6), labels, fontsize=7)
    ax.set_ylim(0, 1)
    ax.tick_params(labelsize=7)
    marks = (["predicted at t-1"] if has_pred else []) + (["teacher"] if has_teacher else [])
    ax.set_title("inputs s_t, motors" + (f" (black: {', '.join(marks)})" if marks else ""),
                 fontsize=8)
    (pred,) = ax.plot([], [], "_", color="black", markersize=22, markeredgewidth=2.5)
    # the weight norm over the life, the current step on it
    wax = fig.add_axes((0.58, 0.07, 0.40, 0.28))
    wax.plot(np.arange(life.epochs), life.weight_norm, color="0.4", linewidth=1.0)
    wax.set_title("||w||: at each epoch's end (grey), in this epoch (red)", fontsize=8)
    wax.tick_params(labelsize=7)
    wax.set_xlabel("epoch", fontsize=7, labelpad=1)
    lo, hi = wax.get_ylim()
    wn = life.traces[..., life.trace_fields.index("weight_norm")]
    wax.set_ylim(min(lo, np.nanmin(wn)), max(hi, np.nanmax(wn)))
    (now_line,) = wax.plot([], [], color="tab:red", linewidth=1.2)
    (now,) = wax.plot([], [], "o", color="tab:red", markersize=4)
    moving = [v for k, v in art.items() if k != "robot_radius"] + [*bars, pred, now, now_line]
    _freeze_static(fig, moving)
    return fig, dict(arena=art, bars=bars, pred=pred, now=now, now_line=now_line)


def _freeze_static(fig, moving: list) -> None:
    """Draw the figure once without its moving artists, keep that as the figure's background
    image and hide everything else: a frame then draws the moving artists only (the axes'
    ticks and text made 60 % of a frame's drawing, measured)."""
    for m in moving:
        m.set_visible(False)
    fig.canvas.draw()
    background = np.asarray(fig.canvas.buffer_rgba()).copy()
    for ax in fig.axes:
        for child in ax.get_children():
            child.set_visible(False)
    for m in moving:
        m.set_visible(True)
    fig.patch.set_visible(False)
    fig.figimage(background, origin="upper", zorder=-10)


def write_frames(life: MonitoredLife, cfg, plan: list[tuple[int, int]], out: str | Path,
                 writer, dpi: int = 72) -> None:
    """Draw the frames of ``plan`` (:func:`frame_plan`) of a monitored ``life`` (its traces
    and watched rows; ``cfg`` its champion's config) with ``writer`` (:func:`writer_for`) into
    ``out``, written whole or not at all (a partial file is removed)."""
    from anticipate.viz.drawing import update_arena

    out = Path(out)
    f = {name: i for i, name in enumerate(life.trace_fields)}
    has_pred = all(f"predicted_in{i}" in f for i in range(4))
    has_teacher = all(f"teacher_out{m}" in f for m in range(2))
    fig, a = _figure(life, cfg, dpi, has_pred, has_teacher)
    sens = cfg.sensors
    curve = tuple(sens.curve_params) or sensors.CURVE_PARAMS
    steps = cfg.world.epoch_steps
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with writer.saving(fig, str(tmp), dpi=dpi):
            for i, t in plan:
                tr, ep = life.traces[i], int(life.trace_epochs[i])
                r = tr[t]
                colour = COLOURS[int(life.colour[ep])]
                reach = curve[1] * (sens.dark_factor if life.colour[ep] == DARK else 1.0)
                event = int(r[f["event"]])
                what = ("" if event == EV_NONE else
                        "  " + codes.EVENTS[event].upper())
                update_arena(a["arena"], r[f["x"]], r[f["y"]], r[f["th"]], r[f["target_x"]],
                             r[f["target_y"]], r[[f[f"r{k}"] for k in range(8)]], colour,
                             tr[: t + 1, f["x"]], tr[: t + 1, f["y"]], reach,
                             f"{life.arch}  epoch {ep}  step {t + 1:3d}  {colour} walls{what}")
                vals = [*r[[f[f"in{k}"] for k in range(4)]], r[f["out0"]], r[f["out1"]]]
                for bar, v in zip(a["bars"], vals, strict=True):
                    bar.set_height(v)
                xs, ys = [], []
                if has_pred and t > 0:  # the prediction made at the step before, of this one
                    xs, ys = list(range(4)), list(tr[t - 1, [f[f"predicted_in{k}"]
                                                             for k in range(4)]])
                if has_teacher:
                    xs += [4, 5]
                    ys += list(r[[f["teacher_out0"], f["teacher_out1"]]])
                a["pred"].set_data(xs, ys)
                x = ep + np.arange(t + 1) / steps  # the current epoch on the life's axis
                a["now_line"].set_data(x, tr[: t + 1, f["weight_norm"]])
                a["now"].set_data([x[-1]], [r[f["weight_norm"]]])
                writer.grab_frame()
        faults.at("write", out)  # a test's full disk or kill, before the rename
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
