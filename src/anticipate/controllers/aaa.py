"""AAA: Action, Anticipation, Adaptation (paper §3, Fig. 3, §4.1).

The *agent* maps the 4 sensor inputs to 5 hidden units and 2 motor commands.  The *model*
takes the agent's hidden layer and its motor commands and predicts, through 5 hidden units,
the 4 sensor inputs of the next step.  At the next step the prediction error
``E = 1/2 ||s_t - s^_t||^2`` is back-propagated through model and agent into all 101 weights
(paper Fig. 3: weights 5, then 3 and 4, then 2, then 1), one gradient step: of the model's
rate on W5 and W3, of the agent's on W2 and W1 (``controller.aaa_model_learning_rate``,
``controller.aaa_agent_learning_rate``; both ``controller.aaa_learning_rate`` by default).
No learning happens on an epoch's first step: the prediction made at the last step of the
previous epoch is about a pose the robot no longer has.

Genome layout (101 genes, every unit has a bias as its last input, paper §4.1):

===========  =====  ==========================================================  ==========
block        genes  rows x columns                                              paper
===========  =====  ==========================================================  ==========
``W1``       0-24   5 agent hidden x [s0, s1, s2, s3, 1]                        arrow 1
``W2``       25-36  2 motors x [h0..h4, 1]                                      arrow 2
``W3``       37-76  5 model hidden x [h0..h4, a0, a1, 1]                        arrows 3, 4
``W5``       77-100 4 predicted inputs x [z0..z4, 1]                            arrow 5
===========  =====  ==========================================================  ==========

Gene index = block start + row * columns + column.  Every unit is a logistic sigmoid.
"""

from __future__ import annotations

import numpy as np

from anticipate.controllers.base import (
    R_ERR,
    R_FIRST,
    R_IN0,
    R_LR,
    R_LR2,
    R_OUT0,
    R_OUT1,
    W0,
    Block,
    Controller,
    at,
    layout,
)
from anticipate.sim.jit import helper
from anticipate.sim.math import fma, like, sigmoid, sigmoid_reference

NI, NH, NM, NZ, NP = 4, 5, 2, 5, 4  # inputs, agent hidden, motors, model hidden, predictions

BLOCKS = layout(
    Block("W1", NH, NI + 1, "agent hidden units", "[s0..s3, bias]"),
    Block("W2", NM, NH + 1, "motors (left, right)", "[h0..h4, bias]"),
    Block("W3", NZ, NH + NM + 1, "model hidden units", "[h0..h4, a0, a1, bias]"),
    Block("W5", NP, NZ + 1, "predicted inputs (left, front, right, back)", "[z0..z4, bias]"),
)
O1, O2, O3, O5 = (b.start for b in BLOCKS)
C1, C2, C3, C5 = (b.cols for b in BLOCKS)
N_GENES = BLOCKS[-1].stop
assert N_GENES == 101

# scratch rows: the previous step's activations, then the back-propagated deltas
X, H, A, Z, P = 0, NI, NI + NH, NI + NH + NM, NI + NH + NM + NZ
DP = P + NP
DZ = DP + NP
DA = DZ + NZ
DH = DA + NM
ACC = DH + NH  # two rows: the step sizes of the model and of the agent
N_STATE = ACC + 2
SB = W0 + N_GENES  # first scratch row in the lane buffer
# rows feeding each layer (absolute rows of the lane buffer)
ROWS_X = tuple(SB + X + i for i in range(NI))
ROWS_H = tuple(SB + H + j for j in range(NH))
ROWS_HA = ROWS_H + tuple(SB + A + m for m in range(NM))
ROWS_Z = tuple(SB + Z + q for q in range(NZ))


# How the step is laid out (docs/performance.md): a loop over the robots computes a whole
# layer (all its units, unrolled inside), and a weight row's step size stays in a register
# while its inputs' weights move; learn and forward then run 12 loops over the lanes, not ~80
# (a unit, a weight row, a copy each), 1.25x faster than the generic layers of
# controllers.base, measured.  Each value is computed by the same operations in the same
# order as there, so the bits are the same (scripts/kernel_fingerprint.py).  Two loops stay
# apart for the bits: an agent hidden unit's delta adds the model's path to the motors',
# which must come back from the lane buffer; in one loop the compiler could fuse the other
# product of that sum into a multiply-add, and round differently.


@helper
def _fan_in(S, k, n_from, d_from, w_row, n_cols, col, j):
    """``sum_r W[r, col + j] d_r`` of robot k: what unit j of a layer's inputs gets back from
    the layer's deltas ``d`` (rows ``d_from ..``; ``W``: ``n_from`` rows of ``n_cols``)."""
    g = like(S, 0.0)
    for r in range(n_from):
        g += S[at(w_row + r * n_cols + col + j, k)] * S[at(d_from + r, k)]
    return g


@helper
def _layer(S, n, n_out, w_row, n_cols, in_rows, out_row):
    """:func:`~anticipate.controllers.base.sigmoid_layer`, all units in one loop over the
    robots."""
    for k in range(n):
        for j in range(n_out):
            o = w_row + j * n_cols
            acc = S[at(o + n_cols - 1, k)]
            for i in range(n_cols - 1):
                acc += S[at(o + i, k)] * S[at(in_rows[i], k)]
            S[at(out_row + j, k)] = sigmoid(acc)


@helper
def _descend(S, n, n_out, d_row, w_row, n_cols, in_rows, eta_row):
    """:func:`~anticipate.controllers.base.descend` (``W[j, i] -= eta d_j in_i``), a unit's
    whole weight row in one loop over the robots; the step sizes are row ``eta_row``."""
    for j in range(n_out):
        o = w_row + j * n_cols
        for k in range(n):
            e = S[at(eta_row, k)] * S[at(d_row + j, k)]
            for i in range(n_cols - 1):
                S[at(o + i, k)] -= e * S[at(in_rows[i], k)]
            S[at(o + n_cols - 1, k)] -= e


@helper
def forward(S, n):
    """Agent and model forward pass on the inputs; every activation stays in the scratch rows
    (the inputs are copied there: the next step learns from them)."""
    for k in range(n):
        for i in range(NI):
            S[at(SB + X + i, k)] = S[at(R_IN0 + i, k)]
    _layer(S, n, NH, W0 + O1, C1, ROWS_X, SB + H)    # arrow 1
    _layer(S, n, NM, W0 + O2, C2, ROWS_H, SB + A)    # arrow 2
    for k in range(n):
        S[at(R_OUT0, k)] = S[at(SB + A, k)]
        S[at(R_OUT1, k)] = S[at(SB + A + 1, k)]
    _layer(S, n, NZ, W0 + O3, C3, ROWS_HA, SB + Z)   # arrows 3 and 4
    _layer(S, n, NP, W0 + O5, C5, ROWS_Z, SB + P)    # arrow 5


@helper
def learn(S, n):
    """One gradient step on E = 1/2 ||s - s^||^2 for every robot, s the current inputs and s^
    the prediction kept from the previous step (no step on an epoch's first step).  All
    deltas come from the old weights, then every weight moves by ``-eta dE/dw``: eta is the
    model's rate ``R_LR2`` for W5 and W3, the agent's ``R_LR`` for W2 and W1
    (tests/test_controllers.py checks this against finite differences for all 101 weights).
    Writes E to ``R_ERR`` (0 on a first step)."""
    zero, half, one = like(S, 0.0), like(S, 0.5), like(S, 1.0)
    for k in range(n):  # output deltas (arrow 5), E, and the two step sizes
        keep = one - S[at(R_FIRST, k)]
        err = zero
        for r in range(NP):
            p = S[at(SB + P + r, k)]
            e = p - S[at(R_IN0 + r, k)]
            err += half * e * e
            S[at(SB + DP + r, k)] = e * p * (one - p)
        S[at(R_ERR, k)] = err * keep
        S[at(SB + ACC, k)] = S[at(R_LR2, k)] * keep    # the model's
        S[at(SB + ACC + 1, k)] = S[at(R_LR, k)] * keep  # the agent's
    for k in range(n):  # model hidden deltas (arrow 5 back)
        for j in range(NZ):
            y = S[at(SB + Z + j, k)]
            S[at(SB + DZ + j, k)] = _fan_in(S, k, NP, SB + DP, W0 + O5, C5, 0, j) * y * (one - y)
    for k in range(n):  # motor deltas (arrow 4 back)
        for j in range(NM):
            y = S[at(SB + A + j, k)]
            S[at(SB + DA + j, k)] = _fan_in(S, k, NZ, SB + DZ, W0 + O3, C3, NH, j) * y * (one - y)
    for k in range(n):  # agent hidden deltas via the motors (arrow 2 back) ...
        for j in range(NH):
            y = S[at(SB + H + j, k)]
            S[at(SB + DH + j, k)] = _fan_in(S, k, NM, SB + DA, W0 + O2, C2, 0, j) * y * (one - y)
    for k in range(n):  # ... plus the direct path through the model's inputs (arrow 3 back)
        for j in range(NH):
            y = S[at(SB + H + j, k)]
            # fused as written (the path via the motors, read back, is the added term): the
            # narrow kernel's compiler sees both products and could fuse the other one
            S[at(SB + DH + j, k)] = fma(_fan_in(S, k, NZ, SB + DZ, W0 + O3, C3, 0, j) * y,
                                        one - y, S[at(SB + DH + j, k)])
    _descend(S, n, NP, SB + DP, W0 + O5, C5, ROWS_Z, SB + ACC)        # the model's step ...
    _descend(S, n, NZ, SB + DZ, W0 + O3, C3, ROWS_HA, SB + ACC)
    _descend(S, n, NM, SB + DA, W0 + O2, C2, ROWS_H, SB + ACC + 1)    # ... then the agent's
    _descend(S, n, NH, SB + DH, W0 + O1, C1, ROWS_X, SB + ACC + 1)


@helper
def step(S, n):
    """Learn from the last prediction (not on an epoch's first step), then act."""
    learn(S, n)
    forward(S, n)


def predict_reference(genome: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plain-numpy forward pass (motors, predicted inputs) for tests and analysis."""
    m = CONTROLLER.matrices(np.asarray(genome, dtype=np.float64))
    h = sigmoid_reference(m["W1"] @ np.append(s, 1.0))
    a = sigmoid_reference(m["W2"] @ np.append(h, 1.0))
    z = sigmoid_reference(m["W3"] @ np.concatenate([h, a, [1.0]]))
    p = sigmoid_reference(m["W5"] @ np.append(z, 1.0))
    return a, p


CONTROLLER = Controller(
    name="aaa",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=True,
    description="agent 4-5-2 + model [h, a] -> 5 -> 4 predicted inputs; "
                "back-propagation of the prediction error into all 101 weights (paper §3-4)",
    learning_rate_setting="aaa_learning_rate",
    watch=tuple((f"predicted_in{i}", P + i) for i in range(NP)),  # the model's output s^
    rate_settings=("aaa_agent_learning_rate", "aaa_model_learning_rate"),
)
