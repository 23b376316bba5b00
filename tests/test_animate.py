"""``anticipate animate`` (issue 12, item 4): a GIF of the kernel's life, the frames planned
from its traced epochs, and one-line errors for what cannot be written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from anticipate.cli import main
from anticipate.protocol import longlife, monitor, runs
from anticipate.viz import animation

ROOT = Path(__file__).resolve().parents[1]


def test_life_schedule():
    assert monitor.life_schedule("white:100", "dark", 101) == "white:100,dark:1"
    assert monitor.life_schedule("white:100", "white", 150) == "white:100,white:50"
    assert monitor.life_schedule("white:100", "dark", 100) == "white:100"
    assert monitor.life_schedule("alternate:10", "dark", 500) == "alternate:10;start=dark"


def test_frame_plan_takes_every_kth_step_and_each_last_one(champion):
    c = runs.load_champion(champion)
    life = monitor.monitored_life(c, 3, "white:3", trace_epochs=[0, 2])
    n = [int(np.isfinite(tr[:, 0]).sum()) for tr in life.traces]
    plan = animation.frame_plan(life, 40)
    assert len(plan) <= 40 + 2
    for i in (0, 1):
        steps = [t for j, t in plan if j == i]
        assert steps[0] == 0 and steps[-1] == n[i] - 1 and steps == sorted(set(steps))
    assert animation.frame_plan(life, 10_000) == [(i, t) for i in (0, 1) for t in range(n[i])]


def test_animate_cli_writes_a_gif_of_the_longrun_life(champion, tmp_path, capsys):
    """Smoke test on a tiny budget: a GIF with the planned frames; the epochs it shows end as
    they do in `anticipate longrun` of the same schedule (--adapt then --walls)."""
    out = tmp_path / "a.gif"
    assert main(["animate", str(champion), "--epochs", "0,3", "--adapt", "white:2", "--walls",
                 "dark", "--frames", "24", "--out", str(out), "--quiet"]) == 0
    said = capsys.readouterr().out
    assert out.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    with Image.open(out) as im:
        frames, size = im.n_frames, im.size
    assert 3 <= frames <= 26 and said.startswith(f"{frames} frames")
    assert size == (576, 331)  # 8 x 4.6 inches at 72 dpi
    ref = longlife.long_lives([runs.load_champion(champion)], 4, "white:2,dark:2",
                           tmp_path / "life.npz", progress=False)
    for e in (0, 3):
        outcome = ("timeout", "target", "crash")[int(ref["outcome"][0, e])]
        assert f"epoch {e} {outcome}" in said
    assert not list(tmp_path.glob(".*partial*"))


def test_mp4_without_ffmpeg_is_one_line(champion, tmp_path, capsys, monkeypatch):
    from matplotlib import animation

    real = animation.writers.is_available
    monkeypatch.setattr(animation.writers, "is_available",
                        lambda name: False if name == "ffmpeg" else real(name))
    out = tmp_path / "a.mp4"
    assert main(["animate", str(champion), "--epochs", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "needs ffmpeg" in err
    assert ".gif" in err and not out.exists()


@pytest.mark.skipif(not __import__("matplotlib.animation").animation.writers.is_available(
    "ffmpeg"), reason="ffmpeg is not installed")
def test_mp4_with_ffmpeg(champion, tmp_path):
    out = tmp_path / "a.mp4"
    assert main(["animate", str(champion), "--epochs", "0", "--frames", "8", "--out", str(out),
                 "--quiet"]) == 0
    assert out.stat().st_size > 1000


@pytest.mark.parametrize("extra, needle", [
    (["--out", "x.avi"], "unknown suffix '.avi'; allowed: .gif (Pillow) or .mp4 (ffmpeg)"),
    (["--epochs", "0,a"], "--epochs: 'a'"),
    (["--epochs", "-3"], "--epochs: -3"),
    (["--walls", "grey"], "--walls: 'grey'; allowed: dark, white"),
    (["--frames", "0"], "--frames: 0"),
    (["--adapt", "blue:3"], "--adapt"),
])
def test_animate_bad_input_is_one_line(champion, tmp_path, capsys, extra, needle):
    # argparse keeps an option's last value: the extra one replaces the good one
    args = ["animate", str(champion), "--epochs", "0", "--out", str(tmp_path / "a.gif"), *extra]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err, err
