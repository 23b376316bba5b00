"""The whole protocol (docs/protocol.md) for several architectures, resumable, and its figures.

- :func:`reproduce`: evolve every (architecture, seed), pick the champions, live their long
  lives, frozen controls, adaptation scenarios and trajectories, then :func:`plot_study` and
  the summary beside the paper's numbers.
- :data:`SCALES`: the named budgets (``paper``, ``quick``, ``smoke``).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import config as config_mod
from anticipate import controllers, files, kernel
from anticipate.console import PhaseTimer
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
from anticipate.protocol.runs import CHECKPOINT_SECONDS


@dataclass(frozen=True)
class Scale:
    """How big a reproduction is."""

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


#: processes that draw a reproduction's figures (beside the extended lives' kernel thread)
FIGURE_WORKERS = 2


def scenarios(scale: Scale) -> dict[str, str]:
    """The adaptation scenarios of paper §4.3 (Fig. 5) and the reverse one (docs/protocol.md)."""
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
              overrides: list[str] = (), progress: bool = True,
              checkpoint_s: float = CHECKPOINT_SECONDS) -> Path:
    """The paper's protocol (docs/protocol.md) end to end into ``out``; rerunning skips what is
    finished.  It holds the lock of ``out`` meanwhile (:func:`~anticipate.files.hold_lock`): a
    second reproduction there refuses at once.  ``checkpoint_s``: the evolutions'
    (:func:`evolve_batch`)."""
    out = runs.make_out(out)
    with files.hold_lock(out, "reproduce"):
        return _reproduce(out, scale, archs, n_runs, overrides, progress, checkpoint_s)


def _reproduce(out: Path, scale: Scale, archs: list[str], n_runs: int | None,
               overrides: list[str], progress: bool, checkpoint_s: float) -> Path:
    n_runs = n_runs or scale.runs
    for a in archs:
        controllers.get(a)
    base = config_mod.load_config(scale.preset, overrides=list(overrides))
    plan = {"scale": scale.__dict__, "archs": archs, "runs": n_runs, "overrides": list(overrides),
            "config_hash": config_mod.config_hash(base)}
    plan_path = out / "reproduce.json"
    if plan_path.exists() and _read_plan(plan_path) != plan:
        raise files.RunError(f"{out} holds a reproduction with other settings "
                             f"({plan_path}); choose another --out")
    files.atomic_write_text(plan_path, json.dumps(plan, indent=1) + "\n")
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
    meter = PhaseTimer(kernel.robot_steps_total)
    with meter.phase("compile"):
        say(f"compile the kernels of {', '.join(archs)} (cached after the first time)",
            counts=False)
        kernel.compile_variants(kernel.variants(archs, [base.run.precision],
                                                      [base.sensors.model], [base.task.kind]))
    # 1. evolve every (arch, seed): the unfinished runs of an architecture in lockstep, one
    # kernel call a generation (byte-identical to evolving each alone); each resumes on its own.
    # 2. then its champions' long lives, learning on and frozen, and 4. the adaptation
    # scenarios (adaptive architectures only), all in shared kernel calls: up to 5 x n_runs
    # lives keep more lanes busy.  3. Its crash-free champions' extended lives go on a thread
    # of their own, beside the next architecture's evolution and the figures: a few lives
    # fill a few lanes of one core, and the other work fills the rest of the machine.
    champions: dict[str, list[runs.Champion]] = {}
    long_schedule = f"alternate:{scale.switch}"
    extended: list[_Background] = []
    for a in archs:
        cfgs = [run_config(scale, list(overrides), a, seed) for seed in range(1, n_runs + 1)]
        dirs = [out / "evolve" / a / f"seed{seed:02d}" for seed in range(1, n_runs + 1)]
        todo = [i for i, d in enumerate(dirs) if not (d / "champion.npz").exists()]
        for i in range(n_runs):
            if i not in todo:
                say(f"evolve {a} seed {i + 1}: done already")
        with meter.phase("evolve", a):
            if todo:
                say(f"evolve {a}: seeds {', '.join(str(i + 1) for i in todo)} in lockstep",
                    counts=False)
                evolve_batch([cfgs[i] for i in todo], [dirs[i] for i in todo],
                             resume=[(dirs[i] / "config.toml").exists() for i in todo],
                             progress=progress, label=f"evolve {a} x{len(todo)}",
                             checkpoint_s=checkpoint_s)
                for i in todo:
                    say(f"evolve {a} seed {i + 1}")
        champions[a] = [runs.load_champion(d, arch=a, config=c)
                        for d, c in zip(dirs, cfgs, strict=True)]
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
                     "scenarios": sum(j.robot_steps for j in jobs[2:])}, a)
        free = [i for i in range(len(champions[a]))
                if not (table["outcome"][i] == kernel.CRASH).any()]
        say(f"extended lives {a}: {len(free)} crash-free champions, {scale.extended_epochs} "
            "epochs" + (", beside the rest" if free else ""))
        if free:  # the same lives, continued from epoch long_epochs: weights, keys, schedule
            extended.append(_Background(
                meter, "extended", a, _extended_lives, [champions[a][i] for i in free],
                scale.extended_epochs, long_schedule, out / "extended" / f"{a}.npz",
                continued(table, free), free, out / "extended" / f"{a}.runs.json"))
    # 5. trajectories of each architecture's best champion (by re-evaluation score)
    with meter.phase("trajectories"):
        for a in archs:
            best = max(champions[a], key=lambda c: c.score)
            say(f"trajectories {a}: best champion, {scale.starts} start points")
            trajectories(best, scale.starts, f"white:{scale.phase}",
                         out / "trajectories" / f"{a}.npz")
    with meter.phase("figures"):
        say("figures and summary")
        drawn = draw_figures(out, workers=FIGURE_WORKERS)
    for bg in extended:  # the summary reads the extended lives
        bg.join()
    with meter.phase("figures"):
        write_summary(out, drawn)
    timing = _timing(meter)
    files.atomic_write_text(out / "timing.json", json.dumps(timing, indent=1) + "\n")
    tot = timing["total"]
    say(f"done: {out / 'summary.md'}", counts=False)
    if progress:
        print(f"reproduce: {tot['seconds']:.1f} s in all ({timing['compile_s']:.1f} s compiling), "
              f"{tot['robot_steps']:,} robot-steps at {tot['robot_steps_per_s'] / 1e6:.2f} M/s "
              f"(phases in {out / 'timing.json'})", file=sys.stderr, flush=True)
    return out


def _extended_lives(champions: list[runs.Champion], epochs: int, schedule: str, path: Path,
                    lived, free: list[int], runs_path: Path) -> None:
    """The crash-free champions' extended lives (on one kernel thread: a few lives fill a few
    lanes of one unit), then the list of their runs beside them."""
    long_lives(champions, epochs, schedule, path, progress=False,
               label=f"extended {path.stem}", lived=lived, threads=1)
    files.atomic_write_text(runs_path, json.dumps(free) + "\n")


class _Background:
    """``fn(*args)`` on a thread of its own, timed into ``meter`` as ``phase`` of ``arch``.

    A daemon thread: a Ctrl-C does not wait for it; what it wrote stays (a long life writes
    its partial file every segment) and a rerun resumes it.  :meth:`join` waits and raises
    what ``fn`` raised."""

    def __init__(self, meter: PhaseTimer, phase: str, arch: str, fn, *args) -> None:
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, args=(meter, phase, arch, fn, args),
                                       name=f"anticipate-{phase}-{arch}", daemon=True)
        self.thread.start()

    def _run(self, meter: PhaseTimer, phase: str, arch: str, fn, args: tuple) -> None:
        try:
            with meter.phase(phase, arch):
                fn(*args)
        except BaseException as e:  # noqa: BLE001 - raised again by join()
            self.error = e

    def join(self) -> None:
        self.thread.join()
        if self.error is not None:
            raise self.error


#: the phases of ``reproduce``'s timing.json (and ``compile``, its ``compile_s``)
_PHASES = ("evolve", "long_lives", "extended", "scenarios", "trajectories", "figures")


def _timing(meter: PhaseTimer) -> dict:
    """timing.json of ``reproduce``: the wall time and the kernel's robot-steps per phase, in
    all and by architecture.  A phase may be entered several times (long lives of each
    architecture); its figures add up.  The extended lives run beside the other phases (their
    own thread, :class:`_Background`): their seconds overlap the others', so the phases' sum
    exceeds the total.  Only the work of this invocation counts: a rerun that skips finished
    work reports what it did."""

    def entry(seconds: float, steps: int) -> dict:
        return {"seconds": round(seconds, 3), "robot_steps": int(steps),
                "robot_steps_per_s": round(steps / seconds, 1) if seconds > 0 else 0.0}

    acc = meter.acc
    total_s = time.perf_counter() - meter.t0
    total_n = sum(n for ph in acc.values() for _, n in ph.values())
    return {"compile_s": round(meter.summed("compile")[0], 3),
            "phases": {p: entry(*meter.summed(p)) for p in _PHASES},
            "archs": {a: {p: entry(*acc[a][p]) for p in _PHASES if p in acc[a]}
                      for a in sorted(a for a in acc if a is not None)},
            "total": entry(total_s, total_n)}


# ------------------------------------------------------------------------------ figures, summary

def _load_dir(d: Path, pattern: str) -> dict[str, dict[str, np.ndarray]]:
    return {p.name[: -len(".npz")]: files.load_npz(p, ("outcome",), "table")
            for p in sorted(d.glob(pattern)) if not p.name.endswith(".partial.npz")}


#: a figure of a reproduction: (kind, key); :func:`_draw` draws it from the stored tables
Figure = tuple[str, str]


def _read_plan(path: Path) -> dict:
    """A reproduction's reproduce.json (a regular file: :func:`anticipate.files.read_input`);
    one that does not parse is a one-line RunError."""
    try:
        plan = json.loads(files.read_input(path, "reproduction plan").decode("utf-8"))
    except ValueError:  # not UTF-8, not JSON
        plan = None
    if not isinstance(plan, dict):
        raise files.RunError(f"{path} is not a reproduction plan anticipate wrote; rerun the "
                             "reproduction with --force, or choose another --out")
    return plan


def _plan(out: Path) -> tuple[dict, Scale, config_mod.Config]:
    if not (out / "reproduce.json").exists():
        raise files.RunError(f"{out} holds no reproduction (no reproduce.json)")
    plan = _read_plan(out / "reproduce.json")
    scale = Scale(**plan["scale"])
    return plan, scale, config_mod.load_config(scale.preset, overrides=plan["overrides"])


def _curves(out: Path, archs: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """On-line fitness of every run with a generations.csv: arch -> best, mean [run, gen]."""
    curves = {}
    for a in archs:
        best, mean = [], []
        for d in sorted((out / "evolve" / a).glob("seed*")):
            if (d / "generations.csv").exists():
                g = files.read_csv(d / "generations.csv")
                best.append(g["best"])
                mean.append(g["mean"])
        if best:
            n = min(len(b) for b in best)
            curves[a] = {"best": np.array([b[:n] for b in best]),
                         "mean": np.array([m[:n] for m in mean])}
    return curves


def figures(out: str | Path) -> list[Figure]:
    """The figures of a reproduction, in the summary's order, from what ``out`` holds."""
    out = Path(out)
    plan, _, _ = _plan(out)
    figs: list[Figure] = [("online", "")] if _curves(out, plan["archs"]) else []
    figs += [("lifetime", k) for k in _table_names(out / "longlife")]
    figs += [("crash_rate", a) for a in dict.fromkeys(
        k.split("__")[0] for k in _table_names(out / "scenarios"))]
    figs += [("trajectories", pth.stem) for pth in sorted((out / "trajectories").glob("*.npz"))]
    return figs


def _table_names(d: Path) -> list[str]:
    return [p.name[: -len(".npz")] for p in sorted(d.glob("*.npz"))
            if not p.name.endswith(".partial.npz")]


def _draw(out: Path, fig: Figure) -> list[tuple[list[Path], str]]:
    """Draw one figure of :func:`figures` (a few files for the lifetime bars): its paths and
    caption, each."""
    from anticipate import tasks as tasks_mod
    from anticipate.viz import plots

    plan, scale, base_cfg = _plan(out)
    world, task = base_cfg.world, base_cfg.task
    the_task = tasks_mod.get(task.kind)
    folder = out / "figures"
    kind, key = fig
    if kind == "online":  # on-line fitness (Fig. 1-left, 4-left)
        p = plots.plot_online_fitness(_curves(out, plan["archs"]), folder / "online_fitness",
                                      title="On-line fitness (mean over runs)")
        return [(p, "On-line fitness: best (solid) and mean (dotted) fitness per generation, "
                    "mean over runs with min-max band (paper Fig. 1-left, 4-left).")]
    if kind == "lifetime":  # least disastrous and typical auto-teaching, worst AAA (Fig. 1-2, 4)
        bars_what = ("target step (+) or crash step (-)" if task.kind == "target"
                     else f"crash step (-; the {task.kind} task has no target)")
        t = files.load_npz(out / "longlife" / f"{key}.npz", ("outcome",), "table")
        c = (t["outcome"] == kernel.CRASH).sum(axis=1)
        order = np.argsort(c, kind="stable")
        picks = {"least_crashes": int(order[0]), "median": int(order[len(order) // 2]),
                 "most_crashes": int(order[-1])}
        drawn = []
        for what, i in picks.items():
            title = f"{key}, run {i + 1} ({what.replace('_', ' ')}: {int(c[i])} crashes)"
            p = plots.plot_lifetime_bars(t["outcome"][i], t["step"][i], t["colour"],
                                         folder / f"lifetime_{key}_{what}", title,
                                         epoch_steps=world.epoch_steps)
            drawn.append((p, f"Long life of the {key} champion with the "
                             f"{what.replace('_', ' ')}: {bars_what} per epoch, wall colour "
                             "along the axis (paper Fig. 1-right, 2, 4-right)."))
        return drawn
    if kind == "crash_rate":  # crash rate in the scenarios (Fig. 5)
        rates = {k.split("__")[1]: stats.crash_rate(t["outcome"], scale.window)
                 for k, t in _load_dir(out / "scenarios", f"{key}__*.npz").items()}
        p = plots.plot_crash_rate(
            rates, scale.window, folder / f"crash_rate_{key}",
            title=f"Crash rate of the {key} champions in the adaptation scenarios")
        return [(p, f"Crash rate per {scale.window} epochs, mean over {key} champions, in "
                    "each adaptation scenario (paper Fig. 5).")]
    if kind == "trajectories":  # Fig. 6
        t = files.load_npz(out / "trajectories" / f"{key}.npz", ("traces_initial_dark",),
                           "trajectories")
        p = plots.plot_trajectories(trajectory_panels(t, str(t["adapt"]), the_task.sees_object),
                                    folder / f"trajectories_{key}",
                                    title=f"{key}: best champion, same start points",
                                    object_radius=task.object_radius)
        return [(p, f"Trajectories of the best {key} champion from the same start points, "
                    "dark walls thick, white thin, red cross at a crash "
                    + ("(the moving cylinder's path dotted, the cylinder where it was at the "
                       "trajectory's end) " if the_task.sees_object else "")
                    + "(paper Fig. 6).")]
    raise ValueError(f"unknown figure kind {kind!r}")


def _draw_at(args: tuple[str, Figure]) -> list[tuple[list[Path], str]]:
    return _draw(Path(args[0]), args[1])


def draw_figures(out: str | Path, workers: int = 1) -> list[tuple[list[Path], str]]:
    """Every figure of :func:`figures`, on ``workers`` processes (1: here); the (paths,
    caption) of each, in order.  A figure's files do not depend on where it is drawn."""
    out = Path(out)
    figs = figures(out)
    if workers <= 1 or len(figs) <= 1:
        return [d for f in figs for d in _draw(out, f)]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("spawn")  # no fork of a process with kernel threads
    try:
        with ProcessPoolExecutor(max_workers=min(workers, len(figs)), mp_context=ctx) as pool:
            return [d for got in pool.map(_draw_at, [(str(out), f) for f in figs]) for d in got]
    except BrokenProcessPool:
        raise files.RunError(f"a process drawing the figures of {out} died (out of memory, or "
                             f"killed); the tables are kept: `anticipate plot {out}` draws "
                             "them again") from None


def plot_study(out: str | Path, workers: int = 1) -> list[Path]:
    """Every figure and summary.md / summary.csv of a reproduction, from its stored tables."""
    drawn = draw_figures(out, workers)
    return write_summary(out, drawn)


def write_summary(out: str | Path, drawn: list[tuple[list[Path], str]]) -> list[Path]:
    """summary.md, summary.csv and longlife/ARCH.csv of a reproduction, from its stored
    tables and the figures ``drawn`` (:func:`draw_figures`); every path written."""
    out = Path(out)
    plan, scale, base_cfg = _plan(out)
    world, task = base_cfg.world, base_cfg.task
    from anticipate import tasks as tasks_mod

    the_task = tasks_mod.get(task.kind)
    written = [p for paths, _ in drawn for p in paths]
    captions = [(str(paths[0].relative_to(out)), caption) for paths, caption in drawn]
    plateau = {a: float(c["best"][:, -max(1, c["best"].shape[1] // 10):].mean())
               for a, c in _curves(out, plan["archs"]).items()}
    long = _load_dir(out / "longlife", "*.npz")
    frozen = _load_dir(out / "frozen", "*.npz")
    extended = _load_dir(out / "extended", "*.npz")
    scen = _load_dir(out / "scenarios", "*.npz")
    crashes = {a: stats.crashes_per_1000(t["outcome"]) * t["outcome"].shape[1] / 1000.0
               for a, t in long.items()}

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
    files.atomic_write_text(out / "summary.md", md)
    header = ["architecture", "n_runs", "mean", "median", "min", "max", "crash_free_runs"]
    files.write_csv(out / "summary.csv", header, [[r[h] for h in header] for r in rows])
    for a, t in long.items():
        per = life_summary(t)
        if per:
            keys = [k for k in per[0] if k != "run"]
            files.write_csv(out / "longlife" / f"{a}.csv", ["run", *keys],
                            [[i + 1, *[r[k] for k in keys]] for i, r in enumerate(per)])
    return written + [out / "summary.md", out / "summary.csv"]
