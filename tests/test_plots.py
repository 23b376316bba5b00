"""Tests of anticipate.viz.plots: every figure writes a valid PNG and SVG of the expected size."""

from __future__ import annotations

import os
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest

from anticipate.protocol.stats import crash_rate
from anticipate.sim.schedule import DARK, WHITE, parse_schedule
from anticipate.viz import plots
from anticipate.viz.plots import (
    plot_crash_rate,
    plot_lifetime_bars,
    plot_online_fitness,
    plot_trajectories,
)
from anticipate.viz.style import DPI


def check_written(paths, stem, size_in):
    """Both files exist and are non-empty, the PNG decodes, its pixels are figsize * DPI,
    and the SVG is an SVG document."""
    png, svg = paths
    assert png == stem.with_name(stem.name + ".png") and svg == stem.with_name(stem.name + ".svg")
    assert png.stat().st_size > 1000 and svg.stat().st_size > 1000
    img = mpimg.imread(png)
    w, h = size_in
    assert img.shape[:2] == (round(h * DPI), round(w * DPI))
    assert img.shape[2] in (3, 4)
    assert float(img[..., :3].std()) > 0.01  # not a blank image
    assert b"<svg" in svg.read_bytes()[:2000]


def lifetime(n, seed=0):
    rng = np.random.default_rng(seed)
    outcome = rng.choice([0, 1, 2], size=n, p=[0.4, 0.35, 0.25]).astype(np.int8)
    step = rng.integers(1, 501, size=n)
    colour = parse_schedule("alternate:10").colours(n)
    return outcome, step, colour


def test_imports_neither_pyplot_nor_simulation():
    """plots, stats and schedule load no pyplot (no GUI state) and nothing of the simulation
    (no numba kernel): checked in a fresh interpreter."""
    code = (
        "import sys, anticipate.viz.plots, anticipate.protocol.stats, anticipate.sim.schedule\n"
        "bad = [m for m in ('matplotlib.pyplot', 'numba', 'anticipate.kernel', "
        "'anticipate.sim.sensing', 'anticipate.sim.world') if m in sys.modules]\n"
        "print(bad)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    assert res.stdout.strip() == "[]", res.stdout + res.stderr


def test_online_fitness(tmp_path):
    """Fig. 1-left / 4-left: both architectures, best and mean, bands, the paper's plateau."""
    rng = np.random.default_rng(0)
    g = np.arange(60)
    curves = {
        arch: {"best": 2500 * (1 - np.exp(-g / 15)) + rng.normal(0, 80, (11, 60)),
               "mean": 1400 * (1 - np.exp(-g / 15)) + rng.normal(0, 40, (11, 60))}
        for arch in ("autoteaching", "aaa")
    }
    stem = tmp_path / "fig1_left"
    check_written(plot_online_fitness(curves, stem), stem, (7.0, 3.5))
    stem2 = tmp_path / "sub" / "fig4_left"  # parent folders are created
    check_written(plot_online_fitness({"aaa": curves["aaa"]}, stem2, paper_plateau=None, band="sd"),
                  stem2, (7.0, 3.5))
    with pytest.raises(ValueError):
        plot_online_fitness({"aaa": {"best": curves["aaa"]["best"]}}, stem)


def test_lifetime_bars_1000(tmp_path):
    """Fig. 2: 1000 epochs with a zoom on the first 50 epochs."""
    stem = tmp_path / "fig2"
    out, st, col = lifetime(1000)
    check_written(plot_lifetime_bars(out, st, col, stem, title="typical"), stem, (8.0, 3.5))


def test_lifetime_bars_no_zoom_and_all_timeouts(tmp_path):
    """Without zoom, and with only timeouts (nothing to draw but the colour strip), it writes."""
    stem = tmp_path / "quiet"
    out = np.zeros(30, dtype=np.int8)
    paths = plot_lifetime_bars(out, np.full(30, 500), np.zeros(30, np.int8), stem, zoom=None)
    check_written(paths, stem, (8.0, 3.5))
    with pytest.raises(ValueError):
        plot_lifetime_bars(out, np.full(29, 500), np.zeros(30, np.int8), stem)


def test_lifetime_bars_50000_epochs_small(tmp_path):
    """A 50,000-epoch life gives a small SVG: the bars are binned to an envelope and
    rasterized, so the SVG holds a few hundred paths and an image, not a path per epoch."""
    out, st, col = lifetime(50_000, seed=1)
    stem = tmp_path / "long"
    paths = plot_lifetime_bars(out, st, col, stem, title="50,000 epochs")
    check_written(paths, stem, (8.0, 3.5))
    svg = paths[1].read_text()
    assert svg.count("<path") < 1000 and "<image" in svg
    assert paths[1].stat().st_size < 2_000_000


def test_envelope_is_what_overdrawn_bars_show():
    """Binning keeps, per bin, the highest target bar and the deepest crash bar."""
    values = np.array([10.0, -3.0, 0.0, 50.0, -7.0, 0.0, 0.0])
    x, pos, neg, pos_frac, neg_frac, width = plots._envelope(values, max_lines=3)
    assert width == 3
    assert pos.tolist() == [10.0, 50.0, 0.0] and neg.tolist() == [-3.0, -7.0, 0.0]
    assert x.tolist() == [1.0, 4.0, 6.0]
    np.testing.assert_allclose(pos_frac, [1 / 3, 1 / 3, 0.0])
    np.testing.assert_allclose(neg_frac, [1 / 3, 1 / 3, 0.0])


def test_crash_rate_plot(tmp_path):
    """Fig. 5: one step line per scenario, x in epochs."""
    rng = np.random.default_rng(2)
    out = rng.choice([0, 1, 2], size=(3, 1000)).astype(np.int8)
    rates = {"100 white, 900 dark": crash_rate(out, 100),
             "100 white, alternate 100": crash_rate(out, 100) / 2}
    stem = tmp_path / "fig5"
    check_written(plot_crash_rate(rates, 100, stem), stem, (7.0, 3.5))
    stem2 = tmp_path / "fig5b"
    check_written(plot_crash_rate({"x": crash_rate(out[:, :950], 100)}, 100, stem2, n_epochs=950),
                  stem2, (7.0, 3.5))


def trajectory(colour, crashed, phase):
    th = np.linspace(0, 6, 150)
    return {"x": 0.3 + 0.2 * np.cos(th + phase) * th / 6,
            "y": 0.1 + 0.08 * np.sin(th + phase) * th / 6,
            "colour": colour, "crashed": crashed, "label": f"start {phase}"}


def test_trajectories_two_panels(tmp_path):
    """Fig. 6: 'initial' and 'after 100 epochs' side by side (dark thick, white thin, crash x)."""
    panels = {
        "first epoch": [trajectory(DARK, False, 0), trajectory(WHITE, False, 1)],
        "after 100 epochs in white": [trajectory(DARK, True, 0), trajectory(WHITE, False, 1)],
    }
    stem = tmp_path / "fig6"
    paths = plot_trajectories(panels, stem, title="Fig. 6")
    width = 7.0
    height = 1 * (0.85 * (width / 2) * 0.2 / 0.6 + 0.6) + 0.6
    check_written(paths, stem, (width, height))


def test_trajectories_one_panel(tmp_path):
    """A plain list of trajectories is one panel; the stem may carry a .png suffix."""
    stem = tmp_path / "single"
    paths = plot_trajectories([trajectory(DARK, True, 2)], tmp_path / "single.png", title="")
    height = 0.85 * 7.0 * 0.2 / 0.6 + 0.6 + 0.6
    check_written(paths, stem, (7.0, height))
