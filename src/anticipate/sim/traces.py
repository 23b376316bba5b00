"""The kernel's trace rows: one row a step of a traced epoch, these fields in this order.

One table, one source: the kernel writes the rows (:mod:`anticipate.kernel.loop`), the monitor
replays them and the figures and the animation read them by name, without the kernel.
"""

from __future__ import annotations

#: fields of a trace row (one row a step of a traced epoch)
TRACE_FIELDS = ("step", "x", "y", "th", "target_x", "target_y",
                "r0", "r1", "r2", "r3", "r4", "r5", "r6", "r7",
                "in0", "in1", "in2", "in3", "out0", "out1", "error", "weight_norm", "event")
N_TRACE = len(TRACE_FIELDS)
_TR = {name: i for i, name in enumerate(TRACE_FIELDS)}
TR_STEP, TR_X, TR_Y, TR_TH, TR_TX, TR_TY, TR_R0 = (
    _TR[n] for n in ("step", "x", "y", "th", "target_x", "target_y", "r0"))
TR_IN0, TR_OUT0, TR_ERR, TR_WN, TR_EV = (
    _TR[n] for n in ("in0", "out0", "error", "weight_norm", "event"))
