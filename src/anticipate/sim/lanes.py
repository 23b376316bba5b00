"""The lane buffer: ``LANES`` robots side by side, one flat array of rows, robot index last.

The lifetime kernel (:mod:`anticipate.kernel`) and every controller step work on one
buffer ``S`` per unit of lives: a flat float32 (or float64, ``run.precision``) array of rows
of ``LANES`` values.  Value ``r`` of robot ``k`` is ``row(S, r)[k]``: hoist the views once per
function (``x = row(S, R_X)``), then index them in a loop over the robots,
``for k in range(n)``, innermost, and the loop becomes SIMD code.

One exception, for speed: a loop that touches more than a handful of rows (the kernel's
``_sense`` and ``_act``: 22 rows; a layer's fan-in) indexes the flat buffer itself,
``S[at(r, k)]``.  A view's start is clamped to the buffer's length, a run-time value, so the
compiler cannot prove two views disjoint and checks every pair at run time; past a few rows
it gives up and the loop stays scalar (measured: 3.3x slower).  ``at`` offsets are constants
from one base: provably disjoint, no checks.

Rows (value of one robot; "kernel" rows belong to the kernel, a controller never writes them):

=========================  =====  =========================================================
row                        index  holds
=========================  =====  =========================================================
``R_IN0`` .. ``R_IN0+3``   0-3    the 4 network inputs: IR pair means left, front, right,
                                  back (paper §4.1), after noise
``R_OUT0``, ``R_OUT1``     4, 5   the motor outputs in [0, 1], left and right (controller)
``R_ERR``                  6      the controller's learning error of this step (AAA:
                                  prediction error, auto-teaching: agent-teacher distance)
``R_LR``                   7      the learning rate of this robot (0: learning off)
``R_FIRST``                8      1 on an epoch's first step, else 0 (no learning then)
``R_LANES``                9      value 0 only: how many lanes are in use
``R_X``, ``R_Y``           10, 11 robot centre (m)
``R_TH``                   12     heading (rad, counter-clockwise from +x)
``R_C``, ``R_S``           13, 14 cos and sin of the heading (carried: no libm in the loops)
``R_TX``, ``R_TY``         15, 16 target centre, or the task's moving object's (m)
``R_IRHO``                 17     1 / wall-colour factor of this epoch (1 for white walls)
``R_ERRSUM``               18     sum of ``R_ERR`` over the epoch so far (kernel)
``R_T``                    19     steps of this epoch so far (kernel)
``R_EPOCH``                20     epoch index within the call (kernel)
``R_EVENT``                21     this step's event: ``codes.EV_*`` (kernel)
``R_RAW`` .. ``R_RAW+7``   22-29  the 8 IR readings after noise (kernel)
``R_LR2``                  30     the second learning rate of this robot: AAA's model (its
                                  agent learns at ``R_LR``); 0: learning off
``R_SCORE``                31     the task's score of this epoch so far (:mod:`anticipate.
                                  tasks`: cells visited, steps near the object; kernel)
``W0 + g``                 32...  gene ``g`` of the robot's genome (the controller may learn
                                  it; weights carry over from epoch to epoch of a life)
``W0 + n_genes + j``       ...    the controller's scratch row ``j`` (``n_state`` rows, zero
                                  at the start of each life)
=========================  =====  =========================================================

A step computes lanes ``0 .. n-1``: ``n`` is the constant ``LANES`` in the kernel's all-lanes
variant and ``NARROW`` in its variant for a few lives, both compile-time trip counts (every
loop is straight SIMD code); ``active_lanes(S)``, the lanes in use, is for a controller driven
outside the kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from anticipate.sim._jit import helper

#: robots side by side in the kernel's SIMD loop (a compile-time constant: see above)
LANES = 64
#: the lanes of the kernel's narrow variant, for units of a few lives (the first NARROW of a
#: buffer's LANES; also a compile-time trip count).  Measured on AAA's 1000-epoch lives, one
#: thread: 16 lives at 9.8 M robot-steps/s against 3.2 in all 64 lanes and 2.7 in a loop over
#: the active lanes only (a run-time trip count, which left the loops scalar)
NARROW = 16
#: rows of the lane buffer reserved for the kernel; genes start here
W0 = 32

# rows a controller reads and writes
R_IN0, R_OUT0, R_OUT1, R_ERR, R_LR, R_FIRST, R_LANES = 0, 4, 5, 6, 7, 8, 9
R_LR2 = 30  # the model's rate of AAA and its variants (the agent's is R_LR)
# rows of the kernel
(R_X, R_Y, R_TH, R_C, R_S, R_TX, R_TY, R_IRHO, R_ERRSUM, R_T, R_EPOCH, R_EVENT,
 R_RAW) = range(10, 23)
R_SCORE = 31
assert R_RAW + 8 <= W0 and R_SCORE < W0



@helper
def at(r: int, k: int) -> int:
    """Index of (row r, robot k) in the flat lane buffer: ``S[at(r, k)]`` is ``row(S, r)[k]``."""
    return r * LANES + k


@helper
def row(S: np.ndarray, r: int) -> np.ndarray:
    """Row ``r`` of a lane buffer: the values of all LANES robots (a view)."""
    return S[r * LANES:(r + 1) * LANES]


@helper
def active_lanes(S: np.ndarray) -> int:
    """How many of the LANES lanes are in use (the kernel keeps it in row R_LANES): loops run
    over these only, so a small batch (a few champions) costs a few lanes, not LANES."""
    return np.int64(S[R_LANES * LANES])


def buffer_rows(n_genes: int, n_state: int) -> int:
    """Rows of the lane buffer for a controller."""
    return W0 + n_genes + n_state


def new_buffer(controller: Any, genomes: np.ndarray, dtype: Any = np.float64) -> np.ndarray:
    """A zeroed lane buffer holding ``genomes`` (one a lane, at most LANES) in its gene rows,
    with ``active_lanes`` set to their number: for driving a controller outside the kernel.

    ``dtype``: float64 (finite-difference tests) or float32 (what the kernel computes in by
    default, ``run.precision``); the step function is compiled for each."""
    genomes = np.atleast_2d(np.asarray(genomes, dtype=np.float64))
    n = genomes.shape[0]
    if not 1 <= n <= LANES or genomes.shape[1] != controller.n_genes:
        raise ValueError(f"need 1..{LANES} genomes of {controller.n_genes} genes, "
                         f"got {genomes.shape}")
    S = np.zeros(buffer_rows(controller.n_genes, controller.n_state) * LANES, dtype=dtype)
    rows = W0 + np.arange(controller.n_genes)
    for k in range(n):
        S[rows * LANES + k] = genomes[k]
    S[R_LANES * LANES] = n
    return S

