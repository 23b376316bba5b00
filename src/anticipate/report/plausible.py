"""The ``plausibility`` region: how probable the paper's own observations are under each
reading, and that against the defaults (a Bayes factor), from the committed tables.

The observations are the packaged ``paper`` calibration's ``[observed]`` table (one place:
the search weighs its trials by the same ones), and the probabilities are
:mod:`anticipate.studies.plausibility`'s.  A reading whose study ran no 50,000-epoch lives
has no value for "8 of 8 at 50,000 epochs"; so the region gives two products: of the
observations of the 1000-epoch life (every reading has them), and of all of them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from anticipate.fmt import MISSING, markdown_table, sig
from anticipate.report.claims import Reading
from anticipate.studies import plausibility
from anticipate.studies.plausibility import Observed

__all__ = ["EXTENDED", "observed", "plausibility_region"]

EXTENDED = "extended_crash_free"
#: a quantity in the table's header
LABELS = {"crash_free": "crash-free", "extended_crash_free": "crash-free at 50,000 epochs",
          "crashes": "crashes", "online_best": "on-line best"}
ARCHS = {"aaa": "AAA", "autoteaching": "auto-teaching"}
#: the reading the Bayes factors are against
AGAINST = "defaults"


def observed() -> tuple[Observed, ...]:
    """The paper's observations: the packaged ``paper`` calibration's ``[observed]``."""
    from anticipate.calibration.spec import load_calibration

    return load_calibration("paper").observed


def _has_extended(study, cell: str, obs: Observed) -> bool:
    return any(j.crash_free and j.extended_epochs for j in study.group(cell, obs.arch))


def _row(ctx, r: Reading, obs: Sequence[Observed]) -> tuple[list[str], float, float]:
    t = ctx.study(r.study).study
    _, each = plausibility.log10_plausibility(t, r.cell, obs)
    cells, short, total = [], 0.0, 0.0
    for o in obs:
        if o.quantity == EXTENDED and not _has_extended(t, r.cell, o):
            cells.append(MISSING)
            total = math.nan
            continue
        p = each[o.name]
        cells.append(sig(p, 2))
        lp = math.log10(p)
        total += lp
        if o.quantity != EXTENDED:
            short += lp
    return cells, short, total


def _bf(x: float, ref: float) -> str:
    if math.isnan(x) or math.isnan(ref):
        return MISSING
    return f"{10 ** (x - ref):.2g}"


def plausibility_region(ctx) -> str:
    """The table: a row a reading (the claim table's readings, in its order)."""
    obs = observed()
    rows = {r.id: (r, *_row(ctx, r, obs)) for r in ctx.readings}
    ref = rows.get(AGAINST)
    ref_short, ref_total = (ref[2], ref[3]) if ref else (math.nan, math.nan)
    header = ["reading", *(f"P({ARCHS.get(o.arch, o.arch)} {LABELS[o.quantity]}: "
                           f"{o.describe()})" for o in obs),
              "log10 P, 1000 epochs", "× defaults", "log10 P, all", "× defaults"]
    table = [[f"{r.label} ({r.kind})", *cells, sig(short, 3), _bf(short, ref_short),
              MISSING if math.isnan(total) else sig(total, 3), _bf(total, ref_total)]
             for r, cells, short, total in rows.values()]
    return markdown_table(header, "l" + "r" * (len(header) - 1), table)
