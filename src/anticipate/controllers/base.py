"""What a controller is: data (its genome layout) plus one compiled per-robot step function.

The lifetime kernel never names an architecture.  Once per time step it calls
``controller.step(S, n)`` on a *lane buffer* ``S`` holding ``LANES`` robots side by side:
a flat float32 (or float64) array of rows of ``LANES`` values, robot index last (value ``row``
of robot ``k`` is ``S[row * LANES + k]``; :func:`lane_row` gives a row as an array).  The step
computes lanes ``0 .. n-1``: ``n`` is the constant ``LANES`` in the kernel's all-lanes variant
(a compile-time trip count, so every loop is straight SIMD code) and ``active_lanes(S)`` in
its variant for a few lives (``lifetime.compiled_kernel``).

- Rows ``0 .. W0-1`` belong to the kernel.  The controller reads the 4 network inputs (pair
  means of the IR sensors, paper §4.1) from rows ``R_IN0 .. R_IN0+3``, the learning rate of
  each robot from ``R_LR`` (0 when learning is off) and ``R_FIRST`` (1 on an epoch's first
  step, else 0); it writes the two motor outputs in [0, 1] to ``R_OUT0``, ``R_OUT1`` and a
  per-step learning error for monitoring to ``R_ERR`` (AAA: prediction error; auto-teaching:
  agent-teacher distance; 0 for the reactive control).  Only the first ``active_lanes(S)``
  lanes (value 0 of row ``R_LANES``) are in use.
- Gene ``g`` of every robot is row ``W0 + g``; the step may change it (online learning) and
  the weights carry over from epoch to epoch of one life.
- The controller's own scratch (activations kept from the previous step) is the ``n_state``
  rows after its genes, zero at the start of each life.

Each computation is a short loop over the robots (``for k in range(n)``), innermost, on rows
of one buffer with compile-time offsets: the compiler proves the rows never overlap and turns
every such loop into SIMD code.

A step function must use only arithmetic, ``math.sqrt`` and :mod:`anticipate._math` (no libm
calls, no allocation) or the kernel's loop does not vectorise, and must write its constants
``like(S, c)`` (a bare ``0.5`` is float64 and would widen a float32 step to float64).  Adding an architecture means a
new module with a :class:`Controller` and one line in :mod:`anticipate.controllers`; the kernel
is compiled for it on first use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from anticipate._math import sigmoid

#: robots side by side in the kernel's SIMD loop (a compile-time constant: see above)
LANES = 64
#: rows of the lane buffer reserved for the kernel; genes start here
W0 = 32
#: kernel rows a controller reads and writes (the others are the kernel's business)
R_IN0, R_OUT0, R_OUT1, R_ERR, R_LR, R_FIRST, R_LANES = 0, 4, 5, 6, 7, 8, 9


@nb.njit(inline="always", cache=True)
def ix(row: int, k: int) -> int:
    """Index of (row, robot k) in a lane buffer."""
    return row * LANES + k


@nb.njit(inline="always", cache=True)
def active_lanes(S: np.ndarray) -> int:
    """How many of the LANES lanes are in use (the kernel keeps it in row R_LANES): loops run
    over these only, so a small batch (a few champions) costs a few lanes, not LANES."""
    return np.int64(S[R_LANES * LANES])


@nb.njit(inline="always", cache=True)
def lane_row(S: np.ndarray, row: int) -> np.ndarray:
    """Row ``row`` of a lane buffer: the values of all LANES robots."""
    return S[row * LANES:(row + 1) * LANES]


@nb.njit(inline="always", cache=True, error_model="numpy")
def sigmoid_layer(S, n, n_out, w_row, n_cols, in_rows, out_row, acc_row):
    """A layer of sigmoid units for every robot: ``out_j = sig(sum_i W[j, i] in_i + W[j, -1])``.

    ``W`` is stored row-major from buffer row ``w_row`` (``n_cols`` columns, the last one the
    bias), ``in_rows`` are the buffer rows of the inputs, ``acc_row`` a scratch row; lanes
    ``0 .. n-1`` are computed (see ``Controller.step``).
    """
    for j in range(n_out):
        o = w_row + j * n_cols
        out = lane_row(S, out_row + j)
        for k in range(n):  # robots innermost: the fan-in loop is unrolled inside
            acc = S[(o + n_cols - 1) * LANES + k]
            for i in range(n_cols - 1):
                acc += S[(o + i) * LANES + k] * S[in_rows[i] * LANES + k]
            out[k] = sigmoid(acc)


def buffer_rows(n_genes: int, n_state: int) -> int:
    """Rows of the lane buffer for a controller."""
    return W0 + n_genes + n_state


def new_buffer(controller: "Controller", genomes: np.ndarray, dtype: Any = np.float64) -> np.ndarray:
    """A zeroed lane buffer holding ``genomes`` (one a lane, at most LANES) in its gene rows,
    with ``active_lanes`` set to their number: for driving a controller outside the kernel.

    ``dtype``: float64 (finite-difference tests) or float32 (what the kernel computes in by
    default, ``run.precision``); the step function is compiled for each."""
    genomes = np.atleast_2d(np.asarray(genomes, dtype=np.float64))
    n = genomes.shape[0]
    if not 1 <= n <= LANES or genomes.shape[1] != controller.n_genes:
        raise ValueError(f"need 1..{LANES} genomes of {controller.n_genes} genes, got {genomes.shape}")
    S = np.zeros(buffer_rows(controller.n_genes, controller.n_state) * LANES, dtype=dtype)
    rows = W0 + np.arange(controller.n_genes)
    for k in range(n):
        S[rows * LANES + k] = genomes[k]
    S[R_LANES * LANES] = n
    return S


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
    controller that does not learn reads no rate.  ``learning_rate_default`` is the default
    of that key, our assumption for this architecture; the config declares the key with it,
    so the value lives beside the learning rule it tunes.  It stays ``None`` for a controller
    that reads a key another architecture declares.
    """

    name: str
    blocks: tuple[Block, ...]
    n_state: int
    step: Any  # a numba dispatcher: step(S, n) on a lane buffer, see the module docstring
    learns: bool
    description: str
    learning_rate_setting: str | None = None  # a [controller] key; None when learns is False
    learning_rate_default: float | None = None  # that key's default, where this module declares it

    def __post_init__(self) -> None:
        # a learning controller without a rate would silently learn nothing (R_LR = 0)
        if self.learns != (self.learning_rate_setting is not None):
            raise ValueError(
                f"controller {self.name!r}: learning_rate_setting must name a [controller] key "
                f"exactly when learns is true (learns={self.learns}, "
                f"learning_rate_setting={self.learning_rate_setting!r})")
        if self.learning_rate_default is not None and self.learning_rate_setting is None:
            raise ValueError(f"controller {self.name!r}: learning_rate_default without a "
                             "learning_rate_setting to declare")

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
            raise ValueError(f"{self.name} genomes have {self.n_genes} genes, got {genome.shape[-1]}")
        return {b.name: genome[..., b.start:b.stop].reshape(genome.shape[:-1] + (b.rows, b.cols))
                for b in self.blocks}

    def layout_table(self) -> str:
        """The genome layout gene by gene, as a text table (for docs and `--help`)."""
        lines = [f"{self.name}: {self.n_genes} genes"]
        for b in self.blocks:
            lines.append(f"  genes {b.start:3d}-{b.stop - 1:3d}  {b.name:3s} {b.rows}x{b.cols}: "
                         f"rows = {b.rows_are}; columns = {b.cols_are}; gene = start + row*{b.cols} + col")
        return "\n".join(lines)
