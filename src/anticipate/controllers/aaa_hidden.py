"""AAA predicting its own hidden layer (paper §5: "the Model network could then try to
predict this minimal compressed information rather than the numerous sensor values").

The agent is AAA's (4 inputs, 5 hidden units, 2 motors).  The model takes the agent's hidden
layer and motors ``[h_t, a_t]`` and predicts, through 5 hidden units, the agent's hidden
layer at the next step, ``h^_{t+1}``.  At the next step the target is the hidden layer
computed from the new sensors, ``h_{t+1} = sig(W1 [s_{t+1}, 1])`` with the weights before
this step's update, treated as a constant; the error ``E = 1/2 ||h_{t+1} - h^_{t+1}||^2`` is
back-propagated through model and agent into all 107 weights as in AAA (the gradient reaches
W1 through the model's input ``h_t`` only, not through the target).  The model learns at
``controller.aaa_model_learning_rate`` (W5, W3), the agent at
``controller.aaa_agent_learning_rate`` (W2, W1); both ``controller.aaa_learning_rate`` by
default.  No learning on an epoch's first step.  The agent then acts with the updated
weights.

Genome layout (107 genes, every unit has a bias as its last input):

===========  =======  =====================================================  ==========
block        genes    rows x columns                                         paper
===========  =======  =====================================================  ==========
``W1``       0-24     5 agent hidden x [s0..s3, 1]                           arrow 1
``W2``       25-36    2 motors x [h0..h4, 1]                                 arrow 2
``W3``       37-76    5 model hidden x [h0..h4, a0, a1, 1]                   arrows 3, 4
``W5``       77-106   5 predicted hidden units x [z0..z4, 1]                 arrow 5
===========  =======  =====================================================  ==========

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
from anticipate.sim.jit import helper
from anticipate.sim.math import like, sigmoid_reference

NI, NH, NM, NZ = 4, 5, 2, 5  # inputs, agent hidden, motors, model hidden
NP = NH  # predictions: the agent's hidden units

BLOCKS = layout(
    Block("W1", NH, NI + 1, "agent hidden units", "[s0..s3, bias]"),
    Block("W2", NM, NH + 1, "motors (left, right)", "[h0..h4, bias]"),
    Block("W3", NZ, NH + NM + 1, "model hidden units", "[h0..h4, a0, a1, bias]"),
    Block("W5", NP, NZ + 1, "predicted agent hidden units h0..h4", "[z0..z4, bias]"),
)
O1, O2, O3, O5 = (b.start for b in BLOCKS)
C1, C2, C3, C5 = (b.cols for b in BLOCKS)
N_GENES = BLOCKS[-1].stop
assert N_GENES == 107

# scratch rows: the previous step's activations, the target hidden layer, the deltas, two
# accumulators
X, H, A, Z, P = 0, NI, NI + NH, NI + NH + NM, NI + NH + NM + NZ
T = P + NP
DP = T + NH
DZ = DP + NP
DA = DZ + NZ
DH = DA + NM
ACC = DH + NH
N_STATE = ACC + 2
SB = W0 + N_GENES  # first scratch row in the lane buffer
ROWS_IN = tuple(R_IN0 + i for i in range(NI))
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
    sigmoid_layer(S, n, NP, W0 + O5, C5, ROWS_Z, SB + P)    # arrow 5: h^ of the next step
    a0 = row(S, SB + A)
    a1 = row(S, SB + A + 1)
    o0 = row(S, R_OUT0)
    o1 = row(S, R_OUT1)
    for k in range(n):
        o0[k] = a0[k]
        o1[k] = a1[k]


@helper
def learn(S, n):
    """One gradient step on E = 1/2 ||h - h^||^2 for every robot: h the agent's hidden layer
    on the current inputs (old weights; a constant target), h^ the model's prediction kept
    from the previous step.  Model rate ``R_LR2`` on W5 and W3, agent rate ``R_LR`` on W2 and
    W1, none on an epoch's first step.  Writes E to ``R_ERR`` (0 on a first step)."""
    err = row(S, R_ERR)
    first = row(S, R_FIRST)
    lr = row(S, R_LR)
    lr2 = row(S, R_LR2)
    zero, half, one = like(S, 0.0), like(S, 0.5), like(S, 1.0)
    sigmoid_layer(S, n, NH, W0 + O1, C1, ROWS_IN, SB + T)  # the target h_{t+1}
    for k in range(n):
        err[k] = zero
    for r in range(NP):  # output deltas (arrow 5)
        t = row(S, SB + T + r)
        p = row(S, SB + P + r)
        d = row(S, SB + DP + r)
        for k in range(n):
            e = p[k] - t[k]
            err[k] += half * e * e
            d[k] = e * p[k] * (one - p[k])
    backprop(S, n, NP, SB + DP, W0 + O5, C5, 0, NZ, SB + Z, SB + DZ)
    backprop(S, n, NZ, SB + DZ, W0 + O3, C3, NH, NM, SB + A, SB + DA)
    backprop(S, n, NM, SB + DA, W0 + O2, C2, 0, NH, SB + H, SB + DH)  # via the motors
    backprop_add(S, n, NZ, SB + DZ, W0 + O3, C3, 0, NH, SB + H, SB + DH)  # via the model
    eta = row(S, SB + ACC)
    for k in range(n):  # the model's step ...
        eta[k] = lr2[k] * (one - first[k])
        err[k] *= one - first[k]
    descend(S, n, NP, SB + DP, W0 + O5, C5, ROWS_Z, eta, SB + ACC + 1)
    descend(S, n, NZ, SB + DZ, W0 + O3, C3, ROWS_HA, eta, SB + ACC + 1)
    for k in range(n):  # ... then the agent's
        eta[k] = lr[k] * (one - first[k])
    descend(S, n, NM, SB + DA, W0 + O2, C2, ROWS_H, eta, SB + ACC + 1)
    descend(S, n, NH, SB + DH, W0 + O1, C1, ROWS_X, eta, SB + ACC + 1)


@helper
def step(S, n):
    """Learn from the last prediction (not on an epoch's first step), then act."""
    learn(S, n)
    forward(S, n)


def predict_reference(genome: np.ndarray,
                      s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plain-numpy forward pass: (hidden layer, motors, predicted next hidden layer), for
    tests and analysis."""
    m = CONTROLLER.matrices(np.asarray(genome, dtype=np.float64))
    h = sigmoid_reference(m["W1"] @ np.append(s, 1.0))
    a = sigmoid_reference(m["W2"] @ np.append(h, 1.0))
    z = sigmoid_reference(m["W3"] @ np.concatenate([h, a, [1.0]]))
    p = sigmoid_reference(m["W5"] @ np.append(z, 1.0))
    return h, a, p


CONTROLLER = Controller(
    name="aaa_hidden",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=True,
    description="AAA whose model predicts the agent's next hidden layer, not the sensors "
                "(paper §5); back-propagation into all 107 weights",
    learning_rate_setting="aaa_learning_rate",
    watch=tuple((f"predicted_h{j}", P + j) for j in range(NP)),  # the predicted hidden layer
    rate_settings=("aaa_agent_learning_rate", "aaa_model_learning_rate"),
)
