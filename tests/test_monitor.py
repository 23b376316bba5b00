"""``anticipate monitor`` (issue 12, item 3): the monitored life is longrun's life, bit for bit;
weights.npz and monitor.csv hold what an independent computation gives; bad input is one line.
"""

from __future__ import annotations

import numpy as np
import pytest

from anticipate import config as config_mod
from anticipate import controllers, files, kernel
from anticipate.cli import main
from anticipate.controllers import aaa
from anticipate.kernel import KernelParams
from anticipate.protocol import longlife, monitor, runs
from anticipate.sim._math import sigmoid_reference
from anticipate.viz import monitor_figures

SCHEDULE = "alternate:3"


def random_champion(path, arch: str, seed: int = 1, scale: float = 2.0):
    """A champion.npz of ``arch`` with a random genome (no evolution: any registered
    architecture, those added later included), 200-step epochs."""
    cfg = config_mod.load_config("quick", overrides=[f"controller.arch={arch}",
                                                     "world.epoch_steps=200"])
    n = controllers.get(arch).n_genes
    genome = np.random.default_rng(seed).uniform(-scale, scale, n)
    runs.save_champion(path, runs.Champion(genome, arch, cfg, config_mod.config_hash(cfg),
                                           np.zeros(1), 0.0, seed))
    return path


def test_record_epochs():
    assert monitor.record_epochs(10, 1).tolist() == list(range(10))
    assert monitor.record_epochs(10, 4).tolist() == [3, 7, 9]
    assert monitor.record_epochs(8, 4).tolist() == [3, 7]
    assert monitor.record_epochs(3, 3).tolist() == [2]


@pytest.mark.parametrize("learning", [True, False])
@pytest.mark.parametrize("every", [1, 7])
def test_monitored_life_is_bit_identical_to_longrun(champion, tmp_path, learning, every):
    """The same champion, schedule and seed: every per-epoch value and the final weights of
    the monitored life equal longrun's (longlife.long_lives), with trace epochs cutting the
    segments too."""
    c = runs.load_champion(champion)
    ref = longlife.long_lives([c], 40, SCHEDULE, tmp_path / "life.npz", seed=3, learning=learning,
                           progress=False)
    life = monitor.monitored_life(c, 40, SCHEDULE, seed=3, learning=learning, every=every,
                                  trace_epochs=[5, 17])
    for k in ("outcome", "step", "fitness", "error", "weight_norm"):
        assert np.array_equal(getattr(life, k), ref[k][0]), k
    assert np.array_equal(life.colour, ref["colour"])
    assert np.array_equal(life.weights[-1], ref["final_weights"][0])


def test_monitor_cli_writes_what_longrun_would(champion, tmp_path):
    """Smoke test of the command on a tiny budget; its life is `anticipate longrun`'s (the
    files of both commands agree), weights.npz has the documented shape and layout."""
    out, ref = tmp_path / "mon", tmp_path / "long"
    args = ["--epochs", "12", "--schedule", SCHEDULE, "--seed", "2"]
    assert main(["monitor", str(champion), *args, "--trace-epochs", "0,7", "--out", str(out),
                 "--quiet"]) == 0
    assert main(["longrun", str(champion), *args, "--out", str(ref), "--quiet"]) == 0
    for name in monitor.MONITOR_FILES:
        assert (out / name).is_file(), name
    w = files.load_npz(out / "weights.npz", ("weights",), "weights")
    c = runs.load_champion(champion)
    ctrl = controllers.get(c.arch)
    assert w["weights"].dtype == np.float32 and w["weights"].shape == (12, ctrl.n_genes)
    assert w["epoch"].tolist() == list(range(12))
    assert w["block_name"].tolist() == [b.name for b in ctrl.blocks]
    assert w["block_start"].tolist() == [b.start for b in ctrl.blocks]
    assert (w["block_rows"] * w["block_cols"]).sum() == ctrl.n_genes
    assert np.array_equal(w["genome"], c.genome.astype(np.float32).astype(np.float64))
    life = files.load_npz(ref / "life.npz", ("outcome",), "life")
    assert np.array_equal(w["weights"][-1], life["final_weights"][0].astype(np.float32))
    assert np.array_equal(w["outcome"], life["outcome"][0])
    csv, lcsv = files.read_csv(out / "monitor.csv"), files.read_csv(ref / "life.csv")
    for a, b in (("outcome", "outcome"), ("step", "step"), ("colour", "colour"),
                 ("error", "prediction_error"), ("weight_norm", "weight_norm")):
        assert np.array_equal(csv[a], lcsv[b]), a
    for p in ("monitor_weights.png", "monitor_traces.png"):
        assert (out / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # rerunning the same command is accepted; another life in the same --out is not
    assert main(["monitor", str(champion), *args, "--trace-epochs", "0,7", "--out", str(out),
                 "--quiet"]) == 0


def _blocks_by_hand(weights: np.ndarray, genome: np.ndarray, ctrl) -> dict[str, np.ndarray]:
    out = {}
    prev = np.vstack([genome, weights[:-1]])
    for b in ctrl.blocks:
        sl = slice(b.start, b.start + b.rows * b.cols)
        out[f"{b.name}_norm"] = np.array([np.linalg.norm(r[sl]) for r in weights])
        out[f"{b.name}_drift"] = np.array([np.linalg.norm(r[sl] - genome[sl]) for r in weights])
        out[f"{b.name}_change"] = np.array([max(abs(x - y) for x, y in zip(r[sl], q[sl],
                                                                           strict=True))
                                            for r, q in zip(weights, prev, strict=True)])
    return out


def test_monitor_csv_against_an_independent_computation(champion, tmp_path):
    """Every per-block column of monitor.csv, recomputed from weights.npz by plain loops
    (norm, distance from the genome, largest change since the previous record), with
    --every 3: rows off the records are blank, and the change is since the previous record."""
    out = tmp_path / "mon"
    assert main(["monitor", str(champion), "--epochs", "11", "--schedule", SCHEDULE, "--every",
                 "3", "--out", str(out), "--quiet"]) == 0
    w = files.load_npz(out / "weights.npz", ("weights",), "weights")
    assert w["epoch"].tolist() == [2, 5, 8, 10]
    ctrl = controllers.get(str(w["arch"]))
    lines = (out / "monitor.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:7] == list(monitor.CSV_BASE)
    assert header[7:] == [f"{b.name}_{k}" for b in ctrl.blocks for k in ("norm", "drift",
                                                                         "change")]
    rows = [line.split(",") for line in lines[1:]]
    assert [r[0] for r in rows] == [str(e) for e in range(11)]
    ref = _blocks_by_hand(w["weights"].astype(np.float64), w["genome"], ctrl)
    for e, r in enumerate(rows):
        cells = dict(zip(header, r, strict=True))
        if e not in (2, 5, 8, 10):
            assert all(cells[k] == "" for k in header[7:]), e
            continue
        i = [2, 5, 8, 10].index(e)
        for k in header[7:]:
            assert float(cells[k]) == pytest.approx(ref[k][i], rel=1e-12, abs=1e-15), (e, k)
    # the weights at a record are those of the every-1 life at that epoch
    c = runs.load_champion(champion)
    one = monitor.monitored_life(c, 11, SCHEDULE, every=1)
    assert np.array_equal(w["weights"], one.weights[[2, 5, 8, 10]].astype(np.float32))
    assert any(ref[f"{b.name}_drift"][-1] > 0 for b in ctrl.blocks)  # AAA learns


def test_frozen_life_never_moves(champion):
    c = runs.load_champion(champion)
    life = monitor.monitored_life(c, 6, SCHEDULE, learning=False)
    t = monitor.block_table(life)
    assert np.array_equal(life.weights, np.repeat(life.genome[None], 6, axis=0))
    assert all(np.all(t[k] == 0) for k in t if not k.endswith("_norm"))


@pytest.mark.parametrize("arch", list(controllers.ARCHITECTURES))
def test_every_registered_architecture_is_monitorable(tmp_path, arch):
    """Monitor reads the layout from Controller.blocks and the watched rows from
    Controller.watch: any registered controller works, showing what it has."""
    ch = random_champion(tmp_path / "champion.npz", arch)
    c = runs.load_champion(ch)
    ctrl = controllers.get(arch)
    life = monitor.monitored_life(c, 4, SCHEDULE, trace_epochs=[0, 3])
    assert life.weights.shape == (4, ctrl.n_genes)
    assert life.trace_fields == (*kernel.TRACE_FIELDS, *(n for n, _ in ctrl.watch))
    assert life.traces.shape == (2, 200, len(life.trace_fields))
    out = tmp_path / "figs"
    paths = monitor_figures.plot_monitor(life, monitor.block_table(life), out)
    assert len(paths) == 4 and all(p.stat().st_size > 1000 for p in paths)


def test_trace_figure_shows_watched_rows_it_cannot_pair(champion, tmp_path):
    """A watched row that is neither a predicted input nor a teacher's target (e.g. a
    predicted hidden unit) gets a panel of its own."""
    import dataclasses

    life = monitor.monitored_life(runs.load_champion(champion), 2, SCHEDULE, trace_epochs=[1])
    renamed = tuple(n.replace("predicted_in", "predicted_h") for n in life.trace_fields)
    base = monitor_figures.plot_traces(life, tmp_path / "a.png")
    other = monitor_figures.plot_traces(dataclasses.replace(life, trace_fields=renamed),
                                      tmp_path / "b.png")
    from PIL import Image

    with Image.open(base) as a, Image.open(other) as b:
        assert b.size[0] > a.size[0] and b.size[1] == a.size[1]


def test_aaa_predictions_match_the_numpy_reference(tmp_path):
    """On an epoch's first step AAA does not learn, so the prediction it records there is the
    reference forward pass of the weights at the epoch's start (the genome at epoch 0)."""
    c = runs.load_champion(random_champion(tmp_path / "c.npz", "aaa"))
    life = monitor.monitored_life(c, 3, SCHEDULE, trace_epochs=[0, 2], every=1)
    f = {n: i for i, n in enumerate(life.trace_fields)}
    for tr, w in ((life.traces[0], life.genome), (life.traces[1], life.weights[1])):
        s = tr[0, [f[f"in{i}"] for i in range(4)]]
        a, p = aaa.predict_reference(w, s)
        np.testing.assert_allclose(tr[0, [f["out0"], f["out1"]]], a, atol=2e-6)
        np.testing.assert_allclose(tr[0, [f[f"predicted_in{i}"] for i in range(4)]], p,
                                   atol=2e-6)


def test_autoteaching_teacher_is_the_fixed_teacher_network(tmp_path):
    """The auto-teaching teacher never learns: at every step its recorded targets are
    sigmoid(W_t [s, 1]) of the genome's teacher weights."""
    c = runs.load_champion(random_champion(tmp_path / "c.npz", "autoteaching"))
    life = monitor.monitored_life(c, 2, SCHEDULE, trace_epochs=[1])
    f = {n: i for i, n in enumerate(life.trace_fields)}
    tr = life.traces[0]
    n = int(np.isfinite(tr[:, f["step"]]).sum())
    wt = controllers.get("autoteaching").matrices(life.genome)["Wt"]
    s = np.hstack([tr[:n, [f[f"in{i}"] for i in range(4)]], np.ones((n, 1))])
    np.testing.assert_allclose(tr[:n, [f["teacher_out0"], f["teacher_out1"]]],
                               sigmoid_reference(s @ wt.T), atol=2e-6)


def test_replay_refuses_a_trace_it_does_not_reproduce(champion):
    c = runs.load_champion(champion)
    life = monitor.monitored_life(c, 1, SCHEDULE, trace_epochs=[0])
    tr = life.traces[0, :, :kernel.N_TRACE].copy()
    tr[3, kernel.TRACE_FIELDS.index("in1")] += 0.25  # not what the kernel sensed
    with pytest.raises(RuntimeError, match="differs from the kernel at step"):
        monitor.replay_epoch(controllers.get(c.arch), life.genome, tr,
                             monitor.rate_rows(KernelParams.from_config(c.config), True))


@pytest.mark.parametrize("extra, needle", [
    (["--every", "0"], "--every: 0; allowed: an integer in [1, 12]"),
    (["--every", "13"], "--every: 13; allowed: an integer in [1, 12]"),
    (["--trace-epochs", "0,12"], "--trace-epochs: 12; allowed: comma-separated epochs in "
                                 "[0, 11]"),
    (["--trace-epochs", "3,x"], "--trace-epochs: 'x'"),
    (["--trace-epochs", "-1"], "--trace-epochs: -1"),
    (["--schedule", "white:5"], "--schedule"),
    (["--epochs", "0"], "--epochs: 0"),
])
def test_monitor_bad_input_is_one_line(champion, tmp_path, capsys, extra, needle):
    args = ["monitor", str(champion), "--epochs", "12", "--schedule", SCHEDULE,
            "--out", str(tmp_path / "m"), "--quiet"]
    assert main([*args, *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err, err


def test_monitor_refuses_another_life_in_its_out(champion, tmp_path, capsys):
    out = str(tmp_path / "m")
    base = ["monitor", str(champion), "--schedule", SCHEDULE, "--out", out, "--quiet"]
    assert main([*base, "--epochs", "3"]) == 0
    assert main([*base, "--epochs", "4"]) == 2
    assert "holds another monitored life" in capsys.readouterr().err
    assert main([*base, "--epochs", "4", "--force"]) == 0
