"""Many-run studies from the command line: ``anticipate study`` (a grid of settings, many
seeds, on worker processes or a Ray cluster), ``study --list`` (the packaged studies) and
``study --replot``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from anticipate import files
from anticipate.cli.common import (
    UserError,
    add_batch_option,
    add_checkpoint_option,
    check_count,
    check_seconds,
    interrupted,
    lock_existing,
    resume_command,
)


def cmd_study(args: argparse.Namespace) -> int:
    if args.list:
        return _list(args)
    if args.replot:
        return _replot(args)
    if not args.file or not args.out:
        raise UserError("study needs FILE (a study file or a packaged study's name) and "
                        "--out DIR (or --list, or --replot DIR)")
    check_count("--workers", args.workers, 1)
    check_count("--batch", args.batch, 1)
    check_seconds("--checkpoint-seconds", args.checkpoint_seconds)
    try:
        with lock_existing(args.out, "study"):  # a second driver refuses before loading anything
            return _run(args)
    except KeyboardInterrupt:  # before the jobs (loading, compiling) or after them
        return interrupted(f"what is finished is kept in {args.out}", resume_command(args.argv))


def _run(args: argparse.Namespace) -> int:
    """``study FILE --out DIR``, under the lock of DIR (held by :class:`StudyRun`)."""
    from anticipate.studies import executors, runner, spec

    check_count("--runs", args.runs, 1, spec.MAX_RUNS)
    study = spec.load_study(args.file, runs=args.runs, overrides=args.overrides)
    try:
        ex = executors.get_executor(args.executor, args.workers, args.address)
        ex.log_dir = Path(args.out)  # Ray's own lines: DIR/ray.log, not the terminal
        ex.quiet = args.quiet  # --quiet: not even the line that names it
        with runner.StudyRun(study, args.out, ex, progress=not args.quiet,
                             batch=args.batch, checkpoint_s=args.checkpoint_seconds) as run:
            try:
                path = run.run()
            except KeyboardInterrupt:
                return interrupted(f"{run.done} of {run.total} jobs finished, kept in "
                                   f"{run.out / 'jobs'} (an unfinished job resumes from its "
                                   "checkpoint)", resume_command(args.argv))
            print(f"results -> {path}")
            try:
                written = run.summarize()
            except KeyboardInterrupt:
                return interrupted(f"every job finished and {path} is written; the summary "
                                   "and figures are written again when the study resumes",
                                   resume_command(args.argv))
    except executors.ExecutorError as e:
        raise UserError(str(e)) from None
    for p in written or ():
        print(p)
    return 0


def _list(args: argparse.Namespace) -> int:
    """``study --list``: each packaged study's name and its one-line description."""
    from anticipate.studies import spec

    if args.file or args.out or args.replot:
        raise UserError("--list shows the packaged studies; FILE, --out and --replot cannot go "
                        "with it")
    shipped = spec.packaged_studies()
    width = max(map(len, shipped), default=0)
    for name, path in shipped.items():
        print(f"{name:<{width}}  {spec.describe(path)}".rstrip())
    return 0


def _replot(args: argparse.Namespace) -> int:
    """``study --replot DIR``: the statistics and figures from DIR/results.csv alone."""
    from anticipate.studies import runner

    if args.file or args.out:
        raise UserError("--replot DIR redraws a finished study; FILE and --out cannot go "
                        "with it")
    d = Path(args.replot)
    if not (d / "results.csv").exists():  # one that is no regular file is refused when read
        raise files.RunError(f"{d} holds no finished study (no results.csv); allowed: the --out "
                             "of an `anticipate study` that ran to the end")
    written = runner.summarize(d)
    if written is None:
        raise UserError("--replot needs anticipate.studies.summary, which this build lacks")
    for p in written or ():
        print(p)
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add study to the subcommands ``sub`` of the ``anticipate`` parser."""
    p = sub.add_parser("study", help="many runs over a grid of settings, on this machine or a "
                                     "Ray cluster")
    p.add_argument("file", nargs="?", help="a study file (TOML), or the name of a packaged one "
                                           "(see --list), e.g. paper-100")
    p.add_argument("--out", help="study directory (rerunning the command resumes it)")
    p.add_argument("--executor", default="local",
                   help="local (worker processes), inline (this process, one batch at a "
                        "time on every core: small studies, debugging) or ray (Ray tasks); "
                        "default local")
    p.add_argument("--address", help="with --executor ray: a running cluster (auto, "
                                     "ray://HOST:10001); default: a local Ray instance")
    p.add_argument("--workers", type=int, help="jobs at a time (default: one a core; with "
                                               "--address: the cluster's CPUs)")
    p.add_argument("--runs", type=int, help="seeds 1..N per (cell, arch), instead of the file's")
    add_batch_option(p)
    add_checkpoint_option(p)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a setting of every cell, added to the file's [set] (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--list", action="store_true",
                   help="list the packaged studies, each with its description, and exit")
    # the statistics and figures: redraw them from DIR/results.csv alone
    p.add_argument("--replot", metavar="DIR",
                   help="redraw summary and figures of a finished study from its results.csv")
    p.set_defaults(func=cmd_study)
