"""What a task is: data plus small compiled functions the kernel binds in.

The kernel (:mod:`anticipate.kernel`) calls a task's functions at three places of its loop
and never names a task:

``start(S, TS, k, key, ea, sc, tp, path)`` -- at an epoch's start, scalar code for lane k
    Draws the robot's start pose into rows ``R_X, R_Y, R_TH`` from the life's start ``key``
    and the absolute epoch ``ea`` (``rng.uniform(key, rng.counter(ea, attempt, stream))``),
    and sets the task's own state: the target or object centre (rows ``R_TX, R_TY``), the
    lane's words of ``TS`` and its score (row ``R_SCORE``, zeroed before the call).
``update(S, TS, n, w, tp, path)`` -- after every move, over lanes ``0 .. n-1``
    The move and the wall test are done (``R_EVENT`` holds ``EV_CRASH``, ``EV_TIMEOUT`` or
    ``EV_NONE``); the task moves its object, adds to ``R_SCORE`` and may set an event of its
    own (reaching the target, touching the object: a crash).  Returns how many lanes it
    gave an event that had none (the kernel looks for epoch ends when any lane has one).
    It should be a SIMD loop (see :mod:`anticipate.sim.lanes`) unless its work is small.
``sense(i, x, y, c, s, ox, oy, radius, tp)`` -- inside the sensing SIMD loop
    The reading of sensor i caused by the task's object at ``(ox, oy)`` (rows ``R_TX,
    R_TY``); it is added to the walls' reading and the sum clipped to 1, as EvoRobot does.
    Called only when ``sees_object``.

``table_sense(i, x, y, th, ox, oy, radius, tp, table, first, step)`` -- sampled-table model
    With ``sensors.model = "table"``, the reading of sensor i caused by the object from the
    task's own table (``TaskData.table``; scalar code, before the sensing loop), added to the
    walls' table readings and clipped; 0 when the object is sensed by ``sense`` instead.

``tp`` is the task's scalars, a tuple in the kernel's floating-point type (compile-time
shaped, so the SIMD loops keep them in registers); ``path`` a float64 array of the task's
(``prepare``: e.g. the moving object's centre at every step); ``TS`` an int64 array of
``words * LANES`` per unit (word ``j`` of lane ``k`` at ``j * LANES + k``), for per-lane state
too large for lane-buffer rows (the cells visited, as a bit-set).

Python-side, ``prepare(params, real)`` turns :class:`anticipate.kernel.lives.KernelParams` into
:class:`TaskData` and ``fitness(outcome, when, score, params)`` the kernel's per-epoch
outputs into the epoch fitness (what evolution sums, paper §2.1).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from anticipate.sim.codes import CRASH
from anticipate.sim.jit import plain


class TaskData(NamedTuple):
    """What a task gives a kernel call."""

    scalars: tuple        # tp: the task's scalars, in the kernel's floating-point type
    path: np.ndarray      # float64 2-D: per-step data (the object's centre), a dummy else
    words: int            # int64 words of task state per lane (0: none)
    table: np.ndarray     # float64 [distance, orientation, sensor]: the object's sampled
    #                       table (a dummy (1, 1, 8) when the object is sensed by its curve)
    table_first: float = 0.0  # m, its first distance (EvoRobot's initdist)
    table_step: float = 0.0   # m, its distance step


def counted_fitness(outcome: np.ndarray, when: np.ndarray, score: np.ndarray,
                    params) -> np.ndarray:
    """An epoch's fitness for a task that counts (area: cells visited; tracking: steps near
    the object): the kernel's score, 0 after a crash when ``task.crash_scores_zero``."""
    score = np.asarray(score, dtype=np.int32)
    if params.crash_scores_zero:
        score = np.where(outcome == CRASH, 0, score).astype(np.int32)
    return score


def dummy_path() -> np.ndarray:
    return np.zeros((1, 2))


def dummy_table() -> np.ndarray:
    return np.zeros((1, 1, 8))


@plain
def no_table_sense(i, x, y, th, ox, oy, radius, tp, table, first, step):
    """A task whose sensors see no object in the table model."""
    return 0.0


@dataclass(frozen=True)
class Task:
    """One task: its name, its compiled functions (module docstring) and its scoring."""

    name: str
    start: Any                     # compiled start(S, TS, k, key, ea, sc, tp, path)
    update: Any                    # compiled update(S, TS, n, w, tp, path) -> int
    sense: Any                     # compiled sense(i, x, y, c, s, ox, oy, radius, tp)
    sees_object: bool              # whether the sensors see a task object (calls sense)
    prepare: Callable[[Any, Any], TaskData]
    fitness: Callable[[np.ndarray, np.ndarray, np.ndarray, Any], np.ndarray]
    score: str                     # what an epoch's score is, one line (summaries, docs)
    score_unit: str                # its unit ("steps", "cells")
    doc: str = ""                  # one line: the task
    table_sense: Any = no_table_sense  # compiled table_sense(...) (module docstring)

    def __post_init__(self) -> None:
        for f in ("start", "update", "sense", "table_sense"):
            if not hasattr(getattr(self, f), "py_func"):
                raise TypeError(f"task {self.name!r}: {f} must be a numba-compiled function")

    @property
    def modules(self) -> tuple[str, ...]:
        """The modules of its compiled functions (the kernel's cache key hashes them)."""
        return tuple(dict.fromkeys(getattr(self, f).py_func.__module__
                                   for f in ("start", "update", "sense", "table_sense")))
