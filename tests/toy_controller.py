"""A fourth architecture, from outside the package: a linear 4 -> 2 sigmoid net, no learning.

It exists to show (tests/test_registries.py) that a new architecture is this one module and
one line, ``controllers.register(CONTROLLER)``, with no edit anywhere in ``anticipate``.
The step is written like :mod:`anticipate.controllers.reactive`'s.

Genome layout (10 genes):

=========  =====  ===========================================
block      genes  rows x columns
=========  =====  ===========================================
``W``      0-9    2 motors (left, right) x [s0, s1, s2, s3, 1]
=========  =====  ===========================================
"""

from __future__ import annotations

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
from anticipate.sim._jit import helper
from anticipate.sim._math import like

NI, NM = 4, 2
BLOCKS = layout(Block("W", NM, NI + 1, "motors (left, right)", "[s0..s3, bias]"))
O1, C1 = BLOCKS[0].start, BLOCKS[0].cols
N_STATE = 0
ROWS_IN = tuple(R_IN0 + i for i in range(NI))


@helper
def step(S, n):
    """Sensors straight to the motor rows; no learning error."""
    sigmoid_layer(S, n, NM, W0 + O1, C1, ROWS_IN, R_OUT0)
    err = row(S, R_ERR)
    zero = like(S, 0.0)
    for k in range(n):
        err[k] = zero


CONTROLLER = Controller(
    name="toy",
    blocks=BLOCKS,
    n_state=N_STATE,
    step=step,
    learns=False,
    description="4-2 sigmoid network, no hidden layer, no learning (a registry test)",
)
