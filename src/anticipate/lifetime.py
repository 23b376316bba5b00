"""The compiled hot loop: many robots live many epochs while they learn.

:func:`run_lives` is the one evaluation seam of the project.  It takes genomes, a wall colour
for every (life, epoch), a start key and a noise key per life, and returns for every
(life, epoch) the outcome (target / crash / timeout), the step it happened, the epoch
fitness, the mean learning error and the weight norm at the epoch's end, and per life the
final weights (learning carries over from epoch to epoch of a life: a life is many epochs).

Step order (SPEC §1): sense s_t -> the controller learns from its previous step (AAA: not on
an epoch's first step) and acts -> move -> crash test, then target test.

How it is fast: lives are cut into *units* (one per parallel task); a unit runs ``LANES``
robots side by side in struct-of-arrays form, robot index innermost, so every operation of a
step is one short SIMD loop over the lanes (no libm calls inside, see :mod:`anticipate._math`).
The loops compute in float32 by default (``KernelParams.precision``, config ``run.precision``):
8 lanes a 256-bit instruction and a lane buffer that fits the L1 cache.  When a unit holds
enough lives, every loop runs over all LANES lanes, a trip count known at compile time, so it
is straight SIMD code without remainder loops or run-time overlap checks (2x faster than a
run-time count, measured); a unit of a few lives (the long lives of 11 champions) uses a second
kernel whose loops stop at the active lanes.  When a lane's life ends it takes the unit's next
life, so short lives (early crashes) waste no lanes.

Why it is deterministic: every random number is a hash of (life key, epoch, step, stream)
(:mod:`anticipate.rng`), and a life's arithmetic does not depend on its lane, unit or thread.
The same inputs give bit-identical outputs for any batch size, chunking, thread count or lane
mode.

The kernel is compiled once per controller (the controller's step function is bound in as a
global) and cached on disk; the first compilation is announced on stderr.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
import subprocess
import sys
import time
import types
from dataclasses import dataclass, field, replace

import numba as nb
import numpy as np

from anticipate import _math, rng, sensing, sensors, world
from anticipate.controllers import Controller
from anticipate.controllers.base import (
    LANES, R_ERR, R_FIRST, R_IN0, R_LANES, R_LR, R_OUT0, R_OUT1, W0, active_lanes, ix,
)
from anticipate._math import PRECISIONS, like
from anticipate.rng import NORMAL_TABLE, NORMAL_TABLES, counter, uniform
from anticipate.sensing import (
    DARK, MODEL_CURVE, add_noise, curve_sensor, noise_normals, pair_means, table_sensor,
)
from anticipate.world import in_target, move, start_pose, target_position, touches_wall, wheel_speeds

# outcome codes
TIMEOUT = 0
TARGET = 1
CRASH = 2
OUTCOMES = ("timeout", "target", "crash")

# float parameters of the kernel, by index
F_WIDTH, F_HEIGHT, F_RADIUS, F_BASE, F_DT, F_VMAX, F_TRADIUS, F_MARGIN, F_SIGMA, F_DARK, F_LR, \
    F_TABLE_FIRST, F_TABLE_STEP = range(13)
N_FPARAMS = 13
# integer parameters
I_STEPS, I_MODEL, I_EPOCH0 = range(3)
N_IPARAMS = 3

#: fields of a trace row (one row a step of a traced epoch)
TRACE_FIELDS = ("step", "x", "y", "th", "target_x", "target_y",
                "r0", "r1", "r2", "r3", "r4", "r5", "r6", "r7",
                "in0", "in1", "in2", "in3", "out0", "out1", "error", "weight_norm", "event")
N_TRACE = len(TRACE_FIELDS)
_TR = {name: i for i, name in enumerate(TRACE_FIELDS)}
TR_STEP, TR_X, TR_Y, TR_TH, TR_TX, TR_TY, TR_R0 = (_TR[n] for n in ("step", "x", "y", "th", "target_x", "target_y", "r0"))
TR_IN0, TR_OUT0, TR_ERR, TR_WN, TR_EV = (_TR[n] for n in ("in0", "out0", "error", "weight_norm", "event"))

MAX_START_ATTEMPTS = 1000  # redraws when the robot starts inside the target
#: a unit of at least this many lives runs the all-lanes kernel (compiled_kernel's ``full``):
#: at half the lanes busy it is still about as fast as the active-lanes one
FULL_MIN_LIVES = LANES // 2

# rows of the lane buffer that belong to the kernel (controllers.base: genes start at W0)
R_IN1, R_IN2, R_IN3 = R_IN0 + 1, R_IN0 + 2, R_IN0 + 3
(R_X, R_Y, R_TH, R_C, R_S, R_TX, R_TY, R_IRHO, R_ERRSUM, R_T, R_EPOCH, R_EVENT,
 R_RAW) = range(R_LANES + 1, R_LANES + 14)
assert R_RAW + 8 <= W0

EV_NONE, EV_TARGET, EV_CRASH, EV_TIMEOUT = 0, 1, 2, 3


# --------------------------------------------------------------------------------------------
# Kernel templates.  ``STEP`` (the controller's step), ``MODEL`` (the sensor model) and
# ``RUN_UNIT`` are globals bound per controller by :func:`compiled_kernel`; nothing below names
# an architecture.
# --------------------------------------------------------------------------------------------

def _start_epoch(S, k, life, epoch, epoch0, start_keys, colours, fp):
    """Draw the start pose and target of (life, epoch) into lane k (scalar code, libm ok);
    the draw is keyed by the absolute epoch ``epoch0 + epoch``."""
    key = start_keys[life]
    ea = epoch0 + epoch
    width, height = fp[F_WIDTH], fp[F_HEIGHT]
    for attempt in range(MAX_START_ATTEMPTS):
        x, y, th = start_pose(uniform(key, counter(ea, attempt, 0)),
                              uniform(key, counter(ea, attempt, 1)),
                              uniform(key, counter(ea, attempt, 2)),
                              width, height, fp[F_RADIUS], fp[F_MARGIN])
        gx, gy = target_position(uniform(key, counter(ea, attempt, 3)),
                                 uniform(key, counter(ea, attempt, 4)),
                                 width, height, fp[F_TRADIUS])
        if not in_target(x, y, gx, gy, fp[F_TRADIUS]):
            break
    S[ix(R_X, k)] = x
    S[ix(R_Y, k)] = y
    S[ix(R_TH, k)] = th
    th = np.float64(S[ix(R_TH, k)])  # of the heading as stored (rounded to the kernel's type)
    S[ix(R_C, k)] = math.cos(th)
    S[ix(R_S, k)] = math.sin(th)
    S[ix(R_TX, k)] = gx
    S[ix(R_TY, k)] = gy
    S[ix(R_IRHO, k)] = 1.0 / fp[F_DARK] if colours[life, epoch] == DARK else 1.0
    S[ix(R_T, k)] = 0.0
    S[ix(R_EPOCH, k)] = epoch
    S[ix(R_ERRSUM, k)] = 0.0


def _weight_norm(S, k, n_genes):
    acc = 0.0
    for g in range(n_genes):
        v = np.float64(S[ix(W0 + g, k)])
        acc += v * v
    return math.sqrt(acc)


def _sense(S, nkey, epoch0, width, height, radius, sigma, p):
    """Sensors, noise and pair means of every robot: a SIMD loop."""
    n = LANES if FULL else active_lanes(S)  # noqa: F821  (see _simd_step)
    for k in range(n):
        t = S[ix(R_T, k)] + like(S, 1.0)
        x = S[ix(R_X, k)]
        y = S[ix(R_Y, k)]
        c = S[ix(R_C, k)]
        s = S[ix(R_S, k)]
        ir = S[ix(R_IRHO, k)]
        if MODEL == MODEL_CURVE:  # noqa: F821  (a compile-time constant)
            r0 = curve_sensor(0, x, y, c, s, ir, width, height, radius, p)
            r1 = curve_sensor(1, x, y, c, s, ir, width, height, radius, p)
            r2 = curve_sensor(2, x, y, c, s, ir, width, height, radius, p)
            r3 = curve_sensor(3, x, y, c, s, ir, width, height, radius, p)
            r4 = curve_sensor(4, x, y, c, s, ir, width, height, radius, p)
            r5 = curve_sensor(5, x, y, c, s, ir, width, height, radius, p)
            r6 = curve_sensor(6, x, y, c, s, ir, width, height, radius, p)
            r7 = curve_sensor(7, x, y, c, s, ir, width, height, radius, p)
        else:  # the table readings were filled in lane by lane before this loop
            r0 = S[ix(R_RAW + 0, k)]
            r1 = S[ix(R_RAW + 1, k)]
            r2 = S[ix(R_RAW + 2, k)]
            r3 = S[ix(R_RAW + 3, k)]
            r4 = S[ix(R_RAW + 4, k)]
            r5 = S[ix(R_RAW + 5, k)]
            r6 = S[ix(R_RAW + 6, k)]
            r7 = S[ix(R_RAW + 7, k)]
        z0, z1, z2, z3, z4, z5, z6, z7 = noise_normals(nkey[k], epoch0 + np.int64(S[ix(R_EPOCH, k)]),
                                                       np.int64(t), NORMAL_TABLE)
        r0 = add_noise(r0, z0, sigma)
        r1 = add_noise(r1, z1, sigma)
        r2 = add_noise(r2, z2, sigma)
        r3 = add_noise(r3, z3, sigma)
        r4 = add_noise(r4, z4, sigma)
        r5 = add_noise(r5, z5, sigma)
        r6 = add_noise(r6, z6, sigma)
        r7 = add_noise(r7, z7, sigma)
        s0, s1, s2, s3 = pair_means(r0, r1, r2, r3, r4, r5, r6, r7)
        S[ix(R_RAW + 0, k)] = r0
        S[ix(R_RAW + 1, k)] = r1
        S[ix(R_RAW + 2, k)] = r2
        S[ix(R_RAW + 3, k)] = r3
        S[ix(R_RAW + 4, k)] = r4
        S[ix(R_RAW + 5, k)] = r5
        S[ix(R_RAW + 6, k)] = r6
        S[ix(R_RAW + 7, k)] = r7
        S[ix(R_IN0, k)] = s0
        S[ix(R_IN1, k)] = s1
        S[ix(R_IN2, k)] = s2
        S[ix(R_IN3, k)] = s3
        S[ix(R_FIRST, k)] = like(S, 1.0) if t == like(S, 1.0) else like(S, 0.0)
        S[ix(R_T, k)] = t


def _act(S, n_steps, width, height, radius, base, dt, vmax, tradius):
    """Move every robot by its motor outputs, then the crash and target tests: a SIMD loop."""
    n = LANES if FULL else active_lanes(S)  # noqa: F821  (see _simd_step)
    n_events = 0
    for k in range(n):
        vl, vr = wheel_speeds(S[ix(R_OUT0, k)], S[ix(R_OUT1, k)], vmax)
        x, y, th, c, s = move(S[ix(R_X, k)], S[ix(R_Y, k)], S[ix(R_TH, k)], S[ix(R_C, k)],
                              S[ix(R_S, k)], vl, vr, dt, base)
        ev = EV_TIMEOUT if S[ix(R_T, k)] >= n_steps else EV_NONE
        if in_target(x, y, S[ix(R_TX, k)], S[ix(R_TY, k)], tradius):
            ev = EV_TARGET
        if touches_wall(x, y, radius, width, height):
            ev = EV_CRASH
        n_events += ev != EV_NONE
        S[ix(R_X, k)] = x
        S[ix(R_Y, k)] = y
        S[ix(R_TH, k)] = th
        S[ix(R_C, k)] = c
        S[ix(R_S, k)] = s
        S[ix(R_ERRSUM, k)] += S[ix(R_ERR, k)]
        S[ix(R_EVENT, k)] = ev
    return n_events


def _simd_step(S, nkey, epoch0, n_steps, width, height, radius, base, dt, vmax, tradius, sigma, p):
    """One time step of all LANES robots of a lane buffer (SPEC §1 step order)."""
    # the lanes to compute: the constant LANES in the full-batch kernel (a compile-time trip
    # count: every loop is straight SIMD code), the active lanes in the small-batch one
    n = LANES if FULL else active_lanes(S)  # noqa: F821
    SENSE(S, nkey, epoch0, width, height, radius, sigma, p)  # noqa: F821
    STEP(S, n)  # noqa: F821  the controller: learn and act
    return ACT(S, n_steps, width, height, radius, base, dt, vmax, tradius)  # noqa: F821


def _run_unit(lo, hi, genomes, colours, start_keys, noise_keys, fp, ip, p,
              table_values, n_state,
              outcome, when, err_mean, wnorm, final_w, trace_slot, traces):
    """Live lives lo..hi-1 on one lane buffer, a lane taking the next life when one ends."""
    n_genes = genomes.shape[1]
    n_epochs = colours.shape[1]
    n_steps = ip[I_STEPS]
    epoch0 = ip[I_EPOCH0]
    # the SIMD loops compute in REAL (float32 or float64, bound per kernel)
    width, height, radius = REAL(fp[F_WIDTH]), REAL(fp[F_HEIGHT]), REAL(fp[F_RADIUS])  # noqa: F821
    base, dt, vmax = REAL(fp[F_BASE]), REAL(fp[F_DT]), REAL(fp[F_VMAX])  # noqa: F821
    tradius, sigma, steps_r = REAL(fp[F_TRADIUS]), REAL(fp[F_SIGMA]), REAL(n_steps)  # noqa: F821
    tfirst, tstep = fp[F_TABLE_FIRST], fp[F_TABLE_STEP]
    n_rows = W0 + n_genes + n_state
    S = np.zeros(n_rows * LANES, dtype=REAL)  # noqa: F821
    nkey = np.zeros(LANES, dtype=np.uint64)
    life = np.full(LANES, -1, dtype=np.int64)
    slot = np.full(LANES, -1, dtype=np.int64)
    nxt = lo
    active = 0
    S[ix(R_LANES, 0)] = min(LANES, hi - lo)
    for k in range(LANES):
        if nxt < hi:
            life[k] = nxt
            nkey[k] = noise_keys[nxt]
            S[ix(R_LR, k)] = fp[F_LR]
            for g in range(n_genes):
                S[ix(W0 + g, k)] = genomes[nxt, g]
            _start_epoch(S, k, nxt, 0, epoch0, start_keys, colours, fp)
            slot[k] = trace_slot[nxt, 0]
            nxt += 1
            active += 1
        else:  # an idle lane: a harmless pose in mid-arena, no learning
            S[ix(R_X, k)] = 0.5 * width
            S[ix(R_Y, k)] = 0.5 * height
            S[ix(R_C, k)] = 1.0
            S[ix(R_IRHO, k)] = 1.0
    while active > 0:
        if MODEL != MODEL_CURVE:  # noqa: F821  the table model is not vectorised
            for k in range(LANES):
                for i in range(8):
                    S[ix(R_RAW + i, k)] = table_sensor(
                        i, S[ix(R_X, k)], S[ix(R_Y, k)], S[ix(R_TH, k)], S[ix(R_IRHO, k)],
                        width, height, radius, table_values, tfirst, tstep)
        n_events = SIMD_STEP(S, nkey, epoch0, steps_r, width, height, radius, base, dt, vmax,  # noqa: F821
                             tradius, sigma, p)
        # ---- traces, epoch ends, next lives: scalar code, rare work ---------------------
        for k in range(LANES):
            b = slot[k]
            if b >= 0:
                t = np.int64(S[ix(R_T, k)]) - 1
                row = traces[b, t]
                row[TR_STEP] = t + 1
                row[TR_X] = S[ix(R_X, k)]
                row[TR_Y] = S[ix(R_Y, k)]
                row[TR_TH] = S[ix(R_TH, k)]
                row[TR_TX] = S[ix(R_TX, k)]
                row[TR_TY] = S[ix(R_TY, k)]
                for i in range(8):
                    row[TR_R0 + i] = S[ix(R_RAW + i, k)]
                for i in range(4):
                    row[TR_IN0 + i] = S[ix(R_IN0 + i, k)]
                row[TR_OUT0] = S[ix(R_OUT0, k)]
                row[TR_OUT0 + 1] = S[ix(R_OUT1, k)]
                row[TR_ERR] = S[ix(R_ERR, k)]
                row[TR_WN] = _weight_norm(S, k, n_genes)
                row[TR_EV] = S[ix(R_EVENT, k)]
        if n_events == 0:
            continue
        for k in range(LANES):
            ev = np.int64(S[ix(R_EVENT, k)])
            if ev == EV_NONE or life[k] < 0:
                continue
            li = life[k]
            e = np.int64(S[ix(R_EPOCH, k)])
            t = np.int64(S[ix(R_T, k)])
            outcome[li, e] = TIMEOUT if ev == EV_TIMEOUT else ev
            when[li, e] = t
            err_mean[li, e] = S[ix(R_ERRSUM, k)] / t
            wnorm[li, e] = _weight_norm(S, k, n_genes)
            e += 1
            if e == n_epochs:  # life over: keep its weights, take the next life
                for g in range(n_genes):
                    final_w[li, g] = S[ix(W0 + g, k)]
                if nxt < hi:
                    li = nxt
                    nxt += 1
                    life[k] = li
                    nkey[k] = noise_keys[li]
                    for g in range(n_genes):
                        S[ix(W0 + g, k)] = genomes[li, g]
                    for j in range(n_state):
                        S[ix(W0 + n_genes + j, k)] = 0.0
                    e = 0
                else:
                    life[k] = -1
                    slot[k] = -1
                    S[ix(R_LR, k)] = 0.0  # an idle lane keeps stepping; keep its weights still
                    S[ix(R_T, k)] = 0.0
                    active -= 1
                    continue
            slot[k] = trace_slot[li, e]
            _start_epoch(S, k, li, e, epoch0, start_keys, colours, fp)


def _kernel(unit, genomes, colours, start_keys, noise_keys, fp, ip, p, table_values, n_state,
            outcome, when, err_mean, wnorm, final_w, trace_slot, traces):
    n = genomes.shape[0]
    n_units = (n + unit - 1) // unit
    for u in nb.prange(n_units):
        lo = u * unit
        hi = min(n, lo + unit)
        RUN_UNIT(lo, hi, genomes, colours, start_keys, noise_keys, fp, ip, p,  # noqa: F821
                 table_values, n_state, outcome, when, err_mean, wnorm, final_w,
                 trace_slot, traces)


# --------------------------------------------------------------------------------------------
# Compilation per controller
# --------------------------------------------------------------------------------------------

_HELPERS = {name: obj for name, obj in globals().items()}
_COMPILED: dict[str, object] = {}

#: How the kernel is compiled; code that must compute the kernel's bits outside it (the
#: Gymnasium env, ControllerAgent) uses the same.  "contract" only: a*b + c may become one FMA
#: (10-20 % faster here, measured in pairs); no reassociation, so a lane computes the same bits
#: in SIMD and in scalar code (the batch-size and thread-count determinism tests hold).
KERNEL_JIT = dict(cache=True, error_model="numpy", fastmath={"contract"})


def _source_tag(controller: Controller) -> str:
    """A hash of every source the kernel is built from, so a changed file recompiles."""
    h = hashlib.sha256()
    from anticipate.controllers import base
    for mod in (_math, rng, world, sensors, sensing, base, sys.modules[__name__],
                sys.modules[controller.step.py_func.__module__]):
        h.update(inspect.getsource(mod).encode())
    return h.hexdigest()[:10]


def _bind(fn, name: str, extra: dict) -> types.FunctionType:
    g = dict(_HELPERS)
    g.update(extra)
    f = types.FunctionType(fn.__code__, g, name)
    f.__qualname__ = name
    f.__module__ = __name__
    return f


def compiled_kernel(controller: Controller, model: int = MODEL_CURVE, precision: str = "float32",
                    full: bool = True):
    """The kernel for ``controller``, a sensor model, a precision ("float32" or "float64") and
    a lane mode, compiled (or loaded from the on-disk cache) once per process.

    ``full``: every SIMD loop runs over all LANES lanes, a compile-time trip count (measured:
    ~2x faster than a run-time count, which costs remainder loops and run-time overlap checks
    between rows); else over the unit's active lanes (a batch of a few lives, as the long
    lives of 11 champions, then costs a few lanes, not LANES).  Both compute the same bits."""
    key = (controller.name, model, precision, full)
    if key in _COMPILED:
        return _COMPILED[key]
    real = PRECISIONS[precision]
    tag = f"{controller.name}_m{model}_{precision}_{'full' if full else 'part'}_{_source_tag(controller)}"
    jit = KERNEL_JIT
    start_epoch = nb.njit(**jit)(_bind(_start_epoch, f"_start_epoch_{tag}", {}))
    weight_norm = nb.njit(**jit)(_bind(_weight_norm, f"_weight_norm_{tag}", {}))
    sense = nb.njit(**jit)(_bind(_sense, f"_sense_{tag}", {
        "MODEL": model, "NORMAL_TABLE": NORMAL_TABLES[precision], "FULL": full}))
    act = nb.njit(**jit)(_bind(_act, f"_act_{tag}", {"FULL": full}))
    simd_step = nb.njit(**jit)(_bind(_simd_step, f"_simd_step_{tag}", {
        "STEP": controller.step, "SENSE": sense, "ACT": act, "FULL": full}))
    run_unit = nb.njit(**jit)(_bind(_run_unit, f"_run_unit_{tag}", {
        "SIMD_STEP": simd_step, "MODEL": model, "REAL": real,
        "_start_epoch": start_epoch, "_weight_norm": weight_norm}))
    kernel = nb.njit(parallel=True, **jit)(_bind(_kernel, f"_kernel_{tag}", {"RUN_UNIT": run_unit}))
    _COMPILED[key] = kernel
    return kernel


_IN_CHILD = False  # True in the child process that compiles a kernel


def _compile_in_child(controller: Controller, model: int, precision: str, full: bool) -> None:
    """Compile a registered controller's kernel in a child process, which writes the on-disk
    cache; this process then loads it from there.

    Why: measured here (numba 0.68), a kernel run in the process that compiled it is 2-3x
    slower than the same kernel loaded from the cache by any later process (reactive: 5-7 vs
    15-21 M robot-steps/s); the cause is not understood.  If the child fails (no writable
    cache, an unregistered controller), this process compiles the kernel itself, as usual.
    """
    from anticipate import controllers as registry

    if _IN_CHILD or registry.REGISTRY.get(controller.name) is not controller:
        return
    code = ("import sys; from anticipate import lifetime; "
            f"lifetime._warm({controller.name!r}, {model}, {precision!r}, {full!r})")
    try:
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=1800)
    except (OSError, subprocess.SubprocessError):
        pass


def _warm(name: str, model: int, precision: str = "float32", full: bool = True) -> None:
    """Compile (and cache) the kernel of ``name`` for a sensor model, a precision and a lane
    mode: a 2-step life."""
    global _IN_CHILD
    from anticipate import controllers as registry

    _IN_CHILD = True
    ctrl = registry.get(name)
    table = None
    if model != MODEL_CURVE:
        table = sensors.SampleTable(n_sensors=8, n_orientations=180, n_distances=20,
                                    first_distance=0.005, distance_step=0.002,
                                    values=np.zeros((20, 180, 8)), path="<warm-up>")
    params = KernelParams(epoch_steps=2, sensor_model="table" if table is not None else "curve",
                          table=table, precision=precision)
    keys = np.arange(2, dtype=np.uint64)
    run_lives(ctrl, np.zeros((2, ctrl.n_genes)), np.zeros((1, 1), np.int8), keys, keys, params,
              announce=False, full=full)


def _is_cached(kernel) -> bool:
    try:
        return os.path.exists(kernel._cache._cache_file._index_path)
    except AttributeError:  # numba internals moved: just say nothing
        return True


# --------------------------------------------------------------------------------------------
# The Python face of the kernel
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class KernelParams:
    """The world, sensor and learning values the kernel needs (see :mod:`anticipate.config`)."""

    arena_width: float = 0.60      # m
    arena_height: float = 0.20     # m
    robot_radius: float = 0.0275   # m
    wheel_base: float = 0.053      # m
    time_step: float = 0.1         # s
    max_speed: float = 0.08        # m/s
    target_radius: float = 0.02    # m
    start_margin: float = 0.001    # m
    epoch_steps: int = 500         # steps
    noise_sigma: float = 0.03      # per sensor, in sensor units
    dark_factor: float = 0.5       # distances to dark walls are divided by this
    learning_rate: float = 0.0     # 0: no learning
    sensor_model: str = "curve"    # "curve" or "table"
    curve_params: tuple[float, ...] = ()  # empty: sensors.CURVE_PARAMS
    table: sensors.SampleTable | None = field(default=None, compare=False)
    precision: str = "float32"     # floating-point type of the kernel's SIMD loops

    def arrays(self) -> tuple[np.ndarray, np.ndarray, tuple[float, ...], np.ndarray]:
        fp = np.zeros(N_FPARAMS)
        fp[F_WIDTH], fp[F_HEIGHT], fp[F_RADIUS] = self.arena_width, self.arena_height, self.robot_radius
        fp[F_BASE], fp[F_DT], fp[F_VMAX] = self.wheel_base, self.time_step, self.max_speed
        fp[F_TRADIUS], fp[F_MARGIN], fp[F_SIGMA] = self.target_radius, self.start_margin, self.noise_sigma
        fp[F_DARK], fp[F_LR] = self.dark_factor, self.learning_rate
        ip = np.zeros(N_IPARAMS, dtype=np.int64)
        ip[I_STEPS] = self.epoch_steps
        ip[I_MODEL] = sensing.MODELS[self.sensor_model]
        if self.epoch_steps >= rng.MAX_STEPS:
            raise ValueError(f"epoch_steps {self.epoch_steps} must be < {rng.MAX_STEPS}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision {self.precision!r} must be one of {sorted(PRECISIONS)}")
        real = PRECISIONS[self.precision]
        # a tuple: the kernel reads the parameters as compile-time-shaped scalars
        curve = tuple(real(v) for v in (self.curve_params or sensors.CURVE_PARAMS))
        if self.sensor_model == "curve" and not sensing.far_walls_out_of_range(
                self.arena_width, self.arena_height, curve[1]):
            raise ValueError(f"arena {self.arena_width} m x {self.arena_height} m is too small for "
                             f"the IR curve: half its shorter side must be >= d_max = {float(curve[1])} m")
        if self.sensor_model == "table":
            if self.table is None:
                raise ValueError("sensor_model 'table' needs a loaded SampleTable")
            values = np.ascontiguousarray(self.table.values, dtype=np.float64)
            fp[F_TABLE_FIRST], fp[F_TABLE_STEP] = self.table.first_distance, self.table.distance_step
        else:
            values = np.zeros((1, 1, 8))
        return fp, ip, curve, values


@dataclass
class Lives:
    """What :func:`run_lives` returns; arrays indexed [life, epoch] unless said otherwise."""

    outcome: np.ndarray      # int8: 0 timeout, 1 target, 2 crash
    step: np.ndarray         # int32: 1-based step of the outcome (epoch_steps on a timeout)
    fitness: np.ndarray      # int32: epoch_steps - step on reaching the target, else 0
    error: np.ndarray        # float64: mean learning error over the epoch's steps
    weight_norm: np.ndarray  # float64: ||w|| at the end of the epoch
    final_weights: np.ndarray  # float64 [life, gene] (values of the kernel's precision)
    traces: np.ndarray       # float64 [trace, step, TRACE_FIELDS]; rows past the end are NaN
    robot_steps: int         # steps simulated in all (for throughput figures)

    @property
    def life_fitness(self) -> np.ndarray:
        """Sum of epoch fitness per life (paper §2.1)."""
        return self.fitness.sum(axis=1, dtype=np.int64)


def default_threads() -> int:
    return nb.config.NUMBA_NUM_THREADS


def run_lives(
    controller: Controller,
    genomes: np.ndarray,
    colours: np.ndarray,
    start_keys: np.ndarray,
    noise_keys: np.ndarray,
    params: KernelParams,
    trace: list[tuple[int, int]] | None = None,
    threads: int = 0,
    unit: int = 0,
    announce: bool = True,
    epoch0: int = 0,
    full: bool | None = None,
) -> Lives:
    """Live ``len(genomes)`` lives of ``colours.shape[1]`` epochs each.

    ``colours[l, e]`` is the wall colour (``sensing.DARK``/``WHITE``) of epoch e of life l
    (a broadcast view is fine); ``start_keys[l]`` and ``noise_keys[l]`` are the uint64 keys of
    life l's start draws and sensor noise (equal start keys = the same starts).  ``trace``
    lists (life, epoch) pairs whose every step is recorded.  ``threads`` 0 means all cores;
    ``unit`` (lives per parallel task, 0 = automatic) changes speed only, never results; so
    does ``full`` (None = automatic: the all-lanes kernel when a unit holds at least
    ``FULL_MIN_LIVES`` lives, see :func:`compiled_kernel`).
    Genomes enter the kernel rounded to its precision (float32 unless ``params.precision`` is
    "float64"); ``final_weights`` hold the kernel's values, so a segment continued from them
    is the same life.
    ``epoch0``: the absolute index of the first epoch, for a life run in segments (start
    draws and noise are keyed by the absolute epoch, so segments of a life run one after the
    other, each from the previous one's final weights, equal the life run in one go).
    """
    genomes = np.ascontiguousarray(genomes, dtype=np.float64)
    if genomes.ndim != 2 or genomes.shape[1] != controller.n_genes:
        raise ValueError(f"{controller.name} needs genomes of shape (n, {controller.n_genes}), "
                         f"got {genomes.shape}")
    n = genomes.shape[0]
    colours = np.ascontiguousarray(np.broadcast_to(colours, (n, np.shape(colours)[-1])), dtype=np.int8)
    n_epochs = colours.shape[1]
    start_keys = np.ascontiguousarray(start_keys, dtype=np.uint64).reshape(n)
    noise_keys = np.ascontiguousarray(noise_keys, dtype=np.uint64).reshape(n)
    fp, ip, curve, values = params.arrays()
    ip[I_EPOCH0] = epoch0
    trace = list(trace or [])
    trace_slot = np.full((n, n_epochs), -1, dtype=np.int64)
    for b, (li, e) in enumerate(trace):
        if not (0 <= li < n and 0 <= e < n_epochs):
            raise ValueError(f"trace ({li}, {e}) outside {n} lives x {n_epochs} epochs")
        trace_slot[li, e] = b
    traces = np.full((max(len(trace), 1), params.epoch_steps, N_TRACE), np.nan)
    outcome = np.zeros((n, n_epochs), dtype=np.int8)
    when = np.zeros((n, n_epochs), dtype=np.int32)
    err_mean = np.zeros((n, n_epochs))
    wnorm = np.zeros((n, n_epochs))
    final_w = np.zeros_like(genomes)
    threads = threads or default_threads()
    if unit <= 0:  # enough tasks to balance the threads, each filling its lanes
        unit = max(-(-n // (4 * threads)), min(LANES, -(-n // threads)))
    if full is None:
        full = min(unit, n) >= FULL_MIN_LIVES
    kernel = compiled_kernel(controller, int(ip[I_MODEL]), params.precision, full)
    fresh = not kernel.signatures and not _is_cached(kernel)
    t0 = time.perf_counter()
    if fresh:
        if announce:
            print(f"anticipate: compiling the {controller.name} kernel (first run only, "
                  "cached on disk afterwards)...", file=sys.stderr, flush=True)
        _compile_in_child(controller, int(ip[I_MODEL]), params.precision, full)
    old_threads = nb.get_num_threads()
    nb.set_num_threads(min(threads, default_threads()))
    try:
        kernel(unit, genomes, colours, start_keys, noise_keys, fp, ip, curve, values,
               controller.n_state,
               outcome, when, err_mean, wnorm, final_w, trace_slot, traces)
    finally:
        nb.set_num_threads(old_threads)
    if fresh and announce:
        print(f"anticipate: compiled in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    fitness = np.where(outcome == TARGET, params.epoch_steps - when, 0).astype(np.int32)
    return Lives(outcome, when, fitness, err_mean, wnorm, final_w,
                 traces[: len(trace)], int(when.sum(dtype=np.int64)))


def throughput(controller: Controller, genomes: np.ndarray, params: KernelParams,
               repeats: int = 3, threads: int = 0,
               full: bool | None = None) -> tuple[float, list[float], list[float]]:
    """Robot-steps per second of one dark-wall epoch a genome (``anticipate bench``).

    A warm-up on the whole batch with 2-step epochs first compiles or loads the kernel variant
    the timed runs use (a warm-up on a few lives would load the other one); then ``repeats``
    timed runs, each with its own keys.  Returns ``(compile_s, wall_rates, cpu_rates)``: the
    warm-up's seconds and the rates by wall clock and by process CPU time.
    """
    n = len(genomes)
    colours = np.zeros((1, 1), np.int8)
    t0 = time.perf_counter()
    run_lives(controller, genomes, colours, rng.life_keys(0, n), rng.life_keys(1, n),
              replace(params, epoch_steps=2), threads=threads, full=full)
    compile_s = time.perf_counter() - t0
    wall, cpu = [], []
    for rep in range(repeats):
        sk, nk = rng.life_keys((rep, 1), n), rng.life_keys((rep, 2), n)
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_lives(controller, genomes, colours, sk, nk, params, threads=threads, full=full)
        wall.append(res.robot_steps / (time.perf_counter() - t0))
        cpu.append(res.robot_steps / (time.process_time() - c0))
    return compile_s, wall, cpu


def start_state(controller: Controller, params: KernelParams, start_key: int, epoch: int,
                colour: int) -> tuple[float, float, float, float, float]:
    """The start pose and target ``(x, y, th, target_x, target_y)`` the kernel draws for
    ``epoch`` of a life with ``start_key``: the same compiled draw, for the Gymnasium
    environment and for tests."""
    kernel = compiled_kernel(controller, sensing.MODELS[params.sensor_model], params.precision,
                             full=False)
    start_epoch = kernel.py_func.__globals__["RUN_UNIT"].py_func.__globals__["_start_epoch"]
    fp, _, _, _ = params.arrays()
    S = np.zeros(W0 * LANES, dtype=PRECISIONS[params.precision])
    colours = np.full((1, epoch + 1), colour, dtype=np.int8)
    start_epoch(S, 0, 0, epoch, 0, np.array([start_key], dtype=np.uint64), colours, fp)
    return tuple(float(S[ix(r, 0)]) for r in (R_X, R_Y, R_TH, R_TX, R_TY))
