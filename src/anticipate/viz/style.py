"""How the package's figures look and how they are written: one source for every figure module.

Figures are built on :class:`matplotlib.figure.Figure` directly, never through ``pyplot``: no
GUI backend, no global figure registry, nothing shown, safe to call from worker threads.
Sizes are fixed (:data:`DPI`, the ``figsize`` of each figure), so a PNG is ``figsize * DPI``
pixels.  Files are rendered in memory and written atomically (:mod:`anticipate.files`): a
full disk or a kill never leaves half a figure under its name, and the same figure gives the
same bytes (no dates, no software stamp, a fixed SVG hash salt).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from anticipate.files import atomic_write_bytes

__all__ = ["CRASH_COLOUR", "DARK_GREY", "DPI", "TARGET_COLOUR", "WALL_CMAP", "figure",
           "figure_paths", "save_figure", "save_png"]

DPI = 120  # pixels per inch of every PNG
DARK_GREY = "0.3"  # how a dark wall is drawn
TARGET_COLOUR = "tab:blue"
CRASH_COLOUR = "tab:red"
WALL_CMAP = ListedColormap([DARK_GREY, "white"])  # index codes.DARK = 0, codes.WHITE = 1


def figure(figsize: tuple[float, float]) -> Figure:
    """A new figure of ``figsize`` inches at :data:`DPI`, laid out by matplotlib."""
    return Figure(figsize=figsize, dpi=DPI, layout="constrained")


def figure_paths(stem: str | Path) -> tuple[Path, Path]:
    """``stem.png`` and ``stem.svg`` (a ``.png`` or ``.svg`` suffix on ``stem`` is dropped)."""
    stem = Path(stem)
    if stem.suffix.lower() in (".png", ".svg"):
        stem = stem.with_suffix("")
    return Path(f"{stem}.png"), Path(f"{stem}.svg")


def save_figure(fig: Figure, stem: str | Path) -> list[Path]:
    """``fig`` as ``stem.png`` and ``stem.svg``; returns their paths."""
    png, svg = figure_paths(stem)
    png.parent.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context({"svg.hashsalt": "anticipate", "svg.fonttype": "none"}):
        for path, kw in ((png, dict(format="png", dpi=DPI, metadata={"Software": None})),
                         (svg, dict(format="svg", metadata={"Date": None}))):
            buf = io.BytesIO()
            fig.savefig(buf, **kw)
            atomic_write_bytes(path, buf.getvalue())
    return [png, svg]


def save_png(fig: Figure, path: str | Path, tight: bool = False) -> Path:
    """``fig`` as one PNG at ``path`` (``tight``: cropped to what is drawn, for figures made
    by other libraries' plotting functions); returns the path."""
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None},
                **({"bbox_inches": "tight"} if tight else {}))
    atomic_write_bytes(path, buf.getvalue())
    return path
