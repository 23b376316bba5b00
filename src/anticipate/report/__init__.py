"""The reproduction report: every number of the results pages, generated from the committed
tables.

The pages' prose is written by hand; their numbers are not. Each table sits between markers::

    <!-- BEGIN report:NAME -->
    ...generated...
    <!-- END report:NAME -->

and :func:`write` fills every such region of ``README.md`` and ``docs/**/*.md`` from the
claims file (:mod:`anticipate.report.claims`) and the studies under ``docs/results/``
(:mod:`anticipate.report.tables`), by one verdict rule (:mod:`anticipate.report.judge`).
:func:`check` says which regions differ from their regeneration, and which committed
summaries differ from their per-run rows: ``anticipate report --check`` runs it, and so
does the test suite.

>>> from anticipate.report import REGION
>>> bool(REGION.search("<!-- BEGIN report:claims -->\\nold\\n<!-- END report:claims -->"))
True
"""

from __future__ import annotations

import re
from pathlib import Path

from anticipate.files import read_input_text
from anticipate.report.claims import Claim, Reading, ReportError, load_claims
from anticipate.report.render import Context, render
from anticipate.report.tables import stale_tables

__all__ = ["REGION", "Claim", "Reading", "ReportError", "check", "pages", "regenerate",
           "write"]

#: one generated region: its name, and what stands between its markers
REGION = re.compile(r"<!-- BEGIN report:(?P<name>[\w./-]+) -->\n(?P<body>.*?)"
                    r"<!-- END report:(?P=name) -->", re.S)
_MARKER = re.compile(r"<!-- (BEGIN|END) report:([\w./-]+) -->")


def pages(root: Path) -> list[Path]:
    """The Markdown files that may hold regions: README.md and every page under docs/."""
    found = [root / "README.md"] if (root / "README.md").is_file() else []
    return found + sorted((root / "docs").rglob("*.md"))


def _check_markers(path: Path, text: str) -> None:
    """Every BEGIN has its END, in order, and no region sits inside another."""
    open_name = None
    for m in _MARKER.finditer(text):
        kind, name = m.groups()
        line = text.count("\n", 0, m.start()) + 1
        if kind == "BEGIN":
            if open_name is not None:
                raise ReportError(f"{path}:{line}: report:{name} begins inside "
                                  f"report:{open_name}")
            open_name = name
        elif name != open_name:
            raise ReportError(f"{path}:{line}: END report:{name} without its BEGIN")
        else:
            open_name = None
    if open_name is not None:
        raise ReportError(f"{path}: report:{open_name} has no END marker")


def regenerate(root: str | Path = ".", claims_file: str | Path | None = None
               ) -> tuple[dict[Path, str], list[str]]:
    """Every page with regions, as it would be with each region regenerated, and the lines
    of :func:`~anticipate.report.tables.stale_tables` for every study the regions read."""
    base = Path(root)
    results = base / "docs" / "results"
    if not results.is_dir():
        raise ReportError(f"{results}: no such folder (run the report from the root of the "
                          f"repository, or give --root)")
    readings, claims = load_claims(claims_file)
    ctx = Context(results, readings, claims)
    out: dict[Path, str] = {}
    for page in pages(base):
        text = read_input_text(page, "docs page")
        if "report:" not in text:
            continue
        _check_markers(page, text)

        def fill(m: re.Match, page: Path = page, text: str = text) -> str:
            where = f"{page}:{text.count(chr(10), 0, m.start()) + 1}"
            body = render(ctx, m["name"], where).rstrip("\n")
            return f"<!-- BEGIN report:{m['name']} -->\n{body}\n<!-- END report:{m['name']} -->"

        new = REGION.sub(fill, text)
        if new != text or REGION.search(text):
            out[page] = new
    stale = [line for t in ctx.studies().values() for line in stale_tables(t)] + ctx.stale
    stale = list(dict.fromkeys(stale))
    return out, stale


def check(root: str | Path = ".", claims_file: str | Path | None = None) -> list[str]:
    """One line per region that differs from its regeneration and per committed summary
    cell that differs from its per-run rows; empty when everything is as generated."""
    new, stale = regenerate(root, claims_file)
    found = []
    for page, text in new.items():
        old = page.read_text(encoding="utf-8")
        if old == text:
            continue
        names = sorted({m["name"] for m in REGION.finditer(old)}
                       - {m["name"] for m in REGION.finditer(text)
                          if (m["name"], m["body"]) in
                          {(o["name"], o["body"]) for o in REGION.finditer(old)}})
        found.append(f"{page}: region{'s' * (len(names) != 1)} "
                     f"{', '.join('report:' + n for n in names)} differ from their "
                     f"regeneration (run `anticipate report`)")
    return found + stale


def write(root: str | Path = ".", claims_file: str | Path | None = None) -> list[Path]:
    """Regenerate every region in place; the pages whose text changed."""
    new, stale = regenerate(root, claims_file)
    if stale:
        raise ReportError(f"{stale[0]} (and {len(stale) - 1} more)" if len(stale) > 1
                          else stale[0])
    changed = []
    for page, text in new.items():
        if page.read_text(encoding="utf-8") != text:
            page.write_text(text, encoding="utf-8")
            changed.append(page)
    return changed
