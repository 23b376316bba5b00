"""AAA with the prediction error as input (paper §6, "other variants of the AAA
architecture (e.g. adding the error on the prediction as inputs to the controller)"; Fig. 3,
arrow 6).

As :mod:`anticipate.controllers.aaa`, but the agent sees, besides the 4 sensor inputs
``s_t``, the 4 errors of the prediction made at the previous step, ``e_t = s_t - s^_t``
(0 on an epoch's first step, when that prediction is about a pose the robot no longer has).
The prediction error ``E = 1/2 ||s_t - s^_t||^2`` is back-propagated through model and agent
into all 121 weights as in AAA; the error inputs are treated as constants (the gradient does
not flow back through them into the earlier prediction).  The model learns at
``controller.aaa_model_learning_rate`` (W5, W3), the agent at
``controller.aaa_agent_learning_rate`` (W2, W1); both ``controller.aaa_learning_rate`` by
default.  No learning on an epoch's first step.

Genome layout (121 genes, every unit has a bias as its last input):

===========  =======  =====================================================  ==========
block        genes    rows x columns                                         paper
===========  =======  =====================================================  ==========
``W1``       0-44     5 agent hidden x [s0..s3, e0..e3, 1]                   arrows 1, 6
``W2``       45-56    2 motors x [h0..h4, 1]                                 arrow 2
``W3``       57-96    5 model hidden x [h0..h4, a0, a1, 1]                   arrows 3, 4
``W5``       97-120   4 predicted inputs x [z0..z4, 1]                       arrow 5
===========  =======  =====================================================  ==========

Gene index = block start + row * columns + column; ``e_i = s_i - s^_i`` for the inputs left,
front, right, back.  Every unit is a logistic sigmoid.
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

# inputs, error inputs, agent hidden, motors, model hidden, predictions
NI, NE, NH, NM, NZ, NP = 4, 4, 5, 2, 5, 4

BLOCKS = layout(
    Block("W1", NH, NI + NE + 1, "agent hidden units", "[s0..s3, e0..e3, bias]"),
    Block("W2", NM, NH + 1, "motors (left, right)", "[h0..h4, bias]"),
    Block("W3", NZ, NH + NM + 1, "model hidden units", "[h0..h4, a0, a1, bias]"),
    Block("W5", NP, NZ + 1, "predicted inputs (left, front, right, back)", "[z0..z4, bias]"),
)
O1, O2, O3, O5 = (b.start for b in BLOCKS)
C1, C2, C3, C5 = (b.cols for b in BLOCKS)
N_GENES = BLOCKS[-1].stop
assert N_GENES == 121

# scratch rows: the previous step's agent inputs [s, e] and activations, the deltas, the
# error inputs of the next forward pass, two accumulators
X, H = 0, NI + NE
A = H + NH
Z = A + NM
P = Z + NZ
DP = P + NP
DZ = DP + NP
DA = DZ + NZ
DH = DA + NM
EIN = DH + NH
ACC = EIN + NE
N_STATE = ACC + 2
SB = W0 + N_GENES  # first scratch row in the lane buffer
ROWS_X = tuple(SB + X + i for i in range(NI + NE))
ROWS_H = tuple(SB + H + j for j in range(NH))
ROWS_HA = ROWS_H + tuple(SB + A + m for m in range(NM))
ROWS_Z = tuple(SB + Z + q for q in range(NZ))


@helper
def forward(S, n):
    """Agent and model forward pass on [s, e]; the inputs and activations stay in the
    scratch rows (the next step learns from them)."""
    for i in range(NI):
        src = row(S, R_IN0 + i)
        dst = row(S, SB + X + i)
        for k in range(n):
            dst[k] = src[k]
    for i in range(NE):
        src = row(S, SB + EIN + i)
        dst = row(S, SB + X + NI + i)
        for k in range(n):
            dst[k] = src[k]
    sigmoid_layer(S, n, NH, W0 + O1, C1, ROWS_X, SB + H)    # arrows 1 and 6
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
    """One gradient step on E = 1/2 ||s - s^||^2, as :func:`anticipate.controllers.aaa.learn`
    (model rate ``R_LR2`` on W5 and W3, agent rate ``R_LR`` on W2 and W1, none on an epoch's
    first step), and the error inputs ``s - s^`` of this step's forward pass (0 on a first
    step).  Writes E to ``R_ERR`` (0 on a first step)."""
    err = row(S, R_ERR)
    first = row(S, R_FIRST)
    lr = row(S, R_LR)
    lr2 = row(S, R_LR2)
    zero, half, one = like(S, 0.0), like(S, 0.5), like(S, 1.0)
    for k in range(n):
        err[k] = zero
    for r in range(NP):  # output deltas (arrow 5) and the error inputs (arrow 6)
        s = row(S, R_IN0 + r)
        p = row(S, SB + P + r)
        d = row(S, SB + DP + r)
        ein = row(S, SB + EIN + r)
        for k in range(n):
            e = p[k] - s[k]
            err[k] += half * e * e
            d[k] = e * p[k] * (one - p[k])
            ein[k] = (s[k] - p[k]) * (one - first[k])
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
    for k in range(n):  # ... then the agent's, on the inputs [s, e] it acted on
        eta[k] = lr[k] * (one - first[k])
    descend(S, n, NM, SB + DA, W0 + O2, C2, ROWS_H, eta, SB + ACC + 1)
    descend(S, n, NH, SB + DH, W0 + O1, C1, ROWS_X, eta, SB + ACC + 1)


@helper
def step(S, n):
    """Learn from the last prediction (not on an epoch's first step), then act on [s, e]."""
    learn(S, n)
    forward(S, n)


def predict_reference(genome: np.ndarray, s: np.ndarray,
                      e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plain-numpy forward pass on sensor inputs ``s`` and error inputs ``e``: (motors,
    predicted inputs), for tests and analysis."""
    m = CONTROLLER.matrices(np.asarray(genome, dtype=np.float64))
    h = sigmoid_reference(m["W1"] @ np.concatenate([s, e, [1.0]]))
    a = sigmoid_reference(m["W2"] @ np.append(h, 1.0))
    z = sigmoid_reference(m["W3"] @ np.concatenate([h, a, [1.0]]))
    p = sigmoid_reference(m["W5"] @ np.append(z, 1.0))
    return a, p


CONTROLLER = Controller(
    name="aaa_errin",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=True,
    description="AAA whose agent also sees the last prediction errors s - s^ (paper §6, "
                "Fig. 3 arrow 6); back-propagation into all 121 weights",
    learning_rate_setting="aaa_learning_rate",
    watch=tuple((f"predicted_in{i}", P + i) for i in range(NP)),  # the model's output s^
    rate_settings=("aaa_agent_learning_rate", "aaa_model_learning_rate"),
)
