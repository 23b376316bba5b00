"""Where a study's jobs run: the Executor seam (SPEC §4) and its registry.

An executor maps a function over independent jobs and yields the results as they finish::

    ex = get_executor("local", workers=2)
    ex.prepare(variants)                 # compile the kernels, where this executor can
    for result in ex.map(run_job, jobs):  # in completion order
        ...

A job is a pure function of its identity, so what comes out does not depend on the executor,
the number of workers or the order of completion.  Every worker runs its kernel on one thread
(``NUMBA_NUM_THREADS=1``, set before numba is imported there: ``run.threads = 0`` then means
one thread, and the config, which ``run.threads`` is part of, stays as it is).

=========  ==================================================================================
``local``  worker processes on this machine (``spawn``, not ``fork``), ``workers`` at a time
           (default: one a core).  The kernels are compiled in this process before the pool
           starts.  A worker that dies (killed, out of memory) breaks the pool: a new pool
           takes the unfinished jobs, at most ``retries`` times; each job resumes from its
           checkpoint.  The workers die with this process (Linux: ``PR_SET_PDEATHSIG``).
``ray``    Ray tasks (``pip install "anticipate[ray]"``).  ``address`` (``auto``,
           ``ray://host:10001``) joins a running cluster; without it a local Ray instance of
           ``workers`` CPUs is started, listening on 127.0.0.1 only, and stopped at the end.
           A task whose worker dies is retried (``max_retries``); each node compiles its
           kernels once, in the first job that needs them (a lock in numba's cache
           directory).  Ray itself must be installed on every node with this package.
=========  ==================================================================================

On a cluster, ``DIR`` should be on a file system every node mounts at the same path: a job
writes its run directory where it runs (the driver also writes each ``result.json`` it
receives, so results.csv is complete either way, but champions stay on the nodes).  Relative
paths in the config (``sensors.table_file``) are read from the driver's working directory,
which a worker enters when it exists there; a data file named alone is looked up in the
driver's ``ANTICIPATE_DATA``, which Ray workers are given.  Each node's numba cache is its own
(``NUMBA_CACHE_DIR`` in the environment of ``ray start``, or the package's ``__pycache__``):
share one only between machines whose CPU model and features match exactly.

The local Ray instance: ``ray.init(address="local", _node_ip_address="127.0.0.1")`` with
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` set before Ray is imported (Ray's single-machine mode:
without it Ray resolves 127.0.0.1 to the machine's address and its servers listen on every
interface); no dashboard.  A SIGKILL of the driver leaves two Ray agent processes running
(Ray's doing); Ctrl-C and SIGTERM stop the instance.

A new executor is a class with ``name``, ``prepare``, ``map`` and ``running``, and one line:
``EXECUTORS["mine"] = MyExecutor``.

No numba at module level here: a local worker imports this module (for its initializer)
before it may import numba.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, ClassVar

__all__ = ["EXECUTORS", "Executor", "ExecutorError", "JobFailed", "LocalExecutor", "RayExecutor",
           "WORKER_ENV", "default_workers", "get_executor", "start_local_ray"]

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

    def close(self) -> None:
        """Let go of what the executor keeps between :meth:`map` calls (worker processes);
        :meth:`map` may still be called after it."""


# ------------------------------------------------------------------------------------ local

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

    def prepare(self, variants: list) -> None:
        from anticipate import kernel

        kernel.compile_variants(variants, self.workers)

    @property
    def running(self) -> int:
        return sum(f.running() for f in self._futures)

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        todo = dict(enumerate(jobs))
        ctx = multiprocessing.get_context("spawn")
        restarts = 0
        while todo:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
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
                    _kill_workers(pool)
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


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    for p in list(getattr(pool, "_processes", {}).values()):
        try:
            p.kill()
        except (OSError, AttributeError):  # pragma: no cover - gone already
            pass


# -------------------------------------------------------------------------------------- ray

def _import_ray():
    # ray reads this once, at import: with it, a local instance whose node address is
    # 127.0.0.1 binds its servers to 127.0.0.1 instead of every interface
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise ExecutorError('--executor ray needs Ray: pip install "anticipate[ray]"') from None
    return ray


def start_local_ray(workers: int) -> None:
    """Start a local Ray instance of ``workers`` CPUs in this process, listening on 127.0.0.1
    only, no dashboard (what ``--executor ray`` without ``--address`` does; the tests share
    one)."""
    import logging

    ray = _import_ray()
    consts = getattr(getattr(ray, "_private", None), "ray_constants", None)
    if consts is not None and getattr(consts, "ENABLE_RAY_CLUSTER", False):
        consts.ENABLE_RAY_CLUSTER = False  # ray was imported before _import_ray set it
    # "local": a new instance, not one found on this machine (ray start) or in RAY_ADDRESS
    env_address = os.environ.pop("RAY_ADDRESS", None)
    try:
        ray.init(address="local", num_cpus=workers, include_dashboard=False,
                 _node_ip_address="127.0.0.1", log_to_driver=False,
                 logging_level=logging.WARNING)
    finally:
        if env_address is not None:
            os.environ["RAY_ADDRESS"] = env_address
    address = ray.util.get_node_ip_address()
    if address != "127.0.0.1":
        ray.shutdown()
        raise ExecutorError(f"the local Ray instance listens on {address}, not 127.0.0.1 only; "
                            "use --executor local, or a cluster on a private network "
                            "(--address)")


class RayExecutor(Executor):
    """Ray tasks on a local instance or a cluster (see the module docstring)."""

    name = "ray"
    #: retries of a task whose worker died
    max_retries = 3

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        super().__init__(workers, address)
        self._in_flight = 0
        self._cpus = 0

    @property
    def running(self) -> int:
        return min(self._in_flight, self._cpus or self._in_flight)

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        ray = _import_ray()
        started = False
        if not ray.is_initialized():
            if self.address:
                import logging

                try:
                    ray.init(address=self.address, log_to_driver=False,
                             logging_level=logging.WARNING)
                except Exception as e:  # noqa: BLE001 - no cluster there, ray[client] missing
                    why = (str(e).strip().splitlines() or [type(e).__name__])[0]
                    raise ExecutorError(f"cannot join the Ray cluster at --address "
                                        f"{self.address} ({why}); start it with `ray start "
                                        "--head`, or leave --address out for a local "
                                        "instance") from None
            else:
                start_local_ray(self.workers or default_workers())
                started = True
        env = dict(WORKER_ENV)
        env.update({k: os.environ[k] for k in FORWARDED_ENV if k in os.environ})
        task = ray.remote(fn).options(max_retries=self.max_retries, num_cpus=1,
                                      runtime_env={"env_vars": env})
        self._cpus = int(ray.cluster_resources().get("CPU", 0))
        # at most `workers` in flight when it is given (a share of a cluster), else all
        cap = self.workers if (self.workers and self.address) else None
        queue = list(jobs)
        pending: list = []
        job_of: dict = {}
        try:
            while queue or pending:
                while queue and (cap is None or len(pending) < cap):
                    job = queue.pop(0)
                    ref = task.remote(job)
                    job_of[ref] = job
                    pending.append(ref)
                self._in_flight = len(pending)
                done, pending = ray.wait(pending, num_returns=1)
                try:
                    result = ray.get(done[0])
                except ray.exceptions.RayError as e:  # its worker died max_retries + 1 times
                    why = (str(e).strip().splitlines() or [type(e).__name__])[0]
                    result = JobFailed(job_of[done[0]], f"{type(e).__name__} after "
                                       f"{self.max_retries} retries: {why}")
                del job_of[done[0]]
                self._in_flight = len(pending)
                yield result
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            self._in_flight = 0
            if started:
                ray.shutdown()


#: executor name -> class (``--executor``)
EXECUTORS: dict[str, type[Executor]] = {"local": LocalExecutor, "ray": RayExecutor}


def get_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor ``name`` (:data:`EXECUTORS`)."""
    if name not in EXECUTORS:
        import difflib

        close = difflib.get_close_matches(name, list(EXECUTORS), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ExecutorError(f"unknown executor {name!r}; {hint}allowed: {', '.join(EXECUTORS)}")
    return EXECUTORS[name](workers, address)
