"""The kernel's loop templates: one unit of lanes lives its lives, step after step.

What :func:`~anticipate.kernel.lives.run_lives` (the one evaluation seam) runs, compiled per
kernel variant by :mod:`anticipate.kernel.build`.

Step order (docs/assumptions.md): sense s_t -> the controller learns from its previous step
(AAA: not on an epoch's first step) and acts -> move -> crash test, then the task's own test
(the target; :mod:`anticipate.tasks`).

How it is fast: lives are cut into *units*; a unit runs ``LANES`` robots side by side on one
lane buffer (:mod:`anticipate.sim.lanes`), robot index innermost, so every operation of a step is
one short SIMD loop over the lanes (no libm calls inside, see :mod:`anticipate.sim._math`).  Units
run on Python threads (the kernel releases the GIL).  The loops compute in float32 by default
(``KernelParams.precision``, config ``run.precision``): 8 lanes a 256-bit instruction and a
lane buffer that fits the L1 cache.  When a unit holds enough lives, every loop runs over all
LANES lanes, a trip count known at compile time, so it is straight SIMD code without
remainder loops or run-time overlap checks (2x faster than a run-time count, measured); a
unit of a few lives (the long lives of 11 champions) uses a second variant whose loops stop
at its first NARROW lanes (16, also a compile-time trip count: 3x the all-lanes variant's
rate on 16 lives, whose other 48 lanes it would step idle).  When a lane's life ends it takes
the unit's next life, so short lives (early crashes) waste no lanes; once no life is left to
start and at most NARROW are in flight, the all-lanes variant moves them into its first
NARROW lanes and steps only those, so a unit's last lives do not leave 48 lanes idle either.

Why it is deterministic: every random number is a hash of (life key, epoch, step, stream)
(:mod:`anticipate.sim.rng`), and a life's arithmetic does not depend on its lane, unit or thread.
The same inputs give bit-identical outputs for any batch size, chunking, thread count or lane
mode.

The kernel is built per controller and task: :func:`compiled_kernel` binds the controller's
step and the task's functions (and the sensor model, precision and lane mode) into the
templates below as globals, compiles them
with the flags of :mod:`anticipate.sim._jit`, and caches the result on disk.  The helpers it calls
(world, sensing, rng, _math, the step) are compiled once each and inlined by LLVM, so a kernel
variant compiles in seconds and the variants share the helpers' cache.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from anticipate.sim.codes import (
    DARK,
    EV_CRASH,
    EV_NONE,
    EV_TIMEOUT,
    TIMEOUT,
)
from anticipate.sim.lanes import (
    LANES,
    NARROW,
    R_C,
    R_EPOCH,
    R_ERR,
    R_ERRSUM,
    R_EVENT,
    R_FIRST,
    R_IN0,
    R_IRHO,
    R_LANES,
    R_LR,
    R_LR2,
    R_OUT0,
    R_OUT1,
    R_RAW,
    R_S,
    R_SCORE,
    R_T,
    R_TH,
    R_TX,
    R_TY,
    R_X,
    R_Y,
    W0,
    active_lanes,
    at,
    row,
)
from anticipate.sim.math import like
from anticipate.sim.rng import NORMAL_TABLES
from anticipate.sim.sensing import (
    MODEL_CURVE,
    add_noise,
    curve_sensor,
    noise_normals,
    pair_means,
    table_sensor,
)
from anticipate.sim.traces import (
    TR_ERR,
    TR_EV,
    TR_IN0,
    TR_OUT0,
    TR_R0,
    TR_STEP,
    TR_TH,
    TR_TX,
    TR_TY,
    TR_WN,
    TR_X,
    TR_Y,
)
from anticipate.sim.world import move, touches_wall, wheel_speeds

#: a unit of at least this many lives runs the all-lanes kernel (compiled_kernel's ``full``),
#: a smaller one the narrow kernel: its 16 lanes refill from the unit's lives one by one, so
#: unequal lives leave few lanes idle.  The all-lanes kernel steps its own last 16 lives in 16
#: lanes too (_compact).  Measured on one thread, random genomes, lives of 10 epochs,
#: the narrow kernel against all lanes (M robot-steps/s, scripts/bench_crossover.py): AAA
#: 64 lives 10.0 against 8.6, 128 lives 12.1 against 11.9, 240 lives 12.4 against 12.7, 480
#: lives 12.8 against 13.4; auto-teaching 64 lives 15.8 against 14.3, 128 lives 17.4 against
#: 18.9.  An evolved population's long, even lives favour all lanes sooner still
FULL_MIN_LIVES = 128


class KernelScalars(NamedTuple):
    """The world, sensor and learning scalars of a kernel call (float64; the SIMD loops get
    them rounded to the kernel's precision as :class:`SimdScalars`)."""

    width: float          # m, arena
    height: float         # m
    radius: float         # m, robot
    wheel_base: float     # m
    dt: float             # s, time step
    max_speed: float      # m/s
    target_radius: float  # m
    start_margin: float   # m
    noise_sigma: float    # sensor units
    dark_factor: float    # distances to dark walls are divided by this
    table_first: float    # m, first distance of a sampled table
    table_step: float     # m, its distance step
    epoch_steps: int      # steps an epoch
    epoch0: int           # absolute index of the call's first epoch (lives run in segments)


class SimdScalars(NamedTuple):
    """What the SIMD loops read, in the kernel's floating-point type."""

    width: Any
    height: Any
    radius: Any
    wheel_base: Any
    dt: Any
    max_speed: Any
    target_radius: Any
    noise_sigma: Any
    steps: Any


class LifeInputs(NamedTuple):
    """Per life (and epoch) inputs of a kernel call."""

    genomes: np.ndarray         # float64 [life, gene]
    colours: np.ndarray         # int8 [life, epoch], codes.DARK / WHITE
    start_keys: np.ndarray      # uint64 [life]
    noise_keys: np.ndarray      # uint64 [life]
    learning_rates: np.ndarray  # float64 [life], row R_LR (AAA: the agent's); 0: learning off
    model_learning_rates: np.ndarray  # float64 [life], row R_LR2 (AAA: the model's)
    trace_slot: np.ndarray      # int64 [life, epoch]: row of ``traces``, -1 none


class TaskInputs(NamedTuple):
    """The task's data in a kernel call (:class:`anticipate.tasks.TaskData`, typed)."""

    path: np.ndarray    # float64 2-D: per-step data of the task (its object's centre)
    table: np.ndarray   # float64 [distance, orientation, sensor]: its object's sampled table
    first: float        # m, the object table's first distance
    step: float         # m, its distance step


class LifeOutputs(NamedTuple):
    """What a kernel call fills in."""

    outcome: np.ndarray   # int8 [life, epoch]
    when: np.ndarray      # int32 [life, epoch]
    err_mean: np.ndarray  # float64 [life, epoch]
    wnorm: np.ndarray     # float64 [life, epoch]
    final_w: np.ndarray   # float64 [life, gene]
    traces: np.ndarray    # float64 [trace, step, TRACE_FIELDS]
    score: np.ndarray     # int32 [life, epoch]: the task's score (row R_SCORE at the end)


# --------------------------------------------------------------------------------------------
# Kernel templates.  The globals below are placeholders: compiled_kernel binds each template
# to its own globals (bind), so a kernel sees one controller's STEP, one sensor MODEL, one
# precision REAL and one lane mode FULL as compile-time constants, and one task's functions
# (TASK_*, see anticipate.tasks.base).  Nothing here names an architecture or a task.
# --------------------------------------------------------------------------------------------

STEP: Any = None           # the controller's step(S, n)
SENSE: Any = None          # the compiled _sense of this kernel
ACT: Any = None            # the compiled _act
SENSE_NARROW: Any = None   # _sense and _act over the first NARROW lanes, for the all-lanes
ACT_NARROW: Any = None     # kernel's last lives (_compact); the narrow kernel's own
SENSE_ONE: Any = None      # _sense and _act over lane 0 alone: the narrow kernel's last life
ACT_ONE: Any = None
START_EPOCH: Any = None    # the compiled _start_epoch
WEIGHT_NORM: Any = None    # the compiled _weight_norm
MODEL: int = MODEL_CURVE   # sensing.MODEL_CURVE or MODEL_TABLE
REAL: Any = np.float32     # the SIMD loops' floating-point type
FULL: bool = True          # all LANES lanes or the first NARROW (compile-time trip counts)
ONE: bool = False          # _sense and _act over lane 0 alone (overrides FULL)
NORMAL_TABLE: np.ndarray = NORMAL_TABLES["float32"]  # the noise quantiles, in REAL
TASK_START: Any = None     # the task's start(S, TS, k, key, ea, sc, tp, path)
TASK_UPDATE: Any = None    # the task's update(S, TS, n, w, tp, path) -> new events
TASK_SENSE: Any = None     # the task's sense(i, x, y, c, s, ox, oy, radius, tp)
TASK_TABLE_SENSE: Any = None  # the task's table_sense(i, x, y, th, ox, oy, radius, tp, ...)
SEES_OBJECT: bool = False  # whether the sensors see the task's object (calls TASK_SENSE)


def _start_epoch(S, TS, k, life, epoch, inputs, sc, tp, path):
    """Start (life, epoch) in lane k (scalar code, libm ok): the task draws the start pose and
    its own state, keyed by the absolute epoch ``sc.epoch0 + epoch``."""
    row(S, R_SCORE)[k] = 0.0
    TASK_START(S, TS, k, inputs.start_keys[life], sc.epoch0 + epoch, sc, tp, path)
    th = np.float64(row(S, R_TH)[k])  # of the heading as stored (rounded to the kernel's type)
    row(S, R_C)[k] = math.cos(th)
    row(S, R_S)[k] = math.sin(th)
    row(S, R_IRHO)[k] = 1.0 / sc.dark_factor if inputs.colours[life, epoch] == DARK else 1.0
    row(S, R_T)[k] = 0.0
    row(S, R_EPOCH)[k] = epoch
    row(S, R_ERRSUM)[k] = 0.0


def _weight_norm(S, k, n_genes):
    acc = 0.0
    for g in range(n_genes):
        v = np.float64(row(S, W0 + g)[k])
        acc += v * v
    return math.sqrt(acc)


def _sense(S, Z, nkey, epoch0, w, p, tp):
    """Sensors, noise and pair means of every robot: two loops over the lanes.

    The first draws the 8 standard normals of each robot into ``Z`` (row i at
    ``Z[i * LANES + k]``): integer hashing and table look-ups.  The second, pure floating
    point, is SIMD code (22 rows: flat ``at`` indexing, see :mod:`anticipate.sim.lanes`).
    One loop would be scalar: the hash's 64-bit multiplies and its float-to-int64 step
    counters have no AVX2 form."""
    # the lanes to compute: the constant LANES in the all-lanes variant, NARROW in the other
    # (compile-time trip counts: straight SIMD code)
    n = 1 if ONE else LANES if FULL else NARROW
    zero, one = like(S, 0.0), like(S, 1.0)
    for k in range(n):
        t = S[at(R_T, k)] + one
        z0, z1, z2, z3, z4, z5, z6, z7 = noise_normals(
            nkey[k], epoch0 + np.int64(S[at(R_EPOCH, k)]), np.int64(t), NORMAL_TABLE)
        Z[k], Z[LANES + k], Z[2 * LANES + k], Z[3 * LANES + k] = z0, z1, z2, z3
        Z[4 * LANES + k], Z[5 * LANES + k], Z[6 * LANES + k], Z[7 * LANES + k] = z4, z5, z6, z7
    width, height, radius, sigma = w.width, w.height, w.radius, w.noise_sigma
    for k in range(n):
        t = S[at(R_T, k)] + one
        x, y, c, s, ir = (S[at(R_X, k)], S[at(R_Y, k)], S[at(R_C, k)], S[at(R_S, k)],
                          S[at(R_IRHO, k)])
        if MODEL == MODEL_CURVE:  # a compile-time constant
            r0 = curve_sensor(0, x, y, c, s, ir, width, height, radius, p)
            r1 = curve_sensor(1, x, y, c, s, ir, width, height, radius, p)
            r2 = curve_sensor(2, x, y, c, s, ir, width, height, radius, p)
            r3 = curve_sensor(3, x, y, c, s, ir, width, height, radius, p)
            r4 = curve_sensor(4, x, y, c, s, ir, width, height, radius, p)
            r5 = curve_sensor(5, x, y, c, s, ir, width, height, radius, p)
            r6 = curve_sensor(6, x, y, c, s, ir, width, height, radius, p)
            r7 = curve_sensor(7, x, y, c, s, ir, width, height, radius, p)
        else:  # the table readings were filled in lane by lane before this loop
            r0, r1, r2, r3 = (S[at(R_RAW, k)], S[at(R_RAW + 1, k)],
                              S[at(R_RAW + 2, k)], S[at(R_RAW + 3, k)])
            r4, r5, r6, r7 = (S[at(R_RAW + 4, k)], S[at(R_RAW + 5, k)],
                              S[at(R_RAW + 6, k)], S[at(R_RAW + 7, k)])
        if SEES_OBJECT:  # a compile-time constant: the task's object, summed and clipped
            ox, oy = S[at(R_TX, k)], S[at(R_TY, k)]
            r0 = min(r0 + TASK_SENSE(0, x, y, c, s, ox, oy, radius, tp), one)
            r1 = min(r1 + TASK_SENSE(1, x, y, c, s, ox, oy, radius, tp), one)
            r2 = min(r2 + TASK_SENSE(2, x, y, c, s, ox, oy, radius, tp), one)
            r3 = min(r3 + TASK_SENSE(3, x, y, c, s, ox, oy, radius, tp), one)
            r4 = min(r4 + TASK_SENSE(4, x, y, c, s, ox, oy, radius, tp), one)
            r5 = min(r5 + TASK_SENSE(5, x, y, c, s, ox, oy, radius, tp), one)
            r6 = min(r6 + TASK_SENSE(6, x, y, c, s, ox, oy, radius, tp), one)
            r7 = min(r7 + TASK_SENSE(7, x, y, c, s, ox, oy, radius, tp), one)
        r0 = add_noise(r0, Z[k], sigma)
        r1 = add_noise(r1, Z[LANES + k], sigma)
        r2 = add_noise(r2, Z[2 * LANES + k], sigma)
        r3 = add_noise(r3, Z[3 * LANES + k], sigma)
        r4 = add_noise(r4, Z[4 * LANES + k], sigma)
        r5 = add_noise(r5, Z[5 * LANES + k], sigma)
        r6 = add_noise(r6, Z[6 * LANES + k], sigma)
        r7 = add_noise(r7, Z[7 * LANES + k], sigma)
        s0, s1, s2, s3 = pair_means(r0, r1, r2, r3, r4, r5, r6, r7)
        (S[at(R_RAW, k)], S[at(R_RAW + 1, k)],
         S[at(R_RAW + 2, k)], S[at(R_RAW + 3, k)]) = r0, r1, r2, r3
        (S[at(R_RAW + 4, k)], S[at(R_RAW + 5, k)],
         S[at(R_RAW + 6, k)], S[at(R_RAW + 7, k)]) = r4, r5, r6, r7
        (S[at(R_IN0, k)], S[at(R_IN0 + 1, k)],
         S[at(R_IN0 + 2, k)], S[at(R_IN0 + 3, k)]) = s0, s1, s2, s3
        S[at(R_FIRST, k)] = one if t == one else zero
        S[at(R_T, k)] = t


def _act(S, w):
    """Move every robot by its motor outputs, then the wall test: a SIMD loop (the task's
    own tests follow, TASK_UPDATE).  Returns how many robots had an event (a crash or the
    epoch's last step)."""
    n = 1 if ONE else LANES if FULL else NARROW
    # the event codes as floats: an int64 event stored to a float row (or counted in the same
    # loop as the wall test) kept this loop scalar, as AVX2 has no int64-to-float conversion
    none, timeout, crash = like(S, EV_NONE), like(S, EV_TIMEOUT), like(S, EV_CRASH)
    for k in range(n):
        vl, vr = wheel_speeds(S[at(R_OUT0, k)], S[at(R_OUT1, k)], w.max_speed)
        x, y, th, c, s = move(S[at(R_X, k)], S[at(R_Y, k)], S[at(R_TH, k)], S[at(R_C, k)],
                              S[at(R_S, k)], vl, vr, w.dt, w.wheel_base)
        ev = timeout if S[at(R_T, k)] >= w.steps else none
        S[at(R_X, k)] = x
        S[at(R_Y, k)] = y
        S[at(R_TH, k)] = th
        S[at(R_C, k)] = c
        S[at(R_S, k)] = s
        S[at(R_ERRSUM, k)] += S[at(R_ERR, k)]
        S[at(R_EVENT, k)] = crash if touches_wall(x, y, w.radius, w.width, w.height) else ev
    n_events = 0
    for k in range(n):
        n_events += S[at(R_EVENT, k)] != none
    return n_events


def _record_trace(S, k, t, trace, n_genes):
    """Step t of lane k into a trace row (scalar code, rare work)."""
    trace[TR_STEP] = t + 1
    trace[TR_X] = row(S, R_X)[k]
    trace[TR_Y] = row(S, R_Y)[k]
    trace[TR_TH] = row(S, R_TH)[k]
    trace[TR_TX] = row(S, R_TX)[k]
    trace[TR_TY] = row(S, R_TY)[k]
    for i in range(8):
        trace[TR_R0 + i] = row(S, R_RAW + i)[k]
    for i in range(4):
        trace[TR_IN0 + i] = row(S, R_IN0 + i)[k]
    trace[TR_OUT0] = row(S, R_OUT0)[k]
    trace[TR_OUT0 + 1] = row(S, R_OUT1)[k]
    trace[TR_ERR] = row(S, R_ERR)[k]
    trace[TR_WN] = WEIGHT_NORM(S, k, n_genes)
    trace[TR_EV] = row(S, R_EVENT)[k]


def _compact(S, TS, words, life, slot, nkey, n_rows, sc, m):
    """Move the lives in flight (at most ``m``) into lanes ``0 .. m-1``, in lane order: whole
    columns of the lane buffer and of the task's state; the rest of those lanes idle.  Then
    the kernel steps ``m`` lanes, not 64 or 16, for its unit's last lives.  A life's
    arithmetic does not depend on its lane, so its bits stay the same."""
    j = 0
    for k in range(LANES):
        if life[k] < 0:
            continue
        if k != j:  # lane j < k is idle or already moved (the lives go in lane order)
            for r in range(n_rows):
                S[at(r, j)] = S[at(r, k)]
            for i in range(words):
                TS[i * LANES + j] = TS[i * LANES + k]
            life[j], slot[j], nkey[j] = life[k], slot[k], nkey[k]
            life[k], slot[k] = -1, -1
        j += 1
    for k in range(j, m):
        life[k], slot[k] = -1, -1
        _idle(S, k, sc)
    row(S, R_LANES)[0] = m


def _idle(S, k, sc):
    """Make lane k an idle lane: a harmless pose in mid-arena, no learning, no step yet."""
    row(S, R_X)[k] = 0.5 * sc.width
    row(S, R_Y)[k] = 0.5 * sc.height
    row(S, R_TH)[k] = 0.0
    row(S, R_C)[k] = 1.0
    row(S, R_S)[k] = 0.0
    row(S, R_IRHO)[k] = 1.0
    row(S, R_T)[k] = 0.0
    row(S, R_LR)[k] = 0.0
    row(S, R_LR2)[k] = 0.0


def _run_unit(lo, hi, inputs, sc, p, table_values, n_state, out, tp, task, words):
    """Live lives lo..hi-1 on one lane buffer, a lane taking the next life when one ends."""
    genomes = inputs.genomes
    n_genes = genomes.shape[1]
    n_epochs = inputs.colours.shape[1]
    epoch0 = sc.epoch0
    # the SIMD loops compute in REAL (float32 or float64, bound per kernel)
    w = SimdScalars(REAL(sc.width), REAL(sc.height), REAL(sc.radius), REAL(sc.wheel_base),
                    REAL(sc.dt), REAL(sc.max_speed), REAL(sc.target_radius),
                    REAL(sc.noise_sigma), REAL(sc.epoch_steps))
    S = np.zeros((W0 + n_genes + n_state) * LANES, dtype=REAL)
    TS = np.zeros(words * LANES, dtype=np.int64)  # the task's per-lane state
    path = task.path
    nkey = np.zeros(LANES, dtype=np.uint64)
    Z = np.zeros(8 * LANES, dtype=REAL)  # this step's sensor noise (_sense)
    life = np.full(LANES, -1, dtype=np.int64)
    slot = np.full(LANES, -1, dtype=np.int64)
    x_, y_, ir_, t_ = row(S, R_X), row(S, R_Y), row(S, R_IRHO), row(S, R_T)
    lr_, event_, epoch_, errsum_ = row(S, R_LR), row(S, R_EVENT), row(S, R_EPOCH), row(S, R_ERRSUM)
    lr2_ = row(S, R_LR2)
    nxt = lo
    active = 0
    n_lanes = LANES if FULL else NARROW  # the lanes the SIMD loops step
    used = min(n_lanes, hi - lo)  # lanes that ever hold a life: the scalar loops visit these
    # Lane tiers: once no life is left to start, the lives in flight move to the first lanes
    # (_compact) and fewer lanes are stepped: the all-lanes kernel goes down to NARROW lanes
    # when at most NARROW are in flight, the narrow kernel to one lane for its last life (a
    # lone life in 16 lanes ran at 0.4x its rate in one).  Each tier has its own copy of the
    # step, with a compile-time trip count; the all-lanes kernel stops at NARROW, which keeps
    # its compile time down.
    tier = n_lanes
    n_rows = W0 + n_genes + n_state
    row(S, R_LANES)[0] = used
    for k in range(n_lanes):
        if nxt < hi:
            life[k] = nxt
            nkey[k] = inputs.noise_keys[nxt]
            lr_[k] = inputs.learning_rates[nxt]
            lr2_[k] = inputs.model_learning_rates[nxt]
            for g in range(n_genes):
                row(S, W0 + g)[k] = genomes[nxt, g]
            START_EPOCH(S, TS, k, nxt, 0, inputs, sc, tp, path)
            slot[k] = inputs.trace_slot[nxt, 0]
            nxt += 1
            active += 1
        else:
            _idle(S, k, sc)
    while active > 0:
        if MODEL != MODEL_CURVE:  # the table model is not vectorised
            for k in range(used):
                for i in range(8):
                    v = table_sensor(
                        i, x_[k], y_[k], row(S, R_TH)[k], ir_[k], w.width, w.height, w.radius,
                        table_values, sc.table_first, sc.table_step)
                    if SEES_OBJECT:  # the object's own table, summed and clipped
                        v = min(v + TASK_TABLE_SENSE(
                            i, x_[k], y_[k], row(S, R_TH)[k], row(S, R_TX)[k], row(S, R_TY)[k],
                            w.radius, tp, task.table, task.first, task.step), 1.0)
                    row(S, R_RAW + i)[k] = v
        if nxt >= hi:  # no life left to start: fewer lanes, once few enough are in flight
            if FULL and tier == LANES and active <= NARROW:
                _compact(S, TS, words, life, slot, nkey, n_rows, sc, NARROW)
                tier = used = NARROW
            elif not FULL and tier == NARROW and active == 1:
                _compact(S, TS, words, life, slot, nkey, n_rows, sc, 1)
                tier = used = 1
        if FULL and tier == LANES:
            SENSE(S, Z, nkey, epoch0, w, p, tp)
            STEP(S, LANES)  # the controller: learn and act
            n_events = ACT(S, w)
            n_events += TASK_UPDATE(S, TS, LANES, w, tp, path)
        elif FULL or tier == NARROW:
            SENSE_NARROW(S, Z, nkey, epoch0, w, p, tp)
            STEP(S, NARROW)
            n_events = ACT_NARROW(S, w)
            n_events += TASK_UPDATE(S, TS, NARROW, w, tp, path)
        else:
            SENSE_ONE(S, Z, nkey, epoch0, w, p, tp)
            # the step's trip count read from the buffer (1), not a constant: with a constant 1
            # the compiler forwards every value a loop stores to the next loop's loads and
            # fuses other products into multiply-adds (aaa_errin's weights moved, measured)
            STEP(S, active_lanes(S))
            n_events = ACT_ONE(S, w)
            n_events += TASK_UPDATE(S, TS, 1, w, tp, path)
        # ---- traces, epoch ends, next lives: scalar code, rare work ---------------------
        for k in range(used):
            b = slot[k]
            if b >= 0:
                t = np.int64(t_[k]) - 1
                _record_trace(S, k, t, out.traces[b, t], n_genes)
        if n_events == 0:
            continue
        for k in range(used):
            ev = np.int64(event_[k])
            if ev == EV_NONE or life[k] < 0:
                continue
            li = life[k]
            e = np.int64(epoch_[k])
            t = np.int64(t_[k])
            out.outcome[li, e] = TIMEOUT if ev == EV_TIMEOUT else ev
            out.when[li, e] = t
            out.score[li, e] = np.int32(row(S, R_SCORE)[k])
            out.err_mean[li, e] = errsum_[k] / t
            out.wnorm[li, e] = WEIGHT_NORM(S, k, n_genes)
            e += 1
            if e == n_epochs:  # life over: keep its weights, take the next life
                for g in range(n_genes):
                    out.final_w[li, g] = row(S, W0 + g)[k]
                if nxt < hi:
                    li = nxt
                    nxt += 1
                    life[k] = li
                    nkey[k] = inputs.noise_keys[li]
                    lr_[k] = inputs.learning_rates[li]
                    lr2_[k] = inputs.model_learning_rates[li]
                    for g in range(n_genes):
                        row(S, W0 + g)[k] = genomes[li, g]
                    for j in range(n_state):
                        row(S, W0 + n_genes + j)[k] = 0.0
                    e = 0
                else:
                    life[k] = -1
                    slot[k] = -1
                    lr_[k] = 0.0  # an idle lane keeps stepping; keep its weights still
                    lr2_[k] = 0.0
                    t_[k] = 0.0
                    active -= 1
                    continue
            slot[k] = inputs.trace_slot[li, e]
            START_EPOCH(S, TS, k, li, e, inputs, sc, tp, path)
