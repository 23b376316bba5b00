"""How numbers are written in every table, summary and report the project prints.

One leaf module (it imports nothing of the package), so that a p-value, a CI or a missing
value reads the same in ``summary.md``, a study's page, a calibration's report and the
reproduction report: three formatters that disagreed (p as ``.2e`` in one, ``.1e`` in
another; a missing value as an em dash in two and an en dash in the third) are what this
replaces.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["MISSING", "ci", "fraction", "is_missing", "markdown_table", "num", "p_value", "signed",
           "sig"]

#: What an absent value (None, NaN, an empty CSV cell) is written as.
MISSING = "—"


def is_missing(x: object) -> bool:
    """None, NaN, or an infinite float: nothing to print."""
    if x is None:
        return True
    try:
        return not math.isfinite(float(x))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False


def num(x: object, digits: int = 1) -> str:
    """A plain number: whole values without decimals (``476``), others to ``digits``
    decimals (``19.5``), negative ones with a true minus (``−1``); strings pass through."""
    if isinstance(x, str):
        return x
    if is_missing(x):
        return MISSING
    v = float(x)  # type: ignore[arg-type]
    text = f"{v:.0f}" if v == int(v) else f"{v:.{digits}f}"
    return text.replace("-", "−")  # a true minus sign, as in the pages' prose


def sig(x: object, digits: int = 3) -> str:
    """A number to ``digits`` significant figures, never in exponent form above 1
    (``2420``, not ``2.42e+03``)."""
    if is_missing(x):
        return MISSING
    v = float(x)  # type: ignore[arg-type]
    if abs(v) >= 10 ** digits:
        return f"{v:.0f}"
    return f"{v:.{digits}g}"


def p_value(p: object) -> str:
    """A p-value: two significant figures (``0.51``, ``0.036``, ``0.00051``), exponent form
    below 1e-4 (``2.0e-05``)."""
    if is_missing(p):
        return MISSING
    v = float(p)  # type: ignore[arg-type]
    return f"{v:.2g}" if v >= 1e-4 else f"{v:.1e}"


def signed(x: object, digits: int = 2) -> str:
    """A signed effect size such as Cliff's delta: ``+0.41``, ``−0.08`` (a true minus)."""
    if is_missing(x):
        return MISSING
    return f"{float(x):+.{digits}f}".replace("-", "−")  # type: ignore[arg-type]


def ci(value: object, lo: object, hi: object, fmt=num) -> str:
    """``value [lo, hi]``; the value alone when the interval is missing."""
    if is_missing(value):
        return MISSING
    if is_missing(lo) or is_missing(hi):
        return fmt(value)
    return f"{fmt(value)} [{fmt(lo)}, {fmt(hi)}]"


def fraction(k: int, n: int, lo: object = None, hi: object = None) -> str:
    """``16 of 30 = 0.53 [0.36, 0.70]``; missing when n is 0."""
    if n == 0:
        return MISSING
    text = f"{k} of {n} = {k / n:.2f}"
    if not (is_missing(lo) or is_missing(hi)):
        text += f" [{float(lo):.2f}, {float(hi):.2f}]"  # type: ignore[arg-type]
    return text


def markdown_table(header: Sequence[str], align: str, rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table: ``align`` has a letter a column, ``l`` (left) or ``r`` (right)."""
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---:" if a == "r" else "---" for a in align) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
