"""Auto-teaching networks (Nolfi & Parisi 1997; paper §2.1).

Two modules with the same inputs and no hidden layer: the *agent* drives the motors, the
*teacher* (fixed during life) gives it targets.  Each step the agent acts with its output
``o = sigmoid_reference(W_a x)`` and then moves toward the teacher's
``t = sigmoid_reference(W_t x)`` on the same input by the delta rule
``dW_a = lr (t - o) o (1 - o) x^T``, with ``x = [s0..s3, 1]``.  The teacher is
never confronted with the world: after the 10 epochs evolution sees, nothing keeps the
agent's drift in check (paper §2.3).

Genome layout (20 genes):

=========  =====  ===========================================
block      genes  rows x columns
=========  =====  ===========================================
``Wa``     0-9    2 agent motors (left, right) x [s0..s3, 1]
``Wt``     10-19  2 teacher outputs x [s0..s3, 1]
=========  =====  ===========================================
"""

from __future__ import annotations

import numpy as np

from anticipate.controllers.base import (
    R_ERR,
    R_IN0,
    R_LR,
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

NI, NM = 4, 2
BLOCKS = layout(
    Block("Wa", NM, NI + 1, "agent motors (left, right)", "[s0..s3, bias]"),
    Block("Wt", NM, NI + 1, "teacher outputs (left, right)", "[s0..s3, bias]"),
)
OA, OT, C = BLOCKS[0].start, BLOCKS[1].start, NI + 1
T, ACC = 0, NM  # scratch rows: teacher outputs, an accumulator
N_STATE = NM + 1
SB = W0 + BLOCKS[-1].stop  # first scratch row in the lane buffer
ROWS_IN = tuple(R_IN0 + i for i in range(NI))


@helper
def step(S, n):
    """Act with the agent, then one delta-rule step toward the teacher on the same input."""
    sigmoid_layer(S, n, NM, W0 + OA, C, ROWS_IN, R_OUT0)   # agent: o
    sigmoid_layer(S, n, NM, W0 + OT, C, ROWS_IN, SB + T)   # teacher: t
    lr = row(S, R_LR)
    err = row(S, R_ERR)
    d = row(S, SB + ACC)
    zero, half, one = like(S, 0.0), like(S, 0.5), like(S, 1.0)
    for k in range(n):
        err[k] = zero
    for m in range(NM):
        o = row(S, R_OUT0 + m)
        t = row(S, SB + T + m)
        for k in range(n):
            e = t[k] - o[k]
            err[k] += half * e * e
            d[k] = lr[k] * e * o[k] * (one - o[k])
        for i in range(NI):
            w = row(S, W0 + OA + m * C + i)
            x = row(S, R_IN0 + i)
            for k in range(n):
                w[k] += d[k] * x[k]
        wb = row(S, W0 + OA + m * C + NI)
        for k in range(n):
            wb[k] += d[k]


def delta_rule_reference(genome: np.ndarray, s: np.ndarray, lr: float) -> np.ndarray:
    """Plain-numpy delta rule: the genome after one step on input s, for tests."""
    g = np.array(genome, dtype=np.float64)
    m = CONTROLLER.matrices(g)
    x = np.append(s, 1.0)
    o, t = sigmoid_reference(m["Wa"] @ x), sigmoid_reference(m["Wt"] @ x)
    m["Wa"][...] += lr * np.outer((t - o) * o * (1 - o), x)
    return g


CONTROLLER = Controller(
    name="autoteaching",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=True,
    description="agent and teacher, no hidden layer; the agent follows the teacher "
                "by the delta rule (Nolfi & Parisi 1997)",
    learning_rate_setting="autoteaching_learning_rate",
    watch=tuple((f"teacher_out{m}", T + m) for m in range(NM)),  # the teacher's targets t
)
