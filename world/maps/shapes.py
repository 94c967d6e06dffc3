"""Polygon shapes for the map generators: bars, L, U, T, combs, diamonds, random convex polygons.

Every shape is a counter-clockwise list of vertices around the origin inside the square
``[-1, 1]^2`` (so a generator can scale it into a cell of known size), simple, with non-zero area.
"""

from __future__ import annotations

import math

import numpy as np

Point = tuple[float, float]
Shape = list[Point]


def square() -> Shape:
    return [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]


def diamond() -> Shape:
    return [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)]


def bar(thickness: float = 0.2) -> Shape:
    t = thickness
    return [(-1.0, -t), (1.0, -t), (1.0, t), (-1.0, t)]


def ell(t: float = 0.3) -> Shape:
    return [
        (-1.0, -1.0),
        (1.0, -1.0),
        (1.0, -1.0 + t),
        (-1.0 + t, -1.0 + t),
        (-1.0 + t, 1.0),
        (-1.0, 1.0),
    ]


def you(t: float = 0.3) -> Shape:
    """A U opening upwards: a bitangent crosses its mouth (Fig 4)."""
    return [
        (-1.0, -1.0),
        (1.0, -1.0),
        (1.0, 1.0),
        (1.0 - t, 1.0),
        (1.0 - t, -1.0 + t),
        (-1.0 + t, -1.0 + t),
        (-1.0 + t, 1.0),
        (-1.0, 1.0),
    ]


def tee(t: float = 0.3) -> Shape:
    h = t / 2.0
    return [
        (-h, -1.0),
        (h, -1.0),
        (h, 1.0 - t),
        (1.0, 1.0 - t),
        (1.0, 1.0),
        (-1.0, 1.0),
        (-1.0, 1.0 - t),
        (-h, 1.0 - t),
    ]


def comb(teeth: int = 3, t: float = 0.3) -> Shape:
    """A spine along the bottom with ``teeth`` prongs pointing up."""
    pts: Shape = [(-1.0, -1.0), (1.0, -1.0)]
    width = 2.0 / (2 * teeth - 1)
    # Walk the top side from right to left: prong, gap, prong, ...
    x = 1.0
    for k in range(teeth):
        pts.append((x, 1.0))
        pts.append((x - width, 1.0))
        x -= width
        if k < teeth - 1:
            pts.append((x, -1.0 + t))
            pts.append((x - width, -1.0 + t))
            x -= width
    return pts


def random_convex(rng: np.random.Generator, n: int | None = None) -> Shape:
    """A convex polygon with 3..8 vertices on a random ellipse (sorted angles keep it convex)."""
    k = int(n if n is not None else rng.integers(3, 9))
    while True:
        angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, size=k))
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * math.pi]))
        if gaps.max() < math.pi * 0.95 and gaps.min() > 0.05:
            break
    a, b = 1.0, float(rng.uniform(0.4, 1.0))
    return [(a * math.cos(t), b * math.sin(t)) for t in angles]


def rotate(shape: Shape, angle: float) -> Shape:
    c, s = math.cos(angle), math.sin(angle)
    return [(c * x - s * y, s * x + c * y) for x, y in shape]


def rotate_quarter(shape: Shape, turns: int) -> Shape:
    """Rotate by multiples of 90 degrees exactly (lattice maps stay on the lattice)."""
    out = shape
    for _ in range(turns % 4):
        out = [(-y, x) for x, y in out]
    return out


def place(shape: Shape, cx: float, cy: float, scale: float) -> Shape:
    return [(cx + scale * x, cy + scale * y) for x, y in shape]


def radius(shape: Shape) -> float:
    """Distance from the origin to the farthest vertex."""
    return max(math.hypot(x, y) for x, y in shape)
