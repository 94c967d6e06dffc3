"""Head-on collisions of point robots (``metrics.collisions``), against a brute-force check.

The metric (:func:`circumnav.world.metrics.head_on_collisions`) groups moves by segment and counts
opposite moves with overlapping times. The brute force here knows nothing of segments or
directions: for every pair of moves of two robots it solves, in the plane, for an instant strictly
inside both moves at which the two robots are at the same point while moving differently. On
these maps every such meeting is a head-on one, so the two counts must agree.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.registry import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.metrics import head_on_collisions
from circumnav.world.session import WorldSession


def brute_force_meetings(session: WorldSession) -> int:
    """Pairs of moves (of two robots) during which the robots occupy one point between
    vertices at one instant, with different velocities (a team moving together does not meet)."""
    env, rows = session.env, []
    for robot in session.core.robots.values():
        for k, (dep, arr, _) in enumerate(robot.moves):
            p = np.array(env.position(robot.path[k][1]))
            q = np.array(env.position(robot.path[k + 1][1]))
            v = (q - p) / (arr - dep)
            rows.append((robot.id, dep, arr, *(p - dep * v), *v))  # position(t) = c + t v
    if not rows:
        return 0
    a = np.array(sorted(rows, key=lambda r: r[1]))
    rid, dep, arr, c, v = a[:, 0], a[:, 1], a[:, 2], a[:, 3:5], a[:, 5:7]
    # Every pair overlapping in time: j after i in departure order, leaving before i arrives.
    ends = np.searchsorted(dep, arr, side="left")
    counts = np.maximum(ends - np.arange(len(a)) - 1, 0)
    i = np.repeat(np.arange(len(a)), counts)
    j = i + 1 + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    keep = rid[i] != rid[j]
    i, j = i[keep], j[keep]
    dc, dv = c[i] - c[j], v[i] - v[j]
    norm = (dv * dv).sum(axis=1)
    apart = norm > 1e-18  # equal velocities: together all along, or never at one point
    i, j, dc, dv, norm = i[apart], j[apart], dc[apart], dv[apart], norm[apart]
    t = -(dc * dv).sum(axis=1) / norm  # the instant of closest approach
    gap = np.hypot(*(dc + t[:, None] * dv).T)
    lo, hi = np.maximum(dep[i], dep[j]), np.minimum(arr[i], arr[j])
    eps = 1e-9 * np.maximum(1.0, hi)
    return int(((gap < 1e-7) & (t > lo + eps) & (t < hi - eps)).sum())


def run(map_: Map, strategy, robots: int, **kw) -> tuple[dict, WorldSession]:  # type: ignore[no-untyped-def]
    sessions: list[WorldSession] = []
    metrics = simulate(map_, strategy, robots, inspect=sessions.append, **kw)
    return metrics, sessions[0]


CASES = [
    ("grid", 16, 1, "distinguishable", 8, 1),
    ("grid", 36, 0, "distinguishable", 20, 2),
    ("random", 20, 3, "distinguishable", 7, 1),
    ("few", 10, 2, "distinguishable", 6, 1),
    ("random", 20, 3, "indistinguishable", 5, 0),
    ("grid", 16, 1, "indistinguishable", 4, 0),
    # The world map's case takes most of this test's time: in the slow run (CI runs it too).
    pytest.param("world", None, 0, "indistinguishable", 6, 0, marks=pytest.mark.slow),
    ("chain", 8, 0, "indistinguishable", 5, 0),
    ("room", 6, 1, "indistinguishable", 4, 0),
]


@pytest.mark.parametrize(("kind", "obstacles", "seed", "strategy", "robots", "h"), CASES)
def test_metric_equals_brute_force(  # type: ignore[no-untyped-def]
    kind, obstacles, seed, strategy, robots, h
) -> None:
    metrics, session = run(
        generate(kind, obstacles=obstacles, seed=seed), strategy, robots, backtrack=h, seed=seed
    )
    assert metrics["complete"]
    assert metrics["collisions"] == head_on_collisions(session.core)
    assert metrics["collisions"] == brute_force_meetings(session)


def test_the_strategies_do_collide() -> None:
    """Not a vacuous comparison: some of the runs above have head-on meetings."""
    found = []
    for kind, obstacles, seed, strategy, robots, h in CASES[:5]:
        m = generate(kind, obstacles=obstacles, seed=seed)
        found.append(simulate(m, strategy, robots, backtrack=h, seed=seed)["collisions"])
    assert sum(found) > 0, found


# --- hand-made meetings on two squares ---------------------------------------------------------

TWO = Map(
    obstacles=(
        ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)),
        ((3.0, 0.0), (4.0, 0.0), (4.0, 1.0), (3.0, 1.0)),
    ),
    start=(0, 1),  # (1, 0): the bottom bitangent to (3, 0) leaves from here
)


def scripted(plan: dict[int, list[tuple[str, float]]]):  # type: ignore[no-untyped-def]
    """Each robot: ("wait", t) waits t virtual seconds, ("go", 0) travels rank 0 and back the
    same bitangent by the arrival rank when asked with ("back", 0)."""

    async def strategy(robot: Robot, config: StrategyConfig) -> None:
        obs = await robot.observe()
        for what, t in plan.get(robot.id, []):
            if what == "wait":
                await robot.wait(timeout=t)
            elif what == "go":
                obs = await robot.travel(0)
            elif what == "back":
                assert obs.arrival_rank is not None
                obs = await robot.travel(obs.arrival_rank)
        await robot.finish()

    return strategy


@pytest.mark.parametrize(
    ("plan", "expected"),
    [
        # 1 goes there and comes back; 0 leaves while 1 is on its way back: they meet.
        ({0: [("wait", 2.5)], 1: [("go", 0), ("back", 0)]}, 0),
        ({0: [("wait", 2.5), ("go", 0)], 1: [("go", 0), ("back", 0)]}, 1),
        # 0 leaves exactly as 1 arrives back at the start vertex: a rendezvous, no meeting.
        ({0: [("wait", 4.0), ("go", 0)], 1: [("go", 0), ("back", 0)]}, 0),
        # Together there and back: a team, never a meeting.
        ({0: [("go", 0), ("back", 0)], 1: [("go", 0), ("back", 0)]}, 0),
        # Two robots against one on the way back: two meetings.
        (
            {
                0: [("wait", 1.0), ("go", 0)],
                2: [("wait", 3.0), ("go", 0)],
                1: [("go", 0), ("back", 0)],
            },
            2,
        ),
    ],
)
def test_hand_made_meetings(plan, expected: int) -> None:  # type: ignore[no-untyped-def]
    metrics, session = run(TWO, scripted(plan), 3)
    assert metrics["strategy_failures"] == 0
    assert metrics["collisions"] == expected == brute_force_meetings(session)


def plain_head_on(core) -> int:  # type: ignore[no-untyped-def]
    """The metric as first written: a dict of segments, sorted ends and bisect per move."""
    from bisect import bisect_right

    def slack(t: float) -> float:
        return 1e-9 * max(1.0, abs(t))

    by_segment: dict = {}
    for robot in core.robots.values():
        for k, (dep, arr, _length) in enumerate(robot.moves):
            u, w = robot.path[k][1], robot.path[k + 1][1]
            both = by_segment.setdefault((min(u, w), max(u, w)), ([], []))
            both[0 if u < w else 1].append((dep, arr))
    total = 0
    for a, b in by_segment.values():
        if a and b:
            a_end, b_end = sorted(x for _, x in a), sorted(x for _, x in b)
            total += len(a) * len(b)
            total -= sum(bisect_right(b_end, d + slack(d)) for d, _ in a)
            total -= sum(bisect_right(a_end, d + slack(d)) for d, _ in b)
    return total


@given(
    st.lists(
        st.lists(st.tuples(st.integers(0, 4), st.integers(0, 12), st.integers(1, 6)), max_size=12),
        max_size=6,
    ),
    st.sampled_from([1.0, 0.25, 1e4]),
)
@settings(max_examples=400, deadline=None)
def test_metric_equals_the_plain_count(walks, unit: float) -> None:  # type: ignore[no-untyped-def]
    """Random walks on 5 vertices with coarse times, so that moves share segments and one
    move's end often equals (or is a slack away from) another's start."""
    from types import SimpleNamespace

    robots = {}
    for rid, steps in enumerate(walks):
        path, moves, here = [(0.0, 0)], [], 0
        for to, start, length in steps:
            if to == here:
                continue
            dep = start * unit
            arr = dep + length * unit
            if len(moves) % 3 == 2:  # a departure recorded a slack after another's arrival
                dep = dep + 1e-9 * max(1.0, abs(dep))
            elif len(moves) % 3 == 1:  # ... or a slack before: dep + slack may equal it exactly
                dep = dep - 1e-9 * max(1.0, abs(dep))
            moves.append((dep, arr, float(length)))
            path.append((arr, to))
            here = to
        robots[rid] = SimpleNamespace(path=path, moves=moves)
    core = SimpleNamespace(robots=robots)
    assert head_on_collisions(core) == plain_head_on(core)  # type: ignore[arg-type]
