#!/usr/bin/env python3
"""The kernel's step cut into its phases, each timed alone on one core: sensing (the IR
curves, noise and pair means: ``_sense``), the controller's step (learn and act), the move
and wall test (``_act``) and the task's test.

    python scripts/bench_parts.py [--arch aaa] [--calls 4000] [--repeats 5]

Each phase runs ``--calls`` times over one full lane buffer (all LANES lanes, the all-lanes
kernel's compiled loops, float32) inside one compiled loop, so no Python call is timed; the
robots start at random poses in the arena with random genomes, learning and noise on.  Prints
ns per robot-step of each phase (best of the repeats, by process CPU time) and their sum.
The sum is close to, but not, the kernel's own rate (``scripts/bench_kernel.py``): the
kernel adds the epoch ends, the next lives' starts and the loop between phases.  For the
roofline in docs/performance.md.
"""

from __future__ import annotations

import argparse
import inspect
import time

import numba as nb
import numpy as np

from anticipate import controllers, kernel, tasks
from anticipate.config import ControllerConfig
from anticipate.kernel import build, loop
from anticipate.kernel.loop import SimdScalars
from anticipate.sim import lanes
from anticipate.sim._math import PRECISIONS
from anticipate.sim.rng import NORMAL_TABLES


def _phases(controller, task_name: str):
    """The compiled phase functions of the all-lanes float32 kernel of ``controller``."""
    task = tasks.get(task_name)
    consts = {"MODEL": 0, "REAL": np.float32, "FULL": True,
              "NORMAL_TABLE": NORMAL_TABLES["float32"], "TASK_START": task.start,
              "TASK_UPDATE": task.update, "TASK_SENSE": task.sense,
              "TASK_TABLE_SENSE": task.table_sense, "SEES_OBJECT": task.sees_object}
    jit = nb.njit(cache=False, error_model="numpy", fastmath={"contract"}, nogil=True)
    sense = jit(build.bind(loop._sense, "_sense_parts", consts))
    act = jit(build.bind(loop._act, "_act_parts", consts))
    step = controller.step
    update = task.update

    if "Z" in inspect.signature(loop._sense).parameters:
        @nb.njit(cache=False, error_model="numpy", fastmath={"contract"})
        def time_sense(S, Z, nkey, w, p, tp, calls):
            for _ in range(calls):
                sense(S, Z, nkey, 0, w, p, tp)
    else:  # a kernel before the noise had its own loop (for A/B runs at older commits)
        @nb.njit(cache=False, error_model="numpy", fastmath={"contract"})
        def time_sense(S, Z, nkey, w, p, tp, calls):
            for _ in range(calls):
                sense(S, nkey, 0, w, p, tp)

    @nb.njit(cache=False, error_model="numpy", fastmath={"contract"})
    def time_step(S, calls):
        for _ in range(calls):
            step(S, lanes.LANES)

    @nb.njit(cache=False, error_model="numpy", fastmath={"contract"})
    def time_act(S, w, calls):
        n = 0
        for _ in range(calls):
            n += act(S, w)
        return n

    @nb.njit(cache=False, error_model="numpy", fastmath={"contract"})
    def time_update(S, TS, w, tp, path, calls):
        n = 0
        for _ in range(calls):
            n += update(S, TS, lanes.LANES, w, tp, path)
        return n

    return time_sense, time_step, time_act, time_update


def asm_summary(text: str) -> str:
    """Counts of the instruction kinds that tell whether a loop is SIMD code."""
    ops = [ln.split()[0] for ln in text.splitlines()
           if ln.startswith("\t") and ln.strip() and not ln.strip().startswith((".", "#"))]
    ymm = sum("ymm" in ln for ln in text.splitlines())
    kinds = {
        "ymm (256-bit) instructions": ymm,
        "packed fp (..ps)": sum(o.endswith("ps") and o.startswith("v") for o in ops),
        "scalar fp (..ss)": sum(o.endswith("ss") and o.startswith("v") for o in ops),
        "fma": sum("fmadd" in o or "fmsub" in o for o in ops),
        "div/sqrt": sum(o.startswith(("vdiv", "vsqrt")) for o in ops),
        "gathers": sum("gather" in o for o in ops),
        "vpmuludq": sum(o == "vpmuludq" for o in ops),
        "calls": sum(o.startswith("call") for o in ops),
        "instructions": len(ops),
    }
    return ", ".join(f"{k} {v}" for k, v in kinds.items())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arch", default="aaa")
    ap.add_argument("--task", default="target")
    ap.add_argument("--calls", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--asm", help="write each phase's compiled assembly to ASM.<phase>.s and "
                    "count its vector instructions")
    a = ap.parse_args()
    ctrl = controllers.get(a.arch)
    params = kernel.KernelParams(noise_sigma=0.03, task=a.task,
                                 learning_rate=ControllerConfig(arch=ctrl.name).learning_rate)
    sc, curve, _ = params.scalars()
    real = PRECISIONS["float32"]
    w = SimdScalars(real(sc.width), real(sc.height), real(sc.radius), real(sc.wheel_base),
                    real(sc.dt), real(sc.max_speed), real(sc.target_radius),
                    real(sc.noise_sigma), real(sc.epoch_steps))
    td = params.task_data()
    rng = np.random.default_rng(0)
    L = lanes.LANES
    genomes = rng.uniform(-1, 1, (L, ctrl.n_genes))
    S = lanes.new_buffer(ctrl, genomes, np.float32)

    def put(r, v):
        S[r * L:(r + 1) * L] = v

    m = sc.radius + 0.01
    put(lanes.R_X, rng.uniform(m, sc.width - m, L))
    put(lanes.R_Y, rng.uniform(m, sc.height - m, L))
    th = rng.uniform(-np.pi, np.pi, L)
    put(lanes.R_TH, th)
    put(lanes.R_C, np.cos(th))
    put(lanes.R_S, np.sin(th))
    put(lanes.R_IRHO, 1.0)
    put(lanes.R_TX, 0.3)
    put(lanes.R_TY, 0.1)
    agent, model = params.rates
    put(lanes.R_LR, agent)
    put(lanes.R_LR2, model)
    TS = np.zeros(max(td.words, 1) * L, dtype=np.int64)
    nkey = rng.integers(0, 2**63, L).astype(np.uint64)
    Z = np.zeros(8 * L, dtype=np.float32)
    time_sense, time_step, time_act, time_update = _phases(ctrl, a.task)
    S0 = S.copy()
    runs = {
        "sense (IR curves, noise, pair means)": lambda c: time_sense(S, Z, nkey, w, curve,
                                                                      td.scalars, c),
        f"step ({ctrl.name})": lambda c: time_step(S, c),
        "act (move, wall test)": lambda c: time_act(S, w, c),
        f"task ({a.task})": lambda c: time_update(S, TS, w, td.scalars, td.path, c),
    }
    for fn in runs.values():
        fn(1)  # compile
        S[:] = S0
    if a.asm:
        for name, fn in zip(("sense", "step", "act", "task"),
                            (time_sense, time_step, time_act, time_update), strict=True):
            text = "\n".join(fn.inspect_asm().values())
            with open(f"{a.asm}.{name}.s", "w") as f:
                f.write(text)
            print(f"{name}: {asm_summary(text)}")
    total = 0.0
    print(f"{ctrl.name}, {L} lanes, float32, {a.calls} calls x {a.repeats} repeats "
          "(ns per robot-step, best by CPU time):")
    for name, fn in runs.items():
        best = np.inf
        for _ in range(a.repeats):
            S[:] = S0
            c0 = time.process_time()
            fn(a.calls)
            best = min(best, time.process_time() - c0)
        ns = best / (a.calls * L) * 1e9
        total += ns
        print(f"  {name:40s} {ns:7.2f}")
    print(f"  {'sum':40s} {total:7.2f}  (= {1e3 / total:.1f} M robot-steps/s)")


if __name__ == "__main__":
    main()
