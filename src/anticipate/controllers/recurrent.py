"""The recurrent control: a 4 -> 5 -> 2 Elman network, no learning (paper §4.3: "a 3 layers
network with one fully recurrent hidden layer [...] can be evolved to be robust in both the
white and black environment [...] but such architectures do not have any adaptive
mechanism").

Each hidden unit sees the 4 inputs and the 5 hidden activations of the previous step,
``h_t = sig(W1 [s_t, h_{t-1}, 1])``, the motors ``a_t = sig(W2 [h_t, 1])``.  The hidden
state is reset to 0 at each epoch's start (``h_{t-1} = 0`` on an epoch's first step): what
it carries is memory within an epoch, as the weights of a learner carry from epoch to epoch.
Nothing changes during life: evolution alone sets its 62 weights.

Genome layout (62 genes):

=========  =====  ========================================================
block      genes  rows x columns
=========  =====  ========================================================
``W1``     0-49   5 hidden units x [s0..s3, h0..h4 (previous step), 1]
``W2``     50-61  2 motors (left, right) x [h0..h4, 1]
=========  =====  ========================================================

Gene index = block start + row * columns + column.  Every unit is a logistic sigmoid.
"""

from __future__ import annotations

import numpy as np

from anticipate.controllers.base import (
    R_ERR,
    R_FIRST,
    R_IN0,
    R_OUT0,
    W0,
    Block,
    Controller,
    at,
    layout,
    row,
    sigmoid_layer,
)
from anticipate.sim.jit import helper
from anticipate.sim.math import like, sigmoid, sigmoid_reference

NI, NH, NM = 4, 5, 2
BLOCKS = layout(
    Block("W1", NH, NI + NH + 1, "hidden units", "[s0..s3, h0..h4 of the previous step, bias]"),
    Block("W2", NM, NH + 1, "motors (left, right)", "[h0..h4, bias]"),
)
O1, O2 = BLOCKS[0].start, BLOCKS[1].start
C1, C2 = BLOCKS[0].cols, BLOCKS[1].cols
N_GENES = BLOCKS[-1].stop
assert N_GENES == 62
HP, H = 0, NH  # scratch rows: the previous step's hidden layer (0 on a first step), this one's
N_STATE = 2 * NH
SB = W0 + N_GENES  # first scratch row in the lane buffer
ROWS_H = tuple(SB + H + j for j in range(NH))


@helper
def hidden_layer(S, n):
    """h = sig(W1 [s, h_prev, 1]) for every robot: ``sigmoid_layer`` with its fan-in split
    into the 4 inputs and the 5 recurrent ones, two loops of constant length that LLVM
    unrolls (one loop over 9 row indices was not unrolled, and the lane loop stayed scalar:
    4x slower, measured); the same sums in the same order, the same bits."""
    for j in range(NH):
        o = W0 + O1 + j * C1
        out = row(S, SB + H + j)
        bias = row(S, o + C1 - 1)
        for k in range(n):
            acc = bias[k]
            for i in range(NI):
                acc += S[at(o + i, k)] * S[at(R_IN0 + i, k)]
            for q in range(NH):
                acc += S[at(o + NI + q, k)] * S[at(SB + HP + q, k)]
            out[k] = sigmoid(acc)


@helper
def step(S, n):
    """Keep the last hidden layer (0 on an epoch's first step), then the forward pass."""
    first = row(S, R_FIRST)
    one, zero = like(S, 1.0), like(S, 0.0)
    for j in range(NH):
        h = row(S, SB + H + j)
        hp = row(S, SB + HP + j)
        for k in range(n):
            hp[k] = h[k] * (one - first[k])
    hidden_layer(S, n)
    sigmoid_layer(S, n, NM, W0 + O2, C2, ROWS_H, R_OUT0)
    err = row(S, R_ERR)
    for k in range(n):
        err[k] = zero


def act_reference(genome: np.ndarray, inputs: np.ndarray, first: np.ndarray) -> np.ndarray:
    """Plain-numpy run over steps: ``inputs[t]`` the 4 inputs of step t, ``first[t]`` true on
    an epoch's first step; returns the motors [step, 2], for tests."""
    m = CONTROLLER.matrices(np.asarray(genome, dtype=np.float64))
    h = np.zeros(NH)
    out = []
    for s, f in zip(np.asarray(inputs, dtype=np.float64), first, strict=True):
        if f:
            h = np.zeros(NH)
        h = sigmoid_reference(m["W1"] @ np.concatenate([s, h, [1.0]]))
        out.append(sigmoid_reference(m["W2"] @ np.append(h, 1.0)))
    return np.array(out)


CONTROLLER = Controller(
    name="recurrent",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=False,
    description="4-5-2 Elman network (fully recurrent hidden layer, reset each epoch), no "
                "learning: the non-adaptive baseline of paper §4.3",
)
