"""Tracking a regularly moving object (paper §6): stay near a cylinder without touching it.

A cylinder of radius ``task.object_radius`` (0.0125 m, evorobotpy2's small cylinder) moves
at ``task.object_speed`` (m/s) along a regular path, the same in every epoch, from the same
point at the epoch's start (:func:`object_path`):

``shuttle``  back and forth along the arena's long axis at mid-height, between
             ``x = H / 2`` and ``x = W - H / 2`` (its turning points as far from the end
             walls as the path is from the side walls: 0.1 m in the paper's arena), starting
             at the left end, moving right;
``loop``     the ellipse centred in the arena with semi-axes ``W / 2 - H / 2`` along x and
             ``H / 4`` along y (0.20 x 0.05 m), counter-clockwise from its right end, at
             constant speed along the curve (arc-length parametrised).

The robot scores 1 for every step its body is within ``task.near`` of the cylinder's body
without touching it (a gap in (0, near]).  Touching it (a gap <= 0, tested after the move, as
for a wall) is a crash: the epoch ends, and scores 0 when ``task.crash_scores_zero``.

Sensing: the IR sensors see the cylinder through its own fitted curve
(``sensing.object_sensor``, ``sensors.CYLINDER_PARAMS``), or, with ``sensors.model =
"table"`` and a ``task.object_table_file``, through its sampled table; its readings are added
to the walls' and the sum clipped to 1, as EvoRobot does.  The cylinder has no colour.

Step order within a step t (1-based): sense with the cylinder where it was after step t - 1
(``path[t - 1]``, at its start for t = 1), move the robot, move the cylinder to ``path[t]``,
then the tests.  The cylinder's centre is kept in rows ``R_TX, R_TY`` (traces record it as
``target_x, target_y``).  Start poses are drawn as the target task's (streams 0-2), redrawn
while the robot's disc is within ``world.start_margin`` of the cylinder's.
"""

from __future__ import annotations

import numpy as np

from anticipate.sim import sensors
from anticipate.sim.codes import EV_CRASH, EV_NONE
from anticipate.sim.jit import helper, plain
from anticipate.sim.lanes import R_EVENT, R_SCORE, R_T, R_TH, R_TX, R_TY, R_X, R_Y, at, row
from anticipate.sim.math import like
from anticipate.sim.rng import counter, uniform
from anticipate.sim.sensing import object_sensor, object_table_sensor
from anticipate.sim.world import MAX_START_ATTEMPTS, start_pose
from anticipate.tasks.base import Task, TaskData, counted_fitness, dummy_table

PATHS = ("shuttle", "loop")
_LOOP_SAMPLES = 20_000  # points of the ellipse for its arc-length table


def path_geometry(width: float, height: float, path: str) -> tuple[float, ...]:
    """Shuttle: ``(x_left, x_right, y)``; loop: ``(cx, cy, a, b)`` (m)."""
    if path == "shuttle":
        return 0.5 * height, width - 0.5 * height, 0.5 * height
    if path == "loop":
        return 0.5 * width, 0.5 * height, 0.5 * width - 0.5 * height, 0.25 * height
    raise ValueError(f"task.path {path!r}: allowed: {', '.join(PATHS)}")


def object_path(width: float, height: float, path: str, speed: float, dt: float,
                steps: int) -> np.ndarray:
    """The cylinder's centre after t = 0 .. steps steps: float64 ``[steps + 1, 2]`` (m)."""
    s = speed * dt * np.arange(steps + 1, dtype=np.float64)  # distance travelled
    if path == "shuttle":
        x0, x1, y = path_geometry(width, height, path)
        length = x1 - x0
        u = np.mod(s, 2.0 * length) if length > 0 else np.zeros_like(s)
        x = x0 + np.where(u <= length, u, 2.0 * length - u)
        return np.stack([x, np.full_like(x, y)], axis=1)
    cx, cy, a, b = path_geometry(width, height, path)
    th = np.linspace(0.0, 2.0 * np.pi, _LOOP_SAMPLES + 1)
    seg = np.hypot(np.diff(a * np.cos(th)), np.diff(b * np.sin(th)))
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    phase = np.interp(np.mod(s, arc[-1]), arc, th)
    return np.stack([cx + a * np.cos(phase), cy + b * np.sin(phase)], axis=1)


def loop_perimeter(width: float, height: float) -> float:
    """The loop's length (m), as the arc-length table sums it."""
    cx, cy, a, b = path_geometry(width, height, "loop")
    th = np.linspace(0.0, 2.0 * np.pi, _LOOP_SAMPLES + 1)
    return float(np.hypot(np.diff(a * np.cos(th)), np.diff(b * np.sin(th))).sum())


@helper
def start(S, TS, k, key, ea, sc, tp, path):
    """Start pose, redrawn while the robot disc is within start_margin of the cylinder at
    its start; the cylinder at ``path[0]``."""
    ox, oy = path[0, 0], path[0, 1]
    reach = sc.radius + np.float64(tp[0]) + sc.start_margin
    for attempt in range(MAX_START_ATTEMPTS):
        x, y, th = start_pose(uniform(key, counter(ea, attempt, 0)),
                              uniform(key, counter(ea, attempt, 1)),
                              uniform(key, counter(ea, attempt, 2)),
                              sc.width, sc.height, sc.radius, sc.start_margin)
        if (x - ox) ** 2 + (y - oy) ** 2 > reach * reach:
            break
    row(S, R_X)[k] = x
    row(S, R_Y)[k] = y
    row(S, R_TH)[k] = th
    row(S, R_TX)[k] = ox
    row(S, R_TY)[k] = oy


@helper
def update(S, TS, n, w, tp, path):
    """Move the cylinder to ``path[t]``; touching it is a crash, a gap in (0, near] scores 1
    (not on a crash step)."""
    added = 0
    last = path.shape[0] - 1
    r_obj, near = tp[0], tp[1]
    reach = w.radius + r_obj
    far = reach + near
    for k in range(n):
        t = min(np.int64(S[at(R_T, k)]), last)  # idle lanes count on past the path's end
        x = S[at(R_X, k)]
        ox, oy = like(x, path[t, 0]), like(x, path[t, 1])
        dx, dy = x - ox, S[at(R_Y, k)] - oy
        d2 = dx * dx + dy * dy
        ev = S[at(R_EVENT, k)]
        touch = d2 <= reach * reach
        if touch:
            added += ev == EV_NONE
            ev = like(x, EV_CRASH)
        S[at(R_SCORE, k)] += like(x, 1.0) if (d2 <= far * far) & (ev != EV_CRASH) else like(x, 0.0)
        S[at(R_EVENT, k)] = ev
        S[at(R_TX, k)] = ox
        S[at(R_TY, k)] = oy
    return added


@helper
def sense(i, x, y, c, s, ox, oy, radius, tp):
    """The cylinder through its curve (``tp[2:6]``), times ``tp[6]``: 0 when its sampled
    table is used instead (``table_sense``)."""
    return tp[6] * object_sensor(i, x, y, c, s, ox, oy, radius, tp[0],
                                 (tp[2], tp[3], tp[4], tp[5]))


@plain
def table_sense(i, x, y, th, ox, oy, radius, tp, table, first, step):
    """The cylinder through its sampled table (when given), else 0."""
    if table.shape[0] <= 1:
        return 0.0
    return object_table_sensor(i, x, y, th, ox, oy, radius, np.float64(tp[0]), table, first,
                               step)


def prepare(params, real) -> TaskData:
    """``tp = (object_radius, near, *cylinder curve, curve on)``; the path of every step."""
    if params.path not in PATHS:
        raise ValueError(f"task.path {params.path!r}: allowed: {', '.join(PATHS)}")
    curve = tuple(params.object_curve or sensors.CYLINDER_PARAMS)
    use_table = params.sensor_model == "table" and params.object_table is not None
    table = (np.ascontiguousarray(params.object_table.values, dtype=np.float64) if use_table
             else dummy_table())
    tp = tuple(real(v) for v in (params.object_radius, params.near, *curve,
                                 0.0 if use_table else 1.0))
    path = object_path(params.arena_width, params.arena_height, params.path,
                       params.object_speed, params.time_step, params.epoch_steps)
    first = params.object_table.first_distance if use_table else 0.0
    step = params.object_table.distance_step if use_table else 0.0
    return TaskData(tp, path, 0, table, float(first), float(step))


TASK = Task(
    name="tracking", start=start, update=update, sense=sense, sees_object=True,
    prepare=prepare, fitness=counted_fitness, table_sense=table_sense,
    score="steps within task.near of the moving cylinder without touching it (0 after a "
          "crash if crash_scores_zero)",
    score_unit="steps", doc="stay near a cylinder moving along a regular path (paper §6)")
