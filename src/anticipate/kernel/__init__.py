"""The compiled kernel (numba): many robots live many epochs while they learn.

Three modules, one concept:

============  ================================================================================
``loop``      the loop templates: one unit of lanes lives its lives, step by step
``build``     a kernel variant bound, compiled and cached on disk; variants compiled up front
``lives``     :class:`KernelParams`, :func:`run_lives` (the one evaluation seam) and what is
              built on it: throughput, start draws, a controller's step alone
``settings``  the config as the kernel sees it: the variant it selects, which runs share
              kernel calls (and ``datafiles``: the tables it reads, each once)
============  ================================================================================

The names below are the kernel's API; import them from here.  ``sense_template`` and
``act_template`` are the loop's sensing and acting steps as templates, for another compiled
loop to bind as :func:`compiled_kernel` does (the Gymnasium vector env).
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
from anticipate.kernel.loop import _act as act_template
from anticipate.kernel.loop import _sense as sense_template
from anticipate.kernel.settings import batch_key, check_data_files, data_files
from anticipate.kernel.settings import variants as config_variants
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
from anticipate.sim.math import PRECISIONS
from anticipate.sim.traces import N_TRACE, TRACE_FIELDS

__all__ = [
    "CRASH", "EV_CRASH", "EV_NONE", "EV_TARGET", "EV_TIMEOUT", "FULL_MIN_LIVES", "N_TRACE",
    "OUTCOMES", "PRECISIONS", "TARGET", "TIMEOUT", "TRACE_FIELDS", "CompileError", "Compiled",
    "Kernel", "KernelParams", "KernelScalars", "Lives", "SimdScalars", "Variant",
    "act_template", "batch_key",
    "bind", "check_data_files", "compile_variants", "config_variants",
    "data_files", "compiled_kernel", "compiled_step", "count_robot_steps", "default_jobs",
    "default_threads", "is_compiled", "robot_steps_total", "run_lives", "sense_template",
    "source_tag",
    "start_state", "throughput",
    "variants", "warm", "warm_command",
]
