"""The whole protocol of SPEC §2 for several architectures, resumable, and its figures.

- :func:`reproduce`: evolve every (architecture, seed), pick the champions, live their long
  lives, frozen controls, adaptation scenarios and trajectories, then :func:`plot_study` and
  the summary beside the paper's numbers.
- :data:`SCALES`: the named budgets (``paper``, ``quick``, ``smoke``).
"""

from __future__ import annotations

import json
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import config as config_mod
from anticipate import controllers, kernel
from anticipate.protocol import runs, stats
from anticipate.protocol.experiments import (
    evolve_batch,
)
from anticipate.protocol.longlife import (
    LongLife,
    continued,
    life_summary,
    long_lives,
    long_lives_batch,
    trajectories,
    trajectory_panels,
)


@dataclass(frozen=True)
class Scale:
    """How big a reproduction is (SPEC §2)."""

    name: str
    preset: str           # the config preset evolution runs with
    runs: int             # independent runs per architecture (paper: 11)
    long_epochs: int      # long life, switching colour every `switch` epochs (paper: 1000)
    extended_epochs: int  # for champions that never crash (paper: 50,000)
    switch: int           # epochs between colour changes in the long life (paper: 10)
    phase: int            # epochs of the adaptation phases (paper: 100)
    scenario_epochs: int  # length of the adaptation scenarios (paper: 1000)
    starts: int           # trajectory start points (Fig. 6)
    window: int           # crash-rate window for Fig. 5 (epochs)


SCALES = {
    "paper": Scale("paper", "paper", 11, 1000, 50_000, 10, 100, 1000, 4, 50),
    "quick": Scale("quick", "quick", 2, 100, 400, 10, 20, 100, 3, 10),
}


def scenarios(scale: Scale) -> dict[str, str]:
    """The adaptation scenarios of paper §4.3 (Fig. 5) and the reverse one (SPEC §2.3)."""
    p = scale.phase
    return {
        "white_then_dark": f"white:{p},dark:{scale.scenario_epochs - p}",
        "white_then_alternate": f"white:{p},alternate:{p}",
        "dark_then_alternate": f"dark:{p},alternate:{p}",
    }


def run_config(scale: Scale, overrides: list[str], arch: str, seed: int) -> config_mod.Config:
    """The config of one evolution run of a reproduction: the scale's preset, the ``--set``
    items, then the run's architecture and seed."""
    return config_mod.load_config(scale.preset, overrides=[
        *overrides, f"controller.arch={arch}", f"run.seed={seed}"])


def reproduce(out: str | Path, scale: Scale, archs: list[str], n_runs: int | None = None,
              overrides: list[str] = (), progress: bool = True) -> Path:
    """SPEC §2 end to end into ``out``; rerunning skips what is finished.  It holds the lock
    of ``out`` meanwhile (:func:`~anticipate.files.hold_lock`): a second reproduction there
    refuses at once."""
    out = runs.make_out(out)
    with runs.hold_lock(out, "reproduce"):
        return _reproduce(out, scale, archs, n_runs, overrides, progress)


def _reproduce(out: Path, scale: Scale, archs: list[str], n_runs: int | None,
               overrides: list[str], progress: bool) -> Path:
    n_runs = n_runs or scale.runs
    for a in archs:
        controllers.get(a)
    base = config_mod.load_config(scale.preset, overrides=list(overrides))
    plan = {"scale": scale.__dict__, "archs": archs, "runs": n_runs, "overrides": list(overrides),
            "config_hash": config_mod.config_hash(base)}
    plan_path = out / "reproduce.json"
    if plan_path.exists() and json.loads(plan_path.read_text()) != plan:
        raise runs.RunError(f"{out} holds a reproduction with other settings "
                            f"({plan_path}); choose another --out")
    runs.atomic_write_text(plan_path, json.dumps(plan, indent=1) + "\n")
    t0 = time.perf_counter()
    adaptive = [a for a in archs if controllers.get(a).learns]
    # one overall count of the protocol's steps: evolutions, long lives (+ frozen, + extended),
    # scenarios, figures
    total = (len(archs) * (n_runs + 3) + len(adaptive) * (1 + len(scenarios(scale))) + 1)
    step = [0]

    def say(message: str, counts: bool = True) -> None:
        if counts:
            step[0] += 1
        if progress:
            print(f"[{step[0]}/{total} | {time.perf_counter() - t0:6.1f} s] {message}",
                  file=sys.stderr, flush=True)

    # 0. every kernel variant the protocol needs, compiled up front in parallel
    meter = _PhaseMeter()
    with meter.phase("compile"):
        say(f"compile the kernels of {', '.join(archs)} (cached after the first time)",
            counts=False)
        kernel.compile_variants(kernel.variants(archs, [base.run.precision],
                                                      [base.sensors.model], [base.task.kind]))
    # 1. evolve every (arch, seed): the unfinished runs of an architecture in lockstep, one
    # kernel call a generation (byte-identical to evolving each alone); each resumes on its own
    champions: dict[str, list[runs.Champion]] = {}
    with meter.phase("evolve"):
        for a in archs:
            cfgs = [run_config(scale, list(overrides), a, seed) for seed in range(1, n_runs + 1)]
            dirs = [out / "evolve" / a / f"seed{seed:02d}" for seed in range(1, n_runs + 1)]
            todo = [i for i, d in enumerate(dirs) if not (d / "champion.npz").exists()]
            for i in range(n_runs):
                if i not in todo:
                    say(f"evolve {a} seed {i + 1}: done already")
            if todo:
                say(f"evolve {a}: seeds {', '.join(str(i + 1) for i in todo)} in lockstep",
                    counts=False)
                evolve_batch([cfgs[i] for i in todo], [dirs[i] for i in todo],
                             resume=[(dirs[i] / "config.toml").exists() for i in todo],
                             progress=progress, label=f"evolve {a} x{len(todo)}")
                for i in todo:
                    say(f"evolve {a} seed {i + 1}")
            champions[a] = [runs.load_champion(d, arch=a, config=c)
                            for d, c in zip(dirs, cfgs, strict=True)]
    # 2. long lives of every champion, learning on and frozen, and 4. the adaptation scenarios
    # (adaptive architectures only), all in shared kernel calls: up to 5 x n_runs lives an
    # architecture keep more lanes busy; 3. then the crash-free champions go on
    long_schedule = f"alternate:{scale.switch}"
    for a in archs:
        say(f"long lives {a}: {scale.long_epochs} epochs, {long_schedule}")
        jobs = [LongLife(champions[a], scale.long_epochs, long_schedule,
                         out / "longlife" / f"{a}.npz", label=f"long life {a}")]
        if controllers.get(a).learns:
            say(f"frozen control {a}: the same lives, learning off")
            jobs.append(LongLife(champions[a], scale.long_epochs, long_schedule,
                                 out / "frozen" / f"{a}.npz", learning=False,
                                 label=f"frozen control {a}"))
            for name, sched in scenarios(scale).items():
                say(f"scenario {a} {name}: {sched}")
                jobs.append(LongLife(champions[a], scale.scenario_epochs, sched,
                                     out / "scenarios" / f"{a}__{name}.npz", label=f"{name} {a}"))
        batch_t0 = time.perf_counter()  # not t0: say() counts from the protocol's start
        table = long_lives_batch(jobs, progress=progress)[0]
        # the batch's time goes to the two phases by their share of its robot-steps
        meter.share(time.perf_counter() - batch_t0,
                    {"long_lives": sum(j.robot_steps for j in jobs[:2]),
                     "scenarios": sum(j.robot_steps for j in jobs[2:])})
        free = [i for i in range(len(champions[a]))
                if not (table["outcome"][i] == kernel.CRASH).any()]
        ext = out / "extended" / f"{a}.npz"
        say(f"extended lives {a}: {len(free)} crash-free champions, {scale.extended_epochs} epochs")
        if free:  # the same lives, continued from epoch long_epochs: weights, keys, schedule
            with meter.phase("extended"):
                long_lives([champions[a][i] for i in free], scale.extended_epochs, long_schedule,
                           ext, progress=progress, label=f"extended {a}",
                           lived=continued(table, free))
            runs.atomic_write_text(out / "extended" / f"{a}.runs.json", json.dumps(free) + "\n")
    # 5. trajectories of each architecture's best champion (by re-evaluation score)
    meter.start("trajectories")
    for a in archs:
        best = max(champions[a], key=lambda c: c.score)
        say(f"trajectories {a}: best champion, {scale.starts} start points")
        trajectories(best, scale.starts, f"white:{scale.phase}", out / "trajectories" / f"{a}.npz")
    with meter.phase("figures"):
        say("figures and summary")
        plot_study(out)
    timing = meter.as_dict()
    runs.atomic_write_text(out / "timing.json", json.dumps(timing, indent=1) + "\n")
    tot = timing["total"]
    say(f"done: {out / 'summary.md'}", counts=False)
    if progress:
        print(f"reproduce: {tot['seconds']:.1f} s in all ({timing['compile_s']:.1f} s compiling), "
              f"{tot['robot_steps']:,} robot-steps at {tot['robot_steps_per_s'] / 1e6:.2f} M/s "
              f"(phases in {out / 'timing.json'})", file=sys.stderr, flush=True)
    return out


class _PhaseMeter:
    """Wall time and the kernel's robot-steps per phase of ``reproduce`` (timing.json).  A
    phase may be entered several times (long lives of each architecture, with the extended
    lives between them); its figures add up.  Only the work of this invocation counts: a
    rerun that skips finished work reports what it did."""

    PHASES = ("evolve", "long_lives", "extended", "scenarios", "trajectories", "figures")

    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.acc = {p: [0.0, 0] for p in ("compile", *self.PHASES)}
        self.current: tuple[str, float, int] | None = None

    def start(self, name: str) -> None:
        self.stop()
        self.current = (name, time.perf_counter(), kernel.robot_steps_total())

    def share(self, seconds: float, parts: dict[str, int]) -> None:
        """Work done for several phases at once (one batch of kernel calls): ``parts`` gives
        each phase's robot-steps, and ``seconds`` go to the phases in the same proportions."""
        total = sum(parts.values())
        for name, n in parts.items():
            self.acc[name][0] += seconds * n / total if total else 0.0
            self.acc[name][1] += n

    def stop(self) -> None:
        if self.current is not None:
            name, t, n = self.current
            self.acc[name][0] += time.perf_counter() - t
            self.acc[name][1] += kernel.robot_steps_total() - n
            self.current = None

    @contextmanager
    def phase(self, name: str):
        self.start(name)
        try:
            yield
        finally:
            self.stop()

    def as_dict(self) -> dict:
        self.stop()

        def entry(seconds: float, steps: int) -> dict:
            return {"seconds": round(seconds, 3), "robot_steps": int(steps),
                    "robot_steps_per_s": round(steps / seconds, 1) if seconds > 0 else 0.0}

        total_s = time.perf_counter() - self.t0
        total_n = sum(n for _, n in self.acc.values())
        return {"compile_s": round(self.acc["compile"][0], 3),
                "phases": {p: entry(*self.acc[p]) for p in self.PHASES},
                "total": entry(total_s, total_n)}


# ------------------------------------------------------------------------------ figures, summary

def _load_dir(d: Path, pattern: str) -> dict[str, dict[str, np.ndarray]]:
    return {p.name[: -len(".npz")]: runs.load_npz(p, ("outcome",), "table")
            for p in sorted(d.glob(pattern)) if not p.name.endswith(".partial.npz")}


def plot_study(out: str | Path) -> list[Path]:
    """Every figure and summary.md / summary.csv of a reproduction, from its stored tables."""
    from anticipate.viz import plots

    out = Path(out)
    if not (out / "reproduce.json").exists():
        raise runs.RunError(f"{out} holds no reproduction (no reproduce.json)")
    plan = json.loads((out / "reproduce.json").read_text())
    scale = Scale(**plan["scale"])
    base_cfg = config_mod.load_config(scale.preset, overrides=plan["overrides"])
    world, task = base_cfg.world, base_cfg.task
    epoch_steps = world.epoch_steps
    from anticipate import tasks as tasks_mod

    the_task = tasks_mod.get(task.kind)
    bars_what = ("target step (+) or crash step (-)" if task.kind == "target"
                 else f"crash step (-; the {task.kind} task has no target)")
    fig = out / "figures"
    written: list[Path] = []
    captions: list[tuple[str, str]] = []

    # on-line fitness (Fig. 1-left, 4-left)
    curves, plateau = {}, {}
    for a in plan["archs"]:
        best, mean = [], []
        for d in sorted((out / "evolve" / a).glob("seed*")):
            if (d / "generations.csv").exists():
                g = runs.read_csv(d / "generations.csv")
                best.append(g["best"])
                mean.append(g["mean"])
        if best:
            n = min(len(b) for b in best)
            curves[a] = {"best": np.array([b[:n] for b in best]),
                         "mean": np.array([m[:n] for m in mean])}
            plateau[a] = float(curves[a]["best"][:, -max(1, n // 10):].mean())
    if curves:
        p = plots.plot_online_fitness(curves, fig / "online_fitness",
                                      title="On-line fitness (mean over runs)")
        written += p
        captions.append((str(p[0].relative_to(out)),
                         "On-line fitness: best (solid) and mean (dotted) fitness per generation, "
                         "mean over runs with min-max band (paper Fig. 1-left, 4-left)."))

    long = _load_dir(out / "longlife", "*.npz")
    frozen = _load_dir(out / "frozen", "*.npz")
    extended = _load_dir(out / "extended", "*.npz")
    crashes = {a: stats.crashes_per_1000(t["outcome"]) * t["outcome"].shape[1] / 1000.0
               for a, t in long.items()}
    # lifetime bars: least disastrous and typical auto-teaching, worst AAA
    # (Fig. 1-right, 2, 4-right)
    for a, t in long.items():
        c = (t["outcome"] == kernel.CRASH).sum(axis=1)
        order = np.argsort(c, kind="stable")
        picks = {"least_crashes": int(order[0]), "median": int(order[len(order) // 2]),
                 "most_crashes": int(order[-1])}
        for what, i in picks.items():
            stem = fig / f"lifetime_{a}_{what}"
            title = f"{a}, run {i + 1} ({what.replace('_', ' ')}: {int(c[i])} crashes)"
            p = plots.plot_lifetime_bars(t["outcome"][i], t["step"][i], t["colour"], stem, title,
                                         epoch_steps=epoch_steps)
            written += p
            captions.append((str(p[0].relative_to(out)),
                             f"Long life of the {a} champion with the {what.replace('_', ' ')}: "
                             f"{bars_what} per epoch, "
                             "wall colour along the axis (paper Fig. 1-right, 2, 4-right)."))
    # crash rate in the scenarios (Fig. 5)
    scen = _load_dir(out / "scenarios", "*.npz")
    by_arch: dict[str, dict[str, np.ndarray]] = {}
    for key, t in scen.items():
        a, name = key.split("__")
        by_arch.setdefault(a, {})[name] = stats.crash_rate(t["outcome"], scale.window)
    for a, rates in by_arch.items():
        p = plots.plot_crash_rate(
            rates, scale.window, fig / f"crash_rate_{a}",
            title=f"Crash rate of the {a} champions in the adaptation scenarios")
        written += p
        captions.append((str(p[0].relative_to(out)),
                         f"Crash rate per {scale.window} epochs, mean over "
                         f"{a} champions, in each adaptation scenario (paper Fig. 5)."))
    # trajectories (Fig. 6)
    for pth in sorted((out / "trajectories").glob("*.npz")):
        t = runs.load_npz(pth, ("traces_initial_dark",), "trajectories")
        p = plots.plot_trajectories(trajectory_panels(t, str(t["adapt"]), the_task.sees_object),
                                    fig / f"trajectories_{pth.stem}",
                                    title=f"{pth.stem}: best champion, same start points",
                                    object_radius=task.object_radius)
        written += p
        captions.append((str(p[0].relative_to(out)),
                         f"Trajectories of the best {pth.stem} champion from the same start "
                         "points, dark walls thick, white thin, red cross at a crash "
                         + ("(the moving cylinder's path dotted, the cylinder where it was "
                            "at the trajectory's end) " if the_task.sees_object else "")
                         + "(paper Fig. 6)."))

    # the summary
    rows = stats.architecture_table(crashes)
    for a, t in frozen.items():
        frozen_crashes = (t["outcome"] == kernel.CRASH).sum(axis=1)
        rows += stats.architecture_table({f"{a} (learning frozen)": frozen_crashes})
    u = p_value = None
    if "autoteaching" in crashes and "aaa" in crashes:
        u, p_value = stats.mann_whitney(crashes["autoteaching"], crashes["aaa"])
    extra = []
    start_steps = world.start_crash_steps
    for a, t in long.items():
        crash = t["outcome"] == kernel.CRASH
        late = crash & (t["step"] > start_steps)
        few = int((crash.sum(axis=1) <= 10 * scale.long_epochs // 1000).sum())
        extra.append((f"{a}: champions with at most {10 * scale.long_epochs // 1000} crashes in "
                      f"{scale.long_epochs} epochs", f"{few} of {crash.shape[0]}",
                      "8 of 11 never crash; 3 crash on dark walls after 700-800 epochs (§4.2)"
                      if a == "aaa" else "—"))
        extra.append((f"{a}: median crashes after the first {start_steps} steps of an epoch "
                      "(start crashes excluded)", f"{float(np.median(late.sum(axis=1))):g}",
                      "≈0 (AAA: 'apart from a few crashes due to starting positions', §4.2)"
                      if a == "aaa" else "—"))
    if task.kind != "target":  # what an epoch scores under this task
        for name, tables in (("", long), (" (learning frozen)", frozen)):
            for a, t in tables.items():
                per_run = t["fitness"].mean(axis=1)
                extra.append((f"{a}{name}: mean epoch score, {the_task.score} "
                              f"[{the_task.score_unit}]; median over runs (min-max)",
                              f"{np.median(per_run):.1f} ({per_run.min():.1f}-"
                              f"{per_run.max():.1f})", "—"))
    for a, t in extended.items():
        c = (t["outcome"] == kernel.CRASH).sum(axis=1)
        extra.append((f"{a}: crash-free champions run {t['outcome'].shape[1]} epochs, "
                      "crash-free at the end",
                      f"{int((c == 0).sum())} of {len(c)}", "8 of 8 (AAA)" if a == "aaa" else "—"))
    for key, t in scen.items():
        c = (t["outcome"] == kernel.CRASH)
        n_ep = c.shape[1]
        first, last = c[:, : n_ep // 5].mean(), c[:, -n_ep // 5:].mean()
        extra.append((f"{key.replace('__', ': ')}: crash rate first vs last fifth",
                      f"{first:.3f} -> {last:.3f}",
                      "decreasing (AAA, §4.3)" if key.split("__")[0] == "aaa" else "—"))
    cfg_note = (f"{plan['config_hash']} (preset {scale.preset!r}"
                + (f" with {', '.join(plan['overrides'])}" if plan["overrides"] else "")
                + "; each run sets controller.arch and run.seed)")
    md = stats.summary_markdown(rows, p_value, cfg_note, captions, u_statistic=u,
                                n_epochs=scale.long_epochs, online_plateau=plateau or None,
                                extra_rows=extra)
    runs.atomic_write_text(out / "summary.md", md)
    header = ["architecture", "n_runs", "mean", "median", "min", "max", "crash_free_runs"]
    runs.write_csv(out / "summary.csv", header, [[r[h] for h in header] for r in rows])
    for a, t in long.items():
        per = life_summary(t)
        if per:
            keys = [k for k in per[0] if k != "run"]
            runs.write_csv(out / "longlife" / f"{a}.csv", ["run", *keys],
                           [[i + 1, *[r[k] for k in keys]] for i, r in enumerate(per)])
    return written + [out / "summary.md", out / "summary.csv"]
