"""The documentation's worked examples run, and the pages show the code that runs.

Each ``examples/extend_*.py`` is the example of one page of docs/extending/, included there
verbatim (pymdownx.snippets).  Each test runs the script as a user would, in a subprocess at
a tiny budget, and checks what it prints and writes.  The controller and task examples
compile a kernel variant of their own the first time (10-60 s), then load it from numba's
cache (``NUMBA_CACHE_DIR`` is passed on).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
DOCS = ROOT / "docs"
TIMEOUT = 900  # s: a first compile on a loaded 2-core machine, with room to spare

#: example -> the page that includes it
PAGES = {
    "extend_controller.py": "extending/controller.md",
    "extend_task.py": "extending/task.md",
    "extend_optimizer.py": "extending/optimizer.md",
    "extend_executor.py": "extending/executor.md",
    "extend_preset.py": "extending/preset.md",
}


def run_example(name: str, *args: str) -> str:
    """Run ``examples/NAME args`` from the repository root; its stdout (exit 0 asserted)."""
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=TIMEOUT, env=dict(os.environ))
    assert proc.returncode == 0, f"{name} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_every_example_is_on_its_page():
    """Each extend_*.py is included whole by its page, and every one has a page."""
    assert sorted(p.name for p in EXAMPLES.glob("extend_*.py")) == sorted(PAGES)
    for name, page in PAGES.items():
        text = (DOCS / page).read_text()
        assert f'--8<-- "examples/{name}"' in text, f"{page} does not include {name}"


def test_extend_controller_evolves_a_registered_architecture(tmp_path):
    """A controller registered from outside the package evolves and lives a long life: its
    champion has the 10 genes of its layout."""
    out = run_example("extend_controller.py", "--generations", "2", "--epochs", "20",
                      "--out", str(tmp_path))
    assert "braitenberg: 10 genes" in out
    assert re.search(r"^braitenberg champion: 10 genes, re-evaluation score \d+\.\d$", out, re.M)
    assert re.search(r"^long life: \d+ crashes in 20 epochs$", out, re.M)
    with np.load(tmp_path / "run" / "champion.npz") as z:
        assert str(z["arch"]) == "braitenberg" and z["genome"].shape == (10,)


def test_extend_task_scores_epochs_by_the_new_task(tmp_path):
    """A task registered from outside the package is accepted as task.kind, scored by its
    own function: an epoch of 100 steps scores 0..100 steps in the middle third."""
    out = run_example("extend_task.py", "--generations", "2", "--epochs", "20",
                      "--out", str(tmp_path))
    m = re.search(r"^task middle: reactive champion, re-evaluation score (\d+\.\d) "
                  r"\(at most 200\)$", out, re.M)
    assert m and 0 <= float(m.group(1)) <= 200
    m = re.search(r"^long life: \d+ crashes in 20 epochs, mean epoch score (\d+\.\d) steps$",
                  out, re.M)
    assert m and 0 <= float(m.group(1)) <= 100
    assert 'kind = "middle"' in (tmp_path / "run" / "config.toml").read_text()


def test_extend_optimizer_runs_the_ask_tell_loop(tmp_path):
    """The cross-entropy method, driven through the paper's evaluation, logs one line a
    generation and writes a champion chosen among its mean and last samples (1 + 16)."""
    out = run_example("extend_optimizer.py", "--generations", "3", "--out", str(tmp_path))
    assert len(re.findall(r"^generation \d: best -?\d+, mean -?\d+\.\d$", out, re.M)) == 3
    assert re.search(r"^champion of 17 re-evaluated: score \d+\.\d, 37 genes", out, re.M)
    assert (tmp_path / "champion.npz").exists() and (tmp_path / "reevaluation.csv").exists()


def test_extend_executor_runs_a_study(tmp_path):
    """A study run by the new executor writes one results.csv row per (arch, seed)."""
    out = run_example("extend_executor.py", "--runs", "2", "--out", str(tmp_path))
    rows = re.findall(r"^c00 (?:reactive|autoteaching) +seed [12]: \d+ crashes in 20 epochs "
                      r"\(frozen: \d+\)$", out, re.M)
    assert len(rows) == 4, out
    assert "4 jobs by the serial executor" in out
    lines = (tmp_path / "study" / "results.csv").read_text().splitlines()
    assert len(lines) == 1 + 4


def test_extend_preset_works_on_the_command_line(tmp_path):
    """A registered preset is listed with its doc, read from a TOML file's ``preset =``, and
    accepted by ``evolve --preset``; the run stores the preset's values."""
    out = run_example("extend_preset.py", "--out", str(tmp_path))
    assert re.search(r"^preset quick-noisy +the quick budget with twice the sensor noise", out,
                     re.M)
    assert ("evolve --preset quick-noisy: exit 0, stored noise_sigma 0.06, generations 2"
            in out)
    assert (tmp_path / "run" / "champion.npz").exists()


# --- what a reader sees ----------------------------------------------------------------------


def user_pages() -> list[Path]:
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


def test_readme_fits_two_screens():
    """The README is a front page, at most 200 lines; the rest is on the docs site."""
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


@pytest.mark.parametrize("page", user_pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_pages_cite_no_issue_numbers_or_commits(page):
    """Readers have no issue tracker and no build history: no "issue 12", no commit hash
    (CHANGELOG.md is where the history lives)."""
    text = page.read_text()
    assert not re.search(r"\bissues? #?\d+", text, re.I), page
    assert not re.search(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b", text), page


@pytest.mark.parametrize("page", user_pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_image_a_page_shows_exists(page):
    """Every ![...](path) of a page points at a file of the repository."""
    for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", page.read_text()):
        if not target.startswith(("http://", "https://")):
            assert (page.parent / target).resolve().exists(), f"{page}: {target}"
