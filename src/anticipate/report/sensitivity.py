"""The ``STUDY/sensitivity`` region: which settings keep the headline around a center.

For a one-at-a-time study (:mod:`anticipate.studies.one_at_a_time`: a center cell, and cells
that each move one setting from it; the sensitivity study around a calibration's reading,
:mod:`anticipate.calibration.sensitivity`, or the assumptions study around the defaults), one
row per setting: its values a step down and a step up, AAA's crash-free fraction k of n with
its 95 % Wilson CI at down, center and up, each judged by the report's one rule
(:func:`anticipate.report.judge.judge`: is the paper's 8 of 11 inside our CI?), and, when the
study has auto-teaching, its mean crashes at down, center and up.

Then one line a setting: it **keeps** the headline when every one of its cells gives the
center's verdict (inside, or outside), and **breaks** it otherwise, naming the cells whose
verdict changes.
"""

from __future__ import annotations

from collections.abc import Sequence

from anticipate.fmt import MISSING, ci, markdown_table, num
from anticipate.protocol import stats
from anticipate.report.claims import Claim, ReportError
from anticipate.report.judge import Judgement, judge
from anticipate.report.tables import StoredStudy
from anticipate.studies.one_at_a_time import DOWN, UP, center_cell, center_values, settings

__all__ = ["KEEPS", "BREAKS", "PAPER_CLAIM", "sensitivity_region"]

KEEPS, BREAKS = "keeps", "breaks"
_K, _N = int(stats.PAPER["aaa_crash_free_runs"]), int(stats.PAPER["n_runs"])
#: the headline each cell is judged on: the paper's AAA crash-free fraction (§4.2)
PAPER_CLAIM = Claim(id="aaa-crash-free", section="§4.2",
                    text=f"{_K} of {_N} AAA champions never crash in 1000 epochs", arch="aaa",
                    test="fraction", paper_text=f"{_K} of {_N}", paper_k=_K, paper_n=_N)


def _mean_crashes(t: StoredStudy, cell: str) -> str:
    r = t.row(cell, "autoteaching")
    if r is None or not r["n"]:
        return MISSING
    return ci(r["crashes_mean"], r["crashes_mean_lo"], r["crashes_mean_hi"],
              lambda v: num(round(v)))


def _joined(parts: Sequence[str]) -> str:
    return "; ".join(parts) if parts else MISSING


def _verdict(name: str, center: Judgement, judged: Sequence[tuple[str, str, Judgement]]) -> str:
    """One line: keeps or breaks, and which cells change the center's verdict."""
    q = f"{_K / _N:.3f}"
    missing = [value for value, _, j in judged if j.verdict is None]
    changed = [(value, side, j.verdict) for value, side, j in judged
               if j.verdict is not None and j.verdict != center.verdict]
    if center.verdict is None:
        return f"- `{name}`: not judged: the center has no AAA runs."
    if changed:
        what = "; ".join(f"at {value}{f' ({side})' if side else ''} it is **{v}**"
                         for value, side, v in changed)
        return (f"- `{name}`: **{BREAKS}** the headline: the paper's {_K} of {_N} ({q}) is "
                f"{center.verdict} our CI at the center; {what}.")
    if missing:
        return (f"- `{name}`: not judged: no AAA runs at {', '.join(missing)}.")
    return (f"- `{name}`: **{KEEPS}** the headline: the paper's {_K} of {_N} ({q}) is "
            f"{center.verdict} our CI at the center and at every step "
            f"({', '.join(value for value, _, _ in judged)}).")


def sensitivity_region(t: StoredStudy) -> str:
    """The region's table and verdict lines (the module docstring) for the study ``t``; a
    study that is not one at a time, or has no AAA, is a ReportError."""
    mid = center_cell(t.study)
    found = settings(t.study, center_values(t.path))
    if mid is None or not found:
        raise ReportError(f"{t.path}: not a one-at-a-time study (one cell that changes "
                          "nothing, the others each moving a setting from it), so no "
                          "sensitivity table")
    if "aaa" not in t.study.archs:
        raise ReportError(f"{t.path}: no AAA runs, so no sensitivity table")
    at = "autoteaching" in t.study.archs
    reading = t.path.name
    center = judge(PAPER_CLAIM, t, mid, reading)
    header = ["setting (center)", "down", "up", "AAA crash-free: down",
              f"center ({mid})", "up"]
    if at:
        header += ["auto-teaching mean crashes: down", "center", "up"]
    rows, lines = [], []
    for s in found:
        judged = [(step.value, step.side if s.order else "",
                   judge(PAPER_CLAIM, t, step.cell, reading)) for step in s.steps]
        by_side = {side: [(step, j) for step, (_, _, j) in zip(s.steps, judged, strict=True)
                          if step.side == side] for side in (DOWN, UP)}
        label = f"`{s.name}`" + (f" ({s.center})" if s.center else "")
        row = [label, _joined([st.value for st, _ in by_side[DOWN]]),
               _joined([st.value for st, _ in by_side[UP]]),
               _joined([j.text for _, j in by_side[DOWN]]), center.text,
               _joined([j.text for _, j in by_side[UP]])]
        if at:
            row += [_joined([_mean_crashes(t, st.cell) for st, _ in by_side[DOWN]]),
                    _mean_crashes(t, mid),
                    _joined([_mean_crashes(t, st.cell) for st, _ in by_side[UP]])]
        rows.append(row)
        lines.append(_verdict(s.name, center, judged))
    align = "lll" + "rrr" + ("rrr" if at else "")
    return markdown_table(header, align, rows) + "\n\n" + "\n".join(lines)
