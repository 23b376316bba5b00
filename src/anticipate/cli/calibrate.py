"""The calibration search from the command line: ``anticipate calibrate FILE --out DIR``
(:mod:`anticipate.calibration`)."""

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


def _run(args: argparse.Namespace) -> int:
    """``calibrate FILE --out DIR``, under the lock of DIR (held by CalibrationRun)."""
    from anticipate.calibration import spec
    from anticipate.studies import executors

    check_count("--trials", args.trials, 1, spec.MAX_TRIALS)
    cal = spec.load_calibration(args.file, trials=args.trials, overrides=args.overrides)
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
                return interrupted(f"{run.done} of {cal.trials} trials finished, kept in "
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
    p.add_argument("--list", action="store_true",
                   help="list the packaged calibrations, each with its description, and exit")
    p.set_defaults(func=cmd_calibrate)
