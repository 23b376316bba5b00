"""After evolution: long lives, adaptation scenarios and trajectories (paper §2.3, §4.2-4.3).

- :func:`long_lives`: champions live N epochs, learning on (or frozen), the wall colour
  following a schedule (:mod:`anticipate.sim.schedule`); run in resumable segments of epochs.
- :func:`longrun`: one champion's long life from its run directory (``anticipate longrun``).
- :func:`trajectories`: the paper's Fig. 6, the same start points before and after an
  adaptation period.

Random streams (:mod:`anticipate.sim.streams`): long lives use start keys (seed, LONG_STARTS,
life) and noise keys (seed, LONG_NOISE, life), so the learning-on life and its frozen control
meet the same starts; trajectories use (seed, TRAJECTORY_STARTS) for their start points.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import controllers, faults, files, kernel
from anticipate.kernel import KernelParams
from anticipate.protocol import runs, stats
from anticipate.protocol.experiments import Progress
from anticipate.sim import traces
from anticipate.sim.rng import life_keys
from anticipate.sim.schedule import COLOURS, DARK, WHITE, parse_schedule
from anticipate.sim.streams import LONG_NOISE, LONG_STARTS, TRAJECTORY_STARTS

LIFE_COLUMNS = ["epoch", "colour", "outcome", "step", "fitness", "prediction_error", "weight_norm"]


# ------------------------------------------------------------------------------ long lives

def long_life_keys(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The start and noise keys of a table of ``n`` long lives: life i's are the i-th of
    (seed, LONG_STARTS) and (seed, LONG_NOISE), so a learning life and its frozen control
    meet the same starts and the same noise."""
    return life_keys((seed, LONG_STARTS), n), life_keys((seed, LONG_NOISE), n)


@dataclass
class Lived:
    """The first epochs of some long lives, as lived: their rows (``outcome``, ``step``,
    ``fitness``, ``error``, ``weight_norm`` [life, epoch]), the weights at their end and the
    keys they were lived with.  A :class:`LongLife` given one goes on from there: the same
    lives, continued (:func:`continued`)."""

    rows: dict[str, np.ndarray]
    weights: np.ndarray
    start_keys: np.ndarray
    noise_keys: np.ndarray

    @property
    def epochs(self) -> int:
        return int(self.rows["outcome"].shape[1])


def continued(table: dict[str, np.ndarray], lives: list[int], seed: int = 0) -> Lived:
    """Lives ``lives`` of a finished long-life ``table`` (of :func:`long_lives` with ``seed``)
    as lived so far: their rows, final weights and their own keys, to go on with (paper §4.2:
    "the 8 crash-free best individuals were run up to 50000 epochs": the same individuals,
    living on)."""
    n = table["outcome"].shape[0]
    sk, nk = long_life_keys(seed, n)
    idx = np.asarray(lives, dtype=np.intp)
    return Lived({k: np.asarray(table[k])[idx] for k in _FIELDS},
                 np.asarray(table["final_weights"])[idx], sk[idx], nk[idx])


@dataclass
class LongLife:
    """One table of long lives: ``champions`` (one architecture) live ``epochs`` epochs with
    the wall colour following ``schedule``, learning on or frozen, stored in ``out_npz``.
    With ``lived``, the lives go on from where they are (their first epochs, weights and
    keys): the table holds the whole lives, its first epochs those rows, bit for bit."""

    champions: list[runs.Champion]
    epochs: int
    schedule: str
    out_npz: Path
    seed: int = 0
    learning: bool = True
    label: str = "long life"
    robot_steps: int = 0  # filled in by long_lives_batch: the steps it simulated for this table
    lived: Lived | None = None


def long_lives(
    champions: list[runs.Champion], epochs: int, schedule: str, out_npz: str | Path, *,
    seed: int = 0, learning: bool = True, segment: int = 1000, progress: bool = True,
    label: str = "long life", lived: Lived | None = None, threads: int | None = None,
) -> dict[str, np.ndarray]:
    """Live every champion ``epochs`` epochs; returns and stores (atomically, in ``out_npz``)
    ``outcome``, ``step``, ``fitness``, ``error``, ``weight_norm`` [life, epoch], ``colour``
    [epoch] and ``final_weights`` [life, gene].

    Work goes in segments of ``segment`` epochs; after each, ``out_npz + '.partial.npz'``
    holds what is done, so an interrupted call resumes where it stopped and gives the same
    bits.  All champions must share an architecture and world/sensor settings (the first
    champion's config is used).  ``lived``: the lives go on from there (:class:`LongLife`).
    ``threads``: the kernel's threads, instead of the config's ``run.threads`` (the bits do
    not depend on it).
    """
    job = LongLife(champions, epochs, schedule, Path(out_npz), seed, learning, label,
                   lived=lived)
    return long_lives_batch([job], segment=segment, progress=progress, threads=threads)[0]


_FIELDS = ("outcome", "step", "fitness", "error", "weight_norm")


def long_lives_batch(jobs: list[LongLife], *, segment: int = 1000, progress: bool = True,
                     threads: int | None = None) -> list[dict[str, np.ndarray]]:
    """Several long-life tables (:class:`LongLife`) in shared kernel calls: a segment of every
    unfinished table at the same epoch goes into one call, so more lanes are busy (the
    learning lives and their frozen controls, the adaptation scenarios).  Each table's files
    are byte-identical to :func:`long_lives` of that table alone (a life's result depends on
    its genome, keys and learning rate only); each resumes from its own partial file."""
    state = [_LongLifeState(j) for j in jobs]
    for st in state:  # killed after its last segment, before the final write: finish it
        if st.table is None and st.done >= st.job.epochs:
            st.finish()
    open_ = [st for st in state if st.table is None]
    keys = {kernel.batch_key(st.cfg) for st in open_}
    if len(keys) > 1:
        raise files.RunError("a batch of long lives must share the architecture and the world "
                             f"and sensor settings; got {len(keys)} kinds")
    bars = {id(st): Progress(st.job.epochs, st.job.label, progress) for st in open_}
    while open_:
        done = min(st.done for st in open_)
        group = [st for st in open_ if st.done == done]
        stop = [min(st.job.epochs, done + segment) for st in group]
        span = min(stop) - done  # equal spans: one colours array of one width
        cfg = group[0].cfg
        ctrl = controllers.get(group[0].job.champions[0].arch)
        params = group[0].params
        # (agent, model) rates of each table's own config; a frozen control freezes both
        rates = np.concatenate([np.tile(st.params.rates if st.job.learning
                                        else (0.0, 0.0), (st.n, 1)) for st in group])
        res = kernel.run_lives(
            ctrl, np.concatenate([st.weights for st in group]),
            np.concatenate([np.broadcast_to(st.colours[done:done + span], (st.n, span))
                            for st in group]),
            np.concatenate([st.start_keys for st in group]),
            np.concatenate([st.noise_keys for st in group]),
            params, threads=cfg.run.threads if threads is None else threads, epoch0=done,
            learning_rates=rates)
        lo = 0
        for st in group:
            sl = slice(lo, lo + st.n)
            lo += st.n
            faults.at("segment", st.job.out_npz)  # a test's kill: lived, not yet on disk
            st.advance({k: getattr(res, k)[sl] for k in _FIELDS}, res.final_weights[sl], span)
            crashes = int((st.merged["outcome"] == kernel.CRASH).sum())
            bars[id(st)].update(st.done, f"{st.n} lives, {crashes} crashes so far")
            if st.done == st.job.epochs:
                bars[id(st)].close()
                st.finish()
        open_ = [st for st in state if st.table is None]
    return [st.table for st in state]


class _LongLifeState:
    """A long-life table between segments: its partial file, weights and rows so far."""

    def __init__(self, job: LongLife) -> None:
        self.job = job
        out_npz = job.out_npz = Path(job.out_npz)
        self.partial = out_npz.with_name(out_npz.name + ".partial.npz")
        self.table: dict[str, np.ndarray] | None = None
        if out_npz.exists():
            self.partial.unlink(missing_ok=True)  # left by a kill between the two last writes
            self.table = files.load_npz(out_npz, ("outcome", "step", "colour"), "long-life table")
            if job.lived is not None and str(self.table.get("ident", "")) != self._ident(job):
                raise files.RunError(f"{out_npz} holds other lives than these, continued (an "
                                     "extended life of an earlier build started afresh); delete "
                                     "it to live them on")
            return
        out_npz.parent.mkdir(parents=True, exist_ok=True)
        champions = job.champions
        if not champions:
            raise files.RunError("no champion to live a long life")
        self.cfg = champions[0].config
        arch = champions[0].arch
        for c in champions:
            if c.arch != arch:
                raise files.RunError(f"long lives of mixed architectures ({c.arch} and {arch})")
        self.colours = parse_schedule(job.schedule).colours(job.epochs)
        self.params = KernelParams.from_config(self.cfg)  # a bad table file fails here
        self.n = n = len(champions)
        lived = job.lived
        if lived is None:
            self.start_keys, self.noise_keys = long_life_keys(job.seed, n)
        else:
            if len(lived.weights) != n or not 0 < lived.epochs <= job.epochs:
                raise files.RunError(f"{job.label}: {len(lived.weights)} lives of "
                                     f"{lived.epochs} epochs cannot go on as {n} lives of "
                                     f"{job.epochs}")
            self.start_keys, self.noise_keys = lived.start_keys, lived.noise_keys
        # what this long life is: a partial file of another one must not be continued
        self.ident = self._ident(job)
        if self.partial.exists():
            d = files.load_npz(self.partial, (*_FIELDS, "weights", "done", "schedule", "ident"),
                               "partial long life")
            if str(d["ident"]) != self.ident:
                raise files.RunError(f"{self.partial} belongs to another long life; delete it to "
                                     "start over")
            self.done = int(d["done"])
            self.merged = {k: d[k] for k in _FIELDS}
            self.weights = d["weights"]
        elif lived is not None:  # the lives as lived so far: go on from their last epoch
            self.done = lived.epochs
            self.merged = {k: np.asarray(lived.rows[k]) for k in _FIELDS}
            self.weights = np.asarray(lived.weights)
        else:
            self.done = 0
            self.merged: dict[str, np.ndarray] = {}  # the rows so far, [life, epoch]
            self.weights = np.stack([c.genome for c in champions])

    @staticmethod
    def _ident(job: LongLife) -> str:
        """What this long life is (genomes, length, schedule, seed, learning, configs and,
        for lives continued, where they went on from)."""
        h = hashlib.sha256(
            np.stack([c.genome for c in job.champions]).tobytes()
            + repr((job.epochs, job.schedule, job.seed, job.learning,
                    [c.config_hash for c in job.champions])).encode())
        if job.lived is not None:
            lv = job.lived
            for a in (lv.weights, lv.start_keys, lv.noise_keys, *(lv.rows[k] for k in _FIELDS)):
                h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    def advance(self, rows: dict[str, np.ndarray], weights: np.ndarray, span: int) -> None:
        """Append a segment of ``span`` epochs and write the partial file."""
        if not self.merged:
            self.merged = dict(rows)
        else:
            self.merged = {k: np.concatenate([self.merged[k], rows[k]], axis=1) for k in _FIELDS}
        self.weights = weights
        self.done += span
        self.job.robot_steps += int(rows["step"].sum(dtype=np.int64))
        files.save_npz(self.partial, {**self.merged, "weights": weights,
                                      "done": np.array(self.done),
                                      "schedule": np.array(self.job.schedule),
                                      "ident": np.array(self.ident)})

    def finish(self) -> None:
        """The table from the rows and weights in hand (what the partial file holds)."""
        table = dict(self.merged)
        table.update(colour=self.colours, final_weights=self.weights,
                     schedule=np.array(self.job.schedule), learning=np.array(self.job.learning),
                     ident=np.array(self.ident))
        files.save_npz(self.job.out_npz, table)
        self.partial.unlink(missing_ok=True)
        self.table = table


def write_life_table(table: dict[str, np.ndarray], life: int, path: str | Path) -> None:
    """One life's per-epoch table as CSV (LIFE_COLUMNS)."""
    rows = [[e, COLOURS[int(table["colour"][e])], kernel.OUTCOMES[int(table["outcome"][life, e])],
             int(table["step"][life, e]), int(table["fitness"][life, e]),
             float(table["error"][life, e]), float(table["weight_norm"][life, e])]
            for e in range(table["outcome"].shape[1])]
    files.write_csv(path, LIFE_COLUMNS, rows)


def life_summary(table: dict[str, np.ndarray], start_crash_steps: int = 5) -> list[dict]:
    """Per life: crashes, targets, first crash, crashes by colour, start crashes."""
    s = stats.crash_summary(table["outcome"], table["colour"], start_crash_steps, table["step"])
    return stats.per_run_rows(s)


def longrun(champion_path: str | Path, epochs: int, schedule: str, out: str | Path, *,
            seed: int = 0, learning: bool = True, force: bool = False,
            progress: bool = True) -> dict:
    """``anticipate longrun``: one champion's long life into ``out`` (life.npz, life.csv,
    summary.json)."""
    champ = runs.load_champion(champion_path)
    parse_schedule(schedule).colours(epochs)  # fail early on a bad or too short schedule
    out = Path(out)
    ident = json.dumps({"champion": champ.config_hash, "genome": champ.genome.tolist(),
                        "epochs": epochs, "schedule": schedule, "seed": seed, "learning": learning})
    marker = out / "longrun.json"
    out.mkdir(parents=True, exist_ok=True)
    if marker.exists() and files.read_input(marker, "long life's record").decode(
            "utf-8", "replace") != ident:
        if not force:
            raise files.RunError(f"{out} holds another long life; choose another --out or --force")
        for f in ("life.npz", "life.npz.partial.npz", "life.csv", "summary.json"):
            (out / f).unlink(missing_ok=True)
    files.atomic_write_text(marker, ident)
    table = long_lives([champ], epochs, schedule, out / "life.npz", seed=seed, learning=learning,
                       progress=progress, label=f"longrun {champ.arch}")
    write_life_table(table, 0, out / "life.csv")
    summary = life_summary(table, champ.config.world.start_crash_steps)[0]
    summary.update(architecture=champ.arch, epochs=epochs, schedule=schedule, learning=learning,
                   champion=str(champion_path))
    if champ.config.task.kind != "target":  # what the epochs scored under this task
        summary.update(task=champ.config.task.kind,
                       mean_epoch_score=float(table["fitness"][0].mean()))
    files.atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


# ------------------------------------------------------------------------------ trajectories

def trajectories(champion: runs.Champion, starts: int, adapt: str, out_npz: str | Path, *,
                 seed: int = 0, progress: bool = True) -> dict[str, np.ndarray]:
    """Fig. 6: from ``starts`` start points, one epoch with the genome's weights and one after
    adapting along the schedule ``adapt`` (e.g. ``white:100``), each in dark and white walls.

    Stores ``traces_{initial,adapted}_{dark,white}`` [start, step, field] (fields
    :data:`kernel.TRACE_FIELDS`) and the outcomes; the adapted weights come from a learning
    life along ``adapt`` (its own start draws).
    """
    out_npz = Path(out_npz)
    if out_npz.exists():
        return files.load_npz(out_npz, ("traces_initial_dark",), "trajectories")
    out_npz.parent.mkdir(parents=True, exist_ok=True)
    cfg = champion.config
    ctrl = controllers.get(champion.arch)
    sched = parse_schedule(adapt)
    n_adapt = sched.covered_epochs
    if n_adapt is None:
        raise files.RunError(f"--adapt {adapt!r} must be a fixed number of epochs, e.g. white:100")
    params = KernelParams.from_config(cfg)
    adapt_life = kernel.run_lives(ctrl, champion.genome[None], sched.colours(n_adapt),
                                    life_keys((seed, LONG_STARTS, 1), 1),
                                    life_keys((seed, LONG_NOISE, 1), 1), params,
                                    threads=cfg.run.threads)
    keys = life_keys((seed, TRAJECTORY_STARTS), starts)
    result: dict[str, np.ndarray] = {"adapt": np.array(adapt),
                                     "adapted_weights": adapt_life.final_weights[0]}
    for when, w in (("initial", champion.genome), ("adapted", adapt_life.final_weights[0])):
        for colour in (DARK, WHITE):
            genomes = np.repeat(w[None], starts, axis=0)
            r = kernel.run_lives(ctrl, genomes, np.array([colour], np.int8), keys, keys, params,
                                   trace=[(i, 0) for i in range(starts)], threads=cfg.run.threads)
            name = f"{when}_{COLOURS[colour]}"
            result[f"traces_{name}"] = r.traces
            result[f"outcome_{name}"] = r.outcome[:, 0]
    files.save_npz(out_npz, result)
    return result


def trajectory_panels(t: dict[str, np.ndarray], adapt: str,
                      moving_object: bool = False) -> dict[str, list[dict]]:
    """The two panels of Fig. 6 in the form :func:`plots.plot_trajectories` takes;
    ``moving_object``: the traces' ``target_x, target_y`` are a moving object's centre (the
    tracking task), drawn with each trajectory."""
    ix, iy = kernel.TRACE_FIELDS.index("x"), kernel.TRACE_FIELDS.index("y")
    ox, oy = traces.TR_TX, traces.TR_TY
    panels = {}
    for when, title in (("initial", "first epoch (genome's weights)"),
                        ("adapted", f"after {adapt} of adaptation")):
        trajs = []
        for colour in (DARK, WHITE):
            name = f"{when}_{COLOURS[colour]}"
            for i, tr in enumerate(t[f"traces_{name}"]):
                ok = np.isfinite(tr[:, ix])
                trajs.append(dict(x=tr[ok, ix], y=tr[ok, iy], colour=colour,
                                  crashed=bool(t[f"outcome_{name}"][i] == kernel.CRASH),
                                  label=COLOURS[colour]))
                if moving_object:
                    trajs[-1].update(object_x=tr[ok, ox], object_y=tr[ok, oy])
        panels[title] = trajs
    return panels


# ------------------------------------------------------------------------------ reproduce
