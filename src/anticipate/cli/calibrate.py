"""The calibration search from the command line: ``anticipate calibrate FILE --out DIR``
(:mod:`anticipate.calibration`); ``anticipate calibrate FILE --sensitivity READING.toml
--write STUDY.toml`` writes the one-at-a-time study around a reading and runs nothing
(:mod:`anticipate.calibration.sensitivity`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from anticipate.cli.common import (
    UserError,
    add_batch_option,
    check_count,
    interrupted,
    lock_existing,
    resume_command,
)


def cmd_calibrate(args: argparse.Namespace) -> int:
    if args.list:
        return _list(args)
    if args.sensitivity is not None or args.write is not None:
        return _sensitivity(args)
    for flag, value in (("--runs", args.runs), ("--first-seed", args.first_seed)):
        if value is not None:
            raise UserError(f"{flag} goes with --sensitivity READING.toml --write STUDY.toml")
    if not args.file or not args.out:
        raise UserError("calibrate needs FILE (a calibration file or a packaged calibration's "
                        "name) and --out DIR (or --list)")
    check_count("--workers", args.workers, 1)
    check_count("--batch", args.batch, 1)
    try:
        with lock_existing(args.out, "calibrate"):  # a second driver refuses before loading
            return _run(args)
    except KeyboardInterrupt:  # before the trials (loading, compiling) or after them
        return interrupted(f"what is finished is kept in {args.out}", resume_command(args.argv))


def _list(args: argparse.Namespace) -> int:
    """``calibrate --list``: each packaged calibration's name and its one-line description."""
    from anticipate.calibration import spec
    from anticipate.studies.spec import describe

    if args.file or args.out:
        raise UserError("--list shows the packaged calibrations; FILE and --out cannot go with it")
    shipped = spec.packaged_calibrations()
    width = max(map(len, shipped), default=0)
    for name, path in shipped.items():
        print(f"{name:<{width}}  {describe(path)}".rstrip())
    return 0


def _sensitivity(args: argparse.Namespace) -> int:
    """``calibrate FILE --sensitivity READING.toml --write STUDY.toml``: the one-at-a-time
    study around the reading (:mod:`anticipate.calibration.sensitivity`), written and
    checked; no search runs."""
    from anticipate import files
    from anticipate.calibration import sensitivity, spec
    from anticipate.studies.spec import MAX_RUNS

    if not args.file or not args.sensitivity or not args.write:
        raise UserError("--sensitivity needs FILE (the calibration), READING.toml (after "
                        "--sensitivity: a best.toml) and --write STUDY.toml")
    if args.out:
        raise UserError("--sensitivity writes a study file and runs no search; --out cannot "
                        "go with it (run the study with `anticipate study STUDY.toml --out "
                        "DIR`)")
    runs = 30 if args.runs is None else args.runs
    check_count("--runs", runs, 1, MAX_RUNS)
    check_count("--first-seed", args.first_seed, 1)
    out = Path(args.write)
    if out.exists() or out.is_symlink():
        raise UserError(f"--write {out}: the file exists; remove it or name another")
    cal = spec.load_calibration(args.file, overrides=args.overrides)
    reading = sensitivity.reading_from_toml(args.sensitivity, cal)
    text = sensitivity.study_text(cal, reading, runs=runs, first_seed=args.first_seed,
                                  name=out.stem, source=str(args.sensitivity))
    files.atomic_write_text(out, text)
    try:
        n = sensitivity.check_loads(out)
    except Exception:
        out.unlink(missing_ok=True)  # a file that does not load is not left behind
        raise
    print(out)
    if not args.quiet:
        print(f"{n} cells × {len(cal.study.archs)} architectures × {runs} runs; run it with: "
              f"anticipate study {out} --out runs/{out.stem}")
    return 0


def _run(args: argparse.Namespace) -> int:
    """``calibrate FILE --out DIR``, under the lock of DIR (held by CalibrationRun)."""
    from anticipate.calibration import spec
    from anticipate.studies import executors

    check_count("--trials", args.trials, 1, spec.MAX_TRIALS)
    check_count("--budget", args.budget, 1, None)
    cal = spec.load_calibration(args.file, trials=args.trials, overrides=args.overrides,
                                budget=args.budget)
    from anticipate.calibration.search import CalibrationRun

    try:
        ex = executors.get_executor(args.executor, args.workers, args.address)
        ex.log_dir = Path(args.out)  # Ray's own lines: DIR/ray.log, not the terminal
        ex.quiet = args.quiet  # --quiet: not even the line that names it
        with CalibrationRun(cal, args.out, ex, progress=not args.quiet,
                            batch=args.batch) as run:
            try:
                path = run.run()
            except KeyboardInterrupt:
                return interrupted(f"{run.progress_words()}, kept in "
                                   f"{run.out / 'optuna.db'} (an unfinished trial keeps its "
                                   "finished jobs)", resume_command(args.argv))
    except executors.ExecutorError as e:
        raise UserError(str(e)) from None
    for name in ("trials.csv", "best.toml", "summary.md"):
        if (path.parent / name).exists():
            print(path.parent / name)
    if (path.parent / "confirm" / "summary.md").exists():
        print(path.parent / "confirm" / "summary.md")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add calibrate to the subcommands ``sub`` of the ``anticipate`` parser."""
    p = sub.add_parser("calibrate", help="search the settings under which the protocol's "
                                         "statistics come closest to target values")
    p.add_argument("file", nargs="?", help="a calibration file (TOML): a study file with trials, "
                                           "seed, [space] and [target]; or the name of a "
                                           "packaged one (see --list), e.g. paper")
    p.add_argument("--out", help="calibration directory (rerunning the command resumes it)")
    p.add_argument("--trials", type=int, help="trials of the search, instead of the file's")
    p.add_argument("--budget", type=int, help="the most runs of a racing search (all trials "
                                              "and architectures), instead of the file's; a "
                                              "larger one extends a finished search")
    p.add_argument("--executor", default="local",
                   help="local (worker processes), inline (this process, one batch at a "
                        "time on every core: small studies, debugging) or ray (Ray tasks); "
                        "default local")
    p.add_argument("--address", help="with --executor ray: a running cluster (auto, "
                                     "ray://HOST:10001); default: a local Ray instance")
    p.add_argument("--workers", type=int, help="jobs at a time (default: one a core; with "
                                               "--address: the cluster's CPUs)")
    add_batch_option(p)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a setting of every trial, added to the file's [set] (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--sensitivity", metavar="READING.toml",
                   help="write the one-at-a-time study around this reading (a config layer "
                        "of [section] key = value, as best.toml): each [space] setting one "
                        "step down and one step up; with --write, and no search runs")
    p.add_argument("--runs", type=int, help="with --sensitivity: runs per cell and "
                                            "architecture (default 30)")
    p.add_argument("--first-seed", type=int,
                   help="with --sensitivity: the first seed (default: the first one the "
                        "calibration did not use)")
    p.add_argument("--write", metavar="STUDY.toml",
                   help="with --sensitivity: the study file to write (its stem is the "
                        "study's name)")
    p.add_argument("--list", action="store_true",
                   help="list the packaged calibrations, each with its description, and exit")
    p.set_defaults(func=cmd_calibrate)
