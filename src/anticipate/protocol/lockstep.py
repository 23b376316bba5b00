"""Several evolutions on several cores: which runs share each kernel call, and on which thread.

:func:`~anticipate.protocol.experiments.evolve_batch` evolves runs together.  On one kernel
thread (a study's worker) every live run's generation goes into one kernel call, as before.
On T threads it used to do the same with a call on T threads, and that costs twice: each
generation waits for the call's slowest unit, and the ES between generations (selection,
variation, the files) leaves every core idle.  Measured here, reproduce's evolve phases ran at
0.56-0.77 of their architecture's bench that way, while a study's workers, each a lockstep
batch on one thread, reach 0.96.

So :func:`run_generations` runs T Python threads, each taking a share of the runs (those
furthest behind first) for one generation in a one-thread kernel call, and giving them back:
while one thread does its ES, the others' kernels keep the cores busy, and no thread waits
for another's lives.  A thread's share is ``ceil(live runs / T)``, recomputed at every take,
so when some runs finish the others are spread over all threads again; a run is never in two
calls at once.  A run's results depend on its own genomes and keys only, so its files are the
same bits whichever thread, call or company it had (``timing.csv`` aside).

An exception on any thread (a full disk, a bug) stops the others after their current
generation and is raised here; so is Ctrl-C or SIGTERM, which only the main thread receives.
The caller then saves every run's checkpoint (``experiments._saved_on_exit``): no run is
being told then.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from typing import Any

from anticipate import kernel


def run_generations(batch: Sequence[Any], step: Callable[[list[Any], int], None],
                    threads: int) -> None:
    """Run ``step(runs, kernel_threads)`` (one generation of each of ``runs``, in one kernel
    call on ``kernel_threads`` threads) until every run of ``batch`` is done (``run.done``;
    ``run.generation`` orders them).  ``threads`` <= 1: every live run in each call, on the
    caller's kernel threads (``kernel_threads`` 0), on this thread only."""
    live = [r for r in batch if not r.done]
    threads = min(threads, len(live))
    if threads <= 1:
        while live:
            step(live, 0)
            live = [r for r in batch if not r.done]
        return
    sched = _Schedule(batch, threads, step)
    helpers = [threading.Thread(target=sched.work, name=f"anticipate-evolve-{i}", daemon=True)
               for i in range(1, threads)]
    for t in helpers:
        t.start()
    try:
        sched.loop()
    except BaseException as e:
        sched.fail(e)
        raise
    finally:
        sched.stop_and_join(helpers)
    if sched.error is not None:
        raise sched.error
    kernel.count_robot_steps(sched.helper_steps)


class _Schedule:
    """The runs' shares, handed out under one lock (see the module docstring)."""

    def __init__(self, batch: Sequence[Any], threads: int,
                 step: Callable[[list[Any], int], None]) -> None:
        self.batch, self.threads, self.step = list(batch), threads, step
        self.busy: set[int] = set()  # indices of runs in a call now
        self.cond = threading.Condition()
        self.stopped = False
        self.error: BaseException | None = None
        self.helper_steps = 0  # robot-steps the helper threads simulated (their own meters)

    def take(self) -> list[int] | None:
        """The next share of runs for a thread (waits while every live run is busy); None
        when all are done or the schedule stopped."""
        with self.cond:
            while True:
                if self.stopped:
                    return None
                live = [i for i, r in enumerate(self.batch) if not r.done]
                if not live:
                    return None
                free = sorted((i for i in live if i not in self.busy),
                              key=lambda i: (self.batch[i].generation, i))
                if free:
                    share = free[:math.ceil(len(live) / self.threads)]
                    self.busy.update(share)
                    return share
                self.cond.wait()

    def give_back(self, share: list[int]) -> None:
        with self.cond:
            self.busy.difference_update(share)
            self.cond.notify_all()

    def loop(self) -> None:
        """Take shares and run their generation until none is left."""
        while (share := self.take()) is not None:
            try:
                self.step([self.batch[i] for i in share], 1)
            finally:
                self.give_back(share)

    def work(self) -> None:
        """A helper thread's loop: as :meth:`loop`; an exception stops every thread."""
        n0 = kernel.robot_steps_total()
        try:
            self.loop()
        except BaseException as e:  # noqa: BLE001 - handed to the main thread
            self.fail(e)
        finally:
            with self.cond:
                self.helper_steps += kernel.robot_steps_total() - n0

    def fail(self, e: BaseException) -> None:
        with self.cond:
            if self.error is None and not isinstance(e, KeyboardInterrupt):
                self.error = e
            self.stopped = True
            self.cond.notify_all()

    def stop_and_join(self, helpers: list[threading.Thread]) -> None:
        """Stop handing out shares and wait for the helpers' current generations (a second
        Ctrl-C meanwhile waits too: a run being told must finish before it is saved)."""
        with self.cond:
            self.stopped = True
            self.cond.notify_all()
        for t in helpers:
            while t.is_alive():
                try:
                    t.join()
                except KeyboardInterrupt:
                    continue
