#!/usr/bin/env python3
"""The whole protocol's throughput against the kernel's own, in one sitting.

    python scripts/bench_protocol.py [--out runs/bench_protocol] [--scale paper] [--keep]
                                     [--archs aaa,autoteaching,reactive]

Runs the yardstick and `anticipate bench --arch A --json` for each architecture, then
`anticipate reproduce --scale paper` into a fresh directory (kernels compiled first, not
timed), then the benches and the yardstick again.  It prints each phase of reproduce's
timing.json, for each architecture, as robot-steps/s and as a ratio to the mean of that
architecture's own two bench rates, and the wall time against the evolve phase.  The
extended lives run beside the other phases: their seconds overlap the others'.  The machines
are noisy: compare the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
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


def _benches(archs: list[str]) -> dict[str, float]:
    return {a: _last_json([*CLI, "bench", "--arch", a, "--json"])["robot_steps_per_s"]
            for a in archs}


def _by_generations(d: Path, threads: int, edges: tuple[int, ...] = (0, 10, 50, 200)) -> list:
    """(first, end, robot-steps/s) of an architecture's runs over generation spans, from their
    timing.csv (each run's share of its kernel call's seconds, by robot-steps).  The runs'
    calls go on ``threads`` threads at once, one kernel thread each (protocol.lockstep), so
    their seconds add up to thread-seconds: the rate is per thread, times ``threads``."""
    seconds: dict[int, float] = {}
    steps: dict[int, int] = {}
    for f in sorted(d.glob("seed*/timing.csv")):
        for line in f.read_text().splitlines()[1:]:
            g, sec, n = line.split(",")
            seconds[int(g)] = seconds.get(int(g), 0.0) + float(sec)
            steps[int(g)] = steps.get(int(g), 0) + int(n)
    out = []
    for lo, hi in zip(edges, edges[1:], strict=False):
        sec = sum(v for g, v in seconds.items() if lo <= g < hi)
        if sec > 0:
            out.append((lo, hi, threads * sum(v for g, v in steps.items() if lo <= g < hi) / sec))
    return out


def timing_runs(out: Path) -> int:
    """The runs of each architecture in a reproduction (its reproduce.json)."""
    return int(json.loads((out / "reproduce.json").read_text())["runs"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_protocol")
    ap.add_argument("--scale", default="paper", choices=("paper", "quick"))
    ap.add_argument("--archs", default="aaa,autoteaching,reactive")
    ap.add_argument("--yardstick", type=Path,
                    default=ROOT / "scripts" / "yardstick.py")
    ap.add_argument("--keep", action="store_true", help="keep the reproduction's directory")
    args = ap.parse_args()
    archs = args.archs.split(",")
    ystick = [sys.executable, str(args.yardstick)]
    subprocess.run([*CLI, "compile", "--archs", args.archs], check=True, capture_output=True)
    y0 = _last_json(ystick)["yardstick_robot_steps_per_s"]
    b0 = _benches(archs)
    shutil.rmtree(args.out, ignore_errors=True)
    subprocess.run([*CLI, "reproduce", "--scale", args.scale, "--out", str(args.out),
                    "--archs", args.archs, "--quiet"], check=True)
    timing = json.loads((args.out / "timing.json").read_text())
    b1 = _benches(archs)
    y1 = _last_json(ystick)["yardstick_robot_steps_per_s"]
    y = statistics.mean((y0, y1))
    bench = {a: statistics.mean((b0[a], b1[a])) for a in archs}
    print(f"yardstick {y0 / 1e6:.2f}, {y1 / 1e6:.2f} M robot-steps/s")
    for a in archs:
        print(f"bench {a:13s} {b0[a] / 1e6:6.2f}, {b1[a] / 1e6:6.2f} M/s "
              f"(mean {bench[a] / 1e6:.2f} M/s = {bench[a] / y:.1f}x yardstick)")
    for a, phases in timing["archs"].items():
        for name, ph in phases.items():
            if ph["robot_steps"]:
                rate = ph["robot_steps_per_s"]
                print(f"{a:13s} {name:12s} {ph['seconds']:8.1f} s "
                      f"{ph['robot_steps'] / 1e6:9.1f} M steps {rate / 1e6:7.2f} M/s = "
                      f"{rate / bench[a]:4.2f} x its bench")
    for name, ph in timing["phases"].items():
        if not ph["robot_steps"] and ph["seconds"]:
            print(f"{'':13s} {name:12s} {ph['seconds']:8.1f} s")
    # reproduce's evolutions run on every core, one kernel thread each (run.threads = 0)
    threads = min(len(os.sched_getaffinity(0)), timing_runs(args.out))
    for a in archs:  # by generation: early lives are short and unequal
        spans = _by_generations(args.out / "evolve" / a, threads)
        print(f"{a:13s} evolve by generation: " + ", ".join(
            f"{lo}-{hi - 1}: {r / 1e6:.2f} M/s = {r / bench[a]:.2f} x" for lo, hi, r in spans))
    tot, ev = timing["total"], timing["phases"]["evolve"]
    print(f"total {tot['seconds']:.1f} s ({timing['compile_s']:.1f} s compiling) = "
          f"{tot['seconds'] / ev['seconds']:.2f} x the evolve phase ({ev['seconds']:.1f} s); "
          f"{tot['robot_steps'] / 1e6:.1f} M steps at {tot['robot_steps_per_s'] / 1e6:.2f} M/s")
    print(json.dumps({"yardstick": [y0, y1], "bench": [b0, b1], "timing": timing}))
    if not args.keep:
        shutil.rmtree(args.out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
