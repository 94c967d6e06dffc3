"""What robots share at a gathering (Sec 3.5) grows linearly, not as robots x obstacles.

Every robot arriving at the root says what it learnt this round (a stack delta), and only once
per team that comes back together (a merged summary: the others refer to it). The leader's
split carries the merged, pruned stack once. Over random abstract worlds, for every gathering,
the split stays under ``BYTES`` x (obstacles + robots) plus a constant ``SLACK``, the arrivals
together under ``BYTES`` x (h x obstacles + robots) plus ``SLACK`` (a team's news is what it
found in up to h explorations); with
whole stacks in the arrivals (the way it was) they grow as robots x obstacles and break the
bound (``test_whole_stacks_would_break_the_bound``).
"""

from __future__ import annotations

import collections
import random
from typing import Any

import msgpack
from hypothesis import example, given, settings
from hypothesis import strategies as st

from circumnav.agents.strategies import distinguishable as d
from circumnav.agents.strategies import share
from tests.helpers.graph_world import explore, random_world

#: Bytes per (obstacle + robot): a node is 9 small ints (about 12 bytes), a robot's arrival a
#: few dozen bytes plus what it discovered, an assignment entry 3 ints.
BYTES = 100
#: What a few messages cost whatever the sizes (headers, a round's first deltas on a tiny world).
SLACK = 2048


def _gatherings(obstacles: int, robots: int, h: int, seed: int) -> dict[tuple[int, int], int]:
    """Bytes sent per (tag, round), for arrivals and splits, in one run."""
    sizes: dict[tuple[int, int], int] = collections.defaultdict(int)

    async def spy(robot: Any, config: Any) -> None:
        real = robot.send

        async def send(data: Any, to: Any = None) -> None:
            if isinstance(data, list) and data and data[0] in (share.ARRIVE, share.GO):
                sizes[(data[0], data[1])] += len(msgpack.packb(data))
            await real(data, to)

        robot.send = send
        await d.distinguishable(robot, config)

    world = random_world(random.Random(seed), obstacles)
    result = explore(world, robots, spy, backtrack=h, seed=seed)
    assert all(result.finished.values()) and not result.hung, result.errors
    assert result.metrics["strategy_failures"] == 0 and result.metrics["complete"]
    return sizes


def _check(obstacles: int, robots: int, h: int, seed: int) -> None:
    sizes = _gatherings(obstacles, robots, h, seed)
    for (tag, rnd), total in sizes.items():
        if tag == share.ARRIVE:
            # A team's news is what it found in up to h explorations.
            what, bound = "arrivals", BYTES * (h * obstacles + robots) + SLACK
        else:
            what, bound = "split", BYTES * (obstacles + robots) + SLACK
        assert total <= bound, f"round {rnd}: {what} {total} B > {bound} B"


@settings(max_examples=40, deadline=None)
@given(
    st.integers(3, 60),
    st.integers(2, 60),
    st.sampled_from([1, 2]),
    st.integers(0, 10_000),
)
@example(60, 60, 1, 0)
@example(30, 60, 1, 1)
@example(28, 31, 2, 33)
@example(10, 8, 2, 950)
@example(37, 30, 2, 0)
def test_gathering_messages_stay_linear(obstacles: int, robots: int, h: int, seed: int) -> None:
    _check(obstacles, robots, h, seed)


def test_whole_stacks_would_break_the_bound(monkeypatch: Any) -> None:
    """The bound can fail: arrivals carrying whole stacks exceed it on a 60 x 60 world."""
    monkeypatch.setattr(
        d.Explorer, "_arrival", lambda self, own=False: share.Arrive(self.round, self.stack)
    )
    sizes = _gatherings(60, 60, 1, 0)
    worst = max(v for (tag, _), v in sizes.items() if tag == share.ARRIVE)
    assert worst > BYTES * 120
