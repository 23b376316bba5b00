"""The local executor keeps its worker processes from one map() to the next (a calibration's
trials are one map each) until close(), and starts new ones after it."""

from __future__ import annotations

import os

from anticipate.studies.executors import LocalExecutor


def _pid(_job: int) -> int:
    return os.getpid()


def test_workers_are_kept_between_maps_until_close():
    ex = LocalExecutor(workers=2)
    try:
        first = set(ex.map(_pid, range(6)))
        again = set(ex.map(_pid, range(6)))
        assert os.getpid() not in first
        assert len(first | again) <= 2, (first, again)  # one pool of 2 workers for both
        ex.close()
        after = set(ex.map(_pid, range(6)))
        assert not after & (first | again)  # close() let them go: new workers
    finally:
        ex.close()
