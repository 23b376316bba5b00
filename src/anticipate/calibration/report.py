"""What a calibration writes from its trials: trials.csv, best.toml, summary.md, figures.

``trials.csv``  one row a finished trial, in trial order: ``trial``, each setting of
                ``[space]``, each statistic recorded (the targets first), ``distance``.
                With racing, after the settings: ``rung`` (the highest it reached, 0 the
                first), ``runs`` (per architecture there), ``spent`` (its runs, every
                architecture); the statistics are those of its highest rung, then
                ``distance_at_N`` for each rung of N runs and ``distance`` (its highest
                rung's); with ``[observed]``, for the trials at the top rung:
                ``log10_plausibility`` (of the paper's observations under the trial),
                ``log10_bayes_factor`` (against the reference, trial 0) and
                ``p_ARCH.QUANTITY`` per observation.
                Nothing in it depends on time or on the executor: a resumed or a Ray
                calibration writes the same bytes.
``best.toml``   the best trial's settings and the file's ``[set]`` as a config layer:
                ``anticipate evolve --config best.toml`` (over the ``paper`` preset; a
                calibration on another ``base`` names it in the file's first line).
``summary.md``  the targets, the best trials, the confirmation study's statistics with their
                CIs beside the targets, and the figures.
``figures/``    Optuna's optimisation history and parameter importances (PED-ANOVA: no
                scikit-learn, no randomness).
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from pathlib import Path
from typing import Any, Protocol

from anticipate import files
from anticipate.calibration.spec import Calibration
from anticipate.config import SECTIONS, toml_value
from anticipate.fmt import sig
from anticipate.studies.spec import format_value
from anticipate.viz.style import save_png

__all__ = ["Trials", "best_toml", "trials_rows", "write"]


class Trials(Protocol):
    """What the report reads of a calibration (:class:`~anticipate.calibration.search.
    CalibrationRun` is one): its file, directory, Optuna study and finished trials."""

    cal: Calibration
    out: Path
    study: Any  # Optuna's study

    def finished(self) -> dict[int, Any]: ...

    def best(self) -> tuple[int, Any] | None: ...

    def best_distance(self) -> float | None: ...

TOP = 10  # trials listed in summary.md


def _stat_names(run: Trials, finished: dict) -> list[str]:
    targets = [t.name for t in run.cal.targets]
    others = sorted({s for t in finished.values() for s in t.user_attrs["statistics"]}
                    - set(targets))
    return targets + others


def _raced_rows(run: Trials) -> tuple[list[str], list[list[str]]]:
    """trials.csv of a racing search: its rows from ``run.rungs`` (every rung reached)."""
    cal = run.cal
    racing = cal.racing
    finished = run.finished()
    keys = [p.key for p in cal.space]
    targets = [t.name for t in cal.targets]
    others = sorted({s for v in run.rungs.values() for e in v for s in e["statistics"]}
                    - set(targets))
    stats = targets + others
    obs = [o.name for o in cal.observed]
    ref = run.rungs.get(0, [])
    ref_plaus = (ref[-1].get("plausibility", (math.nan, {}))[0]
                 if racing.reference and len(ref) == len(racing.rungs) else math.nan)
    header = ["trial", *keys, "rung", "runs", "spent", *stats,
              *(f"distance_at_{n}" for n in racing.rungs), "distance"]
    if obs:
        header += ["log10_plausibility", "log10_bayes_factor", *(f"p_{o}" for o in obs)]
    rows = []
    for k in sorted(run.rungs):
        entries = run.rungs[k]
        top = entries[-1]
        st = top["statistics"]
        dists = [format_value(e["distance"]) for e in entries]
        dists += [""] * (len(racing.rungs) - len(dists))
        row = [str(k), *(format_value(finished[k].params[p]) for p in keys),
               str(top["rung"]), str(racing.rungs[top["rung"]]),
               str(racing.spent(top["rung"])), *(format_value(st.get(s)) for s in stats),
               *dists, format_value(float(top["distance"]))]
        if obs:
            if "plausibility" in top:
                total, each = top["plausibility"]
                row += [format_value(total), format_value(total - ref_plaus),
                        *(format_value(each[o]) for o in obs)]
            else:
                row += [""] * (2 + len(obs))
        rows.append(row)
    return header, rows


def trials_rows(run: Trials) -> tuple[list[str], list[list[str]]]:
    """trials.csv's header and rows (text), in trial order."""
    if getattr(run, "rungs", None):
        return _raced_rows(run)
    finished = run.finished()
    keys = [p.key for p in run.cal.space]
    stats = _stat_names(run, finished)
    header = ["trial", *keys, *stats, "distance"]
    rows = []
    for k, t in finished.items():
        st = t.user_attrs["statistics"]
        rows.append([str(k), *(format_value(t.params[p]) for p in keys),
                     *(format_value(st.get(s)) for s in stats), format_value(float(t.value))])
    return header, rows


def best_toml(run: Trials, k: int, trial: Any) -> str:
    """The best settings, with the file's fixed ones, as a config TOML layer."""
    cal = run.cal
    settings = {**cal.study.settings, **{p.key: trial.params[p.key] for p in cal.space}}
    dist = run.best_distance()
    lines = [f"# The best reading found by `anticipate calibrate` of {cal.path.name}: trial {k},",
             f"# distance {dist:.6g} to its targets; over the {cal.study.base!r} base."]
    by_section: dict[str, list[str]] = {}
    for key, v in settings.items():
        section, _, name = key.partition(".")
        by_section.setdefault(section, []).append(f"{name} = {toml_value(_plain(v))}")
    for section in SECTIONS:
        if section in by_section:
            lines += ["", f"[{section}]", *by_section[section]]
    return "\n".join(lines) + "\n"


def _plain(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _markdown(run: Trials, header: list[str], rows: list[list[str]],
              confirmed: list[dict] | None, figures: list[Path]) -> str:
    cal = run.cal
    finished = run.finished()
    best = run.best()
    if cal.raced:
        r = cal.racing
        at_top = sum(1 for row in rows if row[header.index("rung")] == str(r.top))
        spent = sum(int(row[header.index("spent")]) for row in rows)
        how = (f"{len(finished)} trials started, {at_top} at the top rung, {spent} runs spent "
               f"of a budget of {r.budget or 'unlimited'}. Each trial is a study of "
               f"{', '.join(cal.study.archs)}, raced over rungs of "
               f"{', '.join(map(str, r.rungs))} runs (seeds 1–N: a rung extends the seeds of "
               f"the one below), the best 1/{r.promote} of a rung's trials promoted; the best "
               f"is chosen at the top rung. {cal.study.long_epochs}-epoch lives"
               + (f", {cal.top_rung_extended_epochs}-epoch extended lives at the top rung"
                  if cal.top_rung_extended_epochs else "")
               + f". Optuna's TPE sampler, seeded per trial from seed {cal.seed}, "
               f"{cal.startup_trials} random trials first, told each trial's first-rung "
               "distance.")
    else:
        how = (f"{len(finished)} of {cal.trials} trials finished; each trial is a study of "
               f"{', '.join(cal.study.archs)} at {cal.study.runs} runs (seeds "
               f"1–{cal.study.runs}), {cal.study.long_epochs}-epoch lives. Optuna's TPE "
               f"sampler, seeded per trial from seed {cal.seed}, {cal.startup_trials} random "
               "trials first.")
    out = [f"# Calibration {cal.name}", "", how, "",
           "Browse the trials (live while it runs) from this directory: "
           "`optuna-dashboard sqlite:///optuna.db`.", "",
           "## Space", "", "| setting | values |", "|---|---|"]
    out += [f"| `{p.key}` | {p.describe()} |" for p in cal.space]
    out += ["", "## Targets", "", "| statistic | target | weight | scale |", "|---|---:|---:|---:|"]
    out += [f"| `{t.name}` | {sig(t.value, 4)} | {sig(t.weight)} | {sig(t.scale)} |"
            for t in cal.targets]
    if best is not None:
        k, t = best
        out += ["", "## The best trials", "",
                "The distance is the weighted root mean square of the scaled errors (0: every "
                "target met).", ""]
        di = header.index("distance")
        if cal.raced:  # the top rung first: the best is chosen there
            ri = header.index("rung")
            ranked = sorted(rows, key=lambda r: (-int(r[ri]), float(r[di]), int(r[0])))[:TOP]
        else:
            ranked = sorted(rows, key=lambda r: (float(r[di]), int(r[0])))[:TOP]
        out += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(_short(c) for c in r) + " |" for r in ranked]
        out += ["", f"Best: trial {k}, distance {sig(run.best_distance(), 4)}; its settings "
                    "are in `best.toml`."]
    if confirmed:
        out += ["", "## Confirmation", "",
                f"The best settings again at {cal.confirm_runs} fresh seeds "
                f"({cal.study.runs + 1}–{cal.study.runs + cal.confirm_runs}), with 95 % CIs "
                "(bootstrap for medians and means, Wilson for fractions); the whole study is in "
                "`confirm/summary.md`.", "",
                "| statistic | target | trial | confirmed [CI] |", "|---|---:|---:|---:|"]
        by_arch = {r["arch"]: r for r in confirmed}
        raced = getattr(run, "rungs", None)
        st = raced[k][-1]["statistics"] if raced else t.user_attrs["statistics"]
        for tg in cal.targets:
            r = by_arch[tg.arch]
            lo, hi = _ci_columns(tg.stat)
            ci = f" [{sig(r.get(lo))}, {sig(r.get(hi))}]" if lo else ""
            out.append(f"| `{tg.name}` | {sig(tg.value, 4)} | {sig(st.get(tg.name))} | "
                       f"{sig(r.get(tg.stat))}{ci} |")
        stats = {tg.name: by_arch[tg.arch].get(tg.stat) for tg in cal.targets}
        out += ["", f"Distance at confirmation: {sig(cal.distance(_floats(stats)), 4)}."]
    if figures:
        out += ["", "## Figures", ""]
        out += [f"![{p.stem}](figures/{p.name})" for p in figures]
    return "\n".join(out) + "\n"


def _short(text: str) -> str:
    """A CSV cell for a table: a number to 4 significant digits, anything else as it is."""
    try:
        return sig(float(text), 4) if "." in text or "e" in text else text
    except ValueError:
        return text


def _floats(stats: dict) -> dict[str, float]:
    return {k: math.nan if v is None else float(v) for k, v in stats.items()}


def _ci_columns(stat: str) -> tuple[str | None, str | None]:
    """The columns of ``stat``'s CI in the study summary, if it has one."""
    for stem in ("crashes_median", "crashes_mean", "online_best", "few_crashes",
                 "learning_minus_frozen"):
        if stat in (stem, f"{stem}_mean", f"{stem}_fraction", f"{stem}_median"):
            return f"{stem}_lo", f"{stem}_hi"
    if stat in ("crash_free", "crash_free_fraction"):
        return "crash_free_lo", "crash_free_hi"
    return None, None


def _figures(run: Trials, fig_dir: Path) -> list[Path]:
    """Optuna's optimisation history and (two or more settings, three or more trials)
    parameter importances, with its matplotlib backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna import importance
    from optuna.visualization import matplotlib as ovm

    fig_dir.mkdir(parents=True, exist_ok=True)
    written = []
    # Optuna's figures set their style globally: keep it to them (rc_context restores it)
    with warnings.catch_warnings(), matplotlib.rc_context():
        warnings.simplefilter("ignore")
        ax = ovm.plot_optimization_history(run.study, target_name="distance")
        ax.set_title(f"calibration {run.cal.name}: " + (
            "first-rung distance per trial (the best is chosen at the top rung)"
            if run.cal.raced else "distance to the targets per trial"))
        p = fig_dir / "optimization_history.png"
        save_png(ax.figure, p, tight=True)
        plt.close(ax.figure)
        written.append(p)
        n = len(run.finished())
        if len(run.cal.space) >= 2 and n >= 3:
            ax = ovm.plot_param_importances(
                run.study, target_name="distance",
                evaluator=importance.PedAnovaImportanceEvaluator())
            # Optuna titles this one on the left: replace that title, not add a second
            ax.set_title(f"calibration {run.cal.name}: which settings move the distance",
                         loc="left")
            p = fig_dir / "param_importances.png"
            save_png(ax.figure, p, tight=True)
            plt.close(ax.figure)
            written.append(p)
    return written


def write(run: Trials) -> list[Path]:
    """trials.csv, best.toml, figures and summary.md in the calibration's directory."""
    out = run.out
    header, rows = trials_rows(run)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    files.atomic_write_text(out / "trials.csv", buf.getvalue())
    written = [out / "trials.csv"]
    best = run.best()
    if best is not None:
        files.atomic_write_text(out / "best.toml", best_toml(run, *best))
        written.append(out / "best.toml")
    figures = _figures(run, out / "figures") if rows else []
    confirmed = None
    if (out / "confirm" / "results.csv").exists() and best is not None:
        from anticipate.studies import tables

        st = tables.read_study(out / "confirm")
        if st.cells and st.cells[0][1] == {p.key: best[1].params[p.key] for p in run.cal.space}:
            confirmed = tables.cell_rows(st)
    files.atomic_write_text(out / "summary.md", _markdown(run, header, rows, confirmed, figures))
    return [*written, *figures, out / "summary.md"]
