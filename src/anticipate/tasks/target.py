"""The paper's task (§2.1): find an invisible target disc.

The robot centre must get strictly inside a disc of radius ``world.target_radius`` drawn
anew every epoch (docs/assumptions.md: "target", "starts"); the epoch ends there and scores
``T - t`` (t the 1-based step, T = ``world.epoch_steps``); a crash or a timeout scores 0.  A start
draw with the robot centre already inside the target is drawn again.
"""

from __future__ import annotations

import numpy as np

from anticipate.sim.codes import EV_CRASH, EV_NONE, EV_TARGET, TARGET
from anticipate.sim.jit import helper
from anticipate.sim.lanes import R_EVENT, R_TH, R_TX, R_TY, R_X, R_Y, at, row
from anticipate.sim.rng import counter, uniform
from anticipate.sim.world import MAX_START_ATTEMPTS, in_target, start_pose, target_position
from anticipate.tasks.base import Task, TaskData, dummy_path, dummy_table


@helper
def start(S, TS, k, key, ea, sc, tp, path):
    """Start pose and target of lane k: streams 0-2 the pose, 3-4 the target, redrawn
    (attempt 1, 2, ...) while the robot centre is inside the target."""
    for attempt in range(MAX_START_ATTEMPTS):
        x, y, th = start_pose(uniform(key, counter(ea, attempt, 0)),
                              uniform(key, counter(ea, attempt, 1)),
                              uniform(key, counter(ea, attempt, 2)),
                              sc.width, sc.height, sc.radius, sc.start_margin)
        gx, gy = target_position(uniform(key, counter(ea, attempt, 3)),
                                 uniform(key, counter(ea, attempt, 4)),
                                 sc.width, sc.height, sc.target_radius)
        if not in_target(x, y, gx, gy, sc.target_radius):
            break
    row(S, R_X)[k] = x
    row(S, R_Y)[k] = y
    row(S, R_TH)[k] = th
    row(S, R_TX)[k] = gx
    row(S, R_TY)[k] = gy


@helper
def update(S, TS, n, w, tp, path):
    """The target test after the move: the centre inside the target ends the epoch (a
    crash on the same step wins: the step order of docs/assumptions.md)."""
    added = 0
    for k in range(n):
        ev = S[at(R_EVENT, k)]
        if ev != EV_CRASH and in_target(S[at(R_X, k)], S[at(R_Y, k)], S[at(R_TX, k)],
                                        S[at(R_TY, k)], w.target_radius):
            added += ev == EV_NONE
            S[at(R_EVENT, k)] = EV_TARGET
    return added


@helper
def sense(i, x, y, c, s, ox, oy, radius, tp):
    """The target is invisible."""
    return x * 0.0


def prepare(params, real) -> TaskData:
    return TaskData((real(0.0),), dummy_path(), 0, dummy_table())


def fitness(outcome: np.ndarray, when: np.ndarray, score: np.ndarray, params) -> np.ndarray:
    """``T - t`` on reaching the target at step t, else 0 (paper §2.1)."""
    return np.where(outcome == TARGET, params.epoch_steps - when, 0).astype(np.int32)


TASK = Task(
    name="target", start=start, update=update, sense=sense, sees_object=False,
    prepare=prepare, fitness=fitness, score="T - t on reaching the target at step t, else 0",
    score_unit="steps", doc="find an invisible target disc (the paper's task, §2.1)")
