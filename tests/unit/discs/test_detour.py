"""SlotField.detour: a walk back through free space when the straight line crosses an obstacle
(a body pushed round the wrong side of it, docs/algorithms.md "Jams"). Checked against shapely:
every piece of the walk keeps R from every obstacle (up to the grid's resolution at its ends,
which lie at R exactly), it ends at the goal, and it is the straight line when that is clear."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from circumnav.world.geometry.layout import build_layout
from circumnav.world.motion.disc.field import SlotField

R = 0.3
SQUARES = [
    ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)),
    ((3.0, -1.0), (5.0, -1.0), (5.0, 1.0), (3.0, 1.0)),
    ((-1.0, 3.0), (1.0, 3.0), (1.0, 5.0), (-1.0, 5.0)),
]


FIELD = SlotField(build_layout(SQUARES, None), R, R, 4)


@pytest.fixture(scope="module")
def field() -> SlotField:
    return FIELD


def _clearance(a: tuple[float, float], b: tuple[float, float]) -> float:
    line = LineString([a, b]) if a != b else shapely.Point(a)
    return min(line.distance(Polygon(s)) for s in SQUARES)


def test_round_the_obstacle(field: SlotField) -> None:
    start, goal = (-0.7, -1.3), (-1.012, 1.3)  # below the start square; the goal above it
    assert _clearance(start, goal) == 0.0  # the straight line goes through the square
    walk = field.detour(start, goal)
    assert walk[-1] == goal
    assert len(walk) >= 2
    here = start
    for p in walk:
        assert _clearance(here, p) >= R * (1.0 - 1e-6), (here, p)
        here = p


def test_straight_when_clear(field: SlotField) -> None:
    assert field.detour((2.0, -2.0), (2.0, 2.0)) == [(2.0, 2.0)]


free = st.tuples(st.floats(-2.5, 6.5), st.floats(-2.5, 6.5)).filter(
    lambda p: min(shapely.Point(p).distance(Polygon(s)) for s in SQUARES) >= R + 0.05
)


@settings(max_examples=40, deadline=None)
@given(free, free)
def test_detour_keeps_clear(a: tuple[float, float], b: tuple[float, float]) -> None:
    walk = FIELD.detour(a, b)
    assert walk[-1] == b
    here = a
    for p in walk:
        assert _clearance(here, p) >= R * (1.0 - 1e-6)
        here = p
    length = sum(math.dist(p, q) for p, q in zip([a, *walk], walk, strict=False))
    assert np.isfinite(length)
