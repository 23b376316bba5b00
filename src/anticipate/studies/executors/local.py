"""The ``local`` executor: worker processes on this machine (see
:mod:`anticipate.studies.executors`).  A worker imports this module for its initializer
before it may import numba: no numba at module level."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from anticipate.studies.executors.base import (
    WORKER_ENV,
    Executor,
    ExecutorError,
    default_workers,
)


def _init_worker(parent: int, env: dict[str, str]) -> None:
    """A local worker's first act, before it imports numba: one kernel thread; Ctrl-C is the
    parent's to handle; die with the parent."""
    if "numba" in sys.modules:  # pragma: no cover - the environment would come too late
        raise RuntimeError("numba was imported before the worker set NUMBA_NUM_THREADS")
    os.environ.update(env)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover
            pass
    if os.getppid() != parent:  # the parent died before prctl
        os._exit(1)


class LocalExecutor(Executor):
    """Worker processes on this machine (see the module docstring)."""

    name = "local"
    compiles_up_front = True
    #: new pools after workers died, before giving up
    retries = 3

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        if address:
            raise ExecutorError("--address is for --executor ray; the local executor runs on "
                                "this machine")
        super().__init__(workers or default_workers())
        self._futures: dict[Future, int] = {}
        # one pool for every map() call until close(): a calibration's trials, each a map(),
        # then reuse the workers with their imports and loaded kernels
        self._pool: ProcessPoolExecutor | None = None
        self._ctx = _SpawnContext()

    def prepare(self, variants: list) -> None:
        from anticipate import kernel

        kernel.compile_variants(variants, self.workers)

    @property
    def running(self) -> int:
        return sum(f.running() for f in self._futures)

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        todo = dict(enumerate(jobs))
        restarts = 0
        while todo:
            if self._pool is None:
                self._ctx = _SpawnContext()
                self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=self._ctx,
                                                 initializer=_init_worker,
                                                 initargs=(os.getpid(), dict(WORKER_ENV)))
            pool = self._pool
            broken = False
            try:
                self._futures = {pool.submit(fn, job): i for i, job in todo.items()}
                pending = set(self._futures)
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in sorted(done, key=self._futures.__getitem__):
                        try:
                            result = f.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        del todo[self._futures[f]]
                        yield result
            finally:
                if todo and not broken:  # stopped early (Ctrl-C, an error): stop the workers
                    _kill_workers(pool, self._ctx)
                if todo or broken:  # else the pool stays for the next map()
                    pool.shutdown(wait=True, cancel_futures=True)
                    self._pool = None
                self._futures = {}
            if broken:
                restarts += 1
                if restarts > self.retries:
                    raise ExecutorError(f"worker processes died {restarts} times ({len(todo)} "
                                        "jobs unfinished); rerun the command (finished jobs "
                                        "are kept)")


    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class _SpawnContext:
    """The ``spawn`` multiprocessing context, keeping the processes it starts: a pool's
    workers, which :class:`ProcessPoolExecutor` has no public handle on before Python 3.14
    (``kill_workers``).  Anything else is the context's own."""

    def __init__(self) -> None:
        self._ctx = multiprocessing.get_context("spawn")
        self.processes: list[multiprocessing.process.BaseProcess] = []

    def Process(self, *args: Any, **kwargs: Any) -> multiprocessing.process.BaseProcess:  # noqa: N802
        p = self._ctx.Process(*args, **kwargs)
        self.processes.append(p)
        return p

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctx, name)


def _kill_workers(pool: ProcessPoolExecutor, ctx: _SpawnContext) -> None:
    """SIGKILL the pool's workers (their jobs resume from their checkpoints): a running job
    would otherwise hold a Ctrl-C until it ends."""
    kill = getattr(pool, "kill_workers", None)  # Python >= 3.14
    if kill is not None:
        kill()
        return
    for p in ctx.processes:
        if p.is_alive():
            p.kill()
