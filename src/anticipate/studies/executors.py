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

==========  ==================================================================================
``local``   worker processes on this machine (``spawn``, not ``fork``), ``workers`` at a time
            (default: one a core).  The kernels are compiled in this process before the pool
            starts.  A worker that dies (killed, out of memory) breaks the pool: a new pool
            takes the unfinished jobs, at most ``retries`` times; each job resumes from its
            checkpoint.  The workers die with this process (Linux: ``PR_SET_PDEATHSIG``).
``inline``  every job in this process, one batch at a time (one slot), on the jobs'
            ``run.threads`` (0: every core): their evolutions share the cores as
            ``reproduce``'s do
            (:mod:`anticipate.protocol.lockstep`).  No worker process to start (a small
            study's largest fixed cost), and a debugger or profiler sees the jobs; a job's
            error fails that job, Ctrl-C stops the study at once (each run saves its
            checkpoint).  No retries: nothing can die but the study itself.
``ray``     Ray tasks (``pip install "anticipate-khepera[ray]"``).  ``address`` (``auto``,
            ``ray://host:10001``) joins a running cluster; without it a local Ray instance of
            ``workers`` CPUs is started, listening on 127.0.0.1 only, and stopped at
            :meth:`~Executor.close`.  A task whose worker or node dies is retried
            (``max_retries``); each node compiles its
            kernels once, in the first job that needs them (a lock in numba's cache
            directory).  Ray itself must be installed on every node with this package.
==========  ==================================================================================

On a cluster, ``DIR`` should be on a file system every node mounts at the same path: a job
writes its run directory where it runs (the driver also writes each ``result.json`` it
receives, so results.csv is complete either way, but champions stay on the nodes).  Relative
paths in the config (``sensors.table_file``) are read from the driver's working directory,
which a worker enters when it exists there; a data file named alone is looked up in the
driver's ``ANTICIPATE_DATA``, which Ray workers are given.  Each node's numba cache is its own
(``NUMBA_CACHE_DIR`` in the environment of ``ray start``, or the package's ``__pycache__``):
share one only between machines whose CPU model and features match exactly.

The local Ray instance: ``ray.init(address="local")`` with
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` set before Ray is imported (Ray's single-machine mode:
without it Ray takes the machine's address and its servers listen on every interface; a
process that imported Ray before is refused a local instance); no dashboard.  A SIGKILL of
the driver leaves two Ray agent processes running (Ray's doing); Ctrl-C and SIGTERM stop the
instance.

Ray on the driver says nothing on the terminal: with :attr:`Executor.log_dir` set (the
study's DIR), Ray's own lines go to ``DIR/ray.log`` (the ``ray`` logger, and the cluster's
error reports Ray's threads print on the driver whatever ``log_to_driver`` says: "Task ...
failed ... will be retried"), and one line names the file; the workers' output stays in
Ray's session logs (``log_to_driver=False``).  Public Ray API only.

A new executor is a class with ``name``, ``prepare``, ``map`` and ``running``, and one line:
``EXECUTORS["mine"] = MyExecutor``.

No numba at module level here: a local worker imports this module (for its initializer)
before it may import numba.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TextIO

__all__ = ["EXECUTORS", "Executor", "ExecutorError", "InlineExecutor", "JobFailed",
           "LocalExecutor", "RayExecutor", "WORKER_ENV", "default_workers", "get_executor",
           "start_local_ray"]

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


# ----------------------------------------------------------------------------------- inline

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


# -------------------------------------------------------------------------------------- ray

#: Ray reads this once, at import: "0" makes a local instance whose node address is 127.0.0.1
#: bind its servers to 127.0.0.1 instead of every interface
RAY_LOCAL_ONLY_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
#: Ray's own lines on the driver, in the study directory (:attr:`Executor.log_dir`)
RAY_LOG = "ray.log"


def _import_ray():
    if "ray" not in sys.modules:
        os.environ.setdefault(RAY_LOCAL_ONLY_ENV, "0")
    try:
        import ray
    except ImportError:
        raise ExecutorError(
            '--executor ray needs Ray: pip install "anticipate-khepera[ray]"') from None
    return ray


def start_local_ray(workers: int) -> None:
    """Start a local Ray instance of ``workers`` CPUs in this process, listening on 127.0.0.1
    only, no dashboard (what ``--executor ray`` without ``--address`` does; the tests share
    one).  Refused when Ray was imported before :data:`RAY_LOCAL_ONLY_ENV` was set to 0 (its
    servers would listen on every interface)."""
    ray = _import_ray()
    if os.environ.get(RAY_LOCAL_ONLY_ENV) != "0":
        raise ExecutorError(f"a local Ray instance would listen on every interface: Ray was "
                            f"imported before {RAY_LOCAL_ONLY_ENV}=0 was set; set it before "
                            "Ray is imported, or join a cluster (--address)")
    # "local": a new instance, not one found on this machine (ray start) or in RAY_ADDRESS
    env_address = os.environ.pop("RAY_ADDRESS", None)
    try:
        ray.init(address="local", num_cpus=workers, include_dashboard=False,
                 log_to_driver=False, logging_level=logging.WARNING)
    finally:
        if env_address is not None:
            os.environ["RAY_ADDRESS"] = env_address
    address = ray.util.get_node_ip_address()
    if address != "127.0.0.1":
        ray.shutdown()
        raise ExecutorError(f"the local Ray instance listens on {address}, not 127.0.0.1 only; "
                            "use --executor local, or a cluster on a private network "
                            "(--address)")


class _ByThread:
    """A text stream that sends what other threads write to ``log`` and the rest on to
    ``stream``: Ray's driver threads print the cluster's errors ("(raylet) Task ... failed
    ... will be retried") on sys.stdout whatever ``log_to_driver`` says."""

    def __init__(self, stream: TextIO, log: TextIO, owner: threading.Thread) -> None:
        self.stream, self.log, self.owner = stream, log, owner

    def write(self, text: str) -> int:
        to = self.stream if threading.current_thread() is self.owner else self.log
        return to.write(text)

    def writelines(self, lines: Iterable[str]) -> None:
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        self.stream.flush()
        self.log.flush()

    def __getattr__(self, name: str) -> Any:  # isatty, fileno, encoding: the stream's
        return getattr(self.stream, name)


class _RayLines:
    """Ray's own lines on the driver, to ``path`` while open: the ``ray`` logger's handlers
    (Ray's documented way to configure its driver logging) and what Ray's threads print.
    The command's own lines (its thread's) stay on stdout and stderr."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.log = open(path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115 - until close
        self.owner = threading.current_thread()
        self.handlers = [(h, h.setStream(self.log)) for h in logging.getLogger("ray").handlers
                         if isinstance(h, logging.StreamHandler)
                         and not isinstance(h, logging.FileHandler)]
        self.streams = (sys.stdout, sys.stderr)
        sys.stdout = _ByThread(sys.stdout, self.log, self.owner)  # type: ignore[assignment]
        sys.stderr = _ByThread(sys.stderr, self.log, self.owner)  # type: ignore[assignment]

    def close(self) -> None:
        for h, stream in self.handlers:
            h.setStream(stream)
        if isinstance(sys.stdout, _ByThread) and sys.stdout.log is self.log:
            sys.stdout = self.streams[0]
        if isinstance(sys.stderr, _ByThread) and sys.stderr.log is self.log:
            sys.stderr = self.streams[1]
        self.log.close()


class RayExecutor(Executor):
    """Ray tasks on a local instance or a cluster (see the module docstring).

    Only Ray's public API: ``ray.init``, ``ray.remote``, ``ray.wait``, ``ray.get``,
    ``ray.cancel``, ``ray.cluster_resources``, ``ray.shutdown``.  The instance this executor
    starts or joins stays until :meth:`close` (a calibration maps once a trial); one found
    already running in this process is used and left running."""

    name = "ray"
    #: retries of a task whose worker or node died
    max_retries = 3

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        super().__init__(workers, address)
        self._in_flight = 0
        self._cpus = 0
        self._ours = False  # whether this executor started or joined the instance
        self._lines: _RayLines | None = None

    @property
    def running(self) -> int:
        return min(self._in_flight, self._cpus or self._in_flight)

    @property
    def slots(self) -> int:
        """``workers`` when given, else the CPUs of the instance (joined or started here)."""
        if self.workers:
            return self.workers
        ray = _import_ray()
        self._connect(ray)
        return max(1, int(ray.cluster_resources().get("CPU", 0)))

    def _connect(self, ray: Any) -> None:
        """Join ``address``, or start a local instance, unless Ray is running here already;
        send Ray's own lines to ``log_dir/ray.log`` and say so in one line."""
        if self.log_dir is not None and self._lines is None:
            self._lines = _RayLines(Path(self.log_dir).resolve() / RAY_LOG)
            print(f"ray: Ray's own log lines -> {self._lines.path}", file=sys.stderr,
                  flush=True)
        if ray.is_initialized():
            return
        level = logging.INFO if self._lines is not None else logging.WARNING
        if self.address:
            try:
                ray.init(address=self.address, log_to_driver=False, logging_level=level)
            except Exception as e:  # noqa: BLE001 - no cluster there, ray[client] missing
                why = (str(e).strip().splitlines() or [type(e).__name__])[0]
                raise ExecutorError(f"cannot join the Ray cluster at --address "
                                    f"{self.address} ({why}); start it with `ray start "
                                    "--head`, or leave --address out for a local "
                                    "instance") from None
        else:
            start_local_ray(self.workers or default_workers())
        self._ours = True

    def map(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[Any]:
        ray = _import_ray()
        self._connect(ray)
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

    def close(self) -> None:
        """Stop the local instance this executor started, or leave the cluster it joined;
        Ray's lines go back to the driver's streams."""
        try:
            if self._ours:
                import ray

                ray.shutdown()
                self._ours = False
        finally:
            if self._lines is not None:
                self._lines.close()
                self._lines = None


#: executor name -> class (``--executor``)
EXECUTORS: dict[str, type[Executor]] = {"local": LocalExecutor, "inline": InlineExecutor,
                                         "ray": RayExecutor}


def get_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor ``name`` (:data:`EXECUTORS`)."""
    if name not in EXECUTORS:
        import difflib

        close = difflib.get_close_matches(name, list(EXECUTORS), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ExecutorError(f"unknown executor {name!r}; {hint}allowed: {', '.join(EXECUTORS)}")
    return EXECUTORS[name](workers, address)
