"""The ``inline`` executor: every job in the driver's process, one batch at a time on
every core (see :mod:`anticipate.studies.executors`)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

from anticipate.studies.executors.base import Executor, ExecutorError


class InlineExecutor(Executor):
    """Every job in this process, one batch at a time, on every core (see the module
    docstring)."""

    name = "inline"
    compiles_up_front = True

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        if address:
            raise ExecutorError("--address is for --executor ray; --executor inline runs the "
                                "jobs in this process")
        if workers is not None:
            raise ExecutorError("--workers is for --executor local and ray; --executor inline "
                                "runs one batch at a time on the jobs' run.threads (0: every "
                                "core)")
        super().__init__(1)  # one batch at a time: its evolutions share the cores (lockstep)
        self._running = 0

    def prepare(self, variants: list) -> None:
        from anticipate import kernel

        kernel.compile_variants(variants)  # one child a core: compiling is single-threaded

    @property
    def running(self) -> int:
        return self._running

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        for job in jobs:
            self._running = 1
            try:
                result = fn(job)
            finally:
                self._running = 0
            yield result
