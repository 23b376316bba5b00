"""Where a study's jobs run: the Executor seam and its registry.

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
study's DIR), Ray's own lines go to ``DIR/ray.log`` (the ``ray`` logger, the cluster's error
reports Ray's threads print on the driver whatever ``log_to_driver`` says: "Task ... failed
... will be retried", and what Ray prints while it shuts down: a lost node's "Raylet is
terminated" report), and one line names the file, unless :attr:`Executor.quiet`; the
workers' output stays in Ray's session logs (``log_to_driver=False``).  Public Ray API only.

One executor a module: :mod:`~anticipate.studies.executors.base` (the seam, its errors),
:mod:`~anticipate.studies.executors.local`, :mod:`~anticipate.studies.executors.inline`,
:mod:`~anticipate.studies.executors.ray`; this package holds the registry.

A new executor is a class with ``name``, ``prepare``, ``map`` and ``running``, and one line:
``EXECUTORS["mine"] = MyExecutor`` (or ``register_executor("mine", MyExecutor)``).  A name
is bound once: giving a registered name another class is refused (it would change what
``--executor NAME`` means without a word), unless ``register_executor(..., replace=True)``
says so.

No numba at module level here: a local worker imports this package (for its initializer)
before it may import numba.
"""

from __future__ import annotations

from typing import Any

from anticipate.console import did_you_mean
from anticipate.studies.executors.base import (
    FORWARDED_ENV,
    WORKER_ENV,
    Executor,
    ExecutorError,
    JobFailed,
    default_workers,
)
from anticipate.studies.executors.inline import InlineExecutor
from anticipate.studies.executors.local import LocalExecutor
from anticipate.studies.executors.ray import (
    RAY_LOCAL_ONLY_ENV,
    RAY_LOG,
    RayExecutor,
    start_local_ray,
)

__all__ = ["EXECUTORS", "Executor", "ExecutorError", "FORWARDED_ENV", "InlineExecutor",
           "JobFailed", "LocalExecutor", "RAY_LOCAL_ONLY_ENV", "RAY_LOG", "RayExecutor",
           "WORKER_ENV", "default_workers", "get_executor", "register_executor",
           "start_local_ray"]


class _Registry(dict):
    """name -> executor class, each name bound once: ``EXECUTORS[name] = cls`` adds a name,
    and refuses one bound to another class (:func:`register_executor` with ``replace=True``
    rebinds it, on purpose)."""

    def __setitem__(self, name: str, cls: Any) -> None:
        register_executor(name, cls)

    def update(self, *args: Any, **kwargs: Any) -> None:
        for name, cls in dict(*args, **kwargs).items():
            register_executor(name, cls)

    def setdefault(self, name: str, cls: Any = None) -> Any:
        if name not in self:
            register_executor(name, cls)
        return self[name]


#: executor name -> class (``--executor``); add one with ``EXECUTORS["mine"] = MyExecutor``
EXECUTORS: dict[str, type[Executor]] = _Registry()


def register_executor(name: str, cls: type[Executor], replace: bool = False) -> type[Executor]:
    """Make ``cls`` the executor ``name`` (``--executor name``); returns ``cls``.

    Registering the same class again does nothing.  A name bound to another class is refused
    with a ValueError naming both, unless ``replace`` (a replacement on purpose: a study's
    results do not depend on its executor, but what ``--executor NAME`` runs on does)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"executor name {name!r}: allowed: a Python identifier (letters, "
                         "digits, '_')")
    if not (isinstance(cls, type) and issubclass(cls, Executor)):
        raise TypeError(f"executor {name!r}: a subclass of Executor, got {cls!r}")
    old = EXECUTORS.get(name)
    if old is not None and old is not cls and not replace:
        raise ValueError(f"executor {name!r} is already registered ({old.__module__}."
                         f"{old.__qualname__}); register {cls.__name__} under another "
                         "name, or pass replace=True to register_executor to replace it")
    dict.__setitem__(EXECUTORS, name, cls)
    return cls


for _cls in (LocalExecutor, InlineExecutor, RayExecutor):
    register_executor(_cls.name, _cls)
del _cls


def get_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor ``name`` (:data:`EXECUTORS`)."""
    if name not in EXECUTORS:
        hint = did_you_mean(name, EXECUTORS)
        raise ExecutorError(f"unknown executor {name!r}; {hint + ' ' if hint else ''}allowed: "
                            f"{', '.join(EXECUTORS)}")
    return EXECUTORS[name](workers, address)
