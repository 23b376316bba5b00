"""The config as the kernel sees it.  Every layer above reaches the kernel through these
doors, so a setting that selects a kernel is added in one place:

- ``KernelParams.from_config(cfg)``: the kernel's parameters of a config, computed once per
  run and passed on;
- :func:`check_data_files`: the data files a config reads (sensor and object tables), each
  read and checked once, when a config is loaded (:mod:`anticipate.kernel.datafiles`);
- :func:`variant`: the compiled kernel a config selects (:class:`~anticipate.kernel.Variant`),
  and :func:`variants`, both lane modes of each, as they are compiled up front;
- :func:`batch_key`: runs of equal keys share kernel calls (a study's batches, an
  evolution's lockstep, the long lives of many champions).

A setting that selects a kernel variant (a worked example: ``docs/extending/kernels.md``) is
read from the config in :func:`variant` alone: the study's plan, the executors' compile step
and the batches follow from :func:`variants` and :func:`batch_key`.  The kernel itself binds
it in :func:`~anticipate.kernel.compiled_kernel`, from the :class:`~anticipate.kernel.Variant`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from typing import TYPE_CHECKING

from anticipate.kernel.build import Variant
from anticipate.kernel.datafiles import check_data_files, data_files
from anticipate.kernel.lives import KernelParams

if TYPE_CHECKING:
    from anticipate.config import Config

__all__ = ["batch_key", "check_data_files", "data_files", "variant", "variants"]


def variant(cfg: Config, full: bool = True) -> Variant:
    """The compiled kernel ``cfg`` selects, in one lane mode: the one place where a config's
    settings pick a kernel variant."""
    return Variant(cfg.controller.arch, cfg.sensors.model, cfg.run.precision, full,
                   cfg.task.kind)


def variants(cfgs: Iterable[Config]) -> list[Variant]:
    """Both lane modes of the variant of each config (each once, in order): what runs of
    these configs compile up front (an evolution uses the all-lanes kernel, the long lives
    of a few champions the narrow one)."""
    return list(dict.fromkeys(replace(variant(c), full=full) for c in cfgs
                              for full in (True, False)))


def batch_key(cfg: Config) -> tuple:
    """Runs whose configs have equal keys can share kernel calls: the same kernel variant,
    the same kernel parameters but for the learning rates (per life), the same threads."""
    p = KernelParams.from_config(cfg)
    return (variant(cfg), replace(p, learning_rate=0.0, model_learning_rate=None),
            cfg.run.threads)

