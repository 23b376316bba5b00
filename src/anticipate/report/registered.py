"""The ``STUDY/registered`` region: a pre-registered study's file, and proof that it ran.

A confirmation is pre-registered: its study file (the reading, fresh seeds, every life) is
committed to the package before it runs, and its results are committed after, whatever they
say.  The study directory keeps the file as it ran (``study.toml``), so the region prints
the SHA-256 of both, the packaged file and the one that ran, and refuses (a
:class:`~anticipate.report.claims.ReportError`, so ``anticipate report --check`` fails) when
they differ.  The git history shows the order: ``git log --format='%h %ad' --
src/anticipate/studies/files/NAME.toml docs/results/NAME/results.csv``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from anticipate.report.claims import ReportError

__all__ = ["registered_region", "sha256"]


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def registered_region(t) -> str:
    """The region of a stored study (:class:`~anticipate.report.tables.StoredStudy`): its
    file's name and hashes."""
    from anticipate.studies.spec import packaged_studies

    ran = Path(t.path) / "study.toml"
    if not ran.is_file():
        raise ReportError(f"{ran}: missing; a pre-registered study keeps the file it ran")
    name = Path(t.path).name
    packaged = packaged_studies().get(name)
    if packaged is None:
        raise ReportError(f"{t.path}: no packaged study named {name!r} registers it")
    a, b = sha256(packaged), sha256(ran)
    if a != b:
        raise ReportError(f"{ran}: SHA-256 {b[:12]} differs from the packaged "
                          f"{name}.toml's {a[:12]}: the results are not of the registered file")
    return (f"The registered file is the packaged study `{name}` (`anticipate study {name}`); "
            f"the file that ran is kept beside its results as `docs/results/{name}/study.toml`. "
            f"Both have the SHA-256 `{a}`.")
