"""The kernel's lane loops compile to 256-bit SIMD code (docs/performance.md).

A loop over the lanes that the compiler leaves scalar still gives the right bits, so no other
test notices it; it only runs several times slower.  These tests compile the all-lanes float32
sensing loop, the move and wall test, and AAA's step, and count the packed 256-bit (ymm)
floating-point instructions in each.  Measured on an AVX2 machine (AMD EPYC): sensing 838, move
127, AAA's step 2,572; the sensing loop with the noise inside and the move loop with int64
event codes were scalar: 6 and 3.
"""

from __future__ import annotations

import re

import numba as nb
import numpy as np
import pytest

from anticipate import controllers, kernel, tasks
from anticipate.kernel import build, loop
from anticipate.sim import lanes
from anticipate.sim.rng import NORMAL_TABLES


def _has_avx2() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return " avx2" in f.read()
    except OSError:
        return False


pytestmark = pytest.mark.skipif(not _has_avx2(), reason="counts AVX2 (ymm) instructions")

JIT = dict(cache=False, error_model="numpy", fastmath={"contract"})
PACKED = re.compile(r"^\s+v\w+ps\s.*%ymm", re.M)  # a packed float32 op on 256-bit registers


def _packed(fn) -> int:
    return len(PACKED.findall("\n".join(fn.inspect_asm().values())))


def _phases():
    task = tasks.get("target")
    consts = {"MODEL": 0, "REAL": np.float32, "FULL": True,
              "NORMAL_TABLE": NORMAL_TABLES["float32"], "TASK_START": task.start,
              "TASK_UPDATE": task.update, "TASK_SENSE": task.sense,
              "TASK_TABLE_SENSE": task.table_sense, "SEES_OBJECT": task.sees_object}
    sense = nb.njit(**JIT)(build.bind(loop._sense, "_sense_simd_test", consts))
    act = nb.njit(**JIT)(build.bind(loop._act, "_act_simd_test", consts))
    return sense, act


def test_sensing_move_and_aaa_step_are_simd():
    params = kernel.KernelParams(noise_sigma=0.03)
    sc, curve, _ = params.scalars()
    r = np.float32
    w = loop.SimdScalars(r(sc.width), r(sc.height), r(sc.radius), r(sc.wheel_base), r(sc.dt),
                         r(sc.max_speed), r(sc.target_radius), r(sc.noise_sigma),
                         r(sc.epoch_steps))
    ctrl = controllers.get("aaa")
    S = lanes.new_buffer(ctrl, np.zeros((1, ctrl.n_genes)), np.float32)
    S[lanes.R_IRHO * lanes.LANES:(lanes.R_IRHO + 1) * lanes.LANES] = 1.0
    Z = np.zeros(8 * lanes.LANES, np.float32)
    nkey = np.arange(lanes.LANES, dtype=np.uint64)
    sense, act = _phases()
    step = ctrl.step

    @nb.njit(**JIT)
    def run_sense(S, Z, nkey, w, p, tp):
        sense(S, Z, nkey, 0, w, p, tp)

    @nb.njit(**JIT)
    def run_act(S, w):
        return act(S, w)

    @nb.njit(**JIT)
    def run_step(S):
        step(S, lanes.LANES)

    run_sense(S, Z, nkey, w, curve, params.task_data().scalars)
    run_act(S, w)
    run_step(S)
    counts = {"sense": _packed(run_sense), "act": _packed(run_act), "aaa step": _packed(run_step)}
    assert counts["sense"] >= 400, counts
    assert counts["act"] >= 80, counts
    assert counts["aaa step"] >= 700, counts
