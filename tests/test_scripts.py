"""Every script in scripts/ answers ``--help`` with its usage and exit 0: the scripts are
part of the project (benchmarks, fits, fingerprints) and must not rot unseen."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(p for p in (ROOT / "scripts").iterdir()
                 if p.suffix in (".py", ".sh") and not p.name.startswith("_"))


def test_there_are_scripts():
    assert len(SCRIPTS) >= 10, SCRIPTS


def test_every_script_answers_help():
    """All of them at once (each is a second or two of imports), every failure reported."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH")) if p)}
    procs = {p.name: subprocess.Popen(
        [sys.executable if p.suffix == ".py" else "bash", str(p), "--help"], cwd=ROOT,
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for p in SCRIPTS}
    bad = []
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=300)
        if proc.returncode != 0 or "usage" not in out.lower():
            bad.append(f"{name}: rc {proc.returncode}: {(err or out).strip()[-300:]}")
    assert not bad, "\n".join(bad)
