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
    backprop,
    backprop_add,
    descend,
    layout,
    row,
    sigmoid_layer,
)
from anticipate.sim._jit import helper
from anticipate.sim._math import like, sigmoid_reference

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
ACC = DH + NH  # two accumulator rows
N_STATE = ACC + 2
SB = W0 + N_GENES  # first scratch row in the lane buffer
# rows feeding each layer (absolute rows of the lane buffer)
ROWS_X = tuple(SB + X + i for i in range(NI))
ROWS_H = tuple(SB + H + j for j in range(NH))
ROWS_HA = ROWS_H + tuple(SB + A + m for m in range(NM))
ROWS_Z = tuple(SB + Z + q for q in range(NZ))


@helper
def forward(S, n):
    """Agent and model forward pass on the inputs; every activation stays in the scratch rows
    (the inputs are copied there: the next step learns from them)."""
    for i in range(NI):
        src = row(S, R_IN0 + i)
        dst = row(S, SB + X + i)
        for k in range(n):
            dst[k] = src[k]
    sigmoid_layer(S, n, NH, W0 + O1, C1, ROWS_X, SB + H)    # arrow 1
    sigmoid_layer(S, n, NM, W0 + O2, C2, ROWS_H, SB + A)    # arrow 2
    sigmoid_layer(S, n, NZ, W0 + O3, C3, ROWS_HA, SB + Z)   # arrows 3 and 4
    sigmoid_layer(S, n, NP, W0 + O5, C5, ROWS_Z, SB + P)    # arrow 5
    a0 = row(S, SB + A)
    a1 = row(S, SB + A + 1)
    o0 = row(S, R_OUT0)
    o1 = row(S, R_OUT1)
    for k in range(n):
        o0[k] = a0[k]
        o1[k] = a1[k]


@helper
def learn(S, n):
    """One gradient step on E = 1/2 ||s - s^||^2 for every robot, s the current inputs and s^
    the prediction kept from the previous step (no step on an epoch's first step).  All
    deltas come from the old weights, then every weight moves by ``-eta dE/dw``: eta is the
    model's rate ``R_LR2`` for W5 and W3, the agent's ``R_LR`` for W2 and W1
    (tests/test_controllers.py checks this against finite differences for all 101 weights).
    Writes E to ``R_ERR`` (0 on a first step)."""
    err = row(S, R_ERR)
    first = row(S, R_FIRST)
    lr = row(S, R_LR)
    lr2 = row(S, R_LR2)
    zero, half, one = like(S, 0.0), like(S, 0.5), like(S, 1.0)
    for k in range(n):
        err[k] = zero
    for r in range(NP):  # output deltas (arrow 5)
        s = row(S, R_IN0 + r)
        p = row(S, SB + P + r)
        d = row(S, SB + DP + r)
        for k in range(n):
            e = p[k] - s[k]
            err[k] += half * e * e
            d[k] = e * p[k] * (one - p[k])
    # model hidden deltas (arrows 3, 4), motor deltas (arrow 2), agent hidden (arrow 1)
    backprop(S, n, NP, SB + DP, W0 + O5, C5, 0, NZ, SB + Z, SB + DZ)
    backprop(S, n, NZ, SB + DZ, W0 + O3, C3, NH, NM, SB + A, SB + DA)
    backprop(S, n, NM, SB + DA, W0 + O2, C2, 0, NH, SB + H, SB + DH)  # via the motors
    # ... plus the direct path through the model's hidden-layer inputs
    backprop_add(S, n, NZ, SB + DZ, W0 + O3, C3, 0, NH, SB + H, SB + DH)
    eta = row(S, SB + ACC)
    for k in range(n):  # the model's step first (arrows 5, 3, 4) ...
        eta[k] = lr2[k] * (one - first[k])
        err[k] *= one - first[k]
    descend(S, n, NP, SB + DP, W0 + O5, C5, ROWS_Z, eta, SB + ACC + 1)
    descend(S, n, NZ, SB + DZ, W0 + O3, C3, ROWS_HA, eta, SB + ACC + 1)
    for k in range(n):  # ... then the agent's (arrows 2, 1)
        eta[k] = lr[k] * (one - first[k])
    descend(S, n, NM, SB + DA, W0 + O2, C2, ROWS_H, eta, SB + ACC + 1)
    descend(S, n, NH, SB + DH, W0 + O1, C1, ROWS_X, eta, SB + ACC + 1)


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
