#!/usr/bin/env python3
"""The whole protocol's throughput against the kernel's own, in one sitting.

    python scripts/bench_protocol.py [--out runs/bench_paper] [--scale paper] [--keep]

Runs the yardstick, `anticipate bench --arch aaa --json`, then `anticipate reproduce --scale
paper` into a fresh directory (kernels compiled first, not timed), then the bench and the
yardstick again, and prints each phase of reproduce's timing.json as robot-steps/s and as a
ratio to the mean of the two bench rates.  The machines are noisy: compare the ratios.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "anticipate.cli"]


def _last_json(cmd: list[str]) -> dict:
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_protocol")
    ap.add_argument("--scale", default="paper", choices=("paper", "quick"))
    ap.add_argument("--yardstick", type=Path,
                    default=ROOT.parent / "shared" / "bench" / "yardstick.py")
    ap.add_argument("--keep", action="store_true", help="keep the reproduction's directory")
    args = ap.parse_args()
    ystick = [sys.executable, str(args.yardstick)]
    subprocess.run([*CLI, "compile"], check=True, capture_output=True)
    y0 = _last_json(ystick)["yardstick_robot_steps_per_s"]
    b0 = _last_json([*CLI, "bench", "--arch", "aaa", "--json"])["robot_steps_per_s"]
    shutil.rmtree(args.out, ignore_errors=True)
    subprocess.run([*CLI, "reproduce", "--scale", args.scale, "--out", str(args.out), "--quiet"],
                   check=True)
    timing = json.loads((args.out / "timing.json").read_text())
    b1 = _last_json([*CLI, "bench", "--arch", "aaa", "--json"])["robot_steps_per_s"]
    y1 = _last_json(ystick)["yardstick_robot_steps_per_s"]
    bench = statistics.mean((b0, b1))
    print(f"yardstick {y0 / 1e6:.2f}, {y1 / 1e6:.2f} M robot-steps/s; "
          f"bench aaa {b0 / 1e6:.2f}, {b1 / 1e6:.2f} M/s (mean {bench / 1e6:.2f} M/s, "
          f"{bench / statistics.mean((y0, y1)):.1f}x yardstick)")
    for name, ph in [*timing["phases"].items(), ("total", timing["total"])]:
        if ph["robot_steps"]:
            rate = ph["robot_steps_per_s"]
            print(f"{name:13s} {ph['seconds']:8.1f} s {ph['robot_steps'] / 1e6:9.1f} M steps "
                  f"{rate / 1e6:7.2f} M/s = {rate / bench:4.2f} x bench")
        else:
            print(f"{name:13s} {ph['seconds']:8.1f} s")
    print(json.dumps({"yardstick": [y0, y1], "bench_aaa": [b0, b1], "timing": timing}))
    if not args.keep:
        shutil.rmtree(args.out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
