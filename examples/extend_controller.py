"""A new architecture from outside the package: one module and one ``register`` line.

The controller here is a Braitenberg-style net: the 4 IR pair means straight to the 2 motors
through sigmoid units, no hidden layer, no learning (10 genes).  Registering it makes
``--arch braitenberg`` and ``controller.arch = "braitenberg"`` valid everywhere; the kernel
compiles itself for it on first use (10-60 s the first time, well under a second from the
cache afterwards).

    python examples/extend_controller.py --generations 2 --out /tmp/braitenberg

It evolves the controller at the ``quick`` preset's budget, then lives its champion's long
life, and prints both.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import anticipate
from anticipate import controllers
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
from anticipate.sim.jit import helper  # the package's compile flags
from anticipate.sim.math import like  # a constant in the buffer's float type

# the genome: one 2 x 5 matrix, motors (rows) x [s0..s3, bias] (columns)
BLOCKS = layout(Block("W", 2, 5, "motors (left, right)", "[s0..s3, bias]"))
# what the compiled step reads: plain integers and a tuple of them (numba freezes module
# globals at compile time; it cannot read a Block)
W_ROW, W_COLS = W0 + BLOCKS[0].start, BLOCKS[0].cols  # first lane-buffer row of W, columns
ROWS_IN = tuple(R_IN0 + i for i in range(4))  # the lane-buffer rows of the 4 inputs


@helper
def step(S, n):
    """One step of lanes 0..n-1: inputs -> sigmoid motors; no learning, so no error."""
    sigmoid_layer(S, n, 2, W_ROW, W_COLS, ROWS_IN, R_OUT0)
    err = row(S, R_ERR)
    zero = like(S, 0.0)  # a bare 0.0 is float64 and would widen a float32 kernel
    for k in range(n):
        err[k] = zero


CONTROLLER = controllers.register(Controller(
    name="braitenberg",
    blocks=BLOCKS,
    n_state=0,  # no scratch rows: nothing is kept from one step to the next
    step=step,
    learns=False,
    description="4-2 sigmoid net, sensors straight to the motors, no learning",
))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--generations", type=int, default=5, help="generations of evolution")
    p.add_argument("--epochs", type=int, default=20, help="epochs of the champion's long life")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="extend-controller-"))

    print(CONTROLLER.layout_table())
    cfg = anticipate.load_config("quick", overrides=[
        "controller.arch=braitenberg", f"evolution.generations={args.generations}"])
    anticipate.evolve(cfg, out / "run", progress=False)  # `anticipate evolve --arch braitenberg`
    champion = anticipate.load_champion(out / "run")
    print(f"{champion.arch} champion: {champion.genome.size} genes, "
          f"re-evaluation score {champion.score:.1f}")
    life = anticipate.longrun(out / "run", epochs=args.epochs, schedule="alternate:10",
                              out=out / "life", progress=False)
    print(f"long life: {life['crashes']} crashes in {life['epochs']} epochs")
    print(f"wrote {out / 'run' / 'champion.npz'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
