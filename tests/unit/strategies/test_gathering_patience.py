"""A gathering's patience does not grow with the waiting it causes (docs/algorithms.md, "Waiting"),
and a disc does not depose a leader it sees waiting ("Faults").

The patience at a gathering is at least ``GATHER_FACTOR`` times as long as the round had lasted
when the robot last heard someone arrive: how long team mates' trips take. Counted up to *now*,
every wait that ran out made the next one ``GATHER_FACTOR`` times longer, and a chain of absent
leaders (each the lowest id present, each waiting for the one before) grew the waits
geometrically: a disc team on ``random:16`` finished its work at 2,065 virtual s and waited
until 2.07 million. A scripted robot (no world) records every wait the strategy asks for.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from circumnav.agents.strategies import share
from circumnav.agents.strategies.distinguishable import GATHER_FACTOR, Explorer
from circumnav.agents.strategies.registry import ADAPTIVE_FLOOR, StrategyConfig
from circumnav.agents.strategies.stack import Stack

ROUND = 1000.0  # the round's trip: this robot reaches the gathering this long after it began


class SilentRobot:
    """Stands at the gathering with ``present`` around it; nobody ever says anything."""

    def __init__(self, me: int, present: list[int], pings: list[tuple[float, int, Any]] = []):  # noqa: B006
        self.id = me
        self.time = ROUND
        self.present = present
        #: (after how long, from whom, what) heard by the waits, in turn; then silence.
        self.pings = list(pings)
        self.waits: list[float | None] = []
        self.sent: list[list[int]] = []
        self.observation = self._obs()

    def _obs(self) -> Any:
        return SimpleNamespace(robots=list(self.present), bitangents=[])

    async def wait(self, timeout: float | None) -> list[Any]:
        assert timeout is not None, "a gathering never waits for ever by default"
        self.waits.append(timeout)
        if self.pings and self.pings[0][0] < timeout:
            after, sender, data = self.pings.pop(0)
            self.time += after
            return [(sender, data)]
        self.time += timeout
        return []

    async def observe(self) -> Any:
        self.observation = self._obs()
        return self.observation

    async def send(self, data: bytes, to: list[int]) -> None:
        self.sent.append(list(to))


def explorer(robot: SilentRobot, group: list[int]) -> Explorer:
    ex = Explorer(robot, StrategyConfig(backtrack=1), group, colour=0)  # type: ignore[arg-type]
    ex.round_started = 0.0
    return ex


def member(robot: SilentRobot, group: list[int]) -> tuple[Explorer, list[list[int]]]:
    """An explorer of ``group`` on ``robot`` whose taking the lead is only noted (who it
    expected), not carried out."""
    ex = explorer(robot, group)
    led: list[list[int]] = []

    async def lead(expected: list[int]) -> dict[int, Any]:
        led.append(expected)
        return {}

    ex._lead = lead  # type: ignore[method-assign]
    return ex, led


async def test_a_chain_of_absent_leaders_waits_the_same_patience_each_time() -> None:
    # Robot 3 waits for leader 0 (gone); then for 1, then for 2, the lowest ids present, who
    # never speak either; then it leads. Each wait is the round-based patience, not 5x the last.
    robot = SilentRobot(3, present=[1, 2, 3])
    ex, led = member(robot, [0, 1, 2, 3])
    await ex.gather()
    patience = max(ADAPTIVE_FLOOR, GATHER_FACTOR * ROUND)
    assert led == [[]]
    assert robot.waits == [patience, patience, patience]


async def test_a_robot_that_takes_the_lead_waits_for_the_others_by_the_round() -> None:
    # Robot 1 waits for leader 0 (gone), takes the lead and waits for 2, who stands there but
    # never answers. That second wait is the round's patience too, counted from when it took
    # the lead (in slices, asking again), not GATHER_FACTOR times the round plus its first wait.
    robot = SilentRobot(1, present=[1, 2])
    ex = explorer(robot, [0, 1, 2])
    await ex.gather()
    patience = max(ADAPTIVE_FLOOR, GATHER_FACTOR * ROUND)
    assert robot.waits == [patience] + [patience / 8] * 8
    assert robot.sent == [[0]] + [[2]] * 9  # its arrival to 0, then to 2 on taking the lead


async def test_a_leader_still_hearing_its_group_does_not_stretch_the_members_patience() -> None:
    # Leader 1 is busy hearing the others and asks robot 3 again and again (its call: an
    # Arrive of this round) every 3,000 s, twenty times, then falls silent. Each word restarts
    # the member's wait, but the wait stays the round's patience: counted up to each word, it
    # grew by GATHER_FACTOR x 3,000 s a word (3.2 million virtual s for 50 discs on grid:81).
    call = share.encode(share.Arrive(0, Stack()))
    robot = SilentRobot(3, present=[1, 3], pings=[(3000.0, 1, call)] * 20)
    ex, led = member(robot, [1, 3])
    await ex.gather()
    patience = max(ADAPTIVE_FLOOR, GATHER_FACTOR * ROUND)
    assert len(robot.sent) == 1 + 20  # its arrival, then an answer to each call
    assert robot.waits == [patience] * 21
    assert led == [[]]  # the leader fell silent: robot 3 goes on alone


class WaitingLeader(SilentRobot):
    """Leader 1 stands at the gathering, silent (waiting for someone away), until this robot
    has waited ``calls`` times; then it sends the next split."""

    def __init__(self, body: object, calls: int):
        super().__init__(3, present=[1, 3])
        self.body = body
        self.calls = calls

    async def wait(self, timeout: float | None) -> list[Any]:
        assert timeout is not None
        self.waits.append(timeout)
        if len(self.waits) > self.calls:
            self.time += 1.0
            return [(1, share.encode(share.Go(0, Stack.rooted(0), {}, [1, 3])))]
        self.time += timeout
        return []


async def test_a_disc_does_not_depose_a_leader_it_sees_waiting() -> None:
    # docs/algorithms.md, "Faults": a disc whose patience runs out while its leader stands on
    # the vertex says its arrival again and waits on, looking every eighth of its own patience
    # (not the gathering's); taking the lead split disc teams in two. It follows the split.
    robot = WaitingLeader(body=object(), calls=1 + 16)
    ex, led = member(robot, [1, 3])
    assert await ex.gather() == {}
    assert led == []  # it never took the lead
    assert robot.waits == [max(ADAPTIVE_FLOOR, GATHER_FACTOR * ROUND)] + [ADAPTIVE_FLOOR / 8] * 17
    assert robot.sent == [[1]] * (1 + 17)  # its arrival, and again at each look that ran out


async def test_a_point_robot_takes_the_lead_from_a_silent_leader() -> None:
    # Point robots keep the rule their pinned runs were recorded with: after one patience the
    # member deposes the silent leader, even one standing there.
    robot = WaitingLeader(body=None, calls=100)
    ex, led = member(robot, [1, 3])
    await ex.gather()
    assert led == [[]]
    assert robot.waits == [max(ADAPTIVE_FLOOR, GATHER_FACTOR * ROUND)]


async def test_a_leader_waits_for_the_missing_to_a_deadline_from_the_last_arrival() -> None:
    # Leader 0 hears robot 1 arrive 100 s after itself; robot 2 never comes. Robot 1 then says
    # its arrival again every 500 s (a disc member that sees the leader waiting does), which
    # ends each of the leader's waits: the leader still gives up on robot 2 one patience after
    # the last arrival heard. Restarted at each repeat, it would wait until the repeats stop.
    arrive = share.encode(share.Arrive(0, Stack()))
    robot = SilentRobot(0, present=[0, 1], pings=[(100.0, 1, arrive)] + [(500.0, 1, arrive)] * 20)
    ex = explorer(robot, [0, 1, 2])
    gave_up: list[float] = []
    timed_out = ex.timed_out

    def note() -> None:
        gave_up.append(robot.time)
        timed_out()

    ex.timed_out = note  # type: ignore[method-assign]
    await ex.gather()
    last_arrival = ROUND + 100.0
    patience = max(ADAPTIVE_FLOOR, GATHER_FACTOR * last_arrival)
    assert gave_up[0] == last_arrival + patience
