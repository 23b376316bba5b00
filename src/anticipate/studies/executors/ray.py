"""The ``ray`` executor: Ray tasks on a local instance or a cluster, and Ray's own lines on
the driver sent to ``DIR/ray.log`` (see :mod:`anticipate.studies.executors`).  Ray is
imported when an executor first needs it, never at module level."""

from __future__ import annotations

import logging
import os
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TextIO

from anticipate.studies.executors.base import (
    FORWARDED_ENV,
    WORKER_ENV,
    Executor,
    ExecutorError,
    JobFailed,
    default_workers,
)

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
    ... will be retried") on sys.stdout whatever ``log_to_driver`` says.  With ``everything``
    set, the owner's lines go to ``log`` too (while Ray shuts down on the owner's thread)."""

    def __init__(self, stream: TextIO, log: TextIO, owner: threading.Thread) -> None:
        self.stream, self.log, self.owner = stream, log, owner
        self.everything = False

    def write(self, text: str) -> int:
        ours = threading.current_thread() is self.owner and not self.everything
        return (self.stream if ours else self.log).write(text)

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

    def take_all(self) -> None:
        """Everything printed from now on is Ray's, on every thread: for ``ray.shutdown()``,
        which prints on the calling thread the error reports it held back (a lost node's
        "Raylet is terminated" with the last lines of its log, and its repeats)."""
        for stream in (sys.stdout, sys.stderr):
            if isinstance(stream, _ByThread) and stream.log is self.log:
                stream.everything = True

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
        send Ray's own lines to ``log_dir/ray.log`` and say so in one line (unless
        :attr:`quiet`)."""
        if self.log_dir is not None and self._lines is None:
            self._lines = _RayLines(Path(self.log_dir).resolve() / RAY_LOG)
            if not self.quiet:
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
        Ray's lines go back to the driver's streams (after the shutdown: what Ray prints
        while it shuts down goes to the log too)."""
        try:
            if self._ours:
                import ray

                if self._lines is not None:
                    self._lines.take_all()
                ray.shutdown()
                self._ours = False
        finally:
            if self._lines is not None:
                self._lines.close()
                self._lines = None
