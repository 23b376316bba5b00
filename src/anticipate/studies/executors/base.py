"""The executor seam (:class:`Executor`), what it yields for a job it could not finish
(:class:`JobFailed`), its one-line error and the environment of every worker; the executors
themselves are one a module beside this one (see :mod:`anticipate.studies.executors`)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

#: the environment of every worker: one kernel thread
WORKER_ENV = {"NUMBA_NUM_THREADS": "1"}
#: environment variables passed on to Ray workers when the driver has them: the data folders
#: (anticipate.data), a test hook
FORWARDED_ENV = ("ANTICIPATE_DATA", "ANTICIPATE_FAULT", "ANTICIPATE_FAULT_ONCE")


class ExecutorError(RuntimeError):
    """The executor could not run the jobs (workers kept dying, Ray missing, ...): one line."""


@dataclass(frozen=True)
class JobFailed:
    """What :meth:`Executor.map` yields for a job whose worker died more often than the
    executor retries it (the other jobs go on)."""

    job: Any
    error: str


def default_workers() -> int:
    """One worker a core (of those this process may use)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


class Executor:
    """Runs independent jobs; see the module docstring."""

    name: ClassVar[str] = ""
    #: whether :meth:`prepare` compiles the kernels before the jobs (else each job does)
    compiles_up_front: ClassVar[bool] = False

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        self.workers = workers
        self.address = address
        #: the directory an executor writes its own log in (the study's DIR; Ray's lines go
        #: to DIR/ray.log); None: it keeps to its defaults
        self.log_dir: Path | None = None
        #: no line of the executor's own on the terminal (``--quiet``: not even the one that
        #: names its log)
        self.quiet = False

    def prepare(self, variants: list) -> None:
        """Compile the kernel ``variants`` (:class:`anticipate.kernel.lives.Variant`) the jobs
        need, where this executor can do it before the jobs start."""

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        """``fn(job)`` of every job, yielded as each finishes (a :class:`JobFailed` for a job
        the executor could not finish)."""
        raise NotImplementedError

    @property
    def running(self) -> int:
        """Jobs started and not finished (for the progress line)."""
        return 0

    @property
    def slots(self) -> int:
        """How many jobs run at once (a study cuts its jobs into at least this many batches)."""
        return max(1, self.workers or 1)

    def close(self) -> None:
        """Let go of what the executor keeps between :meth:`map` calls (worker processes);
        :meth:`map` may still be called after it."""
