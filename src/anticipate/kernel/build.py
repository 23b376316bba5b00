"""Building the kernel: a variant bound from the loop templates, compiled, cached on disk;
the variants a run will need compiled up front, in parallel.

:func:`compiled_kernel` binds a controller's step and a task's functions (and the sensor
model, precision and lane mode) into the templates of :mod:`anticipate.kernel.loop` as
globals and compiles them with the flags of :mod:`anticipate.sim._jit`.

A kernel variant (:class:`Variant`) is one controller, sensor model,
precision, lane mode and task (:mod:`anticipate.tasks`).  Compiling one takes seconds to a
minute; loading it from numba's on-disk cache afterwards takes well under a second.
:func:`compile_variants` compiles every
variant that is not cached yet, each in its own child process (``kernel.warm``), as many at
a time as there are cores: what ``anticipate compile`` runs, and what ``reproduce`` and the
study executors run before their first job.

Where the cache lives: numba writes it beside the sources (``src/anticipate/__pycache__``)
or in ``NUMBA_CACHE_DIR``.  A cache is valid only for the same sources (:func:`source_tag`),
numba version and CPU: share ``NUMBA_CACHE_DIR`` only between machines whose CPU model and
features match exactly; elsewhere compile once per machine.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import subprocess
import sys
import time
import types
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, NamedTuple

from anticipate import controllers, tasks
from anticipate.controllers import Controller
from anticipate.controllers import base as controllers_base
from anticipate.kernel import loop
from anticipate.kernel.loop import (
    _act,
    _compact,
    _idle,
    _record_trace,
    _run_unit,
    _sense,
    _start_epoch,
    _weight_norm,
)
from anticipate.sim import _jit, _math, codes, fitted, lanes, rng, sensing, sensors, traces, world
from anticipate.sim.math import PRECISIONS
from anticipate.sim.rng import NORMAL_TABLES
from anticipate.sim.sensing import (
    MODEL_CURVE,
)


class CompileError(RuntimeError):
    """A child process failed to compile a variant (its stderr's last line is attached)."""


@dataclass(frozen=True)
class Compiled:
    """What compiling one variant did."""

    variant: Variant
    seconds: float   # wall time of its child process (0 when it was cached already)
    cached: bool     # it was in the on-disk cache already: nothing compiled

    def as_dict(self) -> dict:
        v = self.variant
        return {"arch": v.arch, "model": v.model, "precision": v.precision,
                "lanes": "all" if v.full else "narrow", "task": v.task,
                "seconds": round(self.seconds, 3), "cached": self.cached}


def variants(archs: Iterable[str], precisions: Iterable[str] = ("float32",),
             models: Iterable[str] = ("curve",),
             kinds: Iterable[str] = ("target",)) -> list[Variant]:
    """Both lane modes of every (architecture, model, precision, task): what runs need (an
    evolution's generations use the all-lanes kernel, the long lives of a few champions the
    narrow one)."""
    kinds = list(kinds)
    return [Variant(a, m, p, full, t) for a in archs for m in models for p in precisions
            for t in kinds for full in (True, False)]


def default_jobs() -> int:
    """Children at a time: one a core (compiling is single-threaded)."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


def compile_variants(todo: Iterable[Variant], jobs: int = 0,
                     progress: Callable[[Compiled, int, int], None] | None = None,
                     ) -> list[Compiled]:
    """Compile every variant of ``todo`` that is not cached, ``jobs`` children at a time
    (0: one a core); returns one :class:`Compiled` a variant, in the order given.

    Variants are started longest first (AAA's kernels are the largest) so the last child to
    finish is a short one.  ``progress(done, n_done, n_total)`` is called as each finishes.
    Raises :class:`CompileError` naming the variant when a child fails."""
    todo = list(dict.fromkeys(todo))
    jobs = jobs or default_jobs()
    results: dict[Variant, Compiled] = {}
    pending = []
    for v in todo:
        if is_compiled(v):
            results[v] = Compiled(v, 0.0, True)
        else:
            pending.append(v)
    pending.sort(key=lambda v: (-_cost(v), todo.index(v)))
    running: dict[subprocess.Popen, tuple[Variant, float]] = {}
    n_total = len(todo)
    for v in results.values():
        if progress:
            progress(v, len(results), n_total)
    env = dict(os.environ)
    try:
        while pending or running:
            while pending and len(running) < jobs:
                v = pending.pop(0)
                proc = subprocess.Popen(warm_command(v), stdout=subprocess.DEVNULL,
                                        stderr=subprocess.PIPE, text=True, env=env)
                running[proc] = (v, time.perf_counter())
            proc = _wait_any(running)
            v, t0 = running.pop(proc)
            err = proc.stderr.read() if proc.stderr else ""
            if proc.returncode != 0:
                last = (err.strip().splitlines() or ["(no output)"])[-1]
                raise CompileError(f"compiling the {v.label} kernel failed (exit "
                                   f"{proc.returncode}): {last}")
            results[v] = Compiled(v, time.perf_counter() - t0, False)
            if progress:
                progress(results[v], len(results), n_total)
    finally:
        for proc in running:
            proc.kill()
    return [results[v] for v in todo]


def _cost(v: Variant) -> float:
    """A rough relative compile cost, for the start order only: the genome's size (AAA's 101
    genes compile longest), more for the sampled-table model."""
    return controllers.get(v.arch).n_genes * (1.5 if v.model == "table" else 1.0)


def _wait_any(running: dict[subprocess.Popen, tuple[Variant, float]]) -> subprocess.Popen:
    """The first of ``running`` to exit (polling: portable, and children run for seconds)."""
    while True:
        for proc in running:
            if proc.poll() is not None:
                return proc
        time.sleep(0.05)


class Kernel(NamedTuple):
    """The compiled parts of one kernel variant."""

    run_unit: Any     # run_unit(lo, hi, inputs, scalars, curve, table_values, n_state, out,
    #                            task_scalars, task_inputs, task_words)
    start_epoch: Any  # start_epoch(S, TS, k, life, epoch, inputs, scalars, task_scalars, path)
    weight_norm: Any  # weight_norm(S, k, n_genes)


@dataclass(frozen=True)
class Variant:
    """One compiled kernel: a controller, a sensor model, a precision, a lane mode and a task."""

    arch: str
    model: str = "curve"        # "curve" or "table" (sensors.model)
    precision: str = "float32"  # run.precision
    full: bool = True           # all LANES lanes (True) or the first NARROW
    task: str = "target"        # task.kind

    @property
    def label(self) -> str:
        mode = "all-lanes" if self.full else "narrow-lanes"
        task = "" if self.task == "target" else f"/{self.task}"
        return f"{self.arch}/{self.model}/{self.precision}/{mode}{task}"


def source_tag(controller: Controller, task: tasks.Task | None = None) -> str:
    """A hash of every source the kernel is built from, so a changed file recompiles."""
    task = task or tasks.get("target")
    h = hashlib.sha256()
    mods = [_jit, _math, codes, lanes, rng, traces, world, fitted, sensors, sensing,
            controllers_base, loop, sys.modules[__name__],
            sys.modules[controller.step.py_func.__module__], sys.modules["anticipate.tasks.base"]]
    mods += [sys.modules[m] for m in task.modules]
    for mod in dict.fromkeys(mods):
        h.update(inspect.getsource(mod).encode())
    return h.hexdigest()[:10]


def bind(fn, name: str, extra: dict) -> types.FunctionType:
    """``fn`` with its own globals: its module's, updated with ``extra`` (the compile-time
    constants and compiled parts of one kernel variant)."""
    g = dict(fn.__globals__)
    g.update(extra)
    f = types.FunctionType(fn.__code__, g, name)
    f.__qualname__ = name
    f.__module__ = fn.__module__
    return f


_COMPILED: dict[tuple, Kernel] = {}


def compiled_kernel(controller: Controller, model: int = MODEL_CURVE, precision: str = "float32",
                    full: bool = True, task: str = "target") -> Kernel:
    """The kernel for ``controller``, a sensor model, a precision ("float32" or "float64"), a
    lane mode and a task (:mod:`anticipate.tasks`), compiled (or loaded from the on-disk cache)
    once per process.

    ``full``: every SIMD loop runs over all LANES lanes, a compile-time trip count (measured:
    ~2x faster than a run-time count, which costs remainder loops and run-time overlap checks
    between rows); else over the first NARROW lanes, also a compile-time count (a batch of a
    few lives, as the long lives of 11 champions, then costs NARROW lanes, not LANES).  Both
    compute the same bits."""
    key = (controller.name, model, precision, full, task)
    if key in _COMPILED:
        return _COMPILED[key]
    the_task = tasks.get(task)
    mode = "full" if full else "part"
    # the target task's names are those of the kernels before tasks existed
    kind = "" if task == "target" else f"_{task}"
    tag = (f"{controller.name}_m{model}_{precision}_{mode}{kind}_"
           f"{source_tag(controller, the_task)}")
    consts = {"MODEL": model, "REAL": PRECISIONS[precision], "FULL": full,
              "NORMAL_TABLE": NORMAL_TABLES[precision], "TASK_START": the_task.start,
              "TASK_UPDATE": the_task.update, "TASK_SENSE": the_task.sense,
              "TASK_TABLE_SENSE": the_task.table_sense,
              "SEES_OBJECT": the_task.sees_object}
    jit = _jit.kernel
    start_epoch = jit(bind(_start_epoch, f"_start_epoch_{tag}", consts))
    weight_norm = jit(bind(_weight_norm, f"_weight_norm_{tag}", consts))
    sense = jit(bind(_sense, f"_sense_{tag}", consts))
    act = jit(bind(_act, f"_act_{tag}", consts))
    # the lane tiers of a unit's last lives (_run_unit): all lanes -> NARROW, NARROW -> one
    fewer = {**consts, "FULL": False, "ONE": not full}
    sense_fewer = jit(bind(_sense, f"_sense_fewer_{tag}", fewer))
    act_fewer = jit(bind(_act, f"_act_fewer_{tag}", fewer))
    sense_narrow, act_narrow = (sense_fewer, act_fewer) if full else (sense, act)
    idle = jit(bind(_idle, f"_idle_{tag}", consts))
    record = jit(bind(_record_trace, f"_record_trace_{tag}",
                      {**consts, "WEIGHT_NORM": weight_norm}))
    run_unit = jit(bind(_run_unit, f"_run_unit_{tag}", {
        **consts, "STEP": controller.step, "SENSE": sense, "ACT": act,
        "SENSE_NARROW": sense_narrow, "ACT_NARROW": act_narrow,
        "SENSE_ONE": sense_fewer, "ACT_ONE": act_fewer,
        "_compact": jit(bind(_compact, f"_compact_{tag}", {**consts, "_idle": idle})),
        "_idle": idle,
        "START_EPOCH": start_epoch, "WEIGHT_NORM": weight_norm, "_record_trace": record}))
    kernel = Kernel(run_unit, start_epoch, weight_norm)
    _COMPILED[key] = kernel
    return kernel


_IN_CHILD = False  # True in the child process that compiles a kernel


def _compile_in_child(controller: Controller, model: int, precision: str, full: bool,
                      task: str = "target") -> None:
    """Compile a registered controller's kernel in a child process, which writes the on-disk
    cache; this process then loads it from there.

    Why: measured here (numba 0.68), a kernel run in the process that compiled it is 2-3x
    slower than the same kernel loaded from the cache by any later process (reactive: 5-7 vs
    15-21 M robot-steps/s); the cause is not understood.  If the child fails (no writable
    cache, an unregistered controller), this process compiles the kernel itself, as usual.
    """
    from anticipate import controllers as registry

    # a child process knows the package's controllers only, not one registered from outside
    if (_IN_CHILD or registry.REGISTRY.get(controller.name) is not controller
            or not controller.step.py_func.__module__.startswith("anticipate.")):
        return
    model_name = {v: k for k, v in sensing.MODELS.items()}[model]
    try:
        subprocess.run(warm_command(Variant(controller.name, model_name, precision, full, task)),
                       check=True, capture_output=True, timeout=1800)
    except (OSError, subprocess.SubprocessError):
        pass


def warm_command(variant: Variant) -> list[str]:
    """The command line of a child process that compiles (and caches) one variant."""
    code = ("from anticipate import kernel; "
            f"kernel.warm({variant.arch!r}, {variant.model!r}, {variant.precision!r}, "
            f"{variant.full!r}, {variant.task!r})")
    return [sys.executable, "-c", code]


def _is_cached(kernel: Kernel) -> bool:
    try:
        return os.path.exists(kernel.run_unit._cache._cache_file._index_path)
    except AttributeError:  # numba internals moved: just say nothing
        return True


def is_compiled(variant: Variant) -> bool:
    """Whether ``variant`` is in numba's on-disk cache (loading it then takes well under a
    second); compiles nothing."""
    from anticipate import controllers as registry

    kernel = compiled_kernel(registry.get(variant.arch), sensing.MODELS[variant.model],
                             variant.precision, variant.full, variant.task)
    return bool(kernel.run_unit.signatures) or _is_cached(kernel)


if __name__ == "__main__":  # pragma: no cover - `python -m anticipate.kernel.build ARCH...`
    for c in compile_variants(variants(sys.argv[1:] or ["aaa"])):
        print(c.as_dict())
