"""A new task from outside the package: what an epoch asks of the robot, and its score.

The task here, ``middle``, scores an epoch by the steps the robot centre spends in the
middle third of the arena's length (0 after a crash).  A task is three small compiled
functions the kernel binds into its loop (``start``, ``update``, ``sense``) plus two Python
ones (``prepare``: its scalars for the kernel; ``fitness``: the epoch fitness from the
kernel's outputs); ``tasks.register`` makes ``task.kind = "middle"`` valid.  The kernel
compiles itself for the new task on first use (10-60 s the first time, then cached).

    python examples/extend_task.py --generations 2 --out /tmp/middle
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import anticipate
from anticipate import tasks
from anticipate.sim.jit import helper
from anticipate.sim.lanes import R_SCORE, R_TH, R_TX, R_TY, R_X, R_Y, row
from anticipate.sim.math import like
from anticipate.sim.rng import counter, uniform
from anticipate.sim.world import start_pose
from anticipate.tasks.base import Task, TaskData, counted_fitness, dummy_path, dummy_table


@helper
def start(S, TS, k, key, ea, sc, tp, path):
    """Lane k's start pose at absolute epoch ``ea``: three uniforms keyed by (life key,
    epoch, attempt 0, stream); no target (the rows are NaN), score 0."""
    x, y, th = start_pose(uniform(key, counter(ea, 0, 0)), uniform(key, counter(ea, 0, 1)),
                          uniform(key, counter(ea, 0, 2)),
                          sc.width, sc.height, sc.radius, sc.start_margin)
    row(S, R_X)[k] = x
    row(S, R_Y)[k] = y
    row(S, R_TH)[k] = th
    row(S, R_TX)[k] = np.nan
    row(S, R_TY)[k] = np.nan


@helper
def update(S, TS, n, w, tp, path):
    """After every move: a step in the middle third scores 1.  No event of its own (a crash
    is the kernel's), so it returns 0 new events."""
    lo, hi = tp[0], tp[1]
    zero, one = like(S, 0.0), like(S, 1.0)
    xs, score = row(S, R_X), row(S, R_SCORE)
    for k in range(n):  # a SIMD loop over the lanes
        score[k] += one if (xs[k] >= lo and xs[k] <= hi) else zero
    return 0


@helper
def sense(i, x, y, c, s, ox, oy, radius, tp):
    """Nothing to see but the walls."""
    return x * 0.0


def prepare(params, real) -> TaskData:
    """The task's scalars, in the kernel's float type: the middle third's x bounds (m)."""
    w = params.arena_width
    return TaskData((real(w / 3), real(2 * w / 3)), dummy_path(), 0, dummy_table())


TASK = tasks.register(Task(
    name="middle", start=start, update=update, sense=sense, sees_object=False,
    prepare=prepare, fitness=counted_fitness,  # the score, 0 after a crash
    score="steps with the robot centre in the middle third of the arena",
    score_unit="steps", doc="stay in the middle third of the arena"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--generations", type=int, default=5, help="generations of evolution")
    p.add_argument("--epochs", type=int, default=20, help="epochs of the champion's long life")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="extend-task-"))

    cfg = anticipate.load_config("quick", overrides=[
        "task.kind=middle", "controller.arch=reactive",
        f"evolution.generations={args.generations}"])
    anticipate.evolve(cfg, out / "run", progress=False)
    champion = anticipate.load_champion(out / "run")
    print(f"task {cfg.task.kind}: {champion.arch} champion, re-evaluation score "
          f"{champion.score:.1f} (at most {cfg.evolution.epochs * cfg.world.epoch_steps})")
    life = anticipate.longrun(out / "run", epochs=args.epochs, schedule="alternate:10",
                              out=out / "life", progress=False)
    print(f"long life: {life['crashes']} crashes in {life['epochs']} epochs, mean epoch score "
          f"{life['mean_epoch_score']:.1f} steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
