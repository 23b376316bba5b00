"""Executors: `anticipate study smoke` (the packaged study) gives byte-identical results.csv
on the local executor and on Ray; a worker killed in the middle of a job (Ray: the task is
retried; local: a new pool takes the unfinished jobs) changes nothing; SIGKILL of the study
process at a named moment, then the same command again, gives the uninterrupted study's
files; Ctrl-C exits 130 with the command that resumes.  Workers run one kernel thread; the
kernels are compiled once per machine; the local Ray instance listens on 127.0.0.1 only.

One local Ray instance (2 CPUs) is shared by the tests of this module; the studies that use
it run in this process and find it there."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from anticipate import faults
from anticipate.cli import main
from anticipate.studies import executors
from support import WALL_CLOCK, byte_tree

ray = pytest.importorskip("ray")

SMOKE = "smoke"  # the packaged study (src/anticipate/studies/files/smoke.toml)
#: what a comparison of two study directories leaves out: wall-clock seconds and the executor's
#: name (timing.csv, timing.json) and Ray's own log (executors.RAY_LOG)
LEAVE_OUT = (*WALL_CLOCK, executors.RAY_LOG)

# the moments of the stops, named: the driver has taken in its K-th finished job of the 12
# (they come in batches of 3: a cell's and architecture's runs go together)
KILL_AT = ["result:1:kill", "result:7:kill"]
INT_AT = "result:4:int"


@pytest.fixture(scope="module")
def ray_instance():
    """The module's local Ray instance (what `--executor ray` without --address starts)."""
    executors.start_local_ray(2)
    yield
    ray.shutdown()


def _study(argv: list[str]) -> int:
    return main(["study", *argv, "--quiet"])


def test_local_and_ray_give_byte_identical_results(smoke_local, ray_instance, tmp_path):
    """The smoke study on 2 local worker processes and on Ray: the same results.csv, and every
    job's files the same bytes (timing aside)."""
    out = tmp_path / "ray"
    assert _study([SMOKE, "--out", str(out), "--executor", "ray", "--workers", "2"]) == 0
    assert (out / "results.csv").read_bytes() == (smoke_local / "results.csv").read_bytes()
    assert byte_tree(out, LEAVE_OUT) == byte_tree(smoke_local, LEAVE_OUT)
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 2 * 2 * 3


def test_one_worker_gives_the_same_results(smoke_local, tmp_path):
    """Worker count and completion order do not matter: 1 worker, the same bytes."""
    out = tmp_path / "one"
    assert _study([SMOKE, "--out", str(out), "--workers", "1"]) == 0
    assert (out / "results.csv").read_bytes() == (smoke_local / "results.csv").read_bytes()


def test_a_ray_worker_killed_mid_job_is_retried(smoke_local, ray_instance, tmp_path,
                                                monkeypatch):
    """The first job to start evolves one generation and kills its worker process (a test
    hook, faults.ENV): Ray retries the task, which resumes from the checkpoint; the
    study's files equal the uninterrupted one's."""
    marker = tmp_path / "killed"
    monkeypatch.setenv(faults.ENV, "checkpoint:1:kill")
    monkeypatch.setenv(faults.ONCE_ENV, str(marker))
    out = tmp_path / "ray"
    assert _study([SMOKE, "--out", str(out), "--executor", "ray", "--workers", "2",
                   "--checkpoint-seconds", "0"]) == 0
    assert marker.exists(), "no worker was killed"
    assert byte_tree(out, LEAVE_OUT) == byte_tree(smoke_local, LEAVE_OUT)


def test_a_local_worker_killed_mid_job_gets_a_new_pool(smoke_local, tmp_path, monkeypatch):
    """The same kill on the local executor: the pool breaks, a new one takes the unfinished
    jobs (each resumes from its checkpoint); the same files."""
    marker = tmp_path / "killed"
    monkeypatch.setenv(faults.ENV, "checkpoint:1:kill")
    monkeypatch.setenv(faults.ONCE_ENV, str(marker))
    out = tmp_path / "local"
    assert _study([SMOKE, "--out", str(out), "--workers", "2", "--checkpoint-seconds", "0"]) == 0
    assert marker.exists(), "no worker was killed"
    assert byte_tree(out, LEAVE_OUT) == byte_tree(smoke_local, LEAVE_OUT)


@pytest.mark.parametrize("name", ["local", "ray"])
def test_workers_run_one_kernel_thread(name, ray_instance):
    """Every worker has NUMBA_NUM_THREADS=1 (set before numba is imported there)."""
    ex = executors.get_executor(name, workers=2)
    assert list(ex.map(os.getenv, ["NUMBA_NUM_THREADS"] * 3)) == ["1"] * 3


def test_the_local_ray_instance_listens_on_localhost_only(ray_instance):
    """A Ray cluster has no authentication of its own: the local instance is bound to
    127.0.0.1 (its node address, which its servers listen on)."""
    assert ray.util.get_node_ip_address() == "127.0.0.1"
    assert {n["NodeManagerAddress"] for n in ray.nodes() if n["Alive"]} == {"127.0.0.1"}


def _running_jobs(out: Path) -> list[Path]:
    """The jobs of a study under way: a checkpoint (a generation done), no result.json."""
    return [c.parent for c in out.glob("jobs/*/*/seed*/checkpoint.npz")
            if not (c.parent / "result.json").exists()]


def test_a_ray_node_lost_mid_study_changes_nothing(tmp_path):
    """A cluster (ray.cluster_utils.Cluster) of a head with no CPU and two worker nodes of
    one CPU each; the study driver joins it (--address) in its own process.  While both
    nodes run a job of the study (two jobs have a checkpoint and no result: one job a CPU),
    one node is removed.  Ray retries the lost task on the other node, where the job resumes
    from its checkpoint: the study finishes with the local executor's results.csv, Ray's
    report of the retry is in DIR/ray.log, and under --quiet the driver prints no line the
    study did not write: nothing on stderr (not the line naming ray.log, not the lost node's
    report), on stdout the files written (tests/test_ray_lines.py: the same without
    --quiet, and what Ray prints while it shuts down)."""
    from ray.cluster_utils import Cluster

    # 4 jobs of 150 generations: long enough that two are under way at once on a quiet
    # machine too, where 40-generation jobs could finish before the second node started one
    argv = [SMOKE, "--runs", "1", "--set", "evolution.generations=150"]
    ref = tmp_path / "local"
    assert _study([*argv, "--out", str(ref), "--workers", "2"]) == 0
    small = {"object_store_memory": 80 * 2**20}
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0, **small,
                                                            "include_dashboard": False})
    try:
        lost = cluster.add_node(num_cpus=1, **small)
        cluster.add_node(num_cpus=1, **small)
        cluster.wait_for_nodes()
        out = tmp_path / "ray"
        proc = subprocess.Popen(
            [sys.executable, "-m", "anticipate.cli", "study", *argv, "--out", str(out),
             "--executor", "ray", "--address", cluster.address, "--workers", "2",
             "--batch", "1",  # one job a task: two jobs under way are on two nodes
             "--checkpoint-seconds", "0",  # a checkpoint a generation: jobs seen under way
             "--quiet"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 300
        while len(_running_jobs(out)) < 2:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "two jobs never ran at once"
            time.sleep(0.02)
        cluster.remove_node(lost)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        cluster.shutdown()
    assert proc.returncode == 0, stderr
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()
    assert byte_tree(out / "jobs", LEAVE_OUT) == byte_tree(ref / "jobs", LEAVE_OUT)
    log = (out / executors.RAY_LOG).read_text()
    assert "retried" in log, log  # the lost task, retried
    assert stderr == "", stderr
    assert all(line.startswith(("results -> ", str(out))) for line in stdout.splitlines()), \
        stdout


def test_the_executor_module_loads_no_numba():
    """A local worker imports the executors module for its initializer, which must run before
    numba is imported (NUMBA_NUM_THREADS is read at import)."""
    code = ("import sys, anticipate.studies.executors, anticipate.studies.jobs\n"
            "print('numba' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_kernels_compile_once_per_machine(tmp_path):
    """Three processes that each need the same missing kernel: one compiles it (holding the
    lock in the cache directory), the others wait and find it compiled."""
    log, done, lock = tmp_path / "log", tmp_path / "compiled", tmp_path / "compile.lock"
    code = textwrap.dedent(f"""
        import pathlib, time
        from anticipate.kernel.compile_lock import compile_once
        done, log = pathlib.Path({str(done)!r}), pathlib.Path({str(log)!r})
        def compile_(todo):
            with open(log, "a") as f:
                f.write("compile\\n")
            time.sleep(0.5)
            done.touch()
        compile_once(lambda: [] if done.exists() else ["variant"], compile_,
                     pathlib.Path({str(lock)!r}))
        """)
    procs = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(3)]
    assert [p.wait(timeout=60) for p in procs] == [0, 0, 0]
    assert log.read_text() == "compile\n"


def test_the_compile_lock_lives_in_the_numba_cache(monkeypatch, tmp_path):
    from anticipate.kernel.compile_lock import lock_path

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert lock_path() == tmp_path / "cache" / "anticipate-compile.lock"


# ------------------------------------------------------------------------------ interrupts

GENS = ["--set", "evolution.generations=40"]  # the smoke study, long enough to stop inside


def _start(argv: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "anticipate.cli", "study", *argv, "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **env},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _workers_of(pid: int) -> list[int]:
    """The pids of the pool's worker processes (children running multiprocessing's spawn)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmd = (stat.parent / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid and b"spawn_main" in cmd:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _stop(argv: list[str], fault: str) -> tuple[int, str, list[int]]:
    """Start the study with ``ANTICIPATE_FAULT=fault`` (a moment of the driver: ``result:K``,
    when it has taken in its K-th finished job), note its two workers once they run, and
    wait for it to end: (exit code, stderr, the workers' pids)."""
    proc = _start(argv, {faults.ENV: fault})
    deadline = time.time() + 120  # a bound on a hang, not a moment
    workers: list[int] = []
    while len(workers) < 2 and proc.poll() is None:
        assert time.time() < deadline
        workers = _workers_of(proc.pid)
        time.sleep(0.01)
    _, err = proc.communicate(timeout=300)
    return proc.returncode, err, workers


@pytest.fixture(scope="module")
def long_smoke(tmp_path_factory) -> Path:
    """The longer smoke study, uninterrupted: the reference."""
    out = tmp_path_factory.mktemp("long") / "ref"
    assert _study([SMOKE, "--out", str(out), "--workers", "2", *GENS]) == 0
    return out


@pytest.mark.parametrize("moment", KILL_AT, ids=["early", "late"])
def test_sigkill_of_the_study_then_rerun_is_byte_identical(long_smoke, tmp_path, moment):
    """SIGKILL of `anticipate study` at a named moment (its workers die with it), then the
    same command again: results.csv, and every job's files, equal the uninterrupted study's."""
    ref = long_smoke
    out = tmp_path / "out"
    argv = [SMOKE, "--out", str(out), "--workers", "2", *GENS]
    rc, _, workers = _stop(argv, moment)
    assert rc == -signal.SIGKILL
    assert not (out / "results.csv").exists(), "the study finished before the kill"
    deadline = time.time() + 10
    while any(_alive(w) for w in workers) and time.time() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "worker processes outlived the study"
    assert _study(argv) == 0
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()
    assert byte_tree(out, LEAVE_OUT) == byte_tree(ref, LEAVE_OUT)
    assert not list(out.rglob(".*.tmp"))


def test_ctrl_c_keeps_the_finished_jobs_and_says_how_to_resume(long_smoke, tmp_path):
    """Ctrl-C: exit 130, stderr says how many jobs are finished and the command that resumes;
    that command finishes the study, byte-identical."""
    ref = long_smoke
    out = tmp_path / "out"
    argv = [SMOKE, "--out", str(out), "--workers", "2", *GENS]
    rc, err, _ = _stop(argv, INT_AT)
    assert rc == 130, err
    assert "Traceback" not in err
    assert "4 of 12 jobs finished" in err and "resume with: anticipate study" in err
    assert not (out / "results.csv").exists()
    assert _study(argv) == 0
    assert byte_tree(out, LEAVE_OUT) == byte_tree(ref, LEAVE_OUT)
