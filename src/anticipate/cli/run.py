"""One run and the paper's protocol from the command line: config, evolve, longrun,
trajectories, reproduce, plot (paper §2, docs/protocol.md).

Every value and file is checked before any work starts (a bad one is a one-line ``error:``,
exit 2). An output directory is accepted when it is new, empty, or holds this command's own
earlier output (rerunning the same command resumes it); anything else needs ``--force``.
Ctrl-C (or SIGTERM) keeps what is finished and prints the command that resumes.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from anticipate import files
from anticipate.cli.common import (
    EXIT_INTERRUPTED,
    MAX_EPOCHS,
    UserError,
    add_checkpoint_option,
    add_config_args,
    check_arch,
    check_champion,
    check_count,
    check_schedule,
    check_seconds,
    interrupted,
    load_config_args,
    lock_existing,
    resume_command,
)


def cmd_config_show(args: argparse.Namespace) -> int:
    from anticipate.config import PRESET_DOCS, to_toml

    if args.presets:
        for name, doc in PRESET_DOCS.items():
            print(f"{name:12s} {doc}")
        return 0
    print(to_toml(load_config_args(args)), end="")
    return 0


def cmd_evolve(args: argparse.Namespace) -> int:
    flag = "--resume" if args.resume else "--out"
    try:
        with lock_existing(args.resume or args.out, "evolve", flag):  # before anything loads
            return _evolve(args, flag)
    except KeyboardInterrupt:  # before the evolution, or after it: nothing lost either way
        out = args.resume or args.out
        state = (_evolve_state(Path(out), None, args.argv) if out else
                 f"nothing was written yet; resume with: {resume_command(args.argv)}")
        print(f"\ninterrupted: {state}", file=sys.stderr)
        return EXIT_INTERRUPTED


def _evolve(args: argparse.Namespace, flag: str) -> int:
    from anticipate import config as config_mod
    from anticipate import kernel
    from anticipate.protocol import experiments, runs

    check_seconds("--checkpoint-seconds", args.checkpoint_seconds)
    if args.resume:
        given = [f for f, v in (("--arch", args.arch), ("--seed", args.seed), ("--out", args.out),
                                ("--preset", args.preset), ("--config", args.config),
                                ("--force", args.force or None))
                 if v is not None] + (["--set"] if args.overrides else [])
        if given:
            raise UserError(f"--resume DIR continues the run stored in DIR; {', '.join(given)} "
                            "cannot change it (allowed with --resume: --quiet, --threads, "
                            "--checkpoint-seconds)")
        out = Path(args.resume)
        cfg = runs.stored_config(out)
        if args.threads is not None:  # changes no result: not part of the run's identity
            cfg = config_mod.with_overrides(cfg, {"run.threads": args.threads},
                                            source=f"--threads {args.threads}")
        resume = True
    else:
        if not args.out:
            raise UserError("evolve needs --out DIR (or --resume DIR)")
        cfg = load_config_args(args)
        flags = {}
        if args.arch:
            flags["controller.arch"] = ("--arch", check_arch(args.arch))
        if args.seed is not None:
            flags["run.seed"] = ("--seed", args.seed)
        if args.threads is not None:
            flags["run.threads"] = ("--threads", args.threads)
        for key, (flag, value) in flags.items():
            try:
                cfg = config_mod.with_overrides(cfg, {key: value}, source=f"{flag} {value}")
            except config_mod.ConfigError as e:
                raise e.located(f"{flag} {value}") from None
        out = Path(args.out)
        resume = False
    kernel.check_data_files(cfg)  # a bad sensors.table_file fails before the directory is made
    with files.hold_lock(runs.make_run_dir(out), "evolve", flag=flag):
        try:
            res = experiments.evolve(cfg, out, resume=resume, force=args.force,
                                     progress=not args.quiet,
                                     checkpoint_s=args.checkpoint_seconds)
        except KeyboardInterrupt:
            print(f"\ninterrupted: {_evolve_state(out, cfg.evolution.generations, args.argv)}",
                  file=sys.stderr)
            return EXIT_INTERRUPTED
    c = res.champion
    print(f"champion: {c.arch} seed {c.seed}, re-evaluation {cfg.evolution.champion_by} "
          f"{c.score:.1f} over {len(c.scores)} lives -> {out / 'champion.npz'}")
    return 0


def _evolve_state(out: Path, generations: int | None, argv: list[str]) -> str:
    """What an interrupted evolve left on disk, and how to go on (``argv``: the command
    line, which resumes it while nothing is written)."""

    if not (out / "config.toml").exists():
        return f"nothing was written yet; resume with: {resume_command(argv)}"
    resume = f"resume with: {resume_command(['evolve', '--resume', str(out)])}"
    ckpt = out / "checkpoint.npz"
    if not ckpt.exists():
        return f"no generation was completed yet; {resume}"
    try:
        done = int(files.load_npz(ckpt, ("es_generation",), "checkpoint")["es_generation"])
    except files.RunError:
        done = None
    if done is None:
        what = "the last completed generation"
    else:
        what = f"{done} of {generations} generations" if generations else f"{done} generations"
    if done == generations:
        what += " (the final re-evaluation was not finished)"
    return f"{what} are in {ckpt}; {resume}"


#: what a long life writes in its --out (removed by ``longrun --force``)
LONGRUN_FILES = ("longrun.json", "life.npz", "life.npz.partial.npz", "life.csv", "summary.json")


def cmd_longrun(args: argparse.Namespace) -> int:
    try:
        return _longrun(args)
    except KeyboardInterrupt:  # before the long life (loading the champion) or after it
        out = Path(args.out)
        state = _longrun_state(out, args.epochs) if out.is_dir() else "nothing was written yet"
        return interrupted(state, resume_command(args.argv))


def _longrun(args: argparse.Namespace) -> int:
    from anticipate.protocol import longlife

    check_count("--epochs", args.epochs, 1, MAX_EPOCHS)
    check_count("--seed", args.seed, 0)
    check_champion(args.champion, args.arch)
    check_schedule(args.schedule, "--schedule", args.epochs)
    from anticipate.protocol.runs import prepare_out

    out = prepare_out(args.out, LONGRUN_FILES, args.force, "long life")
    if args.force:  # start over, whatever --out holds of a long life
        for name in LONGRUN_FILES:
            (out / name).unlink(missing_ok=True)
    _remove_stale_partials(out)
    for name in ("life.npz", "life.npz.partial.npz"):  # damaged on disk: say how to recover
        if (out / name).exists():
            try:
                files.load_npz(out / name, ("outcome",), "long-life table")
            except files.RunError as e:
                raise files.RunError(f"{str(e).split('; rerun or resume')[0]}; pass --force to "
                                     "compute the long life again") from None
    try:
        s = longlife.longrun(args.champion, args.epochs, args.schedule, out, seed=args.seed,
                          learning=not args.frozen, force=args.force, progress=not args.quiet)
    except KeyboardInterrupt:
        return interrupted(_longrun_state(out, args.epochs), resume_command(args.argv))
    scored = (f"{s['targets']} targets" if "mean_epoch_score" not in s
              else f"mean epoch score {s['mean_epoch_score']:.1f} ({s['task']})")
    print(f"{s['architecture']}: {s['crashes']} crashes, {scored} in {args.epochs} "
          f"epochs ({args.schedule}); first crash at epoch {s['first_crash_epoch']} -> {out}")
    return 0


def _longrun_state(out: Path, epochs: int) -> str:

    if (out / "life.npz").exists():
        return f"the whole life is in {out / 'life.npz'} (its tables were not all written)"
    partial = out / "life.npz.partial.npz"
    if not partial.exists():
        return "no segment of the life was finished yet"
    try:
        done = int(files.load_npz(partial, ("done",), "partial long life")["done"])
    except files.RunError:
        return f"the finished segments are in {partial}"
    return f"{done} of {epochs} epochs are in {partial}"


def cmd_trajectories(args: argparse.Namespace) -> int:
    from anticipate.protocol import longlife
    from anticipate.viz import plots

    check_count("--starts", args.starts, 1, 200)
    check_count("--seed", args.seed, 0)
    champ = check_champion(args.champion, args.arch)
    sched = check_schedule(args.adapt, "--adapt")
    if sched.covered_epochs is None:
        raise UserError(f"--adapt {args.adapt!r} must be a fixed number of epochs, e.g. white:100 "
                        "(no open-ended alternate)")
    from anticipate.protocol.runs import prepare_out

    out = prepare_out(args.out, ("trajectories.json", "trajectories.npz"), args.force,
                      "trajectories")
    npz, marker = out / "trajectories.npz", out / "trajectories.json"
    ident = json.dumps({"champion": champ.config_hash, "genome": champ.genome.tolist(),
                        "starts": args.starts, "adapt": args.adapt, "seed": args.seed})
    if npz.exists() and (not marker.exists() or files.read_input(
            marker, "trajectories' record").decode("utf-8", "replace") != ident):
        if not args.force:
            raise files.RunError(f"--out {out} holds trajectories of another champion or other "
                                 "settings; choose another --out, or pass --force to replace them")
        npz.unlink()
    elif npz.exists() and args.force:
        npz.unlink()
    files.atomic_write_text(marker, ident)
    t = longlife.trajectories(champ, args.starts, args.adapt, npz, seed=args.seed)
    moving = champ.config.task.kind == "tracking"
    paths = plots.plot_trajectories(
        longlife.trajectory_panels(t, args.adapt, moving), out / "trajectories",
        title=f"{champ.arch} champion: the same {args.starts} start points",
        object_radius=champ.config.task.object_radius)
    print(f"trajectories -> {npz}, {paths[0]}")
    return 0


#: what a reproduction writes in its --out (removed by ``reproduce --force``)
REPRODUCE_PARTS = ("reproduce.json", "summary.md", "summary.csv", "evolve", "longlife", "frozen",
                   "extended", "scenarios", "trajectories", "figures")


def cmd_reproduce(args: argparse.Namespace) -> int:
    out = args.out or f"runs/{args.scale}"
    try:
        with lock_existing(out, "reproduce"):  # before anything loads
            return _reproduce(args)
    except KeyboardInterrupt:  # outside the protocol's phases (loading, the last cleanup)
        return interrupted(f"what is finished is kept in {out}", resume_command(args.argv))


def _reproduce(args: argparse.Namespace) -> int:
    from anticipate import config as config_mod
    from anticipate import controllers, kernel
    from anticipate.protocol import reproduce, runs

    archs = [a.strip() for a in args.archs.split(",") if a.strip()]
    if not archs:
        raise UserError(f"--archs {args.archs!r} names no architecture; allowed: a comma-separated "
                        f"list of {', '.join(controllers.ARCHITECTURES)}")
    if args.scale not in reproduce.SCALES:
        raise UserError(f"unknown scale {args.scale!r} in --scale; "
                        f"allowed: {', '.join(reproduce.SCALES)}")
    check_count("--runs", args.runs, 1, 10_000)
    check_seconds("--checkpoint-seconds", args.checkpoint_seconds)
    for a in archs:
        check_arch(a, "--archs")
    scale = reproduce.SCALES[args.scale]
    n_runs = args.runs or scale.runs
    # every run's config, and its sensor table, before any work
    config_mod.load_config(scale.preset, overrides=args.overrides)  # the --set items as given
    configs = {}
    for a in archs:
        for seed in range(1, n_runs + 1):
            configs[a, seed] = reproduce.run_config(scale, args.overrides, a, seed)
    kernel.check_data_files(next(iter(configs.values())))
    out = Path(args.out or f"runs/{args.scale}")
    with files.hold_lock(runs.make_out(out), "reproduce"):  # before --force deletes anything
        if args.force:
            for name in REPRODUCE_PARTS:
                p = out / name
                if p.is_dir():
                    shutil.rmtree(p)
                else:
                    p.unlink(missing_ok=True)
        out = runs.prepare_out(out, REPRODUCE_PARTS, args.force, "reproduction", recursive=True)
        # champions already there must be those this reproduction would evolve
        for (a, seed), cfg in configs.items():
            d = out / "evolve" / a / f"seed{seed:02d}"
            if (d / "champion.npz").exists():
                runs.load_champion(d, arch=a, config=cfg)
        try:
            reproduce.reproduce(out, scale, archs, args.runs, args.overrides,
                                progress=not args.quiet, checkpoint_s=args.checkpoint_seconds)
        except KeyboardInterrupt:
            return interrupted(f"finished runs, lives and tables are kept in {out} (each "
                               "evolution run has its checkpoint.npz, each long life its "
                               ".partial.npz)", resume_command(args.argv))
        _remove_stale_partials(out, recursive=True)
    print(f"summary -> {out / 'summary.md'}")
    return 0


def _remove_stale_partials(d: Path, recursive: bool = False) -> None:
    """A ``X.npz.partial.npz`` beside a finished ``X.npz`` is left by a kill between the two
    writes at the end of a long life; the finished table is the one that counts."""
    for p in (d.rglob("*.npz.partial.npz") if recursive else d.glob("*.npz.partial.npz")):
        if p.with_name(p.name[: -len(".partial.npz")]).exists():
            p.unlink(missing_ok=True)


def cmd_plot(args: argparse.Namespace) -> int:
    from anticipate.protocol import longlife, reproduce
    from anticipate.viz import plots

    d = Path(args.dir)
    if not d.exists():
        raise files.RunError(f"{d} does not exist; allowed: a reproduce, longrun or trajectories "
                             "output directory")
    if not d.is_dir():
        raise files.RunError(f"{d} is not a directory; allowed: a reproduce, longrun or "
                             "trajectories output directory")
    if (d / "reproduce.json").exists():
        paths = reproduce.plot_study(d, workers=reproduce.FIGURE_WORKERS)
    elif (d / "life.npz").exists():
        t = files.load_npz(d / "life.npz", ("outcome", "step", "colour", "schedule"),
                           "long-life table")
        paths = plots.plot_lifetime_bars(t["outcome"][0], t["step"][0], t["colour"], d / "lifetime",
                                         title=f"long life ({t['schedule']})")
    elif (d / "trajectories.npz").exists():
        t = files.load_npz(d / "trajectories.npz", ("traces_initial_dark", "adapt"), "trajectories")
        paths = plots.plot_trajectories(longlife.trajectory_panels(t, str(t["adapt"])),
                                        d / "trajectories")
    else:
        raise files.RunError(f"{d} holds nothing to plot (no reproduce.json, life.npz or "
                             "trajectories.npz); allowed: a reproduce, longrun or trajectories "
                             "output directory")
    for p in paths:
        print(p)
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add config, evolve, longrun, trajectories, reproduce and plot to the subcommands
    ``sub`` of the ``anticipate`` parser."""
    p = sub.add_parser("config", help="show the resolved configuration")
    csub = p.add_subparsers(dest="config_command", required=True)
    ps = csub.add_parser("show", help="print the resolved config as TOML")
    add_config_args(ps)
    ps.add_argument("--presets", action="store_true", help="list the registered presets")
    ps.set_defaults(func=cmd_config_show)

    p = sub.add_parser("evolve", help="evolve one controller (paper §2.1)")
    p.add_argument("--arch", help="reactive, autoteaching or aaa (default: the config's)")
    p.add_argument("--seed", type=int, help="run seed (default: the config's)")
    p.add_argument("--out", help="run directory")
    p.add_argument("--resume", metavar="DIR", help="continue a stopped run from its checkpoint")
    p.add_argument("--force", action="store_true", help="overwrite a different run in --out")
    p.add_argument("--threads", type=int, help="threads (0 = all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    add_checkpoint_option(p)
    add_config_args(p)
    p.set_defaults(func=cmd_evolve)

    p = sub.add_parser("longrun", help="a champion's long life (paper §2.3, §4.2)")
    p.add_argument("champion", help="champion.npz, or a run directory holding one")
    p.add_argument("--epochs", type=int, default=1000, help="epochs of life (default 1000)")
    p.add_argument("--schedule", default="alternate:10",
                   help="wall colours, e.g. alternate:10, white:100,dark:900, "
                        "white:100,alternate:100")
    p.add_argument("--seed", type=int, default=0, help="seed of the start draws and noise")
    p.add_argument("--frozen", action="store_true",
                   help="learning off: the genome's weights all life")
    p.add_argument("--arch", help="refuse a champion of another architecture")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--force", action="store_true",
                   help="start over: replace the long life --out holds")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_longrun)

    p = sub.add_parser("trajectories", help="trajectories before and after adaptation (Fig. 6)")
    p.add_argument("champion")
    p.add_argument("--starts", type=int, default=4, help="start points (default 4)")
    p.add_argument("--adapt", default="white:100", help="adaptation schedule (default white:100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--arch", help="refuse a champion of another architecture")
    p.add_argument("--out", required=True)
    p.add_argument("--force", action="store_true", help="recompute, replacing what --out holds")
    p.set_defaults(func=cmd_trajectories)

    p = sub.add_parser("reproduce", help="the paper's whole protocol, end to end")
    p.add_argument("--out", help="output directory (default runs/SCALE)")
    p.add_argument("--scale", default="paper", help="paper or quick")
    p.add_argument("--runs", type=int, help="runs per architecture (default: 11 paper, 2 quick)")
    p.add_argument("--archs", default="autoteaching,aaa,reactive",
                   help="comma-separated architectures (default autoteaching,aaa,reactive)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting of every evolution run")
    p.add_argument("--force", action="store_true",
                   help="start over: delete the reproduction already in --out")
    p.add_argument("--quiet", action="store_true")
    add_checkpoint_option(p)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("plot", help="redraw the figures from stored tables")
    p.add_argument("dir", help="a reproduce, longrun or trajectories output directory")
    p.set_defaults(func=cmd_plot)
