"""What a controller is: data (its genome layout) plus one compiled per-robot step function.

The lifetime kernel never names an architecture.  Once per time step it calls
``controller.step(S, n)`` on a lane buffer ``S`` (:mod:`anticipate.sim.lanes`: its row table,
``row(S, r)`` to address a row) holding ``LANES`` robots side by side; the step computes
lanes ``0 .. n-1``.

- The controller reads the 4 network inputs (pair means of the IR sensors, paper §4.1) from
  rows ``R_IN0 .. R_IN0+3``, the learning rate of each robot from ``R_LR`` (0 when learning is
  off) and ``R_FIRST`` (1 on an epoch's first step, else 0); it writes the two motor outputs
  in [0, 1] to ``R_OUT0``, ``R_OUT1`` and a per-step learning error for monitoring to
  ``R_ERR`` (AAA: prediction error; auto-teaching: agent-teacher distance; 0 for the
  reactive control).  A controller with two learning rules (AAA: agent and model) reads the
  second rate from ``R_LR2``; the kernel fills it for every controller.
- Gene ``g`` of every robot is row ``W0 + g``; the step may change it (online learning) and
  the weights carry over from epoch to epoch of one life.
- The controller's own scratch (activations kept from the previous step) is the ``n_state``
  rows after its genes, zero at the start of each life.

Each computation is a short loop over the robots (``for k in range(n)``), innermost, on row
views hoisted before it: the compiler proves the rows never overlap and turns every such loop
into SIMD code.

A step function must use only arithmetic, ``math.sqrt`` and :mod:`anticipate.sim._math` (no libm
calls, no allocation) or the kernel's loop does not vectorise, must write its constants
``like(S, c)`` (a bare ``0.5`` is float64 and would widen a float32 step to float64), hoisted
once per function, and is compiled with the helper flags of :mod:`anticipate.sim._jit`.  Adding an
architecture means a new module with a :class:`Controller` and one line in
:mod:`anticipate.controllers`; the kernel is compiled for it on first use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from anticipate.sim.jit import helper
from anticipate.sim.lanes import (
    LANES,
    R_ERR,
    R_FIRST,
    R_IN0,
    R_LANES,
    R_LR,
    R_LR2,
    R_OUT0,
    R_OUT1,
    W0,
    active_lanes,
    at,
    buffer_rows,
    new_buffer,
    row,
)
from anticipate.sim.math import fma, like, sigmoid

#: what a controller module needs, in one import (the lane-buffer names come from lanes.py)
__all__ = [
    "LANES", "R_ERR", "R_FIRST", "R_IN0", "R_LANES", "R_LR", "R_LR2", "R_OUT0", "R_OUT1", "W0",
    "Block", "Controller", "active_lanes", "at", "backprop", "backprop_add", "buffer_rows",
    "descend", "layout", "new_buffer", "row", "sigmoid_layer",
]


@helper
def sigmoid_layer(S, n, n_out, w_row, n_cols, in_rows, out_row):
    """A layer of sigmoid units for every robot: ``out_j = sig(sum_i W[j, i] in_i + W[j, -1])``.

    ``W`` is stored row-major from buffer row ``w_row`` (``n_cols`` columns, the last one the
    bias), ``in_rows`` are the buffer rows of the inputs; lanes ``0 .. n-1`` are computed (see
    ``Controller.step``).
    """
    for j in range(n_out):
        o = w_row + j * n_cols
        out = row(S, out_row + j)
        bias = row(S, o + n_cols - 1)
        for k in range(n):  # robots innermost: the fan-in loop is unrolled inside
            acc = bias[k]
            for i in range(n_cols - 1):
                acc += S[at(o + i, k)] * S[at(in_rows[i], k)]  # at: many rows (see lanes)
            out[k] = sigmoid(acc)


@helper
def backprop(S, n, n_from, d_from, w_row, n_cols, col, n_to, y_row, d_to):
    """Deltas one sigmoid layer down: ``d_to_j = (sum_r W[r, col + j] d_from_r) y_j (1 - y_j)``.

    ``W`` (``n_from`` rows of ``n_cols``, from buffer row ``w_row``) feeds the layer of deltas
    ``d_from`` (rows ``d_from ..``); its columns ``col .. col + n_to - 1`` read the
    activations ``y`` (rows ``y_row ..``) whose deltas go to rows ``d_to ..``.  All rows are
    absolute rows of the lane buffer.
    """
    zero, one = like(S, 0.0), like(S, 1.0)
    for j in range(n_to):
        y = row(S, y_row + j)
        d = row(S, d_to + j)
        for k in range(n):  # robots innermost: the fan-out loop is unrolled inside
            g = zero
            for r in range(n_from):
                g += S[at(w_row + r * n_cols + col + j, k)] * S[at(d_from + r, k)]
            d[k] = g * y[k] * (one - y[k])


@helper
def backprop_add(S, n, n_from, d_from, w_row, n_cols, col, n_to, y_row, d_to):
    """:func:`backprop`, added to the deltas already in ``d_to`` (a second path to the same
    units: AAA's agent hidden layer feeds both its motors and the model)."""
    zero, one = like(S, 0.0), like(S, 1.0)
    for j in range(n_to):
        y = row(S, y_row + j)
        d = row(S, d_to + j)
        for k in range(n):
            g = zero
            for r in range(n_from):
                g += S[at(w_row + r * n_cols + col + j, k)] * S[at(d_from + r, k)]
            d[k] = fma(g * y[k], one - y[k], d[k])  # fused as written: see _math.fma


@helper
def descend(S, n, n_out, d_row, w_row, n_cols, in_rows, eta, e_row):
    """One gradient step on a layer: ``W[j, i] -= eta d_j in_i`` for every robot (the bias
    input is 1).  ``d_row``: first delta row, ``in_rows``: the inputs' rows, ``eta``: a row
    view of the step sizes, ``e_row``: a scratch row."""
    e = row(S, e_row)
    for j in range(n_out):
        d = row(S, d_row + j)
        o = w_row + j * n_cols
        for k in range(n):
            e[k] = eta[k] * d[k]
        for i in range(n_cols - 1):
            wi = row(S, o + i)
            xi = row(S, in_rows[i])
            for k in range(n):
                wi[k] -= e[k] * xi[k]
        wb = row(S, o + n_cols - 1)
        for k in range(n):
            wb[k] -= e[k]


@dataclass(frozen=True)
class Block:
    """A contiguous block of genes: a weight matrix stored row-major."""

    name: str
    rows: int
    cols: int
    rows_are: str
    cols_are: str
    start: int = 0

    @property
    def size(self) -> int:
        return self.rows * self.cols

    @property
    def stop(self) -> int:
        return self.start + self.size


def layout(*blocks: Block) -> tuple[Block, ...]:
    """Place blocks one after the other; returns them with their start offsets filled in."""
    out, start = [], 0
    for b in blocks:
        out.append(Block(b.name, b.rows, b.cols, b.rows_are, b.cols_are, start))
        start += b.size
    return tuple(out)


@dataclass(frozen=True)
class Controller:
    """An architecture: its genome layout, its scratch size, its compiled step and the one
    setting it reads.

    ``learning_rate_setting`` names the ``[controller]`` key of :mod:`anticipate.config` that
    holds this architecture's learning rate (``"aaa_learning_rate"``); the kernel hands its
    value to the step in row ``R_LR``.  It is ``None`` exactly when ``learns`` is false: a
    controller that does not learn reads no rate.  The key's default, our assumption for the
    architecture, is declared with the key in :mod:`anticipate.config.sections` (where every
    setting is, so that a config loads without compiling a controller).

    ``rate_settings``: for a controller with two learning rules (AAA and its variants: agent
    and model), the ``[controller]`` keys of the agent's rate (row ``R_LR``) and the model's
    (row ``R_LR2``); at their default each is ``learning_rate_setting``'s value.  Empty: one
    rate, and ``R_LR2`` holds the same value.
    """

    name: str
    blocks: tuple[Block, ...]
    n_state: int
    step: Any  # a numba dispatcher: step(S, n) on a lane buffer, see the module docstring
    learns: bool
    description: str
    learning_rate_setting: str | None = None  # a [controller] key; None when learns is False
    #: scratch rows worth watching during a life, as (name, scratch row) pairs: ``anticipate
    #: monitor`` and ``animate`` record them step by step (replaying the step outside the
    #: kernel, which stays as it is).  ``"predicted_in<i>"``: the prediction, made this step,
    #: of the next step's input i (AAA's model); ``"teacher_out<m>"``: the target the step
    #: gives motor m (auto-teaching); any other name is recorded and shown as it is.
    watch: tuple[tuple[str, int], ...] = ()
    rate_settings: tuple[str, ...] = ()  # (agent key, model key) of two learning rules, or ()

    def __post_init__(self) -> None:
        # a learning controller without a rate would silently learn nothing (R_LR = 0)
        if self.learns != (self.learning_rate_setting is not None):
            raise ValueError(
                f"controller {self.name!r}: learning_rate_setting must name a [controller] key "
                f"exactly when learns is true (learns={self.learns}, "
                f"learning_rate_setting={self.learning_rate_setting!r})")
        for label, r in self.watch:
            if not (label.isidentifier() and 0 <= r < self.n_state):
                raise ValueError(f"controller {self.name!r}: watch ({label!r}, {r}) must name "
                                 f"an identifier and a scratch row in [0, {self.n_state})")
        if self.rate_settings and (len(self.rate_settings) != 2 or not self.learns):
            raise ValueError(f"controller {self.name!r}: rate_settings must name two "
                             "[controller] keys (agent, model) of a learning controller, got "
                             f"{self.rate_settings!r}")

    @property
    def rate_keys(self) -> tuple[str, ...]:
        """Every ``[controller]`` key of a learning rate this controller reads."""
        base = () if self.learning_rate_setting is None else (self.learning_rate_setting,)
        return base + tuple(self.rate_settings)

    @property
    def n_genes(self) -> int:
        return self.blocks[-1].stop

    def block(self, name: str) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(name)

    def matrices(self, genome: np.ndarray) -> dict[str, np.ndarray]:
        """The genome cut into its named weight matrices (views)."""
        genome = np.asarray(genome)
        if genome.shape[-1] != self.n_genes:
            raise ValueError(f"{self.name} genomes have {self.n_genes} genes, "
                             f"got {genome.shape[-1]}")
        return {b.name: genome[..., b.start:b.stop].reshape(genome.shape[:-1] + (b.rows, b.cols))
                for b in self.blocks}

    def layout_table(self) -> str:
        """The genome layout gene by gene, as a text table (for docs and `--help`)."""
        lines = [f"{self.name}: {self.n_genes} genes"]
        for b in self.blocks:
            lines.append(f"  genes {b.start:3d}-{b.stop - 1:3d}  {b.name:3s} {b.rows}x{b.cols}: "
                         f"rows = {b.rows_are}; columns = {b.cols_are}; "
                         f"gene = start + row*{b.cols} + col")
        return "\n".join(lines)
