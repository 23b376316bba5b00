"""The declared claims file: the paper's claims and the readings that judge them.

The file is ``claims.toml`` beside this module (its header says what each key means). It is
read once, checked key by key: a mistake is one :class:`ReportError` line naming the file,
the entry and the key.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from anticipate.files import RunError, read_input_text

__all__ = ["CLAIMS_FILE", "TESTS", "Claim", "Reading", "ReportError", "load_claims"]

CLAIMS_FILE = Path(__file__).with_name("claims.toml")

#: the tests a claim may name, and what each needs besides the common keys
TESTS = {
    "fraction": ("paper_k", "paper_n"),
    "extended": ("paper_k", "paper_n"),
    "mean": ("statistic", "paper", "paper_n"),
    "best_of": ("statistic", "paper", "paper_n"),
    "direction": ("effect",),
    "none_after": ("scenario", "paper"),
}
#: the effects a direction claim may name
EFFECTS = ("learning_minus_frozen", "cliffs_delta", "scenario_fall", "scenario_contrast")
#: the per-run statistics a mean or best-of claim may name (columns of results.csv)
STATISTICS = ("crashes", "online_best")
KINDS = ("fresh", "in-sample")


class ReportError(RunError):
    """A claims file, a committed table or a generated region that is not as it must be."""


@dataclass(frozen=True)
class Reading:
    """One column of the claim table: a cell of a study stored under ``docs/results/``."""

    id: str
    label: str
    study: str  # the study's folder, relative to docs/results/
    cell: str
    kind: str  # "fresh" or "in-sample"
    headline: bool = False


@dataclass(frozen=True)
class Claim:
    """One row of the claim table: what the paper says, and how we test it."""

    id: str
    section: str
    text: str
    arch: str
    test: str
    paper_text: str
    paper: float | None = None
    paper_k: int | None = None
    paper_n: int | None = None
    statistic: str | None = None
    effect: str | None = None
    scenario: str | None = None
    sign: int = 1
    headline: bool = False


def _entries(path: Path, data: dict, table: str, cls: type) -> list:
    known = {f.name for f in fields(cls)}
    required = {f.name for f in fields(cls) if f.default is f.default_factory}  # no default
    out = []
    for i, entry in enumerate(data.get(table, [])):
        where = f"{path}: [[{table}]] #{i + 1} ({entry.get('id', 'no id')})"
        unknown = sorted(set(entry) - known)
        if unknown:
            raise ReportError(f"{where}: unknown key {unknown[0]!r} "
                              f"(known: {', '.join(sorted(known))})")
        missing = sorted(required - set(entry))
        if missing:
            raise ReportError(f"{where}: missing key {missing[0]!r}")
        out.append(cls(**entry))
    return out


def load_claims(path: str | Path | None = None) -> tuple[list[Reading], list[Claim]]:
    """The readings and claims of ``path`` (default: the shipped :data:`CLAIMS_FILE`)."""
    p = Path(path) if path is not None else CLAIMS_FILE
    try:
        data = tomllib.loads(read_input_text(p, "claims file"))
    except OSError as e:
        raise ReportError(f"{p}: cannot read the claims file ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise ReportError(f"{p}: the claims file is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as e:
        raise ReportError(f"{p}: not valid TOML ({e})") from None
    readings = _entries(p, data, "reading", Reading)
    claims = _entries(p, data, "claim", Claim)
    ids = [r.id for r in readings] + [c.id for c in claims]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ReportError(f"{p}: the id {dup[0]!r} is used twice")
    for r in readings:
        if r.kind not in KINDS:
            raise ReportError(f"{p}: reading {r.id}: kind {r.kind!r} is not one of "
                              f"{', '.join(KINDS)}")
    for c in claims:
        if c.test not in TESTS:
            raise ReportError(f"{p}: claim {c.id}: test {c.test!r} is not one of "
                              f"{', '.join(TESTS)}")
        for key in TESTS[c.test]:
            if getattr(c, key) is None:
                raise ReportError(f"{p}: claim {c.id}: a {c.test} claim needs {key!r}")
        if c.effect is not None and c.effect not in EFFECTS:
            raise ReportError(f"{p}: claim {c.id}: effect {c.effect!r} is not one of "
                              f"{', '.join(EFFECTS)}")
        if c.statistic is not None and c.statistic not in STATISTICS:
            raise ReportError(f"{p}: claim {c.id}: statistic {c.statistic!r} is not one of "
                              f"{', '.join(STATISTICS)}")
        if c.effect == "scenario_fall" and c.scenario is None:
            raise ReportError(f"{p}: claim {c.id}: a scenario_fall claim needs 'scenario'")
        if c.sign not in (1, -1):
            raise ReportError(f"{p}: claim {c.id}: sign must be 1 or -1, got {c.sign!r}")
    return readings, claims
