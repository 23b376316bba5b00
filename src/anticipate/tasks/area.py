"""The area swept (paper §5): visit as many cells of the arena as possible.

The arena is cut into square cells of side ``task.cell_size`` (0.02 m: 30 x 10 cells in the
paper's 0.60 x 0.20 m arena; the last column or row is narrower when the side is not a
multiple).  An epoch lasts ``world.epoch_steps`` steps (there is no target); its score is
the number of distinct cells the robot *centre* visited, its start cell included, each
counted once however often it is revisited.  A crash ends the epoch, like a wall in the
paper's task; with ``task.crash_scores_zero`` (default) it scores 0, else the cells visited
until then.

The start pose is the target task's first draw (streams 0-2 of attempt 0), so the two tasks
start their epochs in the same places.

Visited cells are a bit-set per lane in the task state ``TS`` (word ``c // 64``, bit
``c % 64`` of cell ``c = ix * ny + iy``), counted in row ``R_SCORE`` as bits are set.  The
update is a short scalar loop over the lanes (a bit-set test-and-set does not vectorise,
and it is a few integer operations beside a step's hundreds of floating-point ones).
"""

from __future__ import annotations

import math

import numpy as np

from anticipate.sim.jit import helper
from anticipate.sim.lanes import LANES, R_SCORE, R_TH, R_TX, R_TY, R_X, R_Y, row
from anticipate.sim.rng import counter, uniform
from anticipate.sim.world import start_pose
from anticipate.tasks.base import Task, TaskData, counted_fitness, dummy_path, dummy_table


def grid(width: float, height: float, cell_size: float) -> tuple[int, int]:
    """Cells along x and y: ``ceil(side / cell_size)`` (a side within 1e-9 of a multiple
    counts as the multiple, so 0.60 / 0.02 is 30 cells, not 31)."""
    return (max(1, math.ceil(width / cell_size - 1e-9)),
            max(1, math.ceil(height / cell_size - 1e-9)))


@helper
def cell_of(x, y, inv_cell, nx, ny):
    """Cell index ``ix * ny + iy`` of a point (clamped into the grid)."""
    ix = min(max(np.int64(x * inv_cell), 0), nx - 1)
    iy = min(max(np.int64(y * inv_cell), 0), ny - 1)
    return ix * ny + iy


@helper
def visit(TS, k, x, y, inv_cell, nx, ny):
    """Mark the cell of (x, y) visited by lane k; 1 when it was new, else 0."""
    c = cell_of(x, y, inv_cell, nx, ny)
    j = (c >> 6) * LANES + k
    bit = np.int64(1) << (c & 63)
    old = TS[j]
    TS[j] = old | bit
    return 1 if (old & bit) == 0 else 0


@helper
def start(S, TS, k, key, ea, sc, tp, path):
    """Start pose (the target task's first draw), no target, no cell visited but the
    start cell."""
    x, y, th = start_pose(uniform(key, counter(ea, 0, 0)), uniform(key, counter(ea, 0, 1)),
                          uniform(key, counter(ea, 0, 2)),
                          sc.width, sc.height, sc.radius, sc.start_margin)
    row(S, R_X)[k] = x
    row(S, R_Y)[k] = y
    row(S, R_TH)[k] = th
    row(S, R_TX)[k] = np.nan
    row(S, R_TY)[k] = np.nan
    for j in range(TS.size // LANES):
        TS[j * LANES + k] = 0
    inv_cell, nx, ny = tp[0], np.int64(tp[1]), np.int64(tp[2])
    row(S, R_SCORE)[k] = visit(TS, k, row(S, R_X)[k], row(S, R_Y)[k], inv_cell, nx, ny)


@helper
def update(S, TS, n, w, tp, path):
    """The cell of every robot's new centre."""
    inv_cell, nx, ny = tp[0], np.int64(tp[1]), np.int64(tp[2])
    xs, ys, score = row(S, R_X), row(S, R_Y), row(S, R_SCORE)
    for k in range(n):
        score[k] += visit(TS, k, xs[k], ys[k], inv_cell, nx, ny)
    return 0


@helper
def sense(i, x, y, c, s, ox, oy, radius, tp):
    """Nothing to see but the walls."""
    return x * 0.0


def prepare(params, real) -> TaskData:
    """``tp = (1 / cell_size, nx, ny)``; ``ceil(nx * ny / 64)`` words a lane."""
    nx, ny = grid(params.arena_width, params.arena_height, params.cell_size)
    return TaskData((real(1.0 / params.cell_size), real(nx), real(ny)), dummy_path(),
                    -(-(nx * ny) // 64), dummy_table())


TASK = Task(
    name="area", start=start, update=update, sense=sense, sees_object=False,
    prepare=prepare, fitness=counted_fitness,
    score="distinct cells the robot centre visited (0 after a crash if crash_scores_zero)",
    score_unit="cells", doc="sweep the arena: distinct cells visited (paper §5)")
