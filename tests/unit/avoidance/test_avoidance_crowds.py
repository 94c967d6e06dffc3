"""Crowds of discs driven by choose_velocity in a small stand-alone integrator.

The integrator is the test's own, independent of world/: every control step each travelling robot
gets what it would sense (neighbours within range, relative, in its own frame; reflex corners of
square obstacles within range) and all move at once by Euler steps. Robots that arrived stand on
their goal and no longer give way (as a robot standing in contact at a vertex would); boundary
followers move at constant velocity and never give way. The checks: no two discs ever overlap,
no disc enters an obstacle by more than 1% of R (the issue's collision rule), and every traveller
reaches its goal within a bound (no deadlock).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from circumnav.agents.avoidance import (
    DEFAULT_PARAMS,
    AvoidanceParams,
    Neighbour,
    ReflexVertex,
    Situation,
    choose_velocity,
)

DT = 0.1
SENSING = 6.0


@dataclass
class Outcome:
    min_gap: float  # smallest distance between two discs minus their radii
    worst_wall: float  # deepest entry into an obstacle, as a fraction of R
    arrival: float | None  # when the last traveller arrived, None if not within the bound
    paths: list[np.ndarray]


def simulate(
    starts: np.ndarray,
    goals: np.ndarray,
    radius: float = 0.5,
    vmax: float = 1.0,
    followers: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = (),
    squares: tuple[Polygon, ...] = (),
    bound: float | None = None,
    params: AvoidanceParams = DEFAULT_PARAMS,
) -> Outcome:
    n, m = len(starts), len(followers)
    x = np.vstack([np.asarray(starts, float), np.array([f[0] for f in followers]).reshape(-1, 2)])
    v = np.zeros_like(x)
    fv = np.array([f[1] for f in followers], dtype=float).reshape(-1, 2)
    goals = np.asarray(goals, float)
    corners = [(c, k) for k, sq in enumerate(squares) for c in sq.exterior.coords[:-1]]
    if bound is None:
        bound = 2.0 * float(np.max(np.hypot(*(goals - x[:n]).T))) / vmax + 20.0
    arrived = np.zeros(n, dtype=bool)
    out = Outcome(math.inf, 0.0, None, [x[:n].copy()])
    t = 0.0
    while t < bound:
        if arrived.all():
            out.arrival = t
            break
        new_v = np.zeros_like(x)
        new_v[n:] = fv
        for i in range(n):
            to_goal = goals[i] - x[i]
            dist = math.hypot(*to_goal)
            if dist < 1e-6:
                arrived[i] = True
                continue
            pref = to_goal / dist * min(vmax, dist / DT)
            nb = []
            for j in range(n + m):
                rel = x[j] - x[i]
                if j != i and (j >= n or not arrived[j]) and math.hypot(*rel) < SENSING:
                    nb.append(Neighbour((rel[0], rel[1]), (v[j, 0], v[j, 1]), radius, j >= n, j))
            rv = tuple(
                ReflexVertex((c[0] - x[i, 0], c[1] - x[i, 1]), k)
                for c, k in corners
                if math.hypot(c[0] - x[i, 0], c[1] - x[i, 1]) < SENSING
            )
            s = Situation(
                i, radius, vmax, (v[i, 0], v[i, 1]), (pref[0], pref[1]), tuple(nb), rv, None, DT
            )
            new_v[i] = choose_velocity(s, params)
        v = new_v
        x = x + v * DT
        t += DT
        here = np.concatenate([~arrived, np.ones(m, dtype=bool)])
        d = np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1)) + np.eye(n + m) * 1e9
        out.min_gap = min(out.min_gap, float(d[here][:, here].min(initial=1e9)) - 2 * radius)
        for sq in squares:
            for i in range(n):
                depth = radius - sq.exterior.distance(Point(*x[i]))
                if sq.contains(Point(*x[i])):
                    depth = radius + sq.exterior.distance(Point(*x[i]))
                out.worst_wall = max(out.worst_wall, depth / radius)
        out.paths.append(x[:n].copy())
    return out


def assert_safe_and_done(out: Outcome) -> None:
    assert out.min_gap >= -1e-9, out.min_gap
    assert out.worst_wall <= 0.01, out.worst_wall
    assert out.arrival is not None


def test_head_on_pair_passes_on_the_right() -> None:
    """Exactly symmetric: the tie rule sends both to their right, and they pass."""
    out = simulate(np.array([(-5.0, 0.0), (5.0, 0.0)]), np.array([(5.0, 0.0), (-5.0, 0.0)]))
    assert_safe_and_done(out)
    middle = out.paths[len(out.paths) // 2]
    assert middle[0, 1] < 0.0 < middle[1, 1]  # each went to its own right
    assert out.arrival is not None and out.arrival < 14.0


def test_four_way_crossing() -> None:
    starts = np.array([(-6.0, 0.0), (0.0, -6.0), (6.0, 0.0), (0.0, 6.0)])
    assert_safe_and_done(simulate(starts, -starts))


@pytest.mark.parametrize("n", [6, 10])
def test_many_robots_converging_on_one_point(n: int) -> None:
    """Antipodal swap: everybody heads through the centre at once."""
    a = np.arange(n) * 2 * math.pi / n
    starts = 6.0 * np.stack([np.cos(a), np.sin(a)], 1)
    out = simulate(starts, -starts)
    assert_safe_and_done(out)


def test_travellers_give_way_to_boundary_followers() -> None:
    """Followers sweep along y = 0 and never deviate; travellers meet them head-on and across.
    Expecting them to do half the avoiding (reciprocally) would end in a collision."""
    followers = (((6.0, 0.0), (-1.0, 0.0)), ((9.0, 0.0), (-1.0, 0.0)))
    starts = np.array([(-6.0, 0.0), (1.0, -5.0)])
    goals = np.array([(6.0, 0.0), (1.0, 5.0)])
    assert_safe_and_done(simulate(starts, goals, followers=followers))


def test_passing_each_other_beside_a_wall() -> None:
    """Head-on on one line tangent to a square's grown boundary (like a bitangent): the tie rule
    sends each to its right, and for one of them the right is the wall, which its reflex circles
    forbid (Fig 18), so it passes on its left instead."""
    sq = Polygon([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
    y = 1.0 + 0.5 + 0.02
    out = simulate(np.array([(-6.0, y), (6.0, y)]), np.array([(6.0, y), (-6.0, y)]), squares=(sq,))
    assert_safe_and_done(out)


def test_going_round_a_robot_that_stands_still() -> None:
    """A robot standing in contact at a vertex (never giving way) right on my straight path."""
    followers = (((0.0, 0.1), (0.0, 0.0)),)
    out = simulate(np.array([(-5.0, 0.0)]), np.array([(5.0, 0.0)]), followers=followers)
    assert_safe_and_done(out)


@st.composite
def crowds(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """2-9 robots spread over a 10 x 10 square, each bound for near the point opposite its start
    (so that most paths cross the middle at about the same time)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(2, 9))

    def spread(centres: np.ndarray | None) -> np.ndarray:
        pts: list[np.ndarray] = []
        while len(pts) < n:
            k = len(pts)
            p = (
                rng.uniform(-5.0, 5.0, 2)
                if centres is None
                else (-centres[k] + rng.uniform(-1.5, 1.5, 2))
            )
            if all(math.hypot(*(p - q)) > 1.4 for q in pts):
                pts.append(p)
        return np.array(pts)

    starts = spread(None)
    return starts, spread(starts)


@settings(max_examples=25, deadline=None)
@given(crowds())
def test_random_crowds_stay_apart_and_arrive(crowd: tuple[np.ndarray, np.ndarray]) -> None:
    assert_safe_and_done(simulate(*crowd))


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(crowds())
def test_random_crowds_stay_apart_and_arrive_many(crowd: tuple[np.ndarray, np.ndarray]) -> None:
    assert_safe_and_done(simulate(*crowd))


@pytest.mark.slow
def test_twenty_robots_converging_on_one_point() -> None:
    a = np.arange(20) * 2 * math.pi / 20
    starts = 8.0 * np.stack([np.cos(a), np.sin(a)], 1)
    assert_safe_and_done(simulate(starts, -starts))
