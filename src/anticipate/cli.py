"""The ``anticipate`` command.

    anticipate config show [--preset P] [--config FILE] [--set k=v ...]
    anticipate evolve --arch A --seed S --out DIR [--preset P] [--config FILE] [--set k=v ...]
    anticipate evolve --resume DIR
    anticipate longrun CHAMPION --epochs N --schedule S [--seed K] --out DIR
    anticipate trajectories CHAMPION --starts K --adapt white:100 --out DIR
    anticipate reproduce [--out DIR] [--scale paper|quick] [--runs 11] [--archs ...]
    anticipate plot DIR
    anticipate bench [--arch A] [--robots N] [--steps T] [--json]

A mistake a user can make (bad value, bad file, bad directory) prints one line
``error: ...`` and exits with code 2 (``--debug`` shows the traceback); Ctrl-C exits 130
after saying how to resume.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from anticipate import config as config_mod

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class UserError(Exception):
    """Raised for problems the user can fix; printed as one line."""


def _user_errors() -> tuple[type[BaseException], ...]:
    from anticipate.runs import RunError
    from anticipate.sensors import SampleFileError

    errs: list[type[BaseException]] = [UserError, config_mod.ConfigError, RunError, SampleFileError]
    try:
        from anticipate.schedule import ScheduleError
        errs.append(ScheduleError)
    except ImportError:  # pragma: no cover
        pass
    return tuple(errs)


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default=None, help="named preset: paper, nolfi1997, quick")
    p.add_argument("--config", default=None, metavar="FILE", help="a TOML file of settings")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. --set evolution.generations=50 (repeatable)")


def _load(args: argparse.Namespace, extra: list[str] = ()) -> config_mod.Config:
    return config_mod.load_config(args.preset or "paper", args.config, [*args.overrides, *extra])


# ----------------------------------------------------------------------------- commands

def cmd_config_show(args: argparse.Namespace) -> int:
    print(config_mod.to_toml(_load(args)), end="")
    return 0


def _check_arch(arch: str) -> str:
    from anticipate import controllers
    if arch not in controllers.REGISTRY:
        raise UserError(f"unknown architecture {arch!r}; allowed: {', '.join(controllers.ARCHITECTURES)}")
    return arch


def cmd_evolve(args: argparse.Namespace) -> int:
    from anticipate import experiments, runs

    if args.resume:
        out = Path(args.resume)
        cfg = runs.stored_config(out)
        resume = True
    else:
        if not args.out:
            raise UserError("evolve needs --out DIR (or --resume DIR)")
        extra = []
        if args.arch:
            extra.append(f"controller.arch={_check_arch(args.arch)}")
        if args.seed is not None:
            extra.append(f"run.seed={args.seed}")
        if args.threads is not None:
            extra.append(f"run.threads={args.threads}")
        cfg = _load(args, extra)
        out = Path(args.out)
        resume = False
    try:
        res = experiments.evolve(cfg, out, resume=resume, force=args.force, progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"\ninterrupted: the last completed generation is in {out}/checkpoint.npz; "
              f"resume with: anticipate evolve --resume {out}", file=sys.stderr)
        return EXIT_INTERRUPTED
    c = res.champion
    print(f"champion: {c.arch} seed {c.seed}, re-evaluation {cfg.evolution.champion_by} "
          f"{c.score:.1f} over {len(c.scores)} lives -> {out / 'champion.npz'}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from anticipate import controllers, lifetime
    from anticipate.rng import life_keys

    archs = [args.arch] if args.arch else list(controllers.ARCHITECTURES)
    results = []
    for arch in archs:
        ctrl = controllers.get(_check_arch(arch))
        params = lifetime.KernelParams(epoch_steps=args.steps, noise_sigma=0.03,
                                       learning_rate=0.1 if ctrl.learns else 0.0)
        genomes = np.random.default_rng(0).uniform(-1, 1, (args.robots, ctrl.n_genes))
        colours = np.zeros((1, 1), np.int8)
        t0 = time.perf_counter()
        lifetime.run_lives(ctrl, genomes[:2], colours, life_keys(0, 2), life_keys(1, 2), params,
                           threads=args.threads or 0)
        compile_s = time.perf_counter() - t0
        rates = []
        for rep in range(args.repeats):
            sk, nk = life_keys((rep, 1), args.robots), life_keys((rep, 2), args.robots)
            t0 = time.perf_counter()
            res = lifetime.run_lives(ctrl, genomes, colours, sk, nk, params, threads=args.threads or 0)
            rates.append(res.robot_steps / (time.perf_counter() - t0))
        r = {"arch": arch, "robots": args.robots, "steps": args.steps,
             "robot_steps_per_s": float(np.median(rates)), "compile_s": round(compile_s, 3)}
        results.append(r)
        if not args.json:
            print(f"{arch:13s} {r['robot_steps_per_s'] / 1e6:7.2f} M robot-steps/s "
                  f"(median of {args.repeats}; first call incl. compile/load {compile_s:.1f} s)")
    if args.json:
        for r in results:
            print(json.dumps(r))
    return 0


# ----------------------------------------------------------------------------- parser

def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="anticipate", description=__doc__.split("\n\n")[0])
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("config", help="show the resolved configuration")
    csub = p.add_subparsers(dest="config_command", required=True)
    ps = csub.add_parser("show", help="print the resolved config as TOML")
    _add_config_args(ps)
    ps.set_defaults(func=cmd_config_show)

    p = sub.add_parser("evolve", help="evolve one controller (paper §2.1)")
    p.add_argument("--arch", help="reactive, autoteaching or aaa (default: the config's)")
    p.add_argument("--seed", type=int, help="run seed (default: the config's)")
    p.add_argument("--out", help="run directory")
    p.add_argument("--resume", metavar="DIR", help="continue a stopped run from its checkpoint")
    p.add_argument("--force", action="store_true", help="overwrite a different run in --out")
    p.add_argument("--threads", type=int, help="threads (0 = all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    _add_config_args(p)
    p.set_defaults(func=cmd_evolve)

    p = sub.add_parser("bench", help="time the compiled lifetime kernel")
    p.add_argument("--arch", help="one architecture (default: all)")
    p.add_argument("--robots", type=int, default=10_000, help="lives (default 10000)")
    p.add_argument("--steps", type=int, default=500, help="steps per life (default 500)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats (median)")
    p.add_argument("--threads", type=int, default=0, help="threads (0 = all cores)")
    p.add_argument("--json", action="store_true", help="one JSON line per architecture")
    p.set_defaults(func=cmd_bench)

    try:
        from anticipate import cli_study
        cli_study.add_commands(sub, _add_config_args)
    except ImportError:  # the study commands are optional while they are being built
        pass
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except _user_errors() as e:
        if args.debug:
            raise
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
