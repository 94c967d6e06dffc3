"""``final.png``: the map, each robot's true path in its own colour, and the markers left."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from circumnav.world.maps.draw import draw_map
from circumnav.world.picture_data import PictureData, picture_data
from circumnav.world.picture_layers import DPI, Layer, compose_layers, layers

#: The paths' place in the drawing order: the map below, markers, ends and start above.
PATH_Z = 3


def draw_run(
    session: Any,
    path: Path,
    *,
    title: str | None = None,
    metrics: dict[str, Any] | None = None,
) -> None:
    """Draw a finished (or stopped) run of ``session`` (a WorldSession) into ``path``.

    ``metrics`` (the run's, if already computed) gives the title; otherwise they are computed.
    """
    draw_picture(picture_data(session, title=title, metrics=metrics), path)


def draw_picture(data: PictureData, path: Path) -> None:
    """Draw what :func:`~circumnav.world.picture_data.picture_data` gathered into ``path``."""
    fig, _, _ = _figure(data, data.paths)
    # Laid out once: without this, savefig lays it out again, by drawing everything once more.
    fig.set_layout_engine(None)
    fig.savefig(path)
    plt.close(fig)


def draw_layer(layer: Layer) -> np.ndarray:
    """``layer`` drawn as an ``(h, w, 4)`` RGBA array: the same figure, laid out the same way,
    showing only the layer's share of it (transparent elsewhere unless it is the bottom)."""
    fig, below, above = _figure(layer.data, layer.data.paths)
    fig.patch.set_visible(layer.bottom)
    for artist in below:
        artist.set_visible(layer.bottom)
    for artist in above:
        artist.set_visible(layer.top)
    fig.set_layout_engine(None)
    fig.canvas.draw()
    rgba = np.array(fig.canvas.buffer_rgba(), dtype=np.uint8, copy=True)
    plt.close(fig)
    return rgba


def draw_layered(data: PictureData, path: Path, parts: int) -> None:
    """The picture the worker processes draw together in ``parts`` layers, drawn here alone
    (the same bytes)."""
    compose_layers([draw_layer(layer) for layer in layers(data, parts)], path)


def _figure(data: PictureData, paths: list[tuple[int, Any]]) -> Any:
    """The laid-out figure of ``data`` with ``paths`` drawn, and what it drew below the paths
    and above them (for :func:`draw_layer`; the title counts as above)."""
    fig, ax = plt.subplots(figsize=(8, 8), dpi=DPI)
    before = set(ax.get_children())
    draw_map(ax, data.map, bitangents=False)
    n = data.n_robots
    cmap = plt.get_cmap("hsv" if n > 10 else "tab10")
    if data.discs:
        _draw_discs(ax, data, cmap)
    else:
        _draw_paths(ax, paths, n, cmap)
    _draw_markers(ax, data)
    if not data.discs:
        # Where each robot ended: one artist for all (an artist per robot is most of the
        # drawing time with hundreds of robots, for the same pixels).
        ends = data.ends
        ax.plot([p[0] for p in ends], [p[1] for p in ends], "o", ms=3, color="k", zorder=5)
    sx, sy = data.start
    ax.plot(sx, sy, "s", ms=9, mfc="none", mec="red", mew=1.5, zorder=6, label="start")
    ax.set_title(data.title or "", fontsize=9)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    drawn = set(ax.get_children()) - before
    below = [a for a in drawn if a.get_zorder() < PATH_Z]
    above = [a for a in drawn if a.get_zorder() > PATH_Z] + [ax.title]
    return fig, below, above


def _colour(cmap: Any, i: int, n: int) -> Any:
    return cmap(i / max(1, n) if n > 10 else i % 10)


def _draw_paths(ax: Any, paths: list[tuple[int, Any]], n: int, cmap: Any) -> None:
    """Each robot's true path in its own colour, as one collection (drawn like one line per
    robot: same widths, joins, caps, transparency and order)."""
    from matplotlib.collections import LineCollection

    if not paths:
        return
    ax.add_collection(
        LineCollection(
            [pts for _, pts in paths],
            colors=[_colour(cmap, i, n) for i, _ in paths],
            linewidths=1.0,
            alpha=0.8,
            zorder=PATH_Z,
            capstyle="projecting",
            joinstyle="round",
        ),
        autolim=False,
    )


def _draw_markers(ax: Any, data: PictureData) -> None:
    """The markers left, one artist per kind of marker."""
    for start, spots in ((True, data.start_markers), (False, data.markers)):
        if spots:
            ax.plot(
                [p[0] for p in spots],
                [p[1] for p in spots],
                linestyle="none",
                marker="*" if start else "o",
                ms=8 if start else 4,
                color="gold" if start else "tab:green",
                mec="k",
                mew=0.4,
                zorder=4,
            )


def _draw_discs(ax: Any, data: PictureData, cmap: Any) -> None:
    """Disc robots: each body's trajectory (its centre at every control step it moved, so the
    deformations by the velocity obstacles show, Fig 19) and the disc itself to scale where it
    stands at the end (a team standing aside shows its line formation, Sec 6.3 item 3)."""
    from matplotlib.patches import Circle

    radius = data.radius
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for d in data.discs:
        xs = [d.end[0], *(p[0] for p in d.trace)]
        ys = [d.end[1], *(p[1] for p in d.trace)]
        x0, x1 = min(x0, min(xs) - 2 * radius), max(x1, max(xs) + 2 * radius)
        y0, y1 = min(y0, min(ys) - 2 * radius), max(y1, max(ys) + 2 * radius)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    for i, d in enumerate(data.discs):
        colour = _colour(cmap, i, data.n_robots)
        if d.trace:
            ax.plot([p[0] for p in d.trace], [p[1] for p in d.trace], color=colour, lw=0.8,
                    alpha=0.8, zorder=3)  # fmt: skip
        ax.add_patch(
            Circle(d.end, radius, facecolor=colour, edgecolor="k", lw=0.5, alpha=0.6, zorder=5)
        )
