"""``final.png`` drawn in layers by several processes: which layers, and stacking them.

Plain data and PIL only, no matplotlib: the oracle splits the picture and stacks the layers its
workers drew (:mod:`circumnav.world.picture_worker`) without importing the drawing code, which
costs half a second. Drawing a layer is :func:`circumnav.world.picture.draw_layer`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from circumnav.world.picture_data import PictureData

#: Dots per inch of ``final.png`` (8 x 8 inches).
DPI = 110
#: Paths of at least this many points in all are drawn in layers by several processes: 1,000
#: robots' paths on a 1,024-obstacle lattice (780,000 points) took 6.5 s to draw alone.
LAYERED_POINTS = 200_000


def layer_count(data: PictureData, workers: int) -> int:
    """How many layers ``final.png`` of ``data`` is drawn in by ``workers`` processes: one,
    unless the paths are long enough for the drawing to be worth sharing (each layer lays out
    the whole figure again)."""
    if workers < 2 or data.discs or sum(len(p) for _, p in data.paths) < LAYERED_POINTS:
        return 1
    return min(workers, len(data.paths))


@dataclass(frozen=True)
class Layer:
    """One layer of a picture drawn in layers: its share of the paths (a run of robots in
    order), and whether it holds what lies below the paths (background, map) and above them
    (markers, ends, start, title)."""

    data: PictureData
    bottom: bool
    top: bool


def layers(data: PictureData, parts: int) -> list[Layer]:
    """``data`` split into ``parts`` layers of about equal numbers of path points, which
    :func:`compose_layers` stacks, first at the bottom, into the picture of ``data``."""
    sizes = np.cumsum([len(p) for _, p in data.paths])
    total = int(sizes[-1]) if len(sizes) else 0
    cuts = [0, *(int(np.searchsorted(sizes, total * k / parts)) + 1 for k in range(1, parts))]
    cuts = [min(c, len(data.paths)) for c in cuts] + [len(data.paths)]
    return [
        Layer(replace(data, paths=data.paths[cuts[k] : cuts[k + 1]]), k == 0, k == parts - 1)
        for k in range(parts)
    ]


def compose_layers(drawn: list[np.ndarray], path: Path) -> None:
    """Stack drawn layers (first at the bottom) into the PNG ``path``.

    The result is the picture :func:`draw_picture` draws up to rounding: stacking is the same
    "over" as drawing one path over another, but a layer keeps its colours in 8 bits apart from
    their coverage, so where a faint edge of one path crosses another the two can differ by a
    few levels (at a few hundred of 774,400 pixels by more, in 1,000 robots' picture).
    """
    from PIL import Image

    image = Image.fromarray(drawn[0], "RGBA")
    for layer in drawn[1:]:
        image = Image.alpha_composite(image, Image.fromarray(layer, "RGBA"))
    image.save(path, format="png", dpi=(DPI, DPI))
