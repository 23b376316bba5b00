"""The arena drawn with matplotlib: the Gymnasium environment's ``render`` and
``anticipate animate`` draw with the same two functions (no Gymnasium needed here).

:func:`draw_arena` puts the walls (in the wall colour), the floor, the target, the trail, the 8
IR rays and the robot on an axes; :func:`update_arena` moves them to a pose.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from anticipate.sim import sensors

__all__ = ["RENDER_BORDER", "draw_arena", "update_arena"]

RENDER_BORDER = 0.01  # m of frame drawn around the arena


def draw_arena(ax, width: float, height: float, robot_radius: float,
               target_radius: float, border: float = RENDER_BORDER) -> dict[str, Any]:
    """The arena on ``ax``: walls, floor, target, trail, the 8 IR rays, the robot and a text
    line; returns the artists :func:`update_arena` moves (the environment's ``render`` and
    ``anticipate animate`` draw with these two)."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Rectangle

    b = border
    ax.set_xlim(-b, width + b)
    ax.set_ylim(-b, height + b)
    ax.set_aspect("equal")
    ax.set_axis_off()
    # the walls: the frame around the arena in the wall colour; the floor inside, to scale
    walls = Rectangle((-b, -b), width + 2 * b, height + 2 * b,
                      facecolor="#222222", edgecolor="none", zorder=0)
    ax.add_patch(walls)
    floor = Rectangle((0.0, 0.0), width, height, facecolor="#d9d4c7",
                      edgecolor="#555555", linewidth=0.8, zorder=1)
    ax.add_patch(floor)
    target = Circle((0.0, 0.0), target_radius, facecolor="#b8e6b8",
                    edgecolor="#1a7f1a", linestyle="--", linewidth=1.5, zorder=2)
    ax.add_patch(target)
    (trail,) = ax.plot([], [], color="#4a6fa5", linewidth=1, alpha=0.7, zorder=3)
    rays_range = LineCollection([], colors="#bbbbbb", linewidths=0.8, zorder=4)
    rays = LineCollection([], cmap="autumn_r", linewidths=2.5, zorder=5)
    rays.set_clim(0.0, 1.0)
    for c in (rays_range, rays):
        ax.add_collection(c)
        c.set_clip_path(floor)  # a ray ends at the wall
    body = Circle((0.0, 0.0), robot_radius, facecolor="#5b8bd0", edgecolor="#1f3f73",
                  linewidth=1.5, alpha=0.9, zorder=6)
    ax.add_patch(body)
    (heading,) = ax.plot([], [], color="white", linewidth=2.5, zorder=7)
    text = ax.text(0.004, height - 0.004, "", fontsize=8, va="top", ha="left",
                   family="monospace", zorder=8)
    return dict(walls=walls, floor=floor, target=target, trail=trail, rays_range=rays_range,
                rays=rays, body=body, heading=heading, text=text, robot_radius=robot_radius)


def update_arena(a: dict[str, Any], x: float, y: float, th: float, tx: float, ty: float,
                 raw, colour: str, trail_x, trail_y, reach: float, text: str = "") -> None:
    """Move the artists of :func:`draw_arena`: the robot at (x, y) heading ``th``, the target,
    the trail, the walls' colour and the 8 IR rays from the rim, grey to ``reach`` (the range
    at which a wall still reads > 0) and coloured by the reading ``raw[i]`` in [0, 1] (yellow
    to red) over a length in proportion to it."""
    radius = a["robot_radius"]
    a["walls"].set_facecolor("#222222" if colour == "dark" else "#ffffff")
    a["target"].center = (tx, ty)
    a["trail"].set_data(trail_x, trail_y)
    a["body"].center = (x, y)
    c, s = math.cos(th), math.sin(th)
    a["heading"].set_data([x, x + radius * c], [y, y + radius * s])
    full, seen = [], []
    for i in range(8):
        ang = th + float(sensors.SENSOR_ANGLES[i])
        dx, dy = math.cos(ang), math.sin(ang)
        px, py = x + radius * dx, y + radius * dy
        full.append([(px, py), (px + reach * dx, py + reach * dy)])
        r = float(raw[i]) * reach
        seen.append([(px, py), (px + r * dx, py + r * dy)])
    a["rays_range"].set_segments(full)
    a["rays"].set_segments(seen)
    a["rays"].set_array(np.asarray(raw, dtype=float))
    a["text"].set_text(text)
