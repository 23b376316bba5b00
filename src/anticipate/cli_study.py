"""The study commands of ``anticipate``: longrun, trajectories, reproduce, plot (SPEC §2)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_INTERRUPTED = 130


def _interrupted(what: str, how: str) -> int:
    print(f"\ninterrupted: {what}; resume with: {how}", file=sys.stderr)
    return EXIT_INTERRUPTED


def cmd_longrun(args: argparse.Namespace) -> int:
    from anticipate import study

    if args.epochs < 1:
        from anticipate.cli import UserError
        raise UserError(f"--epochs must be >= 1, got {args.epochs}")
    try:
        s = study.longrun(args.champion, args.epochs, args.schedule, args.out, seed=args.seed,
                          learning=not args.frozen, force=args.force, progress=not args.quiet)
    except KeyboardInterrupt:
        return _interrupted(f"the finished segments are in {args.out}/life.npz.partial.npz",
                            " ".join(["anticipate", *sys.argv[1:]]))
    print(f"{s['architecture']}: {s['crashes']} crashes, {s['targets']} targets in {args.epochs} "
          f"epochs ({args.schedule}); first crash at epoch {s['first_crash_epoch']} -> {args.out}")
    return 0


def cmd_trajectories(args: argparse.Namespace) -> int:
    from anticipate import plots, runs, study

    champ = runs.load_champion(args.champion)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    npz = out / "trajectories.npz"
    if npz.exists() and args.force:
        npz.unlink()
    t = study.trajectories(champ, args.starts, args.adapt, npz, seed=args.seed)
    paths = plots.plot_trajectories(study.trajectory_panels(t, args.adapt), out / "trajectories",
                                    title=f"{champ.arch} champion: the same {args.starts} start points")
    print(f"trajectories -> {npz}, {paths[0]}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from anticipate import study
    from anticipate.cli import UserError

    archs = [a.strip() for a in args.archs.split(",") if a.strip()]
    if args.scale not in study.SCALES:
        raise UserError(f"unknown scale {args.scale!r}; allowed: {', '.join(study.SCALES)}")
    if args.runs is not None and args.runs < 1:
        raise UserError(f"--runs must be >= 1, got {args.runs}")
    from anticipate import controllers
    for a in archs:
        if a not in controllers.REGISTRY:
            raise UserError(f"unknown architecture {a!r} in --archs; allowed: {', '.join(controllers.ARCHITECTURES)}")
    out = args.out or f"runs/{args.scale}"
    try:
        study.reproduce(out, study.SCALES[args.scale], archs, args.runs, args.overrides,
                        progress=not args.quiet)
    except KeyboardInterrupt:
        return _interrupted(f"finished work is kept in {out}",
                            f"anticipate reproduce --out {out} --scale {args.scale}")
    print(f"summary -> {Path(out) / 'summary.md'}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from anticipate import plots, runs, study

    d = Path(args.dir)
    if (d / "reproduce.json").exists():
        paths = study.plot_study(d)
    elif (d / "life.npz").exists():
        t = runs.load_npz(d / "life.npz", ("outcome", "step", "colour"), "long-life table")
        paths = plots.plot_lifetime_bars(t["outcome"][0], t["step"][0], t["colour"], d / "lifetime",
                                         title=f"long life ({t['schedule']})")
    elif (d / "trajectories.npz").exists():
        t = runs.load_npz(d / "trajectories.npz", ("traces_initial_dark",), "trajectories")
        paths = plots.plot_trajectories(study.trajectory_panels(t, str(t["adapt"])), d / "trajectories")
    else:
        raise runs.RunError(f"{d} holds nothing to plot (no reproduce.json, life.npz or trajectories.npz)")
    for p in paths:
        print(p)
    return 0


def add_commands(sub, add_config_args) -> None:
    p = sub.add_parser("longrun", help="a champion's long life (paper §2.3, §4.2)")
    p.add_argument("champion", help="champion.npz, or a run directory holding one")
    p.add_argument("--epochs", type=int, default=1000, help="epochs of life (default 1000)")
    p.add_argument("--schedule", default="alternate:10",
                   help="wall colours, e.g. alternate:10, white:100,dark:900, white:100,alternate:100")
    p.add_argument("--seed", type=int, default=0, help="seed of the start draws and noise")
    p.add_argument("--frozen", action="store_true", help="learning off: the genome's weights all life")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="replace another long life in --out")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_longrun)

    p = sub.add_parser("trajectories", help="trajectories before and after adaptation (Fig. 6)")
    p.add_argument("champion")
    p.add_argument("--starts", type=int, default=4, help="start points (default 4)")
    p.add_argument("--adapt", default="white:100", help="adaptation schedule (default white:100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--force", action="store_true", help="recompute")
    p.set_defaults(func=cmd_trajectories)

    p = sub.add_parser("reproduce", help="the paper's whole protocol (SPEC §2)")
    p.add_argument("--out", help="output directory (default runs/SCALE)")
    p.add_argument("--scale", default="paper", help="paper or quick")
    p.add_argument("--runs", type=int, help="runs per architecture (default: 11 paper, 2 quick)")
    p.add_argument("--archs", default="autoteaching,aaa,reactive",
                   help="comma-separated architectures (default autoteaching,aaa,reactive)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting of every evolution run")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("plot", help="redraw the figures from stored tables")
    p.add_argument("dir", help="a reproduce, longrun or trajectories output directory")
    p.set_defaults(func=cmd_plot)
