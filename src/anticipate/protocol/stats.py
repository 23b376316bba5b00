"""Summary statistics of long lives, and the paper's numbers to set them beside.

Everything here works on plain numpy arrays, so it never imports the simulation:

* ``outcome[run, epoch]``: int8 outcome codes ``TIMEOUT = 0``, ``TARGET = 1``, ``CRASH = 2``
  (the same codes as :mod:`anticipate.kernel`); a 1-D ``outcome[epoch]`` is one run;
* ``step[run, epoch]``: 1-based step at which the epoch ended (target reached or crash);
* ``colour[run, epoch]`` or ``colour[epoch]``: wall colour, ``DARK = 0``, ``WHITE = 1``.

The paper reports crashes per 1000 epochs of the champions' long lives (§2.3: about 400 for
auto-teaching, 142 for the best one; §4.2: 8 of 11 AAA champions never crash), compares
crash rates over epochs (Fig. 5), and tests nothing; we add a two-sided Mann-Whitney U test
between the architectures (docs/protocol.md, the summary).

The statistics of many-run studies (bootstrap CIs, Wilson, Cliff's delta, Mann-Whitney, the
paired tests) live in :mod:`anticipate.stats`; the names used here are imported from there
and stay importable from this module.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from anticipate.fmt import num
from anticipate.fmt import p_value as fmt_p
from anticipate.sim.codes import CRASH, DARK, OUTCOMES, TARGET, TIMEOUT, WHITE
from anticipate.stats import (
    bootstrap_mean_ci,
    bootstrap_median_ci,
    cliffs_delta,
    cliffs_delta_ci,
    mann_whitney,
    paired_median_difference,
    paired_wilcoxon,
    wilson_ci,
)

__all__ = [
    "CRASH",
    "OUTCOMES",
    "PAPER",
    "PAPER_SOURCES",
    "TARGET",
    "TIMEOUT",
    "architecture_table",
    "bootstrap_mean_ci",
    "bootstrap_median_ci",
    "cliffs_delta",
    "cliffs_delta_ci",
    "crash_rate",
    "crash_summary",
    "crashes_per_1000",
    "mann_whitney",
    "paired_median_difference",
    "paired_wilcoxon",
    "per_run_rows",
    "summary_markdown",
    "wilson_ci",
]


#: The paper's numbers (values only; where each comes from is in :data:`PAPER_SOURCES`).
PAPER: dict[str, object] = {
    "n_runs": 11,  # independent runs per architecture (§2.2, §4.2)
    "training_epochs": 10,  # epochs of life seen by evolution (§2.1)
    "long_life_epochs": 1000,  # epochs of a long life (§2.3, §4.2)
    "long_life_colour_period": 10,  # wall colour changes every 10 epochs (§4.2)
    "online_fitness_plateau": 2500,  # on-line best fitness levels off near 2500 (§2.2)
    "autoteaching_crashes_per_1000_mean": 400,  # champions crash ~400 epochs of 1000 (§2.3)
    "autoteaching_best_crashes_per_1000": 142,  # the least disastrous champion (§2.3, Fig. 1)
    "autoteaching_best_first_crash_epoch": 300,  # it starts crashing after ~300 epochs (§2.3)
    "autoteaching_typical_first_crash_epoch": 10,  # Fig. 2: crashes start right after 10 epochs
    "aaa_crash_free_runs": 8,  # of 11, no crash in 1000 epochs (§4.2)
    "aaa_crashing_runs": 3,  # the 3 others ... (§4.2)
    "aaa_crash_colour": "dark",  # ... never crash on white walls, only on dark ones (§4.2)
    "aaa_crash_onset_epochs": (700, 800),  # ... and start after 700-800 epochs (§4.2)
    "aaa_crash_free_long_epochs": 50000,  # the 8 crash-free ran 50000 epochs, no crash (§4.2)
}

#: Section and wording of the paper behind each key of :data:`PAPER`.
PAPER_SOURCES: dict[str, tuple[str, str]] = {
    "n_runs": ("§2.2, §4.2", "best and average of 11 runs"),
    "training_epochs": ("§2.1", "the training period is made of 10 epochs"),
    "long_life_epochs": ("§2.3", "hit the walls on average for 400 epochs out of 1000"),
    "long_life_colour_period": ("§4.2", "the color of the walls change every 10 epochs"),
    "online_fitness_plateau": (
        "§2.2", "a rapid increase toward a somehow stationary value of 2500"),
    "autoteaching_crashes_per_1000_mean": (
        "§2.3", "the best individuals ... hit the walls on average for 400 epochs out of 1000"),
    "autoteaching_best_crashes_per_1000": ("§2.3", "the best one with only 142 crashes"),
    "autoteaching_best_first_crash_epoch": (
        "§2.3", "only starts hitting the walls after 300 epochs"),
    "autoteaching_typical_first_crash_epoch": (
        "§2.3, Fig. 2", "starts crashing exactly after 10 epochs"),
    "aaa_crash_free_runs": ("§4.2", "out of 11 independent runs, 8 never crash in 1000 epochs"),
    "aaa_crashing_runs": ("§4.2", "the 3 others had a behavior similar to ... Figure 4-right"),
    "aaa_crash_colour": ("§4.2", "they never crash when the walls are white"),
    "aaa_crash_onset_epochs": ("§4.2", "start hitting the dark walls after 700-800 epochs"),
    "aaa_crash_free_long_epochs": (
        "§4.2", "the 8 crash-free best individuals were run up to 50000 epochs"),
}


def _outcome_2d(outcome) -> np.ndarray:
    out = np.asarray(outcome)
    if out.ndim == 1:
        out = out[None, :]
    if out.ndim != 2:
        raise ValueError(
            f"outcome must be outcome[epoch] or outcome[run, epoch], got shape {out.shape}")
    if out.size and not np.isin(out, (TIMEOUT, TARGET, CRASH)).all():
        bad = np.unique(out[~np.isin(out, (TIMEOUT, TARGET, CRASH))])[:5].tolist()
        raise ValueError(f"outcome codes must be TIMEOUT=0, TARGET=1 or CRASH=2, found {bad}")
    return out


def _like(name: str, arr, shape: tuple[int, int]) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim == 1 and a.shape[0] == shape[1]:
        a = np.broadcast_to(a, shape)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape} or ({shape[1]},), got {np.shape(arr)}")
    return a


def crash_summary(outcome, colour=None, start_crash_steps: int = 5, step=None) -> dict:
    """Per-run counts of a batch of long lives.

    Returns a dict of per-run values (arrays of shape ``(n_runs,)`` unless said otherwise):

    ``n_runs``, ``n_epochs`` (ints); ``crashes``, ``targets``, ``timeouts`` (int64);
    ``crashes_per_1000`` and ``target_rate`` (float64: crashes per 1000 epochs, fraction of
    epochs that reached the target); ``first_crash_epoch`` (list of 0-based epoch or None);
    ``crash_free`` (bool); ``crashes_dark``, ``crashes_white`` (int64, or None without
    ``colour``); ``start_crashes`` (int64: crashes at step <= ``start_crash_steps``, the
    "crashes due to starting positions very close to the wall" of §4.2; None without
    ``step``); ``mean_target_step`` (float64, NaN for a run that never reached the target;
    None without ``step``).
    """
    out = _outcome_2d(outcome)
    n_runs, n_epochs = out.shape
    crash = out == CRASH
    crashes = crash.sum(axis=1).astype(np.int64)
    targets = (out == TARGET).sum(axis=1).astype(np.int64)
    summary: dict = {
        "n_runs": int(n_runs),
        "n_epochs": int(n_epochs),
        "crashes": crashes,
        "targets": targets,
        "timeouts": (out == TIMEOUT).sum(axis=1).astype(np.int64),
        "crashes_per_1000": crashes_per_1000(out),
        "target_rate": targets / n_epochs if n_epochs else np.full(n_runs, np.nan),
        "first_crash_epoch": [int(np.argmax(row)) if row.any() else None for row in crash],
        "crash_free": crashes == 0,
        "crashes_dark": None,
        "crashes_white": None,
        "start_crashes": None,
        "mean_target_step": None,
    }
    if colour is not None:
        col = _like("colour", colour, out.shape)
        summary["crashes_dark"] = (crash & (col == DARK)).sum(axis=1).astype(np.int64)
        summary["crashes_white"] = (crash & (col == WHITE)).sum(axis=1).astype(np.int64)
    if step is not None:
        st = _like("step", step, out.shape)
        summary["start_crashes"] = (crash & (st <= start_crash_steps)).sum(axis=1).astype(np.int64)
        hit = out == TARGET
        with np.errstate(invalid="ignore", divide="ignore"):
            summary["mean_target_step"] = np.where(
                targets > 0, (st * hit).sum(axis=1) / np.maximum(targets, 1), np.nan
            )
    return summary


def per_run_rows(summary: Mapping) -> list[dict]:
    """The per-run values of :func:`crash_summary` as one plain dict per run (for a CSV)."""
    keys = [k for k, v in summary.items() if k not in ("n_runs", "n_epochs") and v is not None]
    rows = []
    for r in range(summary["n_runs"]):
        row: dict = {"run": r}
        for k in keys:
            v = summary[k][r]
            row[k] = v.item() if isinstance(v, np.generic) else v
        rows.append(row)
    return rows


def crashes_per_1000(outcome) -> np.ndarray:
    """Crashes per 1000 epochs of each run (float64, shape ``(n_runs,)``)."""
    out = _outcome_2d(outcome)
    if out.shape[1] == 0:
        return np.full(out.shape[0], np.nan)
    return (out == CRASH).sum(axis=1) * (1000.0 / out.shape[1])


def architecture_table(per_arch: Mapping[str, Sequence[float]]) -> list[dict]:
    """One row per architecture from its crashes per run (the summary table of docs/protocol.md).

    Each row: ``architecture``, ``n_runs``, ``mean``, ``median``, ``min``, ``max`` (of the
    crashes per run) and ``crash_free_runs`` (runs with no crash). Rows follow the order of
    ``per_arch``; an architecture with no runs gets NaN statistics.
    """
    rows = []
    for name, values in per_arch.items():
        v = np.asarray(values, dtype=float).ravel()
        empty = v.size == 0
        rows.append({
            "architecture": str(name),
            "n_runs": int(v.size),
            "mean": math.nan if empty else float(v.mean()),
            "median": math.nan if empty else float(np.median(v)),
            "min": math.nan if empty else float(v.min()),
            "max": math.nan if empty else float(v.max()),
            "crash_free_runs": int((v == 0).sum()),
        })
    return rows


def crash_rate(outcome, window: int) -> np.ndarray:
    """Fraction of epochs that crashed, per window of ``window`` epochs, mean over runs (Fig. 5).

    Window ``i`` covers epochs ``[i * window, min((i + 1) * window, n_epochs))``; a last,
    shorter window is kept and divided by its own length. Shape ``(ceil(n_epochs / window),)``.
    """
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    crash = (_outcome_2d(outcome) == CRASH).astype(float)
    n_runs, n_epochs = crash.shape
    if n_runs == 0 or n_epochs == 0:
        return np.zeros(0)
    starts = np.arange(0, n_epochs, int(window))
    sums = np.add.reduceat(crash, starts, axis=1)  # (runs, windows)
    lengths = np.diff(np.append(starts, n_epochs))
    return (sums / lengths).mean(axis=0)



def _paper_note(arch: str, paper: Mapping) -> str:
    if arch == "autoteaching":
        return (f"≈{paper['autoteaching_crashes_per_1000_mean']} per 1000 epochs on average, "
                f"best "
                f"{paper['autoteaching_best_crashes_per_1000']} (§2.3)")
    if arch == "aaa":
        lo, hi = paper["aaa_crash_onset_epochs"]
        return (f"{paper['aaa_crash_free_runs']} of {paper['n_runs']} crash-free; the others crash "
                f"on {paper['aaa_crash_colour']} walls after {lo}-{hi} epochs (§4.2)")
    return "—"


def summary_markdown(
    rows: Sequence[Mapping],
    p_value: float | None,
    config_hash: str,
    captions: Mapping[str, str] | Sequence[tuple[str, str]] = (),
    *,
    u_statistic: float | None = None,
    compared: tuple[str, str] = ("autoteaching", "aaa"),
    n_epochs: int = 1000,
    online_plateau: Mapping[str, float] | None = None,
    extra_rows: Sequence[tuple[str, str, str]] = (),
    title: str = "Auto-teaching vs AAA in the long run: our results beside the paper's",
    paper: Mapping = PAPER,
) -> str:
    """Markdown summary of a reproduction: our table beside the paper's numbers, and figures.

    ``rows``: :func:`architecture_table` rows of crashes per run over ``n_epochs``-epoch long
    lives (rows named ``autoteaching`` and ``aaa`` get the paper's numbers beside them; other
    rows, e.g. a frozen-learning control, get "—"). ``p_value`` (and optionally
    ``u_statistic``): the two-sided Mann-Whitney test between the two architectures named in
    ``compared``. ``config_hash``: identifies the resolved config of the run. ``captions``:
    figure path -> caption (a mapping or ``(path, caption)`` pairs), listed as images.
    ``online_plateau``: our on-line best fitness at the end of evolution per architecture,
    set beside the paper's plateau (§2.2). ``extra_rows``: ``(quantity, ours, paper)`` lines
    appended to the comparison table. Returns the document as one string, ending in a newline.
    """
    by_name = {r["architecture"]: r for r in rows}
    lines = [f"# {title}", "", f"Config hash: `{config_hash}`", ""]

    lines += [
        f"## Crashes per champion in {n_epochs} epochs of long life",
        "",
        "| architecture | runs | mean | median | min | max | runs with no crash | paper |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['architecture']} | {r['n_runs']} | {num(r['mean'])} | {num(r['median'])} | "
            f"{num(r['min'])} | {num(r['max'])} | {r['crash_free_runs']} of {r['n_runs']} | "
            f"{_paper_note(r['architecture'], paper)} |"
        )
    lines.append("")
    a, b = compared
    u_text = f"U = {num(float(u_statistic))}, " if u_statistic is not None else ""
    lines += [
        f"Two-sided Mann-Whitney U test, crashes per run, {a} vs {b}: "
        f"{u_text}p = {fmt_p(p_value)} (the paper reports no test).",
        "",
    ]

    comparison: list[tuple[str, str, str]] = []
    scale = 1000.0 / n_epochs if n_epochs else math.nan
    at = by_name.get("autoteaching")
    if at is not None:
        comparison.append(("auto-teaching: mean crashes per 1000 epochs",
                           num(at["mean"] * scale),
                           f"≈{paper['autoteaching_crashes_per_1000_mean']} (§2.3)"))
        comparison.append(("auto-teaching: fewest crashes per 1000 epochs (best champion)",
                           num(at["min"] * scale),
                           f"{paper['autoteaching_best_crashes_per_1000']} (§2.3)"))
    aaa = by_name.get("aaa")
    if aaa is not None:
        comparison.append(("AAA: runs with no crash",
                           f"{aaa['crash_free_runs']} of {aaa['n_runs']}",
                           f"{paper['aaa_crash_free_runs']} of {paper['n_runs']} (§4.2)"))
    for arch, value in (online_plateau or {}).items():
        comparison.append((f"{arch}: on-line best fitness, end of evolution", num(float(value), 0),
                           f"≈{paper['online_fitness_plateau']} plateau (§2.2)"))
    comparison += [tuple(map(str, e)) for e in extra_rows]
    if comparison:
        lines += ["## The paper's numbers", "", "| quantity | ours | paper |", "|---|---:|---|"]
        lines += [f"| {q} | {o} | {p} |" for q, o, p in comparison]
        lines.append("")

    items = list(captions.items()) if isinstance(captions, Mapping) else list(captions)
    if items:
        lines += ["## Figures", ""]
        for path, caption in items:
            lines += [f"![{caption}]({path})", "", f"*{caption}*", ""]
    return "\n".join(lines).rstrip("\n") + "\n"
