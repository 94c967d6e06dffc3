"""Where the targets of a run are: the map's own, or seeded random points of the free space.

A target is a point of the free space (inside the boundary or the frame, outside every obstacle)
at least ``clearance`` from every obstacle -- the robot radius, 0 for point robots -- so that a
robot's body could be at it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry.base import BaseGeometry

from circumnav.protocol.errors import MapError
from circumnav.world.geometry.layout import build_layout
from circumnav.world.geometry.visibility import free_region
from circumnav.world.maps.model import Map, Point

#: Random draws per target before giving up (a free space too small for the clearance).
MAX_DRAWS = 10_000
_SEED_TAG = 0x7A26


def free_space(m: Map) -> BaseGeometry:
    """The free region of ``m``: inside the boundary or frame, outside every obstacle."""
    return free_region(build_layout(m.obstacles, m.boundary))


def allowed_region(m: Map, clearance: float) -> BaseGeometry:
    """Where a target may be: the free space shrunk by ``clearance`` (its interior if 0)."""
    free = free_space(m)
    if clearance > 0:
        free = free.buffer(-clearance)
    return free


def check_targets(
    m: Map, targets: Sequence[Point], *, clearance: float = 0.0, source: str | None = None
) -> None:
    """Raise :class:`MapError` (one line) for the first target that is not a valid place."""
    region = allowed_region(m, clearance)
    shapely.prepare(region)
    for i, (x, y) in enumerate(targets):
        if not (np.isfinite(x) and np.isfinite(y)):
            raise MapError(f"target {i} is not finite: ({x}, {y})", source=source)
        if not region.contains(ShapelyPoint(x, y)):
            where = f"at least {clearance:g} from every obstacle" if clearance > 0 else "free"
            raise MapError(
                f"target {i} at ({x:g}, {y:g}) is not in the free space ({where}, inside the "
                "boundary or the frame)",
                source=source,
            )


def place_targets(m: Map, n: int, *, seed: int, clearance: float = 0.0) -> tuple[Point, ...]:
    """``n`` seeded random points of the free space, at least ``clearance`` from the obstacles.

    Uniform over the allowed region (rejection sampling in its bounding box). The draw depends
    only on the map, ``n``, ``seed`` and ``clearance``.
    """
    if n <= 0:
        return ()
    region = allowed_region(m, clearance)
    if region.is_empty:
        raise MapError(f"no free space at least {clearance:g} from every obstacle for targets")
    shapely.prepare(region)
    x0, y0, x1, y1 = region.bounds
    rng = np.random.default_rng(np.random.SeedSequence([seed, _SEED_TAG, n]))
    out: list[Point] = []
    draws = 0
    while len(out) < n:
        draws += 1
        if draws > MAX_DRAWS * n:
            raise MapError(f"could not place {n} targets in the free space")
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        if region.contains(ShapelyPoint(x, y)):
            out.append((x, y))
    return tuple(out)
