"""Watching a life from the command line: ``anticipate monitor`` (every weight of a long
life, traced epochs replayed; paper §5) and ``anticipate animate`` (epochs as GIF or MP4).
"""

from __future__ import annotations

import argparse
import json
import sys

from anticipate import files
from anticipate.cli.common import (
    EXIT_INTERRUPTED,
    MAX_EPOCHS,
    UserError,
    check_champion,
    check_count,
    check_schedule,
    resume_command,
)


def _epoch_list(text: str, flag: str, epochs: int | None = None) -> list[int]:
    """A comma-separated list of epochs, each in [0, epochs - 1] (or >= 0 and below the most
    epochs of a life, without ``epochs``); a one-line UserError otherwise."""

    hi = (epochs if epochs is not None else MAX_EPOCHS) - 1
    allowed = f"comma-separated epochs in [0, {hi}]"
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise UserError(f"invalid value for {flag}: {text!r}; allowed: {allowed}")
    out = []
    for t in items:
        try:
            e = int(t)
        except ValueError:
            raise UserError(f"invalid value for {flag}: {t!r}; allowed: {allowed}") from None
        if not 0 <= e <= hi:
            raise UserError(f"invalid value for {flag}: {e}; allowed: {allowed}")
        out.append(e)
    return out


def cmd_monitor(args: argparse.Namespace) -> int:
    from anticipate.protocol import monitor
    from anticipate.protocol.runs import prepare_out

    check_count("--epochs", args.epochs, 1, MAX_EPOCHS)
    check_count("--every", args.every, 1, args.epochs)
    check_count("--seed", args.seed, 0)
    trace = _epoch_list(args.trace_epochs, "--trace-epochs", args.epochs) \
        if args.trace_epochs else []
    if len(set(trace)) > 20:
        raise UserError(f"invalid value for --trace-epochs: {len(set(trace))} epochs; "
                        "allowed: at most 20")
    champ = check_champion(args.champion, args.arch)
    check_schedule(args.schedule, "--schedule", args.epochs)
    out = prepare_out(args.out, monitor.MONITOR_FILES, args.force, "monitored life")
    ident = json.dumps({"champion": champ.config_hash, "genome": champ.genome.tolist(),
                        "epochs": args.epochs, "schedule": args.schedule, "seed": args.seed,
                        "learning": not args.frozen, "every": args.every, "trace": trace})
    marker = out / "monitor.json"
    if (marker.exists() and not args.force
            and files.read_input(marker, "monitored life's record").decode("utf-8", "replace")
            != ident):
        raise files.RunError(f"--out {out} holds another monitored life; choose another --out, "
                             "or pass --force to replace it")
    files.atomic_write_text(marker, ident)
    try:
        s = monitor.monitor(args.champion, args.epochs, args.schedule, out, seed=args.seed,
                            learning=not args.frozen, every=args.every, trace_epochs=trace,
                            progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"\ninterrupted: a monitored life is written at its end only; rerun: "
              f"{resume_command(args.argv)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    moved = max(s["blocks"], key=lambda b: s["blocks"][b]["final_drift_per_gene"])
    print(f"{s['architecture']}: {s['crashes']} crashes in {args.epochs} epochs "
          f"({args.schedule}); block {moved} drifted most -> {out}")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from anticipate.protocol import monitor
    from anticipate.viz import animation

    epochs = _epoch_list(args.epochs, "--epochs")
    if len(set(epochs)) > 10:
        raise UserError(f"invalid value for --epochs: {len(set(epochs))} epochs; allowed: at "
                        "most 10")
    check_count("--frames", args.frames, 1, 5000)
    check_count("--fps", args.fps, 1, 60)
    check_count("--seed", args.seed, 0)
    if args.walls not in ("dark", "white"):
        raise UserError(f"invalid value for --walls: {args.walls!r}; allowed: dark, white")
    try:
        animation.writer_for(args.out, args.fps)
    except animation.AnimateError as e:
        raise UserError(str(e)) from None
    check_champion(args.champion, args.arch)
    check_schedule(args.adapt, "--adapt")
    r = monitor.animate(args.champion, epochs, args.out, adapt=args.adapt, walls=args.walls,
                        max_frames=args.frames, fps=args.fps, seed=args.seed,
                        learning=not args.frozen, progress=not args.quiet)
    what = ", ".join(f"epoch {e} {o}" for e, o in r["outcomes"].items())
    print(f"{r['frames']} frames ({what}; walls {r['schedule']}) -> {r['out']}")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add monitor and animate to the subcommands ``sub`` of the ``anticipate`` parser."""
    p = sub.add_parser("monitor", help="every weight of a champion during a long life "
                                       "(paper §5)")
    p.add_argument("champion", help="champion.npz, or a run directory holding one")
    p.add_argument("--epochs", type=int, default=1000, help="epochs of life (default 1000)")
    p.add_argument("--schedule", default="alternate:10",
                   help="wall colours, as longrun's (default alternate:10, the paper's long life)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start draws and noise "
                                                       "(longrun's)")
    p.add_argument("--frozen", action="store_true", help="learning off (the frozen control)")
    p.add_argument("--every", type=int, default=1,
                   help="record the weights at the end of every K-th epoch (default 1)")
    p.add_argument("--trace-epochs", default="", metavar="E,E,...",
                   help="also record every step of these epochs, e.g. 0,100,500")
    p.add_argument("--arch", help="refuse a champion of another architecture")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="replace what --out holds")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_monitor)

    p = sub.add_parser("animate", help="a champion's epochs as a GIF or MP4")
    p.add_argument("champion", help="champion.npz, or a run directory holding one")
    p.add_argument("--epochs", default="0,100", metavar="E,E,...",
                   help="the epochs of the life to show (default 0,100)")
    p.add_argument("--adapt", default="white:100",
                   help="wall colours of the life (default white:100), then --walls")
    p.add_argument("--walls", default="dark",
                   help="walls after a fixed --adapt schedule: dark or white (default dark)")
    p.add_argument("--frames", type=int, default=300, help="at most this many frames "
                                                           "(default 300: every k-th step)")
    p.add_argument("--fps", type=int, default=15, help="frames a second (default 15)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start draws and noise")
    p.add_argument("--frozen", action="store_true", help="learning off")
    p.add_argument("--arch", help="refuse a champion of another architecture")
    p.add_argument("--out", required=True, help="FILE.gif (Pillow) or FILE.mp4 (ffmpeg)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_animate)
