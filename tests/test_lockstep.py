"""Several evolutions on several threads (protocol.lockstep): who runs which generation.

The scheduler is tested on stand-in runs whose "generation" is a counter and whose step
records which thread ran it with which company; evolve_batch on real runs is tested for
bytes in tests/test_batch.py.
"""

from __future__ import annotations

import threading
import time

import pytest

from anticipate import kernel
from anticipate.protocol.lockstep import run_generations


class _Run:
    def __init__(self, name: str, generations: int) -> None:
        self.name, self.generations, self.generation = name, generations, 0
        self.in_call = False

    @property
    def done(self) -> bool:
        return self.generation >= self.generations


class _Recorder:
    """A step function: each run of a call moves one generation on, after a short sleep; it
    records every call.  The first call of each thread waits for the other thread's (so both
    threads take part however the machine is loaded).  ``fail_on_call`` k: the helper's k-th
    call raises a full disk; ``interrupt_on_call`` k: the main thread's k-th call raises
    KeyboardInterrupt (what a Ctrl-C does there)."""

    def __init__(self, seconds: float = 0.002, fail_on_call: int = 0,
                 interrupt_on_call: int = 0, meet: bool = True) -> None:
        self.calls: list[tuple[str, list[str], list[int], int]] = []
        self.lock = threading.Lock()
        self.seconds, self.fail_on_call, self.interrupt_on_call = (
            seconds, fail_on_call, interrupt_on_call)
        self.barrier = threading.Barrier(2, timeout=30) if meet else None
        self.count: dict[str, int] = {}

    def __call__(self, runs: list[_Run], threads: int) -> None:
        me = threading.current_thread()
        with self.lock:
            assert not any(r.in_call for r in runs), "a run in two calls at once"
            for r in runs:
                r.in_call = True
            self.calls.append((me.name, [r.name for r in runs], [r.generation for r in runs],
                               threads))
            k = self.count[me.name] = self.count.get(me.name, 0) + 1
        try:
            if k == 1 and self.barrier is not None:
                self.barrier.wait()
            main = me is threading.main_thread()
            if not main and k == self.fail_on_call:
                raise OSError(28, "No space left on device")
            if main and k == self.interrupt_on_call:
                raise KeyboardInterrupt
            time.sleep(self.seconds)
            kernel.count_robot_steps(10 * len(runs))
            for r in runs:
                r.generation += 1
        finally:
            with self.lock:
                for r in runs:
                    r.in_call = False


def test_every_run_steps_each_generation_once_on_one_thread_at_a_time():
    runs = [_Run(f"r{i}", 12 if i < 3 else 4) for i in range(7)]
    step = _Recorder()
    n0 = kernel.robot_steps_total()
    run_generations(runs, step, threads=2)
    assert all(r.generation == r.generations for r in runs)
    seen: dict[str, list[int]] = {}
    for _, names, gens, kernel_threads in step.calls:
        assert kernel_threads == 1  # each call on one kernel thread of its own
        for n, g in zip(names, gens, strict=True):
            seen.setdefault(n, []).append(g)
    assert seen == {r.name: list(range(r.generations)) for r in runs}
    threads = {t for t, *_ in step.calls}
    assert len(threads) == 2 and threading.main_thread().name in threads
    # a share is ceil(live runs / 2): 4 of 7 at first; the three long runs, once alone, are
    # spread over both threads again (shares of 2 and 1)
    assert max(len(names) for _, names, *_ in step.calls) == 4
    late = [names for _, names, gens, _ in step.calls if min(gens) >= 6]
    assert late and max(len(n) for n in late) == 2
    # the helper's robot-steps reach the caller's meter
    assert kernel.robot_steps_total() - n0 == 10 * sum(r.generations for r in runs)


def test_one_thread_runs_every_live_run_in_each_call():
    runs = [_Run(f"r{i}", 3 + i) for i in range(3)]
    step = _Recorder(seconds=0.0, meet=False)
    run_generations(runs, step, threads=1)
    assert [names for _, names, *_ in step.calls] == [["r0", "r1", "r2"]] * 3 + [["r1", "r2"],
                                                                                 ["r2"]]
    assert {t for t, *_ in step.calls} == {threading.main_thread().name}
    assert {k for *_, k in step.calls} == {0}  # the caller's own kernel threads


def test_an_error_on_a_helper_thread_stops_every_thread_and_is_raised():
    runs = [_Run(f"r{i}", 50) for i in range(4)]
    step = _Recorder(fail_on_call=3)
    with pytest.raises(OSError, match="No space left"):
        run_generations(runs, step, threads=2)
    assert not any(r.in_call for r in runs)  # every call had ended when it was raised
    assert max(r.generation for r in runs) < 50


def test_ctrl_c_on_the_main_thread_waits_for_the_helpers_then_goes_on():
    runs = [_Run(f"r{i}", 50) for i in range(4)]
    step = _Recorder(interrupt_on_call=3)
    with pytest.raises(KeyboardInterrupt):
        run_generations(runs, step, threads=2)
    assert not any(r.in_call for r in runs)
    assert all(r.generation < 50 for r in runs)
    assert not [t for t in threading.enumerate() if t.name.startswith("anticipate-evolve")]
