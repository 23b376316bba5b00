"""Ray quiet means quiet: on the driver, whatever Ray prints goes to ``DIR/ray.log``, and the
terminal gets the study's own lines only: one line naming ray.log, and not even that with
``--quiet``.  Also what Ray prints on the driver's own thread while it shuts down: the error
reports it held back to count their repeats, such as a lost node's ``(raylet) Raylet is
terminated ...`` with the last 20 lines of that node's log.

No Ray instance is started here (``ray.is_initialized`` and ``ray.shutdown`` stand in);
tests/test_executors.py loses a real node mid-study."""

from __future__ import annotations

import sys
import threading

import pytest

from anticipate.studies import executors
from anticipate.studies.executors import ray as ray_executor

ray = pytest.importorskip("ray")

#: what ray.shutdown() printed on the driver's thread after a node was lost
DUMP = ["(raylet) Raylet is terminated. Termination is unexpected. Possible reasons include: "
        "(1) SIGKILL by the user or system OOM killer, ...",
        *(f"    [raylet.out line {i}]" for i in range(20)),
        "(raylet) [repeated 2x across cluster]"]


def _joined(monkeypatch, tmp_path, quiet: bool) -> executors.RayExecutor:
    """A Ray executor that has joined 'a cluster' (Ray stands in as already initialised) with
    DIR = tmp_path, as ``anticipate study --executor ray --address ...`` makes it."""
    monkeypatch.setattr(ray, "is_initialized", lambda: True)
    ex = executors.get_executor("ray", workers=1)
    ex.log_dir, ex.quiet = tmp_path, quiet
    ex._connect(ray)
    ex._ours = True  # as if it had joined the cluster itself: close() shuts Ray down
    return ex


@pytest.mark.parametrize("quiet", [False, True], ids=["progress", "quiet"])
def test_what_ray_prints_while_it_shuts_down_goes_to_ray_log(monkeypatch, tmp_path, capfd,
                                                             quiet):
    """ray.shutdown() prints its held-back reports on the calling thread (the driver's):
    they go to DIR/ray.log with what Ray's threads printed; the terminal gets one line naming
    ray.log, or nothing at all under --quiet.  The driver's own lines reach the terminal
    before and after."""
    ex = _joined(monkeypatch, tmp_path, quiet)

    def shutdown() -> None:
        print("\n".join(DUMP))
        print(DUMP[0], file=sys.stderr)

    monkeypatch.setattr(ray, "shutdown", shutdown)
    t = threading.Thread(target=print, args=("(raylet) Task failed, will be retried",))
    t.start()
    t.join()
    print("study: ours")
    ex.close()
    print("results -> ours")
    out, err = capfd.readouterr()
    assert out.splitlines() == ["study: ours", "results -> ours"]
    log = tmp_path / executors.RAY_LOG
    assert err.splitlines() == ([] if quiet else [f"ray: Ray's own log lines -> {log}"])
    text = log.read_text()
    assert "Task failed, will be retried" in text
    assert all(line in text for line in DUMP)
    assert not isinstance(sys.stdout, ray_executor._ByThread)  # the streams are back
    assert not isinstance(sys.stderr, ray_executor._ByThread)

