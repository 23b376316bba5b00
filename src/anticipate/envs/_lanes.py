"""The compiled step of the native vector env: N robots on the kernel's lane buffers.

Every physical computation is the lifetime kernel's own loop code (:mod:`anticipate.kernel.loop`),
bound here as the kernel's build binds it (:func:`anticipate.kernel.build.bind`):

* ``loop._sense`` -- the kernel's sensing loop, used twice: as it is (noise from the kernel's
  counter-based streams, for lives that must equal :func:`anticipate.kernel.run_lives`), and
  with its ``noise_normals`` swapped for :func:`_normals_from`, which hands it 8 normals drawn
  beforehand from each robot's own NumPy ``PCG64`` generator (the draws of ``np_random``);
* ``loop._act`` -- the kernel's move and wall test, used as it is after a controller's step,
  and with ``wheel_speeds`` swapped for :func:`_given_speeds` when the caller gives the wheel
  speeds (motor actions, multiplied out as the single env does);
* the task's compiled ``start`` and ``update`` (:mod:`anticipate.tasks`) and the controller's
  compiled ``step`` (:mod:`anticipate.controllers`).

What is new here is bookkeeping: an episode's start per lane (as the kernel's
``_start_epoch``, or a start drawn from the robot's ``np_random``), the rewards and episode
ends of Gymnasium's API, and the action rule (:data:`ACTION_RULE`).  A robot's ``np_random``
is stepped here by the copy of NumPy's ``PCG64`` and ziggurat sampler in
:mod:`anticipate.sim.rng`.  The single env is a batch of one of this code, the vector env a
batch of N (:func:`new_run`, :func:`new_out`), so the two agree by construction.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import sys
from typing import Any, NamedTuple

import numpy as np

from anticipate import controllers, tasks
from anticipate.kernel import act_template, sense_template
from anticipate.kernel.build import bind, source_tag
from anticipate.sim import jit as sim_jit
from anticipate.sim.codes import DARK, EV_CRASH, EV_NONE, EV_TARGET, EV_TIMEOUT
from anticipate.sim.jit import helper
from anticipate.sim.lanes import (
    LANES,
    R_C,
    R_EPOCH,
    R_ERRSUM,
    R_EVENT,
    R_IN0,
    R_IRHO,
    R_LANES,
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
    at,
)
from anticipate.sim.math import PRECISIONS, like
from anticipate.sim.rng import NORMAL_TABLES, pcg_double, pcg_key, pcg_normal
from anticipate.sim.sensing import MODEL_CURVE, table_sensor

#: The action rule of both envs, stated once: an action is clipped to [-1, 1] (infinities
#: included: +inf is full speed forward, -inf full speed back), and an action that holds a
#: NaN is refused, before anything moves.
ACTION_RULE = ("actions outside [-1, 1] are clipped (+-inf included); an action that holds "
               "a NaN is refused")


@sim_jit.kernel
def wheel_rows(a, max_speed, SS, r_left, r_right):
    """Motor actions (N, 2) -> wheel speeds ``max_speed * clip(a, -1, 1)`` in the motor rows
    of the lane buffers, rounded as the single env always rounded them (the action to the
    kernel's type, then one multiply: called from Python, so it fuses with nothing).
    Returns the first robot whose action holds a NaN, writing nothing, or -1."""
    for i in range(a.shape[0]):
        if math.isnan(np.float64(a[i, 0])) or math.isnan(np.float64(a[i, 1])):
            return i
    for i in range(a.shape[0]):
        u, k = i // LANES, i % LANES
        for j in range(2):
            v = min(max(np.float64(a[i, j]), -1.0), 1.0)
            SS[u, (r_left if j == 0 else r_right) * LANES + k] = like(max_speed, v) * max_speed
    return -1


def set_wheels(actions: Any, shape: tuple[int, ...], max_speed: Any, SS: np.ndarray) -> None:
    """The motor actions of a step into the lane buffers, by :data:`ACTION_RULE` (the one
    place where either env reads an action): ``shape`` is the env's action shape, (2,) or
    (N, 2); any real dtype is taken as float64, the physics rounds it to its precision."""
    what = "action" if len(shape) == 1 else "actions"
    a = np.asarray(actions)
    if a.shape != shape:
        raise ValueError(f"{what} of shape {a.shape}; expected {shape}")
    if a.dtype not in (np.float32, np.float64):
        try:
            a = a.astype(np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{what} of dtype {a.dtype}; expected numbers") from None
    bad = wheel_rows(a.reshape(-1, 2), max_speed, SS, R_OUT0, R_OUT1)
    if bad >= 0:
        where = f"action {a.tolist()}" if a.ndim == 1 else f"actions[{bad}] = {a[bad].tolist()}"
        raise ValueError(f"{where} holds a NaN; {ACTION_RULE}")


# ------------------------------------------------------------------------------------------
# the swaps bound into the kernel's loop code

@helper
def _normals_from(z, epoch, step, table):
    """In place of ``sensing.noise_normals``: the 8 normals drawn for this lane beforehand
    (``z`` is its record of the unit's draws: a record, not an array view, keeps the kernel's
    loop SIMD)."""
    return z.z0, z.z1, z.z2, z.z3, z.z4, z.z5, z.z6, z.z7


@helper
def _drawn_uniform(key, ctr):
    """In place of ``rng.uniform`` in the task's start: the robot's next
    ``np_random.random()`` (``key`` is (the generators, the robot's row)), in the order the
    task draws them (the target task: robot x, y, heading, target x, y, an attempt)."""
    return pcg_double(key[0], key[1])


@helper
def _given_speeds(v_left, v_right, max_speed):
    """In place of ``world.wheel_speeds``: the motor rows already hold the wheel speeds."""
    return v_left, v_right


# ------------------------------------------------------------------------------------------
# templates: their globals are bound per variant (variant()); nothing here names a task

STEP: Any = None           # the controller's step(S, n), or None (motor actions)
SENSE_KEYED: Any = None    # loop._sense as it is
SENSE_DRAWN: Any = None    # loop._sense, noise from the drawn normals
ACT_STEP: Any = None       # loop._act as it is (after a controller's step)
ACT_GIVEN: Any = None      # loop._act, wheel speeds given
TASK_START: Any = None
TASK_START_DRAWN: Any = None  # the task's start, its uniforms drawn from the generator
TASK_UPDATE: Any = None
TASK_TABLE_SENSE: Any = None
SEES_OBJECT: bool = False
IS_TARGET: bool = True     # the target task: its start drawn from the robot's generator
MODEL: int = MODEL_CURVE
REAL: Any = np.float32
HAS_STEP: bool = False

#: ks (start mode per robot): drawn from the robot's generator, or the task's keyed start
START_DRAWN, START_KEYED = 0, 1


def normals_dtype(real: Any) -> np.dtype:
    """The record of a lane's 8 drawn normals."""
    return np.dtype([(f"z{j}", real) for j in range(8)])


class Run(NamedTuple):
    """What one call reads and writes, robot by robot (arrays over the N robots)."""

    SS: np.ndarray      # REAL [unit, rows * LANES]: the lane buffers
    TSS: np.ndarray     # int64 [unit, words * LANES]: the task's state
    P: np.ndarray       # uint64 [N, 4]: each robot's PCG64
    Z: np.ndarray       # [unit, LANES] records of 8 REAL (normals_dtype): drawn for a sense
    ZS: np.ndarray      # REAL [unit, 8 * LANES]: the kernel's sense's own scratch
    KEEP: np.ndarray    # REAL [unit, rows * LANES]: lanes kept out of a call (copies)
    KTS: np.ndarray     # int64 [unit, words * LANES]
    ks: np.ndarray      # int8 [N]: START_DRAWN or START_KEYED
    sk: np.ndarray      # uint64 [N]: start keys
    nk: np.ndarray      # uint64 [N]: noise keys (used where keyed_noise)
    keyed_noise: bool   # noise from the kernel's streams (nk), else from the generators
    epoch: np.ndarray   # int64 [N]: absolute epoch of the robot's episode (kernel keys)
    colour: np.ndarray  # int8 [N]: wall colour of the robot's episode
    begin: np.ndarray   # bool [N]: start an episode in this call
    keep: np.ndarray    # bool [N]: leave this robot as it is (a partial reset)
    given: np.ndarray   # bool [N]: the episode starts at start[i] (options["start"])
    start: np.ndarray   # float64 [N, 5]
    fit: np.ndarray     # float64 [N]: the task's epoch fitness so far
    obs_raw: bool       # observation: the 8 readings (else the 4 pair means)
    max_steps: int      # the time limit (TimeLimit's max_episode_steps)
    crash_zero: bool    # a crash scores the epoch 0 (task.crash_scores_zero)


class Out(NamedTuple):
    """What one call returns, robot by robot."""

    obs: np.ndarray       # float32 [N, 4 or 8]
    reward: np.ndarray    # float64 [N]
    terminated: np.ndarray  # bool [N]
    truncated: np.ndarray   # bool [N]
    pose: np.ndarray      # float64 [N, 3]
    target: np.ndarray    # float64 [N, 2]
    sensors: np.ndarray   # float64 [N, 8]
    inputs: np.ndarray    # float64 [N, 4]
    step: np.ndarray      # int64 [N]
    outcome: np.ndarray   # int8 [N]: codes.EV_*
    score: np.ndarray     # float64 [N]
    error: np.ndarray     # float64 [N]: mean learning error of the episode so far


def new_run(n: int, rows: int, words: int, real: Any, obs_raw: bool, max_steps: int,
            crash_zero: bool, width: float, height: float) -> Run:
    """The buffers of ``n`` robots (``rows`` lane-buffer rows, ``words`` task words a lane),
    every lane idle in mid-arena of a ``width`` x ``height`` m arena until its first reset."""
    units = -(-n // LANES)
    SS = np.zeros((units, rows * LANES), dtype=real)
    lanes = SS.reshape(units, rows, LANES)
    lanes[:, R_LANES, 0] = LANES
    lanes[:, R_X, :] = 0.5 * width  # idle lanes (a unit's past the last robot) stay there
    lanes[:, R_Y, :] = 0.5 * height
    return Run(
        SS=SS,
        TSS=np.zeros((units, words * LANES), dtype=np.int64),
        P=np.zeros((n, 4), dtype=np.uint64),
        Z=np.zeros((units, LANES), dtype=normals_dtype(real)),
        ZS=np.zeros((units, 8 * LANES), dtype=real),
        KEEP=np.zeros((units, rows * LANES), dtype=real),
        KTS=np.zeros((units, words * LANES), dtype=np.int64),
        ks=np.zeros(n, dtype=np.int8), sk=np.zeros(n, dtype=np.uint64),
        nk=np.zeros(n, dtype=np.uint64), keyed_noise=False,
        epoch=np.zeros(n, dtype=np.int64), colour=np.zeros(n, dtype=np.int8),
        begin=np.zeros(n, dtype=bool), keep=np.zeros(n, dtype=bool),
        given=np.zeros(n, dtype=bool), start=np.zeros((n, 5)), fit=np.zeros(n),
        obs_raw=obs_raw, max_steps=max_steps, crash_zero=crash_zero)


def new_out(n: int, n_obs: int) -> Out:
    """What a call returns for ``n`` robots with ``n_obs`` observations each."""
    return Out(
        obs=np.zeros((n, n_obs), dtype=np.float32), reward=np.zeros(n),
        terminated=np.zeros(n, dtype=bool), truncated=np.zeros(n, dtype=bool),
        pose=np.zeros((n, 3)), target=np.zeros((n, 2)), sensors=np.zeros((n, 8)),
        inputs=np.zeros((n, 4)), step=np.zeros(n, dtype=np.int64),
        outcome=np.zeros(n, dtype=np.int8), score=np.zeros(n), error=np.zeros(n))


def _begin(S, TS, k, i, r, sc, tp, path):
    """Start robot i's episode in lane k: the pose and the task's state, by the task's own
    start (the kernel's ``_start_epoch``): keyed as the kernel's, or drawn from the robot's
    generator (the target task: its uniforms; the others: their start key)."""
    S[at(R_SCORE, k)] = 0.0
    if r.given[i]:
        S[at(R_X, k)], S[at(R_Y, k)], S[at(R_TH, k)] = r.start[i, 0], r.start[i, 1], r.start[i, 2]
        S[at(R_TX, k)], S[at(R_TY, k)] = r.start[i, 3], r.start[i, 4]
    elif r.ks[i] == START_KEYED:
        TASK_START(S, TS, k, r.sk[i], r.epoch[i], sc, tp, path)
    elif IS_TARGET:  # the task's own start, its uniforms the robot's np_random.random()
        TASK_START_DRAWN(S, TS, k, (r.P, i), np.int64(0), sc, tp, path)
    else:  # KheperaArenaEnv._task_start: a start key from integers(0, 2**63), epoch 0
        key = pcg_key(r.P, i)
        TASK_START(S, TS, k, key, np.int64(0), sc, tp, path)
    th = np.float64(S[at(R_TH, k)])  # of the heading as stored, as the kernel
    S[at(R_C, k)] = math.cos(th)
    S[at(R_S, k)] = math.sin(th)
    S[at(R_IRHO, k)] = 1.0 / sc.dark_factor if r.colour[i] == DARK else 1.0
    S[at(R_T, k)] = 0.0
    S[at(R_EPOCH, k)] = r.epoch[i]
    S[at(R_ERRSUM, k)] = 0.0
    r.fit[i] = 0.0


def _copy_lanes(A, B, AT, BT, base, n, mask):
    """Lanes of the robots in ``mask`` from buffers (A, AT) to (B, BT)."""
    rows = A.size // LANES
    words = AT.size // LANES
    for k in range(n):
        if mask[base + k]:
            for j in range(rows):
                B[j * LANES + k] = A[j * LANES + k]
            for j in range(words):
                BT[j * LANES + k] = AT[j * LANES + k]


def _sense_unit(S, TS, u, base, n, r, sc, w, p, tp, table_values, task_table, task_first,
                task_step):
    """Readings, noise and inputs of every lane of unit u (the kernel's ``_sense``)."""
    if MODEL != MODEL_CURVE:  # the table model is not vectorised: as the kernel's _run_unit
        for k in range(n):
            x, y, th = S[at(R_X, k)], S[at(R_Y, k)], S[at(R_TH, k)]
            for j in range(8):
                v = table_sensor(j, x, y, th, S[at(R_IRHO, k)], w.width, w.height, w.radius,
                                 table_values, sc.table_first, sc.table_step)
                if SEES_OBJECT:
                    v = min(v + TASK_TABLE_SENSE(j, x, y, th, S[at(R_TX, k)], S[at(R_TY, k)],
                                                 w.radius, tp, task_table, task_first,
                                                 task_step), 1.0)
                S[at(R_RAW + j, k)] = v
    if r.keyed_noise:
        nkey = r.nk[base:base + LANES] if base + LANES <= r.nk.size else r.nk[base:]
        SENSE_KEYED(S, r.ZS[u], _pad_keys(nkey), 0, w, p, tp)
    else:
        Z = r.Z[u]
        for k in range(n):
            if not r.keep[base + k]:  # standard_normal(8), rounded to the env's precision
                z, i = Z[k], base + k
                z.z0 = pcg_normal(r.P, i)
                z.z1 = pcg_normal(r.P, i)
                z.z2 = pcg_normal(r.P, i)
                z.z3 = pcg_normal(r.P, i)
                z.z4 = pcg_normal(r.P, i)
                z.z5 = pcg_normal(r.P, i)
                z.z6 = pcg_normal(r.P, i)
                z.z7 = pcg_normal(r.P, i)
        SENSE_DRAWN(S, r.ZS[u], Z, 0, w, p, tp)


def _pad_keys(nkey):
    """The unit's noise keys, LANES of them (idle lanes: key 0)."""
    if nkey.size == LANES:
        return nkey
    out = np.zeros(LANES, dtype=np.uint64)
    out[:nkey.size] = nkey
    return out


def _gather(S, k, i, r, o):
    """Robot i's observation and info values from lane k."""
    if r.obs_raw:
        for j in range(8):
            o.obs[i, j] = np.float32(S[at(R_RAW + j, k)])
    else:
        for j in range(4):
            o.obs[i, j] = np.float32(S[at(R_IN0 + j, k)])
    o.pose[i, 0], o.pose[i, 1], o.pose[i, 2] = S[at(R_X, k)], S[at(R_Y, k)], S[at(R_TH, k)]
    o.target[i, 0], o.target[i, 1] = S[at(R_TX, k)], S[at(R_TY, k)]
    for j in range(8):
        o.sensors[i, j] = S[at(R_RAW + j, k)]
    for j in range(4):
        o.inputs[i, j] = S[at(R_IN0 + j, k)]
    t = np.int64(S[at(R_T, k)]) - 1  # the sense counted the next step already
    o.step[i] = t
    o.score[i] = S[at(R_SCORE, k)]
    o.error[i] = np.float64(S[at(R_ERRSUM, k)]) / t if t > 0 else 0.0


def _reset_units(u0, u1, n_robots, r, o, sc, w, p, tp, path, table_values, task_table,
                 task_first, task_step):
    """Start an episode for the robots in ``r.begin``; the others (``r.keep``) stay."""
    for u in range(u0, u1):
        S, TS, base = r.SS[u], r.TSS[u], u * LANES
        n = min(LANES, n_robots - base)
        _copy_lanes(S, r.KEEP[u], TS, r.KTS[u], base, n, r.keep)
        for k in range(n):
            if r.begin[base + k]:
                _begin(S, TS, k, base + k, r, sc, tp, path)
        _sense_unit(S, TS, u, base, n, r, sc, w, p, tp, table_values, task_table, task_first,
                    task_step)
        _copy_lanes(r.KEEP[u], S, r.KTS[u], TS, base, n, r.keep)
        for k in range(n):
            i = base + k
            _gather(S, k, i, r, o)
            o.reward[i] = 0.0
            o.terminated[i] = False
            o.truncated[i] = False
            o.outcome[i] = EV_NONE


def _step_units(u0, u1, n_robots, r, o, sc, w, p, tp, path, table_values, task_table,
                task_first, task_step):
    """One step of every robot: the controller or the given wheel speeds, the move, the
    task; robots in ``r.begin`` (their episode ended last step) start their next episode
    instead (Gymnasium's next-step autoreset), untouched by the step."""
    for u in range(u0, u1):
        S, TS, base = r.SS[u], r.TSS[u], u * LANES
        n = min(LANES, n_robots - base)
        _copy_lanes(S, r.KEEP[u], TS, r.KTS[u], base, n, r.begin)
        if HAS_STEP:
            STEP(S, LANES)
            ACT_STEP(S, w)
        else:
            ACT_GIVEN(S, w)
        TASK_UPDATE(S, TS, LANES, w, tp, path)
        _copy_lanes(r.KEEP[u], S, r.KTS[u], TS, base, n, r.begin)
        for k in range(n):
            i = base + k
            if r.begin[i]:
                _begin(S, TS, k, i, r, sc, tp, path)
                o.reward[i] = 0.0
                o.terminated[i] = False
                o.truncated[i] = False
                o.outcome[i] = EV_NONE
                continue
            ev = np.int64(S[at(R_EVENT, k)])
            t = np.int64(S[at(R_T, k)])
            reward = 0.0
            if IS_TARGET:
                if ev == EV_TARGET:
                    reward = np.float64(w.steps) - t
            else:
                fit = (0.0 if ev == EV_CRASH and r.crash_zero
                       else np.float64(S[at(R_SCORE, k)]))
                reward = fit - r.fit[i]
                r.fit[i] = fit
            o.reward[i] = reward
            o.terminated[i] = ev == EV_CRASH or ev == EV_TARGET
            o.truncated[i] = ev == EV_TIMEOUT or t >= r.max_steps
            o.outcome[i] = ev
        _sense_unit(S, TS, u, base, n, r, sc, w, p, tp, table_values, task_table, task_first,
                    task_step)
        for k in range(n):
            _gather(S, k, base + k, r, o)


# ------------------------------------------------------------------------------------------
# variants

class Compiled(NamedTuple):
    """The compiled entry points of one variant."""

    reset_units: Any
    step_units: Any


_VARIANTS: dict[tuple, Compiled] = {}


def _own_tag() -> str:
    return hashlib.sha256(inspect.getsource(sys.modules[__name__]).encode()).hexdigest()[:8]


def variant(task: str, model: int, precision: str, controller: str | None) -> Compiled:
    """The compiled step for a task, sensor model, precision and controller (None: motor
    actions), built once per process and cached on disk by numba."""
    key = (task, model, precision, controller)
    if key in _VARIANTS:
        return _VARIANTS[key]
    the_task = tasks.get(task)
    ctrl = controllers.get(controller) if controller else None
    tag = (f"{controller or 'motors'}_m{model}_{precision}_{task}_"
           f"{source_tag(ctrl or controllers.get('reactive'), the_task)}{_own_tag()}")
    jit = sim_jit.kernel
    consts = {"MODEL": model, "REAL": PRECISIONS[precision], "FULL": True,
              "NORMAL_TABLE": NORMAL_TABLES[precision], "TASK_START": the_task.start,
              "TASK_UPDATE": the_task.update, "TASK_SENSE": the_task.sense,
              "TASK_TABLE_SENSE": the_task.table_sense, "SEES_OBJECT": the_task.sees_object,
              "IS_TARGET": task == "target", "HAS_STEP": ctrl is not None,
              "STEP": ctrl.step if ctrl else None,
              "TASK_START_DRAWN": sim_jit.helper(bind(the_task.start.py_func,
                                                   f"_vstart_drawn_{tag}",
                                                   {"uniform": _drawn_uniform}))}
    sense_keyed = jit(bind(sense_template, f"_vsense_keyed_{tag}", consts))
    sense_drawn = jit(bind(sense_template, f"_vsense_drawn_{tag}",
                           {**consts, "noise_normals": _normals_from}))
    act_step = jit(bind(act_template, f"_vact_step_{tag}", consts))
    act_given = jit(bind(act_template, f"_vact_given_{tag}",
                         {**consts, "wheel_speeds": _given_speeds}))
    parts = {**consts, "SENSE_KEYED": sense_keyed, "SENSE_DRAWN": sense_drawn,
             "ACT_STEP": act_step, "ACT_GIVEN": act_given}
    inline = sim_jit.helper  # inlined into the units' loops: no call passing the Run per robot
    begin = inline(bind(_begin, f"_vbegin_{tag}", parts))
    pad = inline(bind(_pad_keys, f"_vpad_{tag}", parts))
    copy = inline(bind(_copy_lanes, f"_vcopy_{tag}", parts))
    sense = inline(bind(_sense_unit, f"_vsenseu_{tag}", {**parts, "_pad_keys": pad}))
    gather = inline(bind(_gather, f"_vgather_{tag}", parts))
    units = {**parts, "_begin": begin, "_copy_lanes": copy, "_sense_unit": sense,
             "_gather": gather}
    compiled = Compiled(jit(bind(_reset_units, f"_vreset_{tag}", units)),
                        jit(bind(_step_units, f"_vstep_{tag}", units)))
    _VARIANTS[key] = compiled
    return compiled


__all__ = ["ACTION_RULE", "START_DRAWN", "START_KEYED", "Compiled", "Out", "Run", "new_out",
           "new_run", "normals_dtype", "set_wheels", "variant", "wheel_rows"]
