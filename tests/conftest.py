"""Fixtures shared by the test files: evolved champions, one per architecture, evolved once
per session on a tiny budget, and the references several files compare against (the smoke
study on the local executor), computed once per session.  Helpers the files share are in
``tests/support``.

A shared run is read-only for tests: a test that changes a run directory or a champion file
copies it first (``shutil.copytree(champion.parent, tmp_path / "run")``).  The fixture checks
this: at the end of the session every shared run must hold the bytes it was evolved with.

Markers (``pyproject.toml``): ``slow`` (a test of more than a few seconds: whole studies,
evolutions, subprocesses, fault injection), ``compiles`` (a test that compiles kernel variants
``make test`` does not compile up front).  ``make test-fast`` runs the rest.  Whole modules
are marked in :data:`SLOW_MODULES` and :data:`COMPILING_MODULES`; a single test with
``@pytest.mark.slow``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from anticipate import config as config_mod
from anticipate.protocol import experiments
from support import byte_tree

# Ray reads this at import, and test modules import ray before the executor could set it: a
# local Ray instance (and a test cluster) then listens on 127.0.0.1 only
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")

#: the shared champions' budget: the quick preset with 200-step epochs (short long lives)
CHAMPION_OVERRIDES = ("run.seed=4", "world.epoch_steps=200")


#: test modules whose every test is ``slow``: they run whole studies, evolutions, long lives
#: or commands in subprocesses, most with faults injected
SLOW_MODULES = frozenset({
    "test_animate", "test_batch", "test_calibrate", "test_evolve", "test_executors",
    "test_faults", "test_full_disk", "test_fuzz", "test_inline_executor", "test_input_files",
    "test_interrupts", "test_lock", "test_monitor", "test_optimizers", "test_ray_lines",
    "test_report", "test_run_identity", "test_study", "test_study_files",
    "test_study_scenarios",
})
#: test modules whose every test compiles kernel variants of their own (float64, the sampled
#: table, other tasks and controllers, the Gymnasium envs' variants)
COMPILING_MODULES = frozenset({"test_simd", "test_variants", "test_vector_env"})
#: single tests (``module::test``, every parameter) of other modules, by marker: each took
#: 10 s or more of the fast lane (--durations)
MARKED_TESTS = {
    "slow": frozenset({
        "test_docs::test_extend_task_scores_epochs_by_the_new_task",
        "test_docs::test_extend_controller_evolves_a_registered_architecture",
        "test_docs::test_extend_executor_runs_a_study",
        "test_errors::test_subprocess_errors_have_no_traceback_unless_debug",
        "test_registries::test_a_fourth_architecture_evolves_from_the_command_line",
    }),
    "compiles": frozenset({
        "test_env::test_table_sensor_model_retraces_the_kernel",
    }),
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        module = item.path.stem
        test = f"{module}::{item.originalname}"
        if module in SLOW_MODULES or test in MARKED_TESTS["slow"]:
            item.add_marker(pytest.mark.slow)
        if module in COMPILING_MODULES or test in MARKED_TESTS["compiles"]:
            item.add_marker(pytest.mark.compiles)


def _snapshot(d: Path) -> dict[str, bytes]:
    return byte_tree(d, leave_out=())


@pytest.fixture(scope="session")
def champion_of(tmp_path_factory) -> Iterator[Callable[[str], Path]]:
    """``champion_of(arch)``: the ``champion.npz`` of a finished quick-preset evolve run of
    ``arch`` (:data:`CHAMPION_OVERRIDES`), evolved the first time a test asks for it; its
    run directory is ``.parent``.  Read-only (see the module docstring)."""
    made: dict[str, tuple[Path, dict[str, bytes]]] = {}

    def get(arch: str) -> Path:
        if arch not in made:
            d = tmp_path_factory.mktemp(f"champion-{arch}") / "run"
            cfg = config_mod.load_config(
                "quick", overrides=[f"controller.arch={arch}", *CHAMPION_OVERRIDES])
            experiments.evolve(cfg, d, progress=False)
            made[arch] = (d, _snapshot(d))
        return made[arch][0] / "champion.npz"

    yield get
    changed = [arch for arch, (d, before) in made.items() if _snapshot(d) != before]
    assert not changed, f"a test changed the shared run of {changed}: copy it first"


@pytest.fixture(scope="session")
def champion(champion_of) -> Path:
    """The shared AAA champion (``champion_of("aaa")``): read-only."""
    return champion_of("aaa")


#: the one line a test needing a real-robot table skips with when it is not here
def data_skip_reason(name: str) -> str:
    return f"{name} not found: set ANTICIPATE_DATA (it comes from evorobotpy2, xdiscrim/)"


@pytest.fixture(scope="session")
def data_file() -> Callable[[str], Path]:
    """``data_file(name)``: the path of the real-robot table ``name`` (``khepera-wall.sample``,
    ``khepera-scylinder.sample``) as :func:`anticipate.data.find` finds it; the test is
    skipped, with one line saying how to provide it, when it is not there (the tables are
    evorobotpy2's and never part of the repository)."""
    from anticipate import data

    def get(name: str) -> Path:
        path = data.find(name)
        if path is None:
            pytest.skip(data_skip_reason(name))
        return path

    return get


@pytest.fixture
def no_data(tmp_path, monkeypatch) -> Path:
    """No data folder at all: ``ANTICIPATE_DATA`` an empty folder (returned) and no
    fallback folder (``./data``, ``../shared/data``), as in a fresh clone."""
    from anticipate import data

    empty = tmp_path / "no-data"
    empty.mkdir()
    monkeypatch.setenv(data.ENV_VAR, str(empty))
    monkeypatch.setattr(data, "fallback_dirs", lambda: [])
    return empty


def _write_made_up_table(path: Path, seed: int) -> Path:
    """A valid .sample file of the real tables' shape (8 sensors, 180 angles, 20 distances,
    from 5 mm every 2 mm) holding made-up values: never the real table."""
    import numpy as np

    vals = np.random.default_rng(seed).uniform(0, 1, (20, 180, 8))
    lines = ["8 180 20 5 2 "]
    for t in range(20):
        lines.append(f"TURN {t}")
        lines += [" ".join(f"{v:.4f}" for v in vals[t, k]) for k in range(180)]
    lines.append("END")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def made_up_data(tmp_path, monkeypatch) -> Path:
    """A data folder (returned) holding made-up tables named ``khepera-wall.sample`` and
    ``khepera-scylinder.sample``, as the only data folder (``ANTICIPATE_DATA``, no fallback):
    for tests of how a named table is found and read, not of what the real one holds."""
    from anticipate import data

    folder = tmp_path / "made-up-data"
    folder.mkdir()
    _write_made_up_table(folder / "khepera-wall.sample", 0)
    _write_made_up_table(folder / "khepera-scylinder.sample", 1)
    monkeypatch.setenv(data.ENV_VAR, str(folder))
    monkeypatch.setattr(data, "fallback_dirs", lambda: [])
    return folder


@pytest.fixture(scope="session")
def longrun_ref(champion, tmp_path_factory) -> Path:
    """The fault tests' long life (fault_runs.longrun_argv), uninterrupted: read-only."""
    from anticipate.cli import main
    from fault_runs import longrun_argv

    ref = tmp_path_factory.mktemp("longrun") / "ref"
    assert main(longrun_argv(champion, ref)) == 0
    return ref


@pytest.fixture(scope="session")
def tiny_study(tmp_path_factory) -> tuple[Path, Path]:
    """The fault tests' tiny study (fault_runs.TINY_STUDY): (its file, its uninterrupted
    directory), read-only."""
    from anticipate.cli import main
    from fault_runs import TINY_STUDY, study_argv

    d = tmp_path_factory.mktemp("tiny-study")
    f = d / "tiny.toml"
    f.write_text(TINY_STUDY)
    assert main([*study_argv(f), "--out", str(d / "ref")]) == 0
    return f, d / "ref"


@pytest.fixture(scope="session")
def smoke_local(tmp_path_factory) -> Iterator[Path]:
    """The packaged smoke study on the local executor with 2 workers, run once per session:
    the reference of the executors' byte-identity tests.  Read-only (checked at the end)."""
    from anticipate.cli import main

    out = tmp_path_factory.mktemp("smoke") / "local"
    argv = ["study", "smoke", "--out", str(out), "--executor", "local", "--workers", "2",
            "--quiet"]
    assert main(argv) == 0
    before = _snapshot(out)
    yield out
    assert _snapshot(out) == before, "a test changed the shared smoke study: copy it first"
