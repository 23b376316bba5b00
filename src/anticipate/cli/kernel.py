"""The kernel from the command line: ``anticipate compile`` (the variants runs need, compiled
up front in parallel) and ``anticipate bench`` (its throughput).
"""

from __future__ import annotations

import argparse
import json

from anticipate.cli.common import (
    UserError,
    check_arch,
    check_count,
)


def cmd_bench(args: argparse.Namespace) -> int:
    import numpy as np

    from anticipate import controllers, kernel, tasks
    from anticipate.config import ControllerConfig
    from anticipate.sim.rng import MAX_STEPS

    check_count("--robots", args.robots, 1)
    check_count("--steps", args.steps, 1, MAX_STEPS - 1)
    check_count("--repeats", args.repeats, 1)
    check_count("--threads", args.threads, 0)
    archs = [args.arch] if args.arch else list(controllers.ARCHITECTURES)
    kinds = _list_arg(args.task, "--task", list(tasks.names()))
    results = []
    for arch in archs:
        ctrl = controllers.get(check_arch(arch))
        for kind in kinds:
            # every task at its config defaults (tasks' settings: KernelParams' defaults)
            params = kernel.KernelParams(
                epoch_steps=args.steps, noise_sigma=0.03,
                learning_rate=ControllerConfig(arch=ctrl.name).learning_rate,
                precision=args.precision, task=kind)
            genomes = np.random.default_rng(0).uniform(-1, 1, (args.robots, ctrl.n_genes))
            compile_s, rates, _ = kernel.throughput(ctrl, genomes, params, args.repeats,
                                                      threads=args.threads or 0)
            r = {"arch": arch, "task": kind, "robots": args.robots, "steps": args.steps,
                 "robot_steps_per_s": float(np.median(rates)), "compile_s": round(compile_s, 3),
                 "precision": args.precision}
            results.append(r)
            if not args.json:
                print(f"{arch:13s} {kind:9s} {r['robot_steps_per_s'] / 1e6:7.2f} M robot-steps/s"
                      f" (median of {args.repeats}; first call incl. compile/load "
                      f"{compile_s:.1f} s)")
    if args.json:
        for r in results:
            print(json.dumps(r))
    return 0


def cmd_compile(args: argparse.Namespace) -> int:
    import time

    from anticipate import controllers, kernel, tasks
    from anticipate.kernel import PRECISIONS
    from anticipate.sim.sensing import MODELS

    archs = _list_arg(args.archs, "--archs", list(controllers.ARCHITECTURES), check_arch)
    precisions = _list_arg(args.precision, "--precision", list(PRECISIONS))
    models = _list_arg(args.models, "--models", list(MODELS))
    kinds = _list_arg(args.tasks, "--tasks", list(tasks.names()))
    check_count("--jobs", args.jobs, 0)

    def progress(c, done: int, total: int) -> None:
        if not args.json:
            what = "cached" if c.cached else f"compiled in {c.seconds:.1f} s"
            print(f"[{done}/{total}] {c.variant.label}: {what}", flush=True)

    t0 = time.perf_counter()
    try:
        done = kernel.compile_variants(kernel.variants(archs, precisions, models, kinds),
                                          args.jobs or 0, progress)
    except kernel.CompileError as e:
        raise UserError(str(e)) from None
    total = time.perf_counter() - t0
    n_new = sum(not c.cached for c in done)
    if args.json:
        print(json.dumps({"compile_s": round(total, 3), "kernels": [c.as_dict() for c in done]}))
    else:
        print(f"{n_new} kernel variant(s) compiled, {len(done) - n_new} cached, in {total:.1f} s")
    return 0


def _list_arg(text: str | None, flag: str, allowed: list[str], check=None) -> list[str]:
    """A comma-separated list option; each item must be one of ``allowed``."""
    if not text:
        return allowed[:1] if flag != "--archs" else allowed
    items = [t.strip() for t in text.split(",") if t.strip()]
    for t in items:
        if check is not None:
            check(t, flag)
        elif t not in allowed:
            raise UserError(f"invalid value for {flag}: {t!r}; allowed: {', '.join(allowed)} "
                            "(comma-separated)")
    if not items:
        raise UserError(f"invalid value for {flag}: {text!r}; allowed: {', '.join(allowed)}")
    return items


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add compile and bench to the subcommands ``sub`` of the ``anticipate`` parser."""
    p = sub.add_parser("compile", help="compile the kernel variants runs need, in parallel")
    p.add_argument("--archs", help="comma-separated architectures (default: all registered)")
    p.add_argument("--precision", help="comma-separated: float32,float64 (default float32)")
    p.add_argument("--models", help="comma-separated sensor models: curve,table (default curve)")
    p.add_argument("--tasks", help="comma-separated tasks (task.kind): target,area,tracking "
                   "(default target)")
    p.add_argument("--jobs", type=int, default=0, help="child processes at a time (0: one a core)")
    p.add_argument("--json", action="store_true", help="last line: {compile_s, kernels}")
    p.set_defaults(func=cmd_compile)

    p = sub.add_parser("bench", help="time the compiled lifetime kernel")
    p.add_argument("--arch", help="one architecture (default: all)")
    p.add_argument("--task", help="comma-separated tasks (task.kind) to time, each at its "
                   "defaults: target,area,... (default target)")
    p.add_argument("--robots", type=int, default=10_000, help="lives (default 10000)")
    p.add_argument("--steps", type=int, default=500, help="steps per life (default 500)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats (median)")
    p.add_argument("--threads", type=int, default=0, help="threads (0 = all cores)")
    p.add_argument("--precision", default="float32", choices=("float32", "float64"),
                   help="floating-point type of the kernel (run.precision; default float32)")
    p.add_argument("--json", action="store_true", help="one JSON line per architecture")
    p.set_defaults(func=cmd_bench)

