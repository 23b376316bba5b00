"""Watching a life: every weight of a champion at the end of every K-th epoch.

The paper closes (§5) on the debate between Nolfi, for whom learning during life changes
behaviour, and Harvey, for whom the gain may come from the weights' drift alone: "a detailed
monitoring of how the weights adapt on-line should bring arguments to this debate".
:func:`monitored_life` lives the very life ``anticipate longrun`` lives (the same champion,
schedule, seed, start draws, noise and learning rate; tests/test_monitor.py checks every bit)
and keeps:

- the weights at the end of every K-th epoch (and of the last one), [record, gene], with the
  genome's layout (``Controller.blocks``: any registered architecture);
- per epoch the outcome, its step, the mean learning error and the weight norm (the kernel's);
- per block and record: the norm, the distance from the genome's weights and the largest
  change of one weight since the previous record (:func:`block_table`);
- for a few *trace epochs*, every step: pose, target, IR readings, inputs, motors, error, and
  what the controller declares worth watching (``Controller.watch``: AAA's predictions of the
  next inputs, the auto-teaching teacher's targets; nothing for the reactive control).

How, without touching the kernel: the life runs in segments of the lifetime kernel
(``kernel.run_lives`` with ``epoch0``, each segment from the previous one's final weights:
bit-identical to the life in one call), cut at every record and at the start of every trace
epoch.  The watched rows live in the controller's scratch, which the kernel does not return,
so a traced epoch is replayed through the controller's own compiled step
(:class:`anticipate.envs.ControllerAgent`: the kernel's bits) from the weights at the epoch's
start, fed the kernel's recorded inputs; the replay checks that it reproduces the kernel's
motors and error at every step.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from anticipate import controllers, files, kernel
from anticipate.controllers import Controller
from anticipate.protocol import runs
from anticipate.protocol.experiments import Progress
from anticipate.protocol.longlife import long_life_keys
from anticipate.sim.codes import COLOURS, OUTCOMES
from anticipate.sim.schedule import parse_schedule

__all__ = [
    "CSV_BASE", "MONITOR_FILES", "MonitoredLife", "block_table", "monitor", "monitored_life",
    "rate_rows", "record_epochs", "replay_epoch", "trace_fields",
]

#: what ``anticipate monitor`` writes in its --out
MONITOR_FILES = ("monitor.json", "weights.npz", "monitor.csv", "traces.npz", "summary.json",
                 "monitor_weights.png", "monitor_drift.png", "monitor_error.png",
                 "monitor_traces.png")
#: the columns of monitor.csv before the per-block ones (``{block}_norm``, ``{block}_drift``,
#: ``{block}_change``)
CSV_BASE = ("epoch", "colour", "outcome", "step", "fitness", "error", "weight_norm")


@dataclass
class MonitoredLife:
    """One monitored life.  Per epoch arrays are [epoch]; weights are [record, gene]."""

    arch: str
    blocks: tuple                 # Controller.blocks: the genome layout
    genome: np.ndarray            # float64 [gene]: the genome as the kernel holds it
    schedule: str
    learning: bool
    every: int
    record: np.ndarray            # int64 [record]: the epoch at whose end each record is
    weights: np.ndarray           # float64 [record, gene] (values of the kernel's precision)
    colour: np.ndarray            # int8 [epoch]
    outcome: np.ndarray           # int8 [epoch]
    step: np.ndarray              # int32 [epoch]
    fitness: np.ndarray           # int32 [epoch]
    error: np.ndarray             # float64 [epoch]
    weight_norm: np.ndarray       # float64 [epoch]
    trace_epochs: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    traces: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))  # [trace, step, f]
    trace_fields: tuple[str, ...] = ()
    robot_steps: int = 0

    @property
    def epochs(self) -> int:
        return int(self.outcome.size)


def record_epochs(epochs: int, every: int) -> np.ndarray:
    """The epochs at whose end the weights are recorded: every ``every``-th (``every - 1``,
    ``2 every - 1``, ...) and the last one."""
    rec = np.arange(every - 1, epochs, every, dtype=np.int64)
    if rec.size == 0 or rec[-1] != epochs - 1:
        rec = np.append(rec, epochs - 1)
    return rec


def trace_fields(controller: Controller) -> tuple[str, ...]:
    """The fields of a monitored trace row: the kernel's (``kernel.TRACE_FIELDS``), then
    the controller's watched rows (``Controller.watch``)."""
    return (*kernel.TRACE_FIELDS, *(name for name, _ in controller.watch))


def rate_rows(params: kernel.KernelParams, learning: bool) -> list[tuple[int, float]]:
    """The lane rows the kernel fills with a life's learning rates, and their values (0 for
    a frozen life): ``R_LR`` (AAA: the agent's) and ``R_LR2`` (AAA's model rate)."""
    from anticipate.sim.lanes import R_LR, R_LR2

    agent, model = params.rates if learning else (0.0, 0.0)
    return [(R_LR, float(agent)), (R_LR2, float(model))]


def replay_epoch(controller: Controller, weights: np.ndarray, trace: np.ndarray,
                 rates: list[tuple[int, float]], precision: str = "float32") -> np.ndarray:
    """The watched scratch rows [step, watch] of a kernel-traced epoch (``trace``:
    [step, TRACE_FIELDS], NaN past the epoch's end), replayed through the controller's
    compiled step from ``weights`` (the weights at the epoch's start; zero scratch, as at the
    start of a kernel segment) on the kernel's recorded inputs, with the learning-rate rows
    ``rates`` (:func:`rate_rows`).

    Raises RuntimeError if the replay's motors or error differ in any bit from the trace:
    then its watched rows would not be the kernel's either."""
    from anticipate.kernel import compiled_step
    from anticipate.sim.lanes import LANES, R_ERR, R_FIRST, R_IN0, R_OUT0, R_OUT1, W0, new_buffer

    f = {name: i for i, name in enumerate(kernel.TRACE_FIELDS)}
    n = int(np.isfinite(trace[:, f["step"]]).sum())
    real = kernel.PRECISIONS[precision]
    step = compiled_step(controller)
    S = new_buffer(controller, weights, dtype=real)  # one lane: the kernel's rows for it
    for r, v in rates:
        S[r * LANES] = v
    ins = (R_IN0 + np.arange(4)) * LANES
    res = np.array([R_OUT0, R_OUT1, R_ERR]) * LANES
    watched = (W0 + controller.n_genes + np.array([r for _, r in controller.watch], int)) * LANES
    x = trace[:, [f[f"in{i}"] for i in range(4)]].astype(real)  # the kernel's values, exactly
    ref = trace[:, [f["out0"], f["out1"], f["error"]]]
    out = np.full((trace.shape[0], watched.size), np.nan)
    for t in range(n):
        S[ins] = x[t]
        S[R_FIRST * LANES] = 1.0 if t == 0 else 0.0
        step(S, 1)
        if not np.array_equal(S[res].astype(np.float64), ref[t]):
            raise RuntimeError(f"{controller.name}: the replay of a traced epoch differs from "
                               f"the kernel at step {t + 1} ({S[res]} vs {ref[t]})")
        out[t] = S[watched]
    return out


def monitored_life(champion: runs.Champion, epochs: int, schedule: str, *, seed: int = 0,
                   learning: bool = True, every: int = 1, trace_epochs=(),
                   progress: bool = False) -> MonitoredLife:
    """Live ``champion`` ``epochs`` epochs as ``anticipate longrun`` does (start keys
    (seed, LONG_STARTS), noise keys (seed, LONG_NOISE), the config's learning rate or 0 when
    not ``learning``), recording the weights at the end of every ``every``-th epoch and every
    step of the ``trace_epochs`` (see the module docstring)."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    trace_epochs = np.array(sorted(set(int(e) for e in trace_epochs)), dtype=np.int64)
    if trace_epochs.size and not (0 <= trace_epochs[0] and trace_epochs[-1] < epochs):
        raise ValueError(f"trace epochs must lie in [0, {epochs - 1}], got {trace_epochs}")
    cfg = champion.config
    ctrl = controllers.get(champion.arch)
    colours = parse_schedule(schedule).colours(epochs)
    params = kernel.KernelParams.from_config(cfg)
    # the rates longrun's lives learn at: the config's (None), or every rate 0 when frozen
    rates = None if learning else np.zeros(1)
    sk, nk = long_life_keys(seed, 1)  # longrun's keys: the monitored life is longrun's
    rec = record_epochs(epochs, every)
    cuts = np.unique(np.concatenate([[0, epochs], rec + 1, trace_epochs]))
    cuts = cuts[cuts <= epochs]
    real = kernel.PRECISIONS[params.precision]
    genome = champion.genome.astype(real).astype(np.float64)  # as the kernel holds it
    w = champion.genome[None].astype(np.float64)
    rows = {k: np.zeros(epochs, dt) for k, dt in (("outcome", np.int8), ("step", np.int32),
                                                  ("fitness", np.int32), ("error", np.float64),
                                                  ("weight_norm", np.float64))}
    weights = np.zeros((rec.size, ctrl.n_genes))
    fields = trace_fields(ctrl)
    traces = np.full((trace_epochs.size, params.epoch_steps, len(fields)), np.nan)
    bar = Progress(epochs, f"monitor {ctrl.name}", progress)
    steps = 0
    ri = 0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        traced = [i for i, e in enumerate(trace_epochs) if a <= e < b]
        res = kernel.run_lives(ctrl, w, colours[None, a:b], sk, nk, params,
                                 trace=[(0, int(trace_epochs[i] - a)) for i in traced],
                                 threads=cfg.run.threads, epoch0=int(a),
                                 learning_rates=rates)
        for i, tr in zip(traced, res.traces, strict=True):  # trace epochs start a segment
            traces[i, :, :kernel.N_TRACE] = tr
            if ctrl.watch:
                traces[i, :, kernel.N_TRACE:] = replay_epoch(
                    ctrl, w[0], tr, rate_rows(params, learning), params.precision)
        for k in rows:
            rows[k][a:b] = getattr(res, k)[0]
        w = res.final_weights
        steps += res.robot_steps
        if ri < rec.size and rec[ri] == b - 1:
            weights[ri] = w[0]
            ri += 1
        bar.update(int(b), f"{int((rows['outcome'][:b] == kernel.CRASH).sum())} crashes")
    bar.close()
    return MonitoredLife(ctrl.name, ctrl.blocks, genome, str(schedule), learning, every, rec,
                         weights, colours, trace_epochs=trace_epochs, traces=traces,
                         trace_fields=fields, robot_steps=steps, **rows)


def block_table(life: MonitoredLife) -> dict[str, np.ndarray]:
    """Per block B and record r: ``B_norm`` = ||w_B||, ``B_drift`` = ||w_B - g_B|| (g the
    genome), ``B_change`` = max_i |w_B,i(r) - w_B,i(r - 1)| (record -1: the genome)."""
    prev = np.vstack([life.genome[None], life.weights[:-1]])
    out = {}
    for b in life.blocks:
        w = life.weights[:, b.start:b.stop]
        out[f"{b.name}_norm"] = np.sqrt((w * w).sum(axis=1))
        d = w - life.genome[b.start:b.stop]
        out[f"{b.name}_drift"] = np.sqrt((d * d).sum(axis=1))
        out[f"{b.name}_change"] = np.abs(w - prev[:, b.start:b.stop]).max(axis=1)
    return out


def _csv_rows(life: MonitoredLife) -> tuple[list[str], list[list]]:
    blocks = block_table(life)
    names = list(blocks)
    at = {int(e): i for i, e in enumerate(life.record)}
    rows = []
    for e in range(life.epochs):
        r = [e, COLOURS[int(life.colour[e])], OUTCOMES[int(life.outcome[e])], int(life.step[e]),
             int(life.fitness[e]), float(life.error[e]), float(life.weight_norm[e])]
        i = at.get(e)
        r += [float(blocks[n][i]) for n in names] if i is not None else [""] * len(names)
        rows.append(r)
    return [*CSV_BASE, *names], rows


def save(life: MonitoredLife, out: Path) -> None:
    """weights.npz, monitor.csv and (with trace epochs) traces.npz into ``out``."""
    b = life.blocks
    files.save_npz(out / "weights.npz", {
        "weights": life.weights.astype(np.float32), "epoch": life.record,
        "genome": life.genome, "arch": np.array(life.arch),
        "block_name": np.array([x.name for x in b]), "block_start": np.array([x.start for x in b]),
        "block_rows": np.array([x.rows for x in b]), "block_cols": np.array([x.cols for x in b]),
        "colour": life.colour, "outcome": life.outcome, "schedule": np.array(life.schedule),
        "learning": np.array(life.learning), "every": np.array(life.every)})
    header, rows = _csv_rows(life)
    files.write_csv(out / "monitor.csv", header, rows)
    if life.trace_epochs.size:
        files.save_npz(out / "traces.npz", {"traces": life.traces, "epoch": life.trace_epochs,
                                           "fields": np.array(life.trace_fields),
                                           "colour": life.colour[life.trace_epochs]})


def summary(life: MonitoredLife) -> dict:
    """The life in a few numbers: crashes, and per block its final drift and largest change."""
    blocks = block_table(life)
    crash = life.outcome == kernel.CRASH
    s = {"architecture": life.arch, "epochs": life.epochs, "schedule": life.schedule,
         "learning": life.learning, "every": life.every, "crashes": int(crash.sum()),
         "targets": int((life.outcome == kernel.TARGET).sum()),
         "first_crash_epoch": int(np.argmax(crash)) if crash.any() else None,
         "mean_error": float(life.error.mean()), "blocks": {}}
    for b in life.blocks:
        drift, change = blocks[f"{b.name}_drift"], blocks[f"{b.name}_change"]
        s["blocks"][b.name] = {
            "genes": b.size, "final_drift": float(drift[-1]),
            "final_drift_per_gene": float(drift[-1] / np.sqrt(b.size)),
            "largest_change": float(change.max()),
            "largest_change_epoch": int(life.record[int(np.argmax(change))])}
    return s


def monitor(champion_path: str | Path, epochs: int, schedule: str, out: str | Path, *,
            seed: int = 0, learning: bool = True, every: int = 1, trace_epochs=(),
            progress: bool = True, figures: bool = True) -> dict:
    """``anticipate monitor``: the monitored life of a champion into ``out`` (the files of
    :data:`MONITOR_FILES`); returns the summary."""
    champ = runs.load_champion(champion_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    life = monitored_life(champ, epochs, schedule, seed=seed, learning=learning, every=every,
                          trace_epochs=trace_epochs, progress=progress)
    for name in ("traces.npz", "monitor_traces.png"):  # of an earlier run with trace epochs
        (out / name).unlink(missing_ok=True)
    save(life, out)
    s = summary(life)
    s["champion"] = str(champion_path)
    s["seed"] = seed
    if figures:
        from anticipate.viz import monitor_figures

        s["figures"] = [str(p) for p in monitor_figures.plot_monitor(life, block_table(life), out)]
    files.atomic_write_text(out / "summary.json", json.dumps(s, indent=1) + "\n")
    return s


# ------------------------------------------------------------------------------ animation

def life_schedule(adapt: str, walls: str, epochs: int) -> str:
    """The wall schedule of a life of ``epochs`` epochs: ``adapt``, then ``walls`` walls for
    the epochs a fixed-length ``adapt`` does not cover."""
    s = parse_schedule(adapt)
    n = s.covered_epochs
    if n is None or n >= epochs:
        return str(s)
    return f"{s},{walls}:{epochs - n}"


def animate(champion_path: str | Path, epochs: list[int], out: str | Path, *,
            adapt: str = "white:100", walls: str = "dark", max_frames: int = 300,
            fps: int = 15, seed: int = 0, learning: bool = True, dpi: int = 72,
            progress: bool = False) -> dict:
    """Write the animation of ``epochs`` of ``champion``'s life to ``out`` (.gif or .mp4);
    returns what it drew (frames, epochs, their outcomes)."""
    from anticipate.viz.animation import frame_plan, write_frames, writer_for

    out = Path(out)
    writer = writer_for(out, fps)  # before any work: a missing writer is a one-line error
    champ = runs.load_champion(champion_path)
    cfg = champ.config
    epochs = sorted(set(int(e) for e in epochs))
    n = epochs[-1] + 1
    schedule = life_schedule(adapt, walls, n)
    life = monitored_life(champ, n, schedule, seed=seed, learning=learning, every=n,
                          trace_epochs=epochs, progress=progress)
    plan = frame_plan(life, max_frames)
    write_frames(life, cfg, plan, out, writer, dpi)
    return {"frames": len(plan), "epochs": epochs, "schedule": schedule,
            "outcomes": {ep: OUTCOMES[int(life.outcome[ep])] for ep in epochs},
            "out": str(out)}
