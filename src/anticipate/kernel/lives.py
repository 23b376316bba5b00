"""The Python face of the kernel: its parameters, :func:`run_lives` and what is built on it.

:func:`run_lives` is the one evaluation seam of the project.  It takes genomes, a wall colour
for every (life, epoch), a start key and a noise key per life, and returns for every
(life, epoch) the outcome (target / crash / timeout, :mod:`anticipate.sim.codes`), the step it
happened, the epoch fitness, the mean learning error and the weight norm at the epoch's end,
and per life the final weights (learning carries over from epoch to epoch of a life: a life
is many epochs).  How the loop runs, why it is fast and why it is deterministic:
:mod:`anticipate.kernel.loop`.  Also here: :func:`throughput` (``anticipate bench``),
:func:`start_state` (the start draws, for the Gymnasium env), :func:`warm` (a variant
compiled in a child process) and :func:`compiled_step` (a controller's step outside the
kernel, compiled as the kernel compiles it).
"""

from __future__ import annotations

import itertools
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numba as nb
import numpy as np

from anticipate import tasks
from anticipate.controllers import Controller
from anticipate.kernel import build, datafiles
from anticipate.kernel.build import (
    Kernel,
    _compile_in_child,
    _is_cached,
    bind,
    compiled_kernel,
    source_tag,
)
from anticipate.kernel.loop import (
    FULL_MIN_LIVES,
    KernelScalars,
    LifeInputs,
    LifeOutputs,
    TaskInputs,
)
from anticipate.sim import fitted, rng, sensing, sensors
from anticipate.sim import jit as sim_jit
from anticipate.sim.lanes import (
    LANES,
    R_TH,
    R_TX,
    R_TY,
    R_X,
    R_Y,
    W0,
    row,
)
from anticipate.sim.math import PRECISIONS
from anticipate.sim.traces import N_TRACE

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
    learning_rate: float = 0.0     # 0: no learning (AAA: the agent's rate, row R_LR)
    model_learning_rate: float | None = None  # AAA's model (row R_LR2); None: learning_rate
    sensor_model: str = "curve"    # "curve" or "table"
    curve_params: tuple[float, ...] = ()  # empty: sensors.CURVE_PARAMS
    table: sensors.SampleTable | None = field(default=None, compare=False)
    precision: str = "float32"     # floating-point type of the kernel's SIMD loops
    # the task (anticipate.tasks; config [task]); its settings are read by its prepare/fitness
    task: str = "target"           # task.kind
    crash_scores_zero: bool = True  # area, tracking: a crash scores the epoch 0
    cell_size: float = 0.02        # m, area: side of a cell
    object_radius: float = 0.0125  # m, tracking: the cylinder's radius
    object_speed: float = 0.02     # m/s, tracking: its speed along its path
    path: str = "shuttle"          # tracking: "shuttle" or "loop"
    near: float = 0.05             # m, tracking: a step scores when the bodies are this close
    object_curve: tuple[float, ...] = ()  # tracking: empty = sensors.CYLINDER_PARAMS
    object_table: sensors.SampleTable | None = field(default=None, compare=False)

    @classmethod
    def from_config(cls, cfg: Any, learning: bool | None = None) -> KernelParams:
        """The kernel's view of a config, its data files read once per process
        (:mod:`anticipate.kernel.datafiles`); ``learning`` overrides ``controller.learning``.
        Computed once per run and passed on."""
        w, s, c, t = cfg.world, cfg.sensors, cfg.controller, cfg.task
        learn = c.learning if learning is None else learning
        tables = datafiles.load_tables(cfg)
        agent, model = c.learning_rates if learn else (0.0, 0.0)
        return cls(
            arena_width=w.arena_width, arena_height=w.arena_height, robot_radius=w.robot_radius,
            wheel_base=w.wheel_base, time_step=w.time_step, max_speed=w.max_speed,
            target_radius=w.target_radius, start_margin=w.start_margin,
            epoch_steps=w.epoch_steps, noise_sigma=s.noise_sigma, dark_factor=s.dark_factor,
            learning_rate=agent, model_learning_rate=None if model == agent else model,
            sensor_model=s.model, curve_params=tuple(s.curve_params),
            table=tables.get("sensors.table_file"), precision=cfg.run.precision,
            task=t.kind, crash_scores_zero=t.crash_scores_zero, cell_size=t.cell_size,
            object_radius=t.object_radius, object_speed=t.object_speed, path=t.path,
            near=t.near, object_table=tables.get("task.object_table_file"),
        )

    def task_data(self) -> tasks.TaskData:
        """The task's data for the kernel (:meth:`anticipate.tasks.Task.prepare`)."""
        return tasks.get(self.task).prepare(self, PRECISIONS[self.precision])

    def epoch_fitness(self, outcome: np.ndarray, when: np.ndarray,
                      score: np.ndarray) -> np.ndarray:
        """The epoch fitness of the task from the kernel's outputs."""
        return tasks.get(self.task).fitness(outcome, when, score, self)

    @property
    def rates(self) -> tuple[float, float]:
        """(agent, model) learning rates of a life: rows R_LR and R_LR2."""
        model = self.learning_rate if self.model_learning_rate is None else self.model_learning_rate
        return float(self.learning_rate), float(model)

    @property
    def model(self) -> int:
        """The sensor model as the kernel's integer flag."""
        return sensing.MODELS[self.sensor_model]

    def scalars(self, epoch0: int = 0) -> tuple[KernelScalars, tuple[float, ...], np.ndarray]:
        """The kernel's view: its scalars, the IR curve's parameters (a tuple in the kernel's
        precision: compile-time-shaped scalars) and the sampled table's values (a dummy for
        the curve model); a ValueError names a value the kernel cannot run."""
        if self.epoch_steps >= rng.MAX_STEPS:
            raise ValueError(f"epoch_steps {self.epoch_steps} must be < {rng.MAX_STEPS}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision {self.precision!r} must be one of {sorted(PRECISIONS)}")
        if self.sensor_model not in sensing.MODELS:
            raise ValueError(f"sensor_model {self.sensor_model!r} must be one of "
                             f"{sorted(sensing.MODELS)}")
        real = PRECISIONS[self.precision]
        curve = tuple(real(v) for v in (self.curve_params or sensors.CURVE_PARAMS))
        if self.sensor_model == "curve" and not fitted.far_walls_out_of_range(
                self.arena_width, self.arena_height, curve[1]):
            raise ValueError(f"arena {self.arena_width} m x {self.arena_height} m is too small for "
                             "the IR curve: half its shorter side must be "
                             f">= d_max = {float(curve[1])} m")
        first = step = 0.0
        if self.sensor_model == "table":
            if self.table is None:
                raise ValueError("sensor_model 'table' needs a loaded SampleTable")
            values = np.ascontiguousarray(self.table.values, dtype=np.float64)
            first, step = self.table.first_distance, self.table.distance_step
        else:
            values = np.zeros((1, 1, 8))
        sc = KernelScalars(
            float(self.arena_width), float(self.arena_height), float(self.robot_radius),
            float(self.wheel_base), float(self.time_step), float(self.max_speed),
            float(self.target_radius), float(self.start_margin), float(self.noise_sigma),
            float(self.dark_factor), float(first), float(step), int(self.epoch_steps), int(epoch0))
        return sc, curve, values


@dataclass
class Lives:
    """What :func:`run_lives` returns; arrays indexed [life, epoch] unless said otherwise."""

    outcome: np.ndarray      # int8: 0 timeout, 1 target, 2 crash
    step: np.ndarray         # int32: 1-based step of the outcome (epoch_steps on a timeout)
    fitness: np.ndarray      # int32: the task's epoch fitness (target: epoch_steps - step on
    #                          reaching it, else 0; area, tracking: the score, 0 after a crash)
    error: np.ndarray        # float64: mean learning error over the epoch's steps
    weight_norm: np.ndarray  # float64: ||w|| at the end of the epoch
    final_weights: np.ndarray  # float64 [life, gene] (values of the kernel's precision)
    traces: np.ndarray       # float64 [trace, step, TRACE_FIELDS]; rows past the end are NaN
    robot_steps: int         # steps simulated in all (for throughput figures)
    #: int32: the task's raw score of the epoch (area: cells visited, tracking: steps near
    #: the object; target: 0), before a crash zeroes it
    score: np.ndarray | None = None

    @property
    def life_fitness(self) -> np.ndarray:
        """Sum of epoch fitness per life (paper §2.1)."""
        return self.fitness.sum(axis=1, dtype=np.int64)


def default_threads() -> int:
    """Kernel threads when a call asks for 0: numba's thread count (``NUMBA_NUM_THREADS``,
    the number of cores by default)."""
    return nb.config.NUMBA_NUM_THREADS


_WORK = threading.local()  # robot-steps simulated by the calls of each thread (robot_steps_total)


def robot_steps_total() -> int:
    """Robot-steps every :func:`run_lives` called from this thread has simulated so far: a
    work meter, for throughput figures of whole protocols (``reproduce``'s timing.json).  Per
    thread, so that work done meanwhile on another thread (``reproduce``'s extended lives
    beside the next evolution) is not counted twice."""
    return getattr(_WORK, "steps", 0)


def count_robot_steps(n: int) -> None:
    """Add ``n`` robot-steps to this thread's :func:`robot_steps_total`: work simulated on
    helper threads on this thread's behalf (an evolution's threads, :mod:`anticipate.
    protocol.lockstep`), so that its caller's meter sees all of it."""
    _WORK.steps = robot_steps_total() + int(n)


_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=default_threads(),
                                       thread_name_prefix="anticipate-kernel")
        return _POOL


def _run_units(kernel: Kernel, n: int, unit: int, threads: int, *args: Any) -> None:
    """Every unit of ``unit`` lives, on up to ``threads`` threads (the kernel releases the
    GIL); each thread takes the next unit when it is done, as numba's prange did."""
    n_units = -(-n // unit)
    threads = max(1, min(threads, n_units, default_threads()))
    if threads == 1:
        for u in range(n_units):
            kernel.run_unit(u * unit, min(n, (u + 1) * unit), *args)
        return
    units = itertools.count()  # next() on a count is atomic under the GIL

    def work() -> None:
        for u in units:
            if u >= n_units:
                return
            kernel.run_unit(u * unit, min(n, (u + 1) * unit), *args)

    for f in [_pool().submit(work) for _ in range(threads)]:
        f.result()


def _kernel_array(a: Any, dtype: Any) -> np.ndarray:
    """``a`` as the kernel's argument type: C-contiguous, ``dtype`` and writable.  Writable
    too: numba types a read-only array apart, so a read-only view (``broadcast_to``) would
    need a kernel compiled for it instead of the cached one."""
    return np.require(a, dtype=dtype, requirements=["C", "W"])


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
    learning_rates: np.ndarray | None = None,
) -> Lives:
    """Live ``len(genomes)`` lives of ``colours.shape[1]`` epochs each: the one evaluation seam.

    A pure function of its arguments: the same arguments give the same bits, whatever the
    threads, the unit size or the lane variant.

    :param controller: the architecture whose step runs (:func:`anticipate.controllers.get`).
    :param genomes: one genome per life, shape (lives, ``controller.n_genes``); they enter the
        kernel rounded to its precision (float32 unless ``params.precision`` is "float64").
    :param colours: the wall colour (``codes.DARK``/``WHITE``) of each epoch of each life,
        shape (lives, epochs); a broadcast view is fine.
    :param start_keys: uint64 per life, the key of its start draws (equal keys: the same
        starts).
    :param noise_keys: uint64 per life, the key of its sensor noise.
    :param params: the world's, the sensors' and the task's scalars (:class:`KernelParams`,
        from a config).
    :param trace: (life, epoch) pairs whose every step is recorded in ``traces``.
    :param threads: kernel threads; 0 means all cores.
    :param unit: lives per parallel task, 0 automatic; it changes speed only, never results.
    :param announce: say on stderr when a kernel variant compiles first, and how long it took.
    :param epoch0: the absolute index of the first epoch, for a life run in segments: start
        draws and noise are keyed by the absolute epoch, so segments of a life run one after
        the other, each from the previous one's final weights, equal the life run in one go.
    :param full: the lane variant, None automatic (all lanes when a unit holds at least
        ``FULL_MIN_LIVES`` lives, see :func:`compiled_kernel`); it changes speed only.
    :param learning_rates: per life, so one call can hold learning lives and their frozen
        controls (rate 0).  Shape [life] (or a scalar): life l learns at
        ``learning_rates[l]``, both agent and model of AAA (0 freezes every weight); shape
        [life, 2]: the (agent, model) rates of AAA and its variants (rows R_LR, R_LR2; a
        one-rate controller reads the first).  None: every life learns at ``params.rates``.
    :returns: the lives (:class:`Lives`): outcome, step, fitness, error and weight norm per
        epoch, the final weights (the kernel's values, so a segment continued from them is
        the same life), the traces.
    """
    genomes = _kernel_array(genomes, np.float64)
    if genomes.ndim != 2 or genomes.shape[1] != controller.n_genes:
        raise ValueError(f"{controller.name} needs genomes of shape (n, {controller.n_genes}), "
                         f"got {genomes.shape}")
    n = genomes.shape[0]
    colours = _kernel_array(np.broadcast_to(colours, (n, np.shape(colours)[-1])), np.int8)
    n_epochs = colours.shape[1]
    start_keys = _kernel_array(np.reshape(start_keys, n), np.uint64)
    noise_keys = _kernel_array(np.reshape(noise_keys, n), np.uint64)
    if learning_rates is None:
        learning_rates = np.broadcast_to(np.array(params.rates), (n, 2))
    learning_rates = np.asarray(learning_rates, dtype=np.float64)
    if learning_rates.ndim == 2:  # (agent, model) per life
        pairs = np.broadcast_to(learning_rates, (n, 2))
        learning_rates, model_rates = pairs[:, 0], pairs[:, 1]
    else:  # one rate a life, for both
        model_rates = learning_rates = np.broadcast_to(learning_rates, (n,))
    model_rates = _kernel_array(model_rates, np.float64)
    learning_rates = _kernel_array(learning_rates, np.float64)
    sc, curve, values = params.scalars(epoch0)
    td = params.task_data()
    task_inputs = TaskInputs(_kernel_array(td.path, np.float64),
                             _kernel_array(td.table, np.float64), float(td.table_first),
                             float(td.table_step))
    trace = list(trace or [])
    trace_slot = np.full((n, n_epochs), -1, dtype=np.int64)
    for b, (li, e) in enumerate(trace):
        if not (0 <= li < n and 0 <= e < n_epochs):
            raise ValueError(f"trace ({li}, {e}) outside {n} lives x {n_epochs} epochs")
        trace_slot[li, e] = b
    out = LifeOutputs(
        outcome=np.zeros((n, n_epochs), dtype=np.int8),
        when=np.zeros((n, n_epochs), dtype=np.int32),
        err_mean=np.zeros((n, n_epochs)),
        wnorm=np.zeros((n, n_epochs)),
        final_w=np.zeros_like(genomes),
        traces=np.full((max(len(trace), 1), params.epoch_steps, N_TRACE), np.nan),
        score=np.zeros((n, n_epochs), dtype=np.int32))
    inputs = LifeInputs(genomes, colours, start_keys, noise_keys, learning_rates, model_rates,
                        trace_slot)
    threads = max(1, min(threads or default_threads(), default_threads()))  # as _run_units
    if unit <= 0 and threads == 1:
        # one unit: its lanes take every next life, so they drain once, at the call's end
        # (2x the rate of four units on the unequal lives of early generations, measured)
        unit = max(n, 1)
    elif unit <= 0:  # two units a thread: enough to balance the threads, few drains
        # (n/(2 threads) lives a unit: 1.15x the rate of n/(4 threads) on early generations'
        # unequal lives, 11 AAA runs in lockstep on 2 threads, measured)
        unit = max(-(-n // (2 * threads)), min(LANES, -(-n // threads)))
    if full is None:
        full = min(unit, n) >= FULL_MIN_LIVES
    kernel = compiled_kernel(controller, params.model, params.precision, full, params.task)
    fresh = not kernel.run_unit.signatures and not _is_cached(kernel)
    t0 = time.perf_counter()
    if fresh:
        if announce:
            print(f"anticipate: compiling the {controller.name} kernel (first run only, "
                  "cached on disk afterwards)...", file=sys.stderr, flush=True)
        _compile_in_child(controller, params.model, params.precision, full, params.task)
    if n:
        _run_units(kernel, n, unit, threads, inputs, sc, curve, values, controller.n_state, out,
                   td.scalars, task_inputs, td.words)
    if fresh and announce:
        print(f"anticipate: compiled in {time.perf_counter() - t0:.1f} s", file=sys.stderr,
              flush=True)
    fitness = params.epoch_fitness(out.outcome, out.when, out.score)
    steps = int(out.when.sum(dtype=np.int64))
    _WORK.steps = robot_steps_total() + steps
    return Lives(out.outcome, out.when, fitness, out.err_mean, out.wnorm, out.final_w,
                 out.traces[: len(trace)], steps, out.score)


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
    kernel = compiled_kernel(controller, params.model, params.precision, full=False,
                             task=params.task)
    sc, _, _ = params.scalars()
    td = params.task_data()
    S = np.zeros(W0 * LANES, dtype=PRECISIONS[params.precision])
    TS = np.zeros(td.words * LANES, dtype=np.int64)
    one = np.ones(1)
    inputs = LifeInputs(one[None, :], np.full((1, epoch + 1), colour, dtype=np.int8),
                        np.array([start_key], dtype=np.uint64), np.zeros(1, np.uint64), one,
                        one, np.full((1, epoch + 1), -1, dtype=np.int64))
    kernel.start_epoch(S, TS, 0, 0, epoch, inputs, sc, td.scalars,
                       _kernel_array(td.path, np.float64))
    return tuple(float(row(S, r)[0]) for r in (R_X, R_Y, R_TH, R_TX, R_TY))



def warm(name: str, model: str = "curve", precision: str = "float32", full: bool = True,
         task: str = "target") -> None:
    """Compile (and cache) the kernel of architecture ``name`` for a sensor model ("curve" or
    "table"), a precision, a lane mode and a task: a 2-step life."""
    from anticipate import controllers as registry

    build._IN_CHILD = True  # this process is the child that compiles
    ctrl = registry.get(name)
    table = None
    if model != "curve":
        table = sensors.SampleTable(n_sensors=8, n_orientations=180, n_distances=20,
                                    first_distance=0.005, distance_step=0.002,
                                    values=np.zeros((20, 180, 8)), path="<warm-up>")
    params = KernelParams(epoch_steps=2, sensor_model=model, table=table, precision=precision,
                          task=task)
    keys = np.arange(2, dtype=np.uint64)
    run_lives(ctrl, np.zeros((2, ctrl.n_genes)), np.zeros((1, 1), np.int8), keys, keys, params,
              announce=False, full=full)


# ------------------------------------------------------------------ a controller's step alone

STEP: Any = None  # placeholder: compiled_step binds each controller's step here


def _step_template(S, n):
    STEP(S, n)


_STEPS: dict[str, object] = {}


def compiled_step(controller: Controller):
    """``controller.step`` compiled as the kernel compiles it (``sim.jit.KERNEL``:
    multiply-adds may fuse), so that a step driven from Python computes the kernel's bits."""
    if controller.name not in _STEPS:
        name = f"_step_{controller.name}_{source_tag(controller)}"
        _STEPS[controller.name] = sim_jit.kernel(
            bind(_step_template, name, {"STEP": controller.step}))
    return _STEPS[controller.name]
