"""The reactive control: the AAA agent network alone, 4-5-2 sigmoid units, no learning.

It separates what learning does over a long life from what evolution built (docs/protocol.md, the
frozen control).

Genome layout (37 genes):

=========  =====  ===========================================
block      genes  rows x columns
=========  =====  ===========================================
``W1``     0-24   5 hidden units x [s0, s1, s2, s3, 1]
``W2``     25-36  2 motors (left, right) x [h0..h4, 1]
=========  =====  ===========================================
"""

from __future__ import annotations

import numpy as np

from anticipate.controllers.base import (
    R_ERR,
    R_IN0,
    R_OUT0,
    W0,
    Block,
    Controller,
    layout,
    row,
    sigmoid_layer,
)
from anticipate.sim.jit import helper
from anticipate.sim.math import like, sigmoid_reference

NI, NH, NM = 4, 5, 2
BLOCKS = layout(
    Block("W1", NH, NI + 1, "hidden units", "[s0..s3, bias]"),
    Block("W2", NM, NH + 1, "motors (left, right)", "[h0..h4, bias]"),
)
O1, O2 = BLOCKS[0].start, BLOCKS[1].start
C1, C2 = BLOCKS[0].cols, BLOCKS[1].cols
H = 0  # scratch rows: the hidden layer, then one spare row (kept: the buffer layout)
N_STATE = NH + 1
SB = W0 + BLOCKS[-1].stop  # first scratch row in the lane buffer
ROWS_IN = tuple(R_IN0 + i for i in range(NI))
ROWS_H = tuple(SB + H + j for j in range(NH))


@helper
def step(S, n):
    """Forward pass only, straight into the motor rows."""
    sigmoid_layer(S, n, NH, W0 + O1, C1, ROWS_IN, SB + H)
    sigmoid_layer(S, n, NM, W0 + O2, C2, ROWS_H, R_OUT0)
    err = row(S, R_ERR)
    zero = like(S, 0.0)
    for k in range(n):
        err[k] = zero


def act_reference(genome: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Plain-numpy forward pass, for tests."""
    m = CONTROLLER.matrices(np.asarray(genome, dtype=np.float64))
    hidden = sigmoid_reference(m["W1"] @ np.append(s, 1.0))
    return sigmoid_reference(m["W2"] @ np.append(hidden, 1.0))


CONTROLLER = Controller(
    name="reactive",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=False,
    description="4-5-2 sigmoid network, no learning: the non-adaptive control",
)
