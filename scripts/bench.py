#!/usr/bin/env python3
"""Kernel throughput as a ratio to the fixed yardstick, both measured in this one run.

    python scripts/bench.py [--robots 10000] [--steps 500] [--archs aaa,autoteaching,reactive]
                            [--tasks target,area,tracking]
                            [--yardstick scripts/yardstick.py] [--evolve]

Runs the yardstick (plain numpy, batched AAA-like workload), then `anticipate bench --json`
for each architecture, then the yardstick again, and prints robot-steps/s and the ratio to the
mean of the two yardstick runs (the machines are noisy: compare ratios, not absolute figures).
With --evolve it also times one paper-scale `anticipate evolve --arch aaa` (200 generations).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu_model  # scripts/_machine.py, beside this script

ROOT = Path(__file__).resolve().parents[1]


def yardstick(path: Path) -> float:
    out = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["yardstick_robot_steps_per_s"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--archs", default="aaa,autoteaching,reactive")
    ap.add_argument("--tasks", default="target", help="comma-separated task.kind values")
    ap.add_argument("--yardstick", type=Path,
                    default=ROOT / "scripts" / "yardstick.py")
    ap.add_argument("--evolve", action="store_true", help="also time a paper-scale evolve run")
    args = ap.parse_args()
    if not args.yardstick.exists():
        print(f"yardstick not found at {args.yardstick}; pass --yardstick", file=sys.stderr)
        return 2
    y0 = yardstick(args.yardstick)
    results = []
    for arch in args.archs.split(","):
        out = subprocess.run([sys.executable, "-m", "anticipate.cli", "bench", "--arch", arch,
                              "--task", args.tasks,
                              "--robots", str(args.robots), "--steps", str(args.steps), "--json"],
                             capture_output=True, text=True, check=True)
        results += [json.loads(line) for line in out.stdout.strip().splitlines()]
    y1 = yardstick(args.yardstick)
    y = 0.5 * (y0 + y1)
    print(f"cpu: {cpu_model()}")
    print(f"yardstick: {y / 1e6:.2f} M robot-steps/s (runs: {y0 / 1e6:.2f}, {y1 / 1e6:.2f})")
    for r in results:
        print(f"{r['arch']:13s} {r.get('task', 'target'):9s} "
              f"{r['robot_steps_per_s'] / 1e6:7.2f} M robot-steps/s  "
              f"= {r['robot_steps_per_s'] / y:5.1f} x yardstick   "
              f"(compile/load {r['compile_s']} s)")
    if args.evolve:
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "anticipate.cli", "evolve", "--arch", "aaa",
                            "--seed", "1", "--out", f"{d}/run", "--quiet"], check=True)
            print(f"evolve aaa, 200 generations (paper scale): {time.perf_counter() - t0:.1f} s "
                  "(incl. start-up and the final re-evaluation)")
    print(json.dumps({"cpu": cpu_model(), "yardstick": y, "kernels": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
