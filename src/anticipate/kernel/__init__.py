"""The compiled kernel (numba): many robots live many epochs while they learn.

Three modules, one concept:

============  ================================================================================
``loop``      the loop templates: one unit of lanes lives its lives, step by step
``build``     a kernel variant bound, compiled and cached on disk; variants compiled up front
``lives``     :class:`KernelParams`, :func:`run_lives` (the one evaluation seam) and what is
              built on it: throughput, start draws, a controller's step alone
============  ================================================================================

The names below are the kernel's API; import them from here.
"""

from __future__ import annotations

from anticipate.kernel.build import (
    Compiled,
    CompileError,
    Kernel,
    Variant,
    bind,
    compile_variants,
    compiled_kernel,
    default_jobs,
    is_compiled,
    source_tag,
    variants,
    warm_command,
)
from anticipate.kernel.lives import (
    KernelParams,
    Lives,
    compiled_step,
    count_robot_steps,
    default_threads,
    robot_steps_total,
    run_lives,
    start_state,
    throughput,
    warm,
)
from anticipate.kernel.loop import FULL_MIN_LIVES, KernelScalars, SimdScalars
from anticipate.sim._math import PRECISIONS
from anticipate.sim.codes import (
    CRASH,
    EV_CRASH,
    EV_NONE,
    EV_TARGET,
    EV_TIMEOUT,
    OUTCOMES,
    TARGET,
    TIMEOUT,
)
from anticipate.sim.traces import N_TRACE, TRACE_FIELDS

__all__ = [
    "CRASH", "EV_CRASH", "EV_NONE", "EV_TARGET", "EV_TIMEOUT", "FULL_MIN_LIVES", "N_TRACE",
    "OUTCOMES", "PRECISIONS", "TARGET", "TIMEOUT", "TRACE_FIELDS", "CompileError", "Compiled",
    "Kernel", "KernelParams", "KernelScalars", "Lives", "SimdScalars", "Variant", "bind",
    "compile_variants", "compiled_kernel", "compiled_step", "count_robot_steps", "default_jobs",
    "default_threads", "is_compiled", "robot_steps_total", "run_lives", "source_tag",
    "start_state", "throughput",
    "variants", "warm", "warm_command",
]
